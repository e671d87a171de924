"""One configuration's kinematics: a single forward pass, cached as floats.

:class:`KinematicState` runs ``pin.computeJointJacobians`` once for ``q`` and
keeps the end-effector point and Jacobian, the capsule segments (base frame, z
up, [m]) and the point Jacobians they give; the maths is in
:mod:`qpslide.kinematics`.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pinocchio as pin

from qpslide.capsule import Capsule
from qpslide.errors import InvalidInputError
from qpslide.kinematics.layout import KinematicLayout

_IDENTITY = np.eye(4)
_LEVI_CIVITA = np.zeros((3, 3, 3))  # entry [c, a, b] = ε_abc; then shape (3, 9)
for _a, _b, _c in ((0, 1, 2), (1, 2, 0), (2, 0, 1)):
    _LEVI_CIVITA[_c, _a, _b], _LEVI_CIVITA[_b, _a, _c] = 1.0, -1.0
_LEVI_CIVITA = _LEVI_CIVITA.reshape(3, 9)


class KinematicState:
    """Kinematics of one configuration, computed once per control tick.

    The numbers are kept as Python floats (the control tick reads those); the
    array attributes are built from them on first use and are read-only.

    Attributes:
        q: The configuration (a private copy). Shape (nq,).
        columns: ``data.J`` as nv lists ``(v_O, ω)`` (6 floats each, world
            frame, at the world origin).
        ee_point: The end-effector point, 3 floats [m], world.
        ee_jacobian_rows: The rows of ``ee_jacobian``, 3 tuples of nv floats.
        segments: Capsule axis ends ``(x0, y0, z0, x1, y1, z1)`` [m], K tuples.
        ee_position: End-effector reference point in the world frame [m].
            Shape (3,).
        ee_jacobian: Translational end-effector Jacobian, world-aligned
            (``LOCAL_WORLD_ALIGNED``): ``v_ee = ee_jacobian @ q̇`` [m/s].
            Shape (3, nv).
        capsule_segments_world: Capsule axis end points in the world frame,
            ``[k, 0] = p0``, ``[k, 1] = p1`` [m]. Shape (K, 2, 3).
        capsule_radii: Capsule radii [m]. Shape (K,).
        world_jacobian: ``data.J`` (the columns' array), shape (6, nv).
        capsule_masks: Each capsule's support mask, shape (K, nv).
    """

    __slots__ = (
        "_arrays",
        "_capsules",
        "_layout",
        "capsule_radii",
        "columns",
        "ee_jacobian_rows",
        "ee_point",
        "q",
        "segments",
    )

    def __init__(self, layout: KinematicLayout, q: np.ndarray) -> None:
        """Run the kinematics once for ``q``.

        Args:
            layout: The robot's layout (from ``Robot``).
            q: Configuration, already checked to have shape (nq,).
        """
        model, data = layout.model, layout.thread_data.data
        self.q = np.array(q, dtype=float)
        pin.computeJointJacobians(model, data, self.q)
        # Python floats for the hot path (numpy's per-call cost dominates at
        # these sizes); the arrays are built from them on first use.
        # nv lists (v_O, ω), world (data.J reads as (6,) when nv = 1: eigenpy),
        # and the array itself (a copy: data is the thread's, overwritten by
        # its next pass), which the joint-space rows read
        J = data.J.reshape(6, -1).copy()
        J.setflags(write=False)
        self.columns = J.T.tolist()
        # Every capsule end and the end-effector point in one product:
        # [H_base | H_j1 | ... | H_jG] @ local_points, shape (4, 2K + 1).
        oMi = data.oMi.tolist()  # the placements (views), read in one call
        blocks = [oMi[j].homogeneous for j in layout.moving_joints]
        if layout.has_base:
            blocks.insert(0, _IDENTITY)
        x, y, z = (np.concatenate(blocks, axis=1) @ layout.local_points)[:3].tolist()
        self.ee_point = px, py, pz = x[-1], y[-1], z[-1]
        self.segments = [
            (x[i], y[i], z[i], x[i + 1], y[i + 1], z[i + 1])
            for i in range(0, len(x) - 1, 2)
        ]
        # v_p = v_O + ω × p, on the columns of the joints that move the point.
        jx, jy, jz = [], [], []
        for (vx, vy, vz, wx, wy, wz), k in zip(
            self.columns, layout.ee_mask, strict=True
        ):
            jx.append((vx + wy * pz - wz * py) * k)
            jy.append((vy + wz * px - wx * pz) * k)
            jz.append((vz + wx * py - wy * px) * k)
        self.ee_jacobian_rows = (tuple(jx), tuple(jy), tuple(jz))
        self.capsule_radii = layout.capsule_radii
        self._layout = layout
        self._capsules: tuple[Capsule, ...] | None = None
        self._arrays: dict[str, np.ndarray] = {"J": J}

    def _array(self, name: str, build) -> np.ndarray:  # type: ignore[no-untyped-def]
        array = self._arrays.get(name)
        if array is None:
            array = self._arrays[name] = np.array(build(), dtype=float)
            array.setflags(write=False)
        return array

    @property
    def ee_position(self) -> np.ndarray:
        """End-effector reference point, world [m]. Shape (3,), read-only."""
        return self._array("ee_position", lambda: self.ee_point)

    @property
    def ee_jacobian(self) -> np.ndarray:
        """Translational end-effector Jacobian, world-aligned [m/rad].

        ``v_ee = ee_jacobian @ q̇``; the same numbers as ``pin.getFrameJacobian(
        ..., LOCAL_WORLD_ALIGNED)[:3]`` up to rounding. Shape (3, nv), read-only.
        """
        return self._array("ee_jacobian", lambda: self.ee_jacobian_rows).reshape(3, -1)

    @property
    def ee_angular_jacobian(self) -> np.ndarray:
        """Angular Jacobian of the end-effector frame, world-aligned [rad/rad].

        ``ω_ee = ee_angular_jacobian @ q̇`` [rad/s]: the ω parts of ``data.J``
        on the joints that move the end-effector. Shape (3, nv), read-only.
        """
        mask = self._layout.ee_mask
        # (the same products as on the columns' floats, in one array operation)
        return self._array("ee_angular", lambda: self.world_jacobian[3:] * mask)

    @property
    def capsule_segments_world(self) -> np.ndarray:
        """Capsule axis ends, world, ``[k, 0] = p0``, ``[k, 1] = p1`` [m].

        Shape (K, 2, 3), read-only.
        """
        return self._array("segments", lambda: self.segments).reshape(-1, 2, 3)

    @property
    def world_jacobian(self) -> np.ndarray:
        """``data.J`` of this ``q``: column k = ``(v_O, ω)`` of dof k [m/rad, 1].

        World frame, at the world origin. Shape (6, nv), read-only.
        """
        return self._arrays["J"]

    @property
    def capsule_mask_rows(self) -> tuple[tuple[float, ...], ...]:
        """Support mask of each capsule's joint, K tuples of nv floats (0 or 1)."""
        return self._layout.capsule_mask_rows

    @property
    def capsule_masks(self) -> np.ndarray:
        """Support mask of each capsule's joint (0 or 1). Shape (K, nv)."""
        return self._layout.capsule_masks

    @property
    def capsule_names(self) -> tuple[str, ...]:
        """Name of each capsule, aligned with ``capsule_segments_world``."""
        return self._layout.capsule_names

    @property
    def capsules_world(self) -> tuple[Capsule, ...]:
        """The link capsules placed in the world (base) frame, built on first use.

        Vectorised consumers should prefer ``capsule_segments_world`` and
        ``capsule_radii``, which hold the same numbers without Python objects.
        """
        if self._capsules is None:
            seg = self.capsule_segments_world
            self._capsules = tuple(
                Capsule(name, seg[k, 0], seg[k, 1], float(r))
                for k, (name, r) in enumerate(
                    zip(
                        self._layout.capsule_names,
                        self.capsule_radii.tolist(),
                        strict=True,
                    )
                )
            )
        return self._capsules

    def point_jacobian(self, link: str, point_world: np.ndarray) -> np.ndarray:
        """Translational Jacobian of a point rigidly attached to ``link``.

        ``v_p = J_p q̇`` with ``J_p = (J_v − [p]× J_ω) M_j``, from the cached world
        joint Jacobian of the joint j carrying ``link`` (``M_j`` zeroes the
        columns of the joints that do not move j). No new forward kinematics.

        Args:
            link: Capsule, link (frame) or joint name.
            point_world: The point in world coordinates [m]. Shape (3,).

        Returns:
            Shape (3, nv) [m/rad or m/m], world-aligned.

        Raises:
            InvalidInputError: Unknown ``link`` or ``point_world`` not 3 numbers.
        """
        mask = self._layout.support_masks[self._layout.joint_of(link)]
        x, y, z = _three_floats(point_world)
        shift = np.array(
            (
                (1.0, 0.0, 0.0, 0.0, z, -y),
                (0.0, 1.0, 0.0, -z, 0.0, x),
                (0.0, 0.0, 1.0, y, -x, 0.0),
            )
        )
        return (shift @ self.world_jacobian) * mask

    def normal_jacobian(
        self, capsule: int, point: Sequence[float], normal: Sequence[float]
    ) -> list[float]:
        r"""One row :math:`n^T J_p` on Python floats (hot path, unchecked).

        Column k is :math:`(n \cdot v_k + (p \times n) \cdot ω_k) M_{jk}`, from
        ``columns`` (``data.J``) and the capsule's support mask.

        Args:
            capsule: Capsule index in ``[0, K)``.
            point: The point, world [m], 3 floats.
            normal: The direction, 3 floats.

        Returns:
            nv floats.
        """
        px, py, pz = point
        nx, ny, nz = normal
        cx, cy, cz = py * nz - pz * ny, pz * nx - px * nz, px * ny - py * nx
        return [
            (nx * vx + ny * vy + nz * vz + cx * wx + cy * wy + cz * wz) * k
            for (vx, vy, vz, wx, wy, wz), k in zip(
                self.columns, self._layout.capsule_mask_rows[capsule], strict=True
            )
        ]

    def capsule_point_jacobians(
        self, capsules: Sequence[int] | np.ndarray, points_world: np.ndarray
    ) -> np.ndarray:
        """Batched :meth:`point_jacobian` for points on capsules given by index.

        Args:
            capsules: Index (into ``capsules_world``) of the capsule each point is
                attached to. Shape (m,), int.
            points_world: The points in world coordinates [m]. Shape (m, 3).

        Returns:
            ``out[i] = J_{p_i}``. Shape (m, 3, nv).

        Raises:
            InvalidInputError: Shapes do not match or an index is out of range.
        """
        idx = np.asarray(capsules, dtype=np.intp).reshape(-1)
        pts = np.asarray(points_world, dtype=float)
        if pts.shape != (idx.size, 3):
            raise InvalidInputError(
                "points_world",
                f"expected shape ({idx.size}, 3) (one point per capsule index), "
                f"got {pts.shape}",
            )
        k = len(self._layout.capsule_names)
        if idx.size and (idx.min() < -k or idx.max() >= k):
            raise InvalidInputError(
                "capsules", f"capsule indices must lie in [0, {k}), got {idx}"
            )
        return self.capsule_point_jacobians_unchecked(idx, pts)

    def capsule_point_jacobians_unchecked(
        self, idx: np.ndarray, pts: np.ndarray
    ) -> np.ndarray:
        """:meth:`capsule_point_jacobians` without its checks (hot path).

        Args:
            idx: Capsule indices in ``[0, K)``, shape (m,), int.
            pts: Float points, world [m], shape (m, 3).

        Returns:
            Shape (m, 3, nv), as :meth:`capsule_point_jacobians`.
        """
        # (ω × p)_a = ε_abc ω_b p_c: all m matrices (ε_abc p_c)_ab in one product.
        cross = (pts @ _LEVI_CIVITA).reshape(3 * idx.size, 3)
        jac = self.world_jacobian
        out = (cross @ jac[3:]).reshape(idx.size, 3, jac.shape[1]) + jac[:3]
        out *= self._layout.support_masks[self._layout.capsule_joints[idx]][:, None, :]
        return out


def _three_floats(point: np.ndarray) -> tuple[float, float, float]:
    """Return ``point`` as three Python floats, or raise InvalidInputError."""
    try:
        x, y, z = np.asarray(point, dtype=float).reshape(3).tolist()
    except (ValueError, TypeError):
        raise InvalidInputError(
            "point_world",
            f"expected 3 coordinates [m] (shape (3,)), got {point!r}",
        ) from None
    return x, y, z


__all__ = ["KinematicState"]
