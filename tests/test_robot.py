"""Robot, load_robot and the jaco3 model: configurations, capsules, singularities."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from qpslide import robots
from qpslide.capsule import Capsule
from qpslide.capsule_fit import fit_capsule
from qpslide.errors import ConfigurationError, InvalidInputError, ModelError
from qpslide.robot import JOINT_LIMIT_TOLERANCE, Robot, load_robot
from qpslide.robots import (
    JACO3_CAPSULE_MESHES,
    JACO3_CAPSULE_RADIUS_BOUND,
    JACO3_ELBOW_SINGULAR_ANGLES,
    JACO3_FOREARM_REACH,
    JACO3_HOME_ANGLES,
    JACO3_LATERAL_OFFSET,
    JACO3_SELF_COLLISION_PAIRS,
    JACO3_SHOULDER_AXIS_DIRECTION,
    JACO3_SHOULDER_AXIS_POINT,
    JACO3_UPPER_ARM_LENGTH,
    jaco3,
    kinova_urdf,
)

URDF, SHARE = kinova_urdf()
J = "j2s6s200_joint_"
A2, L3 = JACO3_UPPER_ARM_LENGTH, JACO3_FOREARM_REACH
_P = "j2s6s200_"
SHOULDER_CAPSULE = Capsule("j2s6s200_link_1", np.zeros(3), np.ones(3), 0.1)
ROBOT = jaco3()  # for the hypothesis tests, which cannot take fixtures


@pytest.fixture(scope="module")
def robot() -> Robot:
    return jaco3()


@pytest.fixture(scope="module")
def mesh_vertices(robot: Robot) -> dict[str, tuple[int, np.ndarray]]:
    """Collision-mesh vertices of each URDF link, in its parent joint's frame."""
    assert robot.urdf_path == URDF and robot.package_dirs == [str(SHARE)]
    geom = pin.buildGeomFromUrdf(
        robot.model,
        str(robot.urdf_path),
        pin.COLLISION,
        package_dirs=robot.package_dirs,
    )
    out = {}
    for obj in geom.geometryObjects:
        v = np.asarray(obj.geometry.vertices())
        link = robot.model.frames[obj.parentFrame].name
        out[link] = (
            obj.parentJoint,
            v @ obj.placement.rotation.T + obj.placement.translation,
        )
    return out


def det_j(robot: Robot, angles) -> float:
    return float(
        np.linalg.det(robot.end_effector_jacobian(robot.configuration(angles)))
    )


def segment_distance(points: np.ndarray, p0: np.ndarray, p1: np.ndarray) -> np.ndarray:
    axis = p1 - p0
    t = np.clip((points - p0) @ axis / max(axis @ axis, 1e-300), 0.0, 1.0)
    return np.linalg.norm(points - p0 - t[:, None] * axis, axis=1)


# --- jaco3: model, home, limits ------------------------------------------------


def test_jaco3_dimensions_and_limits(robot: Robot) -> None:
    assert (robot.nq, robot.nv) == (4, 3)
    assert robot.joint_names == (J + "1", J + "2", J + "3")
    np.testing.assert_allclose(robot.lower, [-np.inf, 0.820304748437, 0.331612557879])
    np.testing.assert_allclose(robot.upper, [np.inf, 5.46288055874, 5.9515727493])


def test_home_is_valid_documented_and_far_from_singularities(robot: Robot) -> None:
    robot.check_configuration(robot.home)
    np.testing.assert_allclose(robot.angles(robot.home), JACO3_HOME_ANGLES)
    np.testing.assert_allclose(robot.home, [1.0, 0.0, math.pi, math.pi / 2])
    jac = robot.end_effector_jacobian(robot.home)
    assert abs(np.linalg.det(jac)) > 0.1
    assert np.linalg.cond(jac) < 4.0
    a = robot.angles(robot.home)[1:]
    assert np.all(a - robot.lower[1:] > 1.0) and np.all(robot.upper[1:] - a > 1.0)
    np.testing.assert_allclose(
        robot.end_effector_position(robot.home), [0.0098, -0.5748, 0.6855], atol=1e-9
    )
    assert not robot.home.flags.writeable


# --- angles and configurations -------------------------------------------------


