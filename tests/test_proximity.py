"""Tests of qpslide.proximity against independent references.

References never call the code under test: point-segment distances in closed form,
convex 1-D minimisation (ternary search) for segment-segment and segment-box
distances, and direct coal calls for the brute force over a whole scene.
"""

from __future__ import annotations

import itertools

import coal
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from qpslide.capsule import Capsule
from qpslide.errors import InvalidInputError
from qpslide.geometry import (
    Box,
    BoxZone,
    ConvexPolyhedron,
    Cylinder,
    HalfSpaceZone,
    Sphere,
)
from qpslide.proximity import (
    Proximity,
    ProximityError,
    ProximityState,
    cull,
    lower_bounds,
    obstacle_proximities,
    proximities,
    segment_parameters,
    segment_proximities,
    self_proximities,
    zone_proximities,
)
from qpslide.proximity.capsules import _Capsules
from qpslide.proximity.scene_cache import _cache, _request
from qpslide.scene import Scene

CUBE = np.array(list(itertools.product((-0.5, 0.5), repeat=3)))


def cap(name, p0, p1, radius):
    return Capsule(name, np.array(p0, float), np.array(p1, float), float(radius))


def shifted(capsule, delta):
    return cap(capsule.name, capsule.p0 + delta, capsule.p1 + delta, capsule.radius)


def rotation_about(axis, angle):
    k = np.asarray(axis, float) / np.linalg.norm(axis)
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * K @ K


def random_rotation(rng):
    return rotation_about(rng.normal(size=3), rng.uniform(0, np.pi))


# ---------------------------------------------------------------- references


def point_segment(x, a, b):
    """Distance from x to segment [a, b] and the closest point (closed form)."""
    u = b - a
    t = 0.0 if u @ u == 0 else np.clip((x - a) @ u / (u @ u), 0.0, 1.0)
    closest = a + t * u
    return np.linalg.norm(x - closest), closest


def ternary(f, lo=0.0, hi=1.0, iterations=200):
    """Minimum of a convex function on [lo, hi]."""
    for _ in range(iterations):
        m1, m2 = lo + (hi - lo) / 3, hi - (hi - lo) / 3
        if f(m1) < f(m2):
            hi = m2
        else:
            lo = m1
    return f(0.5 * (lo + hi))


def segment_segment(a0, a1, b0, b1):
    """Axis distance by minimising the (convex) point-segment distance along a."""
    return ternary(lambda s: point_segment(a0 + s * (a1 - a0), b0, b1)[0])


def point_aabb(x, center, half):
    """Distance from x to an axis-aligned box (0 inside)."""
    return np.linalg.norm(np.maximum(np.abs(x - center) - half, 0.0))


def segment_aabb(a0, a1, center, half):
    return ternary(lambda s: point_aabb(a0 + s * (a1 - a0), center, half))


def only(records):
    assert len(records) == 1, records
    return records[0]


def distance_of(capsule, scene, name, d=10.0):
    records = [r for r in proximities([capsule], scene, d) if r.other == name]
    return only(records).distance


# ---------------------------------------------------------------- obstacles


@settings(max_examples=150, deadline=None)
@given(
    st.lists(st.floats(-1, 1), min_size=9, max_size=9),
    st.floats(0.01, 0.3),
    st.floats(0.01, 0.5),
)
def test_capsule_sphere_matches_closed_form(values, r_capsule, r_sphere):
    p0, p1, center = np.reshape(values, (3, 3))
    scene = Scene([Sphere(center=center, radius=r_sphere, name="s")])
    record = only(proximities([cap("l", p0, p1, r_capsule)], scene, 10.0))
    axis_distance, closest = point_segment(center, p0, p1)
    assert record.distance == pytest.approx(
        axis_distance - r_capsule - r_sphere, abs=1e-9
    )
    if axis_distance > 1e-6:
        expected_normal = (closest - center) / axis_distance
        assert np.allclose(record.normal, expected_normal, atol=1e-6)
        assert np.allclose(
            record.point, closest - r_capsule * expected_normal, atol=1e-6
        )
        assert np.allclose(
            record.other_point, center + r_sphere * expected_normal, atol=1e-6
        )


@pytest.mark.parametrize("seed", range(30))
def test_capsule_box_matches_sampling_reference(seed):
    """Rotated box: compare in the box frame; includes radius-only penetration."""
    rng = np.random.default_rng(seed)
    rotation, center = random_rotation(rng), rng.uniform(-1, 1, 3)
    half = rng.uniform(0.05, 0.5, 3)
    box = Box(center=center, size=2 * half, rotation=rotation, name="b")
    for _ in range(10):
        local = rng.uniform(-1.2, 1.2, (2, 3))
        radius = rng.uniform(0.01, 0.3)
        axis_distance = segment_aabb(local[0], local[1], np.zeros(3), half)
        if axis_distance < 1e-3:  # the segment itself enters: see the deep test
            continue
        world = center + local @ rotation.T
        got = distance_of(cap("l", world[0], world[1], radius), Scene([box]), "b")
        assert got == pytest.approx(axis_distance - radius, abs=1e-7)


