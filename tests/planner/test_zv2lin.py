"""ZV2lin (seed 000 sec. 2.2) against the independent pendulum simulator of planner/pendulum.py."""

import math

import numpy as np
import pytest

from planner import pendulum, shaping, zv2lin

L = 0.2  # seed 000 Fig. 11: pendulum 0.2 m (omega 7.0 rad/s), hand radius 0.2 m, zeta 0
W = math.sqrt(9.81 / L)
RADIUS, RATE, TRAVEL = 0.2, 0.58, math.pi / 2


def _simulated(shaper):
    t, pos = zv2lin.rotation_path(TRAVEL, RATE, RADIUS, shaper, dt=1e-3, start_yaw=-math.pi / 2)
    return pendulum.simulate(t, pos, pendulum.Pendulum(L)), t[-1]


@pytest.fixture(scope="module")
def fig11():
    design = zv2lin.zv2lin(W, 0.0, RATE, RADIUS, TRAVEL)
    return design, {
        k: _simulated(s) for k, s in (("none", None), ("zvd", shaping.zvd(W)), ("zv2lin", design))
    }


def test_fig11_zv2lin_beats_zvd_and_unshaped(fig11):
    design, sims = fig11
    res = {k: v[0].residual for k, v in sims.items()}
    assert res["zv2lin"] <= 0.5 * res["zvd"]
    assert res["zv2lin"] <= 0.05 * res["none"]
    assert design.duration <= shaping.damped_period(W, 0.0) + 1e-9
    # the unshaped rotation takes 2.71 s, as in the seed (2.7 s)
    assert sims["none"][1] == pytest.approx(TRAVEL / RATE, abs=1e-3)


def test_design_is_a_valid_shaper_and_cached(fig11):
    design, _ = fig11
    assert design.amplitudes.sum() == pytest.approx(1.0) and np.all(design.amplitudes >= 0)
    assert design.times[0] == 0.0 and np.all(np.diff(design.times) >= 0)
    again = zv2lin.zv2lin(W, 0.0, RATE, RADIUS, TRAVEL)
    np.testing.assert_array_equal(again.amplitudes, design.amplitudes)
    assert again.params["design_time_s"] == 0.0  # a cache hit


def test_reduces_to_zero_vibration_at_the_mode_as_the_rate_vanishes():
    """As Omega -> 0 the problem is linear: the design cancels the mode at omega0 exactly, as ZV
    does (its linear residual at omega0 below 1e-3 and below that at larger rates)."""
    v = [float(zv2lin.zv2lin(W, 0.0, rate, RADIUS, 0.1).residual(W)) for rate in (0.4, 0.1, 0.02)]
    assert v[2] < 1e-3 and v[2] < min(v[0], v[1])


def test_invalid_parameters():
    with pytest.raises(zv2lin.InvalidInput, match="radius"):
        zv2lin.zv2lin(W, 0.0, RATE, -0.1)
    with pytest.raises(zv2lin.InvalidInput, match="travel"):
        zv2lin.zv2lin(W, 0.0, RATE, RADIUS, 0.0)


@pytest.mark.slow
def test_wrist_and_yaw_decomposition_plans_verified():
    """Seed 000 sec. 3.2 as a suppression option: verified, and the sway is suppressed."""
    from planner import pipeline
    from planner.spec import Suppression
    from tests.factories import seed_reference_spec

    spec = seed_reference_spec(
        obstacles=(), suppression=Suppression("shape", "zvd", "zv2lin", "wrist_and_yaw")
    )
    m = pipeline.plan(spec).metrics
    assert m.max_velocity_ratio <= 1.0 + 1e-6 and m.max_jerk_ratio <= 1.0 + 1e-6
    assert m.residual_sway_deg < 0.02 * m.residual_sway_unshaped_deg
