"""Sharing: scenes and robots between controllers and threads, controllers not.

A :class:`~qpslide.Scene` and a :class:`~qpslide.Robot` may be shared by any
number of controllers, on one thread or many: every controller must then give,
bit for bit, what it gives with a scene and a robot of its own. A controller
keeps state between ticks (its proximity state): stepping one from two threads
at once raises :class:`~qpslide.errors.ConcurrentUseError`.
"""

from __future__ import annotations

import sys
import threading

import numpy as np
import pytest

from qpslide import Box, HalfSpaceZone, Scene, SlidingController, Sphere
from qpslide.errors import ConcurrentUseError, InvalidInputError, QPSlideError
from qpslide.limitations import Rows
from qpslide.proximity import ProximityState, segment_proximities
from qpslide.robots import jaco3

DT = 0.01
ITEMS = (
    Box(center=(0.2, -0.6, 0.25), size=(0.2, 0.3, 0.4), name="block"),
    Box(center=(0, -0.95, 0.7), size=(2, 0.5, 2), name="wall"),
    Sphere(center=(-0.1, -0.45, 0.55), radius=0.05, name="ball"),
    HalfSpaceZone(point=(0, 0, 0.05), normal=(0, 0, 1), name="table"),
)
#: Two arms' runs: start angles and user velocity [m/s]. The second starts
#: 0.3 rad away in joint 1 (its links tens of cm from the first's), so a
#: proximity cache shared by the two would be renewed at every tick.
RUNS = (
    ((0.0, np.pi, np.pi / 2), (0.05, 0.0, -0.1)),
    ((0.3, np.pi + 0.02, np.pi / 2 - 0.03), (-0.05, -0.03, -0.1)),
    ((-0.2, np.pi - 0.05, np.pi / 2 + 0.1), (0.0, 0.05, -0.08)),
)


def controller(robot, scene):
    return SlidingController(
        robot, scene, activation="damper", ignore=[("j2s6s200_link_base", "*")]
    )


def signature(step):
    """Everything a tick decided, as exact values (floats compared bit for bit)."""
    return (
        step.qdot.tobytes(),
        step.velocity.tobytes(),
        step.active,
        step.min_clearance,
        tuple(
            (p.link, p.other, p.kind, p.distance, p.coordinates)
            for p in step.proximities
        ),
    )


def alone(run, steps):
    """A run with its own robot and scene: configurations and tick signatures."""
    robot = jaco3()
    ctrl = controller(robot, Scene(ITEMS))
    angles, v = RUNS[run]
    q, qs, out = robot.configuration(np.array(angles)), [], []
    for _ in range(steps):
        step = ctrl.step(q, v, DT)
        qs.append(q)
        out.append(signature(step))
        q = robot.integrate(q, step.qdot, DT)
    return qs, out, ctrl._proximity.tracker.epoch


@pytest.fixture(scope="module")
def references():
    return [alone(run, 200) for run in range(len(RUNS))]


def test_controllers_sharing_a_scene_and_robot_alternately_give_their_own_ticks(
    references,
):
    """One thread, three closed loops stepped in turn on one scene and robot."""
    robot, scene = jaco3(), Scene(ITEMS)
    ctrls = [controller(robot, scene) for _ in RUNS]
    qs = [robot.configuration(np.array(angles)) for angles, _ in RUNS]
    near = 0
    for k in range(len(references[0][1])):
        for i, ctrl in enumerate(ctrls):
            step = ctrl.step(qs[i], RUNS[i][1], DT)
            assert signature(step) == references[i][1][k], (i, k)
            near += len(step.proximities)
            qs[i] = robot.integrate(qs[i], step.qdot, DT)
    assert near > 100  # limitations were met on the way
    # each controller's temporal culling saw its own arm only: it renewed its
    # references exactly as often as alone (a cache shared by the three arms
    # would be renewed at nearly every tick)
    assert [c._proximity.tracker.epoch for c in ctrls] == [r[2] for r in references]


@pytest.mark.parametrize("share_robot", [True, False])
def test_controllers_sharing_a_scene_on_threads_give_their_own_ticks(
    references, share_robot
):
    """Three threads step their controllers at once on one scene (and robot),
    each fed the configurations of its run alone; thread switches are forced
    every microsecond so that the ticks interleave finely. Every tick must be
    the one of the controller alone, bit for bit."""
    robot, scene = jaco3(), Scene(ITEMS)
    ctrls = [controller(robot if share_robot else jaco3(), scene) for _ in RUNS]
    start = threading.Barrier(len(RUNS))
    outs: list[list] = [[] for _ in RUNS]

    def work(i):
        start.wait()
        try:
            for q in references[i][0]:
                outs[i].append(signature(ctrls[i].step(q, RUNS[i][1], DT)))
        except Exception as error:  # reported below, with the thread
            outs[i].append(error)

    interval = sys.getswitchinterval()
    sys.setswitchinterval(1e-6)
    try:
        for _ in range(2):
            for out in outs:
                out.clear()
            threads = [
                threading.Thread(target=work, args=(i,)) for i in range(len(RUNS))
            ]
            for t in threads:
                t.start()
            for t in threads:
                t.join()
            for i, out in enumerate(outs):
                wrong = [k for k, s in enumerate(out) if s != references[i][1][k]]
                assert not wrong, (
                    f"thread {i}: {len(wrong)} wrong ticks: {out[wrong[0]]!r:.300}"
                )
    finally:
        sys.setswitchinterval(interval)


