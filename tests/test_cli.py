"""The nso-sim command: dispatch, help, and one clear line for a bad value."""

from __future__ import annotations

import subprocess
import sys

import pytest

from app.cli import main


def run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "app.cli", *args], capture_output=True,
                          text=True, timeout=120)


def test_usage_lists_the_commands(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["--help"])
    assert exc.value.code == 0
    out = capsys.readouterr().out
    for name in ("serve", "bench", "protocol", "trials"):
        assert name in out


def test_unknown_command_is_refused(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["fly"])
    assert exc.value.code == 2
    assert "unknown command 'fly'" in capsys.readouterr().err


def test_bad_value_is_one_clear_line():
    result = run("bench", "control", "--scenario", "C", "--seconds", "0.2")
    assert result.returncode == 2
    assert result.stderr.strip() == ("nso-sim bench control: error: scenario must be one of "
                                     "('A', 'B'), got 'C'")
    assert "Traceback" not in result.stderr


def test_leaf_help():
    result = run("bench", "kinematics", "--help")
    assert result.returncode == 0 and "--json" in result.stdout
