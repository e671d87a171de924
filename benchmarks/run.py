"""qpslide benchmarks: solvers, the control tick stage by stage, the batch call.

Run (from the repository root)::

    PYTHONPATH=. python benchmarks/run.py [--quick] [--out DIR]

``--quick`` (for CI) uses few problems and ticks; ``--solvers-only`` runs
section 1a alone (the one-shot calls' targets). Writes ``DIR/report.md``,
``DIR/results.json`` and ``DIR/benchmark.png`` (default ``DIR`` =
``benchmark-results``). The JSON holds the CPU and package versions, every
median with its p10-p90 spread (microseconds), the largest deviation from the
exact answer, every failure (a failed call is counted, never dropped; a
section that cannot run is listed in ``failures`` and ``skipped``) and which
targets hold.

Sections:

1. Solvers: the exact enumeration kernel against every installed QP backend,
   native and through qpsolvers, and against the public calls ``slide()`` and
   ``solve()``, (a) on random cones with m = 1, 3, 6, 12, 30 rows, (a') on
   random rows with offsets b <= 0 (``slide(v, A, b)``) and (b) on the row
   sets recorded, tick by tick, from closed-loop runs of the jaco3 controller
   sliding on a wall, along an edge and into a corner. Kernels are given what
   they read, built before the timer; the public calls what a user passes.
   Every ratio is to the raw daqp call (``daqp.solve`` on arrays allocated
   once per call site, :data:`RAW_DAQP`). Beside them, the floor of a
   certified answer on Python floats: reading the rows, the kernel and the
   gate, each timed alone (:func:`floors`).
2. Control tick: jaco3 with 0, 10 and 100 obstacles (two near, the rest far),
   joint limits and both singularities, over the configurations of one
   closed-loop run; each stage of :meth:`SlidingController.step` (the same
   methods ``step`` calls) is timed separately within the same ticks, and the
   whole ``step`` in a separate pass. The ticks run in the loop's order, so the
   proximity step's temporal culling sees consecutive configurations, as in
   use; the p99 and the largest ``step`` time show the ticks that renew its
   bounds. Beside it, the yardstick of ``fused_tick.py``: the same joint
   velocities (checked on every tick) from one function with no checks and no
   records, the floor of a Python tick on Pinocchio and coal.
2b. Native floor: the tick's Pinocchio and coal calls alone, recorded from
   ``step()`` and replayed from Python in a loop (``native_floor.py``), beside
   ``step()``.
2c. The tick of each robot (jaco3, jaco6, ur5, panda) at 0, 10 and 100
   obstacles, each in an obstacle field built around it
   (``robot_ticks.py``): CPU time per ``step()``, and each robot's median
   over jaco3's at the same count.
3. Batch: ``qpslide.batch.slide_batch`` on 1e5 problems at m = 6.
4. With ``--peers``: qpslide beside pink and mink on the same arm, scenes and
   behaviour, tick by tick, judged by a library-independent judge
   (``peers.py``; needs the ``peers`` extra, else a marked skip).

Ratios are measured in one run, side by side, the routes (and the tick's
scenes) interleaved repeat by repeat so that a slow spell hits all of them:
this 2-core machine drifts by ~30 % between runs and for seconds within one.
"""

from __future__ import annotations

import argparse
import itertools
import json
import math
import os
import platform
import sys
import time
import traceback
from collections.abc import Callable, Sequence
from importlib import metadata
from pathlib import Path
from typing import Any

import numpy as np

import qpslide
from qpslide.geometry import Box, Sphere
from qpslide.halfspaces import plain_unit_rows
from qpslide.methods import enumeration, qp
from qpslide.robots import jaco3
from qpslide.sliding import FEAS_RTOL

sys.path.insert(0, str(Path(__file__).resolve().parent))
import native_floor  # beside this script
import peers
import robot_ticks
from fused_tick import FusedTick

SIZES = (1, 3, 6, 12, 30)
OBSTACLE_COUNTS = (0, 10, 100)
STAGES = ("check", "kinematics", "proximity", "rows", "solve", "output")
PACKAGES = (
    "numpy",
    "qpsolvers",
    "daqp",
    "osqp",
    "proxsuite",
    "quadprog",
    "pin",
    "coal",
    "example-robot-data",
    "matplotlib",
    "pin-pink",
    "mink",
    "mujoco",
)
DT = 0.01
SPEED = 0.1
#: Near obstacles of the tick and recorded-rows scenes (as in the controller
#: tests): the hand starts 4-8 cm from the wall and the table.
WALL = Box(center=(0, -0.9, 0.7), size=(2, 0.5, 2), name="wall")
TABLE = Box(center=(0, -0.6, 0.3), size=(2, 0.6, 0.5), name="table")
SIDE = Box(center=(0.45, -0.6, 0.7), size=(0.5, 0.6, 1.0), name="side")
#: Closed-loop runs whose row sets are recorded: (name, obstacles, direction).
RECORDED = (
    ("wall", (WALL,), (1.0, -1.0, 0.0)),
    ("edge", (WALL, TABLE), (1.0, -1.0, -1.0)),
    ("corner", (WALL, TABLE, SIDE), (1.0, -1.0, -1.0)),
)

Route = Callable[..., Any]


# --------------------------------------------------------------------------- #
# Statistics, failures
# --------------------------------------------------------------------------- #


def stats(times_us: Sequence[float] | np.ndarray) -> dict[str, float | int | None]:
    """Median and spread of a sample of times [us].

    Args:
        times_us: The sample.

    Returns:
        ``median_us``, ``p10_us``, ``p90_us``, ``p99_us``, ``max_us``,
        ``iqr_us`` and ``n`` (None when the sample is empty).
    """
    t = np.asarray(times_us, dtype=float)
    if t.size == 0:
        return {
            "median_us": None,
            "p10_us": None,
            "p90_us": None,
            "p99_us": None,
            "max_us": None,
            "iqr_us": None,
            "n": 0,
        }
    q10, q25, q50, q75, q90, q99 = np.percentile(t, [10, 25, 50, 75, 90, 99]).tolist()
    return {
        "median_us": q50,
        "p10_us": q10,
        "p90_us": q90,
        "p99_us": q99,
        "max_us": float(t.max()),
        "iqr_us": q75 - q25,
        "n": int(t.size),
    }


class Failures:
    """Every failure of the run, by section and route (reported, never dropped)."""

    def __init__(self) -> None:
        self.items: list[dict[str, Any]] = []

    def add(self, section: str, route: str, count: int, error: str) -> None:
        """Record ``count`` failures of ``route`` in ``section``."""
        self.items.append(
            {"section": section, "route": route, "count": count, "error": error}
        )


def time_calls(
    fn: Route, args_list: Sequence[tuple], repeats: int
) -> tuple[np.ndarray, list[Any]]:
    """Per-call times [us] of ``fn(*args)`` over all args, and the last answers.

    A call that raises is timed too and its exception is the answer.
    """
    times, answers = [], []
    clock = time.perf_counter
    for _ in range(repeats):
        answers = []
        for args in args_list:
            t = clock()
            try:
                out = fn(*args)
            except Exception as err:  # a failure is recorded, not dropped
                out = err
            times.append((clock() - t) * 1e6)
            answers.append(out)
    return np.array(times), answers


