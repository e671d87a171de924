r"""The public 3-D calls, :func:`slide` and :func:`solve`: the general path.

Small problems on plain floats are answered by :mod:`qpslide.sliding.floats`;
everything else is checked here, scaled when its squares would underflow, freed
of the rows that cannot bind, answered by the chosen method
(:mod:`qpslide.sliding.answers`) and gated (:mod:`qpslide.sliding.contract`).
"""

from __future__ import annotations

import dataclasses
import math
from typing import TYPE_CHECKING, overload

import numpy as np
from numpy.typing import ArrayLike

from qpslide import checks
from qpslide.errors import (
    InfeasibleLimitationsError,
    InvalidInputError,
    QPSlideError,
    UnknownMethodError,
)
from qpslide.halfspaces import HalfSpaces, as_vector
from qpslide.joint_problem import JointProblem
from qpslide.methods import least_violation
from qpslide.result import SlidingResult
from qpslide.sliding import answers, floats
from qpslide.sliding.contract import (
    ACTIVE_RTOL,
    CONFLICT_RTOL,
    FEAS_RTOL,
    IRRELEVANT,
    MAX_SCALE,
    MIN_SCALE,
    check_length,
    gate,
)
from qpslide.sliding.options import METHODS, ON_INFEASIBLE, check_options

if TYPE_CHECKING:
    from qpslide.joint_result import JointResult


def slide(
    v_user: ArrayLike,
    normals: ArrayLike,
    offsets: ArrayLike | None = None,
    *,
    method: str = "enumeration",
    solver: str | None = None,
) -> np.ndarray:
    """The sliding velocity: ``v_user`` projected onto ``{v : normals v >= offsets}``.

    With the enumeration, small problems (n = 2 or 3, at most
    :data:`~qpslide.sliding.floats.FAST_MAX_ROWS` rows, lists or tuples of
    floats and ints, or float64 arrays) are read, projected and gated on Python
    floats (:func:`~qpslide.sliding.floats.slide_floats`): no
    :class:`HalfSpaces` is built, as its numpy checks of tiny arrays cost ~8x
    the whole call at m = 1. Anything else, bad input included, goes through
    ``solve(HalfSpaces(normals, offsets), v_user)``: the same answer, gate and
    errors either way.

    Args:
        v_user: The velocity the user commands, shape (n,) (for the end-effector,
            [m/s] in the base frame).
        normals: Row normals :math:`A`, shape (m, n).
        offsets: Offsets :math:`b`, shape (m,); ``None`` for zeros.
        method: ``"enumeration"``, ``"qp"`` or ``"paper"``.
        solver: The QP backend for ``method="qp"`` (default ``"daqp"``).

    Returns:
        The sliding velocity, shape (n,).

    Raises:
        InvalidInputError: Bad shapes, NaN/inf, zero normals, a method that does
            not fit the problem.
        UnknownMethodError, UnknownSolverError, SolverNotInstalledError,
        SolverFailedError, InfeasibleLimitationsError: see :func:`solve`.
    """
    if method == "enumeration" and solver is None:  # on floats when it can
        answer = floats.slide_floats(v_user, normals, offsets)
        if answer is not None:
            return answer
    if method is None:  # (solve's None is a JointProblem's default; not slide's)
        raise UnknownMethodError("None", METHODS)
    n = _length(v_user)  # so that no rows ([]) means no limitation on v_user
    return solve(
        HalfSpaces(normals, offsets, n=n), v_user, method=method, solver=solver
    ).velocity


def _length(value: ArrayLike) -> int | None:
    """``len(value)`` of a vector-like ``value``; ``None`` when it has none."""
    try:
        return len(value)  # type: ignore[arg-type]
    except TypeError:
        return None


@overload
def solve(
    problem: HalfSpaces,
    v_user: ArrayLike,
    *,
    method: str | None = None,
    solver: str | None = None,
    fallback: bool = True,
    on_infeasible: str = "raise",
) -> SlidingResult: ...


@overload
def solve(
    problem: JointProblem,
    v_user: None = None,
    *,
    method: str | None = None,
    solver: str | None = None,
    fallback: bool = True,
    on_infeasible: str = "raise",
) -> JointResult: ...


