"""The experiment's summary as text: the tables and the comparisons in words.

:func:`table` renders a :func:`~qpslide.experiment.summary.summarise` result:
one row per attention level and condition (means [95 % CI]), then each
condition against ``slide`` in words; with several replications, the range over
the replications beside each replication's estimate and interval.
"""

from __future__ import annotations

import numpy as np

from qpslide.experiment.summary import PAPER
from qpslide.experiment.trial import TIME_OUT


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
