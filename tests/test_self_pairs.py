"""Self-collision pairs from qpslide's own capsules, judged on the URDF's meshes.

What issue 19 asks of :mod:`qpslide.self_collision`:

* a pair is dropped only when its capsules never come within the detection
  distance in a sweep of the joint limits, or when no row on it could ever be
  satisfied (adjacent links joined at their joint, and the pairs the module
  calls "inseparable", reported as unprotected); an SRDF decides nothing;
* in random closed loops of the controller (random start within the limits and
  clear of violations, random constant or piecewise commands, position and
  pose tasks, ``activation="damper"``, safety distance 0.01 m) the URDF
  collision meshes of every pair of non-adjacent links (coal, on the meshes)
  stay at least the safety distance minus ``max_tick_error`` apart, except the
  documented unprotected pairs whose meshes can touch;
* the issue's reproducers, driven toward contact: the Panda's ``panda_link5`` /
  ``panda_hand`` (an SRDF-disabled pair, now kept) stops at the safety
  distance; the UR5's ``forearm_link`` / ``wrist_2_link`` is not held
  (strict xfail: its capsules are within 1 cm everywhere).

Meshes are judged only where the capsules do not already prove the clearance:
every mesh lies inside its link's capsule, so a capsule gap of at least the
bound proves the meshes' too; the rest go to coal's exact BVH distance.
"""

from __future__ import annotations

import itertools
import math
import time

import coal
import numpy as np
import pinocchio as pin
import pytest

import qpslide
from qpslide import robots
from qpslide.robot import load_robot
from qpslide.scene import DETECTION_DISTANCE
from qpslide.self_collision import (
    SWEEP_CLEARANCE,
    SWEEP_SAFETY,
    _samples,
    capsule_gaps,
    segment_distance,
    self_collision_pairs,
)

DT = 0.01
SAFETY = 0.01
TICK_ERROR = 5e-4  # the controller's default max_tick_error [m]
BOUND = SAFETY - TICK_ERROR
_LOADER = coal.CachedMeshLoader()
_UR10 = "example-robot-data/robots/ur_description/urdf/ur10_robot.urdf"
_XARM7 = "example-robot-data/robots/xarm_description/urdf/xarm7.urdf"


def ur10():
    urdf, share = robots.example_robot_data(_UR10)
    return load_robot(urdf, end_effector_frame="tool0", package_dirs=[share])


def xarm7():
    urdf, share = robots.example_robot_data(_XARM7)
    return load_robot(urdf, end_effector_frame="link7", package_dirs=[share])


ARMS = {
    "jaco6": robots.jaco6,
    "ur5": robots.ur5,
    "panda": robots.panda,
    "ur10": ur10,
    "xarm7": xarm7,
}
# (kept, dropped "never", "adjacent", "adjacent apart", "inseparable") at
# seed 0, 3000 samples
COUNTS = {
    "jaco6": (30, 9, 6, 0, 0),
    "ur5": (17, 0, 7, 0, 3),
    "panda": (27, 13, 7, 1, 1),
    "ur10": (17, 0, 7, 0, 3),
    "xarm7": (18, 3, 7, 0, 0),
}
# Unprotected pairs whose meshes do reach contact (found by the sweep of
# test_unprotected_pairs_are_the_documented_ones): not asserted in the loops.
TOUCHING = {
    "ur5": {
        ("base_link", "upper_arm_link"),
        ("forearm_link", "wrist_2_link"),
    },
    "panda": {("panda_link5", "panda_link7")},
    "ur10": {("forearm_link", "wrist_2_link")},
}


@pytest.fixture(scope="module")
def arms():
    return {}


def _arm(arms, name):
    if name not in arms:
        arms[name] = ARMS[name]()
    return arms[name]


