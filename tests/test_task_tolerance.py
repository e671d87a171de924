"""The task tolerance: the joint speed the exact answer wastes on a sliver, saved.

What issue 19 asks of it (``qpslide.joint_sliding.task_tolerance``):

* on a Panda pushed into a wall with its fingers in a table's damper band, the
  exact answer has joint 1 at its speed limit; the tolerant one stays below half
  of every limit, meets every row and is within delta of the exact ``v_m``;
* in closed loops on the UR5 and the Panda (the wall-and-table push of
  ``benchmarks/peers.py``), the ticks with a joint above 0.9 of its speed
  limit drop by a large factor, and so do the sign flips of the joint speeds;
* a free command and an ordinary contact (the hand on a wall) give bit for bit
  the answers of ``task_tolerance=0``, which are the exact ones;
* every answer is within delta of the exact ``v_m`` in each weighted component;
* bad values raise ``InvalidInputError`` naming the argument.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import qpslide
from qpslide import HalfSpaces, JointProblem, solve_joint
from qpslide.errors import InvalidInputError, SolverFailedError
from qpslide.robots import jaco6, panda, ur5

DT = 0.01
DELTA = 5e-5  # the controller's default task tolerance [m/s]
ARMS = {"ur5": ur5, "panda": panda, "jaco6": jaco6}
#: The wall and the table of benchmarks/peers.py's scenarios [m].
NEAR = {
    "ur5": ((0.95, 0.5, 0.15), (0.6, 0.4)),
    "panda": ((0.8, 0.5, 0.2), (0.6, 0.4)),
}
#: peers.py's push: into the wall/table edge, along it, back along the table.
PHASES = (((1.0, 0.0, -1.0), 150), ((0.0, 1.0, 0.0), 200), ((-1.0, 0.0, -0.3), 150))
SPEED = 0.1  # [m/s]


def _scene(name: str) -> qpslide.Scene:
    (wall_x, wall_z, table_z), (depth, height) = NEAR[name]
    return qpslide.Scene(
        [
            qpslide.Box(center=(wall_x, 0, wall_z), size=(depth, 2, 2), name="wall"),
            qpslide.Box(center=(0.5, 0, table_z), size=(0.6, 2, height), name="table"),
        ]
    )


def _controller(robot, scene, tolerance):
    """The any-arm controller of benchmarks/peers.py (its damper, no band)."""
    return qpslide.SlidingController(
        robot,
        scene,
        task="position",
        secondary="least speed",
        singular_value=None,
        activation="damper",
        detection_distance=0.05,
        safety_distance=0.01,
        damper_gain=2.5 * 0.04,
        joint_margin=0.1,
        joint_damper_gain=0.5,
        task_tolerance=tolerance,
    )


def _commands(ticks: int | None = None) -> list[np.ndarray]:
    out = []
    for direction, n in PHASES:
        d = np.asarray(direction, dtype=float)
        out += [SPEED * d / np.linalg.norm(d)] * n
    return out[:ticks]


def _exact(step, tolerance=0.0):
    """The step's own problem solved again, with ``tolerance``."""
    result = step.result
    problem = JointProblem(
        step.jacobian,
        step.problem,
        result.v_user,
        weights=np.ones(3),
        task_tolerance=tolerance,
    )
    return problem, solve_joint(problem, on_infeasible="least_violation")


def _run(name: str, tolerance: float, ticks: int | None = None, check=None):
    """A closed loop: the joint speeds of every tick, shape (ticks, nv)."""
    robot = ARMS[name]()
    ctrl = _controller(robot, _scene(name), tolerance)
    q, out = robot.home, []
    for v in _commands(ticks):
        step = ctrl.step(q, v, DT)
        if check is not None:
            check(step)
        out.append(step.qdot.copy())
        q = robot.integrate(q, step.qdot, DT)
    return robot, np.array(out)


def _use(robot, qdot: np.ndarray) -> tuple[int, int]:
    """Ticks with a joint above 0.9 of its speed limit; sign flips (> 0.1 rad/s)."""
    limits = np.asarray(robot.velocity_limits)
    fast = int((np.abs(qdot) > 0.9 * limits).any(axis=1).sum())
    flips = (np.sign(qdot[1:]) * np.sign(qdot[:-1]) < 0) & (np.abs(qdot[1:]) > 0.1)
    return fast, int(flips.sum())


