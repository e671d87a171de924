"""The page's server: viser, its port, its initial camera.

viser found (or a clear error), quiet while it starts and stops, on a checked
port, and the initial camera placed for the robot's hand.
"""

from __future__ import annotations

import contextlib
import io
from collections.abc import Sequence

import numpy as np

from qpslide.errors import InvalidInputError, QPSlideError

#: The initial camera's position and the point it looks at, as coordinates
#: (out, side, up) [m] in the hand's frame at home: ``out`` the horizontal
#: direction from the base's z axis to the hand's point, ``side = z x out``,
#: ``up = z``, from the base origin. For the JACO (facing -y) this is the
#: position (1.35, 0.57, 1.15) looking at (0.01, -0.35, 0.3) in its base frame.
CAMERA = ((-0.55, 1.35, 1.15), (0.35, 0.0, 0.3))


class ViewerNotInstalledError(QPSlideError, ImportError):
    """viser (the viewer's web server) is not installed."""

    def __init__(self, error: ImportError) -> None:
        super().__init__(
            f"the viewer needs viser ({error}); install it with "
            "`python3 -m pip install 'qpslide[viewer]'`"
        )


def _viser():  # type: ignore[no-untyped-def]
    try:
        import viser
    except ImportError as error:
        raise ViewerNotInstalledError(error) from error
    return viser


@contextlib.contextmanager
def _silent():  # type: ignore[no-untyped-def]
    """Mute what viser prints (through rich, also in Jupyter) while it runs."""
    import rich

    console = rich.get_console()
    quiet, console.quiet = console.quiet, True
    try:
        with contextlib.redirect_stdout(io.StringIO()):
            yield
    finally:
        console.quiet = quiet


def _port(port: object) -> int:
    if isinstance(port, bool) or not isinstance(port, int | np.integer):
        raise InvalidInputError("port", f"expected a whole number, got {port!r}")
    if not 0 <= port <= 65535:
        raise InvalidInputError(
            "port", f"expected 0 (any free port) ... 65535, got {port}"
        )
    return int(port)


def camera_pose(hand: Sequence[float]) -> tuple[np.ndarray, np.ndarray]:
    """The initial camera (position, look-at) [m] of :data:`CAMERA` for a hand.

    Args:
        hand: The hand's point at home, base frame, shape (3,) [m].

    Returns:
        The camera's position and the point it looks at, base frame, (3,) each.
    """
    out = np.array([hand[0], hand[1], 0.0])
    norm = float(np.linalg.norm(out))
    out = out / norm if norm > 1e-9 else np.array([0.0, -1.0, 0.0])
    frame = np.column_stack([out, np.cross([0.0, 0.0, 1.0], out), [0.0, 0.0, 1.0]])
    position, look_at = (frame @ np.asarray(c, dtype=float) for c in CAMERA)
    return position, look_at
