"""``qpslide experiment --task moving``: a box moved into the path, seen by a camera."""

from __future__ import annotations

import contextlib
import io
import json

import numpy as np
import pytest

from qpslide.capsule import Capsule
from qpslide.cli import main
from qpslide.errors import InvalidInputError
from qpslide.experiment import moving as moving_module
from qpslide.experiment.moving import CLOUD_NAME, LiveScenes
from qpslide.experiment.participants import draw_participants
from qpslide.experiment.runner import run_experiment, summarise, table
from qpslide.experiment.task import default_task, moving_task
from qpslide.experiment.trial import make_controllers, run_trial
from qpslide.point_cloud import PointCloud, voxel_gap
from qpslide.proximity import proximities
from qpslide.robots import jaco3
from qpslide.scene import Scene

#: Long enough for the hand to cross W3 under slide (about 16-22 s) and to meet
#: the box, short enough for the default run.
TIME_OUT = 45.0


@pytest.fixture(scope="module")
def arm():
    robot, task = jaco3(), moving_task()
    return robot, task, make_controllers(robot, task)


@pytest.fixture(scope="module")
def small():
    """Two participants, full attention, stop and slide, the scenes each tick got."""
    return run_experiment(
        participants=2,
        operators=("full",),
        conditions=("stop", "slide"),
        task=moving_task(),
        time_out=TIME_OUT,
        progress=False,
    )[0]


def _hand_radius(robot, q) -> float:  # type: ignore[no-untyped-def]
    return float(robot.kinematics(q).capsule_radii[-1])


def test_the_box_waits_out_of_the_way_and_moves_in_at_its_speed():
    task = moving_task()
    box = task.moving
    assert box is not None
    w3, w4 = task.waypoints[2], task.waypoints[3]
    robot = jaco3()
    r = _hand_radius(robot, robot.configuration(task.start_angles))
    straight = [Capsule("straight", w3, w4, r)]
    # waiting: nothing going straight from W3 to W4 comes within detection of it
    waiting = Scene([box.at(None)], detection_distance=0.05)
    assert not proximities(straight, waiting)
    # moved in: the straight path runs into it
    rest = Scene([box.at(box.duration + 1.0)], detection_distance=0.05)
    assert min(p.distance for p in proximities(straight, rest)) < -0.03
    # at 0.1 m/s, square to the path, horizontally, then still
    half = box.at(0.5 * box.duration)
    way = 0.5 * box.travel * np.asarray(box.direction)
    np.testing.assert_allclose(half.center, np.asarray(box.start) + way)
    np.testing.assert_allclose(np.linalg.norm(half.velocity), 0.1)
    assert abs(half.velocity[2]) == 0.0
    assert abs(np.asarray(box.direction) @ (w4 - w3)) < 1e-12
    assert not box.at(box.duration + 0.1).moving and not box.at(None).moving


def test_the_task_is_jaco3s_only():
    with pytest.raises(InvalidInputError, match="jaco3"):
        moving_task("panda")
    assert default_task().moving is None


def test_the_controller_never_gets_the_box_as_a_primitive(arm, monkeypatch):
    robot, task, controllers = arm
    scenes: list[Scene] = []
    controller = controllers["paper"]
    original = type(controller).tick_input

    def spy(self, q, dt, scene=None):  # type: ignore[no-untyped-def]
        tick = original(self, q, dt, scene=scene)
        scenes.append(self.scene)  # the scene this tick saw
        return tick

    monkeypatch.setattr(type(controller), "tick_input", spy)
    person = draw_participants(1, 0)[0]
    result, _ = run_trial(
        robot,
        task,
        controllers,
        "slide",
        person.model("full"),
        person.trial_seed(0),
        time_out=TIME_OUT,
    )
    assert result.box_started_s is not None  # it moved in during the trial
    static = {item.name for item in task.protected.items}
    seen_box = False
    for scene in scenes:
        names = {item.name for item in scene.items}
        assert names == static | {CLOUD_NAME}  # the static primitives and the cloud
        assert task.moving.name not in names
        assert [c.name for c in scene.clouds] == [CLOUD_NAME]
        assert all(o.name in static for o in scene.obstacles)
        cloud = scene[CLOUD_NAME]
        assert isinstance(cloud, PointCloud)
        if len(cloud):
            rest = task.moving.at(task.moving.duration + 1.0)
            far = np.abs(cloud.voxel_centers - rest.center).max(axis=1)
            seen_box |= bool((far < 0.05 + voxel_gap(cloud.resolution)).any())
    assert seen_box  # the camera did show the box where it came to rest
    assert result.camera_frames == pytest.approx(30 * result.time_s, abs=2)


