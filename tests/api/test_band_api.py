"""The frequency band over HTTP (issue 23): omega_range, fill_height_range, and what comes back."""

import pytest

from tests.factories import seed_reference_request

CUP = {"radius": 0.075, "fill_height": 0.17}


def _error(r):
    assert r.status_code == 422, r.text
    return r.json()["error"]


def test_a_band_is_given_one_way_and_in_order(client):
    both = seed_reference_request(
        liquid={"container": {**CUP, "fill_height_range": [0.15, 0.19]}},
        suppression={"method": "none", "omega_range": [14.0, 17.0]},
    )
    err = _error(client.post("/v1/plans", json=both))
    assert err["code"] == "invalid_input" and "not both" in err["message"]
    backwards = seed_reference_request(suppression={"method": "none", "omega_range": [8.0, 6.0]})
    err = _error(client.post("/v1/plans", json=backwards))
    assert "suppression.omega_range" in err["message"] and "rad/s" in err["message"]
    too_full = seed_reference_request(
        liquid={"container": {**CUP, "fill_height_range": [0.15, 0.3]}}
    )
    err = _error(client.post("/v1/plans", json=too_full))
    assert "fill_height_range" in err["message"] and "0.25 m" in err["message"]


def test_the_response_reports_the_band_and_its_residuals(client):
    body = seed_reference_request(
        liquid={"container": {**CUP, "fill_height_range": [0.15, 0.19]}},
        suppression={"method": "none"},
    )
    r = client.post("/v1/plans", json=body)
    assert r.status_code == 200, r.text
    out = r.json()
    sm, m = out["slosh_model"], out["metrics"]
    assert sm["band_min"] < sm["omega"] < sm["band_max"]
    assert len(m["residual_sway_band_deg"]) == 2
    default = client.post("/v1/plans", json=seed_reference_request(suppression={"method": "none"}))
    sm0 = default.json()["slosh_model"]
    # the default band: the vertical sweep, 5 % wider on each side
    assert sm0["band_min"] == pytest.approx(0.95 * sm0["omega_min"], rel=1e-6)
    assert sm0["band_max"] == pytest.approx(1.05 * sm0["omega_max"], rel=1e-6)
