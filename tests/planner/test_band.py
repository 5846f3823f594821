"""planner.band and the methods made calm over a frequency band (issue 23)."""

import math
from dataclasses import replace

import numpy as np
import pytest

from planner import band, pipeline, shaping
from planner.errors import InvalidInput
from planner.pendulum import simulate
from planner.slosh import Container, modes
from planner.spec import Suppression
from tests.factories import SEED_PENDULUM, seed_reference_spec

SEED_CUP = Container(radius=0.075, fill_height=0.17, height=0.25)


@pytest.mark.parametrize(("half_width", "expected"), [(0.02, "zv"), (0.10, "zvd"), (0.3, None)])
def test_auto_picks_the_shortest_shaper_that_holds_the_band(half_width, expected):
    """Checked against the sensitivity curves directly: the chosen shaper leaves at most 5 %
    over the band, and every shorter one leaves more somewhere in it."""
    w = 15.5
    b = band.Band(w * (1 - half_width), w * (1 + half_width), "request")
    filt, note = band.choose_shaper(b, 0.003)
    ratios = np.linspace(b.low, b.high, 201) / b.centre
    worst = shaping.sensitivity(filt, b.centre, 0.003, ratios).max()
    assert worst <= 0.05 and note.startswith(f"shaper auto: {filt.name}")
    for name in band.AUTO_SHAPERS:
        other = shaping.design(name, b.centre, 0.003)
        if other.duration < filt.duration - 1e-9:
            assert shaping.sensitivity(other, b.centre, 0.003, ratios).max() > 0.05
    if expected:
        assert filt.name == expected
    else:  # +-30 %: beyond zv and zvd
        assert filt.name not in ("zv", "zvd")


def test_a_fill_range_is_the_first_modes_frequencies_at_its_ends():
    lo, hi = band.of_fill_range(SEED_CUP, (0.05, 0.2))
    at = [modes(replace(SEED_CUP, fill_height=h), 1)[0].omega for h in (0.05, 0.2)]
    assert (lo, hi) == pytest.approx((min(at), max(at)), rel=1e-12)
    with pytest.raises(InvalidInput, match="above the container height"):
        band.of_fill_range(SEED_CUP, (0.1, 0.3))
    with pytest.raises(InvalidInput, match="low < high"):
        band.of_fill_range(SEED_CUP, (0.2, 0.1))
    with pytest.raises(InvalidInput, match="0 < low < high"):
        band.check_range((7.0, 7.0), "suppression.omega_range")


def test_the_default_band_is_the_vertical_sweep_widened():
    z_acc = np.array([-1.0, 0.0, 2.0])
    b = band.of_motion(None, 7.0, z_acc, 9.81)
    assert b.low == pytest.approx(7.0 * math.sqrt(1 - 1 / 9.81) * 0.95)
    assert b.high == pytest.approx(7.0 * math.sqrt(1 + 2 / 9.81) * 1.05)
    assert band.of_motion((6.0, 8.0), 7.0, z_acc, 9.81) == band.Band(6.0, 8.0, "request")


def _residuals(result, pend, ratios):
    t, p = result.times, result.container_positions
    return np.array(
        [simulate(t, p, band.detuned(pend, k * pend.omega)).residual_deg for k in ratios]
    )


@pytest.mark.slow
@pytest.mark.parametrize("method", ["nlp", "dp"])
def test_a_band_flattens_the_residual_curve(method, reference_plan):
    """The 0.2 m pendulum, +-10 %: with the band the simulated residual at both ends is within
    5 % of the unsuppressed residual and lower than without it, so the curve is flat about the
    nominal (its slope, by the ends, near zero next to the unbanded one)."""
    pend = SEED_PENDULUM
    band_ = (0.9 * pend.omega, 1.1 * pend.omega)
    plain = reference_plan(method)
    robust = pipeline.plan(seed_reference_spec(suppression=Suppression(method, omega_range=band_)))
    ratios = (0.9, 1.0, 1.1)
    before, after = _residuals(plain, pend, ratios), _residuals(robust, pend, ratios)
    unsuppressed = plain.metrics.residual_sway_unshaped_deg
    assert max(after) <= 0.05 * unsuppressed
    assert after[0] < before[0] and after[2] < before[2]
    assert after[0] + after[2] < 0.5 * (before[0] + before[2])
    assert robust.metrics.residual_sway_band_deg == pytest.approx(tuple(after[[0, 2]]), abs=0.02)


def test_auto_passes_over_an_ei_its_damping_cannot_reach():
    """EI's pattern cannot leave 5 % at zeta 0.6 (shaping.ei refuses it, 422): "auto" takes
    another shaper instead of failing."""
    with pytest.raises(InvalidInput) as e:
        shaping.ei(5.0, 0.6)
    assert e.value.field == "vibration"
    filt, note = band.choose_shaper(band.Band(4.5, 5.5, "test"), 0.6)
    assert filt.name != "ei" and "shaper auto" in note