def solve(
    problem: HalfSpaces | JointProblem,
    v_user: ArrayLike | None = None,
    *,
    method: str | None = None,
    solver: str | None = None,
    fallback: bool = True,
    on_infeasible: str = "raise",
) -> SlidingResult | JointResult:
    """Solve a built problem and say which limitations shaped the answer.

    One entry for the one problem (:mod:`qpslide.joint_problem`): rows over
    the velocity itself are answered here; a
    :class:`~qpslide.joint_problem.JointProblem` (any dimension, ``v_user``
    inside it) is handed to :func:`~qpslide.joint_sliding.solve_joint` with
    the same options, whose default for a task-space problem in R^2 or R^3 is
    this call's enumeration.

    Args:
        problem: The limitations, or a ``JointProblem``.
        v_user: The user's velocity, shape (problem.n,); ``None`` with a
            ``JointProblem`` (it carries its own).
        method: ``"enumeration"`` (``None``, the default), ``"qp"`` or
            ``"paper"``; with a ``JointProblem`` any method of
            :func:`~qpslide.joint_sliding.solve_joint` (``None``: its
            default).
        solver: QP backend (``method="qp"`` only); see
            :func:`qpslide.methods.qp.get_backend`.
        fallback: With ``method="qp"``, answer by the exact enumeration when the
            backend fails or its answer is rejected (n = 2 or 3 only).
        on_infeasible: ``"raise"`` or ``"least_violation"``.

    Returns:
        A :class:`~qpslide.result.SlidingResult` (with a ``JointProblem``,
        :func:`~qpslide.joint_sliding.solve_joint`'s
        :class:`~qpslide.joint_result.JointResult`; both are a
        :class:`~qpslide.result.Result`). Its velocity violates no row
        by more than ``FEAS_RTOL * s`` in that row's own units, with ``s =
        max(|v_u|, max_i max(b_i / |a_i|, 0))`` (the module docstring's
        tolerance contract); ``result.active`` lists the rows within
        ``ACTIVE_RTOL * s`` of tight.

    Raises:
        InvalidInputError: ``v_user`` of the wrong shape or not finite; a
            scale ``max(|v_u|, b_i / |a_i|)`` of :data:`MAX_SCALE` or more; a
            ``solver`` without ``method="qp"``; the enumeration or the paper's
            rule outside R^2/R^3; the paper's rule with non-zero offsets;
            ``v_user`` missing with rows, or given with a ``JointProblem``;
            ``problem`` neither. With a ``JointProblem``, whatever
            :func:`~qpslide.joint_sliding.solve_joint` raises.
        UnknownMethodError: ``method`` is not one of :data:`METHODS`.
        UnknownSolverError: No such QP solver.
        SolverNotInstalledError: The solver's package is missing.
        SolverFailedError: The backend's answer was rejected and no fallback
            applies.
        InfeasibleLimitationsError: The rows contradict each other and
            ``on_infeasible="raise"``.
    """
    if fallback is not True and fallback is not False:
        checks.flag("fallback", fallback)  # raises unless a numpy bool
    if (
        (method is None or method == "enumeration")
        and solver is None
        and on_infeasible in ON_INFEASIBLE
        and isinstance(problem, HalfSpaces)
    ):
        fast = floats.enumerate_fast(problem, v_user)
        if fast is not None:
            return fast
    if not isinstance(problem, HalfSpaces):
        if isinstance(problem, JointProblem):
            options = (method, solver, fallback, on_infeasible)
            return _solve_joint(problem, v_user, *options)
        raise InvalidInputError(
            "problem", "expected a qpslide.HalfSpaces or a qpslide.JointProblem"
        )
    if v_user is None:
        raise InvalidInputError(
            "v_user", "the user's velocity is needed with rows (a HalfSpaces)"
        )
    if method is None:
        method = "enumeration"
    v_u = as_vector(v_user, "v_user", problem.n)
    solver = check_options(
        method, solver, on_infeasible, problem.n, problem.homogeneous
    )
    with np.errstate(over="ignore", under="ignore"):  # both handled below
        square = float(v_u @ v_u)
    # |v| without over- or underflow (hypot only where the square would)
    speed = (
        math.sqrt(square) if 1e-280 < square < math.inf else math.hypot(*v_u.tolist())
    )
    demand = problem.demand()
    scale = max(speed, demand)
    if problem.m == 0 or scale == 0.0:
        return _result(problem, v_u, v_u.copy(), method, solver, scale)
    if not scale < MAX_SCALE:
        raise InvalidInputError(
            "v_user" if not speed < demand else "offsets",
            f"|v_user| or b_i / |a_i| reach {MAX_SCALE:.0e}: the solvers square "
            "them and would overflow; scale the problem (other units)",
        )
    options = (method, solver, fallback, on_infeasible)
    if float(problem.unit_offsets.min()) < -IRRELEVANT * scale:
        return _solve_relevant(problem, v_u, scale, *options)  # rows set aside
    return _solve_whole(problem, v_u, scale, *options)


