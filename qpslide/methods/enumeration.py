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
If no candidate is feasible the set is empty. NOTES.md's counterexample to
"pairs of violated rows only" (:math:`a_1 = (0,0,1)`, :math:`a_2 = (1,0,-1)/\sqrt2`,
:math:`v_u = (-0.5, 1, -1)`) is the reason pairs need only *one* violated row.

Candidates are sorted by distance and tested in that order, so the first feasible
one ends the search. Everything is written on Python floats with the cross
products spelled out: for the paper's sizes (m <= 12) this is faster than numpy,
whose per-call overhead dominates (``np.cross`` alone costs ~35 us).

Numerics: rows are unit normals; a candidate is feasible when every slack is
``>= -tol``. Two normals with :math:`\|\hat a_i \times \hat a_j\| <` :data:`PARALLEL`
are parallel (their "line" is one of the planes, already a candidate). Normals
that are not parallel but closer than ~1e-7 rad may lose their line candidate to
rounding; for ``b = 0`` the answer then stays feasible (the origin always is) but
may be more conservative than the projection.
"""

from __future__ import annotations

from collections.abc import Sequence
from itertools import combinations

#: Cross-product norm below which two unit normals are treated as parallel.
PARALLEL = 1e-12
#: Triple product below which three unit normals are treated as dependent.
DEPENDENT = 1e-12

Vector = tuple[float, ...]


def project3(
    rows: Sequence[Sequence[float]],
    offsets: Sequence[float],
    v: Sequence[float],
    tol: float,
    homogeneous: bool,
) -> Vector | None:
    """Project ``v`` onto ``{x : rows x >= offsets}`` in R^3.

    Args:
        rows: Unit normals, m sequences of 3 floats.
        offsets: Unit offsets, m floats.
        v: The user's velocity, 3 floats.
        tol: Feasibility tolerance on the slacks (unit of ``v``).
        homogeneous: True when every offset is 0 (the origin is a candidate).

    Returns:
        The projection as a 3-tuple, or ``None`` when no candidate is feasible
        (the set is empty).
    """
    vx, vy, vz = v
    pairs = zip(rows, offsets, strict=False)
    res = [a[0] * vx + a[1] * vy + a[2] * vz - b for a, b in pairs]
    violated = [i for i, r in enumerate(res) if r < -tol]
    if not violated:
        return (vx, vy, vz)
    cands: list[tuple[float, float, float, float]] = []
    for i in violated:
        r = res[i]
        ax, ay, az = rows[i]
        cands.append((r * r, vx - r * ax, vy - r * ay, vz - r * az))
    cands.extend(_lines3(rows, offsets, v, res, violated, homogeneous, tol))
    if homogeneous:
        cands.append((vx * vx + vy * vy + vz * vz, 0.0, 0.0, 0.0))
    else:
        cands.extend(_vertices3(rows, offsets, v, violated, tol))
    cands.sort()
    return _first_feasible3(cands, rows, offsets, tol, homogeneous)


def _first_feasible3(cands, rows, offsets, tol, homogeneous):  # type: ignore[no-untyped-def]
    """The first candidate (in the given order) whose every slack is ``>= -tol``.

    Each slack is computed as ``a . x - b`` (``a . x`` when every offset is 0,
    the same number); a row that rejected a candidate is tried first on the
    next ones, which changes the order of the tests, not their outcome.
    """
    order = list(range(len(rows)))
    if homogeneous and not any(offsets):
        planes = [tuple(a) for a in rows]
        for _, x, y, z in cands:
            for k in order:
                ax, ay, az = planes[k]
                if ax * x + ay * y + az * z < -tol:
                    if k != order[0]:
                        order.remove(k)
                        order.insert(0, k)
                    break
            else:
                return (x, y, z)
        return None
    planes = [(a[0], a[1], a[2], b) for a, b in zip(rows, offsets, strict=False)]
    for _, x, y, z in cands:
        for k in order:
            ax, ay, az, b = planes[k]
            if ax * x + ay * y + az * z - b < -tol:
                if k != order[0]:
                    order.remove(k)
                    order.insert(0, k)
                break
        else:
            return (x, y, z)
    return None


def _pairs(m: int, violated: list[int]) -> list[tuple[int, int]]:
    """Pairs ``i < j`` of which at least one row is violated."""
    flag = [False] * m
    for i in violated:
        flag[i] = True
    return [(i, j) for i, j in combinations(range(m), 2) if flag[i] or flag[j]]


def _lines3(rows, offsets, v, res, violated, homogeneous, tol):  # type: ignore[no-untyped-def]
    r"""Projections of ``v`` onto the intersection lines of pairs of planes.

    The pairs are those of :func:`_pairs` (``i < j``, one row at least violated),
    in its order. A pair is skipped when its KKT multipliers are not both >= 0:
    with :math:`c = \hat a_i^T \hat a_j` and residuals :math:`r = \hat A v -
    \hat b`, :math:`\lambda_i = -(r_i - c r_j) / (1 - c^2)`; the projection's
    support has positive multipliers, so a pair failing the sign test is never
    the answer.
    """
    vx, vy, vz = v
    out = []
    m = len(rows)
    flag = [False] * m
    for i in violated:
        flag[i] = True
    for i in range(m - 1):
        ax, ay, az = rows[i]
        ri, fi = res[i], flag[i]
        for j in range(i + 1, m):
            if not (fi or flag[j]):
                continue
            bx, by, bz = rows[j]
            c = ax * bx + ay * by + az * bz
            rj = res[j]
            if ri - c * rj > tol or rj - c * ri > tol:
                continue
            dx = ay * bz - az * by
            dy = az * bx - ax * bz
            dz = ax * by - ay * bx
            dd = dx * dx + dy * dy + dz * dz
            if dd < PARALLEL * PARALLEL:
                continue
            if homogeneous:
                px = py = pz = 0.0
            else:
                # p0 = (b_i (a_j x d) + b_j (d x a_i)) / |d|^2: on both planes
                bi, bj = offsets[i], offsets[j]
                px = (bi * (by * dz - bz * dy) + bj * (dy * az - dz * ay)) / dd
                py = (bi * (bz * dx - bx * dz) + bj * (dz * ax - dx * az)) / dd
                pz = (bi * (bx * dy - by * dx) + bj * (dx * ay - dy * ax)) / dd
            t = ((vx - px) * dx + (vy - py) * dy + (vz - pz) * dz) / dd
            x, y, z = px + t * dx, py + t * dy, pz + t * dz
            ex, ey, ez = vx - x, vy - y, vz - z
            out.append((ex * ex + ey * ey + ez * ez, x, y, z))
    return out


def _vertices3(rows, offsets, v, violated, tol):  # type: ignore[no-untyped-def]
    r"""Vertices of triples of planes with independent normals, one row violated.

    Skipped unless the multipliers :math:`\lambda = \hat A_S^{-T} (x - v)` are all
    >= 0 (same reason as for lines).
    """
    vx, vy, vz = v
    flag = set(violated)
    out = []
    for i, j, k in combinations(range(len(rows)), 3):
        if i not in flag and j not in flag and k not in flag:
            continue
        a, b, c = rows[i], rows[j], rows[k]
        bc = _cross(b, c)
        det = a[0] * bc[0] + a[1] * bc[1] + a[2] * bc[2]
        if abs(det) < DEPENDENT:
            continue
        ca, ab = _cross(c, a), _cross(a, b)
        oi, oj, ok = offsets[i], offsets[j], offsets[k]
        x = (oi * bc[0] + oj * ca[0] + ok * ab[0]) / det
        y = (oi * bc[1] + oj * ca[1] + ok * ab[1]) / det
        z = (oi * bc[2] + oj * ca[2] + ok * ab[2]) / det
        ex, ey, ez = x - vx, y - vy, z - vz
        if (
            (ex * bc[0] + ey * bc[1] + ez * bc[2]) * det < -tol * det * det
            or (ex * ca[0] + ey * ca[1] + ez * ca[2]) * det < -tol * det * det
            or (ex * ab[0] + ey * ab[1] + ez * ab[2]) * det < -tol * det * det
        ):
            continue
        out.append((ex * ex + ey * ey + ez * ez, x, y, z))
    return out


def _cross(a: Sequence[float], b: Sequence[float]) -> Vector:
    return (
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    )


def project2(
    rows: Sequence[Sequence[float]],
    offsets: Sequence[float],
    v: Sequence[float],
    tol: float,
    homogeneous: bool,
) -> Vector | None:
    r"""Project ``v`` onto ``{x : rows x >= offsets}`` in R^2 (the planar case).

    Candidates: ``v``; its projection onto each violated row's line; the origin
    (``b = 0``) or the intersection point of each pair of non-parallel lines with
    a violated row. Same proof as in R^3 with :math:`|S| \le 2`.

    Args and Returns: as :func:`project3`, with 2-vectors.
    """
    vx, vy = v
    res = [a[0] * vx + a[1] * vy - b for a, b in zip(rows, offsets, strict=False)]
    violated = [i for i, r in enumerate(res) if r < -tol]
    if not violated:
        return (vx, vy)
    cands = [
        (res[i] ** 2, vx - res[i] * rows[i][0], vy - res[i] * rows[i][1])
        for i in violated
    ]
    if homogeneous:
        cands.append((vx * vx + vy * vy, 0.0, 0.0))
    else:
        for i, j in _pairs(len(rows), violated):
            (ax, ay), (bx, by) = rows[i], rows[j]
            det = ax * by - ay * bx
            if abs(det) < PARALLEL:
                continue
            x = (offsets[i] * by - offsets[j] * ay) / det
            y = (ax * offsets[j] - bx * offsets[i]) / det
            cands.append(((vx - x) ** 2 + (vy - y) ** 2, x, y))
    cands.sort()
    for _, x, y in cands:
        for a, b in zip(rows, offsets, strict=False):
            if a[0] * x + a[1] * y - b < -tol:
                break
        else:
            return (x, y)
    return None
