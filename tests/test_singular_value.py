"""Tests of qpslide.limitations.singular_value: the singular-value limitation.

References are independent of the code under test: singular values from
``np.linalg.svd`` of Pinocchio's own frame Jacobian (``pin.getFrameJacobian``),
gradients by central differences of them along ``q ⊕ h e_m``, motions by
integrating the configuration and measuring the singular values reached.
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pinocchio as pin
import pytest

from qpslide import robots, slide
from qpslide.errors import InvalidInputError
from qpslide.limitations import Limitation, Rows, TickInput
from qpslide.limitations.activation import Activation
from qpslide.limitations.singular_value import (
    LABEL,
    POSE_LABEL,
    RECOMMENDED,
    SingularValueLimitation,
    clear_of,
    recommended_activation,
    row_label,
    singular_values,
    smallest_singular_value,
    task_jacobian,
    task_jacobian_derivatives,
)
from qpslide.robot import EE_FRAME

H = 1e-6  # finite-difference step [rad]
L = 0.1  # characteristic length [m]
ARMS = ("jaco6", "ur5", "panda", "jaco3")
FULL_ARMS = ("jaco6", "ur5", "panda")
SHOULDER = {
    "jaco6": "j2s6s200_joint_2",
    "jaco3": "j2s6s200_joint_2",
    "ur5": "shoulder_lift_joint",
    "panda": "panda_joint2",
}
# Configurations [rad] where the two smallest singular values of the pose
# Jacobian (L = 0.1 m) are 0.017 m/rad within 0.1-0.35 mm/rad (found by least
# squares on sigma_5 - 0.017, sigma_6 - 0.017 from random starts).
NEAR_REPEATED = {
    "jaco6": (0.2498, 2.6695, 1.721, 1.4615, 2.6924, 0.0782),
    "ur5": (-0.0009, -2.0902, 1.0216, -2.096, -0.268, 0.0012),
    "panda": (-0.0021, -0.067, 0.0008, -0.5844, -0.0021, 3.0219, 0.7854),
}


@pytest.fixture(scope="module", params=ARMS)
def arm(request):
    return getattr(robots, request.param)()


def _robot(name):
    return getattr(robots, name)()


def pinocchio_jacobian(robot, q, task):
    """The task Jacobian from Pinocchio's frame Jacobian (independent route)."""
    model, data = robot.model, robot.model.createData()
    pin.computeJointJacobians(model, data, q)
    pin.updateFramePlacements(model, data)
    J = pin.getFrameJacobian(
        model, data, model.getFrameId(EE_FRAME), pin.LOCAL_WORLD_ALIGNED
    )
    return J[:3] if task == "position" else np.vstack([J[:3], L * J[3:]])


def sigmas(robot, q, task):
    return np.linalg.svd(pinocchio_jacobian(robot, q, task), compute_uv=False)


def random_configurations(robot, count, seed):
    rng = np.random.default_rng(seed)
    lo, hi = np.maximum(robot.lower, -math.pi), np.minimum(robot.upper, math.pi)
    return [robot.configuration(rng.uniform(lo, hi)) for _ in range(count)]


def tick_of(robot, q, dt=0.01):
    """A TickInput over end-effector velocities: M = J^-1 (jaco3) or J^+."""
    state = robot.kinematics(q)
    J = np.array(state.ee_jacobian)
    M = np.linalg.inv(J) if robot.nv == 3 else np.linalg.pinv(J)
    det = float(np.sqrt(np.linalg.det(J @ J.T)))
    return TickInput(state, robot.angles(q), J, M, det, (), dt)


# --- the maths ---------------------------------------------------------------------


@pytest.mark.parametrize("task", ["position", "pose"])
def test_task_jacobian_is_pinocchios_frame_jacobian(arm, task):
    for q in random_configurations(arm, 3, 1):
        ours = task_jacobian(arm.kinematics(q), task, L)
        assert np.allclose(ours, pinocchio_jacobian(arm, q, task), atol=1e-12)


