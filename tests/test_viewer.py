"""The 3-D viewer: its meshes, its page, the live controls, the replay, the CLI.

viser is part of the ``test`` extra: without it these tests FAIL (they never
skip). The browser test needs Debian's ``chromium``: without it, it is skipped
locally and fails in CI (environment variable ``CI`` set), where ``.ci/run``
installs it.
"""

from __future__ import annotations

import importlib
import os
import shutil
import subprocess
import sys
import threading
import time
import urllib.request
from pathlib import Path

import numpy as np
import pytest

import qpslide
from qpslide.robots import jaco3
from qpslide.viewer import shapes

ROOT = Path(__file__).resolve().parents[1]


def _require_viser() -> None:
    try:
        importlib.import_module("viser")
    except ImportError as err:
        pytest.fail(
            f"viser is needed by the viewer ({err}); install the test extra: "
            "python3 -m pip install '.[test]'",
            pytrace=False,
        )


@pytest.fixture(scope="module")
def robot():
    return jaco3()


@pytest.fixture
def viewer_factory(robot):
    _require_viser()
    from qpslide.viewer import Viewer

    made = []

    def make(scene=None, **kwargs):
        viewer = Viewer(robot, scene or qpslide.Scene(), port=0, **kwargs)
        made.append(viewer)
        return viewer

    yield make
    for viewer in made:
        viewer.close()


def _block_scene():
    return qpslide.Scene(
        [
            qpslide.Box(center=(0.2, -0.6, 0.25), size=(0.2, 0.3, 0.4), name="block"),
            qpslide.HalfSpaceZone(point=(0, 0, 0.05), normal=(0, 0, 1), name="table"),
        ]
    )


# --- meshes (numpy only) -------------------------------------------------------


def _closest_on_segment(x, p0, p1):
    t = np.clip((x - p0) @ (p1 - p0) / ((p1 - p0) @ (p1 - p0)), 0.0, 1.0)
    return p0 + t[..., None] * (p1 - p0)


def test_capsule_mesh_lies_on_the_capsule_and_faces_outward():
    p0, p1, r = np.array([0.1, -0.2, 0.3]), np.array([0.3, 0.1, 0.2]), 0.05
    vertices, faces = shapes.capsule_mesh(p0, p1, r)
    distance = np.linalg.norm(vertices - _closest_on_segment(vertices, p0, p1), axis=1)
    np.testing.assert_allclose(distance, r, atol=1e-12)
    a, b, c = (vertices[faces[:, k]] for k in range(3))
    normals = np.cross(b - a, c - a)
    centres = (a + b + c) / 3
    outward = np.einsum(
        "ij,ij->i", normals, centres - _closest_on_segment(centres, p0, p1)
    )
    assert (outward > 0).all()
    # both ends are reached: the poles lie on the axis beyond p0 and p1
    axis = (p1 - p0) / np.linalg.norm(p1 - p0)
    reach = (vertices - p0) @ axis
    assert reach.min() == pytest.approx(-r) and reach.max() == pytest.approx(
        np.linalg.norm(p1 - p0) + r
    )


def test_hull_mesh_is_the_prism_with_outward_faces():
    from qpslide.experiment.task import default_task

    prism = default_task().protected["prism"]
    vertices, faces = shapes.hull_mesh(prism.vertices)
    assert len(vertices) == 6 and len(faces) == 8  # 2 triangles + 3 rectangles
    centre = vertices.mean(axis=0)
    a, b, c = (vertices[faces[:, k]] for k in range(3))
    normals = np.cross(b - a, c - a)
    assert (np.einsum("ij,ij->i", normals, a - centre) > 0).all()


def test_box_edges_and_faces_match_the_box():
    rotation = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    centre, size = np.array([1.0, 2.0, 3.0]), np.array([0.2, 0.4, 0.6])
    edges = shapes.box_edges(centre, size, rotation)
    lengths = np.sort(np.linalg.norm(edges[:, 1] - edges[:, 0], axis=1))
    np.testing.assert_allclose(lengths, np.repeat(np.sort(size), 4))
    zone = qpslide.BoxZone(center=centre, size=size, rotation=rotation, name="room")
    for k in range(6):
        corners, _ = shapes.box_face(centre, size, rotation, k)
        # the face lies in the zone's face plane k: n . x = o
        np.testing.assert_allclose(corners @ zone.normals[k], zone.offsets[k])


