"""The solid obstacles of the robot's workspace: boxes, polyhedra, cylinders, spheres.

*Obstacles* (:class:`Box`, :class:`ConvexPolyhedron`, :class:`Cylinder`,
:class:`Sphere`) are solids the robot must not touch, expressed in the world frame
(the robot base frame, z up) in metres, immutable and checked at construction
(:mod:`qpslide.geometry.fields`). Each builds once its coal geometry
(:attr:`Obstacle.geometry`), its placement in the world
(:attr:`Obstacle.placement`, a ``coal.Transform3s``; do not mutate it) and a
bounding sphere (:attr:`Obstacle.bounding_center`, :attr:`Obstacle.bounding_radius`)
that the proximity step uses to cull far obstacles cheaply. Each takes a velocity
and an angular velocity (:mod:`qpslide.geometry.motion`) and a name
(:mod:`qpslide.geometry`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import coal
import numpy as np

from qpslide.errors import InvalidInputError
from qpslide.geometry.fields import (
    box_fields,
    finite,
    positive_length,
    read_only,
    shape_name,
    unit,
)
from qpslide.geometry.motion import STILL, Moving, set_motion

_FLATNESS_TOL = 1e-6  # qhull (through coal 3.0.3) segfaults near 2e-8: margin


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


class Obstacle(Moving):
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
        object.__setattr__(self, "_bounding", (read_only(translation.copy()), radius))
        set_motion(self, translation)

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
    velocity: np.ndarray = STILL  # type: ignore[assignment]
    angular_velocity: np.ndarray = STILL  # type: ignore[assignment]

    def __post_init__(self) -> None:
        center, size, rotation = box_fields(self)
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
    velocity: np.ndarray = STILL  # type: ignore[assignment]
    angular_velocity: np.ndarray = STILL  # type: ignore[assignment]

    def __post_init__(self) -> None:
        try:
            count = len(self.vertices)  # type: ignore[arg-type]
        except TypeError as error:
            raise InvalidInputError("vertices", "expected an (N, 3) array") from error
        vertices = finite("vertices", self.vertices, (count, 3))
        if count < 4:
            raise InvalidInputError("vertices", f"need >= 4 points, got {count}")
        center = 0.5 * (vertices.min(axis=0) + vertices.max(axis=0))
        local = vertices - center
        _check_volume(local)
        object.__setattr__(self, "vertices", vertices)
        shape_name(self.name)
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
    velocity: np.ndarray = STILL  # type: ignore[assignment]
    angular_velocity: np.ndarray = STILL  # type: ignore[assignment]

    def __post_init__(self) -> None:
        center = finite("center", self.center, (3,))
        radius = positive_length("radius", self.radius)
        height = positive_length("height", self.height)
        axis = unit("axis", self.axis)
        for key, value in (
            ("center", center),
            ("radius", radius),
            ("height", height),
            ("axis", axis),
        ):
            object.__setattr__(self, key, value)
        shape_name(self.name)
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
    velocity: np.ndarray = STILL  # type: ignore[assignment]
    angular_velocity: np.ndarray = STILL  # type: ignore[assignment]

    def __post_init__(self) -> None:
        center = finite("center", self.center, (3,))
        radius = positive_length("radius", self.radius)
        object.__setattr__(self, "center", center)
        object.__setattr__(self, "radius", radius)
        shape_name(self.name)
        self._build(coal.Sphere(radius), np.eye(3), center, radius)


__all__ = ["Box", "ConvexPolyhedron", "Cylinder", "Obstacle", "Sphere", "frame_from_z"]
