import dataclasses
import math

import numpy as np
import pytest

import robots
from planner import errors, pipeline
from planner.geometry import Capsule
from planner.slosh import Container
from planner.spec import JointTarget, Suppression
from robots.base import ContainerPose
from tests.factories import (
    SCENE_14,
    SEED_PENDULUM,
    post_near_start_spec,
    random_scene_2_spec,
    random_scene_38_spec,
    seed_reference_spec,
    two_posts_spec,
)


def test_unreachable_goal_names_the_problem():
    spec = seed_reference_spec(goal=ContainerPose(np.array([2.0, 0.5, 0.2]), 0.0))
    with pytest.raises(
        errors.UnreachableGoal, match=r"goal pose \(2.000, 0.500, 0.200\).*reaches"
    ) as e:
        pipeline.plan(spec)
    assert e.value.code == "unreachable_goal"


def test_start_inside_an_obstacle():
    post = Capsule(np.array([0.3, -1.0, 0.0]), np.array([0.3, -1.0, 0.5]), 0.03)
    spec = seed_reference_spec(obstacles=(post,))
    with pytest.raises(errors.StartInCollision, match="container .* obstacle 0") as e:
        pipeline.plan(spec)
    assert e.value.code == "start_in_collision"


def test_goal_below_the_floor():
    spec = seed_reference_spec(goal=ContainerPose(np.array([0.7, 0.5, 0.05]), 0.0))
    with pytest.raises(errors.GoalInCollision, match="floor"):
        pipeline.plan(spec)


@pytest.mark.parametrize(
    ("overrides", "match"),
    [
        ({"velocity_scale": 0.0}, "velocity_scale"),
        ({"velocity_scale": 2.0}, "velocity_scale"),
        ({"tilt_tolerance": 0.0}, "tilt"),
        ({"clearance_margin": -0.01}, "margin"),
    ],
)
def test_contradictory_limits(overrides, match):
    with pytest.raises(errors.Infeasible, match=match) as e:
        pipeline.plan(seed_reference_spec(**overrides))
    assert e.value.code == "infeasible"


def test_contradictory_joint_limits_name_the_joint():
    import robots
    from planner import nlp

    robot = robots.get("pa10")
    lim = nlp.Limits.of(robot)
    bad = dataclasses.replace(lim, jerk=np.array([15, 15, 0.0, 15, 15, 15]))
    with pytest.raises(errors.Infeasible, match="joint E1: jerk"):
        pipeline.validate_limits(robot, bad)
    swapped = dataclasses.replace(lim, position_lower=lim.position_upper)
    with pytest.raises(errors.Infeasible, match="joint S1"):
        pipeline.validate_limits(robot, swapped)


def test_joint_targets_are_checked():
    with pytest.raises(errors.InvalidInput, match="6 values"):
        pipeline.plan(seed_reference_spec(start=JointTarget(np.zeros(5))))
    with pytest.raises(errors.UnreachableStart, match="joint S2"):
        pipeline.plan(seed_reference_spec(start=JointTarget(np.array([0, 2.0, -1, 0, 0, 0]))))
    with pytest.raises(errors.UnreachableStart, match="tilts"):
        pipeline.plan(seed_reference_spec(start=JointTarget(np.array([0, -1.0, -1, 0, 0.3, 0]))))


def test_unknown_method_and_robot():
    with pytest.raises(errors.InvalidInput, match="method"):
        pipeline.plan(seed_reference_spec(suppression=Suppression("magic")))
    with pytest.raises(errors.InvalidInput, match="known: pa10, panda, ur5"):
        pipeline.plan(seed_reference_spec(robot="kuka"))


def test_pendulum_of_container_is_the_first_mode():
    c = Container(radius=0.075, fill_height=0.17)
    p = pipeline.pendulum_of(c)
    assert p.omega == pytest.approx(
        math.sqrt(9.81 * 1.8412 / 0.075 * math.tanh(1.8412 * 0.17 / 0.075)), rel=1e-4
    )
    assert pipeline.pendulum_of(SEED_PENDULUM) is SEED_PENDULUM


