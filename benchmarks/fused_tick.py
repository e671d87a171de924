"""A yardstick for the control tick: its work in one Python function, nothing else.

:class:`FusedTick` computes the same joint velocities as
:meth:`qpslide.SlidingController.step` for the benchmark's case (``"paper"``
activation, ``"enumeration"``, no row but contact rows) with the least Python
around the native calls:

* the same Pinocchio pass and reads (``computeJointJacobians``, ``data.J``,
  ``oMi``), the same 3x3 inverse;
* the same coal queries (its capsule placement, request and functors), culled by
  exact bounds: a pair is queried when its last coal distance, minus how far the
  capsule moved since, is below ``d_i``; all pairs are queried again after a
  capsule moved ``BAND`` from its reference (rare, as in the library);
* the same self-pair closed form (Ericson's segment parameters), culled the
  same way, and the joint-limit, elbow and shoulder clearances (it gives up,
  returning ``None``, on a tick where one of them would give a row);
* the same rows ``a = (n^T J_P) J^-1`` of the witness points and of the
  capsule ends near each record's supporting plane, the joints' speed-limit
  rows ``+-r_k^T v >= -w_k`` where the speed cap can reach them, normalised,
  and the same projection (``enumeration.project3``) of the clamped command;
* the same post-solve bounds (joint speeds, end-effector speed, displacement,
  rotation): it gives up on a tick where one of them would scale it.

It skips everything the library adds around that work: input checks, proximity
records, labels, ``Rows``, ``HalfSpaces``, the result and step records, the
feasibility gate. So no Python tick doing this work can be much cheaper: the
benchmark times it beside ``step`` on the same configurations, and checks that
both give the same ``q_dot``. It is not part of qpslide (it trusts its input
and checks nothing) and only serves the benchmark.
"""

from __future__ import annotations

import math

import coal
import numpy as np
import pinocchio as pin

from qpslide import proximity
from qpslide.controller import MAX_CONDITION, SlidingController, inverse3
from qpslide.limitations.contact import SAME_END, ContactLimitation
from qpslide.limitations.joint_limits import JointLimits
from qpslide.limitations.joint_velocity_limits import JointVelocityLimits
from qpslide.limitations.singularity import ElbowSingularity, ShoulderSingularity
from qpslide.methods.enumeration import project3
from qpslide.proximity.obstacles import _Link
from qpslide.proximity.scene_cache import _cache
from qpslide.sliding import FEAS_RTOL

_IDENTITY = np.eye(4)


def _moved(segment: tuple[float, ...], anchor: tuple[float, ...]) -> float:
    """``max(|p0 - a0|, |p1 - a1|)``: how far any point of the segment moved."""
    a, b, c = segment[0] - anchor[0], segment[1] - anchor[1], segment[2] - anchor[2]
    e0 = a * a + b * b + c * c
    a, b, c = segment[3] - anchor[3], segment[4] - anchor[4], segment[5] - anchor[5]
    e1 = a * a + b * b + c * c
    return math.sqrt(e0 if e0 > e1 else e1)


