r"""The control tick of each robot: jaco3, jaco6, ur5 and panda, 0 / 10 / 100 obstacles.

Used by ``run.py`` (report section 2c). For each robot the obstacle field is
built from the robot itself, deterministically (``seed``):

* **the wall**: a box 5 cm thick, 1.2 m x 1.2 m, facing the hand
  :data:`WALL_GAP` in front of the arm's front-most capsule at home (inside
  the detection distance: the wall shapes the answer from the first tick);
* **near links**: :data:`NEAR` spheres of radius 3 cm, each beside a moving
  link's capsule at home, their clearance to every capsule between
  ``safety_distance`` and the detection distance (so proximity reports them
  and their rows are in the problem);
* **around the workspace**: the rest, spheres and boxes (half each) with
  their centres :data:`AROUND` beyond the workspace radius :math:`R` (the
  farthest any capsule surface gets from the base over random configurations
  within the limits), never within reach.

Scenes are nested: the 10-obstacle scene is the wall, the near spheres and 5
around; the 100-obstacle scene adds 90 more around. The configurations are
those of one closed loop on the 10-obstacle scene, a diagonal push (half
toward the wall, half along it, 0.1 m/s) from home; every scene is timed on
those same configurations, in the loop's order (the proximity step's bounds
carry over as in use), every robot and scene interleaved repeat by repeat.
Times are the CPU time of the calling thread (``time.thread_time``) per
``step()``, and its wall time (``time.perf_counter``) beside it.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

import qpslide
from qpslide import robots
from qpslide.geometry import Box, Sphere
from qpslide.scene import DETECTION_DISTANCE

ROBOTS = ("jaco3", "jaco6", "ur5", "panda")
COUNTS = (0, 10, 100)
DT = 0.01
SPEED = 0.1
#: Gap between the arm's front-most capsule at home and the wall [m].
WALL_GAP = 0.03
#: Spheres beside the links at home, and their radius [m].
NEAR = 3
NEAR_RADIUS = 0.03
#: Centres of the other obstacles, beyond the workspace radius [m].
AROUND = (0.3, 1.2)
#: Random configurations sampled for the workspace radius.
REACH_SAMPLES = 300


def hand_frame(robot: qpslide.Robot) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The hand's point at home [m], the horizontal unit vector from the base
    to it (``out``) and ``side = z x out``."""
    point = np.asarray(robot.kinematics(robot.home).ee_position, dtype=float)
    out = np.array([point[0], point[1], 0.0])
    out /= np.linalg.norm(out)
    return point, out, np.cross([0.0, 0.0, 1.0], out)


def wall(robot: qpslide.Robot, gap: float = WALL_GAP) -> Box:
    """A wall facing the hand, ``gap`` [m] in front of the arm at home.

    In front of the front-most capsule surface along ``out`` (not of the
    hand's point: the UR5's wrist capsules reach 6 cm beyond its point, and a
    wall 3 cm in front of the point had the arm start inside it, so its tick
    measured an arm held in a wall).
    """
    point, out, side = hand_frame(robot)
    segments = _segments(robot, robot.home)
    radii = np.array([c.radius for c in robot.capsules])
    front = float(((segments @ out).max(axis=1) + radii).max())
    thickness = 0.05
    return Box(
        center=point + out * (front - float(point @ out) + gap + thickness / 2),
        size=(thickness, 1.2, 1.2),
        rotation=np.column_stack([out, side, [0.0, 0.0, 1.0]]),
        name="wall",
    )


def _segments(robot: qpslide.Robot, q: np.ndarray) -> np.ndarray:
    return np.array(robot.kinematics(q).segments, dtype=float).reshape(-1, 2, 3)


def _angles_within_limits(robot: qpslide.Robot, rng: np.random.Generator) -> np.ndarray:
    lower = np.where(np.isfinite(robot.lower), robot.lower, -math.pi)
    upper = np.where(np.isfinite(robot.upper), robot.upper, math.pi)
    return rng.uniform(lower, upper)


def workspace_radius(robot: qpslide.Robot, rng: np.random.Generator) -> float:
    """The farthest a capsule surface gets from the base origin [m], sampled."""
    radii = np.array([c.radius for c in robot.capsules])
    far = 0.0
    for _ in range(REACH_SAMPLES):
        q = robot.configuration(_angles_within_limits(robot, rng))
        ends = np.linalg.norm(_segments(robot, q), axis=2).max(axis=1)
        far = max(far, float((ends + radii).max()))
    return far


