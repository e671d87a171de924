"""The benchmark's --quick mode on tiny sizes: JSON shape, failures recorded."""

from __future__ import annotations

import importlib.util
import json
import math
import sys
from pathlib import Path

import numpy as np
import pytest

import qpslide
from qpslide.limitations import Rows

ROOT = Path(__file__).resolve().parents[1]
TINY = ["--quick", "--count", "3", "--ticks", "3", "--batch", "50", "--sizes", "1", "3"]


@pytest.fixture(scope="module")
def bench():
    spec = importlib.util.spec_from_file_location(
        "qpslide_benchmarks_run", ROOT / "benchmarks" / "run.py"
    )
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    yield module
    sys.modules.pop(spec.name, None)


def broken(A, b, v_u):
    raise RuntimeError("this backend always fails")


def wrong_shape(A, b, v_u):
    return np.zeros(2)


@pytest.fixture(scope="module")
def results(bench, tmp_path_factory):
    out = tmp_path_factory.mktemp("bench")
    real = bench.routes

    def with_broken_routes():
        table = real()
        table["broken (test)"] = broken
        table["wrong shape (test)"] = wrong_shape
        return table

    bench.routes = with_broken_routes
    try:
        assert bench.main([*TINY, "--out", str(out)]) == 0
    finally:
        bench.routes = real
    return out, json.loads((out / "results.json").read_text())


def test_files_are_written(results):
    out, _ = results
    assert (out / "report.md").read_text().startswith("# qpslide benchmarks")
    assert (out / "benchmark.png").read_bytes()[:4] == b"\x89PNG"


def test_json_shape(results):
    _, r = results
    assert set(r) >= {
        "env",
        "config",
        "solvers",
        "tick",
        "native_floor",
        "robot_ticks",
        "batch",
        "targets",
    }
    assert r["env"]["cpu"] and r["env"]["packages"]["numpy"]
    assert set(r["solvers"]["random"]) == {"1", "3"}
    for rows in r["solvers"]["random"].values():
        for route in (
            "enumeration",
            "daqp (native)",
            "daqp (qpsolvers)",
            "daqp (qpslide backend)",
            "slide() lists",
            "slide() arrays",
            "solve()",
            "solve() qp daqp",
        ):
            entry = rows[route]
            assert entry["median_us"] > 0 and entry["p10_us"] <= entry["p90_us"]
            assert entry["max_error"] < 1e-6 and entry["failures"] == 0
            low, high = entry["ratio_range"]  # to the raw daqp call, per repeat
            assert 0 < low <= high
        assert rows["daqp (native)"]["ratio_range"] == [1.0, 1.0]
    for k in (0, 10, 100):
        block = r["tick"][f"{k} obstacles"]
        assert set(block["stages"]) == {
            "check",
            "kinematics",
            "proximity",
            "rows",
            "solve",
            "output",
        }
        assert block["step"]["median_us"] > 0
        assert block["fused"]["median_us"] > 0
        assert block["fused"]["max_qdot_deviation"] <= 1e-12
        assert block["fused"]["uncovered_ticks"] == 0
    for k in (10, 100):  # the tick's Pinocchio and coal calls alone
        block = r["native_floor"][f"{k} obstacles"]
        assert 0 < block["floor"]["median_us"] < block["step"]["median_us"]
        assert block["coal_calls_per_tick"] >= 0
    assert r["batch"]["status"] in ("ok", "skipped")
    assert all(set(t) == {"target", "call", "value", "holds"} for t in r["targets"])
    # the kernel's 4; slide() from lists, from arrays and solve(), at 4 sizes,
    # on cones and on rows with offsets; the tick's 2; the batch's
    assert len(r["targets"]) == 4 + 3 * 4 * 2 + 2 + 1
    assert set(r["solvers"]["random_offsets"]) == {"1", "3"}
    for family in ("random", "random_offsets"):
        for rows in r["solvers"][family].values():
            for route in ("floor: read rows", "floor: gate", "solve() read all"):
                assert rows[route]["failures"] == 0
                assert rows[route]["max_error"] < 1e-6
        for floor in r["floors"][family].values():
            assert floor["floor_us"] > floor["kernel_us"] > 0
    assert {t["call"] for t in r["targets"]} == {
        "kernel",
        "slide()",
        "solve()",
        "tick",
        "batch",
    }


