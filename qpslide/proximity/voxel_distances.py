r"""Exact distances from link capsules to a point cloud's occupied voxels.

A :class:`~qpslide.point_cloud.PointCloud` is the union of its occupied voxels,
closed axis-aligned boxes ``[lo, lo + h]`` (world frame, [m]). For a capsule
(axis ``p(t) = p0 + t u``, ``t`` in [0, 1], radius ``r``) and a voxel, the distance
is ``f - r`` with

.. math::

    f^2 = \min_{t \in [0, 1]} \sum_i \max(lo_i - p_i(t),\ 0,\ p_i(t) - hi_i)^2,

a convex, piecewise quadratic function of ``t``. Its pieces end where a
coordinate of ``p(t)`` crosses a face plane (six values of ``t``, with 0 and 1:
eight breakpoints); on each piece the faces in play are fixed and the minimum is
that of one quadratic, clamped to the piece. The smallest over the seven pieces
is exact (no iteration), computed for every (capsule, voxel) pair at once in
numpy. With ``t*`` the minimiser, ``x = p(t*)`` and ``q`` the nearest box point:
``normal = (x - q) / f``, ``point = x - r normal`` (on the capsule),
``other_point = q``, the conventions of :mod:`~qpslide.proximity.record`; a penetration
with the axis outside the box (``0 < f < r``) is exact too (``f - r < 0``). When
the axis enters the box (``f = 0``) the record leaves through the face ``e``
nearest to ``x`` among those whose neighbour voxel is empty (the way out of the
union; any face of an enclosed voxel): ``distance = -(r + depth of x)``,
``normal = e``; that depth is
one axis point's, so it may be shallower than the capsule's true penetration
(the sign and the way out are right; the recovery only needs those).

Which records. The distance to the union is the smallest over its voxels, but
every voxel near a link would give a row that blocks sliding along a flat
surface (a neighbour voxel's edge leans toward the link). A voxel's record is
dropped when ``x`` lies beyond one of its faces whose neighbour voxel across
that face is occupied: that neighbour is strictly nearer, so the smallest
distance is never dropped. Of the rest, nearest first, a capsule keeps a record
when its normal makes more than 30 degrees with every one kept (a floor and a
wall: two rows), at most :data:`MAX_RECORDS` per capsule and cloud.

Which voxels are measured is decided before, by :mod:`~qpslide.proximity.clouds`.
"""

from __future__ import annotations

import math

import numpy as np

#: Records a capsule keeps per cloud (a corner of three faces needs three).
MAX_RECORDS = 4
_DISTINCT = math.cos(math.radians(30.0))  # normals nearer than this: one row

#: One record: (capsule index, cloud name, distance, 9 coordinates).
Hit = tuple[int, str, float, tuple[float, ...]]


