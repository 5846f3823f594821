"""The test session runs as the service does: one BLAS/OpenMP thread (see
api.__main__.single_threaded_blas), chosen before any test module imports numpy."""

from api.__main__ import single_threaded_blas

single_threaded_blas()

import pytest  # noqa: E402


@pytest.fixture(autouse=True)
def _empty_library():
    """Every test plans from an empty library of solved plans (planner.library), in this
    process's runtime and in the session's service: a test sees a warm start only from the
    plans it made itself, whatever ran before it."""
    import sys

    from planner import runtime

    runtime.default().library.clear()
    app = sys.modules.get("api.app")
    state = getattr(getattr(app, "app", None), "state", None)
    service = getattr(state, "planner", None) if state is not None else None
    if service is not None:
        service.runtime.library.clear()
    yield


@pytest.fixture(scope="session")
def reference_plan():
    """reference_plan(suppression, liquid=None) -> the PlanResult of the seed 000 reference
    request with that suppression (a Suppression, or a method name with its defaults) and
    liquid (default the 0.2 m pendulum), planned once a session: a DP or NLP plan takes 15-30
    s, and several test files check the same one."""
    from planner import pipeline
    from planner.spec import Suppression
    from tests.factories import SEED_PENDULUM, seed_reference_spec

    plans = {}

    def get(suppression, liquid=None):
        sup = Suppression(suppression) if isinstance(suppression, str) else suppression
        key = (sup, liquid or SEED_PENDULUM)
        if key not in plans:
            plans[key] = pipeline.plan(seed_reference_spec(suppression=sup, liquid=key[1]))
        return plans[key]

    return get
