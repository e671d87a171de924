"""qpslide beside pink and mink: the same arm, scene and behaviour, tick by tick.

Run (from the repository root, with the extra ``pip install -e .[peers]``)::

    PYTHONPATH=. python benchmarks/peers.py [--quick] [--out DIR]

or as a section of ``benchmarks/run.py --peers``. Writes ``DIR/peers.md`` and
``DIR/peers.json`` (default ``DIR`` = ``benchmark-results``).

The scenarios (``SCENARIOS``; jaco3, UR5 and the Panda by default,
``DEFAULT_ROBOTS``): jaco3 (``qpslide.robots.jaco3()``, its capsules, the
end-effector tick) commanded by a user's piecewise-constant end-effector
velocity that slides the hand on a wall, along the wall/table edge and on the
table, then folds the arm back, the elbow meeting a box behind it while the
hand slides on the table's edge, and on until joint 3 meets its lower limit;
the UR5 and the Panda (joint-space ticks, position task) pushed into a
wall/table edge, along it and back along the table. Scenes of 10 and 100
obstacles: the near ones, the rest 1.5-3 m away (seeded, deterministic). The
three libraries are written as their users would (``peer_arms.py``) and tuned
to one behaviour (qpslide's damper).

Each repeat runs the three in lockstep, tick by tick, in an order rotating
every tick, each on its own trajectory; the CPU time (``time.process_time``)
of every tick (``tick``: the user's velocity in, joint velocities out; the
integration is not timed) is kept. A library-independent judge
(``judge.py``: coal clearances, the exact sliding velocity by a raw daqp
call) checks every trajectory, and how far each peer's is from qpslide's.
"""

from __future__ import annotations

import argparse
import ast
import importlib.util
import inspect
import json
import math
import sys
import textwrap
import time
import traceback
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from importlib import metadata
from pathlib import Path
from typing import Any

import numpy as np

import qpslide
from qpslide.geometry import Box, Sphere
from qpslide.robots import jaco3, panda, ur5

sys.path.insert(0, str(Path(__file__).resolve().parent))
import peer_arms  # beside this script
from judge import Judge, Law

DT = 0.01
OBSTACLE_COUNTS = (10, 100)
#: What has to be installed for the peers: (import name, distribution).
PEERS = (("pink", "pin-pink"), ("mink", "mink"), ("mujoco", "mujoco"))
PACKAGES = ("pin", "coal", "daqp", "qpsolvers", "pin-pink", "mink", "mujoco", "numpy")
#: Issue 13's target 2: qpslide's tick at most this fraction of each peer's.
TARGETS = {"pink": 1 / 5, "mink": 1 / 2}
#: Largest acceptable deviation of a peer's end-effector path from qpslide's
#: [m] for "the same behaviour".
SAME_PATH = 2e-3


