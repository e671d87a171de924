r"""The singular-value limitation: one row per singular value below the band.

:math:`g_i^T \dot q \ge \min(b(\sigma_i), 0)` over joint velocities, returned
over the solve's variable :math:`u` as :math:`(M^T g_i)^T u` (the package's
docstring).
"""

from __future__ import annotations

import math

import numpy as np

from qpslide.errors import InvalidInputError
from qpslide.kinematics import KinematicState
from qpslide.limitations import Rows, TickInput
from qpslide.limitations.activation import Activation
from qpslide.limitations.singular_value.clearance import clear_of
from qpslide.limitations.singular_value.gradient import _gradients
from qpslide.limitations.singular_value.task_jacobian import (
    DEFAULT_CHARACTERISTIC_LENGTH,
    _check_state,
    _check_task,
    _columns,
)

LABEL = "singular value"
POSE_LABEL = LABEL + " (pose)"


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
