"""POST /v1/motion-laws over HTTP (TestClient) and the ``motion-law`` CLI subcommand."""

import json
import pathlib

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from tests.api.test_cli import _cli

EXAMPLES = pathlib.Path(__file__).parents[2] / "examples" / "motion-laws"
CUP = {"radius": 0.046, "fill_height": 0.0752, "height": 0.2}


def _example(name: str) -> dict:
    return json.loads((EXAMPLES / f"{name}.json").read_text())


def test_a_packaging_stroke_in_a_prescribed_time(client):
    r = client.post("/v1/motion-laws", json=_example("packaging"))
    assert r.status_code == 200, r.text
    body = r.json()
    assert body["duration"] == pytest.approx(1.0, abs=1e-3)
    s = body["samples"]
    t = np.array(s["times"])
    x = np.array(s["position"])
    assert x.shape == (t.size, 1) and np.allclose(np.diff(t), 1e-3)
    assert x[0, 0] == 0.0 and x[-1, 0] == pytest.approx(1.0, abs=1e-9)
    assert s["orientation"] is None and body["max_tilt_deg"] == 0.0
    # the reported peaks are those of the samples
    assert body["max_acceleration"] == pytest.approx(np.abs(s["acceleration"]).max(), rel=1e-4)
    assert body["slosh"]["within_rim"] is True and body["slosh"]["times"] is None
    assert body["legs"][0]["delay"] == pytest.approx(1.0 - body["legs"][0]["base_duration"])


def test_stations_with_stops_and_tilt(client):
    req = _example("stations")
    r = client.post("/v1/motion-laws", json=req)
    assert r.status_code == 200, r.text
    body = r.json()
    stops = body["slosh"]["stops"]
    assert [s["waypoint"] for s in stops] == [1, 3, 4]
    assert len(body["legs"]) == 4
    q = np.array(body["samples"]["orientation"])
    assert q.shape == (len(body["samples"]["times"]), 4)
    assert np.allclose(np.linalg.norm(q, axis=1), 1.0, atol=1e-8)
    axes = Rotation.from_quat(q).apply([0.0, 0.0, 1.0])
    tilt = np.degrees(np.arccos(np.clip(axes[:, 2], -1, 1))).max()
    assert tilt == pytest.approx(body["max_tilt_deg"], abs=1e-3) and tilt > 1.0
    assert len(body["slosh"]["sway_deg"]) == len(body["slosh"]["times"])


@pytest.mark.parametrize(
    ("change", "field"),
    [
        ({"stroke": -1.0}, "stroke"),
        ({"duration": 0.2, "method": "zvdd"}, "duration"),
        ({"waypoints": [{"position": [0, 0, 0]}, {"position": [1, 0, 0]}]}, "stroke"),
        ({"stroke": None, "waypoints": [{"position": [0, 0, 0]}]}, "waypoints"),
        ({"method": "zvx"}, "method"),
        ({"limits": {"velocity": 0}}, "limits.velocity"),
        # schemathesis's find (a 500): a duration below one sample gave a one-sample law
        ({"duration": 1.4e-297, "method": "iir", "tau": 5494.0}, "duration"),
        # and a stroke of 5e-324 m underflowed the FIR chain's jerk to a division by zero
        ({"stroke": 5e-324, "method": "fir"}, "stroke"),
        (
            {
                "stroke": None,
                "method": "fir",
                "waypoints": [{"position": [0, 0, 0]}, {"position": [1e-9, 0, 0]}],
            },
            "waypoints",
        ),
        (
            {
                "stroke": None,
                "law": "bspline",
                "waypoints": [
                    {"position": [0, 0, 0]},
                    {"position": [0, 0, 0]},
                    {"position": [1, 0, 0]},
                ],
            },
            "waypoints",
        ),
    ],
)
def test_bad_input_gets_422_naming_the_field(client, change, field):
    req = {"stroke": 1.0, "container": CUP, **change}
    req = {k: v for k, v in req.items() if v is not None}
    r = client.post("/v1/motion-laws", json=req)
    assert r.status_code == 422
    err = r.json()["error"]
    assert field in err["message"] or field.split(".")[0] in err["message"], err


def test_a_spill_is_refused_unless_allowed(client):
    req = {"stroke": 1.0, "duration": 0.5, "method": "none", "container": CUP}
    r = client.post("/v1/motion-laws", json=req)
    assert r.status_code == 422 and r.json()["error"]["code"] == "would_spill"
    req["allow_spill"] = True
    r = client.post("/v1/motion-laws", json=req)
    assert r.status_code == 200 and r.json()["slosh"]["within_rim"] is False


def test_the_cli_prints_the_same_motion():
    r = _cli("motion-law", str(EXAMPLES / "packaging.json"))
    assert r.returncode == 0, r.stdout + r.stderr
    body = json.loads(r.stdout)
    assert body["duration"] == pytest.approx(1.0, abs=1e-3) and body["method"] == "zv"
    bad = _cli("motion-law", "-", stdin=json.dumps({"stroke": 1.0}))
    assert bad.returncode == 2 and "container" in json.loads(bad.stdout)["error"]["message"]