def test_half_space_square_lies_in_the_plane():
    zone = qpslide.HalfSpaceZone(point=(0.3, 0.2, 0.05), normal=(0, 0, 1), name="t")
    quaternion, centre = shapes.half_space_square(zone)
    np.testing.assert_allclose(centre, (0.0, 0.0, 0.05))
    np.testing.assert_allclose(np.abs(quaternion), (1.0, 0.0, 0.0, 0.0), atol=1e-12)


# --- the page -----------------------------------------------------------------


def test_port_zero_serves_the_page_on_a_free_port(viewer_factory):
    viewer = viewer_factory()
    port = int(viewer.url.rsplit(":", 1)[1])
    assert port > 0
    with urllib.request.urlopen(viewer.url, timeout=10) as response:
        page = response.read().decode("utf-8", "replace")
    assert "<html" in page.lower()


def test_bad_port_is_refused(robot):
    _require_viser()
    from qpslide.viewer import Viewer

    with pytest.raises(qpslide.InvalidInputError, match="port"):
        Viewer(robot, qpslide.Scene(), port=70000)


def test_update_draws_the_tick_and_highlights_the_active_limitation(
    robot, viewer_factory
):
    from qpslide.viewer import viewer as module

    scene = _block_scene()
    viewer = viewer_factory(scene)
    controller = qpslide.SlidingController(
        robot, scene, activation="damper", ignore=[("j2s6s200_link_base", "*")]
    )
    q = robot.home
    for _ in range(300):  # the README's run: down and sideways onto the block
        step = controller.step(q, [0.05, 0.0, -0.1], dt=0.01)
        q = robot.integrate(q, step.qdot, 0.01)
    step = controller.step(q, [0.05, 0.0, -0.1], dt=0.01)
    assert "obstacle block @ j2s6s200_link_6" in step.active
    viewer.update(q, step)
    hand = robot.end_effector_position(q)
    np.testing.assert_allclose(viewer.hand, hand, atol=1e-12)
    nodes, arrows = viewer._scene_nodes.nodes, viewer._tick_nodes.arrows
    block = nodes["block"][0]
    assert tuple(block.color) == module.ACTIVE
    assert tuple(nodes["table"][0].color) == module.ZONE  # not active
    user, sliding = arrows["v_user"], arrows["v_sliding"]
    assert user.visible and sliding.visible
    np.testing.assert_allclose(
        sliding.points[0],
        [hand, hand + module.ARROW_SECONDS * step.velocity],
        atol=1e-6,
    )
    normals = viewer._tick_nodes.normals["normals"][1].points
    record = next(
        p for p in step.proximities if p.other == "block" and p.link.endswith("link_6")
    )
    np.testing.assert_allclose(normals[0, 0], record.point, atol=1e-6)
    np.testing.assert_allclose(
        normals[0, 1] - normals[0, 0], module.NORMAL_LENGTH * record.normal, atol=1e-6
    )
    assert f"{1000 * step.min_clearance:.1f} mm" in viewer.status.content
    assert "obstacle block @ j2s6s200_link_6" in viewer.status.content
    viewer.update(q)  # no step: nothing highlighted, no arrows
    assert tuple(block.color) == module.OBSTACLE
    assert not user.visible and not sliding.visible
    assert viewer.status.content == ""


def test_capsules_toggle(viewer_factory):
    viewer = viewer_factory()
    root = viewer._robot_nodes.capsule_root
    assert not root.visible
    viewer.capsules_checkbox.value = True  # what a click in the page does
    assert root.visible
    viewer.show_capsules(False)
    assert not root.visible and not viewer.capsules_checkbox.value


def _moving_box(y, name="box", speed=0.15):
    return qpslide.Box(
        center=(0.01, y, 0.686),
        size=(0.1, 0.1, 0.1),
        velocity=(0.0, speed, 0.0),
        name=name,
    )


def _sheet(z, n=40, name="seen"):
    """A square of points at height ``z`` under jaco3's hand, as a cloud."""
    xs, ys = np.meshgrid(np.linspace(-0.15, 0.15, n), np.linspace(-0.15, 0.15, n))
    points = np.column_stack(
        [xs.ravel() + 0.01, ys.ravel() - 0.575, np.full(xs.size, z)]
    )
    return qpslide.PointCloud(points, 0.02, name=name)