@settings(max_examples=60, deadline=None)
@given(
    st.floats(-math.pi + 1e-9, math.pi),
    st.floats(0.820304748437, 5.46288055874),
    st.floats(0.331612557879, 5.9515727493),
)
def test_angles_configuration_round_trip(t1: float, t2: float, t3: float) -> None:
    robot = ROBOT
    q = robot.configuration([t1, t2, t3])
    assert q.shape == (4,)
    np.testing.assert_allclose(q, [math.cos(t1), math.sin(t1), t2, t3])
    np.testing.assert_allclose(robot.angles(q), [t1, t2, t3], atol=1e-12)
    np.testing.assert_allclose(robot.configuration(robot.angles(q)), q, atol=1e-12)
    robot.check_configuration(q)


def test_continuous_joint_angle_is_wrapped() -> None:
    q = ROBOT.configuration([3 * math.pi / 2, 2.0, 2.0])
    assert ROBOT.angles(q)[0] == pytest.approx(-math.pi / 2)


def test_configuration_rejects_bad_angles() -> None:
    with pytest.raises(InvalidInputError):
        ROBOT.configuration([0.0, 2.0])
    with pytest.raises(InvalidInputError):
        ROBOT.configuration([0.0, np.nan, 2.0])
    for angles in (["a", "b", "c"], [0.0, None, 2.0], "abc", [[1, 2], [3]]):
        with pytest.raises(InvalidInputError, match="angles"):
            ROBOT.configuration(angles)


# --- check_configuration -------------------------------------------------------


@pytest.mark.parametrize(
    ("q", "match"),
    [
        (np.array([1.0, 0.0, 2.0]), "shape"),
        (np.zeros(9), "shape"),
        (np.array([1.0, 0.0, np.nan, 2.0]), "non-finite"),
        (np.array([1.0, 0.0, 2.0, np.inf]), "non-finite"),
        (np.array([0.0, 0.0, 2.0, 2.0]), "norm"),
        (np.array([0.6, 0.9, 2.0, 2.0]), "norm"),
        (np.array([1.0, 0.0, 0.5, 2.0]), "joint_2 .* outside"),
        (np.array([1.0, 0.0, 5.6, 2.0]), "joint_2 .* outside"),
        (np.array([1.0, 0.0, 2.0, 0.2]), "joint_3 .* outside"),
        (np.array([1.0, 0.0, 2.0, 6.1]), "joint_3 .* outside"),
    ],
)
def test_check_configuration_errors(q: np.ndarray, match: str) -> None:
    with pytest.raises(ConfigurationError, match=match):
        ROBOT.check_configuration(q)


def test_check_configuration_tolerances() -> None:
    lo2, hi3 = ROBOT.lower[1], ROBOT.upper[2]
    ROBOT.check_configuration([1.0, 0.0, lo2 - 0.5 * JOINT_LIMIT_TOLERANCE, hi3])
    ROBOT.check_configuration([1.0 + 1e-8, 0.0, 2.0, 2.0])
    with pytest.raises(ConfigurationError):
        ROBOT.check_configuration([1.0, 0.0, lo2 - 2 * JOINT_LIMIT_TOLERANCE, 2.0])
    with pytest.raises(ConfigurationError):
        ROBOT.check_configuration([1.0, 0.0, 2.0, np.nextafter(hi3 + 1e-6, 9.0)])


def test_zeros_is_not_a_configuration() -> None:
    with pytest.raises(ConfigurationError):
        ROBOT.check_configuration(np.zeros(ROBOT.nq))


# --- integrate -----------------------------------------------------------------


def test_integrate_moves_the_end_effector_by_j_qdot_dt(robot: Robot) -> None:
    rng = np.random.default_rng(1)
    for angles in ([0.3, 2.0, 1.0], [-2.5, 4.0, 4.5], JACO3_HOME_ANGLES):
        q = robot.configuration(angles)
        qdot = rng.normal(0.0, 1.0, 3)
        for dt in (1e-3, 1e-4):
            q_next = robot.integrate(q, qdot, dt)
            robot.check_configuration(q_next)
            moved = robot.end_effector_position(q_next) - robot.end_effector_position(q)
            predicted = robot.end_effector_jacobian(q) @ qdot * dt
            assert np.linalg.norm(predicted) > 1e-2 * dt
            assert (
                np.linalg.norm(moved - predicted)
                < 2.0 * dt**2 * np.linalg.norm(qdot) ** 2
            )
        np.testing.assert_allclose(
            robot.angles(robot.integrate(q, qdot, 1e-2)),
            robot.angles(q) + qdot * 1e-2,
            atol=1e-12,
        )


