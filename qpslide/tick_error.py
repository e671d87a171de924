r"""The second-order error of a control tick, per capsule and self pair.

The rows of a tick are first-order: with constant joint rates :math:`\dot q`
they are exact along the tangent of each point's path. A point :math:`x` of a
capsule :math:`c` leaves that tangent, in a tick :math:`\Delta t`, by at most
:math:`e_c = \tfrac12 A_c \Delta t^2` with (serial chain, revolute joints:
:math:`\partial^2 x / \partial q_j \partial q_k = z_j \times (z_k \times
(x - o_k))` for :math:`j` before :math:`k`, of norm at most the lever of the
joint nearer the point)

.. math::  A_c = \sum_{j,k} |\dot q_j|\,|\dot q_k| \min(L_{j,c}, L_{k,c})
           \qquad [\mathrm{m/s^2}],

:math:`L_{k,c}` a bound on the distance of any point of :math:`c` from joint
:math:`k`'s origin in every configuration: the capsule's reach from its own
joint plus the lengths of the links between (:func:`chain_levers`), so the
wrist joints have short levers. :math:`A_c` also bounds how fast the speed of a
point of :math:`c` changes during the tick.

A self pair :math:`(a, b)`: its rows watch :math:`a`'s points in :math:`b`'s
frame, which only the joints on the path between the two links move (up
:math:`a`'s chain to their common parent, down :math:`b`'s side); the same sum
over those joints, with levers measured along the path, bounds that error.

Only a capsule with a proximity record within the detection distance
:math:`d_i` needs the bound (any other is at least :math:`d_i` away, and the
displacement bound of :mod:`qpslide.tick_bounds` covers it), and only as much
as its record's clearance needs: :meth:`TickError.watched` gives each watched
body the error :math:`\bar e` it may make without its clearance going below
:math:`d_s - E` (``max_tick_error``, the documented gap), which is large far
from the safety distance. :meth:`TickError.excess` says by how much a joint
velocity exceeds it, and :meth:`TickError.speed_caps` gives joint speed caps
:math:`c_k \le w_k` within which no joint velocity does. The joints' speed
rows of the tick are narrowed to them
(:mod:`qpslide.limitations.joint_velocity_limits`), so the exact projection
itself gives up what would need the arm to spin, and the tick keeps the rest
unscaled.

A robot with a prismatic joint has no levers here (:func:`chain_levers` returns
``None``): its ticks keep the configuration-free bound of
:mod:`qpslide.tick_bounds`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from qpslide.capsule import Capsule
from qpslide.kinematics import KinematicState
from qpslide.limitations.activation import Activation
from qpslide.proximity import Proximity
from qpslide.robot import Robot

#: ((dof, lever) sorted by lever, largest first) of one capsule or pair.
Levers = tuple[tuple[int, float], ...]


def chain_levers(
    robot: Robot,
) -> tuple[list[dict[int, float]], list[float], list[int]] | None:
    r"""For each capsule, :math:`L_{k,c}` [m] of every joint that moves it.

    :math:`L_{k,c}` bounds :math:`\|x - o_k\|` for every point :math:`x` of the
    capsule in every configuration: its reach :math:`\max(\|p_0\|, \|p_1\|)
    + r` from its own joint's origin, plus :math:`\|o_i - o_{\mathrm{parent}
    (i)}\|` for each joint :math:`i` between (constant on a revolute chain).

    Returns:
        ``(levers, reaches, joints)``: per capsule (``robot.capsules``' order)
        a map dof → :math:`L_{k,c}`, its reach from its own joint [m] and the
        Pinocchio joint carrying it; ``None`` for a robot with a prismatic
        joint (module docstring).
    """
    model = robot.model
    if any(not jm.shortname().startswith("JointModelR") for jm in model.joints[1:]):
        return None
    joints = [robot._layout.link_joints[c.name] for c in robot.capsules]
    out, reaches = [], []
    for capsule, joint in zip(robot.capsules, joints, strict=True):
        reach = max(_length(capsule.p0), _length(capsule.p1)) + float(capsule.radius)
        levers, chain, length = {}, joint, reach
        while chain > 0:
            levers[model.joints[chain].idx_v] = length
            length += _link(robot, chain)
            chain = model.parents[chain]
        out.append(levers)
        reaches.append(reach)
    return out, reaches, joints


def _path_levers(
    robot: Robot,
    capsule: Capsule,
    levers: dict[int, float],
    reach: float,
    a: int,
    b: int,
) -> Levers:
    r"""Levers of the points of a capsule on joint ``a`` seen from joint ``b``'s link.

    The joints on the path between the two links move one relative to the
    other: ``a``'s chain up to their common parent :math:`c` (``levers``),
    then ``b``'s side down from :math:`c`, each lever a bound on the distance
    from the point to that joint's origin along the path.
    """
    model = robot.model
    up_a = list(model.supports[a])[1:]  # the joints root .. a
    up_b = list(model.supports[b])[1:]
    common = 0
    for x, y in zip(up_a, up_b, strict=False):
        if x != y:
            break
        common = x
    shared = set(up_a) & set(up_b)
    out = {model.joints[j].idx_v: levers[model.joints[j].idx_v] for j in up_a}
    out = {k: v for k, v in out.items() if k not in _dofs(robot, shared)}
    if common == a or a == 0:
        length = reach  # |x - o_c| with c the capsule's own joint (or the base)
    elif common:
        length = levers[model.joints[common].idx_v]
    else:  # the root: through the first joint of a's chain
        length = levers[model.joints[up_a[0]].idx_v] + _link(robot, up_a[0])
    first = True
    for j in up_b:
        if j in shared:
            continue
        if first and (common == a or a == 0):
            # o_j is fixed in the capsule's own frame: its distance is exact
            t = model.jointPlacements[j].translation.tolist()
            length = max(
                _length([x - y for x, y in zip(e, t, strict=True)])
                for e in (capsule.p0.tolist(), capsule.p1.tolist())
            ) + float(capsule.radius)
        else:
            length += _link(robot, j)
        first = False
        out[model.joints[j].idx_v] = length
    return _sorted(out)


def _dofs(robot: Robot, joints: set[int]) -> set[int]:
    return {robot.model.joints[j].idx_v for j in joints}


def _length(point: Sequence[float]) -> float:
    return math.sqrt(sum(float(x) ** 2 for x in point))


def _link(robot: Robot, joint: int) -> float:
    """``|o_joint - o_parent|`` [m], constant on a revolute chain."""
    return _length(robot.model.jointPlacements[joint].translation.tolist())


def _sorted(levers: dict[int, float]) -> Levers:
    return tuple(sorted(levers.items(), key=lambda item: -item[1]))


def acceleration(qdot: Sequence[float], levers: Levers) -> float:
    r""":math:`A = \sum_{j,k} |\dot q_j| |\dot q_k| \min(L_j, L_k)` [m/s²].

    One pass over the joints sorted by lever, largest first: at joint
    :math:`k` every joint seen before has a lever at least :math:`L_k`.

    Args:
        qdot: nv joint rates [rad/s].
        levers: ``(dof, L)`` pairs, largest lever first.
    """
    total = before = 0.0
    for k, lever in levers:
        x = abs(qdot[k])
        total += x * lever * (x + 2.0 * before)
        before += x
    return total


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
        self.capsules = tuple(_sorted(lv) for lv in levers)
        self.index = {c.name: i for i, c in enumerate(robot.capsules)}
        self._radii = tuple(float(c.radius) for c in robot.capsules)
        self.pairs: dict[tuple[str, str], Levers] = {}
        # A at the speed limits of each body (for the limits last given)
        self._limits: Sequence[float] | None = None
        self._at_limits: dict[Levers, float] = {}
        # watched's last tick ((records, state, dt, answer)) and, per record
        # kind, link and other, its capsule, bodies and whether they share
        self._seen: tuple = (None, None, None, {})
        self._bodies: dict[tuple[bool, str, str], tuple[int, tuple, bool]] = {}
        capsules = robot.capsules
        for a, b in self_pairs:
            ia, ib = self.index[a], self.index[b]
            self.pairs[a, b] = _path_levers(
                robot, capsules[ia], levers[ia], reaches[ia], joints[ia], joints[ib]
            )
            self.pairs[b, a] = _path_levers(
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
                for ex, ey, ez in ((x0, y0, z0), (x1, y1, z1)):
                    h = nx * (ex - qx) + ny * (ey - qy) + nz * (ez - qz) - r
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

        The caps are :math:`c_k = \min(w_k, \kappa / \sqrt{L_k})`,
        :math:`L_k` the longest lever of joint :math:`k` over the bodies whose
        bound the limits would break (a joint that moves none keeps
        :math:`w_k`), with the largest :math:`\kappa` that keeps them all
        (bisection, 30 steps): a wrist joint, of short levers, keeps more of its
        speed than a shoulder joint. :math:`A` is non-decreasing in
        :math:`\kappa` (in floating point too), so a body is evaluated only at
        the middles its earlier answers leave open, first just around its own
        threshold (:func:`_threshold`): the caps of the plain bisection, bit
        for bit, from 2-3 evaluations instead of 30.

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
        lever = [0.0] * len(limits)
        for lv, _ in tight:
            for k, length in lv:
                lever[k] = max(lever[k], length)
        roots = [math.sqrt(x) for x in lever]

        def capped(kappa: float) -> list[float]:
            return [
                w if r == 0.0 else min(w, kappa / r)
                for w, r in zip(limits, roots, strict=True)
            ]

        # What each body is known to keep: acceleration(capped(kappa), lv) is
        # non-decreasing in kappa in floating point too (every operation is
        # on non-negative floats, and rounding is monotone), so a body that
        # kept its budget at some kappa keeps it below, one that broke it
        # breaks it above. Each body is first tried just below and just above
        # its own threshold as the segment-wise quadratic puts it
        # (_threshold): the bisection then meets the same answers at the same
        # middles without evaluating them, except the few within 1e-10 of a
        # threshold. The answer never depends on the estimate (a poor one is
        # only slower); the UR5's wall push: 30 evaluations -> 2-3, ~75 ->
        # ~20 us a capped tick.
        bodies = []  # [levers, budget, kept up to, broken from]
        for lv, budget in tight:
            body = [lv, budget, -math.inf, math.inf]
            kappa = _threshold(lv, limits, roots, budget)
            if kappa is not None:
                for point in (kappa * (1.0 - 1e-10), kappa * (1.0 + 1e-10)):
                    _judge(body, point, capped(point))
            bodies.append(body)
        low, high = 0.0, max(w * r for w, r in zip(limits, roots, strict=True))
        # every body keeps its budget up to `kept`, one breaks it from `broken`
        kept = min(body[2] for body in bodies)
        broken = min(body[3] for body in bodies)
        for _ in range(30):
            middle = 0.5 * (low + high)
            if middle <= kept:
                keeps = True
            elif middle >= broken:
                keeps = False
            else:
                caps, keeps = None, True
                for body in bodies:
                    if middle <= body[2]:
                        continue
                    if middle >= body[3]:
                        keeps = False
                        continue
                    if caps is None:
                        caps = capped(middle)
                    keeps = _judge(body, middle, caps) and keeps
                kept = min(body[2] for body in bodies)
                broken = min(body[3] for body in bodies)
            if keeps:
                low = middle
            else:
                high = middle
        return tuple(capped(low))


def _judge(body: list, kappa: float, caps: Sequence[float]) -> bool:
    """Whether ``caps`` (at ``kappa``) keep the body's budget; noted in ``body``."""
    if acceleration(caps, body[0]) <= body[1]:
        body[2] = max(body[2], kappa)
        return True
    body[3] = min(body[3], kappa)
    return False


def _threshold(
    levers: Levers, limits: Sequence[float], roots: Sequence[float], budget: float
) -> float | None:
    r"""An estimate of the :math:`\kappa` at which a body's :math:`A` meets ``budget``.

    With :math:`x_k = \min(w_k, \kappa / r_k)`, :math:`A(\kappa)` is a
    quadratic on each interval of :math:`\kappa` where the same joints are
    capped: on the current one, with :math:`x_k = a_k \kappa + c_k` and
    :math:`S = P \kappa + Q` the joints before, each term :math:`L_k x_k
    (x_k + 2 S)` adds to its coefficients; its root moves to the next
    interval until it stays in its own (at most one move a joint).

    Returns:
        :math:`\kappa` [rad/s m^½], or ``None`` (no root found; the caller
        then bisects without it).
    """
    kappa = max(w * r for w, r in zip(limits, roots, strict=True)) * 0.5
    for _ in range(len(levers) + 2):
        a2 = a1 = a0 = p = q = 0.0
        pattern = []
        for k, length in levers:
            w, r = limits[k], roots[k]
            capped = r > 0.0 and kappa < w * r
            pattern.append(capped)
            a, c = (1.0 / r, 0.0) if capped else (0.0, w)
            a2 += length * a * (a + 2.0 * p)
            a1 += length * (a * (c + 2.0 * q) + c * (a + 2.0 * p))
            a0 += length * c * (c + 2.0 * q)
            p += a
            q += c
        if a2 > 0.0:
            disc = a1 * a1 - 4.0 * a2 * (a0 - budget)
            if disc < 0.0:
                return None
            root = (math.sqrt(disc) - a1) / (2.0 * a2)
        elif a1 > 0.0:
            root = (budget - a0) / a1
        else:
            return None
        if not root >= 0.0:
            return None
        same = all(
            (roots[k] > 0.0 and root < limits[k] * roots[k]) == capped
            for (k, _), capped in zip(levers, pattern, strict=True)
        )
        kappa = root
        if same:
            break
    return kappa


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


__all__ = ["Levers", "TickError", "acceleration", "chain_levers", "tick_error_model"]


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
