"""The safe answer: nothing violated goes deeper, joints stay in, no tick raises.

Unit checks of :mod:`qpslide.safe_answer`, the UR5 wrist_2 reproducer of issue
19, and closed loops from starts at, just inside and just beyond every joint
limit (``check_configuration`` accepts ``JOINT_LIMIT_TOLERANCE`` beyond).
"""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import qpslide
from qpslide import SlidingController
from qpslide.robot import JOINT_LIMIT_TOLERANCE
from qpslide.safe_answer import (
    BREACH_RTOL,
    LIMIT_SLACK,
    breach,
    broken,
    deeper,
    joint_bounds,
    limit_scale,
    recoveries,
)

ROOT = Path(__file__).resolve().parents[1]

# --- the module's rules, on small made-up rows ---------------------------------


def test_deeper_names_the_violated_row_that_shrinks():
    G = np.array([[1.0, 0.0], [0.0, 1.0], [1.0, 1.0]])
    h = np.array([0.1, -1.0, 0.0])  # row 0 violated, rows 1, 2 hold
    assert deeper(G, h, np.array([0.0, -0.5])) == -1  # row 0's rate is 0
    assert deeper(G, h, np.array([-1e-3, 5.0])) == 0
    assert deeper(G, h, np.zeros(2)) == -1


def test_broken_is_the_safe_rule_on_every_row():
    G = np.array([[1.0, 0.0], [0.0, 1.0]])
    h = np.array([0.1, -1.0])
    assert broken(G, h, np.array([0.0, -1.0])) == -1  # on row 1, row 0 not worse
    assert broken(G, h, np.array([0.0, -1.01])) == 1
    assert broken(G, h, np.array([-1e-9, 0.0])) == 0
    assert broken(G, h, np.array([math.nan, 0.0])) == 0
    assert broken(G, h, np.zeros(2)) == -1  # the zero velocity always obeys it


def test_recoveries_obey_the_rule_and_reduce_a_violation():
    G = np.array([[1.0, 0.0], [0.0, 1.0], [1.0, 1.0]])
    h = np.array([0.2, 0.05, -0.3])  # rows 0 and 1 violated, row 2 holds
    found = list(recoveries(G, h))
    np.testing.assert_allclose(found[0], [0.2, 0.05])  # both pushes together
    for qdot in found:
        assert broken(G, h, qdot) == -1
        assert (G[:2] @ qdot > 0).any()
    # two exactly opposite violations: nothing reduces one without the other
    assert not list(recoveries(np.array([[1.0], [-1.0]]), np.array([0.1, 0.1])))


@pytest.mark.parametrize(
    ("theta", "rate", "alpha"),
    [
        (0.0, -1.0, LIMIT_SLACK / 0.01),  # at the limit: 1e-9 rad at most
        (0.5, -1.0, 1.0),  # far inside
        (0.005, -1.0, (0.005 + LIMIT_SLACK) / 0.01),
        (-5e-7, -1.0, 0.0),  # already beyond: never further
        (-5e-7, 1.0, 1.0),  # coming back in
        (-5e-7, 1e-5, 1.0),  # coming back in, still beyond after the tick
        (1.0, 1e-5, LIMIT_SLACK / 1e-7),  # at the upper limit
        (1.0 + 5e-7, -1e-5, 1.0),
        (1.0 + 5e-7, 1e-5, 0.0),
    ],
)
def test_limit_scale_keeps_a_joint_in(theta, rate, alpha):
    got, joint = limit_scale([theta], [rate], 0.01, joint_bounds([0.0], [1.0]))
    assert got == pytest.approx(alpha, rel=1e-6, abs=1e-15)  # (1 + 1e-9 rounds)
    assert joint == (-1 if alpha == 1.0 else 0)
    after = theta + got * rate * 0.01
    assert min(theta, -LIMIT_SLACK) - 1e-18 <= after <= max(theta, 1 + LIMIT_SLACK)


def test_limit_scale_ignores_continuous_joints():
    inf = math.inf
    assert joint_bounds([-inf], [inf]) == ()
    assert limit_scale([3.0], [100.0], 0.05, joint_bounds([-inf], [inf])) == (1.0, -1)


# --- the reproducer of issue 19 ------------------------------------------------

WRIST_2_AT_LIMIT = [0.0, -math.pi / 2, math.pi / 2, -math.pi / 2, -6.28318620718, 0.0]


