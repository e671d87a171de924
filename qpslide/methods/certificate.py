r"""The check every QP answer passes before it may leave the library.

A backend's word ("solved") is not trusted: at their defaults OSQP and ProxQP
report success with answers off by up to 1.8 (measured on random cones, n = 3,
with status "solved"). For an answer ``v`` to
:math:`\min \|v - v_u\|^2` s.t. :math:`\hat A v \ge \hat b` (unit rows), the check

1. **feasibility**: :math:`\max_i (\hat b_i - \hat a_i^T v) \le` ``feas_tol``: the
   safety gate, never relaxed;
2. **multipliers**: the rows within ``active_tol`` of tight form ``S``; the
   multipliers :math:`\lambda \ge 0` minimising
   :math:`\|v - v_u - \hat A_S^T \lambda\|` (non-negative least squares, whose
   support ``P`` is linearly independent) give the **stationarity** residual;
3. **exact optimum**: :math:`v_P`, the projection of ``v_u`` onto the affine set
   :math:`\{\hat a_i^T x = \hat b_i, i \in P\}`, with its own multipliers
   :math:`\mu`. If :math:`\mu \ge 0` and :math:`v_P` is feasible, :math:`v_P`
   satisfies the KKT conditions of this strictly convex problem, so it *is* the
   projection :math:`v^*`; then ``error = ||v - v_P||`` is the answer's distance to
   the optimum, not a bound on it.

The answer is accepted when it is feasible, ``v_P`` is certified and ``error <=
accuracy``. Otherwise it is rejected and never returned (see
:func:`qpslide.solve`: exact fallback or :class:`~qpslide.errors.SolverFailedError`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Certificate:
    r"""What the check measured on one answer (all in the unit of the velocity).

    Attributes:
        primal_violation: :math:`\max(0, \max_i \hat b_i - \hat a_i^T v)`.
        stationarity: :math:`\|v - v_u - \hat A_S^T \lambda\|` with the NNLS
            multipliers.
        error: Distance from ``v`` to the certified optimum ``v_P``; ``inf`` when
            no optimum could be certified from ``v``'s active set.
        multipliers: :math:`\lambda`, shape (m,), zero off ``S``.
        accepted: True when the answer passed every test.
        reason: Why it was rejected (empty when accepted).
    """

    primal_violation: float
    stationarity: float
    error: float
    multipliers: np.ndarray
    accepted: bool
    reason: str


def certify(
    A: np.ndarray,
    b: np.ndarray,
    v_u: np.ndarray,
    v: np.ndarray,
    *,
    feas_tol: float,
    active_tol: float,
    accuracy: float,
) -> Certificate:
    """Check that ``v`` is the projection of ``v_u`` onto ``{A x >= b}``.

    Args:
        A: Unit normals, shape (m, n).
        b: Unit offsets, shape (m,).
        v_u: The user's velocity, shape (n,).
        v: The answer to check, shape (n,).
        feas_tol: Largest accepted violation of a row.
        active_tol: Slack under which a row counts as tight.
        accuracy: Largest accepted distance to the certified optimum.

    Returns:
        The :class:`Certificate`.
    """
    m = b.shape[0]
    lam = np.zeros(m)
    if v.shape != v_u.shape or not np.isfinite(v).all():
        return Certificate(np.inf, np.inf, np.inf, lam, False, "answer not finite")
    slack = A @ v - b
    violation = float(max(0.0, -slack.min())) if m else 0.0
    S = np.flatnonzero(slack <= active_tol)
    lam_S = nnls(A[S].T, v - v_u)
    lam[S] = lam_S
    stationarity = float(np.linalg.norm(v - v_u - A[S].T @ lam_S))
    optimum = _certified_optimum(A, b, v_u, S[lam_S > 0], feas_tol)
    error = np.inf if optimum is None else float(np.linalg.norm(v - optimum))
    reason = ""
    if violation > feas_tol:
        reason = f"violates a limitation by {violation:.3g} > {feas_tol:.3g}"
    elif optimum is None:
        reason = "its active set does not give a KKT point (not optimal)"
    elif error > accuracy:
        reason = f"is {error:.3g} from the optimum > {accuracy:.3g}"
    return Certificate(violation, stationarity, error, lam, not reason, reason)


def _certified_optimum(
    A: np.ndarray, b: np.ndarray, v_u: np.ndarray, P: np.ndarray, feas_tol: float
) -> np.ndarray | None:
    """Project ``v_u`` onto the planes ``P``: the point if KKT holds there, or None."""
    if P.size == 0:
        candidate = v_u
    else:
        AP = A[P]  # rounding can leave duplicated rows in P: least squares, not solve
        mu = np.linalg.lstsq(AP @ AP.T, b[P] - AP @ v_u, rcond=None)[0]
        if (mu < -feas_tol).any():
            return None
        candidate = v_u + AP.T @ mu
        if np.abs(AP @ candidate - b[P]).max() > feas_tol:  # complementarity
            return None
    if b.size and (A @ candidate - b).min() < -feas_tol:
        return None
    return candidate


def nnls(M: np.ndarray, y: np.ndarray) -> np.ndarray:
    r"""Non-negative least squares, :math:`\min_{x \ge 0} \|M x - y\|`, Lawson-Hanson.

    Args:
        M: Shape (n, k).
        y: Shape (n,).

    Returns:
        ``x``, shape (k,). Its support indexes linearly independent columns.
    """
    k = M.shape[1]
    x = np.zeros(k)
    if k == 0:
        return x
    passive = np.zeros(k, dtype=bool)
    tol = 10.0 * np.finfo(float).eps * max(M.shape) * max(1.0, np.abs(M).sum(0).max())
    w = M.T @ (y - M @ x)
    for _ in range(3 * k + 3):
        if passive.all() or w[~passive].max() <= tol:
            break
        passive[np.argmax(np.where(passive, -np.inf, w))] = True
        for _ in range(k + 1):
            z = np.zeros(k)
            z[passive] = np.linalg.lstsq(M[:, passive], y, rcond=None)[0]
            if (z[passive] > tol).all():
                x = z
                break
            bad = passive & (z <= tol)
            step = x[bad] - z[bad]
            safe = np.where(step > 0.0, step, 1.0)
            alpha = float(np.min(np.where(step > 0.0, x[bad] / safe, 0.0)))
            x = x + alpha * (z - x)
            passive &= x > tol
            x[~passive] = 0.0
        w = M.T @ (y - M @ x)
    return x
