r"""The measured activation band of the singular-value limitation, per arm.

Where the rows start (:math:`\sigma_d`, the detection distance) and the
smallest value allowed (:math:`\sigma_s`, the safety distance) [m/rad], as
measured on each arm of :mod:`qpslide.robots` (the measurements beside
:data:`RECOMMENDED`), and the :class:`~qpslide.limitations.activation.Activation`
they make.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType

from qpslide.errors import InvalidInputError
from qpslide.limitations.activation import Activation
from qpslide.limitations.singular_value.task_jacobian import (
    DEFAULT_CHARACTERISTIC_LENGTH,
    _check_task,
)


@dataclass(frozen=True)
class Thresholds:
    r"""Measured activation values of the singular-value limitation of one arm.

    Attributes:
        safety_distance: :math:`\sigma_s` [m/rad], the smallest value allowed.
        detection_distance: :math:`\sigma_d` [m/rad], where the rows start.
        gain: Damper gain [m/(rad s)], the rate of :math:`\sigma` allowed at
            :math:`\sigma_d`.
        recovery_speed: [m/(rad s)], largest rate asked below :math:`\sigma_s`.
    """

    safety_distance: float
    detection_distance: float
    gain: float
    recovery_speed: float


# Position task. Measured from each robot's home, pushing the end-effector
# point out along the line from the shoulder (joint-2 origin) to the point, 1 mm
# steps of q̇ = J⁺ v, until sigma_min < 2 mm/rad (the arm stretched). sigma_min
# [m/rad] (cond J = sigma_max / sigma_min) after the hand has moved:
#   jaco6  0.224 at home; 0.10 (cond 11) at 162 mm, 0.03 (cond 41) at 204 mm,
#          0 at 208 mm
#   ur5    0.298 at home; 0.10 (cond 11) at 323 mm, 0.03 (cond 36) at 348 mm,
#          0 at 350 mm
#   panda  0.283 at home; 0.10 (cond 12) at 575 mm, 0.03 (cond 44) at 602 mm,
#          0 at 604 mm
#   jaco3  0.271 at home; 0.10 (cond 11) at 250 mm, 0.03 (cond 44) at 277 mm
#          (theta3 = pi - 0.13 rad)
# The same numbers fit all four: stop at 0.03 (cond 36-44; 2-4 mm before the
# full arms' stretch), start at 0.10 (cond ~11; 27-46 mm before). Gain 0.1 m/(rad s): a
# 0.2 m/s push is detected, slowed, and settles at sigma = 0.0300-0.0308 within
# 6 s on each arm (tests/test_singular_value.py drives it).
_POSITION = Thresholds(0.03, 0.10, 0.1, 0.02)
# Pose task, L = 0.1 m. sigma_min at home: jaco6 0.0295 (cond 33: its wrist
# is bent only 45° from straight), ur5 0.073, panda 0.072. Descending the
# gradient of sigma_min from home (0.005 rad steps) reaches the wrist
# singularity of jaco6 (joint 5 -> pi) and ur5 (wrist 2 -> -pi), and for the
# Panda a singular elbow/wrist posture (joint 4 -0.48, joint 6 1.86 rad):
#   sigma_min 0.02 at cond 48-50, 0.01 at cond 95-103, 0.005 at cond 187-209
#   (sweeping one joint from home: jaco6 0.01 with joint 5 0.26 rad from pi,
#   ur5 0.01 with wrist 2 0.17 rad from 0).
# Stop at 0.01 (cond ~100), start at 0.02 (cond ~50, below jaco6's home value).
# The wrist's singular values scale like L below 0.1 m: sigma_min / L at home
# for L = 0.001, 0.01, 0.1 m: jaco6 0.2995, 0.2994, 0.2945; ur5 0.7519,
# 0.7517, 0.7277; panda 0.7502, 0.7499, 0.7212 (UR10 0.79, xArm7 0.75 alike).
# Above it the end-effector point's own directions take over: sigma_min at
# home 0.14-0.32 m/rad for L = 1 and 0.16-0.33 for L = 10 on the same arms.
# So the thresholds are L / 0.1 times these below 0.1 m, these above
# (pose_threshold_scale); the recovery speed is not used (module docstring).
_POSE = Thresholds(0.01, 0.02, 0.02, 0.005)
RECOMMENDED: Mapping[str, Mapping[str, Thresholds]] = MappingProxyType(
    {
        name: MappingProxyType({"position": _POSITION, "pose": _POSE})
        for name in ("jaco6", "ur5", "panda")
    }
    | {"jaco3": MappingProxyType({"position": _POSITION})}
)
"""Measured thresholds by robot name (``robot.name``) and task (comments above).

The pose values are for ``characteristic_length = 0.1`` m
(:func:`pose_threshold_scale` for another).
"""


def pose_threshold_scale(characteristic_length: float) -> float:
    r"""The factor of the pose thresholds for :math:`L`: :math:`\min(L, 0.1) / 0.1`.

    Near a wrist singularity the pose task Jacobian's smallest singular value
    is :math:`L` times the angular one (measured, beside :data:`RECOMMENDED`),
    so thresholds measured at 0.1 m mean the same posture at any :math:`L
    \le 0.1` m once scaled; above 0.1 m the point's own directions take over
    and the 0.1 m values are kept (they then stop the arm nearer a wrist
    singularity, never farther).

    Raises:
        InvalidInputError: A length not finite and > 0.
    """
    _, length = _check_task("pose", characteristic_length)
    return min(length, DEFAULT_CHARACTERISTIC_LENGTH) / DEFAULT_CHARACTERISTIC_LENGTH


def recommended_activation(
    robot_name: str,
    task: str = "position",
    mode: str = "damper",
    characteristic_length: float = DEFAULT_CHARACTERISTIC_LENGTH,
) -> Activation:
    """The measured :data:`RECOMMENDED` thresholds of a robot as an Activation.

    Args:
        robot_name: ``"jaco6"``, ``"ur5"``, ``"panda"`` or ``"jaco3"``
            (``robot.name`` of :mod:`qpslide.robots`).
        task: ``"position"`` or ``"pose"``.
        mode: ``"damper"`` or ``"paper"`` (see
            :class:`~qpslide.limitations.activation.Activation`).
        characteristic_length: :math:`L` [m] of the pose metric; the pose
            thresholds (and gain) are scaled by :func:`pose_threshold_scale`.

    Raises:
        InvalidInputError: No measurement for that robot and task; a length
            not finite and > 0.
    """
    try:
        t = RECOMMENDED[robot_name][task]
    except (KeyError, TypeError):
        known = ", ".join(f"{n} ({'/'.join(m)})" for n, m in RECOMMENDED.items())
        raise InvalidInputError(
            "robot_name",
            f"no measured singular-value thresholds for {robot_name!r}, task "
            f"{task!r} (measured: {known}); measure sigma_min along a push to "
            "the singularity (singular_values()) and build an Activation",
        ) from None
    k = pose_threshold_scale(characteristic_length) if task == "pose" else 1.0
    return Activation(
        mode,
        k * t.detection_distance,
        k * t.safety_distance,
        k * t.gain,
        k * t.recovery_speed,
    )
