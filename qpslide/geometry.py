"""Obstacles and protection zones of the robot's workspace.

Every shape is expressed in the world frame (the robot base frame, z up) in metres.
Shapes are immutable and validated at construction: a non-finite number, a
non-positive size, a wrong shape or a rotation that is not a proper rotation raises
:class:`qpslide.errors.InvalidInputError`.

*Obstacles* (:class:`Box`, :class:`ConvexPolyhedron`, :class:`Cylinder`,
:class:`Sphere`) are solids the robot must not touch. Each builds once its coal
geometry (:attr:`Obstacle.geometry`), its placement in the world
(:attr:`Obstacle.placement`, a ``coal.Transform3s``; do not mutate it) and a bounding
sphere (:attr:`Obstacle.bounding_center`, :attr:`Obstacle.bounding_radius`) that the
proximity step uses to cull far obstacles cheaply.

*Zones* (:class:`HalfSpaceZone`, :class:`BoxZone`) are regions the robot must stay
inside. A zone is a set of faces ``{x : n_f . x >= o_f}`` (unit inward normal
``n_f``, offset ``o_f`` [m]); the signed distance of a point to face ``f`` is
``n_f . x - o_f``, negative outside the allowed region.

Motion: every obstacle and zone takes ``velocity`` [m/s] and ``angular_velocity``
[rad/s] (world frame, shape (3,), default zero): the rigid motion of the shape at
the instant the scene describes. It turns about its :attr:`~Obstacle.motion_center`
(an obstacle's bounding-sphere center, which is its own center for a box, a
cylinder and a sphere, and the bounding-box center of a polyhedron's points; a
half-space zone's ``point``; a box zone's ``center``), so a point ``p`` of it
moves at ``v + w x (p - c)`` (:meth:`~Obstacle.point_velocity`). A shape is a
snapshot: nothing moves it; a caller that tracks a moving object hands the
controller a new scene as it moves (``controller.step(..., scene=new_scene)``),
and the velocities let each tick anticipate the motion until the next one.

Names: ``name=None`` (the default) lets the :class:`qpslide.scene.Scene` that holds
the shape name it ``"<prefix><i>"`` (``box0``, ``sphere1`` ...; see each class's
``prefix``), ``i`` counting the unnamed shapes of that prefix in scene order and
skipping names already taken. A given name must be a non-empty string.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import coal
import numpy as np
from numpy.typing import ArrayLike

from qpslide.checks import as_array, positive
from qpslide.errors import InvalidInputError

_ROTATION_TOL = 1e-6
_FLATNESS_TOL = 1e-6  # qhull (through coal 3.0.3) segfaults near 2e-8: margin


def _frozen(array: np.ndarray) -> np.ndarray:
    array.flags.writeable = False
    return array


def _vector(argument: str, value: ArrayLike, shape: tuple[int, ...]) -> np.ndarray:
    """Return ``value`` as a read-only float array of ``shape`` with finite entries."""
    return _frozen(as_array(value, argument, shape))


def _positive(argument: str, value: object) -> float:
    """Return ``value`` as a finite float > 0 [m]."""
    return positive(argument, value, "m")


def _unit(argument: str, value: ArrayLike) -> np.ndarray:
    """Return ``value`` (shape (3,)) divided by its norm; it must not be zero."""
    vector = _vector(argument, value, (3,))
    norm = float(np.linalg.norm(vector))
    if norm < 1e-12:
        raise InvalidInputError(argument, "must be a non-zero direction vector")
    return _frozen(vector / norm)


def _rotation(argument: str, value: ArrayLike) -> np.ndarray:
    """Validate a rotation matrix (world from shape), shape (3, 3).

    Accepted when ``max|R^T R - I| <= 1e-6`` and ``det R > 0``; the nearest proper
    rotation ``U V^T`` (from the SVD ``R = U S V^T``) is stored.
    """
    if value is None:
        return _frozen(np.eye(3))
    matrix = _vector(argument, value, (3, 3))
    error = float(np.abs(matrix.T @ matrix - np.eye(3)).max())
    if error > _ROTATION_TOL or np.linalg.det(matrix) <= 0.0:
        raise InvalidInputError(
            argument,
            f"must be a proper rotation (orthonormal, det +1); max|R^T R - I| = "
            f"{error:.2e}, det = {np.linalg.det(matrix):.3f}",
        )
    u, _, vt = np.linalg.svd(matrix)
    return _frozen(u @ vt)


def _name(value: object) -> str | None:
    if value is None or (isinstance(value, str) and value):
        return value
    raise InvalidInputError(
        "name", f"must be a non-empty string or None, got {value!r}"
    )


def _check_volume(points: np.ndarray) -> None:
    """Reject (nearly) coplanar points, shape (N, 3): qhull cannot hull them safely.

    Accepted iff the extent along the thinnest principal axis exceeds 1e-6 times
    the extent along the widest.
    """
    centered = points - points.mean(axis=0)
    axes = np.linalg.svd(centered, full_matrices=False)[2]  # rows: principal axes
    projected = centered @ axes.T
    extent = projected.max(axis=0) - projected.min(axis=0)
    if not extent[2] > _FLATNESS_TOL * extent[0]:
        raise InvalidInputError(
            "vertices",
            f"the points are (nearly) coplanar: thickness {extent[2]:.3g} m for a "
            f"width of {extent[0]:.3g} m (need > {_FLATNESS_TOL:g} x); give points "
            "spanning 3-D space",
        )


def _box_fields(box: object) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Validate and store ``center``, ``size`` and ``rotation`` of a box-shaped item.

    Shared by :class:`Box` and :class:`BoxZone`: the same fields, the same checks.
    """
    center = _vector("center", box.center, (3,))  # type: ignore[attr-defined]
    size = _vector("size", box.size, (3,))  # type: ignore[attr-defined]
    if (size <= 0.0).any():
        raise InvalidInputError("size", f"side lengths must be > 0 [m], got {size}")
    rotation = _rotation("rotation", box.rotation)  # type: ignore[attr-defined]
    for key, value in (("center", center), ("size", size), ("rotation", rotation)):
        object.__setattr__(box, key, value)
    _name(box.name)  # type: ignore[attr-defined]
    return center, size, rotation


