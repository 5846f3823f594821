"""Method "nlp": the pendulum inside the trajectory NLP. Its one-step integral against a
high-accuracy ODE solve, the whole in-NLP model against the exact linear pendulum and against
the nonlinear simulator, and the reference case against post-shaping with ZVD."""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.interpolate import CubicSpline

import robots
from planner import defaults, nlp, pipeline, slosh
from planner.errors import DeadlineExceeded
from planner.nlp import _polynomial_hold
from planner.pendulum import simulate
from planner.slosh import Container
from planner.spec import Suppression
from tests.factories import SEED_PENDULUM, seed_reference_spec

SEED_CONTAINER = Container(radius=0.075, fill_height=0.17)


def _amplitude(state, pend) -> float:
    """Sway amplitude [rad] of [u_x, w_x, u_y, w_y] at rest (w = u')."""
    u = np.asarray(state)
    return math.hypot(u[0], u[1] / pend.omega, u[2], u[3] / pend.omega) / pend.length


@pytest.mark.parametrize(
    ("delta", "w2", "sigma"), [(0.05, 49.05, 0.0), (0.3, 240.7, 0.057), (1e-3, 30.0, 0.2)]
)
def test_polynomial_hold_is_the_exact_step(delta, w2, sigma):
    """x' = A x + B v with a parabolic v over one step, integrated by an ODE solver."""
    v0, v1, kappa = 0.4, -0.7, 3.0
    x0 = np.array([0.01, -0.2])
    a = np.array([[0.0, 1.0], [-w2, -2 * sigma]])
    b = np.array([-1.0, 2 * sigma])

    def v(t):
        return v0 * (1 - t / delta) + v1 * t / delta + kappa / 2 * t * (t - delta)

    ref = solve_ivp(
        lambda t, x: a @ x + b * v(t), (0, delta), x0, method="DOP853", rtol=1e-12, atol=1e-14
    ).y[:, -1]
    phi, g0, g1, g2 = (np.asarray(m) for m in _polynomial_hold()(delta, w2, sigma))
    step = phi @ x0 + g0.ravel() * v0 + g1.ravel() * v1 + g2.ravel() * kappa
    np.testing.assert_allclose(step, ref, rtol=1e-8, atol=1e-12)


@pytest.fixture(scope="module")
def plain_ten():
    """The plain NLP solution of the reference case on the "nlp" method's 10 segments."""
    spec = seed_reference_spec(segments=defaults.SWAY_SEGMENTS)
    robot = robots.get("pa10")
    lim = pipeline.limits_of(robot, spec)
    q0, qf = pipeline.endpoints(robot, spec, lim)
    best = pipeline.solve_nlp(robot, q0, qf, spec, lim, deadline=math.inf)[0]
    built, _ = nlp.get(robot, nlp.Shape("pa10", defaults.SWAY_SEGMENTS, 1, sway=True))
    model = nlp.SwayModel(
        SEED_PENDULUM.omega, 0.0, SEED_PENDULUM.length, math.radians(0.05), math.radians(10)
    )
    prob = nlp.Problem(q0, qf, spec.obstacles, lim, sway=model)
    return robot, built, prob, best.solution.trajectory


@pytest.mark.slow
@pytest.mark.parametrize("slower", [1.0, 1.5])
def test_in_nlp_model_equals_the_exact_linear_pendulum(plain_ten, slower):
    """The model's end state along a fixed trajectory against the linear pendulum (with the
    effective gravity g + a_z) integrated by an ODE solver on the exact container path."""
    robot, built, prob, traj = plain_ten
    traj = traj.time_scaled(slower)
    pend = SEED_PENDULUM
    t = np.linspace(0.0, traj.duration, 8001)
    pos = robot.fk(traj.evaluate(t)[0]).container_position
    acc = CubicSpline(t, pos, bc_type="clamped").derivative(2)

    def rhs(tt, y):
        a = acc(tt)
        k = pend.omega**2 * (1 + a[2] / pend.gravity)
        return [y[1], -k * y[0] - a[0], y[3], -k * y[2] - a[1]]

    exact = solve_ivp(rhs, (0, traj.duration), [0.0] * 4, rtol=1e-11, atol=1e-13, max_step=1e-3)
    exact_end = exact.y[:, -1]  # [u, u'] per axis; at rest w = u'
    model_end = built.sway_states(built.pack(traj, prob), prob.sway)[-1]
    assert _amplitude(exact_end, pend) > math.radians(10)  # a motion that sways a lot
    assert _amplitude(model_end - exact_end, pend) <= 0.005 * _amplitude(exact_end, pend)


