r"""The rigid motion of an obstacle or zone at the instant the scene describes.

Every obstacle and zone takes ``velocity`` [m/s] and ``angular_velocity``
[rad/s] (world frame, shape (3,), default zero). It turns about its
:attr:`~Moving.motion_center` (an obstacle's bounding-sphere center, which is its
own center for a box, a cylinder and a sphere, and the bounding-box center of a
polyhedron's points; a half-space zone's ``point``; a box zone's ``center``), so
a point :math:`p` of it moves at :math:`v + \omega \times (p - c)`
(:meth:`~Moving.point_velocity`). A shape is a snapshot: nothing moves it; a
caller that tracks a moving object hands the controller a new scene as it moves
(``controller.step(..., scene=new_scene)``), and the velocities let each tick
anticipate the motion until the next one.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from qpslide.checks import as_array
from qpslide.geometry.fields import finite, read_only

#: The default velocity and angular velocity: still.
STILL = (0.0, 0.0, 0.0)


def set_motion(item: object, center: np.ndarray) -> None:
    """Validate ``velocity`` and ``angular_velocity`` of an item; keep its motion.

    Stores the checked read-only arrays back on the (frozen) item, and
    ``_motion``: ``None`` for a still item, else the 9 floats ``(v, w, c)``
    (``c`` the motion center, shape (3,) [m]) that the proximity step hands to
    its records.
    """
    velocity = finite("velocity", item.velocity, (3,))  # type: ignore[attr-defined]
    spin = finite(
        "angular_velocity",
        item.angular_velocity,  # type: ignore[attr-defined]
        (3,),
    )
    object.__setattr__(item, "velocity", velocity)
    object.__setattr__(item, "angular_velocity", spin)
    moving = bool(velocity.any() or spin.any())
    motion = (*velocity.tolist(), *spin.tolist(), *center.tolist()) if moving else None
    object.__setattr__(item, "_motion", motion)
    object.__setattr__(item, "_center", read_only(np.array(center, dtype=float)))


class Moving:
    """What obstacles and zones share about their motion (module docstring)."""

    velocity: np.ndarray
    angular_velocity: np.ndarray
    _motion: tuple[float, ...] | None
    _center: np.ndarray

    @property
    def motion_center(self) -> np.ndarray:
        """The point ``c`` the item turns about, world, shape (3,) [m]."""
        return self._center

    @property
    def moving(self) -> bool:
        """Whether ``velocity`` or ``angular_velocity`` is not zero."""
        return self._motion is not None

    @property
    def motion(self) -> tuple[float, ...] | None:
        """``(v, w, c)`` as 9 floats, or ``None`` when still (the tick's lane)."""
        return self._motion

    def point_velocity(self, point: ArrayLike) -> np.ndarray:
        r"""Velocity of a point moving with the item, :math:`v + \omega \times (p - c)`.

        Args:
            point: The point, world, shape (3,) [m].

        Returns:
            Its velocity, world, shape (3,) [m/s].

        Raises:
            InvalidInputError: ``point`` is not 3 finite numbers.
        """
        p = as_array(point, "point", (3,))
        return self.velocity + np.cross(self.angular_velocity, p - self._center)

    @property
    def max_point_speed(self) -> float:
        r"""Largest speed of a point of the item [m/s]: :math:`|v| + |\omega| \rho`.

        :math:`\rho` the bounding radius of an obstacle; a zone's faces are
        unbounded, so a turning zone has no such bound (``inf``).
        """
        v = float(np.linalg.norm(self.velocity))
        w = float(np.linalg.norm(self.angular_velocity))
        if w == 0.0:
            return v
        radius = getattr(self, "bounding_radius", math.inf)
        return v + w * radius