def _segment_distances(x: np.ndarray, segments: np.ndarray) -> np.ndarray:
    """Distance [m] of point ``x`` to each segment, shape (K,)."""
    p0, p1 = segments[:, 0], segments[:, 1]
    d = p1 - p0
    length2 = np.maximum((d * d).sum(axis=1), 1e-18)
    t = np.clip(((x - p0) * d).sum(axis=1) / length2, 0.0, 1.0)
    return np.linalg.norm(x - (p0 + t[:, None] * d), axis=1)


def near_spheres(
    robot: qpslide.Robot,
    rng: np.random.Generator,
    count: int,
    safety: float,
    detection: float,
    barrier: Box,
) -> list[Sphere]:
    """``count`` spheres beside moving capsules at home, within detection.

    Each one's clearance to every capsule (surface to surface) lies in
    ``[safety + 5 mm, detection - 5 mm]``, it stays on the arm's side of the
    ``barrier`` (the wall) and above the floor.
    """
    home = _segments(robot, robot.home)
    radii = np.array([c.radius for c in robot.capsules])
    other = robot.configuration(_angles_within_limits(robot, rng))
    moving = np.flatnonzero(
        np.abs(_segments(robot, other) - home).reshape(len(home), -1).max(axis=1) > 1e-6
    )
    point, out, _ = hand_frame(robot)
    wall_face = float((barrier.center - point) @ out) - barrier.size[0] / 2
    low, high = safety + 0.005, detection - 0.005
    spheres: list[Sphere] = []
    for _ in range(10_000):
        if len(spheres) == count:
            break
        k = int(rng.choice(moving))
        p = home[k, 0] + rng.uniform(0.2, 0.8) * (home[k, 1] - home[k, 0])
        u = rng.standard_normal(3)
        u /= np.linalg.norm(u)
        centre = p + u * (radii[k] + NEAR_RADIUS + rng.uniform(low, high))
        clearance = _segment_distances(centre, home) - radii - NEAR_RADIUS
        beyond = float((centre - point) @ out) + NEAR_RADIUS > wall_face - safety
        if beyond or centre[2] < NEAR_RADIUS + 0.02:
            continue
        if low <= clearance.min() and clearance[k] <= high:
            spheres.append(
                Sphere(center=centre, radius=NEAR_RADIUS, name=f"near {len(spheres)}")
            )
    if len(spheres) < count:
        raise RuntimeError(f"{robot.name}: placed {len(spheres)} of {count} spheres")
    return spheres


def around(rng: np.random.Generator, count: int, radius: float) -> list[Box | Sphere]:
    """``count`` obstacles :data:`AROUND` beyond ``radius`` [m], half boxes."""
    out: list[Box | Sphere] = []
    for k in range(count):
        u = rng.standard_normal(3)
        u /= np.linalg.norm(u)
        size = rng.uniform(0.05, 0.2)
        centre = (radius + size + rng.uniform(*AROUND)) * u
        if k % 2:
            out.append(Sphere(center=centre, radius=size, name=f"around {k}"))
        else:
            side = 2 * size / math.sqrt(3)  # its circumscribed ball: radius size
            out.append(Box(center=centre, size=(side,) * 3, name=f"around {k}"))
    return out


def scenes(
    robot: qpslide.Robot, seed: int, safety: float = 0.01
) -> tuple[dict[int, qpslide.Scene], float]:
    """The robot's nested scenes with :data:`COUNTS` obstacles, and its ``R``."""
    rng = np.random.default_rng(seed)
    radius = workspace_radius(robot, rng)
    barrier = wall(robot)
    near = near_spheres(robot, rng, NEAR, safety, DETECTION_DISTANCE, barrier)
    field = [barrier, *near, *around(rng, max(COUNTS) - 1 - NEAR, radius)]
    return {k: qpslide.Scene(field[:k]) for k in COUNTS}, radius


def push(robot: qpslide.Robot) -> np.ndarray:
    """The diagonal push: half toward the wall, half along it [m/s]."""
    _, out, side = hand_frame(robot)
    return SPEED * (out + side) / math.sqrt(2.0)