@pytest.mark.parametrize("seed", range(10))
def test_capsule_box_deep_penetration(seed):
    """Segment along a box axis, inside the box: the Minkowski difference is a box.

    Penetration depth = min over axes of (half-extent of box minus segment) minus
    the offset, plus the radius; the whole setup is rotated randomly.
    """
    rng = np.random.default_rng(100 + seed)
    rotation, center = random_rotation(rng), rng.uniform(-1, 1, 3)
    half = np.array([0.3, 0.4, 0.5])
    length, radius = 0.4, 0.05
    mid = rng.uniform(-0.1, 0.1, 3)
    half_axis = np.array([0, 0, length / 2])
    local = np.array([mid - half_axis, mid + half_axis])
    extent = half + half_axis
    depth = np.min(extent - np.abs(mid))
    world = center + local @ rotation.T
    box = Box(center=center, size=2 * half, rotation=rotation, name="b")
    record = only(proximities([cap("l", world[0], world[1], radius)], Scene([box])))
    assert record.distance == pytest.approx(-depth - radius, abs=1e-7)
    assert np.allclose(
        record.point - record.other_point, record.distance * record.normal
    )


@pytest.mark.parametrize("seed", range(10))
def test_polyhedron_of_cube_vertices_equals_box(seed):
    rng = np.random.default_rng(200 + seed)
    rotation, center = random_rotation(rng), rng.uniform(-1, 1, 3)
    size = rng.uniform(0.1, 0.8, 3)
    vertices = center + (CUBE * size) @ rotation.T
    scene = Scene(
        [
            Box(center=center, size=size, rotation=rotation, name="box"),
            ConvexPolyhedron(vertices=vertices, name="hull"),
        ]
    )
    for _ in range(10):
        ends = center + rng.uniform(-1, 1, (2, 3))
        records = proximities([cap("l", ends[0], ends[1], 0.05)], scene, 10.0)
        box, hull = records
        assert (box.other, hull.other) == ("box", "hull")
        assert hull.distance == pytest.approx(box.distance, abs=1e-7)
        if box.distance > 1e-3:  # unique witness points when separated
            assert np.allclose(hull.normal, box.normal, atol=1e-5)


def test_cylinder_side_and_cap_distances():
    cylinder = Cylinder(
        center=(0, 0, 0), radius=0.2, height=1.0, axis=(1, 0, 0), name="c"
    )
    scene = Scene([cylinder])
    # Parallel to the axis, beside it: 0.5 - 0.2 - 0.05.
    side = cap("l", (-0.3, 0, 0.5), (0.3, 0, 0.5), 0.05)
    assert distance_of(side, scene, "c") == pytest.approx(0.25, abs=1e-8)
    # Facing the flat cap at x = 0.5.
    end = cap("l", (0.8, 0.05, 0), (1.2, 0.05, 0), 0.1)
    assert distance_of(end, scene, "c") == pytest.approx(0.2, abs=1e-8)


def support(shape, N):
    """Support function h(n) = max over the shape of n . x, for rows n of N."""
    if isinstance(shape, Capsule):
        return np.maximum(N @ shape.p0, N @ shape.p1) + shape.radius
    if isinstance(shape, Sphere):
        return N @ shape.center + shape.radius
    if isinstance(shape, Box):
        return N @ shape.center + np.abs(N @ shape.rotation) @ (shape.size / 2)
    if isinstance(shape, Cylinder):
        along = N @ shape.axis
        radial = np.sqrt(np.clip(1 - along**2, 0, None))
        return (
            N @ shape.center + shape.height / 2 * np.abs(along) + shape.radius * radial
        )
    return (N @ shape.vertices.T).max(axis=1)  # ConvexPolyhedron


def support_reference(link, obstacle, seed=0):
    """Signed distance = -min over unit n of h_obstacle(n) + h_link(-n).

    Separating-axis form, valid both apart and in penetration; the minimiser n
    points from the obstacle toward the link. Multi-start random search.
    """
    rng = np.random.default_rng(seed)

    def f(N):
        return support(obstacle, N) + support(link, -N)

    N = rng.normal(size=(4000, 3))
    N /= np.linalg.norm(N, axis=1)[:, None]
    scales = np.logspace(-4, 0, 2048)[:, None]  # steps at every scale: ridges
    best, best_n = np.inf, None
    for n in N[np.argsort(f(N))[:3]]:
        value, step = f(n[None])[0], 0.05
        while step > 1e-9:
            candidates = n + step * scales * rng.normal(size=(len(scales), 3))
            candidates /= np.linalg.norm(candidates, axis=1)[:, None]
            values = f(candidates)
            if values.min() < value:
                value, n = values.min(), candidates[values.argmin()]
            else:
                step *= 0.5
        if value < best:
            best, best_n = value, n
    return -best, best_n


