r"""The check every joint-space sliding answer passes before it may leave.

For an answer :math:`\dot q` to the lexicographic problem of
:mod:`qpslide.joint_problem` (unit rows :math:`\hat g_i^T \dot q \ge \hat h_i`,
:math:`\hat g_i = g_i/\|g_i\|`, :math:`\hat h_i = h_i/\|g_i\|` [rad/s]), the
check measures, from the problem's own :math:`J`, :math:`W`, :math:`G`, :math:`h`
(not from the coordinates the solvers worked in):

1. **feasibility**: :math:`\max_i (\hat h_i - \hat g_i^T \dot q)`, in each row's
   own units, against ``feas_tol`` (the safety gate's tolerance);
2. **level-1 KKT**: the rows within a tolerance of tight form ``T`` (``1e-3
   feas_tol``, ``feas_tol``, then ``active_tol``: the first that certifies); the
   multipliers :math:`\lambda \ge 0` of
   :math:`J^T W (J \dot q - v_u) = \hat G_T^T \lambda` (non-negative least
   squares, :func:`qpslide.methods.certificate.nnls`) leave a residual,
   relative to :math:`\sigma_{max}(W^{1/2}J)\,(\|W^{1/2}J \dot q\| +
   \|W^{1/2} v_u\| + \sigma_{max} s)`. A zero residual with :math:`\lambda
   \ge 0` and a feasible :math:`\dot q` is the KKT system of the convex
   level 1: :math:`J \dot q` is then :math:`v_m`;
3. **level-2 KKT** on the optimal face: with :math:`N` an orthonormal basis of
   :math:`\ker J`, :math:`N^T(\dot q - \dot q_p) = N^T \hat G_T^T \beta`,
   :math:`\beta \ge 0` (the KKT system of :math:`\min \|\dot q - \dot q_p\|^2`
   s.t. :math:`J \dot q = v_m`, :math:`G \dot q \ge h`, whose multiplier of the
   equality is eliminated by :math:`N^T`); residual relative to
   :math:`\max(\|\dot q\|, \|\dot q_p\|, s)`.

The residuals discount the rounding of huge multipliers (a level-2 set that
is nearly a point): divided by ``max(1, ROUNDING_RTOL |M| |lambda| /
kkt_rtol)``, so that only the rounding of the products, not their size, is
forgiven. The answer is accepted when the violation is within ``feas_tol``
and both residuals within ``kkt_rtol``.

:func:`certify` finds the multipliers itself (least squares, then NNLS);
:func:`from_multipliers` is given them by the route that solved a face
(:mod:`qpslide.methods.joint_face`) and checks the same three tests, with
``T`` the face (its rows solved as equalities, so tight to rounding) and the
multipliers clipped at 0 (a negative one then shows as a residual): a few
array products, no fit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from qpslide.methods.active_set import nnls

#: The rounding of a product :math:`M \lambda` relative to :math:`\|M\|
#: \|\lambda\|` (~450 eps: the gradient and the products are sums of a
#: few tens of terms): a KKT residual below it is rounding, however large the
#: multipliers (:func:`_backward`).
ROUNDING_RTOL = 1e-13


@dataclass(frozen=True)
class JointCertificate:
    r"""What the check measured on one joint-space answer.

    Attributes:
        primal_violation: :math:`\max(0, \max_i \hat h_i - \hat g_i^T \dot q)`
            [rad/s, each row's own units].
        level1_residual: Relative level-1 KKT residual (dimensionless).
        level2_residual: Relative level-2 KKT residual (dimensionless); 0 when
            ``J`` has full column rank (level 2 has nothing to choose).
        multipliers: :math:`\lambda` of level 1, shape (m,), zero off ``T``.
        level2_multipliers: :math:`\beta` of level 2, shape (m,), zero off ``T``.
        error: Distance, in the task metric :math:`\|J(\dot q_{route} - \dot
            q)\|_W`, from the route's raw answer to the polished one that was
            certified (0 for the exact method's own iterate when they agree).
        accepted: True when every test passed.
        reason: Why not (empty when accepted).
    """

    primal_violation: float
    level1_residual: float
    level2_residual: float
    multipliers: np.ndarray
    level2_multipliers: np.ndarray
    error: float
    accepted: bool
    reason: str


def certify(
    jacobian: np.ndarray,
    weights: np.ndarray,
    v_user: np.ndarray,
    qdot_target: np.ndarray,
    null_space: np.ndarray,
    G: np.ndarray,
    h: np.ndarray,
    qdot: np.ndarray,
    *,
    scale: float,
    feas_tol: float,
    active_tol: float,
    kkt_rtol: float,
    error: float = 0.0,
) -> JointCertificate:
    r"""Check ``qdot`` against the KKT systems of both levels (module docstring).

    Args:
        jacobian: :math:`J`, shape (k, nv).
        weights: :math:`w`, shape (k,).
        v_user: :math:`v_u`, shape (k,).
        qdot_target: :math:`\dot q_p`, shape (nv,).
        null_space: Orthonormal basis of :math:`\ker J`, shape (nv, nv - r).
        G: Unit rows, shape (m, nv).
        h: Unit offsets, shape (m,) (relaxed ones, if the problem was).
        qdot: The answer, shape (nv,).
        scale: The problem's velocity scale ``s`` [rad/s].
        feas_tol: Largest accepted violation [rad/s].
        active_tol: Slack under which a row counts as tight [rad/s].
        kkt_rtol: Largest accepted relative KKT residual.
        error: Reported as it is (see :class:`JointCertificate`).

    Returns:
        The :class:`JointCertificate`.
    """
    m = h.shape[0]
    lam, beta = np.zeros(m), np.zeros(m)
    if not np.isfinite(qdot).all():
        return JointCertificate(
            np.inf, np.inf, np.inf, lam, beta, np.inf, False, "answer not finite"
        )
    slack = G @ qdot - h
    violation = float(max(0.0, -slack.min())) if m else 0.0
    # Candidate tight sets, each a valid certificate, narrowest first: the
    # Lawson-Hanson NNLS loses accuracy (~1e-8) on nearly parallel columns,
    # which a wider set may take in (a row parallel to a tight one, 1e-11 off).
    sets = [
        np.flatnonzero(slack <= tol) for tol in (feas_tol * 1e-3, feas_tol, active_tol)
    ]
    root = np.sqrt(weights)
    Jw = root[:, None] * jacobian
    y = root * v_user
    task = Jw @ qdot
    top = float(np.linalg.norm(Jw, 2))
    # + top^2 s: the gradient's size for joint speeds of the problem's scale s
    # (with v_u = 0 and a task velocity of rounding size, the first term is ~0)
    size1 = top * (float(np.linalg.norm(task)) + float(np.linalg.norm(y)) + top * scale)
    size1 = size1 if size1 > 0.0 else 1.0
    gradient = Jw.T @ (task - y) / size1  # (NNLS's tolerance is absolute)
    q_length = _length(qdot)
    length = max(q_length, scale)
    length = length if length > 0.0 else 1.0
    excess = _excess(slack, h, q_length) / length
    level1, lam = _kkt([G[T].T for T in sets], gradient, sets, m, kkt_rtol, excess)
    lam *= size1
    level2 = 0.0
    if null_space.shape[1]:
        size2 = max(
            float(np.linalg.norm(qdot)), float(np.linalg.norm(qdot_target)), scale
        )
        size2 = size2 if size2 > 0.0 else 1.0
        g2 = null_space.T @ (qdot - qdot_target) / size2
        matrices = [(G[T] @ null_space).T for T in sets]
        level2, beta = _kkt(matrices, g2, sets, m, kkt_rtol, excess * (length / size2))
        beta *= size2
    reason = ""
    if violation > feas_tol:
        reason = f"violates a row by {violation:.3g} > {feas_tol:.3g}"
    elif not level1 <= kkt_rtol:
        reason = f"level-1 KKT residual {level1:.3g} > {kkt_rtol:.3g} (not optimal)"
    elif not level2 <= kkt_rtol:
        reason = f"level-2 KKT residual {level2:.3g} > {kkt_rtol:.3g} (not optimal)"
    return JointCertificate(
        violation, level1, level2, lam, beta, float(error), not reason, reason
    )


def _kkt(
    matrices: list[np.ndarray],
    gradient: np.ndarray,
    sets: list[np.ndarray],
    m: int,
    rtol: float,
    excess: np.ndarray,
) -> tuple[float, np.ndarray]:
    r"""The smallest NNLS residual of ``gradient`` over the candidate tight sets.

    A set's residual is the larger of the fit's (:func:`_backward`) and the
    complementarity gap :math:`\sum_T x_i e_i` of its multipliers on the
    rows' ``excess`` slacks (relative, :func:`_excess`).

    Returns:
        ``(residual, multipliers)``: the first set whose residual is within
        ``rtol``, else the smallest; multipliers shape (m,), zero off the set.
    """
    best = (np.inf, np.zeros(m))
    for M, T in zip(matrices, sets, strict=True):
        # plain least squares first: any x >= 0 with a small residual is a
        # certificate, and it usually is one (NNLS costs ~10x more)
        x = np.linalg.lstsq(M, gradient, rcond=None)[0] if T.size else np.zeros(0)
        residual = max(_backward(M, x, gradient, rtol), float(x @ excess[T]))
        if not (x.min(initial=0.0) >= 0.0 and residual <= rtol):
            x = nnls(M, gradient)
            residual = max(_backward(M, x, gradient, rtol), float(x @ excess[T]))
        if residual < best[0]:
            multipliers = np.zeros(m)
            multipliers[T] = x
            best = (residual, multipliers)
        if residual <= rtol:
            break
    return best


def _excess(slack: np.ndarray, h: np.ndarray, q_length: float) -> np.ndarray:
    r"""The slacks beyond their rounding [rad/s], shape (m,).

    :math:`\max(0, s_i - \rho(|\dot q| + |\hat h_i|))`, :math:`\rho` =
    :data:`ROUNDING_RTOL`, ``q_length`` :math:`= |\dot q|`.

    A multiplier on a row that is only tight to the tolerance, not to
    rounding, is a complementarity gap: :math:`\lambda_i s_i` bounds how far
    the objective may be above its optimum. Nearly opposite rows (a slab of
    width 1e-9) carry multipliers of 1e9 and more, and a gap of that size,
    a point far from the optimum, would otherwise be certified.
    """
    rounding = ROUNDING_RTOL * (q_length + np.abs(h))
    return np.maximum(slack - rounding, 0.0)


def _backward(M: np.ndarray, x: np.ndarray, gradient: np.ndarray, rtol: float) -> float:
    """The residual of ``M x = gradient``, the rounding of ``M x`` discounted.

    ``|gradient - M x| / max(1, ROUNDING_RTOL |M| |x| / rtol)`` (``gradient``
    is scaled to ~1): accepted against ``rtol`` when the residual is at most
    ``rtol`` or the rounding of ``M x`` (:data:`ROUNDING_RTOL` of its terms).
    Huge multipliers (1e11 on a zero-command UR5 tick, whose level-2 set is
    nearly a point: the rows' null-space parts nearly positively dependent)
    leave a rounding residual of ~1e-6 in absolute terms. Dividing by the
    whole ``|M| |x|`` instead (as this check once did) accepts any fit with
    huge multipliers: nearly opposite rows fit any gradient that way, and a
    UR5 tick's level-1 answer 46 % above the optimum, its residual 0.24 of a
    gradient of 0.58, passed (multipliers 4e7, measured).
    """
    terms = float(np.sqrt(np.vdot(M, M))) * float(np.sqrt(np.vdot(x, x)))
    size = max(1.0, ROUNDING_RTOL * terms / rtol)
    return float(np.linalg.norm(gradient - M @ x)) / size


def from_multipliers(
    weighted_jacobian: np.ndarray,
    weighted_v_user: np.ndarray,
    qdot_target: np.ndarray,
    null_space: np.ndarray,
    G: np.ndarray,
    h: np.ndarray,
    qdot: np.ndarray,
    face: np.ndarray,
    lam: np.ndarray,
    beta: np.ndarray | None,
    *,
    top: float,
    scale: float,
    feas_tol: float,
    kkt_rtol: float,
    slack: np.ndarray | None = None,
) -> JointCertificate:
    r"""Check ``qdot`` with given multipliers on a face (module docstring).

    Args:
        weighted_jacobian: :math:`W^{1/2} J`, shape (k, nv).
        weighted_v_user: :math:`W^{1/2} v_u`, shape (k,).
        qdot_target: :math:`\dot q_p`, shape (nv,).
        null_space: Orthonormal basis of :math:`\ker J`, shape (nv, nv - r).
        G: Unit rows, shape (m, nv).
        h: Unit offsets, shape (m,).
        qdot: The answer, shape (nv,).
        face: The rows the answer was solved on, shape (w,).
        lam: Level 1's multipliers on the face, joint-space units (those of
            :math:`J^T W (J \dot q - v_u) = \hat G_F^T \lambda`), shape (w,).
        beta: Level 2's, :math:`N^T(\dot q - \dot q_p) = N^T \hat G_F^T
            \beta`, shape (w,); ``None`` when the route found none.
        top: :math:`\sigma_{max}(W^{1/2} J)`.
        scale: The problem's velocity scale ``s`` [rad/s].
        feas_tol: Largest accepted violation [rad/s].
        kkt_rtol: Largest accepted relative KKT residual.
        slack: :math:`\hat G \dot q - \hat h`, shape (m,), when the caller
            has it (``None``: computed here).

    Returns:
        The :class:`JointCertificate` (``error`` 0: the face's answer is the
        one certified).
    """
    m, w = h.shape[0], face.shape[0]
    multipliers, level2_multipliers = np.zeros(m), np.zeros(m)
    if slack is None:
        slack = G @ qdot - h
    violation = float(-slack.min()) if m else 0.0
    q_length = _length(qdot)  # (inf or NaN when an entry is)
    if not violation == violation or not math.isfinite(q_length):  # (NaN)
        return JointCertificate(
            np.inf,
            np.inf,
            np.inf,
            multipliers,
            level2_multipliers,
            0.0,
            False,
            "answer not finite",
        )
    violation = max(violation, 0.0)
    task = weighted_jacobian @ qdot
    size1 = top * (_length(task) + _length(weighted_v_user) + top * scale)
    size1 = size1 if size1 > 0.0 else 1.0
    residual = weighted_jacobian.T @ (task - weighted_v_user)
    loose, divisor, level2, gap = 0.0, 1.0, 0.0, 0.0
    length = max(q_length, scale)
    length = length if length > 0.0 else 1.0
    excess = np.zeros(0)
    if w:
        loose = float(np.abs(slack[face]).max())
        excess = _excess(slack[face], h[face], q_length)
        GF = G[face]
        lam = np.maximum(lam, 0.0)
        residual = residual - GF.T @ lam
        multipliers[face] = lam
        gap = float(lam @ excess) / size1 / length
        divisor = max(
            1.0, ROUNDING_RTOL * _length(GF) * _length(lam) / size1 / kkt_rtol
        )
    level1 = _length(residual) / size1 / divisor  # (backward error: _backward)
    level1 = max(level1, gap)  # (complementarity: _excess)
    if null_space.shape[1]:
        size2 = max(q_length, _length(qdot_target), scale)
        size2 = size2 if size2 > 0.0 else 1.0
        if beta is None:
            level2 = np.inf
        elif w:
            beta = np.maximum(beta, 0.0)
            M = GF @ null_space
            g2 = null_space.T @ (qdot - qdot_target - GF.T @ beta)
            level2 = _length(g2) / size2
            level2 /= max(
                1.0, ROUNDING_RTOL * _length(M) * _length(beta) / size2 / kkt_rtol
            )
            level2_multipliers[face] = beta
            level2 = max(level2, float(beta @ excess) / size2 / size2)
        else:
            level2 = _length(null_space.T @ (qdot - qdot_target)) / size2
    reason = ""
    if violation > feas_tol:
        reason = f"violates a row by {violation:.3g} > {feas_tol:.3g}"
    elif loose > feas_tol:
        reason = f"leaves its face by {loose:.3g} > {feas_tol:.3g}"
    elif not level1 <= kkt_rtol:
        reason = f"level-1 KKT residual {level1:.3g} > {kkt_rtol:.3g} (not optimal)"
    elif not level2 <= kkt_rtol:
        reason = (
            "no level-2 multipliers >= 0 on its face"
            if beta is None
            else f"level-2 KKT residual {level2:.3g} > {kkt_rtol:.3g} (not optimal)"
        )
    return JointCertificate(
        violation,
        level1,
        level2,
        multipliers,
        level2_multipliers,
        0.0,
        not reason,
        reason,
    )


def _length(v: np.ndarray) -> float:
    """Euclidean (Frobenius) norm, cheaply."""
    return math.sqrt(float(np.vdot(v, v)))