def test_obstacles_out_of_reach_do_not_enter_the_nlp():
    import robots

    robot = robots.get("pa10")
    far = Capsule(np.array([5.0, 0.0, 0.0]), np.array([5.0, 0.0, 1.0]), 0.1)
    near = Capsule(np.array([0.5, -0.3, 0.0]), np.array([0.5, -0.3, 1.0]), 0.05)
    spec = seed_reference_spec(obstacles=(far, near))
    assert pipeline.reachable(robot, spec, 0.01) == (near,)
    # a wider container reaches further: an obstacle just out of the cup's reach enters
    edge = robot.reach(spec.container) + 0.05 + 0.02
    just = Capsule(np.array([0.0, edge, 0.0]), np.array([0.0, edge, 1.0]), 0.05)
    pot = Container(radius=0.2, fill_height=0.1, height=0.3)
    assert pipeline.reachable(robot, seed_reference_spec(obstacles=(just,)), 0.01) == ()
    assert pipeline.reachable(robot, seed_reference_spec(obstacles=(just,), liquid=pot), 0.01)


@pytest.mark.slow
def test_retiming_for_shaping_holds_the_limits_and_still_cancels_the_sway(monkeypatch):
    """The reference case with ZVD: shaped as solved, S1 exceeds its limit (x1.37); the re-timed
    and shaped motion holds every limit on the dense grid, is the shaping of the unshaped motion
    it returns, and still cancels the sway (the shaper acts on any motion)."""
    from planner import verify

    spec = seed_reference_spec(suppression=Suppression("shape", "zvd", "zvd"))
    robot, pend = robots.get("pa10"), pipeline.pendulum_of(spec.liquid)
    lim = pipeline.limits_of(robot, spec)
    q0, qf = pipeline.endpoints(robot, spec, lim)
    cand = pipeline.solve_nlp(robot, q0, qf, spec, lim, math.inf)[0]
    dt, _ = pipeline.fine_dt(spec.sample_period)
    traj = cand.solution.trajectory
    original = verify.Samples.of_spline(traj.on_grid(spec.sample_period), dt)
    trans, rot = pipeline.shapers_for(robot, spec, pend, original)
    as_solved = pipeline.post_shape(robot, original, spec, dt, trans, rot)
    assert verify.check(robot, as_solved, spec.obstacles, lim).velocity_ratio.max() > 1.3

    window = int(math.ceil(trans.duration / dt))
    found = pipeline.retime_for_shaping(
        robot, traj, spec, lim, pend, dt, trans, rot, window, math.inf
    )
    assert found is not None
    final, report, unshaped, _, sway, _ = found
    again = verify.check(robot, final, spec.obstacles, lim, floor=spec.floor)
    assert again.ok and report.ok
    assert again.velocity_ratio.max() <= 1.0 + 1e-6 and again.jerk_ratio.max() <= 1.0 + 1e-6
    np.testing.assert_allclose(
        pipeline.post_shape(robot, unshaped, spec, dt, trans, rot).q, final.q, atol=1e-12
    )
    period = 2 * math.pi / pend.omega
    assert final.times[-1] - original.times[-1] <= 1.15 * period
    assert sway.residual == pipeline.sway_of(robot, final.q, dt, pend).residual
    assert sway.residual <= 0.01 * pipeline.sway_of(robot, original.q, dt, pend).residual
    # a near repeat starts from the stretch found and stops at its first verified motion once
    # that is as fast as the one found (the fixed point would only iterate on without a gain)
    from planner.pipeline import method_shape

    shaped = []
    monkeypatch.setattr(
        method_shape, "post_shape", lambda *a, **k: shaped.append(1) or pipeline.post_shape(*a, **k)
    )
    args = (robot, traj, spec, lim, pend, dt, trans, rot, window, math.inf)
    on = pipeline.retime_for_shaping(*args, start=found[5], iterations=6)
    runs, shaped[:] = len(shaped), []
    stop = pipeline.retime_for_shaping(*args, start=found[5], iterations=6, enough=final.times[-1])
    assert on is not None and stop is not None
    assert stop[3] == 1 and len(shaped) <= 2 < runs  # one iteration (and its finishing stretch)
    assert stop[0].times[-1] <= final.times[-1] and stop[1].ok


