r"""Simulated participants: each draws its own operator parameters.

The paper's 13 subjects differed (its ``slide`` times have sd 15.2 s and 9.9 s
on means of 46.4 s and 48.3 s); a model whose operators are all the same
cannot show that spread, and its statistics then measure only the number of
trials. So every participant draws its parameters from the distributions
below.

**Random streams.** Every stream comes from one
``numpy.random.SeedSequence(seed)`` (:func:`participant_streams`): its
``spawn`` gives replication ``k`` its own sequence, that one's ``spawn`` gives
participant ``p`` its own, and that one's two children seed the participant's
parameters and its trials (one child per trial). Streams of different
replications, participants or seeds are independent (no two share a spawn key
and entropy); participant ``p`` of replication ``k`` is the same for a given
``--seed`` whatever else is run (the number of participants, conditions or
trials does not move it).

=====================  =======================================================
parameter              distribution (full attention)
=====================  =======================================================
``speed``              lognormal, median 0.10 m/s, sigma 0.20, clipped to
                       [0.06, 0.16] m/s (how far the joystick is pushed)
``reaction_time``      lognormal, median 0.25 s, sigma 0.25, clipped to
                       [0.15, 0.50] s
``direction_noise``    lognormal, median 0.15, sigma 0.30
``detour_time``        uniform [0.5, 1.5] s
``backoff``            uniform [0.1, 0.5] (random detours)
``push``               uniform [0.1, 0.3] (``along``/``informed`` escapes)
``practice``           uniform [0, 0.06]: speed gain per earlier session
``notice``             uniform [0.02, 0.08] m: how near a visible surface the
                       arm must be for the person to see it as touching
``escape``             ``--escape``; ``mixed``: a seeded shuffle of a balanced
                       list, one third each of ``random``, ``along``,
                       ``informed``; the ``n % 3`` left over draw distinct
                       habits at random per replication (13 participants:
                       5/4/4, the 5 any of the three)
=====================  =======================================================

The thirds of ``mixed`` rest on no data: the paper does not say how its
participants got out of a stop. ``mixed`` is a middle assumption between the
single habits, which ``--escape`` and ``--sensitivity`` run on their own.

Divided attention (the colour task, one colour every 2 s) is the same person
loaded: reaction time x 1.6 and direction noise x 1.7 (the slower, noisier
control of a dual task), attention lapses at ``lapse_rate`` uniform
[0.15, 0.35] /s lasting 0.4-1.2 s, colours omitted with probability
``omit_free`` uniform [0.005, 0.03] and named wrongly with ``wrong`` uniform
[0.02, 0.08].

**Omissions while stuck** (``omit_while_stuck``, default
:data:`OMIT_WHILE_STUCK` = 0.10, the same for every participant) are an
assumption, kept as a parameter and reported at 0 too (``--sensitivity``). The
paper says that without the algorithm the divided task "was much more stressful
and required a lot of attention", and reports 9.1 errors without it against
1.9 with it. Read with its Fig. 8 (about 48 colours in a 95 s ``stop`` trial,
24 in a 48 s ``slide`` one; collisions 1.1 and 0.4 at 3 errors each, as with
full attention), that leaves about 5.8 colour errors without the algorithm and
0.7 with it: a base omission rate near 1.5 % and, if the extra ones happen in
the ~45 % of a ``stop`` trial spent getting unstuck, about 10 % extra while
stuck. The model's own stuck time differs from the paper's, so the value is a
calibration to the paper's text, not a measurement.

**Sessions, counterbalanced.** Each participant does every condition once per
attention level and trial (paired design); participant ``p`` does them in the
order of a cyclic Latin square (the condition list rotated by ``p``), so each
condition is first, second ... equally often over every ``len(conditions)``
participants, as the paper varied the order between subjects. With
``--trials`` above 1 the same order is repeated and the sessions count on
(repeat ``r`` of a participant doing ``C`` conditions has sessions ``r * C``
to ``r * C + C - 1``), so practice accumulates. ``practice`` makes later
sessions a little faster (speed x (1 + practice * session)), which the
counterbalancing spreads over the conditions.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import asdict, dataclass, field, replace

import numpy as np

from qpslide.experiment.operator import ESCAPES, OperatorModel

#: Escape choices of ``qpslide experiment --escape`` (``mixed``: a share of each).
ESCAPE_CHOICES = (*ESCAPES, "mixed")
#: Default extra omission probability while stuck (see the module docstring).
OMIT_WHILE_STUCK = 0.10
#: Colour period of the divided-attention secondary task [s] (the paper's).
COLOUR_PERIOD = 2.0


@dataclass(frozen=True)
class Participant:
    """One simulated participant: its own parameters, both attention levels.

    Attributes:
        index: Participant number, from 0.
        full: Its operator model with full attention.
        divided: Its operator model with the colour task.
        practice: Speed gain per earlier session (dimensionless).
        replication: The replication it belongs to, from 0.
        trials_stream: The seed sequence of its trials (:meth:`trial_seed`).
    """

    index: int
    full: OperatorModel
    divided: OperatorModel
    practice: float
    replication: int = 0
    trials_stream: np.random.SeedSequence | None = field(
        default=None, compare=False, repr=False
    )

    def trial_seed(self, repeat: int) -> int:
        """The seed of its trial ``repeat`` (every condition and attention level).

        A 64-bit integer from the ``repeat``-th child of its trials' sequence:
        ``numpy.random.default_rng(seed)`` replays the trial.
        """
        if self.trials_stream is None:
            raise ValueError("a participant built by hand has no trial streams")
        child = np.random.SeedSequence(
            self.trials_stream.entropy,
            spawn_key=(*self.trials_stream.spawn_key, repeat),
        )
        return int(child.generate_state(1, np.uint64)[0])

    def model(self, attention: str, session: int = 0) -> OperatorModel:
        """The operator model for ``attention`` at session ``session`` (from 0)."""
        base = self.full if attention == "full" else self.divided
        return replace(base, speed=base.speed * (1.0 + self.practice * session))

    def parameters(self) -> dict:
        """Every drawn parameter (the trial records' ``participant_params``)."""
        return {
            "full": _params(self.full),
            "divided": _params(self.divided),
            "practice": self.practice,
        }


def _params(model: OperatorModel) -> dict:
    d = asdict(model)
    d.pop("name")
    d["lapse_duration"] = list(d["lapse_duration"])
    return d


@dataclass(frozen=True)
class Scaling:
    """Multipliers and overrides of the distributions (the sensitivity rows).

    Attributes:
        speed: Multiplies every participant's speed.
        reaction_time: Multiplies every reaction time.
        direction_noise: Multiplies every direction noise.
        detour_time: Multiplies every detour time.
        backoff: If set, every participant's back-off (random detours).
        omit_while_stuck: Extra omission probability while stuck.
    """

    speed: float = 1.0
    reaction_time: float = 1.0
    direction_noise: float = 1.0
    detour_time: float = 1.0
    backoff: float | None = None
    omit_while_stuck: float = OMIT_WHILE_STUCK


def participant_streams(
    seed: int, replications: int = 1
) -> list[np.random.SeedSequence]:
    """One independent seed sequence per replication: ``SeedSequence(seed).spawn``.

    Args:
        seed: The experiment's seed (>= 0).
        replications: How many (>= 1).
    """
    return np.random.SeedSequence(seed).spawn(replications)


def draw_participants(
    n: int,
    seed: int,
    escape: str = "mixed",
    scaling: Scaling | None = None,
    replication: int = 0,
) -> list[Participant]:
    """``n`` participants drawn from the module's distributions.

    Args:
        n: Number of participants (>= 1).
        seed: The experiment's seed (module docstring: random streams).
        escape: One of :data:`ESCAPE_CHOICES`.
        scaling: Multipliers of the distributions (default: none).
        replication: Which independent participant set (from 0):
            ``participant_streams(seed, replication + 1)[replication]``.

    Raises:
        ValueError: An unknown escape, or a negative replication.

    Returns:
        The participants, index 0 to n - 1.
    """
    if escape not in ESCAPE_CHOICES:
        raise ValueError(f"unknown escape {escape!r}; one of {ESCAPE_CHOICES}")
    if replication < 0:
        raise ValueError(f"replication must be >= 0, got {replication}")
    stream = participant_streams(seed, replication + 1)[replication]
    habits = _habits(n, stream, escape)
    scaling = Scaling() if scaling is None else scaling
    return [
        _draw(p, child, habits[p], scaling, replication)
        for p, child in enumerate(stream.spawn(n))
    ]


def _habits(n: int, stream: np.random.SeedSequence, escape: str) -> list[str]:
    """Every participant's habit; ``mixed`` from the replication's own sequence."""
    if escape != "mixed":
        return [escape] * n
    rng = np.random.default_rng(stream)  # its own state, not a child's
    whole = len(ESCAPES) * (n // len(ESCAPES))
    balanced = [ESCAPES[i % len(ESCAPES)] for i in range(whole)]
    balanced += list(rng.choice(ESCAPES, n - whole, replace=False))
    return [str(balanced[i]) for i in rng.permutation(n)]


def _draw(
    p: int, stream: np.random.SeedSequence, escape: str, s: Scaling, replication: int
) -> Participant:
    params, trials = stream.spawn(2)
    rng = np.random.default_rng(params)
    speed = float(np.clip(0.10 * rng.lognormal(0.0, 0.20), 0.06, 0.16))
    reaction = float(np.clip(0.25 * rng.lognormal(0.0, 0.25), 0.15, 0.50))
    noise = float(0.15 * rng.lognormal(0.0, 0.30))
    detour = float(rng.uniform(0.5, 1.5))
    backoff = float(rng.uniform(0.1, 0.5))
    push = float(rng.uniform(0.1, 0.3))
    practice = float(rng.uniform(0.0, 0.06))
    lapse_rate = float(rng.uniform(0.15, 0.35))
    omit_free = float(rng.uniform(0.005, 0.03))
    wrong = float(rng.uniform(0.02, 0.08))
    notice = float(rng.uniform(0.02, 0.08))
    full = OperatorModel(
        "full",
        speed=speed * s.speed,
        reaction_time=reaction * s.reaction_time,
        direction_noise=noise * s.direction_noise,
        escape=escape,
        detour_time=detour * s.detour_time,
        backoff=backoff if s.backoff is None else s.backoff,
        push=push,
        notice=notice,
    )
    divided = replace(
        full,
        name="divided",
        reaction_time=full.reaction_time * 1.6,
        direction_noise=full.direction_noise * 1.7,
        lapse_rate=lapse_rate,
        colour_period=COLOUR_PERIOD,
        omit_free=omit_free,
        omit_while_stuck=s.omit_while_stuck,
        wrong=wrong,
    )
    return Participant(p, full, divided, practice, replication, trials)


def session_order(p: int, conditions: Sequence[str]) -> list[str]:
    """Participant ``p``'s order of the conditions: a cyclic Latin square row."""
    k = p % len(conditions)
    return list(conditions[k:]) + list(conditions[:k])
