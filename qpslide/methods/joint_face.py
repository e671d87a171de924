r"""The joint-space sliding answer on one face, and its multipliers, in closed form.

In the coordinates of :mod:`qpslide.joint_sliding` (:math:`\xi = (x, z)`,
``x`` the first ``r`` entries, :math:`D = [\Sigma\ 0]`, unit rows :math:`\hat A
\xi \ge \hat b`), a **face** is a set ``F`` of linearly independent rows. Its
lexicographic answer solves both levels with the rows of ``F`` as equalities:

.. math::

    \xi_F = \arg\min \|\xi - \xi_p\|^2 \ \text{over}\
    \arg\min_{\hat A_F \xi = \hat b_F} \|D \xi - c\|^2 .

With the singular value decomposition :math:`\hat A_F = U_a S_a Q_1^T`
(:math:`[Q_1\ Q_2]` orthogonal, :math:`S_a` of the ``w`` singular values),
every point of the face is :math:`\xi = \xi_0 + Q_2 u`, :math:`\xi_0 = Q_1
S_a^{-1} U_a^T \hat b_F`, so that

.. math::

    u = u_p + M^+ (e - M u_p), \qquad M = D Q_2,\ e = c - D \xi_0,\
    u_p = Q_2^T \xi_p

(:math:`M^+` the pseudo-inverse: the least-squares solutions of :math:`M u = e`
nearest :math:`u_p`, i.e. level 2 on level 1's solutions; :math:`\|\xi -
\xi_p\|^2 = \|u - u_p\|^2 + \text{const}` as :math:`Q_2^T \xi_0 = 0`).

**Multipliers.** Level 1's gradient :math:`g_1 = D^T (D \xi_F - c)` is
:math:`\hat A_F^T \lambda` with the unique :math:`\lambda = U_a S_a^{-1} Q_1^T
g_1` (its part :math:`Q_2^T g_1 = M^T(Mu - e)` vanishes: the normal equations).
Level 2's KKT condition on the face is :math:`\xi_F - \xi_p = D^T \mu + \hat
A_F^T \beta`, i.e. on the null-space coordinates :math:`z`,

.. math::  B \beta = g_z, \qquad B = \hat A_{F,z}^T,\ g_z = z_F - z_p,

with :math:`\beta \ge 0` required of a certificate. A row with
:math:`\lambda_i > 0` is tight at every level-1 optimum and its
:math:`\beta_i` takes any sign (:math:`B \lambda = 0`, the z-part of
:math:`g_1`: adding :math:`t \lambda` changes nothing); the others' are found
off the span of those rows (:func:`_level2_multipliers`). Nothing here
decides: :func:`qpslide.methods.joint_certificate.from_multipliers` checks the
answer and the multipliers in the problem's own units. :func:`search` corrects
a proposed face that is not the answer's by a primal active-set search.
"""

from __future__ import annotations

import numpy as np

from qpslide.methods.active_set import lstsq

#: A face whose smallest singular value (unit rows) is below this is dependent.
FACE_RANK_MIN = 1e-9
#: ``rcond`` of the pseudo-inverse of :math:`M` and of :math:`B` (relative).
RCOND = 1e-12
#: Level-1 multipliers above this (relative to :math:`\sigma_1^2 +
#: \sigma_1 |c|`, the gradient's size) are positive.
PIN_RTOL = 1e-9
#: Level-1 multipliers above this (same scale) are positive, not rounding:
#: such a row is pinned when level 2 asks for it (:func:`_level2_multipliers`).
PIN_FLOOR_RTOL = 1e-13
#: Level-2 multipliers below ``-`` this times ``1 + |g_z|`` are negative.
BETA_RTOL = 1e-12
#: A row blocks a step only when :math:`\hat a_i^T p < -` this times ``|p|``.
DIRECTION_RTOL = 1e-12


