r"""The least violation of inconsistent joint rows, by daqp's face, exactly.

When the rows :math:`\hat A \xi \ge \hat b` (coordinates of
:mod:`qpslide.joint_sliding`) have no common point, which only rows asking for
motion (:math:`\hat b_i > 0`, set ``P``) can cause, their offsets are lowered by
the least amounts that make them consistent: phase 1,

.. math::  \min_{s, \xi} \|s\|^2 \quad \text{s.t.} \quad
           \hat A \xi + E_P s \ge \hat b,

(:math:`E_P` the columns of the identity on ``P``). Its ``s`` is unique (the
least-norm point of a convex set), and the relaxed offsets are :math:`\hat
b'_i = \min(\hat b_i, \hat a_i^T \xi^*) = \hat b_i - s_i^*` on ``P``.

Phase 1 is a problem of the form :mod:`qpslide.methods.joint_face` solves, in
the variables :math:`y = (s, \xi)`: level 1 :math:`\|D y - c\|^2` with
:math:`D = [I\ 0]`, :math:`c = 0`, on rows :math:`[E_P\ \hat A]` normalised;
level 2 (the least :math:`\|y\|`) only picks the point of each face, and is
not searched for: any :math:`\xi^*` gives the same ``s``.
So it is solved like the sliding problem: daqp proposes a face (a second
:class:`~qpslide.methods.daqp_joint.JointWorkspace`, warm-started too; where
daqp fails, the search starts from :math:`(s, \xi) = (\hat b_P, 0)`, which
meets every row),
:func:`~qpslide.methods.joint_face.search` makes it exact, and its level-1
KKT conditions are checked: every row met, :math:`\lambda \ge 0`,
:math:`(s, 0) = A_{1,F}^T \lambda` to rounding, and the complementarity gap
:math:`\lambda^T (A_{1,F} y - b_{1,F}) \le \epsilon^2 / 2` (``epsilon`` the
feasibility tolerance): it bounds :math:`\|s - s^*\|^2 / 2`, and without it
a face of nearly opposite rows tight only to the tolerance (multipliers of
1e9) relaxed the rows by up to 600 times the tolerance more than the least
(measured on random nearly contradictory rows).

The relaxed problem's feasible set is thin (a relaxed row is tight at every
point of it, two opposite rows make a slab of width 0), where daqp's dual
method reports "infeasible": its search starts from :math:`\xi^*` on an
independent subset of the rows tight there (:func:`independent_rows`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from qpslide.methods import joint_face
from qpslide.methods.daqp_joint import JointWorkspace
from qpslide.methods.joint_certificate import ROUNDING_RTOL

#: Largest relative level-1 KKT residual of phase 1.
KKT_RTOL = 1e-9
#: A row joins the independent subset when its part off the others' span is
#: longer than this (unit rows).
INDEPENDENT_MIN = 1e-9


def least_violation(
    A: np.ndarray,
    b: np.ndarray,
    labels: Sequence[str],
    workspace: JointWorkspace,
    *,
    feas_tol: float,
    max_steps: int,
) -> tuple[np.ndarray, np.ndarray] | None:
    r"""The relaxed offsets of phase 1 and its point (module docstring), or ``None``.

    Args:
        A: Unit rows :math:`\hat A`, shape (m, nv).
        b: Offsets :math:`\hat b`, shape (m,), some > 0.
        labels: The rows' labels (the warm start's key).
        workspace: Phase 1's own workspace.
        feas_tol: Violation (scaled) taken as rounding.
        max_steps: Face solves allowed to the search.

    Returns:
        ``(relaxed, xi)``: :math:`\hat b' \le \hat b` (lowered on ``P`` only),
        shape (m,), and :math:`\xi^*`, shape (nv,), meeting every relaxed row;
        ``None`` when daqp, the search or the KKT check failed.
    """
    m, nv = A.shape
    P = np.flatnonzero(b > 0.0)
    k = P.size
    A1 = np.zeros((m, k + nv))
    A1[P, np.arange(k)] = 1.0
    A1[:, k:] = A
    norms = np.sqrt(np.einsum("ij,ij->i", A1, A1))
    A1 /= norms[:, None]
    b1 = b / norms
    ones, zeros = np.ones(k), np.zeros(k)
    y_p = np.zeros(k + nv)
    proposal = workspace.propose(A1, b1, ones, zeros, y_p, labels)
    if proposal is None:  # daqp failed: (s, xi) = (b_P, 0) meets every row
        start = np.zeros(k + nv)
        start[:k] = b[P]
        proposal = start, np.zeros(0, dtype=np.intp)
    searched = joint_face.search(
        A1,
        b1,
        ones,
        zeros,
        y_p,
        proposal[1],
        proposal[0],
        feas_tol=feas_tol,
        max_steps=max_steps,
        level2=False,
    )
    if searched is None:
        workspace.forget()
        return None
    face, found = searched
    y = found.xi
    # level-1 KKT of phase 1: (s, 0) = A1_F^T lam, lam >= 0, every row met
    lam = np.maximum(found.lam, 0.0)
    gradient = np.concatenate([y[:k], np.zeros(nv)])
    residual = gradient - A1[face].T @ lam
    # relative to the gradient's own size |s| (it is 1e-4 where a tick's
    # demand is small), the rounding of A1_F^T lam discounted: relative to
    # max(|b_P|, 1), as once, a face with a multiplier of -1e-6 |lam| passed
    # and relaxed the rows 0.4 % more than the least (measured)
    lam_size = math.sqrt(float(lam @ lam)) * math.sqrt(
        float(np.vdot(A1[face], A1[face]))
    )
    size = max(math.sqrt(float(y[:k] @ y[:k])), feas_tol)
    tolerance = KKT_RTOL * size + ROUNDING_RTOL * lam_size
    slack = A1 @ y - b1
    # complementarity: lam_F^T slack_F bounds |s - s*|^2 / 2 (the objective
    # is 1-strongly convex in s), so the relaxation is the least to feas_tol
    # only if it is below feas_tol^2 / 2 (slacks of rounding size discounted)
    rounding = ROUNDING_RTOL * (math.sqrt(float(y @ y)) + np.abs(b1[face]))
    gap = float(lam @ np.maximum(slack[face] - rounding, 0.0))
    # a negative multiplier beyond rounding: not the optimal face, whatever
    # the residual after clipping says (-3e-10 |lam| relaxed random nearly
    # contradictory rows 300 x the tolerance more than the least, measured)
    if not (
        float(found.lam.min(initial=0.0)) >= -ROUNDING_RTOL * lam_size
        and float(slack.min()) >= -feas_tol
        and math.sqrt(float(residual @ residual)) <= tolerance
        and gap <= 0.5 * feas_tol * feas_tol
    ):
        workspace.forget()
        return None
    xi = y[k:]
    relaxed = np.array(b)
    relaxed[P] = np.minimum(b[P], A[P] @ xi)
    return relaxed, xi


def independent_rows(
    A: np.ndarray, b: np.ndarray, xi: np.ndarray, tol: float
) -> np.ndarray:
    """An independent subset of the rows tight at ``xi`` (slack <= ``tol``).

    Greedy, in the order of the rows: a tight row joins when its part off the
    span of those already taken is longer than :data:`INDEPENDENT_MIN`.

    Returns:
        Row indices, increasing, shape (w,), ``w <= nv``.
    """
    tight = np.flatnonzero(A @ xi - b <= tol)
    basis: list[np.ndarray] = []
    taken: list[int] = []
    for i in tight.tolist():
        v = A[i].copy()
        for e in basis:
            v -= (e @ v) * e
        length = math.sqrt(float(v @ v))
        if length > INDEPENDENT_MIN:
            basis.append(v / length)
            taken.append(i)
            if len(taken) == A.shape[1]:
                break
    return np.array(taken, dtype=np.intp)
