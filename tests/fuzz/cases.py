"""The property every fuzz case checks, the time bound of one case, and shared strategies.

A case passes when tpslice accepts the input (exit 0, a valid result) or refuses it as a user
error (exit 2, every stderr line a ``tpslice: error:`` line naming the input, no file left
behind); a traceback, an internal-error line from the CLI's guard or a case running longer
than `CASE_SECONDS` fails it.
"""

from __future__ import annotations

import signal
import warnings
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any, TypeVar

import pytest
from hypothesis import settings
from hypothesis import strategies as st

from tests.conftest import run_cli
from tpslice.errors import TpsliceError

#: Longest one case may run, s (a hang fails the case instead of the whole run).
CASE_SECONDS = 20.0
T = TypeVar("T")


class CaseTimeout(BaseException):
    """A case ran over `CASE_SECONDS` (a BaseException, so no ``except Exception`` and not the
    CLI's guard can swallow it)."""


@contextmanager
def bounded(seconds: float = CASE_SECONDS) -> Iterator[None]:
    """Interrupt the block with `CaseTimeout` after ``seconds`` (SIGALRM, main thread)."""
    def expire(signum: int, frame: Any) -> None:
        raise CaseTimeout(f"the case ran over {seconds:g} s")

    previous = signal.signal(signal.SIGALRM, expire)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)


def _files(folder: Path) -> set[Path]:
    return set(folder.rglob("*"))


def check_cli(capsys: pytest.CaptureFixture[str], folder: Path, names: tuple[str, ...],
              *args: str, watch: bool = True, results: tuple[int, ...] = (0,)
              ) -> tuple[int, str]:
    """Run ``tpslice -q ARGS`` in-process and check the property; return its exit status and
    what it printed on stdout.

    Parameters
    ----------
    folder
        Where the case's input and output files are; with ``watch``, a refused input must
        leave it as it was.
    names
        Each error line must contain one of these (the input file, the option).
    results
        The exit statuses of a valid result (``verify``: 1 when a check fails).
    """
    before = _files(folder)
    capsys.readouterr()
    with bounded(), warnings.catch_warnings(record=True) as warned:
        warnings.simplefilter("always", RuntimeWarning)
        status = run_cli("-q", *args)
    captured = capsys.readouterr()
    assert "Traceback" not in captured.err and "internal error" not in captured.err, \
        captured.err
    # A warning would be one more line on a user's stderr.
    assert not [w for w in warned if issubclass(w.category, RuntimeWarning)], \
        [str(w.message) for w in warned]
    if status in results:
        return status, captured.out
    assert status == 2, (status, captured.err)
    lines = captured.err.splitlines()
    assert lines, "exit status 2 without a message"
    for line in lines:
        assert line.startswith("tpslice: error: "), line
        assert any(name in line for name in names), (line, names)
    if watch:
        assert _files(folder) == before, "a refused input left a file behind"
    return status, captured.out


def examples(share: float) -> int:
    """``share`` of the loaded profile's examples per test (for cases that are slow)."""
    return max(5, round(settings().max_examples * share))


def check_loader(load: Callable[..., T], *args: Any) -> T | None:
    """``load(*args)``'s result, or None when it raised a `TpsliceError` of one-line
    problems; any other exception fails the case."""
    with bounded():
        try:
            return load(*args)
        except TpsliceError as err:
            assert err.problems and all(isinstance(p, str) and p and "\n" not in p
                                        for p in err.problems), err.problems
            return None


#: Numbers as JSON may carry them: finite, NaN, ±inf, huge ints, bools (which are not numbers).
json_numbers = st.one_of(
    st.integers(-10, 10), st.integers(), st.sampled_from([10 ** 400, -10 ** 400, 2 ** 63]),
    st.floats(allow_nan=True, allow_infinity=True), st.booleans())
json_scalars = st.one_of(st.none(), json_numbers, st.text(max_size=50))
#: Any JSON value, shallow or nested.
json_values = st.recursive(json_scalars, lambda inner: st.one_of(
    st.lists(inner, max_size=5), st.dictionaries(st.text(max_size=10), inner, max_size=5)),
    max_leaves=20)
