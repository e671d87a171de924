"""The kinematics step of a control tick: one forward pass, everything cached.

A :class:`KinematicState` is built once per tick from one configuration ``q``. It
runs ``pin.computeJointJacobians`` (which also does the forward kinematics) once
(no frame placement: ``data.oMf`` is not updated), copies what it needs out of
the calling thread's ``pin.Data`` as Python floats and is afterwards an immutable
snapshot: a later tick that reuses the same ``pin.Data`` does not change it.

Thread safety: a robot's layout keeps one ``pin.Data`` per thread (created on
the thread's first kinematics call), so threads sharing one robot never write
into each other's data between the pass and the copy; on one thread the pass
and the copy run back to back, so any number of controllers may share a robot. The
end-effector Jacobian is the point Jacobian below at the end-effector point.

Frames and units: the world frame is the robot's base (root) frame, z up; every
position is in metres, every Jacobian maps joint velocities [rad/s or m/s] to
linear velocities [m/s] expressed in the world frame.

Point Jacobians are formed from the cached world joint Jacobians. After
``computeJointJacobians``, column k of ``data.J`` is the spatial velocity
``(v_O, ω)`` of joint k's motion expressed in the world frame at the world origin
O. A point ``p`` (world coordinates) rigidly attached to joint j moves with::

    v_p = v_O + ω × p = (J_v − [p]× J_ω) q̇,

restricted to the columns of the joints that support joint j (a precomputed
0/1 support mask zeroes the others). Capsule ends and the end-effector point are
placed in the world in a single product of the stacked joint placements
``[H_j1 | ... | H_jG]`` (4 × 4G) with a block matrix of their homogeneous local
coordinates, built once by :func:`build_layout`.
"""

from __future__ import annotations

import threading
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from qpslide.capsule import Capsule
from qpslide.errors import InvalidInputError, ModelError


class ThreadData(threading.local):
    """One ``pin.Data`` of a model per thread, created on the thread's first use.

    Attributes:
        data: The calling thread's ``pin.Data``.
    """

    def __init__(self, model: pin.Model) -> None:
        self._model = model
        self.data = model.createData()

    def __reduce__(self) -> tuple[type[ThreadData], tuple[pin.Model]]:
        """Pickle and copy as a new set of per-thread data of the same model."""
        return (ThreadData, (self._model,))


@dataclass(frozen=True, eq=False)
class KinematicLayout:
    """What a :class:`KinematicState` needs to know about a robot, built once.

    Attributes:
        model: The (reduced) Pinocchio model.
        thread_data: The ``pin.Data`` of each thread (``thread_data.data``),
            reused by every tick of that thread.
        ee_frame_id: Id of the frame whose origin is the end-effector point.
        link_joints: Name of a link, frame, joint or capsule → id of the joint
            that carries it.
        support_masks: ``support_masks[j, k] = 1.0`` iff velocity dof k moves
            joint j, else 0.0. Shape (njoints, nv).
        capsule_names: Name of every link capsule, length K.
        capsule_joints: Joint carrying each capsule. Shape (K,), int.
        capsule_radii: Radius of each capsule [m]. Shape (K,), read-only.
        capsule_masks: ``support_masks`` row of each capsule's joint. Shape
            (K, nv).
        moving_joints: Joints other than the base carrying a capsule or the
            end-effector point, G of them.
        local_points: Block matrix of homogeneous local points: column 2k and
            2k + 1 hold capsule k's ``[p0; 1]`` and ``[p1; 1]`` in the frame of
            its joint, the last column the end-effector point; rows ``4g:4g+4``
            belong to the g-th placement of ``[base,] moving_joints`` [m].
            Shape (4 (G + has_base), 2K + 1).
        has_base: Whether some capsule is attached to the base (joint 0).
        ee_mask: ``support_masks`` row of the end-effector's joint, nv floats.
        capsule_mask_rows: ``capsule_masks`` as K tuples of nv floats.
        reach: :func:`reach_radii`, nv floats [m, or 1 for a prismatic dof].
    """

    model: pin.Model
    thread_data: ThreadData
    ee_frame_id: int
    link_joints: Mapping[str, int]
    support_masks: np.ndarray
    capsule_names: tuple[str, ...]
    capsule_joints: np.ndarray
    capsule_radii: np.ndarray
    capsule_masks: np.ndarray
    moving_joints: tuple[int, ...]
    local_points: np.ndarray
    has_base: bool
    ee_mask: tuple[float, ...] = ()
    capsule_mask_rows: tuple[tuple[float, ...], ...] = ()
    reach: tuple[float, ...] = ()

    @property
    def data(self) -> pin.Data:
        """The calling thread's ``pin.Data``."""
        return self.thread_data.data

    def joint_of(self, link: str) -> int:
        """Id of the joint that carries ``link`` (link, frame, joint or capsule name).

        Raises:
            InvalidInputError: ``link`` names nothing in the model.
        """
        try:
            return self.link_joints[link]
        except (KeyError, TypeError):
            raise InvalidInputError(
                "link",
                f"unknown link {link!r}; use a capsule name "
                f"({', '.join(dict.fromkeys(self.capsule_names)) or 'none'}) "
                "or any frame or joint name of robot.model",
            ) from None