@pytest.fixture(scope="module")
def sliver():
    """The first tick of the Panda push whose exact answer has a joint at its limit."""
    robot = panda()
    ctrl = _controller(robot, _scene("panda"), 0.0)
    limits = np.asarray(robot.velocity_limits)
    q = robot.home
    for v in _commands(150):
        step = ctrl.step(q, v, DT)
        if (np.abs(step.qdot) / limits).max() > 0.99 and step.scale == 1.0:
            return robot, step
        q = robot.integrate(q, step.qdot, DT)
    pytest.fail("the Panda push no longer reaches a sliver: the test needs another")


def test_the_panda_sliver_is_answered_with_little_joint_speed(sliver):
    robot, step = sliver
    limits = np.asarray(robot.velocity_limits)
    exact = _exact(step)[1]
    assert not exact.tolerant
    assert (np.abs(exact.qdot) / limits).max() > 0.99
    result = _exact(step, DELTA)[1]
    assert result.tolerant, result.tolerance_note
    assert (np.abs(result.qdot) / limits).max() < 0.5
    rows = step.problem
    assert (rows.unit_normals @ result.qdot - rows.unit_offsets).min() >= 0.0
    deviation = np.abs(result.velocity - exact.velocity).max()
    assert deviation <= DELTA * (1 + 1e-9)
    assert result.task_deviation == pytest.approx(deviation, rel=1e-6, abs=1e-15)
    np.testing.assert_array_equal(result.exact_velocity, exact.velocity)
    np.testing.assert_array_equal(result.exact_qdot, exact.qdot)
    np.testing.assert_array_equal(result.velocity, step.jacobian @ result.qdot)


def test_zero_tolerance_is_the_exact_answer(sliver):
    _, step = sliver
    default = JointProblem(step.jacobian, step.problem, step.result.v_user)
    a = solve_joint(default, on_infeasible="least_violation")
    b = _exact(step, 0.0)[1]
    assert not a.tolerant and a.exact_velocity is None and a.tolerance_note == ""
    np.testing.assert_array_equal(a.qdot, b.qdot)
    np.testing.assert_array_equal(a.qdot, step.result.qdot)


@pytest.mark.parametrize("name", ["ur5", "panda"])
def test_closed_loop_joint_speed_use_drops(name):
    # the first phase (into the wall/table edge) has the slivers. Measured at
    # 5e-5 m/s over these 150 ticks, fast ticks / flips, exact -> tolerant:
    # UR5 109 / 332 -> 3 / 195, Panda 56 / 10 -> 0 / 0. Over the whole push:
    # UR5 197 / 958 -> 7 / 530 (mink 87 / 713), Panda 56 / 16 -> 0 / 3.
    # (the Panda's tolerant loop reaches, at tick 129, a level 2 too thin to
    # certify, where task_tolerance=0 fails on every route and stops: the
    # tolerance answers it, call._level1_only)
    robot, exact = _run(name, 0.0, 150)
    fast0, flips0 = _use(robot, exact)
    statuses = []
    tolerant = _run(name, DELTA, 150, lambda step: statuses.append(step.status))[1]
    fast, flips = _use(robot, tolerant)
    assert set(statuses) == {"ok"}
    assert fast0 >= 40
    assert fast <= fast0 / 5
    assert flips <= 0.75 * flips0


@pytest.mark.slow
@pytest.mark.parametrize("name", ["ur5", "panda"])
def test_whole_push_joint_speed_use_and_tolerance(name):
    def within(step):
        result = step.result
        try:
            exact = _exact(step)[1]
        except SolverFailedError:
            # a level 2 too thin to certify (the Panda's tick 129): only the
            # tolerance answers it
            assert result.tolerant
            return
        deviation = np.abs(result.velocity - exact.velocity).max()
        assert deviation <= DELTA * (1 + 1e-6)
        if not result.tolerant:
            np.testing.assert_array_equal(result.qdot, exact.qdot)

    robot, exact = _run(name, 0.0)
    fast0, flips0 = _use(robot, exact)
    fast, flips = _use(robot, _run(name, DELTA, check=within)[1])
    assert fast <= fast0 / 5
    assert flips <= 0.75 * flips0