@pytest.mark.slow
def test_a_shaped_motion_that_needs_a_large_slow_down_is_refused():
    """The seed's wrist_and_yaw decomposition with the post: from the 'retracted' optimum the
    shaped wrist path passes a wrist singularity (E2/W2 jerk about 256 x their limits), which
    only a 6.4 x uniform slow-down would fix. The planner refuses that (it once returned a 782 s
    motion) and says why, instead of returning a verified but useless trajectory."""
    spec = seed_reference_spec(
        suppression=Suppression("shape", "zvd", "zv2lin", "wrist_and_yaw"), deadline=120.0
    )
    limit = r"only a [\d.]+ x slow-down would hold the limits \(at most 2.0 x is tried\)"
    with pytest.raises(errors.VerificationFailed, match=limit):
        pipeline.plan(spec)


@pytest.mark.slow
def test_a_shaped_path_no_re_solve_mends_is_slowed_until_it_keeps_inside():
    """Random scene 38 was a 422 verification_failed: the NLP's motion verifies, the shaped path
    swings E1 past -137 deg, and the re-solve with E1's bound moved inside stops at IPOPT's
    iteration limit. Now the NLP motion is slowed uniformly until its shaped path keeps inside
    (the shaping strays less from a slower path), and that motion is verified."""
    result = pipeline.plan(random_scene_38_spec())
    slowed = [n for n in result.notes if n.kind == "slowed" and "re-solve" in n.text]
    assert slowed and slowed[0].faults, [str(n) for n in result.notes]
    m = result.metrics
    assert m.min_clearance >= 0.0 and m.max_tilt_deg <= 1.0
    assert m.max_velocity_ratio <= 1.0 + 1e-6 and m.max_jerk_ratio <= 1.0 + 1e-6
    assert m.residual_sway_deg <= 0.05 * m.residual_sway_unshaped_deg


def test_the_shaped_path_strays_less_from_a_slower_motion():
    """What slowed_clear relies on: shaping averages the container's path over the shaper's
    duration, so its distance from the NLP's path falls faster than the slow-down (the
    reference case: 71 mm at full speed, 26 mm 2 x slower)."""
    from planner import verify
    from planner.pipeline.method_shape import post_shape, shapers_for, slowed_down

    spec = seed_reference_spec(suppression=Suppression("shape"))
    robot = robots.get("pa10")
    lim = pipeline.limits_of(robot, spec)
    q0, qf = pipeline.endpoints(robot, spec, lim)
    traj = pipeline.solve_nlp(robot, q0, qf, spec, lim, deadline=math.inf)[0].solution.trajectory
    dt = 0.002
    trans, rot = shapers_for(robot, spec, SEED_PENDULUM, verify.Samples.of_spline(traj, dt))
    strays = []
    for k in (1.0, 1.5, 2.0):
        unshaped = slowed_down(traj, k, dt, spec)
        shaped = post_shape(robot, unshaped, spec, dt, trans, rot)
        p_u = robot.fk(unshaped.q).container_position
        p_s = robot.fk(shaped.q).container_position
        strays.append(np.linalg.norm(p_s[:, None] - p_u[None], axis=2).min(axis=1).max())
    assert strays[0] > 0.02  # the premise: shaping moves this path by centimetres
    assert strays[1] < strays[0] / 1.5 and strays[2] < strays[0] / 2.0


