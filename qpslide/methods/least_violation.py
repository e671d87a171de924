r"""The least violation of an infeasible set of limitations (phase 1).

When some offsets are positive the rows can contradict each other. Phase 1
finds the smallest relaxation: with unit rows,

.. math::  \min_{v, s} \tfrac12 \|s\|^2 + \tfrac{\epsilon}{2} \|v - v_u\|^2
           \quad \text{s.t.} \quad \hat A v + s \ge \hat b,

solved by DAQP (a required dependency) on the stacked variable ``(v, s)``; the
small :math:`\epsilon` (:data:`REGULARISATION`) makes the Hessian definite and picks,
among the least-violating velocities, one near ``v_u``. The relaxed offsets
:math:`\hat b'_i = \min(\hat b_i, \hat a_i^T v_1)` are met by phase 1's ``v_1``
itself, so the relaxed set is never empty; the caller then projects ``v_u`` onto
it exactly (phase 2). The rows with :math:`\hat b_i - \hat b'_i > 0` are the
conflicting ones.
"""

from __future__ import annotations

import numpy as np

from qpslide.errors import SolverFailedError

#: Weight of the velocity term in phase 1 (dimensionless, rows and v_u unit-scaled).
REGULARISATION = 1e-10


def relaxed_offsets(A: np.ndarray, b: np.ndarray, v_u: np.ndarray) -> np.ndarray:
    r"""Offsets relaxed just enough for the rows to hold together.

    Args:
        A: Unit normals, shape (m, n).
        b: Unit offsets, shape (m,).
        v_u: The user's velocity, shape (n,) (used to choose among minimisers).

    Returns:
        :math:`\hat b'`, shape (m,), with :math:`\hat b' \le \hat b` entrywise
        and :math:`\{\hat A v \ge \hat b'\}` non-empty.

    Raises:
        SolverFailedError: DAQP failed on phase 1.
    """
    import daqp

    m, n = A.shape
    H = np.diag(np.concatenate([np.full(n, REGULARISATION), np.ones(m)]))
    f = np.concatenate([-REGULARISATION * v_u, np.zeros(m)])
    C = np.ascontiguousarray(np.hstack([A, np.eye(m)]))
    z, _, exitflag, _ = daqp.solve(H, f, C, np.full(m, 1e30), b)
    if exitflag < 1:
        raise SolverFailedError(
            "daqp", f"least-violation phase 1, exit flag {exitflag}"
        )
    v1 = np.asarray(z[:n])
    return np.minimum(b, A @ v1)
