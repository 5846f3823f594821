"""The suppression methods on the NLP candidates: the request's method, or "auto", which tries
several and keeps the fastest calm one over the frequency band."""

from __future__ import annotations

import math
import time
from dataclasses import replace

from planner import (
    defaults,
)
from planner.errors import (
    DeadlineExceeded,
    SolverFailed,
    VerificationFailed,
)
from planner.pendulum import Pendulum
from planner.pipeline.checks import band_sways, motion_band, sway_of, vertical_acceleration
from planner.pipeline.method_dp import retime_and_verify
from planner.pipeline.method_nlp import sway_and_verify
from planner.pipeline.method_shape import suppress_and_verify
from planner.spec import (
    PlanSpec,
)
from robots.base import Robot


def run_method(robot, q0, qf, spec: PlanSpec, lim, pend, candidates, dt, deadline):
    """The request's suppression method on the NLP candidates (the first SHAPED_CANDIDATES for
    "shape", whose post-shaping may favour a slower local optimum; the fastest otherwise); the
    fastest verified outcome: (NLP solution, final motion, unshaped motion, dense report, notes,
    the final motion's simulated sway)."""
    outcome, errors = None, []
    method = spec.suppression.method
    if method == "auto":
        return run_auto(robot, q0, qf, spec, lim, pend, candidates, dt, deadline)
    for cand in candidates[: defaults.SHAPED_CANDIDATES if method == "shape" else 1]:
        if outcome is not None and time.perf_counter() > deadline:
            break
        try:
            if method == "dp":
                result = retime_and_verify(robot, spec, lim, pend, cand, dt, deadline)
            elif method == "nlp":
                result = sway_and_verify(robot, q0, qf, spec, lim, pend, cand, dt, deadline)
            else:
                result = suppress_and_verify(robot, q0, qf, spec, lim, pend, cand, dt, deadline)
        except (VerificationFailed, SolverFailed) as e:
            errors.append(f"{cand.name}: {e}")
            continue
        except DeadlineExceeded as e:  # a verified motion of an earlier candidate still counts
            errors.append(f"{cand.name}: {e}")
            break
        if outcome is None or result[1].times[-1] < outcome[1].times[-1]:
            outcome = result
    if outcome is None:
        if time.perf_counter() > deadline:  # a solve stopped there: out of time, not infeasible
            raise DeadlineExceeded(
                f"no verified trajectory within the {spec.deadline:.1f} s deadline "
                f"({'; '.join(errors)})"
            )
        raise VerificationFailed("; ".join(errors))
    if outcome[5] is None:  # "nlp" and "dp" simulated their final motion already
        outcome = (*outcome[:5], sway_of(robot, outcome[1].q, dt, pend))
    return outcome


def worst_over_band(robot: Robot, spec: PlanSpec, pend: Pendulum, outcome, dt: float) -> float:
    """The largest simulated residual [rad] of a verified outcome at the nominal frequency and
    at the two ends of its band (planner.band)."""
    final, sway = outcome[1], outcome[5]
    z = robot.fk(final.q).container_position[:, 2]
    b = motion_band(spec, pend, vertical_acceleration(z, dt))
    ends = band_sways(robot, final.q, dt, pend, (b.low, b.high))
    return max(sway.residual, *(h.residual for h in ends))


def run_auto(robot, q0, qf, spec: PlanSpec, lim, pend, candidates, dt, deadline):
    """Method "auto": AUTO_METHODS in turn on the same NLP candidates, as long as the deadline
    leaves time (each runs against it; a verified motion in hand is kept). The fastest motion
    whose worst residual over the band (the nominal frequency and the band's two ends) is
    within the residual tolerance wins; if none is, the one with the lowest worst residual.
    The outcome's candidate names the method, and a note says what each gave."""
    tol = math.radians(spec.suppression.residual_tolerance_deg)
    found, tried = [], []
    for method in defaults.AUTO_METHODS:
        if found and time.perf_counter() > deadline:
            tried.append(f"{method}: not tried (deadline)")
            continue
        sub = replace(spec, suppression=replace(spec.suppression, method=method))
        try:
            out = run_method(robot, q0, qf, sub, lim, pend, candidates, dt, deadline)
        except (VerificationFailed, SolverFailed, DeadlineExceeded) as e:
            tried.append(f"{method}: {getattr(e, 'code', type(e).__name__)}")
            continue
        worst = worst_over_band(robot, spec, pend, out, dt)
        found.append((method, out, worst))
        tried.append(
            f"{method}: {out[1].times[-1]:.3f} s, worst residual over the band "
            f"{math.degrees(worst):.3f} deg"
        )
    if not found:
        raise VerificationFailed(
            "auto: no method gave a verified motion (" + "; ".join(tried) + ")"
        )
    calm = [f for f in found if f[2] <= tol]
    method, out, worst = (
        min(calm, key=lambda f: f[1][1].times[-1]) if calm else min(found, key=lambda f: f[2])
    )
    why = "the fastest within" if calm else "none within; the calmest over the band, against"
    note = (
        f"auto: {method} won ({why} the {math.degrees(tol):.3f} deg residual tolerance; "
        + "; ".join(tried)
        + ")"
    )
    cand = replace(out[0], method=method)
    return (cand, out[1], out[2], out[3], [*out[4], note], out[5])
