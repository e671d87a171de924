r"""Leaving a violated limitation: slowly, outward, and only while it works.

A violated limitation (a capsule inside its safety distance, a joint past its
limit) gives a row :math:`g^T u \ge b` with :math:`b > 0` (the
:class:`~qpslide.limitations.activation.Activation`'s recovery: at most
``recovery_speed``); it is the only thing that moves the arm without a
command. This module bounds that motion and stops it where it does not work.

Bounded. The least motion meeting the row alone is :math:`u^* = g\,b /
\|g\|^2`. In joint space (:math:`u = \dot q`) its points move at most at
:math:`\sum_k |\dot q^*_k| R_k` (:func:`qpslide.kinematics.reach_radii`), so
the offset is lowered to

.. math::  b \le V_r \frac{\|g\|^2}{\sum_k |g_k| R_k},

:math:`V_r` = ``max_recovery_speed``: no point of the arm moves faster than
:math:`V_r` to leave it. In the end-effector coordinates of a 3-joint arm the
bound is on the end-effector speed, :math:`b \le V_r \|a\|`
(:meth:`Rows.capped <qpslide.limitations.Rows.capped>`). Either way the
lowered rows are named in ``step.slowed``.

Held when it cannot work. A contact recovery is given up, and the arm held at
the violation's depth, when

* at first order it needs more than :data:`MAX_TRAVEL` of joint travel
  (:math:`(d_s - d) / \|g\|` [rad], joint space): the capsule barely moves
  against the other object, e.g. a shoulder capsule turning about its own axis
  inside a ball; or
* it did not work: for :data:`STRIKES` ticks in a row, the violation went down
  by less than a quarter of what the executed velocity promised to first
  order (:math:`\Delta t\, g^T u`), and it is deeper than ``max_tick_error``
  (a shallower one is the rows' own second-order error, which the recovery
  keeps undoing).

A held violation's row becomes :math:`g^T u \ge (d_h - d) / \Delta t` with
:math:`d_h` its clearance when it was given up: no velocity takes it deeper
(a drift below :math:`d_h` is undone, one above it may come back to it), and a
zero command leaves the arm still. A clearance found more than
``max_tick_error`` below :math:`d_h` (the arm was moved there by other means)
is held where it is, not pushed back. It is retried once the clearance has risen
by :data:`RETRY` of its depth (the user moved the arm out), and forgotten once
it is no longer violated. ``step.status`` is then ``"held"`` and
``step.reason`` names the violation. Joint limits are linear in :math:`q`:
their recovery always works and is never held.

Giving way. A moving object coming at a link gives its rows a positive offset
before any violation (the activation bounds the relative rate,
:mod:`qpslide.limitations.contact`): the arm moves away with a zero command.
Their offsets are not lowered by the bound above (on the Panda's hand it
allowed less than the 0.12 m/s of a person's forearm): the post-solve bound on
every capsule's exact speed (:mod:`qpslide.tick_bounds`, "recovery speed")
keeps the arm within :math:`V_r` on those ticks. They are named in
:attr:`RecoveryTick.giving_way`, ``step.status`` ``"giving way"``; one the
arm cannot meet is reported as ``"overrun"`` by the controller
(:meth:`~qpslide.controller.SlidingController.step`).

The state (the violations being left or held) lives in one :class:`Recovery`
per controller, kept from tick to tick like the proximity step's; the
controller steps it on one thread at a time.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from qpslide.limitations import Rows, TickInput
from qpslide.limitations.contact import contact_label

#: Largest first-order joint travel [rad] a contact recovery may need.
MAX_TRAVEL = 1.0
#: Ticks in a row without the promised progress before a recovery is held.
STRIKES = 5
#: Share of the promised first-order progress that counts as progress.
PROGRESS = 0.25
#: Share of its depth a held violation must rise by before it is retried.
RETRY = 0.1


@dataclass
class _Watch:
    """What one violated contact did on the last tick."""

    clearance: float  # d at the tick [m]
    promised: float = 0.0  # dt g^T u of the executed velocity [m]
    strikes: int = 0
    held: float | None = None  # d_h, when held
    why: str = ""  # the sentence saying why it is held


@dataclass(frozen=True)
class RecoveryTick:
    """What :meth:`Recovery.rows` decided for one tick.

    Attributes:
        recovering: Labels of rows still asking to leave a violation (b > 0).
        held: Labels of violations held at their depth, and why, one sentence.
        giving_way: Labels of rows asking to move away from a moving object
            that is not (yet) within the safety distance (b > 0 from its
            approach, :mod:`qpslide.limitations.contact`).
    """

    recovering: tuple[str, ...] = ()
    held: tuple[tuple[str, str], ...] = ()
    giving_way: tuple[str, ...] = ()

    @property
    def moves(self) -> bool:
        """Whether a row moves the arm without a command (leaving, giving way)."""
        return bool(self.recovering or self.giving_way)


class Recovery:
    r"""The recoveries of one controller (module docstring).

    Args:
        reach: :math:`R_k` [m] per joint (``robot.reach_radii``).
        max_recovery_speed: :math:`V_r` [m/s] > 0.
        safety_distance: :math:`d_s` [m] of the contact limitation.
        max_tick_error: :math:`E` [m], the documented gap: a violation no
            deeper than this is the first-order rows' own error, left but
            never held.
    """

    def __init__(
        self,
        reach: Sequence[float],
        max_recovery_speed: float,
        safety_distance: float,
        max_tick_error: float,
    ) -> None:
        self._reach = tuple(float(r) for r in reach)
        self.max_recovery_speed = max_recovery_speed
        self.safety_distance = safety_distance
        self.max_tick_error = max_tick_error
        self._watch: dict[str, _Watch] = {}
        self.last = RecoveryTick()

    def rows(self, rows: Rows, tick: TickInput) -> Rows:
        """``rows`` with every recovery bounded, and the hopeless ones held.

        Also sets :attr:`last` for the step record.
        """
        if not tick.joint_space:
            rows = rows.capped(self.max_recovery_speed)
        depth = self._violations(tick)
        if not depth and not rows.largest_offset > 0.0:  # (no floats built)
            self._watch.clear()
            self.last = RecoveryTick()
            return rows
        normals, offsets = rows.floats()
        for label in [lab for lab in self._watch if lab not in depth]:
            del self._watch[label]  # out (or no record): forgotten
        lowered, slowed, recovering, held, giving = [], [], [], [], []
        moving = _moving(tick)
        speed, dt = self.max_recovery_speed, tick.dt
        held_now: set[str] = set()
        for a, b, label in zip(normals, offsets, rows.labels, strict=True):
            base = label.partition(" (end ")[0]
            if base != label:  # a capsule end's row: held with its witness
                watch = self._watch.get(base)
                if watch is not None and watch.held is not None and b > 0.0:
                    b = 0.0
                    held_now.add(base)
            clearance = depth.get(label)
            watch = None if clearance is None else self._watch.get(label)
            if clearance is not None:
                if watch is None:
                    watch = self._watch[label] = _Watch(clearance)
                why = self._hopeless(watch, clearance, a, tick.joint_space)
                if why:
                    if watch.held is None:
                        watch.held, watch.why = clearance, why
                    elif clearance < watch.held - self.max_tick_error:
                        watch.held = clearance  # moved deeper by other means
                    why = watch.why
                    b = (watch.held - clearance) / dt
                    held.append((label, why))
                    lowered.append(b)
                    watch.clearance = clearance
                    continue
                watch.clearance = clearance
            giving_way = b > 0.0 and base in moving and base not in depth
            if b > 0.0 and tick.joint_space and not giving_way:
                lever = sum(abs(x) * r for x, r in zip(a, self._reach, strict=True))
                cap = speed * _square(a) / lever if lever > 0.0 else b
                if b > cap:
                    b = cap
                    slowed.append(label)
            if b > 0.0:
                if giving_way:
                    giving.append(label)
                else:
                    recovering.append(label)
            lowered.append(b)
        self.last = RecoveryTick(tuple(recovering), tuple(held), tuple(giving))
        if not slowed and lowered == list(offsets):
            return rows
        return Rows._of(
            (normals, tuple(lowered)),
            rows.labels,
            rows.unavoidable,
            rows.slowed + tuple(slowed),
        )

    def executed(self, rows: Rows, u: Sequence[float], dt: float) -> None:
        r"""Note what the executed velocity promised each watched violation.

        Args:
            rows: The tick's rows (as :meth:`rows` returned them).
            u: The executed velocity in the rows' coordinates (:math:`\dot q`
                in joint space, else the end-effector velocity).
            dt: The tick [s].
        """
        if not self._watch:
            return
        normals, _ = rows.floats()
        for a, label in zip(normals, rows.labels, strict=True):
            watch = self._watch.get(label)
            if watch is not None:
                watch.promised = dt * sum(x * y for x, y in zip(a, u, strict=True))

    def _violations(self, tick: TickInput) -> dict[str, float]:
        """Label of each violated contact witness row → its clearance [m].

        A violation within half the gap of :math:`d_s` is not one: its row
        is not pushed out (:class:`~qpslide.limitations.activation.Activation`
        ``tolerance``), there is nothing to leave or hold.
        """
        inside = self.safety_distance - 0.5 * self.max_tick_error
        return {
            contact_label(p.kind, p.link, p.other): p.distance
            for p in tick.proximities
            if p.distance < inside
        }

    def _hopeless(
        self, watch: _Watch, clearance: float, a: Sequence[float], joint_space: bool
    ) -> str:
        """Why the violation of ``watch`` is held (empty: it is left)."""
        depth = self.safety_distance - clearance
        if watch.held is not None:
            if clearance - watch.held < RETRY * (self.safety_distance - watch.held):
                return "its recovery did not work: held at its depth"
            watch.held, watch.strikes = None, 0  # the user moved it out: retry
        norm = math.sqrt(_square(a))
        if joint_space and depth > MAX_TRAVEL * norm:
            return (
                f"leaving it needs {depth / max(norm, 1e-300):.3g} rad of joint "
                f"travel at first order (more than {MAX_TRAVEL:g}): held at its depth"
            )
        if watch.promised > 0.0:
            gained = clearance - watch.clearance
            if gained < PROGRESS * watch.promised:
                watch.strikes += 1
            else:
                watch.strikes = 0
        watch.promised = 0.0  # until executed() says what this tick promised
        if watch.strikes >= STRIKES and depth > self.max_tick_error:
            return (
                f"its recovery gained less than {PROGRESS:g} of what it promised "
                f"for {STRIKES} ticks: held at its depth"
            )
        return ""


def _moving(tick: TickInput) -> frozenset[str]:
    """Labels of the tick's contact rows whose other object moves."""
    return frozenset(
        contact_label(p.kind, p.link, p.other)
        for p in tick.proximities
        if p.motion is not None
    )


def _square(a: Sequence[float]) -> float:
    return sum(x * x for x in a)


__all__ = ["MAX_TRAVEL", "PROGRESS", "RETRY", "STRIKES", "Recovery", "RecoveryTick"]
