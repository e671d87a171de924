"""The README's Python examples run, and say what they print."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

README = Path(__file__).resolve().parent.parent / "README.md"


def _blocks() -> list[str]:
    return re.findall(r"```python\n(.*?)```", README.read_text(), flags=re.S)


def test_the_readme_has_its_examples():
    assert len(_blocks()) >= 2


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
    exec(_blocks()[2], env)
    arm = env["arm"]
    assert [c.name for c in arm.capsules][-2:] == ["wrist_3_link", "ee_link"]
    assert arm.nv == 3
    np.testing.assert_allclose(env["ur5"]().velocity_limits, [3.15] * 3 + [3.2] * 3)


def test_the_any_arm_example_gives_what_it_says():
    env: dict = {}
    exec(_blocks()[3], env)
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


def _experiment_commands() -> list[str]:
    """Every ``qpslide experiment ...`` the README shows in backticks or a block."""
    text = README.read_text()
    found = [
        (m.start(), m.group(1))
        for pattern in (
            r"`(qpslide experiment[^`]*)`",
            r"(?m)^ {4}.*?(qpslide experiment.*)$",
        )
        for m in re.finditer(pattern, text)
    ]
    return [" ".join(s.split()) for _, s in sorted(found)]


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


def test_the_experiment_section_gives_the_replicated_claims():
    section = README.read_text().split("## The simulated experiment")[1]
    section = section.split("\n## ")[0]
    assert "qpslide experiment --replications 5" in section
    assert "qpslide experiment --sensitivity --replications 3" in section
    claims = re.findall(r"in (\d+)/(\d+) replications", section)
    assert len(claims) >= 5
    assert all(int(k) <= int(n) for k, n in claims)
    for paper in ("86.5", "46.4", "95.3", "48.3", "1.86", "1.97"):
        assert paper in section  # the paper's numbers beside ours
