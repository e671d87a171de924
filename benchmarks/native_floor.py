"""The native floor of a control tick: its Pinocchio and coal calls alone.

A closed-loop run of the controller records, tick by tick, its configuration and
every coal distance call its proximity step makes (the functor, the capsule's
placement, the obstacle's, the request). :func:`time_floor` replays them from
Python in a loop: ``pin.computeJointJacobians`` (the one Pinocchio pass of a
tick) and those coal calls, nothing else. What ``step()`` costs above it is
Python: moving data in and out of the native libraries, the tick's arithmetic,
the library's checks and records. Only serves the benchmark.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from typing import Any, ClassVar

import coal
import numpy as np
import pinocchio as pin

import qpslide
from qpslide.proximity.scene_cache import _CACHES

#: One recorded tick: ``(q, [(recorder, capsule placement, obstacle placement,
#: request), ...])``, the recorder holding the functor and its geometries.
Tick = tuple[np.ndarray, list[tuple[Any, Any, Any, Any]]]


class _Recording:
    """``coal.ComputeDistance`` that records each call (for the recording run)."""

    calls: ClassVar[list[tuple[Any, Any, Any, Any]]] = []

    def __init__(self, a: Any, b: Any) -> None:
        # the functor points at both geometries: keep them alive with it (the
        # capsule's is reshaped in place to its link's, the same every tick)
        self.geometries = (a, b)
        self.functor = _REAL(a, b)

    def __call__(self, tf: Any, placement: Any, request: Any, result: Any) -> Any:
        type(self).calls.append((self, coal.Transform3s(tf), placement, request))
        return self.functor(tf, placement, request, result)


_REAL = coal.ComputeDistance


def record(
    robot: qpslide.Robot,
    obstacles: Sequence[Any],
    configurations: Sequence[np.ndarray],
    v: np.ndarray,
    dt: float,
) -> list[Tick]:
    """The native calls of each tick of ``step()`` over ``configurations``.

    The controller runs on a scene of its own, whose proximity cache is dropped
    afterwards (its functors record).
    """
    scene = qpslide.Scene(list(obstacles))
    ctrl = qpslide.SlidingController(robot, scene)
    out: list[Tick] = []
    coal.ComputeDistance = _Recording  # type: ignore[misc]
    try:
        for q in configurations:
            _Recording.calls = []
            ctrl.step(q, v, dt)
            out.append((np.array(q), _Recording.calls))
    finally:
        coal.ComputeDistance = _REAL  # type: ignore[misc]
        _Recording.calls = []
        _CACHES.pop(scene, None)
    return out


def replay(robot: qpslide.Robot, tick: Tick, result: Any) -> None:
    """One tick's native calls: the Pinocchio pass, then its coal queries."""
    q, calls = tick
    pin.computeJointJacobians(robot.model, robot.data, q)
    for recorder, tf, placement, request in calls:
        result.clear()
        recorder.functor(tf, placement, request, result)


def time_floor(
    robot: qpslide.Robot, ticks: Sequence[Tick], repeats: int
) -> tuple[list[float], float]:
    """Per-tick times [us] of :func:`replay`, and the mean coal calls a tick."""
    result = coal.DistanceResult()
    clock, times = time.perf_counter, []
    for _ in range(repeats):
        for tick in ticks:
            t = clock()
            replay(robot, tick, result)
            times.append((clock() - t) * 1e6)
    calls = float(np.mean([len(c) for _, c in ticks])) if ticks else 0.0
    return times, calls
