"""Twelve reference plans posted at once to a real server with its default settings (one plan
at a time, a queue of 4, two guess workers, the default 10 s deadline), in ROUNDS rounds.

Each request is the reference case (method shape, ZVD, the seed 000 container) with its goal
moved by up to 5 mm (seeded), so a plan can warm-start from one the server solved before but
no two are alike. Per round and in all it prints the answers by status, whether every 503
carried Retry-After, and for each answer its wall time against its deadline: the service
must answer 200, 503 or 504 only (no other 5xx), and every accepted request (200 or 504)
within its deadline (a 504 is the service giving up at it; ANSWER_POLL and the client's
round trip come on top, so the column "over the deadline" shows by how much).

    python bench/concurrent_plans.py [ROUNDS]
"""

from __future__ import annotations

import json
import sys
import threading
import time
from pathlib import Path

import httpx
import numpy as np
from latency import _server  # a uvicorn server on a free loopback port, once ready

from planner import defaults

ROOT = Path(__file__).resolve().parents[1]
CONCURRENT = 12
DEADLINE = defaults.DEADLINE  # [s] the server's default (SLOSH_DEADLINE unset)


def _request(rng) -> dict:
    req = json.loads((ROOT / "examples" / "reference.json").read_text())
    goal = {**req["goal"], "position": list(req["goal"]["position"])}
    for axis in (0, 1):
        goal["position"][axis] += float(rng.uniform(-0.005, 0.005))
    req = {**req, "goal": goal, "include": {"container_path": False, "knots": False}}
    req.pop("deadline", None)  # the server's default
    return req


def _round(url: str, rng) -> list[dict]:
    out: list[dict] = [{} for _ in range(CONCURRENT)]
    bodies = [_request(rng) for _ in range(CONCURRENT)]
    barrier = threading.Barrier(CONCURRENT)

    def post(i: int) -> None:
        with httpx.Client(base_url=url, timeout=120.0) as c:
            barrier.wait()
            t0 = time.perf_counter()
            r = c.post("/v1/plans", json=bodies[i])
            out[i] = {
                "status": r.status_code,
                "wall": time.perf_counter() - t0,
                "retry_after": r.headers.get("retry-after"),
            }

    threads = [threading.Thread(target=post, args=(i,)) for i in range(CONCURRENT)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    return out


def main() -> None:
    rounds = int(sys.argv[1]) if len(sys.argv) > 1 else 5
    rng = np.random.default_rng(12)
    proc, url = _server(defaults.LIBRARY_SIZE)  # the server's defaults
    try:
        httpx.post(url + "/v1/plans", json=_request(rng), timeout=120.0)  # one solved plan
        results = []
        for _ in range(rounds):
            results.append(_round(url, rng))
            time.sleep(DEADLINE + 2)  # the queue drains: rounds do not overlap
    finally:
        proc.terminate()
        proc.wait(30)
    print(
        "| round | 200 | 503 | 504 | other | 503 with Retry-After | 200 wall max [s] "
        "| 504 wall max [s] | most over the deadline [s] |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    everything = []
    for k, rows in [(str(i + 1), r) for i, r in enumerate(results)] + [("all", None)]:
        rows = rows if rows is not None else everything
        if k != "all":
            everything += rows

        def count(code, rows=rows):
            return sum(r["status"] == code for r in rows)

        other = sum(r["status"] not in (200, 503, 504) for r in rows)
        busy = [r for r in rows if r["status"] == 503]
        with_retry = sum(r["retry_after"] is not None for r in busy)
        walls = {c: [r["wall"] for r in rows if r["status"] == c] for c in (200, 504)}
        accepted = walls[200] + walls[504]
        over = max(accepted) - DEADLINE if accepted else float("nan")

        def most(c, walls=walls):
            return f"{max(walls[c]):.2f}" if walls[c] else "-"

        print(
            f"| {k} | {count(200)} | {count(503)} | {count(504)} | {other} "
            f"| {with_retry} of {len(busy)} | {most(200)} | {most(504)} | {over:+.2f} |"
        )


if __name__ == "__main__":
    main()
