import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from planner import pendulum, shaping
from planner.errors import InvalidInput
from tests.factories import SEED_PENDULUM, rest_to_rest

KINDS = ["zv", "zvd", "zvdd", "ei", "ei2", "exp"]


def _residual_by_hand(amps, times, omega, zeta):
    """Seed 003 sec. 3.1 written out: sqrt((sum B cos g)^2 + (sum B sin g)^2), normalised."""
    t_n = times[-1]
    wd = omega * math.sqrt(1 - zeta**2)
    c = sum(
        a * math.exp(-zeta * omega * (t_n - t)) * math.cos(wd * (t_n - t))
        for a, t in zip(amps, times, strict=True)
    )
    s = sum(
        a * math.exp(-zeta * omega * (t_n - t)) * math.sin(wd * (t_n - t))
        for a, t in zip(amps, times, strict=True)
    )
    return math.hypot(c, s)


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("zeta", [0.0, 0.003, 0.05, 0.2])
def test_residual_at_design_frequency(kind, zeta):
    omega = 7.0
    f = shaping.design(kind, omega, zeta)
    expected = shaping.defaults.EI_VIBRATION if kind == "ei" else 0.0
    assert abs(float(f.residual(omega, zeta)) - expected) < 1e-9
    assert f.kernel(0.01).sum() == pytest.approx(1.0, abs=1e-12)
    if isinstance(f, shaping.Shaper):
        assert f.amplitudes.sum() == pytest.approx(1.0, abs=1e-12)
        assert np.all(f.amplitudes > 0) and f.times[0] == 0.0
        for w in (5.0, 7.7):
            assert float(f.residual(w, zeta)) == pytest.approx(
                _residual_by_hand(f.amplitudes, f.times, w, zeta), abs=1e-12
            )


def test_textbook_amplitudes():
    k = shaping.k_factor(0.1)
    zv = shaping.zv(3.0, 0.1)
    np.testing.assert_allclose(zv.amplitudes, [1 / (1 + k), k / (1 + k)])
    assert zv.times[1] == pytest.approx(math.pi / (3.0 * math.sqrt(1 - 0.01)))  # seed 000 eq. 8
    np.testing.assert_allclose(
        shaping.zvd(3.0, 0.1).amplitudes, np.array([1, 2 * k, k * k]) / (1 + k) ** 2
    )
    np.testing.assert_allclose(shaping.zvdd(3.0).amplitudes, [1 / 8, 3 / 8, 3 / 8, 1 / 8])
    v = 0.05
    np.testing.assert_allclose(
        shaping.ei(3.0, 0.0, v).amplitudes, [(1 + v) / 4, (1 - v) / 2, (1 + v) / 4]
    )


def test_derivative_constraints():
    """ZV with k derivatives: the first k derivatives of V in omega vanish at the design point."""
    omega, zeta = 7.0, 0.02
    for k in range(4):
        f = shaping.zv_derivatives(omega, zeta, k)
        eps = 1e-2
        # V ~ c |dw|^(k+1): doubling the error multiplies V by 2^(k+1)
        ratio = f.residual(omega * (1 + 2 * eps), zeta) / f.residual(omega * (1 + eps), zeta)
        assert ratio == pytest.approx(2 ** (k + 1), rel=0.05)


def test_ei_humps():
    f = shaping.ei(7.0, 0.0, 0.05)
    r = np.linspace(0.5, 1.5, 2001)
    v = shaping.sensitivity(f, 7.0, 0.0, r)
    assert v.max() <= 1.0
    assert np.max(v[(r > 0.8) & (r < 1.2)]) == pytest.approx(0.05, abs=1e-9)  # hump at nominal
    assert np.min(v[r < 1.0]) < 1e-3 and np.min(v[r > 1.0]) < 1e-3  # two zeros either side
    f2 = shaping.ei2(7.0, 0.0, 0.05)
    v2 = shaping.sensitivity(f2, 7.0, 0.0, r)
    near = (r > 0.7) & (r < 1.3)
    assert np.max(v2[near]) == pytest.approx(0.05, abs=1e-4)
    # two-hump EI tolerates a wider band below 5 % than one-hump EI
    assert np.sum(v2 <= 0.05 + 1e-9) > np.sum(v <= 0.05 + 1e-9)


def test_exponential_filter_is_moving_average_without_damping():
    f = shaping.exponential(2 * math.pi, 0.0)  # T = 1 s
    assert f.duration == pytest.approx(1.0)
    taps = f.kernel(0.1)
    # exactly 10 samples per period: the hat-integrated box is [.05, .1 x 9, .05]
    np.testing.assert_allclose(taps, [0.05] + [0.1] * 9 + [0.05], atol=1e-12)


