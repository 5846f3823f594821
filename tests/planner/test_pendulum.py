import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from planner import pendulum
from tests.factories import SEED_PENDULUM, rest_to_rest


def test_energy_conserved_on_fixed_support():
    p = pendulum.Pendulum(length=0.2)
    t = np.linspace(0.0, 10.0, 2001)
    # 3-D initial condition: 40 deg off vertical with a tangential rate (a conical swing)
    th = math.radians(40)
    n0 = np.array([math.sin(th), 0.0, -math.cos(th)])
    y0 = np.concatenate([n0, [0.0, 3.0, 0.0]])
    y = pendulum.integrate(t, lambda _t: np.zeros(3), p, y0=y0)
    e = pendulum.energy(y[:, :3], y[:, 3:], p)
    assert np.max(np.abs(e - e[0])) / abs(e[0]) < 1e-6
    np.testing.assert_allclose(np.linalg.norm(y[:, :3], axis=1), 1.0, atol=1e-7)


def test_small_angle_agrees_with_linear_model():
    """A gentle move: sway matches the linear oscillator th'' + w^2 th = -a / L to 1 %."""
    p = SEED_PENDULUM
    t, pos = rest_to_rest(distance=0.01, duration=1.0)
    hist = pendulum.simulate(t, pos, p)
    # independent linear solution, the same acceleration, planar
    w2 = p.gravity / p.length
    s = lambda tt: np.clip(tt, 0, 1)  # noqa: E731
    acc = lambda tt: 0.01 * (60 * s(tt) - 180 * s(tt) ** 2 + 120 * s(tt) ** 3) * (tt <= 1)  # noqa: E731
    lin = solve_ivp(
        lambda tt, y: [y[1], -w2 * y[0] - acc(tt) / p.length],
        (0, hist.times[-1]),
        [0, 0],
        t_eval=hist.times,
        rtol=1e-10,
        atol=1e-12,
        max_step=0.01,
    )
    linear_peak = np.max(np.abs(lin.y[0]))
    assert hist.peak == pytest.approx(np.max(np.abs(lin.y[0][: t.size])), rel=0.01)
    assert hist.residual == pytest.approx(np.max(np.abs(lin.y[0][t.size - 1 :])), rel=0.01)
    assert linear_peak > 0


def test_residual_window_and_rest():
    t, pos = rest_to_rest()
    hist = pendulum.simulate(t, pos, SEED_PENDULUM)
    assert hist.times[-1] == pytest.approx(t[-1] + 5.0)
    assert hist.residual == pytest.approx(np.max(hist.angles[t.size - 1 :]))
    # undamped: the residual swing keeps its amplitude during the window
    assert hist.residual > 0.1


def test_damping_decays_the_swing():
    t, pos = rest_to_rest()
    free = pendulum.simulate(t, pos, pendulum.Pendulum(0.2, 0.0))
    damped = pendulum.simulate(t, pos, pendulum.Pendulum(0.2, 0.05))
    assert damped.angles[-1] < 0.5 * free.residual


def _integrate_casadi(f, t, acc):
    def rhs(tt, x):
        return np.asarray(f(x, acc(tt))).ravel()

    return solve_ivp(
        rhs, (t[0], t[-1]), np.zeros(4), t_eval=t, rtol=1e-10, atol=1e-12, max_step=0.01
    ).y.T


def test_casadi_nonlinear_matches_simulator_in_3d():
    """The angle form in CasADi and the direction-vector simulator are independent derivations."""
    p = pendulum.Pendulum(0.2, 0.02)
    t = np.arange(0.0, 1.5 + 1e-9, 0.01)
    # a 3-D support path with a vertical component
    pos = np.stack(
        [0.4 * np.sin(2 * t) ** 2, 0.3 * (1 - np.cos(3 * t)), 0.1 * np.sin(t) ** 2], axis=1
    )
    pos[:, 0] *= np.exp(-0.0 * t)
    hist = pendulum.simulate(t, pos, p, residual_window=0.5)
    from scipy.interpolate import CubicSpline

    acc = CubicSpline(t, pos, bc_type="clamped").derivative(2)
    x = _integrate_casadi(pendulum.casadi_nonlinear(p), t, acc)
    np.testing.assert_allclose(pendulum.angles_to_sway(x), hist.angles[: t.size], atol=1e-6)
    assert hist.peak > math.radians(10)  # a real nonlinear test, not a small-angle one


def test_casadi_linear_matches_simulator_at_small_angles():
    p = SEED_PENDULUM
    t, pos = rest_to_rest(distance=0.005, duration=0.8)
    pos[:, 1] = pos[:, 0] * 0.5
    hist = pendulum.simulate(t, pos, p, residual_window=1.0)
    from scipy.interpolate import CubicSpline

    acc = CubicSpline(t, pos, bc_type="clamped").derivative(2)
    x = _integrate_casadi(pendulum.casadi_linear(p), t, acc)
    sway = np.hypot(x[:, 0], x[:, 2])
    np.testing.assert_allclose(sway, hist.angles[: t.size], rtol=0.01, atol=1e-3 * hist.peak)


def test_invalid_pendulum():
    with pytest.raises(pendulum.InvalidInput):
        pendulum.Pendulum(length=0.0)
    with pytest.raises(pendulum.InvalidInput):
        pendulum.Pendulum(length=0.2, damping_ratio=1.0)


@pytest.mark.parametrize(
    ("distance", "duration", "length", "zeta"),
    [(0.5, 1.0, 0.2, 0.0), (0.4, 0.9, 0.0408, 0.0037), (0.05, 2.0, 0.2, 0.01)],
)
def test_the_compiled_simulation_agrees_with_dop853(distance, duration, length, zeta):
    """simulate's fixed-step RK4 against scipy's DOP853 (rtol 1e-9) on the same clamped-spline
    acceleration, in transit and in the rest window, up to 45 deg of sway: within 1e-4 deg."""
    from scipy.interpolate import CubicSpline

    t, pos = rest_to_rest(distance, duration)
    pos[:, 1] = 0.3 * pos[:, 0] ** 2  # a curved, 3-D path
    pos[:, 2] = 0.1 * np.sin(np.pi * t / duration) ** 2
    p = pendulum.Pendulum(length, zeta)
    fast = pendulum.simulate(t, pos, p)
    acc = CubicSpline(t, pos, bc_type="clamped").derivative(2)
    moving = pendulum.integrate(t, acc, p, max_step=t[1] - t[0])
    rest_t = t[-1] + (t[1] - t[0]) * np.arange(fast.times.size - t.size + 1)
    resting = pendulum.integrate(rest_t, lambda _t: np.zeros(3), p, y0=moving[-1])
    ref = np.degrees(pendulum.sway_angle(np.vstack([moving, resting[1:]])[:, :3]))
    assert np.abs(np.degrees(fast.angles) - ref).max() < 1e-4
    assert ref.max() > 0.5  # it swayed
