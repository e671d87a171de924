"""The robot on the page: its URDF's visual meshes and its collision capsules.

Each is a viser node posed in the robot's base frame (z up, [m]) from a
Pinocchio pass the viewer made at the configuration shown: the visual meshes
from their geometry placements, the capsules from their joints' placements.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import coal
import numpy as np
import pinocchio as pin

from qpslide.robot import Robot
from qpslide.viewer import shapes
from qpslide.viewer.palette import ROBOT_CAPSULE

if TYPE_CHECKING:
    import viser


class RobotNodes:
    """The robot's visual meshes and capsules, drawn and moved.

    Args:
        server: The page's viser server.
        robot: The robot (its URDF's visual meshes when ``robot.urdf_path`` is
            set).
        data: The viewer's ``pin.Data`` of ``robot.model``, placed at the
            configuration shown (joints and frames).
        visuals: Load the URDF's visual meshes (``False``: capsules only).
        capsules: Show the capsules at start.

    Attributes:
        visual_root: The frame node of the visual meshes (its ``visible``).
        capsule_root: The frame node of the capsules (its ``visible``).
    """

    def __init__(
        self,
        server: viser.ViserServer,
        robot: Robot,
        data: pin.Data,
        *,
        visuals: bool,
        capsules: bool,
    ) -> None:
        self.server, self.robot = server, robot
        self._model = robot.model
        self.visual_model = (
            self._load_visual_model() if visuals else pin.GeometryModel()
        )
        self.visual_data = pin.GeometryData(self.visual_model)
        pin.updateGeometryPlacements(
            self._model, data, self.visual_model, self.visual_data
        )
        self._visuals = self._add_visuals()
        self._capsules = self._add_capsules(data, capsules)

    def place(self, data: pin.Data) -> None:
        """Move every node to ``data``'s placements (joints already computed)."""
        pin.updateGeometryPlacements(
            self._model, data, self.visual_model, self.visual_data
        )
        for k, handle in enumerate(self._visuals):
            if handle is not None:
                placement = self.visual_data.oMg[k]
                handle.position = placement.translation
                handle.wxyz = shapes.wxyz(placement.rotation)
        for joint, handle in self._capsules:
            placement = data.oMi[joint]
            handle.position = placement.translation
            handle.wxyz = shapes.wxyz(placement.rotation)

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
        self.visual_root = self.server.scene.add_frame("/robot", show_axes=False)
        nodes = []
        for k, item in enumerate(self.visual_model.geometryObjects):
            mesh = _triangles(item.geometry)
            if mesh is None:  # not a mesh (primitive shapes): not drawn
                nodes.append(None)
                continue
            vertices, faces = mesh
            colour = np.clip(np.asarray(item.meshColor, dtype=float), 0.0, 1.0)
            placement = self.visual_data.oMg[k]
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

    def _add_capsules(self, data: pin.Data, visible: bool) -> list[tuple[int, object]]:
        joints = {f.name: int(f.parentJoint) for f in self._model.frames}
        joints.update({n: j for j, n in enumerate(self._model.names)})
        self.capsule_root = self.server.scene.add_frame(
            "/capsules", show_axes=False, visible=visible
        )
        nodes = []
        for capsule in self.robot.capsules:
            vertices, faces = shapes.capsule_mesh(
                capsule.p0, capsule.p1, capsule.radius
            )
            placement = data.oMi[joints[capsule.name]]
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
