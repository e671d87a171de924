"""Random valid ticks: any start within the limits, obstacles around, any command.

Shared by tests/test_random_ticks.py (a few hundred ticks per arm by default,
10,000 per arm and task under ``-m slow``); ``python3 tests/random_ticks.py``
prints how many ticks of each arm ended "held" / "stopped" / "recovering".
"""

from __future__ import annotations

import math
import sys
from collections import Counter

import numpy as np

import qpslide
from qpslide.controller.tick_input import MIN_DT
from qpslide.robots import example_robot_data

#: (factory or (URDF under example-robot-data, end-effector frame), tasks).
ARMS = {
    "jaco3": (qpslide.robots.jaco3, ("position",)),
    "jaco6": (qpslide.robots.jaco6, ("position", "pose")),
    "ur5": (qpslide.robots.ur5, ("position", "pose")),
    "panda": (qpslide.robots.panda, ("position", "pose")),
    "ur10": (
        ("example-robot-data/robots/ur_description/urdf/ur10_robot.urdf", "tool0"),
        ("position", "pose"),
    ),
    "xarm7": (
        ("example-robot-data/robots/xarm_description/urdf/xarm7.urdf", "link_eef"),
        ("position", "pose"),
    ),
}
CASES = [(name, task) for name, (_, tasks) in ARMS.items() for task in tasks]
#: Ticks of one closed loop before a new start.
EPISODE = 50


def load(name: str) -> qpslide.Robot:
    source = ARMS[name][0]
    if callable(source):
        return source()
    relative, frame = source
    urdf, share = example_robot_data(relative)
    return qpslide.load_robot(urdf, end_effector_frame=frame, package_dirs=[share])


def random_angles(robot: qpslide.Robot, rng: np.random.Generator) -> np.ndarray:
    """Uniform within the limits (continuous joints: in (-pi, pi])."""
    lo, hi = robot.lower, robot.upper
    angles = rng.uniform(-math.pi, math.pi, robot.nv)
    bounded = np.isfinite(lo) & np.isfinite(hi)
    angles[bounded] = rng.uniform(lo[bounded], hi[bounded])
    return angles


def random_scene(robot: qpslide.Robot, rng: np.random.Generator) -> qpslide.Scene:
    """Two to five boxes and spheres 0.25-0.9 m from the base, any height."""
    items = []
    for _ in range(int(rng.integers(2, 6))):
        direction = rng.normal(size=3)
        center = direction / np.linalg.norm(direction) * rng.uniform(0.25, 0.9)
        if rng.random() < 0.5:
            items.append(qpslide.Sphere(center, float(rng.uniform(0.03, 0.15))))
        else:
            items.append(qpslide.Box(center, rng.uniform(0.05, 0.3, 3)))
    return qpslide.Scene(items)


def random_command(k: int, max_speed: float, rng: np.random.Generator) -> np.ndarray:
    """A direction times 0 to 20 max_speed (within and beyond it)."""
    v = rng.normal(size=k)
    return v / np.linalg.norm(v) * max_speed * rng.choice([0.0, 0.3, 0.9, 1.5, 20.0])


def deeper(step: qpslide.ControllerStep, rtol: float) -> int:
    r"""The first violated row of the step that its qdot makes worse, or -1.

    Beyond ``rtol`` of :math:`\|g_i\| \max(\|\dot q\|, s)`, ``s`` the
    solver's scale (the rows' own rounding), computed here from the step's
    rows independently of :mod:`qpslide.safe_answer`.
    """
    rows = step.joint_rows
    scale = max(float(np.linalg.norm(step.qdot)), getattr(step.result, "scale", 0.0))
    for i in np.flatnonzero(rows.offsets > 0.0):
        g = rows.normals[i]
        if not g @ step.qdot >= -rtol * scale * float(np.linalg.norm(g)):
            return int(i)
    return -1


def run(name: str, task: str, ticks: int, seed: int, robot=None) -> Counter:
    """``ticks`` closed-loop ticks; the statuses counted. Any exception escapes.

    Every tick is also held to the safe rule (nothing violated goes deeper, on
    the tick's own rows) and to the joint limits.
    """
    robot = robot if robot is not None else load(name)
    rng = np.random.default_rng(seed)
    k = 3 if task == "position" else 6
    lo, hi = robot.lower, robot.upper
    statuses: Counter = Counter()
    done = 0
    while done < ticks:
        ctrl = qpslide.SlidingController(robot, random_scene(robot, rng), task=task)
        q = robot.configuration(random_angles(robot, rng))
        dt = float(rng.uniform(MIN_DT, 0.05))
        v = random_command(k, ctrl.max_speed, rng)
        for _ in range(min(EPISODE, ticks - done)):
            theta = robot.angles(q)
            step = ctrl.step(q, v, dt)
            statuses[step.status] += 1
            row = deeper(step, 1e-9)
            assert row < 0, (name, task, step.joint_rows.labels[row], step.reason)
            q = robot.integrate(q, step.qdot, dt)
            after = robot.angles(q)
            bounded = np.isfinite(lo)
            floor = np.minimum(theta, lo) - 1.001e-9
            ceiling = np.maximum(theta, hi) + 1.001e-9
            assert np.all(after[bounded] >= floor[bounded]), (name, task)
            assert np.all(after[bounded] <= ceiling[bounded]), (name, task)
            done += 1
            if rng.random() < 0.1:
                v = random_command(k, ctrl.max_speed, rng)
                dt = float(rng.uniform(MIN_DT, 0.05))
    return statuses


if __name__ == "__main__":
    ticks = int(sys.argv[1]) if len(sys.argv) > 1 else 10_000
    for name, task in CASES:
        counts = run(name, task, ticks, seed=2026)
        print(f"{name:6s} {task:8s} {dict(counts)}", flush=True)