@pytest.mark.parametrize("seed", range(8))
def test_signed_distance_matches_support_function_reference(seed):
    """All obstacle kinds, apart and penetrating (deeply too), with the normal."""
    rng = np.random.default_rng(500 + seed)
    for obstacle in obstacle_zoo(rng):
        link = cap("l", *rng.uniform(-0.5, 0.5, (2, 3)), rng.uniform(0.02, 0.2))
        record = only(proximities([link], Scene([obstacle]), 10.0))
        reference, _ = support_reference(link, obstacle, seed)
        # 5e-6: coal's EPA tolerance (1e-6) plus the reference search's error.
        assert record.distance == pytest.approx(reference, abs=5e-6), type(
            obstacle
        ).__name__
        # The normal is an optimal separating direction of the same problem.
        along_normal = support(obstacle, record.normal[None]) + support(
            link, -record.normal[None]
        )
        assert -along_normal[0] == pytest.approx(reference, abs=5e-6)


# A configuration where coal 3.0.3's EPA returns -DBL_MAX at epa_tolerance 1e-9.
EPA_LINK = cap(
    "l",
    (-0.7932298461542694, -0.10410927672126058, -0.4932348283212671),
    (0.7622308264426871, -0.20449188959810294, 0.13777575914118212),
    0.13816019376550556,
)
EPA_CYLINDER = dict(
    center=(0.15061164081961964, 0.02007312167719671, 0.08910125027238702),
    radius=0.15,
    height=0.5,
    axis=(-0.29277271299841956, -0.8176249122893374, -0.49575562662202677),
    name="c",
)


def failing_scene():
    """A scene whose first coal request uses EPA tolerance 1e-9 (Scene forbids it)."""
    scene = Scene([Cylinder(**EPA_CYLINDER)])
    # the cache is never written by qpslide; the test swaps a request in
    object.__setattr__(_cache(scene), "request", _request(1e-9, 1e-9))
    return scene


def test_failed_epa_is_retried():
    """The first query fails (-DBL_MAX); the fallback (EPA tolerance 1e-4) works."""
    cylinder = Cylinder(**EPA_CYLINDER)
    record = only(proximities([EPA_LINK], failing_scene()))
    reference, _ = support_reference(EPA_LINK, cylinder)
    assert record.distance == pytest.approx(reference, abs=1e-4)
    default = only(proximities([EPA_LINK], Scene([cylinder])))
    assert default.distance == pytest.approx(reference, abs=1e-5)


def test_coal_failure_is_never_dropped_silently():
    scene = failing_scene()
    object.__setattr__(_cache(scene), "fallback", _request(1e-9, 1e-9))
    with pytest.raises(ProximityError):
        proximities([EPA_LINK], scene)


# ---------------------------------------------------------------- normals


def obstacle_zoo(rng):
    rotation = random_rotation(rng)
    return [
        Sphere(center=rng.uniform(-0.3, 0.3, 3), radius=0.2, name="sphere"),
        Box(
            center=rng.uniform(-0.3, 0.3, 3),
            size=(0.3, 0.5, 0.2),
            rotation=rotation,
            name="box",
        ),
        Cylinder(
            center=rng.uniform(-0.3, 0.3, 3),
            radius=0.15,
            height=0.5,
            axis=rng.normal(size=3),
            name="cylinder",
        ),
        ConvexPolyhedron(vertices=rng.uniform(-0.3, 0.3, (12, 3)), name="poly"),
    ]


@pytest.mark.parametrize("seed", range(25))
def test_normal_is_the_gradient_of_the_distance(seed):
    """Translating the link by eps u changes the distance by eps normal . u."""
    rng = np.random.default_rng(300 + seed)
    eps = 1e-6
    for obstacle in obstacle_zoo(rng):
        scene = Scene([obstacle])
        link = cap("l", *rng.uniform(-0.8, 0.8, (2, 3)), rng.uniform(0.02, 0.2))
        record = only(proximities([link], scene, 10.0))
        if abs(record.distance) < 1e-4:  # the distance is not smooth at 0
            continue
        assert np.isclose(np.linalg.norm(record.normal), 1.0)
        assert np.allclose(
            record.point - record.other_point,
            record.distance * record.normal,
            atol=1e-7,
        )
        for u in rng.normal(size=(3, 3)):
            u /= np.linalg.norm(u)
            plus = distance_of(shifted(link, eps * u), scene, obstacle.name)
            minus = distance_of(shifted(link, -eps * u), scene, obstacle.name)
            slope = (plus - minus) / (2 * eps)
            assert slope == pytest.approx(record.normal @ u, abs=2e-3), (
                type(obstacle).__name__,
                record.distance,
            )


