"""The qpslide command line: qpslide experiment | demo | solvers.

Every argument is checked before any work starts (numbers in range, names known,
output paths writable); a mistake is answered with one line on stderr and exit
status 2, Ctrl-C with one line and status 130, a failure while working (a file
that cannot be written after all, a solver error) with one line and status 1.

Each subcommand is one ``_add_<name>`` function that builds its parser and sets
the defaults ``run`` (the work, called with the parsed arguments) and, if needed,
``check`` (checks that need several options or the file system, called with the
parsed arguments before ``run``; they end in the subcommand parser's
``error``); :data:`SUBCOMMANDS` lists them in the order ``--help`` shows them.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TextIO

from qpslide import __version__
from qpslide.errors import QPSlideError

#: The paper's Fig. 3/4 set-up: two planes meeting along z, v_u toward both.
FIG_NORMALS = ((1.0, 0.0, 0.0), (-1.0, 1.0, 0.0))
FIG_V_USER = (-1.0, -2.0, 0.5)
#: Largest ``--seed`` (seeds are numpy's, non-negative; 32 bits kept portable).
MAX_SEED = 2**32 - 1
#: Exit status of a user's mistake (argparse's), of an interrupt (128 + SIGINT).
USAGE_ERROR, INTERRUPTED = 2, 130

DESCRIPTION = """\
qpslide: shared control of a collaborative robot that slides along its
limitations instead of stopping: the user's end-effector velocity is projected
onto every limitation at once (obstacles, zones, joint limits, singularities).
Run "qpslide COMMAND --help" for what a command does and its options."""


class _Formatter(argparse.RawDescriptionHelpFormatter):
    """Descriptions kept as written, a wide option column, commands one a line."""

    def __init__(self, prog: str) -> None:
        super().__init__(prog, max_help_position=30)

    def _format_action(self, action: argparse.Action) -> str:
        text = super()._format_action(action)
        if isinstance(action, argparse._SubParsersAction):  # drop "COMMAND" line
            text = text.split("\n", 1)[1]
        return text

    def _iter_indented_subactions(self, action: argparse.Action):  # type: ignore[no-untyped-def]
        # the commands at the options' indent (argparse measures them there)
        yield from getattr(action, "_get_subactions", list)()


class _Parser(argparse.ArgumentParser):
    """An argument parser whose errors are one line: ``prog: error: message``."""

    def error(self, message: str) -> None:  # type: ignore[override]
        """Print ``message`` on one line and exit with status 2."""
        self.exit(
            USAGE_ERROR,
            f"{self.prog}: error: {message} (see '{self.prog} --help')\n",
        )


# --- demo ---------------------------------------------------------------------


def _fmt(v: Sequence[float]) -> str:
    return "(" + ", ".join(f"{x:+.4f}" for x in v) + ")"


def demo(out: TextIO | None = None) -> int:
    """Print the paper's Fig. 3 and Fig. 4 cases solved by every method.

    Args:
        out: Where to print (default: ``sys.stdout``).

    Returns:
        The exit status, 0.
    """
    import numpy as np

    from qpslide.halfspaces import HalfSpaces
    from qpslide.methods.qp import installed_solvers
    from qpslide.methods.sequential import sequential_rule
    from qpslide.sliding import solve

    problem = HalfSpaces(FIG_NORMALS, labels=["plane 1", "plane 2"])
    v_user = np.array(FIG_V_USER)
    w = (sys.stdout if out is None else out).write
    w("qpslide demo: two limitation planes through the origin, normals\n")
    w(f"  a1 = {_fmt(FIG_NORMALS[0])}, a2 = {_fmt(FIG_NORMALS[1])}\n")
    w(f"  user's velocity v_u = {_fmt(FIG_V_USER)}, going toward both\n\n")
    seq = sequential_rule(problem.unit_normals, problem.unit_offsets, v_user)
    w("Fig. 3, limitations processed one after the other:\n")
    w(
        f"  v = {_fmt(seq)}; slack on plane 1 = {problem.slack(seq)[0]:+.4f}"
        " (negative: it trespasses plane 1)\n\n"
    )
    w("Fig. 4, all limitations at once (slides along the intersection line):\n")
    for method, solver in [("enumeration", None), ("paper", None)] + [
        ("qp", s) for s in installed_solvers()
    ]:
        r = solve(problem, v_user, method=method, solver=solver)
        name = method if solver is None else f"qp/{solver}"
        w(
            f"  {name:<14} v = {_fmt(r.velocity)}  "
            f"active: {', '.join(r.active_labels)}\n"
        )
    a2 = np.array([[1.0, 0.0, 0.0], [1.0, 1.0, 0.0]])
    v_u = np.array([-1.0, 0.5, 1.0])
    exact = solve(HalfSpaces(a2), v_u).velocity
    paper = solve(HalfSpaces(a2), v_u, method="paper").velocity
    w(
        "\nWhere the paper's literal rule (method='paper': the sum of the "
        "surviving\nprojections) is not the projection: both rows active, the "
        "plane and the line\nprojections both survive, and their sum is faster "
        "than the user asked:\n"
    )
    w(f"  a1 = (1,0,0), a2 = (1,1,0)/sqrt2, v_u = {_fmt(v_u)}\n")
    w(
        f"  exact {_fmt(exact)} |v| = {np.linalg.norm(exact):.4f}; paper's sum "
        f"{_fmt(paper)} |v| = {np.linalg.norm(paper):.4f} > |v_u| = "
        f"{np.linalg.norm(v_u):.4f}\n"
    )
    return 0


def _add_demo(sub: argparse._SubParsersAction) -> None:
    parser = sub.add_parser(
        "demo",
        help="the paper's Fig. 3 and Fig. 4 cases, solved by every method",
        description=(
            "Solve the paper's Fig. 3 and Fig. 4 cases (two limitation planes, the\n"
            "user's velocity toward both) by the sequential rule, the exact\n"
            "enumeration, the paper's literal rule and every installed QP backend,\n"
            "and show a case where the paper's literal rule is faster than asked."
        ),
        formatter_class=_Formatter,
    )
    parser.set_defaults(run=lambda args: demo())


# --- solvers ------------------------------------------------------------------


def solvers(out: TextIO | None = None) -> int:
    """Print the QP backends usable on this machine (on ``out``, or stdout)."""
    from qpslide.methods.qp import installed_solvers

    (sys.stdout if out is None else out).write(
        "installed QP solvers: " + ", ".join(installed_solvers()) + "\n"
    )
    return 0


def _add_solvers(sub: argparse._SubParsersAction) -> None:
    parser = sub.add_parser(
        "solvers",
        help="list the QP backends usable on this machine",
        description=(
            "List the QP backends usable with method='qp' on this machine: the\n"
            "native paths first (daqp, osqp, proxqp, quadprog), then the other\n"
            "solvers qpsolvers finds. More: pip install 'qpslide[solvers]'."
        ),
        formatter_class=_Formatter,
    )
    parser.set_defaults(run=lambda args: solvers())


# --- experiment ---------------------------------------------------------------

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


def _share(option: str) -> Callable[[str], float]:
    """An argparse ``type``: a probability in [0, 1]."""

    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(
                f"expected a number in [0, 1], got {text!r}"
            ) from None
        if not 0.0 <= value <= 1.0:
            raise argparse.ArgumentTypeError(f"must be in [0, 1], got {value:g}")
        return value

    parse.__name__ = option
    return parse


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


def _writable_folder(
    parser: argparse.ArgumentParser, option: str, folder: Path, of: Path | None = None
) -> None:
    """Exit with a usage error unless ``folder`` exists or can be made, writable.

    Nothing is left behind: the check creates and removes a temporary folder in
    the nearest existing ancestor (or in ``folder`` itself if it exists).
    """
    shown = of if of is not None else folder
    existing = folder
    while not existing.exists():
        if existing.is_symlink():  # a dangling link: mkdir would fail on it
            parser.error(f"{option} {shown}: {existing} is a broken symbolic link")
        existing = existing.parent
    if not existing.is_dir():
        what = "is a file" if existing == folder else f"{existing} is a file"
        parser.error(f"{option} {shown}: {what}, not a folder")
    try:
        probe = tempfile.mkdtemp(prefix=".qpslide-check-", dir=existing)
    except OSError as err:
        parser.error(f"{option} {shown}: cannot write in {existing} ({_why(err)})")
    os.rmdir(probe)


def _why(err: OSError) -> str:
    return err.strerror or type(err).__name__


def _whole_number(
    option: str, lowest: int, highest: int | None = None
) -> Callable[[str], int]:
    """An argparse ``type``: a whole number in ``[lowest, highest]``."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(
                f"expected a whole number, got {text!r}"
            ) from None
        if value < lowest or (highest is not None and value > highest):
            bound = f">= {lowest}" if highest is None else f"in [{lowest}, {highest}]"
            raise argparse.ArgumentTypeError(f"must be {bound}, got {value}")
        return value

    parse.__name__ = option  # argparse names the type in some messages
    return parse


