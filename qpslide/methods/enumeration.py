r"""The exact sliding velocity in closed form, by enumeration of faces (R^3 and R^2).

The sliding velocity is the Euclidean projection of the user's velocity onto the
polyhedron of allowed velocities,

.. math::  v^* = \arg\min_v \|v - v_u\|^2 \quad \text{s.t.} \quad \hat a_i^T v \ge
           \hat b_i,\ i = 1..m,

with unit normals. **Candidates** (in R^3): ``v_u``; its projection onto each plane
:math:`\hat a_i^T v = \hat b_i` of a violated row; onto the intersection line of each
pair of non-parallel planes of which at least one row is violated (direction
:math:`d = \hat a_i \times \hat a_j`); and the origin when ``b = 0``, or else each
vertex of three planes with independent normals and at least one violated row. The
answer is the feasible candidate closest to ``v_u``.

**Why it is exact.** If ``v_u`` is feasible it is the answer. Otherwise, by the KKT
conditions :math:`v^* = v_u + \sum_{i \in S} \lambda_i \hat a_i` with
:math:`\lambda_i > 0` and every row of ``S`` tight; by Carathéodory ``S`` can be
chosen linearly independent, so :math:`|S| \le 3`, and :math:`v^*` is then the
projection of ``v_u`` onto the affine set :math:`\{\hat a_i^T v = \hat b_i, i \in S\}`:
a plane, a line or a point of the list above (for ``b = 0`` the point is the
origin). ``S`` holds a violated row: were every row of ``S`` satisfied by ``v_u``,
:math:`d = v^* - v_u` would give :math:`\hat a_i^T d \le 0` on ``S`` and
:math:`\|d\|^2 = \sum \lambda_i \hat a_i^T d \le 0`, so :math:`v^* = v_u`. Hence
:math:`v^*` is a candidate; it is feasible, and no feasible point is closer to
``v_u`` than the projection, so the closest feasible candidate is :math:`v^*`.
If no candidate is feasible the set is empty. The counterexample to
"pairs of violated rows only" (:math:`a_1 = (0,0,1)`, :math:`a_2 = (1,0,-1)/\sqrt2`,
:math:`v_u = (-0.5, 1, -1)`) is the reason pairs need only *one* violated row.

**Visiting order** (:func:`project3`). No sorting is needed to find the answer: a
candidate with independent active normals ``S`` whose multipliers in
:math:`x - v_u = \sum_{i \in S} \lambda_i \hat a_i` are all :math:`\ge 0` and
whose slacks are all :math:`\ge 0` satisfies the KKT conditions of a strictly
convex problem, so it *is* the projection (the optimum is unique). The active set
is therefore chosen by the dual active-set method of Goldfarb and Idnani (D.
Goldfarb, A. Idnani, "A numerically stable dual method for solving strictly
convex quadratic programs", Math. Programming 27 (1983) 1-33), here with the
identity as Hessian: from :math:`x = v_u`, :math:`S = \emptyset`, the most
violated row enters; when its step would make an active multiplier negative that
row leaves instead; it stops when no slack is below ``-tol``. Each step costs
O(m) and random problems take at most a few (three at the origin), against the
O(m^2) to O(m^3) candidates of the search.

The candidate of the final ``S`` is then recomputed with the formulas of the
search below (same floats) and returned when it provably is that search's answer:
it is one of its candidates, every slack is ``>= -tol``, and no closer candidate
has every slack ``>= -tol``. The last point is a matter of tolerance only: a
candidate slightly infeasible may be closer than the projection; the multipliers
bound where it could be (within :math:`\sqrt{2 \Lambda\,tol}` of the answer,
:math:`\Lambda = \sum \lambda_i`), and the rows and candidates that could
define it are checked (:func:`_accept3`, :func:`_accept_origin`). Otherwise -- no
step possible (the rows are inconsistent), a degenerate active set, a refused
test, a budget of ``3 m + 10`` steps spent -- :func:`project3_exhaustive`
answers, and it alone declares the set empty (``None``). So both functions
return the same point, with one bounded exception: for ``b = 0`` the origin is
accepted without scanning the lines of all pairs when the radius where a closer,
tolerance-feasible line candidate could lie is below :data:`SCAN_RTOL` ``|v_u|``
(1e-7, the accuracy qpslide demands of a QP solver). The origin is then the
exact projection, and the search could only return a point that close to it,
feasible within ``tol`` but not exactly.

The exhaustive search sorts its candidates by distance and tests them in that
order, so the first feasible one ends it. Everything is written on Python floats
with the cross products spelled out: for the paper's sizes (m <= 12) this is
faster than numpy, whose per-call overhead dominates (``np.cross`` alone costs
~35 us).

Numerics: rows are unit normals; a candidate is feasible when every slack is
``>= -tol``. Two normals with :math:`\|\hat a_i \times \hat a_j\| <` :data:`PARALLEL`
are parallel (their "line" is one of the planes, already a candidate). Normals
that are not parallel but closer than ~1e-7 rad may lose their line candidate to
rounding; for ``b = 0`` the answer then stays feasible (the origin always is) but
may be more conservative than the projection. The acceptance tests of
:func:`project3` take the search's candidates for the projections they stand for;
with normals dependent to within ~1e-7 its lines and vertices carry larger
rounding errors, and agreement is then to that accuracy (none was lost in the
tests, with angles down to 1e-8 rad).
"""

