"""A library-independent judge of a sliding trajectory (for ``peers.py``).

Given a robot (its Pinocchio model and capsules, read as data), the obstacles
and a trajectory (joint angles, joint velocities and the user's velocity, tick
by tick), the judge computes on its own, with Pinocchio, coal and a raw daqp
call, none of qpslide's, pink's or mink's code:

* clearances: coal distances between every capsule (placed by Pinocchio's
  forward kinematics) and every obstacle, and of the robot's self pairs; a pair
  whose exact lower bound (centre distance minus the bounding radii) is beyond
  ``detection`` is not queried, its bound counts instead;
* the exact sliding velocity: the Euclidean projection of the user's velocity
  onto the damper's half-spaces at each tick's configuration, solved by daqp
  (:func:`project`; for a redundant arm, the closest reachable velocity).
  The rows are the first-order model of every clearance: for a pair within
  ``detection`` with distance d, witness points w (capsule) and normal n,
  ``n^T J_w J^-1 v >= b(d)`` with ``b = max(-gain (d - safety), -(d - safety)
  / dt)`` (0 below the safety distance); each joint within ``joint_margin``
  of a limit, ``+-e_k^T J^-1 v >= -joint_gain d_k`` (likewise); each joint's
  speed limit ``|e_k^T J^-1 v| <= w_k``. (The witness-point rows are the
  distance's gradient; a library may add rows, as qpslide does for capsule
  ends, and then deviates from this where they bind.)
* what each trajectory did: tracking error ``|J qdot - v_u|``, sliding error
  ``|J qdot - v_exact|``, sliding progress (the distance moved along the
  user's direction over the distance asked), smallest clearance, the most
  pairs within ``detection`` at one tick, largest joint speed, and flags: an
  obstacle or self pair entered (clearance < 0), the safety distance crossed
  by more than ``tolerance``, a joint speed or position limit exceeded.

Only serves the benchmark.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import coal
import daqp
import numpy as np
import pinocchio as pin

from qpslide.geometry import Box, Sphere

#: A joint above this share of its speed limit is spending it (``fast_ticks``).
FAST = 0.9
#: A joint speed reversal counts as a sign flip above this [rad/s].
FLIP_SPEED = 0.1


@dataclass(frozen=True)
class Law:
    """The behaviour judged: the damper's and the joint limits' parameters."""

    detection: float = 0.05  # [m]
    safety: float = 0.01  # [m]
    gain: float = 2.5  # [1/s]
    joint_margin: float = 0.1  # [rad]
    joint_gain: float = 5.0  # [1/s]
    dt: float = 0.01  # [s]
    tolerance: float = 5e-4  # [m], the second-order error a tick may make


class Judge:
    """Clearances, exact sliding velocities and the verdict on a trajectory.

    Args:
        robot: A qpslide ``Robot``, read as data: its Pinocchio model, joint
            limits, speed limits, capsules (in their joint's frame), self
            pairs and end-effector frame.
        obstacles: Boxes and spheres.
        law: The damper being judged.
    """

    def __init__(
        self, robot: Any, obstacles: Sequence[Box | Sphere], law: Law = Law()
    ) -> None:
        self.robot, self.law = robot, law
        self.model = pin.Model(robot.model)
        self.data = self.model.createData()
        self.ee = self.model.getFrameId(robot.end_effector_frame)
        self.ee_offset = np.asarray(robot.end_effector_offset, dtype=float)
        self.capsules = []
        for c in robot.capsules:
            joint = self.model.frames[self.model.getFrameId(c.name)].parentJoint
            p0, p1 = np.asarray(c.p0, float), np.asarray(c.p1, float)
            length = float(np.linalg.norm(p1 - p0))
            self.capsules.append(
                (c.name, joint, p0, p1, float(c.radius), coal.Capsule(c.radius, length))
            )
        self.obstacles = []
        for o in obstacles:
            centre = np.asarray(o.center, dtype=float)
            if isinstance(o, Box):
                shape, bound = coal.Box(*o.size), 0.5 * float(np.linalg.norm(o.size))
            else:
                shape, bound = coal.Sphere(o.radius), float(o.radius)
            self.obstacles.append((o.name, centre, bound, shape))
        names = [c.name for c in robot.capsules]
        allow = robot.self_pair_allowances  # qpslide.self_collision
        self.self_pairs = [
            (names.index(a), names.index(b), allow.get((a, b), 0.0))
            for a, b in robot.self_collision_pairs
        ]
        self.lower, self.upper = np.asarray(robot.lower), np.asarray(robot.upper)
        self.speeds = np.asarray(robot.velocity_limits, dtype=float)
        self.request = coal.DistanceRequest()
        self.request.enable_signed_distance = True

    # -- geometry ---------------------------------------------------------------

    def _placed(self, q: np.ndarray) -> list[tuple[np.ndarray, np.ndarray, Any]]:
        """Each capsule's world ends and coal placement (FK already run)."""
        out = []
        for _, joint, p0, p1, _, _ in self.capsules:
            m = self.data.oMi[joint]
            a, b = m.act(p0), m.act(p1)
            axis = (b - a) / np.linalg.norm(b - a)
            rot = pin.Quaternion.FromTwoVectors(np.array([0.0, 0.0, 1.0]), axis)
            out.append((a, b, coal.Transform3s(rot.matrix(), (a + b) / 2)))
        return out

    def _distance(self, s1: Any, t1: Any, s2: Any, t2: Any) -> tuple[float, Any, Any]:
        result = coal.DistanceResult()
        d = coal.distance(s1, t1, s2, t2, self.request, result)
        return (
            d,
            np.array(result.getNearestPoint1()),
            np.array(result.getNearestPoint2()),
        )

    def pairs(self, q: np.ndarray) -> list[dict[str, Any]]:
        """Every capsule-obstacle and self pair: distance, witness points, joints.

        Pairs farther than ``law.detection`` by an exact lower bound have
        ``distance`` set to that bound and no witness points.
        """
        self._kinematics(q)
        placed = self._placed(q)
        out = []
        for i, (name, joint, _, _, radius, shape) in enumerate(self.capsules):
            a, b, tf = placed[i]
            centre, half = (a + b) / 2, 0.5 * float(np.linalg.norm(b - a))
            for other, where, bound, obstacle in self.obstacles:
                low = float(np.linalg.norm(centre - where)) - half - radius - bound
                if low > self.law.detection:
                    out.append({"pair": (name, other), "distance": low, "joints": None})
                    continue
                d, w1, w2 = self._distance(
                    shape, tf, obstacle, coal.Transform3s(np.eye(3), where)
                )
                out.append(
                    {
                        "pair": (name, other),
                        "distance": d,
                        "points": (w1, w2),
                        "joints": (joint, 0),
                    }
                )
        for i, j, allowance in self.self_pairs:
            (n1, j1, *_, s1), (n2, j2, *_, s2) = self.capsules[i], self.capsules[j]
            d, w1, w2 = self._distance(s1, placed[i][2], s2, placed[j][2])
            out.append(
                {
                    "pair": (n1, n2),
                    "distance": d + allowance,  # as qpslide's record of the pair
                    "points": (w1, w2),
                    "joints": (j1, j2),
                }
            )
        return out

    # -- the exact sliding velocity ---------------------------------------------

    def _point_jacobian(self, joint: int, point: np.ndarray) -> np.ndarray:
        """3 x nv Jacobian of a point fixed to ``joint`` (0: the world)."""
        if joint == 0:
            return np.zeros((3, self.model.nv))
        J = pin.getJointJacobian(
            self.model, self.data, joint, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        )
        r = point - self.data.oMi[joint].translation
        return J[:3] - pin.skew(r) @ J[3:]

    def _kinematics(self, q: np.ndarray) -> None:
        """Placements and joint Jacobians at ``q``."""
        pin.computeJointJacobians(self.model, self.data, q)
        pin.updateFramePlacements(self.model, self.data)

    def _ee(self) -> tuple[np.ndarray, np.ndarray]:
        """The end-effector point [m] and its 3 x nv Jacobian (kinematics run)."""
        frame = self.model.frames[self.ee]
        point = self.data.oMf[self.ee].act(self.ee_offset)
        return point, self._point_jacobian(frame.parentJoint, point)

    def rows(
        self, q: np.ndarray, angles: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[dict[str, Any]]]:
        """Joint-space rows ``G qdot >= h`` at ``q``, the end-effector point and
        Jacobian, and the pairs."""
        law = self.law
        pairs = self.pairs(q)
        point, J = self._ee()
        G, h = [], []
        for p in pairs:
            d = p["distance"]
            if p["joints"] is None or d >= law.detection:
                continue
            w1, w2 = p["points"]
            gap = w1 - w2
            norm = float(np.linalg.norm(gap))
            if norm < 1e-12:  # touching: no normal, no row (flagged by clearance)
                continue
            n = gap / norm if d >= 0 else -gap / norm
            j1, j2 = p["joints"]
            g = n @ (self._point_jacobian(j1, w1) - self._point_jacobian(j2, w2))
            G.append(g)
            h.append(damper(d - law.safety, law.gain, law.dt))
        nv = self.model.nv
        for k in range(nv):
            e = np.zeros(nv)
            e[k] = 1.0
            for sign, dist in (
                (1.0, angles[k] - self.lower[k]),
                (-1.0, self.upper[k] - angles[k]),
            ):
                if math.isfinite(dist) and dist < law.joint_margin:
                    G.append(sign * e)
                    h.append(damper(dist, law.joint_gain, law.dt))
            G += [e, -e]
            h += [-self.speeds[k], -self.speeds[k]]
        return np.array(G), np.array(h), point, J, pairs

    def exact_velocity(
        self, q: np.ndarray, angles: np.ndarray, v_user: np.ndarray
    ) -> np.ndarray:
        """The projection of ``v_user`` on the rows at ``q`` [m/s], base frame."""
        G, h, _, J, _ = self.rows(q, angles)
        return project(G, h, J, v_user)

    # -- the verdict ------------------------------------------------------------

    def judge(
        self,
        configurations: Sequence[np.ndarray],
        angles: Sequence[np.ndarray],
        qdots: Sequence[np.ndarray],
        v_users: Sequence[np.ndarray],
    ) -> dict[str, Any]:
        """The metrics and flags of one trajectory (module docstring).

        Args:
            configurations: Pinocchio configurations, one per tick (and the
                last one, after the last tick).
            angles: The joint angles of the same, shape (ticks + 1, nv).
            qdots: The joint velocities each tick commanded, (ticks, nv).
            v_users: The user's velocity of each tick, (ticks, 3).
        """
        law = self.law
        tracking, sliding, along, asked = [], [], 0.0, 0.0
        clearance, self_clearance = math.inf, math.inf
        flags: list[str] = []
        positions, near = [], 0
        for k, (q, a) in enumerate(zip(configurations, angles, strict=True)):
            G, h, point, J, pairs = self.rows(q, np.asarray(a))
            positions.append(point)
            near = max(near, sum(p["distance"] < law.detection for p in pairs))
            for p in pairs:
                d = p["distance"]
                is_self = p["joints"] is not None and p["joints"][1] != 0
                if is_self:
                    self_clearance = min(self_clearance, d)
                else:
                    clearance = min(clearance, d)
                if d < 0:
                    flags.append(
                        f"tick {k}: {p['pair'][0]} inside {p['pair'][1]} "
                        f"({d * 1e3:.1f} mm)"
                    )
                elif d < law.safety - law.tolerance:
                    flags.append(
                        f"tick {k}: {p['pair'][0]} - {p['pair'][1]} at "
                        f"{d * 1e3:.2f} mm, below the safety distance"
                    )
            outside = (a < self.lower - 1e-9) | (a > self.upper + 1e-9)
            if outside.any():
                flags.append(
                    f"tick {k}: joint {int(np.argmax(outside)) + 1} beyond its limit"
                )
            if k == len(qdots):
                break
            qdot, v_u = np.asarray(qdots[k]), np.asarray(v_users[k], dtype=float)
            over = np.abs(qdot) > self.speeds * (1 + 1e-9)
            if over.any():
                flags.append(
                    f"tick {k}: joint {int(np.argmax(over)) + 1} at "
                    f"{abs(qdot[int(np.argmax(over))]):.3f} rad/s, over its limit"
                )
            v = J @ qdot
            tracking.append(float(np.linalg.norm(v - v_u)))
            sliding.append(float(np.linalg.norm(v - project(G, h, J, v_u))))
            speed = float(np.linalg.norm(v_u))
            if speed > 0:
                along += float(v @ v_u) / speed * law.dt
                asked += speed * law.dt
        return {
            "ticks": len(qdots),
            "tracking_error_mean": float(np.mean(tracking)) if tracking else None,
            "tracking_error_max": max(tracking, default=None),
            "sliding_error_median": float(np.median(sliding)) if sliding else None,
            "sliding_error_max": max(sliding, default=None),
            "sliding_progress": along / asked if asked else None,
            "min_clearance": clearance,
            "min_self_clearance": self_clearance,
            "most_pairs_within_detection": int(near),
            "max_joint_speed": float(np.abs(np.asarray(qdots)).max())
            if len(qdots)
            else 0.0,
            **self.joint_speed_use(qdots),
            "flags": flags,
            "positions": np.array(positions),
        }

    def joint_speed_use(self, qdots: Sequence[np.ndarray]) -> dict[str, int]:
        """How much of the joint speed limits a trajectory spends.

        ``fast_ticks``: ticks with a joint above :data:`FAST` of its speed
        limit; ``sign_flips``: summed over the joints, the ticks whose joint
        speed above :data:`FLIP_SPEED` [rad/s] has the opposite sign of the
        tick before (a wrist turned back and forth).
        """
        qd = np.asarray(qdots, dtype=float).reshape(len(qdots), -1)
        if not len(qd):
            return {"fast_ticks": 0, "sign_flips": 0}
        fast = int((np.abs(qd) > FAST * self.speeds).any(axis=1).sum())
        flips = (np.sign(qd[1:]) * np.sign(qd[:-1]) < 0) & (np.abs(qd[1:]) > FLIP_SPEED)
        return {"fast_ticks": fast, "sign_flips": int(flips.sum())}


def damper(excess: float, gain: float, dt: float) -> float:
    """The row's bound on a clearance's rate for a clearance ``excess`` above its
    limit: ``max(-gain excess, -excess / dt)``, and 0 once below it (no
    further approach; how a library pushes back out is not judged)."""
    return max(-gain * excess, -excess / dt) if excess > 0 else 0.0


def project(
    G: np.ndarray, h: np.ndarray, J: np.ndarray, v_user: np.ndarray
) -> np.ndarray:
    """The reachable velocity closest to ``v_u`` that the rows allow, by daqp.

    ``v = J qdot`` with ``min |J qdot - v_u|^2`` subject to ``G qdot >= h``: for
    a square ``J`` (nv = 3) solved in end-effector space (``min |v - v_u|^2``,
    ``G J^-1 v >= h``, unit rows); for a redundant arm in joint space, with a
    1e-9 regularisation that only picks the joint velocity, not ``v``.

    Args:
        G: Joint-space rows, shape (m, nv).
        h: Their bounds, shape (m,).
        J: The end-effector Jacobian, shape (3, nv).
        v_user: The user's velocity [m/s], shape (3,).

    Raises:
        RuntimeError: daqp found no solution.
    """
    v_user = np.asarray(v_user, dtype=float)
    square = J.shape[1] == 3
    A = G @ np.linalg.inv(J) if square else G
    scale = np.linalg.norm(A, axis=1)
    A, lower = np.ascontiguousarray(A / scale[:, None]), h / scale
    H = np.eye(3) if square else J.T @ J + 1e-9 * np.eye(J.shape[1])
    x, _, flag, _ = daqp.solve(
        np.ascontiguousarray(H),
        -v_user if square else -(J.T @ v_user),
        A,
        np.full(len(lower), 1e30),
        lower,
        np.zeros(len(lower), dtype=np.int32),
    )
    if flag < 1:
        raise RuntimeError(f"daqp exit flag {flag}")
    return np.asarray(x) if square else J @ np.asarray(x)
