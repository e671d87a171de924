r"""The R^3 reference: every candidate, sorted, the first feasible one.

:func:`project3_exhaustive` lists the candidates of the package's proof (``v``,
its projections onto each violated plane, onto the line of each pair with a
violated row, and the origin for ``b = 0`` or each vertex of three planes with
a violated row), sorts them by distance to ``v`` and returns the first whose
every slack is ``>= -tol``. It alone declares the set empty (``None``).
"""

from __future__ import annotations

from collections.abc import Sequence
from itertools import combinations

from qpslide.methods.enumeration.planes import (
    DEPENDENT,
    PARALLEL,
    Vector,
    cross,
    line_point,
)


def project3_exhaustive(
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


def _lines3(rows, offsets, v, res, violated, homogeneous, tol):  # type: ignore[no-untyped-def]
    r"""Projections of ``v`` onto the intersection lines of pairs of planes.

    The pairs ``i < j`` of which one row at least is violated, in that order.
    A pair is skipped when its KKT multipliers are not both >= 0: with
    :math:`c = \hat a_i^T \hat a_j` and residuals :math:`r = \hat A v - \hat b`,
    :math:`\lambda_i = -(r_i - c r_j) / (1 - c^2)`; the projection's support has
    positive multipliers, so a pair failing the sign test is never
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
            else:  # p0, on both planes
                d = (dx, dy, dz)
                px, py, pz = line_point(rows[i], rows[j], offsets[i], offsets[j], d, dd)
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
        bc = cross(b, c)
        det = a[0] * bc[0] + a[1] * bc[1] + a[2] * bc[2]
        if abs(det) < DEPENDENT:
            continue
        ca, ab = cross(c, a), cross(a, b)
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
