"""The viewer page in a real headless Chromium (Debian's package, driven by Playwright) against a
real server: it loads without a console error, plans the reference example, shows the API's own
motion time and residual, animates, and draws something."""

import json
import os
import shutil
import sys

import httpx
import pytest

from tests.api.test_server import ROOT, start_server, stop
from tests.factories import scara_request

CHROMIUM = os.environ.get("SLOSH_CHROMIUM") or shutil.which("chromium")


def _browser(p):
    if CHROMIUM is None:
        if os.environ.get("CI"):
            pytest.fail("chromium is not installed (.ci/run installs Debian's chromium)")
        pytest.skip("no chromium on this machine (apt-get install chromium)")
    return p.chromium.launch(executable_path=CHROMIUM, args=["--no-sandbox"])


def _ink(page, canvas: str) -> int:
    """Pixels of a canvas that are not background."""
    return page.evaluate(
        """(id) => { const c = document.getElementById(id);
        const d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;
        let n = 0; for (let i = 3; i < d.length; i += 4) if (d[i] > 0) n++; return n; }""",
        canvas,
    )


@pytest.mark.slow
def test_the_viewer_plans_the_reference_example_and_animates_it():
    playwright = pytest.importorskip("playwright.sync_api")
    proc, url = start_server(sys.executable, ROOT, {"SLOSH_WORKERS": "1"})
    try:
        with playwright.sync_playwright() as p:
            browser = _browser(p)
            page = browser.new_page(viewport={"width": 1400, "height": 1000})
            problems = []
            page.on("console", lambda m: problems.append(m.text) if m.type == "error" else None)
            page.on("pageerror", lambda e: problems.append(str(e)))
            page.goto(f"{url}/viewer")
            page.wait_for_function("document.getElementById('examples').options.length > 0")
            page.select_option("#examples", "reference")
            body = page.evaluate("JSON.parse(document.getElementById('request').value)")
            page.click("#plan")
            page.wait_for_function(
                "document.getElementById('motion-time').textContent !== '-'", timeout=180_000
            )
            shown = page.inner_text("#motion-time"), page.inner_text("#residual")
            # the same request straight to the API
            api = httpx.post(f"{url}/v1/plans", json=body, timeout=180).json()["metrics"]
            assert shown == (f"{api['motion_time']:.3f}", f"{api['residual_sway_deg']:.3f}")
            for canvas in ("scene", "plot-sway", "plot-wave", "plot-velocity", "plot-jerk"):
                assert _ink(page, canvas) > 2000, canvas
            before = page.evaluate("document.getElementById('scene').toDataURL()")
            frame0 = page.evaluate("window.viewerState.frame")
            page.click("#play")
            page.wait_for_function(f"window.viewerState.frame > {frame0} + 20", timeout=20_000)
            after = page.evaluate("document.getElementById('scene').toDataURL()")
            assert before != after  # the drawn arm moved between two frames
            shot = page.screenshot()
            assert len(shot) > 20_000  # a PNG of a blank page is a few kB
            # another robot: the page draws whatever capsules the API returns (a request's own
            # four-joint SCARA: its NLPs build in a few seconds, a built-in arm's in 20-30 s)
            page.click("#play")  # pause
            page.fill("#request", json.dumps({**scara_request(), "deadline": 90}))
            page.click("#plan")
            page.wait_for_function(
                "document.getElementById('status').textContent.startsWith('planned') ||"
                " document.getElementById('status').className === 'error'",
                timeout=180_000,
            )
            assert page.get_attribute("#status", "class") != "error", page.inner_text("#status")
            assert page.evaluate("window.viewerState.plan.trajectory.joint_names.length") == 4
            got = page.evaluate("window.viewerState.plan.metrics.motion_time")
            assert page.inner_text("#motion-time") == f"{got:.3f}"
            assert _ink(page, "scene") > 2000
            assert problems == []
            browser.close()
    finally:
        stop(proc)