_STILL = (0.0, 0.0, 0.0)


def _set_motion(item: object, center: np.ndarray) -> None:
    """Validate ``velocity`` and ``angular_velocity`` of an item; keep its motion.

    Stores the checked read-only arrays back on the (frozen) item, and
    ``_motion``: ``None`` for a still item, else the 9 floats ``(v, w, c)``
    (``c`` the motion center) that the proximity step hands to its records.
    """
    velocity = _vector("velocity", item.velocity, (3,))  # type: ignore[attr-defined]
    spin = _vector(
        "angular_velocity",
        item.angular_velocity,  # type: ignore[attr-defined]
        (3,),
    )
    object.__setattr__(item, "velocity", velocity)
    object.__setattr__(item, "angular_velocity", spin)
    moving = bool(velocity.any() or spin.any())
    motion = (*velocity.tolist(), *spin.tolist(), *center.tolist()) if moving else None
    object.__setattr__(item, "_motion", motion)
    object.__setattr__(item, "_center", _frozen(np.array(center, dtype=float)))


class _Moving:
    """What obstacles and zones share about their motion (module docstring)."""

    velocity: np.ndarray
    angular_velocity: np.ndarray
    _motion: tuple[float, ...] | None
    _center: np.ndarray

    @property
    def motion_center(self) -> np.ndarray:
        """The point ``c`` the item turns about, world, shape (3,) [m]."""
        return self._center

    @property
    def moving(self) -> bool:
        """Whether ``velocity`` or ``angular_velocity`` is not zero."""
        return self._motion is not None

    @property
    def motion(self) -> tuple[float, ...] | None:
        """``(v, w, c)`` as 9 floats, or ``None`` when still (the tick's lane)."""
        return self._motion

    def point_velocity(self, point: ArrayLike) -> np.ndarray:
        r"""Velocity of a point moving with the item, :math:`v + \omega \times (p - c)`.

        Args:
            point: The point, world, shape (3,) [m].

        Returns:
            Its velocity, world, shape (3,) [m/s].

        Raises:
            InvalidInputError: ``point`` is not 3 finite numbers.
        """
        p = as_array(point, "point", (3,))
        return self.velocity + np.cross(self.angular_velocity, p - self._center)

    @property
    def max_point_speed(self) -> float:
        r"""Largest speed of a point of the item [m/s]: :math:`|v| + |\omega| \rho`.

        :math:`\rho` the bounding radius of an obstacle; a zone's faces are
        unbounded, so a turning zone has no such bound (``inf``).
        """
        v = float(np.linalg.norm(self.velocity))
        w = float(np.linalg.norm(self.angular_velocity))
        if w == 0.0:
            return v
        radius = getattr(self, "bounding_radius", math.inf)
        return v + w * radius


