"""Moving obstacles and zones, and scenes that change while the arm runs.

The rows' relative rate is held to finite differences of the true distance
(coal's, through the proximity step, on a scene moved by its own velocities);
the temporal culling across new scenes to a fresh computation; a scene handed
over by another thread to one whole scene a tick.
"""

from __future__ import annotations

import math
import threading

import numpy as np
import pytest

from qpslide import (
    Box,
    BoxZone,
    ConvexPolyhedron,
    Cylinder,
    HalfSpaceZone,
    Scene,
    SlidingController,
    Sphere,
)
from qpslide.errors import InvalidInputError
from qpslide.proximity import (
    ProximityState,
    displacement,
    obstacle_proximities,
    segment_proximities,
    zone_proximities,
)
from qpslide.robots import jaco3, panda

CUBE = [(x, y, z) for x in (-0.02, 0.02) for y in (-0.03, 0.03) for z in (0, 0.05)]
MAKERS = {
    "box": lambda **m: Box(center=(0.1, 0, 0.5), size=(0.1, 0.2, 0.3), **m),
    "sphere": lambda **m: Sphere(center=(0.1, 0, 0.5), radius=0.1, **m),
    "cylinder": lambda **m: Cylinder(
        center=(0.1, 0, 0.5), radius=0.05, height=0.3, axis=(1, 1, 0), **m
    ),
    "polyhedron": lambda **m: ConvexPolyhedron(vertices=CUBE, **m),
    "halfspace": lambda **m: HalfSpaceZone(point=(0, 0, 0.1), normal=(0, 0, 1), **m),
    "boxzone": lambda **m: BoxZone(center=(0, 0, 0.5), size=(2, 2, 2), **m),
}


def rotation(w, t):
    """exp([w] t), shape (3, 3) (Rodrigues)."""
    w = np.asarray(w, float)
    angle = np.linalg.norm(w) * t
    if angle == 0.0:
        return np.eye(3)
    k = w / np.linalg.norm(w)
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + math.sin(angle) * K + (1 - math.cos(angle)) * K @ K


@pytest.mark.parametrize("kind", MAKERS)
@pytest.mark.parametrize("argument", ["velocity", "angular_velocity"])
@pytest.mark.parametrize("bad", [(0, 1), (0, math.nan, 0), "fast", (0, math.inf, 1)])
def test_every_item_checks_its_motion(kind, argument, bad):
    with pytest.raises(InvalidInputError) as err:
        MAKERS[kind](**{argument: bad})
    assert err.value.argument == argument


@pytest.mark.parametrize("kind", MAKERS)
def test_every_item_is_still_by_default_and_turns_about_its_center(kind):
    still = MAKERS[kind]()
    assert not still.moving and still.motion is None
    np.testing.assert_array_equal(still.velocity, 0.0)
    v, w = np.array([0.1, -0.2, 0.05]), np.array([0.0, 0.3, -1.0])
    item = MAKERS[kind](velocity=v, angular_velocity=w)
    assert item.moving and not item.velocity.flags.writeable
    c = item.motion_center
    p = c + np.array([0.2, 0.1, -0.3])
    np.testing.assert_allclose(item.point_velocity(p), v + np.cross(w, p - c))
    np.testing.assert_allclose(item.motion, [*v, *w, *c])
    assert Scene([item])[item.name if item.name else next(iter(Scene([item]))).name]


def test_obstacles_turn_about_their_bounding_center():
    box = MAKERS["box"](angular_velocity=(0, 0, 1))
    np.testing.assert_array_equal(box.motion_center, box.center)
    poly = MAKERS["polyhedron"](angular_velocity=(0, 0, 1))
    np.testing.assert_array_equal(poly.motion_center, poly.bounding_center)
    assert poly.max_point_speed == pytest.approx(poly.bounding_radius)


