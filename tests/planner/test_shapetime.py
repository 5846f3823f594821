"""planner.shapetime: the re-timing NLP of the shaper's input, cross-checked independently."""

import dataclasses
import math

import numpy as np
import pytest

import robots
from planner import defaults, pipeline, runtime, shapetime, shaping, verify
from planner.nlp import Limits, SolveStatus
from planner.spec import Suppression
from tests.factories import seed_reference_spec


def test_the_difference_rows_bound_the_whole_bspline():
    """The NLP bounds (q_{m+1} - q_m) / h, the second differences / h^2 and the third / h^3 of
    the control points; on the executed cubic B-spline those are bounds on |q'| and |q''|
    everywhere, and q''' exactly."""
    rng = np.random.default_rng(3)
    h = 0.02
    ctrl = np.cumsum(rng.normal(size=(40, 6)) * 0.01, axis=0)
    ctrl = np.vstack([np.repeat(ctrl[:1], 3, 0), ctrl, np.repeat(ctrl[-1:], 3, 0)])
    timing = shapetime.ShapedTiming(h, np.zeros(2), ctrl, SolveStatus.SOLVED, 0, 0.0)
    t = np.linspace(0.0, timing.duration, 20001)
    q, qd, qdd, qddd = timing.evaluate(t)
    np.testing.assert_allclose(q[0], ctrl[0], atol=1e-12)
    np.testing.assert_allclose(q[-1], ctrl[-1], atol=1e-12)
    assert np.all(np.abs(qd) <= np.abs(np.diff(ctrl, axis=0) / h).max(axis=0) + 1e-12)
    second = np.abs(np.diff(ctrl, 2, axis=0) / h**2).max(axis=0)
    assert np.all(np.abs(qdd) <= second + 1e-9)
    assert np.all(np.abs(qdd).max(axis=0) >= 0.5 * second)  # a bound near what is reached
    third = np.diff(ctrl, 3, axis=0) / h**3  # one value per knot interval
    interval = np.minimum((t[:-1] / h).astype(int), third.shape[0] - 1)
    np.testing.assert_allclose(qddd[:-1], third[interval], rtol=1e-9, atol=1e-6)
    np.testing.assert_allclose(qd[[0, -1]], 0.0, atol=1e-12)  # at rest at either end


def test_the_grid_carries_the_zv_family_impulses_exactly():
    """h divides half the damped period, so ZVD's three impulses fall on steps 0, M, 2M."""
    shaper = shaping.zvd(7.0)
    h = shapetime.grid_step(shaper.duration / 2, 0.02)
    assert h <= 0.02
    steps, weights = shapetime.taps(shaper, h)
    m = round(shaper.duration / 2 / h)
    assert steps == (0, m, 2 * m)
    np.testing.assert_allclose(weights, [0.25, 0.5, 0.25], atol=1e-12)


@pytest.fixture(scope="module")
def reference_timing():
    spec = seed_reference_spec(suppression=Suppression("shape", "zvd", "zvd"))
    robot, pend = robots.get("pa10"), pipeline.pendulum_of(spec.liquid)
    lim = pipeline.limits_of(robot, spec)
    q0, qf = pipeline.endpoints(robot, spec, lim)
    traj = pipeline.solve_nlp(robot, q0, qf, spec, lim, math.inf)[0].solution.trajectory
    dt, _ = pipeline.fine_dt(spec.sample_period)
    original = verify.Samples.of_spline(traj.on_grid(spec.sample_period), dt)
    trans, rot = pipeline.shapers_for(robot, spec, pend, original)
    timing = shapetime.fastest(robot, traj, trans, rot, lim, pend.period / 2, 1.4)
    return spec, robot, pend, lim, traj, trans, rot, timing, dt


