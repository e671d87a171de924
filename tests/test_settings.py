"""The controller's settings: six validated objects, and the flat keywords of before.

* every settings object refuses a bad value with an InvalidInputError naming the
  field, and stores what it accepts as plain, immutable values;
* every flat keyword of the old signature maps to exactly one field of one
  object, and a controller built from the flat keywords is the one built from
  the objects: the same settings and, on jaco3 and the UR5, the same ticks;
* a flat keyword given with the object that holds it, an unknown keyword, or an
  object under the wrong keyword raises, naming them;
* ``help(SlidingController)`` shows the grouped signature.
"""

from __future__ import annotations

import dataclasses
import math
import pydoc

import numpy as np
import pytest

import qpslide
from qpslide import (
    ControllerSettings,
    DamperSettings,
    InvalidInputError,
    LimitationSettings,
    RecoverySettings,
    Scene,
    SlidingController,
    SolverSettings,
    SpeedSettings,
    TaskSettings,
)
from qpslide.controller.settings import CHOSEN, FLAT, GROUPS
from qpslide.limitations.activation import Activation
from qpslide.robots import jaco3, ur5

#: The keyword arguments of SlidingController before the settings were grouped.
OLD_KEYWORDS = (
    "task",
    "characteristic_length",
    "secondary",
    "posture_gain",
    "method",
    "solver",
    "detection_distance",
    "safety_distance",
    "activation",
    "damper_gain",
    "recovery_speed",
    "joint_margin",
    "joint_damper_gain",
    "joint_recovery_speed",
    "max_recovery_speed",
    "elbow_margin",
    "shoulder_radius",
    "singular_value",
    "self_pairs",
    "ignore",
    "extra",
    "max_speed",
    "velocity_limit_scale",
    "max_tick_error",
    "strict",
)

NAN, INF = math.nan, math.inf
BAD = [
    (TaskSettings, "characteristic_length", 0.0),
    (TaskSettings, "characteristic_length", "0.1"),
    (TaskSettings, "secondary", "fastest"),
    (TaskSettings, "posture_gain", -1.0),
    (TaskSettings, "posture_gain", 1e9),
    (TaskSettings, "posture_gain", True),
    (SolverSettings, "method", "paper"),
    (SolverSettings, "method", 42),
    (SolverSettings, "solver", "magic"),
    (SolverSettings, "task_tolerance", -1e-5),
    (SolverSettings, "task_tolerance", NAN),
    (SolverSettings, "task_tolerance", True),
    (SolverSettings, "strict", 1),
    (DamperSettings, "damper_gain", 0.0),
    (DamperSettings, "damper_gain", INF),
    (DamperSettings, "joint_damper_gain", -0.5),
    (RecoverySettings, "recovery_speed", -0.01),
    (RecoverySettings, "joint_recovery_speed", NAN),
    (RecoverySettings, "max_recovery_speed", 0.0),
    (SpeedSettings, "max_speed", 0.0),
    (SpeedSettings, "max_speed", [0.25]),
    (SpeedSettings, "velocity_limit_scale", 1.5),
    (SpeedSettings, "max_tick_error", -5e-4),
    (LimitationSettings, "joint_margin", 0.0),
    (LimitationSettings, "elbow_margin", -0.1),
    (LimitationSettings, "shoulder_radius", "0.1"),
    (LimitationSettings, "singular_value", "best"),
    (LimitationSettings, "singular_value", True),
    (LimitationSettings, "self_pairs", "ab"),
    (LimitationSettings, "self_pairs", [("a", "b", "c")]),
    (LimitationSettings, "ignore", {"base_link": "*"}),
    (LimitationSettings, "extra", [42]),
    (LimitationSettings, "extra", "limitation"),
]


@pytest.mark.parametrize(
    ("kind", "name", "value"), BAD, ids=lambda x: getattr(x, "__name__", repr(x))
)
def test_a_settings_object_refuses_a_bad_value_naming_the_field(kind, name, value):
    with pytest.raises(qpslide.QPSlideError) as info:
        kind(**{name: value})
    assert name in str(info.value)
    if isinstance(info.value, InvalidInputError):
        assert info.value.argument == name


@pytest.mark.parametrize(
    ("name", "value"),
    [
        ("task", "twist"),
        ("activation", "spring"),
        ("detection_distance", 0.0),
        ("safety_distance", 0.05),  # not below the detection distance
    ],
)
def test_the_chosen_settings_are_validated_too(name, value):
    with pytest.raises(InvalidInputError) as info:
        ControllerSettings(**{name: value})
    assert info.value.argument == name


