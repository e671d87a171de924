"""Proximity step: which limitations are near which link, and how near.

Input: the robot's link capsules placed in the world frame (robot base frame, z up),
a :class:`~qpslide.scene.Scene` and a detection distance ``d_i`` [m]. Output: one
:class:`Proximity` per (capsule, obstacle), (capsule, zone face) and (capsule,
capsule) pair whose signed distance is below ``d_i`` (strictly).

Conventions (all checked by the tests):

* ``distance`` is signed [m]: negative means penetration (or being outside a zone).
* ``normal`` is a unit vector from the other object toward the link: to first order
  ``d(distance) = normal . (dp - dp_other)`` for small translations ``dp`` of the
  link and ``dp_other`` of the other object.
* ``point`` lies on the link capsule's surface, ``other_point`` on the other
  object's (obstacle, zone face plane, other capsule). Separated:
  ``point - other_point = distance * normal``; penetrating, they are the deepest
  points and ``other_point - point = -distance * normal`` (the separating move).

Obstacles go through coal, after a culling that drops only the pairs that cannot
be nearer than ``d_i``; zones and capsule pairs are computed in closed form; point
clouds as exact distances to their occupied voxels. A scene, and what is derived
from it once, is only read (any number of callers and threads may share it); what
the queries write belongs to the caller: the one-shot queries make their own at
every call, :func:`segment_proximities` (the control tick's path) takes the
caller's :class:`ProximityState`, which one thread at a time may use (a second one
at the same time gets :class:`~qpslide.errors.ConcurrentUseError`).

The package, one module a concept:

* :mod:`~qpslide.proximity.record` - :class:`Proximity`, the record (its
  conventions), :class:`ProximityError`, :func:`rigid_velocity`;
* :mod:`~qpslide.proximity.capsules` - one call's capsules as Python floats;
* :mod:`~qpslide.proximity.scene_cache` - what is derived from a scene once,
  shared by every caller;
* :mod:`~qpslide.proximity.culling` - :func:`lower_bounds`, :func:`cull`, the
  temporal culling carried from tick to tick, :func:`sphere_gap`;
* :mod:`~qpslide.proximity.state` - :class:`ProximityState`, what one caller
  keeps between calls, and how it follows a new scene (:func:`displacement`,
  :func:`same_shape`);
* :mod:`~qpslide.proximity.obstacles` - obstacles through coal
  (:func:`obstacle_proximities`);
* :mod:`~qpslide.proximity.zones` - zone faces in closed form
  (:func:`zone_proximities`);
* :mod:`~qpslide.proximity.self_pairs` - capsule pairs in closed form
  (:func:`segment_parameters`, :func:`self_proximities`,
  :func:`self_pair_indices`);
* :mod:`~qpslide.proximity.clouds` - point clouds: the candidate voxels each
  capsule is measured to (:class:`CloudTracker`, :func:`cloud_hits`);
* :mod:`~qpslide.proximity.voxel_distances` - exact capsule-voxel distances and
  which of them become records;
* :mod:`~qpslide.proximity.tick` - the entries: :func:`proximities` and the
  control tick's :func:`segment_proximities`.
"""

from qpslide.proximity.clouds import CloudTracker, cloud_hits
from qpslide.proximity.culling import BAND, cull, lower_bounds, sphere_gap
from qpslide.proximity.obstacles import obstacle_proximities
from qpslide.proximity.record import Kind, Proximity, ProximityError, rigid_velocity
from qpslide.proximity.self_pairs import (
    segment_parameters,
    self_pair_indices,
    self_proximities,
)
from qpslide.proximity.state import ProximityState, displacement, same_shape
from qpslide.proximity.tick import proximities, segment_proximities
from qpslide.proximity.zones import zone_proximities

__all__ = [
    "BAND",
    "CloudTracker",
    "Kind",
    "Proximity",
    "ProximityError",
    "ProximityState",
    "cloud_hits",
    "cull",
    "displacement",
    "lower_bounds",
    "obstacle_proximities",
    "proximities",
    "rigid_velocity",
    "same_shape",
    "segment_parameters",
    "segment_proximities",
    "self_pair_indices",
    "self_proximities",
    "sphere_gap",
    "zone_proximities",
]
