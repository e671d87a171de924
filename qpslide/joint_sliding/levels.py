r"""Both levels of the lexicographic problem, by the active-set method or a QP backend.

Level 1 (:math:`\min \|\Sigma_1 x - c\|^2` over the rows in :math:`\xi`), then
level 2 (``x`` kept, ``z`` projected onto the rows' null-space parts), each
polished; the rows with a clearly positive level-1 multiplier are equalities of
level 2 (:func:`_pinned`). The coordinates are :mod:`qpslide.joint_sliding`'s.
"""

from __future__ import annotations

import numpy as np

from qpslide.joint_sliding.coordinates import _gradient_size, _Scaled
from qpslide.joint_sliding.polish import _check_raw, _polished, _RejectedError
from qpslide.joint_sliding.tolerances import MOVE, NULL_ROW_MIN, PIN_RANK_MIN, PIN_RTOL
from qpslide.methods import active_set, joint_qp
from qpslide.methods import qp as qp_backends
from qpslide.methods.active_set import norm


def _active_set_route(
    data: _Scaled, b: np.ndarray, start: np.ndarray, equalities: list[int]
) -> np.ndarray:
    r"""Both levels by the exact active-set method, each polished (``xi``).

    The ``equalities`` (phase 1's support on relaxed rows,
    :func:`~qpslide.joint_sliding.feasibility._phase1`) hold at every feasible
    point: level 1 is solved on their affine set,
    :math:`\xi = \xi_0 + N y` (:math:`N` an orthonormal basis of their
    directions, :math:`\xi_0` the start moved onto them), on the other rows
    in ``y`` (normalised; a row whose part along ``N`` is below
    :data:`NULL_ROW_MIN` is constant there, met at the start), then level 2
    with them pinned.
    """
    if not equalities:
        xi, working = active_set.minimise(data.D, data.c, data.A, b, start)
        xi, lam = active_set.polish(data.D, data.c, data.A, b, working, xi, MOVE)
        return _level2(data, b, xi, None, _pinned(data.D, data.c, xi, working, lam))
    A = data.A
    _, S, Vt = np.linalg.svd(A[equalities])
    # numerical rank only (no PIN_RANK_MIN): the support is positively
    # dependent, nearly linearly too (6.6e-14 on the UR5 at its wrist_2
    # limit), and a direction kept along which it moves by that much moves
    # it by 3e-9 over a step of 5e4 (measured)
    rank = int(np.count_nonzero(S > S[0] * S.shape[0] * np.finfo(float).eps))
    xi0 = start  # on the support to rounding; moving along N keeps it there
    N = Vt[rank:].T
    if N.shape[1] == 0:
        return xi0
    Ay = A @ N
    norms = np.linalg.norm(Ay, axis=1)
    keep = np.flatnonzero(norms > NULL_ROW_MIN)
    keep = keep[~np.isin(keep, equalities)]
    Ay = Ay[keep] / norms[keep, None]
    # the start meets these rows but for rounding (as level 2's)
    by = np.minimum((b[keep] - A[keep] @ xi0) / norms[keep], 0.0)
    Dy, cy = data.D @ N, data.c - data.D @ xi0
    y, working = active_set.minimise(Dy, cy, Ay, by, np.zeros(N.shape[1]))
    y, lam = active_set.polish(Dy, cy, Ay, by, working, y, MOVE)
    xi = xi0 + N @ y
    pinned = [int(keep[i]) for i in _pinned(Dy, cy, y, working, lam)]
    return _level2(data, b, xi, None, sorted(set(equalities) | set(pinned)))


def _pinned(  # type: ignore[no-untyped-def]
    D, c, x, face, lam
) -> list[int]:
    """The rows of level 1's face with a clearly positive multiplier.

    Complementary slackness holds between every primal and every dual optimum
    of a convex QP, so such a row is tight at *every* level-1 optimum: an
    equality of level 2. Solving level 2 on it as one keeps level 2's set
    from being thin (two rows of a slab, both tight), where the QP backends
    answer "infeasible" (DAQP, OSQP) or violate it (ProxQP), measured on a
    jaco6 tick.
    """
    size = _gradient_size(D, c, x, 1.0)
    return [int(i) for i, mu in zip(face, lam, strict=True) if mu > PIN_RTOL * size]