def test_a_plan_whose_nlp_tilts_between_samples_is_returned_verified():
    """Before the re-solve this request was a 422 (every guess's optimum tilted 1.026 deg
    between samples); now it plans, within the request's tilt tolerance, and says how."""
    result = pipeline.plan(post_near_start_spec(suppression=Suppression("shape")))
    assert result.metrics.max_tilt_deg <= 1.0
    assert result.metrics.min_clearance >= 0.0
    assert result.metrics.max_velocity_ratio <= 1.0 + 1e-6
    assert result.metrics.max_jerk_ratio <= 1.0 + 1e-6
    assert result.metrics.residual_sway_deg <= 0.05 * result.metrics.residual_sway_unshaped_deg
    assert any(n.kind == "nlp_tightened" and n.faults for n in result.notes)


@pytest.mark.slow
def test_a_request_no_guess_solves_ends_at_its_deadline():
    """Two posts that no structured guess solves within 2 s (the planner needs 5-10 s here):
    the plan ends as a deadline error soon after its deadline, because the solves under way in
    the guess workers are stopped too (before, one ran on, up to IPOPT's own 10 s limit)."""

    import robots
    from planner import defaults, nlp
    from planner.runtime import Runtime

    spec = two_posts_spec(SCENE_14, deadline=2.0)
    shape = nlp.Shape("pa10", spec.segments, 2)
    warm = [("pa10", s) for s in (shape, nlp.coarse(shape))]
    rt = Runtime(defaults.GUESS_PROCESSES, warm=warm)
    for _, s in warm:  # built beforehand, here and in the workers: a build cannot be stopped
        nlp.get(robots.get("pa10"), s, rt)
    rt.workers.start()
    try:
        with pytest.raises(errors.DeadlineExceeded):
            pipeline.plan(spec, rt)
    finally:
        rt.close()


@pytest.mark.slow
def test_too_few_segments_round_an_obstacle_say_so():
    """Three cubic segments cannot take the upright container round the post from any guess:
    the error says to use more segments and names the field."""
    with pytest.raises((errors.SolverFailed, errors.Infeasible), match="try 6 or more") as e:
        pipeline.plan(seed_reference_spec(segments=3))
    assert e.value.field == "segments"


@pytest.mark.slow
def test_a_scene_six_segments_miss_plans_on_more_and_a_miss_says_it_was_one(monkeypatch):
    """Random scene 2, whose 6-segment NLP converges from no guess. Without the salvage of
    nearly feasible iterates: a request that sets 6 segments gets 6 only, and its error says the
    path search found a way (the scene is feasible, the planner missed it); left to the planner,
    the same scene plans on more segments. With it (the default), the 6-segment request plans
    from an iterate that IPOPT left at its iteration limit, verified on the dense grid, and on 6
    segments: the 8-segment plan kept for near repeats is not its warm start."""
    from planner import defaults, runtime

    rt = runtime.Runtime(processes=1)  # every solve in this process, which the patch reaches
    try:
        monkeypatch.setattr(defaults, "SALVAGE_VIOLATION", -1.0)  # nothing is salvaged
        with pytest.raises(errors.SolverFailed, match="path search found a collision-free path"):
            pipeline.plan(random_scene_2_spec(segments=6), rt)
        result = pipeline.plan(random_scene_2_spec(), rt)
        assert len(result.knot_times) - 1 in defaults.MORE_SEGMENTS
        assert any(n.kind == "initial_guess" for n in result.notes)
        monkeypatch.undo()
        six = pipeline.plan(random_scene_2_spec(segments=6), rt)
        assert len(six.knot_times) == 7
    finally:
        rt.close()


def test_a_shaped_path_out_of_a_joint_range_moves_that_bound_inside_the_path():
    from planner import defaults, nlp
    from planner.pipeline.method_shape import _inside

    robot = robots.get("pa10")
    lim = nlp.Limits.of(robot)
    q = np.linspace(lim.position_lower[2] + 0.01, 0.3, 50)  # E1 near its lower bound
    tight, side = _inside(lim, 2, q)
    assert side == "lower"
    assert tight.position_lower[2] == pytest.approx(q.min() + defaults.SHAPED_LIMIT_STEP)
    np.testing.assert_array_equal(tight.position_upper, lim.position_upper)
    others = [j for j in range(robot.n_joints) if j != 2]
    np.testing.assert_array_equal(tight.position_lower[others], lim.position_lower[others])
    tight, side = _inside(lim, 0, np.linspace(-0.2, lim.position_upper[0] - 0.02, 50))
    assert side == "upper"
    assert tight.position_upper[0] == pytest.approx(
        lim.position_upper[0] - 0.02 - defaults.SHAPED_LIMIT_STEP
    )