def test_moving_the_obstacle_changes_the_distance_by_minus_normal():
    link = cap("l", (0, 0, 0), (0.3, 0.1, 0.4), 0.05)
    center = np.array([0.25, -0.2, 0.1])
    record = only(proximities([link], Scene([Sphere(center=center, radius=0.1)]), 10))
    u, eps = np.array([0.3, -0.5, 0.8]) / np.linalg.norm([0.3, -0.5, 0.8]), 1e-6
    moved = only(
        proximities([link], Scene([Sphere(center=center + eps * u, radius=0.1)]), 10)
    )
    assert (moved.distance - record.distance) / eps == pytest.approx(
        -record.normal @ u, abs=1e-4
    )


# ---------------------------------------------------------------- culling


def random_scene(rng, count=100):
    items = []
    for i in range(count):
        center = rng.uniform(-1.2, 1.2, 3)
        kind = i % 4
        if kind == 0:
            items.append(
                Box(
                    center=center,
                    size=rng.uniform(0.02, 0.4, 3),
                    rotation=random_rotation(rng),
                )
            )
        elif kind == 1:
            items.append(Sphere(center=center, radius=rng.uniform(0.01, 0.2)))
        elif kind == 2:
            items.append(
                Cylinder(
                    center=center,
                    radius=rng.uniform(0.01, 0.1),
                    height=rng.uniform(0.05, 0.5),
                    axis=rng.normal(size=3),
                )
            )
        else:
            items.append(
                ConvexPolyhedron(vertices=center + rng.uniform(-0.15, 0.15, (8, 3)))
            )
    return Scene(items, detection_distance=0.1)


def brute_force(capsules, scene, d):
    """Every pair through coal, placed independently (Rodrigues), no culling."""
    request = coal.DistanceRequest()
    request.enable_signed_distance = True
    request.gjk_tolerance, request.epa_tolerance = 1e-9, 1e-6
    found = {}
    for c in capsules:
        u = c.p1 - c.p0
        length = np.linalg.norm(u)
        axis = np.cross([0, 0, 1.0], u / length)
        angle = np.arctan2(np.linalg.norm(axis), u[2] / length)
        rotation = (
            rotation_about(axis, angle) if np.linalg.norm(axis) > 0 else np.eye(3)
        )
        placement = coal.Transform3s(rotation, 0.5 * (c.p0 + c.p1))
        geometry = coal.Capsule(c.radius, length)
        for obstacle in scene.obstacles:
            result = coal.DistanceResult()
            distance = coal.distance(
                geometry,
                placement,
                obstacle.geometry,
                obstacle.placement,
                request,
                result,
            )
            found[(c.name, obstacle.name)] = distance
    return found


@pytest.mark.parametrize("seed", range(8))
def test_culling_never_drops_a_near_obstacle(seed):
    rng = np.random.default_rng(400 + seed)
    scene = random_scene(rng)
    d = 0.1
    for _ in range(5):
        capsules = [
            cap(f"l{i}", *rng.uniform(-1, 1, (2, 3)), rng.uniform(0.02, 0.1))
            for i in range(4)
        ]
        reference = brute_force(capsules, scene, d)
        got = {
            (r.link, r.other): r.distance
            for r in obstacle_proximities(capsules, scene, d)
        }
        expected = {pair for pair, dist in reference.items() if dist < d - 1e-7}
        assert expected <= set(got)
        for pair, dist in got.items():
            assert dist < d
            assert dist == pytest.approx(reference[pair], abs=1e-7)
        assert len(expected) > 0  # the scenes do exercise near pairs


def test_cull_is_conservative_but_drops_far_spheres():
    """For spheres the bounding sphere is the sphere: exact reference."""
    rng = np.random.default_rng(7)
    spheres = [
        Sphere(center=c, radius=r)
        for c, r in zip(
            rng.uniform(-2, 2, (300, 3)), rng.uniform(0.01, 0.3, 300), strict=True
        )
    ]
    scene = Scene(spheres)
    capsules = [cap(f"l{i}", *rng.uniform(-1, 1, (2, 3)), 0.05) for i in range(4)]
    d = 0.1
    kept = set(cull(_Capsules(capsules), _cache(scene), d))
    for m, c in enumerate(capsules):
        for k, s in enumerate(spheres):
            gap = point_segment(s.center, c.p0, c.p1)[0] - c.radius - s.radius
            if gap < d:
                assert (m, k) in kept
            if gap > d + 1e-3:
                assert (m, k) not in kept


