r"""The experiment's conditions: what each turns the operator's command into.

Every condition reads the same rows the controller builds for the tick (so the
comparison is about *processing*, not about detection) and returns the
end-effector velocity sent to the robot, shape (3,) [m/s]:

* ``stop``: the commercial behaviour and the paper's baseline: when the command
  breaks any row, the velocity is set to zero; otherwise :math:`v_u` passes.
  What halts it, so: a detected limitation (obstacle, zone, self pair, joint
  limit, elbow or shoulder singularity within its detection distance) that
  :math:`v_u` drives into (a row :math:`a^T v \ge 0` with :math:`a^T v_u <
  0`), **and a joint speed limit** that :math:`v_u` would exceed (a row
  :math:`a^T v \ge b`, :math:`b < 0`, with :math:`a^T v_u < b`: the
  command's joint speed :math:`J^{-1} v_u` above the limit). At a joint speed
  limit it halts too, although a slower command would pass: near a
  singularity, where :math:`J^{-1}` is large, an ordinary joystick speed
  exceeds it.
* ``stop-scaled``: ``stop`` that slows to the speed limits instead of halting
  on them: :math:`v_u` scaled by the largest :math:`s \in [0, 1]` that keeps
  every speed row (:math:`b < 0`), :math:`s = \min_i b_i / a_i^T v_u` over
  those :math:`v_u` breaks; then zero if a reached limitation is still driven
  into, else :math:`s\, v_u`. It shows how much of a ``stop`` result is the
  baseline's choice to halt at a speed limit.
* ``slide``: qpslide with the paper's activation (``b = 0`` once detected).
* ``slide-damper``: qpslide with a velocity damper (approach slowed smoothly).
* ``sequential``: the same rows projected one after another (Fig. 3): not
  simultaneous, can trespass a row handled earlier.
* ``potential-field``: a reactive virtual spring-damper on the contact rows
  (obstacles, zones, self pairs, shoulder; joint limits are left to the
  mechanical stops), as Section I describes:
  :math:`v = v_u + \sum_i \hat a_i (k\, s_i - c\, s_i \min(0, \hat a_i^T v_u))`,
  with :math:`s_i = \max(0, 1 + b_i / \xi)` the depth of row ``i`` in its
  damper band (0 at the detection distance, 1 at the safety distance), spring
  ``k`` [m/s] and damping ``c`` (dimensionless). It pushes only after the robot
  is inside the band, and nothing bounds the result.

**An arm driven in joint space** (``jaco6``, ``panda``: more joints than the 3
of the point's velocity) has its rows over the joint velocity,
:math:`g_i^T \dot q \ge h_i`, and :func:`joint_command` returns
:math:`\dot q` (nv,) [rad/s]. The conditions are the same rules written
there, with :math:`J` the point's Jacobian (3, nv) and :math:`\dot q_0 = J^+
v_u` the least joint speed giving :math:`v_u` (what the controller sends when
no row is detected):

* ``slide``, ``slide-damper``: the controller's answer
  (:func:`~qpslide.joint_sliding.solve_joint`): :math:`v_m = J \dot q` the
  reachable velocity closest to :math:`v_u`, then the least joint speed among
  the joint velocities giving it. When :math:`\dot q_0` breaks no row it is
  that answer exactly (level 1 then gives :math:`v_u`, and level 2's
  unconstrained minimiser is feasible), and no solve is run;
* ``stop``: zero when no joint velocity within the rows gives :math:`v_u`
  (``slide``'s :math:`v_m \ne v_u`), else ``slide``'s (which then gives
  :math:`v_u`). The arm stops only when the command itself cannot be followed,
  not when one joint motion for it would break a row and another would not;
  with :math:`J` square and invertible this is the rule above (joint speed
  limits included);
* ``stop-scaled``: where ``stop`` would halt, the largest :math:`s \in [0,
  1]` for which some joint velocity within the rows gives :math:`s\, v_u` (a
  linear programme over :math:`(\dot q, s)`), then ``slide``'s answer for
  :math:`s\, v_u`; zero if :math:`s = 0` (a reached limitation, which no
  slower command passes). With :math:`J` invertible this is the rule above;
* ``sequential``: :math:`\dot q_0` projected on the rows one after another
  (Fig. 3 in joint space, the Euclidean metric of :math:`\dot q`);
* ``potential-field``: :math:`\dot q = \dot q_0 + \sum_i g_i\, p_i /
  \|g_i\|^2`, :math:`p_i = k\, s_i - c\, s_i \min(0, g_i^T \dot q_0)`,
  on the contact rows (the singular-value row, like the elbow's, is left out):
  the least joint speed that moves row ``i``'s value (a contact point's normal
  speed [m/s]) by :math:`p_i`, the same spring and damper measured on the
  row's own value.
"""

