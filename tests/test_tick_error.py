"""The second-order error bound of a tick (qpslide.tick_error) holds, and is tight.

With constant joint rates over a tick, every capsule end leaves the tangent of
its path by at most 1/2 A dt^2 (in the world for obstacles, in the other link's
frame for a self pair); checked against Pinocchio's exact motion on random
configurations and rates of the five arms, and compared with the old bound
1/2 (sum_k |q_dot_k|)^2 R dt^2 it replaces.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest
from arms import ARMS
from test_any_arm import _wall

import qpslide
from qpslide.limitations.activation import Activation
from qpslide.tick_error import TickError, acceleration, chain_levers


@pytest.fixture(scope="module", params=list(ARMS))
def arm(request):
    return ARMS[request.param]()


def _ends(robot, q, joint=None):
    """Capsule axis ends, shape (K, 2, 3), in the world or in ``joint``'s frame."""
    ends = np.array([[c.p0, c.p1] for c in robot.kinematics(q).capsules_world])
    if joint is None:
        return ends
    data = robot.model.createData()
    pin.forwardKinematics(robot.model, data, q)
    placement = data.oMi[joint]
    return (ends - placement.translation) @ placement.rotation


def _deviation(robot, q, qdot, dt, joint=None):
    """|x(dt) - x(0) - dt x'(0)| of every capsule end [m], shape (K, 2)."""
    h = 1e-6
    rate = (
        _ends(robot, robot.integrate(q, qdot, h), joint)
        - _ends(robot, robot.integrate(q, qdot, -h), joint)
    ) / (2 * h)
    moved = _ends(robot, robot.integrate(q, qdot, dt), joint) - _ends(robot, q, joint)
    return np.linalg.norm(moved - dt * rate, axis=-1)


def _samples(robot, count, seed):
    rng = np.random.default_rng(seed)
    lower = np.maximum(robot.lower, -np.pi)
    upper = np.minimum(robot.upper, np.pi)
    for _ in range(count):
        q = robot.configuration(rng.uniform(lower, upper))
        qdot = rng.uniform(-1.0, 1.0, robot.nv) * robot.velocity_limits
        yield q, qdot


def test_the_levers_bound_every_point_of_every_capsule(arm):
    levers, _, _ = chain_levers(arm)
    model = arm.model
    for q, _ in _samples(arm, 20, 0):
        data = model.createData()
        pin.forwardKinematics(model, data, q)
        ends = _ends(arm, q)
        for c, (lv, capsule) in enumerate(zip(levers, arm.capsules, strict=True)):
            for joint in range(1, model.njoints):
                k = model.joints[joint].idx_v
                if k not in lv:
                    continue
                origin = data.oMi[joint].translation
                farthest = np.linalg.norm(ends[c] - origin, axis=-1).max()
                assert farthest + capsule.radius <= lv[k] + 1e-9


@pytest.mark.parametrize("dt", [0.01, 0.05])
def test_no_capsule_end_leaves_its_tangent_by_more_than_the_bound(arm, dt):
    model = TickError(arm, arm.self_collision_pairs, 5e-4, Activation())
    worst_ratio, old_ratio = 0.0, np.inf
    for q, qdot in _samples(arm, 15, 1):
        deviation = _deviation(arm, q, qdot, dt)
        rates = qdot.tolist()
        old = 0.5 * np.abs(qdot).sum() ** 2 * arm.reach_radii.max() * dt * dt
        for c, levers in enumerate(model.capsules):
            bound = 0.5 * acceleration(rates, levers) * dt * dt
            assert deviation[c].max() <= bound * (1 + 1e-6) + 1e-12, (c, bound)
            if bound > 0.0:
                worst_ratio = max(worst_ratio, deviation[c].max() / bound)
                old_ratio = min(old_ratio, old / bound)
    assert worst_ratio > 0.3  # tight: measured 0.61-0.83 of the bound is reached
    assert old_ratio >= 1.0  # never looser than the old bound


def test_a_self_pair_is_bounded_in_the_other_links_frame(arm):
    model = TickError(arm, arm.self_collision_pairs, 5e-4, Activation())
    _, _, joints = chain_levers(arm)
    index = {c.name: i for i, c in enumerate(arm.capsules)}
    dt, checked = 0.05, 0
    for q, qdot in _samples(arm, 6, 2):
        rates = qdot.tolist()
        for (a, b), levers in model.pairs.items():
            ia, jb = index[a], joints[index[b]]
            deviation = _deviation(arm, q, qdot, dt, joint=jb)[ia]
            bound = 0.5 * acceleration(rates, levers) * dt * dt
            assert deviation.max() <= bound * (1 + 1e-6) + 1e-12, (a, b, bound)
            checked += 1
    assert checked > 0