def test_a_cloud_and_a_moving_box_are_drawn_with_its_velocity(viewer_factory):
    from qpslide.viewer import viewer as module

    box, cloud = _moving_box(-0.72), _sheet(0.55)
    viewer = viewer_factory(qpslide.Scene([box, cloud]))
    (drawn,) = viewer._scene_nodes.drawn["seen"].handles
    np.testing.assert_allclose(drawn.points, cloud.voxel_centers, atol=1e-6)
    assert drawn.point_size == pytest.approx(cloud.resolution)
    assert tuple(drawn.colors) == module.CLOUD
    arrow = viewer._scene_nodes.drawn["box"].arrow
    np.testing.assert_allclose(
        arrow.points[0],
        [box.center, box.center + module.ARROW_SECONDS * box.velocity],
        atol=1e-6,
    )
    assert viewer._scene_nodes.drawn["seen"].arrow is None  # a still snapshot
    points = viewer_factory(qpslide.Scene([cloud]), cloud="points")
    (drawn,) = points._scene_nodes.drawn["seen"].handles
    np.testing.assert_allclose(drawn.points, cloud.points, atol=1e-6)
    assert drawn.point_size < cloud.resolution
    with pytest.raises(qpslide.InvalidInputError, match="cloud"):
        viewer_factory(cloud="octree")


def test_a_new_scene_replaces_the_drawn_items_by_name(robot, viewer_factory):
    from qpslide.viewer import viewer as module

    viewer = viewer_factory(qpslide.Scene([_moving_box(-0.72), _sheet(0.55)]))
    box_node = viewer._scene_nodes.drawn["box"].handles[0]
    cloud_node = viewer._scene_nodes.drawn["seen"].handles[0]
    moved, nearer = _moving_box(-0.70), _sheet(0.60, n=30)
    scene = qpslide.Scene([moved, nearer])
    viewer.update(robot.home, scene=scene)
    assert viewer.scene is scene
    # the box moved rigidly: the same node, at its new place, its arrow redrawn
    assert viewer._scene_nodes.drawn["box"].handles[0] is box_node
    np.testing.assert_allclose(box_node.position, moved.center)
    np.testing.assert_allclose(
        viewer._scene_nodes.drawn["box"].arrow.points[0, 0], moved.center, atol=1e-6
    )
    # the new frame's cloud: a new node with its own voxels, the old one gone
    (new_node,) = viewer._scene_nodes.drawn["seen"].handles
    assert new_node is not cloud_node
    np.testing.assert_allclose(new_node.points, nearer.voxel_centers, atol=1e-6)
    assert viewer._scene_nodes.nodes["seen"] == [new_node]
    # a box of another size under the same name is drawn anew; a still one has
    # no arrow; a name the scene lacks is removed
    bigger = qpslide.Box(center=(0.01, -0.7, 0.686), size=(0.2, 0.1, 0.1), name="box")
    viewer.set_scene(qpslide.Scene([bigger]))
    assert viewer._scene_nodes.drawn["box"].handles[0] is not box_node
    assert viewer._scene_nodes.drawn["box"].arrow is None
    assert (
        set(viewer._scene_nodes.drawn) == {"box"}
        and "seen" not in viewer._scene_nodes.nodes
    )
    assert tuple(viewer._scene_nodes.drawn["box"].handles[0].color) == module.OBSTACLE
    with pytest.raises(qpslide.InvalidInputError, match="scene"):
        viewer.update(robot.home, scene=[bigger])


def test_an_active_cloud_is_highlighted_and_the_status_shown(robot, viewer_factory):
    """Down onto a sensed sheet: the cloud turns orange, then back."""
    from qpslide.viewer import viewer as module

    scene = qpslide.Scene([_sheet(0.55)])
    viewer = viewer_factory(scene)
    controller = qpslide.SlidingController(robot, scene)
    q = robot.home
    for _ in range(150):
        step = controller.step(q, [0.0, 0.0, -0.1], dt=0.01)
        q = robot.integrate(q, step.qdot, 0.01)
    assert any("seen" in label for label in step.active)
    viewer.update(q, step)
    node = viewer._scene_nodes.drawn["seen"].handles[0]
    assert tuple(node.colors) == module.ACTIVE
    # a new frame of the same sheet while it is active: drawn active again
    again = qpslide.Scene([_sheet(0.55)])
    viewer.update(
        q, controller.step(q, [0.0, 0.0, -0.1], 0.01, scene=again), scene=again
    )
    node = viewer._scene_nodes.drawn["seen"].handles[0]
    assert tuple(node.colors) == module.ACTIVE
    viewer.update(q)
    assert tuple(node.colors) == module.CLOUD


