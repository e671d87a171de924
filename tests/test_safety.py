"""Closed-loop safety: bounded joint speeds, big ticks, singular starts, bad input.

The reproducers of the safety review, each on the real jaco3 and the
experiment's protected scene: whatever the start (inside a margin, near a
singularity, after a big tick) and whatever the command, no commanded joint
speed exceeds the URDF's limit, no tick moves a link farther than proximity
looked at, and the safety distance is kept up to the controller's stated
second-order error ``max_tick_error``.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import qpslide
from qpslide import HalfSpaceZone, Scene, SlidingController
from qpslide.experiment.task import default_task
from qpslide.robots import jaco3

ROBOT = jaco3()
TASK = default_task()
HOME = (0.0, math.pi, math.pi / 2)


def run(ctrl, theta, commands, dt):  # type: ignore[no-untyped-def]
    """Closed loop; (final q, steps, min clearance including the final q)."""
    q, steps = ROBOT.configuration(theta), []
    for v in commands:
        step = ctrl.step(q, v, dt)
        steps.append(step)
        q = ROBOT.integrate(q, step.qdot, dt)
    final = ctrl.step(q, [0.0, 0.0, 0.0], dt).min_clearance
    clearance = min([s.min_clearance for s in steps] + [final])
    return q, steps, clearance


def capsule_points(q):  # type: ignore[no-untyped-def]
    """Ends of every capsule, shape (2K, 3) [m]."""
    return np.asarray(ROBOT.kinematics(q).capsule_segments_world).reshape(-1, 3)


def test_the_urdf_velocity_limits_are_the_robots():
    np.testing.assert_allclose(ROBOT.velocity_limits, [0.6283185307] * 3, rtol=1e-9)
    assert ROBOT.reach_radii.shape == (3,) and np.all(ROBOT.reach_radii > 0.5)


def test_reach_radii_bound_the_speed_of_every_capsule_point():
    """|p_dot| <= sum_k |q_dot_k| R_k, checked by finite differences at random q."""
    rng = np.random.default_rng(3)
    for _ in range(50):
        lower = np.where(np.isfinite(ROBOT.lower), ROBOT.lower, -np.pi)
        upper = np.where(np.isfinite(ROBOT.upper), ROBOT.upper, np.pi)
        theta = rng.uniform(lower, upper)
        qdot = rng.standard_normal(3)
        q0 = ROBOT.configuration(theta)
        h = 1e-7
        speed = (
            np.linalg.norm(
                capsule_points(ROBOT.integrate(q0, qdot, h)) - capsule_points(q0),
                axis=1,
            )
            / h
        )
        bound = np.abs(qdot) @ ROBOT.reach_radii
        assert speed.max() <= bound * (1 + 1e-6)


@pytest.mark.parametrize("activation", ["paper", "damper"])
@pytest.mark.parametrize("dt, speed", [(0.01, 0.2), (0.1, 0.25)])
def test_joint_speeds_stay_within_the_urdf_limits(activation, dt, speed):
    """Random walks of the hand among the protected obstacles."""
    rng = np.random.default_rng(11)
    ctrl = SlidingController(
        ROBOT, TASK.protected, activation=activation, ignore=TASK.ignore
    )
    commands = []
    for _ in range(30):
        v = rng.standard_normal(3)
        commands += [v * speed / np.linalg.norm(v)] * 10
    _, steps, clearance = run(ctrl, HOME, commands, dt)
    rates = np.abs([s.qdot for s in steps])
    assert np.all(rates <= ROBOT.velocity_limits)
    assert rates.max() > 0.3 * ROBOT.velocity_limits.max()  # it did move
    assert clearance >= ctrl.activation.safety_distance - 5e-4


def test_the_velocity_rows_shape_the_answer_exactly():
    """Where 0.25 m/s needs more than 0.628 rad/s, the rows (not the post-solve
    scaling) bind: the answer is the exact projection on all the rows."""
    ctrl = SlidingController(ROBOT, Scene())
    q = ROBOT.configuration((0.0, 2.0, 2.6))
    step = ctrl.step(q, [0.0, 0.0, 0.25], 0.01)
    assert step.active == ("joint 3 velocity limit (+)",)
    assert step.scale == 1.0 and step.limited == ()
    expected = qpslide.solve(step.problem, [0.0, 0.0, 0.25], method="qp").velocity
    np.testing.assert_allclose(step.velocity, expected, atol=1e-9)
    assert step.qdot[2] == pytest.approx(ROBOT.velocity_limits[2], 1e-9)
    assert np.linalg.norm(step.velocity) < 0.25  # slowed, and slid


def test_a_joint_gets_speed_rows_exactly_when_the_speed_cap_can_reach_its_limit():
    ctrl = SlidingController(ROBOT, Scene())
    rng = np.random.default_rng(2)
    cap = max(ctrl.max_speed, ctrl.max_recovery_speed)
    seen = set()
    for _ in range(40):
        theta = (rng.uniform(-3, 3), rng.uniform(1.5, 4.5), rng.uniform(0.8, 2.7))
        q = ROBOT.configuration(theta)
        inverse = np.linalg.inv(ROBOT.end_effector_jacobian(q))
        labels = ctrl.step(q, [0.0, 0.0, 0.0], 0.01).problem.labels
        for k in range(3):
            reach = np.linalg.norm(inverse[k]) * cap > ROBOT.velocity_limits[k]
            has = f"joint {k + 1} velocity limit (+)" in labels
            assert has == reach, (theta, k)
            seen.add(has)
    assert seen == {True, False}


@pytest.mark.parametrize(
    "theta",
    [
        (0.0, math.pi, math.pi + 1e-4),  # elbow stretched, hand above the shoulder
        (0.0, math.pi, math.pi - 1e-4),
        (0.3, 2.5, math.pi + 2e-3),  # inside the elbow margin
    ],
)
def test_singular_starts_give_bounded_joint_speeds(theta):
    ctrl = SlidingController(ROBOT, Scene())
    q = ROBOT.configuration(theta)
    for v in np.vstack([np.eye(3), -np.eye(3)]) * 0.1:
        step = ctrl.step(q, v, 0.01)
        assert np.all(np.abs(step.qdot) <= ROBOT.velocity_limits)
        assert np.linalg.norm(step.velocity) <= 0.25 + 1e-12


def test_a_huge_command_is_clamped_to_the_speed_bound():
    ctrl = SlidingController(ROBOT, Scene())
    step = ctrl.step(ROBOT.home, [1e200, 0.0, 0.0], 0.01)
    assert step.limited[0] == "user speed"
    np.testing.assert_allclose(step.result.v_user, [0.25, 0.0, 0.0])
    assert np.linalg.norm(step.velocity) <= 0.25
    assert np.all(np.abs(step.qdot) <= ROBOT.velocity_limits)


def test_a_big_tick_is_scaled_to_what_proximity_looked_at():
    ctrl = SlidingController(ROBOT, TASK.protected, ignore=TASK.ignore)
    dt = 0.5
    q = ROBOT.home
    step = ctrl.step(q, [0.25, 0.0, 0.0], dt)
    assert "tick displacement" in step.limited or "tick error" in step.limited
    assert step.scale < 1.0
    moved = np.linalg.norm(
        capsule_points(ROBOT.integrate(q, step.qdot, dt)) - capsule_points(q), axis=1
    )
    d = ctrl.activation
    assert moved.max() <= d.detection_distance - d.safety_distance
    # each joint within the band its limit row watches, and the second-order
    # error of every capsule that has a record within the bound
    assert np.abs(step.qdot).max() * dt <= ctrl.bounds.joint_margin + 1e-15
    model = ctrl.bounds.error
    state = ROBOT.kinematics(q)
    watched = model.watched(step.proximities, state, dt)
    assert model.excess(step.qdot.tolist(), watched, dt) <= 1.0 + 1e-12
    np.testing.assert_allclose(
        step.velocity, step.scale * step.result.velocity, rtol=1e-15
    )


def test_the_displacement_bound_binds_when_the_error_bound_allows_big_ticks():
    ctrl = SlidingController(
        ROBOT, TASK.protected, ignore=TASK.ignore, max_tick_error=0.05
    )
    dt, q = 0.5, ROBOT.home
    step = ctrl.step(q, [0.25, 0.0, 0.0], dt)
    assert "tick displacement" in step.limited
    moved = np.linalg.norm(
        capsule_points(ROBOT.integrate(q, step.qdot, dt)) - capsule_points(q), axis=1
    )
    d = ctrl.activation
    assert step.scale < 1.0
    assert moved.max() <= d.detection_distance - d.safety_distance


PUSHES = [[0, 0, -0.25], [0.1, -0.2, -0.1], [0, -0.25, 0], [-0.2, -0.1, -0.1]]


@pytest.mark.parametrize("activation", ["paper", "damper"])
@pytest.mark.parametrize("v", PUSHES)
def test_big_ticks_keep_the_safety_distance(activation, v):
    """dt = 0.1 s at 0.25 m/s, pushing into the table, block and wall: the
    review saw 2.9 mm past the safety distance (damper) and a finger 380 mm
    through the floor (paper)."""
    ctrl = SlidingController(
        ROBOT, TASK.protected, activation=activation, ignore=TASK.ignore
    )
    q, _, clearance = run(ctrl, HOME, [v] * 60, 0.1)
    assert clearance >= ctrl.activation.safety_distance - 5e-4
    assert clearance < ctrl.activation.detection_distance  # it did get close
    angles = ROBOT.angles(q)
    assert np.all(angles[1:] >= ROBOT.lower[1:]) and np.all(
        angles[1:] <= ROBOT.upper[1:]
    )


def test_the_reviews_big_tick_start_stays_within_the_joint_limits():
    ctrl = SlidingController(
        ROBOT, TASK.protected, activation="paper", ignore=TASK.ignore
    )
    rng = np.random.default_rng(0)
    commands = []
    for _ in range(10):
        v = rng.standard_normal(3)
        commands += [0.25 * v / np.linalg.norm(v)] * 10
    _, steps, _ = run(ctrl, (-1.217, 3.396, 2.867), commands, 0.1)
    for s in steps:
        assert np.all(np.abs(s.qdot) <= ROBOT.velocity_limits)
    qs = [ROBOT.configuration((-1.217, 3.396, 2.867))]
    for s in steps:
        qs.append(ROBOT.integrate(qs[-1], s.qdot, 0.1))
    angles = np.array([ROBOT.angles(x) for x in qs])
    assert np.all(angles[:, 1:] >= ROBOT.lower[1:]) and np.all(
        angles[:, 1:] <= ROBOT.upper[1:]
    )
    assert np.all(np.abs(angles[:, 2] - math.pi) >= 0.15 - 1e-9)  # elbow margin


@pytest.mark.parametrize("tilt", [1.5e-7, 1e-6])
def test_a_tilted_floor_does_not_let_the_arm_into_a_box(tilt):
    """A floor tilted by a hair gives link_1 a row with |a| ~ 1e-9 and b/|a| ~
    -4.5e7; that row used to loosen the gate for the box's row: 25 mm inside."""
    scene = Scene(
        [
            HalfSpaceZone(
                point=(0, 0, 0.08),
                normal=(0, math.sin(tilt), math.cos(tilt)),
                name="floor",
            ),
            qpslide.Box(center=(0, -0.74, 0.55), size=(0.4, 0.2, 0.6), name="box"),
        ]
    )
    ctrl = SlidingController(
        ROBOT, scene, activation="damper", ignore=[("j2s6s200_link_base", "*")]
    )
    _, steps, clearance = run(ctrl, HOME, [[0, -0.01, 0]] * 1500, 0.01)
    assert clearance >= ctrl.activation.safety_distance - 1e-9
    assert steps[-1].min_clearance < ctrl.activation.safety_distance + 1e-3


