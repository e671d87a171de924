r"""The multipliers' sign tests of the batched enumeration, branch-free.

The one-problem enumeration skips a line or a vertex whose KKT multipliers have
the wrong sign (:func:`qpslide.methods.enumeration.search.project3_exhaustive`);
these set the exclusion bits (``-1``: excluded) of the same candidates for a
chunk of problems at once, from the sign bits of ``tol``-shifted values.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np


def _exclude_wrong_signs(
    ri: np.ndarray,
    rj: np.ndarray,
    g: float,
    tol: np.ndarray,
    excluded: np.ndarray,
    u_i: np.ndarray,
    u_j: np.ndarray,
) -> None:
    r"""Exclude a line where a KKT multiplier has the wrong sign (enumeration's test).

    The line's multipliers are :math:`\mu_i = -(r_i - G_{ij} r_j) / \delta` and
    :math:`\mu_j = -(r_j - G_{ij} r_i) / \delta`; the projection's support has
    :math:`\mu > 0`, and the one-problem code skips the line where
    :math:`r_i - G_{ij} r_j > \tau` or :math:`r_j - G_{ij} r_i > \tau`.
    ``u_i`` and ``u_j`` are scratch arrays.
    """
    np.multiply(rj, g, out=u_i)
    np.subtract(ri, u_i, out=u_i)
    np.multiply(ri, g, out=u_j)
    np.subtract(rj, u_j, out=u_j)
    _exclude_signs_of(u_i, u_j, tol, excluded, u_i)


def _exclude_signs_of(
    u_i: np.ndarray,
    u_j: np.ndarray,
    tol: np.ndarray,
    excluded: np.ndarray,
    out: np.ndarray,
) -> None:
    """``excluded |= -1`` where ``max(u_i, u_j) > tol``; ``out`` is scratch."""
    np.maximum(u_i, u_j, out=out)
    np.subtract(tol, out, out=out)  # never -0.0: tol is not -0.0
    bits = out.view(np.int64)
    np.right_shift(bits, 63, out=bits)
    np.bitwise_or(excluded, bits, out=excluded)


def _exclude_negative_multipliers(
    e: np.ndarray,
    crosses: Sequence[tuple[Sequence[np.ndarray | float], np.ndarray | float]],
    tdd: np.ndarray,
    excluded: np.ndarray,
    tmp: np.ndarray,
    tmp2: np.ndarray,
) -> None:
    r"""Exclude a vertex where a KKT multiplier is below ``-tol`` (enumeration's test).

    With ``e = w - v`` the multipliers are :math:`(e^T c) / \det` for ``c`` one
    of :math:`\hat a_j \times \hat a_k`, :math:`\hat a_k \times \hat a_i`,
    :math:`\hat a_i \times \hat a_j`; the one-problem code skips the vertex when
    :math:`(e^T c) \det < -\tau \det^2` for one of them.

    Args:
        e: ``w - v``, shape (3, c).
        crosses: ``(c, s)`` pairs: the components of ``c`` (floats or arrays) and
            ``s`` with ``s = det`` (or ``-det`` when ``c`` is given negated).
        tdd: :math:`\tau \det^2`, shape (c,).
        excluded: Exclusion bits, updated.
        tmp: Scratch array of shape (c,).
        tmp2: Scratch array of shape (c,).
    """
    bits = tmp.view(np.int64)
    for cross, scale in crosses:
        np.multiply(e[0], cross[0], out=tmp)
        for comp in (1, 2):
            np.multiply(e[comp], cross[comp], out=tmp2)
            np.add(tmp, tmp2, out=tmp)
        np.multiply(tmp, scale, out=tmp)
        np.add(tmp, tdd, out=tmp)  # never -0.0: tdd >= +0
        np.right_shift(bits, 63, out=bits)
        np.bitwise_or(excluded, bits, out=excluded)
