"""Progress lines on stderr for steps that take more than a second."""

from __future__ import annotations

import sys
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from typing import TextIO


class Progress:
    """Announces slow steps on a stream (stderr by default).

    Parameters
    ----------
    verbosity
        0 quiet (nothing), 1 normal (steps still running after a second, then their time),
        2 verbose (every step with its time).
    stream
        Where to write.

    Attributes
    ----------
    failed_step
        The innermost step an exception left, with that exception (the CLI names the step
        when the exception turns out to be a bug), or None.
    """

    def __init__(self, verbosity: int = 1, stream: TextIO | None = None) -> None:
        self.verbosity = verbosity
        self.stream = stream if stream is not None else sys.stderr
        self.failed_step: tuple[str, BaseException] | None = None

    def step_that_raised(self, error: BaseException) -> str | None:
        """The name of the innermost step ``error`` came out of, if it came out of one."""
        if self.failed_step is not None and self.failed_step[1] is error:
            return self.failed_step[0]
        return None

    @contextmanager
    def step(self, name: str) -> Iterator[None]:
        """Time a step; announce it if it is still running after one second."""
        started = time.perf_counter()
        announced = threading.Event()

        def announce() -> None:
            announced.set()
            self._write(f"{name}…")

        timer = threading.Timer(1.0, announce) if self.verbosity >= 1 else None
        if self.verbosity >= 2:
            announce()
        elif timer is not None:
            timer.daemon = True
            timer.start()
        try:
            yield
        except BaseException as error:
            if self.failed_step is None or self.failed_step[1] is not error:
                self.failed_step = (name, error)
            raise
        finally:
            if timer is not None:
                timer.cancel()
            if announced.is_set():
                self._write(f"{name}: {time.perf_counter() - started:.1f} s")

    def _write(self, text: str) -> None:
        print(f"tpslice: {text}", file=self.stream, flush=True)
