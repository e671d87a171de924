"""The simulated experiment: JSON shape, participants, escapes, statistics."""

from __future__ import annotations

import argparse
import io
import json
from dataclasses import replace

import numpy as np
import pytest

import qpslide
from qpslide.cli import experiment, main
from qpslide.experiment import sensitivity
from qpslide.experiment import trial as trial_module
from qpslide.experiment.conditions import CONDITIONS, command
from qpslide.experiment.operator import Operator, OperatorModel, Percept
from qpslide.experiment.participants import (
    Scaling,
    draw_participants,
    session_order,
)
from qpslide.experiment.runner import run_experiment, summarise, table
from qpslide.experiment.stats import compare
from qpslide.experiment.task import default_task, singularity_task
from qpslide.experiment.trial import TIME_OUT, TrialResult, make_controllers, run_trial
from qpslide.robots import jaco3

KEYS = {
    "condition",
    "operator",
    "seed",
    "participant",
    "participant_params",
    "escape",
    "session",
    "repeat",
    "completed",
    "completion_time_s",
    "time_s",
    "timed_out",
    "collisions",
    "protected_violations",
    "max_penetration_m",
    "min_clearance_m",
    "path_length_m",
    "max_speed_ratio",
    "error_score",
    "error_score_unstressed",
}
PEOPLE, SEED = 2, 3


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    out = tmp_path_factory.mktemp("experiment")
    code = main(
        [
            "experiment",
            "--participants",
            str(PEOPLE),
            "--seed",
            str(SEED),
            "--out",
            str(out),
            "--json",
            str(out / "r.json"),
            "--quiet",
        ]
    )
    assert code == 0
    return out, json.loads((out / "r.json").read_text())


@pytest.fixture(scope="module")
def arm():
    robot, task = jaco3(), default_task()
    return robot, task, make_controllers(robot, task)


def test_json_has_the_documented_shape(run):
    _, data = run
    assert set(data) == {"trials", "summary"}
    assert len(data["trials"]) == len(CONDITIONS) * 2 * PEOPLE
    for trial in data["trials"]:
        assert KEYS <= set(trial)
        assert (trial["completion_time_s"] is None) == (not trial["completed"])
        assert trial["timed_out"] == (not trial["completed"])


def test_every_condition_saw_the_same_participants_and_seeds(run):
    _, data = run
    seeds = {}
    for t in data["trials"]:
        seeds.setdefault(t["condition"], set()).add(
            (t["operator"], t["participant"], t["seed"])
        )
    assert len({frozenset(s) for s in seeds.values()}) == 1
    assert len(next(iter(seeds.values()))) == 2 * PEOPLE


def test_every_trial_records_its_participants_parameters(run):
    _, data = run
    people = draw_participants(PEOPLE, SEED)
    for t in data["trials"]:
        person = people[t["participant"]]
        assert t["participant_params"] == json.loads(json.dumps(person.parameters()))
        assert t["escape"] == person.full.escape
    speeds = {t["participant_params"]["full"]["speed"] for t in data["trials"]}
    assert len(speeds) == PEOPLE


def test_participants_differ_are_seeded_and_mix_the_escapes():
    people = draw_participants(13, 0)
    assert people == draw_participants(13, 0)
    assert people != draw_participants(13, 1)
    for name in ("speed", "reaction_time", "direction_noise", "detour_time"):
        values = [getattr(p.full, name) for p in people]
        assert np.std(values) > 0.05 * np.mean(values), name
    assert all(0.06 <= p.full.speed <= 0.16 for p in people)
    habits = [p.full.escape for p in people]
    assert sorted(habits.count(e) for e in ("random", "along", "informed")) == [4, 4, 5]
    assert all(p.divided.escape == p.full.escape for p in people)
    assert all(p.divided.reaction_time > p.full.reaction_time for p in people)
    assert {p.full.escape for p in draw_participants(5, 0, "along")} == {"along"}


def test_scaling_reaches_every_participant():
    base, slow = (
        draw_participants(3, 0),
        draw_participants(3, 0, scaling=Scaling(speed=0.5)),
    )
    for a, b in zip(base, slow, strict=True):
        assert b.full.speed == pytest.approx(0.5 * a.full.speed)
    off = draw_participants(3, 0, scaling=Scaling(omit_while_stuck=0.0))
    assert all(p.divided.omit_while_stuck == 0.0 for p in off)
    assert all(p.divided.omit_while_stuck > 0.0 for p in base)


def test_order_is_counterbalanced(run):
    conditions = list(CONDITIONS)
    rows = [session_order(p, conditions) for p in range(len(conditions))]
    for position in range(len(conditions)):
        assert sorted(r[position] for r in rows) == sorted(conditions)
    _, data = run
    firsts = {
        t["participant"]: t["condition"] for t in data["trials"] if t["session"] == 0
    }
    assert len(set(firsts.values())) == PEOPLE


