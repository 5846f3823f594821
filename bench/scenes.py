"""The trajectory NLP on random scenes with two posts (seeded, reproducible).

The seed 000 reference start and goal with two vertical posts (radius 30-60 mm) drawn anywhere
between them round the base (0.45-0.85 m out, bearing -70..40 deg); scenes where the start or
the goal touches a post are drawn again. Each scene is solved as the planner does (every
structured guess, staged, dense check) with a 30 s deadline (or the one given; at the deadline
the best verified motion found so far is returned). Prints one row a scene and a summary: how
many solved, how many ran to the deadline, the plan times, and, as the baseline of the same
run, the reference case with its one post.

    python bench/scenes.py [N_SCENES] [DEADLINE]
"""

from __future__ import annotations

import math
import statistics
import sys
import time

import numpy as np

import robots
from planner import pipeline
from planner.errors import PlannerError
from planner.geometry import Capsule
from planner.pendulum import Pendulum
from planner.spec import PlanSpec, Suppression
from robots.base import ContainerPose

N_SCENES = int(sys.argv[1]) if len(sys.argv) > 1 else 14
DEADLINE = float(sys.argv[2]) if len(sys.argv) > 2 else 30.0


def spec(obstacles) -> PlanSpec:
    return PlanSpec(
        robot="pa10",
        start=ContainerPose(np.array([0.3, -1.0, 0.2]), -math.pi / 2),
        goal=ContainerPose(np.array([0.7, 0.5, 0.2]), 0.0),
        obstacles=tuple(obstacles),
        liquid=Pendulum(0.2),
        suppression=Suppression("none"),
        segments=6,
        deadline=DEADLINE,
    )


def post(x: float, y: float, radius: float) -> Capsule:
    return Capsule(np.array([x, y, 0.0]), np.array([x, y, 1.0]), radius)


def solve(s: PlanSpec, robot, q0, qf, lim):
    t0 = time.perf_counter()
    try:
        best = pipeline.solve_nlp(robot, q0, qf, s, lim, time.perf_counter() + s.deadline)[0]
        return time.perf_counter() - t0, best.solution.trajectory.duration, best.name
    except PlannerError as e:
        return time.perf_counter() - t0, None, type(e).__name__


def main() -> None:
    rng = np.random.default_rng(7)
    ref = spec([post(0.5, -0.3, 0.05)])
    robot = robots.get("pa10")
    lim = pipeline.limits_of(robot, ref)
    q0, qf = pipeline.endpoints(robot, ref, lim)
    solve(ref, robot, q0, qf, lim)  # builds the one-post NLPs
    base_time, base_motion, _ = solve(ref, robot, q0, qf, lim)
    print("| scene | posts (x, y, r) [m] | plan [s] | motion [s] | guess or error |")
    print("|---|---|---|---|---|")
    rows = []
    while len(rows) < N_SCENES:
        posts = []
        for _ in range(2):
            r, bearing = rng.uniform(0.45, 0.85), math.radians(rng.uniform(-70.0, 40.0))
            radius = rng.uniform(0.03, 0.06)
            posts.append(post(r * math.cos(bearing), r * math.sin(bearing), radius))
        s = spec(posts)
        try:
            pipeline.check_clear(robot, q0, s, "start")
            pipeline.check_clear(robot, qf, s, "goal")
        except PlannerError:
            continue
        elapsed, motion, name = solve(s, robot, q0, qf, lim)
        rows.append((elapsed, motion))
        where = ", ".join(f"({p.a[0]:.2f}, {p.a[1]:.2f}, {p.radius:.3f})" for p in posts)
        shown = f"{motion:.3f}" if motion is not None else "-"
        print(f"| {len(rows)} | {where} | {elapsed:.1f} | {shown} | {name} |", flush=True)
    times = [t for t, _ in rows]
    solved = [t for t, m in rows if m is not None]
    at_deadline = [t for t in times if t >= DEADLINE - 0.05]
    print()
    print("| measure | value |")
    print("|---|---|")
    print(f"| solved ({DEADLINE:.0f} s deadline) | {len(solved)} of {len(rows)} |")
    print(f"| ran to the deadline (solved or not) | {len(at_deadline)} |")
    print(f"| plan time, median (all scenes) | {statistics.median(times):.1f} s |")
    print(f"| baseline: the reference case, one post | {base_time:.2f} s ({base_motion:.3f} s) |")
    print(f"| ratio median / baseline | {statistics.median(times) / base_time:.1f} |")


if __name__ == "__main__":
    main()
