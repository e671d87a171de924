r"""The unit rows of plain, valid input on Python floats: the one-shot call's lane.

:func:`plain_unit_rows` computes what :class:`~qpslide.halfspaces.HalfSpaces`
would (:math:`\hat a_i = a_i / \|a_i\|`, :math:`\hat b_i = b_i / \|a_i\|`) without
numpy calls on tiny arrays, or declines (``None``) and leaves the input to the
constructor.
"""

from __future__ import annotations

import math

import numpy as np

from qpslide.halfspaces.problem import MIN_NORMAL_NORM

#: The element types :func:`plain_unit_rows` reads (``bool`` is left to numpy).
_PLAIN = frozenset((float, int))
_FLOAT64 = np.dtype(np.float64)


def plain_unit_rows(
    normals: object, offsets: object | None, n: int
) -> tuple[list[tuple[float, ...]], list[float], float, bool] | None:
    r"""The unit rows of plain, valid input, on Python floats; else ``None``.

    The one-shot call's lane (:func:`qpslide.slide`): the value the constructor
    would compute, without a :class:`HalfSpaces` nor numpy calls on tiny
    arrays, whose fixed costs dominate at the paper's sizes (building
    ``HalfSpaces`` from one row cost ~66 us of a ~97 us ``slide()``). It never
    raises: anything it does not vouch for (another type, a row of another
    length, NaN or inf, a normal shorter than :data:`MIN_NORMAL_NORM` or
    whose square overflows, no row at all) gives ``None``, and the caller then
    goes through the constructor, which decides and raises as it always has.
    The 3-D rows are unrolled: a loop or a builtin call per element costs
    more than the arithmetic on this interpreter.

    Args:
        normals: m rows of n numbers (``float`` or ``int``), as lists or
            tuples, or a float64 array of shape (m, n).
        offsets: m numbers (``float`` or ``int``), a float64 array of shape
            (m,), or ``None`` (zeros).
        n: The dimension every row must have (2 or 3).

    Returns:
        ``(rows, offsets, demand, homogeneous)`` as :meth:`HalfSpaces.python_rows`
        gives them: the unit normals :math:`\hat a_i` as m tuples of n floats,
        the unit offsets :math:`\hat b_i`, :math:`\max(0, \max_i \hat b_i)` and
        whether every offset is zero; or ``None``.
    """
    kind = type(normals)
    if kind is np.ndarray:
        if normals.dtype is not _FLOAT64 or normals.shape[1:] != (n,):  # type: ignore[attr-defined]
            return None
        normals, floats = normals.tolist(), True  # type: ignore[attr-defined]
    elif kind is list or kind is tuple:
        floats = False
    else:
        return None
    m = len(normals)  # type: ignore[arg-type]
    if m == 0:
        return None
    if offsets is not None:  # the container first: its rows are read below
        if type(offsets) is np.ndarray:
            if offsets.dtype is not _FLOAT64 or offsets.ndim != 1:  # type: ignore[attr-defined]
                return None
            offsets = offsets.tolist()  # type: ignore[attr-defined]
        elif type(offsets) is not list and type(offsets) is not tuple:
            return None
        if len(offsets) != m:  # type: ignore[arg-type]
            return None
    # One pass over the rows, offsets included (a second loop over the
    # offsets, with the norms kept for it, cost ~0.05 us a row more).
    units: list[tuple[float, ...]] = []
    unit_offsets: list[float] = []
    demand, i = 0.0, 0
    try:  # a row that does not unpack, or an int beyond the floats: None
        for a in normals:  # type: ignore[attr-defined]
            if not floats and type(a) is not list and type(a) is not tuple:
                return None
            if n == 3:
                x, y, z = a
                if not floats and (
                    type(x) is not float or type(y) is not float or type(z) is not float
                ):
                    if not {type(x), type(y), type(z)} <= _PLAIN:
                        return None
                    x, y, z = float(x), float(y), float(z)
                norm = math.sqrt(x * x + y * y + z * z)
            else:
                if len(a) != n or not (floats or {type(x) for x in a} <= _PLAIN):
                    return None
                a = [float(x) for x in a]
                norm = math.sqrt(sum([x * x for x in a]))
            # NaN, inf or |a|^2 overflowing (the constructor's hypot), or short
            if not MIN_NORMAL_NORM <= norm < math.inf:
                return None
            if n == 3:
                units.append((x / norm, y / norm, z / norm))
            else:
                units.append(tuple([x / norm for x in a]))
            if offsets is not None:
                b = offsets[i]  # type: ignore[index]
                if type(b) is not float and type(b) is not int:
                    return None
                if not math.isfinite(b):
                    return None
                b = b / norm
                unit_offsets.append(b)
                if b > demand:
                    demand = b
                i += 1
    except (TypeError, ValueError, OverflowError):
        return None
    if offsets is None:
        return units, [0.0] * m, 0.0, True
    return units, unit_offsets, demand, not any(unit_offsets)


__all__ = ["plain_unit_rows"]
