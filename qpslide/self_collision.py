r"""Which pairs of a robot's capsules are checked for self-collision.

A pair of link capsules gets a limitation unless the capsules themselves show
that no row on it could ever act, measured by a sweep of the joint space. The
sweep is ``samples`` configurations drawn uniformly within the joint limits
(seed ``seed``; a continuous joint in :math:`[-\pi, \pi)`), plus home, and the
exact capsule distance of every pair at each (:func:`capsule_gaps`: segment
distance minus both radii, vectorised). :func:`self_collision_pairs` decides,
for the capsules of a (possibly reduced) model:

1. *Same body* (``"same body"``): capsules carried by one joint never move
   relative to each other (after locking joints, e.g. the links of a locked
   wrist ride on the elbow joint). Not checked.
2. *Never near* (``"never"``): the capsules stay at least ``clearance`` apart
   everywhere. ``clearance`` is the controller's default detection distance
   (:data:`SWEEP_CLEARANCE` = 0.05 m), so a row on the pair would never be
   built. Random samples alone miss slivers (the Panda's ``panda_link0`` /
   ``panda_link4`` are 57.8 mm apart at best in the 3000 samples, in contact
   with joints 2 and 4 near their limits), so every smallest gap a decision
   rests on is refined by a local search from the pair's
   :data:`REFINE_STARTS` nearest samples (:func:`refined_closest`). A slow test
   checks the dropped pairs again from 30,000 samples of another seed.
3. *Adjacent* links (the two capsules' joints are parent and child: the links
   are joined at that joint, and it alone moves one relative to the other, so
   the sweep's samples are that many samples of one angle, ~2 mrad apart on a
   2π joint). Their pair is dropped when that joint cannot change what a row
   would do: ``"adjacent"`` when the capsules are closer than
   :data:`SWEEP_SAFETY` (the controller's default safety distance, 0.01 m) at
   every sample (they overlap by design, each enclosing its half of the joint's
   housing: a row :math:`d \ge d_s` could never be satisfied and would only
   push the arm; so is every adjacent pair of the five arms that comes within
   5 cm but one, among them the UR5's ``wrist_2_link`` / ``ee_link``, 0.3 mm
   apart in every configuration); ``"adjacent apart"`` when they are at least
   :data:`SWEEP_SAFETY` apart at every sample (the joint keeps them apart: the
   Panda's ``panda_link6`` / ``panda_hand``, 12.5-13.7 mm as joint 7 turns, a
   row that could only slow joint 7). An adjacent pair that crosses the safety
   distance within its joint's range is kept (the z1's ``link02`` /
   ``link03``, -52 to +38 mm).
4. *Inseparable* links: not adjacent, capsules closer than
   :data:`SWEEP_SAFETY` at :data:`INSEPARABLE_SHARE` (half) of the samples or
   more. A row keeping the safety distance could be satisfied nowhere, or in
   less than half of the joint space, and would hold the arm in recovery in
   the rest (the UR10's ``forearm_link`` / ``wrist_2_link`` are clear at 8 % of
   the samples, ``wrist_1_link`` / ``wrist_3_link`` at 34 %, the two together
   at none of 3000). One capsule per link is too loose there (the UR wrists'
   L-shaped links, the Panda's link 5; two or three capsules per link fitted
   by k-means were tried: no better), so the pair is judged on the URDF's
   meshes (:class:`LinkMeshes`, coal) and gets an *allowance*
   :math:`\delta` [m]: its row keeps the capsule gap at least
   :math:`d_s - \delta` instead of :math:`d_s` (the proximity step takes
   :math:`\delta` off the second capsule's radius for that pair only, so the
   record, the rows and ``step.min_clearance`` see :math:`d + \delta`). The
   kept gap :math:`g = d_s - \delta` is the first of :data:`ALLOWED_GAPS`
   (0, -5, ... -20 mm) that home and half the samples satisfy and at whose
   :data:`MESH_CHECKS` nearest samples (the smallest gaps :math:`\ge g`) the
   meshes are at least :math:`d_s` + :data:`MESH_MARGIN` apart: where the row
   lets the capsules come, the meshes were measured apart. Measured, not
   proven: a test checks each allowance again on 60 samples of another seed,
   and the closed loops judge the meshes every tick. The five arms' pairs:

   ========  ==============================  =========  ======================
   robot     pair                            allowance  meshes, capsules
   ========  ==============================  =========  ======================
   UR5       forearm_link / wrist_2_link     10 mm      touch as wrist_1 folds
                                                        wrist_2 back; 13.4 mm
                                                        where the gap is 0
   UR5       base_link / upper_arm_link      30 mm      touch with the upper
                                                        arm down beside the
                                                        base; 13.7 mm at -2 cm
   Panda     panda_link5 / panda_link7       10 mm      touch with joint 6
                                                        folded; 19.4 mm at 0
   UR10      forearm_link / wrist_2_link     15 mm      as the UR5's
   UR10      base_link / upper_arm_link      30 mm      11 mm apart at least
   ========  ==============================  =========  ======================

   A pair whose capsules never come to :math:`g` anywhere is dropped
   (``"never binds"``: the UR5's and UR10's ``wrist_1_link`` /
   ``wrist_3_link``, 6 mm apart on the capsules at least, 13.7 and 18 mm on
   the meshes: the wrist_2 joint between them keeps them apart). With no
   allowance that works, or without meshes (``meshes=None``, capsules given by
   hand with no URDF geometry), the pair is dropped as ``"inseparable"`` and
   listed in :attr:`PairSelection.unprotected`: nothing in qpslide keeps its
   meshes apart (none on the five arms).

Every other pair is kept, including pairs that stay within the detection
distance over a whole joint's range (jaco6's ``link_3`` / ``link_5`` and
``link_4`` / ``link_6``, 4.3 and 4.9 cm apart at every joint-5 angle in
[1.5, 4.8] rad, which meet only with joint 5 near its limits). A pair within
the detection distance at every sample would, with the paper's activation
(:math:`b = 0` once detected), forbid its approach everywhere:
:mod:`qpslide.limitations.contact` gives those the damper's rows instead.
No kept pair is closer than the safety distance (allowance included) at the
homes of :mod:`qpslide.robots`; one violated at another start is left to the
recovery, as any violation.

An SRDF's ``<disable_collisions>`` list does not decide anything: it was
computed for the meshes, by sampling, and the capsules are not the meshes (the
UR5's and Panda's lists disable ``forearm_link`` / ``wrist_2_link`` and
``panda_link5`` / ``panda_hand``, whose meshes reach contact). It is read for
reporting: :attr:`PairSelection.srdf_kept` lists the pairs it disables that
the sweep keeps.

Cost (2-core machine, load average 2.7 from other jobs; medians of 5
interleaved runs): 60-180 ms per robot for the sweep of 3000 samples and the
local searches (jaco6, UR5, Panda, UR10, xArm7; the Panda's 13 refined pairs
the most); the meshes are loaded only when an inseparable pair needs them
(UR5, Panda, UR10: +50-90 ms, loading and 20-60 BVH distances; the first
load of a URDF's meshes in a process more). Done once per :func:`load_robot`
call.
"""