# --------------------------------------------------------------------------- #
# 1. Solvers
# --------------------------------------------------------------------------- #


#: The raw native daqp call (``routes()``'s marker): ``daqp.solve(H, f, A,
#: bupper, blower, sense)`` with its arrays allocated once per call site, the
#: floor a native QP call has from Python. qpslide's own daqp backend builds
#: ``H``, ``bupper`` per call and passes a tolerance (2.6x the raw call).
RAW_DAQP = "daqp.solve, arrays allocated once"
#: What each route of the solver tables is (the report's legend).
ROUTE_KINDS = {
    "enumeration": "kernel: `enumeration.project3` on prebuilt Python floats",
    "daqp (native)": "raw call: `daqp.solve(H, f, A, bupper, blower, sense)`, "
    "arrays allocated once per call site (the floor)",
    "daqp (qpslide backend)": "qpslide's daqp backend (`method='qp'` without "
    "its certificate), arrays built per call",
    "slide() lists": "public call: `qpslide.slide(v, A[, b])` from lists",
    "slide() arrays": "public call: `qpslide.slide(v, A[, b])` from float64 arrays",
    "solve()": "public call: `qpslide.solve(problem, v)` on a built `HalfSpaces`",
    "solve() read all": "`solve()` and its result's `velocity`, `v_user`, "
    "`active_labels`, `modified` read (the diagnostics are built when read)",
    "floor: read rows": "`plain_unit_rows` alone: the user's lists read into unit "
    "rows on Python floats, as `slide()` does",
    "floor: gate": "the gate alone: every row's slack at the answer, on Python floats",
    "solve() qp daqp": "public call: `qpslide.solve(problem, v, method='qp')`, "
    "daqp, certified",
}
#: Problems per chunk: the routes take turns chunk by chunk, so a slow spell
#: of the (shared) machine hits every route alike.
CHUNK = 25


def routes() -> dict[str, Route | str | None]:
    """The timed kernels: enumeration (None), the raw daqp call, every backend."""
    out: dict[str, Route | str | None] = {"enumeration": None}
    for name in qp.installed_solvers():
        if name in qp.NATIVE:
            out[f"{name} (native)"] = (
                RAW_DAQP if name == "daqp" else qp.get_backend(name)
            )
        out[f"{name} (qpsolvers)"] = qp.get_backend(f"qpsolvers:{name}")
    if "daqp" in qp.installed_solvers():
        out["daqp (qpslide backend)"] = qp.get_backend("daqp")
    return out


def random_problems(
    rng: np.random.Generator, m: int, count: int, offsets: bool = False
) -> list[tuple[qpslide.HalfSpaces, np.ndarray]]:
    r"""Random cones in R^3 (b = 0) and users' velocities, most violating rows.

    With ``offsets``, rows of the velocity damper's kind: :math:`b_i \le 0`,
    :math:`b_i / \|a_i\|` exponential of mean 0.3 (the user's speed is ~1.6),
    so that a row may be approached at a bounded rate (``slide(v, A, b)``).
    """
    out = []
    for _ in range(count):
        A = rng.standard_normal((m, 3))
        v = rng.standard_normal(3)
        b = -rng.exponential(0.3, m) * np.linalg.norm(A, axis=1) if offsets else None
        out.append((qpslide.HalfSpaces(A, b), v))
    return out


def _scale(problem: qpslide.HalfSpaces, v: np.ndarray) -> float:
    """The tolerance contract's s = max(|v_u|, max_i max(b_i / |a_i|, 0))."""
    b = problem.unit_offsets
    return max(float(np.sqrt(v @ v)), float(b.max(initial=0.0)))


def _same(answer: Any) -> Any:
    return answer


def _daqp_answer(answer: tuple) -> Any:
    """``x`` of ``daqp.solve``'s ``(x, fval, exitflag, info)``, if it solved."""
    x, _, flag, _ = answer
    return x if flag >= 1 else RuntimeError(f"daqp exit flag {flag}")


def _velocity(answer: Any) -> Any:
    return getattr(answer, "velocity", answer)


#: The floor routes (:func:`_calls`): slide()'s reading of the rows, its gate.
READ_ROWS = "floor: read rows"
GATE = "floor: gate"


class _ReadRows:
    """The answer of the rows ``plain_unit_rows`` read (the kernel, untimed).

    Its calls come in the problems' order, chunk by chunk, repeat by repeat.
    """

    def __init__(self, users: list[tuple[list[float], float]]) -> None:
        self.users, self.k = users, 0

    def __call__(self, rows: Any) -> Any:
        v, tol = self.users[self.k % len(self.users)]
        self.k += 1
        if rows is None:
            return RuntimeError("plain_unit_rows refused the rows")
        return enumeration.project3(rows[0], rows[1], v, tol, rows[3])


def _solve_read_all(p: qpslide.HalfSpaces, v: np.ndarray) -> Any:
    """``solve()`` and every diagnostic of its result read (built when read)."""
    result = qpslide.solve(p, v)
    _ = result.velocity, result.v_user, result.active_labels, result.modified
    return result


def _gate_floats(
    rows: list[list[float]], offsets: list[float], v: tuple[float, ...], tol: float
) -> tuple[float, ...]:
    """The gate of ``slide()`` on Python floats: every slack at ``v`` >= -tol."""
    x, y, z = v
    i = 0
    for ax, ay, az in rows:
        if not ax * x + ay * y + az * z - offsets[i] >= -tol:
            raise RuntimeError(f"row {i} violated")
        i += 1
    return v