def test_every_answer_is_within_delta_of_the_exact_one():
    seen = []

    def within(step):
        result = step.result
        exact = _exact(step)[1]
        deviation = np.abs(result.velocity - exact.velocity).max()
        assert deviation <= DELTA * (1 + 1e-6)
        seen.append(result.tolerant)

    _run("panda", DELTA, 80, within)
    assert any(seen) and not all(seen)


@pytest.mark.parametrize("name", ["ur5", "panda"])
def test_free_commands_are_bit_identical(name):
    robot = ARMS[name]()
    runs = []
    for tolerance in (0.0, DELTA):
        ctrl = _controller(robot, qpslide.Scene(), tolerance)
        q, out = robot.home, []
        for k in range(30):
            a = 2 * math.pi * k / 30
            v = 0.2 * np.array([math.cos(a), math.sin(a), 0.3])
            step = ctrl.step(q, v, DT)
            assert not step.result.tolerant
            out.append(step.qdot.copy())
            q = robot.integrate(q, step.qdot, DT)
        runs.append(np.array(out))
    np.testing.assert_array_equal(runs[0], runs[1])


def _wall_ahead(robot):
    """A wall 3 cm in front of the arm's farthest capsule, and a diagonal push."""
    kin = robot.kinematics(robot.home)
    point = kin.ee_position
    out = np.array([point[0], point[1], 0.0]) / math.hypot(point[0], point[1])
    side = np.cross([0.0, 0.0, 1.0], out)
    front = max(
        max((c.p0 - point) @ out, (c.p1 - point) @ out) + c.radius
        for c in kin.capsules_world
    )
    wall = qpslide.Box(
        center=point + out * (max(front, 0.0) + 0.055),
        size=(0.05, 1.2, 1.2),
        rotation=np.column_stack([out, side, [0.0, 0.0, 1.0]]),
    )
    return wall, 0.1 * out + 0.05 * side


def _ball_below_upper_arm(robot):
    """A ball 4 cm below the upper arm's capsule, and a push down and sideways."""
    kin = robot.kinematics(robot.home)
    names = [c.name for c in robot.capsules]
    c = kin.capsules_world[names.index("upper_arm_link")]
    below = np.array([0.0, 0.0, -(c.radius + 0.04 + 0.05)])
    ball = qpslide.Sphere(center=0.5 * (c.p0 + c.p1) + below, radius=0.05)
    return ball, np.array([-0.05, 0.05, -0.1])


# ordinary contacts: the Panda's hand on a wall (its rows n^T J have no
# null-space part: no excess), the UR5's upper arm and shoulder on a ball, a
# self pair and a joint speed limit (moderate multipliers). (The UR5's and the
# 6-joint JACO's hands on a wall are slivers: their finger and wrist capsules'
# rows spin the wrist at its speed limits, and the tolerance acts there.)
ORDINARY = {"panda": _wall_ahead, "ur5": _ball_below_upper_arm}


@pytest.mark.parametrize("name", sorted(ORDINARY))
def test_ordinary_contacts_are_bit_identical(name):
    robot = ARMS[name]()
    obstacle, v = ORDINARY[name](robot)
    runs = []
    for tolerance in (0.0, DELTA):
        ctrl = _controller(robot, qpslide.Scene([obstacle]), tolerance)
        q, qdots, touched = robot.home, [], 0
        for _ in range(150):
            step = ctrl.step(q, v, DT)
            assert not step.result.tolerant
            touched += bool(step.active)
            qdots.append(step.qdot.copy())
            q = robot.integrate(q, step.qdot, DT)
        assert touched >= 100
        runs.append(np.array(qdots))
    np.testing.assert_array_equal(runs[0], runs[1])


@pytest.mark.parametrize("name", ["ur5", "jaco6"])
def test_a_wrist_spun_along_a_wall_is_slowed(name):
    # the exact answer turns the wrist at its speed limits; within delta of
    # v_m far less often. Measured, ticks with a joint at 0.99 of its limit
    # in 150: UR5 120 -> 64 (its first contact ticks need the wrist even
    # within delta), jaco6 150 -> 0
    robot = ARMS[name]()
    wall, v = _wall_ahead(robot)
    limits = np.asarray(robot.velocity_limits)
    fast = {}
    for tolerance in (0.0, DELTA):
        ctrl = _controller(robot, qpslide.Scene([wall]), tolerance)
        q, count = robot.home, 0
        for _ in range(150):
            step = ctrl.step(q, v, DT)
            count += bool((np.abs(step.qdot) > 0.99 * limits).any())
            q = robot.integrate(q, step.qdot, DT)
        fast[tolerance] = count
    assert fast[0.0] >= 50
    assert fast[DELTA] <= 0.6 * fast[0.0]


