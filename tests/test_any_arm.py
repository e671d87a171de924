"""Any arm: the 6-joint JACO, the UR5 and the Panda driven in joint space.

What issue "any arm" asks to hold, on each arm:

* a diagonal push into a wall in front of the hand slides along it, and no link,
  judged on the URDF's own collision geometry (coal, mesh against box), comes
  closer than the safety distance minus the documented first-order gap
  (``max_tick_error``);
* free motion tracks the user's velocity exactly;
* joint positions and speeds stay within the URDF's limits;
* ``step.velocity`` equals an independent QP on ``step.joint_rows`` and
  ``step.jacobian``.
"""

from __future__ import annotations

import math

import coal
import numpy as np
import pinocchio as pin
import pytest

import qpslide
from qpslide.robots import jaco3, jaco6, panda, ur5

ARMS = {"jaco6": jaco6, "ur5": ur5, "panda": panda}
DT = 0.01
SAFETY = 0.01
TICK_ERROR = 5e-4  # the controller's default max_tick_error [m]
_LOADER = coal.CachedMeshLoader()


@pytest.fixture(scope="module", params=list(ARMS))
def arm(request):
    return ARMS[request.param]()


def _outward(robot):
    """The hand's point and the horizontal unit vector from the base to it."""
    point = robot.kinematics(robot.home).ee_position
    radial = np.array([point[0], point[1], 0.0])
    return point, radial / np.linalg.norm(radial)


def _wall(robot, gap=0.08, thickness=0.05):
    """A wall 1.2 m x 1.2 m facing the hand, ``gap`` [m] in front of the arm.

    The gap is measured from the capsule that reaches farthest along ``out``
    at home (the Panda's link 6 reaches past its hand's point).
    """
    point, out = _outward(robot)
    side = np.cross([0.0, 0.0, 1.0], out)
    rotation = np.column_stack([out, side, [0.0, 0.0, 1.0]])
    front = max(
        max((c.p0 - point) @ out, (c.p1 - point) @ out) + c.radius
        for c in robot.kinematics(robot.home).capsules_world
    )
    center = point + out * (max(front, 0.0) + gap + thickness / 2)
    box = qpslide.Box(
        center=center, size=(thickness, 1.2, 1.2), rotation=rotation, name="wall"
    )
    return box, out, side


def _collision_model(robot):
    return pin.buildGeomFromUrdf(
        robot.model,
        str(robot.urdf_path),
        pin.GeometryType.COLLISION,
        package_dirs=robot.package_dirs,
        mesh_loader=_LOADER,
    )


def _mesh_clearance(robot, geom, q, box) -> float:
    """Smallest distance [m] of the URDF's collision geometry at ``q`` to ``box``."""
    data = robot.model.createData()
    gdata = pin.GeometryData(geom)
    pin.updateGeometryPlacements(robot.model, data, geom, gdata, q)
    shape = coal.Box(*np.asarray(box.size, dtype=float).tolist())
    placed = coal.Transform3s(np.asarray(box.rotation), np.asarray(box.center))
    out = math.inf
    for k, obj in enumerate(geom.geometryObjects):
        if obj.parentJoint == 0:  # the fixed base: no velocity moves it
            continue
        pose = gdata.oMg[k]
        result = coal.DistanceResult()
        coal.distance(
            obj.geometry,
            coal.Transform3s(pose.rotation, pose.translation),
            shape,
            placed,
            coal.DistanceRequest(),
            result,
        )
        out = min(out, result.min_distance)
    return out


def _within_limits(robot, q, qdot):
    angles = robot.angles(q)
    assert np.all(angles >= robot.lower - 1e-9), (angles, robot.lower)
    assert np.all(angles <= robot.upper + 1e-9), (angles, robot.upper)
    assert np.all(np.abs(qdot) <= robot.velocity_limits * (1 + 1e-12)), qdot


def test_a_diagonal_push_into_a_wall_slides_along_it(arm):
    wall, out, side = _wall(arm)
    controller = qpslide.SlidingController(
        arm, qpslide.Scene([wall]), activation="damper", safety_distance=SAFETY
    )
    geom = _collision_model(arm)
    v_user = 0.1 * (out + side) / math.sqrt(2.0)
    q, start = arm.home, arm.kinematics(arm.home).ee_position
    touched = False
    for k in range(250):
        step = controller.step(q, v_user, DT)
        _within_limits(arm, q, step.qdot)
        q = arm.integrate(q, step.qdot, DT)
        touched = touched or any("wall" in label for label in step.active)
        if k % 25 == 24:
            clearance = _mesh_clearance(arm, geom, q, wall)
            assert clearance >= SAFETY - TICK_ERROR, (k, clearance)
    end = arm.kinematics(q).ee_position
    moved = end - start
    assert touched, "the wall never shaped the answer"
    # it slid: the sideways command was kept, the approach stopped (the UR5's
    # wrist turns the tool point toward the wall while the flange slides; the
    # tick's bounds no longer scale that away, tests/test_exact_ticks.py)
    kept = 0.9
    assert moved @ side > kept * 2.5 * 0.1 / math.sqrt(2.0), moved
    face = (np.asarray(wall.center) - start) @ out - 0.025  # the wall's face
    assert moved @ out < face - SAFETY, (moved, face)
    assert _mesh_clearance(arm, geom, q, wall) >= SAFETY - TICK_ERROR
    assert step.velocity @ side > kept * 0.05, step.velocity
    # hardly toward the wall any more (0.0707 m/s asked): the damper lets a
    # capsule point approach slowly, and the hand may turn while it does (the
    # UR5's tool point still gains ~10 mm/s by turning its wrist)
    assert step.velocity @ out < 0.25 * 0.0707, step.velocity


