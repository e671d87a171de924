r"""The smallest singular value of the task Jacobian as a limitation, for any arm.

The task Jacobian
-----------------
``task="position"``: :math:`J = J_p`, the 3 x nv linear Jacobian of the
end-effector point :math:`p` (world-aligned, ``state.ee_jacobian``) [m/rad].
``task="pose"``: the 6 x nv twist Jacobian with the angular rows scaled by the
characteristic length :math:`L` [m],

.. math::  J = \begin{bmatrix} J_p \\ L\,J_\omega \end{bmatrix},

so that every entry is in m/rad and a twist's norm weighs 1 rad/s like
:math:`L` m/s. With ``r = min(3 or 6, nv)`` singular values
:math:`\sigma_1 \ge \dots \ge \sigma_r \ge 0` [m/rad], the arm loses a task
direction when :math:`\sigma_r = 0`: the limitation keeps :math:`\sigma_r` at
least the safety distance :math:`\sigma_s` > 0 [m/rad].

Columns from the kinematics step
--------------------------------
Column k of Pinocchio's world Jacobian (``state.columns``) is the spatial
velocity :math:`S_k = (v_k, \omega_k)` of dof k at the world origin; with the
end-effector's support mask :math:`\mu_k \in \{0, 1\}` (1 iff dof k moves the
end-effector) the task columns are

.. math::  c_k = \mu_k (v_k + \omega_k \times p), \qquad
           \bar\omega_k = \mu_k\,\omega_k .

The exact derivative
--------------------
On a serial chain (the dofs that move the end-effector, ordered from the base:
Pinocchio numbers a parent before its children) moving dof m rotates every
joint after it, and the end-effector point, about :math:`\bar\omega_m`:
:math:`\partial S_k / \partial q_m = \mathrm{ad}(S_m) S_k = (\omega_m \times
v_k + v_m \times \omega_k,\ \omega_m \times \omega_k)` for :math:`m < k`, 0 for
:math:`m \ge k`; and :math:`\partial p / \partial q_m = c_m`. Differentiating
:math:`c_k = v_k + \omega_k \times p` and using the Jacobi identity:

.. math::
    \frac{\partial c_k}{\partial q_m} =
    \begin{cases} \bar\omega_m \times c_k & m < k \\
                  \bar\omega_k \times c_m & m \ge k \end{cases},
    \qquad
    \frac{\partial \bar\omega_k}{\partial q_m} =
    \begin{cases} \bar\omega_m \times \bar\omega_k & m < k \\
                  0 & m \ge k \end{cases}

(for :math:`m < k`: :math:`(\omega_m \times \omega_k) \times (p - o_k) +
\omega_k \times (\omega_m \times (p - o_k)) = \omega_m \times (\omega_k \times
(p - o_k))`; a prismatic dof has :math:`\omega = 0` and a constant direction
unless a revolute dof before it turns it, which the same formula gives). The
masks make every term with a dof that does not move the end-effector zero.

For a simple singular value :math:`\sigma_i = u_i^T J w_i` (left and right unit
singular vectors, :math:`u = (u_p, u_o)` for the pose task),
:math:`d\sigma_i = u_i^T\,dJ\,w_i`, so (dropping i; :math:`a \cdot (b \times
c)` rearranged)

.. math::
    g_m = \frac{\partial \sigma}{\partial q_m}
        = \sum_k w_k\, u^T \frac{\partial J_{:,k}}{\partial q_m}
        = (u_p \times \bar\omega_m) \cdot A_m + (u_p \times B_m) \cdot c_m
          + L\,(u_o \times \bar\omega_m) \cdot \Omega_m \qquad [\mathrm{m/rad^2}],

    A_m = \sum_{k > m} w_k c_k, \quad B_m = \sum_{k \le m} w_k \bar\omega_k,
    \quad \Omega_m = \sum_{k > m} w_k \bar\omega_k

(the last term for the pose task only): running sums, O(nv) per singular
value. Exact, no finite difference; ``tests/test_singular_value.py`` checks it
against central differences of :math:`\sigma` on jaco6, UR5, Panda and jaco3,
and the full tensor :func:`task_jacobian_derivatives` against differences of
:math:`J`.

The rows
--------
Every singular value below the detection threshold :math:`\sigma_d`
(``activation.detection_distance``) gives one row over joint velocities,

.. math::  \dot\sigma_i = g_i^T \dot q \ \ge\ \min(b(\sigma_i), 0),

:math:`b` from the :class:`~qpslide.limitations.activation.Activation`
(distances in m/rad, ``safety_distance`` = :math:`\sigma_s`, ``gain`` in
m/(rad s)). A singular-value band is not a violation that pushes the arm:
below :math:`\sigma_s` the row only forbids going deeper (:math:`b = 0`, the
``recovery_speed`` is not used), so a zero command leaves the arm still
wherever it is. The row is returned over the solve's
variable :math:`u`, with :math:`\dot q = M u` and :math:`M` =
``tick.jacobian_inverse`` of shape (nv, n_u): :math:`a_i = M^T g_i`. For a
3-joint arm solved in end-effector velocities :math:`M = J^{-1}`; in joint mode
:math:`M = I` and :math:`a_i = g_i`.

Labels: ``"singular value"`` for :math:`\sigma_r` (``"singular value
(pose)"`` for the pose task), ``"singular value 2"`` for the next one, and so on
(numbered from the smallest).

Repeated singular values. A row per singular value below :math:`\sigma_d`,
not only the smallest, means that when two of them cross no row appears or
vanishes: both are constrained before and after. Where two are exactly equal
their singular vectors are only defined up to a rotation of the pair, and
:math:`u_i^T dJ\, w_i` is then a diagonal entry of the symmetric 2 x 2 matrix
whose eigenvalues are the pair's true first-order rates, so the rows bound the
pair's mean rate, not its smaller one. Equal values are a set of codimension 2
in configuration space, which a moving arm generically passes beside, not
through; beside it the values are simple and each row exact to first order
(over a span that shrinks with the gap between them). The test suite starts
arms 0.1-0.35 mm/rad from a coincidence, pushes both values down, and checks
that both stop at :math:`\sigma_s`.

At :math:`\sigma_r = 0` (only reachable when already violated) the sign of the
pair :math:`(u_r, w_r)` is arbitrary, but :math:`\sigma_r` then grows at
least at the rate :math:`g_r^T \dot q` to first order (it is the norm of
:math:`u_r^T dJ` on the lost right directions, :math:`w_r` one of them), so
every velocity the recovery row allows increases it (tested on jaco6's straight
wrist).

Cost. Far from every singularity (the common tick) no SVD runs:
:func:`clear_of` decides that every :math:`\sigma_i` is above the detection
threshold by a Cholesky factorisation of the shifted Gram matrix (on Python
floats for the position task's 3 x 3, by LAPACK for the pose task's 6 x 6).

Thresholds. :data:`RECOMMENDED` holds the values measured on each arm of
:mod:`qpslide.robots` (the measurement is written beside them);
:func:`recommended_activation` turns them into an
:class:`~qpslide.limitations.activation.Activation`. Position task: stop at
0.03 m/rad (cond J 36-44), detect at 0.10; pose task (L = 0.1 m): stop at
0.01 (cond ~100), detect at 0.02, scaled with the characteristic length
(:func:`pose_threshold_scale`).

The package, one module a concept:

* :mod:`~qpslide.limitations.singular_value.task_jacobian` - :math:`J` and
  :math:`\partial J / \partial q`;
* :mod:`~qpslide.limitations.singular_value.gradient` - the singular values and
  their exact gradients;
* :mod:`~qpslide.limitations.singular_value.clearance` - :func:`clear_of`, the
  test without an SVD;
* :mod:`~qpslide.limitations.singular_value.thresholds` - the measured band,
  :data:`RECOMMENDED`;
* :mod:`~qpslide.limitations.singular_value.limitation` - the limitation and its
  rows.
"""

from qpslide.limitations.singular_value.clearance import clear_of
from qpslide.limitations.singular_value.gradient import (
    SingularValues,
    singular_values,
    smallest_singular_value,
)
from qpslide.limitations.singular_value.limitation import (
    LABEL,
    POSE_LABEL,
    SingularValueLimitation,
    row_label,
)
from qpslide.limitations.singular_value.task_jacobian import (
    DEFAULT_CHARACTERISTIC_LENGTH,
    TASKS,
    task_jacobian,
    task_jacobian_derivatives,
)
from qpslide.limitations.singular_value.thresholds import (
    RECOMMENDED,
    Thresholds,
    pose_threshold_scale,
    recommended_activation,
)

__all__ = [
    "DEFAULT_CHARACTERISTIC_LENGTH",
    "LABEL",
    "POSE_LABEL",
    "RECOMMENDED",
    "TASKS",
    "SingularValueLimitation",
    "SingularValues",
    "Thresholds",
    "clear_of",
    "pose_threshold_scale",
    "recommended_activation",
    "row_label",
    "singular_values",
    "smallest_singular_value",
    "task_jacobian",
    "task_jacobian_derivatives",
]