from __future__ import annotations

from collections.abc import Sequence
from itertools import combinations
from math import asin, atan2, pi
from operator import sub

#: Cross-product norm below which two unit normals are treated as parallel.
PARALLEL = 1e-12
#: Triple product below which three unit normals are treated as dependent.
DEPENDENT = 1e-12

Vector = tuple[float, ...]


_INF = float("inf")
#: For ``b = 0``, the origin is accepted without scanning the lines of all pairs
#: when a closer, tolerance-feasible candidate could only lie within this
#: fraction of ``|v|`` of it (the accuracy qpslide demands of a QP solver).
SCAN_RTOL = 1e-7


def project3(
    rows: Sequence[Sequence[float]],
    offsets: Sequence[float],
    v: Sequence[float],
    tol: float,
    homogeneous: bool,
) -> Vector | None:
    """Project ``v`` onto ``{x : rows x >= offsets}`` in R^3.

    Goldfarb-Idnani's dual active set picks the candidate; it is returned when
    the acceptance tests prove it is :func:`project3_exhaustive`'s answer (see
    the module's docstring), and that search answers otherwise.

    Args:
        rows: Unit normals, m sequences of 3 floats.
        offsets: Unit offsets, m floats.
        v: The user's velocity, 3 floats.
        tol: Feasibility tolerance on the slacks (unit of ``v``), ``> 0``.
        homogeneous: True when every offset is 0 (the origin is a candidate).

    Returns:
        The projection as a 3-tuple, or ``None`` when no candidate is feasible
        (the set is empty).
    """
    vx, vy, vz = v
    if homogeneous and any(offsets):  # not what the flag promises
        return project3_exhaustive(rows, offsets, v, tol, homogeneous)
    # The residuals and the most violated row (the first of the smallest) in
    # one loop: on the benchmark's CPython 3.11, a comprehension, min() and
    # index() cost 2.5 us for 3 rows, this loop 1.9 (offsets of 0 subtracted
    # change no float).
    res, sp, p, i = [], _INF, -1, 0
    for ax, ay, az in rows:
        r = ax * vx + ay * vy + az * vz - offsets[i]
        res.append(r)
        if r < sp:
            sp, p = r, i
        i += 1
    if not sp < -tol:
        return (vx, vy, vz)
    if len(res) == 1:  # the plane's projection, when feasible, is the answer
        ax, ay, az = rows[0]
        x, y, z = vx - sp * ax, vy - sp * ay, vz - sp * az
        slack = ax * x + ay * y + az * z
        if not homogeneous:
            slack -= offsets[0]
        if not slack < -tol:
            return (x, y, z)
    else:
        out = _dual3(rows, offsets, v, tol, homogeneous, res, sp, p)
        if out is not None:
            return out
    return project3_exhaustive(rows, offsets, v, tol, homogeneous)


