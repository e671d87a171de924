r"""The joint-space sliding call: the reachable task velocity closest to the user's.

Solves the lexicographic problem of :mod:`qpslide.joint_problem`,

.. math::

    v_m = J \dot q^*,\ \dot q^* \in \arg\min \|J \dot q - v_u\|_W^2
    \ \text{s.t.}\ G \dot q \ge h; \qquad
    \dot q^* = \arg\min \|\dot q - \dot q_p\|^2
    \ \text{s.t.}\ J \dot q = v_m,\ G \dot q \ge h,

exactly: level 2 never bends :math:`v_m` (it is solved on the optimal face, not
added with a weight).

**Coordinates.** With the weighted Jacobian's SVD :math:`W^{1/2} J = U_1 \Sigma_1
V_1^T` (rank ``r``, :math:`V = [V_1\ V_2]` orthonormal, :math:`V_2` spanning
:math:`\ker J`) and :math:`\dot q = u\,V \xi`, :math:`\xi = (x, z)`, with the
unit :math:`u = \max(\|J_W^+ v_u\|, \max_i \hat h_i^+)` (level 1's own scale,
which :math:`\dot q_p` does not enter: the posture target changes nothing in
level 1, not even its tolerances):

.. math::  \|J \dot q - v_u\|_W^2 = u^2 \|\Sigma_1 x - c\|^2 + \text{const},
           \quad c = U_1^T W^{1/2} v_u / u, \qquad
           \|\dot q - \dot q_p\|^2 = u^2(\|x - x_p\|^2 + \|z - z_p\|^2),

so level 1 is a least-squares problem in :math:`\xi` whose objective reads only
``x`` (:math:`v_m` fixes :math:`x_m = \Sigma_1^{-1} U_1^T W^{1/2} v_m / u`
uniquely), and level 2 is the Euclidean projection of :math:`z_p = V_2^T \dot
q_p / u` onto :math:`\{z : \hat G V_2 z \ge \hat h / u - \hat G V_1 x_m\}`, a
strictly convex problem in ``nv - r`` dimensions. The rows keep unit normals
(:math:`V` is orthogonal); level 2's rows are normalised again, and a row whose
null-space part is below :data:`NULL_ROW_MIN` does not constrain ``z`` (it was
met at level 1). A row with a positive level-1 multiplier is tight at every
level-1 optimum (complementary slackness holds for every primal-dual pair of
optima), so level 2 solves it as an equality (:func:`~.levels._pinned`): its set is
then not thin where two rows of a slab are both tight.

**Methods.**

* ``"face"`` (default; the controller's, with the workspace it keeps): the
  last certified answer's face is solved first (none on a free tick), and
  taken when that answer meets every row and its multipliers certify it at
  once: daqp is then not asked (the answer is unique, so any certified face
  gives it). Otherwise daqp
  (:mod:`qpslide.methods.daqp_joint`, one reused workspace, warm-started from
  the previous answer's face by the rows' labels) solves both levels merged
  into one strictly convex QP, whose answer is not taken: only its active set
  is. That face is made the lexicographic one by a primal active-set search
  that solves both levels' KKT equalities on each face in closed form
  (:mod:`qpslide.methods.joint_face`; usually daqp's face is right and one
  solve ends it), and the answer is certified from the face's own
  multipliers (:func:`qpslide.methods.joint_certificate.from_multipliers`:
  every row met, :math:`\lambda, \beta \ge 0`, both stationarity residuals
  at rounding level; no fit). Inconsistent rows with
  ``on_infeasible="least_violation"`` get phase 1 the same way
  (:mod:`qpslide.methods.joint_least_violation`). Whatever fails (daqp, the
  search, the certificate) is answered by ``"active_set"``
  (``result.fallback``, ``result.fallback_reason``), which decides
  infeasibility with ``on_infeasible="raise"``. Measured on the UR5 and
  Panda wall pushes of ``benchmarks/peers.py``: every tick answered by the
  face, 4-5x faster than ``"active_set"``; the answers agree to ~1e-12.
* ``"active_set"``: exact and finite, numpy only (the reference). The primal
  active-set method of :mod:`qpslide.methods.active_set` solves level 1 (from
  :math:`\xi = 0` when :math:`h \le 0`, else from the least-violation point of
  a phase 1 that is the same method on :math:`\min \|s_P\|^2`, :math:`\hat G
  \xi + s_P \ge \hat h`, slacks on the positive offsets only), then level 2
  from level 1's point; each level's final working set is **polished** (its
  KKT equalities solved again from scratch), then the answer is certified.
  Where it cycles on a thin relaxed set (a relaxed row and its nearly
  opposite rows, a slab of width 0), level 1 is solved again on the affine
  set of phase 1's support, tight at every relaxed point
  (:func:`~.feasibility._phase1`).
* ``"qp"``: a QP backend on level 1 (:mod:`qpslide.methods.joint_qp`: daqp,
  proxqp, osqp, or any qpsolvers name; its Hessian :math:`\Sigma_1^2 \oplus 0` is
  only semi-definite) and on level 2 (a projection:
  :func:`qpslide.methods.qp.get_backend`). An answer violating a row by more
  than ``ACTIVE_RTOL`` is refused; otherwise it is polished on the face of
  the non-negative least-squares multipliers of its tight rows (the face's
  equality multipliers >= 0, its KKT residual at rounding level, the point
  feasible), or, when no face passes, finished by the exact method from it
  (:func:`~.polish._polished`). The polished point is the answer (DAQP's proximal
  iterations on a singular Hessian stop up to ~1e-5 away from the optimum,
  measured), certified like the exact method's; ``certificate.error`` reports
  how far the backend's own answer was from it, in the task metric. A
  failure or a rejection is answered by ``"active_set"`` when
  ``fallback=True`` (``result.fallback``), else
  :class:`~qpslide.errors.SolverFailedError`.
* ``"enumeration"`` and ``"paper"``: the task-space problem only
  (:meth:`JointProblem.of_rows <qpslide.joint_problem.JointProblem.of_rows>`:
  :math:`J = I`, ``n`` 2 or 3, unit weights, no posture target), answered by
  the 3-D stack (:func:`qpslide.solve`: the exact closed form, or the paper's
  rule); the default there is the enumeration.

**The tolerance contract (the safety gate)**. Joint rows are measured in their
own units, :math:`\hat g_i^T \dot q - \hat h_i` [rad/s] on unit rows, and every
returned answer satisfies

.. math::  \hat g_i^T \dot q^* - \hat h_i \ \ge\ -\mathtt{FEAS\_RTOL}\ s, \qquad
           s = \max\big(\|J_W^+ v_u\|,\ \|\dot q_p\|,\ \max_i \max(\hat h_i, 0)\big),

:data:`~qpslide.sliding.FEAS_RTOL` = 1e-9, with :math:`J_W^+ v_u = V_1
\Sigma_1^{-1} U_1^T W^{1/2} v_u` the least-norm joint velocity closest to
:math:`v_u` in the task metric [rad/s]: the scale of joint speeds the problem
asks for. No other row enters it. An answer longer than
:data:`~qpslide.sliding.MAX_ANSWER` ``s`` is refused (its slacks cannot be
computed to the contract). Whatever the route, an answer that fails the gate
or the certificate raises :class:`~qpslide.errors.SolverFailedError` (after the
fallback, if any): a violating velocity never leaves. Rows with very negative
offsets are not set aside here (as :func:`qpslide.solve` does): in joint space
the answer need not be shorter than ``s`` (a row may demand a large null-space
motion), so every row is solved.

**Infeasible rows** (possible only when some :math:`h_i > 0`):
:class:`~qpslide.errors.InfeasibleLimitationsError` naming the conflicting rows,
or, with ``on_infeasible="least_violation"``, the positive offsets are lowered by
the least amounts that make the rows consistent, and the relaxed problem is
answered; ``result.relaxation`` reports the amounts. Both methods decide by the
exact phase 1 above (numpy): :func:`qpslide.methods.least_violation.relaxed_offsets`
(DAQP, a regularisation of 1e-10 on the velocity) is not used, as it relaxes
consistent rows when they need a joint velocity much longer than ``s`` (a
redundant arm's null-space motion; measured: 1 problem in 1000 of the tests'
kind reported infeasible).

The package, one module a concept:

* :mod:`~qpslide.joint_sliding.call` - :func:`solve_joint`: the options, the
  coordinates, the routes in turn;
* :mod:`~qpslide.joint_sliding.face_route` - the ``"face"`` method;
* :mod:`~qpslide.joint_sliding.feasibility` - phase 1: consistent, relaxed or
  raised;
* :mod:`~qpslide.joint_sliding.levels` - both levels by the active-set method or a
  QP backend;
* :mod:`~qpslide.joint_sliding.polish` - a backend's answer made the exact optimum;
* :mod:`~qpslide.joint_sliding.answer` - the certificate, the gate, the result;
* :mod:`~qpslide.joint_sliding.coordinates` - the problem in :math:`\xi`;
* :mod:`~qpslide.joint_sliding.tolerances` - the thresholds the routes use.
* :mod:`~qpslide.joint_sliding.task_tolerance` - where the exact level 2 is a
  sliver, the least joint speed within ``problem.task_tolerance`` of :math:`v_m`.
"""

