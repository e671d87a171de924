"""Exact sliding that the tick keeps, and no motion without a command (issue 19).

On jaco6, UR5, Panda and two arms loaded with ``load_robot`` (UR10, xArm7,
:mod:`arms`):

* a zero command at a configuration with no violation leaves the arm still,
  position and pose tasks, several characteristic lengths;
* a free command within ``max_speed`` at 100 Hz is executed as solved: no
  post-solve bound scales it (``step.scale == 1``, status ``"ok"``);
* a diagonal push into a wall keeps at least 0.9 of the tangential command,
  and no link, judged on the URDF's collision meshes (coal), comes closer
  than the safety distance minus the documented gap;
* the issue's reproducers: a pose task at L = 0.01 m with a zero command
  stays put; the UR5's shoulder capsule inside a small ball, which no joint
  motion can take out, is held and says so; a hand capsule inside a ball is
  led out slowly and stops once out.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from arms import ARMS
from test_any_arm import _collision_model, _mesh_clearance, _wall

import qpslide

DT = 0.01
SAFETY = 0.01
TICK_ERROR = 5e-4  # the controller's default max_tick_error [m]


@pytest.fixture(scope="module", params=list(ARMS))
def arm(request):
    return ARMS[request.param]()


def _still_configurations(robot, count, seed=0):
    """``count`` random configurations (home first) where nothing is violated.

    Joints at least 0.15 rad inside their limits; no self pair inside the
    safety distance (checked on the controller's own records).
    """
    rng = np.random.default_rng(seed)
    probe = qpslide.SlidingController(robot, qpslide.Scene())
    lower = np.maximum(robot.lower, -math.pi) + 0.15
    upper = np.minimum(robot.upper, math.pi) - 0.15
    out = [robot.home]
    while len(out) < count:
        q = robot.configuration(rng.uniform(lower, upper))
        records = probe.tick_input(q, DT).proximities
        if all(p.distance >= SAFETY for p in records):
            out.append(q)
    return out


@pytest.mark.parametrize("activation", ["paper", "damper"])
@pytest.mark.parametrize("task", ["position", "pose"])
def test_a_zero_command_leaves_the_arm_still(arm, task, activation):
    size = 3 if task == "position" else 6
    configurations = _still_configurations(arm, 4)
    for length in (0.01, 0.1, 1.0):
        controller = qpslide.SlidingController(
            arm,
            qpslide.Scene(),
            task=task,
            characteristic_length=length,
            activation=activation,
        )
        for q in configurations:
            step = controller.step(q, np.zeros(size), DT)
            assert np.abs(step.qdot).max() <= 1e-12, (length, step.active)
            assert step.status == "ok", step.reason
    # a wall 2 cm from the hand: detected, not violated
    wall, _, _ = _wall(arm, gap=0.02)
    controller = qpslide.SlidingController(
        arm, qpslide.Scene([wall]), task=task, activation=activation
    )
    step = controller.step(arm.home, np.zeros(size), DT)
    assert any(p.other == "wall" for p in step.proximities)
    assert np.abs(step.qdot).max() <= 1e-12 and step.status == "ok"


def _free_commands(rng, size, length, count):
    """Random task velocities within max_speed (0.25) in the task's metric."""
    for _ in range(count):
        v = rng.normal(size=size)
        weights = np.ones(size)
        weights[3:] = length
        v *= rng.uniform(0.05, 1.0) * 0.25 / np.linalg.norm(weights * v)
        yield v


@pytest.mark.parametrize("task", ["position", "pose"])
def test_free_commands_within_max_speed_are_not_scaled(arm, task):
    controller = qpslide.SlidingController(arm, qpslide.Scene(), task=task)
    size = 3 if task == "position" else 6
    rng = np.random.default_rng(3)
    exact = 0
    for q in _still_configurations(arm, 6, seed=1):
        for v in _free_commands(rng, size, 0.1, 8):
            step = controller.step(q, v, DT)
            assert step.scale == 1.0, (step.limited, v)
            assert step.status == "ok", step.reason
            if not step.active:  # nothing shaped it: exactly the command
                np.testing.assert_allclose(step.velocity, v, atol=1e-9)
                exact += 1
    assert exact >= 6  # the check above was not vacuous


@pytest.mark.parametrize("task", ["position", "pose"])
def test_a_diagonal_push_into_a_wall_keeps_the_tangential_command(arm, task):
    wall, out, side = _wall(arm)
    controller = qpslide.SlidingController(
        arm,
        qpslide.Scene([wall]),
        task=task,
        activation="damper",
        safety_distance=SAFETY,
    )
    geom = _collision_model(arm)
    push = 0.1 * (out + side) / math.sqrt(2.0)
    v_user = push if task == "position" else np.concatenate([push, np.zeros(3)])
    q, start = arm.home, arm.kinematics(arm.home).ee_position
    touched, scaled = False, 0
    for k in range(250):
        step = controller.step(q, v_user, DT)
        q = arm.integrate(q, step.qdot, DT)
        touched = touched or any("wall" in label for label in step.active)
        scaled += step.scale < 1.0
        # the capsules' own clearance, every tick: d_s minus the documented gap
        assert step.min_clearance >= SAFETY - TICK_ERROR, (k, step.min_clearance)
        if k % 25 == 24:
            assert _mesh_clearance(arm, geom, q, wall) >= SAFETY - TICK_ERROR, k
    moved = arm.kinematics(q).ee_position - start
    assert touched, "the wall never shaped the answer"
    assert scaled == 0  # the tick kept the exact projection
    asked = 250 * DT * push @ side
    assert moved @ side >= 0.9 * asked, (moved @ side, asked)
    face = (np.asarray(wall.center) - start) @ out - 0.025
    assert moved @ out < face - SAFETY


def test_a_pose_task_at_a_short_length_stays_put_without_a_command():
    """The issue's reproducer: L = 0.01 m moved jaco6's hand at 0.25 m/s."""
    for name in ("jaco6", "ur5", "panda"):
        robot = ARMS[name]()
        controller = qpslide.SlidingController(
            robot, qpslide.Scene(), task="pose", characteristic_length=0.01
        )
        q = robot.home
        for _ in range(300):
            q = robot.integrate(q, controller.step(q, np.zeros(6), DT).qdot, DT)
        moved = (
            robot.kinematics(q).ee_position - robot.kinematics(robot.home).ee_position
        )
        assert np.linalg.norm(moved) <= 1e-12, name


def test_a_recovery_that_cannot_work_holds_and_says_so():
    """UR5's shoulder capsule inside a small ball: turning joint 1 cannot help."""
    robot = ARMS["ur5"]()
    ball = qpslide.Sphere(center=(0.0566, -0.068, 0.0719), radius=0.0238, name="b")
    label = "obstacle b @ shoulder_link"
    for activation in ("paper", "damper"):
        controller = qpslide.SlidingController(
            robot, qpslide.Scene([ball]), activation=activation
        )
        q, start = robot.home, robot.kinematics(robot.home).ee_position
        first = controller.step(q, np.zeros(3), DT)
        assert first.min_clearance < 0.0  # really inside
        for _ in range(300):
            step = controller.step(q, np.zeros(3), DT)
            assert step.status == "held" and label in step.reason, step.reason
            assert np.abs(step.qdot).max() == 0.0
            q = robot.integrate(q, step.qdot, DT)
        assert np.linalg.norm(robot.kinematics(q).ee_position - start) == 0.0
        # a command still moves the arm, never deeper into the ball
        for _ in range(100):
            step = controller.step(q, [0.0, 0.1, 0.0], DT)
            assert step.min_clearance >= first.min_clearance - 1e-6
            q = robot.integrate(q, step.qdot, DT)
        assert step.status == "held"
        moved = robot.kinematics(q).ee_position - start
        assert moved[1] > 0.05, moved


def _capsule_points(robot, q):
    return np.array([[c.p0, c.p1] for c in robot.kinematics(q).capsules_world])


@pytest.mark.parametrize("activation", ["paper", "damper"])
def test_a_recovery_is_slow_goes_outward_and_stops_once_out(arm, activation):
    """The hand capsule 5 mm inside a ball, no command."""
    hand = arm.kinematics(arm.home).capsules_world[-1]
    middle = 0.5 * (np.asarray(hand.p0) + np.asarray(hand.p1))
    out = np.array([middle[0], middle[1], 0.0]) / np.linalg.norm(middle[:2])
    ball = qpslide.Sphere(
        center=middle + out * (hand.radius + 0.03 - 0.005), radius=0.03, name="ball"
    )
    controller = qpslide.SlidingController(
        arm, qpslide.Scene([ball]), activation=activation
    )
    q, clearances, statuses, path = arm.home, [], [], 0.0
    for k in range(300):
        step = controller.step(q, np.zeros(3), DT)
        if k == 0:
            assert step.status == "recovering" and "ball" in step.reason
        after = arm.integrate(q, step.qdot, DT)
        fastest = np.linalg.norm(
            _capsule_points(arm, after) - _capsule_points(arm, q), axis=-1
        ).max()
        # no point faster than max_recovery_speed (0.25 m/s), to first order
        assert fastest / DT <= 0.25 * 1.05, fastest / DT
        clearances.append(step.min_clearance)
        statuses.append(step.status)
        path += np.linalg.norm(
            arm.kinematics(after).ee_position - arm.kinematics(q).ee_position
        )
        q = after
    assert clearances[0] < 0.0
    assert np.all(np.diff(clearances) >= -1e-9)  # always outward
    # out: within the band below d_s the rows do not push (half the gap)
    assert clearances[-1] >= SAFETY - 0.5 * TICK_ERROR - 1e-9
    assert np.abs(step.qdot).max() == 0.0 and step.status == "ok"  # and stopped
    # bounded: the hand travelled about the depth it had to leave, not a sweep
    assert path <= 3.0 * (SAFETY - clearances[0]), path


@pytest.mark.slow
@pytest.mark.parametrize("dt", [0.01, 0.05])
@pytest.mark.parametrize("task", ["position", "pose"])
def test_random_pushes_into_walls_keep_the_mesh_clearance(arm, task, dt):
    """Walls 3-12 cm in front of the hand, pushes at 0.05-0.25 m/s, 3 s each.

    At 20 Hz the post-solve bounds act (a long tick); at 100 Hz they do not.
    """
    geom = _collision_model(arm)
    rng = np.random.default_rng(19)
    for _ in range(6):
        wall, out, side = _wall(arm, gap=float(rng.uniform(0.03, 0.12)))
        controller = qpslide.SlidingController(
            arm,
            qpslide.Scene([wall]),
            task=task,
            activation="damper",
            safety_distance=SAFETY,
        )
        up = np.cross(out, side)
        direction = out + rng.uniform(-1.5, 1.5) * side + rng.uniform(-1, 1) * up
        push = rng.uniform(0.05, 0.25) * direction / np.linalg.norm(direction)
        v_user = push if task == "position" else np.concatenate([push, np.zeros(3)])
        q, ticks = arm.home, round(3.0 / dt)
        for k in range(ticks):
            step = controller.step(q, v_user, dt)
            q = arm.integrate(q, step.qdot, dt)
            assert step.min_clearance >= SAFETY - TICK_ERROR, (k, step.min_clearance)
            if k % (ticks // 30) == 0:
                clearance = _mesh_clearance(arm, geom, q, wall)
                assert clearance >= SAFETY - TICK_ERROR, (k, clearance, push)
