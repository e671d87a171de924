"""Point clouds as obstacles: voxels, exact distances, records, scene and tick.

The obstacle is the union of the occupied voxels' boxes. Its distances are held
to two independent truths: coal's own ``OcTree`` of the same voxels, and coal's
capsule-box distance to every voxel box one by one.
"""

from __future__ import annotations

import copy
import math

import coal
import numpy as np
import pytest

import qpslide
from qpslide import InvalidInputError, PointCloud, Scene
from qpslide.capsule import Capsule
from qpslide.cloud_proximity import MAX_RECORDS, CloudTracker, cloud_hits
from qpslide.geometry import frame_from_z
from qpslide.proximity import ProximityState, proximities, segment_proximities
from qpslide.robots import jaco3

H = 0.02


def _coal_capsule(p0, p1, r):  # type: ignore[no-untyped-def]
    u = np.asarray(p1, float) - np.asarray(p0, float)
    length = float(np.linalg.norm(u))
    placement = coal.Transform3s(frame_from_z(u / length), np.asarray(p0) + u / 2)
    return coal.Capsule(r, length), placement


def _random_cloud(seed: int = 0, n: int = 3000) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return rng.uniform([0.0, 0.0, 0.0], [0.4, 0.4, 0.1], (n, 3))


def _random_capsule(rng):  # type: ignore[no-untyped-def]
    p0 = rng.uniform([-0.1, -0.1, 0.12], [0.5, 0.5, 0.3])
    return p0, p0 + 0.15 * rng.standard_normal(3), float(rng.uniform(0.01, 0.05))


@pytest.mark.parametrize("count", [500, 20_000], ids=["sorted", "counted"])
def test_voxels_are_the_floor_cells_holding_enough_points(count):  # type: ignore[no-untyped-def]
    """Both ways of counting (few points in a big grid: np.unique; many: bincount)."""
    points = _random_cloud(1, count)
    points = np.vstack([points, [[1.0, 1.0, 1.0]]])  # one lone point
    keys = np.floor(points / H).astype(int)
    cells, counts = np.unique(keys, axis=0, return_counts=True)
    one = PointCloud(points, H)
    np.testing.assert_array_equal(one.voxel_keys, cells)
    np.testing.assert_array_equal(one.voxel_counts, counts)
    two = PointCloud(points, H, min_points=2)
    np.testing.assert_array_equal(two.voxel_keys, cells[counts >= 2])
    assert not (two.voxel_keys == [50, 50, 50]).all(axis=1).any()
    np.testing.assert_allclose(one.voxel_centers, (cells + 0.5) * H)
    assert len(one) == len(cells) and one.upper[0] == pytest.approx(1.02)


def test_separated_distances_are_coals_octree_and_its_points_come_swapped():
    """Our exact distance equals coal's capsule-OcTree distance (same voxels).

    And the trap the module documents: for that call coal returns
    ``getNearestPoint1()`` on the OCTREE (the second object), not on the capsule.
    """
    cloud = PointCloud(_random_cloud(), H)
    rng = np.random.default_rng(2)
    request = coal.DistanceRequest()
    checked = 0
    for _ in range(120):
        p0, p1, r = _random_capsule(rng)
        hits = cloud_hits([(*p0, *(p1 - p0), r)], ["c"], [cloud], 1.0)
        shape, placement = _coal_capsule(p0, p1, r)
        result = coal.DistanceResult()
        d = coal.distance(
            shape, placement, cloud.geometry, coal.Transform3s(), request, result
        )
        if d <= 1e-3:
            continue
        checked += 1
        ours = min(hit[2] for hit in hits)
        assert ours == pytest.approx(d, abs=1e-9)
        axis_gap = _segment_point_distance(p0, p1, result.getNearestPoint1())
        assert axis_gap == pytest.approx(d + r, abs=1e-6)  # point 1 on the cloud
        axis_gap = _segment_point_distance(p0, p1, result.getNearestPoint2())
        assert axis_gap == pytest.approx(r, abs=1e-6)  # point 2 on the capsule
    assert checked > 60


def _segment_point_distance(p0, p1, x) -> float:  # type: ignore[no-untyped-def]
    u = p1 - p0
    t = np.clip((x - p0) @ u / (u @ u), 0.0, 1.0)
    return float(np.linalg.norm(p0 + t * u - x))


