"""Golden snapshots of complete /v1/plans responses (floats rounded to 1e-3).

Regenerate only on purpose: ``pytest tests/api/test_golden.py --snapshot-update``.
"""

import json
import pathlib

import pytest
from syrupy.extensions.json import JSONSnapshotExtension

from tests.factories import TEST_DEADLINE, seed_reference_request

CONTAINER = {"container": {"radius": 0.075, "fill_height": 0.17}}
CASES = {
    "reference_obstacle_pendulum_zvd": {"suppression": {"method": "shape", "shaper": "zvd"}},
    "reference_obstacle_none": {"suppression": {"method": "none"}},
    "free_container_ei": {
        "obstacles": [],
        "liquid": CONTAINER,
        "suppression": {"method": "shape", "shaper": "ei"},
    },
    "free_joints_container_zvd": {
        "obstacles": [],
        "liquid": CONTAINER,
        "start": {"joints": [-1.212, -1.246, -0.868, -2.514, -0.641, -0.526]},
        "suppression": {"method": "shape", "shaper": "zvd", "rotation_shaper": "zvd"},
    },
}
EXAMPLES = pathlib.Path(__file__).parents[2] / "examples"
ROBOT_EXAMPLES = ("ur5_transfer", "panda_transfer")  # issue 16: the seed-like transfer per robot
UNSTABLE = {"solve_time_s", "cache_hit", "timings"}  # wall time; which test built the NLP first


def _stable(x):
    if isinstance(x, float):
        return round(x, 3) + 0.0  # no -0.0
    if isinstance(x, list):
        return [_stable(v) for v in x]
    if isinstance(x, dict):
        return {k: _stable(v) for k, v in x.items() if k not in UNSTABLE}
    return x


def _without_build_note(body: dict) -> dict:
    """Whether this request built its NLP depends on the tests before it."""
    return {**body, "notes": [n for n in body["notes"] if "built for this request" not in n]}


@pytest.fixture
def snapshot_json(snapshot):
    return snapshot.use_extension(JSONSnapshotExtension)


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(CASES))
def test_golden_plan(client, snapshot_json, name):
    r = client.post("/v1/plans", json=seed_reference_request(deadline=TEST_DEADLINE, **CASES[name]))
    assert r.status_code == 200, r.text
    assert _stable(_without_build_note(r.json())) == snapshot_json


@pytest.mark.slow
@pytest.mark.parametrize("name", ROBOT_EXAMPLES)
def test_golden_robot_example(client, snapshot_json, name):
    req = json.loads((EXAMPLES / f"{name}.json").read_text())
    r = client.post("/v1/plans", json={**req, "deadline": TEST_DEADLINE})
    assert r.status_code == 200, r.text
    assert _stable(_without_build_note(r.json())) == snapshot_json
