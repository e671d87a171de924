"""How long building each ready-made robot takes, stage by stage.

Run (from the repository root)::

    PYTHONPATH=. python benchmarks/robots.py [--repeats N]

For each robot, in a fresh process (so that no mesh or capsule is cached):
loading the URDF's collision meshes (Pinocchio/coal), fitting the capsules
(:func:`qpslide.capsule_fit.fit_link_capsule`), choosing the self-collision
pairs (:func:`qpslide.self_collision.self_collision_pairs`), the whole first
construction and a second one (capsules cached per process). Medians over
``--repeats`` processes, milliseconds.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROBOTS = ("jaco3", "jaco6", "ur5", "panda")


def measure(name: str) -> dict[str, float]:
    """One robot's stage times [ms], in this (fresh) process."""
    from qpslide import capsule_fit, robots, self_collision

    factory = getattr(robots, name)
    relative = {
        "jaco3": robots._KINOVA,
        "jaco6": robots._KINOVA,
        "ur5": robots._UR5,
        "panda": robots._PANDA,
    }[name]
    urdf, share = robots.example_robot_data(relative)
    t = time.perf_counter()
    _, geoms = capsule_fit.collision_geometry(urdf, [share])
    load = time.perf_counter() - t
    t = time.perf_counter()
    for g in geoms.values():
        capsule_fit.fit_link_capsule(g)
    fit = time.perf_counter() - t
    capsule_fit._cached_link_capsules.cache_clear()
    t = time.perf_counter()
    robot = factory()
    first = time.perf_counter() - t
    t = time.perf_counter()
    factory()
    again = time.perf_counter() - t
    t = time.perf_counter()
    self_collision.self_collision_pairs(robot.model, robot.capsules, robot.home)
    sweep = time.perf_counter() - t
    ms = 1e3
    return {
        "mesh load": load * ms,
        "fit": fit * ms,
        "pair sweep (no SRDF)": sweep * ms,
        "first construction": first * ms,
        "second construction": again * ms,
    }


def main() -> int:
    """Run each robot in fresh processes and print the medians."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--one", choices=ROBOTS, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.one:
        print(json.dumps(measure(args.one)))
        return 0
    root = Path(__file__).resolve().parents[1]
    rows = {}
    for name in ROBOTS:
        runs = [
            json.loads(
                subprocess.run(
                    [sys.executable, __file__, "--one", name],
                    check=True,
                    capture_output=True,
                    text=True,
                    cwd=root,
                ).stdout
            )
            for _ in range(args.repeats)
        ]
        rows[name] = {k: statistics.median(r[k] for r in runs) for k in runs[0]}
    keys = list(next(iter(rows.values())))
    print("| robot | " + " | ".join(f"{k} [ms]" for k in keys) + " |")
    print("|---" * (len(keys) + 1) + "|")
    for name, row in rows.items():
        print(f"| {name} | " + " | ".join(f"{row[k]:.0f}" for k in keys) + " |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
