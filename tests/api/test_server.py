"""A real server: uvicorn in a subprocess on a free port, driven over HTTP by httpx."""

import os
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import httpx
import pytest

from tests.factories import SCENE_4, TEST_DEADLINE, seed_reference_request

ROOT = Path(__file__).resolve().parents[2]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def start_server(python: str, cwd: Path, env_extra: dict) -> tuple[subprocess.Popen, str]:
    port = _free_port()
    env = {**os.environ, **env_extra}
    proc = subprocess.Popen(
        [python, "-m", "uvicorn", "api.app:app", "--host", "127.0.0.1", "--port", str(port)],
        cwd=cwd,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
    )
    url = f"http://127.0.0.1:{port}"
    end = time.monotonic() + 180
    while time.monotonic() < end:
        if proc.poll() is not None:
            raise AssertionError(proc.stdout.read().decode())
        try:
            if httpx.get(f"{url}/healthz", timeout=1.0).status_code == 200:
                return proc, url
        except httpx.TransportError:
            pass
        time.sleep(0.2)
    proc.kill()
    raise AssertionError("server did not become ready")


def stop(proc: subprocess.Popen) -> None:
    proc.terminate()
    try:
        proc.wait(timeout=10)
    except subprocess.TimeoutExpired:
        proc.kill()


@pytest.mark.slow
def test_real_server_plans_answers_health_and_rejects_when_full():
    # no warm-up: neither request here needs its NLPs (the viewer's test starts a server with it)
    env = {"SLOSH_WORKERS": "1", "SLOSH_QUEUE": "0", "SLOSH_WARMUP": "0"}
    proc, url = start_server(sys.executable, ROOT, env)
    try:
        results = {}

        # two posts: a shape the warm-up did not build, several seconds to plan
        posts = [{"a": [x, y, 0.0], "b": [x, y, 1.0], "radius": r} for x, y, r in SCENE_4]
        slow = seed_reference_request(obstacles=posts, deadline=60.0)

        def plan():
            results["plan"] = httpx.post(f"{url}/v1/plans", json=slow, timeout=120)

        worker = threading.Thread(target=plan)
        worker.start()
        for _ in range(200):  # until the plan is in progress (the queue depth says so)
            if "slosh_queue_depth 1.0" in httpx.get(f"{url}/metrics", timeout=5).text:
                break
            time.sleep(0.05)
        else:
            raise AssertionError("the plan never started")
        # the event loop is not blocked by the plan: health answers while it runs
        health = httpx.get(f"{url}/healthz", timeout=5)
        assert health.status_code == 200
        busy = httpx.post(f"{url}/v1/plans", json=seed_reference_request(), timeout=10)
        assert busy.status_code == 503 and busy.headers["retry-after"]
        assert busy.json()["error"]["code"] == "busy"
        worker.join(timeout=120)
        assert results["plan"].status_code == 200, results["plan"].text
        assert results["plan"].json()["solver"]["success"]
        bad = httpx.post(
            f"{url}/v1/plans",
            content=b'{"start": 1}',
            timeout=10,
            headers={"content-type": "application/json"},
        )
        assert bad.status_code == 422 and bad.json()["error"]["code"] == "invalid_request"
    finally:
        stop(proc)


@pytest.mark.slow
def test_docker_install_command_in_a_fresh_venv(tmp_path):
    """What the Dockerfile does, without Docker: `pip install .` into a new venv, then serve from
    a directory outside the repository (so only the installed package is importable)."""
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True)
    py = str(venv / "bin" / "python")
    # --no-compile: byte-compiling numpy, scipy and casadi is not what is tested (54 -> 39 s)
    pip = [py, "-m", "pip", "install", "--quiet", "--no-compile", str(ROOT)]
    subprocess.run(pip, check=True, timeout=1200)
    run_dir = tmp_path / "run"
    run_dir.mkdir()
    proc, url = start_server(py, run_dir, {"SLOSH_WARMUP": "0"})
    try:
        req = seed_reference_request(
            obstacles=[], deadline=TEST_DEADLINE, suppression={"method": "shape"}
        )
        r = httpx.post(f"{url}/v1/plans", json=req, timeout=120)
        assert r.status_code == 200, r.text
        assert r.json()["metrics"]["residual_sway_deg"] < 1.0
        law = {"stroke": 0.5, "container": {"radius": 0.05, "fill_height": 0.05}}
        r = httpx.post(f"{url}/v1/motion-laws", json=law, timeout=60)
        assert r.status_code == 200, r.text
    finally:
        stop(proc)
