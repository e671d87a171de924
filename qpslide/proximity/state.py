"""The control tick's proximity state: what one caller keeps between calls.

A :class:`ProximityState` holds the coal objects the queries write and the
temporal culling's references and bounds
(:class:`~qpslide.proximity.culling._Tracker`), for one caller at a time; the
scene and its :class:`~qpslide.proximity.scene_cache._SceneCache` are only read.

Across scenes (:meth:`ProximityState.follow`, a tracker's new scene each tick):
obstacles are matched by name. One moved rigidly by at most ``s``
(:func:`displacement`) keeps its bounds, each lowered by ``s``, and the state's
drift (the obstacles nobody kept a bound of may have come nearer) grows by the
largest ``s``: a capsule takes a new reference once ``delta`` plus the drift
since its reference exceeds :data:`~qpslide.proximity.culling.BAND`. A renamed
or removed obstacle is dropped; a new name or a changed shape (a new point
cloud, :func:`same_shape`) makes every capsule take a new reference
(``tests/test_moving.py`` checks the records against fresh ones over 300
scenes).
"""

from __future__ import annotations

import math
import threading
from typing import TYPE_CHECKING

import coal
import numpy as np

from qpslide.geometry import Box, ConvexPolyhedron, Cylinder, Obstacle, Sphere
from qpslide.proximity.clouds import CloudTracker
from qpslide.proximity.culling import _SLACK, _Tracker
from qpslide.proximity.scene_cache import _cache, _distance
from qpslide.scene import Scene

if TYPE_CHECKING:
    from qpslide.proximity.obstacles import _Link


class ProximityState:
    """What the control tick's proximity step keeps between calls, for one caller.

    :func:`~qpslide.proximity.tick.segment_proximities` reuses, from one call to
    the next, coal objects that it writes at every query (a ``DistanceResult``,
    one capsule geometry, transform and ``ComputeDistance`` functor per link) and
    the temporal culling's references and bounds
    (:mod:`~qpslide.proximity.culling`). Those are mutable, so they live here,
    on the caller's side, never with the shared :class:`~qpslide.scene.Scene`:
    each :class:`~qpslide.SlidingController` creates its own. A scene, and what
    the package derives from it, is only read, so any number of states
    (controllers, threads) may use one scene at once.

    A state is for one caller at a time: a call that finds the state in use by
    another thread raises :class:`~qpslide.errors.ConcurrentUseError` instead of
    mixing the two calls' data. Use one state per thread.

    Args:
        scene: The scene the state serves first (its culling bounds index the
            scene's obstacles); given another one,
            :func:`~qpslide.proximity.tick.segment_proximities` makes the state
            :meth:`follow` it.

    Raises:
        InvalidInputError: ``scene`` is not a :class:`~qpslide.scene.Scene`.
    """

    __slots__ = ("_cache", "_lock", "clouds", "links", "result", "scene", "tracker")

    def __init__(self, scene: Scene) -> None:
        _distance(scene, None)  # checks the type
        self.scene = scene
        self._cache = _cache(scene)
        self._lock = threading.Lock()
        self.result = coal.DistanceResult()
        self.links: dict[str, _Link] = {}
        self.tracker = _Tracker()
        self.clouds = CloudTracker()  # the point clouds' culling (clouds.py)

    def follow(self, scene: Scene) -> None:
        """Serve ``scene`` from now on, keeping what still holds of the last one.

        Obstacles are matched by name. An obstacle of the new scene that is
        the same object as the one of its name, or the same shape moved
        rigidly (:func:`displacement`: no point of it moved farther than
        ``s`` [m]), keeps its culling bounds, each lowered by ``s``, and the
        whole state's :attr:`_Tracker.drift` grows by the largest ``s`` (the
        obstacles nobody kept a bound of may have come that much nearer). A
        removed or renamed obstacle is dropped with its bounds and coal
        functors. A new name, or a changed geometry under the same name (a
        new point cloud), inherits nothing: every capsule takes a new
        reference at the next call, so every bound is computed afresh.

        Args:
            scene: The new scene.

        Raises:
            InvalidInputError: ``scene`` is not a :class:`~qpslide.scene.Scene`.
        """
        _distance(scene, None)  # checks the type
        old = self.scene
        if scene is old:
            return
        index = {o.name: k for k, o in enumerate(old.obstacles)}
        mapping: dict[int, tuple[int, float]] = {}  # old k -> (new k, shift)
        fresh = False
        for k, obstacle in enumerate(scene.obstacles):
            j = index.get(obstacle.name)
            shift = None if j is None else displacement(old.obstacles[j], obstacle)
            if shift is None:
                fresh = True
            else:
                mapping[j] = (k, shift)
        before, after = old.obstacles, scene.obstacles
        kept = [  # coal functors hold their geometry: kept for the same object
            (j, k) for j, (k, _) in mapping.items() if before[j] is after[k]
        ]
        for link in self.links.values():
            functors = [None] * len(after)
            for j, k in kept:
                functors[k] = link.functors[j]
            link.functors = functors
        tracker = self.tracker
        if fresh:
            tracker.refs.clear()  # new references (and bounds) at the next call
        else:
            for name, entries in tracker.near.items():
                tracker.near[name] = [
                    [mapping[k][0], bound - mapping[k][1], anchor]
                    for k, bound, anchor in entries
                    if k in mapping
                ]
            tracker.drift += max((s for _, s in mapping.values()), default=0.0)
        self.scene = scene
        self._cache = _cache(scene)

    def __repr__(self) -> str:
        return f"ProximityState({self.scene!r}, {len(self.links)} links placed)"