# --- driving the arm from the page's controls -----------------------------------


def _ticks(session, n):
    for _ in range(n):
        session.tick()


def test_gui_controls_drive_the_arm(robot, viewer_factory):
    from qpslide.viewer import LiveSession

    session = LiveSession(viewer_factory())
    start = robot.end_effector_position(session.q)
    session.direction.value = "+x"  # a click on the "+x" button
    _ticks(session, 30)
    moved = robot.end_effector_position(session.q) - start
    np.testing.assert_allclose(moved, [30 * 0.01 * 0.1, 0.0, 0.0], atol=1e-4)
    # the page shows the arm where the last tick was computed (one tick back)
    np.testing.assert_allclose(session.viewer.hand, start + moved * 29 / 30, atol=1e-5)
    session.speed.value = 0.2
    session.direction.value = "-z"
    before = robot.end_effector_position(session.q)
    _ticks(session, 30)
    moved = robot.end_effector_position(session.q) - before
    np.testing.assert_allclose(moved, [0.0, 0.0, -30 * 0.01 * 0.2], atol=5e-4)  # Euler
    session.stop_button.value = True  # a click on "stop"
    still = session.q.copy()
    _ticks(session, 5)
    np.testing.assert_array_equal(session.q, still)
    session.reset_button.value = True
    np.testing.assert_array_equal(session.q, robot.home)
    np.testing.assert_allclose(session.viewer.hand, start, atol=1e-12)


@pytest.mark.parametrize(
    ("activation", "low", "high"),
    # paper: stops once within d_i = 0.05 m (one 2.5 mm tick late at most);
    # damper: slows down to d_s = 0.01 m
    [("paper", 0.0475, 0.05), ("damper", 0.009, 0.012)],
)
def test_activation_control_selects_the_controller(
    robot, viewer_factory, activation, low, high
):
    """Down onto the table at 0.25 m/s: where the hand stops tells the mode."""
    from qpslide.viewer import LiveSession

    scene = qpslide.Scene(
        [qpslide.HalfSpaceZone(point=(0, 0, 0.05), normal=(0, 0, 1), name="table")]
    )
    session = LiveSession(
        viewer_factory(scene),
        activation="paper" if activation == "damper" else "damper",
        ignore=[("j2s6s200_link_base", "*"), ("j2s6s200_link_1", "table")],
    )
    session.activation.value = activation  # the page's dropdown
    session.speed.value = 0.25
    session.direction.value = "-z"
    _ticks(session, 400)
    clearance = session.last_step.min_clearance
    assert low <= clearance <= high
    assert "zone table" in " ".join(session.last_step.active)


def test_live_loop_runs_in_the_background(viewer_factory):
    from qpslide.viewer import LiveSession

    session = LiveSession(viewer_factory())
    session.direction.value = "+y"
    session.start()
    deadline = time.monotonic() + 30.0
    try:
        while session.ticks < 20 and time.monotonic() < deadline:
            time.sleep(0.05)
    finally:
        session.stop()
    assert session.ticks >= 20
    ticks = session.ticks
    time.sleep(0.1)
    assert session.ticks == ticks  # stopped


def test_the_live_moving_scene_gives_way_and_draws_what_each_tick_saw(robot):
    """``qpslide view --scene moving``: the box comes through the hand's point.

    With nothing commanded, the hand gives way to the tracked box (status
    "giving way", within the safety distance less the documented gap, on the
    capsules), and the page shows the box where the drawn tick saw it, with
    the camera's cloud of the crate.
    """
    _require_viser()
    from qpslide.viewer import LiveSession, Viewer
    from qpslide.viewer.app import SCENES

    view = SCENES["moving"](robot)
    with Viewer(robot, view.protected, port=0, visuals=False) as viewer:
        session = LiveSession(viewer, scene_at=view.live)
        controller = session.controllers["damper"]
        statuses, clearances = set(), []
        for _ in range(600):  # 6 s: the box comes from 0.4 m to the hand and back
            session.tick()
            statuses.add(session.last_step.status)
            clearances.append(session.last_step.min_clearance)
        drawn = viewer._scene_nodes.drawn
        assert {"box", "seen"} <= set(drawn)
        np.testing.assert_allclose(
            drawn["box"].handles[0].position, viewer.scene["box"].center, atol=1e-6
        )
        assert len(drawn["seen"].handles[0].points) == len(viewer.scene["seen"]) > 20
    assert "giving way" in statuses and "overrun" not in statuses
    floor = controller.activation.safety_distance - controller.bounds.max_tick_error
    assert min(clearances) >= floor
    assert min(clearances) < 0.03  # it came close
    moved = robot.end_effector_position(session.q) - robot.end_effector_position(
        robot.home
    )
    assert np.linalg.norm(moved) > 0.03  # and pushed the hand away (4.6 cm)