def test_the_nearest_record_is_the_nearest_voxel_box_with_consistent_witnesses():
    """Against coal's capsule-box distance to every voxel box, one by one."""
    cloud = PointCloud(_random_cloud(3, 400), H)
    lows = cloud.voxel_keys * H
    rng = np.random.default_rng(4)
    request = coal.DistanceRequest()
    request.enable_signed_distance = True
    for _ in range(25):
        p0, p1, r = _random_capsule(rng)
        shape, placement = _coal_capsule(p0, p1, r)
        truth = math.inf
        for low in lows:
            box = coal.Transform3s(np.eye(3), low + H / 2)
            result = coal.DistanceResult()
            d = coal.distance(shape, placement, coal.Box(H, H, H), box, request, result)
            truth = min(truth, d)
        hits = cloud_hits([(*p0, *(p1 - p0), r)], ["c"], [cloud], 0.5)
        if truth >= 0.5:
            assert not hits
            continue
        distance, coordinates = min((h[2], h[3]) for h in hits)
        if truth > 0:
            assert distance == pytest.approx(truth, abs=1e-9)
            point, other, normal = np.reshape(coordinates, (3, 3))
            np.testing.assert_allclose(point - other, distance * normal, atol=1e-9)
            assert np.linalg.norm(normal) == pytest.approx(1.0)
            assert _segment_point_distance(p0, p1, point) == pytest.approx(r)
        else:  # penetrating: reported as such (the depth: see the module)
            assert distance < 0.0


def test_a_flat_layer_gives_one_row_and_a_corner_two():
    xs, ys = np.meshgrid(np.linspace(0.001, 0.399, 80), np.linspace(0.001, 0.399, 80))
    floor = np.column_stack([xs.ravel(), ys.ravel(), np.full(xs.size, 0.001)])
    capsule = (0.1, 0.2, 0.045, 0.2, 0.0, 0.0, 0.02)  # parallel, 4.4 cm above
    hits = cloud_hits([capsule], ["c"], [PointCloud(floor, H)], 0.05)
    assert len(hits) == 1
    np.testing.assert_allclose(hits[0][3][6:], (0.0, 0.0, 1.0), atol=1e-12)
    assert hits[0][2] == pytest.approx(0.045 - 0.02 - 0.02)
    wall = np.column_stack([np.full(xs.size, 0.381), xs.ravel(), ys.ravel()])
    corner = PointCloud(np.vstack([floor, wall]), H)
    near_wall = (0.33, 0.2, 0.045, 0.0, 0.1, 0.0, 0.02)
    hits = cloud_hits([near_wall], ["c"], [corner], 0.05)
    normals = sorted(tuple(np.round(h[3][6:], 9)) for h in hits)
    assert normals == [(-1.0, 0.0, 0.0), (0.0, 0.0, 1.0)]
    assert len(hits) <= MAX_RECORDS


def test_an_axis_inside_a_layer_leaves_through_its_open_face():
    """Out through the top (5 mm), not the side whose neighbour is occupied (1 mm)."""
    xs, ys = np.meshgrid(np.linspace(0.001, 0.399, 80), np.linspace(0.001, 0.399, 80))
    floor = PointCloud(np.column_stack([xs.ravel(), ys.ravel(), 0.01 + 0 * xs.ravel()]))
    inside = (0.101, 0.2, 0.015, 0.0, 0.05, 0.0, 0.02)
    hits = cloud_hits([inside], ["c"], [floor], 0.05)
    assert hits[0][2] == pytest.approx(-(0.02 + 0.005))
    np.testing.assert_allclose(hits[0][3][6:], (0.0, 0.0, 1.0))
    np.testing.assert_allclose(hits[0][3][5], 0.02)  # on the layer's top


def test_records_with_a_state_along_a_path_equal_fresh_ones():
    """The tracker's culling drops nothing that a fresh search would report."""
    cloud = PointCloud(_random_cloud(5), H, name="pile")
    scene = Scene([cloud, qpslide.Sphere(center=(1.0, 1.0, 1.0), radius=0.1)])
    state = ProximityState(scene)
    names, seen = ("a", "b"), 0
    for k in range(120):
        s = k / 119.0
        segments = np.array(
            [
                [[-0.2 + 0.8 * s, 0.2, 0.2], [-0.1 + 0.8 * s, 0.25, 0.15]],
                [[0.2, -0.2 + 0.8 * s, 0.16 - 0.05 * s], [0.2, 0.8 * s, 0.2]],
            ]
        )
        radii = np.array([0.03, 0.02])
        tracked = segment_proximities(names, segments, radii, scene, 0.05, state=state)
        fresh = segment_proximities(names, segments, radii, scene, 0.05)
        assert [(p.link, p.other, p.distance) for p in tracked] == [
            (p.link, p.other, p.distance) for p in fresh
        ]
        seen += sum(p.other == "pile" for p in fresh)
    assert seen > 100


