"""A robot arm for qpslide: reduced Pinocchio model, end-effector point, capsules.

The package, one module a concept: :mod:`~qpslide.robot.arm` (:class:`Robot`),
:mod:`~qpslide.robot.joint_space` (configurations, angles, limits),
:mod:`~qpslide.robot.loading` (:func:`load_robot`: a URDF as a Robot) and
:mod:`~qpslide.robot.bare_links` (moving links without geometry refused).

Conventions:
    * World frame = the model's root (base) frame, z up. SI units: m, s, rad.
    * ``q`` is a Pinocchio configuration, shape (nq,). A continuous (unbounded)
      revolute joint takes two entries ``(cos θ, sin θ)`` and one velocity dof,
      so ``q = zeros(nq)`` is in general *not* a configuration.
    * "Angles" are one number per velocity dof, shape (nv,): the joint value for
      revolute/prismatic joints, ``atan2(sin θ, cos θ) ∈ (−π, π]`` for
      continuous ones (whose limits are ``±inf``).
    * Capsules are expressed in the frame of the joint that carries them.

``check_configuration`` accepts a joint ``JOINT_LIMIT_TOLERANCE`` beyond its limits
and ``|cos² + sin² − 1| <= NORM_TOLERANCE`` for continuous joints, so that a
configuration read back from a controller or clamped in floating point passes.
"""

from __future__ import annotations

from qpslide.robot.arm import EE_FRAME, Robot
from qpslide.robot.joint_space import JOINT_LIMIT_TOLERANCE, NORM_TOLERANCE
from qpslide.robot.loading import MAX_CAPSULE_MARGIN, load_robot

__all__ = [
    "EE_FRAME",
    "JOINT_LIMIT_TOLERANCE",
    "MAX_CAPSULE_MARGIN",
    "NORM_TOLERANCE",
    "Robot",
    "load_robot",
]