def test_integrate_rejects_bad_velocities(robot: Robot) -> None:
    with pytest.raises(InvalidInputError):
        robot.integrate(robot.home, np.zeros(2), 0.01)
    with pytest.raises(InvalidInputError):
        robot.integrate(robot.home, np.zeros(3), math.nan)
    with pytest.raises(ConfigurationError):
        robot.integrate(np.zeros(3), np.zeros(3), 0.01)


@pytest.mark.parametrize(
    "qdot", ["abc", ["a", "b", "c"], [0.0, None, 0.0], [[0.1], [0.2], [0.3]], None]
)
def test_integrate_names_a_velocity_that_is_not_numbers(robot: Robot, qdot) -> None:
    with pytest.raises(InvalidInputError, match="qdot"):
        robot.integrate(robot.home, qdot, 0.01)


@pytest.mark.parametrize(
    "dt", [None, np.ones(3), np.array([0.01]), "0.01", True, math.inf, [0.01]]
)
def test_integrate_names_a_duration_that_is_not_one_number(robot: Robot, dt) -> None:
    with pytest.raises(InvalidInputError, match="dt"):
        robot.integrate(robot.home, np.full(3, 0.1), dt)


def test_integrate_takes_any_real_scalar_duration(robot: Robot) -> None:
    qdot = np.array([0.1, -0.2, 0.3])
    expected = robot.integrate(robot.home, qdot, 0.01)
    for dt in (np.float32(0.01), np.array(0.01), 1e-2):
        np.testing.assert_allclose(
            robot.integrate(robot.home, qdot, dt), expected, rtol=1e-7
        )
    back = robot.integrate(expected, qdot, -0.01)  # backwards
    np.testing.assert_allclose(back, robot.home, atol=1e-12)


@pytest.mark.parametrize(
    ("q", "match"),
    [
        ([math.nan, 0.0, 3.1, 1.5], "non-finite"),
        ([1.0, 0.0, 3.1, math.inf], "non-finite"),
        # norm 2: Pinocchio's first-order renormalisation would turn joint 1 by pi
        ([2.0, 0.0, 3.1, 1.5], "norm 2"),
        ([1.2, 0.0, 3.1, 1.5], "norm 1.2"),
        ([0.0, 0.0, 3.1, 1.5], "norm 0"),
        ([1.0 + 1e-6, 0.0, 3.1, 1.5], "norm"),  # |c^2 + s^2 - 1| = 2e-6
    ],
)
def test_integrate_refuses_what_is_not_a_configuration(robot: Robot, q, match) -> None:
    with pytest.raises(ConfigurationError, match=match):
        robot.integrate(np.array(q), np.array([0.1, 0.0, 0.0]), 0.01)


def test_integrate_accepts_a_pair_within_the_norm_tolerance(robot: Robot) -> None:
    # |c^2 + s^2 - 1| = 1e-8 (as check_configuration); limits are not checked
    q = np.array([1.0 + 5e-9, 0.0, robot.upper[1] + 0.5, 1.5])
    out = robot.integrate(q, np.array([0.1, 0.0, 0.0]), 0.01)
    assert robot.angles(out)[0] == pytest.approx(1e-3, abs=1e-12)


# --- capsules --------------------------------------------------------------------


def test_every_collision_mesh_is_assigned_to_one_capsule(
    robot: Robot, mesh_vertices
) -> None:
    covered = [link for links in JACO3_CAPSULE_MESHES.values() for link in links]
    assert sorted(covered) == sorted(mesh_vertices)
    assert [c.name for c in robot.capsules] == list(JACO3_CAPSULE_MESHES)


def test_capsules_cover_the_mesh_vertices_tightly(robot: Robot, mesh_vertices) -> None:
    for capsule in robot.capsules:
        links = JACO3_CAPSULE_MESHES[capsule.name]
        joints = {mesh_vertices[link][0] for link in links}
        assert joints == {
            robot.model.frames[robot.model.getFrameId(capsule.name)].parentJoint
        }
        points = np.vstack([mesh_vertices[link][1] for link in links])
        p0, p1, r = capsule.p0, capsule.p1, capsule.radius
        dist = segment_distance(points, p0, p1)
        assert dist.max() <= r + 1e-12, capsule.name  # every vertex inside
        assert r < JACO3_CAPSULE_RADIUS_BOUND
        assert dist.max() > r - 1.5e-3, capsule.name  # radius not oversized
        axis = (p1 - p0) / capsule.length
        for a, b in ((p0 + 1e-2 * axis, p1), (p0, p1 - 1e-2 * axis)):
            # not too long: 1 cm shorter at either end uncovers a vertex
            assert segment_distance(points, a, b).max() > r, capsule.name


