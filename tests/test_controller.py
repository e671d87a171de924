"""Closed-loop tests of qpslide.controller with the 3-dof JACO (dt = 0.01 s).

What is asserted, per activation mode:

* ``"damper"``: every clearance that starts above its safety distance stays above
  it up to a small tolerance (second-order terms of one tick), angular ones
  (joint limits, elbow) exactly;
* ``"paper"``: a detected limitation is not approached any further: the
  clearance stays within one tick of motion (0.1 m/s * 0.01 s) below the
  detection distance;
* both: the user's velocity slides (progress along the free directions), stops
  in a corner, the elbow is stopped without stopping the task.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import qpslide
from qpslide.controller import (
    ControllerStep,
    SingularJacobianError,
    SlidingController,
)
from qpslide.errors import ConfigurationError, InvalidInputError
from qpslide.geometry import Box, HalfSpaceZone, Sphere
from qpslide.limitations.joint_limits import locked_joint_normal
from qpslide.robots import jaco3
from qpslide.scene import Scene

DT = 0.01
SPEED = 0.1
D_I, D_S = 0.05, 0.01
STEP = SPEED * DT  # largest end-effector motion per tick [m]
P = "j2s6s200_"


@pytest.fixture(scope="module")
def robot():
    return jaco3()


def user(direction):
    d = np.asarray(direction, dtype=float)
    return SPEED * d / np.linalg.norm(d)


def run(robot, scene, v, steps, q0=None, **kwargs):
    ctrl = SlidingController(
        robot, scene, detection_distance=D_I, safety_distance=D_S, **kwargs
    )
    qs, ticks = ctrl.rollout(robot.home if q0 is None else q0, v, DT, steps)
    ee = np.array([robot.end_effector_position(q) for q in qs])
    return qs, ticks, ee


def clearances(robot, scene, qs, d=1.0):
    """Smallest proximity distance of each configuration (own computation)."""
    out = []
    for q in qs:
        caps = robot.kinematics(q).capsules_world
        recs = qpslide.proximity.proximities(caps, scene, d)
        out.append(min((r.distance for r in recs), default=math.inf))
    return np.array(out)


def check_clearance(mode, c):
    if mode == "damper":
        assert c.min() >= D_S - 1e-3
    else:
        assert c.min() >= D_I - STEP - 1e-3


# A wall in front of the hand (y < -0.65), a table under it (z < 0.55), a side
# wall (x > 0.2); the hand starts at (0.0098, -0.5748, 0.6855), 4-8 cm away.
WALL = Box(center=(0, -0.9, 0.7), size=(2, 0.5, 2), name="wall")
TABLE = Box(center=(0, -0.6, 0.3), size=(2, 0.6, 0.5), name="table")
SIDE = Box(center=(0.45, -0.6, 0.7), size=(0.5, 0.6, 1.0), name="side")


# --------------------------------------------------------------------------- #
# Errors and one tick
# --------------------------------------------------------------------------- #


def test_one_tick_in_an_empty_scene(robot):
    ctrl = SlidingController(robot, Scene())
    v = np.array([0.03, -0.02, 0.01])
    out = ctrl.step(robot.home, v, DT)
    assert isinstance(out, ControllerStep)
    np.testing.assert_array_equal(out.velocity, v)
    J = robot.end_effector_jacobian(robot.home)
    np.testing.assert_allclose(J @ out.qdot, v, atol=1e-14)
    assert out.active == () and out.min_clearance == math.inf
    # only (some of) the joints' speed limits, never binding at this speed
    assert set(out.problem.labels) <= {
        f"joint {k} velocity limit ({s})" for k in (1, 2, 3) for s in "-+"
    }
    assert out.scale == 1.0 and out.limited == ()


@pytest.mark.parametrize(
    "q",
    [
        np.zeros(3),
        np.array([1.0, 0.0, math.nan, 1.5]),
        np.array([1.0, 0.0, 0.5, 1.5]),  # joint 2 below its limit 0.82
    ],
)
def test_bad_configuration_raises(robot, q):
    with pytest.raises(ConfigurationError, match="q"):
        SlidingController(robot, Scene()).step(q, [0, 0, 0.1], DT)


@pytest.mark.parametrize("v", [[0.1, 0.0], [0.0, math.nan, 0.0], [0, 0, math.inf]])
def test_bad_user_velocity_raises(robot, v):
    with pytest.raises(InvalidInputError, match="v_user"):
        SlidingController(robot, Scene()).step(robot.home, v, DT)


@pytest.mark.parametrize("dt", [0.0, -0.01, math.inf, math.nan, 1e-7, 1e-200])
def test_bad_dt_raises(robot, dt):
    with pytest.raises(InvalidInputError, match="dt"):
        SlidingController(robot, Scene()).step(robot.home, [0, 0, 0.1], dt)


def test_singular_jacobian_raises_when_strict(robot):
    q = robot.configuration([0.0, 2.0, math.pi])  # arm stretched
    with pytest.raises(SingularJacobianError, match="singular"):
        SlidingController(robot, Scene(), strict=True).step(q, [0, 0, 0.1], DT)


def test_singular_jacobian_solved_in_joint_space(robot):
    """Not strict: a stretched jaco3 (det J = 0) is a valid q; the tick's rows
    are solved over q̇, where nothing is inverted, and the elbow row moves the
    arm back out of the singular set."""
    q = robot.configuration([0.0, 2.0, math.pi])
    ctrl = SlidingController(robot, Scene())
    step = ctrl.step(q, [0, 0, 0.1], DT)
    assert step.joint_space and step.status in ("ok", "slowed", "recovering")
    rates = step.joint_rows.normals @ step.qdot
    assert np.all(rates >= np.minimum(step.joint_rows.offsets, 0.0) - 1e-12)
    assert step.qdot[2] != 0.0  # the elbow leaves pi


@pytest.mark.parametrize(
    "kwargs",
    [
        {"activation": "spring"},
        {"safety_distance": 0.06},
        {"damper_gain": -1.0},
        {"joint_margin": 0.0},
        {"elbow_margin": 0.0},
        {"shoulder_radius": -0.1},
        {"self_pairs": [(P + "link_1", "nolink")]},
    ],
)
def test_bad_parameters_raise(robot, kwargs):
    with pytest.raises(InvalidInputError):
        SlidingController(robot, Scene(), **kwargs)


def test_unknown_method_raises(robot):
    with pytest.raises(qpslide.UnknownMethodError):
        SlidingController(robot, Scene(), method="magic").step(
            robot.home, [0, 0, 0.1], DT
        )


def test_penetration_recovers_with_least_violation(robot):
    """Two violated walls facing each other: infeasible rows, least violation."""
    ee = robot.end_effector_position(robot.home)
    scene = Scene(
        [
            HalfSpaceZone(
                point=ee + np.array([0, 0.01, 0]), normal=(0, 1, 0), name="front"
            ),
            HalfSpaceZone(
                point=ee + np.array([0, -0.01, 0]), normal=(0, -1, 0), name="back"
            ),
        ]
    )
    out = SlidingController(robot, scene, shoulder_radius=None).step(
        robot.home, [0, 0, 0.1], DT
    )
    assert out.min_clearance < 0
    assert out.result.relaxation is not None
    assert np.isfinite(out.qdot).all()


# --------------------------------------------------------------------------- #
# Closed loop: obstacles
# --------------------------------------------------------------------------- #


@pytest.mark.parametrize("mode", ["paper", "damper"])
@pytest.mark.parametrize("kind", ["box", "zone"])
def test_pushing_into_a_wall_at_an_angle_slides_along_it(robot, mode, kind):
    wall = (
        WALL
        if kind == "box"
        else HalfSpaceZone(point=(0, -0.65, 0), normal=(0, 1, 0), name="wall")
    )
    scene = Scene([wall])
    v = user([1, -1, 0])  # 45 degrees into the wall
    steps = 300
    qs, ticks, ee = run(robot, scene, v, steps, activation=mode)
    c = clearances(robot, scene, qs)
    assert c[0] > D_I  # starts undetected
    check_clearance(mode, c)
    seen = np.array([t.min_clearance for t in ticks])
    near = c[:-1] < D_I
    assert near.sum() > 100
    np.testing.assert_allclose(seen[near], c[:-1][near], atol=1e-9)
    assert np.all(np.isinf(seen[~near]))
    assert any(any("wall" in lab for lab in t.active) for t in ticks)
    tangential = v[0] * DT * steps
    assert ee[-1, 0] - ee[0, 0] > 0.6 * tangential  # slides along x
    # the hand does not get through the wall plane
    assert ee[:, 1].min() > -0.65


@pytest.mark.parametrize("mode", ["paper", "damper"])
def test_pushing_into_an_edge_slides_along_the_edge(robot, mode):
    scene = Scene([WALL, TABLE])
    v = user([1, -1, -1])
    steps = 300
    qs, ticks, ee = run(robot, scene, v, steps, activation=mode)
    check_clearance(mode, clearances(robot, scene, qs))
    last = ticks[-1]
    assert any("wall" in lab for lab in last.active)
    assert any("table" in lab for lab in last.active)
    # at the end the motion is along the edge (x), not into either obstacle
    assert last.velocity[0] > 0.3 * v[0]
    assert abs(last.velocity[1]) < 0.2 * last.velocity[0]
    assert abs(last.velocity[2]) < 0.2 * last.velocity[0]
    assert ee[-1, 0] - ee[0, 0] > 0.5 * v[0] * DT * steps


@pytest.mark.parametrize("mode", ["paper", "damper"])
def test_pushing_into_a_corner_stops(robot, mode):
    scene = Scene([WALL, TABLE, SIDE])
    v = user([1, -1, -1])
    qs, ticks, ee = run(robot, scene, v, 300, activation=mode)
    check_clearance(mode, clearances(robot, scene, qs))
    assert {
        o
        for t in ticks[-1:]
        for o in ("wall", "table", "side")
        if any(o in lab for lab in t.active)
    } == {"wall", "table", "side"}
    # stopped: the last second moved less than 5 % of what was commanded
    assert np.linalg.norm(ee[-1] - ee[-101]) < 0.05 * SPEED * 1.0
    assert np.linalg.norm(ticks[-1].velocity) < 0.05 * SPEED


@pytest.mark.parametrize("mode", ["paper", "damper"])
def test_obstacle_met_by_the_elbow_stops_the_elbow_not_the_task(robot, mode):
    # A ball 15 cm behind the elbow (elbow at y = 0, z = 0.686); the user pulls
    # the hand back and up: the upper arm tilts back toward the ball.
    ball = Sphere(center=(0.0, 0.15, 0.70), radius=0.03, name="ball")
    scene = Scene([ball])
    v = user([0, 1, 1])
    steps = 200
    qs, ticks, ee = run(robot, scene, v, steps, activation=mode)
    free_qs, _, free_ee = run(robot, Scene(), v, steps, activation=mode)
    c = clearances(robot, scene, qs)
    c_free = clearances(robot, scene, free_qs)
    assert c_free.min() < 0  # without the limitation the arm would hit the ball
    check_clearance(mode, c)
    arm = {P + "link_2", P + "link_3"}
    assert any(lab.split(" @ ")[-1] in arm for t in ticks for lab in t.active)
    # the end-effector is far from the ball: only the arm meets it
    assert all(np.linalg.norm(e - ball.center) > 0.3 for e in ee)
    # the task goes on: the hand keeps rising at a good fraction of the command
    assert ee[-1, 2] - ee[0, 2] > 0.5 * v[2] * DT * steps
    assert free_ee[-1, 1] - free_ee[0, 1] > ee[-1, 1] - ee[0, 1]


# --------------------------------------------------------------------------- #
# Closed loop: joint limits and singularities
# --------------------------------------------------------------------------- #


def _toward_limit(robot, q0, k, side, tangential=0.5):
    """Fixed user velocity driving joint k to the limit, plus a sliding part."""
    J = robot.end_effector_jacobian(q0)
    r = locked_joint_normal(J, k)  # + direction of qdot_k
    r /= np.linalg.norm(r)
    t = np.cross(r, [0.0, 0.0, 1.0])
    t /= np.linalg.norm(t)
    return user((-r if side == "lower" else r) + tangential * t)


@pytest.mark.parametrize("mode", ["paper", "damper"])
@pytest.mark.parametrize(
    ("k", "side", "angles"),
    [
        (1, "lower", (0.0, 1.07, math.pi / 2)),
        (1, "upper", (0.0, 5.21, math.pi / 2)),
        (2, "lower", (0.0, math.pi - 0.5, 0.58)),
        (2, "upper", (0.0, math.pi + 0.5, 5.70)),
    ],
)
def test_joint_driven_into_its_limit_stops_there_and_slides(
    robot, mode, k, side, angles
):
    q0 = robot.configuration(np.array(angles))
    v = _toward_limit(robot, q0, k, side)
    margin = 0.1
    qs, ticks, ee = run(
        robot, Scene(), v, 300, q0=q0, activation=mode, joint_margin=margin
    )
    th = np.array([robot.angles(q) for q in qs])[:, k]
    limit = robot.lower[k] if side == "lower" else robot.upper[k]
    gap = (th - limit) if side == "lower" else (limit - th)
    assert gap[0] > margin  # starts outside the band
    assert gap.min() >= -1e-9  # never beyond the limit
    if mode == "damper":  # reaches the limit
        assert gap[-1] < 0.01
    else:  # stops as soon as the limit is detected, one tick late at most
        assert margin - 0.05 < gap[-1] <= margin
    assert f"joint {k + 1} {side} limit" in ticks[-1].active
    # slides: still moving at a good fraction of the commanded speed
    assert np.linalg.norm(ee[-1] - ee[-51]) > 0.2 * SPEED * 0.5


@pytest.mark.parametrize("mode", ["paper", "damper"])
def test_stretching_toward_the_elbow_singularity_stays_away_and_slides(robot, mode):
    ee0 = robot.end_effector_position(robot.home)
    shoulder = np.array([0.0, 0.0, 0.2755])  # joint 2 axis height
    out = (ee0 - shoulder) / np.linalg.norm(ee0 - shoulder)
    v = user(out + np.array([0.5, 0.0, 0.0]))
    margin = 0.15
    qs, ticks, ee = run(robot, Scene(), v, 400, activation=mode, elbow_margin=margin)
    th3 = np.array([robot.angles(q) for q in qs])[:, 2]
    assert np.abs(th3 - math.pi).min() >= margin - 1e-9
    assert "elbow singularity" in ticks[-1].active
    dets = [abs(np.linalg.det(robot.end_effector_jacobian(q))) for q in qs]
    # |det J| = a2 L3 |sin θ3| |ρ|; with |θ3 - π| >= 0.15 it stays bounded below
    assert min(dets) > 0.41 * 0.5748 * math.sin(margin) * 0.05
    assert np.linalg.norm(ee[-1] - ee[-51]) > 0.2 * SPEED * 0.5


@pytest.mark.parametrize("mode", ["paper", "damper"])
def test_pushing_toward_the_shoulder_axis_stays_outside_and_slides(robot, mode):
    radius = 0.1
    v = user([0.1, 1.0, 0.0])  # toward joint 1's axis (the z axis)
    qs, ticks, ee = run(robot, Scene(), v, 700, activation=mode, shoulder_radius=radius)
    rho = np.hypot(ee[:, 0], ee[:, 1])
    if mode == "damper":
        assert rho.min() >= radius + D_S - 1e-3
    else:
        assert rho.min() >= radius + D_I - STEP - 1e-3
    assert any("shoulder singularity" in t.active for t in ticks)
    dets = [abs(np.linalg.det(robot.end_effector_jacobian(q))) for q in qs]
    lateral = 0.0098
    rho_min = math.sqrt((radius + D_S - 1e-3) ** 2 - lateral**2)
    assert min(dets) > 0.41 * 0.5748 * 0.5 * rho_min  # sin θ3 > 0.5 on this path
    assert np.linalg.norm(ee[-1] - ee[-51]) > 0.2 * SPEED * 0.5


# --------------------------------------------------------------------------- #
# Same trajectory with every solver
# --------------------------------------------------------------------------- #


@pytest.mark.parametrize("solver", qpslide.installed_solvers())
def test_qp_backends_give_the_enumeration_trajectory(robot, solver):
    scene = Scene([WALL, TABLE, SIDE])
    v = user([1, -1, -1])
    ref, ref_ticks, _ = run(robot, scene, v, 250, activation="damper")
    qs, ticks, _ = run(
        robot, scene, v, 250, activation="damper", method="qp", solver=solver
    )
    assert max(len(t.active) for t in ref_ticks) >= 3  # rows actually shape it
    assert all(t.result.method == "qp" and t.result.solver == solver for t in ticks)
    np.testing.assert_allclose(qs, ref, atol=1e-6, rtol=0)


# --------------------------------------------------------------------------- #
# Extensions: extra limitations, ignored pairs
# --------------------------------------------------------------------------- #


class NoDescent:
    """A user limitation: the end-effector must not move down (v_z >= 0)."""

    def rows(self, tick):
        from qpslide.limitations import Rows

        return Rows.build(np.array([[0.0, 0.0, 1.0]]), np.zeros(1), ["no descent"])


def test_extra_limitations_are_applied(robot):
    ctrl = SlidingController(robot, Scene(), extra=[NoDescent()])
    out = ctrl.step(robot.home, [0.05, 0.0, -0.05], DT)
    np.testing.assert_allclose(out.velocity, [0.05, 0.0, 0.0], atol=1e-12)
    assert out.active == ("no descent",)


def test_base_below_a_floor_zone_is_reported_unless_ignored(robot):
    floor = Scene([HalfSpaceZone(point=(0, 0, 0), normal=(0, 0, 1), name="floor")])
    out = SlidingController(robot, floor).step(robot.home, [0, 0, -0.1], DT)
    assert out.unavoidable == (f"zone floor @ {P}link_base",)
    np.testing.assert_array_equal(out.velocity, [0, 0, -0.1])  # nothing else near
    quiet = SlidingController(robot, floor, ignore=[(P + "link_base", "floor")])
    assert quiet.step(robot.home, [0, 0, -0.1], DT).unavoidable == ()


def test_ignored_pairs_do_not_count_in_the_clearance():
    robot = jaco3()
    table = qpslide.HalfSpaceZone(point=(0, 0, 0.05), normal=(0, 0, 1), name="table")
    seen = qpslide.SlidingController(robot, qpslide.Scene([table]))
    quiet = qpslide.SlidingController(
        robot, qpslide.Scene([table]), ignore=[("j2s6s200_link_base", "*")]
    )
    assert seen.step(robot.home, [0, 0, 0.0], 0.01).min_clearance < 0  # base below z
    assert quiet.step(robot.home, [0, 0, 0.0], 0.01).min_clearance == float("inf")


def test_a_self_pair_is_ignored_whichever_name_comes_first(robot):
    # records of a self pair name its first capsule as `link`: ignoring the
    # second one, with "*" or the pair reversed, must skip them too
    q = robot.configuration([0.0, math.pi, 0.34])  # forearm folded to the shoulder
    first, second = P + "link_1", P + "link_3"
    label = f"self {first}/{second}"
    base = SlidingController(robot, Scene(), activation="damper")
    seen = base.step(q, [0, 0, -0.1], DT)
    assert label in seen.problem.labels
    assert seen.min_clearance < 0.05  # the pair's distance
    for ignore in ([(second, "*")], [(second, first)], [(first, second)]):
        ctrl = SlidingController(robot, Scene(), activation="damper", ignore=ignore)
        step = ctrl.step(q, [0, 0, -0.1], DT)
        assert label not in step.problem.labels
        assert step.min_clearance == math.inf  # nothing else near


@pytest.mark.parametrize("steps", [2.7, -1, math.nan, None, "3", True])
def test_rollout_refuses_a_bad_number_of_steps(robot, steps):
    with pytest.raises(InvalidInputError, match="steps"):
        SlidingController(robot, Scene()).rollout(robot.home, [0.1, 0, 0], DT, steps)


def test_rollout_checks_its_inputs_even_for_zero_steps(robot):
    ctrl = SlidingController(robot, Scene())
    qs, ticks = ctrl.rollout(robot.home, [0.1, 0, 0], DT, np.int64(0))
    assert qs.shape == (1, robot.nq) and ticks == []
    for v, dt in (([math.nan, 0, 0], DT), ([0.1, 0, 0], -0.01)):
        with pytest.raises(InvalidInputError):
            ctrl.rollout(robot.home, v, dt, 0)


def test_a_recovery_the_hand_can_barely_drive_is_slowed_not_spun(robot):
    # link_1 below a table tilted 0.57 deg: the end-effector barely moves its
    # witness point, so leaving at recovery_speed needed ~190 m/s (330 rad/s)
    table = HalfSpaceZone(point=(0, 0, 0.2), normal=(0, 0.01, 1), name="table")
    label = f"zone table @ {P}link_1"
    for cap in (0.25, 0.05):
        ctrl = SlidingController(
            robot,
            Scene([table]),
            activation="damper",
            ignore=[(P + "link_base", "*")],
            max_recovery_speed=cap,
        )
        q, before = robot.home, None
        for _ in range(5):
            step = ctrl.step(q, [0.0, 0.0, 0.0], DT)
            assert np.linalg.norm(step.velocity) <= cap * (1 + 1e-9)
            assert np.abs(step.qdot).max() < 1.0  # rad/s
            assert step.slowed == (label,) and label in step.active
            if before is not None:
                assert step.min_clearance >= before - 1e-12  # never worse
            before = step.min_clearance
            q = robot.integrate(q, step.qdot, DT)
    with pytest.raises(InvalidInputError, match="max_recovery_speed"):
        SlidingController(robot, Scene(), max_recovery_speed=0.0)


def test_rows_capped_lowers_only_the_recoveries_that_ask_too_much():
    import pickle

    from qpslide.limitations import Rows

    rows = Rows.of_floats(
        [(1e-3, 0.0, 0.0), (0.0, 2.0, 0.0), (0.0, 0.0, 1e-3), (1.0, 1.0, 0.0)],
        [0.02, 0.02, -0.5, math.nan],
        ["tiny", "fine", "approach", "broken"],
    )
    capped = rows.capped(0.25)
    a, b = capped.floats()
    assert b[0] == pytest.approx(0.25e-3) and b[1:3] == (0.02, -0.5)
    assert math.isnan(b[3]) and a == rows.floats()[0]
    assert capped.slowed == ("tiny",) and rows.slowed == ()
    assert rows.capped(100.0) is rows  # nothing to lower
    again = pickle.loads(pickle.dumps(capped))
    assert again.slowed == ("tiny",)
    np.testing.assert_array_equal(again.offsets, capped.offsets)  # (NaN too)
    both = Rows.concatenate([capped, Rows.of_floats([(1.0, 0, 0)], [0.0], ["x"])])
    assert both.slowed == ("tiny",)


def test_one_detection_distance_default_for_scene_and_controller(robot):
    import inspect

    from qpslide.scene import DETECTION_DISTANCE

    default = inspect.signature(SlidingController).parameters["detection_distance"]
    assert default.default is DETECTION_DISTANCE
    assert Scene().detection_distance == DETECTION_DISTANCE
    controller = SlidingController(robot, Scene())
    assert controller.activation.detection_distance == DETECTION_DISTANCE