def closed_loop(
    ctrl: qpslide.SlidingController, v: np.ndarray, ticks: int
) -> tuple[list[np.ndarray], str]:
    """The configurations of ``ticks`` ticks from home, each before its step.

    Returns:
        The configurations at which a tick was computed, and ``""``, or, if a
        tick raised, those before it and the error (that configuration is
        left out: the timed ticks are the ones ``step()`` answers).
    """
    robot = ctrl.robot
    q, qs = robot.home, []
    for _ in range(ticks):
        try:
            step = ctrl.step(q, v, DT)
        except Exception as err:
            return qs, repr(err)
        qs.append(q)
        q = robot.integrate(q, step.qdot, DT)
    return qs, ""


def bench_robot_ticks(
    ticks: int,
    repeats: int,
    seed: int,
    add_failure: Callable[[str, str, int, str], None],
    stats: Callable[[Sequence[float]], dict[str, Any]],
    names: Sequence[str] = ROBOTS,
) -> dict[str, Any]:
    """Every robot's ``step()`` at 0, 10 and 100 obstacles, interleaved.

    Args:
        ticks: Ticks of each robot's closed loop (the configurations timed).
        repeats: Passes over every robot and scene.
        seed: The obstacle fields' seed.
        add_failure: ``run.py``'s ``Failures.add``.
        stats: ``run.py``'s median and spread of a sample [us].
        names: The robots (factories of :mod:`qpslide.robots`).

    Returns:
        Per robot: its workspace radius, per scene the CPU and wall times of
        ``step()``, rows, obstacle and self-pair proximity records per tick,
        the ticks on which a near sphere was within detection, and the
        ratios of its CPU median to jaco3's at the same count (range over the
        repeats).
    """
    setups: dict[str, dict[str, Any]] = {}
    out: dict[str, Any] = {"ticks": ticks, "repeats": repeats, "robots": {}}
    for name in names:
        try:
            robot = getattr(robots, name)()
            by_count, radius = scenes(robot, seed)
            v = push(robot)
            ctrls = {
                k: qpslide.SlidingController(robot, s) for k, s in by_count.items()
            }
        except Exception as err:  # recorded, the other robots still run
            add_failure("robot ticks", name, 1, repr(err)[:200])
            continue
        qs, stopped = closed_loop(
            qpslide.SlidingController(robot, by_count[10]), v, ticks
        )
        if stopped:
            add_failure(
                "robot ticks",
                f"{name}, closed loop",
                1,
                f"tick {len(qs)} of {ticks}: {stopped}"[:200],
            )
        if not qs:
            continue
        setups[name] = {"ctrls": ctrls, "qs": qs, "v": v}
        out["robots"][name] = {
            "nv": robot.nv,
            "workspace_radius_m": radius,
            "loop_ticks": len(qs),
            "loop_stopped": stopped,
        }
    cpu = {(n, k): [] for n in setups for k in COUNTS}
    wall_times = {(n, k): [] for n in setups for k in COUNTS}
    per_repeat: dict[tuple[str, int], list[float]] = {key: [] for key in cpu}
    counts: dict[tuple[str, int], dict[str, list[int]]] = {
        key: {"rows": [], "records": [], "self": [], "near": []} for key in cpu
    }
    errors = dict.fromkeys(cpu, 0)
    first = dict.fromkeys(cpu, "")
    thread_time, perf = time.thread_time, time.perf_counter
    for repeat in range(repeats):
        for name, setup in setups.items():
            for k, ctrl in setup["ctrls"].items():
                mine = []
                for q in setup["qs"]:
                    c0, w0 = thread_time(), perf()
                    try:
                        step = ctrl.step(q, setup["v"], DT)
                    except Exception as err:
                        errors[name, k] += 1
                        first[name, k] = first[name, k] or repr(err)
                        continue
                    w1, c1 = perf(), thread_time()
                    mine.append((c1 - c0) * 1e6)
                    wall_times[name, k].append((w1 - w0) * 1e6)
                    if repeat == 0:
                        tally = counts[name, k]
                        tally["rows"].append(step.problem.m)
                        tally["records"].append(
                            sum(p.kind != "self" for p in step.proximities)
                        )
                        tally["self"].append(
                            sum(p.kind == "self" for p in step.proximities)
                        )
                        tally["near"].append(
                            any(p.other.startswith("near") for p in step.proximities)
                        )
                cpu[name, k] += mine
                per_repeat[name, k].append(float(np.median(mine)) if mine else math.nan)
    for name in setups:
        block = out["robots"][name]
        for k in COUNTS:
            key = (name, k)
            if errors[key]:
                add_failure(
                    "robot ticks",
                    f"{name}, {k} obstacles",
                    errors[key],
                    first[key][:200],
                )
            ratios = [
                a / b
                for a, b in zip(
                    per_repeat[key], per_repeat.get(("jaco3", k), []), strict=False
                )
                if math.isfinite(a) and math.isfinite(b) and b > 0
            ]
            tally = counts[key]
            block[f"{k} obstacles"] = {
                "cpu": stats(cpu[key]),
                "wall": stats(wall_times[key]),
                "rows_per_tick_mean": _mean(tally["rows"]),
                "records_per_tick_mean": _mean(tally["records"]),
                "self_records_per_tick_mean": _mean(tally["self"]),
                "ticks_with_a_near_sphere": int(sum(tally["near"])),
                "over_jaco3": [min(ratios), max(ratios)] if ratios else None,
                "failures": errors[key],
            }
    out["clock_pair_us"] = _clock_cost(thread_time)
    return out


