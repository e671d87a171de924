r"""The task Jacobian of the singular-value limitation, and its exact derivative.

``task="position"``: :math:`J = J_p` (3 x nv); ``task="pose"``: :math:`(J_p;
L\,J_\omega)` (6 x nv), from the masked columns :math:`c_k = \mu_k (v_k +
\omega_k \times p)` and :math:`\bar\omega_k = \mu_k \omega_k` of the kinematics
step [m/rad] (the package's docstring derives :math:`\partial J / \partial q`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from qpslide.errors import InvalidInputError
from qpslide.kinematics import KinematicState

TASKS = ("position", "pose")
DEFAULT_CHARACTERISTIC_LENGTH = 0.1
"""L [m]: 1 rad/s of the end-effector weighs like 0.1 m/s (pose task)."""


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
