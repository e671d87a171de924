"""The control tick's cheaper paths give what the general paths give."""

from __future__ import annotations

import math

import numpy as np
import pytest

import qpslide
from qpslide import Box, HalfSpaces, InvalidInputError, Scene, Sphere
from qpslide.capsule import Capsule
from qpslide.errors import ConfigurationError
from qpslide.geometry import HalfSpaceZone
from qpslide.limitations import Rows
from qpslide.proximity import (
    cull,
    obstacle_proximities,
    proximities,
    segment_proximities,
    self_pair_indices,
)
from qpslide.proximity.capsules import _Capsules
from qpslide.proximity.scene_cache import _cache
from qpslide.robot import JOINT_LIMIT_TOLERANCE
from qpslide.robots import JACO3_SELF_COLLISION_PAIRS, jaco3


@pytest.fixture(scope="module")
def robot():
    return jaco3()


def random_rotation(rng):
    q, r = np.linalg.qr(rng.normal(size=(3, 3)))
    q = q * np.sign(np.diag(r))
    return q if np.linalg.det(q) > 0 else -q


def test_box_culling_drops_only_boxes_beyond_reach():
    rng = np.random.default_rng(11)
    boxes = [
        Box(
            center=rng.uniform(-1, 1, 3),
            size=rng.uniform(0.05, 1.5, 3),
            rotation=random_rotation(rng),
        )
        for _ in range(40)
    ]
    scene = Scene(boxes)
    d = 0.05
    capsules = [
        Capsule(f"l{i}", *rng.uniform(-1, 1, (2, 3)), rng.uniform(0.02, 0.08))
        for i in range(6)
    ]
    kept = set(cull(_Capsules(capsules), _cache(scene), d))
    dropped_by_boxes = 0
    for m, c in enumerate(capsules):
        for k, box in enumerate(boxes):
            if (m, k) in kept:
                continue
            # the true distance, through coal, of a dropped pair
            (record,) = obstacle_proximities([c], Scene([box]), 10.0)
            assert record.distance >= d
            u = c.p1 - c.p0
            t = np.clip((box.center - c.p0) @ u / (u @ u), 0.0, 1.0)
            gap = np.linalg.norm(box.center - c.p0 - t * u)
            if gap < box.bounding_radius + c.radius + d - 1e-3:
                dropped_by_boxes += 1  # the bounding sphere alone would keep it
    assert dropped_by_boxes > 0


def mixed_scene():
    return Scene(
        [
            Box(center=(0, -0.9, 0.7), size=(2, 0.5, 2), name="wall"),
            Sphere(center=(0.0, 0.15, 0.70), radius=0.03, name="ball"),
            HalfSpaceZone(point=(0, 0, 0.1), normal=(0, 0, 1), name="floor"),
        ]
    )


def test_segment_proximities_equal_the_capsule_path(robot):
    scene = mixed_scene()
    rng = np.random.default_rng(2)
    pairs = self_pair_indices(
        [c.name for c in robot.capsules], JACO3_SELF_COLLISION_PAIRS
    )
    seen = 0
    for _ in range(30):
        angles = np.array(
            [rng.uniform(-math.pi, math.pi)]
            + [rng.uniform(robot.lower[k], robot.upper[k]) for k in (1, 2)]
        )
        state = robot.kinematics(robot.configuration(angles))
        fast = segment_proximities(
            state.capsule_names,
            state.capsule_segments_world,
            state.capsule_radii,
            scene,
            0.3,
            pairs,
        )
        slow = proximities(state.capsules_world, scene, 0.3, JACO3_SELF_COLLISION_PAIRS)
        assert len(fast) == len(slow)
        for a, b in zip(fast, slow, strict=True):
            assert (a.link, a.other, a.kind) == (b.link, b.other, b.kind)
            assert a.distance == pytest.approx(b.distance, abs=1e-9)
            np.testing.assert_allclose(a.normal, b.normal, atol=1e-6)
        seen += len(fast)
    assert seen > 30


