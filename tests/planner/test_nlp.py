import math
import time
from dataclasses import replace

import casadi as ca
import numpy as np
import pytest

import robots
from planner import defaults, guess, nlp, pipeline, verify
from planner.cancel import Cancel
from planner.geometry import Capsule, capsule_clearance
from planner.pipeline import candidates
from robots.base import ContainerGeometry, ContainerPose
from tests.factories import (
    jerk_limited_time,
    post_near_start_spec,
    seed_reference_spec,
    two_posts_spec,
)

ROBOT = robots.get("pa10")


def _endpoints(spec):
    lim = pipeline.limits_of(ROBOT, spec)
    q0 = pipeline.resolve(ROBOT, spec.start, None, "start", lim)
    qf = pipeline.resolve(ROBOT, spec.goal, q0, "goal", lim)
    return q0, qf, lim


def _problem_and_guess(spec, n_segments=6):
    """(q0, qf, lim, the candidate step's problem, its shape on ``n_segments``, the first
    structured guess) of ``spec``."""
    q0, qf, lim = _endpoints(spec)
    prob = candidates.problem(ROBOT, q0, qf, spec, lim)
    shape = nlp.Shape("pa10", n_segments, len(prob.obstacles))
    _, g = guess.candidates(ROBOT, q0, qf, n_segments, lim.velocity, lim.jerk, spec.obstacles)[0]
    return q0, qf, lim, prob, shape, g


def _solve(spec):
    q0, qf, lim = _endpoints(spec)
    return pipeline.solve_nlp(ROBOT, q0, qf, spec, lim, deadline=1e18)[0], lim


def _independent_dense_check(traj, obstacles, lim):
    """1 ms grid, computed here without verify.check: every limit and every capsule."""
    t, (q, qd, _, qddd) = traj.sample(1e-3)
    assert np.all(np.abs(qd) <= lim.velocity * (1 + 1e-6))
    assert np.all(np.abs(traj.jerks) <= lim.jerk * (1 + 1e-6))
    assert np.all(np.abs(qddd) <= lim.jerk * (1 + 1e-6))
    assert np.all(q >= lim.position_lower - 1e-9) and np.all(q <= lim.position_upper + 1e-9)
    a, b, radii = ROBOT.capsules(q, ContainerGeometry())
    clear = (
        min(float(capsule_clearance(a, b, radii, o.a, o.b, o.radius).min()) for o in obstacles)
        if obstacles
        else math.inf
    )
    assert clear >= 0.0
    assert np.degrees(ROBOT.fk(q).tilt.max()) <= 1.0
    return clear


@pytest.fixture(scope="module")
def reference():
    return _solve(seed_reference_spec())


@pytest.mark.slow
def test_reference_case_solves_and_holds_every_limit(reference):
    best, lim = reference
    spec = seed_reference_spec()
    assert best.solution.stats.success
    clear = _independent_dense_check(best.solution.trajectory, spec.obstacles, lim)
    assert clear >= 0.0
    # every capsule checked, floor at z = 0: the seed's 2.7 s (arm links only) is not reachable,
    # see bench/latency.py for the arm-only time; this bounds a regression
    assert best.solution.trajectory.duration < 3.0
    assert best.solution.trajectory.knot_continuity_error() < 1e-6


@pytest.mark.slow
def test_more_segments_never_slower(reference):
    """Six segments and up (fewer leave too few free knots to pass the obstacle: with n
    segments each joint has n - 3 free degrees of freedom)."""
    six = reference[0].solution.trajectory.duration
    seven = _solve(seed_reference_spec(segments=7))[0].solution.trajectory.duration
    eight = _solve(seed_reference_spec(segments=8))[0].solution.trajectory.duration
    assert seven <= six * 1.001
    assert eight <= seven * 1.001


@pytest.mark.slow
def test_without_obstacles_within_2_percent_of_jerk_limited_optimum():
    spec = seed_reference_spec(obstacles=())
    best, lim = _solve(spec)
    q0, qf, _ = _endpoints(spec)
    bound = max(
        jerk_limited_time(d, v, j) for d, v, j in zip(qf - q0, lim.velocity, lim.jerk, strict=True)
    )
    duration = best.solution.trajectory.duration
    assert bound * (1 - 1e-6) <= duration <= 1.02 * bound
    _independent_dense_check(best.solution.trajectory, (), lim)


