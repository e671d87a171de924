r"""The exact sliding velocity in closed form, by enumeration of faces (R^3 and R^2).

The sliding velocity is the Euclidean projection of the user's velocity onto the
polyhedron of allowed velocities,

.. math::  v^* = \arg\min_v \|v - v_u\|^2 \quad \text{s.t.} \quad \hat a_i^T v \ge
           \hat b_i,\ i = 1..m,

with unit normals. **Candidates** (in R^3): ``v_u``; its projection onto each plane
:math:`\hat a_i^T v = \hat b_i` of a violated row; onto the intersection line of each
pair of non-parallel planes of which at least one row is violated (direction
:math:`d = \hat a_i \times \hat a_j`); and the origin when ``b = 0``, or else each
vertex of three planes with independent normals and at least one violated row. The
answer is the feasible candidate closest to ``v_u``.

**Why it is exact.** If ``v_u`` is feasible it is the answer. Otherwise, by the KKT
conditions :math:`v^* = v_u + \sum_{i \in S} \lambda_i \hat a_i` with
:math:`\lambda_i > 0` and every row of ``S`` tight; by Carathéodory ``S`` can be
chosen linearly independent, so :math:`|S| \le 3`, and :math:`v^*` is then the
projection of ``v_u`` onto the affine set :math:`\{\hat a_i^T v = \hat b_i, i \in S\}`:
a plane, a line or a point of the list above (for ``b = 0`` the point is the
origin). ``S`` holds a violated row: were every row of ``S`` satisfied by ``v_u``,
:math:`d = v^* - v_u` would give :math:`\hat a_i^T d \le 0` on ``S`` and
:math:`\|d\|^2 = \sum \lambda_i \hat a_i^T d \le 0`, so :math:`v^* = v_u`. Hence
:math:`v^*` is a candidate; it is feasible, and no feasible point is closer to
``v_u`` than the projection, so the closest feasible candidate is :math:`v^*`.
If no candidate is feasible the set is empty. The counterexample to
"pairs of violated rows only" (:math:`a_1 = (0,0,1)`, :math:`a_2 = (1,0,-1)/\sqrt2`,
:math:`v_u = (-0.5, 1, -1)`) is the reason pairs need only *one* violated row.

**Visiting order** (:func:`project3`). No sorting is needed to find the answer: a
candidate with independent active normals ``S`` whose multipliers in
:math:`x - v_u = \sum_{i \in S} \lambda_i \hat a_i` are all :math:`\ge 0` and
whose slacks are all :math:`\ge 0` satisfies the KKT conditions of a strictly
convex problem, so it *is* the projection (the optimum is unique). The active set
is therefore chosen by the dual active-set method of Goldfarb and Idnani (D.
Goldfarb, A. Idnani, "A numerically stable dual method for solving strictly
convex quadratic programs", Math. Programming 27 (1983) 1-33), here with the
identity as Hessian: from :math:`x = v_u`, :math:`S = \emptyset`, the most
violated row enters; when its step would make an active multiplier negative that
row leaves instead; it stops when no slack is below ``-tol``. Each step costs
O(m) and random problems take at most a few (three at the origin), against the
O(m^2) to O(m^3) candidates of the search.

The candidate of the final ``S`` is then recomputed with the formulas of the
search below (same floats) and returned when it provably is that search's answer:
it is one of its candidates, every slack is ``>= -tol``, and no closer candidate
has every slack ``>= -tol``. The last point is a matter of tolerance only: a
candidate slightly infeasible may be closer than the projection; the multipliers
bound where it could be (within :math:`\sqrt{2 \Lambda\,tol}` of the answer,
:math:`\Lambda = \sum \lambda_i`), and the rows and candidates that could
define it are checked (:func:`_accept3`, :func:`_accept_origin`). Otherwise -- no
step possible (the rows are inconsistent), a degenerate active set, a refused
test, a budget of ``3 m + 10`` steps spent -- :func:`project3_exhaustive`
answers, and it alone declares the set empty (``None``). So both functions
return the same point, with one bounded exception: for ``b = 0`` the origin is
accepted without scanning the lines of all pairs when the radius where a closer,
tolerance-feasible line candidate could lie is below :data:`SCAN_RTOL` ``|v_u|``
(1e-7, the accuracy qpslide demands of a QP solver). The origin is then the
exact projection, and the search could only return a point that close to it,
feasible within ``tol`` but not exactly.

The exhaustive search sorts its candidates by distance and tests them in that
order, so the first feasible one ends it. Everything is written on Python floats
with the cross products spelled out: for the paper's sizes (m <= 12) this is
faster than numpy, whose per-call overhead dominates (``np.cross`` alone costs
~35 us).

Numerics: rows are unit normals; a candidate is feasible when every slack is
``>= -tol``. Two normals with :math:`\|\hat a_i \times \hat a_j\| <` :data:`PARALLEL`
are parallel (their "line" is one of the planes, already a candidate). Normals
that are not parallel but closer than ~1e-7 rad may lose their line candidate to
rounding; for ``b = 0`` the answer then stays feasible (the origin always is) but
may be more conservative than the projection. The acceptance tests of
:func:`project3` take the search's candidates for the projections they stand for;
with normals dependent to within ~1e-7 its lines and vertices carry larger
rounding errors, and agreement is then to that accuracy (none was lost in the
tests, with angles down to 1e-8 rad).

The package, one module a concept:

* :mod:`~qpslide.methods.enumeration.planes` - where two or three planes meet, and
  the thresholds :data:`PARALLEL` and :data:`DEPENDENT`;
* :mod:`~qpslide.methods.enumeration.dual` - :func:`project3`, the R^3 kernel
  (Goldfarb-Idnani's dual active set);
* :mod:`~qpslide.methods.enumeration.acceptance` - the tests that prove its
  candidate is the search's answer;
* :mod:`~qpslide.methods.enumeration.search` - :func:`project3_exhaustive`, the
  R^3 reference search;
* :mod:`~qpslide.methods.enumeration.planar` - :func:`project2`, the R^2 kernel.
"""

from qpslide.methods.enumeration.acceptance import SCAN_RTOL
from qpslide.methods.enumeration.dual import project3
from qpslide.methods.enumeration.planar import project2
from qpslide.methods.enumeration.planes import DEPENDENT, PARALLEL, Vector
from qpslide.methods.enumeration.search import project3_exhaustive

__all__ = [
    "DEPENDENT",
    "PARALLEL",
    "SCAN_RTOL",
    "Vector",
    "project2",
    "project3",
    "project3_exhaustive",
]
