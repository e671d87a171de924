"""``qpslide solvers``: the QP backends usable on this machine."""

from __future__ import annotations

import argparse
import sys
from typing import TextIO

from qpslide.cli.parsing import _Formatter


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