@pytest.mark.parametrize("seed", range(4))
def test_the_bounds_are_below_every_distance_and_boxes_tighten_them(seed):
    # the culling (and the tick's renewals) is only exact if every bound is at
    # most the true distance; a box's separating-axis gap must be used
    rng = np.random.default_rng(950 + seed)
    scene = random_scene(rng, 30)
    capsules = [
        cap(f"l{i}", *rng.uniform(-1, 1, (2, 3)), rng.uniform(0.02, 0.1))
        for i in range(5)
    ]
    p = rng.uniform(-1, 1, 3)
    point = cap("point", p, p, 0.05)  # zero length: the sphere case
    caps = _Capsules([*capsules, point])
    which = [5, 0, 3]
    bounds = lower_bounds(caps, _cache(scene), which)
    assert bounds.shape == (3, 30)
    reference = brute_force(capsules, scene, 1.0)
    request = coal.DistanceRequest()
    request.enable_signed_distance = True
    ball = coal.Sphere(point.radius)
    for obstacle in scene.obstacles:
        result = coal.DistanceResult()
        reference[("point", obstacle.name)] = coal.distance(
            ball,
            coal.Transform3s(np.eye(3), p),
            obstacle.geometry,
            obstacle.placement,
            request,
            result,
        )
    tighter = 0
    for row, m in zip(bounds, which, strict=True):
        start, axis, radius = (
            np.array(caps.data[m][:3]),
            caps.data[m][3:6],
            caps.data[m][6],
        )
        for k, obstacle in enumerate(scene.obstacles):
            assert row[k] <= reference[(caps.names[m], obstacle.name)] + 1e-9
            center = obstacle.bounding_center
            gap = point_segment(center, start, start + axis)[0]
            sphere = gap - obstacle.bounding_radius - radius
            assert row[k] >= sphere - 1e-12  # never looser than the sphere's
            tighter += isinstance(obstacle, Box) and row[k] > sphere + 1e-3
    assert tighter > 0  # the boxes' gap is taken


@pytest.mark.parametrize("seed", range(3))
def test_temporal_culling_gives_the_records_of_a_fresh_computation(seed, monkeypatch):
    """Capsules wandering through a scene: the tick's path (bounds kept between
    calls) reports exactly the records of the stateless path at every step."""
    rng = np.random.default_rng(900 + seed)
    scene = random_scene(rng, 60)
    d = 0.1
    names = ("a", "b", "c")
    radii = [0.05, 0.03, 0.08]
    pairs = ((0, 1), (1, 2), (0, 2))
    # each capsule starts by an obstacle, then wanders (a few mm per step)
    starts = scene.bounding_centers[rng.choice(len(scene.obstacles), 3)]
    segments = starts[:, None, :] + rng.uniform(-0.25, 0.25, (3, 2, 3))
    steps, seen, state = 400, 0, ProximityState(scene)
    for _ in range(steps):
        segments = segments + rng.normal(scale=0.004, size=segments.shape)
        tracked = segment_proximities(names, segments, radii, scene, d, pairs, state)
        capsules = [
            cap(n, segments[i, 0], segments[i, 1], radii[i])
            for i, n in enumerate(names)
        ]
        fresh = proximities(
            capsules, scene, d, [(names[i], names[j]) for i, j in pairs]
        )
        assert [(r.link, r.other, r.kind) for r in tracked] == [
            (r.link, r.other, r.kind) for r in fresh
        ]
        for a, b in zip(tracked, fresh, strict=True):
            assert a.distance == pytest.approx(b.distance, abs=1e-12)
            assert np.allclose(a.coordinates, b.coordinates, atol=1e-12)
        seen += len(tracked)
    assert seen > 50  # near pairs were met
    # new references (and bounds) now and then, not every step: the point of it
    assert len(names) < state.tracker.epoch < len(names) * steps // 4


# ---------------------------------------------------------------- reuse


def test_reused_query_gives_the_new_witness_points():
    """Second query farther than the first: a stale result would keep old points."""
    center = np.array([0.0, 0.0, 0.0])
    scene = Scene([Sphere(center=center, radius=0.1, name="s")], detection_distance=1)
    near = cap("l", (0.15, -0.2, 0), (0.15, 0.2, 0), 0.02)
    far = cap("l", (-0.2, 0.4, 0.3), (0.2, 0.4, 0.3), 0.03)
    first = only(proximities([near], scene))
    second = only(proximities([far], scene))
    assert first.distance == pytest.approx(0.03)
    assert second.distance == pytest.approx(0.5 - 0.13)
    direction = np.array([0, 0.4, 0.3]) / 0.5
    assert np.allclose(second.other_point, 0.1 * direction, atol=1e-7)
    assert np.allclose(second.point, (0.5 - 0.03) * direction, atol=1e-7)
    assert np.allclose(second.normal, direction, atol=1e-7)


