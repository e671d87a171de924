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
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from operator import mul
from types import MappingProxyType

import numpy as np

from qpslide.errors import InvalidInputError
from qpslide.kinematics import KinematicState
from qpslide.limitations import Rows, TickInput
from qpslide.limitations.activation import Activation

TASKS = ("position", "pose")
LABEL = "singular value"
POSE_LABEL = LABEL + " (pose)"
DEFAULT_CHARACTERISTIC_LENGTH = 0.1
"""L [m]: 1 rad/s of the end-effector weighs like 0.1 m/s (pose task)."""


@dataclass(frozen=True)
class Thresholds:
    r"""Measured activation values of the singular-value limitation of one arm.

    Attributes:
        safety_distance: :math:`\sigma_s` [m/rad], the smallest value allowed.
        detection_distance: :math:`\sigma_d` [m/rad], where the rows start.
        gain: Damper gain [m/(rad s)], the rate of :math:`\sigma` allowed at
            :math:`\sigma_d`.
        recovery_speed: [m/(rad s)], largest rate asked below :math:`\sigma_s`.
    """

    safety_distance: float
    detection_distance: float
    gain: float
    recovery_speed: float


# Position task. Measured from each robot's home, pushing the end-effector
# point out along the line from the shoulder (joint-2 origin) to the point, 1 mm
# steps of q̇ = J⁺ v, until sigma_min < 2 mm/rad (the arm stretched). sigma_min
# [m/rad] (cond J = sigma_max / sigma_min) after the hand has moved:
#   jaco6  0.224 at home; 0.10 (cond 11) at 162 mm, 0.03 (cond 41) at 204 mm,
#          0 at 208 mm
#   ur5    0.298 at home; 0.10 (cond 11) at 323 mm, 0.03 (cond 36) at 348 mm,
#          0 at 350 mm
#   panda  0.283 at home; 0.10 (cond 12) at 575 mm, 0.03 (cond 44) at 602 mm,
#          0 at 604 mm
#   jaco3  0.271 at home; 0.10 (cond 11) at 250 mm, 0.03 (cond 44) at 277 mm
#          (theta3 = pi - 0.13 rad)
# The same numbers fit all four: stop at 0.03 (cond 36-44; 2-4 mm before the
# full arms' stretch), start at 0.10 (cond ~11; 27-46 mm before). Gain 0.1 m/(rad s): a
# 0.2 m/s push is detected, slowed, and settles at sigma = 0.0300-0.0308 within
# 6 s on each arm (tests/test_singular_value.py drives it).
_POSITION = Thresholds(0.03, 0.10, 0.1, 0.02)
# Pose task, L = 0.1 m. sigma_min at home: jaco6 0.0295 (cond 33: its wrist
# is bent only 45° from straight), ur5 0.073, panda 0.072. Descending the
# gradient of sigma_min from home (0.005 rad steps) reaches the wrist
# singularity of jaco6 (joint 5 -> pi) and ur5 (wrist 2 -> -pi), and for the
# Panda a singular elbow/wrist posture (joint 4 -0.48, joint 6 1.86 rad):
#   sigma_min 0.02 at cond 48-50, 0.01 at cond 95-103, 0.005 at cond 187-209
#   (sweeping one joint from home: jaco6 0.01 with joint 5 0.26 rad from pi,
#   ur5 0.01 with wrist 2 0.17 rad from 0).
# Stop at 0.01 (cond ~100), start at 0.02 (cond ~50, below jaco6's home value).
# The wrist's singular values scale like L below 0.1 m: sigma_min / L at home
# for L = 0.001, 0.01, 0.1 m: jaco6 0.2995, 0.2994, 0.2945; ur5 0.7519,
# 0.7517, 0.7277; panda 0.7502, 0.7499, 0.7212 (UR10 0.79, xArm7 0.75 alike).
# Above it the end-effector point's own directions take over: sigma_min at
# home 0.14-0.32 m/rad for L = 1 and 0.16-0.33 for L = 10 on the same arms.
# So the thresholds are L / 0.1 times these below 0.1 m, these above
# (pose_threshold_scale); the recovery speed is not used (module docstring).
_POSE = Thresholds(0.01, 0.02, 0.02, 0.005)
RECOMMENDED: Mapping[str, Mapping[str, Thresholds]] = MappingProxyType(
    {
        name: MappingProxyType({"position": _POSITION, "pose": _POSE})
        for name in ("jaco6", "ur5", "panda")
    }
    | {"jaco3": MappingProxyType({"position": _POSITION})}
)
"""Measured thresholds by robot name (``robot.name``) and task (comments above).

The pose values are for ``characteristic_length = 0.1`` m
(:func:`pose_threshold_scale` for another).
"""


