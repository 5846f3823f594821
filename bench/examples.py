"""The examples of examples/ posted to one in-process server, twice each: the first answer
builds what its shape needs (the server built the PA10 defaults at start), the second is cached.
Prints wall times and the ratio of each cached time to the PA10 reference case's.

    python bench/examples.py
"""

from __future__ import annotations

import json
import pathlib
import time

from fastapi.testclient import TestClient

EXAMPLES = pathlib.Path(__file__).resolve().parents[1] / "examples"
CASES = ("reference", "ur5_transfer", "panda_transfer")


def main() -> None:
    from api.app import app

    rows = []
    with TestClient(app, raise_server_exceptions=False) as c:
        while c.get("/healthz").status_code != 200:
            time.sleep(0.2)
        for name in CASES:
            req = {**json.loads((EXAMPLES / f"{name}.json").read_text()), "deadline": 60}
            times, body = [], None
            for _ in range(2):
                t0 = time.perf_counter()
                r = c.post("/v1/plans", json=req)
                times.append(time.perf_counter() - t0)
                body = r.json()
            m = body.get("metrics") or {}
            rows.append((name, r.status_code, *times, m))
    base = rows[0][3]
    print(
        "| example | status | first [s] | cached [s] | cached / reference | motion [s] | "
        "residual [deg] | unshaped residual [deg] |"
    )
    print("|---|---|---|---|---|---|---|---|")
    for name, status, first, cached, m in rows:
        print(
            f"| {name} | {status} | {first:.2f} | {cached:.2f} | {cached / base:.2f} | "
            f"{m.get('motion_time', float('nan')):.3f} | "
            f"{m.get('residual_sway_deg', float('nan')):.3f} | "
            f"{m.get('residual_sway_unshaped_deg', float('nan')):.2f} |"
        )


if __name__ == "__main__":
    main()
