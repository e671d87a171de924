"""Run the simulated experiment: every condition with the same operators and seeds.

Trials are paired: trial ``k`` of every condition uses seed ``seed + k`` for the
same operator model, so conditions differ only in how the command is processed.
"""

from __future__ import annotations

import json
import sys
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from qpslide.experiment.conditions import CONDITIONS
from qpslide.experiment.operator import OPERATORS
from qpslide.experiment.task import Task, default_task
from qpslide.experiment.trial import TIME_OUT, TrialResult, make_controllers, run_trial
from qpslide.robots import jaco3


def run_experiment(
    *,
    trials: int = 6,
    seed: int = 0,
    operators: Sequence[str] = ("full", "divided"),
    conditions: Sequence[str] = CONDITIONS,
    progress: bool = True,
    task: Task | None = None,
) -> tuple[list[TrialResult], dict[str, np.ndarray]]:
    """All trials, and one recorded end-effector path per condition (first trial).

    Returns:
        ``(results, paths)``: the trials in order, and for each condition the path
        of its first full-attention trial, shape (T, 3) [m].
    """
    robot = jaco3()
    task = default_task() if task is None else task
    controllers = make_controllers(robot, task)
    results, paths = [], {}
    total = trials * len(operators) * len(conditions)
    done = 0
    for name in operators:
        for k in range(trials):
            for condition in conditions:
                record = k == 0 and condition not in paths
                result, path = run_trial(
                    robot,
                    task,
                    controllers,
                    condition,
                    OPERATORS[name],
                    seed + k,
                    record=record,
                )
                results.append(result)
                if record and path is not None:
                    paths[condition] = path
                done += 1
                if progress:
                    _progress(done, total, f"{name}/{condition}")
    if progress:
        sys.stderr.write("\n")
    return results, paths


def _progress(done: int, total: int, what: str) -> None:
    width = 30
    filled = int(width * done / total)
    sys.stderr.write(
        f"\r[{'#' * filled}{'.' * (width - filled)}] {done}/{total} {what:<28}"
    )
    sys.stderr.flush()


def summarise(results: list[TrialResult]) -> dict:
    """Mean and sd of every metric per group, and the stop/slide Mann-Whitney test.

    The test is one-tailed (``stop`` slower than ``slide``). Completion times of
    trials not completed count as the time-out in the test (they are at least
    that slow) and are left out of the mean time.
    """
    groups: dict[str, dict] = {}
    for r in results:
        groups.setdefault(f"{r.operator}/{r.condition}", []).append(r)
    summary = {key: _group(rs) for key, rs in groups.items()}
    tests = {}
    for op in sorted({r.operator for r in results}):
        a = _times(groups.get(f"{op}/stop", []))
        b = _times(groups.get(f"{op}/slide", []))
        if a.size and b.size:
            from scipy.stats import mannwhitneyu

            p = float(mannwhitneyu(a, b, alternative="greater").pvalue)
            tests[op] = {"stop_slower_than_slide_p": p, "n": int(a.size)}
    return {"groups": summary, "mann_whitney": tests}


def _times(rs: list[TrialResult]) -> np.ndarray:
    return np.array(
        [TIME_OUT if r.completion_time_s is None else r.completion_time_s for r in rs]
    )


def _group(rs: list[TrialResult]) -> dict:
    done = [r.completion_time_s for r in rs if r.completion_time_s is not None]

    def stat(values: list[float]) -> dict:
        v = np.asarray(values, dtype=float)
        return {
            "mean": float(v.mean()) if v.size else None,
            "sd": float(v.std(ddof=1)) if v.size > 1 else None,
        }

    return {
        "trials": len(rs),
        "completed": sum(r.completed for r in rs),
        "completion_time_s": stat(done),
        "collisions": stat([r.collisions for r in rs]),
        "error_score": stat([r.error_score for r in rs]),
        "protected_violations": stat([r.protected_violations for r in rs]),
        "max_penetration_m": max(r.max_penetration_m for r in rs),
        "min_clearance_m": min(r.min_clearance_m for r in rs),
        "path_length_m": stat([r.path_length_m for r in rs]),
        "max_speed_ratio": max(r.max_speed_ratio for r in rs),
    }


def table(summary: dict) -> str:
    """The paper-like table: mean +- sd per condition and operator."""

    def ms(s: dict, fmt: str = ".1f") -> str:
        if s["mean"] is None:
            return "-"
        sd = "" if s["sd"] is None else f" +- {s['sd']:{fmt}}"
        return f"{s['mean']:{fmt}}{sd}"

    lines = [
        "| operator/condition | completed | time [s] | collisions | errors |"
        " violations |"
        " max pen. [mm] | min clear. [mm] | max |v_m|/|v_u| |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for key, g in summary["groups"].items():
        cells = [
            key,
            f"{g['completed']}/{g['trials']}",
            ms(g["completion_time_s"]),
            ms(g["collisions"]),
            ms(g["error_score"]),
            ms(g["protected_violations"]),
            f"{1e3 * g['max_penetration_m']:.1f}",
            f"{1e3 * g['min_clearance_m']:.1f}",
            f"{g['max_speed_ratio']:.3f}",
        ]
        lines.append("| " + " | ".join(cells) + " |")
    for op, t in summary["mann_whitney"].items():
        lines.append(
            f"\nMann-Whitney U, one-tailed, {op}: stop slower than slide, "
            f"p = {t['stop_slower_than_slide_p']:.3g} (n = {t['n']} per group)"
        )
    return "\n".join(lines)


def write_json(path: Path, results: list[TrialResult], summary: dict) -> None:
    """The ``--json`` file: ``{"trials": [...], "summary": {...}}``."""
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(
        json.dumps(
            {"trials": [r.as_json() for r in results], "summary": summary},
            indent=1,
            default=float,
        )
    )