@pytest.mark.parametrize("task", ["position", "pose"])
def test_gradient_matches_central_differences(arm, task):
    """dσ_i/dq_m (exact) against central differences of Pinocchio's σ_i."""
    for q in random_configurations(arm, 4, 2):
        found = singular_values(arm.kinematics(q), task, L)
        assert np.allclose(found.values, sigmas(arm, q, task), atol=1e-12)
        smallest = smallest_singular_value(arm.kinematics(q), task, L)
        assert smallest == pytest.approx(found.smallest, abs=1e-14)
        fd = np.empty_like(found.gradients)
        for m in range(arm.nv):
            e = np.zeros(arm.nv)
            e[m] = H
            up, down = arm.integrate(q, e, 1.0), arm.integrate(q, -e, 1.0)
            fd[:, m] = (sigmas(arm, up, task) - sigmas(arm, down, task)) / (2 * H)
        error = np.abs(found.gradients - fd).max() / np.abs(fd).max()
        assert error < 1e-6, (arm.name, task, error)


@pytest.mark.parametrize("task", ["position", "pose"])
def test_derivative_tensor_matches_differences_and_gradients(arm, task):
    """∂J/∂q_m (closed form) against differences of J; contracted, the gradient."""
    q = random_configurations(arm, 1, 3)[0]
    state = arm.kinematics(q)
    D = task_jacobian_derivatives(state, task, L)
    for m in range(arm.nv):
        e = np.zeros(arm.nv)
        e[m] = H
        up = pinocchio_jacobian(arm, arm.integrate(q, e, 1.0), task)
        down = pinocchio_jacobian(arm, arm.integrate(q, -e, 1.0), task)
        assert np.allclose(D[m], (up - down) / (2 * H), atol=1e-8)
    u, _, wt = np.linalg.svd(task_jacobian(state, task, L), full_matrices=False)
    contracted = np.einsum("ai,mak,ik->im", u, D, wt)
    assert np.allclose(contracted, singular_values(state, task, L).gradients)


@pytest.mark.parametrize("task", ["position", "pose"])
def test_clear_of_agrees_with_the_svd(arm, task):
    for q in random_configurations(arm, 3, 4):
        state = arm.kinematics(q)
        s = sigmas(arm, q, task)
        for bound in np.linspace(0.0, 1.2 * s[0], 40):
            assert clear_of(state, task, L, float(bound)) == (s[-1] > bound)
        assert not clear_of(state, task, L, float(s[-1]))  # at the value: rows


# --- the rows ----------------------------------------------------------------------


def test_is_a_limitation_and_far_from_singular_gives_no_row(arm):
    """At home (well away from singularities) the recommended values add no row."""
    for task in RECOMMENDED[arm.name]:
        limitation = SingularValueLimitation(
            recommended_activation(arm.name, task), task=task
        )
        assert isinstance(limitation, Limitation)
        G, b, labels = limitation.joint_rows(arm.kinematics(arm.home), 0.01)
        assert G.shape == (0, arm.nv) and b.shape == (0,) and labels == ()
    rows = limitation.rows(tick_of(arm, arm.home))
    assert isinstance(rows, Rows) and len(rows) == 0


def test_one_row_per_value_below_detection_smallest_first(arm):
    q = arm.home
    for task, label in (("position", LABEL), ("pose", POSE_LABEL)):
        s = sigmas(arm, q, task)
        detection = 0.5 * (s[-2] + s[-3]) if len(s) > 2 else 1.1 * s[0]
        expected = int(np.sum(s < detection))
        limitation = SingularValueLimitation(
            Activation("damper", detection, 0.5 * s[-1]), task=task
        )
        G, _, labels = limitation.joint_rows(arm.kinematics(q), 0.01)
        grads = singular_values(arm.kinematics(q), task, L).gradients
        assert labels[0] == label and len(labels) == expected
        assert labels == tuple(row_label(task, k) for k in range(1, expected + 1))
        assert np.allclose(G, grads[::-1][:expected])


def stretched(robot, sigma, task="position"):
    """A configuration pushed from home out along the shoulder-hand line to σ."""
    q = robot.home.copy()
    data = robot.model.createData()
    pin.forwardKinematics(robot.model, data, q)
    shoulder = data.oMi[robot.model.getJointId(SHOULDER[robot.name])].translation
    for _ in range(3000):
        state = robot.kinematics(q)
        if singular_values(state, task, L).smallest < sigma:
            return q
        p = state.ee_position
        J = state.ee_jacobian
        step = np.linalg.pinv(J) @ (
            0.001 * (p - shoulder) / np.linalg.norm(p - shoulder)
        )
        q = robot.integrate(q, step, 1.0)
    raise AssertionError("never reached")


