"""Objects that come at the arm known ONLY through a depth camera, judged on the
URDF's collision meshes.

tests/test_moving_safety.py hands the controller the object itself with its
velocity every tick. Here it gets what a 320 x 240 camera sees at 33 Hz (a frame
every 3 ticks): :meth:`PointCloud.from_depth` (the robot cut out) fed to
:class:`~qpslide.sensing.MovingClouds`, whose clouds carry the estimated
velocities. The judge is the same: coal's distance from the convex hull of every
collision mesh to the true object, after each tick.
"""

from __future__ import annotations

import numpy as np
import pytest
from test_moving_safety import Hulls, box_at_the_hand, floor, forearm

from qpslide import Box, PointCloud, Scene, SlidingController, Sphere
from qpslide.robots import jaco3, panda
from qpslide.sensing import DepthCamera, MovingClouds

DT = 0.01
EVERY = 3  # a camera frame every 3 ticks (33 Hz)


@pytest.fixture(scope="module")
def arms():
    out = {}
    for name, make in (("jaco3", jaco3), ("panda", panda)):
        robot = make()
        out[name] = (robot, Hulls(robot), camera(robot))
    return out


def camera(robot, **noise):
    """The notebook's cameras: jaco3's beside and above its hand, the Panda's."""
    if robot.name.startswith("panda"):
        return DepthCamera(
            position=(1.3, -0.6, 1.0),
            look_at=(0.3, 0.0, 0.45),
            width=320,
            height=240,
            **noise,
        )
    hand = robot.kinematics(robot.home).ee_position
    return DepthCamera(
        position=hand + np.array([0.8, 0.1, 0.5]),
        look_at=hand + np.array([0.0, -0.1, 0.0]),
        width=320,
        height=240,
        **noise,
    )


def seen(robot, judge, cam, make, v_user, seconds):
    """Closed loop at 100 Hz, the world known through the camera only.

    Returns the controller, per tick (status, qdot), the judge's clearances
    after each tick [m] and the estimated velocities of every frame.
    """
    ctrl = SlidingController(robot, Scene())
    tracker = MovingClouds()
    q, ticks, clearances, estimates = robot.home, [], [], []
    for i in range(round(seconds / DT)):
        t = i * DT
        scene = None
        if i % EVERY == 0:
            depth = cam.capture(Scene([make(t)]), robot, q)
            cloud = PointCloud.from_depth(depth, cam, robot, q, self_margin=0.01)
            items = tracker.update(cloud, t)
            estimates.append([c.velocity for c in items])
            scene = Scene(items)
        step = ctrl.step(q, v_user, DT, scene=scene)
        q = robot.integrate(q, step.qdot, DT)
        ticks.append((step.status, step.qdot))
        clearances.append(judge.clearance(q, make(t + DT)))
    return ctrl, ticks, np.array(clearances), estimates


@pytest.mark.parametrize("command", [(0.0, 0.0, 0.0), (0.0, -0.1, 0.0)])
def test_jaco3_gives_way_to_a_box_it_only_sees(arms, command):
    robot, judge, cam = arms["jaco3"]
    ctrl, ticks, clearances, estimates = seen(
        robot, judge, cam, box_at_the_hand(0.15, 1.5), np.array(command), 2.0
    )
    assert clearances.min() >= floor(ctrl)
    assert clearances.min() < 0.06  # it came close
    statuses = {status for status, _ in ticks}
    assert "giving way" in statuses and "overrun" not in statuses
    assert "stopped" not in statuses
    # the box's speed was estimated (within 0.02 m/s once known)
    speeds = [max(v[1] for v in frame) for frame in estimates[5:45]]
    assert min(speeds) > 0.13 and max(speeds) < 0.17


def test_panda_gives_way_to_a_forearm_it_only_sees(arms):
    robot, judge, cam = arms["panda"]
    ctrl, ticks, clearances, _ = seen(
        robot, judge, cam, forearm(0.12, 0.5), np.zeros(3), 7.5
    )
    assert clearances.min() >= floor(ctrl)
    assert clearances.min() < 0.06
    statuses = {status for status, _ in ticks}
    assert "giving way" in statuses and "stopped" not in statuses


@pytest.mark.parametrize(
    "name, make",
    [("jaco3", box_at_the_hand(2.0, 0.2)), ("panda", forearm(2.0, 0.5, start=-0.6))],
)
def test_a_seen_object_too_fast_to_escape_is_an_overrun_before_the_crossing(
    arms, name, make
):
    robot, judge, cam = arms[name]
    ctrl, ticks, clearances, _ = seen(robot, judge, cam, make, np.zeros(3), 0.5)
    crossed = np.flatnonzero(clearances < floor(ctrl))
    assert crossed.size  # 2 m/s: no arm gets out of the way
    said = [i for i, (status, _) in enumerate(ticks) if status == "overrun"]
    assert said and said[0] < crossed[0]  # said at a tick before the crossing


def test_a_still_scene_seen_by_a_noisy_camera_leaves_the_arm_still(arms):
    """Kinect-like frames (noise=1, dropout=0.01) of a still scene for 3 s."""
    robot = arms["jaco3"][0]
    hand = robot.kinematics(robot.home).ee_position
    cam = camera(robot, noise=1.0, dropout=0.01, seed=5)
    world = Scene(
        [
            Box(center=(0.01, -0.66, 0.686), size=(0.1, 0.1, 0.1), name="box"),
            Box(
                center=hand - np.array([0, 0, 0.25]),
                size=(0.6, 0.6, 0.05),
                name="table",
            ),
            Sphere(center=hand + np.array([0.15, 0.1, 0.0]), radius=0.05, name="ball"),
        ]
    )

    ctrl = SlidingController(robot, Scene())
    tracker = MovingClouds()
    q, frames = robot.home, 0
    for i in range(300):
        scene = None
        if i % EVERY == 0:
            depth = cam.capture(world, robot, q)
            cloud = PointCloud.from_depth(depth, cam, robot, q, self_margin=0.01)
            items = tracker.update(cloud, i * DT)
            assert not any(c.moving for c in items)
            frames += len(items) > 1  # objects followed before they settle
            scene = Scene(items)
        step = ctrl.step(q, np.zeros(3), DT, scene=scene)
        assert not step.qdot.any() and step.status == "ok"
        q = robot.integrate(q, step.qdot, DT)
    assert frames > 10  # the objects were followed (then learnt as background)
    assert min(p.distance for p in ctrl.tick_input(q, DT).proximities) < 0.1