def _dual3(rows, offsets, v, tol, homogeneous, res, sp, p):  # type: ignore[no-untyped-def]
    r"""Goldfarb-Idnani's dual active set with :math:`G = I`, then the acceptance.

    ``x`` starts at ``v`` with no active row. The most violated row ``p``
    enters: ``z`` is the part of :math:`\hat a_p` orthogonal to the active
    normals and ``r`` its coefficients on them (:math:`\hat a_p - z =
    \sum_j r_j \hat a_j`); the step is the smaller of the primal step
    :math:`t_2 = -s_p / z^T \hat a_p` (``p`` becomes active) and the dual step
    :math:`t_1 = \min_{r_j > 0} u_j / r_j` (that row leaves, its multiplier
    having reached 0), and ``x += t z``, ``u -= t r``, :math:`u_p \mathrel{+}=
    t`. ``x - v`` stays :math:`\sum_j u_j \hat a_j` with every :math:`u_j \ge
    0`; it stops when no slack is below ``-tol``.

    Returns:
        The answer, or ``None`` when the exhaustive search must decide: no step
        possible (the rows are inconsistent), the budget of steps spent, a
        degenerate active set, or a candidate the acceptance tests refuse.
    """
    lo = sp
    px, py, pz = rows[p]
    t = -sp / (px * px + py * py + pz * pz)  # the first step: S = {p}
    x, y, z = v[0] + t * px, v[1] + t * py, v[2] + t * pz
    act, u = [p], [t]
    cab = dab = None  # cached a.b, |a x b|^2 of the active pair
    budget = 3 * len(rows) + 10
    while True:
        s, sp, p, i = [], _INF, -1, 0  # slacks and the most violated row, as in
        for ax, ay, az in rows:  # project3
            r = ax * x + ay * y + az * z - offsets[i]
            s.append(r)
            if r < sp:
                sp, p = r, i
            i += 1
        if not sp < -tol:
            return _accept3(rows, offsets, v, tol, homogeneous, res, act, s, x, y, z)
        if p in act:
            return None
        px, py, pz = rows[p]
        up = 0.0
        while True:  # Goldfarb-Idnani's step 2 for the row p, of slack sp
            budget -= 1
            if budget < 0:
                return None
            k = len(act)
            if k == 0:
                t = -sp / (px * px + py * py + pz * pz)
                x, y, z = x + t * px, y + t * py, z + t * pz
                act.append(p)
                u.append(up + t)
                break
            if k == 1:
                ax, ay, az = rows[act[0]]
                c = ax * px + ay * py + az * pz
                zx, zy, zw = px - c * ax, py - c * ay, pz - c * az
                zz = zx * zx + zy * zy + zw * zw
                t1 = u[0] / c if c > 0.0 else _INF
                if zz >= 1e-24:  # PARALLEL**2
                    t = -sp / zz
                    if t <= t1:
                        x, y, z = x + t * zx, y + t * zy, z + t * zw
                        u[0] -= t * c
                        act.append(p)
                        u.append(up + t)
                        cab, dab = c, zz  # a.b and |a x b|^2 for the next step
                        break
                    x, y, z = x + t1 * zx, y + t1 * zy, z + t1 * zw
                    sp += t1 * zz
                elif t1 == _INF:
                    return None
                up += t1
                act.clear()
                u.clear()
                continue
            if k == 2:
                ax, ay, az = rows[act[0]]
                bx, by, bz = rows[act[1]]
                dx = ay * bz - az * by
                dy = az * bx - ax * bz
                dz = ax * by - ay * bx
                if cab is None:
                    cab = ax * bx + ay * by + az * bz
                    dab = dx * dx + dy * dy + dz * dz
                g = px * dx + py * dy + pz * dz
                al = ax * px + ay * py + az * pz
                be = bx * px + by * py + bz * pz
                r0, r1 = (al - cab * be) / dab, (be - cab * al) / dab
                t1, drop = _INF, -1
                if r0 > 0.0:
                    t1, drop = u[0] / r0, 0
                if r1 > 0.0 and u[1] / r1 < t1:
                    t1, drop = u[1] / r1, 1
                if abs(g) >= DEPENDENT:  # z = (g / |d|^2) d
                    f = g / dab
                    zz = g * f
                    t = -sp / zz
                    if t <= t1:
                        act.append(p)
                        if homogeneous:  # three independent rows: the origin
                            return _accept_origin(
                                rows, v, tol, res, act, g, dx, dy, dz, lo
                            )
                        u[0] -= t * r0
                        u[1] -= t * r1
                        u.append(up + t)
                        cab = None
                        t *= f
                        x, y, z = x + t * dx, y + t * dy, z + t * dz
                        break
                    sp += t1 * zz
                    t = t1 * f
                    x, y, z = x + t * dx, y + t * dy, z + t * dz
                elif drop < 0:
                    return None
                u[0] -= t1 * r0
                u[1] -= t1 * r1
                up += t1
                del act[drop], u[drop]
                cab = None
                continue
            ax, ay, az = rows[act[0]]
            bx, by, bz = rows[act[1]]
            cx, cy, cz = rows[act[2]]
            ux, uy, uz = by * cz - bz * cy, bz * cx - bx * cz, bx * cy - by * cx
            det = ax * ux + ay * uy + az * uz
            if abs(det) < DEPENDENT:
                return None
            r = (
                (px * ux + py * uy + pz * uz) / det,
                (
                    px * (cy * az - cz * ay)
                    + py * (cz * ax - cx * az)
                    + pz * (cx * ay - cy * ax)
                )
                / det,
                (
                    px * (ay * bz - az * by)
                    + py * (az * bx - ax * bz)
                    + pz * (ax * by - ay * bx)
                )
                / det,
            )
            t1, drop = _INF, -1
            for j in (0, 1, 2):
                if r[j] > 0.0 and u[j] / r[j] < t1:
                    t1, drop = u[j] / r[j], j
            if drop < 0:
                return None  # z = 0 and no dual step: inconsistent rows
            for j in (0, 1, 2):
                u[j] -= t1 * r[j]
            up += t1
            del act[drop], u[drop]


