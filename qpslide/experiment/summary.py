"""The experiment's trials summarised: means, intervals, paired comparisons, spread.

Per attention level and condition, :func:`summarise` gives the means with
bootstrap intervals (resampling participants, not trials) and compares every
condition with ``slide``, paired by participant: with ``trials`` above 1 a
participant's repeats are averaged first, so ``n`` counts participants, not
trials. With several replications, each is summarised on its own and
:func:`spread` gives the range of each estimate over them.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from qpslide.experiment.stats import compare, mean_ci

if TYPE_CHECKING:
    from qpslide.experiment.trial import TrialResult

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
