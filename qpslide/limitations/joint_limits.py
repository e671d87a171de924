r"""Joint position limits as end-effector rows (eq. 9 of the paper).

With the 3×3 end-effector Jacobian :math:`J = [c_0\ c_1\ c_2]` (columns
:math:`c_k` [m/rad], base frame) the joint velocities of an end-effector
velocity :math:`v` [m/s] are :math:`\dot\theta = J^{-1} v`, and row k of
:math:`J^{-1}` is

.. math::  r_k^T = \frac{(c_i \times c_j)^T}{\det J}, \qquad (k, i, j) \in
           \{(0, 1, 2), (1, 2, 0), (2, 0, 1)\}.

Locking joint k leaves the end-effector the plane spanned by :math:`c_i, c_j`
(the paper's eq. 9, :math:`n_f = c_i \times c_j`); *which side* of that plane
moves the joint up depends on the sign of :math:`\det J` (it flips between
elbow-up and elbow-down). This module uses the normal

.. math::  \hat r_k = \operatorname{sign}(\det J)\,(c_i \times c_j)
           = |\det J|\, r_k,

a positive multiple of :math:`r_k` on both sides of :math:`\det J = 0`, so that
:math:`\hat r_k^T v = |\det J|\,\dot\theta_k` (:func:`locked_joint_normal`).

For a joint at angle :math:`\theta_k` with limits :math:`[l_k, u_k]` [rad]:

* lower clearance :math:`d = \theta_k - l_k < d_i`: row
  :math:`\hat r_k^T v \ge |\det J|\, b(d)`, i.e. :math:`\dot\theta_k \ge b(d)`;
* upper clearance :math:`d = u_k - \theta_k < d_i`: row
  :math:`-\hat r_k^T v \ge |\det J|\, b(d)`, i.e. :math:`-\dot\theta_k \ge b(d)`,

with :math:`b` from an angular :class:`~qpslide.limitations.activation.
Activation` (:math:`d_i` = the margin [rad], :math:`d_s` usually 0, gain
[rad/s]). ``"paper"``: the joint stops moving toward the limit once within the
margin; ``"damper"``: it may approach at most at :math:`\xi (d - d_s)/(d_i -
d_s)` and never crosses :math:`d_s` in one tick. A joint angle is linear in
:math:`\dot\theta` over a tick, so these hold exactly, not only to first order.
Continuous joints (infinite limits) give no rows.

In joint space (any number of joints, ``TickInput.joint_space``) the same rows
are simply :math:`\pm \dot q_k \ge b(d)`: no Jacobian is inverted.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from qpslide.errors import InvalidInputError
from qpslide.limitations import Rows, TickInput
from qpslide.limitations.activation import Activation
from qpslide.robot import Robot

_NEXT = ((1, 2), (2, 0), (0, 1))


def locked_joint_normal(jacobian: np.ndarray, k: int) -> np.ndarray:
    r"""``sign(det J) (c_i × c_j)``: a positive multiple of row k of :math:`J^{-1}`.

    Args:
        jacobian: End-effector Jacobian :math:`J`, shape (3, 3) [m/rad].
        k: Joint index, 0, 1 or 2.

    Returns:
        :math:`|\det J|\, r_k` [m²], shape (3,); zero if :math:`\det J = 0`.
    """
    i, j = _NEXT[k]
    (ax, bx, cx), (ay, by, cy), (az, bz, cz) = np.asarray(jacobian).tolist()
    cols = ((ax, ay, az), (bx, by, bz), (cx, cy, cz))
    (x1, y1, z1), (x2, y2, z2) = cols[i], cols[j]
    n = (y1 * z2 - z1 * y2, z1 * x2 - x1 * z2, x1 * y2 - y1 * x2)
    ck = cols[k]
    det = ck[0] * n[0] + ck[1] * n[1] + ck[2] * n[2]  # c_k . (c_i x c_j) = det J
    s = math.copysign(1.0, det) if det != 0.0 else 0.0
    return np.array((s * n[0], s * n[1], s * n[2]))


def angular_row(
    tick: TickInput, k: int, sign: float, offset: float, label: str
) -> tuple[np.ndarray, float, str]:
    r"""The row :math:`s\,\dot\theta_k \ge b` in the tick's velocity coordinates.

    In joint space (``tick.joint_space``) it is :math:`s\, e_k^T \dot q \ge
    b`; in end-effector velocities (3 joints) :math:`s\,|\det J|\, r_k^T v
    \ge |\det J|\, b` (eq. 9, scaled by :math:`|\det J|`).

    Args:
        tick: The tick (its Jacobian and determinant are used).
        k: Joint index.
        sign: :math:`s`, +1 (a lower bound on the joint rate) or -1 (upper).
        offset: :math:`b` [rad/s].
        label: The row's label.

    Returns:
        ``(a, b, label)`` with ``a`` shape (nv,) [1] and ``b`` [rad/s] in
        joint space; ``a`` shape (3,) [m²] and ``b`` [m³/s] in end-effector
        velocities.
    """
    if tick.joint_space:
        normal = np.zeros(len(tick.angle_values))
        normal[k] = sign
        return normal, offset, label
    normal = locked_joint_normal(tick.jacobian, k)
    return sign * normal, abs(tick.det_jacobian) * offset, label


class JointLimits:
    """Rows keeping each bounded joint inside its limits.

    Args:
        robot: The robot (its ``lower``/``upper`` limits [rad] are used).
        activation: Angular offset rule: ``detection_distance`` = margin [rad]
            within which a limit is active, ``safety_distance`` [rad] (usually
            0), ``gain`` [rad/s].
        joints: Joint indices to watch; ``None``: every joint with finite limits.

    Raises:
        InvalidInputError: A bad joint index.
    """

    def __init__(
        self,
        robot: Robot,
        activation: Activation,
        joints: Sequence[int] | None = None,
    ) -> None:
        lower, upper = robot.lower.tolist(), robot.upper.tolist()
        nv = robot.nv
        if joints is None:
            joints = [k for k in range(nv) if math.isfinite(lower[k] + upper[k])]
        for k in joints:
            if isinstance(k, bool) or k not in range(nv):
                raise InvalidInputError(
                    "joints", f"joint index {k!r} not in 0 .. {nv - 1}"
                )
        self.activation = activation
        self._watch = [
            (k, lower[k], upper[k])
            for k in joints
            if math.isfinite(lower[k]) or math.isfinite(upper[k])
        ]

    def rows(self, tick: TickInput) -> Rows:
        """Rows of the limits within the margin (module docstring)."""
        act, dt = self.activation, tick.dt
        d_i = act.detection_distance
        angles = tick.angle_values
        out = []
        for k, lo, hi in self._watch:
            theta = angles[k]
            if theta - lo < d_i:
                out.append(
                    angular_row(
                        tick,
                        k,
                        1.0,
                        act.offset(theta - lo, dt),
                        f"joint {k + 1} lower limit",
                    )
                )
            if hi - theta < d_i:
                out.append(
                    angular_row(
                        tick,
                        k,
                        -1.0,
                        act.offset(hi - theta, dt),
                        f"joint {k + 1} upper limit",
                    )
                )
        if not out:
            return Rows.empty()
        return Rows.build(
            np.array([r[0] for r in out]),
            np.array([r[1] for r in out]),
            [r[2] for r in out],
        )


__all__ = ["JointLimits", "angular_row", "locked_joint_normal"]