def test_a_tracker_never_reads_another_clouds_candidates():
    """A tracker carried to a new cloud at the same index searches afresh."""
    low, high = PointCloud(_random_cloud(9), H), PointCloud(_random_cloud(9) + 0.05)
    capsule = (0.2, 0.2, 0.16, 0.1, 0.0, 0.0, 0.03)
    tracker = CloudTracker()
    first = cloud_hits([capsule], ["c"], [low], 0.05, tracker)
    moved = cloud_hits([capsule], ["c"], [high], 0.05, tracker)
    assert moved == cloud_hits([capsule], ["c"], [high], 0.05)
    assert min(h[2] for h in moved) < min(h[2] for h in first) - 0.03


def test_the_capsule_api_reports_cloud_records_as_obstacles():
    cloud = PointCloud(_random_cloud(6), H)
    scene = Scene([cloud])
    capsule = Capsule(
        "link", np.array([0.2, 0.2, 0.14]), np.array([0.3, 0.2, 0.14]), 0.02
    )
    records = proximities([capsule], scene, 0.05)
    assert records and all(
        p.kind == "obstacle" and p.other == "cloud0" for p in records
    )
    assert min(p.distance for p in records) == pytest.approx(
        0.14 - 0.1 - 0.02, abs=2e-3
    )


def test_scene_names_clouds_without_recomputing_and_refuses_twins():
    cloud = PointCloud(_random_cloud(7, 100), H)
    scene = Scene([cloud, PointCloud(_random_cloud(8, 100), H, name="cloud0")])
    named = scene.clouds[0]
    assert named.name == "cloud1" and named.voxel_keys is cloud.voxel_keys
    assert scene["cloud0"] is scene.clouds[1] and scene.obstacles == ()
    with pytest.raises(InvalidInputError, match="used twice"):
        Scene(
            [
                PointCloud(_random_cloud(), H, name="x"),
                qpslide.Sphere((0, 0, 0), 1, name="x"),
            ]
        )
    with pytest.raises(AttributeError):
        cloud.resolution = 0.1  # type: ignore[misc]
    assert not cloud.points.flags.writeable
    copied = copy.deepcopy(scene).clouds[0]  # (a scene with a cloud copies)
    assert copied.name == "cloud1" and copied is not named
    np.testing.assert_array_equal(copied.voxel_keys, named.voxel_keys)


def test_a_cloud_is_still_by_default():
    cloud = PointCloud(_random_cloud(10, 50), H)
    assert not cloud.moving and cloud.motion is None and cloud.max_point_speed == 0
    assert not cloud.velocity.any() and not cloud.angular_velocity.any()
    assert not cloud.point_velocity((1.0, 2.0, 3.0)).any()
    np.testing.assert_array_equal(cloud.motion_center, cloud.bounding_center)


def test_a_cloud_moves_like_the_other_obstacles():
    """Motion ``(v, w, c)`` about the voxels' box center, kept by every copy."""
    v, w = np.array([0.1, -0.2, 0.05]), np.array([0.0, 0.3, -0.4])
    cloud = PointCloud(
        _random_cloud(11, 200), H, name="seen", velocity=v, angular_velocity=w
    )
    c = 0.5 * (cloud.lower + cloud.upper)
    assert cloud.moving and not cloud.velocity.flags.writeable
    np.testing.assert_array_equal(cloud.motion_center, c)
    np.testing.assert_allclose(cloud.motion, (*v, *w, *c))
    p = np.array([0.3, 0.1, 0.0])
    np.testing.assert_allclose(cloud.point_velocity(p), v + np.cross(w, p - c))
    assert cloud.max_point_speed == pytest.approx(
        np.linalg.norm(v) + np.linalg.norm(w) * cloud.bounding_radius
    )
    named = Scene([PointCloud(cloud.points, H, velocity=v)]).clouds[0]
    assert named.name == "cloud0" and named.motion == pytest.approx((*v, 0, 0, 0, *c))
    for copied in (cloud.renamed("x"), copy.deepcopy(cloud)):
        assert copied.motion == cloud.motion
    turned = cloud.moving_at(-v)
    assert turned.voxel_keys is cloud.voxel_keys and turned.name == "seen"
    np.testing.assert_array_equal(turned.velocity, -v)
    assert not cloud.moving_at((0, 0, 0)).moving
    assert "velocity=" in repr(cloud) and "velocity=" not in repr(
        turned.moving_at(0 * v)
    )
    for bad in ({"velocity": (0, 1)}, {"angular_velocity": (0, math.inf, 0)}):
        with pytest.raises(InvalidInputError) as error:
            PointCloud(cloud.points, H, **bad)  # type: ignore[arg-type]
        assert error.value.argument == next(iter(bad))