# --- the 3-D viewer: `qpslide view` and `qpslide experiment --view` -----------


#: ``qpslide view --robot`` names (those of :mod:`qpslide.robots`) and
#: ``--scene`` names (:data:`qpslide.viewer.app.SCENES`). Listed here so that
#: building the parser imports no Pinocchio (the tests hold them to the modules).
VIEW_ROBOTS = ("jaco3", "jaco6", "ur5", "panda")
VIEW_SCENES = ("experiment", "demo", "wall", "moving", "none")


def _add_view(sub: argparse._SubParsersAction) -> None:
    parser = sub.add_parser(
        "view",
        help="a live 3-D view in the browser: drive the hand, watch it slide",
        description=(
            "Serve a page (the viewer extra: pip install 'qpslide[viewer]') showing\n"
            "the robot, its capsules and the scene, with the controller running\n"
            "live at 100 Hz: the page's direction buttons or drag handle, speed\n"
            "slider, activation and reset drive the user's velocity. Ctrl-C stops."
        ),
        formatter_class=_Formatter,
    )
    parser.add_argument(
        "--robot",
        choices=VIEW_ROBOTS,
        default="jaco3",
        help="the robot (default: %(default)s)",
    )
    parser.add_argument(
        "--scene",
        choices=VIEW_SCENES,
        default=None,
        help="the experiment's task or the README's block (both around the "
        "JACO: jaco3, jaco6), a wall in front of the robot's hand, a box coming "
        "at the hand and a crate seen by a simulated depth camera (moving), or "
        "nothing (default: experiment for the JACO arms, wall for the others)",
    )
    parser.add_argument(
        "--port",
        type=_whole_number("--port", 0, 65535),
        default=8080,
        metavar="N",
        help="TCP port of the page, 0 for any free one (default: %(default)s)",
    )
    parser.set_defaults(run=view)


