"""The ``qpslide`` command: ``qpslide demo`` and ``qpslide solvers``."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

import numpy as np

from qpslide.experiment.conditions import CONDITIONS
from qpslide.experiment.participants import ESCAPE_CHOICES
from qpslide.halfspaces import HalfSpaces
from qpslide.methods.qp import installed_solvers
from qpslide.methods.sequential import sequential_rule
from qpslide.sliding import solve

#: The paper's Fig. 3/4 set-up: two planes meeting along z, v_u toward both.
FIG_NORMALS = np.array([[1.0, 0.0, 0.0], [-1.0, 1.0, 0.0]])
FIG_V_USER = np.array([-1.0, -2.0, 0.5])


def _fmt(v: np.ndarray) -> str:
    return "(" + ", ".join(f"{x:+.4f}" for x in v) + ")"


def demo(out: object = sys.stdout) -> int:
    """Print the paper's Fig. 3 and Fig. 4 cases solved by every method."""
    problem = HalfSpaces(FIG_NORMALS, labels=["plane 1", "plane 2"])
    w = out.write  # type: ignore[attr-defined]
    w("qpslide demo: two limitation planes through the origin, normals\n")
    w(f"  a1 = {_fmt(FIG_NORMALS[0])}, a2 = {_fmt(FIG_NORMALS[1])}\n")
    w(f"  user's velocity v_u = {_fmt(FIG_V_USER)}, going toward both\n\n")
    seq = sequential_rule(problem.unit_normals, problem.unit_offsets, FIG_V_USER)
    w("Fig. 3, limitations processed one after the other:\n")
    w(
        f"  v = {_fmt(seq)}; slack on plane 1 = {problem.slack(seq)[0]:+.4f}"
        " (negative: it trespasses plane 1)\n\n"
    )
    w("Fig. 4, all limitations at once (slides along the intersection line):\n")
    for method, solver in [("enumeration", None), ("paper", None)] + [
        ("qp", s) for s in installed_solvers()
    ]:
        r = solve(problem, FIG_V_USER, method=method, solver=solver)
        name = method if solver is None else f"qp/{solver}"
        w(
            f"  {name:<14} v = {_fmt(r.velocity)}  "
            f"active: {', '.join(r.active_labels)}\n"
        )
    a2 = np.array([[1.0, 0.0, 0.0], [1.0, 1.0, 0.0]])
    v_u = np.array([-1.0, 0.5, 1.0])
    exact = solve(HalfSpaces(a2), v_u).velocity
    paper = solve(HalfSpaces(a2), v_u, method="paper").velocity
    w("\nWhere the paper's literal rule is not the projection (NOTES.md):\n")
    w(f"  a1 = (1,0,0), a2 = (1,1,0)/sqrt2, v_u = {_fmt(v_u)}\n")
    w(
        f"  exact {_fmt(exact)} |v| = {np.linalg.norm(exact):.4f}; paper's sum "
        f"{_fmt(paper)} |v| = {np.linalg.norm(paper):.4f} > |v_u| = "
        f"{np.linalg.norm(v_u):.4f}\n"
    )
    return 0


def solvers(out: object = sys.stdout) -> int:
    """Print the QP backends usable on this machine."""
    out.write("installed QP solvers: " + ", ".join(installed_solvers()) + "\n")  # type: ignore[attr-defined]
    return 0


