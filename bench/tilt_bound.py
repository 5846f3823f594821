"""How much jerk a tilt needs to keep the liquid with the container (suppression.tilt): an LP.

The reference case (method shape, ZVD, the seed cup) is planned upright. On its container path
the linear pendulum of the first mode (seed 003 eq. 3, planner.tilt.pendulum_offsets) gives
the liquid's angle theta_p(t) about each horizontal axis. A linear program (scipy's HiGHS)
finds the container tilt theta_c(t) on a 10 ms grid that keeps the liquid closest to the
container axis, min max |theta_p - theta_c|, with |d^3 theta_c / dt^3| <= J about each axis and
the container upright and at rest at both ends and for TAIL seconds after the motion. The
table prints, for each J, that least peak relative angle and its ratio to the upright plan's
peak sway (issue 17 asks at most 10 %), and the peak third derivative of the tilt that
follows the pendulum exactly (planner/tilt.py's). It bounds the tilt alone: the joints that
turn the container also carry the path, whose time-optimal motion already uses their jerk.

    python bench/tilt_bound.py
"""

from __future__ import annotations

import math
import pathlib
import sys

import numpy as np
from scipy import optimize, sparse
from scipy.interpolate import CubicSpline

ROOT = pathlib.Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
from tilt_jerk import request  # noqa: E402  (bench/: the reference case, tilt on or off)

from planner import pipeline, tilt  # noqa: E402
from planner.runtime import Runtime  # noqa: E402

DT = 0.01  # [s] grid of the LP
JERKS = (5.0, 15.0, 30.0, 45.0, 75.0, 150.0)  # [rad/s^3] the tilt's third derivative at most
TAIL = 1.0  # [s] at rest after the motion, where the liquid must still follow the container


def liquid_angles(times: np.ndarray, positions: np.ndarray, pend) -> np.ndarray:
    """(m, 2) the linear pendulum's angles [rad] about the two horizontal axes along a path."""
    acc = CubicSpline(times, positions[:, :2], bc_type="clamped")(times, 2)
    x = tilt.pendulum_offsets(times, acc, pend)[0]  # x / L = sin(theta)
    return np.arcsin(np.clip(x, -1.0, 1.0))


def closest_tilt(theta_p: np.ndarray, jerk: float) -> float:
    """min over theta_c of max |theta_p - theta_c| [rad], |theta_c'''| <= jerk, theta_c and
    its first two differences zero at both ends (one axis; theta_p: (m,) on the DT grid)."""
    m = theta_p.size
    # variables: theta_c (m), e; rows: +-(theta_p - theta_c) <= e, +-D3 theta_c <= jerk DT^3
    d3 = sparse.diags([-1.0, 3.0, -3.0, 1.0], [0, 1, 2, 3], shape=(m - 3, m))
    eye = sparse.eye(m)
    ones = sparse.csr_matrix(np.ones((m, 1)))
    zeros = sparse.csr_matrix((m - 3, 1))
    a_ub = sparse.vstack(
        [
            sparse.hstack([-eye, -ones]),  # theta_p - theta_c <= e
            sparse.hstack([eye, -ones]),  # theta_c - theta_p <= e
            sparse.hstack([d3, zeros]),
            sparse.hstack([-d3, zeros]),
        ]
    ).tocsc()
    cap = jerk * DT**3
    b_ub = np.concatenate([-theta_p, theta_p, np.full(m - 3, cap), np.full(m - 3, cap)])
    bounds = [(0.0, 0.0) if k < 3 or k >= m - 3 else (None, None) for k in range(m)]
    cost = np.zeros(m + 1)
    cost[-1] = 1.0
    res = optimize.linprog(cost, A_ub=a_ub, b_ub=b_ub, bounds=[*bounds, (0.0, None)])
    if not res.success:
        raise RuntimeError(res.message)
    return float(res.x[-1])


def main() -> None:
    spec = request("zvd", False)
    rt = Runtime(library_size=0)
    try:
        r = pipeline.plan(spec, rt)
    finally:
        rt.close()
    pend = pipeline.pendulum_of(spec.liquid)
    t0, p0 = np.asarray(r.times), np.asarray(r.container_positions)
    t = np.arange(0.0, t0[-1] + TAIL + 1e-9, DT)
    pos = np.stack([np.interp(t, t0, p0[:, k]) for k in range(3)], axis=1)
    theta = liquid_angles(t, pos, pend)
    peak = r.metrics.max_relative_sway_deg
    follow = theta
    for _ in range(3):
        follow = np.gradient(follow, DT, axis=0)
    print(
        f"reference case, seed cup (L = {pend.length * 1000:.1f} mm), method shape, ZVD: upright "
        f"motion {r.metrics.motion_time:.3f} s, peak sway {peak:.2f} deg; the tilt that follows "
        f"the pendulum turns with up to {np.abs(follow).max():.0f} rad/s^3; the PA10's joints "
        "15 rad/s^3 each"
    )
    print("| tilt jerk at most [rad/s^3] | least peak relative angle [deg] | / upright peak |")
    print("|---|---|---|")
    for jerk in JERKS:
        worst = max(closest_tilt(theta[:, k], jerk) for k in range(2))
        deg = math.degrees(worst)
        print(f"| {jerk:.0f} | {deg:.2f} | {100 * deg / peak:.1f} % |", flush=True)


if __name__ == "__main__":
    main()
