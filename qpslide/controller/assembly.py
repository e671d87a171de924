"""What a controller builds once from its settings: limitations, bounds, state.

:class:`Assembly` turns a validated :class:`~qpslide.controller.settings.
ControllerSettings` into the parts every tick uses: the task and its metric,
the limitations in their order (contact, joint limits, joint speeds, the
singularities, ``extra``), the post-solve :class:`~qpslide.tick_bounds.
TickBounds`, the recoveries' bookkeeping, and the state proximity and the
joint-space solve keep between ticks.
"""

from __future__ import annotations

import math
import threading
from dataclasses import replace

from qpslide import safe_answer
from qpslide.controller.settings import ControllerSettings
from qpslide.controller.tick_input import fastest
from qpslide.errors import InvalidInputError
from qpslide.limitations import Limitation
from qpslide.limitations.activation import Activation
from qpslide.limitations.contact import ContactLimitation
from qpslide.limitations.joint_limits import JointLimits
from qpslide.limitations.joint_velocity_limits import JointVelocityLimits
from qpslide.limitations.singular_value import (
    RECOMMENDED,
    SingularValueLimitation,
    recommended_activation,
)
from qpslide.limitations.singularity import ElbowSingularity, ShoulderSingularity
from qpslide.methods.daqp_joint import JointWorkspace
from qpslide.methods.qp import get_backend
from qpslide.proximity import ProximityState, self_pair_indices
from qpslide.recovery import Recovery
from qpslide.robot import JOINT_LIMIT_TOLERANCE, Robot
from qpslide.robots import (
    JACO3_ELBOW_SINGULAR_ANGLES,
    JACO3_SHOULDER_AXIS_DIRECTION,
    JACO3_SHOULDER_AXIS_POINT,
)
from qpslide.scene import Scene
from qpslide.task import Task
from qpslide.tick_bounds import TickBounds
from qpslide.tick_error import tick_error_model


