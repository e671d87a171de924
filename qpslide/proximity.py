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

Obstacles go through coal: one ``ComputeDistance`` functor per capsule-obstacle
pair, built on first use and kept with the scene, the capsule first; coal's normal
points from object 1 to object 2 and is negated. Before coal, obstacles are culled:
pair (capsule, obstacle) is dropped when ``dist(c, [p0, p1]) >= rho + r + d_i +
1e-6`` (bounding sphere ``c``, ``rho``), which implies a true distance >= ``d_i``.
Zones and capsule pairs are computed in closed form. The coal objects cached per
scene make these functions not thread-safe for one scene.
"""

from __future__ import annotations

import math
import weakref
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Literal

import coal
import numpy as np

from qpslide.capsule import Capsule
from qpslide.errors import InvalidInputError, QPSlideError
from qpslide.geometry import Box, Obstacle, frame_from_z
from qpslide.scene import Scene, _positive_float

Kind = Literal["obstacle", "zone", "self"]
_SLACK = 1e-6  # [m] added to the culling reach: covers rounding of the expansion
_PYTHON_ZONES = 24  # up to this many (capsule, face) pairs, zones in Python floats
_ABSURD = 1e6  # [m] a coal distance at least this large (or NaN) is a failure


class ProximityError(QPSlideError, RuntimeError):
    """coal failed to compute a distance, even with the fallback settings.

    The pair cannot be dropped silently (it may be in contact), so the tick fails.
    """


@dataclass(frozen=True, slots=True, eq=False)
class Proximity:
    """A limitation near a link (see the module docstring for the conventions).

    Attributes:
        link: Name of the link capsule.
        other: Name of the obstacle, zone face (``"room[+x]"`` ...) or other capsule.
        kind: ``"obstacle"``, ``"zone"`` or ``"self"``.
        distance: Signed distance [m], negative = penetration.
        point: Witness point on the link capsule's surface, world, shape (3,) [m].
        other_point: Witness point on the other object, world, shape (3,) [m].
        normal: Unit vector from the other object toward the link, world, shape (3,).

    The arrays are read-only.
    """

    link: str
    other: str
    kind: Kind
    distance: float
    point: np.ndarray
    other_point: np.ndarray
    normal: np.ndarray


def _coordinates(capsule: Capsule) -> list[float]:
    """``[x0, y0, z0, x1, y1, z1, r]`` of a capsule as Python floats."""
    try:
        values = [*capsule.p0.tolist(), *capsule.p1.tolist(), float(capsule.radius)]
    except AttributeError:  # not ndarrays: slow path
        ends = np.asarray((capsule.p0, capsule.p1), dtype=float)
        values = [*ends.ravel().tolist(), float(capsule.radius)]
    total = sum(values)  # TypeError if nested (wrong shape), non-finite if any is
    if len(values) != 7 or not math.isfinite(total) or values[6] <= 0.0:
        raise ValueError("p0 and p1 must be finite, shape (3,); radius finite > 0")
    return values


class _Capsules:
    """One call's capsules as Python floats: ``(x0, y0, z0, ux, uy, uz, r)`` each."""

    __slots__ = ("data", "names")

    def __init__(self, capsules: Sequence[Capsule]) -> None:
        try:
            self.names = tuple(c.name for c in capsules)
            rows = [_coordinates(c) for c in capsules]
        except (AttributeError, TypeError, ValueError) as error:
            raise InvalidInputError(
                "capsules",
                "expected a sequence of qpslide.capsule.Capsule with p0, "
                f"p1 finite of shape (3,) [m] and radius > 0 [m] ({error})",
            ) from error
        if len(set(self.names)) != len(self.names):
            raise InvalidInputError("capsules", f"names must be unique: {self.names}")
        self.data = [
            (x0, y0, z0, x1 - x0, y1 - y0, z1 - z0, r)
            for x0, y0, z0, x1, y1, z1, r in rows
        ]

    @classmethod
    def from_arrays(
        cls, names: tuple[str, ...], segments: np.ndarray, radii: np.ndarray
    ) -> _Capsules:
        """Capsules straight from a kinematic state's arrays (no Capsule objects).

        Args:
            names: Unique capsule names, length K (a robot's layout guarantees it).
            segments: Axis ends, world, shape (K, 2, 3) [m].
            radii: Radii, shape (K,) [m].

        Raises:
            InvalidInputError: A coordinate or radius is not finite, or a radius
                is not > 0 (the checks of the ``Capsule`` path).
        """
        caps = cls.__new__(cls)
        caps.names = names
        ends = segments.reshape(-1, 6).tolist()
        rs = radii.tolist()
        if len(ends) != len(names) or len(rs) != len(names):
            raise InvalidInputError("capsules", "one segment and radius per name")
        if not math.isfinite(sum(map(sum, ends)) + sum(rs)) or (rs and min(rs) <= 0):
            raise InvalidInputError(
                "capsules", "p0 and p1 must be finite; radius finite > 0 [m]"
            )
        caps.data = [
            (x0, y0, z0, x1 - x0, y1 - y0, z1 - z0, r)
            for (x0, y0, z0, x1, y1, z1), r in zip(ends, rs, strict=True)
        ]
        return caps

    def cull_rows(self, reach: float, ends: bool = False) -> np.ndarray:
        """Culling rows, shape (2M, 7) (4M with ``ends``), for ``_SceneCache.cull``.

        First M rows ``[u_hat, -u_hat . p0, 0, 0, L]``, then M rows
        ``[-2 p0, |p0|^2 - s^2, -2 s, 1, 0]`` with ``s = r + reach`` [m]; with
        ``ends``, then M rows ``[p0, 1, -r, 0, 0]`` and M rows ``[p1, 1, -r, 0, 0]``
        (for the box columns of ``_SceneCache.cull_all``).
        """
        first, second = [], []
        for x, y, z, ux, uy, uz, r in self.data:
            length = math.sqrt(ux * ux + uy * uy + uz * uz)
            k = 1.0 / length if length > 1e-12 else 0.0
            first += (
                k * ux,
                k * uy,
                k * uz,
                -k * (ux * x + uy * y + uz * z),
                0.0,
                0.0,
                length,
            )
            s = r + reach
            second += (
                -2 * x,
                -2 * y,
                -2 * z,
                x * x + y * y + z * z - s * s,
                -2 * s,
                1.0,
                0.0,
            )
        if ends:
            starts, stops = [], []
            for x, y, z, ux, uy, uz, r in self.data:
                starts += (x, y, z, 1.0, -r, 0.0, 0.0)
                stops += (x + ux, y + uy, z + uz, 1.0, -r, 0.0, 0.0)
            values = first + second + starts + stops
        else:
            values = first + second
        return np.fromiter(values, np.float64, len(values)).reshape(-1, 7)

    def zone_rows(self) -> np.ndarray:
        """Rows ``[p0, 1, -r]`` (M of them), then ``[p1, 1, -r]``: shape (2M, 5)."""
        first, second = [], []
        for x, y, z, ux, uy, uz, r in self.data:
            first += (x, y, z, 1.0, -r)
            second += (x + ux, y + uy, z + uz, 1.0, -r)
        return np.array(first + second).reshape(-1, 5)


