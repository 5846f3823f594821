"""The API as a contract (issue 21): one error body for every status, offline docs, metrics,
and schemathesis over the OpenAPI (positive and negative data, every operation)."""

import pytest

from tests.factories import seed_reference_request


@pytest.mark.parametrize(
    ("method", "path", "status", "code"),
    [("get", "/nope", 404, "not_found"), ("delete", "/v1/plans", 405, "method_not_allowed")],
)
def test_routing_errors_have_the_error_body(client, method, path, status, code):
    r = getattr(client, method)(path)
    assert r.status_code == status
    assert r.json()["error"]["code"] == code


def test_bodies_that_are_not_json_text(client):
    r = client.post(
        "/v1/plans",
        content=b"[" * 10000 + b"]" * 10000,
        headers={"content-type": "application/json"},
    )
    assert r.status_code in (400, 422) and "error" in r.json()
    r = client.post("/v1/plans", content=b"{not json", headers={"content-type": "application/json"})
    assert r.status_code == 422 and r.json()["error"]["message"].startswith("body: not valid JSON")
    r = client.post("/v1/plans", content=b"robot=pa10", headers={"content-type": "text/plain"})
    assert r.status_code == 422 and "content-type application/json" in r.json()["error"]["message"]


def test_messages_name_the_likely_branch_and_the_unit(client):
    r = client.post(
        "/v1/plans", json=seed_reference_request(start={"position": [0.3, -1.0, 0.2], "yaw": 90})
    )
    msg = r.json()["error"]["message"]
    assert msg.startswith("start.yaw [rad]:") and "did you send degrees?" in msg
    assert "joints" not in msg  # not the other branch of the union
    r = client.post("/v1/plans", json=seed_reference_request(robot={"urdf": "<robot/>"}))
    msg = r.json()["error"]["message"]
    assert "robot.base_frame: Field required" in msg and "valid string" not in msg


@pytest.mark.parametrize(
    ("change", "named"),
    [
        (
            {"obstacles": [{"a": [0.7, 0.5, 0], "b": [0.7, 0.5, 0.5], "radius": -0.1}]},
            "obstacles.0.radius [m]: Input should be greater than 0 (got -0.1)",
        ),
        ({"start": {"position": [0.3, "x", 0.2], "yaw": 0.0}}, "start.position.1 [m]:"),
        ({"start": {"joints": [0.0, 0.0, "a"]}}, "start.joints.2 [rad]:"),
        ({"deadline": -1}, "deadline [s]: Input should be greater than 0 (got -1)"),
        (
            {"suppression": {"method": "nlp", "residual_tolerance_deg": 50}},
            "suppression.residual_tolerance_deg [deg]:",
        ),
        (
            {"liquid": {"pendulum": {"length": 0.2, "damping_ratio": 2}}},
            "liquid.pendulum.damping_ratio [-]:",
        ),
    ],
)
def test_a_schema_error_names_the_field_its_unit_and_the_value(client, change, named):
    r = client.post("/v1/plans", json={**seed_reference_request(), **change})
    assert r.status_code == 422 and r.json()["error"]["code"] == "invalid_request"
    assert named in r.json()["error"]["message"]


def test_every_number_of_every_request_body_has_a_unit(client):
    """What the schema-error messages take their unit from: every float field of a request
    body declares one in its description ("[-]" when dimensionless); counts need none."""
    from api import validation

    doc = client.get("/openapi.json").json()
    comps = doc["components"]["schemas"]

    def kinds(node):
        out = set()
        for b in validation._branches([node], comps):
            out |= {b["type"]} if "type" in b else set()
            out |= kinds(b["items"]) if "items" in b else set()
        return out

    missing, found = [], []

    def walk(node, loc, body, seen):
        for b in validation._branches([node], comps):
            for name, prop in b.get("properties", {}).items():
                if (b.get("title"), name) in seen:
                    continue
                seen.add((b.get("title"), name))
                if "number" in kinds(prop):
                    found.append(loc + (name,))
                    if validation.unit_at(loc + (name,), body, comps) is None:
                        missing.append(".".join(map(str, loc + (name,))))
                walk(prop, loc + (name,), body, seen)
            if "items" in b:
                walk(b["items"], loc + (0,), body, seen)

    for ops in doc["paths"].values():
        for op in ops.values():
            body = op.get("requestBody", {}).get("content", {}).get("application/json", {})
            if "schema" in body:
                walk(body["schema"], (), body["schema"], set())
    assert len(found) > 30 and not missing, missing


