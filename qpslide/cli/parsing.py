"""What every ``qpslide`` parser is built of: layout, errors, argument types.

The help layout, the one-line errors, and the argument types and checks shared
by the subcommands.

A mistake is answered with one line, ``prog: error: message (see 'prog --help')``,
and exit status :data:`USAGE_ERROR` (argparse's 2).
"""

from __future__ import annotations

import argparse
import os
import tempfile
from collections.abc import Callable
from pathlib import Path

#: Largest ``--seed`` (seeds are numpy's, non-negative; 32 bits kept portable).
MAX_SEED = 2**32 - 1
#: Exit status of a user's mistake (argparse's), of an interrupt (128 + SIGINT).
USAGE_ERROR, INTERRUPTED = 2, 130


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