def pose_threshold_scale(characteristic_length: float) -> float:
    r"""The factor of the pose thresholds for :math:`L`: :math:`\min(L, 0.1) / 0.1`.

    Near a wrist singularity the pose task Jacobian's smallest singular value
    is :math:`L` times the angular one (measured, beside :data:`RECOMMENDED`),
    so thresholds measured at 0.1 m mean the same posture at any :math:`L
    \le 0.1` m once scaled; above 0.1 m the point's own directions take over
    and the 0.1 m values are kept (they then stop the arm nearer a wrist
    singularity, never farther).

    Raises:
        InvalidInputError: A length not finite and > 0.
    """
    _, length = _check_task("pose", characteristic_length)
    return min(length, DEFAULT_CHARACTERISTIC_LENGTH) / DEFAULT_CHARACTERISTIC_LENGTH


def recommended_activation(
    robot_name: str,
    task: str = "position",
    mode: str = "damper",
    characteristic_length: float = DEFAULT_CHARACTERISTIC_LENGTH,
) -> Activation:
    """The measured :data:`RECOMMENDED` thresholds of a robot as an Activation.

    Args:
        robot_name: ``"jaco6"``, ``"ur5"``, ``"panda"`` or ``"jaco3"``
            (``robot.name`` of :mod:`qpslide.robots`).
        task: ``"position"`` or ``"pose"``.
        mode: ``"damper"`` or ``"paper"`` (see
            :class:`~qpslide.limitations.activation.Activation`).
        characteristic_length: :math:`L` [m] of the pose metric; the pose
            thresholds (and gain) are scaled by :func:`pose_threshold_scale`.

    Raises:
        InvalidInputError: No measurement for that robot and task; a length
            not finite and > 0.
    """
    try:
        t = RECOMMENDED[robot_name][task]
    except (KeyError, TypeError):
        known = ", ".join(f"{n} ({'/'.join(m)})" for n, m in RECOMMENDED.items())
        raise InvalidInputError(
            "robot_name",
            f"no measured singular-value thresholds for {robot_name!r}, task "
            f"{task!r} (measured: {known}); measure sigma_min along a push to "
            "the singularity (singular_values()) and build an Activation",
        ) from None
    k = pose_threshold_scale(characteristic_length) if task == "pose" else 1.0
    return Activation(
        mode,
        k * t.detection_distance,
        k * t.safety_distance,
        k * t.gain,
        k * t.recovery_speed,
    )


@dataclass(frozen=True)
class SingularValues:
    r"""The singular values of a task Jacobian and their exact gradients.

    Attributes:
        values: :math:`\sigma_1 \ge \dots \ge \sigma_r` [m/rad], shape (r,),
            ``r = min(rows of J, nv)``, read-only.
        gradients: :math:`g_i = \partial \sigma_i / \partial q` [m/rad^2] (per
            velocity dof), shape (r, nv), row i for ``values[i]``, read-only.
    """

    values: np.ndarray
    gradients: np.ndarray

    @property
    def smallest(self) -> float:
        r""":math:`\sigma_r` [m/rad]."""
        return float(self.values[-1])

    @property
    def smallest_gradient(self) -> np.ndarray:
        r""":math:`\partial \sigma_r / \partial q` [m/rad^2], shape (nv,)."""
        return self.gradients[-1]


def _check_task(task: object, characteristic_length: object) -> tuple[str, float]:
    if task not in TASKS:
        raise InvalidInputError(
            "task", f"unknown task {task!r}; choose one of {', '.join(TASKS)}"
        )
    try:
        length = float(characteristic_length)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        length = math.nan
    if not (math.isfinite(length) and length > 0.0):
        raise InvalidInputError(
            "characteristic_length",
            f"expected a finite length > 0 [m] (weight of 1 rad/s against 1 m/s "
            f"in the pose task), got {characteristic_length!r}",
        )
    return str(task), length