def test_in_the_pose_task_a_push_into_the_wall_slides_along_it(arm):
    wall, out, side = _wall(arm)
    controller = qpslide.SlidingController(
        arm, qpslide.Scene([wall]), activation="damper", task="pose"
    )
    twist = np.concatenate([0.1 * (out + side) / math.sqrt(2.0), np.zeros(3)])
    q, start = arm.home, arm.kinematics(arm.home).ee_position
    for _ in range(250):
        step = controller.step(q, twist, DT)
        _within_limits(arm, q, step.qdot)
        q = arm.integrate(q, step.qdot, DT)
        assert step.min_clearance >= SAFETY - TICK_ERROR
    moved = arm.kinematics(q).ee_position - start
    kept = 0.9
    assert moved @ side > kept * 2.5 * 0.1 / math.sqrt(2.0), moved
    face = (np.asarray(wall.center) - start) @ out - 0.025  # the wall's face
    assert moved @ out < face - SAFETY, (moved, face)


def test_free_motion_tracks_the_user_exactly(arm):
    controller = qpslide.SlidingController(arm, qpslide.Scene())
    _, out = _outward(arm)
    v_user = np.array([0.0, 0.0, 0.05]) + 0.03 * out
    q = arm.home
    for _ in range(20):
        step = controller.step(q, v_user, DT)
        np.testing.assert_allclose(step.velocity, v_user, atol=1e-10)
        np.testing.assert_allclose(step.jacobian @ step.qdot, v_user, atol=1e-10)
        assert step.scale == 1.0
        q = arm.integrate(q, step.qdot, DT)


def test_a_twist_is_tracked_in_the_pose_task(arm):
    controller = qpslide.SlidingController(
        arm, qpslide.Scene(), task="pose", activation="damper"
    )
    twist = np.array([0.02, -0.01, 0.03, 0.0, 0.0, 0.2])
    step = controller.step(arm.home, twist, DT)
    assert step.jacobian.shape == (6, arm.nv)
    np.testing.assert_allclose(step.velocity, twist, atol=1e-10)
    frame = arm.model.getFrameId(arm.end_effector_frame)
    data = arm.model.createData()
    pin.computeJointJacobians(arm.model, data, arm.home)
    pin.updateFramePlacements(arm.model, data)
    reference = pin.getFrameJacobian(arm.model, data, frame, pin.LOCAL_WORLD_ALIGNED)
    np.testing.assert_allclose(step.jacobian, reference, atol=1e-12)


def _independent_velocity(step, v_user, weights):
    """v_m of ``step``'s joint rows by proxsuite's dense QP at tight settings."""
    import proxsuite

    G, h = step.joint_rows.normals, step.joint_rows.offsets
    J = step.jacobian
    W = np.diag(weights)
    nv = J.shape[1]
    H = J.T @ W @ J + 1e-12 * np.eye(nv)
    g = -J.T @ W @ v_user
    qp = proxsuite.proxqp.dense.QP(nv, 0, len(h))
    qp.settings.eps_abs = 1e-10
    qp.settings.eps_rel = 0.0
    qp.settings.max_iter = 20000  # (at 1e-12 one Panda tick ran for minutes)
    qp.init(H, g, None, None, G, h, np.full(len(h), 1e20))
    qp.solve()
    return J @ qp.results.x


@pytest.mark.parametrize("name", ["jaco3", *ARMS])
def test_the_step_velocity_is_an_independent_qp_on_its_joint_rows(name):
    robot = jaco3() if name == "jaco3" else ARMS[name]()
    wall, out, side = _wall(robot, gap=0.03)
    controller = qpslide.SlidingController(
        robot, qpslide.Scene([wall]), activation="damper"
    )
    v_user = 0.1 * (out + side) / math.sqrt(2.0)
    q = robot.home
    for k in range(60):
        step = controller.step(q, v_user, DT)
        if k % 15 == 14:
            assert step.joint_rows.normals.shape[1] == robot.nv
            assert step.joint_space == (name != "jaco3")
            reference = _independent_velocity(step, v_user, np.ones(3))
            executed = step.velocity / step.scale
            # where the task tolerance acted (a sliver: the jaco6's fingers on
            # the wall), v_m is exact_velocity and the executed one within
            # task_tolerance of it in each component
            result = getattr(step.result, "exact_velocity", None)
            exact = executed if result is None else result
            np.testing.assert_allclose(exact, reference, atol=1e-6)
            tolerance = controller.task_tolerance * (1 + 1e-9)
            np.testing.assert_array_less(np.abs(executed - exact), tolerance + 1e-15)
        q = robot.integrate(q, step.qdot, DT)
    assert step.active, "the wall was never met: the comparison would be trivial"


