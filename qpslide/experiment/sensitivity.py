"""How much of the stop/slide effect survives other operators (``--sensitivity``).

Each row reruns ``stop`` and ``slide`` (both attention levels, the same
participants and seeds) with one escape habit or one operator parameter changed
(:class:`~qpslide.experiment.participants.Scaling`), and reports the
stop/slide time ratio and the error difference with their bootstrap intervals,
beside the paper's. The divided-attention error difference is also given with
``omit_while_stuck`` = 0 (the same trials, see
:mod:`qpslide.experiment.operator`). Below the table, each claim says in how
many rows it holds.

With ``replications`` R above 1 every row is run on R independent participant
sets (:func:`~qpslide.experiment.runner.run_experiment`); each cell gives the
median of the R estimates and their range, and each claim is counted over the
(row, replication) runs and over the rows where it holds in every
replication. A run whose interval could not be computed (a single
participant) does not count as holding.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence
from dataclasses import replace

import numpy as np

from qpslide.experiment.participants import OMIT_WHILE_STUCK, Scaling
from qpslide.experiment.runner import PAPER, run_experiment, summarise
from qpslide.experiment.task import Task
from qpslide.experiment.trial import TIME_OUT

#: The rows: (label, escape, scaling of the participants' distributions).
ROWS: tuple[tuple[str, str, Scaling], ...] = (
    ("escape random", "random", Scaling()),
    ("escape along", "along", Scaling()),
    ("escape informed", "informed", Scaling()),
    ("escape mixed (default)", "mixed", Scaling()),
    ("mixed, detour time x0.5", "mixed", Scaling(detour_time=0.5)),
    ("mixed, detour time x2", "mixed", Scaling(detour_time=2.0)),
    ("mixed, back-off 1.0", "mixed", Scaling(backoff=1.0)),
    ("mixed, reaction time x2", "mixed", Scaling(reaction_time=2.0)),
    ("mixed, speed x0.7", "mixed", Scaling(speed=0.7)),
    ("mixed, direction noise x2", "mixed", Scaling(direction_noise=2.0)),
)


def run_sensitivity(
    *,
    participants: int = 13,
    trials: int = 1,
    seed: int = 0,
    rows: Sequence[tuple[str, str, Scaling]] = ROWS,
    progress: bool = True,
    time_out: float = TIME_OUT,
    replications: int = 1,
    task: Task | None = None,
    omit_while_stuck: float = OMIT_WHILE_STUCK,
) -> list[dict]:
    """Every row's stop-against-slide comparisons.

    Args:
        participants: Participants per row (the same ones in every row, but for
            the row's change).
        trials: Trials per participant, condition and attention level.
        seed: The experiment's seed.
        rows: The rows (default :data:`ROWS`).
        progress: Progress on stderr.
        time_out: Trial length limit [s] (shorter only for quick checks).
        replications: Independent participant sets per row.
        task: The task (default: the paper's, on jaco3).
        omit_while_stuck: Every row's extra omission probability while stuck.

    Returns:
        One dict per row: ``label``, ``escape``, ``full`` and ``divided`` (lists
        of the :func:`~qpslide.experiment.stats.compare` dicts of stop against
        slide, one per replication) and ``stop_timed_out`` / ``stop_trials``.
    """
    out = []
    for k, (label, escape, scaling) in enumerate(rows):
        if progress:
            sys.stderr.write(f"sensitivity {k + 1}/{len(rows)}: {label}\n")
        results, _ = run_experiment(
            participants=participants,
            trials=trials,
            seed=seed,
            conditions=("stop", "slide"),
            escape=escape,
            scaling=replace(scaling, omit_while_stuck=omit_while_stuck),
            progress=progress,
            time_out=time_out,
            replications=replications,
            task=task,
        )
        summary = summarise(results, seed)
        each = summary["replications"] or [summary]
        stops = [r for r in results if r.condition == "stop"]
        out.append(
            {
                "label": label,
                "escape": escape,
                "full": [e["comparisons"]["full"]["stop"] for e in each],
                "divided": [e["comparisons"]["divided"]["stop"] for e in each],
                "stop_timed_out": sum(r.timed_out for r in stops),
                "stop_trials": len(stops),
            }
        )
    return out


def sensitivity_table(rows: list[dict]) -> str:
    """The rows as a Markdown table, the paper's first, then what survives."""
    R = len(rows[0]["full"]) if rows else 1
    many = R > 1
    head = f"median over {R} replications (range)" if many else "value [95% CI]"
    lines = [
        f"Each cell: {head}.",
        "",
        "| operator | time ratio, full | time ratio, divided |"
        " collisions, full (stop - slide) | errors, divided |"
        " errors, divided, omit_while_stuck = 0 | stop timed out |",
        "|---|---|---|---|---|---|---|",
    ]
    f, d = PAPER["full"], PAPER["divided"]
    lines.append(
        f"| paper (13 people) | {f['stop_s'] / f['slide_s']:.2f} | "
        f"{d['stop_s'] / d['slide_s']:.2f} | "
        f"{f['stop_errors'] - f['slide_errors']:+.1f} | "
        f"{d['stop_errors'] - d['slide_errors']:+.1f} | - | - |"
    )
    cell = _spread if many else _v
    for r in rows:
        full, div = r["full"], r["divided"]
        lines.append(
            f"| {r['label']} | {cell(full, 'time_ratio', '.2f')} | "
            f"{cell(div, 'time_ratio', '.2f')} | "
            f"{cell(full, 'error_difference', '+.1f')} | "
            f"{cell(div, 'error_difference', '+.1f')} | "
            f"{cell(div, 'unstressed_error_difference', '+.1f')} | "
            f"{r['stop_timed_out']}/{r['stop_trials']} |"
        )
    lines.append("")
    lines.extend(survivors(rows))
    return "\n".join(lines)


#: Each claim: its words, the attention levels and the estimate it reads, and
#: whether its interval must lie above (``low``) or reach (``high``) the value.
CLAIMS: tuple[tuple[str, tuple[tuple[str, str, str, float], ...]], ...] = (
    (
        "stop is slower than slide (ratio interval above 1), both attention levels",
        (("full", "time_ratio", "low", 1.0), ("divided", "time_ratio", "low", 1.0)),
    ),
    (
        "the ratio reaches the paper's (interval reaches 1.86 full, 1.97 divided)",
        (
            ("full", "time_ratio", "high", 1.86),
            ("divided", "time_ratio", "high", 1.97),
        ),
    ),
    (
        "stop is at least 1.5 times slower (interval above 1.5), both levels",
        (("full", "time_ratio", "low", 1.5), ("divided", "time_ratio", "low", 1.5)),
    ),
    (
        "more collisions under stop, full attention (interval above 0)",
        (("full", "error_difference", "low", 0.0),),
    ),
    (
        "more errors under stop, divided attention (interval above 0)",
        (("divided", "error_difference", "low", 0.0),),
    ),
    (
        "... and with omit_while_stuck = 0",
        (("divided", "unstressed_error_difference", "low", 0.0),),
    ),
)


def holds(tests: tuple[tuple[str, str, str, float], ...], row: dict, k: int) -> bool:
    """True if replication ``k`` of ``row`` bears the claim out.

    A missing interval (too few participants) does not bear anything out.
    """
    for level, key, side, value in tests:
        ci = row[level][k].get(key + "_ci95")
        if ci is None:
            return False
        if side == "low" and not ci[0] > value:
            return False
        if side == "high" and not ci[1] >= value:
            return False
    return True


def survivors(rows: list[dict]) -> list[str]:
    """Each claim, and in how many rows (and replications) its interval holds."""
    n = len(rows)
    R = len(rows[0]["full"]) if rows else 1
    missing = sum(
        c.get("time_ratio_ci95") is None
        for r in rows
        for level in ("full", "divided")
        for c in r[level]
    )
    out = []
    for text, tests in CLAIMS:
        counts = [sum(holds(tests, r, k) for k in range(R)) for r in rows]
        if R > 1:
            out.append(
                f"- {text}: holds in {sum(counts)}/{n * R} runs (rows x "
                f"replications); in every replication of {counts.count(R)}/{n} "
                f"rows, in none of {counts.count(0)}/{n}"
            )
        else:
            out.append(f"- {text}: holds in {sum(counts)}/{n} rows")
    if missing:
        out.append(
            f"- {missing} estimates had no interval (too few participants) and "
            "count as not holding"
        )
    return out


def _spread(cs: list[dict], key: str, fmt: str) -> str:
    """Median of the replications' estimates, and their range."""
    values = [c[key] for c in cs if c.get(key) is not None]
    if not values:
        return "-"
    v = np.asarray(values)
    return f"{np.median(v):{fmt}} ({v.min():{fmt}} to {v.max():{fmt}})"


def _v(cs: list[dict], key: str, fmt: str) -> str:
    """One replication's estimate and interval."""
    c = cs[0]
    value = c.get(key)
    if value is None:
        return "-"
    ci = c.get(key + "_ci95")
    text = f"{value:{fmt}}"
    return text if ci is None else text + f" [{ci[0]:{fmt}}, {ci[1]:{fmt}}]"
