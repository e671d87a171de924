r"""The 3-D view: the robot, its capsules, the scene, and what each tick decided.

:class:`Viewer` serves a page (viser: a web server with a WebGL client and GUI
widgets, no internet access needed) showing

* the robot's visual meshes (the URDF's, as Pinocchio loads them) and its
  collision capsules
  (translucent blue, toggled by :meth:`Viewer.show_capsules` or the page's
  *capsules* checkbox);
* every obstacle (grey) and zone (half-space: a translucent square of its
  boundary plane; box zone: its edges) of the scene, and optionally the
  obstacles the controller does not know (``unprotected``, near black) and way
  points (green);
* every :class:`~qpslide.point_cloud.PointCloud` of the scene (teal), as its
  occupied voxels (a square of side ``resolution`` at each voxel's center, the
  default) or as its measured points (``cloud="points"``);
* the linear velocity of every moving obstacle and zone (purple arrow from its
  :attr:`~qpslide.geometry.Obstacle.motion_center`, the displacement in
  :data:`ARROW_SECONDS`; its angular velocity is not drawn);
* a new scene handed to :meth:`Viewer.update` (``scene=``) or
  :meth:`Viewer.set_scene` replaces the drawn items by name: an item of the
  same name that is the same shape moved rigidly (a box, sphere or cylinder)
  is moved in place, any other (a new camera frame's cloud) is drawn anew, and
  a name the new scene lacks is removed;
* after :meth:`Viewer.update` with a :class:`~qpslide.controller.ControllerStep`:
  the user's velocity :math:`v_u` (blue) and the sliding velocity :math:`v_m`
  (green) as arrows at the end-effector point, drawn as the displacement in
  :data:`ARROW_SECONDS`; every active limitation (a row tight at :math:`v_m`)
  highlighted: its obstacle or zone face turns orange, the limitation's normal
  :math:`n` (unit, from the obstacle toward the link) is drawn in red at the
  witness point on the link, and the row's normal :math:`a` (the
  end-effector direction the limitation forbids to go against,
  :math:`a = (J_P J^{-1})^T n`) in dark red at the end-effector (a 3-joint
  arm's position task only: a tick solved in joint space has rows
  :math:`g^T \dot q \ge h`, with no end-effector normal, and none is
  drawn); and the
  minimum clearance and the active labels as text (in the page's panel and
  next to the hand).

All positions are in the robot's base frame (z up), in metres.

The viewer is built of one part a concept: :mod:`~qpslide.viewer.server` (viser,
the port, the initial camera), :mod:`~qpslide.viewer.robot_nodes` (the meshes
and capsules), :mod:`~qpslide.viewer.scene_nodes` (the scene's items, by name),
:mod:`~qpslide.viewer.tick_nodes` (what a tick decided) and
:mod:`~qpslide.viewer.palette` (the colours and sizes); their public names are
also importable from here.
"""

from __future__ import annotations

import threading
from collections.abc import Sequence

import numpy as np
import pinocchio as pin

from qpslide.controller import ControllerStep
from qpslide.errors import InvalidInputError
from qpslide.robot import EE_FRAME, Robot
from qpslide.scene import Scene
from qpslide.viewer.palette import (
    ACTIVE,
    ARROW_SECONDS,
    CLOUD,
    MOTION,
    NORMAL,
    NORMAL_LENGTH,
    OBSTACLE,
    POINT_SIZE,
    ROBOT_CAPSULE,
    ROW,
    SLIDING,
    UNPROTECTED,
    USER,
    WAYPOINT,
    ZONE,
)
from qpslide.viewer.robot_nodes import RobotNodes
from qpslide.viewer.scene_nodes import CLOUD_MODES, SceneNodes
from qpslide.viewer.server import (
    CAMERA,
    ViewerNotInstalledError,
    _port,
    _silent,
    _viser,
    camera_pose,
)
from qpslide.viewer.tick_nodes import TickNodes, active_witnesses