def _add_view_flag(parser: argparse.ArgumentParser) -> None:
    """``experiment``'s ``--view`` and ``--port``."""
    parser.add_argument(
        "--view",
        action="store_true",
        help="instead, replay one trial in the 3-D viewer: the first --condition "
        "(default slide), --operator full unless divided, --seed",
    )
    parser.add_argument(
        "--port",
        type=_whole_number("--port", 0, 65535),
        default=8080,
        metavar="N",
        help="the viewer's TCP port with --view (default: %(default)s)",
    )


def view(args: argparse.Namespace, out: TextIO | None = None) -> int:
    """Serve the live 3-D view until Ctrl-C."""
    from qpslide.viewer.app import serve_live

    return serve_live(args.robot, args.scene, args.port, out or sys.stdout)


def view_trial(args: argparse.Namespace, out: TextIO | None = None) -> int:
    """Replay one trial of the experiment in the 3-D viewer until Ctrl-C."""
    from qpslide.viewer.app import serve_trial

    condition = args.condition[0] if args.condition else "slide"
    operator = "full" if args.operator == "all" else args.operator
    return serve_trial(condition, operator, args.seed, args.port, out or sys.stdout)


# --- the command --------------------------------------------------------------

#: The subcommands, in the order of ``qpslide --help``.
SUBCOMMANDS: tuple[Callable[[argparse._SubParsersAction], None], ...] = (
    _add_experiment,
    _add_demo,
    _add_solvers,
    _add_view,
)


def build_parser() -> argparse.ArgumentParser:
    """The ``qpslide`` parser with every subcommand of :data:`SUBCOMMANDS`."""
    parser = _Parser(
        prog="qpslide", description=DESCRIPTION, formatter_class=_Formatter
    )
    parser.add_argument("--version", action="version", version=f"qpslide {__version__}")
    sub = parser.add_subparsers(
        dest="command", required=True, metavar="COMMAND", title="commands"
    )
    for add in SUBCOMMANDS:
        add(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``qpslide`` command; returns the exit status."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
        check = getattr(args, "check", None)
        if check is not None:
            check(args)
        return args.run(args)
    except KeyboardInterrupt:
        sys.stderr.write(
            ("\n" if sys.stderr.isatty() else "") + "qpslide: interrupted\n"
        )
        return INTERRUPTED
    except BrokenPipeError:  # stdout closed early (| head): stop quietly
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 1
    except (QPSlideError, OSError) as err:
        sys.stderr.write(f"qpslide: error: {err}\n")
        return 1


if __name__ == "__main__":
    sys.exit(main())