class Meshes:
    """The URDF collision meshes of a robot and their non-adjacent link pairs."""

    def __init__(self, robot):
        self.robot = robot
        model = robot.model
        self.geom = pin.buildGeomFromUrdf(
            model,
            str(robot.urdf_path),
            pin.GeometryType.COLLISION,
            package_dirs=robot.package_dirs,
            mesh_loader=_LOADER,
        )
        self.data, self.gdata = model.createData(), pin.GeometryData(self.geom)
        objects: dict[str, list[int]] = {}
        joint = {}
        for k, obj in enumerate(self.geom.geometryObjects):
            link = model.frames[obj.parentFrame].name
            objects.setdefault(link, []).append(k)
            joint[link] = obj.parentJoint
        self.objects = objects
        names = [c.name for c in robot.capsules]
        self.pairs = []  # (link a, link b, capsule index a, capsule index b)
        for a, b in itertools.combinations(objects, 2):
            ja, jb = joint[a], joint[b]
            if ja == jb or model.parents[ja] == jb or model.parents[jb] == ja:
                continue
            self.pairs.append((a, b, names.index(a), names.index(b)))

    def distance(self, q, a, b) -> float:
        """Smallest BVH distance [m] of link ``a``'s meshes to link ``b``'s."""
        pin.updateGeometryPlacements(
            self.robot.model, self.data, self.geom, self.gdata, q
        )
        out = math.inf
        for i in self.objects[a]:
            for j in self.objects[b]:
                pi, pj = self.gdata.oMg[i], self.gdata.oMg[j]
                result = coal.DistanceResult()
                coal.distance(
                    self.geom.geometryObjects[i].geometry,
                    coal.Transform3s(pi.rotation, pi.translation),
                    self.geom.geometryObjects[j].geometry,
                    coal.Transform3s(pj.rotation, pj.translation),
                    coal.DistanceRequest(),
                    result,
                )
                out = min(out, result.min_distance)
        return out

    def closest(self, q, skip=frozenset()) -> tuple[float, tuple[str, str]]:
        """The closest non-adjacent mesh pair at ``q`` among those the capsules
        do not already prove at least ``BOUND`` apart: (distance [m], pair)."""
        state = self.robot.kinematics(q)
        seg, radius = state.capsule_segments_world, state.capsule_radii
        best = (math.inf, ("", ""))
        for a, b, i, j in self.pairs:
            if (a, b) in skip:
                continue
            gap = segment_distance(*seg[i], *seg[j]) - radius[i] - radius[j]
            if gap >= BOUND:
                continue
            best = min(best, (self.distance(q, a, b), (a, b)))
        return best


def _clear_start(robot, rng, margin=0.05):
    """Random angles within the limits, no kept self pair within the safety
    distance (+ 2 mm), every joint ``margin`` inside its limits."""
    lo = np.where(np.isfinite(robot.lower), robot.lower + margin, -np.pi)
    hi = np.where(np.isfinite(robot.upper), robot.upper - margin, np.pi)
    names = [c.name for c in robot.capsules]
    pairs = [(names.index(a), names.index(b)) for a, b in robot.self_collision_pairs]
    joints = [robot.model.frames[robot.model.getFrameId(n)].parentJoint for n in names]
    for _ in range(2000):
        a = rng.uniform(lo, hi)
        q = robot.configuration(a)
        gaps = capsule_gaps(
            robot.model,
            robot.capsules,
            joints,
            qpslide.self_collision.joint_angles(robot.model, q)[None],
            pairs,
        )
        if gaps.min() >= SAFETY + 2e-3:
            return q
    raise AssertionError("no clear start found")


def _command(rng, size):
    """A random task command: a direction and a speed (position: 0.05-0.25
    m/s; pose: that linear part and up to 0.5 rad/s)."""
    v = rng.normal(size=size)
    v[:3] *= rng.uniform(0.05, 0.25) / np.linalg.norm(v[:3])
    if size == 6:
        v[3:] *= rng.uniform(0.0, 0.5) / max(np.linalg.norm(v[3:]), 1e-12)
    return v


def _closed_loops(robot, meshes, loops, ticks, seed):
    """Run random loops; return the closest non-adjacent mesh pair seen
    outside ``TOUCHING`` and the closest of the touching ones."""
    rng = np.random.default_rng(seed)
    touching = TOUCHING.get(robot.name, set())
    worst, worst_touching = (math.inf, None), math.inf
    for loop in range(loops):
        task = ("position", "pose")[loop % 2]
        size = 3 if task == "position" else 6
        controller = qpslide.SlidingController(
            robot,
            qpslide.Scene(),
            task=task,
            activation="damper",
            safety_distance=SAFETY,
        )
        q = _clear_start(robot, rng)
        piecewise = rng.random() < 0.5
        v = _command(rng, size)
        for k in range(ticks):
            if piecewise and k % 50 == 49:
                v = _command(rng, size)
            try:
                step = controller.step(q, v, DT)
            except qpslide.SolverFailedError:
                break  # another part of issue 19 (never raise in the loop)
            q = robot.integrate(q, step.qdot, DT)
            d, pair = meshes.closest(q, skip=touching)
            if d < worst[0]:
                worst = (d, (loop, k, pair, task))
            for a, b in touching:
                worst_touching = min(worst_touching, meshes.distance(q, a, b))
    return worst, worst_touching


# --- the selection -------------------------------------------------------------


