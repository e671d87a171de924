r"""The tick's input: what a limitation may read during one control tick.

:class:`TickInput` carries the kinematics of the tick's configuration, the joint
angles [rad], the task Jacobian :math:`J` (base frame, z up), the map
:math:`M` from the solve's variable to joint velocities (:math:`J^{-1}`, or the
identity in joint space), the proximity records and the tick's duration [s].
The contract a limitation keeps with it is in :mod:`qpslide.limitations`.
"""

from __future__ import annotations

import math

import numpy as np

from qpslide.checks import read_only
from qpslide.errors import InvalidInputError
from qpslide.kinematics import KinematicState
from qpslide.proximity import Proximity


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
        self._set(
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
        tick._set(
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

    def _set(
        self,
        angles: np.ndarray | None,
        jacobian: np.ndarray | None,
        jacobian_inverse: np.ndarray | None,
        jacobian_inverse_rows: tuple[tuple[float, ...], ...] | None,
        angle_values: tuple[float, ...] | None,
        det_jacobian: float,
        dt: float,
        joint_space: bool,
        proximities: tuple[Proximity, ...],
        state: KinematicState,
    ) -> None:
        """Set every slot once, at construction (``__setattr__`` refuses)."""
        put = object.__setattr__
        put(self, "_angles", angles)
        put(self, "_jacobian", jacobian)
        put(self, "_jacobian_inverse", jacobian_inverse)
        put(self, "_jacobian_inverse_rows", jacobian_inverse_rows)
        put(self, "_angle_values", angle_values)
        put(self, "det_jacobian", det_jacobian)
        put(self, "dt", dt)
        put(self, "joint_space", joint_space)
        put(self, "proximities", proximities)
        put(self, "state", state)

    def _keep(self, slot: str, value: object) -> None:
        """Keep a value built on first read (the record's only later write)."""
        object.__setattr__(self, slot, value)

    @property
    def angles(self) -> np.ndarray:
        """Joint angles [rad], shape (nv,)."""
        if self._angles is None:
            self._keep("_angles", read_only(np.array(self._angle_values, dtype=float)))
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
            self._keep("_jacobian_inverse", read_only(array))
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
    return read_only(array)


__all__ = ["TickInput"]
