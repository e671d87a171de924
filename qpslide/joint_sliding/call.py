r"""The joint-space call, :func:`solve_joint`: options checked, routes in turn.

The problem is put in the coordinates of :mod:`qpslide.joint_sliding`, then
answered by the face route (``"face"``), or the exact phase 1 and the QP route
(``"qp"``) or the active-set method (``"active_set"``, and every fallback).

A problem over the task velocity itself (:attr:`JointProblem.task_space
<qpslide.joint_problem.JointProblem.task_space>`: :math:`J = I`) in R^2 or R^3,
with unit weights and no posture target, is :func:`qpslide.solve`'s projection,
:math:`\min \|v - v_u\|^2` s.t. :math:`A v \ge b`: ``"enumeration"`` (its
default) and ``"paper"`` hand it to the 3-D stack (:mod:`qpslide.sliding`, the
exact closed form of :mod:`qpslide.methods.enumeration`), gated there, and the
answer comes back as a :class:`~qpslide.joint_result.JointResult` with
``qdot = velocity``.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from qpslide.errors import InvalidInputError, SolverFailedError, UnknownMethodError
from qpslide.joint_problem import JointProblem
from qpslide.joint_result import JointResult
from qpslide.joint_sliding.answer import _certify, _finish
from qpslide.joint_sliding.coordinates import _length, _Scaled
from qpslide.joint_sliding.face_route import _face_route
from qpslide.joint_sliding.feasibility import _feasibility, _phase1
from qpslide.joint_sliding.levels import _active_set_route, _qp_route
from qpslide.joint_sliding.polish import _RejectedError
from qpslide.joint_sliding.task_tolerance import tolerant
from qpslide.joint_sliding.tolerances import FAR, KKT_RTOL, NULL_ROW_MIN, THICKEN
from qpslide.methods import active_set
from qpslide.methods import qp as qp_backends
from qpslide.methods.daqp_joint import JointWorkspace
from qpslide.methods.joint_certificate import JointCertificate
from qpslide.result import SlidingResult
from qpslide.sliding import DEFAULT_SOLVER, FEAS_RTOL, MAX_SCALE, solve

METHODS = ("face", "active_set", "qp", "enumeration", "paper")
#: The methods the 3-D stack answers, on task-space problems in R^2 and R^3.
TASK_SPACE_METHODS = ("enumeration", "paper")
ON_INFEASIBLE = ("raise", "least_violation")


def solve_joint(
    problem: JointProblem,
    *,
    method: str | None = None,
    solver: str | None = None,
    fallback: bool = True,
    on_infeasible: str = "raise",
    workspace: JointWorkspace | None = None,
) -> JointResult:
    """Solve a joint-space sliding problem exactly, and say what shaped it.

    Args:
        problem: The :class:`~qpslide.joint_problem.JointProblem`.
        method: ``"face"`` (daqp's face, solved exactly and certified from
            its multipliers; the exact method when it is not), ``"active_set"``
            (exact, numpy) or ``"qp"``; on a task-space problem in R^2 or R^3
            with unit weights and no posture target also ``"enumeration"``
            (the 3-D stack's exact closed form) or ``"paper"`` (the paper's
            rule, ``h = 0`` only; not the projection). ``None`` (default):
            ``"enumeration"`` where it applies, else ``"face"``.
        solver: The QP backend of ``method="qp"`` (default ``"daqp"``).
        fallback: With ``method="qp"``, answer by ``"active_set"`` when the
            backend fails or its answer is rejected. (``"face"`` always falls
            back: its own route never answers uncertified.)
        on_infeasible: ``"raise"`` or ``"least_violation"``.
        workspace: With ``method="face"``, the
            :class:`~qpslide.methods.daqp_joint.JointWorkspace` to reuse and
            warm-start from (one per caller and thread: a controller keeps
            one); ``None``: a new one, cold.

    Returns:
        A :class:`~qpslide.joint_result.JointResult` whose ``qdot`` violates
        no row by more than ``FEAS_RTOL * s`` in that row's own units (the
        contract of :mod:`qpslide.joint_sliding`) and passed the certificate;
        with ``problem.task_tolerance > 0``, on a sliver, the checked tolerant
        answer instead (:mod:`qpslide.joint_sliding.task_tolerance`).

    Raises:
        InvalidInputError: ``problem`` is not a ``JointProblem``; bad options;
            ``"enumeration"`` or ``"paper"`` on a problem they do not answer
            (naming ``method``); a scale of :data:`~qpslide.sliding.MAX_SCALE`
            or more.
        UnknownMethodError: ``method`` is not one of :data:`METHODS`.
        UnknownSolverError, SolverNotInstalledError: No such QP solver here.
        SolverFailedError: No route produced a certified answer.
        InfeasibleLimitationsError: The rows contradict each other and
            ``on_infeasible="raise"``.
    """
    if not isinstance(problem, JointProblem):
        raise InvalidInputError("problem", "expected a qpslide.JointProblem")
    if method is None:  # (a tick's problem is never task_space: "face")
        closed = problem.task_space and not _task_space_misfit(problem)
        method = "enumeration" if closed else "face"
    solver = _check_options(method, solver, fallback, on_infeasible)
    if workspace is not None and not isinstance(workspace, JointWorkspace):
        raise InvalidInputError(
            "workspace", "expected a qpslide.methods.daqp_joint.JointWorkspace"
        )
    if method in TASK_SPACE_METHODS:
        why = _task_space_misfit(problem)
        if why:
            raise InvalidInputError(
                "method",
                f"{method!r} is the 3-D stack's, for a problem over the task "
                f"velocity itself in R^2 or R^3 (JointProblem.of_rows) with unit "
                f"weights and no posture target; this one {why}: use "
                "method='face' or 'active_set'",
            )
        answer = solve(
            problem.rows,
            problem.v_user,
            method=method,
            fallback=fallback,
            on_infeasible=on_infeasible,
        )
        return _from_task_space(problem, answer)
    exact = _exact(problem, method, solver, fallback, on_infeasible, workspace)
    return tolerant(problem, exact)


def _task_space_misfit(problem: JointProblem) -> str:
    r"""Why the 3-D stack cannot answer ``problem`` exactly (empty when it can).

    It answers :math:`\min \|v - v_u\|^2` s.t. :math:`A v \ge b` in R^2 and
    R^3: the problem's with :math:`J = I`, :math:`W = I`. The posture target
    cannot change that answer (level 2 is the single point :math:`v_m`), but
    it enters the joint contract's scale ``s``, so it is refused rather than
    ignored. A task tolerance is allowed: with :math:`J = I` it never acts
    (:mod:`~qpslide.joint_sliding.task_tolerance`: no null space).
    """
    if not problem.task_space:
        return "has a Jacobian that is not the identity"
    if problem.nv not in (2, 3):
        return f"has n = {problem.nv}"
    if (problem.weights != 1.0).any():
        return "has weights other than 1"
    if problem.qdot_target.any():
        return "has a posture target"
    return ""


def _from_task_space(problem: JointProblem, answer: SlidingResult) -> JointResult:
    r"""The 3-D stack's answer to a task-space problem, as a ``JointResult``.

    With :math:`J = I`, ``qdot`` is the velocity; the scale is the joint
    contract's (:math:`\|v_u\|` or the largest demand, as in 3-D); the
    relaxation zeros when nothing was lowered (the joint results' convention).
    """
    velocity = answer.velocity
    relaxation = answer.relaxation
    return JointResult(
        qdot=velocity.copy(),
        velocity=velocity,
        v_user=problem.v_user.copy(),
        active=answer.active,
        active_labels=answer.active_labels,
        method=answer.method,
        solver=answer.solver,
        certificate=None,
        relaxation=np.zeros(problem.m) if relaxation is None else relaxation,
        fallback=answer.fallback,
        fallback_reason=answer.fallback_reason,
        scale=max(_length(problem.v_user), problem.rows.demand()),
    )


def _exact(  # type: ignore[no-untyped-def]
    problem, method, solver, fallback, on_infeasible, workspace
) -> JointResult:
    """The exact lexicographic answer, certified (:func:`solve_joint`'s routes)."""
    rows = problem.rows
    U1, sigma, V = problem.decomposition()
    r, nv, m = sigma.shape[0], problem.nv, rows.m
    cu = U1.T @ problem.weighted()[1]
    speed = _length(cu / sigma) if r else 0.0
    level1_scale = max(speed, rows.demand())
    scale = max(level1_scale, _length(problem.qdot_target))
    if scale == 0.0:  # J^T W v_u = 0, q_p = 0, h <= 0: q = 0 is the answer
        return _finish(problem, np.zeros(nv), 0.0, np.zeros(m), method, solver, "")
    if not scale < MAX_SCALE:
        raise InvalidInputError(
            "v_user" if speed >= scale else "rows",
            f"the velocity scale {scale:.3g} reaches {MAX_SCALE:.0e}: the solvers "
            "square it; use other units",
        )
    # the unit of xi: level 1's own scale, so that q_p (level 2 only) changes
    # nothing in level 1, not even its tolerances
    unit = level1_scale if level1_scale > 0.0 else scale
    data = _Scaled(
        A=_task_parts_exact(rows.unit_normals @ V, r),
        sigma=sigma,
        c=cu / unit,
        xi_p=V.T @ problem.qdot_target / unit,
    )
    b = np.maximum(rows.unit_offsets / unit, -FAR)
    if method != "face":
        return _exact_routes(
            problem, data, b, unit, scale, method, solver, fallback, on_infeasible, ""
        )
    answer, why = _face_route(problem, data, b, unit, scale, workspace, on_infeasible)
    if answer is not None:
        return answer
    try:
        return _exact_routes(
            problem, data, b, unit, scale, method, None, True, on_infeasible, why
        )
    except SolverFailedError:
        if on_infeasible != "least_violation":
            raise
        # the last resort: the relaxed rows thickened (THICKEN) for the search
        answer, _ = _face_route(
            problem, data, b, unit, scale, workspace, on_infeasible, THICKEN
        )
        if answer is None:
            raise
        return replace(
            answer,
            fallback=True,
            fallback_reason=f"{why}; the exact method failed too: answered on "
            "the relaxed rows lowered a little more (result.relaxation)",
        )


def _exact_routes(  # type: ignore[no-untyped-def]
    problem, data, b, unit, scale, method, solver, fallback, on_infeasible, why
) -> JointResult:
    """The exact phase 1, then the QP route (``method="qp"``), then the active set."""
    V, nv = problem.decomposition()[2], problem.nv
    feasibility = _feasibility(problem, data, b, unit, method, on_infeasible)
    b, start, relaxation, pinned = feasibility
    if method == "qp":
        try:
            xi, error = _qp_route(data, b, solver)  # type: ignore[arg-type]
            q = V @ xi * unit
            cert = _certify(problem, q, relaxation, scale, error * unit)
            if not cert.accepted and not _level1_only(problem, cert, scale):
                raise _RejectedError(f"answer {cert.reason}")
        except _RejectedError as err:
            if not fallback:
                raise SolverFailedError(
                    str(solver),
                    str(err),
                    fallback=False,
                    advice="Use method='active_set' (exact), another solver, or "
                    "fallback=True",
                ) from None
            why = str(err)
        else:
            return _finish(problem, q, scale, relaxation, method, solver, "", cert)
    if start is None:
        start = np.zeros(nv) if not (b > 0).any() else _phase1(data.A, b)[1]
    try:
        xi = _active_set_route(data, b, start, [])
    except active_set.ActiveSetError as err:
        if not pinned:
            raise SolverFailedError("active_set", str(err)) from None
        # a thin relaxed set (cycling on its slab): phase 1's support as
        # equalities (_phase1; only then: its numerical rank may pin a
        # direction that is free to the contract's tolerance)
        try:
            xi = _active_set_route(data, b, start, pinned)
        except active_set.ActiveSetError as again:
            raise SolverFailedError("active_set", str(again)) from None
    q = V @ xi * unit
    cert = _certify(problem, q, relaxation, scale, 0.0)
    if not cert.accepted and not _level1_only(problem, cert, scale):
        raise SolverFailedError("active_set", f"answer {cert.reason}")
    return _finish(problem, q, scale, relaxation, method, solver, why, cert)


def _task_parts_exact(A: np.ndarray, r: int) -> np.ndarray:
    r"""The rows in :math:`\xi`, with null-space parts of rounding size made 0.

    A row in the range of :math:`J^T` (a task-space row, :math:`\hat g_i = J^T
    n_i`) has a null-space part :math:`V_2^T \hat g_i` of 1e-17, not 0. Where
    such rows span task space (the apex of a pointed cone), a solver moving
    :math:`z`, on which level 1 has no cost, by 1e15 meets them in floats while
    missing them by 0.756 in exact arithmetic (ProxQP, and the active-set
    method before its cut-off, measured): level 1 sees them as they are, with
    no null-space part. Parts of at most ``NULL_ROW_MIN`` are those level 2
    already ignores (:func:`~qpslide.joint_sliding.levels._level2`); the
    certificate and the gate check the answer against the rows as given.
    """
    if r == A.shape[1]:
        return A
    null = np.sqrt(np.einsum("ij,ij->i", A[:, r:], A[:, r:])) <= NULL_ROW_MIN
    if null.any():
        A[np.ix_(null, np.arange(r, A.shape[1]))] = 0.0
    return A


def _level1_only(problem: JointProblem, cert: JointCertificate, scale: float) -> bool:
    """Whether only level 2 failed the certificate, and a task tolerance may answer.

    Every row met and level 1's KKT at rounding level certify :math:`v_m`
    (unique) whatever level 2 did; a level 2 too thin to certify (a sliver:
    multipliers of 1e7 and more, their products' rounding above the
    certificate's tolerance) is then what the task tolerance answers. The
    answer is returned with its refused certificate, and
    :func:`~qpslide.joint_sliding.task_tolerance.tolerant` raises unless its
    checked tolerant answer replaces it.
    """
    return (
        problem.task_tolerance > 0.0
        and cert.primal_violation <= FEAS_RTOL * scale
        and cert.level1_residual <= KKT_RTOL
    )


def _check_options(
    method: str, solver: str | None, fallback: bool, on_infeasible: str
) -> str | None:
    if method not in METHODS:
        raise UnknownMethodError(str(method), METHODS)
    if on_infeasible not in ON_INFEASIBLE:
        raise InvalidInputError("on_infeasible", f"expected one of {ON_INFEASIBLE}")
    if not isinstance(fallback, bool):
        raise InvalidInputError("fallback", f"expected True or False, got {fallback!r}")
    if method != "qp":
        if solver is not None:
            raise InvalidInputError(
                "solver", f"only used with method='qp', not {method!r}"
            )
        return None
    solver = DEFAULT_SOLVER if solver is None else solver
    if not isinstance(solver, str):
        raise InvalidInputError("solver", f"expected a solver name, got {solver!r}")
    qp_backends.get_backend(solver)  # raises now for unknown or missing solvers
    return solver


__all__ = ["METHODS", "ON_INFEASIBLE", "TASK_SPACE_METHODS", "solve_joint"]
