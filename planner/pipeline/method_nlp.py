"""Suppression method "nlp": the liquid's linear pendulum inside the NLP, its end state corrected
by the simulated nonlinear pendulum; optionally calm over a frequency band."""

from __future__ import annotations

import math
import time
from dataclasses import replace

import numpy as np

from planner import (
    band,
    defaults,
    library,
    nlp,
    slosh,
    spill,
    spline,
    tilt,
    verify,
)
from planner.errors import (
    DeadlineExceeded,
    VerificationFailed,
)
from planner.notes import Note
from planner.pendulum import Pendulum, simulate
from planner.pipeline.candidates import moved_knots, problem
from planner.pipeline.checks import (
    Candidate,
    Context,
    Outcome,
    band_sways,
    dense_check,
    sway_of,
)
from planner.runtime import Runtime
from planner.spec import (
    PlanSpec,
)
from robots.base import Robot


def sway_bound(spec: PlanSpec, pend: Pendulum) -> float:
    """The "nlp" bound on each horizontal sway component in transit [rad]: the request's (else
    SWAY_PEAK_DEG), and for a container at most the rim rule's (planner.spill.allowed_sway: the
    pendulum's wave keeps the spill margin below the rim), divided by sqrt 2 since both
    components together reach up to sqrt 2 times the bound."""
    bound = requested_sway(spec)
    if isinstance(spec.liquid, slosh.Container):
        rim = spill.allowed_sway(spec.liquid, spec.spill_margin) / math.sqrt(2)
        bound = min(bound, rim)
    return bound


def requested_sway(spec: PlanSpec) -> float:
    """The "nlp" sway bound [rad] the request asks for, else SWAY_PEAK_DEG (before the rim)."""
    requested = spec.suppression.max_sway_deg
    return math.radians(defaults.SWAY_PEAK_DEG if requested is None else requested)


def _sway_end_state(robot: Robot, traj: spline.SplineTrajectory, pend: Pendulum) -> np.ndarray:
    """[u_x, w_x, u_y, w_y] [m, m/s] of the simulated nonlinear pendulum at the end of ``traj``
    (u = L n_xy the bob's offset, w its velocity; the pivot rests there)."""
    n = max(math.ceil(traj.duration / defaults.SWAY_SIM_DT), 2)
    t = np.linspace(0.0, traj.duration, n + 1)
    h = t[1] - t[0]
    pos = robot.fk(traj.evaluate(t)[0]).container_position
    d = simulate(t, pos, pend, residual_window=2 * h).directions
    rate = (d[n + 1] - d[n - 1]) / (2 * h)
    return pend.length * np.array([d[n, 0], rate[0], d[n, 1], rate[1]])


def _at_rest_on_grid(traj: spline.SplineTrajectory, dt: float, k: int) -> verify.Samples:
    """``traj`` on the grid dt, at rest after its end up to a multiple of k samples (not
    stretched: a slower clock would move the pendulum's residual)."""
    n = math.ceil(traj.duration / (k * dt) - 1e-9) * k
    t = dt * np.arange(n + 1)
    return verify.Samples(t, *traj.evaluate(t))


def sway_model(spec: PlanSpec, pend: Pendulum, tilted: bool = False) -> nlp.SwayModel:
    """The pendulum of method "nlp" for a request, before any correction by the simulator.
    With the container's axis following it (``tilted``) the rim rule judges the sway relative
    to the container, so the sway itself is bounded only where the tilt saturates
    (TILT_COMPENSATION_MAX_DEG), unless the request bounds it (measured on the reference case
    with the seed cup: the 7.1 deg bound on each component of the upright NLP made the tilted
    motion 3.38 s instead of 3.22-3.26 s)."""
    tol = math.radians(spec.suppression.residual_tolerance_deg)
    bound = sway_bound(spec, pend)
    if tilted and spec.suppression.max_sway_deg is None:
        bound = math.radians(defaults.TILT_COMPENSATION_MAX_DEG) / math.sqrt(2)
    return nlp.SwayModel(
        pend.omega, pend.damping_ratio, pend.length, defaults.SWAY_MODEL_FRACTION * tol, bound
    )


