r"""The least violation of an infeasible set of limitations (phase 1).

When some offsets are positive the rows can contradict each other. Phase 1
finds the smallest relaxation of the positive offsets (``P``, the rows asking
for motion; the others hold at :math:`v = 0` and are kept): with unit rows,

.. math::  \min_{v, s} \tfrac12 \|s\|^2 + \tfrac{\epsilon}{2} \|v - v_u\|^2
           \quad \text{s.t.} \quad \hat a_i^T v + s_i \ge \hat b_i\ (i \in P),
           \quad \hat a_i^T v \ge \hat b_i\ (i \notin P),

solved by DAQP (a required dependency) on the stacked variable ``(v, s)``; the
small :math:`\epsilon` (:data:`REGULARISATION`) makes the Hessian definite and picks,
among the least-violating velocities, one near ``v_u``. The relaxed offsets
:math:`\hat b'_i = \min(\hat b_i, \hat a_i^T v_1)` are met by phase 1's ``v_1``
itself, so the relaxed set is never empty; the caller then projects ``v_u`` onto
it exactly (phase 2). The rows with :math:`\hat b_i - \hat b'_i > 0` are the
conflicting ones.
"""

from __future__ import annotations

import daqp
import numpy as np

from qpslide.errors import SolverFailedError

#: Weight of the velocity term in phase 1 (dimensionless, rows and v_u unit-scaled).
REGULARISATION = 1e-10
#: The weights tried in turn: with the rows b <= 0 held hard, DAQP's dual method
#: can report an infeasible phase 1 at 1e-10 (its Hessian's inverse is 1e10 on
#: v); a larger weight relaxes the rows by up to about that much more.
REGULARISATIONS = (REGULARISATION, 1e-6, 1e-3)


def relaxed_offsets(A: np.ndarray, b: np.ndarray, v_u: np.ndarray) -> np.ndarray:
    r"""Offsets relaxed just enough for the rows to hold together.

    Only the rows that ask for motion (:math:`\hat b_i > 0`, leaving a violated
    limitation) are relaxed. The others all hold at :math:`v = 0`, so the rows
    are never made consistent by lowering them, and lowering one would let the
    robot approach a limitation it has not reached (a damper's safety
    distance): they stay as they are, hard constraints of phase 1.

    Args:
        A: Unit normals, shape (m, n).
        b: Unit offsets, shape (m,).
        v_u: The user's velocity, shape (n,) (used to choose among minimisers).

    Returns:
        :math:`\hat b'`, shape (m,), with :math:`\hat b' \le \hat b`
        entrywise, :math:`\hat b'_i = \hat b_i` wherever :math:`\hat b_i \le
        0`, and :math:`\{\hat A v \ge \hat b'\}` non-empty.

    Raises:
        SolverFailedError: DAQP failed on phase 1.
    """
    m, n = A.shape
    soft = np.flatnonzero(b > 0.0)
    k = soft.size
    if k == 0:  # nothing asks for motion: v = 0 meets every row
        return np.array(b, dtype=float)
    slack = np.zeros((m, k))
    slack[soft, np.arange(k)] = 1.0
    C = np.ascontiguousarray(np.hstack([A, slack]))
    for weight in REGULARISATIONS:  # the dual method may fail on the smallest
        H = np.diag(np.concatenate([np.full(n, weight), np.ones(k)]))
        f = np.concatenate([-weight * v_u, np.zeros(k)])
        z, _, exitflag, _ = daqp.solve(H, f, C, np.full(m, 1e30), b)
        if exitflag >= 1:
            break
    else:
        raise SolverFailedError(
            "daqp", f"least-violation phase 1, exit flag {exitflag}"
        )
    v1 = np.asarray(z[:n])
    relaxed = np.array(b, dtype=float)
    relaxed[soft] = np.minimum(b[soft], A[soft] @ v1)
    return relaxed