def moved(item, t):
    """``item`` moved rigidly for ``t`` seconds by its own velocities."""
    R = rotation(item.angular_velocity, t)
    c = item.motion_center + item.velocity * t
    if isinstance(item, Box):
        return Box(
            center=c,
            size=item.size,
            rotation=R @ item.rotation,
            name=item.name,
        )
    if isinstance(item, HalfSpaceZone):
        return HalfSpaceZone(point=c, normal=R @ item.normal, name=item.name)
    raise NotImplementedError(type(item))


def distance_of(robot, q, link, item, d=1.0):
    """The proximity step's distance of ``link`` to ``item`` at ``q`` [m]."""
    capsules = [c for c in robot.kinematics(q).capsules_world if c.name == link]
    find = zone_proximities if isinstance(item, HalfSpaceZone) else obstacle_proximities
    (record,) = find(capsules, Scene([item]), d)
    return record.distance


def rate_check(robot, item, link, u, end_rows=False):
    """(finite-difference rate, the row's relative rate) of ``link``'s record."""
    ctrl = SlidingController(
        robot, Scene([item]), activation="damper", detection_distance=0.2
    )
    q = robot.home
    tick = ctrl.tick_input(q, 0.01)
    (record,) = [p for p in tick.proximities if p.link == link]
    assert record.motion is not None
    rows = ctrl.contact.rows(tick)
    normals, offsets = rows.floats()
    label = rows.labels.index(f"{record.kind} {record.other} @ {link}")
    a, b = np.array(normals[label]), offsets[label]
    qdot = u if tick.joint_space else np.array(tick.jacobian_inverse_rows) @ u
    h = 1e-6
    ahead = distance_of(robot, robot.integrate(q, qdot, h), link, moved(item, h))
    behind = distance_of(robot, robot.integrate(q, -qdot, h), link, moved(item, -h))
    relative = a @ u - (b - ctrl.activation.offset(record.distance, 0.01))
    return (ahead - behind) / (2 * h), relative, record


@pytest.mark.parametrize("spin", [(0, 0, 0), (0.4, -0.3, 0.8)])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_jaco3_rows_bound_the_rate_relative_to_a_moving_box(spin, seed):
    rng = np.random.default_rng(seed)
    robot = jaco3()
    box = Box(
        center=(0.02, -0.575, 0.62),
        size=(0.08, 0.06, 0.05),
        rotation=rotation((1, 2, 3), 0.3),
        velocity=rng.normal(size=3) * 0.2,
        angular_velocity=spin,
        name="pushed",
    )
    u = rng.normal(size=3) * 0.1
    fd, relative, record = rate_check(robot, box, "j2s6s200_link_6", u)
    assert abs(record.approach_speed) > 1e-3  # the motion is seen
    assert fd == pytest.approx(relative, abs=2e-6)


@pytest.mark.parametrize("seed", [0, 1])
def test_panda_joint_rows_bound_the_rate_relative_to_a_turning_box(seed):
    rng = np.random.default_rng(seed)
    robot = panda()
    box = Box(
        center=(0.31, 0.0, 0.42),
        size=(0.1, 0.2, 0.06),
        velocity=rng.normal(size=3) * 0.15,
        angular_velocity=rng.normal(size=3),
    )
    u = rng.normal(size=robot.nv) * 0.2
    fd, relative, _ = rate_check(robot, box, "panda_hand", u)
    assert fd == pytest.approx(relative, abs=2e-6)


@pytest.mark.parametrize("robot", [jaco3, panda])
def test_the_rows_of_a_moving_zone_bound_the_rate_relative_to_its_plane(robot):
    robot = robot()
    hand = robot.kinematics(robot.home).capsules_world[-3]
    floor = HalfSpaceZone(
        point=hand.p0 - (0, 0, 0.12),
        normal=rotation((1, 0, 0), 0.2) @ (0, 0, 1),
        velocity=(0.01, 0.02, 0.1),
        angular_velocity=(0.2, -0.5, 0.1),
        name="rising",
    )
    u = np.random.default_rng(4).normal(size=robot.nv) * 0.1
    fd, relative, record = rate_check(robot, floor, hand.name, u)
    assert record.approach_speed > 0.05
    assert fd == pytest.approx(relative, abs=2e-6)


