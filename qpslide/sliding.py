r"""The public sliding call: the allowed velocity closest to the user's.

.. math::  v_m = \arg\min_v \|v - v_u\|^2 \quad \text{s.t.} \quad A v \ge b

Methods:
* ``"enumeration"`` (default): exact closed form in R^2 and R^3
  (:mod:`qpslide.methods.enumeration`, proof in its docstring).
* ``"qp"``: a QP backend, any dimension (:mod:`qpslide.methods.qp`); every answer
  is certified (:mod:`qpslide.methods.certificate`). A failed or rejected solve is
  replaced by the exact enumeration when ``fallback=True`` and ``n`` is 2 or 3
  (``result.fallback`` says so); otherwise :class:`~qpslide.errors.SolverFailedError`.
* ``"paper"``: the paper's literal rule (:mod:`qpslide.methods.paper`), ``b = 0``
  only; feasible, but not the projection (can be faster than the user asked).

The tolerance contract. Every row is measured in its own units, as the signed
distance of the answer to its plane, :math:`(\hat a_i^T v - \hat b_i)` on the unit
row :math:`\hat a_i = a_i/\|a_i\|`, :math:`\hat b_i = b_i/\|a_i\|` [m/s for
end-effector rows], and every answer of every method and backend satisfies

.. math::  \hat a_i^T v_m - \hat b_i \ \ge\ -\,\mathtt{FEAS\_RTOL}\ s
           \quad \text{for every row } i, \qquad
           s = \max\big(\|v_u\|,\ \max_i \max(\hat b_i, 0)\big),

:data:`FEAS_RTOL` = 1e-9: ``s`` is the velocity scale of the problem, the user's
speed or the largest speed a row demands (a positive offset is met only by moving
at least that fast). No other row enters it: a row with a tiny normal or a huge
negative offset changes nobody's tolerance. That gate is applied to every answer
before it is returned; an answer that fails it raises
:class:`~qpslide.errors.SolverFailedError`, whatever the backend reported.

Rows that cannot bind are handled on purpose: a row with :math:`\hat b_i <
-2 s` (:data:`IRRELEVANT`) is met with a margin by every velocity the answer can
be when the offsets are :math:`\le 0`; it is set aside before solving (so that no
solver sees its huge offset), and the answer is checked on it, then kept only if
it meets it strictly, else the whole set is solved (:func:`_solve_relevant`).

A scale of :data:`MAX_SCALE` (1e140) or more is refused (the solvers square it);
one below :data:`MIN_SCALE` (1e-140), whose squares would underflow, is solved
multiplied by a power of two, exactly.

Infeasible sets (possible only when some :math:`b_i > 0`) raise
:class:`~qpslide.errors.InfeasibleLimitationsError` naming the conflicting rows, or,
with ``on_infeasible="least_violation"``, relax each row's offset by the least
amount that makes the rows consistent (:mod:`qpslide.methods.least_violation`) and
answer the relaxed problem; ``result.relaxation`` reports the amounts.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike

from qpslide import checks
from qpslide.errors import (
    InfeasibleLimitationsError,
    InvalidInputError,
    QPSlideError,
    SolverFailedError,
    UnknownMethodError,
)
from qpslide.halfspaces import HalfSpaces, as_vector, plain_unit_rows
from qpslide.methods import certificate, enumeration, least_violation, paper, qp
from qpslide.result import SlidingResult

_FLOAT64 = np.dtype(np.float64)  # ``dtype is _FLOAT64``: 0.1 us, ``==``: 0.4
METHODS = ("enumeration", "qp", "paper")
ON_INFEASIBLE = ("raise", "least_violation")
#: Largest m solved on Python floats end to end. Measured on the benchmark's
#: machine the float path is the cheaper one up to 64 rows at least (at m = 30:
#: slide() 52 against 167 us through HalfSpaces, solve() 41 against 81 us);
#: beyond, the kernel's own cost dominates either way.
FAST_MAX_ROWS = 64
#: Default backend of ``method="qp"``.
DEFAULT_SOLVER = "daqp"
#: Largest violation of a unit row an answer may have, relative to the scale.
FEAS_RTOL = 1e-9
#: Slack under which a row counts as tight (active), relative to the scale.
ACTIVE_RTOL = 1e-7
#: Largest distance of a certified QP answer to the optimum, relative to the scale.
ACCURACY_RTOL = 1e-7
#: Largest accepted scale max(|v_u|, |b_i|): the solvers square it, divided by
#: PARALLEL = 1e-12 for nearly parallel rows, and (1e140 / 1e-12)^2 is finite.
MAX_SCALE = 1e140
#: Rows with a unit offset below ``-IRRELEVANT`` times the scale cannot bind
#: when the offsets are <= 0 (``|v_m| <= |v_u|``): they are set aside, and the
#: answer is checked on them (:func:`_solve_relevant`).
IRRELEVANT = 2.0
#: Below this scale, whose square could underflow, the problem is solved
#: multiplied by a power of two (exactly).
MIN_SCALE = 1e-140
#: Longest answer accepted, relative to the scale s: the slacks of an answer of
#: length L are computed with a rounding error of a few eps L, which must stay
#: below FEAS_RTOL s (eps 1e5 s ~ 2e-11 s). Only nearly opposite rows with
#: positive offsets ask for such answers.
MAX_ANSWER = 1e5
#: Rows relaxed by more than this (relative) in phase 1 are the conflicting ones;
#: phase 1's regularisation relaxes consistent rows by ~1e-10 relative at most.
CONFLICT_RTOL = 1e-7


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
    :data:`FAST_MAX_ROWS` rows, lists or tuples of floats and ints, or float64
    arrays) are read, projected and gated on Python floats
    (:func:`~qpslide.halfspaces.plain_unit_rows`, :func:`_project_gated`): no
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
        vl = _python_vector(v_user)
        unit = None if vl is None else plain_unit_rows(normals, offsets, len(vl))
        if unit is not None and len(unit[0]) <= FAST_MAX_ROWS:
            answer = _project_gated(*unit, vl, False)
            if answer is not None:
                return np.array(answer[0])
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


def solve(
    problem: HalfSpaces,
    v_user: ArrayLike,
    *,
    method: str = "enumeration",
    solver: str | None = None,
    fallback: bool = True,
    on_infeasible: str = "raise",
) -> SlidingResult:
    """Solve a built problem and say which limitations shaped the answer.

    Args:
        problem: The limitations.
        v_user: The user's velocity, shape (problem.n,).
        method: ``"enumeration"``, ``"qp"`` or ``"paper"``.
        solver: QP backend (``method="qp"`` only); see
            :func:`qpslide.methods.qp.get_backend`.
        fallback: With ``method="qp"``, answer by the exact enumeration when the
            backend fails or its answer is rejected (n = 2 or 3 only).
        on_infeasible: ``"raise"`` or ``"least_violation"``.

    Returns:
        A :class:`~qpslide.result.SlidingResult`. Its velocity violates no row
        by more than ``FEAS_RTOL * s`` in that row's own units, with ``s =
        max(|v_u|, max_i max(b_i / |a_i|, 0))`` (the module docstring's
        tolerance contract); ``result.active`` lists the rows within
        ``ACTIVE_RTOL * s`` of tight.

    Raises:
        InvalidInputError: ``v_user`` of the wrong shape or not finite; a
            scale ``max(|v_u|, b_i / |a_i|)`` of :data:`MAX_SCALE` or more; a
            ``solver`` without ``method="qp"``; the enumeration or the paper's
            rule outside R^2/R^3; the paper's rule with non-zero offsets.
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
        method == "enumeration"
        and solver is None
        and on_infeasible in ON_INFEASIBLE
        and isinstance(problem, HalfSpaces)
    ):
        fast = _enumerate_fast(problem, v_user)
        if fast is not None:
            return fast
    if not isinstance(problem, HalfSpaces):
        raise InvalidInputError("problem", "expected a qpslide.HalfSpaces")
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
    answer = _answer(problem, b, v_u, method, solver, fallback, scale)
    relaxation = None
    if answer is None:  # infeasible
        relaxed = least_violation.relaxed_offsets(A, b / scale, v_u / scale) * scale
        conflict = np.flatnonzero(b - relaxed > CONFLICT_RTOL * scale)
        if on_infeasible == "raise":
            _raise_infeasible(problem, conflict, (b - relaxed) * problem.norms)
        # least violation: the relaxed problem is answered even when every
        # relaxation is below CONFLICT_RTOL (rows conflicting by a hair)
        answer = _answer(problem, relaxed, v_u, method, solver, fallback, scale)
        if answer is None:
            raise QPSlideError("the relaxed limitations are still infeasible (a bug)")
        b = relaxed
        relaxation = (problem.unit_offsets - relaxed) * problem.norms
    velocity, cert, why = answer
    _check_length(velocity, scale, solver or method)
    slack = A @ velocity - b
    _gate(slack, feas_tol, solver or method)
    return _result(
        problem, v_u, velocity, method, solver, scale, slack, cert, why, relaxation
    )