@pytest.mark.slow
def test_its_poses_are_the_shaper_applied_to_its_input(reference_timing):
    """The NLP's rows, redone with planner.shaping on the input it returns: the container path of
    the NLP solution at the clock s_k, shaped on the grid h, is the FK of the control points."""
    spec, robot, _, _, traj, trans, rot, timing, _ = reference_timing
    assert timing.status is SolveStatus.SOLVED
    kin = robot.fk(traj.evaluate(timing.clock)[0])
    pos = shaping.shape(kin.container_position, timing.h, trans)
    yaw = shaping.shape(np.unwrap(kin.yaw), timing.h, rot)
    at = robot.fk(timing.control[shapetime.REST : -shapetime.REST])
    n = at.frames.shape[0]
    np.testing.assert_allclose(at.container_position, pos[:n], atol=1e-6)
    np.testing.assert_allclose(np.unwrap(at.yaw), yaw[:n], atol=1e-6)
    np.testing.assert_allclose(at.tilt, 0.0, atol=1e-6)


@pytest.mark.slow
def test_its_motion_holds_the_limits_within_one_period_and_cancels_the_sway(reference_timing):
    """Issue 4's target on the reference case with ZVD: S1 would run at 1.37 x its limit as
    shaped; the re-timed shaped motion holds every limit on the 1 ms grid, ends within one
    pendulum period of the NLP motion, and leaves under 1 % of its sway."""
    spec, robot, pend, lim, traj, _, _, timing, dt = reference_timing
    t = dt * np.arange(int(round(timing.duration / dt)) + 1)
    final = verify.Samples(t, *timing.evaluate(t))
    report = verify.check(robot, final, spec.obstacles, lim, floor=spec.floor)
    assert report.ok, report.failures
    assert report.velocity_ratio.max() <= 1.0 + 1e-6 and report.jerk_ratio.max() <= 1.0 + 1e-6
    assert timing.duration - traj.duration <= pend.period
    unshaped = verify.Samples.of_spline(traj, dt)
    residual = pipeline.sway_of(robot, final.q, dt, pend).residual
    assert residual <= 0.01 * pipeline.sway_of(robot, unshaped.q, dt, pend).residual


@pytest.mark.slow
def test_acceleration_limits_hold_on_the_whole_re_timed_motion(reference_timing):
    """With acceleration limits at 60 % of what the unlimited re-timing reaches on each joint,
    the NLP has acceleration rows (a build of its own) and its motion holds them on the 1 ms
    grid, ending later; without limits (the PA10 has none) it has no such rows."""
    spec, robot, pend, lim, traj, trans, rot, timing, dt = reference_timing
    t = dt * np.arange(int(round(timing.duration / dt)) + 1)
    free = np.abs(timing.evaluate(t)[2]).max(axis=0)
    capped = dataclasses.replace(lim, acceleration=0.6 * free)
    slower = shapetime.fastest(robot, traj, trans, rot, capped, pend.period / 2, 1.4)
    assert slower.status is SolveStatus.SOLVED
    t = dt * np.arange(int(round(slower.duration / dt)) + 1)
    assert np.all(np.abs(slower.evaluate(t)[2]) <= 0.6 * free + 1e-6)
    assert slower.duration > timing.duration
    for limits, rows in ((lim, 0), (capped, robot.n_joints)):
        nlp = shapetime._Problem(robot, traj, trans, rot, limits, pend.period / 2, 1.4).nlp
        assert dict(nlp.blocks)["acceleration"] == rows * (nlp.n_shaped + 2 * shapetime.REST - 2)


@pytest.mark.slow
def test_a_warm_start_from_its_own_solution_ends_where_it_started(reference_timing):
    """The warm variant (a nearby plan's primal-dual solution, planner.library) started at a
    solution of the same problem stays there: a few iterations, the same motion."""
    spec, robot, pend, lim, traj, trans, rot, timing, dt = reference_timing
    assert timing.status is SolveStatus.SOLVED and timing.solution is not None
    again = shapetime.fastest(
        robot, traj, trans, rot, lim, pend.period / 2, 1.4, warm=timing.solution
    )
    assert again.status is SolveStatus.SOLVED
    assert again.iterations <= 3 < timing.iterations
    assert abs(again.duration - timing.duration) < 1e-9
    np.testing.assert_allclose(again.control, timing.control, atol=1e-6)


