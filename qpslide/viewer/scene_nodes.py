"""The scene on the page: its obstacles, zones and clouds, drawn and kept by name.

Every item of a :class:`~qpslide.scene.Scene` is drawn under its name (an
obstacle grey, a half-space zone as a translucent square of its boundary plane,
a box zone as its edges with a face node per face shown only while active, a
point cloud as its voxels or its points), with a purple arrow of its linear
velocity. A new scene replaces the drawn items by name; an active limitation's
item (or box-zone face) is highlighted in orange. World frame (the robot's base
frame, z up), [m].
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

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
from qpslide.point_cloud import PointCloud
from qpslide.proximity import same_shape
from qpslide.scene import Item, Scene
from qpslide.viewer import shapes
from qpslide.viewer.palette import (
    ACTIVE,
    ARROW_SECONDS,
    CLOUD,
    MOTION,
    OBSTACLE,
    POINT_SIZE,
    ZONE,
)

if TYPE_CHECKING:
    import viser

#: How the viewer draws a point cloud: its voxels or its measured points.
CLOUD_MODES = ("voxels", "points")


class SceneNodes:
    """The drawn scene items, by name, and which of them are highlighted.

    Args:
        server: The page's viser server.
        cloud_mode: How point clouds are drawn, one of :data:`CLOUD_MODES`
            (checked by the viewer).

    Attributes:
        drawn: Scene item name -> what draws it (:class:`_Drawn`).
        nodes: Item or box-zone face name -> its nodes, the names a limitation's
            label highlights.
        base_colour: Those names' colours when not highlighted (``None``: a
            box-zone face, shown only while active).
        highlighted: The names highlighted now.
    """

    def __init__(self, server: viser.ViserServer, cloud_mode: str) -> None:
        self.server, self.cloud_mode = server, cloud_mode
        self.drawn: dict[str, _Drawn] = {}
        self.nodes: dict[str, list] = {}
        self.base_colour: dict[str, tuple[int, int, int] | None] = {}
        self.highlighted: set[str] = set()

    def set_scene(self, scene: Scene) -> None:
        """Draw ``scene`` instead of the items drawn, item by item, by name.

        An item that is the one drawn under its name stays; a box, sphere or
        cylinder of the same shape moves in place (:meth:`move`); any other
        item of that name is drawn anew; a name ``scene`` lacks is removed.
        """
        names = {item.name for item in scene}
        for name in [n for n in self.drawn if n not in names]:
            self.remove(name)
        for item in scene:
            drawn = self.drawn.get(item.name)  # type: ignore[arg-type]
            if drawn is not None:
                if drawn.item is item or self.move(drawn, item):
                    continue
                self.remove(item.name)  # type: ignore[arg-type]
            self.add_item(item)

    def add_item(self, item: Item) -> None:
        """Draw a scene item (and its velocity arrow), kept in ``_drawn``."""
        drawn = self.drawn[item.name] = _Drawn(item)  # type: ignore[index]
        if isinstance(item, Obstacle):
            drawn.handles.append(self.add_obstacle(item, "scene", OBSTACLE, 0.6))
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

    def add_obstacle(
        self, item: Obstacle, root: str, colour: tuple[int, int, int], opacity: float
    ) -> object:
        """Draw ``item`` under ``/root/name``; a ``"scene"`` one can be highlighted.

        Boxes, spheres, cylinders and convex polyhedra as themselves, any other
        obstacle as its bounding sphere.
        """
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
        voxels = self.cloud_mode == "voxels"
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

    def remove(self, name: str) -> None:
        """Take scene item ``name`` off the page, with its labels and arrow."""
        drawn = self.drawn.pop(name)
        for handle in drawn.handles:
            handle.remove()  # type: ignore[attr-defined]
        if drawn.arrow is not None:
            drawn.arrow.remove()  # type: ignore[attr-defined]
        for label in drawn.labels:
            self.nodes.pop(label, None)
            self.base_colour.pop(label, None)
            self.highlighted.discard(label)

    def move(self, drawn: _Drawn, item: Item) -> bool:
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
        self.nodes.setdefault(label, []).append(handle)
        self.base_colour[label] = colour  # type: ignore[assignment]

    def highlight(self, names: set[str]) -> None:
        """Draw the items and faces ``names`` in orange, the others as drawn."""
        for name in self.highlighted ^ names:
            on = name in names
            for handle in self.nodes.get(name, ()):
                base = self.base_colour[name]
                if base is None:  # a box-zone face: shown only when active
                    handle.visible = on
                elif hasattr(handle, "colors"):  # a point cloud: one colour
                    handle.colors = np.array(ACTIVE if on else base, np.uint8)
                else:
                    handle.color = ACTIVE if on else base
        self.highlighted = set(names) & set(self.nodes)


class _Drawn:
    """What draws one scene item: the item, its handles, labels and arrow."""

    __slots__ = ("arrow", "handles", "item", "labels")

    def __init__(self, item: Item) -> None:
        self.item = item
        self.handles: list[object] = []
        self.labels: tuple[str, ...] = (item.name,)  # type: ignore[assignment]
        self.arrow: object | None = None