def test_an_approaching_box_makes_the_hand_give_way_with_a_zero_command():
    robot = jaco3()
    box = Box(center=(0.01, -0.66, 0.686), size=(0.1, 0.1, 0.1), velocity=(0, 0.15, 0))
    ctrl = SlidingController(robot, Scene([box]))
    step = ctrl.step(robot.home, [0.0, 0.0, 0.0], 0.01)
    assert step.min_clearance < 0.05
    assert step.status == "giving way" and "box0" in step.reason
    assert step.velocity[1] > 0.1  # away, along the box's motion
    still = SlidingController(robot, Scene([Box(center=box.center, size=box.size)]))
    assert not still.step(robot.home, [0.0, 0.0, 0.0], 0.01).qdot.any()


def test_an_obstacle_too_fast_to_escape_is_reported_as_an_overrun():
    robot = jaco3()
    box = Box(center=(0.01, -0.66, 0.686), size=(0.1, 0.1, 0.1), velocity=(0, 2, 0))
    step = SlidingController(robot, Scene([box])).step(robot.home, [0, 0, 0], 0.01)
    assert step.status == "overrun"
    assert "box0" in step.reason and "safety distance in" in step.reason


# --- scenes that change -------------------------------------------------------


def random_scenes(rng, count):
    """Scenes of 5 obstacles near jaco3's arm: moved, turned, resized, renamed."""
    items = {
        "a": Box(center=(0.1, -0.3, 0.7), size=(0.1, 0.1, 0.1), name="a"),
        "b": Sphere(center=(-0.1, -0.45, 0.6), radius=0.05, name="b"),
        "c": Cylinder(center=(0.0, -0.2, 0.8), radius=0.03, height=0.2, name="c"),
        "d": ConvexPolyhedron(
            vertices=np.array(CUBE) + np.array((0.05, -0.55, 0.75)), name="d"
        ),
        "e": Box(center=(0.0, 0.0, 0.3), size=(0.05, 0.05, 0.05), name="e"),
    }
    out = [Scene(items.values())]
    for _ in range(count):
        key = rng.choice(list(items))
        item, event = items[key], rng.uniform()
        if event < 0.6:  # a rigid move
            shift = rng.normal(size=3) * 0.01
            if isinstance(item, Box):
                R = rotation(rng.normal(size=3), 0.05)
                item = Box(
                    center=item.center + shift,
                    size=item.size,
                    rotation=R @ item.rotation,
                    name=key,
                )
            elif isinstance(item, Sphere):
                item = Sphere(center=item.center + shift, radius=item.radius, name=key)
            elif isinstance(item, Cylinder):
                item = Cylinder(
                    center=item.center + shift,
                    radius=item.radius,
                    height=item.height,
                    name=key,
                )
            else:
                item = ConvexPolyhedron(vertices=item.vertices + shift, name=key)
        elif event < 0.75 and isinstance(item, Sphere):  # a new shape, same name
            item = Sphere(center=item.center, radius=item.radius * 1.3, name=key)
        elif event < 0.9:  # renamed
            del items[key]
            key = f"{key}'"
            item = Sphere(center=item.bounding_center, radius=0.04, name=key)
        items[key] = item
        out.append(Scene(items.values()))
    return out


def test_the_culling_across_new_scenes_gives_the_fresh_records():
    robot, rng = jaco3(), np.random.default_rng(5)
    scenes = random_scenes(rng, 300)
    state = ProximityState(scenes[0])
    angles = np.array(robot.angles(robot.home))
    near = 0
    for scene in scenes:
        angles = angles + rng.normal(size=3) * 0.01
        ks = robot.kinematics(robot.configuration(angles))
        args = (ks.capsule_names, ks.segments, ks.capsule_radii, scene, 0.05)
        tracked = segment_proximities(*args, state=state)
        fresh = segment_proximities(*args)
        assert [(p.link, p.other, p.distance) for p in tracked] == [
            (p.link, p.other, p.distance) for p in fresh
        ]
        near += sum(p.kind == "obstacle" for p in fresh)
    assert near > 100  # obstacles were near, often


