r"""The bounds every control tick obeys after the solve: speeds and how far it moves.

The sliding velocity :math:`v_m` is the exact projection of the user's command on
the tick's rows, all first-order statements about the next tick. Four things
are then bounded by scaling the whole tick by one factor :math:`\alpha \in (0,
1]`, which keeps every row with :math:`b \le 0` satisfied (:math:`a^T \alpha v
\ge \alpha b \ge b`) and slows a recovery (:math:`b > 0`) without reversing it:

* the end-effector speed, :math:`\alpha \|v_m\| \le V = \max(` ``max_speed,
  max_recovery_speed`` :math:`)`: without a violated limitation
  :math:`\|v_m\| \le \|v_u\| \le` ``max_speed`` already, as the projection on a
  set holding 0 does not lengthen a vector; only a recovery can ask for more;
* each joint speed, :math:`\alpha |\dot q_k| \le w_k` (the URDF's limits; the
  rows of :mod:`qpslide.limitations.joint_velocity_limits` already hold them
  unless a conflicting recovery was relaxed);
* the tick's displacement: no point of any capsule moves farther than
  :math:`d_i - d_s` in the tick, what proximity looked at, since every point
  moves at most at :math:`\sum_k |\dot q_k| R_k`
  (:func:`qpslide.kinematics.reach_radii`);
* the tick's second-order error: with constant joint rates a point leaves the
  tangent of its path by at most :math:`\tfrac12 \Omega^2 R\, dt^2`,
  :math:`\Omega = \sum_k |\dot q_k|`, :math:`R = \max_k R_k` (every second
  derivative of a point with respect to two joint angles has norm at most
  :math:`R`); :math:`\Omega\, dt \le \theta_{max} = \min(` ``joint_margin``
  :math:`, \sqrt{2 E / R})` keeps it below :math:`E` = ``max_tick_error``, and
  keeps every joint within the band its limit row watches.

The user's command itself is clamped to ``max_speed`` before the solve, in the
task's metric (:meth:`qpslide.task.Task.clamp`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from qpslide.errors import InvalidInputError


class TickBounds:
    r"""The post-solve bounds of one controller (module docstring).

    Args:
        limits: :math:`w_k` [rad/s], one per joint.
        reach: :math:`R_k` [m] (``robot.reach_radii``), one per joint.
        max_speed: Largest user speed acted on [m/s].
        max_recovery_speed: Largest end-effector speed a recovery asks [m/s].
        max_displacement: :math:`d_i - d_s` [m].
        joint_margin: The joint limits' detection band [rad].
        max_tick_error: :math:`E` [m].

    Raises:
        InvalidInputError: A reach radius that is not finite (a prismatic joint
            without limits).
    """

    def __init__(
        self,
        limits: Sequence[float],
        reach: Sequence[float],
        *,
        max_speed: float,
        max_recovery_speed: float,
        max_displacement: float,
        joint_margin: float,
        max_tick_error: float,
    ) -> None:
        reach = [float(r) for r in reach]
        if not all(math.isfinite(r) for r in reach):
            raise InvalidInputError(
                "robot",
                f"a prismatic joint without finite limits leaves the reach of the "
                f"links unbounded ({reach}): give it limits",
            )
        self.max_speed = max_speed
        #: V, the largest end-effector speed a tick commands [m/s].
        self.max_ee_speed = max(max_speed, max_recovery_speed)
        #: (w_k, R_k, label) per joint.
        self.joints = tuple(
            (w, r, f"joint {k + 1} velocity limit")
            for k, (w, r) in enumerate(zip(limits, reach, strict=True))
        )
        self.max_displacement = max_displacement
        #: θ_max, the joint rotation sum_k |q̇_k| dt a tick may make [rad].
        self.max_rotation = min(
            joint_margin, math.sqrt(2.0 * max_tick_error / max(reach))
        )

    def load(self, qdot: Sequence[float], dt: float) -> float:
        r"""How much of the joint bounds ``qdot`` uses, the largest share.

        :math:`\max(\max_k |\dot q_k| / w_k,\ \sum_k |\dot q_k| R_k dt /
        (d_i - d_s),\ \sum_k |\dot q_k| dt / \theta_{max})`: 1 means a
        bound is just met.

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
            displacement * dt / self.max_displacement,
            rotation * dt / self.max_rotation,
        )

    def scaled(
        self, qdot: list[float], speed: float, dt: float, clamped: bool
    ) -> tuple[list[float], float, tuple[str, ...]]:
        r"""``(q̇, α, limited)``: the joint velocities scaled into the bounds.

        :math:`\alpha` is the largest factor <= 1 meeting the four bounds of
        the module docstring; each :math:`\alpha \dot q_k` is then clipped to
        :math:`\pm w_k` (rounding of the product).

        Args:
            qdot: :math:`J^{-1} v_m`, nv floats [rad/s].
            speed: :math:`\|v_m\|` [m/s].
            dt: The tick [s].
            clamped: Whether the user's velocity was clamped to ``max_speed``.

        Returns:
            The scaled joint velocities (nv floats), :math:`\alpha`, and what
            bound it: ``"user speed"`` (``clamped``), ``"end-effector speed"``,
            ``"joint k velocity limit"``, ``"tick displacement"``, ``"tick
            rotation"``, in that order.
        """
        alpha, limited = 1.0, ["user speed"] if clamped else []
        if speed > self.max_ee_speed:  # only a recovery can ask for that
            alpha = self.max_ee_speed / speed
            limited.append("end-effector speed")
        displacement = rotation = 0.0
        for rate, (w, reach, label) in zip(qdot, self.joints, strict=True):
            speed = abs(rate)
            if speed * alpha > w:
                alpha = w / speed
                limited.append(label)
            displacement += speed * reach
            rotation += speed
        for size, bound, label in (
            (displacement * dt, self.max_displacement, "tick displacement"),
            (rotation * dt, self.max_rotation, "tick rotation"),
        ):
            if size * alpha > bound:
                alpha = bound / size
                limited.append(label)
        if alpha == 1.0:
            return qdot, 1.0, tuple(limited)
        out = []
        for rate, (w, _, _) in zip(qdot, self.joints, strict=True):
            rate *= alpha
            out.append(w if rate > w else -w if rate < -w else rate)
        return out, alpha, tuple(limited)


__all__ = ["TickBounds"]