def build_layout(
    model: pin.Model, ee_frame_id: int, capsules: Sequence[Capsule]
) -> KinematicLayout:
    """Precompute the support masks, the name → joint map and the capsule arrays.

    Args:
        model: The robot's Pinocchio model (its ``pin.Data``, one per thread,
            are created from it).
        ee_frame_id: Frame whose origin is the end-effector point.
        capsules: Link capsules, each named after a frame or joint of ``model``
            and expressed in the frame of that frame's parent joint.

    Raises:
        ModelError: A capsule names no frame or joint, or two share a name.
        InvalidInputError: A capsule has non-finite ends or a radius <= 0.
    """
    link_joints = {f.name: int(f.parentJoint) for f in model.frames}
    link_joints.update({n: j for j, n in enumerate(model.names)})
    masks = np.zeros((model.njoints, model.nv))
    for j in range(1, model.njoints):
        for s in model.supports[j][1:]:
            jm = model.joints[s]
            masks[j, jm.idx_v : jm.idx_v + jm.nv] = 1.0
    joints = [_capsule_joint(c, link_joints) for c in capsules]
    names = tuple(c.name for c in capsules)
    if len(set(names)) != len(names):
        raise ModelError(f"capsule names must be unique (one per link), got {names}")
    link_joints.update(zip(names, joints, strict=True))
    ee = model.frames[ee_frame_id]
    carriers = [j for j in joints for _ in "01"] + [int(ee.parentJoint)]
    ends = [e for c in capsules for e in (c.p0, c.p1)] + [ee.placement.translation]
    has_base = 0 in carriers
    blocks = ([0] if has_base else []) + [j for j in dict.fromkeys(carriers) if j]
    local = np.zeros((4 * len(blocks), len(ends)))
    for col, (j, p) in enumerate(zip(carriers, ends, strict=True)):
        g = blocks.index(j)
        local[4 * g : 4 * g + 3, col] = p
        local[4 * g + 3, col] = 1.0
    radii = np.array([c.radius for c in capsules], dtype=float)
    radii.flags.writeable = False
    return KinematicLayout(
        model=model,
        thread_data=ThreadData(model),
        ee_frame_id=ee_frame_id,
        link_joints=link_joints,
        support_masks=masks,
        capsule_names=names,
        capsule_joints=np.array(joints, dtype=np.intp),
        capsule_radii=radii,
        capsule_masks=masks[np.array(joints, dtype=np.intp)].reshape(-1, model.nv),
        moving_joints=tuple(blocks[1:] if has_base else blocks),
        local_points=local,
        has_base=has_base,
        ee_mask=tuple(masks[int(ee.parentJoint)].tolist()),
        capsule_mask_rows=tuple(
            tuple(row) for row in masks[np.array(joints, dtype=np.intp)].tolist()
        ),
        reach=reach_radii(
            model,
            [(j, c.p0, c.p1, c.radius) for j, c in zip(joints, capsules, strict=True)]
            + [(int(ee.parentJoint), p, p, 0.0) for p in [ee.placement.translation]],
        ),
    )


