r"""The chosen candidates of a chunk, rebuilt with the one-problem formulas.

Columns are problems: a plane's projection :math:`v - r_i \hat a_i`, a line's
:math:`p_0 + t d` (:math:`p_0 = (b_i (a_j \times d) + b_j (d \times a_i)) /
|d|^2`, :math:`d = a_i \times a_j`), a vertex by Cramer's rule: the formulas of
:mod:`qpslide.methods.enumeration.planes`, written on numpy columns.
"""

from __future__ import annotations

import numpy as np

from qpslide.batch.candidates import _ORIGIN, _PAIR, _PLANE, _TRIPLE, _Table


def _rebuild_each(
    ids: np.ndarray,
    table: _Table,
    Vt: np.ndarray,
    At: np.ndarray,
    Bt: np.ndarray | None,
    R: np.ndarray,
) -> np.ndarray:
    """The chosen candidates, with the one-problem formulas. Shape (n, c).

    Args:
        ids: The chosen candidates, shape (c,).
        table: Candidate ids.
        Vt: Velocities, shape (n, c).
        At: Unit normals, shape (n, m, c) or (n, m, 1).
        Bt: Unit offsets, shape (m, c), or ``None``.
        R: Residuals, shape (m, c).
    """
    n, c = Vt.shape
    out = Vt.copy()
    kind = table.kind[ids]
    which = table.rows[ids]
    flat_A = At.reshape(n, -1)
    per_problem = At.shape[2] != 1

    def gather(sel: np.ndarray, col: int) -> tuple[np.ndarray, np.ndarray]:
        """Rows ``which[sel, col]`` of problems ``sel``: (n, s) normals, offsets."""
        idx = which[sel, col]
        flat = idx * c + sel
        a = flat_A.take(flat if per_problem else idx, axis=1)
        return a, np.zeros(sel.size) if Bt is None else Bt.take(flat)

    out[:, kind == _ORIGIN] = 0.0
    sel = np.flatnonzero(kind == _PLANE)
    if sel.size:
        a, _ = gather(sel, 0)
        out[:, sel] -= R.take(which[sel, 0] * c + sel) * a
    sel = np.flatnonzero(kind == _PAIR)
    if sel.size:
        (a, bi), (b, bj) = gather(sel, 0), gather(sel, 1)
        out[:, sel] = _line_points(a, b, bi, bj, Vt[:, sel])
    sel = np.flatnonzero(kind == _TRIPLE)
    if sel.size:
        (a, bi), (b, bj), (cc, bk) = gather(sel, 0), gather(sel, 1), gather(sel, 2)
        bc, ca, ab = _cross_cols(b, cc), _cross_cols(cc, a), _cross_cols(a, b)
        out[:, sel] = (bi * bc + bj * ca + bk * ab) / (a * bc).sum(axis=0)
    return out


def _cross_cols(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Cross products of columns, shape (3, s)."""
    return np.stack(
        [
            a[1] * b[2] - a[2] * b[1],
            a[2] * b[0] - a[0] * b[2],
            a[0] * b[1] - a[1] * b[0],
        ]
    )


def _line_points(
    a: np.ndarray, b: np.ndarray, bi: np.ndarray, bj: np.ndarray, v: np.ndarray
) -> np.ndarray:
    r"""Projections of ``v`` onto the lines of pairs of planes, shape (n, s).

    The formulas of :mod:`~qpslide.methods.enumeration`: in R^3 the point
    :math:`p_0 = (b_i (a_j \times d) + b_j (d \times a_i)) / |d|^2` plus
    :math:`t d`; in R^2 the intersection point. Columns are problems.
    """
    if a.shape[0] == 2:
        det = a[0] * b[1] - a[1] * b[0]
        return np.stack([(bi * b[1] - bj * a[1]) / det, (a[0] * bj - b[0] * bi) / det])
    d = _cross_cols(a, b)
    dd = (d * d).sum(axis=0)
    p = (bi * _cross_cols(b, d) + bj * _cross_cols(d, a)) / dd
    t = ((v - p) * d).sum(axis=0) / dd
    return p + t * d