# --- replay --------------------------------------------------------------------


def test_configurations_from_path_recover_a_rollout(robot):
    from qpslide.viewer import configurations_from_path

    controller = qpslide.SlidingController(robot, _block_scene())
    qs, _ = controller.rollout(robot.home, [0.05, 0.03, -0.1], 0.01, 200)
    path = np.array([robot.end_effector_position(q) for q in qs])
    recovered = configurations_from_path(robot, path, qs[0])
    np.testing.assert_allclose(
        [robot.angles(q) for q in recovered], [robot.angles(q) for q in qs], atol=1e-5
    )


def test_configurations_from_path_refuses_a_jump(robot):
    from qpslide.viewer import PathNotReachedError, configurations_from_path

    path = np.array([robot.end_effector_position(robot.home), [5.0, 0.0, 0.0]])
    with pytest.raises(PathNotReachedError, match="point 1"):
        configurations_from_path(robot, path, robot.home)


def test_replay_shows_every_configuration(robot, viewer_factory):
    from qpslide.viewer import replay

    scene = _block_scene()
    viewer = viewer_factory(scene)
    controller = qpslide.SlidingController(robot, scene)
    qs, ticks = controller.rollout(robot.home, [0.05, 0.0, -0.1], 0.01, 50)
    shown = []
    original = viewer.update
    viewer.update = lambda q, step=None: (shown.append(q), original(q, step))
    assert replay(viewer, qs[:-1], ticks, dt=0.01, realtime=False) == 50
    np.testing.assert_array_equal(np.array(shown), qs[:-1])
    np.testing.assert_allclose(viewer.q, qs[-2])
    with pytest.raises(qpslide.InvalidInputError, match="steps"):
        replay(viewer, qs, ticks, realtime=False)
    stop = threading.Event()
    stop.set()
    assert replay(viewer, qs, stop=stop) == 0


# --- the command line ------------------------------------------------------------


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["view", "--robot", "kuka"], "invalid choice: 'kuka'"),
        (["view", "--robot", "jaco4"], "invalid choice: 'jaco4'"),
        (["view", "--scene", "kitchen"], "invalid choice: 'kitchen'"),
        (["view", "--port", "70000"], "65535"),
    ],
)
def test_view_refuses_what_does_not_exist(argv, message, capsys):
    from qpslide.cli import main

    with pytest.raises(SystemExit) as exit_:
        main(argv)
    assert exit_.value.code == 2
    assert message in capsys.readouterr().err


def test_view_offers_the_robots_and_scenes_that_exist():
    from qpslide import robots
    from qpslide.cli import VIEW_ROBOTS, VIEW_SCENES
    from qpslide.viewer.app import SCENES, available_robots

    assert set(VIEW_ROBOTS) == set(available_robots())
    assert all(callable(getattr(robots, name)) for name in VIEW_ROBOTS)
    assert VIEW_SCENES == tuple(SCENES)


ARMS = ("jaco6", "ur5", "panda")


@pytest.fixture(scope="module")
def arms():
    from qpslide import robots

    return {name: getattr(robots, name)() for name in ARMS}


