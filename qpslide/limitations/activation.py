r"""Anticipative activation: the offset ``b`` of a limitation row from its clearance.

A limitation with clearance :math:`d` (a signed distance [m] or an angle [rad]
to the limit) whose rate is :math:`\dot d = a^T v` becomes the row
:math:`a^T v \ge b(d)` as soon as :math:`d < d_i` (detection distance). Below
the safety distance :math:`d_s` (:math:`0 \le d_s < d_i`) the limitation is
violated. Two modes:

``"paper"`` (Section IV of the paper): once detected, no velocity toward it,

.. math::  b = 0 \qquad (d_s \le d < d_i).

``"damper"`` (velocity damper, Faverjon & Tournassoud 1987, Kanoun 2011): the
approach speed shrinks linearly to zero at :math:`d_s`,

.. math::  b = \max\Big(-\xi\,\frac{d - d_s}{d_i - d_s},\;
                        -\frac{d - d_s}{\Delta t}\Big) \qquad (d_s \le d < d_i),

with gain :math:`\xi` [unit/s] (the approach speed allowed at :math:`d_i`). The
second term caps the rate so that one tick of duration :math:`\Delta t` cannot
cross :math:`d_s` to first order: :math:`(d - d_s) + \Delta t\,\dot d \ge 0`.

Violation (:math:`d < d_s`, including penetration :math:`d < 0`), both modes:
the row asks the limitation to be *left* at a speed growing with the violation
and capped by ``recovery_speed`` :math:`\rho` [unit/s],

.. math::  b = \min\Big(\rho,\; \max\Big(\rho\,\frac{d_s - d}{d_i - d_s},\;
           \frac{d_s - d}{\Delta t}\Big)\Big) > 0,

continuous at :math:`d_s` (:math:`b = 0` there). Within ``tolerance``
:math:`\tau` of :math:`d_s` (:math:`d_s - \tau \le d < d_s`) the row is
:math:`b = 0` instead: such a violation is the first-order rows' own
second-order error (the controller sets :math:`\tau` to half its
``max_tick_error``, and keeps each tick's error below the other half), so
it is not approached further but not pushed out either: a zero command leaves
the arm still there. The second term asks a small
violation (below :math:`\rho\,\Delta t`) to be undone within the tick: the
second-order error of each tick (:math:`e`, always toward the surface while
sliding along it) then cannot pile up over ticks, and a clearance settles at
:math:`d_s - e` at worst instead of :math:`d_s - e\,(d_i - d_s)/(\rho\,
\Delta t)`. ``recovery_speed = 0`` gives
:math:`b = 0` (stop approaching, but do not push out). A positive offset may
conflict with other rows; the controller then takes the least-violating velocity.

What is guaranteed (to first order in :math:`\Delta t`, i.e. exactly for a
clearance that is linear in the configuration, such as a joint angle): with
``"damper"``, a clearance that starts at or above :math:`d_s` never goes below it
and decreases by at most :math:`\xi\,\Delta t` per tick; with ``"paper"``, once
detected the clearance does not decrease (it stays near the :math:`d_i - |\dot d|
\Delta t` where it was detected; :math:`d_s` is then only used for recovery).
The second-order terms (curvature of the link's motion, of the obstacle) make the
real clearance differ by :math:`O(\Delta t^2)` per tick.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from qpslide.checks import positive
from qpslide.errors import InvalidInputError

MODES = ("paper", "damper")


def _finite(name: str, value: object, *, zero_ok: bool) -> float:
    """``value`` as a float, finite and > 0 (>= 0 if ``zero_ok``), else raise."""
    return positive(name, value, "m, rad or per second", zero_ok=zero_ok)


@dataclass(frozen=True)
class Activation:
    r"""The offset rule :math:`b(d)` of a family of limitations (module docstring).

    Args:
        mode: ``"paper"`` or ``"damper"``.
        detection_distance: :math:`d_i` [m, or rad for angles], > ``safety``.
        safety_distance: :math:`d_s` [same unit], >= 0.
        gain: :math:`\xi` [unit/s], > 0: approach speed allowed at :math:`d_i`
            (``"damper"`` only; ignored by ``"paper"``).
        recovery_speed: :math:`\rho` [unit/s], >= 0: largest speed asked to leave
            a violated limitation (:math:`d < d_s`).
        tolerance: :math:`\tau` [unit], >= 0: a violation this shallow gives
            :math:`b = 0` (no push; module docstring).

    Raises:
        InvalidInputError: Unknown mode, non-finite or out-of-range numbers,
            ``safety_distance >= detection_distance``.
    """

    mode: str = "paper"
    detection_distance: float = 0.05
    safety_distance: float = 0.01
    gain: float = 0.1
    recovery_speed: float = 0.02
    tolerance: float = 0.0

    def __post_init__(self) -> None:
        if self.mode not in MODES:
            raise InvalidInputError(
                "activation", f"unknown mode {self.mode!r}; choose one of {MODES}"
            )
        d_i = _finite("detection_distance", self.detection_distance, zero_ok=False)
        d_s = _finite("safety_distance", self.safety_distance, zero_ok=True)
        if not d_s < d_i:
            raise InvalidInputError(
                "safety_distance",
                f"must be below the detection distance ({d_s} >= {d_i}): the "
                "limitation has to be detected before it is violated",
            )
        gain = _finite("damper_gain", self.gain, zero_ok=False)
        rec = _finite("recovery_speed", self.recovery_speed, zero_ok=True)
        tol = _finite("tolerance", self.tolerance, zero_ok=True)
        object.__setattr__(self, "detection_distance", d_i)
        object.__setattr__(self, "safety_distance", d_s)
        object.__setattr__(self, "gain", gain)
        object.__setattr__(self, "recovery_speed", rec)
        object.__setattr__(self, "tolerance", tol)

    def offsets(self, distances: np.ndarray, dt: float) -> np.ndarray:
        r"""Offsets :math:`b(d)` for clearances below :math:`d_i`.

        Args:
            distances: Clearances :math:`d` [unit], shape (m,); the caller keeps
                only those below ``detection_distance``.
            dt: Tick duration [s], > 0 (checked by the caller).

        Returns:
            :math:`b` [unit/s], shape (m,).
        """
        d = np.asarray(distances, dtype=float)
        d_s, span = self.safety_distance, self.detection_distance - self.safety_distance
        excess = d - d_s
        rec = self.recovery_speed
        inside = np.minimum(rec, np.maximum(rec * (-excess) / span, -excess / dt))
        inside = np.where(excess >= -self.tolerance, 0.0, inside)
        if self.mode == "paper":
            outside = np.zeros_like(d)
        else:
            outside = np.maximum(-self.gain * excess / span, -excess / dt)
        return np.where(excess >= 0.0, outside, inside)

    def offset(self, distance: float, dt: float) -> float:
        """Scalar :meth:`offsets` (Python floats, for the per-tick scalar rows)."""
        excess = distance - self.safety_distance
        span = self.detection_distance - self.safety_distance
        if excess < 0.0:
            if excess >= -self.tolerance:  # the rows' own error: not pushed
                return 0.0
            rec = self.recovery_speed
            return min(rec, max(rec * (-excess) / span, -excess / dt))
        if self.mode == "paper":
            return 0.0
        return max(-self.gain * excess / span, -excess / dt)


__all__ = ["MODES", "Activation"]