class _Link:
    """coal capsule and world placement of one link, updated in place."""

    __slots__ = ("functors", "geometry", "half", "radius", "transform")

    def __init__(self, obstacles: int) -> None:
        self.geometry = coal.Capsule(1.0, 0.0)
        self.radius, self.half = 1.0, 0.0
        self.transform = coal.Transform3s()
        self.functors: list[coal.ComputeDistance | None] = [None] * obstacles

    def place(
        self, x: float, y: float, z: float, ux: float, uy: float, uz: float, r: float
    ) -> None:
        """Center the capsule on ``p0 + u / 2``, local z along ``u = p1 - p0``.

        The rotation is the quaternion ``(cos(a/2), sin(a/2) w)`` turning ``e_z`` by
        ``a = atan2(|e_z x u|, u_z)`` about ``w = e_z x u / |e_z x u|``.
        """
        length = math.sqrt(ux * ux + uy * uy + uz * uz)
        if r != self.radius:
            self.geometry.radius = self.radius = r
        if 0.5 * length != self.half:
            self.geometry.halfLength = self.half = 0.5 * length
        ax, ay, az = (
            (ux / length, uy / length, uz / length)
            if length > 1e-12
            else (0.0, 0.0, 1.0)
        )
        across = math.hypot(ax, ay)
        if across > 1e-150:
            half_angle = 0.5 * math.atan2(across, az)
            k = math.sin(half_angle) / across
            quaternion = coal.Quaternion(math.cos(half_angle), -k * ay, k * ax, 0.0)
        else:  # along +z (or a point): identity; along -z: half turn about x
            quaternion = coal.Quaternion(
                *((0.0, 1.0) if az < 0.0 else (1.0, 0.0)), 0, 0
            )
        self.transform.setQuatRotation(quaternion)
        self.transform.setTranslation(
            np.array((x + 0.5 * ux, y + 0.5 * uy, z + 0.5 * uz))
        )


