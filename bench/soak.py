"""A bounded mixed load against a real server, printing its memory over time.

Starts uvicorn on a free loopback port, then for MINUTES minutes keeps CLIENTS clients posting
a mix of requests: the reference plan with its goal moved by a few mm, other methods and shapes
(segments 5-8, zero to two posts: a new NLP shape now and then), shapers and slosh modes, and
bad bodies. Every 30 s it prints the resident memory of the server and of its guess workers.
The NLP caches are bounded (NLP_CACHE_SIZE per process), so after warm-up the memory must stay
flat under a bound. Every request loop is bounded in count and in time, and only 127.0.0.1 is
addressed.

    python bench/soak.py [MINUTES]
"""

from __future__ import annotations

import os
import random
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import httpx

ROOT = Path(__file__).resolve().parents[1]
CLIENTS = 3
MAX_REQUESTS = 20000


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def rss_mb(pid: int) -> float:
    try:
        return int(open(f"/proc/{pid}/statm").read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 1e6
    except OSError:
        return 0.0


def tree(pid: int) -> list[int]:
    out = [pid]
    for p in os.listdir("/proc"):
        if p.isdigit():
            try:
                ppid = int(open(f"/proc/{p}/stat").read().split(")")[1].split()[1])
            except OSError:
                continue
            if ppid in out:
                out.append(int(p))
    return out


def request(rng: random.Random) -> tuple[str, dict | bytes]:
    kind = rng.random()
    goal = [0.7 + rng.uniform(-0.005, 0.005), 0.5 + rng.uniform(-0.005, 0.005), 0.2]
    post = {"a": [0.5, -0.3, 0.0], "b": [0.5, -0.3, 1.0], "radius": 0.05}
    plan = {
        "start": {"position": [0.3, -1.0, 0.2], "yaw": -1.5708},
        "goal": {"position": goal, "yaw": 0.0},
        "obstacles": [post],
        "liquid": {"container": {"radius": 0.075, "fill_height": 0.17}},
        "include": {"container_path": False, "knots": False},
        "deadline": 10.0,
    }
    if kind < 0.5:
        return "/v1/plans", plan
    if kind < 0.7:
        plan["segments"] = rng.choice([5, 6, 7, 8])
        plan["obstacles"] = [post] * rng.choice([0, 1, 2])
        plan["suppression"] = {"method": rng.choice(["none", "shape", "dp"])}
        return "/v1/plans", plan
    if kind < 0.85:
        return "/v1/shapers", {"type": rng.choice(["zv", "zvd", "ei"]), "omega": rng.uniform(1, 30)}
    if kind < 0.95:
        return "/v1/slosh/modes", {"container": {"radius": 0.05, "fill_height": 0.1}, "n_modes": 3}
    return "/v1/plans", b"{not json"


def client(url: str, stop: float, seed: int, counts: dict) -> None:
    rng = random.Random(seed)
    with httpx.Client(base_url=url, timeout=60.0) as c:
        for _ in range(MAX_REQUESTS):
            if time.monotonic() > stop:
                return
            path, body = request(rng)
            if isinstance(body, bytes):
                r = c.post(path, content=body, headers={"content-type": "application/json"})
            else:
                r = c.post(path, json=body)
            counts[r.status_code] = counts.get(r.status_code, 0) + 1
            if r.status_code == 503:
                time.sleep(float(r.headers.get("retry-after", "1")))


def main() -> None:
    minutes = float(sys.argv[1]) if len(sys.argv) > 1 else 10.0
    port = free_port()
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "uvicorn",
            "api.app:app",
            "--host",
            "127.0.0.1",
            "--port",
            str(port),
            "--log-level",
            "warning",
        ],
        cwd=ROOT,
    )
    url = f"http://127.0.0.1:{port}"
    try:
        for _ in range(900):
            try:
                if httpx.get(f"{url}/healthz", timeout=1).status_code == 200:
                    break
            except httpx.TransportError:
                pass
            time.sleep(0.2)
        start = time.monotonic()
        stop = start + 60 * minutes
        counts: dict[int, int] = {}
        threads = [
            threading.Thread(target=client, args=(url, stop, s, counts), daemon=True)
            for s in range(CLIENTS)
        ]
        for t in threads:
            t.start()
        print("| t [s] | server RSS [MB] | workers RSS [MB] | total [MB] | answers so far |")
        print("|---|---|---|---|---|")
        while time.monotonic() < stop + 5:
            pids = tree(proc.pid)
            server, rest = rss_mb(pids[0]), sum(rss_mb(p) for p in pids[1:])
            done = ", ".join(f"{k}: {v}" for k, v in sorted(counts.items()))
            print(
                f"| {time.monotonic() - start:5.0f} | {server:6.0f} | {rest:6.0f} | "
                f"{server + rest:6.0f} | {done} |",
                flush=True,
            )
            time.sleep(30)
        for t in threads:
            t.join(timeout=70)
    finally:
        proc.terminate()
        proc.wait(timeout=30)


if __name__ == "__main__":
    main()