def segment_box(
    p0: np.ndarray, u: np.ndarray, lo: np.ndarray, hi: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Exact closest points of segments and boxes (module docstring).

    Args:
        p0: Segment starts, shape (P, 3) [m].
        u: Segment vectors ``p1 - p0``, shape (P, 3) [m].
        lo: Box lower corners, shape (P, 3) [m].
        hi: Box upper corners, shape (P, 3) [m].

    Returns:
        ``(x, q)``: the segment's closest point and the box's, each (P, 3) [m].
    """
    with np.errstate(divide="ignore", invalid="ignore"):
        crossings = np.concatenate(((lo - p0) / u, (hi - p0) / u), axis=1)
    crossings = np.where(np.isfinite(crossings), crossings, 0.0)
    breaks = np.sort(
        np.concatenate(
            (np.zeros((len(p0), 1)), np.ones((len(p0), 1)), np.clip(crossings, 0, 1)),
            axis=1,
        ),
        axis=1,
    )
    a, b = breaks[:, :-1], breaks[:, 1:]  # (P, 7) pieces
    mid = 0.5 * (a + b)
    x = p0[:, None, :] + mid[:, :, None] * u[:, None, :]  # (P, 7, 3)
    below, above = x < lo[:, None, :], x > hi[:, None, :]
    face = np.where(below, lo[:, None, :], hi[:, None, :])
    active = below | above
    offset = np.where(active, p0[:, None, :] - face, 0.0)  # p_i(t) - face = o + t u
    slope = np.where(active, u[:, None, :], 0.0)
    aa = np.einsum("pkj,pkj->pk", slope, slope)
    ab = np.einsum("pkj,pkj->pk", offset, slope)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.where(aa > 0.0, -ab / aa, a)
    t = np.clip(t, a, b)
    gap = offset + t[:, :, None] * slope
    f2 = np.einsum("pkj,pkj->pk", gap, gap)
    best = np.argmin(f2, axis=1)
    t_best = t[np.arange(len(p0)), best]
    x = p0 + t_best[:, None] * u
    return x, np.clip(x, lo, hi)


def _records(name: str, pairs: tuple[np.ndarray, ...], d: float) -> list[Hit]:
    """Exact distances of the candidate pairs, filtered (module docstring).

    Args:
        name: The cloud's name.
        pairs: P (capsule, voxel) pairs as arrays: capsule index (P,), axis
            start and vector (P, 3) [m], radius (P,) [m], voxel lower and upper
            corners (P, 3) [m], occupied neighbours at ``+e_i`` and ``-e_i``
            (P, 3) (``clouds._gather``).
        d: Detection distance ``d_i`` [m]: records with ``distance < d``.
    """
    m, p0, u, r, lo, hi, plus, minus = pairs
    x, q = segment_box(p0, u, lo, hi)
    gap = x - q
    f = np.sqrt(np.einsum("ij,ij->i", gap, gap))
    # within d, and not beyond a face whose neighbour is occupied (that
    # neighbour is strictly nearer)
    hidden = (((x > hi) & plus) | ((x < lo) & minus)).any(axis=1)
    keep = np.flatnonzero((f - r < d) & ~hidden)
    if not len(keep):
        return []
    m, x, q, gap, f, r = m[keep], x[keep], q[keep], gap[keep], f[keep], r[keep]
    normal = gap / np.maximum(f, 1e-300)[:, None]
    distance = f - r
    inside = np.flatnonzero(f <= 1e-12)
    if len(inside):  # the axis enters the box: out through its nearest face
        k = keep[inside]
        e, depth = _exit(x[inside], lo[k], hi[k], plus[k], minus[k])
        normal[inside], distance[inside] = e, -(r[inside] + depth)
        q[inside] = x[inside] + depth[:, None] * e
    point = x - r[:, None] * normal
    order = np.lexsort((distance, m))
    return _diverse(
        name,
        m[order].tolist(),
        distance[order].tolist(),
        np.hstack((point, q, normal))[order].tolist(),
    )


def _exit(
    x: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
    plus: np.ndarray,
    minus: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """Outward unit normal (n, 3) and depth (n,) of the way out of each box.

    Through the nearest face to ``x`` whose neighbour voxel is empty (the way
    out of the union), or the nearest face of an enclosed voxel.
    """
    depths = np.concatenate((x - lo, hi - x), axis=1)  # faces -x, -y, -z, +x ...
    blocked = np.concatenate((minus, plus), axis=1)
    open_depths = np.where(blocked, np.inf, depths)
    enclosed = blocked.all(axis=1)
    open_depths[enclosed] = depths[enclosed]
    face = np.argmin(open_depths, axis=1)
    rows = np.arange(len(x))
    e = np.zeros((len(x), 3))
    e[rows, face % 3] = np.where(face < 3, -1.0, 1.0)
    return e, depths[rows, face]


def _diverse(
    name: str,
    capsules: list[int],
    distances: list[float],
    coordinates: list[list[float]],
) -> list[Hit]:
    """Nearest first per capsule, a record whose normal differs by > 30 degrees."""
    hits: list[Hit] = []
    kept: list[tuple[float, float, float]] = []
    current = -1
    for k, dist, coords in zip(capsules, distances, coordinates, strict=True):
        if k != current:
            current, kept = k, []
        if len(kept) >= MAX_RECORDS:
            continue
        nx, ny, nz = coords[6:]
        if any(nx * a + ny * b + nz * c > _DISTINCT for a, b, c in kept):
            continue
        kept.append((nx, ny, nz))
        hits.append((k, name, dist, tuple(coords)))
    return hits
