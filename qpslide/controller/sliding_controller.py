"""The controller: what it takes and the one pipeline a tick runs.

Its settings are :mod:`~qpslide.controller.settings`' objects, turned into the
parts every tick uses by :mod:`~qpslide.controller.assembly`.
:meth:`SlidingController.step` runs stages 0-5 for both kinds of tick (the
stages: :mod:`~qpslide.controller.tick_input`, :meth:`SlidingController.build`,
:mod:`~qpslide.controller.tick_solve`, :mod:`~qpslide.controller.output`,
:mod:`~qpslide.controller.safe_step`); see :mod:`qpslide.controller` for the
chain and its guarantees.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from qpslide.controller.assembly import Assembly
from qpslide.controller.exclusive import exclusive
from qpslide.controller.output import TickOutput
from qpslide.controller.safe_step import UNCERTIFIED, SafeStep
from qpslide.controller.settings import (
    DamperSettings,
    LimitationSettings,
    RecoverySettings,
    SolverSettings,
    SpeedSettings,
    TaskSettings,
    gather,
)
from qpslide.controller.step import ControllerStep
from qpslide.controller.tick_input import (
    SingularJacobianError,
    TickInputStages,
)
from qpslide.controller.tick_solve import TickSolve
from qpslide.errors import InvalidInputError
from qpslide.halfspaces import HalfSpaces
from qpslide.limitations import Rows, TickInput
from qpslide.limitations.contact import ContactLimitation
from qpslide.robot import Robot
from qpslide.scene import DETECTION_DISTANCE, Scene


class SlidingController(Assembly, TickInputStages, TickSolve, TickOutput, SafeStep):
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
        activation: ``"paper"`` (b = 0 once detected) or ``"damper"`` (the
            approach slowed from :math:`d_i` to :math:`d_s`,
            :class:`~qpslide.controller.settings.DamperSettings`).
        detection_distance: :math:`d_i` [m] > 0 for obstacles, zones, self pairs
            and the shoulder cylinder.
        safety_distance: :math:`d_s` [m], ``0 <= d_s < d_i``.
        task_settings: :class:`~qpslide.controller.settings.TaskSettings`: the
            pose metric's length, the secondary choice of joint velocities and
            the posture gain; ``None``: the defaults.
        solver_settings: :class:`~qpslide.controller.settings.SolverSettings`:
            the method, the QP backend, the task tolerance, ``strict``.
        damper_settings: :class:`~qpslide.controller.settings.DamperSettings`:
            the damper's approach speeds at :math:`d_i`.
        recovery_settings: :class:`~qpslide.controller.settings.
            RecoverySettings`: how fast a violated limitation is left.
        speed_settings: :class:`~qpslide.controller.settings.SpeedSettings`:
            the user's speed, the joints' speed limits, the tick's error gap.
        limitation_settings: :class:`~qpslide.controller.settings.
            LimitationSettings`: the joint limits' band, the singularities,
            self pairs, ``ignore``, ``extra`` limitations.
        **flat: The flat keywords of earlier versions (``damper_gain=0.2``),
            still accepted: each is the field of the same name of one settings
            object (:data:`~qpslide.controller.settings.FLAT`), and may not be
            given with the object that holds it.

    Every setting is readable afterwards: ``controller.settings``
    (:class:`~qpslide.controller.settings.ControllerSettings`, also by flat
    name: ``controller.settings.damper_gain``). For example::

        controller = SlidingController(
            robot, scene, activation="damper", safety_distance=0.02,
            speed_settings=SpeedSettings(max_speed=0.1),
        )

    After the solve a tick is scaled by one factor :math:`\alpha \le 1` into
    the bounds of :mod:`qpslide.tick_bounds` (``controller.bounds``): the
    end-effector speed, each joint's speed limit and travel, the recovery speed,
    a displacement of at most :math:`d_i - d_s` for every capsule point (so
    that no limitation is met that proximity had not looked at), and the
    second-order error bound (``SpeedSettings.max_tick_error``). A free command
    within ``max_speed`` at 100 Hz meets all of them; a long tick is slowed
    (``step.scale``, ``step.limited``).

    Thread safety: a controller keeps per-tick state; use one per thread.

    Raises:
        InvalidInputError: A setting out of range (named); an unknown keyword
            (named, with the closest valid ones); a flat keyword given with the
            settings object that holds it (both named).
        UnknownMethodError, UnknownSolverError, SolverNotInstalledError: An
            unknown ``method`` or ``solver``, or one not installed.
    """

    def __init__(
        self,
        robot: Robot,
        scene: Scene,
        *,
        task: str = "position",
        activation: str = "paper",
        detection_distance: float = DETECTION_DISTANCE,
        safety_distance: float = 0.01,
        task_settings: TaskSettings | None = None,
        solver_settings: SolverSettings | None = None,
        damper_settings: DamperSettings | None = None,
        recovery_settings: RecoverySettings | None = None,
        speed_settings: SpeedSettings | None = None,
        limitation_settings: LimitationSettings | None = None,
        **flat: Any,
    ) -> None:
        if not isinstance(robot, Robot):
            raise InvalidInputError("robot", "expected a qpslide Robot")
        if not isinstance(scene, Scene):
            raise InvalidInputError("scene", "expected a qpslide Scene (or Scene())")
        chosen = dict(
            task=task,
            activation=activation,
            detection_distance=detection_distance,
            safety_distance=safety_distance,
        )
        groups = dict(
            task_settings=task_settings,
            solver_settings=solver_settings,
            damper_settings=damper_settings,
            recovery_settings=recovery_settings,
            speed_settings=speed_settings,
            limitation_settings=limitation_settings,
        )
        #: Everything this controller was told, validated.
        self.settings = settings = gather(chosen, groups, flat)
        self._build(robot, scene, settings)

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
