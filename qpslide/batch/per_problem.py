r"""A batch with rows (or offsets) per problem: every candidate as numpy columns.

The residual forms of the package's docstring, per problem: the Gram entries,
the pairs' lines (those of nearly parallel rows with the one-problem formulas,
:func:`_offer_lines_directly`), the vertices of three planes, then the answers
rebuilt from the winners (:mod:`qpslide.batch.rebuild`) and gated.
"""

from __future__ import annotations

import numpy as np

from qpslide.batch.candidates import ACCURATE_DELTA, Gram, _Chunk, _Table
from qpslide.batch.inputs import _unit_rows
from qpslide.batch.rebuild import _cross_cols, _line_points, _rebuild_each
from qpslide.batch.shared import _SharedRows
from qpslide.batch.signs import _exclude_negative_multipliers, _exclude_signs_of
from qpslide.methods.enumeration.planes import DEPENDENT, PARALLEL, Vector, dot


def _solve_each(
    Vt: np.ndarray,
    A_c: np.ndarray | _SharedRows,
    b_c: np.ndarray | None,
    hom: bool | np.ndarray,
    rho: float,
    table: _Table,
    offset: int,
) -> tuple[np.ndarray, np.ndarray]:
    """Answers of a chunk with rows (or offsets) per problem.

    Args:
        Vt: The users' velocities, shape (n, c).
        A_c: The chunk's normals, shape (c, m, n), or the shared rows.
        b_c: Offsets, shape (c, m), (m,) or ``None``.
        hom: True where b = 0: a bool or shape (c,).
        rho: Relative tolerance.
        table: Candidate ids.
        offset: Index of the chunk's first problem (for error messages).

    Returns:
        ``(points, ok)``: answers, shape (n, c), and where they passed the gate.
    """
    n = Vt.shape[0]
    if isinstance(A_c, _SharedRows):
        At = np.ascontiguousarray(A_c.A.T)[:, :, None]  # (n, m, 1)
        norms = A_c.norms[:, None]
    else:
        At, norms = _unit_rows(A_c, offset)  # (n, m, c), (m, c)
    if b_c is None:
        Bt = None
    else:
        Bt = (b_c[:, None] if b_c.ndim == 1 else b_c.T) / norms  # (m, c)
    R = At[0] * Vt[0]
    for comp in range(1, n):
        R += At[comp] * Vt[comp]
    if Bt is not None:
        R -= Bt
    if isinstance(A_c, _SharedRows):
        G: Gram = A_c.G
    else:
        G = _gram(At, table)
    vv = np.einsum("ic,ic->c", Vt, Vt)
    bmax = 0.0 if Bt is None else np.maximum(Bt.max(axis=0), 0.0)
    chunk = _Chunk(R, vv, bmax, rho, hom, G)
    chunk.planes(table)
    all_hom = hom is True
    if n == 3 or not all_hom:  # in R^2 with b = 0 the origin replaces the pairs
        cross = A_c.cross if isinstance(A_c, _SharedRows) else None
        _pairs_each(chunk, At, Bt, Vt, table, cross, none_hom=hom is False)
    if n == 3 and not all_hom:
        assert Bt is not None
        _vertices_each(chunk, At, Bt, Vt, table, none_hom=hom is False)
    points = _rebuild_each(chunk.best.ids, table, Vt, At, Bt, R)
    slack = At[0] * points[0]
    for comp in range(1, n):
        slack += At[comp] * points[comp]
    if Bt is not None:
        slack -= Bt
    return chunk.gate(points, slack)


def _gram(At: np.ndarray, table: _Table) -> Gram:
    """Gram entries per problem, ``G[i][k]`` of shape (c,) (diagonal unused)."""
    n, m, c = At.shape
    G: list[list[np.ndarray]] = [[np.empty(0)] * m for _ in range(m)]
    tmp = np.empty(c)
    for i, k in table.pairs:
        g = np.multiply(At[0, i], At[0, k])
        for comp in range(1, n):
            np.multiply(At[comp, i], At[comp, k], out=tmp)
            np.add(g, tmp, out=g)
        G[i][k] = G[k][i] = g
    return G


