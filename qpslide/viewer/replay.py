r"""Play recorded configurations in a :class:`~qpslide.viewer.Viewer`.

:func:`replay` shows a sequence of configurations (and, when they were kept, the
:class:`~qpslide.controller.ControllerStep` of each), paced at the recording's
tick. :func:`configurations_from_path` recovers the configurations of a
recorded end-effector path (what a trial of the simulated experiment records),
and :func:`replay_trial` runs one trial of the experiment and returns what
:func:`replay` needs.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Sequence

import numpy as np

from qpslide.controller import ControllerStep
from qpslide.errors import InvalidInputError, QPSlideError
from qpslide.robot import Robot
from qpslide.viewer.viewer import Viewer

#: Largest accepted end-effector error of a recovered configuration [m].
PATH_TOLERANCE = 1e-6


class PathNotReachedError(QPSlideError, RuntimeError):
    """A point of the path could not be reached from the previous configuration."""


def configurations_from_path(
    robot: Robot, path: np.ndarray, start: np.ndarray, *, iterations: int = 8
) -> np.ndarray:
    r"""The configurations reaching the points of ``path``, tracked from ``start``.

    For a 3-dof arm (nv = 3) a point has a few inverse-kinematics solutions;
    the one kept is the one reached continuously from ``start``: at each point,
    Newton's iteration :math:`q \leftarrow q \oplus J(q)^{-1} (p - x(q))` from
    the previous configuration, until :math:`\|p - x(q)\| \le`
    :data:`PATH_TOLERANCE`. A path recorded at a control tick moves a few
    millimetres per point, so this is the configuration the robot had, as long
    as no joint limit clamped it onto another branch.

    Args:
        robot: The arm, nv = 3.
        path: End-effector points, shape (T, 3) [m], base frame; ``path[0]``
            the point of ``start``.
        start: The configuration of the first point, shape (nq,).
        iterations: Newton steps per point at most.

    Returns:
        Shape (T, nq).

    Raises:
        InvalidInputError: Wrong shapes, or ``robot.nv != 3``.
        PathNotReachedError: A point not reached within the tolerance.
    """
    if robot.nv != 3:
        raise InvalidInputError("robot", f"needs nv = 3 joints, got {robot.nv}")
    path = np.asarray(path, dtype=float)
    if path.ndim != 2 or path.shape[1] != 3 or not np.isfinite(path).all():
        raise InvalidInputError(
            "path", f"expected finite (T, 3) points, got {path.shape}"
        )
    q = robot.check_configuration(start).copy()
    out = []
    for k, point in enumerate(path):
        error = point - robot.end_effector_position(q)
        for _ in range(iterations):
            if np.linalg.norm(error) <= PATH_TOLERANCE:
                break
            step = np.linalg.solve(robot.end_effector_jacobian(q), error)
            q = robot.integrate(q, step, 1.0)
            error = point - robot.end_effector_position(q)
        if not np.linalg.norm(error) <= PATH_TOLERANCE:
            raise PathNotReachedError(
                f"point {k} of the path, {point}, is {np.linalg.norm(error):.2e} m "
                "from the closest configuration found: the path jumps or crosses a "
                "singularity; record the configurations instead"
            )
        out.append(q.copy())
    return np.array(out).reshape(len(path), robot.nq)


def replay(
    viewer: Viewer,
    configurations: Sequence[np.ndarray] | np.ndarray,
    steps: Sequence[ControllerStep] | None = None,
    *,
    dt: float = 0.01,
    speed: float = 1.0,
    realtime: bool = True,
    stop: threading.Event | None = None,
) -> int:
    """Show ``configurations`` one after the other, each ``dt / speed`` seconds.

    Args:
        viewer: Where to show them.
        configurations: Shape (T, nq).
        steps: The tick of each configuration (length T), or ``None`` (robot
            only: no arrows, highlights or text).
        dt: The recording's tick [s] > 0.
        speed: Playback speed factor > 0 (2 = twice as fast).
        realtime: ``False`` shows them as fast as possible (tests, recordings).
        stop: Set it (from another thread) to end the replay early.

    Returns:
        The number of configurations shown (fewer if ``stop`` was set).

    Raises:
        InvalidInputError: ``steps`` of another length, ``dt`` or ``speed`` not > 0.
    """
    configurations = list(configurations)
    if steps is not None and len(steps) != len(configurations):
        raise InvalidInputError(
            "steps",
            f"expected one step per configuration ({len(configurations)}), "
            f"got {len(steps)}",
        )
    for name, value in (("dt", dt), ("speed", speed)):
        if not (np.isfinite(value) and value > 0):
            raise InvalidInputError(name, f"expected a number > 0, got {value!r}")
    period = dt / speed
    next_time = time.perf_counter()
    for k, q in enumerate(configurations):
        if stop is not None and stop.is_set():
            return k
        viewer.update(q, None if steps is None else steps[k])
        if realtime:
            next_time += period
            time.sleep(max(0.0, next_time - time.perf_counter()))
    return len(configurations)


def record_replay(
    viewer: Viewer,
    configurations: Sequence[np.ndarray] | np.ndarray,
    steps: Sequence[ControllerStep] | None = None,
    *,
    dt: float = 0.01,
    every: int = 1,
):  # type: ignore[no-untyped-def]
    """Record a replay as a self-contained animation (viser's scene serializer).

    The scene as it is now, then every ``every``-th configuration (with its
    step) ``every * dt`` seconds apart. The result's ``show(height=...)``
    embeds it in a Jupyter notebook (an HTML page carrying the viewer's client
    and the recording: it plays without the server, which may be closed);
    ``serialize()`` gives the bytes of a ``.viser`` file.

    Args:
        viewer: The viewer the frames are drawn in (it shows the last one after).
        configurations: Shape (T, nq).
        steps: One step per configuration, or ``None``.
        dt: The recording's tick [s] > 0.
        every: Keep one frame in ``every`` (>= 1).

    Returns:
        A ``viser.infra.StateSerializer``.

    Raises:
        InvalidInputError: As :func:`replay`, or ``every`` < 1.
    """
    if isinstance(every, bool) or not isinstance(every, int) or every < 1:
        raise InvalidInputError("every", f"expected a whole number >= 1, got {every!r}")
    configurations = list(configurations)
    if steps is not None and len(steps) != len(configurations):
        raise InvalidInputError(
            "steps", f"expected {len(configurations)} steps, got {len(steps)}"
        )
    if not (np.isfinite(dt) and dt > 0):
        raise InvalidInputError("dt", f"expected a number > 0, got {dt!r}")
    serializer = viewer.server.get_scene_serializer()
    for k in range(0, len(configurations), every):
        viewer.update(configurations[k], None if steps is None else steps[k])
        serializer.insert_sleep(every * dt)
    return serializer


def replay_trial(
    condition: str, operator: str = "full", seed: int = 0
) -> tuple[Robot, object, np.ndarray, np.ndarray, float]:
    """Run one trial of the simulated experiment and recover its configurations.

    Args:
        condition: One of ``qpslide.experiment.conditions.CONDITIONS``.
        operator: ``"full"`` or ``"divided"`` (the operator models).
        seed: The trial's seed.

    Returns:
        ``(robot, task, configurations (T, nq), path (T, 3), dt)``.
    """
    from qpslide.experiment.operator import OPERATORS
    from qpslide.experiment.task import default_task
    from qpslide.experiment.trial import DT, make_controllers, run_trial
    from qpslide.robots import jaco3

    robot, task = jaco3(), default_task()
    _, path = run_trial(
        robot,
        task,
        make_controllers(robot, task),
        condition,
        OPERATORS[operator],
        seed,
        record=True,
    )
    start = robot.configuration(task.start_angles)
    return robot, task, configurations_from_path(robot, path, start), path, DT