def test_within_the_speed_caps_no_joint_velocity_exceeds_the_allowed_error(arm):
    """Ticks of a push into a wall: any q_dot within the caps keeps every bound."""
    wall, out, side = _wall(arm, gap=0.03)
    controller = qpslide.SlidingController(
        arm, qpslide.Scene([wall]), activation="damper"
    )
    model, limits = controller.bounds.error, controller._speeds.limits
    rng = np.random.default_rng(4)
    q, capped, dt = arm.home, 0, 0.05  # a long tick: the caps bind near the wall
    for _ in range(60):
        tick = controller.tick_input(q, dt)
        watched = model.watched(tick.proximities, tick.state, dt)
        caps = model.speed_caps(limits, watched, dt)
        if caps is not None:
            capped += 1
            assert all(0.0 <= c <= w for c, w in zip(caps, limits, strict=True))
            for _ in range(20):
                qdot = rng.uniform(-1.0, 1.0, arm.nv) * np.array(caps)
                j = rng.integers(arm.nv)
                qdot[j] = caps[j]  # one joint at its cap
                assert model.excess(qdot.tolist(), watched, dt) <= 1.0 + 1e-9
            corner = [
                c * s for c, s in zip(caps, rng.choice([-1, 1], arm.nv), strict=True)
            ]
            assert model.excess(corner, watched, dt) <= 1.0 + 1e-9
        step = controller.step(q, 0.1 * (out + side) / math.sqrt(2.0), dt)
        q = arm.integrate(q, step.qdot, dt)
    assert capped > 0  # the caps were exercised


def _bisected_caps(limits, tight):
    """The caps of a plain 30-step bisection on ``(levers, budget)`` pairs."""
    lever = [0.0] * len(limits)
    for lv, _ in tight:
        for k, length in lv:
            lever[k] = max(lever[k], length)
    roots = [math.sqrt(x) for x in lever]

    def capped(kappa):
        return [
            w if r == 0.0 else min(w, kappa / r)
            for w, r in zip(limits, roots, strict=True)
        ]

    low, high = 0.0, max(w * r for w, r in zip(limits, roots, strict=True))
    for _ in range(30):
        middle = 0.5 * (low + high)
        caps = capped(middle)
        if all(acceleration(caps, lv) <= budget for lv, budget in tight):
            low = middle
        else:
            high = middle
    return tuple(capped(low))


def test_the_speed_caps_are_the_plain_bisections_to_the_bit(arm):
    """The bisection that skips the middles it already knows answers the same.

    Random watched bodies (the arm's capsules and self pairs, random allowed
    errors, some at or below zero) at random speed limits: the caps equal, bit
    for bit, those of a bisection that evaluates every middle.
    """
    model = TickError(arm, arm.self_collision_pairs, 5e-4, Activation())
    bodies = list(model.capsules) + list(model.pairs.values())
    rng = np.random.default_rng(7)
    dt, scale, compared = 0.05, 2.0 / 0.05**2, 0
    for _ in range(300):
        limits = (rng.uniform(0.2, 3.0, arm.nv)).tolist()
        picked = rng.choice(len(bodies), size=rng.integers(1, 5), replace=False)
        watched = {}
        for i in picked:
            a = acceleration(limits, bodies[i])
            watched[bodies[i]] = float(rng.choice([0.0, rng.uniform(-0.1, 1.2)]) * a)
            watched[bodies[i]] /= scale
        caps = model.speed_caps(limits, watched, dt)
        tight = [
            (lv, e * scale)
            for lv, e in watched.items()
            if acceleration(limits, lv) > e * scale
        ]
        if not tight:
            assert caps is None
            continue
        assert caps == _bisected_caps(limits, tight)
        compared += 1
    assert compared > 200


def test_watched_answers_each_tick_afresh_and_the_same_tick_once():
    """The kept answer serves only the same records, state and tick."""
    robot = ARMS["ur5"]()
    wall = _wall(robot, gap=0.02)[0]
    controller = qpslide.SlidingController(
        robot, qpslide.Scene([wall]), activation="damper"
    )
    model = controller.bounds.error
    tick = controller.tick_input(robot.home, 0.01)
    records, state = tick.proximities, tick.state
    assert isinstance(records, tuple) and records
    first = model.watched(records, state, 0.01)
    assert first and model.watched(records, state, 0.01) is first
    longer = model.watched(records, state, 0.05)
    assert longer is not first and longer != first  # another tick: afresh
    listed = list(records)
    fresh = model.watched(listed, state, 0.01)
    assert fresh == first and fresh is not first
    listed.pop()  # a list may change: never kept
    assert model.watched(listed, state, 0.01) is not fresh


def test_the_speed_caps_do_not_depend_on_where_their_search_starts(arm):
    """Warm starts (the last tick's thresholds) only speed the search up.

    A slowly shrinking budget, as on consecutive ticks, and starts that are
    far off (tiny, huge): every time the caps of the plain bisection, bit for
    bit, and each start is then moved to the body's threshold.
    """
    from qpslide.tick_error.caps import joint_caps

    model = TickError(arm, arm.self_collision_pairs, 5e-4, Activation())
    bodies = list(model.capsules) + list(model.pairs.values())
    rng = np.random.default_rng(11)
    limits = rng.uniform(0.5, 3.0, arm.nv).tolist()
    for lv in rng.choice(len(bodies), size=min(4, len(bodies)), replace=False):
        body = bodies[lv]
        full = acceleration(limits, body)
        if not full > 0.0:
            continue
        starts = {}
        for share in np.linspace(0.9, 0.2, 15):  # consecutive ticks
            tight = [(body, float(share) * full)]
            assert joint_caps(limits, tight, starts) == _bisected_caps(limits, tight)
        found = starts[body]
        for start in (1e-12, found * 1e-3, found * 1e3, 1e12):
            starts = {body: start}
            tight = [(body, 0.5 * full)]
            assert joint_caps(limits, tight, starts) == _bisected_caps(limits, tight)
