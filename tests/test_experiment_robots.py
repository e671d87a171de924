"""The experiment on the other arms: jaco6 and the Panda (``--robot``).

The placed scene keeps jaco3's, its way points are reachable within the joint
limits and the start is free; a short trial of every condition runs on each arm
and sliding keeps every protected limitation.
"""

from __future__ import annotations

import numpy as np
import pytest

from qpslide import cli
from qpslide.errors import InvalidInputError
from qpslide.experiment import task as task_module
from qpslide.experiment.conditions import CONDITIONS
from qpslide.experiment.participants import draw_participants
from qpslide.experiment.runner import ROBOT_FACTORIES, run_experiment
from qpslide.experiment.task import (
    IGNORE,
    PLACEMENTS,
    ROBOTS,
    WAYPOINT_RADIUS,
    default_task,
    singularity_task,
)
from qpslide.experiment.trial import make_controllers, run_trial
from qpslide.proximity import proximities

OTHERS = ("jaco6", "panda")


@pytest.fixture(scope="module", params=OTHERS)
def arm(request):
    robot = ROBOT_FACTORIES[request.param]()
    task = default_task(request.param)
    return robot, task


def _ik(robot, target, angles):
    """Damped least squares to ``target``, clipped inside the joint limits."""
    a = np.array(angles, dtype=float)
    lo = np.where(np.isfinite(robot.lower), robot.lower + 1e-3, -np.inf)
    hi = np.where(np.isfinite(robot.upper), robot.upper - 1e-3, np.inf)
    for _ in range(300):
        state = robot.kinematics(robot.configuration(a))
        error = target - state.ee_position
        if np.linalg.norm(error) < 1e-6:
            break
        J = state.ee_jacobian
        step = J.T @ np.linalg.solve(J @ J.T + 1e-3 * np.eye(3), error)
        a = np.clip(a + step * min(1.0, 0.2 / np.linalg.norm(step)), lo, hi)
    return a, float(
        np.linalg.norm(target - robot.end_effector_position(robot.configuration(a)))
    )


def test_the_command_line_offers_the_tasks_robots():
    assert cli.EXPERIMENT_ROBOTS == ROBOTS == tuple(ROBOT_FACTORIES)
    assert task_module.ROBOTS == tuple(PLACEMENTS) == tuple(IGNORE)


def test_an_unknown_robot_is_refused_with_what_exists():
    with pytest.raises(InvalidInputError, match="jaco6"):
        default_task("ur5")
    with pytest.raises(InvalidInputError, match="singularities"):
        singularity_task("panda")
    with pytest.raises(InvalidInputError, match="placed for 'jaco6'"):
        run_experiment(task=default_task("jaco6"), robot="panda", participants=1)


def test_jaco3s_task_is_not_moved():
    assert PLACEMENTS["jaco3"].identity
    base = default_task()
    placed = base.placed("jaco3")
    assert placed.protected is base.protected and placed.unprotected is base.unprotected
    np.testing.assert_array_equal(placed.waypoints, base.waypoints)
    np.testing.assert_array_equal(base.start_angles, [0.0, np.pi, np.pi / 2])


@pytest.mark.parametrize("robot", OTHERS)
def test_the_whole_scene_moves_as_one_rigid_body(robot):
    base, placed = default_task(), default_task(robot)
    R, t = PLACEMENTS[robot].rotation, np.asarray(PLACEMENTS[robot].offset)
    np.testing.assert_allclose(placed.waypoints, base.waypoints @ R.T + t)
    for scene_a, scene_b in (
        (base.protected, placed.protected),
        (base.unprotected, placed.unprotected),
    ):
        assert [i.name for i in scene_a.items] == [i.name for i in scene_b.items]
        for a, b in zip(scene_a.obstacles, scene_b.obstacles, strict=True):
            np.testing.assert_allclose(b.bounding_center, R @ a.bounding_center + t)
            assert b.bounding_radius == pytest.approx(a.bounding_radius)
    # a point's distance to every obstacle is kept
    point = np.array([0.1, -0.3, 0.4])
    for a, b in zip(base.protected.obstacles, placed.protected.obstacles, strict=True):
        assert _distance(point, a) == pytest.approx(
            _distance(R @ point + t, b), abs=1e-9
        )
    table = placed.protected["table"]
    np.testing.assert_allclose(table.normal, [0.0, 0.0, 1.0])


def _distance(point, obstacle):
    import coal

    sphere = coal.Sphere(1e-9)
    request, result = coal.DistanceRequest(), coal.DistanceResult()
    coal.distance(
        obstacle.geometry,
        obstacle.placement,
        sphere,
        coal.Transform3s(np.eye(3), point),
        request,
        result,
    )
    return result.min_distance


def test_the_panda_faces_the_wall():
    task = default_task("panda")
    wall = task.protected["wall"]
    assert wall.bounding_center[0] > 0.8 and abs(wall.bounding_center[1]) < 1e-12
    assert task.protected["post"].bounding_center[0] < 0  # behind the base


def test_every_way_point_is_reachable_within_the_joint_limits(arm):
    robot, task = arm
    angles = task.start_angles
    for k, w in enumerate(task.waypoints):
        angles, miss = _ik(robot, w, angles)
        assert miss < 0.5 * WAYPOINT_RADIUS, (robot.name, k, miss)
        assert np.all(angles >= robot.lower) and np.all(angles <= robot.upper)


