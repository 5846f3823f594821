"""Anti-slosh filters of motion laws (planner/motion/filters.py) against seed 003's formulas and
independent computations."""

import math

import numpy as np
import pytest
from scipy import signal

from planner.motion import filters

W, Z, TAU, T = 20.0, 0.005, 60.0, 1e-3


def _eq11(w, z, tau, ts):
    """Seed 003 eq. 11, transcribed: a1, a2 and b0..b3 (b0 multiplies u(k+1))."""
    e = math.exp(-tau * ts)
    q = (tau / w) ** 2 / ts
    a_ = 2 * (z * w * tau - w**2) / tau**3
    b_ = (w / tau) ** 2
    c_ = -2 * (z * w * tau - w**2) / tau**3
    d_ = (tau**2 - 2 * z * w * tau + w**2) / tau**2
    b = [
        q * (a_ + c_),
        q * ((-2 * a_ - c_ + d_ * ts) * e - a_ + b_ * ts - 2 * c_),
        q * (a_ * e**2 + (2 * a_ - 2 * b_ * ts + 2 * c_ - 2 * d_ * ts) * e + c_),
        q * ((-a_ + b_ * ts) * e**2 + (-c_ + d_ * ts) * e),
    ]
    return np.array(b), np.array([1.0, -2 * e, e * e])


def _eq12(w, z, tau, ts):
    """Seed 003 eq. 12, transcribed: a1..a3 and b0..b4."""
    e = math.exp(-tau * ts)
    q = tau**3 / (w**2 * ts)
    a_ = (2 * z * w * tau - 3 * w**2) / tau**4
    b_ = w**2 / tau**3
    c_ = (-2 * z * w * tau + 3 * w**2) / tau**4
    db = -2 * (z * w * tau - w**2) / tau**3 * ts * e
    eb = (tau**2 - 2 * z * w * tau + w**2) / tau**2 * ts**2 / 2 * e
    b = [
        q * (a_ + c_),
        q * ((-3 * a_ - 2 * c_) * e - a_ - 2 * c_ + db + eb + b_ * ts),
        q
        * (
            (3 * a_ + c_) * e**2
            + (3 * a_ - 3 * b_ * ts + 4 * c_ - db + eb) * e
            + c_
            - 2 * db
            - 2 * eb
        ),
        q
        * (
            -a_ * e**3
            + (-3 * a_ + 3 * b_ * ts - 2 * c_) * e**2
            + (-2 * c_ + 2 * db - 2 * eb) * e
            + db
            + eb
        ),
        q * ((a_ - b_ * ts) * e**3 + c_ * e**2 + (-db + eb) * e),
    ]
    return np.array(b), np.array([1.0, -3 * e, 3 * e * e, -(e**3)])


@pytest.mark.parametrize(("order", "paper"), [(2, _eq11), (3, _eq12)])
def test_iir_discretisation_is_seed_003s_eqs_11_and_12(order, paper):
    """scipy's first-order hold of eq. 8 (9) has exactly the coefficients of eq. 11 (12).

    The paper's b0, the weight of u(k+1), is Q (A + C) = 0 (C = -A in both), so the filters are
    causal after all: its b1.. are scipy's b0.. . Eq. 10 as printed, (z - 1) / (T z), is
    garbled: the first-order (triangle) hold is (z - 1)^2 / (T z) Z{H(s) / s^2}."""
    b, a = filters.IIRFilter(W, Z, TAU, order).discrete(T)
    pb, pa = paper(W, Z, TAU, T)
    assert pb[0] == pytest.approx(0.0, abs=1e-9 * np.abs(pb).max())
    np.testing.assert_allclose(a, pa, rtol=1e-12)
    np.testing.assert_allclose(b, pb[1:], rtol=1e-9)


@pytest.mark.parametrize("order", [2, 3])
def test_iir_filter_is_the_exact_response_to_the_linear_interpolant(order):
    """The triangle hold's defining property, against scipy's lsim of F(s) itself."""
    f = filters.IIRFilter(W, Z, TAU, order)
    t = T * np.arange(1500)
    u = np.clip(t / 0.8, 0.0, 1.0) ** 2 * (3 - 2 * np.clip(t / 0.8, 0.0, 1.0))
    b, a = f.discrete(T)
    y = signal.lfilter(b, a, u)
    num, den = f.transfer()
    num = np.concatenate([np.zeros(den.size - num.size), num])
    # F = d + a strictly proper rest (d = 0 for the third order)
    d = num[0] / den[0]
    rest = np.polysub(num, d * den)[1:]  # the leading power cancels
    _, y_exact, _ = signal.lsim((rest, den), u, t, interp=True)
    np.testing.assert_allclose(y, y_exact + d * u, atol=1e-9)
    assert f.discrete(T)[0].sum() / f.discrete(T)[1].sum() == pytest.approx(1.0)  # unit DC gain


@pytest.mark.parametrize("order", [2, 3])
def test_iir_settle_time_is_where_the_critically_damped_tail_falls_to_the_tolerance(order):
    f = filters.IIRFilter(W, Z, TAU, order)
    x = TAU * f.settle_time(1e-6)
    tail = sum(x**i / math.factorial(i) for i in range(order)) * math.exp(-x)
    assert tail == pytest.approx(1e-6, rel=1e-9)


def _eq15(u, n):
    """Seed 003 eq. 15 literally: q(k) = q(k-1) + (u(k) + u(k-1) - u(k-n) - u(k-n-1)) / (2n)."""
    u = np.concatenate([np.full(n + 1, u[0]), u, np.full(n, u[-1])])
    q = np.full_like(u, u[0])
    for k in range(n + 1, u.size):
        q[k] = q[k - 1] + (u[k] + u[k - 1] - u[k - n] - u[k - n - 1]) / (2.0 * n)
    return q[n + 1 :]


def test_the_fir_window_is_eq_15_when_its_width_is_a_whole_number_of_samples():
    from planner import shaping

    u = np.clip(np.arange(400) / 150.0, 0.0, 1.0)
    for n in (7, 50, 173):
        ours = shaping.shape(u, T, filters.box(n * T))
        np.testing.assert_allclose(ours, _eq15(u, n)[: ours.size], atol=1e-12)


def test_fir_widths_follow_seed_003s_conditions():
    period = 0.318
    # a prescribed duration long enough for conditions (14): a trapezoid acceleration
    t1, t2, t3 = filters.fir_widths(1.0, period, 1, 1, 1, duration=1.5)
    assert t1 + t2 + t3 == pytest.approx(1.5) and t3 == period
    assert t1 >= t2 + t3 - 1e-12 and t2 >= t3 - 1e-12
    # too short for (14): the lowest acceleration, T1 = T2
    t1, t2, _ = filters.fir_widths(1.0, period, 1, 1, 1, duration=1.0)
    assert t1 == pytest.approx(t2) and t1 + t2 == pytest.approx(1.0 - period)
    # free: the limits
    t1, t2, t3 = filters.fir_widths(1.0, period, 1.4, 4.1, 1e3, duration=None)
    assert t1 == pytest.approx(1 / 1.4) and t2 == pytest.approx(1.4 / 4.1)
