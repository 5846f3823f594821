"""Build time per segment of the PA10's NLP on 4-10 segments (planner.nlp.affordable's
estimate), then memory and build time of one cached NLP per shape (the basis of
NLP_CACHE_SIZE), of the shaped re-timing NLPs (SHAPE_TIMING_CACHE_BYTES) and the DP models
(DP_MODEL_CACHE_SIZE).

Prints the resident-set growth of this process when each shape is built (and its peak during
the build, above the memory before it: what a build in flight holds), next to the NLP's own
estimate (``memory_estimate``, which the caches' byte bounds count): the NLP cache holds at
most NLP_CACHE_SIZE of them and NLP_CACHE_BYTES, in the server and in each guess worker; the
re-timing NLPs (with their warm variant, built here too; its own build time in the "warm s"
column) and the DP models are the server's. "quick s": the re-timing NLP built with its
functions not expanded, which a request solves while the expanded one is being built.

    python bench/nlp_memory.py
"""

from __future__ import annotations

import math
import os
import resource
import time

import robots
from planner import defaults, nlp, retime, shapetime, shaping


def rss_mb() -> float:
    return int(open("/proc/self/statm").read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 1e6


def peak_mb() -> float:
    """The largest resident set this process has had [MB] (Linux counts it in KiB)."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024 / 1e6


def build_rates() -> None:
    """The build time of the PA10's NLP against its segments: planner.nlp.affordable estimates
    a build from the slowest seconds per segment seen in its family."""
    robot = robots.get("pa10")
    print(f"{'obstacles':>9s} {'samples':>7s} " + " ".join(f"{n:>4d} seg" for n in (4, 6, 8, 10)))
    for n_obstacles in (1, 2):
        for coarse in (True, False):
            cells = []
            for n in (4, 6, 8, 10):
                shape = nlp.Shape("pa10", n, n_obstacles)
                shape = nlp.coarse(shape) if coarse else shape
                t0 = time.perf_counter()
                nlp.BuiltNLP(robot, shape)
                cells.append(f"{(time.perf_counter() - t0) / n:8.3f}")
            print(f"{n_obstacles:9d} {shape.samples_per_segment:7d} " + " ".join(cells))
    print("(build seconds per segment)")
    print()


def main() -> None:
    build_rates()
    cases = [
        ("pa10", nlp.Shape("pa10", 6, 0)),
        ("pa10", nlp.Shape("pa10", 6, 1)),
        ("pa10", nlp.coarse(nlp.Shape("pa10", 6, 1))),
        ("pa10", nlp.Shape("pa10", 6, 2)),
        ("pa10", nlp.Shape("pa10", defaults.SWAY_SEGMENTS, 1, sway=True)),
        ("ur5", nlp.Shape("ur5", 6, 1)),
        ("panda", nlp.Shape("panda", 6, 1)),
    ]
    print(
        f"{'robot':6s} {'segments':>8s} {'obstacles':>9s} {'samples':>7s} {'sway':>5s} "
        f"{'RSS +MB':>8s} {'estimate MB':>11s} {'ratio':>6s} {'build s':>8s} {'peak +MB':>8s}"
    )
    for name, shape in cases:
        robot = robots.get(name)
        before, t0 = rss_mb(), time.perf_counter()
        built, _ = nlp.get(robot, shape)
        grown, estimate = rss_mb() - before, built.memory_estimate / 1e6
        print(
            f"{name:6s} {shape.n_segments:8d} {shape.n_obstacles:9d} "
            f"{shape.samples_per_segment:7d} {str(shape.sway):>5s} {grown:8.0f} "
            f"{estimate:11.0f} {estimate / grown:6.2f} {time.perf_counter() - t0:8.1f} "
            f"{peak_mb() - before:8.0f}"
        )
    print(
        f"cache bound: {defaults.NLP_CACHE_SIZE} NLPs and {defaults.NLP_CACHE_BYTES / 1e6:.0f} MB "
        "(estimated) per process"
    )
    print()
    head = (
        f"{'RSS +MB':>8s} {'estimate MB':>11s} {'ratio':>6s} {'build s':>8s} {'warm s':>8s} "
        f"{'quick s':>8s}"
    )
    print(f"{'re-timing NLP':34s} {head}")
    robot = robots.get("pa10")
    for omega, steps in ((7.0, 175), (15.5, 150), (7.0, 300)):  # 0.2 m pendulum, seed cup
        zvd = shaping.design("zvd", omega, 0.0)
        h = shapetime.grid_step(math.pi / omega)
        (c_steps, _), (r_steps, _) = shapetime.taps(zvd, h), shapetime.taps(zvd, h)
        before, t0 = rss_mb(), time.perf_counter()
        built = shapetime.built(robot, 6, steps, c_steps, r_steps)
        t1 = time.perf_counter()
        built.build_warm()
        t2 = time.perf_counter()
        grown, estimate = rss_mb() - before, built.memory_estimate / 1e6
        # the quick build (functions not expanded) that a first request solves meanwhile
        shapetime.built(robot, 6, steps, c_steps, r_steps, expand=False)
        label = f"pa10 ZVD {omega:4.1f} rad/s, {steps} steps"
        print(
            f"{label:34s} {grown:8.0f} {estimate:11.0f} {estimate / grown:6.2f} "
            f"{t2 - t0:8.1f} {t2 - t1:8.1f} {time.perf_counter() - t2:8.2f}"
        )
    print(f"{'DP model (one per structure)':34s} {'RSS +MB':>8s} {'build [s]':>9s}")
    for band in (0, 2):
        before, t0 = rss_mb(), time.perf_counter()
        model = retime._model(robot, 6, 800, band, None)  # the cached step, mapped over 800
        label = f"pa10 6 segments, {band} band pendulums"
        print(f"{label:34s} {rss_mb() - before:8.0f} {time.perf_counter() - t0:9.2f}")
        del model
    print(
        f"cache bounds: {defaults.SHAPE_TIMING_CACHE_SIZE} re-timing NLPs and "
        f"{defaults.SHAPE_TIMING_CACHE_BYTES / 1e6:.0f} MB (estimated), "
        f"{defaults.DP_MODEL_CACHE_SIZE} DP models, in the server"
    )


if __name__ == "__main__":
    main()
