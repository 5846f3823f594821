"""plan(spec) -> PlanResult: the data flow of one plan, as its steps.

1. ``inputs.prepare``: robot, limits and slosh pendulum from the spec; start and goal to joints
   by IK; unreachable, in-collision or contradictory input refused with a clear error.
2. ``candidates.solve_nlp``: the NLP from several structured initial guesses; every IPOPT
   success verified on the dense grid. A near repeat of a solved plan (``planner.library``)
   is solved once from that plan instead (``candidates.warm_started``), and its suppression
   starts from what worked there.
3. ``rim.keep_in``: the suppression method on those candidates (``methods``: "shape" and "none"
   in ``method_shape``, "nlp" in ``method_nlp``, "dp" in ``method_dp``, "auto" trying them), the
   tilting compensation (``tilting``) and the rim rule, each re-planning gentler where its
   check fails; an unverified trajectory is never returned.
4. ``result.assemble``: the metrics from simulations of the nonlinear spherical pendulum on the
   final motion, and the result.
"""

from __future__ import annotations

import time
from dataclasses import replace

from planner import defaults, library, runtime
from planner.cancel import Cancel
from planner.errors import DeadlineExceeded, PlannerError
from planner.pipeline import candidates, inputs, methods, result, rim
from planner.pipeline.candidates import (
    build_refinement,
    reachable,
    refine_shapes,
    refined,
    resolve_with,
    solve_nlp,
    tightened,
)
from planner.pipeline.checks import Candidate, fine_dt, sway_of, uniform_need
from planner.pipeline.inputs import (
    check_clear,
    endpoints,
    limits_of,
    pendulum_of,
    resolve,
    robot_of,
    validate_limits,
)
from planner.pipeline.method_nlp import sway_bound, sway_model, sway_warm_start
from planner.pipeline.method_shape import (
    post_shape,
    retime_for_shaping,
    shapers_for,
    timed_for_shaping,
)
from planner.pipeline.methods import refines, warm_up
from planner.runtime import Runtime
from planner.spec import PlanResult, PlanSpec


def plan(
    spec: PlanSpec,
    rt: Runtime | None = None,
    cancel: Cancel | None = None,
    deadline: float | None = None,
) -> PlanResult:
    """Plan, suppress, verify: a trajectory is returned only after every check passed. ``rt``:
    the build caches and worker pool to use (the service's; default: this process's);
    ``cancel``: a flag whose setting stops the plan's NLP solves (in the workers too) at their
    next iteration, and the plan with DeadlineExceeded; ``deadline``: the time.perf_counter()
    by which its work must end (a server's, counted from the request's arrival, so that
    queueing counts against it; default: ``spec.deadline`` seconds from now)."""
    t_begin = time.perf_counter()
    deadline = t_begin + spec.deadline if deadline is None else deadline
    if t_begin >= deadline:  # queued past its deadline: nothing is started
        raise DeadlineExceeded(
            f"no time was left of the {spec.deadline:.1f} s deadline when the plan began (it "
            "counts from the request's arrival: waiting for a turn counts too); send a longer "
            f"deadline (at most {defaults.MAX_DEADLINE:.0f} s) or try again"
        )
    candidates.given_up(cancel)
    p = inputs.prepare(spec, deadline, rt or runtime.default(), cancel)
    ctx = p.context
    t_ik = time.perf_counter()
    head = (ctx.robot, ctx.q0, ctx.qf, ctx.spec, ctx.lim)
    try:
        # the request's own segments (None: left to the planner, which may solve on more), so
        # that a request that sets them never warm-starts from a plan on other segments
        kept_as = library.key(ctx.robot, replace(ctx.spec, segments=spec.segments))
        nearby = ctx.rt.library.near(kept_as, ctx.q0, ctx.qf)
        cands = (
            []
            if nearby is None
            else candidates.warm_started(*head, nearby, deadline, ctx.rt, ctx.cancel)
        )
        left = spec.segments is None  # to the planner: the robot's default in ctx.spec
        if not cands:
            more = tuple(m for m in defaults.MORE_SEGMENTS if m > ctx.spec.segments) if left else ()
            cands = candidates.solve_nlp(*head, deadline, ctx.rt, ctx.cancel, more)
        if left and methods.refines(spec.suppression.method):
            cands = candidates.refined(*head, cands, t_ik, deadline, ctx.rt, ctx.cancel)
        t_nlp = time.perf_counter()
        outcome, wave, notes = rim.keep_in(ctx, cands)
    except PlannerError:
        candidates.given_up(cancel)  # a stopped solve fails: the plan says why it stopped
        raise
    marks = (t_begin, t_ik, t_nlp, time.perf_counter())
    out = result.assemble(p, outcome, wave, notes, marks)
    kept = outcome.plain or outcome.candidate  # "nlp": the plain candidate it started from
    if any(kept.solution is c.solution for c in cands):  # not a slowed one
        time_s = out.metrics.motion_time
        candidates.remember(
            *head,
            kept,
            outcome.retiming,
            time_s,
            ctx.rt,
            outcome.sway_start,
            key=kept_as,
            dp=outcome.dp_start,
        )
    return out


# the steps that tests and bench scripts call on their own
__all__ = [
    "build_refinement",
    "Candidate",
    "PlannerError",
    "check_clear",
    "endpoints",
    "fine_dt",
    "limits_of",
    "pendulum_of",
    "plan",
    "post_shape",
    "reachable",
    "refines",
    "refine_shapes",
    "refined",
    "resolve",
    "resolve_with",
    "retime_for_shaping",
    "robot_of",
    "shapers_for",
    "solve_nlp",
    "sway_bound",
    "sway_model",
    "sway_of",
    "sway_warm_start",
    "tightened",
    "timed_for_shaping",
    "uniform_need",
    "validate_limits",
    "warm_up",
]