def test_segment_proximities_reject_non_finite_segments(robot):
    state = robot.kinematics(robot.home)
    segments = state.capsule_segments_world.copy()
    segments[2, 1, 0] = np.nan
    with pytest.raises(InvalidInputError, match="capsules"):
        segment_proximities(
            state.capsule_names, segments, state.capsule_radii, mixed_scene(), 0.05
        )


@pytest.mark.parametrize(
    ("change", "match"),
    [
        (lambda A, b: (np.where(A == A[1, 1], np.nan, A), b), "normals"),
        (lambda A, b: (A, np.where(b == b[2], np.inf, b)), "offsets"),
        (lambda A, b: (np.vstack([A[:3], np.zeros((1, 3))]), b), "zero normal"),
        (lambda A, b: (A, b[:3]), "offsets"),
        (lambda A, b: (np.full((4, 3), 1e200), b), None),  # norms overflow: accepted
    ],
)
def test_of_floats_checks_arrays_as_the_constructor(change, match):
    rng = np.random.default_rng(6)
    A, b = change(rng.normal(size=(4, 3)), rng.normal(size=4))
    labels = ["a", "b", "c", "d"]
    if match is None:
        fast = HalfSpaces.of_floats(A.tolist(), b.tolist(), labels, 3)
        slow = HalfSpaces(A, b, labels)
        np.testing.assert_array_equal(fast.unit_normals, slow.unit_normals)
        return
    with pytest.raises(InvalidInputError, match=match) as slow:
        HalfSpaces(A, b, labels)
    with pytest.raises(InvalidInputError, match=match) as fast:
        HalfSpaces.of_floats(A.tolist(), b.tolist(), labels, 3)
    assert str(fast.value) == str(slow.value)


def test_of_floats_label_count_is_checked():
    with pytest.raises(InvalidInputError, match="labels"):
        HalfSpaces.of_floats(np.eye(3).tolist(), [0.0] * 3, ["a", "b"], 3)


def test_configuration_check_at_the_tolerances(robot):
    q = robot.configuration([0.3, 2.0, 3.0])
    lo2, hi3 = robot.lower[1], robot.upper[2]
    for value, ok in (
        (lo2 - 0.5 * JOINT_LIMIT_TOLERANCE, True),
        (lo2 - 2.0 * JOINT_LIMIT_TOLERANCE, False),
    ):
        p = q.copy()
        p[2] = value  # joint 2 (q[0:2] is joint 1's cos, sin)
        if ok:
            assert robot.check_configuration(p) is not None
        else:
            with pytest.raises(ConfigurationError, match="outside its limits"):
                robot.check_configuration(p)
    p = q.copy()
    p[3] = hi3 + 2.0 * JOINT_LIMIT_TOLERANCE
    with pytest.raises(ConfigurationError, match="outside its limits"):
        robot.check_configuration(p)
    for scale, ok in ((1 + 0.4e-6, True), (1 + 0.8e-6, True), (1 + 1.5e-6, False)):
        # |c^2 + s^2 - 1| = scale - 1: the fast check passes 0.4e-6 only, the
        # numpy check decides 0.8e-6 (accepted) and 1.5e-6 (rejected)
        p = q.copy()
        p[:2] *= math.sqrt(scale)
        if ok:
            robot.check_configuration(p)
        else:
            with pytest.raises(ConfigurationError, match="norm"):
                robot.check_configuration(p)
    for bad in (math.nan, math.inf):
        p = q.copy()
        p[3] = bad
        with pytest.raises(ConfigurationError, match="non-finite"):
            robot.check_configuration(p)


def test_of_floats_is_the_constructor():
    """The control tick's lane (Python floats) gives the constructor's value."""
    rng = np.random.default_rng(15)
    for n in (2, 3):
        A, b = (
            rng.normal(size=(5, n)) * 10.0 ** rng.uniform(-3, 3, (5, 1)),
            rng.normal(size=5),
        )
        labels = tuple("abcde")
        fast = HalfSpaces.of_floats(A.tolist(), b.tolist(), labels, n)
        slow = HalfSpaces(A, b, labels)
        for name in ("normals", "offsets", "norms", "unit_normals", "unit_offsets"):
            np.testing.assert_allclose(
                getattr(fast, name), getattr(slow, name), rtol=1e-15, atol=0
            )
            assert not getattr(fast, name).flags.writeable
        assert fast.python_rows()[3] == slow.python_rows()[3]
        assert (fast.labels, fast.m, fast.n) == (slow.labels, slow.m, slow.n)
    empty = HalfSpaces.of_floats([], [], (), 3)
    assert (empty.m, empty.n, empty.normals.shape) == (0, 3, (0, 3))


