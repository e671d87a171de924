"""Run the simulated experiment: participants, every condition, counterbalanced.

Every participant (:mod:`qpslide.experiment.participants`) does every condition
with each attention level, ``trials`` times, in its own counterbalanced order
(paired design). Trial ``r`` of participant ``p`` seeds the operator with
``seed + p + participants * r`` in every condition and both attention levels,
so that conditions differ only in how the command is processed.
"""

from __future__ import annotations

import json
import sys
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

from qpslide.errors import InvalidInputError
from qpslide.experiment.conditions import CONDITIONS
from qpslide.experiment.participants import Scaling, draw_participants, session_order
from qpslide.experiment.stats import compare, mean_ci
from qpslide.experiment.task import Task, default_task
from qpslide.experiment.trial import TIME_OUT, TrialResult, make_controllers, run_trial
from qpslide.robot import Robot
from qpslide.robots import jaco3, jaco6, panda

#: The factory of each robot of :data:`~qpslide.experiment.task.ROBOTS`.
ROBOT_FACTORIES: dict[str, Callable[[], Robot]] = {
    "jaco3": jaco3,
    "jaco6": jaco6,
    "panda": panda,
}

#: The paper's Section VI, for the tables: mean times [s] and errors.
PAPER = {
    "full": {"stop_s": 86.5, "slide_s": 46.4, "stop_errors": 1.1, "slide_errors": 0.4},
    "divided": {
        "stop_s": 95.3,
        "slide_s": 48.3,
        "stop_errors": 9.1,
        "slide_errors": 1.9,
    },
}


def run_experiment(
    *,
    participants: int = 13,
    trials: int = 1,
    seed: int = 0,
    operators: Sequence[str] = ("full", "divided"),
    conditions: Sequence[str] = CONDITIONS,
    escape: str = "mixed",
    scaling: Scaling | None = None,
    progress: bool = True,
    task: Task | None = None,
    time_out: float = TIME_OUT,
    robot: str | None = None,
) -> tuple[list[TrialResult], dict[str, np.ndarray]]:
    """All trials, and one recorded end-effector path per condition.

    Args:
        participants: Number of simulated participants (the paper had 13).
        trials: Trials per participant, condition and attention level.
        seed: Seeds the participants' parameters and the trials.
        operators: Attention levels, ``"full"`` and/or ``"divided"``.
        conditions: The conditions to run.
        escape: Escape habit of every participant, or ``"mixed"``.
        scaling: Multipliers of the participants' distributions (default none).
        progress: A progress bar on stderr.
        task: The scene and way points (default: :func:`default_task` placed
            for ``robot``); its ``robot`` names the arm that runs it.
        time_out: Trial length limit [s] (shorter only for quick checks).
        robot: One of :data:`~qpslide.experiment.task.ROBOTS` (default
            ``task.robot``, else ``"jaco3"``).

    Returns:
        ``(results, paths)``: the trials in order, and for each condition the path
        of participant 0's first full-attention (else first) trial, shape (T, 3) [m].

    Raises:
        InvalidInputError: An unknown ``robot``, or a ``task`` placed for
            another robot.
    """
    task = default_task(robot or "jaco3") if task is None else task
    if robot is not None and robot != task.robot:
        raise InvalidInputError(
            "robot",
            f"the task is placed for {task.robot!r}, not {robot!r}: pass "
            f"default_task({robot!r})",
        )
    arm = ROBOT_FACTORIES[task.robot]()
    controllers = make_controllers(arm, task)
    people = draw_participants(participants, seed, escape, scaling or Scaling())
    results, paths = [], {}
    total = trials * len(operators) * len(conditions) * participants
    done = 0
    for name in operators:
        for person in people:
            params = person.parameters()
            for r in range(trials):
                order = session_order(person.index, conditions)
                for session, condition in enumerate(order):
                    record = condition not in paths
                    result, path = run_trial(
                        arm,
                        task,
                        controllers,
                        condition,
                        person.model(name, session),
                        seed + person.index + participants * r,
                        participant=person.index,
                        participant_params=params,
                        session=session,
                        repeat=r,
                        record=record,
                        time_out=time_out,
                    )
                    results.append(result)
                    if record and path is not None:
                        paths[condition] = path
                    done += 1
                    if progress:
                        _progress(done, total, f"{name}/p{person.index}/{condition}")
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


