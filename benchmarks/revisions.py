r"""The control tick's cost at two git revisions, interleaved in one run.

Issue 22's restructure must not slow the tick by more than 5 %: this script
checks such a claim on this machine. For each revision it exports the
package's tree (``git archive``, no checkout of the working tree), then runs
the same timing worker alternately against each, robot by robot, ``--rounds``
times, each in a fresh process whose ``PYTHONPATH`` is that revision's tree. The
worker is
:func:`worker` below: every robot of ``--robots`` (the factories of
:mod:`qpslide.robots`), the 10-obstacle scene of
:mod:`benchmarks.robot_ticks` (the wall, the near spheres, 5 around), the
configurations of one closed loop of the diagonal push, each ``step()`` timed
by the thread's CPU clock. Only API that both revisions have is used
(``SlidingController(robot, scene)`` with its defaults, or with
``task_tolerance=0`` under ``--exact`` where a revision has that setting,
and ``step(q, v, dt)``).

The answer is the median over rounds of the ratio ``after / before`` of the
round's median tick, per robot, with the rounds' range: the machine is small
and shared, so read the ratio, not the microseconds.

Usage::

    python3 benchmarks/revisions.py BEFORE AFTER [--robots jaco3 ur5 panda]
        [--rounds 6] [--ticks 200] [--exact]

``AFTER`` may be ``WORKTREE`` for the files as they are now.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tarfile
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent


def worker(names: list[str], ticks: int, exact: bool = False) -> dict[str, float]:
    """Median CPU time of ``step()`` [us] per robot, in this process.

    ``exact``: build the controllers with ``task_tolerance=0`` where the
    revision has that setting (the same answers as a revision without it: a
    restructure's cost is then compared on the same work).
    """
    sys.path.insert(0, str(HERE))
    import numpy as np
    import robot_ticks  # the scene builders of this tree, the package of PYTHONPATH

    import qpslide
    from qpslide import robots

    out = {}
    for name in names:
        robot = getattr(robots, name)()
        by_count, _ = robot_ticks.scenes(robot, seed=7)
        v = robot_ticks.push(robot)
        options = {}
        if exact and "task_tolerance" in _flat_names(qpslide):
            options["task_tolerance"] = 0.0
        qs, _ = robot_ticks.closed_loop(
            qpslide.SlidingController(robot, by_count[10], **options), v, ticks
        )
        ctrl = qpslide.SlidingController(robot, by_count[10], **options)
        times = []
        for q in qs:
            start = time.thread_time()
            ctrl.step(q, v, robot_ticks.DT)
            times.append(time.thread_time() - start)
        out[name] = float(np.median(times)) * 1e6
    return out


def _flat_names(package: object) -> set[str]:
    """The controller's keyword names at this revision (flat or grouped)."""
    import inspect

    names = set(inspect.signature(package.SlidingController).parameters)
    try:
        from qpslide.controller.settings import FLAT
    except ImportError:
        return names
    return names | set(FLAT)


def _tree(revision: str, into: Path) -> Path:
    """The package's files at ``revision`` under ``into`` (its ``qpslide/``)."""
    if revision == "WORKTREE":
        return ROOT
    target = into / revision
    target.mkdir(parents=True)
    archive = into / f"{revision}.tar"
    subprocess.run(
        ["git", "-C", str(ROOT), "archive", "-o", str(archive), revision, "qpslide"],
        check=True,
    )
    with tarfile.open(archive) as tar:
        tar.extractall(target, filter="data")
    return target


def _run(tree: Path, names: list[str], ticks: int, exact: bool) -> dict[str, float]:
    code = (
        f"import json, sys; sys.path.insert(0, {str(HERE)!r}); import revisions; "
        f"print(json.dumps(revisions.worker({names!r}, {ticks}, {exact!r})))"
    )
    env = dict(os.environ, PYTHONPATH=str(tree))
    done = subprocess.run(
        [sys.executable, "-c", code],
        env=env,
        cwd=tree,
        capture_output=True,
        text=True,
    )
    if done.returncode:
        raise SystemExit(f"the worker failed on {tree}:\n{done.stderr[-2000:]}")
    return json.loads(done.stdout.strip().splitlines()[-1])


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("before")
    parser.add_argument("after")
    parser.add_argument("--robots", nargs="+", default=["jaco3", "ur5", "panda"])
    parser.add_argument("--rounds", type=int, default=6)
    parser.add_argument("--ticks", type=int, default=200)
    parser.add_argument(
        "--exact",
        action="store_true",
        help="task_tolerance=0 where a revision has it (the same work on both)",
    )
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        trees = {
            label: _tree(rev, Path(tmp))
            for label, rev in (("before", args.before), ("after", args.after))
        }
        rounds: list[dict[str, dict[str, float]]] = []
        for k in range(args.rounds):
            order = ("before", "after") if k % 2 == 0 else ("after", "before")
            one: dict[str, dict[str, float]] = {"before": {}, "after": {}}
            for name in args.robots:  # robot by robot, the two trees back to back
                for label in order:
                    times = _run(trees[label], [name], args.ticks, args.exact)
                    one[label].update(times)
            rounds.append(one)
    load = os.getloadavg()[0]
    print(
        f"{args.before} -> {args.after}, {args.rounds} rounds, load {load:.1f}"
        + (", task_tolerance=0" if args.exact else "")
    )
    print("| robot | before, us | after, us | after / before (range) |")
    print("|---|---|---|---|")
    for name in args.robots:
        before = [r["before"][name] for r in rounds]
        after = [r["after"][name] for r in rounds]
        ratios = [a / b for a, b in zip(after, before, strict=True)]
        print(
            f"| {name} | {statistics.median(before):.0f} | "
            f"{statistics.median(after):.0f} | {statistics.median(ratios):.3f} "
            f"({min(ratios):.3f}-{max(ratios):.3f}) |"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
