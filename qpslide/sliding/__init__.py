r"""The public sliding call: the allowed velocity closest to the user's.

.. math::  v_m = \arg\min_v \|v - v_u\|^2 \quad \text{s.t.} \quad A v \ge b

Methods:
* ``"enumeration"`` (default): exact closed form in R^2 and R^3
  (:mod:`qpslide.methods.enumeration`, proof in its docstring).
* ``"qp"``: a QP backend, any dimension (:mod:`qpslide.methods.qp`); every answer
  is certified (:mod:`qpslide.methods.certificate`). A failed or rejected solve is
  replaced by the exact enumeration when ``fallback=True`` and ``n`` is 2 or 3
  (``result.fallback`` says so); otherwise :class:`~qpslide.errors.SolverFailedError`.
* ``"paper"``: the paper's literal rule (:mod:`qpslide.methods.paper`), ``b = 0``
  only; feasible, but not the projection (can be faster than the user asked).

The same problem in any dimension is :class:`~qpslide.joint_problem.JointProblem`
(this one is its case :math:`J = I`, :meth:`JointProblem.of_rows
<qpslide.joint_problem.JointProblem.of_rows>`): :func:`solve` hands one to
:func:`~qpslide.joint_sliding.solve_joint`, which hands a task-space problem in
R^2 or R^3 back here (its ``method="enumeration"``, the default there).

The tolerance contract. Every row is measured in its own units, as the signed
distance of the answer to its plane, :math:`(\hat a_i^T v - \hat b_i)` on the unit
row :math:`\hat a_i = a_i/\|a_i\|`, :math:`\hat b_i = b_i/\|a_i\|` [m/s for
end-effector rows], and every answer of every method and backend satisfies

.. math::  \hat a_i^T v_m - \hat b_i \ \ge\ -\,\mathtt{FEAS\_RTOL}\ s
           \quad \text{for every row } i, \qquad
           s = \max\big(\|v_u\|,\ \max_i \max(\hat b_i, 0)\big),

:data:`FEAS_RTOL` = 1e-9: ``s`` is the velocity scale of the problem, the user's
speed or the largest speed a row demands (a positive offset is met only by moving
at least that fast). No other row enters it: a row with a tiny normal or a huge
negative offset changes nobody's tolerance. That gate is applied to every answer
before it is returned; an answer that fails it raises
:class:`~qpslide.errors.SolverFailedError`, whatever the backend reported.

Rows that cannot bind are handled on purpose: a row with :math:`\hat b_i <
-2 s` (:data:`IRRELEVANT`) is met with a margin by every velocity the answer can
be when the offsets are :math:`\le 0`; it is set aside before solving (so that no
solver sees its huge offset), and the answer is checked on it, then kept only if
it meets it strictly, else the whole set is solved (:func:`_solve_relevant`).

A scale of :data:`MAX_SCALE` (1e140) or more is refused (the solvers square it);
one below :data:`MIN_SCALE` (1e-140), whose squares would underflow, is solved
multiplied by a power of two, exactly.

Infeasible sets (possible only when some :math:`b_i > 0`) raise
:class:`~qpslide.errors.InfeasibleLimitationsError` naming the conflicting rows, or,
with ``on_infeasible="least_violation"``, relax each row's offset by the least
amount that makes the rows consistent (:mod:`qpslide.methods.least_violation`) and
answer the relaxed problem; ``result.relaxation`` reports the amounts.

The package, one module a concept:

* :mod:`~qpslide.sliding.general` - :func:`slide` and :func:`solve`, the general
  path;
* :mod:`~qpslide.sliding.floats` - the same calls on Python floats for small
  problems (measured gain in its docstring);
* :mod:`~qpslide.sliding.answers` - one method's answer to a checked problem;
* :mod:`~qpslide.sliding.contract` - the tolerances above and the gate;
* :mod:`~qpslide.sliding.options` - the methods and options, checked.
"""

from qpslide.sliding.contract import (
    ACCURACY_RTOL,
    ACTIVE_RTOL,
    CONFLICT_RTOL,
    FEAS_RTOL,
    IRRELEVANT,
    MAX_ANSWER,
    MAX_SCALE,
    MIN_SCALE,
)
from qpslide.sliding.floats import FAST_MAX_ROWS
from qpslide.sliding.general import slide, solve
from qpslide.sliding.options import (
    DEFAULT_SOLVER,
    METHODS,
    ON_INFEASIBLE,
    check_options,
)

__all__ = [
    "ACCURACY_RTOL",
    "ACTIVE_RTOL",
    "CONFLICT_RTOL",
    "DEFAULT_SOLVER",
    "FAST_MAX_ROWS",
    "FEAS_RTOL",
    "IRRELEVANT",
    "MAX_ANSWER",
    "MAX_SCALE",
    "METHODS",
    "MIN_SCALE",
    "ON_INFEASIBLE",
    "check_options",
    "slide",
    "solve",
]
