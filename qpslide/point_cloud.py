r"""Point clouds as obstacles: the occupied voxels of a set of measured points.

A :class:`PointCloud` turns points (world frame, the robot base frame, z up, [m])
into an obstacle the proximity step treats like the solid shapes of
:mod:`qpslide.geometry`: its records are of kind ``"obstacle"``, named after the
cloud, and become rows like any obstacle's.

**The obstacle's surface is the voxels' boxes.** Space is cut into cubes of side
``h = resolution`` aligned with the world axes at multiples of ``h``: voxel
``k = (i, j, l)`` (integers) is the closed box ``[k h, (k + 1) h]``, and it holds
the points ``p`` with ``floor(p / h) = k``. A voxel is *occupied* when it holds at
least ``min_points`` points; the obstacle is the union of the occupied voxels'
boxes, and its distance to a link capsule is the exact distance to that union
(:mod:`qpslide.cloud_proximity`). The voxels are those of coal's
``coal.makeOctree(points, h)`` (:attr:`PointCloud.geometry`, an ``OcTree``):
the tests check both give the same distances.

**The gap between the true surface and the voxels.** A measured point lies in its
voxel's box, so what the camera saw is inside the obstacle: a distance to the
cloud is never more than the distance to its points. A box reaches beyond its
point by at most its diagonal ``h sqrt(3)`` (every box point is within
``h sqrt(3) / 2`` of the voxel's center, the point too), so a distance to the
cloud is at least the distance to the points minus ``h sqrt(3)`` (35 mm at
``h = 0.02``); for a flat surface parallel to two world axes, minus at most ``h``.
The error is on the safe side only: a coarse cloud stops the arm early, never
late. (Of what the camera saw: a surface it does not see is in no cloud.)

``min_points`` (default 1) is the number of points a voxel needs to count: 2 or
more makes single noisy pixels (a depth camera's flying pixels) no obstacle.

Clouds are immutable and safe to share between threads, like the other shapes.
A cloud is one measurement at one instant, a snapshot like the other shapes:
nothing moves its voxels. Like every obstacle it takes ``velocity`` [m/s] and
``angular_velocity`` [rad/s] (world frame, default zero), the rigid motion of
what it shows at that instant, about its :attr:`~PointCloud.motion_center` (the
center of its voxels' bounding box): its records then carry that motion, and
the rows anticipate it as a primitive's (:mod:`qpslide.geometry`'s module
docstring). A camera cannot measure it in one frame;
:class:`qpslide.sensing.MovingClouds` estimates it over successive frames.
"""

from __future__ import annotations

import math
import threading
from typing import ClassVar, Protocol

import coal
import numpy as np
from numpy.typing import ArrayLike

from qpslide.checks import number, positive, robot_like
from qpslide.errors import InvalidInputError
from qpslide.geometry import _Moving, _set_motion

#: Grids of up to this many cells per point count the points with
#: ``np.bincount`` (linear in the cells); others sort (``np.unique``). Measured,
#: median ms, bincount / unique: 300k points in 1e6 cells 0.9 / 2.3, in 4e6
#: 13 / 1.6; 120k in 1e6 0.65 / 0.61; 50k in 1e6 0.9 / 0.2.
_BINCOUNT_CELLS_PER_POINT = 8
#: At most this many voxels along one axis: the codes stay far below 2**63.
_MAX_AXIS = 1 << 20
_STILL = np.zeros(3)
_STILL.flags.writeable = False
_ARGUMENTS = ("points", "resolution", "min_points", "_voxels", "_bounds")
_MOTION = ("velocity", "angular_velocity", "_motion", "_center")
#: Default margin [m] of :meth:`PointCloud.from_depth`'s removal of the robot.
SELF_MARGIN = 0.005


class _Camera(Protocol):
    """What :meth:`PointCloud.from_depth` reads of a camera (a DepthCamera)."""

    width: int
    height: int

    def points(
        self, rows: np.ndarray, cols: np.ndarray, depth: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]: ...