def summarise(results: list[TrialResult], seed: int = 0) -> dict:
    """Per group, means with bootstrap intervals; every condition against slide.

    Per attention level, every condition is compared with ``slide``, paired by
    participant (:func:`~qpslide.experiment.stats.compare`).

    Times of trials not completed count at the time-out (``timed_out`` says how
    many), never left out. Full attention compares collisions (the paper's
    errors there), divided attention the error score, also as it would be with
    ``omit_while_stuck`` = 0 (``unstressed_...``: the same trials).

    Returns:
        ``{"groups": {"full/stop": {...}, ...}, "comparisons": {"full": {"stop":
        {...}, ...}, ...}, "paper": PAPER}``.
    """
    rng = np.random.default_rng([seed, 2])
    groups: dict[str, list[TrialResult]] = {}
    for r in results:
        groups.setdefault(f"{r.operator}/{r.condition}", []).append(r)
    summary = {key: _group(rs, rng) for key, rs in groups.items()}
    comparisons: dict[str, dict] = {}
    for op in dict.fromkeys(r.operator for r in results):
        base = _paired(groups.get(f"{op}/slide", []))
        for key, rs in groups.items():
            if not key.startswith(op + "/") or key == f"{op}/slide" or not base:
                continue
            other = _paired(rs)
            common = sorted(set(other) & set(base))
            if not common:
                continue
            field = "collisions" if op == "full" else "error_score"
            times = [np.array([g[k].time_s for k in common]) for g in (other, base)]
            c = compare(
                *times,
                np.array([getattr(other[k], field) for k in common]),
                np.array([getattr(base[k], field) for k in common]),
                rng,
            )
            if op != "full":  # the same trials, no extra omissions while stuck
                c0 = compare(
                    *times,
                    np.array([other[k].error_score_unstressed for k in common]),
                    np.array([base[k].error_score_unstressed for k in common]),
                    rng,
                )
                c["unstressed_error_difference"] = c0["error_difference"]
                c["unstressed_error_difference_ci95"] = c0["error_difference_ci95"]
                c["unstressed_wilcoxon_error_p"] = c0["wilcoxon_error_p"]
            comparisons.setdefault(op, {})[key.split("/", 1)[1]] = c
    return {"groups": summary, "comparisons": comparisons, "paper": PAPER}


def _paired(rs: list[TrialResult]) -> dict[tuple[int, int], TrialResult]:
    return {(r.participant, r.repeat): r for r in rs}


def _group(rs: list[TrialResult], rng: np.random.Generator) -> dict:
    def stat(values: list[float]) -> dict:
        v = np.asarray(values, dtype=float)
        return {
            "mean": float(v.mean()) if v.size else None,
            "sd": float(v.std(ddof=1)) if v.size > 1 else None,
        }

    return {
        "trials": len(rs),
        "completed": sum(r.completed for r in rs),
        "timed_out": sum(r.timed_out for r in rs),
        "time_s": mean_ci(np.array([r.time_s for r in rs]), rng),
        "collisions": mean_ci(np.array([r.collisions for r in rs]), rng),
        "error_score": mean_ci(np.array([r.error_score for r in rs]), rng),
        "protected_violations": stat([r.protected_violations for r in rs]),
        "max_penetration_m": max(r.max_penetration_m for r in rs),
        "min_clearance_m": min(r.min_clearance_m for r in rs),
        "path_length_m": stat([r.path_length_m for r in rs]),
        "max_speed_ratio": max(r.max_speed_ratio for r in rs),
        "time_escaping_s": stat([r.time_escaping_s for r in rs]),
    }


