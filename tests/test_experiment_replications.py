"""The experiment's statistics: pairs, replications, floors, and the baselines."""

from __future__ import annotations

import json
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

import qpslide
from qpslide.experiment import trial as trial_module
from qpslide.experiment.conditions import command, joint_command, speed_scale
from qpslide.experiment.participants import draw_participants
from qpslide.experiment.runner import run_experiment, summarise, table
from qpslide.experiment.sensitivity import survivors
from qpslide.experiment.stats import compare
from qpslide.experiment.task import default_task
from qpslide.experiment.trial import PENETRATION_TOL, make_controllers, run_trial
from qpslide.robots import jaco3

ROOT = Path(__file__).resolve().parents[1]


def _speeds(people) -> set[float]:  # type: ignore[no-untyped-def]
    return {p.full.speed for p in people}


def test_replications_and_adjacent_seeds_draw_different_participants():
    reps = [draw_participants(13, 0, replication=k) for k in range(3)]
    assert reps[0] == draw_participants(13, 0)  # replication 0 is the seed's set
    for a in range(3):
        for b in range(a + 1, 3):
            assert not _speeds(reps[a]) & _speeds(reps[b])
    # no participant of seed 1 is one of seed 0 (trial seeds were seed + p)
    assert not _speeds(draw_participants(13, 0)) & _speeds(draw_participants(13, 1))
    seeds = {p.trial_seed(r) for rep in reps for p in rep for r in range(2)}
    assert len(seeds) == 3 * 13 * 2
    # a participant's parameters do not move with the number of participants
    assert draw_participants(5, 0, "along", replication=1)[:3] == draw_participants(
        3, 0, "along", replication=1
    )


def test_mixed_habits_leave_no_habit_the_extra_participant_always():
    extra = set()
    for k in range(12):
        habits = [p.full.escape for p in draw_participants(13, 0, replication=k)]
        counts = {e: habits.count(e) for e in ("random", "along", "informed")}
        assert sorted(counts.values()) == [4, 4, 5]
        extra |= {e for e, c in counts.items() if c == 5}
    assert extra == {"random", "along", "informed"}


@pytest.fixture(scope="module")
def repeated():
    results, _ = run_experiment(
        participants=3,
        trials=2,
        replications=2,
        conditions=("stop", "slide"),
        operators=("full",),
        progress=False,
        time_out=3.0,
    )
    return results


def test_repeats_are_averaged_per_participant_and_sessions_count_on(repeated):
    summary = summarise(repeated)
    for each in summary["replications"]:
        assert each["comparisons"]["full"]["stop"]["n"] == 3  # pairs: participants
        assert each["groups"]["full/stop"]["trials"] == 6
    assert summary["comparisons"]["full"]["stop"]["n"] == 6  # both replications
    for k in range(2):
        for p in range(3):
            mine = [r for r in repeated if (r.replication, r.participant) == (k, p)]
            assert sorted(r.session for r in mine) == [0, 1, 2, 3]
            later = [r for r in mine if r.repeat == 1]
            assert min(r.session for r in later) == 2  # practice accumulates


def test_replications_differ_and_the_table_gives_their_spread(repeated):
    params = {
        k: {json.dumps(r.participant_params) for r in repeated if r.replication == k}
        for k in range(2)
    }
    assert len(params[0]) == len(params[1]) == 3 and not params[0] & params[1]
    summary = summarise(repeated)
    spread = summary["spread"]["comparisons"]["full"]["stop"]["time_ratio"]
    ratios = [
        e["comparisons"]["full"]["stop"]["time_ratio"] for e in summary["replications"]
    ]
    assert spread["values"] == ratios
    assert spread["min"] == min(ratios) and spread["max"] == max(ratios)
    text = table(summary)
    assert "2 replications: time ratio" in text and "(each: " in text


def test_a_condition_named_twice_is_refused():
    with pytest.raises(qpslide.InvalidInputError, match="more than once"):
        run_experiment(participants=1, conditions=("stop", "stop"), progress=False)


def test_a_claim_without_an_interval_does_not_hold():
    with_ci = {
        "time_ratio": 2.0,
        "time_ratio_ci95": [1.5, 2.5],
        "error_difference": 1.0,
        "error_difference_ci95": [0.5, 1.5],
        "unstressed_error_difference": 1.0,
        "unstressed_error_difference_ci95": [0.5, 1.5],
    }
    none = {k: (None if k.endswith("_ci95") else v) for k, v in with_ci.items()}
    rows = [
        {"full": [none], "divided": [none]},
        {"full": [with_ci], "divided": [with_ci]},
    ]
    lines = survivors(rows)
    assert lines[0].endswith("holds in 1/2 rows")  # slower: only the row with CIs
    assert lines[1].endswith("holds in 1/2 rows")  # reaches the paper's: not 2/2
    assert "count as not holding" in lines[-1]


