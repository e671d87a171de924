r"""The task: what the user commands of the end-effector, and how it is measured.

Two tasks, both in the robot's base frame (z up):

* ``"position"``: the linear velocity :math:`v` (3,) [m/s] of the end-effector
  reference point; the hand's orientation is free. Task Jacobian
  :math:`J = J_v` (3, nv) [m/rad], ``KinematicState.ee_jacobian``.
* ``"pose"``: the twist :math:`(v, \omega)` (6,) = (linear [m/s] of the
  reference point, angular [rad/s]). Task Jacobian :math:`J = [J_v; J_\omega]`
  (6, nv), rows in that order.

The metric. A twist mixes metres and radians; the distance between two of them
is measured with a characteristic length :math:`L` [m],

.. math::  \|(v, \omega)\|_W^2 = \|v\|^2 + L^2 \|\omega\|^2,
           \qquad W = \mathrm{diag}(1, 1, 1, L^2, L^2, L^2),

i.e. a rotation at :math:`\omega` counts as much as the speed :math:`L
\|\omega\|` of a point :math:`L` from the axis (default :math:`L` = 0.1 m, about
the hand's size). For ``"position"`` :math:`W = I_3`. The sliding velocity is
the task velocity closest to the user's in this metric among those the arm can
reach without breaking a limitation, :math:`v_m = \arg\min \|J \dot q -
v_u\|_W` s.t. :math:`G \dot q \ge h` (:mod:`qpslide.controller`).

The user's command is clamped to ``max_speed`` in the same metric: a twist is
scaled down as a whole when :math:`\|v_u\|_W` exceeds it (a pure rotation may
then reach ``max_speed / L`` rad/s).
"""

from __future__ import annotations

import math

import numpy as np

from qpslide.errors import InvalidInputError
from qpslide.halfspaces import as_vector
from qpslide.kinematics import KinematicState

#: The tasks a controller drives.
TASKS = ("position", "pose")
#: Default characteristic length :math:`L` [m] of the ``"pose"`` metric.
CHARACTERISTIC_LENGTH = 0.1
#: The accepted range of :math:`L` [m].
LENGTHS = (1e-3, 10.0)


class Task:
    r"""A task and its metric (module docstring).

    Args:
        kind: ``"position"`` or ``"pose"``.
        characteristic_length: :math:`L` [m] in :data:`LENGTHS` (``"pose"``
            only; ignored by ``"position"``).

    Attributes:
        kind: As above.
        size: k, 3 or 6: the length of a task velocity.
        length: :math:`L` [m].
        weights: The diagonal of :math:`W`, k floats.

    Raises:
        InvalidInputError: An unknown ``kind``; :math:`L` not finite and > 0.
    """

    __slots__ = ("kind", "length", "size", "weights")

    def __init__(
        self,
        kind: str = "position",
        characteristic_length: float = CHARACTERISTIC_LENGTH,
    ) -> None:
        if kind not in TASKS:
            raise InvalidInputError(
                "task", f"unknown task {kind!r}; choose one of {TASKS}"
            )
        if isinstance(characteristic_length, (bool, str, bytes)):
            length = math.nan
        else:
            try:
                length = float(characteristic_length)
            except (TypeError, ValueError):
                length = math.nan
        if not LENGTHS[0] <= length <= LENGTHS[1]:
            raise InvalidInputError(
                "characteristic_length",
                f"expected a length in [{LENGTHS[0]:g}, {LENGTHS[1]:g}] m (about "
                f"the hand's size), got {characteristic_length!r}",
            )
        self.kind, self.length = kind, length
        self.size = 3 if kind == "position" else 6
        self.weights = (1.0,) * 3 + ((length * length,) * 3 if self.size == 6 else ())

    def check(self, v_user: object) -> np.ndarray:
        """``v_user`` as a float array of shape (k,).

        Raises:
            InvalidInputError: Not k finite numbers.
        """
        return as_vector(v_user, "v_user", self.size)

    def norm(self, velocity: np.ndarray) -> float:
        r""":math:`\|v\|_W` of a task velocity, shape (k,)."""
        values = velocity.tolist()
        if self.size == 3:
            return math.hypot(*values)
        return math.hypot(*values[:3], *(self.length * w for w in values[3:]))

    def clamp(self, v_user: np.ndarray, max_speed: float) -> tuple[np.ndarray, bool]:
        """``v_user`` scaled to ``max_speed`` in the metric, and whether it was.

        In its own direction, also when its norm overflows (entries near the
        floats' largest, 1.8e308): ``[1.7e308, 1.7e308, 0]`` becomes
        ``max_speed * [1, 1, 0] / sqrt(2)``, not zero.
        """
        speed = self.norm(v_user)
        if speed <= max_speed:
            return v_user, False
        if speed == math.inf:  # finite entries whose norm overflows: in units of
            v_user = v_user / float(np.abs(v_user).max())  # the largest entry
            speed = self.norm(v_user)
        return v_user * (max_speed / speed), True

    def jacobian(self, state: KinematicState) -> np.ndarray:
        """The task Jacobian at ``state``, shape (k, nv), base frame.

        Rows: the end-effector point's linear Jacobian [m/rad], then (pose)
        its angular Jacobian [rad/rad].
        """
        if self.size == 3:
            return state.ee_jacobian
        return np.concatenate((state.ee_jacobian, state.ee_angular_jacobian))

    def __repr__(self) -> str:
        if self.size == 3:
            return "Task('position')"
        return f"Task('pose', characteristic_length={self.length!r})"


__all__ = ["CHARACTERISTIC_LENGTH", "TASKS", "Task"]
