import math

import numpy as np
import pytest
from scipy.special import jvp

from planner import slosh
from planner.errors import InvalidInput

# seed 001 Table 1: R = 97.5 mm, water; (h [m], omega "Model" [rad/s], delta "Model")
SEED001_TABLE1 = [(0.032, 10.180, 0.0052), (0.067, 12.563, 0.0037), (0.100, 13.306, 0.0033)]


def test_bessel_roots_are_zeros_of_j1_prime():
    xi = slosh.bessel_roots(4)
    assert xi[0] == pytest.approx(1.8412, abs=1e-4)  # seed 000: "xi_1 equals 1.841"
    np.testing.assert_allclose(jvp(1, xi), 0.0, atol=1e-12)
    assert np.all(np.diff(xi) > 0)


@pytest.mark.parametrize(("h", "omega_model", "_"), SEED001_TABLE1)
def test_frequency_matches_seed001_table1(h, omega_model, _):
    mode = slosh.modes(slosh.Container(radius=0.0975, fill_height=h))[0]
    assert mode.omega == pytest.approx(omega_model, rel=0.02)


def test_frequency_formula_written_out():
    c = slosh.Container(radius=0.075, fill_height=0.17, gravity=9.81)
    xi = 1.8411837813406595
    expected = math.sqrt(9.81 * xi / 0.075 * math.tanh(xi * 0.17 / 0.075))
    assert slosh.modes(c)[0].omega == pytest.approx(expected, rel=1e-12)


@pytest.mark.parametrize(("h", "_", "delta_model"), SEED001_TABLE1)
def test_damping_matches_seed001_table1(h, _, delta_model):
    c = slosh.Container(radius=0.0975, fill_height=h, kinematic_viscosity=1.004e-6)
    assert slosh.modes(c)[0].zeta == pytest.approx(delta_model, abs=1.5e-4)


def test_damping_ratio_is_dimensionless():
    """Same value with lengths in mm and times in ms (g and nu rescaled accordingly)."""
    si = slosh.Container(radius=0.1, fill_height=0.12, kinematic_viscosity=1e-6, gravity=9.81)
    # lengths x1000, times x1000: g [mm/ms^2] = 9.81e-3, nu [mm^2/ms] = 1e-6 * 1e6 / 1e3
    mm_ms = slosh.Container(
        radius=100.0, fill_height=120.0, height=250.0, kinematic_viscosity=1e-3, gravity=9.81e-3
    )
    assert slosh.damping_ratio(mm_ms) == pytest.approx(slosh.damping_ratio(si), rel=1e-12)
    # the frequency scales as 1/time: omega [rad/ms] = omega [rad/s] / 1000
    assert slosh.modes(mm_ms)[0].omega == pytest.approx(slosh.modes(si)[0].omega / 1000, rel=1e-12)


@pytest.mark.parametrize("radius", [0.05, 0.1, 0.2])
def test_damping_plausible_for_water(radius):
    zeta = slosh.modes(slosh.Container(radius=radius, fill_height=radius, height=3 * radius))[
        0
    ].zeta
    assert 1e-3 <= zeta <= 1e-2


def test_equivalent_pendulum_and_msd():
    c = slosh.Container(radius=0.075, fill_height=0.17)
    for m in slosh.modes(c, 3):
        assert m.pendulum_length == pytest.approx(9.81 / m.omega**2)
        assert math.sqrt(m.stiffness / m.mass) == pytest.approx(m.omega)
        assert m.damping == pytest.approx(2 * m.zeta * m.omega * m.mass)
    fractions = [m.mass_fraction for m in slosh.modes(c, 3)]
    assert all(0 < f < 1 for f in fractions) and fractions == sorted(fractions, reverse=True)
    # shallow-liquid limit of the mass fraction: 2 / (xi^2 - 1) (tanh x ~ x)
    shallow = slosh.Container(radius=1.0, fill_height=1e-4)
    xi = slosh.bessel_roots(1)[0]
    assert slosh.modes(shallow)[0].mass_fraction == pytest.approx(2 / (xi**2 - 1), rel=1e-6)


def test_vertical_acceleration_shifts_frequency():
    """Seed 000 section 4: 2.3 Hz at rest becomes about 2.4 Hz under +1 m/s^2."""
    w0 = 2 * math.pi * 2.3
    w = slosh.frequency_under_vertical_acceleration(w0, 1.0)
    assert w / (2 * math.pi) == pytest.approx(2.3 * math.sqrt(10.81 / 9.81))
    assert 2.38 < w / (2 * math.pi) < 2.45
    lo, hi = slosh.frequency_band(w0, np.array([-4.0, 0.0, 4.0]))
    assert lo < w0 < hi
    with pytest.raises(InvalidInput):
        slosh.frequency_under_vertical_acceleration(w0, -10.0)


def test_wave_height_of_planar_surface_tilt():
    """Deep liquid, first mode: x_1 = l_1 theta gives eta ~ R theta (planar free surface)."""
    c = slosh.Container(radius=0.1, fill_height=0.5, height=0.6)
    mode = slosh.modes(c)[0]
    theta = 0.01
    eta = slosh.wave_height([[mode.pendulum_length * theta]], c, [mode.xi])
    assert eta[0] == pytest.approx(c.radius * theta, rel=0.02)


def test_msd_response_static_deflection():
    """A constant acceleration a settles at x = -a / omega^2."""
    c = slosh.Container(radius=0.075, fill_height=0.17)
    ms = slosh.modes(c, 2)
    t = np.linspace(0.0, 400.0, 40001)
    x = slosh.msd_response(t, np.full(t.size, 2.0), ms)
    np.testing.assert_allclose(x[-1], [-2.0 / m.omega**2 for m in ms], rtol=1e-3)


@pytest.mark.parametrize(
    "kwargs",
    [
        {"radius": -0.1, "fill_height": 0.1},
        {"radius": 0.1, "fill_height": float("nan")},
        {"radius": 0.1, "fill_height": 0.3, "height": 0.25},
    ],
)
def test_invalid_container(kwargs):
    with pytest.raises(InvalidInput):
        slosh.Container(**kwargs)