def _level2(
    data: _Scaled,
    b: np.ndarray,
    xi: np.ndarray,
    solver: str | None,
    pinned: list[int],
) -> np.ndarray:
    r"""Level 2 from level 1's ``xi``: ``x`` kept, ``z`` projected.

    ``solver``: a QP backend; ``None``: the active-set method. The ``pinned``
    rows (:func:`_pinned`) are equalities: ``z`` lies on
    :math:`\{z : \hat A_{E,z} z = \hat A_{E,z} z_1\}` (through level 1's
    point), :math:`z = z_0 + N y` with :math:`N` an orthonormal basis of its
    directions and :math:`z_0` its point nearest :math:`z_p`, so that level 2
    is the projection of :math:`y_p = 0` onto the other rows in ``y``.
    """
    r, nv = data.r, xi.shape[0]
    if r == nv:
        return xi
    x_m, z1, z_p = xi[:r], xi[r:], data.xi_p[r:]
    Az = data.A[:, r:]
    bz = b - data.A[:, :r] @ x_m
    z0, N = z_p, np.eye(nv - r)
    if pinned:
        _, S, Vt = np.linalg.svd(Az[pinned])
        rank = int(np.count_nonzero(S > PIN_RANK_MIN))
        if rank:
            Vr = Vt[:rank].T
            z0 = z_p - Vr @ (Vr.T @ (z_p - z1))
            N = Vt[rank:].T
    if N.shape[1] == 0:
        return np.concatenate([x_m, z0])
    Ay, by = Az @ N, bz - Az @ z0
    norms = np.linalg.norm(Ay, axis=1)
    keep = norms > NULL_ROW_MIN
    keep[pinned] = False
    if not keep.any():
        return np.concatenate([x_m, z0])
    A2 = Ay[keep] / norms[keep, None]
    y1 = N.T @ (z1 - z0)
    # level 1's point meets level 2's rows but for rounding: lowered by that
    # much (<= FEAS_RTOL), level 2 is consistent by construction
    b2 = np.minimum(by[keep] / norms[keep], A2 @ y1)
    y_p, eye = np.zeros(N.shape[1]), np.eye(N.shape[1])
    if solver is None:
        y, working = active_set.minimise(eye, y_p, A2, b2, y1)
        y, _ = active_set.polish(eye, y_p, A2, b2, working, y, MOVE)
        return np.concatenate([x_m, z0 + N @ y])
    backend = qp_backends.get_backend(solver)
    try:
        raw = backend(np.array(A2), b2, y_p)
    except qp_backends.BackendError as err:
        raise _RejectedError(f"level 2: {err}") from None
    size = max(1.0, norm(z_p), norm(z1))
    _check_raw(A2, b2, raw, "level 2", size)
    y = _polished(eye, y_p, A2, b2, raw, "level 2", size)[0]
    return np.concatenate([x_m, z0 + N @ y])


def _qp_route(data: _Scaled, b: np.ndarray, solver: str) -> tuple[np.ndarray, float]:
    """Level 1 then level 2 by the backend, each polished: ``(xi, error)``."""
    sigma, r, nv = data.sigma, data.r, data.A.shape[1]
    H = np.zeros((nv, nv))
    H[:r, :r] = np.diag(sigma * sigma)
    f = np.zeros(nv)
    f[:r] = -sigma * data.c
    try:
        raw = joint_qp.solve_level1(solver, H, f, data.A, b)
    except qp_backends.BackendError as err:
        raise _RejectedError(str(err)) from None
    _check_raw(data.A, b, raw, "level 1", 1.0)
    xi, face, lam = _polished(data.D, data.c, data.A, b, raw, "level 1")
    error = norm(data.D @ (raw - xi))  # reported, not judged
    pinned = _pinned(data.D, data.c, xi, face, lam)
    return _level2(data, b, xi, solver, pinned), error
