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
    REASONS,
    SWEEP_CLEARANCE,
    SWEEP_SAFETY,
    LinkMeshes,
    capsule_gaps,
    refined_closest,
    segment_distance,
    self_collision_pairs,
    srdf_disabled_pairs,
)
from qpslide.self_collision.sweep import _samples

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
# (kept, dropped "never", "adjacent", "adjacent apart", "never binds",
# "inseparable") at seed 0, 3000 samples
COUNTS = {
    "jaco6": (30, 9, 6, 0, 0, 0),
    "ur5": (19, 0, 7, 0, 1, 0),
    "panda": (29, 12, 7, 1, 0, 0),
    "ur10": (19, 0, 7, 0, 1, 0),
    "xarm7": (18, 3, 7, 0, 0, 0),
}
# The inseparable pairs kept with an allowance [m], and those of them whose
# meshes reach contact without a row (the UR5 reproducer among them).
ALLOWANCES = {
    "ur5": {
        ("base_link", "upper_arm_link"): 0.03,
        ("forearm_link", "wrist_2_link"): 0.01,
    },
    "panda": {("panda_link5", "panda_link7"): 0.01},
    "ur10": {
        ("base_link", "upper_arm_link"): 0.03,
        ("forearm_link", "wrist_2_link"): 0.015,
    },
}
TOUCHING = {
    "ur5": {("base_link", "upper_arm_link"), ("forearm_link", "wrist_2_link")},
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


def _link_meshes(robot):
    return LinkMeshes(robot.model, robot.urdf_path, robot.package_dirs)


def _clear_start(robot, rng, margin=0.05):
    """Random angles within the limits, no kept self pair within the safety
    distance (+ 2 mm), every joint ``margin`` inside its limits."""
    lo = np.where(np.isfinite(robot.lower), robot.lower + margin, -np.pi)
    hi = np.where(np.isfinite(robot.upper), robot.upper - margin, np.pi)
    names = [c.name for c in robot.capsules]
    pairs = [(names.index(a), names.index(b)) for a, b in robot.self_collision_pairs]
    allowances = np.array(
        [robot.self_pair_allowances.get(p, 0.0) for p in robot.self_collision_pairs]
    )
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
        if (gaps + allowances).min() >= SAFETY + 2e-3:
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
    """Run random loops; return the closest non-adjacent mesh pair seen, and
    the closest of the ``TOUCHING`` ones."""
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
            d, pair = meshes.closest(q)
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
        sum(why == reason for why in sel.dropped.values()) for reason in REASONS[1:]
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
            assert why in ("never binds", "inseparable")
            assert not adjacent
    for pair in sel.pairs:
        assert sel.closest[pair] < SWEEP_CLEARANCE <= sel.closest[pair] + 1.0
        assert sel.farthest[pair] + sel.allowances.get(pair, 0.0) >= SWEEP_SAFETY


@pytest.mark.slow
@pytest.mark.parametrize("name", list(ARMS))
def test_dropped_pairs_hold_in_a_sweep_ten_times_denser(arms, name):
    """30,000 samples of another seed, refined from each pair's 8 nearest to
    1 mrad: no pair dropped for its smallest gap comes below its threshold."""
    robot = _arm(arms, name)
    sel = robot.pair_selection
    model = robot.model
    names = [c.name for c in robot.capsules]
    joints = [model.frames[model.getFrameId(n)].parentJoint for n in names]
    threshold = {"never": SWEEP_CLEARANCE, "adjacent apart": SWEEP_SAFETY}
    threshold["never binds"] = 0.0  # the allowed gap of the five arms' pairs
    dropped = [p for p, why in sel.dropped.items() if why in threshold]
    if not dropped:
        pytest.skip("no pair dropped for its smallest gap")
    index = [(names.index(a), names.index(b)) for a, b in dropped]
    samples = _samples(model, np.random.default_rng(12345), 30000)
    gaps = capsule_gaps(model, robot.capsules, joints, samples, index)
    starts = np.stack([samples[np.argsort(g)[:8]] for g in gaps.T])
    refined, _ = refined_closest(
        model, robot.capsules, joints, starts, index, smallest=1e-3
    )
    for pair, low in zip(dropped, np.minimum(refined, gaps.min(axis=0)), strict=True):
        assert low >= threshold[sel.dropped[pair]], (pair, low)


def test_the_sweep_refines_a_sliver_the_samples_miss(arms):
    """The Panda's link0 / link4 are 57.8 mm apart at best in the 3000
    samples; the local search finds them in contact, so the pair is kept."""
    robot = _arm(arms, "panda")
    pair = ("panda_link0", "panda_link4")
    samples = qpslide.self_collision.joint_angles(robot.model, robot.home)[None]
    samples = np.vstack(
        (samples, _samples(robot.model, np.random.default_rng(0), 3000))
    )
    assert _pair_gaps(robot, pair, samples).min() > SWEEP_CLEARANCE
    assert pair in robot.self_collision_pairs
    assert robot.pair_selection.closest[pair] < 0.0


def test_an_srdf_decides_nothing(arms):
    """The Panda's and UR5's SRDFs disable pairs the sweep keeps, among them
    the issue's Panda reproducer; the selection is the same without them."""
    panda, ur5 = _arm(arms, "panda"), _arm(arms, "ur5")
    assert ("panda_link5", "panda_hand") in panda.self_collision_pairs
    assert ("panda_link5", "panda_hand") in panda.pair_selection.srdf_kept
    assert ("forearm_link", "wrist_3_link") in ur5.pair_selection.srdf_kept
    for robot in (panda, ur5):
        bare = self_collision_pairs(
            robot.model, robot.capsules, robot.home, meshes=_link_meshes(robot)
        )
        assert bare.pairs == robot.self_collision_pairs
        assert bare.srdf_kept == ()


def test_the_sweep_is_deterministic_and_cheap(arms):
    robot = _arm(arms, "panda")
    start = time.perf_counter()
    sel = self_collision_pairs(
        robot.model, robot.capsules, robot.home, meshes=_link_meshes(robot)
    )
    spent = time.perf_counter() - start
    assert sel.pairs == robot.self_collision_pairs
    assert sel.closest == robot.pair_selection.closest
    assert sel.allowances == robot.pair_selection.allowances
    assert spent < 1.0, spent  # ~0.1-0.2 s with the meshes' loading


def _pair_gaps(robot, pair, samples):
    names = [c.name for c in robot.capsules]
    model = robot.model
    joints = [model.frames[model.getFrameId(n)].parentJoint for n in names]
    index = [(names.index(pair[0]), names.index(pair[1]))]
    return capsule_gaps(model, robot.capsules, joints, samples, index)[:, 0]


def test_inseparable_pairs_get_allowances_the_meshes_confirm(arms):
    """Each allowance, judged again on the meshes with another seed.

    Where the row lets the capsules come (gap >= safety - allowance), at the
    60 samples nearest that boundary, the meshes are at least the bound apart;
    and the pairs in ``TOUCHING`` do reach contact where the capsules are
    closest: without the row nothing would keep them apart. The "never binds"
    pairs (the UR5's and UR10's ``wrist_1_link`` / ``wrist_3_link``, 6 mm
    apart on their capsules at least, 13.7 and 18 mm on the meshes) stay
    farther apart than their allowed gap everywhere.
    """
    for name in ARMS:
        robot = _arm(arms, name)
        sel = robot.pair_selection
        found = {p: round(v, 6) for p, v in sel.allowances.items()}
        assert found == ALLOWANCES.get(name, {}), (name, found)
        assert robot.self_pair_allowances == sel.allowances
        assert sel.unprotected == ()
        if not found:
            continue
        meshes = Meshes(robot)
        samples = _samples(robot.model, np.random.default_rng(1), 3000)
        for (a, b), allowance in found.items():
            assert (a, b) in robot.self_collision_pairs
            gaps = _pair_gaps(robot, (a, b), samples)
            above = np.flatnonzero(gaps >= SAFETY - allowance)
            nearest = above[np.argsort(gaps[above])[:60]]
            closest = min(
                meshes.distance(robot.configuration(samples[k]), a, b) for k in nearest
            )
            assert closest >= BOUND, (name, a, b, closest)
            touching = min(
                meshes.distance(robot.configuration(samples[k]), a, b)
                for k in np.argsort(gaps)[:40]
            )
            assert (touching <= 1e-3) == ((a, b) in TOUCHING.get(name, set()))
        for pair, why in sel.dropped.items():
            if why == "never binds":
                assert pair == ("wrist_1_link", "wrist_3_link")
                assert sel.closest[pair] >= 0.005


def test_the_allowance_is_taken_off_the_pairs_second_capsule(arms):
    """At the UR5's home its forearm / wrist_2 capsules are 1.3 mm apart: the
    tick's record of the pair says 11.3 mm (allowance 1 cm), and no row pushes
    the arm: a zero command leaves it still."""
    robot = _arm(arms, "ur5")
    pair = ("forearm_link", "wrist_2_link")
    gap = _pair_gaps(
        robot, pair, qpslide.self_collision.joint_angles(robot.model, robot.home)[None]
    )[0]
    assert 0.0 < gap < 0.002
    controller = qpslide.SlidingController(robot, qpslide.Scene(), activation="damper")
    tick = controller.step(robot.home, np.zeros(3), DT)
    records = controller._proximities(robot.kinematics(robot.home))
    (record,) = [r for r in records if (r.link, r.other) == pair]
    assert record.distance == pytest.approx(gap + 0.01, abs=1e-9)
    assert tick.min_clearance >= SAFETY
    np.testing.assert_allclose(tick.qdot, 0.0, atol=1e-12)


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


def _drive_toward(robot, meshes, pair, target, self_pairs=None):
    """Drive the hand (pose task) from home toward the joint angles ``target``,
    where ``pair``'s meshes touch, the twist each tick ``J (target - q)``
    (0.2 m/s at most); return the closest mesh distance of the pair, whether
    its row shaped a tick, and the last step. ``self_pairs``: the
    controller's (None: the robot's)."""
    a, b = pair
    model = robot.model
    assert meshes.distance(robot.configuration(target), a, b) <= 1e-3
    start = robot.angles(robot.home)
    controller = qpslide.SlidingController(
        robot,
        qpslide.Scene(),
        task="pose",
        activation="damper",
        safety_distance=SAFETY,
        self_pairs=self_pairs,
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


def _srdfs(robot):
    """The pairs the shipped SRDF left (what qpslide checked before)."""
    share = robots.example_robot_data(_UR10)[1]
    srdf = {
        "ur5": "ur_description/srdf/ur5.srdf",
        "panda": "panda_description/srdf/panda.srdf",
    }
    disabled = srdf_disabled_pairs(
        share / "example-robot-data/robots" / srdf[robot.name]
    )
    return [p for p in robot.self_collision_pairs if frozenset(p) not in disabled]


def test_the_pandas_link5_and_hand_stop_at_the_safety_distance(arms):
    """The SRDF disables this pair; its meshes reach contact. Now kept, its row
    stops the drive with the capsules at the safety distance (meshes ~25 mm)."""
    robot = _arm(arms, "panda")
    pair = ("panda_link5", "panda_hand")
    meshes = Meshes(robot)
    target = robot.angles(robot.home)
    # joint 6 folds the hand back onto link 5 (home: π/2, π/4)
    target[5], target[6] = 0.4, -0.8
    closest, shaped, _ = _drive_toward(robot, meshes, pair, target)
    assert shaped, "the pair's row never shaped a tick: the drive missed it"
    assert closest >= BOUND, closest
    unchecked, _, _ = _drive_toward(robot, meshes, pair, target, _srdfs(robot))
    assert unchecked <= 1e-3, unchecked  # with the SRDF's pairs: contact


def test_the_ur5s_forearm_and_wrist_2_stop_at_the_safety_distance(arms):
    """The SRDF disables this pair and its meshes reach contact; its capsules
    are within 1 cm everywhere (1.3 mm at home). Kept with a 1 cm allowance,
    its row stops the drive toward contact with the meshes apart."""
    robot = _arm(arms, "ur5")
    pair = ("forearm_link", "wrist_2_link")
    target = robot.angles(robot.home)
    # wrist_1 folds wrist_2 back onto the forearm (home: -π/2, -π/2)
    target[3], target[4] = 1.5, 0.0
    meshes = Meshes(robot)
    closest, shaped, _ = _drive_toward(robot, meshes, pair, target)
    assert shaped, "the pair's row never shaped a tick: the drive missed it"
    assert closest >= BOUND, closest
    unchecked, _, _ = _drive_toward(robot, meshes, pair, target, _srdfs(robot))
    assert unchecked <= 1e-3, unchecked  # with the SRDF's pairs: contact


def test_always_near_pairs_get_the_dampers_rows_under_the_paper_activation(arms):
    """The UR5's forearm / wrist_2 are within the detection distance in every
    configuration: with ``activation="paper"`` its row is the damper's
    (``b < 0``: a slow approach), the forearm / wrist_3 row (farther apart
    somewhere) keeps the paper's ``b = 0``."""
    robot = _arm(arms, "ur5")
    sel = robot.pair_selection
    near, far = ("forearm_link", "wrist_2_link"), ("forearm_link", "wrist_3_link")
    assert sel.farthest[near] + sel.allowances[near] < DETECTION_DISTANCE
    assert sel.farthest[far] > DETECTION_DISTANCE
    controller = qpslide.SlidingController(robot, qpslide.Scene())
    rows = controller.contact.rows(controller.tick_input(robot.home, DT))
    offsets = dict(zip(rows.labels, np.asarray(rows.offsets).tolist(), strict=True))
    assert offsets["self forearm_link/wrist_3_link"] == 0.0
    damper = qpslide.SlidingController(robot, qpslide.Scene(), activation="damper")
    expected = damper.contact.rows(damper.tick_input(robot.home, DT))
    b = dict(zip(expected.labels, np.asarray(expected.offsets).tolist(), strict=True))
    assert (
        offsets["self forearm_link/wrist_2_link"] == b["self forearm_link/wrist_2_link"]
    )
    assert offsets["self forearm_link/wrist_2_link"] < 0.0