@pytest.mark.parametrize("bad", [-1e-5, math.nan, math.inf, True, "5e-5", None])
def test_bad_tolerances_are_refused(bad):
    J, rows = np.eye(3, 7), qpslide.HalfSpaces(np.zeros((0, 7)), np.zeros(0), ())
    with pytest.raises(InvalidInputError) as err:
        JointProblem(J, rows, np.zeros(3), task_tolerance=bad)
    assert err.value.argument == "task_tolerance"
    with pytest.raises(InvalidInputError) as err:
        qpslide.SlidingController(ur5(), qpslide.Scene(), task_tolerance=bad)
    assert err.value.argument == "task_tolerance"


def test_a_twist_is_within_delta_and_delta_over_l():
    # the pose task's metric w = (1, 1, 1, L^2, L^2, L^2): the linear part
    # within delta [m/s], the angular part within delta / L [rad/s]
    # (the Panda: a pose task leaves it one null-space direction; the wall
    # and table push of benchmarks/peers.py)
    robot = panda()
    length = 0.1
    ctrl = qpslide.SlidingController(
        robot,
        _scene("panda"),
        task="pose",
        characteristic_length=length,
        task_tolerance=DELTA,
    )
    q, acted = robot.home, 0
    for v in _commands(150):
        step = ctrl.step(q, np.concatenate([v, np.zeros(3)]), DT)
        result = step.result
        problem = JointProblem(
            step.jacobian, step.problem, result.v_user, weights=ctrl.task.weights
        )
        exact = solve_joint(problem, on_infeasible="least_violation")
        error = result.velocity - exact.velocity
        assert np.abs(error[:3]).max() <= DELTA * (1 + 1e-6)
        assert np.abs(error[3:]).max() <= DELTA / length * (1 + 1e-6)
        acted += result.tolerant
        q = robot.integrate(q, step.qdot, DT)
    assert acted >= 10


def test_the_controller_solves_with_the_default_tolerance():
    """A controller built without ``task_tolerance`` uses ``TASK_TOLERANCE``:
    along the Panda's wall-table push some of its ticks are tolerant answers,
    and none of an exact controller's is."""
    from qpslide.controller.settings import TASK_TOLERANCE

    assert TASK_TOLERANCE == DELTA
    robot = ARMS["panda"]()
    plain = qpslide.SlidingController(robot, qpslide.Scene())
    assert plain.task_tolerance == TASK_TOLERANCE
    assert plain.settings.solver_settings.task_tolerance == TASK_TOLERANCE
    exact = _controller(robot, _scene("panda"), 0.0)
    default = qpslide.SlidingController(
        robot,
        _scene("panda"),
        task="position",
        secondary="least speed",
        singular_value=None,
        activation="damper",
        detection_distance=0.05,
        safety_distance=0.01,
        damper_gain=2.5 * 0.04,
        joint_margin=0.1,
        joint_damper_gain=0.5,
    )
    tolerant = {"exact": 0, "default": 0}
    for name, ctrl in (("exact", exact), ("default", default)):
        q = robot.home
        for v in _commands(120):
            step = ctrl.step(q, v, 0.01)
            tolerant[name] += bool(step.result.tolerant)
            q = robot.integrate(q, step.qdot, 0.01)
    assert tolerant["exact"] == 0
    assert tolerant["default"] > 0


# --- found by review: random problems, regenerated from their seeds ---------


def _zero_command_problem(index: int):
    """Problem ``index`` of a seeded stream: a zero command, rows with h <= 0
    near the task space (slivers) and a posture target."""
    rng = np.random.default_rng(1)
    for _ in range(index + 1):
        k, nv = 3, 7
        J = rng.normal(size=(k, nv))
        lim = rng.uniform(0.5, 3, nv)
        Gs, hs = [np.eye(nv), -np.eye(nv)], [-lim, -lim]
        for _ in range(rng.integers(1, 5)):
            g = rng.normal(size=k) @ J + rng.normal(size=nv) * 10 ** rng.uniform(-6, -1)
            Gs.append((g / np.linalg.norm(g))[None])
            hs.append(np.array([-rng.uniform(0, 0.01)]))
        qp = rng.normal(size=nv) * rng.uniform(0.1, 2)
    return J, HalfSpaces(np.vstack(Gs), np.concatenate(hs)), qp