def _accept3(rows, offsets, v, tol, homogeneous, res, act, s, gx, gy, gz):  # type: ignore[no-untyped-def]
    r"""The candidate of the active set ``act`` if it is exhaustive's answer.

    ``x`` is recomputed with :func:`project3_exhaustive`'s formulas, to the
    same floats. It is that search's answer when (i) it is one of its
    candidates (a violated row, the sign tests, independent normals), (ii)
    every slack at ``x`` is ``>= -tol``, and (iii) no closer candidate has
    its slacks ``>= -tol``. For (iii), with the multipliers :math:`\lambda >
    0` of ``S`` and :math:`\Lambda = \sum \lambda_i`, any ``y`` whose slacks on
    ``S`` are ``>= -tol`` has :math:`\|y - v\|^2 \ge \|x - v\|^2 + \|y - x\|^2
    - 2 \Lambda\,tol`, so a closer candidate lies within :math:`\rho =
    \sqrt{2 \Lambda\,tol}` of ``x`` and its own active rows have slacks below
    :math:`\rho` at ``x``. Hence each row outside ``S`` must have a slack above
    :math:`\rho` at ``x``, and the projections onto the proper subsets of
    ``S`` (the candidates left) must each violate a row of ``S`` by more than
    ``tol``. The slacks at ``x`` are bounded with ``s``, those at
    Goldfarb-Idnani's own point ``g``, which is :math:`\|g - x\|_1` (a rounding
    error) away. Tolerances are widened by rounding allowances (``1e-14`` of
    the problem's scale, ``1e-14`` of its square for the distances).
    """
    vx, vy, vz = v
    k = len(act)
    sc = abs(vx) + abs(vy) + abs(vz)
    if k == 1:
        i = act[0]
        ri = res[i]
        if not ri < -tol:
            return None
        ax, ay, az = rows[i]
        x, y, z = vx - ri * ax, vy - ri * ay, vz - ri * az
        lam = -ri
        sc += lam if homogeneous else lam + abs(offsets[i])
        mu = tol + 1e-14 * sc
    elif k == 2:  # (either order of the pair gives exhaustive's floats)
        i, j = act
        ri, rj = res[i], res[j]
        ax, ay, az = rows[i]
        bx, by, bz = rows[j]
        c = ax * bx + ay * by + az * bz
        ei, ej = ri - c * rj, rj - c * ri
        if not (ei < 0.0 and ej < 0.0 and (ri < -tol or rj < -tol)):
            return None  # multipliers -e / |d|^2 > 0, a violated row
        dx = ay * bz - az * by
        dy = az * bx - ax * bz
        dz = ax * by - ay * bx
        dd = dx * dx + dy * dy + dz * dz
        if dd < PARALLEL * PARALLEL:
            return None
        lam = -(ei + ej) / dd
        if homogeneous:
            px = py = pz = 0.0
            sc += lam
        else:
            bi, bj = offsets[i], offsets[j]
            px = (bi * (by * dz - bz * dy) + bj * (dy * az - dz * ay)) / dd
            py = (bi * (bz * dx - bx * dz) + bj * (dz * ax - dx * az)) / dd
            pz = (bi * (bx * dy - by * dx) + bj * (dx * ay - dy * ax)) / dd
            sc += lam + abs(bi) + abs(bj)
        mu = tol + 1e-14 * sc
        # the projection onto either plane (if violated) violates the other row
        if (ri < -tol and not ej < -mu) or (rj < -tol and not ei < -mu):
            return None
        t = ((vx - px) * dx + (vy - py) * dy + (vz - pz) * dz) / dd
        x, y, z = px + t * dx, py + t * dy, pz + t * dz
    else:
        i, j, k3 = sorted(act)
        ri, rj, rk = res[i], res[j], res[k3]
        if not (ri < -tol or rj < -tol or rk < -tol):
            return None
        a, b, c = rows[i], rows[j], rows[k3]
        bc, ca, ab = _cross(b, c), _cross(c, a), _cross(a, b)
        det = a[0] * bc[0] + a[1] * bc[1] + a[2] * bc[2]
        if abs(det) < DEPENDENT:
            return None
        oi, oj, ok = offsets[i], offsets[j], offsets[k3]
        x = (oi * bc[0] + oj * ca[0] + ok * ab[0]) / det
        y = (oi * bc[1] + oj * ca[1] + ok * ab[1]) / det
        z = (oi * bc[2] + oj * ca[2] + ok * ab[2]) / det
        ex, ey, ez = x - vx, y - vy, z - vz
        li = (ex * bc[0] + ey * bc[1] + ez * bc[2]) / det
        lj = (ex * ca[0] + ey * ca[1] + ez * ca[2]) / det
        lk = (ex * ab[0] + ey * ab[1] + ez * ab[2]) / det
        lam = li + lj + lk
        sc += abs(lam) + abs(oi) + abs(oj) + abs(ok)
        mu = tol + 1e-14 * sc
        d2 = det * det
        # the line of two of the rows violates the third by lambda det^2 / |d|^2
        # (so every multiplier is positive: exhaustive's sign test holds)
        if not (
            lk * d2 > mu * (ab[0] * ab[0] + ab[1] * ab[1] + ab[2] * ab[2])
            and li * d2 > mu * (bc[0] * bc[0] + bc[1] * bc[1] + bc[2] * bc[2])
            and lj * d2 > mu * (ca[0] * ca[0] + ca[1] * ca[1] + ca[2] * ca[2])
        ):
            return None
        # and the plane of one (violated) row violates one of the other two
        cij = a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
        cik = a[0] * c[0] + a[1] * c[1] + a[2] * c[2]
        cjk = b[0] * c[0] + b[1] * c[1] + b[2] * c[2]
        if (
            (ri < -tol and not (rj - cij * ri < -mu or rk - cik * ri < -mu))
            or (rj < -tol and not (ri - cij * rj < -mu or rk - cjk * rj < -mu))
            or (rk < -tol and not (ri - cik * rk < -mu or rj - cjk * rk < -mu))
        ):
            return None
    # slacks at x are those at g within delta: the active rows' are >= -tol,
    # every other row's above rho
    delta = abs(gx - x) + abs(gy - y) + abs(gz - z) + 1e-14 * sc
    for i in act:
        if s[i] - delta < -tol:
            return None
        s[i] = _INF
    rho = (2.0 * lam * mu + 1e-14 * sc * sc) ** 0.5 * 1.000001
    bound = rho + delta
    for si in s:  # (min(s) costs ~0.7 us on the benchmark's CPython 3.11)
        if si < bound:
            return None
    return (x, y, z)


