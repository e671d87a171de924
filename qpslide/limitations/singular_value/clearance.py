r"""Whether every singular value is above a bound, without an SVD (the common tick).

:math:`\sigma_r > \beta` iff :math:`G - \beta^2 I` is positive definite
(:math:`G = J J^T`, or :math:`J^T J` if J is tall), tested by a Cholesky
factorisation with a margin far above its rounding.
"""

from __future__ import annotations

import math
from operator import mul

import numpy as np

from qpslide.kinematics import KinematicState
from qpslide.limitations.singular_value.task_jacobian import _task_rows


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
    # Two forms of one test, each where it is the faster (measured with a fresh
    # kinematics per call, interleaved): the position task's 3 x 3 on Python
    # floats takes 6.0-7.6 us on jaco3, jaco6, ur5 and panda against 11-14 us by
    # LAPACK (40-50 % of the call); the pose task's 6 x 6: LAPACK's Cholesky
    # beats Python's (16 -> 10 us).
    if task == "pose":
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
