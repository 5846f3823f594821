"""Anti-slosh filters of a sampled motion, tuned to the liquid's first mode.

One signature for the family, ``apply(filt, positions, dt) -> positions``: ``positions`` (n, d)
[m] at rest at both ends on a grid of period dt; the result is longer by the filter's delay and
ends at rest at the same point. The filters:

- input shapers and seed 001's exponential filter (planner/shaping.py, applied exactly to the
  linear interpolant of the samples);
- seed 003's IIR filters (eqs. 8-9): the liquid's response becomes a critically damped second or
  third order one with pole -tau, discretised with the first-order (triangle) hold of eq. 10;
- the chain of three FIR windows of seed 003 sec. 3.4 (``fir_chain``), which builds a motion from
  a step rather than filtering one.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import signal

from planner import defaults, shaping
from planner.errors import InvalidInput
from planner.motion.laws import budget


@dataclass(frozen=True)
class IIRFilter:
    """F(s) = tau^k / (omega^2 (s + tau)^k) (s^2 + 2 zeta omega s + omega^2), k = 2 (seed 003
    eq. 8) or 3 (eq. 9): F G = -tau^k / (omega^2 (s + tau)^k) for the liquid's G(s) of eq. 3.

    omega [rad/s], zeta [-] of the mode; tau [1/s] the pole of the response (larger: shorter
    delay, closer to inverting the model); order k. Unit gain at rest (F(0) = 1).
    """

    omega: float
    zeta: float
    tau: float
    order: int = 2
    name: str = "iir"

    def __post_init__(self) -> None:
        if not (math.isfinite(self.tau) and self.tau > 0.0):
            raise InvalidInput(f"tau must be a positive rate [1/s], got {self.tau!r}", field="tau")
        if self.order not in (2, 3):
            raise InvalidInput(f"IIR order must be 2 or 3, got {self.order}", field="method")

    def transfer(self) -> tuple[np.ndarray, np.ndarray]:
        """Continuous numerator and denominator of F(s), highest power first."""
        w, z, t, k = self.omega, self.zeta, self.tau, self.order
        num = t**k / w**2 * np.array([1.0, 2.0 * z * w, w**2])
        den = np.poly(-t * np.ones(k))
        return num, den

    def discrete(self, dt: float) -> tuple[np.ndarray, np.ndarray]:
        """(b, a) of the triangle-hold equivalent H(z) = (z - 1)^2 / (T z) Z{F(s) / s^2}.

        Seed 003 eq. 10 prints (z - 1) / (T z); with one factor (z - 1) the identity F = 1 would
        map to T z / (z - 1) (an integrator), with two it maps to 1, which is the first-order
        hold the paper names. scipy's ``cont2discrete(method="foh")`` is that equivalent; the
        tests check it against the exact response to the linear interpolant of the input and
        against the poles of eqs. 11-12.
        """
        b, a, _ = signal.cont2discrete(self.transfer(), dt, method="foh")
        b = np.atleast_1d(np.squeeze(b))
        return b / a[0], a / a[0]

    def settle_time(self, tolerance: float) -> float:
        """Time [s] the tail of the critically damped response takes to fall below
        ``tolerance`` of the step: (sum_{i<k} (tau t)^i / i!) e^{-tau t} = tolerance."""
        x = 1.0
        for _ in range(200):
            poly = sum(x**i / math.factorial(i) for i in range(self.order))
            x = -math.log(tolerance / poly)
        return x / self.tau


def box(width: float) -> shaping.ExponentialFilter:
    """A moving average of ``width`` [s], exact for any width (seed 003 eq. 13): the undamped
    exponential filter of seed 001 is one whose period is the width."""
    if not (math.isfinite(width) and width > 0.0):
        raise InvalidInput(f"FIR window must be positive, got {width!r} s", field="duration")
    return shaping.ExponentialFilter(2.0 * math.pi / width, 0.0, name="box")


def fir_widths(
    length: float, period: float, velocity: float, acceleration: float, jerk: float, duration
):
    """(T1, T2, T3) [s] of the chain (seed 003 sec. 4): T3 = ``period``, the damped period
    (eq. 5).

    With a prescribed ``duration``, T1 + T2 = duration - T3: the trapezoid acceleration of
    conditions (14) with the lowest acceleration, T2 = (D - T3) / 2, when D >= 3 T3; otherwise
    (14) cannot hold and T1 = T2 = D / 2, the lowest peak acceleration L / (T1 T2). Without one,
    T1 = L / v_max and T2 = v_max / a_max (T1 = T2 = sqrt(L / a_max) for a short stroke), T2
    widened so that the jerk L / (T1 T2 T3) stays within j_max.
    """
    t3 = period
    if duration is not None:
        rest = duration - t3
        if rest <= 0.0:
            raise InvalidInput(
                f"duration {duration:.3f} s is shorter than the FIR chain's sloshing window "
                f"T3 = {t3:.3f} s (the liquid's damped period); give at least {t3:.3f} s plus "
                "the time to move",
                field="duration",
            )
        if rest >= 3.0 * t3:
            return 0.5 * (rest + t3), 0.5 * (rest - t3), t3
        return 0.5 * rest, 0.5 * rest, t3
    t1, t2 = length / velocity, velocity / acceleration
    if t2 > t1:
        t1 = t2 = math.sqrt(length / acceleration)
    if length / (t1 * t2 * t3) > jerk:
        t2 = length / (t1 * t3 * jerk)
        if t2 > t1:
            t1 = t2 = math.sqrt(length / (t3 * jerk))
    return t1, t2, t3


def fir_chain(start, end, widths, omega: float, zeta: float, dt: float) -> np.ndarray:
    """(n, d) the step from ``start`` to ``end`` [m] through three windows of ``widths``
    [s] (seed 003 sec. 3.4): a motion of duration T1 + T2 + T3 whose T3 window cancels the mode
    of that period. The step through the first window is the ramp of constant velocity over T1,
    sampled exactly; the other two are applied exactly to its linear interpolant.

    The third window is seed 001's exponential filter of the damped mode (``zeta``), the
    exponential FIR that seed 003 sec. 3.4 mentions for damped systems: for zeta = 0 it is the
    box of eq. 13. With water's zeta ~ 0.005 the box leaves a residual (0.21 % of the poly5's on
    seed 003's large container, 1 m in 1 s, bench/motion_laws.py) where it leaves none."""
    t1, t2, t3 = widths
    budget(t1 + t2 + t3, dt, "limits", "raise the limits or shorten the stroke")
    t = dt * np.arange(math.ceil(t1 / dt - 1e-9) + 1)
    ramp = start + np.minimum(t / t1, 1.0)[:, None] * (end - start)
    ramp = shaping.shape(ramp, dt, box(t2))
    return shaping.shape(ramp, dt, shaping.ExponentialFilter(omega, zeta))


