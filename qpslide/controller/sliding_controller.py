"""The controller: its construction and the one pipeline a tick runs.

:meth:`SlidingController.step` runs stages 0-5 for both kinds of tick (the
stages: :mod:`~qpslide.controller.tick_input`, :meth:`SlidingController.build`,
:mod:`~qpslide.controller.tick_solve`, :mod:`~qpslide.controller.output`,
:mod:`~qpslide.controller.safe_step`); see :mod:`qpslide.controller` for the
chain and its guarantees.
"""

from __future__ import annotations

import math
import threading
from collections.abc import Iterable, Sequence

import numpy as np
from numpy.typing import ArrayLike

from qpslide import checks, safe_answer
from qpslide.checks import positive as _positive
from qpslide.controller.exclusive import exclusive
from qpslide.controller.output import TickOutput
from qpslide.controller.safe_step import UNCERTIFIED, SafeStep
from qpslide.controller.step import ControllerStep
from qpslide.controller.tick_input import (
    SingularJacobianError,
    TickInputStages,
    fastest,
)
from qpslide.controller.tick_solve import TickSolve
from qpslide.errors import InvalidInputError
from qpslide.halfspaces import HalfSpaces
from qpslide.limitations import Limitation, Rows, TickInput
from qpslide.limitations.activation import MODES, Activation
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
from qpslide.scene import DETECTION_DISTANCE, Scene
from qpslide.sliding import check_options
from qpslide.task import CHARACTERISTIC_LENGTH, Task
from qpslide.tick_bounds import TickBounds
from qpslide.tick_error import tick_error_model

#: The lower-priority choices of joint velocities among those giving v_m.
SECONDARIES = ("least speed", "posture")
#: Largest posture gain [1/s].
MAX_POSTURE_GAIN = 100.0
#: The default task tolerance [m/s] (``task_tolerance``).
TASK_TOLERANCE = 5e-5


def _limitations(extra: object) -> list[Limitation]:
    """``extra`` as a list of limitations, each with a callable ``rows``."""
    if isinstance(extra, (str, bytes)) or not isinstance(extra, Iterable):
        raise InvalidInputError(
            "extra",
            f"expected a sequence of limitations (objects with rows(tick) -> Rows), "
            f"got {extra!r}; use () for none",
        )
    out = list(extra)
    for item in out:
        if not callable(getattr(item, "rows", None)):
            raise InvalidInputError(
                "extra",
                f"{item!r} is not a limitation: it needs a method rows(tick) -> "
                "qpslide.limitations.Rows",
            )
    return out


