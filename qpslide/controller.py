r"""The control tick: configuration and user velocity in, joint velocities out.

One :meth:`SlidingController.step` runs the data's way once::

    q ──kinematics──> KinematicState ──proximity──> Proximity records
      ──limitations──> rows a_i^T v >= b_i ──> HalfSpaces ──solve──> v_m
      ──J^{-1}──> joint velocities  q̇ = J^{-1} v_m

That is the paper's 3-D case, kept for a 3-joint arm driven by its point's
velocity (``jaco3``, ``task="position"``). Any other arm (6 or 7 joints) or a
``task="pose"`` works in joint space (:mod:`qpslide.task` for the tasks and
their metric :math:`W`)::

    q ──kinematics──> ... ──limitations──> rows g_i^T q̇ >= h_i ──> HalfSpaces
      ──solve_joint──> q̇:  v_m = J q̇ = argmin ||J q̇ - v_u||_W  s.t.  G q̇ >= h,

and among the joint velocities giving :math:`v_m` (many, for a redundant arm)
the one of a strictly lower priority (``secondary``): the closest to the
posture velocity :math:`\dot q_p = k_p (\theta_{home} - \theta)` or the
least joint speed (:math:`\dot q_p = 0`). :math:`v_m` is unique; the second
choice never bends it. When :math:`J` is square and invertible the two
formulations are the same problem (:math:`g_i = J^T a_i`): ``step.joint_rows``
and ``step.jacobian`` give the joint-space form of every tick.

* Velocities :math:`v` are end-effector (reference point) velocities [m/s] in the
  robot's base frame, z up (with angular velocities [rad/s] for the pose
  task); in the 3-D case :math:`J` is the 3×3 translational Jacobian [m/rad],
  the only matrix inverted.
* Limitations (see :mod:`qpslide.limitations`): obstacles, zones and
  self-collision pairs (eq. 8), joint limits (eq. 9), the elbow singularity
  (articular, joint 3 must not cross π) and the shoulder singularity (the point
  stays outside a cylinder around joint 1's axis), the last two built in for
  ``jaco3`` (whose singular set is known); other robots can pass their own in
  ``extra``.
* :math:`v_m` is the exact projection of the user's :math:`v_u` on the rows
  (``qpslide.solve``). Positive offsets (a violated limitation asking to be
  left) can contradict each other: the controller calls ``solve`` with
  ``on_infeasible="least_violation"``, i.e. it relaxes the offsets by the least
  amount that makes them consistent and projects on the relaxed rows
  (``step.result.relaxation`` tells by how much).

Guarantees (see :mod:`qpslide.limitations.activation`): with
``activation="damper"`` a clearance at or above its safety distance (obstacle,
zone, self pair: ``safety_distance`` [m]; joint limit: the limit; elbow:
``elbow_margin`` [rad]; shoulder: ``shoulder_radius + safety_distance``) stays
above it: exactly for the angular ones, and for the distances to within the
tick's second-order error, at most ``max_tick_error`` (0.5 mm by default). Every
point of a capsule is covered, not only the witness point: each capsule end
near a record's supporting plane has a row (:mod:`qpslide.limitations.contact`).
With ``activation="paper"`` a detected limitation is not approached any further
(b = 0): the robot stops approaching once within the detection distance.

Speeds. No commanded joint speed exceeds ``robot.velocity_limits`` (the URDF's,
times ``velocity_limit_scale``): the limits are rows, so the sliding velocity
is the exact projection respecting them, and the tick is scaled into them after
the solve whatever a relaxed recovery asked. The user's command is clamped to
``max_speed``; no tick moves a capsule point farther than ``detection_distance
- safety_distance`` (so nothing is met that proximity had not looked at), or a
joint farther than ``joint_margin``. Leaving a violated limitation never asks
more than ``max_recovery_speed`` of the end-effector (``step.slowed``);
``step.scale`` and ``step.limited`` say when and why a tick was slowed.
"""