def table(summary: dict) -> str:
    """The per-condition table (means [95 % CI], sd) and the comparisons to slide."""
    lines = [
        "| operator/condition | completed | time [s], mean [95% CI] (sd) |"
        " collisions [95% CI] | errors [95% CI] | violations |"
        " max pen. [mm] | min clear. [mm] | max |v_m|/|v_u| |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for key, g in summary["groups"].items():
        done = f"{g['completed']}/{g['trials']}"
        if g["timed_out"]:
            done += f" ({g['timed_out']} timed out, at {TIME_OUT:.0f} s)"
        cells = [
            key,
            done,
            _mci(g["time_s"], sd=True),
            _mci(g["collisions"]),
            _mci(g["error_score"]),
            f"{g['protected_violations']['mean']:.1f}",
            f"{1e3 * g['max_penetration_m']:.1f}",
            _mm(g["min_clearance_m"]),
            f"{g['max_speed_ratio']:.3f}",
        ]
        lines.append("| " + " | ".join(cells) + " |")
    lines.append(
        "\nTimes: trials not completed count at the time-out. Errors: 3 per "
        "collision, plus 2 per omitted and 1 per wrongly named colour (divided). "
        "Each condition against slide, paired by participant: 95% bootstrap "
        "intervals; p one-tailed (the condition slower / more errors than slide)."
    )
    for op, comps in summary["comparisons"].items():
        lines.append("")
        paper = summary.get("paper", PAPER).get(op)
        for condition, c in comps.items():
            lines.append(comparison_line(op, condition, c, paper))
    return "\n".join(lines)


def comparison_line(op: str, condition: str, c: dict, paper: dict | None) -> str:
    """One comparison of ``condition`` against ``slide``, in words."""
    what = "collisions" if op == "full" else "errors"
    text = (
        f"{op}: {condition}/slide time ratio {c['time_ratio']:.2f}"
        f"{_ci(c['time_ratio_ci95'], '.2f')}, difference "
        f"{c['time_difference_s']:+.1f} s{_ci(c['time_difference_s_ci95'], '+.1f')}, "
        f"{what} {c['error_difference']:+.1f}{_ci(c['error_difference_ci95'], '+.1f')}"
        f"; paired Wilcoxon p = {_p(c['wilcoxon_time_p'])} (time), "
        f"{_p(c['wilcoxon_error_p'])} ({what}); Mann-Whitney p = "
        f"{_p(c['mann_whitney_time_p'])} (n = {c['n']} pairs)"
    )
    if "unstressed_error_difference" in c:
        text += (
            f"; with omit_while_stuck = 0: errors "
            f"{c['unstressed_error_difference']:+.1f}"
            f"{_ci(c['unstressed_error_difference_ci95'], '+.1f')}, p = "
            f"{_p(c['unstressed_wilcoxon_error_p'])}"
        )
    if condition == "stop" and paper:
        text += (
            f". Paper: ratio {paper['stop_s'] / paper['slide_s']:.2f}, "
            f"{what} {paper['stop_errors'] - paper['slide_errors']:+.1f}"
        )
    if c["separated"]:
        text += (
            f". Every {condition} trial is slower than every slide trial: "
            f"Mann-Whitney p is at its floor ({c['mann_whitney_floor']:.2g}) and "
            "says only how many trials were run"
        )
    return text


def _mci(s: dict, sd: bool = False) -> str:
    if s["mean"] is None:
        return "-"
    text = f"{s['mean']:.1f}{_ci(s['ci95'], '.1f')}"
    if sd and s["sd"] is not None:
        text += f" ({s['sd']:.1f})"
    return text


def _mm(metres: float) -> str:
    """Millimetres; "-" when no protected limitation was ever detected."""
    return f"{1e3 * metres:.1f}" if np.isfinite(metres) else "-"


def _ci(ci: list | None, fmt: str) -> str:
    return "" if ci is None else f" [{ci[0]:{fmt}}, {ci[1]:{fmt}}]"


def _p(p: float | None) -> str:
    return "-" if p is None else f"{p:.2g}"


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
