r"""The paper's rule (Section IV, steps 1-6), read literally. Not the projection.

1. Every limitation is a plane through the origin with unit normal :math:`\hat a_i`.
2. A row is *active* when :math:`\hat a_i^T v_u < 0`.
3. For each pair of active rows, the sliding direction is
   :math:`d = \hat a_i \times \hat a_j`.
4. ``v_u`` is projected on each such direction, :math:`(v_u^T d) d / \|d\|^2`; a
   projection that violates any row is discarded.
5. ``v_u`` is projected on each active plane, :math:`v_u - (\hat a_i^T v_u)\hat a_i`;
   same test.
6. The result is the **sum** of the remaining vectors.

Kept to compare against: it is not the minimal-deviation velocity. With
:math:`a_1 = (1,0,0)`, :math:`a_2 = (1,1,0)/\sqrt2`, :math:`v_u = (-1, 0.5, 1)` both
rows are active, the plane-1 projection (0, 0.5, 1) and the line projection
(0, 0, 1) both survive, and their sum (0, 0.5, 2) is faster than the user asked
(the projection is (0, 0.5, 1)). It is defined for ``b = 0`` only; in R^2 the
"lines" are the origin and add nothing.
"""

from __future__ import annotations

import numpy as np

from qpslide.methods.enumeration import PARALLEL


def paper_rule(A: np.ndarray, v_u: np.ndarray, tol: float) -> np.ndarray:
    """The paper's literal sliding velocity.

    Args:
        A: Unit normals, shape (m, n), n = 2 or 3, offsets all zero.
        v_u: The user's velocity, shape (n,).
        tol: A candidate is kept when every slack is ``>= -tol``.

    Returns:
        The sum of the surviving projections, shape (n,); ``v_u`` itself when no
        row is active.
    """
    dots = A @ v_u
    active = np.flatnonzero(dots < 0.0)
    if active.size == 0:
        return v_u.copy()
    kept = [v_u - dots[i] * A[i] for i in active]
    if v_u.shape[0] == 3:
        for k, i in enumerate(active):
            for j in active[k + 1 :]:
                d = _cross(A[i], A[j])
                dd = float(d @ d)
                if dd >= PARALLEL * PARALLEL:
                    kept.append((float(v_u @ d) / dd) * d)
    survivors = [c for c in kept if (A @ c).min() >= -tol]
    return np.sum(survivors, axis=0) if survivors else np.zeros_like(v_u)


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.array(
        [
            a[1] * b[2] - a[2] * b[1],
            a[2] * b[0] - a[0] * b[2],
            a[0] * b[1] - a[1] * b[0],
        ]
    )