class _SceneCache:
    """coal objects and culling matrices reused across calls for one scene."""

    def __init__(self, scene: Scene) -> None:
        self.request = _request(scene.gjk_tolerance, scene.epa_tolerance)
        self.fallback = _request(scene.gjk_tolerance, 1e-4)
        self.fallback.gjk_variant = coal.GJKVariant.NesterovAcceleration
        self.result = coal.DistanceResult()
        self.links: dict[str, _Link] = {}
        self.placements = [o.placement for o in scene.obstacles]
        c, rho = scene.bounding_centers, scene.bounding_radii
        ones = np.ones_like(rho)
        # Columns [c, 1, rho, |c|^2 - rho^2, 0]: with cull_rows, shape (7, K).
        self.cull = np.vstack(
            [c.T, ones, rho, (c * c).sum(axis=1) - rho * rho, 0 * rho]
        )
        # Boxes, per axis w (a column of the rotation), half size h: columns
        # A = [w, -w.c - h, 1, 0, 0] and B = [-w, w.c - h, 1, 0, 0]; against the
        # end rows [p, 1, -r, 0, 0] they give w.(p - c) - h - r and
        # -w.(p - c) - h - r. Six per obstacle, column j * K + k for obstacle k
        # (A_x, A_y, A_z, B_x, B_y, B_z); an obstacle that is not a box gets
        # columns that always say "near" (-1e30). Shape (7, K + 6K).
        boxes = [k for k, o in enumerate(scene.obstacles) if isinstance(o, Box)]
        self.box_index = np.array(boxes, dtype=np.intp)
        count = len(scene.obstacles)
        slabs = np.zeros((7, 6 * count))
        slabs[3] = -1e30
        for k in boxes:
            box = scene.obstacles[k]
            axes = box.rotation.T  # type: ignore[attr-defined]
            center = box.center  # type: ignore[attr-defined]
            half = 0.5 * box.size  # type: ignore[attr-defined]
            for j, (sign, w, h) in enumerate(
                (sign, w, h)
                for sign in (1.0, -1.0)
                for w, h in zip(axes, half.tolist(), strict=True)
            ):
                wc = float(w @ center)
                slabs[:5, j * count + k] = (*(sign * w), -sign * wc - h, 1.0)
        self.cull_all = np.hstack([self.cull, slabs])
        # Columns [n, -o, 1]: with zone_rows, n.p - o - r, shape (5, F).
        self.zone = np.vstack(
            [
                scene.zone_normals.T,
                -scene.zone_offsets,
                np.ones_like(scene.zone_offsets),
            ]
        )
        self.zone_planes = [
            (*n, o)
            for n, o in zip(
                scene.zone_normals.tolist(), scene.zone_offsets.tolist(), strict=True
            )
        ]


