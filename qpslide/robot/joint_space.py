"""The joint space of an arm: configurations, angles, limits, integration.

Conventions:
    * ``q`` is a Pinocchio configuration, shape (nq,). A continuous (unbounded)
      revolute joint takes two entries ``(cos θ, sin θ)`` and one velocity dof,
      so ``q = zeros(nq)`` is in general *not* a configuration.
    * "Angles" are one number per velocity dof, shape (nv,): the joint value for
      revolute/prismatic joints, ``atan2(sin θ, cos θ) ∈ (−π, π]`` for
      continuous ones (whose limits are ``±inf``).

``check_configuration`` accepts a joint ``JOINT_LIMIT_TOLERANCE`` beyond its limits
and ``|cos² + sin² − 1| <= NORM_TOLERANCE`` for continuous joints, so that a
configuration read back from a controller or clamped in floating point passes.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from qpslide import checks
from qpslide.errors import ConfigurationError, InvalidInputError, ModelError

JOINT_LIMIT_TOLERANCE = 1e-6
"""Slack [rad or m] beyond a joint limit still accepted by ``check_configuration``."""
NORM_TOLERANCE = 1e-6
"""Accepted ``|cos^2 + sin^2 - 1|`` of a continuous joint's pair."""


def frozen(a: object) -> np.ndarray:
    """``a`` as a new read-only float array."""
    a = np.array(a, dtype=float)
    a.flags.writeable = False
    return a