def _accept_origin(rows, v, tol, res, act, g, dx, dy, dz, lo):  # type: ignore[no-untyped-def]
    r"""The origin (``b = 0``, three active rows) if it is exhaustive's answer.

    ``act`` is in Goldfarb-Idnani's order, :math:`d = \hat a_{act_0} \times
    \hat a_{act_1}`, ``g`` the triple product with the third normal and ``lo``
    the smallest residual of ``v``. The multipliers (:math:`-v = \sum_{i \in S}
    \lambda_i \hat a_i`, by Cramer's rule) must be positive beyond their
    rounding error. A candidate ``y`` that the search would sort before the
    origin and find feasible within ``tol`` has :math:`\|y\|^2 < 2 v^T y +
    \epsilon` (:math:`\epsilon`: rounding of the distances), hence, with
    :math:`w = \hat A_S y \ge -tol'` and :math:`W = \Lambda\,tol' + \epsilon
    / 2`, :math:`\lambda^T w < \epsilon / 2` and :math:`\|y\|^2 < 2 W`. ``w``
    lies in the simplex of vertices :math:`-tol' 1 + (W / \lambda_i) e_i`; the
    columns of :math:`\hat A_S^{-1}` are cross products over ``g``, so
    :math:`\|y\| \le (W / \lambda_{min} + 3\,tol') / |g|`. Call ``R`` the
    smaller bound. Every row is tight at the origin, so the candidates within
    ``R`` of it are looked for: a plane's projection is at
    :math:`\sqrt{\|v\|^2 - r_i^2}`, checked with ``lo``; the lines' by
    :func:`_scan_origin`, unless :math:`R \le` :data:`SCAN_RTOL` ``|v|``.
    """
    vx, vy, vz = v
    ax, ay, az = rows[act[0]]
    bx, by, bz = rows[act[1]]
    cx, cy, cz = rows[act[2]]
    n0 = vx * (by * cz - bz * cy) + vy * (bz * cx - bx * cz) + vz * (bx * cy - by * cx)
    n1 = vx * (cy * az - cz * ay) + vy * (cz * ax - cx * az) + vz * (cx * ay - cy * ax)
    n2 = vx * dx + vy * dy + vz * dz
    ag = abs(g)
    sc = abs(vx) + abs(vy) + abs(vz)
    err = (1e-14 * sc + 4e-15 * (abs(n0) + abs(n1) + abs(n2)) / ag) / ag
    l0, l1, l2 = -n0 / g - err, -n1 / g - err, -n2 / g - err  # lower bounds
    if not (l0 > 0.0 and l1 > 0.0 and l2 > 0.0):
        return None
    vv = vx * vx + vy * vy + vz * vz
    tau = tol + 4e-15 * sc
    w = tau * (l0 + l1 + l2 + 6.0 * err) + 1e-15 * vv
    least = l0 if l0 < l1 else l1  # (min() of floats costs ~0.7 us here)
    least = least if least < l2 else l2
    r = (w / least + 3.0 * tau) / ag
    r2 = (r * r if r * r < 2.0 * w else 2.0 * w) * 1.000001
    if lo * lo > vv - r2 - 1e-14 * vv:  # a plane's projection within R
        return None
    if r2 <= SCAN_RTOL * SCAN_RTOL * vv:
        return (0.0, 0.0, 0.0)
    return _scan_origin(rows, v, res, r2, lo)