@pytest.mark.parametrize(
    ("normals", "offsets", "labels", "match"),
    [
        ([(0.0, 0.0, 1.0), (math.nan, 0.0, 1.0)], [0.0, 0.0], "ab", "normals"),
        ([(0.0, 0.0, 1.0), (1.0, 0.0, 1.0)], [0.0, math.inf], "ab", "offsets"),
        ([(0.0, 0.0, 1.0), (0.0, 0.0, 0.0)], [0.0, 0.0], "ab", "zero normal"),
        ([(0.0, 0.0, 1.0), (1.0, 0.0)], [0.0, 0.0], "ab", "normals"),
        ([(0.0, 0.0, 1.0)], [0.0, 0.0], "ab", "offsets"),
        ([(0.0, 0.0, 1.0)], [0.0], "ab", "labels"),
    ],
)
def test_of_floats_checks_as_the_constructor(normals, offsets, labels, match):
    with pytest.raises(InvalidInputError, match=match):
        HalfSpaces.of_floats(normals, offsets, tuple(labels), 3)


@pytest.mark.parametrize("n", [6, 7])
def test_of_arrays_is_the_constructor_and_the_floats_lane(n):
    """The joint-space tick's lane (arrays kept) gives the constructor's value,
    and of_floats' to the last bit (rows of fewer than 8 numbers)."""
    rng = np.random.default_rng(17)
    A = rng.normal(size=(9, n)) * 10.0 ** rng.uniform(-3, 3, (9, 1))
    b = rng.normal(size=9)
    labels = tuple("abcdefghi")
    fast = HalfSpaces.of_arrays(A.copy(), b.copy(), labels)
    slow = HalfSpaces(A, b, labels)
    lane = HalfSpaces.of_floats(A.tolist(), b.tolist(), labels, n)
    for name in ("normals", "offsets", "norms", "unit_normals", "unit_offsets"):
        np.testing.assert_allclose(
            getattr(fast, name), getattr(slow, name), rtol=1e-15, atol=0
        )
        np.testing.assert_array_equal(getattr(fast, name), getattr(lane, name))
        assert not getattr(fast, name).flags.writeable
    assert (fast.labels, fast.m, fast.n) == (labels, 9, n)


@pytest.mark.parametrize(
    ("change", "match"),
    [
        ({"normal": math.nan}, "normals"),
        ({"normal": math.inf}, "normals"),
        ({"offset": math.inf}, "offsets"),
        ({"offset": math.nan}, "offsets"),
        ({"zero": True}, "zero normal"),
        ({"labels": 2}, "labels"),
    ],
)
def test_of_arrays_checks_as_the_constructor(change, match):
    A, b = np.ones((3, 6)), np.zeros(3)
    labels: tuple[str, ...] = ("a", "b", "c")
    if "normal" in change:
        A[1, 4] = change["normal"]
    if "offset" in change:
        b[2] = change["offset"]
    if "zero" in change:
        A[0] = 0.0
    if "labels" in change:
        labels = labels[: change["labels"]]
    with pytest.raises(InvalidInputError, match=match):
        HalfSpaces.of_arrays(A, b, labels)


