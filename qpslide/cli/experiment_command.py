"""``qpslide experiment``: the paper's user study, simulated.

Its options, their joint checks (:func:`_check_experiment`, before any work
starts), and the run: the table, the figures and the JSON, or with
``--sensitivity`` the sensitivity table, or with ``--view`` one trial replayed
in the 3-D viewer. Building the parser loads no robot stack (the choices are
listed here, the defaults read from modules that import no Pinocchio).
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable
from pathlib import Path
from typing import TextIO

from qpslide.cli.parsing import (
    MAX_SEED,
    _Formatter,
    _share,
    _whole_number,
    _writable_folder,
)
from qpslide.cli.view_command import _add_view_flag, view_trial

#: ``qpslide experiment --robot`` names (those of
#: :data:`qpslide.experiment.task.ROBOTS`, listed here so that building the
#: parser imports no Pinocchio; a test holds them to the module).
EXPERIMENT_ROBOTS = ("jaco3", "jaco6", "panda")
#: ``qpslide experiment --task`` names (the keys of
#: :data:`qpslide.experiment.task.TASKS`, listed here for the same reason; a test
#: holds them to the registry: a new task is added to both).
EXPERIMENT_TASKS = ("paper", "singularities", "moving")


def experiment(args: argparse.Namespace, out: TextIO | None = None) -> int:
    """Run the simulated experiment, print the table, write figures and JSON.

    With ``--sensitivity``, print the sensitivity table instead (no figures).

    Args:
        args: The parsed ``experiment`` options, already checked by
            :func:`_check_experiment`.
        out: Where to print the table (default: ``sys.stdout``).

    Returns:
        The exit status, 0.
    """
    w = (sys.stdout if out is None else out).write
    if args.sensitivity:
        return _sensitivity(args, w)
    if args.view:
        return view_trial(args, out)
    from qpslide.experiment import figures
    from qpslide.experiment.participants import Scaling
    from qpslide.experiment.runner import run_experiment, summarise, table, write_json
    from qpslide.experiment.task import TASKS

    operators = ("full", "divided") if args.operator == "all" else (args.operator,)
    conditions = tuple(args.condition) if args.condition else _conditions()
    task = TASKS[args.task](args.robot)
    results, paths = run_experiment(
        participants=args.participants,
        trials=args.trials,
        seed=args.seed,
        operators=operators,
        conditions=conditions,
        escape=args.escape,
        scaling=Scaling(omit_while_stuck=args.omit_while_stuck),
        progress=not args.quiet,
        task=task,
        replications=args.replications,
    )
    summary = summarise(results, args.seed, args.omit_while_stuck)
    w(
        f"Simulated experiment (operator models, not people): {args.robot}, task "
        f"{args.task!r}, {args.participants} participants x {args.replications} "
        f"replication(s), escape {args.escape!r}, omit_while_stuck "
        f"{args.omit_while_stuck:g}, seed {args.seed}\n\n" + table(summary) + "\n"
    )
    out_dir = Path(args.out)
    out_dir.mkdir(parents=True, exist_ok=True)
    written = [
        figures.save(
            figures.time_vs_errors(results, op), out_dir / f"time_vs_errors_{op}.png"
        )
        for op in operators
    ]
    written.append(
        figures.save(figures.top_view(task, paths), out_dir / "top_view.png")
    )
    if args.json:
        write_json(Path(args.json), results, summary)
        written.append(Path(args.json))
    w("\nwrote " + ", ".join(str(p) for p in written) + "\n")
    return 0


def _sensitivity(args: argparse.Namespace, w: Callable[[str], object]) -> int:
    """``experiment --sensitivity``: the table of stop against slide, row by row."""
    import json

    from qpslide.experiment.sensitivity import run_sensitivity, sensitivity_table
    from qpslide.experiment.task import TASKS

    rows = run_sensitivity(
        participants=args.participants,
        trials=args.trials,
        seed=args.seed,
        progress=not args.quiet,
        replications=args.replications,
        task=TASKS[args.task](args.robot),
        omit_while_stuck=args.omit_while_stuck,
    )
    w(
        "Sensitivity (operator models, not people): stop against slide, task "
        f"{args.task!r}, {args.participants} participants x {args.replications} "
        f"replication(s), omit_while_stuck {args.omit_while_stuck:g}, seed "
        f"{args.seed}\n\n" + sensitivity_table(rows) + "\n"
    )
    if args.json:
        Path(args.json).parent.mkdir(parents=True, exist_ok=True)
        run = {
            "task": args.task,
            "participants": args.participants,
            "trials": args.trials,
            "replications": args.replications,
            "seed": args.seed,
            "omit_while_stuck": args.omit_while_stuck,
        }
        Path(args.json).write_text(
            json.dumps({"run": run, "sensitivity": rows}, indent=1)
        )
        w(f"\nwrote {args.json}\n")
    return 0


def _escapes() -> tuple[str, ...]:
    from qpslide.experiment.participants import ESCAPE_CHOICES

    return ESCAPE_CHOICES


def _omit_while_stuck() -> float:
    from qpslide.experiment.participants import OMIT_WHILE_STUCK

    return OMIT_WHILE_STUCK


def _conditions() -> tuple[str, ...]:
    from qpslide.experiment.conditions import CONDITIONS

    return CONDITIONS


def _add_experiment(sub: argparse._SubParsersAction) -> None:
    parser = sub.add_parser(
        "experiment",
        help="the paper's user study, simulated (the main job)",
        description=(
            "Run the paper's experiment (Section VI) simulated on the 3-DOF JACO\n"
            "(--robot: or the 6-joint JACO, or the 7-joint Panda) and its task\n"
            "scene: simulated participants, each with its own drawn parameters,\n"
            "bring the end-effector through four way points with full\n"
            "and divided attention under each condition (stop, stop-scaled,\n"
            "slide, slide-damper, sequential, potential-field), in a\n"
            "counterbalanced order; with --replications, on R independent\n"
            "participant sets. Prints the table of times, collisions, errors\n"
            "and clearances with 95% bootstrap intervals and each condition\n"
            "against slide, paired\n"
            "by participant; writes the figures to --out and, with --json, every\n"
            "trial's metrics and its participant's parameters. The defaults take\n"
            "about two minutes of CPU on jaco3. These are results of a stated\n"
            "operator model, not of people."
        ),
        formatter_class=_Formatter,
    )
    parser.add_argument(
        "--participants",
        type=_whole_number("--participants", 1),
        default=13,
        metavar="N",
        help=(
            "simulated participants, each with its own drawn parameters; "
            "the paper had 13 (default: %(default)s)"
        ),
    )
    parser.add_argument(
        "--trials",
        type=_whole_number("--trials", 1),
        default=1,
        metavar="N",
        help=(
            "trials per participant, condition and attention level "
            "(default: %(default)s)"
        ),
    )
    parser.add_argument(
        "--seed",
        type=_whole_number("--seed", 0, MAX_SEED),
        default=0,
        metavar="S",
        help=(
            "seeds the participants and the trials: every random stream is "
            "spawned from numpy.random.SeedSequence(S), so no two seeds, "
            "replications or participants share one (default: %(default)s)"
        ),
    )
    parser.add_argument(
        "--replications",
        type=_whole_number("--replications", 1),
        default=1,
        metavar="R",
        help=(
            "independent participant sets (streams spawned from the seed); the "
            "tables then give the spread of every estimate over the R sets "
            "beside each set's intervals (default: %(default)s)"
        ),
    )
    parser.add_argument(
        "--omit-while-stuck",
        type=_share("--omit-while-stuck"),
        default=_omit_while_stuck(),
        metavar="P",
        help=(
            "extra probability of omitting a colour while the operator is "
            "getting unstuck (divided attention; an assumption read from the "
            "paper's text, reported at 0 too; written to the JSON) "
            "(default: %(default)s)"
        ),
    )
    parser.add_argument(
        "--escape",
        choices=_escapes(),
        default=None,
        help=(
            "how an operator gets out of a stop: a random detour, along what "
            "stopped the arm, informed (plans around the visible obstacles), or "
            "mixed: a third of the participants each (default: mixed)"
        ),
    )
    parser.add_argument(
        "--task",
        choices=EXPERIMENT_TASKS,
        default="paper",
        help=(
            "the way points: paper (the Fig. 6-like scene), singularities "
            "(way points over the base and beyond reach) or moving (the paper "
            "scene, and a box moved into the path from W3 to W4 at 0.1 m/s "
            "once the hand crosses W3, known to the controller only through a "
            "simulated 30 Hz depth camera's point cloud) (default: %(default)s)"
        ),
    )
    parser.add_argument(
        "--robot",
        choices=EXPERIMENT_ROBOTS,
        default="jaco3",
        help=(
            "the arm: jaco3 (the paper's 3 joints), jaco6 (the full JACO, in "
            "jaco3's base frame, the scene as is; two wrist self pairs that are "
            "always within detection replaced by a joint-5 range) or panda (the "
            "scene turned by +90 deg about z to face the Panda's +x; it starts "
            "with the elbow forward of the post); both driven in joint space, "
            "the least joint speed among the joint velocities giving the "
            "sliding velocity. Only --task paper, without --sensitivity or "
            "--view (default: %(default)s)"
        ),
    )
    parser.add_argument(
        "--sensitivity",
        action="store_true",
        help=(
            "print instead the stop/slide time ratio and error difference under "
            "each escape and operator parameter: 10 reruns of stop and slide "
            "(each --replications times), about 10 minutes of CPU per "
            "replication with 13 participants; honours --task, --replications, "
            "--omit-while-stuck and --json, and refuses --condition, "
            "--operator, --escape and --out (its rows set them)"
        ),
    )
    parser.add_argument(
        "--operator",
        choices=("full", "divided", "all"),
        default=None,
        help="operator model: full or divided attention, or both (default: all)",
    )
    parser.add_argument(
        "--condition",
        action="append",
        choices=_conditions(),
        metavar="NAME",
        help=(
            "a condition to run, repeatable, each once: "
            + ", ".join(_conditions())
            + " (default: all of them)"
        ),
    )
    parser.add_argument(
        "--out",
        default=None,
        metavar="DIR",
        help="folder for the figures, created if missing (default: qpslide-out)",
    )
    parser.add_argument(
        "--json",
        default=None,
        metavar="PATH",
        help="also write every trial's metrics and the summary to this file",
    )
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    _add_view_flag(parser)
    parser.set_defaults(run=experiment, check=lambda a: _check_experiment(parser, a))


def _check_experiment(
    parser: argparse.ArgumentParser, args: argparse.Namespace
) -> None:
    """Everything the run will need, checked before it starts."""
    if args.robot != "jaco3":
        for wanted, flag in (
            (args.task != "paper", f"--task {args.task}"),
            (args.sensitivity, "--sensitivity"),
            (args.view, "--view"),
        ):
            if wanted:
                parser.error(
                    f"--robot {args.robot} runs --task paper only, without "
                    f"--sensitivity or --view; {flag} is jaco3's (drop --robot)"
                )
    if args.sensitivity:
        given = [
            flag
            for flag, value in (
                ("--condition", args.condition),
                ("--operator", args.operator),
                ("--escape", args.escape),
                ("--out", args.out),
                ("--view", True if args.view else None),
            )
            if value is not None
        ]
        if given:
            parser.error(
                f"--sensitivity cannot honour {', '.join(given)}: its rows run "
                "stop and slide, both attention levels, each row's escape, and "
                "draw no figures or views; drop it or drop --sensitivity"
            )
    if args.view and args.replications != 1:
        parser.error(
            f"--view replays one trial; --replications {args.replications} would "
            "not be shown: drop --replications"
        )
    twice = sorted({c for c in args.condition or () if args.condition.count(c) > 1})
    if twice:
        parser.error(
            f"--condition {', '.join(twice)} given more than once: name each "
            "condition once"
        )
    args.escape = "mixed" if args.escape is None else args.escape
    args.operator = "all" if args.operator is None else args.operator
    args.out = "qpslide-out" if args.out is None else args.out
    _writable_folder(parser, "--out", Path(args.out))
    if args.json is not None:
        path = Path(args.json)
        if path.is_dir():
            parser.error(f"--json {path}: is a folder; give a file name")
        if not args.json or path.name in ("", ".", ".."):
            parser.error(f"--json {args.json!r}: give a file name")
        _writable_folder(parser, "--json", path.parent, of=path)
