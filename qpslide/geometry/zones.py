"""The protection zones of the robot's workspace: half-spaces and boxes to stay inside.

*Zones* (:class:`HalfSpaceZone`, :class:`BoxZone`) are regions the robot must stay
inside, expressed in the world frame (the robot base frame, z up) in metres,
immutable and checked at construction (:mod:`qpslide.geometry.fields`). A zone is
a set of faces ``{x : n_f . x >= o_f}`` (unit inward normal ``n_f``, offset
``o_f`` [m]); the signed distance of a point to face ``f`` is ``n_f . x - o_f``,
negative outside the allowed region. Each takes a velocity and an angular
velocity (:mod:`qpslide.geometry.motion`) and a name (:mod:`qpslide.geometry`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from qpslide.geometry.fields import box_fields, finite, read_only, shape_name, unit
from qpslide.geometry.motion import STILL, Moving, set_motion


class Zone(Moving):
    """Base of the protection zones: a set of faces ``{x : n_f . x >= o_f}``."""

    prefix: ClassVar[str] = "zone"
    name: str | None
    _faces: tuple[np.ndarray, np.ndarray]
    _suffixes: ClassVar[tuple[str, ...]] = ("",)

    @property
    def normals(self) -> np.ndarray:
        """Unit inward normals ``n_f`` (to the allowed side), world, shape (F, 3)."""
        return self._faces[0]

    @property
    def offsets(self) -> np.ndarray:
        """Offsets ``o_f = n_f . x_f`` of the face planes, shape (F,) [m]."""
        return self._faces[1]

    @property
    def face_names(self) -> tuple[str, ...]:
        """Label of each face: the zone's name, plus ``[+x]`` ... for a box zone."""
        return tuple(f"{self.name}{suffix}" for suffix in self._suffixes)


@dataclass(frozen=True, eq=False)
class HalfSpaceZone(Zone):
    """The robot must stay in ``{x : n . (x - point) >= 0}`` (the side ``n`` points to).

    Attributes:
        point: A point of the boundary plane, world, shape (3,) [m].
        normal: Normal toward the allowed side, shape (3,); normalised on
            construction.
        name: Label, or ``None`` to let the scene name it (prefix ``"halfspace"``).
        velocity: Velocity of the motion center, world, shape (3,) [m/s]
            (default zero; module docstring).
        angular_velocity: Angular velocity about the motion center, world,
            shape (3,) [rad/s] (default zero).
    """

    prefix: ClassVar[str] = "halfspace"
    point: np.ndarray
    normal: np.ndarray
    name: str | None = None
    velocity: np.ndarray = STILL  # type: ignore[assignment]
    angular_velocity: np.ndarray = STILL  # type: ignore[assignment]

    def __post_init__(self) -> None:
        point = finite("point", self.point, (3,))
        normal = unit("normal", self.normal)
        object.__setattr__(self, "point", point)
        object.__setattr__(self, "normal", normal)
        shape_name(self.name)
        offsets = read_only(np.array([normal @ point]))
        object.__setattr__(self, "_faces", (read_only(normal[None, :].copy()), offsets))
        set_motion(self, point)


@dataclass(frozen=True, eq=False)
class BoxZone(Zone):
    """The robot must stay INSIDE a box: the 6 half-spaces of its faces.

    Faces are ordered ``+x, -x, +y, -y, +z, -z`` (box axes) and labelled
    ``"<name>[+x]"`` ...; face ``+k`` has inward normal ``-R e_k`` and passes through
    ``center + (size_k / 2) R e_k``.

    Attributes:
        center: Box center, world, shape (3,) [m].
        size: FULL side lengths, shape (3,) [m], each > 0.
        rotation: World from box rotation, shape (3, 3); ``None`` = identity.
        name: Label, or ``None`` to let the scene name it (prefix ``"boxzone"``).
        velocity: Velocity of the motion center, world, shape (3,) [m/s]
            (default zero; module docstring).
        angular_velocity: Angular velocity about the motion center, world,
            shape (3,) [rad/s] (default zero).
    """

    prefix: ClassVar[str] = "boxzone"
    _suffixes: ClassVar[tuple[str, ...]] = (
        "[+x]",
        "[-x]",
        "[+y]",
        "[-y]",
        "[+z]",
        "[-z]",
    )
    center: np.ndarray
    size: np.ndarray
    rotation: np.ndarray | None = None
    name: str | None = None
    velocity: np.ndarray = STILL  # type: ignore[assignment]
    angular_velocity: np.ndarray = STILL  # type: ignore[assignment]

    def __post_init__(self) -> None:
        center, size, rotation = box_fields(self)
        axes = rotation.T  # row k = R e_k
        normals = np.repeat(axes, 2, axis=0) * np.tile([-1.0, 1.0], 3)[:, None]
        offsets = normals @ center - np.repeat(0.5 * size, 2)
        object.__setattr__(self, "_faces", (read_only(normals), read_only(offsets)))
        set_motion(self, center)


__all__ = ["BoxZone", "HalfSpaceZone", "Zone"]