def test_joint_space_rows_stay_arrays_with_the_floats_values():
    # Rows built from arrays stay arrays through concatenate, capped and
    # halfspaces (the joint-space tick); the values are the floats lane's
    rng = np.random.default_rng(18)
    A, b = rng.normal(size=(5, 6)), -np.abs(rng.normal(size=5))
    B, c = rng.normal(size=(4, 6)), -np.abs(rng.normal(size=4))
    c[1] = 3.0  # a recovery asking more than the cap below
    first, second = Rows.build(A, b, "abcde"), Rows.build(B, c, "fghi")
    assert first._floats is None and second._floats is None
    both = Rows.concatenate([first, Rows.empty(), second])
    assert both._floats is None and both.labels == tuple("abcdefghi")
    floats = Rows.concatenate(
        [
            Rows.of_floats(A.tolist(), b.tolist(), "abcde"),
            Rows.of_floats(B.tolist(), c.tolist(), "fghi"),
        ]
    )
    for speed in (100.0, 0.5):  # nothing lowered; row g lowered
        mine, theirs = both.capped(speed), floats.capped(speed)
        assert mine.slowed == theirs.slowed == (("g",) if speed < 1 else ())
        ours, ref = mine.halfspaces(6), theirs.halfspaces(6)
        for name in ("normals", "offsets", "norms", "unit_normals", "unit_offsets"):
            np.testing.assert_array_equal(getattr(ours, name), getattr(ref, name))
        assert ours.labels == ref.labels
    mixed = Rows.concatenate([first, Rows.of_floats(B.tolist(), c.tolist(), "fghi")])
    np.testing.assert_array_equal(mixed.halfspaces(6).normals, np.vstack([A, B]))
    with pytest.raises(InvalidInputError, match="dimension 6"):
        Rows.build(A[:, :3], b, "abcde").halfspaces(6)
    dropped = Rows.build(np.vstack([A, np.zeros(6)]), [*b, 1.0], "abcdez")
    assert dropped.labels == tuple("abcde") and dropped.unavoidable == ("z",)


def test_rows_of_floats_are_rows_built_from_arrays():
    rng = np.random.default_rng(16)
    A, b = rng.normal(size=(6, 3)), rng.normal(size=6)
    A[2] = 0.0  # a zero normal with b > 0: dropped, reported unavoidable
    b[2] = 1.0
    A[4] = 1e-12  # dropped, b <= 0: not reported
    b[4] = -1.0
    labels = [f"r{i}" for i in range(6)]
    fast, slow = (
        Rows.of_floats(A.tolist(), b.tolist(), labels),
        Rows.build(A, b, labels),
    )
    np.testing.assert_array_equal(fast.normals, slow.normals)
    np.testing.assert_array_equal(fast.offsets, slow.offsets)
    assert fast.labels == slow.labels == ("r0", "r1", "r3", "r5")
    assert fast.unavoidable == slow.unavoidable == ("r2",)
    both = Rows.concatenate([fast, Rows.empty(), slow])
    assert both.labels == fast.labels + slow.labels
    np.testing.assert_array_equal(both.normals, np.vstack([fast.normals, slow.normals]))
    problem = both.halfspaces()
    np.testing.assert_allclose(problem.normals, both.normals, rtol=0, atol=0)


@pytest.mark.parametrize("bad", [math.nan, math.inf])
def test_a_broken_normal_is_refused_not_dropped(bad):
    # A zero normal is dropped (no velocity moves that distance); a NaN one is
    # a broken limitation: dropping it would let the arm drive into it.
    for b in (0.0, -1.0, 1.0):
        for rows in (
            Rows.of_floats([(1.0, 0.0, 0.0), (bad, 0.0, 1.0)], [0.0, b], ["ok", "x"]),
            Rows.build(np.array([[1.0, 0.0, 0.0], [bad, 0.0, 1.0]]), [0.0, b], "ab"),
        ):
            assert len(rows) == 2 and rows.unavoidable == ()
            with pytest.raises(InvalidInputError, match="normals"):
                rows.halfspaces()


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_a_zero_normal_with_a_broken_offset_is_refused_not_dropped(bad):
    rows = Rows.of_floats([(0.0, 0.0, 0.0), (1.0, 0.0, 0.0)], [bad, 0.0], "xy")
    assert rows.labels == ("x", "y") and rows.unavoidable == ()
    with pytest.raises(InvalidInputError, match="offsets"):
        rows.halfspaces()
    fine = Rows.of_floats([(0.0, 0.0, 0.0), (1.0, 0.0, 0.0)], [-1.0, 0.0], "xy")
    assert fine.labels == ("y",)  # a zero normal with a finite offset: dropped


