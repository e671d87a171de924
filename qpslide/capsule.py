"""The capsule: the shape qpslide gives every link of the robot.

A capsule is the set of points within ``radius`` of the segment ``[p0, p1]``. It is
the value that flows from kinematics (link capsules placed in the world) to
proximity (distances to obstacles and between links).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Capsule:
    """A segment swept by a sphere.

    Attributes:
        name: Name of the link the capsule covers (used in limitation labels).
        p0: First end of the axis segment, shape (3,) [m].
        p1: Second end of the axis segment, shape (3,) [m].
        radius: Sphere radius [m], > 0.

    The frame of ``p0`` and ``p1`` is given by whoever holds the capsule: a
    robot's link capsules are expressed in their parent joint's frame, the ones
    kinematics returns in the world (base) frame.
    """

    name: str
    p0: np.ndarray
    p1: np.ndarray
    radius: float

    @property
    def length(self) -> float:
        """Length of the axis segment [m]."""
        return float(np.linalg.norm(self.p1 - self.p0))