from __future__ import annotations

import functools
import math
import threading
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from qpslide._frozen import positional_maker
from qpslide.errors import (
    ConcurrentUseError,
    ConfigurationError,
    InvalidInputError,
    SolverFailedError,
)
from qpslide.halfspaces import HalfSpaces, as_vector
from qpslide.joint_problem import JointProblem
from qpslide.joint_result import JointResult
from qpslide.joint_sliding import solve_joint
from qpslide.kinematics import KinematicState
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
from qpslide.proximity import (
    Proximity,
    ProximityState,
    segment_proximities,
    self_pair_indices,
)
from qpslide.result import SlidingResult
from qpslide.robot import Robot
from qpslide.robots import (
    JACO3_ELBOW_SINGULAR_ANGLES,
    JACO3_SHOULDER_AXIS_DIRECTION,
    JACO3_SHOULDER_AXIS_POINT,
)
from qpslide.scene import DETECTION_DISTANCE, Scene
from qpslide.sliding import check_options, solve
from qpslide.task import CHARACTERISTIC_LENGTH, Task
from qpslide.tick_bounds import TickBounds

#: Largest accepted Frobenius condition number ``||J||_F ||J^-1||_F`` of the
#: end-effector Jacobian (>= its 2-norm condition number).
MAX_CONDITION = 1e6
#: Longest accepted tick [s]: a controller ticking more slowly than 1 Hz is not
#: in control of anything.
MAX_DT = 1.0
#: The lower-priority choices of joint velocities among those giving v_m.
SECONDARIES = ("least speed", "posture")
#: Largest posture gain [1/s].
MAX_POSTURE_GAIN = 100.0
#: Share of each post-solve bound the posture velocity may take by itself.
POSTURE_SHARE = 0.25


class SingularJacobianError(ConfigurationError):
    """The end-effector Jacobian is singular or ill-conditioned at this ``q``.

    The singularity limitations keep a controlled arm away from this; it can
    still happen when the controller is started at (or moved by other means
    into) a singular configuration.

    Attributes:
        argument: ``"q"``.
        condition: The Frobenius condition number (``inf`` if det J = 0).
    """

    def __init__(self, condition: float) -> None:
        super().__init__(
            "q",
            f"the end-effector Jacobian is singular (Frobenius condition number "
            f"{condition:.3g} > {MAX_CONDITION:.0g}): move the arm away from the "
            "singularity (stretched elbow, point above the shoulder) in joint space "
            "before using the controller",
        )
        self.condition = condition


