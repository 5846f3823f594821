"""Suppression method "dp": re-time the NLP's path so that the pendulum ends at rest (seed 002).

The geometric path is kept: the joint path q(s) of the NLP solution, with s in [0, T0] the NLP's
own clock. Seed 002 parameterises its path by arc length; the NLP clock is used here because it
is a regular parameter of the *joint* path (the container's arc length stands still where only
the yaw turns) and the path derivatives q_s, q_ss, q_sss come exactly from the spline. A re-timing
s(t) passes through the same configurations, so the NLP's clearance is kept.

State x = [th, th', ph, ph', s, s', s''], input u = s''' (seed 002 eqs. 9-12 with one more
integrator: a jerk-limited arm cannot follow a path acceleration that jumps at every step). The
pivot (container centre p) accelerates by a = p_s(s) s'' + p_ss(s) s'^2; the pendulum is the
nonlinear spherical one of planner.pendulum (3-D pivot, vertical acceleration included).

Cost: sum(u_k^2 dt) / 2 + p |(x_N - x_F) / scale|^2 (seed 002 eq. 29; the energy is written as
an integral and each terminal error in units of its tolerance). x_F is at rest at the path's
end with s' = T0 / T and s'' = 0, and x_0 has the same s': the nominal is the NLP motion
uniformly slowed to the horizon T, which holds every joint limit, and the motion leaves the
start and reaches the goal as that motion does (no extra jerk where q_s = 0).

Solved as in seed 002 sec. II-B: the backward recursion of eqs. 20-24 on the dynamics linearised
about the current trajectory, a forward pass with the nonlinear dynamics (closed on the
recursion's gains), repeated until the cost settles.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import casadi as ca
import numpy as np

from planner import cache, defaults, runtime
from planner.pendulum import Pendulum, nonlinear_rhs
from planner.runtime import Runtime
from planner.spline import SplineTrajectory
from robots.base import Robot

N_STATE = 7


@dataclass(frozen=True)
class LQGains:
    """The optimal affine law of one backward recursion: du_k = kff_k + K_k dx_k.

    K: (N, n_state); kff: (N,)."""

    K: np.ndarray
    kff: np.ndarray


@dataclass(frozen=True)
class StageCost:
    """The quadratic stage costs of seed 002 eq. 15 (eta dropped) for a scalar input:
    Q (N, n, n), R (N, n), y (N, n), S (N,), z (N,)."""

    Q: np.ndarray
    R: np.ndarray
    y: np.ndarray
    S: np.ndarray
    z: np.ndarray


def lq_backward(
    A: np.ndarray, B: np.ndarray, cost: StageCost, Q_N: np.ndarray, y_N: np.ndarray
) -> LQGains:
    """Seed 002 eqs. 20-27 for a scalar input.

    A: (N, n, n), B: (N, n) the steps x_{k+1} = A_k x_k + B_k u_k; ``cost`` the stage weights;
    Q_N, y_N the terminal weights (eqs. 26-27). Eq. 21 prints u_i = -H3^-1 [H2 x_i + h5]; with
    H2 = R + A^T W B of size (n, m) the product must be H2^T x_i, which is what is used (the
    transposition is lost in the text).
    """
    n_steps, n = B.shape
    K = np.empty((n_steps, n))
    kff = np.empty(n_steps)
    W, v = Q_N.copy(), y_N.copy()
    for k in range(n_steps - 1, -1, -1):
        a, b = A[k], B[k]
        wb = W @ b
        h1 = cost.Q[k] + a.T @ W @ a
        h2 = cost.R[k] + a.T @ wb
        h3 = cost.S[k] + b @ wb
        h4 = cost.y[k] + a.T @ v
        h5 = cost.z[k] + b @ v
        K[k] = -h2 / h3
        kff[k] = -h5 / h3
        v = h4 - h2 * (h5 / h3)
        W = h1 - np.outer(h2, h2) / h3
        W = 0.5 * (W + W.T)
    return LQGains(K, kff)


def spline_parameters(traj: SplineTrajectory) -> np.ndarray:
    """The spline as a parameter vector: knot times (n + 1,), then per segment and joint the
    start state (q, q', q'') and the jerk."""
    coef = np.stack(
        [traj.positions[:-1], traj.velocities[:-1], traj.accelerations[:-1], traj.jerks], axis=-1
    )
    return np.concatenate([traj.knot_times, coef.ravel()])


def spline_casadi(s, spl, n_segments: int, n_joints: int):
    """q(s) of the spline whose :func:`spline_parameters` are ``spl`` (s clamped to the ends)."""
    knots = spl[: n_segments + 1]
    coef = ca.reshape(spl[n_segments + 1 :], 4, n_joints * n_segments)
    s = ca.fmin(ca.fmax(s, 0.0), knots[-1])
    q = 0
    for i in range(n_segments):
        inside = s >= knots[i]
        if i < n_segments - 1:
            inside = inside * (s < knots[i + 1])
        tau = s - knots[i]
        c = coef[:, i * n_joints : (i + 1) * n_joints]
        poly = c[0, :] + c[1, :] * tau + c[2, :] * tau**2 / 2 + c[3, :] * tau**3 / 6
        q = q + inside * poly.T
    return q


@dataclass(frozen=True)
class _Step:
    """CasADi functions of one discretised step of a structure; every number is an input.

    par = [dt, L, 2 zeta omega, g, (L, 2 zeta omega) of each band pendulum, spline parameters].
    The costly part to build (the symbolic FK of the pivot path at the four RK stages, its
    derivatives and their common subexpressions): built once per structure, for every horizon."""

    linear: ca.Function  # (x, u, par) -> A (nx, nx), B (nx, 1)
    closed: ca.Function  # (x, ubar, xbar, K, kff, alpha, par) -> x_next, u


@dataclass(frozen=True)
class _Model:
    """The step of :class:`_Step` over the N steps of one horizon."""

    linear: ca.Function  # (X (nx, N), U (1, N), par) -> A (nx, nx N), B (nx, N)
    rollout: ca.Function  # (x0, ubar, xbar, K, kff, alpha, par) -> X (nx, N), U (1, N)


def _model(robot: Robot, n_segments: int, n_steps: int, n_band: int, rt: Runtime | None) -> _Model:
    """The step of this structure from ``rt``'s cache (default: this process's), mapped over
    ``n_steps`` (a map costs about 15 ms; the step's build 0.5-0.6 s, measured on the PA10)."""
    step = prepare(robot, n_segments, n_band, rt)
    # the linearisation in DP_THREADS threads (the reference case's dp plan over a +-10 % band:
    # its suppression 56.7 -> 43.7 s in-process on 2 cores); the roll-out is sequential
    linear = step.linear.map(n_steps, "thread", defaults.DP_THREADS)
    return _Model(linear, step.closed.mapaccum("dp_rollout", n_steps))


def prepare(robot: Robot, n_segments: int, n_band: int = 0, rt: Runtime | None = None) -> _Step:
    """The step of this structure, built on first use into ``rt``'s cache (default: this
    process's); a server's warm-up calls it so that its first "dp" request finds it."""
    rt = rt or runtime.default()
    key = cache.key(robot, n_segments, n_band)
    return rt.models.get(key, lambda: _build_step(robot, n_segments, n_band))[0]


def _build_step(robot: Robot, n_segments: int, n_band: int) -> _Step:
    """The step, its linearisation and its closed-loop form; with ``n_band`` more pendulums
    (detuned to a frequency band's ends, states 7 + 4 b .. 10 + 4 b) driven by the same pivot
    acceleration."""
    nj = robot.n_joints
    x = ca.SX.sym("x", N_STATE + 4 * n_band)
    u = ca.SX.sym("u")
    par = ca.SX.sym("par", 4 + 2 * n_band + n_segments + 1 + 4 * nj * n_segments)
    dt, length, damping, gravity = (par[i] for i in range(4))
    band = [(par[4 + 2 * b], par[5 + 2 * b]) for b in range(n_band)]
    spl = par[4 + 2 * n_band :]
    sig = ca.SX.sym("s")
    p = robot.fk_casadi()(spline_casadi(sig, spl, n_segments, nj))[0][:, -1]
    p_s = ca.jacobian(p, sig)
    pivot = ca.Function("pivot_path", [sig, par], [p_s, ca.jacobian(p_s, sig)])
    xp, ap = ca.SX.sym("x", 4), ca.SX.sym("a", 3)
    lp, cp, gp = ca.SX.sym("L"), ca.SX.sym("c"), ca.SX.sym("g")
    pendulum = ca.Function("pendulum", [xp, ap, lp, cp, gp], [nonlinear_rhs(xp, ap, lp, cp, gp)])

    def f(xs, us):
        d1, d2 = pivot(xs[4], par)
        acc = d1 * xs[6] + d2 * xs[5] ** 2
        extra = [
            pendulum(xs[N_STATE + 4 * b : N_STATE + 4 * b + 4], acc, lb, cb, gravity)
            for b, (lb, cb) in enumerate(band)
        ]
        return ca.vertcat(
            pendulum(xs[0:4], acc, length, damping, gravity), xs[5], xs[6], us, *extra
        )

    k1 = f(x, u)
    k2 = f(x + dt / 2 * k1, u)
    k3 = f(x + dt / 2 * k2, u)
    k4 = f(x + dt * k3, u)
    x_next = x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    step = ca.Function("dp_step", [x, u, par], [x_next])
    # common subexpressions (the pivot path's FK at the four RK stages) eliminated: the
    # mapped linearisation 54.8 -> 35.0 ms a call for 250 steps, equal outputs
    cse = {"cse": True}
    jacs = [ca.jacobian(x_next, x), ca.jacobian(x_next, u)]
    lin = ca.Function("dp_linear", [x, u, par], jacs, cse)
    xbar, gain = ca.SX.sym("xbar", x.numel()), ca.SX.sym("K", x.numel())
    ubar, kff, alpha = ca.SX.sym("ubar"), ca.SX.sym("kff"), ca.SX.sym("alpha")
    u_cl = ubar + alpha * kff + ca.dot(gain, x - xbar)
    closed = ca.Function(
        "dp_closed", [x, ubar, xbar, gain, kff, alpha, par], [step(x, u_cl, par), u_cl], cse
    )
    return _Step(lin, closed)


@dataclass(frozen=True)
class Retiming:
    """A re-timed path: N steps of dt [s] with constant s''' = u_k.

    states: (N + 1, 7) [th, th', ph, ph' (rad, rad/s), s (s), s' (-), s'' (1/s)];
    inputs: (N,) [1/s^2]; cost: the objective; iterations of the recursion;
    terminal_sway: amplitude of the model's residual sway at the end [rad]; band_sway: that of
    each detuned pendulum (the band's ends) [rad]."""

    dt: float
    states: np.ndarray
    inputs: np.ndarray
    cost: float
    iterations: int
    terminal_sway: float
    band_sway: tuple[float, ...] = ()

    @property
    def duration(self) -> float:
        return self.dt * self.inputs.size

    def clock(self, times: np.ndarray) -> tuple[np.ndarray, ...]:
        """s, s', s'', s''' at times (m,) [s], integrated exactly (s is piecewise cubic)."""
        t = np.clip(np.asarray(times, dtype=float), 0.0, self.duration)
        k = np.minimum((t / self.dt).astype(int), self.inputs.size - 1)
        tau = t - k * self.dt
        s, sd, sdd = self.states[k, 4], self.states[k, 5], self.states[k, 6]
        u = self.inputs[k]
        return (
            s + sd * tau + sdd * tau**2 / 2 + u * tau**3 / 6,
            sd + sdd * tau + u * tau**2 / 2,
            sdd + u * tau,
            u,
        )


def terminal_scale(pend: Pendulum, t0: float, tolerance: float) -> np.ndarray:
    """(7,) what counts as one unit of terminal error: the sway tolerance [rad] on each angle
    (its rate by omega), 1e-4 of the path on s, 1e-3 on s' and s''."""
    w = pend.omega
    return np.array([tolerance, w * tolerance, tolerance, w * tolerance, 1e-4 * t0, 1e-3, 1e-3])


def _sway_amplitude(x: np.ndarray, omega: float) -> float:
    return float(math.hypot(math.hypot(x[0], x[1] / omega), math.hypot(x[2], x[3] / omega)))


def retime(
    robot: Robot,
    traj: SplineTrajectory,
    pend: Pendulum,
    horizon: float,
    *,
    velocity: np.ndarray,
    jerk: np.ndarray,
    tolerance: float = math.radians(defaults.RESIDUAL_TOLERANCE_DEG),
    deadline: float = math.inf,
    band: tuple[Pendulum, ...] = (),
    band_tolerance: float = math.inf,
    rt: Runtime | None = None,
    start: np.ndarray | None = None,
) -> Retiming:
    """The minimum-energy re-timing of ``traj``'s path over ``horizon`` seconds that leaves the
    pendulum at rest (seed 002), starting from the uniform slow-down (u = 0); the iteration
    stops at ``deadline`` (a time.perf_counter() value).

    velocity, jerk: (n_joints,) joint limits, held by :func:`limit_penalty` (seed 002 needs
    none: its crane had no joint limits). band: more pendulums (the frequency band's ends)
    simulated alongside, their end states in the terminal penalty of eq. 29 in units of
    ``band_tolerance`` [rad]: a re-timing calm over the band, not only at the nominal. rt: the
    runtime whose cache holds the compiled model (default: this process's). start: (N,) the
    inputs to start from instead of u = 0 (a nearby plan's, on as many steps), kept only if its
    cost is lower."""
    t0 = traj.duration
    n_steps = defaults.DP_STEP_MULTIPLE * max(
        math.ceil(horizon / (defaults.DP_DT * defaults.DP_STEP_MULTIPLE)), 1
    )
    dt = horizon / n_steps
    model = _model(robot, traj.n_segments, n_steps, len(band), rt)
    par = np.concatenate(
        [
            [dt, pend.length, 2 * pend.damping_ratio * pend.omega, pend.gravity],
            *[[b.length, 2 * b.damping_ratio * b.omega] for b in band],
            spline_parameters(traj),
        ]
    )
    rate = t0 / horizon
    extra = np.zeros(4 * len(band))
    x0 = np.concatenate([[0.0, 0.0, 0.0, 0.0, 0.0, rate, 0.0], extra])
    x_f = np.concatenate([[0.0, 0.0, 0.0, 0.0, t0, rate, 0.0], extra])
    scale = [terminal_scale(pend, t0, tolerance)]
    scale += [terminal_scale(b, t0, band_tolerance)[:4] for b in band]
    weight = defaults.DP_TERMINAL_WEIGHT / np.concatenate(scale) ** 2
    q_n = 2.0 * np.diag(weight)

    def run(ubar, xbar, gains, alpha):
        big_x, big_u = model.rollout(x0, ubar, xbar, gains.K.T, gains.kff, alpha, par)
        xs = np.hstack([x0[:, None], np.asarray(big_x)]).T
        us = np.asarray(big_u).ravel()
        if not np.all(np.isfinite(xs)):
            return xs, us, np.inf
        err = xs[-1] - x_f
        penalty = limit_penalty(traj, xs, us, velocity, jerk, dt)[0]
        return xs, us, 0.5 * dt * float(us @ us) + float(err @ (weight * err)) + penalty

    zero = LQGains(np.zeros((n_steps, x0.size)), np.zeros(n_steps))
    xs, u, cost = run(np.zeros(n_steps), np.zeros((x0.size, n_steps)), zero, 0.0)
    if start is not None and start.shape == (n_steps,):
        warm = run(np.asarray(start, dtype=float), np.zeros((x0.size, n_steps)), zero, 0.0)
        if warm[2] < cost:
            xs, u, cost = warm
    iterations, step = 0, 1.0
    while iterations < defaults.DP_MAX_ITER and time.perf_counter() < deadline:
        iterations += 1
        a_all, b_all = model.linear(xs[:-1].T, u[None, :], par)
        nx = x0.size
        A = np.asarray(a_all).reshape(nx, n_steps, nx).transpose(1, 0, 2)
        B = np.asarray(b_all).T
        pen = limit_penalty(traj, xs, u, velocity, jerk, dt, A, B)[1]
        stage = StageCost(pen.Q, pen.R, pen.y, pen.S + dt, pen.z + dt * u)
        gains = lq_backward(A, B, stage, q_n, q_n @ (xs[-1] - x_f))
        # the line search starts at twice the last step taken (at most 1): the steps taken are
        # mostly 1/4-1/16, and each halving from 1 is one more roll-out (measured on the
        # reference case: the plain dp plan 19.8 -> 11.0 s, over a +-10 % band 45.5 -> 39.4 s,
        # the same motions)
        for alpha in min(1.0, 2.0 * step) * 0.5 ** np.arange(defaults.DP_LINE_SEARCH):
            xs_new, u_new, cost_new = run(u, xs[:-1].T, gains, alpha)
            if np.isfinite(cost_new) and cost_new < cost:
                step = alpha
                break
        else:
            break
        settled = cost - cost_new <= defaults.DP_RTOL * cost
        xs, u, cost = xs_new, u_new, cost_new
        if settled:
            break
    band_sway = tuple(
        _sway_amplitude(xs[-1, N_STATE + 4 * b : N_STATE + 4 * b + 4], p.omega)
        for b, p in enumerate(band)
    )
    return Retiming(dt, xs, u, cost, iterations, _sway_amplitude(xs[-1], pend.omega), band_sway)


def _chain_rule(q1, q2, q3, sd, sdd, sddd):
    """q', q'', q''' of q(s(t)) from the path derivatives q_s, q_ss, q_sss (q_ssss = 0 on a
    cubic) and s', s'', s''' (columns)."""
    return q1 * sd, q2 * sd**2 + q1 * sdd, q3 * sd**3 + 3 * q2 * sd * sdd + q1 * sddd


def _limit_rows(traj: SplineTrajectory, xs, us, velocity, jerk):
    """Ratios r (N, k) of the limited quantities at states xs (N, 7) with inputs us (N,), their
    gradients (N, k, 8) over [x, u] and the margins rho (k,)."""
    n = us.size
    _, q1, q2, q3 = traj.evaluate(np.clip(xs[:, 4], 0.0, traj.duration))
    sd, sdd = xs[:, 5:6], xs[:, 6:7]
    u = us[:, None]
    zero = np.zeros_like(q1)
    qd, _, qddd = _chain_rule(q1, q2, q3, sd, sdd, u)
    r_vel = qd / velocity
    g_vel = np.stack([zero] * 4 + [q2 * sd, q1, zero, zero], axis=-1) / velocity[:, None]
    r_jerk = qddd / jerk
    g_jerk = (
        np.stack(
            [zero] * 4
            + [3 * q3 * sd * sdd + q2 * u, 3 * q3 * sd**2 + 3 * q2 * sdd, 3 * q2 * sd, q1],
            axis=-1,
        )
        / jerk[:, None]
    )
    g_rate = np.zeros((n, 1, 8))
    g_rate[:, 0, 5] = -1.0 / defaults.DP_MIN_RATE
    r_rate = (defaults.DP_MIN_RATE - sd) / defaults.DP_MIN_RATE
    r = np.hstack([np.abs(r_vel), np.abs(r_jerk), r_rate])
    g = np.concatenate(
        [np.sign(r_vel)[..., None] * g_vel, np.sign(r_jerk)[..., None] * g_jerk, g_rate], axis=1
    )
    nj = q1.shape[1]
    rho = np.concatenate(
        [np.full(nj, defaults.DP_VELOCITY_MARGIN), np.full(nj, defaults.DP_JERK_MARGIN), [0.0]]
    )
    return r, g, rho


def limit_penalty(
    traj: SplineTrajectory,
    xs: np.ndarray,
    us: np.ndarray,
    velocity: np.ndarray,
    jerk: np.ndarray,
    dt: float,
    A: np.ndarray | None = None,
    B: np.ndarray | None = None,
) -> tuple[float, StageCost | None]:
    """Penalty dt w sum(max(|r| - rho, 0)^2) on the joint velocity and jerk ratios r at both
    ends of every step (rho < 1 is a margin for what happens between them) and on s' below
    ``DP_MIN_RATE`` (the path is never run backwards); with A, B (the linearised steps), also its
    Gauss-Newton quadratic model in (x_k, u_k), the step's end through x_k+1 = A x_k + B u_k.

    xs: (N + 1, 7 + 4 k) states (k band pendulums), us: (N,). With q_s, q_ss, q_sss of the
    spline at s, q' = q_s s' and q''' = q_sss s'^3 + 3 q_ss s' s'' + q_s s''' (q_ssss = 0 on a
    cubic).
    """
    r0, g0, rho = _limit_rows(traj, xs[:-1], us, velocity, jerk)
    r1, g1, _ = _limit_rows(traj, xs[1:], us, velocity, jerk)
    nx = xs.shape[1]
    if nx > N_STATE:  # the band's pendulums: no limited quantity depends on them
        g0, g1 = (_pad_states(g, nx) for g in (g0, g1))
    h0, h1 = np.maximum(r0 - rho, 0.0), np.maximum(r1 - rho, 0.0)
    w = 2.0 * dt * defaults.DP_LIMIT_WEIGHT
    cost = 0.5 * w * float(np.sum(h0**2) + np.sum(h1**2))
    if A is None or B is None:
        return cost, None
    g1_x = np.einsum("nki,nij->nkj", g1[..., :nx], A)
    g1 = np.concatenate(
        [g1_x, (np.einsum("nki,ni->nk", g1[..., :nx], B) + g1[..., nx])[..., None]], 2
    )
    h = np.hstack([h0, h1])
    active = (h > 0)[..., None] * np.concatenate([g0, g1], axis=1)
    hess = w * np.einsum("nki,nkj->nij", active, active)
    grad = w * np.einsum("nk,nki->ni", h, active)
    stage = StageCost(
        hess[:, :nx, :nx], hess[:, :nx, nx], grad[:, :nx], hess[:, nx, nx], grad[:, nx]
    )
    return cost, stage


def _pad_states(g: np.ndarray, nx: int) -> np.ndarray:
    """Gradients (N, k, 8) over [x (7), u] as (N, k, nx + 1) over [x (nx), u]."""
    out = np.zeros((*g.shape[:2], nx + 1))
    out[..., :N_STATE] = g[..., :N_STATE]
    out[..., nx] = g[..., N_STATE]
    return out


def joint_samples(traj: SplineTrajectory, ret: Retiming, dt: float):
    """q, q', q'', q''' (m, n_joints) of the re-timed path on the grid dt * arange(m), by the
    chain rule on the spline's exact derivatives; t = 0 .. ret.duration."""
    n = int(round(ret.duration / dt))
    s, sd, sdd, sddd = ret.clock(dt * np.arange(n + 1))
    s = np.clip(s, 0.0, traj.duration)
    q, q1, q2, q3 = traj.evaluate(s)
    return (q, *_chain_rule(q1, q2, q3, sd[:, None], sdd[:, None], sddd[:, None]))