def _solve_joint(  # type: ignore[no-untyped-def]
    problem: JointProblem, v_user, method, solver, fallback, on_infeasible
) -> JointResult:
    """:func:`solve` of a ``JointProblem``: :func:`~qpslide.joint_sliding.solve_joint`.

    Imported here, not at the top: :mod:`qpslide.joint_sliding` imports this
    package (its constants, and this call for its task-space methods), so
    this is the one way back, taken only when a ``JointProblem`` comes.
    """
    from qpslide.joint_sliding.call import solve_joint

    if v_user is not None:
        raise InvalidInputError(
            "v_user",
            "a JointProblem carries its own v_user; call solve(problem) alone",
        )
    return solve_joint(
        problem,
        method=method,
        solver=solver,
        fallback=bool(fallback),  # (a numpy bool was accepted above)
        on_infeasible=on_infeasible,
    )


def _solve_whole(  # type: ignore[no-untyped-def]
    problem, v_u, scale, method, solver, fallback, on_infeasible
) -> SlidingResult:
    """:func:`solve` of a checked problem of scale ``0 < scale < MAX_SCALE``."""
    if scale < MIN_SCALE:  # their squares would underflow: solve it scaled up
        return _solve_rescaled(
            problem, v_u, scale, method, solver, fallback, on_infeasible
        )
    A, b = problem.unit_normals, problem.unit_offsets
    feas_tol = FEAS_RTOL * scale
    answer = answers.answer(problem, b, v_u, method, solver, fallback, scale)
    relaxation = None
    if answer is None:  # infeasible
        relaxed = least_violation.relaxed_offsets(A, b / scale, v_u / scale) * scale
        conflict = np.flatnonzero(b - relaxed > CONFLICT_RTOL * scale)
        if on_infeasible == "raise":
            _raise_infeasible(problem, conflict, (b - relaxed) * problem.norms)
        # least violation: the relaxed problem is answered even when every
        # relaxation is below CONFLICT_RTOL (rows conflicting by a hair)
        answer = answers.answer(problem, relaxed, v_u, method, solver, fallback, scale)
        if answer is None:
            raise QPSlideError("the relaxed limitations are still infeasible (a bug)")
        b = relaxed
        relaxation = (problem.unit_offsets - relaxed) * problem.norms
    velocity, cert, why = answer
    check_length(velocity, scale, solver or method)
    slack = A @ velocity - b
    gate(slack, feas_tol, solver or method)
    return _result(
        problem, v_u, velocity, method, solver, scale, slack, cert, why, relaxation
    )