def test_accepted_values_are_stored_plain_and_immutable():
    limits = LimitationSettings(
        joint_margin=np.float64(0.2), self_pairs=[["a", "b"]], ignore=[("a", "*")]
    )
    assert type(limits.joint_margin) is float
    assert limits.self_pairs == (("a", "b"),)
    assert limits.ignore == (("a", "*"),)
    assert limits.extra == ()
    assert SpeedSettings(max_speed=np.float32(0.5)).max_speed == 0.5
    with pytest.raises(dataclasses.FrozenInstanceError):
        limits.joint_margin = 0.3  # type: ignore[misc]
    with pytest.raises(dataclasses.FrozenInstanceError):
        ControllerSettings().task = "pose"  # type: ignore[misc]


def test_every_old_keyword_is_a_chosen_one_or_one_field_of_one_object():
    owners = {
        name: [kw for kw, kind in GROUPS.items() if name in _fields(kind)]
        for name in OLD_KEYWORDS
    }
    for name in OLD_KEYWORDS:
        if name in CHOSEN:
            assert owners[name] == [], name
        else:
            assert owners[name] == [FLAT[name]], name
    # and nothing new crept in besides the joint-space solve's task tolerance
    assert set(FLAT) | set(CHOSEN) == set(OLD_KEYWORDS) | {"task_tolerance"}


def _fields(kind):
    return {f.name for f in dataclasses.fields(kind)}


def test_defaults_are_those_of_the_old_signature():
    """The defaults documented before the grouping (the old signature's)."""
    s = ControllerSettings()
    old = dict(
        task="position",
        characteristic_length=0.1,
        secondary="least speed",
        posture_gain=1.0,
        method="enumeration",
        solver=None,
        detection_distance=0.05,
        safety_distance=0.01,
        activation="paper",
        damper_gain=0.1,
        recovery_speed=0.02,
        joint_margin=0.1,
        joint_damper_gain=0.5,
        joint_recovery_speed=0.2,
        max_recovery_speed=0.25,
        elbow_margin=0.15,
        shoulder_radius=0.1,
        singular_value="recommended",
        self_pairs=None,
        ignore=(),
        extra=(),
        max_speed=0.25,
        velocity_limit_scale=1.0,
        max_tick_error=5e-4,
        strict=False,
    )
    assert {name: getattr(s, name) for name in old} == old


# Non-default values in every object, as flat keywords and as the objects.
FLAT_JACO = dict(
    activation="damper",
    damper_gain=0.15,
    joint_damper_gain=0.4,
    recovery_speed=0.03,
    max_recovery_speed=0.2,
    max_speed=0.2,
    velocity_limit_scale=0.9,
    max_tick_error=4e-4,
    joint_margin=0.12,
    elbow_margin=0.2,
    shoulder_radius=0.08,
    ignore=[("j2s6s200_link_base", "*")],
    strict=False,
)
GROUPED_JACO = dict(
    activation="damper",
    damper_settings=DamperSettings(damper_gain=0.15, joint_damper_gain=0.4),
    recovery_settings=RecoverySettings(recovery_speed=0.03, max_recovery_speed=0.2),
    speed_settings=SpeedSettings(
        max_speed=0.2, velocity_limit_scale=0.9, max_tick_error=4e-4
    ),
    limitation_settings=LimitationSettings(
        joint_margin=0.12,
        elbow_margin=0.2,
        shoulder_radius=0.08,
        ignore=[("j2s6s200_link_base", "*")],
    ),
)
FLAT_UR5 = dict(
    task="pose",
    activation="damper",
    characteristic_length=0.2,
    secondary="posture",
    posture_gain=2.0,
    damper_gain=0.12,
    joint_recovery_speed=0.3,
    max_speed=0.2,
    joint_margin=0.15,
    singular_value=None,
)
GROUPED_UR5 = dict(
    task="pose",
    activation="damper",
    task_settings=TaskSettings(
        characteristic_length=0.2, secondary="posture", posture_gain=2.0
    ),
    damper_settings=DamperSettings(damper_gain=0.12),
    recovery_settings=RecoverySettings(joint_recovery_speed=0.3),
    speed_settings=SpeedSettings(max_speed=0.2),
    limitation_settings=LimitationSettings(joint_margin=0.15, singular_value=None),
)


def _jaco3_case():
    """The README's block and table; the hand meets the block after ~1.7 s."""
    robot = jaco3()
    scene = Scene(
        [
            qpslide.Box(center=(0.2, -0.6, 0.25), size=(0.2, 0.3, 0.4), name="block"),
            qpslide.HalfSpaceZone(point=(0, 0, 0.05), normal=(0, 0, 1), name="table"),
        ]
    )
    return robot, scene, [0.05, 0.0, -0.1]


def _ur5_case():
    robot = ur5()
    point = robot.kinematics(robot.home).ee_position
    ball = qpslide.Sphere(center=point - (0.0, 0.0, 0.15), radius=0.05, name="ball")
    return robot, Scene([ball]), [0.02, 0.01, -0.1, 0.0, 0.0, 0.2]


