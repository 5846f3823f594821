"""The README's screenshot of the viewer (docs/viewer.png): a real server, Debian's chromium
through Playwright, the reference example planned and shown half-way through its motion.

    python bench/viewer_screenshot.py
"""

from __future__ import annotations

import shutil
import sys
from pathlib import Path

from playwright.sync_api import sync_playwright

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
from tests.api.test_server import start_server, stop  # noqa: E402


def main() -> None:
    proc, url = start_server(sys.executable, ROOT, {"SLOSH_WORKERS": "1"})
    try:
        with sync_playwright() as p:
            browser = p.chromium.launch(
                executable_path=shutil.which("chromium"), args=["--no-sandbox"]
            )
            page = browser.new_page(viewport={"width": 1300, "height": 900})
            page.goto(f"{url}/viewer")
            page.wait_for_function("document.getElementById('examples').options.length > 0")
            page.select_option("#examples", "reference")
            page.click("#plan")
            page.wait_for_function(
                "document.getElementById('motion-time').textContent !== '-'", timeout=180_000
            )
            n = page.evaluate("window.viewerState.plan.trajectory.points.length")
            page.evaluate(
                f"document.getElementById('scrub').value = {n // 2};"
                "document.getElementById('scrub').dispatchEvent(new Event('input'))"
            )
            out = ROOT / "docs" / "viewer.png"
            page.screenshot(path=str(out), full_page=True)
            print(f"wrote {out}")
            browser.close()
    finally:
        stop(proc)


if __name__ == "__main__":
    main()
