"""The same arm, scene and behaviour written for qpslide, pink and mink.

Each class is what a user of that library writes to run the benchmark's
scenario (``peers.py``): set up once (``__init__``), then one control tick
(``tick``: the user's end-effector velocity in, joint velocities out) and the
integration of the tick (``advance``). ``peers.py`` counts their lines as each
library's user code and times ``tick`` only. Nothing here is part of qpslide.

The behaviour all three are tuned to (issue 13): qpslide's velocity damper on
every capsule-obstacle and self pair, detected at ``D_I`` = 5 cm, stopping at
``D_S`` = 1 cm, approach speed at most ``GAIN`` (d - D_S) with ``GAIN`` = 2.5/s
(qpslide's ``damper_gain`` = GAIN (D_I - D_S) = 0.1 m/s); the joint limits'
damper, approach speed at most ``JOINT_GAIN`` times the distance to the limit
(qpslide: ``joint_damper_gain`` / ``joint_margin``; pink and mink: a limit gain
of ``JOINT_GAIN * dt`` on the displacement), and the URDF's joint speed limits.

* pink: a position-only ``FrameTask`` whose target is the current pose moved
  by ``v dt`` each tick (an integrated target winds up), a
  ``SelfCollisionBarrier`` over the same capsules (coal geometry in a Pinocchio
  ``GeometryModel``) and the obstacles, gain 2.5/s, ``safe_displacement_gain``
  0, ``d_min`` = D_S, on the ``PINK_PAIRS`` closest pairs (pink computes every
  pair's distance each tick and keeps the closest), daqp through qpsolvers.
* mink: an MJCF generated from the same Pinocchio model (capsules as MuJoCo
  capsules, obstacles as boxes and spheres), ``CollisionAvoidanceLimit`` with
  detection distance D_I, minimum distance D_S and gain ``GAIN dt^2`` (it
  bounds a displacement per tick: 0.00025 at 100 Hz), daqp.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

import qpslide
from qpslide.geometry import Box, Sphere

D_I = 0.05  # detection distance [m]
D_S = 0.01  # safety distance [m]
GAIN = 2.5  # damper gain [1/s]: approach speed <= GAIN (d - D_S)
JOINT_MARGIN = 0.1  # qpslide's joint-limit detection band [rad]
JOINT_GAIN = 5.0  # joint-limit damper [1/s]: approach speed <= JOINT_GAIN d
#: pink's barrier keeps the closest pairs only: as many as the scenario has
#: within D_I at once (the judge's ``most_pairs_within_detection``: 6;
#: ``peers.py`` reports a failure if a run has more). Measured: 4 or more give
#: the same path (0.94 mm from qpslide's), 3 and 2 stray (2.9, 3.4 mm).
PINK_PAIRS = 6

Obstacle = Box | Sphere


def moving_capsules(robot: qpslide.Robot) -> list[int]:
    """Indices of the capsules carried by a moving joint (not the fixed base)."""
    model = robot.model
    return [
        i
        for i, c in enumerate(robot.capsules)
        if model.frames[model.getFrameId(c.name)].parentJoint > 0
    ]


class QpslideArm:
    """qpslide: the robot, the scene and the damper, then ``step``.

    ``options`` go to the controller as they are (a scenario's, e.g. the
    any-arm controller's ``task``).
    """

    def __init__(
        self,
        robot: qpslide.Robot,
        obstacles: Sequence[Obstacle],
        dt: float,
        **options: object,
    ) -> None:
        self.robot, self.dt, self.q = robot, dt, robot.home
        self.ctrl = qpslide.SlidingController(
            robot,
            qpslide.Scene(list(obstacles)),
            **options,
            activation="damper",
            detection_distance=D_I,
            safety_distance=D_S,
            damper_gain=GAIN * (D_I - D_S),
            joint_margin=JOINT_MARGIN,
            joint_damper_gain=JOINT_GAIN * JOINT_MARGIN,
        )

    def tick(self, v: np.ndarray) -> np.ndarray:
        return self.ctrl.step(self.q, v, self.dt).qdot

    def advance(self, qdot: np.ndarray) -> None:
        self.q = self.robot.integrate(self.q, qdot, self.dt)

    def angles(self) -> np.ndarray:
        return self.robot.angles(self.q)


def _plain_self_pairs(robot: qpslide.Robot) -> list[tuple[str, str]]:
    """The self pairs checked on the capsules as they are.

    Pairs with an allowance (``robot.self_pair_allowances``, the UR wrists',
    the Panda's link 5 / link 7) are qpslide's alone: pink's and mink's
    barriers cannot thin a capsule for one pair, and on the plain capsules
    those pairs are within their ``d_min`` in most of the joint space.
    """
    allow = robot.self_pair_allowances
    return [p for p in robot.self_collision_pairs if p not in allow]


def _segment_placement(p0: np.ndarray, p1: np.ndarray):  # -> pin.SE3
    """The placement of a coal capsule (axis z, centred) on the segment p0-p1."""
    import pinocchio as pin

    axis = (p1 - p0) / np.linalg.norm(p1 - p0)
    rotation = pin.Quaternion.FromTwoVectors(np.array([0.0, 0.0, 1.0]), axis)
    return pin.SE3(rotation.matrix(), (p0 + p1) / 2)


class PinkArm:
    """pink: the same Pinocchio model, the capsules as coal geometry, a barrier."""

    def __init__(
        self, robot: qpslide.Robot, obstacles: Sequence[Obstacle], dt: float
    ) -> None:
        import coal
        import pink
        import pinocchio as pin
        from pink.barriers import SelfCollisionBarrier
        from pink.limits import ConfigurationLimit, VelocityLimit

        self.pin, self.pink, self.dt, self.robot = pin, pink, dt, robot
        self.model = model = pin.Model(robot.model)
        geometry = pin.GeometryModel()
        for c in robot.capsules:
            joint = model.frames[model.getFrameId(c.name)].parentJoint
            shape = coal.Capsule(c.radius, float(np.linalg.norm(c.p1 - c.p0)))
            placement = _segment_placement(np.asarray(c.p0), np.asarray(c.p1))
            geometry.addGeometryObject(
                pin.GeometryObject(c.name, joint, placement, shape)
            )
        for o in obstacles:
            shape = coal.Box(*o.size) if isinstance(o, Box) else coal.Sphere(o.radius)
            placement = pin.SE3(np.eye(3), np.asarray(o.center, dtype=float))
            geometry.addGeometryObject(pin.GeometryObject(o.name, 0, placement, shape))
        n = len(robot.capsules)
        for i in moving_capsules(robot):
            for j in range(n, n + len(obstacles)):
                geometry.addCollisionPair(pin.CollisionPair(i, j))
        names = [c.name for c in robot.capsules]
        for a, b in _plain_self_pairs(robot):
            geometry.addCollisionPair(pin.CollisionPair(names.index(a), names.index(b)))
        self.q = robot.home
        self.configuration = pink.Configuration(
            model, model.createData(), self.q, collision_model=geometry
        )
        self.frame = robot.end_effector_frame
        self.task = pink.FrameTask(self.frame, position_cost=1.0, orientation_cost=0.0)
        self.barriers = [
            SelfCollisionBarrier(
                n_collision_pairs=min(PINK_PAIRS, len(geometry.collisionPairs)),
                gain=GAIN,
                safe_displacement_gain=0.0,
                d_min=D_S,
            )
        ]
        self.limits = [ConfigurationLimit(model, JOINT_GAIN * dt), VelocityLimit(model)]

    def tick(self, v: np.ndarray) -> np.ndarray:
        self.configuration.update(self.q)
        target = self.configuration.get_transform_frame_to_world(self.frame).copy()
        target.translation += v * self.dt
        self.task.set_target(target)
        return self.pink.solve_ik(
            self.configuration,
            [self.task],
            self.dt,
            solver="daqp",
            limits=self.limits,
            barriers=self.barriers,
        )

    def advance(self, qdot: np.ndarray) -> None:
        self.q = self.pin.integrate(self.model, self.q, qdot * self.dt)

    def angles(self) -> np.ndarray:
        return self.robot.angles(self.q)  # the same Pinocchio model as qpslide's


def _nums(values: Sequence[float] | np.ndarray) -> str:
    """Numbers as MJCF writes them, to the last digit."""
    return " ".join(repr(float(v)) for v in values)


def _tag(kind: str, **attributes: str) -> str:
    """``<kind a="..." .../>``."""
    return f"<{kind} " + " ".join(f'{k}="{v}"' for k, v in attributes.items()) + "/>"


def mjcf(robot: qpslide.Robot, obstacles: Sequence[Obstacle]) -> str:
    """An MJCF of the robot's Pinocchio model: bodies per joint, the capsules.

    Each joint's body sits at its Pinocchio joint placement, a hinge about the
    joint's axis (revolute and continuous joints about x, y or z); every
    capsule in the body of its carrying joint; the end-effector point a site
    ``end_effector``; the obstacles in the world body.
    """
    import pinocchio as pin

    model = robot.model
    geoms: dict[int, list[str]] = {j: [] for j in range(model.njoints)}
    for c in robot.capsules:
        joint = model.frames[model.getFrameId(c.name)].parentJoint
        geoms[joint].append(
            _tag(
                "geom",
                name=c.name,
                type="capsule",
                fromto=_nums([*c.p0, *c.p1]),
                size=_nums([c.radius]),
            )
        )
    frame = model.frames[model.getFrameId(robot.end_effector_frame)]
    point = frame.placement.act(np.asarray(robot.end_effector_offset, dtype=float))
    geoms[frame.parentJoint].append(_tag("site", name="end_effector", pos=_nums(point)))
    for o in obstacles:
        size = np.asarray(o.size) / 2 if isinstance(o, Box) else [o.radius]
        kind = "box" if isinstance(o, Box) else "sphere"
        geoms[0].append(
            _tag("geom", name=o.name, type=kind, pos=_nums(o.center), size=_nums(size))
        )

    def body(j: int) -> str:
        placement = model.jointPlacements[j]
        quat = pin.Quaternion(placement.rotation)
        short = model.joints[j].shortname()  # JointModelR{X,Y,Z}, RUB{X,Y,Z}
        iq = model.idx_qs[j]
        limits = [model.lowerPositionLimit[iq], model.upperPositionLimit[iq]]
        hinge = {"name": model.names[j], "type": "hinge"}
        hinge["axis"] = {"X": "1 0 0", "Y": "0 1 0", "Z": "0 0 1"}[short[-1]]
        if "UB" in short:  # continuous
            hinge["limited"] = "false"
        else:
            hinge.update(limited="true", range=_nums(limits))
        children = [
            body(k) for k in range(j + 1, model.njoints) if model.parents[k] == j
        ]
        pose = f'pos="{_nums(placement.translation)}" '
        pose += f'quat="{_nums([quat.w, quat.x, quat.y, quat.z])}"'
        return (
            f'<body name="{model.names[j]}" {pose}>'
            + _tag("joint", **hinge)
            + "".join(geoms[j] + children)
            + "</body>"
        )

    roots = [body(k) for k in range(1, model.njoints) if model.parents[k] == 0]
    return (
        '<mujoco model="robot"><compiler angle="radian"/><worldbody>'
        + "".join(geoms[0] + roots)
        + "</worldbody></mujoco>"
    )


class MinkArm:
    """mink: the generated MJCF, the same capsules, ``CollisionAvoidanceLimit``."""

    def __init__(
        self, robot: qpslide.Robot, obstacles: Sequence[Obstacle], dt: float
    ) -> None:
        import mink
        import mujoco

        self.mink, self.dt = mink, dt
        self.model = model = mujoco.MjModel.from_xml_string(mjcf(robot, obstacles))
        self.q = robot.angles(robot.home)
        self.configuration = mink.Configuration(model, self.q)
        self.task = mink.FrameTask(
            "end_effector", "site", position_cost=1.0, orientation_cost=0.0
        )
        moving = [robot.capsules[i].name for i in moving_capsules(robot)]
        pairs = [(moving, [o.name for o in obstacles])]
        pairs += [([a], [b]) for a, b in _plain_self_pairs(robot)]
        speeds = dict(
            zip(robot.joint_names, robot.velocity_limits.tolist(), strict=True)
        )
        self.limits = [
            mink.ConfigurationLimit(model, gain=JOINT_GAIN * dt),
            mink.VelocityLimit(model, speeds),
            mink.CollisionAvoidanceLimit(
                model,
                pairs,
                gain=GAIN * dt * dt,
                minimum_distance_from_collisions=D_S,
                collision_detection_distance=D_I,
            ),
        ]

    def tick(self, v: np.ndarray) -> np.ndarray:
        self.configuration.update(self.q)
        pose = self.configuration.get_transform_frame_to_world("end_effector", "site")
        target = self.mink.SE3.from_rotation_and_translation(
            pose.rotation(), pose.translation() + v * self.dt
        )
        self.task.set_target(target)
        return self.mink.solve_ik(
            self.configuration, [self.task], self.dt, "daqp", limits=self.limits
        )

    def advance(self, qdot: np.ndarray) -> None:
        self.q = self.configuration.integrate(qdot, self.dt)

    def angles(self) -> np.ndarray:
        return np.array(self.q)


#: The three, by library name (the order of the report).
ARMS = {"qpslide": QpslideArm, "pink": PinkArm, "mink": MinkArm}