@pytest.mark.parametrize(
    ("case", "flat", "grouped"),
    [(_jaco3_case, FLAT_JACO, GROUPED_JACO), (_ur5_case, FLAT_UR5, GROUPED_UR5)],
    ids=["jaco3", "ur5"],
)
def test_flat_and_grouped_give_the_same_controller(case, flat, grouped):
    robot, scene, v_user = case()
    a = SlidingController(robot, scene, **flat)
    b = SlidingController(robot, scene, **grouped)
    assert a.settings == b.settings
    assert a.settings != SlidingController(robot, scene).settings  # not the defaults
    for name, value in flat.items():  # each flat keyword landed in its field
        stored = getattr(a.settings, name)
        assert stored == (value if name != "ignore" else tuple(map(tuple, value)))
    assert [type(x) for x in a.limitations] == [type(x) for x in b.limitations]
    q_a = q_b = robot.home
    active = set()
    for _ in range(250):  # 2.5 s at 100 Hz into the obstacle: contact, sliding
        step_a = a.step(q_a, v_user, 0.01)
        step_b = b.step(q_b, v_user, 0.01)
        np.testing.assert_array_equal(step_a.qdot, step_b.qdot)
        assert step_a.status == step_b.status and step_a.active == step_b.active
        active.update(step_a.active)
        q_a = robot.integrate(q_a, step_a.qdot, 0.01)
        q_b = robot.integrate(q_b, step_b.qdot, 0.01)
    assert active, "the ticks never met a limitation: the comparison proves little"


def test_the_old_attributes_still_read_the_settings():
    robot, scene, _ = _jaco3_case()
    c = SlidingController(robot, scene, **FLAT_JACO)
    assert c.max_speed == 0.2 and c.max_recovery_speed == 0.2
    assert c.activation.gain == 0.15 and c.activation.safety_distance == 0.01
    assert c.task.kind == "position" and not c.joint_space
    assert c.method == "enumeration" and c.solver is None and c.strict is False
    assert c.contact.ignore == frozenset({("j2s6s200_link_base", "*")})
    assert c.bounds.max_tick_error == 4e-4


def test_a_flat_keyword_with_the_object_that_holds_it_is_refused():
    robot, scene, _ = _jaco3_case()
    with pytest.raises(InvalidInputError) as info:
        SlidingController(
            robot, scene, max_speed=0.1, speed_settings=SpeedSettings(max_speed=0.2)
        )
    assert info.value.argument == "max_speed"
    assert "speed_settings" in str(info.value)
    # a flat keyword of another object is fine beside it
    c = SlidingController(
        robot, scene, damper_gain=0.2, speed_settings=SpeedSettings(max_speed=0.2)
    )
    assert (c.settings.damper_gain, c.max_speed) == (0.2, 0.2)


@pytest.mark.parametrize(
    ("name", "suggested"),
    [
        ("damper_gian", "damper_gain"),
        ("max_sped", "max_speed"),
        ("speed_setting", "speed_settings"),
        ("detection_distnce", "detection_distance"),
    ],
)
def test_an_unknown_keyword_is_refused_with_the_closest_names(name, suggested):
    robot, scene, _ = _jaco3_case()
    with pytest.raises(InvalidInputError) as info:
        SlidingController(robot, scene, **{name: 0.1})
    assert info.value.argument == name
    assert repr(suggested) in str(info.value)


def test_a_settings_object_under_the_wrong_keyword_is_refused():
    robot, scene, _ = _jaco3_case()
    with pytest.raises(InvalidInputError) as info:
        SlidingController(robot, scene, damper_settings=SpeedSettings())
    assert info.value.argument == "damper_settings"


def test_a_flat_name_reads_through_the_settings():
    s = ControllerSettings(damper_settings=DamperSettings(damper_gain=0.3))
    assert s.damper_gain == 0.3 and s.max_speed == 0.25
    with pytest.raises(AttributeError):
        s.no_such_setting  # noqa: B018


def test_an_activation_of_its_own_is_kept_for_the_singular_value():
    own = Activation("paper", 0.2, 0.05)
    c = SlidingController(ur5(), Scene(), singular_value=own)
    assert c.settings.limitation_settings.singular_value is own


def test_help_shows_the_grouped_signature():
    text = pydoc.render_doc(SlidingController, renderer=pydoc.plaintext)
    start = text.index("__init__(")
    signature = text[start : text.index(")", text.index("**flat", start)) + 1]
    for name in (*CHOSEN, *GROUPS, "**flat"):
        assert name in signature, name
    for name in FLAT:  # the flat names are not parameters of the signature
        assert f"{name}:" not in signature and f"{name}=" not in signature, name
    for kind in GROUPS.values():  # and each object is documented
        assert kind.__name__ in text
