"""planner.runtime.Runtime.fit and the workers' memory bound: the resident memory of a process
is kept within its bound by measurement (Linux's /proc), not by the caches' estimates only."""

from __future__ import annotations

import os
import sys

import numpy as np
import pytest

from planner import heap, runtime
from planner.runtime import Runtime
from planner.workers import Workers

pytestmark = pytest.mark.skipif(
    heap.resident() is None, reason="the resident set is read from Linux's /proc"
)


@pytest.fixture(autouse=True)
def _quiet_process():
    """No build of an earlier test still under way in this process: a re-timing NLP's expanded
    build (150-330 MB, begun in the background by the test files before this one in the same
    pytest worker) moved the resident set by more than these tests' 100 MB margin in CI."""
    if runtime._DEFAULT is not None:  # noqa: SLF001  this process's runtime, if it was made
        runtime._DEFAULT.wait_for_background()  # noqa: SLF001
    heap.trim()


BIG = 200e6  # [B] a build's memory in these tests


class _Built:
    """A stand-in for a build: ``nbytes`` of touched memory and its estimate."""

    def __init__(self, nbytes: float) -> None:
        self.data = np.ones(int(nbytes) // 8)  # touched: resident, not only reserved
        self.memory_estimate = float(nbytes)


def test_the_resident_set_is_this_processs():
    rss = heap.resident()
    status = open("/proc/self/status").read()
    vmrss = int(next(ln for ln in status.splitlines() if ln.startswith("VmRSS:")).split()[1])
    assert rss == pytest.approx(vmrss * 1024, rel=0.05)  # statm and status agree
    assert heap.resident(os.getppid()) is not None and heap.resident(2**22 + 12345) is None


def test_fit_evicts_builds_until_the_process_is_within_its_bound():
    """A build of 200 MB pushes the process past a bound set 100 MB above its memory without
    it: fit evicts it (the largest cache first, a small DP model kept) and the measured resident
    set falls back within the bound."""
    rt = Runtime(processes=1)
    try:
        rt.models.get("small", lambda: np.ones(1000))
        heap.trim()  # what earlier tests freed: fit's own trim alone would give it back
        before = heap.resident()
        rt.memory_bound = before + BIG / 2
        rt.nlps.get("big", lambda: _Built(BIG))
        assert heap.resident() > rt.memory_bound
        after = rt.fit()
        assert after <= rt.memory_bound and after < before + BIG / 4
        assert "big" not in rt.nlps and "small" in rt.models and rt.memory_evictions == 1
        assert rt.fit() == pytest.approx(heap.resident(), rel=0.05) and rt.memory_evictions == 1
    finally:
        rt.close()


def test_fit_within_the_bound_evicts_nothing():
    rt = Runtime(processes=1)
    try:
        rt.nlps.get("a", lambda: _Built(1e6))
        rt.memory_bound = heap.resident() + BIG
        rt.fit()
        assert "a" in rt.nlps and rt.memory_evictions == 0
    finally:
        rt.close()


def test_the_default_bound_is_the_caches_budgets_and_the_working_allowance():
    rt = Runtime(processes=1, nlp_budget=400e6, timing_budget=300e6, working=100e6)
    try:
        assert rt.memory_bound == pytest.approx(400e6 + 300e6 + 16 * 2e6 + 100e6)
        assert rt.workers.memory_bound == pytest.approx(400e6 + 100e6)
    finally:
        rt.close()


def test_after_runs_in_the_worker_after_each_task():
    pool = Workers(2, after=_count_task)
    try:
        out = pool.map_ordered(_pid_and_count, range(8))
    finally:
        pool.shutdown()
    by_pid: dict[int, list[int]] = {}
    for pid, n in out:
        by_pid.setdefault(pid, []).append(n)
    assert os.getpid() not in by_pid
    for seen in by_pid.values():  # each worker saw one more finished task each time
        assert sorted(seen) == list(range(len(seen)))


def test_a_worker_past_its_bound_is_replaced_and_the_new_pool_serves():
    pool = Workers(2, memory_bound=1.0)  # every worker is past a bound of one byte
    try:
        first = {pid for pid, _ in pool.map_ordered(_pid_and_count, range(2))}
        assert pool.restarts == 1
        second = {pid for pid, _ in pool.map_ordered(_pid_and_count, range(2))}
        assert pool.restarts == 2 and not first & second
    finally:
        pool.shutdown()
    roomy = Workers(2, memory_bound=1e12)
    try:
        roomy.map_ordered(_pid_and_count, range(2))
        assert roomy.restarts == 0
    finally:
        roomy.shutdown()


_TASKS_DONE = 0


def _count_task() -> int:
    global _TASKS_DONE
    _TASKS_DONE += 1
    return 0


def _pid_and_count(_x: int) -> tuple[int, int]:
    return os.getpid(), sys.modules[__name__]._TASKS_DONE


def test_the_workers_count_what_their_bound_evicted():
    pool = Workers(2, after=_evict_two)
    try:
        assert len(pool.map_ordered(_pid_and_count, range(3))) == 3
    finally:
        pool.shutdown()
    assert pool.worker_evictions == 6


def _evict_two() -> int:
    _count_task()
    return 2