def test_capsule_radius_and_length_changes_are_seen():
    scene = Scene(
        [Sphere(center=(0, 0, 0), radius=0.1, name="s")], detection_distance=1
    )
    assert distance_of(cap("l", (0.3, 0, 0), (0.3, 0, 1), 0.05), scene, "s") == (
        pytest.approx(0.15)
    )
    assert distance_of(cap("l", (0.3, 0, 0), (0.3, 0, 1), 0.1), scene, "s") == (
        pytest.approx(0.1)
    )
    assert distance_of(cap("l", (0, 0, 0.5), (0, 0, 1.5), 0.1), scene, "s") == (
        pytest.approx(0.3)
    )


def test_detection_distance_threshold_and_default():
    scene = Scene(
        [Sphere(center=(0, 0, 0), radius=0.1, name="s")], detection_distance=0.2
    )
    link = cap("l", (0.4, 0, 0), (0.4, 0, 1), 0.05)  # distance 0.25
    assert proximities([link], scene) == ()
    assert only(proximities([link], scene, 0.26)).distance == pytest.approx(0.25)
    assert proximities([link], scene, 0.24) == ()


# ---------------------------------------------------------------- zones


@settings(max_examples=100, deadline=None)
@given(st.lists(st.floats(-1, 1), min_size=9, max_size=9), st.floats(0.01, 0.2))
def test_capsule_plane_zone_matches_sampling(values, radius):
    p0, p1, normal = np.reshape(values, (3, 3))
    if np.linalg.norm(normal) < 1e-2:
        return
    point = np.array([0.1, -0.2, 0.3])
    zone = HalfSpaceZone(point=point, normal=normal, name="z")
    record = only(zone_proximities([cap("l", p0, p1, radius)], Scene([zone]), 10.0))
    unit = normal / np.linalg.norm(normal)
    samples = p0 + np.linspace(0, 1, 1001)[:, None] * (p1 - p0)
    heights = (samples - point) @ unit
    assert record.distance == pytest.approx(heights.min() - radius, abs=1e-12)
    assert np.allclose(record.normal, unit)
    assert (record.other_point - point) @ unit == pytest.approx(0, abs=1e-12)
    witness = samples[np.argmin(heights)]
    if abs(heights[0] - heights[-1]) > 1e-9:
        assert np.allclose(record.point, witness - radius * unit)


def test_table_zone_hand_computed():
    table = HalfSpaceZone(point=(0, 0, 0), normal=(0, 0, 1), name="table")
    scene = Scene([table])
    hovering = cap("l", (0, 0, 0.05), (1, 0, 0.3), 0.02)
    record = only(proximities([hovering], scene, 0.1))
    assert record.kind == "zone" and record.other == "table"
    assert record.distance == pytest.approx(0.03)
    assert np.allclose(record.point, [0, 0, 0.03])
    assert np.allclose(record.other_point, [0, 0, 0])
    assert np.allclose(record.normal, [0, 0, 1])
    sunk = cap("l", (1, 0, 0.3), (0, 0, -0.05), 0.02)
    record = only(proximities([sunk], scene, 0.1))
    assert record.distance == pytest.approx(-0.07)
    assert np.allclose(record.point, [0, 0, -0.07])
    assert np.allclose(record.other_point, [0, 0, 0])


def test_box_zone_reports_the_near_faces():
    rotation = rotation_about((0, 0, 1), np.pi / 2)  # box x axis = world y
    zone = BoxZone(center=(0, 0, 0.5), size=(2, 4, 1), rotation=rotation, name="cell")
    link = cap("l", (0, 0, 0.5), (0, 0.95, 0.5), 0.02)
    records = proximities([link], Scene([zone]), 0.1)
    # World y = box x: the +x face is at world y = 1 -> distance 1 - 0.95 - 0.02.
    face = only(records)
    assert face.other == "cell[+x]"
    assert face.distance == pytest.approx(0.03)
    assert np.allclose(face.normal, [0, -1, 0], atol=1e-12)
    outside = cap("l", (0, 0, 0.5), (0, 1.2, 0.5), 0.02)
    face = only(proximities([outside], Scene([zone]), 0.1))
    assert face.distance == pytest.approx(-0.22)