def test_the_start_is_inside_the_limits_and_clear_of_the_scene(arm):
    robot, task = arm
    a = task.start_angles
    assert a.shape == (robot.nv,)
    finite = np.isfinite(robot.lower)
    assert np.all(a[finite] > robot.lower[finite] + 0.25)
    assert np.all(a[finite] < robot.upper[finite] - 0.25)
    state = robot.kinematics(robot.configuration(a))
    detection = task.protected.detection_distance
    near = [
        p
        for p in proximities(state.capsules_world, task.protected, detection)
        if not any(
            p.link == link and other in ("*", p.other) for link, other in task.ignore
        )
    ]
    assert near == []
    # the hand starts where jaco3's does, placed
    jaco3_start = np.array([0.0098, -0.5748, 0.6855])
    expected = PLACEMENTS[robot.name].points(jaco3_start)
    assert np.linalg.norm(state.ee_position - expected) < 0.015


@pytest.fixture(scope="module")
def controllers(arm):
    robot, task = arm
    return make_controllers(robot, task)


@pytest.mark.parametrize("condition", CONDITIONS)
def test_a_short_trial_of_every_condition_runs(arm, controllers, condition):
    robot, task = arm
    model = draw_participants(1, 0, "along")[0].full
    result, path = run_trial(
        robot, task, controllers, condition, model, 1, time_out=1.0, record=True
    )
    assert path.shape == (50, 3) and np.isfinite(path).all()
    assert not result.faulted
    moved = np.linalg.norm(path[-1] - path[0])
    assert moved > 0.02  # toward W1 at the operator's speed


def test_sliding_reaches_the_first_way_point_on_the_block_and_keeps_clear(
    arm, controllers
):
    robot, task = arm
    model = draw_participants(1, 0, "along")[0].full
    result, _ = run_trial(robot, task, controllers, "slide", model, 2, time_out=12.0)
    assert result.waypoints_crossed >= 1
    assert result.protected_violations == 0 and result.max_penetration_m == 0.0
    assert result.max_speed_ratio <= 1.0 + 1e-9
    assert result.active_share.get("obstacle block", 0.0) > 0.0


def _segment_distance(p0, p1, q0, q1, samples=201):
    s = np.linspace(0.0, 1.0, samples)[:, None]
    P, Q = p0 + s * (p1 - p0), q0 + s * (q1 - q0)
    return np.linalg.norm(P[:, None] - Q[None], axis=2).min()


def test_jaco6s_dropped_wrist_pairs_cannot_meet_within_the_narrowed_range():
    robot, task = ROBOT_FACTORIES["jaco6"](), default_task("jaco6")
    assert set(task.dropped_self_pairs) <= set(robot.self_collision_pairs)
    names = robot.kinematics(robot.home).capsule_names
    ((k, lo, hi),) = task.joint_ranges
    rng = np.random.default_rng(0)
    closest = np.inf
    for _ in range(600):
        a = robot.angles(robot.home)
        a[3:] = rng.uniform(-np.pi, np.pi, 3)
        a[k] = rng.uniform(lo, hi)
        state = robot.kinematics(robot.configuration(a))
        seg, radius = state.capsule_segments_world, state.capsule_radii
        for one, two in task.dropped_self_pairs:
            i, j = names.index(one), names.index(two)
            d = _segment_distance(*seg[i], *seg[j]) - radius[i] - radius[j]
            closest = min(closest, d)
    assert closest > 0.02
    # and they do meet beyond it: the range is what protects them
    a = robot.angles(robot.home)
    a[k] = robot.lower[k] + 0.05
    state = robot.kinematics(robot.configuration(a))
    seg, radius = state.capsule_segments_world, state.capsule_radii
    i, j = (names.index(n) for n in task.dropped_self_pairs[0])
    assert _segment_distance(*seg[i], *seg[j]) - radius[i] - radius[j] < 0


def test_jaco6s_controllers_keep_joint_5_in_its_range(controllers, arm):
    robot, task = arm
    if robot.name != "jaco6":
        pytest.skip("jaco6 only")
    ((k, lo, _),) = task.joint_ranges
    controller = controllers["paper"]
    assert not set(task.dropped_self_pairs) & set(controller.self_pairs)
    a = np.array(task.start_angles)
    a[k] = lo + 0.05
    tick = controller.tick_input(robot.configuration(a), 0.02)
    _, problem = controller.build(tick)
    row = problem.labels.index(f"joint {k + 1} lower limit")
    assert problem.normals[row] @ -np.eye(robot.nv)[k] < 0  # no lower


def test_the_robot_flag_is_parsed_and_defaults_to_jaco3():
    parser = cli.build_parser()
    assert parser.parse_args(["experiment"]).robot == "jaco3"
    assert parser.parse_args(["experiment", "--robot", "panda"]).robot == "panda"


def test_the_top_view_shows_the_whole_placed_scene():
    from qpslide.experiment import figures

    task = default_task("panda")
    ax = figures.top_view(task, {}).axes[0]
    wall = figures._footprint(task.protected["wall"])
    (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()
    assert x0 <= wall[:, 0].min() and wall[:, 0].max() <= x1
    assert y0 <= wall[:, 1].min() and wall[:, 1].max() <= y1
