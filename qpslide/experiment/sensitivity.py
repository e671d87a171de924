"""How much of the stop/slide effect survives other operators (``--sensitivity``).

Each row reruns ``stop`` and ``slide`` (both attention levels, the same
participants and seeds) with one escape habit or one operator parameter changed
(:class:`~qpslide.experiment.participants.Scaling`), and reports the
stop/slide time ratio and the error difference with their bootstrap intervals,
beside the paper's. The divided-attention error difference is also given with
``omit_while_stuck`` = 0 (the same trials, see
:mod:`qpslide.experiment.operator`). Below the table, each claim says in how
many rows it holds.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence

from qpslide.experiment.participants import Scaling
from qpslide.experiment.runner import PAPER, run_experiment, summarise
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

    Returns:
        One dict per row: ``label``, ``escape``, ``full`` and ``divided`` (the
        :func:`~qpslide.experiment.stats.compare` dicts of stop against slide)
        and ``stop_timed_out`` / ``stop_trials``.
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
            scaling=scaling,
            progress=progress,
            time_out=time_out,
        )
        summary = summarise(results, seed)
        stops = [r for r in results if r.condition == "stop"]
        out.append(
            {
                "label": label,
                "escape": escape,
                "full": summary["comparisons"]["full"]["stop"],
                "divided": summary["comparisons"]["divided"]["stop"],
                "stop_timed_out": sum(r.timed_out for r in stops),
                "stop_trials": len(stops),
            }
        )
    return out


def sensitivity_table(rows: list[dict]) -> str:
    """The rows as a Markdown table, the paper's first, then what survives."""
    lines = [
        "| operator | time ratio, full [95% CI] | time ratio, divided |"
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
    for r in rows:
        full, div = r["full"], r["divided"]
        lines.append(
            f"| {r['label']} | {_v(full, 'time_ratio', '.2f')} | "
            f"{_v(div, 'time_ratio', '.2f')} | "
            f"{_v(full, 'error_difference', '+.1f')} | "
            f"{_v(div, 'error_difference', '+.1f')} | "
            f"{_v(div, 'unstressed_error_difference', '+.1f')} | "
            f"{r['stop_timed_out']}/{r['stop_trials']} |"
        )
    lines.append("")
    lines.extend(survivors(rows))
    return "\n".join(lines)


def survivors(rows: list[dict]) -> list[str]:
    """Each claim, and in how many rows its 95 % interval bears it out."""
    n = len(rows)

    def low(c: dict, key: str) -> float:
        ci = c.get(key + "_ci95")
        return -float("inf") if ci is None else ci[0]

    def high(c: dict, key: str) -> float:
        ci = c.get(key + "_ci95")
        return float("inf") if ci is None else ci[1]

    claims = [
        (
            "stop is slower than slide (ratio interval above 1), both attention levels",
            lambda r: (
                low(r["full"], "time_ratio") > 1 and low(r["divided"], "time_ratio") > 1
            ),
        ),
        (
            "the ratio reaches the paper's (interval reaches 1.86 full, 1.97 divided)",
            lambda r: (
                high(r["full"], "time_ratio") >= 1.86
                and high(r["divided"], "time_ratio") >= 1.97
            ),
        ),
        (
            "stop is at least 1.5 times slower (interval above 1.5), both levels",
            lambda r: (
                low(r["full"], "time_ratio") > 1.5
                and low(r["divided"], "time_ratio") > 1.5
            ),
        ),
        (
            "more collisions under stop, full attention (interval above 0)",
            lambda r: low(r["full"], "error_difference") > 0,
        ),
        (
            "more errors under stop, divided attention (interval above 0)",
            lambda r: low(r["divided"], "error_difference") > 0,
        ),
        (
            "... and with omit_while_stuck = 0",
            lambda r: low(r["divided"], "unstressed_error_difference") > 0,
        ),
    ]
    return [
        f"- {text}: holds in {sum(map(test, rows))}/{n} rows" for text, test in claims
    ]


def _v(c: dict, key: str, fmt: str) -> str:
    value = c.get(key)
    if value is None:
        return "-"
    ci = c.get(key + "_ci95")
    text = f"{value:{fmt}}"
    return text if ci is None else text + f" [{ci[0]:{fmt}}, {ci[1]:{fmt}}]"
