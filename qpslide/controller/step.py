"""The step record of one tick, :class:`ControllerStep`."""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from qpslide.halfspaces import HalfSpaces
from qpslide.proximity import Proximity
from qpslide.result import Result


@dataclass(frozen=True, eq=False)
class ControllerStep:
    r"""What one tick decided.

    Attributes:
        qdot: Joint velocities :math:`\alpha \dot q^*`, shape (nv,) [rad/s],
            each within its speed limit (:math:`\dot q^* = J^{-1} v_m` in the
            3-D case).
        velocity: Commanded task velocity :math:`\alpha v_m = J\,` ``qdot``,
            shape (k,): (3,) [m/s] for ``task="position"``, (6,) [m/s, rad/s]
            for ``"pose"``, base frame (``scale`` is :math:`\alpha`).
        v_user: The user's velocity :math:`v_u` as given, shape (k,).
        active: Labels of the rows tight at :math:`v_m`.
        min_clearance: Smallest signed distance among the tick's proximity
            records [m], the ``ignore``-d pairs left out (``inf`` if none was
            within the detection distance).
        result: The solve's :class:`~qpslide.result.Result` (the common
            contract: ``velocity``, ``active_labels``, ``method``,
            ``certificate``, ``fallback``, ...): a
            :class:`~qpslide.result.SlidingResult` in the 3-D case, a
            :class:`~qpslide.joint_result.JointResult` (with ``qdot``) in joint
            space.
        problem: The rows, a :class:`~qpslide.halfspaces.HalfSpaces`.
        proximities: The proximity records of the tick.
        unavoidable: Labels of violated limitations no end-effector velocity can
            reduce (zero-normal rows with b > 0, dropped).
        det_jacobian: :math:`\det J` at ``q`` [m³] (the 3-D case; NaN in
            joint space, where nothing is inverted).
        slowed: Labels of violated limitations left more slowly than their
            recovery speed asks, which would have needed an end-effector speed
            above ``max_recovery_speed`` (:meth:`Rows.capped
            <qpslide.limitations.Rows.capped>`).
        scale: :math:`\alpha \in (0, 1]`, the factor the sliding velocity was
            scaled by so that the tick stays within the joints' speed limits,
            the displacement proximity looked at and the second-order error
            bound: ``velocity = scale * result.velocity``, ``qdot = scale *
            J^{-1} result.velocity`` (1 on an ordinary tick).
        limited: What slowed this tick, in order: ``"user speed"`` (``v_user``
            longer than ``max_speed``, clamped before the solve),
            ``"end-effector speed"`` (a recovery asking more than
            ``max(max_speed, max_recovery_speed)``), ``"joint k velocity
            limit"``, ``"joint travel"``, ``"recovery speed"``, ``"tick
            displacement"``, ``"tick error"`` (:mod:`qpslide.tick_bounds`).
        jacobian: The task Jacobian :math:`J` at ``q``, shape (k, nv).
        joint_space: Whether the tick was solved in joint space (``problem``
            is then over :math:`\dot q`; else over the end-effector velocity).
        status: What the tick executed, one word: ``"ok"`` (the certified
            answer, as solved), ``"slowed"`` (the certified answer scaled by
            ``scale`` < 1 into a post-solve bound: ``limited`` says which),
            ``"recovering"`` (leaving a violated limitation, no point faster
            than ``max_recovery_speed``; also when another violation is held
            at the same time, which ``reason`` then names too), ``"held"`` (a
            violation a recovery could not reduce is held at its depth and no
            other is being left, :mod:`qpslide.recovery`: with a zero command
            the zero joint velocity; a command still slides along it, never
            deeper), ``"stopped"`` (the zero joint velocity:
            no route certified an answer and no bounded recovery could be
            checked on every row, :mod:`qpslide.safe_answer`), ``"giving
            way"`` (a moving object comes at the arm and its rows move the arm
            away, no point faster than ``max_recovery_speed``, even with a zero
            command: :mod:`qpslide.recovery`), ``"overrun"`` (a moving object
            comes faster than the executed velocity gives way: the relative
            rate is below the damper's profile, so the safety distance may be
            crossed; said before it is, ``reason`` names the object, its
            approach speed, the arm's and the predicted time to the safety
            distance). ``reason`` says why when it is not ``"ok"``.
        reason: One sentence saying why ``status`` is not ``"ok"`` (empty
            when it is).
    """

    qdot: np.ndarray
    velocity: np.ndarray
    v_user: np.ndarray
    active: tuple[str, ...]
    min_clearance: float
    result: Result
    problem: HalfSpaces
    proximities: tuple[Proximity, ...] = ()
    unavoidable: tuple[str, ...] = ()
    det_jacobian: float = math.nan
    slowed: tuple[str, ...] = ()
    scale: float = 1.0
    limited: tuple[str, ...] = ()
    jacobian: np.ndarray | None = None
    joint_space: bool = False
    status: str = "ok"
    reason: str = ""

    @functools.cached_property
    def joint_rows(self) -> HalfSpaces:
        r"""The tick's rows over joint velocities, :math:`g_i^T \dot q \ge h_i`.

        Normals shape (m, nv), offsets (m,), labels: ``problem`` itself in
        joint space; in the 3-D case :math:`g_i = J^T a_i`, :math:`h_i = b_i`
        (:math:`a_i^T v = a_i^T J \dot q`). Built when read.
        """
        if self.joint_space or self.jacobian is None:
            return self.problem
        return over_joints(self.problem, self.jacobian)


def over_joints(problem: HalfSpaces, jacobian: np.ndarray) -> HalfSpaces:
    r"""End-effector rows :math:`a_i^T v \ge b_i` over joint velocities.

    Args:
        problem: Rows over the end-effector velocity, normals shape (m, 3).
        jacobian: The task Jacobian :math:`J`, shape (3, nv) [m/rad].

    Returns:
        :math:`g_i^T \dot q \ge h_i` with :math:`g_i = J^T a_i`, :math:`h_i =
        b_i` (:math:`v = J \dot q`): normals shape (m, nv), the same labels.
    """
    normals = problem.normals @ jacobian
    return HalfSpaces(normals, problem.offsets, problem.labels, n=normals.shape[1])