def _scan_origin(rows, v, res, r2, lo):  # type: ignore[no-untyped-def]
    r"""The origin, unless the line of a pair of rows may pass within ``R``.

    The projection of ``v`` onto the line of rows ``p, q`` is at
    :math:`|v^T d_{pq}| / \|d_{pq}\| \ge \|v\| \ell_p \ell_q \sin\theta_{pq}`
    from the origin, where :math:`\ell_p^2 = 1 - r_p^2 / \|v\|^2` is the
    squared length of the row's projection on the plane orthogonal to ``v``
    and :math:`\theta_{pq}` the angle (mod pi) between the two projections.
    The smallest such angle is between neighbours in angular order: one sort
    of m angles bounds every pair's line away from the origin.
    """
    vx, vy, vz = v
    vv = vx * vx + vy * vy + vz * vz
    hi = max(res)
    l2min = 1.0 - max(lo * lo, hi * hi) / vv - 1e-15
    if not (l2min > 0.0 and r2 < 0.0625 * vv * l2min * l2min):
        return None
    nv = vv**0.5
    # an orthonormal basis (e, f) of the plane orthogonal to v
    if abs(vx) <= abs(vy) and abs(vx) <= abs(vz):
        ne = (vy * vy + vz * vz) ** 0.5
        ex, ey, ez = 0.0, vz / ne, -vy / ne
    elif abs(vy) <= abs(vz):
        ne = (vx * vx + vz * vz) ** 0.5
        ex, ey, ez = -vz / ne, 0.0, vx / ne
    else:
        ne = (vx * vx + vy * vy) ** 0.5
        ex, ey, ez = vy / ne, -vx / ne, 0.0
    fx = (vy * ez - vz * ey) / nv
    fy = (vz * ex - vx * ez) / nv
    fz = (vx * ey - vy * ex) / nv
    ang = sorted(
        [
            atan2(qx * fx + qy * fy + qz * fz, qx * ex + qy * ey + qz * ez) % pi
            for qx, qy, qz in rows
        ]
    )
    gap = min(min(map(sub, ang[1:], ang[:-1])), ang[0] + pi - ang[-1])
    # R + 2e-8 |v| and 2.5e-7 / l: rows with |d_pq| < 1e-7 have projections
    # within 2.5e-7 / l rad, the others lines computed to 2e-8 |v| by the search
    sine = min(1.0, ((r2 / vv) ** 0.5 + 2e-8) / l2min)
    if gap < max(asin(sine), 2.5e-7 / l2min**0.5) * 1.000001 + 1e-13 / l2min:
        return None
    return (0.0, 0.0, 0.0)


