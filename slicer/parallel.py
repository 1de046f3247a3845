"""Independent pieces of work spread over the CPUs this process may use.

The planner's per-conduit and per-layer work shares large read-only state (sections, solids,
closures over them) that is costly or impossible to pickle, so workers are forked: they inherit
that state, only an index goes to them and only the result comes back. Results come back in
input order, so the output does not depend on how many workers ran. Where forking is not
available, or with one CPU or one item, the work runs in this process.
"""

from __future__ import annotations

import gc
import multiprocessing
import os
import signal
import threading
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from typing import Generic, TypeVar

Item = TypeVar("Item")
Result = TypeVar("Result")

#: Set to a whole number to cap the workers (1 runs everything in this process).
JOBS_VARIABLE = "TPSLICE_JOBS"

# The work of the current `parallel_map` call, inherited by its forked workers.
_work: tuple[Callable, Sequence] | None = None
# True in a worker: work it maps runs in it (pool workers cannot have workers of their own).
_in_worker = False


def available_jobs() -> int:
    """Workers to use: the CPUs this process may run on, capped by ``TPSLICE_JOBS``."""
    try:
        cpus = len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        cpus = os.cpu_count() or 1
    cap = os.environ.get(JOBS_VARIABLE, "").strip()
    return max(1, min(cpus, int(cap))) if cap.isdigit() else cpus


def parallel_map(function: Callable[[Item], Result], items: Sequence[Item],
                 jobs: int | None = None) -> list[Result]:
    """``[function(item) for item in items]``, computed by forked workers.

    Parameters
    ----------
    function
        Any callable (closures too: it is inherited, not pickled); its results must pickle.
    items
        The inputs, in order.
    jobs
        Workers; default `available_jobs`.

    Raises
    ------
    Exception
        The first exception ``function`` raised, in input order (pickled back with its
        attributes, so a `tpslice.errors.TpsliceError` keeps its problems).
    """
    jobs = min(available_jobs() if jobs is None else jobs, len(items))
    if not _forks(jobs):
        return [function(item) for item in items]
    global _work
    _work = (function, items)
    pool = None
    # The workers' collector then leaves alone what they inherit (it would walk, and write
    # to, every object: time, and pages no longer shared).
    gc.freeze()
    try:
        with _interrupts_held():
            pool = multiprocessing.get_context("fork").Pool(jobs, initializer=_start_worker)
        # Many small items go out and come back in batches (one message each costs about as
        # much as a small item's work); sixteen batches a worker keep them evenly loaded.
        results = list(pool.imap(_run, range(len(items)),
                                 chunksize=max(1, len(items) // (16 * jobs))))
        pool.close()
        return results
    except BaseException:
        if pool is not None:
            # Ctrl-C or a failure: stop the workers now. A second Ctrl-C must not cut this
            # short (an interrupted terminate leaves workers that join then waits for).
            with _interrupts_ignored():
                pool.terminate()
                pool.join()
            pool = None
        raise
    finally:
        if pool is not None:
            pool.join()
        gc.unfreeze()
        _work = None


class Background(Generic[Result]):
    """``function()`` running in a forked process while this one goes on (`in_background`).

    With one CPU, in a worker or without fork, ``function`` runs in this process when its
    result is first asked for.
    """

    def __init__(self, function: Callable[[], Result]) -> None:
        self._function: Callable[[], Result] | None = function
        self._outcome: tuple[bool, object] | None = None
        self._process = None
        if not _forks(available_jobs()):
            return
        context = multiprocessing.get_context("fork")
        self._receiver, sender = context.Pipe(duplex=False)
        try:
            with _interrupts_held():
                self._process = context.Process(target=_send_result, args=(function, sender),
                                                daemon=True)
                self._process.start()
        finally:
            sender.close()

    def result(self) -> Result:
        """The result (waiting for it), or the exception ``function`` raised."""
        if self._outcome is None:
            if self._process is None:
                assert self._function is not None
                try:
                    self._outcome = (True, self._function())
                except Exception as error:
                    self._outcome = (False, error)
            else:
                try:
                    self._outcome = self._receiver.recv()
                except EOFError:
                    self._outcome = (False, RuntimeError(
                        "a background process ended without its result (exit code "
                        f"{self._process.exitcode})"))
                except BaseException:
                    # Ctrl-C (or another signal's exception) while waiting: stop it now.
                    self._outcome = (False, RuntimeError("interrupted"))
                    with _interrupts_ignored():
                        self._process.terminate()
                        self._stop()
                    raise
                self._stop()
        done, value = self._outcome
        if not done:
            raise value  # type: ignore[misc]
        return value  # type: ignore[return-value]

    def cancel(self) -> None:
        """Stop the work if it still runs (its result is no longer wanted)."""
        if self._outcome is None:
            self._outcome = (False, RuntimeError("cancelled"))
            if self._process is not None:
                self._process.terminate()
                self._stop()

    def _stop(self) -> None:
        self._receiver.close()
        self._process.join()
        self._function = None


def in_background(function: Callable[[], Result]) -> Background[Result]:
    """Start ``function()`` in a forked process while this one goes on, for work that would
    otherwise leave a CPU idle beside a long serial stretch; ask the returned `Background`
    for its result."""
    return Background(function)


def _send_result(function: Callable[[], object], sender) -> None:
    _start_worker()
    try:
        outcome = (True, function())
    except BaseException as error:  # sent back, raised where the result is asked for
        outcome = (False, error)
    sender.send(outcome)
    sender.close()


def _forks(jobs: int) -> bool:
    """Whether work for ``jobs`` CPUs goes to forked processes (not in a worker, not with
    one CPU, not where fork is unavailable)."""
    return jobs > 1 and not _in_worker and "fork" in multiprocessing.get_all_start_methods()


@contextmanager
def _interrupts_held() -> Iterator[None]:
    """SIGINT held back while processes are forked: a Ctrl-C that lands in fork's own
    bookkeeping (the at-fork hooks) is swallowed there and lost; held, it arrives after."""
    held = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, held)


@contextmanager
def _interrupts_ignored() -> Iterator[None]:
    """SIGINT ignored while workers are stopped and joined (main thread only: elsewhere
    Python delivers no KeyboardInterrupt anyway)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


def _start_worker() -> None:
    global _in_worker
    _in_worker = True
    # Ctrl-C goes to the whole process group: the parent stops the workers itself. (Forked
    # with SIGINT held back; ignoring it drops one already waiting.)
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})


def _run(index: int) -> object:
    assert _work is not None
    function, items = _work
    return function(items[index])
