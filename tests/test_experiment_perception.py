"""The escapes know what a person perceives, never what the controller computes."""

from __future__ import annotations

import numpy as np
import pytest

from qpslide.controller import SlidingController
from qpslide.experiment import perception
from qpslide.experiment import trial as trial_module
from qpslide.experiment.operator import Operator, OperatorModel
from qpslide.experiment.participants import draw_participants
from qpslide.experiment.perception import HAND_REACH, perceive
from qpslide.experiment.task import default_task
from qpslide.experiment.trial import make_controllers, run_trial
from qpslide.halfspaces import HalfSpaces
from qpslide.robots import jaco3


def _controllers(robot, task, detection: float):  # type: ignore[no-untyped-def]
    """Both activations with the controller's detection distance set."""
    return {
        mode: SlidingController(
            robot,
            task.protected,
            activation=mode,
            ignore=task.ignore,
            detection_distance=detection,
        )
        for mode in ("paper", "damper")
    }


def _flipped(controllers):  # type: ignore[no-untyped-def]
    """The same controllers, every row's normal turned the other way."""
    for c in controllers.values():

        def build(tick, real=c.build):  # type: ignore[no-untyped-def]
            first, rows = real(tick)
            if rows.m == 0:
                return first, rows
            return first, HalfSpaces(-rows.normals, rows.offsets, rows.labels, n=rows.n)

        c.build = build
    return controllers


def _recorded(monkeypatch, controllers, model):  # type: ignore[no-untyped-def]
    """Every tick's (hand position, command) of one trial.

    The robot is halted in fixed windows of ticks (100 of every 300), whatever
    the rows say, and follows the command otherwise: its motion never depends
    on the controller, and the escapes are exercised.
    """
    seen: list[tuple[np.ndarray, np.ndarray]] = []
    ticks = [0]

    class Recording(Operator):
        def act(self, t, position, target, cylinders, percept=None):  # type: ignore[no-untyped-def, override]
            command = super().act(t, position, target, cylinders, percept)
            seen.append((position.copy(), command.copy()))
            return command

    def halted_at_times(condition, problem, v_u, gain):  # type: ignore[no-untyped-def]
        ticks[0] += 1
        return 0.0 * v_u if ticks[0] % 300 > 200 else v_u.copy()

    monkeypatch.setattr(trial_module, "Operator", Recording)
    monkeypatch.setattr(trial_module, "command", halted_at_times)
    robot, task = jaco3(), default_task()
    r, _ = run_trial(robot, task, controllers, "stop", model, 3, time_out=40.0)
    return r, seen


@pytest.mark.parametrize("escape", ["along", "informed"])
@pytest.mark.parametrize("change", ["detection 8 cm", "normals flipped"])
def test_the_controller_does_not_change_the_aim(monkeypatch, escape, change):
    """The controller's detection distance or rows changed, the motion not: the
    commands are the same at every tick (the escapes that read the rows bent
    their aim at the band's edge and followed eq. 8's normals: this test fails
    on them within 5 s)."""
    robot, task = jaco3(), default_task()
    model = draw_participants(1, 0, escape)[0].full
    a, first = _recorded(monkeypatch, _controllers(robot, task, 0.05), model)
    other = (
        _controllers(robot, task, 0.08)
        if change.startswith("detection")
        else _flipped(_controllers(robot, task, 0.05))
    )
    b, second = _recorded(monkeypatch, other, model)
    assert a.escapes > 5 and a.escapes == b.escapes
    assert len(first) == len(second) > 1000
    for (p, u), (q, w) in zip(first, second, strict=True):
        np.testing.assert_array_equal(p, q)
        np.testing.assert_array_equal(u, w)


def test_what_is_perceived_is_geometry_near_the_arm(monkeypatch):
    monkeypatch.setattr(perception, "PERCEPTION_RANGE", 0.15)
    robot, task = jaco3(), default_task()
    controllers = make_controllers(robot, task)
    state = (
        controllers["paper"]
        .tick_input(robot.configuration(task.start_angles), 0.02)
        .state
    )
    seen = perceive(
        state.capsules_world, state.ee_position, task.protected, task.ignore
    )
    names = {o.name for o in task.protected.items}
    assert set(seen.names) <= names
    assert (seen.gaps <= 0.15).all()
    np.testing.assert_allclose(np.linalg.norm(seen.normals, axis=1), 1.0)
    # the start: the upper arm 10 cm from the post; the base and the first link
    # on the table are the task's ignored pairs
    assert "post" in seen.names and not seen.at_hand[seen.names.index("post")]
    assert "table" not in seen.names
    assert HAND_REACH > 0
    # the same pose seen twice is the same, whatever controller built the state
    again = perceive(
        state.capsules_world, state.ee_position, task.protected, task.ignore
    )
    np.testing.assert_array_equal(seen.normals, again.normals)
    # a notice distance keeps the nearer surfaces only
    assert seen.within(0.0).gaps.size == int((seen.gaps <= 0.0).sum())


def test_a_stop_with_nothing_in_sight_follows_the_way_the_hand_slid():
    """The hand slid to +x, then stopped with no surface in sight: go on to +x."""
    model = OperatorModel(
        "full", escape="along", direction_noise=0.0, reaction_time=0.25, detour_time=5.0
    )
    op = Operator(model, np.random.default_rng(0))
    target = np.array([0.0, -1.0, 0.0])
    op.act(0.0, np.zeros(3), target, [])
    slid_to = np.array([0.02, 0.0, 0.0])  # asked -y, went +x (a slide)
    op.act(0.4, slid_to, target, [])
    command = op.act(0.8, slid_to, target, [])  # stopped there
    assert op.escapes == 1
    assert command[0] > 0.9 * np.linalg.norm(command)