def _mean(values: Sequence[float]) -> float | None:
    return float(np.mean(values)) if len(values) else None


def _clock_cost(clock: Callable[[], float], n: int = 2000) -> float:
    """Median of an empty ``clock(); clock()`` pair [us]: the timer's own cost."""
    pairs = []
    for _ in range(n):
        a = clock()
        pairs.append(clock() - a)
    return float(np.median(pairs)) * 1e6


def report_lines(block: dict[str, Any]) -> list[str]:
    """Report section 2c: one row per robot, CPU median (p10-p90) per scene."""
    stopped = [
        f"{name}'s loop stopped after {b['loop_ticks']} ticks ({b['loop_stopped']})"
        for name, b in block.get("robots", {}).items()
        if b.get("loop_stopped")
    ]
    lines = [
        "## 2c. The tick of each robot",
        "",
        "Each robot in its own obstacle field (`benchmarks/robot_ticks.py`): a "
        f"wall {WALL_GAP * 100:.0f} cm in front of the arm, {NEAR} spheres "
        "beside the links within the detection distance, the rest around the "
        "workspace; the configurations of a "
        f"{block.get('ticks', 0)}-tick diagonal push into the wall on the "
        "10-obstacle scene, default controller (paper activation, joint and "
        "speed limits, self pairs; jaco3's elbow and shoulder rows). CPU time of "
        "the thread per `step()`, median us (p10-p90); the timer's own pair "
        f"costs {block.get('clock_pair_us', math.nan):.1f} us. `/ jaco3`: the "
        "ratio of the medians at the same count, range over the repeats.",
        "",
        "| robot | nv | "
        + " | ".join(f"{k} obstacles" for k in COUNTS)
        + " | / jaco3 at 10 | / jaco3 at 100 | 100 / 10 | rows per tick (10, 100) |",
        "|---|---|" + "---|" * (len(COUNTS) + 4),
    ]
    for name, b in block.get("robots", {}).items():
        cells = []
        for k in COUNTS:
            s = b.get(f"{k} obstacles", {}).get("cpu")
            cells.append(
                "-"
                if not s or s["median_us"] is None
                else f"{s['median_us']:.0f} ({s['p10_us']:.0f}-{s['p90_us']:.0f})"
            )

        def over(k: int, b: dict[str, Any] = b) -> str:
            r = b.get(f"{k} obstacles", {}).get("over_jaco3")
            return "-" if not r else f"{r[0]:.2f}-{r[1]:.2f}"

        m10 = (b.get("10 obstacles", {}).get("cpu") or {}).get("median_us")
        m100 = (b.get("100 obstacles", {}).get("cpu") or {}).get("median_us")
        growth = f"{m100 / m10:.2f}" if m10 and m100 else "-"
        rows = ", ".join(
            _fmt(b.get(f"{k} obstacles", {}).get("rows_per_tick_mean"))
            for k in (10, 100)
        )
        lines.append(
            f"| {name} | {b['nv']} | "
            + " | ".join(cells)
            + f" | {over(10)} | {over(100)} | {growth} | {rows} |"
        )
    if stopped:
        lines += [
            "",
            "Closed loops cut short (their ticks up to there are timed): "
            + "; ".join(stopped)
            + ".",
        ]
    return lines


def _fmt(x: float | None) -> str:
    return "-" if x is None else f"{x:.1f}"
