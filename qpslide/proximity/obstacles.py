"""Obstacles through coal: the distance and witness points of each near pair.

One ``ComputeDistance`` functor per capsule-obstacle pair, built on first use and
kept with the caller's state (:class:`~qpslide.proximity.state.ProximityState`),
the capsule first; coal's normal points from object 1 to object 2 and is negated
(the record's normal points toward the link,
:mod:`~qpslide.proximity.record`). Only the pairs the culling keeps
(:mod:`~qpslide.proximity.culling`) are queried. A query coal fails (a NaN or an
absurd distance) is retried with looser settings, and raises
:class:`~qpslide.proximity.record.ProximityError` if that fails too: a pair that
may be in contact is never dropped silently.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import coal
import numpy as np

from qpslide.capsule import Capsule
from qpslide.geometry import Obstacle
from qpslide.proximity.capsules import _Capsules
from qpslide.proximity.clouds import _clouds
from qpslide.proximity.culling import cull
from qpslide.proximity.record import Proximity, ProximityError
from qpslide.proximity.scene_cache import _distance
from qpslide.proximity.state import ProximityState
from qpslide.scene import Scene

_ABSURD = 1e6  # [m] a coal distance at least this large (or NaN) is a failure


class _Link:
    """coal capsule and world placement of one link, updated in place."""

    __slots__ = (
        "_flat",
        "_rotation",
        "_translation",
        "functors",
        "geometry",
        "half",
        "radius",
        "transform",
    )

    def __init__(self, obstacles: int) -> None:
        self.geometry = coal.Capsule(1.0, 0.0)
        self.radius, self.half = 1.0, 0.0
        self.transform = coal.Transform3s()
        self.functors: list[coal.ComputeDistance | None] = [None] * obstacles
        pose = np.zeros((4, 3))  # rows: R (3 x 3), then the translation
        # views made once: the rows written, and the two parts coal reads
        self._flat, self._rotation, self._translation = pose.ravel(), pose[:3], pose[3]

    def place(
        self, x: float, y: float, z: float, ux: float, uy: float, uz: float, r: float
    ) -> None:
        """Center the capsule on ``p0 + u / 2``, local z along ``u = p1 - p0``.

        The rotation is the smallest one turning ``e_z`` onto ``a = u / |u|``
        (about ``e_z x a``): ``R = I + [w]x + [w]x^2 / (1 + a_z)`` with ``w = e_z x
        a``, i.e. columns ``(1 - a_x^2 h, -a_x a_y h, -a_x)``, ``(-a_x a_y h, 1 -
        a_y^2 h, -a_y)``, ``a`` with ``h = 1 / (1 + a_z)``, computed as ``(1 -
        a_z) / (a_x^2 + a_y^2)`` when ``a_z < 0`` (no cancellation); along ``-e_z``
        (``a_x^2 + a_y^2 <= 1e-300``, an axis within 1e-150 rad of it) a half
        turn about x. No trigonometry, no quaternion object.
        """
        length = math.sqrt(ux * ux + uy * uy + uz * uz)
        if r != self.radius:
            self.geometry.radius = self.radius = r
        if 0.5 * length != self.half:
            self.geometry.halfLength = self.half = 0.5 * length
        if length > 1e-12:
            ax, ay, az = ux / length, uy / length, uz / length
        else:
            ax, ay, az = 0.0, 0.0, 1.0
        across = ax * ax + ay * ay
        if az >= 0.0 or across > 1e-300:  # (1 - a_z) / across stays finite
            h = 1.0 / (1.0 + az) if az >= 0.0 else (1.0 - az) / across
            c = -ax * ay * h
            rotation = (
                1.0 - ax * ax * h,
                c,
                ax,
                c,
                1.0 - ay * ay * h,
                ay,
                -ax,
                -ay,
                az,
            )
        else:  # along -z: half turn about x
            rotation = (1.0, 0.0, 0.0, 0.0, -1.0, 0.0, 0.0, 0.0, -1.0)
        self._flat[:] = (*rotation, x + 0.5 * ux, y + 0.5 * uy, z + 0.5 * uz)
        self.transform.setTransform(self._rotation, self._translation)


def _obstacles(
    caps: _Capsules,
    state: ProximityState,
    d: float,
    tracked: Sequence[tuple[int, int, list]] | None = None,
) -> list[Proximity]:
    """Records of the pairs the culling keeps, or of ``tracked``.

    Without ``tracked``, the pairs of :func:`~qpslide.proximity.culling.cull`.
    ``tracked``: the pairs of :func:`~qpslide.proximity.culling._near_obstacles`,
    whose entries each query updates (its distance, at the capsule's current
    segment). coal writes into ``state``'s objects only.
    """
    obstacles = state.scene.obstacles
    if not obstacles or not caps.names:
        return []
    cache, links = state._cache, state.links
    request, result, placements = cache.request, state.result, cache.placements
    records, placed = [], -1
    if tracked is None:
        pairs = [(m, k, None) for m, k in cull(caps, cache, d)]
    else:
        pairs = tracked
    for m, k, entry in pairs:
        if m != placed:
            link = links.get(caps.names[m])
            if link is None:
                link = links[caps.names[m]] = _Link(len(obstacles))
            x, y, z, ux, uy, uz, r = caps.data[m]
            link.place(x, y, z, ux, uy, uz, r)
            segment = (x, y, z, x + ux, y + uy, z + uz)
            placed = m
        functor = link.functors[k]
        if functor is None:
            functor = coal.ComputeDistance(link.geometry, obstacles[k].geometry)
            link.functors[k] = functor
        result.clear()
        distance = functor(link.transform, placements[k], request, result)
        if not abs(distance) < _ABSURD:  # coal failed (EPA gives -DBL_MAX): retry
            distance = _retry(functor, link, obstacles[k], state, caps.names[m])
        if entry is not None:
            entry[1], entry[2] = distance, segment
        if distance < d:
            obstacle = obstacles[k]
            records.append(
                _record(caps.names[m], obstacle.name, distance, result, obstacle.motion)
            )
    return records


def _retry(
    functor: coal.ComputeDistance,
    link: _Link,
    obstacle: Obstacle,
    state: ProximityState,
    name: str,
) -> float:
    """Query again with the looser fallback request; raise if it fails too."""
    result = state.result
    result.clear()
    fallback = state._cache.fallback
    distance = functor(link.transform, obstacle.placement, fallback, result)
    if not abs(distance) < _ABSURD:
        raise ProximityError(
            f"coal could not compute the distance between link {name!r} and "
            f"obstacle {obstacle.name!r} (got {distance}); the pair is unsafe to "
            "ignore: stop the robot, or simplify the obstacle's shape"
        )
    return distance


def _record(
    link: str,
    other: str,
    distance: float,
    result: coal.DistanceResult,
    motion: tuple[float, ...] | None = None,
) -> Proximity:
    """Record of a coal query; the normal is coal's (object 1 -> 2), negated."""
    px, py, pz = result.getNearestPoint1().tolist()
    qx, qy, qz = result.getNearestPoint2().tolist()
    nx, ny, nz = result.normal.tolist()
    nx, ny, nz = -nx, -ny, -nz
    if not abs(nx * nx + ny * ny + nz * nz - 1.0) < 1e-6:  # also catches NaN
        # No usable coal normal: sign(distance) (p - q) / |p - q|, same convention.
        gx, gy, gz = px - qx, py - qy, pz - qz
        k = math.copysign(1.0, distance) / max(
            math.sqrt(gx * gx + gy * gy + gz * gz), 1e-300
        )
        nx, ny, nz = gx * k, gy * k, gz * k
    return Proximity._of(
        link,
        other,
        "obstacle",
        float(distance),
        (px, py, pz, qx, qy, qz, nx, ny, nz),
        motion,
    )


# --- point clouds (qpslide.proximity.clouds computes, this wraps the records) ---


def obstacle_proximities(
    capsules: Sequence[Capsule], scene: Scene, detection_distance: float | None = None
) -> tuple[Proximity, ...]:
    """Obstacles (not zones) of ``scene`` nearer than ``d_i`` to each capsule.

    Args:
        capsules: Link capsules in the world frame, unique names.
        scene: The scene (only read).
        detection_distance: ``d_i`` [m], > 0; ``None`` = the scene's.

    Returns:
        Records of kind ``"obstacle"``, by capsule (given order), then obstacle
        (scene order); then the point clouds' (by cloud, then capsule).

    Raises:
        InvalidInputError: Bad capsules, scene or detection distance.
    """
    d = _distance(scene, detection_distance)
    caps = _Capsules(capsules)
    return (*_obstacles(caps, ProximityState(scene), d), *_clouds(caps, scene, d))
