"""What ``qpslide view`` and ``qpslide experiment --view`` serve.

* :func:`serve_live`: a robot in a named scene (:data:`SCENES`), the controller
  live at 100 Hz, driven from the page (:class:`~qpslide.viewer.live.LiveSession`):
  any of the ready-made arms (the 6- and 7-joint ones through the joint-space
  controller, position task). The ``moving`` scene is live
  (:class:`MovingScene`): a box coming at the hand and going back, and a crate
  known only through a simulated depth camera's cloud.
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
from qpslide.point_cloud import PointCloud
from qpslide.robot import Robot
from qpslide.scene import Scene
from qpslide.sensing import DepthCamera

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
    #: ``live(t, q)``: the scene at time ``t`` [s] (a live scene), or ``None``.
    live: Callable[[float, np.ndarray], Scene] | None = None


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


def _hand_frame(robot: Robot) -> tuple[np.ndarray, np.ndarray]:
    """The hand's point at home and the rotation (out, side, up), columns."""
    point = robot.kinematics(robot.home).ee_position
    out = np.array([point[0], point[1], 0.0])
    out /= np.linalg.norm(out)
    side = np.cross([0.0, 0.0, 1.0], out)
    return point, np.column_stack([out, side, [0.0, 0.0, 1.0]])


def wall_in_front(robot: Robot) -> Box:
    """A wall facing the robot's hand, :data:`WALL_GAP` in front of its point.

    The wall stands on z = 0, :data:`WALL_HEIGHT` high and :data:`WALL_WIDTH`
    wide, its face perpendicular to ``out``, the horizontal direction from
    the base's z axis to the hand's point at home.
    """
    point, frame = _hand_frame(robot)
    out = frame[:, 0]
    centre = point + out * (WALL_GAP + WALL_THICKNESS / 2)
    centre[2] = WALL_HEIGHT / 2
    return Box(
        center=centre,
        size=(WALL_THICKNESS, WALL_WIDTH, WALL_HEIGHT),
        rotation=frame,
        name="wall",
    )


class MovingScene:
    r"""The live ``moving`` scene, laid out in the hand's frame at home.

    In coordinates (out, side, up) from the hand's point ``p`` at home (``out``
    the horizontal direction from the base's z axis to ``p``, as for
    :func:`wall_in_front`):

    * ``box``, a 10 cm cube at hand height, known to the controller as a
      primitive with its velocity (a tracked object): its center at
      ``p + c(t) out``, :math:`c(t) = C + A \cos(2 \pi t / T)` (:data:`BOX_PATH`:
      from 0.4 m in front of the hand to its point, and back; at
      most :math:`2 \pi A / T` = 0.126 m/s);
    * ``crate``, a still block 30 cm below and in front of the hand that the
      controller does not know: only the camera sees it;
    * ``camera``, a :class:`~qpslide.sensing.DepthCamera` (320 x 240) looking at
      the hand from the front and the side; each :data:`FRAME_EVERY` ticks it
      captures the crate and the robot's capsules, and its frame becomes the
      cloud ``seen`` (:meth:`PointCloud.from_depth
      <qpslide.point_cloud.PointCloud.from_depth>`, the robot cut out). The
      tracked box is left out of the frame, as a tracker removes the points of
      what it tracks.

    Calling the scene, ``scene(t, q)``, returns the :class:`Scene` of ``box`` at
    ``t`` [s] and the latest cloud (taken at ``q`` when a frame is due).
    """

    #: (C, A, T): the box's center runs over C +- A [m] along ``out``, period T [s].
    BOX_PATH = (0.2, 0.2, 10.0)
    #: A camera frame every this many calls (at 100 Hz: 33 frames a second).
    FRAME_EVERY = 3

    def __init__(self, robot: Robot) -> None:
        self.robot = robot
        self.point, self.frame = _hand_frame(robot)
        out, side, up = self.frame.T
        self.crate = Box(
            center=self.point + 0.22 * out - 0.3 * up,
            size=(0.2, 0.3, 0.2),
            rotation=self.frame,
            name="crate",
        )
        self.camera = DepthCamera(
            position=self.point + 1.1 * out + 0.5 * side + 0.5 * up,
            look_at=self.point + 0.15 * out - 0.1 * up,
            width=320,
            height=240,
        )
        self._calls = 0
        self.cloud: PointCloud | None = None

    def box(self, t: float) -> Box:
        """The moving box at time ``t`` [s], with its velocity."""
        c, a, period = self.BOX_PATH
        omega = 2.0 * np.pi / period
        out = self.frame[:, 0]
        return Box(
            center=self.point + (c + a * np.cos(omega * t)) * out,
            size=(0.1, 0.1, 0.1),
            rotation=self.frame,
            velocity=-a * omega * np.sin(omega * t) * out,
            name="box",
        )

    def capture(self, q: np.ndarray) -> PointCloud:
        """A camera frame of the crate and the robot at ``q``, as the cloud."""
        depth = self.camera.capture(Scene([self.crate]), self.robot, q)
        return PointCloud.from_depth(depth, self.camera, self.robot, q, name="seen")

    def __call__(self, t: float, q: np.ndarray) -> Scene:
        """The scene at time ``t`` [s], configuration ``q`` (class docstring)."""
        if self.cloud is None or self._calls % self.FRAME_EVERY == 0:
            self.cloud = self.capture(q)
        self._calls += 1
        return Scene([self.box(t), self.cloud])


def _moving(robot: Robot) -> ViewScene:
    live = MovingScene(robot)
    return ViewScene(live(0.0, robot.home), live=live)


#: The scenes of ``qpslide view --scene``, each built for the robot: the
#: experiment's task and the README's block on a table (both around the JACO),
#: a wall in front of any robot's hand, the live :class:`MovingScene`, or
#: nothing.
SCENES: dict[str, Callable[[Robot], ViewScene]] = {
    "experiment": _experiment,
    "demo": _demo,
    "wall": lambda robot: ViewScene(Scene([wall_in_front(robot)])),
    "moving": _moving,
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
        session = LiveSession(
            viewer, start=start, ignore=view.ignore, scene_at=view.live
        )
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
