r"""Half-spaces of velocities: what every limitation feeds and every solver reads.

A set of ``m`` limitations on a velocity :math:`v \in \mathbb{R}^n` is

.. math::  A v \ge b, \qquad A \in \mathbb{R}^{m \times n},\ b \in \mathbb{R}^m,

one row :math:`a_i^T v \ge b_i` per limitation. Row ``i`` forbids the velocities on
the negative side of its plane. ``b = 0`` is the paper's case (no velocity toward a
detected limitation); ``b_i < 0`` lets the robot approach at a bounded rate (velocity
damper); ``b_i > 0`` asks it to move away (recovering from a penetration).

The value is validated once, here, and the rows are normalised once: every solver
works on unit normals :math:`\hat a_i = a_i / \|a_i\|`, :math:`\hat b_i = b_i /
\|a_i\|`, which describe the same set (the answer is invariant to positive row
scaling) and make every tolerance a distance in velocity units.

The package, one module a concept:

* :mod:`~qpslide.halfspaces.problem` - :class:`HalfSpaces`, the validated rows and
  their unit form;
* :mod:`~qpslide.halfspaces.plain_rows` - :func:`plain_unit_rows`, the same unit
  rows of plain input on Python floats (the one-shot call's lane; measured gain in
  its docstring).
"""

from qpslide.checks import as_vector
from qpslide.halfspaces.plain_rows import plain_unit_rows
from qpslide.halfspaces.problem import MIN_NORMAL_NORM, HalfSpaces

__all__ = ["MIN_NORMAL_NORM", "HalfSpaces", "as_vector", "plain_unit_rows"]
