r"""A batch whose problems share their rows: the geometry computed once.

With shared rows the Gram entries, the cross products, every line's point
:math:`p_0`, direction and the affine slacks :math:`\alpha_k + t \beta_k` on
the other rows, and every constant vertex with its smallest slack, are
constants (Python floats, :mod:`qpslide.methods.enumeration.planes`); a chunk
then costs a few numpy operations per candidate, and the answer is read as
:math:`M_{id} v + q_{id}`.
"""

from __future__ import annotations

import math

import numpy as np

from qpslide.batch.candidates import _VU, ACCURATE_DELTA, _Chunk, _Table
from qpslide.batch.signs import _exclude_negative_multipliers, _exclude_wrong_signs
from qpslide.methods.enumeration.planes import (
    PARALLEL,
    Vector,
    cross,
    dot,
    line_point,
    vertex,
)


class _SharedRows:
    r"""Unit normals shared by the whole batch and their geometry (Python floats).

    Args:
        A: The normals, shape (m, n), finite, no zero row.
        table: The candidate ids.

    Attributes:
        A: Unit normals, shape (m, n).
        norms: Norms of the given rows, shape (m,).
        rows: Unit normals padded to R^3.
        G: Gram entries (floats).
        cross: :math:`\hat a_i \times \hat a_j` of the pairs that are not
            parallel (``PARALLEL``), by pair.
    """

    def __init__(self, A: np.ndarray, table: _Table) -> None:
        n = A.shape[1]
        self.norms = np.sqrt(np.einsum("ij,ij->i", A, A))
        self.A = A / self.norms[:, None]
        self.rows = [tuple(float(x) for x in a) + (0.0,) * (3 - n) for a in self.A]
        self.G = [[dot(a, c) for c in self.rows] for a in self.rows]
        self.cross: dict[tuple[int, ...], Vector] = {}
        for i, j in table.pairs:
            d = cross(self.rows[i], self.rows[j])
            if dot(d, d) >= PARALLEL * PARALLEL:
                self.cross[i, j] = d


