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
"""

from __future__ import annotations

import contextlib
import io
import math
import threading
from collections.abc import Sequence

import coal
import numpy as np
import pinocchio as pin

from qpslide.controller import ControllerStep
from qpslide.errors import InvalidInputError, QPSlideError
from qpslide.geometry import (
    Box,
    BoxZone,
    ConvexPolyhedron,
    Cylinder,
    HalfSpaceZone,
    Obstacle,
    Sphere,
    frame_from_z,
)
from qpslide.limitations.contact import contact_label
from qpslide.point_cloud import PointCloud
from qpslide.proximity import same_shape
from qpslide.robot import EE_FRAME, Robot
from qpslide.scene import Item, Scene
from qpslide.viewer import shapes

#: The initial camera's position and the point it looks at, as coordinates
#: (out, side, up) [m] in the hand's frame at home: ``out`` the horizontal
#: direction from the base's z axis to the hand's point, ``side = z x out``,
#: ``up = z``, from the base origin. For the JACO (facing -y) this is the
#: position (1.35, 0.57, 1.15) looking at (0.01, -0.35, 0.3) in its base frame.
CAMERA = ((-0.55, 1.35, 1.15), (0.35, 0.0, 0.3))
#: Velocity arrows are drawn as the displacement in this time [s].
ARROW_SECONDS = 2.0
#: Length [m] of the drawn unit normals.
NORMAL_LENGTH = 0.12

ROBOT_CAPSULE = (90, 140, 230)
OBSTACLE = (170, 170, 180)
ZONE = (150, 170, 200)
UNPROTECTED = (35, 35, 35)
WAYPOINT = (40, 170, 60)
ACTIVE = (245, 120, 30)
USER = (31, 119, 180)
SLIDING = (44, 160, 44)
NORMAL = (214, 39, 40)
ROW = (120, 20, 20)
CLOUD = (20, 150, 160)
MOTION = (120, 40, 200)
#: How :class:`Viewer` draws a point cloud: its voxels or its measured points.
CLOUD_MODES = ("voxels", "points")
#: Drawn size of a measured point, as a fraction of the cloud's resolution.
POINT_SIZE = 0.3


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
        self._cloud_mode = cloud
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
        self._visual_model = (
            self._load_visual_model() if visuals else pin.GeometryModel()
        )
        self._visual_data = pin.GeometryData(self._visual_model)
        pin.updateGeometryPlacements(
            self._model, self._data, self._visual_model, self._visual_data
        )
        self._visuals = self._add_visuals()
        self._capsules = self._add_capsules(capsules)
        self._nodes: dict[str, list] = {}  # item or face name -> scene handles
        self._base_colour: dict[str, tuple[int, int, int]] = {}
        self._highlighted: set[str] = set()
        self._drawn: dict[str, _Drawn] = {}  # scene item name -> what draws it
        for item in scene:
            self._add_item(item)
        for obstacle in (unprotected or Scene()).obstacles:
            self._add_obstacle(obstacle, "unprotected", UNPROTECTED, 1.0)
        for k, point in enumerate(np.asarray(waypoints, dtype=float).reshape(-1, 3)):
            self.server.scene.add_icosphere(
                f"/waypoints/W{k + 1}", radius=0.015, color=WAYPOINT, position=point
            )
            self.server.scene.add_label(
                f"/waypoints/W{k + 1}/label", f"W{k + 1}", position=(0.0, 0.0, 0.03)
            )
        self._add_overlays()
        self.q = robot.home.copy()
        self.update(self.q)

    # --- building the scene -------------------------------------------------

    def _load_visual_model(self):  # type: ignore[no-untyped-def]
        """The URDF's visual meshes on the robot's model (none without a URDF)."""
        if self.robot.urdf_path is None:
            return pin.GeometryModel()
        return pin.buildGeomFromUrdf(
            self.robot.model,
            str(self.robot.urdf_path),
            pin.GeometryType.VISUAL,
            package_dirs=self.robot.package_dirs,
        )

    def _add_visuals(self) -> list[object]:
        """One mesh node per visual geometry, created at its home placement.

        The triangles are the ones Pinocchio loaded (coal BVH models), in the
        URDF's mesh colour. Each node is created with its pose, not created at
        the origin and moved: a browser joining later then never shows a mesh
        at the origin (seen with pinocchio's ViserVisualizer, which also needs
        pycollada for COLLADA meshes).
        """
        self._visual_root = self.server.scene.add_frame("/robot", show_axes=False)
        nodes = []
        for k, item in enumerate(self._visual_model.geometryObjects):
            mesh = _triangles(item.geometry)
            if mesh is None:  # not a mesh (primitive shapes): not drawn
                nodes.append(None)
                continue
            vertices, faces = mesh
            colour = np.clip(np.asarray(item.meshColor, dtype=float), 0.0, 1.0)
            placement = self._visual_data.oMg[k]
            nodes.append(
                self.server.scene.add_mesh_simple(
                    f"/robot/{item.name}",
                    vertices * np.asarray(item.meshScale, dtype=float),
                    faces,
                    color=tuple(round(255 * float(c)) for c in colour[:3]),
                    opacity=None if colour[3] >= 1.0 else float(colour[3]),
                    position=placement.translation,
                    wxyz=shapes.wxyz(placement.rotation),
                )
            )
        return nodes

    def _add_capsules(self, visible: bool) -> list[tuple[int, object]]:
        joints = {f.name: int(f.parentJoint) for f in self._model.frames}
        joints.update({n: j for j, n in enumerate(self._model.names)})
        self._capsule_root = self.server.scene.add_frame(
            "/capsules", show_axes=False, visible=visible
        )
        nodes = []
        for capsule in self.robot.capsules:
            vertices, faces = shapes.capsule_mesh(
                capsule.p0, capsule.p1, capsule.radius
            )
            placement = self._data.oMi[joints[capsule.name]]
            handle = self.server.scene.add_mesh_simple(
                f"/capsules/{capsule.name}",
                vertices,
                faces,
                color=ROBOT_CAPSULE,
                opacity=0.35,
                position=placement.translation,
                wxyz=shapes.wxyz(placement.rotation),
            )
            nodes.append((joints[capsule.name], handle))
        return nodes

    def _add_item(self, item: Item) -> None:
        """Draw a scene item (and its velocity arrow), kept in ``_drawn``."""
        drawn = self._drawn[item.name] = _Drawn(item)  # type: ignore[index]
        if isinstance(item, Obstacle):
            drawn.handles.append(self._add_obstacle(item, "scene", OBSTACLE, 0.6))
        elif isinstance(item, PointCloud):
            drawn.handles += self._add_cloud(item)
        elif isinstance(item, HalfSpaceZone):
            quaternion, centre = shapes.half_space_square(item)
            side = 2.0 * shapes.HALF_SPACE_HALF_SIDE
            handle = self.server.scene.add_box(
                f"/scene/{item.name}",
                dimensions=(side, side, 0.002),
                color=ZONE,
                opacity=0.3,
                wxyz=quaternion,
                position=centre,
            )
            drawn.handles.append(handle)
            self._register(item.face_names[0], handle, ZONE)
        elif isinstance(item, BoxZone):
            edges = self.server.scene.add_line_segments(
                f"/scene/{item.name}/edges",
                shapes.box_edges(item.center, item.size, item.rotation),
                colors=ZONE,
                line_width=2.0,
            )
            drawn.handles.append(edges)
            for k, face in enumerate(item.face_names):
                vertices, faces = shapes.box_face(
                    item.center, item.size, item.rotation, k
                )
                handle = self.server.scene.add_mesh_simple(
                    f"/scene/{item.name}/face{k}",
                    vertices,
                    faces,
                    color=ACTIVE,
                    opacity=0.3,
                    side="double",
                    visible=False,
                )
                drawn.handles.append(handle)
                self._register(face, handle, None)
        drawn.labels = (item.name, *getattr(item, "face_names", ()))
        drawn.arrow = self._add_velocity(item)

    def _add_obstacle(
        self, item: Obstacle, root: str, colour: tuple[int, int, int], opacity: float
    ) -> object:
        add, name = self.server.scene, f"/{root}/{item.name}"
        if isinstance(item, Box):
            handle = add.add_box(
                name,
                dimensions=tuple(item.size),
                color=colour,
                opacity=opacity,
                wxyz=shapes.wxyz(item.rotation),
                position=item.center,
            )
        elif isinstance(item, Sphere):
            handle = add.add_icosphere(
                name, radius=item.radius, color=colour, position=item.center
            )
        elif isinstance(item, Cylinder):
            handle = add.add_cylinder(
                name,
                radius=item.radius,
                height=item.height,
                color=colour,
                opacity=opacity,
                wxyz=shapes.wxyz(frame_from_z(item.axis)),
                position=item.center,
            )
        elif isinstance(item, ConvexPolyhedron):
            vertices, faces = shapes.hull_mesh(item.vertices)
            handle = add.add_mesh_simple(
                name, vertices, faces, color=colour, opacity=opacity, flat_shading=True
            )
        else:  # an Obstacle subclass this viewer does not know: its bounding ball
            handle = add.add_icosphere(
                name,
                radius=item.bounding_radius,
                color=colour,
                opacity=0.3,
                position=item.bounding_center,
            )
        if root == "scene":
            self._register(item.name, handle, colour)
        return handle

    def _add_cloud(self, item: PointCloud) -> list[object]:
        """A cloud's voxel centers (squares of side ``h``) or its points."""
        voxels = self._cloud_mode == "voxels"
        points = item.voxel_centers if voxels else item.points
        if not len(points):  # an empty cloud: nothing to see
            return []
        handle = self.server.scene.add_point_cloud(
            f"/scene/{item.name}",
            np.asarray(points, dtype=np.float32),
            CLOUD,
            point_size=item.resolution * (1.0 if voxels else POINT_SIZE),
            point_shape="square" if voxels else "circle",
            precision="float32",
        )
        self._register(item.name, handle, CLOUD)
        return [handle]

    def _add_velocity(self, item: Item) -> object | None:
        """The arrow of an item's linear velocity (``None`` when it has none)."""
        velocity = np.asarray(item.velocity, dtype=float)
        if not velocity.any():
            return None
        start = np.asarray(
            getattr(item, "motion_center", item.bounding_center), dtype=float
        )
        return self.server.scene.add_arrows(
            f"/velocities/{item.name}",
            np.array([[start, start + ARROW_SECONDS * velocity]]),
            colors=MOTION,
            shaft_radius=0.009,
            head_radius=0.022,
            head_length=0.045,
        )

    def _remove(self, name: str) -> None:
        """Take scene item ``name`` off the page, with its labels and arrow."""
        drawn = self._drawn.pop(name)
        for handle in drawn.handles:
            handle.remove()  # type: ignore[attr-defined]
        if drawn.arrow is not None:
            drawn.arrow.remove()  # type: ignore[attr-defined]
        for label in drawn.labels:
            self._nodes.pop(label, None)
            self._base_colour.pop(label, None)
            self._highlighted.discard(label)

    def _move(self, drawn: _Drawn, item: Item) -> bool:
        """Move a drawn box, sphere or cylinder to ``item``'s pose, if it is one.

        Returns whether ``item`` is the drawn shape moved rigidly (then it is
        moved in place, its colour kept, and its arrow redrawn).
        """
        old = drawn.item
        if not (
            type(old) is type(item)
            and isinstance(item, Box | Sphere | Cylinder)
            and same_shape(old, item)  # type: ignore[arg-type]
        ):
            return False
        handle = drawn.handles[0]
        handle.position = item.center  # type: ignore[attr-defined]
        if isinstance(item, Box):
            handle.wxyz = shapes.wxyz(item.rotation)  # type: ignore[attr-defined]
        elif isinstance(item, Cylinder):
            rotation = frame_from_z(item.axis)
            handle.wxyz = shapes.wxyz(rotation)  # type: ignore[attr-defined]
        if drawn.arrow is not None:
            drawn.arrow.remove()  # type: ignore[attr-defined]
        drawn.arrow = self._add_velocity(item)
        drawn.item = item
        return True

    def _register(self, label: str, handle: object, colour: object) -> None:
        self._nodes.setdefault(label, []).append(handle)
        self._base_colour[label] = colour  # type: ignore[assignment]

    def _add_overlays(self) -> None:
        scene = self.server.scene
        none = np.zeros((1, 2, 3))
        none[0, 1, 2] = 1e-3
        self._arrows = {
            name: scene.add_arrows(
                f"/tick/{name}",
                none,
                colors=colour,
                shaft_radius=0.009,
                head_radius=0.022,
                head_length=0.045,
                visible=False,
            )
            for name, colour in (("v_user", USER), ("v_sliding", SLIDING))
        }
        # name -> (colour, arrows handle or None until there is something to draw)
        self._normals = {"normals": (NORMAL, None), "rows": (ROW, None)}
        self._label = scene.add_label(
            "/tick/text", "", position=(0.0, 0.0, 0.0), anchor="bottom-left"
        )
        self.capsules_checkbox = self.server.gui.add_checkbox(
            "capsules", initial_value=bool(self._capsule_root.visible)
        )
        self.capsules_checkbox.on_update(
            lambda _: self.show_capsules(self.capsules_checkbox.value)
        )
        self.status = self.server.gui.add_markdown("")

    # --- per tick -----------------------------------------------------------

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
            self._capsule_root.visible = bool(visible)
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
            self._visual_root.visible = bool(visible)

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
            names = {item.name for item in scene}
            for name in [n for n in self._drawn if n not in names]:
                self._remove(name)
            for item in scene:
                drawn = self._drawn.get(item.name)  # type: ignore[arg-type]
                if drawn is not None:
                    if drawn.item is item or self._move(drawn, item):
                        continue
                    self._remove(item.name)  # type: ignore[arg-type]
                self._add_item(item)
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
            pin.updateGeometryPlacements(
                self._model, self._data, self._visual_model, self._visual_data
            )
            for k, handle in enumerate(self._visuals):
                if handle is not None:
                    placement = self._visual_data.oMg[k]
                    handle.position = placement.translation
                    handle.wxyz = shapes.wxyz(placement.rotation)
            for joint, handle in self._capsules:
                placement = self._data.oMi[joint]
                handle.position = placement.translation
                handle.wxyz = shapes.wxyz(placement.rotation)
            self._show_step(step)

    def _show_step(self, step: ControllerStep | None) -> None:
        hand = self._data.oMf[self._ee_frame].translation.copy()
        active = () if step is None else step.active
        # the linear parts (a pose task's twists: their first 3 components)
        self._set_arrow("v_user", hand, None if step is None else step.v_user[:3])
        self._set_arrow("v_sliding", hand, None if step is None else step.velocity[:3])
        witnesses, highlighted = [], set()
        # a capsule end's row ("... (end 0)") belongs to its record's witness
        labels = {label.split(" (end ")[0] for label in active}
        for p in () if step is None else step.proximities:
            label = contact_label(p.kind, p.link, p.other)
            if label in labels:
                witnesses.append((p.point, p.normal, label))
                if p.kind != "self":
                    highlighted.add(p.other)
        self._highlight(highlighted)
        normals = [(w, w + NORMAL_LENGTH * n) for w, n, _ in witnesses]
        rows = []
        if step is not None and not step.joint_space:  # rows over v, not q̇
            problem = step.problem
            for label in active:
                a = problem.unit_normals[problem.labels.index(label)]
                rows.append((hand, hand + NORMAL_LENGTH * a))
        self._set_segments("normals", normals)
        self._set_segments("rows", rows)
        self._label.position = hand + np.array([0.0, 0.0, 0.12])
        self._label.text = _short_status(step)
        self.status.content = _status(step)

    def _set_arrow(self, name: str, hand: np.ndarray, v: np.ndarray | None) -> None:
        handle = self._arrows[name]
        if v is None or float(np.linalg.norm(v)) < 1e-6:
            handle.visible = False
            return
        handle.points = np.array([[hand, hand + ARROW_SECONDS * np.asarray(v)]])
        handle.visible = True

    def _set_segments(self, name: str, segments: list) -> None:
        colour, handle = self._normals[name]
        if not segments:
            if handle is not None:
                handle.visible = False
            return
        points = np.array(segments, dtype=float).reshape(-1, 2, 3)
        if handle is None or len(handle.points) != len(points):
            if handle is not None:
                handle.remove()
            handle = self.server.scene.add_arrows(
                f"/tick/{name}",
                points,
                colors=colour,
                shaft_radius=0.006,
                head_radius=0.015,
                head_length=0.03,
            )
            self._normals[name] = (colour, handle)
        else:
            handle.points = points
            handle.visible = True

    def _highlight(self, names: set[str]) -> None:
        for name in self._highlighted ^ names:
            on = name in names
            for handle in self._nodes.get(name, ()):
                base = self._base_colour[name]
                if base is None:  # a box-zone face: shown only when active
                    handle.visible = on
                elif hasattr(handle, "colors"):  # a point cloud: one colour
                    handle.colors = np.array(ACTIVE if on else base, np.uint8)
                else:
                    handle.color = ACTIVE if on else base
        self._highlighted = set(names) & set(self._nodes)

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


