"""Tests of qpslide.limitations: every row checked against finite differences.

The reference quantities are computed independently of the code under test:
joint velocities from ``np.linalg.inv`` of the Jacobian, point velocities and
distance rates by central finite differences of positions and distances along
``q(t) = q ⊕ t J^-1 v``.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

from qpslide.errors import InvalidInputError
from qpslide.geometry import HalfSpaceZone, Sphere
from qpslide.limitations import Limitation, Rows, TickInput
from qpslide.limitations.activation import Activation
from qpslide.limitations.contact import ContactLimitation
from qpslide.limitations.joint_limits import JointLimits, locked_joint_normal
from qpslide.limitations.singularity import (
    ELBOW_LABEL,
    SHOULDER_LABEL,
    ElbowSingularity,
    ShoulderSingularity,
)
from qpslide.proximity import Proximity, proximities, self_proximities
from qpslide.robots import (
    JACO3_SELF_COLLISION_PAIRS,
    JACO3_SHOULDER_AXIS_DIRECTION,
    JACO3_SHOULDER_AXIS_POINT,
    jaco3,
)
from qpslide.scene import Scene

EPS = 1e-6  # finite-difference step [s] along q ⊕ t qdot
P = "j2s6s200_"


@pytest.fixture(scope="module")
def robot():
    return jaco3()


def tick_of(robot, q, records=(), dt=0.01) -> TickInput:
    state = robot.kinematics(q)
    J = np.array(state.ee_jacobian)
    return TickInput(
        state,
        robot.angles(q),
        J,
        np.linalg.inv(J),
        float(np.linalg.det(J)),
        tuple(records),
        dt,
    )


def along(robot, q, v, t):
    """Configuration after t seconds at the joint velocity J^-1 v (fixed)."""
    J = robot.kinematics(q).ee_jacobian
    return robot.integrate(q, np.linalg.solve(J, v), t)


def fd(robot, q, v, f):
    """Central difference of f(q(t)) at t = 0 along qdot = J^-1 v."""
    return (f(along(robot, q, v, EPS)) - f(along(robot, q, v, -EPS))) / (2 * EPS)


def attached(robot, q, link, point):
    """f(q') = world position of the point of ``link`` that is at ``point`` at q."""
    model, data = robot.model, robot.model.createData()
    joint = model.frames[model.getFrameId(link)].parentJoint
    pin.forwardKinematics(model, data, q)
    local = data.oMi[joint].actInv(np.asarray(point, dtype=float))

    def position(q2):
        pin.forwardKinematics(model, data, q2)
        return data.oMi[joint].act(local)

    return position


def random_configurations(robot, n, seed):
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < n:
        th = np.array(
            [
                rng.uniform(-math.pi, math.pi),
                rng.uniform(robot.lower[1] + 0.2, robot.upper[1] - 0.2),
                rng.uniform(robot.lower[2] + 0.2, robot.upper[2] - 0.2),
            ]
        )
        J = robot.kinematics(robot.configuration(th)).ee_jacobian
        if np.linalg.cond(J) < 50:
            out.append(robot.configuration(th))
    return out


# --------------------------------------------------------------------------- #
# Activation
# --------------------------------------------------------------------------- #


def test_paper_activation_is_zero_between_safety_and_detection():
    act = Activation("paper", 0.05, 0.01, recovery_speed=0.02)
    d = np.linspace(0.01, 0.0499, 50)
    assert np.all(act.offsets(d, 0.01) == 0.0)
    assert all(act.offset(x, 0.01) == 0.0 for x in d.tolist())


def test_damper_activation_formula_and_one_tick_guarantee():
    d_i, d_s, xi = 0.05, 0.01, 0.1
    act = Activation("damper", d_i, d_s, xi)
    # 0.03 m: half way, approach allowed at xi / 2.
    assert act.offset(0.03, 0.01) == pytest.approx(-0.05)
    assert act.offset(d_s, 0.01) == 0.0
    assert act.offset(d_i, 0.01) == pytest.approx(-xi)
    # A strong gain: the per-tick cap (d - d_s)/dt binds.
    strong = Activation("damper", d_i, d_s, 10.0)
    assert strong.offset(0.011, 0.1) == pytest.approx(-0.001 / 0.1)
    rng = np.random.default_rng(1)
    for a in (act, strong):
        d = rng.uniform(d_s, d_i, 200)
        for dt in (0.001, 0.01, 0.1):
            b = a.offsets(d, dt)
            assert np.all((d - d_s) + dt * b >= -1e-15)  # never crosses d_s
            assert np.all(b <= 0.0) and np.all(b >= -a.gain)
            scalar = [a.offset(x, dt) for x in d.tolist()]
            np.testing.assert_allclose(b, scalar, rtol=1e-15, atol=0)


@pytest.mark.parametrize("mode", ["paper", "damper"])
def test_violation_pushes_out_bounded_and_continuously(mode):
    act = Activation(mode, 0.05, 0.01, 0.1, recovery_speed=0.02)
    d = np.array([0.0099, 0.005, 0.0, -0.01, -1.0])
    b = act.offsets(d, 0.01)
    assert np.all(b > 0.0) and np.all(b <= 0.02)
    assert np.all(np.diff(b) >= 0.0)  # deeper -> pushed harder
    assert act.offset(0.01 - 1e-12, 0.01) < 1e-9  # continuous at d_s
    no_push = Activation(mode, 0.05, 0.01, 0.1, recovery_speed=0.0)
    assert np.all(no_push.offsets(d, 0.01) == 0.0)


@pytest.mark.parametrize(
    "kwargs",
    [
        {"mode": "spring"},
        {"detection_distance": 0.0},
        {"detection_distance": math.nan},
        {"safety_distance": -0.01},
        {"safety_distance": 0.05},  # not below d_i
        {"gain": 0.0},
        {"gain": math.inf},
        {"recovery_speed": -1.0},
        {"gain": "fast"},
    ],
)
def test_activation_rejects_bad_parameters(kwargs):
    with pytest.raises(InvalidInputError):
        Activation(**kwargs)


# --------------------------------------------------------------------------- #
# Contact rows (eq. 8)
# --------------------------------------------------------------------------- #


def test_rows_satisfy_the_protocol(robot):
    act = Activation()
    lims = [
        ContactLimitation(robot, act),
        JointLimits(robot, Activation("paper", 0.1, 0.0)),
        ElbowSingularity(Activation("paper", 0.25, 0.15)),
        ShoulderSingularity(
            act, 0.1, JACO3_SHOULDER_AXIS_POINT, JACO3_SHOULDER_AXIS_DIRECTION
        ),
    ]
    for lim in lims:
        assert isinstance(lim, Limitation)
        assert isinstance(lim.rows(tick_of(robot, robot.home)), Rows)


@pytest.mark.parametrize("link", ["link_2", "link_3", "link_6", "link_finger_1"])
def test_eq8_row_is_the_normal_velocity_of_the_witness_point(robot, link):
    """n . v_P(J^-1 v) == a . v, v_P by finite differences of the moving point."""
    rng = np.random.default_rng(hash(link) % 2**32)
    act = Activation("paper", 0.05, 0.01)
    lim = ContactLimitation(robot, act)
    name = P + link
    for q in random_configurations(robot, 4, rng.integers(1 << 30)):
        segs = robot.kinematics(q).capsule_segments_world
        k = [c.name for c in robot.capsules].index(name)
        point = segs[k, 0] + rng.uniform() * (segs[k, 1] - segs[k, 0])
        n = rng.normal(size=3)
        n /= np.linalg.norm(n)
        record = Proximity(name, "box0", "obstacle", 0.02, point, point - 0.02 * n, n)
        rows = lim.rows(tick_of(robot, q, [record]))
        assert rows.labels[0] == f"obstacle box0 @ {name}"
        assert all(lab.startswith(rows.labels[0] + " (end ") for lab in rows.labels[1:])
        position = attached(robot, q, name, point)
        for _ in range(3):
            v = rng.normal(size=3) * 0.1
            v_p = fd(robot, q, v, position)
            assert rows.normals[0] @ v == pytest.approx(n @ v_p, abs=1e-7)
        assert rows.offsets[0] == 0.0


@pytest.mark.parametrize("kind", ["obstacle", "self"])
def test_each_capsule_end_near_the_supporting_plane_has_its_row(robot, kind):
    """A record whose normal is perpendicular to the capsule's axis (a capsule
    lying parallel to a face): each end gets the rate of its plane distance,
    n . (v_e - v'_e) with v'_e the other object's motion at e, checked by finite
    differences, and an offset from its own plane distance."""
    act = Activation("damper", 0.05, 0.01, 0.1)
    lim = ContactLimitation(robot, act)
    names = [c.name for c in robot.capsules]
    name, other = P + "link_3", P + "link_1"
    k = names.index(name)
    rng = np.random.default_rng(5)
    for q in random_configurations(robot, 3, 7):
        segs = robot.kinematics(q).capsule_segments_world
        e0, e1 = segs[k]
        axis = (e1 - e0) / np.linalg.norm(e1 - e0)
        n = np.cross(axis, rng.normal(size=3))
        n /= np.linalg.norm(n)
        r = robot.capsules[k].radius
        mid = 0.5 * (e0 + e1)
        point, gap = mid - r * n, 0.03
        record = Proximity(
            name,
            other if kind == "self" else "box0",
            kind,
            gap,
            point,
            point - gap * n,
            n,
        )
        rows = lim.rows(tick_of(robot, q, [record]))
        base = rows.labels[0]
        assert rows.labels == (base, base + " (end 0)", base + " (end 1)")
        np.testing.assert_allclose(rows.offsets[1:], act.offset(gap, 0.01), rtol=1e-9)
        for row, end in ((1, e0), (2, e1)):
            mine = attached(robot, q, name, end)
            theirs = attached(robot, q, other, end) if kind == "self" else None
            for _ in range(2):
                v = rng.normal(size=3) * 0.1
                rate = n @ fd(robot, q, v, mine)
                if theirs is not None:
                    rate -= n @ fd(robot, q, v, theirs)
                assert rows.normals[row] @ v == pytest.approx(rate, abs=1e-7)


def test_an_end_beyond_the_detection_distance_or_a_penetration_adds_no_row(robot):
    lim = ContactLimitation(robot, Activation("paper", 0.05, 0.01))
    q = robot.home
    k = [c.name for c in robot.capsules].index(P + "link_3")
    e0, e1 = robot.kinematics(q).capsule_segments_world[k]
    r = robot.capsules[k].radius
    n = (e1 - e0) / np.linalg.norm(e1 - e0)  # along the axis: e1 is 0.38 m away
    point = e0 - r * n  # the witness at end 0
    rec = Proximity(P + "link_3", "box0", "obstacle", 0.02, point, point - 0.02 * n, n)
    assert lim.rows(tick_of(robot, q, [rec])).labels == (f"obstacle box0 @ {P}link_3",)
    inside = Proximity(P + "link_3", "box0", "obstacle", -0.01, point, point, n)
    assert len(lim.rows(tick_of(robot, q, [inside])).labels) == 1


def test_records_of_one_pair_but_another_kind_get_their_own_rows(robot):
    # an obstacle, a zone face and a capsule may share a name: the row of each
    # record follows its kind (label, and the other capsule's motion for a self
    # pair), whichever came first in earlier ticks
    lim = ContactLimitation(robot, Activation("paper", 0.05, 0.01))
    q = robot.configuration([0.3, 2.6, 1.9])
    segs = robot.kinematics(q).capsule_segments_world
    k3 = [c.name for c in robot.capsules].index(P + "link_3")
    point = segs[k3, 1]
    n = np.array([0.0, 0.0, 1.0])

    far = segs[[c.name for c in robot.capsules].index(P + "link_6"), 1]

    def record(kind, other, other_point):
        return Proximity(P + "link_3", other, kind, 0.02, point, other_point, n)

    twins = [
        record("obstacle", "box0", point - 0.02 * n),
        record("zone", "box0", point - 0.02 * n),
        record("self", P + "link_6", far),  # link_6's point moves otherwise
        record("obstacle", P + "link_6", far),
    ]
    expected = {
        r.kind + r.other: lim.rows(tick_of(robot, q, [r])) for r in twins
    }  # each alone, on a fresh cache of its own pair
    for order in (twins, twins[::-1]):
        rows = ContactLimitation(robot, lim.activation).rows(tick_of(robot, q, order))
        witness = [i for i, lab in enumerate(rows.labels) if " (end " not in lab]
        labels = tuple(rows.labels[i] for i in witness)  # the end rows come after
        assert labels == tuple(expected[r.kind + r.other].labels[0] for r in order)
        for i, r in zip(witness, order, strict=True):
            np.testing.assert_allclose(
                rows.normals[i], expected[r.kind + r.other].normals[0], atol=1e-15
            )
    assert len(set(labels)) == 4
    self_row, obstacle_row = (
        expected["self" + P + "link_6"],
        expected["obstacle" + P + "link_6"],
    )
    assert not np.allclose(self_row.normals, obstacle_row.normals)


def test_contact_rows_give_the_rate_of_real_distances(robot):
    """a . v == d/dt distance(q ⊕ t J^-1 v) for zone and obstacle records."""
    q = robot.configuration([0.3, 2.6, 1.9])
    ee = robot.end_effector_position(q)
    scene = Scene(
        [
            HalfSpaceZone(
                point=ee + np.array([0, 0, -0.06]), normal=(0, 0, 1), name="floor"
            ),
            Sphere(center=ee + np.array([0.0, 0.0, 0.09]), radius=0.03, name="ball"),
        ]
    )
    d_i = 0.08

    def records(q2):
        caps = robot.kinematics(q2).capsules_world
        return {(p.link, p.other): p for p in proximities(caps, scene, d_i)}

    now = records(q)
    assert {p.kind for p in now.values()} == {"zone", "obstacle"}
    lim = ContactLimitation(robot, Activation("damper", d_i, 0.01))
    rows = lim.rows(tick_of(robot, q, now.values()))
    by_label = {f"{p.kind} {p.other} @ {p.link}": key for key, p in now.items()}
    witness = {lab for lab in rows.labels if " (end " not in lab}
    assert witness <= set(by_label) and len(witness) >= 3
    dropped = set(by_label) - witness
    rng = np.random.default_rng(7)
    for _ in range(3):
        v = rng.normal(size=3) * 0.1
        for label in by_label:
            key = by_label[label]
            rate = fd(robot, q, v, lambda q2, key=key: records(q2)[key].distance)
            if label in dropped:  # zero normal: no velocity moves this distance
                assert abs(rate) < 1e-6, label
            else:
                row = rows.normals[rows.labels.index(label)]
                assert row @ v == pytest.approx(rate, abs=2e-6), label


def test_self_collision_row_is_the_rate_of_the_pair_distance(robot):
    pairs = JACO3_SELF_COLLISION_PAIRS
    d_i = 0.05
    rng = np.random.default_rng(3)
    found = None
    for _ in range(20000):  # a folded configuration with a pair within d_i
        th = [
            rng.uniform(-3, 3),
            rng.uniform(robot.lower[1], robot.upper[1]),
            rng.uniform(robot.lower[2], robot.upper[2]),
        ]
        q = robot.configuration(th)
        recs = self_proximities(robot.kinematics(q).capsules_world, pairs, d_i)
        if (
            recs
            and 0.005 < min(r.distance for r in recs)
            and abs(np.linalg.det(robot.kinematics(q).ee_jacobian)) > 0.02
        ):
            found = q, recs
            break
    assert found is not None
    q, recs = found

    def distance(q2, pair):
        caps = robot.kinematics(q2).capsules_world
        return self_proximities(caps, [pair], 1.0)[0].distance

    rows = ContactLimitation(robot, Activation("paper", d_i, 0.0)).rows(
        tick_of(robot, q, recs)
    )
    assert rows.labels == tuple(f"self {r.link}/{r.other}" for r in recs)
    for _ in range(3):
        v = rng.normal(size=3) * 0.1
        for row, rec in zip(rows.normals, recs, strict=True):
            rate = fd(
                robot, q, v, lambda q2, rec=rec: distance(q2, (rec.link, rec.other))
            )
            assert row @ v == pytest.approx(rate, abs=2e-6)


def test_immobile_base_row_is_dropped_and_reported(robot):
    floor = Scene([HalfSpaceZone(point=(0, 0, 0), normal=(0, 0, 1), name="floor")])
    q = robot.home
    caps = robot.kinematics(q).capsules_world
    recs = proximities(caps, floor, 0.05)
    base = [r for r in recs if r.link == P + "link_base"]
    assert base and base[0].distance < 0  # the base capsule reaches below z = 0
    act = Activation("damper", 0.05, 0.01)
    rows = ContactLimitation(robot, act).rows(tick_of(robot, q, recs))
    assert all("link_base" not in lab for lab in rows.labels)
    assert rows.unavoidable == (f"zone floor @ {P}link_base",)
    rows.halfspaces()  # no zero normal reaches HalfSpaces
    quiet = ContactLimitation(robot, act, ignore=[(P + "link_base", "floor")])
    assert quiet.rows(tick_of(robot, q, recs)).unavoidable == ()
    with pytest.raises(InvalidInputError):
        ContactLimitation(robot, act, ignore=[("nolink", "*")])


def test_records_beyond_detection_are_ignored(robot):
    n = np.array([0.0, 0.0, 1.0])
    p = robot.kinematics(robot.home).capsule_segments_world[3, 0]
    far = Proximity(P + "link_3", "box0", "obstacle", 0.06, p, p - 0.06 * n, n)
    rows = ContactLimitation(robot, Activation("paper", 0.05, 0.01)).rows(
        tick_of(robot, robot.home, [far])
    )
    assert len(rows) == 0


# --------------------------------------------------------------------------- #
# Joint limits (eq. 9)
# --------------------------------------------------------------------------- #


def test_locked_joint_normal_is_a_positive_multiple_of_the_inverse_row(robot):
    signs = set()
    for q in random_configurations(robot, 40, 11):
        J = robot.kinematics(q).ee_jacobian
        inv = np.linalg.inv(J)
        signs.add(np.sign(np.linalg.det(J)))
        for k in range(3):
            n = locked_joint_normal(J, k)
            factor = (n @ inv[k]) / (inv[k] @ inv[k])
            assert factor > 0
            np.testing.assert_allclose(n, factor * inv[k], rtol=1e-9, atol=1e-12)
            # n is orthogonal to the two other columns (eq. 9's plane).
            others = [c for c in range(3) if c != k]
            assert np.abs(n @ J[:, others]).max() < 1e-12 * np.linalg.norm(n)
    assert signs == {-1.0, 1.0}  # both sides of det J = 0 were tested


@pytest.mark.parametrize(
    ("k", "theta", "side"),
    [
        (1, 0.85, "lower"),
        (1, 5.43, "upper"),
        (2, 0.36, "lower"),
        (2, 5.92, "upper"),
    ],
)
@pytest.mark.parametrize("det_sign", [1.0, -1.0])
def test_joint_limit_row_bounds_the_joint_rate(robot, k, theta, side, det_sign):
    q = None
    for other in np.linspace(0.9, 5.4, 46):  # the other joint of 2 and 3
        th = [0.4, other, 2.0] if k == 2 else [0.4, 2.0, other]
        th[k] = theta
        cand = robot.configuration(th)
        det = np.linalg.det(robot.end_effector_jacobian(cand))
        if np.sign(det) == det_sign and abs(det) > 0.01:
            q = cand
            break
    assert q is not None
    act = Activation("damper", 0.1, 0.0, 0.5)
    tick = tick_of(robot, q)
    rows = JointLimits(robot, act).rows(tick)
    label = f"joint {k + 1} {side} limit"
    assert label in rows.labels
    i = rows.labels.index(label)
    a, b = rows.normals[i], rows.offsets[i]
    gap = theta - robot.lower[k] if side == "lower" else robot.upper[k] - theta
    sign = 1.0 if side == "lower" else -1.0
    b_joint = act.offset(gap, tick.dt)  # the rate bound in rad/s
    rng = np.random.default_rng(k)
    for _ in range(50):
        v = rng.normal(size=3) * 0.1
        qdot_k = fd(robot, q, v, lambda q2: robot.angles(q2)[k])
        assert (a @ v >= b) == (sign * qdot_k >= b_joint)
        # and the row's scale is |det J| (same plane, same side)
        scaled = abs(np.linalg.det(tick.jacobian)) * (sign * qdot_k - b_joint)
        assert a @ v - b == pytest.approx(scaled, abs=1e-7)


def test_no_row_far_from_limits_and_none_for_the_continuous_joint(robot):
    lim = JointLimits(robot, Activation("paper", 0.1, 0.0))
    assert len(lim.rows(tick_of(robot, robot.home))) == 0
    for t1 in np.linspace(-math.pi, math.pi, 13):
        q = robot.configuration([t1, 0.83, 0.34])
        labels = lim.rows(tick_of(robot, q)).labels
        assert labels == ("joint 2 lower limit", "joint 3 lower limit")


# --------------------------------------------------------------------------- #
# Singularities
# --------------------------------------------------------------------------- #


@pytest.mark.parametrize("offset", [-0.2, 0.2])
def test_elbow_row_keeps_joint_3_on_its_side_of_pi(robot, offset):
    act = Activation("paper", 0.25, 0.15)
    lim = ElbowSingularity(act)
    q = robot.configuration([0.1, 2.5, math.pi + offset])
    rows = lim.rows(tick_of(robot, q))
    assert rows.labels == (ELBOW_LABEL,)
    rng = np.random.default_rng(5)
    for _ in range(30):
        v = rng.normal(size=3) * 0.1
        qdot3 = fd(robot, q, v, lambda q2: robot.angles(q2)[2])
        toward_pi = qdot3 * -np.sign(offset) > 0
        assert (rows.normals[0] @ v < rows.offsets[0]) == toward_pi
    far = robot.configuration([0.1, 2.5, math.pi + 2 * offset])
    assert len(lim.rows(tick_of(robot, far))) == 0
    with pytest.raises(InvalidInputError):
        ElbowSingularity(Activation("paper", 0.25, 0.0))


def test_shoulder_row_is_the_rate_of_the_radial_clearance(robot):
    act = Activation("damper", 0.05, 0.01)
    lim = ShoulderSingularity(
        act, 0.1, JACO3_SHOULDER_AXIS_POINT, JACO3_SHOULDER_AXIS_DIRECTION
    )

    def clearance(q2):
        p = robot.end_effector_position(q2)
        return math.hypot(p[0], p[1]) - 0.1  # joint 1's axis is the z axis

    q = robot.configuration([0.5, 2.2, 1.3])  # point 0.119 m from the axis
    d = clearance(q)
    assert 0.0 < d < 0.05
    rows = lim.rows(tick_of(robot, q))
    assert rows.labels == (SHOULDER_LABEL,)
    assert rows.offsets[0] == pytest.approx(act.offset(d, 0.01))
    rng = np.random.default_rng(9)
    for _ in range(10):
        v = rng.normal(size=3) * 0.1
        assert rows.normals[0] @ v == pytest.approx(
            fd(robot, q, v, clearance), abs=1e-7
        )
    assert len(lim.rows(tick_of(robot, robot.home))) == 0


def test_rows_of_another_dimension_than_the_ticks_are_refused():
    six = Rows.of_floats([(1.0, 0.0, 0.0, 0.0, 0.0, 0.0)], [0.0], ["six"])
    assert six.halfspaces(6).n == 6
    with pytest.raises(InvalidInputError, match="dimension 3, got 6"):
        six.halfspaces(3)
    mixed = Rows.concatenate([six, Rows.of_floats([(1.0, 0.0, 0.0)], [0.0], ["3"])])
    with pytest.raises(InvalidInputError):
        mixed.halfspaces(6)
    assert Rows.empty().halfspaces(7).n == 7


def test_largest_offset_is_the_same_from_arrays_and_floats():
    """The largest offset a recovery asks, NaN skipped, -inf without a number."""
    normals = [(1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0)]
    for offsets, largest in (
        ([-0.5, 0.02, -0.1], 0.02),
        ([math.nan, -0.3, -0.1], -0.1),
        ([-0.3, math.nan, 0.5], 0.5),
        ([math.nan] * 3, -math.inf),
    ):
        from_arrays = Rows._of_arrays(
            np.array(normals), np.array(offsets), ("a", "b", "c")
        )
        from_floats = Rows.of_floats(normals, offsets, ("a", "b", "c"))
        assert from_arrays.largest_offset == largest
        assert from_floats.largest_offset == largest
        assert from_arrays._floats is None  # asked without building the floats
    assert Rows.empty().largest_offset == -math.inf