@dataclass(frozen=True, eq=False)
class ControllerStep:
    r"""What one tick decided.

    Attributes:
        qdot: Joint velocities :math:`\alpha \dot q^*`, shape (nv,) [rad/s],
            each within its speed limit (:math:`\dot q^* = J^{-1} v_m` in the
            3-D case).
        velocity: Commanded task velocity :math:`\alpha v_m = J\,` ``qdot``,
            shape (k,): (3,) [m/s] for ``task="position"``, (6,) [m/s, rad/s]
            for ``"pose"``, base frame (``scale`` is :math:`\alpha`).
        v_user: The user's velocity :math:`v_u` as given, shape (k,).
        active: Labels of the rows tight at :math:`v_m`.
        min_clearance: Smallest signed distance among the tick's proximity
            records [m], the ``ignore``-d pairs left out (``inf`` if none was
            within the detection distance).
        result: The :class:`~qpslide.result.SlidingResult` (in joint space a
            :class:`~qpslide.joint_result.JointResult`).
        problem: The rows, a :class:`~qpslide.halfspaces.HalfSpaces`.
        proximities: The proximity records of the tick.
        unavoidable: Labels of violated limitations no end-effector velocity can
            reduce (zero-normal rows with b > 0, dropped).
        det_jacobian: :math:`\det J` at ``q`` [m³] (the 3-D case; NaN in
            joint space, where nothing is inverted).
        slowed: Labels of violated limitations left more slowly than their
            recovery speed asks, which would have needed an end-effector speed
            above ``max_recovery_speed`` (:meth:`Rows.capped
            <qpslide.limitations.Rows.capped>`).
        scale: :math:`\alpha \in (0, 1]`, the factor the sliding velocity was
            scaled by so that the tick stays within the joints' speed limits,
            the displacement proximity looked at and the second-order error
            bound: ``velocity = scale * result.velocity``, ``qdot = scale *
            J^{-1} result.velocity`` (1 on an ordinary tick).
        limited: What slowed this tick, in order: ``"user speed"`` (``v_user``
            longer than ``max_speed``, clamped before the solve),
            ``"end-effector speed"`` (a recovery asking more than
            ``max(max_speed, max_recovery_speed)``), ``"joint k velocity
            limit"``, ``"tick displacement"``, ``"tick rotation"`` (see
            :class:`SlidingController`).
        jacobian: The task Jacobian :math:`J` at ``q``, shape (k, nv).
        joint_space: Whether the tick was solved in joint space (``problem``
            is then over :math:`\dot q`; else over the end-effector velocity).
        status: What the tick executed, one word: ``"ok"`` (the certified
            answer, as solved), ``"slowed"`` (the certified answer scaled by
            ``scale`` < 1 into a post-solve bound: ``limited`` says which),
            ``"recovering"`` (leaving a violated limitation, bounded by
            ``max_recovery_speed``), ``"held"`` (the zero joint velocity: no
            route certified an answer, or a recovery could not reduce the
            violation). ``reason`` says why when it is not ``"ok"``.
        reason: One sentence saying why ``status`` is not ``"ok"`` (empty
            when it is).
    """

    qdot: np.ndarray
    velocity: np.ndarray
    v_user: np.ndarray
    active: tuple[str, ...]
    min_clearance: float
    result: SlidingResult
    problem: HalfSpaces
    proximities: tuple[Proximity, ...] = ()
    unavoidable: tuple[str, ...] = ()
    det_jacobian: float = math.nan
    slowed: tuple[str, ...] = ()
    scale: float = 1.0
    limited: tuple[str, ...] = ()
    jacobian: np.ndarray | None = None
    joint_space: bool = False
    status: str = "ok"
    reason: str = ""

    @functools.cached_property
    def joint_rows(self) -> HalfSpaces:
        r"""The tick's rows over joint velocities, :math:`g_i^T \dot q \ge h_i`.

        Normals shape (m, nv), offsets (m,), labels: ``problem`` itself in
        joint space; in the 3-D case :math:`g_i = J^T a_i`, :math:`h_i = b_i`
        (:math:`a_i^T v = a_i^T J \dot q`). Built when read.
        """
        problem = self.problem
        if self.joint_space or self.jacobian is None:
            return problem
        normals = problem.normals @ self.jacobian
        return HalfSpaces(normals, problem.offsets, problem.labels, n=normals.shape[1])


#: The tick's records built without their ``__init__`` (:mod:`qpslide._frozen`).
_step_of = positional_maker(ControllerStep)


def _positive(name: str, value: object, unit: str, zero_ok: bool = False) -> float:
    """``value`` as a finite float > 0 (>= 0 with ``zero_ok``), else a qpslide error.

    Bools and strings are refused: ``float(True)`` is 1.0 and ``float("1")``
    is 1.0, and neither is a quantity.
    """
    if isinstance(value, (bool, str, bytes)):
        raise InvalidInputError(name, f"expected a number [{unit}], got {value!r}")
    try:
        x = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise InvalidInputError(name, f"expected a number [{unit}]") from None
    if not (math.isfinite(x) and (x > 0.0 or (zero_ok and x == 0.0))):
        bound = ">= 0" if zero_ok else "> 0"
        raise InvalidInputError(
            name, f"expected a finite number {bound} [{unit}], got {x}"
        )
    return x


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


