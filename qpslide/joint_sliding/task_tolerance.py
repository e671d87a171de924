r"""The task tolerance: the joint speed an exact answer wastes on a sliver, saved.

Level 2 of :mod:`qpslide.joint_problem` picks the joint velocity nearest the
posture target among those giving *exactly* :math:`v_m`. Where rows with parts
in :math:`\ker J` (a finger above a table, a joint speed limit) leave that set
a thin sliver, the last micrometre per second of :math:`v_m` can cost the arm
its joint speed limits (measured on the Panda of ``benchmarks/peers.py``, the
fingers in the table's damper band: :math:`|\dot q| = 2.89` rad/s, joint 1 at
its limit, where 0.28 rad/s gives every row and :math:`v_m` to 1e-6 m/s in each
component). With a task tolerance :math:`\delta > 0`
(``JointProblem(task_tolerance=...)``) such a tick is answered by

.. math::

    \dot q_\delta = \arg\min_{\dot q} \tfrac12 \|\dot q - \dot q_p\|^2
    \quad \text{s.t.} \quad \hat G \dot q \ge \hat h + \mu,
    \quad |e - e_m|_j \le \delta' \ (j = 1..k),
    \quad \hat e_m^T e \ge \|e_m\|,
    \qquad \delta' = \min(\delta, \|e_m\|),

with :math:`e = W^{1/2} J \dot q` and :math:`e_m = W^{1/2} v_m`: every row met
(raised by the margin :math:`\mu =` :data:`MARGIN_RTOL` ``s``, so that daqp's
rounding stays on the safe side), the task velocity within :math:`\delta` of
:math:`v_m` in each W-weighted component (for a twist with the weights
:math:`(1, 1, 1, L^2, L^2, L^2)`: :math:`\delta` [m/s] and :math:`\delta / L`
[rad/s]; never more than :math:`\|e_m\|` itself, so that a zero :math:`v_m`, no
command and nothing to leave, keeps the hand still whatever the posture target
asks), and never slower along :math:`v_m` than :math:`v_m` (:math:`\hat e_m =
e_m / \|e_m\|`, a row in the task's unit; the least joint
speed in the box alone tends to its corner that goes slower; measured on the
pushes of ``benchmarks/peers.py`` at 5e-5 m/s, the judge's sliding error
median with the box alone / with this row: UR5 0.087 / 0.063 mm/s, Panda 0.071
/ 0.001 mm/s, the same joint speeds).

**When (the trigger).** Write :math:`d = \dot q^* - \dot q_p` for the exact
answer and :math:`W^{1/2} J = U_1 \Sigma_1 V_1^T`, :math:`V = [V_1\ V_2]`. Its
level-2 cost splits into what the task asks and what the rows add:

.. math::  \tfrac12\|d\|^2 = \phi_0 + E, \qquad
           \phi_0 = \tfrac12 \|V_1^T d\|^2, \quad E = \tfrac12 \|V_2^T d\|^2,

:math:`\phi_0` the cost without rows (:math:`\dot q_p` plus the least-norm
motion giving :math:`v_m`), :math:`E` the *excess*, the null-space motion the
rows force. The level-2 value :math:`\phi(e) = \min\{\tfrac12\|\dot q - \dot
q_p\|^2 : W^{1/2}J\dot q = e,\ \hat G \dot q \ge \hat h\}` is convex in the
weighted task velocity :math:`e`, and level 2's multipliers give a subgradient
at :math:`e_m = W^{1/2} v_m`: from the KKT system :math:`d = J^T\nu + \hat
G^T \beta` (:math:`\beta` the certificate's ``level2_multipliers``),

.. math::  g = U_1 \Sigma_1^{-1} V_1^T (d - \hat G^T \beta), \qquad
           \phi(e_m) - \phi(e) \le g^T (e_m - e) \le \delta \|g\|_1
           \quad (|e - e_m|_\infty \le \delta),

so :math:`\delta \|g\|_1` bounds what any answer within the box can save (the
rows only make it less). The tolerant solve runs when

.. math::  E > \mathtt{EXCESS\_RATIO}\ \phi_0 \quad\text{and}\quad
           \delta \|g\|_1 > \mathtt{SAVING\_RATIO}\ E:

the rows at least double the joint speed the task needs, and relaxing by
:math:`\delta` may save half of what they add. A free tick has :math:`E = 0`
(level 2 is then :math:`\dot q_p` plus the least-norm motion), a contact at the
end effector (a row :math:`n^T J`, no null-space part) too, and a row that
ordinarily needs null-space motion (an elbow, a joint limit) has a moderate
multiplier: :math:`\delta \|g\|_1` is then a few :math:`\delta`/(m/s) of
:math:`E`. On a sliver the multipliers are ~1e5-1e8 (measured on the Panda and
UR5 pushes of ``benchmarks/peers.py``) and the bound exceeds :math:`E` many
times over. Everywhere the trigger does not fire the exact answer is returned
as it is (the same object).

**Where the exact level 2 cannot be certified.** On the thinnest slivers the
exact level 2's multipliers reach 1e8 and the rounding of their products
exceeds the certificate's tolerance, while level 1 (every row met, its KKT at
rounding level) certifies :math:`v_m`, which is unique. With a tolerance, such
an answer is handed here (``call._level1_only``) and the tolerant answer around
its :math:`v_m` replaces it, or :class:`~qpslide.errors.SolverFailedError` is
raised as without a tolerance (measured: a Panda table-and-wall push reached
such a state, where ``task_tolerance=0`` raises on every route). The level-2
point handed on is then not certified (on the Panda push of
``benchmarks/peers.py`` its level-2 KKT residual reached 4e-3, more than
rounding, and ``method="qp"`` certified a level 2 of 1.58 rad/s where it had
2.07): ``result.certificate`` says so (``accepted`` False), ``exact_qdot`` is
that point, and the tolerant answer's "no more joint speed" is checked against
it, so the tolerant answer may spend more joint speed than the true exact
level 2 there (never more than that point; every row, the box and
:math:`v_m`, which level 1 certifies, hold as everywhere).

**Checked, or the exact answer.** daqp's answer is taken only when daqp says
optimal and it meets every row (:math:`\hat G \dot q - \hat h \ge 0`), the box
(to :data:`BOX_RTOL` :math:`\delta`), and its KKT system with daqp's own
multipliers (:math:`\dot q - \dot q_p + A^T \lambda = 0` to
:data:`~qpslide.joint_sliding.tolerances.KKT_RTOL`, each :math:`\lambda` of
the sign of its bound, non-zero only on a tight bound), is not slower along
:math:`v_m`, costs less than the exact answer and spends no more joint speed
:math:`\|\dot q\|` (with a posture target the tolerance saves joint speed; it
never buys posture with task error). Otherwise the exact answer stays
(``result.tolerance_note`` says why). The result keeps ``velocity = J q̇``
(executed) and gains ``exact_velocity``, ``exact_qdot`` and ``task_deviation``.
"""

