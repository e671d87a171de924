r"""An exact primal active-set method for least squares under linear inequalities.

The problem, in any dimension ``n`` (numpy only),

.. math::  \min_x \|D x - c\|^2 \quad \text{s.t.} \quad \hat A x \ge \hat b,

with :math:`D` of any rank (so the objective may be only convex: the joint-space
sliding problem's level 1, :mod:`qpslide.joint_sliding`), unit rows
:math:`\hat a_i`, and a start :math:`x_0` that meets every row (to rounding).

**The method** (the textbook primal active-set method, J. Nocedal and S.
Wright, *Numerical Optimization*, 2nd ed., Sec. 16.5, specialised to least
squares). A working set ``W`` of linearly independent rows tight at :math:`x`
is kept. Each step solves the equality-constrained problem on ``W``: with
:math:`Z` an orthonormal basis of :math:`\{p : \hat A_W p = 0\}`, the step is
:math:`p = Z u`, :math:`u` the *minimum-norm* minimiser of
:math:`\|D Z u - (c - D x)\|`. The minimum norm matters when :math:`D` is
singular: then :math:`u` lies in the row space of :math:`D Z`, so :math:`p \ne
0` implies :math:`D p \ne 0` and the objective strictly decreases along
:math:`p` (a least-squares objective has no descent direction of zero
curvature: its gradient :math:`D^T(Dx - c)` is orthogonal to :math:`\ker D`).

* :math:`p \ne 0`: the longest step :math:`\alpha \le 1` keeping every row
  (ratio test on the rows with :math:`\hat a_i^T p < 0`) is taken; a row that
  blocks it joins ``W`` (it is independent of ``W``: :math:`\hat a_i^T p \ne 0`
  while :math:`\hat A_W p = 0`).
* :math:`p = 0` -- or the previous step was a full one (:math:`\alpha = 1`,
  nothing blocked: its end is the face's minimum, and recomputing the step
  there returns rounding noise on a working set of nearly parallel rows,
  steps of 1e-10 that never end, measured), or a step that no longer
  decreases the objective beyond rounding (:data:`DECREASE_RTOL`):
  :math:`x` minimises on the face of ``W``, and the gradient is
  :math:`D^T(Dx - c) = \hat A_W^T \lambda` (unique :math:`\lambda`, ``W``
  independent). If :math:`\lambda \ge 0`, :math:`x` satisfies the KKT
  conditions of the convex problem: it is optimal, and the method stops.
  Otherwise the row of the most negative multiplier leaves ``W``.

It is finite: the objective never increases, strictly decreases on every step
with :math:`\alpha > 0`, and a face's minimum is never visited twice; steps of
length 0 (degenerate vertices, e.g. many rows through the origin) are bounded by
:data:`MAX_STEPS_PER_ROW` and refused past it (:class:`ActiveSetError`), never
answered wrongly. Its result is then **polished** (:func:`polish`): the KKT
equalities of the final working set are solved again from scratch, so that the
rounding of the steps does not accumulate, and the caller certifies the
polished point independently.
"""

from __future__ import annotations

import math

import numpy as np

from qpslide.methods.certificate import nnls as lawson_hanson

#: Steps allowed per row and variable (plus a constant) before the method gives up.
MAX_STEPS_PER_ROW = 10
#: A row blocks a step only when :math:`\hat a_i^T p < -` this times ``|p|``.
DIRECTION_RTOL = 1e-12
#: A step shorter than this times ``1 + |x|`` is a zero step (the face's minimum).
STEP_RTOL = 1e-13
#: A step whose objective decrease :math:`\|D p\|` (the decrease of a full
#: step is :math:`\|Dp\|^2`) is below this times :math:`\|D\|(1 + |x|) +
#: |c|` is a zero step too (rounding).
DECREASE_RTOL = 1e-13
#: Multipliers below ``-DUAL_RTOL`` times the gradient's size are negative.
DUAL_RTOL = 1e-11
#: Multipliers below ``-DUAL_FLOOR`` times the problem's gradient scale are
#: negative whatever the gradient (rounding).
DUAL_FLOOR = 1e-15
#: Longest move (relative) of a polish after this method's own iterations.
POLISH_MOVE_RTOL = 1e-6
#: ``rcond`` of the least-squares solves (relative singular-value cut-off; in
#: the solves with :math:`D`, relative to :math:`\|D\|_2` too: :func:`lstsq`).
RCOND = 1e-12


def norm(v: np.ndarray) -> float:
    """Euclidean norm of a vector, or Frobenius norm of a matrix (cheap)."""
    return math.sqrt(float(np.vdot(v, v)))


