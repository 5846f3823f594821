"""Hand rotation (seed 000 sec. 2.2 and 3.2, Fig. 11): unshaped, ZV, ZVD and ZV2lin.

Table 1: the pivot at r = 0.2 m circles the fixed wrist through pi/2 at a rectangular yaw rate
Omega, shaped or not; pendulum L = 0.2 m (omega 7.0 rad/s), zeta 0; simulated by the independent
nonlinear simulator of planner/pendulum.py. Table 2: the two decompositions on the full
reference case (translation + rotation, post-shaped, verified plans).
"""

from __future__ import annotations

import math
import time

from planner import pendulum, pipeline, shaping, zv2lin
from planner.geometry import Capsule
from planner.spec import PlanSpec, Suppression
from robots.base import ContainerPose

L, RADIUS, TRAVEL = 0.2, 0.2, math.pi / 2
W = math.sqrt(9.81 / L)
RATES = (0.2, 0.4, 0.58, 0.8, 1.0, 1.25, 1.5)


def table_rates() -> None:
    p = pendulum.Pendulum(L)
    print(
        f"pendulum L = {L} m (omega {W:.3f} rad/s, period {p.period:.3f} s), hand r = {RADIUS} m, "
        f"yaw travel pi/2"
    )
    print("| Omega [rad/s] | shaper | residual [deg] | peak [deg] | added [s] | design [s] |")
    print("|---|---|---|---|---|---|")
    for rate in RATES:
        t0 = time.perf_counter()
        design = zv2lin.zv2lin(W, 0.0, rate, RADIUS, TRAVEL)
        took = time.perf_counter() - t0
        for name, sh in (
            ("unshaped", None),
            ("zv", shaping.zv(W)),
            ("zvd", shaping.zvd(W)),
            ("zv2lin", design),
        ):
            t, pos = zv2lin.rotation_path(TRAVEL, rate, RADIUS, sh, start_yaw=-math.pi / 2)
            hist = pendulum.simulate(t, pos, p)
            added = 0.0 if sh is None else sh.duration
            extra = f"{took:.2f}" if name == "zv2lin" else ""
            print(
                f"| {rate:.2f} | {name} | {hist.residual_deg:.4f} | {hist.peak_deg:.3f} | "
                f"{added:.3f} | {extra} |"
            )


def table_decompositions() -> None:
    base = dict(
        robot="pa10",
        start=ContainerPose(__import__("numpy").array([0.3, -1.0, 0.2]), -math.pi / 2),
        goal=ContainerPose(__import__("numpy").array([0.7, 0.5, 0.2]), 0.0),
        liquid=pendulum.Pendulum(L),
        deadline=120.0,
    )
    import numpy as np

    post = (Capsule(np.array([0.5, -0.3, 0.0]), np.array([0.5, -0.3, 1.0]), 0.05),)
    print()
    print(
        "| case | decomposition | rotation shaper | motion [s] | unshaped [s] | residual [deg] "
        "| residual unshaped [deg] | peak [deg] | plan [s] |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    for case, obstacles in (("no obstacle", ()), ("with the post", post)):
        for deco, rot in (
            ("container", "zvd"),
            ("container", "zv2lin"),
            ("wrist_and_yaw", "zv2lin"),
            ("wrist_and_yaw", "zvd"),
        ):
            spec = PlanSpec(
                **base, obstacles=obstacles, suppression=Suppression("shape", "zvd", rot, deco)
            )
            t0 = time.perf_counter()
            try:
                m = pipeline.plan(spec).metrics
            except pipeline.PlannerError as e:
                print(f"| {case} | {deco} | {rot} | {e.code}: {e.message[:60]} | | | | | |")
                continue
            print(
                f"| {case} | {deco} | {rot} | {m.motion_time:.3f} | {m.motion_time_unshaped:.3f} | "
                f"{m.residual_sway_deg:.3f} | {m.residual_sway_unshaped_deg:.2f} | "
                f"{m.max_sway_deg:.2f} | {time.perf_counter() - t0:.1f} |"
            )


if __name__ == "__main__":
    table_rates()
    table_decompositions()
