"""One thread at a time inside a controller's ``step``."""

from __future__ import annotations

import functools
from collections.abc import Callable
from typing import TYPE_CHECKING

from qpslide.controller.step import ControllerStep
from qpslide.errors import ConcurrentUseError

if TYPE_CHECKING:
    from qpslide.controller.sliding_controller import SlidingController


def exclusive(
    method: Callable[..., ControllerStep],
) -> Callable[..., ControllerStep]:
    """``method`` run by one thread at a time; a second one raises, never waits.

    A controller keeps state between ticks (its :class:`ProximityState`): two
    threads stepping it at once would mix their ticks, and waiting would hide
    that the commands of two threads interleave on one arm.
    """

    @functools.wraps(method)
    def one_thread(
        self: SlidingController, *args: object, **kwargs: object
    ) -> ControllerStep:
        lock = self._lock
        if not lock.acquire(False):
            raise ConcurrentUseError(
                "SlidingController",
                "step() was called while another thread is inside step() of "
                "the same controller: use one controller per thread (they may "
                "share the Scene and the Robot)",
            )
        try:
            return method(self, *args, **kwargs)
        finally:
            lock.release()

    return one_thread