# --------------------------------------------------------------------------- #
# Bad values refused where they are given
# --------------------------------------------------------------------------- #


@pytest.mark.parametrize("dt", [1e300, 2.0, math.inf, True])
def test_a_tick_longer_than_a_second_is_refused(dt):
    ctrl = SlidingController(ROBOT, Scene())
    with pytest.raises(qpslide.InvalidInputError) as err:
        ctrl.step(ROBOT.home, [0.0, 0.0, 0.0], dt)
    assert err.value.argument == "dt"


@pytest.mark.parametrize("extra", [None, [42], 42, "rows"])
def test_extra_must_be_limitations(extra):
    with pytest.raises(qpslide.InvalidInputError) as err:
        SlidingController(ROBOT, Scene(), extra=extra)
    assert err.value.argument == "extra"


@pytest.mark.parametrize(
    "kwargs, error",
    [
        (dict(method="foo"), qpslide.UnknownMethodError),
        (dict(method="qp", solver="foo"), qpslide.UnknownSolverError),
        (dict(solver="osqp"), qpslide.InvalidInputError),
        (dict(max_speed=0.0), qpslide.InvalidInputError),
        (dict(velocity_limit_scale=1.5), qpslide.InvalidInputError),
        (dict(max_tick_error=-1.0), qpslide.InvalidInputError),
        (dict(method="paper"), qpslide.InvalidInputError),  # b < 0 rows always
    ],
)
def test_bad_options_are_refused_at_construction(kwargs, error):
    with pytest.raises(error):
        SlidingController(ROBOT, Scene(), **kwargs)


