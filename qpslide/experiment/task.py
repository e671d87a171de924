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

**Other robots** (``qpslide experiment --robot jaco6|panda``, :data:`ROBOTS`).
The same scene is placed in each robot's base frame by one rigid motion of the
whole task (:class:`Placement`, :data:`PLACEMENTS`): every obstacle, zone,
cylinder and way point moved together, so the layout above is kept (the
block top, the block/table edge, the post behind the elbow, the reach along the
wall); nothing is moved on its own and no way point needed adapting (each is
reachable within the joint limits, checked by a test). What shapes the runs is
measured, as for jaco3 (``active_share``; 13 participants, seed 0, ``slide``):
on jaco6 the block (every trial, 24 % of the ticks), the table, the wall and
the joint-5 range, but the post almost never (1 trial of 26): its wrist brings
the hand to W3 without the elbow reaching back to the post.

=======  ===============================  ===================================
robot    placement (x_robot = R x + t)    start angles [rad]
=======  ===============================  ===================================
jaco3    identity                         (0, π, π/2)
jaco6    identity (jaco3's base frame:    (0, π, π/2, 0, π, 0): jaco3's start,
         the same URDF)                   the wrist straight as jaco3 locks it
panda    R = R_z(+π/2) (jaco3's front,    PANDA_START_ANGLES: the hand at the
         -y, becomes the Panda's +x),     placed jaco3 start point, 1 cm off,
         t = 0                            the elbow 6.7 cm in front of the post
=======  ===============================  ===================================

jaco6's wrist self pairs ``link_3/link_5`` and ``link_4/link_6`` (chosen by
:mod:`qpslide.self_collision`) are 4.3 and 4.9 cm apart at every joint-5 angle
in [1.5, 4.8] rad: always inside the 5 cm detection distance, so with the
paper's activation they would forbid half the wrist's motions at every tick
(measured: all three slide trials tried timed out at W4). The experiment drops
them (:data:`DROPPED_SELF_PAIRS`) and narrows joint 5 to [1.2, 5.1] rad
(:data:`JOINT_RANGES`, rows like the joint limits'), within which they cannot
meet (swept over joints 4-6: 3.3 and 3.8 cm at least; a test checks it); they
meet only with the hand folded back, joint 5 near its URDF limits (0.52, 5.76).

The Panda does not start at its home: there its elbow (links 3-4, behind the
shoulder) is where the placed post stands. Its start keeps the elbow forward of
the post (6.7 cm: outside the 5 cm detection), the hand tilted 0.3 rad from
pointing down, every joint 0.3 rad or more inside its limits. jaco3's elbow and
shoulder singularity rows have no equivalent to carry over: the other arms get
the controller's own singularity limitation (the smallest singular value of the
task Jacobian). The proximity pairs skipped are each robot's base link with
everything, and its first link with the table (it turns about the vertical
axis: its height above the table never changes), as for jaco3.

