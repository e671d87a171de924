"""Independent references for the sliding velocity, written without qpslide's code.

* ``reference_projection``: tries every set of at most n linearly independent rows,
  projects v_u onto their affine intersection and keeps the one that satisfies the
  KKT conditions (multipliers >= 0, feasible). Exponential: for m <= 12.
* ``kkt_residual``: how far an answer is from satisfying the KKT conditions of the
  projection, with scipy's NNLS for the multipliers.
"""

from __future__ import annotations

from itertools import combinations

import numpy as np
from scipy.optimize import nnls


def unit_rows(A: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    norms = np.linalg.norm(A, axis=1)
    return A / norms[:, None], b / norms


def scale_of(A: np.ndarray, b: np.ndarray, v_u: np.ndarray) -> float:
    _, bh = unit_rows(A, b)
    return max(
        1e-300, float(np.linalg.norm(v_u)), float(np.maximum(bh, 0.0).max(initial=0.0))
    )


def reference_projection(
    A: np.ndarray, b: np.ndarray, v_u: np.ndarray
) -> np.ndarray | None:
    """The projection of v_u onto {A v >= b} by KKT over active sets; None if empty."""
    Ah, bh = unit_rows(np.asarray(A, float), np.asarray(b, float))
    v_u = np.asarray(v_u, float)
    m, n = Ah.shape
    tol = 1e-9 * scale_of(Ah, bh, v_u)
    for k in range(0, n + 1):
        for S in combinations(range(m), k):
            S = list(S)
            if k:
                AS = Ah[S]
                if np.linalg.matrix_rank(AS, tol=1e-9) < k:
                    continue
                mu = np.linalg.solve(AS @ AS.T, bh[S] - AS @ v_u)
                if (mu < -tol).any():
                    continue
                v = v_u + AS.T @ mu
            else:
                v = v_u.copy()
            if m == 0 or (Ah @ v - bh).min() >= -tol:
                return v
    return None


def kkt_residual(A: np.ndarray, b: np.ndarray, v_u: np.ndarray, v: np.ndarray) -> float:
    """max(violation, stationarity residual) of v, relative to the problem's scale."""
    Ah, bh = unit_rows(np.asarray(A, float), np.asarray(b, float))
    s = scale_of(Ah, bh, v_u)
    slack = Ah @ v - bh
    violation = max(0.0, -slack.min(initial=0.0))
    S = np.flatnonzero(slack <= 1e-7 * s)
    if S.size == 0:
        stationarity = float(np.linalg.norm(v - v_u))
    else:
        _, stationarity = nnls(Ah[S].T, v - v_u)
    return max(violation, stationarity) / s
