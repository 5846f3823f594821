"""The price of a fuller container: motion time against freeboard for every method.

The seed 000 reference case (the post, the seed cup R 75 mm with 170 mm of water) with the
wall height cut from 250 mm down to 175 mm (80, 30, 20, 10 and 5 mm of freeboard). Every 200
has its predicted wave (the larger of seed 003's multi-mode model and the pendulum) below the
freeboard less the spill margin, checked on the returned motion; a row that cannot says
would_spill. The baseline of each column is the 80 mm row of the same run.

    python bench/spill.py
"""

from __future__ import annotations

import time

import numpy as np

from planner import defaults, errors, pipeline
from planner.geometry import Capsule
from planner.slosh import Container
from planner.spec import PlanSpec, Suppression
from robots.base import ContainerPose

HEIGHTS = (0.25, 0.20, 0.19, 0.18, 0.175)
METHODS = ("none", "shape", "dp", "nlp")


def spec(method: str, height: float) -> PlanSpec:
    return PlanSpec(
        robot="pa10",
        start=ContainerPose(np.array([0.3, -1.0, 0.2]), -np.pi / 2),
        goal=ContainerPose(np.array([0.7, 0.5, 0.2]), 0.0),
        obstacles=(Capsule(np.array([0.5, -0.3, 0.0]), np.array([0.5, -0.3, 1.0]), 0.05),),
        liquid=Container(0.075, 0.17, height),
        suppression=Suppression(method),
        segments=6,
        deadline=60.0,
    )


def main() -> None:
    print(f"spill margin {defaults.SPILL_MARGIN * 1000:.0f} mm")
    print(
        "| method | freeboard [mm] | motion [s] | / 80 mm | wave in transit [mm] | "
        "wave at rest [mm] | allowed [mm] | gentler plans | plan [s] |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    for method in METHODS:
        base = None
        for h in HEIGHTS:
            s = spec(method, h)
            free = (h - 0.17) * 1000
            t0 = time.perf_counter()
            try:
                r = pipeline.plan(s)
            except errors.PlannerError as e:
                print(
                    f"| {method} | {free:.0f} | {e.code} | | | | "
                    f"{free - defaults.SPILL_MARGIN * 1000:.0f} | | "
                    f"{time.perf_counter() - t0:.1f} |"
                )
                continue
            m = r.metrics
            base = base or m.motion_time
            again = sum(n.kind == "spill_replanned" for n in r.notes)
            print(
                f"| {method} | {free:.0f} | {m.motion_time:.3f} | {m.motion_time / base:.2f} | "
                f"{m.max_wave_height * 1000:.1f} | {m.residual_wave_height * 1000:.2f} | "
                f"{(m.freeboard - defaults.SPILL_MARGIN) * 1000:.0f} | {again} | "
                f"{time.perf_counter() - t0:.1f} |"
            )


if __name__ == "__main__":
    main()
