"""Stage 4 of a tick: the solve, in 3-D or in joint space, and the posture.

The 3-D case projects the end-effector velocity (:func:`qpslide.solve`); in joint
space :func:`~qpslide.joint_sliding.solve_joint` gives the lexicographic answer,
its second priority the least joint speed or the posture velocity.
"""

from __future__ import annotations

import math

import numpy as np

from qpslide.errors import SolverFailedError
from qpslide.halfspaces import HalfSpaces
from qpslide.joint_problem import JointProblem
from qpslide.joint_result import JointResult
from qpslide.joint_sliding import solve_joint
from qpslide.limitations import TickInput
from qpslide.limitations.contact import contact_label
from qpslide.result import SlidingResult
from qpslide.sliding import solve

#: Share of each post-solve bound the posture velocity may take by itself.
POSTURE_SHARE = 0.25


class TickSolve:
    """Stage 4 of :class:`~qpslide.controller.SlidingController`'s tick.

    A part of the controller (it reads ``method``, ``solver``, ``task``,
    ``secondary``, ``posture_gain``, ``task_tolerance``, ``bounds`` and the daqp
    workspace).
    """

    def _solve(self, problem: HalfSpaces, v_u: np.ndarray) -> SlidingResult:
        """The exact projection, least violation if infeasible (stage 4)."""
        return solve(
            problem,
            v_u,
            method=self.method,
            solver=self.solver,
            on_infeasible="least_violation",
        )

    def _solve_joint(
        self,
        tick: TickInput,
        problem: HalfSpaces,
        v_u: np.ndarray,
        qp: bool = False,
    ) -> JointResult:
        """The lexicographic joint-space answer, least violation if infeasible.

        ``qp``: the certified daqp QP route alone (the controller asks it when
        the default route's answer failed the controller's own gate).
        """
        v_u = self._carried(tick, v_u)
        if self.secondary == "posture" and self.posture_gain > 0.0:
            target = self._posture(tick.angle_values, tick.dt)
        else:
            target = None
        # (the tick's values are checked: J at a checked q, v_u by step)
        joint_problem = JointProblem.checked(
            tick.jacobian, problem, v_u, self.task.weights, target, self.task_tolerance
        )
        if self.method == "qp" or qp:
            return solve_joint(
                joint_problem,
                method="qp",
                solver=self.solver if self.method == "qp" else "daqp",
                fallback=not qp,
                on_infeasible="least_violation",
            )
        try:
            # daqp's face, warm-started from the last tick's, solved exactly
            # and certified; else the exact active set (step.result.fallback)
            return solve_joint(
                joint_problem,
                workspace=self._workspace,
                on_infeasible="least_violation",
            )
        except SolverFailedError:
            # The exact method refused its own answer (its certificate or its
            # step limit): a certified QP route answers instead, gated the same
            # way (step.result.method says "qp"), or raises in turn.
            return solve_joint(
                joint_problem,
                method="qp",
                solver="daqp",
                fallback=False,
                on_infeasible="least_violation",
            )

    def _carried(self, tick: TickInput, v_u: np.ndarray) -> np.ndarray:
        r"""The command a joint-space tick solves while it gives way.

        A moving object coming at a link asks it to move away
        (:mod:`qpslide.limitations.contact`); the projection of the user's
        command alone would keep the end-effector point where the command
        says and meet the row by turning the links about it, which near the
        end-effector needs fast joints (the Panda's fingers: over its joint
        speed limits for 0.12 m/s). So, while giving way, the command is
        carried along: :math:`v_u + s\,n` (its linear part), :math:`n` and
        :math:`s > 0` the normal and approach speed of the fastest object
        coming at the arm, as if it pushed the end-effector; the rows keep
        their meaning and the answer is their exact solution for that
        command (``step.result.v_user`` is it; ``step.v_user`` stays the
        user's).
        """
        giving = self._recovery.last.giving_way
        if not giving:
            return v_u
        labels = {label.partition(" (end ")[0] for label in giving}
        best, push = 0.0, None
        for p in tick.proximities:
            if p.motion is None or p.distance >= self._d_i:
                continue
            speed = p.approach_speed
            if speed > best and contact_label(p.kind, p.link, p.other) in labels:
                best, push = speed, p.coordinates[6:]
        if push is None:
            return v_u
        carried = np.array(v_u, dtype=float)
        carried[:3] += best * np.array(push)
        return carried

    def _posture(self, angles: tuple[float, ...], dt: float) -> np.ndarray:
        r""":math:`\dot q_p = k_p (\theta_{home} - \theta)` [rad/s], shape (nv,).

        Continuous joints (no limits) turn the short way round.
        """
        gain, out = self.posture_gain, []
        for theta, home, wraps in zip(angles, self._home, self._wraps, strict=True):
            error = home - theta
            if wraps:
                error = math.remainder(error, math.tau)
            out.append(gain * error)
        # a quarter of each post-solve bound at most (class docstring)
        load = self.bounds.load(out, dt)
        if load > POSTURE_SHARE:
            return np.array(out) * (POSTURE_SHARE / load)
        return np.array(out)
