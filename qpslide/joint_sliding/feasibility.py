r"""Whether the rows are consistent, decided exactly by phase 1 (numpy).

:func:`_phase1` finds the least violation :math:`\min \|s_P\|^2`,
:math:`A\xi + s_P \ge b` (slacks on the positive offsets only) and its support;
:func:`_feasibility` raises on inconsistent rows or relaxes them
(``on_infeasible``), in the rows' own units.
"""

from __future__ import annotations

import numpy as np

from qpslide.errors import InfeasibleLimitationsError, SolverFailedError
from qpslide.joint_sliding.coordinates import _gradient_size
from qpslide.joint_sliding.tolerances import HAIR_RTOL, MOVE, PIN_RTOL
from qpslide.methods import active_set
from qpslide.sliding import CONFLICT_RTOL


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
    slackness, as :func:`~qpslide.joint_sliding.levels._pinned`), so at every
    point of the relaxed set: the relaxed problem's equalities. Its feasible
    set is thin there (a relaxed row and the rows that oppose it form a slab
    of width 0), where the active-set method's multipliers on nearly opposite
    rows are rounding (+-4e3 on the UR5 at its wrist_2 limit, measured) and it
    cycled: level 1 is solved on their affine set instead
    (:func:`~qpslide.joint_sliding.levels._active_set_route`).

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