__all__ = [
    "ACTIVE",
    "ARROW_SECONDS",
    "CAMERA",
    "CLOUD",
    "CLOUD_MODES",
    "MOTION",
    "NORMAL",
    "NORMAL_LENGTH",
    "OBSTACLE",
    "POINT_SIZE",
    "ROBOT_CAPSULE",
    "ROW",
    "SLIDING",
    "UNPROTECTED",
    "USER",
    "WAYPOINT",
    "ZONE",
    "Viewer",
    "ViewerNotInstalledError",
    "camera_pose",
]


class Viewer:
    """A browser view of a robot in its scene, updated tick by tick.

    Args:
        robot: The robot (its URDF's visual meshes are shown when
            ``robot.urdf_path`` is set; its capsules always can be).
        scene: The obstacles and zones the controller knows.
        port: TCP port of the page; 0 picks a free one (see :attr:`url`).
            viser takes the next free port when this one is taken.
        host: Interface to serve on; the default serves this machine only
            (``"0.0.0.0"`` serves the network).
        unprotected: Obstacles the controller does not know, drawn near black.
        waypoints: Points to mark, shape (W, 3) [m].
        capsules: Show the capsules at start (else the visual meshes only).
        visuals: Load the URDF's visual meshes (``False``: capsules only).
        cloud: How point clouds are drawn, one of :data:`CLOUD_MODES`:
            ``"voxels"`` (default; what the controller measures distances to)
            or ``"points"`` (the measured points, smaller).

    Raises:
        ViewerNotInstalledError: viser is not installed.
        InvalidInputError: ``port`` is not in 0 ... 65535, or a wrong argument.

    Call :meth:`close` when done (or use the viewer as a context manager).
    """

    def __init__(
        self,
        robot: Robot,
        scene: Scene,
        *,
        port: int = 8080,
        host: str = "127.0.0.1",
        unprotected: Scene | None = None,
        waypoints: Sequence[Sequence[float]] | np.ndarray = (),
        capsules: bool = False,
        visuals: bool = True,
        cloud: str = "voxels",
    ) -> None:
        if not isinstance(robot, Robot):
            raise InvalidInputError("robot", "expected a qpslide Robot")
        if not isinstance(scene, Scene):
            raise InvalidInputError("scene", "expected a qpslide Scene (or Scene())")
        if cloud not in CLOUD_MODES:
            raise InvalidInputError(
                "cloud", f"expected one of {CLOUD_MODES}, got {cloud!r}"
            )
        viser = _viser()
        self.robot, self.scene = robot, scene
        self._lock = threading.RLock()
        port = _port(port)
        with _silent():  # viser's banner: the address is self.url
            self.server = viser.ViserServer(host=host, port=port, verbose=False)
        self.server.scene.set_up_direction("+z")
        self._model = robot.model
        self._data = self._model.createData()  # the viewer's own: robot.data stays
        self._ee_frame = self._model.getFrameId(EE_FRAME)
        pin.forwardKinematics(self._model, self._data, robot.home)
        pin.updateFramePlacement(self._model, self._data, self._ee_frame)
        camera = self.server.initial_camera
        camera.position, camera.look_at = camera_pose(
            self._data.oMf[self._ee_frame].translation
        )
        self._robot_nodes = RobotNodes(
            self.server, robot, self._data, visuals=visuals, capsules=capsules
        )
        self._scene_nodes = SceneNodes(self.server, cloud)
        for item in scene:
            self._scene_nodes.add_item(item)
        for obstacle in (unprotected or Scene()).obstacles:
            self._scene_nodes.add_obstacle(obstacle, "unprotected", UNPROTECTED, 1.0)
        for k, point in enumerate(np.asarray(waypoints, dtype=float).reshape(-1, 3)):
            self.server.scene.add_icosphere(
                f"/waypoints/W{k + 1}", radius=0.015, color=WAYPOINT, position=point
            )
            self.server.scene.add_label(
                f"/waypoints/W{k + 1}/label", f"W{k + 1}", position=(0.0, 0.0, 0.03)
            )
        self.capsules_checkbox = self.server.gui.add_checkbox(
            "capsules", initial_value=bool(self._robot_nodes.capsule_root.visible)
        )
        self.capsules_checkbox.on_update(
            lambda _: self.show_capsules(self.capsules_checkbox.value)
        )
        self._tick_nodes = TickNodes(self.server)  # its text below the checkbox
        self.status = self._tick_nodes.status
        self.q = robot.home.copy()
        self.update(self.q)

    @property
    def url(self) -> str:
        """Address of the page, ``http://host:port`` (the port actually bound)."""
        host = self.server.get_host()
        host = "127.0.0.1" if host in ("0.0.0.0", "") else host
        return f"http://{host}:{self.server.get_port()}"

    @property
    def hand(self) -> np.ndarray:
        """End-effector point of the configuration shown, world, shape (3,) [m]."""
        with self._lock:
            return self._data.oMf[self._ee_frame].translation.copy()

    def show_capsules(self, visible: bool) -> None:
        """Show or hide the robot's collision capsules."""
        with self._lock:
            self._robot_nodes.capsule_root.visible = bool(visible)
            if self.capsules_checkbox.value != bool(visible):
                self.capsules_checkbox.value = bool(visible)

    def show_path(self, path: np.ndarray, name: str = "path") -> None:
        """Draw a polyline through ``path`` (shape (T, 3) [m], T >= 2), in green."""
        points = np.asarray(path, dtype=float).reshape(-1, 3)
        if len(points) < 2:
            raise InvalidInputError("path", "expected at least 2 points")
        with self._lock:
            self.server.scene.add_line_segments(
                f"/paths/{name}",
                np.stack([points[:-1], points[1:]], axis=1),
                colors=SLIDING,
                line_width=2.0,
            )

    def show_robot(self, visible: bool) -> None:
        """Show or hide the robot's visual meshes."""
        with self._lock:
            self._robot_nodes.visual_root.visible = bool(visible)

    def set_scene(self, scene: Scene) -> None:
        """Draw ``scene`` instead of the last one, item by item, by name.

        An item that is the one drawn under its name stays; a box, sphere or
        cylinder of the same shape moves in place; any other item of that name
        (a new frame's point cloud, a changed shape) is drawn anew; a name
        ``scene`` lacks is removed. Velocity arrows follow. The
        ``unprotected`` obstacles and the way points stay as they are.

        Raises:
            InvalidInputError: ``scene`` is not a Scene.
        """
        if not isinstance(scene, Scene):
            raise InvalidInputError("scene", "expected a qpslide Scene (or Scene())")
        with self._lock:
            self._scene_nodes.set_scene(scene)
            self.scene = scene

    def update(
        self,
        q: np.ndarray,
        step: ControllerStep | None = None,
        *,
        scene: Scene | None = None,
    ) -> None:
        """Show configuration ``q`` and, if given, what the tick ``step`` decided.

        Args:
            q: Configuration, shape (nq,) (the one ``step`` was computed at).
            step: The :meth:`SlidingController.step
                <qpslide.controller.SlidingController.step>` result at ``q``;
                ``None`` hides the arrows, highlights and text.
            scene: The scene that tick saw (what ``step(..., scene=)`` was
                handed), drawn instead of the last one (:meth:`set_scene`);
                ``None`` keeps the one drawn.

        Raises:
            ConfigurationError: ``q`` is not a valid configuration of the robot.
            InvalidInputError: ``step`` is not a ControllerStep, or ``scene``
                not a Scene.
        """
        q = self.robot.check_configuration(q)
        if step is not None and not isinstance(step, ControllerStep):
            raise InvalidInputError("step", "expected a ControllerStep or None")
        if scene is not None:
            self.set_scene(scene)
        with self._lock:
            self.q = q.copy()
            pin.forwardKinematics(self._model, self._data, q)
            pin.updateFramePlacement(self._model, self._data, self._ee_frame)
            self._robot_nodes.place(self._data)
            hand = self._data.oMf[self._ee_frame].translation.copy()
            witnesses, items = active_witnesses(step)
            self._scene_nodes.highlight(items)
            self._tick_nodes.show(step, hand, witnesses)

    def close(self) -> None:
        """Stop the server (idempotent)."""
        with self._lock:
            if getattr(self, "_closed", False):
                return
            self._closed = True
            with _silent():  # viser's "Server stopped"
                self.server.stop()

    def __enter__(self) -> Viewer:
        return self

    def __exit__(self, *_: object) -> None:
        self.close()
