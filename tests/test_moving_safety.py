"""Objects that come at the arm, judged on the URDF's collision meshes.

Each tick the object's new place is handed to the controller as a new scene
(``step(..., scene=)``), as a tracker would, with its velocity. The judge is
coal's distance from the convex hull of every collision mesh of the URDF to
the object, after each tick: a hull holds its mesh, so its distance is at most
the mesh's (a judge stricter than the meshes, far from qpslide's capsules).
"""

from __future__ import annotations

import math

import coal
import numpy as np
import pinocchio as pin
import pytest

from qpslide import Box, Cylinder, Scene, SlidingController
from qpslide.robots import jaco3, panda

DT = 0.01


class Hulls:
    """The convex hulls of a robot's URDF collision meshes, placed at ``q``."""

    def __init__(self, robot):
        self.robot = robot
        self.geom = pin.buildGeomFromUrdf(
            robot.model,
            str(robot.urdf_path),
            pin.GeometryType.COLLISION,
            package_dirs=robot.package_dirs,
        )
        self.data, self.gdata = robot.model.createData(), pin.GeometryData(self.geom)
        self.shapes = []
        for obj in self.geom.geometryObjects:
            shape = obj.geometry
            if hasattr(shape, "buildConvexHull"):
                shape.buildConvexHull(True, "Qt")
                shape = shape.convex
            self.shapes.append(shape)
        assert len(self.shapes) >= 7

    def clearance(self, q, obstacle) -> float:
        """Smallest distance [m] of any link's hull to ``obstacle``."""
        model = self.robot.model
        pin.updateGeometryPlacements(model, self.data, self.geom, self.gdata, q)
        out = math.inf
        for k, shape in enumerate(self.shapes):
            placement = self.gdata.oMg[k]
            result = coal.DistanceResult()
            coal.distance(
                shape,
                coal.Transform3s(placement.rotation, placement.translation),
                obstacle.geometry,
                obstacle.placement,
                coal.DistanceRequest(),
                result,
            )
            out = min(out, result.min_distance)
        return out


@pytest.fixture(scope="module")
def arms():
    return {name: (make(), None) for name, make in (("jaco3", jaco3), ("panda", panda))}


def hulls(arms, name):
    robot, judge = arms[name]
    if judge is None:
        judge = Hulls(robot)
        arms[name] = (robot, judge)
    return robot, judge


def run(robot, judge, make, v_user, seconds, **options):
    """Closed loop; per tick (time, status), and the judge's clearances after it."""
    ctrl = SlidingController(robot, Scene([make(0.0)]), **options)
    q, ticks, clearances = robot.home, [], []
    for i in range(round(seconds / DT)):
        t = i * DT
        step = ctrl.step(q, v_user, DT, scene=Scene([make(t)]))
        q = robot.integrate(q, step.qdot, DT)
        ticks.append((t, step.status))
        clearances.append(judge.clearance(q, make(t + DT)))
    return ctrl, q, ticks, np.array(clearances)


def box_at_the_hand(speed, stop):
    """A 10 cm box coming along +y at jaco3's hand, standing still from ``stop``."""

    def make(t):
        moving = t < stop
        return Box(
            center=(0.01, -0.72 + speed * min(t, stop), 0.686),
            size=(0.1, 0.1, 0.1),
            velocity=(0.0, speed if moving else 0.0, 0.0),
            name="box",
        )

    return make


def forearm(speed, height, start=-0.45):
    """A person's forearm: a 4 cm bar along x sweeping along +y at ``height``."""

    def make(t):
        return Cylinder(
            center=(0.3, start + speed * t, height),
            radius=0.04,
            height=0.5,
            axis=(1.0, 0.0, 0.0),
            velocity=(0.0, speed, 0.0),
            name="forearm",
        )

    return make


def floor(ctrl):
    """The safety distance minus the documented gap [m]."""
    return ctrl.activation.safety_distance - ctrl.bounds.max_tick_error


@pytest.mark.parametrize("activation", ["paper", "damper"])
@pytest.mark.parametrize("command", [(0.0, 0.0, 0.0), (0.0, -0.1, 0.0)])
def test_jaco3_gives_way_to_a_box_coming_at_its_hand(arms, activation, command):
    robot, judge = hulls(arms, "jaco3")
    hand = robot.kinematics(robot.home).ee_position
    ctrl, q, ticks, clearances = run(
        robot,
        judge,
        box_at_the_hand(0.15, 1.5),
        command,
        2.0,
        activation=activation,
    )
    assert clearances.min() >= floor(ctrl)
    assert clearances.min() < 0.06  # it came close
    moved = robot.kinematics(q).ee_position - hand
    assert moved[1] > 0.1  # pushed back along the box's path (it moves 22.5 cm)
    statuses = {status for _, status in ticks}
    assert "giving way" in statuses and "overrun" not in statuses


