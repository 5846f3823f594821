"""suppression.tilt over HTTP (issue 17): the returned container axes are those of the returned
joints, upright at rest, and the liquid hardly moves relative to the container."""

import numpy as np

from robots import registry
from tests.factories import TEST_DEADLINE, seed_reference_request


def test_a_tilted_plan_returns_the_axes_its_joints_give(client):
    """Method "none" (the cheapest to re-plan slower: the 90 % figure of method "shape" is
    tests/planner/test_tilt.py's)."""
    body = seed_reference_request(
        suppression={"method": "none", "tilt": True}, deadline=TEST_DEADLINE
    )
    r = client.post("/v1/plans", json=body)
    assert r.status_code == 200, r.text
    out = r.json()
    axes = np.array(out["container"]["axes"])
    q = np.array([p["positions"] for p in out["trajectory"]["points"]])
    fk_axes = registry.get("pa10").fk(q).container_rotation[:, :, 2]
    np.testing.assert_allclose(axes, fk_axes, atol=1e-9)
    np.testing.assert_allclose(axes[[0, -1]], [[0, 0, 1.0]] * 2, atol=1e-6)
    tilt_deg = np.degrees(np.arccos(np.clip(axes[:, 2], -1, 1)))
    m = out["metrics"]
    assert tilt_deg.max() > 1.0 and abs(tilt_deg.max() - m["max_tilt_deg"]) < 0.5
    assert m["max_relative_sway_deg"] < m["max_sway_deg"]  # the tilt helps
    assert any(n.startswith("tilt: the container follows its liquid") for n in out["notes"])


def test_an_upright_plan_reports_its_relative_sway_as_its_sway(client):
    r = client.post("/v1/plans", json=seed_reference_request(suppression={"method": "none"}))
    assert r.status_code == 200
    m = r.json()["metrics"]
    # the container stays within the 1 deg tilt tolerance of upright
    assert abs(m["max_relative_sway_deg"] - m["max_sway_deg"]) <= 1.0 + 1e-6
    axes = np.array(r.json()["container"]["axes"])
    assert np.degrees(np.arccos(axes[:, 2].min())) <= 1.0 + 1e-3
