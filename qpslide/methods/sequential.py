r"""Limitations processed one after another (the paper's Fig. 3): not simultaneous.

For ``i = 1..m`` in the given order, if row ``i`` is violated, ``v`` is replaced by
its projection onto plane ``i``:

.. math::  v \leftarrow v - \min(0, \hat a_i^T v - \hat b_i)\, \hat a_i.

One pass, as a sequential controller would do per tick. The result depends on
the row order and may violate a row processed earlier: this is what the paper's
simultaneous processing fixes. Kept as a baseline for comparisons.
"""

from __future__ import annotations

import numpy as np


def sequential_rule(A: np.ndarray, b: np.ndarray, v_u: np.ndarray) -> np.ndarray:
    """One pass of row-by-row projections.

    Args:
        A: Unit normals, shape (m, n).
        b: Unit offsets, shape (m,).
        v_u: The user's velocity, shape (n,).

    Returns:
        The velocity after the pass, shape (n,).
    """
    v = v_u.copy()
    for a, offset in zip(A, b, strict=True):
        r = float(a @ v) - offset
        if r < 0.0:
            v -= r * a
    return v
