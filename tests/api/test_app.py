import json
import math
import pathlib

import pytest

from api import app as app_module
from api import schemas
from tests.factories import TEST_DEADLINE, seed_reference_request

EXAMPLES = pathlib.Path(__file__).parents[2] / "examples"


def test_the_warm_up_builds_for_the_robots_it_is_given(monkeypatch):
    """SLOSH_WARMUP_ROBOTS names the robots whose default shapes (and coarse stages, with 0 or 1
    obstacles) the warm-up builds, each on its own default segments; an unknown name stops the
    start, naming the robots known."""
    monkeypatch.setenv("SLOSH_WARMUP_ROBOTS", "pa10, ur5")
    names = app_module.Settings().warmup_robots
    assert names == ("pa10", "ur5")
    shapes = app_module._warm_shapes(names)
    ur5 = [s for name, s in shapes if name == "ur5"]
    assert [s.n_obstacles for s in ur5] == [0, 0, 1, 1]
    assert ur5[1] == app_module.nlp.coarse(ur5[0]) and ur5[3] == app_module.nlp.coarse(ur5[2])
    assert {s.n_segments for s in ur5} == {app_module.robots.get("ur5").default_segments}
    monkeypatch.delenv("SLOSH_WARMUP_ROBOTS")
    assert app_module.Settings().warmup_robots == ("pa10",)
    with pytest.raises(RuntimeError, match="unknown robot 'kuka'; known: pa10, panda, ur5"):
        app_module._warm_shapes(("kuka",))


def test_healthz_and_robots(client):
    assert client.get("/healthz").json() == {"status": "ok"}
    robots = {r["name"]: r for r in client.get("/v1/robots").json()}
    assert sorted(robots) == ["pa10", "panda", "ur5"]
    pa10 = robots["pa10"]
    assert pa10["joint_names"] == ["S1", "S2", "E1", "E2", "W1", "W2"]
    assert pa10["velocity_limits"][0] == 1.0 and pa10["jerk_limits"] == [15.0] * 6
    assert pa10["acceleration_limits"] == [None] * 6
    assert pa10["position_limits"][0][1] == pytest.approx(math.radians(177))
    # the container is the request's, not the robot's
    assert [c["name"] for c in pa10["link_capsules"]] == ["upper_arm", "forearm", "hand"]
    assert pa10["link_capsules"][2]["frames"] == ["dh5", "container"]
    panda = robots["panda"]
    assert len(panda["joint_names"]) == 7 and panda["tool_frame"] == "panda_hand_tcp"
    assert panda["jerk_limits"][1] == 3750.0 and panda["acceleration_limits"][1] == 7.5
    assert "Franka" in panda["limit_sources"]["jerk"]
    assert robots["ur5"]["mount"]["xyz"] == [0.0, 0.0, 0.12]


def test_slosh_modes(client):
    r = client.post(
        "/v1/slosh/modes", json={"container": {"radius": 0.075, "fill_height": 0.17}, "n_modes": 3}
    )
    assert r.status_code == 200
    modes = r.json()["modes"]
    xi = 1.8411837813406595
    assert modes[0]["omega"] == pytest.approx(
        math.sqrt(9.81 * xi / 0.075 * math.tanh(xi * 0.17 / 0.075))
    )
    assert modes[0]["frequency_hz"] == pytest.approx(modes[0]["omega"] / (2 * math.pi))
    assert [m["omega"] for m in modes] == sorted(m["omega"] for m in modes)


def test_shapers(client):
    r = client.post("/v1/shapers", json={"type": "zvd", "omega": 7.0})
    body = r.json()
    assert body["amplitudes"] == pytest.approx([0.25, 0.5, 0.25])
    assert body["times"] == pytest.approx([0, math.pi / 7, 2 * math.pi / 7])
    assert body["duration"] == pytest.approx(2 * math.pi / 7)
    ei = client.post("/v1/shapers", json={"type": "ei", "omega": 7.0, "vibration": 0.1}).json()
    assert ei["amplitudes"] == pytest.approx([0.275, 0.45, 0.275])
    exp = client.post("/v1/shapers", json={"type": "exp", "omega": 7.0, "zeta": 0.05}).json()
    assert sum(exp["amplitudes"]) == pytest.approx(1.0) and len(exp["amplitudes"]) == 101
    # schemathesis's find: a decay far faster than the kernel's step gave null amplitudes
    body = {"type": "exp", "omega": 10000.0, "zeta": 0.9999999999999999}
    fast = client.post("/v1/shapers", json=body).json()
    assert all(isinstance(a, float) for a in fast["amplitudes"])
    assert sum(fast["amplitudes"]) == pytest.approx(1.0)


