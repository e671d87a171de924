r"""Which pairs of a robot's capsules are checked for self-collision.

A pair of link capsules is worth a limitation when the two links can meet and
are apart in the robot's home posture. :func:`self_collision_pairs` decides,
for the capsules of a (possibly reduced) model, in this order:

1. *Same body*: capsules carried by the same joint never move relative to
   each other: never checked (after locking joints, e.g. the links of a locked
   wrist ride on the elbow joint).
2. *SRDF*: when the robot ships an SRDF, its ``<disable_collisions link1 link2>``
   pairs are left out and every other pair is kept (the SRDF's authors judged
   them on the meshes; ``reason="Adjacent"/"Never"/"Default"`` alike).
3. *Otherwise, adjacency plus a sweep*: capsules carried by a joint and its
   parent joint (adjacent bodies, which touch at their joint) are left out;
   ``samples`` configurations drawn uniformly within the joint limits (seed
   ``seed``; a continuous joint in :math:`[-\pi, \pi)`) are swept and a pair is
   kept only if its capsules come closer than ``clearance`` at some sample
   (MoveIt's setup assistant drops the "never in collision" pairs the same way).
   A sweep can miss a pair that only meets in a sliver of the joint space: on
   the 6-joint JACO, 3000 samples give the same 29 pairs as 30000, and one of
   five other seeds misses one of them (``link_3``, ``link_finger_2``).
4. *Apart at home*: a pair whose capsules are closer than :data:`HOME_GAP` at
   home is left out (reason ``"home"``): with the controller's default safety
   distance (0.01 m) its limitation would be violated from the start and could
   only push the arm around (the UR5's ``wrist_2_link`` and ``ee_link``
   capsules are 0.3 mm apart at home). The capsules are inflated meshes, so
   this can drop a pair the SRDF keeps; :class:`PairSelection` lists every
   pair left out and why.

The distance of two capsules is the distance of their axis segments minus the
two radii (:func:`capsule_gaps`, exact, vectorised over samples).
"""

from __future__ import annotations

import itertools
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pinocchio as pin

from qpslide.capsule import Capsule
from qpslide.errors import ModelError
from qpslide.frames import frame_id

SWEEP_SAMPLES = 3000
"""Configurations of the joint-space sweep."""
SWEEP_SEED = 0
"""Seed of the sweep's random generator (the pairs are reproducible)."""
SWEEP_CLEARANCE = 0.01
"""[m] A swept pair is kept if its capsules come closer than this somewhere."""
HOME_GAP = 0.02
"""[m] A pair closer than this at home is left out: twice the controller's
default safety distance, so that no kept pair starts violated or at once
within it."""


@dataclass(frozen=True)
class PairSelection:
    """The self-collision pairs of a robot's capsules and those left out.

    Attributes:
        pairs: Capsule name pairs to check, in capsule order.
        dropped: Each pair left out → why: ``"same body"``, ``"srdf"``,
            ``"adjacent"``, ``"never"`` (never within the clearance in the
            sweep) or ``"home"`` (closer than :data:`HOME_GAP` at home).
        source: ``"srdf"`` or ``"sweep"``.
    """

    pairs: tuple[tuple[str, str], ...]
    dropped: dict[tuple[str, str], str] = field(default_factory=dict)
    source: str = "sweep"


def srdf_disabled_pairs(srdf_path: str | Path) -> frozenset[frozenset[str]]:
    """The ``<disable_collisions link1=... link2=...>`` pairs of an SRDF.

    Raises:
        ModelError: The file is missing or not XML.
    """
    path = Path(srdf_path)
    try:
        root = ET.parse(path).getroot()
    except (OSError, ET.ParseError) as e:
        raise ModelError(f"could not read SRDF {str(path)!r}: {e}") from e
    return frozenset(
        frozenset((d.get("link1", ""), d.get("link2", "")))
        for d in root.iter("disable_collisions")
    )