@pytest.mark.parametrize("name", ARMS)
def test_view_drives_every_arm(name, capsys, monkeypatch):
    """``qpslide view --robot <arm>`` serves the page and the controller ticks."""
    _require_viser()
    from qpslide.cli import main
    from qpslide.viewer import app, live

    sessions = []
    start = live.LiveSession.start

    def recorded_start(self):
        sessions.append(self)
        start(self)

    def wait():  # instead of waiting for Ctrl-C: until the loop has ticked
        deadline = time.monotonic() + 60.0
        while sessions[0].ticks < 10 and time.monotonic() < deadline:
            time.sleep(0.05)

    monkeypatch.setattr(live.LiveSession, "start", recorded_start)
    monkeypatch.setattr(app, "_wait", wait)
    assert main(["view", "--robot", name, "--port", "0"]) == 0
    text = capsys.readouterr().out
    scene = "experiment" if name == "jaco6" else "wall"  # the JACO's own scene
    assert f"qpslide view: {name} in the {scene!r} scene at http://" in text
    session = sessions[0]
    assert session.ticks >= 10 and session.last_step is not None
    assert session.last_step.qdot.shape == (session.viewer.robot.nv,)
    assert session.message.content == ""  # no tick was refused


@pytest.mark.parametrize("name", ARMS)
def test_live_session_slides_every_arm_along_the_wall(arms, name):
    """Toward the wall and sideways from the page: the hand stops, then slides."""
    _require_viser()
    from qpslide.viewer import LiveSession, Viewer
    from qpslide.viewer.app import WALL_GAP, wall_in_front

    robot = arms[name]
    wall = wall_in_front(robot)
    out, side = wall.rotation[:, 0], wall.rotation[:, 1]
    with Viewer(robot, qpslide.Scene([wall]), port=0, visuals=False) as viewer:
        session = LiveSession(viewer)  # damper: stops at the safety distance
        start = robot.end_effector_position(session.q)
        session._axis = (out + side) / np.linalg.norm(out + side)  # a drag's way
        active, drawn = set(), None
        for _ in range(200):  # 2 s at 0.1 m/s: 0.14 m toward a wall 0.1 m away
            q = session.q
            session.tick()
            step = session.last_step
            active.update(step.active)
            if drawn is None and any("wall" in label for label in step.active):
                viewer.update(q, step)  # the first tick the wall shaped
                drawn = (
                    viewer._tick_nodes.normals["normals"][1],
                    viewer._tick_nodes.normals["rows"][1],
                )
        moved = robot.end_effector_position(session.q) - start
    assert drawn is not None, f"the wall never shaped a tick: {active}"
    # the wall's normal at the link is drawn; a row over q_dot has no hand normal
    normals, rows = drawn
    assert normals is not None and normals.visible
    assert rows is None or not rows.visible
    assert moved @ out < WALL_GAP, moved  # stopped before the wall
    # and slid along it (0.14 m asked; the UR5's wrist, at its speed limits
    # against the wall, gives 0.07)
    assert moved @ side > 0.05, moved
    assert session.last_step.min_clearance >= 0.01 - 5e-4


def test_the_jaco_scenes_are_refused_for_the_other_arms(capsys):
    from qpslide.cli import main

    assert main(["view", "--robot", "panda", "--scene", "demo", "--port", "0"]) == 1
    err = capsys.readouterr().err
    assert "laid out around the JACO" in err and "--scene wall" in err


def test_the_camera_faces_each_robot_from_its_side():
    from qpslide.viewer.viewer import camera_pose

    # the JACO (facing -y): where the browser test's region was measured
    position, look_at = camera_pose([0.0098, -0.5748, 0.6855])
    np.testing.assert_allclose(position, [1.35, 0.55, 1.15], atol=0.03)
    np.testing.assert_allclose(look_at, [0.0, -0.35, 0.3], atol=0.01)
    # an arm facing +x: the same view turned a quarter about z
    position, look_at = camera_pose([0.31, 0.0, 0.49])
    np.testing.assert_allclose(position, [-0.55, 1.35, 1.15], atol=1e-12)
    np.testing.assert_allclose(look_at, [0.35, 0.0, 0.3], atol=1e-12)


# --- in a real browser --------------------------------------------------------------

CHROMIUM_FLAGS = (
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--window-size=1200,800",
    "--virtual-time-budget=15000",
)
#: Where the arm is drawn at home by the viewer's initial camera, in pixels of
#: the 1200 x 800 screenshot (x0, x1, y0, y1): clear of the page's panel (top
#: right) and of the software-rendering notice (top left).
ROBOT_REGION = (300, 850, 180, 780)
#: Seconds one Chromium run may take, and how many runs a screenshot may need.
SCREENSHOT_TIMEOUT = 90
SCREENSHOT_ATTEMPTS = 3
#: Robot-coloured pixels in ROBOT_REGION that say the arm was drawn (about
#: 7,000 when it is; the page without the robot has almost none).
DRAWN = 3000


