"""The experiment's figures: no global matplotlib state, legends that say it all.

The figures are drawn from synthetic trials and paths (no experiment is run).
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.text import Annotation

from qpslide.experiment import figures
from qpslide.experiment.conditions import CONDITIONS
from qpslide.experiment.task import default_task
from qpslide.experiment.trial import TIME_OUT, TrialResult

ROOT = Path(__file__).resolve().parents[1]


def trial(condition, operator="full", time=30.0, errors=3):
    return TrialResult(
        condition=condition,
        operator=operator,
        seed=0,
        completed=time is not None,
        completion_time_s=time,
        collisions=errors // 3,
        protected_violations=0,
        max_penetration_m=0.0,
        min_clearance_m=0.05,
        path_length_m=1.0,
        max_speed_ratio=1.0,
        error_score=errors,
        time_in_violation_s=0.0,
        waypoints_crossed=4,
        faulted=False,
        active_share={},
        participant=0,
        participant_params={},
        escape="random",
        session=0,
        repeat=0,
        time_s=TIME_OUT if time is None else time,
        timed_out=time is None,
        error_score_unstressed=errors,
        omissions=0,
        wrong_names=0,
        escapes=0,
        time_escaping_s=0.0,
    )


@pytest.fixture(scope="module")
def results():
    return [
        trial(c, op, t, e)
        for op in ("full", "divided")
        for c in CONDITIONS
        for t, e in ((25.0, 3), (35.0, 6), (None, 9))
    ]


@pytest.fixture(scope="module")
def paths():
    task = default_task()
    line = np.linspace(task.waypoints[0], task.waypoints[-1], 50)
    other = line + np.array([0.02, 0.0, 0.0])
    # slide and sequential identical, as they often are
    return {c: (other if c.startswith("stop") else line) for c in CONDITIONS}


def legend_texts(fig: Figure) -> list[str]:
    (ax,) = fig.axes
    return [t.get_text() for t in ax.get_legend().get_texts()]


def test_time_vs_errors_legend_says_the_large_marks_are_means(results):
    fig = figures.time_vs_errors(results, "divided")
    assert isinstance(fig, Figure)
    texts = legend_texts(fig)
    assert set(CONDITIONS) <= set(texts)
    assert any("mean" in t for t in texts)
    (ax,) = fig.axes
    assert "trial" in ax.get_legend().get_title().get_text()


def test_top_view_keeps_identical_paths_visible(paths):
    fig = figures.top_view(default_task(), paths)
    texts = legend_texts(fig)
    assert "sequential (same path as slide)" in texts
    (ax,) = fig.axes
    lines = {line.get_label(): line for line in ax.get_lines()}
    drawn = [lines[t] for t in texts if t.split(" ")[0] in CONDITIONS]
    styles = {(line.get_linewidth(), str(line.get_linestyle())) for line in drawn}
    assert len(styles) == len(CONDITIONS)  # no two conditions drawn alike


def test_top_view_labels_do_not_overlap(paths):
    fig = figures.top_view(default_task(), paths)
    renderer = FigureCanvasAgg(fig).get_renderer()
    fig.draw(renderer)
    (ax,) = fig.axes
    labels = {
        t.get_text(): t.get_window_extent(renderer)
        for t in ax.texts
        if isinstance(t, Annotation)
    }
    waypoints = [k for k in labels if k.startswith("W")]
    names = [k for k in labels if not k.startswith("W")]
    assert len(waypoints) == len(default_task().waypoints)
    assert {"block", "wall", "post", "prism"} <= set(names)
    for w in waypoints:
        for other in waypoints + names:
            if other != w:
                assert not labels[w].overlaps(labels[other]), (w, other)


def test_save_writes_a_png(results, tmp_path):
    path = figures.save(figures.time_vs_errors(results, "full"), tmp_path / "f.png")
    assert path.read_bytes().startswith(b"\x89PNG")


def test_drawing_leaves_matplotlib_as_it_was():
    """No backend switch, no pyplot figure: a notebook's inline plots keep working."""
    code = """
import sys
import matplotlib
matplotlib.use("svg")
from qpslide.experiment import figures
from qpslide.experiment.task import default_task
import numpy as np
task = default_task()
figures.top_view(task, {"slide": task.waypoints})
figures.time_vs_errors([], "full")
print("BACKEND", matplotlib.get_backend(), "pyplot" in str(sys.modules.keys()))
"""
    done = subprocess.run(
        [sys.executable, "-c", code],
        env={**os.environ, "PYTHONPATH": str(ROOT)},
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert "BACKEND svg False" in done.stdout, done.stdout + done.stderr
