"""The paper's experiment (Section VI), simulated with documented operator models.

``qpslide experiment`` has simulated participants
(:mod:`~qpslide.experiment.participants`, each with its own parameters) do every
condition (:mod:`~qpslide.experiment.conditions`) as seeded operators
(:mod:`~qpslide.experiment.operator`, who perceive only what a person sees,
:mod:`~qpslide.experiment.perception`) on the task scene
(:mod:`~qpslide.experiment.task`), and reports the metrics
(:mod:`~qpslide.experiment.trial`, :mod:`~qpslide.experiment.runner`) with
paired statistics (:mod:`~qpslide.experiment.stats`), over independent
replications of the participants if asked; ``--sensitivity``
(:mod:`~qpslide.experiment.sensitivity`) shows how the result moves with the
operator model. These are simulation results of a stated operator model, not
claims about people.

The names below are imported from :mod:`~qpslide.experiment.runner` on first use,
so that reading :data:`~qpslide.experiment.conditions.CONDITIONS` (the command
line's ``--help``) does not load the robot model.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING

__all__ = ["run_experiment", "summarise", "table", "write_json"]


def __getattr__(name: str) -> object:
    """Import :mod:`~qpslide.experiment.runner` when one of its names is used."""
    if name not in __all__:
        raise AttributeError(f"module 'qpslide.experiment' has no attribute {name!r}")
    value = getattr(importlib.import_module("qpslide.experiment.runner"), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted({*globals(), *__all__})


if TYPE_CHECKING:
    from qpslide.experiment.runner import run_experiment, summarise, table, write_json