def lstsq(M: np.ndarray, y: np.ndarray, floor: float) -> np.ndarray:
    r"""The minimum-norm least-squares solution of :math:`M u = y`, cut at ``floor``.

    Singular values of :math:`M` at most :data:`RCOND` times its largest, or
    at most ``floor``, are taken as 0. numpy's ``rcond`` alone is relative to
    :math:`M`'s own largest: where :math:`M = D Z` is rounding as a whole
    (rows that span the row space of :math:`D`, so that :math:`Z` lies in
    :math:`\ker D` but for rounding: task-space rows at the apex of a pointed
    cone), it takes that rounding for directions and answers :math:`|u| \sim
    10^{15}` (measured; phase 1 too, its D = [0 I]), where 0 is exact. The
    second solve runs only then.

    Args:
        M: Shape (p, k).
        y: Shape (p,).
        floor: The absolute cut-off (``RCOND`` times the largest singular
            value of the matrix :math:`M` was made from, :math:`\|D\|_2`).

    Returns:
        ``u``, shape (k,).
    """
    u, _, rank, s = np.linalg.lstsq(M, y, rcond=RCOND)
    if rank and s[rank - 1] <= floor:  # (s decreasing: its smallest kept value)
        if not s[0] > floor:
            return np.zeros(M.shape[1])
        u = np.linalg.lstsq(M, y, rcond=floor / s[0])[0]
    return u


def _spectral(D: np.ndarray) -> float:
    r""":math:`\|D\|_2`, the largest singular value of ``D`` (0 if empty)."""
    if not D.size:
        return 0.0
    return float(np.linalg.svd(D, compute_uv=False)[0])


class ActiveSetError(Exception):
    """The method spent its step budget (cycling at a degenerate vertex)."""


def null_basis(A: np.ndarray, n: int) -> np.ndarray:
    r"""An orthonormal basis of :math:`\{p : A p = 0\}` for independent rows ``A``.

    Args:
        A: Shape (w, n), ``w <= n`` linearly independent rows.
        n: The dimension (read when ``w = 0``).

    Returns:
        Shape (n, n - w).
    """
    w = A.shape[0]
    if w == 0:
        return np.eye(n)
    Q = np.linalg.qr(A.T, mode="complete")[0]
    return Q[:, w:]


def minimise(
    D: np.ndarray,
    c: np.ndarray,
    A: np.ndarray,
    b: np.ndarray,
    x0: np.ndarray,
) -> tuple[np.ndarray, list[int]]:
    r"""The primal active-set method of the module docstring.

    Args:
        D: Shape (p, n), any rank.
        c: Shape (p,).
        A: Unit rows, shape (m, n).
        b: Offsets, shape (m,).
        x0: A start meeting every row to rounding, shape (n,).

    Returns:
        ``(x, W)``: an optimal point and its final working set (independent
        rows tight at ``x`` whose multipliers are >= 0), in the order they
        entered.

    Raises:
        ActiveSetError: The step budget ``MAX_STEPS_PER_ROW * (m + n) + 20``
            was spent.
    """
    m, n = A.shape
    x = np.array(x0, dtype=np.float64)
    working: list[int] = []
    in_working = np.zeros(m, dtype=bool)
    top, c_size = norm(D), norm(c)  # (Frobenius: a scale, cheaper than |D|_2)
    # the least squares' cut: RCOND times |D|_2, the largest singular value, as
    # the problem's rank cut (RANK_RTOL sigma_1); the Frobenius norm, up to
    # sqrt(rank) larger, cut directions the rank keeps (a J with sigma_min =
    # 1.2e-12 sigma_1 was answered 0 where 833 is exact, found by review)
    spectral = _spectral(D)
    # (|D|^2: a gradient's size at |x| ~ 1, where the callers scale x)
    gradient_scale = norm(D.T @ c) + top * top
    gradient_scale = max(gradient_scale, 1e-300)
    full_step = False  # the last step reached its face's minimum
    for _ in range(MAX_STEPS_PER_ROW * (m + n) + 20):
        p, size = np.zeros(n), 0.0
        if not full_step:
            Z = null_basis(A[working], n)
            if Z.shape[1]:
                u = lstsq(D @ Z, c - D @ x, RCOND * spectral)
                p = Z @ u
            size = norm(p)
        x_size = norm(x)
        reference = top * (1.0 + x_size) + c_size
        if (
            full_step
            or size <= STEP_RTOL * (1.0 + x_size)
            or norm(D @ p) <= DECREASE_RTOL * reference
        ):
            full_step = False
            if not working:
                return x, working
            gradient = D.T @ (D @ x - c)
            lam = np.linalg.lstsq(A[working].T, gradient, rcond=None)[0]
            j = int(np.argmin(lam))
            # relative to the gradient itself (phase 1 ends where it tends to
            # 0) and to the problem's scale for rounding
            tol = DUAL_RTOL * norm(gradient) + DUAL_FLOOR * gradient_scale
            if lam[j] >= -tol:
                return x, working
            in_working[working.pop(j)] = False
            continue
        Ap = A @ p
        blocking = np.flatnonzero(~in_working & (Ap < -DIRECTION_RTOL * size))
        alpha, enter = 1.0, -1
        if blocking.size:
            slack = np.maximum(A[blocking] @ x - b[blocking], 0.0)
            ratios = slack / -Ap[blocking]
            i = int(np.argmin(ratios))  # (the first of equal ratios: lowest index)
            if ratios[i] < 1.0:
                alpha, enter = float(ratios[i]), int(blocking[i])
        x = x + alpha * p
        full_step = enter < 0
        if enter >= 0:
            working.append(enter)
            in_working[enter] = True
    raise ActiveSetError(
        f"no optimum after {MAX_STEPS_PER_ROW * (m + n) + 20} steps (cycling?)"
    )