@pytest.mark.slow
def test_the_runtime_weighs_its_re_timing_nlps_against_their_byte_bound(reference_timing):
    """The re-timing NLPs are bounded in bytes as the trajectory NLPs are (bench/soak.py's
    server held four of 150-330 MB each, counted by nothing): the cache weighs each one by
    its estimate, which counts the warm variant before it is built."""
    rt = runtime.default()
    rt.wait_for_background()  # the expanded build the first solve began: none moves meanwhile
    assert rt.timings.budget == defaults.SHAPE_TIMING_CACHE_BYTES
    held = list(rt.timings._values.values())
    assert held and all(v.memory_estimate > 0 for v in held)
    assert rt.timings.weight == pytest.approx(sum(v.memory_estimate for v in held))


@pytest.mark.slow
def test_a_first_solve_takes_the_quick_build_until_the_expanded_one_replaces_it(reference_timing):
    """A structure's first re-timing solves its quick build (functions not expanded: built in
    a tenth of the time, bench/nlp_memory.py) and begins the expanded one in the background;
    once that is built the quick one leaves the cache. Both are the same NLP: the same motion
    from the same guess."""
    spec, robot, pend, lim, traj, trans, rot, _, dt = reference_timing
    rt = runtime.Runtime(processes=1)
    try:
        problem = shapetime._Problem(robot, traj, trans, rot, lim, pend.period / 2, 1.4, rt)
        args = problem.args
        assert shapetime._key(*args, False) in rt.timings  # made by the _Problem above
        # counted by the cache's byte bound as what it holds (33-54 MB measured), not as the
        # 0.2 MB its unexpanded graph's instructions would give
        assert problem.nlp.memory_estimate >= 3e7
        assert rt.timings.weight == pytest.approx(problem.nlp.memory_estimate)
        assert shapetime._key(*args, True) not in rt.timings
        quick = shapetime.fastest(robot, traj, trans, rot, lim, pend.period / 2, 1.4, rt=rt)
        rt.wait_for_background()
        assert shapetime._key(*args, True) in rt.timings
        assert shapetime._key(*args, False) not in rt.timings
        expanded_nlp = shapetime.built(*args, rt=rt)
        assert expanded_nlp.expanded and expanded_nlp.warm_ready
        full = shapetime.fastest(robot, traj, trans, rot, lim, pend.period / 2, 1.4, rt=rt)
    finally:
        rt.close()
    assert quick.status is full.status is SolveStatus.SOLVED
    assert abs(quick.duration - full.duration) < 1e-9
    np.testing.assert_allclose(quick.control, full.control, atol=1e-6)


def test_the_motion_is_cut_where_setting_its_rest_to_the_goal_keeps_the_jerk_limit():
    """The control points after the last one that moves are set to the goal exactly. Where the
    NLP left them within POSITION_TOL of it but its jerk at the limit there, a cut at the first
    such point would pass the limit (random scenes 20 and 23: 1.0006 x, refused by the dense
    check); the cut moves later, to where the points lie nearer the goal, and the limits hold.
    Here the last micro-radians of a joint coming to rest on a 0.0184 s grid."""
    h = 0.0184
    tail = [8, 8, 8, 7.9, 7.5, 6.6, 5.2, 3.6, 2.2, 1.2, 0.5, 0.15, 0.03, 0, 0, 0]
    q = 1e-6 * np.array(tail, dtype=float)[:, None]
    jerk = np.abs(np.diff(q, 3, axis=0)).max() / h**3 / 0.99999  # the NLP at its jerk limit
    lim = Limits(np.array([-1.0]), np.array([1.0]), np.array([10.0]), np.array([jerk]))
    assert shapetime._within_rates(q, h, lim)
    first = int(np.flatnonzero(np.abs(q[:, 0]) > defaults.POSITION_TOL)[-1])
    naive = q[: first + shapetime.REST + 1].copy()
    naive[first + 1 :] = 0.0
    assert np.abs(np.diff(naive, 3, axis=0)).max() / h**3 > 3 * jerk
    out = shapetime._trimmed(q, h, lim)
    assert shapetime._within_rates(out, h, lim)
    assert out.shape[0] > naive.shape[0] and out.shape[0] <= q.shape[0]
    assert np.all(out[-shapetime.REST :] == 0.0)
    np.testing.assert_array_equal(out[: first + 1], q[: first + 1])