@pytest.mark.parametrize(
    ("body", "field"),
    [
        ({"type": "zv3", "omega": 7.0}, "type"),
        ({"type": "zv", "omega": -1.0}, "omega"),
        ({"type": "zv", "omega": 7.0, "zeta": 1.0}, "zeta"),
    ],
)
def test_shaper_errors_name_the_field(client, body, field):
    r = client.post("/v1/shapers", json=body)
    assert r.status_code == 422
    err = r.json()["error"]
    assert err["code"] == "invalid_request" and err["message"].startswith(field)


def _plan(client, **overrides):
    return client.post("/v1/plans", json=seed_reference_request(**overrides))


@pytest.mark.parametrize(
    ("overrides", "field"),
    [
        ({"start": {"position": [0.3, -1.0], "yaw": 0.0}}, "start"),
        ({"segments": 2}, "segments"),
        ({"segments": 25}, "segments"),
        ({"sample_period": 0.5}, "sample_period"),
        ({"obstacles": [{"a": [0, 0, 0], "b": [0, 0, 1], "radius": 0.1}] * 33}, "obstacles"),
        ({"obstacles": [{"a": [0, 0, 0], "b": [0, 0, 1], "radius": -0.1}]}, "obstacles.0.radius"),
        ({"liquid": {"pendulum": {"length": 0.0}}}, "liquid"),
        ({"suppression": {"method": "teleport"}}, "suppression.method"),
        ({"suppression": {"method": "nlp", "residual_tolerance_deg": 0}}, "residual_tolerance"),
        ({"suppression": {"method": "nlp", "max_sway_deg": 45}}, "suppression.max_sway_deg"),
        ({"unknown_field": 1}, "unknown_field"),
    ],
)
def test_invalid_plan_requests_name_the_field(client, overrides, field):
    r = _plan(client, **overrides)
    assert r.status_code == 422, r.text
    err = r.json()["error"]
    assert err["code"] == "invalid_request"
    assert field in err["message"]


def test_non_finite_and_malformed_bodies(client):
    text = json.dumps(seed_reference_request()).replace("0.05", "NaN", 1)
    r = client.post("/v1/plans", content=text, headers={"content-type": "application/json"})
    assert r.status_code == 422 and "radius" in r.json()["error"]["message"]
    r = client.post("/v1/plans", content=b"{not json", headers={"content-type": "application/json"})
    assert r.status_code == 422 and r.json()["error"]["code"] == "invalid_request"
    r = client.post(
        "/v1/plans", content=b"x" * ((1 << 20) + 1), headers={"content-type": "application/json"}
    )
    assert r.status_code == 413 and r.json()["error"]["code"] == "body_too_large"


def test_domain_errors_are_422_with_stable_codes(client):
    r = _plan(client, goal={"position": [2.0, 0.5, 0.2], "yaw": 0.0})
    assert r.status_code == 422 and r.json()["error"]["code"] == "unreachable_goal"
    r = _plan(client, obstacles=[{"a": [0.3, -1.0, 0.0], "b": [0.3, -1.0, 0.5], "radius": 0.03}])
    assert r.status_code == 422 and r.json()["error"]["code"] == "start_in_collision"
    r = _plan(client, start={"joints": [0.0, -1.0, -1.0]})
    assert r.status_code == 422 and r.json()["error"]["code"] == "invalid_input"
    assert (
        "start.joints" in r.json()["error"]["message"] or "6 values" in r.json()["error"]["message"]
    )
    r = _plan(client, liquid={"container": {"radius": 0.05, "fill_height": 0.3, "height": 0.2}})
    assert r.status_code == 422 and "fill_height" in r.json()["error"]["message"]