class SlidingController(TickInputStages, TickSolve, TickOutput, SafeStep):
    r"""Shared control of any arm: the user's velocity slides on every limitation.

    What is safe to share: the ``robot`` and the ``scene`` (only read; a robot
    runs each thread's kinematics in that thread's own ``pin.Data``) may serve
    any number of controllers, on one thread or many, and each controller
    gives exactly what it gives alone. A controller itself keeps state from
    tick to tick (the proximity step's
    :class:`~qpslide.proximity.ProximityState`): it is for one thread at a
    time, and :meth:`step` called while another thread is inside it raises
    :class:`~qpslide.errors.ConcurrentUseError` (never waits, never mixes the
    two ticks). Use one controller per arm and thread.

    Args:
        robot: The arm, any number of joints.
        scene: Obstacles and zones (may be empty: ``Scene()``).
        task: ``"position"`` (the user commands the end-effector point's
            velocity [m/s], shape (3,)) or ``"pose"`` (a twist, linear [m/s]
            then angular [rad/s], shape (6,)); see :mod:`qpslide.task`.
        characteristic_length: :math:`L` [m] > 0 of the pose metric
            :math:`\|v\|^2 + L^2 \|\omega\|^2`.
        secondary: How the joint velocities are chosen among those giving
            :math:`v_m` (a redundant arm, or a position task on 6 joints):
            ``"least speed"`` (default: the least :math:`\|\dot q\|`) or
            ``"posture"`` (closest to :math:`\dot q_p = k_p (\theta_{home} -
            \theta)`, ``robot.home``'s angles, continuous joints the short way
            round). :math:`\dot q_p` is scaled down to a quarter of each bound
            the tick obeys after the solve (joint speeds, rotation,
            displacement: :mod:`qpslide.tick_bounds`), so that the posture alone
            never slows the user's command.
        posture_gain: :math:`k_p` [1/s], 0 to 100.
        method: ``"enumeration"`` (the exact finite method: the 3-D
            enumeration, or in joint space :func:`~qpslide.joint_sliding.
            solve_joint`'s active set) or ``"qp"`` (the paper's literal rule,
            ``"paper"``, needs every offset to be 0, which the joints' speed
            limits never are: it is refused).
        solver: QP backend for ``method="qp"``.
        detection_distance: :math:`d_i` [m] > 0 for obstacles, zones, self pairs
            and the shoulder cylinder.
        safety_distance: :math:`d_s` [m], ``0 <= d_s < d_i``.
        activation: ``"paper"`` (b = 0 once detected) or ``"damper"``.
        damper_gain: :math:`\xi` [m/s] > 0, approach speed allowed at :math:`d_i`
            (``"damper"``).
        recovery_speed: Largest speed [m/s] (>= 0) asked to leave a violated
            limitation (:math:`d < d_s`); the angular ones use
            ``joint_recovery_speed``.
        joint_margin: Detection band [rad] > 0 of joint limits and of the elbow
            singularity (rows start this far from the limit).
        joint_damper_gain: Angular :math:`\xi` [rad/s] > 0 (``"damper"``).
        joint_recovery_speed: [rad/s] >= 0.
        max_recovery_speed: Largest speed [m/s] > 0 of any point of the arm
            (of the end-effector for ``jaco3``) while leaving a violated
            limitation: where the arm barely moves the limitation's point, its
            recovery is slowed to this instead of an unbounded speed
            (``step.slowed`` names those limitations; :mod:`qpslide.recovery`).
        elbow_margin: Closest allowed :math:`|\theta_3 - \pi|` [rad] > 0;
            ``None`` disables the elbow limitation. Used for ``jaco3`` only
            (the robot whose singular set is known); for another robot, pass an
            :class:`~qpslide.limitations.singularity.ElbowSingularity` in
            ``extra``.
        shoulder_radius: Radius :math:`r_s` [m] >= 0 of the cylinder around joint
            1's axis the end-effector point must stay out of (at
            ``shoulder_radius + safety_distance``); ``None`` disables it.
            ``jaco3`` only, like ``elbow_margin`` (else use a
            :class:`~qpslide.limitations.singularity.ShoulderSingularity` in
            ``extra``).
        singular_value: The singularity limitation of any arm solved in joint
            space (:class:`~qpslide.limitations.singular_value.
            SingularValueLimitation`: the task Jacobian's smallest singular
            value stays above a threshold [m/rad], so the arm slows and slides
            before it loses a direction): ``"recommended"`` (the thresholds
            measured on qpslide's arms, ``RECOMMENDED``; the position-task
            values for an arm without a measurement: stop at 0.03 m/rad,
            detect at 0.10), an ``Activation`` of its own, or ``None`` (off).
            Not used by ``jaco3``'s end-effector ticks, which keep the elbow
            and shoulder rows.
        self_pairs: Capsule pairs checked for self-collision; ``None``:
            ``robot.self_collision_pairs`` (for ``jaco3``
            ``JACO3_SELF_COLLISION_PAIRS``; for a loaded URDF, from a sweep of
            its capsules, :mod:`qpslide.self_collision`, each with its
            ``robot.self_pair_allowances`` entry if any).
        ignore: ``(link, other)`` proximity pairs to skip (``other`` may be
            ``"*"``), see :class:`~qpslide.limitations.contact.ContactLimitation`.
        extra: More limitations (anything with ``rows(tick) -> Rows``).
        max_speed: Largest user speed [m/s] > 0 acted on: a longer ``v_user``
            is scaled down to it before the solve (``step.limited`` says
            ``"user speed"``). Default 0.25 m/s, the reduced speed of ISO
            10218-1 for collaborative operation.
        velocity_limit_scale: Fraction in (0, 1] of the robot's joint speed
            limits (``robot.velocity_limits``, from the URDF) the controller
            may command.
        max_tick_error: :math:`E` [m] > 0, the documented gap: a clearance
            kept by the damper never goes below its safety distance minus
            :math:`E`. The first-order rows are exact along the tangent of each
            point's path; the tick's second-order error (of the capsules with a
            record, :mod:`qpslide.tick_error`) is kept within what each
            record's clearance can spare above :math:`d_s - E`, and a
            violation shallower than :math:`E/2` is not pushed out.
        task_tolerance: :math:`\delta` [m/s] >= 0 of the joint-space solve
            (:mod:`qpslide.joint_sliding.task_tolerance`): where the exact
            answer is a sliver (its last :math:`\delta` of task velocity costs
            joint speed out of proportion), the executed task velocity may
            differ from :math:`v_m` by :math:`\delta` in each weighted
            component (``step.result.exact_velocity``); elsewhere the answer
            is exact. The default keeps the sliding error within 0.1 mm/s; 0:
            exact always.
        strict: ``False`` (default): on valid input :meth:`step` never raises;
            a tick no route certifies returns the safe answer (``step.status``
            ``"recovering"`` or ``"stopped"``, ``step.reason`` says why).
            ``True``: it raises instead (``SolverFailedError``,
            ``SingularJacobianError`` in the 3-D case), for callers who handle
            failures themselves.

    After the solve a tick is scaled by one factor :math:`\alpha \le 1` into
    the bounds of :mod:`qpslide.tick_bounds` (``controller.bounds``): the
    end-effector speed, each joint's speed limit and travel, the recovery speed,
    a displacement of at most :math:`d_i - d_s` for every capsule point (so
    that no limitation is met that proximity had not looked at), and the
    second-order error bound above. A free command within ``max_speed`` at
    100 Hz meets all of them; a long tick is slowed (``step.scale``,
    ``step.limited``).

    Thread safety: a controller keeps per-tick state; use one per thread.

    Raises:
        InvalidInputError: A parameter is out of range; ``extra`` not a
            sequence of limitations.
        UnknownMethodError, UnknownSolverError, SolverNotInstalledError: An
            unknown ``method`` or ``solver``, or one not installed.
    """

    def __init__(
        self,
        robot: Robot,
        scene: Scene,
        *,
        task: str = "position",
        characteristic_length: float = CHARACTERISTIC_LENGTH,
        secondary: str = "least speed",
        posture_gain: float = 1.0,
        method: str = "enumeration",
        solver: str | None = None,
        detection_distance: float = DETECTION_DISTANCE,
        safety_distance: float = 0.01,
        activation: str = "paper",
        damper_gain: float = 0.1,
        recovery_speed: float = 0.02,
        joint_margin: float = 0.1,
        joint_damper_gain: float = 0.5,
        joint_recovery_speed: float = 0.2,
        max_recovery_speed: float = 0.25,
        elbow_margin: float | None = 0.15,
        shoulder_radius: float | None = 0.1,
        singular_value: Activation | str | None = "recommended",
        self_pairs: Sequence[tuple[str, str]] | None = None,
        ignore: Iterable[tuple[str, str]] = (),
        extra: Sequence[Limitation] = (),
        max_speed: float = 0.25,
        velocity_limit_scale: float = 1.0,
        max_tick_error: float = 5e-4,
        task_tolerance: float = TASK_TOLERANCE,
        strict: bool = False,
    ) -> None:
        if not isinstance(robot, Robot):
            raise InvalidInputError("robot", "expected a qpslide Robot")
        self.task = Task(task, characteristic_length)
        #: Whether ticks are solved over q̇ (any arm but a 3-joint position task).
        self.joint_space = not (robot.nv == 3 and self.task.size == 3)
        if secondary not in SECONDARIES:
            raise InvalidInputError(
                "secondary", f"unknown {secondary!r}; choose one of {SECONDARIES}"
            )
        self.secondary = secondary
        self.posture_gain = _positive("posture_gain", posture_gain, "1/s", zero_ok=True)
        if self.posture_gain > MAX_POSTURE_GAIN:
            raise InvalidInputError(
                "posture_gain",
                f"expected at most {MAX_POSTURE_GAIN:g} [1/s] (a posture error of "
                f"1 rad asks {MAX_POSTURE_GAIN:g} rad/s), got {self.posture_gain:g}",
            )
        if not isinstance(scene, Scene):
            raise InvalidInputError("scene", "expected a qpslide Scene (or Scene())")
        if activation not in MODES:
            raise InvalidInputError(
                "activation", f"unknown activation {activation!r}; choose {MODES}"
            )
        check_options(method, solver, "least_violation")  # raises now if bad
        if method == "enumeration" and not (robot.nv == 3 and self.task.size == 3):
            get_backend("daqp")  # the joint fallback's: imported now, not in a tick
        if method == "paper":
            raise InvalidInputError(
                "method",
                "the paper's literal rule is defined for b = 0 only, and every tick "
                "has rows with b < 0 (the joints' speed limits, the damper): "
                "compare it on a step's rows instead, qpslide.solve(step.problem, "
                "v_user, method='paper')",
            )
        extra = _limitations(extra)
        is_jaco = robot.name == "jaco3"
        self.robot, self._scene = robot, scene
        self.method, self.solver = method, solver
        # the documented gap E: a band of E/2 below d_s is not pushed out, and
        # each tick's second-order error keeps the clearance above d_s - E
        # (qpslide.tick_error)
        tick_error = _positive("max_tick_error", max_tick_error, "m")
        metric = Activation(
            activation,
            detection_distance,
            safety_distance,
            damper_gain,
            recovery_speed,
            0.5 * tick_error,
        )
        margin = _positive("joint_margin", joint_margin, "rad")
        joint_damper_gain = _positive("joint_damper_gain", joint_damper_gain, "rad/s")
        joint_recovery_speed = _positive(
            "joint_recovery_speed", joint_recovery_speed, "rad/s", zero_ok=True
        )
        # a joint past its limit by no more than check_configuration accepts
        # is not pushed back (b = 0: never deeper): rounding is no violation
        limits = Activation(
            activation,
            margin,
            0.0,
            joint_damper_gain,
            joint_recovery_speed,
            tolerance=JOINT_LIMIT_TOLERANCE,
        )
        self.activation = metric
        self.self_pairs = (
            tuple(robot.self_collision_pairs)
            if self_pairs is None
            else checks.pairs("self_pairs", self_pairs)
        )
        names = {c.name for c in robot.capsules}
        for pair in self.self_pairs:
            if len(pair) != 2 or not set(pair) <= names:
                raise InvalidInputError(
                    "self_pairs", f"{pair!r} is not a pair of capsule names {names}"
                )
        self._contact = ContactLimitation(robot, metric, ignore)
        self.max_speed = _positive("max_speed", max_speed, "m/s")
        self.max_recovery_speed = _positive(
            "max_recovery_speed", max_recovery_speed, "m/s"
        )
        errors = tick_error_model(robot, self.self_pairs, tick_error, metric)
        self._speeds = JointVelocityLimits(
            robot,
            velocity_limit_scale,
            max(self.max_speed, self.max_recovery_speed),
            errors,
        )
        self.limitations: list[Limitation] = [
            self._contact,
            JointLimits(robot, limits),
            self._speeds,
        ]
        # checked on every robot (used by jaco3 only): a bad value is an error
        if elbow_margin is not None:
            elbow_margin = _positive("elbow_margin", elbow_margin, "rad")
        if shoulder_radius is not None:
            shoulder_radius = _positive(
                "shoulder_radius", shoulder_radius, "m", zero_ok=True
            )
        if is_jaco and elbow_margin is not None:
            em = elbow_margin
            elbow = Activation(
                activation, em + margin, em, joint_damper_gain, joint_recovery_speed
            )
            self.limitations.append(
                ElbowSingularity(elbow, 2, JACO3_ELBOW_SINGULAR_ANGLES)
            )
        if is_jaco and shoulder_radius is not None:
            shoulder = Activation(
                activation,
                detection_distance,
                safety_distance,
                damper_gain,
                recovery_speed,
            )
            self.limitations.append(
                ShoulderSingularity(
                    shoulder,
                    shoulder_radius,
                    JACO3_SHOULDER_AXIS_POINT,
                    JACO3_SHOULDER_AXIS_DIRECTION,
                )
            )
        if singular_value is not None:
            singular = self._singular_activation(singular_value, activation)
            if self.joint_space:
                self.limitations.append(
                    SingularValueLimitation(
                        singular,
                        task=self.task.kind,
                        characteristic_length=self.task.length,
                    )
                )
        self.limitations.extend(extra)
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
        #: Whether a tick no route certifies raises instead of answering safely.
        self.strict = checks.flag("strict", strict)
        self.task_tolerance = _positive("task_tolerance", task_tolerance, "m/s", True)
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

    def _singular_activation(self, given: object, mode: str) -> Activation:
        """The singular-value limitation's thresholds (``singular_value``)."""
        if isinstance(given, Activation):
            return given
        if given != "recommended":
            raise InvalidInputError(
                "singular_value",
                f"expected 'recommended', an Activation or None, got {given!r}",
            )
        name = self.robot.name if self.robot.name in RECOMMENDED else "jaco6"
        if self.task.kind not in RECOMMENDED[name]:
            name = "jaco6"
        return recommended_activation(name, self.task.kind, mode, self.task.length)

    @property
    def scene(self) -> Scene:
        """The latest scene: the next tick sees it whole.

        A scene is immutable, so handing over a new one is one assignment: a
        sensing thread may set ``controller.scene = new_scene`` while another
        thread ticks (or the control thread passes it to :meth:`step` as
        ``scene=``). A tick reads this once, at its start, and sees that scene
        alone; obstacles keep their culling bounds by name
        (:meth:`~qpslide.proximity.ProximityState.follow`).

        Raises:
            InvalidInputError: Setting something that is not a
                :class:`~qpslide.scene.Scene`.
        """
        return self._scene

    @scene.setter
    def scene(self, scene: Scene) -> None:
        if not isinstance(scene, Scene):
            raise InvalidInputError(
                "scene",
                f"expected a qpslide Scene, got {type(scene).__name__}; build one "
                "with qpslide.Scene([...]) (Scene() when empty)",
            )
        self._scene = scene

    @property
    def contact(self) -> ContactLimitation:
        """The obstacle, zone and self-collision limitation (and its ``ignore``)."""
        return self._contact

    def build(self, tick: TickInput) -> tuple[Rows, HalfSpaces]:
        """Every limitation's rows, stacked, and the validated problem (stage 3).

        The problem is built separately from solving it, so that a caller (a
        baseline, a notebook) can process the same rows another way. No
        recovery asks more than ``max_recovery_speed`` of the end-effector
        (:meth:`Rows.capped <qpslide.limitations.Rows.capped>`).
        """
        rows = Rows.concatenate([lim.rows(tick) for lim in self.limitations])
        rows = self._recovery.rows(rows, tick)  # bounded, or held (qpslide.recovery)
        return rows, rows.halfspaces(self.robot.nv if tick.joint_space else 3)

    @exclusive
    def step(
        self,
        q: np.ndarray,
        v_user: ArrayLike,
        dt: float,
        scene: Scene | None = None,
    ) -> ControllerStep:
        """One control tick.

        On valid input (``q`` within the limits, ``v_user`` k finite numbers,
        ``0 < dt <= 1``) a tick never raises unless the controller is
        ``strict``: when no route certifies an answer (a solver failure, a
        least-violation answer that would take a violated limitation deeper),
        the tick returns the safe answer of :mod:`qpslide.safe_answer`: a
        bounded recovery checked on every row (``step.status ==
        "recovering"``) or the zero joint velocity (``"stopped"``), with
        ``step.reason`` quoting the solver. In the 3-D case a singular
        :math:`J` (nothing to invert) solves that tick in joint space instead
        (``step.joint_space`` is then True).

        Args:
            q: Configuration, shape (nq,) (``robot.configuration(angles)``).
            v_user: User's task velocity :math:`v_u`, base frame: the
                end-effector point's, shape (3,) [m/s] (``task="position"``),
                or a twist, shape (6,) [m/s, rad/s] (``"pose"``).
            dt: Tick duration [s] > 0 (bounds the damper's approach per tick).
            scene: The latest scene (immutable), which this tick and the next
                ones see (it becomes :attr:`scene`); ``None``: the last one.

        Returns:
            The :class:`ControllerStep`.

        Raises:
            ConfigurationError: ``q`` of the wrong size, NaN, outside the limits.
            InvalidInputError: ``v_user`` not k finite numbers; ``dt`` not finite
                and > 0; ``scene`` not a Scene.
            ConcurrentUseError: Another thread is inside ``step`` of this
                controller.
            SingularJacobianError: :math:`J` singular or ill-conditioned at ``q``
                (``strict`` only).
            SolverFailedError: No route certified an answer (``strict`` only).
        """
        q, v_u, dt = self._check(q, v_user, dt)
        self._take_scene(scene)
        command, clamped = self.task.clamp(v_u, self.max_speed)
        if self.strict:
            tick = self._input(q, dt)
            rows, problem = self.build(tick)
            out = self._certified(tick, rows, problem, problem, v_u, command, clamped)
        else:
            try:
                tick = self._input(q, dt)
            except SingularJacobianError:  # the same rows over q̇: nothing inverted
                tick = self._joint_input(q, dt)
            built = None
            try:
                built = rows, problem = self.build(tick)
                out = self._certified(
                    tick, rows, problem, problem, v_u, command, clamped
                )
            except UNCERTIFIED as err:
                why = f"{type(err).__name__}: {err}"
                out, rows = self._safe(tick, built, v_u, command, clamped, why)
        out = self._within_limits(tick, out)
        out = self._overrun(tick, rows, out)
        # what the executed velocity promised each violation (qpslide.recovery)
        executed = out.qdot if out.joint_space else out.velocity
        self._recovery.executed(rows, executed.tolist(), dt)
        return out

    def rollout(
        self, q0: np.ndarray, v_user: ArrayLike, dt: float, steps: int
    ) -> tuple[np.ndarray, list[ControllerStep]]:
        """Closed loop with a constant user velocity: ``q ← q ⊕ q̇ dt``.

        Args:
            q0: Start configuration, shape (nq,).
            v_user: Constant :math:`v_u`, shape (k,) (the task's: (3,) [m/s]
                or a twist (6,)).
            dt: Tick [s].
            steps: Number of ticks.

        Returns:
            ``(qs, ticks)``: configurations, shape (steps + 1, nq), and the
            ``steps`` :class:`ControllerStep` records.

        Raises:
            InvalidInputError: ``steps`` not a whole number >= 0; and as
                :meth:`step`.
        """
        if isinstance(steps, bool) or not isinstance(steps, (int, np.integer)):
            raise InvalidInputError("steps", f"expected a whole number, got {steps!r}")
        if steps < 0:
            raise InvalidInputError("steps", f"expected steps >= 0, got {steps}")
        q = self.robot.check_configuration(q0)
        self._check(q, v_user, dt)  # also when steps = 0
        qs, ticks = [q], []
        for _ in range(int(steps)):
            out = self.step(q, v_user, dt)
            q = self.robot.integrate(q, out.qdot, dt)
            qs.append(q)
            ticks.append(out)
        return np.array(qs), ticks