def test_an_unknown_on_infeasible_is_refused_even_when_feasible():
    problem = qpslide.HalfSpaces([[1.0, 0.0, 0.0]])
    with pytest.raises(qpslide.InvalidInputError) as err:
        qpslide.solve(problem, [1.0, 0.0, 0.0], on_infeasible="foo")
    assert err.value.argument == "on_infeasible"


def segment_box_distance(p0, p1, center, half):  # type: ignore[no-untyped-def]
    """Distance of segment [p0, p1] to an axis-aligned box (ternary search:
    the distance of a point to a convex set is convex along a segment)."""

    def point(p):  # type: ignore[no-untyped-def]
        return float(np.linalg.norm(np.maximum(np.abs(p - center) - half, 0.0)))

    lo, hi = 0.0, 1.0
    for _ in range(100):
        a, b = lo + (hi - lo) / 3, hi - (hi - lo) / 3
        if point(p0 + a * (p1 - p0)) <= point(p0 + b * (p1 - p0)):
            hi = b
        else:
            lo = a
    return min(point(p0), point(p1), point(p0 + 0.5 * (lo + hi) * (p1 - p0)))


def clearance(q, center, half):  # type: ignore[no-untyped-def]
    """Smallest distance of a moving capsule to the box [m], base excluded."""
    segments = np.asarray(ROBOT.kinematics(q).capsule_segments_world)
    return min(
        segment_box_distance(s[0], s[1], center, half) - float(c.radius)
        for s, c in zip(segments, ROBOT.capsules, strict=True)
        if c.name != "j2s6s200_link_base"
    )


