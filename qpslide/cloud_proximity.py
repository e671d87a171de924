r"""Proximity of link capsules to point clouds: exact distances to occupied voxels.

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
``other_point = q``, the conventions of :mod:`qpslide.proximity`; a penetration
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

Culling. A voxel of center ``c`` is at least ``dist(c, axis) - h sqrt(3)/2 - r``
from the capsule. For each capsule the caller's :class:`CloudTracker` keeps the
voxels whose bound at a reference segment is below ``d_i + BAND`` (found through
the sorted voxel codes: one binary search per row of voxels in the capsule's
box). While the capsule stays within :data:`BAND` of the reference (displacement
``delta``, as in :mod:`qpslide.proximity`), a candidate reaches the exact
distance only if its bound less ``delta`` is below ``d_i`` and the segment does
not lie wholly beyond a face whose neighbour is occupied (its record would be
dropped, above).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from qpslide.point_cloud import PointCloud

#: [m] How far a capsule may move before its candidate voxels are searched again.
BAND = 0.03
#: Records a capsule keeps per cloud (a corner of three faces needs three).
MAX_RECORDS = 4
_DISTINCT = math.cos(math.radians(30.0))  # normals nearer than this: one row
_SLACK = 1e-9  # [m] added to the bounds' reach (rounding)

#: One record: (capsule index, cloud name, distance, 9 coordinates).
Hit = tuple[int, str, float, tuple[float, ...]]


class _Entry:
    """A capsule's candidate voxels at its reference segment (read-only arrays).

    ``idx`` (n,) voxel indices, ``bound`` (n,) their lower bounds at the
    reference [m], ``lo`` (n, 3) their lower corners [m], ``plus`` / ``minus``
    (n, 3) whether the face neighbour at ``+e_i`` / ``-e_i`` is occupied.
    """

    __slots__ = (
        "bound",
        "idx",
        "lo",
        "minus",
        "plus",
        "radius",
        "segment",
        "voxels",
    )

    def __init__(
        self, cloud: PointCloud, data: tuple[float, ...], reach: float
    ) -> None:
        x, y, z, ux, uy, uz, r = data
        self.segment, self.radius = (x, y, z, x + ux, y + uy, z + uz), r
        self.voxels = cloud._voxels  # the indices are into these
        idx = _search(cloud, data, reach)
        bound = _bounds(cloud, idx, data)
        keep = bound < reach + _SLACK
        self.idx, self.bound = idx[keep], bound[keep]
        voxels = cloud._voxels
        keys = voxels.keys[self.idx]
        self.lo = keys * cloud.resolution
        eye = np.eye(3, dtype=np.int64)
        self.plus = np.column_stack([voxels.occupied(keys + e) for e in eye])
        self.minus = np.column_stack([voxels.occupied(keys - e) for e in eye])


class CloudTracker:
    """Each capsule's reference segment and candidate voxels, per cloud.

    One per :class:`~qpslide.proximity.ProximityState` (per controller): a
    scene's clouds are only read. An entry is used only with the voxels it was
    found in (another cloud at the same index, as after a scene swap, gets a
    new search).
    """

    __slots__ = ("reach", "refs")

    def __init__(self) -> None:
        self.reach = math.nan
        #: (cloud index, capsule name) -> its :class:`_Entry`
        self.refs: dict[tuple[int, str], _Entry] = {}


def cloud_hits(
    caps: Sequence[tuple[float, ...]],
    names: Sequence[str],
    clouds: Sequence[PointCloud],
    d: float,
    tracker: CloudTracker | None = None,
) -> list[Hit]:
    """The records of every capsule against every cloud, by cloud then capsule.

    Args:
        caps: Capsules as ``(x0, y0, z0, ux, uy, uz, r)`` [m] (``u = p1 - p0``).
        names: Their unique names (the tracker keys on them).
        clouds: The scene's clouds.
        d: Detection distance ``d_i`` [m]: records with ``distance < d``.
        tracker: The caller's :class:`CloudTracker`, or ``None`` (search afresh).

    Returns:
        ``(capsule index, cloud name, distance, coordinates)``, coordinates
        ``point, other_point, normal`` as 9 floats.
    """
    if tracker is None:
        tracker = CloudTracker()
    if d != tracker.reach:
        tracker.reach, tracker.refs = d, {}
    hits: list[Hit] = []
    for c, cloud in enumerate(clouds):
        if not len(cloud):
            continue
        near = []
        for m, data in enumerate(caps):
            found = _entry(cloud, c, names[m], data, d, tracker)
            if found is not None:
                near.append((m, *found))
        if near:
            hits += _records(cloud, caps, near, d)
    return hits


def _entry(
    cloud: PointCloud,
    c: int,
    name: str,
    data: tuple[float, ...],
    d: float,
    tracker: CloudTracker,
) -> tuple[_Entry, float] | None:
    """The capsule's candidates and its displacement ``delta`` from their reference.

    ``None`` when the capsule's box is farther than ``d`` from the cloud's, or
    no voxel is a candidate. A new reference is taken when the capsule moved
    farther than :data:`BAND` (or its radius changed).
    """
    x, y, z, ux, uy, uz, r = data
    gap2 = 0.0  # squared distance between the segment's box and the cloud's
    ends = zip((x, y, z), (x + ux, y + uy, z + uz), strict=True)
    for (a, b), (lo, hi) in zip(ends, cloud._bounds[4], strict=True):
        g = max(lo - max(a, b), min(a, b) - hi, 0.0)
        gap2 += g * g
    if math.sqrt(gap2) - r >= d + _SLACK:
        return None
    key = (c, name)
    entry = tracker.refs.get(key)
    moved = math.inf
    if entry is not None and entry.radius == r and entry.voxels is cloud._voxels:
        x0, y0, z0, x1, y1, z1 = entry.segment
        moved = math.sqrt(
            max(
                (x - x0) ** 2 + (y - y0) ** 2 + (z - z0) ** 2,
                (x + ux - x1) ** 2 + (y + uy - y1) ** 2 + (z + uz - z1) ** 2,
            )
        )
    if moved > BAND:
        entry = tracker.refs[key] = _Entry(cloud, data, d + BAND)
        moved = 0.0
    if not len(entry.idx):
        return None
    return entry, moved


def _bounds(cloud: PointCloud, idx: np.ndarray, data: tuple[float, ...]) -> np.ndarray:
    """``dist(c, axis) - h sqrt(3) / 2 - r`` of voxels ``idx``, shape (len(idx),)."""
    x, y, z, ux, uy, uz, r = data
    p0, u = np.array((x, y, z)), np.array((ux, uy, uz))
    w = cloud._voxels.centers[idx] - p0
    uu = float(u @ u)
    if uu > 1e-24:
        t = np.clip(w @ u * (1.0 / uu), 0.0, 1.0)
        w -= np.multiply.outer(t, u)
    half = 0.5 * math.sqrt(3.0) * cloud.resolution
    return np.sqrt(np.einsum("ij,ij->i", w, w)) - (half + r)


def _search(cloud: PointCloud, data: tuple[float, ...], reach: float) -> np.ndarray:
    """The voxels in the capsule's box grown by ``reach + r + h sqrt(3)``.

    For each (i, j) column of keys they are one run of consecutive codes: two
    binary searches per column.
    """
    x, y, z, ux, uy, uz, r = data
    h, voxels = cloud.resolution, cloud._voxels
    grow = reach + r + math.sqrt(3.0) * h
    ends = np.array(((x, y, z), (x + ux, y + uy, z + uz)))
    first = np.floor((ends.min(axis=0) - grow) / h).astype(np.int64)
    last = np.floor((ends.max(axis=0) + grow) / h).astype(np.int64)
    first = np.maximum(first, voxels.low + 1)
    last = np.minimum(last, voxels.low + voxels.dims - 2)
    if (first > last).any() or not len(voxels.codes):
        return np.zeros(0, dtype=np.intp)
    ii, jj = np.meshgrid(
        np.arange(first[0], last[0] + 1),
        np.arange(first[1], last[1] + 1),
        indexing="ij",
    )
    columns = np.column_stack((ii.ravel(), jj.ravel()))
    low_keys = np.column_stack((columns, np.full(len(columns), first[2])))
    high_keys = np.column_stack((columns, np.full(len(columns), last[2])))
    start = np.searchsorted(voxels.codes, voxels.code(low_keys), side="left")
    stop = np.searchsorted(voxels.codes, voxels.code(high_keys), side="right")
    lengths = stop - start
    total = int(lengths.sum())
    if not total:
        return np.zeros(0, dtype=np.intp)
    # the runs [start, stop) concatenated
    shift = np.repeat(start - (np.cumsum(lengths) - lengths), lengths)
    return np.arange(total) + shift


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


def _records(
    cloud: PointCloud,
    caps: Sequence[tuple[float, ...]],
    near: list[tuple[int, _Entry, float]],
    d: float,
) -> list[Hit]:
    """Exact distances of the candidate pairs, filtered (module docstring)."""
    pairs = _gather(cloud, caps, near, d)
    if pairs is None:
        return []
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
        cloud.name,
        m[order].tolist(),
        distance[order].tolist(),
        np.hstack((point, q, normal))[order].tolist(),
    )


def _gather(
    cloud: PointCloud,
    caps: Sequence[tuple[float, ...]],
    near: list[tuple[int, _Entry, float]],
    d: float,
) -> tuple[np.ndarray, ...] | None:
    """The pairs worth an exact distance, as arrays (P pairs).

    Capsule index (P,), axis start and vector (P, 3), radius (P,), voxel lower
    and upper corners (P, 3), occupied neighbours at +e_i and -e_i (P, 3). A
    candidate is left out when its bound at the reference, less ``delta``,
    reaches ``d``, or when the whole segment lies beyond a face whose neighbour
    is occupied (its record would be hidden).
    """
    counts = [len(entry.idx) for _, entry, _ in near]
    m = np.repeat([k for k, _, _ in near], counts)
    data = np.array(caps, dtype=float)[m]  # (P, 7)
    p0, u, r = data[:, :3], data[:, 3:6], data[:, 6]
    lo = np.concatenate([entry.lo for _, entry, _ in near])
    hi = lo + cloud.resolution
    plus = np.concatenate([entry.plus for _, entry, _ in near])
    minus = np.concatenate([entry.minus for _, entry, _ in near])
    p1 = p0 + u
    beyond = ((np.minimum(p0, p1) > hi) & plus) | ((np.maximum(p0, p1) < lo) & minus)
    bound = np.concatenate([entry.bound for _, entry, _ in near]) - np.repeat(
        [delta for _, _, delta in near], counts
    )
    take = np.flatnonzero((bound < d + _SLACK) & ~beyond.any(axis=1))
    if not len(take):
        return None
    return tuple(a[take] for a in (m, p0, u, r, lo, hi, plus, minus))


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