@pytest.mark.parametrize("activation", ["paper", "damper"])
@pytest.mark.parametrize("height", [0.5, 0.62])
def test_panda_gives_way_to_a_forearm_sweeping_its_workspace(arms, activation, height):
    robot, judge = hulls(arms, "panda")
    ctrl, _, ticks, clearances = run(
        robot, judge, forearm(0.12, height), np.zeros(3), 7.5, activation=activation
    )
    assert clearances.min() >= floor(ctrl)
    assert clearances.min() < 0.06
    assert "giving way" in {status for _, status in ticks}


def test_panda_pushed_into_a_sweeping_forearm_keeps_its_distance(arms):
    robot, judge = hulls(arms, "panda")
    ctrl, _, ticks, clearances = run(
        robot, judge, forearm(0.12, 0.5), np.array([0.0, -0.1, 0.0]), 4.0
    )
    assert clearances.min() >= floor(ctrl)
    assert "giving way" in {status for _, status in ticks}


@pytest.mark.parametrize(
    "name, make",
    [
        ("jaco3", box_at_the_hand(2.0, 0.2)),
        ("panda", forearm(2.0, 0.5, start=-0.6)),
        ("panda", forearm(2.0, 0.62, start=-0.6)),
    ],
)
def test_an_object_too_fast_to_escape_is_an_overrun_before_the_crossing(
    arms, name, make
):
    robot, judge = hulls(arms, name)
    ctrl, _, ticks, clearances = run(robot, judge, make, np.zeros(3), 0.5)
    crossed = np.flatnonzero(clearances < floor(ctrl))
    assert crossed.size  # 2 m/s: no arm gets out of the way
    said = [i for i, (_, status) in enumerate(ticks) if status == "overrun"]
    assert said and said[0] < crossed[0]  # said at a tick before the crossing


def thrown(robot, judge, rng, speed):
    """An object thrown at a random capsule point of ``robot`` at home, from
    at least 10 cm away from every link."""
    for _ in range(100):
        make = _thrown(robot, rng, speed)
        if judge.clearance(robot.home, make(0.0)) >= 0.1:
            return make
    raise AssertionError("no clear start")


def _thrown(robot, rng, speed):
    capsules = robot.kinematics(robot.home).capsules_world[2:]
    target = capsules[rng.integers(len(capsules))]
    aim = target.p0 + rng.uniform() * (target.p1 - target.p0)
    direction = rng.normal(size=3)
    direction /= np.linalg.norm(direction)
    start = aim - direction * (target.radius + 0.25)
    velocity = direction * speed
    size = rng.uniform(0.03, 0.12, size=3)
    kind = rng.integers(3)
    axis = np.cross(direction, rng.normal(size=3))

    def make(t):
        center = start + velocity * min(t, 0.3 / speed)
        v = velocity if t < 0.3 / speed else np.zeros(3)
        if kind == 0:
            return Box(center=center, size=size, velocity=v, name="thrown")
        if kind == 1:
            return Cylinder(
                center=center,
                radius=size[0] / 2,
                height=3 * size[1],
                axis=axis,
                velocity=v,
                name="thrown",
            )
        return Box(
            center=center, size=size.min() * np.ones(3), velocity=v, name="thrown"
        )

    return make


@pytest.mark.slow
@pytest.mark.parametrize("name", ["jaco3", "panda"])
@pytest.mark.parametrize("seed", range(12))
def test_thrown_objects_are_escaped_or_said_before_the_crossing(arms, name, seed):
    """Objects thrown at a random link at 0.05-3 m/s, stopping after 30 cm of
    travel: the hulls keep the safety distance less the gap, or an overrun was
    said at a tick before the first crossing."""
    robot, judge = hulls(arms, name)
    rng = np.random.default_rng(seed)
    speed = float(rng.choice([0.05, 0.1, 0.2, 1.0, 3.0]))
    command = np.zeros(3) if seed % 2 else rng.normal(size=3) * 0.05
    ctrl, _, ticks, clearances = run(
        robot,
        judge,
        thrown(robot, judge, rng, speed),
        command,
        0.3 / speed + 0.5,
        activation=("paper", "damper")[seed % 3 == 0],
    )
    crossed = np.flatnonzero(clearances < floor(ctrl))
    if crossed.size:
        said = [i for i, (_, status) in enumerate(ticks) if status == "overrun"]
        assert said and said[0] <= crossed[0], (speed, crossed[0], said[:3])
