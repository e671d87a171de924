r"""A simulated depth camera: numpy ray casting of a scene and the robot's capsules.

Camera model (pinhole, OpenCV's axes): the camera frame has ``z`` along the
optical axis (toward ``look_at``), ``x`` to the image's right and ``y`` down the
image. The field of view ``fov`` is VERTICAL: the focal length in pixels is
``f = (height / 2) / tan(fov / 2)`` on both axes (square pixels), the principal
point the image center ``((width - 1) / 2, (height - 1) / 2)``. Pixel ``(v, u)``
(row, column) looks along ``d = R ((u - c_x) / f, (v - c_y) / f, 1)`` (world
frame, ``R`` = world from camera); a surface point ``position + z d`` is at depth
``z``: **depth is the distance along the optical axis** (the camera frame's z), as
depth cameras report it, not along the ray.

What the camera sees: the scene's obstacles (:class:`~qpslide.geometry.Box`,
:class:`~qpslide.geometry.Sphere`, :class:`~qpslide.geometry.Cylinder`,
:class:`~qpslide.geometry.ConvexPolyhedron`) and, given ``robot`` and ``q``, the
robot's link capsules (qpslide's capsules, not the URDF's meshes). Zones are
virtual and point clouds are measurements: neither is drawn. Each shape is ray
cast only over the pixels of its bounding sphere's image rectangle.

Sensor noise (``noise``, a scale on the model; default 0, i.e. off): the axial
noise of a Microsoft Kinect v1 measured by Nguyen, Izadi and Lovell, "Modeling
Kinect Sensor Noise for Improved 3D Reconstruction and Tracking" (3DIMPVT 2012),

.. math::

    \sigma_z(z) = 0.0012 + 0.0019\,(z - 0.4)^2 \ \mathrm{[m]},

fitted for 0.4 - 3 m at surface angles of 10 - 60 degrees: each pixel's depth gets
``noise * sigma_z(z) * N(0, 1)`` (``noise = 1``: the Kinect). Lateral noise and
the worse noise at grazing angles are not modelled. ``dropout`` is the
probability that a pixel returns nothing (``nan``), independently per pixel (the
holes of a structured-light sensor, its missed returns). Off by default so that
a frame is a deterministic function of the scene: tests and notebooks compare it
with the primitives it shows; turn both on to see what a real sensor does
(``noise=1.0, dropout=0.01`` is a Kinect-like frame).
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
from numpy.typing import ArrayLike
from scipy.spatial import ConvexHull

from qpslide.checks import as_array, number, positive, robot_like
from qpslide.errors import InvalidInputError
from qpslide.geometry import Box, ConvexPolyhedron, Cylinder, Sphere, frame_from_z
from qpslide.scene import Scene


def kinect_sigma(depth: np.ndarray) -> np.ndarray:
    """Kinect v1 axial noise ``0.0012 + 0.0019 (z - 0.4)^2`` [m] (module doc)."""
    return 0.0012 + 0.0019 * (depth - 0.4) ** 2


def _integer(argument: str, value: object) -> int:
    if (
        isinstance(value, bool | np.bool_)
        or not isinstance(value, int | np.integer)
        or not 1 <= value <= 8192
    ):
        raise InvalidInputError(
            argument, f"expected an integer in [1, 8192] pixels, got {value!r}"
        )
    return int(value)


def _camera_rotation(position: np.ndarray, look_at: np.ndarray, up: np.ndarray):  # type: ignore[no-untyped-def]
    """World from camera: columns x (right), y (down), z (optical axis)."""
    forward = look_at - position
    norm = float(np.linalg.norm(forward))
    if norm < 1e-9:
        raise InvalidInputError("look_at", "must differ from position")
    z = forward / norm
    right = np.cross(z, up)
    across = float(np.linalg.norm(right))
    if across < 1e-6 * float(np.linalg.norm(up)) or across == 0.0:
        raise InvalidInputError(
            "up", "must not be parallel to the optical axis (look_at - position)"
        )
    x = right / across
    y = np.cross(z, x)
    return np.column_stack((x, y, z))


class DepthCamera:
    r"""A pinhole depth camera at ``position`` looking at ``look_at``.

    Args:
        position: Optical center, world, shape (3,) [m].
        look_at: A point on the optical axis, world, shape (3,) [m].
        width: Image width [pixels], integer in [1, 8192] (default 640).
        height: Image height [pixels] (default 480).
        fov: VERTICAL field of view [deg], in (0, 180) (default 60; the
            horizontal one follows from the aspect ratio: 75.2 at 640 x 480).
        up: World direction shown up the image, shape (3,) (default +z); must
            not be parallel to the optical axis.
        noise: Scale of the Kinect v1 axial noise model (module docstring),
            >= 0; 0 (default) is a noiseless camera.
        dropout: Probability in [0, 1) that a pixel returns ``nan``.
        seed: Seed of the noise and dropout generator (``None``: fresh).

    Attributes:
        position, rotation: Optical center [m] and world-from-camera rotation
            (columns: image right, image down, optical axis), read-only.
        width, height, fov, focal: Image size [pixels], vertical field of view
            [deg], focal length [pixels].
        noise, dropout: As given.

    Raises:
        InvalidInputError: A bad number, ``look_at == position``, or ``up``
            along the optical axis.

    A camera with ``noise`` or ``dropout`` draws random numbers at each
    :meth:`capture`: use it from one thread at a time (a noiseless one is only
    read).

    A camera placed inside a shape sees that shape's far wall from the inside
    (the first crossing ahead of it along each ray), not a blank image: keep
    its optical center outside every obstacle and capsule.
    """

    def __init__(
        self,
        position: ArrayLike,
        look_at: ArrayLike,
        *,
        width: int = 640,
        height: int = 480,
        fov: float = 60.0,
        up: ArrayLike = (0.0, 0.0, 1.0),
        noise: float = 0.0,
        dropout: float = 0.0,
        seed: int | None = None,
    ) -> None:
        self.position = as_array(position, "position", (3,))
        target = as_array(look_at, "look_at", (3,))
        self.width = _integer("width", width)
        self.height = _integer("height", height)
        self.fov = number("fov", fov, "deg")
        if not 0.0 < self.fov < 180.0:
            raise InvalidInputError("fov", f"must be in (0, 180) degrees, got {fov}")
        self.rotation = _camera_rotation(
            self.position, target, as_array(up, "up", (3,))
        )
        self.noise = positive("noise", noise, "", zero_ok=True)
        self.dropout = number("dropout", dropout, "")
        if not 0.0 <= self.dropout < 1.0:
            raise InvalidInputError("dropout", f"must be in [0, 1), got {dropout}")
        if seed is not None and (
            isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0
        ):
            raise InvalidInputError(
                "seed", f"expected None or a whole number >= 0, got {seed!r:.40}"
            )
        self._rng = np.random.default_rng(seed)
        self.focal = 0.5 * self.height / math.tan(math.radians(0.5 * self.fov))
        self.principal_point = (0.5 * (self.width - 1), 0.5 * (self.height - 1))
        #: x / z of each column's rays and y / z of each row's (camera frame)
        self.slopes = (
            (np.arange(self.width) - self.principal_point[0]) / self.focal,
            (np.arange(self.height) - self.principal_point[1]) / self.focal,
        )
        for array in (self.position, self.rotation, *self.slopes):
            array.flags.writeable = False

    @property
    def directions(self) -> np.ndarray:
        """Each pixel's ray, world, unit optical-axis component, (H, W, 3).

        ``R (x_u, y_v, 1)`` with ``(x_u, y_v)`` = :attr:`slopes`; built at
        each call (the camera itself works on the slopes).
        """
        xs, ys = self.slopes
        local = np.empty((self.height, self.width, 3))
        local[..., 0], local[..., 1], local[..., 2] = xs[None, :], ys[:, None], 1.0
        return local @ self.rotation.T

    def points(
        self, rows: np.ndarray, cols: np.ndarray, depth: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """World coordinates ``(x, y, z)`` of pixels at depths, each shape (n,).

        ``position + depth R (x_u, y_v, 1)``: three arrays, not an (n, 3) one
        (a 640 x 480 frame: 3 ms instead of 30 for the matrix product).
        """
        xs, ys = self.slopes
        a, b = xs[cols] * depth, ys[rows] * depth
        R, o = self.rotation, self.position
        return tuple(  # type: ignore[return-value]
            o[k] + R[k, 0] * a + R[k, 1] * b + R[k, 2] * depth for k in range(3)
        )

    def depth_sigma(self, depth: ArrayLike) -> np.ndarray:
        """Standard deviation of this camera's depth noise at ``depth`` [m].

        ``noise * kinect_sigma(depth)`` (module docstring), shape of ``depth``;
        0 for a noiseless camera. ``PointCloud.from_depth`` widens its cut of
        the robot by 3 of them.
        """
        return self.noise * kinect_sigma(np.asarray(depth, dtype=float))

    def capture(
        self, scene: Scene, robot: object | None = None, q: ArrayLike | None = None
    ) -> np.ndarray:
        """The depth image of ``scene`` (and of the robot's capsules at ``q``).

        Args:
            scene: What to look at (its obstacles; zones and clouds are not
                drawn).
            robot: A :class:`~qpslide.robot.Robot` whose capsules are drawn, or
                ``None``.
            q: Its configuration (needed with ``robot``).

        Returns:
            Depth along the optical axis [m], shape (height, width), ``nan``
            where no surface is hit (or a pixel dropped out).

        Raises:
            InvalidInputError: ``scene`` not a Scene, ``robot`` without ``q``
                (or the reverse), or a bad ``q``.
        """
        if not isinstance(scene, Scene):
            raise InvalidInputError(
                "scene", f"expected a qpslide Scene, got {type(scene).__name__}"
            )
        if (robot is None) != (q is None):
            raise InvalidInputError(
                "q" if q is None else "robot",
                "give both robot and q to draw the robot, or neither",
            )
        if robot is not None:
            robot_like("robot", robot)
        depth = np.full((self.height, self.width), np.inf)
        xs, ys = self.slopes
        for center, radius, caster in _casters(scene, robot, q):
            window = self._window(center, radius)
            if window is None:
                continue
            rows, cols = window
            hit = caster(_Rays(self.position, self.rotation, xs[cols], ys[rows]))
            np.minimum(depth[rows, cols], hit, out=depth[rows, cols])
        depth[~np.isfinite(depth)] = np.nan
        if self.noise:
            depth += (
                self.noise
                * kinect_sigma(depth)
                * self._rng.standard_normal(depth.shape)
            )
        if self.dropout:
            depth[self._rng.random(depth.shape) < self.dropout] = np.nan
        return depth

    def _window(self, center: np.ndarray, radius: float) -> tuple[slice, slice] | None:
        """Pixel rows and columns of a sphere's image rectangle, or ``None``.

        The image of a sphere in front of the camera lies in that of its
        bounding cube (perspective keeps convex sets convex); a sphere across the
        camera's plane gets the whole image, one behind it none.
        """
        local = (center - self.position) @ self.rotation
        if local[2] + radius <= 0.0:
            return None
        if local[2] - radius <= 1e-6:
            return slice(None), slice(None)
        corners = local + radius * np.array(
            [(a, b, c) for a in (-1, 1) for b in (-1, 1) for c in (-1, 1)], float
        )
        u = corners[:, 0] / corners[:, 2] * self.focal + 0.5 * (self.width - 1)
        v = corners[:, 1] / corners[:, 2] * self.focal + 0.5 * (self.height - 1)
        u0, u1 = max(math.floor(u.min()), 0), min(math.ceil(u.max()) + 1, self.width)
        v0, v1 = max(math.floor(v.min()), 0), min(math.ceil(v.max()) + 1, self.height)
        if u0 >= u1 or v0 >= v1:
            return None
        return slice(v0, v1), slice(u0, u1)

    def __repr__(self) -> str:
        return (
            f"DepthCamera(position={self.position.tolist()}, {self.width}x"
            f"{self.height}, fov={self.fov} deg vertical, noise={self.noise}, "
            f"dropout={self.dropout})"
        )


class _Rays:
    """The rays of an image window: ``origin + t R (x_u, y_v, 1)``, t = depth.

    Every quantity a caster needs is affine in ``(x_u, y_v)``: a linear map of
    the directions costs one broadcast sum per component, (h, 1) + (1, w),
    instead of a matrix product over every pixel.
    """

    __slots__ = ("origin", "rotation", "xs", "ys")

    def __init__(
        self, origin: np.ndarray, rotation: np.ndarray, xs: np.ndarray, ys: np.ndarray
    ) -> None:
        self.origin, self.rotation, self.xs, self.ys = origin, rotation, xs, ys

    def along(self, axis: np.ndarray) -> np.ndarray:
        """``axis . R (x_u, y_v, 1)`` for a world vector ``axis``, shape (h, w)."""
        a, b, c = (np.asarray(axis, dtype=float) @ self.rotation).tolist()
        return (a * self.xs + c)[None, :] + (b * self.ys)[:, None]

    def squared(self) -> np.ndarray:
        """``|R (x_u, y_v, 1)|^2 = x_u^2 + y_v^2 + 1``, shape (h, w)."""
        return (self.xs * self.xs + 1.0)[None, :] + (self.ys * self.ys)[:, None]


#: A ray caster: the window's rays -> first hit depth (h, w), inf where none.
Caster = Callable[[_Rays], np.ndarray]


def _casters(
    scene: Scene, robot: object | None, q: ArrayLike | None
) -> list[tuple[np.ndarray, float, Caster]]:
    """``(bounding center, radius, caster)`` of every shape the camera sees."""
    out = []
    for obstacle in scene.obstacles:
        center, radius = obstacle.bounding_center, obstacle.bounding_radius
        out.append((center, radius, _caster(obstacle)))
    if robot is not None:
        state = robot.kinematics(q)  # type: ignore[attr-defined]
        ends = np.asarray(state.capsule_segments_world, dtype=float)
        for (p0, p1), r in zip(ends, state.capsule_radii.tolist(), strict=True):
            center = 0.5 * (p0 + p1)
            reach = 0.5 * float(np.linalg.norm(p1 - p0)) + r
            out.append((center, reach, _capsule_caster(p0, p1, r)))
    return out


def _caster(obstacle: object) -> Caster:
    if isinstance(obstacle, Box):
        return _box_caster(obstacle.center, obstacle.rotation, 0.5 * obstacle.size)
    if isinstance(obstacle, Sphere):
        return _sphere_caster(obstacle.center, obstacle.radius)
    if isinstance(obstacle, Cylinder):
        return _cylinder_caster(
            obstacle.center,
            frame_from_z(obstacle.axis),
            obstacle.radius,
            0.5 * obstacle.height,
        )
    if isinstance(obstacle, ConvexPolyhedron):
        return _hull_caster(obstacle.vertices)
    raise InvalidInputError(
        "scene", f"the camera cannot draw a {type(obstacle).__name__} obstacle"
    )


def _first(enter: np.ndarray, leave: np.ndarray) -> np.ndarray:
    """First depth >= 0 of the intervals ``[enter, leave]``; inf where none."""
    hit = (leave >= enter) & (leave >= 0.0)
    return np.where(hit, np.where(enter >= 0.0, enter, leave), np.inf)


def _slab(origin: float, rate: np.ndarray, half: float) -> tuple[np.ndarray, ...]:
    """Interval of ``origin + t rate`` in ``[-half, half]`` (one axis).

    A rate of exactly 0 gives the limits +-inf (inside the slab for every t, or
    never); only ``origin = +-half`` exactly would give nan (a miss).
    """
    with np.errstate(divide="ignore", invalid="ignore"):
        inverse = 1.0 / rate
        first = (-half - origin) * inverse
        second = (half - origin) * inverse
    return np.minimum(first, second), np.maximum(first, second)


def _box_caster(center: np.ndarray, rotation: np.ndarray, half: np.ndarray) -> Caster:
    def cast(rays: _Rays) -> np.ndarray:
        local = rotation.T @ (rays.origin - center)
        near, far = _slab(local[0], rays.along(rotation[:, 0]), half[0])
        for k in (1, 2):
            low, high = _slab(local[k], rays.along(rotation[:, k]), half[k])
            np.maximum(near, low, out=near)
            np.minimum(far, high, out=far)
        return _first(near, far)

    return cast


def _sphere_caster(center: np.ndarray, radius: float) -> Caster:
    def cast(rays: _Rays) -> np.ndarray:
        o = rays.origin - center
        a = rays.squared()
        b = rays.along(o)
        c = float(o @ o) - radius * radius
        disc = b * b - a * c
        root = np.sqrt(np.maximum(disc, 0.0))
        enter, leave = (-b - root) / a, (-b + root) / a
        return np.where(disc >= 0.0, _first(enter, leave), np.inf)

    return cast


def _tube(
    o: np.ndarray, dx: np.ndarray, dy: np.ndarray, radius: float
) -> tuple[np.ndarray, np.ndarray]:
    """Interval inside the infinite cylinder ``x^2 + y^2 <= radius^2`` (local)."""
    a = dx * dx + dy * dy
    b = dx * o[0] + dy * o[1]
    c = o[0] ** 2 + o[1] ** 2 - radius * radius
    disc = b * b - a * c
    root = np.sqrt(np.maximum(disc, 0.0))
    with np.errstate(divide="ignore", invalid="ignore"):
        enter, leave = (-b - root) / a, (-b + root) / a
    along = a <= 1e-300  # parallel to the axis: inside for every t, or never
    if along.any():
        enter = np.where(along, -np.inf if c <= 0.0 else np.inf, enter)
        leave = np.where(along, np.inf if c <= 0.0 else -np.inf, leave)
    missed = ~along & (disc < 0.0)
    return np.where(missed, np.inf, enter), np.where(missed, -np.inf, leave)


def _cylinder_caster(
    center: np.ndarray, rotation: np.ndarray, radius: float, half: float
) -> Caster:
    def cast(rays: _Rays) -> np.ndarray:
        o = rotation.T @ (rays.origin - center)
        dx, dy = rays.along(rotation[:, 0]), rays.along(rotation[:, 1])
        enter, leave = _tube(o, dx, dy, radius)
        near, far = _slab(o[2], rays.along(rotation[:, 2]), half)
        return _first(np.maximum(enter, near), np.minimum(leave, far))

    return cast


def _capsule_caster(p0: np.ndarray, p1: np.ndarray, radius: float) -> Caster:
    axis = p1 - p0
    length = float(np.linalg.norm(axis))
    if length < 1e-12:
        return _sphere_caster(p0, radius)
    body = _cylinder_caster(
        0.5 * (p0 + p1), frame_from_z(axis / length), radius, 0.5 * length
    )
    ends = (_sphere_caster(p0, radius), _sphere_caster(p1, radius))

    def cast(rays: _Rays) -> np.ndarray:
        return np.minimum(body(rays), np.minimum(ends[0](rays), ends[1](rays)))

    return cast


def _hull_caster(vertices: np.ndarray) -> Caster:
    hull = ConvexHull(vertices)
    normals, offsets = hull.equations[:, :3], hull.equations[:, 3]  # n.x + o <= 0

    def cast(rays: _Rays) -> np.ndarray:
        enter = leave = None
        blocked = False
        for n, o in zip(normals, offsets.tolist(), strict=True):
            rate = rays.along(n)  # n . d: t rate <= room on the inside
            room = -(float(n @ rays.origin) + o)
            with np.errstate(divide="ignore", invalid="ignore"):
                t = room / rate
            low = np.where(rate < 0.0, t, -np.inf)
            high = np.where(rate > 0.0, t, np.inf)
            blocked = blocked | ((rate == 0.0) & (room < 0.0))
            enter = low if enter is None else np.maximum(enter, low)
            leave = high if leave is None else np.minimum(leave, high)
        return np.where(blocked, np.inf, _first(enter, leave))  # type: ignore[arg-type]

    return cast
