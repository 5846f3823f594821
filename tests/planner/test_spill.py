"""planner.spill: the wave at the wall (seed 003 eqs. 3-4) and the rim rule."""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from planner import defaults, spill
from planner.pendulum import Pendulum, simulate
from planner.slosh import Container, modes
from tests.factories import rest_to_rest

SEED_CUP = Container(radius=0.075, fill_height=0.17, height=0.25)  # seed 000's container


def _sway(t, pos, container):
    return simulate(t, pos, Pendulum.from_mode(modes(container, 1)[0]))


def test_modal_displacements_match_a_direct_integration_of_eq_3():
    """Every mode along both axes against solve_ivp of eq. 3 with the same acceleration."""
    ms = modes(SEED_CUP, 3)
    t = np.arange(0.0, 2.0 + 1e-9, 0.002)
    acc = np.stack([3.0 * np.sin(5.0 * t) * (t < 1.2), -2.0 * np.sin(9.0 * t) ** 2], axis=1)
    x = spill.modal_displacements(t, acc, ms)
    for n, m in enumerate(ms):
        for axis in range(2):

            def rhs(tt, y, m=m, axis=axis):
                a = np.interp(tt, t, acc[:, axis])
                return [y[1], -a - 2 * m.zeta * m.omega * y[1] - m.omega**2 * y[0]]

            ref = solve_ivp(rhs, (0, 2.0), [0, 0], t_eval=t, rtol=1e-10, atol=1e-13, max_step=1e-3)
            scale = np.abs(ref.y[0]).max()
            assert np.abs(x[:, n, axis] - ref.y[0]).max() < 1e-4 * scale


def test_wall_gain_matches_seed_003_eq_4():
    ms = modes(SEED_CUP, 2)
    xi = np.array([m.xi for m in ms])
    expected = 8 / (xi * (xi**2 - 1)) * np.tanh(xi * 0.17 / 0.075)
    np.testing.assert_allclose(spill.wall_gains(SEED_CUP, ms), expected)
    # the first mode's pendulum length turns the gain into 8 R / (xi^2 (xi^2 - 1)) = 0.987 R
    g1_l = spill.wall_gains(SEED_CUP, ms[:1])[0] * ms[0].pendulum_length
    assert g1_l == pytest.approx(8 * 0.075 / (xi[0] ** 2 * (xi[0] ** 2 - 1)))
    assert g1_l == pytest.approx(0.987 * 0.075, rel=1e-3)


@pytest.mark.parametrize(("distance", "duration"), [(0.05, 2.0), (0.4, 0.9)])
def test_the_two_estimates_at_small_and_large_amplitude(distance, duration):
    """Small amplitude (0.05 m in 2 s, 0.5 deg): the pendulum and the multi-mode model agree
    (0.7 mm both). Large amplitude (0.4 m in 0.9 s, 29 deg of sway): the nonlinear pendulum's
    g_1 L sin(theta) gives 35.6 mm, the linear model 38.3 mm (it grows with the acceleration
    without bound, the sine saturates), a plane surface normal to the pendulum R tan(theta)
    41.0 mm. The check takes the larger of the two estimates."""
    t, pos = rest_to_rest(distance, duration, dt=0.005)
    sway = _sway(t, pos, SEED_CUP)
    w = spill.wave(t, pos, sway, SEED_CUP)
    model, pend = w.model.max(), w.pendulum.max()
    if distance < 0.1:
        assert math.degrees(sway.peak) < 5.0
        assert pend == pytest.approx(model, rel=0.05)
    else:
        assert 25.0 < math.degrees(max(sway.peak, sway.residual)) < 35.0
        assert pend < model
        # a plane surface normal to the pendulum would stand R tan(theta) high: higher still
        theta = float(np.max(sway.angles))
        assert 0.075 * math.tan(theta) > pend
    assert w.peak == pytest.approx(max(model, pend), rel=1e-9) or w.residual == pytest.approx(
        max(model, pend), rel=1e-9
    )


def test_the_rim_rule_refuses_a_motion_that_spills_and_keeps_a_gentle_one():
    """The seed cup with 10 mm of freeboard: 0.5 m in 1 s raises a wave of several cm and is
    refused, naming the wave and the freeboard; 0.05 m in 3 s stays within it."""
    tall = Container(radius=0.075, fill_height=0.17, height=0.18)
    t, pos = rest_to_rest(0.5, 1.0, dt=0.005)
    rep = spill.check(spill.wave(t, pos, _sway(t, pos, tall), tall), tall, 0.003)
    assert not rep.ok
    assert rep.worst > 0.02
    assert "10.0 mm of freeboard" in rep.message() and "spill_margin" in rep.message()
    t, pos = rest_to_rest(0.05, 3.0, dt=0.005)
    rep = spill.check(spill.wave(t, pos, _sway(t, pos, tall), tall), tall, 0.003)
    assert rep.ok and rep.message() == ""
    assert rep.worst < 0.007


def test_residual_wave_is_the_wave_after_the_motion():
    t, pos = rest_to_rest(0.3, 0.8, dt=0.005)
    w = spill.wave(t, pos, _sway(t, pos, SEED_CUP), SEED_CUP)
    after = w.times >= w.motion_end
    assert w.residual == pytest.approx(w.height[after].max())
    assert w.times[-1] == pytest.approx(t[-1] + defaults.RESIDUAL_WINDOW)
    assert w.residual > 0.0  # an unshaped quintic leaves the liquid sloshing


def test_allowed_sway_is_the_pendulum_estimate_inverted():
    cup = Container(radius=0.075, fill_height=0.17, height=0.19)
    theta = spill.allowed_sway(cup, 0.003)
    g1_l = spill.wall_gains(cup, modes(cup, 1))[0] * modes(cup, 1)[0].pendulum_length
    assert g1_l * math.sin(theta) == pytest.approx(0.017)
    assert spill.allowed_sway(Container(0.075, 0.17, 0.172), 0.003) == 0.0


def test_higher_modes_add_little_to_the_wave_of_a_plan_like_move():
    """SPILL_MODES (3): a fourth mode changes the peak wave of a brisk move by < 0.5 %."""
    t, pos = rest_to_rest(0.5, 1.0, dt=0.002)
    sway = _sway(t, pos, SEED_CUP)
    three = spill.wave(t, pos, sway, SEED_CUP, n_modes=3).model.max()
    four = spill.wave(t, pos, sway, SEED_CUP, n_modes=4).model.max()
    assert abs(four - three) < 0.005 * three