@pytest.mark.slow
def test_plan_without_obstacles_is_verified(client):
    r = _plan(client, obstacles=[], suppression={"method": "shape", "shaper": "zvd"})
    assert r.status_code == 200, r.text
    body = r.json()
    pts = body["trajectory"]["points"]
    times = [p["time_from_start"] for p in pts]
    assert times[0] == 0.0
    assert max(abs(b - a - 0.01) for a, b in zip(times, times[1:], strict=False)) < 1e-9
    assert body["metrics"]["motion_time"] == pytest.approx(times[-1])
    assert body["metrics"]["max_velocity_ratio"] <= 1.0 and body["metrics"]["max_jerk_ratio"] <= 1.0
    assert (
        body["metrics"]["residual_sway_deg"] < 0.02 * body["metrics"]["residual_sway_unshaped_deg"]
    )
    for p in (pts[0], pts[-1]):  # at rest at both ends (finite differences: ~1e-7)
        assert p["velocities"] == pytest.approx([0.0] * 6, abs=1e-6)
    assert body["solver"]["success"] and body["metrics"]["min_clearance"] is None  # no obstacles


def test_zv2lin_shaper_endpoint(client):
    body = {"type": "zv2lin", "omega": 7.0, "angular_velocity": 0.58, "radius": 0.2}
    r = client.post("/v1/shapers", json=body)
    assert r.status_code == 200, r.text
    out = r.json()
    assert sum(out["amplitudes"]) == pytest.approx(1.0) and len(out["amplitudes"]) == 3
    assert out["duration"] <= 2 * math.pi / 7.0 + 1e-9
    r = client.post("/v1/shapers", json={"type": "zv2lin", "omega": 7.0})
    assert r.status_code == 422 and "angular_velocity" in r.json()["error"]["message"]


def test_openapi_docs_and_examples_validate(client):
    assert client.get("/docs").status_code == 200
    spec = client.get("/openapi.json").json()
    assert {"/healthz", "/v1/robots", "/v1/slosh/modes", "/v1/shapers", "/v1/plans"} <= set(
        spec["paths"]
    )
    for model in (schemas.PlanRequest, schemas.SloshModesRequest, schemas.ShaperRequest):
        for example in model.model_config["json_schema_extra"]["examples"]:
            model.model_validate(example)  # the examples shown in /docs are valid requests
    r = client.post(
        "/v1/slosh/modes",
        json=schemas.SloshModesRequest.model_config["json_schema_extra"]["examples"][0],
    )
    assert r.status_code == 200


def _verified_container_plan(client, suppression: dict, residual: float) -> dict:
    """A slosh-aware plan of the reference case with the seed container, over HTTP: 200, the
    simulated residual within ``residual`` (and below the unshaped one), every limit held, at
    rest at both ends."""
    r = _plan(
        client,
        liquid={"container": {"radius": 0.075, "fill_height": 0.17}},
        suppression=suppression,
        deadline=TEST_DEADLINE,
    )
    assert r.status_code == 200, r.text
    body = r.json()
    m = body["metrics"]
    assert m["residual_sway_deg"] <= residual < m["residual_sway_unshaped_deg"]
    assert m["max_velocity_ratio"] <= 1.0 + 1e-6 and m["max_jerk_ratio"] <= 1.0 + 1e-6
    for p in (body["trajectory"]["points"][0], body["trajectory"]["points"][-1]):
        assert p["velocities"] == pytest.approx([0.0] * 6, abs=1e-5)
    return body


@pytest.mark.slow
def test_dp_method_over_http(client):
    """Method "dp": verified, at rest, slower than the NLP motion it re-times."""
    body = _verified_container_plan(client, {"method": "dp"}, 0.1)
    assert body["metrics"]["motion_time"] > body["metrics"]["motion_time_unshaped"]
    assert any(n.startswith("dp: re-timed over") for n in body["notes"])


@pytest.mark.slow
def test_nlp_method_over_http(client):
    """Method "nlp" with a tighter residual than the default, on its 10 segments."""
    body = _verified_container_plan(client, {"method": "nlp", "residual_tolerance_deg": 0.08}, 0.08)
    assert body["notes"][0].startswith("nlp: pendulum inside the NLP")
    assert len(body["knots"]["times"]) == 11


