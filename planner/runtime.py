"""What a process keeps between plans: the build caches of the robots' compiled objects and the
worker pool, in one object that the service creates and passes down (``plan(spec, rt)``).

Library use (the CLI, the benches, the tests) and each worker process take :func:`default`,
made on first use; nothing here changes the process's environment (the build thread lowers
its own CPU priority only).
"""

from __future__ import annotations

import atexit
import concurrent.futures as cf
import os
import threading
import time
from collections.abc import Callable, Sequence

from planner import defaults, heap
from planner.cache import BuildCache
from planner.cancel import Cancel
from planner.library import Library
from planner.workers import Workers


class Runtime:
    """Build caches and a worker pool.

    nlps: trajectory NLPs (planner.nlp.get); timings: shaped re-timing NLPs
    (planner.shapetime); models: the DP's compiled dynamics (planner.retime); library: solved
    plans that near repeats warm-start from (planner.library). Each cache is bounded in count
    and the NLPs in estimated bytes too: the trajectory NLPs by ``nlp_budget`` (in each worker
    too), the re-timing NLPs by ``timing_budget`` (the DP steps take about 1 MB each).
    ``processes``
    workers solve a plan's guesses side by side; each builds ``warm`` ((robot name, nlp.Shape)
    pairs) when it starts, after adding the robot descriptions of ``robots_dir`` to its
    registry (robots.registry.load_directory) as the service did; ``library_size``: the
    solved plans kept (0: none, every plan solved from its guesses).

    The resident memory is bounded too, by measurement: ``memory_bound`` [B] (by default the
    caches' byte budgets plus ``working``, what the process may hold beyond them) is kept by
    :meth:`fit` at the end of each plan, and in each worker at the end of each solve (its bound
    the trajectory NLPs' budget plus ``working``); a worker still past its bound with its caches
    empty is replaced."""

    def __init__(
        self,
        processes: int = defaults.GUESS_PROCESSES,
        warm: Sequence = (),
        robots_dir: str | None = None,
        nlp_budget: float = defaults.NLP_CACHE_BYTES,
        library_size: int = defaults.LIBRARY_SIZE,
        timing_budget: float = defaults.SHAPE_TIMING_CACHE_BYTES,
        working: float = defaults.PROCESS_WORKING_BYTES,
        memory_bound: float | None = None,
    ) -> None:
        self.nlps: BuildCache = BuildCache(
            "nlp",
            defaults.NLP_CACHE_SIZE,
            nlp_budget,
            _weight,
            on_evict=heap.trim,  # an evicted NLP's hundreds of MB back to the system
        )
        self.timings: BuildCache = BuildCache(
            "shapetime",
            defaults.SHAPE_TIMING_CACHE_SIZE,
            timing_budget,
            _weight,
            on_evict=heap.trim,
        )
        self.models: BuildCache = BuildCache("dp", defaults.DP_MODEL_CACHE_SIZE)
        self.library = Library(library_size)
        self.memory_bound = (
            memory_bound
            if memory_bound is not None
            else nlp_budget
            + timing_budget
            + defaults.DP_MODEL_CACHE_SIZE * defaults.DP_MODEL_BYTES
            + working
        )
        self.memory_evictions = 0  # builds evicted by fit (not by the caches' own bounds)
        # the slowest build [s per segment] of each trajectory NLP family (planner.nlp.affordable)
        self.build_rates: dict = {}
        worker_bound = nlp_budget + working  # a worker keeps trajectory NLPs only
        self.workers = Workers(
            processes,
            _start_worker,
            (tuple(warm), robots_dir, nlp_budget, worker_bound),
            after=_fit_default,
            memory_bound=worker_bound,
        )
        self.warm = tuple(warm)
        # a build for a later request (one without the time for it goes on without it), on a
        # thread that yields the cores to the plans under way
        self._background = cf.ThreadPoolExecutor(
            1, thread_name_prefix="build", initializer=_lowest_priority
        )

    def race(
        self,
        fn: Callable,
        tasks: Sequence,
        won: Callable[[object], bool],
        grace: Callable[[float], float],
        here: bool = False,
        parent: Cancel | None = None,
    ) -> list:
        """``[fn(t, cancel, rt=rt) for t in tasks]``: in the worker processes (each with its own
        default runtime, so ``rt`` is None there; ``fn`` and the tasks must pickle) when there
        are two tasks or more and more than one process, else (or with ``here``: tasks a worker
        could not run) in this process with this runtime; the tasks
        still running ``grace(elapsed)`` seconds after the first result that ``won`` (elapsed:
        the seconds that result took from the start) are asked to stop: ``cancel``, the one
        flag every task gets, is then set (also when ``parent`` is). A stopped solve ends at
        its next IPOPT iteration with status TIME_LIMIT."""
        cancel = Cancel(parent)
        t0 = time.perf_counter()
        timer: threading.Timer | None = None

        def seen(result) -> None:
            nonlocal timer
            if timer is None and won(result):
                wait = grace(time.perf_counter() - t0)
                timer = threading.Timer(min(wait, 1e6), cancel.set)  # inf: no stop in time
                timer.daemon = True
                timer.start()

        try:
            if here or len(tasks) < 2 or self.workers.processes < 2:
                out = []
                for t in tasks:
                    out.append(fn(t, cancel, rt=self))
                    seen(out[-1])
                return out
            return self.workers.map_as_completed(fn, tasks, (cancel,), seen)
        finally:
            if timer is not None:
                timer.cancel()
            cancel.close()

    def run(self, fn: Callable, task, here: bool, parent: Cancel | None = None):
        """``fn(task, cancel, rt=rt)`` once: in this process with this runtime when ``here`` or
        with one process, else in a worker (``rt`` None there; ``fn`` and ``task`` must
        pickle). A solve that should run where its build is: the workers build the NLPs of the
        guesses they solve, this process only those it solves itself (measured on the UR5
        example: a near repeat solved here rebuilt its NLP, 7.0 s of a 7.6 s plan).
        ``cancel`` is set when ``parent`` is."""
        cancel = Cancel(parent)
        try:
            if here or self.workers.processes < 2:
                return fn(task, cancel, rt=self)
            return self.workers.map_as_completed(fn, [task], (cancel,), lambda _: None)[0]
        finally:
            cancel.close()

    def fit(self) -> float | None:
        """Give the heap's free pages back, then evict least recently used builds (from the cache
        holding the most bytes first) until this process's resident set is within
        ``memory_bound``; returns the resident set [B] (None where it cannot be read). A build
        in use by a plan under way stays alive until that plan ends."""
        heap.trim()
        rss = heap.resident()
        while rss is not None and rss > self.memory_bound:
            held = [c for c in (self.nlps, self.timings, self.models) if len(c)]
            if not held:
                break
            max(held, key=lambda c: (c.weight, len(c))).evict_oldest()
            self.memory_evictions += 1
            heap.trim()
            rss = heap.resident()
        return rss

    def in_background(self, build: Callable[[], object]) -> cf.Future:
        """Run ``build()`` on this runtime's one build thread."""
        return self._background.submit(build)

    def wait_for_background(self) -> None:
        """Return once every build started by :meth:`in_background` so far has finished."""
        self._background.submit(lambda: None).result()

    def close(self) -> None:
        """End the workers and the build thread (a build under way finishes)."""
        self.workers.shutdown()
        self._background.shutdown(wait=True, cancel_futures=True)


