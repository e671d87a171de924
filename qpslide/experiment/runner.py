"""Run the simulated experiment: participants, every condition, counterbalanced.

Every participant (:mod:`qpslide.experiment.participants`) does every condition
with each attention level, ``trials`` times, in its own counterbalanced order
(paired design). Trial ``r`` of a participant seeds the operator with
:meth:`~qpslide.experiment.participants.Participant.trial_seed` ``(r)`` in
every condition and both attention levels, so that conditions differ only in
how the command is processed.

**Replications.** ``replications`` R runs R independent participant sets
(independent random streams spawned from the one seed,
:func:`~qpslide.experiment.participants.participant_streams`). Each
replication is summarised on its own (its means and intervals, its paired
comparisons, ``n`` = its participants), and the tables give the spread of each
estimate across the replications beside them: a claim that holds in one
participant set may not hold in another, and only the replications show how
often it does.

**Pairs.** Comparisons pair by participant: with ``trials`` above 1 a
participant's repeats are averaged first, so ``n`` counts participants, not
trials.
"""

from __future__ import annotations

import json
import math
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
    replications: int = 1,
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
        replications: Independent participant sets (module docstring).

    Returns:
        ``(results, paths)``: the trials in order, and for each condition the path
        of replication 0's participant 0's first full-attention (else first)
        trial, shape (T, 3) [m].

    Raises:
        InvalidInputError: An unknown ``robot``, a ``task`` placed for another
            robot, a condition named twice or unknown, or fewer than one
            participant, trial or replication.
    """
    for name, value in (
        ("participants", participants),
        ("trials", trials),
        ("replications", replications),
    ):
        if value < 1:
            raise InvalidInputError(name, f"must be at least 1, got {value}")
    unknown = [c for c in conditions if c not in CONDITIONS]
    if unknown:
        raise InvalidInputError(
            "conditions", f"unknown {unknown}; the conditions are {CONDITIONS}"
        )
    twice = sorted({c for c in conditions if list(conditions).count(c) > 1})
    if twice:
        raise InvalidInputError(
            "conditions",
            f"{twice} named more than once: each condition is run once per "
            "participant, name it once",
        )
    task = default_task(robot or "jaco3") if task is None else task
    if robot is not None and robot != task.robot:
        raise InvalidInputError(
            "robot",
            f"the task is placed for {task.robot!r}, not {robot!r}: pass "
            f"default_task({robot!r})",
        )
    arm = ROBOT_FACTORIES[task.robot]()
    controllers = make_controllers(arm, task)
    results, paths = [], {}
    total = replications * trials * len(operators) * len(conditions) * participants
    done = 0
    for k in range(replications):
        people = draw_participants(
            participants, seed, escape, scaling or Scaling(), replication=k
        )
        for name in operators:
            for person in people:
                params = person.parameters()
                order = session_order(person.index, conditions)
                for r in range(trials):
                    trial_seed = person.trial_seed(r)
                    for i, condition in enumerate(order):
                        session = r * len(order) + i  # practice accumulates
                        record = k == 0 and condition not in paths
                        result, path = run_trial(
                            arm,
                            task,
                            controllers,
                            condition,
                            person.model(name, session),
                            trial_seed,
                            participant=person.index,
                            participant_params=params,
                            session=session,
                            repeat=r,
                            replication=k,
                            record=record,
                            time_out=time_out,
                        )
                        results.append(result)
                        if record and path is not None:
                            paths[condition] = path
                        done += 1
                        if progress:
                            what = f"r{k}/{name}/p{person.index}/{condition}"
                            _progress(done, total, what)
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


def summarise(
    results: list[TrialResult], seed: int = 0, omit_while_stuck: float | None = None
) -> dict:
    """Per group, means with bootstrap intervals; every condition against slide.

    Per attention level, every condition is compared with ``slide``, paired by
    participant (:func:`~qpslide.experiment.stats.compare`; a participant's
    repeats averaged first, so ``n`` counts participants).

    Times of trials not completed count at the time-out (``timed_out`` says how
    many), never left out. Full attention compares collisions (the paper's
    errors there), divided attention the error score, also as it would be with
    ``omit_while_stuck`` = 0 (``unstressed_...``: the same trials).

    With several replications (``TrialResult.replication``), ``replications``
    holds each one's own summary and ``spread`` the range of each estimate over
    them (:func:`spread`); ``groups`` and ``comparisons`` are then those of all
    replications' participants together.

    Args:
        results: The trials.
        seed: Seeds the bootstrap.
        omit_while_stuck: Recorded in the summary (the run's value), if given.

    Returns:
        ``{"groups": {"full/stop": {...}, ...}, "comparisons": {"full": {"stop":
        {...}, ...}, ...}, "replications": [...], "spread": {...}, "paper":
        PAPER, "omit_while_stuck": ...}``.
    """
    rng = np.random.default_rng([seed, 2])
    reps = sorted({r.replication for r in results})
    each = (
        [_one([r for r in results if r.replication == k], rng) for k in reps]
        if len(reps) > 1
        else []
    )
    out = _one(results, rng)
    out["replications"] = each
    out["spread"] = spread(each) if each else {}
    out["paper"] = PAPER
    if omit_while_stuck is not None:
        out["omit_while_stuck"] = omit_while_stuck
    return out


def _one(results: list[TrialResult], rng: np.random.Generator) -> dict:
    """Groups and comparisons of one set of trials (one replication, or all)."""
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

            def pair(name: str, common=common, gs=(other, base)) -> list[np.ndarray]:  # type: ignore[no-untyped-def]
                return [np.array([g[k][name] for k in common]) for g in gs]

            c = compare(*pair("time_s"), *pair(field), rng)
            if op != "full":  # the same trials, no extra omissions while stuck
                c0 = compare(*pair("time_s"), *pair("error_score_unstressed"), rng)
                c["unstressed_error_difference"] = c0["error_difference"]
                c["unstressed_error_difference_ci95"] = c0["error_difference_ci95"]
                c["unstressed_wilcoxon_error_p"] = c0["wilcoxon_error_p"]
            comparisons.setdefault(op, {})[key.split("/", 1)[1]] = c
    return {"groups": summary, "comparisons": comparisons}


#: The per-trial values a comparison pairs (averaged over a participant's repeats).
PAIRED = ("time_s", "collisions", "error_score", "error_score_unstressed")


def _paired(rs: list[TrialResult]) -> dict[tuple[int, int], dict[str, float]]:
    """Per (replication, participant): the mean of each :data:`PAIRED` value."""
    by: dict[tuple[int, int], list[TrialResult]] = {}
    for r in rs:
        by.setdefault((r.replication, r.participant), []).append(r)
    return {
        k: {name: float(np.mean([getattr(r, name) for r in v])) for name in PAIRED}
        for k, v in by.items()
    }


def _group(rs: list[TrialResult], rng: np.random.Generator) -> dict:
    """One condition's metrics; intervals resample participants, not trials."""

    def stat(values: list[float]) -> dict:
        v = np.asarray(values, dtype=float)
        return {
            "mean": float(v.mean()) if v.size else None,
            "sd": float(v.std(ddof=1)) if v.size > 1 else None,
        }

    people = _paired(rs)

    def per_person(name: str) -> np.ndarray:
        return np.array([p[name] for p in people.values()])

    return {
        "trials": len(rs),
        "participants": len(people),
        "completed": sum(r.completed for r in rs),
        "timed_out": sum(r.timed_out for r in rs),
        "time_s": mean_ci(per_person("time_s"), rng),
        "collisions": mean_ci(per_person("collisions"), rng),
        "error_score": mean_ci(per_person("error_score"), rng),
        "protected_violations": stat([r.protected_violations for r in rs]),
        "violation_episodes": sum(r.protected_violations for r in rs),
        "joint_limit_clamps": stat([r.joint_limit_clamps for r in rs]),
        "max_penetration_m": max(r.max_penetration_m for r in rs),
        "min_clearance_m": min(r.min_clearance_m for r in rs),
        "path_length_m": stat([r.path_length_m for r in rs]),
        "max_speed_ratio": max(r.max_speed_ratio for r in rs),
        "time_escaping_s": stat([r.time_escaping_s for r in rs]),
        **_box(rs),
    }


def _box(rs: list[TrialResult]) -> dict:
    """``--task moving``'s box, measured on its true geometry (none otherwise)."""
    if all(r.box_in_path is None for r in rs):
        return {}
    started = [r for r in rs if r.box_started_s is not None]
    clear = [r.box_min_clearance_m for r in rs if r.box_min_clearance_m is not None]
    return {
        "box": {
            "moved_in": len(started),
            "in_path": sum(bool(r.box_in_path) for r in started),
            "min_clearance_m": min(clear, default=math.inf),
            "frames": sum(r.camera_frames for r in rs),
        }
    }


#: The estimates :func:`spread` ranges over the replications, and the value an
#: interval is tested against (``above``: in how many replications the 95 %
#: interval lies wholly above it; ``below``: wholly below).
SPREAD = {
    "time_ratio": 1.0,
    "time_difference_s": 0.0,
    "error_difference": 0.0,
    "unstressed_error_difference": 0.0,
}


def spread(each: list[dict]) -> dict:
    """The range of every estimate over the replications' summaries.

    Returns:
        ``{"replications": R, "groups": {key: {metric: {"min", "median", "max",
        "values"}}}, "comparisons": {op: {condition: {estimate: {"min",
        "median", "max", "values", "above", "below", "no_interval"}}}}}``.
    """

    def rng_of(values: list[float]) -> dict:
        v = np.asarray(values, dtype=float)
        return {
            "values": [float(x) for x in v],
            "min": float(v.min()),
            "median": float(np.median(v)),
            "max": float(v.max()),
        }

    groups: dict[str, dict] = {}
    for key in each[0]["groups"]:
        rows = [e["groups"][key] for e in each if key in e["groups"]]
        groups[key] = {
            m: rng_of([g[m]["mean"] for g in rows])
            for m in ("time_s", "collisions", "error_score")
        }
        groups[key]["timed_out"] = [g["timed_out"] for g in rows]
    comparisons: dict[str, dict] = {}
    for op, comps in each[0]["comparisons"].items():
        for condition in comps:
            cs = [e["comparisons"].get(op, {}).get(condition) for e in each]
            cs = [c for c in cs if c is not None]
            out = {}
            for name, against in SPREAD.items():
                if name not in cs[0]:
                    continue
                cis = [c[name + "_ci95"] for c in cs]
                out[name] = rng_of([c[name] for c in cs]) | {
                    "above": sum(ci is not None and ci[0] > against for ci in cis),
                    "below": sum(ci is not None and ci[1] < against for ci in cis),
                    "no_interval": sum(ci is None for ci in cis),
                }
            comparisons.setdefault(op, {})[condition] = out
    return {"replications": len(each), "groups": groups, "comparisons": comparisons}


def table(summary: dict) -> str:
    """The per-condition table (means [95 % CI], sd) and the comparisons to slide.

    With several replications: each group's range of means over the
    replications beside every replication's mean [95 % CI], and each
    comparison's range and in how many replications its interval excludes
    "no difference", beside each replication's estimate and interval.
    """
    if summary.get("replications"):
        return _replicated_table(summary)
    lines = [
        "| operator/condition | completed | time [s], mean [95% CI] (sd) |"
        " collisions [95% CI] | errors [95% CI] | violations |"
        " max pen. [mm] | min clear. [mm] | max |v_m|/|v_u| |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for key, g in summary["groups"].items():
        cells = [
            key,
            _done(g),
            _mci(g["time_s"], sd=True),
            _mci(g["collisions"]),
            _mci(g["error_score"]),
            str(g["violation_episodes"]),
            f"{1e3 * g['max_penetration_m']:.1f}",
            _mm(g["min_clearance_m"]),
            f"{g['max_speed_ratio']:.3f}",
        ]
        lines.append("| " + " | ".join(cells) + " |")
    lines.append("\n" + _NOTE)
    lines += box_lines(summary)
    for op, comps in summary["comparisons"].items():
        lines.append("")
        paper = summary.get("paper", PAPER).get(op)
        for condition, c in comps.items():
            lines.append(comparison_line(op, condition, c, paper))
    return "\n".join(lines)


_NOTE = (
    "Times: trials not completed count at the time-out. Errors: 3 per "
    "collision, plus 2 per omitted and 1 per wrongly named colour (divided). "
    "Violations: episodes of penetration deeper than 1 mm into a protected "
    "limitation, all trials together. Each condition against slide, paired "
    "by participant: 95% bootstrap intervals; p one-tailed (the condition "
    "slower / more errors than slide)."
)


def box_lines(summary: dict) -> list[str]:
    """``--task moving``'s box per group (nothing for the other tasks).

    The trials in which the box moved in, those in which it stood in the
    hand's straight path, the arm's least clearance to it.
    """
    rows = [(k, g["box"]) for k, g in summary["groups"].items() if "box" in g]
    if not rows:
        return []
    lines = [
        "",
        "| operator/condition | box moved in (hand past W3) | box in the hand's "
        "straight path | least clearance to the box [mm] | camera frames |",
        "|---|---|---|---|---|",
    ]
    for key, b in rows:
        trials = summary["groups"][key]["trials"]
        lines.append(
            f"| {key} | {b['moved_in']}/{trials} | {b['in_path']}/{b['moved_in']} "
            f"| {_mm(b['min_clearance_m'])} | {b['frames']} |"
        )
    lines.append(
        "\nThe box (--task moving) is measured on its true geometry; the "
        "controller knew it only as the camera's cloud. Its clearance and "
        "penetration are in the columns above too; '-': never within 5 cm."
    )
    return lines


def _done(g: dict) -> str:
    done = f"{g['completed']}/{g['trials']}"
    if g["timed_out"]:
        done += f" ({g['timed_out']} timed out, at {TIME_OUT:.0f} s)"
    return done


def _replicated_table(summary: dict) -> str:
    each, sp = summary["replications"], summary["spread"]
    R = len(each)
    lines = [
        f"{R} independent replications of the participants. Per condition: the "
        f"range of the {R} replications' means, then each replication's mean "
        "[95% CI].",
        "",
        "| operator/condition | completed (all) | time [s]: range | time [s]: each "
        "replication | errors: range | errors: each replication | violations |"
        " max pen. [mm] | min clear. [mm] | max |v_m|/|v_u| |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for key, g in summary["groups"].items():
        s = sp["groups"][key]
        cells = [
            key,
            _done(g),
            _range(s["time_s"], ".1f"),
            "; ".join(_mci(e["groups"][key]["time_s"]) for e in each),
            _range(s["error_score"], ".1f"),
            "; ".join(_mci(e["groups"][key]["error_score"]) for e in each),
            str(g["violation_episodes"]),
            f"{1e3 * g['max_penetration_m']:.1f}",
            _mm(g["min_clearance_m"]),
            f"{g['max_speed_ratio']:.3f}",
        ]
        lines.append("| " + " | ".join(cells) + " |")
    lines.append("\n" + _NOTE + " Collisions are in the JSON.")
    lines += box_lines(summary)
    for op, comps in summary["comparisons"].items():
        lines.append("")
        paper = summary.get("paper", PAPER).get(op)
        for condition in comps:
            lines.append(spread_line(op, condition, each, sp, paper))
    return "\n".join(lines)


def spread_line(
    op: str, condition: str, each: list[dict], sp: dict, paper: dict | None
) -> str:
    """One comparison against ``slide`` over the replications, in words."""
    what = "collisions" if op == "full" else "errors"
    s = sp["comparisons"][op][condition]
    R = sp["replications"]
    cs = [e["comparisons"][op][condition] for e in each]

    def part(name: str, label: str, fmt: str, against: float) -> str:
        e = s[name]
        text = (
            f"{label} {_range(e, fmt)}, interval above {against:g} in "
            f"{e['above']}/{R}, below in {e['below']}/{R}"
        )
        if e["no_interval"]:
            text += f", none in {e['no_interval']}/{R}"
        each_ = "; ".join(
            f"{c[name]:{fmt}}{_ci(c[name + '_ci95'], fmt, against)}" for c in cs
        )
        return text + f" (each: {each_})"

    text = f"{op}: {condition}/slide, {R} replications: " + part(
        "time_ratio", "time ratio", ".2f", 1.0
    )
    text += "; " + part("error_difference", what, "+.1f", 0.0)
    if "unstressed_error_difference" in s:
        text += "; with omit_while_stuck = 0: " + part(
            "unstressed_error_difference", what, "+.1f", 0.0
        )
    timed = sp["groups"].get(f"{op}/{condition}", {}).get("timed_out")
    if timed and any(timed):
        text += f"; timed out per replication: {'/'.join(map(str, timed))}"
    if condition == "stop" and paper:
        text += (
            f". Paper: ratio {paper['stop_s'] / paper['slide_s']:.2f}, "
            f"{what} {paper['stop_errors'] - paper['slide_errors']:+.1f}"
        )
    return text


def _range(e: dict, fmt: str) -> str:
    """``median (min to max)`` of an estimate over the replications."""
    return f"{e['median']:{fmt}} ({e['min']:{fmt}} to {e['max']:{fmt}})"


def comparison_line(op: str, condition: str, c: dict, paper: dict | None) -> str:
    """One comparison of ``condition`` against ``slide``, in words."""
    what = "collisions" if op == "full" else "errors"
    text = (
        f"{op}: {condition}/slide time ratio {c['time_ratio']:.2f}"
        f"{_ci(c['time_ratio_ci95'], '.2f', 1.0)}, difference "
        f"{c['time_difference_s']:+.1f} s"
        f"{_ci(c['time_difference_s_ci95'], '+.1f', 0.0)}, {what} "
        f"{c['error_difference']:+.1f}{_ci(c['error_difference_ci95'], '+.1f', 0.0)}"
        f"; paired Wilcoxon p = {_p(c['wilcoxon_time_p'])} (time), "
        f"{_p(c['wilcoxon_error_p'])} ({what}); Mann-Whitney p = "
        f"{_p(c['mann_whitney_time_p'])} (n = {c['n']} pairs)"
    )
    if "unstressed_error_difference" in c:
        text += (
            f"; with omit_while_stuck = 0: errors "
            f"{c['unstressed_error_difference']:+.1f}"
            f"{_ci(c['unstressed_error_difference_ci95'], '+.1f', 0.0)}, p = "
            f"{_p(c['unstressed_wilcoxon_error_p'])}"
        )
    if condition == "stop" and paper:
        text += (
            f". Paper: ratio {paper['stop_s'] / paper['slide_s']:.2f}, "
            f"{what} {paper['stop_errors'] - paper['slide_errors']:+.1f}"
        )
    if c["separated"]:
        text += (
            f". Every {condition} participant is slower than every slide one: "
            f"Mann-Whitney p is at its floor for these values "
            f"({_p(c['mann_whitney_floor'])}) and says only how many were run"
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


def _ci(ci: list | None, fmt: str, against: float | None = None) -> str:
    """`` [low, high]``, or nothing without an interval.

    A bound that would print as ``against`` without being it gets more digits
    (0.9994 is not printed as 1.00).
    """
    if ci is None:
        return ""
    return f" [{_bound(ci[0], fmt, against)}, {_bound(ci[1], fmt, against)}]"


def _bound(x: float, fmt: str, against: float | None) -> str:
    text = f"{x:{fmt}}"
    if against is None or x == against:
        return text
    digits = int(fmt.rstrip("f").split(".")[1])
    sign = "+" if fmt.startswith("+") else ""
    while float(text) == against and digits < 6:
        digits += 1
        text = f"{x:{sign}.{digits}f}"
    return text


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
