"""``qpslide view`` and ``qpslide experiment --view``: the 3-D viewer's commands.

``view`` serves the live view, ``experiment --view`` replays one trial in it:
their options, and the calls into :mod:`qpslide.viewer.app`.
"""

from __future__ import annotations

import argparse
import sys
from typing import TextIO

from qpslide.cli.parsing import _Formatter, _whole_number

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