def test_a_rigid_move_keeps_bounds_a_new_shape_does_not():
    box = Box(center=(0, 0, 0), size=(0.2, 0.1, 0.1))
    assert displacement(box, box) == 0.0
    turned = Box(center=(0.03, 0, 0), size=box.size, rotation=rotation((0, 0, 1), 0.1))
    shift = displacement(box, turned)
    assert shift >= 0.03 + 2 * math.sin(0.05) * box.bounding_radius
    corners = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)])
    local = corners * box.size / 2
    after = local @ turned.rotation.T + turned.center
    assert np.linalg.norm(after - local, axis=1).max() <= shift
    assert displacement(box, Box(center=(0, 0, 0), size=(0.2, 0.1, 0.11))) is None
    assert displacement(box, Sphere(center=(0, 0, 0), radius=0.1)) is None


def test_step_takes_the_latest_scene_and_follows_obstacles_by_name():
    robot = jaco3()
    near = Box(center=(0.01, -0.6, 0.6), size=(0.1, 0.1, 0.05), name="near")
    ctrl = SlidingController(robot, Scene([near]))
    first = ctrl.step(robot.home, [0, 0, 0], 0.01)
    assert {p.other for p in first.proximities if p.kind == "obstacle"} == {"near"}
    renamed = Box(center=near.center, size=near.size, name="other")
    second = ctrl.step(robot.home, [0, 0, 0], 0.01, scene=Scene([renamed]))
    assert {p.other for p in second.proximities if p.kind == "obstacle"} == {"other"}
    assert any("obstacle other @" in label for label in second.problem.labels)
    assert not any("near" in label for label in second.problem.labels)
    third = ctrl.step(robot.home, [0, 0, 0], 0.01)  # the last scene stays
    assert {p.other for p in third.proximities if p.kind == "obstacle"} == {"other"}
    ctrl.scene = Scene()  # another thread may hand it over like this
    assert not [p for p in ctrl.step(robot.home, [0, 0, 0], 0.01).proximities]
    with pytest.raises(InvalidInputError, match="scene"):
        ctrl.step(robot.home, [0, 0, 0], 0.01, scene=[near])
    with pytest.raises(InvalidInputError, match="scene"):
        ctrl.scene = near


def generation_scene(g):
    """Three obstacles near the hand; generation ``g`` in their places and speed."""
    shift = 1e-4 * (g % 50)
    return Scene(
        [
            Box(
                center=(0.01 + shift, -0.6, 0.62),
                size=(0.1, 0.1, 0.04),
                velocity=(0, 0, 1e-6 * (g + 1)),
                name="under",
            ),
            Sphere(
                center=(0.09 - shift, -0.5, 0.69),
                radius=0.03,
                velocity=(0, 0, 1e-6 * (g + 1)),
                name="side",
            ),
            Box(
                center=(0.01, -0.5 + shift, 0.76),
                size=(0.1, 0.1, 0.04),
                velocity=(0, 0, 1e-6 * (g + 1)),
                name="over",
            ),
        ]
    )


