r"""The motion of what a camera sees: successive clouds split into moving objects.

A :class:`~qpslide.point_cloud.PointCloud` is one frame, one instant: it carries
no velocity, so nothing in the tick could anticipate an object coming at the
arm. :class:`MovingClouds` is fed the successive clouds of ONE camera with their
times [s] and returns the scene items: a still cloud (the background) and one
cloud per moving object with its estimated ``velocity``, named stably from frame
to frame (``"object0"``, ``"object1"`` ...) so that the proximity bounds, the
step's labels and the viewer follow them. World frame (the robot base frame,
z up), [m], [s], [m/s] throughout.

**Background.** A voxel is background when

* it was occupied in a frame given to :meth:`MovingClouds.learn` (frames of the
  workspace without the objects that will move, e.g. at start-up), or
* it has been occupied in every frame for :attr:`MovingClouds.settle` seconds
  (default 1 s) while no moving object held it (a still object that stays
  becomes background; one that moves never does).

The background voxels of the current frame, with the objects too small to
follow (below), are the still cloud, named ``"background"``, a cloud at every
frame (empty when nothing is there).

**Objects.** The current frame's other voxels are grouped into objects: voxels
sharing a face, an edge or a corner (26-connectivity) are one object. An
object of fewer than ``min_voxels`` voxels is left in the still cloud (a few
noisy voxels are an obstacle, not a tracked one). Each object is matched to the
nearest track (its last centroid moved on at its velocity to the frame's time)
within ``max_speed * (t - t_last) + 3 h``, nearest pairs first; an unmatched
object starts a new track (a new name), an unmatched track ends (its name is not
reused).

**Velocity.** The least-squares slope of the track's centroid (the mean of the
measured points in its voxels) over the frames of the last ``window`` seconds
(default 0.15 s, 5 frames at 33 Hz):

.. math::

    \hat v = \frac{\sum_k (t_k - \bar t)(c_k - \bar c)}{\sum_k (t_k - \bar t)^2}.

Its error comes from the centroid's. It is the points' mean, not the voxel
centers': those step by a voxel layer as a face crosses a voxel plane (a slope
error up to about ``h / T`` over a window ``T``: 0.13 m/s at ``h = 0.02``,
``T = 0.15`` s), the points move with the surface (measured on jaco3's box at
0.15 m/s seen by a 320 x 240 camera: 0.144-0.152 m/s). Voxels flickering at
an object's fringe move the centroid too (at least :data:`_JITTER` is
assumed). A partial view biases it: as the part of the object the camera sees
changes (an arm occluding it, the robot's cut-out, an object entering the
view), the centroid moves, and the window does not remove that.

A fit counts only when it is significant: above :data:`_SIGNIFICANT` standard
errors per axis (from its residuals, at least :data:`_JITTER` over the frames'
time spread); else the track keeps its last velocity. A speed below
``dead_band`` (default 0.03 m/s) is zero: a still scene gives no motion from
noise or quantisation. A track restarts its fit (keeping its last velocity
until the next one) when its voxel count changes by more than half in a frame
(objects merging or splitting, entering the view: the centroid jumps) or when
some of its voxels become background. The lag: a new object has no velocity
at its first frame, and a slow one until its fit is significant (jaco3's box
at 0.15 m/s: from its 4th frame, 0.09 s; at 2 m/s from its 2nd). Its cloud is
still meanwhile, and the safety distance has to cover what it moves in that
time (docs/moving.md gives the measured clearances).

**Output clouds** hold the voxel centers of their voxels (one point each,
``min_points=1``), so they are the same voxels as the input's. Their motion
center is their voxels' box center; rotation is not estimated
(``angular_velocity`` zero).

Limits: an object hidden behind another, or leaving the view, ends its track;
one entering the view is seen in part, and its centroid moves as more of it
comes in (an overestimate of its speed along the way in, never an
underestimate); two objects that touch are one object; a moving object touching
the background (a box pushed along a table learnt as background) is seen without
the voxels it shares with the background. Use one estimator per camera, from
one thread.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from qpslide.checks import number, positive
from qpslide.errors import InvalidInputError
from qpslide.point_cloud import PointCloud

#: Bits of one key in a packed voxel code (keys within +-2**20: 21 km at 2 cm).
_BITS = 21
_OFFSET = 1 << 20
#: The 13 neighbour offsets of 26-connectivity with a positive first non-zero.
_HALF = np.array(
    [
        (i, j, k)
        for i in (-1, 0, 1)
        for j in (-1, 0, 1)
        for k in (-1, 0, 1)
        if (i, j, k) > (0, 0, 0)
    ],
    dtype=np.int64,
)


#: Fewest frames of a velocity fit.
_FRAMES = 2
#: A fitted speed must exceed this many standard errors (per axis) to count:
#: the norm of 3 axes of pure noise exceeds 3.5 of them with probability ~1 %.
_SIGNIFICANT = 3.5
#: [m] Least standard error of a centroid in a fit: voxels flickering at a big
#: object's fringe move it more than the quantisation's ``h / (2 sqrt(n))``
#: (measured: a still 0.6 m table seen with noise=1, dropout=0.01, 1500 voxels,
#: moved its centroid by up to 4 mm between two frames).
_JITTER = 0.002
#: A voxel count changed by more than this fraction restarts a track's fit.
_RESIZE = 0.5
#: A voxel occupied in at least this fraction of the frames over ``settle``
#: (held by no moving object) is background.
_PRESENT = 0.5


def _pack(keys: np.ndarray) -> np.ndarray:
    """Integer voxel keys (V, 3) as one int64 code each (order-preserving in i)."""
    k = keys.astype(np.int64) + _OFFSET
    return (k[:, 0] << (2 * _BITS)) | (k[:, 1] << _BITS) | k[:, 2]


def _shift(offset: np.ndarray) -> int:
    """The code difference of a key offset (3,) (valid away from the bounds)."""
    i, j, k = (int(x) for x in offset)
    return (i << (2 * _BITS)) + (j << _BITS) + k


def _components(codes: np.ndarray) -> tuple[int, np.ndarray]:
    """26-connected components of voxels given by SORTED codes: (count, labels)."""
    count = len(codes)
    rows, cols = [], []
    for offset in _HALF:
        target = codes + _shift(offset)
        at = np.minimum(np.searchsorted(codes, target), count - 1)
        hit = np.flatnonzero(codes[at] == target)
        rows.append(hit)
        cols.append(at[hit])
    i, j = np.concatenate(rows), np.concatenate(cols)
    graph = coo_matrix((np.ones(len(i), dtype=np.int8), (i, j)), shape=(count, count))
    return connected_components(graph, directed=False)


def _point_sums(
    cloud: PointCloud, free: np.ndarray, labels: np.ndarray, count: int
) -> tuple[np.ndarray, np.ndarray]:
    """Sum (count, 3) [m] and number (count,) of the measured points of each group.

    ``free[i]`` is the index of a voxel of group ``labels[i]``. The points' mean
    moves smoothly with the object; the voxel centers' would step by a layer
    as a face crosses a voxel plane.
    """
    group = np.full(len(cloud) + 1, count, dtype=np.int64)  # count: no group
    group[free] = labels  # (and [-1], a point of no voxel: no group)
    mine = group[cloud.point_voxels()]
    size = count + 1
    sums = np.column_stack(
        [
            np.bincount(mine, np.ascontiguousarray(cloud.points[:, k]), minlength=size)[
                :count
            ]
            for k in range(3)
        ]
    )
    return sums, np.bincount(mine, minlength=size)[:count].astype(float)


@dataclass
class _Track:
    """One followed object: its name, recent centroids and velocity."""

    name: str
    times: deque[float] = field(default_factory=deque)
    centroids: deque[np.ndarray] = field(default_factory=deque)
    size: int = 0
    velocity: np.ndarray = field(default_factory=lambda: np.zeros(3))
    last: tuple[float, np.ndarray] = (0.0, np.zeros(3))  # time [s], centroid [m]

    def predicted(self, t: float) -> np.ndarray:
        """Where the centroid is at ``t``, at the track's velocity [m]."""
        return self.last[1] + self.velocity * (t - self.last[0])

    def restart(self) -> None:
        """Forget the centroids (the velocity is kept until the next fit)."""
        self.times.clear()
        self.centroids.clear()
        self.size = 0

    def add(self, t: float, centroid: np.ndarray, size: int, window: float) -> None:
        if self.size and abs(size - self.size) > _RESIZE * self.size:
            self.times.clear()  # merged, split, entering, learnt: the centroid jumps
            self.centroids.clear()
        self.size, self.last = size, (t, centroid)
        self.times.append(t)
        self.centroids.append(centroid)
        while t - self.times[0] > window + 1e-9:
            self.times.popleft()
            self.centroids.popleft()

    def slope(self, dead_band: float, h: float) -> np.ndarray:
        """The track's velocity after this frame [m/s] (module docstring).

        The least-squares slope of the centroids when it is significant (above
        :data:`_SIGNIFICANT` standard errors per axis, from the fit's residuals
        and at least the quantisation's ``h / (2 sqrt(n))``); zero when below
        ``dead_band``; else (a single frame since a restart, or a fit too noisy
        to tell) the last velocity is kept.
        """
        count = len(self.times)
        if count < 2:
            return self.velocity
        t = np.array(self.times)
        c = np.array(self.centroids)
        dt = t - t.mean()
        spread = float(dt @ dt)
        v = dt @ (c - c.mean(axis=0)) / spread
        speed = float(np.linalg.norm(v))
        if speed < dead_band:
            return np.zeros(3)
        sigma = max(0.5 * h / math.sqrt(self.size), _JITTER)
        if count > 2:
            residual = c - c.mean(axis=0) - np.outer(dt, v)
            fit = math.sqrt(float(np.sum(residual * residual)) / (3 * (count - 2)))
            sigma = max(sigma, fit)
        if speed < _SIGNIFICANT * sigma / math.sqrt(spread):
            return self.velocity
        return v