def _check_state(state: object) -> KinematicState:
    if not isinstance(state, KinematicState):
        raise InvalidInputError(
            "state",
            f"expected a qpslide KinematicState (robot.kinematics(q)), got "
            f"{type(state).__name__}",
        )
    return state


def _columns(state: KinematicState) -> tuple[np.ndarray, np.ndarray]:
    """``(c, ω̄)``: masked point columns and angular columns, each shape (nv, 3)."""
    mask = np.asarray(state._layout.ee_mask, dtype=float)
    spatial = np.asarray(state.columns, dtype=float).reshape(-1, 6)
    c = np.asarray(state.ee_jacobian_rows, dtype=float).reshape(3, -1).T
    return c, spatial[:, 3:] * mask[:, None]


def task_jacobian(
    state: KinematicState,
    task: str = "position",
    characteristic_length: float = DEFAULT_CHARACTERISTIC_LENGTH,
) -> np.ndarray:
    r"""The task Jacobian of ``state`` (module docstring).

    Args:
        state: The kinematics of a configuration.
        task: ``"position"`` (:math:`J_p`) or ``"pose"`` (:math:`(J_p; L J_\omega)`).
        characteristic_length: :math:`L` [m], > 0 (pose task only).

    Returns:
        Shape (3, nv) or (6, nv) [m/rad], world-aligned.

    Raises:
        InvalidInputError: Not a ``KinematicState``, unknown task, length not
            finite and > 0.
    """
    task, length = _check_task(task, characteristic_length)
    c, w = _columns(_check_state(state))
    if task == "position":
        return c.T.copy()
    return np.concatenate([c.T, length * w.T])


def task_jacobian_derivatives(
    state: KinematicState,
    task: str = "position",
    characteristic_length: float = DEFAULT_CHARACTERISTIC_LENGTH,
) -> np.ndarray:
    r"""Exact :math:`\partial J / \partial q_m` of :func:`task_jacobian` (reference).

    The whole tensor, for tests and inspection; the limitation itself uses the
    contracted sums of the module docstring.

    Args:
        state: The kinematics of a configuration.
        task: ``"position"`` or ``"pose"``.
        characteristic_length: :math:`L` [m], > 0.

    Returns:
        ``D[m] = ∂J/∂q_m``, shape (nv, 3 or 6, nv) [m/rad^2].

    Raises:
        InvalidInputError: As :func:`task_jacobian`.
    """
    task, length = _check_task(task, characteristic_length)
    c, w = _columns(_check_state(state))
    nv = c.shape[0]
    before = np.triu(np.ones((nv, nv), dtype=bool), 1)[:, :, None]  # [m, k]: m < k
    # [m, k]: ω̄_m × c_k (m < k) or ω̄_k × c_m (m >= k)
    linear = np.where(
        before, np.cross(w[:, None, :], c[None, :, :]), np.cross(w[None], c[:, None])
    )
    if task == "position":
        return linear.transpose(0, 2, 1).copy()
    angular = np.where(before, np.cross(w[:, None, :], w[None, :, :]), 0.0)
    both = np.concatenate([linear, length * angular], axis=2)  # (m, k, 6)
    return both.transpose(0, 2, 1).copy()


# [u]× = (u @ _SKEW).reshape(3, 3): entry [c, 3a + b] = -ε_abc.
_SKEW = np.zeros((3, 3, 3))
for _a, _b, _c in ((0, 1, 2), (1, 2, 0), (2, 0, 1)):
    _SKEW[_c, _a, _b], _SKEW[_c, _b, _a] = -1.0, 1.0
_SKEW = _SKEW.reshape(3, 9)


