r"""The candidates of a chunk of problems: their ids, the best so far, the planes.

Every candidate of the batched enumeration has an id in a :class:`_Table` (0 is
``v_u``, 1 the origin, then planes, pairs and triples); a :class:`_Chunk` holds
the residuals :math:`r_i = \hat a_i^T v - \hat b_i` (shape (m, c)), the
tolerances and the violated rows of ``c`` problems, and its :class:`_Best`
keeps, per problem and without branches, the closest feasible candidate
offered so far (the package's docstring gives the formulas).
"""

from __future__ import annotations

from collections.abc import Sequence
from itertools import combinations

import numpy as np

#: Below this value of :math:`\delta = 1 - G_{ij}^2` a pair's candidate is computed
#: with the one-problem formulas (cross product, line point, direct slacks): the
#: residual form loses about :math:`\epsilon / \delta^{3/2}` (measured on random
#: rows: 4e-13 of the scale at 1e-2, 1e-11 at 1e-3, 3e-10 at 1e-4, against a
#: tolerance of 1e-9).
ACCURATE_DELTA = 1e-2

_VU, _ORIGIN, _PLANE, _PAIR, _TRIPLE = 0, 1, 2, 3, 4
_INF_BITS = np.array(np.inf).view(np.int64)

#: Gram entries ``G[i][k]``: floats (shared rows) or arrays of shape (c,).
Gram = Sequence[Sequence["np.ndarray | float"]]


class _Table:
    """Candidate ids: 0 is v_u, 1 the origin, then planes, pairs and triples.

    Attributes:
        kind: Kind of each candidate, shape (K,).
        rows: Its rows (unused entries 0), shape (K, 3).
        pairs, triples: ``(i, j)`` and ``(i, j, k)`` in increasing order.
        plane, pair, triple: Id of plane ``i``, pair ``(i, j)``, triple
            ``(i, j, k)``.
    """

    def __init__(self, m: int, n: int) -> None:
        self.pairs = list(combinations(range(m), 2))
        self.triples = list(combinations(range(m), 3)) if n == 3 else []
        size = 2 + m + len(self.pairs) + len(self.triples)
        self.kind = np.zeros(size, np.int8)
        self.rows = np.zeros((size, 3), np.intp)
        self.kind[1] = _ORIGIN
        self.plane = list(range(2, 2 + m))
        self.kind[2 : 2 + m] = _PLANE
        self.rows[2 : 2 + m, 0] = np.arange(m)
        cid = 2 + m
        self.pair: dict[tuple[int, ...], int] = {}
        for ij in self.pairs:
            self.pair[ij], self.kind[cid], self.rows[cid, :2] = cid, _PAIR, ij
            cid += 1
        self.triple: dict[tuple[int, ...], int] = {}
        for ijk in self.triples:
            self.triple[ijk], self.kind[cid], self.rows[cid] = cid, _TRIPLE, ijk
            cid += 1


class _Best:
    """The closest feasible candidate so far, per problem (branch-free updates).

    Args:
        best: Its squared distance to v_u, ``inf`` while none, shape (c,).
        ids: Its id in the :class:`_Table`, int64 shape (c,).
        tol: The feasibility tolerance of each problem, shape (c,).
    """

    def __init__(self, best: np.ndarray, ids: np.ndarray, tol: np.ndarray) -> None:
        c = best.shape[0]
        self.best = best
        self.ids = ids
        self.tol = tol
        self._bad = np.empty(c, np.int64)
        self._better = np.empty(c, bool)
        self._step = np.empty(c, np.int64)

    def offer(
        self,
        d2: np.ndarray,
        margin: np.ndarray | None,
        excluded: np.ndarray | None,
        cid: int,
    ) -> None:
        """Take candidate ``cid`` where it applies, is feasible and is closer.

        Args:
            d2: Its squared distance to v_u, shape (c,); overwritten.
            margin: Smallest slack plus the tolerance, shape (c,): feasible where
                ``>= 0`` (its sign bit is read, so it must never be ``-0.0``:
                every margin is computed as ``x + tol`` or ``(r_k + tol) - y``
                with ``tol >= +0``); ``None`` when always feasible.
            excluded: ``-1`` where the candidate does not apply (no violated row
                among its rows, parallel rows ...), else 0, int64 shape (c,);
                ``None`` when it always applies.
            cid: Its id.
        """
        bad = excluded
        if margin is not None:
            bad = np.right_shift(margin.view(np.int64), 63, out=self._bad)
            if excluded is not None:
                np.bitwise_or(bad, excluded, out=bad)
        if bad is not None:
            bits = d2.view(np.int64)
            np.bitwise_or(bits, bad, out=bits)  # all bits set: a quiet NaN
        better = np.less(d2, self.best, out=self._better)  # False for NaN
        np.fmin(self.best, d2, out=self.best)  # ignores NaN
        step = np.subtract(cid, self.ids, out=self._step)
        np.multiply(step, better, out=step)
        np.add(self.ids, step, out=self.ids)


