"""Base motion laws (planner/motion/laws.py): ends, rest, limits, and independent constructions."""

import math

import numpy as np
import pytest

from planner import shaping
from planner.errors import InvalidInput
from planner.motion import laws

DT = 1e-3
LINE = np.array([[0.0, 0.0, 0.0], [0.6, 0.8, 0.0]])  # 1 m


def _derivatives(x, dt=DT):
    v = np.gradient(x, dt, axis=0)
    a = np.gradient(v, dt, axis=0)
    return v, a, np.gradient(a, dt, axis=0)


@pytest.mark.parametrize("name", list(laws.LAWS))
def test_every_law_goes_from_rest_to_rest_within_its_limits(name):
    lim = laws.Limits(1.0, 2.0, 10.0)
    leg = laws.leg(name, LINE, lim, None, DT)
    x = leg.positions
    assert np.allclose(x[0], LINE[0], atol=1e-12) and np.allclose(x[-1], LINE[1], atol=1e-12)
    assert (x.shape[0] - 1) * DT - DT < leg.duration <= (x.shape[0] - 1) * DT + 1e-12
    v, a, j = (np.linalg.norm(d, axis=1) for d in _derivatives(x))
    # sampled central differences of a law at its limits: within a few per mille
    assert v.max() <= lim.velocity * 1.001
    assert a.max() <= lim.acceleration * 1.003
    assert j.max() <= lim.jerk * 1.05
    # and one of them is reached (the shortest such law)
    assert max(v.max() / lim.velocity, a.max() / lim.acceleration, j.max() / lim.jerk) > 0.95


def test_modified_trapezoid_has_the_published_peak_coefficients():
    """Biagiotti and Melchiorri's modified trapezoid: a_max = 4.888 h / T^2, v_max = 2 h / T."""
    c_v, c_a, c_j = laws.MODTRAP_PEAKS
    assert c_v == pytest.approx(2.0, abs=1e-12)
    assert c_a == pytest.approx(4.888, abs=5e-4)
    tau = np.linspace(0.0, 1.0, 200001)
    s = laws.modtrap_progress(tau)
    v, a, _ = _derivatives(s[:, None], tau[1] - tau[0])
    assert np.abs(v).max() == pytest.approx(c_v, rel=1e-6)
    assert np.abs(a).max() == pytest.approx(c_a, rel=1e-6)
    assert s[100000] == pytest.approx(0.5, abs=1e-14)


def test_poly5_peaks():
    tau = np.linspace(0.0, 1.0, 100001)
    poly = np.polynomial.Polynomial([0, 0, 0, 10, -15, 6])
    assert np.allclose(laws.poly5_progress(tau), poly(tau), atol=1e-14)
    for k, want in enumerate(laws.POLY5_PEAKS, start=1):
        assert np.abs(poly.deriv(k)(tau)).max() == pytest.approx(want, rel=1e-8)


def test_double_s_phases_match_its_length_and_limits():
    lim = laws.Limits(1.0, 2.0, 10.0)
    for length in (0.05, 0.3, 1.0, 5.0):
        tj, ta, tv = laws.double_s_times(length, lim)
        progress, total = laws.double_s_progress(length, lim)
        assert total == pytest.approx(2.0 * ta + tv)
        a_peak = lim.jerk * tj
        v_peak = a_peak * (ta - tj)
        assert a_peak <= lim.acceleration * (1 + 1e-12)
        assert v_peak <= lim.velocity * (1 + 1e-12)
        assert v_peak * (ta + tv) == pytest.approx(length, rel=1e-9)  # the area under v
        assert progress(np.array([1.0]))[0] == pytest.approx(1.0)


def test_two_point_bspline_is_the_step_through_three_moving_averages():
    """Seed 001 sec. 4.4 generates its uniform B-splines by a chain of FIR filters: the step
    through three moving averages of the knot spacing is the two-point B-spline."""
    leg = laws.bspline(LINE, laws.Limits(), None, DT)
    spacing = leg.duration / 3.0
    step = np.vstack([LINE[0], np.repeat(LINE[1:], 1, axis=0)])
    # a step at t = 0 is the linear interpolant rising over the first sample; its three
    # windows land DT later than the B-spline, which starts its rise at t = 0
    x = step
    for _ in range(3):
        x = shaping.shape(x, DT, shaping.ExponentialFilter(2 * math.pi / spacing, 0.0))
    t = DT * np.arange(x.shape[0])
    curve = laws.bspline_curve(LINE)
    want = curve(np.clip((t - 0.5 * DT) / spacing, 0.0, 3.0))
    assert np.max(np.abs(x - want)) < 2e-5  # half a sample's shift of a smooth curve


def test_bspline_passes_through_its_via_points_at_its_knots():
    pts = np.array([[0, 0, 0], [0.4, 0.2, 0.1], [0.6, 0.5, 0.0], [0.3, 0.8, 0.2], [0, 0, 0.1]])
    curve = laws.bspline_curve(pts)
    assert curve.t[-4] == pytest.approx(pts.shape[0] + 1)
    for i in range(1, pts.shape[0] - 1):
        assert np.allclose(curve(i + 1.0), pts[i], atol=1e-12)
    for end in (0.0, pts.shape[0] + 1.0):
        assert np.allclose(curve(end, 1), 0.0, atol=1e-12)
        assert np.allclose(curve(end, 2), 0.0, atol=1e-12)


def test_bad_legs_name_their_field():
    with pytest.raises(InvalidInput) as e:
        laws.leg("poly5", np.array([[0.0], [0.5], [1.0]]), laws.Limits(), None, DT)
    assert e.value.field == "law" and "bspline" in e.value.message
    with pytest.raises(InvalidInput) as e:
        laws.leg("double_s", np.array([[0.3, 0, 0], [0.3, 0, 0]]), laws.Limits(), None, DT)
    assert e.value.field == "waypoints"
    with pytest.raises(InvalidInput) as e:
        laws.Limits(velocity=-1.0)
    assert e.value.field == "limits.velocity"
    with pytest.raises(InvalidInput) as e:
        laws.leg("poly5", LINE, laws.Limits(velocity=1e-6), None, DT)
    assert e.value.field == "limits" and "samples" in e.value.message
