"""The shipped profiles the tests use, loaded on first use and then kept.

Call these inside tests or fixtures, never at import time: the autouse fixtures of
``tests/conftest.py`` point the user config directory at an empty folder only once tests run.
A test that edits its config directory loads its profiles itself.
"""

from __future__ import annotations

import functools

from tpslice.electrical.design import DesignParams
from tpslice.model.trace_geometry import TraceGeometry
from tpslice.profiles import Profile, load_profile


@functools.cache
def printer() -> Profile:
    """The Snapmaker J1S printer profile."""
    return load_profile("snapmaker-j1s", "printer")


@functools.cache
def trace() -> Profile:
    """The conductive material profile (Protopasta CDP)."""
    return load_profile("protopasta-cdp", "material")


@functools.cache
def board() -> Profile:
    """The Arduino Uno R4 board profile."""
    return load_profile("arduino-uno-r4", "board")


@functools.cache
def params() -> DesignParams:
    """The electrical design's parameters from the shipped board."""
    return DesignParams.from_board(board())


@functools.cache
def geometry() -> TraceGeometry:
    """Trace sizes from the shipped printer and conductive material."""
    return TraceGeometry.from_profiles(printer(), trace())
