"""The command line: ``slosh-planner plan`` prints the response JSON or an error body."""

import json
import subprocess
import sys

import pytest

from planner import defaults
from tests.factories import TEST_DEADLINE, seed_reference_request


def _cli(*args, stdin: str | None = None):
    return subprocess.run(
        [sys.executable, "-m", "api", *args],
        input=stdin,
        capture_output=True,
        text=True,
        timeout=300,
    )


def test_help_shows_the_defaults_the_server_uses():
    out = _cli("plan", "--help").stdout
    assert f"(default: {defaults.DEADLINE})" in out


def test_a_bad_request_prints_the_error_body_and_exits_2():
    r = _cli("plan", "-", stdin=json.dumps(seed_reference_request(segments=2)))
    assert r.returncode == 2
    err = json.loads(r.stdout)["error"]
    assert err["code"] == "invalid_request" and err["message"].startswith("segments")


@pytest.mark.slow
def test_a_plan_prints_the_response():
    req = seed_reference_request(
        obstacles=[],
        suppression={"method": "none"},
        deadline=TEST_DEADLINE,
        include={"knots": False},
    )
    r = _cli("plan", "-", stdin=json.dumps(req))
    assert r.returncode == 0, r.stdout + r.stderr
    body = json.loads(r.stdout)
    assert list(body)[:6] == ["method", "metrics", "slosh_model", "solver", "timings", "notes"]
    assert body["method"] == "none"
    assert body["knots"] is None and len(body["container"]["times"]) == 253  # 0 .. 2.52 s
    t = body["timings"]
    assert t["total"] >= t["ik"] + t["nlp"] + t["suppression"] + t["simulation"] - 1e-9
    # Ruckig's time optimum is 2.514 s (bench/optimality.py), rounded up to the 10 ms grid
    assert body["metrics"]["motion_time"] == pytest.approx(2.52)


@pytest.mark.slow
def test_a_one_shot_plan_round_a_post_is_refined():
    """The CLI has no later request to build the refining NLPs for in the background: it
    builds them before its plan, so the reference case with its segments left to the planner
    (method "none") ends within issue 19's 2.75 s at its first and only plan."""
    req = seed_reference_request(suppression={"method": "none"}, deadline=TEST_DEADLINE)
    req.pop("segments", None)
    r = _cli("plan", "-", stdin=json.dumps(req))
    assert r.returncode == 0, r.stdout + r.stderr
    body = json.loads(r.stdout)
    assert body["metrics"]["motion_time"] <= 2.75
    assert len(body["knots"]["times"]) == 9
    assert any("refined on 8 segments" in n for n in body["notes"])
