"""Point clouds: which voxels each capsule is measured to, kept from tick to tick.

Point clouds (:attr:`Scene.clouds <qpslide.scene.Scene.clouds>`) are not sent to
coal: their records, of kind ``"obstacle"`` and placed after the obstacles', are
exact distances to the occupied voxels (:mod:`~qpslide.proximity.voxel_distances`)
of the candidate voxels found here.

Culling. A voxel of center ``c`` is at least ``dist(c, axis) - h sqrt(3)/2 - r``
from the capsule. For each capsule the caller's :class:`CloudTracker` keeps the
voxels whose bound at a reference segment is below ``d_i + BAND`` (found through
the sorted voxel codes: one binary search per row of voxels in the capsule's
box). While the capsule stays within :data:`BAND` of the reference (displacement
``delta``, as in :mod:`~qpslide.proximity.culling`), a candidate reaches the exact
distance only if its bound less ``delta`` is below ``d_i`` and the segment does
not lie wholly beyond a face whose neighbour is occupied (its record would be
dropped: :mod:`~qpslide.proximity.voxel_distances`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from qpslide.point_cloud import PointCloud
from qpslide.proximity.capsules import _Capsules
from qpslide.proximity.record import Proximity
from qpslide.proximity.voxel_distances import Hit, _records
from qpslide.scene import Scene

#: [m] How far a capsule may move before its candidate voxels are searched again.
BAND = 0.03
_SLACK = 1e-9  # [m] added to the bounds' reach (rounding)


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

    One per :class:`~qpslide.proximity.state.ProximityState` (per controller): a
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
        pairs = _gather(cloud, caps, near, d) if near else None
        if pairs is not None:
            hits += _records(cloud.name, pairs, d)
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


def _clouds(
    caps: _Capsules, scene: Scene, d: float, tracker: CloudTracker | None = None
) -> list[Proximity]:
    """Records of kind ``"obstacle"`` of the scene's point clouds.

    A moving cloud's records carry its motion (``(v, w, c)``), as a moving
    primitive's do.
    """
    if not scene.clouds or not caps.names:
        return []
    names = caps.names
    motions = {cloud.name: cloud.motion for cloud in scene.clouds}
    return [
        Proximity._of(
            names[m], cloud, "obstacle", distance, coordinates, motions[cloud]
        )
        for m, cloud, distance, coordinates in cloud_hits(
            caps.data, names, scene.clouds, d, tracker
        )
    ]