class Assembly:
    """The controller's construction from its settings (a mixin of it)."""

    def _build(self, robot: Robot, scene: Scene, settings: ControllerSettings) -> None:
        """The limitations, bounds and per-tick state from validated settings."""
        chosen, solving = settings.task_settings, settings.solver_settings
        damper, recovery = settings.damper_settings, settings.recovery_settings
        speeds, kept = settings.speed_settings, settings.limitation_settings
        self.task = Task(settings.task, chosen.characteristic_length)
        #: Whether ticks are solved over q̇ (any arm but a 3-joint position task).
        self.joint_space = not (robot.nv == 3 and self.task.size == 3)
        self.secondary, self.posture_gain = chosen.secondary, chosen.posture_gain
        self.method, self.solver = solving.method, solving.solver
        #: Whether a tick no route certifies raises instead of answering safely.
        self.strict = solving.strict
        self.task_tolerance = solving.task_tolerance
        if self.method == "enumeration" and self.joint_space:
            get_backend("daqp")  # the joint fallback's: imported now, not in a tick
        self.robot, self._scene = robot, scene
        mode = settings.activation
        # the documented gap E: a band of E/2 below d_s is not pushed out, and
        # each tick's second-order error keeps the clearance above d_s - E
        # (qpslide.tick_error)
        tick_error = speeds.max_tick_error
        metric = Activation(
            mode,
            settings.detection_distance,
            settings.safety_distance,
            damper.damper_gain,
            recovery.recovery_speed,
            0.5 * tick_error,
        )
        margin = kept.joint_margin
        # a joint past its limit by no more than check_configuration accepts
        # is not pushed back (b = 0: never deeper): rounding is no violation
        limits = Activation(
            mode,
            margin,
            0.0,
            damper.joint_damper_gain,
            recovery.joint_recovery_speed,
            tolerance=JOINT_LIMIT_TOLERANCE,
        )
        self.activation = metric
        self.self_pairs = (
            tuple(robot.self_collision_pairs)
            if kept.self_pairs is None
            else kept.self_pairs
        )
        names = {c.name for c in robot.capsules}
        for pair in self.self_pairs:
            if not set(pair) <= names:
                raise InvalidInputError(
                    "self_pairs", f"{pair!r} is not a pair of capsule names {names}"
                )
        self._contact = ContactLimitation(robot, metric, kept.ignore)
        self.max_speed = speeds.max_speed
        self.max_recovery_speed = recovery.max_recovery_speed
        errors = tick_error_model(robot, self.self_pairs, tick_error, metric)
        self._speeds = JointVelocityLimits(
            robot,
            speeds.velocity_limit_scale,
            max(self.max_speed, self.max_recovery_speed),
            errors,
        )
        self.limitations: list[Limitation] = [
            self._contact,
            JointLimits(robot, limits),
            self._speeds,
            *self._singularities(robot, settings, metric),
            *kept.extra,
        ]
        self._d_i = metric.detection_distance
        self.bounds = TickBounds(
            robot,
            self._speeds.limits,
            max_speed=self.max_speed,
            max_recovery_speed=self.max_recovery_speed,
            max_displacement=metric.detection_distance - metric.safety_distance,
            joint_margin=margin,
            max_tick_error=tick_error,
            self_pairs=self.self_pairs,
            error=errors,
        )
        self._radii = [float(c.radius) for c in robot.capsules]  # layout order
        self._self_indices = self_pair_indices(
            [c.name for c in robot.capsules], self.self_pairs
        )
        allow = robot.self_pair_allowances  # [m], see qpslide.self_collision
        self._self_allowances = tuple(
            allow.get((a, b), allow.get((b, a), 0.0)) for a, b in self.self_pairs
        )
        self._identity = tuple(
            tuple(1.0 if j == k else 0.0 for j in range(robot.nv))
            for k in range(robot.nv)
        )
        self._home = robot.angle_values(robot.home)
        self._wraps = tuple(
            not (math.isfinite(lo) or math.isfinite(hi))
            for lo, hi in zip(robot.lower.tolist(), robot.upper.tolist(), strict=True)
        )
        # What proximity and the recoveries keep between ticks (thread safety:
        # exclusive).
        self._proximity, self._lock = ProximityState(scene), threading.Lock()
        # how fast the scene's objects move (tick_input.fastest)
        self._world_speed = fastest(scene)
        #: sqrt(sum w_k^2) [rad/s]: the physical joint speed of the gate's
        #: tolerance (qpslide.safe_answer.breach).
        self._joint_speed = math.sqrt(sum(w * w for w in self._speeds.limits))
        self._limits = safe_answer.joint_bounds(
            robot.lower.tolist(), robot.upper.tolist()
        )
        self._recovery = Recovery(
            robot.reach_radii.tolist(),
            self.max_recovery_speed,
            metric.safety_distance,
            tick_error,
        )
        # The joint-space solve's daqp workspace and last face (also exclusive).
        self._workspace = JointWorkspace()

    def _singularities(
        self, robot: Robot, settings: ControllerSettings, metric: Activation
    ) -> list[Limitation]:
        """The singularity limitations (``LimitationSettings``).

        ``jaco3``'s elbow and shoulder, or in joint space the singular-value
        limitation.
        """
        kept, out = settings.limitation_settings, []
        damper, recovery = settings.damper_settings, settings.recovery_settings
        is_jaco, mode = robot.name == "jaco3", settings.activation
        if is_jaco and kept.elbow_margin is not None:
            em = kept.elbow_margin
            elbow = Activation(
                mode,
                em + kept.joint_margin,
                em,
                damper.joint_damper_gain,
                recovery.joint_recovery_speed,
            )
            out.append(ElbowSingularity(elbow, 2, JACO3_ELBOW_SINGULAR_ANGLES))
        if is_jaco and kept.shoulder_radius is not None:
            shoulder = replace(metric, tolerance=0.0)
            out.append(
                ShoulderSingularity(
                    shoulder,
                    kept.shoulder_radius,
                    JACO3_SHOULDER_AXIS_POINT,
                    JACO3_SHOULDER_AXIS_DIRECTION,
                )
            )
        if kept.singular_value is not None and self.joint_space:
            out.append(
                SingularValueLimitation(
                    self._singular_activation(kept.singular_value, mode),
                    task=self.task.kind,
                    characteristic_length=self.task.length,
                )
            )
        return out

    def _singular_activation(self, given: Activation | str, mode: str) -> Activation:
        """The singular-value limitation's thresholds (``singular_value``)."""
        if isinstance(given, Activation):
            return given
        name = self.robot.name if self.robot.name in RECOMMENDED else "jaco6"
        if self.task.kind not in RECOMMENDED[name]:
            name = "jaco6"
        return recommended_activation(name, self.task.kind, mode, self.task.length)
