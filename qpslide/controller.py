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
tick's second-order error, at most ``max_tick_error`` (0.5 mm by default): each
tick's error is kept within what the clearance can spare above the safety
distance minus that gap (:mod:`qpslide.tick_error`), and a band of half of it
below the safety distance is not pushed out (:mod:`qpslide.limitations.
activation`). Every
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
joint farther than ``joint_margin``; ``step.scale`` and ``step.limited`` say
when and why a tick was slowed (:mod:`qpslide.tick_bounds`: only a tick that
needs it, never a free command within ``max_speed`` at 100 Hz).

No motion without a command, except to leave a real violation: leaving it moves
no point of the arm faster than ``max_recovery_speed`` (``step.slowed`` names
the rows lowered for it), outward, and stops once out; a recovery that cannot
work is held at its depth and says so (``step.status``, :mod:`qpslide.recovery`).
A singular-value band never pushes the arm.

Failures. On valid input (``q`` within the limits, finite ``v_user``, ``0 <
dt <= 1``) ``step`` does not raise: a tick no route certifies, or whose
least-violation answer would take a violated limitation deeper, returns the
safe answer of :mod:`qpslide.safe_answer` (``step.status`` ``"recovering"``
or ``"stopped"``, ``step.reason``); ``strict=True`` raises instead. Last of all
the tick is scaled so that no joint leaves its limits (``"joint k limit"`` in
``step.limited``): the controller's output is always accepted by its next tick.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import threading
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from qpslide import checks, safe_answer
from qpslide._frozen import positional_maker
from qpslide.checks import positive as _positive
from qpslide.errors import (
    ConcurrentUseError,
    ConfigurationError,
    InvalidInputError,
    QPSlideError,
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
from qpslide.methods.qp import get_backend
from qpslide.proximity import (
    Proximity,
    ProximityState,
    segment_proximities,
    self_pair_indices,
)
from qpslide.recovery import Recovery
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
from qpslide.tick_error import tick_error_model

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
#: What a tick's stages 3-5 may raise on valid input when no route certifies an
#: answer (solver failures, rows a solver refuses, rounding at the floats' edge):
#: a controller that is not ``strict`` returns the safe answer instead. Other
#: exceptions (TypeError ...) are bugs and are not caught.
_UNCERTIFIED = (QPSlideError, ArithmeticError, np.linalg.LinAlgError)
#: Shares of their recovery speeds the safe answer asks of violated limitations
#: when the full ones contradict each other (:meth:`SlidingController._safe`).
RECOVERY_SHARES = (0.5, 0.1)


class SingularJacobianError(ConfigurationError):
    """The end-effector Jacobian is singular or ill-conditioned at this ``q``.

    The singularity limitations keep a controlled arm away from this; it can
    still happen when the controller is started at (or moved by other means
    into) a singular configuration. Such a ``q`` is valid input (it is within
    the joint limits): :meth:`SlidingController.step` then solves the tick in
    joint space, where nothing is inverted, and raises this only when the
    controller is ``strict`` (``tick_input`` always does).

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
            limit"``, ``"joint travel"``, ``"recovery speed"``, ``"tick
            displacement"``, ``"tick error"`` (:mod:`qpslide.tick_bounds`).
        jacobian: The task Jacobian :math:`J` at ``q``, shape (k, nv).
        joint_space: Whether the tick was solved in joint space (``problem``
            is then over :math:`\dot q`; else over the end-effector velocity).
        status: What the tick executed, one word: ``"ok"`` (the certified
            answer, as solved), ``"slowed"`` (the certified answer scaled by
            ``scale`` < 1 into a post-solve bound: ``limited`` says which),
            ``"recovering"`` (leaving a violated limitation, no point faster
            than ``max_recovery_speed``), ``"held"`` (a violation a recovery
            could not reduce is held at its depth, :mod:`qpslide.recovery`: with
            a zero command the zero joint velocity; a command still slides
            along it, never deeper), ``"stopped"`` (the zero joint velocity:
            no route certified an answer and no bounded recovery could be
            checked on every row, :mod:`qpslide.safe_answer`). ``reason`` says
            why when it is not ``"ok"``.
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
        self.robot, self.scene = robot, scene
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
        limits = Activation(
            activation, margin, 0.0, joint_damper_gain, joint_recovery_speed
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
        # _exclusive).
        self._proximity, self._lock = ProximityState(scene), threading.Lock()
        #: Whether a tick no route certifies raises instead of answering safely.
        self.strict = checks.flag("strict", strict)
        self._limits = safe_answer.joint_bounds(
            robot.lower.tolist(), robot.upper.tolist()
        )
        self._recovery = Recovery(
            robot.reach_radii.tolist(),
            self.max_recovery_speed,
            metric.safety_distance,
            tick_error,
        )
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
        return recommended_activation(name, self.task.kind, mode, self.task.length)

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
            return self._joint_input(q, dt)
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

    def _joint_kinematics(
        self, q: np.ndarray
    ) -> tuple[KinematicState, tuple[float, ...], np.ndarray]:
        """``(state, angles, J)`` of a checked ``q`` (stage 1 in joint space).

        The angles as nv floats, the task Jacobian shape (k, nv); nothing is
        inverted.
        """
        state = self.robot.kinematics(q)
        return state, self.robot.angle_values(q), self.task.jacobian(state)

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
            self._self_allowances,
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

    def _joint_tick(
        self,
        state: KinematicState,
        angles: tuple[float, ...],
        jacobian: np.ndarray,
        records: tuple[Proximity, ...],
        dt: float,
    ) -> TickInput:
        """The limitations' input of a joint-space tick (end of stage 2)."""
        return TickInput._of(
            state, angles, self._identity, math.nan, records, dt, jacobian, True
        )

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
            rates = [a * vx + b * vy + c * vz for a, b, c in tick.jacobian_inverse_rows]
            speed = math.sqrt(vx * vx + vy * vy + vz * vz)
        rates, alpha, limited = self.bounds.scaled(
            rates,
            speed,
            tick.dt,
            clamped,
            tick.state,
            tick.proximities,
            bool(self._recovery.last.recovering),
        )
        status, reason = "ok", ""
        if alpha != 1.0:
            velocity = velocity * alpha
            status = "slowed"
            reason = f"scaled by {alpha:.3g} after the solve: {', '.join(limited)}"
        done = self._recovery.last
        if done.held:
            status = "held"
            reason = "; ".join(
                f"{label} cannot be left: {why}" for label, why in done.held
            )
        elif done.recovering:
            status = "recovering"
            reason = (
                f"leaving {', '.join(done.recovering)} (no point faster than "
                f"{self.max_recovery_speed:g} m/s)"
            )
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

        Returns:
            The :class:`ControllerStep`.

        Raises:
            ConfigurationError: ``q`` of the wrong size, NaN, outside the limits.
            InvalidInputError: ``v_user`` not k finite numbers; ``dt`` not finite
                and > 0.
            ConcurrentUseError: Another thread is inside ``step`` of this
                controller.
            SingularJacobianError: :math:`J` singular or ill-conditioned at ``q``
                (``strict`` only).
            SolverFailedError: No route certified an answer (``strict`` only).
        """
        q, v_u, dt = self._check(q, v_user, dt)
        command, clamped = self.task.clamp(v_u, self.max_speed)
        if self.strict:
            tick = self.tick_input(q, dt)
            rows, problem = self.build(tick)
            out = self._certified(tick, rows, problem, problem, v_u, command, clamped)
        else:
            try:
                tick = self.tick_input(q, dt)
            except SingularJacobianError:  # the same rows over q̇: nothing inverted
                tick = self._joint_input(q, dt)
            built = None
            try:
                built = rows, problem = self.build(tick)
                out = self._certified(
                    tick, rows, problem, problem, v_u, command, clamped
                )
            except _UNCERTIFIED as err:
                why = f"{type(err).__name__}: {err}"
                out, rows = self._safe(tick, built, v_u, command, clamped, why)
        out = self._within_limits(tick, out)
        # what the executed velocity promised each violation (qpslide.recovery)
        executed = out.qdot if out.joint_space else out.velocity
        self._recovery.executed(rows, executed.tolist(), dt)
        return out

    def _certified(
        self,
        tick: TickInput,
        rows: Rows,
        problem: HalfSpaces,
        solved: HalfSpaces,
        v_u: np.ndarray,
        command: np.ndarray,
        clamped: bool,
    ) -> ControllerStep:
        """Stages 4-5 of ``tick``: the solved, bounded, safe-ruled tick.

        ``solved`` is the problem solved: ``problem`` itself, or (the safe
        answer's recoveries) ``problem`` with its violated offsets shrunk; the
        answer is held to ``problem`` (nothing violated goes deeper).

        Raises:
            SolverFailedError: The answer takes a violated limitation deeper
                (:func:`qpslide.safe_answer.deeper`), or no route answered.
        """
        if tick.joint_space:
            result = self._solve_joint(tick, solved, command)
        else:
            result = self._solve(solved, command)
        out = self._output(tick, rows, solved, result, v_u, clamped)
        offsets = rows.floats()[1]  # (Python floats: the arrays may not exist)
        if offsets and max(offsets) > 0.0:  # a violation: it may not go deeper
            joint_rows = (
                out.joint_rows if solved is problem else self._joint(tick, problem)
            )
            k = safe_answer.deeper(
                joint_rows.normals,
                joint_rows.offsets,
                out.qdot,
                getattr(result, "scale", 0.0),
            )
            if k >= 0:
                raise SolverFailedError(
                    out.result.method,
                    f"its least-violation answer takes the violated limitation "
                    f"{problem.labels[k]!r} deeper (rate "
                    f"{float(joint_rows.normals[k] @ out.qdot):.3g} < 0)",
                    advice="the tick returns the safe answer instead",
                )
        return out

    def _within_limits(self, tick: TickInput, out: ControllerStep) -> ControllerStep:
        """``out`` scaled so that no joint leaves its limits over the tick.

        The exact gate of :func:`qpslide.safe_answer.limit_scale`: the joint
        limit rows ask the same, this holds it whatever the solver's rounding.
        """
        alpha, k = safe_answer.limit_scale(
            tick.angle_values, out.qdot.tolist(), tick.dt, self._limits
        )
        if alpha == 1.0:
            return out
        label = f"joint {k + 1} limit"
        status = "slowed" if out.status == "ok" else out.status
        reason = f"scaled by {alpha:.3g} to keep {label}"
        return dataclasses.replace(
            out,
            qdot=out.qdot * alpha,
            velocity=out.velocity * alpha,
            scale=out.scale * alpha,
            limited=(*out.limited, label),
            status=status,
            reason=f"{out.reason}; {reason}" if out.reason else reason,
        )

    def _joint_input(self, q: np.ndarray, dt: float) -> TickInput:
        """The joint-space tick input of a checked ``q`` (rows over q̇)."""
        state, angles, jacobian = self._joint_kinematics(q)
        return self._joint_tick(state, angles, jacobian, self._proximities(state), dt)

    def _joint(self, tick: TickInput, problem: HalfSpaces) -> HalfSpaces:
        """``problem`` over joint velocities (``ControllerStep.joint_rows``)."""
        if tick.joint_space:
            return problem
        normals = problem.normals @ tick.jacobian
        return HalfSpaces(normals, problem.offsets, problem.labels, n=normals.shape[1])

    def _safe(
        self,
        tick: TickInput,
        built: tuple[Rows, HalfSpaces] | None,
        v_u: np.ndarray,
        command: np.ndarray,
        clamped: bool,
        why: str,
    ) -> tuple[ControllerStep, Rows]:
        """The safe answer of ``tick`` (:mod:`qpslide.safe_answer`), and why.

        ``built`` is the tick's ``(rows, problem)`` when :meth:`build` gave
        them (``None``: it raised, and is tried once more here). Returns the
        step and the rows it was held to.

        Inside a margin, a bounded recovery held to every row: first the
        user's command solved on the rows with the violated offsets shrunk to
        ``RECOVERY_SHARES`` of theirs (a slower recovery that the rows can
        meet together, sliding the command as usual), then the plain pushes of
        :func:`~qpslide.safe_answer.recoveries`. Else the zero joint velocity.
        Rows that cannot even be built (a limitation refusing its tick) leave
        only the zero velocity.
        """
        try:
            rows, problem = built if built is not None else self.build(tick)
        except _UNCERTIFIED as err:
            rows, problem = Rows.empty(), HalfSpaces.empty(self.robot.nv)
            why = f"{why}; the rows could not be built ({err})"
        violated = problem.offsets > 0.0
        for share in RECOVERY_SHARES if violated.any() else ():
            offsets = np.where(violated, share * problem.offsets, problem.offsets)
            solved = HalfSpaces(problem.normals, offsets, problem.labels, n=problem.n)
            try:
                out = self._certified(
                    tick, rows, problem, solved, v_u, command, clamped
                )
            except _UNCERTIFIED:
                continue
            recovering = dataclasses.replace(
                out,
                status="recovering",
                reason=f"{why}; leaving the violated limitations at {share:g} "
                "of their recovery speeds instead",
            )
            return recovering, rows
        J = tick.jacobian
        joint_rows = self._joint(tick, problem)
        G, h = joint_rows.normals, joint_rows.offsets
        qdot, status, alpha, limited = np.zeros(self.robot.nv), "stopped", 1.0, ()
        for candidate in safe_answer.recoveries(G, h):
            rates, alpha, limited = self.bounds.scaled(
                candidate.tolist(),
                self.task.norm(J @ candidate),
                tick.dt,
                False,
                tick.state,
                tick.proximities,
                True,
            )
            if safe_answer.broken(G, h, np.array(rates)) < 0:
                qdot, status = np.array(rates), "recovering"
                break
        else:
            alpha, limited = 1.0, ()
        if status == "stopped":
            reason = f"{why}; held still (zero joint velocity)"
        else:
            reason = f"{why}; leaving the violated limitations instead"
        velocity = J @ qdot
        slack = G @ qdot - h
        active = tuple(np.flatnonzero(np.abs(slack) <= 1e-9).tolist())
        result = JointResult(
            qdot=qdot,
            velocity=velocity,
            v_user=command,
            active=active,
            active_labels=tuple(problem.labels[i] for i in active),
            method=status,
            solver=None,
            certificate=None,
            relaxation=np.zeros(problem.m),
            fallback=True,
            fallback_reason=why,
        )
        stopped = _step_of(
            qdot,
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
            J,
            tick.joint_space,
            status,
            reason,
        )
        return stopped, rows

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
