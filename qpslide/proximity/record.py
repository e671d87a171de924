"""The proximity record: a limitation near a link, how near, and how it moves.

Conventions (all checked by the tests):

* ``distance`` is signed [m]: negative means penetration (or being outside a zone).
* ``normal`` is a unit vector from the other object toward the link: to first order
  ``d(distance) = normal . (dp - dp_other)`` for small translations ``dp`` of the
  link and ``dp_other`` of the other object.
* ``point`` lies on the link capsule's surface, ``other_point`` on the other
  object's (obstacle, zone face plane, other capsule). Separated:
  ``point - other_point = distance * normal``; penetrating, they are the deepest
  points and ``other_point - point = -distance * normal`` (the separating move).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike

from qpslide.errors import InvalidInputError, QPSlideError

Kind = Literal["obstacle", "zone", "self"]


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
        _fill(self, link, other, kind, distance, coordinates, motion)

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
        _fill(record, link, other, kind, distance, coordinates, motion)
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


def _fill(
    record: Proximity,
    link: str,
    other: str,
    kind: Kind,
    distance: float,
    coordinates: tuple[float, ...],
    motion: tuple[float, ...] | None,
) -> None:
    """Set a new record's slots (its ``__setattr__`` refuses every assignment)."""
    put = object.__setattr__
    put(record, "link", link)
    put(record, "other", other)
    put(record, "kind", kind)
    put(record, "distance", distance)
    put(record, "coordinates", coordinates)
    put(record, "_arrays", None)
    put(record, "motion", motion)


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