_DEFAULT: Runtime | None = None
_DEFAULT_LOCK = threading.Lock()


def default() -> Runtime:
    """This process's runtime for library use and in a worker process, made on first use."""
    global _DEFAULT
    with _DEFAULT_LOCK:
        if _DEFAULT is None:
            _DEFAULT = Runtime()
        return _DEFAULT


def close_default() -> None:
    """End the default runtime's workers (at exit, before the interpreter tears down what the
    pool's threads use)."""
    global _DEFAULT
    with _DEFAULT_LOCK:
        rt, _DEFAULT = _DEFAULT, None
    if rt is not None:
        rt.close()


def _weight(built) -> float:
    """A compiled object's estimated memory [B] (its ``memory_estimate``)."""
    return built.memory_estimate


def _fit_default() -> int:
    """After each solve in a worker: keep its default runtime within its memory bound; returns
    how many builds that evicted."""
    if _DEFAULT is None:
        return 0
    before = _DEFAULT.memory_evictions
    _DEFAULT.fit()
    return _DEFAULT.memory_evictions - before


def _lowest_priority() -> None:
    """Give the calling thread the lowest CPU priority (nice 19, Linux: a thread is a task of
    its own); elsewhere, or where refused, it keeps its priority. A background build releases
    the GIL, so it competes with a plan's threads for the cores only."""
    try:
        os.setpriority(os.PRIO_PROCESS, threading.get_native_id(), 19)
    except (AttributeError, OSError):
        pass


def _start_worker(
    warm, robots_dir=None, nlp_budget=defaults.NLP_CACHE_BYTES, memory_bound=None
) -> None:
    """A worker process's initializer: its robots, then its warm NLP shapes, built into its
    own default runtime (with one process: a worker never starts workers), bounded in memory
    by ``memory_bound`` [B]."""
    global _DEFAULT
    import robots
    import robots.registry
    from planner import nlp

    if robots_dir:
        robots.registry.load_directory(robots_dir)
    with _DEFAULT_LOCK:
        _DEFAULT = Runtime(processes=1, nlp_budget=nlp_budget, memory_bound=memory_bound)
    for robot_name, shape in warm:
        nlp.get(robots.get(robot_name), shape, _DEFAULT)


atexit.register(close_default)
