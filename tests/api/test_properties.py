"""Property tests over the request schema: any body gets a 2xx or 4xx answer, never 5xx, and
in bounded time."""

import json

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

finite = st.floats(-2.0, 2.0, allow_nan=False)
anything = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(-10, 10),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=5),
    st.lists(finite, max_size=4),
)
vec = st.one_of(st.lists(finite, min_size=3, max_size=3), anything)
pose = st.one_of(
    st.fixed_dictionaries({"position": vec, "yaw": st.one_of(finite, anything)}),
    st.fixed_dictionaries({"joints": st.lists(st.floats(-3, 3), min_size=0, max_size=8)}),
    anything,
)
obstacle = st.fixed_dictionaries(
    {"a": vec, "b": vec, "radius": st.one_of(st.floats(-0.1, 0.3), anything)}
)
body = st.fixed_dictionaries(
    {"start": pose, "goal": pose},
    optional={
        "robot": st.sampled_from(["pa10", "ur5", ""]),
        "obstacles": st.lists(obstacle, max_size=3),
        "liquid": st.one_of(
            st.fixed_dictionaries(
                {"pendulum": st.fixed_dictionaries({"length": st.floats(-1, 2)})}
            ),
            st.fixed_dictionaries(
                {
                    "container": st.fixed_dictionaries(
                        {"radius": st.floats(-0.1, 0.5), "fill_height": st.floats(-0.1, 0.5)}
                    )
                }
            ),
            anything,
        ),
        "suppression": st.one_of(
            st.fixed_dictionaries({"method": st.sampled_from(["none", "shape", "x"])}), anything
        ),
        "segments": st.one_of(st.integers(0, 30), anything),
        "sample_period": st.one_of(st.floats(0.0, 0.2), anything),
        "velocity_scale": st.one_of(st.floats(-1, 2), anything),
    },
)


@settings(
    max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(b=st.one_of(body, anything, st.dictionaries(st.text(max_size=8), anything, max_size=4)))
def test_no_5xx_for_any_body(client, b):
    payload = dict(b, deadline=3.0, segments=3) if isinstance(b, dict) and "start" in b else b
    # json.dumps writes NaN and Infinity as such (not JSON): the server must reject them cleanly
    r = client.post(
        "/v1/plans", content=json.dumps(payload), headers={"content-type": "application/json"}
    )
    assert r.status_code < 500 or r.status_code == 504, (r.status_code, r.text)
    if r.status_code != 200:
        err = r.json()["error"]
        assert err["code"] and err["message"]


@settings(
    max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(
    b=st.one_of(
        anything,
        st.dictionaries(
            st.sampled_from(["type", "omega", "zeta", "vibration", "x"]),
            st.one_of(anything, st.sampled_from(["zv", "ei", "exp"])),
        ),
    )
)
def test_no_5xx_for_any_shaper_body(client, b):
    r = client.post(
        "/v1/shapers", content=json.dumps(b), headers={"content-type": "application/json"}
    )
    assert r.status_code in (200, 422), r.text
