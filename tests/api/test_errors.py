"""Every error code of the README's table over HTTP: status, code, and a message that names the
field or the thing at fault (issue 24). The codes tested elsewhere: body_too_large,
invalid_request, unreachable_goal, start_in_collision (test_app.py), busy (test_server.py),
not_found, method_not_allowed (test_contract.py), invalid_robot (test_custom_robot.py)."""

import pytest

from planner import errors
from tests.factories import TEST_DEADLINE, seed_reference_request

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


def _planner_errors(cls=None) -> list[type]:
    """Every error class of planner.errors that is raised: the leaves of the hierarchy (its
    inner classes, UnreachablePose and InCollision, only group them); a new one is tested
    without a new line. Subclasses defined elsewhere are the planner's own control flow
    (method_shape.LastResort, a VerificationFailed that carries a slower motion and never
    reaches a client) and are left out: whether one is seen here depended on what the test
    process had imported when this file was collected."""
    from planner import errors

    cls = cls or errors.PlannerError
    subs = [s for s in cls.__subclasses__() if s.__module__ == errors.__name__]
    return [x for sub in subs for x in _planner_errors(sub)] if subs else [cls]


@pytest.mark.parametrize("error", _planner_errors(), ids=lambda e: e.code)
def test_every_planner_error_reaches_the_client_with_its_status_and_code(
    client, monkeypatch, error
):
    """The service's side of each error (no cheap request makes the planner raise
    solver_failed, verification_failed or infeasible on every machine; their causes are tested
    in tests/planner): the status, the stable code, the message as raised, and the code in the
    README's table of errors."""
    import pathlib

    from planner import pipeline

    message = f"{error.code}: field segments, 3 (a count) is too few"

    def refuse(spec, rt=None, cancel=None, deadline=None):
        raise error(message)

    monkeypatch.setattr(pipeline, "plan", refuse)
    r = client.post("/v1/plans", json=seed_reference_request())
    assert r.status_code == (504 if error.code == "deadline_exceeded" else 422), r.text
    assert r.json() == {"error": {"code": error.code, "message": message}}
    readme = pathlib.Path(__file__).resolve().parents[2] / "README.md"
    assert f"`{error.code}`" in readme.read_text(encoding="utf-8")


@pytest.mark.slow
def test_too_few_segments_round_the_post_is_refused_naming_the_field(client):
    """A real request the planner cannot solve (3 cubic segments cannot take the upright
    container round the post from any guess): 422 solver_failed or infeasible, saying to use
    more segments."""
    req = seed_reference_request(segments=3, deadline=TEST_DEADLINE)  # its NLPs built first
    r = client.post("/v1/plans", json=req)
    assert r.status_code == 422, r.text
    err = r.json()["error"]
    assert err["code"] in ("solver_failed", "infeasible") and "segments" in err["message"], err


def test_a_504_stops_the_plan_behind_it(client, monkeypatch):
    """When the answer is given up (the deadline passed) the plan's flag is set, so its solves
    stop at their next iteration instead of keeping the cores busy (the plan here waits for it,
    at most 60 s)."""
    import threading

    from planner import pipeline

    seen = threading.Event()

    def plan_until_stopped(spec, rt=None, cancel=None, deadline=None):
        for _ in range(6000):
            if cancel.is_set():
                seen.set()
                break
            threading.Event().wait(0.01)
        raise errors.DeadlineExceeded("stopped")

    monkeypatch.setattr(pipeline, "plan", plan_until_stopped)
    r = client.post("/v1/plans", json=seed_reference_request(deadline=0.2))
    assert r.status_code == 504 and r.json()["error"]["code"] == "deadline_exceeded"
    assert seen.wait(60.0), "the plan behind the 504 was not asked to stop"