def test_cache_hit_never_calls_nlpsol(monkeypatch):
    shape = nlp.Shape("pa10", 3, 0, samples_per_segment=2)
    first, hit1 = nlp.get(ROBOT, shape)

    def forbidden(*_a, **_k):
        raise AssertionError("nlpsol called on a cache hit")

    monkeypatch.setattr(ca, "nlpsol", forbidden)
    again, hit2 = nlp.get(ROBOT, shape)
    assert again is first and not hit1 and hit2


def test_parameters_change_without_rebuild():
    """Two different problems through the same built NLP: start, goal, limits are numbers."""
    built, _ = nlp.get(ROBOT, nlp.Shape("pa10", 4, 0, samples_per_segment=2))
    q0 = ROBOT.ik(ContainerPose(np.array([0.6, -0.3, 0.4]), -0.5))
    qf = ROBOT.ik(ContainerPose(np.array([0.6, 0.3, 0.4]), 0.5), reference=q0)
    out = []
    for scale in (1.0, 0.5):
        lim = nlp.Limits.of(ROBOT, velocity_scale=scale)
        prob = nlp.Problem(q0, qf, (), lim, floor=-np.inf)
        g = guess.through_waypoints(np.vstack([q0, qf]), 4, lim.velocity, lim.jerk)
        sol = built.solve(prob, g)
        assert sol.stats.success, sol.stats
        out.append(sol.trajectory.duration)
    assert out[1] > out[0] * 1.3  # half the velocity limit: clearly slower


def test_violated_block_is_named():
    """A guess through the obstacle: the worst row names block, segment and capsule."""
    built, _ = nlp.get(ROBOT, nlp.Shape("pa10", 3, 1, samples_per_segment=2))
    q0 = np.array([-1.2, -1.2, -0.9, -2.5, -0.6, -0.5])
    qf = np.array([0.8, -1.0, -1.4, -2.2, -1.1, -0.6])
    wall = Capsule(np.array([0.8, -0.4, 0.0]), np.array([0.0, 0.8, 0.0]), 0.3)
    lim = nlp.Limits.of(ROBOT)
    prob = nlp.Problem(q0, qf, (wall,), lim, floor=-np.inf)
    g = guess.through_waypoints(np.vstack([q0, qf]), 3, lim.velocity, lim.jerk)
    worst = built.worst_violation(built.pack(g), prob)
    assert worst.block == "clearance" and "vs obstacle 0" in worst.label and worst.amount > 0.01


def test_an_iterate_stopped_short_is_made_consistent_and_verified(reference):
    """What IPOPT leaves at its iteration limit: the reference optimum with its knot positions
    off by about 1e-5 rad. BuiltNLP.salvaged makes it a C2 spline within the limits whose rows
    hold to SALVAGE_VIOLATION, and the candidate step checks that motion on the dense grid and
    says so in a note; a solve stopped at its deadline, or an iterate far from feasible, is not
    salvaged."""
    best, lim = reference
    spec = seed_reference_spec()
    q0, qf, _ = _endpoints(spec)
    prob = candidates.problem(ROBOT, q0, qf, spec, lim)
    traj = best.solution.trajectory
    shape = nlp.Shape("pa10", traj.n_segments, len(prob.obstacles))
    built, _ = nlp.get(ROBOT, shape)
    rng = np.random.default_rng(3)
    knots = traj.positions.copy()
    knots[1:-1] += 1e-5 * rng.normal(size=knots[1:-1].shape)
    off = replace(traj, positions=knots)
    assert off.knot_continuity_error() > 10 * defaults.SOLVE_FEASIBILITY_TOL
    limit = replace(
        best.solution.stats,
        status=nlp.SolveStatus.MAX_ITERATIONS,
        return_status="Maximum_Iterations_Exceeded",
    )
    stopped = replace(best.solution, trajectory=off, stats=limit)
    kept = built.salvaged(stopped, prob)
    assert kept is not None and kept.stats.salvaged and not kept.stats.success
    assert kept.trajectory.knot_continuity_error() < 1e-9
    assert kept.stats.max_violation <= defaults.SALVAGE_VIOLATION
    _independent_dense_check(kept.trajectory, spec.obstacles, lim)
    _, checked = candidates._checked(ROBOT, shape, prob, stopped, spec, lim, math.inf, None)
    sol, _, rep, notes = checked
    assert rep.ok and sol.trajectory.knot_continuity_error() < 1e-9
    assert [n.kind for n in notes] == ["nlp_salvaged"]
    timed_out = replace(stopped, stats=replace(limit, status=nlp.SolveStatus.TIME_LIMIT))
    assert built.salvaged(timed_out, prob) is None
    assert candidates._checked(ROBOT, shape, prob, timed_out, spec, lim, math.inf, None)[1] is None
    # a consistent motion through the post: its clearance rows fail by centimetres
    _, through = guess.candidates(ROBOT, q0, qf, shape.n_segments, lim.velocity, lim.jerk, ())[0]
    assert built.worst_violation(built.pack(through), prob).amount > defaults.SALVAGE_VIOLATION
    assert built.salvaged(replace(stopped, trajectory=through), prob) is None