class FaceAnswer:
    r"""The lexicographic answer on a face and its multipliers (``xi`` coordinates).

    Level 2's multipliers are found when first read (:func:`search` drops
    most faces it tries on their answer's feasibility or on :math:`\lambda`
    first: ~40 % of a face solve saved on each, measured).

    Attributes:
        xi: :math:`\xi_F`, shape (nv,).
        lam: Level 1's multipliers :math:`\lambda` on the face, shape (w,).
        beta: Level 2's :math:`\beta \ge 0` where one was found, shape (w,);
            ``None`` when none was.
        drop: When ``beta`` is ``None``, the face position of the row whose
            :math:`\beta_i < 0` says it should leave (``-1``: undecided).
    """

    __slots__ = ("_level2", "_pending", "lam", "xi")

    def __init__(
        self,
        xi: np.ndarray,
        lam: np.ndarray,
        beta: np.ndarray | None = None,
        drop: int = -1,
        pending: tuple | None = None,
    ) -> None:
        self.xi, self.lam = xi, lam
        self._level2 = (beta, drop)
        # the arguments of _level2_multipliers, until beta or drop is read
        self._pending = pending

    def _found(self) -> tuple[np.ndarray | None, int]:
        if self._pending is not None:
            self._level2, self._pending = _level2_multipliers(*self._pending), None
        return self._level2

    @property
    def beta(self) -> np.ndarray | None:
        """Level 2's multipliers (see the class docstring)."""
        return self._found()[0]

    @property
    def drop(self) -> int:
        """The face position of the row to drop (see the class docstring)."""
        return self._found()[1]


def solve_face(
    A: np.ndarray,
    b: np.ndarray,
    sigma: np.ndarray,
    c: np.ndarray,
    xi_p: np.ndarray,
    face: np.ndarray,
    pin: float,
    level2: bool = True,
    pinned: np.ndarray | None = None,
) -> FaceAnswer | None:
    r"""Both levels on the face ``face`` (module docstring), or ``None``.

    Args:
        A: Unit rows :math:`\hat A`, shape (m, nv).
        b: Offsets :math:`\hat b`, shape (m,).
        sigma: :math:`\Sigma`'s diagonal, shape (r,), decreasing, > 0.
        c: Level 1's target, shape (r,).
        xi_p: Level 2's target :math:`\xi_p`, shape (nv,).
        face: Row indices, shape (w,), ``w <= nv``.
        pin: Level-1 multipliers above this are positive (see
            :func:`_level2_multipliers`).
        level2: Whether level 2's multipliers are wanted (``False``:
            ``beta`` is zeros, not computed).
        pinned: Rows of the face (a mask, shape (w,)) pinned whatever their
            :math:`\lambda_i` (:func:`search`'s anti-cycling).

    Returns:
        The :class:`FaceAnswer`, or ``None`` when the face's rows are
        (numerically) dependent.
    """
    nv, r, w = A.shape[1], sigma.shape[0], face.shape[0]
    if w == 0:  # M = D: level 1 fixes x = c / sigma, level 2 keeps z_p
        xi = np.array(xi_p, dtype=np.float64)
        xi[:r] = c / sigma
        return FaceAnswer(xi, np.zeros(0), np.zeros(0))
    if w > nv:
        return None
    AF = A[face]
    Ua, Sa, Vta = np.linalg.svd(AF)  # AF = Ua Sa Q1^T, [Q1 Q2] = Vta^T
    if not Sa[-1] > FACE_RANK_MIN:
        return None
    Q1, Q2 = Vta[:w].T, Vta[w:].T
    xi = Q1 @ ((Ua.T @ b[face]) / Sa)
    if w < nv:
        u_p = Q2.T @ xi_p
        if r:
            M = sigma[:, None] * Q2[:r]
            e = c - sigma * xi[:r] - M @ u_p
            # (cut at RCOND sigma_1 too: a face spanning the row space of D
            # makes M rounding as a whole, active_set.lstsq)
            u_p = u_p + lstsq(M, e, RCOND * float(sigma[0]))
        xi = xi + Q2 @ u_p
    g1 = np.zeros(nv)
    g1[:r] = sigma * (sigma * xi[:r] - c)
    lam = Ua @ ((Q1.T @ g1) / Sa)
    if r == nv or not level2:  # level 2 has nothing to choose, or is not asked
        return FaceAnswer(xi, lam, np.zeros(w))
    pending = (AF[:, r:], xi[r:] - xi_p[r:], lam, pin, pinned)
    return FaceAnswer(xi, lam, pending=pending)


