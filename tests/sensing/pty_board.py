"""A simulated tpsense board on a pseudo-terminal, for tests that go through a real tty.

The port path is a symlink to the pty's slave, so the board can be unplugged (the pty closed,
the link removed) and plugged in again at the same path, as a USB board comes back.
"""

from __future__ import annotations

import contextlib
import os
import select
import threading
import time
import tty
from pathlib import Path

from tpslice.sensing.simulator import SimulatedBoard


class PtyBoard:
    """Runs ``board`` on a pty until `stop`."""

    def __init__(self, folder: Path, board: SimulatedBoard) -> None:
        self.path = folder / "ttyTPSENSE"
        self.board = board
        self.started = time.monotonic()
        self.lock = threading.Lock()
        self.master: int | None = None
        self.slave: int | None = None
        self.extra = b""  # written before the next readings (noise, cut lines)
        self.running = True
        self.plug()
        self.thread = threading.Thread(target=self._serve, daemon=True)
        self.thread.start()

    def plug(self) -> None:
        with self.lock:
            self.master, self.slave = os.openpty()
            tty.setraw(self.slave)
            with contextlib.suppress(FileNotFoundError):
                self.path.unlink()
            self.path.symlink_to(os.ttyname(self.slave))

    def unplug(self) -> None:
        with self.lock:
            self.path.unlink()
            os.close(self.master)
            os.close(self.slave)
            self.master = self.slave = None

    def stop(self) -> None:
        self.running = False
        self.thread.join(5)
        if self.master is not None:
            self.unplug()

    def _serve(self) -> None:
        typed = b""
        while self.running:
            with self.lock:
                master = self.master
                if master is not None:
                    now = (time.monotonic() - self.started) * self.board.speed
                    out = self.extra + "".join(self.board.lines_until(now)).encode()
                    self.extra = b""
                    with contextlib.suppress(OSError):
                        if out:
                            os.write(master, out)
                        while select.select([master], [], [], 0)[0]:
                            typed += os.read(master, 1024)
                    while b"\n" in typed:
                        line, _, typed = typed.partition(b"\n")
                        self.board.command(line.decode("ascii", errors="replace"))
            time.sleep(0.002)
