r"""The bounds every control tick obeys after the solve: speeds and how far it moves.

The sliding velocity :math:`v_m` is the exact projection of the user's command on
the tick's rows, all first-order statements about the next tick. Six things
are then bounded by scaling the whole tick by one factor :math:`\alpha \in (0,
1]`, which keeps every row with :math:`b \le 0` satisfied (:math:`a^T \alpha v
\ge \alpha b \ge b`) and slows a recovery (:math:`b > 0`) without reversing it.
Each acts only on a tick that needs it: a free command within ``max_speed`` at
100 Hz meets all of them on every arm of :mod:`qpslide.robots` (tested on
jaco6, UR5, Panda, UR10 and xArm7).

* The end-effector speed, :math:`\alpha \|v_m\| \le V = \max(` ``max_speed,
  max_recovery_speed`` :math:`)`: without a violated limitation
  :math:`\|v_m\| \le \|v_u\| \le` ``max_speed`` already, as the projection on a
  set holding 0 does not lengthen a vector; only a recovery can ask for more.
* Each joint speed, :math:`\alpha |\dot q_k| \le w_k` (the URDF's limits; the
  rows of :mod:`qpslide.limitations.joint_velocity_limits` already hold them
  unless a conflicting recovery was relaxed; a rate above :math:`w_k` by
  rounding only is clipped, not scaled).
* Each joint's travel, :math:`\alpha |\dot q_k|\, \Delta t \le` ``joint_margin``
  for a joint with limits: a joint angle is linear in :math:`\dot q` over the
  tick, so its limit row is exact; it only must not jump across the band it
  watches.
* The tick's displacement. Capsule :math:`c` is moved by the joints of its
  chain; a point :math:`x` of it moves at :math:`\|v_x\| = \|v_O + \omega
  \times x\|` (the capsule's twist :math:`\sum_k \dot q_k S_k` at the world
  origin), at most :math:`s_c = \max(\|v_{e_0}\|, \|v_{e_1}\|) + r\|\omega\|`
  over the capsule at the tick's start, and its speed changes at most at the
  acceleration bound :math:`A_c` of :mod:`qpslide.tick_error`. So no point of
  :math:`c` moves farther than :math:`D_c = s_c \Delta t + \tfrac12 A_c
  \Delta t^2` in the tick. What proximity did not record is at least
  :math:`d_i` away: :math:`D_c \le d_i - d_s` for every capsule (obstacles,
  zones) and :math:`D_a + D_b \le d_i - d_s` for every self pair keep it at
  least :math:`d_s` away. Moving objects come nearer too: the budget is
  :math:`d_i - d_s - W`, :math:`W` the farthest any of them moves in the tick
  (``world`` of :meth:`TickBounds.scaled`).
* The recovery speed: on a tick leaving a violated limitation, :math:`\alpha
  s_c \le` ``max_recovery_speed`` for every capsule (:mod:`qpslide.recovery`).
* The tick's second-order error (:mod:`qpslide.tick_error`): every capsule
  with a proximity record within :math:`d_i`, and every such self pair, leaves
  the tangent its rows are exact on by at most :math:`e = \tfrac12 A \Delta
  t^2 \le \bar e`, the error its record's clearance can spare above
  :math:`d_s - E` (:meth:`TickError.watched
  <qpslide.tick_error.TickError.watched>`, :math:`E` = ``max_tick_error``).
  In joint space the joints' speed rows of such a tick are
  already narrowed to keep it (:meth:`TickError.speed_caps
  <qpslide.tick_error.TickError.speed_caps>`), so this bound only acts when a
  relaxed recovery or the 3-D case asks for more.

The displacement and error bounds are checked first on configuration-free
bounds (:attr:`TickBounds.joints`): :math:`2 \sum_k |\dot q_k| R_k \Delta t
\le d_i - d_s` and :math:`\Omega \Delta t \le` :attr:`TickBounds.max_rotation`,
:math:`\Omega = \sum_k |\dot q_k|` (:math:`R_k`:
:func:`qpslide.kinematics.reach_radii`), which hold on most ticks; only a
tick that fails them reads the capsules' twists. A robot with a prismatic
joint keeps those bounds alone.

The user's command itself is clamped to ``max_speed`` before the solve, in the
task's metric (:meth:`qpslide.task.Task.clamp`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from qpslide.errors import InvalidInputError
from qpslide.kinematics import KinematicState
from qpslide.proximity import Proximity
from qpslide.robot import Robot
from qpslide.tick_error import TickError, acceleration

#: A rate above its joint's limit by at most this share is rounding: clipped.
ROUNDING = 1e-9


class TickBounds:
    r"""The post-solve bounds of one controller (module docstring).

    Args:
        robot: The arm (its capsules, chain and ``reach_radii``).
        limits: :math:`w_k` [rad/s], one per joint.
        max_speed: Largest user speed acted on [m/s].
        max_recovery_speed: Largest end-effector speed a recovery asks [m/s].
        max_displacement: :math:`d_i - d_s` [m].
        joint_margin: The joint limits' detection band [rad].
        max_tick_error: :math:`E` [m], the documented gap.
        self_pairs: The capsule pairs checked for self-collision.
        error: The robot's error model (:func:`qpslide.tick_error.
            tick_error_model`); ``None``: the quick bounds alone.

    Attributes:
        joints: ``(w_k, R_k, label)`` per joint.
        max_rotation: :math:`\theta = \min(` ``joint_margin`` :math:`,
            \sqrt{E/L})` [rad], :math:`L` the longest lever (of a capsule or
            along a self pair's path, at least every :math:`R_k` and 1 m): a
            tick with :math:`\Omega \Delta t \le \theta` and :math:`\sum_k
            |\dot q_k| R_k \Delta t \le (d_i - d_s)/2` meets the displacement
            and error bounds whatever the configuration (the quick test).
        error: The second-order error model
            (:class:`~qpslide.tick_error.TickError`), ``None`` for a robot with
            a prismatic joint.
        max_recovery_speed: :math:`V_r` [m/s].

    Raises:
        InvalidInputError: A reach radius that is not finite (a prismatic joint
            without limits).
    """

    def __init__(
        self,
        robot: Robot,
        limits: Sequence[float],
        *,
        max_speed: float,
        max_recovery_speed: float,
        max_displacement: float,
        joint_margin: float,
        max_tick_error: float,
        self_pairs: Sequence[tuple[str, str]] = (),
        error: TickError | None = None,
    ) -> None:
        reach = [float(r) for r in robot.reach_radii.tolist()]
        if not all(math.isfinite(r) for r in reach):
            raise InvalidInputError(
                "robot",
                f"a prismatic joint without finite limits leaves the reach of the "
                f"links unbounded ({reach}): give it limits",
            )
        self.max_speed = max_speed
        #: V_r, the fastest any point of the arm moves to leave a violation.
        self.max_recovery_speed = max_recovery_speed
        #: V, the largest end-effector speed a tick commands [m/s].
        self.max_ee_speed = max(max_speed, max_recovery_speed)
        self.joints = tuple(
            (w, r, f"joint {k + 1} velocity limit")
            for k, (w, r) in enumerate(zip(limits, reach, strict=True))
        )
        self.max_displacement = max_displacement
        self.max_tick_error = max_tick_error
        self.joint_margin = joint_margin
        #: The error model (:mod:`qpslide.tick_error`); ``None`` for a robot
        #: with a prismatic joint, which keeps the quick bounds alone.
        self.error = error
        # every lever, of a capsule or along a self pair's path, is at most
        # this: then A <= Omega^2 lever and the quick test below is sufficient
        lever = max([1.0, *reach])
        if error is not None:
            lever = max([lever, *(r for lv in error.pairs.values() for _, r in lv)])
        # E/2: the least error a record not being left allows (TickError.watched;
        # a record being left is always checked in full)
        self.max_rotation = min(joint_margin, math.sqrt(max_tick_error / lever))
        self._bounded = tuple(
            math.isfinite(lo) or math.isfinite(hi)
            for lo, hi in zip(robot.lower.tolist(), robot.upper.tolist(), strict=True)
        )
        self._masks = robot._layout.capsule_mask_rows
        self._radii = tuple(float(c.radius) for c in robot.capsules)
        index = {c.name: i for i, c in enumerate(robot.capsules)}
        self._self = tuple((index[a], index[b]) for a, b in self_pairs)

    def load(self, qdot: Sequence[float], dt: float) -> float:
        r"""How much of the quick bounds ``qdot`` uses, the largest share.

        :math:`\max(\max_k |\dot q_k| / w_k,\ \sum_k |\dot q_k| R_k \Delta t
        / ((d_i - d_s)/2),\ \Omega \Delta t / \theta)`: 1 means a bound is
        just met; at most 1 on each, no post-solve bound scales the tick.

        Args:
            qdot: nv floats [rad/s].
            dt: The tick [s].
        """
        share = displacement = rotation = 0.0
        for rate, (w, reach, _) in zip(qdot, self.joints, strict=True):
            speed = abs(rate)
            share = max(share, speed / w)
            displacement += speed * reach
            rotation += speed
        return max(
            share,
            2.0 * displacement * dt / self.max_displacement,
            rotation * dt / self.max_rotation,
        )

    def scaled(
        self,
        qdot: list[float],
        speed: float,
        dt: float,
        clamped: bool,
        state: KinematicState | None = None,
        records: Sequence[Proximity] = (),
        recovering: bool = False,
        world: float = 0.0,
    ) -> tuple[list[float], float, tuple[str, ...]]:
        r"""``(q̇, α, limited)``: the joint velocities scaled into the bounds.

        :math:`\alpha` is the largest factor <= 1 meeting the six bounds of
        the module docstring; each :math:`\alpha \dot q_k` is then clipped to
        :math:`\pm w_k` (rounding of the product).

        Args:
            qdot: The solve's joint velocities, nv floats [rad/s].
            speed: :math:`\|v_m\|` [m/s].
            dt: The tick [s].
            clamped: Whether the user's velocity was clamped to ``max_speed``.
            state: The tick's kinematics (the capsules' twists); ``None``: the
                quick bounds alone.
            records: The tick's proximity records (which capsules and self
                pairs the error bound watches).
            recovering: Whether the tick leaves a violated limitation (or
                gives way to a moving object): then no point of the arm moves
                faster than ``max_recovery_speed`` (:mod:`qpslide.recovery`).
            world: How far [m] the scene's objects may move in the tick
                (:math:`(|v| + |\omega| \rho)\, \Delta t`, the fastest):
                taken off the displacement budget :math:`d_i - d_s`, since an
                object proximity did not record may come that much nearer
                too (at most half the budget is taken: an object faster than
                that is the controller's overrun to report).

        Returns:
            The scaled joint velocities (nv floats), :math:`\alpha`, and what
            bound it: ``"user speed"`` (``clamped``), ``"end-effector speed"``,
            ``"joint k velocity limit"``, ``"joint travel"``, ``"recovery
            speed"``, ``"tick displacement"``, ``"tick error"``, in that order.
        """
        alpha, limited = 1.0, ["user speed"] if clamped else []
        if speed > self.max_ee_speed:  # only a recovery can ask for that
            alpha = self.max_ee_speed / speed
            limited.append("end-effector speed")
        displacement = rotation = travel = 0.0
        for rate, (w, reach, label), bounded in zip(
            qdot, self.joints, self._bounded, strict=True
        ):
            rate = abs(rate)
            if rate * alpha > w * (1.0 + ROUNDING):
                alpha = w / rate
                limited.append(label)
            displacement += rate * reach
            rotation += rate
            if bounded and rate > travel:
                travel = rate
        if travel * dt * alpha > self.joint_margin:
            alpha = self.joint_margin / (travel * dt)
            limited.append("joint travel")
        moves = None
        if recovering and displacement * alpha > self.max_recovery_speed:
            fastest = displacement  # sum_k |q̇_k| R_k bounds every point's speed
            if self.error is not None and state is not None:
                moves = self._moves(qdot, dt, state)
                fastest = max(s for s, _ in moves) / dt
            if fastest * alpha > self.max_recovery_speed:
                alpha = self.max_recovery_speed / fastest
                limited.append("recovery speed")
        budget = self.max_displacement - min(world, 0.5 * self.max_displacement)
        quick = not recovering and (  # a record being left allows less
            2.0 * displacement * dt * alpha <= budget
            and rotation * dt * alpha <= self.max_rotation
        )
        if not quick:
            if self.error is None or state is None:
                alpha = self._quick(alpha, displacement, rotation, dt, limited, budget)
            else:
                alpha = self._exact(
                    qdot,
                    alpha,
                    dt,
                    state,
                    records,
                    limited,
                    displacement,
                    moves,
                    budget,
                )
        if alpha == 1.0:
            return _clipped(qdot, self.joints), 1.0, tuple(limited)
        out = [rate * alpha for rate in qdot]
        return _clipped(out, self.joints), alpha, tuple(limited)

    def _quick(
        self,
        alpha: float,
        displacement: float,
        rotation: float,
        dt: float,
        limited: list[str],
        budget: float,
    ) -> float:
        """``alpha`` within the configuration-free bounds (prismatic robots)."""
        for size, bound, label in (
            (2.0 * displacement * dt, budget, "tick displacement"),
            (rotation * dt, self.max_rotation, "tick error"),
        ):
            if size * alpha > bound:
                alpha = bound / size
                limited.append(label)
        return alpha

    def _exact(
        self,
        qdot: list[float],
        alpha: float,
        dt: float,
        state: KinematicState,
        records: Sequence[Proximity],
        limited: list[str],
        displacement: float,
        moves: list[tuple[float, float]] | None = None,
        budget: float | None = None,
    ) -> float:
        """``alpha`` within the per-capsule displacement and error bounds."""
        if budget is None:
            budget = self.max_displacement
        if 2.0 * displacement * dt * alpha <= budget:  # the quick bound holds
            return self._error(qdot, alpha, dt, state, records, limited)
        if moves is None:
            moves = self._moves(qdot, dt, state)
        need = max(alpha * s + alpha * alpha * a for s, a in moves)
        for ia, ib in self._self:
            (sa, aa), (sb, ab) = moves[ia], moves[ib]
            need = max(need, alpha * (sa + sb) + alpha * alpha * (aa + ab))
        if need > budget:
            alpha = min(
                [_root(s, a, budget) for s, a in moves]
                + [
                    _root(
                        moves[ia][0] + moves[ib][0], moves[ia][1] + moves[ib][1], budget
                    )
                    for ia, ib in self._self
                ]
                + [alpha]
            )
            limited.append("tick displacement")
        return self._error(qdot, alpha, dt, state, records, limited)

    def _error(
        self,
        qdot: list[float],
        alpha: float,
        dt: float,
        state: KinematicState,
        records: Sequence[Proximity],
        limited: list[str],
    ) -> float:
        """``alpha`` within the error each watched body may make this tick."""
        model = self.error
        if model is None:  # (the quick bounds were applied instead)
            return alpha
        excess = model.excess(qdot, model.watched(records, state, dt), dt)
        if excess * alpha * alpha > 1.0:
            alpha = math.sqrt(1.0 / excess)
            limited.append("tick error")
        return alpha

    def _moves(
        self, qdot: Sequence[float], dt: float, state: KinematicState
    ) -> list[tuple[float, float]]:
        r"""``(s_c \Delta t, \tfrac12 A_c \Delta t^2)`` [m] of each capsule."""
        columns, segments = state.columns, state.segments
        half = 0.5 * dt * dt
        moves = []  # (s_c dt, A_c dt^2 / 2) per capsule
        for levers, mask, radius, (x0, y0, z0, x1, y1, z1) in zip(
            self.error.capsules, self._masks, self._radii, segments, strict=True
        ):
            vx = vy = vz = wx = wy = wz = 0.0
            for rate, on, (a, b, c, d, e, f) in zip(qdot, mask, columns, strict=True):
                if on:
                    vx += rate * a
                    vy += rate * b
                    vz += rate * c
                    wx += rate * d
                    wy += rate * e
                    wz += rate * f
            fastest = 0.0
            for x, y, z in ((x0, y0, z0), (x1, y1, z1)):
                px = vx + wy * z - wz * y
                py = vy + wz * x - wx * z
                pz = vz + wx * y - wy * x
                fastest = max(fastest, px * px + py * py + pz * pz)
            spin = math.sqrt(wx * wx + wy * wy + wz * wz)
            moves.append(
                (
                    (math.sqrt(fastest) + radius * spin) * dt,
                    half * acceleration(qdot, levers),
                )
            )
        return moves


def _root(s: float, a: float, budget: float) -> float:
    r"""The largest :math:`\alpha` with :math:`\alpha s + \alpha^2 a \le` budget."""
    if a <= 0.0:
        return budget / s if s > 0.0 else math.inf
    return 2.0 * budget / (s + math.sqrt(s * s + 4.0 * a * budget))


def _clipped(
    qdot: list[float], joints: Sequence[tuple[float, float, str]]
) -> list[float]:
    """Each rate within its joint's limit (a rate above it by rounding only)."""
    out = []
    for rate, (w, _, _) in zip(qdot, joints, strict=True):
        out.append(w if rate > w else -w if rate < -w else rate)
    return out


__all__ = ["ROUNDING", "TickBounds"]
