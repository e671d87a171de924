r"""The R^3 kernel, :func:`project3`: Goldfarb-Idnani's dual active set.

From :math:`x = v_u`, :math:`S = \emptyset`, the most violated row enters; when
its step would make an active multiplier negative that row leaves instead; it
stops when no slack is below ``-tol`` (the package's docstring says why the
answer is the projection). The candidate of the final ``S`` is returned when
:mod:`~qpslide.methods.enumeration.acceptance` proves it is
:func:`~qpslide.methods.enumeration.search.project3_exhaustive`'s answer; that
search answers otherwise.
"""

from __future__ import annotations

from collections.abc import Sequence

from qpslide.methods.enumeration.acceptance import _accept3, _accept_origin
from qpslide.methods.enumeration.planes import DEPENDENT, Vector
from qpslide.methods.enumeration.search import project3_exhaustive

_INF = float("inf")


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
