"""Every suppression method on the same cases: one table, and PNGs of the sway histories.

Cases: the seed 000 reference motion (sec. 3.1-3.2, obstacle as in the NLP issue) with the seed
pendulum (L = 0.2 m, omega 7.0 rad/s) and with the seed 000 experiment container (150 mm
diameter, 170 mm of water). Every row is a complete, verified plan; the sway comes from the
independent nonlinear simulator on the returned container path. The baseline of each case is
"none" (the NLP motion as it is): times and residuals are also given as ratios to it. The
segments are left to the planner, as in a request without them (method "none" refines the
fastest 6-segment candidate on 8, planner.pipeline.candidates; the NLPs of that refinement are
built first, as a server's warm-up does).
"""

from __future__ import annotations

import math
import pathlib
import statistics
import time
from dataclasses import replace

import numpy as np

import robots
from planner import defaults, nlp, pipeline, verify
from planner.geometry import Capsule
from planner.pendulum import Pendulum, simulate
from planner.slosh import Container
from planner.spec import PlanSpec, Suppression
from robots.base import ContainerPose

OUT = pathlib.Path(__file__).parent / "out"
CASES = {
    "seed pendulum L = 0.2 m": Pendulum(0.2),
    "seed 000 container (R 75 mm, 170 mm water)": Container(radius=0.075, fill_height=0.17),
}
METHODS = (
    ("none", Suppression("none")),
    ("shape + ZV", Suppression("shape", shaper="zv", rotation_shaper="zv")),
    ("shape + ZVD", Suppression("shape", shaper="zvd", rotation_shaper="zvd")),
    ("shape + EI", Suppression("shape", shaper="ei", rotation_shaper="ei")),
    ("dp", Suppression("dp")),
    ("nlp", Suppression("nlp")),
)
N_WARM = 5


def spec(liquid, suppression: Suppression) -> PlanSpec:
    return PlanSpec(
        robot="pa10",
        start=ContainerPose(np.array([0.3, -1.0, 0.2]), -math.pi / 2),
        goal=ContainerPose(np.array([0.7, 0.5, 0.2]), 0.0),
        obstacles=(Capsule(np.array([0.5, -0.3, 0.0]), np.array([0.5, -0.3, 1.0]), 0.05),),
        liquid=liquid,
        suppression=suppression,
        deadline=120.0,
    )


def main() -> None:
    OUT.mkdir(exist_ok=True)
    histories = {}
    robot = robots.get("pa10")
    t0 = time.perf_counter()
    for shape in pipeline.refine_shapes(robot, 1):  # as a server's warm-up builds them
        nlp.get(robot, shape)
    print(
        f"the NLPs that refine a candidate on more segments: built in "
        f"{time.perf_counter() - t0:.1f} s"
    )
    for case, liquid in CASES.items():
        pend = pipeline.pendulum_of(liquid)
        print(f"\n{case}: omega {pend.omega:.3f} rad/s, period {pend.period:.3f} s")
        print(
            "| method | motion [s] | / none | residual [deg] | / none | peak sway [deg] | "
            "min clearance [mm] | plan [s] |"
        )
        print("|---|---|---|---|---|---|---|---|")
        base = None
        for name, sup in METHODS:
            t0 = time.perf_counter()
            try:
                res = pipeline.plan(spec(liquid, sup))
            except pipeline.PlannerError as e:
                print(f"| {name} | failed: {e.code}: {e.message} |||||||")
                continue
            took = time.perf_counter() - t0
            m = res.metrics
            base = base or m
            sway = simulate(res.times, res.container_positions, pend)
            histories[(case, name)] = sway
            print(
                f"| {name} | {m.motion_time:.3f} | {m.motion_time / base.motion_time:.2f} | "
                f"{m.residual_sway_deg:.4f} | "
                f"{m.residual_sway_deg / base.residual_sway_deg:.5f} | {m.max_sway_deg:.2f} | "
                f"{m.min_clearance * 1000:.1f} | {took:.1f} |"
            )
    plot(histories)
    warm_solves()
    shaped_retimings()