def test_a_salvaged_coarse_stage_starts_the_full_stage(monkeypatch):
    """A coarse stage that IPOPT left at its iteration limit, salvaged, starts the full stage
    from its iterate with the approximate Hessian, as a converged one does (on the UR5 example
    16 full iterations instead of 119 from the raw guess with the exact Hessian); a coarse
    stage that failed outright leaves the full stage to start from the guess."""
    spec = seed_reference_spec()
    _, _, lim, prob, shape, g = _problem_and_guess(spec)
    pre = nlp.coarse_stage(ROBOT, shape, prob, g)
    assert pre.stats.success
    starts = []
    solve = nlp.BuiltNLP.solve

    def spy(self, prob, guess, *a, exact=False, **k):
        starts.append((guess, exact))
        return solve(self, prob, guess, *a, exact=exact, **k)

    monkeypatch.setattr(nlp.BuiltNLP, "solve", spy)
    limit = replace(pre.stats, status=nlp.SolveStatus.MAX_ITERATIONS, salvaged=True)
    nlp.full_stage(ROBOT, shape, prob, g, replace(pre, stats=limit))
    failed = replace(pre.stats, status=nlp.SolveStatus.FAILED)
    nlp.full_stage(ROBOT, shape, prob, g, replace(pre, stats=failed))
    (salvaged_start, salvaged_exact), (failed_start, failed_exact) = starts
    assert salvaged_start is pre.trajectory and not salvaged_exact
    assert failed_start is g and failed_exact


def test_a_stage_left_unbuilt_at_its_deadline_is_not_built_to_be_salvaged():
    """A stage that affordable() left unbuilt has nothing to salvage, and asking for its NLP
    would build it past the deadline (random scene 32 answered 11.7 s late that way)."""
    from planner import cache, runtime

    spec = seed_reference_spec()
    _, _, lim, prob, shape, g = _problem_and_guess(spec, 9)
    rt = runtime.Runtime(processes=1)
    try:
        unbuilt = nlp._unbuilt(g)
        assert not nlp.salvageable(unbuilt)
        out = candidates._checked(ROBOT, shape, prob, unbuilt, spec, lim, 0.0, rt)
        assert out[1] is None and cache.key(ROBOT, shape) not in rt.nlps
    finally:
        rt.close()


def test_solution_states_are_consistent_with_the_dense_check(reference):
    best, lim = reference
    rep = verify.check(
        ROBOT,
        verify.Samples.of_spline(best.solution.trajectory),
        seed_reference_spec().obstacles,
        lim,
    )
    assert rep.ok, rep.failures
    assert rep.min_clearance >= 0.0 and rep.velocity_ratio.max() <= 1 + 1e-6


