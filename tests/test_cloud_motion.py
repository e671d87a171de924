"""The motion estimator: still background, moving objects, their velocities."""

from __future__ import annotations

import numpy as np
import pytest

from qpslide import InvalidInputError, PointCloud
from qpslide.sensing import MovingClouds

H = 0.02
FRAME = 1.0 / 33.0  # a 33 Hz camera [s]


def block(center, size, rng, count=4000):  # type: ignore[no-untyped-def]
    """Points filling an axis-aligned block (every one of its voxels hit)."""
    half = np.asarray(size) / 2
    return rng.uniform(-half, half, (count, 3)) + np.asarray(center)


def test_a_moving_block_gets_its_velocity_and_a_stable_name():
    """A block at 0.15 m/s beside a still one, through 20 frames of a camera."""
    rng, v = np.random.default_rng(0), np.array([0.0, 0.15, -0.05])
    tracker, names = MovingClouds(), set()
    for k in range(20):
        t = k * FRAME
        points = np.vstack(
            [
                block((0.0, 0.0, 0.5), (0.3, 0.3, 0.04), rng),  # a still plate
                block(np.array((0.6, 0.0, 0.5)) + v * t, (0.1, 0.1, 0.1), rng),
            ]
        )
        items = tracker.update(PointCloud(points, H), t)
        assert items[0].name == "background" and not items[0].moving
        by_name = {c.name: c for c in items[1:]}
        names |= set(by_name)
        assert len(by_name) == 2  # the plate and the block, each its own
        moving = [c for c in by_name.values() if c.moving]
        if k >= 5:  # the fit spans its window (0.15 s)
            (cloud,) = moving
            # quantisation: a face crossing a voxel plane moves the centroid
            # by up to h/2: the slope errs by up to h / (2 window)
            np.testing.assert_allclose(cloud.velocity, v, atol=0.02)
            assert cloud.lower[0] >= 0.54  # it is the block
    assert names == {"object0", "object1"}  # stable across the frames
    assert set(tracker.tracks) == names


def test_a_still_scene_with_noisy_frames_has_no_motion():
    """Dropped points and flickering voxels: zero velocity, within the dead band."""
    rng = np.random.default_rng(1)
    base = np.vstack(
        [
            block((0.0, 0.0, 0.5), (0.6, 0.6, 0.04), rng, 20_000),
            block((0.1, 0.1, 0.6), (0.1, 0.1, 0.1), rng, 3000),
            block((-0.2, 0.1, 0.6), (0.05, 0.05, 0.2), rng, 1000),
        ]
    )
    tracker = MovingClouds()
    for k in range(60):
        kept = base[rng.uniform(size=len(base)) > 0.3]
        kept = kept + rng.normal(scale=0.003, size=kept.shape)  # noise [m]
        items = tracker.update(PointCloud(kept, H, min_points=2), k * FRAME)
        assert not any(c.moving for c in items)
    # still for more than ``settle`` (1 s): learnt as background
    assert len(items) == 1 and len(items[0]) > 500


def test_learnt_voxels_are_background_and_an_object_stops_into_it():
    rng = np.random.default_rng(2)
    plate = block((0.0, 0.0, 0.5), (0.3, 0.3, 0.04), rng)
    tracker = MovingClouds(settle=0.3)
    tracker.learn(PointCloud(plate, H))
    v = np.array([0.2, 0.0, 0.0])
    for k in range(40):
        t = k * FRAME
        center = np.array((0.0, 0.0, 0.62)) + v * min(t, 0.5)
        box = block(center, (0.1, 0.1, 0.1), rng)
        items = tracker.update(PointCloud(np.vstack([plate, box]), H), t)
        plate_voxels = len(PointCloud(plate, H))
        assert len(items[0]) >= plate_voxels  # the plate is always still
        if 6 <= k <= 14:
            (cloud,) = items[1:]
            np.testing.assert_allclose(cloud.velocity, v, atol=0.02)
    # stopped at 0.5 s, then still for more than settle: background
    assert len(items) == 1
    assert len(items[0]) == len(PointCloud(np.vstack([plate, box]), H))


def test_an_object_entering_fast_is_known_from_its_second_frame():
    """A 2 m/s block: its speed from two frames (the overrun needs it early)."""
    rng, v = np.random.default_rng(3), np.array([2.0, 0.0, 0.0])
    tracker = MovingClouds()
    for k in range(3):
        points = block(np.array((0.0, 0.0, 0.5)) + v * k * FRAME, (0.1,) * 3, rng)
        (_, cloud) = tracker.update(PointCloud(points, H), k * FRAME)
        if k == 0:
            assert not cloud.moving  # one frame: no velocity yet (the lag)
        else:
            np.testing.assert_allclose(cloud.velocity, v, atol=0.3)


def test_two_objects_keep_their_names_as_they_pass():
    rng = np.random.default_rng(4)
    tracker = MovingClouds()
    for k in range(15):
        t = k * FRAME
        a = block((0.0, 0.3 * t, 0.5), (0.08,) * 3, rng, 2000)
        b = block((0.3, 0.3 - 0.3 * t, 0.5), (0.08,) * 3, rng, 2000)
        items = tracker.update(PointCloud(np.vstack([a, b]), H), t)
        by_name = {c.name: c.lower[0] for c in items[1:]}
        assert by_name["object0"] < 0.1 < by_name["object1"]


def test_bad_frames_are_refused():
    tracker = MovingClouds()
    cloud = PointCloud([[0.0, 0.0, 0.0]], H)
    tracker.update(cloud, 1.0)
    with pytest.raises(InvalidInputError) as error:
        tracker.update(cloud, 1.0)
    assert error.value.argument == "time"
    with pytest.raises(InvalidInputError) as error:
        tracker.update(PointCloud([[0.0, 0.0, 0.0]], 0.05), 2.0)
    assert error.value.argument == "cloud"
    with pytest.raises(InvalidInputError):
        tracker.update([[0.0, 0.0, 0.0]], 2.0)  # type: ignore[arg-type]
    for bad in ({"window": 0.0}, {"min_voxels": 0}, {"prefix": ""}):
        with pytest.raises(InvalidInputError) as error:
            MovingClouds(**bad)  # type: ignore[arg-type]
        assert error.value.argument == next(iter(bad))