AXES = {"link_base": "z", "link_1": "z", "link_2": "y", "link_3": "y", "link_6": "y"}


def test_fit_capsule_reproduces_the_table(robot: Robot, mesh_vertices) -> None:
    for capsule in robot.capsules:
        meshes = JACO3_CAPSULE_MESHES[capsule.name]
        points = np.vstack([mesh_vertices[n][1] for n in meshes])
        key = capsule.name.removeprefix("j2s6s200_")
        axis = np.eye(3)["xyz".index(AXES[key])] if key in AXES else None
        fitted = fit_capsule(capsule.name, points, axis)
        ends = [fitted.p0, fitted.p1]
        if np.linalg.norm(ends[0] - capsule.p0) > np.linalg.norm(ends[1] - capsule.p0):
            ends.reverse()
        np.testing.assert_allclose(ends, [capsule.p0, capsule.p1], atol=1e-3)
        assert 0.0 < capsule.radius - fitted.radius < 1e-3


def capsule_gap(a: Capsule, b: Capsule) -> float:
    """Distance between two capsules [m] (b's axis sampled every 0.5 %)."""
    pts = b.p0 + np.linspace(0, 1, 201)[:, None] * (b.p1 - b.p0)
    return segment_distance(pts, a.p0, a.p1).min() - a.radius - b.radius


# (theta2, theta3) where the pair overlaps, found by a grid scan of the limits
MEETING = {
    ("link_base", "link_3"): (5.11, 0.48),
    ("link_base", "link_6"): (4.51, 0.34),
    ("link_base", "link_finger_1"): (4.27, 0.34),
    ("link_base", "link_finger_2"): (4.27, 0.34),
    ("link_1", "link_3"): (5.11, 0.34),
    ("link_1", "link_6"): (1.77, 5.95),
}


def test_self_collision_pairs_are_apart_at_home_and_can_meet(robot: Robot) -> None:
    home = {c.name: c for c in robot.kinematics(robot.home).capsules_world}
    pairs = {(a[9:], b[9:]) for a, b in JACO3_SELF_COLLISION_PAIRS}
    assert pairs == set(MEETING)
    for (a, b), (t2, t3) in MEETING.items():
        assert capsule_gap(home[_P + a], home[_P + b]) > 0.2, (a, b)
        state = robot.kinematics(robot.configuration([0.0, t2, t3]))
        caps = {c.name: c for c in state.capsules_world}
        assert capsule_gap(caps[_P + a], caps[_P + b]) < 0.0, (a, b)