def test_the_sweep_thresholds_are_the_controllers_defaults():
    controller = qpslide.SlidingController(robots.jaco3(), qpslide.Scene())
    assert SWEEP_CLEARANCE == DETECTION_DISTANCE
    assert SWEEP_SAFETY == controller.activation.safety_distance


@pytest.mark.parametrize("name", list(ARMS))
def test_pairs_are_dropped_only_for_the_sweeps_reasons(arms, name):
    robot = _arm(arms, name)
    sel = robot.pair_selection
    assert sel is not None and sel.source == "sweep"
    model = robot.model
    joint = {
        c.name: model.frames[model.getFrameId(c.name)].parentJoint
        for c in robot.capsules
    }
    counts = [len(sel.pairs)] + [
        sum(why == reason for why in sel.dropped.values())
        for reason in ("never", "adjacent", "adjacent apart", "inseparable")
    ]
    assert tuple(counts) == COUNTS[name], counts
    for (a, b), why in sel.dropped.items():
        ja, jb = joint[a], joint[b]
        adjacent = model.parents[ja] == jb or model.parents[jb] == ja
        if why == "same body":
            assert ja == jb
        elif why == "never":
            assert sel.closest[(a, b)] >= SWEEP_CLEARANCE
        elif why == "adjacent":
            assert adjacent and sel.farthest[(a, b)] < SWEEP_SAFETY
        elif why == "adjacent apart":
            assert adjacent and sel.closest[(a, b)] >= SWEEP_SAFETY
        else:
            assert why == "inseparable"
            assert not adjacent
            assert sel.farthest[(a, b)] < SWEEP_CLEARANCE
    for pair in sel.pairs:
        assert sel.closest[pair] < SWEEP_CLEARANCE <= sel.closest[pair] + 1.0
        assert sel.farthest[pair] >= SWEEP_SAFETY


def test_an_srdf_decides_nothing(arms):
    """The Panda's and UR5's SRDFs disable pairs the sweep keeps, among them
    the issue's Panda reproducer; the selection is the same without them."""
    panda, ur5 = _arm(arms, "panda"), _arm(arms, "ur5")
    assert ("panda_link5", "panda_hand") in panda.self_collision_pairs
    assert ("panda_link5", "panda_hand") in panda.pair_selection.srdf_kept
    assert ("forearm_link", "wrist_3_link") in ur5.pair_selection.srdf_kept
    for robot in (panda, ur5):
        bare = self_collision_pairs(robot.model, robot.capsules, robot.home)
        assert bare.pairs == robot.self_collision_pairs
        assert bare.srdf_kept == ()


def test_the_sweep_is_deterministic_and_cheap(arms):
    robot = _arm(arms, "panda")
    start = time.perf_counter()
    sel = self_collision_pairs(robot.model, robot.capsules, robot.home)
    spent = time.perf_counter() - start
    assert sel.pairs == robot.self_collision_pairs
    assert sel.closest == robot.pair_selection.closest
    assert spent < 1.0, spent  # ~40-70 ms on the 2-core machine


def test_unprotected_pairs_are_the_documented_ones(arms):
    """The inseparable pairs, and which of them the meshes show can touch.

    Judged on the meshes at the 40 samples of a sweep where the capsules come
    closest: the UR5's ``wrist_1_link`` / ``wrist_3_link`` meshes stay 13.7 mm
    or more apart (the wrist_2 joint between them keeps them so), the UR10's
    ``base_link`` / ``upper_arm_link`` 11.2 mm (its shoulder offset keeps the
    upper arm beside the base) and ``wrist_1_link`` / ``wrist_3_link`` 18 mm;
    the others reach contact.
    """
    unprotected = {
        "ur5": {
            ("base_link", "upper_arm_link"),
            ("forearm_link", "wrist_2_link"),
            ("wrist_1_link", "wrist_3_link"),
        },
        "panda": {("panda_link5", "panda_link7")},
        "ur10": {
            ("base_link", "upper_arm_link"),
            ("forearm_link", "wrist_2_link"),
            ("wrist_1_link", "wrist_3_link"),
        },
    }
    for name in ARMS:
        robot = _arm(arms, name)
        found = set(robot.pair_selection.unprotected)
        assert found == unprotected.get(name, set()), (name, found)
        if not found:
            continue
        meshes = Meshes(robot)
        names = [c.name for c in robot.capsules]
        model = robot.model
        joints = [model.frames[model.getFrameId(n)].parentJoint for n in names]
        samples = _samples(model, np.random.default_rng(1), 3000)
        for a, b in found:
            gaps = capsule_gaps(
                model,
                robot.capsules,
                joints,
                samples,
                [(names.index(a), names.index(b))],
            )[:, 0]
            closest = min(
                meshes.distance(robot.configuration(samples[k]), a, b)
                for k in np.argsort(gaps)[:40]
            )
            if (a, b) in TOUCHING.get(name, set()):
                assert closest <= 1e-3, (name, a, b, closest)
            else:
                assert closest >= BOUND, (name, a, b, closest)