def _request(gjk_tolerance: float, epa_tolerance: float) -> coal.DistanceRequest:
    request = coal.DistanceRequest()
    request.enable_signed_distance = True
    request.gjk_tolerance = gjk_tolerance
    request.epa_tolerance = epa_tolerance
    return request


_CACHES: weakref.WeakKeyDictionary[Scene, _SceneCache] = weakref.WeakKeyDictionary()


def _cache(scene: Scene) -> _SceneCache:
    cache = _CACHES.get(scene)
    if cache is None:
        cache = _CACHES[scene] = _SceneCache(scene)
    return cache


def _readonly_rows(values: Sequence[float]) -> np.ndarray:
    """9 floats as a read-only (3, 3) array (rows: point, other_point, normal)."""
    array = np.array(values).reshape(3, 3)
    array.setflags(write=False)
    return array


def _distance(scene: Scene, value: float | None) -> float:
    if not isinstance(scene, Scene):
        raise InvalidInputError(
            "scene", f"expected a qpslide Scene, got {type(scene).__name__}"
        )
    if value is None:
        return scene.detection_distance
    return _positive_float("detection_distance", value)


def cull(caps: _Capsules, cache: _SceneCache, d: float) -> list[tuple[int, int]]:
    """Capsule-obstacle pairs ``(m, k)`` whose bounding sphere is within reach.

    With ``u_hat`` the unit axis, ``L`` the length, ``tau = u_hat . (c - p0)``,
    ``T = clip(tau, 0, L)`` and ``s = r + d + 1e-6``, the squared distance from
    ``c`` to the segment minus the squared reach is
    ``G = |c - p0|^2 - (s + rho)^2 - T (2 tau - T)``; pair (m, k) is kept iff
    ``G < 0``. One matrix product gives ``tau`` and the first two terms.

    Boxes are also tested on separating axes: the distance of a segment to a box
    is at least the gap between their projections on any unit axis, here each
    box axis ``w``. With the ends' projections ``P0, P1`` relative to the center
    and the half size ``h``, that gap is ``max(min(P0, P1) - h, -max(P0, P1) -
    h)``, the largest over the six "A/B" columns of ``_SceneCache.cull_all`` of
    their minimum over the two ends; the capsule's distance is at least that
    minus ``r``. A pair whose bound is ``>= d + 1e-6`` cannot give a record
    (distance < ``d``), so dropping it before coal changes no result. The same
    product gives these columns.

    Returns:
        The kept pairs, sorted by capsule then obstacle.
    """
    boxes = cache.box_index.size > 0
    rows = caps.cull_rows(d + _SLACK, ends=boxes)
    count, spheres = len(caps.data), cache.cull.shape[1]
    both = rows @ (cache.cull_all if boxes else cache.cull)  # (2M or 4M, K [+ 6B])
    tau = both[:count, :spheres]
    clipped = np.minimum(np.maximum(tau, 0.0), rows[:count, 6:7])
    keep = both[count : 2 * count, :spheres] < clipped * (tau + tau - clipped)
    if boxes:  # separating axes (docstring)
        ends = both[2 * count :, spheres:].reshape(2, count, -1).min(axis=0)
        keep &= ends.reshape(count, 6, -1).max(axis=1) < d + _SLACK
    ms, ks = np.nonzero(keep)
    return list(zip(ms.tolist(), ks.tolist(), strict=True))


def _obstacles(caps: _Capsules, scene: Scene, d: float) -> list[Proximity]:
    obstacles = scene.obstacles
    if not obstacles or not caps.names:
        return []
    cache = _cache(scene)
    request, result, placements = cache.request, cache.result, cache.placements
    records, placed = [], -1
    for m, k in cull(caps, cache, d):
        if m != placed:
            link = cache.links.get(caps.names[m])
            if link is None:
                link = cache.links[caps.names[m]] = _Link(len(obstacles))
            link.place(*caps.data[m])
            placed = m
        functor = link.functors[k]
        if functor is None:
            functor = coal.ComputeDistance(link.geometry, obstacles[k].geometry)
            link.functors[k] = functor
        result.clear()
        distance = functor(link.transform, placements[k], request, result)
        if not abs(distance) < _ABSURD:  # coal failed (EPA gives -DBL_MAX): retry
            distance = _retry(functor, link, obstacles[k], cache, caps.names[m])
        if distance < d:
            records.append(_record(caps.names[m], obstacles[k].name, distance, result))
    return records


