"""Motion laws end to end (planner/motion/design.py): the targets of issue 20 on seed 003's large
container and seed 001's Fig. 5 vessel, and the errors."""

import math

import numpy as np
import pytest

from planner.errors import InvalidInput, VerificationFailed, WouldSpill
from planner.motion import design
from planner.slosh import Container

LARGE = Container(0.046, 5e-4 / (math.pi * 0.046**2), height=0.2)  # seed 003: 92 mm, 0.5 L
SEED001 = Container(0.0975, 3e-3 / (math.pi * 0.0975**2), height=0.25)  # 97.5 mm, 3 L
STROKE = np.array([[0.0], [1.0]])


def _law(method, law="poly5", container=LARGE, **kw):
    return design.design(
        design.MotionSpec(points=STROKE, container=container, law=law, method=method, **kw)
    )


@pytest.mark.parametrize("method", design.METHODS)
@pytest.mark.parametrize("duration", [1.0, 1.2345])
def test_a_prescribed_duration_is_met_to_a_millisecond(method, duration):
    r = _law(method, duration=duration, n_modes=1)
    assert duration - 1e-3 <= r.duration <= duration + 1e-9
    assert r.positions[-1, 0] == pytest.approx(1.0, abs=1e-12)
    assert r.positions[0, 0] == 0.0


@pytest.mark.parametrize("law", ["poly5", "modified_trapezoid"])
def test_the_filters_leave_under_1_percent_of_the_linear_residual_at_the_design_frequency(law):
    """Issue 20: after a shaper, the exponential filter or the FIR chain, the linear model's
    residual wave (first mode, the one they are tuned to) is below 1 % of the unfiltered law's.
    EI tolerates 5 % by design (V = 0.05 at its design frequency) of its own base law's, which
    the prescribed duration shortens by EI's delay, and is held to that."""
    plain = _law("none", law, duration=1.0, n_modes=1).prediction.residual_wave_model
    assert plain > 5e-3  # an unfiltered law that does slosh (18 mm, 55 mm)
    for method in ("zv", "zvd", "zvdd", "ei2", "exp", "fir", "iir", "iir3"):
        r = _law(method, law, duration=1.0, n_modes=1)
        assert r.prediction.residual_wave_model < 0.01 * plain, method
    ei = _law("ei", law, duration=1.0, n_modes=1)
    base = _law("none", law, duration=ei.legs[0].base_duration, n_modes=1, allow_spill=True)
    ratio = ei.prediction.residual_wave_model / base.prediction.residual_wave_model
    assert ratio == pytest.approx(0.05, abs=0.005)


def test_filtering_without_a_duration_adds_the_filters_delay():
    plain = _law("none")
    zvd = _law("zvd")
    period = 2 * math.pi / (plain.mode.omega * math.sqrt(1 - plain.mode.zeta**2))
    assert zvd.legs[0].base_duration == pytest.approx(plain.legs[0].base_duration)
    assert zvd.duration - plain.duration == pytest.approx(period, abs=2e-3)  # ZVD: one period


def test_tilting_cuts_the_sway_relative_to_the_container_by_90_percent():
    """Seed 001 Fig. 5: 1 m along y, double-S 1 m/s, 2 m/s^2, 10 m/s^3, R 97.5 mm, 3 L."""
    pts = np.array([[0.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
    for method in ("exp", "zvd"):
        spec = dict(points=pts, container=SEED001, law="double_s", method=method)
        upright = design.design(design.MotionSpec(**spec))
        tilted = design.design(design.MotionSpec(**spec, tilt=True))
        assert tilted.prediction.peak_sway < 0.1 * upright.prediction.peak_sway
        assert tilted.axes is not None and np.allclose(tilted.axes[[0, -1]], [0, 0, 1])
        # the residual stays small, and tilting does not move the container's path
        assert math.degrees(tilted.prediction.residual_sway) < 0.5
        np.testing.assert_array_equal(tilted.positions, upright.positions)


def test_a_multi_point_path_is_calm_at_every_stop():
    pts = np.array(
        [[0, 0, 0.3], [0.4, 0.2, 0.3], [0.6, 0.5, 0.35], [0.3, 0.8, 0.3], [0, 0.6, 0.25]]
        + [[0, 0, 0.3]]
    )
    stops = (None, 1.0, None, 1.5, 2.0, None)
    spec = dict(points=pts, stops=stops, container=SEED001, law="bspline")
    plain = design.design(design.MotionSpec(**spec, method="none"))
    shaped = design.design(design.MotionSpec(**spec, method="zvd"))
    assert [s.waypoint for s in shaped.prediction.stops] == [1, 3, 4]
    assert len(shaped.legs) == 4
    for s, dwell in zip(shaped.prediction.stops, (1.0, 1.5, 2.0), strict=True):
        assert s.departure - s.arrival == pytest.approx(dwell, abs=2e-3)
        i = int(round(s.arrival / shaped.times[1]))
        j = int(round(s.departure / shaped.times[1]))
        assert np.abs(shaped.positions[i : j + 1] - pts[s.waypoint]).max() < 1e-9
    worst_plain = max(s.wave for s in plain.prediction.stops)
    assert max(s.wave for s in shaped.prediction.stops) < 0.2 * worst_plain


def test_bad_requests_name_their_field():
    with pytest.raises(InvalidInput) as e:
        _law("zvdd", duration=0.3)
    assert e.value.field == "duration" and "0.300 s" in e.value.message
    with pytest.raises(InvalidInput) as e:
        _law("fir", duration=0.2)
    assert e.value.field == "duration"
    pts = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0]], dtype=float)
    with pytest.raises(InvalidInput) as e:
        design.design(
            design.MotionSpec(points=pts, stops=(None, 1.0, None), container=LARGE, duration=3.0)
        )
    assert e.value.field == "duration"
    with pytest.raises(InvalidInput) as e:
        design.design(design.MotionSpec(points=pts, container=LARGE, method="fir"))
    assert e.value.field in ("method", "law")
    with pytest.raises(InvalidInput) as e:
        _law("zv", residual_window=200.0)
    assert e.value.field == "stroke" and "samples" in e.value.message


def test_a_motion_that_would_spill_is_refused_unless_asked_for():
    with pytest.raises(WouldSpill) as e:
        _law("none", duration=0.5)
    assert "mm wave" in e.value.message and "allow_spill" in e.value.message
    r = _law("none", duration=0.5, allow_spill=True)
    assert not r.spill.ok and r.spill.worst > LARGE.freeboard


def test_the_end_checks_catch_a_stop_that_is_not_held():
    pts = np.array([[0.0, 0.0, 0.0], [0.5, 0.0, 0.0], [0.5, 0.5, 0.0]])
    spec = design.MotionSpec(points=pts, stops=(None, 1.0, None), container=LARGE, method="zv")
    r = design.design(spec)
    legs = design._legs(spec)
    design._verify(r.positions, spec, r.jerks, legs, r.legs)  # the real motion passes
    moved = r.positions.copy()
    moved[r.legs[1].start - 10] += 1e-3  # a millimetre off during the stop
    with pytest.raises(VerificationFailed) as e:
        design._verify(moved, spec, r.jerks, legs, r.legs)
    assert "1.0 s stop" in e.value.message
