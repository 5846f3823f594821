"""The suppression methods on the NLP candidates: a registry of the methods, each with one
signature, and "auto", which tries several and keeps the fastest calm one over the band."""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, replace

from planner import defaults, nlp
from planner.errors import DeadlineExceeded, SolverFailed, VerificationFailed
from planner.notes import Note
from planner.pipeline import method_dp, method_nlp, method_shape
from planner.pipeline.candidates import given_up, refine_shapes
from planner.pipeline.checks import (
    Candidate,
    Context,
    Outcome,
    band_sways,
    motion_band,
    sway_of,
    vertical_acceleration,
)
from planner.runtime import Runtime
from planner.spec import METHODS
from robots.base import Robot

# the plan's context and one NLP candidate -> its verified outcome; raises VerificationFailed,
# SolverFailed or DeadlineExceeded
Suppress = Callable[[Context, Candidate], Outcome]


@dataclass(frozen=True)
class Method:
    """A suppression method: its function, and on how many of the NLP candidates (fastest
    first) it runs (the fastest verified final motion wins); ``own_timing``: it times its motion
    itself, so a slower NLP motion does not slow it (and its knots are its NLP's own)."""

    name: str
    suppress: Suppress
    candidates: int = 1
    own_timing: bool = False
    # on how many more candidates it runs, one after the other, while none has verified
    fallbacks: int = 0
    # (robot, n_obstacles, runtime): builds what a default request needs beyond the
    # trajectory NLPs of the default shape (a server's warm-up calls it)
    warm: Callable[[Robot, int, Runtime], None] | None = None
    # whether its candidates are refined on more segments (candidates.refined) when
    # the request leaves its segments to the planner
    refines: bool = False


# "shape" runs on several candidates: post-shaping may favour a slower local optimum
REGISTRY: dict[str, Method] = {
    # only "none" refines: on the first 25 random scenes of bench/scenes.py (2026-12-25)
    # method "shape" returned the same motions with the refinement, their median plan time
    # 6.3 s against 4.1 s the day before (a shaped refined motion was slower or much less
    # calm: the reference pendulum with ZVD 3.65 s / 0.62 deg instead of 3.68 s / 0.144 deg)
    "none": Method("none", method_shape.suppress_and_verify, refines=True),
    "shape": Method("shape", method_shape.suppress_and_verify, defaults.SHAPED_CANDIDATES),
    # "nlp" from the next candidate when its pendulum NLP fails from one: measured on 20 near
    # repeats of the 0.2 m pendulum case solved from their guesses (bench/latency.py plan 20
    # nlp), 2 failed from the first candidate, their pendulum NLPs stalled
    # nor "nlp" and "dp": from the refined candidate of the reference case (bench/methods.py,
    # 2026-12-25) their motions were slower (pendulum: nlp 3.26 s instead of 3.15 s, dp 4.04 s
    # instead of 3.56 s)
    "nlp": Method(
        "nlp",
        method_nlp.sway_and_verify,
        own_timing=True,
        warm=method_nlp.warm,
        fallbacks=defaults.SWAY_FALLBACK_CANDIDATES,
    ),
    "dp": Method("dp", method_dp.retime_and_verify, warm=method_dp.warm),
}


def warm_up(robot: Robot, n_obstacles: int, rt: Runtime) -> None:
    """Build in ``rt``'s caches of this process what a default request of every method needs
    for a scene of ``n_obstacles``, beyond the trajectory NLPs of the default shape."""
    for shape in refine_shapes(robot, n_obstacles):  # see candidates.refined
        nlp.get(robot, shape, rt)
    for method in REGISTRY.values():
        if method.warm is not None:
            method.warm(robot, n_obstacles, rt)


def refines(name: str) -> bool:
    """Whether method ``name`` plans from candidates refined on more segments (Method.refines;
    "auto" does not: none of its methods does)."""
    return name in REGISTRY and REGISTRY[name].refines


def own_timing(name: str) -> bool:
    """Whether method ``name`` times its motion itself ("auto" does not: its methods do)."""
    return name in REGISTRY and REGISTRY[name].own_timing


# the API's names (planner.spec.METHODS): the registry's and "auto"
assert set(METHODS) == {*REGISTRY, "auto"}, "planner.spec.METHODS and the registry disagree"