def project3_exhaustive(
    rows: Sequence[Sequence[float]],
    offsets: Sequence[float],
    v: Sequence[float],
    tol: float,
    homogeneous: bool,
) -> Vector | None:
    """Project ``v`` onto ``{x : rows x >= offsets}`` in R^3.

    Args:
        rows: Unit normals, m sequences of 3 floats.
        offsets: Unit offsets, m floats.
        v: The user's velocity, 3 floats.
        tol: Feasibility tolerance on the slacks (unit of ``v``).
        homogeneous: True when every offset is 0 (the origin is a candidate).

    Returns:
        The projection as a 3-tuple, or ``None`` when no candidate is feasible
        (the set is empty).
    """
    vx, vy, vz = v
    pairs = zip(rows, offsets, strict=False)
    res = [a[0] * vx + a[1] * vy + a[2] * vz - b for a, b in pairs]
    violated = [i for i, r in enumerate(res) if r < -tol]
    if not violated:
        return (vx, vy, vz)
    cands: list[tuple[float, float, float, float]] = []
    for i in violated:
        r = res[i]
        ax, ay, az = rows[i]
        cands.append((r * r, vx - r * ax, vy - r * ay, vz - r * az))
    cands.extend(_lines3(rows, offsets, v, res, violated, homogeneous, tol))
    if homogeneous:
        cands.append((vx * vx + vy * vy + vz * vz, 0.0, 0.0, 0.0))
    else:
        cands.extend(_vertices3(rows, offsets, v, violated, tol))
    cands.sort()
    return _first_feasible3(cands, rows, offsets, tol, homogeneous)


def _first_feasible3(cands, rows, offsets, tol, homogeneous):  # type: ignore[no-untyped-def]
    """The first candidate (in the given order) whose every slack is ``>= -tol``.

    Each slack is computed as ``a . x - b`` (``a . x`` when every offset is 0,
    the same number); a row that rejected a candidate is tried first on the
    next ones, which changes the order of the tests, not their outcome.
    """
    order = list(range(len(rows)))
    if homogeneous and not any(offsets):
        planes = [tuple(a) for a in rows]
        for _, x, y, z in cands:
            for k in order:
                ax, ay, az = planes[k]
                if ax * x + ay * y + az * z < -tol:
                    if k != order[0]:
                        order.remove(k)
                        order.insert(0, k)
                    break
            else:
                return (x, y, z)
        return None
    planes = [(a[0], a[1], a[2], b) for a, b in zip(rows, offsets, strict=False)]
    for _, x, y, z in cands:
        for k in order:
            ax, ay, az, b = planes[k]
            if ax * x + ay * y + az * z - b < -tol:
                if k != order[0]:
                    order.remove(k)
                    order.insert(0, k)
                break
        else:
            return (x, y, z)
    return None


def _pairs(m: int, violated: list[int]) -> list[tuple[int, int]]:
    """Pairs ``i < j`` of which at least one row is violated."""
    flag = [False] * m
    for i in violated:
        flag[i] = True
    return [(i, j) for i, j in combinations(range(m), 2) if flag[i] or flag[j]]


def _lines3(rows, offsets, v, res, violated, homogeneous, tol):  # type: ignore[no-untyped-def]
    r"""Projections of ``v`` onto the intersection lines of pairs of planes.

    The pairs are those of :func:`_pairs` (``i < j``, one row at least violated),
    in its order. A pair is skipped when its KKT multipliers are not both >= 0:
    with :math:`c = \hat a_i^T \hat a_j` and residuals :math:`r = \hat A v -
    \hat b`, :math:`\lambda_i = -(r_i - c r_j) / (1 - c^2)`; the projection's
    support has positive multipliers, so a pair failing the sign test is never
    the answer.
    """
    vx, vy, vz = v
    out = []
    m = len(rows)
    flag = [False] * m
    for i in violated:
        flag[i] = True
    for i in range(m - 1):
        ax, ay, az = rows[i]
        ri, fi = res[i], flag[i]
        for j in range(i + 1, m):
            if not (fi or flag[j]):
                continue
            bx, by, bz = rows[j]
            c = ax * bx + ay * by + az * bz
            rj = res[j]
            if ri - c * rj > tol or rj - c * ri > tol:
                continue
            dx = ay * bz - az * by
            dy = az * bx - ax * bz
            dz = ax * by - ay * bx
            dd = dx * dx + dy * dy + dz * dz
            if dd < PARALLEL * PARALLEL:
                continue
            if homogeneous:
                px = py = pz = 0.0
            else:
                # p0 = (b_i (a_j x d) + b_j (d x a_i)) / |d|^2: on both planes
                bi, bj = offsets[i], offsets[j]
                px = (bi * (by * dz - bz * dy) + bj * (dy * az - dz * ay)) / dd
                py = (bi * (bz * dx - bx * dz) + bj * (dz * ax - dx * az)) / dd
                pz = (bi * (bx * dy - by * dx) + bj * (dx * ay - dy * ax)) / dd
            t = ((vx - px) * dx + (vy - py) * dy + (vz - pz) * dz) / dd
            x, y, z = px + t * dx, py + t * dy, pz + t * dz
            ex, ey, ez = vx - x, vy - y, vz - z
            out.append((ex * ex + ey * ey + ez * ez, x, y, z))
    return out


