"""The pendulum simulation: the compiled fixed-step RK4 (planner.pendulum.simulate) against
scipy's DOP853 at rtol 1e-9 (the simulator before), on the returned reference plans.

Prints per plan the residual and the peak sway by both, their difference, and the wall time of
each (the median of 5 runs; the ratio is the speed-up, DOP853 the baseline).

    python bench/simulation.py
"""

from __future__ import annotations

import math
import statistics
import time

import numpy as np
from methods import spec  # bench/methods.py: the seed 000 reference case
from scipy.interpolate import CubicSpline

from planner import pendulum, pipeline
from planner.pendulum import Pendulum
from planner.slosh import Container
from planner.spec import Suppression


def dop853(t, p, pend, window=5.0):
    """The simulator as it was: DOP853 through scipy, then the rest window."""
    dt = t[1] - t[0]
    acc = CubicSpline(t, p, bc_type="clamped").derivative(2)
    moving = pendulum.integrate(t, acc, pend, max_step=dt)
    t_rest = t[-1] + dt * np.arange(int(round(window / dt)) + 1)
    resting = pendulum.integrate(t_rest, lambda _t: np.zeros(3), pend, y0=moving[-1])
    angles = pendulum.sway_angle(np.vstack([moving, resting[1:]])[:, :3])
    return math.degrees(angles[: t.size].max()), math.degrees(angles[t.size - 1 :].max())


def timed(f, n=5):
    runs = []
    for _ in range(n):
        t0 = time.perf_counter()
        out = f()
        runs.append(time.perf_counter() - t0)
    return out, statistics.median(runs)


def main() -> None:
    print(
        "| liquid | method | residual DOP853 [deg] | residual RK4 [deg] | difference [deg] | "
        "peak difference [deg] | DOP853 [ms] | RK4 [ms] | speed-up |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    cup = Container(0.075, 0.17, 0.25)
    for name, liquid in (("pendulum 0.2 m", Pendulum(0.2)), ("seed cup", cup)):
        pend = pipeline.pendulum_of(liquid)
        for method in ("none", "shape", "nlp"):
            r = pipeline.plan(spec(liquid, Suppression(method)))
            t, p = r.times, r.container_positions
            (peak_a, res_a), slow = timed(lambda t=t, p=p, pend=pend: dop853(t, p, pend))
            hist, fast = timed(lambda t=t, p=p, pend=pend: pendulum.simulate(t, p, pend))
            print(
                f"| {name} | {method} | {res_a:.7f} | {hist.residual_deg:.7f} | "
                f"{abs(res_a - hist.residual_deg):.1e} | {abs(peak_a - hist.peak_deg):.1e} | "
                f"{1000 * slow:.0f} | {1000 * fast:.1f} | {slow / fast:.0f} x |",
                flush=True,
            )


if __name__ == "__main__":
    main()