from __future__ import annotations

import itertools
import math
import xml.etree.ElementTree as ET
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import coal
import numpy as np
import pinocchio as pin

from qpslide.capsule import Capsule
from qpslide.errors import ModelError
from qpslide.frames import frame_id

SWEEP_SAMPLES = 3000
"""Configurations of the joint-space sweep (plus home)."""
SWEEP_SEED = 0
"""Seed of the sweep's random generator (the pairs are reproducible)."""
SWEEP_CLEARANCE = 0.05
"""[m] A pair never closer than this in the sweep is dropped: the controller's
default detection distance (``qpslide.scene.DETECTION_DISTANCE``)."""
SWEEP_SAFETY = 0.01
"""[m] A pair closer than this at every sample could never satisfy a row: the
controller's default safety distance."""
INSEPARABLE_SHARE = 0.5
"""A pair of links that are not adjacent is "inseparable" when its capsules are
closer than the safety distance at this share of the samples or more."""
ALLOWED_GAPS = (0.0, -0.005, -0.01, -0.015, -0.02)
"""[m] The capsule gaps an inseparable pair's row may be given, tried in order
(its allowance is the safety distance minus the first that works)."""
REFINE_STARTS = 3
"""Samples each smallest gap's local search starts from (the pair's nearest)."""
MAX_ROUNDS = 60
"""Rounds of that search at most."""
MESH_CHECKS = 20
"""Samples at which the meshes judge an allowed gap (the pair's nearest)."""
MESH_MARGIN = 0.002
"""[m] The meshes must be this much beyond the safety distance there."""
REASONS = (
    "same body",
    "never",
    "adjacent",
    "adjacent apart",
    "never binds",
    "inseparable",
)
"""Why a pair is left out (module docstring, in order)."""

