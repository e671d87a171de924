"""The README's and docs/'s Python examples run, and say what they print.

Every ``python`` block of ``README.md`` and ``docs/*.md`` is executed; the
README's are also checked against what their comments say. The README is a front
page: at most 250 lines, and every page it links exists.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parent.parent
README = ROOT / "README.md"
PAGES = sorted((ROOT / "docs").glob("*.md"))


def _blocks(path: Path = README) -> list[str]:
    return re.findall(r"```python\n(.*?)```", path.read_text(), flags=re.S)


def test_the_readme_has_its_examples():
    assert len(_blocks()) >= 4


def test_the_readme_is_a_front_page():
    assert len(README.read_text().splitlines()) <= 250


@pytest.mark.parametrize("path", [README, *PAGES], ids=lambda p: p.name)
def test_every_local_link_resolves(path: Path):
    """A link or image to a file of the repository names one that exists."""
    targets = re.findall(r"\]\(([^)#]+)(?:#[^)]*)?\)", path.read_text())
    local = [t for t in targets if "://" not in t]
    missing = [t for t in local if not (path.parent / t).exists()]
    assert not missing, missing


@pytest.mark.parametrize(
    ("path", "index"),
    [(p, i) for p in PAGES for i in range(len(_blocks(p)))],
    ids=lambda v: v.name if isinstance(v, Path) else str(v),
)
def test_every_docs_example_runs(path: Path, index: int):
    exec(_blocks(path)[index], {})


def test_the_core_example_gives_what_it_says():
    env: dict = {}
    exec(_blocks()[0], env)
    np.testing.assert_allclose(env["v"], [0.0, 0.0, 0.5], atol=1e-12)
    np.testing.assert_allclose(env["result"].velocity, [0.0, 0.0, -0.02], atol=1e-7)
    assert env["result"].active_labels == ("wall", "table", "joint 2")
    assert env["result"].certificate.accepted


def test_the_robot_example_gives_what_it_says():
    env: dict = {}
    exec(_blocks()[1], env)
    step = env["step"]
    np.testing.assert_allclose(step.velocity, [0.05, 0.002, -0.003], atol=2e-3)
    assert step.active == ("obstacle block @ j2s6s200_link_6",)
    assert 0.01 - 1e-3 <= step.min_clearance <= 0.012


def test_the_any_urdf_example_gives_what_it_says():
    env: dict = {}
    exec(_blocks(ROOT / "docs" / "arms.md")[0], env)
    arm = env["arm"]
    assert [c.name for c in arm.capsules][-2:] == ["wrist_3_link", "ee_link"]
    assert arm.nv == 3
    np.testing.assert_allclose(env["ur5"]().velocity_limits, [3.15] * 3 + [3.2] * 3)


def test_the_any_arm_example_gives_what_it_says():
    env: dict = {}
    exec(_blocks()[2], env)
    step, robot = env["step"], env["robot"]
    np.testing.assert_allclose(env["hand"], [0.307, 0.0, 0.487], atol=1e-3)
    np.testing.assert_allclose(step.velocity, [0.0, 0.07, 0.0], atol=2e-3)
    assert step.qdot.shape == (7,)
    assert np.all(np.abs(step.qdot) <= robot.velocity_limits)
    assert step.jacobian.shape == (3, 7)
    np.testing.assert_allclose(step.jacobian @ step.qdot, step.velocity, atol=1e-12)
    assert step.joint_rows.normals.shape[1] == 7
    assert any("wall" in label for label in step.active)
    assert step.min_clearance >= 0.01 - 5e-4


def test_the_own_urdf_recipe_gives_what_it_says():
    env: dict = {}
    exec(_blocks()[3], env)
    step, arm = env["step"], env["arm"]
    assert "link_eef" in env["frames"]
    assert env["sigma"].min() > 0.1
    assert arm.nv == 7 and arm.self_collision_pairs
    assert "obstacle table @ link7" in step.active
    assert step.status == "ok"
    np.testing.assert_allclose(step.velocity[:2], [0.0, 0.05], atol=2e-3)
    assert -0.02 < step.velocity[2] <= 0.0  # the 0.1 m/s push down is taken out
    assert step.min_clearance >= 0.01 - 5e-4


def test_the_moving_obstacle_example_gives_what_it_says():
    (block,) = [b for p in [README, *PAGES] for b in _blocks(p) if "scene=scene" in b]
    env: dict = {}
    exec(block, env)
    assert env["statuses"] == {"ok", "giving way"}
    assert 0.045 <= env["clearance"] <= 0.05
    robot, q = env["robot"], env["q"]
    moved = robot.kinematics(q).ee_position - robot.kinematics(robot.home).ee_position
    np.testing.assert_allclose(moved, [0.0, 0.1, 0.0], atol=0.01)


def test_the_point_cloud_example_gives_what_it_says():
    (block,) = [
        b
        for b in _blocks(ROOT / "docs" / "moving.md")
        if "from_depth" in b and "MovingClouds" not in b
    ]
    env: dict = {}
    exec(block, env)
    step = env["step"]
    np.testing.assert_allclose(step.velocity, [0.05, 0.0, 0.0], atol=5e-3)
    assert step.active == ("obstacle camera @ j2s6s200_link_6",)
    assert step.min_clearance >= 0.01 - 5e-4


EXPERIMENT = ROOT / "docs" / "experiment.md"


def _experiment_commands() -> list[str]:
    """Every ``qpslide experiment ...`` the README, then docs/experiment.md, show in
    backticks or a block."""
    commands = []
    for path in (README, EXPERIMENT):
        text = path.read_text()
        found = [
            (m.start(), m.group(1))
            for pattern in (
                r"`(qpslide experiment[^`]*)`",
                r"(?m)^ {4}.*?(qpslide experiment.*)$",
            )
            for m in re.finditer(pattern, text)
        ]
        commands += [" ".join(s.split()) for _, s in sorted(found)]
    return commands


def test_the_experiment_commands_are_accepted_as_written(tmp_path, monkeypatch):
    """Each parses and passes the checks made before any trial (exit status 2
    otherwise), the quick start's first command verbatim among them."""
    from qpslide import cli

    commands = _experiment_commands()
    assert commands[0] == "qpslide experiment"
    assert any("--replications" in c for c in commands)
    monkeypatch.chdir(tmp_path)
    parser = cli.build_parser()
    for command in commands:
        words = command.split()[1:]
        if "--help" in words:
            continue
        args = parser.parse_args(words)
        args.check(args)  # raises SystemExit on a mistake


def test_the_experiment_page_gives_the_replicated_claims():
    section = EXPERIMENT.read_text().split("## Sensitivity")[0]
    assert "qpslide experiment --replications 5" in section
    assert "qpslide experiment --sensitivity --replications 3" in section
    claims = re.findall(r"in (\d+)/(\d+) replications", section)
    assert len(claims) >= 5
    assert all(int(k) <= int(n) for k, n in claims)
    for paper in ("86.5", "46.4", "95.3", "48.3", "1.86", "1.97"):
        assert paper in section  # the paper's numbers beside ours


def test_the_moving_cloud_example_gives_what_it_says():
    (block,) = [b for b in _blocks(ROOT / "docs" / "moving.md") if "MovingClouds" in b]
    env: dict = {}
    exec(block, env)
    (velocity,) = env["estimate"].values()
    np.testing.assert_allclose(velocity, [0.0, 0.15, 0.0], atol=0.02)
    assert env["statuses"] == {"ok", "giving way"}
    robot, q = env["robot"], env["q"]
    moved = robot.kinematics(q).ee_position - robot.kinematics(robot.home).ee_position
    np.testing.assert_allclose(moved, [0.0, 0.1, 0.0], atol=0.015)