@pytest.mark.slow
def test_without_time_for_the_retiming_nlp_the_iteration_alone_repairs(monkeypatch):
    """The re-timing NLP's build cannot be stopped, so it is skipped when the deadline leaves too
    little time: the fixed-point re-timing alone then repairs the shaped motion (verified, slower:
    3.89 against 3.68 s on the reference case with ZVD) and the notes say why."""
    from planner import defaults

    monkeypatch.setattr(defaults, "SHAPE_TIMING_SOLVE_BUDGET", 1e6)
    res = pipeline.plan(seed_reference_spec(suppression=Suppression("shape", "zvd", "zvd")))
    (repair,) = [n for n in res.notes if n.kind == "shaping_retimed"]
    assert {f.kind for f in repair.faults} <= {"velocity", "jerk"} and repair.faults
    assert "re-timed the NLP motion before shaping" in repair.text
    assert "the re-timing NLP was skipped" in repair.text
    m = res.metrics
    assert m.max_velocity_ratio <= 1.0 + 1e-6 and m.max_jerk_ratio <= 1.0 + 1e-6
    assert m.residual_sway_deg < 0.01 * m.residual_sway_unshaped_deg


@pytest.mark.slow
def test_a_faster_retiming_within_the_residual_tolerance_is_kept():
    """Method shape with ZV on the reference case: the re-timing NLP's motion (3.24 s) leaves
    1.5 deg of residual sway, more than 1.25 x the unrepaired shaped motion's 1.16 deg, so by
    default the fixed point's slower motion (3.63 s, 0.71 deg) is returned; a request that
    accepts 2 deg of residual gets the faster one, within its tolerance, and says which."""
    sup = Suppression("shape", "zv", "zv")
    default = pipeline.plan(seed_reference_spec(suppression=sup))
    lax = pipeline.plan(
        seed_reference_spec(suppression=dataclasses.replace(sup, residual_tolerance_deg=2.0))
    )
    assert lax.metrics.motion_time < 0.95 * default.metrics.motion_time
    assert default.metrics.residual_sway_deg < lax.metrics.residual_sway_deg <= 2.0
    (repair,) = [n.text for n in lax.notes if n.kind == "shaping_retimed"]
    assert "its shaped motion ends first" in repair
    (repair,) = [n.text for n in default.notes if n.kind == "shaping_retimed"]
    assert "was refused: residual" in repair


@pytest.mark.slow
def test_the_two_re_timings_run_side_by_side(monkeypatch):
    """The re-timing NLP runs on a thread of its own while the fixed point runs: here the fixed
    point waits (at most 60 s) for the NLP to have begun, which it never would if the two ran
    one after the other; the plan is the one they give in turn (3.68 s, the NLP's)."""
    import threading

    from planner import runtime
    from planner.pipeline import method_shape

    begun, seen = threading.Event(), {}
    timed, fixed = method_shape.timed_for_shaping, method_shape.retime_for_shaping

    def timed_seen(*args, **kwargs):
        seen["nlp"] = threading.current_thread()
        begun.set()
        return timed(*args, **kwargs)

    def fixed_seen(*args, **kwargs):
        seen["side by side"] = begun.wait(60.0)
        seen["fixed point"] = threading.current_thread()
        return fixed(*args, **kwargs)

    monkeypatch.setattr(method_shape, "timed_for_shaping", timed_seen)
    monkeypatch.setattr(method_shape, "retime_for_shaping", fixed_seen)
    spec = seed_reference_spec(suppression=Suppression("shape", "zvd", "zvd"))
    res = pipeline.plan(spec, runtime.Runtime(processes=1, library_size=0))
    assert seen["side by side"] and seen["nlp"] is not seen["fixed point"]
    (repair,) = [n.text for n in res.notes if n.kind == "shaping_retimed"]
    assert "its shaped motion ends first" in repair
    assert res.metrics.motion_time - res.metrics.motion_time_unshaped <= SEED_PENDULUM.period


