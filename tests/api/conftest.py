import time

import pytest
from fastapi.testclient import TestClient


def _ready(client: TestClient, timeout: float = 120.0) -> None:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if client.get("/healthz").status_code == 200:
            return
        time.sleep(0.1)
    raise AssertionError("service did not become ready")


@pytest.fixture(scope="session")
def client():
    from api.app import app

    with TestClient(app, raise_server_exceptions=False) as c:
        _ready(c)
        yield c
