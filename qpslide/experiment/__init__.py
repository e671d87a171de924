"""The paper's experiment (Section VI), simulated with documented operator models.

``qpslide experiment`` runs every condition (:mod:`~qpslide.experiment.conditions`)
with the same seeded operators (:mod:`~qpslide.experiment.operator`) on the task
scene (:mod:`~qpslide.experiment.task`), and reports the metrics
(:mod:`~qpslide.experiment.trial`, :mod:`~qpslide.experiment.runner`). These are
simulation results of a stated operator model, not claims about people.
"""

from qpslide.experiment.runner import run_experiment, summarise, table, write_json

__all__ = ["run_experiment", "summarise", "table", "write_json"]
