"""One call's link capsules as Python floats, the form every proximity query reads.

A capsule is its axis from ``p0`` to ``p1 = p0 + u`` and its radius ``r``, world
frame (robot base frame, z up) [m]; :class:`_Capsules` keeps them as tuples
``(x0, y0, z0, ux, uy, uz, r)``, checked once, built from ``Capsule`` objects or
straight from a kinematic state's arrays (the control tick's path).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from qpslide.capsule import Capsule
from qpslide.errors import InvalidInputError


def _clamp(value: float) -> float:
    """``value`` clamped to [0, 1] (a parameter along a capsule's axis)."""
    return 0.0 if value < 0.0 else 1.0 if value > 1.0 else value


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