def test_the_mann_whitney_floor_is_computed_on_the_tied_values():
    rng = np.random.default_rng(0)
    n = 13
    b = np.linspace(20.0, 40.0, n)
    a = np.r_[np.full(5, 150.0), np.linspace(60.0, 90.0, n - 5)]  # 5 time-outs tie
    c = compare(a, b, a * 0, b * 0, rng)
    assert c["separated"]
    assert c["mann_whitney_time_p"] == pytest.approx(c["mann_whitney_floor"])
    untied = compare(b + 100.0, b, b * 0, b * 0, rng)
    assert untied["mann_whitney_floor"] == pytest.approx(8.25e-6, rel=1e-3)
    assert c["mann_whitney_floor"] < untied["mann_whitney_floor"]  # ties lower it
    mixed = compare(b + 5.0, b, b * 0, b * 0, rng)  # overlapping: above the floor
    assert mixed["mann_whitney_time_p"] > mixed["mann_whitney_floor"]


def test_a_violation_is_counted_only_with_a_penetration(monkeypatch):
    robot, task = jaco3(), default_task()
    controllers = make_controllers(robot, task)
    real = trial_module._integrate_clamped

    def always_clamped(*args):  # type: ignore[no-untyped-def]
        return real(*args)[0], 1

    monkeypatch.setattr(trial_module, "_integrate_clamped", always_clamped)
    model = draw_participants(1, 0)[0].full
    r, _ = run_trial(robot, task, controllers, "stop", model, 0, time_out=1.0)
    assert r.joint_limit_clamps == 50  # every tick of the second
    assert r.protected_violations == 0 and r.max_penetration_m == 0.0


def test_no_trial_counts_a_violation_without_a_penetration(repeated):
    for r in repeated:
        assert (r.protected_violations > 0) == (r.max_penetration_m > PENETRATION_TOL)


def test_stop_scaled_slows_to_a_speed_limit_and_halts_at_a_limitation():
    speed_row = qpslide.HalfSpaces([[-1.0, 0.0, 0.0]], [-0.05])  # v_x <= 0.05
    v_u = np.array([0.1, 0.02, 0.0])
    np.testing.assert_array_equal(command("stop", speed_row, v_u, 0.1), 0)
    assert speed_scale(speed_row, v_u) == pytest.approx(0.5)
    np.testing.assert_allclose(command("stop-scaled", speed_row, v_u, 0.1), v_u / 2)
    wall = qpslide.HalfSpaces([[-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]], [-0.05, 0.0])
    np.testing.assert_array_equal(command("stop-scaled", wall, v_u, 0.1), 0)
    free = np.array([0.01, -0.02, 0.0])
    np.testing.assert_array_equal(command("stop-scaled", wall, free, 0.1), free)


def test_stop_scaled_in_joint_space_reaches_the_largest_share():
    J = np.array([[1.0, 0.0, 0.0, 1.0], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0]])
    limits = np.vstack([-np.eye(4), np.eye(4)])  # |qdot_k| <= 0.02
    rows = qpslide.HalfSpaces(limits, np.full(8, -0.02), n=4)
    v_u = np.array([0.08, 0.0, 0.0])  # needs 0.04 per joint 1 and 4: twice the limit
    np.testing.assert_array_equal(joint_command("stop", rows, J, v_u, 0.1), 0)
    qdot = joint_command("stop-scaled", rows, J, v_u, 0.1)
    np.testing.assert_allclose(J @ qdot, v_u / 2, atol=1e-9)
    assert rows.slack(qdot).min() >= -1e-9


def _cli(*args: str, cwd: Path):  # type: ignore[no-untyped-def]
    return subprocess.run(
        [sys.executable, "-m", "qpslide.cli", "experiment", *args],
        cwd=cwd,
        env={"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin"},
        capture_output=True,
        text=True,
        timeout=120,
    )


def test_help_shows_replications_and_omit_while_stuck(tmp_path):
    done = _cli("--help", cwd=tmp_path)
    text = " ".join(done.stdout.split())
    assert "--replications R" in text and "--omit-while-stuck P" in text
    assert "(default: 0.1)" in text


def test_omit_while_stuck_reaches_the_participants_and_the_json(tmp_path):
    from qpslide.cli import main

    out = tmp_path / "r.json"
    code = main(
        [
            "experiment",
            *("--participants", "2", "--condition", "slide", "--operator"),
            *("divided", "--omit-while-stuck", "0.3", "--quiet"),
            *("--out", str(tmp_path), "--json", str(out)),
        ]
    )
    assert code == 0
    data = json.loads(out.read_text())
    assert data["summary"]["omit_while_stuck"] == 0.3
    for t in data["trials"]:
        assert t["participant_params"]["divided"]["omit_while_stuck"] == 0.3


def test_the_json_replays_a_trial(repeated):
    robot, task = jaco3(), default_task()
    first = repeated[-1]
    person = draw_participants(3, 0, replication=first.replication)[first.participant]
    model = person.model(first.operator, first.session)
    again, _ = run_trial(
        robot,
        task,
        make_controllers(robot, task),
        first.condition,
        model,
        first.seed,
        time_out=3.0,
    )
    assert replace(again, participant_params={}).time_s == first.time_s
    assert again.escapes == first.escapes and again.path_length_m == first.path_length_m
