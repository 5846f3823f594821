"""Optimality without obstacles: NLP motion time against the time-optimal jerk-limited motion
of Ruckig (a benchmark-only dependency) for the same joint velocity, acceleration and jerk
limits, a row per robot and move.

Where a robot has no acceleration limit (the PA10 of seed 000), Ruckig gets one far above any
the jerk limit allows within these motions (100 rad/s^2). The table prints the ratio
NLP / Ruckig; the target is at most 1.01 (issue 16).

    python bench/optimality.py
"""

from __future__ import annotations

import math

import numpy as np
from ruckig import InputParameter, Result, Ruckig, Trajectory

import robots
from planner import guess, nlp
from robots.base import ContainerPose, UnreachableError

CASES = {
    "pa10": [
        ("seed 000 reference, free", ([0.3, -1.0, 0.2], -math.pi / 2), ([0.7, 0.5, 0.2], 0.0)),
        ("seed Table 3 case 1", ([0.3, -0.8, 0.2], -math.pi / 2), ([0.8, 0.1, 0.3], 0.0)),
        ("seed Table 3 case 2", ([0.8, 0.1, 0.3], 0.0), ([0.1, 0.9, 0.2], math.pi / 2)),
        ("seed Table 3 case 3", ([0.1, 0.9, 0.2], math.pi / 2), ([0.5, 0.6, 0.9], 0.0)),
        ("short hop", ([0.6, 0.0, 0.4], 0.0), ([0.6, 0.2, 0.45], 0.2)),
    ],
    "ur5": [
        ("transfer round the base", ([0.45, -0.35, 0.3], -0.66), ([0.45, 0.45, 0.3], 0.79)),
        ("reach out and up", ([0.35, 0.2, 0.2], 0.5), ([0.6, -0.1, 0.45], -0.2)),
        ("short hop", ([0.5, 0.1, 0.35], 0.0), ([0.5, 0.3, 0.4], 0.2)),
    ],
    "panda": [
        ("transfer round the base", ([0.45, -0.35, 0.3], -0.66), ([0.45, 0.45, 0.3], 0.79)),
        ("reach out and up", ([0.35, 0.2, 0.2], 0.5), ([0.6, -0.1, 0.45], -0.2)),
        ("short hop", ([0.5, 0.1, 0.35], 0.0), ([0.5, 0.3, 0.4], 0.2)),
    ],
}


def ruckig_time(q0, qf, v, a, j) -> float:
    n = len(q0)
    otg = Ruckig(n)
    inp = InputParameter(n)
    inp.current_position, inp.target_position = list(q0), list(qf)
    inp.current_velocity = inp.current_acceleration = [0.0] * n
    inp.target_velocity = inp.target_acceleration = [0.0] * n
    inp.max_velocity, inp.max_jerk = list(v), list(j)
    inp.max_acceleration = [100.0 if math.isinf(x) else float(x) for x in a]
    traj = Trajectory(n)
    if otg.calculate(inp, traj) not in (Result.Working, Result.Finished):
        raise RuntimeError("ruckig failed")
    return traj.duration


def main() -> None:
    print("| robot | case | NLP [s] | Ruckig [s] | ratio | IPOPT iterations |")
    print("|---|---|---|---|---|---|")
    for robot_name, cases in CASES.items():
        robot = robots.get(robot_name)
        lim = nlp.Limits.of(robot)
        for name, (p0, y0), (p1, y1) in cases:
            try:
                q0 = robot.ik(ContainerPose(np.array(p0), y0))
                qf = robot.ik(ContainerPose(np.array(p1), y1), reference=q0)
            except UnreachableError as e:
                print(f"| {robot_name} | {name} | unreachable: {e} | | | |")
                continue
            n = robot.default_segments
            g = guess.candidates(robot, q0, qf, n, lim.velocity, lim.jerk)[0][1]
            shape = nlp.Shape(robot.name, n, 0)
            sol = nlp.solve_staged(robot, shape, nlp.Problem(q0, qf, (), lim), g)
            t_ruckig = ruckig_time(q0, qf, lim.velocity, lim.accel, lim.jerk)
            t_nlp = sol.trajectory.duration if sol.stats.success else float("nan")
            print(
                f"| {robot_name} | {name} | {t_nlp:.3f} | {t_ruckig:.3f} | "
                f"{t_nlp / t_ruckig:.4f} | {sol.stats.iterations} |"
            )


if __name__ == "__main__":
    main()
