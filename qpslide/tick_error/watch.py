r"""The watch on a tick's second-order error: what each body near contact may err.

Only a capsule with a proximity record within the detection distance
:math:`d_i` needs the bound of :mod:`qpslide.tick_error.levers` (any other is at
least :math:`d_i` away, and the displacement bound of :mod:`qpslide.tick_bounds`
covers it), and only as much as its record's clearance needs:
:meth:`TickError.watched` gives each watched body the error :math:`\bar e` it may
make without its clearance going below :math:`d_s - E` (``max_tick_error``, the
documented gap), which is large far from the safety distance.
:meth:`TickError.excess` says by how much a joint velocity exceeds it, and
:meth:`TickError.speed_caps` gives joint speed caps :math:`c_k \le w_k` within
which no joint velocity does (:mod:`qpslide.tick_error.caps`). The joints' speed
rows of the tick are narrowed to them
(:mod:`qpslide.limitations.joint_velocity_limits`), so the exact projection
itself gives up what would need the arm to spin, and the tick keeps the rest
unscaled.

A robot with a prismatic joint has no levers (:func:`tick_error_model` returns
``None``): its ticks keep the configuration-free bound of
:mod:`qpslide.tick_bounds`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from qpslide.kinematics import KinematicState
from qpslide.limitations.activation import Activation
from qpslide.proximity import Proximity
from qpslide.robot import Robot
from qpslide.tick_error.caps import joint_caps
from qpslide.tick_error.levers import (
    Levers,
    acceleration,
    chain_levers,
    path_levers,
    sorted_levers,
)


class TickError:
    r"""The second-order error of a robot's ticks (module docstring).

    Args:
        robot: A robot of revolute joints.
        self_pairs: The capsule pairs checked for self-collision.
        max_tick_error: :math:`E` [m] > 0, the documented gap.
        activation: The contact limitation's offset rule (its :math:`d_i`,
            :math:`d_s` and :math:`b(d)`).

    Attributes:
        capsules: The levers of each capsule (``robot.capsules``' order).
        pairs: ``(a, b)`` → the levers of ``a``'s points seen from ``b``, both
            orders of every self pair.
        index: Capsule name → its position.
        max_tick_error: :math:`E` [m].
        activation: As given.

    Raises:
        ValueError: A robot with a prismatic joint (check :func:`chain_levers`
            first).
    """

    def __init__(
        self,
        robot: Robot,
        self_pairs: Sequence[tuple[str, str]],
        max_tick_error: float,
        activation: Activation,
    ) -> None:
        chains = chain_levers(robot)
        if chains is None:
            raise ValueError("a robot with a prismatic joint has no levers")
        levers, reaches, joints = chains
        self.max_tick_error = max_tick_error
        self.activation = activation
        self.capsules = tuple(sorted_levers(lv) for lv in levers)
        self.index = {c.name: i for i, c in enumerate(robot.capsules)}
        self._radii = tuple(float(c.radius) for c in robot.capsules)
        self.pairs: dict[tuple[str, str], Levers] = {}
        # A at the speed limits of each body (for the limits last given)
        self._limits: Sequence[float] | None = None
        self._at_limits: dict[Levers, float] = {}
        # where each body's cap threshold was last found (joint_caps' starts)
        self._starts: dict[Levers, float] = {}
        # watched's last tick ((records, state, dt, answer)) and, per record
        # kind, link and other, its capsule, bodies and whether they share
        self._seen: tuple = (None, None, None, {})
        self._bodies: dict[tuple[bool, str, str], tuple[int, tuple, bool]] = {}
        capsules = robot.capsules
        for a, b in self_pairs:
            ia, ib = self.index[a], self.index[b]
            self.pairs[a, b] = path_levers(
                robot, capsules[ia], levers[ia], reaches[ia], joints[ia], joints[ib]
            )
            self.pairs[b, a] = path_levers(
                robot, capsules[ib], levers[ib], reaches[ib], joints[ib], joints[ia]
            )

    def watched(
        self, records: Sequence[Proximity], state: KinematicState, dt: float
    ) -> dict[Levers, float]:
        r"""Each watched body's levers → the error :math:`\bar e` [m] it may make.

        A record within :math:`d_i` has rows for its witness and for each
        capsule end whose plane distance :math:`h_k` is below :math:`d_i`
        (:mod:`qpslide.limitations.contact`); with :math:`m` the smallest of
        those distances, the rows keep the clearance at least :math:`m +
        \Delta t\, b(m)` to first order (:math:`m + \Delta t\, b(m)` grows
        with :math:`m`), so the clearance stays above :math:`d_s - E` when

        .. math::  e \le \bar e = \max\big(m + \Delta t\, b(m) - (d_s - E),\;
                   \tfrac12 \Delta t\, b(m)\big),

        the second term for a violation deeper than the gap, which then still
        recovers at half its first-order rate. A record far from its safety
        distance allows a large error; only a tick near contact needs the
        bound. A body with several records takes the smallest.

        A moving object's translation adds no error (the relative path of
        two translating points is a straight line, along which the distance
        to a convex set is convex: never below its tangent); a turning one
        leaves its tangent by :math:`\tfrac12 |\omega|^2 \rho\, \Delta t^2`
        (:math:`\rho = |P' - c| + d_i` bounds the radius of the points near
        the link), which is taken off :math:`\bar e`.

        The answer is kept for the next call with the same records (a tuple),
        state and ``dt``: a tick's speed rows and its post-solve bound ask
        once each. It is shared: read it, do not change it.
        """
        seen = self._seen
        if records is seen[0] and state is seen[1] and dt == seen[2]:
            return seen[3]  # the same tick: the rows asked, now the output
        act = self.activation
        d_i, d_s, offset = act.detection_distance, act.safety_distance, act.offset
        floor = d_s - self.max_tick_error
        segments, radii, bodies_of = state.segments, self._radii, self._bodies
        out: dict[Levers, float] = {}
        for p in records:
            m = p.distance
            if not m < d_i:
                continue
            key = (p.kind == "self", p.link, p.other)
            body = bodies_of.get(key)
            if body is None:
                body = bodies_of[key] = self._record_bodies(*key)
            c, bodies, share = body
            if m >= 0.0:  # the ends near the record's supporting plane
                _, _, _, qx, qy, qz, nx, ny, nz = p.coordinates
                x0, y0, z0, x1, y1, z1 = segments[c]
                r = radii[c]
                h = nx * (x0 - qx) + ny * (y0 - qy) + nz * (z0 - qz) - r  # end 0
                if h < m:
                    m = h
                h = nx * (x1 - qx) + ny * (y1 - qy) + nz * (z1 - qz) - r  # end 1
                if h < m:
                    m = h
            b = offset(m, dt)
            allowed = max(m + dt * b - floor, 0.5 * dt * b)
            if p.motion is not None:  # a turning object's own curvature
                allowed -= _turning_error(p, d_i, dt)
            if share:
                allowed *= 0.5
            for lv in bodies:
                if allowed < out.get(lv, math.inf):
                    out[lv] = allowed
        if type(records) is tuple:  # (a list could change before it is asked again)
            self._seen = (records, state, dt, out)
        return out

    def _record_bodies(
        self, self_pair: bool, link: str, other: str
    ) -> tuple[int, tuple[Levers, ...], bool]:
        """``(capsule, bodies, halved)`` of a record of ``link`` (:meth:`watched`)."""
        c = self.index[link]
        if not self_pair:
            return c, (self.capsules[c],), False
        if (link, other) in self.pairs:
            return c, (self.pairs[link, other],), False
        # a pair not given: both capsules' world bounds, halved
        return c, (self.capsules[c], self.capsules[self.index[other]]), True

    def excess(
        self, qdot: Sequence[float], watched: dict[Levers, float], dt: float
    ) -> float:
        r"""The largest :math:`e / \bar e` of the watched bodies (1: just met)."""
        half, worst = 0.5 * dt * dt, 0.0
        for lv, allowed in watched.items():
            e = half * acceleration(qdot, lv)
            if e > 0.0:
                worst = max(worst, e / allowed if allowed > 0.0 else math.inf)
        return worst

    def speed_caps(
        self, limits: Sequence[float], watched: dict[Levers, float], dt: float
    ) -> tuple[float, ...] | None:
        r"""Joint speed caps :math:`c_k \le w_k` that keep every :math:`e \le \bar e`.

        The caps of :func:`~qpslide.tick_error.caps.joint_caps`, for the bodies
        whose bound the limits would break.

        Args:
            limits: :math:`w_k` [rad/s].
            watched: :meth:`watched`'s answer for the tick.
            dt: The tick [s].

        Returns:
            nv caps [rad/s], or ``None`` when the limits already keep it (the
            common tick: nothing near its safety distance).
        """
        if not watched:
            return None
        if limits is not self._limits:
            self._limits, self._at_limits = limits, {}
        at_limits, scale = self._at_limits, 2.0 / (dt * dt)
        tight = []
        for lv, allowed in watched.items():
            a = at_limits.get(lv)
            if a is None:
                a = at_limits[lv] = acceleration(limits, lv)
            if a > allowed * scale:
                tight.append((lv, allowed * scale))
        if not tight:
            return None
        return joint_caps(limits, tight, self._starts)


def tick_error_model(
    robot: Robot,
    self_pairs: Sequence[tuple[str, str]],
    max_tick_error: float,
    activation: Activation,
) -> TickError | None:
    """The robot's :class:`TickError`, ``None`` for a robot with a prismatic joint."""
    if chain_levers(robot) is None:
        return None
    return TickError(robot, self_pairs, max_tick_error, activation)


def _turning_error(record: Proximity, d_i: float, dt: float) -> float:
    r"""How far a turning object's points leave their tangent in ``dt`` [m].

    :math:`\tfrac12 |\omega|^2 \rho\, \Delta t^2`, :math:`\rho = |P' - c| +
    d_i` (:meth:`TickError.watched`); 0 for an object that only translates.
    """
    _, _, _, wx, wy, wz, cx, cy, cz = record.motion
    spin2 = wx * wx + wy * wy + wz * wz
    if spin2 == 0.0:
        return 0.0
    _, _, _, qx, qy, qz = record.coordinates[:6]
    lever = math.sqrt((qx - cx) ** 2 + (qy - cy) ** 2 + (qz - cz) ** 2) + d_i
    return 0.5 * spin2 * lever * dt * dt


__all__ = ["TickError", "tick_error_model"]
