r"""Whether the dual active set's candidate is the exhaustive search's answer.

:func:`~qpslide.methods.enumeration.dual.project3` returns its candidate only
when these tests prove that
:func:`~qpslide.methods.enumeration.search.project3_exhaustive` would return
the same point: it is one of the search's candidates (recomputed with the
search's formulas, :mod:`~qpslide.methods.enumeration.planes`, to the same
floats), it is feasible within ``tol``, and no closer candidate is (the
multipliers bound where one could be: within :math:`\sqrt{2 \Lambda\,tol}`).
"""

from __future__ import annotations

from math import asin, atan2, pi
from operator import sub

from qpslide.methods.enumeration.planes import DEPENDENT, PARALLEL, cross, line_point

_INF = float("inf")
#: For ``b = 0``, the origin is accepted without scanning the lines of all pairs
#: when a closer, tolerance-feasible candidate could only lie within this
#: fraction of ``|v|`` of it (the accuracy qpslide demands of a QP solver).
SCAN_RTOL = 1e-7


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
            px, py, pz = line_point(rows[i], rows[j], bi, bj, (dx, dy, dz), dd)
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
        bc, ca, ab = cross(b, c), cross(c, a), cross(a, b)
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