def test_fit_capsule_recovers_a_sampled_capsule() -> None:
    rng = np.random.default_rng(4)
    d = rng.normal(size=(3000, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    t = rng.uniform(0.0, 1.0, 3000)
    p0, p1, r = np.array([0.1, 0.0, 0.0]), np.array([0.1, 0.3, 0.1]), 0.04
    points = p0 + t[:, None] * (p1 - p0) + r * d  # on the surface
    fitted = fit_capsule("x", points)
    ends = sorted([fitted.p0, fitted.p1], key=lambda p: p[1])
    np.testing.assert_allclose(ends[0], p0, atol=2e-3)
    np.testing.assert_allclose(ends[1], p1, atol=2e-3)
    assert fitted.radius == pytest.approx(r, abs=1e-3)
    assert segment_distance(points, fitted.p0, fitted.p1).max() <= fitted.radius + 1e-12
    angle = np.linspace(0.0, 2.0 * np.pi, 100)
    ring = 0.05 * np.column_stack((np.cos(angle), np.sin(angle), 0.0 * angle))
    for shape, axis in ((0.05 * d, None), (ring, np.array([0.0, 0.0, 1.0]))):
        fitted = fit_capsule("ball", shape, axis)  # degenerate segment
        assert fitted.length < 1e-3 and fitted.radius == pytest.approx(0.05, abs=1e-3)
        assert (
            segment_distance(shape, fitted.p0, fitted.p1).max() <= fitted.radius + 1e-12
        )


# --- singular set ------------------------------------------------------------------


def test_det_j_closed_form(robot: Robot) -> None:
    rng = np.random.default_rng(2)
    for _ in range(30):
        t1, t2, t3 = rng.uniform([-3, 0.83, 0.34], [3, 5.45, 5.94])
        rho = A2 * math.sin(t2) + L3 * math.sin(t3 - t2)
        assert det_j(robot, [t1, t2, t3]) == pytest.approx(
            -A2 * L3 * math.sin(t3) * rho, abs=1e-9
        )


def test_elbow_singular_angle_and_sign_of_det(robot: Robot) -> None:
    (elbow,) = JACO3_ELBOW_SINGULAR_ANGLES
    assert robot.lower[2] < elbow < robot.upper[2]
    for t2 in (1.0, 2.0, 2.8, 3.6, 4.5, 5.3):
        t1 = 0.7 * t2
        assert abs(det_j(robot, [t1, t2, elbow])) < 1e-9
        below, above = (
            det_j(robot, [t1, t2, elbow - 0.1]),
            det_j(robot, [t1, t2, elbow + 0.1]),
        )
        assert min(abs(below), abs(above)) > 1e-3
        assert below * above < 0.0
        rho = (A2 + L3) * math.sin(t2)  # rho at the elbow singularity
        assert np.sign(below) == -np.sign(rho)  # branch theta3 < pi
    # away from pi, |det J| is bounded below at fixed theta2 = 2.0
    for t3 in np.linspace(0.34, 5.94, 50):
        if (
            abs(t3 - elbow) > 0.1
            and abs(A2 * math.sin(2.0) + L3 * math.sin(t3 - 2.0)) > 0.05
        ):
            assert abs(det_j(robot, [0.0, 2.0, t3])) > 1e-3


def test_sign_of_det_is_elbow_up(robot: Robot) -> None:
    rng = np.random.default_rng(6)
    data = robot.model.createData()
    checked = 0
    for _ in range(200):
        angles = rng.uniform([-3, 0.83, 0.34], [3, 5.45, 5.94])
        q = robot.configuration(angles)
        det = det_j(robot, angles)
        if abs(det) < 1e-3:
            continue
        pin.forwardKinematics(robot.model, data, q)
        o2, o3 = data.oMi[2].translation, data.oMi[3].translation
        z2 = data.oMi[2].rotation[:, 2]
        line = robot.end_effector_position(q) - o2
        up = np.cross(z2, line)
        up *= np.sign(up[2])
        assert (det > 0) == ((o3 - o2) @ up > 0)
        checked += 1
    assert checked > 150


def test_shoulder_singularity_and_axis(robot: Robot) -> None:
    data = robot.model.createData()
    point, direction = (
        np.array(JACO3_SHOULDER_AXIS_POINT),
        np.array(JACO3_SHOULDER_AXIS_DIRECTION),
    )
    for t3 in (1.0, 2.0, 4.0, 5.5):
        # rho = a2 sin t2 + L3 sin(t3 - t2) = 0
        #   <=>  tan t2 = -L3 sin t3 / (a2 - L3 cos t3)
        t2 = math.atan2(-L3 * math.sin(t3), A2 - L3 * math.cos(t3)) % math.pi
        if t2 < robot.lower[1]:
            t2 += math.pi
        angles = [0.4, t2, t3]
        q = robot.configuration(angles)
        assert abs(det_j(robot, angles)) < 1e-9
        assert abs(det_j(robot, [0.4, t2 + 0.05, t3])) > 1e-3
        rel = robot.end_effector_position(q) - point
        to_axis = np.linalg.norm(rel - (rel @ direction) * direction)
        assert to_axis == pytest.approx(JACO3_LATERAL_OFFSET, abs=1e-9)
    for angles in ([0.0, 2.0, 1.0], [1.3, 4.0, 5.0]):
        q = robot.configuration(angles)
        pin.forwardKinematics(robot.model, data, q)
        np.testing.assert_allclose(data.oMi[1].translation, point, atol=1e-12)
        np.testing.assert_allclose(data.oMi[1].rotation[:, 2], direction, atol=1e-12)
        z2 = data.oMi[2].rotation[:, 2]
        lateral = (robot.end_effector_position(q) - point) @ z2
        assert abs(lateral) == pytest.approx(JACO3_LATERAL_OFFSET, abs=1e-9)
        assert np.linalg.norm(
            data.oMi[3].translation - data.oMi[2].translation
        ) == pytest.approx(A2)


# --- the general loader ------------------------------------------------------------


def test_loader_with_other_locked_joints() -> None:
    other = load_robot(
        URDF,
        locked_joints={J + "1": 0.5, J + "5": 2.0, J + "6": 1.0},
        end_effector_frame="j2s6s200_link_6",
        end_effector_offset=(0.0, 0.0, -0.1),
        capsules=[
            Capsule("j2s6s200_link_4", np.zeros(3), np.array([0, 0, -0.1]), 0.03)
        ],
        unprotected_links=[_P + "link_2", _P + "link_3"],  # no capsule on purpose
    )
    assert other.unprotected_links == (_P + "link_2", _P + "link_3")
    assert (other.nq, other.nv) == (4, 3)  # joints 2, 3 and the continuous 4
    assert other.joint_names == (J + "2", J + "3", J + "4")
    assert other.name == "kinova"
    np.testing.assert_array_equal(np.isinf(other.lower), [False, False, True])
    other.check_configuration(other.home)
    assert other.angles(other.home)[2] == 0.0  # pin.neutral of joint 4
    q = other.configuration([2.0, 3.0, 0.7])
    data = other.model.createData()
    pin.framesForwardKinematics(other.model, data, q)
    hand = data.oMf[other.model.getFrameId("j2s6s200_link_6")]
    np.testing.assert_allclose(
        other.end_effector_position(q), hand.act(np.array([0.0, 0.0, -0.1])), atol=1e-12
    )
    cols = []
    for k in range(3):
        dq = np.zeros(3)
        dq[k] = 1e-6
        cols.append(
            (
                other.end_effector_position(other.integrate(q, dq, 1.0))
                - other.end_effector_position(other.integrate(q, -dq, 1.0))
            )
            / 2e-6
        )
    np.testing.assert_allclose(
        other.end_effector_jacobian(q), np.column_stack(cols), atol=1e-6
    )
    assert other.kinematics(q).capsules_world[0].name == "j2s6s200_link_4"


def test_loader_without_locks_gives_the_six_dof_arm() -> None:
    full = load_robot(URDF, end_effector_frame="j2s6s200_end_effector")
    assert (full.nq, full.nv) == (9, 6)
    full.check_configuration(full.home)  # neutral moved inside the limits
    # capsules fitted to every link's collision mesh (tests/test_robots.py)
    assert [c.name for c in full.capsules] == list(
        dict.fromkeys(n for links in JACO3_CAPSULE_MESHES.values() for n in links)
    )
    assert len(full.kinematics(full.home).capsules_world) == 11


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"locked_joints": {"no_such_joint": 0.0}}, "unknown joint"),
        ({"locked_joints": {J + "2": 0.0}}, "outside"),
        ({"end_effector_frame": "no_such_frame"}, "end_effector_frame"),
        ({"capsules": [Capsule("nowhere", np.zeros(3), np.ones(3), 0.1)]}, "nowhere"),
        (
            {"capsules": [SHOULDER_CAPSULE, SHOULDER_CAPSULE]},
            "unique",
        ),
        ({"home_angles": [0.0, 0.0, 0.0]}, "home"),
    ],
)
def test_loader_model_errors(kwargs: dict, match: str) -> None:
    """Values the model refuses (a NaN lock is bad input: tests/test_bad_input.py)."""
    args = {
        "locked_joints": robots.JACO3_LOCKED_WRIST,
        "end_effector_frame": "j2s6s200_end_effector",
    }
    args.update(kwargs)
    with pytest.raises(ModelError, match=match):
        load_robot(URDF, **args)


