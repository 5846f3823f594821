"""Calm when the liquid is not the one modelled: residual sway against frequency error.

The seed 000 reference case (the post), with the 0.2 m pendulum and with the seed cup, every
method. Each returned motion is simulated (nonlinear pendulum) with the pendulum's frequency
scaled by 0.8 ... 1.2, once as planned by default and once planned for a +-10 % band
(suppression.omega_range). The baseline of every row is the unsuppressed motion's residual
at the nominal frequency in the same run; the target is at most 5 % of it over the band.
Writes bench/out/robustness.png (residual against frequency ratio).

    python bench/robustness.py
"""

from __future__ import annotations

import json
import pathlib
import time
from dataclasses import replace

from api import convert, schemas
from planner import band, errors, pipeline
from planner.pendulum import simulate

ROOT = pathlib.Path(__file__).resolve().parent.parent
RATIOS = (0.8, 0.9, 1.0, 1.1, 1.2)
LIQUIDS = {
    "pendulum 0.2 m": {"pendulum": {"length": 0.2}},
    "seed cup": {"container": {"radius": 0.075, "fill_height": 0.17}},
}
METHODS = (("none", "auto"), ("shape", "zvd"), ("shape", "auto"), ("dp", "auto"), ("nlp", "auto"))


def request(liquid: dict, method: str, shaper: str, banded: bool, omega: float):
    body = json.loads((ROOT / "examples" / "reference.json").read_text())
    body["liquid"] = liquid
    body["suppression"] = {"method": method, "shaper": shaper}
    if banded:
        body["suppression"]["omega_range"] = [0.9 * omega, 1.1 * omega]
    spec = convert.plan_spec(schemas.PlanRequest.model_validate(body))
    return replace(spec, deadline=120.0)


def residuals(r, pend) -> list[float]:
    """Residual [deg] of the returned container path for the pendulum detuned by each ratio."""
    return [
        simulate(r.times, r.container_positions, band.detuned(pend, k * pend.omega)).residual_deg
        for k in RATIOS
    ]


def main() -> None:
    curves = {}
    print(
        "| liquid | method | shaper | band | motion [s] | "
        + " | ".join(f"{k} x" for k in RATIOS)
        + " | worst in +-10 % / unsuppressed | plan [s] |"
    )
    print("|---|---|---|---|---|" + "---|" * len(RATIOS) + "---|---|")
    for lname, liquid in LIQUIDS.items():
        spec0 = request(liquid, "none", "auto", False, 1.0)
        pend = pipeline.pendulum_of(spec0.liquid)
        base = None
        for method, shaper in METHODS:
            for banded in (False, True):
                if method == "none" and banded:
                    continue
                spec = request(liquid, method, shaper, banded, pend.omega)
                t0 = time.perf_counter()
                try:
                    r = pipeline.plan(spec)
                except errors.PlannerError as e:
                    band = "+-10 %" if banded else "default"
                    took = time.perf_counter() - t0
                    cells = f"{lname} | {method} | {shaper} | {band}"
                    print(f"| {cells} | {e.code} after {took:.1f} s |")
                    print(f"  ({e.message[:600]})")
                    continue
                took = time.perf_counter() - t0
                res = residuals(r, pend)
                if method == "none":
                    base = res[2]
                worst = max(res[1:4])
                share = "" if base is None else f"{100 * worst / base:.1f} %"
                curves[(lname, method, shaper, banded)] = res
                print(
                    f"| {lname} | {method} | {shaper} | {'+-10 %' if banded else 'default'} | "
                    f"{r.metrics.motion_time:.3f} | "
                    + " | ".join(f"{v:.3f}" for v in res)
                    + f" | {share} | {took:.1f} |",
                    flush=True,
                )
    plot(curves)


def plot(curves) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(LIQUIDS), figsize=(11, 4), sharey=True)
    for ax, lname in zip(axes, LIQUIDS, strict=True):
        for (name, method, shaper, banded), res in curves.items():
            if name != lname or method == "none":
                continue
            style = "-" if banded else "--"
            label = f"{method}{'' if method != 'shape' else ' ' + shaper}, " + (
                "+-10 % band" if banded else "default"
            )
            ax.plot(RATIOS, res, style, marker="o", label=label)
        ax.set_title(lname)
        ax.set_xlabel("frequency / nominal")
        ax.set_yscale("log")
        ax.grid(True, which="both", alpha=0.3)
    axes[0].set_ylabel("residual sway [deg]")
    axes[-1].legend(fontsize=7)
    out = ROOT / "bench" / "out"
    out.mkdir(exist_ok=True)
    fig.tight_layout()
    fig.savefig(out / "robustness.png", dpi=120)
    print(f"wrote {out / 'robustness.png'}")


if __name__ == "__main__":
    main()
