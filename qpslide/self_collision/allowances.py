r"""The allowances of inseparable pairs, judged on the URDF's collision meshes.

A pair of links that are not adjacent whose capsules are within the safety
distance at half the samples or more keeps its capsule gap at least :math:`g =
d_s - \delta` instead of :math:`d_s`, with :math:`g` the first of
:data:`ALLOWED_GAPS` at whose nearest samples the meshes (:class:`LinkMeshes`,
coal) are at least :math:`d_s` + :data:`MESH_MARGIN` apart (the package's
docstring).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from pathlib import Path

import coal
import numpy as np
import pinocchio as pin

from qpslide.capsule import Capsule

ALLOWED_GAPS = (0.0, -0.005, -0.01, -0.015, -0.02)
"""[m] The capsule gaps an inseparable pair's row may be given, tried in order
(its allowance is the safety distance minus the first that works)."""
MESH_CHECKS = 20
"""Samples at which the meshes judge an allowed gap (the pair's nearest)."""
MESH_MARGIN = 0.002
"""[m] The meshes must be this much beyond the safety distance there."""

MeshDistance = Callable[[np.ndarray, str, str], float]
"""``(angles (nv,), link a, link b) -> distance [m]`` of two links' meshes."""


def _allowed_gap(
    gaps: np.ndarray,
    angles: np.ndarray,
    pair: tuple[str, str],
    second: Capsule,
    meshes: MeshDistance,
    safety: float,
    share: float,
) -> float | None:
    """The gap [m] an inseparable pair's row may keep, or None (docstring).

    The first of :data:`ALLOWED_GAPS` that home (``angles[0]``) keeps, that at
    least ``1 - share`` of the samples keep (``share``: the inseparable share,
    :data:`~qpslide.self_collision.sweep.INSEPARABLE_SHARE`), whose allowance
    is thinner than the second capsule, and at whose :data:`MESH_CHECKS`
    nearest samples (smallest gaps at or above it) the meshes are at least
    ``safety`` + :data:`MESH_MARGIN` apart.
    """
    for allowed in ALLOWED_GAPS:
        if gaps[0] < allowed or np.mean(gaps >= allowed) < 1.0 - share:
            continue
        if safety - allowed >= second.radius:
            continue
        above = np.flatnonzero(gaps >= allowed)
        nearest = above[np.argsort(gaps[above])[:MESH_CHECKS]]
        if all(meshes(angles[k], *pair) >= safety + MESH_MARGIN for k in nearest):
            return allowed
    return None


class LinkMeshes:
    """Distances of a robot's URDF collision meshes, link to link (coal BVHs).

    Loaded on the first call (Pinocchio's ``buildGeomFromUrdf`` on ``model``,
    by link name), then reused.

    Args:
        model: The (reduced) model whose joints move the links.
        urdf_path: The URDF.
        package_dirs: Directories resolving its ``package://`` URIs.
    """

    def __init__(
        self,
        model: pin.Model,
        urdf_path: str | Path,
        package_dirs: Sequence[str] | None,
    ) -> None:
        self._model, self._urdf = model, str(urdf_path)
        self._dirs = list(package_dirs or [])
        self._geometry: pin.GeometryModel | None = None

    def _load(self) -> pin.GeometryModel:
        if self._geometry is None:
            try:
                self._geometry = pin.buildGeomFromUrdf(
                    self._model,
                    self._urdf,
                    pin.GeometryType.COLLISION,
                    package_dirs=self._dirs,
                )
            except (ValueError, RuntimeError, OSError):  # no meshes to judge on
                self._geometry = pin.GeometryModel()
            self._links: dict[str, list[int]] = {}
            for k, obj in enumerate(self._geometry.geometryObjects):
                name = self._model.frames[obj.parentFrame].name
                self._links.setdefault(name, []).append(k)
        return self._geometry

    def __call__(self, angles: np.ndarray, a: str, b: str) -> float:
        """Smallest distance [m] between link ``a``'s and ``b``'s meshes.

        Args:
            angles: Joint angles, shape (nv,) (continuous joints as angles).
            a: A link with collision geometry.
            b: Another.

        Returns:
            The distance; ``-inf`` (nothing proven) if either link has no
            geometry that loaded (e.g. a capsule given by hand for several
            links).
        """
        geometry = self._load()
        if not (self._links.get(a) and self._links.get(b)):
            return -math.inf
        model, data = self._model, self._model.createData()
        pin.forwardKinematics(model, data, _configuration(model, angles))
        out = math.inf
        for i in self._links.get(a, ()):
            for j in self._links.get(b, ()):
                out = min(out, self._distance(geometry, data, i, j))
        return out

    @staticmethod
    def _distance(geometry: pin.GeometryModel, data: pin.Data, i: int, j: int) -> float:
        placed = []
        for k in (i, j):
            obj = geometry.geometryObjects[k]
            m = data.oMi[obj.parentJoint] * obj.placement
            placed.append(coal.Transform3s(m.rotation, m.translation))
        result = coal.DistanceResult()
        coal.distance(
            geometry.geometryObjects[i].geometry,
            placed[0],
            geometry.geometryObjects[j].geometry,
            placed[1],
            coal.DistanceRequest(),
            result,
        )
        return float(result.min_distance)


def _configuration(model: pin.Model, angles: np.ndarray) -> np.ndarray:
    """The configuration of one angle per dof (inverse of :func:`joint_angles`)."""
    q = np.empty(model.nq)
    for j in range(1, model.njoints):
        jm = model.joints[j]
        a = angles[jm.idx_v]
        if jm.nq == 2:
            q[jm.idx_q], q[jm.idx_q + 1] = math.cos(a), math.sin(a)
        else:
            q[jm.idx_q] = a
    return q