def test_row_direction_increases_sigma_to_first_order(arm):
    """Along u = t a (end-effector velocity), σ grows by t |a|^2 to first order."""
    q = stretched(arm, 0.06)
    limitation = SingularValueLimitation(recommended_activation(arm.name))
    tick = tick_of(arm, q)
    rows = limitation.rows(tick)
    assert rows.labels[0] == LABEL
    a = rows.normals[0]
    s0 = sigmas(arm, q, "position")[-1]
    for t in (1e-4, -1e-4):
        qdot = tick.jacobian_inverse @ (t * a)
        moved = sigmas(arm, arm.integrate(q, qdot, 1.0), "position")[-1]
        assert moved - s0 == pytest.approx(t * a @ a, rel=1e-2)


@pytest.mark.parametrize("mode", ["damper", "paper"])
def test_offsets_follow_the_activation(arm, mode):
    q = stretched(arm, 0.06)
    s = sigmas(arm, q, "position")[-1]
    for safety in (0.03, 0.08):  # approaching (b <= 0), violated (b > 0)
        activation = Activation(mode, 0.1, safety, 0.1, 0.02)
        _, b, _ = SingularValueLimitation(activation).joint_rows(
            arm.kinematics(q), 0.02
        )
        # a band, never a push: inside it the row only forbids going deeper
        expected = min(activation.offset(s, 0.02), 0.0)
        assert b[0] == pytest.approx(expected, abs=1e-15)
        assert b[0] <= 0.0
        if s < safety or mode == "paper":
            assert b[0] == 0.0


def test_the_row_at_the_singularity_points_out():
    """At σ = 0 (jaco6's straight wrist, pose task) +g increases σ."""
    robot = _robot("jaco6")
    angles = robot.angles(robot.home)
    angles[4] = math.pi  # joint 5: wrist straight
    q = robot.configuration(angles)
    assert sigmas(robot, q, "pose")[-1] < 1e-12
    limitation = SingularValueLimitation(
        recommended_activation("jaco6", "pose"), task="pose"
    )
    G, b, _ = limitation.joint_rows(robot.kinematics(q), 0.01)
    assert b[0] == 0.0  # not deeper; it never pushes
    g = G[0]
    eps = 1e-4
    moved = sigmas(robot, robot.integrate(q, eps * g, 1.0), "pose")[-1]
    assert moved >= 0.99 * eps * (g @ g)


# --- motions -----------------------------------------------------------------------


@pytest.mark.parametrize("name", ARMS)
def test_pushing_out_to_full_stretch_slows_and_stops_before_it(name):
    """Position task through TickInput (u = v, M = J^-1 or J^+), 0.2 m/s push."""
    robot = _robot(name)
    limitation = SingularValueLimitation(recommended_activation(name))
    activation = limitation.activation
    q, dt = robot.home.copy(), 0.02
    data = robot.model.createData()
    pin.forwardKinematics(robot.model, data, q)
    shoulder = data.oMi[robot.model.getJointId(SHOULDER[name])].translation.copy()
    detected, lowest = False, np.inf
    for _ in range(int(6.0 / dt)):
        tick = tick_of(robot, q, dt)
        p = tick.state.ee_position
        v_user = 0.2 * (p - shoulder) / np.linalg.norm(p - shoulder)
        rows = limitation.rows(tick)
        # a row exactly when sigma (Pinocchio's) is below the detection value
        below = sigmas(robot, q, "position")[-1] < activation.detection_distance
        assert bool(len(rows)) == below
        v = slide(v_user, rows.normals, rows.offsets) if len(rows) else v_user
        detected = detected or below
        q = robot.integrate(q, tick.jacobian_inverse @ v, dt)
        lowest = min(lowest, sigmas(robot, q, "position")[-1])
    s = sigmas(robot, q, "position")
    assert detected
    assert lowest >= activation.safety_distance - 1e-4
    assert s[-1] < activation.safety_distance + 2e-3  # it went as far as allowed
    assert 30.0 <= s[0] / s[-1] <= 100.0  # the measured condition number
    assert abs(v @ v_user) / 0.2 < 0.05  # no longer moving outwards


def joint_mode_run(robot, q, limitation, direction, seconds, dt=0.01):
    """Joint mode (u = q̇, M = I): the pushed q̇_u slid on the joint rows."""
    lowest = np.inf
    for _ in range(int(seconds / dt)):
        state = robot.kinematics(q)
        q_user = direction(state)
        G, b, labels = limitation.joint_rows(state, dt)
        qdot = slide(q_user, G, b, method="qp") if labels else q_user
        q = robot.integrate(q, qdot, dt)
        lowest = min(lowest, sigmas(robot, q, limitation.task)[-1])
    return q, qdot, lowest


