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
  seconds, then aims again. How, is the participant's ``escape`` habit:

  - ``"random"``: a random unit vector perpendicular to the aim, backing off by
    ``backoff`` of the aim, held for the whole detour; nothing is remembered.
  - ``"along"``: along whatever stopped the robot: at every decision of the
    escape, the aim with its components into the perceived limitations removed
    (the limitations the aim pushes into), plus an outward push of ``push``
    along their normals. If nothing is perceived (or the aim points straight
    into a corner), a random detour.
  - ``"informed"``: the operator knows the *visible* protected obstacles (the
    table, block, prism, wall, post: not the joint limits, singularities or
    self pairs) and plans around them: whenever one is detected near the arm and
    the aim pushes into it, the aim is bent along it (as for ``along``) *before*
    the robot stops. When stuck anyway: along the visible obstacles the aim
    pushes into, if any (its hand's noise took it into one); else (an internal
    limitation it cannot see, a corner) a random detour.

  **No escape reads which condition is running.** What the operator perceives
  (:class:`Percept`) is built from the scene's geometry and the arm's state by
  the same (paper-activation) rows in every condition
  (:func:`qpslide.experiment.trial.run_trial`): a person sees what the arm
  touches, whatever the controller then does with it.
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
from dataclasses import dataclass, field

import numpy as np

#: The escape habits an operator may have (``mixed`` is a share of each across
#: participants, see :mod:`qpslide.experiment.participants`).
ESCAPES = ("random", "along", "informed")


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


@dataclass(frozen=True)
class Percept:
    """What the operator perceives of the protected limitations near the arm.

    Attributes:
        normals: Unit directions of end-effector motion that move the arm away
            from each detected limitation, shape (m, 3), base frame.
        visible: Shape (m,): True for a visible obstacle or zone, False for an
            internal limitation (joint limit, singularity, self pair).
        offsets: Shape (m,) [m/s]: the rows' unit offsets (``n^T v >= b``): 0
            for a limitation reached, negative for a bound on speed (a joint
            velocity limit), which only a faster command pushes into.
    """

    normals: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    visible: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=bool))
    offsets: np.ndarray | None = None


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
        self._follow: str | None = None  # None: random; 'all' / 'visible' rows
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
                need it) for what the operator perceives of the protected
                limitations now.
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
        seen: Percept | None = None
        raw = aim
        if m.escape == "informed":
            seen = percept()
            aim = _along(aim, seen, seen.visible, m.push, m.speed)
        if self._stuck(position, interval) and t >= self._detour_until:
            self._detour_until = t + m.detour_time
            self.escapes += 1
            self.escape_time += m.detour_time
            self._follow = None  # random detour
            if m.escape == "along":
                self._follow = "all"
            elif m.escape == "informed":
                seen = percept() if seen is None else seen
                if (seen.visible & _into(raw, seen, m.speed)).any():
                    self._follow = "visible"
            self._detour = _perpendicular_unit(aim, self.rng)
        direction = aim + self._noise * np.linalg.norm(aim)
        if t < self._detour_until:
            if self._follow is not None:  # along what stopped it, re-read each time
                seen = percept() if seen is None else seen
                use = seen.visible if self._follow == "visible" else None
                slid = _along(aim, seen, use, m.push, m.speed)
                if np.linalg.norm(slid) < 0.2 * np.linalg.norm(aim):
                    self._follow = None  # cornered: try another way
                else:
                    direction = slid + self._noise * np.linalg.norm(aim)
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

    def _stuck(self, position: np.ndarray, interval: float) -> bool:
        if self._last_position is None:
            return False
        moved = np.linalg.norm(position - self._last_position)
        asked = np.linalg.norm(self.command) * interval
        return asked > 1e-4 and moved < self.model.stuck_ratio * asked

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


def _into(aim: np.ndarray, seen: Percept, speed: float) -> np.ndarray:
    """Shape (m,): the rows a command of ``speed`` [m/s] along ``aim`` pushes into."""
    if not len(seen.normals):
        return np.zeros(0, dtype=bool)
    size = np.linalg.norm(aim)
    v = aim / size * speed if size > 0 else aim
    offsets = np.zeros(len(seen.normals)) if seen.offsets is None else seen.offsets
    return seen.normals @ v < offsets


def _along(
    aim: np.ndarray,
    seen: Percept,
    use: np.ndarray | None,
    push: float,
    speed: float,
) -> np.ndarray:
    r"""The aim slid along the perceived limitations it pushes into.

    A person's, not the exact projection: each row the command (``aim`` at
    ``speed``) pushes into (:func:`_into`) has its normal's component removed
    in turn (twice over, so that two surfaces meeting at an edge are both
    followed), then ``push * |aim|`` is added along the sum of those normals.
    ``use`` selects rows (None: all).
    """
    keep = np.ones(len(seen.normals), bool) if use is None else use
    if not keep.any():
        return aim
    scale = np.linalg.norm(aim)
    slid = aim.copy()
    hit = np.zeros(len(seen.normals), bool)
    for _ in range(2):
        into = _into(slid, seen, speed) & keep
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
