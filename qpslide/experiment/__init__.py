"""The paper's experiment (Section VI), simulated with documented operator models.

``qpslide experiment`` has simulated participants
(:mod:`~qpslide.experiment.participants`, each with its own parameters) do every
condition (:mod:`~qpslide.experiment.conditions`) as seeded operators
(:mod:`~qpslide.experiment.operator`) on the task scene
(:mod:`~qpslide.experiment.task`), and reports the metrics
(:mod:`~qpslide.experiment.trial`, :mod:`~qpslide.experiment.runner`) with
paired statistics (:mod:`~qpslide.experiment.stats`); ``--sensitivity``
(:mod:`~qpslide.experiment.sensitivity`) shows how the result moves with the
operator model. These are simulation results of a stated operator model, not
claims about people.
"""

from qpslide.experiment.runner import run_experiment, summarise, table, write_json

__all__ = ["run_experiment", "summarise", "table", "write_json"]