def test_docs_are_served_without_the_internet(client):
    for page, asset in (("/docs", "swagger-ui-bundle.js"), ("/redoc", "redoc.standalone.js")):
        html = client.get(page).text
        assert f"/docs-assets/{asset}" in html and "cdn" not in html.lower()
        assert client.get(f"/docs-assets/{asset}").status_code == 200


def test_every_field_and_status_is_documented(client):
    spec = client.get("/openapi.json").json()
    undocumented = []
    for name, schema in spec["components"]["schemas"].items():
        if name in ("ValidationError", "HTTPValidationError"):
            continue
        for field, prop in schema.get("properties", {}).items():
            if "description" not in prop and "$ref" not in prop and "allOf" not in prop:
                undocumented.append(f"{name}.{field}")
    assert not undocumented
    plans = spec["paths"]["/v1/plans"]["post"]["responses"]
    assert {"200", "400", "413", "422", "503", "504"} <= set(plans)
    assert plans["422"]["content"]["application/json"]["schema"]["$ref"].endswith("ErrorBody")


def test_metrics_in_the_prometheus_text_format(client):
    client.post("/v1/plans", json=seed_reference_request(segments=2))  # a 422 before planning
    text = client.get("/metrics").text
    for name in (
        "slosh_plans_total",
        "slosh_plan_duration_seconds",
        "slosh_queue_depth",
        "slosh_nlp_cache_size",
        "slosh_nlp_cache_bytes",
        "slosh_timing_cache_bytes",
        "slosh_memory_evictions",
        "slosh_worker_memory_evictions",
        "slosh_worker_restarts",
    ):
        assert f"# TYPE {name}" in text
    assert client.get("/metrics").headers["content-type"].startswith("text/plain")


def _by_design(code: str, response) -> bool:
    if code == "ST101":
        return response.status_code in (503, 504)
    if code == "ST202" and response.status_code == 422:
        return response.json()["error"]["code"] != "invalid_request"
    return False


@pytest.mark.slow
def test_schemathesis_finds_no_server_error_or_contract_violation():
    """Schemathesis against a real server: every operation, positive and negative data,
    bounded. A plan gets a 1 s deadline so that the run stays within minutes. Allowed, as
    documented answers: 503 (busy) and 504 (deadline) of a loaded planner, and a 422 with a
    domain code (unreachable_goal, invalid_input, ...) for schema-valid input that no JSON
    schema can refuse (a fill_height above the height, an unreachable pose). Every other
    failure (a 500, an undocumented status, a body off its schema, a schema-valid request
    refused as invalid_request) fails the test."""
    import sys
    import threading

    import schemathesis
    from hypothesis import HealthCheck, given, settings
    from schemathesis.errors import FailureGroup

    from tests.api.test_server import ROOT, start_server, stop

    proc, url = start_server(sys.executable, ROOT, {"SLOSH_QUEUE": "2"})
    threading.Thread(target=proc.stdout.read, daemon=True).start()  # never block on its log
    try:
        schema = schemathesis.openapi.from_url(f"{url}/openapi.json")
        failures: list[str] = []

        @settings(max_examples=60, deadline=None, suppress_health_check=list(HealthCheck))
        def check(case):
            if case.path == "/v1/plans" and isinstance(case.body, dict):
                case.body["deadline"] = 1.0
            response = case.call(timeout=30)
            try:
                case.validate_response(response)
            except FailureGroup as group:
                real = [f for f in group.exceptions if not _by_design(f.code, response)]
                if real:
                    raise FailureGroup(real, group.message) from None

        for result in schema.get_all_operations():
            op = result.ok()
            try:
                given(op.as_strategy())(check)()
            except Exception as e:  # every operation's failure, then all of them at once
                failures.append(f"{op.method.upper()} {op.path}: {e}")
        assert not failures, "\n".join(failures)
    finally:
        stop(proc)
