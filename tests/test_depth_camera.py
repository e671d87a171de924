"""The simulated depth camera and the clouds built from its frames.

* every sensed point lies on the primitive it shows, and depth is along the
  optical axis;
* the robot's own links are cut out, single noisy pixels make no obstacle,
  ``max_range`` holds, and the noise follows the model it names;
* the same scene as primitives and as the camera's cloud gives clearances equal
  within the voxel size, to the capsules and to the URDF's meshes, and the hand
  slides along the sensed wall as along the box.
"""

from __future__ import annotations

import math

import coal
import numpy as np
import pytest
from scipy.spatial import ConvexHull
from test_any_arm import _collision_model, _mesh_clearance, _wall

import qpslide
from qpslide import InvalidInputError, PointCloud, Scene
from qpslide.geometry import Box, ConvexPolyhedron, Cylinder, Sphere
from qpslide.proximity import proximities
from qpslide.robots import jaco3, jaco6
from qpslide.sensing import DepthCamera
from qpslide.sensing.depth_camera import kinect_sigma

H = 0.02
GAP = H * math.sqrt(3.0)  # the documented voxel gap (qpslide.point_cloud)
SAFETY = 0.01
TICK_ERROR = 5e-4  # the controller's default max_tick_error [m]

SHAPES = (
    Box(center=(1.0, 0.0, 0.3), size=(0.2, 0.4, 0.6), rotation=None),
    Sphere(center=(1.0, 0.5, 0.3), radius=0.12),
    Cylinder(center=(1.0, -0.5, 0.3), radius=0.1, height=0.4, axis=(0, 1, 1)),
    ConvexPolyhedron(
        vertices=[[0.9, 0.9, 0], [1.1, 0.9, 0], [0.9, 1.1, 0], [1, 1, 0.3]]
    ),
)


def _surface_distance(point, shape) -> float:  # type: ignore[no-untyped-def]
    """Signed distance to the shape in closed form (0 on its surface).

    Not coal's: for a tiny sphere on a cylinder's cap coal 3.0.3 returns the
    distance to the curved side (measured: -0.032 m for a point on the cap).
    """
    local = shape.placement.getRotation().T @ (point - shape.placement.getTranslation())
    if isinstance(shape, Sphere):
        return float(np.linalg.norm(local)) - shape.radius
    if isinstance(shape, Box):
        excess = np.abs(local) - 0.5 * np.asarray(shape.size)
    elif isinstance(shape, Cylinder):
        excess = np.array(
            [
                math.hypot(local[0], local[1]) - shape.radius,
                abs(local[2]) - 0.5 * shape.height,
            ]
        )
    else:  # a hull: the largest face-plane distance (0 on the surface)
        equations = ConvexHull(shape.vertices).equations
        return float((equations[:, :3] @ point + equations[:, 3]).max())
    return float(np.linalg.norm(np.maximum(excess, 0.0)) + min(excess.max(), 0.0))


@pytest.mark.parametrize("shape", SHAPES, ids=lambda s: type(s).__name__)
def test_every_sensed_point_lies_on_the_shape(shape):  # type: ignore[no-untyped-def]
    camera = DepthCamera(position=(0.0, 0.0, 0.6), look_at=shape.bounding_center)
    depth = camera.capture(Scene([shape]))
    assert np.isfinite(depth).sum() > 2000
    cloud = PointCloud.from_depth(depth, camera, min_points=1)
    rng = np.random.default_rng(0)
    for point in cloud.points[rng.choice(len(cloud.points), 200)]:
        assert abs(_surface_distance(point, shape)) < 1e-7
    # the pixel at the image center looks along the optical axis at the shape
    center = depth[239:241, 319:321]
    assert np.isfinite(center).all()