def test_a_limitation_with_a_nan_row_stops_the_tick(robot):
    class Broken:
        def rows(self, tick):
            return Rows.of_floats([(math.nan, 0.0, 0.0)], [0.0], ["broken"])

    strict = qpslide.SlidingController(
        robot, qpslide.Scene(), extra=[Broken()], strict=True
    )
    with pytest.raises(InvalidInputError, match="normals"):
        strict.step(robot.home, np.array([0.1, 0.0, 0.0]), 0.01)
    ctrl = qpslide.SlidingController(robot, qpslide.Scene(), extra=[Broken()])
    step = ctrl.step(robot.home, np.array([0.1, 0.0, 0.0]), 0.01)
    assert step.status == "stopped" and "normals" in step.reason
    assert not step.qdot.any()


def test_tick_input_floats_are_its_arrays(robot):
    import copy
    import pickle

    from qpslide.limitations import TickInput

    ctrl = qpslide.SlidingController(robot, Scene())
    q = robot.configuration(np.array([0.3, 2.0, 4.0]))
    fast = ctrl.tick_input(q, 0.01)  # built from floats: arrays on first read
    J = fast.state.ee_jacobian
    slow = TickInput(  # built from arrays: floats on first read
        fast.state, robot.angles(q), J, np.linalg.inv(J), fast.det_jacobian, (), 0.01
    )
    np.testing.assert_allclose(
        fast.jacobian_inverse, np.linalg.inv(J), rtol=1e-12, atol=1e-12
    )
    for tick in (fast, slow, pickle.loads(pickle.dumps(fast)), copy.copy(slow)):
        np.testing.assert_array_equal(tick.angles, robot.angles(q))
        assert tick.angle_values == tuple(robot.angles(q).tolist())
        np.testing.assert_array_equal(tick.jacobian, J)
        assert tick.jacobian_inverse_rows == tuple(
            map(tuple, tick.jacobian_inverse.tolist())
        )
        assert tick.dt == 0.01 and tick.proximities == ()
    assert fast.det_jacobian == pytest.approx(np.linalg.det(J), rel=1e-12)
    with pytest.raises(AttributeError):
        fast.dt = 0.02
    with pytest.raises(AttributeError):
        del slow.state
    with pytest.raises(ValueError):
        fast.angles[0] = 1.0  # built here: read-only


def test_a_tick_input_does_not_follow_its_callers_arrays(robot):
    import pickle

    from qpslide.limitations import TickInput
    from qpslide.limitations.activation import Activation
    from qpslide.limitations.singularity import ElbowSingularity

    q = robot.configuration(np.array([0.3, 2.0, 3.0]))  # 0.14 rad from the elbow
    state = robot.kinematics(q)
    angles, J = robot.angles(q), np.array(state.ee_jacobian)
    tick = TickInput(state, angles, J, np.linalg.inv(J), np.linalg.det(J), (), 0.01)
    elbow = ElbowSingularity(Activation("paper", 0.25, 0.15, 0.5, 0.2))
    assert elbow.rows(tick).labels == ("elbow singularity",)
    angles[2] = 1.0  # the caller reuses its array: the tick keeps its values
    J[:] = 0.0
    assert tick.angles[2] == 3.0 and tick.angle_values[2] == 3.0
    assert elbow.rows(tick).labels == ("elbow singularity",)
    assert np.all(tick.jacobian != 0.0)
    for copy in (tick, pickle.loads(pickle.dumps(tick))):
        for array in (copy.angles, copy.jacobian, copy.jacobian_inverse):
            with pytest.raises(ValueError):
                array[0] = 0.0
    for bad in (None, np.full(3, np.nan), "abc", 10**400):
        with pytest.raises(InvalidInputError, match="angles"):
            TickInput(state, bad, J, J, 1.0)
    with pytest.raises(InvalidInputError, match="jacobian"):
        TickInput(state, angles, np.ones(3), J, 1.0)
    for shapes in ((np.eye(2), J), (J, np.ones((3, 4)))):
        with pytest.raises(InvalidInputError, match="shape"):
            TickInput(state, angles, *shapes, 1.0)
    for det, dt in ((1.0, math.nan), (1.0, 0.0), (1.0, -0.01), (None, 0.01)):
        with pytest.raises(InvalidInputError, match="dt"):
            TickInput(state, angles, J, J, det, (), dt)
    for records in ([1], None):
        with pytest.raises(InvalidInputError, match="Proximity records"):
            TickInput(state, angles, J, J, 1.0, records)