def _calls(
    problems: Sequence[tuple[qpslide.HalfSpaces, np.ndarray]],
    table: dict[str, Route | str | None],
) -> dict[str, tuple[Route, list[tuple], Callable[[Any], Any]]]:
    """Each route's callable, its prebuilt arguments, and how to read its answer.

    Everything a route needs is built here, before any timer: the kernels get
    the unit rows (floats for the enumeration, arrays for the backends), the
    raw daqp call its six arrays, the public calls what a user would pass.
    """
    calls: dict[str, tuple[Route, list[tuple], Callable[[Any], Any]]] = {}
    for route, backend in table.items():
        if backend is None:
            calls[route] = (
                enumeration.project3,
                [
                    (
                        p.unit_normals.tolist(),
                        p.unit_offsets.tolist(),
                        v.tolist(),
                        FEAS_RTOL * _scale(p, v),
                        p.homogeneous,
                    )
                    for p, v in problems
                ],
                _same,
            )
        elif backend == RAW_DAQP:
            import daqp

            H, shared = np.eye(3), {}
            for p, _ in problems:  # bupper and sense: one pair per m
                shared.setdefault(
                    p.m, (np.full(p.m, 1e30), np.zeros(p.m, dtype=np.int32))
                )
            calls[route] = (
                daqp.solve,
                [
                    (
                        H,
                        -v,
                        np.array(p.unit_normals),
                        shared[p.m][0],
                        p.unit_offsets.copy(),
                        shared[p.m][1],
                    )
                    for p, v in problems
                ],
                _daqp_answer,
            )
        else:
            calls[route] = (
                backend,  # type: ignore[assignment]
                [
                    (np.array(p.unit_normals), p.unit_offsets.copy(), v.copy())
                    for p, v in problems
                ],
                _same,
            )

    def offsets(p: qpslide.HalfSpaces, lists: bool) -> Any:
        if p.homogeneous:
            return None  # slide(v, A)
        return p.offsets.tolist() if lists else np.array(p.offsets)

    calls["slide() lists"] = (
        qpslide.slide,
        [(v.tolist(), p.normals.tolist(), offsets(p, True)) for p, v in problems],
        _velocity,
    )
    calls["slide() arrays"] = (
        qpslide.slide,
        [(v.copy(), np.array(p.normals), offsets(p, False)) for p, v in problems],
        _velocity,
    )
    calls["solve()"] = (qpslide.solve, [(p, v.copy()) for p, v in problems], _velocity)
    calls["solve() read all"] = (
        _solve_read_all,
        [(p, v.copy()) for p, v in problems],
        _velocity,
    )
    # The floors of a certified answer on Python floats (what slide() cannot
    # do without): reading the user's rows into unit rows, and the gate (every
    # row's slack at the answer). slide() >= read rows + kernel + gate.
    calls[READ_ROWS] = (
        plain_unit_rows,
        [(p.normals.tolist(), offsets(p, True), 3) for p, _ in problems],
        _ReadRows([(v.tolist(), FEAS_RTOL * _scale(p, v)) for p, v in problems]),
    )
    calls[GATE] = (
        _gate_floats,
        [
            (
                p.unit_normals.tolist(),
                p.unit_offsets.tolist(),
                tuple(qpslide.solve(p, v).velocity.tolist()),
                FEAS_RTOL * _scale(p, v),
            )
            for p, v in problems
        ],
        _same,
    )
    if "daqp" in qp.installed_solvers():

        def solve_qp(p: qpslide.HalfSpaces, v: np.ndarray) -> Any:
            return qpslide.solve(p, v, method="qp", solver="daqp")

        calls["solve() qp daqp"] = (
            solve_qp,
            [(p, v.copy()) for p, v in problems],
            _velocity,
        )
    return calls


def compare_routes(
    section: str,
    problems: Sequence[tuple[qpslide.HalfSpaces, np.ndarray]],
    table: dict[str, Route | str | None],
    repeats: int,
    failures: Failures,
) -> dict[str, dict[str, Any]]:
    """Time every route on the same problems; deviation from the exact answer.

    The exact answer is ``qpslide.solve`` (enumeration, least violation when the
    rows are inconsistent). A route's failures are its exceptions and its
    answers that are not 3 finite numbers. Each route also gets its time
    relative to the raw daqp call: the ratio of the medians, and the range of
    that ratio over the repeats (``ratio_range``), the noise of the machine.
    """
    exact = [
        qpslide.solve(p, v, on_infeasible="least_violation").velocity
        for p, v in problems
    ]
    calls = _calls(problems, table)
    # Routes interleaved chunk by chunk: a slow spell of the machine then hits
    # every route, not one (the ratios hold).
    chunks = [slice(k, k + CHUNK) for k in range(0, max(len(problems), 1), CHUNK)]
    times: dict[str, list[list[np.ndarray]]] = {r: [] for r in calls}
    last: dict[str, list[Any]] = {r: [] for r in calls}
    for _ in range(repeats):
        for r in calls:
            times[r].append([])
            last[r] = []
        for chunk in chunks:
            for route, (fn, args, _) in calls.items():
                t, answers = time_calls(fn, args[chunk], 1)
                times[route][-1].append(t)
                last[route].extend(answers)
    per_repeat = {
        r: [np.concatenate(rep) if rep else np.array([]) for rep in times[r]]
        for r in calls
    }
    ref = per_repeat.get("daqp (native)")
    out = {}
    for route, (_, _, pick) in calls.items():
        t, answers = np.concatenate(per_repeat[route]), last[route]
        errors, bad, first = [], 0, ""
        for a, e in zip(answers, exact, strict=True):
            a = a if isinstance(a, Exception) else pick(a)  # (may be an error)
            x = None if isinstance(a, Exception) or a is None else np.asarray(a, float)
            if x is None or x.shape != (3,) or not np.isfinite(x).all():
                bad += 1
                first = first or (repr(a) if isinstance(a, Exception) else f"got {a!r}")
                continue
            errors.append(float(np.linalg.norm(x - e)))
        if bad:
            failures.add(section, route, bad, first[:200])
        ratios = (
            [
                float(np.median(mine) / np.median(theirs))
                for mine, theirs in zip(per_repeat[route], ref, strict=True)
                if mine.size and theirs.size
            ]
            if ref is not None
            else []
        )
        out[route] = {
            **stats(t),
            "max_error": max(errors) if errors else None,
            "failures": bad,
            "ratio_range": [min(ratios), max(ratios)] if ratios else None,
        }
    return out


def record_rows(
    robot: qpslide.Robot, ticks: int, failures: Failures
) -> dict[str, list[tuple[qpslide.HalfSpaces, np.ndarray]]]:
    """Every tick's rows and v_u of closed-loop runs (both activation modes)."""
    out = {}
    for name, obstacles, direction in RECORDED:
        for mode in ("paper", "damper"):
            key = f"{name}/{mode}"
            d = np.asarray(direction)
            v = SPEED * d / np.linalg.norm(d)
            ctrl = qpslide.SlidingController(
                robot,
                qpslide.Scene(obstacles),
                activation=mode,
                detection_distance=0.05,
                safety_distance=0.01,
            )
            try:
                _, steps = ctrl.rollout(robot.home, v, DT, ticks)
            except Exception as err:
                failures.add("recorded rows", key, 1, repr(err)[:200])
                continue
            out[key] = [(s.problem, s.v_user) for s in steps if s.problem.m > 0]
    return out


# --------------------------------------------------------------------------- #
# 2. Control tick
# --------------------------------------------------------------------------- #


def far_obstacles(rng: np.random.Generator, count: int) -> list[Box | Sphere]:
    """Obstacles 1.5 - 3 m from the base (beyond the JACO's reach), half boxes."""
    out: list[Box | Sphere] = []
    for k in range(count):
        u = rng.standard_normal(3)
        c = rng.uniform(1.5, 3.0) * u / np.linalg.norm(u) + (0.0, 0.0, 0.5)
        if k % 2:
            out.append(Sphere(center=c, radius=rng.uniform(0.05, 0.2)))
        else:
            out.append(Box(center=c, size=rng.uniform(0.1, 0.4, 3)))
    return out


def tick_scenes(seed: int) -> dict[int, qpslide.Scene]:
    """Scenes with 0, 10 and 100 obstacles: wall and table near, the rest far."""
    rng = np.random.default_rng(seed)
    far = far_obstacles(rng, max(OBSTACLE_COUNTS) - 2)
    return {
        k: qpslide.Scene([] if k == 0 else [WALL, TABLE, *far[: k - 2]])
        for k in OBSTACLE_COUNTS
    }