def test_the_daqp_route_is_the_raw_call_on_prebuilt_arrays(bench):
    # the floor: daqp.solve itself, its six arrays built before the timer
    import daqp

    problems = bench.random_problems(np.random.default_rng(0), 3, 4)
    table = bench.routes()
    assert table["daqp (native)"] == bench.RAW_DAQP
    fn, args, pick = bench._calls(problems, table)["daqp (native)"]
    assert fn is daqp.solve
    for (p, v), a in zip(problems, args, strict=True):
        assert len(a) == 6 and all(isinstance(x, np.ndarray) for x in a)
        x = pick(fn(*a))
        exact = qpslide.solve(p, v).velocity
        np.testing.assert_allclose(x, exact, atol=1e-6)


def test_failures_are_recorded_not_dropped(results):
    _, r = results
    for rows in r["solvers"]["random"].values():
        assert rows["broken (test)"]["failures"] == 3
        assert rows["broken (test)"]["max_error"] is None
        assert rows["broken (test)"]["median_us"] is not None  # still timed
        assert rows["wrong shape (test)"]["failures"] == 3
    routes = {(f["section"], f["route"]) for f in r["failures"]}
    assert ("solvers m = 1", "broken (test)") in routes
    assert ("solvers m = 3", "wrong shape (test)") in routes
    assert any("always fails" in f["error"] for f in r["failures"])


class NoRows:
    """A limitation of the user's own (the yardstick refuses controllers with one)."""

    def rows(self, tick):  # type: ignore[no-untyped-def]
        return Rows.empty()


def test_the_yardstick_computes_the_step_q_dot(bench):
    # The fused tick is only a yardstick if it does the tick's work: the same
    # q_dot as step() on a run that slides on the wall and the table edge.
    robot = bench.jaco3()
    scene = bench.tick_scenes(0)[10]
    d = np.array((1.0, -1.0, -1.0))
    v = bench.SPEED * d / np.linalg.norm(d)
    qs, steps = qpslide.SlidingController(robot, scene).rollout(
        robot.home, v, bench.DT, 200
    )
    fused = bench.FusedTick(qpslide.SlidingController(robot, scene))
    rows = 0
    for q, step in zip(qs[:-1], steps, strict=True):
        np.testing.assert_allclose(fused(q, v.tolist()), step.qdot, rtol=0, atol=1e-12)
        rows += step.problem.m
    assert rows > 200  # it slid: most ticks had one or two contact rows
    # a tick with a row it does not compute (a joint limit here) is refused
    lower = robot.lower.copy()
    lower[1] += 0.01
    q = robot.configuration(np.where(np.isfinite(lower), lower, 0.0))
    assert (
        bench.FusedTick(qpslide.SlidingController(robot, qpslide.Scene()))(
            q, [0.1, 0, 0]
        )
        is None
    )
    for other in (
        qpslide.SlidingController(robot, scene, activation="damper"),
        qpslide.SlidingController(robot, scene, elbow_margin=None, extra=[NoRows()]),
        qpslide.SlidingController(
            robot,
            qpslide.Scene(
                [
                    *scene.obstacles,
                    qpslide.HalfSpaceZone(point=(0, 0, 0), normal=(0, 0, 1)),
                ]
            ),
        ),
    ):
        with pytest.raises(ValueError):
            bench.FusedTick(other)


ROBOTS = ("jaco3", "jaco6", "ur5", "panda")