def _pairs_each(
    chunk: _Chunk,
    At: np.ndarray,
    Bt: np.ndarray | None,
    Vt: np.ndarray,
    table: _Table,
    cross: dict[tuple[int, ...], Vector] | None,
    none_hom: bool,
) -> None:
    r"""Offer the projection onto each pair's line (R^3) or point (R^2).

    :math:`c = v - \lambda_i \hat a_i - \lambda_j \hat a_j`, slack on k:
    :math:`r_k - \lambda_i G_{ik} - \lambda_j G_{jk}`. These lose about
    :math:`\epsilon / \delta^{3/2}` of their accuracy (:math:`\lambda` are large and
    of opposite signs for nearly parallel rows), so where :math:`\delta <`
    :data:`ACCURATE_DELTA` the candidate is left to :func:`_offer_lines_directly`.

    Args:
        chunk: The chunk.
        At: Unit normals, shape (n, m, c), or (n, m, 1) for shared rows.
        Bt: Unit offsets, shape (m, c), or ``None``.
        Vt: Velocities, shape (n, c).
        table: Candidate ids.
        cross: For shared rows, the cross products of the non-parallel pairs.
        none_hom: True when no problem has b = 0.
    """
    R, rt, excl, G, best = chunk.R, chunk.rt, chunk.excl, chunk.G, chunk.best
    n, (m, c) = At.shape[0], R.shape
    d2, margin, tmp = chunk.buf
    delta, inv, lam_i, lam_j = (np.empty(c) for _ in range(4))
    both = np.empty(c, np.int64)
    deferred: list[tuple[np.ndarray, int, int, int]] = []
    for i, j in table.pairs:
        gij = G[i][j]
        np.bitwise_and(excl[i], excl[j], out=both)
        if n == 2 and not none_hom:  # b = 0: the origin, not the pair's point
            np.bitwise_or(both, chunk.hom_bits, out=both)
        near: np.ndarray | slice | None = None
        inv_dd: np.ndarray | float
        if cross is not None:  # shared rows
            if (i, j) not in cross:
                continue  # parallel
            dd = dot(cross[i, j], cross[i, j])
            inv_dd = 1.0 / dd
            if dd < ACCURATE_DELTA:
                near = slice(None)
        else:
            np.multiply(gij, gij, out=delta)
            np.subtract(1.0, delta, out=delta)
            if delta.min() < ACCURATE_DELTA:
                near = np.flatnonzero(delta < ACCURATE_DELTA)
            inv_dd = np.divide(1.0, delta, out=inv)
        np.multiply(R[j], gij, out=lam_i)
        np.subtract(R[i], lam_i, out=lam_i)
        np.multiply(R[i], gij, out=lam_j)
        np.subtract(R[j], lam_j, out=lam_j)
        if n == 3:  # (project2 has no sign test)
            _exclude_signs_of(lam_i, lam_j, chunk.best.tol, both, tmp)
        np.multiply(lam_i, inv_dd, out=lam_i)
        np.multiply(lam_j, inv_dd, out=lam_j)
        np.multiply(lam_i, R[i], out=d2)
        np.multiply(lam_j, R[j], out=tmp)
        np.add(d2, tmp, out=d2)
        first = True
        for k in range(m):
            if k == i or k == j:
                continue
            dst = margin if first else tmp
            np.multiply(lam_i, G[i][k], out=dst)
            np.subtract(rt[k], dst, out=dst)
            np.multiply(lam_j, G[j][k], out=delta)
            np.subtract(dst, delta, out=dst)
            if not first:
                np.minimum(margin, tmp, out=margin)
            first = False
        if near is not None:  # offered by _offer_lines_directly instead
            sel = np.arange(c) if isinstance(near, slice) else near
            deferred.append((sel, i, j, table.pair[i, j]))
            both[sel] = -1
        best.offer(d2, None if first else margin, both, table.pair[i, j])
    if deferred:
        _offer_lines_directly(deferred, chunk, At, Bt, Vt, none_hom)


def _offer_lines_directly(
    deferred: list[tuple[np.ndarray, int, int, int]],
    chunk: _Chunk,
    At: np.ndarray,
    Bt: np.ndarray | None,
    Vt: np.ndarray,
    none_hom: bool,
) -> None:
    """Offer pair candidates of nearly parallel rows with the one-problem formulas.

    All ``(problems, i, j, id)`` of a chunk at once: the line's point from the
    cross product (:func:`_line_points`), its distance, every slack directly, the
    exact ``PARALLEL`` test, the violated-row and KKT-sign tests; then, per
    problem, the closest of its valid ones is taken where it beats the tracker.
    """
    best = chunk.best
    n = Vt.shape[0]
    P = np.concatenate([sel for sel, _, _, _ in deferred])
    ii = np.concatenate([np.full(sel.size, i) for sel, i, _, _ in deferred])
    jj = np.concatenate([np.full(sel.size, j) for sel, _, j, _ in deferred])
    ids = np.concatenate([np.full(sel.size, cid) for sel, _, _, cid in deferred])
    per_problem = At.shape[2] != 1
    a = At[:, ii, P] if per_problem else At[:, ii, 0]  # (n, S)
    b = At[:, jj, P] if per_problem else At[:, jj, 0]
    rows = At[:, :, P] if per_problem else At  # (n, m, S) or (n, m, 1)
    zeros = np.zeros(P.size)
    bi = zeros if Bt is None else Bt[ii, P]
    bj = zeros if Bt is None else Bt[jj, P]
    v = Vt[:, P]
    tol = best.tol[P]
    point = _line_points(a, b, bi, bj, v)
    slack = (rows * point[:, None, :]).sum(axis=0)  # (m, S)
    if Bt is not None:
        slack -= Bt[:, P]
    bad = slack.min(axis=0) < -tol
    e = v - point
    d2 = (e * e).sum(axis=0)
    if n == 2:
        bad |= (a[0] * b[1] - a[1] * b[0]) ** 2 < PARALLEL * PARALLEL
        if not none_hom:
            bad |= chunk.hom_bits[P] != 0  # b = 0: the origin instead
    else:
        d = _cross_cols(a, b)
        bad |= (d * d).sum(axis=0) < PARALLEL * PARALLEL
        g = (a * b).sum(axis=0)  # the sign test of enumeration's _lines3
        ri, rj = chunk.R[ii, P], chunk.R[jj, P]
        bad |= (ri - g * rj > tol) | (rj - g * ri > tol)
    bad |= (chunk.excl[ii, P] & chunk.excl[jj, P]) != 0  # no violated row
    d2[bad] = np.inf
    order = np.lexsort((d2, P))  # per problem, its closest valid candidate first
    first = np.ones(order.size, bool)
    first[1:] = P[order[1:]] != P[order[:-1]]
    k = order[first]
    p, d2k = P[k], d2[k]
    better = d2k < best.best[p]
    best.best[p[better]] = d2k[better]
    best.ids[p[better]] = ids[k[better]]