class _Drawn:
    """What draws one scene item: the item, its handles, labels and arrow."""

    __slots__ = ("arrow", "handles", "item", "labels")

    def __init__(self, item: Item) -> None:
        self.item = item
        self.handles: list[object] = []
        self.labels: tuple[str, ...] = (item.name,)  # type: ignore[assignment]
        self.arrow: object | None = None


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


def _triangles(geometry: object) -> tuple[np.ndarray, np.ndarray] | None:
    """Vertices (V, 3) [m] and faces (F, 3) of a coal BVH mesh; None otherwise."""
    if not isinstance(geometry, coal.BVHModelBase) or geometry.num_tris == 0:
        return None
    vertices = np.array(geometry.vertices(), dtype=float).reshape(-1, 3)
    faces = np.empty((geometry.num_tris, 3), dtype=np.int32)
    for k in range(geometry.num_tris):
        t = geometry.tri_indices(k)
        faces[k] = (t[0], t[1], t[2])
    return vertices, faces


def _short_status(step: ControllerStep | None) -> str:
    """The text next to the hand: min clearance and active labels, if any."""
    if step is None:
        return ""
    status = [] if step.status == "ok" else [step.status]
    if math.isinf(step.min_clearance):
        return "\n".join(status)
    return "\n".join([f"{1000.0 * step.min_clearance:.1f} mm", *status, *step.active])


def _status(step: ControllerStep | None) -> str:
    """The text shown: min clearance, speeds and active labels (markdown)."""
    if step is None:
        return ""
    clearance = (
        "none within detection distance"
        if math.isinf(step.min_clearance)
        else f"{1000.0 * step.min_clearance:.1f} mm"
    )
    lines = [
        f"**min clearance** {clearance}",
        f"**|v_u|** {np.linalg.norm(step.v_user):.3f} m/s, "
        f"**|v_m|** {np.linalg.norm(step.velocity):.3f} m/s",
        "**active** " + (", ".join(step.active) if step.active else "none"),
    ]
    if step.status != "ok":
        lines.append(f"**{step.status}** {step.reason}")
    return "  \n".join(lines)
