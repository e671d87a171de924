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
pair, built on first use and kept with the caller's state (see below), the capsule
first; coal's normal points from object 1 to object 2 and is negated. Before coal,
obstacles are culled: pair (capsule, obstacle) is dropped when ``dist(c, [p0, p1])
>= rho + r + d_i + 1e-6`` (bounding sphere ``c``, ``rho``), which implies a true
distance >= ``d_i``.
Zones and capsule pairs are computed in closed form. Point clouds
(:attr:`Scene.clouds <qpslide.scene.Scene.clouds>`) are not sent to coal: their
records, of kind ``"obstacle"`` and placed after the obstacles', come from
:mod:`qpslide.cloud_proximity` (exact distances to the occupied voxels, culled
through the caller's :class:`~qpslide.cloud_proximity.CloudTracker`).

What is safe to share. A :class:`~qpslide.scene.Scene`, and what this module
derives from it once (coal requests, the obstacles' placements, the culling
arrays: a cache per scene that is never written after it is built), is only
read: any number of callers and threads may query one scene at once. What the
queries write (coal's ``DistanceResult``, each link's coal capsule, transform
and ``ComputeDistance`` functor, the temporal culling's references and bounds)
belongs to the caller: :func:`obstacle_proximities`, :func:`zone_proximities`,
:func:`self_proximities` and :func:`proximities` make their own at every call;
:func:`segment_proximities` takes the caller's :class:`ProximityState` (one per
controller), which one thread at a time may use (a second one at the same
time gets :class:`~qpslide.errors.ConcurrentUseError`).

Temporal culling (the control tick's path, :func:`segment_proximities` with a
:class:`ProximityState`). Between two ticks a capsule moves little, so the lower
bounds above are not recomputed every tick. For each capsule the state keeps a
*reference* segment and, for every obstacle whose bound at the reference is below
``d_i + 1e-6 +`` :data:`BAND`, that bound. At a later call the capsule's
displacement is bounded by ``delta = max(|p0 - p0_ref|, |p1 - p1_ref|)``: every
point ``p0 + s u`` of the axis moves by ``(1 - s) dp0 + s dp1``, no longer than
``delta``, and the radius is the same, so no point of the capsule moved farther than
``delta`` and its distance to anything fixed fell by at most ``delta``. A pair is
then sent to coal only if ``bound - delta < d_i + 1e-6``; a capsule whose ``delta``
exceeds ``BAND`` (or whose radius or ``d_i`` changed) gets new bounds and a new
reference. Self pairs keep one bound each, ``dist - delta_i - delta_j`` at the time
it was computed, and are skipped while ``bound - delta_i - delta_j >= d_i + 1e-6``
(the triangle inequality of the displacement ``delta``). Both tests only drop pairs
that cannot be nearer than ``d_i``: the records are those of a fresh computation
(``tests/test_proximity.py`` checks it along moving capsules).

Across scenes (:meth:`ProximityState.follow`, a tracker's new scene each tick):
obstacles are matched by name. One moved rigidly by at most ``s`` keeps its
bounds, each lowered by ``s``, and the state's drift (the obstacles nobody kept
a bound of may have come nearer) grows by the largest ``s``: a capsule takes a
new reference once ``delta`` plus the drift since its reference exceeds
``BAND``. A renamed or removed obstacle is dropped; a new name or a changed
shape (a new point cloud) makes every capsule take a new reference
(``tests/test_moving.py`` checks the records against fresh ones over 300
scenes).
"""

from __future__ import annotations

import math
import threading
import weakref
from collections.abc import Iterable, Sequence
from typing import Literal

import coal
import numpy as np
from numpy.typing import ArrayLike

from qpslide._frozen import slot_filler
from qpslide.capsule import Capsule
from qpslide.checks import positive
from qpslide.cloud_proximity import CloudTracker, cloud_hits
from qpslide.errors import ConcurrentUseError, InvalidInputError, QPSlideError
from qpslide.geometry import (
    Box,
    ConvexPolyhedron,
    Cylinder,
    Obstacle,
    Sphere,
    frame_from_z,
)
from qpslide.scene import Scene

Kind = Literal["obstacle", "zone", "self"]
_SLACK = 1e-6  # [m] added to the culling reach: covers rounding of the expansion
_PYTHON_ZONES = 24  # up to this many (capsule, face) pairs, zones in Python floats
#: Up to this many (capsule, obstacle) pairs, the tick's bounds in Python floats.
_PYTHON_BOUNDS = 64
_ABSURD = 1e6  # [m] a coal distance at least this large (or NaN) is a failure
#: [m] How far a capsule may move before its obstacle bounds are recomputed.
BAND = 0.05
_BAND2 = BAND * BAND


class ProximityError(QPSlideError, RuntimeError):
    """coal failed to compute a distance, even with the fallback settings.

    The pair cannot be dropped silently (it may be in contact), so the tick fails.
    """


class Proximity:
    """A limitation near a link (see the module docstring for the conventions).

    Args:
        link: Name of the link capsule.
        other: Name of the obstacle, zone face (``"room[+x]"`` ...) or other capsule.
        kind: ``"obstacle"``, ``"zone"`` or ``"self"``.
        distance: Signed distance [m], negative = penetration.
        point: Witness point on the link capsule's surface, world, shape (3,) [m].
        other_point: Witness point on the other object, world, shape (3,) [m].
        normal: Unit vector from the other object toward the link, world, shape (3,).
        motion: The other object's motion, 9 finite floats ``(v, w, c)``, or
            ``None`` (still).

    Attributes:
        link, other, kind, distance, point, other_point, normal: As above; the
            arrays are read-only and the record is immutable.
        coordinates: ``point``, ``other_point`` and ``normal`` as 9 Python floats
            (what the control tick reads; the arrays are built on first use).
        motion: The other object's rigid motion ``(v, w, c)`` as 9 floats
            (velocity [m/s], angular velocity [rad/s], the center it turns
            about [m], world; :attr:`~qpslide.geometry.Obstacle.motion`), or
            ``None`` when it is still (and for self pairs, whose other link's
            motion the rows read from the kinematics).

    Raises:
        InvalidInputError: A value is not finite, a vector not of 3 numbers, or
            a normal not of unit length (within 1e-6).
    """

    __slots__ = (
        "_arrays",
        "coordinates",
        "distance",
        "kind",
        "link",
        "motion",
        "other",
    )

    link: str
    other: str
    kind: Kind
    distance: float
    coordinates: tuple[float, ...]

    def __init__(
        self,
        link: str,
        other: str,
        kind: Kind,
        distance: float,
        point: ArrayLike,
        other_point: ArrayLike,
        normal: ArrayLike,
        motion: ArrayLike | None = None,
    ) -> None:
        try:
            values = np.array((point, other_point, normal), dtype=float).reshape(9)
            distance = float(distance)  # type: ignore[arg-type]
        except (TypeError, ValueError, OverflowError):
            values, distance = np.full(9, np.nan), math.nan
        try:
            moving = None if motion is None else np.array(motion, float).reshape(9)
        except (TypeError, ValueError, OverflowError):
            moving = np.full(9, np.nan)
        if moving is not None and not np.isfinite(moving).all():
            raise InvalidInputError(
                "motion",
                f"expected None or 9 finite floats (velocity, angular velocity, "
                f"center) for link {link!r} / {other!r}, got {motion!r:.80}",
            )
        if not (math.isfinite(distance) and np.isfinite(values).all()):
            raise InvalidInputError(
                "proximity",
                "expected a finite distance [m] and finite 3-vectors point, "
                f"other_point and normal (link {link!r}, other {other!r}): a record "
                "with NaN would be ignored by the limitations",
            )
        coordinates = tuple(values.tolist())
        nx, ny, nz = coordinates[6:]
        if not abs(nx * nx + ny * ny + nz * nz - 1.0) <= 1e-6:
            raise InvalidInputError(
                "proximity",
                f"the normal of link {link!r} / {other!r} must be a unit vector, "
                f"got {coordinates[6:]}: a zero one would drop the limitation",
            )
        motion = None if moving is None else tuple(moving.tolist())
        _set(self, link, other, kind, distance, coordinates, None, motion)

    @classmethod
    def _of(
        cls,
        link: str,
        other: str,
        kind: Kind,
        distance: float,
        coordinates: tuple[float, ...],
        motion: tuple[float, ...] | None = None,
    ) -> Proximity:
        """A record from 9 floats (hot path, unchecked)."""
        record = cls.__new__(cls)
        _set(record, link, other, kind, distance, coordinates, None, motion)
        return record

    @property
    def other_velocity(self) -> np.ndarray:
        r"""Velocity of ``other_point`` moving with the other object [m/s].

        :math:`v + \omega \times (p' - c)` from :attr:`motion`, world, shape
        (3,); zero for a still object (and for a self pair).
        """
        return np.array(rigid_velocity(self.motion, self.coordinates[3:6]))

    @property
    def approach_speed(self) -> float:
        r"""How fast the other object comes at the link's point [m/s].

        :math:`n \cdot v_{P'}` (positive toward the link): the rate at which
        the distance falls while the link keeps still.
        """
        vx, vy, vz = rigid_velocity(self.motion, self.coordinates[3:6])
        nx, ny, nz = self.coordinates[6:]
        return nx * vx + ny * vy + nz * vz

    def _array(self, i: int) -> np.ndarray:
        arrays = self._arrays
        if arrays is None:
            arrays = np.array(self.coordinates).reshape(3, 3)
            arrays.setflags(write=False)
            object.__setattr__(self, "_arrays", arrays)
        return arrays[i]

    @property
    def point(self) -> np.ndarray:
        """Witness point on the link capsule, world, shape (3,) [m]."""
        return self._array(0)

    @property
    def other_point(self) -> np.ndarray:
        """Witness point on the other object, world, shape (3,) [m]."""
        return self._array(1)

    @property
    def normal(self) -> np.ndarray:
        """Unit vector from the other object toward the link, world, shape (3,)."""
        return self._array(2)

    def __setattr__(self, name: str, value: object) -> None:
        raise AttributeError(f"Proximity records are immutable (cannot set {name!r})")

    def __delattr__(self, name: str) -> None:
        raise AttributeError(
            f"Proximity records are immutable (cannot delete {name!r})"
        )

    def __reduce__(self) -> tuple[object, tuple[object, ...]]:
        """Pickle, copy and deepcopy through :meth:`_of` (the record is immutable)."""
        return (
            Proximity._of,
            (
                self.link,
                self.other,
                self.kind,
                self.distance,
                self.coordinates,
                self.motion,
            ),
        )

    def __repr__(self) -> str:
        return (
            f"Proximity(link={self.link!r}, other={self.other!r}, kind={self.kind!r}, "
            f"distance={self.distance!r}, point={self.point!r}, "
            f"other_point={self.other_point!r}, normal={self.normal!r}"
            + ("" if self.motion is None else f", motion={self.motion!r}")
            + ")"
        )


#: Fills a new record's slots (its ``__setattr__`` refuses every assignment).
_set = slot_filler(
    Proximity,
    ("link", "other", "kind", "distance", "coordinates", "_arrays", "motion"),
)


def rigid_velocity(
    motion: Sequence[float] | None, point: Sequence[float]
) -> tuple[float, float, float]:
    r"""Velocity of ``point`` moving rigidly: :math:`v + \omega \times (p - c)`.

    Args:
        motion: ``(v, w, c)``, 9 floats (:attr:`Proximity.motion`), or ``None``
            (still: zero).
        point: 3 floats, world [m].

    Returns:
        3 floats [m/s].
    """
    if motion is None:
        return 0.0, 0.0, 0.0
    vx, vy, vz, wx, wy, wz, cx, cy, cz = motion
    rx, ry, rz = point[0] - cx, point[1] - cy, point[2] - cz
    return (
        vx + wy * rz - wz * ry,
        vy + wz * rx - wx * rz,
        vz + wx * ry - wy * rx,
    )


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
            segments: Axis ends, world, shape (K, 2, 3) [m], or K tuples
                ``(x0, y0, z0, x1, y1, z1)`` (``KinematicState.segments``).
            radii: Radii, shape (K,) [m] (array or floats).

        Raises:
            InvalidInputError: A coordinate or radius is not finite, or a radius
                is not > 0 (the checks of the ``Capsule`` path).
        """
        if len(set(names)) != len(names):  # the temporal culling keys on them
            raise InvalidInputError("capsules", f"names must be unique: {names}")
        caps = cls.__new__(cls)
        caps.names = names
        if isinstance(segments, np.ndarray):
            ends = segments.reshape(-1, 6).tolist()
        else:
            ends = segments
        rs = radii.tolist() if isinstance(radii, np.ndarray) else list(radii)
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

    def zone_rows(self) -> np.ndarray:
        """Rows ``[p0, 1, -r]`` (M of them), then ``[p1, 1, -r]``: shape (2M, 5)."""
        first, second = [], []
        for x, y, z, ux, uy, uz, r in self.data:
            first += (x, y, z, 1.0, -r)
            second += (x + ux, y + uy, z + uz, 1.0, -r)
        return np.array(first + second).reshape(-1, 5)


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


class _SceneCache:
    """What the proximity step derives from one scene: never written after ``__init__``.

    coal requests (only read by coal's queries), the obstacles' placements and the
    culling matrices (read-only arrays, tuples). Nothing here changes from one
    call to the next, so one cache serves every caller and thread at once; what
    does change lives in a :class:`ProximityState`.
    """

    __slots__ = (
        "bound_data",
        "box_axes",
        "box_centers",
        "box_half",
        "box_index",
        "centers",
        "fallback",
        "placements",
        "request",
        "rho",
        "zone",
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
        # The same as floats, one entry per obstacle: (c, rho, box), box =
        # (axis rows, center, half sizes) as 15 floats, or None.
        box_of = dict(
            zip(
                boxes,
                map(
                    tuple,
                    np.hstack(
                        [box_axes.reshape(-1, 9), box_centers, box_half]
                    ).tolist(),
                ),
                strict=True,
            )
        )
        put(
            self,
            "bound_data",
            tuple(
                (*center, radius, box_of.get(k))
                for k, (center, radius) in enumerate(
                    zip(c.tolist(), rho.tolist(), strict=True)
                )
            ),
        )
        # Columns [n, -o, 1]: with zone_rows, n.p - o - r, shape (5, F).
        zone = np.vstack(
            [
                scene.zone_normals.T,
                -scene.zone_offsets,
                np.ones_like(scene.zone_offsets),
            ]
        )
        zone.setflags(write=False)
        put(self, "zone", zone)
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


class ProximityState:
    """What the control tick's proximity step keeps between calls, for one caller.

    :func:`segment_proximities` reuses, from one call to the next, coal objects
    that it writes at every query (a ``DistanceResult``, one capsule geometry,
    transform and ``ComputeDistance`` functor per link) and the temporal
    culling's references and bounds (module docstring). Those are mutable, so
    they live here, on the caller's side, never with the shared
    :class:`~qpslide.scene.Scene`: each :class:`~qpslide.SlidingController`
    creates its own. A scene, and what the module derives from it, is only read,
    so any number of states (controllers, threads) may use one scene at once.

    A state is for one caller at a time: a call that finds the state in use by
    another thread raises :class:`~qpslide.errors.ConcurrentUseError` instead of
    mixing the two calls' data. Use one state per thread.

    Args:
        scene: The scene the state serves first (its culling bounds index the
            scene's obstacles); given another one, :func:`segment_proximities`
            makes the state :meth:`follow` it.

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
        self.clouds = CloudTracker()  # the point clouds' culling (their module)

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


def sphere_gap(
    segments: Sequence[Sequence[float]],
    radii: Sequence[float],
    center: Sequence[float],
    radius: float,
) -> float:
    """A lower bound [m] of the distance of capsules to a ball.

    The ball is an obstacle's bounding sphere (center ``c``, radius ``rho``):
    the smallest ``|c - s| - rho - r`` over the capsules, ``s`` the axis point
    nearest ``c``.

    Args:
        segments: Axis ends ``(x0, y0, z0, x1, y1, z1)`` [m], world.
        radii: Capsule radii [m], one a segment.
        center: The ball's center, 3 floats [m].
        radius: Its radius [m].
    """
    cx, cy, cz = center
    out = math.inf
    for (x0, y0, z0, x1, y1, z1), r in zip(segments, radii, strict=True):
        ux, uy, uz = x1 - x0, y1 - y0, z1 - z0
        uu = ux * ux + uy * uy + uz * uz
        t = ((cx - x0) * ux + (cy - y0) * uy + (cz - z0) * uz) / uu if uu else 0.0
        t = _clamp(t)
        gap = math.dist((x0 + t * ux, y0 + t * uy, z0 + t * uz), (cx, cy, cz))
        out = min(out, gap - radius - r)
    return out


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


class _Tracker:
    """Reference segments and bounds of the temporal culling (module docstring).

    Attributes:
        reach: ``d_i + 1e-6`` the bounds were kept for [m]; another one resets.
        refs: Capsule name -> ``((x0, y0, z0, x1, y1, z1), r, epoch, drift)``
            at its reference; ``epoch`` counts the references taken, ``drift``
            is :attr:`drift` then.
        drift: How far [m] the obstacles have moved, at most, summed over the
            scenes :meth:`ProximityState.follow` took (each adds its largest
            obstacle displacement): a capsule takes a new reference once its
            own ``delta`` plus the drift since its reference exceeds
            :data:`BAND`.
        near: Capsule name -> ``[[k, bound, anchor], ...]``: the obstacles
            whose lower bound at the reference is below ``reach + BAND`` [m]
            (``anchor = None``); a coal query replaces ``bound`` by its distance
            and ``anchor`` by the segment it was measured at.
        pairs: ``(name_i, name_j)`` -> ``(dist - delta_i - delta_j, epoch_i,
            epoch_j)`` when computed; valid while both epochs are current.
    """

    __slots__ = ("drift", "epoch", "near", "pairs", "reach", "refs")

    def __init__(self) -> None:
        self.reset(math.nan)

    def reset(self, reach: float) -> None:
        """Forget every reference and bound; keep bounds for ``reach`` from now on."""
        self.reach = reach
        self.epoch = 0
        self.refs: dict[str, tuple[tuple[float, ...], float, int, float]] = {}
        self.drift = 0.0
        self.near: dict[str, list[list]] = {}
        self.pairs: dict[tuple[str, str], tuple[float, float, float]] = {}

    def update(
        self, caps: _Capsules, cache: _SceneCache, reach: float
    ) -> tuple[list[float], list[float]]:
        """``delta`` and reference epoch of every capsule (new references taken).

        A new reference (``delta = 0``, new obstacle bounds) is taken for a
        capsule seen for the first time, with another radius, or that moved
        farther than :data:`BAND`.
        """
        if reach != self.reach:
            self.reset(reach)
        refs, deltas, epochs, stale = self.refs, [], [], []
        get, sqrt, names = refs.get, math.sqrt, caps.names
        for m, data in enumerate(caps.data):
            name = names[m]
            ref = get(name)
            if ref is not None and ref[1] == data[6]:
                e = _moved2(data, ref[0])
                if e <= _BAND2:
                    delta = sqrt(e)
                    if delta + self.drift - ref[3] <= BAND:
                        deltas.append(delta)
                        epochs.append(ref[2])
                        continue
            self.epoch += 1
            x, y, z, ux, uy, uz, r = data
            refs[name] = ((x, y, z, x + ux, y + uy, z + uz), r, self.epoch, self.drift)
            deltas.append(0.0)
            epochs.append(self.epoch)
            stale.append(m)
        if stale:
            keep = reach + BAND
            if not cache.placements:
                rows = []
            elif len(stale) * len(cache.placements) <= _PYTHON_BOUNDS:
                rows = _lower_bounds_python(caps, cache, stale)
            else:
                rows = lower_bounds(caps, cache, stale).tolist()
            for i, m in enumerate(stale):
                row = rows[i] if rows else ()
                self.near[caps.names[m]] = [
                    [k, b, None] for k, b in enumerate(row) if b < keep
                ]
        return deltas, epochs


def lower_bounds(
    caps: _Capsules, cache: _SceneCache, which: Sequence[int]
) -> np.ndarray:
    r"""Lower bounds of the distances of capsules ``which`` to every obstacle [m].

    ``bound[i, k] = max(|c_k - s_i| - rho_k, g_ik) - r_i``: the distance from the
    obstacle's bounding sphere (center ``c_k``, radius ``rho_k``) to the nearest
    axis point ``s_i``, and for a box the separating-axis gap ``g_ik``: with the
    ends' projections ``P0, P1`` on a box axis ``w`` relative to the center and
    the half size ``h``, the axis and the box are at least ``max(min(P0, P1) -
    h, -max(P0, P1) - h)`` apart; ``g`` is the largest over the three axes.

    Returns:
        Shape (len(which), K).
    """
    data = np.array([caps.data[m] for m in which], dtype=float).reshape(-1, 7)
    p0, u, r = data[:, :3], data[:, 3:6], data[:, 6]
    uu = np.einsum("ij,ij->i", u, u)
    w = cache.centers[None, :, :] - p0[:, None, :]  # (M, K, 3)
    inv = np.where(uu > 1e-24, 1.0 / np.maximum(uu, 1e-300), 0.0)
    t = np.clip(np.einsum("mkj,mj->mk", w, u) * inv[:, None], 0.0, 1.0)
    gap = w - t[:, :, None] * u[:, None, :]
    bound = np.sqrt(np.einsum("mkj,mkj->mk", gap, gap)) - cache.rho[None, :]
    if cache.box_index.size:
        ends = np.stack([p0, p0 + u])  # (2, M, 3)
        rel = ends[:, :, None, :] - cache.box_centers[None, None, :, :]
        proj = np.einsum("emkj,kaj->emka", rel, cache.box_axes)  # (2, M, B, 3)
        half = cache.box_half[None, :, :]
        slab = np.maximum(proj.min(axis=0) - half, -proj.max(axis=0) - half)
        bound[:, cache.box_index] = np.maximum(
            bound[:, cache.box_index], slab.max(axis=2)
        )
    return bound - r[:, None]


def _lower_bounds_python(
    caps: _Capsules, cache: _SceneCache, which: Sequence[int]
) -> list[list[float]]:
    """:func:`lower_bounds` on Python floats (few pairs: numpy's calls cost more).

    The same formulas; the sums may round in another order (~1e-16 m), which
    the culling's ``_SLACK`` covers.
    """
    out = []
    sqrt = math.sqrt
    for m in which:
        x, y, z, ux, uy, uz, r = caps.data[m]
        uu = ux * ux + uy * uy + uz * uz
        inv = 1.0 / uu if uu > 1e-24 else 0.0
        ex, ey, ez = x + ux, y + uy, z + uz
        row = []
        for cx, cy, cz, rho, box in cache.bound_data:
            wx, wy, wz = cx - x, cy - y, cz - z
            t = (wx * ux + wy * uy + wz * uz) * inv
            t = 0.0 if t < 0.0 else 1.0 if t > 1.0 else t
            gx, gy, gz = wx - t * ux, wy - t * uy, wz - t * uz
            bound = sqrt(gx * gx + gy * gy + gz * gz) - rho
            if box is not None:
                bx, by, bz, h0, h1, h2 = box[9:]
                for a, h in ((0, h0), (3, h1), (6, h2)):
                    ax, ay, az = box[a], box[a + 1], box[a + 2]
                    p0 = (x - bx) * ax + (y - by) * ay + (z - bz) * az
                    p1 = (ex - bx) * ax + (ey - by) * ay + (ez - bz) * az
                    lo, hi = (p0, p1) if p0 < p1 else (p1, p0)
                    gap = lo - h if lo - h > -hi - h else -hi - h
                    if gap > bound:
                        bound = gap
            row.append(bound - r)
        out.append(row)
    return out


def _near_obstacles(
    caps: _Capsules, tracker: _Tracker, deltas: Sequence[float], reach: float
) -> list[tuple[int, int, list]]:
    """Pairs ``(m, k, entry)`` the temporal culling sends to coal, by capsule.

    ``entry`` is the pair's ``[k, bound, anchor]`` in ``tracker.near``:
    ``anchor = None`` for a bound taken at the reference (the capsule has moved
    by at most ``delta`` since), else the segment at which coal measured
    ``bound`` (the displacement is then measured from it: tighter).
    :func:`_obstacles` updates the entries it queries.
    """
    near, pairs = tracker.near, []
    for m, (name, delta) in enumerate(zip(caps.names, deltas, strict=True)):
        entries = near[name]
        if not entries:
            continue
        seen, moved = None, 0.0
        for entry in entries:
            anchor = entry[2]
            if anchor is None:
                if entry[1] - delta < reach:
                    pairs.append((m, entry[0], entry))
                continue
            if anchor is not seen:
                seen, moved = anchor, math.sqrt(_moved2(caps.data[m], anchor))
            if entry[1] - moved < reach:
                pairs.append((m, entry[0], entry))
    return pairs


def _moved2(data: Sequence[float], anchor: Sequence[float]) -> float:
    """``max(|p0 - a0|, |p1 - a1|)^2`` of capsule ``data`` from segment ``anchor``."""
    x, y, z, ux, uy, uz, _ = data
    x0, y0, z0, x1, y1, z1 = anchor
    a, b, c = x - x0, y - y0, z - z0
    e0 = a * a + b * b + c * c
    a, b, c = x + ux - x1, y + uy - y1, z + uz - z1
    e1 = a * a + b * b + c * c
    return e0 if e0 > e1 else e1


def _self_tracked(
    caps: _Capsules,
    pairs: Sequence[tuple[int, int]],
    d: float,
    tracker: _Tracker,
    deltas: Sequence[float],
    epochs: Sequence[float],
    allowances: Sequence[float] = (),
) -> list[Proximity]:
    """:func:`_self_indexed` with the temporal culling of self pairs.

    ``allowances`` [m], one per pair (none: zeros), see :func:`_self_pair`.
    """
    reach, names, bounds, records = d + _SLACK, caps.names, tracker.pairs, []
    allow = allowances or (0.0,) * len(pairs)
    for (i, j), allowance in zip(pairs, allow, strict=True):
        key = (names[i], names[j])
        di, dj = deltas[i], deltas[j]
        kept = bounds.get(key)
        if (
            kept is not None
            and kept[1] == epochs[i]
            and kept[2] == epochs[j]
            and kept[0] - di - dj >= reach
        ):
            continue
        distance, record = _self_pair(caps, i, j, d, allowance)
        bounds[key] = (distance - di - dj, epochs[i], epochs[j])
        if record is not None:
            records.append(record)
    return records


def _request(gjk_tolerance: float, epa_tolerance: float) -> coal.DistanceRequest:
    request = coal.DistanceRequest()
    request.enable_signed_distance = True
    request.gjk_tolerance = gjk_tolerance
    request.epa_tolerance = epa_tolerance
    return request


#: Scene -> its immutable :class:`_SceneCache`, built on first use.
_CACHES: weakref.WeakKeyDictionary[Scene, _SceneCache] = weakref.WeakKeyDictionary()
_CACHES_LOCK = threading.Lock()  # one cache per scene, even if two threads ask


def _cache(scene: Scene) -> _SceneCache:
    cache = _CACHES.get(scene)
    if cache is None:
        with _CACHES_LOCK:
            cache = _CACHES.get(scene)
            if cache is None:
                cache = _CACHES[scene] = _SceneCache(scene)
    return cache


def _distance(scene: Scene, value: float | None) -> float:
    if not isinstance(scene, Scene):
        raise InvalidInputError(
            "scene", f"expected a qpslide Scene, got {type(scene).__name__}"
        )
    if value is None:
        return scene.detection_distance
    return positive("detection_distance", value, "m")


def cull(caps: _Capsules, cache: _SceneCache, d: float) -> list[tuple[int, int]]:
    """Capsule-obstacle pairs ``(m, k)`` whose :func:`lower_bounds` is below reach.

    A pair whose bound is ``>= d + 1e-6`` cannot give a record (distance < ``d``),
    so dropping it before coal changes no result.

    Returns:
        The kept pairs, sorted by capsule then obstacle.
    """
    if not caps.data or not cache.placements:
        return []
    bounds = lower_bounds(caps, cache, range(len(caps.data)))
    ms, ks = np.nonzero(bounds < d + _SLACK)
    return list(zip(ms.tolist(), ks.tolist(), strict=True))


def _obstacles(
    caps: _Capsules,
    state: ProximityState,
    d: float,
    tracked: Sequence[tuple[int, int, list]] | None = None,
) -> list[Proximity]:
    """Records of the pairs :func:`cull` keeps, or of ``tracked``.

    ``tracked``: the pairs of :func:`_near_obstacles`, whose entries each query
    updates (its distance, at the capsule's current segment). coal writes into
    ``state``'s objects only.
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


# --- point clouds (qpslide.cloud_proximity computes, this wraps the records) ---


def _clouds(
    caps: _Capsules, scene: Scene, d: float, tracker: CloudTracker | None = None
) -> list[Proximity]:
    """Records of kind ``"obstacle"`` of the scene's point clouds.

    A moving cloud's records carry its motion (``(v, w, c)``), as a moving
    primitive's do.
    """
    if not scene.clouds or not caps.names:
        return []
    names = caps.names
    motions = {cloud.name: cloud.motion for cloud in scene.clouds}
    return [
        Proximity._of(
            names[m], cloud, "obstacle", distance, coordinates, motions[cloud]
        )
        for m, cloud, distance, coordinates in cloud_hits(
            caps.data, names, scene.clouds, d, tracker
        )
    ]


# --- end of point clouds ---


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
    coordinates = (*point, x - h * nx, y - h * ny, z - h * nz, nx, ny, nz)
    name = scene.zone_face_names[f]
    motion = cache.zone_motions[f]
    return Proximity._of(caps.names[m], name, "zone", d0, coordinates, motion)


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
    return _self_pair(caps, i, j, d)[1]


def _self_pair(
    caps: _Capsules, i: int, j: int, d: float, allowance: float = 0.0
) -> tuple[float, Proximity | None]:
    """``(lower bound of the distance, record or None)`` of capsules i and j [m].

    The bound is the distance itself when the closed form ran, else the cheap
    bound that skipped it (>= ``d``). A pair's ``allowance`` [m] (its
    :attr:`~qpslide.self_collision.PairSelection.allowances`) is taken off
    capsule j's radius: the record is that of the thinner capsule, its distance
    ``allowance`` more, its other point that far inside capsule j.
    """
    px, py, pz, ux, uy, uz, ri = caps.data[i]
    qx, qy, qz, vx, vy, vz, rj = caps.data[j]
    rj -= allowance
    # |a - b| >= |mid_i - mid_j| - L_i / 2 - L_j / 2: a pair that far apart
    # cannot be nearer than d (the slack covers rounding), skip the closed form.
    mx = px - qx + 0.5 * (ux - vx)
    my = py - qy + 0.5 * (uy - vy)
    mz = pz - qz + 0.5 * (uz - vz)
    half_i = 0.5 * math.sqrt(ux * ux + uy * uy + uz * uz)
    half_j = 0.5 * math.sqrt(vx * vx + vy * vy + vz * vz)
    reach = half_i + half_j + ri + rj + d + _SLACK
    if reach > 0.0 and mx * mx + my * my + mz * mz >= reach * reach:
        return math.sqrt(mx * mx + my * my + mz * mz) - half_i - half_j - ri - rj, None
    # (scalars, not tuples and generators: the same operations, ~1 us less a
    # computed pair, of which the UR5 has ~6 a tick)
    s, t = segment_parameters((px, py, pz), (ux, uy, uz), (qx, qy, qz), (vx, vy, vz))
    ax, ay, az = px + s * ux, py + s * uy, pz + s * uz
    bx, by, bz = qx + t * vx, qy + t * vy, qz + t * vz
    gx, gy, gz = ax - bx, ay - by, az - bz
    axes_distance = math.hypot(gx, gy, gz)
    distance = axes_distance - ri - rj
    if not distance < d:
        return distance, None
    if axes_distance > 1e-12:
        nx, ny, nz = gx / axes_distance, gy / axes_distance, gz / axes_distance
    else:  # the axes meet: a unit normal of both axes, arbitrary sign
        nx, ny, nz = _perpendicular((ux, uy, uz), (vx, vy, vz))
    coordinates = (
        ax - ri * nx,
        ay - ri * ny,
        az - ri * nz,
        bx + rj * nx,
        by + rj * ny,
        bz + rj * nz,
        nx,
        ny,
        nz,
    )
    return distance, Proximity._of(
        caps.names[i], caps.names[j], "self", distance, coordinates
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
    d = positive("detection_distance", detection_distance, "m")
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
        *_obstacles(caps, ProximityState(scene), d),
        *_clouds(caps, scene, d),
        *_zones(caps, scene, d),
        *_self(caps, self_pairs, d),
    )


def segment_proximities(
    names: tuple[str, ...],
    segments: np.ndarray | Sequence[Sequence[float]],
    radii: np.ndarray | Sequence[float],
    scene: Scene,
    detection_distance: float | None = None,
    self_pairs: Sequence[tuple[int, int]] = (),
    state: ProximityState | None = None,
    self_allowances: Sequence[float] = (),
) -> tuple[Proximity, ...]:
    """:func:`proximities` of capsules given as arrays (the control tick's path).

    The same records, in the same order, as :func:`proximities` on the
    ``Capsule`` objects of these arrays, without building them. With a
    ``state``, the temporal culling (module docstring) skips the pairs that
    cannot have come within ``d_i`` since the state's previous call, and the
    coal objects are reused; without one, every call starts afresh (the same
    records, more work).

    Args:
        names: Unique capsule names, length K.
        segments: Axis ends in the world frame, ``[k, 0] = p0``, ``[k, 1] = p1``,
            shape (K, 2, 3) [m] (``KinematicState.capsule_segments_world``), or
            K tuples ``(x0, y0, z0, x1, y1, z1)`` (``KinematicState.segments``).
        radii: Radii, shape (K,) [m] (array or floats).
        scene: The scene (only read: safe to share between callers and threads).
        detection_distance: ``d_i`` [m], > 0; ``None`` = the scene's.
        self_pairs: Index pairs into ``names`` (:func:`self_pair_indices`).
        state: The caller's :class:`ProximityState` (one per controller, used
            by one thread at a time), or ``None``. A state of another scene
            first follows this one (:meth:`ProximityState.follow`: bounds and
            coal objects kept by obstacle name where they still hold).
        self_allowances: [m] One per self pair, taken off the second capsule's
            radius for that pair only (``robot.pair_selection.allowances``);
            empty: none.

    Returns:
        The records.

    Raises:
        InvalidInputError: Bad capsule arrays, scene, detection distance, or a
            ``state`` that is not a :class:`ProximityState`.
        ConcurrentUseError: ``state`` is in use by another call (another
            thread) right now.
    """
    d = _distance(scene, detection_distance)
    if state is None:
        state = ProximityState(scene)
    elif not isinstance(state, ProximityState):
        raise InvalidInputError(
            "state", f"expected a ProximityState (or None), got {state!r:.80}"
        )
    lock = state._lock
    if not lock.acquire(False):
        raise ConcurrentUseError(
            "ProximityState",
            "this proximity state (and its controller) is in use by another "
            "thread: give every thread its own controller (or ProximityState); "
            "they may share the Scene and the Robot",
        )
    try:
        if state.scene is not scene:
            state.follow(scene)  # (under the lock: no other call sees it half done)
        caps = _Capsules.from_arrays(names, segments, radii)
        tracker, reach = state.tracker, d + _SLACK
        deltas, epochs = tracker.update(caps, state._cache, reach)
        pairs = _near_obstacles(caps, tracker, deltas, reach)
        return (
            *_obstacles(caps, state, d, pairs),
            *_clouds(caps, scene, d, state.clouds),
            *_zones(caps, scene, d),
            *_self_tracked(
                caps, self_pairs, d, tracker, deltas, epochs, self_allowances
            ),
        )
    finally:
        lock.release()