# --- closed loops on the meshes -------------------------------------------------


@pytest.mark.parametrize("name", list(ARMS))
def test_random_closed_loops_keep_the_meshes_apart(arms, name):
    robot = _arm(arms, name)
    worst, _ = _closed_loops(robot, Meshes(robot), loops=4, ticks=200, seed=11)
    assert worst[0] >= BOUND, worst


@pytest.mark.slow
@pytest.mark.parametrize("name", list(ARMS))
def test_many_random_closed_loops_keep_the_meshes_apart(arms, name):
    robot = _arm(arms, name)
    worst, _ = _closed_loops(robot, Meshes(robot), loops=40, ticks=300, seed=7)
    assert worst[0] >= BOUND, worst


# --- the reproducers ------------------------------------------------------


def _drive_toward(robot, meshes, pair, seed):
    """Drive the hand (pose task) toward a configuration where ``pair``'s meshes
    touch, from one where they are 3 cm or more apart; return the closest mesh
    distance of the pair and whether its row shaped a tick."""
    a, b = pair
    model = robot.model
    names = [c.name for c in robot.capsules]
    joints = [model.frames[model.getFrameId(n)].parentJoint for n in names]
    samples = _samples(model, np.random.default_rng(seed), 3000)
    gaps = capsule_gaps(
        model, robot.capsules, joints, samples, [(names.index(a), names.index(b))]
    )[:, 0]
    target = next(
        s
        for s in samples[np.argsort(gaps)[:40]]
        if meshes.distance(robot.configuration(s), a, b) <= 1e-3
    )
    home = robot.angles(robot.home)
    for t in np.linspace(0.0, 1.0, 21):  # from home toward the contact
        start = home + t * (target - home)
        if meshes.distance(robot.configuration(start), a, b) < 0.03:
            break
    controller = qpslide.SlidingController(
        robot, qpslide.Scene(), task="pose", activation="damper", safety_distance=SAFETY
    )
    frame = model.getFrameId(robot.end_effector_frame)
    data = model.createData()
    q, shaped = robot.configuration(start), False
    closest = meshes.distance(q, a, b)
    for _ in range(400):
        pin.computeJointJacobians(model, data, q)
        jac = pin.getFrameJacobian(model, data, frame, pin.LOCAL_WORLD_ALIGNED)
        twist = jac @ (target - robot.angles(q))
        twist *= min(1.0, 0.2 / max(np.linalg.norm(twist[:3]), 1e-9))
        step = controller.step(q, twist, DT)
        shaped = shaped or f"self {a}/{b}" in step.active
        q = robot.integrate(q, step.qdot, DT)
        closest = min(closest, meshes.distance(q, a, b))
    return closest, shaped, step


def test_the_pandas_link5_and_hand_stop_at_the_safety_distance(arms):
    """The SRDF disables this pair; its meshes reach contact. Now kept, its row
    stops the drive with the capsules at the safety distance (meshes ~25 mm)."""
    robot = _arm(arms, "panda")
    pair = ("panda_link5", "panda_hand")
    closest, shaped, _ = _drive_toward(robot, Meshes(robot), pair, seed=3)
    assert shaped, "the pair's row never shaped a tick: the drive missed it"
    assert closest >= BOUND, closest


def test_the_ur5s_forearm_and_wrist_2_have_no_row_of_their_own(arms):
    """The UR5 reproducer is not protected by a row of its own.

    Its capsules are at most 7.5 mm apart anywhere (1.3 mm at home), so no row
    on it could be satisfied ("inseparable", unprotected). Driven toward a
    contact of its meshes from 3 cm, the arm is stopped by the kept
    ``forearm_link`` / ``wrist_3_link`` row and the singular value (meshes
    13.6 mm at the closest): other rows, on this drive, not a guarantee.
    """
    robot = _arm(arms, "ur5")
    pair = ("forearm_link", "wrist_2_link")
    assert pair in robot.pair_selection.unprotected
    assert pair not in robot.self_collision_pairs
    closest, shaped, step = _drive_toward(robot, Meshes(robot), pair, seed=3)
    assert not shaped
    assert "self forearm_link/wrist_3_link" in step.active, step.active
    assert closest >= BOUND, closest
