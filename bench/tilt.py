"""Tilting compensation (suppression.tilt, seed 001 sec. 3.2): the liquid relative to the
container, the motion time it costs, for every method and robot example.

Each row plans one request twice, upright and with `tilt: true`, and prints: the motion time
(and its ratio to the upright plan of the same run, the baseline), the peak sway of the
simulated nonlinear pendulum relative to the container axis in transit (and how much lower it
is than upright), the residual sway, the peak and residual wave at the wall, the largest tilt,
and how many slower re-plans the tilt needed to hold the joint limits.

A second table gives the price of the tilt: the jerk-bounded tilt (planner.tilt.bounded_offsets)
of the method's motion slowed by each factor (the planner takes the first factor of
TILT_SLOWDOWNS that leaves at most TILT_RELATIVE_TARGET of the upright sway): the motion time
against the relative sway it leaves.

A third table asks how much of the swing a tilt along seed 001 eq. 13's quasi-static
apparent gravity would leave on the upright plan's own path (a model-only figure: no IK, no
joint check), next to the tilt that follows the linear pendulum (planner/tilt.py).

Method nlp plans the tilt inside its NLP (the container axis tied to its pendulum at the
samples); the other methods tilt their verified motion afterwards.

    python bench/tilt.py              # every table
    python bench/tilt.py nlp shape    # the first table's rows of these methods only
"""

from __future__ import annotations

import json
import math
import pathlib
import sys
import time
from dataclasses import replace

import numpy as np

from api import convert, schemas
from planner import defaults, errors, pipeline, tilt
from planner.pendulum import simulate

ROOT = pathlib.Path(__file__).resolve().parent.parent
PENDULUM = {"pendulum": {"length": 0.2}}  # seed 000 sec. 3.1's pendulum instead of the cup
CASES = (
    ("reference", "shape", "zvd"),
    ("reference+pendulum", "shape", "zvd"),
    ("reference", "shape", "exp"),
    ("reference", "none", "zvd"),
    ("reference", "dp", "zvd"),
    ("reference", "nlp", "zvd"),
    ("reference+pendulum", "nlp", "zvd"),
    ("panda_transfer", "shape", "ei2"),
    ("ur5_transfer", "shape", "zvd"),
    ("ur5_transfer", "nlp", "zvd"),
)
FRONTIER = (("reference", "shape", "zvd"), ("reference+pendulum", "shape", "zvd"))
SLOWDOWNS = (1.0, 1.1, 1.15, 1.2, 1.3, 1.4, 1.5)


def request(example: str, method: str, shaper: str, on: bool):
    name, _, liquid = example.partition("+")
    body = json.loads((ROOT / "examples" / f"{name}.json").read_text())
    if liquid:
        body["liquid"] = PENDULUM
    spec = convert.plan_spec(schemas.PlanRequest.model_validate(body))
    sup = replace(spec.suppression, method=method, shaper=shaper, tilt=on)
    return replace(spec, suppression=sup, deadline=120.0)


def quasi_static_row(example: str, r, spec) -> str:
    """Relative sway left by eq. 13's axis and by the pendulum-following axis, on the path of
    the upright plan (10 ms grid)."""
    pend = pipeline.pendulum_of(spec.liquid)
    t, pos = r.times, r.container_positions
    sway = simulate(t, pos, pend)
    moving = sway.times <= t[-1] + 1e-12
    acc = np.gradient(np.gradient(pos, t, axis=0), t, axis=0)
    quasi = np.column_stack([acc[:, 0], acc[:, 1], pend.gravity + acc[:, 2]])
    quasi /= np.linalg.norm(quasi, axis=1, keepdims=True)
    follow = tilt.compensation_axes(t, pos, pend)
    q_rel = math.degrees(tilt.relative_angles(sway.directions[moving], quasi).max())
    f_rel = math.degrees(tilt.relative_angles(sway.directions[moving], follow).max())
    peak = sway.peak_deg
    return (
        f"| {example} | {peak:.2f} | {q_rel:.2f} ({100 * (1 - q_rel / peak):.0f} % lower) | "
        f"{f_rel:.2f} ({100 * (1 - f_rel / peak):.0f} % lower) |"
    )


def main(methods: tuple[str, ...] = ()) -> None:
    print(
        "| example | method | shaper | tilt | motion [s] | / upright | relative sway [deg] | "
        "lower by | residual [deg] | wave transit / rest [mm] | tilt [deg] | re-plans | "
        "plan [s] |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    quasi = []
    for example, method, shaper in CASES:
        if methods and method not in methods:
            continue
        base = None
        for on in (False, True):
            spec = request(example, method, shaper, on)
            t0 = time.perf_counter()
            try:
                r = pipeline.plan(spec)
            except errors.PlannerError as e:
                print(f"| {example} | {method} | {shaper} | {on} | {e.code}: {str(e)[:90]} |")
                continue
            took = time.perf_counter() - t0
            m = r.metrics
            if not on:
                base = m
                if method == "shape" and shaper != "exp" and "+" not in example:
                    quasi.append(quasi_static_row(example, r, spec))
            ratio = "" if base is None else f"{m.motion_time / base.motion_time:.2f}"
            lower = (
                ""
                if base is None or not on
                else f"{100 * (1 - m.max_relative_sway_deg / base.max_relative_sway_deg):.1f} %"
            )
            replans = sum(n.kind == "tilt_replanned" for n in r.notes)
            wave = (
                "-"
                if m.max_wave_height is None
                else f"{m.max_wave_height * 1000:.1f} / {m.residual_wave_height * 1000:.2f}"
            )
            print(
                f"| {example} | {method} | {shaper} | {on} | {m.motion_time:.3f} | {ratio} | "
                f"{m.max_relative_sway_deg:.2f} | {lower} | {m.residual_sway_deg:.3f} | {wave} | "
                f"{m.max_tilt_deg:.1f} | {replans} | {took:.1f} |",
                flush=True,
            )
    if methods:
        return
    print()
    print("The jerk-bounded tilt on the method's motion slowed by a factor:")
    print(
        "| example | slowed | motion [s] | / upright | relative sway [deg] | lower by | "
        "residual [deg] |"
    )
    print("|---|---|---|---|---|---|---|")
    for example, method, shaper in FRONTIER:
        base = pipeline.plan(request(example, method, shaper, False)).metrics
        for slow in SLOWDOWNS:
            saved = defaults.TILT_SLOWDOWNS, defaults.TILT_RELATIVE_TARGET
            # only this factor (and full speed, which the planner tries first), the lower kept
            defaults.TILT_SLOWDOWNS = () if slow == 1.0 else (slow,)
            defaults.TILT_RELATIVE_TARGET = 0.0
            try:
                m = pipeline.plan(request(example, method, shaper, True)).metrics
            finally:
                defaults.TILT_SLOWDOWNS, defaults.TILT_RELATIVE_TARGET = saved
            print(
                f"| {example} | {slow:.2f} | {m.motion_time:.3f} | "
                f"{m.motion_time / base.motion_time:.2f} | {m.max_relative_sway_deg:.2f} | "
                f"{100 * (1 - m.max_relative_sway_deg / base.max_relative_sway_deg):.1f} % | "
                f"{m.residual_sway_deg:.3f} |",
                flush=True,
            )
    print()
    print("Sway relative to the container on the upright plan's path, by the axis it follows:")
    print("| example | upright [deg] | eq. 13 apparent gravity | linear pendulum (planner) |")
    print("|---|---|---|---|")
    for row in quasi:
        print(row)


if __name__ == "__main__":
    main(tuple(sys.argv[1:]))