def _patched_stop(monkeypatch):
    """Make ``slide`` process commands exactly as ``stop`` does."""
    real = trial_module.command

    def fake(condition, problem, v_u, gain):  # type: ignore[no-untyped-def]
        return real("stop" if condition == "slide" else condition, problem, v_u, gain)

    monkeypatch.setattr(trial_module, "command", fake)


@pytest.mark.parametrize("escape", ["random", "along", "informed"])
def test_no_escape_reads_the_condition(arm, monkeypatch, escape):
    """With 'slide' processing commands as 'stop' does, the trials are the same."""
    robot, task, controllers = arm
    model = replace(draw_participants(1, 0, escape)[0].full, escape=escape)
    _patched_stop(monkeypatch)
    a, path_a = run_trial(
        robot, task, controllers, "stop", model, 5, time_out=20.0, record=True
    )
    b, path_b = run_trial(
        robot, task, controllers, "slide", model, 5, time_out=20.0, record=True
    )
    assert a.escapes > 0  # the escape was exercised
    np.testing.assert_array_equal(path_a, path_b)
    assert (a.escapes, a.waypoints_crossed, a.time_s) == (
        b.escapes,
        b.waypoints_crossed,
        b.time_s,
    )


def test_a_trial_not_completed_is_flagged_at_the_time_out(arm):
    robot, task, controllers = arm
    model = draw_participants(1, 0)[0].full
    r, _ = run_trial(robot, task, controllers, "slide", model, 0, time_out=2.0)
    assert not r.completed and r.timed_out
    assert r.completion_time_s is None and r.time_s == 2.0


def test_time_outs_count_in_the_means(run):
    _, data = run
    trials = [TrialResult(**t) for t in data["trials"] if t["operator"] == "full"]
    first = next(t for t in trials if t.condition == "slide")
    assert first.completed  # sliding completes (tested below)
    out = replace(
        first, completed=False, completion_time_s=None, time_s=TIME_OUT, timed_out=True
    )
    trials = [out if t is first else t for t in trials]
    summary = summarise(trials)
    slides = [t.time_s for t in trials if t.condition == "slide"]
    group = summary["groups"]["full/slide"]
    assert TIME_OUT in slides
    assert group["time_s"]["mean"] == pytest.approx(np.mean(slides))
    assert group["timed_out"] == 1
    stops = [t.time_s for t in trials if t.condition == "stop"]
    ratio = summary["comparisons"]["full"]["stop"]["time_ratio"]
    assert ratio == pytest.approx(np.mean(stops) / np.mean(slides))
    assert "1 timed out" in table(summary)


def test_wilcoxon_uses_the_pairs_and_separation_is_noted():
    rng = np.random.default_rng(0)
    b = np.linspace(20.0, 90.0, 10)
    a = b + 2.0  # each participant a little slower; groups overlap widely
    c = compare(a, b, a * 0, b * 0, rng)
    assert c["wilcoxon_time_p"] < 0.01 < 0.3 < c["mann_whitney_time_p"]
    assert not c["separated"]
    assert c["time_difference_s"] == pytest.approx(2.0)
    assert c["time_difference_s_ci95"] == pytest.approx([2.0, 2.0])
    far = compare(b + 100.0, b, b * 0, b * 0, rng)
    assert far["separated"]
    assert far["mann_whitney_time_p"] == pytest.approx(
        far["mann_whitney_floor"], rel=0.05
    )
    low, high = far["time_ratio_ci95"]
    assert low < far["time_ratio"] < high


def _stuck_operator(model: OperatorModel, percept: Percept, steps: int = 12):
    """An operator pushing toward -y at a robot that never moves."""
    op = Operator(model, np.random.default_rng(0))
    here, target = np.zeros(3), np.array([0.3, -1.0, 0.0])
    commands = [
        op.act(0.25 * k, here, target, [], lambda: percept) for k in range(steps)
    ]
    return op, np.array(commands)


WALL = Percept(np.array([[0.0, 1.0, 0.0]]), np.array([True]), np.zeros(1), ("wall",))
#: The same wall seen at the forearm, not at the hand.
ARM_WALL = replace(WALL, at_hand=np.array([False]))
#: A stop with nothing in sight (a joint limit, a singularity: not visible).
NOTHING = Percept()
QUIET = {"direction_noise": 0.0, "reaction_time": 0.25, "detour_time": 10.0}


def test_along_escape_slides_along_what_stopped_it():
    op, cmds = _stuck_operator(OperatorModel("full", escape="along", **QUIET), WALL)
    assert op.escapes == 1
    escaping = cmds[2:]
    assert (escaping @ WALL.normals[0] >= 0).all()  # nothing into the wall
    assert (escaping[:, 0] > 0.05).all()  # along it, toward the target's side


def test_random_escape_ignores_what_stopped_it():
    op, cmds = _stuck_operator(OperatorModel("full", escape="random", **QUIET), WALL)
    assert op.escapes == 1
    assert np.ptp(cmds[2:], axis=0).max() < 1e-12  # one random direction, held
    assert not np.allclose(cmds[2], cmds[0])


