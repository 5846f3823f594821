"""Plans on scenes nobody tuned to (seeded, reproducible), and the two-post scenes of the
reference start and goal.

``random`` (issue 19): each scene has its own seed (SEED_BASE + its number). Start and goal lie
anywhere in a 0.55-0.85 m ring round the base at 0.15-0.45 m height, their bearings 70-140 deg
apart, the container's yaw within 30 deg of its bearing; 0-3 vertical posts (radius 30-60 mm,
0.45-0.8 m out) between them; in a third of the scenes a low box (two capsules side by side on
the floor) between them; the seed pendulum (L = 0.2 m) in even scenes, the seed 000 container
(R 75 mm, 170 mm of water) in odd ones. A draw whose start or goal is unreachable or in
collision is drawn again from the same seed. Each scene is a whole plan (method ``shape``,
``pipeline.plan``) with a 30 s deadline, or the one given, on a runtime that has built the NLPs
of the scenes' obstacle counts on the default segments first (a service's steady state; the
warm-up's time is printed, and is not in the plan times).

``posts``: the seed 000 reference start and goal with two vertical posts (radius 30-60 mm)
anywhere between them round the base (0.45-0.85 m out, bearing -70..40 deg); the NLP step only
(every guess, staged, dense check), as before issue 19.

Outcomes: ``verified`` (a plan), ``blocked`` (the planner's search proved, on its lattice,
that no collision-free path exists: ``infeasible`` with the search's finding), ``missed``
(any other failure). A scene counts as feasible unless it is blocked. The motion time is
compared with the best known for the scene (``bench/out/scenes_best.json``, the best of every
run so far, updated by this one). With DEADLINE_AGAIN the missed scenes are planned once more
with that deadline on the same runtime (its further NLPs built by then): a scene verified there
is feasible, and was missed for time.

    python bench/scenes.py random [N_SCENES] [DEADLINE] [DEADLINE_AGAIN]
    python bench/scenes.py posts [N_SCENES] [DEADLINE]
"""

from __future__ import annotations

import json
import math
import pathlib
import statistics
import sys
import time
from dataclasses import replace

import numpy as np

import robots
from planner import nlp, pipeline, runtime
from planner.errors import PathBlocked, PlannerError
from planner.geometry import Capsule
from planner.pendulum import Pendulum
from planner.slosh import Container
from planner.spec import PlanSpec, Suppression
from robots.base import ContainerPose, UnreachableError

SUITE = sys.argv[1] if len(sys.argv) > 1 else "random"
N_SCENES = int(sys.argv[2]) if len(sys.argv) > 2 else (40 if SUITE == "random" else 14)
DEADLINE = float(sys.argv[3]) if len(sys.argv) > 3 else 30.0
AGAIN = float(sys.argv[4]) if len(sys.argv) > 4 else 0.0  # random: the missed ones again with
# this deadline [s] (0: not)
SEED_BASE = 1900
BEST = pathlib.Path(__file__).parent / "out" / "scenes_best.json"
NLP_BUDGET = 4e9  # [bytes] of NLPs a process keeps: every warmed shape stays (the default 1 GB
# would evict some of the twelve, and a plan would rebuild them)


def post(x: float, y: float, radius: float) -> Capsule:
    return Capsule(np.array([x, y, 0.0]), np.array([x, y, 1.0]), radius)


def at(r: float, bearing: float, z: float) -> np.ndarray:
    return np.array([r * math.cos(bearing), r * math.sin(bearing), z])


def low_box(r: float, bearing: float, length: float, width: float, height: float) -> list:
    """A box on the floor, ``length`` along the bearing's tangent, ``width`` radially: two
    capsules side by side, each ``width`` / 2 thick, ``height`` high."""
    rho = min(width / 4, height / 2)
    tangent = np.array([-math.sin(bearing), math.cos(bearing), 0.0])
    out = []
    for dr in (-width / 4, width / 4):
        c = at(r + dr, bearing, height - rho)
        out.append(Capsule(c - tangent * length / 2, c + tangent * length / 2, rho))
    return out