@pytest.fixture(scope="module")
def ur5():
    return qpslide.robots.ur5()


@pytest.mark.parametrize("v_user", [np.zeros(6), [0.1, 0, 0, 0, 0, 0.3]])
def test_ur5_at_its_wrist_limit_never_crosses_it(ur5, v_user):
    """The joint starts 9e-7 rad beyond its limit (accepted): no tick takes it
    further, and every configuration the loop makes is accepted by the next."""
    q = ur5.configuration(WRIST_2_AT_LIMIT)
    start = ur5.angles(q)[4]
    ctrl = SlidingController(ur5, qpslide.Scene(), task="pose")
    for _ in range(30):
        step = ctrl.step(q, v_user, 0.01)
        q = ur5.integrate(q, step.qdot, 0.01)
        assert ur5.angles(q)[4] >= start
        ur5.check_configuration(q)


def test_ur5_a_rounding_past_its_wrist_limit_is_no_violation(ur5):
    """A zero command 9e-7 rad past the wrist_2 limit (accepted by
    check_configuration, whose tolerance is 1e-6 rad), at the wrist
    singularity: nothing moves. Pushing the joint back once contradicted the
    singular-value band's row there (leaving the limit crosses sin(q5) = 0),
    and the least violation of the two moved joints 1-3 at their speed limits."""
    q = ur5.configuration(WRIST_2_AT_LIMIT)
    step = SlidingController(ur5, qpslide.Scene(), task="pose").step(
        q, np.zeros(6), 0.01
    )
    assert step.status == "ok", step.reason
    assert not step.qdot.any()
    assert "joint 5 lower limit" in step.active
    # beyond the tolerance the configuration is refused, not recovered
    past = list(WRIST_2_AT_LIMIT)
    past[4] -= 1e-6
    with pytest.raises(qpslide.ConfigurationError):
        ur5.check_configuration(ur5.configuration(past))


def test_strict_is_a_bool(ur5):
    with pytest.raises(qpslide.InvalidInputError, match="strict"):
        SlidingController(ur5, qpslide.Scene(), strict="yes")


# --- closed loops from the edges of the joint limits ---------------------------

ARMS = {
    "jaco3": (qpslide.robots.jaco3, ("position",)),
    "jaco6": (qpslide.robots.jaco6, ("position", "pose")),
    "ur5": (qpslide.robots.ur5, ("position", "pose")),
    "panda": (qpslide.robots.panda, ("position", "pose")),
}
#: Where a start puts a joint relative to a limit [rad], inward positive.
EDGES = (0.0, 1e-6, 1e-7, -1e-7, -JOINT_LIMIT_TOLERANCE)


def edge_start(robot, rng):
    """Random angles within the limits, one or two joints at an edge of EDGES."""
    lo, hi = robot.lower, robot.upper
    bounded = np.flatnonzero(np.isfinite(lo) & np.isfinite(hi))
    angles = rng.uniform(-math.pi, math.pi, robot.nv)
    angles[bounded] = rng.uniform(lo[bounded], hi[bounded])
    for k in rng.choice(bounded, size=min(2, bounded.size), replace=False):
        inward = EDGES[rng.integers(len(EDGES))]
        angles[k] = lo[k] + inward if rng.integers(2) else hi[k] - inward
    return robot.configuration(angles)


def run_edges(name, task, runs, ticks, seed):
    factory, _ = ARMS[name]
    robot = factory()
    rng = np.random.default_rng(seed)
    lo, hi = robot.lower, robot.upper
    bounded = np.isfinite(lo)
    k = 3 if task == "position" else 6
    for _ in range(runs):
        ctrl = SlidingController(robot, qpslide.Scene(), task=task)
        q = robot.check_configuration(edge_start(robot, rng))
        theta0 = robot.angles(q)
        floor = np.minimum(theta0, lo) - LIMIT_SLACK * (1 + 1e-6)
        ceiling = np.maximum(theta0, hi) + LIMIT_SLACK * (1 + 1e-6)
        dt = float(rng.uniform(1e-3, 0.05))
        v = rng.normal(size=k) * rng.choice([0.05, 0.25, 2.0])
        for _ in range(ticks):
            step = ctrl.step(q, v, dt)  # raises nothing: the test fails if it does
            q = robot.integrate(q, step.qdot, dt)
            theta = robot.angles(q)
            assert np.all(theta[bounded] >= floor[bounded]), (theta - lo, step)
            assert np.all(theta[bounded] <= ceiling[bounded]), (hi - theta, step)
            if rng.random() < 0.05:
                v = rng.normal(size=k) * rng.choice([0.05, 0.25, 2.0])