from __future__ import annotations

from dataclasses import replace

import daqp
import numpy as np

from qpslide.errors import SolverFailedError
from qpslide.joint_problem import JointProblem
from qpslide.joint_result import JointResult
from qpslide.joint_sliding.answer import _finish, _offsets
from qpslide.joint_sliding.coordinates import _length
from qpslide.joint_sliding.tolerances import KKT_RTOL
from qpslide.sliding import FEAS_RTOL

#: The rows' excess must be more than this times the task's own cost.
EXCESS_RATIO = 1.0
#: The first-order saving of the box must be more than this times the excess.
SAVING_RATIO = 0.5
#: The rows are raised by this times ``s`` in the tolerant solve (< FEAS_RTOL).
MARGIN_RTOL = 0.1 * FEAS_RTOL
#: daqp's primal tolerance, relative to ``s`` (below the margin: rows met).
PRIMAL_RTOL = 1e-3 * FEAS_RTOL
#: The box is met when no component is out by more than this times delta.
BOX_RTOL = 1e-9
#: A multiplier counts as non-zero above this times the largest (complementarity).
DUAL_ZERO_RTOL = 1e-9
#: A daqp bound this large is no bound.
_INF = 1e30


def tolerant(problem: JointProblem, result: JointResult) -> JointResult:
    r"""``result`` (the exact answer), or the tolerant one where it is a sliver.

    Args:
        problem: The problem; its ``task_tolerance`` is :math:`\delta`.
        result: Its exact, certified answer.

    Returns:
        ``result`` itself unless the trigger of the module docstring fires;
        then the tolerant answer (``result.tolerant``), or ``result`` with
        ``tolerance_note`` when that answer failed its check.

    Raises:
        SolverFailedError: ``result``'s level 2 failed the certificate (its
            level 1 passed: :mod:`qpslide.joint_sliding.call` hands such an
            answer on only with a tolerance) and the tolerant answer failed
            its check too.
    """
    if problem.task_tolerance == 0.0 or result.certificate is None:
        return result
    # never more error than the task velocity itself: a zero v_m (no command,
    # nothing to leave) keeps the hand still, whatever the posture target asks
    delta = min(problem.task_tolerance, _length(problem.weighted()[0] @ result.qdot))
    if delta == 0.0 and result.certificate.accepted:
        return result
    if not result.certificate.accepted:
        # level 1 certified, level 2 too thin to certify (call._level1_only):
        # the tolerant answer, or no answer
        answer = _tolerant_answer(problem, result, delta)
        if not answer.tolerant:
            raise SolverFailedError(
                "active_set",
                f"answer {result.certificate.reason}; the task tolerance could "
                f"not answer instead: {answer.tolerance_note}",
            )
        return answer
    U1, sigma, V = problem.decomposition()
    r = sigma.shape[0]
    if r == problem.nv or r == 0:
        return result
    d = result.qdot - problem.qdot_target
    task_part, null_part = V[:, :r].T @ d, V[:, r:].T @ d
    excess = 0.5 * float(null_part @ null_part)
    if not excess > EXCESS_RATIO * 0.5 * float(task_part @ task_part):
        return result
    G = problem.rows.unit_normals
    beta = result.certificate.level2_multipliers
    g = U1 @ ((V[:, :r].T @ (d - G.T @ beta)) / sigma)
    if not delta * float(np.abs(g).sum()) > SAVING_RATIO * excess:
        return result
    return _tolerant_answer(problem, result, delta)