def inverse3(
    J: Sequence[Sequence[float]],
) -> tuple[tuple[tuple[float, ...], ...], float, float]:
    """Inverse of a 3×3 matrix by its adjugate, its determinant and condition.

    On Python floats (the tick's lane): the numpy calls would cost more than
    the arithmetic.

    Args:
        J: 3 rows of 3 floats.

    Returns:
        ``(J^-1, det J, ||J||_F ||J^-1||_F)``, the inverse as 3 rows; the
        condition is ``inf`` and the inverse NaN when ``det J = 0``.
    """
    (a, b, c), (d, e, f), (g, h, i) = J
    c0, c1, c2 = e * i - f * h, f * g - d * i, d * h - e * g
    det = a * c0 + b * c1 + c * c2
    if det == 0.0:
        return ((math.nan,) * 3,) * 3, 0.0, math.inf
    k = 1.0 / det
    inv = (
        (c0 * k, (c * h - b * i) * k, (b * f - c * e) * k),
        (c1 * k, (a * i - c * g) * k, (c * d - a * f) * k),
        (c2 * k, (b * g - a * h) * k, (a * e - b * d) * k),
    )
    fro2 = a * a + b * b + c * c + d * d + e * e + f * f + g * g + h * h + i * i
    (p, q, r), (s, t, u), (v, w, x) = inv
    inv2 = p * p + q * q + r * r + s * s + t * t + u * u + v * v + w * w + x * x
    return inv, det, math.sqrt(fro2 * inv2)


def _exclusive(
    method: Callable[..., ControllerStep],
) -> Callable[..., ControllerStep]:
    """``method`` run by one thread at a time; a second one raises, never waits.

    A controller keeps state between ticks (its :class:`ProximityState`): two
    threads stepping it at once would mix their ticks, and waiting would hide
    that the commands of two threads interleave on one arm.
    """

    @functools.wraps(method)
    def exclusive(
        self: SlidingController, *args: object, **kwargs: object
    ) -> ControllerStep:
        lock = self._lock
        if not lock.acquire(False):
            raise ConcurrentUseError(
                "SlidingController",
                "step() was called while another thread is inside step() of "
                "the same controller: use one controller per thread (they may "
                "share the Scene and the Robot)",
            )
        try:
            return method(self, *args, **kwargs)
        finally:
            lock.release()

    return exclusive