def _level2_multipliers(
    Az: np.ndarray,
    gz: np.ndarray,
    lam: np.ndarray,
    pin: float,
    forced: np.ndarray | None = None,
) -> tuple[np.ndarray | None, int]:
    r"""Level 2's :math:`\beta` on a face: :math:`A_z^T \beta = g_z`, or why not.

    Rows with :math:`\lambda_i >` ``pin`` (``P``, tight at every level-1
    optimum) take any sign: :math:`B_P \lambda_P = 0` to rounding (:math:`B =
    A_z^T`), so :math:`\beta_P + t \lambda_P \ge 0` for ``t`` large enough
    changes nothing. The others (``U``) need :math:`\beta_U \ge 0`: with
    :math:`\Pi` the projector off the range of :math:`B_P`, :math:`\Pi B_U
    \beta_U = \Pi g_z`, unique when :math:`\Pi B_U` has full column rank.

    A row of ``U`` whose :math:`\beta_i < 0` but whose :math:`\lambda_i` is
    positive beyond rounding (:data:`PIN_FLOOR_RTOL`, below ``pin``) joins
    ``P`` and the split is solved again (every such row, when :math:`\Pi B_U`
    is rank-deficient).

    Returns:
        ``(beta, -1)`` with :math:`\beta \ge 0`; ``(None, i)``: the row at
        position ``i`` of the face (in ``U``, :math:`\lambda_i \le 0`) has the
        most negative :math:`\beta_i`, the row to drop; ``(None, -1)``:
        :math:`\Pi B_U` is rank-deficient (undecided).
    """
    B = Az.T  # (nv - r, w)
    pinned = lam > pin
    if forced is not None:
        pinned |= forced
    tol = BETA_RTOL * (1.0 + _size(gz))
    positive = lam > PIN_FLOOR_RTOL / PIN_RTOL * pin
    for _ in range(lam.shape[0] + 1):
        beta, drop = _split(B, gz, lam, pinned, tol)
        if beta is not None:
            return beta, -1
        # a positive level-1 multiplier below ``pin`` (a tiny gain of level
        # 1, e.g. at a joint's speed limit far along the null space): the row
        # is tight at every level-1 optimum all the same, so it is pinned
        if drop >= 0 and positive[drop]:
            pinned[drop] = True
        elif drop < 0 and (positive & ~pinned).any():
            pinned |= positive
        else:
            return None, drop
    return None, -1


def _split(
    B: np.ndarray, gz: np.ndarray, lam: np.ndarray, pinned: np.ndarray, tol: float
) -> tuple[np.ndarray | None, int]:
    """:func:`_level2_multipliers` for one choice of the pinned rows."""
    if pinned.all():  # (the common face: the general arithmetic, ~2 us less)
        betaP = np.linalg.lstsq(B, gz, rcond=RCOND)[0]
        if not (lam > 0.0).all():
            return None, -1
        return betaP + max(0.0, float((-betaP / lam).max())) * lam, -1
    free = ~pinned
    beta = np.zeros(lam.shape[0])
    rest = gz
    some_pinned = bool(pinned.any())
    if some_pinned:
        BP = B[:, pinned]
    if free.any():
        BU, g = B[:, free], gz
        if some_pinned:  # off the range of B_P
            Y, S, _ = np.linalg.svd(BP, full_matrices=False)
            Y = Y[:, : int(np.count_nonzero(S > RCOND * S[0]))]
            BU, g = BU - Y @ (Y.T @ BU), g - Y @ (Y.T @ g)
        betaU, _, rank, _ = np.linalg.lstsq(BU, g, rcond=RCOND)
        if betaU.min() < -tol:
            if rank < BU.shape[1]:
                return None, -1
            return None, int(np.flatnonzero(free)[int(np.argmin(betaU))])
        beta[free] = betaU
        rest = gz - B[:, free] @ betaU
    if some_pinned:
        betaP = np.linalg.lstsq(BP, rest, rcond=RCOND)[0]
        lamP = lam[pinned]
        if not (lamP > 0.0).all():  # (a forced row at a multiplier of 0)
            return None, -1
        t = max(0.0, float((-betaP / lamP).max()))
        beta[pinned] = betaP + t * lamP
    return beta, -1


