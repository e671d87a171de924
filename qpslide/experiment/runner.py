"""Run the simulated experiment: participants, every condition, counterbalanced.

Every participant (:mod:`qpslide.experiment.participants`) does every condition
with each attention level, ``trials`` times, in its own counterbalanced order
(paired design). Trial ``r`` of a participant seeds the operator with
:meth:`~qpslide.experiment.participants.Participant.trial_seed` ``(r)`` in
every condition and both attention levels, so that conditions differ only in
how the command is processed.

**Replications.** ``replications`` R runs R independent participant sets
(independent random streams spawned from the one seed,
:func:`~qpslide.experiment.participants.participant_streams`). Each
replication is summarised on its own (its means and intervals, its paired
comparisons, ``n`` = its participants), and the tables give the spread of each
estimate across the replications beside them: a claim that holds in one
participant set may not hold in another, and only the replications show how
often it does.

The trials are summarised by :mod:`~qpslide.experiment.summary`
(:func:`summarise`) and rendered by :mod:`~qpslide.experiment.tables`
(:func:`table`); both names are also importable from here.
"""

from __future__ import annotations

import json
import sys
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

from qpslide.errors import InvalidInputError
from qpslide.experiment.conditions import CONDITIONS
from qpslide.experiment.participants import Scaling, draw_participants, session_order
from qpslide.experiment.summary import PAIRED, PAPER, SPREAD, spread, summarise
from qpslide.experiment.tables import (
    box_lines,
    comparison_line,
    spread_line,
    table,
)
from qpslide.experiment.task import Task, default_task
from qpslide.experiment.trial import TIME_OUT, TrialResult, make_controllers, run_trial
from qpslide.robot import Robot
from qpslide.robots import jaco3, jaco6, panda

#: The factory of each robot of :data:`~qpslide.experiment.task.ROBOTS`.
ROBOT_FACTORIES: dict[str, Callable[[], Robot]] = {
    "jaco3": jaco3,
    "jaco6": jaco6,
    "panda": panda,
}


__all__ = [
    "PAIRED",
    "PAPER",
    "ROBOT_FACTORIES",
    "SPREAD",
    "box_lines",
    "comparison_line",
    "run_experiment",
    "spread",
    "spread_line",
    "summarise",
    "table",
    "write_json",
]


def run_experiment(
    *,
    participants: int = 13,
    trials: int = 1,
    seed: int = 0,
    operators: Sequence[str] = ("full", "divided"),
    conditions: Sequence[str] = CONDITIONS,
    escape: str = "mixed",
    scaling: Scaling | None = None,
    progress: bool = True,
    task: Task | None = None,
    time_out: float = TIME_OUT,
    robot: str | None = None,
    replications: int = 1,
) -> tuple[list[TrialResult], dict[str, np.ndarray]]:
    """All trials, and one recorded end-effector path per condition.

    Args:
        participants: Number of simulated participants (the paper had 13).
        trials: Trials per participant, condition and attention level.
        seed: Seeds the participants' parameters and the trials.
        operators: Attention levels, ``"full"`` and/or ``"divided"``.
        conditions: The conditions to run.
        escape: Escape habit of every participant, or ``"mixed"``.
        scaling: Multipliers of the participants' distributions (default none).
        progress: A progress bar on stderr.
        task: The scene and way points (default: :func:`default_task` placed
            for ``robot``); its ``robot`` names the arm that runs it.
        time_out: Trial length limit [s] (shorter only for quick checks).
        robot: One of :data:`~qpslide.experiment.task.ROBOTS` (default
            ``task.robot``, else ``"jaco3"``).
        replications: Independent participant sets (module docstring).

    Returns:
        ``(results, paths)``: the trials in order, and for each condition the path
        of replication 0's participant 0's first full-attention (else first)
        trial, shape (T, 3) [m].

    Raises:
        InvalidInputError: An unknown ``robot``, a ``task`` placed for another
            robot, a condition named twice or unknown, or fewer than one
            participant, trial or replication.
    """
    for name, value in (
        ("participants", participants),
        ("trials", trials),
        ("replications", replications),
    ):
        if value < 1:
            raise InvalidInputError(name, f"must be at least 1, got {value}")
    unknown = [c for c in conditions if c not in CONDITIONS]
    if unknown:
        raise InvalidInputError(
            "conditions", f"unknown {unknown}; the conditions are {CONDITIONS}"
        )
    twice = sorted({c for c in conditions if list(conditions).count(c) > 1})
    if twice:
        raise InvalidInputError(
            "conditions",
            f"{twice} named more than once: each condition is run once per "
            "participant, name it once",
        )
    task = default_task(robot or "jaco3") if task is None else task
    if robot is not None and robot != task.robot:
        raise InvalidInputError(
            "robot",
            f"the task is placed for {task.robot!r}, not {robot!r}: pass "
            f"default_task({robot!r})",
        )
    arm = ROBOT_FACTORIES[task.robot]()
    controllers = make_controllers(arm, task)
    results, paths = [], {}
    total = replications * trials * len(operators) * len(conditions) * participants
    done = 0
    for k in range(replications):
        people = draw_participants(
            participants, seed, escape, scaling or Scaling(), replication=k
        )
        for name in operators:
            for person in people:
                params = person.parameters()
                order = session_order(person.index, conditions)
                for r in range(trials):
                    trial_seed = person.trial_seed(r)
                    for i, condition in enumerate(order):
                        session = r * len(order) + i  # practice accumulates
                        record = k == 0 and condition not in paths
                        result, path = run_trial(
                            arm,
                            task,
                            controllers,
                            condition,
                            person.model(name, session),
                            trial_seed,
                            participant=person.index,
                            participant_params=params,
                            session=session,
                            repeat=r,
                            replication=k,
                            record=record,
                            time_out=time_out,
                        )
                        results.append(result)
                        if record and path is not None:
                            paths[condition] = path
                        done += 1
                        if progress:
                            what = f"r{k}/{name}/p{person.index}/{condition}"
                            _progress(done, total, what)
    if progress:
        sys.stderr.write("\n")
    return results, paths


def _progress(done: int, total: int, what: str) -> None:
    width = 30
    filled = int(width * done / total)
    sys.stderr.write(
        f"\r[{'#' * filled}{'.' * (width - filled)}] {done}/{total} {what:<28}"
    )
    sys.stderr.flush()


def write_json(path: Path, results: list[TrialResult], summary: dict) -> None:
    """The ``--json`` file: ``{"trials": [...], "summary": {...}}``."""
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(
        json.dumps(
            {"trials": [r.as_json() for r in results], "summary": summary},
            indent=1,
            default=float,
        )
    )
