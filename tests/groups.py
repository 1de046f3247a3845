"""xdist group names, one place for each: tests that share a main-job run share a worker
(``--dist loadgroup``), so the run is made once."""

from __future__ import annotations


def example_group(name: str) -> str:
    """The group of the tests that check the main job on ``examples/<name>``."""
    return f"example-{name}"


def fuzz_group(module: str) -> str:
    """The group of one fuzz module's tests (they share its module-scoped model and profiles)."""
    return f"fuzz-{module.rpartition('.')[2]}"
