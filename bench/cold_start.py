"""The first request of every method on a fresh server, at the default deadline (issue 18: no
cold-start failures).

For each method, a new uvicorn server (SLOSH_LIBRARY=0: no plan kept to warm-start from) is
started and timed until /healthz is 200; then the reference request (examples/reference.json,
the seed 000 container) with that method and no deadline of its own is posted, then the same
with the 0.2 m pendulum. Printed per method: the time to ready, and per request the status, the
client's wall time, the motion time or the error code. Run once with SLOSH_WARMUP=0 (nothing
built at start: the baseline) and once with the default warm-up.

    python bench/cold_start.py [METHOD ...]   (default: none shape nlp dp auto)
"""

from __future__ import annotations

import json
import os
import sys
import time

import httpx

sys.path.insert(0, os.path.dirname(__file__))
from latency import EXAMPLES, _server  # noqa: E402 (a uvicorn server on a free port, once ready)

METHODS = ("none", "shape", "nlp", "dp", "auto")


def _requests(method: str) -> dict:
    ref = json.loads((EXAMPLES / "reference.json").read_text())
    ref.pop("deadline", None)
    ref["suppression"] = {"method": method}
    return {"container": ref, "pendulum": {**ref, "liquid": {"pendulum": {"length": 0.2}}}}


def _first_requests(method: str, warmup: str) -> list[str]:
    os.environ["SLOSH_WARMUP"] = warmup
    t0 = time.perf_counter()
    proc, url = _server(0)
    ready = time.perf_counter() - t0
    cells = [f"{ready:.1f}"]
    try:
        with httpx.Client(base_url=url, timeout=180.0) as c:
            for req in _requests(method).values():
                t1 = time.perf_counter()
                r = c.post("/v1/plans", json=req)
                wall, body = time.perf_counter() - t1, r.json()
                what = (
                    f"{body['metrics']['motion_time']:.3f} s"
                    if r.status_code == 200
                    else body["error"]["code"]
                )
                cells += [str(r.status_code), f"{wall:.2f}", what]
    finally:
        proc.terminate()
        proc.wait(timeout=30)
    return cells


def main() -> None:
    methods = sys.argv[1:] or METHODS
    print(
        "| warm-up | method | ready [s] | container: status | wall [s] | motion / error "
        "| pendulum: status | wall [s] | motion / error |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    for warmup in ("0", "1"):
        for method in methods:
            cells = _first_requests(method, warmup)
            print(f"| {'off' if warmup == '0' else 'on'} | {method} | " + " | ".join(cells) + " |")
            sys.stdout.flush()


if __name__ == "__main__":
    main()
