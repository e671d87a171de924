"""What ``qpslide view`` and ``qpslide experiment --view`` serve.

* :func:`serve_live`: a robot in a named scene (:data:`SCENES`), the controller
  live at 100 Hz, driven from the page (:class:`~qpslide.viewer.live.LiveSession`):
  any of the ready-made arms (the 6- and 7-joint ones through the joint-space
  controller, position task).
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


#: The robots whose base frame the JACO's scenes (``experiment``, ``demo``) are
#: laid out in: the 3- and 6-joint JACO share it (the arm faces -y at home).
JACO_ROBOTS = ("jaco3", "jaco6")
#: The ``wall`` scene: its gap in front of the hand's point at home, its
#: thickness, width and height (standing on z = 0) [m].
WALL_GAP, WALL_THICKNESS, WALL_WIDTH, WALL_HEIGHT = 0.1, 0.05, 1.2, 1.2


@dataclass(frozen=True)
class ViewScene:
    """A scene to serve: what the controller knows, and what it is shown with."""

    protected: Scene
    unprotected: Scene = field(default_factory=Scene)
    waypoints: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    ignore: tuple[tuple[str, str], ...] = ()
    start_angles: np.ndarray | None = None


def _jaco_only(name: str, robot: Robot) -> None:
    if robot.name not in JACO_ROBOTS:
        raise InvalidInputError(
            "scene",
            f"the {name!r} scene is laid out around the JACO (its base frame, the "
            f"arm facing -y); for {robot.name} use --scene wall (a wall in front "
            "of its hand) or --scene none",
        )


def _experiment(robot: Robot) -> ViewScene:
    from qpslide.experiment.task import default_task

    _jaco_only("experiment", robot)
    task = default_task()
    start = task.start_angles if robot.nv == len(task.start_angles) else None
    return ViewScene(
        task.protected, task.unprotected, task.waypoints, task.ignore, start
    )


def _demo(robot: Robot) -> ViewScene:
    _jaco_only("demo", robot)
    scene = Scene(
        [
            Box(center=(0.2, -0.6, 0.25), size=(0.2, 0.3, 0.4), name="block"),
            HalfSpaceZone(point=(0, 0, 0.05), normal=(0, 0, 1), name="table"),
        ]
    )
    return ViewScene(scene, ignore=(("j2s6s200_link_base", "*"),))


def wall_in_front(robot: Robot) -> Box:
    """A wall facing the robot's hand, :data:`WALL_GAP` in front of its point.

    The wall stands on z = 0, :data:`WALL_HEIGHT` high and :data:`WALL_WIDTH`
    wide, its face perpendicular to ``out``, the horizontal direction from
    the base's z axis to the hand's point at home.
    """
    point = robot.kinematics(robot.home).ee_position
    out = np.array([point[0], point[1], 0.0])
    out /= np.linalg.norm(out)
    side = np.cross([0.0, 0.0, 1.0], out)
    centre = point + out * (WALL_GAP + WALL_THICKNESS / 2)
    centre[2] = WALL_HEIGHT / 2
    return Box(
        center=centre,
        size=(WALL_THICKNESS, WALL_WIDTH, WALL_HEIGHT),
        rotation=np.column_stack([out, side, [0.0, 0.0, 1.0]]),
        name="wall",
    )


#: The scenes of ``qpslide view --scene``, each built for the robot: the
#: experiment's task and the README's block on a table (both around the JACO),
#: a wall in front of any robot's hand, or nothing.
SCENES: dict[str, Callable[[Robot], ViewScene]] = {
    "experiment": _experiment,
    "demo": _demo,
    "wall": lambda robot: ViewScene(Scene([wall_in_front(robot)])),
    "none": lambda robot: ViewScene(Scene()),
}


def default_scene(robot_name: str) -> str:
    """The scene ``qpslide view`` shows without ``--scene``.

    The experiment's task for the JACO arms (:data:`JACO_ROBOTS`), the wall
    for the others.
    """
    return "experiment" if robot_name in JACO_ROBOTS else "wall"


def available_robots() -> dict[str, Callable[[], Robot]]:
    """The robots of :data:`ROBOT_NAMES` that :mod:`qpslide.robots` provides."""
    from qpslide import robots

    return {n: getattr(robots, n) for n in ROBOT_NAMES if hasattr(robots, n)}


def serve_live(robot_name: str, scene_name: str | None, port: int, out: TextIO) -> int:
    """Serve ``robot_name`` in ``scene_name`` with the controller live; block.

    Args:
        robot_name: One of :func:`available_robots`.
        scene_name: One of :data:`SCENES`; ``None``: :func:`default_scene`.
        port: TCP port, 0 for any free one.
        out: Where the page's address is written.

    Raises:
        InvalidInputError: Unknown robot or scene name, or a JACO scene asked
            for another robot.
    """
    from qpslide.viewer.live import LiveSession
    from qpslide.viewer.viewer import Viewer

    robots = available_robots()
    if robot_name not in robots:
        raise InvalidInputError(
            "robot", f"unknown robot {robot_name!r}; available: {', '.join(robots)}"
        )
    scene_name = default_scene(robot_name) if scene_name is None else scene_name
    if scene_name not in SCENES:
        raise InvalidInputError(
            "scene", f"unknown scene {scene_name!r}; choose {', '.join(SCENES)}"
        )
    robot = robots[robot_name]()
    view = SCENES[scene_name](robot)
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
