"""Method "auto" on the reference case: which method wins, and what it costs.

For the 0.2 m pendulum and the seed cup, plans the reference case with "shape" alone (the
baseline of the time column) and with "auto" (60 s deadline), and prints auto's choice, its
motion time and worst residual over the default band, and its note (what each method gave).

    python bench/auto.py
"""

from __future__ import annotations

import time

from methods import spec  # bench/methods.py: the seed 000 reference case

from planner import pipeline
from planner.pendulum import Pendulum
from planner.slosh import Container
from planner.spec import Suppression


def main() -> None:
    print(
        "| liquid | shape plan [s] | auto plan [s] | / shape | winner | motion [s] | "
        "band ends [deg] |"
    )
    print("|---|---|---|---|---|---|---|")
    notes = []
    for name, liquid in (("pendulum 0.2 m", Pendulum(0.2)), ("seed cup", Container(0.075, 0.17))):
        t0 = time.perf_counter()
        pipeline.plan(spec(liquid, Suppression("shape")))
        t1 = time.perf_counter()
        r = pipeline.plan(spec(liquid, Suppression("auto")))
        t2 = time.perf_counter()
        ends = ", ".join(f"{v:.3f}" for v in r.metrics.residual_sway_band_deg)
        print(
            f"| {name} | {t1 - t0:.1f} | {t2 - t1:.1f} | {(t2 - t1) / (t1 - t0):.1f} x | "
            f"{r.method} | {r.metrics.motion_time:.3f} | {ends} |",
            flush=True,
        )
        notes += [f"{name}: {n}" for n in r.notes if n.kind == "auto_choice"]
    print()
    for n in notes:
        print(f"- {n}")


if __name__ == "__main__":
    main()