MeshDistance = Callable[[np.ndarray, str, str], float]
"""``(angles (nv,), link a, link b) -> distance [m]`` of two links' meshes."""


@dataclass(frozen=True)
class PairSelection:
    """The self-collision pairs of a robot's capsules and those left out.

    Attributes:
        pairs: Capsule name pairs to check, in capsule order.
        dropped: Each pair left out → why, one of :data:`REASONS`.
        closest: Each pair of two bodies → its smallest capsule gap in the
            sweep [m] (negative: the capsules overlap).
        farthest: Each pair of two bodies → its largest gap in the sweep [m].
        srdf_kept: Pairs an SRDF disables that the sweep keeps (``()``
            without an SRDF).
        allowances: Kept inseparable pairs → their allowance [m] (module
            docstring): the row keeps their capsule gap at least the safety
            distance minus it (the second capsule thinner by it, for that pair
            only).
        source: ``"sweep"``.
    """

    pairs: tuple[tuple[str, str], ...]
    dropped: dict[tuple[str, str], str] = field(default_factory=dict)
    closest: dict[tuple[str, str], float] = field(default_factory=dict)
    farthest: dict[tuple[str, str], float] = field(default_factory=dict)
    srdf_kept: tuple[tuple[str, str], ...] = ()
    allowances: dict[tuple[str, str], float] = field(default_factory=dict)
    source: str = "sweep"

    @property
    def unprotected(self) -> tuple[tuple[str, str], ...]:
        """Pairs of links that are not adjacent and that no row protects.

        Those dropped as ``"inseparable"``: their capsules are always within
        the safety distance, so their meshes are kept apart (or not) by the
        arm's design alone.
        """
        return tuple(p for p, why in self.dropped.items() if why == "inseparable")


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
    safety: float = SWEEP_SAFETY,
    meshes: MeshDistance | None = None,
) -> PairSelection:
    """The capsule pairs to check for self-collision (module docstring).

    Args:
        model: The robot's model; each capsule is named after one of its frames
            and expressed in that frame's parent joint frame.
        capsules: The link capsules.
        home: The home configuration, swept with the samples. Shape (nq,).
        disabled: An SRDF's disabled pairs (:func:`srdf_disabled_pairs`), read
            for :attr:`PairSelection.srdf_kept` only; None: no SRDF.
        samples: Sweep size.
        seed: Sweep seed.
        clearance: [m] A pair never closer than this is dropped (``"never"``).
        safety: [m] The safety distance the rows would keep (``"adjacent"``,
            ``"adjacent apart"``, ``"inseparable"``).
        meshes: The links' mesh distance (:class:`LinkMeshes`), which judges
            an inseparable pair's allowance; None: no allowance, every
            inseparable pair is left out.

    Returns:
        The selection.
    """
    joints = [model.frames[frame_id(model, c.name)].parentJoint for c in capsules]
    dropped: dict[tuple[str, str], str] = {}
    candidates = []
    for (i, ja), (j, jb) in itertools.combinations(enumerate(joints), 2):
        if ja == jb:
            dropped[(capsules[i].name, capsules[j].name)] = "same body"
        else:
            candidates.append((i, j))
    angles = np.vstack(
        (
            joint_angles(model, home)[None, :],
            _samples(model, np.random.default_rng(seed), samples),
        )
    )
    gaps = capsule_gaps(model, capsules, joints, angles, candidates)
    within = (gaps < safety).mean(axis=0)
    closest, farthest = gaps.min(axis=0), gaps.max(axis=0)
    # the decisions resting on a smallest gap: refine it by a local search
    # from each pair's nearest samples (the Panda's link0 / link4: 57.8 mm in
    # the samples, in contact in a sliver of joints 2 and 4)
    adjacent = np.array(
        [
            model.parents[joints[i]] == joints[j]
            or model.parents[joints[j]] == joints[i]
            for i, j in candidates
        ],
        bool,
    ).reshape(-1)
    check = np.flatnonzero(
        (closest >= clearance)
        | (adjacent & (closest >= safety))
        | (~adjacent & (within >= INSEPARABLE_SHARE) & (closest >= ALLOWED_GAPS[-1]))
    )
    if check.size:
        nearest = np.argsort(gaps[:, check], axis=0)[:REFINE_STARTS].T
        refined, _ = refined_closest(
            model, capsules, joints, angles[nearest], [candidates[k] for k in check]
        )
        closest[check] = np.minimum(closest[check], refined)
    pairs, near, far, allowances = [], {}, {}, {}
    for column, ((i, j), low, high, share) in enumerate(
        zip(candidates, closest, farthest, within, strict=True)
    ):
        key = (capsules[i].name, capsules[j].name)
        near[key], far[key] = float(low), float(high)
        if low >= clearance:
            dropped[key] = "never"
        elif adjacent[column] and high < safety:
            dropped[key] = "adjacent"
        elif adjacent[column] and low >= safety:
            dropped[key] = "adjacent apart"
        elif not adjacent[column] and share >= INSEPARABLE_SHARE:
            allowed = None
            if meshes is not None:
                allowed = _allowed_gap(
                    gaps[:, column], angles, key, capsules[j], meshes, safety
                )
            if allowed is None:
                dropped[key] = "inseparable"
            elif low >= allowed:
                dropped[key] = "never binds"
            else:
                pairs.append(key)
                allowances[key] = safety - allowed
        else:
            pairs.append(key)
    srdf_kept = tuple(p for p in pairs if disabled and frozenset(p) in disabled)
    return PairSelection(tuple(pairs), dropped, near, far, srdf_kept, allowances)