CASES = [(name, task) for name, (_, tasks) in ARMS.items() for task in tasks]


@pytest.mark.parametrize(("name", "task"), CASES)
def test_joint_limits_hold_from_the_edges(name, task):
    run_edges(name, task, runs=3, ticks=120, seed=19)


@pytest.mark.slow
@pytest.mark.parametrize(("name", "task"), CASES)
def test_joint_limits_hold_from_the_edges_long(name, task):
    run_edges(name, task, runs=40, ticks=400, seed=1919)


def test_heavy_imports_happen_at_construction():
    """The joint route's solvers (daqp, the QP fallback's backend) are imported
    by the time the controller is built, and a tick imports nothing: the first
    tick that fell back to the QP route once cost ~150 ms of imports."""
    code = (
        "import sys, numpy as np, qpslide, qpslide.robots\n"
        "robot = qpslide.robots.ur5()\n"
        "ctrl = qpslide.SlidingController(robot, qpslide.Scene(), task='pose')\n"
        "assert 'daqp' in sys.modules\n"
        "before = set(sys.modules)\n"
        "ctrl.step(robot.home, np.full(6, 0.1), 0.01)\n"
        "assert set(sys.modules) == before, sorted(set(sys.modules) - before)\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True, cwd=ROOT)


@pytest.mark.parametrize(
    ("task", "v_user"),
    [
        ("pose", [0.0973, -0.0068, 0.2297, -0.1335, -0.0481, 0.0578]),
        ("position", [0.0973, -0.0068, 0.2297]),
    ],
)
def test_at_an_exact_singularity_no_row_is_broken(ur5, task, v_user):
    """The UR5 straight up (elbow 0: the solver's scale s ~ 1/sigma_min is 1e10
    there), a sphere just in front of the wrist: the face route's answer once
    broke the sphere's b = 0 row at 0.08 m/s, within FEAS_RTOL * s. The
    controller's own gate holds every row in physical units."""
    q = ur5.configuration([0.0, -math.pi / 2, 0.0, -math.pi / 2, -math.pi / 2, 0.0])
    sphere = qpslide.Sphere([0.0791, 0.1607, 1.0914], 0.02, name="ball")
    ctrl = SlidingController(ur5, qpslide.Scene([sphere]), task=task)
    limits = float(np.linalg.norm(ur5.velocity_limits))
    for _ in range(20):
        step = ctrl.step(q, v_user, 0.01)
        rows = step.joint_rows
        slack = rows.normals @ step.qdot - np.minimum(rows.offsets, 0.0)
        size = max(float(np.linalg.norm(step.qdot)), limits)
        # the gate's tolerance: ~1e-7 m a tick on a contact row (BREACH_RTOL)
        assert slack.min() >= -BREACH_RTOL * size, (step.status, step.reason)
        q = ur5.integrate(q, step.qdot, 0.01)


@pytest.mark.parametrize("strict", [False, True])
def test_a_tick_shorter_than_a_microsecond_is_refused_as_input(ur5, strict):
    """dt = 1e-200 s once divided by zero in the tick's error bound (dt^2
    underflows): a raw ZeroDivisionError, or 'stopped' in free space."""
    ctrl = SlidingController(ur5, qpslide.Scene(), strict=strict)
    with pytest.raises(qpslide.InvalidInputError, match="dt"):
        ctrl.step(ur5.home, [0.1, 0.0, 0.0], 1e-200)


def test_held_with_a_zero_command_means_still():
    """The Panda at home with joint 7 at its lower limit: one self pair is held
    (it cannot be left), another is being left. The tick moves, so it says
    "recovering", naming both; "held" once hid the motion (~0.9 rad/s)."""
    robot = qpslide.robots.panda()
    angles = robot.angles(robot.home).copy()
    angles[6] = robot.lower[6]
    q = robot.configuration(angles)
    ctrl = SlidingController(robot, qpslide.Scene())
    seen = set()
    for _ in range(5):
        step = ctrl.step(q, np.zeros(3), 0.01)
        seen.add(step.status)
        if step.status == "held":
            assert not step.qdot.any()
        if step.qdot.any():
            assert step.status in ("recovering", "slowed"), step.status
        q = robot.integrate(q, step.qdot, 0.01)
    assert "recovering" in seen


def test_at_the_wrist_singularity_a_command_is_not_stopped_by_rounding(ur5):
    """The wrist singular (wrist_2 at -2 pi): the singular-value row's rounding
    there (~2e-9 rad/s) once made the controller's gate stop every tick."""
    q = ur5.configuration(WRIST_2_AT_LIMIT)
    ctrl = SlidingController(ur5, qpslide.Scene(), task="pose")
    step = ctrl.step(q, [0.05, 0.0, 0.0, 0.0, 0.0, 0.5], 0.01)
    assert step.status in ("ok", "slowed"), step.reason
    assert np.linalg.norm(step.velocity[:3]) > 0.01


def test_next_to_the_elbow_singularity_a_refused_answer_asks_the_qp_route(ur5):
    """Elbow 1e-9 rad from straight: the face route's answer broke the
    forearm/wrist_3 self pair's row (rate -1.4e-3) and every tick stopped; the
    certified QP route answers before the safe answer does."""
    q = ur5.configuration(
        [
            -0.0028372412744,
            -1.4503771773046,
            1e-09,
            -1.6091765048502,
            -1.70914388879,
            0.21721554973,
        ]
    )
    v_user = [0.0814714, -0.0114265, 0.0564573, -0.1800472, 0.0236772, -0.1144488]
    ctrl = SlidingController(ur5, qpslide.Scene(), task="pose")
    limits = float(np.linalg.norm(ur5.velocity_limits))
    for _ in range(60):
        step = ctrl.step(q, v_user, 0.01)
        assert step.status != "stopped", step.reason
        rows = step.joint_rows
        slack = rows.normals @ step.qdot - np.minimum(rows.offsets, 0.0)
        size = max(float(np.linalg.norm(step.qdot)), limits)
        assert slack.min() >= -BREACH_RTOL * size
        q = ur5.integrate(q, step.qdot, 0.01)


def test_a_joint_a_rounding_past_its_limit_does_not_freeze_the_arm():
    """The Panda's joint 4 9.99e-7 rad past its upper limit (accepted): it is
    not pushed back, the solver's rounding moved it out by a hair, and the
    joint-limit gate then scaled every tick to 0 ('slowed', qdot = 0)."""
    robot = qpslide.robots.panda()
    q = np.array(
        [
            0.181181851,
            -0.872244148,
            0.595207825,
            -0.069799001,
            -0.792378449,
            1.324332306,
            0.814076714,
        ]
    )
    assert robot.angles(q)[3] > robot.upper[3]
    v_user = [-0.0063699, -0.1043107, -0.073611, 0.1469431, 0.0294713, 0.0346309]
    ctrl = SlidingController(robot, qpslide.Scene(), task="pose")
    moving = 0
    for _ in range(30):
        step = ctrl.step(q, v_user, 0.1)
        moving += bool(step.qdot.any())
        np.testing.assert_allclose(step.velocity, step.jacobian @ step.qdot, atol=1e-12)
        before = robot.angles(q)[3]
        q = robot.integrate(q, step.qdot, 0.1)
        robot.check_configuration(q)
        assert robot.angles(q)[3] <= max(before, robot.upper[3])
    assert moving == 30


def test_the_gate_flags_the_first_row_broken_beyond_its_tolerance():
    # g_i^T qdot >= min(h_i, 0) - BREACH_RTOL |g_i| max(|qdot|, w), by its
    # definition, with and without the rows' norms given, on rows broken by
    # 0.5 and 2 tolerances (and a NaN answer)
    rng = np.random.default_rng(8)
    for _ in range(200):
        m, nv = int(rng.integers(1, 12)), int(rng.integers(3, 8))
        G, qdot = rng.standard_normal((m, nv)), rng.standard_normal(nv)
        norms, w = np.linalg.norm(G, axis=1), float(rng.uniform(0.1, 5.0))
        tol = BREACH_RTOL * norms * max(float(np.linalg.norm(qdot)), w)
        h = G @ qdot + rng.choice([-1.0, 0.5, 2.0], m) * tol * rng.integers(0, 2, m)
        floor = np.minimum(h, 0.0) - tol
        bad = np.flatnonzero(~(G @ qdot >= floor))
        expected = int(bad[0]) if bad.size else -1
        assert breach(G, h, qdot, w) == expected
        assert breach(G, h, qdot, w, norms) == expected
    assert breach(G, h, np.full(nv, math.nan), w, norms) == 0
