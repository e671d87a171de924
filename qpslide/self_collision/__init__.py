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

The package, one module a concept: :mod:`~qpslide.self_collision.sweep` (the
sweep and its decisions, :func:`self_collision_pairs`),
:mod:`~qpslide.self_collision.allowances` (the mesh allowances,
:class:`LinkMeshes`) and :mod:`~qpslide.self_collision.gaps` (batched joint
placements and capsule gaps).
"""

from qpslide.self_collision.allowances import (
    ALLOWED_GAPS,
    MESH_CHECKS,
    MESH_MARGIN,
    LinkMeshes,
    MeshDistance,
)
from qpslide.self_collision.gaps import (
    MAX_ROUNDS,
    capsule_gaps,
    joint_angles,
    joint_placements,
    refined_closest,
    segment_distance,
)
from qpslide.self_collision.sweep import (
    INSEPARABLE_SHARE,
    REASONS,
    REFINE_STARTS,
    SWEEP_CLEARANCE,
    SWEEP_SAFETY,
    SWEEP_SAMPLES,
    SWEEP_SEED,
    PairSelection,
    self_collision_pairs,
    srdf_disabled_pairs,
)

__all__ = [
    "ALLOWED_GAPS",
    "INSEPARABLE_SHARE",
    "MAX_ROUNDS",
    "MESH_CHECKS",
    "MESH_MARGIN",
    "REASONS",
    "REFINE_STARTS",
    "SWEEP_CLEARANCE",
    "SWEEP_SAFETY",
    "SWEEP_SAMPLES",
    "SWEEP_SEED",
    "LinkMeshes",
    "MeshDistance",
    "PairSelection",
    "capsule_gaps",
    "joint_angles",
    "joint_placements",
    "refined_closest",
    "segment_distance",
    "self_collision_pairs",
    "srdf_disabled_pairs",
]
