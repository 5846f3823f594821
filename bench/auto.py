"""Method "auto" on the reference case: which method wins, and what it costs.

For the 0.2 m pendulum and the seed cup, plans the reference case with "shape" alone (the
baseline of the time columns) and with "auto" (120 s deadline), then REPEATS near repeats of
each (the goal moved 3, 6, 9 ... mm: each warm-starts from the first plan, planner.library),
and prints auto's choice, its motion time and worst residual over the default band, the
median near repeat of each method, and auto's note (what each method gave). One process:
the first plans build the NLPs they need.

    python bench/auto.py [REPEATS]
"""

from __future__ import annotations

import statistics
import sys
import time
from dataclasses import replace

import numpy as np
from methods import spec  # bench/methods.py: the seed 000 reference case

from planner import pipeline
from planner.pendulum import Pendulum
from planner.slosh import Container
from planner.spec import Suppression


def timed(s) -> tuple[float, object]:
    t0 = time.perf_counter()
    r = pipeline.plan(s)
    return time.perf_counter() - t0, r


def repeats(s, n: int) -> list[float]:
    """Plan times [s] of ``n`` near repeats of ``s``: its goal moved 3 mm more each time."""
    out = []
    for k in range(1, n + 1):
        goal = replace(s.goal, position=s.goal.position + np.array([0.003 * k, 0.0, 0.0]))
        out.append(timed(replace(s, goal=goal))[0])
    return out


def main(n: int) -> None:
    print(
        "| liquid | shape plan [s] | auto plan [s] | / shape | shape repeat [s] | auto repeat "
        "[s] | / shape | winner | motion [s] | band ends [deg] |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|")
    notes = []
    for name, liquid in (("pendulum 0.2 m", Pendulum(0.2)), ("seed cup", Container(0.075, 0.17))):
        shape, auto = spec(liquid, Suppression("shape")), spec(liquid, Suppression("auto"))
        t_shape, _ = timed(shape)
        r_shape = statistics.median(repeats(shape, n))
        t_auto, r = timed(auto)
        r_auto = statistics.median(repeats(auto, n))
        ends = ", ".join(f"{v:.3f}" for v in r.metrics.residual_sway_band_deg)
        print(
            f"| {name} | {t_shape:.1f} | {t_auto:.1f} | {t_auto / t_shape:.1f} x | "
            f"{r_shape:.2f} | {r_auto:.2f} | {r_auto / r_shape:.1f} x | {r.method} | "
            f"{r.metrics.motion_time:.3f} | {ends} |",
            flush=True,
        )
        notes += [f"{name}: {n}" for n in r.notes if n.kind == "auto_choice"]
    print()
    for note in notes:
        print(f"- {note}")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 5)
