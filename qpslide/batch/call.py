"""The batch call, :func:`slide_batch`: chunks, each solved vectorised, then gated."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from qpslide.batch.candidates import _Table
from qpslide.batch.fallback import _redo_one_by_one
from qpslide.batch.inputs import _check_inputs, _relative_tolerance
from qpslide.batch.per_problem import _solve_each
from qpslide.batch.shared import _SharedPlan, _SharedRows

#: Problems per chunk (for m <= 6; fewer for more rows per problem): each
#: numpy call then works on arrays that stay in the cache.
CHUNK = 8192


def slide_batch(
    v_users: ArrayLike,
    normals: ArrayLike,
    offsets: ArrayLike | None = None,
    *,
    tol_rtol: float | None = None,
) -> np.ndarray:
    r"""The sliding velocity of every problem of a batch, by vectorised enumeration.

    Problem ``p`` is :math:`\min_v \|v - v_p\|^2` s.t. :math:`A_p v \ge b_p`; its
    answer is the one :func:`qpslide.solve` gives with ``method="enumeration"``
    (same candidates, same tolerance; see the module's docstring).

    Args:
        v_users: The users' velocities :math:`v_p`, shape (N, n), n = 2 or 3.
        normals: Row normals, shape (m, n) (the same rows for every problem) or
            (N, m, n) (rows per problem). ``m = 0`` is allowed.
        offsets: ``None`` (zeros), shape (m,) (the same for every problem) or
            (N, m).
        tol_rtol: Relative feasibility tolerance :math:`\rho` (default
            :data:`qpslide.sliding.FEAS_RTOL`): an answer may violate a unit row
            by :math:`\rho \max(\|v_p\|, \max_i |\hat b_{p,i}|)`.

    Returns:
        The sliding velocities, a new float64 array of shape (N, n).

    Raises:
        InvalidInputError: Shapes that do not match, NaN or inf, a zero normal
            (norm < :data:`qpslide.halfspaces.MIN_NORMAL_NORM`) or one whose norm
            overflows, velocities of ``MAX_SCALE / 2`` or offsets of ``MAX_SCALE *
            MIN_NORMAL_NORM`` and more (:data:`qpslide.sliding.MAX_SCALE`: the
            scale is squared), n not 2 or 3 (use
            :func:`qpslide.solve` with ``method="qp"``), a bad ``tol_rtol``; and,
            with ``argument == "offsets"``, when some problems are infeasible (no
            velocity satisfies all their rows, possible only when some offsets are
            positive): the message lists the first ones' indices; solve them with
            ``qpslide.solve(HalfSpaces(A_p, b_p), v_p,
            on_infeasible="least_violation")``. Nothing is returned for the rest
            of the batch then: a velocity is never silently wrong.
    """
    V, A, b, hom = _check_inputs(v_users, normals, offsets)
    rho = _relative_tolerance(tol_rtol)
    N, n = V.shape
    m = A.shape[-2]
    if N == 0 or m == 0:
        return V.copy()
    table = _Table(m, n)
    shared = _SharedRows(A, table) if A.ndim == 2 else None
    plan = None
    if shared is not None and (b is None or b.ndim == 1):
        plan = _SharedPlan(shared, None if b is None else b / shared.norms, table)
    out = np.empty((N, n))
    redo: list[np.ndarray] = []
    # rows per problem keep O(m^2) arrays per chunk: fewer problems when m > 6
    size = (
        CHUNK if plan is not None else max(1, CHUNK * 15 // max(15, m * (m - 1) // 2))
    )
    with np.errstate(all="ignore"):
        for start in range(0, N, size):
            stop = min(start + size, N)
            Vt = np.ascontiguousarray(V[start:stop].T)
            if plan is not None:
                points, ok = plan.solve(Vt, rho)
            else:
                A_c = shared if shared is not None else A[start:stop]
                b_c = b if b is None or b.ndim == 1 else b[start:stop]
                hom_c = hom if isinstance(hom, bool) else hom[start:stop]
                points, ok = _solve_each(Vt, A_c, b_c, hom_c, rho, table, start)
            out[start:stop] = points.T
            redo.append(np.flatnonzero(~ok) + start)
    _redo_one_by_one(V, A, b, rho, np.concatenate(redo), out)
    return out