def sway_warm_start(
    robot: Robot,
    prob: nlp.Problem,
    traj: spline.SplineTrajectory,
    n: int,
    deadline=math.inf,
    rt: Runtime | None = None,
) -> spline.SplineTrajectory:
    """The plain NLP solution ``traj`` on ``n`` segments, solved plain again there: refined
    exactly when it has fewer, its states at n + 1 evenly spaced knots (a guess) when more."""
    if traj.n_segments == n:
        return traj
    if traj.n_segments < n:
        start = traj.refined(n)
    else:
        t = np.linspace(0.0, traj.duration, n + 1)
        start = spline.from_samples(t, *traj.evaluate(t)[:3])
    plain, hit = nlp.get(robot, sway_shapes(robot.name, len(prob.obstacles), n=n)[0], rt)
    sol = plain.solve(prob, start, cache_hit=hit, deadline=deadline)
    return sol.trajectory if sol.stats.success else start


def sway_shapes(
    robot_name: str,
    n_obstacles: int,
    banded: bool = False,
    n: int = defaults.SWAY_SEGMENTS,
    tilted: bool = False,
) -> tuple:
    """The two NLPs method "nlp" solves for a scene of ``n_obstacles``: the plain one on ``n``
    segments (its warm start) and the one with the pendulum inside (with the band's two
    pendulums when ``banded``, the container's axis following the pendulum when ``tilted``);
    the warm-up builds them with the defaults."""
    band_ = 2 if banded else 0
    return (
        nlp.Shape(robot_name, n, n_obstacles),
        nlp.Shape(robot_name, n, n_obstacles, sway=True, sway_band=band_, sway_tilt=tilted),
    )


def warm(robot: Robot, n_obstacles: int, rt: Runtime) -> None:
    """Build the NLPs a default "nlp" request of ``n_obstacles`` solves (in this process)."""
    for shape in sway_shapes(robot.name, n_obstacles):
        nlp.get(robot, shape, rt)


def band_allowance(robot: Robot, original: verify.Samples, dt: float, pend: Pendulum, tol):
    """The residual [rad] a motion robust over a band may leave at the band's ends: ROBUST_RESIDUAL
    of the unsuppressed motion's simulated residual, at least the tolerance ``tol`` [rad]."""
    return max(tol, defaults.ROBUST_RESIDUAL * sway_of(robot, original.q, dt, pend).residual)