def test_a_zero_command_keeps_the_hand_still_with_a_posture_target():
    """No command, nothing violated, a posture target the rows block: the
    tolerance must not trade the hand's stillness for posture (it moved the
    hand at delta, with 8x the joint speed, before its box was bounded by
    |v_m|)."""
    J, rows, qp = _zero_command_problem(2480)
    assert (rows.offsets <= 0).all()
    problem = JointProblem(J, rows, np.zeros(3), qdot_target=qp, task_tolerance=DELTA)
    result = solve_joint(problem)
    exact = solve_joint(
        JointProblem(J, rows, np.zeros(3), qdot_target=qp, task_tolerance=0.0)
    )
    assert not result.tolerant
    np.testing.assert_array_equal(result.qdot, exact.qdot)
    assert np.abs(J @ result.qdot).max() <= 1e-12


def test_tolerant_answers_are_never_slower_along_v_m_nor_faster_in_joints():
    """Random slivers (rows near n^T J with a small null-space part, slabs,
    thin tolerances at large scales): every tolerant answer meets every row,
    stays in its box, is not slower along v_m and spends no more joint speed
    than the exact answer. (Before the along-row was written in the task's
    unit and checked, 35 of ~1,200 such answers went backwards along v_m.)"""
    rng = np.random.default_rng(0)
    tolerant = 0
    for _ in range(400):
        k, nv = int(rng.choice([3, 6])), int(rng.choice([6, 7]))
        J = rng.normal(size=(k, nv))
        if rng.random() < 0.3:
            J[-1] = J[0] * (1 + 1e-6 * rng.normal()) + 1e-7 * rng.normal(size=nv)
        lim = rng.uniform(0.5, 3, nv)
        Gs, hs = [np.eye(nv), -np.eye(nv)], [-lim, -lim]
        for _ in range(rng.integers(0, 8)):
            g = rng.normal(size=k) @ J
            if rng.random() < 0.7:
                g = g + rng.normal(size=nv) * 10 ** rng.uniform(-6, -1)
            g /= np.linalg.norm(g)
            Gs.append(g[None])
            hs.append(np.array([rng.choice([0.0, -rng.uniform(0, 0.2)])]))
            if rng.random() < 0.3:  # a slab with it
                g2 = -(g + rng.normal(size=nv) * 10 ** rng.uniform(-7, -2))
                Gs.append((g2 / np.linalg.norm(g2))[None])
                hs.append(np.array([-rng.uniform(0, 1e-3)]))
        rows = HalfSpaces(np.vstack(Gs), np.concatenate(hs))
        v_u = rng.normal(size=k) * 10 ** rng.uniform(-3, 0)
        qp = None if rng.random() < 0.5 else rng.normal(size=nv) * 0.3
        delta = 10 ** rng.uniform(-7, -2)
        try:
            result = solve_joint(
                JointProblem(J, rows, v_u, qdot_target=qp, task_tolerance=delta)
            )
        except SolverFailedError:
            # the exact routes' own failure (see test_joint_sliding): the
            # tolerance must not be what raises
            with pytest.raises(SolverFailedError):
                solve_joint(JointProblem(J, rows, v_u, qdot_target=qp))
            continue
        if not result.tolerant:
            continue
        tolerant += 1
        q, e_m = result.qdot, result.exact_velocity
        e = J @ q
        assert (rows.unit_normals @ q - rows.unit_offsets).min() >= 0.0
        bound = min(delta, float(np.linalg.norm(e_m)))
        assert np.abs(e - e_m).max() <= bound * (1 + 1e-9)
        assert e_m @ e >= (e_m @ e_m) * (1 - 1e-9)
        assert np.linalg.norm(q) <= np.linalg.norm(result.exact_qdot) * (1 + 1e-9)
    assert tolerant >= 20  # the sweep reaches the tolerant solve