def _retry(
    functor: coal.ComputeDistance,
    link: _Link,
    obstacle: Obstacle,
    cache: _SceneCache,
    name: str,
) -> float:
    """Query again with the looser fallback request; raise if it fails too."""
    cache.result.clear()
    distance = functor(link.transform, obstacle.placement, cache.fallback, cache.result)
    if not abs(distance) < _ABSURD:
        raise ProximityError(
            f"coal could not compute the distance between link {name!r} and "
            f"obstacle {obstacle.name!r} (got {distance}); the pair is unsafe to "
            "ignore: stop the robot, or simplify the obstacle's shape"
        )
    return distance


def _record(
    link: str, other: str, distance: float, result: coal.DistanceResult
) -> Proximity:
    """Record of a coal query; the normal is coal's (object 1 -> 2), negated."""
    point, other_point = result.getNearestPoint1(), result.getNearestPoint2()
    normal = np.negative(result.normal)
    nx, ny, nz = normal.tolist()
    if not abs(nx * nx + ny * ny + nz * nz - 1.0) < 1e-6:  # also catches NaN
        # No usable coal normal: sign(distance) (p - q) / |p - q|, same convention.
        gap = point - other_point
        normal = gap * (math.copysign(1.0, distance) / max(np.linalg.norm(gap), 1e-300))
    point.setflags(write=False)
    other_point.setflags(write=False)
    normal.setflags(write=False)
    return Proximity(
        link, other, "obstacle", float(distance), point, other_point, normal
    )


def _zones(caps: _Capsules, scene: Scene, d: float) -> list[Proximity]:
    """Closed form: ``min(n.p0 - o, n.p1 - o) - r`` per capsule and face.

    Few (capsule, face) pairs are computed in Python floats, many in one matrix
    product; both give the same numbers.
    """
    if not scene.zone_face_names or not caps.names:
        return []
    cache = _cache(scene)
    if len(caps.data) * len(cache.zone_planes) <= _PYTHON_ZONES:
        hits = _zone_hits_python(caps, cache, d)
    else:
        hits = _zone_hits_numpy(caps, cache, d)
    return [_zone_record(caps, scene, cache, *hit) for hit in hits]


def _zone_hits_python(
    caps: _Capsules, cache: _SceneCache, d: float
) -> list[tuple[int, int, float, float]]:
    """``(m, f, d0, d1)`` with ``d_e = n_f . p_e - o_f - r_m`` and min(d0, d1) < d."""
    hits = []
    for m, (x, y, z, ux, uy, uz, r) in enumerate(caps.data):
        for f, (nx, ny, nz, offset) in enumerate(cache.zone_planes):
            d0 = nx * x + ny * y + nz * z - offset - r
            d1 = d0 + nx * ux + ny * uy + nz * uz
            if d0 < d or d1 < d:
                hits.append((m, f, d0, d1))
    return hits


def _zone_hits_numpy(
    caps: _Capsules, cache: _SceneCache, d: float
) -> list[tuple[int, int, float, float]]:
    """Same as :func:`_zone_hits_python`, vectorised: rows (2M, 5) @ (5, F)."""
    count = len(caps.data)
    both = caps.zone_rows() @ cache.zone  # n.p - o - r at p0 (M rows), then p1
    ms, fs = np.nonzero(np.minimum(both[:count], both[count:]) < d)
    return [
        (m, f, both.item(m, f), both.item(count + m, f))
        for m, f in zip(ms.tolist(), fs.tolist(), strict=True)
    ]