def sway_and_verify(ctx: Context, cand: Candidate) -> Outcome:
    """Method "nlp": the trajectory NLP with the container's pendulum inside, on
    ``SWAY_SEGMENTS`` segments whatever the request's, warm-started from the plain NLP solution
    (brought to those segments and solved plain first). The pendulum model is linear; the
    simulated nonlinear one corrects its end state (the simulated minus the modelled) and the NLP
    is solved again from its own primal-dual solution, until the simulated residual is below
    ``SWAY_ACCEPT_FRACTION`` of the tolerance. Returned: the last solution that passed the dense
    check with a simulated residual within the tolerance."""
    robot, q0, qf, spec, lim, pend, dt, deadline = ctx.parts
    k = int(round(spec.sample_period / dt))
    n = defaults.SWAY_SEGMENTS
    prob = problem(robot, q0, qf, spec, cand.limits)
    near = prob.obstacles
    notes = [*cand.notes, Note("method", f"nlp: pendulum inside the NLP, {n} segments")]
    asked = spec.suppression.omega_range
    tilted = spec.suppression.tilt
    sway_shape = sway_shapes(robot.name, len(near), asked is not None, n, tilted)[1]
    built, hit = nlp.get(robot, sway_shape, ctx.rt)
    tol = math.radians(spec.suppression.residual_tolerance_deg)
    model = sway_model(spec, pend, tilted)
    original = verify.Samples.of_spline(cand.solution.trajectory.on_grid(spec.sample_period), dt)
    allowed, ends = math.inf, []
    if asked is not None:  # robust over the request's band: its two ends near rest too
        allowed = band_allowance(robot, original, dt, pend, tol)
        ends = [band.detuned(pend, w) for w in asked]
        # the band models are linear and get no correction: a margin below the allowance
        model = replace(
            model, band=tuple(asked), band_residual=defaults.BAND_MODEL_FRACTION * allowed
        )
        text = (
            f"nlp: robust over {asked[0]:.2f}-{asked[1]:.2f} rad/s (pendulums at both ends "
            f"within {math.degrees(allowed):.3f} deg, {100 * defaults.ROBUST_RESIDUAL:.0f} % of "
            f"the unsuppressed residual)"
        )
        notes.append(Note("robust_band", text))
    sol, passed, tried = None, None, []
    nearby = _nearby_start(built, cand.sway, q0, qf, replace(prob, sway=model), n)
    if nearby is not None:  # a near repeat: first from the kept plan's solution and corrections
        prior = cand.sway  # of the same NLP shape (_nearby_start), so its follow rows' too
        model = replace(
            model,
            offset=prior.offset,
            band_offset=prior.band_offset,
            follow_offset=prior.follow_offset,
        )
        sol_k = built.solve(
            replace(prob, sway=model), None, hit, warm=nearby, deadline=deadline, cancel=ctx.cancel
        )
        hit = True
        if sol_k.stats.success:
            sol = sol_k
            tried.append("started from a nearby plan's pendulum NLP solution and corrections")
        else:
            model = replace(model, offset=np.zeros(4), band_offset=(), follow_offset=None)
            tried.append(
                f"from a nearby plan's pendulum NLP solution: {sol_k.stats.return_status}; "
                "solved from the plain motion instead"
            )
    warm = None
    for attempt in range(defaults.SWAY_CORRECTIONS + 1):
        if time.perf_counter() > deadline:
            tried.append("deadline reached")
            break
        if sol is None and warm is None:
            warm = sway_warm_start(robot, prob, cand.solution.trajectory, n, deadline, ctx.rt)
        # the first solve from the plain motion, else from it slowed down (IPOPT can stall
        # from one and not the other); corrections from the previous primal-dual solution
        starts = (warm, warm.time_scaled(defaults.SWAY_RETRY_SLOWDOWN)) if sol is None else (warm,)
        if sol is None and asked is not None:  # robust: IPOPT stalls from the plain motion on
            starts = starts[::-1]  # the seed cup and converges from the slowed one
        if sol is not None and attempt == 0:  # the nearby plan's solve stands as the first
            sol_k = sol
            starts = ()
        for i, start in enumerate(starts):
            # each start gets its share of the time left: IPOPT can stall from one start (the
            # seed cup over a +-10 % band from the plain motion) and converge from the next
            left = deadline - time.perf_counter()
            last = i == len(starts) - 1
            share = left if last else defaults.SWAY_FIRST_SHARE * left
            sol_k = built.solve(
                replace(prob, sway=model),
                start,
                cache_hit=hit,
                warm=sol,
                deadline=time.perf_counter() + share,
                cancel=ctx.cancel,
                iterations=math.inf if last else defaults.SWAY_START_ITERATIONS,
            )
            hit = True
            if sol_k.stats.success:
                break
            worst = sol_k.stats.worst
            where = f" ({worst.block} at {worst.label})" if worst else ""
            tried.append(f"solve {attempt + 1}: {sol_k.stats.return_status}{where}")
        if not sol_k.stats.success:
            break
        sol = sol_k
        final = _at_rest_on_grid(sol.trajectory, dt, k)
        report = dense_check(robot, final, spec, lim, axes=_commanded_axes(robot, final, tilted))
        sway = sway_of(robot, final.q, dt, pend)
        residual = sway.residual
        tried.append(
            f"solve {attempt + 1} ({sol.stats.iterations} iterations, "
            f"{sol.stats.solve_time:.2f} s): motion {sol.trajectory.duration:.3f} s, simulated "
            f"residual {math.degrees(residual):.3f} deg"
            + (f", {report.failures[0]}" if report.failures else "")
        )
        band_res = [h.residual for h in band_sways(robot, final.q, dt, pend, asked or ())]
        if band_res:
            tried[-1] += (
                ", at the band's ends "
                + ", ".join(f"{math.degrees(r):.3f}" for r in band_res)
                + " deg"
            )
        band_ok = all(r <= allowed for r in band_res)
        follow_ok = True
        if tilted:  # the bob's offsets at the samples corrected by the simulated ones
            follow, off_axis = _follow_offset(built, sol, model, sway)
            follow_ok = off_axis <= defaults.TILT_FOLLOW_ACCEPT * math.radians(
                defaults.TILT_FOLLOW_DEG
            )
            tried[-1] += f", {math.degrees(off_axis):.2f} deg off the axis at the samples"
        if not report.failures and residual <= tol and (band_ok or passed is None):
            kept = library.SwayStart(  # the corrections it was solved with
                sol, model.offset, model.band_offset, model.follow_offset
            )
            passed = (Candidate(sol, cand.name, cand.limits), final, original, report, sway, kept)
            if residual <= defaults.SWAY_ACCEPT_FRACTION * tol and band_ok and follow_ok:
                break
        offset = _sway_end_state(robot, sol.trajectory, pend) - built.sway_states(sol.x, model)[-1]
        model = replace(model, offset=offset, follow_offset=follow if tilted else None)
        if ends:  # the band's pendulums corrected by their simulations too
            modelled = built.band_end_states(sol.x, replace(prob, sway=model))
            model = replace(
                model,
                band_offset=tuple(
                    _sway_end_state(robot, sol.trajectory, p) - modelled[b]
                    for b, p in enumerate(ends)
                ),
            )
    if passed is None:
        why = "nlp: no solution with the pendulum inside passed the checks (" + "; ".join(tried)
        if tried[-1] == "deadline reached" or time.perf_counter() > deadline:
            raise DeadlineExceeded(f"{why}) within the {spec.deadline:.1f} s deadline")
        raise VerificationFailed(why + ")")
    best, final, original, report, sway, kept = passed
    solves = [Note("nlp_solve", t) for t in tried]
    return Outcome(
        best,
        final,
        original,
        report,
        (*notes, *solves),
        sway,
        plain=cand,
        sway_start=kept,
        tilted=tilted,
    )


