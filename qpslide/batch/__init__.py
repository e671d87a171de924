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

The package, one module a concept:

* :mod:`~qpslide.batch.call` - :func:`slide_batch`, the chunks;
* :mod:`~qpslide.batch.inputs` - the input checked;
* :mod:`~qpslide.batch.candidates` - the candidates' ids, the best so far, the
  planes;
* :mod:`~qpslide.batch.signs` - the multipliers' sign tests;
* :mod:`~qpslide.batch.shared` - shared rows: the geometry computed once;
* :mod:`~qpslide.batch.per_problem` - rows per problem, as numpy columns;
* :mod:`~qpslide.batch.rebuild` - the winners rebuilt with the one-problem
  formulas;
* :mod:`~qpslide.batch.fallback` - the problems left, one by one.
"""

from qpslide.batch.call import CHUNK, slide_batch
from qpslide.batch.candidates import ACCURATE_DELTA
from qpslide.batch.inputs import MAX_LISTED

__all__ = ["ACCURATE_DELTA", "CHUNK", "MAX_LISTED", "slide_batch"]
