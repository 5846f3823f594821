"""The band of sloshing frequencies a plan must be calm over (robustness to frequency error).

A cell never knows its sloshing frequency exactly: the fill level changes from cycle to cycle,
the liquid and the container differ from the model, and the vertical acceleration shifts the
frequency during the motion (seed 000 sec. 4). The band is the request's (``omega_range``, or
the frequencies of a ``fill_height_range``), else the band that the motion's own vertical
acceleration sweeps, widened by BAND_MARGIN on each side.

``shaper: "auto"`` picks the shortest shaper whose residual (the fraction of the unshaped
vibration it leaves, linear model) stays within ROBUST_RESIDUAL over the whole band, tuned to
the band's geometric centre (a shaper's sensitivity curve is symmetric in log frequency to
first order).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from planner import defaults, shaping, slosh
from planner.errors import InvalidInput
from planner.pendulum import Pendulum

AUTO_SHAPERS = ("zv", "zvd", "ei", "zvdd", "ei2")  # tried for "auto", shortest first


@dataclass(frozen=True)
class Band:
    """Sloshing frequencies [rad/s] from ``low`` to ``high``; ``source`` says where it came
    from ("request", "fill_height_range", or "motion": the vertical-acceleration sweep widened
    by BAND_MARGIN)."""

    low: float
    high: float
    source: str

    @property
    def centre(self) -> float:
        """Geometric centre [rad/s]."""
        return math.sqrt(self.low * self.high)

    def ratios(self, omega: float, n: int = 41) -> np.ndarray:
        """(n,) frequency ratios to ``omega`` spanning the band."""
        return np.linspace(self.low / omega, self.high / omega, n)


def of_motion(requested: tuple[float, float] | None, omega: float, z_acc, gravity: float) -> Band:
    """The request's band, else the one the vertical accelerations ``z_acc`` [m/s^2] sweep,
    widened by BAND_MARGIN."""
    if requested is not None:
        return Band(float(requested[0]), float(requested[1]), "request")
    lo, hi = slosh.frequency_band(omega, z_acc, gravity)
    margin = defaults.BAND_MARGIN
    return Band(lo * (1.0 - margin), hi * (1.0 + margin), "motion")


def check_range(band: tuple[float, float], field: str) -> tuple[float, float]:
    """A requested band [rad/s]: positive, finite, low < high."""
    lo, hi = (float(v) for v in band)
    if not (math.isfinite(lo) and math.isfinite(hi) and 0.0 < lo < hi):
        raise InvalidInput(
            f"{field} must be two frequencies 0 < low < high in rad/s, got [{lo}, {hi}]",
            field=field,
        )
    return lo, hi


def of_fill_range(container: slosh.Container, fills: tuple[float, float]) -> tuple[float, float]:
    """The first mode's frequencies [rad/s] at the two fill heights [m] (seed 001 eq. 1: omega
    rises with the fill, through tanh(xi h / R))."""
    lo, hi = (float(v) for v in fills)
    if not (math.isfinite(lo) and math.isfinite(hi) and 0.0 < lo < hi):
        raise InvalidInput(
            f"liquid.container.fill_height_range must be 0 < low < high in m, got [{lo}, {hi}]",
            field="liquid.container.fill_height_range",
        )
    if hi > container.height:
        raise InvalidInput(
            f"liquid.container.fill_height_range reaches {hi} m, above the container height "
            f"{container.height} m",
            field="liquid.container.fill_height_range",
        )
    w = [slosh.modes(replace(container, fill_height=h), 1)[0].omega for h in (lo, hi)]
    return check_range((min(w), max(w)), "liquid.container.fill_height_range")


def worst_residual(filt: shaping.Filter, omega: float, zeta: float, band: Band) -> float:
    """Largest residual fraction of ``filt`` over the band (linear model)."""
    return float(np.max(shaping.sensitivity(filt, omega, zeta, band.ratios(omega))))


def choose_shaper(band: Band, zeta: float) -> tuple[shaping.Filter, str]:
    """The shortest of AUTO_SHAPERS, tuned to the band's centre, whose worst residual over the
    band is at most ROBUST_RESIDUAL (ties: the lower worst residual); if none is, the one with
    the lowest. Returns (shaper, a note)."""
    scored = []
    for name in AUTO_SHAPERS:
        try:
            filt = shaping.design(name, band.centre, zeta)
        except InvalidInput:  # EI at a damping its pattern cannot reach: the others remain
            continue
        scored.append((filt, worst_residual(filt, band.centre, zeta, band)))
    fits = [s for s in scored if s[1] <= defaults.ROBUST_RESIDUAL]
    filt, worst = (
        min(fits, key=lambda s: (round(s[0].duration, 9), s[1]))
        if fits
        else min(scored, key=lambda s: s[1])
    )
    how = "the shortest within" if fits else "none is within; the most robust, over"
    note = (
        f"shaper auto: {filt.name} tuned to {band.centre:.2f} rad/s ({how} "
        f"{100 * defaults.ROBUST_RESIDUAL:.0f} % residual over {band.low:.2f}-{band.high:.2f} "
        f"rad/s, {band.source}: at worst {100 * worst:.1f} %)"
    )
    return filt, note


def detuned(pend: Pendulum, omega: float) -> Pendulum:
    """The same pendulum with natural frequency ``omega`` [rad/s] (L = g / omega^2)."""
    return Pendulum(pend.gravity / omega**2, pend.damping_ratio, pend.gravity)