class Gate:
    """A limitation that holds the tick inside ``step`` until released."""

    def __init__(self):
        self.inside, self.release = threading.Event(), threading.Event()

    def rows(self, tick):
        self.inside.set()
        if not self.release.wait(timeout=10):
            raise RuntimeError("the test never released the gate")
        return Rows.empty()


def test_one_controller_on_two_threads_raises_a_clear_error():
    robot = jaco3()
    gate = Gate()
    ctrl = SlidingController(robot, Scene(ITEMS), extra=[gate])
    first: list = []
    thread = threading.Thread(
        target=lambda: first.append(ctrl.step(robot.home, [0.0, 0.0, -0.05], DT))
    )
    thread.start()
    try:
        assert gate.inside.wait(timeout=10)
        with pytest.raises(ConcurrentUseError, match="one controller per thread") as e:
            ctrl.step(robot.home, [0.0, 0.0, -0.05], DT)
        assert isinstance(e.value, QPSlideError)
        assert e.value.what == "SlidingController"
    finally:
        gate.release.set()
        thread.join()
    assert len(first) == 1  # the first thread's tick was not disturbed
    # once the first tick is over, the controller takes the next one
    again = ctrl.step(robot.home, [0.0, 0.0, -0.05], DT)
    np.testing.assert_array_equal(again.qdot, first[0].qdot)


def test_a_proximity_state_in_use_is_refused_not_mixed():
    robot, scene = jaco3(), Scene(ITEMS)
    state = ProximityState(scene)
    ks = robot.kinematics(robot.home)
    args = (ks.capsule_names, ks.segments, ks.capsule_radii, scene, 0.05)
    assert state._lock.acquire()  # as if another thread were inside a call
    try:
        with pytest.raises(ConcurrentUseError, match="own controller"):
            segment_proximities(*args, state=state)
    finally:
        state._lock.release()
    fields = [
        [(p.link, p.other, p.kind, p.distance, p.coordinates) for p in records]
        for records in (
            segment_proximities(*args, state=state),
            segment_proximities(*args),
        )
    ]
    assert fields[0] == fields[1] and fields[0]


def test_a_proximity_state_follows_the_scene_it_is_given():
    robot = jaco3()
    ks = robot.kinematics(robot.home)
    state = ProximityState(Scene(ITEMS))
    args = (ks.capsule_names, ks.segments, ks.capsule_radii)
    segment_proximities(*args, Scene(ITEMS), 0.05, state=state)
    other = Scene(ITEMS)
    given = segment_proximities(*args, other, 0.05, state=state)
    assert state.scene is other
    fresh = segment_proximities(*args, other, 0.05)
    assert [(p.other, p.distance) for p in given] == [
        (p.other, p.distance) for p in fresh
    ]
    with pytest.raises(InvalidInputError, match="state"):
        segment_proximities(*args, other, 0.05, state="state")
    with pytest.raises(InvalidInputError, match="scene"):
        ProximityState(ITEMS)


def test_the_scene_cache_is_never_written():
    from qpslide.proximity.scene_cache import _cache

    cache = _cache(Scene(ITEMS))
    with pytest.raises(AttributeError, match="never written"):
        cache.placements = ()
    assert not cache.centers.flags.writeable


@pytest.mark.parametrize("solver", ["osqp", "proxqp"])
def test_qp_workspaces_are_not_shared_between_threads(solver):
    """Threads solving problems of one shape at once, with no fallback: a
    workspace updated by one thread while another solves would give answers
    the certificate rejects (SolverFailedError) or mixed ones."""
    import qpslide

    pytest.importorskip("proxsuite" if solver == "proxqp" else solver)
    rng = np.random.default_rng(5)
    problems = [
        (qpslide.HalfSpaces(rng.normal(size=(3, 3)), np.zeros(3)), rng.normal(size=3))
        for _ in range(4)
    ]
    exact = [qpslide.solve(p, v).velocity for p, v in problems]
    start = threading.Barrier(len(problems))
    errors: list = []

    def work(i):
        problem, v = problems[i]
        start.wait()
        for _ in range(150):
            try:
                result = qpslide.solve(
                    problem, v, method="qp", solver=solver, fallback=False
                )
            except QPSlideError as error:
                errors.append((i, error))
                return
            if not np.allclose(result.velocity, exact[i], rtol=0, atol=1e-7):
                errors.append((i, result.velocity))
                return

    interval = sys.getswitchinterval()
    sys.setswitchinterval(1e-6)
    try:
        threads = [
            threading.Thread(target=work, args=(i,)) for i in range(len(problems))
        ]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
    finally:
        sys.setswitchinterval(interval)
    assert not errors, errors[:2]