@pytest.mark.parametrize("seed", range(5))
def test_many_zone_faces_vectorised_path_matches_sampling(seed):
    """4 capsules x 20 faces goes through numpy, 1 capsule x 20 faces through Python."""
    rng = np.random.default_rng(600 + seed)
    zones = [
        BoxZone(
            center=rng.uniform(-0.2, 0.2, 3),
            size=rng.uniform(1, 2, 3),
            rotation=random_rotation(rng),
        )
        for _ in range(3)
    ] + [
        HalfSpaceZone(point=rng.uniform(-1, 0, 3), normal=rng.normal(size=3))
        for _ in range(2)
    ]
    scene = Scene(zones)
    capsules = [cap(f"l{i}", *rng.uniform(-0.6, 0.6, (2, 3)), 0.05) for i in range(4)]
    together = zone_proximities(capsules, scene, 0.5)
    alone = [r for c in capsules for r in zone_proximities([c], scene, 0.5)]
    assert [(r.link, r.other) for r in together] == [(r.link, r.other) for r in alone]
    normals, offsets = scene.zone_normals, scene.zone_offsets
    expected = []
    for c in capsules:
        samples = c.p0 + np.linspace(0, 1, 201)[:, None] * (c.p1 - c.p0)
        heights = (samples @ normals.T - offsets).min(axis=0) - c.radius
        expected += [
            (c.name, scene.zone_face_names[f], heights[f])
            for f in np.flatnonzero(heights < 0.5)
        ]
    assert [(r.link, r.other) for r in together] == [e[:2] for e in expected]
    for a, b, e in zip(together, alone, expected, strict=True):
        assert a.distance == pytest.approx(e[2], abs=1e-12)
        assert a.distance == pytest.approx(b.distance, abs=1e-12)
        assert np.allclose(a.point, b.point) and np.allclose(a.normal, b.normal)


# ---------------------------------------------------------------- self


def self_distance(a, b):
    return segment_segment(a.p0, a.p1, b.p0, b.p1) - a.radius - b.radius


@settings(max_examples=200, deadline=None)
@given(
    st.lists(st.floats(-1, 1), min_size=12, max_size=12),
    st.floats(0.01, 0.2),
    st.floats(0.01, 0.2),
    st.sampled_from(["generic", "parallel", "antiparallel", "point"]),
)
def test_capsule_capsule_matches_reference(values, ra, rb, mode):
    a0, a1, b0, b1 = np.reshape(values, (4, 3))
    if mode == "parallel":
        b1 = b0 + 0.7 * (a1 - a0)
    elif mode == "antiparallel":
        b1 = b0 - 1.3 * (a1 - a0)
    elif mode == "point":
        b1 = b0.copy()
    a, b = cap("a", a0, a1, ra), cap("b", b0, b1, rb)
    record = only(self_proximities([a, b], [("a", "b")], 10.0))
    assert record.kind == "self" and (record.link, record.other) == ("a", "b")
    assert record.distance == pytest.approx(self_distance(a, b), abs=1e-9)
    assert np.allclose(
        record.point - record.other_point, record.distance * record.normal
    )
    assert point_segment(record.point, a0, a1)[0] == pytest.approx(ra, abs=1e-9)
    assert point_segment(record.other_point, b0, b1)[0] == pytest.approx(rb, abs=1e-9)


def test_parallel_overlapping_capsules():
    a = cap("a", (0, 0, 0), (1, 0, 0), 0.05)
    b = cap("b", (0.5, 0.3, 0), (2, 0.3, 0), 0.05)
    record = only(self_proximities([a, b], [("a", "b")], 1.0))
    assert record.distance == pytest.approx(0.2)
    assert np.allclose(record.normal, [0, -1, 0])
    assert 0.5 - 1e-12 <= record.point[0] <= 1 + 1e-12


def test_crossing_capsules_penetrate_with_orthogonal_normal():
    a = cap("a", (-1, 0, 0), (1, 0, 0), 0.05)
    b = cap("b", (0, -1, 0), (0, 1, 0), 0.03)
    record = only(self_proximities([a, b], [("a", "b")], 1.0))
    assert record.distance == pytest.approx(-0.08)
    assert abs(record.normal[2]) == pytest.approx(1.0)


def test_skew_capsules_normal_is_the_gradient():
    a = cap("a", (0, 0, 0), (1, 0.2, 0), 0.05)
    b = cap("b", (0.5, -0.5, 0.3), (0.4, 0.6, 0.35), 0.05)
    record = only(self_proximities([a, b], [("a", "b")], 1.0))
    u, eps = np.array([0.2, -0.4, 0.9]) / np.linalg.norm([0.2, -0.4, 0.9]), 1e-6
    moved = only(self_proximities([shifted(a, eps * u), b], [("a", "b")], 1.0))
    assert (moved.distance - record.distance) / eps == pytest.approx(
        record.normal @ u, abs=1e-4
    )
    moved = only(self_proximities([a, shifted(b, eps * u)], [("a", "b")], 1.0))
    assert (moved.distance - record.distance) / eps == pytest.approx(
        -record.normal @ u, abs=1e-4
    )