class _Chunk:
    r"""Residuals, tolerances, violated rows and the tracker of a chunk.

    Args:
        R: Residuals :math:`r_i = \hat a_i^T v - \hat b_i`, shape (m, c).
        vv: :math:`\|v\|^2`, shape (c,).
        bmax: :math:`\max(0, \max_i \hat b_i)`, a float or shape (c,).
        rho: Relative tolerance.
        hom: True where b = 0: a bool or shape (c,).
        G: Gram entries.

    Attributes:
        best: The tracker, started at v_u where no row is violated, else at the
            origin where b = 0, else at "none".
        rt: :math:`r + \tau`, shape (m, c).
        excl: ``-1`` where row i is *not* violated, else 0, shape (m, c).
        hom_bits: ``-1`` where b = 0, else 0, shape (c,).
        buf: Three scratch arrays of shape (c,).
    """

    def __init__(
        self,
        R: np.ndarray,
        vv: np.ndarray,
        bmax: np.ndarray | float,
        rho: float,
        hom: bool | np.ndarray,
        G: Gram,
    ) -> None:
        self.R, self.G = R, G
        tol = np.sqrt(vv)
        np.maximum(tol, bmax, out=tol)
        np.multiply(tol, rho, out=tol)
        self.rt = R + tol
        excl = np.right_shift(self.rt.view(np.int64), 63)  # -1 where violated
        violated_any = np.bitwise_or.reduce(excl, axis=0)
        self.excl = np.invert(excl, out=excl)
        if isinstance(hom, bool):
            self.hom_bits = np.full(vv.shape, -1 if hom else 0, np.int64)
        else:
            self.hom_bits = np.negative(hom.astype(np.int64))
        h = self.hom_bits
        first = (vv.view(np.int64) & h) | (_INF_BITS & ~h)  # |v|^2 or inf
        best = (first & violated_any).view(np.float64)  # 0 where v_u is feasible
        self.best = _Best(best, violated_any & h & _ORIGIN, tol)
        self.buf = (np.empty(vv.shape), np.empty(vv.shape), np.empty(vv.shape))

    def planes(self, table: _Table) -> None:
        """Offer the projection onto each row's plane; slack on k: r_k - r_i G_ik."""
        R, rt, G = self.R, self.rt, self.G
        d2, margin, tmp = self.buf
        for i in range(R.shape[0]):
            ri = R[i]
            np.multiply(ri, ri, out=d2)
            first = True
            for k in range(R.shape[0]):
                if k == i:
                    continue
                g = G[i][k]
                if isinstance(g, float) and g == 0.0:
                    if first:
                        np.copyto(margin, rt[k])
                    else:
                        np.minimum(margin, rt[k], out=margin)
                else:
                    dst = margin if first else tmp
                    np.multiply(ri, g, out=dst)
                    np.subtract(rt[k], dst, out=dst)
                    if not first:
                        np.minimum(margin, tmp, out=margin)
                first = False
            self.best.offer(d2, None if first else margin, self.excl[i], table.plane[i])

    def gate(
        self, points: np.ndarray, slack: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """``(points, ok)``, ok where a candidate was found and passed the gate.

        The gate is :func:`qpslide.solve`'s: every slack of ``points`` (given,
        shape (m, c), computed directly from the rows) is ``>= -tol``.
        """
        ok = slack.min(axis=0) >= -self.best.tol
        ok &= self.best.best < np.inf
        return points, ok