#: The fields that make two obstacles of a type one shape (:func:`same_shape`).
_SHAPE_FIELDS: dict[type, tuple[str, ...]] = {
    Box: ("size",),
    Sphere: ("radius",),
    Cylinder: ("radius", "height"),
}


def displacement(old: Obstacle, new: Obstacle) -> float | None:
    r"""How far a point of ``old`` moved to become ``new``, at most [m]; or ``None``.

    ``None`` unless ``new`` is ``old`` moved rigidly: the same object (0), or
    the same type and shape (:func:`same_shape`). Then a point :math:`p` of
    ``old`` is at :math:`p' = R' R^T (p - c) + c'` (placements :math:`(R, c)`,
    :math:`(R', c')`), and :math:`|p' - p| \le |c' - c| + \|R' - R\|_F\, \rho`
    (:math:`\rho` the bounding radius about :math:`c`).
    """
    if new is old:
        return 0.0
    if not same_shape(old, new):
        return None
    # (Python floats: coal's getters and numpy's norms cost ~20 us a pair, and
    # a tracker's scene has every obstacle moved)
    moved = math.dist(old.bounding_center.tolist(), new.bounding_center.tolist())
    a, b = _rotation_of(old), _rotation_of(new)
    turned = 0.0 if a is b else math.dist(a, b)  # Frobenius
    return moved + turned * old.bounding_radius + _SLACK


_IDENTITY = (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0)


def _rotation_of(obstacle: Obstacle) -> tuple[float, ...]:
    """The obstacle's world-from-shape rotation, 9 floats (row-major)."""
    if isinstance(obstacle, (Sphere, ConvexPolyhedron)):
        return _IDENTITY  # placed without rotation
    return tuple(obstacle.placement.getRotation().ravel().tolist())


def same_shape(old: Obstacle, new: Obstacle) -> bool:
    """Whether two obstacles are one shape in two placements.

    Boxes of the same size, spheres of the same radius, cylinders of the same
    radius and height, polyhedra of the same vertices about their centers;
    any other type (a point cloud) never is: its geometry may have changed.
    """
    if type(old) is not type(new):
        return False
    if old.geometry is new.geometry:
        return True
    fields = _SHAPE_FIELDS.get(type(old))
    if fields is not None:
        return all(np.array_equal(getattr(old, f), getattr(new, f)) for f in fields)
    if type(old) is ConvexPolyhedron:
        local_old = old.vertices - old.bounding_center
        local_new = new.vertices - new.bounding_center  # type: ignore[attr-defined]
        return local_old.shape == local_new.shape and bool(
            np.array_equal(local_old, local_new)
        )
    return False