def _solve_relevant(  # type: ignore[no-untyped-def]
    problem, v_u, scale, method, solver, fallback, on_infeasible
) -> SlidingResult:
    r""":func:`solve` without the rows that cannot bind, then checked on them.

    A row with :math:`\hat b_i < -` :data:`IRRELEVANT` :math:`s` is met with a
    margin by every velocity shorter than :math:`2 s`, and the answer is that
    short whenever the offsets are :math:`\le 0` (:math:`0` is then feasible
    and the projection, non-expansive, gives :math:`\|v_m\| \le \|v_u\|`).
    Such rows are set aside: the others are solved, and the answer is checked on
    the set-aside rows. If it meets each of them with a positive slack it is the
    projection onto the whole set (it is the projection onto a larger set and
    lies in the smaller one); otherwise the whole set is solved as it is.
    Nothing is relaxed: the gate still measures every row.
    """
    b = problem.unit_offsets
    far = b < -IRRELEVANT * scale
    kept = np.flatnonzero(~far)
    try:
        inner = solve(
            problem.subset(kept.tolist()),
            v_u,
            method=method,
            solver=solver,
            fallback=fallback,
            on_infeasible=on_infeasible,
        )
    except InfeasibleLimitationsError as err:  # its rows index the subset
        rows = kept[list(err.rows)].tolist()
        raise InfeasibleLimitationsError(rows, err.labels, err.violation) from None
    velocity = inner.velocity
    slack = problem.unit_normals @ velocity - b
    if not (slack[far] > ACTIVE_RTOL * scale).all():  # (NaN too) one may bind
        return _solve_whole(
            problem, v_u, scale, method, solver, fallback, on_infeasible
        )
    active = tuple(kept[list(inner.active)].tolist())
    relaxation = cert = None
    if inner.relaxation is not None:
        relaxation = np.zeros(problem.m)
        relaxation[kept] = inner.relaxation
    if inner.certificate is not None:  # one multiplier per row of the problem
        multipliers = np.zeros(problem.m)
        multipliers[kept] = inner.certificate.multipliers
        cert = dataclasses.replace(inner.certificate, multipliers=multipliers)
    return SlidingResult(
        velocity,
        v_u,
        active,
        None,
        inner.method,
        inner.solver,
        certificate=cert,
        fallback_reason=inner.fallback_reason,
        relaxation=relaxation,
        labels=problem.labels,
    )


def _solve_rescaled(  # type: ignore[no-untyped-def]
    problem, v_u, scale, method, solver, fallback, on_infeasible
) -> SlidingResult:
    """:func:`solve` of a problem of tiny scale, multiplied by a power of two.

    ``v_u`` and ``b`` times :math:`2^k` (exact, as is the way back) bring the
    scale near 1; the answer is that problem's divided by :math:`2^k`, checked
    against the given rows by the same gate. ``certificate`` (``method="qp"``)
    describes the scaled problem.
    """
    factor = math.ldexp(1.0, min(-math.frexp(scale)[1], 1000))  # finite
    inner = solve(
        HalfSpaces(problem.normals, problem.offsets * factor, problem.labels),
        v_u * factor,
        method=method,
        solver=solver,
        fallback=fallback,
        on_infeasible=on_infeasible,
    )
    velocity = inner.velocity / factor
    b = problem.unit_offsets
    if inner.relaxation is not None:
        b = b - inner.relaxation / factor / problem.norms
    gate(problem.unit_normals @ velocity - b, FEAS_RTOL * scale, solver or method)
    return SlidingResult(
        velocity,
        v_u,
        inner.active,
        inner.active_labels,
        inner.method,
        inner.solver,
        certificate=inner.certificate,
        fallback_reason=inner.fallback_reason,
        relaxation=None if inner.relaxation is None else inner.relaxation / factor,
    )


def _raise_infeasible(
    problem: HalfSpaces, rows: np.ndarray, violation: np.ndarray
) -> None:
    rows = rows if rows.size else np.flatnonzero(problem.offsets > 0)
    raise InfeasibleLimitationsError(
        rows.tolist(), [problem.labels[i] for i in rows], violation[rows].tolist()
    )


def _result(  # type: ignore[no-untyped-def]
    problem,
    v_u,
    velocity,
    method,
    solver,
    scale,
    slack=None,
    cert=None,
    why="",
    relaxation=None,
):
    if slack is None:
        slack = problem.slack(velocity)
    active = tuple(np.flatnonzero(slack <= ACTIVE_RTOL * scale).tolist())
    return SlidingResult(
        velocity,
        v_u,
        active,
        None,
        method,
        solver,
        certificate=cert,
        fallback_reason=why,
        relaxation=relaxation,
        labels=problem.labels,
    )