@pytest.mark.parametrize("name", FULL_ARMS)
def test_pose_task_joint_mode_push_stops_at_safety(name):
    """Pushing down the pose σ's gradient at 0.5 rad/s stops at σ_s."""
    robot = _robot(name)
    limitation = SingularValueLimitation(
        recommended_activation(name, "pose"), task="pose"
    )

    def down(state):
        g = singular_values(state, "pose", L).smallest_gradient
        return -0.5 * g / np.linalg.norm(g)

    q, qdot, lowest = joint_mode_run(robot, robot.home, limitation, down, 6.0)
    safety = limitation.activation.safety_distance
    assert lowest >= safety - 1e-4
    assert sigmas(robot, q, "pose")[-1] < safety + 1e-3
    assert np.linalg.norm(qdot) < 0.01


@pytest.mark.parametrize("name", FULL_ARMS)
def test_near_repeated_smallest_values_still_stop(name):
    """Two equal smallest values: both get a row, the arm still stops at σ_s."""
    robot = _robot(name)
    q = robot.configuration(np.array(NEAR_REPEATED[name]))
    state = robot.kinematics(q)
    found = singular_values(state, "pose", L)
    assert found.values[-2] - found.values[-1] < 5e-4
    limitation = SingularValueLimitation(
        recommended_activation(name, "pose"), task="pose"
    )
    _, _, labels = limitation.joint_rows(state, 0.01)
    assert labels[:2] == (POSE_LABEL, row_label("pose", 2))
    both = found.gradients[-1] / np.linalg.norm(found.gradients[-1])
    both += found.gradients[-2] / np.linalg.norm(found.gradients[-2])
    push = -0.5 * both / np.linalg.norm(both)  # lowers both, fixed in joint space
    assert np.all(found.gradients[-2:] @ push < -0.01)  # both pushed down
    q, qdot, lowest = joint_mode_run(robot, q, limitation, lambda _: push, 3.0)
    safety = limitation.activation.safety_distance
    assert lowest >= safety - 1e-4
    end = singular_values(robot.kinematics(q), "pose", L)
    assert np.all(end.values[-2:] < safety + 1e-3)  # both went as far as allowed
    assert np.all(end.gradients[-2:] @ qdot > -1e-3)  # and no longer approach


# --- bad input ---------------------------------------------------------------------


@pytest.mark.parametrize(
    ("kwargs", "argument"),
    [
        ({"activation": (0.1, 0.03)}, "activation"),
        ({"activation": Activation("damper", 0.1, 0.0)}, "safety_distance"),
        ({"task": "orientation"}, "task"),
        ({"characteristic_length": 0.0}, "characteristic_length"),
        ({"characteristic_length": -1.0}, "characteristic_length"),
        ({"characteristic_length": math.nan}, "characteristic_length"),
        ({"characteristic_length": "long"}, "characteristic_length"),
    ],
)
def test_bad_construction_is_refused(kwargs, argument):
    args = {"activation": Activation("damper", 0.1, 0.03), **kwargs}
    activation = args.pop("activation")
    with pytest.raises(InvalidInputError) as error:
        SingularValueLimitation(activation, **args)
    assert error.value.argument == argument


def test_bad_tick_input_is_refused():
    robot = _robot("ur5")
    limitation = SingularValueLimitation(Activation("damper", 10.0, 0.03))
    state = robot.kinematics(robot.home)
    with pytest.raises(InvalidInputError, match="KinematicState"):
        limitation.joint_rows(robot.home, 0.01)
    for dt in (0.0, -0.01, math.inf, "fast"):
        with pytest.raises(InvalidInputError) as error:
            limitation.joint_rows(state, dt)
        assert error.value.argument == "dt"
    tick = SimpleNamespace(state=state, dt=0.01, jacobian_inverse=np.eye(3))
    with pytest.raises(InvalidInputError) as error:
        limitation.rows(tick)  # M must have nv = 6 rows
    assert error.value.argument == "jacobian_inverse"
    with pytest.raises(InvalidInputError):
        singular_values(state, "twist")


@pytest.mark.parametrize(("name", "task"), [("kuka", "position"), ("jaco3", "pose")])
def test_unmeasured_robot_or_task_is_refused(name, task):
    with pytest.raises(InvalidInputError, match="measured"):
        recommended_activation(name, task)