def _gradients(
    c: np.ndarray, w: np.ndarray, u: np.ndarray, wt: np.ndarray, length: float
) -> np.ndarray:
    r""":math:`g_{i,m}` of the module docstring for the pairs given.

    With :math:`(a \times b) \cdot d = d^T [a]_\times b` the cross products
    are small matrix products: :math:`g = \operatorname{rows}(\bar\omega
    \odot (A K_p + L\,\Omega K_o)) - \operatorname{rows}(c \odot B K_p)`,
    :math:`K = [u]_\times` (row vectors: :math:`(a \times u)^T = a^T [u]_\times`).

    Args:
        c: Masked point columns :math:`c_k`, shape (nv, 3).
        w: Masked angular columns :math:`\bar\omega_k`, shape (nv, 3).
        u: Left singular vectors as columns, shape (3 or 6, r).
        wt: Right singular vectors as rows, shape (r, nv).
        length: :math:`L` [m] (pose task; unused when ``u`` has 3 rows).

    Returns:
        Shape (r, nv) [m/rad^2].
    """
    r = wt.shape[0]
    skew_p = (u[:3].T @ _SKEW).reshape(r, 3, 3)  # [u_p]×
    wc = wt[:, :, None] * c  # w_k c_k, (r, nv, 3)
    ww = wt[:, :, None] * w  # w_k ω̄_k
    up_to = np.cumsum(ww, axis=1)  # B_m = Σ_{k <= m} w_k ω̄_k
    after = wc.sum(axis=1, keepdims=True) - np.cumsum(wc, axis=1)  # A_m
    x = after @ skew_p  # rows (A_m × u_p)
    if u.shape[0] == 6:
        skew_o = (u[3:].T @ _SKEW).reshape(r, 3, 3)
        rest = ww.sum(axis=1, keepdims=True) - up_to  # Ω_m = Σ_{k > m} w_k ω̄_k
        x += length * (rest @ skew_o)  # rows L (Ω_m × u_o)
    return (w * x).sum(-1) - (c * (up_to @ skew_p)).sum(-1)


def singular_values(
    state: KinematicState,
    task: str = "position",
    characteristic_length: float = DEFAULT_CHARACTERISTIC_LENGTH,
) -> SingularValues:
    r"""Singular values of the task Jacobian and their exact gradients.

    Usable outside a tick, e.g. to report the smallest singular value of a
    step: ``singular_values(robot.kinematics(q)).smallest``.

    Args:
        state: The kinematics of a configuration.
        task: ``"position"`` or ``"pose"``.
        characteristic_length: :math:`L` [m], > 0 (pose task only).

    Returns:
        The values (descending) and, row by row, :math:`\partial\sigma_i /
        \partial q` (module docstring; exact for simple values).

    Raises:
        InvalidInputError: As :func:`task_jacobian`.
    """
    task, length = _check_task(task, characteristic_length)
    c, w = _columns(_check_state(state))
    jacobian = c.T if task == "position" else np.concatenate([c.T, length * w.T])
    u, s, wt = np.linalg.svd(jacobian, full_matrices=False)
    gradients = _gradients(c, w, u, wt, length)
    s.setflags(write=False)
    gradients.setflags(write=False)
    return SingularValues(s, gradients)


def smallest_singular_value(
    state: KinematicState,
    task: str = "position",
    characteristic_length: float = DEFAULT_CHARACTERISTIC_LENGTH,
) -> float:
    r""":math:`\sigma_r` of the task Jacobian [m/rad], e.g. to report in a step.

    Args:
        state: The kinematics of a configuration.
        task: ``"position"`` or ``"pose"``.
        characteristic_length: :math:`L` [m], > 0 (pose task only).

    Raises:
        InvalidInputError: As :func:`task_jacobian`.
    """
    jacobian = task_jacobian(state, task, characteristic_length)
    return float(np.linalg.svd(jacobian, compute_uv=False)[-1])


def _task_rows(state: KinematicState, task: str, length: float) -> list[Sequence]:
    """The task Jacobian's rows as Python floats (3 or 6 sequences of nv)."""
    rows: list[Sequence] = list(state.ee_jacobian_rows)
    if task == "pose":
        for axis in (3, 4, 5):
            rows.append(
                [
                    col[axis] * k * length
                    for col, k in zip(state.columns, state._layout.ee_mask, strict=True)
                ]
            )
    return rows


