"""The command line: mistakes answered in one line before any work, help, Ctrl-C.

The mistakes run ``python3 -m qpslide.cli`` as a user would (a subprocess, the
source tree on ``PYTHONPATH``, a fresh working folder); that no trial was started
shows as no table on stdout and nothing written anywhere.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest

import qpslide
from qpslide import cli

ROOT = Path(__file__).resolve().parents[1]


def run_cli(args, cwd, **kwargs):
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.run(
        [sys.executable, "-m", "qpslide.cli", *args],
        cwd=cwd,
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
        **kwargs,
    )


def listing(folder: Path) -> set[str]:
    return {str(p.relative_to(folder)) for p in folder.rglob("*")}


MISTAKES = {
    "out under /proc": (["experiment", "--out", "/proc/x"], "--out /proc/x"),
    "json under /proc": (["experiment", "--json", "/proc/x/r.json"], "--json"),
    "out is a file": (["experiment", "--out", "a_file"], "not a folder"),
    "out under a file": (["experiment", "--out", "a_file/figures"], "a_file"),
    "json is a folder": (["experiment", "--json", "a_folder"], "is a folder"),
    "negative seed": (["experiment", "--seed", "-5"], "--seed"),
    "seed too large": (["experiment", "--seed", str(2**40)], "--seed"),
    "condition twice": (
        ["experiment", "--condition", "stop", "--condition", "stop"],
        "--condition stop given more than once",
    ),
    "no replications": (["experiment", "--replications", "0"], "--replications"),
    "omit share above 1": (["experiment", "--omit-while-stuck", "1.5"], "[0, 1]"),
    "omit share not a number": (
        ["experiment", "--omit-while-stuck", "lots"],
        "--omit-while-stuck",
    ),
    **{
        f"sensitivity with {flag}": (
            ["experiment", "--sensitivity", flag, value],
            f"--sensitivity cannot honour {flag}",
        )
        for flag, value in (
            ("--condition", "stop"),
            ("--operator", "full"),
            ("--escape", "along"),
            ("--out", "figures"),
        )
    },
    "sensitivity with --view": (
        ["experiment", "--sensitivity", "--view"],
        "--sensitivity cannot honour --view",
    ),
    "view with replications": (
        ["experiment", "--view", "--replications", "2"],
        "--view replays one trial",
    ),
    "trials not a number": (["experiment", "--trials", "abc"], "whole number"),
    "no trials": (["experiment", "--trials", "0"], "--trials"),
    "unknown condition": (["experiment", "--condition", "fly"], "'fly'"),
    "unknown operator": (["experiment", "--operator", "tired"], "'tired'"),
    "unknown robot": (["experiment", "--robot", "ur5"], "'ur5'"),
    "robot without its task": (
        ["experiment", "--robot", "panda", "--task", "singularities"],
        "--task singularities",
    ),
    "robot with the moving task": (
        ["experiment", "--robot", "jaco6", "--task", "moving"],
        "--task moving",
    ),
    "robot with sensitivity": (
        ["experiment", "--robot", "jaco6", "--sensitivity"],
        "--sensitivity",
    ),
    "robot with view": (["experiment", "--robot", "panda", "--view"], "--view"),
    "unknown option": (["experiment", "--trails", "3"], "--trails"),
    "no command": ([], "COMMAND"),
    "unknown command": (["simulate"], "'simulate'"),
}


@pytest.mark.parametrize("case", MISTAKES, ids=list(MISTAKES))
def test_a_mistake_is_one_line_and_status_2_before_any_work(case, tmp_path):
    args, says = MISTAKES[case]
    if "/proc/x" in " ".join(args) and not Path("/proc").is_dir():
        pytest.skip("no /proc here")
    (tmp_path / "a_file").write_text("not a folder\n")
    (tmp_path / "a_folder").mkdir()
    before = listing(tmp_path)
    done = run_cli(args, tmp_path)
    assert done.returncode == 2, done.stderr
    lines = done.stderr.splitlines()
    assert len(lines) == 1, done.stderr
    assert lines[0].startswith("qpslide") and "error:" in lines[0]
    assert says in lines[0]
    assert "Traceback" not in done.stderr
    assert done.stdout == ""  # no table: no trial ran
    assert listing(tmp_path) == before  # no qpslide-out/, no probe left behind
    assert not Path("/proc/x").exists()


def test_the_checks_accept_missing_folders_and_create_nothing(tmp_path):
    parser = cli.build_parser()
    args = parser.parse_args(
        [
            "experiment",
            "--out",
            str(tmp_path / "a" / "b"),
            "--json",
            str(tmp_path / "c" / "r.json"),
        ]
    )
    args.check(args)  # would exit with status 2 on a mistake
    assert list(tmp_path.iterdir()) == []


def test_help_describes_every_command_without_markup(tmp_path):
    done = run_cli(["--help"], tmp_path)
    assert done.returncode == 0
    text = done.stdout
    commands = cli.build_parser()._subparsers._group_actions[0].choices  # type: ignore[union-attr]
    assert set(commands) >= {"experiment", "demo", "solvers"}
    for name, parser in commands.items():
        line = next(x for x in text.splitlines() if x.strip().startswith(name))
        assert len(line.split()) > 2, f"{name} has no description in --help"
        assert parser.description, f"'{name} --help' has no description"
    assert "``" not in text and ":mod:" not in text and ":func:" not in text


def test_experiment_help_shows_the_defaults(tmp_path):
    done = run_cli(["experiment", "--help"], tmp_path)
    assert done.returncode == 0
    text = " ".join(done.stdout.split())
    for default in (
        "(default: 13)",
        "(default: 1)",
        "(default: 0)",
        "(default: mixed)",
        "(default: all)",
        "(default: qpslide-out)",
    ):
        assert default in text
    assert "simulated" in text and "not of people" in text
    assert "``" not in text


def test_version(tmp_path):
    done = run_cli(["--version"], tmp_path)
    assert done.returncode == 0
    assert done.stdout.strip() == f"qpslide {qpslide.__version__}"


def test_help_and_mistakes_do_not_load_the_robot_stack(tmp_path):
    """What makes them answer at once: no Pinocchio, coal or experiment import."""
    code = """
