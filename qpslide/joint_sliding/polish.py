r"""A QP backend's answer made the exact optimum on its face, or refused.

:func:`_check_raw` refuses an answer that is not finite or violates a row grossly;
:func:`_polished` solves the KKT equalities of the answer's face again (or
finishes by the exact active-set method). Both raise :class:`_RejectedError`,
which the caller answers by the exact route.
"""

from __future__ import annotations

import numpy as np

from qpslide.joint_sliding.coordinates import _gradient_size
from qpslide.joint_sliding.tolerances import (
    FACE_DUAL_RTOL,
    MOVE,
    POLISH_CLEAN,
    POLISH_KKT,
    POLISH_TIGHT,
)
from qpslide.methods import active_set
from qpslide.methods.active_set import nnls, norm
from qpslide.sliding import ACTIVE_RTOL, FEAS_RTOL


class _RejectedError(Exception):
    """A QP route's answer was refused (the message says why)."""


def _check_raw(
    A: np.ndarray, b: np.ndarray, raw: np.ndarray, level: str, size_x: float
) -> None:
    """Refuse a backend's answer that is not finite or violates a row grossly.

    Polishing corrects an answer near its face; one that violates a row by
    more than ``ACTIVE_RTOL * size_x`` is wrong, whatever its face gives.
    """
    if raw.shape != (A.shape[1],) or not np.isfinite(raw).all():
        raise _RejectedError(f"{level}: no finite answer")
    if b.size:
        violation = float(-(A @ raw - b).min())
        if not violation <= ACTIVE_RTOL * size_x:
            raise _RejectedError(
                f"{level}: the backend's answer violates a row by "
                f"{violation:.3g} (scaled)"
            )


def _polished(  # type: ignore[no-untyped-def]
    D, c, A, b, raw, level, size_x=1.0
) -> tuple[np.ndarray, list[int], np.ndarray]:
    """A backend's ``raw`` answer made the exact optimum, or :class:`_RejectedError`.

    First on its own face: the support of the NNLS multipliers of the rows
    tight at ``raw`` (linearly independent), for the tightness thresholds of
    :data:`POLISH_TIGHT` in turn (a wide threshold can take in a row that is
    only nearly tight, a nearly parallel row 1e-9 off, whose face is then the
    wrong one). A polished point is taken when its face multipliers are >= 0,
    its KKT residual on the face is at rounding level (:data:`POLISH_KKT`) and
    it violates no row by more than :data:`POLISH_CLEAN`: it is then the
    optimum. Otherwise (an iterative backend's answer too far from its face
    to tell which it is: DAQP's proximal iterations on a singular Hessian
    stop ~1e-5 away, measured) the exact active-set method finishes from
    ``raw`` (:func:`qpslide.methods.active_set.minimise`, then its polish).
    Thresholds are relative to ``size_x``, the size of the variable (1 at
    level 1, in its own scale; level 2's ``|z_p|`` may be larger).

    Returns:
        ``(x, face, multipliers)``: the optimum, the independent rows it was
        solved on and their multipliers.
    """
    slack = A @ raw - b
    gradient = D.T @ (D @ raw - c)
    size = _gradient_size(D, c, raw, size_x)
    faces: set[tuple[int, ...]] = set()
    for threshold in POLISH_TIGHT:
        tight = np.flatnonzero(slack <= threshold * size_x)
        lam = nnls(A[tight].T, gradient / size)
        face = tuple(tight[lam > 0].tolist())
        if face in faces:
            continue
        faces.add(face)
        x, mu = active_set.polish(D, c, A, b, list(face), raw)
        if mu.size and not mu.min() >= -FACE_DUAL_RTOL * size:
            continue
        residual = D.T @ (D @ x - c) - A[list(face)].T @ mu
        violation = float(max(0.0, -(A @ x - b).min())) if b.size else 0.0
        if violation <= POLISH_CLEAN * size_x and norm(residual) <= POLISH_KKT * size:
            return x, list(face), mu
    try:
        x, working = active_set.minimise(D, c, A, b, raw)
    except active_set.ActiveSetError as err:
        raise _RejectedError(f"{level}: no face certified, then {err}") from None
    x, mu = active_set.polish(D, c, A, b, working, x, MOVE)
    if b.size and not (A @ x - b).min() >= -FEAS_RTOL * size_x:
        raise _RejectedError(f"{level}: the refined answer violates a row")
    return x, working, mu