def test_staged_solve_is_at_least_as_fast_as_the_direct_one(monkeypatch):
    """The coarse NLP first, then the full one from its solution: on the reference case from
    the 'inward' guess it lands on an optimum at least as fast as the one the full NLP finds
    alone (the same one, or, measured, 2.883 against 4.045 s); its stats add up both stages (the
    function-evaluation time is part of each call's time); a second staged solve builds
    nothing."""
    spec = seed_reference_spec()
    q0, qf, lim = _endpoints(spec)
    prob = nlp.Problem(q0, qf, spec.obstacles, lim)
    shape = nlp.Shape("pa10", 6, 1)
    name, g = guess.candidates(ROBOT, q0, qf, 6, lim.velocity, lim.jerk, spec.obstacles)[0]
    assert name == "inward"
    direct, _ = nlp.get(ROBOT, shape)
    alone = direct.solve(prob, g)
    coarse, _ = nlp.get(ROBOT, nlp.coarse(shape))
    pre = coarse.solve(prob, g)
    polish = direct.solve(prob, pre.trajectory)
    monkeypatch.setattr(ca, "nlpsol", lambda *_a, **_k: pytest.fail("nlpsol on a cache hit"))
    staged = nlp.solve_staged(ROBOT, shape, prob, g)
    assert alone.stats.success and staged.stats.success
    assert staged.trajectory.duration <= alone.trajectory.duration + 1e-4
    assert staged.stats.iterations == pre.stats.iterations + polish.stats.iterations
    for st in (pre.stats, polish.stats, staged.stats):  # CasADi's share of each IPOPT call
        assert 0.0 < st.eval_time < st.solve_time
    assert polish.stats.iterations < alone.stats.iterations
    assert staged.stats.cache_hit
    _independent_dense_check(staged.trajectory, spec.obstacles, lim)


def test_the_full_nlp_hessian_leaves_out_only_the_clearance_curvature():
    """BuiltNLP._hessians against CasADi's exact Hessian of the whole Lagrangian at a packed
    guess and random multipliers: the exact variant (summed block by block) equal to it; the
    other equal once the clearance multipliers are zeroed, and blind to the clearance
    multipliers alone (which do curve the exact one); the coarse NLP keeps the exact Hessian."""
    spec = seed_reference_spec()
    q0, qf, lim = _endpoints(spec)
    prob = nlp.Problem(q0, qf, spec.obstacles, lim)
    built = nlp.BuiltNLP(ROBOT, nlp.Shape("pa10", 3, 1, samples_per_segment=2))
    assert nlp.coarse(built.shape).clearance_curvature and not built.shape.clearance_curvature
    x, p, f, g = (built._problem[k] for k in ("x", "p", "f", "g"))
    lam_f, lam_g = ca.SX.sym("lam_f"), ca.SX.sym("lam_g", built.n_g)
    exact = ca.Function(
        "exact", [x, p, lam_f, lam_g], [ca.hessian(lam_f * f + ca.dot(lam_g, g), x)[0]]
    )
    _, start = guess.candidates(ROBOT, q0, qf, 3, lim.velocity, lim.jerk, spec.obstacles)[0]
    xv, pv = built.pack(start), built.parameters(prob)
    clear = np.concatenate([np.full(len(b.rows), b.name == "clearance") for b in built.blocks])
    lam = np.random.default_rng(3).normal(size=built.n_g)

    def full(fn, lf, lg):  # the symmetric matrix from the upper triangle IPOPT takes
        h = np.asarray(ca.DM(fn(xv, pv, lf, lg)))
        return np.triu(h) + np.triu(h, 1).T

    summed, approx = (built._hessians()[k] for k in (True, False))  # summed block by block
    np.testing.assert_allclose(full(summed, 0.7, lam), full(exact, 0.7, lam), atol=1e-9)
    np.testing.assert_allclose(
        full(approx, 1.0, lam), full(exact, 1.0, np.where(clear, 0.0, lam)), atol=1e-9
    )
    only_clear = np.where(clear, lam, 0.0)
    assert np.abs(full(exact, 0.0, only_clear)).max() > 1e-3
    assert np.abs(full(approx, 0.0, only_clear)).max() == 0.0