def self_collision_pairs(
    model: pin.Model,
    capsules: Sequence[Capsule],
    home: np.ndarray,
    *,
    disabled: frozenset[frozenset[str]] | None = None,
    samples: int = SWEEP_SAMPLES,
    seed: int = SWEEP_SEED,
    clearance: float = SWEEP_CLEARANCE,
) -> PairSelection:
    """The capsule pairs to check for self-collision (module docstring).

    Args:
        model: The robot's model; each capsule is named after one of its frames
            and expressed in that frame's parent joint frame.
        capsules: The link capsules.
        home: The home configuration. Shape (nq,).
        disabled: SRDF disabled pairs (:func:`srdf_disabled_pairs`), or None
            for adjacency plus the sweep.
        samples: Sweep size (``disabled is None``).
        seed: Sweep seed.
        clearance: [m] Sweep threshold.

    Returns:
        The selection.
    """
    joints = [model.frames[frame_id(model, c.name)].parentJoint for c in capsules]
    dropped: dict[tuple[str, str], str] = {}
    candidates = []
    for (a, ja), (b, jb) in itertools.combinations(
        zip(capsules, joints, strict=True), 2
    ):
        key = (a.name, b.name)
        if ja == jb:
            dropped[key] = "same body"
        elif disabled is not None and frozenset(key) in disabled:
            dropped[key] = "srdf"
        elif disabled is None and (model.parents[ja] == jb or model.parents[jb] == ja):
            dropped[key] = "adjacent"
        else:
            candidates.append((capsules.index(a), capsules.index(b)))
    home_angles = joint_angles(model, home)[None, :]
    at_home = capsule_gaps(model, capsules, joints, home_angles, candidates)[0]
    if disabled is None and candidates:
        rng = np.random.default_rng(seed)
        sweep = capsule_gaps(
            model, capsules, joints, _samples(model, rng, samples), candidates
        )
        near = sweep.min(axis=0) < clearance
    else:
        near = np.ones(len(candidates), bool)
    pairs = []
    for (i, j), gap, meets in zip(candidates, at_home, near, strict=True):
        key = (capsules[i].name, capsules[j].name)
        if gap < HOME_GAP:
            dropped[key] = "home"
        elif not meets:
            dropped[key] = "never"
        else:
            pairs.append(key)
    return PairSelection(tuple(pairs), dropped, "sweep" if disabled is None else "srdf")


def _samples(model: pin.Model, rng: np.random.Generator, n: int) -> np.ndarray:
    """``n`` joint-angle vectors uniform within the limits. Shape (n, nv)."""
    lo, hi = np.empty(model.nv), np.empty(model.nv)
    for j in range(1, model.njoints):
        jm = model.joints[j]
        if jm.nq == 2:  # continuous
            lo[jm.idx_v], hi[jm.idx_v] = -np.pi, np.pi
        else:
            lo[jm.idx_v] = model.lowerPositionLimit[jm.idx_q]
            hi[jm.idx_v] = model.upperPositionLimit[jm.idx_q]
    return rng.uniform(lo, hi, (n, model.nv))


def joint_angles(model: pin.Model, q: np.ndarray) -> np.ndarray:
    """One angle per dof of a configuration (``atan2(s, c)`` if continuous)."""
    out = np.empty(model.nv)
    for j in range(1, model.njoints):
        jm = model.joints[j]
        c = q[jm.idx_q]
        out[jm.idx_v] = np.arctan2(q[jm.idx_q + 1], c) if jm.nq == 2 else c
    return out


