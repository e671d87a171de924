"""The :class:`PointCloud` record: measured points as an immutable obstacle.

The cloud keeps its points, its :class:`~qpslide.point_cloud.voxels._Voxels`
and their bounding box, and builds coal's ``OcTree`` of them on first use;
:meth:`PointCloud.from_depth` makes one of the points a depth image shows
(:mod:`qpslide.point_cloud.depth_image`). See :mod:`qpslide.point_cloud` for
the obstacle's surface and its gap to the true one.
"""

from __future__ import annotations

import threading
from typing import ClassVar

import coal
import numpy as np
from numpy.typing import ArrayLike

from qpslide.checks import positive, read_only
from qpslide.errors import InvalidInputError
from qpslide.geometry import _Moving, _set_motion
from qpslide.point_cloud.depth_image import _Camera, _Robot, depth_points
from qpslide.point_cloud.voxels import _Voxels

_STILL = np.zeros(3)
_STILL.flags.writeable = False
_ARGUMENTS = ("points", "resolution", "min_points", "_voxels", "_bounds")
_MOTION = ("velocity", "angular_velocity", "_motion", "_center")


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
        put = object.__setattr__  # the record refuses assignment once built
        put(self, "points", read_only(array))
        put(self, "resolution", h)
        put(self, "min_points", count)
        put(self, "name", name)
        put(self, "_voxels", _Voxels((array[:, 0], array[:, 1], array[:, 2]), h, count))
        put(self, "_octree", None)
        put(self, "_octree_lock", threading.Lock())
        self._bound()
        self._move(velocity, angular_velocity)

    def _move(self, velocity: ArrayLike, angular_velocity: ArrayLike) -> None:
        """Check and keep the motion (as :mod:`qpslide.geometry`'s items)."""
        object.__setattr__(self, "velocity", velocity)
        object.__setattr__(self, "angular_velocity", angular_velocity)
        _set_motion(self, self.bounding_center)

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
                read_only(lower.astype(float)),
                read_only(upper.astype(float)),
                read_only(center),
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
          :data:`~qpslide.point_cloud.SELF_MARGIN` (5 mm, half the default 10
          mm safety distance) plus 3 sigma of the camera's own depth noise at
          each point's depth,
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
        xyz = depth_points(depth, camera, robot, q, max_range, self_margin)
        # Built as any cloud, checks included: filling the record from the
        # camera's columns without them saved 0.7 ms of an 11.3 ms tick that
        # gets a 205k-point frame (6.5 %, one interleaved run), under the 10 %
        # a second way of building needs.
        points = np.column_stack(xyz)
        return cls(points, resolution, min_points=min_points, name=name)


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
