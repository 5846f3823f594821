"""Motion laws without a robot (planner/motion) against seed 003's experiments and seed 001's.

1. Seed 003 Tables 1-4: its containers (large: 92 mm, 0.5 L of water; medium: 50 mm, 80.5 mL),
   1 m in 1 s (large) and 0.8 s (medium) with a prescribed duration (Tables 1-2), and the same
   laws filtered with their delay (Tables 3-4). Each row: the predicted peak acceleration,
   velocity and wave height at the wall in transit (the 3-mode linear model, seed 003 eq. 4)
   and at rest (the model, and the nonlinear pendulum's estimate), next to the values the paper
   measured. Then the ranking of the methods by residual wave, predicted against measured
   (Spearman's rho). The baseline of every filtered row is its table's unfiltered law.
2. Seed 001 Fig. 5: 1 m along y, double-S 1 m/s, 2 m/s^2, 10 m/s^3, R = 97.5 mm with 3 L:
   none, the exponential filter and ZVD, upright and tilted.
3. A path through six stations with three stops (examples/motion-laws/stations.json): the
   residual at every stop.

Writes docs/motion_laws.png.

    python bench/motion_laws.py
"""

from __future__ import annotations

import json
import math
import pathlib
import time
from dataclasses import replace

import numpy as np
from scipy.stats import spearmanr

from planner.motion import design, laws
from planner.slosh import Container

ROOT = pathlib.Path(__file__).resolve().parent.parent
LARGE = Container(0.046, 5e-4 / (math.pi * 0.046**2), height=1.0)
MEDIUM = Container(0.025, 8.05e-5 / (math.pi * 0.025**2), height=1.0)
STROKE = np.array([[0.0], [1.0]])
FAST = 1e6  # a limit that does not bind

