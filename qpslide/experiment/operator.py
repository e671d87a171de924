r"""Simulated operators: the person at the joystick, as a documented, seeded model.

These are models, not people. A trial's operator steers the end-effector toward
the next way point at joystick speed, around the *unprotected* cylinders (which
the controller does not know), and reacts as a person would when the robot does
not move as commanded. Each participant has its own parameters
(:mod:`qpslide.experiment.participants` draws them).

The model, per decision (all parameters in :class:`OperatorModel`):

* **Decisions** happen every ``reaction_time`` seconds (jittered by +-20 %); the
  command is held in between, so the robot's response is seen one reaction time
  late.
* **Aim**: the unit vector toward the way point, slowed to
  ``speed * min(1, distance / slow_radius)`` near it, plus a sideways push
  around each unprotected cylinder whose horizontal clearance to the
  end-effector is below ``avoid_radius`` and which lies ahead; plus direction
  noise, an Ornstein-Uhlenbeck process of standard deviation ``direction_noise``
  and time constant ``noise_time``.
* **Stuck**: if the end-effector moved less than ``stuck_ratio`` of what was
  commanded since the last decision, the operator *escapes* for ``detour_time``
  seconds, then aims again. How, is the participant's ``escape`` habit.

  **What an escape knows**, and where it comes from: (1) the hand's observed
  motion, the end-effector's displacement between two decisions (it stopped;
  it moved less than asked; it *slid*, moving at least ``stuck_ratio`` of what
  was asked but more than :data:`SLID_ANGLE` off the command, and which way);
  (2) the visible obstacles' surfaces near the arm, their gaps and outward
  directions at the nearest hand and arm parts
  (:func:`qpslide.experiment.perception.perceive`: the scene's geometry and
  the arm's pose), of which the participant notices those nearer than its
  own ``notice``. Nothing else: not the controller's detection distance, not
  eq. 8's normals, not the joint-space rows, not which condition runs. Joint
  limits, singularities and joint speed limits cannot be seen, so no escape
  knows them; a stop they cause looks like a stop with nothing in the way.

  - ``"random"``: knows (1) only, that the hand stopped: a random unit vector
    perpendicular to the aim, backing off by ``backoff`` of the aim, held for
    the whole detour; nothing is remembered.
  - ``"along"``: knows (1) and (2): along whatever it sees stopping the arm: at
    every decision of the escape, the aim with its components into the noticed
    surfaces it pushes into removed, plus an outward push of ``push`` along
    their outward directions. A surface at the elbow or forearm is read as a
    person reads it, "move away from the post", its outward direction applied
    to the hand (not eq. 8's hand velocity that moves that point). If it sees
    nothing in the way: the way the hand last slid, if it slid; else a random
    detour.
  - ``"informed"``: as ``along`` when stuck, and it plans: at every decision
    the aim is bent along the surfaces it notices near the *hand* and aims
    into, before the robot stops.

  **No escape reads which condition is running**, nor anything the controller
  computes: what the operator perceives (:class:`Percept`) comes from the
  scene and the arm's pose alone, the same in every condition.
* **Lapses** (divided attention): at each decision, with probability
  ``lapse_rate * interval``, attention goes to the secondary task for a duration
  drawn uniformly from ``lapse_duration``; the last command is held meanwhile
  (the robot keeps going where it was going).
* **Secondary task** (the paper's colour naming): a colour every
  ``colour_period`` s, omitted with probability ``omit_free``, plus
  ``omit_while_stuck`` while the operator is escaping (the robot did not
  follow), and named wrongly with probability ``wrong``. Error score (the
  paper's): 2 per omission, 1 per wrong name, 3 per collision with an
  unprotected cylinder. The same draws also give the colours' outcomes had
  ``omit_while_stuck`` been 0 (``omissions_unstressed``, ...): the command never
  depends on the colours, so that is the exact same trial without the assumption.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from qpslide.experiment.perception import Percept

__all__ = [
    "ESCAPES",
    "SLID_ANGLE",
    "CylinderView",
    "Operator",
    "OperatorModel",
    "Percept",
]

#: The escape habits an operator may have (``mixed`` is a share of each across
#: participants, see :mod:`qpslide.experiment.participants`).
ESCAPES = ("random", "along", "informed")
#: The hand *slid* when it moved at least ``stuck_ratio`` of what was asked, in a
#: direction more than this far from the command [rad].
SLID_ANGLE = np.deg2rad(25.0)


@dataclass(frozen=True)
class OperatorModel:
    """Parameters of a simulated operator (SI units).

    Attributes:
        name: ``"full"`` or ``"divided"`` (or any label).
        speed: Joystick speed [m/s].
        reaction_time: Time between decisions [s].
        direction_noise: Standard deviation of the direction noise (per unit aim).
        noise_time: Time constant of the noise [s].
        slow_radius: Distance to the way point under which the operator slows [m].
        avoid_radius: Horizontal clearance to a cylinder under which it steers
            around it [m].
        stuck_ratio: Fraction of the commanded motion under which the robot is
            "not moving as commanded".
        escape: ``"random"``, ``"along"`` or ``"informed"`` (see the module).
        detour_time: How long an escape is held [s].
        backoff: Share of the aim a random detour backs off by.
        push: Outward push of an ``along``/``informed`` escape, per unit aim.
        notice: How near a visible surface the arm must be for the operator to
            see it as touching [m] (the person's, not the controller's
            detection distance).
        lapse_rate: Attention lapses per second (0: full attention).
        lapse_duration: Range of a lapse's duration [s].
        colour_period: Period of the secondary task [s] (0: no secondary task).
        omit_free: Probability of omitting a colour.
        omit_while_stuck: Extra probability of omitting a colour while escaping.
        wrong: Probability of naming a colour wrongly.
    """

    name: str
    speed: float = 0.1
    reaction_time: float = 0.25
    direction_noise: float = 0.15
    noise_time: float = 0.5
    slow_radius: float = 0.06
    avoid_radius: float = 0.10
    stuck_ratio: float = 0.3
    escape: str = "random"
    detour_time: float = 1.0
    backoff: float = 0.3
    push: float = 0.2
    notice: float = 0.05
    lapse_rate: float = 0.0
    lapse_duration: tuple[float, float] = (0.4, 1.2)
    colour_period: float = 0.0
    omit_free: float = 0.0
    omit_while_stuck: float = 0.0
    wrong: float = 0.0


#: A median participant (:mod:`qpslide.experiment.participants`) of each
#: attention level, escaping at random, for a single replay (``qpslide view``);
#: the experiment draws its own participants.
FULL_ATTENTION = OperatorModel("full")
DIVIDED_ATTENTION = OperatorModel(
    "divided",
    reaction_time=0.4,
    direction_noise=0.255,
    lapse_rate=0.25,
    colour_period=2.0,
    omit_free=0.0175,
    omit_while_stuck=0.10,
    wrong=0.05,
)
OPERATORS = {"full": FULL_ATTENTION, "divided": DIVIDED_ATTENTION}


@dataclass(frozen=True)
class CylinderView:
    """What the operator sees of an unprotected cylinder (vertical axis).

    Attributes:
        center: A point of the axis, shape (3,) [m].
        radius: Radius [m].
    """

    center: np.ndarray
    radius: float


class Operator:
    """One operator during one trial (stateful, seeded by ``rng``).

    Args:
        model: The operator's parameters.
        rng: The trial's random generator.
    """

    def __init__(self, model: OperatorModel, rng: np.random.Generator) -> None:
        if model.escape not in ESCAPES:
            raise ValueError(f"unknown escape {model.escape!r}; one of {ESCAPES}")
        self.model = model
        self.rng = rng
        self.command = np.zeros(3)
        self._noise = np.zeros(3)
        self._next_decision = 0.0
        self._last_position: np.ndarray | None = None
        self._detour_until = -1.0
        self._detour = np.zeros(3)
        self._follow: str | None = None  # None: random; "surfaces"; "slid"
        self._slid_way: np.ndarray | None = None
        self._lapse_until = -1.0
        self._next_colour = model.colour_period if model.colour_period > 0 else np.inf
        self.omissions = 0
        self.wrong_names = 0
        # the same colours' outcomes had omit_while_stuck been 0 (same draws)
        self.omissions_unstressed = 0
        self.wrong_names_unstressed = 0
        self.escapes = 0
        self.escape_time = 0.0
        self._now = 0.0

    @property
    def busy(self) -> bool:
        """True while the operator is escaping (the robot did not follow)."""
        return self._now < self._detour_until

    def act(
        self,
        t: float,
        position: np.ndarray,
        target: np.ndarray,
        cylinders: list[CylinderView],
        percept: Callable[[], Percept] = Percept,
    ) -> np.ndarray:
        """The command at time ``t`` [s]: end-effector velocity, shape (3,) [m/s].

        Args:
            t: Trial time [s].
            position: End-effector position now, shape (3,) [m].
            target: The next way point, shape (3,) [m].
            cylinders: The unprotected cylinders the operator avoids.
            percept: Called (at most once per decision, only by the escapes that
                need it) for the visible surfaces near the arm now
                (:func:`~qpslide.experiment.perception.perceive`); the operator
                keeps those within its ``notice``.
        """
        self._now = t
        self._secondary_task(t)
        if t < self._next_decision or t < self._lapse_until:
            return self.command
        m = self.model
        interval = m.reaction_time * self.rng.uniform(0.8, 1.2)
        if m.lapse_rate > 0 and self.rng.random() < m.lapse_rate * interval:
            self._lapse_until = t + self.rng.uniform(*m.lapse_duration)
            return self.command
        aim = self._aim(position, target, cylinders)
        self._update_noise(interval)
        noticed: list[Percept] = []

        def look() -> Percept:  # what it notices now, at most once per decision
            if not noticed:
                noticed.append(percept().within(m.notice))
            return noticed[0]

        raw = aim
        if m.escape == "informed":  # plans around what it sees at the hand
            aim = _along(aim, look(), look().at_hand, m.push)
        if self._observe(position, interval) and t >= self._detour_until:
            self._detour_until = t + m.detour_time
            self.escapes += 1
            self.escape_time += m.detour_time
            self._follow = None  # random detour
            self._detour = _perpendicular_unit(aim, self.rng)
            if m.escape != "random":
                if _into(raw, look()).any():
                    self._follow = "surfaces"
                elif self._slid_way is not None:  # nothing seen: the way it slid
                    self._follow = "slid"
                    self._detour = self._slid_way
        direction = aim + self._noise * np.linalg.norm(aim)
        if t < self._detour_until:
            if self._follow == "surfaces":  # along what it sees, re-read each time
                slid = _along(aim, look(), None, m.push)
                if np.linalg.norm(slid) < 0.2 * np.linalg.norm(aim):
                    self._follow = None  # cornered: try another way
                else:
                    direction = slid + self._noise * np.linalg.norm(aim)
            if self._follow == "slid":
                direction = (self._detour + self._noise) * np.linalg.norm(aim)
            if self._follow is None:  # sideways, backing off a little
                direction = (
                    self._detour
                    - m.backoff * aim / max(np.linalg.norm(aim), 1e-12)
                    + self._noise
                ) * np.linalg.norm(aim)
        norm = np.linalg.norm(direction)
        speed = m.speed * min(1.0, np.linalg.norm(target - position) / m.slow_radius)
        self.command = direction / norm * speed if norm > 0 else np.zeros(3)
        self._last_position = position.copy()
        self._next_decision = t + interval
        return self.command

    def _aim(self, position, target, cylinders) -> np.ndarray:  # type: ignore[no-untyped-def]
        to_goal = target - position
        distance = np.linalg.norm(to_goal)
        aim = to_goal / distance if distance > 0 else np.zeros(3)
        for cyl in cylinders:
            radial = position[:2] - cyl.center[:2]
            clearance = np.linalg.norm(radial) - cyl.radius
            if clearance > self.model.avoid_radius or np.linalg.norm(radial) == 0:
                continue
            outward = np.append(radial / np.linalg.norm(radial), 0.0)
            if aim @ outward < 0:  # heading toward it: steer around, keep climbing
                tangent = np.array([-outward[1], outward[0], 0.0])
                tangent *= np.sign(tangent @ aim) or 1.0
                weight = 1.0 - max(clearance, 0.0) / self.model.avoid_radius
                aim = aim - (aim @ outward) * outward * weight + tangent * weight
        return aim

    def _update_noise(self, interval: float) -> None:
        m = self.model
        decay = np.exp(-interval / m.noise_time)
        self._noise = decay * self._noise + np.sqrt(
            1 - decay**2
        ) * m.direction_noise * (self.rng.standard_normal(3))

    def _observe(self, position: np.ndarray, interval: float) -> bool:
        """The hand's observed motion since the last decision: True if it stopped.

        Also remembers the way it *slid* (:data:`SLID_ANGLE`), kept while it is
        stopped and forgotten once it moves as asked.
        """
        if self._last_position is None:
            return False
        moved = position - self._last_position
        asked = np.linalg.norm(self.command) * interval
        if asked <= 1e-4:
            return False
        if np.linalg.norm(moved) < self.model.stuck_ratio * asked:
            return True
        cos = (
            moved
            @ self.command
            / (np.linalg.norm(moved) * np.linalg.norm(self.command))
        )
        slid = cos < np.cos(SLID_ANGLE)
        self._slid_way = moved / np.linalg.norm(moved) if slid else None
        return False

    def _secondary_task(self, t: float) -> None:
        m = self.model
        while t >= self._next_colour:
            p_omit = m.omit_free + (m.omit_while_stuck if self.busy else 0.0)
            u = self.rng.random()
            if u < p_omit:
                self.omissions += 1
            elif u < p_omit + m.wrong:
                self.wrong_names += 1
            if u < m.omit_free:
                self.omissions_unstressed += 1
            elif u < m.omit_free + m.wrong:
                self.wrong_names_unstressed += 1
            self._next_colour += m.colour_period


def _into(aim: np.ndarray, seen: Percept) -> np.ndarray:
    """Shape (m,): the noticed surfaces ``aim`` moves toward (against their outside)."""
    if not len(seen.normals):
        return np.zeros(0, dtype=bool)
    return seen.normals @ aim < 0


def _along(
    aim: np.ndarray, seen: Percept, use: np.ndarray | None, push: float
) -> np.ndarray:
    r"""The aim slid along the noticed surfaces it moves toward.

    A person's, not the exact projection: each surface the aim moves toward
    (:func:`_into`) has its outward direction's component removed in turn
    (twice over, so that two surfaces meeting at an edge are both followed),
    then ``push * |aim|`` is added along the sum of those directions. ``use``
    selects surfaces (None: all).
    """
    keep = np.ones(len(seen.normals), bool) if use is None else use
    if not keep.any():
        return aim
    scale = np.linalg.norm(aim)
    slid = aim.copy()
    hit = np.zeros(len(seen.normals), bool)
    for _ in range(2):
        into = _into(slid, seen) & keep
        for i in np.flatnonzero(into):
            n = seen.normals[i]
            component = n @ slid
            if component < 0:
                slid = slid - component * n
            hit[i] = True
    if hit.any():
        out = seen.normals[hit].sum(axis=0)
        size = np.linalg.norm(out)
        if size > 0:
            slid = slid + push * scale * out / size
    return slid


def _perpendicular_unit(aim: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    r = rng.standard_normal(3)
    n = np.linalg.norm(aim)
    if n > 0:
        u = aim / n
        r -= (r @ u) * u
    return r / np.linalg.norm(r)
