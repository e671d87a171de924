"""KinematicState: positions, Jacobians (against finite differences), capsules."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from qpslide.capsule import Capsule
from qpslide.errors import ConfigurationError, InvalidInputError
from qpslide.robot import Robot
from qpslide.robots import jaco3

H = 1e-6  # finite-difference step [rad]
TOL = 1e-6  # [m/rad]


@pytest.fixture(scope="module")
def robot() -> Robot:
    return jaco3()


def random_configurations(robot: Robot, n: int, seed: int = 0) -> list[np.ndarray]:
    rng = np.random.default_rng(seed)
    lo = np.where(np.isfinite(robot.lower), robot.lower, -np.pi)
    hi = np.where(np.isfinite(robot.upper), robot.upper, np.pi)
    return [robot.configuration(rng.uniform(lo, hi)) for _ in range(n)]


def fd_jacobian(robot: Robot, q: np.ndarray, position) -> np.ndarray:
    """Central differences of ``position(q)`` along each velocity dof."""
    cols = []
    for k in range(robot.nv):
        dq = np.zeros(robot.nv)
        dq[k] = H
        plus = position(pin.integrate(robot.model, q, dq))
        minus = position(pin.integrate(robot.model, q, -dq))
        cols.append((plus - minus) / (2 * H))
    return np.column_stack(cols)


def joint_placement(robot: Robot, q: np.ndarray, joint: int) -> pin.SE3:
    """World placement of ``joint``, computed on a separate Data."""
    data = robot.model.createData()
    pin.forwardKinematics(robot.model, data, q)
    return pin.SE3(data.oMi[joint])


def capsule_joint(robot: Robot, capsule: Capsule) -> int:
    return robot.model.frames[robot.model.getFrameId(capsule.name)].parentJoint


def test_end_effector_jacobian_matches_finite_differences(robot: Robot) -> None:
    for q in random_configurations(robot, 20):
        state = robot.kinematics(q)
        fd = fd_jacobian(robot, q, robot.end_effector_position)
        assert state.ee_jacobian.shape == (3, robot.nv)
        np.testing.assert_allclose(state.ee_jacobian, fd, atol=TOL)


def test_end_effector_position_is_the_tool_frame(robot: Robot) -> None:
    q = random_configurations(robot, 1, seed=3)[0]
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, q)
    fid = robot.model.getFrameId("j2s6s200_end_effector")
    np.testing.assert_allclose(
        robot.end_effector_position(q), data.oMf[fid].translation, atol=1e-12
    )


@pytest.mark.parametrize("seed", range(6))
def test_point_jacobians_on_every_link_match_finite_differences(
    robot: Robot, seed: int
) -> None:
    rng = np.random.default_rng(100 + seed)
    q = random_configurations(robot, 1, seed=seed)[0]
    state = robot.kinematics(q)
    for capsule in state.capsules_world:
        s = rng.uniform()
        point = capsule.p0 + s * (capsule.p1 - capsule.p0) + rng.normal(0, 0.05, 3)
        joint = capsule_joint(robot, capsule)
        local = joint_placement(robot, q, joint).actInv(point)

        def position(qq, joint=joint, local=local):
            return joint_placement(robot, qq, joint).act(local)

        fd = fd_jacobian(robot, q, position)
        jac = state.point_jacobian(capsule.name, point)
        assert jac.shape == (3, robot.nv)
        np.testing.assert_allclose(jac, fd, atol=TOL, err_msg=capsule.name)


def test_point_jacobian_ignores_joints_beyond_the_link(robot: Robot) -> None:
    q = random_configurations(robot, 1, seed=5)[0]
    state = robot.kinematics(q)
    point = np.array([0.1, -0.2, 0.4])
    np.testing.assert_array_equal(
        state.point_jacobian("j2s6s200_link_base", point), np.zeros((3, 3))
    )
    j1 = state.point_jacobian("j2s6s200_link_1", point)
    assert np.all(j1[:, 1:] == 0.0) and np.linalg.norm(j1[:, 0]) > 0.1
    j2 = state.point_jacobian("j2s6s200_joint_2", point)  # a joint name
    assert np.all(j2[:, 2] == 0.0) and np.linalg.norm(j2[:, 1]) > 0.1


def test_point_jacobian_at_the_tool_point_is_the_frame_jacobian(robot: Robot) -> None:
    for q in random_configurations(robot, 5, seed=7):
        state = robot.kinematics(q)
        data = robot.model.createData()
        pin.computeJointJacobians(robot.model, data, q)
        pin.updateFramePlacements(robot.model, data)
        fid = robot.model.getFrameId("j2s6s200_end_effector")
        ref = pin.getFrameJacobian(robot.model, data, fid, pin.LOCAL_WORLD_ALIGNED)
        for link in ("j2s6s200_end_effector", "j2s6s200_link_6", "j2s6s200_joint_3"):
            jac = state.point_jacobian(link, state.ee_position)
            np.testing.assert_allclose(jac, ref[:3], atol=1e-12)
        np.testing.assert_allclose(state.ee_jacobian, ref[:3], atol=1e-12)


def test_robot_point_jacobian_equals_state_point_jacobian(robot: Robot) -> None:
    q = random_configurations(robot, 1, seed=8)[0]
    p = np.array([0.05, 0.0, 0.5])
    np.testing.assert_array_equal(
        robot.point_jacobian(q, "j2s6s200_link_2", p),
        robot.kinematics(q).point_jacobian("j2s6s200_link_2", p),
    )


def test_batched_capsule_point_jacobians(robot: Robot) -> None:
    q = random_configurations(robot, 1, seed=9)[0]
    state = robot.kinematics(q)
    rng = np.random.default_rng(9)
    idx = np.array([6, 0, 3, 1, 2, 4, 5, 3])
    points = rng.normal(0.0, 0.3, (idx.size, 3))
    batch = state.capsule_point_jacobians(idx, points)
    assert batch.shape == (idx.size, 3, robot.nv)
    for i, (k, p) in enumerate(zip(idx, points, strict=True)):
        single = state.point_jacobian(state.capsules_world[k].name, p)
        np.testing.assert_allclose(batch[i], single, atol=1e-15)
    with pytest.raises(InvalidInputError):
        state.capsule_point_jacobians(idx, points[:-1])
    with pytest.raises(InvalidInputError):
        state.capsule_point_jacobians([7], points[:1])
    assert state.capsule_point_jacobians([], np.empty((0, 3))).shape == (0, 3, 3)


def test_capsules_world_are_the_local_capsules_moved(robot: Robot) -> None:
    q = random_configurations(robot, 1, seed=11)[0]
    state = robot.kinematics(q)
    assert len(state.capsules_world) == len(robot.capsules) == 7
    for local, world, seg in zip(
        robot.capsules, state.capsules_world, state.capsule_segments_world, strict=True
    ):
        placement = joint_placement(robot, q, capsule_joint(robot, local))
        assert world.name == local.name and world.radius == local.radius
        np.testing.assert_allclose(world.p0, placement.act(local.p0), atol=1e-12)
        np.testing.assert_allclose(world.p1, placement.act(local.p1), atol=1e-12)
        np.testing.assert_array_equal(seg, [world.p0, world.p1])
    np.testing.assert_array_equal(
        state.capsule_radii, [c.radius for c in robot.capsules]
    )


def test_state_is_a_snapshot_unaffected_by_later_ticks(robot: Robot) -> None:
    q1, q2 = random_configurations(robot, 2, seed=12)
    first = robot.kinematics(q1)
    point = first.capsules_world[3].p1.copy()
    saved = (
        first.ee_position.copy(),
        first.ee_jacobian.copy(),
        first.capsule_segments_world.copy(),
        first.point_jacobian("j2s6s200_link_3", point),
    )
    q1_copy = q1.copy()
    q1[:] = q2  # the caller reuses its buffer
    robot.kinematics(q2)  # the next tick overwrites robot.data
    np.testing.assert_array_equal(first.q, q1_copy)
    np.testing.assert_array_equal(first.ee_position, saved[0])
    np.testing.assert_array_equal(first.ee_jacobian, saved[1])
    np.testing.assert_array_equal(first.capsule_segments_world, saved[2])
    np.testing.assert_array_equal(
        first.point_jacobian("j2s6s200_link_3", point), saved[3]
    )


def test_bad_inputs_raise_qpslide_errors(robot: Robot) -> None:
    state = robot.kinematics(robot.home)
    with pytest.raises(InvalidInputError, match="unknown link"):
        state.point_jacobian("no_such_link", np.zeros(3))
    with pytest.raises(InvalidInputError, match="point_world"):
        state.point_jacobian("j2s6s200_link_2", np.zeros(2))
    with pytest.raises(ConfigurationError, match="shape"):
        robot.kinematics(np.zeros(3))
    with pytest.raises(ConfigurationError):
        robot.kinematics(["a", "b", "c", "d"])