def test_segment_parameters_for_collinear_segments():
    s, t = segment_parameters((0, 0, 0), (1, 0, 0), (2, 0, 0), (1, 0, 0))
    assert (s, t) == (1.0, 0.0)


# ---------------------------------------------------------------- order, inputs


def test_order_obstacles_then_zones_then_self():
    scene = Scene(
        [
            Sphere(center=(0.5, 0, 0.3), radius=0.1, name="s1"),
            HalfSpaceZone(point=(0, 0, 0), normal=(0, 0, 1), name="table"),
            Sphere(center=(-0.5, 0, 0.3), radius=0.1, name="s0"),
        ],
        detection_distance=0.5,
    )
    capsules = [
        cap("b", (0, 0, 0.1), (0, 0, 0.6), 0.05),
        cap("a", (0, 0, 0.6), (0, 0.3, 0.6), 0.05),
    ]
    records = proximities(capsules, scene, self_pairs=[("a", "b")])
    assert [(r.kind, r.link, r.other) for r in records] == [
        ("obstacle", "b", "s1"),
        ("obstacle", "b", "s0"),
        ("obstacle", "a", "s1"),
        ("obstacle", "a", "s0"),
        ("zone", "b", "table"),
        ("self", "a", "b"),
    ]


def test_records_are_frozen():
    record = only(
        proximities(
            [cap("l", (0, 0, 0), (0, 0, 1), 0.1)],
            Scene([Sphere(center=(0.3, 0, 0), radius=0.1)]),
            0.2,
        )
    )
    with pytest.raises(AttributeError):
        record.distance = 0.0
    with pytest.raises(ValueError):
        record.normal[0] = 1.0


@pytest.mark.parametrize(
    "fields",
    [
        (np.nan, (0, 0, 0), (0, 0, 0), (1, 0, 0)),
        (0.01, (0, np.nan, 0), (0, 0, 0), (1, 0, 0)),
        (0.01, (0, 0, 0), (0, 0, np.inf), (1, 0, 0)),
        (0.01, (0, 0, 0), (0, 0, 0), (np.nan, 0, 0)),
        (0.01, (0, 0), (0, 0, 0), (1, 0, 0)),
        ("far", (0, 0, 0), (0, 0, 0), (1, 0, 0)),
        (10**400, (0, 0, 0), (0, 0, 0), (1, 0, 0)),
        (0.01, (0, 0, 0), (0, 0, 0), (0, 0, 0)),
        (0.01, (0, 0, 0), (0, 0, 0), (1e200, 0, 0)),
    ],
)
def test_a_record_must_be_finite(fields):
    # a NaN distance would fail every "distance < d_i" test, a zero normal
    # give a zero row: the record, and the limitation it stands for, would be
    # silently ignored
    distance, point, other_point, normal = fields
    with pytest.raises(InvalidInputError, match=r"finite|unit"):
        Proximity("l", "o", "obstacle", distance, point, other_point, normal)
    good = Proximity("l", "o", "obstacle", 0.01, (0, 0, 0), (0, 0, 0), (1, 0, 0))
    assert good.coordinates == (0.0,) * 6 + (1.0, 0.0, 0.0)


def test_empty_inputs():
    assert proximities([], Scene()) == ()
    assert proximities([cap("l", (0, 0, 0), (0, 0, 1), 0.1)], Scene()) == ()
    assert proximities([], Scene([Sphere(center=(0, 0, 0), radius=1)])) == ()


GOOD = cap("l", (0, 0, 0), (0, 0, 1), 0.1)


@pytest.mark.parametrize(
    "call",
    [
        lambda s: proximities([cap("l", (0, 0, np.nan), (0, 0, 1), 0.1)], s),
        lambda s: proximities([cap("l", (0, 0, 0), (0, 0, 1), -0.1)], s),
        lambda s: proximities([Capsule("l", np.zeros(2), np.ones(3), 0.1)], s),
        lambda s: proximities([Capsule("l", np.zeros((3, 1)), np.ones(3), 0.1)], s),
        lambda s: proximities([GOOD, GOOD], s),
        lambda s: proximities(["not a capsule"], s),
        lambda s: proximities([GOOD], "not a scene"),
        lambda s: proximities([GOOD], s, 0.0),
        lambda s: proximities([GOOD], s, np.nan),
        lambda s: proximities([GOOD], s, self_pairs=[("l", "x")]),
        lambda s: proximities([GOOD], s, self_pairs=[("l", "l")]),
        lambda s: proximities([GOOD], s, self_pairs=["l"]),
        lambda s: self_proximities([GOOD], [], -1.0),
    ],
)
def test_invalid_inputs_raise(call):
    scene = Scene([Sphere(center=(0, 0, 0), radius=1)])
    with pytest.raises(InvalidInputError):
        call(scene)