def timed_tick(
    ctrl: qpslide.SlidingController, q: np.ndarray, v: np.ndarray
) -> tuple[list[float], qpslide.ControllerStep]:
    """One tick through the stage methods ``step`` calls, each stage timed [us]."""
    clock = time.perf_counter
    t0 = clock()
    q, v_u, dt = ctrl._check(q, v, DT)
    t1 = clock()
    state, J_inv, det = ctrl._kinematics(q)
    t2 = clock()
    tick = ctrl._tick(q, state, J_inv, det, ctrl._proximities(state), dt)
    t3 = clock()
    rows, problem = ctrl.build(tick)
    t4 = clock()
    result = ctrl._solve(problem, v_u)
    t5 = clock()
    out = ctrl._output(tick, rows, problem, result, v_u)
    t6 = clock()
    marks = (t0, t1, t2, t3, t4, t5, t6)
    return [(b - a) * 1e6 for a, b in itertools.pairwise(marks)], out


def bench_ticks(
    robot: qpslide.Robot, ticks: int, repeats: int, seed: int, failures: Failures
) -> dict[str, Any]:
    """Stage and step times of the jaco3 tick with 0, 10 and 100 obstacles."""
    scenes = tick_scenes(seed)
    d = np.array((1.0, -1.0, -1.0))
    v = SPEED * d / np.linalg.norm(d)
    # the configurations: one closed-loop run into the wall/table edge
    qs, _ = qpslide.SlidingController(robot, scenes[10]).rollout(
        robot.home, v, DT, ticks
    )
    configurations = list(qs[:-1])
    out: dict[str, Any] = {"ticks": len(configurations), "repeats": repeats}
    ctrls = {k: qpslide.SlidingController(robot, scene) for k, scene in scenes.items()}
    samples: dict[int, list[list[float]]] = {k: [] for k in scenes}
    step_times: dict[int, list[float]] = {k: [] for k in scenes}
    rows_per_tick: dict[int, list[int]] = {k: [] for k in scenes}
    records_per_tick: dict[int, list[int]] = {k: [] for k in scenes}
    errors = dict.fromkeys(scenes, 0)
    first = dict.fromkeys(scenes, "")
    # The yardstick, checked first: the same q_dot as step() on every tick.
    v_floats = v.tolist()
    yardsticks = {k: FusedTick(ctrl) for k, ctrl in ctrls.items()}
    fused_times: dict[int, list[float]] = {k: [] for k in scenes}
    agreement: dict[int, dict[str, Any]] = {}
    for k, fused in yardsticks.items():
        reference = qpslide.SlidingController(robot, scenes[k])
        deviation, uncovered = 0.0, 0
        for q in configurations:
            mine = fused(q, v_floats)
            if mine is None:
                uncovered += 1
                continue
            deviation = max(
                deviation, float(np.abs(mine - reference.step(q, v, DT).qdot).max())
            )
        agreement[k] = {"max_qdot_deviation": deviation, "uncovered_ticks": uncovered}
        if deviation > 1e-12 or uncovered:
            failures.add(
                "tick",
                f"fused yardstick, {k} obstacles",
                1,
                f"q_dot deviates by {deviation:.3g} rad/s, "
                f"{uncovered} ticks not covered",
            )
    for _ in range(repeats):  # scenes interleaved: the machine's drift hits all
        for k, ctrl in ctrls.items():
            for q in configurations:  # stage by stage
                try:
                    parts, result = timed_tick(ctrl, q, v)
                except Exception as err:
                    errors[k] += 1
                    first[k] = first[k] or repr(err)
                    continue
                samples[k].append(parts)
                rows_per_tick[k].append(result.problem.m)
                records_per_tick[k].append(len(result.proximities))
            for q in configurations:  # the whole step, separately
                t = time.perf_counter()
                try:
                    ctrl.step(q, v, DT)
                except Exception as err:
                    errors[k] += 1
                    first[k] = first[k] or repr(err)
                    continue
                step_times[k].append((time.perf_counter() - t) * 1e6)
            fused = yardsticks[k]
            for q in configurations:  # the same work fused (fused_tick.py)
                t = time.perf_counter()
                fused(q, v_floats)
                fused_times[k].append((time.perf_counter() - t) * 1e6)
    for k in scenes:
        if errors[k]:
            failures.add("tick", f"{k} obstacles", errors[k], first[k][:200])
        table = np.array(samples[k]).reshape(-1, len(STAGES))
        out[f"{k} obstacles"] = {
            "obstacles": k,
            "stages": {s: stats(table[:, i]) for i, s in enumerate(STAGES)},
            "sum_of_stages": stats(table.sum(axis=1)),
            "step": stats(step_times[k]),
            "fused": {**stats(fused_times[k]), **agreement[k]},
            "rows_per_tick": np.bincount(rows_per_tick[k]).tolist()
            if rows_per_tick[k]
            else [],
            "records_per_tick_mean": float(np.mean(records_per_tick[k]))
            if records_per_tick[k]
            else None,
            "failures": errors[k],
        }
    return out


def bench_floor(
    robot: qpslide.Robot, ticks: int, repeats: int, seed: int
) -> dict[str, Any]:
    """``step()`` beside its native floor (``native_floor.py``), interleaved.

    The configurations of the tick section's closed loop; at 10 and 100
    obstacles, each tick's Pinocchio pass and coal calls are recorded from
    ``step()``, then replayed alone, tick by tick, with ``step()`` timed in
    the same repeats on its own controller.
    """
    scenes = tick_scenes(seed)
    d = np.array((1.0, -1.0, -1.0))
    v = SPEED * d / np.linalg.norm(d)
    qs, _ = qpslide.SlidingController(robot, scenes[10]).rollout(
        robot.home, v, DT, ticks
    )
    configurations = list(qs[:-1])
    out: dict[str, Any] = {"ticks": len(configurations)}
    for k in (10, 100):
        recorded = native_floor.record(
            robot, scenes[k].obstacles, configurations, v, DT
        )
        ctrl = qpslide.SlidingController(robot, scenes[k])
        floor: list[float] = []
        steps: list[float] = []
        calls = 0.0
        for _ in range(repeats):
            t, calls = native_floor.time_floor(robot, recorded, 1)
            floor += t
            for q in configurations:
                start = time.perf_counter()
                ctrl.step(q, v, DT)
                steps.append((time.perf_counter() - start) * 1e6)
        f, st = stats(floor), stats(steps)
        out[f"{k} obstacles"] = {
            "floor": f,
            "step": st,
            "coal_calls_per_tick": calls,
            "step_over_floor": st["median_us"] / f["median_us"]
            if f["median_us"]
            else None,
        }
    return out


# --------------------------------------------------------------------------- #
# 3. Batch
# --------------------------------------------------------------------------- #


