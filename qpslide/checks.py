"""Checks of the user's input, shared by every entry point of qpslide.

Each check returns the value in the type qpslide computes with, or raises
:class:`~qpslide.errors.InvalidInputError` naming the argument (its
``argument`` attribute, and the message's first word) and saying what was
expected. Nothing is reinterpreted: a bool is not the number 1, a string is
not a number (``float("0.01")`` works, and is refused here), a string is not a
list of names, a list is not a mapping, a complex number is not a real one.

Only :mod:`qpslide.errors` is imported: every module may use these.
"""

from __future__ import annotations

import math
import os
from collections.abc import Iterable, Mapping
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike

from qpslide.errors import InvalidInputError

#: Element types that are never quantities, whatever numpy would make of them.
_NOT_NUMBERS = (bool, np.bool_, str, bytes, complex, np.complexfloating)


def read_only(array: np.ndarray) -> np.ndarray:
    """``array`` itself, made read-only: what a check validated is handed on so."""
    array.flags.writeable = False
    return array


def _has_non_number(value: object) -> bool:
    """True if a (nested) list or tuple holds a bool, string or complex entry.

    ``np.asarray([True, 0.5])`` is a float array: numpy's dtype alone misses
    a bool mixed with numbers.
    """
    if isinstance(value, (list, tuple)):
        return any(_has_non_number(item) for item in value)
    return isinstance(value, _NOT_NUMBERS)


def real_array(value: ArrayLike, argument: str) -> np.ndarray:
    """``value`` as a new float64 array of real numbers (any shape).

    Raises:
        InvalidInputError: Bools, strings, complex numbers, objects, ragged
            nesting, ints beyond the floats' range.
    """
    try:
        kind = np.asarray(value).dtype.kind
    except (TypeError, ValueError, OverflowError):
        kind = "f"  # (ragged input: numpy's own error below words it)
    if kind not in "fiu" or _has_non_number(value):  # not quantities
        raise InvalidInputError(
            argument,
            f"expected real numbers, got {value!r:.80} ({type(value).__name__})",
        )
    try:
        array = np.array(value, dtype=np.float64)
    except (TypeError, ValueError, OverflowError) as err:  # (ints beyond floats)
        raise InvalidInputError(
            argument, f"not an array of real numbers ({err})"
        ) from err
    return array


def as_vector(value: ArrayLike, argument: str, n: int | None = None) -> np.ndarray:
    """Validate a finite real vector and return it as a float64 array.

    Args:
        value: Anything numpy reads as a 1-D array of reals.
        argument: Name used in the error message.
        n: Required length, or ``None`` for any length >= 1.

    Returns:
        A new float64 array of shape (n,).

    Raises:
        InvalidInputError: Not 1-D, wrong length, complex, or not finite.
    """
    if (
        type(value) is np.ndarray
        and value.dtype == np.float64
        and value.ndim == 1
        and value.size
        and (n is None or value.shape[0] == n)
        and math.isfinite(sum(value.tolist()))  # else: the checks below
    ):
        return value.copy()
    array = real_array(value, argument)
    if array.ndim != 1 or array.size == 0:
        raise InvalidInputError(
            argument, f"expected a 1-D vector, got shape {array.shape}"
        )
    if n is not None and array.shape[0] != n:
        raise InvalidInputError(argument, f"expected length {n}, got {array.shape[0]}")
    if not np.isfinite(array).all():
        raise InvalidInputError(argument, "contains NaN or inf")
    return array


def as_array(value: ArrayLike, argument: str, shape: tuple[int, ...]) -> np.ndarray:
    """``value`` as a new float64 array of ``shape``, real and finite.

    Raises:
        InvalidInputError: Not real numbers, another shape, NaN or inf.
    """
    array = real_array(value, argument)
    if array.shape != shape:
        raise InvalidInputError(
            argument, f"expected shape {shape}, got {array.shape}; reshape the input"
        )
    if not np.isfinite(array).all():
        raise InvalidInputError(argument, f"entries must be finite, got {array}")
    return array


def number(argument: str, value: object, unit: str) -> float:
    """``value`` as a finite float [``unit``]; bools, strings, complex refused."""
    if isinstance(value, (*_NOT_NUMBERS, list, tuple, Mapping)) or (
        isinstance(value, np.ndarray) and value.ndim != 0
    ):
        raise InvalidInputError(
            argument, f"expected one number [{unit}], got {value!r:.80}"
        )
    try:
        x = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError, OverflowError):
        raise InvalidInputError(
            argument, f"expected one number [{unit}], got {value!r:.80}"
        ) from None
    if not math.isfinite(x):
        raise InvalidInputError(argument, f"expected a finite number [{unit}], got {x}")
    return x


