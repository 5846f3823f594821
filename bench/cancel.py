"""How soon a plan stops once its request is given up (its planner.cancel.Cancel set, as the
service does at a 504 or when the client goes away).

Plans the reference case (method shape with ZVD, the seed cup; the UR5 example too) once to its
end (the baseline of the same run), then again with the flag set at several times after the
start, and prints when the plan returned after the flag was set, and in which step it was.

    python bench/cancel.py
"""

from __future__ import annotations

import json
import pathlib
import threading
import time

from api import convert, schemas
from planner import defaults, pipeline
from planner.cancel import Cancel
from planner.errors import PlannerError

EXAMPLES = pathlib.Path(__file__).resolve().parents[1] / "examples"


def timed(spec, at: float | None) -> tuple[float, float, str]:
    """(plan time [s], time from the flag to the return [s], outcome)."""
    stop = Cancel()
    timer = threading.Timer(at, stop.set) if at is not None else None
    t0 = time.perf_counter()
    if timer is not None:
        timer.start()
    try:
        pipeline.plan(spec, cancel=stop)
        outcome = "200"
    except PlannerError as e:
        outcome = e.code
    finally:
        stop.close()
    took = time.perf_counter() - t0
    return took, (took - at if at is not None else float("nan")), outcome


def main() -> None:
    print("| example | flag set at [s] | plan returned at [s] | after the flag [s] | outcome |")
    print("|---|---|---|---|---|")
    for name in ("reference", "ur5_transfer"):
        body = json.loads((EXAMPLES / f"{name}.json").read_text())
        spec = convert.plan_spec(schemas.PlanRequest.model_validate(body), defaults.MAX_DEADLINE)
        pipeline.plan(spec)  # builds the NLPs
        full, _, outcome = timed(spec, None)
        print(f"| {name} | never (baseline) | {full:.2f} | - | {outcome} |")
        for frac in (0.05, 0.2, 0.5, 0.8):
            at = frac * full
            took, after, outcome = timed(spec, at)
            print(f"| {name} | {at:.2f} | {took:.2f} | {after:.2f} | {outcome} |")


if __name__ == "__main__":
    main()