def test_the_box_enters_the_path_in_every_trial_that_reaches_it(small):
    assert len(small) == 4
    for r in small:
        if r.box_started_s is not None:  # the hand crossed W3: the box moved in
            assert r.box_in_path, (r.participant, r.condition)
        else:
            assert r.waypoints_crossed <= 2 and r.box_in_path is False
    slide = [r for r in small if r.condition == "slide"]
    assert all(r.box_started_s is not None for r in slide)  # not vacuous


def test_the_metrics_measure_the_true_box_not_the_cloud(small):
    met = [r for r in small if r.box_started_s is not None]
    assert met
    for r in met:
        assert r.min_clearance_m <= r.box_min_clearance_m
        assert "obstacle " + CLOUD_NAME in r.active_share or r.condition == "stop"
    summary = summarise(small)
    text = table(summary)
    assert "box moved in (hand past W3)" in text
    for key, g in summary["groups"].items():
        assert g["box"]["moved_in"] == sum(
            r.box_started_s is not None
            for r in small
            if f"{r.operator}/{r.condition}" == key
        )


def test_a_frame_is_the_cloud_of_the_whole_frame():
    """The fewer rays (only the box and the capsules that may hide it) change
    nothing: the same voxels as the whole scene and arm drawn and cut out."""
    robot, task = jaco3(), moving_task()
    live = LiveScenes(task.protected, task.moving, robot)
    live.skip_far = False
    rng = np.random.default_rng(1)
    occluded = 0
    for _ in range(25):
        live._box = task.moving.at(rng.uniform(-1.0, 3.0))
        live._still = None
        angles = np.clip(
            task.start_angles + rng.uniform(-1.0, 1.0, 3), robot.lower, robot.upper
        )
        q = robot.configuration(angles)
        fast, whole = live.cloud(q), live.full_cloud(q)
        assert fast is not None
        np.testing.assert_array_equal(fast.voxel_keys, whole.voxel_keys)
        arm_ = moving_module.Arm(robot.kinematics(q))
        occluded += bool(moving_module.occluders(live.camera, live.box, arm_).any())
    assert 0 < occluded < 25  # both kinds of frame were compared


def test_frames_left_out_far_from_the_arm_change_nothing(arm, monkeypatch):
    robot, task, controllers = arm
    person = draw_participants(1, 0)[0]

    def once(skip: bool) -> dict:
        init = LiveScenes.__init__

        def patched(self, *args):  # type: ignore[no-untyped-def]
            init(self, *args)
            self.skip_far = skip

        monkeypatch.setattr(LiveScenes, "__init__", patched)
        result, path = run_trial(
            robot,
            task,
            controllers,
            "slide",
            person.model("full"),
            person.trial_seed(0),
            time_out=TIME_OUT,
            record=True,
        )
        return result.as_json() | {"path": path.tolist()}

    assert once(True) == once(False)


def test_the_command_line_runs_the_task(tmp_path):
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        code = main(
            [
                "experiment",
                "--task",
                "moving",
                "--participants",
                "1",
                "--operator",
                "full",
                "--condition",
                "slide",
                "--out",
                str(tmp_path),
                "--json",
                str(tmp_path / "r.json"),
                "--quiet",
            ]
        )
    assert code == 0
    text = out.getvalue()
    assert "task 'moving'" in text and "box in the hand's straight path" in text
    trial = json.loads((tmp_path / "r.json").read_text())["trials"][0]
    assert trial["box_started_s"] is not None and trial["box_in_path"] is True
    assert trial["camera_frames"] > 0