def run_method(ctx: Context, candidates: list[Candidate]) -> Outcome:
    """The request's suppression method on the NLP candidates; the fastest verified outcome,
    its sway simulated."""
    spec, deadline = ctx.spec, ctx.deadline
    if spec.suppression.method == "auto":
        return run_auto(ctx, candidates)
    method = REGISTRY[spec.suppression.method]
    results, errors, resorts = [], [], []
    for i, cand in enumerate(candidates[: method.candidates + method.fallbacks]):
        given_up(ctx.cancel)
        if results and (time.perf_counter() > deadline or i >= method.candidates):
            break
        try:
            result = method.suppress(ctx, cand)
        except (VerificationFailed, SolverFailed) as e:
            errors.append(f"{cand.name}: {e}")
            resorts += [e.resort] if isinstance(e, method_shape.LastResort) else []
            continue
        except DeadlineExceeded as e:  # a verified motion of an earlier candidate still counts
            errors.append(f"{cand.name}: {e}")
            break
        results.append(result)
    outcome = min(results, key=lambda r: r.final.times[-1]) if results else None
    for resort in resorts if outcome is None else ():  # only when no candidate verified
        if time.perf_counter() > deadline:
            break
        outcome = resort()
        if outcome is not None:
            break
    if outcome is None:
        if time.perf_counter() > deadline:  # a solve stopped there: out of time, not infeasible
            raise DeadlineExceeded(
                f"no verified trajectory within the {spec.deadline:.1f} s deadline "
                f"({'; '.join(errors)})"
            )
        raise VerificationFailed("; ".join(errors))
    if outcome.sway is None:  # "nlp" and "dp" simulated their final motion already
        outcome = replace(outcome, sway=sway_of(ctx.robot, outcome.final.q, ctx.dt, ctx.pend))
    return outcome


def worst_over_band(ctx: Context, outcome: Outcome) -> float:
    """The largest simulated residual [rad] of a verified outcome at the nominal frequency and
    at the two ends of its band (planner.band)."""
    robot, spec, pend, dt = ctx.robot, ctx.spec, ctx.pend, ctx.dt
    q = outcome.final.q
    z = robot.fk(q).container_position[:, 2]
    b = motion_band(spec, pend, vertical_acceleration(z, dt))
    ends = band_sways(robot, q, dt, pend, (b.low, b.high))
    return max(outcome.sway.residual, *(h.residual for h in ends))


def run_auto(ctx: Context, candidates: list[Candidate]) -> Outcome:
    """Method "auto": AUTO_METHODS in turn on the same NLP candidates, as long as the deadline
    leaves time (each runs against it; a verified motion in hand is kept). The fastest motion
    whose worst residual over the band (the nominal frequency and the band's two ends) is
    within the residual tolerance wins; if none is, the one with the lowest worst residual.
    The outcome's candidate names the method, and a note says what each gave."""
    tol = math.radians(ctx.spec.suppression.residual_tolerance_deg)
    found, tried = [], []
    for name in defaults.AUTO_METHODS:
        if found and time.perf_counter() > ctx.deadline:
            tried.append(f"{name}: not tried (deadline)")
            continue
        try:
            out = run_method(ctx.with_method(name), candidates)
        except (VerificationFailed, SolverFailed, DeadlineExceeded) as e:
            tried.append(f"{name}: {getattr(e, 'code', type(e).__name__)}")
            continue
        worst = worst_over_band(ctx, out)
        found.append((name, out, worst))
        tried.append(
            f"{name}: {out.final.times[-1]:.3f} s, worst residual over the band "
            f"{math.degrees(worst):.3f} deg"
        )
    if not found:
        raise VerificationFailed(
            "auto: no method gave a verified motion (" + "; ".join(tried) + ")"
        )
    calm = [f for f in found if f[2] <= tol]
    name, out, _ = (
        min(calm, key=lambda f: f[1].final.times[-1]) if calm else min(found, key=lambda f: f[2])
    )
    why = "the fastest within" if calm else "none within; the calmest over the band, against"
    note = Note(
        "auto_choice",
        f"auto: {name} won ({why} the {math.degrees(tol):.3f} deg residual tolerance; "
        + "; ".join(tried)
        + ")",
    )
    # what every method did is kept for the near repeats (planner.library), not only the
    # winner's: each of them warm-starts there from its own (measured over HTTP on the
    # reference case with the seed cup: auto's near repeats 5.3-6.1 s when only shape's re-timing
    # was kept, its nlp solved from the plain motion each time)
    retiming = out.retiming or next((f[1].retiming for f in found if f[1].retiming), None)
    sway_start = out.sway_start or next((f[1].sway_start for f in found if f[1].sway_start), None)
    dp_start = out.dp_start or next((f[1].dp_start for f in found if f[1].dp_start), None)
    return replace(
        out,
        candidate=replace(out.candidate, method=name),
        notes=(*out.notes, note),
        retiming=retiming,
        sway_start=sway_start,
        dp_start=dp_start,
    )
