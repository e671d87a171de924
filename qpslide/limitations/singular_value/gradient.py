r"""The singular values of the task Jacobian and their exact gradients.

For a simple singular value :math:`\sigma = u^T J w`, :math:`g_m = \partial\sigma
/ \partial q_m = u^T (\partial J / \partial q_m) w`, computed by running sums in
O(nv) per value (the package's docstring derives the sums).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from qpslide.kinematics import KinematicState
from qpslide.limitations.singular_value.task_jacobian import (
    DEFAULT_CHARACTERISTIC_LENGTH,
    _check_state,
    _check_task,
    _columns,
    task_jacobian,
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