@pytest.mark.slow
def test_every_ipopt_solve_holds_the_process_lock(monkeypatch):
    """MUMPS is not thread-safe: each IPOPT iteration of a plan, the trajectory NLP's here and
    the re-timing NLP's on its own thread, runs under planner.nlp.IPOPT_LOCK."""
    import threading

    from planner import nlp, runtime

    seen = []
    real = nlp.DeadlineCallback.eval

    def eval_seen(self, arg):
        seen.append((threading.current_thread().name, nlp.IPOPT_LOCK.locked()))
        return real(self, arg)

    monkeypatch.setattr(nlp.DeadlineCallback, "eval", eval_seen)
    spec = seed_reference_spec(suppression=Suppression("shape", "zvd", "zvd"))
    pipeline.plan(spec, runtime.Runtime(processes=1, library_size=0))
    threads = {name.split("_")[0] for name, _ in seen}
    assert {"MainThread", "retiming-nlp"} <= threads, threads
    assert seen and all(held for _, held in seen)


@pytest.mark.slow
def test_a_retiming_nlp_without_time_for_its_build_serves_the_next_request(monkeypatch):
    """A request without the time for the re-timing NLP's build (forced here: the build would
    need more than any deadline leaves; with the default 10 s deadline that depends on the
    machine) goes on without it and builds it in the background; the next request of the same
    structure is re-timed by it: 3.68 s on the reference case with ZVD."""
    from planner import defaults, runtime

    rt = runtime.default()
    rt.wait_for_background()  # a build an earlier test started would land after the clear
    rt.timings.clear()  # no re-timing NLP built yet, whatever ran before
    spec = seed_reference_spec(suppression=Suppression("shape", "zvd", "zvd"))
    with monkeypatch.context() as m:
        m.setattr(defaults, "SHAPE_TIMING_BUILD_BUDGET", 1e6)
        first = pipeline.plan(spec, rt)
    (skipped,) = [n.text for n in first.notes if n.kind == "shaping_retimed"]
    assert "being built for the next request" in skipped
    rt.wait_for_background()
    res = pipeline.plan(spec, rt)
    repairs = [n.text for n in res.notes if n.kind == "shaping_retimed"]
    assert any("its shaped motion ends first" in t for t in repairs), res.notes
    assert res.metrics.motion_time - res.metrics.motion_time_unshaped <= SEED_PENDULUM.period


@pytest.mark.slow
def test_a_retiming_nlp_whose_guess_leaves_the_workspace_is_passed_over(monkeypatch):
    """The re-timing NLP starts from the IK of a shaped path, which may leave the workspace; the
    plan then goes on with the fixed-point re-timing (uncaught, the IK's error would leave the
    planner as a 500)."""
    from planner import shapetime
    from robots.base import UnreachableError

    def unreachable(self, clock):
        raise UnreachableError("the shaped guess leaves the workspace")

    monkeypatch.setattr(shapetime._Problem, "shaped_ik", unreachable)
    res = pipeline.plan(seed_reference_spec(suppression=Suppression("shape", "zvd", "zvd")))
    repairs = [n.text for n in res.notes if n.kind == "shaping_retimed"]
    assert any("re-timed the NLP motion before shaping" in t for t in repairs)
    assert res.metrics.max_velocity_ratio <= 1.0 + 1e-6


