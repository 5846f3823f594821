"""Suppression method "dp": the NLP's path re-timed by dynamic programming so that the pendulum
ends at rest (seed 002)."""

from __future__ import annotations

import math
import time

import numpy as np

from planner import (
    band,
    defaults,
    library,
    retime,
    verify,
)
from planner.errors import (
    DeadlineExceeded,
    VerificationFailed,
)
from planner.notes import Note
from planner.pipeline.checks import Candidate, Context, Outcome, dense_check, sway_of
from planner.pipeline.method_nlp import band_allowance
from planner.runtime import Runtime
from robots.base import Robot


def warm(robot: Robot, n_obstacles: int, rt: Runtime) -> None:
    """Build the DP step a default "dp" request re-times with (the obstacles do not enter it)."""
    retime.prepare(robot, robot.default_segments, 0, rt)


def retime_and_verify(ctx: Context, cand: Candidate) -> Outcome:
    """Method "dp" (seed 002): re-time the NLP's path so that the pendulum ends at rest. The
    horizon grows from the NLP's duration in quarter periods; the first re-timing whose joint
    motion passes the dense check and whose simulated residual is within the tolerance wins.
    A near repeat first tries the horizon that won on the nearby plan, from its inputs."""
    robot, _, _, spec, lim, pend, dt, deadline = ctx.parts
    traj = cand.solution.trajectory
    original = verify.Samples.of_spline(traj.on_grid(spec.sample_period), dt)
    tol = math.radians(spec.suppression.residual_tolerance_deg)
    step = max(pend.period / 4, spec.sample_period)
    tried = []
    asked, ends, band_tol = spec.suppression.omega_range, (), math.inf
    if asked is not None:  # calm over the request's band: pendulums at its ends in the penalty
        ends = tuple(band.detuned(pend, w) for w in asked)
        band_tol = defaults.SWAY_MODEL_FRACTION * band_allowance(robot, original, dt, pend, tol)
    ladder = [
        math.ceil((traj.duration + k * step) / spec.sample_period - 1e-9) * spec.sample_period
        for k in range(1, (2 if ends else 1) * defaults.DP_HORIZONS + 1)
    ]
    prior = cand.dp if cand.dp is not None and cand.dp.horizon > traj.duration else None
    starts = [(prior.horizon, prior.inputs)] if prior is not None else []
    starts += [(h, None) for h in ladder if prior is None or abs(h - prior.horizon) > 1e-9]
    for horizon, inputs in starts:
        if time.perf_counter() > deadline:
            raise DeadlineExceeded(
                f"dp: no re-timing passed within the {spec.deadline:.1f} s deadline "
                f"({'; '.join(tried) or 'none tried'})"
            )
        ret = retime.retime(
            robot,
            traj,
            pend,
            horizon,
            velocity=lim.velocity,
            jerk=lim.jerk,
            deadline=deadline,
            band=ends,
            band_tolerance=band_tol,
            rt=ctx.rt,
            start=inputs,
        )
        if ret.terminal_sway > tol:
            tried.append(
                f"{horizon:.2f} s: model residual {math.degrees(ret.terminal_sway):.3f} deg"
            )
            continue
        if any(b > 2.0 * band_tol for b in ret.band_sway):
            tried.append(
                f"{horizon:.2f} s: model residual at the band's ends "
                + ", ".join(f"{math.degrees(b):.3f}" for b in ret.band_sway)
                + " deg"
            )
            continue
        q, qd, qdd, qddd = retime.joint_samples(traj, ret, dt)
        final = verify.Samples(dt * np.arange(q.shape[0]), q, qd, qdd, qddd)
        report = dense_check(robot, final, spec, lim)
        if report.failures:
            tried.append(f"{horizon:.2f} s: {report.failures[0]}")
            continue
        sway = sway_of(robot, q, dt, pend)
        if sway.residual > tol:
            tried.append(
                f"{horizon:.2f} s: simulated residual {math.degrees(sway.residual):.3f} deg"
            )
            continue
        did = f"dp: re-timed over {horizon:.2f} s in {ret.iterations} iterations"
        if inputs is not None:
            did += " (from a nearby plan's re-timing)"
        notes = [*cand.notes, Note("method", did)]
        if ends:
            calm = (
                f"dp: calm over {asked[0]:.2f}-{asked[1]:.2f} rad/s (model residual at its ends "
                + ", ".join(f"{math.degrees(b):.3f}" for b in ret.band_sway)
                + " deg)"
            )
            notes.append(Note("robust_band", calm))
        kept = library.DPStart(horizon, ret.inputs)
        return Outcome(cand, final, original, report, tuple(notes), sway, dp_start=kept)
    raise VerificationFailed(
        "dp: no re-timing of the NLP path met the limits and the residual tolerance "
        f"({'; '.join(tried)})"
    )
