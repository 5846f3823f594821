"""The rim rule over HTTP (issue 17): refused input, would_spill, and a plan whose returned
container path keeps the wave below the rim by an independent integration of seed 003 eq. 3."""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.interpolate import CubicSpline

from planner import defaults
from planner.slosh import Container, modes
from tests.factories import TEST_DEADLINE, seed_reference_request


def _plan(client, **overrides):
    return client.post("/v1/plans", json=seed_reference_request(**overrides))


def test_fill_above_the_height_is_refused(client):
    r = _plan(client, liquid={"container": {"radius": 0.075, "fill_height": 0.3}})
    assert r.status_code == 422
    err = r.json()["error"]
    assert err["code"] == "invalid_input"
    assert "fill_height 0.3 m exceeds the container height 0.25 m" in err["message"]


def test_no_freeboard_beyond_the_margin_would_spill(client):
    liquid = {"container": {"radius": 0.075, "fill_height": 0.17, "height": 0.172}}
    r = _plan(client, liquid=liquid)
    assert r.status_code == 422
    err = r.json()["error"]
    assert err["code"] == "would_spill"
    assert "2.0 mm" in err["message"] and "spill_margin (3.0 mm)" in err["message"]
    r = _plan(client, liquid=liquid, spill_margin=-0.001)
    assert r.status_code == 422 and "spill_margin" in r.json()["error"]["message"]


def _wave_by_direct_integration(body, container: Container, n_modes: int = 3) -> np.ndarray:
    """The wall height of seed 003 eqs. 3-4 along the returned container path, integrated here
    by solve_ivp (the planner uses scipy's lsim), the path then at rest for 5 s."""
    t = np.array(body["container"]["times"])
    p = np.array(body["container"]["positions"])
    acc = CubicSpline(t, p[:, :2], bc_type="clamped")
    end = t[-1]
    grid = np.arange(0.0, end + defaults.RESIDUAL_WINDOW, 0.005)
    total = np.zeros((grid.size, 2))
    for m in modes(container, n_modes):
        gain = 8 / (m.xi * (m.xi**2 - 1)) * math.tanh(m.xi * container.fill_height / 0.075)

        def rhs(tt, y, m=m):
            a = acc(tt, 2) if tt <= end else np.zeros(2)
            return [y[2], y[3], *(-a - 2 * m.zeta * m.omega * y[2:] - m.omega**2 * y[:2])]

        sol = solve_ivp(rhs, (0, grid[-1]), [0, 0, 0, 0], t_eval=grid, max_step=0.005, rtol=1e-8)
        total += gain * sol.y[:2].T
    return np.linalg.norm(total, axis=1)


@pytest.mark.slow
@pytest.mark.parametrize("method", ["none", "shape"])
def test_a_full_container_is_carried_without_spilling(client, method):
    """10 mm of freeboard: the time-optimal motion would raise a 34 mm wave ("none") or 21 mm
    ("shape"); the plan is slowed until the wave stays below 7 mm, and says so."""
    cup = Container(radius=0.075, fill_height=0.17, height=0.18)
    liquid = {"container": {"radius": 0.075, "fill_height": 0.17, "height": 0.18}}
    r = _plan(client, liquid=liquid, suppression={"method": method}, deadline=TEST_DEADLINE)
    assert r.status_code == 200, r.text
    body = r.json()
    m = body["metrics"]
    allowed = cup.freeboard - defaults.SPILL_MARGIN
    assert m["freeboard"] == pytest.approx(0.01)
    assert 0 < m["max_wave_height"] <= allowed and m["residual_wave_height"] <= allowed
    assert any(n.startswith("spill:") for n in body["notes"])
    wave = _wave_by_direct_integration(body, cup)
    assert wave.max() <= allowed + 2e-4  # 0.2 mm: the returned path is sampled at 10 ms
    assert wave.max() == pytest.approx(m["max_wave_height"], abs=1e-3)


@pytest.mark.slow
def test_a_pendulum_has_no_rim_and_the_response_says_so(client):
    r = _plan(client, suppression={"method": "none"})
    assert r.status_code == 200, r.text
    body = r.json()
    assert body["metrics"]["max_wave_height"] is None and body["metrics"]["freeboard"] is None
    assert any("no container rim" in n for n in body["notes"])