The second task, :func:`singularity_task` (``qpslide experiment --task
singularities``), is laid out for them: a way point over the base on the far
side (the straight path crosses the shoulder singularity's band around joint
1's axis) and one a little beyond the arm's reach (the hand meets the elbow
singularity, the stretched arm, and slides along it). Its ``active_share``
shows both shaping the paths.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from qpslide.errors import InvalidInputError
from qpslide.experiment.moving import BOX_TRAVEL, MovingBox
from qpslide.geometry import Box, ConvexPolyhedron, Cylinder, HalfSpaceZone
from qpslide.scene import Scene

#: A way point counts as crossed within this distance of the end-effector [m].
WAYPOINT_RADIUS = 0.04
#: The robots of ``qpslide experiment --robot`` (:mod:`qpslide.robots` factories).
ROBOTS = ("jaco3", "jaco6", "panda")
#: The Panda's start [rad] (joints 1-7), see the module docstring.
PANDA_START_ANGLES = (0.0, 0.06, 0.0, -1.138, 0.0, 1.497, 0.25 * math.pi)
#: Start angles of each robot [rad], shape (nv,) each.
START_ANGLES: dict[str, tuple[float, ...]] = {
    "jaco3": (0.0, math.pi, 0.5 * math.pi),
    "jaco6": (0.0, math.pi, 0.5 * math.pi, 0.0, math.pi, 0.0),
    "panda": PANDA_START_ANGLES,
}
#: Self pairs the experiment leaves out, replaced by :data:`JOINT_RANGES`.
DROPPED_SELF_PAIRS: dict[str, tuple[tuple[str, str], ...]] = {
    "jaco6": (
        ("j2s6s200_link_3", "j2s6s200_link_5"),
        ("j2s6s200_link_4", "j2s6s200_link_6"),
    ),
}
#: Narrower joint ranges (joint index from 0, lower, upper [rad]) per robot.
JOINT_RANGES: dict[str, tuple[tuple[int, float, float], ...]] = {
    "jaco6": ((4, 1.2, 5.1),),
}
#: Proximity pairs each robot's controller skips (its base on the table).
IGNORE: dict[str, tuple[tuple[str, str], ...]] = {
    "jaco3": (("j2s6s200_link_base", "*"), ("j2s6s200_link_1", "table")),
    "jaco6": (("j2s6s200_link_base", "*"), ("j2s6s200_link_1", "table")),
    "panda": (("panda_link0", "*"), ("panda_link1", "table")),
}


@dataclass(frozen=True)
class Placement:
    r"""A rigid motion of the whole task from jaco3's base frame to a robot's.

    :math:`x_{robot} = R_z(\text{yaw})\, x + t`: points (way points, centres,
    vertices, a zone's point) move, directions (a zone's normal, an axis) turn,
    sizes and radii are kept.

    Attributes:
        yaw: Turn about the vertical axis z [rad].
        offset: :math:`t`, shape (3,) [m].
    """

    yaw: float = 0.0
    offset: tuple[float, float, float] = (0.0, 0.0, 0.0)

    @property
    def identity(self) -> bool:
        """True if nothing moves."""
        return self.yaw == 0.0 and not any(self.offset)

    @property
    def rotation(self) -> np.ndarray:
        r""":math:`R_z(\text{yaw})`, shape (3, 3)."""
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        if abs(c) < 1e-15 or abs(s) < 1e-15:  # a quarter turn, exactly
            c, s = round(c), round(s)
        return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])

    def points(self, points: np.ndarray) -> np.ndarray:
        """Points moved, shape (..., 3) [m] as given."""
        return np.asarray(points, dtype=float) @ self.rotation.T + np.asarray(
            self.offset
        )

    def scene(self, scene: Scene) -> Scene:
        """Every obstacle and zone of ``scene`` moved (names and distances kept)."""
        if self.identity:
            return scene
        return Scene(
            [self._item(item) for item in scene.items],
            detection_distance=scene.detection_distance,
        )

    def _item(self, item):  # type: ignore[no-untyped-def]
        R = self.rotation
        if isinstance(item, Box):
            turned = R if item.rotation is None else R @ np.asarray(item.rotation)
            if np.array_equal(np.abs(turned), np.abs(turned).round()):
                # axis-aligned still: the sizes swap, no rotation to carry
                size, rotation = np.abs(turned) @ np.asarray(item.size), None
            else:
                size, rotation = np.asarray(item.size), turned
            return Box(
                center=self.points(item.center),
                size=size,
                rotation=rotation,
                name=item.name,
            )
        if isinstance(item, ConvexPolyhedron):
            return ConvexPolyhedron(vertices=self.points(item.vertices), name=item.name)
        if isinstance(item, Cylinder):
            return Cylinder(
                center=self.points(item.center),
                radius=item.radius,
                height=item.height,
                axis=R @ np.asarray(item.axis),
                name=item.name,
            )
        if isinstance(item, HalfSpaceZone):
            return HalfSpaceZone(
                point=self.points(item.point), normal=R @ item.normal, name=item.name
            )
        raise TypeError(f"cannot place a {type(item).__name__}")  # not in the task


#: Where each robot's task is placed (see the module docstring).
PLACEMENTS: dict[str, Placement] = {
    "jaco3": Placement(),
    "jaco6": Placement(),
    "panda": Placement(yaw=0.5 * math.pi),
}


