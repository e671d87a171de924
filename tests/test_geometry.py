"""Tests of qpslide.geometry and qpslide.scene: validation, derived data, naming."""

from __future__ import annotations

import dataclasses
import itertools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from qpslide.errors import InvalidInputError
from qpslide.geometry import (
    Box,
    BoxZone,
    ConvexPolyhedron,
    Cylinder,
    HalfSpaceZone,
    Sphere,
    frame_from_z,
)
from qpslide.scene import Scene


def rotation_about(axis, angle):
    """Rodrigues' formula, written independently of the library."""
    k = np.asarray(axis, float) / np.linalg.norm(axis)
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * K @ K


CUBE = np.array(list(itertools.product((-0.5, 0.5), repeat=3)))


# ---------------------------------------------------------------- validation


@pytest.mark.parametrize(
    "build",
    [
        lambda: Box(center=(0, 0, np.nan), size=(1, 1, 1)),
        lambda: Box(center=(0, 0, 0), size=(1, -1, 1)),
        lambda: Box(center=(0, 0, 0), size=(1, 0, 1)),
        lambda: Box(center=(0, 0), size=(1, 1, 1)),
        lambda: Box(center=(0, 0, 0), size=(1, 1, 1, 1)),
        lambda: Box(center="abc", size=(1, 1, 1)),
        lambda: Box(center=(0, 0, 0), size=(1, 1, 1), rotation=np.diag([1, 1, 2.0])),
        lambda: Box(center=(0, 0, 0), size=(1, 1, 1), rotation=np.diag([1, 1, -1.0])),
        lambda: Box(center=(0, 0, 0), size=(1, 1, 1), rotation=np.eye(2)),
        lambda: Box(center=(0, 0, 0), size=(1, 1, 1), rotation=np.full((3, 3), np.nan)),
        lambda: Box(center=(0, 0, 0), size=(1, 1, 1), name=""),
        lambda: Box(center=(0, 0, 0), size=(1, 1, 1), name=3),
        lambda: Sphere(center=(0, 0, 0), radius=-0.1),
        lambda: Sphere(center=(0, 0, 0), radius=np.inf),
        lambda: Sphere(center=(0, 0, 0), radius=(0.1, 0.2)),
        lambda: Cylinder(center=(0, 0, 0), radius=0.1, height=0.0),
        lambda: Cylinder(center=(0, 0, 0), radius=-0.1, height=1.0),
        lambda: Cylinder(center=(0, 0, 0), radius=0.1, height=1.0, axis=(0, 0, 0)),
        lambda: Cylinder(center=(0, 0, 0), radius=0.1, height=1.0, axis=(0, np.nan, 1)),
        lambda: HalfSpaceZone(point=(0, 0, 0), normal=(0, 0, 0)),
        lambda: HalfSpaceZone(point=(0, 0, np.inf), normal=(0, 0, 1)),
        lambda: BoxZone(center=(0, 0, 0), size=(1, 1, -2)),
        lambda: BoxZone(center=(0, 0, 0), size=(1, 1, 1), rotation=2 * np.eye(3)),
        lambda: ConvexPolyhedron(vertices=CUBE[:3]),
        lambda: ConvexPolyhedron(vertices=CUBE[:, :2]),
        lambda: ConvexPolyhedron(vertices=[[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]]),
        lambda: ConvexPolyhedron(vertices=np.vstack([CUBE[:7], [[np.nan, 0, 0]]])),
        # Nearly flat: made qhull (through coal) segfault before the volume check.
        lambda: ConvexPolyhedron(
            vertices=[[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0], [0.5, 0.5, 2e-8]]
        ),
        lambda: ConvexPolyhedron(vertices=5.0),
    ],
)
def test_invalid_shapes_raise(build):
    with pytest.raises(InvalidInputError):
        build()