def test_the_exponential_filter_plans_through_the_shaping_repairs():
    """shaper "exp" (seed 001's filter) has taps, not impulses: the re-timing repair of a shaped
    motion that breaks a limit used to fail on it with an AttributeError (a 500 over HTTP)."""
    cup = Container(radius=0.075, fill_height=0.17, height=0.25)
    r = pipeline.plan(
        seed_reference_spec(liquid=cup, suppression=Suppression("shape", shaper="exp"))
    )
    assert r.metrics.residual_sway_deg < 0.1 * r.metrics.residual_sway_unshaped_deg


@pytest.mark.parametrize(("tolerance", "winner"), [(0.5, "shape"), (60.0, "none")])
def test_auto_returns_the_fastest_calm_method_else_the_calmest(monkeypatch, tolerance, winner):
    """With "none" and "shape" to choose from (the 0.2 m pendulum: none leaves about 54 deg,
    shape 0.15): within a 0.5 deg tolerance only shape is calm; within 60 deg both are, and the
    faster (none) wins. The result is that method's own motion."""
    from planner import defaults

    monkeypatch.setattr(defaults, "AUTO_METHODS", ("none", "shape"))
    sup = Suppression("auto", residual_tolerance_deg=tolerance)
    r = pipeline.plan(seed_reference_spec(suppression=sup))
    assert r.method == winner
    alone = pipeline.plan(seed_reference_spec(suppression=Suppression(winner)))
    assert r.metrics.motion_time == alone.metrics.motion_time
    note = str(next(n for n in r.notes if n.kind == "auto_choice"))
    assert f"auto: {winner} won" in note and "none: 2.890 s" in note and "shape:" in note


def test_a_plan_given_up_stops_with_deadline_exceeded():
    """A plan whose flag is set (its request given up) stops its NLP solves at their first
    iteration and ends with DeadlineExceeded, never with a trajectory."""
    from planner.cancel import Cancel

    stop = Cancel()
    stop.set()
    try:
        with pytest.raises(errors.DeadlineExceeded, match="given up"):
            pipeline.plan(seed_reference_spec(), cancel=stop)
    finally:
        stop.close()


def test_a_plan_past_its_deadline_starts_nothing():
    """A server's plan that waited in its queue beyond its deadline is refused before its IK."""
    import time

    spec = seed_reference_spec()
    with pytest.raises(errors.DeadlineExceeded, match="no time was left of the") as e:
        pipeline.plan(spec, deadline=time.perf_counter() - 0.01)
    assert e.value.code == "deadline_exceeded"


@pytest.mark.slow
def test_after_the_warm_up_default_nlp_and_dp_requests_build_nothing():
    """What a server's warm-up builds (``pipeline.warm_up``, after the default shape's NLPs) is
    all that a default "nlp" and a default "dp" request of that scene need: their first
    requests on a fresh server were 504s at the default deadline, building."""
    from planner import defaults, nlp
    from planner.runtime import Runtime

    robot = robots.get("pa10")
    rt = Runtime(1, library_size=0)
    try:
        shape = nlp.Shape("pa10", defaults.SEGMENTS, 1)
        for s in (shape, nlp.coarse(shape)):  # as the warm-up builds them here too
            nlp.get(robot, s, rt)
        pipeline.warm_up(robot, 1, rt)
        built = (rt.nlps.builds, rt.models.builds)
        assert built[1] == 1
        cup = Container(0.075, 0.17)  # the dp plan's first horizon passes (the pendulum's: 3)
        for method in ("nlp", "dp"):
            spec = seed_reference_spec(suppression=Suppression(method), liquid=cup)
            res = pipeline.plan(spec, rt)
            assert res.method == method
            assert (rt.nlps.builds, rt.models.builds) == built, method
    finally:
        rt.close()