from __future__ import annotations

import numpy as np

from qpslide.halfspaces import HalfSpaces
from qpslide.methods.sequential import sequential_rule
from qpslide.sliding import solve

CONDITIONS = (
    "stop",
    "stop-scaled",
    "slide",
    "slide-damper",
    "sequential",
    "potential-field",
)
#: The baselines that halt (``stop``) or slow then halt (``stop-scaled``).
STOPS = ("stop", "stop-scaled")
#: Conditions that read the damper's offsets instead of the paper's.
DAMPER_ROWS = ("slide-damper", "potential-field")
#: Spring [m/s] and damping (dimensionless) of the potential field.
FIELD_SPRING = 0.15
FIELD_DAMPING = 1.0
#: ``stop`` in joint space: ``v_u`` counts as followed when ``|v_m - v_u|`` is
#: below this [m/s] (the exact answer's rounding is about 1e-15 m/s).
STOP_TOLERANCE = 1e-9
#: Labels of the rows a potential field leaves alone (internal limitations).
NOT_CONTACT = ("joint", "elbow", "singular value")


def command(
    condition: str, problem: HalfSpaces, v_u: np.ndarray, damper_gain: float
) -> np.ndarray:
    r"""The velocity sent to the robot under ``condition``.

    Args:
        condition: One of :data:`CONDITIONS`.
        problem: The tick's rows (paper offsets, or damper offsets for
            :data:`DAMPER_ROWS`).
        v_u: The operator's command, shape (3,) [m/s].
        damper_gain: The damper's :math:`\xi` [m/s] (potential field depth).

    Returns:
        Shape (3,) [m/s].
    """
    if problem.m == 0:
        return v_u.copy()
    if condition in ("slide", "slide-damper"):
        return solve(problem, v_u, on_infeasible="least_violation").velocity
    if condition in STOPS:
        v = v_u * speed_scale(problem, v_u) if condition == "stop-scaled" else v_u
        violated = (problem.slack(v) < -1e-12).any()
        return np.zeros(3) if violated else v.copy()
    if condition == "sequential":
        return sequential_rule(problem.unit_normals, problem.unit_offsets, v_u)
    if condition == "potential-field":
        A = problem.unit_normals
        contact = np.array(
            [not lab.startswith(("joint", "elbow")) for lab in problem.labels]
        )
        depth = np.maximum(0.0, 1.0 + problem.offsets / damper_gain) * contact
        toward = np.minimum(0.0, A @ v_u)
        push = FIELD_SPRING * depth - FIELD_DAMPING * depth * toward
        return v_u + A.T @ push
    raise ValueError(condition)  # unreachable: validated by the runner


def speed_scale(problem: HalfSpaces, v_u: np.ndarray) -> float:
    r"""The largest :math:`s \in [0, 1]` with :math:`s\, v_u` within every speed row.

    Speed rows are those with :math:`b_i < 0` (a bound on speed, such as a
    joint speed limit); only those :math:`v_u` breaks (:math:`a_i^T v_u < b_i
    < 0`) bound :math:`s`, at :math:`b_i / a_i^T v_u`.

    Args:
        problem: The tick's rows.
        v_u: The command, shape (n,).
    """
    Av = problem.normals @ v_u
    b = problem.offsets
    over = (b < 0) & (Av < b)
    return float(min(1.0, *(b[over] / Av[over]))) if over.any() else 1.0


