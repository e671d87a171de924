"""A shape's fields checked: finite vectors, lengths > 0, rotations and names.

Every obstacle and zone checks its fields here at construction: a non-finite
number, a non-positive size, a wrong shape or a rotation that is not a proper
rotation raises :class:`qpslide.errors.InvalidInputError`. The checked values are
read-only arrays (world frame, z up, [m]).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from qpslide.checks import as_array, positive, read_only
from qpslide.errors import InvalidInputError

#: Accepted departure of a rotation from orthonormality, ``max|R^T R - I|``.
ROTATION_TOL = 1e-6


def finite(argument: str, value: ArrayLike, shape: tuple[int, ...]) -> np.ndarray:
    """Return ``value`` as a read-only float array of ``shape`` with finite entries."""
    return read_only(as_array(value, argument, shape))


def positive_length(argument: str, value: object) -> float:
    """Return ``value`` as a finite float > 0 [m]."""
    return positive(argument, value, "m")


def unit(argument: str, value: ArrayLike) -> np.ndarray:
    """Return ``value`` (shape (3,)) divided by its norm; it must not be zero."""
    vector = finite(argument, value, (3,))
    norm = float(np.linalg.norm(vector))
    if norm < 1e-12:
        raise InvalidInputError(argument, "must be a non-zero direction vector")
    return read_only(vector / norm)


def proper_rotation(argument: str, value: ArrayLike | None) -> np.ndarray:
    """Validate a rotation matrix (world from shape), shape (3, 3).

    Accepted when ``max|R^T R - I| <=`` :data:`ROTATION_TOL` and ``det R > 0``;
    the nearest proper rotation ``U V^T`` (from the SVD ``R = U S V^T``) is
    stored. ``None`` is the identity.
    """
    if value is None:
        return read_only(np.eye(3))
    matrix = finite(argument, value, (3, 3))
    error = float(np.abs(matrix.T @ matrix - np.eye(3)).max())
    if error > ROTATION_TOL or np.linalg.det(matrix) <= 0.0:
        raise InvalidInputError(
            argument,
            f"must be a proper rotation (orthonormal, det +1); max|R^T R - I| = "
            f"{error:.2e}, det = {np.linalg.det(matrix):.3f}",
        )
    u, _, vt = np.linalg.svd(matrix)
    return read_only(u @ vt)


def shape_name(value: object) -> str | None:
    """``value`` if it is a non-empty string or ``None`` (the scene names it)."""
    if value is None or (isinstance(value, str) and value):
        return value
    raise InvalidInputError(
        "name", f"must be a non-empty string or None, got {value!r}"
    )


def box_fields(box: object) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Validate and store ``center``, ``size`` and ``rotation`` of a box-shaped item.

    Shared by :class:`~qpslide.geometry.Box` and
    :class:`~qpslide.geometry.BoxZone`: the same fields, the same checks.

    Returns:
        ``(center, size, rotation)``: shapes (3,) [m], (3,) [m] (full side
        lengths, each > 0) and (3, 3), read-only.
    """
    center = finite("center", box.center, (3,))  # type: ignore[attr-defined]
    size = finite("size", box.size, (3,))  # type: ignore[attr-defined]
    if (size <= 0.0).any():
        raise InvalidInputError("size", f"side lengths must be > 0 [m], got {size}")
    rotation = proper_rotation("rotation", box.rotation)  # type: ignore[attr-defined]
    for key, value in (("center", center), ("size", size), ("rotation", rotation)):
        object.__setattr__(box, key, value)
    shape_name(box.name)  # type: ignore[attr-defined]
    return center, size, rotation
