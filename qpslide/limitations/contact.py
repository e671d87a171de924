r"""Obstacles, protection zones and self-collision as end-effector rows (eq. 8).

For a proximity record (see :mod:`qpslide.proximity`) between a link and another
object, with witness point :math:`P` on the link, unit normal :math:`n` (base
frame, from the other object toward the link) and signed distance :math:`d`
[m], the distance changes to first order as

.. math::  \dot d = n^T (v_P - v_{P'}),

:math:`P'` the witness point on the other object. For self-collision
:math:`P'` is on the second link. An obstacle or zone moves rigidly
(:attr:`~qpslide.proximity.Proximity.motion`: :math:`v_{P'} = v_o + \omega
\times (P' - c)`, zero when still); the rows' left side is the link's own
rate :math:`n^T v_P`, and the activation's bound on the *relative* rate moves
to the offset: :math:`n^T v_P \ge b(d) + n^T v_{P'}`. An object coming at the
link (:math:`n^T v_{P'} > 0`) makes the offset positive even outside the
safety distance: the arm gives way with a zero command, by as much as the
activation asks of the relative rate (with ``"paper"``, at the object's
speed along :math:`n`). With
:math:`v_P = J_P \dot\theta` (:math:`J_P` the point Jacobian, shape (3, nv)) and
:math:`\dot\theta = J^{-1} v` (end-effector velocity :math:`v` [m/s]):

.. math::  \dot d = a^T v, \qquad a = (J_P J^{-1})^T n \quad \text{(eq. 8)},
           \qquad a = ((J_P - J_{P'}) J^{-1})^T n \quad \text{(self)}.

The row is :math:`a^T v \ge b(d)` with :math:`b` from the
:class:`~qpslide.limitations.activation.Activation` (``a`` dimensionless,
``b`` [m/s]).

The whole capsule, not one point. A link is a capsule: a segment
:math:`[e_0, e_1]` [m] swept by a ball of radius :math:`r`; the record's witness
:math:`P` is one point of it, and a capsule lying parallel to a surface could
cross it at its other end. The other object is convex (obstacles, zone
half-spaces and capsules all are), so it lies behind its supporting plane
through :math:`P'` with normal :math:`n`, and the distance of every point of the
capsule is at least its distance to that plane. That plane distance is linear
along the segment, so it is smallest at an end: each end :math:`e_k` whose
plane distance :math:`h_k = n^T (e_k - P') - r` is below :math:`d_i` (and which
is not the witness's own end) adds the row

.. math::  n^T (J_{e_k} - J'_{e_k})\, J^{-1} v \ \ge\ b(h_k),

:math:`J'_{e_k}` the Jacobian of the point :math:`e_k` moving with the other
object (zero for obstacles and zones; the second link for a self pair, so that
the plane moves with it), labelled ``"... (end k)"``. With the witness row, the
capsule's whole segment then keeps the activation's guarantee to first order.
A penetrating record (:math:`d < 0`) has no supporting plane and adds no end
rows; its witness row leads it out.

Immobile points. A point of a link that no joint moves (the base capsule) has
:math:`J_P = 0`, so :math:`a = 0`: no end-effector velocity changes its
distance and the row is dropped (:class:`~qpslide.limitations.Rows`). If it was
violated (:math:`b > 0`, e.g. the base capsule, which reaches 2.3 cm below the
base plane on the JACO, against a floor zone at z = 0) the violation is
unavoidable and its label is reported in ``Rows.unavoidable``: exclude such pairs
with ``ignore`` (e.g. ``ignore=[("j2s6s200_link_base", "*")]``).

Self pairs that are always near. Some self pairs of a loaded robot are within
the detection distance in every configuration of
:mod:`qpslide.self_collision`'s sweep (``farthest`` plus the pair's allowance
below :math:`d_i`: the UR5's ``forearm_link`` / ``wrist_2_link``, jaco6's wrist
pairs, the Panda's ``panda_link2`` / ``panda_link4``). With the ``"paper"``
activation their rows would say :math:`b = 0` everywhere, forbidding any
approach of the two links anywhere in the joint space (three of them at the
UR5's home leave a plain upward push no joint velocity). Their rows are the
``"damper"``'s of the same distances and gain: the approach slows to zero at
the safety distance instead, which keeps the same guarantee.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterable

import numpy as np

from qpslide import checks
from qpslide.errors import InvalidInputError
from qpslide.kinematics import KinematicState
from qpslide.limitations import Rows, TickInput
from qpslide.limitations.activation import Activation
from qpslide.proximity import rigid_velocity
from qpslide.robot import Robot


def contact_label(kind: str, link: str, other: str) -> str:
    """Label of a contact row: ``"obstacle box0 @ link"``, ``"self a/b"`` ..."""
    if kind == "self":
        return f"self {link}/{other}"
    return f"{kind} {other} @ {link}"


class ContactLimitation:
    """Rows of every proximity record of the tick (obstacles, zones, self pairs).

    Args:
        robot: The robot whose capsules the records name.
        activation: The offset rule; its ``detection_distance`` should be the one
            the proximity step used (records farther away are ignored anyway).
        ignore: ``(link, other)`` pairs whose records are skipped; ``other`` may
            be ``"*"`` (every obstacle, zone and self partner of ``link``).

    Raises:
        InvalidInputError: ``ignore`` names a link that is not a capsule.
    """

    def __init__(
        self,
        robot: Robot,
        activation: Activation,
        ignore: Iterable[tuple[str, str]] = (),
    ) -> None:
        self.activation = activation
        names = [c.name for c in robot.capsules]
        self._index = {name: i for i, name in enumerate(names)}
        pairs = set()
        for link, other in checks.pairs("ignore", ignore):
            if link not in self._index:
                raise InvalidInputError(
                    "ignore", f"{link!r} is not a capsule of {robot.name!r}: {names}"
                )
            pairs.add((link, other))
        self.ignore = frozenset(pairs)
        self._ignored_links = frozenset(lk for lk, other in pairs if other == "*")
        self._radii = [float(c.radius) for c in robot.capsules]
        self._near = _always_near(robot, activation)  # (capsule, other) indices
        self._damper = dataclasses.replace(activation, mode="damper")
        #: The same distances and gain as a damper (what a moving object's
        #: overrun is judged by, and the always-near self pairs' rows).
        self.damper = self._damper
        # (kind, link, other) -> (capsule, other capsule or None, label, the
        # labels of its ends' rows)
        self._pairs: dict[
            tuple[str, str, str], tuple[int, int | None, str, tuple[str, str]]
        ] = {}

    def skips(self, link: str, other: str, kind: str = "") -> bool:
        """True when records of ``link`` against ``other`` are ignored.

        A self pair (``kind="self"``) is one pair whichever capsule a record
        names first: ``(a, "*")`` and ``(a, b)`` also skip the record of ``b``
        against ``a``.
        """
        ignored = self._ignored_links
        if link in ignored or (link, other) in self.ignore:
            return True
        return kind == "self" and (other in ignored or (other, link) in self.ignore)

    def _pair(
        self, kind: str, link: str, other: str
    ) -> tuple[int, int | None, str, tuple[str, str]]:
        """``(capsule, other capsule or None, label, end labels)`` of a record.

        Kept: a tick formats no label.

        Raises:
            InvalidInputError: ``link`` (or a self pair's ``other``) is not a
                capsule of the robot.
        """
        key = (kind, link, other)
        pair = self._pairs.get(key)
        if pair is None:
            try:
                c = self._index[link]
                c_other = self._index[other] if kind == "self" else None
            except KeyError as err:
                raise InvalidInputError(
                    "proximities", f"record names {err} which is not a robot capsule"
                ) from None
            label = contact_label(kind, link, other)
            ends = (f"{label} (end 0)", f"{label} (end 1)")
            pair = self._pairs[key] = (c, c_other, label, ends)
        return pair

    def rows(self, tick: TickInput) -> Rows:
        """One row per record with ``distance < detection_distance`` (eq. 8).

        The row is :math:`a = M^T J_P^T n` (:math:`M` = ``tick.
        jacobian_inverse``): :math:`(J_P J^{-1})^T n` in end-effector
        velocities, :math:`J_P^T n` in joint space.

        Args:
            tick: The tick's kinematics, :math:`M` and proximity records.

        Returns:
            The rows, in the order of the records.

        Raises:
            InvalidInputError: A record names a link that is not a capsule.
        """
        d_i = self.activation.detection_distance
        records = [p for p in tick.proximities if p.distance < d_i]
        if self.ignore:
            records = [p for p in records if not self.skips(p.link, p.other, p.kind)]
        if not records:
            return Rows.empty()
        pairs = [self._pair(p.kind, p.link, p.other) for p in records]
        items = [
            (c, o, label, p.coordinates, p.distance)
            for (c, o, label, _), p in zip(pairs, records, strict=True)
        ]
        ends = [pair[3] for pair in pairs]
        items += _end_items(items, ends, tick.state.segments, self._radii, d_i)
        labels = [item[2] for item in items]
        state, offset, dt = tick.state, self.activation.offset, tick.dt
        near, damped = self._near, self._damper.offset
        # a self pair within d_i everywhere is damped (module docstring; only
        # with "paper": else no pair is)
        if near:
            offsets = [
                (damped if (c, o) in near else offset)(d, dt) for c, o, _, _, d in items
            ]
        else:
            offsets = [offset(item[4], dt) for item in items]
        if any(p.motion is not None for p in records):
            offsets = _relative(offsets, items, records)
        if isinstance(state, KinematicState) and tick.joint_space:
            # Python floats: g = J_P^T n from data.J, arrays at the end (the
            # joint-space solver reads arrays)
            normals = _joint_normals(items, state.world_jacobian, state.capsule_masks)
            return Rows.build(normals, offsets, labels)
        if isinstance(state, KinematicState):
            # Python floats: a = (n^T J_P) M, J_P from data.J (the numpy calls
            # would cost more than the arithmetic at these sizes)
            normals = _end_effector_normals(
                items,
                state.columns,
                state.capsule_mask_rows,
                tick.jacobian_inverse_rows,
            )
            return Rows.of_floats(normals, offsets, labels)
        idx = [c for c, _, _, _, _ in items]
        selves = [k for k, item in enumerate(items) if item[1] is not None]
        coords = np.array([item[3] for item in items]).reshape(-1, 3, 3)
        jac = state.capsule_point_jacobians(idx, coords[:, 0])  # (m, 3, nv)
        if selves:
            other_idx = [items[k][1] for k in selves]
            jac[selves] -= state.capsule_point_jacobians(other_idx, coords[selves, 1])
        w = np.matmul(coords[:, 2:3], jac)[:, 0]  # n^T J_P, (m, nv)
        a = w @ tick.jacobian_inverse  # (m, 3)
        return Rows.build(a, np.array(offsets), labels)


def _relative(offsets, items, records):  # type: ignore[no-untyped-def]
    r"""The offsets of the rows of moving objects, on the relative rate.

    The activation bounds :math:`\dot d = n^T (v_P - v_{P'})` (module
    docstring); the row's left side is :math:`n^T v_P`, so its offset is
    :math:`b(d) + n^T v_{P'}`, :math:`v_{P'}` the other object's rigid velocity
    at the item's other point (for a capsule end, at the end's point: the
    supporting plane moves rigidly with the object, and the rate of a point's
    distance to it is :math:`n^T (v_e - v_{rigid}(e))`).

    Args:
        offsets: :math:`b(d)` of each item [m/s].
        items: The witness items, then the end items (:func:`_end_items`).
        records: The records of the witness items, in order.

    Returns:
        The offsets [m/s], one an item.
    """
    motions = {}
    for item, record in zip(items, records, strict=False):
        if record.motion is not None:
            motions[item[2]] = record.motion
    out = list(offsets)
    for i, (_, _, label, coords, _) in enumerate(items):
        motion = motions.get(label.partition(" (end ")[0])
        if motion is not None:
            vx, vy, vz = rigid_velocity(motion, coords[3:6])
            out[i] += coords[6] * vx + coords[7] * vy + coords[8] * vz
    return out


def _joint_normals(items, jacobian, masks):  # type: ignore[no-untyped-def]
    r"""The joint-space rows :math:`g = J_P^T n` of the items, shape (m, nv).

    Column k is :meth:`~qpslide.kinematics.KinematicState.normal_jacobian`'s,
    :math:`(n \cdot v_k + (p \times n) \cdot ω_k)` times the capsule's mask:
    the items' 6-vectors :math:`(n, p \times n)` on Python floats, and those of
    the self pairs' other points after them, then one product with ``data.J``
    and one with the masks; a self pair's other point, its own row, is
    subtracted (the joint-space solver reads arrays). The 6-vectors stay on
    floats: one array operation for all the items' crosses and end points
    was measured slower at these sizes (UR5, ~17 items: 87 against 47 us for
    the whole contact rows), numpy's cost a call being the arithmetic's.

    Args:
        items: As :func:`_end_effector_normals`.
        jacobian: ``data.J``, shape (6, nv) (``KinematicState.world_jacobian``).
        masks: Each capsule's support mask, shape (K, nv) (0 or 1).

    Returns:
        The rows, float64, shape (m, nv).
    """
    moments: list[float] = []  # 6 floats an item, then 6 a self partner
    others: list[float] = []
    capsules, selves, other_capsules = [], [], []
    for k, (c, c_other, _, coords, _) in enumerate(items):
        px, py, pz, qx, qy, qz, nx, ny, nz = coords
        moments += (nx, ny, nz, py * nz - pz * ny, pz * nx - px * nz, px * ny - py * nx)
        capsules.append(c)
        if c_other is not None:
            selves.append(k)
            ox, oy, oz = qy * nz - qz * ny, qz * nx - qx * nz, qx * ny - qy * nx
            others += (nx, ny, nz, ox, oy, oz)
            other_capsules.append(c_other)
    m = len(capsules)
    count = m + len(other_capsules)
    # the items' rows, then their self partners' (one product each); a flat
    # list read by fromiter and the masks taken by index: 8 -> 3 and 3.7 ->
    # 1.7 us against np.array of 6-tuples and fancy indexing (25 rows)
    moments += others
    rows = np.fromiter(moments, float, 6 * count).reshape(count, 6) @ jacobian
    rows *= masks.take(capsules + other_capsules, axis=0)
    normals = rows[:m]
    if selves:
        normals[selves] -= rows[m:]
    return normals


def _end_effector_normals(items, columns, masks, inverse):  # type: ignore[no-untyped-def]
    r"""The rows :math:`a = M^T J_P^T n` of the items, on Python floats.

    Column k of :math:`n^T J_P` is :math:`(n \cdot v_k + (p \times n) \cdot
    ω_k) M_{jk}` (:meth:`~qpslide.kinematics.KinematicState.normal_jacobian`,
    the same arithmetic in the same order); it is accumulated into :math:`a`
    as it is formed, one loop over the joints a row (a self pair's other
    point, its column subtracted, in the same loop), not a list of columns
    and a second loop (jaco3's contact rows 28 -> 22 us).

    Args:
        items: ``(capsule, other capsule or None, label, coordinates,
            distance)``, coordinates the point, other point and normal (9
            floats).
        columns: ``data.J``'s columns ``(v_O, ω)``, nv tuples of 6 floats.
        masks: Each capsule's support mask, nv floats (0 or 1) a capsule.
        inverse: :math:`M` as nv rows of 3 floats.

    Returns:
        One ``(ax, ay, az)`` an item.
    """
    normals = []
    for c, c_other, _, coords, _ in items:
        px, py, pz, qx, qy, qz, nx, ny, nz = coords
        cx, cy, cz = py * nz - pz * ny, pz * nx - px * nz, px * ny - py * nx
        ax = ay = az = 0.0
        if c_other is None:
            for (vx, vy, vz, wx, wy, wz), k, (r0, r1, r2) in zip(
                columns, masks[c], inverse, strict=True
            ):
                wk = (nx * vx + ny * vy + nz * vz + cx * wx + cy * wy + cz * wz) * k
                ax += wk * r0
                ay += wk * r1
                az += wk * r2
        else:  # minus the other capsule's point velocity
            ox, oy, oz = qy * nz - qz * ny, qz * nx - qx * nz, qx * ny - qy * nx
            for (vx, vy, vz, wx, wy, wz), k, h, (r0, r1, r2) in zip(
                columns, masks[c], masks[c_other], inverse, strict=True
            ):
                mine = (nx * vx + ny * vy + nz * vz + cx * wx + cy * wy + cz * wz) * k
                theirs = (nx * vx + ny * vy + nz * vz + ox * wx + oy * wy + oz * wz) * h
                wk = mine - theirs
                ax += wk * r0
                ay += wk * r1
                az += wk * r2
        normals.append((ax, ay, az))
    return normals


def _always_near(robot: Robot, activation: Activation) -> frozenset[tuple[int, int]]:
    """Self pairs within ``d_i`` everywhere (module docstring), as index pairs.

    Empty unless the activation is ``"paper"`` and ``robot.pair_selection``
    swept the pairs.
    """
    selection = robot.pair_selection
    if activation.mode != "paper" or selection is None:
        return frozenset()
    index = {c.name: i for i, c in enumerate(robot.capsules)}
    d_i = activation.detection_distance
    out = set()
    for pair, farthest in selection.farthest.items():
        if farthest + selection.allowances.get(pair, 0.0) < d_i:
            i, j = index[pair[0]], index[pair[1]]
            out.update(((i, j), (j, i)))
    return frozenset(out)


#: An end closer than this to the witness's segment point [m] is the witness's
#: own end: its row would repeat the witness row.
SAME_END = 1e-6


def _end_items(items, ends, segments, radii, d_i):  # type: ignore[no-untyped-def]
    """The capsule ends near each record's supporting plane (module docstring).

    Args:
        items: ``(capsule, other capsule or None, label, coordinates, distance)``
            of the records (coordinates: point, other point, normal: 9 floats).
        ends: The labels of each record's end rows, ``(end 0, end 1)``.
        segments: Capsule axis ends ``(x0, y0, z0, x1, y1, z1)`` [m], world.
        radii: Capsule radii [m].
        d_i: Detection distance [m].

    Returns:
        The same kind of items for the ends: point ``e_k - r n`` (on the end's
        ball, nearest the plane), the same point as the other object's point
        (so that a self pair's plane moves with the second link), the record's
        normal and the plane distance :math:`h_k`.
    """
    out = []
    for (c, c_other, _, coords, distance), (end0, end1) in zip(
        items, ends, strict=True
    ):
        if not distance >= 0.0:  # penetration: no supporting plane
            continue
        px, py, pz, qx, qy, qz, nx, ny, nz = coords
        r = radii[c]
        sx, sy, sz = px + r * nx, py + r * ny, pz + r * nz  # witness on the axis
        x0, y0, z0, x1, y1, z1 = segments[c]
        for label, ex, ey, ez in ((end0, x0, y0, z0), (end1, x1, y1, z1)):
            gx, gy, gz = ex - sx, ey - sy, ez - sz
            if gx * gx + gy * gy + gz * gz <= SAME_END * SAME_END:
                continue
            h = nx * (ex - qx) + ny * (ey - qy) + nz * (ez - qz) - r
            if h < d_i:
                point = (ex - r * nx, ey - r * ny, ez - r * nz)
                out.append((c, c_other, label, (*point, *point, nx, ny, nz), h))
    return out


__all__ = ["ContactLimitation", "contact_label"]