@settings(max_examples=12, deadline=None)
@given(
    omega=st.floats(4.0, 20.0),
    zeta=st.floats(0.0, 0.1),
    dt=st.floats(0.002, 0.02),
    kind=st.sampled_from(["zvd", "exp"]),
)
def test_cancellation_survives_sampling(omega, zeta, dt, kind):
    """Whatever dt (T/dt not an integer), the sampled shaper still cancels the mode: what it
    leaves is a hundredth of the sway the motion excites (its peak in transit; the unshaped
    residual alone is no scale: a motion may end near a node of the sway by chance, measured
    1.5e-4 rad against a peak of 0.059 for omega 19.2 rad/s, dt 1/64 s)."""
    p = pendulum.Pendulum(length=9.81 / omega**2, damping_ratio=zeta)
    t, pos = rest_to_rest(0.02, 0.6, dt)
    unshaped = pendulum.simulate(t, pos, p, residual_window=2.0)
    out = shaping.shape(pos, dt, shaping.design(kind, omega, zeta))
    shaped = pendulum.simulate(dt * np.arange(out.shape[0]), out, p, residual_window=2.0)
    assert shaped.residual < 0.01 * max(unshaped.residual, unshaped.peak) + 1e-7


def test_shape_keeps_ends_and_lengthens():
    t, pos = rest_to_rest()
    f = shaping.zvd(SEED_PENDULUM.omega)
    out = shaping.shape(pos, 0.01, f)
    assert out.shape == (pos.shape[0] + f.kernel(0.01).size - 1, 3)
    np.testing.assert_allclose(out[0], pos[0], atol=1e-15)
    np.testing.assert_allclose(out[-1], pos[-1], atol=1e-12)
    # an impulse between samples is interpolated, not rounded: shaping a ramp delays it exactly
    ramp = np.arange(200, dtype=float)
    shifted = shaping.shape(
        ramp, 0.01, shaping.Shaper("d", np.array([0.5, 0.5]), np.array([0.0, 0.0137]))
    )
    np.testing.assert_allclose(shifted[10:150], ramp[10:150] - 0.685, atol=1e-12)


@pytest.mark.parametrize("kind", ["zvd", "zvdd", "ei", "exp"])
def test_shaped_move_leaves_under_one_percent(kind):
    """Seed case: 0.5 m in 1 s, L = 0.2 m; shaped residual below 1 % of the unshaped one."""
    t, pos = rest_to_rest(0.5, 1.0)
    unshaped = pendulum.simulate(t, pos, SEED_PENDULUM)
    f = shaping.design(kind, SEED_PENDULUM.omega, 0.0)
    shaped_pos = shaping.shape(pos, 0.01, f)
    shaped = pendulum.simulate(0.01 * np.arange(shaped_pos.shape[0]), shaped_pos, SEED_PENDULUM)
    limit = 0.06 if kind == "ei" else 0.01  # EI leaves V = 5 % by design
    assert shaped.residual < limit * unshaped.residual


def test_unknown_shaper_and_bad_numbers():
    with pytest.raises(InvalidInput, match="available"):
        shaping.design("zv2lin_typo", 7.0)
    with pytest.raises(InvalidInput, match="omega"):
        shaping.zv(-1.0)
    with pytest.raises(InvalidInput, match="zeta"):
        shaping.zvd(7.0, 1.5)
    with pytest.raises(InvalidInput, match="vibration"):
        shaping.ei(7.0, 0.0, 0.9)


def test_the_exponential_kernel_of_a_decay_far_faster_than_its_step_is_finite():
    """Found by schemathesis on /v1/shapers: omega 10^4 rad/s, zeta 1 - 1e-16. The impulse
    response decays within 1e-4 s while a step of the kernel is 400 s long; the closed-form
    taps put the whole filter on the first one (quadrature left every node at 0: 0 / 0)."""
    f = shaping.design("exp", 10000.0, 0.9999999999999999)
    taps = f.kernel(f.duration / 100)
    assert np.all(np.isfinite(taps)) and abs(taps.sum() - 1.0) < 1e-12
    assert taps[0] > 1.0 - 1e-6


def test_the_exponential_kernel_in_closed_form_matches_a_fine_quadrature():
    """g_m = int f(tau) hat(tau / dt - m) dtau, against a 200-point trapezoid on every step."""
    f = shaping.design("exp", 7.0, 0.1)
    dt = 0.013
    taps = f.kernel(dt)
    ref = np.zeros_like(taps)
    for m in range(taps.size - 1):
        tau = np.linspace(m * dt, min((m + 1) * dt, f.duration), 200)
        u = (tau - m * dt) / dt
        g = f.impulse_response(tau)
        ref[m] += np.trapezoid(g * (1.0 - u), tau)
        ref[m + 1] += np.trapezoid(g * u, tau)
    np.testing.assert_allclose(taps, ref / ref.sum(), rtol=1e-4, atol=1e-9)