def frame_from_z(axis: np.ndarray) -> np.ndarray:
    """Rotation whose third column is the unit vector ``axis`` (shape (3,)).

    Duff et al. (2017) orthonormal basis ``[b1, b2, axis]``: right-handed (det +1),
    smooth except where ``axis_z`` changes sign. Returns shape (3, 3).
    """
    x, y, z = (float(c) for c in axis)
    s = 1.0 if z >= 0.0 else -1.0
    a = -1.0 / (s + z)
    b = x * y * a
    return np.array(
        ((1 + s * x * x * a, b, x), (s * b, s + y * y * a, y), (-s * x, -y, z))
    )


class Obstacle(_Moving):
    """Base of the solid obstacles; see the module docstring for the common API."""

    prefix: ClassVar[str] = "obstacle"
    name: str | None
    _geometry: coal.CollisionGeometry
    _placement: coal.Transform3s
    _bounding: tuple[np.ndarray, float]

    def _build(
        self,
        geometry: coal.CollisionGeometry,
        rotation: np.ndarray,
        translation: np.ndarray,
        radius: float,
    ) -> None:
        object.__setattr__(self, "_geometry", geometry)
        object.__setattr__(self, "_placement", coal.Transform3s(rotation, translation))
        object.__setattr__(self, "_bounding", (_frozen(translation.copy()), radius))
        _set_motion(self, translation)

    @property
    def geometry(self) -> coal.CollisionGeometry:
        """The coal shape, in its own frame."""
        return self._geometry

    @property
    def placement(self) -> coal.Transform3s:
        """World from shape transform (read it, never mutate it)."""
        return self._placement

    @property
    def bounding_center(self) -> np.ndarray:
        """Center of a sphere enclosing the obstacle, world, shape (3,) [m]."""
        return self._bounding[0]

    @property
    def bounding_radius(self) -> float:
        """Radius of that enclosing sphere [m]."""
        return self._bounding[1]


@dataclass(frozen=True, eq=False)
class Box(Obstacle):
    """Rectangular box.

    Attributes:
        center: Box center, world, shape (3,) [m].
        size: FULL side lengths along the box axes, shape (3,) [m], each > 0.
        rotation: World from box rotation, shape (3, 3); ``None`` = identity.
        name: Label, or ``None`` to let the scene name it (prefix ``"box"``).
        velocity: Velocity of the motion center, world, shape (3,) [m/s]
            (default zero; module docstring).
        angular_velocity: Angular velocity about the motion center, world,
            shape (3,) [rad/s] (default zero).
    """

    prefix: ClassVar[str] = "box"
    center: np.ndarray
    size: np.ndarray
    rotation: np.ndarray | None = None
    name: str | None = None
    velocity: np.ndarray = _STILL  # type: ignore[assignment]
    angular_velocity: np.ndarray = _STILL  # type: ignore[assignment]

    def __post_init__(self) -> None:
        center, size, rotation = _box_fields(self)
        radius = 0.5 * float(np.linalg.norm(size))
        self._build(coal.Box(*size.tolist()), rotation, center, radius)


