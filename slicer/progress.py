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
    """

    def __init__(self, verbosity: int = 1, stream: TextIO | None = None) -> None:
        self.verbosity = verbosity
        self.stream = stream if stream is not None else sys.stderr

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
        finally:
            if timer is not None:
                timer.cancel()
            if announced.is_set():
                self._write(f"{name}: {time.perf_counter() - started:.1f} s")

    def _write(self, text: str) -> None:
        print(f"tpslice: {text}", file=self.stream, flush=True)
