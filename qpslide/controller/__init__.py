r"""The control tick: configuration and user velocity in, joint velocities out.

``SlidingController(robot, scene, task=..., activation=..., detection_distance=...,
safety_distance=...)``: every other setting has a documented default in one of six
settings objects (:mod:`qpslide.controller.settings`).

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

Moving objects and live scenes. ``step(..., scene=new_scene)`` (or
``controller.scene = new_scene`` from another thread) hands the next tick the
latest immutable scene; a tick reads it once. The rows bound the distance rate
relative to a moving obstacle's or zone's surface point
(:mod:`qpslide.limitations.contact`), so an object coming at the arm is a
reason to move: the arm gives way with a zero command (``"giving way"``,
bounded like a recovery; in joint space the command is carried along the push,
:meth:`~qpslide.controller.tick_solve.TickSolve._carried`). The post-solve
displacement budget and the second-order error leave room for the objects' own
motion in the tick. An object too fast to escape is said (``"overrun"``)
before the safety distance is crossed. The safety gate keeps its rule on the
rows: nothing that holds is broken, and a give-way row (b > 0) is never
answered by a motion toward the object.

Failures. On valid input (``q`` within the limits, finite ``v_user``, ``0 <
dt <= 1``) ``step`` does not raise: a tick no route certifies, or whose
least-violation answer would take a violated limitation deeper, returns the
safe answer of :mod:`qpslide.safe_answer` (``step.status`` ``"recovering"``
or ``"stopped"``, ``step.reason``); ``strict=True`` raises instead. Last of all
the tick is scaled so that no joint leaves its limits (``"joint k limit"`` in
``step.limited``): the controller's output is always accepted by its next tick.
"""

from qpslide.controller.settings import (
    ControllerSettings,
    DamperSettings,
    LimitationSettings,
    RecoverySettings,
    SolverSettings,
    SpeedSettings,
    TaskSettings,
)
from qpslide.controller.sliding_controller import SlidingController
from qpslide.controller.step import ControllerStep
from qpslide.controller.tick_input import MAX_CONDITION, SingularJacobianError, inverse3

__all__ = [
    "MAX_CONDITION",
    "ControllerSettings",
    "ControllerStep",
    "DamperSettings",
    "LimitationSettings",
    "RecoverySettings",
    "SingularJacobianError",
    "SlidingController",
    "SolverSettings",
    "SpeedSettings",
    "TaskSettings",
    "inverse3",
]