# (trajectory, law, method, tau, prescribed duration or None, base duration or FIR limits,
#  measured: t_f, max acc [m/s^2], max vel [m/s], max eta [mm], max eta at rest [mm])
TABLE_1 = [
    ("Traj. 1", "modified_trapezoid", "none", None, 1.0, None, (1.0, 6.2, 1.5, 60.9, 51.8)),
    ("Traj. 2", "poly5", "none", None, 1.0, None, (1.0, 5.8, 1.9, 48.9, 10.3)),
    ("Opt. 8", "modified_trapezoid", "zv", None, 1.0, None, (1.0, 7.9, 1.8, 50.4, 13.0)),
    ("Opt. 9", "modified_trapezoid", "ei", None, 1.0, None, (1.0, 6.7, 2.1, 52.4, 24.0)),
    ("Opt. 10", "modified_trapezoid", "zvdd", None, 1.0, None, (1.0, 8.5, 2.2, 48.1, 24.2)),
    ("Opt. 11", "poly5", "zv", None, 1.0, None, (1.0, 6.9, 2.8, 37.9, 13.3)),
    ("Opt. 12", "poly5", "ei", None, 1.0, None, (1.0, 7.3, 2.2, 40.9, 9.5)),
    ("Opt. 13", "poly5", "zvdd", None, 1.0, None, (1.0, 8.1, 2.2, 46.4, 12.5)),
    ("Opt. 14", "poly5", "iir", 100.0, 1.0, None, (1.0, 6.1, 1.9, 29.3, 4.4)),
    ("Opt. 15", "fir", "fir", None, 1.0, None, (1.0, 7.9, 2.2, 39.7, 3.5)),
]
TABLE_2 = [
    ("Traj. 5", "modified_trapezoid", "none", None, 0.8, None, (0.8, 10.0, 2.0, 47.5, 24.6)),
    ("Traj. 6", "poly5", "none", None, 0.8, None, (0.8, 9.0, 2.3, 30.9, 6.7)),
    ("Opt. 16", "modified_trapezoid", "zv", None, 0.8, None, (0.8, 12.6, 2.3, 29.8, 15.2)),
    ("Opt. 17", "modified_trapezoid", "iir", 70.0, 0.8, None, (0.8, 13.2, 2.4, 30.2, 23.4)),
    ("Opt. 18", "poly5", "zv", None, 0.8, None, (0.8, 10.8, 2.6, 26.2, 8.6)),
    ("Opt. 19", "poly5", "iir", 70.0, 0.8, None, (0.8, 11.3, 2.7, 31.9, 8.9)),
    ("Opt. 20", "fir", "fir", None, 0.8, None, (0.8, 11.8, 2.7, 28.6, 15.4)),
]
TABLE_3 = [
    ("Traj. 1", "modified_trapezoid", "none", None, None, 1.0, (1.0, 6.2, 1.5, 60.9, 51.8)),
    ("Traj. 2", "poly5", "none", None, None, 1.0, (1.0, 5.8, 1.9, 48.9, 10.3)),
    ("Traj. 3", "modified_trapezoid", "none", None, None, 1.4, (1.4, 3.1, 1.3, 32.8, 33.5)),
    ("Traj. 4", "poly5", "none", None, None, 1.4, (1.4, 2.9, 1.3, 14.1, 6.6)),
    ("Opt. 21", "modified_trapezoid", "ei", None, None, 1.0, (1.32, 4.5, 1.5, 22.7, 10.0)),
    ("Opt. 22", "modified_trapezoid", "zvdd", None, None, 1.0, (1.48, 4.6, 1.5, 21.2, 8.5)),
    ("Opt. 23", "poly5", "iir", 50.0, None, 1.0, (1.19, 5.1, 1.8, 23.4, 3.8)),
    ("Opt. 24", "fir", "fir", None, None, (1.4, 4.1), (1.37, 4.1, 1.4, 18.6, 2.3)),
]
TABLE_4 = [
    ("Traj. 5", "modified_trapezoid", "none", None, None, 0.8, (0.8, 10.0, 2.0, 47.5, 24.6)),
    ("Traj. 7", "modified_trapezoid", "none", None, None, 1.0, (1.0, 6.2, 1.5, 20.1, 11.7)),
    ("Opt. 25", "modified_trapezoid", "zv", None, None, 0.8, (0.92, 9.8, 2.0, 29.3, 3.5)),
    ("Opt. 26", "modified_trapezoid", "ei", None, None, 0.8, (1.03, 7.3, 2.0, 19.6, 3.8)),
    ("Opt. 27", "modified_trapezoid", "iir", 40.0, None, 0.8, (1.04, 8.9, 2.0, 28.2, 3.5)),
    ("Opt. 28", "fir", "fir", None, None, (2.0, 8.0), (0.98, 8.0, 2.0, 21.9, 1.3)),
]
TABLES = (
    ("Table 1", "large", LARGE, TABLE_1),
    ("Table 2", "medium", MEDIUM, TABLE_2),
    ("Table 3", "large", LARGE, TABLE_3),
    ("Table 4", "medium", MEDIUM, TABLE_4),
)
PEAK_VELOCITY = {"poly5": laws.POLY5_PEAKS[0], "modified_trapezoid": laws.MODTRAP_PEAKS[0]}


def row_spec(container, law, method, tau, duration, base) -> design.MotionSpec:
    """A row of the tables: a prescribed duration, or the base law's own duration (limits that
    make it last ``base`` seconds) or, for the FIR chain, the paper's measured (v, a) as limits."""
    if duration is not None or base is None:
        limits = laws.Limits()
    elif isinstance(base, tuple):
        limits = laws.Limits(base[0], base[1], FAST)
    else:
        limits = laws.Limits(PEAK_VELOCITY[law] / base, FAST, FAST)
    return design.MotionSpec(
        points=STROKE,
        container=container,
        law="poly5" if law == "fir" else law,
        method=method,
        tau=tau,
        duration=duration,
        limits=limits,
        allow_spill=True,
    )