def bench_batch(n: int, repeats: int, seed: int, failures: Failures) -> dict[str, Any]:
    """``slide_batch`` on n problems at m = 6 (rows per problem and shared)."""
    try:
        from qpslide.batch import slide_batch
    except Exception as err:  # missing or unfinished: a clearly marked skip
        failures.add("batch", "import", 1, repr(err)[:200])
        return {"status": "skipped", "reason": f"qpslide.batch unavailable: {err!r}"}
    rng = np.random.default_rng(seed)
    m = 6
    V = rng.standard_normal((n, 3))
    cases = {
        "rows per problem, b = 0": (rng.standard_normal((n, m, 3)), None),
        "rows per problem, b != 0": (
            rng.standard_normal((n, m, 3)),
            -np.abs(rng.standard_normal((n, m))),
        ),
        "shared rows, b = 0": (rng.standard_normal((m, 3)), None),
    }
    out: dict[str, Any] = {"status": "ok", "m": m, "n": n, "cases": {}}
    check = min(n, 300)
    for name, (A, b) in cases.items():
        times, answer, error = [], None, ""
        for _ in range(repeats):
            t = time.perf_counter()
            try:
                answer = slide_batch(V, A, b)
            except Exception as err:
                error = repr(err)
                break
            times.append(time.perf_counter() - t)
        if error:
            failures.add("batch", name, 1, error[:200])
            out["cases"][name] = {"status": "failed", "error": error[:500]}
            continue
        dev = 0.0
        for p in range(check):  # against the one-problem exact answer
            A_p = A if A.ndim == 2 else A[p]
            b_p = None if b is None else b[p]
            exact = qpslide.solve(qpslide.HalfSpaces(A_p, b_p), V[p]).velocity
            dev = max(dev, float(np.linalg.norm(answer[p] - exact)))
        best = float(np.median(times))
        out["cases"][name] = {
            "status": "ok",
            "median_s": best,
            "spread_s": [float(min(times)), float(max(times))],
            "problems_per_s": n / best,
            "us_per_problem": best / n * 1e6,
            "max_error_first": check,
            "max_error": dev,
        }
    return out


# --------------------------------------------------------------------------- #
# Targets, environment, report, plot
# --------------------------------------------------------------------------- #


def _median(d: dict[str, Any] | None, *keys: str) -> float | None:
    for k in keys:
        if d is None:
            return None
        d = d.get(k)
    return d.get("median_us") if isinstance(d, dict) else None


#: Issue 13's target 1 (public calls) and the kernel's own targets: m, the
#: largest ratio to the raw daqp call, and the word for it.
SOLVER_TARGETS = (
    (1, 1.0, "faster than"),
    (3, 1.0, "faster than"),
    (6, 1.5, "within 1.5x of"),
    (12, 2.0, "within 2x of"),
)
KERNEL_TARGETS = (
    (1, 1.0, "faster than"),
    (3, 1.0, "faster than"),
    (6, 1.0, "faster than"),
    (12, 2.0, "within 2x of"),
)


def _meets(ratio: float, bound: float) -> bool:
    return ratio < bound if bound == 1.0 else ratio <= bound


def _ratio_text(row: dict[str, Any], ref: float) -> str:
    """``"8.1 us, 1.30x (1.21-1.42 over the repeats)"``."""
    r = row["median_us"] / ref
    spread = row.get("ratio_range")
    rng = f" ({spread[0]:.2f}-{spread[1]:.2f} over the repeats)" if spread else ""
    return f"{row['median_us']:.1f} us, {r:.2f}x{rng}"


def _verdict(rows: dict[str, Any], route: str, bound: float) -> tuple[str, bool | None]:
    """``(measured value, holds)`` of ``route`` against the raw daqp call."""
    dq = _median(rows, "daqp (native)")
    row = rows.get(route)
    if dq is None or row is None or row["median_us"] is None:
        return "not measured", None
    ok = _meets(row["median_us"] / dq, bound)
    return f"{_ratio_text(row, dq)}; daqp raw {dq:.1f} us", ok


def floors(rows: dict[str, Any]) -> dict[str, float] | None:
    """What a certified answer on Python floats cannot cost less than, [us].

    ``read rows + kernel + gate``: reading the user's rows into unit rows
    (``plain_unit_rows``), the enumeration kernel on them, the gate (every
    row's slack at the answer), each timed alone; with the raw daqp call and
    the public calls beside them.
    """
    parts = [_median(rows, r) for r in (READ_ROWS, "enumeration", GATE)]
    dq = _median(rows, "daqp (native)")
    if dq is None or any(x is None for x in parts):
        return None
    floor = float(sum(parts))  # type: ignore[arg-type]
    return {
        "read_us": parts[0],
        "kernel_us": parts[1],
        "gate_us": parts[2],
        "floor_us": floor,
        "daqp_us": dq,
        "floor_over_daqp": floor / dq,
        **{
            f"{r}_over_floor": v / floor
            for r in ("slide() lists", "solve()")
            if (v := _median(rows, r)) is not None
        },
    }


def targets(results: dict[str, Any]) -> list[dict[str, Any]]:
    """Each target: its statement, the call it times, the measured value, verdict.

    ``call`` names what the figure is for: ``kernel`` (the enumeration on
    prebuilt floats), ``slide()`` and ``solve()`` (the public calls, checks,
    certificate of the answer and gate included), ``tick`` (``step()``) or
    ``batch``. Ratios are to the raw daqp call of the same run.
    """
    out: list[dict[str, Any]] = []

    def add(target: str, call: str, value: str, holds: bool | None) -> None:
        out.append({"target": target, "call": call, "value": value, "holds": holds})

    families = (
        ("random", "v, A", "b = 0"),
        ("random_offsets", "v, A, b", "b <= 0"),
    )
    for m, bound, word in KERNEL_TARGETS:  # the kernel: on the cones
        add(
            f"enumeration kernel {word} the raw daqp call at m = {m} (b = 0)",
            "kernel",
            *_verdict(
                results["solvers"]["random"].get(str(m), {}), "enumeration", bound
            ),
        )
    for family, args, kind in families:
        sizes = results["solvers"].get(family, {})
        for route, call, what in (
            ("slide() lists", "slide()", f"slide({args}) from lists"),
            ("slide() arrays", "slide()", f"slide({args}) from float64 arrays"),
            ("solve()", "solve()", f"solve() on a built HalfSpaces ({kind})"),
        ):
            for m, bound, word in SOLVER_TARGETS:
                add(
                    f"{what} {word} the raw daqp call at m = {m}",
                    call,
                    *_verdict(sizes.get(str(m), {}), route, bound),
                )
    tick = results["tick"]
    t10 = _median(tick.get("10 obstacles"), "step")
    t100 = _median(tick.get("100 obstacles"), "step")
    if t10 is None:
        add(
            "jaco3 tick, 10 obstacles + limits + singularities, median <= 50 us",
            "tick",
            "not measured",
            None,
        )
    else:
        fused = _median(tick.get("10 obstacles"), "fused")
        add(
            "jaco3 tick, 10 obstacles + limits + singularities, median <= 50 us",
            "tick",
            f"{t10:.1f} us (the same work fused, the yardstick: {_fmt(fused)} us)",
            t10 <= 50.0,
        )
    if t10 is None or t100 is None:
        add(
            "jaco3 tick, 100 obstacles <= 2x the 10-obstacle tick",
            "tick",
            "not measured",
            None,
        )
    else:
        add(
            "jaco3 tick, 100 obstacles <= 2x the 10-obstacle tick",
            "tick",
            f"{t100:.1f} us vs {t10:.1f} us (ratio {t100 / t10:.2f})",
            t100 <= 2.0 * t10,
        )
    batch = results["batch"]
    case = batch.get("cases", {}).get("rows per problem, b = 0", {})
    if batch.get("status") != "ok" or case.get("status") != "ok":
        add(
            "batch >= 1e6 problems/s at m = 6",
            "batch",
            f"skipped: {batch.get('reason', case.get('error', 'failed'))}",
            None,
        )
    else:
        rate = case["problems_per_s"]
        add(
            "batch >= 1e6 problems/s at m = 6 (rows per problem)",
            "batch",
            f"{rate:.3g} problems/s (n = {batch['n']})",
            rate >= 1e6,
        )
    return out