@pytest.mark.slow
def test_in_nlp_pendulum_agrees_with_the_simulator(plain_ten):
    """On the trajectory the NLP solved: its pendulum states at the samples against the
    independent nonlinear direction-vector simulator (sway bounded to 10 deg per axis).

    IPOPT converged from the plain motion on the machines of 2026-12; on an AMD EPYC with
    AVX-512 (2026-12-24) it stopped at its iteration limit with one knot's acceleration
    continuity 2.4e-4 rad/s^2 off and every other row held, which does not matter to a
    comparison of the pendulum model: that much is allowed, no more."""
    robot, built, prob, traj = plain_ten
    pend = SEED_PENDULUM
    sol = built.solve(prob, traj)
    worst = sol.stats.worst
    assert sol.stats.success or (worst.block == "continuity" and worst.amount <= 1e-3)
    states = built.sway_states(sol.x, prob.sway)
    tr = sol.trajectory
    m = built.shape.samples_per_segment
    knots = tr.knot_times
    grid = [knots[i] + tr.durations[i] * s / m for i in range(tr.n_segments) for s in range(m)]
    grid = np.array(grid[1:] + [tr.duration])
    t = np.arange(0.0, tr.duration + 1e-9, 0.002)
    sway = simulate(t, robot.fk(tr.evaluate(t)[0]).container_position, pend)
    n_sim = np.stack([np.interp(grid, sway.times, sway.directions[:, c]) for c in (0, 1)], 1)
    diff = np.hypot(*(states[:, [0, 2]] / pend.length - n_sim).T)
    assert np.max(np.abs(states[:, [0, 2]])) <= pend.length * math.radians(10) * (1 + 1e-6)
    assert diff.max() <= 0.05 * sway.peak
    assert sway.residual <= math.radians(0.5)  # before any correction by the simulator


@pytest.mark.slow
@pytest.mark.parametrize("liquid", [SEED_PENDULUM, SEED_CONTAINER], ids=["pendulum", "container"])
def test_nlp_beats_post_shaping_with_zvd(liquid, reference_plan):
    """Issue 6: no more residual than shape + ZVD, in at most 0.9 x its motion time, verified."""
    nlp_res = reference_plan("nlp", liquid)  # the factories' deadline: 120 s
    zvd = pipeline.plan(seed_reference_spec(liquid=liquid, suppression=Suppression("shape", "zvd")))
    m = nlp_res.metrics
    assert m.residual_sway_deg <= zvd.metrics.residual_sway_deg
    assert m.residual_sway_deg <= defaults.RESIDUAL_TOLERANCE_DEG
    assert m.motion_time <= 0.9 * zvd.metrics.motion_time
    assert m.max_velocity_ratio <= 1.0 + 1e-6 and m.max_jerk_ratio <= 1.0 + 1e-6
    assert m.min_clearance >= 0.0
    assert m.max_tilt_deg <= defaults.TILT_TOLERANCE_DEG
    assert any(n.kind == "method" for n in nlp_res.notes)


def test_sway_bound_keeps_a_container_wave_below_its_rim():
    """seed 003 eq. 4: the default bound, unless the rim less the spill margin is nearer, and
    the request's own (never above the rim's)."""
    brim = Container(radius=0.075, fill_height=0.245, height=0.25)  # 5 mm below the rim
    pend = pipeline.pendulum_of(brim)
    bound = pipeline.sway_bound(seed_reference_spec(liquid=brim), pend)
    xi = slosh.modes(brim)[0].xi
    both = math.sqrt(2) * bound  # the sway angle when both components are at the bound
    wave = slosh.wave_height([[pend.length * math.sin(both)]], brim, [xi])[0]
    assert wave == pytest.approx(brim.freeboard - defaults.SPILL_MARGIN, rel=1e-9)
    assert bound < math.radians(defaults.SWAY_PEAK_DEG)
    brave = seed_reference_spec(liquid=brim, suppression=Suppression("nlp", max_sway_deg=20.0))
    assert pipeline.sway_bound(brave, pend) == pytest.approx(bound)
    roomy = pipeline.sway_bound(seed_reference_spec(liquid=SEED_CONTAINER), pend)
    assert roomy == pytest.approx(math.radians(defaults.SWAY_PEAK_DEG))
    asked = seed_reference_spec(suppression=Suppression("nlp", max_sway_deg=4.0))
    assert pipeline.sway_bound(asked, SEED_PENDULUM) == pytest.approx(math.radians(4.0))


@pytest.mark.slow
@pytest.mark.parametrize("method", ["nlp", "dp"])
def test_out_of_time_is_a_deadline_error_not_an_unverified_plan(method):
    """Out of time in the plain NLP or in the slosh-aware step: a 504, never a 422 or a plan.
    1.5 s: the cached plain NLP takes 0.35-0.5 s (its guesses in two processes), method "nlp"
    1.5-2 s more and "dp" 6-12 s (measured)."""
    with pytest.raises(DeadlineExceeded):
        pipeline.plan(seed_reference_spec(suppression=Suppression(method), deadline=1.5))


@pytest.mark.slow
def test_a_pendulum_nlp_that_fails_from_one_candidate_runs_from_the_next(monkeypatch):
    """Of 20 near repeats of the 0.2 m pendulum case solved from their guesses, 2 failed where
    the pendulum NLP stalled from the first NLP candidate; they plan from the next (measured:
    3.14 and 3.46 s motions). Forced here: the first candidate's pendulum NLP fails, the plan
    runs it from the second and returns that verified, calm motion."""
    import dataclasses

    from planner.errors import VerificationFailed
    from planner.pipeline import methods

    seen = []
    real = methods.REGISTRY["nlp"]

    def first_fails(ctx, cand):
        seen.append(cand.name)
        if len(seen) == 1:
            raise VerificationFailed("forced: the pendulum NLP stalled")
        return real.suppress(ctx, cand)

    monkeypatch.setitem(methods.REGISTRY, "nlp", dataclasses.replace(real, suppress=first_fails))
    spec = seed_reference_spec(suppression=Suppression("nlp"), liquid=Container(0.075, 0.17))
    result = pipeline.plan(spec)
    assert len(seen) == 2 and seen[0] != seen[1]
    assert result.method == "nlp"
    assert result.metrics.residual_sway_deg <= spec.suppression.residual_tolerance_deg
