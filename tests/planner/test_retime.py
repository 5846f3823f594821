"""Method "dp" (seed 002): the recursion against brute force, the model against the simulator,
and the re-timed reference case."""

import math

import numpy as np
import pytest

import robots
from planner import defaults, pipeline, retime, verify
from planner.pendulum import simulate
from tests.factories import SEED_PENDULUM, seed_reference_spec


def _random_lq(rng, n_steps=6, n=4):
    A = np.eye(n) + 0.3 * rng.standard_normal((n_steps, n, n))
    B = rng.standard_normal((n_steps, n))
    m = rng.standard_normal((n_steps, n + 1, n + 1))
    hess = np.einsum("kij,klj->kil", m, m) * 0.1  # PSD stage Hessians over [x, u]
    hess[:, n, n] += 1.0
    cost = retime.StageCost(
        Q=hess[:, :n, :n],
        R=hess[:, :n, n],
        y=rng.standard_normal((n_steps, n)),
        S=hess[:, n, n],
        z=rng.standard_normal(n_steps),
    )
    q_n = np.diag(rng.uniform(1.0, 5.0, n))
    y_n = rng.standard_normal(n)
    return A, B, cost, q_n, y_n


def _brute_force(A, B, cost, q_n, y_n):
    """Minimise the same quadratic in u directly: x_k = G_k u (x_0 = 0), one linear solve."""
    n_steps, n = B.shape
    G = [np.zeros((n, n_steps))]
    for k in range(n_steps):
        nxt = A[k] @ G[-1]
        nxt[:, k] += B[k]
        G.append(nxt)
    H = np.zeros((n_steps, n_steps))
    g = np.zeros(n_steps)
    for k in range(n_steps):
        e = np.zeros(n_steps)
        e[k] = 1.0
        H += G[k].T @ cost.Q[k] @ G[k] + cost.S[k] * np.outer(e, e)
        H += G[k].T @ np.outer(cost.R[k], e) + np.outer(e, cost.R[k]) @ G[k]
        g += G[k].T @ cost.y[k] + cost.z[k] * e
    H += G[-1].T @ q_n @ G[-1]
    g += G[-1].T @ y_n
    return np.linalg.solve(H, -g)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_backward_recursion_equals_brute_force(seed):
    A, B, cost, q_n, y_n = _random_lq(np.random.default_rng(seed))
    gains = retime.lq_backward(A, B, cost, q_n, y_n)
    x = np.zeros(B.shape[1])
    u = []
    for k in range(B.shape[0]):
        u.append(gains.kff[k] + gains.K[k] @ x)
        x = A[k] @ x + B[k] * u[-1]
    np.testing.assert_allclose(u, _brute_force(A, B, cost, q_n, y_n), rtol=1e-9, atol=1e-10)


@pytest.fixture(scope="module")
def reference_nlp():
    spec = seed_reference_spec()
    robot = robots.get("pa10")
    lim = pipeline.limits_of(robot, spec)
    q0, qf = pipeline.endpoints(robot, spec, lim)
    best = pipeline.solve_nlp(robot, q0, qf, spec, lim, deadline=math.inf)[0]
    return robot, lim, best.solution.trajectory


def test_dp_model_agrees_with_the_simulator(reference_nlp):
    """The DP's discretised pendulum, on the re-timed path it solved, against the independent
    direction-vector simulator."""
    robot, lim, traj = reference_nlp
    ret = retime.retime(
        robot, traj, SEED_PENDULUM, traj.duration * 1.25, velocity=lim.velocity, jerk=lim.jerk
    )
    q = retime.joint_samples(traj, ret, 1e-3)[0]
    pos = robot.fk(q[::10]).container_position
    sway = simulate(0.01 * np.arange(pos.shape[0]), pos, SEED_PENDULUM)
    t_dp = ret.dt * np.arange(ret.states.shape[0])
    th_sim = np.interp(t_dp, sway.times, np.arctan2(sway.directions[:, 0], -sway.directions[:, 2]))
    assert np.max(np.abs(th_sim - ret.states[:, 0])) < math.radians(0.05)
    assert ret.states[-1, 4] == pytest.approx(traj.duration, abs=1e-4)


@pytest.mark.slow
def test_dp_reference_case_keeps_the_path_and_ends_at_rest(reference_nlp, reference_plan):
    robot, _, traj = reference_nlp
    res = reference_plan("dp")
    m = res.metrics
    assert m.residual_sway_deg <= 0.05 * m.residual_sway_unshaped_deg
    assert m.residual_sway_deg <= defaults.RESIDUAL_TOLERANCE_DEG
    assert m.max_velocity_ratio <= 1.0 + 1e-6 and m.max_jerk_ratio <= 1.0 + 1e-6
    assert m.min_clearance >= defaults.CLEARANCE_MARGIN - 1e-6
    # the path is the NLP's: every container sample lies on the polyline of its 1 ms samples
    path = robot.fk(verify.Samples.of_spline(traj).q).container_position
    a, d = path[:-1], np.diff(path, axis=0)
    rel = res.container_positions[:, None, :] - a[None]
    t = np.clip(np.sum(rel * d, axis=2) / np.maximum(np.sum(d * d, axis=1), 1e-30), 0.0, 1.0)
    dist = np.linalg.norm(rel - t[..., None] * d[None], axis=2)
    assert dist.min(axis=1).max() <= 1e-4
    assert m.motion_time > m.motion_time_unshaped
