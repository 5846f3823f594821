"""Tilting compensation of a method's verified motion (seed 001 sec. 3.2), re-planned slower
when the tilt breaks a joint limit."""

from __future__ import annotations

import math
import time
from dataclasses import replace

import numpy as np

from planner import (
    defaults,
    tilt,
    verify,
)
from planner.errors import (
    DeadlineExceeded,
    VerificationFailed,
)
from planner.notes import Note
from planner.pipeline.checks import (
    Candidate,
    Context,
    Outcome,
    dense_check,
    derivatives,
    geometric,
    slowed,
    uniform_need,
)
from planner.pipeline.methods import own_timing, run_method
from robots.base import UnreachableError


def tilted(ctx: Context, outcome: Outcome) -> tuple[Outcome, verify.Report]:
    """Tilting compensation of a method's verified motion (seed 001 sec. 3.2, planner/tilt.py):
    the same container path, its axis following the liquid's linear pendulum; mapped to joints
    by IK on the motion's branch and verified on the dense grid against the commanded axes.
    The pivot's path is unchanged, so the simulated sway (in the world) is too. Returns (the
    tilted outcome, its dense report)."""
    robot, spec, dt = ctx.robot, ctx.spec, ctx.dt
    final = outcome.final
    kin = robot.fk(final.q)
    axes = tilt.compensation_axes(final.times, kin.container_position, ctx.pend)
    try:
        q = robot.ik_path(
            kin.container_position, np.unwrap(kin.yaw), reference=final.q[0], axes=axes
        )
    except UnreachableError as e:
        raise VerificationFailed(f"tilt: the tilted path leaves the workspace: {e}") from None
    motion = derivatives(q, dt)
    report = dense_check(robot, motion, spec, ctx.lim, axes=axes)
    peak = math.degrees(float(np.arccos(np.clip(axes[:, 2], -1.0, 1.0)).max()))
    note = Note("tilt", f"tilt: the container follows its liquid, up to {peak:.1f} deg off upright")
    return replace(outcome, final=motion, report=report, notes=(*outcome.notes, note)), report


def run_tilted(ctx: Context, candidates: list[Candidate]) -> tuple[Outcome, list[str]]:
    """run_method, then the tilting compensation when the request asks for it. A tilt makes
    the wrist follow the liquid, whose joint jerk may pass the limits: then the method runs
    again on the NLP motion slowed by 1.02 x the uniform stretch that would hold them (the
    tilt's jerk falls about as the cube of the slow-down, bench/tilt.py), by at most
    TILT_MAX_SLOWDOWN a time and at most TILT_ATTEMPTS times. Returns (outcome, notes)."""
    spec = ctx.spec
    outcome = run_method(ctx, candidates)
    if not spec.suppression.tilt:
        return outcome, []
    slow, notes = 1.0, []
    for attempt in range(defaults.TILT_ATTEMPTS + 1):
        result, report = tilted(ctx, outcome)
        if report.ok:
            return result, notes
        if time.perf_counter() > ctx.deadline:
            raise DeadlineExceeded(
                f"tilt: no tilted motion passed the dense check within the {spec.deadline:.1f} s "
                f"deadline ({'; '.join(report.failures)})"
            )
        if (
            attempt == defaults.TILT_ATTEMPTS
            or geometric(report)
            or own_timing(spec.suppression.method)  # a slower NLP motion does not slow it
        ):
            break
        slow *= min(max(1.02 * uniform_need(report), 1.05), defaults.TILT_MAX_SLOWDOWN)
        text = f"tilt: planned again from the NLP motion {slow:.2f} x slower"
        notes.append(Note("tilt_replanned", text, report.faults))
        outcome = run_method(ctx, slowed(candidates, slow))
    raise VerificationFailed(
        f"tilt: no tilted motion passed the dense check ({'; '.join(report.failures)})"
    )