def _allowed_gap(
    gaps: np.ndarray,
    angles: np.ndarray,
    pair: tuple[str, str],
    second: Capsule,
    meshes: MeshDistance,
    safety: float,
) -> float | None:
    """The gap [m] an inseparable pair's row may keep, or None (docstring).

    The first of :data:`ALLOWED_GAPS` that home (``angles[0]``) keeps, that at
    least half of the samples keep, thinner than the second capsule, and at
    whose :data:`MESH_CHECKS` nearest samples (smallest gaps at or above it)
    the meshes are at least ``safety`` + :data:`MESH_MARGIN` apart.
    """
    for allowed in ALLOWED_GAPS:
        if gaps[0] < allowed or np.mean(gaps >= allowed) < 1.0 - INSEPARABLE_SHARE:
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


def _samples(model: pin.Model, rng: np.random.Generator, n: int) -> np.ndarray:
    """``n`` joint-angle vectors uniform within the limits. Shape (n, nv)."""
    lo, hi = _limits(model)
    return rng.uniform(lo, hi, (n, model.nv))


def _limits(model: pin.Model) -> tuple[np.ndarray, np.ndarray]:
    """Each dof's angle range, ``[-pi, pi]`` if continuous. Shapes (nv,)."""
    lo, hi = np.empty(model.nv), np.empty(model.nv)
    for j in range(1, model.njoints):
        jm = model.joints[j]
        if jm.nq == 2:  # continuous
            lo[jm.idx_v], hi[jm.idx_v] = -np.pi, np.pi
        else:
            lo[jm.idx_v] = model.lowerPositionLimit[jm.idx_q]
            hi[jm.idx_v] = model.upperPositionLimit[jm.idx_q]
    return lo, hi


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
        J = pin.getJointJacobian(model, data, j, pin.LOCAL)
        S = J.reshape(6, model.nv)[:, jm.idx_v]  # (6,) when nv = 1 (eigenpy)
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
    world = _world_segments(model, capsules, joints, angles)
    i, j = np.array(pairs).T
    radii = np.array([c.radius for c in capsules])
    d = segment_distance(world[:, i, 0], world[:, i, 1], world[:, j, 0], world[:, j, 1])
    return d - radii[i] - radii[j]