class _SharedPlan:
    """Constants of a batch whose problems share their rows and offsets.

    Args:
        shared: The rows.
        b_unit: Unit offsets, shape (m,), or ``None`` for zeros.
        table: The candidate ids.
    """

    def __init__(
        self, shared: _SharedRows, b_unit: np.ndarray | None, table: _Table
    ) -> None:
        m, n = shared.A.shape
        b = np.zeros(m) if b_unit is None or not b_unit.any() else b_unit
        rows, offs = shared.rows, [float(x) for x in b]
        self.n, self.A, self.b, self.G, self.table = n, shared.A, b, shared.G, table
        self.hom = not b.any()
        self.bmax = max(0.0, float(b.max()))
        # the answer is M[id] v + q[id] (M and q padded to R^3)
        M = np.zeros((len(table.kind), 3, 3))
        q = np.zeros((len(table.kind), 3))
        M[_VU] = np.eye(3)
        for i, a in enumerate(rows):
            M[table.plane[i]] = np.eye(3) - np.outer(a, a)
            q[table.plane[i]] = np.multiply(a, offs[i])
        #: (pair, d / |d|^2, t0, alpha, beta, 1 / |d|^2, (p0, d) or None): the line
        #: p0 + t d
        self.lines: list[
            tuple[
                tuple[int, ...],
                Vector,
                float,
                Vector,
                Vector,
                float,
                tuple[Vector, Vector] | None,
            ]
        ] = []
        #: (w, sigma, rows, id, kkt): constant points, their smallest slack and,
        #: for vertices, (cross products, det) for the multipliers' signs
        self.points: list[
            tuple[
                Vector,
                float,
                tuple[int, ...],
                int,
                tuple[tuple[Vector, ...], float] | None,
            ]
        ] = []
        for (i, j), d in shared.cross.items():
            dd = dot(d, d)
            cid = table.pair[i, j]
            others = [k for k in range(m) if k not in (i, j)]
            p0 = line_point(rows[i], rows[j], offs[i], offs[j], d, dd)
            if n == 2:  # the pair's point; for b = 0 the origin is the candidate
                if not self.hom:
                    self._add_point(p0, (i, j), rows, offs, others, cid)
                    q[cid] = p0
                continue
            t0 = dot(p0, d) / dd
            M[cid] = np.outer(d, d) / dd
            q[cid] = np.subtract(p0, np.multiply(d, t0))
            alpha = tuple(dot(rows[k], p0) - offs[k] for k in others)
            beta = tuple(dot(rows[k], d) for k in others)
            dp = tuple(x / dd for x in d)
            # nearly parallel rows: the distance from |v - p0 - t d|^2 (the
            # residual form divides a cancelling sum by |d|^2)
            direct = (p0, d) if dd < ACCURATE_DELTA else None
            self.lines.append(((i, j), dp, t0, alpha, beta, 1.0 / dd, direct))
        for ijk in table.triples if not self.hom else ():
            a, b_, c = (rows[i] for i in ijk)
            w = vertex(a, b_, c, *(offs[i] for i in ijk))
            if w is not None:
                others = [k for k in range(m) if k not in ijk]
                det = dot(a, cross(b_, c))
                kkt = ((cross(b_, c), cross(c, a), cross(a, b_)), det)
                self._add_point(w, ijk, rows, offs, others, table.triple[ijk], kkt)
                q[table.triple[ijk]] = w
        self._M = [
            [np.ascontiguousarray(M[:, r, s]) for s in range(n)] for r in range(n)
        ]
        self._q = [np.ascontiguousarray(q[:, r]) for r in range(n)]

    def _add_point(
        self,
        w: Vector,
        ijk: tuple[int, ...],
        rows: list[Vector],
        offs: list[float],
        others: list[int],
        cid: int,
        kkt: tuple[tuple[Vector, ...], float] | None = None,
    ) -> None:
        sigma = min((dot(rows[k], w) - offs[k] for k in others), default=math.inf)
        self.points.append((w, sigma, ijk, cid, kkt))

    def solve(self, Vt: np.ndarray, rho: float) -> tuple[np.ndarray, np.ndarray]:
        """Answers of a chunk, shape (n, c), and where they passed the gate.

        Args:
            Vt: The users' velocities, one row per component, shape (n, c).
            rho: Relative tolerance.
        """
        n, c = Vt.shape
        R = self.A @ Vt
        if not self.hom:
            R -= self.b[:, None]
        vv = np.einsum("ic,ic->c", Vt, Vt)
        chunk = _Chunk(R, vv, self.bmax, rho, self.hom, self.G)
        best, excl, tol = chunk.best, chunk.excl, chunk.best.tol
        chunk.planes(self.table)
        d2, margin, tmp = chunk.buf
        rr = np.multiply(R, R)
        both = np.empty(c, np.int64)
        t = np.empty(c)
        for (i, j), dp, t0, alpha, beta, inv_dd, direct in self.lines:
            np.multiply(Vt[0], dp[0], out=t)
            for comp in (1, 2):
                np.multiply(Vt[comp], dp[comp], out=tmp)
                np.add(t, tmp, out=t)
            if t0 != 0.0:
                np.subtract(t, t0, out=t)
            g = None
            if beta and self.hom:  # min_k t beta_k = min(t min beta, t max beta)
                lo, hi = min(beta), max(beta)
                g = np.multiply(t, lo, out=margin)
                if hi != lo:
                    np.multiply(t, hi, out=tmp)
                    np.minimum(g, tmp, out=g)
                np.add(g, tol, out=g)
            elif beta:
                for k, (a_k, b_k) in enumerate(zip(alpha, beta, strict=True)):
                    dst = margin if k == 0 else tmp
                    np.multiply(t, b_k, out=dst)
                    np.add(dst, a_k, out=dst)
                    if k:
                        np.minimum(margin, tmp, out=margin)
                g = np.add(margin, tol, out=margin)
            if (
                direct is None
            ):  # |v - line|^2 = (r_i^2 + r_j^2 - 2 G_ij r_i r_j) / |d|^2
                np.multiply(R[i], R[j], out=d2)
                np.multiply(d2, -2.0 * self.G[i][j], out=d2)
                np.add(d2, rr[i], out=d2)
                np.add(d2, rr[j], out=d2)
                np.multiply(d2, inv_dd, out=d2)
            else:  # |v - p0 - t d|^2
                d2.fill(0.0)
                for comp in range(3):
                    np.multiply(t, direct[1][comp], out=tmp)
                    np.add(tmp, direct[0][comp], out=tmp)
                    np.subtract(Vt[comp], tmp, out=tmp)
                    np.multiply(tmp, tmp, out=tmp)
                    np.add(d2, tmp, out=d2)
            np.bitwise_and(excl[i], excl[j], out=both)
            _exclude_wrong_signs(R[i], R[j], self.G[i][j], tol, both, tmp, t)
            best.offer(d2, g, both, self.table.pair[i, j])
        tol_max = float(tol.max())
        e, tdd = np.empty((n, c)), np.empty(c)
        for w, sigma, ijk, cid, kkt in self.points:
            if sigma + tol_max < 0.0:  # exact: no problem of the chunk accepts w
                continue
            for comp in range(n):
                np.subtract(w[comp], Vt[comp], out=e[comp])
            np.multiply(e[0], e[0], out=d2)
            for comp in range(1, n):
                np.multiply(e[comp], e[comp], out=tmp)
                np.add(d2, tmp, out=d2)
            g = None if sigma >= 0.0 else np.add(tol, sigma, out=margin)
            np.bitwise_and(excl[ijk[0]], excl[ijk[1]], out=both)
            if kkt is not None:  # a vertex (R^3)
                np.bitwise_and(both, excl[ijk[2]], out=both)
                crosses, det = kkt
                np.multiply(tol, det * det, out=tdd)
                pairs = [(cross, det) for cross in crosses]
                _exclude_negative_multipliers(e, pairs, tdd, both, tmp, t)
            best.offer(d2, g, both, cid)
        points = np.empty((n, c))
        for r in range(n):
            np.take(self._q[r], best.ids, out=points[r])
            for col in range(n):
                np.take(self._M[r][col], best.ids, out=tmp)
                np.multiply(tmp, Vt[col], out=tmp)
                np.add(points[r], tmp, out=points[r])
        slack = self.A @ points
        if not self.hom:
            slack -= self.b[:, None]
        return chunk.gate(points, slack)
