r"""The tick beside a point cloud, and a depth frame turned into a PointCloud.

From the repository root::

    PYTHONPATH=. python benchmarks/clouds.py             # ~1 min on 2 cores
    PYTHONPATH=. python benchmarks/clouds.py --quick     # a few seconds

For each robot (jaco3, and jaco6 in joint space) the plain scene is
``robot_ticks.py``'s 10 primitives (a wall 3 cm in front of the arm, 3
spheres beside the links, 6 around the workspace). The cloud scenes add to it a
:class:`~qpslide.PointCloud` of 10k, 50k or 300k points (2 cm voxels, 1 point
per voxel needed), drawn uniformly, half on a 2.4 m x 2.4 m floor at the base
(z = 0, none within 0.3 m of the base's axis: the robot's stand) and half on
the top and sides of a table (:func:`table`) whose top is 4 cm under the hand's
lowest capsule over it at home, so that the cloud's rows are in the problem
(the JSON gives the cloud's records per tick: jaco3's hand stays over the table,
jaco6's leaves its detection band after a few dozen ticks). The configurations
are those of ``robot_ticks.py``'s closed loop (a diagonal push into the wall)
on the plain scene with the table as a box (so that they keep clear of it, as those of a
controller that sees the cloud); every scene is timed on the same ones, in the
loop's order, the scenes interleaved tick by tick, CPU time of the thread per
``step()``. Each figure is a ratio to the plain tick measured in the same run:
the median of the per-repeat ratios of medians, and their range. One untimed
pass first (the controllers' first ticks build their caches).

The depth frame: a 640 x 480 :class:`~qpslide.sensing.DepthCamera` 1.2 m
behind and 0.8 m above the hand looking at it, capturing the plain scene, the
table and the robot, and again with a backdrop filling every other pixel;
timed: ``PointCloud.from_depth`` with the robot cut out (``robot`` and ``q``)
and without, beside the camera's own ``capture`` (the simulator, not a cost of
a real system). Target: under 33 ms (a 30 Hz camera).

Writes ``DIR/clouds.json`` (default ``benchmark-results/``) and prints the
table.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import robot_ticks  # beside this script

import qpslide
from qpslide import PointCloud, robots
from qpslide.sensing import DepthCamera

#: jaco3 (end-effector space) and jaco6 in joint space: robot_ticks.py's Panda
#: and UR5 scenes start in recovery (their wrists reach past the hand's point,
#: into its wall), which would time the recovery, not the cloud.
ROBOTS = ("jaco3", "jaco6")
SIZES = (10_000, 50_000, 300_000)
RESOLUTION = 0.02
#: [m] No floor point nearer than this to the base's axis (the robot's stand).
BASE_CLEARANCE = 0.3
TABLE_GAP = 0.04  # [m] from the lowest capsule over it to the table top
TABLE_SIZE = (0.32, 0.6)  # [m] along the hand's outward direction, and across
TABLE_SHIFT = 0.04  # [m] its center beyond the hand's point, outward
TARGET_TICK = 3.0  # the 50k-point tick over the plain tick, at most
TARGET_FRAME_MS = 1000.0 / 30.0


def table_top(robot: qpslide.Robot) -> tuple[np.ndarray, float]:
    """The hand's point at home and the table top's height [m].

    :data:`TABLE_GAP` under the lowest capsule surface over the table's
    footprint (:func:`table`) at home.
    """
    state = robot.kinematics(robot.home)
    hand = np.asarray(state.ee_position, dtype=float)
    _, out, side = robot_ticks.hand_frame(robot)
    center = hand + TABLE_SHIFT * out
    lowest = math.inf
    for c in state.capsules_world:
        for s in np.linspace(0.0, 1.0, 21):
            x = c.p0 + s * (c.p1 - c.p0)
            a, b = (x - center) @ out, (x - center) @ side
            if (
                abs(a) < TABLE_SIZE[0] / 2 + c.radius
                and abs(b) < TABLE_SIZE[1] / 2 + c.radius
            ):
                lowest = min(lowest, float(x[2]) - c.radius)
    return hand, lowest - TABLE_GAP


def table(robot: qpslide.Robot) -> qpslide.Box:
    """The table: under the hand, from 12 cm behind its point to 20 cm ahead
    (toward the wall), 60 cm wide along it, from the floor to its top."""
    hand, top = table_top(robot)
    _, out, side = robot_ticks.hand_frame(robot)
    center = hand + TABLE_SHIFT * out
    return qpslide.Box(
        center=(center[0], center[1], top / 2),
        size=(*TABLE_SIZE, top),
        rotation=np.column_stack([out, side, [0.0, 0.0, 1.0]]),
        name="table",
    )


def cloud_points(robot: qpslide.Robot, count: int, seed: int) -> np.ndarray:
    """``count`` points: half on the floor, half on the table (module doc).

    The table's points are on its top and four sides (not the bottom),
    uniform over their area.
    """
    rng = np.random.default_rng(seed)
    floor = count // 2
    xy = rng.uniform(-1.2, 1.2, (4 * floor, 2))
    xy = xy[np.hypot(xy[:, 0], xy[:, 1]) > BASE_CLEARANCE][:floor]
    box = table(robot)
    half = 0.5 * np.asarray(box.size)
    faces = [(2, 1.0), (0, 1.0), (0, -1.0), (1, 1.0), (1, -1.0)]  # (axis, side)
    areas = np.array([np.prod(np.delete(2 * half, axis)) for axis, _ in faces])
    per = rng.multinomial(count - floor, areas / areas.sum())
    local = []
    for (axis, sign), n in zip(faces, per, strict=True):
        face = rng.uniform(-half, half, (n, 3))
        face[:, axis] = sign * half[axis]
        local.append(face)
    on_table = np.vstack(local) @ np.asarray(box.rotation).T + box.center
    return np.vstack([np.column_stack((xy, np.zeros(floor))), on_table])


def bench_ticks(
    name: str, sizes: tuple[int, ...], ticks: int, repeats: int, seed: int
) -> dict[str, Any]:
    """The plain tick and the cloud ticks of one robot, interleaved."""
    robot = getattr(robots, name)()
    plain_scene = robot_ticks.scenes(robot, seed)[0][10]
    v = robot_ticks.push(robot)
    # the loop knows the table (as a box): its configurations keep clear of
    # the cloud, as a controller that sees the cloud would
    qs, stopped = robot_ticks.closed_loop(
        qpslide.SlidingController(robot, qpslide.Scene([*plain_scene, table(robot)])),
        v,
        ticks,
    )
    scenes = {"plain": plain_scene}
    voxels = {}
    for size in sizes:
        cloud = PointCloud(cloud_points(robot, size, seed), RESOLUTION, name="cloud")
        scenes[f"{size} points"] = qpslide.Scene([*plain_scene, cloud])
        voxels[f"{size} points"] = len(cloud)
    ctrls = {key: qpslide.SlidingController(robot, s) for key, s in scenes.items()}
    times: dict[str, list[list[float]]] = {key: [] for key in scenes}
    records: dict[str, list[int]] = {key: [] for key in scenes}
    statuses: dict[str, list[str]] = {key: [] for key in scenes}
    clock = time.thread_time
    for q in qs:  # untimed: every controller's caches built
        for ctrl in ctrls.values():
            ctrl.step(q, v, robot_ticks.DT)
    for repeat in range(repeats):
        mine: dict[str, list[float]] = {key: [] for key in scenes}
        for q in qs:
            for key, ctrl in ctrls.items():
                c0 = clock()
                step = ctrl.step(q, v, robot_ticks.DT)
                mine[key].append((clock() - c0) * 1e6)
                if repeat == 0:
                    records[key].append(
                        sum(p.other == "cloud" for p in step.proximities)
                    )
                    statuses[key].append(step.status)
        for key in scenes:
            times[key].append(mine[key])
    plain = [float(np.median(t)) for t in times["plain"]]
    out: dict[str, Any] = {
        "ticks": len(qs),
        "loop_stopped": stopped,
        "plain_us": float(np.median(np.concatenate(times["plain"]))),
    }
    for key in scenes:
        if key == "plain":
            continue
        ratios = [
            float(np.median(t)) / p for t, p in zip(times[key], plain, strict=True)
        ]
        out[key] = {
            "median_us": float(np.median(np.concatenate(times[key]))),
            "over_plain": float(np.median(ratios)),
            "over_plain_range": [min(ratios), max(ratios)],
            "voxels": voxels[key],
            "cloud_records_per_tick_mean": float(np.mean(records[key])),
            "ticks_not_ok": sum(s != "ok" for s in statuses[key]),
        }
    return out


def bench_frame(repeats: int, seed: int, backdrop: bool = False) -> dict[str, Any]:
    """One 640 x 480 frame of jaco3 and its scene -> PointCloud, timed.

    With ``backdrop``, a wall 0.8 m beyond the hand fills every other pixel
    (the worst case: 307,200 points).
    """
    robot = robots.jaco3()
    items = [*robot_ticks.scenes(robot, seed)[0][10], table(robot)]
    hand = np.asarray(robot.kinematics(robot.home).ee_position, dtype=float)
    _, out, side = robot_ticks.hand_frame(robot)
    if backdrop:
        items.append(
            qpslide.Box(
                center=hand + 0.8 * out,
                size=(0.1, 10.0, 10.0),
                rotation=np.column_stack([out, side, [0.0, 0.0, 1.0]]),
                name="backdrop",
            )
        )
    scene = qpslide.Scene(items)
    camera = DepthCamera(
        position=hand - 1.2 * out + np.array([0.0, 0.0, 0.8]), look_at=hand
    )
    q = robot.home
    capture, with_robot, without = [], [], []
    perf = time.perf_counter
    for _ in range(repeats):
        t0 = perf()
        depth = camera.capture(scene, robot, q)
        t1 = perf()
        cloud = PointCloud.from_depth(depth, camera, robot, q)
        t2 = perf()
        PointCloud.from_depth(depth, camera)
        t3 = perf()
        capture.append((t1 - t0) * 1e3)
        with_robot.append((t2 - t1) * 1e3)
        without.append((t3 - t2) * 1e3)
    return {
        "pixels_hit": int(np.isfinite(depth).sum()),
        "points": len(cloud.points),
        "voxels": len(cloud),
        "capture_ms": float(np.median(capture)),
        "from_depth_with_robot_ms": float(np.median(with_robot)),
        "from_depth_ms": float(np.median(without)),
        "from_depth_with_robot_max_ms": float(np.max(with_robot)),
    }


def report(results: dict[str, Any]) -> list[str]:
    """The markdown table of a run."""
    sizes = results["sizes"]
    lines = [
        "| robot | plain tick (10 primitives) | "
        + " | ".join(f"+ {s // 1000}k points" for s in sizes)
        + " |",
        "|---|---|" + "---|" * len(sizes),
    ]
    for name, block in results["ticks"].items():
        cells = [
            f"{block[f'{s} points']['over_plain']:.2f}x "
            f"({block[f'{s} points']['over_plain_range'][0]:.2f}-"
            f"{block[f'{s} points']['over_plain_range'][1]:.2f}), "
            f"{block[f'{s} points']['voxels']} voxels"
            for s in sizes
        ]
        lines.append(
            f"| {name} | {block['plain_us']:.0f} us | " + " | ".join(cells) + " |"
        )
    plain = results["ticks"].get("jaco3", {}).get("plain_us", math.nan)
    lines.append("")
    for key, what in (("frame", "the scene"), ("full_frame", "every pixel hit")):
        frame = results[key]
        lines.append(
            f"640x480 frame ({what}: {frame['pixels_hit']} pixels, "
            f"{frame['voxels']} voxels) -> PointCloud, the robot cut out: "
            f"{frame['from_depth_with_robot_ms']:.1f} ms (max "
            f"{frame['from_depth_with_robot_max_ms']:.1f}), "
            f"{frame['from_depth_with_robot_ms'] * 1e3 / plain:.0f}x jaco3's plain "
            f"tick; without the cut {frame['from_depth_ms']:.1f} ms; the camera's "
            f"capture (simulator) {frame['capture_ms']:.1f} ms."
        )
    return lines


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="few ticks and repeats")
    parser.add_argument("--ticks", type=int, default=None)
    parser.add_argument("--repeats", type=int, default=None)
    parser.add_argument("--sizes", type=int, nargs="+", default=list(SIZES))
    parser.add_argument("--robots", nargs="+", default=list(ROBOTS))
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, default=Path("benchmark-results"))
    args = parser.parse_args(argv)
    ticks = args.ticks or (20 if args.quick else 150)
    repeats = args.repeats or (2 if args.quick else 5)
    sizes = tuple(args.sizes)
    results: dict[str, Any] = {
        "sizes": list(sizes),
        "resolution_m": RESOLUTION,
        "ticks": {
            name: bench_ticks(name, sizes, ticks, repeats, args.seed)
            for name in args.robots
        },
        "frame": bench_frame(3 * repeats, args.seed),
        "full_frame": bench_frame(3 * repeats, args.seed, backdrop=True),
    }
    at = f"{50_000} points"
    results["targets"] = {
        "tick_50k_over_plain_at_most_3": {
            name: block[at]["over_plain"] <= TARGET_TICK
            for name, block in results["ticks"].items()
            if at in block
        },
        "frame_under_33_ms": results["frame"]["from_depth_with_robot_ms"]
        < TARGET_FRAME_MS,
        "full_frame_under_33_ms": results["full_frame"]["from_depth_with_robot_ms"]
        < TARGET_FRAME_MS,
    }
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "clouds.json").write_text(json.dumps(results, indent=2))
    print("\n".join(report(results)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