def test_guesses_that_meet_in_one_coarse_optimum_end_in_one_full_optimum():
    """On the reference case the 'inward' and 'inward-deep' guesses end their coarse stages on
    one optimum (nlp.same_optimum), 'retracted' on another; the full stages from the first two
    end where each other's do, so the planner loses nothing by solving only one of them."""
    spec = seed_reference_spec()
    q0, qf, lim = _endpoints(spec)
    prob = nlp.Problem(q0, qf, spec.obstacles, lim)
    shape = nlp.Shape("pa10", 6, 1)
    cands = dict(guess.candidates(ROBOT, q0, qf, 6, lim.velocity, lim.jerk, spec.obstacles))
    pres = {k: nlp.coarse_stage(ROBOT, shape, prob, g) for k, g in cands.items()}
    assert nlp.same_optimum(pres["inward"], pres["inward-deep"])
    assert not nlp.same_optimum(pres["inward"], pres["retracted"])
    a, b = (
        nlp.full_stage(ROBOT, shape, prob, cands[k], pres[k]) for k in ("inward", "inward-deep")
    )
    assert a.stats.success and b.stats.success
    assert np.max(np.abs(a.x - b.x)) < 1e-6
    assert b.stats.iterations == pres["inward-deep"].stats.iterations + (
        a.stats.iterations - pres["inward"].stats.iterations
    )  # the same full stage


def test_a_solve_out_of_approximate_iterations_is_finished_with_the_exact_hessian(monkeypatch):
    """With the approximate Hessian capped at 5 iterations, the full NLP from the coarse
    solution is finished by the exact one from where it stopped: the same optimum as the
    default solve, the iterations of both counted."""
    spec = seed_reference_spec()
    q0, qf, lim = _endpoints(spec)
    prob = nlp.Problem(q0, qf, spec.obstacles, lim)
    shape = nlp.Shape("pa10", 6, 1)
    _, g = guess.candidates(ROBOT, q0, qf, 6, lim.velocity, lim.jerk, spec.obstacles)[0]
    coarse, _ = nlp.get(ROBOT, nlp.coarse(shape))
    start = coarse.solve(prob, g).trajectory
    default, _ = nlp.get(ROBOT, shape)
    ref = default.solve(prob, start)
    monkeypatch.setattr(defaults, "APPROX_HESSIAN_MAX_ITER", 5)
    capped = nlp.BuiltNLP(ROBOT, shape).solve(prob, start)
    assert ref.stats.success and capped.stats.success
    assert capped.stats.iterations > 5
    assert capped.trajectory.duration == pytest.approx(ref.trajectory.duration, abs=1e-4)


def test_a_tilt_between_the_samples_is_solved_again_tighter():
    """The NLP holds the tilt at its samples only. With the post next to the start, its optimum
    tilts the container 1.026 deg between two samples (tolerance 1 deg); the planner solves it
    again from that solution with the tilt tolerance scaled down by the overshoot, and keeps
    the request's tolerance for the dense check."""
    spec = post_near_start_spec()
    q0, qf, lim = _endpoints(spec)
    prob = nlp.Problem(q0, qf, spec.obstacles, lim)
    shape = nlp.Shape("pa10", 6, 1)
    _, g = guess.candidates(ROBOT, q0, qf, 6, lim.velocity, lim.jerk, spec.obstacles)[0]
    plain = nlp.solve_staged(ROBOT, shape, prob, g)
    assert plain.stats.success
    _, (q, *_) = plain.trajectory.sample(1e-3)
    assert np.degrees(ROBOT.fk(q).tilt.max()) > 1.0  # what this test is about
    best, _ = _solve(spec)
    assert best.limits.tilt_tolerance < lim.tilt_tolerance
    assert best.limits.clearance_margin == lim.clearance_margin
    assert any(n.kind == "nlp_tightened" and n.faults for n in best.notes)
    _independent_dense_check(best.solution.trajectory, spec.obstacles, lim)
    assert best.solution.trajectory.duration < plain.trajectory.duration + 0.05