@dataclass(frozen=True, eq=False)
class ConvexPolyhedron(Obstacle):
    """Convex hull of a set of points (the paper's prisms).

    The hull is computed by coal (qhull) around the points' bounding-box center
    ``c``, and placed at ``c`` with no rotation.

    Attributes:
        vertices: The points, world, shape (N, 3) [m], N >= 4, not all coplanar
            (interior points are allowed and dropped by the hull).
        name: Label, or ``None`` to let the scene name it (prefix ``"polyhedron"``).
        velocity: Velocity of the motion center, world, shape (3,) [m/s]
            (default zero; module docstring).
        angular_velocity: Angular velocity about the motion center, world,
            shape (3,) [rad/s] (default zero).
    """

    prefix: ClassVar[str] = "polyhedron"
    vertices: np.ndarray
    name: str | None = None
    velocity: np.ndarray = _STILL  # type: ignore[assignment]
    angular_velocity: np.ndarray = _STILL  # type: ignore[assignment]

    def __post_init__(self) -> None:
        try:
            count = len(self.vertices)  # type: ignore[arg-type]
        except TypeError as error:
            raise InvalidInputError("vertices", "expected an (N, 3) array") from error
        vertices = _vector("vertices", self.vertices, (count, 3))
        if count < 4:
            raise InvalidInputError("vertices", f"need >= 4 points, got {count}")
        center = 0.5 * (vertices.min(axis=0) + vertices.max(axis=0))
        local = vertices - center
        _check_volume(local)
        object.__setattr__(self, "vertices", vertices)
        _name(self.name)
        points = coal.StdVec_Vec3s()
        for point in local:
            points.append(point)
        hull = coal.ConvexBase.convexHull(points, False, None)
        radius = float(np.linalg.norm(local, axis=1).max())
        self._build(hull, np.eye(3), center, radius)


@dataclass(frozen=True, eq=False)
class Cylinder(Obstacle):
    """Solid circular cylinder.

    Attributes:
        center: Center of the cylinder (mid-height on the axis), world, shape (3,) [m].
        radius: Radius [m], > 0.
        height: Full height along the axis [m], > 0.
        axis: Axis direction, world, shape (3,); normalised on construction.
        name: Label, or ``None`` to let the scene name it (prefix ``"cylinder"``).
        velocity: Velocity of the motion center, world, shape (3,) [m/s]
            (default zero; module docstring).
        angular_velocity: Angular velocity about the motion center, world,
            shape (3,) [rad/s] (default zero).
    """

    prefix: ClassVar[str] = "cylinder"
    center: np.ndarray
    radius: float
    height: float
    axis: np.ndarray = (0.0, 0.0, 1.0)  # type: ignore[assignment]
    name: str | None = None
    velocity: np.ndarray = _STILL  # type: ignore[assignment]
    angular_velocity: np.ndarray = _STILL  # type: ignore[assignment]

    def __post_init__(self) -> None:
        center = _vector("center", self.center, (3,))
        radius = _positive("radius", self.radius)
        height = _positive("height", self.height)
        axis = _unit("axis", self.axis)
        for key, value in (
            ("center", center),
            ("radius", radius),
            ("height", height),
            ("axis", axis),
        ):
            object.__setattr__(self, key, value)
        _name(self.name)
        bounding = float(np.hypot(radius, 0.5 * height))
        self._build(coal.Cylinder(radius, height), frame_from_z(axis), center, bounding)


@dataclass(frozen=True, eq=False)
class Sphere(Obstacle):
    """Solid ball.

    Attributes:
        center: Center, world, shape (3,) [m].
        radius: Radius [m], > 0.
        name: Label, or ``None`` to let the scene name it (prefix ``"sphere"``).
        velocity: Velocity of the motion center, world, shape (3,) [m/s]
            (default zero; module docstring).
        angular_velocity: Angular velocity about the motion center, world,
            shape (3,) [rad/s] (default zero).
    """

    prefix: ClassVar[str] = "sphere"
    center: np.ndarray
    radius: float
    name: str | None = None
    velocity: np.ndarray = _STILL  # type: ignore[assignment]
    angular_velocity: np.ndarray = _STILL  # type: ignore[assignment]

    def __post_init__(self) -> None:
        center = _vector("center", self.center, (3,))
        radius = _positive("radius", self.radius)
        object.__setattr__(self, "center", center)
        object.__setattr__(self, "radius", radius)
        _name(self.name)
        self._build(coal.Sphere(radius), np.eye(3), center, radius)