@pytest.mark.parametrize("path", sorted(EXAMPLES.glob("*.json")), ids=lambda p: p.name)
def test_example_requests_are_valid(path):
    """The request files the README uses are accepted by the schema as they are."""
    req = schemas.PlanRequest.model_validate(json.loads(path.read_text()))
    assert req.robot in ("pa10", "ur5", "panda") and path.name.startswith(("reference", req.robot))


@pytest.mark.parametrize(
    ("path", "body", "field"),
    [
        # issue 21: each was a 500 or a 200 with null numbers
        (
            "/v1/slosh/modes",
            {"container": {"radius": 0.075, "fill_height": 0.17, "gravity": 5e-324}},
            "gravity",
        ),
        ("/v1/slosh/modes", {"container": {"radius": 4, "fill_height": 5e-324}}, "fill_height"),
        (
            "/v1/slosh/modes",
            {"container": {"radius": 0.075, "fill_height": 0.17, "gravity": 1e-300}},
            "gravity",
        ),
        ("/v1/shapers", {"type": "ei2", "omega": 7, "vibration": 1e-200}, "vibration"),
        (
            "/v1/shapers",
            {"type": "zv2lin", "omega": 7, "angular_velocity": 1e-300, "radius": 0.5},
            "angular_velocity",
        ),
        ("/v1/shapers", {"type": "ei", "omega": 5e-324}, "omega"),
        ("/v1/shapers", {"type": "zv", "omega": 7, "zeta": False}, "zeta"),
        ("/v1/plans", seed_reference_request(segments=True), "segments"),
        (
            "/v1/plans",
            seed_reference_request(
                liquid={"container": {"radius": 0.075, "fill_height": 0.17, "gravity": 1e-300}}
            ),
            "gravity",
        ),
    ],
)
def test_degenerate_numbers_are_422_naming_the_field(client, path, body, field):
    r = client.post(path, json=body)
    assert r.status_code == 422, r.text
    err = r.json()["error"]
    assert err["code"] == "invalid_request" and field in err["message"]


def test_a_needle_deep_container_has_finite_modes(client):
    """radius 1 mm, 0.4 m deep: sinh(1.84 h / R) overflowed (a 500); its limit is 0."""
    r = client.post(
        "/v1/slosh/modes", json={"container": {"radius": 0.001, "fill_height": 0.4}, "n_modes": 3}
    )
    assert r.status_code == 200, r.text
    for m in r.json()["modes"]:
        assert all(math.isfinite(v) and v > 0 for v in m.values())


def test_chunked_bodies_are_read_and_still_bounded(client):
    """Transfer-Encoding: chunked (no Content-Length): the body arrives whole, and the size
    limit still holds."""
    body = json.dumps({"type": "zvd", "omega": 7.0}).encode()

    def chunks(data, size=5):
        yield from (data[i : i + size] for i in range(0, len(data), size))

    headers = {"content-type": "application/json"}
    r = client.post("/v1/shapers", content=chunks(body), headers=headers)
    assert r.status_code == 200, r.text
    assert r.json()["amplitudes"] == pytest.approx([0.25, 0.5, 0.25])
    big = b'{"type": "zvd", "omega": 7.0, "pad": "' + b"x" * (1 << 20) + b'"}'
    r = client.post("/v1/shapers", content=chunks(big, 1 << 16), headers=headers)
    assert r.status_code == 413 and r.json()["error"]["code"] == "body_too_large"


def test_the_deadline_counts_from_the_request_arrival(client, monkeypatch):
    """The plan's work is told to end ANSWER_RESERVE before the request's deadline, counted
    from its arrival (queueing included), so that the answer comes within the deadline."""
    import time

    from api import app as app_module
    from planner import defaults
    from planner.errors import DeadlineExceeded

    seen = {}

    def fake_plan(spec, rt, cancel, deadline):
        seen["left"] = deadline - time.perf_counter()
        seen["asked"] = spec.deadline
        raise DeadlineExceeded("stopped by the test")

    monkeypatch.setattr(app_module.pipeline, "plan", fake_plan)
    r = client.post("/v1/plans", json=seed_reference_request(deadline=7.0))
    assert r.status_code == 504 and r.json()["error"]["code"] == "deadline_exceeded"
    assert seen["asked"] == 7.0
    assert 0 < seen["left"] <= 7.0 - defaults.ANSWER_RESERVE
