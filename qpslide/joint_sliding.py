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
:math:`\ker J`) and :math:`\dot q = u\,V \xi`, :math:`\xi = (x, z)`, with the
unit :math:`u = \max(\|J_W^+ v_u\|, \max_i \hat h_i^+)` (level 1's own scale,
which :math:`\dot q_p` does not enter: the posture target changes nothing in
level 1, not even its tolerances):

.. math::  \|J \dot q - v_u\|_W^2 = u^2 \|\Sigma_1 x - c\|^2 + \text{const},
           \quad c = U_1^T W^{1/2} v_u / u, \qquad
           \|\dot q - \dot q_p\|^2 = u^2(\|x - x_p\|^2 + \|z - z_p\|^2),

so level 1 is a least-squares problem in :math:`\xi` whose objective reads only
``x`` (:math:`v_m` fixes :math:`x_m = \Sigma_1^{-1} U_1^T W^{1/2} v_m / u`
uniquely), and level 2 is the Euclidean projection of :math:`z_p = V_2^T \dot
q_p / u` onto :math:`\{z : \hat G V_2 z \ge \hat h / u - \hat G V_1 x_m\}`, a
strictly convex problem in ``nv - r`` dimensions. The rows keep unit normals
(:math:`V` is orthogonal); level 2's rows are normalised again, and a row whose
null-space part is below :data:`NULL_ROW_MIN` does not constrain ``z`` (it was
met at level 1). A row with a positive level-1 multiplier is tight at every
level-1 optimum (complementary slackness holds for every primal-dual pair of
optima), so level 2 solves it as an equality (:func:`_pinned`): its set is
then not thin where two rows of a slab are both tight.

**Methods.**