def reach_radii(
    model: pin.Model, bodies: Sequence[tuple[int, object, object, float]]
) -> tuple[float, ...]:
    r"""For each velocity dof, a bound on how fast it moves any point of the links.

    A revolute dof :math:`k` moves a point :math:`p` at :math:`|\dot q_k|\,
    \|u_k \times (p - o_k)\| \le |\dot q_k|\,\|p - o_k\|`, :math:`o_k` the
    joint's origin. For a capsule carried by joint :math:`j`, whatever the
    configuration,

    .. math::  \|p - o_k\| \le \sum_{i \in (k, j]} \|o_i - o_{\mathrm{parent}(i)}\|
               + \max(\|p_0\|, \|p_1\|) + r,

    the sum over the joints between ``k`` and ``j``: consecutive origins are a
    constant distance apart (``model.jointPlacements[i]``; plus the travel of a
    prismatic parent), and the capsule's points lie within ``max |p_e| + r`` of
    its joint's origin. So every point of every link moves at most at
    :math:`\sum_k |\dot q_k| R_k` [m/s], at every instant of a tick, with
    :math:`R_k` the largest of these bounds over the bodies ``k`` moves; a
    prismatic dof moves points at :math:`|\dot q_k|` (:math:`R_k = 1`).

    Args:
        model: The robot's Pinocchio model.
        bodies: ``(joint, p0, p1, radius)`` of each capsule (and of the
            end-effector point, radius 0), in the joint's frame [m].

    Returns:
        :math:`R_k` for each velocity dof, nv floats [m] (``inf`` when a
        prismatic joint between has no finite limit).
    """
    reach = [0.0] * model.nv
    for j, p0, p1, radius in bodies:
        tip = max(float(np.linalg.norm(p0)), float(np.linalg.norm(p1))) + radius
        chain, length = j, tip  # length: bound on |p - o_chain|
        while chain > 0:
            jm = model.joints[chain]
            step = float(np.linalg.norm(model.jointPlacements[chain].translation))
            if jm.shortname().startswith("JointModelP"):  # prismatic: speed |q̇|
                reach[jm.idx_v] = max(reach[jm.idx_v], 1.0)
                lo = model.lowerPositionLimit[jm.idx_q]
                hi = model.upperPositionLimit[jm.idx_q]
                step += float(max(abs(lo), abs(hi)))  # its travel
            else:
                reach[jm.idx_v] = max(reach[jm.idx_v], length)
            length += step
            chain = model.parents[chain]
    return tuple(reach)


def _capsule_joint(c: Capsule, link_joints: Mapping[str, int]) -> int:
    """The joint carrying capsule ``c`` (checked)."""
    if c.name not in link_joints:
        raise ModelError(
            f"capsule {c.name!r} does not name a link (frame) or joint of the "
            "model: name each capsule after the link it covers"
        )
    ends = np.array([c.p0, c.p1], dtype=float)
    if ends.shape != (2, 3) or not np.all(np.isfinite(ends)) or not c.radius > 0:
        raise InvalidInputError(
            "capsules", f"capsule {c.name!r} needs finite p0, p1 (3,), radius > 0"
        )
    return link_joints[c.name]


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
        # nv lists (v_O, ω), world (data.J reads as (6,) when nv = 1: eigenpy)
        self.columns = data.J.reshape(6, -1).T.tolist()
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
        self._arrays: dict[str, np.ndarray] = {}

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
        return self._array(
            "ee_angular",
            lambda: [
                [c[axis] * k for c, k in zip(self.columns, mask, strict=True)]
                for axis in (3, 4, 5)
            ],
        )

    @property
    def capsule_segments_world(self) -> np.ndarray:
        """Capsule axis ends, world, ``[k, 0] = p0``, ``[k, 1] = p1`` [m].

        Shape (K, 2, 3), read-only.
        """
        return self._array("segments", lambda: self.segments).reshape(-1, 2, 3)

    @property
    def _world_jacobian(self) -> np.ndarray:
        """``data.J`` of this ``q``: column k = ``(v_O, ω)`` of dof k. Shape (6, nv)."""
        return self._array("J", lambda: list(zip(*self.columns, strict=True))).reshape(
            6, -1
        )

    @property
    def capsule_mask_rows(self) -> tuple[tuple[float, ...], ...]:
        """Support mask of each capsule's joint, K tuples of nv floats (0 or 1)."""
        return self._layout.capsule_mask_rows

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
        return (shift @ self._world_jacobian) * mask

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
        jac = self._world_jacobian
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
