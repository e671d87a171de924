r"""The half-spaces :math:`A v \ge b` of one problem, validated and normalised.

:class:`HalfSpaces` checks the rows once and keeps the unit rows :math:`\hat a_i =
a_i / \|a_i\|`, :math:`\hat b_i = b_i / \|a_i\|` every solver works on (the
package's docstring, :mod:`qpslide.halfspaces`, says why).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike

from qpslide.checks import read_only
from qpslide.checks import real_array as _as_real_array
from qpslide.errors import InvalidInputError

#: Rows whose normal is shorter than this are rejected as "zero normals".
MIN_NORMAL_NORM = 1e-12


def _named(labels: object, rows: Sequence[int]) -> str:
    """`` ("label", ...)`` of ``rows`` for an error message, if labels say it."""
    if not isinstance(labels, (list, tuple)) or any(i >= len(labels) for i in rows):
        return ""
    return " (" + ", ".join(repr(str(labels[i])) for i in rows[:5]) + ")"


def _dimension(n: object) -> int:
    """``n`` of ``HalfSpaces([], n=n)``: a whole number >= 1."""
    if isinstance(n, bool) or not isinstance(n, int | np.integer) or n < 1:
        raise InvalidInputError(
            "normals",
            f"no rows ([]) and n = {n!r}: give the dimension, "
            "HalfSpaces([], n=3), or use HalfSpaces.empty(n) or np.zeros((0, n))",
        )
    return int(n)


class HalfSpaces:
    r"""The limitations :math:`A v \ge b` with a label per row.

    Args:
        normals: Row normals :math:`A`, shape (m, n). No rows: a (0, n) array,
            or an empty sequence (``[]``) with ``n`` given.
        offsets: Offsets :math:`b`, shape (m,); ``None`` means zeros. Same unit as
            ``normals @ v`` (for end-effector rows, [m/s] times the normal's unit).
        labels: One label per row saying where it came from; ``None`` gives
            ``"row 0"``, ``"row 1"``, ...
        n: The dimension of the velocity, read only when ``normals`` is an
            empty sequence (an empty list of rows is no rows, of dimension ``n``).

    Raises:
        InvalidInputError: Wrong shapes, NaN or inf, a normal shorter than
            :data:`MIN_NORMAL_NORM`, a label count that does not match, or no
            rows given as ``[]`` without a valid ``n``.

    Attributes:
        normals: :math:`A`, read-only, shape (m, n).
        offsets: :math:`b`, read-only, shape (m,).
        labels: Tuple of m strings.
        unit_normals: :math:`\hat a_i`, read-only, shape (m, n).
        unit_offsets: :math:`\hat b_i`, read-only, shape (m,).
        norms: :math:`\|a_i\|`, read-only, shape (m,).
    """

    __slots__ = (
        "_floats",
        "_n",
        "_normals",
        "_norms",
        "_offsets",
        "_python",
        "_unit_normals",
        "_unit_offsets",
        "labels",
    )

    def __init__(
        self,
        normals: ArrayLike,
        offsets: ArrayLike | None = None,
        labels: Sequence[str] | None = None,
        *,
        n: int | None = None,
    ) -> None:
        A = _as_real_array(normals, "normals")
        if A.shape == (0,):  # [] or (): no rows, of the dimension n
            A = np.zeros((0, _dimension(n)))
        if A.ndim != 2 or A.shape[1] == 0:
            raise InvalidInputError(
                "normals", f"expected a 2-D array of shape (m, n), got shape {A.shape}"
            )
        m = A.shape[0]
        finite = np.isfinite(A).all(axis=1)
        if not finite.all():
            bad = np.flatnonzero(~finite).tolist()
            raise InvalidInputError(
                "normals", f"rows {bad}{_named(labels, bad)} contain NaN or inf"
            )
        b = self._check_offsets(offsets, m, labels)
        with np.errstate(over="ignore"):  # refused below
            norms = np.sqrt(np.einsum("ij,ij->i", A, A))
            huge = np.flatnonzero(np.isinf(norms))  # |a|^2 overflowed; |a|?
            if huge.size:
                norms[huge] = np.hypot.reduce(A[huge], axis=1)
        if huge.size and not np.isfinite(norms).all():
            bad = np.flatnonzero(~np.isfinite(norms)).tolist()
            raise InvalidInputError(
                "normals",
                f"rows {bad}{_named(labels, bad)} have a norm that overflows: "
                "scale them down (only their direction counts, with b / |a|)",
            )
        short = np.flatnonzero(norms < MIN_NORMAL_NORM)
        if short.size:
            bad = short.tolist()
            raise InvalidInputError(
                "normals",
                f"rows {bad}{_named(labels, bad)} have a zero normal (norm < "
                f"{MIN_NORMAL_NORM}); a limitation needs a direction: drop the row",
            )
        with np.errstate(over="ignore"):
            self._set_arrays(A, b, norms)
        huge = np.flatnonzero(~np.isfinite(self._unit_offsets))
        if huge.size:
            bad = huge.tolist()
            raise InvalidInputError(
                "offsets",
                f"rows {bad}{_named(labels, bad)} have an offset over their normal's "
                "norm, b / |a|, that overflows: scale the offsets down (b / |a| is the "
                "row's distance in the velocity's unit)",
            )
        self.labels = self._labels(labels, m)

    def _set_arrays(self, A: np.ndarray, b: np.ndarray, norms: np.ndarray) -> None:
        self._n = A.shape[1]
        self._normals = read_only(A)
        self._offsets = read_only(b)
        self._norms = read_only(norms)
        self._unit_normals = read_only(A / norms[:, None])
        self._unit_offsets = read_only(b / norms)
        self._python = self._floats = None

    @classmethod
    def of_floats(
        cls,
        normals: Sequence[Sequence[float]],
        offsets: Sequence[float],
        labels: Sequence[str],
        n: int,
    ) -> HalfSpaces:
        """Cheapest constructor, from Python floats (the control tick's lane).

        The value of ``HalfSpaces(normals, offsets, labels)`` (the norms and
        unit rows to the last bit or one ulp: Python sums the squares in order,
        numpy's einsum may not) with the same checks: the rows are normalised on
        Python floats, copied into tuples, and the arrays built on first use;
        anything unusual (no offsets or labels, one string as labels, a row of
        another length, a non-finite value, a short normal, a label count) goes
        to the full constructor, which decides and raises as it would have.

        Args:
            normals: m sequences of n floats.
            offsets: m floats.
            labels: m labels.
            n: The dimension (used when m = 0).
        """
        m = len(normals)
        if (
            offsets is None
            or not isinstance(labels, (tuple, list))
            or len(offsets) != m
            or len(labels) != m
        ):
            return cls(normals if m else np.zeros((0, n)), offsets, labels)
        rows, units, unit_offsets, norms, demand = [], [], [], [], 0.0
        try:
            for a, b in zip(normals, offsets, strict=True):
                if n == 3:  # (another length: ValueError)
                    x, y, z = a
                    norm = math.sqrt(x * x + y * y + z * z)
                    row = (x, y, z)
                elif len(a) != n:
                    raise ValueError
                else:
                    row = tuple(a)
                    norm = math.sqrt(sum(x * x for x in row))
                if not norm >= MIN_NORMAL_NORM or not math.isfinite(norm + b):
                    raise ValueError
                rows.append(row)
                if n == 3:
                    units.append((x / norm, y / norm, z / norm))
                else:
                    units.append(tuple(x / norm for x in row))
                ub = b / norm
                unit_offsets.append(ub)
                norms.append(norm)
                if ub > demand:
                    demand = ub
        except (TypeError, ValueError):
            return cls(normals, offsets, labels)
        self = cls.__new__(cls)
        self._n = n
        self._normals = self._offsets = self._norms = None
        self._unit_normals = self._unit_offsets = None
        self._floats = (tuple(rows), tuple(offsets), tuple(norms))
        labels = tuple(labels)
        if not all(isinstance(label, str) for label in labels):
            return cls(normals, offsets, labels)  # raises, naming the label
        self._python = (units, unit_offsets, demand, not any(unit_offsets))
        self.labels = labels
        return self

    @classmethod
    def of_arrays(
        cls, normals: np.ndarray, offsets: np.ndarray, labels: tuple[str, ...]
    ) -> HalfSpaces:
        """Cheap constructor from arrays the caller owns (the joint-space tick).

        The value of ``HalfSpaces(normals, offsets, labels)``, with its checks:
        anything unusual (a non-finite value, a short normal, a norm that
        overflows, a label count) goes to the full constructor, which raises as
        it would have. The arrays are kept (made read-only), not copied.

        Args:
            normals: Shape (m, n), float64, read-only or not shared with
                anyone (a :class:`~qpslide.limitations.Rows`'s).
            offsets: Shape (m,), float64, likewise.
            labels: m strings.
        """
        m = normals.shape[0]
        if m == 0 or len(labels) != m or offsets.shape != (m,):
            return cls(normals, offsets, labels)
        # (a * a).sum adds each row's squares in order for n < 8 (numpy's
        # pairwise blocks start at 8): of_floats' norms to the last bit
        norms = np.sqrt((normals * normals).sum(axis=1))
        # NaN and inf reach the sum (a finite sum overflowing only sends the
        # rows to the full constructor, which accepts them): 3 reductions, not 5
        if not (
            math.isfinite(float(norms.sum()) + float(offsets.sum()))
            and norms.min() >= MIN_NORMAL_NORM
        ):
            return cls(normals, offsets, labels)
        self = cls.__new__(cls)
        self._set_arrays(normals, offsets, norms)
        self.labels = labels
        return self

    def _array(self, values: object, shape: tuple[int, ...]) -> np.ndarray:
        return read_only(np.array(values, dtype=np.float64).reshape(shape))

    @property
    def normals(self) -> np.ndarray:
        """:math:`A`, read-only, shape (m, n)."""
        if self._normals is None:
            self._normals = self._array(self._floats[0], (-1, self._n))  # type: ignore[index]
        return self._normals

    @property
    def offsets(self) -> np.ndarray:
        """:math:`b`, read-only, shape (m,)."""
        if self._offsets is None:
            self._offsets = self._array(self._floats[1], (-1,))  # type: ignore[index]
        return self._offsets

    @property
    def norms(self) -> np.ndarray:
        r""":math:`\|a_i\|`, read-only, shape (m,)."""
        if self._norms is None:
            self._norms = self._array(self._floats[2], (-1,))  # type: ignore[index]
        return self._norms

    @property
    def unit_normals(self) -> np.ndarray:
        r""":math:`\hat a_i`, read-only, shape (m, n)."""
        if self._unit_normals is None:
            self._unit_normals = self._array(self._python[0], (-1, self._n))  # type: ignore[index]
        return self._unit_normals

    @property
    def unit_offsets(self) -> np.ndarray:
        r""":math:`\hat b_i`, read-only, shape (m,)."""
        if self._unit_offsets is None:
            self._unit_offsets = self._array(self._python[1], (-1,))  # type: ignore[index]
        return self._unit_offsets

    @staticmethod
    def _check_offsets(
        offsets: ArrayLike | None, m: int, labels: object = None
    ) -> np.ndarray:
        if offsets is None:
            return np.zeros(m)
        b = _as_real_array(offsets, "offsets")
        if b.shape != (m,):
            raise InvalidInputError(
                "offsets", f"expected shape ({m},) to match normals, got {b.shape}"
            )
        if not np.isfinite(b).all():
            bad = np.flatnonzero(~np.isfinite(b)).tolist()
            raise InvalidInputError(
                "offsets", f"rows {bad}{_named(labels, bad)} are NaN or inf"
            )
        return b

    @staticmethod
    def _labels(labels: Sequence[str] | None, m: int) -> tuple[str, ...]:
        if labels is None:
            return tuple(f"row {i}" for i in range(m))
        if isinstance(labels, str):
            raise InvalidInputError(
                "labels", "expected a sequence of strings, got one string"
            )
        out = tuple(labels)
        wrong = [label for label in out if not isinstance(label, str)]
        if wrong:
            raise InvalidInputError(
                "labels",
                f"expected strings, got {type(wrong[0]).__name__} {wrong[0]!r:.40}; "
                "name each row, e.g. labels=['wall', 'table']",
            )
        if len(out) != m:
            raise InvalidInputError("labels", f"expected {m} labels, got {len(out)}")
        return out

    @classmethod
    def empty(cls, n: int) -> HalfSpaces:
        """No limitation on velocities of dimension ``n``."""
        return cls(np.zeros((0, n)))

    @classmethod
    def concatenate(cls, parts: Sequence[HalfSpaces]) -> HalfSpaces:
        """Stack several sets of rows of the same dimension, keeping their labels.

        Raises:
            InvalidInputError: No part, or parts of different dimensions.
        """
        if not parts:
            raise InvalidInputError("parts", "nothing to concatenate")
        dims = {p.n for p in parts}
        if len(dims) != 1:
            raise InvalidInputError(
                "parts", f"rows of different dimensions {sorted(dims)}"
            )
        return cls(
            np.vstack([p.normals for p in parts]),
            np.concatenate([p.offsets for p in parts]),
            [lab for p in parts for lab in p.labels],
        )

    def python_rows(self) -> tuple[list, list, float, bool]:
        r"""The unit rows as Python floats, for the pure-Python enumeration.

        Returns:
            ``(rows, offsets, demand, homogeneous)``: the unit normals as m
            sequences of n floats, the unit offsets as m floats, the largest
            speed a row demands, :math:`\max(0, \max_i \hat b_i)` (see
            :meth:`demand`), and whether every offset is zero. Computed once and
            kept (the value is immutable).
        """
        cached = self._python
        if cached is None:
            offsets = self.unit_offsets.tolist()
            cached = (
                self.unit_normals.tolist(),
                offsets,
                max(0.0, max(offsets, default=0.0)),
                not any(offsets),
            )
            self._python = cached
        return cached

    def demand(self) -> float:
        r"""The largest speed a row demands, :math:`\max(0, \max_i \hat b_i)`.

        A row with :math:`\hat b_i > 0` is met only by velocities of at least
        :math:`\hat b_i` along :math:`\hat a_i`: with the user's speed it sets
        the velocity scale of the problem (:func:`qpslide.solve`). Negative
        offsets never do: they only allow an approach.
        """
        if self._python is None and self._unit_offsets is not None:
            # (rows of arrays, the joint-space tick's: not the Python rows)
            return max(0.0, float(self._unit_offsets.max(initial=0.0)))
        return self.python_rows()[2]

    def subset(self, rows: Sequence[int]) -> HalfSpaces:
        """The half-spaces of ``rows`` only (indices into this set), in that order."""
        index = list(rows)
        return HalfSpaces(
            self.normals[index] if index else np.zeros((0, self.n)),
            self.offsets[index],
            [self.labels[i] for i in index],
        )

    @property
    def m(self) -> int:
        """Number of rows."""
        return len(self.labels)

    @property
    def n(self) -> int:
        """Dimension of the velocity."""
        return int(self._n)

    @property
    def homogeneous(self) -> bool:
        """True when every offset is zero: the set is a cone with apex at 0."""
        if self._python is not None:
            return self._python[3]
        return not self.offsets.any()

    def slack(self, v: np.ndarray) -> np.ndarray:
        r"""Signed distance of ``v`` to each plane, :math:`\hat a_i^T v - \hat b_i`.

        Negative entries are violated rows. Shape (m,), unit of ``v``.
        """
        return self.unit_normals @ v - self.unit_offsets

    def __len__(self) -> int:
        return self.m

    def __repr__(self) -> str:
        return f"HalfSpaces(m={self.m}, n={self.n}, labels={list(self.labels)!r})"


__all__ = ["MIN_NORMAL_NORM", "HalfSpaces"]
