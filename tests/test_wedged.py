"""Wedged between limitations, the damper keeps the safety distance.

Before phase 1 of the least violation held the rows with b <= 0 hard, this
run crossed the post's safety distance by 1.3 mm (max_tick_error 0.5 mm) and
stayed there, unreported:

The experiment's protected scene, jaco3, ``activation="damper"``, dt = 0.1 s, a
joystick pushing down and back at 0.25 m/s. Every clearance starts above
``safety_distance`` (11.2 mm to the post, judged by an independent segment-box
distance); the hand is then wedged between the post, the table zone (links 2
and 3) and the shoulder cylinder: the rows contradict each other, the
controller takes the least-violating velocity (``result.relaxation`` relaxes the
post's rows by ~1 cm/s) and finger_2 / link_6 end 8.74 mm from the post, with
v_m = 0 for good and ``step.unavoidable == ()``. The damper's documented
guarantee (a clearance at or above d_s stays above it to within
``max_tick_error``) silently does not hold. Found by a random closed-loop
fuzzer (starting inside the post, recovering, then this).
"""

from __future__ import annotations

import math

import numpy as np

import qpslide
from qpslide.experiment.task import default_task
from qpslide.robots import jaco3

ROBOT = jaco3()
TASK = default_task()
POST = (np.array([0.0, 0.17, 0.66]), np.array([0.5, 0.05, 0.3]) / 2)


def point_box(p, center, half):  # type: ignore[no-untyped-def]
    return float(np.linalg.norm(np.maximum(np.abs(p - center) - half, 0.0)))


def post_clearance(q) -> float:  # type: ignore[no-untyped-def]
    """Smallest capsule-to-post distance [m], by dense sampling of each axis
    (an upper bound on the true distance: the violation is if anything larger)."""
    segments = np.asarray(ROBOT.kinematics(q).capsule_segments_world)
    best = math.inf
    for (p0, p1), capsule in zip(segments, ROBOT.capsules, strict=True):
        if capsule.name == "j2s6s200_link_base":
            continue
        d = min(point_box(p0 + t * (p1 - p0), *POST) for t in np.linspace(0, 1, 401))
        best = min(best, d - float(capsule.radius))
    return best


def test_a_safe_start_wedged_against_the_post_keeps_the_safety_distance():
    ctrl = qpslide.SlidingController(
        ROBOT, TASK.protected, activation="damper", ignore=TASK.ignore
    )
    c, s, theta2, theta3 = (
        0.5633522162550934,
        -0.8262168483155462,
        1.1993654836156453,
        0.5867367768442032,
    )
    q = ROBOT.configuration((math.atan2(s, c), theta2, theta3))
    d_s = ctrl.activation.safety_distance
    assert post_clearance(q) > d_s  # a safe start (11.2 mm)
    commands = [[0.221205, -0.116196, 0.00816]] * 3
    commands += [[-0.077933, -0.0252, -0.236202]] * 30
    worst, last = math.inf, None
    for v in commands:
        last = ctrl.step(q, v, 0.1)
        assert np.all(np.abs(last.qdot) <= ROBOT.velocity_limits * (1 + 1e-9))
        q = ROBOT.integrate(q, last.qdot, 0.1)
        worst = min(worst, post_clearance(q))
    assert worst >= d_s - 5e-4 or last.unavoidable, (worst, last.unavoidable)
