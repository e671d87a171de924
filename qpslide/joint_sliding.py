r"""The joint-space sliding call: the reachable task velocity closest to the user's.

Solves the lexicographic problem of :mod:`qpslide.joint_problem`,

.. math::

    v_m = J \dot q^*,\ \dot q^* \in \arg\min \|J \dot q - v_u\|_W^2
    \ \text{s.t.}\ G \dot q \ge h; \qquad
    \dot q^* = \arg\min \|\dot q - \dot q_p\|^2
    \ \text{s.t.}\ J \dot q = v_m,\ G \dot q \ge h,

exactly: level 2 never bends :math:`v_m` (it is solved on the optimal face, not
added with a weight).

**Coordinates.** With the weighted Jacobian's SVD :math:`W^{1/2} J = U_1 \Sigma_1
V_1^T` (rank ``r``, :math:`V = [V_1\ V_2]` orthonormal, :math:`V_2` spanning
:math:`\ker J`) and :math:`\dot q = s\,V \xi`, :math:`\xi = (x, z)`:

.. math::  \|J \dot q - v_u\|_W^2 = s^2 \|\Sigma_1 x - c\|^2 + \text{const},
           \quad c = U_1^T W^{1/2} v_u / s, \qquad
           \|\dot q - \dot q_p\|^2 = s^2(\|x - x_p\|^2 + \|z - z_p\|^2),

so level 1 is a least-squares problem in :math:`\xi` whose objective reads only
``x`` (:math:`v_m` fixes :math:`x_m = \Sigma_1^{-1} U_1^T W^{1/2} v_m / s`
uniquely), and level 2 is the Euclidean projection of :math:`z_p = V_2^T \dot
q_p / s` onto :math:`\{z : \hat G V_2 z \ge \hat h / s - \hat G V_1 x_m\}`, a
strictly convex problem in ``nv - r`` dimensions. The rows keep unit normals
(:math:`V` is orthogonal); level 2's rows are normalised again, and a row whose
null-space part is below :data:`NULL_ROW_MIN` does not constrain ``z`` (it was
met at level 1).

**Methods.**

* ``"active_set"`` (default): exact and finite, numpy only. The primal
  active-set method of :mod:`qpslide.methods.active_set` solves level 1 (from
  :math:`\xi = 0` when :math:`h \le 0`, else from the least-violation point of
  a phase 1 that is the same method on :math:`\min \|s_P\|^2`, :math:`\hat G
  \xi + s_P \ge \hat h`, slacks on the positive offsets only), then level 2
  from level 1's point; each level's final working set is **polished** (its
  KKT equalities solved again from scratch), then the answer is certified.
* ``"qp"``: a QP backend on level 1 (:mod:`qpslide.methods.joint_qp`: daqp,
  proxqp, osqp, or any qpsolvers name; its Hessian :math:`\Sigma_1^2 \oplus 0` is
  only semi-definite) and on level 2 (a projection:
  :func:`qpslide.methods.qp.get_backend`). Each answer is polished on the face
  of the non-negative least-squares multipliers of its tight rows, the face's
  equality multipliers must be >= 0 and the point feasible, and the raw answer
  must lie within :data:`~qpslide.sliding.ACCURACY_RTOL` of it; then the
  certificate. A failure, a rejection or an infeasible phase 1 answer by
  ``"active_set"`` when ``fallback=True`` (``result.fallback``), else
  :class:`~qpslide.errors.SolverFailedError`.

**The tolerance contract (the safety gate)**. Joint rows are measured in their
own units, :math:`\hat g_i^T \dot q - \hat h_i` [rad/s] on unit rows, and every
returned answer satisfies

.. math::  \hat g_i^T \dot q^* - \hat h_i \ \ge\ -\mathtt{FEAS\_RTOL}\ s, \qquad
           s = \max\big(\|J_W^+ v_u\|,\ \|\dot q_p\|,\ \max_i \max(\hat h_i, 0)\big),

:data:`~qpslide.sliding.FEAS_RTOL` = 1e-9, with :math:`J_W^+ v_u = V_1
\Sigma_1^{-1} U_1^T W^{1/2} v_u` the least-norm joint velocity closest to
:math:`v_u` in the task metric [rad/s]: the scale of joint speeds the problem
asks for. No other row enters it. An answer longer than
:data:`~qpslide.sliding.MAX_ANSWER` ``s`` is refused (its slacks cannot be
computed to the contract). Whatever the route, an answer that fails the gate
or the certificate raises :class:`~qpslide.errors.SolverFailedError` (after the
fallback, if any): a violating velocity never leaves. Rows with very negative
offsets are not set aside here (as :func:`qpslide.solve` does): in joint space
the answer need not be shorter than ``s`` (a row may demand a large null-space
motion), so every row is solved.

**Infeasible rows** (possible only when some :math:`h_i > 0`):
:class:`~qpslide.errors.InfeasibleLimitationsError` naming the conflicting rows,
or, with ``on_infeasible="least_violation"``, the positive offsets are lowered by
the least amounts that make the rows consistent (phase 1 above, or
:func:`qpslide.methods.least_violation.relaxed_offsets` on the QP route), and the
relaxed problem is answered; ``result.relaxation`` reports the amounts.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from qpslide.errors import (
    InfeasibleLimitationsError,
    InvalidInputError,
    SolverFailedError,
    UnknownMethodError,
)
from qpslide.joint_problem import JointProblem
from qpslide.joint_result import JointResult
from qpslide.methods import active_set, joint_certificate, joint_qp, least_violation
from qpslide.methods import qp as qp_backends
from qpslide.methods.certificate import nnls
from qpslide.sliding import (
    ACCURACY_RTOL,
    ACTIVE_RTOL,
    CONFLICT_RTOL,
    DEFAULT_SOLVER,
    FEAS_RTOL,
    MAX_ANSWER,
    MAX_SCALE,
)

METHODS = ("active_set", "qp")
ON_INFEASIBLE = ("raise", "least_violation")
#: Largest relative KKT residual the certificate accepts (both levels).
KKT_RTOL = 1e-8
#: Level 2 ignores rows whose null-space part :math:`\|V_2^T \hat g_i\|` is
#: below this (with :math:`|z| \le` MAX_ANSWER they move by < 1e-9 s).
NULL_ROW_MIN = 1e-14
#: Face multipliers of a polished answer below ``-`` this (relative) are negative.
FACE_DUAL_RTOL = 1e-9
#: Tightness thresholds (scaled) tried in turn to find a QP answer's face.
POLISH_TIGHT = (1e-12, 1e-10, 1e-9, ACTIVE_RTOL)
#: A polished point violating no row by more than this (scaled) is taken at once.
POLISH_CLEAN = 1e-12
#: Least violations at most this (relative) are rounding: the rows are consistent.
HAIR_RTOL = FEAS_RTOL / 10
#: Offsets below ``-FAR`` (scaled) are clipped there (no overflow; never binding).
FAR = 1e200


class _RejectedError(Exception):
    """A QP route's answer was refused (the message says why)."""