def test_every_robot_tick_is_timed_at_0_10_and_100_obstacles(results):
    _, r = results
    block = r["robot_ticks"]
    assert block["clock_pair_us"] > 0
    assert set(block["robots"]) == set(ROBOTS)
    for name in ROBOTS:
        robot = block["robots"][name]
        assert robot["loop_stopped"] == "" and robot["loop_ticks"] == block["ticks"]
        timed = robot["loop_ticks"] * block["repeats"]
        for k in (0, 10, 100):
            entry = robot[f"{k} obstacles"]
            cpu = entry["cpu"]
            assert entry["failures"] == 0, (name, k)
            assert cpu["n"] == timed and 0 < cpu["p10_us"] <= cpu["median_us"]
            assert cpu["median_us"] <= cpu["p90_us"]
            low, high = entry["over_jaco3"]
            assert 0 < low <= high
        assert robot["0 obstacles"]["records_per_tick_mean"] == 0
        # the wall and the spheres beside the links are within detection
        assert robot["10 obstacles"]["records_per_tick_mean"] >= 2
        assert robot["10 obstacles"]["ticks_with_a_near_sphere"] == block["ticks"]
    assert block["robots"]["jaco3"]["10 obstacles"]["over_jaco3"] == [1.0, 1.0]
    assert "## 2c. The tick of each robot" in (results[0] / "report.md").read_text()


@pytest.fixture(scope="module")
def fields(bench):
    from qpslide import robots

    made = {name: getattr(robots, name)() for name in ROBOTS}
    return {
        name: (robot, *bench.robot_ticks.scenes(robot, 0))
        for name, robot in made.items()
    }


@pytest.mark.parametrize("name", ROBOTS)
def test_each_obstacle_field_is_placed_around_its_robot(bench, fields, name):
    from qpslide.scene import DETECTION_DISTANCE

    rt = bench.robot_ticks
    robot, by_count, radius = fields[name]
    assert [len(by_count[k].obstacles) for k in rt.COUNTS] == list(rt.COUNTS)
    everything = by_count[max(rt.COUNTS)].obstacles
    assert [o.name for o in by_count[10].obstacles] == [
        o.name for o in everything[:10]
    ]  # nested
    state = robot.kinematics(robot.home)
    segments = np.array(state.segments).reshape(-1, 2, 3)
    radii = np.array([c.radius for c in robot.capsules])
    wall, near = everything[0], everything[1 : 1 + rt.NEAR]
    _, out, _ = rt.hand_frame(robot)
    face = wall.center @ out - wall.size[0] / 2
    front = ((segments @ out).max(axis=1) + radii).max()  # the arm's front
    np.testing.assert_allclose(face - front, rt.WALL_GAP, atol=1e-12)
    wall_only = qpslide.SlidingController(robot, qpslide.Scene([wall]))
    assert wall_only.step(robot.home, np.zeros(3), 0.01).status == "ok"  # not inside
    for sphere in near:
        gaps = rt._segment_distances(sphere.center, segments) - radii - sphere.radius
        assert 0.01 < gaps.min() < DETECTION_DISTANCE, (sphere.name, gaps.min())
    for obstacle in everything[1 + rt.NEAR :]:  # never within reach
        assert np.linalg.norm(obstacle.center) - obstacle.bounding_radius > radius
    again, radius_again = rt.scenes(robot, 0)
    assert radius_again == radius
    assert [tuple(o.center) for o in again[100].obstacles] == [
        tuple(o.center) for o in everything
    ]


# --------------------------------------------------------------------------- #
# qpslide beside pink and mink (benchmarks/peers.py) and its judge
# --------------------------------------------------------------------------- #


@pytest.fixture(scope="module")
def peers():
    sys.path.insert(0, str(ROOT / "benchmarks"))
    try:
        import judge
        import peers

        yield peers, judge
    finally:
        sys.path.remove(str(ROOT / "benchmarks"))


