"""No tick raises on valid input, on six arms, position and pose tasks.

"Valid": any configuration within the joint limits, two to five boxes and
spheres around the arm, any command (zero, within ``max_speed`` and 20 times
beyond it), any tick in (0, 0.05] s, closed loops of 50 ticks from fresh
starts (:mod:`random_ticks`). Every tick also obeys the safe rule (no violated
limitation goes deeper) and the joint limits. A tick no route certifies ends
"stopped" or "recovering" instead of raising: the default run counts a few
hundred ticks per arm and task, ``-m slow`` 10,000.
"""

from __future__ import annotations

import pytest
from random_ticks import CASES, load, run

_ROBOTS: dict = {}


def _robot(name):
    if name not in _ROBOTS:
        _ROBOTS[name] = load(name)
    return _ROBOTS[name]


@pytest.mark.parametrize(("name", "task"), CASES)
def test_random_valid_ticks_never_raise(name, task):
    counts = run(name, task, ticks=200, seed=19, robot=_robot(name))
    assert sum(counts.values()) == 200
    assert set(counts) <= {"ok", "slowed", "recovering", "held", "stopped"}


@pytest.mark.slow
@pytest.mark.parametrize(("name", "task"), CASES)
def test_ten_thousand_random_valid_ticks_never_raise(name, task):
    counts = run(name, task, ticks=10_000, seed=2026, robot=_robot(name))
    print(f"{name} {task}: {dict(counts)}")  # the held count, with -s
    assert sum(counts.values()) == 10_000