def experiment(args: argparse.Namespace, out: object = sys.stdout) -> int:
    """Run the simulated experiment, print the table, write figures and JSON."""
    from pathlib import Path

    from qpslide.experiment import figures
    from qpslide.experiment.runner import run_experiment, summarise, table, write_json
    from qpslide.experiment.task import TASKS

    w = out.write  # type: ignore[attr-defined]
    if args.sensitivity:
        from qpslide.experiment.sensitivity import run_sensitivity, sensitivity_table

        rows = run_sensitivity(
            participants=args.participants,
            trials=args.trials,
            seed=args.seed,
            progress=not args.quiet,
        )
        w(
            "Sensitivity (operator models, not people): stop against slide, "
            f"{args.participants} participants, seed {args.seed}\n\n"
            + sensitivity_table(rows)
            + "\n"
        )
        if args.json:
            import json

            Path(args.json).parent.mkdir(parents=True, exist_ok=True)
            Path(args.json).write_text(json.dumps({"sensitivity": rows}, indent=1))
            w(f"\nwrote {args.json}\n")
        return 0
    operators = ("full", "divided") if args.operator == "all" else (args.operator,)
    conditions = tuple(args.condition) if args.condition else CONDITIONS
    task = TASKS[args.task]()
    results, paths = run_experiment(
        participants=args.participants,
        trials=args.trials,
        seed=args.seed,
        operators=operators,
        conditions=conditions,
        escape=args.escape,
        progress=not args.quiet,
        task=task,
    )
    summary = summarise(results, args.seed)
    w(
        "Simulated experiment (operator models, not people): jaco3, task "
        f"{args.task!r}, {args.participants} participants, escape {args.escape!r}, "
        f"seed {args.seed}\n\n" + table(summary) + "\n"
    )
    out_dir = Path(args.out)
    out_dir.mkdir(parents=True, exist_ok=True)
    written = [
        figures.time_vs_errors(results, op, out_dir / f"time_vs_errors_{op}.png")
        for op in operators
    ]
    written.append(figures.top_view(task, paths, out_dir / "top_view.png"))
    if args.json:
        write_json(Path(args.json), results, summary)
        written.append(Path(args.json))
    w("\nwrote " + ", ".join(str(p) for p in written) + "\n")
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``qpslide`` command."""
    parser = argparse.ArgumentParser(prog="qpslide", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    sub.add_parser("demo", help="the paper's Fig. 3 and Fig. 4 cases, solved")
    sub.add_parser("solvers", help="list the installed QP backends")
    exp = sub.add_parser(
        "experiment", help="the paper's experiment, simulated (main job)"
    )
    exp.add_argument(
        "--participants",
        type=_positive_int,
        default=13,
        help="simulated participants, each with its own drawn parameters "
        "(default 13, as in the paper)",
    )
    exp.add_argument(
        "--trials",
        type=_positive_int,
        default=1,
        help="trials per participant, condition and attention level (default 1)",
    )
    exp.add_argument(
        "--escape",
        choices=ESCAPE_CHOICES,
        default="mixed",
        help="how an operator gets out of a stop: random detour, along what "
        "stopped it, informed (plans around the visible obstacles), or mixed "
        "(a third of the participants each; default)",
    )
    exp.add_argument(
        "--task",
        choices=("paper", "singularities"),
        default="paper",
        help="the way points: 'paper' (the Fig. 6-like scene) or 'singularities' "
        "(way points over the base and at full reach)",
    )
    exp.add_argument(
        "--sensitivity",
        action="store_true",
        help="instead of the table, the stop/slide ratio and error difference "
        "under each escape and operator parameter (10 reruns of stop and slide; "
        "about 10 minutes of CPU with 13 participants, longer on a busy machine)",
    )
    exp.add_argument("--seed", type=int, default=0, help="seed of the first trial")
    exp.add_argument("--operator", choices=("full", "divided", "all"), default="all")
    exp.add_argument(
        "--condition",
        action="append",
        choices=CONDITIONS,
        help="a condition to run (repeatable; default: all)",
    )
    exp.add_argument("--out", default="qpslide-out", help="folder for the figures")
    exp.add_argument("--json", default=None, help="write the trials and summary here")
    exp.add_argument("--quiet", action="store_true", help="no progress bar")
    args = parser.parse_args(argv)
    if args.command == "experiment":
        return experiment(args)
    return {"demo": demo, "solvers": solvers}[args.command]()


def _positive_int(text: str) -> int:
    value = int(text)
    if value < 1:
        raise argparse.ArgumentTypeError("must be >= 1")
    return value


if __name__ == "__main__":
    sys.exit(main())
