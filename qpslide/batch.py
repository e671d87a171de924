r"""The exact sliding velocity for many problems at once (vectorised enumeration).

For problems :math:`p = 1..N`, each with the user's velocity :math:`v_p \in
\mathbb{R}^n` (n = 2 or 3) and limitations :math:`A_p v \ge b_p`,
:func:`slide_batch` returns every projection

.. math::  v^*_p = \arg\min_v \|v - v_p\|^2 \quad \text{s.t.} \quad
           \hat a_{p,i}^T v \ge \hat b_{p,i},\ i = 1..m,

on unit rows :math:`\hat a = a / \|a\|`, :math:`\hat b = b / \|a\|`, with the
candidates, the proof and the tolerance of the one-problem enumeration
(:mod:`qpslide.methods.enumeration`, :func:`qpslide.solve`):

* candidates: :math:`v_p`; its projection onto the plane of each violated row; onto
  the intersection line of each pair of non-parallel planes (:math:`\|\hat a_i
  \times \hat a_j\| \ge` ``PARALLEL``) of which one row at least is violated (in
  R^2: the intersection point); the origin when :math:`b_p = 0`, else each vertex
  of three planes (:math:`|\det| \ge` ``DEPENDENT``) with a violated row (R^3);
  in R^3 a line or vertex whose KKT multipliers have the wrong sign is skipped, as
  there (line: :math:`r_i - G_{ij} r_j > \tau_p` or :math:`r_j - G_{ij} r_i >
  \tau_p`; vertex ``w``: :math:`((w - v)^T c)\det < -\tau_p \det^2` for ``c``
  one of the three cross products);
* a row is violated when its slack :math:`\hat a^T v - \hat b < -\tau_p`, and a
  candidate is feasible when every slack is :math:`\ge -\tau_p`, with
  :math:`\tau_p = \rho\, s_p`, :math:`\rho` = ``FEAS_RTOL`` and
  :math:`s_p = \max(\|v_p\|, \max_i \max(\hat b_{p,i}, 0))` (the velocity
  scale of :func:`qpslide.solve`'s tolerance contract: negative offsets never
  enter it);
* the answer is the feasible candidate closest to :math:`v_p`.

**Why the candidates are not "every plane, pair and triple".** A vectorised code
could evaluate all of them, violated or not: with exact arithmetic and
:math:`\tau = 0` that is harmless, because the projection is the unique point of
the set closest to :math:`v_p`, it belongs to the smaller list, and every extra
feasible candidate lies in the set, hence is farther. With :math:`\tau > 0`
"feasible" means the slightly larger set :math:`P_\tau = \{A v \ge b - \tau\}`,
and an extra candidate in :math:`P_\tau \setminus P` can be *closer* than the
projection while lying about :math:`\sqrt{\tau \|v^* - v_p\|}` from it.
Example (R^2, b = 0): rows :math:`y \ge 0` and :math:`-s x - y \ge 0` (a thin
wedge), :math:`v_p = (0, -1)`; the projection is the origin, but the projection
of :math:`v_p` onto the second row's line, which :math:`v_p` satisfies, is
:math:`\approx (s, -s^2)`: it violates :math:`y \ge 0` by :math:`s^2`, so for
:math:`s = 0.9 \sqrt{\rho}` it is "feasible", closer than the origin, and wrong
by :math:`2.8 \cdot 10^{-5}`. So the candidates carry the same "at least one
violated row" masks as the one-problem code, and the results are the same.
(The one-problem code has the same sensitivity for two *violated* rows at an
angle of about :math:`\sqrt{\rho}`; see ``tests/test_batch.py``.)

**How it is vectorised.** Problems are processed in chunks of :data:`CHUNK`;
Python loops run over the candidates only, each step being a numpy operation on
arrays of shape (chunk,). Everything is written with the residuals
:math:`r_i = \hat a_i^T v - \hat b_i` (shape (m, chunk)) and the Gram entries
:math:`G_{ik} = \hat a_i^T \hat a_k` (constants when the rows are shared):

* plane ``i``: the point :math:`v - r_i \hat a_i`, distance :math:`r_i^2`,
  slack on row ``k``: :math:`r_k - r_i G_{ik}`;
* pair ``(i, j)``: :math:`v - \lambda_i \hat a_i - \lambda_j \hat a_j` with
  :math:`\lambda_i = (r_i - G_{ij} r_j)/\delta`, :math:`\lambda_j = (r_j - G_{ij}
  r_i)/\delta`, :math:`\delta = \|\hat a_i \times \hat a_j\|^2 = 1 - G_{ij}^2`;
  distance :math:`\lambda_i r_i + \lambda_j r_j = (r_i^2 + r_j^2 - 2 G_{ij} r_i
  r_j)/\delta`; slack :math:`r_k - \lambda_i G_{ik} - \lambda_j G_{jk}`. For
  nearly parallel rows the :math:`\lambda` are large with opposite signs and
  these lose :math:`\epsilon/\delta^{3/2}` of accuracy: where :math:`\delta <`
  :data:`ACCURATE_DELTA` the candidate is recomputed, for those problems only,
  with the one-problem formulas (:math:`\delta` from the cross product, the
  point :math:`p_0 + t d`, every slack directly). With shared rows the line is
  :math:`p_0 + t d` (:math:`d = \hat a_i \times \hat a_j`, :math:`t = (v -
  p_0)^T d / \delta`) and its slack on row ``k`` is the affine function
  :math:`\alpha_k + t \beta_k` with constants :math:`\alpha_k = \hat a_k^T p_0 -
  \hat b_k`, :math:`\beta_k = \hat a_k^T d`; for :math:`b = 0` these lines all
  pass through 0 and the smallest slack is :math:`\min(t \min_k \beta_k, t
  \max_k \beta_k)`: two products whatever m (the distance is
  :math:`\|v - p_0 - t d\|^2` when :math:`\delta <` :data:`ACCURATE_DELTA`);
* triple ``(i, j, k)`` (and, in R^2 with shared rows, pair ``(i, j)``): with
  shared rows a constant point ``w`` whose smallest slack :math:`\sigma_w` is a
  constant, feasible when :math:`\sigma_w + \tau_p \ge 0`; a vertex that no
  problem of the chunk can accept is skipped (an exact test); per problem, the
  vertex formula of the one-problem code.

The closest feasible candidate is kept without branches: an infeasible or
inapplicable candidate's squared distance has all its bits set (a NaN), which
``fmin`` ignores and ``<`` rejects, and the winner's index is updated by
``id += (d2 < best) * (cid - id)``. The answer is then rebuilt from the winner
with the one-problem formulas, and passes the same gate as :func:`qpslide.solve`
(every slack :math:`\ge -\tau_p`, computed directly). A problem whose answer fails
the gate, or for which no candidate passed (rounding at the boundary, or an empty
set), is solved again by the one-problem enumeration, so a returned velocity is
never looser than :func:`qpslide.solve`'s.

**Throughput** (N = 10^5, m = 6, n = 3, one thread, 2-vCPU AMD EPYC, numpy 2.4,
median of 7 calls, ``time.perf_counter``; the machine was shared with other jobs
and figures drift by about 20 %): shared rows 4.4 M problems/s for b = 0 (0.23 us
each) and 3.3 M/s for b <= 0; rows per problem 1.95 M/s for b = 0 (0.5 us) and
0.76 M/s for b <= 0 (its 20 vertices cost as much as the rest). Rows per
problem, b = 0: pairs 56 % of the time (of which 11 % for the nearly parallel
ones, redone with the one-problem formulas), rebuilding the answers 11 %,
normalising the rows 10 %, planes 9 %, Gram entries 5 %. Chunks of 2048 / 4096 /
8192 / 16384 problems: 1.2 / 1.5 / 1.95 / 1.6 M/s there.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from itertools import combinations

import numpy as np
from numpy.typing import ArrayLike

from qpslide.errors import InvalidInputError
from qpslide.halfspaces import MIN_NORMAL_NORM, HalfSpaces
from qpslide.methods.enumeration import DEPENDENT, PARALLEL, project2, project3
from qpslide.sliding import FEAS_RTOL, MAX_SCALE

#: Problems per chunk (for m <= 6; fewer for more rows per problem): each
#: numpy call then works on arrays that stay in the cache.
CHUNK = 8192
#: Below this value of :math:`\delta = 1 - G_{ij}^2` a pair's candidate is computed
#: with the one-problem formulas (cross product, line point, direct slacks): the
#: residual form loses about :math:`\epsilon / \delta^{3/2}` (measured on random
#: rows: 4e-13 of the scale at 1e-2, 1e-11 at 1e-3, 3e-10 at 1e-4, against a
#: tolerance of 1e-9).
ACCURATE_DELTA = 1e-2
#: How many problems an error message lists.
MAX_LISTED = 10

_VU, _ORIGIN, _PLANE, _PAIR, _TRIPLE = 0, 1, 2, 3, 4
_INF_BITS = np.array(np.inf).view(np.int64)

Vec = tuple[float, ...]
#: Gram entries ``G[i][k]``: floats (shared rows) or arrays of shape (c,).
Gram = Sequence[Sequence["np.ndarray | float"]]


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
        self.G = [[_dot(a, c) for c in self.rows] for a in self.rows]
        self.cross: dict[tuple[int, ...], Vec] = {}
        for i, j in table.pairs:
            d = _cross(self.rows[i], self.rows[j])
            if _dot(d, d) >= PARALLEL * PARALLEL:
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
            tuple[tuple[int, ...], Vec, float, Vec, Vec, float, tuple[Vec, Vec] | None]
        ] = []
        #: (w, sigma, rows, id, kkt): constant points, their smallest slack and,
        #: for vertices, (cross products, det) for the multipliers' signs
        self.points: list[
            tuple[
                Vec, float, tuple[int, ...], int, tuple[tuple[Vec, ...], float] | None
            ]
        ] = []
        for (i, j), d in shared.cross.items():
            dd = _dot(d, d)
            cid = table.pair[i, j]
            others = [k for k in range(m) if k not in (i, j)]
            p0 = _line_point(rows[i], rows[j], offs[i], offs[j], d, dd)
            if n == 2:  # the pair's point; for b = 0 the origin is the candidate
                if not self.hom:
                    self._add_point(p0, (i, j), rows, offs, others, cid)
                    q[cid] = p0
                continue
            t0 = _dot(p0, d) / dd
            M[cid] = np.outer(d, d) / dd
            q[cid] = np.subtract(p0, np.multiply(d, t0))
            alpha = tuple(_dot(rows[k], p0) - offs[k] for k in others)
            beta = tuple(_dot(rows[k], d) for k in others)
            dp = tuple(x / dd for x in d)
            # nearly parallel rows: the distance from |v - p0 - t d|^2 (the
            # residual form divides a cancelling sum by |d|^2)
            direct = (p0, d) if dd < ACCURATE_DELTA else None
            self.lines.append(((i, j), dp, t0, alpha, beta, 1.0 / dd, direct))
        for ijk in table.triples if not self.hom else ():
            a, b_, c = (rows[i] for i in ijk)
            w = _vertex(a, b_, c, *(offs[i] for i in ijk))
            if w is not None:
                others = [k for k in range(m) if k not in ijk]
                det = _dot(a, _cross(b_, c))
                kkt = ((_cross(b_, c), _cross(c, a), _cross(a, b_)), det)
                self._add_point(w, ijk, rows, offs, others, table.triple[ijk], kkt)
                q[table.triple[ijk]] = w
        self._M = [
            [np.ascontiguousarray(M[:, r, s]) for s in range(n)] for r in range(n)
        ]
        self._q = [np.ascontiguousarray(q[:, r]) for r in range(n)]

    def _add_point(
        self,
        w: Vec,
        ijk: tuple[int, ...],
        rows: list[Vec],
        offs: list[float],
        others: list[int],
        cid: int,
        kkt: tuple[tuple[Vec, ...], float] | None = None,
    ) -> None:
        sigma = min((_dot(rows[k], w) - offs[k] for k in others), default=math.inf)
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


def _exclude_wrong_signs(
    ri: np.ndarray,
    rj: np.ndarray,
    g: float,
    tol: np.ndarray,
    excluded: np.ndarray,
    u_i: np.ndarray,
    u_j: np.ndarray,
) -> None:
    r"""Exclude a line where a KKT multiplier has the wrong sign (enumeration's test).

    The line's multipliers are :math:`\mu_i = -(r_i - G_{ij} r_j) / \delta` and
    :math:`\mu_j = -(r_j - G_{ij} r_i) / \delta`; the projection's support has
    :math:`\mu > 0`, and the one-problem code skips the line where
    :math:`r_i - G_{ij} r_j > \tau` or :math:`r_j - G_{ij} r_i > \tau`.
    ``u_i`` and ``u_j`` are scratch arrays.
    """
    np.multiply(rj, g, out=u_i)
    np.subtract(ri, u_i, out=u_i)
    np.multiply(ri, g, out=u_j)
    np.subtract(rj, u_j, out=u_j)
    _exclude_signs_of(u_i, u_j, tol, excluded, u_i)


def _exclude_signs_of(
    u_i: np.ndarray,
    u_j: np.ndarray,
    tol: np.ndarray,
    excluded: np.ndarray,
    out: np.ndarray,
) -> None:
    """``excluded |= -1`` where ``max(u_i, u_j) > tol``; ``out`` is scratch."""
    np.maximum(u_i, u_j, out=out)
    np.subtract(tol, out, out=out)  # never -0.0: tol is not -0.0
    bits = out.view(np.int64)
    np.right_shift(bits, 63, out=bits)
    np.bitwise_or(excluded, bits, out=excluded)


def _exclude_negative_multipliers(
    e: np.ndarray,
    crosses: Sequence[tuple[Sequence[np.ndarray | float], np.ndarray | float]],
    tdd: np.ndarray,
    excluded: np.ndarray,
    tmp: np.ndarray,
    tmp2: np.ndarray,
) -> None:
    r"""Exclude a vertex where a KKT multiplier is below ``-tol`` (enumeration's test).

    With ``e = w - v`` the multipliers are :math:`(e^T c) / \det` for ``c`` one
    of :math:`\hat a_j \times \hat a_k`, :math:`\hat a_k \times \hat a_i`,
    :math:`\hat a_i \times \hat a_j`; the one-problem code skips the vertex when
    :math:`(e^T c) \det < -\tau \det^2` for one of them.

    Args:
        e: ``w - v``, shape (3, c).
        crosses: ``(c, s)`` pairs: the components of ``c`` (floats or arrays) and
            ``s`` with ``s = det`` (or ``-det`` when ``c`` is given negated).
        tdd: :math:`\tau \det^2`, shape (c,).
        excluded: Exclusion bits, updated.
        tmp: Scratch array of shape (c,).
        tmp2: Scratch array of shape (c,).
    """
    bits = tmp.view(np.int64)
    for cross, scale in crosses:
        np.multiply(e[0], cross[0], out=tmp)
        for comp in (1, 2):
            np.multiply(e[comp], cross[comp], out=tmp2)
            np.add(tmp, tmp2, out=tmp)
        np.multiply(tmp, scale, out=tmp)
        np.add(tmp, tdd, out=tmp)  # never -0.0: tdd >= +0
        np.right_shift(bits, 63, out=bits)
        np.bitwise_or(excluded, bits, out=excluded)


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


def _unit_rows(A_c: np.ndarray, offset: int) -> tuple[np.ndarray, np.ndarray]:
    """Validate and normalise a chunk's rows: (n, m, c) unit normals, (m, c) norms."""
    At = A_c.transpose(2, 1, 0).copy()  # a copy: normalised in place below
    norms = At[0] * At[0]
    for comp in range(1, At.shape[0]):
        norms += At[comp] * At[comp]
    if not np.isfinite(norms).all():
        if not np.isfinite(At).all():
            raise InvalidInputError("normals", "contains NaN or inf")
        raise InvalidInputError("normals", "a row's norm overflows; scale it down")
    np.sqrt(norms, out=norms)
    if norms.min() < MIN_NORMAL_NORM:
        rows, problems = np.nonzero(norms < MIN_NORMAL_NORM)
        order = np.lexsort((rows, problems))[:MAX_LISTED]
        listed = [(int(problems[k]) + offset, int(rows[k])) for k in order]
        raise InvalidInputError(
            "normals",
            f"(problem, row) pairs {listed} have a zero normal (norm < "
            f"{MIN_NORMAL_NORM}); a limitation needs a direction: drop the row",
        )
    At /= norms
    return At, norms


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
    cross: dict[tuple[int, ...], Vec] | None,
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
            dd = _dot(cross[i, j], cross[i, j])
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


def _rebuild_each(
    ids: np.ndarray,
    table: _Table,
    Vt: np.ndarray,
    At: np.ndarray,
    Bt: np.ndarray | None,
    R: np.ndarray,
) -> np.ndarray:
    """The chosen candidates, with the one-problem formulas. Shape (n, c).

    Args:
        ids: The chosen candidates, shape (c,).
        table: Candidate ids.
        Vt: Velocities, shape (n, c).
        At: Unit normals, shape (n, m, c) or (n, m, 1).
        Bt: Unit offsets, shape (m, c), or ``None``.
        R: Residuals, shape (m, c).
    """
    n, c = Vt.shape
    out = Vt.copy()
    kind = table.kind[ids]
    which = table.rows[ids]
    flat_A = At.reshape(n, -1)
    per_problem = At.shape[2] != 1

    def gather(sel: np.ndarray, col: int) -> tuple[np.ndarray, np.ndarray]:
        """Rows ``which[sel, col]`` of problems ``sel``: (n, s) normals, offsets."""
        idx = which[sel, col]
        flat = idx * c + sel
        a = flat_A.take(flat if per_problem else idx, axis=1)
        return a, np.zeros(sel.size) if Bt is None else Bt.take(flat)

    out[:, kind == _ORIGIN] = 0.0
    sel = np.flatnonzero(kind == _PLANE)
    if sel.size:
        a, _ = gather(sel, 0)
        out[:, sel] -= R.take(which[sel, 0] * c + sel) * a
    sel = np.flatnonzero(kind == _PAIR)
    if sel.size:
        (a, bi), (b, bj) = gather(sel, 0), gather(sel, 1)
        out[:, sel] = _line_points(a, b, bi, bj, Vt[:, sel])
    sel = np.flatnonzero(kind == _TRIPLE)
    if sel.size:
        (a, bi), (b, bj), (cc, bk) = gather(sel, 0), gather(sel, 1), gather(sel, 2)
        bc, ca, ab = _cross_cols(b, cc), _cross_cols(cc, a), _cross_cols(a, b)
        out[:, sel] = (bi * bc + bj * ca + bk * ab) / (a * bc).sum(axis=0)
    return out


def _cross_cols(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Cross products of columns, shape (3, s)."""
    return np.stack(
        [
            a[1] * b[2] - a[2] * b[1],
            a[2] * b[0] - a[0] * b[2],
            a[0] * b[1] - a[1] * b[0],
        ]
    )


def _line_points(
    a: np.ndarray, b: np.ndarray, bi: np.ndarray, bj: np.ndarray, v: np.ndarray
) -> np.ndarray:
    r"""Projections of ``v`` onto the lines of pairs of planes, shape (n, s).

    The formulas of :mod:`~qpslide.methods.enumeration`: in R^3 the point
    :math:`p_0 = (b_i (a_j \times d) + b_j (d \times a_i)) / |d|^2` plus
    :math:`t d`; in R^2 the intersection point. Columns are problems.
    """
    if a.shape[0] == 2:
        det = a[0] * b[1] - a[1] * b[0]
        return np.stack([(bi * b[1] - bj * a[1]) / det, (a[0] * bj - b[0] * bi) / det])
    d = _cross_cols(a, b)
    dd = (d * d).sum(axis=0)
    p = (bi * _cross_cols(b, d) + bj * _cross_cols(d, a)) / dd
    t = ((v - p) * d).sum(axis=0) / dd
    return p + t * d


def _redo_one_by_one(
    V: np.ndarray,
    A: np.ndarray,
    b: np.ndarray | None,
    rho: float,
    redo: np.ndarray,
    out: np.ndarray,
) -> None:
    """Solve problems ``redo`` as :func:`qpslide.solve` does; raise if empty."""
    project = project3 if V.shape[1] == 3 else project2
    infeasible: list[int] = []
    for p in redo.tolist():
        rows = HalfSpaces(
            A if A.ndim == 2 else A[p],
            None if b is None else (b if b.ndim == 1 else b[p]),
        )
        v, offsets = V[p], rows.unit_offsets.tolist()
        scale = max(float(np.sqrt(v @ v)), max(offsets), 0.0)
        x = project(
            rows.unit_normals.tolist(),
            offsets,
            v.tolist(),
            rho * scale,
            not any(offsets),
        )
        if x is None:
            infeasible.append(p)
            if len(infeasible) == MAX_LISTED:
                break
        else:
            out[p] = x
    if infeasible:
        raise InvalidInputError(
            "offsets",
            f"problems {infeasible} are infeasible: no velocity satisfies all their "
            f"rows (at most the first {MAX_LISTED} are listed). Solve each with "
            "qpslide.solve(qpslide.HalfSpaces(normals[p], offsets[p]), v_users[p], "
            "on_infeasible='least_violation'), or lower their positive offsets",
        )


def _check_inputs(
    v_users: ArrayLike, normals: ArrayLike, offsets: ArrayLike | None
) -> tuple[np.ndarray, np.ndarray, np.ndarray | None, bool | np.ndarray]:
    """Check shapes and finiteness (rows per problem: in :func:`_unit_rows`).

    Returns:
        ``(V, A, b, hom)``: V shape (N, n); A shape (m, n) or (N, m, n); b
        ``None`` (zeros), shape (m,) or (N, m); hom a bool for the whole batch,
        or a bool array of shape (N,), True where a problem's b is 0.
    """
    V = _real_array(v_users, "v_users")
    if V.ndim != 2:
        raise InvalidInputError(
            "v_users",
            f"expected shape (N, n), got {V.shape}; for one problem use qpslide.slide",
        )
    N, n = V.shape
    if n not in (2, 3):
        raise InvalidInputError(
            "v_users",
            f"the batched enumeration works in R^2 and R^3, got n = {n}; use "
            "qpslide.solve(..., method='qp') on each problem",
        )
    A = _real_array(normals, "normals")
    if A.ndim not in (2, 3) or A.shape[-1] != n or (A.ndim == 3 and A.shape[0] != N):
        raise InvalidInputError(
            "normals", f"expected shape (m, {n}) or ({N}, m, {n}), got {A.shape}"
        )
    m = A.shape[-2]
    b = None if offsets is None else _real_array(offsets, "offsets")
    if b is not None and b.shape not in ((m,), (N, m)):
        raise InvalidInputError(
            "offsets", f"expected shape ({m},) or ({N}, {m}), got {b.shape}"
        )
    for array, name, largest in (
        (V, "v_users", 0.5 * MAX_SCALE),  # then |v| < MAX_SCALE (n <= 3)
        (b, "offsets", MAX_SCALE * MIN_NORMAL_NORM),  # then |b| / |a| < MAX_SCALE
    ):
        if array is None:
            continue
        if not np.isfinite(array).all():
            raise InvalidInputError(name, "contains NaN or inf")
        if array.size and not np.abs(array).max() < largest:
            raise InvalidInputError(
                name,
                f"values of {largest:.0e} or more: the solvers square the scale "
                f"(qpslide.sliding.MAX_SCALE = {MAX_SCALE:.0e}) and would overflow; "
                "scale the problem (other units)",
            )
    if A.ndim == 2:
        if not np.isfinite(A).all():
            raise InvalidInputError("normals", "contains NaN or inf")
        with np.errstate(over="ignore"):
            norms = np.sqrt(np.einsum("ij,ij->i", A, A))
        if not np.isfinite(norms).all():
            raise InvalidInputError("normals", "a row's norm overflows; scale it down")
        short = np.flatnonzero(norms < MIN_NORMAL_NORM)
        if short.size:
            raise InvalidInputError(
                "normals",
                f"rows {short.tolist()} have a zero normal (norm < {MIN_NORMAL_NORM});"
                " a limitation needs a direction: drop the row",
            )
    if b is None or not b.any():
        return V, A, None, True
    if b.ndim == 1:
        return V, A, b, False
    hom = ~b.any(axis=1)
    return V, A, b, (bool(hom[0]) if hom.all() or not hom.any() else hom)


def _real_array(value: ArrayLike, argument: str) -> np.ndarray:
    if np.iscomplexobj(value):
        raise InvalidInputError(argument, "complex values are not velocities")
    try:
        return np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as err:
        raise InvalidInputError(
            argument, f"not an array of real numbers ({err})"
        ) from err


def _relative_tolerance(tol_rtol: float | None) -> float:
    if tol_rtol is None:
        return FEAS_RTOL
    try:
        rho = float(tol_rtol)
    except (TypeError, ValueError) as err:
        raise InvalidInputError("tol_rtol", f"expected a number ({err})") from err
    if not math.isfinite(rho) or rho < 0.0:
        raise InvalidInputError("tol_rtol", f"expected a finite number >= 0, got {rho}")
    return rho + 0.0  # never -0.0: the margins' sign bits are read


def _dot(a: Sequence[float], b: Sequence[float]) -> float:
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def _cross(a: Sequence[float], b: Sequence[float]) -> Vec:
    return (
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    )


def _line_point(a: Vec, b: Vec, bi: float, bj: float, d: Vec, dd: float) -> Vec:
    """The point of both planes closest to the origin (enumeration's p0)."""
    if bi == 0.0 and bj == 0.0:
        return (0.0, 0.0, 0.0)
    bxd, dxa = _cross(b, d), _cross(d, a)
    return tuple((bi * bxd[c] + bj * dxa[c]) / dd for c in range(3))


def _vertex(a: Vec, b: Vec, c: Vec, oa: float, ob: float, oc: float) -> Vec | None:
    """The point of three planes (enumeration's formula), ``None`` if dependent."""
    bc = _cross(b, c)
    det = _dot(a, bc)
    if abs(det) < DEPENDENT:
        return None
    ca, ab = _cross(c, a), _cross(a, b)
    return tuple((oa * bc[k] + ob * ca[k] + oc * ab[k]) / det for k in range(3))
