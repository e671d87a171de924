"""The scene: the obstacles and protection zones around the robot.

A :class:`Scene` is immutable. It names the unnamed shapes (see
:mod:`qpslide.geometry`), checks that every label is unique, and precomputes the
arrays the proximity step needs every control tick: the obstacles' bounding spheres
(for culling) and the zones' face planes. All quantities are in the world frame
(robot base frame, z up), in metres.

A scene is a snapshot: its obstacles and zones may carry velocities (see
:mod:`qpslide.geometry`), which the rows anticipate, but nothing moves them. To
follow objects that move, hand the controller a new scene as they do
(``controller.step(..., scene=new_scene)``, or ``controller.scene = new_scene``
from a sensing thread); obstacles are followed by name from one scene to the
next (:meth:`qpslide.proximity.ProximityState.follow`).

A scene is safe to share between controllers and threads: nothing writes into it,
nor into what :mod:`qpslide.proximity` derives from it; what a query writes (coal's
results, link transforms, the temporal culling's bounds) belongs to the caller
(:class:`~qpslide.proximity.ProximityState`, one per controller).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterable, Iterator

import numpy as np

from qpslide.checks import positive, read_only
from qpslide.errors import InvalidInputError
from qpslide.geometry import Obstacle, Zone
from qpslide.point_cloud import PointCloud

Item = Obstacle | Zone | PointCloud


def _named(items: list[Item]) -> list[Item]:
    """Give every unnamed item the first free name ``"<prefix><i>"``, i = 0, 1, ..."""
    taken = {item.name for item in items if item.name is not None}
    counters: dict[str, int] = {}
    named = []
    for item in items:
        if item.name is None:
            index = counters.get(item.prefix, 0)
            while f"{item.prefix}{index}" in taken:
                index += 1
            counters[item.prefix] = index + 1
            taken.add(f"{item.prefix}{index}")
            if isinstance(item, PointCloud):  # (not a dataclass: nothing recomputed)
                item = item.renamed(f"{item.prefix}{index}")
            else:
                item = dataclasses.replace(item, name=f"{item.prefix}{index}")
        named.append(item)
    return named


def _check_unique(labels: list[str]) -> None:
    seen: set[str] = set()
    for label in labels:
        if label in seen:
            raise InvalidInputError(
                "items",
                f"the name {label!r} is used twice; give every obstacle, zone "
                "and zone face a unique name",
            )
        seen.add(label)


#: Default detection distance :math:`d_i` [m]: of a :class:`Scene` (proximity
#: queries without a distance) and of
#: :class:`~qpslide.controller.SlidingController` (obstacles, zones, self pairs,
#: the shoulder cylinder). 5 cm: half a second before contact at 0.1 m/s, a
#: joystick speed.
DETECTION_DISTANCE = 0.05


class Scene:
    """Obstacles and protection zones, validated and prepared for proximity queries.

    Args:
        items: Obstacles (:class:`~qpslide.geometry.Box`,
            :class:`~qpslide.geometry.ConvexPolyhedron`,
            :class:`~qpslide.geometry.Cylinder`, :class:`~qpslide.geometry.Sphere`)
            zones (:class:`~qpslide.geometry.HalfSpaceZone`,
            :class:`~qpslide.geometry.BoxZone`) and point clouds
            (:class:`~qpslide.point_cloud.PointCloud`), in any order. May be
            empty.
        detection_distance: Default detection distance ``d_i`` [m], > 0: a
            limitation is reported when its distance to a link is below it
            (default :data:`DETECTION_DISTANCE`, the controller's too).
        gjk_tolerance: Convergence tolerance of coal's GJK (separated shapes) [m],
            > 0. coal's default (1e-6) leaves errors up to ~1e-6 m on curved
            shapes; 1e-9 costs about the same.
        epa_tolerance: Tolerance of coal's EPA (penetration depth) [m], in
            [1e-7, 1e-2]. With coal 3.0.3, 1e-8 and below make EPA fail on some
            cylinder penetrations: it returns -DBL_MAX (caught and retried) or,
            worse, a silently too deep penetration (measured: 0.13 m for 0.11 m).

    Raises:
        InvalidInputError: ``items`` is not an iterable (a single item, a number),
            an item is not an obstacle or zone, two labels (names,
            or box-zone face labels) are equal, a number is not finite and > 0, or
            ``epa_tolerance`` is outside [1e-7, 1e-2].

    Iterating a scene yields its items (named) in the given order; ``len`` is their
    number; ``scene[name]`` returns the item of that name.

    Immutable, hence safe to share between controllers and threads (module
    docstring).
    """

    def __init__(
        self,
        items: Iterable[Item] = (),
        *,
        detection_distance: float = DETECTION_DISTANCE,
        gjk_tolerance: float = 1e-9,
        epa_tolerance: float = 1e-6,
    ) -> None:
        if isinstance(items, Obstacle | Zone | PointCloud):
            raise InvalidInputError(
                "items",
                f"got a single {type(items).__name__}; pass a list of obstacles "
                "and zones: Scene([item])",
            )
        try:
            items = list(items)
        except TypeError:
            raise InvalidInputError(
                "items",
                f"expected an iterable of qpslide.geometry obstacles and zones, got "
                f"{type(items).__name__} {items!r:.80}",
            ) from None
        for index, item in enumerate(items):
            if not isinstance(item, Obstacle | Zone | PointCloud):
                raise InvalidInputError(
                    "items",
                    f"item {index} is a {type(item).__name__}; pass "
                    "qpslide.geometry obstacles and zones and PointClouds only",
                )
        self._detection_distance = positive(
            "detection_distance", detection_distance, "m"
        )
        self._tolerances = (
            positive("gjk_tolerance", gjk_tolerance, "m"),
            positive("epa_tolerance", epa_tolerance, "m"),
        )
        if not 1e-7 <= self._tolerances[1] <= 1e-2:
            raise InvalidInputError(
                "epa_tolerance",
                f"must be in [1e-7, 1e-2] m, got {epa_tolerance}: coal's EPA gives "
                "wrong penetration depths below 1e-7; keep the default 1e-6",
            )
        self._items = tuple(_named(items))
        self._obstacles = tuple(i for i in self._items if isinstance(i, Obstacle))
        self._zones = tuple(i for i in self._items if isinstance(i, Zone))
        self._clouds = tuple(i for i in self._items if isinstance(i, PointCloud))
        faces = [label for zone in self._zones for label in zone.face_names]
        _check_unique(
            [i.name for i in self._obstacles]
            + [c.name for c in self._clouds]
            + faces
            + [z.name for z in self._zones if len(z.face_names) > 1]
        )
        self._by_name = {item.name: item for item in self._items}
        self._prepare_arrays(faces)

    def _prepare_arrays(self, faces: list[str]) -> None:
        centers = [o.bounding_center for o in self._obstacles]
        self._centers = read_only(np.array(centers, dtype=float).reshape(-1, 3))
        self._radii = read_only(
            np.array([o.bounding_radius for o in self._obstacles], dtype=float)
        )
        normals = [z.normals for z in self._zones]
        offsets = [z.offsets for z in self._zones]
        self._normals = read_only(
            np.concatenate(normals) if normals else np.zeros((0, 3))
        )
        self._offsets = read_only(np.concatenate(offsets) if offsets else np.zeros(0))
        self._face_names = tuple(faces)

    @property
    def items(self) -> tuple[Item, ...]:
        """All items, named, in the given order."""
        return self._items

    @property
    def obstacles(self) -> tuple[Obstacle, ...]:
        """The obstacles, in the given order (index k of the culling arrays)."""
        return self._obstacles

    @property
    def clouds(self) -> tuple[PointCloud, ...]:
        """The point clouds, in the given order (not among :attr:`obstacles`).

        Their proximity is computed in :mod:`qpslide.proximity.clouds`; their
        records are of kind ``"obstacle"`` like the obstacles'.
        """
        return self._clouds

    @property
    def zones(self) -> tuple[Zone, ...]:
        """The protection zones, in the given order."""
        return self._zones

    @property
    def detection_distance(self) -> float:
        """Default detection distance ``d_i`` [m]."""
        return self._detection_distance

    @property
    def gjk_tolerance(self) -> float:
        """GJK tolerance given to coal [m]."""
        return self._tolerances[0]

    @property
    def epa_tolerance(self) -> float:
        """EPA tolerance given to coal [m]."""
        return self._tolerances[1]

    @property
    def bounding_centers(self) -> np.ndarray:
        """Bounding sphere centers of the obstacles, world, shape (K, 3) [m]."""
        return self._centers

    @property
    def bounding_radii(self) -> np.ndarray:
        """Bounding sphere radii of the obstacles, shape (K,) [m]."""
        return self._radii

    @property
    def zone_normals(self) -> np.ndarray:
        """Unit inward normals of every zone face, world, shape (F, 3)."""
        return self._normals

    @property
    def zone_offsets(self) -> np.ndarray:
        """Plane offsets ``o_f``: face f is ``{x : n_f . x >= o_f}``, shape (F,) [m]."""
        return self._offsets

    @property
    def zone_face_names(self) -> tuple[str, ...]:
        """Label of every zone face, aligned with :attr:`zone_normals`."""
        return self._face_names

    def __iter__(self) -> Iterator[Item]:
        return iter(self._items)

    def __len__(self) -> int:
        return len(self._items)

    def __getitem__(self, name: str) -> Item:
        try:
            return self._by_name[name]
        except KeyError:
            raise KeyError(
                f"no item named {name!r} in the scene; names: "
                f"{', '.join(self._by_name)}"
            ) from None

    def __repr__(self) -> str:
        clouds = f"{len(self._clouds)} clouds, " if self._clouds else ""
        return (
            f"Scene({len(self._obstacles)} obstacles, {clouds}"
            f"{len(self._zones)} zones, "
            f"detection_distance={self._detection_distance})"
        )
