"""Shapers and the exponential filter on a reference pendulum: added time and robustness.

Prints one table (residual vibration at nominal and at -20 %, -10 %, +10 %, +20 % frequency
error) and writes bench/out/sensitivity.png. Baseline: the unshaped command (residual 1).
"""

from __future__ import annotations

import pathlib

import numpy as np

from planner import shaping
from planner.pendulum import Pendulum

REFERENCE = Pendulum(length=0.2, damping_ratio=0.0)  # seed 000: omega 7.0 rad/s
KINDS = ["zv", "zvd", "zvdd", "ei", "ei2", "exp"]
ERRORS = [-0.2, -0.1, 0.0, 0.1, 0.2]


def main() -> None:
    w, z = REFERENCE.omega, REFERENCE.damping_ratio
    period = REFERENCE.period
    print(
        f"reference pendulum L = {REFERENCE.length} m, omega = {w:.3f} rad/s, zeta = {z}, "
        f"period = {period:.4f} s"
    )
    head = (
        "| shaper | added [s] | added [periods] | "
        + " | ".join(f"V @ {e:+.0%}" if e else "V @ nominal" for e in ERRORS)
        + " |"
    )
    print(head)
    print("|" + "---|" * (3 + len(ERRORS)))
    ratios = np.linspace(0.5, 1.5, 501)
    curves = {}
    for kind in KINDS:
        f = shaping.design(kind, w, z)
        v = [float(f.residual(w * (1 + e), z)) for e in ERRORS]
        print(
            f"| {kind} | {f.duration:.4f} | {f.duration / period:.2f} | "
            + " | ".join(f"{x:.2e}" for x in v)
            + " |"
        )
        curves[kind] = shaping.sensitivity(f, w, z, ratios)
    print("| unshaped | 0 | 0 | " + " | ".join("1" for _ in ERRORS) + " |")
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print("matplotlib not installed: no plot")
        return
    out = pathlib.Path(__file__).parent / "out"
    out.mkdir(exist_ok=True)
    fig, ax = plt.subplots(figsize=(7, 4))
    for kind, v in curves.items():
        ax.plot(ratios, 100 * v, label=kind)
    ax.axhline(5, color="grey", lw=0.5, ls="--")
    ax.set_xlabel("omega / omega_nominal")
    ax.set_ylabel("residual vibration [%]")
    ax.set_ylim(0, 60)
    ax.legend()
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(out / "sensitivity.png", dpi=120)
    print(f"wrote {out / 'sensitivity.png'}")


if __name__ == "__main__":
    main()
