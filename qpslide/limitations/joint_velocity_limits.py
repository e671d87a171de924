r"""Joint velocity limits as end-effector rows (or joint-space rows).

With the square end-effector Jacobian the joint velocities of an end-effector
velocity :math:`v` [m/s] are :math:`\dot\theta = J^{-1} v`, so the speed limit
:math:`|\dot\theta_k| \le w_k` [rad/s] of joint :math:`k` is the slab between two
parallel planes of end-effector velocities,

.. math::  r_k^T v \ge -w_k, \qquad -r_k^T v \ge -w_k,

:math:`r_k^T` row k of :math:`J^{-1}` [rad/m]. Both offsets are negative: the
rows never contradict each other and :math:`v = 0` always meets them. Unlike the
other limitations they hold at every tick, wherever the arm is: a joint speed is
linear in :math:`v`, so the bound is exact, not first order. Near a singularity
:math:`\|r_k\|` grows and the slab narrows: the arm is slowed there instead of
spinning. When :math:`\|r_k\| \|v\|` cannot reach :math:`w_k` the rows are far
from :math:`v` (unit offset :math:`-w_k / \|r_k\|`), and the solver sets them
aside (:data:`qpslide.sliding.IRRELEVANT`) and checks them afterwards.

A joint whose limit no commanded velocity can reach gives no rows: the
controller never commands an end-effector speed above :math:`V` (its
``max(max_speed, max_recovery_speed)``), and :math:`|r_k^T v| \le \|r_k\| V <
w_k` then. The controller also scales every tick's joint velocities into these
limits after the solve (a violated limitation's relaxed recovery could otherwise
ask for more), so no commanded :math:`\dot\theta_k` exceeds :math:`w_k`.
"""

from __future__ import annotations

import math

import numpy as np

from qpslide.checks import positive
from qpslide.errors import InvalidInputError
from qpslide.limitations import Rows, TickInput
from qpslide.robot import Robot
from qpslide.tick_error import TickError


class JointVelocityLimits:
    r"""Rows keeping each joint's speed within its limit.

    Args:
        robot: The robot; its ``velocity_limits`` [rad/s or m/s] are used.
        scale: Fraction of those limits allowed, in (0, 1].
        speed: :math:`V` [m/s], the largest end-effector speed the caller
            commands; ``inf`` (default): every joint's rows, always.
        tick_error: The second-order error model of the tick
            (:class:`~qpslide.tick_error.TickError`); with it, on a joint-space
            tick whose records a capsule's error bound watches, the limits are
            narrowed to :meth:`TickError.speed_caps
            <qpslide.tick_error.TickError.speed_caps>`, so that no velocity
            the rows allow needs scaling after the solve.

    Attributes:
        limits: The enforced limits :math:`w_k`, nv floats [rad/s or m/s].

    Raises:
        InvalidInputError: ``scale`` not in (0, 1].
    """

    def __init__(
        self,
        robot: Robot,
        scale: float = 1.0,
        speed: float = math.inf,
        tick_error: TickError | None = None,
    ) -> None:
        fraction = positive("velocity_limit_scale", scale, "1")
        if not fraction <= 1.0:
            raise InvalidInputError(
                "velocity_limit_scale",
                f"expected a fraction of the URDF's speed limits in (0, 1], got "
                f"{scale!r}",
            )
        self.limits = tuple(w * fraction for w in robot.velocity_limits.tolist())
        if not float(speed) > 0.0:
            raise InvalidInputError(
                "speed", f"expected a speed > 0 [m/s], got {speed!r}"
            )
        #: |r_k|^2 above which joint k's rows may bind: (w_k / V)^2
        self._reachable = tuple((w / float(speed)) ** 2 for w in self.limits)
        self._labels = tuple(
            (f"joint {k + 1} velocity limit (-)", f"joint {k + 1} velocity limit (+)")
            for k in range(robot.nv)
        )
        self._box = self._joint_box(robot.nv)
        self._error = tick_error

    def rows(self, tick: TickInput) -> Rows:
        r"""The rows :math:`\pm r_k^T v \ge -w_k` of each joint that may reach them.

        In joint space (``tick.joint_space``) the rows are :math:`\pm \dot
        q_k \ge -w_k`, every joint's, always: a joint speed there is not
        bounded by the end-effector's (the null space moves joints without
        moving the hand).
        """
        if tick.joint_space:
            error = self._error
            if error is None or not tick.proximities:
                return self._box
            watched = error.watched(tick.proximities, tick.state, tick.dt)
            caps = error.speed_caps(self.limits, watched, tick.dt)
            if caps is None:
                return self._box
            # the same rows, arrays as the box's: the tick's rows stay arrays
            # through concatenate to the solver (not read back from floats)
            narrowed = np.array([-c for c in caps for _ in "+-"])
            return Rows._of_arrays(self._box.normals, narrowed, self._box.labels)
        normals, offsets, labels = [], [], []
        for (x, y, z), w, reachable, (down, up) in zip(
            tick.jacobian_inverse_rows,
            self.limits,
            self._reachable,
            self._labels,
            strict=True,
        ):
            if x * x + y * y + z * z <= reachable:  # |r_k| V <= w_k
                continue
            normals += [(x, y, z), (-x, -y, -z)]
            offsets += [-w, -w]
            labels += [down, up]
        if not labels:
            return Rows.empty()
        return Rows.of_floats(normals, offsets, labels)

    def _joint_box(self, nv: int) -> Rows:
        r"""The joint-space rows :math:`\pm e_k^T \dot q \ge -w_k` (immutable)."""
        normals, offsets, labels = [], [], []
        for k, (w, pair) in enumerate(zip(self.limits, self._labels, strict=True)):
            e = tuple(1.0 if j == k else 0.0 for j in range(nv))
            normals += [e, tuple(-x for x in e)]
            offsets += [-w, -w]
            labels += list(pair)
        return Rows.build(normals, offsets, labels)  # arrays: the solver's


__all__ = ["JointVelocityLimits"]
