"""The simulated experiment: JSON shape, pairing, each condition's invariants."""

from __future__ import annotations

import json

import numpy as np
import pytest

import qpslide
from qpslide.cli import main
from qpslide.experiment.conditions import CONDITIONS, command

KEYS = {
    "condition",
    "operator",
    "seed",
    "completed",
    "completion_time_s",
    "collisions",
    "protected_violations",
    "max_penetration_m",
    "min_clearance_m",
    "path_length_m",
    "max_speed_ratio",
}


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    out = tmp_path_factory.mktemp("experiment")
    code = main(
        [
            "experiment",
            "--trials",
            "1",
            "--seed",
            "3",
            "--out",
            str(out),
            "--json",
            str(out / "r.json"),
            "--quiet",
        ]
    )
    assert code == 0
    return out, json.loads((out / "r.json").read_text())


def test_json_has_the_documented_shape(run):
    _, data = run
    assert set(data) == {"trials", "summary"}
    assert len(data["trials"]) == len(CONDITIONS) * 2
    for trial in data["trials"]:
        assert KEYS <= set(trial)
        assert (trial["completion_time_s"] is None) == (not trial["completed"])


def test_every_condition_saw_the_same_seeds(run):
    _, data = run
    seeds = {}
    for t in data["trials"]:
        seeds.setdefault(t["condition"], set()).add((t["operator"], t["seed"]))
    assert len({frozenset(s) for s in seeds.values()}) == 1


def test_sliding_never_violates_nor_speeds_up(run):
    _, data = run
    for t in data["trials"]:
        if t["condition"] in ("slide", "slide-damper"):
            assert t["protected_violations"] == 0
            assert t["max_penetration_m"] == 0.0
            assert t["max_speed_ratio"] <= 1.0 + 1e-9
            assert t["completed"]


def test_figures_are_written(run):
    out, _ = run
    for name in (
        "time_vs_errors_full.png",
        "time_vs_errors_divided.png",
        "top_view.png",
    ):
        assert (out / name).stat().st_size > 10_000


def test_stop_is_zero_exactly_when_a_limitation_is_hit():
    problem = qpslide.HalfSpaces([[1.0, 0, 0], [0, 1.0, 0]])
    np.testing.assert_array_equal(
        command("stop", problem, np.array([-0.1, 0.1, 0]), 0.1), 0
    )
    v = np.array([0.1, 0.0, -0.1])
    np.testing.assert_array_equal(command("stop", problem, v, 0.1), v)
    np.testing.assert_allclose(
        command("slide", problem, np.array([-0.1, 0.1, 0]), 0.1), [0, 0.1, 0]
    )


def test_sequential_can_trespass_where_slide_does_not():
    problem = qpslide.HalfSpaces([[1.0, 0, 0], [-1.0, 1.0, 0]])
    v_u = np.array([-1.0, -2.0, 0.5])
    assert problem.slack(command("sequential", problem, v_u, 0.1)).min() < -0.1
    assert problem.slack(command("slide", problem, v_u, 0.1)).min() > -1e-12
