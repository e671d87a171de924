r"""Singularities as limitations, so that :math:`J^{-1}` stays well conditioned.

For the 3-dof JACO (:mod:`qpslide.robots`),
:math:`\det J = -a_2 L_3 \sin\theta_3\,\rho`, with :math:`\rho` the horizontal
coordinate of the end-effector point from joint 1's axis. Two singular sets,
two kinds of limitation (Section V-C of the paper):

Elbow (:class:`ElbowSingularity`), articular. At :math:`\theta_3 = \pi` the upper
arm and the forearm are aligned (arm stretched). The arm must not cross it: it
is treated as a joint limit of joint 3 on the side the arm is on, with clearance
:math:`d = |\theta_3 - \pi|` [rad] and safety distance :math:`d_s` = the margin:

* :math:`\theta_3 < \pi`: :math:`-\dot\theta_3 \ge b(\pi - \theta_3)` (like an
  upper limit at :math:`\pi - d_s`);
* :math:`\theta_3 > \pi`: :math:`\dot\theta_3 \ge b(\theta_3 - \pi)` (lower
  limit at :math:`\pi + d_s`).

Rows built as in :mod:`qpslide.limitations.joint_limits` (eq. 9).
:math:`|\sin\theta_3| \ge \sin d_s` wherever the guarantee holds (see
:mod:`qpslide.limitations.activation`).

Shoulder (:class:`ShoulderSingularity`), Cartesian. At :math:`\rho = 0` the point
is in the vertical plane of joints 1 and 2. The end-effector point :math:`p` must
stay outside the cylinder of radius :math:`r_s` around joint 1's axis (point
:math:`o`, unit direction :math:`u`): with :math:`w = (I - u u^T)(p - o)` and
:math:`n = w / \|w\|` (horizontal radial direction, base frame), the clearance
is :math:`d = \|w\| - r_s` [m], :math:`\dot d = n^T v`, row
:math:`n^T v \ge b(d)`. On the JACO :math:`\|w\| = \sqrt{\rho^2 + 0.0098^2}`, so
:math:`|\rho| \ge \sqrt{(r_s + d_s)^2 - 0.0098^2}` wherever the guarantee holds.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from qpslide.checks import positive
from qpslide.errors import InvalidInputError
from qpslide.kinematics import KinematicState
from qpslide.limitations import Rows, TickInput
from qpslide.limitations.activation import Activation
from qpslide.limitations.joint_limits import angular_row

ELBOW_LABEL = "elbow singularity"
SHOULDER_LABEL = "shoulder singularity"


class ElbowSingularity:
    r"""Keep joint ``joint`` at least ``activation.safety_distance`` from ``angles``.

    Args:
        activation: Angular rule: ``safety_distance`` = margin :math:`d_s`
            [rad] > 0 (the closest allowed :math:`|\theta - \theta_s|`),
            ``detection_distance`` [rad] where the row starts, ``gain`` [rad/s].
        joint: Index of the elbow joint (JACO: 2, joint 3).
        angles: Singular angles :math:`\theta_s` [rad] (JACO:
            ``JACO3_ELBOW_SINGULAR_ANGLES`` = (π,)); the nearest one is used.

    Raises:
        InvalidInputError: Margin 0, bad joint index or no angle.
    """

    def __init__(
        self,
        activation: Activation,
        joint: int = 2,
        angles: Sequence[float] = (math.pi,),
    ) -> None:
        if not activation.safety_distance > 0.0:
            raise InvalidInputError(
                "elbow_margin", "must be > 0 [rad]: J is singular at the angle itself"
            )
        if joint not in (0, 1, 2):
            raise InvalidInputError("joint", f"joint index {joint!r} not in 0, 1, 2")
        self.singular_angles = tuple(float(a) for a in angles)
        if not self.singular_angles or not all(
            math.isfinite(a) for a in self.singular_angles
        ):
            raise InvalidInputError("angles", "expected finite singular angles [rad]")
        self.activation, self.joint = activation, joint

    def rows(self, tick: TickInput) -> Rows:
        """The row of the nearest singular angle within the detection distance."""
        theta = tick.angle_values[self.joint]
        s, d = self.singular_angles[0], abs(theta - self.singular_angles[0])
        for angle in self.singular_angles[1:]:
            if abs(theta - angle) < d:
                s, d = angle, abs(theta - angle)
        if d >= self.activation.detection_distance:
            return Rows.empty()
        sign = 1.0 if theta >= s else -1.0
        a, b, label = angular_row(
            tick, self.joint, sign, self.activation.offset(d, tick.dt), ELBOW_LABEL
        )
        return Rows.build(a[None, :], np.array([b]), [label])


class ShoulderSingularity:
    r"""Keep the end-effector point outside a cylinder around joint 1's axis.

    Args:
        activation: Metric rule: the point's clearance to the cylinder
            :math:`d = \|w\| - r_s` [m] must stay >= ``safety_distance``;
            rows start below ``detection_distance``; ``gain`` [m/s].
        radius: :math:`r_s` [m], >= 0.
        axis_point: A point of joint 1's axis, base frame [m], shape (3,).
        axis_direction: Its direction, shape (3,) (normalised here).

    Raises:
        InvalidInputError: Non-finite values, negative radius, zero direction.
    """

    def __init__(
        self,
        activation: Activation,
        radius: float,
        axis_point: Sequence[float],
        axis_direction: Sequence[float],
    ) -> None:
        r = positive("shoulder_radius", radius, "m", zero_ok=True)
        o = np.asarray(axis_point, dtype=float).reshape(-1)
        u = np.asarray(axis_direction, dtype=float).reshape(-1)
        if o.shape != (3,) or u.shape != (3,) or not np.isfinite([*o, *u]).all():
            raise InvalidInputError("axis", "expected finite 3-vectors for the axis")
        norm = float(np.linalg.norm(u))
        if norm < 1e-12:
            raise InvalidInputError("axis_direction", "must not be zero")
        self.activation, self.radius = activation, r
        self.axis_point, self.axis_direction = o, u / norm
        self._u = tuple(self.axis_direction.tolist())
        self._o = tuple(o.tolist())

    def clearance(self, point: np.ndarray) -> tuple[float, tuple[float, float, float]]:
        """``(d, n)``: clearance [m] of ``point`` to the cylinder, radial unit n.

        ``n = (0, 0, 0)`` when the point is on the axis (no radial direction).
        """
        if type(point) is tuple and len(point) == 3:
            x, y, z = point
        else:
            x, y, z = np.asarray(point, dtype=float).reshape(3).tolist()
        ox, oy, oz = self._o
        x, y, z = x - ox, y - oy, z - oz
        ux, uy, uz = self._u
        along = x * ux + y * uy + z * uz
        x, y, z = x - along * ux, y - along * uy, z - along * uz
        dist = math.sqrt(x * x + y * y + z * z)
        if dist == 0.0:
            return -self.radius, (0.0, 0.0, 0.0)
        return dist - self.radius, (x / dist, y / dist, z / dist)

    def rows(self, tick: TickInput) -> Rows:
        r"""The row :math:`n^T v \ge b(d)` when the point is within detection.

        On the axis itself (impossible on the JACO, whose point is 9.8 mm off
        it) there is no direction: the row is reported in ``Rows.unavoidable``.
        """
        state = tick.state
        d, n = self.clearance(
            state.ee_point if isinstance(state, KinematicState) else state.ee_position
        )
        if d >= self.activation.detection_distance:
            return Rows.empty()
        b = self.activation.offset(d, tick.dt)
        if tick.joint_space:  # n^T v = n^T J q̇: the row over q̇ is J^T n
            jacobian = tick.jacobian[:3]
            n = tuple((np.asarray(n) @ jacobian).tolist())
        return Rows.build(np.array([n]), np.array([b]), (SHOULDER_LABEL,))


__all__ = [
    "ELBOW_LABEL",
    "SHOULDER_LABEL",
    "ElbowSingularity",
    "ShoulderSingularity",
]
