"""The examples of examples/ posted to one in-process server, three times each: the example
itself (it builds what its shape needs; the server built the PA10 defaults at start), its goal
moved NEAR_M (a near repeat, warm-started from the first: planner.library) and its goal moved
OTHER_M (another scene of the same shape: solved from the guesses with the builds cached).
Before each request the server's background builds are waited for (the expanded re-timing
NLP and its warm variant that a plan starts for the requests after it: a repeat sent at once
would race them), and the longest wait is printed. Prints wall times and the ratio of each to
the PA10 reference case's of the same kind.

    python bench/examples.py
    SLOSH_WARMUP_ROBOTS=pa10,ur5,panda python bench/examples.py   # the server warmed for all
"""

from __future__ import annotations

import copy
import json
import os
import pathlib
import time

from fastapi.testclient import TestClient

EXAMPLES = pathlib.Path(__file__).resolve().parents[1] / "examples"
CASES = ("reference", "ur5_transfer", "panda_transfer")
NEAR_M = (0.003, 0.0, 0.0)  # [m] the near repeat's goal offset (within the library's radius)
OTHER_M = (0.0, -0.08, 0.0)  # [m] another scene's goal offset (outside it on every robot)
KINDS = ("first", "near repeat", "other scene")


def _moved(req: dict, offset) -> dict:
    out = copy.deepcopy(req)
    out["goal"]["position"] = [p + d for p, d in zip(out["goal"]["position"], offset, strict=True)]
    return out


def main() -> None:
    from api.app import app

    rows = []
    with TestClient(app, raise_server_exceptions=False) as c:
        t0 = time.perf_counter()
        while c.get("/healthz").status_code != 200:
            time.sleep(0.2)
        ready = time.perf_counter() - t0
        rt, waited = app.state.planner.runtime, 0.0
        for name in CASES:
            req = {**json.loads((EXAMPLES / f"{name}.json").read_text()), "deadline": 60}
            times, statuses, metrics = [], [], []
            for body in (req, _moved(req, NEAR_M), _moved(req, OTHER_M)):
                t0 = time.perf_counter()
                rt.wait_for_background()
                waited = max(waited, time.perf_counter() - t0)
                t0 = time.perf_counter()
                r = c.post("/v1/plans", json=body)
                times.append(time.perf_counter() - t0)
                statuses.append(str(r.status_code))
                metrics.append(r.json().get("metrics") or {})
            rows.append((name, statuses, times, metrics))
    base = rows[0][2]
    print(
        "| example | status | first [s] (/ reference) | near repeat [s] (/ reference) | "
        "other scene [s] (/ reference) | motion first / other [s] | residual first / other "
        "[deg] |"
    )
    print("|---|---|---|---|---|---|---|")
    for name, statuses, times, metrics in rows:
        motion = " / ".join(f"{m.get('motion_time', float('nan')):.3f}" for m in metrics[::2])
        sway = " / ".join(f"{m.get('residual_sway_deg', float('nan')):.3f}" for m in metrics[::2])
        print(
            f"| {name} | {' '.join(statuses)} | {times[0]:.2f} ({times[0] / base[0]:.2f}) | "
            f"{times[1]:.2f} ({times[1] / base[1]:.2f}) | {times[2]:.2f} "
            f"({times[2] / base[2]:.2f}) | {motion} | {sway} |"
        )
    warmed = os.environ.get("SLOSH_WARMUP_ROBOTS", "pa10")
    print(f"warm-up for {warmed}: /healthz 200 after {ready:.1f} s")
    print(f"longest wait for the background builds before a request: {waited:.1f} s")


if __name__ == "__main__":
    main()
