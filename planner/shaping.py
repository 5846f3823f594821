"""Input shapers and the exponential filter; exact shaping of uniformly sampled motion.

Every shaper here is the undamped impulse pattern on half damped periods, t_j = j T/2
(seed 003 eqs. 5-6), with amplitude j multiplied by K^j, K = exp(-zeta pi / sqrt(1 - zeta^2))
(seed 000 eq. 7), and normalised to sum 1. For ZV and ZV-with-derivatives this is exactly the
published damped design; for the EI shapers the pattern's parameter is solved so that the
residual vibration at the design frequency is exactly V.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np
from scipy.optimize import brentq
from scipy.special import comb

from planner import defaults
from planner.errors import InvalidInput


def _check(omega: float, zeta: float) -> None:
    if not (math.isfinite(omega) and omega >= defaults.MIN_OMEGA):
        raise InvalidInput(
            f"omega must be a finite number >= {defaults.MIN_OMEGA} rad/s, got {omega!r} rad/s",
            field="omega",
        )
    if not (math.isfinite(zeta) and 0.0 <= zeta < 1.0):
        raise InvalidInput(f"zeta must be in [0, 1), got {zeta!r}", field="zeta")


def _check_vibration(vibration: float) -> None:
    if not (defaults.MIN_VIBRATION <= vibration < 0.5):
        raise InvalidInput(
            f"tolerable vibration must be in [{defaults.MIN_VIBRATION}, 0.5), got {vibration!r}",
            field="vibration",
        )


def damped_period(omega: float, zeta: float) -> float:
    """T = 2 pi / (omega sqrt(1 - zeta^2)) [s] (seed 001 eq. 10)."""
    return 2.0 * math.pi / (omega * math.sqrt(1.0 - zeta**2))


def k_factor(zeta: float) -> float:
    """K = exp(-zeta pi / sqrt(1 - zeta^2)) (seed 000 eq. 7)."""
    return math.exp(-zeta * math.pi / math.sqrt(1.0 - zeta**2))


class Filter(Protocol):
    """What shaping needs of a shaper or a filter."""

    name: str

    @property
    def duration(self) -> float: ...

    def residual(self, omega, zeta: float = 0.0): ...

    def kernel(self, dt: float) -> np.ndarray: ...


def _hat_taps(times: np.ndarray, weights: np.ndarray, dt: float) -> np.ndarray:
    """FIR taps that delay the linear interpolant of a sampled signal by each time exactly."""
    pos = np.asarray(times) / dt
    idx = np.floor(pos + 1e-9).astype(int)
    frac = np.clip(pos - idx, 0.0, 1.0)
    taps = np.zeros(idx.max() + 2)
    np.add.at(taps, idx, weights * (1.0 - frac))
    np.add.at(taps, idx + 1, weights * frac)
    return np.trim_zeros(taps, "b")


@dataclass(frozen=True)
class Shaper:
    """A train of impulses. amplitudes: (n,) [-], sum 1; times: (n,) [s], times[0] = 0."""

    name: str
    amplitudes: np.ndarray
    times: np.ndarray
    params: dict = field(default_factory=dict, compare=False)

    @property
    def duration(self) -> float:
        return float(self.times[-1])

    def residual(self, omega, zeta: float = 0.0):
        """Residual vibration relative to an unshaped impulse (seed 003 section 3.1).

        V = exp(-zeta omega t_N) |sum_j A_j exp(zeta omega t_j) exp(i omega_d t_j)|; ``omega``
        may be an array [rad/s].
        """
        w = np.asarray(omega, dtype=float)[..., None]
        wd = w * math.sqrt(1.0 - zeta**2)
        terms = (
            self.amplitudes
            * np.exp(zeta * w * (self.times - self.duration))
            * np.exp(1j * wd * self.times)
        )
        return np.abs(terms.sum(axis=-1))

    def kernel(self, dt: float) -> np.ndarray:
        """FIR taps on a grid of period dt; an impulse between samples is split linearly."""
        return _hat_taps(self.times, self.amplitudes, dt)


@dataclass(frozen=True)
class ExponentialFilter:
    """Truncated exponential of seed 001 eqs. 8-10: f(t) = s e^{s t} / (e^{s T} - 1) on [0, T],
    s = -zeta omega, T the damped period (a moving average when zeta = 0).

    Sampling: the kernel taps are the continuous impulse response integrated against the
    linear-interpolation hat of each sample, g_m = int f(tau) hat(tau/dt - m) dtau. The filter
    is thus applied exactly to the linear interpolant of the sampled motion and keeps its zeros
    at -zeta omega +- i omega_d whatever dt is; T is never rounded to a number of samples (the
    kernel spans ceil(T/dt) + 1 taps, the last one fractional).
    """

    omega: float
    zeta: float = 0.0
    name: str = "exp"

    @property
    def duration(self) -> float:
        return damped_period(self.omega, self.zeta)

    @property
    def sigma(self) -> float:
        return -self.zeta * self.omega

    def impulse_response(self, t):
        t = np.asarray(t, dtype=float)
        s, big_t = self.sigma, self.duration
        gain = 1.0 / big_t if s == 0.0 else s / math.expm1(s * big_t)
        return np.where((t >= 0.0) & (t <= big_t), gain * np.exp(s * t), 0.0)

    def residual(self, omega, zeta: float = 0.0):
        """|int f(tau) e^{(zeta w + i w_d) tau} dtau| e^{-zeta w T} in closed form."""
        w = np.asarray(omega, dtype=float)
        s, big_t = self.sigma, self.duration
        beta = s + zeta * w + 1j * w * math.sqrt(1.0 - zeta**2)
        gain = 1.0 / big_t if s == 0.0 else s / math.expm1(s * big_t)
        return np.abs(gain * np.expm1(beta * big_t) / beta) * np.exp(-zeta * w * big_t)

    def kernel(self, dt: float) -> np.ndarray:
        """The taps g_m on a grid of dt [s], summing to 1, in closed form: on each step
        [a, a + L] (L = dt, the last one shorter) with x = s L,
        int e^{s tau} dtau = e^{s a} L phi1(x) and int (tau - a) e^{s tau} dtau =
        e^{s a} L^2 phi2(x), phi1 = (e^x - 1) / x, phi2 = (e^x (x - 1) + 1) / x^2, the second
        going to tap m + 1 (over dt), the rest to tap m. Closed form, not quadrature: a decay
        much faster than dt (zeta near 1 at a high omega) would leave every quadrature node
        at zero and the taps 0 / 0."""
        big_t, s = self.duration, self.sigma
        n = math.ceil(big_t / dt - 1e-9)
        a = dt * np.arange(n)
        length = np.minimum(a + dt, big_t) - a
        x = s * length
        small = np.abs(x) < 1e-4
        xs = np.where(small, 1.0, x)
        phi1 = np.where(small, 1.0 + x / 2.0, np.expm1(xs) / xs)
        phi2 = np.where(small, 0.5 + x / 3.0, (np.exp(xs) * (xs - 1.0) + 1.0) / xs**2)
        scale = np.exp(s * a)  # the gain cancels in the normalisation
        moment = scale * length**2 * phi2 / dt
        taps = np.zeros(n + 1)
        taps[:n] += scale * length * phi1 - moment
        taps[1:] += moment
        return taps / taps.sum()


def _from_pattern(name: str, pattern, omega: float, zeta: float, **params) -> Shaper:
    _check(omega, zeta)
    pattern = np.asarray(pattern, dtype=float)
    k = k_factor(zeta)
    amps = pattern * k ** np.arange(pattern.size)
    times = 0.5 * damped_period(omega, zeta) * np.arange(pattern.size)
    return Shaper(name, amps / amps.sum(), times, {"omega": omega, "zeta": zeta, **params})


def zv_derivatives(omega: float, zeta: float = 0.0, derivatives: int = 0) -> Shaper:
    """ZV with ``derivatives`` derivative constraints: binomial(k+1, j) K^j (ZV, ZVD, ZVDD...)."""
    if derivatives < 0:
        raise InvalidInput(f"derivatives must be >= 0, got {derivatives}", field="derivatives")
    names = {0: "zv", 1: "zvd", 2: "zvdd"}
    k = derivatives + 1
    pattern = comb(k, np.arange(k + 1))
    return _from_pattern(names.get(derivatives, f"zvd{derivatives}"), pattern, omega, zeta)


def zv(omega: float, zeta: float = 0.0) -> Shaper:
    return zv_derivatives(omega, zeta, 0)


def zvd(omega: float, zeta: float = 0.0) -> Shaper:
    return zv_derivatives(omega, zeta, 1)


def zvdd(omega: float, zeta: float = 0.0) -> Shaper:
    return zv_derivatives(omega, zeta, 2)


def _ei_pattern(v: float):
    return [(1.0 + v) / 4.0, (1.0 - v) / 2.0, (1.0 + v) / 4.0]


def _ei2_pattern(v: float):
    """Two-hump EI of Singhose et al. (undamped closed form)."""
    x = (v**2 * (math.sqrt(1.0 - v**2) + 1.0)) ** (1.0 / 3.0)
    a1 = (3.0 * x**2 + 2.0 * x + 3.0 * v**2) / (16.0 * x)
    return [a1, 0.5 - a1, 0.5 - a1, a1]


def ei(omega: float, zeta: float = 0.0, vibration: float = defaults.EI_VIBRATION) -> Shaper:
    """One-hump extra-insensitive shaper: residual exactly ``vibration`` at the design omega.

    With damping, the pattern parameter v of [(1+v)/4, (1-v)/2, (1+v)/4] is solved (brentq) so
    that the damped shaper's residual at omega is exactly ``vibration``.
    """
    _check_vibration(vibration)

    def gap(v):
        return (
            float(_from_pattern("ei", _ei_pattern(v), omega, zeta).residual(omega, zeta))
            - vibration
        )

    lo, hi = 1e-6, 0.9
    if zeta > 0.0 and gap(lo) * gap(hi) > 0.0:
        reach = [gap(v) + vibration for v in (lo, hi)]
        raise InvalidInput(
            f"no one-hump EI shaper leaves a residual of exactly {vibration} at zeta {zeta} "
            f"(its pattern reaches {min(reach):.3f}-{max(reach):.3f} there): choose another "
            "vibration, or ZVD/EI2 for so damped a mode",
            field="vibration",
        )
    v = vibration if zeta == 0.0 else brentq(gap, lo, hi, xtol=1e-15, rtol=1e-15)
    return _from_pattern("ei", _ei_pattern(v), omega, zeta, vibration=vibration)


def ei2(omega: float, zeta: float = 0.0, vibration: float = defaults.EI_VIBRATION) -> Shaper:
    """Two-hump extra-insensitive shaper (four impulses, 1.5 periods).

    Zero vibration at the design omega (the pattern alternates to zero, damped or not), humps of
    height ``vibration`` either side (exact for zeta = 0).
    """
    _check_vibration(vibration)
    return _from_pattern("ei2", _ei2_pattern(vibration), omega, zeta, vibration=vibration)


def exponential(omega: float, zeta: float = 0.0) -> ExponentialFilter:
    _check(omega, zeta)
    return ExponentialFilter(omega, zeta)


def _zv2lin(omega: float, zeta: float = 0.0, **params) -> Shaper:
    """ZV2lin (seed 000 sec. 2.2), designed numerically in planner/zv2lin.py."""
    from planner.zv2lin import zv2lin

    return zv2lin(omega, zeta, **params)


# Designers by name, for the API and the pipeline.
DESIGNERS: dict[str, Callable[..., Filter]] = {
    "zv2lin": _zv2lin,
    "zv": zv,
    "zvd": zvd,
    "zvdd": zvdd,
    "ei": ei,
    "ei2": ei2,
    "exp": exponential,
}
# the shapers of a translation ("zv2lin" shapes a yaw only: its design needs the yaw's rate)
TRANSLATION_SHAPERS = tuple(k for k in DESIGNERS if k != "zv2lin")
YAW_SHAPERS = (*TRANSLATION_SHAPERS, "zv2lin")


def design(kind: str, omega: float, zeta: float = 0.0, **params) -> Filter:
    """The shaper or filter ``kind`` tuned to (omega [rad/s], zeta)."""
    try:
        designer = DESIGNERS[kind]
    except KeyError:
        raise InvalidInput(
            f"unknown shaper {kind!r}; available: {', '.join(sorted(DESIGNERS))}", field="type"
        ) from None
    return designer(omega, zeta, **params)


def sensitivity(filt: Filter, omega_nominal: float, zeta: float, ratios) -> np.ndarray:
    """Residual vibration of ``filt`` at omega_nominal * ratios (the sensitivity curve)."""
    return np.asarray(filt.residual(omega_nominal * np.asarray(ratios, dtype=float), zeta))


def shape(samples: np.ndarray, dt: float, filt: Filter) -> np.ndarray:
    """Convolve every axis of a uniformly sampled motion with ``filt``.

    samples: (n, n_axes) positions on a grid of period dt, at rest before the first and after the
    last sample. Returns (n + len(kernel) - 1, n_axes): the longer motion on the same grid, with
    the same first and last positions. Convolving positions equals convolving velocities and
    integrating, since both are linear and the kernel sums to 1.
    """
    x = np.asarray(samples, dtype=float)
    squeeze = x.ndim == 1
    x = x[:, None] if squeeze else x
    taps = filt.kernel(dt)
    rel = x - x[0]
    pad = np.vstack([rel, np.repeat(rel[-1:], taps.size - 1, axis=0)])
    out = np.stack(
        [np.convolve(pad[:, j], taps)[: pad.shape[0]] for j in range(x.shape[1])], axis=1
    )
    out += x[0]
    return out[:, 0] if squeeze else out