def _zone_record(
    caps: _Capsules,
    scene: Scene,
    cache: _SceneCache,
    m: int,
    f: int,
    d0: float,
    d1: float,
) -> Proximity:
    """Witness at the nearer end e (p0 on ties): e - r n on the link, on the plane."""
    x, y, z, ux, uy, uz, r = caps.data[m]
    if d1 < d0:
        x, y, z, d0 = x + ux, y + uy, z + uz, d1
    nx, ny, nz, _ = cache.zone_planes[f]
    h = d0 + r  # height of the end above the plane
    point = (x - r * nx, y - r * ny, z - r * nz)
    rows = _readonly_rows((*point, x - h * nx, y - h * ny, z - h * nz, nx, ny, nz))
    name = scene.zone_face_names[f]
    return Proximity(caps.names[m], name, "zone", d0, rows[0], rows[1], rows[2])


def _clamp(value: float) -> float:
    return 0.0 if value < 0.0 else 1.0 if value > 1.0 else value


def segment_parameters(
    p0: Sequence[float], u: Sequence[float], q0: Sequence[float], v: Sequence[float]
) -> tuple[float, float]:
    """Parameters ``(s, t)`` in [0, 1] of the closest points ``p0 + s u``, ``q0 + t v``.

    Ericson, Real-Time Collision Detection, 5.1.9. Parallel segments
    (``|u x v|^2 <= 1e-12 |u|^2 |v|^2``) and points (length < 1e-12 m) give one of
    the (then non-unique) closest pairs, so the distance is exact in every case.

    Args:
        p0: Start of the first segment, 3 floats [m].
        u: First segment's vector ``p1 - p0``, 3 floats [m].
        q0: Start of the second segment, 3 floats [m].
        v: Second segment's vector ``q1 - q0``, 3 floats [m].

    Returns:
        ``(s, t)``.
    """
    rx, ry, rz = p0[0] - q0[0], p0[1] - q0[1], p0[2] - q0[2]
    a = u[0] * u[0] + u[1] * u[1] + u[2] * u[2]
    e = v[0] * v[0] + v[1] * v[1] + v[2] * v[2]
    f = v[0] * rx + v[1] * ry + v[2] * rz
    if a <= 1e-24:
        return 0.0, (_clamp(f / e) if e > 1e-24 else 0.0)
    c = u[0] * rx + u[1] * ry + u[2] * rz
    if e <= 1e-24:
        return _clamp(-c / a), 0.0
    b = u[0] * v[0] + u[1] * v[1] + u[2] * v[2]
    denom = a * e - b * b
    s = _clamp((b * f - c * e) / denom) if denom > 1e-12 * a * e else 0.0
    t = (b * s + f) / e
    if t < 0.0:
        return _clamp(-c / a), 0.0
    if t > 1.0:
        return _clamp((b - c) / a), 1.0
    return s, t


def _perpendicular(u: Sequence[float], v: Sequence[float]) -> tuple[float, ...]:
    """Unit vector orthogonal to u and v (to u alone when parallel)."""
    w = (
        u[1] * v[2] - u[2] * v[1],
        u[2] * v[0] - u[0] * v[2],
        u[0] * v[1] - u[1] * v[0],
    )
    norm = math.hypot(*w)
    if norm > 1e-12 * max(math.hypot(*u) * math.hypot(*v), 1e-300):
        return tuple(c / norm for c in w)
    axis = u if math.hypot(*u) > 1e-12 else v if math.hypot(*v) > 1e-12 else (0, 0, 1)
    return tuple(frame_from_z(np.divide(axis, math.hypot(*axis)))[:, 0].tolist())