def _box_surface(center, size, step=0.005):  # type: ignore[no-untyped-def]
    """Points on the six faces of an axis-aligned box, every ``step`` [m]."""
    half, faces = np.asarray(size) / 2, []
    for k in range(3):
        i, j = (k + 1) % 3, (k + 2) % 3
        a = np.arange(-half[i], half[i] + 1e-9, step)
        b = np.arange(-half[j], half[j] + 1e-9, step)
        aa, bb = np.meshgrid(a, b)
        for sign in (-1.0, 1.0):
            face = np.zeros((aa.size, 3))
            face[:, i], face[:, j], face[:, k] = aa.ravel(), bb.ravel(), sign * half[k]
            faces.append(face)
    return np.vstack(faces) + np.asarray(center)


def test_a_moving_cloud_is_given_way_to_and_overruns_as_a_box():
    """The box of tests/test_moving.py as a cloud of its surface: the same statuses."""
    robot = jaco3()
    center, size = (0.01, -0.66, 0.686), (0.1, 0.1, 0.1)
    points = _box_surface(center, size)
    for speed, status in ((0.15, "giving way"), (2.0, "overrun")):
        cloud = PointCloud(points, H, name="seen", velocity=(0, speed, 0))
        ctrl = qpslide.SlidingController(robot, Scene([cloud]))
        step = ctrl.step(robot.home, [0.0, 0.0, 0.0], 0.01)
        assert step.status == status and "seen" in step.reason
        moving = [p for p in ctrl.tick_input(robot.home, 0.01).proximities]
        assert moving and all(p.motion == cloud.motion for p in moving)
        if speed < 1.0:
            assert step.velocity[1] > 0.1  # away, along the cloud's motion
    still = qpslide.SlidingController(robot, Scene([PointCloud(points, H)]))
    assert not still.step(robot.home, [0.0, 0.0, 0.0], 0.01).qdot.any()


def test_a_moving_cloud_over_many_ticks_and_scenes_gives_the_fresh_records():
    """The culling stays exact for a moving cloud kept over ticks, then moved on.

    Each cloud is a snapshot (its voxels do not move while it is the scene's);
    every 3 ticks a new one, translated by its velocity, replaces it (a camera's
    next frame): the tracked records are the fresh ones, with the motion.
    """
    base, v = _random_cloud(12, 3000), np.array([0.0, 0.3, 0.1])
    names, radii, seen, scene = ("a", "b"), np.array([0.03, 0.02]), 0, None
    state = None
    for k in range(150):
        if k % 3 == 0:
            cloud = PointCloud(base + v * 0.01 * k, H, name="pile", velocity=v)
            scene = Scene([cloud, qpslide.Sphere(center=(1.0, 1.0, 1.0), radius=0.1)])
            state = state or ProximityState(scene)
        s = k / 149.0
        segments = np.array(
            [
                [[-0.2 + 0.8 * s, 0.2, 0.22], [-0.1 + 0.8 * s, 0.25, 0.17]],
                [[0.2, -0.2 + 0.8 * s, 0.18], [0.2, 0.8 * s, 0.22 + 0.1 * s]],
            ]
        )
        tracked = segment_proximities(names, segments, radii, scene, 0.05, state=state)
        fresh = segment_proximities(names, segments, radii, scene, 0.05)
        assert [(p.link, p.other, p.distance, p.motion) for p in tracked] == [
            (p.link, p.other, p.distance, p.motion) for p in fresh
        ]
        seen += sum(p.other == "pile" and p.motion is not None for p in fresh)
    assert seen > 50


