r"""Joint speed caps within which no watched body's second-order error is too large.

Given the bodies whose bound :math:`\bar e` the joints' speed limits :math:`w_k`
would break (:meth:`TickError.speed_caps <qpslide.tick_error.TickError.speed_caps>`),
the caps are :math:`c_k = \min(w_k, \kappa / \sqrt{L_k})`, :math:`L_k` the longest
lever of joint :math:`k` over those bodies (a joint that moves none keeps
:math:`w_k`), with the largest :math:`\kappa` that keeps them all (bisection, 30
steps): a wrist joint, of short levers, keeps more of its speed than a shoulder
joint. :math:`A` (:func:`~qpslide.tick_error.levers.acceleration`) is
non-decreasing in :math:`\kappa` (in floating point too), so a body is evaluated
only at the middles its earlier answers leave open, first just around its own
threshold (:func:`_threshold`): the caps of the plain bisection, bit for bit, from
2-3 evaluations instead of 30.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from qpslide.tick_error.levers import Levers, acceleration


def joint_caps(
    limits: Sequence[float],
    tight: Sequence[tuple[Levers, float]],
    starts: dict[Levers, float] | None = None,
) -> tuple[float, ...]:
    r"""The caps :math:`c_k \le w_k` that keep every tight body within its budget.

    Args:
        limits: :math:`w_k`, nv joint speed limits [rad/s].
        tight: ``(levers, budget)`` of each body the limits would break, the
            budget :math:`2 \bar e / \Delta t^2` on its :math:`A` [m/s²].
        starts: Where each body's threshold was found last (:func:`_threshold`
            starts there, and it is updated): a body's threshold moves little
            from tick to tick, and its search then ends in one pass, not 2-3
            (the UR5's wall push: joint_caps 20 -> 12 us). Only a start: the
            caps are the same without it.

    Returns:
        nv caps [rad/s] (module docstring).
    """
    lever = [0.0] * len(limits)
    for lv, _ in tight:
        for k, length in lv:
            lever[k] = max(lever[k], length)
    roots = [math.sqrt(x) for x in lever]

    def capped(kappa: float) -> list[float]:
        return [
            w if r == 0.0 else min(w, kappa / r)
            for w, r in zip(limits, roots, strict=True)
        ]

    # What each body is known to keep: acceleration(capped(kappa), lv) is
    # non-decreasing in kappa in floating point too (every operation is
    # on non-negative floats, and rounding is monotone), so a body that
    # kept its budget at some kappa keeps it below, one that broke it
    # breaks it above. Each body is first tried just below and just above
    # its own threshold as the segment-wise quadratic puts it
    # (_threshold): the bisection then meets the same answers at the same
    # middles without evaluating them, except the few within 1e-10 of a
    # threshold. The answer never depends on the estimate (a poor one is
    # only slower); the UR5's wall push: 30 evaluations -> 2-3, ~75 ->
    # ~20 us a capped tick.
    bodies = []  # [levers, budget, kept up to, broken from]
    for lv, budget in tight:
        body = [lv, budget, -math.inf, math.inf]
        start = None if starts is None else starts.get(lv)
        kappa = _threshold(lv, limits, roots, budget, start)
        if kappa is not None:
            if starts is not None:
                starts[lv] = kappa
            for point in (kappa * (1.0 - 1e-10), kappa * (1.0 + 1e-10)):
                _judge(body, point, capped(point))
        bodies.append(body)
    low, high = 0.0, max(w * r for w, r in zip(limits, roots, strict=True))
    # every body keeps its budget up to `kept`, one breaks it from `broken`
    kept = min(body[2] for body in bodies)
    broken = min(body[3] for body in bodies)
    for _ in range(30):
        middle = 0.5 * (low + high)
        if middle <= kept:
            keeps = True
        elif middle >= broken:
            keeps = False
        else:
            caps, keeps = None, True
            for body in bodies:
                if middle <= body[2]:
                    continue
                if middle >= body[3]:
                    keeps = False
                    continue
                if caps is None:
                    caps = capped(middle)
                keeps = _judge(body, middle, caps) and keeps
            kept = min(body[2] for body in bodies)
            broken = min(body[3] for body in bodies)
        if keeps:
            low = middle
        else:
            high = middle
    return tuple(capped(low))


def _judge(body: list, kappa: float, caps: Sequence[float]) -> bool:
    """Whether ``caps`` (at ``kappa``) keep the body's budget; noted in ``body``."""
    if acceleration(caps, body[0]) <= body[1]:
        body[2] = max(body[2], kappa)
        return True
    body[3] = min(body[3], kappa)
    return False


def _threshold(
    levers: Levers,
    limits: Sequence[float],
    roots: Sequence[float],
    budget: float,
    start: float | None = None,
) -> float | None:
    r"""An estimate of the :math:`\kappa` at which a body's :math:`A` meets ``budget``.

    With :math:`x_k = \min(w_k, \kappa / r_k)`, :math:`A(\kappa)` is a
    quadratic on each interval of :math:`\kappa` where the same joints are
    capped: on the current one, with :math:`x_k = a_k \kappa + c_k` and
    :math:`S = P \kappa + Q` the joints before, each term :math:`L_k x_k
    (x_k + 2 S)` adds to its coefficients; its root moves to the next
    interval until it stays in its own (at most one move a joint). It starts
    at ``start`` [rad/s m^½] when given (the last tick's), else at half the
    largest break :math:`w_k r_k`.

    Returns:
        :math:`\kappa` [rad/s m^½], or ``None`` (no root found; the caller
        then bisects without it).
    """
    if start is not None and start > 0.0:
        kappa = start
    else:
        kappa = max(w * r for w, r in zip(limits, roots, strict=True)) * 0.5
    for _ in range(len(levers) + 2):
        a2 = a1 = a0 = p = q = 0.0
        pattern = []
        for k, length in levers:
            w, r = limits[k], roots[k]
            capped = r > 0.0 and kappa < w * r
            pattern.append(capped)
            a, c = (1.0 / r, 0.0) if capped else (0.0, w)
            a2 += length * a * (a + 2.0 * p)
            a1 += length * (a * (c + 2.0 * q) + c * (a + 2.0 * p))
            a0 += length * c * (c + 2.0 * q)
            p += a
            q += c
        if a2 > 0.0:
            disc = a1 * a1 - 4.0 * a2 * (a0 - budget)
            if disc < 0.0:
                return None
            root = (math.sqrt(disc) - a1) / (2.0 * a2)
        elif a1 > 0.0:
            root = (budget - a0) / a1
        else:
            return None
        if not root >= 0.0:
            return None
        same = all(
            (roots[k] > 0.0 and root < limits[k] * roots[k]) == capped
            for (k, _), capped in zip(levers, pattern, strict=True)
        )
        kappa = root
        if same:
            break
    return kappa


__all__ = ["joint_caps"]