def _follow_offset(built, sol: nlp.Solution, model: nlp.SwayModel, sway) -> tuple:
    """The follow rows' correction for the next solve of a tilted NLP: (n_samples, 2) [m] the
    simulated nonlinear pendulum's bob offsets (u_x, u_y) at the NLP's samples minus the
    model's, and the simulated pendulum's largest angle off the container axis there [rad]."""
    t = built.sample_times(sol.trajectory)
    d = np.column_stack([np.interp(t, sway.times, sway.directions[:, c]) for c in range(3)])
    modelled = built.sway_states(sol.x, model)[: t.size][:, [0, 2]]
    simulated = model.length * d[:, :2]
    axes = built.robot.fk(sol.trajectory.evaluate(t)[0]).container_rotation[:, :, 2]
    return simulated - modelled, float(tilt.relative_angles(d, axes).max())


def _commanded_axes(robot: Robot, final: verify.Samples, tilted: bool) -> np.ndarray | None:
    """The container axes (m, 3) a motion tilted in its NLP commands (its own; the liquid's
    sway relative to them is what the rim rule and the metrics judge), None when upright."""
    return robot.fk(final.q).container_rotation[:, :, 2] if tilted else None


def _nearby_start(built, kept, q0, qf, prob: nlp.Problem, n: int) -> nlp.Solution | None:
    """The primal-dual start of the pendulum NLP from a nearby plan's (``kept``, a
    library.SwayStart, or None): its knots moved by the change of start and goal, its
    multipliers as they were (as candidates.warm_started does for the plain NLP)."""
    if kept is None or kept.solution.trajectory.n_segments != n:
        return None
    if kept.solution.x.size != built.n_x or kept.solution.lam_g.size != built.n_g:
        return None  # another NLP's (the library's key should rule this out)
    traj = kept.solution.trajectory
    moved = moved_knots(traj, q0 - traj.positions[0], qf - traj.positions[-1])
    return replace(kept.solution, x=built.pack(moved, prob))