@dataclass(frozen=True)
class _Scaled:
    """The problem in the coordinates of the module docstring."""

    A: np.ndarray  # unit rows in xi, (m, nv)
    sigma: np.ndarray  # (r,)
    c: np.ndarray  # (r,)
    xi_p: np.ndarray  # (nv,)
    D: np.ndarray  # (r, nv) = [diag(sigma), 0]

    @property
    def r(self) -> int:
        return int(self.sigma.shape[0])


def solve_joint(
    problem: JointProblem,
    *,
    method: str = "active_set",
    solver: str | None = None,
    fallback: bool = True,
    on_infeasible: str = "raise",
) -> JointResult:
    """Solve a joint-space sliding problem exactly, and say what shaped it.

    Args:
        problem: The :class:`~qpslide.joint_problem.JointProblem`.
        method: ``"active_set"`` (exact, numpy) or ``"qp"``.
        solver: The QP backend of ``method="qp"`` (default ``"daqp"``).
        fallback: With ``method="qp"``, answer by ``"active_set"`` when the
            backend fails or its answer is rejected.
        on_infeasible: ``"raise"`` or ``"least_violation"``.

    Returns:
        A :class:`~qpslide.joint_result.JointResult` whose ``qdot`` violates
        no row by more than ``FEAS_RTOL * s`` in that row's own units (the
        module docstring's contract) and passed the certificate.

    Raises:
        InvalidInputError: ``problem`` is not a ``JointProblem``; bad options;
            a scale of :data:`~qpslide.sliding.MAX_SCALE` or more.
        UnknownMethodError: ``method`` is not one of :data:`METHODS`.
        UnknownSolverError, SolverNotInstalledError: No such QP solver here.
        SolverFailedError: No route produced a certified answer.
        InfeasibleLimitationsError: The rows contradict each other and
            ``on_infeasible="raise"``.
    """
    if not isinstance(problem, JointProblem):
        raise InvalidInputError("problem", "expected a qpslide.JointProblem")
    solver = _check_options(method, solver, fallback, on_infeasible)
    rows = problem.rows
    U1, sigma, V = problem.decomposition()
    r, nv, m = sigma.shape[0], problem.nv, rows.m
    cu = U1.T @ (np.sqrt(problem.weights) * problem.v_user)
    speed = float(np.linalg.norm(cu / sigma)) if r else 0.0
    scale = max(speed, float(np.linalg.norm(problem.qdot_target)), rows.demand())
    if scale == 0.0:  # J^T W v_u = 0, q_p = 0, h <= 0: q = 0 is the answer
        return _finish(problem, np.zeros(nv), 0.0, np.zeros(m), method, solver, "")
    if not scale < MAX_SCALE:
        raise InvalidInputError(
            "v_user" if speed >= scale else "rows",
            f"the velocity scale {scale:.3g} reaches {MAX_SCALE:.0e}: the solvers "
            "square it; use other units",
        )
    D = np.zeros((r, nv))
    D[:, :r] = np.diag(sigma)
    data = _Scaled(
        A=rows.unit_normals @ V,
        sigma=sigma,
        c=cu / scale,
        xi_p=V.T @ problem.qdot_target / scale,
        D=D,
    )
    b = np.maximum(rows.unit_offsets / scale, -FAR)
    b, start, relaxation = _feasibility(problem, data, b, scale, method, on_infeasible)
    why = ""
    if method == "qp":
        try:
            xi, error = _qp_route(data, b, solver)  # type: ignore[arg-type]
            q = V @ xi * scale
            cert = _certify(problem, q, relaxation, scale, error)
            if not cert.accepted:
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
        xi = _active_set_route(data, b, start)
    except active_set.ActiveSetError as err:
        raise SolverFailedError("active_set", str(err)) from None
    q = V @ xi * scale
    cert = _certify(problem, q, relaxation, scale, 0.0)
    if not cert.accepted:
        raise SolverFailedError("active_set", f"answer {cert.reason}")
    return _finish(problem, q, scale, relaxation, method, solver, why, cert)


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