def test_an_empty_cloud_is_an_obstacle_nowhere():
    empty = PointCloud(np.zeros((0, 3)))
    assert len(empty) == 0
    assert cloud_hits([(0, 0, 0, 0.1, 0, 0, 0.05)], ["c"], [empty], 1.0) == []


@pytest.mark.parametrize(
    ("kwargs", "argument"),
    [
        ({"points": [[0.0, 0.0]]}, "points"),
        ({"points": [[0.0, 0.0, math.nan]]}, "points"),
        ({"points": "cloud"}, "points"),
        ({"points": [[0.0, 0.0, 0.0]], "resolution": 0.0}, "resolution"),
        ({"points": [[0.0, 0.0, 0.0]], "resolution": True}, "resolution"),
        ({"points": [[0.0, 0.0, 0.0]], "min_points": 0}, "min_points"),
        ({"points": [[0.0, 0.0, 0.0]], "min_points": 1.5}, "min_points"),
        ({"points": [[0.0, 0.0, 0.0]], "name": ""}, "name"),
        ({"points": [[0.0, 0.0, 0.0], [1e5, 0.0, 0.0]]}, "points"),
    ],
)
def test_bad_clouds_name_their_argument(kwargs, argument):  # type: ignore[no-untyped-def]
    with pytest.raises(InvalidInputError) as error:
        PointCloud(**kwargs)
    assert error.value.argument == argument


def test_a_tick_gives_cloud_rows_like_an_obstacles():
    """jaco3 with a cloud under its hand: rows labelled after the cloud."""
    robot = jaco3()
    hand = robot.kinematics(robot.home).ee_position
    xs, ys = np.meshgrid(np.linspace(-0.2, 0.2, 60), np.linspace(-0.2, 0.2, 60))
    top = hand[2] - 0.08
    sheet = np.column_stack(
        [xs.ravel() + hand[0], ys.ravel() + hand[1], np.full(xs.size, top)]
    )
    controller = qpslide.SlidingController(
        robot, Scene([PointCloud(sheet, H, name="table")]), safety_distance=0.01
    )
    step = controller.step(robot.home, [0.0, 0.0, -0.1], 0.01)
    labels = [label for label in step.active if "table" in label]
    assert labels and all(label.startswith("obstacle table @ ") for label in labels)
    assert step.velocity[2] > -0.1 + 1e-3  # the sheet slowed the descent


def test_a_new_frames_cloud_is_seen_while_the_arm_stands_still():
    """A cloud handed over with ``step(scene=)``: its own voxels, not the last's.

    The arm is still, so no capsule leaves its culling band; a sheet under the
    hand comes 3 cm nearer in the next frame (same name, same index), and the
    tick must measure that frame, as a fresh controller does.
    """
    robot = jaco3()
    hand = robot.kinematics(robot.home).ee_position
    xs, ys = np.meshgrid(np.linspace(-0.2, 0.2, 60), np.linspace(-0.2, 0.2, 60))

    def sheet(below):  # type: ignore[no-untyped-def]
        points = np.column_stack(
            [xs.ravel() + hand[0], ys.ravel() + hand[1], np.full(xs.size, 0.0)]
        )
        points[:, 2] = hand[2] - below
        return Scene([PointCloud(points, H, name="seen")])

    controller = qpslide.SlidingController(robot, sheet(0.09))
    first = controller.step(robot.home, np.zeros(3), 0.01)
    nearer = sheet(0.06)
    step = controller.step(robot.home, np.zeros(3), 0.01, scene=nearer)
    fresh = qpslide.SlidingController(robot, nearer).step(robot.home, np.zeros(3), 0.01)
    assert step.min_clearance == pytest.approx(fresh.min_clearance, abs=1e-12)
    assert step.min_clearance < first.min_clearance - 0.02


def test_each_point_knows_its_voxel():
    points = np.vstack([_random_cloud(13, 500), [[2.0, 2.0, 2.0]]])  # a lone point
    cloud = PointCloud(points, H, min_points=2)
    at = cloud.point_voxels()
    assert at[-1] == -1  # its voxel holds one point: not occupied
    inside = at >= 0
    np.testing.assert_array_equal(
        cloud.voxel_keys[at[inside]], np.floor(points[inside] / H).astype(int)
    )
    counts = np.bincount(at[inside], minlength=len(cloud))
    np.testing.assert_array_equal(counts, cloud.voxel_counts)
