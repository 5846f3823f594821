"""planner.workers and planner.runtime: the guesses of a plan solved side by side in worker
processes, each with its own builds."""

from __future__ import annotations

import os
import pickle
import signal
import time

import numpy as np
import pytest

import robots
from planner import errors, nlp, pipeline
from planner.cancel import Cancel
from planner.geometry import capsule_clearance
from planner.library import Entry
from planner.pipeline import candidates
from planner.runtime import Runtime
from planner.workers import Workers
from tests.factories import seed_reference_spec


@pytest.fixture
def two_workers():
    pool = Workers(2)
    yield pool
    pool.shutdown()


@pytest.fixture
def two_process_runtime():
    rt = Runtime(processes=2)
    yield rt
    rt.close()


def test_tasks_run_in_the_workers_in_order(two_workers):
    pids = two_workers.map_ordered(_pid_and_square, [1, 2, 3, 4])
    assert [sq for _, sq in pids] == [1, 4, 9, 16]
    assert os.getpid() not in {pid for pid, _ in pids}


def test_a_broken_pool_is_replaced_and_the_tasks_run_again(two_workers):
    two_workers.start()
    killed = set(two_workers.pids())
    assert len(killed) == 2
    for pid in killed:
        os.kill(pid, signal.SIGKILL)
    out = two_workers.map_ordered(_pid_and_square, [2, 3])
    assert [sq for _, sq in out] == [4, 9]
    assert not {pid for pid, _ in out} & (killed | {os.getpid()})  # in the new pool's workers
    # a pool that broke while idle: map_as_completed replaces it too (it answered 500 on a
    # live server whose worker had died between requests)
    killed = set(two_workers.pids())
    for pid in killed:
        os.kill(pid, signal.SIGKILL)
    time.sleep(0.5)  # the pool's manager thread marks it broken
    out = two_workers.map_as_completed(_pid_and_square, [4, 5], (), lambda _r: None)
    assert [sq for _, sq in out] == [16, 25]
    assert not {pid for pid, _ in out} & (killed | {os.getpid()})


def test_a_task_that_kills_its_worker_twice_fails_cleanly(two_workers):
    """A solve that crashes its process (a segfault in the solver) must not take this process
    down: the call is a SolverFailed, and the next call gets a working pool."""
    with pytest.raises(errors.SolverFailed, match="died twice"):
        two_workers.map_ordered(_die, [1, 2])
    assert [sq for _, sq in two_workers.map_ordered(_pid_and_square, [1, 2])] == [1, 4]


def test_one_process_solves_here():
    one = Workers(1)
    assert one.map_ordered(_pid_and_square, [1, 2]) == [(os.getpid(), 1), (os.getpid(), 4)]
    assert one.pids() == ()


def test_a_runtime_runs_tasks_here_with_itself_and_in_workers_with_theirs(two_process_runtime):
    """Runtime.race hands a task run in this process this runtime; a worker's task gets none
    and takes its own process's default runtime (its own builds)."""
    rt = two_process_runtime

    def race(tasks, **kw):
        return rt.race(_runtime_of, tasks, lambda _r: False, lambda _e: 0.0, **kw)

    assert race([1], here=True) == [(os.getpid(), id(rt))]
    out = race([1, 2])
    assert os.getpid() not in {pid for pid, _ in out}
    assert {r for _, r in out} == {None}
    assert rt.run(_runtime_of, 1, here=True) == (os.getpid(), id(rt))
    pid, theirs = rt.run(_runtime_of, 1, here=False)  # one task, still in a worker
    assert pid != os.getpid() and theirs is None


@pytest.mark.parametrize(
    ("processes", "tasks", "expected"),
    [
        (1, ["fast", "slow"], ["fast", "stopped"]),
        (2, ["slow", "fast", "slow"], ["stopped", "fast", "stopped"]),
    ],
)
def test_a_race_stops_the_others_once_one_has_won(processes, tasks, expected):
    """Runtime.race: once a task's result has won, the tasks still running after the grace
    (none here) see their flag set, in this process or in a worker, and stop; the results
    keep the tasks' order."""
    rt = Runtime(processes=processes)
    try:
        out = rt.race(_wait_for_stop, tasks, lambda r: r == "fast", lambda _elapsed: 0.0)
    finally:
        rt.close()
    assert out == expected


def test_a_cancel_crosses_processes_by_its_name():
    stop = Cancel()
    try:
        assert not stop.is_set()
        copy = pickle.loads(pickle.dumps(stop))
        child = Cancel(parent=stop)
        stop.set()
        assert copy.is_set() and child.is_set() and not Cancel().is_set()
    finally:
        stop.close()
    assert not copy.is_set()


