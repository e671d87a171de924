"""What the kinematics needs to know about a robot, built once per robot.

:func:`build_layout` gathers the model, one ``pin.Data`` per thread
(:class:`ThreadData`), each joint's support mask and the stacked local
coordinates of the capsule ends and the end-effector point (base frame, z up,
[m]) into a :class:`KinematicLayout`; :func:`reach_radii` bounds how far each
joint's motion can carry the capsules. The maths is in :mod:`qpslide.kinematics`.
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


__all__ = ["KinematicLayout", "ThreadData", "build_layout", "reach_radii"]