def test_informed_operator_plans_around_visible_obstacles_only():
    model = OperatorModel("full", escape="informed", **QUIET)
    _, cmds = _stuck_operator(model, WALL, steps=1)
    assert cmds[0] @ WALL.normals[0] > 0  # bent along the wall before any stop
    _, cmds = _stuck_operator(model, ARM_WALL, steps=1)
    assert cmds[0] @ WALL.normals[0] < 0  # plans at the hand only
    _, cmds = _stuck_operator(model, NOTHING, steps=1)
    assert cmds[0] @ WALL.normals[0] < 0  # nothing seen: straight on
    far = replace(WALL, gaps=np.array([model.notice + 0.01]))
    _, cmds = _stuck_operator(model, far, steps=1)
    assert cmds[0] @ WALL.normals[0] < 0  # farther than it notices


@pytest.mark.parametrize("extra", [0.0, 1.0])
def test_omissions_while_stuck_are_the_parameter(extra):
    model = OperatorModel(
        "divided",
        colour_period=0.5,
        omit_while_stuck=extra,
        escape="random",
        **QUIET,
    )
    op, _ = _stuck_operator(model, Percept(), steps=20)
    assert op.omissions_unstressed == 0 and op.wrong_names == 0
    assert (op.omissions > 5) == (extra > 0)


def test_the_summary_reports_errors_without_the_stuck_omissions(run):
    _, data = run
    for t in data["trials"]:
        if t["operator"] == "full":
            assert t["error_score_unstressed"] == t["error_score"]
        assert t["error_score_unstressed"] <= t["error_score"] + t["omissions"] * 2
    stop = data["summary"]["comparisons"]["divided"]["stop"]
    assert "unstressed_error_difference" in stop


def test_sliding_never_violates_nor_speeds_up(run):
    _, data = run
    for t in data["trials"]:
        if t["condition"] in ("slide", "slide-damper"):
            assert t["protected_violations"] == 0
            assert t["max_penetration_m"] == 0.0
            assert t["max_speed_ratio"] <= 1.0 + 1e-9
            assert t["completed"]


def test_no_trial_counts_a_violation_without_a_penetration(run):
    _, data = run
    for t in data["trials"]:
        deep = t["max_penetration_m"] > trial_module.PENETRATION_TOL
        assert (t["protected_violations"] > 0) == deep
        assert t["joint_limit_clamps"] >= 0


def test_figures_are_written(run):
    out, _ = run
    for name in (
        "time_vs_errors_full.png",
        "time_vs_errors_divided.png",
        "top_view.png",
    ):
        assert (out / name).stat().st_size > 10_000


def test_the_singularity_task_meets_both_singularities():
    robot, task = jaco3(), singularity_task()
    controllers = make_controllers(robot, task)
    model = draw_participants(2, 0, "along")[1].full
    r, _ = run_trial(robot, task, controllers, "slide", model, 1)
    assert r.completed and r.protected_violations == 0
    assert r.active_share.get("shoulder singularity", 0) > 0.01
    assert r.active_share.get("elbow singularity", 0) > 0


def test_sensitivity_prints_the_paper_beside_each_row(monkeypatch):
    real = sensitivity.run_sensitivity

    def short(**kwargs):  # type: ignore[no-untyped-def]
        return real(**kwargs, rows=sensitivity.ROWS[1:2], time_out=12.0)

    monkeypatch.setattr(sensitivity, "run_sensitivity", short)
    args = argparse.Namespace(
        sensitivity=True,
        participants=2,
        trials=1,
        seed=0,
        quiet=True,
        json=None,
        replications=1,
        task="paper",
        robot="jaco3",
        omit_while_stuck=0.1,
    )
    out = io.StringIO()
    assert experiment(args, out) == 0
    text = out.getvalue()
    assert "| paper (13 people) | 1.86 | 1.97 | +0.7 | +7.2 |" in text
    assert "| escape along |" in text
    assert text.count("holds in ") == 6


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


def test_informed_escape_follows_what_it_sees_and_detours_otherwise():
    model = OperatorModel("full", escape="informed", **QUIET)
    op, cmds = _stuck_operator(model, WALL)
    assert op.escapes == 1
    assert (cmds[2:] @ WALL.normals[0] >= 0).all() and (cmds[2:, 0] > 0.05).all()
    op, cmds = _stuck_operator(model, ARM_WALL)
    assert op.escapes == 1  # a wall at the forearm: away from it, as a person reads it
    assert (cmds[2:] @ WALL.normals[0] >= 0).all()
    op, cmds = _stuck_operator(model, NOTHING)
    assert op.escapes == 1
    assert np.ptp(cmds[2:], axis=0).max() < 1e-12  # a random detour, held


def test_a_seed_gives_the_same_experiment():
    def once():  # type: ignore[no-untyped-def]
        results, _ = run_experiment(
            participants=2,
            operators=("divided",),
            conditions=("stop",),
            seed=4,
            progress=False,
            time_out=8.0,
        )
        return [r.as_json() for r in results]

    first = once()
    assert first == once()
    assert first[0]["participant_params"] != first[1]["participant_params"]