def _tolerant_answer(
    problem: JointProblem, result: JointResult, delta: float
) -> JointResult:
    """The box-relaxed answer by daqp, checked; else ``result`` with a note."""
    scale = result.scale
    Jw = problem.weighted()[0]
    G, h = problem.rows.unit_normals, _offsets(problem, result.relaxation)
    e_m = Jw @ result.qdot
    nv = Jw.shape[1]
    speed = _length(e_m)
    # never slower along v_m: the unit direction's row, e_m^T e / |e_m| >= |e_m|
    # (in the task's own unit, so daqp's tolerance means the same as on the box)
    along = e_m / speed if speed > 0.0 else np.zeros_like(e_m)
    A = np.ascontiguousarray(np.vstack([Jw, G, along @ Jw]))
    upper = np.concatenate([e_m + delta, np.full(h.shape[0] + 1, _INF)])
    lower = np.concatenate([e_m - delta, h + MARGIN_RTOL * scale, [speed]])
    q, _, exitflag, info = daqp.solve(
        np.eye(nv),
        -problem.qdot_target,
        A,
        upper,
        lower,
        np.zeros(upper.shape[0], dtype=np.intc),
        primal_tol=PRIMAL_RTOL * scale,
    )
    if exitflag != 1:
        return replace(result, tolerance_note=f"daqp's exit flag {exitflag}")
    why = _check(problem, q, info["lam"], A, upper, lower, delta, result)
    if why:
        return replace(result, tolerance_note=why)
    answer = _finish(
        problem,
        q,
        scale,
        result.relaxation,
        result.method,
        result.solver,
        result.fallback_reason,
        result.certificate,
        G @ q - h,
    )
    return replace(
        answer,
        exact_velocity=result.velocity,
        exact_qdot=result.qdot,
        task_deviation=float(np.abs(Jw @ q - e_m).max()),
    )


def _check(  # type: ignore[no-untyped-def]
    problem, q, lam, A, upper, lower, delta, result
) -> str:
    """Why the tolerant answer ``q`` is refused (empty when it passes)."""
    k = upper.shape[0] - problem.m - 1
    if not np.isfinite(q).all():
        return "the tolerant answer is not finite"
    Aq = A @ q
    slack = Aq[k:-1] - (lower[k:-1] - MARGIN_RTOL * result.scale)
    if slack.size and not slack.min() >= 0.0:
        return f"the tolerant answer violates a row by {-slack.min():.3g}"
    box = np.abs(Aq[:k] - 0.5 * (upper[:k] + lower[:k]))
    if not box.max() <= delta * (1.0 + BOX_RTOL):
        return f"the tolerant answer leaves the box by {box.max() - delta:.3g}"
    if not Aq[-1] >= lower[-1] * (1.0 - BOX_RTOL):
        return f"the tolerant answer is slower along v_m by {lower[-1] - Aq[-1]:.3g}"
    d = q - problem.qdot_target
    size = max(_length(q), _length(problem.qdot_target), result.scale)
    residual = _length(d + A.T @ lam)
    if not residual <= KKT_RTOL * size:
        return f"the tolerant answer's KKT residual is {residual / size:.3g}"
    top = float(np.abs(lam).max()) if lam.size else 0.0
    on = np.abs(lam) > DUAL_ZERO_RTOL * top
    tight = KKT_RTOL * size
    at_upper = Aq >= upper - tight
    at_lower = Aq <= lower + tight
    wrong = on & ~((lam > 0.0) & at_upper | (lam < 0.0) & at_lower)
    if wrong.any():
        return "a multiplier of the tolerant answer is on a loose bound or signed wrong"
    if not 0.5 * float(d @ d) < 0.5 * _length(result.qdot - problem.qdot_target) ** 2:
        return "the tolerant answer saves nothing"
    if not _length(q) <= _length(result.qdot) * (1.0 + BOX_RTOL):
        # (a posture target: the tolerance saves joint speed, it never buys
        # posture with task error)
        return "the tolerant answer spends more joint speed than the exact one"
    return ""


__all__ = [
    "BOX_RTOL",
    "DUAL_ZERO_RTOL",
    "EXCESS_RATIO",
    "MARGIN_RTOL",
    "PRIMAL_RTOL",
    "SAVING_RATIO",
    "tolerant",
]
