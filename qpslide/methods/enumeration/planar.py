r"""The R^2 kernel, :func:`project2`: the planar case, by enumeration."""

from __future__ import annotations

from collections.abc import Sequence
from itertools import combinations

from qpslide.methods.enumeration.planes import PARALLEL, Vector


def _pairs(m: int, violated: list[int]) -> list[tuple[int, int]]:
    """Pairs ``i < j`` of which at least one row is violated."""
    flag = [False] * m
    for i in violated:
        flag[i] = True
    return [(i, j) for i, j in combinations(range(m), 2) if flag[i] or flag[j]]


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
        (res[i] * res[i], vx - res[i] * rows[i][0], vy - res[i] * rows[i][1])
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
            cands.append(((vx - x) * (vx - x) + (vy - y) * (vy - y), x, y))
    cands.sort()
    for _, x, y in cands:
        for a, b in zip(rows, offsets, strict=False):
            if a[0] * x + a[1] * y - b < -tol:
                break
        else:
            return (x, y)
    return None
