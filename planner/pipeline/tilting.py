"""Tilting compensation of a method's verified motion (seed 001 sec. 3.2), re-planned slower
when the tilt breaks a joint limit."""

from __future__ import annotations

import math
import time

import numpy as np

from planner import (
    defaults,
    tilt,
)
from planner.errors import (
    DeadlineExceeded,
    VerificationFailed,
)
from planner.pendulum import Pendulum
from planner.pipeline.checks import dense_check, derivatives, geometric, slowed, uniform_need
from planner.pipeline.methods import run_method
from planner.spec import (
    PlanSpec,
)
from robots.base import Robot, UnreachableError


def tilted(robot: Robot, spec: PlanSpec, lim, pend: Pendulum, outcome, dt: float):
    """Tilting compensation of a method's verified motion (seed 001 sec. 3.2, planner/tilt.py):
    the same container path, its axis following the liquid's linear pendulum; mapped to joints
    by IK on the motion's branch and verified on the dense grid against the commanded axes.
    The pivot's path is unchanged, so the simulated sway (in the world) is too. Returns (the
    tilted outcome, its dense report)."""
    cand, final, unshaped, _, notes, sway = outcome
    kin = robot.fk(final.q)
    axes = tilt.compensation_axes(final.times, kin.container_position, pend)
    try:
        q = robot.ik_path(
            kin.container_position, np.unwrap(kin.yaw), reference=final.q[0], axes=axes
        )
    except UnreachableError as e:
        raise VerificationFailed(f"tilt: the tilted path leaves the workspace: {e}") from None
    motion = derivatives(q, dt)
    report = dense_check(robot, motion, spec, lim, axes=axes)
    peak = math.degrees(float(np.arccos(np.clip(axes[:, 2], -1.0, 1.0)).max()))
    note = f"tilt: the container follows its liquid, up to {peak:.1f} deg off upright"
    return (cand, motion, unshaped, report, [*notes, note], sway), report


def run_tilted(robot, q0, qf, spec: PlanSpec, lim, pend, candidates, dt, deadline):
    """run_method, then the tilting compensation when the request asks for it. A tilt makes
    the wrist follow the liquid, whose joint jerk may pass the limits: then the method runs
    again on the NLP motion slowed by 1.02 x the uniform stretch that would hold them (the
    tilt's jerk falls about as the cube of the slow-down, bench/tilt.py), by at most
    TILT_MAX_SLOWDOWN a time and at most TILT_ATTEMPTS times. Returns (outcome, notes)."""
    outcome = run_method(robot, q0, qf, spec, lim, pend, candidates, dt, deadline)
    if not spec.suppression.tilt:
        return outcome, []
    slow, notes = 1.0, []
    for attempt in range(defaults.TILT_ATTEMPTS + 1):
        result, report = tilted(robot, spec, lim, pend, outcome, dt)
        if report.ok:
            return result, notes
        if time.perf_counter() > deadline:
            raise DeadlineExceeded(
                f"tilt: no tilted motion passed the dense check within the {spec.deadline:.1f} s "
                f"deadline ({'; '.join(report.failures)})"
            )
        if (
            attempt == defaults.TILT_ATTEMPTS
            or geometric(report.failures)
            or spec.suppression.method == "nlp"  # its timing is its own: a slower NLP
            # motion does not slow it
        ):
            break
        slow *= min(max(1.02 * uniform_need(report), 1.05), defaults.TILT_MAX_SLOWDOWN)
        notes.append(
            f"tilt: {'; '.join(report.failures)}; planned again from the NLP motion "
            f"{slow:.2f} x slower"
        )
        outcome = run_method(robot, q0, qf, spec, lim, pend, slowed(candidates, slow), dt, deadline)
    raise VerificationFailed(
        f"tilt: no tilted motion passed the dense check ({'; '.join(report.failures)})"
    )