def _free_run(robot, commands):
    """The user's velocity followed blindly, q_dot = J^-1 v: it goes through walls."""
    q, qs, qdots = robot.home, [robot.home], []
    for v in commands:
        qdot = np.linalg.solve(robot.end_effector_jacobian(q), v)
        q = robot.integrate(q, qdot, 0.01)
        qs.append(q)
        qdots.append(qdot)
    return qs, qdots


def test_the_judge_flags_a_trajectory_that_enters_an_obstacle(peers):
    _, judge = peers
    robot = qpslide.robots.jaco3()
    wall = qpslide.Box(center=(0, -0.9, 0.7), size=(2, 0.5, 2), name="wall")
    commands = [np.array([0.0, -0.1, 0.0])] * 150  # 15 cm into a wall 7 cm away
    qs, qdots = _free_run(robot, commands)
    ref = judge.Judge(robot, [wall])
    verdict = ref.judge(qs, [robot.angles(q) for q in qs], qdots, commands)
    assert verdict["min_clearance"] < 0
    assert any("inside wall" in f for f in verdict["flags"])
    assert verdict["sliding_error_max"] > 0.05  # it did not slide: 0.1 m/s into it
    # the same command through qpslide's damper: not flagged, slides (stops)
    ctrl = qpslide.SlidingController(
        robot,
        qpslide.Scene([wall]),
        activation="damper",
        detection_distance=0.05,
        safety_distance=0.01,
        damper_gain=0.1,
    )
    q_all, steps = ctrl.rollout(robot.home, commands[0], 0.01, len(commands))
    safe = ref.judge(
        list(q_all), [robot.angles(q) for q in q_all], [s.qdot for s in steps], commands
    )
    assert safe["flags"] == [] and 0.0095 < safe["min_clearance"] < 0.015
    assert safe["sliding_error_max"] < 1e-6  # one witness row: the judge's own


def test_the_judge_flags_joint_speeds_over_their_limits(peers):
    _, judge = peers
    robot = qpslide.robots.jaco3()
    commands = [np.array([0.0, 0.0, 0.8])] * 3  # 0.8 m/s: faster than the joints
    qs, qdots = _free_run(robot, commands)
    verdict = judge.Judge(robot, []).judge(
        qs, [robot.angles(q) for q in qs], qdots, commands
    )
    assert any("over its limit" in f for f in verdict["flags"])


def test_the_judge_counts_fast_ticks_and_sign_flips(peers):
    _, judge = peers
    robot = qpslide.robots.ur5()
    limit = robot.velocity_limits[4]
    # joint 5 back and forth at 0.95 of its limit on 4 ticks, then 0.05 rad/s
    # reversed (below the flip speed) on 2 more
    qdots = [np.zeros(6) for _ in range(7)]
    for k, speed in enumerate([0.95, -0.95, 0.95, -0.95, 0.05, -0.05]):
        qdots[k][4] = speed * (limit if abs(speed) > 0.5 else 1.0)
    use = judge.Judge(robot, []).joint_speed_use(qdots)
    assert use == {"fast_ticks": 4, "sign_flips": 3}


def test_the_judge_measures_what_qpslide_measures(peers):
    # Its clearances (coal on the same capsules, its own placements) are
    # qpslide's; its projection (a raw daqp call) is qpslide's exact one.
    _, judge = peers
    robot = qpslide.robots.jaco3()
    obstacles = [
        qpslide.Box(center=(0, -0.9, 0.7), size=(2, 0.5, 2), name="wall"),
        qpslide.Box(center=(0, -0.6, 0.3), size=(2, 0.6, 0.5), name="table"),
    ]
    ref = judge.Judge(robot, obstacles)
    ctrl = qpslide.SlidingController(robot, qpslide.Scene(obstacles))
    q = robot.home
    for _ in range(60):
        step = ctrl.step(q, [0.06, -0.06, -0.06], 0.01)
        near = [p["distance"] for p in ref.pairs(q) if p["joints"] is not None]
        if math.isfinite(step.min_clearance):
            assert min(near) == pytest.approx(step.min_clearance, abs=1e-9)
        q = robot.integrate(q, step.qdot, 0.01)
    rng = np.random.default_rng(1)
    J = robot.end_effector_jacobian(robot.home)
    for _ in range(50):
        G, v = rng.standard_normal((4, 3)), rng.standard_normal(3)
        h = -np.abs(rng.standard_normal(4))
        exact = qpslide.solve(qpslide.HalfSpaces(G @ np.linalg.inv(J), h), v).velocity
        np.testing.assert_allclose(judge.project(G, h, J, v), exact, atol=1e-7)


