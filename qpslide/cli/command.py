"""The ``qpslide`` command: its parser and its entry point.

:func:`build_parser` gathers the subcommands' parsers; :func:`main` turns every
outcome into one line and an exit status.
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Callable, Sequence

from qpslide import __version__
from qpslide.cli.demo_command import _add_demo
from qpslide.cli.experiment_command import _add_experiment
from qpslide.cli.parsing import INTERRUPTED, _Formatter, _Parser
from qpslide.cli.solvers_command import _add_solvers
from qpslide.cli.view_command import _add_view
from qpslide.errors import QPSlideError

DESCRIPTION = """\
qpslide: shared control of a collaborative robot that slides along its
limitations instead of stopping: the user's end-effector velocity is projected
onto every limitation at once (obstacles, zones, joint limits, singularities).
Run "qpslide COMMAND --help" for what a command does and its options."""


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