@dataclass(frozen=True)
class Task:
    """The scene, the unprotected cylinders and the way points.

    Attributes:
        protected: The limitations the controller knows.
        unprotected: The cylinders only the operator knows.
        waypoints: Shape (W, 3) [m], in order.
        start_angles: Joint angles at the start, shape (nv,) [rad].
        ignore: Proximity pairs the controller skips (the fixed base on the table).
        robot: The :mod:`qpslide.robots` factory the task is placed for, one of
            :data:`ROBOTS`.
        placement: How the jaco3 task was moved into that robot's base frame.
        dropped_self_pairs: Self pairs of ``robot.self_collision_pairs`` the
            controllers leave out (:data:`DROPPED_SELF_PAIRS`).
        joint_ranges: ``(k, lower, upper)`` [rad]: joint ``k`` (from 0) kept
            in that range, as by a joint limit (:data:`JOINT_RANGES`).
        moving: A box moved into the path during each trial, known to the
            controller only through a depth camera (:func:`moving_task`), or
            ``None``.
    """

    protected: Scene
    unprotected: Scene
    waypoints: np.ndarray
    start_angles: np.ndarray
    ignore: tuple[tuple[str, str], ...]
    robot: str = "jaco3"
    placement: Placement = field(default_factory=Placement)
    dropped_self_pairs: tuple[tuple[str, str], ...] = ()
    joint_ranges: tuple[tuple[int, float, float], ...] = ()
    moving: MovingBox | None = None

    def placed(self, robot: str) -> Task:
        """This (jaco3) task placed for ``robot`` (:data:`PLACEMENTS`).

        Raises:
            InvalidInputError: ``robot`` is not one of :data:`ROBOTS`.
        """
        _check_robot(robot)
        where = PLACEMENTS[robot]
        return Task(
            where.scene(self.protected),
            where.scene(self.unprotected),
            where.points(self.waypoints),
            np.array(START_ANGLES[robot]),
            IGNORE[robot],
            robot,
            where,
            DROPPED_SELF_PAIRS.get(robot, ()),
            JOINT_RANGES.get(robot, ()),
        )


def _check_robot(robot: str) -> None:
    if robot not in ROBOTS:
        raise InvalidInputError(
            "robot", f"unknown robot {robot!r}; the experiment runs on {ROBOTS}"
        )


def default_task(robot: str = "jaco3") -> Task:
    """The built-in task used by ``qpslide experiment``, placed for ``robot``.

    Raises:
        InvalidInputError: ``robot`` is not one of :data:`ROBOTS`.
    """
    _check_robot(robot)
    if robot != "jaco3":
        return default_task().placed(robot)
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
    return Task(
        protected,
        unprotected,
        waypoints,
        np.array(START_ANGLES["jaco3"]),
        IGNORE["jaco3"],
    )


def singularity_task(robot: str = "jaco3") -> Task:
    """A second task, in which the paper's two singularities shape the paths.

    jaco3's only: its way points are laid out on jaco3's elbow and shoulder
    singularities, which the other arms do not have.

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

    Raises:
        InvalidInputError: ``robot`` is not ``"jaco3"``.
    """
    if robot != "jaco3":
        raise InvalidInputError(
            "robot",
            f"the singularities task is laid out on jaco3's elbow and shoulder "
            f"singularities; {robot!r} has neither: run --task paper",
        )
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
        np.array(START_ANGLES["jaco3"]),
        IGNORE["jaco3"],
    )


#: Where the moving box comes to rest: this share of the way from W3 to W4.
MOVING_REST = 0.45


def moving_task(robot: str = "jaco3") -> Task:
    """The paper task with a box moved into the path (``--task moving``).

    The scene, the cylinders and the way points of :func:`default_task`; the
    box of :mod:`qpslide.experiment.moving` waits beside the straight path
    from W3 to W4 and moves in, square to it and horizontally, from the -x
    side (above the prism), when the hand crosses W3, to
    :data:`MOVING_REST` of the way. The controllers know it only through the
    camera (the trial builds their scenes).

    Raises:
        InvalidInputError: ``robot`` is not ``"jaco3"``.
    """
    if robot != "jaco3":
        raise InvalidInputError(
            "robot",
            f"the moving task is laid out and its camera placed for jaco3; "
            f"{robot!r} runs --task paper",
        )
    task = default_task()
    w3, w4 = task.waypoints[2], task.waypoints[3]
    rest = w3 + MOVING_REST * (w4 - w3)
    along = (w4 - w3)[:2] / np.linalg.norm((w4 - w3)[:2])
    direction = np.array([-along[1], along[0], 0.0])  # square to the path
    if direction[0] < 0.0:
        direction = -direction  # it comes from -x, moving toward +x
    box = MovingBox(
        start=tuple(rest - BOX_TRAVEL * direction),  # type: ignore[arg-type]
        direction=tuple(direction),  # type: ignore[arg-type]
        trigger=2,  # W3
    )
    return Task(
        task.protected,
        task.unprotected,
        task.waypoints,
        task.start_angles,
        task.ignore,
        moving=box,
    )


#: The tasks of ``qpslide experiment --task``.
TASKS = {
    "paper": default_task,
    "singularities": singularity_task,
    "moving": moving_task,
}
