"""Bad input: every public entry point refuses it with a qpslide error naming it.

Each probe calls one entry point with one wrong argument (None, a bool, a
string, a list for a dict or a dict for a list, NaN, inf, a negative or huge
number, a wrong shape, a complex number) and expects a
:class:`~qpslide.errors.QPSlideError` whose message names that argument:
never a raw TypeError / ValueError / AttributeError from numpy, Pinocchio or
Python, and never a silent reinterpretation (``True`` read as 1, ``"0.01"``
read as 0.01, a list of joint names read as a mapping).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import qpslide
from qpslide import Box, BoxZone, HalfSpaceZone, Scene, SlidingController, Sphere
from qpslide.errors import QPSlideError
from qpslide.robots import example_robot_data

NAN, INF = math.nan, math.inf
UR5 = "example-robot-data/robots/ur_description/urdf/ur5_robot.urdf"


@pytest.fixture(scope="module")
def files():
    return example_robot_data(UR5)


@pytest.fixture(scope="module")
def robot():
    return qpslide.robots.ur5()


@pytest.fixture(scope="module")
def jaco3():
    return qpslide.robots.jaco3()


def expect(argument, call):
    """``call()`` raises a QPSlideError whose message names ``argument``."""
    with pytest.raises(QPSlideError) as info:
        call()
    assert argument in str(info.value), (argument, str(info.value))
    return info.value


# --- load_robot -------------------------------------------------------------------

LOAD_PROBES = [
    ("urdf_path", None),
    ("urdf_path", 42),
    ("urdf_path", True),
    ("urdf_path", ["a.urdf"]),
    ("urdf_path", "/no/such/robot.urdf"),
    ("end_effector_frame", None),
    ("end_effector_frame", 42),
    ("end_effector_frame", "no_such_frame"),
    ("locked_joints", ["elbow_joint"]),
    ("locked_joints", "elbow_joint"),
    ("locked_joints", 42),
    ("locked_joints", {"elbow_joint": True}),
    ("locked_joints", {"elbow_joint": "1"}),
    ("locked_joints", {"elbow_joint": NAN}),
    ("locked_joints", {"elbow_joint": INF}),
    ("locked_joints", {"elbow_joint": 1 + 2j}),
    ("locked_joints", {"elbow_joint": [1.0]}),
    ("locked_joints", {"elbow_joint": None}),
    ("locked_joints", {"elbow_joint": 100.0}),
    ("locked_joints", {"no_such_joint": 0.0}),
    ("locked_joints", {42: 0.0}),
    ("end_effector_offset", None),
    ("end_effector_offset", "abc"),
    ("end_effector_offset", [0.0, 0.0]),
    ("end_effector_offset", [NAN, 0.0, 0.0]),
    ("end_effector_offset", [True, False, False]),
    ("end_effector_offset", [1j, 0.0, 0.0]),
    ("end_effector_offset", {"x": 0.0}),
    ("package_dirs", 42),
    ("package_dirs", "/tmp"),
    ("package_dirs", [42]),
    ("capsules", 42),
    ("capsules", [42]),
    ("capsules", "capsule"),
    ("capsule_margin", True),
    ("capsule_margin", "0.01"),
    ("capsule_margin", None),
    ("capsule_margin", -0.01),
    ("capsule_margin", NAN),
    ("capsule_margin", INF),
    ("capsule_margin", 1e3),
    ("capsule_margin", 0.01j),
    ("srdf", 42),
    ("srdf", True),
    ("srdf", "/no/such/robot.srdf"),
    ("self_pairs", 42),
    ("self_pairs", "ab"),
    ("self_pairs", {"base_link": "forearm_link"}),
    ("self_pairs", [("base_link",)]),
    ("self_pairs", [42]),
    ("self_pairs", [("base_link", "no_such_link")]),
    ("unprotected_links", 42),
    ("unprotected_links", [42]),
    ("unprotected_links", {"base_link": 1}),
    ("unprotected_links", ["no_such_link"]),
    ("home_angles", "abc"),
    ("home_angles", [NAN] * 6),
    ("home_angles", [0.0] * 5),
    ("home_angles", [True] * 6),
    ("home_angles", [1j] * 6),
    ("home_angles", {"elbow_joint": 0.0}),
    ("home_angles", [100.0] * 6),
    ("name", 42),
    ("name", True),
    ("name", ["ur5"]),
    ("velocity_limits", [True] * 6),
    ("velocity_limits", "1"),
    ("velocity_limits", [NAN] * 6),
    ("velocity_limits", [INF] * 6),
    ("velocity_limits", [-1.0] * 6),
    ("velocity_limits", [0.0] * 6),
    ("velocity_limits", [1.0] * 5),
    ("velocity_limits", [1j] * 6),
    ("velocity_limits", {"elbow_joint": 1.0}),
    ("velocity_limits", 3.0),
]


@pytest.mark.parametrize(("argument", "value"), LOAD_PROBES)
def test_load_robot_refuses(files, argument, value):
    urdf, share = files
    kwargs = {
        "end_effector_frame": "tool0",
        "package_dirs": [share],
        "self_pairs": [],
    }
    if argument == "urdf_path":
        urdf = value
    else:
        kwargs[argument] = value
    expect(argument, lambda: qpslide.load_robot(urdf, **kwargs))


@pytest.mark.parametrize("value", [["elbow_joint"], {"elbow_joint": True}, 42])
def test_robot_factories_refuse_bad_locks(value):
    expect("locked_joints", lambda: qpslide.robots.ur5(locked_joints=value))


# --- Robot methods ----------------------------------------------------------------

ARRAY_PROBES = [
    None,
    "abc",
    True,
    [True] * 6,
    [1j] * 6,
    [0.0] * 5,
    [[0.0] * 6],
    [NAN] + [0.0] * 5,
    [INF] + [0.0] * 5,
    {"a": 0.0},
]


@pytest.mark.parametrize("value", ARRAY_PROBES)
def test_configuration_refuses(robot, value):
    expect("angles", lambda: robot.configuration(value))


@pytest.mark.parametrize("value", ARRAY_PROBES)
def test_kinematics_refuses(robot, value):
    expect("q", lambda: robot.kinematics(value))


@pytest.mark.parametrize("value", ARRAY_PROBES)
def test_integrate_refuses_qdot(robot, value):
    expect("qdot", lambda: robot.integrate(robot.home, value, 0.01))


@pytest.mark.parametrize("value", ARRAY_PROBES)
def test_integrate_refuses_q(robot, value):
    expect("q", lambda: robot.integrate(value, np.zeros(6), 0.01))


@pytest.mark.parametrize(
    "value", [None, True, "0.01", NAN, INF, [0.01], 0.01j, 1e308, -1e308]
)
def test_integrate_refuses_dt(robot, value):
    expect("dt", lambda: robot.integrate(robot.home, np.ones(6), value))


# --- SlidingController ------------------------------------------------------------

NUMBER_PROBES = [True, "0.1", None, NAN, INF, -1.0, 1j, [0.1]]
POSITIVE = [
    "characteristic_length",
    "detection_distance",
    "damper_gain",
    "joint_margin",
    "joint_damper_gain",
    "max_recovery_speed",
    "max_speed",
    "max_tick_error",
    "velocity_limit_scale",
]
NON_NEGATIVE = [
    "posture_gain",
    "safety_distance",
    "recovery_speed",
    "joint_recovery_speed",
]
CONTROLLER_PROBES = (
    [(name, value) for name in POSITIVE for value in [*NUMBER_PROBES, 0.0]]
    + [(name, value) for name in NON_NEGATIVE for value in NUMBER_PROBES]
    + [
        ("task", None),
        ("task", 42),
        ("task", "twist"),
        ("task", ["pose"]),
        ("secondary", None),
        ("secondary", 42),
        ("secondary", ["posture"]),
        ("secondary", "fastest"),
        ("posture_gain", 1e9),
        ("method", None),
        ("method", 42),
        ("method", "magic"),
        ("method", ["qp"]),
        ("method", "paper"),
        ("solver", 42),
        ("solver", True),
        ("solver", "magic"),
        ("activation", None),
        ("activation", 42),
        ("activation", "spring"),
        ("safety_distance", 1.0),  # >= the detection distance
        ("velocity_limit_scale", 2.0),
        ("singular_value", 42),
        ("singular_value", True),
        ("singular_value", "best"),
        ("self_pairs", 42),
        ("self_pairs", "ab"),
        ("self_pairs", {"base_link": "forearm_link"}),
        ("self_pairs", [("base_link", "forearm_link", "ee_link")]),
        ("self_pairs", [42]),
        ("ignore", 42),
        ("ignore", "ab"),
        ("ignore", {"base_link": "*"}),
        ("ignore", [42]),
        ("ignore", [("base_link",)]),
        ("ignore", [("no_such_link", "*")]),
        ("extra", 42),
        ("extra", [42]),
        ("extra", "limitation"),
        ("strict", "yes"),
        ("strict", 1),
        ("strict", None),
    ]
)


@pytest.mark.parametrize(("argument", "value"), CONTROLLER_PROBES)
def test_controller_refuses(robot, argument, value):
    expect(argument, lambda: SlidingController(robot, Scene(), **{argument: value}))


@pytest.mark.parametrize("value", [None, "ur5", 42])
def test_controller_refuses_a_robot_that_is_not_one(value):
    expect("robot", lambda: SlidingController(value, Scene()))


@pytest.mark.parametrize("value", [None, [], [Sphere([1, 0, 0], 0.1)], "scene"])
def test_controller_refuses_a_scene_that_is_not_one(robot, value):
    expect("scene", lambda: SlidingController(robot, value))


@pytest.mark.parametrize(
    "name", ["elbow_margin", "shoulder_radius"]
)  # jaco3's own limitations
@pytest.mark.parametrize("value", [True, "0.1", NAN, INF, -1.0, 1j])
def test_jaco3_controller_refuses(jaco3, name, value):
    expect(name, lambda: SlidingController(jaco3, Scene(), **{name: value}))


@pytest.mark.parametrize("name", ["elbow_margin", "shoulder_radius"])
@pytest.mark.parametrize("value", ["x", -1.0])
def test_any_arm_controller_refuses_jaco3s_options_too(robot, name, value):
    """Used by jaco3 only, but a bad value is an error on every arm, not
    silently ignored."""
    expect(name, lambda: SlidingController(robot, Scene(), **{name: value}))


def test_load_robot_refuses_to_lock_every_joint(files):
    urdf, share = files
    joints = ("shoulder_pan", "shoulder_lift", "elbow", "wrist_1", "wrist_2")
    locks = {f"{name}_joint": 0.0 for name in (*joints, "wrist_3")}
    call = lambda: qpslide.load_robot(  # noqa: E731
        urdf, end_effector_frame="tool0", package_dirs=[share], locked_joints=locks
    )
    assert "nothing is left to move" in str(expect("locked_joints", call))


# --- step and rollout -------------------------------------------------------------

V_PROBES = [
    None,
    "abc",
    True,
    [True, False, False],
    [1j, 0.0, 0.0],
    [0.1, 0.0],
    [[0.1, 0.0, 0.0]],
    [NAN, 0.0, 0.0],
    [INF, 0.0, 0.0],
    {"x": 0.1},
]
DT_PROBES = [None, True, "0.01", 0.0, -0.01, NAN, INF, 2.0, [0.01], 0.01j]


@pytest.fixture(scope="module")
def controller(robot):
    return SlidingController(robot, Scene())


@pytest.mark.parametrize("value", ARRAY_PROBES)
def test_step_refuses_q(controller, value):
    expect("q", lambda: controller.step(value, [0.1, 0.0, 0.0], 0.01))


def test_step_refuses_q_outside_the_limits(controller, robot):
    angles = robot.angles(robot.home)
    angles[2] = 4.0  # the elbow's limits are +-pi
    expect("q", lambda: controller.step(robot.configuration(angles), [0, 0, 0], 0.01))


@pytest.mark.parametrize("value", V_PROBES)
def test_step_refuses_v_user(controller, robot, value):
    expect("v_user", lambda: controller.step(robot.home, value, 0.01))


@pytest.mark.parametrize("value", DT_PROBES)
def test_step_refuses_dt(controller, robot, value):
    expect("dt", lambda: controller.step(robot.home, [0.1, 0.0, 0.0], value))


@pytest.mark.parametrize(
    "v_user",
    [
        [1.7e308, 1.7e308, 0.0],
        [-1.7e308, 1e308, 1.7e308],
        [1.7e308, 1.0, 0.0],
        [5e-324, 0.0, 0.0],  # subnormal: far below max_speed, kept as given
    ],
)
def test_an_overflowing_command_is_clamped_in_its_direction(controller, robot, v_user):
    """Entries near the floats' largest: the norm overflows, the direction does
    not (it was once turned into a zero command)."""
    step = controller.step(robot.home, v_user, 0.01)
    command = step.result.v_user

    def direction(v):
        v = np.asarray(v) / np.max(np.abs(v))
        return v / np.linalg.norm(v)

    np.testing.assert_allclose(direction(command), direction(v_user), atol=1e-15)
    if "user speed" in step.limited:
        np.testing.assert_allclose(np.linalg.norm(command), controller.max_speed)
    else:
        np.testing.assert_array_equal(command, v_user)  # within max_speed: as given


@pytest.mark.parametrize(
    ("argument", "value"),
    [("steps", v) for v in [True, 1.5, "3", -1, None, [3]]]
    + [("q0", v) for v in ARRAY_PROBES]
    + [("v_user", v) for v in V_PROBES]
    + [("dt", v) for v in DT_PROBES],
)
def test_rollout_refuses(controller, robot, argument, value):
    kwargs = {"q0": robot.home, "v_user": [0.1, 0.0, 0.0], "dt": 0.01, "steps": 3}
    kwargs[argument] = value
    name = "q" if argument == "q0" else argument  # q0 is checked as q
    expect(name, lambda: controller.rollout(**kwargs))


# --- Scene, obstacles, zones ------------------------------------------------------

VECTOR_PROBES = [None, "abc", True, [True, 0, 1], [1j, 0, 0], [0, 0], [NAN, 0, 0]]
SCALAR_PROBES = [None, "0.1", True, NAN, INF, -0.1, 0.0, 1j, [0.1]]


@pytest.mark.parametrize("value", VECTOR_PROBES)
def test_sphere_refuses_center(value):
    expect("center", lambda: Sphere(value, 0.1))


@pytest.mark.parametrize("value", SCALAR_PROBES)
def test_sphere_refuses_radius(value):
    expect("radius", lambda: Sphere([1.0, 0.0, 0.0], value))


@pytest.mark.parametrize(
    ("argument", "value"),
    [("center", v) for v in VECTOR_PROBES]
    + [("size", v) for v in VECTOR_PROBES]
    + [("size", [0.1, -0.1, 0.1]), ("size", [0.1, INF, 0.1])]
    + [("rotation", v) for v in ["abc", True, np.eye(3) * 2, np.eye(2), 1j * np.eye(3)]]
    + [("name", v) for v in [42, True, "", ["box"]]],
)
@pytest.mark.parametrize("kind", [Box, BoxZone])
def test_boxes_refuse(kind, argument, value):
    kwargs = {"center": [1.0, 0.0, 0.0], "size": [0.1, 0.1, 0.1]}
    kwargs[argument] = value
    expect(argument, lambda: kind(**kwargs))


@pytest.mark.parametrize(
    ("argument", "value"),
    [("point", v) for v in VECTOR_PROBES]
    + [("normal", v) for v in [*VECTOR_PROBES, [0.0, 0.0, 0.0]]],
)
def test_halfspace_zone_refuses(argument, value):
    kwargs = {"point": [0.0, 0.0, 0.0], "normal": [0.0, 0.0, 1.0]}
    kwargs[argument] = value
    expect(argument, lambda: HalfSpaceZone(**kwargs))


@pytest.mark.parametrize(
    ("argument", "value"),
    [("items", v) for v in [42, Sphere([1, 0, 0], 0.1), [42], "abc", [None]]]
    + [("detection_distance", v) for v in SCALAR_PROBES]
    + [("gjk_tolerance", v) for v in SCALAR_PROBES]
    + [("epa_tolerance", v) for v in [*SCALAR_PROBES, 1.0]],
)
def test_scene_refuses(argument, value):
    kwargs = {argument: value}
    if argument == "items":
        expect("items", lambda: Scene(value))
    else:
        expect(argument, lambda: Scene(**kwargs))


def test_scene_refuses_two_items_of_one_name():
    items = [Sphere([1, 0, 0], 0.1, name="a"), Sphere([2, 0, 0], 0.1, name="a")]
    expect("name", lambda: Scene(items))


# --- slide and solve --------------------------------------------------------------

NORMALS = [[1.0, 0.0, 0.0]]


@pytest.mark.parametrize(
    ("argument", "value"),
    [("v_user", v) for v in V_PROBES]
    + [
        ("normals", v)
        for v in [None, "abc", True, [[True, 0, 0]], [[1j, 0, 0]], [[NAN, 0, 0]]]
    ]
    + [("normals", [1.0, 0.0, 0.0, 0.0]), ("normals", [[[1.0, 0.0, 0.0]]])]
    + [("offsets", v) for v in ["abc", [True], [1j], [NAN], [0.0, 0.0], [[0.0]]]]
    + [("method", v) for v in [None, 42, "magic", ["qp"]]]
    + [("solver", v) for v in [42, True, "magic"]],
)
def test_slide_refuses(argument, value):
    kwargs = {"v_user": [0.1, 0.0, 0.0], "normals": NORMALS, "offsets": [0.0]}
    if argument == "solver":
        kwargs["method"] = "qp"
    kwargs[argument] = value
    expect(argument, lambda: qpslide.slide(**kwargs))


@pytest.mark.parametrize(
    ("argument", "value"),
    [("problem", v) for v in [None, NORMALS, "abc"]]
    + [("v_user", v) for v in V_PROBES]
    + [("method", v) for v in [42, "magic"]]  # (None: the default, test_one_problem)
    + [("fallback", v) for v in ["yes", None, 1]]
    + [("on_infeasible", v) for v in [None, 42, "ignore"]],
)
def test_solve_refuses(argument, value):
    kwargs = {
        "problem": qpslide.HalfSpaces(NORMALS, [0.0]),
        "v_user": [0.1, 0.0, 0.0],
    }
    kwargs[argument] = value
    expect(argument, lambda: qpslide.solve(**kwargs))


def test_an_arm_with_one_moving_joint_loads_and_steps(files):
    """Pinocchio's Python layer returns a (6,) Jacobian when nv = 1: it once
    raised a raw IndexError in the self-pair sweep, then a TypeError in the
    kinematics."""
    urdf, share = files
    joints = ("shoulder_pan", "shoulder_lift", "elbow", "wrist_1", "wrist_2")
    locks = {f"{name}_joint": 0.1 for name in joints}
    arm = qpslide.load_robot(
        urdf, end_effector_frame="tool0", package_dirs=[share], locked_joints=locks
    )
    assert arm.nv == 1
    for task, v_user in (("position", [0.0, 0.0, 0.01]), ("pose", [0.0] * 5 + [0.5])):
        step = SlidingController(arm, Scene(), task=task).step(arm.home, v_user, 0.01)
        assert step.qdot.shape == (1,)
        assert abs(step.qdot[0]) <= arm.velocity_limits[0]
        np.testing.assert_allclose(step.velocity, step.jacobian @ step.qdot, atol=1e-12)


@pytest.mark.parametrize("labels", [[1], [None], [b"wall"], [("wall",)]])
def test_halfspaces_refuse_labels_that_are_not_strings(labels):
    """A label is a name: an int or bytes is refused, not turned into "1"."""
    expect("labels", lambda: qpslide.HalfSpaces(NORMALS, [0.0], labels=labels))
    floats = [[float(x) for x in row] for row in NORMALS]
    expect("labels", lambda: qpslide.HalfSpaces.of_floats(floats, [0.0], labels, 3))
