"""The rim rule: a motion whose wave at the wall would reach the rim less the spill margin is
planned again gentler, or refused."""

from __future__ import annotations

import math
import time
from dataclasses import replace

from planner import (
    defaults,
    slosh,
)
from planner.errors import (
    DeadlineExceeded,
    SolverFailed,
    VerificationFailed,
    WouldSpill,
)
from planner.notes import Note
from planner.pendulum import Pendulum
from planner.pipeline.checks import Candidate, Context, liquid_check, slowed
from planner.pipeline.method_nlp import requested_sway, sway_bound
from planner.pipeline.tilting import run_tilted
from planner.spec import (
    PlanSpec,
)


def _gentler(spec: PlanSpec, pend: Pendulum, candidates, slow: float, sway_scale: float):
    """The request and NLP candidates of a run that raises a lower wave: each candidate's
    motion ``slow`` times slower (accelerations 1 / slow^2: what "shape", "dp" and "none"
    start from), and "nlp"'s bound on the sway in transit scaled by ``sway_scale``."""
    cands = slowed(candidates, slow)
    if spec.suppression.method == "nlp":
        bound = math.degrees(sway_bound(spec, pend) * sway_scale)
        spec = replace(spec, suppression=replace(spec.suppression, max_sway_deg=bound))
    return spec, cands


def _rim_bound(spec: PlanSpec, pend: Pendulum) -> float | None:
    """The "nlp" sway bound [rad] when the rim rule, not the request or the default, sets it."""
    if spec.suppression.method != "nlp" or not isinstance(spec.liquid, slosh.Container):
        return None
    bound = sway_bound(spec, pend)
    return bound if bound < requested_sway(spec) else None


def keep_in(ctx: Context, candidates: list[Candidate]):
    """run_method, then the rim rule: a motion whose wave would reach the rim less the spill
    margin is planned again gentler (the linear model's wave scales with the accelerations, so
    the NLP motion is slowed by 1.05 sqrt(wave / allowed) and "nlp"'s sway bound lowered by
    1.05 wave / allowed), at most SPILL_ATTEMPTS times. Returns (outcome, spill report or None,
    notes); raises WouldSpill when no verified motion keeps the liquid in."""
    robot, spec, pend, dt, deadline = ctx.robot, ctx.spec, ctx.pend, ctx.dt, ctx.deadline
    try:
        outcome, notes = run_tilted(ctx, candidates)
    except VerificationFailed as e:
        rim = _rim_bound(spec, pend)
        if rim is None:
            raise
        raise WouldSpill(
            f"nlp: no verified motion holds the sway to {math.degrees(rim):.2f} deg, which keeps "
            f"the wave {spec.spill_margin * 1000:.1f} mm below the rim ({e})"
        ) from None
    report = liquid_check(robot, outcome.final.q, dt, spec, outcome.sway)
    slow, scale = 1.0, 1.0
    for attempt in range(defaults.SPILL_ATTEMPTS + 1):
        if report is None or report.ok:
            return outcome, report, notes
        if attempt == defaults.SPILL_ATTEMPTS:
            break
        if time.perf_counter() > deadline:
            raise WouldSpill(f"{report.message()}; no gentler motion within the deadline")
        ratio = report.worst / report.allowed
        slow *= 1.05 * math.sqrt(ratio)
        scale /= 1.05 * ratio
        how = (
            f"with the sway bound scaled by {scale:.2f}"
            if spec.suppression.method == "nlp"
            else f"from the NLP motion {slow:.2f} x slower"
        )
        notes.append(Note("spill_replanned", f"spill: {report.message()}; planned again {how}"))
        gentle_spec, cands = _gentler(spec, pend, candidates, slow, scale)
        try:
            outcome, more = run_tilted(replace(ctx, spec=gentle_spec), cands)
            notes += more
        except (VerificationFailed, SolverFailed, DeadlineExceeded) as e:
            raise WouldSpill(f"{report.message()}; a gentler motion failed: {e}") from None
        report = liquid_check(robot, outcome.final.q, dt, spec, outcome.sway)
    raise WouldSpill(f"{report.message()}, after {defaults.SPILL_ATTEMPTS} gentler plans")
