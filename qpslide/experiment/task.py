"""The task scene of the simulated experiment (in the spirit of the paper's Fig. 6).

All in ``jaco3``'s base frame (z up, the robot faces -y at home), metres.

* **Protected limitations** (known to the controller): a table top
  (:class:`~qpslide.geometry.HalfSpaceZone` at z = 0.05 m), a block and a
  triangular prism standing on it, a back wall in front of the robot, and a post
  behind the robot's elbow; plus, inside the controller, the joint limits and the
  elbow and shoulder singularities.
* **Unprotected obstacles**: four thin vertical cylinders the operator must
  avoid; the controller does not know them.
* **Way points** to cross in order. They are placed so that a straight path
  needs: sliding along the block's top face (W1), along the edge between the
  block and the table (W2), the elbow meeting the post while the hand is free and
  the forearm folding to joint 3's lower limit (W3, close to the base), then a
  long reach along the wall (W4). Which limitations really shaped each run is
  measured, not assumed: each trial's ``active_share`` (in the JSON) is the share
  of ticks in which the operator's command pushed into each kind of limitation.
  Measured: the block, the post, the table and joint 3's limit shape the runs;
  the singularities almost never do (a way point counts as crossed within 4 cm,
  and the stretched-arm band is only millimetres thick in reach).

The second task, :func:`singularity_task` (``qpslide experiment --task
singularities``), is laid out for them: a way point over the base on the far
side (the straight path crosses the shoulder singularity's band around joint
1's axis) and one a little beyond the arm's reach (the hand meets the elbow
singularity, the stretched arm, and slides along it). Its ``active_share``
shows both shaping the paths.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from qpslide.geometry import Box, ConvexPolyhedron, Cylinder, HalfSpaceZone
from qpslide.scene import Scene

#: A way point counts as crossed within this distance of the end-effector [m].
WAYPOINT_RADIUS = 0.04


@dataclass(frozen=True)
class Task:
    """The scene, the unprotected cylinders and the way points.

    Attributes:
        protected: The limitations the controller knows.
        unprotected: The cylinders only the operator knows.
        waypoints: Shape (W, 3) [m], in order.
        start_angles: Joint angles at the start, shape (3,) [rad].
        ignore: Proximity pairs the controller skips (the fixed base on the table).
    """

    protected: Scene
    unprotected: Scene
    waypoints: np.ndarray
    start_angles: np.ndarray
    ignore: tuple[tuple[str, str], ...]


def default_task() -> Task:
    """The built-in task used by ``qpslide experiment``."""
    prism = ConvexPolyhedron(
        vertices=[
            [-0.45, -0.55, 0.05],
            [-0.25, -0.55, 0.05],
            [-0.35, -0.55, 0.25],
            [-0.45, -0.35, 0.05],
            [-0.25, -0.35, 0.05],
            [-0.35, -0.35, 0.25],
        ],
        name="prism",
    )
    protected = Scene(
        [
            HalfSpaceZone(point=(0.0, 0.0, 0.05), normal=(0.0, 0.0, 1.0), name="table"),
            Box(center=(0.20, -0.60, 0.25), size=(0.20, 0.30, 0.40), name="block"),
            prism,
            Box(center=(0.0, -0.86, 0.50), size=(1.2, 0.06, 0.9), name="wall"),
            Box(center=(0.0, 0.17, 0.66), size=(0.5, 0.05, 0.3), name="post"),
        ],
        detection_distance=0.05,
    )
    unprotected = Scene(
        [
            Cylinder(center=(0.05, -0.45, 0.20), radius=0.015, height=0.30, name="c1"),
            Cylinder(center=(0.45, -0.25, 0.20), radius=0.015, height=0.30, name="c2"),
            Cylinder(center=(-0.10, -0.30, 0.20), radius=0.015, height=0.30, name="c3"),
            Cylinder(center=(-0.25, -0.70, 0.30), radius=0.015, height=0.50, name="c4"),
        ],
        detection_distance=0.05,
    )
    waypoints = np.array(
        [
            [0.20, -0.62, 0.62],  # W1: above the block, reached sliding on its top
            [0.44, -0.42, 0.17],  # W2: at the foot of the block, along block/table edge
            [0.01, -0.22, 0.20],  # W3: near the base: elbow to the post, joint 3
            [-0.30, -0.74, 0.68],  # W4: a long reach along the wall
        ]
    )
    ignore = (("j2s6s200_link_base", "*"), ("j2s6s200_link_1", "table"))
    return Task(
        protected, unprotected, waypoints, np.array([0.0, np.pi, np.pi / 2]), ignore
    )


def singularity_task() -> Task:
    """A second task, in which the paper's two singularities shape the paths.

    The same table (protected), no unprotected cylinder, and four way points:

    * S1, in front of the base, then S2, behind it: the straight line from S1 to
      S2 passes 5 cm from joint 1's axis, inside the shoulder singularity's
      detection band (the end-effector kept 0.11 m from the axis, detected from
      0.16 m), so the path must go round the axis;
    * S3, 3.8 cm *beyond* the arm's reach at the elbow singularity's detection
      edge (joint 3 at pi - 0.25 rad, 0.977 m from joint 2's axis), as a person
      reaching for something a little too far: the hand arrives on the stretched-
      arm limitation and must slide along it to come within the 4 cm of S3;
    * S4, back in, low in front on the left.
    """
    protected = Scene(
        [HalfSpaceZone(point=(0.0, 0.0, 0.05), normal=(0.0, 0.0, 1.0), name="table")],
        detection_distance=0.05,
    )
    shoulder = np.array([0.0, 0.0, 0.2755])  # joint 2's axis at joint 1's (jaco3)
    reach = np.array([0.9, -0.44, 0.0])
    reach = reach / np.linalg.norm(reach) * np.cos(0.2) + [0.0, 0.0, np.sin(0.2)]
    waypoints = np.array(
        [
            [0.12, -0.28, 0.75],  # S1: in front of the base, high
            [-0.02, 0.28, 0.75],  # S2: behind it: round joint 1's axis (shoulder)
            shoulder + (0.977 + 0.038) * reach,  # S3: just beyond reach (elbow)
            [-0.30, -0.50, 0.40],  # S4: back in, front left
        ]
    )
    return Task(
        protected,
        Scene([], detection_distance=0.05),
        waypoints,
        np.array([0.0, np.pi, np.pi / 2]),
        (("j2s6s200_link_base", "*"), ("j2s6s200_link_1", "table")),
    )


#: The tasks of ``qpslide experiment --task``.
TASKS = {"paper": default_task, "singularities": singularity_task}