def run_table(name, label, container, rows):
    print(
        f"\n### {name}: {label} container (R {container.radius * 1e3:.1f} mm, h "
        f"{container.fill_height * 1e3:.1f} mm)\n"
    )
    print(
        "| traj. | law | method | t_f [s] | acc [m/s^2] | vel [m/s] | eta max [mm] | "
        "eta rest, model [mm] | eta rest, pendulum [mm] | jerk [m/s^3] | design [ms] |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    out = []
    for traj, law, method, tau, duration, base, paper in rows:
        t0 = time.perf_counter()
        r = design.design(row_spec(container, law, method, tau, duration, base))
        ms = (time.perf_counter() - t0) * 1e3
        p = r.prediction
        rest_pend = float(p.wave.pendulum[p.wave.times >= p.wave.motion_end].max())
        got = (
            r.duration,
            float(np.abs(r.accelerations).max()),
            float(np.abs(r.velocities).max()),
            p.peak_wave_model * 1e3,
            p.residual_wave_model * 1e3,
            rest_pend * 1e3,
        )
        out.append((traj, method, got, paper, r))
        m = method + (f" (tau {tau:g})" if tau else "")
        print(
            f"| {traj} | {law} | {m} | {got[0]:.3f} / {paper[0]:g} | {got[1]:.1f} / {paper[1]:g} "
            f"| {got[2]:.2f} / {paper[2]:g} | {got[3]:.1f} / {paper[3]:g} | {got[4]:.2f} / "
            f"{paper[4]:g} | {got[5]:.1f} | {np.abs(r.jerks).max():.0f} | {ms:.0f} |"
        )
    rho_model = spearmanr([o[2][4] for o in out], [o[3][4] for o in out]).statistic
    rho_pend = spearmanr([o[2][5] for o in out], [o[3][4] for o in out]).statistic
    rho_peak = spearmanr([o[2][3] for o in out], [o[3][3] for o in out]).statistic
    peak = np.array([o[2][3] / o[3][3] for o in out])
    filtered = [o for o in out if o[1] != "none"]
    print(
        f"\nPeak wave in transit, predicted / measured: median {np.median(peak):.2f}, "
        f"{peak.min():.2f}-{peak.max():.2f}. Rest after a filter: the model predicts "
        f"{min(o[2][4] for o in filtered):.2f}-{max(o[2][4] for o in filtered):.2f} mm, the "
        f"pendulum {min(o[2][5] for o in filtered):.1f}-{max(o[2][5] for o in filtered):.1f} mm, "
        f"measured {min(o[3][4] for o in filtered):g}-{max(o[3][4] for o in filtered):g} mm."
    )
    print(
        f"Ranking by residual wave, predicted against measured (Spearman's rho): linear "
        f"model {rho_model:+.2f}, pendulum estimate {rho_pend:+.2f}; by peak wave in transit: "
        f"{rho_peak:+.2f}."
    )
    return out


def seed001():
    c = Container(0.0975, 3e-3 / (math.pi * 0.0975**2), height=0.25)
    pts = np.array([[0.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
    print(
        "\n### Seed 001 Fig. 5: 1 m along y, double-S (1 m/s, 2 m/s^2, 10 m/s^3), R 97.5 mm, 3 L\n"
    )
    print(
        "| method | tilt | duration [s] | peak sway, from the axis [deg] | residual sway [deg] | "
        "residual wave, model [mm] | peak sway vs upright |"
    )
    print("|---|---|---|---|---|---|---|")
    base = design.MotionSpec(points=pts, container=c, law="double_s", allow_spill=True)
    plain = None
    for method in ("none", "exp", "zvd"):
        upright = None
        for tilt in (False, True):
            r = design.design(replace(base, method=method, tilt=tilt))
            p = r.prediction
            plain = plain if plain is not None else p.residual_sway
            upright = upright if upright is not None else p.peak_sway
            print(
                f"| {method} | {'yes' if tilt else 'no'} | {r.duration:.3f} | "
                f"{math.degrees(p.peak_sway):.2f} | {math.degrees(p.residual_sway):.3f} "
                f"({p.residual_sway / plain:.1%} of none's) | {p.residual_wave_model * 1e3:.3f} | "
                f"{p.peak_sway / upright - 1:+.1%} |"
            )


def stations():
    req = json.loads((ROOT / "examples" / "motion-laws" / "stations.json").read_text())
    pts = np.array([w["position"] for w in req["waypoints"]])
    stops = tuple(w.get("stop") for w in req["waypoints"])
    c = Container(**req["container"])
    print("\n### Six stations, three stops (examples/motion-laws/stations.json, B-spline)\n")
    print(
        "| method | tilt | duration [s] | stop: residual wave [mm] / sway [deg] | "
        "after the last: wave [mm] / sway [deg] |"
    )
    print("|---|---|---|---|---|")
    for method in ("none", "exp", "zvd"):
        for tilt in (False, True):
            spec = design.MotionSpec(
                points=pts, stops=stops, container=c, law="bspline", method=method, tilt=tilt
            )
            r = design.design(spec)
            p = r.prediction
            at = ", ".join(
                f"{s.waypoint}: {s.wave * 1e3:.2f} / {math.degrees(s.sway):.2f}" for s in p.stops
            )
            print(
                f"| {method} | {'yes' if tilt else 'no'} | {r.duration:.2f} | {at} | "
                f"{p.wave.residual * 1e3:.2f} / {math.degrees(p.residual_sway):.2f} |"
            )


def fir_window():
    """The FIR chain's T3 window: seed 003's box (eq. 13, tuned here as an undamped mode of the
    damped period) against the exponential window of the damped mode that the planner uses."""
    print("\n### The FIR chain's third window, large container, 1 m in 1 s (1 mode)\n")
    print("| window | residual wave, model [mm] | of the poly5's |")
    print("|---|---|---|")
    spec = design.MotionSpec(
        points=STROKE, container=LARGE, method="none", duration=1.0, n_modes=1, allow_spill=True
    )
    base = design.design(spec)
    plain, mode = base.prediction.residual_wave_model, base.mode
    omega_d = mode.omega * math.sqrt(1.0 - mode.zeta**2)
    for name, omega, zeta in (("box (eq. 13)", omega_d, 0.0), ("exponential", None, None)):
        r = design.design(replace(spec, method="fir", omega=omega, zeta=zeta))
        res = r.prediction.residual_wave_model
        print(f"| {name} | {res * 1e3:.4f} | {res / plain:.2%} |")


def plot(results, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 2, figsize=(12, 7), sharex="col")
    for col, (name, rows) in enumerate(results[:2]):
        for traj, method, _, _, r in rows:
            if traj in ("Traj. 1", "Traj. 5") or method in ("zv", "iir", "fir"):
                label = f"{traj} {method}"
                axes[0, col].plot(r.times, r.accelerations[:, 0], label=label)
                w = r.prediction.wave
                axes[1, col].plot(w.times, w.model * 1e3, label=label)
        axes[0, col].set_title(f"seed 003 {name}: acceleration [m/s^2]")
        axes[1, col].set_title("wave at the wall, 3-mode model [mm]")
        axes[1, col].set_xlabel("t [s]")
        axes[1, col].set_xlim(0, 3)
        axes[0, col].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=90)


def main():
    print(
        "Predicted / measured (seed 003's tables); the rest-phase estimates of the pendulum "
        "have no measured counterpart of their own."
    )
    results = []
    worst = 0.0
    for name, label, container, rows in TABLES:
        out = run_table(name, label, container, rows)
        results.append((name, out))
        for (_, _, _, _, duration, _, _), (_, _, got, _, _) in zip(rows, out, strict=True):
            if duration is not None:
                worst = max(worst, abs(got[0] - duration))
    print(f"\nPrescribed durations (Tables 1-2): met within {worst * 1e3:.3f} ms at worst.")
    fir_window()
    seed001()
    stations()
    path = ROOT / "docs" / "motion_laws.png"
    plot(results, path)
    print(f"\nwrote {path.relative_to(ROOT)}")


if __name__ == "__main__":
    main()