def _self_record(caps: _Capsules, i: int, j: int, d: float) -> Proximity | None:
    """Closed form: ``|a - b| - r_i - r_j``, a and b the closest axis points."""
    *p, ux, uy, uz, ri = caps.data[i]
    *q, vx, vy, vz, rj = caps.data[j]
    # |a - b| >= |mid_i - mid_j| - L_i / 2 - L_j / 2: a pair that far apart
    # cannot be nearer than d (the slack covers rounding), skip the closed form.
    mx = p[0] - q[0] + 0.5 * (ux - vx)
    my = p[1] - q[1] + 0.5 * (uy - vy)
    mz = p[2] - q[2] + 0.5 * (uz - vz)
    half_i = 0.5 * math.sqrt(ux * ux + uy * uy + uz * uz)
    half_j = 0.5 * math.sqrt(vx * vx + vy * vy + vz * vz)
    reach = half_i + half_j + ri + rj + d + _SLACK
    if reach > 0.0 and mx * mx + my * my + mz * mz >= reach * reach:
        return None
    s, t = segment_parameters(p, (ux, uy, uz), q, (vx, vy, vz))
    a = (p[0] + s * ux, p[1] + s * uy, p[2] + s * uz)
    b = (q[0] + t * vx, q[1] + t * vy, q[2] + t * vz)
    gap = (a[0] - b[0], a[1] - b[1], a[2] - b[2])
    axes_distance = math.hypot(*gap)
    distance = axes_distance - ri - rj
    if not distance < d:
        return None
    if axes_distance > 1e-12:
        n = tuple(g / axes_distance for g in gap)
    else:  # the axes meet: a unit normal of both axes, arbitrary sign
        n = _perpendicular((ux, uy, uz), (vx, vy, vz))
    rows = _readonly_rows(
        [
            *(a[k] - ri * n[k] for k in range(3)),
            *(b[k] + rj * n[k] for k in range(3)),
            *n,
        ]
    )
    return Proximity(
        caps.names[i], caps.names[j], "self", distance, rows[0], rows[1], rows[2]
    )


def _self(
    caps: _Capsules, pairs: Iterable[tuple[str, str]], d: float
) -> list[Proximity]:
    return _self_indexed(caps, self_pair_indices(caps.names, pairs), d)


def _self_indexed(
    caps: _Capsules, pairs: Sequence[tuple[int, int]], d: float
) -> list[Proximity]:
    records = []
    for i, j in pairs:
        record = _self_record(caps, i, j, d)
        if record is not None:
            records.append(record)
    return records


def self_pair_indices(
    names: Sequence[str], pairs: Iterable[tuple[str, str]]
) -> tuple[tuple[int, int], ...]:
    """Capsule name pairs as index pairs into ``names`` (checked).

    Raises:
        InvalidInputError: A pair naming an unknown capsule or the same one twice.
    """
    index = {name: i for i, name in enumerate(names)}
    out = []
    for pair in pairs:
        try:
            first, second = pair
            i, j = index[first], index[second]
        except (KeyError, TypeError, ValueError):
            raise InvalidInputError(
                "pairs",
                f"{pair!r} is not a pair of names of the given capsules "
                f"({', '.join(names)})",
            ) from None
        if i == j:
            raise InvalidInputError("pairs", f"{pair!r} pairs a capsule with itself")
        out.append((i, j))
    return tuple(out)


def obstacle_proximities(
    capsules: Sequence[Capsule], scene: Scene, detection_distance: float | None = None
) -> tuple[Proximity, ...]:
    """Obstacles (not zones) of ``scene`` nearer than ``d_i`` to each capsule.

    Args:
        capsules: Link capsules in the world frame, unique names.
        scene: The scene; its coal objects are cached and reused across calls.
        detection_distance: ``d_i`` [m], > 0; ``None`` = the scene's.

    Returns:
        Records of kind ``"obstacle"``, by capsule (given order), then obstacle
        (scene order).

    Raises:
        InvalidInputError: Bad capsules, scene or detection distance.
    """
    d = _distance(scene, detection_distance)
    return tuple(_obstacles(_Capsules(capsules), scene, d))


