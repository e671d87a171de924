"""The batch's input checked: shapes, finiteness, scales, normals, tolerance."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from qpslide.errors import InvalidInputError
from qpslide.halfspaces import MIN_NORMAL_NORM
from qpslide.sliding import FEAS_RTOL, MAX_SCALE

#: How many problems an error message lists.
MAX_LISTED = 10


def _check_inputs(
    v_users: ArrayLike, normals: ArrayLike, offsets: ArrayLike | None
) -> tuple[np.ndarray, np.ndarray, np.ndarray | None, bool | np.ndarray]:
    """Check shapes and finiteness (rows per problem: in :func:`_unit_rows`).

    Returns:
        ``(V, A, b, hom)``: V shape (N, n); A shape (m, n) or (N, m, n); b
        ``None`` (zeros), shape (m,) or (N, m); hom a bool for the whole batch,
        or a bool array of shape (N,), True where a problem's b is 0.
    """
    V = _real_array(v_users, "v_users")
    if V.ndim != 2:
        raise InvalidInputError(
            "v_users",
            f"expected shape (N, n), got {V.shape}; for one problem use qpslide.slide",
        )
    N, n = V.shape
    if n not in (2, 3):
        raise InvalidInputError(
            "v_users",
            f"the batched enumeration works in R^2 and R^3, got n = {n}; use "
            "qpslide.solve(..., method='qp') on each problem",
        )
    A = _real_array(normals, "normals")
    if A.ndim not in (2, 3) or A.shape[-1] != n or (A.ndim == 3 and A.shape[0] != N):
        raise InvalidInputError(
            "normals", f"expected shape (m, {n}) or ({N}, m, {n}), got {A.shape}"
        )
    m = A.shape[-2]
    b = None if offsets is None else _real_array(offsets, "offsets")
    if b is not None and b.shape not in ((m,), (N, m)):
        raise InvalidInputError(
            "offsets", f"expected shape ({m},) or ({N}, {m}), got {b.shape}"
        )
    for array, name, largest in (
        (V, "v_users", 0.5 * MAX_SCALE),  # then |v| < MAX_SCALE (n <= 3)
        (b, "offsets", MAX_SCALE * MIN_NORMAL_NORM),  # then |b| / |a| < MAX_SCALE
    ):
        if array is None:
            continue
        if not np.isfinite(array).all():
            raise InvalidInputError(name, "contains NaN or inf")
        if array.size and not np.abs(array).max() < largest:
            raise InvalidInputError(
                name,
                f"values of {largest:.0e} or more: the solvers square the scale "
                f"(qpslide.sliding.MAX_SCALE = {MAX_SCALE:.0e}) and would overflow; "
                "scale the problem (other units)",
            )
    if A.ndim == 2:
        if not np.isfinite(A).all():
            raise InvalidInputError("normals", "contains NaN or inf")
        with np.errstate(over="ignore"):
            norms = np.sqrt(np.einsum("ij,ij->i", A, A))
        if not np.isfinite(norms).all():
            raise InvalidInputError("normals", "a row's norm overflows; scale it down")
        short = np.flatnonzero(norms < MIN_NORMAL_NORM)
        if short.size:
            raise InvalidInputError(
                "normals",
                f"rows {short.tolist()} have a zero normal (norm < {MIN_NORMAL_NORM});"
                " a limitation needs a direction: drop the row",
            )
    if b is None or not b.any():
        return V, A, None, True
    if b.ndim == 1:
        return V, A, b, False
    hom = ~b.any(axis=1)
    return V, A, b, (bool(hom[0]) if hom.all() or not hom.any() else hom)


def _real_array(value: ArrayLike, argument: str) -> np.ndarray:
    if np.iscomplexobj(value):
        raise InvalidInputError(argument, "complex values are not velocities")
    try:
        return np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as err:
        raise InvalidInputError(
            argument, f"not an array of real numbers ({err})"
        ) from err


def _relative_tolerance(tol_rtol: float | None) -> float:
    if tol_rtol is None:
        return FEAS_RTOL
    try:
        rho = float(tol_rtol)
    except (TypeError, ValueError) as err:
        raise InvalidInputError("tol_rtol", f"expected a number ({err})") from err
    if not math.isfinite(rho) or rho < 0.0:
        raise InvalidInputError("tol_rtol", f"expected a finite number >= 0, got {rho}")
    return rho + 0.0  # never -0.0: the margins' sign bits are read


def _unit_rows(A_c: np.ndarray, offset: int) -> tuple[np.ndarray, np.ndarray]:
    """Validate and normalise a chunk's rows: (n, m, c) unit normals, (m, c) norms."""
    At = A_c.transpose(2, 1, 0).copy()  # a copy: normalised in place below
    norms = At[0] * At[0]
    for comp in range(1, At.shape[0]):
        norms += At[comp] * At[comp]
    if not np.isfinite(norms).all():
        if not np.isfinite(At).all():
            raise InvalidInputError("normals", "contains NaN or inf")
        raise InvalidInputError("normals", "a row's norm overflows; scale it down")
    np.sqrt(norms, out=norms)
    if norms.min() < MIN_NORMAL_NORM:
        rows, problems = np.nonzero(norms < MIN_NORMAL_NORM)
        order = np.lexsort((rows, problems))[:MAX_LISTED]
        listed = [(int(problems[k]) + offset, int(rows[k])) for k in order]
        raise InvalidInputError(
            "normals",
            f"(problem, row) pairs {listed} have a zero normal (norm < "
            f"{MIN_NORMAL_NORM}); a limitation needs a direction: drop the row",
        )
    At /= norms
    return At, norms
