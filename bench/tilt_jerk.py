"""What the tilting compensation costs against the joints' jerk limits (suppression.tilt).

A tilt that keeps the liquid still relative to the container turns the container with its
first mode's pendulum: theta ~ x / L with x'' + omega^2 x = -a (planner/tilt.py), so the tilt's
third derivative carries the pivot's jerk divided by the pendulum length,
theta''' ~ -j / L, with L = g / omega^2 = 41 mm for the seed 000 cup (15.5 rad/s). Seed 000
bounds every PA10 joint to 15 rad/s^3, so a wrist that tilts with the liquid lets the pivot
jerk only about L x 15 = 0.6 m/s^3, against the several m/s^3 of the upright plan.

This bench plans the reference case (method shape, the seed cup) upright and tilted for the
PA10 with its jerk limits scaled by K (set on the robot instance of this process only: the
limits reach the NLP and the dense check as parameters), and prints for each K: the upright
and tilted motion times and their ratio (the baseline is the upright plan of the same K and
run), the peak relative sway in transit and how much lower it is, the residual of each, the
tilted plan's largest joint jerk against the scaled limit, and the slower re-plans it needed.
It also prints the peak |theta'''| of the tilt along the upright plan's own path (the
axis the tilt would follow at that speed, planner.tilt.compensation_axes) over the limit.

    python bench/tilt_jerk.py [SHAPER]
"""

from __future__ import annotations

import json
import pathlib
import sys
import time
from dataclasses import replace

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
import robots  # noqa: E402
from api import convert, schemas  # noqa: E402
from planner import errors, pipeline, tilt  # noqa: E402
from planner.runtime import Runtime  # noqa: E402

SCALES = (1, 2, 4, 8, 16)


def request(shaper: str, on: bool):
    body = json.loads((ROOT / "examples" / "reference.json").read_text())
    spec = convert.plan_spec(schemas.PlanRequest.model_validate(body))
    sup = replace(spec.suppression, method="shape", shaper=shaper, tilt=on)
    return replace(spec, suppression=sup, deadline=120.0)


def tilt_jerk(r, spec) -> float:
    """Peak |theta'''| [rad/s^3] of the compensating tilt on the plan's own container path."""
    pend = pipeline.pendulum_of(spec.liquid)
    t, pos = r.times, r.container_positions
    axes = tilt.compensation_axes(t, pos, pend)
    angle = np.arctan2(np.linalg.norm(axes[:, :2], axis=1), axes[:, 2])
    d3 = angle
    for _ in range(3):
        d3 = np.gradient(d3, t)
    return float(np.abs(d3[5:-5]).max())


def main() -> None:
    shaper = sys.argv[1] if len(sys.argv) > 1 else "zvd"
    pa10 = robots.get("pa10")
    base = np.array(pa10.jerk_limits, dtype=float)
    print(f"reference case, seed cup, method shape, shaper {shaper}; PA10 jerk limits x K")
    print(
        "| K | jerk limit [rad/s^3] | upright [s] | tilted [s] | / upright | relative sway "
        "upright -> tilted [deg] | lower by | residual upright / tilted [deg] | tilted max "
        "jerk / limit | re-plans | tilt''' on the upright path / limit | plan [s] |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    rt = Runtime(library_size=0)  # every plan from its guesses: no plan of other limits reused
    why = []
    try:
        for k in SCALES:
            pa10.jerk_limits = base * k
            out = []
            t0 = time.perf_counter()
            try:
                for on in (False, True):
                    out.append(pipeline.plan(request(shaper, on), rt))
            except errors.PlannerError as e:
                print(f"| {k} | {base[0] * k:.0f} | {e.code}: {str(e)[:100]} |", flush=True)
                continue
            took = time.perf_counter() - t0
            up, tl = out
            mu, mt = up.metrics, tl.metrics
            lower = 100 * (1 - mt.max_relative_sway_deg / mu.max_relative_sway_deg)
            replans = sum(n.kind == "tilt_replanned" for n in tl.notes)
            why += [f"K {k}: {n.text}: {n.faults}" for n in tl.notes if n.kind == "tilt_replanned"]
            need = tilt_jerk(up, request(shaper, False)) / (base[0] * k)
            print(
                f"| {k} | {base[0] * k:.0f} | {mu.motion_time:.3f} | {mt.motion_time:.3f} | "
                f"{mt.motion_time / mu.motion_time:.2f} | {mu.max_relative_sway_deg:.2f} -> "
                f"{mt.max_relative_sway_deg:.2f} | {lower:.1f} % | {mu.residual_sway_deg:.3f} / "
                f"{mt.residual_sway_deg:.3f} | {mt.max_jerk_ratio:.2f} | {replans} | "
                f"{need:.1f} | {took:.1f} |",
                flush=True,
            )
    finally:
        pa10.jerk_limits = base
        rt.close()
    for line in why:
        print(line)
    pend = pipeline.pendulum_of(request(shaper, False).liquid)
    print(
        f"pendulum length L = g / omega^2 = {pend.length * 1000:.1f} mm (omega "
        f"{pend.omega:.2f} rad/s); L x {base[0]:.0f} rad/s^3 = {pend.length * base[0]:.2f} m/s^3"
    )


if __name__ == "__main__":
    main()