def draw(rng) -> PlanSpec:
    """One random scene (see the module docstring); deadline and liquid set by the caller."""
    ts = rng.uniform(-math.pi, math.pi)
    sep = math.radians(rng.uniform(70.0, 140.0)) * rng.choice((-1.0, 1.0))
    tg = ts + sep
    ends = []
    for t in (ts, tg):
        r, z = rng.uniform(0.55, 0.85), rng.uniform(0.15, 0.45)
        ends.append(ContainerPose(at(r, t, z), t + math.radians(rng.uniform(-30.0, 30.0))))
    obstacles = []
    for _ in range(int(rng.integers(0, 4))):
        p = at(rng.uniform(0.45, 0.8), ts + rng.uniform(0.15, 0.85) * sep, 0.0)
        obstacles.append(post(p[0], p[1], rng.uniform(0.03, 0.06)))
    if rng.uniform() < 1 / 3:
        r, t = rng.uniform(0.5, 0.75), ts + rng.uniform(0.3, 0.7) * sep
        obstacles += low_box(r, t, rng.uniform(0.2, 0.35), 0.16, rng.uniform(0.08, 0.14))
    return PlanSpec(
        robot="pa10",
        start=ends[0],
        goal=ends[1],
        obstacles=tuple(obstacles),
        suppression=Suppression("shape"),
        deadline=DEADLINE,
    )


def scene(i: int) -> PlanSpec:
    """Scene ``i`` of the random suite: drawn from its own seed until start and goal are
    reachable and clear."""
    rng = np.random.default_rng(SEED_BASE + i)
    robot = robots.get("pa10")
    liquid = Pendulum(0.2) if i % 2 == 0 else Container(radius=0.075, fill_height=0.17)
    while True:
        s = draw(rng)
        s = replace(s, liquid=liquid)
        lim = pipeline.limits_of(robot, s)
        try:
            q0, qf = pipeline.endpoints(robot, s, lim)
            pipeline.check_clear(robot, q0, s, "start")
            pipeline.check_clear(robot, qf, s, "goal")
        except (PlannerError, UnreachableError):
            continue
        return s


def describe(s: PlanSpec) -> str:
    posts = sum(1 for o in s.obstacles if o.b[2] - o.a[2] > 0.5)
    box = " + box" if len(s.obstacles) > posts else ""
    liquid = "pendulum" if isinstance(s.liquid, Pendulum) else "container"
    return f"{posts} posts{box}, {liquid}"


def outcome_of(err: PlannerError) -> str:
    return "blocked" if isinstance(err, PathBlocked) else "missed"


def attempt(s: PlanSpec, i: int, rt) -> tuple[str, float, dict, float | None]:
    """(outcome, plan time [s], the plan's stage timings [s] (empty when it failed), motion
    time [s] or None) of one plan."""
    t0 = time.perf_counter()
    try:
        res = pipeline.plan(s, rt)
        took, motion = time.perf_counter() - t0, res.metrics.motion_time
        return "verified", took, dict(res.timings), motion
    except PlannerError as e:
        print(f"<!-- scene {i}: {e.message} -->", flush=True)
        return f"{outcome_of(e)}: {e.code}", time.perf_counter() - t0, {}, None


def warmed(specs) -> runtime.Runtime:
    """A runtime whose processes (this one and its workers) have built the NLPs of every
    scene's obstacle count on the default segments, as a service has after its first requests
    (the further segments are built when a scene first needs them, inside its plan time)."""
    robot = robots.get("pa10")
    counts = sorted({len(pipeline.reachable(robot, s, s.clearance_margin)) for s in specs})
    full = [nlp.Shape("pa10", robot.default_segments, n) for n in counts]
    shapes = full + [nlp.coarse(shape) for shape in full]  # the staged solve's two NLPs
    t0 = time.perf_counter()
    rt = runtime.Runtime(warm=[("pa10", shape) for shape in shapes], nlp_budget=NLP_BUDGET)
    rt.workers.start(wait=True, timeout=3600.0)
    for shape in shapes:
        nlp.get(robot, shape, rt)
    print(
        f"warm-up: {len(shapes)} NLP shapes (coarse and full, obstacles {counts}) built in "
        f"{time.perf_counter() - t0:.0f} s\n"
    )
    return rt