def warm_solves() -> None:
    """The NLP with the pendulum inside, warm-started as method "nlp" does it: the fastest plain
    solution on the request's 6 segments, refined to 10 and solved plain again. Its solve is
    compared, as a ratio in the same run, with that plain solve on 6 segments from its guess
    (target for the warm-started solve: 2 s on a 2-core machine)."""
    n = defaults.SWAY_SEGMENTS
    robot = robots.get("pa10")
    # the robot's segment count, as the pipeline's first step resolves it for a plan
    base = replace(spec(Pendulum(0.2), Suppression("nlp")), segments=robot.default_segments)
    lim = pipeline.limits_of(robot, base)
    q0, qf = pipeline.endpoints(robot, base, lim)
    prob = nlp.Problem(q0, qf, base.obstacles, lim)
    six = pipeline.solve_nlp(robot, q0, qf, base, lim, deadline=math.inf)[0].solution
    t0 = time.perf_counter()
    warm = pipeline.sway_warm_start(robot, prob, six.trajectory, n)
    t_warm = time.perf_counter() - t0
    t0 = time.perf_counter()
    built = nlp.BuiltNLP(robot, nlp.Shape("pa10", n, 1, sway=True))
    build = time.perf_counter() - t0
    print(
        f"\nthe NLP with the pendulum inside ({n} segments, {built.n_x} variables, "
        f"{built.n_g} constraints, build {build:.1f} s), warm-started from the plain solution "
        f"({warm.duration:.3f} s; bringing the 6-segment one there took {t_warm:.2f} s); "
        f"baseline: the plain 6-segment solve from its guess, "
        f"{six.stats.solve_time:.2f} s, {six.stats.iterations} iterations"
    )
    print(
        f"| case | warm-started solve, median of {N_WARM} [s] | / plain solve | iterations | "
        "motion [s] |"
    )
    print("|---|---|---|---|---|")
    for case, liquid in CASES.items():
        pend = pipeline.pendulum_of(liquid)
        model = pipeline.sway_model(spec(liquid, Suppression("nlp")), pend)
        sway = replace(prob, sway=model)
        sols = [built.solve(sway, warm) for _ in range(N_WARM)]
        med = statistics.median(x.stats.solve_time for x in sols)
        print(
            f"| {case} | {med:.2f} | {med / six.stats.solve_time:.2f} | "
            f"{sols[0].stats.iterations} | {sols[0].trajectory.duration:.3f} |"
        )


def shaped_retimings() -> None:
    """The two re-timings of post-shaping on the same NLP motion, each on its own: the NLP of
    planner.shapetime against the fixed-point iteration (the baseline, as a ratio in the same
    run). The planner keeps the faster verified one whose residual is within 1.25 x that of the
    NLP motion shaped as it is."""
    print(
        "\npost-shaping repairs of the same NLP motion (with the post), each verified on the "
        "1 ms grid; NLP = planner.shapetime, iteration = the fixed-point re-timing"
    )
    print(
        "| case | shaper | as shaped: residual [deg] | NLP: motion [s] / residual [deg] / "
        "time [s] | iteration: motion [s] / residual [deg] / time [s] | NLP / iteration (motion) |"
    )
    print("|---|---|---|---|---|---|")
    for case, liquid in CASES.items():
        robot, pend = robots.get("pa10"), pipeline.pendulum_of(liquid)
        base = replace(spec(liquid, Suppression("shape")), segments=robot.default_segments)
        lim = pipeline.limits_of(robot, base)
        q0, qf = pipeline.endpoints(robot, base, lim)
        traj = pipeline.solve_nlp(robot, q0, qf, base, lim, math.inf)[0].solution.trajectory
        dt, _ = pipeline.fine_dt(base.sample_period)
        original = verify.Samples.of_spline(traj.on_grid(base.sample_period), dt)
        for name in ("zv", "zvd", "ei"):
            s = spec(liquid, Suppression("shape", shaper=name, rotation_shaper=name))
            trans, rot = pipeline.shapers_for(robot, s, pend, original)
            shaped = pipeline.post_shape(robot, original, s, dt, trans, rot)
            report = verify.check(robot, shaped, s.obstacles, lim, floor=s.floor)
            need = pipeline.uniform_need(report)
            as_shaped = pipeline.sway_of(robot, shaped.q, dt, pend).residual_deg
            t0 = time.perf_counter()
            timed, _ = pipeline.timed_for_shaping(
                robot, traj, s, lim, pend, dt, trans, rot, need, math.inf, math.inf
            )
            t_nlp = time.perf_counter() - t0
            window = int(math.ceil(max(trans.duration, rot.duration) / dt))
            t0 = time.perf_counter()
            fixed = pipeline.retime_for_shaping(
                robot, traj, s, lim, pend, dt, trans, rot, window, math.inf
            )
            t_fixed = time.perf_counter() - t0
            a = (
                "failed"
                if timed is None
                else f"{timed[0].times[-1]:.3f} / {timed[3].residual_deg:.3f}"
            )
            b = (
                "failed"
                if fixed is None
                else f"{fixed[0].times[-1]:.3f} / {fixed[4].residual_deg:.3f}"
            )
            ratio = (
                f"{timed[0].times[-1] / fixed[0].times[-1]:.3f}"
                if timed is not None and fixed is not None
                else ""
            )
            print(
                f"| {case} | {name} | {as_shaped:.3f} | {a} / {t_nlp:.2f} | {b} / {t_fixed:.2f} "
                f"| {ratio} |"
            )


def plot(histories) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    for case in CASES:
        fig, ax = plt.subplots(figsize=(8, 4))
        for (c, name), sway in histories.items():
            if c == case:
                ax.plot(sway.times, np.degrees(sway.angles), label=name)
        ax.set(xlabel="t [s]", ylabel="sway [deg]", title=case, yscale="log", ylim=(1e-4, 90))
        ax.legend()
        fig.tight_layout()
        slug = "container" if "container" in case else "pendulum"
        fig.savefig(OUT / f"methods_{slug}.png", dpi=120)
        plt.close(fig)
    print(f"\nsway histories: {OUT}/methods_pendulum.png, {OUT}/methods_container.png")


if __name__ == "__main__":
    main()
