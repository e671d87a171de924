"""The one interface every limitation answers.

The contract it keeps (rows, signs, units, vanishing normals) is written in
:mod:`qpslide.limitations`.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

from qpslide.limitations.rows import Rows
from qpslide.limitations.tick_input import TickInput


@runtime_checkable
class Limitation(Protocol):
    """Anything that turns a tick's input into end-effector rows."""

    def rows(self, tick: TickInput) -> Rows:
        """The rows of this limitation for this tick (the contract above)."""
        ...


__all__ = ["Limitation"]