def _check_length(velocity: np.ndarray, scale: float, route: str) -> None:
    """Refuse an answer longer than ``MAX_ANSWER * scale`` (see :data:`MAX_ANSWER`).

    Raises:
        SolverFailedError: ``|v_m| > MAX_ANSWER * s`` (or NaN).
    """
    length = math.hypot(*velocity.tolist())
    if not length <= MAX_ANSWER * scale:
        raise SolverFailedError(
            str(route),
            f"the answer is {length / scale:.3g} times the problem's velocity scale "
            f"(> {MAX_ANSWER:.0e}): nearly opposite rows with positive offsets ask "
            "for it, and its rows cannot be checked to the tolerance contract in "
            "floating point; lower the positive offsets",
        )


def _gate(slack: np.ndarray, tol: float, route: str) -> None:
    """The gate: nothing that violates a row by more than ``tol`` leaves.

    ``not slack >= -tol`` so that NaN slacks fail it too.

    Raises:
        SolverFailedError: A slack below ``-tol`` (or NaN).
    """
    if not slack.min() >= -tol:
        raise SolverFailedError(
            str(route), f"answer violates a row by {-slack.min():.3g}"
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
    _gate(problem.unit_normals @ velocity - b, FEAS_RTOL * scale, solver or method)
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


def _enumerate_fast(problem: HalfSpaces, v_user: object) -> SlidingResult | None:
    """:func:`solve` by the enumeration on Python floats, for small problems.

    The same answer, gate and active set as the general path, without numpy
    calls on the way (their overhead dominates at the paper's sizes); the
    result's diagnostics (``v_user`` as an array, ``active_labels``,
    ``modified``) are built when read. Returns ``None`` whenever the general
    path has something to say: bad input, a zero-scale problem, an
    infeasible set, a large m.
    """
    rows, offsets, demand, homogeneous = problem.python_rows()
    n = len(rows[0]) if rows else problem.n  # (the property costs ~0.4 us here)
    if (n != 2 and n != 3) or len(rows) > FAST_MAX_ROWS:
        return None
    vl = _python_vector(v_user, n)
    if vl is None:
        return None
    if not rows:  # nothing limits the user
        return SlidingResult(np.array(vl), vl, (), (), "enumeration")
    answer = _project_gated(rows, offsets, demand, homogeneous, vl, True)
    if answer is None:
        return None
    v, active = answer
    return SlidingResult(
        np.array(v), vl, active, None, "enumeration", labels=problem.labels
    )


def _project_gated(  # type: ignore[no-untyped-def]
    rows, offsets, demand, homogeneous, vl, with_active
) -> tuple[tuple[float, ...], list[int] | None] | None:
    r"""The enumeration's answer on Python floats, gated, and its active rows.

    Args:
        rows: The unit normals, m >= 1 sequences of n floats.
        offsets: The unit offsets, m floats.
        demand: :math:`\max(0, \max_i \hat b_i)`.
        homogeneous: Whether every offset is zero.
        vl: The user's velocity, n = 2 or 3 finite floats.
        with_active: Whether to list the active rows (:func:`solve` does,
            :func:`slide` does not: it returns the velocity only).

    (The first four as :meth:`HalfSpaces.python_rows` gives them.)

    Returns:
        ``(velocity, active)``, the answer as a tuple of floats and the rows
        within ``ACTIVE_RTOL * s`` of tight (``None`` unless ``with_active``),
        after the gate of the module's tolerance contract (every slack ``>=
        -FEAS_RTOL * s`` on unit rows, ``s = max(|v_u|, demand)``; rows with
        :math:`\hat b_i < -2 s` set aside, and kept only if they stay loose,
        as :func:`_solve_relevant` does); or ``None`` when the general path
        must answer: a scale outside ``[MIN_SCALE, MAX_SCALE)`` (0 included),
        an infeasible set, a failed gate, a set-aside row that binds.
    """
    n = len(vl)
    if n == 3:
        x, y, z = vl
        speed = math.sqrt(x * x + y * y + z * z)
        project = enumeration.project3
    else:
        x, y = vl
        speed = math.sqrt(x * x + y * y)
        project = enumeration.project2
    scale = speed if speed > demand else demand
    if not MIN_SCALE <= scale < MAX_SCALE:  # (0 included) the general path's
        return None
    tol = FEAS_RTOL * scale
    far = -IRRELEVANT * scale
    aside = False
    if not homogeneous:
        for b in offsets:
            if b < far:
                aside = True
                break
    if aside:  # set aside, as _solve_relevant does
        kept = [i for i, b in enumerate(offsets) if not b < far]
        kept_offsets = [offsets[i] for i in kept]
        v = project(
            [rows[i] for i in kept], kept_offsets, vl, tol, not any(kept_offsets)
        )
    else:
        v = project(rows, offsets, vl, tol, homogeneous)
    if v is None:
        return None
    limit = MAX_ANSWER * scale  # (< 1e146: its square is finite)
    # The gate, on every row. Index loops: zip() and enumerate() objects cost
    # 2.5 us of a 4.7 us loop over 3 rows on the benchmark's CPython 3.11.
    if n == 3:
        x, y, z = v
        if not x * x + y * y + z * z <= limit * limit:  # the general path refuses
            return None
        if not (with_active or aside):  # slide(): the slacks only
            if homogeneous:
                for ax, ay, az in rows:
                    if not ax * x + ay * y + az * z >= -tol:  # (NaN too)
                        return None
            else:
                i = 0
                for ax, ay, az in rows:
                    if not ax * x + ay * y + az * z - offsets[i] >= -tol:
                        return None
                    i += 1
            return v, None
    else:
        x, y = v
        if not x * x + y * y <= limit * limit:
            return None
    if not aside:
        far = -math.inf
    active_tol, active, i = ACTIVE_RTOL * scale, [], 0
    if n == 3:
        for ax, ay, az in rows:
            b = offsets[i]
            slack = ax * x + ay * y + az * z - b
            if not slack >= -tol:  # (NaN too)
                return None  # the general path's gate reports it
            if slack <= active_tol:
                if b < far:  # a set-aside row binds: the general path's
                    return None
                active.append(i)
            i += 1
    else:
        for ax, ay in rows:
            b = offsets[i]
            slack = ax * x + ay * y - b
            if not slack >= -tol:
                return None
            if slack <= active_tol:
                if b < far:
                    return None
                active.append(i)
            i += 1
    return v, active


def _python_vector(value: object, n: int | None = None) -> Sequence[float] | None:
    """``value`` as finite Python floats, or ``None`` (the general path judges).

    ``n`` of them; 2 or 3 when ``n`` is None. A list or tuple of floats is
    returned as it is (it is only read); 3-vectors are checked unrolled (a
    loop or a builtin call per element costs more than the test).
    """
    kind = type(value)
    if kind is np.ndarray:
        if value.dtype is not _FLOAT64 or value.ndim != 1:  # type: ignore[attr-defined]
            return None
        out = value.tolist()  # type: ignore[attr-defined]
    elif kind is list or kind is tuple:
        out = value
    else:
        return None
    size = len(out)  # type: ignore[arg-type]
    if size != n if n is not None else size != 3 and size != 2:
        return None
    if size == 3:
        x, y, z = out  # type: ignore[misc]
        if type(x) is float and type(y) is float and type(z) is float:
            return out if math.isfinite(x + y + z) else None  # type: ignore[return-value]
    if not {type(x) for x in out} <= {float, int}:  # type: ignore[attr-defined]
        return None
    try:
        out = [float(x) for x in out]  # type: ignore[attr-defined]
    except OverflowError:  # an int beyond the floats
        return None
    # (finite input whose sum overflows goes the general way too)
    return out if math.isfinite(sum(out)) else None


def check_options(
    method: str,
    solver: str | None,
    on_infeasible: str = "raise",
    n: int = 3,
    homogeneous: bool = True,
) -> str | None:
    """The options of :func:`solve`, checked; the QP backend's name, if any.

    Args:
        method: As in :func:`solve`.
        solver: As in :func:`solve`.
        on_infeasible: As in :func:`solve`.
        n: Dimension of the velocity.
        homogeneous: Whether every offset is 0 (``method="paper"`` needs it).

    Returns:
        The solver name ``method="qp"`` will use (its default filled in), else
        ``None``.

    Raises:
        UnknownMethodError, UnknownSolverError, SolverNotInstalledError,
        InvalidInputError: As :func:`solve` does.
    """
    if method not in METHODS:
        raise UnknownMethodError(str(method), METHODS)
    if on_infeasible not in ON_INFEASIBLE:
        raise InvalidInputError("on_infeasible", f"expected one of {ON_INFEASIBLE}")
    if method != "qp":
        if solver is not None:
            raise InvalidInputError(
                "solver", f"only used with method='qp', not {method!r}"
            )
        if n not in (2, 3):
            raise InvalidInputError(
                "normals",
                f"method {method!r} works in R^2 and R^3, got n = {n}; use method='qp'",
            )
        if method == "paper" and not homogeneous:
            raise InvalidInputError(
                "offsets", "the paper's rule is defined for b = 0 only"
            )
        return None
    solver = DEFAULT_SOLVER if solver is None else solver
    if not isinstance(solver, str):
        raise InvalidInputError("solver", f"expected a solver name, got {solver!r}")
    qp.get_backend(solver)  # raises now for unknown or missing solvers
    return solver


def _answer(problem, b, v_u, method, solver, fallback, scale):  # type: ignore[no-untyped-def]
    """``(velocity, certificate, fallback_reason)``, or ``None`` when infeasible."""
    tol = FEAS_RTOL * scale
    if method == "paper":
        return paper.paper_rule(problem.unit_normals, v_u, tol), None, ""
    if method == "enumeration":
        v = _enumerate(problem, b, v_u, tol)
        return None if v is None else (v, None, "")
    return _qp_answer(problem, b, v_u, solver, fallback, scale)


def _enumerate(problem: HalfSpaces, b: np.ndarray, v_u: np.ndarray, tol: float):  # type: ignore[no-untyped-def]
    project = enumeration.project3 if problem.n == 3 else enumeration.project2
    offsets = b.tolist()
    v = project(
        problem.unit_normals.tolist(), offsets, v_u.tolist(), tol, not any(offsets)
    )
    return None if v is None else np.array(v)


def _qp_answer(problem, b, v_u, solver, fallback, scale):  # type: ignore[no-untyped-def]
    A = problem.unit_normals
    backend = qp.get_backend(solver)
    writable = np.array(A)  # some backends refuse read-only buffers
    try:
        raw = backend(writable, b / scale, v_u / scale) * scale
    except qp.BackendError as err:
        reason, cert = str(err), None
    else:
        cert = certificate.certify(
            A,
            b,
            v_u,
            raw,
            feas_tol=FEAS_RTOL * scale,
            active_tol=ACTIVE_RTOL * scale,
            accuracy=ACCURACY_RTOL * scale,
        )
        if cert.accepted:
            return raw, cert, ""
        reason = f"answer {cert.reason}"
    if fallback and problem.n in (2, 3):
        v = _enumerate(problem, b, v_u, FEAS_RTOL * scale)
        return None if v is None else (v, cert, reason)
    if (b > 0).any():  # only then can the rows be inconsistent
        relaxed = least_violation.relaxed_offsets(A, b / scale, v_u / scale) * scale
        if (b - relaxed > CONFLICT_RTOL * scale).any():
            return None
    raise SolverFailedError(solver, reason, fallback=fallback, n=problem.n)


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