def test_a_tightened_re_solve_stopped_short_is_salvaged(monkeypatch):
    """The tightened re-solve of a solution that tilts too far between the samples may itself
    stop at IPOPT's iteration limit (random scene 32: every guess's did, 0.45-0.50 mm inside the
    clearance margin); its nearly feasible iterate is salvaged and checked like the first one.
    Here the re-solve of the post-near-start case is made to end so, its knots 1e-6 rad off."""
    spec = post_near_start_spec()
    _, _, lim, prob, shape, g = _problem_and_guess(spec)
    plain = nlp.solve_staged(ROBOT, shape, prob, g)
    solve = nlp.BuiltNLP.solve

    def stopped_short(self, *a, **k):
        sol = solve(self, *a, **k)
        traj = sol.trajectory
        knots = traj.positions.copy()
        knots[1:-1] += 1e-6
        stats = replace(sol.stats, status=nlp.SolveStatus.MAX_ITERATIONS)
        return replace(sol, trajectory=replace(traj, positions=knots), stats=stats)

    monkeypatch.setattr(nlp.BuiltNLP, "solve", stopped_short)
    sol, used, rep, notes = candidates._verified(
        ROBOT, shape, prob, plain, spec, lim, math.inf, None
    )
    assert rep.ok and sol.stats.salvaged and used.tilt_tolerance < lim.tilt_tolerance
    (tight,) = [n for n in notes if n.kind == "nlp_tightened"]
    assert "salvaged" in tight.text
    _independent_dense_check(sol.trajectory, spec.obstacles, lim)


def test_tightening_mends_only_what_lies_between_the_samples():
    """A joint limit failure is not tightened (the NLP bounds joints soundly); a clearance or
    floor failure raises the margin; a tilt scales the tolerance by its overshoot."""
    lim = nlp.Limits.of(ROBOT)

    def report(kinds, tilt=0.0):
        n = len(ROBOT.joint_names)
        faults = tuple(verify.Fault(k, "x", 1.1, 1.0, f"a {k} fault") for k in kinds)
        return verify.Report(np.zeros(n), np.zeros(n), 0.0, 0.1, "", tilt, faults)

    assert pipeline.tightened(lim, lim, report(["velocity"])) is None
    assert pipeline.tightened(lim, lim, report([])) is None
    out = pipeline.tightened(lim, lim, report(["tilt", "clearance"], tilt=1.1 * lim.tilt_tolerance))
    assert out.tilt_tolerance == pytest.approx(lim.tilt_tolerance * 0.98 / 1.1)
    assert out.clearance_margin == pytest.approx(lim.clearance_margin + 0.01)
    assert pipeline.tightened(lim, lim, report(["tilt", "jerk"])) is None
    floor = pipeline.tightened(lim, lim, report(["floor"]))
    assert floor.tilt_tolerance == lim.tilt_tolerance
    assert floor.clearance_margin == pytest.approx(lim.clearance_margin + 0.01)


def test_a_solve_stops_at_its_deadline():
    """IPOPT's iteration callback stops a solve whose deadline has passed: status TIME_LIMIT at
    its first iteration, not a success; without a deadline the same solve succeeds."""
    spec = seed_reference_spec()
    q0, qf, lim = _endpoints(spec)
    prob = nlp.Problem(q0, qf, spec.obstacles, lim)
    built, _ = nlp.get(ROBOT, nlp.coarse(nlp.Shape("pa10", 6, 1)))
    _, g = guess.candidates(ROBOT, q0, qf, 6, lim.velocity, lim.jerk, spec.obstacles)[0]
    late = built.solve(prob, g, deadline=time.perf_counter())
    assert late.stats.status is nlp.SolveStatus.TIME_LIMIT
    assert late.stats.return_status == "User_Requested_Stop"
    assert late.stats.iterations <= 1 and not late.stats.success
    assert built.solve(prob, g).stats.success
    stop = Cancel()
    stop.set()
    try:
        stopped = built.solve(prob, g, cancel=stop)  # a request given up stops its solves too
    finally:
        stop.close()
    assert stopped.stats.status is nlp.SolveStatus.TIME_LIMIT and stopped.stats.iterations <= 1