def _feasibility(  # type: ignore[no-untyped-def]
    problem, data, b, scale, method, on_infeasible
) -> tuple[np.ndarray, np.ndarray | None, np.ndarray]:
    """``(offsets to solve, a start or None, relaxation in h's units)``.

    Raises:
        InfeasibleLimitationsError: Inconsistent rows, ``on_infeasible="raise"``.
    """
    m = b.shape[0]
    if not (b > 0).any():
        return b, None, np.zeros(m)
    relaxed, start = None, None
    if method == "qp":  # the QP route's own phase 1 (DAQP), independent
        try:
            relaxed = least_violation.relaxed_offsets(
                data.A, b, np.zeros(data.A.shape[1])
            )
        except SolverFailedError:
            pass  # the exact phase 1 decides
        if relaxed is not None and not (b - relaxed > CONFLICT_RTOL).any():
            relaxed = None  # DAQP's regularisation relaxes by ~1e-10: undecided
    if relaxed is None:
        relaxed, start = _phase1(data.A, b)
    lowered = b - relaxed
    if not (lowered > HAIR_RTOL).any():  # consistent to rounding
        return (
            (b if start is None else np.minimum(b, data.A @ start)),
            start,
            np.zeros(m),
        )
    norms = problem.rows.norms
    if on_infeasible == "raise":
        conflict = np.flatnonzero(lowered > CONFLICT_RTOL)
        rows = conflict if conflict.size else np.flatnonzero(b > 0)
        labels = problem.rows.labels
        raise InfeasibleLimitationsError(
            rows.tolist(),
            [labels[i] for i in rows],
            (lowered[rows] * scale * norms[rows]).tolist(),
        )
    return relaxed, start, lowered * scale * norms