def test_kinematic_floats_are_the_arrays(robot):
    rng = np.random.default_rng(17)
    for _ in range(10):
        state = robot.kinematics(robot.configuration(rng.uniform(0.9, 5.3, 3)))
        np.testing.assert_array_equal(state.ee_position, state.ee_point)
        np.testing.assert_array_equal(state.ee_jacobian, state.ee_jacobian_rows)
        np.testing.assert_array_equal(
            state.capsule_segments_world.reshape(-1, 6), state.segments
        )
        for k in range(len(robot.capsules)):
            p, n = rng.normal(size=3), rng.normal(size=3)
            expected = n @ state.capsule_point_jacobians([k], p[None])[0]
            got = state.normal_jacobian(k, p.tolist(), n.tolist())
            np.testing.assert_allclose(got, expected, rtol=0, atol=1e-14)


# ------------------------------------------------ the review's regressions


def test_records_and_steps_pickle_and_copy(robot):
    import copy
    import pickle

    scene = Scene([Box(center=(0.0, -0.55, 0.7), size=(2.0, 0.5, 2.0), name="wall")])
    ctrl = qpslide.SlidingController(robot, scene)
    q = robot.home
    for _ in range(60):  # until the wall is met
        step = ctrl.step(q, [0.0, -0.1, 0.0], 0.01)
        q = robot.integrate(q, step.qdot, 0.01)
    assert step.proximities
    record = step.proximities[0]
    for clone in (
        copy.copy(record),
        copy.deepcopy(record),
        pickle.loads(pickle.dumps(record)),
    ):
        assert (clone.link, clone.other, clone.kind, clone.distance) == (
            record.link,
            record.other,
            record.kind,
            record.distance,
        )
        np.testing.assert_array_equal(clone.normal, record.normal)
    with pytest.raises(AttributeError):
        del record.distance
    again = pickle.loads(pickle.dumps(step))
    np.testing.assert_array_equal(again.qdot, step.qdot)
    rows = pickle.loads(pickle.dumps(Rows.of_floats([(0.0, 0.0, 1.0)], [0.5], ["z"])))
    assert rows.labels == ("z",) and rows.offsets.tolist() == [0.5]


def test_segment_proximities_refuse_duplicate_names():
    """The temporal culling keys on names: two capsules of one name would share
    (and lose) bounds, so the tick's path refuses them as proximities() does."""
    scene = Scene([Sphere(center=(0.0, 0.0, 0.0), radius=0.05)])
    segments = np.array([[[0.1, 0, 0], [0.2, 0, 0]], [[0.0, 0.1, 0], [0.0, 0.2, 0]]])
    with pytest.raises(InvalidInputError, match="unique"):
        segment_proximities(("link", "link"), segments, [0.01, 0.01], scene, 0.1)


def test_capsule_placed_along_minus_z_with_a_subnormal_tilt():
    """a_x^2 + a_y^2 underflows: the pose must stay finite (half turn about x)."""
    box = Box(center=(0.0, 0.0, -0.2), size=(1.0, 1.0, 0.2), name="box")
    tilted = Capsule("c", np.array([0.0, 0.0, 0.2]), np.array([1e-156, 0.0, 0.0]), 0.05)
    straight = Capsule("c", np.array([0.0, 0.0, 0.2]), np.array([0.0, 0.0, 0.0]), 0.05)
    (a,) = obstacle_proximities([tilted], Scene([box]), 1.0)
    (b,) = obstacle_proximities([straight], Scene([box]), 1.0)
    assert a.distance == pytest.approx(b.distance, abs=1e-9)
    assert a.distance == pytest.approx(0.05, abs=1e-9)