def test_pushing_out_to_full_stretch_stops_before_the_singularity(arm):
    from qpslide.limitations.singular_value import (
        RECOMMENDED,
        smallest_singular_value,
    )

    stop = RECOMMENDED[arm.name]["position"].safety_distance
    controller = qpslide.SlidingController(arm, qpslide.Scene(), activation="damper")
    point, out = _outward(arm)
    v_user = 0.2 * out
    q, lowest = arm.home, math.inf
    for _ in range(600):  # 6 s: farther than the arm reaches
        step = controller.step(q, v_user, DT)
        _within_limits(arm, q, step.qdot)
        q = arm.integrate(q, step.qdot, DT)
        lowest = min(lowest, smallest_singular_value(arm.kinematics(q)))
    reach = (arm.kinematics(q).ee_position - point) @ out
    assert reach > 0.1, reach  # it went out
    # and never lost a direction: the singular value stayed at its threshold
    # (to first order), the push slid along the reach's boundary, slowed
    assert lowest >= stop - 1e-3, lowest
    assert any("singular value" in label for label in step.active), step.active
    assert step.velocity @ out < 0.1 * 0.2, step.velocity


@pytest.mark.parametrize(
    ("options", "argument"),
    [
        ({"task": "twist"}, "task"),
        ({"task": "pose", "characteristic_length": 0.0}, "characteristic_length"),
        ({"task": "pose", "characteristic_length": True}, "characteristic_length"),
        ({"secondary": "fastest"}, "secondary"),
        ({"posture_gain": -1.0}, "posture_gain"),
        ({"posture_gain": True}, "posture_gain"),
        ({"singular_value": "bogus"}, "singular_value"),
        ({"velocity_limit_scale": True}, "velocity_limit_scale"),
        ({"posture_gain": "1"}, "posture_gain"),
        ({"max_speed": "0.1"}, "max_speed"),
    ],
)
@pytest.mark.parametrize("name", ["jaco3", "panda"])
def test_bad_options_are_refused_naming_them(name, options, argument):
    robot = jaco3() if name == "jaco3" else ARMS[name]()
    with pytest.raises(qpslide.InvalidInputError) as err:
        qpslide.SlidingController(robot, qpslide.Scene(), **options)
    assert err.value.argument == argument


@pytest.mark.parametrize(
    "v_user", [[True, False, True], ["0.1", "0", "0"], [0.1j, 0, 0], [0.1, 0.0]]
)
def test_a_command_that_is_not_three_real_numbers_is_refused(v_user):
    robot = ARMS["panda"]()
    controller = qpslide.SlidingController(robot, qpslide.Scene())
    with pytest.raises(qpslide.InvalidInputError, match="v_user"):
        controller.step(robot.home, v_user, DT)


def test_a_configuration_of_bools_or_strings_is_refused():
    robot = ARMS["ur5"]()
    controller = qpslide.SlidingController(robot, qpslide.Scene())
    for q in ([True] * robot.nq, ["0.1"] * robot.nq):
        with pytest.raises(qpslide.ConfigurationError, match="real numbers"):
            controller.step(q, [0.0, 0.0, 0.0], DT)


def test_the_posture_never_slows_the_users_command():
    """Away from home, the posture velocity takes at most a quarter of a bound."""
    robot = ARMS["panda"]()
    controller = qpslide.SlidingController(
        robot, qpslide.Scene(), secondary="posture", posture_gain=1.0
    )
    rng = np.random.default_rng(1)
    v_user = np.array([0.05, -0.03, 0.04])
    for _ in range(20):
        angles = robot.angles(robot.home) + rng.uniform(-1.0, 1.0, robot.nv)
        angles = np.clip(angles, robot.lower + 0.2, robot.upper - 0.2)
        q = robot.configuration(angles)
        for dt in (0.01, 0.03):
            step = controller.step(q, v_user, dt)
            if step.active:  # a self pair or a limit shaped it: not free motion
                continue
            assert step.scale == 1.0, (step.limited, angles)
            np.testing.assert_allclose(step.velocity, v_user, atol=1e-10)


def test_a_tick_given_as_a_string_is_refused():
    robot = ARMS["panda"]()
    controller = qpslide.SlidingController(robot, qpslide.Scene())
    with pytest.raises(qpslide.InvalidInputError, match="dt"):
        controller.step(robot.home, [0.0, 0.0, 0.0], "0.01")
