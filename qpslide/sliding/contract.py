r"""The tolerance contract of every 3-D answer, and the gate that holds it.

Every row is measured in its own units, on the unit row :math:`\hat a_i =
a_i/\|a_i\|`, :math:`\hat b_i = b_i/\|a_i\|` [m/s for end-effector rows], and
no answer leaves with :math:`\hat a_i^T v_m - \hat b_i < -\mathtt{FEAS\_RTOL}\,s`,
:math:`s = \max(\|v_u\|, \max_i \max(\hat b_i, 0))` (see
:mod:`qpslide.sliding`).
"""

from __future__ import annotations

import math

import numpy as np

from qpslide.errors import SolverFailedError

#: Largest violation of a unit row an answer may have, relative to the scale.
FEAS_RTOL = 1e-9
#: Slack under which a row counts as tight (active), relative to the scale.
ACTIVE_RTOL = 1e-7
#: Largest distance of a certified QP answer to the optimum, relative to the scale.
ACCURACY_RTOL = 1e-7
#: Largest accepted scale max(|v_u|, |b_i|): the solvers square it, divided by
#: PARALLEL = 1e-12 for nearly parallel rows, and (1e140 / 1e-12)^2 is finite.
MAX_SCALE = 1e140
#: Rows with a unit offset below ``-IRRELEVANT`` times the scale cannot bind
#: when the offsets are <= 0 (``|v_m| <= |v_u|``): they are set aside, and the
#: answer is checked on them (:func:`_solve_relevant`).
IRRELEVANT = 2.0
#: Below this scale, whose square could underflow, the problem is solved
#: multiplied by a power of two (exactly).
MIN_SCALE = 1e-140
#: Longest answer accepted, relative to the scale s: the slacks of an answer of
#: length L are computed with a rounding error of a few eps L, which must stay
#: below FEAS_RTOL s (eps 1e5 s ~ 2e-11 s). Only nearly opposite rows with
#: positive offsets ask for such answers.
MAX_ANSWER = 1e5
#: Rows relaxed by more than this (relative) in phase 1 are the conflicting ones;
#: phase 1's regularisation relaxes consistent rows by ~1e-10 relative at most.
CONFLICT_RTOL = 1e-7


def check_length(velocity: np.ndarray, scale: float, route: str) -> None:
    """Refuse an answer longer than ``MAX_ANSWER * scale`` (see :data:`MAX_ANSWER`).

    Args:
        velocity: The answer, shape (n,).
        scale: The problem's velocity scale ``s``.
        route: The method or backend that answered (named in the error).

    Raises:
        SolverFailedError: ``|v_m| > MAX_ANSWER * s`` (or NaN).
    """
    length = math.hypot(*velocity.tolist())
    if not length <= MAX_ANSWER * scale:
        raise SolverFailedError(
            str(route),
            f"the answer is {length / scale:.3g} times the problem's velocity scale "
            f"(> {MAX_ANSWER:.0e}): nearly opposite rows with positive offsets ask "
            "for it, and its rows cannot be checked to the tolerance contract in "
            "floating point; lower the positive offsets",
        )


def gate(slack: np.ndarray, tol: float, route: str) -> None:
    """The gate: nothing that violates a row by more than ``tol`` leaves.

    ``not slack >= -tol`` so that NaN slacks fail it too.

    Args:
        slack: The answer's slacks on the unit rows, shape (m,).
        tol: ``FEAS_RTOL * s``.
        route: The method or backend that answered (named in the error).

    Raises:
        SolverFailedError: A slack below ``-tol`` (or NaN).
    """
    if not slack.min() >= -tol:
        raise SolverFailedError(
            str(route), f"answer violates a row by {-slack.min():.3g}"
        )