def test_guesses_solved_side_by_side_give_the_plan_of_one_process(two_process_runtime):
    """The reference case through two workers and through this process alone: the same
    verified motions from the same guesses (IPOPT is deterministic; the workers build their own
    NLPs from the same shapes)."""
    robot, spec = robots.get("pa10"), seed_reference_spec()
    lim = pipeline.limits_of(robot, spec)
    q0, qf = pipeline.endpoints(robot, spec, lim)
    inf = float("inf")
    side_by_side = pipeline.solve_nlp(robot, q0, qf, spec, lim, inf, two_process_runtime)
    alone = pipeline.solve_nlp(robot, q0, qf, spec, lim, inf, Runtime(processes=1))
    assert [b.name for b in side_by_side] == [b.name for b in alone]
    for a, b in zip(side_by_side, alone, strict=True):
        assert a.solution.stats.success
        assert a.solution.trajectory.duration == pytest.approx(
            b.solution.trajectory.duration, abs=1e-9
        )
    # a near repeat of the first is solved where its NLP was built: in a worker, not here
    rt, best = two_process_runtime, side_by_side[0]
    near = candidates.reachable(robot, spec, lim.clearance_margin)
    shape = nlp.Shape(robot.name, best.solution.trajectory.n_segments, len(near))
    entry = Entry(q0, qf, best.solution, best.name, best.limits, shape)
    moved = qf + np.radians(0.1)
    warm = candidates.warm_started(robot, q0, moved, spec, lim, entry, inf, rt)
    assert warm and warm[0].solution.stats.cache_hit
    assert np.allclose(warm[0].solution.trajectory.positions[-1], moved)
    assert len(rt.nlps) == 0  # nothing was built in this process


def test_a_robot_the_registry_does_not_hold_is_solved_here(two_process_runtime, monkeypatch):
    """A worker finds the robot by name, so another instance must not go there: it would be
    planned with the registry's robot."""
    from robots.pa10 import PA10

    robot = PA10()
    rt = two_process_runtime

    def never(*args):
        raise AssertionError("sent to a worker")

    monkeypatch.setattr(rt.workers, "map_ordered", never)
    monkeypatch.setattr(rt.workers, "map_as_completed", never)
    spec = seed_reference_spec()
    lim = pipeline.limits_of(robot, spec)
    q0, qf = pipeline.endpoints(robot, spec, lim)
    best = pipeline.solve_nlp(robot, q0, qf, spec, lim, float("inf"), rt)[0]
    assert best.solution.stats.success
    assert nlp.get(robot, nlp.Shape("pa10", 6, 1), rt)[1]  # its NLP was built (and solved) here


def test_the_requests_container_reaches_the_workers(two_process_runtime):
    """The container is an NLP parameter: a wider pot solved in the workers keeps the margin to
    the post with its own capsule, which the seed's cup would not."""
    from planner.slosh import Container

    robot = robots.get("pa10")
    pot = Container(radius=0.12, fill_height=0.1, height=0.25)
    spec = seed_reference_spec(liquid=pot)
    lim = pipeline.limits_of(robot, spec)
    q0, qf = pipeline.endpoints(robot, spec, lim)
    best = pipeline.solve_nlp(robot, q0, qf, spec, lim, float("inf"), two_process_runtime)[0]
    q = best.solution.trajectory.sample(0.001)[1][0]
    a, b, radii = robot.capsules(q, spec.container)
    post = spec.obstacles[0]
    clear = capsule_clearance(a, b, radii, post.a, post.b, post.radius)
    assert radii[-1] == 0.12 and clear.min() >= 0.0


def test_a_pool_of_no_process_is_refused():
    with pytest.raises(ValueError, match="at least 1"):
        Workers(0)


def _pid_and_square(x: int) -> tuple[int, int]:
    return os.getpid(), x * x


def _wait_for_stop(kind: str, cancel=None, rt=None) -> str:
    """A fast task, or a slow one that ends when its flag is set (or after 30 s: "ran out")."""
    if kind == "fast":
        return "fast"
    for _ in range(3000):
        if cancel.is_set():
            return "stopped"
        time.sleep(0.01)  # polling the flag, as IPOPT's callback does each iteration
    return "ran out"


def _runtime_of(_x: int, cancel=None, rt=None) -> tuple[int, int | None]:
    return os.getpid(), None if rt is None else id(rt)


def _die(_x: int) -> None:
    os.kill(os.getpid(), signal.SIGKILL)


@pytest.mark.skipif(not hasattr(os, "getpriority"), reason="thread priorities are POSIX")
def test_a_background_build_yields_the_cores_to_the_plans():
    """The build thread (Runtime.in_background) runs at nice 19, the plan's own threads at the
    process's priority: a build for later requests no longer slows the near repeats sent
    while it runs (bench/latency.py plan, 2026-12-25: the pendulum's repeat 4 1.26 s and
    under 1.12 s against 1.38 and 1.91 s)."""
    import threading

    rt = Runtime(processes=1)
    try:

        def nice():
            return os.getpriority(os.PRIO_PROCESS, threading.get_native_id())

        here = nice()
        assert rt.in_background(nice).result(timeout=30) == 19
        assert nice() == here  # this thread keeps its own
    finally:
        rt.close()
