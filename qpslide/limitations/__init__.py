r"""Limitations: everything the robot must respect, as end-effector half-spaces.

The contract every limitation shares
------------------------------------
A limitation reads what the kinematics and proximity steps produced for one
control tick (a :class:`TickInput`) and turns it into rows of end-effector
velocities

.. math::  a_i^T v \ge b_i, \qquad v \in \mathbb{R}^3 \ [\mathrm{m/s}],

``v`` being the velocity of the end-effector reference point expressed in the
robot's base frame (z up). It returns them as :class:`Rows`: the normals
:math:`a_i` (shape (m, 3)), the offsets :math:`b_i` (shape (m,)) and **one label
per row** naming the limitation, e.g. ``"obstacle box0 @ link_3"``,
``"zone floor @ link_6"``, ``"self link_1/link_3"``, ``"joint 2 lower limit"``,
``"elbow singularity"``, ``"shoulder singularity"``.

* Every row is a *first-order* statement about the next tick: the rate of change
  of some scalar clearance (a distance [m], an angle [rad]) is a linear function
  of ``v`` through :math:`J^{-1}`, the inverse of the 3×3 end-effector Jacobian.
  Only that Jacobian is ever inverted; the caller passes :math:`J^{-1}` in the
  :class:`TickInput` and guarantees it is well conditioned (the singularity
  limitations exist to keep it so).
* The scale of a row is free (the solver normalises rows); its sign is not:
  :math:`a^T v > b` is the allowed side.
* ``b = 0``: no velocity toward the limitation; ``b < 0``: approach at a bounded
  rate; ``b > 0``: move away (recovering from a violation). Positive offsets can
  make rows inconsistent; the controller then answers the least-violating
  velocity.
* A row whose normal vanishes (``|a| <= ZERO_NORMAL``, e.g. a point of the
  fixed base, which no velocity can move) is not returned. If its offset was
  positive the violation cannot be corrected by any velocity: its label is put in
  :attr:`Rows.unavoidable` so that the caller can report it. A normal with a
  NaN is not a vanishing one, nor is a zero normal whose offset is NaN or
  infinite: such a row is kept, and building the problem
  (:meth:`Rows.halfspaces`) raises :class:`~qpslide.errors.InvalidInputError`.
* A limitation never mutates its input, keeps no state between ticks, and does
  not call the kinematics or the proximity step itself.

Limitations provided: :class:`~qpslide.limitations.contact.ContactLimitation`
(obstacles, zones, self-collision), :class:`~qpslide.limitations.joint_limits.
JointLimits`, :class:`~qpslide.limitations.singularity.ElbowSingularity`,
:class:`~qpslide.limitations.singularity.ShoulderSingularity`; the offsets come
from :class:`~qpslide.limitations.activation.Activation`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Protocol, runtime_checkable

import numpy as np

from qpslide._frozen import slot_filler
from qpslide.errors import InvalidInputError
from qpslide.halfspaces import HalfSpaces
from qpslide.kinematics import KinematicState
from qpslide.proximity import Proximity

#: Rows whose normal is at most this long are dropped (dimensionless for contact
#: rows, whose normals are ~1 for a point at the end-effector).
ZERO_NORMAL = 1e-9
_ZERO_SQUARE = ZERO_NORMAL**2


class TickInput:
    r"""What a limitation may read during one tick (produced by earlier steps).

    Immutable. The control tick builds it from Python floats (:meth:`_of`) and
    its arrays on first read; built from arrays (the constructor), its float
    lanes are read off them on first use. Either way the values are the same.

    The constructor copies its arrays (read-only copies of its own).

    Velocity coordinates. Rows are written over the solve's variable
    :math:`u`, with :math:`\dot q = M u`, :math:`M` = ``jacobian_inverse``:
    a limitation that knows its joint-space row :math:`g^T \dot q \ge h`
    returns :math:`a = M^T g`, :math:`b = h`. For a 3-joint arm driven in
    end-effector velocities (``jaco3``), :math:`u = v` and :math:`M = J^{-1}`
    (3 x 3); for any other arm the controller works in joint space,
    :math:`u = \dot q` and :math:`M = I_{nv}` (``joint_space`` is then true).

    Args:
        state: The kinematics of the tick's configuration.
        angles: Joint angles, shape (nv,) [rad] (``robot.angles(q)``).
        jacobian: Task Jacobian :math:`J`, shape (k, nv), base frame: the
            end-effector point's (k = 3, [m/rad]) or the twist's (k = 6,
            linear rows then angular rows [rad/rad]).
        jacobian_inverse: :math:`M`, shape (nv, n): :math:`J^{-1}` (n = 3) or
            the identity (n = nv, joint space).
        det_jacobian: :math:`\det J` [m^3] (square J; NaN in joint space).
        proximities: The proximity records of the tick (distance < d_i).
        dt: The tick's duration [s], > 0.

    Attributes:
        state, angles, jacobian, jacobian_inverse, det_jacobian, proximities,
            dt: As above; the arrays are read-only.
        angle_values: ``angles`` as nv Python floats (a tuple).
        jacobian_inverse_rows: :math:`M` as nv rows of n Python floats.
        joint_space: Whether :math:`M` is the identity (rows over
            :math:`\dot q`).

    Raises:
        InvalidInputError: An array that is not finite or of the wrong shape, a
            determinant that is not finite, ``dt`` not finite and > 0, a record
            that is not a :class:`~qpslide.proximity.Proximity`.
    """

    __slots__ = (
        "_angle_values",
        "_angles",
        "_jacobian",
        "_jacobian_inverse",
        "_jacobian_inverse_rows",
        "det_jacobian",
        "dt",
        "joint_space",
        "proximities",
        "state",
    )

    state: KinematicState
    det_jacobian: float
    proximities: tuple[Proximity, ...]
    dt: float
    joint_space: bool

    def __init__(
        self,
        state: KinematicState,
        angles: np.ndarray,
        jacobian: np.ndarray,
        jacobian_inverse: np.ndarray,
        det_jacobian: float,
        proximities: tuple[Proximity, ...] = (),
        dt: float = 0.01,
    ) -> None:
        # Copies of its own, read-only: the float lanes read off them later
        # cannot go stale if the caller edits its arrays.
        angles = _finite_array(angles, "angles", 1)
        nv = angles.shape[0]
        jacobian = _finite_array(jacobian, "jacobian", 2)
        inverse = _finite_array(jacobian_inverse, "jacobian_inverse", 2)
        if (
            jacobian.shape[1] != nv
            or inverse.shape[0] != nv
            or inverse.shape[1] not in (jacobian.shape[0], nv)
        ):
            raise InvalidInputError(
                "jacobian",
                f"expected J of shape (k, {nv}) and M = J^-1 (shape ({nv}, k)) or "
                f"the identity (shape ({nv}, {nv})) for {nv} angles, got "
                f"{jacobian.shape} and {inverse.shape}",
            )
        joint_space = inverse.shape == (nv, nv) and bool((inverse == np.eye(nv)).all())
        try:
            det, step = float(det_jacobian), float(dt)
        except (TypeError, ValueError):
            det = step = math.nan
        try:
            records = tuple(proximities)
        except TypeError:
            records = (None,)
        if not (math.isfinite(det) or joint_space) or not (
            math.isfinite(step) and step > 0.0
        ):
            raise InvalidInputError(
                "dt",
                f"expected a finite det_jacobian and a finite dt > 0 [s], got "
                f"{det_jacobian!r} and {dt!r}",
            )
        if not all(isinstance(p, Proximity) for p in records):
            raise InvalidInputError(
                "proximities", "expected a sequence of qpslide Proximity records"
            )
        _fill_tick(
            self,
            angles,
            jacobian,
            inverse,
            None,
            None,
            det,
            step,
            joint_space,
            records,
            state,
        )

    @classmethod
    def _of(
        cls,
        state: KinematicState,
        angle_values: tuple[float, ...],
        jacobian_inverse_rows: tuple[tuple[float, ...], ...],
        det_jacobian: float,
        proximities: tuple[Proximity, ...],
        dt: float,
        jacobian: np.ndarray | None = None,
        joint_space: bool = False,
    ) -> TickInput:
        """The control tick's input from floats (hot path, unchecked).

        ``jacobian`` defaults to ``state.ee_jacobian``; ``joint_space`` says
        that ``jacobian_inverse_rows`` are the identity's.
        """
        tick = cls.__new__(cls)
        _fill_tick(
            tick,
            None,
            jacobian,
            None,
            jacobian_inverse_rows,
            angle_values,
            det_jacobian,
            dt,
            joint_space,
            proximities,
            state,
        )
        return tick

    def _keep(self, slot: str, value: object) -> None:
        _TICK_SLOTS[slot](self, value)

    @property
    def angles(self) -> np.ndarray:
        """Joint angles [rad], shape (nv,)."""
        if self._angles is None:
            self._keep("_angles", _readonly(np.array(self._angle_values, dtype=float)))
        return self._angles  # type: ignore[return-value]

    @property
    def angle_values(self) -> tuple[float, ...]:
        """Joint angles [rad] as nv Python floats."""
        if self._angle_values is None:
            values = np.asarray(self._angles, dtype=float).reshape(-1).tolist()
            self._keep("_angle_values", tuple(values))
        return self._angle_values  # type: ignore[return-value]

    @property
    def jacobian(self) -> np.ndarray:
        """:math:`J`, shape (k, nv), base frame (module docstring)."""
        if self._jacobian is None:
            self._keep("_jacobian", self.state.ee_jacobian)
        return self._jacobian  # type: ignore[return-value]

    @property
    def jacobian_inverse(self) -> np.ndarray:
        """:math:`M` (:math:`J^{-1}` [rad/m] or the identity), shape (nv, n)."""
        if self._jacobian_inverse is None:
            array = np.array(self._jacobian_inverse_rows, dtype=float)
            self._keep("_jacobian_inverse", _readonly(array))
        return self._jacobian_inverse  # type: ignore[return-value]

    @property
    def jacobian_inverse_rows(self) -> tuple[tuple[float, ...], ...]:
        """:math:`M` as nv rows of n Python floats."""
        if self._jacobian_inverse_rows is None:
            rows = np.asarray(self._jacobian_inverse, dtype=float).tolist()
            self._keep("_jacobian_inverse_rows", tuple(map(tuple, rows)))
        return self._jacobian_inverse_rows  # type: ignore[return-value]

    def __setattr__(self, name: str, value: object) -> None:
        raise AttributeError(f"a TickInput is immutable (cannot set {name!r})")

    def __delattr__(self, name: str) -> None:
        raise AttributeError(f"a TickInput is immutable (cannot delete {name!r})")

    def __reduce__(self) -> tuple[object, tuple[object, ...]]:
        """Pickle and copy through the constructor, with the arrays."""
        return (
            TickInput,
            (
                self.state,
                self.angles,
                self.jacobian,
                self.jacobian_inverse,
                self.det_jacobian,
                self.proximities,
                self.dt,
            ),
        )  # joint_space is read off the identity again

    def __repr__(self) -> str:
        return (
            f"TickInput(angles={list(self.angle_values)!r}, "
            f"det_jacobian={self.det_jacobian!r}, "
            f"proximities={len(self.proximities)}, dt={self.dt!r})"
        )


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
        a = _readonly(a)
        b = _readonly(np.array(offsets, dtype=float).reshape(-1))
        _fill(self, None, a, b, tuple(labels), tuple(unavoidable), ())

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
        _fill(rows, floats, None, None, labels, unavoidable, slowed)
        return rows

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
            object.__setattr__(self, "_normals", _readonly(array))
        return self._normals  # type: ignore[return-value]

    @property
    def offsets(self) -> np.ndarray:
        """:math:`b_i`, shape (m,), read-only."""
        if self._offsets is None:
            array = np.array(self._floats[1], dtype=float)  # type: ignore[index]
            object.__setattr__(self, "_offsets", _readonly(array))
        return self._offsets  # type: ignore[return-value]

    @property
    def dimension(self) -> int | None:
        """n, the length of every normal; ``None`` when there is no row."""
        normals = self.floats()[0]
        return len(normals[0]) if normals else None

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
        _fill(
            rows,
            None,
            _readonly(normals),
            _readonly(offsets),
            labels,
            unavoidable,
            slowed,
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
                tuple(lab for p in parts for lab in p.labels),
                tuple(lab for p in parts for lab in p.unavoidable),
                tuple(lab for p in parts for lab in p.slowed),
            )
        normals: tuple = ()
        offsets: tuple = ()
        for p in parts:
            a, b = p.floats()
            normals += a
            offsets += b
        return cls._of(
            (normals, offsets),
            tuple(lab for p in parts for lab in p.labels),
            tuple(lab for p in parts for lab in p.unavoidable),
            tuple(lab for p in parts for lab in p.slowed),
        )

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
        if self._floats is None:  # built from arrays: read them
            if not self._offsets.size or not self._offsets.max() > 0.0:
                return self
        normals, offsets = self.floats()
        if not offsets or not max(offsets) > 0.0:
            return self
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


def _readonly(a: np.ndarray) -> np.ndarray:
    a.setflags(write=False)
    return a


def _finite_array(value: object, name: str, ndim: int) -> np.ndarray:
    """A read-only float copy of ``value``, checked finite and of rank ``ndim``."""
    try:
        array = np.array(value, dtype=float)
    except (TypeError, ValueError, OverflowError):
        array = np.full(0, np.nan)
    if array.ndim != ndim or not array.size or not np.isfinite(array).all():
        raise InvalidInputError(
            name, f"expected a finite {ndim}-D array of numbers, got {value!r}"
        )
    return _readonly(array)


#: Fills a new ``Rows``'s slots (its ``__setattr__`` refuses every assignment).
_fill = slot_filler(
    Rows, ("_floats", "_normals", "_offsets", "labels", "unavoidable", "slowed")
)
#: The same for a ``TickInput``, and each slot's setter for the values it builds
#: on first read.
_fill_tick = slot_filler(
    TickInput,
    (
        "_angles",
        "_jacobian",
        "_jacobian_inverse",
        "_jacobian_inverse_rows",
        "_angle_values",
        "det_jacobian",
        "dt",
        "joint_space",
        "proximities",
        "state",
    ),
)
_TICK_SLOTS = {name: TickInput.__dict__[name].__set__ for name in TickInput.__slots__}


_EMPTY = Rows(np.zeros((0, 3)), np.zeros(0), ())


@runtime_checkable
class Limitation(Protocol):
    """Anything that turns a tick's input into end-effector rows."""

    def rows(self, tick: TickInput) -> Rows:
        """The rows of this limitation for this tick (see the module docstring)."""
        ...


__all__ = ["ZERO_NORMAL", "Limitation", "Rows", "TickInput"]
