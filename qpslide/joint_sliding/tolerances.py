r"""The joint-space call's tolerances, relative to the velocity scale ``s``.

What each one decides is said beside it; the contract they serve (every row met
to :data:`~qpslide.sliding.FEAS_RTOL` ``s``) is in :mod:`qpslide.joint_sliding`.
"""

from __future__ import annotations

from qpslide.methods import active_set
from qpslide.sliding import ACTIVE_RTOL, FEAS_RTOL

#: Largest relative KKT residual the certificate accepts (both levels).
KKT_RTOL = 1e-8
#: Level 2 ignores rows whose null-space part :math:`\|V_2^T \hat g_i\|` is
#: below this (with :math:`|z| \le` MAX_ANSWER they move by < 1e-9 s).
NULL_ROW_MIN = 1e-14
#: Face multipliers of a polished answer below ``-`` this (relative) are negative.
FACE_DUAL_RTOL = 1e-9
#: Tightness thresholds (scaled) tried in turn to find a QP answer's face.
POLISH_TIGHT = (1e-12, 1e-10, 1e-9, ACTIVE_RTOL)
#: A polished point violating no row by more than this (scaled) is taken at once.
POLISH_CLEAN = 1e-12
#: A polished point's KKT residual on its face, relative, that is rounding.
POLISH_KKT = 1e-12
#: The longest move of a polish after the active-set method's own iterations.
MOVE = active_set.POLISH_MOVE_RTOL
#: Level-1 multipliers above this (relative) pin their rows at level 2.
PIN_RTOL = 1e-9
#: Singular values of the pinned rows' null-space parts below this are 0 (the
#: rows are unit: absolute; a row in the range of J^T has a null-space part of
#: rounding size, 4e-16 on a Panda pose tick, which a relative cut-off took
#: for a direction and so froze z).
PIN_RANK_MIN = 1e-12
#: Least violations at most this (relative) are rounding: the rows are consistent.
HAIR_RTOL = FEAS_RTOL / 10
#: Face solves allowed to the face search of ``"face"`` per joint (plus 4).
FACE_STEPS_PER_JOINT = 3
#: The last resort, when the face route and the exact method both failed on a
#: relaxed set too thin for them: its relaxed rows lowered by these multiples
#: of the feasibility tolerance more (in turn), and searched again. The least
#: violation is then exceeded by at most 1e-6 s, on rows that ask for motion
#: only (never a row that keeps the arm from approaching); the answer is the
#: exact one of those offsets (result.relaxation says them).
THICKEN = (0.25, 1000.0)
#: Offsets below ``-FAR`` (scaled) are clipped there (no overflow; never binding).
FAR = 1e200

__all__ = [
    "FACE_DUAL_RTOL",
    "FACE_STEPS_PER_JOINT",
    "FAR",
    "HAIR_RTOL",
    "KKT_RTOL",
    "MOVE",
    "NULL_ROW_MIN",
    "PIN_RANK_MIN",
    "PIN_RTOL",
    "POLISH_CLEAN",
    "POLISH_KKT",
    "POLISH_TIGHT",
    "THICKEN",
]
