"""Independent solves of one plan side by side, in worker processes (one per core).

A plan's structured guesses are independent NLP solves, but IPOPT's linear solver (MUMPS) is not
thread-safe (coin-or/Ipopt#733), so they run in processes. Each worker keeps its own builds (its
process's :func:`planner.runtime.default`), made there on first use or by the pool's
``initializer``. A pool that breaks (a worker died) is replaced and the call's solves run again
in the new one; if that one breaks too (a solve that crashes its process), the call fails with
SolverFailed rather than crash this process. After each solve a worker runs ``after`` (its
memory kept within its bound); a worker whose resident set still passes ``memory_bound`` after a
call's solves is replaced with its pool, which starts afresh at once.
"""

from __future__ import annotations

import concurrent.futures as cf
import functools
import multiprocessing as mp
import os
import threading
import time
from collections.abc import Callable, Sequence

from planner import heap
from planner.errors import SolverFailed


class Workers:
    """A pool of ``processes`` worker processes, started on first use (1: every solve runs in
    the calling process); each runs ``initializer(*initargs)`` when it starts and ``after()``
    (a module-level function returning how many builds it evicted, summed in
    ``worker_evictions``) after each solve; ``memory_bound`` [B]: a worker's resident set past
    which the pool is replaced (None: never)."""

    def __init__(
        self,
        processes: int,
        initializer: Callable | None = None,
        initargs=(),
        after: Callable[[], int] | None = None,
        memory_bound: float | None = None,
    ) -> None:
        if processes < 1:
            raise ValueError(f"processes must be at least 1, got {processes}")
        self.processes = processes
        self._initializer, self._initargs = initializer, tuple(initargs)
        self._after, self.memory_bound = after, memory_bound
        self.restarts = 0  # pools replaced because a worker passed memory_bound
        self.worker_evictions = 0  # builds the workers evicted to stay within their bound
        self._lock = threading.Lock()
        self._pool: cf.ProcessPoolExecutor | None = None

    def start(self, wait: bool = True, timeout: float = 120.0) -> None:
        """Start every worker now, not at the first solve, and (``wait``) wait until each has run
        its initializer (a worker takes tasks only once its initializer is done)."""
        pool = self._get_pool()
        if pool is None:
            return
        pending = [pool.submit(os.getpid) for _ in range(self.processes)]  # one new worker each
        ready: set[int] = set()
        t_end = time.monotonic() + timeout
        while wait and len(ready) < self.processes and time.monotonic() < t_end:
            ready |= {f.result() for f in pending}
            pending = [pool.submit(os.getpid) for _ in range(self.processes)]
            time.sleep(0.05)

    def pids(self) -> tuple[int, ...]:
        """The process ids of the workers started so far."""
        pool = self._pool
        return _pids(pool) if pool is not None else ()

    def shutdown(self) -> None:
        """End the workers (they finish the solve under way, which its deadline bounds)."""
        with self._lock:
            pool, self._pool = self._pool, None
        if pool is not None:
            pool.shutdown(wait=True, cancel_futures=True)

    def map_ordered(self, fn: Callable, tasks: Sequence) -> list:
        """``[fn(t) for t in tasks]`` in the worker processes (``fn`` and the tasks must
        pickle; with one process, in this one)."""
        if self.processes < 2:
            return [fn(t) for t in tasks]
        for _ in range(2):
            pool = self._get_pool()
            try:
                out = [
                    self._unwrap(r)
                    for r in pool.map(functools.partial(_then, fn, self._after), tasks)
                ]
            except cf.process.BrokenProcessPool:
                self._drop(pool)
                continue
            self._replace_if_over(pool)
            return out
        raise SolverFailed("a solver process died twice on this request (its NLP crashed IPOPT)")

    def map_as_completed(
        self, fn: Callable, tasks: Sequence, args: tuple, seen: Callable[[object], None]
    ) -> list:
        """``[fn(t, *args) for t in tasks]`` in the worker processes, in order, calling
        ``seen(result)`` in this process as each result arrives (first come, first seen). A
        broken pool is replaced and the tasks run again as :meth:`map_ordered` runs them."""
        pool = self._get_pool()
        out: list = [None] * len(tasks)
        try:  # a pool broken while idle (a worker died between calls) refuses the submit
            futures = {
                pool.submit(_then, fn, self._after, t, *args): i for i, t in enumerate(tasks)
            }
            for fut in cf.as_completed(futures):
                out[futures[fut]] = self._unwrap(fut.result())
                seen(out[futures[fut]])
        except cf.process.BrokenProcessPool:
            self._drop(pool)
            return self.map_ordered(functools.partial(_call, fn, args), tasks)
        self._replace_if_over(pool)
        return out

    def _unwrap(self, result: tuple):
        """A worker's (result, builds evicted after it): the result, the evictions counted."""
        out, evicted = result
        self.worker_evictions += evicted
        return out

    def _replace_if_over(self, pool: cf.ProcessPoolExecutor) -> None:
        """Replace the pool when one of its workers' resident set passes memory_bound (its
        solves' heap that its own ``after`` could not give back), and start the new one."""
        if self.memory_bound is None:
            return
        if any((heap.resident(p) or 0.0) > self.memory_bound for p in _pids(pool)):
            self.restarts += 1
            self._drop(pool)
            self.start(wait=False)

    def _get_pool(self) -> cf.ProcessPoolExecutor | None:
        with self._lock:
            if self._pool is None and self.processes > 1:
                # forkserver: a worker never inherits a lock held by another of this process's
                # threads (the server plans on a thread pool)
                self._pool = cf.ProcessPoolExecutor(
                    self.processes,
                    mp_context=mp.get_context("forkserver"),
                    initializer=self._initializer,
                    initargs=self._initargs,
                )
            return self._pool

    def _drop(self, pool: cf.ProcessPoolExecutor) -> None:
        with self._lock:
            if self._pool is pool:
                self._pool = None
        pool.shutdown(wait=False, cancel_futures=True)


def _pids(pool: cf.ProcessPoolExecutor) -> tuple[int, ...]:
    """The process ids of a pool's workers started so far."""
    return tuple(pool._processes)  # noqa: SLF001


def _then(fn: Callable, after: Callable[[], int] | None, *args) -> tuple:
    """``fn(*args)`` in a worker, then ``after()``: (the result, what after returned or 0)."""
    out = fn(*args)
    return out, (after() if after is not None else 0)


def _call(fn: Callable, args: tuple, task):
    """``fn(task, *args)``: a task of map_as_completed run again by map_ordered."""
    return fn(task, *args)