def test_lines_of_user_code_leave_out_docstrings_and_comments(peers):
    bench, _ = peers

    # fmt: off
    def example(x):
        """A docstring
        over two lines."""
        # a comment
        y = (
            x + 1
        )

        return y
    # fmt: on

    assert bench.code_lines(example) == 5  # def, the three lines of y, return
    counts = bench.user_code()
    assert counts["qpslide"] < counts["pink"] < counts["mink"]


def test_peers_are_a_marked_skip_when_not_installed(peers, monkeypatch):
    bench, _ = peers
    monkeypatch.setattr(bench, "missing_peers", lambda: ["pin-pink"])
    result = bench.bench(quick=True)
    assert result["status"] == "skipped" and "pin-pink" in result["reason"]
    assert "[peers]" in result["reason"] and result["targets"] == []


def test_peers_quick_run(peers, tmp_path):
    pytest.importorskip("pink")
    pytest.importorskip("mink")
    pytest.importorskip("mujoco")
    bench, _ = peers
    assert bench.main(["--quick", "--repeats", "1", "--out", str(tmp_path)]) == 0
    r = json.loads((tmp_path / "peers.json").read_text())
    assert r["status"] == "ok" and r["failures"] == []
    for blocks in r["scenarios"].values():
        assert set(blocks) == {"10 obstacles", "100 obstacles"}
        for block in blocks.values():
            for name in ("qpslide", "pink", "mink"):
                entry = block[name]
                assert entry["median_us"] > 0 and entry["error"] is None
                assert entry["judge"]["flags"] == []
                # the same behaviour: the peers' paths are qpslide's
                assert entry["judge"]["path_deviation_m"] <= bench.SAME_PATH
            assert set(block["breakdown"]) == {"qpslide", "pink", "mink"}
    assert len(r["targets"]) == 2 * 2 * len(r["scenarios"])
    assert all(t["holds"] is not None for t in r["targets"])
    assert (tmp_path / "peers.md").read_text().startswith("# qpslide beside pink")


def test_the_judges_projection_for_a_redundant_arm(peers):
    # 5 joints, 3 end-effector coordinates: the closest velocity the rows allow
    from scipy.optimize import minimize

    _, judge = peers
    rng = np.random.default_rng(2)
    for _ in range(5):
        J, G = rng.standard_normal((3, 5)), rng.standard_normal((4, 5))
        h, v = -np.abs(rng.standard_normal(4)), 3 * rng.standard_normal(3)
        mine = judge.project(G, h, J, v)
        ref = minimize(
            lambda x, J=J, v=v: np.sum((J @ x - v) ** 2),
            np.zeros(5),
            constraints=[{"type": "ineq", "fun": lambda x, G=G, h=h: G @ x - h}],
            method="SLSQP",
            options={"ftol": 1e-12, "maxiter": 500},
        )
        np.testing.assert_allclose(mine, J @ ref.x, atol=1e-4)
    free = judge.project(G[:0], h[:0], J, v)  # no rows: reachable exactly
    np.testing.assert_allclose(free, v, atol=1e-9)


def test_every_scenario_runs_a_qpslide_tick(peers):
    # the scenarios not run by default (--robots) must not rot: each one's
    # qpslide arm is built with its options and ticks at home
    bench, _ = peers
    for name, scenario in bench.SCENARIOS.items():
        robot = scenario.robot()
        arm = scenario.arm("qpslide", robot, bench.scene(scenario, 10, 0))
        qdot = arm.tick(scenario.commands(quick=True)[0])
        assert qdot.shape == (robot.nv,) and np.isfinite(qdot).all(), name
    assert set(bench.DEFAULT_ROBOTS) <= set(bench.SCENARIOS)