def clear_of(state: KinematicState, task: str, length: float, bound: float) -> bool:
    r"""Whether every singular value of the task Jacobian is above ``bound``.

    On Python floats, no SVD: :math:`\sigma_r > \beta` iff the Gram matrix
    :math:`G` (:math:`J J^T`, or :math:`J^T J` if J is tall) minus
    :math:`\beta^2 I` is positive definite; that is tested by a Cholesky
    factorisation of :math:`G - t I` with :math:`t = \beta^2 (1 + 10^{-6}) +
    10^{-12}\operatorname{tr} G`, a margin far above the factorisation's
    rounding (a few :math:`\varepsilon \|G\|`), so a True is never wrong.

    Args:
        state: The kinematics of a configuration.
        task: ``"position"`` or ``"pose"`` (checked by the caller).
        length: :math:`L` [m] (checked by the caller).
        bound: :math:`\beta` [m/rad], >= 0.
    """
    if task == "pose":  # 6 rows: LAPACK's Cholesky beats Python's (16 -> 10 us)
        return _clear_of_arrays(state, length, bound)
    rows = _task_rows(state, task, length)
    if len(rows) > len(rows[0]):  # tall (pose of an arm with < 6 joints)
        rows = list(zip(*rows, strict=True))
    n = len(rows)
    gram = [[sum(map(mul, rows[a], rows[b])) for b in range(a + 1)] for a in range(n)]
    shift = bound * bound * (1.0 + 1e-6) + 1e-12 * sum(gram[a][a] for a in range(n))
    factor: list[list[float]] = []
    for i in range(n):
        row = []
        for j in range(i + 1):
            x = gram[i][j] - sum(map(mul, row, factor[j] if j < i else row))
            if j < i:
                row.append(x / factor[j][j])
            else:
                x -= shift
                if not x > 0.0:
                    return False
                row.append(math.sqrt(x))
        factor.append(row)
    return True


def _clear_of_arrays(state: KinematicState, length: float, bound: float) -> bool:
    """:func:`clear_of` for the pose task, on the state's Jacobian arrays.

    The same test (a Cholesky factorisation of :math:`G - t I`, the same
    shift), factorised by LAPACK; a non-finite Jacobian gives a non-finite
    shift, hence False, as on Python floats.
    """
    jacobian = np.concatenate([state.ee_jacobian, length * state.ee_angular_jacobian])
    if jacobian.shape[0] > jacobian.shape[1]:  # tall (an arm with < 6 joints)
        gram = jacobian.T @ jacobian
    else:
        gram = jacobian @ jacobian.T
    shift = bound * bound * (1.0 + 1e-6) + 1e-12 * float(np.trace(gram))
    if not math.isfinite(shift):
        return False
    try:
        np.linalg.cholesky(gram - shift * np.eye(gram.shape[0]))
    except np.linalg.LinAlgError:
        return False
    return True


def row_label(task: str, rank: int) -> str:
    """Label of the row of the ``rank``-th smallest singular value (1: smallest).

    ``"singular value"``, ``"singular value 2"``, ... for the position task,
    ``"singular value (pose)"``, ``"singular value 2 (pose)"``, ... for the pose
    task.
    """
    name = LABEL if rank == 1 else f"{LABEL} {rank}"
    return f"{name} (pose)" if task == "pose" else name


