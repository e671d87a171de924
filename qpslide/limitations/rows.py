r"""The rows a limitation returns: :math:`a_i^T u \ge b_i` with one label each.

:class:`Rows` drops a row whose normal vanishes (:math:`\|a_i\| \le`
:data:`ZERO_NORMAL`) and names it in ``unavoidable`` when its offset was > 0;
:meth:`Rows.halfspaces` checks the rows into the solver's
:class:`~qpslide.halfspaces.HalfSpaces`. The contract is in
:mod:`qpslide.limitations`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from qpslide.checks import read_only
from qpslide.errors import InvalidInputError
from qpslide.halfspaces import HalfSpaces

#: Rows whose normal is at most this long are dropped (dimensionless for contact
#: rows, whose normals are ~1 for a point at the end-effector).
ZERO_NORMAL = 1e-9
_ZERO_SQUARE = ZERO_NORMAL**2


class Rows:
    r"""End-effector rows :math:`a_i^T v \ge b_i` with their labels.

    Built from arrays (:meth:`build`) or from Python floats (:meth:`of_floats`,
    the control tick's lane, which never touches numpy); either way the value is
    the same and immutable, and the arrays are built on first use.

    Args:
        normals: :math:`a_i`, shape (m, 3).
        offsets: :math:`b_i`, shape (m,).
        labels: One label per row.
        unavoidable: Labels of dropped rows (zero normal) whose offset was > 0.

    Attributes:
        normals: :math:`a_i`, shape (m, 3), read-only.
        offsets: :math:`b_i`, shape (m,) [m/s times the unit of the normal].
        labels: One label per row.
        unavoidable: Labels of dropped rows (zero normal) whose offset was > 0:
            violations no end-effector velocity can reduce.
        slowed: Labels of rows whose offset :meth:`capped` lowered: violations
            the end-effector could only reduce at the asked rate by moving too
            fast.
    """

    __slots__ = ("_floats", "_normals", "_offsets", "labels", "slowed", "unavoidable")

    labels: tuple[str, ...]
    unavoidable: tuple[str, ...]
    slowed: tuple[str, ...]

    def __init__(
        self,
        normals: np.ndarray,
        offsets: np.ndarray,
        labels: Sequence[str],
        unavoidable: Sequence[str] = (),
    ) -> None:
        a = np.array(normals, dtype=float)
        if a.ndim != 2:  # one row, or no row given as []: of dimension 3
            a = a.reshape(-1, 3)
        a = read_only(a)
        b = read_only(np.array(offsets, dtype=float).reshape(-1))
        self._set(None, a, b, tuple(labels), tuple(unavoidable), ())

    @classmethod
    def _of(
        cls,
        floats: tuple[tuple, tuple],
        labels: tuple[str, ...],
        unavoidable: tuple[str, ...] = (),
        slowed: tuple[str, ...] = (),
    ) -> Rows:
        """Rows from floats the library built and checked (tuples, not copied)."""
        rows = cls.__new__(cls)
        rows._set(floats, None, None, labels, unavoidable, slowed)
        return rows

    def _set(
        self,
        floats: tuple[tuple, tuple] | None,
        normals: np.ndarray | None,
        offsets: np.ndarray | None,
        labels: tuple[str, ...],
        unavoidable: tuple[str, ...],
        slowed: tuple[str, ...],
    ) -> None:
        """Set every slot once, at construction (``__setattr__`` refuses)."""
        put = object.__setattr__
        put(self, "_floats", floats)
        put(self, "_normals", normals)
        put(self, "_offsets", offsets)
        put(self, "labels", labels)
        put(self, "unavoidable", unavoidable)
        put(self, "slowed", slowed)

    def __setattr__(self, name: str, value: object) -> None:
        raise AttributeError(f"Rows are immutable (cannot set {name!r})")

    def __delattr__(self, name: str) -> None:
        raise AttributeError(f"Rows are immutable (cannot delete {name!r})")

    def __reduce__(self) -> tuple[object, tuple[object, ...]]:
        """Pickle and copy through :meth:`_of`."""
        floats = self.floats()
        return (Rows._of, (floats, self.labels, self.unavoidable, self.slowed))

    @property
    def normals(self) -> np.ndarray:
        """:math:`a_i`, shape (m, n), read-only (no row: shape (0, 3))."""
        if self._normals is None:
            rows = self._floats[0]  # type: ignore[index]
            array = np.array(rows, dtype=float).reshape(len(rows), -1 if rows else 3)
            object.__setattr__(self, "_normals", read_only(array))
        return self._normals  # type: ignore[return-value]

    @property
    def offsets(self) -> np.ndarray:
        """:math:`b_i`, shape (m,), read-only."""
        if self._offsets is None:
            array = np.array(self._floats[1], dtype=float)  # type: ignore[index]
            object.__setattr__(self, "_offsets", read_only(array))
        return self._offsets  # type: ignore[return-value]

    @property
    def dimension(self) -> int | None:
        """n, the length of every normal; ``None`` when there is no row."""
        normals = self.floats()[0]
        return len(normals[0]) if normals else None

    @property
    def largest_offset(self) -> float:
        """The largest :math:`b_i` that is a number (``-inf`` without one).

        A NaN offset is skipped (:meth:`halfspaces` refuses it). Read off the
        arrays when the rows were built from them (the joint-space tick's),
        so that asking builds no floats.
        """
        if self._floats is None:
            offsets = self._offsets
            largest = float(np.fmax.reduce(offsets)) if offsets.size else -math.inf
            return -math.inf if math.isnan(largest) else largest
        values = self._floats[1]
        largest = max(values, default=-math.inf)  # skips a NaN but a first one
        if largest != largest:
            return max((b for b in values if b == b), default=-math.inf)
        return largest

    def floats(self) -> tuple[tuple, tuple]:
        """``(normals, offsets)`` as Python floats: m n-tuples, m floats (tuples)."""
        if self._floats is None:
            normals = tuple(map(tuple, self.normals.tolist()))
            object.__setattr__(self, "_floats", (normals, tuple(self.offsets.tolist())))
        return self._floats  # type: ignore[return-value]

    @classmethod
    def empty(cls) -> Rows:
        """No row (a shared instance with read-only arrays)."""
        return _EMPTY

    @classmethod
    def build(
        cls,
        normals: np.ndarray,
        offsets: np.ndarray,
        labels: Sequence[str],
    ) -> Rows:
        """Rows from arrays, dropping the rows with a zero normal (see module doc).

        Args:
            normals: Shape (m, n) (a single row of 3 may be given flat).
            offsets: Shape (m,).
            labels: Length m.
        """
        normals = np.array(normals, dtype=float)  # copies of its own
        if normals.ndim != 2:
            normals = normals.reshape(-1, 3)
        offsets = np.array(offsets, dtype=float).reshape(-1)
        squares = (normals * normals).sum(axis=1)  # in order: _square's sums
        if (
            normals.shape[0] == offsets.shape[0]
            and normals.shape[1] < 8  # (numpy sums 8 or more pairwise)
            and squares.size
            and squares.min() > _ZERO_SQUARE
        ):  # no row dropped (a NaN one goes the floats' way, kept)
            return cls._of_arrays(normals, offsets, tuple(labels))
        return cls.of_floats(normals.tolist(), offsets.tolist(), labels)

    @classmethod
    def _of_arrays(
        cls,
        normals: np.ndarray,
        offsets: np.ndarray,
        labels: tuple[str, ...],
        unavoidable: tuple[str, ...] = (),
        slowed: tuple[str, ...] = (),
    ) -> Rows:
        """Rows from arrays the library built and checked (kept, made read-only).

        The floats are read off them on first use (:meth:`floats`).
        """
        rows = cls.__new__(cls)
        rows._set(
            None, read_only(normals), read_only(offsets), labels, unavoidable, slowed
        )
        return rows

    @classmethod
    def of_floats(
        cls,
        normals: Sequence[Sequence[float]],
        offsets: Sequence[float],
        labels: Sequence[str],
    ) -> Rows:
        """Rows from Python floats, dropping the rows with a zero normal.

        A row with a NaN in its normal, or a zero normal with an offset that
        is not finite, is kept (see the module docstring).

        Args:
            normals: m sequences of n floats (n = 3 in end-effector
                coordinates, nv in joint space).
            offsets: m floats.
            labels: m labels.
        """
        labels = tuple(labels)
        offsets = tuple(offsets)
        rows = tuple(map(tuple, normals))
        # a NaN normal is kept: HalfSpaces refuses it (a broken limitation
        # must not vanish as if its normal were zero)
        try:  # rows of 3 (the common case) unpacked: no call a row
            keep = [not x * x + y * y + z * z <= _ZERO_SQUARE for x, y, z in rows]
        except ValueError:  # rows of another length
            keep = [not _square(row) <= _ZERO_SQUARE for row in rows]
        if all(keep):
            return cls._of((rows, offsets), labels)
        # a zero normal with a NaN or infinite offset is broken too: kept
        keep = [ok or not math.isfinite(b) for ok, b in zip(keep, offsets, strict=True)]
        unavoidable = tuple(
            lab
            for lab, ok, b in zip(labels, keep, offsets, strict=True)
            if not ok and b > 0.0
        )
        kept = [i for i, ok in enumerate(keep) if ok]
        return cls._of(
            (tuple(rows[i] for i in kept), tuple(offsets[i] for i in kept)),
            tuple(labels[i] for i in kept),
            unavoidable,
        )

    @classmethod
    def concatenate(cls, parts: Sequence[Rows]) -> Rows:
        """Stack rows of several limitations, keeping labels and order."""
        parts = [p for p in parts if p.labels or p.unavoidable]
        if not parts:
            return cls.empty()
        if len(parts) == 1:
            return parts[0]
        labels: tuple[str, ...] = ()
        unavoidable: tuple[str, ...] = ()
        slowed: tuple[str, ...] = ()
        for p in parts:  # (a few tuples: added, not read label by label)
            labels += p.labels
            unavoidable += p.unavoidable
            slowed += p.slowed
        arrays = [p._normals for p in parts]
        if (
            all(a is not None for a in arrays)
            and len({a.shape[1] for a in arrays}) == 1
        ):
            # every part built from arrays (the joint-space tick): stacked as
            # arrays, never read as floats
            return cls._of_arrays(
                np.concatenate(arrays),
                np.concatenate([p._offsets for p in parts]),
                labels,
                unavoidable,
                slowed,
            )
        normals: tuple = ()
        offsets: tuple = ()
        for p in parts:
            a, b = p.floats()
            normals += a
            offsets += b
        return cls._of((normals, offsets), labels, unavoidable, slowed)

    def capped(self, speed: float) -> Rows:
        r"""These rows, no recovery asking the end-effector for more than ``speed``.

        A row :math:`a^T v \ge b` with :math:`b > 0` (leaving a violated
        limitation) needs a speed of at least :math:`b / \|a\|` [m/s] along
        :math:`a / \|a\|`. Where the end-effector barely moves the limitation's
        point (:math:`\|a\|` tiny), that is an unbounded speed; the offset is
        then lowered to :math:`speed \cdot \|a\|`: the violation is reduced
        more slowly, never increased. The lowered rows' labels are added to
        :attr:`slowed`. Rows with :math:`b \le 0` are untouched.

        Args:
            speed: Largest end-effector speed [m/s] a recovery may ask, > 0.
        """
        if not self.largest_offset > 0.0:
            return self
        normals, offsets = self.floats()
        lowered, slowed = [], []
        for a, b, label in zip(normals, offsets, self.labels, strict=True):
            if b > 0.0:
                limit = speed * math.sqrt(_square(a))
                if b > limit:  # (False for NaN: HalfSpaces refuses those)
                    b = limit
                    slowed.append(label)
            lowered.append(b)
        if not slowed:
            return self
        return Rows._of(
            (normals, tuple(lowered)),
            self.labels,
            self.unavoidable,
            self.slowed + tuple(slowed),
        )

    def halfspaces(self, n: int = 3) -> HalfSpaces:
        """The rows as a validated :class:`~qpslide.halfspaces.HalfSpaces`.

        Args:
            n: The dimension of the velocity (3 for end-effector rows, nv for
                joint-space rows), used when there is no row; rows of another
                dimension are refused.

        Raises:
            InvalidInputError: A normal or offset that is not finite, rows of
                a dimension other than ``n``.
        """
        problem = self._array_problem() if n != 3 else None
        if problem is None:
            normals, offsets = self.floats()
            problem = HalfSpaces.of_floats(normals, offsets, self.labels, n)
        if problem.n != n:  # rows of one other dimension (mixed ones: refused)
            raise InvalidInputError(
                "rows",
                f"expected rows of dimension {n}, got {problem.n}: a limitation "
                "returned rows in other velocity coordinates than the tick's "
                "(TickInput.jacobian_inverse maps them)",
            )
        return problem

    def _array_problem(self) -> HalfSpaces | None:
        """The problem built from arrays (the joint-space solver reads arrays).

        ``None`` when the rows do not make an (m, n) array of numbers, m > 0:
        :meth:`HalfSpaces.of_floats` then decides (and raises).
        """
        if self._normals is not None:
            A, b = self._normals, self._offsets
        else:
            normals, offsets = self._floats  # type: ignore[misc]
            try:
                A = np.array(normals, dtype=float)
                b = np.array(offsets, dtype=float)
            except (TypeError, ValueError, OverflowError):
                return None
        if A.ndim != 2 or not len(A):
            return None
        return HalfSpaces.of_arrays(A, b, self.labels)

    def __len__(self) -> int:
        return len(self.labels)

    def __repr__(self) -> str:
        return f"Rows(m={len(self)}, labels={list(self.labels)!r})"


def _square(row: tuple[float, ...]) -> float:
    r""":math:`\|a\|^2` of a tuple of floats (three unpacked: the common case)."""
    if len(row) == 3:
        x, y, z = row
        return x * x + y * y + z * z
    return sum(x * x for x in row)


_EMPTY = Rows(np.zeros((0, 3)), np.zeros(0), ())

__all__ = ["ZERO_NORMAL", "Rows"]
