"""Every error code of the README's table over HTTP: status, code, and a message that names the
field or the thing at fault (issue 24). The codes tested elsewhere: body_too_large,
invalid_request, unreachable_goal, start_in_collision (test_app.py), busy (test_server.py),
not_found, method_not_allowed (test_contract.py), invalid_robot (test_custom_robot.py)."""

import pytest

from tests.factories import seed_reference_request

CUP = {"container": {"radius": 0.075, "fill_height": 0.17, "height": 0.25}}


@pytest.mark.parametrize(
    ("overrides", "code", "named"),
    [
        ({"start": {"position": [2.5, 0.0, 0.2], "yaw": 0.0}}, "unreachable_start", "start"),
        (
            {"obstacles": [{"a": [0.7, 0.5, 0.0], "b": [0.7, 0.5, 0.5], "radius": 0.03}]},
            "goal_in_collision",
            "obstacle",
        ),
        (
            {"liquid": {"container": {"radius": 0.075, "fill_height": 0.17, "height": 0.172}}},
            "would_spill",
            "freeboard",
        ),
        (
            {"goal": {"position": [0.3, -1.0, 0.2], "yaw": -1.5707963267948966}},
            "invalid_input",
            "goal",
        ),
    ],
)
def test_domain_errors_over_http(client, overrides, code, named):
    r = client.post("/v1/plans", json=seed_reference_request(**overrides))
    assert r.status_code == 422, r.text
    err = r.json()["error"]
    assert err["code"] == code and named in err["message"], err


def test_a_plan_past_its_deadline_is_504(client):
    """A deadline no solve can meet: 504 deadline_exceeded, never a partial trajectory."""
    r = client.post("/v1/plans", json=seed_reference_request(deadline=0.001))
    assert r.status_code == 504, r.text
    err = r.json()["error"]
    assert err["code"] == "deadline_exceeded" and "deadline" in err["message"]


def test_healthz_is_503_while_warming_up(client):
    from api.app import app

    ready = app.state.planner.ready
    ready.clear()
    try:
        r = client.get("/healthz")
        assert r.status_code == 503 and r.json()["error"]["code"] == "warming_up"
    finally:
        ready.set()
    assert client.get("/healthz").status_code == 200


def test_a_body_that_is_not_utf8_is_400_or_422(client):
    r = client.post("/v1/plans", content=b"\xff\xfe{", headers={"content-type": "application/json"})
    assert r.status_code in (400, 422) and r.json()["error"]["code"] in (
        "bad_request",
        "invalid_request",
    )


def test_a_motion_law_that_would_spill_names_the_rim(client):
    body = {"stroke": 1.0, "duration": 0.4, "method": "none", **CUP}
    r = client.post("/v1/motion-laws", json=body)
    assert r.status_code == 422 and r.json()["error"]["code"] == "would_spill"
    assert "freeboard" in r.json()["error"]["message"]