def cpu_name() -> str:
    """The CPU model (``/proc/cpuinfo``), else what ``platform`` knows."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def environment() -> dict[str, Any]:
    """CPU, Python, platform and the versions of the packages that matter."""
    versions = {}
    for name in PACKAGES:
        try:
            versions[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            versions[name] = None
    return {
        "cpu": cpu_name(),
        "cpu_count": os.cpu_count(),
        "python": platform.python_version(),
        "platform": platform.platform(),
        "packages": versions,
        "qpslide": qpslide.__version__,
        "date_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
    }


def _fmt(x: float | None, digits: int = 1) -> str:
    return "-" if x is None else f"{x:.{digits}f}"


def _route_table(rows: dict[str, dict[str, Any]]) -> list[str]:
    ref = rows.get("daqp (native)", {}).get("median_us")
    lines = [
        "| route | median us | p10-p90 | / daqp raw (range over repeats) "
        "| max error | failures |",
        "|---|---|---|---|---|---|",
    ]
    for route, r in rows.items():
        ratio = f"{r['median_us'] / ref:.2f}" if ref and r["median_us"] else "-"
        spread = r.get("ratio_range")
        if spread and ratio != "-":
            ratio += f" ({spread[0]:.2f}-{spread[1]:.2f})"
        err = "-" if r["max_error"] is None else f"{r['max_error']:.1e}"
        lines.append(
            f"| {route} | {_fmt(r['median_us'])} | {_fmt(r['p10_us'])}-"
            f"{_fmt(r['p90_us'])} | {ratio} | {err} | {r['failures']} |"
        )
    return lines


def _legend() -> list[str]:
    """What each route of the solver tables times."""
    return [
        "Routes: " + "; ".join(f"**{k}**: {v}" for k, v in ROUTE_KINDS.items()) + "; "
        "the other backends: qpslide's native backend or qpsolvers, on prebuilt "
        "arrays. Kernels get prebuilt unit rows; public calls get what a user "
        "passes and include every check, the certificate (`method='qp'`) and "
        "the gate.",
        "",
    ]


def _floor_lines(results: dict[str, Any]) -> list[str]:
    """The floor of a certified answer on Python floats, beside daqp and slide()."""
    lines = [
        "",
        "### The floor of a certified answer on Python floats",
        "",
        "`slide()` cannot cost less than reading the user's rows into unit rows, "
        "the kernel and the gate, each timed alone in this run (medians, us); "
        "where that sum exceeds the raw daqp call, the target cannot hold in "
        "Python with this kernel.",
        "",
        "| rows | m | read rows | kernel | gate | floor | daqp raw | floor / daqp "
        "| slide() lists / floor | solve() / floor |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for family, kind in (("random", "b = 0"), ("random_offsets", "b <= 0")):
        for m, f in results.get("floors", {}).get(family, {}).items():
            if f is None:
                lines.append(f"| {kind} | {m} | - | - | - | - | - | - | - | - |")
                continue
            lines.append(
                f"| {kind} | {m} | {f['read_us']:.1f} | {f['kernel_us']:.1f} | "
                f"{f['gate_us']:.1f} | {f['floor_us']:.1f} | {f['daqp_us']:.1f} | "
                f"{f['floor_over_daqp']:.2f} | "
                f"{f.get('slide() lists_over_floor', math.nan):.2f} | "
                f"{f.get('solve()_over_floor', math.nan):.2f} |"
            )
    return lines


def report(results: dict[str, Any]) -> str:
    """The Markdown report."""
    env = results["env"]
    cfg = results["config"]
    lines = [
        "# qpslide benchmarks",
        "",
        f"Command: `{cfg['command']}`",
        "",
        f"CPU {env['cpu']} ({env['cpu_count']} cores), Python {env['python']}, "
        f"{env['platform']}, {env['date_utc']}.",
        "Packages: "
        + ", ".join(f"{k} {v}" for k, v in env["packages"].items() if v)
        + ".",
        "",
        "Times are medians [us] with the p10-p90 spread; ratios are measured in "
        "this run, side by side. Failures are counted, never dropped.",
        "",
        "## Targets",
        *(
            [
                "",
                "**`--quick` run**: sizes are too small for these verdicts (the "
                "batch's fixed costs, for one, weigh on 1e4 problems); use a full "
                "run to judge the targets.",
            ]
            if cfg.get("quick")
            else []
        ),
        "",
    ]
    lines += [
        "Ratios are to the raw daqp call (`daqp.solve(H, f, A, bupper, blower, "
        "sense)`, arrays allocated once per call site) in this run; the range is "
        "that ratio's spread over the repeats (the machine may be shared).",
        "",
        "| target | call | measured | verdict |",
        "|---|---|---|---|",
    ]
    for t in results["targets"]:
        verdict = {True: "holds", False: "does not hold", None: "not measured"}[
            t["holds"]
        ]
        lines.append(f"| {t['target']} | {t['call']} | {t['value']} | **{verdict}** |")
    lines += _floor_lines(results)
    lines += ["", "## 1a. Solvers on random cones (b = 0)", "", *_legend()]
    for m, rows in results["solvers"]["random"].items():
        lines += [f"### m = {m}", "", *_route_table(rows), ""]
    lines += [
        "## 1a'. Solvers on random rows with offsets (b <= 0, a damper's rows)",
        "",
        "`slide(v, A, b)`: b_i / |a_i| exponential of mean 0.3, |v_u| ~ 1.6.",
        "",
    ]
    for m, rows in results["solvers"].get("random_offsets", {}).items():
        lines += [f"### m = {m}, b <= 0", "", *_route_table(rows), ""]
    lines += [
        "## 1b. Solvers on row sets recorded from closed-loop runs",
        "",
        "jaco3 sliding on a wall, along the wall/table edge and into a corner, "
        f"{cfg['recorded_ticks']} ticks each, paper and damper activation; every "
        "tick with at least one row.",
        "",
    ]
    for key, block in results["solvers"]["recorded"].items():
        hist = ", ".join(f"m={m}: {c}" for m, c in enumerate(block["m_hist"]) if c)
        lines += [
            f"### {key} ({block['problems']} problems; {hist})",
            "",
            *_route_table(block["routes"]),
            "",
        ]
    tick = results["tick"]
    lines += [
        "## 2. Control tick, stage by stage",
        "",
        f"jaco3, the configurations of a {tick.get('ticks', 0)}-tick closed loop "
        "into the wall/table edge, joint limits, elbow and shoulder singularities "
        "on; each stage timed within the same ticks, `step()` in a separate pass. "
        "Median us (p10-p90). The ticks run in the loop's order, as a controller "
        "sees them: the proximity step's bounds carry from tick to tick (a tick "
        "that renews them costs more: see p99 / max). The yardstick "
        "(`benchmarks/fused_tick.py`) does the tick's work in one Python function "
        "with none of the library's checks, records and result objects, and gives "
        "the same q_dot (largest deviation: "
        + ", ".join(
            f"{b['fused']['max_qdot_deviation']:.1g}"
            for b in (tick.get(f"{k} obstacles") for k in OBSTACLE_COUNTS)
            if b
        )
        + " rad/s): about the least a Python tick on Pinocchio and coal can cost.",
        "",
        "| stage | " + " | ".join(f"{k} obstacles" for k in OBSTACLE_COUNTS) + " |",
        "|---|" + "---|" * len(OBSTACLE_COUNTS),
    ]
    blocks = [tick.get(f"{k} obstacles") for k in OBSTACLE_COUNTS]

    def cell(s: dict[str, Any] | None) -> str:
        if not s or s["median_us"] is None:
            return "-"
        return f"{s['median_us']:.1f} ({s['p10_us']:.0f}-{s['p90_us']:.0f})"

    for stage in STAGES:
        lines.append(
            f"| {stage} | "
            + " | ".join(cell(b["stages"][stage] if b else None) for b in blocks)
            + " |"
        )
    lines.append(
        "| sum of stages | "
        + " | ".join(cell(b["sum_of_stages"] if b else None) for b in blocks)
        + " |"
    )
    lines.append(
        "| **step()** | "
        + " | ".join(cell(b["step"] if b else None) for b in blocks)
        + " |"
    )
    lines.append(
        "| step() p99 / max | "
        + " | ".join(
            f"{b['step']['p99_us']:.0f} / {b['step']['max_us']:.0f}"
            if b and b["step"]["median_us"] is not None
            else "-"
            for b in blocks
        )
        + " |"
    )
    lines.append(
        "| the same work fused, no checks nor records (yardstick) | "
        + " | ".join(cell(b["fused"]) if b else "-" for b in blocks)
        + " |"
    )
    lines.append(
        "| rows per tick (count by m) | "
        + " | ".join(str(b["rows_per_tick"]) if b else "-" for b in blocks)
        + " |"
    )
    floor = results.get("native_floor") or {}
    lines += [
        "",
        "## 2b. The tick's native floor",
        "",
        "The same configurations; each tick's Pinocchio pass "
        "(`computeJointJacobians`) and the coal distance calls `step()` made "
        "there, recorded, then replayed alone from Python in a loop "
        "(`benchmarks/native_floor.py`), interleaved with `step()`. Median us "
        "(p10-p90).",
        "",
        "| scene | native calls alone | coal calls per tick | step() | "
        "step() / floor |",
        "|---|---|---|---|---|",
    ]
    for k in (10, 100):
        b = floor.get(f"{k} obstacles")
        if not b:
            lines.append(f"| {k} obstacles | - | - | - | - |")
            continue
        ratio = b["step_over_floor"]
        lines.append(
            f"| {k} obstacles | {cell(b['floor'])} | "
            f"{b['coal_calls_per_tick']:.1f} | {cell(b['step'])} | "
            f"{'-' if ratio is None else f'{ratio:.1f}'} |"
        )
    lines += ["", *robot_ticks.report_lines(results.get("robot_ticks") or {})]
    lines += ["", "## 3. Batch (`qpslide.batch.slide_batch`)", ""]
    batch = results["batch"]
    if batch.get("status") != "ok":
        lines.append(f"**SKIPPED**: {batch.get('reason')}")
    else:
        lines += [
            f"n = {batch['n']} problems, m = {batch['m']}.",
            "",
            "| case | median s | problems/s | us/problem | max error (first n) |",
            "|---|---|---|---|---|",
        ]
        for name, c in batch["cases"].items():
            if c["status"] != "ok":
                lines.append(f"| {name} | FAILED: {c['error'][:120]} | | | |")
                continue
            lines.append(
                f"| {name} | {c['median_s']:.3f} | {c['problems_per_s']:.3g} | "
                f"{c['us_per_problem']:.2f} | {c['max_error']:.1e} "
                f"({c['max_error_first']}) |"
            )
    if results.get("peers", {}).get("status") != "not run (no --peers)":
        lines += [
            "",
            "## 4. Beside pink and mink (`benchmarks/peers.py`)",
            "",
            *peers.report(results["peers"]),
        ]
    lines += ["", "## Failures", ""]
    if not results["failures"]:
        lines.append("None.")
    for f in results["failures"]:
        lines.append(f"- {f['section']} / {f['route']}: {f['count']} ({f['error']})")
    if results.get("plot"):
        lines += ["", f"![benchmark]({results['plot']})"]
    return "\n".join(lines) + "\n"


def plot(results: dict[str, Any], path: Path) -> None:
    """Solver medians against m, and the tick's stages (one PNG).

    Drawn on its own ``Figure`` (no pyplot, no backend switch). A backend's
    routes share a hue: its kernel dark and solid, through qpsolvers dark and
    dashed, its ``solve()`` route light, dotted and with triangles; the
    legends sit below the axes, off the data.
    """
    from matplotlib import colormaps
    from matplotlib.figure import Figure

    fig = Figure(figsize=(12, 6.5))
    ax1, ax2 = fig.subplots(1, 2)
    sizes = results["solvers"]["random"]
    ms = [int(m) for m in sizes]
    names = list(next(iter(sizes.values()))) if sizes else []
    palette = colormaps["tab20"]
    hues: dict[str, int] = {}
    for route in names:
        y = [sizes[str(m)][route]["median_us"] for m in ms]
        if route == "enumeration":
            ax1.plot(ms, y, "-", marker="o", color="k", lw=2.5, label=route)
            continue
        backend = route.removeprefix("solve() ").split(" ")[0]
        if backend == "enumeration":  # solve() on the exact route: grey
            ax1.plot(ms, y, ":", marker="^", color="0.5", lw=1.5, label=route)
            continue
        hue = hues.setdefault(backend, len(hues) % 10)
        if route.startswith("solve()"):
            colour, style, marker = palette(2 * hue + 1), ":", "^"
        else:
            colour = palette(2 * hue)
            style, marker = ("--", "s") if "qpsolvers" in route else ("-", "o")
        ax1.plot(ms, y, style, marker=marker, color=colour, lw=1.5, label=route)
    ax1.set_xscale("log")
    ax1.set_yscale("log")
    ax1.set_xlabel("rows m")
    ax1.set_ylabel("median time per solve [us]")
    ax1.set_title("solvers, random cones")
    ax1.legend(fontsize=7, ncol=3, loc="upper center", bbox_to_anchor=(0.5, -0.13))
    tick = results["tick"]
    labels = [k for k in tick if k.endswith("obstacles")]
    bottom = np.zeros(len(labels))
    for stage in STAGES:
        y = np.array([tick[k]["stages"][stage]["median_us"] or 0.0 for k in labels])
        ax2.bar(labels, y, bottom=bottom, label=stage)
        bottom += y
    steps = [tick[k]["step"]["median_us"] or 0.0 for k in labels]
    ax2.plot(labels, steps, "kD", label="step() median (own pass)")
    ax2.axhline(50.0, color="r", linestyle=":", label="50 us target")
    ax2.set_ylabel("median [us]")
    ax2.set_title("jaco3 control tick, by stage")
    ax2.legend(fontsize=7, ncol=3, loc="upper center", bbox_to_anchor=(0.5, -0.08))
    fig.tight_layout()
    fig.savefig(path, dpi=100)


# --------------------------------------------------------------------------- #
# Main
# --------------------------------------------------------------------------- #


def _section(
    name: str, failures: Failures, skipped: list[str], fn: Callable[[], Any]
) -> Any:
    """Run a section; a crash is recorded as a failure and the section skipped."""
    try:
        return fn()
    except Exception as err:
        failures.add(name, "section", 1, f"{err!r}: {traceback.format_exc()[-300:]}")
        skipped.append(name)
        return None


def main(argv: Sequence[str] | None = None) -> int:
    """Run the benchmarks and write the report, the JSON and the plot."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="few problems (for CI)")
    parser.add_argument("--out", type=Path, default=Path("benchmark-results"))
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--count", type=int, help="random problems per size")
    parser.add_argument("--ticks", type=int, help="ticks per closed-loop run")
    parser.add_argument("--batch", type=int, help="problems of the batch")
    parser.add_argument("--sizes", type=int, nargs="+", help="row counts m")
    parser.add_argument(
        "--solvers-only",
        action="store_true",
        help="only section 1a (random problems): the one-shot calls' targets",
    )
    parser.add_argument(
        "--peers",
        action="store_true",
        help="also qpslide beside pink and mink (peers.py; pip install -e .[peers])",
    )
    args = parser.parse_args(argv)
    quick = args.quick
    count = args.count or (50 if quick else 400)
    repeats = 2 if quick else 5
    ticks = args.ticks or (40 if quick else 300)
    batch_n = args.batch or (10_000 if quick else 100_000)
    sizes = tuple(args.sizes) if args.sizes else SIZES
    failures = Failures()
    skipped: list[str] = []
    rng = np.random.default_rng(args.seed)
    table = routes()
    random_section = {
        str(m): compare_routes(
            f"solvers m = {m}", random_problems(rng, m, count), table, repeats, failures
        )
        for m in sizes
    }
    offsets_section = {
        str(m): compare_routes(
            f"solvers m = {m}, b <= 0",
            random_problems(rng, m, count, offsets=True),
            table,
            repeats,
            failures,
        )
        for m in sizes
    }
    robot = None if args.solvers_only else _section("robot", failures, skipped, jaco3)
    recorded: dict[str, Any] = {}
    tick: dict[str, Any] = {}
    if robot is not None:
        rows = (
            _section(
                "recorded rows",
                failures,
                skipped,
                lambda: record_rows(robot, ticks, failures),
            )
            or {}
        )
        for key, problems in rows.items():
            if not problems:
                continue
            block = _section(
                f"recorded {key}",
                failures,
                skipped,
                lambda p=problems, k=key: compare_routes(
                    f"recorded {k}", p, table, 1 if quick else 3, failures
                ),
            )
            if block is not None:
                recorded[key] = {
                    "problems": len(problems),
                    "m_hist": np.bincount([p.m for p, _ in problems]).tolist(),
                    "routes": block,
                }
        tick = (
            _section(
                "tick",
                failures,
                skipped,
                lambda: bench_ticks(
                    robot, ticks, 2 if quick else 5, args.seed, failures
                ),
            )
            or {}
        )
    floor = (
        _section(
            "native floor",
            failures,
            skipped,
            lambda: bench_floor(robot, ticks, 2 if quick else 5, args.seed),
        )
        if robot is not None
        else None
    ) or {}
    robot_tick = (
        _section(
            "robot ticks",
            failures,
            skipped,
            lambda: robot_ticks.bench_robot_ticks(
                ticks, 2 if quick else 5, args.seed, failures.add, stats
            ),
        )
        if not args.solvers_only
        else None
    ) or {}
    batch = (
        {"status": "skipped", "reason": "--solvers-only"}
        if args.solvers_only
        else _section(
            "batch",
            failures,
            skipped,
            lambda: bench_batch(batch_n, 2 if quick else 5, args.seed, failures),
        )
        or {"status": "skipped", "reason": "the section crashed (see failures)"}
    )
    peer_results: dict[str, Any] = {"status": "not run (no --peers)", "targets": []}
    if args.peers:
        peer_results = _section(
            "peers", failures, skipped, lambda: peers.bench(quick, seed=args.seed)
        ) or {"status": "failed", "reason": "the section crashed (see failures)"}
        for f in peer_results.get("failures", []):
            failures.add("peers", f.get("library", "section"), 1, f["error"][:200])
        if peer_results.get("status") == "skipped":
            skipped.append(f"peers: {peer_results['reason']}")
    given = list(argv) if argv is not None else sys.argv[1:]
    command = " ".join(["PYTHONPATH=. python benchmarks/run.py", *given])
    results: dict[str, Any] = {
        "env": environment(),
        "config": {
            "command": command,
            "quick": quick,
            "seed": args.seed,
            "count": count,
            "repeats": repeats,
            "recorded_ticks": ticks,
            "batch_n": batch_n,
            "sizes": list(sizes),
        },
        "solvers": {
            "random": random_section,
            "random_offsets": offsets_section,
            "recorded": recorded,
        },
        "tick": tick,
        "native_floor": floor,
        "robot_ticks": robot_tick,
        "batch": batch,
        "peers": peer_results,
        "failures": failures.items,
        "skipped": skipped,
        "plot": None,
    }
    results["targets"] = targets(results) + peer_results.get("targets", [])
    results["floors"] = {
        family: {m: floors(rows) for m, rows in results["solvers"][family].items()}
        for family in ("random", "random_offsets")
    }
    args.out.mkdir(parents=True, exist_ok=True)
    try:
        plot(results, args.out / "benchmark.png")
        results["plot"] = "benchmark.png"
    except Exception as err:  # no matplotlib: recorded, the rest is kept
        failures.add("plot", "matplotlib", 1, repr(err)[:200])
    text = report(results)
    (args.out / "results.json").write_text(
        json.dumps(results, indent=2, default=_json_default)
    )
    (args.out / "report.md").write_text(text)
    print(text)
    return 0


def _json_default(value: object) -> object:
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    raise TypeError(f"not JSON serialisable: {type(value).__name__}")


if __name__ == "__main__":
    raise SystemExit(main())