class JointSpace:
    """The configurations of a model's joints (revolute, prismatic, continuous).

    The base of :class:`~qpslide.robot.arm.Robot`. A subclass sets ``model``
    (a ``pin.Model``), ``name``, ``nq`` and ``nv``, then calls
    :meth:`_index_joints`, which sets:

    Attributes:
        joint_names: Name of the joint of each velocity dof, length nv.
        lower: Lower angle limits [rad or m]; ``-inf`` if continuous. Shape (nv,).
        upper: Upper angle limits [rad or m]; ``+inf`` if continuous. Shape (nv,).
    """

    model: pin.Model
    name: str
    nq: int
    nv: int

    def _index_joints(self) -> None:
        """Index the model's joints (see the class docstring); raise if unsupported."""
        m = self.model
        plain_v, plain_q, cont_v, cont_q = [], [], [], []
        names, lower, upper = [], [], []
        for j in range(1, m.njoints):
            jm = m.joints[j]
            if jm.nv != 1 or jm.nq not in (1, 2):
                raise ModelError(
                    f"joint {m.names[j]!r} ({jm.shortname()}) is not supported: "
                    "qpslide handles revolute, prismatic and continuous joints; "
                    "lock it with locked_joints"
                )
            names.append(m.names[j])
            if jm.nq == 1:
                plain_v.append(jm.idx_v)
                plain_q.append(jm.idx_q)
                lower.append(m.lowerPositionLimit[jm.idx_q])
                upper.append(m.upperPositionLimit[jm.idx_q])
            else:
                cont_v.append(jm.idx_v)
                cont_q.append(jm.idx_q)
                lower.append(-np.inf)
                upper.append(np.inf)
        self.joint_names = tuple(names)
        self.lower, self.upper = frozen(lower), frozen(upper)
        self._plain_v, self._plain_q = np.array(plain_v, int), np.array(plain_q, int)
        self._cont_v, self._cont_c = np.array(cont_v, int), np.array(cont_q, int)
        self._cont_s = self._cont_c + 1
        self._names_v = np.array(names)
        self._plain_lo = self.lower[self._plain_v]
        self._plain_hi = self.upper[self._plain_v]
        # Python-float copies for the hot path of check_configuration: the
        # bounds are the same float64 sums the numpy check compares against.
        self._fast_plain = [
            (i, lo - JOINT_LIMIT_TOLERANCE, hi + JOINT_LIMIT_TOLERANCE)
            for i, lo, hi in zip(
                self._plain_q.tolist(),
                self._plain_lo.tolist(),
                self._plain_hi.tolist(),
                strict=True,
            )
        ]
        self._fast_angles = (
            list(zip(plain_v, plain_q, strict=True)),
            list(zip(cont_v, cont_q, strict=True)),
        )
        self._fast_cont = list(
            zip(self._cont_c.tolist(), self._cont_s.tolist(), strict=True)
        )

    def angles(self, q: np.ndarray) -> np.ndarray:
        """Joint angles of a configuration: ``θ_k = q_k`` or ``atan2(s_k, c_k)``.

        Args:
            q: Configuration. Shape (nq,).

        Returns:
            Shape (nv,) [rad or m]; continuous joints in (−π, π].
        """
        return np.array(self.angle_values(q))

    def angle_values(self, q: np.ndarray) -> tuple[float, ...]:
        """:meth:`angles` as nv Python floats (the control tick's lane)."""
        values = self._as_q(q).tolist()
        out = [0.0] * self.nv
        plain, continuous = self._fast_angles
        for v, i in plain:
            out[v] = values[i]
        for v, c in continuous:
            out[v] = math.atan2(values[c + 1], values[c])
        return tuple(out)

    def configuration(self, angles: np.ndarray) -> np.ndarray:
        """Configuration from joint angles (inverse of :meth:`angles`).

        Args:
            angles: Shape (nv,) [rad or m].

        Returns:
            Shape (nq,): continuous joints as ``(cos θ, sin θ)``. Limits unchecked.

        Raises:
            InvalidInputError: Not numbers, wrong shape or non-finite entries.
        """
        a = checks.as_vector(angles, "angles", self.nv)
        q = np.empty(self.nq)
        q[self._plain_q] = a[self._plain_v]
        q[self._cont_c] = np.cos(a[self._cont_v])
        q[self._cont_s] = np.sin(a[self._cont_v])
        return q

    def check_configuration(self, q: np.ndarray) -> np.ndarray:
        """Check ``q`` (size, finiteness, cos/sin norm, limits) and return it.

        Args:
            q: Configuration. Shape (nq,).

        Returns:
            ``q`` as a float array. Shape (nq,).

        Raises:
            ConfigurationError: Wrong size, NaN/inf, a continuous joint's pair off
                the unit circle by more than ``NORM_TOLERANCE``, or a joint beyond
                its limits by more than ``JOINT_LIMIT_TOLERANCE``.
        """
        q = self._as_q(q)
        if self._valid_fast(q.tolist()):
            return q
        # Slow path (also the one that words the errors): numpy, every check.
        # The float pass above is kept for speed: measured on jaco3, ur5 and
        # panda, check_configuration takes 0.7-0.9 us with it, 6.6-9.7 without
        # (and integrate, by _on_circle_fast, 2.8 us against 6.7).
        self._check_on_circle(q)
        a, lo, hi = q[self._plain_q], self._plain_lo, self._plain_hi
        out = np.flatnonzero(
            (a < lo - JOINT_LIMIT_TOLERANCE) | (a > hi + JOINT_LIMIT_TOLERANCE)
        )
        if out.size:
            i = out[0]
            raise ConfigurationError(
                "q",
                f"joint {self._names_v[self._plain_v[i]]} at {a[i]:.6g} is outside "
                f"its limits [{lo[i]:.6g}, {hi[i]:.6g}]",
            )
        return q

    def _check_on_circle(self, q: np.ndarray) -> None:
        """Raise unless ``q`` is finite with every (cos, sin) pair unit.

        "Unit" is ``|cos^2 + sin^2 - 1| <= NORM_TOLERANCE``.

        Raises:
            ConfigurationError: A NaN or infinite entry, or a pair off the circle.
        """
        if not np.all(np.isfinite(q)):
            raise ConfigurationError("q", f"non-finite entries in {q}")
        norm = np.hypot(q[self._cont_c], q[self._cont_s])
        bad = np.flatnonzero(np.abs(norm**2 - 1.0) > NORM_TOLERANCE)
        if bad.size:
            k = self._cont_v[bad[0]]
            raise ConfigurationError(
                "q",
                f"joint {self._names_v[k]}: (cos, sin) has norm {norm[bad[0]]:.9g}, "
                f"not 1 (within {NORM_TOLERANCE:g} on its square); build q with "
                "robot.configuration(angles)",
            )

    def _valid_fast(self, values: list[float]) -> bool:
        """True if ``values`` (q as floats) clearly passes every check.

        False means "not sure": the numpy checks then decide (and raise). The
        limit comparisons are the numpy ones on the same floats; the norm test
        only passes well inside its tolerance, so no rounding difference between
        this and the numpy test can change a verdict.
        """
        if not self._on_circle_fast(values):  # NaN, inf, off the circle
            return False
        for i, lo, hi in self._fast_plain:
            if not lo <= values[i] <= hi:
                return False
        return True

    def integrate(self, q: np.ndarray, qdot: np.ndarray, dt: float) -> np.ndarray:
        """Configuration after moving at ``qdot`` for ``dt``: ``q ⊕ (q̇ dt)``.

        Joint limits are not checked (the result may leave them: see
        :meth:`check_configuration`), but ``q`` must be a configuration: finite,
        each continuous joint's ``(cos, sin)`` unit within ``NORM_TOLERANCE`` on
        its square (Pinocchio's integration renormalises a pair to first order
        only: a pair of norm 2 would come back turned by π).

        Args:
            q: Configuration. Shape (nq,).
            qdot: Joint velocities [rad/s or m/s]. Shape (nv,).
            dt: Duration [s], a finite number (negative integrates backwards).

        Returns:
            ``pin.integrate(model, q, qdot * dt)``. Shape (nq,).

        Raises:
            ConfigurationError: ``q`` of the wrong size, not finite, or a
                (cos, sin) pair off the unit circle.
            InvalidInputError: ``qdot`` not nv finite numbers; ``dt`` not one
                finite number, or so long that ``qdot * dt`` overflows.
        """
        q = self._as_q(q)
        if not self._on_circle_fast(q.tolist()):
            self._check_on_circle(q)
        v = checks.as_vector(qdot, "qdot", self.nv)
        step = v * _duration(dt)
        if not math.isfinite(sum(step.tolist())):
            raise InvalidInputError(
                "dt", f"qdot * dt overflows (dt = {dt!r} s): give a tick of seconds"
            )
        return pin.integrate(self.model, q, step)

    def _on_circle_fast(self, values: list[float]) -> bool:
        """True if ``values`` is clearly finite and on the circle (as _valid_fast)."""
        if not math.isfinite(sum(values)):
            return False
        for c, s in self._fast_cont:
            x, y = values[c], values[s]
            if not abs(x * x + y * y - 1.0) <= 0.5 * NORM_TOLERANCE:
                return False
        return True

    def _as_q(self, q: np.ndarray) -> np.ndarray:
        if type(q) is not np.ndarray or q.dtype != np.float64:
            kind = np.asarray(q).dtype.kind  # "b" bools, "U" strings, "c" complex
            if kind not in "fiu":
                raise ConfigurationError(
                    "q", f"expected real numbers [rad or m], got {q!r}"
                )
        try:
            q = np.asarray(q, dtype=float)
        except (TypeError, ValueError):
            raise ConfigurationError("q", f"not an array of numbers: {q!r}") from None
        if q.shape != (self.nq,):
            raise ConfigurationError(
                "q",
                f"expected shape ({self.nq},) for robot {self.name!r}, got {q.shape}; "
                "continuous joints take (cos, sin): use robot.configuration(angles)",
            )
        return q


def _duration(dt: object) -> float:
    """``dt`` as a float, if it is one finite real number [s]."""
    if isinstance(dt, bool | str | bytes) or np.ndim(dt) != 0:  # type: ignore[arg-type]
        number = math.nan
    else:
        try:
            number = float(dt)  # type: ignore[arg-type]
        except (TypeError, ValueError):
            number = math.nan
    if not math.isfinite(number):
        raise InvalidInputError("dt", f"expected one finite duration [s], got {dt!r}")
    return number
