"""Obstacles and protection zones of the robot's workspace.

Every shape is expressed in the world frame (the robot base frame, z up) in metres.
Shapes are immutable and validated at construction: a non-finite number, a
non-positive size, a wrong shape or a rotation that is not a proper rotation raises
:class:`qpslide.errors.InvalidInputError` (:mod:`qpslide.geometry.fields`).

- *Obstacles* (:class:`Box`, :class:`ConvexPolyhedron`, :class:`Cylinder`,
  :class:`Sphere`, :mod:`qpslide.geometry.obstacles`) are solids the robot must
  not touch, each with its coal geometry, placement and bounding sphere.
- *Zones* (:class:`HalfSpaceZone`, :class:`BoxZone`, :mod:`qpslide.geometry.zones`)
  are regions the robot must stay inside, sets of faces ``{x : n_f . x >= o_f}``.
- Motion: every obstacle and zone takes ``velocity`` [m/s] and
  ``angular_velocity`` [rad/s] (world frame, default zero), the rigid motion of
  the shape at the instant the scene describes (:mod:`qpslide.geometry.motion`).

Names: ``name=None`` (the default) lets the :class:`qpslide.scene.Scene` that holds
the shape name it ``"<prefix><i>"`` (``box0``, ``sphere1`` ...; see each class's
``prefix``), ``i`` counting the unnamed shapes of that prefix in scene order and
skipping names already taken. A given name must be a non-empty string.
"""

from qpslide.geometry.motion import Moving as _Moving
from qpslide.geometry.motion import set_motion as _set_motion
from qpslide.geometry.obstacles import (
    Box,
    ConvexPolyhedron,
    Cylinder,
    Obstacle,
    Sphere,
    frame_from_z,
)
from qpslide.geometry.zones import BoxZone, HalfSpaceZone, Zone

# _Moving and _set_motion: the names qpslide.point_cloud imports.
__all__ = [
    "Box",
    "BoxZone",
    "ConvexPolyhedron",
    "Cylinder",
    "HalfSpaceZone",
    "Obstacle",
    "Sphere",
    "Zone",
    "_Moving",
    "_set_motion",
    "frame_from_z",
]