def _world_segments(
    model: pin.Model,
    capsules: Sequence[Capsule],
    joints: Sequence[int],
    angles: np.ndarray,
) -> np.ndarray:
    """Capsule axis ends in the world, shape (n, len(capsules), 2, 3) [m]."""
    rot, tr = joint_placements(model, angles)
    local = np.array([[c.p0, c.p1] for c in capsules])  # (k, 2, 3)
    slot = np.array(joints)
    return np.einsum("skab,kmb->skma", rot[:, slot], local) + tr[:, slot, None, :]


def refined_closest(
    model: pin.Model,
    capsules: Sequence[Capsule],
    joints: Sequence[int],
    starts: np.ndarray,
    pairs: Sequence[tuple[int, int]],
    *,
    step: float = 0.2,
    smallest: float = 5e-3,
) -> tuple[np.ndarray, np.ndarray]:
    r"""Smallest gap of each pair by a local search from its own starts [m].

    A compass search, batched over every (pair, start): at each round each
    state tries :math:`\pm h` along every joint (clipped to the limits), moves
    to the best trial if it lowers its pair's gap, else halves :math:`h`, from
    ``step`` down to ``smallest`` [rad or m].

    Args:
        model: The model.
        capsules: Capsules in their carrying joints' frames.
        joints: The carrying joint of each capsule.
        starts: Start angles, shape (len(pairs), k, nv): k per pair.
        pairs: Index pairs into ``capsules``.
        step: First step [rad or m].
        smallest: Last step [rad or m].

    Returns:
        ``(gap, angles)``: each pair's smallest gap found, shape (len(pairs),),
        and where, shape (len(pairs), nv).
    """
    n_pairs, k, nv = starts.shape
    lo, hi = _limits(model)
    states = starts.reshape(-1, nv).copy()
    owner = np.repeat(np.arange(n_pairs), k)
    i, j = np.array(pairs)[owner].T
    radii = np.array([c.radius for c in capsules])

    local = np.array([[c.p0, c.p1] for c in capsules])  # (k, 2, 3)
    slot = np.array(joints)

    def gaps(angles: np.ndarray, rows: np.ndarray) -> np.ndarray:
        rot, tr = joint_placements(model, angles)
        n, a, b = np.arange(len(angles)), i[rows], j[rows]
        ends = []
        for c in (a, b):  # only the two capsules of each row's pair
            ja = slot[c]
            ends.append(
                np.einsum("nab,nmb->nma", rot[n, ja], local[c]) + tr[n, ja][:, None]
            )
        d = segment_distance(ends[0][:, 0], ends[0][:, 1], ends[1][:, 0], ends[1][:, 1])
        return d - radii[a] - radii[b]

    everyone = np.arange(len(states))
    value = gaps(states, everyone)
    h = np.full(len(states), step)
    moves = np.vstack((np.eye(nv), -np.eye(nv)))  # (2 nv, nv)
    for _ in range(MAX_ROUNDS):
        if not np.any(h >= smallest):
            break
        live = np.flatnonzero(h >= smallest)
        trials = states[live, None, :] + h[live, None, None] * moves[None]
        trials = np.clip(trials, lo, hi).reshape(-1, nv)
        tried = gaps(trials, np.repeat(live, len(moves))).reshape(len(live), -1)
        best = tried.argmin(axis=1)
        better = tried[np.arange(len(live)), best] < value[live]
        moved = live[better]
        states[moved] = trials.reshape(len(live), -1, nv)[better, best[better]]
        value[moved] = tried[better, best[better]]
        h[live[~better]] *= 0.5
    per_pair = value.reshape(n_pairs, k)
    pick = per_pair.argmin(axis=1)
    where = states.reshape(n_pairs, k, nv)[np.arange(n_pairs), pick]
    return per_pair[np.arange(n_pairs), pick], where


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