def positive(argument: str, value: object, unit: str, zero_ok: bool = False) -> float:
    """``value`` as a finite float > 0 (>= 0 with ``zero_ok``) [``unit``].

    Bools and strings are refused: ``float(True)`` is 1.0 and ``float("1")``
    is 1.0, and neither is a quantity.
    """
    x = number(argument, value, unit)
    if not (x > 0.0 or (zero_ok and x == 0.0)):
        bound = ">= 0" if zero_ok else "> 0"
        raise InvalidInputError(
            argument, f"expected a finite number {bound} [{unit}], got {x}"
        )
    return x


def flag(argument: str, value: object) -> bool:
    """``value`` if it is ``True`` or ``False`` (numpy's bools too)."""
    if not isinstance(value, (bool, np.bool_)):
        raise InvalidInputError(argument, f"expected True or False, got {value!r:.80}")
    return bool(value)


def text(argument: str, value: object) -> str:
    """``value`` if it is a non-empty string."""
    if not isinstance(value, str) or not value:
        raise InvalidInputError(
            argument, f"expected a non-empty string, got {value!r:.80}"
        )
    return value


def path(argument: str, value: object) -> Path:
    """``value`` as a :class:`~pathlib.Path` (a string or an ``os.PathLike``)."""
    if not isinstance(value, (str, os.PathLike)) or value == "":
        raise InvalidInputError(
            argument, f"expected a file path (str or Path), got {value!r:.80}"
        )
    return Path(value)


def listed(argument: str, value: object, what: str) -> tuple[object, ...]:
    """``value`` as a tuple of its items: a list, tuple or set of them.

    Never a string (it is not a list of its characters) or a mapping (its keys
    are not obviously what was meant).

    Args:
        argument: The argument's name, for the error.
        value: The value given.
        what: What the items should be, for the error ("names (strings)").
    """
    if isinstance(value, (str, bytes, Mapping)) or not isinstance(value, Iterable):
        raise InvalidInputError(
            argument, f"expected a list of {what}, got {value!r:.80}"
        )
    return tuple(value)


def names(argument: str, value: object) -> tuple[str, ...]:
    """``value`` as a tuple of strings: a list, tuple or set of them.

    A single string is refused (it is not a list of its characters), and so
    is a mapping (its keys are not obviously what was meant).
    """
    out = listed(argument, value, "names (strings)")
    for item in out:
        if not isinstance(item, str):
            raise InvalidInputError(
                argument, f"expected names (strings), got {item!r:.80} in the list"
            )
    return out


def pairs(argument: str, value: object) -> tuple[tuple[str, str], ...]:
    """``value`` as a tuple of ``(name, name)`` pairs of strings.

    Raises:
        InvalidInputError: Not a list (a string, a mapping, a number), or an
            item that is not two strings.
    """
    out = []
    for pair in listed(argument, value, "(name, name) pairs"):
        if (
            isinstance(pair, (str, bytes, Mapping))
            or not isinstance(pair, Iterable)
            or len(items := tuple(pair)) != 2
            or not all(isinstance(name, str) for name in items)
        ):
            raise InvalidInputError(
                argument, f"{pair!r:.80} is not a (name, name) pair of strings"
            )
        out.append((items[0], items[1]))
    return tuple(out)


def values_by_name(argument: str, value: object, unit: str) -> dict[str, float]:
    """``value`` as a ``{name: finite float}`` dict; ``None`` gives ``{}``.

    Raises:
        InvalidInputError: Not a mapping (a list of names, a string), a key
            that is not a string, a value that is not one real number.
    """
    if value is None:
        return {}
    if not isinstance(value, Mapping):
        raise InvalidInputError(
            argument,
            f"expected a mapping name -> value [{unit}], e.g. {{'joint': 0.0}}, got "
            f"{value!r:.80}",
        )
    out = {}
    for key, item in value.items():
        if not isinstance(key, str):
            raise InvalidInputError(argument, f"key {key!r:.80} is not a name")
        out[key] = number(f"{argument}[{key!r}]", item, unit)
    return out


__all__ = [
    "as_array",
    "as_vector",
    "flag",
    "listed",
    "names",
    "number",
    "pairs",
    "path",
    "positive",
    "real_array",
    "text",
    "values_by_name",
]


def robot_like(argument: str, value: object) -> None:
    """``value`` is a qpslide Robot: it has capsules and their kinematics.

    Read by the modules that take a robot without importing
    :mod:`qpslide.robot` (the sensing side of the scene).

    Raises:
        InvalidInputError: It has not.
    """
    if not (hasattr(value, "kinematics") and hasattr(value, "capsules")):
        raise InvalidInputError(
            argument, f"expected a qpslide Robot, got {type(value).__name__}"
        )