def test_error_message_names_the_argument():
    with pytest.raises(InvalidInputError) as info:
        Box(center=(0, 0, 0), size=(1, -1, 1))
    assert info.value.argument == "size"
    assert "> 0" in str(info.value)


def test_nearly_orthonormal_rotation_is_accepted_and_cleaned():
    rotation = rotation_about((1, 2, 3), 0.7) + 1e-8
    box = Box(center=(0, 0, 0), size=(1, 2, 3), rotation=rotation)
    assert np.allclose(box.rotation.T @ box.rotation, np.eye(3), atol=1e-14)
    assert np.allclose(box.rotation, rotation, atol=1e-7)


def test_shapes_are_frozen():
    box = Box(center=(0, 0, 0), size=(1, 1, 1))
    with pytest.raises(dataclasses.FrozenInstanceError):
        box.center = np.ones(3)
    with pytest.raises(ValueError):
        box.center[0] = 1.0


# ---------------------------------------------------------------- derived data


def test_box_bounding_sphere_encloses_rotated_corners_tightly():
    rotation = rotation_about((0.3, -1, 0.5), 1.1)
    size = np.array([0.2, 0.4, 0.8])
    box = Box(center=(1, 2, 3), size=size, rotation=rotation)
    corners = np.array([1, 2, 3]) + (CUBE * size) @ rotation.T
    reach = np.linalg.norm(corners - box.bounding_center, axis=1)
    assert reach.max() <= box.bounding_radius + 1e-12
    assert reach.max() >= box.bounding_radius - 1e-12  # tight for a box


def test_polyhedron_drops_interior_points_and_bounds_the_hull():
    rng = np.random.default_rng(3)
    points = np.vstack([CUBE + 2.0, 2.0 + rng.uniform(-0.4, 0.4, (20, 3))])
    poly = ConvexPolyhedron(vertices=points)
    assert poly.geometry.num_points == 8
    assert np.allclose(poly.bounding_center, [2, 2, 2])
    assert np.isclose(poly.bounding_radius, np.sqrt(3) / 2)


def test_cylinder_axis_becomes_the_local_z_axis():
    axis = np.array([1.0, -2.0, 0.5])
    cylinder = Cylinder(center=(0, 1, 0), radius=0.1, height=0.6, axis=axis)
    rotation = cylinder.placement.getRotation()
    assert np.allclose(rotation[:, 2], axis / np.linalg.norm(axis))
    assert np.isclose(cylinder.bounding_radius, np.hypot(0.1, 0.3))


@settings(max_examples=200, deadline=None)
@given(st.lists(st.floats(-1, 1), min_size=3, max_size=3))
def test_frame_from_z_is_a_proper_rotation(values):
    axis = np.array(values)
    if np.linalg.norm(axis) < 1e-3:
        return
    axis /= np.linalg.norm(axis)
    rotation = frame_from_z(axis)
    assert np.allclose(rotation.T @ rotation, np.eye(3), atol=1e-12)
    assert np.isclose(np.linalg.det(rotation), 1.0)
    assert np.allclose(rotation[:, 2], axis, atol=1e-12)


def test_half_space_zone_face():
    zone = HalfSpaceZone(point=(0, 0, 0.5), normal=(0, 0, 2), name="table")
    assert np.allclose(zone.normals, [[0, 0, 1]])
    assert np.allclose(zone.offsets, [0.5])
    assert zone.face_names == ("table",)


def test_box_zone_faces_point_inward():
    rotation = rotation_about((1, 1, 0), 0.4)
    size = np.array([1.0, 2.0, 3.0])
    zone = BoxZone(center=(1, 0, 2), size=size, rotation=rotation, name="cell")
    # The center is at half a side from each pair of faces, inside.
    signed = zone.normals @ np.array([1, 0, 2]) - zone.offsets
    assert np.allclose(signed, np.repeat(size / 2, 2))
    # A point just beyond the +y face (box axes) is outside that face only.
    outside = np.array([1, 0, 2]) + rotation @ np.array([0, 1.01, 0])
    signed = zone.normals @ outside - zone.offsets
    assert signed[2] < 0 and np.all(np.delete(signed, 2) > 0)
    assert zone.face_names[2] == "cell[+y]"