import sys
from qpslide.cli import main
for argv in (["--help"], ["experiment", "--help"], ["experiment", "--seed", "-1"]):
    try:
        main(argv)
    except SystemExit:
        pass
heavy = ("pinocchio", "coal", "qpslide.experiment.runner")
print("HEAVY", [m for m in heavy if m in sys.modules])
"""
    done = subprocess.run(
        [sys.executable, "-c", code],
        cwd=tmp_path,
        env={**os.environ, "PYTHONPATH": str(ROOT)},
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert "HEAVY []" in done.stdout, done.stdout + done.stderr


def test_demo_is_self_contained(capsys):
    assert cli.main(["demo"]) == 0
    out = capsys.readouterr().out
    assert "NOTES" not in out
    assert "Fig. 4" in out and "paper's sum" in out


def test_ctrl_c_is_one_line_and_status_130(tmp_path):
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    out = tmp_path / "figures"
    with subprocess.Popen(
        [
            sys.executable,
            "-m",
            "qpslide.cli",
            "experiment",
            "--trials",
            "1",
            "--out",
            str(out),
        ],
        cwd=tmp_path,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
    ) as proc:
        seen = b""
        while b"]" not in seen:  # the progress bar: the first trial is done
            byte = proc.stderr.read(1)
            assert byte, "the experiment ended before it could be interrupted"
            seen += byte
        proc.send_signal(signal.SIGINT)
        stdout, stderr = proc.communicate(timeout=120)
    text = (seen + stderr).decode()
    assert proc.returncode == 130, text
    assert "Traceback" not in text and "KeyboardInterrupt" not in text
    assert text.rstrip().endswith("qpslide: interrupted")
    assert stdout == b""
    assert not out.exists()  # nothing written


def test_a_failure_while_working_is_one_line_and_status_1(
    tmp_path, monkeypatch, capsys
):
    from qpslide.experiment import runner

    def fails(**kwargs):
        raise qpslide.SolverFailedError("osqp", "it had a bad day")

    monkeypatch.setattr(runner, "run_experiment", fails)
    assert cli.main(["experiment", "--quiet", "--out", str(tmp_path)]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("qpslide: error: ")
    assert "osqp" in err


def test_a_closed_stdout_ends_quietly(tmp_path):
    """``qpslide demo | head -1``: no error message, no traceback."""
    with subprocess.Popen(
        [sys.executable, "-m", "qpslide.cli", "demo"],
        cwd=tmp_path,
        env={**os.environ, "PYTHONPATH": str(ROOT)},
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        bufsize=0,
    ) as proc:
        proc.stdout.close()  # the reader is gone before the demo prints
        stderr = proc.stderr.read()
        proc.wait(timeout=120)
    assert stderr == b"", stderr.decode()
    assert proc.returncode == 1


def test_every_public_name_resolves_lazily():
    """qpslide imports its modules on first use: every name of __all__ must map."""
    assert set(qpslide.__all__) == {*qpslide._EXPORTS, "__version__"}
    for name in qpslide.__all__:
        assert getattr(qpslide, name) is not None
    with pytest.raises(AttributeError, match="no_such_name"):
        qpslide.no_such_name  # noqa: B018
