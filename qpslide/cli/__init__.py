"""The qpslide command line: qpslide experiment | demo | solvers | view.

Every argument is checked before any work starts (numbers in range, names known,
output paths writable); a mistake is answered with one line on stderr and exit
status 2, Ctrl-C with one line and status 130, a failure while working (a file
that cannot be written after all, a solver error) with one line and status 1.

Each subcommand is one ``_add_<name>`` function that builds its parser and sets
the defaults ``run`` (the work, called with the parsed arguments) and, if needed,
``check`` (checks that need several options or the file system, called with the
parsed arguments before ``run``; they end in the subcommand parser's
``error``); :data:`SUBCOMMANDS` lists them in the order ``--help`` shows them.

The package, one module a concept:

* :mod:`~qpslide.cli.command` - :func:`build_parser` and :func:`main`, the
  command itself;
* :mod:`~qpslide.cli.parsing` - the help layout, the one-line errors, the
  argument types and checks the subcommands share;
* :mod:`~qpslide.cli.experiment_command` - ``qpslide experiment``;
* :mod:`~qpslide.cli.demo_command` - ``qpslide demo``;
* :mod:`~qpslide.cli.solvers_command` - ``qpslide solvers``;
* :mod:`~qpslide.cli.view_command` - ``qpslide view`` and ``experiment --view``.
"""

from qpslide.cli.command import DESCRIPTION, SUBCOMMANDS, build_parser, main
from qpslide.cli.demo_command import FIG_NORMALS, FIG_V_USER, demo
from qpslide.cli.experiment_command import (
    EXPERIMENT_ROBOTS,
    EXPERIMENT_TASKS,
    experiment,
)
from qpslide.cli.parsing import INTERRUPTED, MAX_SEED, USAGE_ERROR
from qpslide.cli.solvers_command import solvers
from qpslide.cli.view_command import VIEW_ROBOTS, VIEW_SCENES, view, view_trial

__all__ = [
    "DESCRIPTION",
    "EXPERIMENT_ROBOTS",
    "EXPERIMENT_TASKS",
    "FIG_NORMALS",
    "FIG_V_USER",
    "INTERRUPTED",
    "MAX_SEED",
    "SUBCOMMANDS",
    "USAGE_ERROR",
    "VIEW_ROBOTS",
    "VIEW_SCENES",
    "build_parser",
    "demo",
    "experiment",
    "main",
    "solvers",
    "view",
    "view_trial",
]