def test_float_values_are_immutable_copies():
    normals, offsets = [[0.0, 0.0, 2.0], [1.0, 0.0, 0.0]], [0.5, 0.0]
    rows = Rows.of_floats(normals, offsets, ["a", "b"])
    problem = HalfSpaces.of_floats(normals, offsets, ("a", "b"), 3)
    normals[0][2], offsets[0] = 7.0, 9.0  # the caller's lists change afterwards
    np.testing.assert_array_equal(rows.normals, [[0, 0, 2], [1, 0, 0]])
    np.testing.assert_array_equal(problem.normals, [[0, 0, 2], [1, 0, 0]])
    np.testing.assert_array_equal(problem.offsets, [0.5, 0.0])
    assert all(type(part) is tuple for part in rows.floats())
    with pytest.raises(AttributeError):
        rows.labels = ("x", "y")
    with pytest.raises(AttributeError):
        problem.normals = np.eye(3)


@pytest.mark.parametrize(
    "labels", [lambda: None, lambda: "ab", lambda: iter(["a", "b"])]
)
def test_of_floats_hands_odd_labels_to_the_constructor(labels):
    normals, offsets = [(0.0, 0.0, 1.0), (1.0, 0.0, 0.0)], [0.0, 0.0]
    try:
        expected = HalfSpaces(normals, offsets, labels())
    except InvalidInputError as err:
        with pytest.raises(InvalidInputError) as caught:
            HalfSpaces.of_floats(normals, offsets, labels(), 3)
        assert str(caught.value) == str(err)
        return
    got = HalfSpaces.of_floats(normals, offsets, labels(), 3)
    assert got.labels == expected.labels


def test_robot_end_effector_arrays_are_the_callers(robot):
    J = robot.end_effector_jacobian(robot.home)
    J *= 2.0  # a new, writable array, as before
    p = robot.end_effector_position(robot.home)
    p += 1.0
    np.testing.assert_allclose(robot.end_effector_jacobian(robot.home) * 2.0, J)


def test_contact_rows_of_a_two_dof_robot():
    """Not the controller's 3x3 case: the general path, J^-1 a pseudo-inverse."""
    import pinocchio as pin

    from qpslide.limitations import TickInput
    from qpslide.limitations.activation import Activation
    from qpslide.limitations.contact import ContactLimitation
    from qpslide.robot import Robot

    model = pin.Model()
    j1 = model.addJoint(0, pin.JointModelRZ(), pin.SE3.Identity(), "j1")
    j2 = model.addJoint(
        j1, pin.JointModelRY(), pin.SE3(np.eye(3), np.array([0, 0, 0.3])), "j2"
    )
    model.lowerPositionLimit[:] = -3.0
    model.upperPositionLimit[:] = 3.0
    model.addFrame(pin.Frame("l2", j2, pin.SE3.Identity(), pin.FrameType.BODY))
    robot2 = Robot(
        model,
        end_effector_frame="l2",
        end_effector_offset=(0.3, 0, 0),
        capsules=[Capsule("l2", np.zeros(3), np.array([0.3, 0, 0]), 0.03)],
    )
    q = np.array([0.2, 0.4])
    state = robot2.kinematics(q)
    records = proximities(
        state.capsules_world, Scene([Sphere(center=(0.3, 0.1, 0.2), radius=0.05)]), 0.2
    )
    J = state.ee_jacobian
    tick = TickInput(state, robot2.angles(q), J, np.linalg.pinv(J), 0.0, records, 0.01)
    rows = ContactLimitation(robot2, Activation("paper", 0.2, 0.01, 0.1, 0.02)).rows(
        tick
    )
    (p,) = records
    expected = p.normal @ state.point_jacobian("l2", p.point) @ np.linalg.pinv(J)
    np.testing.assert_allclose(rows.normals[0], expected, atol=1e-12)