def run_random() -> None:
    best = json.loads(BEST.read_text()) if BEST.exists() else {}
    specs = [scene(i) for i in range(1, N_SCENES + 1)]
    rt = warmed(specs)
    print(
        "| scene | obstacles, liquid | outcome | plan [s] | NLP step [s] | suppression [s] "
        "| motion [s] | / best |"
    )
    print("|---|---|---|---|---|---|---|---|")
    rows = []
    for i, s in enumerate(specs, start=1):
        what, took, timings, motion = attempt(s, i, rt)
        nlp_s, sup_s = (timings.get(k, float("nan")) for k in ("nlp", "suppression"))
        key = str(SEED_BASE + i)
        if motion is not None:
            best[key] = min(best.get(key, math.inf), motion)
        ratio = f"{motion / best[key]:.3f}" if motion is not None else "-"
        shown = f"{motion:.3f}" if motion is not None else "-"
        print(
            f"| {i} | {describe(s)} | {what} | {took:.1f} | {nlp_s:.1f} | {sup_s:.1f} | {shown} "
            f"| {ratio} |",
            flush=True,
        )
        rows.append((what, took, motion))
    BEST.parent.mkdir(exist_ok=True)
    BEST.write_text(json.dumps(best, indent=1, sort_keys=True))
    verified = [t for w, t, _ in rows if w == "verified"]
    blocked = [w for w, _, _ in rows if w.startswith("blocked")]
    feasible = len(rows) - len(blocked)
    times = sorted(t for _, t, _ in rows)
    print()
    print("| measure | value |")
    print("|---|---|")
    print(f"| scenes | {len(rows)} |")
    print(f"| planned and verified | {len(verified)} |")
    print(f"| blocked (no path on the search lattice) | {len(blocked)} |")
    print(f"| missed | {feasible - len(verified)} |")
    print(f"| verified of feasible | {100 * len(verified) / max(feasible, 1):.0f} % |")
    print(
        f"| plan time, median / p95 (all scenes) | {statistics.median(times):.1f} / "
        f"{np.percentile(times, 95):.1f} s |"
    )
    if verified:
        print(f"| plan time, median (verified) | {statistics.median(verified):.1f} s |")
    missed = [i for i, (w, _, _) in enumerate(rows, start=1) if w.startswith("missed")]
    if not AGAIN or not missed:
        return
    print(f"\nThe missed scenes again, {AGAIN:.0f} s deadline, the same runtime:\n")
    print("| scene | outcome | plan [s] | motion [s] |")
    print("|---|---|---|---|")
    for i in missed:
        what, took, _, motion = attempt(replace(specs[i - 1], deadline=AGAIN), i, rt)
        shown = f"{motion:.3f}" if motion is not None else "-"
        print(f"| {i} | {what} | {took:.1f} | {shown} |", flush=True)
        if motion is not None:
            key = str(SEED_BASE + i)
            best[key] = min(best.get(key, math.inf), motion)
    BEST.write_text(json.dumps(best, indent=1, sort_keys=True))


def posts_spec(obstacles) -> PlanSpec:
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


def solve(s: PlanSpec, robot, q0, qf, lim):
    t0 = time.perf_counter()
    try:
        best = pipeline.solve_nlp(robot, q0, qf, s, lim, time.perf_counter() + s.deadline)[0]
        return time.perf_counter() - t0, best.solution.trajectory.duration, best.name
    except PlannerError as e:
        return time.perf_counter() - t0, None, type(e).__name__


def run_posts() -> None:
    rng = np.random.default_rng(7)
    ref = posts_spec([post(0.5, -0.3, 0.05)])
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
        s = posts_spec(posts)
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
    run_random() if SUITE == "random" else run_posts()