def _phase1(A: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    r"""The least violation, exactly: :math:`\min \|s_P\|^2`, :math:`A\xi + s_P \ge b`.

    Slacks :math:`s_P` on the rows with :math:`b_i > 0` only (the others hold
    at :math:`\xi = 0`, the start, with :math:`s_P = b_P`).

    Returns:
        ``(relaxed, xi)``: the offsets :math:`\min(b, A\xi)` on ``P`` (``b``
        elsewhere), met by ``xi``, the least-violating point.

    Raises:
        SolverFailedError: The active-set method spent its budget.
    """
    m, nv = A.shape
    P = np.flatnonzero(b > 0)
    k = P.size
    slack = np.zeros((m, k))
    slack[P, np.arange(k)] = 1.0
    A1 = np.hstack([A, slack])
    D1 = np.hstack([np.zeros((k, nv)), np.eye(k)])
    x0 = np.concatenate([np.zeros(nv), b[P]])
    try:
        x, _ = active_set.minimise(D1, np.zeros(k), A1, b, x0)
    except active_set.ActiveSetError as err:
        raise SolverFailedError("active_set", f"phase 1: {err}") from None
    xi = x[:nv]
    relaxed = np.array(b)
    relaxed[P] = np.minimum(b[P], A[P] @ xi)
    return relaxed, xi


def _active_set_route(data: _Scaled, b: np.ndarray, start: np.ndarray) -> np.ndarray:
    """Both levels by the exact active-set method, each polished (``xi``)."""
    xi, working = active_set.minimise(data.D, data.c, data.A, b, start)
    xi, _ = active_set.polish(data.D, data.c, data.A, b, working, xi)
    return _level2(data, b, xi, None)


def _level2(
    data: _Scaled, b: np.ndarray, xi: np.ndarray, solver: str | None
) -> np.ndarray:
    """Level 2 from level 1's ``xi``: ``x`` kept, ``z`` projected.

    ``solver``: a QP backend; ``None``: the active-set method.
    """
    r, nv = data.r, xi.shape[0]
    if r == nv:
        return xi
    x_m = xi[:r]
    Az = data.A[:, r:]
    bz = b - data.A[:, :r] @ x_m
    norms = np.linalg.norm(Az, axis=1)
    keep = norms > NULL_ROW_MIN
    A2 = Az[keep] / norms[keep, None]
    # level 1's point meets level 2's rows but for rounding: lowered by that
    # much (<= FEAS_RTOL), level 2 is consistent by construction even where
    # its set is thin (rows tight on the whole optimal face)
    b2 = np.minimum(bz[keep] / norms[keep], A2 @ xi[r:])
    z_p = data.xi_p[r:]
    eye = np.eye(nv - r)
    if not keep.any():
        return np.concatenate([x_m, z_p])
    if solver is None:
        z, working = active_set.minimise(eye, z_p, A2, b2, xi[r:])
        z, _ = active_set.polish(eye, z_p, A2, b2, working, z)
        return np.concatenate([x_m, z])
    backend = qp_backends.get_backend(solver)
    try:
        raw = backend(np.array(A2), b2, z_p)
    except qp_backends.BackendError as err:
        raise _RejectedError(f"level 2: {err}") from None
    z = _polished(eye, z_p, A2, b2, raw, "level 2")
    return np.concatenate([x_m, z])


def _qp_route(data: _Scaled, b: np.ndarray, solver: str) -> tuple[np.ndarray, float]:
    """Level 1 then level 2 by the backend, each polished: ``(xi, error)``."""
    sigma, r, nv = data.sigma, data.r, data.A.shape[1]
    H = np.zeros((nv, nv))
    H[:r, :r] = np.diag(sigma * sigma)
    f = np.zeros(nv)
    f[:r] = -sigma * data.c
    try:
        raw = joint_qp.solve_level1(solver, H, f, data.A, b)
    except qp_backends.BackendError as err:
        raise _RejectedError(str(err)) from None
    if raw.shape != (nv,) or not np.isfinite(raw).all():
        raise _RejectedError("level 1: no finite answer")
    xi = _polished(data.D, data.c, data.A, b, raw, "level 1")
    task = float(np.linalg.norm(data.D @ xi)) + float(np.linalg.norm(data.c))
    error = float(np.linalg.norm(data.D @ (raw - xi)))
    if not error <= ACCURACY_RTOL * max(task, 1e-300):
        raise _RejectedError(f"level 1: {error:.3g} from the polished optimum")
    return _level2(data, b, xi, solver), error


def _polished(  # type: ignore[no-untyped-def]
    D, c, A, b, raw, level
) -> np.ndarray:
    """A route's ``raw`` answer polished on its face, or :class:`_RejectedError`.

    The face: the support of the NNLS multipliers of the rows tight at ``raw``
    (linearly independent), for the tightness thresholds of
    :data:`POLISH_TIGHT` in turn: a wide threshold can take in a row that is
    only nearly tight (a nearly parallel row 1e-9 off), whose face is then the
    wrong one. A polished point must have face multipliers >= 0 and be
    feasible (then it is a KKT point: optimal); the first one feasible to
    :data:`POLISH_CLEAN` is taken, else the least violating within
    ``FEAS_RTOL``.
    """
    slack = A @ raw - b
    gradient = D.T @ (D @ raw - c)
    size = float(np.linalg.norm(D.T @ c)) + float(np.linalg.norm(D.T @ (D @ raw)))
    size = size if size > 0.0 else 1.0
    best, best_violation, faces = None, FEAS_RTOL, set()
    for threshold in POLISH_TIGHT:
        tight = np.flatnonzero(slack <= threshold)
        lam = nnls(A[tight].T, gradient / size)
        face = tuple(tight[lam > 0].tolist())
        if face in faces:
            continue
        faces.add(face)
        x, mu = active_set.polish(D, c, A, b, list(face), raw)
        if mu.size and not mu.min() >= -FACE_DUAL_RTOL * size:
            continue
        violation = float(max(0.0, -(A @ x - b).min())) if b.size else 0.0
        if violation <= POLISH_CLEAN:
            return x
        if violation <= best_violation:
            best, best_violation = x, violation
    if best is None:
        raise _RejectedError(f"{level}: its active set does not give a KKT point")
    return best


def _offsets(problem: JointProblem, relaxation: np.ndarray) -> np.ndarray:
    """The unit offsets the answer must meet: the rows', lowered by ``relaxation``."""
    rows = problem.rows
    if not relaxation.any():
        return rows.unit_offsets
    return rows.unit_offsets - relaxation / rows.norms


def _certify(  # type: ignore[no-untyped-def]
    problem, q, relaxation, scale, error
) -> joint_certificate.JointCertificate:
    """The certificate of ``q`` against the rows (relaxed by ``relaxation``)."""
    rows = problem.rows
    V, r = problem.decomposition()[2], problem.rank
    if not np.linalg.norm(q) <= MAX_ANSWER * scale:
        m = rows.m
        return joint_certificate.JointCertificate(
            np.inf,
            np.inf,
            np.inf,
            np.zeros(m),
            np.zeros(m),
            error,
            False,
            f"is longer than {MAX_ANSWER:.0e} times the velocity scale: nearly "
            "opposite rows with positive offsets ask for it, and its rows cannot "
            "be checked to the tolerance contract; lower the positive offsets",
        )
    h = _offsets(problem, relaxation)
    return joint_certificate.certify(
        problem.jacobian,
        problem.weights,
        problem.v_user,
        problem.qdot_target,
        V[:, r:],
        rows.unit_normals,
        h,
        q,
        scale=scale,
        feas_tol=FEAS_RTOL * scale,
        active_tol=ACTIVE_RTOL * scale,
        kkt_rtol=KKT_RTOL,
        error=error * scale,
    )


def _finish(  # type: ignore[no-untyped-def]
    problem, q, scale, relaxation, method, solver, why, cert=None
) -> JointResult:
    """The gate on ``q`` (every row, own units), then the result."""
    rows = problem.rows
    slack = rows.unit_normals @ q - _offsets(problem, relaxation)
    if slack.size and not slack.min() >= -FEAS_RTOL * scale:  # (NaN too)
        route = solver if method == "qp" and not why else "active_set"
        raise SolverFailedError(
            str(route), f"answer violates a row by {-slack.min():.3g}"
        )
    active = tuple(np.flatnonzero(slack <= ACTIVE_RTOL * scale).tolist())
    return JointResult(
        qdot=q,
        velocity=problem.jacobian @ q,
        v_user=problem.v_user.copy(),
        active=active,
        active_labels=tuple(rows.labels[i] for i in active),
        method=method,
        solver=solver,
        certificate=cert,
        relaxation=relaxation,
        fallback=bool(why),
        fallback_reason=why,
        scale=scale,
    )
