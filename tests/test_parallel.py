"""Forked workers: results in order, closures, errors, job caps, no workers inside workers."""

from __future__ import annotations

import os

import pytest

from tpslice.errors import InputError
from tpslice.parallel import JOBS_VARIABLE, available_jobs, parallel_map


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