class Zone(_Moving):
    """Base of the protection zones: a set of faces ``{x : n_f . x >= o_f}``."""

    prefix: ClassVar[str] = "zone"
    name: str | None
    _faces: tuple[np.ndarray, np.ndarray]
    _suffixes: ClassVar[tuple[str, ...]] = ("",)

    @property
    def normals(self) -> np.ndarray:
        """Unit inward normals ``n_f`` (to the allowed side), world, shape (F, 3)."""
        return self._faces[0]

    @property
    def offsets(self) -> np.ndarray:
        """Offsets ``o_f = n_f . x_f`` of the face planes, shape (F,) [m]."""
        return self._faces[1]

    @property
    def face_names(self) -> tuple[str, ...]:
        """Label of each face: the zone's name, plus ``[+x]`` ... for a box zone."""
        return tuple(f"{self.name}{suffix}" for suffix in self._suffixes)


@dataclass(frozen=True, eq=False)
class HalfSpaceZone(Zone):
    """The robot must stay in ``{x : n . (x - point) >= 0}`` (the side ``n`` points to).

    Attributes:
        point: A point of the boundary plane, world, shape (3,) [m].
        normal: Normal toward the allowed side, shape (3,); normalised on
            construction.
        name: Label, or ``None`` to let the scene name it (prefix ``"halfspace"``).
        velocity: Velocity of the motion center, world, shape (3,) [m/s]
            (default zero; module docstring).
        angular_velocity: Angular velocity about the motion center, world,
            shape (3,) [rad/s] (default zero).
    """

    prefix: ClassVar[str] = "halfspace"
    point: np.ndarray
    normal: np.ndarray
    name: str | None = None
    velocity: np.ndarray = _STILL  # type: ignore[assignment]
    angular_velocity: np.ndarray = _STILL  # type: ignore[assignment]

    def __post_init__(self) -> None:
        point = _vector("point", self.point, (3,))
        normal = _unit("normal", self.normal)
        object.__setattr__(self, "point", point)
        object.__setattr__(self, "normal", normal)
        _name(self.name)
        offsets = _frozen(np.array([normal @ point]))
        object.__setattr__(self, "_faces", (_frozen(normal[None, :].copy()), offsets))
        _set_motion(self, point)


@dataclass(frozen=True, eq=False)
class BoxZone(Zone):
    """The robot must stay INSIDE a box: the 6 half-spaces of its faces.

    Faces are ordered ``+x, -x, +y, -y, +z, -z`` (box axes) and labelled
    ``"<name>[+x]"`` ...; face ``+k`` has inward normal ``-R e_k`` and passes through
    ``center + (size_k / 2) R e_k``.

    Attributes:
        center: Box center, world, shape (3,) [m].
        size: FULL side lengths, shape (3,) [m], each > 0.
        rotation: World from box rotation, shape (3, 3); ``None`` = identity.
        name: Label, or ``None`` to let the scene name it (prefix ``"boxzone"``).
        velocity: Velocity of the motion center, world, shape (3,) [m/s]
            (default zero; module docstring).
        angular_velocity: Angular velocity about the motion center, world,
            shape (3,) [rad/s] (default zero).
    """

    prefix: ClassVar[str] = "boxzone"
    _suffixes: ClassVar[tuple[str, ...]] = (
        "[+x]",
        "[-x]",
        "[+y]",
        "[-y]",
        "[+z]",
        "[-z]",
    )
    center: np.ndarray
    size: np.ndarray
    rotation: np.ndarray | None = None
    name: str | None = None
    velocity: np.ndarray = _STILL  # type: ignore[assignment]
    angular_velocity: np.ndarray = _STILL  # type: ignore[assignment]

    def __post_init__(self) -> None:
        center, size, rotation = _box_fields(self)
        axes = rotation.T  # row k = R e_k
        normals = np.repeat(axes, 2, axis=0) * np.tile([-1.0, 1.0], 3)[:, None]
        offsets = normals @ center - np.repeat(0.5 * size, 2)
        object.__setattr__(self, "_faces", (_frozen(normals), _frozen(offsets)))
        _set_motion(self, center)