* ``"face"`` (default; the controller's, with the workspace it keeps): the
  last certified answer's face is solved first (none on a free tick), and
  taken when that answer meets every row and its multipliers certify it at
  once: daqp is then not asked (the answer is unique, so any certified face
  gives it). Otherwise daqp
  (:mod:`qpslide.methods.daqp_joint`, one reused workspace, warm-started from
  the previous answer's face by the rows' labels) solves both levels merged
  into one strictly convex QP, whose answer is not taken: only its active set
  is. That face is made the lexicographic one by a primal active-set search
  that solves both levels' KKT equalities on each face in closed form
  (:mod:`qpslide.methods.joint_face`; usually daqp's face is right and one
  solve ends it), and the answer is certified from the face's own
  multipliers (:func:`qpslide.methods.joint_certificate.from_multipliers`:
  every row met, :math:`\lambda, \beta \ge 0`, both stationarity residuals
  at rounding level; no fit). Inconsistent rows with
  ``on_infeasible="least_violation"`` get phase 1 the same way
  (:mod:`qpslide.methods.joint_least_violation`). Whatever fails (daqp, the
  search, the certificate) is answered by ``"active_set"``
  (``result.fallback``, ``result.fallback_reason``), which decides
  infeasibility with ``on_infeasible="raise"``. Measured on the UR5 and
  Panda wall pushes of ``benchmarks/peers.py``: every tick answered by the
  face, 4-5x faster than ``"active_set"``; the answers agree to ~1e-12.
* ``"active_set"``: exact and finite, numpy only (the reference). The primal
  active-set method of :mod:`qpslide.methods.active_set` solves level 1 (from
  :math:`\xi = 0` when :math:`h \le 0`, else from the least-violation point of
  a phase 1 that is the same method on :math:`\min \|s_P\|^2`, :math:`\hat G
  \xi + s_P \ge \hat h`, slacks on the positive offsets only), then level 2
  from level 1's point; each level's final working set is **polished** (its
  KKT equalities solved again from scratch), then the answer is certified.
  Where it cycles on a thin relaxed set (a relaxed row and its nearly
  opposite rows, a slab of width 0), level 1 is solved again on the affine
  set of phase 1's support, tight at every relaxed point (:func:`_phase1`).
* ``"qp"``: a QP backend on level 1 (:mod:`qpslide.methods.joint_qp`: daqp,
  proxqp, osqp, or any qpsolvers name; its Hessian :math:`\Sigma_1^2 \oplus 0` is
  only semi-definite) and on level 2 (a projection:
  :func:`qpslide.methods.qp.get_backend`). An answer violating a row by more
  than ``ACTIVE_RTOL`` is refused; otherwise it is polished on the face of
  the non-negative least-squares multipliers of its tight rows (the face's
  equality multipliers >= 0, its KKT residual at rounding level, the point
  feasible), or, when no face passes, finished by the exact method from it
  (:func:`_polished`). The polished point is the answer (DAQP's proximal
  iterations on a singular Hessian stop up to ~1e-5 away from the optimum,
  measured), certified like the exact method's; ``certificate.error`` reports
  how far the backend's own answer was from it, in the task metric. A
  failure or a rejection is answered by ``"active_set"`` when
  ``fallback=True`` (``result.fallback``), else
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
the least amounts that make the rows consistent, and the relaxed problem is
answered; ``result.relaxation`` reports the amounts. Both methods decide by the
exact phase 1 above (numpy): :func:`qpslide.methods.least_violation.relaxed_offsets`
(DAQP, a regularisation of 1e-10 on the velocity) is not used, as it relaxes
consistent rows when they need a joint velocity much longer than ``s`` (a
redundant arm's null-space motion; measured: 1 problem in 1000 of the tests'
kind reported infeasible).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from qpslide.errors import (
    InfeasibleLimitationsError,
    InvalidInputError,
    SolverFailedError,
    UnknownMethodError,
)
from qpslide.joint_problem import JointProblem
from qpslide.joint_result import JointResult
from qpslide.methods import active_set, joint_certificate, joint_face, joint_qp
from qpslide.methods import qp as qp_backends
from qpslide.methods.active_set import nnls, norm
from qpslide.methods.daqp_joint import JointWorkspace
from qpslide.methods.joint_least_violation import independent_rows, least_violation
from qpslide.sliding import (
    ACTIVE_RTOL,
    CONFLICT_RTOL,
    DEFAULT_SOLVER,
    FEAS_RTOL,
    MAX_ANSWER,
    MAX_SCALE,
)

METHODS = ("face", "active_set", "qp")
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
#: A polished point's KKT residual on its face, relative, that is rounding.
POLISH_KKT = 1e-12
#: The longest move of a polish after the active-set method's own iterations.
MOVE = active_set.POLISH_MOVE_RTOL
#: Level-1 multipliers above this (relative) pin their rows at level 2.
PIN_RTOL = 1e-9
#: Singular values of the pinned rows' null-space parts below this are 0 (the
#: rows are unit: absolute; a row in the range of J^T has a null-space part of
#: rounding size, 4e-16 on a Panda pose tick, which a relative cut-off took
#: for a direction and so froze z).
PIN_RANK_MIN = 1e-12
#: Least violations at most this (relative) are rounding: the rows are consistent.
HAIR_RTOL = FEAS_RTOL / 10
#: Face solves allowed to the face search of ``"face"`` per joint (plus 4).
FACE_STEPS_PER_JOINT = 3
#: The last resort, when the face route and the exact method both failed on a
#: relaxed set too thin for them: its relaxed rows lowered by these multiples
#: of the feasibility tolerance more (in turn), and searched again. The least
#: violation is then exceeded by at most 1e-6 s, on rows that ask for motion
#: only (never a row that keeps the arm from approaching); the answer is the
#: exact one of those offsets (result.relaxation says them).
THICKEN = (0.25, 1000.0)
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

    @property
    def r(self) -> int:
        return int(self.sigma.shape[0])

    @property
    def D(self) -> np.ndarray:  # noqa: N802 (the module docstring's name)
        r""":math:`D = [\Sigma\ 0]`, shape (r, nv) (built when read)."""
        r, nv = self.sigma.shape[0], self.A.shape[1]
        D = np.zeros((r, nv))
        D[:, :r] = np.diag(self.sigma)
        return D


def solve_joint(
    problem: JointProblem,
    *,
    method: str = "face",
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
            (exact, numpy) or ``"qp"``.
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
    if workspace is not None and not isinstance(workspace, JointWorkspace):
        raise InvalidInputError(
            "workspace", "expected a qpslide.methods.daqp_joint.JointWorkspace"
        )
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
        A=rows.unit_normals @ V,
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
    if not cert.accepted:
        raise SolverFailedError("active_set", f"answer {cert.reason}")
    return _finish(problem, q, scale, relaxation, method, solver, why, cert)


def _face_route(  # type: ignore[no-untyped-def]
    problem, data, b, unit, scale, workspace, on_infeasible, thicken=()
) -> tuple[JointResult | None, str]:
    """The face daqp proposes, searched and solved exactly, certified from multipliers.

    When daqp finds no answer and some offsets are positive, the rows may be
    inconsistent: with ``on_infeasible="least_violation"``, phase 1 by daqp's
    face too (:mod:`qpslide.methods.joint_least_violation`) relaxes them, and
    the search starts from its point; with ``"raise"`` the exact route
    decides (and names the conflicting rows). With ``thicken`` (the last
    resort, after the exact method too failed), a relaxed set too thin for
    the search is lowered by those multiples of the tolerance in turn and
    searched again.

    Returns:
        ``(result, "")``, or ``(None, why)`` when daqp failed, its face is
        degenerate or the certificate refused the answer (the caller's exact
        route answers then).
    """
    if workspace is None:
        workspace = JointWorkspace()
    if not thicken:
        # the last certified face first (the free tick's is none): when its
        # answer meets every row, the search starts there and daqp is not
        # asked (measured: ~15 us of a UR5 wall-push tick's ~110 us solve)
        kept = workspace.kept_face(problem.rows.labels)
        nothing = np.zeros(problem.m)
        result, _ = _face_answer(
            problem, data, b, unit, scale, (None, kept), nothing, workspace
        )
        if result is not None:
            workspace.warm, workspace.iterations = bool(kept.size), 0
            return result, ""
    start = _face_start(problem, data, b, unit, scale, workspace, on_infeasible)
    if isinstance(start, str):
        return None, start
    b, relaxation, proposal = start
    feas_tol = FEAS_RTOL * scale / unit
    relaxed_rows = relaxation > 0.0
    why = ""
    for thickness in (0.0, *thicken) if relaxed_rows.any() else (0.0,):
        if thickness:
            # a relaxed set so thin that a vertex of it misses another
            # relaxed row by rounding: those rows lowered a little more
            # (what they were lowered by is in result.relaxation)
            thin = relaxed_rows * (thickness * feas_tol)
            b = b - thin
            relaxation = relaxation + thin * unit * problem.rows.norms
            xi = proposal[0]
            proposal = xi, independent_rows(data.A, b, xi, feas_tol)
        result, why = _face_answer(
            problem, data, b, unit, scale, proposal, relaxation, workspace
        )
        if result is None and thickness:  # daqp on the thickened set, cold
            labels = problem.rows.labels
            args = (data.A, b, data.sigma, data.c, data.xi_p, labels)
            again = workspace.propose(*args, warm=False)
            if again is not None:
                result, why = _face_answer(
                    problem, data, b, unit, scale, again, relaxation, workspace
                )
        if result is not None:
            return result, ""
    workspace.forget()
    return None, why


def _face_start(  # type: ignore[no-untyped-def]
    problem, data, b, unit, scale, workspace, on_infeasible
) -> tuple[np.ndarray, np.ndarray, tuple[np.ndarray, np.ndarray]] | str:
    """``(offsets, relaxation, (xi, face))`` the search starts from, or why none.

    daqp's answer and face (warm, then cold); where daqp fails, on a cone
    ``xi = 0`` and no face, else phase 1's point and relaxed offsets.
    """
    labels = problem.rows.labels
    args = (data.A, b, data.sigma, data.c, data.xi_p, labels)
    proposal = workspace.propose(*args)
    if proposal is None and workspace.warm:
        proposal = workspace.propose(*args, warm=False)
    relaxation = np.zeros(problem.m)
    if proposal is not None:
        return b, relaxation, proposal
    if not (b > 0.0).any():
        # (daqp can fail on a degenerate cone, many rows tight at 0; xi = 0
        # meets every row: the search starts there, from no face)
        return b, relaxation, (np.zeros(problem.nv), np.zeros(0, dtype=np.intp))
    if on_infeasible != "least_violation":
        return "daqp found no answer (inconsistent rows?)"
    feas_tol = FEAS_RTOL * scale / unit
    steps = FACE_STEPS_PER_JOINT * (problem.nv + int((b > 0).sum())) + problem.m + 4
    phase1 = least_violation(
        data.A, b, labels, workspace.phase1, feas_tol=feas_tol, max_steps=steps
    )
    if phase1 is None:
        return "daqp found no answer, nor the least violation"
    relaxed, xi = phase1
    lowered = b - relaxed
    if (lowered > HAIR_RTOL).any():
        relaxation, b = lowered * unit * problem.rows.norms, relaxed
    else:  # consistent to rounding (as _feasibility)
        b = np.minimum(b, data.A @ xi)
    return b, relaxation, (xi, independent_rows(data.A, b, xi, feas_tol))


def _face_answer(  # type: ignore[no-untyped-def]
    problem, data, b, unit, scale, proposal, relaxation, workspace
) -> tuple[JointResult | None, str]:
    """The search from ``proposal``, its answer certified and gated (or why not).

    ``proposal = (xi, face)``, ``xi`` ``None`` for the face's own answer
    (:func:`qpslide.methods.joint_face.search`). A certified answer's face is
    kept in ``workspace`` for the next tick.
    """
    feas_tol = FEAS_RTOL * scale / unit
    # the kept face is taken only when it is right at once (else daqp's is
    # tried: where the face changes, daqp finds it in fewer steps, measured)
    steps = 1 if proposal[0] is None else FACE_STEPS_PER_JOINT * problem.nv + 4
    searched = _search(data, b, proposal, feas_tol, steps)
    if searched is None:
        return None, "no face found from daqp's (degenerate rows)"
    face, found = searched
    V, r = problem.decomposition()[2], data.r
    q = V @ found.xi * unit
    if not _length(q) <= MAX_ANSWER * scale:
        return None, "daqp's face gives a velocity beyond MAX_ANSWER"
    G, h = problem.rows.unit_normals, _offsets(problem, relaxation)
    slack = G @ q - h  # read by the certificate and by the gate (_finish)
    cert = joint_certificate.from_multipliers(
        *problem.weighted(),
        problem.qdot_target,
        V[:, r:],
        G,
        h,
        q,
        face,
        found.lam * unit,
        None if found.beta is None else found.beta * unit,
        top=float(data.sigma[0]) if r else 0.0,
        scale=scale,
        feas_tol=FEAS_RTOL * scale,
        kkt_rtol=KKT_RTOL,
        slack=slack,
    )
    if not cert.accepted:
        return None, f"daqp's face: answer {cert.reason}"
    result = _finish(problem, q, scale, relaxation, "face", None, "", cert, slack)
    workspace.keep(problem.rows.labels, face)
    return result, ""


def _search(  # type: ignore[no-untyped-def]
    data, b, proposal, feas_tol, max_steps
) -> tuple[np.ndarray, joint_face.FaceAnswer] | None:
    """:func:`qpslide.methods.joint_face.search` from ``proposal = (xi, face)``."""
    return joint_face.search(
        data.A,
        b,
        data.sigma,
        data.c,
        data.xi_p,
        proposal[1],
        proposal[0],
        feas_tol=feas_tol,
        max_steps=max_steps,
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


def _feasibility(  # type: ignore[no-untyped-def]
    problem, data, b, scale, method, on_infeasible
) -> tuple[np.ndarray, np.ndarray | None, np.ndarray, list[int]]:
    """``(offsets, a start or None, relaxation in h's units, pinned rows)``.

    The pinned rows are phase 1's support when the rows were relaxed (tight
    at every point of the relaxed set: :func:`_phase1`), else none.

    Raises:
        InfeasibleLimitationsError: Inconsistent rows, ``on_infeasible="raise"``.
    """
    m = b.shape[0]
    if not (b > 0).any():
        return b, None, np.zeros(m), []
    relaxed, start, support = _phase1(data.A, b)
    lowered = b - relaxed
    if not (lowered > HAIR_RTOL).any():  # consistent to rounding
        return np.minimum(b, data.A @ start), start, np.zeros(m), []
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
    return relaxed, start, lowered * scale * norms, support


def _phase1(A: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray, list[int]]:
    r"""The least violation, exactly: :math:`\min \|s_P\|^2`, :math:`A\xi + s_P \ge b`.

    Slacks :math:`s_P` on the rows with :math:`b_i > 0` only (the others hold
    at :math:`\xi = 0`, the start, with :math:`s_P = b_P`).

    Its **support**, the rows of its final working set with a clearly positive
    multiplier, is tight at every least-violating point (complementary
    slackness, as :func:`_pinned`), so at every point of the relaxed set: the
    relaxed problem's equalities. Its feasible set is thin there (a relaxed
    row and the rows that oppose it form a slab of width 0), where the
    active-set method's multipliers on nearly opposite rows are rounding
    (+-4e3 on the UR5 at its wrist_2 limit, measured) and it cycled: level 1
    is solved on their affine set instead (:func:`_active_set_route`).

    Returns:
        ``(relaxed, xi, support)``: the offsets :math:`\min(b, A\xi)` on
        ``P`` (``b`` elsewhere), met by ``xi``, the least-violating point, and
        the support's rows.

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
        x, working = active_set.minimise(D1, np.zeros(k), A1, b, x0)
        x, lam = active_set.polish(D1, np.zeros(k), A1, b, working, x, MOVE)
    except active_set.ActiveSetError as err:
        raise SolverFailedError("active_set", f"phase 1: {err}") from None
    xi = x[:nv]
    relaxed = np.array(b)
    relaxed[P] = np.minimum(b[P], A[P] @ xi)
    size = _gradient_size(D1, np.zeros(k), x, 1.0)
    support = [
        int(i) for i, mu in zip(working, lam, strict=True) if mu > PIN_RTOL * size
    ]
    return relaxed, xi, support


def _active_set_route(
    data: _Scaled, b: np.ndarray, start: np.ndarray, equalities: list[int]
) -> np.ndarray:
    r"""Both levels by the exact active-set method, each polished (``xi``).

    The ``equalities`` (phase 1's support on relaxed rows, :func:`_phase1`)
    hold at every feasible point: level 1 is solved on their affine set,
    :math:`\xi = \xi_0 + N y` (:math:`N` an orthonormal basis of their
    directions, :math:`\xi_0` the start moved onto them), on the other rows
    in ``y`` (normalised; a row whose part along ``N`` is below
    :data:`NULL_ROW_MIN` is constant there, met at the start), then level 2
    with them pinned.
    """
    if not equalities:
        xi, working = active_set.minimise(data.D, data.c, data.A, b, start)
        xi, lam = active_set.polish(data.D, data.c, data.A, b, working, xi, MOVE)
        return _level2(data, b, xi, None, _pinned(data.D, data.c, xi, working, lam))
    A = data.A
    _, S, Vt = np.linalg.svd(A[equalities])
    # numerical rank only (no PIN_RANK_MIN): the support is positively
    # dependent, nearly linearly too (6.6e-14 on the UR5 at its wrist_2
    # limit), and a direction kept along which it moves by that much moves
    # it by 3e-9 over a step of 5e4 (measured)
    rank = int(np.count_nonzero(S > S[0] * S.shape[0] * np.finfo(float).eps))
    xi0 = start  # on the support to rounding; moving along N keeps it there
    N = Vt[rank:].T
    if N.shape[1] == 0:
        return xi0
    Ay = A @ N
    norms = np.linalg.norm(Ay, axis=1)
    keep = np.flatnonzero(norms > NULL_ROW_MIN)
    keep = keep[~np.isin(keep, equalities)]
    Ay = Ay[keep] / norms[keep, None]
    # the start meets these rows but for rounding (as level 2's)
    by = np.minimum((b[keep] - A[keep] @ xi0) / norms[keep], 0.0)
    Dy, cy = data.D @ N, data.c - data.D @ xi0
    y, working = active_set.minimise(Dy, cy, Ay, by, np.zeros(N.shape[1]))
    y, lam = active_set.polish(Dy, cy, Ay, by, working, y, MOVE)
    xi = xi0 + N @ y
    pinned = [int(keep[i]) for i in _pinned(Dy, cy, y, working, lam)]
    return _level2(data, b, xi, None, sorted(set(equalities) | set(pinned)))


def _gradient_size(D: np.ndarray, c: np.ndarray, x: np.ndarray, size_x: float) -> float:
    """Scale of :math:`D^T(Dx - c)`: at least ``|D|^2 size_x`` (``|x| <~ size_x``)."""
    size = norm(D.T @ c) + norm(D.T @ (D @ x))
    return max(size, norm(D) ** 2 * size_x, 1e-300)


def _pinned(  # type: ignore[no-untyped-def]
    D, c, x, face, lam
) -> list[int]:
    """The rows of level 1's face with a clearly positive multiplier.

    Complementary slackness holds between every primal and every dual optimum
    of a convex QP, so such a row is tight at *every* level-1 optimum: an
    equality of level 2. Solving level 2 on it as one keeps level 2's set
    from being thin (two rows of a slab, both tight), where the QP backends
    answer "infeasible" (DAQP, OSQP) or violate it (ProxQP), measured on a
    jaco6 tick.
    """
    size = _gradient_size(D, c, x, 1.0)
    return [int(i) for i, mu in zip(face, lam, strict=True) if mu > PIN_RTOL * size]


def _level2(
    data: _Scaled,
    b: np.ndarray,
    xi: np.ndarray,
    solver: str | None,
    pinned: list[int],
) -> np.ndarray:
    r"""Level 2 from level 1's ``xi``: ``x`` kept, ``z`` projected.

    ``solver``: a QP backend; ``None``: the active-set method. The ``pinned``
    rows (:func:`_pinned`) are equalities: ``z`` lies on
    :math:`\{z : \hat A_{E,z} z = \hat A_{E,z} z_1\}` (through level 1's
    point), :math:`z = z_0 + N y` with :math:`N` an orthonormal basis of its
    directions and :math:`z_0` its point nearest :math:`z_p`, so that level 2
    is the projection of :math:`y_p = 0` onto the other rows in ``y``.
    """
    r, nv = data.r, xi.shape[0]
    if r == nv:
        return xi
    x_m, z1, z_p = xi[:r], xi[r:], data.xi_p[r:]
    Az = data.A[:, r:]
    bz = b - data.A[:, :r] @ x_m
    z0, N = z_p, np.eye(nv - r)
    if pinned:
        _, S, Vt = np.linalg.svd(Az[pinned])
        rank = int(np.count_nonzero(S > PIN_RANK_MIN))
        if rank:
            Vr = Vt[:rank].T
            z0 = z_p - Vr @ (Vr.T @ (z_p - z1))
            N = Vt[rank:].T
    if N.shape[1] == 0:
        return np.concatenate([x_m, z0])
    Ay, by = Az @ N, bz - Az @ z0
    norms = np.linalg.norm(Ay, axis=1)
    keep = norms > NULL_ROW_MIN
    keep[pinned] = False
    if not keep.any():
        return np.concatenate([x_m, z0])
    A2 = Ay[keep] / norms[keep, None]
    y1 = N.T @ (z1 - z0)
    # level 1's point meets level 2's rows but for rounding: lowered by that
    # much (<= FEAS_RTOL), level 2 is consistent by construction
    b2 = np.minimum(by[keep] / norms[keep], A2 @ y1)
    y_p, eye = np.zeros(N.shape[1]), np.eye(N.shape[1])
    if solver is None:
        y, working = active_set.minimise(eye, y_p, A2, b2, y1)
        y, _ = active_set.polish(eye, y_p, A2, b2, working, y, MOVE)
        return np.concatenate([x_m, z0 + N @ y])
    backend = qp_backends.get_backend(solver)
    try:
        raw = backend(np.array(A2), b2, y_p)
    except qp_backends.BackendError as err:
        raise _RejectedError(f"level 2: {err}") from None
    size = max(1.0, norm(z_p), norm(z1))
    _check_raw(A2, b2, raw, "level 2", size)
    y = _polished(eye, y_p, A2, b2, raw, "level 2", size)[0]
    return np.concatenate([x_m, z0 + N @ y])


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
    _check_raw(data.A, b, raw, "level 1", 1.0)
    xi, face, lam = _polished(data.D, data.c, data.A, b, raw, "level 1")
    error = norm(data.D @ (raw - xi))  # reported, not judged
    pinned = _pinned(data.D, data.c, xi, face, lam)
    return _level2(data, b, xi, solver, pinned), error


def _check_raw(
    A: np.ndarray, b: np.ndarray, raw: np.ndarray, level: str, size_x: float
) -> None:
    """Refuse a backend's answer that is not finite or violates a row grossly.

    Polishing corrects an answer near its face; one that violates a row by
    more than ``ACTIVE_RTOL * size_x`` is wrong, whatever its face gives.
    """
    if raw.shape != (A.shape[1],) or not np.isfinite(raw).all():
        raise _RejectedError(f"{level}: no finite answer")
    if b.size:
        violation = float(-(A @ raw - b).min())
        if not violation <= ACTIVE_RTOL * size_x:
            raise _RejectedError(
                f"{level}: the backend's answer violates a row by "
                f"{violation:.3g} (scaled)"
            )


def _polished(  # type: ignore[no-untyped-def]
    D, c, A, b, raw, level, size_x=1.0
) -> tuple[np.ndarray, list[int], np.ndarray]:
    """A backend's ``raw`` answer made the exact optimum, or :class:`_RejectedError`.

    First on its own face: the support of the NNLS multipliers of the rows
    tight at ``raw`` (linearly independent), for the tightness thresholds of
    :data:`POLISH_TIGHT` in turn (a wide threshold can take in a row that is
    only nearly tight, a nearly parallel row 1e-9 off, whose face is then the
    wrong one). A polished point is taken when its face multipliers are >= 0,
    its KKT residual on the face is at rounding level (:data:`POLISH_KKT`) and
    it violates no row by more than :data:`POLISH_CLEAN`: it is then the
    optimum. Otherwise (an iterative backend's answer too far from its face
    to tell which it is: DAQP's proximal iterations on a singular Hessian
    stop ~1e-5 away, measured) the exact active-set method finishes from
    ``raw`` (:func:`qpslide.methods.active_set.minimise`, then its polish).
    Thresholds are relative to ``size_x``, the size of the variable (1 at
    level 1, in its own scale; level 2's ``|z_p|`` may be larger).

    Returns:
        ``(x, face, multipliers)``: the optimum, the independent rows it was
        solved on and their multipliers.
    """
    slack = A @ raw - b
    gradient = D.T @ (D @ raw - c)
    size = _gradient_size(D, c, raw, size_x)
    faces: set[tuple[int, ...]] = set()
    for threshold in POLISH_TIGHT:
        tight = np.flatnonzero(slack <= threshold * size_x)
        lam = nnls(A[tight].T, gradient / size)
        face = tuple(tight[lam > 0].tolist())
        if face in faces:
            continue
        faces.add(face)
        x, mu = active_set.polish(D, c, A, b, list(face), raw)
        if mu.size and not mu.min() >= -FACE_DUAL_RTOL * size:
            continue
        residual = D.T @ (D @ x - c) - A[list(face)].T @ mu
        violation = float(max(0.0, -(A @ x - b).min())) if b.size else 0.0
        if violation <= POLISH_CLEAN * size_x and norm(residual) <= POLISH_KKT * size:
            return x, list(face), mu
    try:
        x, working = active_set.minimise(D, c, A, b, raw)
    except active_set.ActiveSetError as err:
        raise _RejectedError(f"{level}: no face certified, then {err}") from None
    x, mu = active_set.polish(D, c, A, b, working, x, MOVE)
    if b.size and not (A @ x - b).min() >= -FEAS_RTOL * size_x:
        raise _RejectedError(f"{level}: the refined answer violates a row")
    return x, working, mu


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
        error=error,
    )


def _finish(  # type: ignore[no-untyped-def]
    problem, q, scale, relaxation, method, solver, why, cert=None, slack=None
) -> JointResult:
    """The gate on ``q`` (every row, own units), then the result.

    ``slack``: ``q``'s slacks on the unit rows (relaxed by ``relaxation``),
    when the caller has computed them (``None``: computed here).
    """
    rows = problem.rows
    if slack is None:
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


def _length(v: np.ndarray) -> float:
    """Euclidean norm, cheaply (``np.linalg.norm`` costs ~2 us more a call)."""
    return math.sqrt(float(np.vdot(v, v)))