# ---------------------------------------------------------------- scene


def test_scene_names_unnamed_items_and_keeps_order():
    items = [
        Box(center=(0, 0, 0), size=(1, 1, 1)),
        Sphere(center=(1, 0, 0), radius=0.1, name="box1"),
        Box(center=(2, 0, 0), size=(1, 1, 1)),
        Box(center=(3, 0, 0), size=(1, 1, 1)),
        HalfSpaceZone(point=(0, 0, 0), normal=(0, 0, 1)),
        BoxZone(center=(0, 0, 0), size=(4, 4, 4)),
    ]
    scene = Scene(items)
    assert [item.name for item in scene] == [
        "box0",
        "box1",
        "box2",
        "box3",
        "halfspace0",
        "boxzone0",
    ]
    assert len(scene) == 6
    assert [o.name for o in scene.obstacles] == ["box0", "box1", "box2", "box3"]
    assert scene["box2"].center[0] == 2.0
    assert scene.zone_face_names[0] == "halfspace0"
    assert scene.zone_face_names[1:] == tuple(
        f"boxzone0[{s}]" for s in ("+x", "-x", "+y", "-y", "+z", "-z")
    )


def test_scene_arrays():
    items = [
        Sphere(center=(1, 2, 3), radius=0.5),
        Box(center=(0, 0, 1), size=(2, 2, 2)),
        BoxZone(center=(0, 0, 0), size=(4, 4, 4)),
    ]
    scene = Scene(items, detection_distance=0.2)
    assert scene.bounding_centers.shape == (2, 3)
    assert np.allclose(scene.bounding_centers, [[1, 2, 3], [0, 0, 1]])
    assert np.allclose(scene.bounding_radii, [0.5, np.sqrt(3)])
    assert scene.zone_normals.shape == (6, 3)
    assert scene.zone_offsets.shape == (6,)
    assert scene.detection_distance == 0.2


def test_empty_scene():
    scene = Scene()
    assert len(scene) == 0 and list(scene) == []
    assert scene.bounding_centers.shape == (0, 3)
    assert scene.bounding_radii.shape == (0,)
    assert scene.zone_normals.shape == (0, 3)


@pytest.mark.parametrize(
    ("items", "kwargs"),
    [
        ([Sphere(center=(0, 0, 0), radius=1, name="a")] * 2, {}),
        (
            [
                Sphere(center=(0, 0, 0), radius=1, name="a"),
                HalfSpaceZone(point=(0, 0, 0), normal=(0, 0, 1), name="a"),
            ],
            {},
        ),
        (
            [
                BoxZone(center=(0, 0, 0), size=(1, 1, 1), name="z"),
                Sphere(center=(0, 0, 0), radius=1, name="z[+x]"),
            ],
            {},
        ),
        ([np.zeros(3)], {}),
        (["box"], {}),
        (5, {}),
        (None, {}),
        (Sphere(center=(0, 0, 0), radius=1), {}),  # one item, not in a list
        ([], {"detection_distance": 0.0}),
        ([], {"detection_distance": np.nan}),
        ([], {"detection_distance": "far"}),
        ([], {"gjk_tolerance": -1.0}),
        ([], {"epa_tolerance": 0.0}),
        ([], {"epa_tolerance": 1e-9}),
    ],
)
def test_invalid_scene_raises(items, kwargs):
    with pytest.raises(InvalidInputError, match=r"items|distance|tolerance"):
        Scene(items, **kwargs)


def test_missing_name_raises_key_error():
    with pytest.raises(KeyError):
        Scene([Sphere(center=(0, 0, 0), radius=1)])["nope"]
