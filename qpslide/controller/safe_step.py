"""The certified tick and the safe answer when no route certifies one.

A tick's answer is kept only if it takes no violated limitation deeper
(:func:`qpslide.safe_answer.deeper`) and, in joint space, breaks no row in
physical units (:func:`qpslide.safe_answer.breach`; a breach is first asked of
the certified QP route); else (and when a stage raises on valid
input, ``UNCERTIFIED``) a controller that is not ``strict`` returns the safe
answer of :mod:`qpslide.safe_answer`: a bounded recovery checked on every row, or
the zero joint velocity.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from qpslide import safe_answer
from qpslide.controller.step import ControllerStep, over_joints
from qpslide.errors import QPSlideError, SolverFailedError
from qpslide.halfspaces import HalfSpaces
from qpslide.joint_result import JointResult
from qpslide.limitations import Rows, TickInput

#: What a tick's stages 3-5 may raise on valid input when no route certifies an
#: answer (solver failures, rows a solver refuses, rounding at the floats' edge):
#: a controller that is not ``strict`` returns the safe answer instead. Other
#: exceptions (TypeError ...) are bugs and are not caught.
UNCERTIFIED = (QPSlideError, ArithmeticError, np.linalg.LinAlgError)
#: Shares of their recovery speeds the safe answer asks of violated limitations
#: when the full ones contradict each other (:meth:`SafeStep._safe`).
RECOVERY_SHARES = (0.5, 0.1)


class SafeStep:
    """Stages 4-5 held to the rows, and the safe answer (a controller part).

    A part of :class:`~qpslide.controller.SlidingController` (it calls the
    solve and output stages and :meth:`build`, and reads ``robot``, ``task``,
    ``bounds``).
    """

    def _certified(
        self,
        tick: TickInput,
        rows: Rows,
        problem: HalfSpaces,
        solved: HalfSpaces,
        v_u: np.ndarray,
        command: np.ndarray,
        clamped: bool,
    ) -> ControllerStep:
        """Stages 4-5 of ``tick``: the solved, bounded, safe-ruled tick.

        ``solved`` is the problem solved: ``problem`` itself, or (the safe
        answer's recoveries) ``problem`` with its violated offsets shrunk; the
        answer is held to ``problem`` (nothing violated goes deeper).

        In joint space the executed velocity is then held to every row of
        ``problem`` by the controller's own gate, in physical units
        (:func:`qpslide.safe_answer.breach`), whatever the solver certified.

        Raises:
            SolverFailedError: The answer takes a violated limitation deeper
                (:func:`qpslide.safe_answer.deeper`) or breaks a row
                (:func:`~qpslide.safe_answer.breach`), or no route answered.
        """
        if tick.joint_space:
            result = self._solve_joint(tick, solved, command)
        else:
            result = self._solve(solved, command)
        out = self._output(tick, rows, solved, result, v_u, clamped)
        if tick.joint_space:  # every row, in physical units (breach)
            G, h, norms = problem.normals, problem.offsets, problem.norms
            k = safe_answer.breach(G, h, out.qdot, self._joint_speed, norms)
            if k >= 0 and self.method != "qp":
                # the certified QP route, before the safe answer: at an exact
                # singularity the face route's answer can break a row that
                # its tolerance (relative to 1/sigma_min) let through
                result = self._solve_joint(tick, solved, command, qp=True)
                out = self._output(tick, rows, solved, result, v_u, clamped)
                k = safe_answer.breach(G, h, out.qdot, self._joint_speed, norms)
            violated = bool(h.size) and float(h.max()) > 0.0
        else:
            k = -1
            offsets = rows.floats()[1]  # (Python floats: arrays may not exist)
            violated = bool(offsets) and max(offsets) > 0.0
        if k < 0 and violated:
            # a violation may not go deeper, to the solver's own tolerance
            if not tick.joint_space:
                G, h = self._joint(tick, problem).normals, problem.offsets
            k = safe_answer.deeper(G, h, out.qdot, getattr(result, "scale", 0.0))
        if k >= 0:
            rate = float(G[k] @ out.qdot)
            what = (
                f"takes the violated limitation {problem.labels[k]!r} deeper"
                if h[k] > 0.0
                else f"breaks the limitation {problem.labels[k]!r}"
            )
            raise SolverFailedError(
                out.result.method,
                f"its answer {what} (rate {rate:.3g} < {min(h[k], 0.0):.3g})",
                advice="the tick returns the safe answer instead",
            )
        return out

    def _joint(self, tick: TickInput, problem: HalfSpaces) -> HalfSpaces:
        """``problem`` over joint velocities (``ControllerStep.joint_rows``)."""
        return problem if tick.joint_space else over_joints(problem, tick.jacobian)

    def _safe(
        self,
        tick: TickInput,
        built: tuple[Rows, HalfSpaces] | None,
        v_u: np.ndarray,
        command: np.ndarray,
        clamped: bool,
        why: str,
    ) -> tuple[ControllerStep, Rows]:
        """The safe answer of ``tick`` (:mod:`qpslide.safe_answer`), and why.

        ``built`` is the tick's ``(rows, problem)`` when :meth:`build` gave
        them (``None``: it raised, and is tried once more here). Returns the
        step and the rows it was held to.

        Inside a margin, a bounded recovery held to every row: first the
        user's command solved on the rows with the violated offsets shrunk to
        ``RECOVERY_SHARES`` of theirs (a slower recovery that the rows can
        meet together, sliding the command as usual), then the plain pushes of
        :func:`~qpslide.safe_answer.recoveries`. Else the zero joint velocity.
        Rows that cannot even be built (a limitation refusing its tick) leave
        only the zero velocity.
        """
        try:
            rows, problem = built if built is not None else self.build(tick)
        except UNCERTIFIED as err:
            rows, problem = Rows.empty(), HalfSpaces.empty(self.robot.nv)
            why = f"{why}; the rows could not be built ({err})"
        violated = problem.offsets > 0.0
        for share in RECOVERY_SHARES if violated.any() else ():
            offsets = np.where(violated, share * problem.offsets, problem.offsets)
            solved = HalfSpaces(problem.normals, offsets, problem.labels, n=problem.n)
            try:
                out = self._certified(
                    tick, rows, problem, solved, v_u, command, clamped
                )
            except UNCERTIFIED:
                continue
            recovering = dataclasses.replace(
                out,
                status="recovering",
                reason=f"{why}; leaving the violated limitations at {share:g} "
                "of their recovery speeds instead",
            )
            return recovering, rows
        J = tick.jacobian
        joint_rows = self._joint(tick, problem)
        G, h = joint_rows.normals, joint_rows.offsets
        qdot, status, alpha, limited = np.zeros(self.robot.nv), "stopped", 1.0, ()
        for candidate in safe_answer.recoveries(G, h):
            rates, alpha, limited = self.bounds.scaled(
                candidate.tolist(),
                self.task.norm(J @ candidate),
                tick.dt,
                False,
                tick.state,
                tick.proximities,
                True,
                self._world(tick),
            )
            if safe_answer.broken(G, h, np.array(rates)) < 0:
                qdot, status = np.array(rates), "recovering"
                break
        else:
            alpha, limited = 1.0, ()
        if status == "stopped":
            reason = f"{why}; held still (zero joint velocity)"
        else:
            reason = f"{why}; leaving the violated limitations instead"
        velocity = J @ qdot
        slack = G @ qdot - h
        active = tuple(np.flatnonzero(np.abs(slack) <= 1e-9).tolist())
        result = JointResult(
            qdot=qdot,
            velocity=velocity,
            v_user=command,
            active=active,
            active_labels=tuple(problem.labels[i] for i in active),
            method=status,
            solver=None,
            certificate=None,
            relaxation=np.zeros(problem.m),
            fallback=True,
            fallback_reason=why,
        )
        stopped = self._record(
            tick,
            rows,
            problem,
            result,
            v_u,
            qdot,
            velocity,
            alpha,
            limited,
            status,
            reason,
        )
        return stopped, rows
