"""The guesses of a plan racing (planner.runtime.Runtime.race) against waiting for every guess.

Plans each example twice with the race (GUESS_GRACE_FACTOR as in planner.defaults) and twice
without it (an infinite grace: every guess runs to its end, the baseline of the same run),
alternating, after one plan that builds the NLPs; prints the plan time, the time of its NLP
step, the motion time and the residual sway of each.

    python bench/racing.py [EXAMPLE ...]     (default: ur5_transfer panda_transfer reference)
"""

from __future__ import annotations

import json
import math
import pathlib
import statistics
import sys
import time

from api import convert, schemas
from planner import defaults, pipeline

EXAMPLES = pathlib.Path(__file__).resolve().parents[1] / "examples"


def main(names: list[str]) -> None:
    race = defaults.GUESS_GRACE_FACTOR
    print(
        "| example | setting | plan [s] (2 runs) | NLP step [s] | motion [s] | residual [deg] |\n"
        "|---|---|---|---|---|---|"
    )
    for name in names:
        body = json.loads((EXAMPLES / f"{name}.json").read_text())
        spec = convert.plan_spec(schemas.PlanRequest.model_validate(body), defaults.MAX_DEADLINE)
        pipeline.plan(spec)  # builds the NLPs
        runs: dict[float, list] = {math.inf: [], race: []}
        for factor in (math.inf, race, math.inf, race):
            defaults.GUESS_GRACE_FACTOR = factor
            t0 = time.perf_counter()
            r = pipeline.plan(spec)
            runs[factor].append((time.perf_counter() - t0, r.timings["nlp"], r.metrics))
        defaults.GUESS_GRACE_FACTOR = race
        for factor, label in ((math.inf, "every guess to its end"), (race, f"race, {race:g} x")):
            rs = runs[factor]
            plans = ", ".join(f"{p:.1f}" for p, _, _ in rs)
            nlp_step = statistics.median(n for _, n, _ in rs)
            m = rs[-1][2]
            print(
                f"| {name} | {label} | {plans} | {nlp_step:.1f} | {m.motion_time:.3f} | "
                f"{m.residual_sway_deg:.3f} |"
            )


if __name__ == "__main__":
    main(sys.argv[1:] or ["ur5_transfer", "panda_transfer", "reference"])