class _Robot(Protocol):
    def kinematics(self, q: np.ndarray) -> object: ...


def _frozen(array: np.ndarray) -> np.ndarray:
    array.flags.writeable = False
    return array


def _points(value: ArrayLike) -> np.ndarray:
    """``value`` as a float (N, 3) array of finite numbers, N >= 1."""
    if np.iscomplexobj(value):
        raise InvalidInputError("points", "expected real coordinates [m], got complex")
    if isinstance(value, np.ndarray) and value.dtype.kind in "fiu":
        array = value.astype(np.float64, copy=False)
    else:
        try:
            array = np.asarray(value, dtype=np.float64)
        except (TypeError, ValueError) as error:
            raise InvalidInputError(
                "points", f"expected an (N, 3) array of real numbers [m] ({error})"
            ) from None
    if array.size == 0 and array.ndim >= 1:  # no point (np.asarray([]) is (0,))
        array = array.reshape(0, 3)
    if array.ndim != 2 or array.shape[1] != 3:
        raise InvalidInputError("points", f"expected shape (N, 3), got {array.shape}")
    if not np.isfinite(array).all():
        raise InvalidInputError(
            "points", "every coordinate must be finite (drop the no-return pixels)"
        )
    return array


def _check_name(name: object) -> None:
    if name is not None and not (isinstance(name, str) and name):
        raise InvalidInputError(
            "name", f"must be a non-empty string or None, got {name!r}"
        )


def _count(argument: str, value: object) -> int:
    if (
        isinstance(value, bool | np.bool_)
        or not isinstance(value, int | np.integer)
        or value < 1
    ):
        raise InvalidInputError(argument, f"expected an integer >= 1, got {value!r}")
    return int(value)


