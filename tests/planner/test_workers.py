"""planner.workers: the guesses of a plan solved side by side in worker processes."""

from __future__ import annotations

import os
import signal

import pytest

import robots
from planner import defaults, errors, nlp, pipeline, workers
from planner.geometry import capsule_clearance
from tests.factories import seed_reference_spec


@pytest.fixture
def two_workers():
    workers.configure(2)
    yield
    workers.configure(defaults.GUESS_PROCESSES)  # a fresh pool for the tests after


def test_tasks_run_in_the_workers_in_order(two_workers):
    pids = workers.map_ordered(_pid_and_square, [1, 2, 3, 4])
    assert [sq for _, sq in pids] == [1, 4, 9, 16]
    assert os.getpid() not in {pid for pid, _ in pids}


def test_a_broken_pool_is_replaced_and_the_tasks_run_again(two_workers):
    workers.start()
    pool = workers._get_pool()
    for proc in list(pool._processes.values()):
        os.kill(proc.pid, signal.SIGKILL)
    out = workers.map_ordered(_pid_and_square, [2, 3])
    assert [sq for _, sq in out] == [4, 9]
    assert os.getpid() not in {pid for pid, _ in out}  # in the new pool's workers
    assert workers._get_pool() is not pool


def test_a_task_that_kills_its_worker_twice_fails_cleanly(two_workers):
    """A solve that crashes its process (a segfault in the solver) must not take this process
    down: the call is a SolverFailed, and the next call gets a working pool."""
    with pytest.raises(errors.SolverFailed, match="died twice"):
        workers.map_ordered(_die, [1, 2])
    assert [sq for _, sq in workers.map_ordered(_pid_and_square, [1, 2])] == [1, 4]


def test_one_process_solves_here():
    workers.configure(1)
    try:
        assert workers.map_ordered(_pid_and_square, [1, 2]) == [(os.getpid(), 1), (os.getpid(), 4)]
    finally:
        workers.configure(defaults.GUESS_PROCESSES)


def test_guesses_solved_side_by_side_give_the_plan_of_one_process(two_workers):
    """The reference case through two workers and through this process alone: the same
    verified motions from the same guesses (IPOPT is deterministic; the workers build their own
    NLPs from the same shapes)."""
    robot, spec = robots.get("pa10"), seed_reference_spec()
    lim = pipeline.limits_of(robot, spec)
    q0, qf = pipeline.endpoints(robot, spec, lim)
    side_by_side = pipeline.solve_nlp(robot, q0, qf, spec, lim, deadline=float("inf"))
    workers.configure(1)
    alone = pipeline.solve_nlp(robot, q0, qf, spec, lim, deadline=float("inf"))
    assert [b.name for b in side_by_side] == [b.name for b in alone]
    for a, b in zip(side_by_side, alone, strict=True):
        assert a.solution.stats.success
        assert a.solution.trajectory.duration == pytest.approx(
            b.solution.trajectory.duration, abs=1e-9
        )


def test_a_robot_the_registry_does_not_hold_is_solved_here(two_workers, monkeypatch):
    """A worker finds the robot by name, so another instance must not go there: it would be
    planned with the registry's robot."""
    from robots.pa10 import PA10

    robot = PA10()

    def here_only(fn, tasks, here=False):
        assert here, "sent to a worker"
        return [fn(t) for t in tasks]

    monkeypatch.setattr(workers, "map_ordered", here_only)
    spec = seed_reference_spec()
    lim = pipeline.limits_of(robot, spec)
    q0, qf = pipeline.endpoints(robot, spec, lim)
    best = pipeline.solve_nlp(robot, q0, qf, spec, lim, deadline=float("inf"))[0]
    assert best.solution.stats.success
    assert nlp.get(robot, nlp.Shape("pa10", 6, 1))[1]  # its NLP was built (and solved) here


def test_the_requests_container_reaches_the_workers(two_workers):
    """The container is an NLP parameter: a wider pot solved in the workers keeps the margin to
    the post with its own capsule, which the seed's cup would not."""
    from planner.slosh import Container

    robot = robots.get("pa10")
    pot = Container(radius=0.12, fill_height=0.1, height=0.25)
    spec = seed_reference_spec(liquid=pot)
    lim = pipeline.limits_of(robot, spec)
    q0, qf = pipeline.endpoints(robot, spec, lim)
    best = pipeline.solve_nlp(robot, q0, qf, spec, lim, deadline=float("inf"))[0]
    q = best.solution.trajectory.sample(0.001)[1][0]
    a, b, radii = robot.capsules(q, spec.container)
    post = spec.obstacles[0]
    clear = capsule_clearance(a, b, radii, post.a, post.b, post.radius)
    assert radii[-1] == 0.12 and clear.min() >= 0.0


def test_configure_refuses_no_process():
    with pytest.raises(ValueError, match="at least 1"):
        workers.configure(0)


def _pid_and_square(x: int) -> tuple[int, int]:
    return os.getpid(), x * x


def _die(_x: int) -> None:
    os.kill(os.getpid(), signal.SIGKILL)