def test_sliding_along_a_pillar_keeps_the_safety_distance_to_max_tick_error():
    """Pressing on a face and sliding back and forth at dt = 0.1 s: every tick's
    second-order error points into the face (the path bends toward joint 1's
    axis); the recovery undoes a small violation within the tick, so the errors
    do not add up (judged by an independent segment-box distance)."""
    center, size = np.array([0.25, 0.0, 0.175]), np.array([0.1, 0.8, 0.35])
    scene = qpslide.Scene([qpslide.Box(center=center, size=size, name="pillar")])
    ctrl = qpslide.SlidingController(
        ROBOT, scene, activation="damper", ignore=[("j2s6s200_link_base", "*")]
    )
    dt = 0.1
    q = ROBOT.configuration((1.551, 2.974, 5.266))  # hand outside the pillar
    assert clearance(q, center, size / 2) > ctrl.activation.detection_distance - 0.01
    worst = np.inf
    for t in range(80):  # press on the face and slide sideways, back and forth
        side = 1.0 if (t // 6) % 2 == 0 else -1.0
        step = ctrl.step(q, [-0.05, 0.25 * side, 0.0], dt)
        q = ROBOT.integrate(q, step.qdot, dt)
        worst = min(worst, clearance(q, center, size / 2))
    assert worst < ctrl.activation.detection_distance  # it did slide along it
    # the safety distance to within max_tick_error, after 80 ticks of sliding:
    # each tick's error is inward here, and used to pile up to 1.6 mm
    assert worst >= ctrl.activation.safety_distance - 5e-4


BAD_VALUES = {
    "scene of an int": lambda: qpslide.Scene(5),
    "integrate dt None": lambda: ROBOT.integrate(ROBOT.home, [0.0, 0.0, 0.0], None),
    "integrate qdot str": lambda: ROBOT.integrate(ROBOT.home, "abc", 0.01),
    "configuration of str": lambda: ROBOT.configuration(["a", "b", "c"]),
    "integrate NaN q": lambda: ROBOT.integrate(
        np.array([math.nan, 0.0, 3.0, 1.5]), [0.0, 0.0, 0.0], 0.01
    ),
    "integrate non-unit pair": lambda: ROBOT.integrate(
        np.array([-2.0, 0.0, 3.0, 1.5]), [0.0, 0.0, 0.0], 0.01
    ),
    "step dt True": lambda: qpslide.SlidingController(ROBOT, qpslide.Scene()).step(
        ROBOT.home, [0.0, 0.0, 0.0], True
    ),
}


@pytest.mark.parametrize("case", sorted(BAD_VALUES))
def test_bad_values_raise_a_qpslide_error(case):
    with pytest.raises(qpslide.QPSlideError):
        BAD_VALUES[case]()
