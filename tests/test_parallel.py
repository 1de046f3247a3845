"""Forked workers: results in order, closures, errors, job caps, no workers inside workers."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time

import pytest

from tpslice.errors import InputError
from tpslice.parallel import JOBS_VARIABLE, available_jobs, in_background, parallel_map


def test_results_come_back_in_input_order_from_other_processes() -> None:
    offset = 1000  # a closure: inherited by the workers, never pickled
    results = parallel_map(lambda i: (i + offset, os.getpid()), list(range(40)), jobs=2)
    assert [value for value, _ in results] == [i + 1000 for i in range(40)]
    if len(os.sched_getaffinity(0)) > 1:
        assert {pid for _, pid in results} - {os.getpid()}


def test_the_first_failure_in_input_order_is_raised_with_its_message() -> None:
    def check(i: int) -> int:
        if i in (3, 7):
            raise InputError(f"points.json: point {i} is bad; move it")
        return i

    with pytest.raises(InputError, match="point 3 is bad"):
        parallel_map(check, list(range(10)), jobs=2)
    # Many items go out in batches: still in order, still the first failure.
    assert parallel_map(lambda i: i * i, list(range(5000)), jobs=2) == [
        i * i for i in range(5000)]

    def late(i: int) -> int:
        if i in (2900, 3100, 4000):
            raise InputError(f"points.json: point {i} is bad; move it")
        return i

    with pytest.raises(InputError, match="point 2900 is bad"):
        parallel_map(late, list(range(5000)), jobs=2)


def test_an_error_of_several_problems_keeps_them_apart_from_a_worker() -> None:
    def check(i: int) -> int:
        raise InputError(f"points.json: point {i} is bad", "points.json: and another")

    with pytest.raises(InputError) as caught:
        parallel_map(check, [0, 1], jobs=2)
    # The CLI prints one line per problem.
    assert caught.value.problems == ("points.json: point 0 is bad", "points.json: and another")


def test_one_job_runs_in_this_process(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv(JOBS_VARIABLE, "1")
    assert available_jobs() == 1
    assert {pid for pid in parallel_map(lambda _: os.getpid(), [0, 1, 2])} == {os.getpid()}
    monkeypatch.setenv(JOBS_VARIABLE, "not a number")
    assert available_jobs() == len(os.sched_getaffinity(0))


def test_work_mapped_inside_a_worker_runs_in_that_worker() -> None:
    def inner(_: int) -> set[int]:
        return set(parallel_map(lambda _: os.getpid(), [0, 1, 2], jobs=2))

    for pids in parallel_map(inner, [0, 1], jobs=2):
        assert len(pids) == 1  # no pool inside a pool worker


def test_ctrl_c_while_workers_are_forked_is_never_lost_in_fork_hooks() -> None:
    # A loop of tiny maps forks workers all the time; Ctrl-C after Ctrl-C reaches it. One
    # landing in the at-fork hooks used to be swallowed there ("Exception ignored in
    # _after_fork / _releaseLock"), with workers left hanging.
    code = textwrap.dedent("""
        import signal
        from tpslice.parallel import parallel_map
        caught, ready = 0, False
        while True:
            # Inside the try: a Ctrl-C right after "ready" is read, or while the loop ends
            # (the parent goes on sending until this process has exited), is caught.
            try:
                if caught >= 30:
                    signal.signal(signal.SIGINT, signal.SIG_IGN)
                    break
                if not ready:
                    ready = True
                    print("ready", flush=True)
                parallel_map(abs, list(range(4)), jobs=2)
            except KeyboardInterrupt:
                caught += 1
    """)
    run = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE,
                           stderr=subprocess.PIPE, text=True, start_new_session=True)
    assert run.stdout is not None and run.stdout.readline() == "ready\n"
    deadline = time.monotonic() + 30
    while run.poll() is None and time.monotonic() < deadline:
        os.killpg(run.pid, signal.SIGINT)
        time.sleep(0.037)
    if run.poll() is None:
        os.killpg(run.pid, signal.SIGKILL)
    _, err = run.communicate(timeout=30)
    assert run.returncode == 0, err[-2000:]
    assert "_after_fork" not in err and "_releaseLock" not in err, err[-2000:]


def test_work_in_the_background_runs_in_another_process_beside_this_one(
        monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv(JOBS_VARIABLE, "2")
    started = time.perf_counter()
    pending = in_background(lambda: (time.sleep(0.5), os.getpid())[1])
    assert time.perf_counter() - started < 0.4  # this process went on
    pid = pending.result()
    if len(os.sched_getaffinity(0)) > 1:
        assert pid != os.getpid()
    assert pending.result() == pid  # asked again: the same result, no new work


def test_a_background_failure_is_raised_where_its_result_is_asked_for() -> None:
    def fail() -> int:
        raise InputError("points.json: point 'a' is bad; move it")

    pending = in_background(fail)
    with pytest.raises(InputError, match="point 'a' is bad"):
        pending.result()


def test_background_work_no_longer_wanted_is_stopped(tmp_path,
                                                     monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv(JOBS_VARIABLE, "2")
    marker = tmp_path / "finished"
    pending = in_background(lambda: (time.sleep(1.0), marker.write_text("x"))[1])
    pending.cancel()
    time.sleep(1.3)
    assert not marker.exists()
    with pytest.raises(RuntimeError, match="cancelled"):
        pending.result()


def test_background_work_with_one_job_runs_here_when_asked_for(
        monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv(JOBS_VARIABLE, "1")
    calls = []
    pending = in_background(lambda: calls.append(os.getpid()) or len(calls))
    assert calls == []
    assert pending.result() == 1 and pending.result() == 1
    assert calls == [os.getpid()]


def test_a_second_ctrl_c_while_workers_are_stopped_does_not_cut_the_stop_short() -> None:
    # Ctrl-C twice in a row (GNU timeout sends SIGINT to the process and to its group): the
    # second, landing inside pool.terminate(), left "Pool is still running" or a join that
    # waited for ever. Here a worker's failure starts the stop and a Ctrl-C lands in it.
    code = textwrap.dedent("""
        import os, signal
        from multiprocessing.pool import Pool
        from tpslice.parallel import parallel_map
        terminate = Pool.terminate
        def interrupted(pool):
            os.kill(os.getpid(), signal.SIGINT)
            terminate(pool)
        Pool.terminate = interrupted
        def work(item):
            if item == 3:
                raise RuntimeError("boom")
            return item
        try:
            parallel_map(work, list(range(8)), jobs=2)
        except BaseException as error:
            print(type(error).__name__, error, flush=True)
    """)
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=60)
    assert run.stdout == "RuntimeError boom\n", run.stdout + run.stderr[-2000:]


def test_an_interrupt_while_waiting_for_background_work_stops_it_at_once(
        monkeypatch: pytest.MonkeyPatch) -> None:
    # A signal whose handler raises (as Ctrl-C raises KeyboardInterrupt) lands while this
    # process waits for the result: the work is stopped, not waited for.
    monkeypatch.setenv(JOBS_VARIABLE, "2")

    def alarm(signum, frame):
        raise TimeoutError("interrupted")

    previous = signal.signal(signal.SIGALRM, alarm)
    try:
        pending = in_background(lambda: time.sleep(5.0))
        started = time.perf_counter()
        signal.setitimer(signal.ITIMER_REAL, 0.3)
        with pytest.raises(TimeoutError):
            pending.result()
        assert time.perf_counter() - started < 2.0
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)
    if pending._process is not None:
        assert not pending._process.is_alive()