def zone_proximities(
    capsules: Sequence[Capsule], scene: Scene, detection_distance: float | None = None
) -> tuple[Proximity, ...]:
    """Zone faces of ``scene`` nearer than ``d_i`` to each capsule.

    For face ``{x : n . x >= o}`` the distance is ``min(n . p0, n . p1) - o - r``;
    with ``e`` the nearer end (``p0`` on ties): ``point = e - r n``,
    ``other_point = e - (n . e - o) n`` (on the plane), ``normal = n``.

    Args:
        capsules: Link capsules in the world frame, unique names.
        scene: The scene.
        detection_distance: ``d_i`` [m], > 0; ``None`` = the scene's.

    Returns:
        Records of kind ``"zone"``, by capsule, then zone face (scene order; a box
        zone's faces as ``+x, -x, +y, -y, +z, -z``).

    Raises:
        InvalidInputError: Bad capsules, scene or detection distance.
    """
    d = _distance(scene, detection_distance)
    return tuple(_zones(_Capsules(capsules), scene, d))


def self_proximities(
    capsules: Sequence[Capsule],
    pairs: Iterable[tuple[str, str]],
    detection_distance: float,
) -> tuple[Proximity, ...]:
    """Capsule pairs nearer than ``d_i``; ``link`` is the pair's first name.

    When the two axes meet (closer than 1e-12 m) the normal is a unit vector
    orthogonal to both axes, of arbitrary sign.

    Args:
        capsules: Link capsules in the world frame, unique names.
        pairs: ``(name_a, name_b)`` pairs of capsule names to check.
        detection_distance: ``d_i`` [m], > 0.

    Returns:
        Records of kind ``"self"``, in the order of ``pairs``.

    Raises:
        InvalidInputError: Bad capsules, a pair naming an unknown capsule or the
            same capsule twice, or a bad detection distance.
    """
    d = _positive_float("detection_distance", detection_distance)
    return tuple(_self(_Capsules(capsules), pairs, d))


def proximities(
    capsules: Sequence[Capsule],
    scene: Scene,
    detection_distance: float | None = None,
    self_pairs: Iterable[tuple[str, str]] = (),
) -> tuple[Proximity, ...]:
    """Every limitation nearer than ``d_i``: obstacles, then zones, then self pairs.

    Each group is ordered as in :func:`obstacle_proximities`,
    :func:`zone_proximities` and :func:`self_proximities`.

    Args:
        capsules: Link capsules in the world frame, unique names.
        scene: The scene.
        detection_distance: ``d_i`` [m], > 0; ``None`` = the scene's.
        self_pairs: Capsule name pairs to check for self-collision.

    Returns:
        The records.

    Raises:
        InvalidInputError: Bad capsules, scene, pairs or detection distance.
    """
    d = _distance(scene, detection_distance)
    caps = _Capsules(capsules)
    return (
        *_obstacles(caps, scene, d),
        *_zones(caps, scene, d),
        *_self(caps, self_pairs, d),
    )


def segment_proximities(
    names: tuple[str, ...],
    segments: np.ndarray,
    radii: np.ndarray,
    scene: Scene,
    detection_distance: float | None = None,
    self_pairs: Sequence[tuple[int, int]] = (),
) -> tuple[Proximity, ...]:
    """:func:`proximities` of capsules given as arrays (the control tick's path).

    The same records, in the same order, as :func:`proximities` on the
    ``Capsule`` objects of these arrays, without building them.

    Args:
        names: Unique capsule names, length K.
        segments: Axis ends in the world frame, ``[k, 0] = p0``, ``[k, 1] = p1``,
            shape (K, 2, 3) [m] (``KinematicState.capsule_segments_world``).
        radii: Radii, shape (K,) [m].
        scene: The scene.
        detection_distance: ``d_i`` [m], > 0; ``None`` = the scene's.
        self_pairs: Index pairs into ``names`` (:func:`self_pair_indices`).

    Returns:
        The records.

    Raises:
        InvalidInputError: Bad capsule arrays, scene or detection distance.
    """
    d = _distance(scene, detection_distance)
    caps = _Capsules.from_arrays(names, segments, radii)
    return (
        *_obstacles(caps, scene, d),
        *_zones(caps, scene, d),
        *_self_indexed(caps, self_pairs, d),
    )