def _vertices_each(
    chunk: _Chunk,
    At: np.ndarray,
    Bt: np.ndarray,
    Vt: np.ndarray,
    table: _Table,
    none_hom: bool,
) -> None:
    """Offer each vertex of three planes (R^3, offsets not all zero).

    Args:
        chunk: The chunk.
        At: Unit normals, shape (n, m, c) or (n, m, 1).
        Bt: Unit offsets, shape (m, c).
        Vt: Velocities, shape (3, c).
        table: Candidate ids.
        none_hom: True when no problem has b = 0.
    """
    excl, best = chunk.excl, chunk.best
    m, c = chunk.R.shape
    d2, margin, tmp = chunk.buf
    det, tdd, ndet, ndet2 = (np.empty(c) for _ in range(4))
    bits = np.empty(c, np.int64)
    w = np.empty((3, c))
    crosses = {ij: _cross_arrays(At, *ij) for ij in table.pairs}
    for ijk in table.triples:
        i, j, k = ijk
        ab, bc, ac = crosses[i, j], crosses[j, k], crosses[i, k]  # c x a = -ac
        np.multiply(At[0, i], bc[0], out=det)
        for comp in (1, 2):
            np.add(det, At[comp, i] * bc[comp], out=det)
        np.abs(det, out=tmp)
        np.subtract(tmp, DEPENDENT, out=tmp)
        np.right_shift(tmp.view(np.int64), 63, out=bits)  # -1 where dependent
        np.bitwise_or(bits, excl[i] & excl[j] & excl[k], out=bits)
        if not none_hom:
            np.bitwise_or(bits, chunk.hom_bits, out=bits)
        for comp in range(3):
            np.multiply(Bt[i], bc[comp], out=w[comp])
            np.subtract(w[comp], Bt[j] * ac[comp], out=w[comp])
            np.add(w[comp], Bt[k] * ab[comp], out=w[comp])
            np.divide(w[comp], det, out=w[comp])
        first = True
        for q in range(m):
            if q in ijk:
                continue
            dst = margin if first else tmp
            np.multiply(At[0, q], w[0], out=dst)
            for comp in (1, 2):
                np.multiply(At[comp, q], w[comp], out=d2)
                np.add(dst, d2, out=dst)
            np.subtract(dst, Bt[q], out=dst)
            if not first:
                np.minimum(margin, tmp, out=margin)
            first = False
        if not first:
            np.add(margin, best.tol, out=margin)
        for comp in range(3):  # w becomes e = w - v
            np.subtract(w[comp], Vt[comp], out=w[comp])
        np.multiply(w[0], w[0], out=d2)
        for comp in (1, 2):
            np.multiply(w[comp], w[comp], out=tmp)
            np.add(d2, tmp, out=d2)
        np.multiply(det, det, out=tdd)
        np.multiply(tdd, best.tol, out=tdd)
        np.negative(det, out=ndet)
        pairs = [(bc, det), (ac, ndet), (ab, det)]  # c x a = -(a x c)
        _exclude_negative_multipliers(w, pairs, tdd, bits, tmp, ndet2)
        best.offer(d2, None if first else margin, bits, table.triple[ijk])


def _cross_arrays(At: np.ndarray, i: int, j: int) -> tuple[np.ndarray, ...]:
    r""":math:`\hat a_i \times \hat a_j` per problem (only z in R^2)."""
    if At.shape[0] == 2:
        return (At[0, i] * At[1, j] - At[1, i] * At[0, j],)
    ax, ay, az = At[0, i], At[1, i], At[2, i]
    bx, by, bz = At[0, j], At[1, j], At[2, j]
    return (ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx)
