"""Issue 4 acceptance: the seed 000 reference case with post-shaping (suppression "shape")."""

import math

import pytest

from tests.factories import TEST_DEADLINE, seed_reference_request

PERIOD_PENDULUM = 2 * math.pi / math.sqrt(9.81 / 0.2)


@pytest.fixture(scope="module")
def reference_shaped(client):
    r = client.post(
        "/v1/plans",
        json=seed_reference_request(
            deadline=TEST_DEADLINE, suppression={"method": "shape", "shaper": "zvd"}
        ),
    )
    assert r.status_code == 200, r.text
    return r.json()


@pytest.mark.slow
def test_residual_sway_at_most_2_percent_of_unshaped(reference_shaped):
    m = reference_shaped["metrics"]
    assert m["residual_sway_deg"] <= 0.02 * m["residual_sway_unshaped_deg"]
    assert reference_shaped["slosh_model"]["omega"] == pytest.approx(7.0, abs=0.01)


@pytest.mark.slow
def test_every_limit_and_clearance_hold(reference_shaped):
    m = reference_shaped["metrics"]
    assert m["min_clearance"] >= 0.0
    assert m["max_velocity_ratio"] <= 1.0 + 1e-6 and m["max_jerk_ratio"] <= 1.0 + 1e-6
    assert m["max_tilt_deg"] <= 1.0


@pytest.mark.slow
def test_added_time_at_most_one_period(reference_shaped):
    """Issue 4's target: at most one pendulum period. Measured: 0.88 periods (3.680 against
    2.890 s). Shaped as solved, the Cartesian path cuts the corner round the post, where S1 would
    run at 1.37 x its 1 rad/s, so the NLP's path is re-timed before shaping by the NLP of
    planner.shapetime (the shaped motion of the fastest input that holds every limit; the
    fixed-point iteration it replaced here reached 1.11 periods, a uniform slow-down 1.65)."""
    m = reference_shaped["metrics"]
    added = m["motion_time"] - m["motion_time_unshaped"]
    assert 0.0 < added <= PERIOD_PENDULUM
    assert any("its shaped motion ends first" in n for n in reference_shaped["notes"])


@pytest.mark.slow
def test_seed_container_adds_about_one_slosh_period(client):
    """Seed 000 experiment container (150 mm diameter, 170 mm water): the seed measured +0.406 s.
    Measured here: +0.35 s, less than a period: the unshaped motion is re-timed to run faster
    than its own jerk limits where its shaping (which averages it) stays within them."""
    r = client.post(
        "/v1/plans",
        json=seed_reference_request(
            deadline=TEST_DEADLINE,
            obstacles=[],
            liquid={"container": {"radius": 0.075, "fill_height": 0.17}},
            suppression={"method": "shape", "shaper": "zvd"},
        ),
    )
    assert r.status_code == 200, r.text
    body = r.json()
    period = 2 * math.pi / body["slosh_model"]["omega"]
    assert period == pytest.approx(0.406, abs=0.01)
    added = body["metrics"]["motion_time"] - body["metrics"]["motion_time_unshaped"]
    assert 0.0 < added <= 1.15 * period
    assert body["metrics"]["max_jerk_ratio"] <= 1.0 + 1e-6
