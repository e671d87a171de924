r"""The 3-D call on Python floats, for small problems: read, project, gate.

:func:`~qpslide.sliding.slide` and :func:`~qpslide.sliding.solve` answer problems
of n = 2 or 3 and at most :data:`FAST_MAX_ROWS` rows here, without numpy calls on
the way (their per-call overhead dominates at the paper's sizes): the same
kernel (:mod:`qpslide.methods.enumeration`), the same gate of the tolerance
contract (:mod:`qpslide.sliding.contract`) written on floats, the same active
set. Anything else, bad input included, returns ``None`` and the general path
(:mod:`qpslide.sliding.general`) answers, with its errors.

The gain, measured on this 2-core machine with the float path on and off
(``FAST_MAX_ROWS = 0``), interleaved in one run, random rows with ``b <= 0``:
``slide()`` 1.8 against 26 us at m = 1, 4.7 against 36 at m = 3, 15 against 60
at m = 12, 47 against 115 at m = 30; ``solve()`` of a built problem 4.1
against 11 us at m = 3, 12 against 20 at m = 12, 41 against 50 at m = 30.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike

from qpslide.halfspaces import HalfSpaces, plain_unit_rows
from qpslide.methods import enumeration
from qpslide.result import SlidingResult
from qpslide.sliding.contract import (
    ACTIVE_RTOL,
    FEAS_RTOL,
    IRRELEVANT,
    MAX_ANSWER,
    MAX_SCALE,
    MIN_SCALE,
)

_FLOAT64 = np.dtype(np.float64)  # ``dtype is _FLOAT64``: 0.1 us, ``==``: 0.4
#: Largest m solved on Python floats end to end: the float path is the cheaper
#: one up to 64 rows at least (see the module's docstring); beyond, the
#: kernel's own cost dominates either way.
FAST_MAX_ROWS = 64


def slide_floats(
    v_user: ArrayLike, normals: ArrayLike, offsets: ArrayLike | None
) -> np.ndarray | None:
    """:func:`~qpslide.sliding.slide` by the enumeration on Python floats.

    Args:
        v_user: As :func:`~qpslide.sliding.slide` takes it.
        normals: As :func:`~qpslide.sliding.slide` takes them.
        offsets: As :func:`~qpslide.sliding.slide` takes them.

    Returns:
        The sliding velocity, shape (n,), when the input is lists or tuples of
        floats and ints (or float64 arrays) of n = 2 or 3 with at most
        :data:`FAST_MAX_ROWS` rows and the gate passes
        (:func:`~qpslide.halfspaces.plain_unit_rows`, :func:`project_gated`);
        ``None`` when the general path must answer.
    """
    vl = python_vector(v_user)
    unit = None if vl is None else plain_unit_rows(normals, offsets, len(vl))
    if unit is None or len(unit[0]) > FAST_MAX_ROWS:
        return None
    answer = project_gated(*unit, vl)
    return None if answer is None else np.array(answer[0])


def enumerate_fast(problem: HalfSpaces, v_user: object) -> SlidingResult | None:
    """:func:`~qpslide.sliding.solve` by the enumeration on Python floats.

    The same answer, gate and active set as the general path; the result's
    diagnostics (``v_user`` as an array, ``active_labels``, ``modified``) are
    built when read.

    Args:
        problem: The limitations.
        v_user: The user's velocity, as :func:`~qpslide.sliding.solve` takes it.

    Returns:
        The result, or ``None`` whenever the general path has something to
        say: bad input, a zero-scale problem, an infeasible set, a large m.
    """
    rows, offsets, demand, homogeneous = problem.python_rows()
    n = len(rows[0]) if rows else problem.n  # (the property costs ~0.4 us here)
    if (n != 2 and n != 3) or len(rows) > FAST_MAX_ROWS:
        return None
    vl = python_vector(v_user, n)
    if vl is None:
        return None
    if not rows:  # nothing limits the user
        return SlidingResult(np.array(vl), vl, (), (), "enumeration")
    answer = project_gated(rows, offsets, demand, homogeneous, vl)
    if answer is None:
        return None
    v, active = answer
    return SlidingResult(
        np.array(v), vl, active, None, "enumeration", labels=problem.labels
    )


def project_gated(  # type: ignore[no-untyped-def]
    rows, offsets, demand, homogeneous, vl
) -> tuple[tuple[float, ...], list[int]] | None:
    r"""The enumeration's answer on Python floats, gated, and its active rows.

    Args:
        rows: The unit normals, m >= 1 sequences of n floats.
        offsets: The unit offsets, m floats.
        demand: :math:`\max(0, \max_i \hat b_i)`.
        homogeneous: Whether every offset is zero.
        vl: The user's velocity, n = 2 or 3 finite floats.

    (The first four as :meth:`HalfSpaces.python_rows` gives them.)

    Returns:
        ``(velocity, active)``, the answer as a tuple of floats and the rows
        within ``ACTIVE_RTOL * s`` of tight, after the gate of the tolerance
        contract (every slack ``>= -FEAS_RTOL * s`` on unit rows, ``s =
        max(|v_u|, demand)``; rows with :math:`\hat b_i < -2 s` set aside, and
        kept only if they stay loose, as the general path does); or ``None``
        when the general path must answer: a scale outside ``[MIN_SCALE,
        MAX_SCALE)`` (0 included), an infeasible set, a failed gate, a
        set-aside row that binds.
    """
    n = len(vl)
    if n == 3:
        x, y, z = vl
        speed = math.sqrt(x * x + y * y + z * z)
        project = enumeration.project3
    else:
        x, y = vl
        speed = math.sqrt(x * x + y * y)
        project = enumeration.project2
    scale = speed if speed > demand else demand
    if not MIN_SCALE <= scale < MAX_SCALE:  # (0 included) the general path's
        return None
    tol = FEAS_RTOL * scale
    far = -IRRELEVANT * scale
    aside = False
    if not homogeneous:
        for b in offsets:
            if b < far:
                aside = True
                break
    if aside:  # set aside, as the general path does
        kept = [i for i, b in enumerate(offsets) if not b < far]
        kept_offsets = [offsets[i] for i in kept]
        v = project(
            [rows[i] for i in kept], kept_offsets, vl, tol, not any(kept_offsets)
        )
    else:
        v = project(rows, offsets, vl, tol, homogeneous)
    if v is None:
        return None
    limit = MAX_ANSWER * scale  # (< 1e146: its square is finite)
    # The gate, on every row. Index loops: zip() and enumerate() objects cost
    # 2.5 us of a 4.7 us loop over 3 rows on the benchmark's CPython 3.11.
    # (A loop of the slacks alone for slide(), which returns no active set,
    # gained 3 % of slide() at m = 1..12 and was removed.)
    if n == 3:
        x, y, z = v
        if not x * x + y * y + z * z <= limit * limit:  # the general path refuses
            return None
    else:
        x, y = v
        if not x * x + y * y <= limit * limit:
            return None
    if not aside:
        far = -math.inf
    active_tol, active, i = ACTIVE_RTOL * scale, [], 0
    if n == 3:
        for ax, ay, az in rows:
            b = offsets[i]
            slack = ax * x + ay * y + az * z - b
            if not slack >= -tol:  # (NaN too)
                return None  # the general path's gate reports it
            if slack <= active_tol:
                if b < far:  # a set-aside row binds: the general path's
                    return None
                active.append(i)
            i += 1
    else:
        for ax, ay in rows:
            b = offsets[i]
            slack = ax * x + ay * y - b
            if not slack >= -tol:
                return None
            if slack <= active_tol:
                if b < far:
                    return None
                active.append(i)
            i += 1
    return v, active


def python_vector(value: object, n: int | None = None) -> Sequence[float] | None:
    """``value`` as finite Python floats, or ``None`` (the general path judges).

    A list or tuple of floats is returned as it is (it is only read).

    Args:
        value: A list or tuple of floats and ints, or a float64 array, shape (n,).
        n: The length wanted; 2 or 3 when ``None``.

    Returns:
        ``n`` finite floats, or ``None``.
    """
    kind = type(value)
    if kind is np.ndarray:
        if value.dtype is not _FLOAT64 or value.ndim != 1:  # type: ignore[attr-defined]
            return None
        out = value.tolist()  # type: ignore[attr-defined]
    elif kind is list or kind is tuple:
        out = value
    else:
        return None
    size = len(out)  # type: ignore[arg-type]
    if size != n if n is not None else size != 3 and size != 2:
        return None
    # A 3-vector of floats checked unrolled: 0.13 us against 0.40 by the general
    # check below, 13 % of slide() at m = 1 (8 % at m = 3), measured: kept.
    if size == 3:
        x, y, z = out  # type: ignore[misc]
        if type(x) is float and type(y) is float and type(z) is float:
            return out if math.isfinite(x + y + z) else None  # type: ignore[return-value]
    if not {type(x) for x in out} <= {float, int}:  # type: ignore[attr-defined]
        return None
    try:
        out = [float(x) for x in out]  # type: ignore[attr-defined]
    except OverflowError:  # an int beyond the floats
        return None
    # (finite input whose sum overflows goes the general way too)
    return out if math.isfinite(sum(out)) else None