def test_a_solve_stops_after_its_iteration_budget():
    """An iteration budget stops a solve whatever the machine's load (method "nlp"'s first
    start): status TIME_LIMIT after that many iterations, where the whole solve takes more; the
    budget does not carry over to the next solve of the same NLP."""
    spec = seed_reference_spec()
    q0, qf, lim = _endpoints(spec)
    prob = nlp.Problem(q0, qf, spec.obstacles, lim)
    built, _ = nlp.get(ROBOT, nlp.coarse(nlp.Shape("pa10", 6, 1)))
    _, g = guess.candidates(ROBOT, q0, qf, 6, lim.velocity, lim.jerk, spec.obstacles)[0]
    full = built.solve(prob, g)
    assert full.stats.success and full.stats.iterations > 8
    short = built.solve(prob, g, iterations=5)
    assert short.stats.status is nlp.SolveStatus.TIME_LIMIT and not short.stats.success
    assert short.stats.iterations == 5
    again = built.solve(prob, g)
    assert again.stats.success and again.stats.iterations == full.stats.iterations


def test_a_build_that_would_end_past_the_deadline_is_not_begun():
    """A build cannot be stopped, so a stage whose NLP is not built and whose build (estimated
    from its family's slowest seconds per segment in this process) would end past the deadline
    is not begun: status TIME_LIMIT, nothing built; with time enough, or with the NLP built,
    the stage solves. The plan then stops as at its deadline, saying why."""
    from planner.runtime import Runtime

    spec = seed_reference_spec()
    q0, qf, lim = _endpoints(spec)
    prob = nlp.Problem(q0, qf, (), lim)
    _, g4 = guess.candidates(ROBOT, q0, qf, 4, lim.velocity, lim.jerk, ())[0]
    _, g5 = guess.candidates(ROBOT, q0, qf, 5, lim.velocity, lim.jerk, ())[0]
    rt = Runtime(processes=1, library_size=0)
    small, five = nlp.coarse(nlp.Shape("pa10", 4, 0)), nlp.coarse(nlp.Shape("pa10", 5, 0))
    assert nlp.affordable(ROBOT, five, time.perf_counter(), rt)  # its family never built
    built, _ = nlp.get(ROBOT, small, rt)
    rate = built.build_time / 4
    assert rate > 0.0
    soon = time.perf_counter() + 0.5 * rate * 5
    assert not nlp.affordable(ROBOT, five, soon, rt)
    assert nlp.affordable(ROBOT, five, math.inf, rt)
    assert nlp.affordable(ROBOT, small, time.perf_counter(), rt)  # built: nothing to wait for
    out = nlp.coarse_stage(ROBOT, nlp.Shape("pa10", 5, 0), prob, g5, soon, rt)
    assert out.stats.status is nlp.SolveStatus.TIME_LIMIT and out.stats.return_status == (
        nlp.NOT_BUILT
    )
    assert rt.nlps.builds == 1 and not out.stats.success
    full = nlp.full_stage(ROBOT, nlp.Shape("pa10", 5, 0), prob, g5, out, soon, rt)
    assert full is out  # the stage after a stopped one stops too
    ok = nlp.coarse_stage(ROBOT, nlp.Shape("pa10", 4, 0), prob, g4, soon + 60.0, rt)
    assert ok.stats.success and rt.nlps.builds == 1


@pytest.mark.slow
def test_two_posts_solve_faster_through_their_bearings():
    """Scene 4 of bench/scenes.py: the mid-way detours alone found 5.722 s; a waypoint at each
    post's bearing finds 4.320 s (this optimum moves with the 4th digit of the posts: 5.302 s
    rounded to 0.1 mm, so the bound is the old result), verified here on a 1 ms grid without
    verify.check. (Since a coarse stage left at its iteration limit starts the full stage
    salvaged, guess inward-deep finds 4.123 s, faster still: the bearings' motion need not be
    the fastest, only below the detours'.)"""
    spec = two_posts_spec()
    q0, qf, lim = _endpoints(spec)
    found = pipeline.solve_nlp(ROBOT, q0, qf, spec, lim, deadline=1e18)
    bearings = [c for c in found if c.name.startswith("bearings")]
    assert bearings and bearings[0].solution.trajectory.duration < 5.7
    assert found[0].solution.trajectory.duration <= bearings[0].solution.trajectory.duration
    for c in (found[0], bearings[0]):
        _independent_dense_check(c.solution.trajectory, spec.obstacles, lim)