@pytest.mark.slow
def test_the_last_resort_solves_the_guesses_afresh_with_the_tighter_limits(monkeypatch):
    """The last resort's second step (random scene 32 of bench/scenes.py, whose shaped path left
    E1's range at every slow-down): where no slow-down helps, the structured guesses are solved
    again with the failed re-solve's tighter limits, and the first of them that shapes and
    verifies is returned, saying so. Here the reference case, every slow-down refused, and a
    joint's upper bound moved inside the range the NLP motion uses: the returned motion keeps
    to that tighter bound (its NLP motion; shaping moves it by a little), which the request's
    motion does not."""
    from planner import runtime
    from planner.notes import Note
    from planner.pipeline import inputs, method_shape

    spec = seed_reference_spec(suppression=Suppression("shape"))
    ctx = inputs.prepare(spec, math.inf, runtime.default()).context
    cand = pipeline.solve_nlp(ctx.robot, ctx.q0, ctx.qf, spec, ctx.lim, math.inf)[0]
    q = cand.solution.trajectory.evaluate(np.linspace(0, cand.solution.trajectory.duration, 400))[0]
    # the joint whose motion goes furthest beyond its two end values (the premise: > 0.1 rad)
    over = q.max(axis=0) - np.maximum(ctx.q0, ctx.qf)
    j = int(np.argmax(over))
    assert over[j] > 0.1
    bound = max(ctx.q0[j], ctx.qf[j]) + 0.5 * over[j]
    upper = ctx.lim.position_upper.copy()
    upper[j] = bound
    tighter = dataclasses.replace(ctx.lim, position_upper=upper)
    monkeypatch.setattr(method_shape, "_slowed_outcome", lambda *a: None)  # no slow-down helps
    original = cand.solution.trajectory
    why = [Note("slowed", "repair 1: the re-solve with a tighter bound failed")]
    found = method_shape._last_resort(ctx, cand, None, tighter, original, None, None, 1.0, why)
    assert found is not None
    assert found.notes[0].kind == "resolved" and "solved afresh" in found.notes[0].text
    assert found.report.ok and found.candidate is not cand
    assert found.unshaped.q[:, j].max() <= bound + 1e-6 < q[:, j].max()


@pytest.mark.slow
def test_left_to_the_planner_the_motion_round_a_post_is_refined_on_more_segments(monkeypatch):
    """Issue 19's better optimum: the reference case (every capsule, the floor; method "none")
    on 6 segments ends at 2.883 s; a request that leaves its segments to the planner gets its
    fastest candidate solved again on 8 segments from its own spline split exactly, at most
    2.75 s. The first such request of a process has the refining NLPs built in the background
    and says so; a near repeat of it, warm-started from its 6-segment plan, is refined (the
    CLI's test covers the candidates from the guesses); a request that sets its segments gets
    that many only, and method "shape" none. The refinement's time budget is lifted: the test
    checks what it does, not how fast (0.39 s in-process on the reference case)."""
    from planner import defaults, runtime

    monkeypatch.setattr(defaults, "REFINE_TIME_MIN", 120.0)
    rt = runtime.Runtime(processes=1)
    try:
        spec = seed_reference_spec(segments=None)
        first = pipeline.plan(spec, rt)
        assert len(first.knot_times) == 7
        assert any(n.kind == "refinement_deferred" for n in first.notes)
        rt.wait_for_background()
        goal = ContainerPose(spec.goal.position + np.array([0.002, 0.0, 0.0]), spec.goal.yaw)
        refined = pipeline.plan(dataclasses.replace(spec, goal=goal), rt)
        texts = " ".join(n.text for n in refined.notes)
        assert "warm-started" in texts and "inward, refined on 8 segments" in texts
        assert len(refined.knot_times) == 9
        assert refined.metrics.motion_time <= 2.75 < first.metrics.motion_time
        assert not any(n.kind == "refinement_deferred" for n in refined.notes)
        # verified like every motion: the dense check on the returned samples
        assert refined.metrics.min_clearance >= spec.clearance_margin - 1e-9
        six = pipeline.plan(seed_reference_spec(segments=6), rt)
        assert len(six.knot_times) == 7 and six.metrics.motion_time > 2.75
        # method "shape" plans from the candidates as solved: no refinement, no build of it
        shaped = pipeline.plan(dataclasses.replace(spec, suppression=Suppression("shape")), rt)
        assert not any("refine" in n.text for n in shaped.notes)
    finally:
        rt.close()
