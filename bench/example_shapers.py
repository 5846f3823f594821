"""One example request planned with every shaper of method "shape" (translation and yaw alike),
to choose the shaper for a robot whose motion sweeps a wide slosh-frequency band.

    python bench/example_shapers.py examples/panda_transfer.json
"""

from __future__ import annotations

import json
import sys
import time

from api import convert, schemas
from planner import errors, pipeline

SHAPERS = ("zv", "zvd", "zvdd", "ei", "ei2")


def main(path: str) -> None:
    print(
        "| shaper | motion [s] | residual [deg] | unshaped residual [deg] | band [rad/s] | "
        "plan [s] |"
    )
    print("|---|---|---|---|---|---|")
    for shaper in SHAPERS:
        req = json.loads(open(path).read())
        req["deadline"] = 60
        req["suppression"] = {"method": "shape", "shaper": shaper, "rotation_shaper": shaper}
        spec = convert.plan_spec(schemas.PlanRequest.model_validate(req))
        t0 = time.perf_counter()
        try:
            r = pipeline.plan(spec)
        except errors.PlannerError as e:
            print(f"| {shaper} | {e.code} | | | | {time.perf_counter() - t0:.1f} |")
            continue
        m, s = r.metrics, r.slosh_model
        print(
            f"| {shaper} | {m.motion_time:.3f} | {m.residual_sway_deg:.2f} | "
            f"{m.residual_sway_unshaped_deg:.1f} | {s.omega_min:.1f}-{s.omega_max:.1f} | "
            f"{time.perf_counter() - t0:.1f} |"
        )


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "examples/panda_transfer.json")