from qpslide.joint_sliding.call import METHODS, ON_INFEASIBLE, solve_joint
from qpslide.joint_sliding.tolerances import (
    FACE_DUAL_RTOL,
    FACE_STEPS_PER_JOINT,
    FAR,
    HAIR_RTOL,
    KKT_RTOL,
    MOVE,
    NULL_ROW_MIN,
    PIN_RANK_MIN,
    PIN_RTOL,
    POLISH_CLEAN,
    POLISH_KKT,
    POLISH_TIGHT,
    THICKEN,
)
from qpslide.sliding import (
    ACTIVE_RTOL,
    CONFLICT_RTOL,
    DEFAULT_SOLVER,
    FEAS_RTOL,
    MAX_ANSWER,
    MAX_SCALE,
)

__all__ = [
    "ACTIVE_RTOL",
    "CONFLICT_RTOL",
    "DEFAULT_SOLVER",
    "FACE_DUAL_RTOL",
    "FACE_STEPS_PER_JOINT",
    "FAR",
    "FEAS_RTOL",
    "HAIR_RTOL",
    "KKT_RTOL",
    "MAX_ANSWER",
    "MAX_SCALE",
    "METHODS",
    "MOVE",
    "NULL_ROW_MIN",
    "ON_INFEASIBLE",
    "PIN_RANK_MIN",
    "PIN_RTOL",
    "POLISH_CLEAN",
    "POLISH_KKT",
    "POLISH_TIGHT",
    "THICKEN",
    "solve_joint",
]
