"""What ``qpslide view`` and ``qpslide experiment --view`` serve.

* :func:`serve_live`: a robot in a named scene (:data:`SCENES`), the controller
  live at 100 Hz, driven from the page (:class:`~qpslide.viewer.live.LiveSession`).
* :func:`serve_trial`: one trial of the simulated experiment, replayed in a loop.

Both print the page's address and serve until Ctrl-C (or SIGTERM).
"""

from __future__ import annotations

import signal
import threading
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TextIO

import numpy as np

from qpslide.errors import InvalidInputError
from qpslide.geometry import Box, HalfSpaceZone
from qpslide.robot import Robot
from qpslide.scene import Scene

#: Names of the robots ``qpslide view`` may be asked for (those that exist in
#: :mod:`qpslide.robots` are offered).
ROBOT_NAMES = ("jaco3", "jaco6", "ur5", "panda")


@dataclass(frozen=True)
class ViewScene:
    """A scene to serve: what the controller knows, and what it is shown with."""

    protected: Scene
    unprotected: Scene = field(default_factory=Scene)
    waypoints: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    ignore: tuple[tuple[str, str], ...] = ()
    start_angles: np.ndarray | None = None


def _experiment() -> ViewScene:
    from qpslide.experiment.task import default_task

    task = default_task()
    return ViewScene(
        task.protected, task.unprotected, task.waypoints, task.ignore, task.start_angles
    )


def _demo() -> ViewScene:
    scene = Scene(
        [
            Box(center=(0.2, -0.6, 0.25), size=(0.2, 0.3, 0.4), name="block"),
            HalfSpaceZone(point=(0, 0, 0.05), normal=(0, 0, 1), name="table"),
        ]
    )
    return ViewScene(scene, ignore=(("j2s6s200_link_base", "*"),))


#: The scenes of ``qpslide view --scene``: the experiment's task, the README's
#: block on a table, or nothing.
SCENES: dict[str, Callable[[], ViewScene]] = {
    "experiment": _experiment,
    "demo": _demo,
    "none": lambda: ViewScene(Scene()),
}


def available_robots() -> dict[str, Callable[[], Robot]]:
    """The robots of :data:`ROBOT_NAMES` that :mod:`qpslide.robots` provides."""
    from qpslide import robots

    return {n: getattr(robots, n) for n in ROBOT_NAMES if hasattr(robots, n)}


def serve_live(robot_name: str, scene_name: str, port: int, out: TextIO) -> int:
    """Serve ``robot_name`` in ``scene_name`` with the controller live; block.

    Raises:
        InvalidInputError: Unknown robot or scene name.
    """
    from qpslide.viewer.live import LiveSession
    from qpslide.viewer.viewer import Viewer

    robots = available_robots()
    if robot_name not in robots:
        raise InvalidInputError(
            "robot", f"unknown robot {robot_name!r}; available: {', '.join(robots)}"
        )
    if scene_name not in SCENES:
        raise InvalidInputError(
            "scene", f"unknown scene {scene_name!r}; choose {', '.join(SCENES)}"
        )
    robot, view = robots[robot_name](), SCENES[scene_name]()
    if robot.nv != 3:
        raise InvalidInputError(
            "robot",
            f"{robot_name} has {robot.nv} joints; the controller drives 3-joint "
            "arms (it inverts the 3x3 end-effector Jacobian): use --robot jaco3",
        )
    start = (
        None if view.start_angles is None else robot.configuration(view.start_angles)
    )
    viewer = Viewer(
        robot,
        view.protected,
        port=port,
        unprotected=view.unprotected,
        waypoints=view.waypoints,
    )
    try:
        session = LiveSession(viewer, start=start, ignore=view.ignore)
        session.start()
        out.write(
            f"qpslide view: {robot_name} in the {scene_name!r} scene at "
            f"{viewer.url} (Ctrl-C to stop)\n"
        )
        out.flush()
        _wait()
        session.stop()
    finally:
        viewer.close()
    return 0


def serve_trial(
    condition: str, operator: str, seed: int, port: int, out: TextIO
) -> int:
    """Run one trial of the experiment and replay it in a loop; block."""
    from qpslide.viewer.replay import replay, replay_trial
    from qpslide.viewer.viewer import Viewer

    out.write(f"running one trial: {operator}/{condition}, seed {seed} ...\n")
    out.flush()
    robot, task, configurations, path, dt = replay_trial(condition, operator, seed)
    viewer = Viewer(
        robot,
        task.protected,
        port=port,
        unprotected=task.unprotected,
        waypoints=task.waypoints,
    )
    stop = threading.Event()
    try:
        viewer.show_path(path)
        out.write(
            f"replaying {operator}/{condition} (seed {seed}, {len(path) * dt:.1f} s) "
            f"at {viewer.url} (Ctrl-C to stop)\n"
        )
        out.flush()

        def loop() -> None:
            while not stop.is_set():
                replay(viewer, configurations, dt=dt, stop=stop)
                stop.wait(1.0)

        threading.Thread(target=loop, daemon=True).start()
        _wait()
    finally:
        stop.set()
        viewer.close()
    return 0


def _wait() -> None:
    """Block until Ctrl-C or SIGTERM."""
    done = threading.Event()
    previous = signal.signal(signal.SIGTERM, lambda *_: done.set())
    try:
        while not done.wait(0.5):
            pass
    except KeyboardInterrupt:
        pass
    finally:
        signal.signal(signal.SIGTERM, previous)
