"""A bounded mixed load against a real server, printing its memory over time.

Starts uvicorn on a free loopback port, then for MINUTES minutes keeps CLIENTS clients posting
a mix of requests: the reference plan with its goal moved by a few mm, other methods and shapes
(segments 5-8, zero to two posts: a new NLP shape now and then), shapers and slosh modes, and
bad bodies. Every 30 s it prints the resident memory of the server and of its guess workers.
The caches are bounded in count and in estimated bytes (the trajectory NLPs by NLP_MB in every
process, the server's re-timing NLPs by TIMING_MB; the server's settings SLOSH_NLP_CACHE_MB and
SLOSH_TIMING_CACHE_MB, their defaults unless given), and each process's resident memory by its
caches' budgets plus WORKING_MB (SLOSH_WORKING_MB): past it, at the end of a plan or a solve, the
process evicts builds, and a guess worker still past it is replaced. At the end it states the
enforced bound (the server's and each worker's, the small helper processes at their measured
size), the caches' bound (each process's memory after warm-up plus what its caches may add, the
DP models' 16 x 11 MB and the library's 64 x 0.1 MB in the server), the peak, the range and trend
(least squares) of the second half, each process's own peak (VmHWM), and the builds evicted and
workers replaced to keep the bound. Every request loop is bounded in count and in time, and only
127.0.0.1 is addressed.

    python bench/soak.py [MINUTES [NLP_MB [TIMING_MB [WORKING_MB]]]]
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
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
from planner import defaults, heap  # noqa: E402

CLIENTS = 3
DP_MB = defaults.DP_MODEL_CACHE_SIZE * defaults.DP_MODEL_BYTES / 1e6  # bench/nlp_memory.py
LIBRARY_MB = defaults.LIBRARY_SIZE * 0.1  # a kept plan's solution and re-timing: about 50 kB
MAX_REQUESTS = 20000


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def rss_mb(pid: int) -> float:
    """The resident set of process ``pid`` [MB] (0 once it is gone)."""
    return (heap.resident(pid) or 0.0) / 1e6


def metric(url: str, name: str) -> float:
    """One sample of the server's /metrics (Prometheus text format)."""
    for line in httpx.get(f"{url}/metrics", timeout=10).text.splitlines():
        if line.startswith(name + " "):
            return float(line.split()[1])
    raise KeyError(name)


def peak_mb(pid: int) -> float:
    """VmHWM: the process's largest resident set since its counter was reset [MB]."""
    try:
        for line in open(f"/proc/{pid}/status"):
            if line.startswith("VmHWM:"):
                return int(line.split()[1]) * 1024 / 1e6
    except OSError:
        pass
    return float("nan")


def reset_peak(pid: int) -> None:
    """Start the process's VmHWM afresh from its present resident set (Linux clear_refs)."""
    try:
        with open(f"/proc/{pid}/clear_refs", "w") as f:
            f.write("5")
    except OSError:
        pass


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
    nlp_mb = float(sys.argv[2]) if len(sys.argv) > 2 else defaults.NLP_CACHE_BYTES / 1e6
    timing_mb = float(sys.argv[3]) if len(sys.argv) > 3 else defaults.SHAPE_TIMING_CACHE_BYTES / 1e6
    working_mb = float(sys.argv[4]) if len(sys.argv) > 4 else defaults.PROCESS_WORKING_BYTES / 1e6
    env = {
        **os.environ,
        "SLOSH_NLP_CACHE_MB": str(nlp_mb),
        "SLOSH_TIMING_CACHE_MB": str(timing_mb),
        "SLOSH_WORKING_MB": str(working_mb),
    }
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
        env=env,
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
        pids = pids_at_start = tree(proc.pid)
        base = [rss_mb(p) for p in pids]  # after warm-up: the server, then its workers
        for p in pids:
            reset_peak(p)
        workers = int(os.environ.get("SLOSH_GUESS_PROCESSES", defaults.GUESS_PROCESSES))
        warm_mb = metric(url, "slosh_nlp_cache_bytes") / 1e6  # the warm-up's NLPs, in each
        caches = (1 + workers) * (nlp_mb - warm_mb) + timing_mb + DP_MB + LIBRARY_MB
        bound = sum(base) + caches
        helpers = sum(sorted(base[1:])[: len(base) - 1 - workers])  # fork server, tracker
        enforced = (
            nlp_mb + timing_mb + DP_MB + working_mb + workers * (nlp_mb + working_mb) + helpers
        )
        print(
            f"budgets: trajectory NLPs {nlp_mb:.0f} MB a process ({warm_mb:.0f} MB of them built"
            f" at warm-up), re-timing NLPs {timing_mb:.0f} MB, {working_mb:.0f} MB beyond them a"
            f" process; {workers} guess workers"
        )
        print("| t [s] | server RSS [MB] | workers RSS [MB] | total [MB] | answers so far |")
        print("|---|---|---|---|---|")
        totals = []
        while time.monotonic() < stop + 5:
            pids = tree(proc.pid)
            server, rest = rss_mb(pids[0]), sum(rss_mb(p) for p in pids[1:])
            totals.append((time.monotonic() - start, server + rest))
            done = ", ".join(f"{k}: {v}" for k, v in sorted(counts.items()))
            print(
                f"| {time.monotonic() - start:5.0f} | {server:6.0f} | {rest:6.0f} | "
                f"{server + rest:6.0f} | {done} |",
                flush=True,
            )
            time.sleep(30)
        for t in threads:
            t.join(timeout=70)
        late = np.array([(t, m) for t, m in totals if t >= 30 * minutes])
        slope = np.polyfit(late[:, 0] / 60, late[:, 1], 1)[0]
        print(
            f"enforced bound {enforced:.0f} MB; caches' bound {bound:.0f} MB (after warm-up"
            f" {sum(base):.0f} MB, the caches {caches:.0f} MB more at most); peak"
            f" {max(m for _, m in totals):.0f} MB; second half"
            f" {late[:, 1].min():.0f}-{late[:, 1].max():.0f} MB, trend {slope:+.0f} MB/min"
        )
        # per process (the server first): its own peak over its memory after warm-up
        rise = [f"{b:.0f} -> {peak_mb(p):.0f}" for p, b in zip(pids_at_start, base, strict=True)]
        print(f"each process after warm-up -> its peak [MB], the server first: {'; '.join(rise)}")
        now = tree(proc.pid)
        if now != pids_at_start:  # a worker pool was replaced: the new processes' peaks
            print(f"processes now, peak [MB]: {'; '.join(f'{peak_mb(p):.0f}' for p in now)}")
        print(
            f"builds evicted by the server's bound: {metric(url, 'slosh_memory_evictions'):.0f},"
            f" by the workers': {metric(url, 'slosh_worker_memory_evictions'):.0f};"
            f" worker pools replaced: {metric(url, 'slosh_worker_restarts'):.0f}"
        )
    finally:
        proc.terminate()
        proc.wait(timeout=30)


if __name__ == "__main__":
    main()