class _Voxels:
    """The occupied voxels of some points, sorted by their code (see below).

    ``code = ((i - lo_i) D_j + (j - lo_j)) D_l + (l - lo_l)`` with ``lo`` the
    smallest key minus 1 and ``D`` the grid's size plus 2 along each axis: the
    face neighbours of every occupied voxel have codes too (for
    :mod:`qpslide.cloud_proximity`'s lookups).
    """

    __slots__ = ("centers", "codes", "counts", "dims", "keys", "low")

    def __init__(
        self,
        columns: tuple[np.ndarray, np.ndarray, np.ndarray],
        resolution: float,
        min_points: int,
    ) -> None:
        """Voxelise the points' coordinate columns ``(x, y, z)``, each (N,) [m].

        Columns, not an (N, 3) array: numpy's reductions and arithmetic on
        contiguous 1-D arrays are several times faster (a 640 x 480 frame:
        ~10 ms less).
        """
        if not len(columns[0]):
            self.keys = _frozen(np.zeros((0, 3), dtype=np.int64))
            self.codes = self.counts = _frozen(np.zeros(0, dtype=np.int64))
            self.low, self.dims = (
                _frozen(np.zeros(3, np.int64)),
                _frozen(np.ones(3, np.int64)),
            )
            self.centers = _frozen(np.zeros((0, 3)))
            return
        keys = [np.floor(c / resolution).astype(np.int64) for c in columns]
        low = np.array([int(k.min()) - 1 for k in keys])
        dims = np.array([int(k.max()) for k in keys]) - low + 2
        if (dims > _MAX_AXIS).any():
            raise InvalidInputError(
                "points",
                f"the points span {dims.max() * resolution:.3g} m along an axis, "
                f"more than {_MAX_AXIS} voxels of {resolution} m: crop them to the "
                "workspace (from_depth's max_range) or use a coarser resolution",
            )
        codes = keys[0] - low[0]
        for k in (1, 2):
            codes *= dims[k]
            codes += keys[k] - low[k]
        total = int(dims[0] * dims[1] * dims[2])
        if total <= _BINCOUNT_CELLS_PER_POINT * len(codes):
            per_cell = np.bincount(codes, minlength=total)
            occupied = np.flatnonzero(per_cell >= min_points)
            counts = per_cell[occupied]
        else:
            occupied, counts = np.unique(codes, return_counts=True)
            keep = counts >= min_points
            occupied, counts = occupied[keep], counts[keep]
        plane = dims[1] * dims[2]
        self.keys = _frozen(
            np.column_stack(
                (occupied // plane, (occupied // dims[2]) % dims[1], occupied % dims[2])
            )
            + low
        )
        self.centers = _frozen((self.keys + 0.5) * resolution)
        self.codes = _frozen(occupied)
        self.counts = _frozen(counts)
        self.low, self.dims = _frozen(low), _frozen(dims)

    def code(self, keys: np.ndarray) -> np.ndarray:
        """Codes of integer keys, shape (..., 3) -> (...); keys inside the grid."""
        local = keys - self.low
        return (local[..., 0] * self.dims[1] + local[..., 1]) * self.dims[2] + local[
            ..., 2
        ]

    def occupied(self, keys: np.ndarray) -> np.ndarray:
        """True where a key is an occupied voxel, shape (..., 3) -> (...).

        The keys may lie one voxel outside the occupied extent (the grid's pad).
        """
        codes = self.code(keys)
        at = np.searchsorted(self.codes, codes)
        at = np.minimum(at, len(self.codes) - 1)
        return self.codes[at] == codes


class PointCloud(_Moving):
    r"""A cloud of measured points as an obstacle: the union of its occupied voxels.

    See the module docstring for the surface (the voxels' boxes) and the gap to the
    true surface (up to ``resolution * sqrt(3)``, never on the unsafe side).

    Args:
        points: Measured points, world, shape (N, 3) [m], finite (N = 0: an
            empty cloud, an obstacle nowhere).
        resolution: Voxel side ``h`` [m], > 0 (default 0.02).
        min_points: Points a voxel needs to be occupied, integer >= 1 (default
            1; 2 or more drops isolated noisy points). A cloud with no occupied
            voxel is allowed: it is an obstacle nowhere.
        name: Label, or ``None`` to let the scene name it (prefix ``"cloud"``).
        velocity: Velocity of the motion center (the voxels' bounding-box
            center), world, shape (3,) [m/s] (default zero: still).
        angular_velocity: Angular velocity about it, world, shape (3,) [rad/s]
            (default zero).

    Attributes:
        points: The given points, read-only, shape (N, 3) [m].
        resolution: ``h`` [m].
        min_points: As given.
        name: The label (``None`` until a scene names it).
        velocity: As given, read-only, shape (3,) [m/s].
        angular_velocity: As given, read-only, shape (3,) [rad/s].

    Raises:
        InvalidInputError: ``points`` not a finite (N, 3) array, ``resolution``
            not > 0, ``min_points`` not an integer >= 1, an empty name, points
            spanning more than 2**20 voxels along an axis, or a velocity that is
            not 3 finite numbers.
    """

    prefix: ClassVar[str] = "cloud"

    def __init__(
        self,
        points: ArrayLike,
        resolution: float = 0.02,
        *,
        min_points: int = 1,
        name: str | None = None,
        velocity: ArrayLike = _STILL,
        angular_velocity: ArrayLike = _STILL,
    ) -> None:
        _check_name(name)
        array = _points(points)
        if array is points:
            array = array.copy()  # never freeze the caller's array
        h = positive("resolution", resolution, "m")
        count = _count("min_points", min_points)
        self._fill(array, (array[:, 0], array[:, 1], array[:, 2]), h, count, name)
        self._move(velocity, angular_velocity)

    def _move(self, velocity: ArrayLike, angular_velocity: ArrayLike) -> None:
        """Check and keep the motion (as :mod:`qpslide.geometry`'s items)."""
        object.__setattr__(self, "velocity", velocity)
        object.__setattr__(self, "angular_velocity", angular_velocity)
        _set_motion(self, self.bounding_center)

    def _fill(
        self,
        array: np.ndarray,
        columns: tuple[np.ndarray, np.ndarray, np.ndarray],
        h: float,
        count: int,
        name: str | None,
    ) -> None:
        """Set every field from checked values (``columns``: ``array``'s)."""
        put = object.__setattr__
        put(self, "points", _frozen(array))
        put(self, "resolution", h)
        put(self, "min_points", count)
        put(self, "name", name)
        put(self, "_voxels", _Voxels(columns, h, count))
        put(self, "_octree", None)
        put(self, "_octree_lock", threading.Lock())
        self._bound()

    def _bound(self) -> None:
        keys, h = self._voxels.keys, self.resolution
        if len(keys):
            lower = keys.min(axis=0) * h
            upper = (keys.max(axis=0) + 1) * h
        else:  # no voxel: an empty box at the origin
            lower = upper = np.zeros(3)
        center = 0.5 * (lower + upper)
        object.__setattr__(
            self,
            "_bounds",
            (
                _frozen(lower.astype(float)),
                _frozen(upper.astype(float)),
                _frozen(center),
                0.5 * float(np.linalg.norm(upper - lower)),
                tuple(zip(lower.tolist(), upper.tolist(), strict=True)),
            ),
        )

    def renamed(self, name: str) -> PointCloud:
        """The same cloud (its arrays shared, nothing recomputed) named ``name``."""
        if not (isinstance(name, str) and name):
            raise InvalidInputError("name", f"must be a non-empty string, got {name!r}")
        copy = object.__new__(PointCloud)
        for key in (*_ARGUMENTS, *_MOTION):
            object.__setattr__(copy, key, getattr(self, key))
        object.__setattr__(copy, "name", name)
        object.__setattr__(copy, "_octree", self._octree)
        object.__setattr__(copy, "_octree_lock", threading.Lock())
        return copy

    def moving_at(
        self, velocity: ArrayLike, angular_velocity: ArrayLike = _STILL
    ) -> PointCloud:
        """The same cloud (arrays shared, nothing recomputed) with this motion.

        Args:
            velocity: Of the motion center, world, shape (3,) [m/s].
            angular_velocity: About it, world, shape (3,) [rad/s].

        Raises:
            InvalidInputError: Not 3 finite numbers each.
        """
        copy = object.__new__(PointCloud)
        for key in (*_ARGUMENTS, "name"):
            object.__setattr__(copy, key, getattr(self, key))
        object.__setattr__(copy, "_octree", self._octree)
        object.__setattr__(copy, "_octree_lock", threading.Lock())
        copy._move(velocity, angular_velocity)
        return copy

    def __setattr__(self, name: str, value: object) -> None:
        raise AttributeError(f"a PointCloud is immutable (cannot set {name!r})")

    def __reduce__(self) -> tuple[object, ...]:
        """Pickle and copy as the arguments (the voxels are rebuilt from them)."""
        return (
            _rebuilt,
            (
                self.points,
                self.resolution,
                self.min_points,
                self.name,
                self.velocity,
                self.angular_velocity,
            ),
        )

    @property
    def voxel_keys(self) -> np.ndarray:
        """Integer keys ``k`` of the occupied voxels, shape (V, 3), read-only."""
        return self._voxels.keys

    @property
    def voxel_counts(self) -> np.ndarray:
        """Points in each occupied voxel, shape (V,)."""
        return self._voxels.counts

    @property
    def voxel_centers(self) -> np.ndarray:
        """Centers ``(k + 1/2) h`` of the occupied voxels, world, shape (V, 3) [m]."""
        return self._voxels.centers

    def point_voxels(self) -> np.ndarray:
        """Index into :attr:`voxel_keys` of each point's voxel, -1 if unoccupied.

        Shape (N,) (a point's voxel holds fewer than ``min_points`` points:
        -1). Computed at each call (coordinate columns, one binary search a
        point: ~5 ms for 300k points).
        """
        voxels, h = self._voxels, self.resolution
        if not len(voxels.codes):
            return np.full(len(self.points), -1, dtype=np.int64)
        code = None
        for k in range(3):
            key = np.floor(np.ascontiguousarray(self.points[:, k]) / h).astype(np.int64)
            key -= voxels.low[k]
            code = key if code is None else code * voxels.dims[k] + key
        at = np.searchsorted(voxels.codes, code)
        np.minimum(at, len(voxels.codes) - 1, out=at)
        at[voxels.codes[at] != code] = -1
        return at

    def __len__(self) -> int:
        """The number V of occupied voxels."""
        return len(self._voxels.codes)

    @property
    def lower(self) -> np.ndarray:
        """Lower corner of the occupied voxels' bounding box, shape (3,) [m]."""
        return self._bounds[0]

    @property
    def upper(self) -> np.ndarray:
        """Upper corner of the occupied voxels' bounding box, shape (3,) [m]."""
        return self._bounds[1]

    @property
    def bounding_center(self) -> np.ndarray:
        """Center of a sphere enclosing every occupied voxel, shape (3,) [m]."""
        return self._bounds[2]

    @property
    def bounding_radius(self) -> float:
        """Radius of that sphere [m]."""
        return self._bounds[3]

    @property
    def geometry(self) -> coal.OcTree:
        """The occupied voxels as coal's ``OcTree``, built on first use.

        ``coal.makeOctree`` of the voxel centers at ``resolution``: the same
        voxels (tests/test_point_cloud.py checks its distances against the
        proximity step's). Not used by the control tick; note that for
        ``coal.distance(capsule, tf, octree, tf, ...)`` coal 3.0.3 returns
        ``getNearestPoint1()`` on the OCTREE and a normal from it toward the
        capsule (the order of the objects is swapped).
        """
        octree = self._octree
        if octree is None:
            with self._octree_lock:
                octree = self._octree
                if octree is None:
                    centers = self.voxel_centers
                    octree = coal.makeOctree(centers, self.resolution)
                    object.__setattr__(self, "_octree", octree)
        return octree

    @property
    def motion_center(self) -> np.ndarray:
        """The voxels' bounding-box center ``c``, world, shape (3,) [m]."""
        return self._center

    def __repr__(self) -> str:
        return (
            f"PointCloud(name={self.name!r}, {len(self.points)} points, "
            f"{len(self)} voxels of {self.resolution} m, "
            f"min_points={self.min_points}"
            + (
                ""
                if self._motion is None
                else f", velocity={self.velocity.tolist()}, "
                f"angular_velocity={self.angular_velocity.tolist()}"
            )
            + ")"
        )

    @classmethod
    def from_depth(
        cls,
        depth: ArrayLike,
        camera: _Camera,
        robot: _Robot | None = None,
        q: ArrayLike | None = None,
        *,
        name: str | None = None,
        resolution: float = 0.02,
        max_range: float = 3.0,
        min_points: int = 2,
        self_margin: float | None = None,
    ) -> PointCloud:
        r"""The cloud a depth image shows: back-projected, cropped, voxelised.

        Pixel ``(v, u)`` (row, column) of depth ``z`` [m] is the point
        ``position + z R (x_u, y_v, 1)``, the camera's ray through the pixel
        center scaled to a unit optical-axis component
        (:meth:`~qpslide.sensing.DepthCamera.points`), so ``z`` is the depth
        along the optical axis, as depth cameras report it.

        * ``nan`` or 0 (how drivers mark "no return") give no point; so do depths
          beyond ``max_range``.
        * With ``robot`` and ``q``: a point nearer than ``radius + self_margin`` to
          the axis of one of the robot's capsules at ``q`` is the robot itself and
          is removed. The capsules enclose the links' meshes, so the margin only
          has to cover the sensor's noise and the lag between the frame and
          ``q``. It also hides any object nearer than ``self_margin`` to a link:
          keep it below the controller's safety distance where you can, so that
          such an object still reads as too near. The default (``None``) is
          :data:`SELF_MARGIN` (5 mm, half the default 10 mm safety distance)
          plus 3 sigma of the camera's own depth noise at each point's depth,
          ``3 * camera.depth_sigma(z)`` (0 for a noiseless camera or one without
          that method; 7 mm more at 1.2 m with ``noise=1``): a noisy camera's
          points of the robot scatter along the rays, and a fixed 5 mm left ~14
          voxels of the arm that the arm then avoided (measured, Kinect model at
          ~1.2 m). Near a
          noisy camera's arm, an object is thus hidden within 5 mm + 3 sigma of
          a link: that is the sensor's floor, not the controller's.
        * A voxel needs ``min_points`` points (default 2): a single noisy pixel
          makes no obstacle.

        Args:
            depth: Depth image, shape (camera.height, camera.width) [m].
            camera: The camera that took it (a
                :class:`~qpslide.sensing.DepthCamera`, or anything with
                ``width``, ``height`` and its ``points(rows, cols, depth)``).
            robot: The robot to cut out of the cloud, or ``None``.
            q: Its configuration at the frame (needed with ``robot``).
            name: The cloud's label, or ``None``.
            resolution: Voxel side [m], > 0.
            max_range: Largest depth kept [m], > 0.
            min_points: Points a voxel needs, integer >= 1.
            self_margin: Added to the capsules' radii when cutting the robot out
                [m], >= 0; ``None``: 5 mm plus 3 sigma of the camera's noise at
                each point's depth (above).

        Returns:
            The cloud (possibly with no voxel, if nothing is in range).

        Raises:
            InvalidInputError: ``depth`` not of the camera's shape, negative or
                infinite; ``robot`` without ``q`` (or the reverse); a bad number.
        """
        image = _depth(depth, camera)
        far = positive("max_range", max_range, "m")
        if self_margin is not None:
            margin = positive("self_margin", self_margin, "m", zero_ok=True)
        if (robot is None) != (q is None):
            raise InvalidInputError(
                "q" if q is None else "robot",
                "give both robot and q (the configuration at the frame) to cut the "
                "robot out of the cloud, or neither",
            )
        with np.errstate(invalid="ignore"):  # nan compares False: no return
            flat = np.flatnonzero((image > 0.0) & (image <= far))
        z = image.ravel()[flat]
        rows, cols = np.divmod(flat, image.shape[1])
        xyz = camera.points(rows, cols, z)
        if robot is not None:
            robot_like("robot", robot)
            if self_margin is None:  # 3 sigma of the camera's own noise, per point
                sigma = getattr(camera, "depth_sigma", None)
                margin = SELF_MARGIN + (3.0 * sigma(z) if sigma else 0.0)
            xyz = _without_robot(xyz, robot, q, margin)
        h = positive("resolution", resolution, "m")
        count = _count("min_points", min_points)
        _check_name(name)
        points = np.empty((len(xyz[0]), 3))
        for k in range(3):
            points[:, k] = xyz[k]
        cloud = object.__new__(cls)  # finite by construction: no check again
        cloud._fill(points, xyz, h, count, name)  # the contiguous columns
        cloud._move(_STILL, _STILL)
        return cloud


def _rebuilt(
    points: np.ndarray,
    resolution: float,
    min_points: int,
    name: str | None,
    velocity: np.ndarray = _STILL,
    angular_velocity: np.ndarray = _STILL,
) -> PointCloud:
    return PointCloud(
        points,
        resolution,
        min_points=min_points,
        name=name,
        velocity=velocity,
        angular_velocity=angular_velocity,
    )


def _depth(depth: ArrayLike, camera: _Camera) -> np.ndarray:
    """``depth`` checked: shape (H, W) of the camera, each >= 0, finite or nan."""
    if not all(hasattr(camera, a) for a in ("width", "height", "points")):
        raise InvalidInputError(
            "camera",
            f"expected the qpslide.sensing.DepthCamera that took the image, got "
            f"{type(camera).__name__}",
        )
    if np.iscomplexobj(depth):
        raise InvalidInputError("depth", "expected real depths [m], got complex")
    try:
        image = np.asarray(depth, dtype=np.float64)
    except (TypeError, ValueError) as error:
        raise InvalidInputError(
            "depth", f"expected an (H, W) array of depths [m] ({error})"
        ) from None
    shape = (int(camera.height), int(camera.width))
    if image.shape != shape:
        raise InvalidInputError(
            "depth",
            f"expected the camera's shape (height, width) = {shape}, got {image.shape}",
        )
    with np.errstate(invalid="ignore"):
        bad = np.isinf(image) | (image < 0.0)
    if bad.any():
        v, u = np.argwhere(bad)[0]
        raise InvalidInputError(
            "depth",
            f"depths must be >= 0 [m], nan or 0 for no return; pixel (row {v}, "
            f"column {u}) holds {image[v, u]}",
        )
    return image


def _without_robot(
    xyz: tuple[np.ndarray, ...],
    robot: _Robot,
    q: ArrayLike,
    margin: float | np.ndarray,
) -> tuple[np.ndarray, ...]:
    """Points ``(x, y, z)`` without those within ``r + margin`` of a capsule.

    ``margin`` [m]: one number, or one per point (shape (N,)).

    Only the points inside the capsules' common bounding box are tested
    against each capsule (one pass over all points, then few), coordinate
    arrays throughout (numpy's reductions over a short last axis are slow).
    """
    state = robot.kinematics(q)  # type: ignore[arg-type]
    ends = np.asarray(state.capsule_segments_world, dtype=float)  # (K, 2, 3)
    margins = np.broadcast_to(np.asarray(margin, dtype=float), xyz[0].shape)
    radii = np.asarray(state.capsule_radii, dtype=float)
    reach = radii + float(np.max(margins, initial=0.0))
    lower = (ends.min(axis=1) - reach[:, None]).min(axis=0).tolist()
    upper = (ends.max(axis=1) + reach[:, None]).max(axis=0).tolist()
    inside_box = (xyz[0] >= lower[0]) & (xyz[0] <= upper[0])
    for k in (1, 2):
        inside_box &= (xyz[k] >= lower[k]) & (xyz[k] <= upper[k])
    near = np.flatnonzero(inside_box)
    if not len(near):
        return xyz
    x, y, z = (c[near] for c in xyz)
    extra = margins[near]
    robot_point = np.zeros(len(near), dtype=bool)
    for (p0, p1), radius in zip(ends.tolist(), radii.tolist(), strict=True):
        rho = radius + extra
        ux, uy, uz = p1[0] - p0[0], p1[1] - p0[1], p1[2] - p0[2]
        wx, wy, wz = x - p0[0], y - p0[1], z - p0[2]
        uu = ux * ux + uy * uy + uz * uz
        if uu > 1e-24:
            t = np.clip((wx * ux + wy * uy + wz * uz) * (1.0 / uu), 0.0, 1.0)
            wx, wy, wz = wx - t * ux, wy - t * uy, wz - t * uz
        robot_point |= wx * wx + wy * wy + wz * wz < rho * rho
    keep = np.ones(len(xyz[0]), dtype=bool)
    keep[near[robot_point]] = False
    return tuple(c[keep] for c in xyz)


def voxel_gap(resolution: float) -> float:
    """The largest distance [m] from a sensed point to its voxel's far corner.

    ``resolution * sqrt(3)``: how much nearer than the points the cloud's
    obstacle may be (module docstring).
    """
    return number("resolution", resolution, "m") * math.sqrt(3.0)