def apply(filt, positions: np.ndarray, dt: float) -> np.ndarray:
    """(n', d) the filtered motion (see the module's docstring); an IIR filter's tail is kept
    until it is within 1e-9 of the move (or 1e-12 m), then the last sample is the end point."""
    x = np.asarray(positions, dtype=float)
    if not isinstance(filt, IIRFilter):
        budget(x.shape[0] * dt + filt.duration, dt, "omega", "the filter alone is that long")
        return shaping.shape(x, dt, filt)
    b, a = filt.discrete(dt)
    rel = x - x[0]
    move = float(np.max(np.abs(rel[-1]))) or 1.0
    settle = filt.settle_time(defaults.MOTION_TAIL_TOLERANCE)
    budget(x.shape[0] * dt + settle, dt, "tau", "raise tau (the IIR tail is that long)")
    tail = math.ceil(settle / dt) + 2
    pad = np.vstack([rel, np.repeat(rel[-1:], tail, axis=0)])
    y = signal.lfilter(b, a, pad, axis=0)
    err = np.max(np.abs(y - rel[-1]), axis=1)
    far = np.nonzero(err > max(defaults.MOTION_TAIL_TOLERANCE * move, 1e-12))[0]
    end = (int(far[-1]) + 2) if far.size else rel.shape[0]
    y = y[: max(end, rel.shape[0])]
    y[-1] = rel[-1]
    return y + x[0]


def design(method: str, omega: float, zeta: float, tau: float | None = None):
    """The filter ``method`` (a shaper name, "exp", "iir", "iir3") tuned to the mode."""
    if method in ("iir", "iir3"):
        tau = defaults.IIR_TAU_PER_OMEGA * omega if tau is None else tau
        return IIRFilter(omega, zeta, tau, 3 if method == "iir3" else 2)
    return shaping.design(method, omega, zeta)


def delay(filt) -> float | None:
    """The filter's delay [s] when it is known before filtering (shapers and finite windows);
    None for an IIR filter, whose delay depends on the motion (seed 003 sec. 4)."""
    return None if isinstance(filt, IIRFilter) else float(filt.duration)