@pytest.fixture(scope="module")
def chromium():
    path = shutil.which("chromium")
    if path is None:
        message = "Debian's chromium is not installed (apt-get install chromium)"
        if os.environ.get("CI"):
            pytest.fail(f"{message}: CI must run the browser test", pytrace=False)
        pytest.skip(message)
    return path


def _screenshot(chromium, url, tmp_path, name, ready=None):
    """A screenshot of ``url`` in headless Chromium, RGB floats (800, 1200, 3).

    Measured here (Chromium 156, software WebGL, a loaded 2-core machine): a
    screenshot takes 12-35 s, about one start in five never writes it (it
    renders, then stalls), and on a loaded CI machine the page may be captured
    before the server's meshes reached it (CI saw 411 robot pixels once, 3000+
    on every rerun). So each attempt gets ``SCREENSHOT_TIMEOUT`` and a fresh
    profile, ``SCREENSHOT_ATTEMPTS`` times, until ``ready(image)`` holds; the
    last image is returned if it never does, for the caller's assertion to
    say what it saw.
    """
    import matplotlib.image

    image = None
    for attempt in range(SCREENSHOT_ATTEMPTS):
        out = tmp_path / f"{name}-{attempt}.png"
        profile = tmp_path / f"profile-{name}-{attempt}"
        command = [chromium, *CHROMIUM_FLAGS, f"--user-data-dir={profile}"]
        try:
            subprocess.run(
                [*command, f"--screenshot={out}", url],
                capture_output=True,
                timeout=SCREENSHOT_TIMEOUT,
                check=False,
            )
        except subprocess.TimeoutExpired:
            continue
        if out.is_file():
            image = matplotlib.image.imread(out)[:, :, :3]
            if ready is None or ready(image):
                return image
    if image is None:
        pytest.fail(
            f"chromium took no screenshot of {url} in {SCREENSHOT_ATTEMPTS} tries"
        )
    return image


def _robot_pixels(image):
    """Grey (unsaturated, not white) pixels of ROBOT_REGION: the JACO's meshes."""
    x0, x1, y0, y1 = ROBOT_REGION
    region = image[y0:y1, x0:x1]
    grey = (region.max(axis=2) - region.min(axis=2) < 0.08) & (
        region.mean(axis=2) < 0.8
    )
    return int(grey.sum())


def _start_view(tmp_path):
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(
        filter(None, [str(ROOT), env.get("PYTHONPATH")])
    )
    log = open(tmp_path / "view.log", "w+")  # closed by the caller
    process = subprocess.Popen(
        [sys.executable, "-m", "qpslide.cli", "view", "--scene", "none", "--port", "0"],
        stdout=log,
        stderr=subprocess.STDOUT,
        env=env,
        cwd=tmp_path,
    )
    deadline = time.monotonic() + 120.0
    while time.monotonic() < deadline and process.poll() is None:
        text = (tmp_path / "view.log").read_text()
        for line in text.splitlines():
            if line.startswith("qpslide view:") and "http://" in line:
                url = line.split(" at ", 1)[1].split()[0]
                return process, log, url
        time.sleep(0.2)
    process.kill()
    pytest.fail(
        "qpslide view did not report its address:\n"
        + (tmp_path / "view.log").read_text()
    )


def test_qpslide_view_draws_the_robot_in_chromium(chromium, robot, tmp_path):
    """``qpslide view`` in a real browser: the arm is drawn, not a blank page."""
    _require_viser()
    from qpslide.viewer import Viewer

    process, log, url = _start_view(tmp_path)
    try:
        with_robot = _screenshot(
            chromium, url, tmp_path, "view", lambda im: _robot_pixels(im) > DRAWN
        )
    finally:
        process.terminate()
        code = process.wait(timeout=30)
        log.close()
    assert code == 0, (tmp_path / "view.log").read_text()
    # the same page and camera without the robot
    with Viewer(robot, qpslide.Scene(), port=0, visuals=False) as empty:
        without_robot = _screenshot(chromium, empty.url, tmp_path, "empty")
    drawn, background = _robot_pixels(with_robot), _robot_pixels(without_robot)
    assert drawn > DRAWN, f"only {drawn} robot-coloured pixels: is the page blank?"
    assert background < 0.05 * drawn, (drawn, background)