@dataclass(frozen=True)
class Scenario:
    """A robot, its near obstacles and the user's commands.

    Attributes:
        robot: The qpslide robot factory.
        near: The obstacles the arm meets.
        phases: ``(direction, ticks, speed [m/s])`` of the user's command.
        options: More arguments of qpslide's controller, ``(name, value)``.
    """

    robot: Callable[[], qpslide.Robot]
    near: tuple[Box | Sphere, ...]
    phases: tuple[tuple[tuple[float, float, float], int, float], ...]
    options: tuple[tuple[str, Any], ...] = ()

    def arm(
        self, library: str, robot: qpslide.Robot, obstacles: Sequence[Box | Sphere]
    ) -> Any:
        """The library's arm for this scenario (``peer_arms.ARMS``).

        Raises:
            ValueError: The robot's end-effector point is offset from its frame
                (the peers' tasks are written on the frame itself).
        """
        if np.any(np.asarray(robot.end_effector_offset) != 0):
            raise ValueError("peer_arms tracks the end-effector frame's origin")
        extra = dict(self.options) if library == "qpslide" else {}
        return peer_arms.ARMS[library](robot, obstacles, DT, **extra)

    def commands(self, quick: bool) -> list[np.ndarray]:
        """The user's velocity of every tick (``quick``: a fifth of each phase)."""
        out = []
        for direction, ticks, speed in self.phases:
            d = np.asarray(direction, dtype=float)
            v = speed * d / np.linalg.norm(d)
            out += [v] * (max(ticks // 5, 1) if quick else ticks)
        return out


#: The any-arm controller's options the peers' behaviour needs: position
#: task, among the joint velocities giving the sliding velocity the least
#: joint speed (pink's and mink's tiny damping picks the same), no
#: singular-value limitation (the peers have none).
ANY_ARM = (
    ("task", "position"),
    ("secondary", "least speed"),
    ("singular_value", None),
)
#: The scenarios, by robot; ``DEFAULT_ROBOTS`` run unless ``--robots`` says
#: otherwise. A robot is one entry: its factory, near obstacles, phases and
#: the controller's options.
SCENARIOS = {
    "jaco3": Scenario(
        robot=jaco3,
        near=(
            Box(center=(0, -0.9, 0.7), size=(2, 0.5, 2), name="wall"),
            Box(center=(0, -0.6, 0.3), size=(2, 0.6, 0.5), name="table"),
            Box(center=(0, 0.36, 0.6), size=(0.6, 0.1, 0.4), name="elbow_box"),
        ),
        phases=(
            ((1.0, -1.0, -1.0), 150, 0.1),  # into the wall/table edge
            ((0.0, 1.0, -0.2), 250, 0.1),  # back along the table
            ((0.0, 1.0, -1.0), 400, 0.1),  # elbow on its box, joint 3's limit
        ),
    ),
    # The any-arm controller's arms (issue 12): joint-space ticks.
    "ur5": Scenario(
        robot=ur5,
        near=(
            Box(center=(0.95, 0, 0.5), size=(0.6, 2, 2), name="wall"),
            Box(center=(0.5, 0, 0.15), size=(0.6, 2, 0.4), name="table"),
        ),
        phases=(
            ((1.0, 0.0, -1.0), 150, 0.1),  # into the wall/table edge
            ((0.0, 1.0, 0.0), 200, 0.1),  # along it
            ((-1.0, 0.0, -0.3), 150, 0.1),  # back along the table
        ),
        options=ANY_ARM,
    ),
    "panda": Scenario(
        robot=panda,
        near=(
            Box(center=(0.8, 0, 0.5), size=(0.6, 2, 2), name="wall"),
            Box(center=(0.5, 0, 0.2), size=(0.6, 2, 0.4), name="table"),
        ),
        phases=(
            ((1.0, 0.0, -1.0), 150, 0.1),
            ((0.0, 1.0, 0.0), 200, 0.1),
            ((-1.0, 0.0, -0.3), 150, 0.1),
        ),
        options=ANY_ARM,
    ),
}
DEFAULT_ROBOTS = ("jaco3", "ur5", "panda")


def far_obstacles(count: int, seed: int) -> list[Box | Sphere]:
    """Obstacles 1.5 - 3 m from the base (beyond reach), half boxes, named."""
    rng = np.random.default_rng(seed)
    out: list[Box | Sphere] = []
    for k in range(count):
        u = rng.standard_normal(3)
        c = rng.uniform(1.5, 3.0) * u / np.linalg.norm(u) + (0.0, 0.0, 0.5)
        if k % 2:
            out.append(Sphere(center=c, radius=rng.uniform(0.05, 0.2), name=f"far_{k}"))
        else:
            out.append(Box(center=c, size=rng.uniform(0.1, 0.4, 3), name=f"far_{k}"))
    return out


def scene(scenario: Scenario, count: int, seed: int) -> list[Box | Sphere]:
    """The near obstacles and far ones, ``count`` in all."""
    return [*scenario.near, *far_obstacles(count - len(scenario.near), seed)]


def missing_peers() -> list[str]:
    """The distributions of the peers that are not installed."""
    return [dist for mod, dist in PEERS if importlib.util.find_spec(mod) is None]


# --------------------------------------------------------------------------- #
# Lines of user code
# --------------------------------------------------------------------------- #


def code_lines(*functions: Callable[..., Any]) -> int:
    """Lines of code of functions: no blank lines, comments or docstrings.

    A statement spanning several lines counts as the lines it spans (as
    formatted here, 88 columns).
    """
    total = 0
    for fn in functions:
        source = textwrap.dedent(inspect.getsource(fn))
        tree = ast.parse(source)
        lines: set[int] = set()
        docstrings = set()
        for node in ast.walk(tree):
            body = getattr(node, "body", None)
            if isinstance(body, list) and body:
                first = body[0]
                if (
                    isinstance(first, ast.Expr)
                    and isinstance(getattr(first, "value", None), ast.Constant)
                    and isinstance(first.value.value, str)
                ):
                    docstrings.update(range(first.lineno, first.end_lineno + 1))
        for node in ast.walk(tree):
            if isinstance(node, ast.stmt) and not isinstance(
                node, (ast.FunctionDef, ast.ClassDef)
            ):
                lines.update(range(node.lineno, (node.end_lineno or node.lineno) + 1))
            elif isinstance(node, (ast.FunctionDef, ast.ClassDef)):
                lines.add(node.lineno)  # the signature's first line
        text = source.splitlines()
        total += sum(
            1
            for n in lines - docstrings
            if text[n - 1].strip() and not text[n - 1].strip().startswith("#")
        )
    return total


def user_code() -> dict[str, int]:
    """Each library's lines of user code (setup, tick, integration, helpers)."""
    arms = peer_arms
    methods = ("__init__", "tick", "advance")
    return {
        "qpslide": code_lines(*(getattr(arms.QpslideArm, m) for m in methods)),
        "pink": code_lines(
            *(getattr(arms.PinkArm, m) for m in methods),
            arms._segment_placement,
            arms.moving_capsules,
        ),
        "mink": code_lines(
            *(getattr(arms.MinkArm, m) for m in methods),
            arms.mjcf,
            arms._nums,
            arms._tag,
            arms.moving_capsules,
        ),
        # the same with an MJCF at hand (no generator)
        "mink, MJCF given": code_lines(
            *(getattr(arms.MinkArm, m) for m in methods), arms.moving_capsules
        ),
    }


# --------------------------------------------------------------------------- #
# The run
# --------------------------------------------------------------------------- #


def stats(t: Sequence[float]) -> dict[str, float | None]:
    """Median, p10, p90 and IQR [us] of a sample."""
    if not len(t):
        return {"median_us": None, "p10_us": None, "p90_us": None, "iqr_us": None}
    q10, q25, q50, q75, q90 = np.percentile(t, [10, 25, 50, 75, 90]).tolist()
    return {"median_us": q50, "p10_us": q10, "p90_us": q90, "iqr_us": q75 - q25}


def lockstep(
    scenario: Scenario,
    robot: qpslide.Robot,
    obstacles: Sequence[Box | Sphere],
    commands: Sequence[np.ndarray],
    libraries: Sequence[str],
) -> dict[str, dict[str, Any]]:
    """One repeat: every library's arm on its own trajectory, tick by tick.

    Returns, by library: ``times_us`` per tick, ``angles`` (ticks + 1, nv),
    ``qdots`` (ticks, nv), or ``error`` if its tick raised.
    """
    arms = {name: scenario.arm(name, robot, obstacles) for name in libraries}
    out = {
        name: {"times_us": [], "angles": [arm.angles()], "qdots": [], "error": None}
        for name, arm in arms.items()
    }
    clock = time.process_time
    names = list(arms)
    for k, v in enumerate(commands):
        for name in names[k % len(names) :] + names[: k % len(names)]:
            record = out[name]
            if record["error"]:
                continue
            arm = arms[name]
            start = clock()
            try:
                qdot = np.asarray(arm.tick(v), dtype=float)
            except Exception as err:  # recorded; that library stops here
                record["error"] = f"tick {k}: {err!r}"[:300]
                continue
            record["times_us"].append((clock() - start) * 1e6)
            arm.advance(qdot)
            record["qdots"].append(qdot)
            record["angles"].append(arm.angles())
    return out


def _stages(
    name: str, arm: Any, twin: Any
) -> list[tuple[str, Callable[[Any, Any], Any]]]:
    """A library's tick cut into its parts, each ``f(q, v)`` on the arm's own
    objects, in the order the tick runs them (the first sets the state).

    ``twin`` is a second arm of the library: qpslide's whole ``step()`` runs on
    it, so that each controller sees each configuration once (its proximity
    step carries bounds from tick to tick).
    """
    if name == "qpslide":
        return _qpslide_stages(arm.ctrl, arm.dt, twin)
    import qpsolvers

    lib = arm.pink if name == "pink" else arm.mink
    cfg, held = arm.configuration, {}

    def update(q: Any, v: Any) -> None:
        cfg.update(q)
        if name == "pink":
            pose = cfg.get_transform_frame_to_world(arm.frame).copy()
            pose.translation += v * arm.dt
        else:
            now = cfg.get_transform_frame_to_world("end_effector", "site")
            pose = arm.mink.SE3.from_rotation_and_translation(
                now.rotation(), now.translation() + v * arm.dt
            )
        arm.task.set_target(pose)

    def build(q: Any, v: Any) -> None:
        extra = {"barriers": arm.barriers} if name == "pink" else {}
        held["problem"] = lib.build_ik(
            cfg, [arm.task], arm.dt, limits=arm.limits, **extra
        )

    if name == "pink":
        barrier = arm.barriers[0]
        part = (
            "of which the barrier",
            lambda q, v: (barrier.compute_jacobian(cfg), barrier.compute_barrier(cfg)),
        )
        first = "update (FK, every pair's distance)"
    else:
        collision = arm.limits[-1]
        part = (
            "of which CollisionAvoidanceLimit",
            lambda q, v: collision.compute_qp_inequalities(cfg, arm.dt),
        )
        first = "update (mj_kinematics, mj_comPos)"
    return [
        (first, update),
        ("build_ik (task, limits)", build),
        part,
        (
            "solve (qpsolvers daqp)",
            lambda q, v: qpsolvers.solve_problem(held["problem"], "daqp"),
        ),
    ]


#: qpslide's stages, in the order ``step()`` runs them.
QPSLIDE_STAGES = ("check", "kinematics", "proximity", "rows", "solve", "output")
WHOLE = "whole step() (another controller)"


def _qpslide_stages(
    ctrl: qpslide.SlidingController, dt: float, twin: Any
) -> list[tuple[str, Callable[[Any, Any], Any]]]:
    """``step()`` cut at its stages, each the very method ``step`` calls.

    ``check``: the arguments (``_check``, the speed clamp); ``kinematics``:
    one Pinocchio pass, the Jacobian (inverted for jaco3's end-effector
    tick); ``proximity``: the records (coal, culling); ``rows``: every
    limitation's rows and the problem (``build``); ``solve``: the exact
    projection (``_solve``, or ``_solve_joint`` in joint space); ``output``:
    the post-solve bounds and the step record (``_output``). The last stage
    returns the step, whose ``qdot`` is ``step()``'s (``tests/test_benchmarks
    .py`` checks it).
    """
    held: dict[str, Any] = {}
    joint = ctrl.joint_space

    def check(q: Any, v: Any) -> None:
        held["q"], held["v"], held["dt"] = ctrl._check(q, v, dt)
        held["command"], held["clamped"] = ctrl.task.clamp(held["v"], ctrl.max_speed)

    def kinematics(q: Any, v: Any) -> None:
        if joint:
            held["kinematics"] = ctrl._joint_kinematics(held["q"])
        else:
            held["kinematics"] = ctrl._kinematics(held["q"])

    def proximity(q: Any, v: Any) -> None:
        held["records"] = ctrl._proximities(held["kinematics"][0])

    def rows(q: Any, v: Any) -> None:
        if joint:
            tick = ctrl._joint_tick(*held["kinematics"], held["records"], held["dt"])
        else:
            tick = ctrl._tick(
                held["q"], *held["kinematics"], held["records"], held["dt"]
            )
        held["tick"] = tick
        held["rows"], held["problem"] = ctrl.build(tick)

    def solve(q: Any, v: Any) -> None:
        if joint:
            held["result"] = ctrl._solve_joint(
                held["tick"], held["problem"], held["command"]
            )
        else:
            held["result"] = ctrl._solve(held["problem"], held["command"])

    def output(q: Any, v: Any) -> Any:
        return ctrl._output(
            held["tick"],
            held["rows"],
            held["problem"],
            held["result"],
            held["v"],
            held["clamped"],
        )

    def whole(q: Any, v: Any) -> None:
        twin.q = q
        twin.tick(v)

    parts = (check, kinematics, proximity, rows, solve, output)
    return [*zip(QPSLIDE_STAGES, parts, strict=True), (WHOLE, whole)]


def breakdown(
    scenario: Scenario,
    robot: qpslide.Robot,
    obstacles: Sequence[Box | Sphere],
    angles: Sequence[np.ndarray],
    commands: Sequence[np.ndarray],
    repeats: int,
) -> dict[str, dict[str, Any]]:
    """Where each library's tick goes, on the configurations of qpslide's run.

    The libraries take turns tick by tick; each part is timed (CPU) on its own.
    """
    parts = {
        name: _stages(
            name,
            scenario.arm(name, robot, obstacles),
            scenario.arm(name, robot, obstacles),
        )
        for name in peer_arms.ARMS
    }
    qs = {
        "qpslide": [robot.configuration(a) for a in angles],
        "pink": [robot.configuration(a) for a in angles],
        "mink": [np.asarray(a, dtype=float) for a in angles],  # hinge angles
    }
    times: dict[str, dict[str, list[float]]] = {
        name: {label: [] for label, _ in stages} for name, stages in parts.items()
    }
    clock = time.process_time
    for _ in range(repeats):
        for k, v in enumerate(commands[: len(angles)]):  # (a run may stop early)
            for name, stages in parts.items():
                q = qs[name][k]
                for label, fn in stages:
                    start = clock()
                    try:
                        fn(q, v)
                    except Exception:  # the lockstep records the failures
                        break
                    times[name][label].append((clock() - start) * 1e6)
    return {
        name: {label: stats(t) for label, t in stages.items()}
        for name, stages in times.items()
    }


def judged(
    robot: qpslide.Robot,
    obstacles: Sequence[Box | Sphere],
    commands: Sequence[np.ndarray],
    runs: dict[str, dict[str, Any]],
) -> dict[str, dict[str, Any]]:
    """The judge's metrics of each library's trajectory, and its distance to
    qpslide's (end-effector path [m], joint angles [rad])."""
    judge = Judge(
        robot,
        obstacles,
        Law(
            detection=peer_arms.D_I,
            safety=peer_arms.D_S,
            gain=peer_arms.GAIN,
            joint_margin=peer_arms.JOINT_MARGIN,
            joint_gain=peer_arms.JOINT_GAIN,
            dt=DT,
        ),
    )
    out = {}
    for name, run in runs.items():
        angles = np.array(run["angles"])
        qs = [robot.configuration(a) for a in angles]
        n = len(run["qdots"])
        out[name] = judge.judge(qs, angles, run["qdots"], commands[:n])
    ref = out.get("qpslide")
    for name, verdict in out.items():
        if ref is None:
            break
        n = min(len(verdict["positions"]), len(ref["positions"]))
        a, b = (
            np.array(runs[name]["angles"][:n]),
            np.array(runs["qpslide"]["angles"][:n]),
        )
        verdict["path_deviation_m"] = float(
            np.linalg.norm(
                verdict["positions"][:n] - ref["positions"][:n], axis=1
            ).max()
        )
        verdict["angle_deviation_rad"] = float(np.abs(a - b).max())
    for verdict in out.values():
        verdict["end_position"] = verdict.pop("positions")[-1].tolist()
    return out


def bench(
    quick: bool = False,
    repeats: int | None = None,
    seed: int = 0,
    robots: Sequence[str] = DEFAULT_ROBOTS,
) -> dict[str, Any]:
    """The robots' scenarios at 10 and 100 obstacles: times, ratios, the judge.

    Returns a dict with ``status`` ``"ok"`` or ``"skipped"`` (peers missing:
    ``reason``), ``scenarios`` (by robot, then ``"10 obstacles"`` ...),
    ``user_code`` (lines per library), ``targets`` and ``failures``.
    """
    missing = missing_peers()
    if missing:
        return {
            "status": "skipped",
            "reason": f"not installed: {', '.join(missing)} (pip install -e .[peers])",
            "targets": [],
            "failures": [],
        }
    repeats = repeats or (2 if quick else 5)
    libraries = tuple(peer_arms.ARMS)
    failures: list[dict[str, Any]] = []
    result: dict[str, Any] = {
        "status": "ok",
        "quick": quick,
        "repeats": repeats,
        "dt": DT,
        "libraries": list(libraries),
        "scenarios": {},
        "user_code": user_code(),
        "failures": failures,
    }
    for robot_name in robots:
        scenario = SCENARIOS[robot_name]
        robot = scenario.robot()
        commands = scenario.commands(quick)
        blocks: dict[str, Any] = {}
        for count in OBSTACLE_COUNTS:
            obstacles = scene(scenario, count, seed)
            times: dict[str, list[float]] = {name: [] for name in libraries}
            per_repeat: dict[str, list[float]] = {name: [] for name in libraries}
            runs: dict[str, dict[str, Any]] = {}
            for _ in range(repeats):
                runs = lockstep(scenario, robot, obstacles, commands, libraries)
                for name, run in runs.items():
                    times[name] += run["times_us"]
                    per_repeat[name].append(
                        float(np.median(run["times_us"]))
                        if run["times_us"]
                        else math.nan
                    )
            for name, run in runs.items():
                if run["error"]:
                    failures.append(
                        {
                            "section": f"{robot_name} {count}",
                            "library": name,
                            "error": run["error"],
                        }
                    )
            verdicts = judged(robot, obstacles, commands, runs)
            most = verdicts["qpslide"]["most_pairs_within_detection"]
            if most > peer_arms.PINK_PAIRS:
                failures.append(
                    {
                        "section": f"{robot_name} {count}",
                        "library": "pink",
                        "error": f"{most} pairs within the detection distance at "
                        f"once, pink's barrier keeps {peer_arms.PINK_PAIRS}",
                    }
                )
            block: dict[str, Any] = {
                "obstacles": count,
                "ticks": len(commands),
                "breakdown": breakdown(
                    scenario,
                    robot,
                    obstacles,
                    runs["qpslide"]["angles"][:-1],
                    commands,
                    max(repeats // 2, 1),
                ),
            }
            for name in libraries:
                ratios = [
                    mine / ref
                    for mine, ref in zip(
                        per_repeat[name], per_repeat["qpslide"], strict=True
                    )
                ]
                block[name] = {
                    **stats(times[name]),
                    "ratio_to_qpslide": float(np.median(times[name]))
                    / float(np.median(times["qpslide"]))
                    if times[name] and times["qpslide"]
                    else None,
                    "ratio_range": [min(ratios), max(ratios)] if ratios else None,
                    "judge": verdicts[name],
                    "error": runs[name]["error"],
                }
            blocks[f"{count} obstacles"] = block
        result["scenarios"][robot_name] = blocks
    result["targets"] = targets(result)
    return result


def targets(result: dict[str, Any]) -> list[dict[str, Any]]:
    """Target 2, verdict by verdict: qpslide's tick <= 1/5 pink's, <= 1/2 mink's.

    A verdict needs both trajectories judged the same behaviour (end-effector
    paths within ``SAME_PATH``, no flags); otherwise it is ``None`` (not
    measured) and says why.
    """
    out = []
    for robot_name, blocks in result["scenarios"].items():
        for key, block in blocks.items():
            for peer, bound in TARGETS.items():
                target = (
                    f"{robot_name}, {key}: qpslide's tick <= 1/{round(1 / bound)} "
                    f"of {peer}'s"
                )
                mine, theirs = block["qpslide"], block[peer]
                if mine["median_us"] is None or theirs["median_us"] is None:
                    out.append(
                        {
                            "target": target,
                            "call": "tick",
                            "value": "not measured (a tick failed)",
                            "holds": None,
                        }
                    )
                    continue
                share = mine["median_us"] / theirs["median_us"]
                low, high = theirs["ratio_range"]
                j = theirs["judge"]
                same = (
                    j["path_deviation_m"] <= SAME_PATH
                    and not j["flags"]
                    and not mine["judge"]["flags"]
                )
                value = (
                    f"qpslide {mine['median_us']:.0f} us, {peer} "
                    f"{theirs['median_us']:.0f} us: {peer} / qpslide = "
                    f"{1 / share:.2f} ({low:.2f}-{high:.2f} over the repeats); "
                    f"paths {j['path_deviation_m'] * 1e3:.2f} mm apart"
                )
                out.append(
                    {
                        "target": target,
                        "call": "tick",
                        "value": value if same else value + " (NOT the same behaviour)",
                        "holds": (share <= bound) if same else None,
                    }
                )
    return out


# --------------------------------------------------------------------------- #
# Report
# --------------------------------------------------------------------------- #


def environment() -> dict[str, Any]:
    """Versions of the packages compared."""
    versions = {}
    for name in PACKAGES:
        try:
            versions[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            versions[name] = None
    return versions


def _mm(x: float | None) -> str:
    return "-" if x is None or not math.isfinite(x) else f"{x * 1e3:.2f}"


def report(result: dict[str, Any]) -> list[str]:
    """The Markdown section (a list of lines)."""
    if result.get("status") != "ok":
        return [f"**{result.get('status', 'failed').upper()}**: {result.get('reason')}"]
    code = result["user_code"]
    lines = [
        "The same arm (its qpslide capsules), scene and behaviour in qpslide, pink "
        "and mink (`benchmarks/peer_arms.py`): the velocity damper (detected at "
        f"{peer_arms.D_I * 1e3:.0f} mm, approach <= {peer_arms.GAIN}/s x (d - "
        f"{peer_arms.D_S * 1e3:.0f} mm)), the joint limits' damper "
        f"({peer_arms.JOINT_GAIN}/s), the joint speed limits. pink: "
        f"`SelfCollisionBarrier` gain {peer_arms.GAIN}/s, `safe_displacement_gain=0`, "
        f"`d_min` {peer_arms.D_S}, {peer_arms.PINK_PAIRS} closest pairs, daqp; mink: "
        "`CollisionAvoidanceLimit` on an MJCF generated from the Pinocchio model, "
        f"gain {peer_arms.GAIN * DT * DT:g} (per tick), its broadphase on, daqp. "
        "Each peer as its best user would set it up (checked against their "
        "sources): daqp, the fastest backend qpsolvers has for these dense "
        "problems, for both; mink's `CollisionAvoidanceLimit` with its default "
        "vectorised bounding-sphere broadphase (in use above 16 pairs), pink's "
        "`SelfCollisionBarrier` on the fewest closest pairs that keep qpslide's "
        "path and without its safe-displacement term (`safe_displacement_gain=0`"
        ", which pink then skips). What neither can avoid is theirs: pink's "
        "`Configuration.update` runs coal on every pair (`computeCollisions` "
        "and `computeDistances`), mink's limit has one row per pair. "
        f"{result['repeats']} repeats, the three in lockstep tick by tick "
        "(order rotating); CPU time per tick (`time.process_time`), median us "
        "(p10-p90); ratios to qpslide with their range over the repeats.",
        "",
        "The judge (`benchmarks/judge.py`, none of the three libraries' code): "
        "clearances by coal on the same capsules; the exact sliding velocity, "
        "projection of the user's velocity on the damper's witness-point rows, "
        "the joint limits and speeds, by a raw daqp call; **sliding error** "
        "= |J q̇ - v_exact|, **tracking** = mean |J q̇ - v_user|, "
        "**progress** = distance moved along the command / distance asked; "
        "**path gap** = the largest distance between the end-effector's path "
        "and qpslide's at the same tick; **ticks > 0.9 limit** = ticks with a "
        "joint above 0.9 of its speed limit, **sign flips** = joint speeds "
        "above 0.1 rad/s reversed from one tick to the next, summed over the "
        "joints (the joint speed a library spends, e.g. turning a wrist back "
        "and forth).",
        "",
        f"Lines of user code (setup, tick, integration and helpers; "
        f"`peers.code_lines`): qpslide {code['qpslide']}, pink {code['pink']}, "
        f"mink {code['mink']} (of which the MJCF generator "
        f"{code['mink'] - code['mink, MJCF given']}: no JACO MJCF ships).",
        "",
    ]
    for robot_name, blocks in result["scenarios"].items():
        for key, block in blocks.items():
            lines += [
                f"### {robot_name}, {key} ({block['ticks']} ticks)",
                "",
                "| library | tick us (p10-p90) | / qpslide (range) | path gap mm | "
                "angle gap rad | sliding error max / median mm/s | tracking mm/s | "
                "progress | min clearance mm (self) | max joint speed rad/s | "
                "ticks > 0.9 limit | sign flips | flags |",
                "|---|---|---|---|---|---|---|---|---|---|---|---|---|",
            ]
            for name in result["libraries"]:
                b = block[name]
                j = b["judge"]
                if b["median_us"] is None:
                    lines.append(f"| {name} | FAILED: {b['error']} |" + " |" * 11)
                    continue
                rr = b["ratio_range"]
                flags = "; ".join(j["flags"][:3]) + (
                    f" (+{len(j['flags']) - 3})" if len(j["flags"]) > 3 else ""
                )
                lines.append(
                    f"| {name} | {b['median_us']:.0f} ({b['p10_us']:.0f}-"
                    f"{b['p90_us']:.0f}) | {b['ratio_to_qpslide']:.2f} "
                    f"({rr[0]:.2f}-{rr[1]:.2f}) | {_mm(j['path_deviation_m'])} | "
                    f"{j['angle_deviation_rad']:.1e} | "
                    f"{_mm(j['sliding_error_max'])} / "
                    f"{_mm(j['sliding_error_median'])} | "
                    f"{_mm(j['tracking_error_mean'])} | {j['sliding_progress']:.3f} | "
                    f"{_mm(j['min_clearance'])} ({_mm(j['min_self_clearance'])}) | "
                    f"{j['max_joint_speed']:.3f} | {j['fast_ticks']} | "
                    f"{j['sign_flips']} | {flags or 'none'} |"
                )
                if b["error"]:
                    lines.append(f"| | stopped: {b['error']} |" + " |" * 11)
            lines += [
                "",
                "Where each tick goes: CPU us, median (p10-p90), each part timed "
                "on its own on the configurations of qpslide's run, the "
                "libraries taking turns tick by tick.",
                "",
                "| library | part | us |",
                "|---|---|---|",
            ]
            for name, parts in block.get("breakdown", {}).items():
                for label, st in parts.items():
                    if st["median_us"] is None:
                        continue
                    lines.append(
                        f"| {name} | {label} | {st['median_us']:.0f} "
                        f"({st['p10_us']:.0f}-{st['p90_us']:.0f}) |"
                    )
                lines.append(
                    f"| {name} | sum of the parts' medians | "
                    f"{parts_sum(name, parts):.0f} |"
                )
            lines.append("")
    lines += ["| target | measured | verdict |", "|---|---|---|"]
    for t in result["targets"]:
        verdict = {True: "holds", False: "does not hold", None: "not measured"}[
            t["holds"]
        ]
        lines.append(f"| {t['target']} | {t['value']} | **{verdict}** |")
    failing = [t["target"] for t in result["targets"] if t["holds"] is False]
    if failing:
        lines += ["", "Not holding: " + "; ".join(failing) + ".", "", why(result)]
    return lines


def parts_sum(name: str, parts: dict[str, dict[str, Any]]) -> float:
    """The sum of a library's parts' medians [us]: its stages, not the whole
    step (qpslide) nor the parts "of which" (the peers' shares of build_ik)."""
    return sum(
        st["median_us"] or 0.0
        for label, st in parts.items()
        if label != WHOLE and not label.startswith("of which")
    )


def why(result: dict[str, Any]) -> str:
    """Why the targets that fail do, from the breakdown's medians [us]."""
    parts = []
    for robot_name, blocks in result["scenarios"].items():
        for key, block in blocks.items():
            b = block.get("breakdown")
            if not b:
                continue
            m = {
                n: {k: v["median_us"] or 0.0 for k, v in p.items()}
                for n, p in b.items()
            }
            q, k = m["qpslide"], m["mink"]
            stages = ", ".join(f"{label} {q[label]:.0f}" for label in QPSLIDE_STAGES)
            parts.append(
                f"{robot_name}, {key}: qpslide's step() {q[WHOLE]:.0f} us ({stages}); "
                f"mink's {k['update (mj_kinematics, mj_comPos)']:.0f} (update) + "
                f"{k['build_ik (task, limits)']:.0f} (build_ik, of which "
                f"{k['of which CollisionAvoidanceLimit']:.0f} its collision limit) + "
                f"{k['solve (qpsolvers daqp)']:.0f} (solve)"
            )
    return (
        "Where the time goes (each part timed on its own): "
        + "; ".join(parts)
        + ". mink's distances are MuJoCo's, native, behind a vectorised "
        "broadphase, its tasks and limits a few numpy calls each; qpslide's "
        "kinematics, proximity and rows are Python around Pinocchio and coal, "
        "and its joint-space solve (daqp's face, warm-started, then solved "
        "exactly and certified in numpy: ~300 Python-level calls) is the "
        "largest stage of a UR5 or Panda tick. Tried here: CPU time rather "
        "than wall time (the machine is shared), the three in lockstep with "
        "their order rotating tick by tick, "
        "pink's barrier on 2 to 8 closest pairs (4 or more give qpslide's path "
        "on jaco3; 6 is used, the most within the detection distance at once; "
        "with 4, pink's tick is cheaper)."
    )


def _json_default(value: object) -> object:
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    raise TypeError(f"not JSON serialisable: {type(value).__name__}")


def main(argv: Sequence[str] | None = None) -> int:
    """Run the comparison, write ``peers.md`` and ``peers.json``."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="a fifth of the ticks")
    parser.add_argument("--out", type=Path, default=Path("benchmark-results"))
    parser.add_argument("--repeats", type=int)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument(
        "--robots",
        nargs="+",
        choices=sorted(SCENARIOS),
        default=list(DEFAULT_ROBOTS),
        help="the scenarios to run (default: %(default)s)",
    )
    args = parser.parse_args(argv)
    try:
        result = bench(args.quick, args.repeats, args.seed, args.robots)
    except Exception as err:  # recorded in the report, not hidden
        result = {
            "status": "failed",
            "reason": f"{err!r}: {traceback.format_exc()[-500:]}",
            "targets": [],
            "failures": [{"section": "peers", "error": repr(err)}],
        }
    result["packages"] = environment()
    args.out.mkdir(parents=True, exist_ok=True)
    text = "\n".join(
        [
            "# qpslide beside pink and mink",
            "",
            "Packages: "
            + ", ".join(f"{k} {v}" for k, v in result["packages"].items() if v)
            + ".",
            "",
            *report(result),
        ]
    )
    (args.out / "peers.json").write_text(
        json.dumps(result, indent=2, default=_json_default)
    )
    (args.out / "peers.md").write_text(text + "\n")
    print(text)
    return 0 if result["status"] in ("ok", "skipped") else 1


if __name__ == "__main__":
    raise SystemExit(main())