def test_the_peers_breakdown_times_the_stages_step_runs(peers):
    # qpslide's breakdown calls step()'s own stage methods: chained, they give
    # step()'s qdot on every kind of tick (jaco3's end-effector tick, the
    # joint-space ones), tick after tick of a closed loop
    bench, _ = peers
    assert {"jaco3", "ur5", "panda"} <= set(bench.DEFAULT_ROBOTS)
    for name in bench.DEFAULT_ROBOTS:
        scenario = bench.SCENARIOS[name]
        robot = scenario.robot()
        obstacles = bench.scene(scenario, 10, 0)
        arm, twin = (scenario.arm("qpslide", robot, obstacles) for _ in "ab")
        stages = bench._stages("qpslide", arm, twin)
        labels = [label for label, _ in stages]
        assert labels == [*bench.QPSLIDE_STAGES, bench.WHOLE], name
        reference = scenario.arm("qpslide", robot, obstacles)
        for v in scenario.commands(quick=True)[:20]:
            out = [fn(reference.q, v) for _, fn in stages[:-1]][-1]
            expected = reference.ctrl.step(reference.q, v, reference.dt).qdot
            np.testing.assert_array_equal(out.qdot, expected, err_msg=name)
            reference.advance(expected)


# --------------------------------------------------------------------------- #
# The tick beside a point cloud and a depth frame -> PointCloud (clouds.py)
# --------------------------------------------------------------------------- #


@pytest.fixture(scope="module")
def cloud_bench():
    sys.path.insert(0, str(ROOT / "benchmarks"))
    try:
        import clouds

        yield clouds
    finally:
        sys.path.remove(str(ROOT / "benchmarks"))


def test_the_cloud_benchmark_times_ticks_and_a_frame(cloud_bench, tmp_path):
    args = ["--ticks", "3", "--repeats", "1", "--sizes", "2000", "50000"]
    assert cloud_bench.main([*args, "--robots", "jaco3", "--out", str(tmp_path)]) == 0
    r = json.loads((tmp_path / "clouds.json").read_text())
    block = r["ticks"]["jaco3"]
    assert block["ticks"] == 3 and block["plain_us"] > 0
    for size in (2000, 50000):
        row = block[f"{size} points"]
        assert row["over_plain"] > 0 and row["voxels"] > 0
        # the hand is over the table: the cloud is in the problem every tick
        assert row["cloud_records_per_tick_mean"] >= 1 and row["ticks_not_ok"] == 0
    assert r["frame"]["from_depth_with_robot_ms"] > 0 and r["frame"]["voxels"] > 0
    assert set(r["targets"]) == {
        "tick_50k_over_plain_at_most_3",
        "frame_under_33_ms",
        "full_frame_under_33_ms",
    }
    assert r["full_frame"]["pixels_hit"] == 640 * 480
    assert "jaco3" in r["targets"]["tick_50k_over_plain_at_most_3"]


def test_the_cloud_benchmarks_points_lie_on_the_floor_and_the_table(cloud_bench):
    from qpslide.robots import jaco3

    robot = jaco3()
    points = cloud_bench.cloud_points(robot, 4000, 0)
    table = cloud_bench.table(robot)
    assert points.shape == (4000, 3)
    floor = points[:2000]
    assert np.all(floor[:, 2] == 0.0)
    assert np.all(np.hypot(floor[:, 0], floor[:, 1]) > cloud_bench.BASE_CLEARANCE)
    local = (points[2000:] - table.center) @ np.asarray(table.rotation)
    excess = np.abs(local) - 0.5 * np.asarray(table.size)
    assert np.allclose(excess.max(axis=1), 0.0, atol=1e-12)  # on its faces