class MovingClouds:
    """Still background and moving objects from one camera's successive clouds.

    See the module docstring for the rules (background, objects, velocity and
    its error, limits).

    Args:
        window: Time span of the velocity's least-squares fit [s], > 0.
        dead_band: Speeds below it are zero [m/s], >= 0.
        max_speed: Fastest object to follow from frame to frame [m/s], > 0
            (the matching gate).
        min_voxels: Fewest voxels of a tracked object, integer >= 1.
        settle: How long a voxel stays occupied, held by no moving object,
            before it is background [s], > 0.
        prefix: The objects' names are ``prefix`` and a counter.
        background: The still cloud's name.

    Example:
        >>> tracker = MovingClouds()
        >>> items = tracker.update(cloud, t)  # doctest: +SKIP
        >>> scene = qpslide.Scene([*primitives, *items])  # doctest: +SKIP
    """

    def __init__(
        self,
        *,
        window: float = 0.15,
        dead_band: float = 0.03,
        max_speed: float = 3.0,
        min_voxels: int = 16,
        settle: float = 1.0,
        prefix: str = "object",
        background: str = "background",
    ) -> None:
        self.window = positive("window", window, "s")
        self.dead_band = positive("dead_band", dead_band, "m/s", zero_ok=True)
        self.max_speed = positive("max_speed", max_speed, "m/s")
        self.settle = positive("settle", settle, "s")
        if isinstance(min_voxels, bool) or not isinstance(min_voxels, int):
            raise InvalidInputError(
                "min_voxels", f"expected an integer >= 1, got {min_voxels!r}"
            )
        if min_voxels < 1:
            raise InvalidInputError(
                "min_voxels", f"expected an integer >= 1, got {min_voxels}"
            )
        self.min_voxels = min_voxels
        for argument, value in (("prefix", prefix), ("background", background)):
            if not (isinstance(value, str) and value):
                raise InvalidInputError(
                    argument, f"expected a non-empty string, got {value!r}"
                )
        self.prefix, self.background = prefix, background
        self.resolution: float | None = None
        self._time = -math.inf
        self._learnt = np.zeros(0, dtype=np.int64)  # sorted codes
        self._streak_codes = np.zeros(0, dtype=np.int64)  # sorted
        self._streak_since = np.zeros(0)
        self._streak_first = np.zeros(0, dtype=np.int64)
        self._streak_hits = np.zeros(0, dtype=np.int64)
        self._frame = 0
        self._tracks: list[_Track] = []
        self._count = 0

    @property
    def tracks(self) -> dict[str, np.ndarray]:
        """The followed objects' names and velocities [m/s], shape (3,) each."""
        return {t.name: t.velocity.copy() for t in self._tracks}

    def _check(self, cloud: object) -> PointCloud:
        if not isinstance(cloud, PointCloud):
            raise InvalidInputError(
                "cloud", f"expected a PointCloud, got {cloud!r:.80}"
            )
        if self.resolution is None:
            self.resolution = cloud.resolution
        elif cloud.resolution != self.resolution:
            raise InvalidInputError(
                "cloud",
                f"resolution {cloud.resolution} m, but this estimator's frames are "
                f"at {self.resolution} m: give every frame of a camera the same "
                "resolution",
            )
        return cloud

    def learn(self, cloud: PointCloud) -> None:
        """Take every occupied voxel of ``cloud`` as background (module docstring).

        Raises:
            InvalidInputError: Not a PointCloud, or another resolution.
        """
        cloud = self._check(cloud)
        self._learnt = np.union1d(self._learnt, _pack(cloud.voxel_keys))

    def update(self, cloud: PointCloud, time: float) -> tuple[PointCloud, ...]:
        """The scene items of the frame ``cloud`` taken at ``time`` [s].

        Args:
            cloud: The camera's frame (e.g. :meth:`PointCloud.from_depth`).
            time: Its time [s], later than the previous frame's.

        Returns:
            The still cloud (named :attr:`background`), then one cloud per
            followed object (its track's name, its ``velocity``), by name.

        Raises:
            InvalidInputError: Not a PointCloud, another resolution, or a time
                not after the previous frame's.
        """
        cloud = self._check(cloud)
        t = number("time", time, "s")
        if not t > self._time:
            raise InvalidInputError(
                "time", f"must be after the previous frame's ({self._time} s), got {t}"
            )
        h = cloud.resolution
        keys = cloud.voxel_keys
        codes = _pack(keys)  # the cloud's voxels are sorted by (i, j, l): so are these
        background = self._in_background(codes)
        free = np.flatnonzero(~background)
        still = [np.flatnonzero(background)]  # indices of the still voxels
        objects: list[tuple[np.ndarray, np.ndarray]] = []  # (indices, centroid)
        if len(free):
            count, labels = _components(codes[free])
            sizes = np.bincount(labels, minlength=count)
            sums, weights = _point_sums(cloud, free, labels, count)
            grouped = np.argsort(labels, kind="stable")
            bounds = np.concatenate(([0], np.cumsum(sizes)))
            for c in range(count):
                members = free[grouped[bounds[c] : bounds[c + 1]]]
                if sizes[c] < self.min_voxels:
                    still.append(members)
                else:
                    objects.append((members, sums[c] / weights[c]))
        matched = self._match(objects, t, h)
        moving_codes = []
        items = []
        for (members, _), track in zip(objects, matched, strict=True):
            track.velocity = track.slope(self.dead_band, h)
            if track.velocity.any():
                moving_codes.append(codes[members])
            items.append(
                PointCloud(
                    (keys[members] + 0.5) * h,
                    h,
                    name=track.name,
                    velocity=track.velocity,
                )
            )
        learnt = self._settle(codes, background, moving_codes, t)
        if len(learnt):  # a track that lost voxels to the background: new centroid
            for (members, _), track in zip(objects, matched, strict=True):
                if np.isin(codes[members], learnt).any():
                    track.restart()
        self._time = t
        idx = np.concatenate(still)
        base = PointCloud((keys[np.sort(idx)] + 0.5) * h, h, name=self.background)
        return (base, *sorted(items, key=lambda c: c.name))

    def _in_background(self, codes: np.ndarray) -> np.ndarray:
        """Whether each (sorted) code is a background voxel."""
        learnt = self._learnt
        if not len(learnt):
            return np.zeros(len(codes), dtype=bool)
        at = np.minimum(np.searchsorted(learnt, codes), len(learnt) - 1)
        return learnt[at] == codes

    def _match(
        self, objects: list[tuple[np.ndarray, np.ndarray]], t: float, h: float
    ) -> list[_Track]:
        """Each object's track (nearest pairs within the gate first); new or ended."""
        tracks, chosen = self._tracks, [None] * len(objects)
        pairs = []
        for o, (_, centroid) in enumerate(objects):
            for k, track in enumerate(tracks):
                gap = float(np.linalg.norm(centroid - track.predicted(t)))
                gate = self.max_speed * (t - track.last[0]) + 3.0 * h
                if gap < gate:
                    pairs.append((gap, o, k))
        taken = set()
        for _, o, k in sorted(pairs):
            if chosen[o] is None and k not in taken:
                chosen[o] = tracks[k]
                taken.add(k)
        out = []
        for o, (members, centroid) in enumerate(objects):
            track = chosen[o]
            if track is None:
                track = _Track(f"{self.prefix}{self._count}")
                self._count += 1
            track.add(t, centroid, len(members), self.window)
            out.append(track)
        self._tracks = out
        return out

    def _settle(
        self,
        codes: np.ndarray,
        background: np.ndarray,
        moving: list[np.ndarray],
        t: float,
    ) -> np.ndarray:
        """Voxels present in half the frames over :attr:`settle` s: background.

        Each candidate voxel (not background, held by no moving object) keeps
        the time it was first seen and the frames it was seen in; it is
        forgotten when seen in fewer than half the frames since (or held by a
        moving object). Returns the codes learnt now, sorted.
        """
        self._frame += 1
        candidate = ~background
        if moving:
            held = np.sort(np.concatenate(moving))
            at = np.minimum(np.searchsorted(held, codes), len(held) - 1)
            candidate &= held[at] != codes
        now = codes[candidate]
        since = np.full(len(now), t)
        first = np.full(len(now), self._frame)
        hits = np.ones(len(now), dtype=np.int64)
        old = self._streak_codes
        if len(old) and len(now):
            at = np.minimum(np.searchsorted(old, now), len(old) - 1)
            kept = old[at] == now
            since[kept] = self._streak_since[at[kept]]
            first[kept] = self._streak_first[at[kept]]
            hits[kept] += self._streak_hits[at[kept]]
        # the voxels seen before but not now keep their counts (if still present
        # in half their frames)
        if len(old):
            absent = ~np.isin(old, now)
            if moving:
                absent &= ~np.isin(old, held)
            codes_all = np.concatenate((now, old[absent]))
            since = np.concatenate((since, self._streak_since[absent]))
            first = np.concatenate((first, self._streak_first[absent]))
            hits = np.concatenate((hits, self._streak_hits[absent]))
            order = np.argsort(codes_all)
            codes_all, since, first, hits = (
                codes_all[order],
                since[order],
                first[order],
                hits[order],
            )
        else:
            codes_all = now
        frames = self._frame - first + 1
        present = hits >= _PRESENT * frames
        done = present & (t - since >= self.settle)
        learnt = codes_all[done]
        if len(learnt):
            self._learnt = np.union1d(self._learnt, learnt)
        keep = present & ~done
        self._streak_codes = codes_all[keep]
        self._streak_since, self._streak_first = since[keep], first[keep]
        self._streak_hits = hits[keep]
        return learnt
