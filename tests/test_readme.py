"""The README's two commands are the ones CI and newcomers run."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _code_lines() -> list[str]:
    text = (ROOT / "README.md").read_text()
    blocks = re.findall(r"```\n(.*?)```", text, flags=re.S)
    return [block.strip() for block in blocks[:2]]


def test_readme_starts_with_the_main_job_and_the_tests() -> None:
    main_job, tests = _code_lines()
    assert "tpslice examples/keypad-4/model.stl examples/keypad-4/points.json -o" in main_job
    assert main_job.startswith("python3 -m venv .venv")
    assert "pytest" in tests


def test_ci_runs_the_readme_test_command() -> None:
    _, tests = _code_lines()
    assert f'test_command="{tests}"' in (ROOT / ".ci" / "run").read_text()