def test_a_publisher_thread_never_shows_a_tick_half_a_scene():
    """Scenes swapped at ~1 kHz by one thread, ticks at ~100 Hz on another:
    each tick's records are all of one generation, and are exactly the fresh
    records of that generation's scene."""
    robot = jaco3()
    scenes = [generation_scene(g) for g in range(200)]
    ctrl = SlidingController(robot, scenes[0])
    stop, published = threading.Event(), [0]

    def publish():
        g = 0
        while not stop.is_set():
            g = (g + 1) % len(scenes)
            ctrl.scene = scenes[g]
            published[0] += 1
            stop.wait(0.001)

    thread = threading.Thread(target=publish)
    thread.start()
    seen = set()
    try:
        ks = robot.kinematics(robot.home)
        for _ in range(40):
            step = ctrl.step(robot.home, [0.0, 0.0, 0.0], 0.01)
            moving = [p for p in step.proximities if p.motion is not None]
            gens = {round(p.motion[2] / 1e-6) - 1 for p in moving}
            assert len(gens) == 1 and {p.other for p in moving} == {
                "under",
                "side",
                "over",
            }
            (g,) = gens
            fresh = segment_proximities(
                ks.capsule_names, ks.segments, ks.capsule_radii, scenes[g], 0.05
            )
            fresh = [p for p in fresh if p.kind == "obstacle"]
            assert [(p.link, p.other, p.distance) for p in moving] == [
                (p.link, p.other, p.distance) for p in fresh
            ]
            seen.add(g)
            stop.wait(0.01)
    finally:
        stop.set()
        thread.join()
    assert len(seen) > 10 and published[0] > 100  # the scenes did change


def test_a_record_keeps_the_motion_it_is_given():
    import copy
    import pickle

    from qpslide.proximity import Proximity

    motion = (0.0, 0.1, 0.0, 0.0, 0.0, 1.0, 1.0, 0.0, 0.0)
    record = Proximity(
        "l", "box", "obstacle", 0.02, (0, 0, 0.02), (0, 0, 0), (0, 0, 1), motion
    )
    np.testing.assert_allclose(record.other_velocity, [0.0, 0.1 - 1.0, 0.0])
    assert record.approach_speed == 0.0
    for again in (pickle.loads(pickle.dumps(record)), copy.deepcopy(record)):
        assert again.motion == motion
    assert "motion" in repr(record)
    with pytest.raises(InvalidInputError, match="motion"):
        Proximity("l", "box", "obstacle", 0.02, (0, 0, 0), (0, 0, 0), (0, 0, 1), (1, 2))
    still = Proximity("l", "box", "obstacle", 0.02, (0, 0, 0), (0, 0, 0), (0, 0, 1))
    assert still.motion is None and not still.other_velocity.any()


def test_the_tick_leaves_room_for_the_objects_own_motion():
    from qpslide.controller.tick_input import fastest

    box = Box(center=(0, 0, 1), size=(0.2, 0.2, 0.2), velocity=(0.3, 0, 0.4))
    ball = Sphere(center=(0, 0, 1), radius=0.1, angular_velocity=(0, 0, 2))
    turning = HalfSpaceZone(
        point=(0, 0, 0), normal=(0, 0, 1), angular_velocity=(0.1, 0, 0)
    )
    speed, zones = fastest(Scene([box, ball, turning]))
    assert speed == pytest.approx(max(0.5, 2 * 0.1)) and zones == (turning.motion,)
    robot = jaco3()
    ctrl = SlidingController(robot, Scene([box, turning]))
    tick = ctrl.tick_input(robot.home, 0.01)
    ends = np.asarray(tick.state.segments).reshape(-1, 3)
    rho = np.linalg.norm(ends, axis=1).max() + max(ctrl._radii) + 0.05
    assert ctrl._world(tick) == pytest.approx(max(0.5, 0.1 * rho) * 0.01)


def test_an_objects_motion_is_taken_off_the_ticks_displacement_budget():
    robot = panda()
    ctrl = SlidingController(robot, Scene())
    state = robot.kinematics(robot.home)
    qdot = [0.3] * robot.nv
    budget = ctrl.bounds.max_displacement
    _, still, limited = ctrl.bounds.scaled(qdot, 0.1, 0.1, False, state)
    _, moving, _ = ctrl.bounds.scaled(qdot, 0.1, 0.1, False, state, (), False, 0.01)
    assert "tick displacement" in limited
    assert moving < still  # the arm may use less of the budget
    assert moving == pytest.approx(still * (budget - 0.01) / budget, rel=0.2)