class FusedTick:
    """``q -> q_dot`` of a controller's tick, fused (module docstring).

    Args:
        ctrl: A controller with ``activation="paper"``, ``method="enumeration"``,
            its four default limitations and nothing ignored, on ``jaco3``, in
            a scene without zones.

    Raises:
        ValueError: Another kind of controller.
    """

    def __init__(self, ctrl: SlidingController) -> None:
        kinds = [type(limitation) for limitation in ctrl.limitations]
        if (
            ctrl.activation.mode != "paper"
            or ctrl.method != "enumeration"
            or kinds
            != [
                ContactLimitation,
                JointLimits,
                JointVelocityLimits,
                ElbowSingularity,
                ShoulderSingularity,
            ]
            or ctrl.contact.ignore
            or ctrl.scene.zone_face_names  # it computes no zone rows
        ):
            raise ValueError("FusedTick covers the default jaco3 controller only")
        robot, layout = ctrl.robot, ctrl.robot._layout
        self.model, self.data = layout.model, layout.data
        self.joints, self.local_points = list(layout.moving_joints), layout.local_points
        self.has_base = layout.has_base
        self.ee_mask, self.masks = layout.ee_mask, layout.capsule_mask_rows
        self.radii = list(ctrl._radii)
        self.pairs = list(ctrl._self_indices)
        self.scene = ctrl.scene
        cache = _cache(ctrl.scene)  # read-only, shared by every caller
        self.request, self.result = cache.request, coal.DistanceResult()
        self.placements = cache.placements
        self.links = [_Link(len(self.placements)) for _ in self.radii]
        self.d_i = ctrl.activation.detection_distance
        self.reach = self.d_i + proximity.BAND
        plain, continuous = robot._fast_angles
        self.plain, self.continuous = plain, continuous
        joint_limits, speeds, elbow, shoulder = ctrl.limitations[1:]
        self.d_s = ctrl.activation.safety_distance
        bounds = ctrl.bounds
        self.max_speed, self.max_ee_speed = bounds.max_speed, bounds.max_ee_speed
        #: (w_k, (w_k / V)^2, R_k) per joint
        self.speeds = [
            (w, reachable, reach)
            for w, reachable, (_, reach, _) in zip(
                speeds.limits, speeds._reachable, bounds.joints, strict=True
            )
        ]
        self.max_displacement = bounds.max_displacement
        self.max_rotation = bounds.max_rotation
        self.watch = [
            (k, lo, hi, joint_limits.activation.detection_distance)
            for k, lo, hi in joint_limits._watch
        ]
        self.elbow = (
            elbow.joint,
            elbow.singular_angles,
            elbow.activation.detection_distance,
        )
        self.shoulder = shoulder
        self.refs: list[tuple[float, ...] | None] = [None] * len(self.radii)
        self.near: list[list[list]] = [[] for _ in self.radii]
        self.self_bounds: dict[tuple[int, int], tuple[float, tuple, tuple]] = {}

    def _query(self, m: int, k: int) -> float:
        """coal's distance of capsule m (placed) to obstacle k; fills ``result``."""
        link = self.links[m]
        functor = link.functors[k]
        if functor is None:
            functor = link.functors[k] = coal.ComputeDistance(
                link.geometry, self.scene.obstacles[k].geometry
            )
        self.result.clear()
        return functor(link.transform, self.placements[k], self.request, self.result)

    def __call__(
        self, q: np.ndarray, v_user: list[float], dt: float = 0.01
    ) -> np.ndarray | None:
        """Joint velocities [rad/s] of the tick, or ``None`` (a tick not covered).

        Args:
            q: A valid configuration, shape (nq,).
            v_user: The user's velocity, 3 floats [m/s], base frame.
            dt: The tick [s] (the benchmark's 0.01).
        """
        pin.computeJointJacobians(self.model, self.data, q)
        columns = self.data.J.T.tolist()
        oMi = self.data.oMi
        blocks = [oMi[j].homogeneous for j in self.joints]
        if self.has_base:
            blocks.insert(0, _IDENTITY)
        x, y, z = (np.concatenate(blocks, axis=1) @ self.local_points)[:3].tolist()
        px, py, pz = x[-1], y[-1], z[-1]
        jx, jy, jz = [], [], []
        for (vx, vy, vz, wx, wy, wz), k in zip(columns, self.ee_mask, strict=True):
            jx.append((vx + wy * pz - wz * py) * k)
            jy.append((vy + wz * px - wx * pz) * k)
            jz.append((vz + wx * py - wy * px) * k)
        inverse, _, condition = inverse3((jx, jy, jz))
        if not condition <= MAX_CONDITION:
            return None
        # the angular limitations and the shoulder: no row on a covered tick
        values = q.tolist()
        angles = [0.0] * 3
        for v, i in self.plain:
            angles[v] = values[i]
        for v, c in self.continuous:
            angles[v] = math.atan2(values[c + 1], values[c])
        for k, lo, hi, band in self.watch:
            if angles[k] - lo < band or hi - angles[k] < band:
                return None
        joint, singular, band = self.elbow
        if min(abs(angles[joint] - s) for s in singular) < band:
            return None
        if self.shoulder.clearance((px, py, pz))[0] < self.d_i:
            return None
        # obstacles: (capsule, witness point, normal) of the pairs within d_i
        contacts = []
        d_i, segments = self.d_i, []
        for m, r in enumerate(self.radii):
            i = 2 * m
            segment = (x[i], y[i], z[i], x[i + 1], y[i + 1], z[i + 1])
            segments.append(segment)
            x0, y0, z0, x1, y1, z1 = segment
            link, placed = self.links[m], False
            ref = self.refs[m]
            if ref is None or _moved(segment, ref) > proximity.BAND:
                self.refs[m] = segment
                link.place(x0, y0, z0, x1 - x0, y1 - y0, z1 - z0, r)
                placed = True
                entries = []
                for k in range(len(self.placements)):
                    distance = self._query(m, k)
                    if distance < self.reach:
                        entries.append([k, distance, segment])
                    if distance < d_i:
                        contacts.append(self._contact(m, segment))
                self.near[m] = entries
                continue
            for entry in self.near[m]:
                k, bound, anchor = entry
                if bound - _moved(segment, anchor) >= d_i:
                    continue
                if not placed:
                    link.place(x0, y0, z0, x1 - x0, y1 - y0, z1 - z0, r)
                    placed = True
                distance = self._query(m, k)
                entry[1], entry[2] = distance, segment
                if distance < d_i:
                    contacts.append(self._contact(m, segment))
        # self pairs: closed form, culled by the last distance
        for i, j in self.pairs:
            kept = self.self_bounds.get((i, j))
            si, sj = segments[i], segments[j]
            if kept is not None and (
                kept[0] - _moved(si, kept[1]) - _moved(sj, kept[2]) >= d_i
            ):
                continue
            p, u = si[:3], (si[3] - si[0], si[4] - si[1], si[5] - si[2])
            o, w = sj[:3], (sj[3] - sj[0], sj[4] - sj[1], sj[5] - sj[2])
            s, t = proximity.segment_parameters(p, u, o, w)
            gx = p[0] + s * u[0] - o[0] - t * w[0]
            gy = p[1] + s * u[1] - o[1] - t * w[1]
            gz = p[2] + s * u[2] - o[2] - t * w[2]
            distance = math.sqrt(gx * gx + gy * gy + gz * gz)
            distance -= self.radii[i] + self.radii[j]
            self.self_bounds[(i, j)] = (distance, si, sj)
            if distance < d_i:
                return None  # a self row: not covered
        # the capsule ends near each supporting plane
        points = []
        for m, (px, py, pz), (ox, oy, oz), (nx, ny, nz), distance, segment in contacts:
            if distance < self.d_s:
                return None  # a recovery row: not covered
            points.append((m, (px, py, pz), (nx, ny, nz)))
            r = self.radii[m]
            sx, sy, sz = px + r * nx, py + r * ny, pz + r * nz
            x0, y0, z0, x1, y1, z1 = segment
            for ex, ey, ez in ((x0, y0, z0), (x1, y1, z1)):
                gx, gy, gz = ex - sx, ey - sy, ez - sz
                if gx * gx + gy * gy + gz * gz <= SAME_END * SAME_END:
                    continue
                h = nx * (ex - ox) + ny * (ey - oy) + nz * (ez - oz) - r
                if h < self.d_s:
                    return None
                if h < d_i:
                    points.append(
                        (m, (ex - r * nx, ey - r * ny, ez - r * nz), (nx, ny, nz))
                    )
        # rows a = (n^T J_P) J^-1 with b = 0, normalised, and the projection
        units, offsets = [], []
        for m, (qx, qy, qz), (nx, ny, nz) in points:
            cx, cy, cz = qy * nz - qz * ny, qz * nx - qx * nz, qx * ny - qy * nx
            ax = ay = az = 0.0
            for (vx, vy, vz, wx, wy, wz), k, (r0, r1, r2) in zip(
                columns, self.masks[m], inverse, strict=True
            ):
                wk = (nx * vx + ny * vy + nz * vz + cx * wx + cy * wy + cz * wz) * k
                ax += wk * r0
                ay += wk * r1
                az += wk * r2
            norm = math.sqrt(ax * ax + ay * ay + az * az)
            if norm > 1e-9:
                units.append((ax / norm, ay / norm, az / norm))
                offsets.append(0.0)
        # the joints' speed limits, where the speed cap can reach them
        for (r0, r1, r2), (w, reachable, _) in zip(inverse, self.speeds, strict=True):
            norm2 = r0 * r0 + r1 * r1 + r2 * r2
            if norm2 > reachable:
                norm = math.sqrt(norm2)
                units += [
                    (r0 / norm, r1 / norm, r2 / norm),
                    (-r0 / norm, -r1 / norm, -r2 / norm),
                ]
                offsets += [-w / norm, -w / norm]
        vx, vy, vz = v_user
        speed = math.hypot(vx, vy, vz)
        if speed > self.max_speed:
            return None  # clamped: not covered
        if units:
            v = project3(
                units, offsets, [vx, vy, vz], FEAS_RTOL * speed, not any(offsets)
            )
            if v is None:
                return None
            vx, vy, vz = v
        rates = [a * vx + b * vy + c * vz for a, b, c in inverse]
        # the post-solve bounds: a tick they would scale is not covered
        if math.sqrt(vx * vx + vy * vy + vz * vz) > self.max_ee_speed:
            return None
        displacement = rotation = 0.0
        for rate, (w, _, reach) in zip(rates, self.speeds, strict=True):
            if abs(rate) > w:
                return None
            displacement += abs(rate) * reach
            rotation += abs(rate)
        if (
            displacement * dt > self.max_displacement
            or rotation * dt > self.max_rotation
        ):
            return None
        return np.array(rates)

    def _contact(self, m: int, segment: tuple[float, ...]) -> tuple:
        """``(m, witness on the capsule, on the obstacle, outward normal, distance,
        segment)`` of the last query."""
        point = self.result.getNearestPoint1().tolist()
        other = self.result.getNearestPoint2().tolist()
        nx, ny, nz = self.result.normal.tolist()
        return m, point, other, (-nx, -ny, -nz), self.result.min_distance, segment