class SingularValueLimitation:
    r"""Keep the task Jacobian's singular values at least ``safety_distance``.

    One row :math:`(M^T g_i)^T u \ge \min(b(\sigma_i), 0)` per singular value
    :math:`\sigma_i` below ``activation.detection_distance``, smallest first
    (module docstring).

    Args:
        activation: The offset rule, in the units of :math:`\sigma`:
            ``safety_distance`` :math:`\sigma_s` [m/rad] > 0 (the smallest
            allowed value), ``detection_distance`` [m/rad] where the rows start,
            ``gain`` [m/(rad s)] (``recovery_speed`` is not used: the rows
            never push). Measured values: :func:`recommended_activation`.
        task: ``"position"`` (3 x nv Jacobian of the end-effector point) or
            ``"pose"`` (6 x nv, angular rows times ``characteristic_length``).
        characteristic_length: :math:`L` [m] > 0, pose task only.

    Raises:
        InvalidInputError: ``activation`` not an
            :class:`~qpslide.limitations.activation.Activation`, a safety
            distance of 0 (the Jacobian is singular there), unknown task, a
            length not finite and > 0.
    """

    def __init__(
        self,
        activation: Activation,
        *,
        task: str = "position",
        characteristic_length: float = DEFAULT_CHARACTERISTIC_LENGTH,
    ) -> None:
        if not isinstance(activation, Activation):
            raise InvalidInputError(
                "activation",
                f"expected a qpslide Activation, got {type(activation).__name__}",
            )
        if not activation.safety_distance > 0.0:
            raise InvalidInputError(
                "safety_distance",
                "must be > 0 [m/rad]: at sigma = 0 the arm has lost a direction; "
                "see recommended_activation() for measured values",
            )
        self.task, self.characteristic_length = _check_task(task, characteristic_length)
        self.activation = activation
        self._labels = tuple(row_label(self.task, i) for i in range(1, 7))

    def rows(self, tick: TickInput) -> Rows:
        r"""The rows of the singular values below the detection threshold.

        Args:
            tick: The tick's input; ``tick.state`` must be a
                :class:`~qpslide.kinematics.KinematicState` and
                ``tick.jacobian_inverse`` the map :math:`M` (nv, n_u) from the
                solve's variable to joint velocities (:math:`\dot q = M u`).

        Returns:
            Rows with normals :math:`M^T g_i` (shape (m, n_u)), smallest
            singular value first; empty when every value is at or above the
            detection threshold.

        Raises:
            InvalidInputError: ``tick.state`` is not a ``KinematicState``, or
                :math:`M` has not nv rows.
        """
        gradients, offsets, labels = self.joint_rows(tick.state, tick.dt)
        if not labels:
            return Rows.empty()
        inverse = np.asarray(tick.jacobian_inverse, dtype=float)
        if inverse.ndim != 2 or inverse.shape[0] != gradients.shape[1]:
            raise InvalidInputError(
                "jacobian_inverse",
                f"expected M of shape ({gradients.shape[1]}, n_u) mapping the "
                f"solve's variable to joint velocities, got {inverse.shape}",
            )
        return Rows.build(gradients @ inverse, offsets, labels)

    def joint_rows(
        self, state: KinematicState, dt: float
    ) -> tuple[np.ndarray, np.ndarray, tuple[str, ...]]:
        r"""The rows over joint velocities, :math:`g_i^T \dot q \ge b(\sigma_i)`.

        Args:
            state: The kinematics of the tick's configuration.
            dt: The tick's duration [s], > 0.

        Returns:
            ``(G, b, labels)``: :math:`g_i = \partial\sigma_i/\partial q`
            [m/rad^2], shape (m, nv); offsets [m/(rad s)], shape (m,); one
            label per row; smallest singular value first; m = 0 when every
            value is at or above the detection threshold.

        Raises:
            InvalidInputError: ``state`` is not a ``KinematicState``, ``dt`` not
                finite and > 0.
        """
        state = _check_state(state)
        try:
            step = float(dt)
        except (TypeError, ValueError):
            step = math.nan
        if not (math.isfinite(step) and step > 0.0):
            raise InvalidInputError("dt", f"expected a finite dt > 0 [s], got {dt!r}")
        task, length = self.task, self.characteristic_length
        detection = self.activation.detection_distance
        if clear_of(state, task, length, detection):
            return np.zeros((0, len(state.columns))), np.zeros(0), ()
        c, w = _columns(state)
        jacobian = c.T if task == "position" else np.concatenate([c.T, length * w.T])
        u, s, wt = np.linalg.svd(jacobian, full_matrices=False)
        which = np.flatnonzero(s < detection)[::-1]  # smallest first
        if not which.size:
            return np.zeros((0, len(state.columns))), np.zeros(0), ()
        gradients = _gradients(c, w, u[:, which], wt[which], length)
        # never a push: below sigma_s the row only forbids going deeper
        offsets = np.array(
            [min(self.activation.offset(float(s[i]), step), 0.0) for i in which]
        )
        return gradients, offsets, self._labels[: which.size]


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