class SlidingController:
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
        max_recovery_speed: Largest end-effector speed [m/s] > 0 that leaving
            a violated limitation may ask: where the end-effector barely moves
            the limitation's point, its recovery is slowed to this instead of
            an unbounded speed (``step.slowed`` names those limitations).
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
            ``JACO3_SELF_COLLISION_PAIRS``; for a loaded URDF, from its SRDF or
            adjacency and a sweep, :mod:`qpslide.self_collision`).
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
        max_tick_error: :math:`E` [m] > 0, the largest second-order error a
            tick may make: the first-order rows are exact along the tangent of
            each point's path, and a point moving with constant joint rates
            leaves it by at most :math:`\tfrac12 \Omega^2 R\, dt^2`
            (:math:`\Omega = \sum_k |\dot q_k|`, :math:`R = \max_k R_k`).
            A tick is scaled so that this stays below :math:`E`.

    After the solve every tick is scaled by one factor :math:`\alpha \le 1`
    into four bounds (:mod:`qpslide.tick_bounds`, ``controller.bounds``): the
    end-effector speed, each joint's speed limit, a displacement of at most
    :math:`d_i - d_s` for every capsule point (so that no limitation is met
    that proximity had not looked at), and the second-order error bound above.
    On an ordinary 100 Hz tick none of them binds; a big tick is slowed
    (``step.scale``, ``step.limited``).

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
        self.posture_gain = _positive(
            "posture_gain", posture_gain, "1/s", zero_ok=True
        )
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
        self.robot, self.scene = robot, scene
        self.method, self.solver = method, solver
        metric = Activation(
            activation,
            detection_distance,
            safety_distance,
            damper_gain,
            recovery_speed,
        )
        margin = _positive("joint_margin", joint_margin, "rad")
        limits = Activation(
            activation, margin, 0.0, joint_damper_gain, joint_recovery_speed
        )
        self.activation = metric
        self.self_pairs = tuple(
            robot.self_collision_pairs if self_pairs is None else self_pairs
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
        self._speeds = JointVelocityLimits(
            robot, velocity_limit_scale, max(self.max_speed, self.max_recovery_speed)
        )
        self.limitations: list[Limitation] = [
            self._contact,
            JointLimits(robot, limits),
            self._speeds,
        ]
        if is_jaco and elbow_margin is not None:
            em = _positive("elbow_margin", elbow_margin, "rad")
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
            self._speeds.limits,
            robot.reach_radii.tolist(),
            max_speed=self.max_speed,
            max_recovery_speed=self.max_recovery_speed,
            max_displacement=metric.detection_distance - metric.safety_distance,
            joint_margin=margin,
            max_tick_error=_positive("max_tick_error", max_tick_error, "m"),
        )
        self._radii = [float(c.radius) for c in robot.capsules]  # layout order
        self._self_indices = self_pair_indices(
            [c.name for c in robot.capsules], self.self_pairs
        )
        self._identity = tuple(
            tuple(1.0 if j == k else 0.0 for j in range(robot.nv))
            for k in range(robot.nv)
        )
        #: sqrt(sum w_k^2): the largest |q̇| within the joints' speed limits.
        self._joint_speed = math.sqrt(sum(w * w for w in self._speeds.limits))
        self._home = robot.angle_values(robot.home)
        self._wraps = tuple(
            not (math.isfinite(lo) or math.isfinite(hi))
            for lo, hi in zip(robot.lower.tolist(), robot.upper.tolist(), strict=True)
        )
        # What proximity keeps between ticks (thread safety: _exclusive).
        self._proximity, self._lock = ProximityState(scene), threading.Lock()
        # The joint-space solve's daqp workspace and last face (also _exclusive).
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
        return recommended_activation(name, self.task.kind, mode)

    @property
    def contact(self) -> ContactLimitation:
        """The obstacle, zone and self-collision limitation (and its ``ignore``)."""
        return self._contact

    def tick_input(self, q: np.ndarray, dt: float) -> TickInput:
        """Kinematics, Jacobian inverse and proximity of ``q`` (steps 1-2).

        Args:
            q: A configuration already checked by ``robot.check_configuration``,
                shape (nq,).
            dt: Tick duration [s], > 0 (checked by the caller).

        Raises:
            SingularJacobianError: :math:`J` singular or ill-conditioned (the
                3-D case only: in joint space nothing is inverted).
        """
        if self.joint_space:
            state = self.robot.kinematics(q)
            return TickInput._of(
                state,
                self.robot.angle_values(q),
                self._identity,
                math.nan,
                self._proximities(state),
                dt,
                self.task.jacobian(state),
                True,
            )
        state, J_inv, det = self._kinematics(q)
        return self._tick(q, state, J_inv, det, self._proximities(state), dt)

    # The stages of a tick, one method each, so that a benchmark can time them
    # separately on the very code ``step`` runs.

    def _check(
        self, q: np.ndarray, v_user: ArrayLike, dt: float
    ) -> tuple[np.ndarray, np.ndarray, float]:
        """Validated ``(q, v_u, dt)`` (stage 0)."""
        step = _positive("dt", dt, "s")
        if step > MAX_DT:
            raise InvalidInputError(
                "dt",
                f"a tick of {step:g} s is longer than {MAX_DT:g} s: call step() at "
                "the control rate (e.g. dt = 0.01 s at 100 Hz)",
            )
        return (
            self.robot.check_configuration(q),
            as_vector(v_user, "v_user", self.task.size),
            step,
        )

    def _kinematics(
        self, q: np.ndarray
    ) -> tuple[KinematicState, tuple[tuple[float, ...], ...], float]:
        """``(state, J^-1 as 3 rows of floats, det J)`` of a checked ``q`` (stage 1).

        Raises:
            SingularJacobianError: :math:`J` singular or ill-conditioned.
        """
        state = self.robot.kinematics(q)
        J_inv, det, cond = inverse3(state.ee_jacobian_rows)
        if not cond <= MAX_CONDITION:
            raise SingularJacobianError(cond)
        return state, J_inv, det

    def _proximities(self, state: KinematicState) -> tuple[Proximity, ...]:
        """Proximity records of the state's capsules (stage 2)."""
        return segment_proximities(
            state.capsule_names,
            state.segments,
            self._radii,
            self.scene,
            self._d_i,
            self._self_indices,
            self._proximity,
        )

    def _tick(
        self,
        q: np.ndarray,
        state: KinematicState,
        J_inv: tuple[tuple[float, ...], ...],
        det: float,
        records: tuple[Proximity, ...],
        dt: float,
    ) -> TickInput:
        """The limitations' input of stages 1 and 2 (end of stage 2)."""
        return TickInput._of(state, self.robot.angle_values(q), J_inv, det, records, dt)

    def build(self, tick: TickInput) -> tuple[Rows, HalfSpaces]:
        """Every limitation's rows, stacked, and the validated problem (stage 3).

        The problem is built separately from solving it, so that a caller (a
        baseline, a notebook) can process the same rows another way. No
        recovery asks more than ``max_recovery_speed`` of the end-effector
        (:meth:`Rows.capped <qpslide.limitations.Rows.capped>`).
        """
        rows = Rows.concatenate([lim.rows(tick) for lim in self.limitations])
        if tick.joint_space:  # a recovery asks at most the joints' whole speed
            rows = rows.capped(self._joint_speed)
            return rows, rows.halfspaces(self.robot.nv)
        rows = rows.capped(self.max_recovery_speed)
        return rows, rows.halfspaces()

    def _solve(self, problem: HalfSpaces, v_u: np.ndarray) -> SlidingResult:
        """The exact projection, least violation if infeasible (stage 4)."""
        return solve(
            problem,
            v_u,
            method=self.method,
            solver=self.solver,
            on_infeasible="least_violation",
        )

    def _solve_joint(
        self, tick: TickInput, problem: HalfSpaces, v_u: np.ndarray
    ) -> JointResult:
        """The lexicographic joint-space answer, least violation if infeasible."""
        if self.secondary == "posture" and self.posture_gain > 0.0:
            target = self._posture(tick.angle_values, tick.dt)
        else:
            target = None
        joint_problem = JointProblem(
            tick.jacobian,
            problem,
            v_u,
            weights=self.task.weights,
            qdot_target=target,
        )
        if self.method == "qp":
            return solve_joint(
                joint_problem,
                method="qp",
                solver=self.solver,
                on_infeasible="least_violation",
            )
        try:
            # daqp's face, warm-started from the last tick's, solved exactly
            # and certified; else the exact active set (step.result.fallback)
            return solve_joint(
                joint_problem,
                workspace=self._workspace,
                on_infeasible="least_violation",
            )
        except SolverFailedError:
            # The exact method refused its own answer (its certificate or its
            # step limit): a certified QP route answers instead, gated the same
            # way (step.result.method says "qp"), or raises in turn.
            return solve_joint(
                joint_problem,
                method="qp",
                solver="daqp",
                fallback=False,
                on_infeasible="least_violation",
            )

    def _posture(self, angles: tuple[float, ...], dt: float) -> np.ndarray:
        r""":math:`\dot q_p = k_p (\theta_{home} - \theta)` [rad/s], shape (nv,).

        Continuous joints (no limits) turn the short way round.
        """
        gain, out = self.posture_gain, []
        for theta, home, wraps in zip(angles, self._home, self._wraps, strict=True):
            error = home - theta
            if wraps:
                error = math.remainder(error, math.tau)
            out.append(gain * error)
        # a quarter of each post-solve bound at most (class docstring)
        load = self.bounds.load(out, dt)
        if load > POSTURE_SHARE:
            return np.array(out) * (POSTURE_SHARE / load)
        return np.array(out)

    def _clearance(self, records: Sequence[Proximity]) -> float:
        """Smallest distance of the records the contact limitation does not skip."""
        if self._contact.ignore:
            skipped = self._contact.skips
            records = [p for p in records if not skipped(p.link, p.other, p.kind)]
        return float(min([p.distance for p in records], default=math.inf))

    def _output(
        self,
        tick: TickInput,
        rows: Rows,
        problem: HalfSpaces,
        result: SlidingResult | JointResult,
        v_u: np.ndarray,
        clamped: bool = False,
    ) -> ControllerStep:
        """The step record: joint velocities and what decided them (stage 5).

        In joint space the answer is ``result.qdot``; in the 3-D case
        :math:`J^{-1} v_m`. Either way the tick is then scaled into the
        post-solve bounds (:mod:`qpslide.tick_bounds`).
        """
        velocity = result.velocity
        if tick.joint_space:
            rates, speed = result.qdot.tolist(), self.task.norm(velocity)
        else:
            vx, vy, vz = velocity.tolist()
            rates = [
                a * vx + b * vy + c * vz for a, b, c in tick.jacobian_inverse_rows
            ]
            speed = math.sqrt(vx * vx + vy * vy + vz * vz)
        rates, alpha, limited = self.bounds.scaled(rates, speed, tick.dt, clamped)
        status, reason = "ok", ""
        if alpha != 1.0:
            velocity = velocity * alpha
            status = "slowed"
            reason = f"scaled by {alpha:.3g} after the solve: {', '.join(limited)}"
        return _step_of(
            np.array(rates),
            velocity,
            v_u,
            result.active_labels,
            self._clearance(tick.proximities),
            result,
            problem,
            tick.proximities,
            rows.unavoidable,
            tick.det_jacobian,
            rows.slowed,
            alpha,
            limited,
            tick.jacobian,
            tick.joint_space,
            status,
            reason,
        )

    @_exclusive
    def step(self, q: np.ndarray, v_user: ArrayLike, dt: float) -> ControllerStep:
        """One control tick.

        Args:
            q: Configuration, shape (nq,) (``robot.configuration(angles)``).
            v_user: User's task velocity :math:`v_u`, base frame: the
                end-effector point's, shape (3,) [m/s] (``task="position"``),
                or a twist, shape (6,) [m/s, rad/s] (``"pose"``).
            dt: Tick duration [s] > 0 (bounds the damper's approach per tick).

        Returns:
            The :class:`ControllerStep`.

        Raises:
            ConfigurationError: ``q`` of the wrong size, NaN, outside the limits.
            SingularJacobianError: :math:`J` singular or ill-conditioned at ``q``.
            InvalidInputError: ``v_user`` not k finite numbers; ``dt`` not finite
                and > 0.
            SolverFailedError: The QP backend failed and no fallback applied.
            ConcurrentUseError: Another thread is inside ``step`` of this
                controller.
        """
        q, v_u, dt = self._check(q, v_user, dt)
        command, clamped = self.task.clamp(v_u, self.max_speed)
        tick = self.tick_input(q, dt)
        rows, problem = self.build(tick)
        if tick.joint_space:
            result = self._solve_joint(tick, problem, command)
        else:
            result = self._solve(problem, command)
        return self._output(tick, rows, problem, result, v_u, clamped)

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


__all__ = [
    "MAX_CONDITION",
    "ControllerStep",
    "SingularJacobianError",
    "SlidingController",
    "inverse3",
]
