"""Shared fixtures: an isolated config directory and coupon files made once per session; the
Hypothesis profiles."""

from __future__ import annotations

import contextlib
import io
import os
from collections.abc import Iterator
from datetime import timedelta
from pathlib import Path

import pytest
from hypothesis import HealthCheck, settings

from tests.parse import parse_gcode
from tpslice.cli import main
from tpslice.gcode.reader import ParsedGcode
from tpslice.parallel import JOBS_VARIABLE, available_jobs

SMALL_COUPONS = ["--horizontal", "20,30", "--vertical", "2,3", "--samples", "2",
                 "--serpentine-samples", "0"]

# "ci" (the default) bounds the examples so that tests/fuzz runs in under two minutes on one
# core; "long" (pytest --hypothesis-profile=long) tries many more. The fuzz cases reuse the
# test's capsys and tmp_path across examples on purpose (each case clears what it reads).
settings.register_profile(
    "ci", max_examples=100, deadline=timedelta(seconds=10), derandomize=True,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
settings.register_profile("long", settings.get_profile("ci"), max_examples=1000,
                          derandomize=False)
settings.load_profile("ci")


@pytest.fixture(autouse=True, scope="session")
def isolated_session_config(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Path]:
    """An empty user config directory for the whole session, so session- and module-scoped
    fixtures (set up before any test's own `isolated_config`) are isolated too.

    The slicer's own workers share the CPUs with the other test workers: each test worker
    gets its share (forking more workers than CPUs only adds their start and their results'
    way back)."""
    with pytest.MonkeyPatch.context() as patch:
        config = tmp_path_factory.mktemp("session-config")
        patch.setenv("TPSLICE_CONFIG_DIR", str(config))
        if JOBS_VARIABLE not in os.environ:
            test_workers = int(os.environ.get("PYTEST_XDIST_WORKER_COUNT", "1"))
            patch.setenv(JOBS_VARIABLE, str(max(1, available_jobs() // test_workers)))
        yield config


@pytest.fixture(autouse=True)
def isolated_config(tmp_path_factory: pytest.TempPathFactory, monkeypatch: pytest.MonkeyPatch
                    ) -> Path:
    """Every test gets its own empty user config directory."""
    config = tmp_path_factory.mktemp("config")
    monkeypatch.setenv("TPSLICE_CONFIG_DIR", str(config))
    return config


def run_cli(*args: str) -> int:
    """Run the CLI in-process and return its exit status."""
    try:
        return main(list(args))
    except SystemExit as exit_:  # argparse exits for --help and usage errors
        return int(exit_.code or 0)


def _coupons(factory: pytest.TempPathFactory, name: str, *options: str
             ) -> tuple[Path, ParsedGcode]:
    """The coupon G-code, parsed; its CSV and its ``--json`` summary (``.json``) beside it."""
    folder = factory.mktemp(name)
    out = folder / f"{name}.gcode"
    with pytest.MonkeyPatch.context() as patch:
        patch.setenv("TPSLICE_CONFIG_DIR", str(folder / "config"))
        summary = io.StringIO()
        with contextlib.redirect_stdout(summary):
            assert run_cli("-q", "coupon", "-o", str(out), "--json", *options) == 0
    out.with_suffix(".json").write_text(summary.getvalue())
    return out, parse_gcode(out.read_text())


@pytest.fixture(scope="session")
def default_coupons(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, ParsedGcode]:
    """The default coupon file (4 horizontal and 4 vertical lengths, 3 samples), parsed."""
    return _coupons(tmp_path_factory, "coupons")


@pytest.fixture(scope="session")
def small_coupons(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, ParsedGcode]:
    """A quick coupon file: two lengths of each kind, two samples."""
    return _coupons(tmp_path_factory, "small", *SMALL_COUPONS)


class MainJobs:
    """Main-command runs made once per test session and shared by the modules that check
    them (a run takes tens of seconds)."""

    def __init__(self, factory: pytest.TempPathFactory) -> None:
        self.factory = factory
        self.done: dict[tuple[str, str, str | None], Path] = {}

    def gcode(self, model: Path, points: Path, wiring: str | None = None) -> Path:
        """The G-code of ``tpslice MODEL POINTS -o out.gcode [--wiring W]`` (its report is
        ``out.json`` beside it)."""
        key = (str(model), str(points), wiring)
        if key not in self.done:
            out = self.factory.mktemp("job") / "out.gcode"
            args = [str(model), str(points), "-o", str(out), "-q"]
            if wiring:
                args += ["--wiring", wiring]
            with pytest.MonkeyPatch.context() as patch:
                patch.setenv("TPSLICE_CONFIG_DIR", str(out.parent / "config"))
                assert run_cli(*args) == 0
            self.done[key] = out
        return self.done[key]


@pytest.fixture(scope="session")
def main_jobs(tmp_path_factory: pytest.TempPathFactory) -> MainJobs:
    """Shared main-command runs."""
    return MainJobs(tmp_path_factory)
