"""The command line: help everywhere, both entry points, one-line usage errors."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from tests.conftest import run_cli


@pytest.mark.parametrize("command", [[], ["coupon"], ["calibrate"], ["profile"],
                                     ["profile", "show"], ["profile", "set"], ["slice"]])
def test_help_everywhere(command: list[str], capsys: pytest.CaptureFixture[str]) -> None:
    assert run_cli(*command, "--help") == 0
    assert "usage: tpslice" in capsys.readouterr().out


def test_console_script_and_module_both_run(tmp_path: Path) -> None:
    env = {**os.environ, "TPSLICE_CONFIG_DIR": str(tmp_path)}
    script = Path(sys.executable).with_name("tpslice")
    for command in ([str(script)], [sys.executable, "-m", "tpslice"]):
        done = subprocess.run([*command, "--version"], capture_output=True, text=True, env=env,
                              check=False)
        assert done.returncode == 0 and done.stdout.startswith("tpslice "), command


def test_unknown_command_is_one_line(capsys: pytest.CaptureFixture[str]) -> None:
    assert run_cli("cupon") == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "invalid choice: 'cupon'" in err[0]