def search(
    A: np.ndarray,
    b: np.ndarray,
    sigma: np.ndarray,
    c: np.ndarray,
    xi_p: np.ndarray,
    face: np.ndarray,
    start: np.ndarray | None,
    *,
    feas_tol: float,
    max_steps: int,
    level2: bool = True,
) -> tuple[np.ndarray, FaceAnswer] | None:
    r"""The lexicographic answer by a primal active-set search from a proposed face.

    From ``start`` (a point meeting every row to ``feas_tol``, tight on
    ``face``: daqp's answer), the face's answer :math:`\xi_F`
    (:func:`solve_face`) is lexicographically no worse than ``start`` (it
    minimises both levels on an affine set holding ``start``), so every point
    of the segment towards it is too (level 1 convex, level 2 strictly so).

    * :math:`\xi_F` violates a row: the longest step towards it keeping every
      row is taken, and the first row to block joins the face;
    * else :math:`\xi_F` is taken; a row with :math:`\lambda_i < 0` (the most
      negative) leaves the face, else one with :math:`\lambda_i \approx 0`
      and :math:`\beta_i < 0` (:func:`_level2_multipliers`); with neither, the
      face's answer is the candidate, for the caller's certificate.

    A row that blocks a step but depends on the face (so that the grown face
    is dependent: a degenerate vertex, or a thin relaxed set, at a step of
    rounding size) leaves it and is left out of later ratio tests; the
    caller's certificate still checks every row.

    A proposed face that is right ends at once (one :func:`solve_face`); one
    that is not (the regularised QP's face can differ from the lexicographic
    one where a tiny gain of level 1 needs a long null-space motion) is
    corrected in a few steps.

    Args:
        A: Unit rows :math:`\hat A`, shape (m, nv).
        b: Offsets :math:`\hat b`, shape (m,).
        sigma: :math:`\Sigma`'s diagonal, shape (r,).
        c: Level 1's target, shape (r,).
        xi_p: Level 2's target, shape (nv,).
        face: The proposed face, shape (w,).
        start: Shape (nv,); ``None``: the proposed face's own answer, when it
            meets every row to ``feas_tol`` (it is tight on the face), else
            the search gives up at once (a caller trying the last tick's face
            before it asks daqp).
        feas_tol: Violation (scaled) taken as rounding.
        max_steps: Face solves allowed.
        level2: ``False``: level 1 only decides (a face is kept whatever
            level 2's multipliers; the least-violation phase 1, whose ``s``
            alone matters).

    Returns:
        ``(face, answer)``, or ``None``: a dependent face, an undecided level 2
        or the step budget spent (the caller's exact route answers).
    """
    x = None if start is None else np.array(start, dtype=np.float64)
    working = face.tolist()
    r = sigma.shape[0]
    pin = PIN_RTOL * (float(sigma[0]) ** 2 + float(sigma[0]) * _size(c)) if r else 0.0
    ignored = np.zeros(b.shape[0], dtype=bool)
    forced = np.zeros(b.shape[0], dtype=bool)
    entered = dropped = -1
    for _ in range(max_steps):
        F = np.array(working, dtype=np.intp)
        found = solve_face(A, b, sigma, c, xi_p, F, pin, level2, forced[F])
        if found is None:
            if entered < 0:
                return None
            # the row that just blocked, at a step of rounding size, depends
            # on the face (a degenerate vertex, a thin relaxed set): it cannot
            # block a move on the face, and is left out of the ratio tests
            working.pop()
            ignored[entered], entered = True, -1
            continue
        entered = -1
        slack = A @ found.xi - b
        if slack.size and slack.min() < -feas_tol:
            if x is None:  # no start: the face's own answer was to be it
                return None
            p = found.xi - x
            Ap = A @ p
            now = np.maximum(A @ x - b, 0.0)
            moving = Ap < -DIRECTION_RTOL * _size(p)
            moving[F] = False
            moving[ignored] = False
            ratios = np.full(b.shape[0], np.inf)
            ratios[moving] = now[moving] / -Ap[moving]
            enter = int(np.argmin(ratios))
            if ratios[enter] < 1.0:
                if enter == dropped and not ratios[enter] > 0.0:
                    # level 2 let it go, level 1 takes it back at once: a
                    # level-1 gain of rounding size along a direction M barely
                    # sees; the row is tight at level 1's optimum, pinned now
                    forced[enter] = True
                x = x + ratios[enter] * p
                working.append(enter)
                entered, dropped = enter, -1
                continue
            # nothing blocks but rows the face depends on: the face's answer
            # is past them by rounding of a degenerate vertex; x stays, and
            # the face's multipliers decide (a row leaves, or the
            # certificate judges the candidate)
        else:
            x = found.xi
        if found.lam.size and found.lam.min() < -pin:
            working.pop(int(np.argmin(found.lam)))
            ignored[:] = False  # (a smaller face: those rows may block again)
            continue
        if found.beta is None:
            if found.drop < 0:
                return None
            dropped = working.pop(found.drop)
            ignored[:] = False
            continue
        return F, found
    return None


def _size(v: np.ndarray) -> float:
    return float(np.sqrt(np.vdot(v, v)))
