"""What the proximity step derives from one scene once, shared by every caller.

What is safe to share. A :class:`~qpslide.scene.Scene`, and what this module
derives from it once (coal requests, the obstacles' placements, the culling
arrays: a :class:`_SceneCache` per scene that is never written after it is
built), is only read: any number of callers and threads may query one scene at
once. What the queries write (coal's ``DistanceResult``, each link's coal
capsule, transform and ``ComputeDistance`` functor, the temporal culling's
references and bounds) belongs to the caller: the one-shot queries make their
own at every call; the control tick's path keeps them in the caller's
:class:`~qpslide.proximity.state.ProximityState`.
"""

from __future__ import annotations

import threading
import weakref

import coal
import numpy as np

from qpslide.checks import positive
from qpslide.errors import InvalidInputError
from qpslide.geometry import Box
from qpslide.scene import Scene


class _SceneCache:
    """What the proximity step derives from one scene: never written after ``__init__``.

    coal requests (only read by coal's queries), the obstacles' placements, the
    culling arrays of :func:`~qpslide.proximity.culling.lower_bounds` and the zone
    faces' planes and motions (read-only arrays, tuples). Nothing here changes from one
    call to the next, so one cache serves every caller and thread at once; what
    does change lives in a :class:`~qpslide.proximity.state.ProximityState`.
    """

    __slots__ = (
        "box_axes",
        "box_centers",
        "box_half",
        "box_index",
        "centers",
        "fallback",
        "placements",
        "request",
        "rho",
        "zone_motions",
        "zone_planes",
    )

    def __init__(self, scene: Scene) -> None:
        put = object.__setattr__
        put(self, "request", _request(scene.gjk_tolerance, scene.epa_tolerance))
        fallback = _request(scene.gjk_tolerance, 1e-4)
        fallback.gjk_variant = coal.GJKVariant.NesterovAcceleration
        put(self, "fallback", fallback)
        put(self, "placements", tuple(o.placement for o in scene.obstacles))
        c, rho = scene.bounding_centers, scene.bounding_radii
        boxes = [k for k, o in enumerate(scene.obstacles) if isinstance(o, Box)]
        # For lower_bounds: centers, radii, and per box its axes (rows), center
        # and half sizes.
        box_axes = np.array(
            [scene.obstacles[k].rotation.T for k in boxes]  # type: ignore[attr-defined]
        ).reshape(-1, 3, 3)
        box_centers = np.array(
            [scene.obstacles[k].center for k in boxes]  # type: ignore[attr-defined]
        ).reshape(-1, 3)
        box_half = 0.5 * np.array(
            [scene.obstacles[k].size for k in boxes]  # type: ignore[attr-defined]
        ).reshape(-1, 3)
        for name, array in (
            ("box_index", np.array(boxes, dtype=np.intp)),
            ("centers", c),
            ("rho", rho),
            ("box_axes", box_axes),
            ("box_centers", box_centers),
            ("box_half", box_half),
        ):
            array.setflags(write=False)
            put(self, name, array)
        put(
            self,
            "zone_motions",
            tuple(z.motion for z in scene.zones for _ in z.face_names),
        )
        put(
            self,
            "zone_planes",
            tuple(
                (*n, o)
                for n, o in zip(
                    scene.zone_normals.tolist(),
                    scene.zone_offsets.tolist(),
                    strict=True,
                )
            ),
        )

    def __setattr__(self, name: str, value: object) -> None:
        raise AttributeError(
            f"a scene's proximity cache is shared between callers: it is never "
            f"written (cannot set {name!r})"
        )


def _request(gjk_tolerance: float, epa_tolerance: float) -> coal.DistanceRequest:
    """A coal request for signed distances with these GJK and EPA tolerances."""
    request = coal.DistanceRequest()
    request.enable_signed_distance = True
    request.gjk_tolerance = gjk_tolerance
    request.epa_tolerance = epa_tolerance
    return request


#: Scene -> its immutable :class:`_SceneCache`, built on first use.
_CACHES: weakref.WeakKeyDictionary[Scene, _SceneCache] = weakref.WeakKeyDictionary()
_CACHES_LOCK = threading.Lock()  # one cache per scene, even if two threads ask


def _cache(scene: Scene) -> _SceneCache:
    """The scene's :class:`_SceneCache`, built on its first use."""
    cache = _CACHES.get(scene)
    if cache is None:
        with _CACHES_LOCK:
            cache = _CACHES.get(scene)
            if cache is None:
                cache = _CACHES[scene] = _SceneCache(scene)
    return cache


def _distance(scene: Scene, value: float | None) -> float:
    """The detection distance ``d_i`` [m]: ``value`` checked, or the scene's.

    Raises:
        InvalidInputError: ``scene`` is not a Scene, or ``value`` not > 0.
    """
    if not isinstance(scene, Scene):
        raise InvalidInputError(
            "scene", f"expected a qpslide Scene, got {type(scene).__name__}"
        )
    if value is None:
        return scene.detection_distance
    return positive("detection_distance", value, "m")