def _vertices3(rows, offsets, v, violated, tol):  # type: ignore[no-untyped-def]
    r"""Vertices of triples of planes with independent normals, one row violated.

    Skipped unless the multipliers :math:`\lambda = \hat A_S^{-T} (x - v)` are all
    >= 0 (same reason as for lines).
    """
    vx, vy, vz = v
    flag = set(violated)
    out = []
    for i, j, k in combinations(range(len(rows)), 3):
        if i not in flag and j not in flag and k not in flag:
            continue
        a, b, c = rows[i], rows[j], rows[k]
        bc = _cross(b, c)
        det = a[0] * bc[0] + a[1] * bc[1] + a[2] * bc[2]
        if abs(det) < DEPENDENT:
            continue
        ca, ab = _cross(c, a), _cross(a, b)
        oi, oj, ok = offsets[i], offsets[j], offsets[k]
        x = (oi * bc[0] + oj * ca[0] + ok * ab[0]) / det
        y = (oi * bc[1] + oj * ca[1] + ok * ab[1]) / det
        z = (oi * bc[2] + oj * ca[2] + ok * ab[2]) / det
        ex, ey, ez = x - vx, y - vy, z - vz
        if (
            (ex * bc[0] + ey * bc[1] + ez * bc[2]) * det < -tol * det * det
            or (ex * ca[0] + ey * ca[1] + ez * ca[2]) * det < -tol * det * det
            or (ex * ab[0] + ey * ab[1] + ez * ab[2]) * det < -tol * det * det
        ):
            continue
        out.append((ex * ex + ey * ey + ez * ez, x, y, z))
    return out


def _cross(a: Sequence[float], b: Sequence[float]) -> Vector:
    return (
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    )


def project2(
    rows: Sequence[Sequence[float]],
    offsets: Sequence[float],
    v: Sequence[float],
    tol: float,
    homogeneous: bool,
) -> Vector | None:
    r"""Project ``v`` onto ``{x : rows x >= offsets}`` in R^2 (the planar case).

    Candidates: ``v``; its projection onto each violated row's line; the origin
    (``b = 0``) or the intersection point of each pair of non-parallel lines with
    a violated row. Same proof as in R^3 with :math:`|S| \le 2`.

    Args and Returns: as :func:`project3`, with 2-vectors.
    """
    vx, vy = v
    res = [a[0] * vx + a[1] * vy - b for a, b in zip(rows, offsets, strict=False)]
    violated = [i for i, r in enumerate(res) if r < -tol]
    if not violated:
        return (vx, vy)
    cands = [
        (res[i] * res[i], vx - res[i] * rows[i][0], vy - res[i] * rows[i][1])
        for i in violated
    ]
    if homogeneous:
        cands.append((vx * vx + vy * vy, 0.0, 0.0))
    else:
        for i, j in _pairs(len(rows), violated):
            (ax, ay), (bx, by) = rows[i], rows[j]
            det = ax * by - ay * bx
            if abs(det) < PARALLEL:
                continue
            x = (offsets[i] * by - offsets[j] * ay) / det
            y = (ax * offsets[j] - bx * offsets[i]) / det
            cands.append(((vx - x) * (vx - x) + (vy - y) * (vy - y), x, y))
    cands.sort()
    for _, x, y in cands:
        for a, b in zip(rows, offsets, strict=False):
            if a[0] * x + a[1] * y - b < -tol:
                break
        else:
            return (x, y)
    return None
