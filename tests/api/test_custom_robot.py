"""A request's own robot from its URDF (issue 16): planned, cached by its description, and
refused with invalid_robot naming the element when it cannot be used."""

import pytest

from robots import registry
from tests.factories import scara_request, scara_urdf

SCARA = scara_urdf()


def test_a_scara_from_its_urdf_plans_and_its_nlp_is_kept(client):
    """Four joints (a slide among them), capsules fitted to its collision cylinders; the second
    request of the same description reuses the loaded robot and its NLP."""
    first = client.post("/v1/plans", json=scara_request())
    assert first.status_code == 200, first.text
    body = first.json()
    assert body["trajectory"]["joint_names"] == ["shoulder", "elbow", "slide", "wrist"]
    assert any("loaded from its URDF" in n for n in body["notes"])
    built = [n for n in body["notes"] if "built for this request" in n]
    assert built and float(built[0].split("(")[1].split(" s)")[0]) > 0  # its build time
    m = body["metrics"]
    assert m["max_velocity_ratio"] <= 1 + 1e-6 and m["max_tilt_deg"] < 1e-6
    assert m["residual_sway_deg"] < 0.05 * m["residual_sway_unshaped_deg"]
    second = client.post("/v1/plans", json=scara_request())
    assert second.status_code == 200
    again = second.json()
    assert again["solver"]["cache_hit"] and not any("loaded" in n for n in again["notes"])
    assert again["metrics"]["motion_time"] == pytest.approx(m["motion_time"])


@pytest.mark.parametrize(
    ("overrides", "element"),
    [
        ({"urdf": SCARA[: len(SCARA) // 2]}, "robot.urdf"),
        ({"tool_frame": "gripper"}, "robot.tool_frame"),
        ({"locked_joints": {"knee": 0.0}}, "robot.locked_joints"),
        ({"jerk_limits": [10.0, 10.0]}, "robot.jerk_limits"),
        ({"urdf": SCARA.replace('velocity="0.5"', 'velocity="0"')}, "robot.slide"),
    ],
)
def test_unusable_robots_are_422_invalid_robot(client, overrides, element):
    r = client.post("/v1/plans", json=scara_request(**overrides))
    assert r.status_code == 422, r.text
    err = r.json()["error"]
    assert err["code"] == "invalid_robot" and err["message"].startswith(element), err


def test_meshes_cannot_come_with_a_request_so_capsules_are_asked_for(client):
    ur5 = (registry.example_robot_data() / "robots/ur_description/urdf/ur5_robot.urdf").read_text()
    r = client.post(
        "/v1/plans",
        json=scara_request(urdf=ur5, tool_frame="tool0", reference=None, jerk_limits=[50.0] * 6),
    )
    assert r.status_code == 422
    err = r.json()["error"]
    assert err["code"] == "invalid_robot" and "give capsules" in err["message"]
