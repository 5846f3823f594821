"""Golden snapshots of complete /v1/plans responses (floats rounded to 1e-3).

Regenerate only on purpose: ``pytest tests/api/test_golden.py --snapshot-update``.

A response matches its snapshot when it has the same fields, texts and lengths, every number
within GOLDEN_ABS of the stored one and IPOPT's iteration counts within GOLDEN_ITERATIONS: a
new numpy, scipy or CasADi wheel moves the last digits of the guesses and the IPOPT iterates
(measured on 2026-12-19, the same tree on a fresh install: 95 -> 97 iterations and one
coordinate rounded to -0.350 instead of -0.349), and another CPU moves the iterates further
(2026-12-24, an AMD EPYC with AVX-512: free_container_ei took 95 iterations against the
snapshot's 119, every number of the response within GOLDEN_ABS), which says nothing about the
planner.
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


GOLDEN_ABS = 2e-3  # numbers: one step of the 1e-3 rounding either way
GOLDEN_ITERATIONS = 0.25  # IPOPT iteration counts: within 25 % (20 % seen across CPUs)


def _mismatch(got, want, path: str = "") -> str | None:
    """Where ``got`` differs from ``want`` beyond the tolerances, or None."""
    if isinstance(want, dict) and isinstance(got, dict):
        if set(got) != set(want):
            return f"{path}: fields {sorted(set(got) ^ set(want))}"
        return next((m for k in want if (m := _mismatch(got[k], want[k], f"{path}.{k}"))), None)
    if isinstance(want, list) and isinstance(got, list):
        if len(got) != len(want):
            return f"{path}: {len(got)} items, the snapshot {len(want)}"
        pairs = enumerate(zip(got, want, strict=True))
        return next((m for i, (g, w) in pairs if (m := _mismatch(g, w, f"{path}[{i}]"))), None)
    numbers = (int, float)
    if isinstance(want, numbers) and isinstance(got, numbers) and not isinstance(want, bool):
        tol = GOLDEN_ITERATIONS * abs(want) if path.endswith("iterations") else GOLDEN_ABS
        return None if abs(got - want) <= tol else f"{path}: {got}, the snapshot {want}"
    return None if got == want else f"{path}: {got!r}, the snapshot {want!r}"


class TolerantJSON(JSONSnapshotExtension):
    """The JSON snapshots, matched within the tolerances of ``_mismatch``."""

    def matches(self, *, serialized_data, snapshot_data) -> bool:
        try:
            return _mismatch(json.loads(serialized_data), json.loads(snapshot_data)) is None
        except (TypeError, ValueError):  # no snapshot yet
            return serialized_data == snapshot_data


@pytest.fixture
def snapshot_json(snapshot):
    return snapshot.use_extension(TolerantJSON)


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


@pytest.mark.slow
@pytest.mark.parametrize("name", ROBOT_EXAMPLES)
def test_a_robot_example_s_near_repeat_warm_starts_in_a_few_iterations(client, name):
    """Its goal moved 3 mm, the example is solved from the example's own NLP solution (the plan
    above, or planned here): the Panda's took 15-25 IPOPT iterations with the approximate Hessian
    and takes 4-9 with the exact one (nlp.WARM_EXACT_MIN_JOINTS), the UR5's 5-8 either way."""
    req = {**json.loads((EXAMPLES / f"{name}.json").read_text()), "deadline": TEST_DEADLINE}
    first = client.post("/v1/plans", json=req)
    assert first.status_code == 200, first.text
    goal = {
        **req["goal"],
        "position": [req["goal"]["position"][0] + 0.003, *req["goal"]["position"][1:]],
    }
    r = client.post("/v1/plans", json={**req, "goal": goal})
    assert r.status_code == 200, r.text
    warm = [n for n in r.json()["notes"] if n.startswith("warm-started from a plan")]
    assert warm, r.json()["notes"]
    iterations = int(warm[0].split("(")[-1].split(" IPOPT")[0])
    assert iterations <= 12, warm[0]
    motion = r.json()["metrics"]["motion_time"]
    assert motion == pytest.approx(first.json()["metrics"]["motion_time"], rel=0.02)


def test_the_golden_comparison_sees_a_real_difference():
    """The tolerant comparison is not a blind one."""
    want = {"a": [1.0, 2.0], "solver": {"iterations": 100}, "notes": ["x"]}
    assert (
        _mismatch({"a": [1.001, 2.0], "solver": {"iterations": 97}, "notes": ["x"]}, want) is None
    )
    assert "a[1]" in _mismatch(
        {"a": [1.0, 2.01], "solver": {"iterations": 100}, "notes": ["x"]}, want
    )
    assert "iterations" in _mismatch(
        {"a": [1.0, 2.0], "solver": {"iterations": 70}, "notes": ["x"]}, want
    )
    assert "notes" in _mismatch(
        {"a": [1.0, 2.0], "solver": {"iterations": 100}, "notes": ["y"]}, want
    )
    assert "2 items" in _mismatch(
        {"a": [1.0, 2.0], "solver": {"iterations": 100}, "notes": ["x", "y"]}, want
    )
    assert "fields" in _mismatch({"a": [1.0, 2.0], "notes": ["x"]}, want)