def joint_placements(
    model: pin.Model, angles: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    r"""World placement of every joint frame, batched over configurations.

    A 1-dof joint moves along its constant motion subspace
    :math:`S = (v, \omega)` (its own column of the local joint Jacobian):
    :math:`M_j(\theta) = (\exp([\omega]_\times \theta),\ v \theta)` (Rodrigues;
    a joint is revolute or prismatic, so one of :math:`v, \omega` is zero), and
    :math:`{}^oM_j = {}^oM_{\text{parent}}\, M_{\text{placement}}\, M_j(\theta)`.

    Args:
        model: A model of 1-dof joints.
        angles: Joint angles [rad or m], shape (n, nv).

    Returns:
        ``(R, t)``: rotations (n, njoints, 3, 3) and translations (n, njoints, 3),
        joint 0 (the base) the identity.
    """
    n = len(angles)
    data = model.createData()
    pin.computeJointJacobians(model, data, pin.neutral(model))
    rot = np.zeros((n, model.njoints, 3, 3))
    tr = np.zeros((n, model.njoints, 3))
    rot[:, 0] = np.eye(3)
    for j in range(1, model.njoints):
        jm = model.joints[j]
        S = pin.getJointJacobian(model, data, j, pin.LOCAL)[:, jm.idx_v]
        v, w = S[:3], S[3:]
        th = angles[:, jm.idx_v]
        K = pin.skew(w)
        local_r = (
            np.eye(3)
            + np.sin(th)[:, None, None] * K
            + (1.0 - np.cos(th))[:, None, None] * (K @ K)
        )
        local_t = th[:, None] * v
        place = model.jointPlacements[j]
        parent = model.parents[j]
        r_fixed = rot[:, parent] @ place.rotation
        rot[:, j] = r_fixed @ local_r
        tr[:, j] = (
            tr[:, parent]
            + rot[:, parent] @ place.translation
            + np.einsum("nab,nb->na", r_fixed, local_t)
        )
    return rot, tr


def capsule_gaps(
    model: pin.Model,
    capsules: Sequence[Capsule],
    joints: Sequence[int],
    angles: np.ndarray,
    pairs: Sequence[tuple[int, int]],
) -> np.ndarray:
    """Signed gap of each capsule pair at each configuration [m].

    Args:
        model: The model.
        capsules: Capsules in their carrying joints' frames.
        joints: The carrying joint of each capsule.
        angles: Joint angles [rad or m], shape (n, nv).
        pairs: Index pairs into ``capsules``.

    Returns:
        Segment distance minus both radii, shape (n, len(pairs)).
    """
    if not pairs:
        return np.zeros((len(angles), 0))
    rot, tr = joint_placements(model, angles)
    local = np.array([[c.p0, c.p1] for c in capsules])  # (k, 2, 3)
    slot = np.array(joints)
    world = np.einsum("skab,kmb->skma", rot[:, slot], local) + tr[:, slot, None, :]
    i, j = np.array(pairs).T
    radii = np.array([c.radius for c in capsules])
    d = segment_distance(world[:, i, 0], world[:, i, 1], world[:, j, 0], world[:, j, 1])
    return d - radii[i] - radii[j]


def segment_distance(
    p0: np.ndarray, p1: np.ndarray, q0: np.ndarray, q1: np.ndarray
) -> np.ndarray:
    """Distance between segments ``[p0, p1]`` and ``[q0, q1]``, batched [m].

    The closest points ``p0 + s d1``, ``q0 + t d2`` minimise a convex quadratic
    over the unit square: ``s`` from the unclamped solution, clamped; then ``t``
    for that ``s``, clamped; then ``s`` again for that ``t`` (Ericson,
    *Real-Time Collision Detection*, 5.1.9), degenerate segments included.

    Args:
        p0: First segment's first end [m], shape (..., 3).
        p1: First segment's second end [m], shape (..., 3).
        q0: Second segment's first end [m], shape (..., 3).
        q1: Second segment's second end [m], shape (..., 3).

    Returns:
        Shape (...).
    """
    d1, d2, r = p1 - p0, q1 - q0, p0 - q0
    a = np.einsum("...i,...i", d1, d1)
    e = np.einsum("...i,...i", d2, d2)
    b = np.einsum("...i,...i", d1, d2)
    c = np.einsum("...i,...i", d1, r)
    f = np.einsum("...i,...i", d2, r)
    tiny = 1e-300
    denom = a * e - b * b
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.where(
            denom > 1e-12 * np.maximum(a * e, tiny), (b * f - c * e) / denom, 0.0
        )
        s = np.clip(s, 0.0, 1.0)
        t = np.where(e > tiny, (b * s + f) / np.maximum(e, tiny), 0.0)
        t_c = np.clip(t, 0.0, 1.0)
        s = np.where(
            t != t_c, np.clip((b * t_c - c) / np.maximum(a, tiny), 0.0, 1.0), s
        )
        s = np.where(e > tiny, s, np.clip(-c / np.maximum(a, tiny), 0.0, 1.0))
        s = np.where(a > tiny, s, 0.0)
    gap = p0 + s[..., None] * d1 - q0 - t_c[..., None] * d2
    return np.linalg.norm(gap, axis=-1)