def test_depth_is_along_the_optical_axis_not_the_ray():
    wall = Box(center=(2.05, 0.0, 0.0), size=(0.1, 10.0, 10.0))
    camera = DepthCamera(position=(0.0, 0.0, 0.0), look_at=(1.0, 0.0, 0.0), fov=60.0)
    depth = camera.capture(Scene([wall]))
    np.testing.assert_allclose(depth, 2.0, atol=1e-12)  # a wall facing the camera
    assert camera.focal == pytest.approx(240.0 / math.tan(math.radians(30.0)))
    # the vertical field of view: the top row's pixel centers, half a pixel
    # inside the image's edge at 30 degrees
    top = camera.directions[0, 320]
    assert math.degrees(math.atan2(abs(top[2]), top[0])) == pytest.approx(
        math.degrees(math.atan(239.5 / camera.focal)), abs=1e-9
    )
    assert camera.directions[0, 320, 2] > 0  # image up is world +z


def test_the_robot_is_drawn_and_from_depth_cuts_it_out():
    robot = jaco3()
    camera = DepthCamera(position=(0.9, -0.9, 0.8), look_at=(0.0, -0.3, 0.4))
    depth = camera.capture(Scene(), robot, robot.home)
    assert np.isfinite(depth).sum() > 5000  # the arm fills part of the image
    seen = PointCloud.from_depth(depth, camera, min_points=1)
    cut = PointCloud.from_depth(depth, camera, robot, robot.home, min_points=1)
    assert len(seen) > 100 and len(cut) == 0
    # the drawn capsules: every point on the surface of the union of capsules
    capsules = robot.kinematics(robot.home).capsules_world
    for point in seen.points[:: len(seen.points) // 150]:
        signed = min(_axis_distance(c, point) - c.radius for c in capsules)
        assert abs(signed) < 1e-7
    # a box beside the arm stays
    box = Box(center=(0.3, -0.6, 0.2), size=(0.2, 0.2, 0.2), name="box")
    depth = camera.capture(Scene([box]), robot, robot.home)
    kept = PointCloud.from_depth(depth, camera, robot, robot.home, min_points=1)
    assert len(kept) > 50
    for point in kept.points[::50]:
        assert abs(_surface_distance(point, box)) < 1e-7


def _axis_distance(capsule, point) -> float:  # type: ignore[no-untyped-def]
    u = capsule.p1 - capsule.p0
    t = np.clip((point - capsule.p0) @ u / (u @ u), 0.0, 1.0)
    return float(np.linalg.norm(capsule.p0 + t * u - point))


def test_single_noisy_pixels_make_no_obstacle():
    wall = Box(center=(2.05, 0.0, 0.0), size=(0.1, 4.0, 4.0))
    camera = DepthCamera(position=(0.0, 0.0, 0.0), look_at=(1.0, 0.0, 0.0))
    depth = camera.capture(Scene([wall]))
    rng = np.random.default_rng(1)
    rows, cols = rng.integers(0, 480, 40), rng.integers(0, 640, 40)
    depth[rows, cols] = rng.uniform(0.5, 1.5, 40)  # flying pixels in free space
    lone = PointCloud.from_depth(depth, camera, min_points=1)
    cloud = PointCloud.from_depth(depth, camera)  # min_points=2
    in_front = lambda c: (c.voxel_centers[:, 0] < 1.9).sum()  # noqa: E731
    assert in_front(lone) >= 35 and in_front(cloud) == 0
    assert len(cloud) > 1000  # the wall stays


def test_max_range_holds():
    near, far = (
        Sphere(center=(1.0, 0.2, 0.0), radius=0.1),
        Box(center=(2.5, 0.0, 0.0), size=(0.1, 3.0, 3.0)),
    )
    camera = DepthCamera(position=(0.0, 0.0, 0.0), look_at=(1.0, 0.0, 0.0))
    depth = camera.capture(Scene([near, far]))
    cloud = PointCloud.from_depth(depth, camera, max_range=1.5)
    depths = (cloud.points - camera.position) @ camera.rotation[:, 2]
    assert depths.max() <= 1.5 and len(cloud) > 20
    assert len(PointCloud.from_depth(depth, camera, max_range=3.0)) > 10 * len(cloud)


def test_the_noise_is_the_kinect_model_and_dropout_its_rate():
    wall = Box(center=(1.55, 0.0, 0.0), size=(0.1, 4.0, 4.0))
    exact = DepthCamera(position=(0.0, 0.0, 0.0), look_at=(1.0, 0.0, 0.0))
    noisy = DepthCamera(
        position=(0.0, 0.0, 0.0),
        look_at=(1.0, 0.0, 0.0),
        noise=1.0,
        dropout=0.05,
        seed=3,
    )
    truth = exact.capture(Scene([wall]))
    frame = noisy.capture(Scene([wall]))
    assert np.isnan(frame).mean() == pytest.approx(0.05, abs=0.005)
    error = (frame - truth)[np.isfinite(frame)]
    assert error.std() == pytest.approx(float(kinect_sigma(1.5)), rel=0.02)
    assert abs(error.mean()) < 1e-4
    again = DepthCamera(
        position=(0, 0, 0), look_at=(1, 0, 0), noise=1.0, dropout=0.05, seed=3
    )
    np.testing.assert_array_equal(again.capture(Scene([wall])), frame)


@pytest.mark.parametrize(
    ("kwargs", "argument"),
    [
        ({"look_at": (0.0, 0.0, 0.0)}, "look_at"),
        ({"look_at": (0.0, 0.0, 1.0)}, "up"),
        ({"fov": 180.0}, "fov"),
        ({"width": 0}, "width"),
        ({"height": 2.5}, "height"),
        ({"noise": -1.0}, "noise"),
        ({"dropout": 1.0}, "dropout"),
        ({"position": (0.0, 0.0)}, "position"),
    ],
)
def test_bad_cameras_name_their_argument(kwargs, argument):  # type: ignore[no-untyped-def]
    arguments = {"position": (0.0, 0.0, 0.0), "look_at": (1.0, 0.0, 0.0), **kwargs}
    with pytest.raises(InvalidInputError) as error:
        DepthCamera(**arguments)
    assert error.value.argument == argument


def test_bad_frames_name_their_argument():
    camera = DepthCamera(position=(0, 0, 0), look_at=(1, 0, 0), width=8, height=6)
    robot = jaco3()
    good = np.ones((6, 8))
    cases = [
        (lambda: PointCloud.from_depth(np.ones((8, 6)), camera), "depth"),
        (lambda: PointCloud.from_depth(-good, camera), "depth"),
        (lambda: PointCloud.from_depth(good * math.inf, camera), "depth"),
        (lambda: PointCloud.from_depth(good, camera, robot), "q"),
        (lambda: PointCloud.from_depth(good, camera, max_range=0.0), "max_range"),
        (lambda: PointCloud.from_depth(good, camera, min_points=0), "min_points"),
        (lambda: PointCloud.from_depth(good, camera, self_margin=-1.0), "self_margin"),
        (lambda: camera.capture([]), "scene"),  # type: ignore[arg-type]
        (lambda: camera.capture(Scene(), robot), "q"),
        (lambda: camera.capture(Scene(), "x", robot.home), "robot"),
        (lambda: PointCloud.from_depth(good, None), "camera"),  # type: ignore[arg-type]
        (lambda: PointCloud.from_depth(good, camera, "x", robot.home), "robot"),
        (lambda: PointCloud.from_depth(good * 1j, camera), "depth"),
        (lambda: PointCloud(np.ones((3, 3)) * 1j), "points"),
        (lambda: DepthCamera(position=(1, 0, 0), look_at=(0, 0, 0), seed="a"), "seed"),
        (lambda: DepthCamera(position=(1, 0, 0), look_at=(0, 0, 0), seed=-1), "seed"),
    ]
    for call, argument in cases:
        with pytest.raises(InvalidInputError) as error:
            call()
        assert error.value.argument == argument


def _sensed(scene, cameras, robot=None, q=None):  # type: ignore[no-untyped-def]
    """One cloud from several cameras' frames (cut the robot out at ``q``)."""
    points = [
        PointCloud.from_depth(
            camera.capture(scene, robot, q), camera, robot, q, min_points=1
        ).points
        for camera in cameras
    ]
    return PointCloud(np.vstack(points), H, name="sensed")


def _clearances(capsules, scene):  # type: ignore[no-untyped-def]
    by_link: dict[str, float] = {}
    for p in proximities(capsules, scene, 0.3):
        by_link[p.link] = min(by_link.get(p.link, math.inf), p.distance)
    return by_link


def test_primitives_and_their_cloud_give_clearances_equal_within_a_voxel():
    """The capsules' clearances to the sensed scene, at random jaco3 poses.

    The cloud holds the visible surface points inside its voxels, so its
    clearance is never above the primitives' (where the camera sees the nearest
    point) and never below it by more than the voxel gap ``h sqrt(3)``.
    """
    robot = jaco3()
    hand = robot.kinematics(robot.home).ee_position
    box = Box(
        center=hand + np.array((0.0, -0.2, -0.15)), size=(0.3, 0.15, 0.2), name="box"
    )
    ball = Sphere(center=hand + np.array((0.25, -0.1, 0.0)), radius=0.08, name="ball")
    scene = Scene([box, ball])
    cameras = [
        DepthCamera(position=hand + offset, look_at=hand + np.array((0.1, -0.15, -0.1)))
        for offset in ((0.0, 0.5, 0.6), (0.6, 0.4, 0.3), (-0.5, 0.4, 0.3))
    ]
    cloud = Scene([_sensed(scene, cameras)])
    rng = np.random.default_rng(5)
    compared = 0
    for _ in range(40):
        angles = robot.angles(robot.home) + rng.uniform(-0.35, 0.35, 3)
        q = robot.configuration(angles)
        capsules = robot.kinematics(q).capsules_world
        truth, sensed = _clearances(capsules, scene), _clearances(capsules, cloud)
        for link, distance in truth.items():
            if distance < 0.0 or distance > 0.25:
                continue
            compared += 1
            assert sensed[link] <= distance + 2e-3, (link, distance, sensed[link])
            assert sensed[link] >= distance - GAP - 1e-9, (link, distance)
    assert compared > 20


def test_the_urdf_meshes_clearance_to_the_cloud_is_the_boxs_within_a_voxel():
    """coal's mesh-OcTree distance against its mesh-box distance, separated poses."""
    robot = jaco3()
    wall, out, _ = _wall(robot, gap=0.06)
    camera = DepthCamera(
        position=wall.center - out * 1.0 + (0, 0, 0.6), look_at=wall.center
    )
    cloud = PointCloud.from_depth(camera.capture(Scene([wall])), camera)
    geom = _collision_model(robot)
    rng, compared = np.random.default_rng(6), 0
    for _ in range(8):
        q = robot.configuration(robot.angles(robot.home) + rng.uniform(-0.2, 0.2, 3))
        truth = _mesh_clearance(robot, geom, q, wall)
        if truth <= 0.0:  # in the wall: coal's penetration depths are not compared
            continue
        sensed = _mesh_octree_clearance(robot, geom, q, cloud)
        assert truth - GAP - 1e-6 <= sensed <= truth + 2e-3, (truth, sensed)
        compared += 1
        if compared == 4:  # (a mesh-OcTree distance costs ~0.1 s)
            break
    assert compared == 4


def _mesh_octree_clearance(robot, geom, q, cloud) -> float:  # type: ignore[no-untyped-def]
    import pinocchio as pin

    data = robot.model.createData()
    gdata = pin.GeometryData(geom)
    pin.updateGeometryPlacements(robot.model, data, geom, gdata, q)
    out = math.inf
    for k, obj in enumerate(geom.geometryObjects):
        if obj.parentJoint == 0:
            continue
        pose = gdata.oMg[k]
        result = coal.DistanceResult()
        d = coal.distance(
            obj.geometry,
            coal.Transform3s(pose.rotation, pose.translation),
            cloud.geometry,
            coal.Transform3s(),
            coal.DistanceRequest(),
            result,
        )
        out = min(out, d)
    return out


@pytest.mark.parametrize("make", [jaco3, jaco6], ids=["jaco3", "jaco6"])
def test_the_hand_slides_along_the_sensed_wall_as_along_the_box(make):  # type: ignore[no-untyped-def]
    """A diagonal push into a wall known only through the camera.

    jaco3 in end-effector space, jaco6 in joint space; judged on the URDF's
    meshes against the true box.
    """
    robot = make()
    wall, out, side = _wall(robot, gap=0.06)
    camera = DepthCamera(
        position=wall.center - out * 1.0 + (0, 0, 0.6), look_at=wall.center
    )
    depth = camera.capture(Scene([wall]), robot, robot.home)
    cloud = PointCloud.from_depth(depth, camera, robot, robot.home, name="seen")
    geom = _collision_model(robot)
    v_user = 0.1 * (out + side) / math.sqrt(2.0)
    runs = {}
    for label, scene in (("wall", Scene([wall])), ("seen", Scene([cloud]))):
        controller = qpslide.SlidingController(
            robot, scene, activation="damper", safety_distance=SAFETY
        )
        q, velocities, touched = robot.home, [], False
        for k in range(250):
            step = controller.step(q, v_user, 0.01)
            q = robot.integrate(q, step.qdot, 0.01)
            velocities.append(step.velocity)
            touched = touched or any(label in a for a in step.active)
            if k % 25 == 24:  # judged on the URDF's meshes against the true box
                assert _mesh_clearance(robot, geom, q, wall) >= SAFETY - TICK_ERROR
        assert touched, label
        runs[label] = np.array(velocities)
    box, seen = runs["wall"], runs["seen"]
    cosine = np.einsum("ij,ij->i", box, seen) / (
        np.linalg.norm(box, axis=1) * np.linalg.norm(seen, axis=1)
    )
    assert cosine.min() > 0.97 and cosine.mean() > 0.995
    # it slides along the wall as fast as along the box (0.0707 m/s asked; the
    # damper and the arm's joints keep ~0.06 in both), and hardly toward it
    assert seen[-1] @ side > 0.95 * (box[-1] @ side) > 0.7 * 0.0707
    assert seen[-1] @ out < 0.25 * 0.0707


@pytest.mark.parametrize("robot_name", ["panda", "ur5"])
def test_a_noisy_cameras_own_arm_is_no_obstacle(robot_name):
    """The Kinect preset (noise 1, dropout 1 %) watching the arm in an empty scene:
    with from_depth's default margin (5 mm + 3 sigma of the camera's noise) none of
    the arm's scattered points survives, so a zero command leaves it still (a fixed
    5 mm left voxels of the arm that pushed it 66-124 mm in 2 s)."""
    robot = getattr(qpslide.robots, robot_name)()
    q = robot.home
    hand = robot.kinematics(q).ee_position
    camera = DepthCamera(
        position=hand + np.array([1.0, 0.6, 0.5]),
        look_at=hand - np.array([0.0, 0.0, 0.2]),
        width=320,
        height=240,
        noise=1.0,
        dropout=0.01,
        seed=1,
    )
    controller = qpslide.SlidingController(robot, Scene())
    for i in range(150):
        if i % 3 == 0:
            depth = camera.capture(Scene(), robot, q)
            cloud = PointCloud.from_depth(depth, camera, robot, q)
            assert len(cloud) == 0
        step = controller.step(q, np.zeros(3), 0.01, scene=Scene([cloud]))
        assert step.status == "ok"
        q = robot.integrate(q, step.qdot, 0.01)
    np.testing.assert_allclose(robot.kinematics(q).ee_position, hand, atol=1e-9)


def test_the_cameras_depth_sigma_is_its_noise_model():
    camera = DepthCamera(position=(1, 0, 1), look_at=(0, 0, 0), noise=0.5)
    z = np.array([0.5, 1.2, 3.0])
    np.testing.assert_allclose(camera.depth_sigma(z), 0.5 * kinect_sigma(z))
    quiet = DepthCamera(position=(1, 0, 1), look_at=(0, 0, 0))
    np.testing.assert_array_equal(quiet.depth_sigma(z), 0.0)


def test_a_camera_inside_a_box_sees_its_far_wall():
    """As the class docstring says: from inside a shape, each ray's depth is the
    far wall ahead of it (here the box's face at x = 0.5, which every ray of the
    field of view meets: a depth of 0.5 m at every pixel), not an empty image."""
    camera = DepthCamera([0.0, 0.0, 0.0], [1.0, 0.0, 0.0], width=8, height=6)
    depth = camera.capture(Scene([Box([0.0, 0.0, 0.0], [1.0, 1.0, 1.0])]))
    assert np.isfinite(depth).all()
    np.testing.assert_allclose(depth, 0.5, atol=1e-12)