def polish(
    D: np.ndarray,
    c: np.ndarray,
    A: np.ndarray,
    b: np.ndarray,
    face: list[int] | np.ndarray,
    near: np.ndarray,
    max_move: float | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    r"""The minimiser on the affine hull of a face, recomputed from its equalities.

    Among the minimisers of :math:`\|D x - c\|` on :math:`\{\hat A_F x = \hat
    b_F\}` (``F = face``, independent rows), the one nearest ``near``:
    :math:`x = \text{near} + \Delta_0 + Z u`, :math:`\Delta_0 = \hat A_F^+
    (\hat b_F - \hat A_F\,\text{near})`, :math:`u` the minimum-norm
    least-squares solution.

    With ``max_move``, a point farther than ``max_move (1 + |near|)`` from
    ``near``, or violating a row by more than ``near`` does (beyond rounding;
    measured: 1.6e-5 on a UR5 pose tick with sigma_min(J) = 6e-3), is not
    taken and ``near`` is returned: ``near`` is then the
    method's own (near-optimal) iterate, and so long a move means a face of
    nearly dependent rows, whose exact solution is far off (two nearly
    parallel planes meet far away; measured: 0.24 from the optimum, on twin
    rows 1e-6 apart).

    Returns:
        ``(x, lam)``: the point and the face's multipliers, :math:`D^T(Dx - c) =
        \hat A_F^T \lambda` in the least-squares sense, shape (|F|,).
    """
    F = list(face)
    n = near.shape[0]
    AF = A[F]
    x = np.array(near, dtype=np.float64)
    if F:
        x = x + np.linalg.lstsq(AF, b[F] - AF @ x, rcond=RCOND)[0]
    Z = null_basis(AF, n) if F else np.eye(n)
    if Z.shape[1]:
        x = x + Z @ lstsq(D @ Z, c - D @ x, RCOND * _spectral(D))
    if max_move is not None and (
        not norm(x - near) <= max_move * (1.0 + norm(near))
        or _violation(A, b, x) > max(_violation(A, b, near), 1e-13 * (1 + norm(near)))
    ):
        x = np.array(near, dtype=np.float64)  # an ill-conditioned face: keep near
    lam = np.zeros(0)
    if F:
        lam = np.linalg.lstsq(AF.T, D.T @ (D @ x - c), rcond=None)[0]
    return x, lam


def _violation(A: np.ndarray, b: np.ndarray, x: np.ndarray) -> float:
    """Largest violation of a row at ``x`` (0 when none or no rows)."""
    return float(max(0.0, (b - A @ x).max())) if b.size else 0.0


def nnls(M: np.ndarray, y: np.ndarray) -> np.ndarray:
    r"""Non-negative least squares, :math:`\min_{x \ge 0} \|M x - y\|`, robustly.

    :func:`qpslide.methods.certificate.nnls` (Lawson-Hanson) first; when its
    residual is not at rounding level, this module's method on the same
    problem (:math:`D = M`, rows :math:`x \ge 0`, from 0, polished), and the
    better of the two. Lawson-Hanson can stall on a column that re-enters with
    a zero coefficient (more columns than rows, or nearly parallel ones): on a
    jaco6 controller problem its residual stayed at 4e-8 where 0 is exact.

    Args:
        M: Shape (n, k).
        y: Shape (n,).

    Returns:
        ``x >= 0``, shape (k,).
    """
    k = M.shape[1]
    x = lawson_hanson(M, y)
    residual = norm(M @ x - y)
    size = norm(y) + 1e-300
    if k == 0 or residual <= 1e-13 * size:
        return x
    eye, zeros = np.eye(k), np.zeros(k)
    try:
        z, working = minimise(M, y, eye, zeros, zeros)
        z, _ = polish(M, y, eye, zeros, working, z)
    except ActiveSetError:
        return x
    z = np.maximum(z, 0.0)
    return z if norm(M @ z - y) < residual else x
