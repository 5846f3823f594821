"""Independent solves of one plan side by side, in worker processes (one per core).

A plan's structured guesses are independent NLP solves, but IPOPT's linear solver (MUMPS) is not
thread-safe (coin-or/Ipopt#733), so they run in processes. Each worker keeps its own NLP cache
(``planner.nlp.get``), built there on first use or by :func:`start`. A pool that breaks (a
worker died) is replaced and the call's solves run again in the new one; if that one breaks too
(a solve that crashes its process), the call fails with SolverFailed rather than crash this
process.
"""

from __future__ import annotations

import atexit
import concurrent.futures as cf
import multiprocessing as mp
import os
import threading
import time
from collections.abc import Callable, Sequence

import robots
import robots.registry
from planner import defaults, nlp
from planner.errors import SolverFailed

_LOCK = threading.Lock()
_settings = {"processes": defaults.GUESS_PROCESSES, "warm": (), "robots_dir": None}
_pool: cf.ProcessPoolExecutor | None = None


def configure(processes: int, warm: Sequence = (), robots_dir: str | None = None) -> None:
    """Use ``processes`` worker processes (1: every solve in this process); ``warm``: the
    (robot name, nlp.Shape) pairs each worker builds when it starts; ``robots_dir``: a folder
    of robot descriptions each worker adds to its registry (robots.registry.load_directory),
    as the server did. Ends the current pool."""
    if processes < 1:
        raise ValueError(f"processes must be at least 1, got {processes}")
    shutdown()
    with _LOCK:
        _settings.update(processes=processes, warm=tuple(warm), robots_dir=robots_dir)


def processes() -> int:
    return _settings["processes"]


def start(wait: bool = True, timeout: float = 120.0) -> None:
    """Start every worker now, not at the first solve, and (``wait``) wait until each has built
    its ``warm`` shapes (a worker takes tasks only once its initializer is done)."""
    pool = _get_pool()
    if pool is None:
        return
    pending = [pool.submit(os.getpid) for _ in range(processes())]  # one new worker each
    ready: set[int] = set()
    t_end = time.monotonic() + timeout
    while wait and len(ready) < processes() and time.monotonic() < t_end:
        ready |= {f.result() for f in pending}
        pending = [pool.submit(os.getpid) for _ in range(processes())]
        time.sleep(0.05)


def shutdown() -> None:
    """End the workers (they finish the solve under way, which its deadline bounds)."""
    global _pool
    with _LOCK:
        pool, _pool = _pool, None
    if pool is not None:
        pool.shutdown(wait=True, cancel_futures=True)


def map_ordered(fn: Callable, tasks: Sequence, here: bool = False) -> list:
    """``[fn(t) for t in tasks]``, in the worker processes when there are two tasks or more
    and more than one process is configured (``fn`` and the tasks must pickle), else (or with
    ``here``: tasks a worker could not run) in this process."""
    if here or len(tasks) < 2 or processes() < 2:
        return [fn(t) for t in tasks]
    for _ in range(2):
        pool = _get_pool()
        try:
            return list(pool.map(fn, tasks))
        except cf.process.BrokenProcessPool:
            _drop(pool)
    raise SolverFailed("a solver process died twice on this request (its NLP crashed IPOPT)")


atexit.register(shutdown)  # before the interpreter tears down what the pool's threads use


def _get_pool() -> cf.ProcessPoolExecutor | None:
    global _pool
    with _LOCK:
        if _pool is None and _settings["processes"] > 1:
            # forkserver: a worker never inherits a lock held by another of this process's
            # threads (the server plans on a thread pool)
            _pool = cf.ProcessPoolExecutor(
                _settings["processes"],
                mp_context=mp.get_context("forkserver"),
                initializer=_build,
                initargs=(_settings["warm"], _settings["robots_dir"]),
            )
        return _pool


def _drop(pool: cf.ProcessPoolExecutor) -> None:
    global _pool
    with _LOCK:
        if _pool is pool:
            _pool = None
    pool.shutdown(wait=False, cancel_futures=True)


def _build(warm, robots_dir=None) -> None:
    if robots_dir:
        robots.registry.load_directory(robots_dir)
    for robot_name, shape in warm:
        nlp.get(robots.get(robot_name), shape)
