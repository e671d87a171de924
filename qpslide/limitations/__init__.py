r"""Limitations: everything the robot must respect, as end-effector half-spaces.

The contract every limitation shares
------------------------------------
A limitation reads what the kinematics and proximity steps produced for one
control tick (a :class:`TickInput`) and turns it into rows of end-effector
velocities

.. math::  a_i^T v \ge b_i, \qquad v \in \mathbb{R}^3 \ [\mathrm{m/s}],

``v`` being the velocity of the end-effector reference point expressed in the
robot's base frame (z up). It returns them as :class:`Rows`: the normals
:math:`a_i` (shape (m, 3)), the offsets :math:`b_i` (shape (m,)) and **one label
per row** naming the limitation, e.g. ``"obstacle box0 @ link_3"``,
``"zone floor @ link_6"``, ``"self link_1/link_3"``, ``"joint 2 lower limit"``,
``"elbow singularity"``, ``"shoulder singularity"``.

* Every row is a *first-order* statement about the next tick: the rate of change
  of some scalar clearance (a distance [m], an angle [rad]) is a linear function
  of ``v`` through :math:`J^{-1}`, the inverse of the 3×3 end-effector Jacobian.
  Only that Jacobian is ever inverted; the caller passes :math:`J^{-1}` in the
  :class:`TickInput` and guarantees it is well conditioned (the singularity
  limitations exist to keep it so).
* The scale of a row is free (the solver normalises rows); its sign is not:
  :math:`a^T v > b` is the allowed side.
* ``b = 0``: no velocity toward the limitation; ``b < 0``: approach at a bounded
  rate; ``b > 0``: move away (recovering from a violation). Positive offsets can
  make rows inconsistent; the controller then answers the least-violating
  velocity.
* A row whose normal vanishes (``|a| <= ZERO_NORMAL``, e.g. a point of the
  fixed base, which no velocity can move) is not returned. If its offset was
  positive the violation cannot be corrected by any velocity: its label is put in
  :attr:`Rows.unavoidable` so that the caller can report it. A normal with a
  NaN is not a vanishing one, nor is a zero normal whose offset is NaN or
  infinite: such a row is kept, and building the problem
  (:meth:`Rows.halfspaces`) raises :class:`~qpslide.errors.InvalidInputError`.
* A limitation never mutates its input, keeps no state between ticks, and does
  not call the kinematics or the proximity step itself.

Limitations provided: :class:`~qpslide.limitations.contact.ContactLimitation`
(obstacles, zones, self-collision), :class:`~qpslide.limitations.joint_limits.
JointLimits`, :class:`~qpslide.limitations.singularity.ElbowSingularity`,
:class:`~qpslide.limitations.singularity.ShoulderSingularity`; the offsets come
from :class:`~qpslide.limitations.activation.Activation`.

The package, one module a concept:

* :mod:`~qpslide.limitations.tick_input` - :class:`TickInput`, what a limitation
  reads;
* :mod:`~qpslide.limitations.rows` - :class:`Rows`, what it returns;
* :mod:`~qpslide.limitations.contract` - :class:`Limitation`, the interface;
* one module a limitation, and :mod:`~qpslide.limitations.activation`.
"""

from qpslide.limitations.contract import Limitation
from qpslide.limitations.rows import ZERO_NORMAL, Rows
from qpslide.limitations.tick_input import TickInput

__all__ = ["ZERO_NORMAL", "Limitation", "Rows", "TickInput"]