def test_loader_file_errors(tmp_path: Path) -> None:
    with pytest.raises(ModelError, match="does not exist"):
        load_robot(tmp_path / "missing.urdf", locked_joints={}, end_effector_frame="x")
    bad = tmp_path / "bad.urdf"
    bad.write_text("<robot name='x'><link name='a'/><oops")
    with pytest.raises(ModelError, match="could not parse"):
        load_robot(bad, locked_joints={}, end_effector_frame="a")


def test_missing_example_robot_data_says_what_to_install(
    monkeypatch, tmp_path: Path
) -> None:
    monkeypatch.setattr(robots, "_candidate_shares", lambda: [tmp_path])
    robots.kinova_urdf.cache_clear()
    try:
        with pytest.raises(ModelError, match="pip install example-robot-data"):
            jaco3()
    finally:
        monkeypatch.undo()
        robots.kinova_urdf.cache_clear()
    assert kinova_urdf()[0].is_file()


def test_repr_names_the_robot_and_its_joints() -> None:
    text = repr(ROBOT)
    assert text.startswith("Robot('jaco3', nv=3, nq=4")
    for name in ROBOT.joint_names:
        assert name in text
    assert f"capsules={len(ROBOT.capsules)}" in text
    assert ROBOT.end_effector_frame in text