def joint_command(
    condition: str,
    problem: HalfSpaces,
    jacobian: np.ndarray,
    v_u: np.ndarray,
    damper_gain: float,
    jacobian_pinv: np.ndarray | None = None,
) -> np.ndarray:
    r"""The joint velocity sent to an arm driven in joint space (module docstring).

    Args:
        condition: One of :data:`CONDITIONS`.
        problem: The tick's rows over :math:`\dot q`, ``n = nv`` (paper offsets,
            or damper offsets for :data:`DAMPER_ROWS`).
        jacobian: :math:`J`, the end-effector point's Jacobian, shape (3, nv)
            [m/rad].
        v_u: The operator's command, shape (3,) [m/s].
        damper_gain: The damper's :math:`\xi` [m/s] (potential field depth).
        jacobian_pinv: :math:`J^+`, shape (nv, 3), if already computed.

    Returns:
        :math:`\dot q`, shape (nv,) [rad/s].
    """
    from qpslide.joint_problem import JointProblem  # with the joint-space arms
    from qpslide.joint_sliding import solve_joint

    J = np.asarray(jacobian)
    J_plus = np.linalg.pinv(J) if jacobian_pinv is None else jacobian_pinv
    qdot0 = J_plus @ v_u
    if problem.m == 0:
        return qdot0
    if condition in ("slide", "slide-damper", *STOPS):
        if (problem.slack(qdot0) >= 0.0).all():
            return qdot0  # the lexicographic answer: v_u, the least joint speed
        qdot = solve_joint(
            JointProblem(J, problem, v_u), on_infeasible="least_violation"
        ).qdot
        if condition in STOPS and np.linalg.norm(J @ qdot - v_u) > STOP_TOLERANCE:
            s = _reachable_scale(problem, J, v_u) if condition != "stop" else 0.0
            if s <= STOP_TOLERANCE:
                return np.zeros(J.shape[1])
            qdot = solve_joint(
                JointProblem(J, problem, s * v_u), on_infeasible="least_violation"
            ).qdot
        return qdot
    if condition == "sequential":
        return sequential_rule(problem.unit_normals, problem.unit_offsets, qdot0)
    if condition == "potential-field":
        G = problem.normals
        contact = np.array([not lab.startswith(NOT_CONTACT) for lab in problem.labels])
        depth = np.maximum(0.0, 1.0 + problem.offsets / damper_gain) * contact
        toward = np.minimum(0.0, G @ qdot0)
        push = FIELD_SPRING * depth - FIELD_DAMPING * depth * toward
        return qdot0 + G.T @ (push / problem.norms**2)
    raise ValueError(condition)  # unreachable: validated by the runner


def _reachable_scale(problem: HalfSpaces, J: np.ndarray, v_u: np.ndarray) -> float:
    r"""The largest :math:`s \in [0, 1]` giving :math:`J \dot q = s\, v_u` in the rows.

    A linear programme over :math:`(\dot q, s)` (0 if it fails).
    """
    from scipy.optimize import linprog

    nv = J.shape[1]
    cost = np.zeros(nv + 1)
    cost[-1] = -1.0  # maximise s
    answer = linprog(
        cost,
        A_ub=np.hstack([-problem.normals, np.zeros((problem.m, 1))]),
        b_ub=-problem.offsets,
        A_eq=np.hstack([J, -v_u[:, None]]),
        b_eq=np.zeros(3),
        bounds=[(None, None)] * nv + [(0.0, 1.0)],
        method="highs",
    )
    return float(answer.x[-1]) if answer.status == 0 else 0.0
