"""Suppression methods "shape" and "none": the container's translation and yaw shaped in task
space (seed 000 sec. 3) and mapped back to joints by IK, then verified; repaired by re-timing
the NLP's path before shaping, or a uniform slow-down, when a shaped sample breaks a limit."""

from __future__ import annotations

import math
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import replace
from functools import partial

import numpy as np

from planner import (
    band,
    defaults,
    library,
    nlp,
    shapetime,
    shaping,
    spline,
    verify,
)
from planner.errors import (
    SolverFailed,
    VerificationFailed,
)
from planner.notes import Note, path_fault
from planner.pendulum import Pendulum
from planner.pipeline.candidates import given_up, resolve_with, solve_nlp
from planner.pipeline.checks import (
    Candidate,
    Context,
    Outcome,
    box_smooth,
    dense_check,
    derivatives,
    fine_dt,
    geometric,
    limit_ratio,
    motion_band,
    sway_of,
    uniform_need,
    vertical_acceleration,
    yaw_travel,
)
from planner.spec import (
    PlanSpec,
)
from robots.base import Robot, UnreachableError

REPAIR_ATTEMPTS = 4


def rotation_shaper(robot: Robot, spec: PlanSpec, pend: Pendulum, travel: float, duration: float):
    """The yaw shaper; ZV2lin is designed for the hand radius and the mean yaw rate of eq. 21."""
    name = spec.suppression.rotation_shaper
    if name != "zv2lin":
        return shaping.design(name, pend.omega, pend.damping_ratio)
    if abs(travel) < 1e-3 or robot.hand_length < defaults.MIN_LENGTH:
        # no rotation to shape, or the container sits on the yaw axis (a yaw does not swing
        # it): the translation shaper's mode is enough
        return shaping.design("zvd", pend.omega, pend.damping_ratio)
    return shaping.design(
        "zv2lin",
        pend.omega,
        pend.damping_ratio,
        angular_velocity=abs(travel) / duration,
        radius=robot.hand_length,
        travel=abs(travel),
    )


def translation_shaper(robot: Robot, spec: PlanSpec, pend: Pendulum, s: verify.Samples):
    """The translation shaper for a motion, and a note when "auto" chose it from the band of
    that motion (planner.band.choose_shaper)."""
    if spec.suppression.shaper != "auto":
        return shaping.design(spec.suppression.shaper, pend.omega, pend.damping_ratio), None
    # the band of the shaped motion, whose vertical accelerations are the unshaped ones
    # smoothed by the shaper (a ZVD's estimate: the unshaped ones sweep far wider, 5.3-22 rad/s
    # instead of 13.0-17.2 on the Panda example)
    dt = float(s.times[1] - s.times[0])
    z = robot.fk(s.q).container_position[:, 2]
    z_acc = vertical_acceleration(z, dt, shaping.zvd(pend.omega))
    return band.choose_shaper(motion_band(spec, pend, z_acc), pend.damping_ratio)


def _shapers(robot: Robot, spec: PlanSpec, pend: Pendulum, s: verify.Samples):
    """(translation shaper, yaw shaper, the note of an "auto" choice or None)."""
    trans, note = translation_shaper(robot, spec, pend, s)
    rot = rotation_shaper(robot, spec, pend, yaw_travel(robot, s), float(s.times[-1]))
    return trans, rot, note


def shapers_for(robot: Robot, spec: PlanSpec, pend: Pendulum, s: verify.Samples):
    """The translation and the yaw shaper for a motion (ZV2lin needs its yaw rate)."""
    return _shapers(robot, spec, pend, s)[:2]


def yaw_smoothing(robot: Robot, s: verify.Samples, rot) -> float:
    """Moving-average length [s] that makes the shaped rate staircase of eq. 21 jerk-feasible."""
    rate = abs(yaw_travel(robot, s)) / float(s.times[-1])
    step = float(np.max(rot.amplitudes if isinstance(rot, shaping.Shaper) else [1.0])) * rate
    return max(math.sqrt(4.0 * step / float(np.min(robot.jerk_limits))), 0.02)


def post_shape(
    robot: Robot, s: verify.Samples, spec: PlanSpec, dt: float, trans, rot
) -> verify.Samples:
    """Seed 000 sec. 3: shape the translation (all axes alike) and the yaw in task space, then
    map every sample back to joints by IK on one branch.

    decomposition "container": the container pivot's path and its yaw are shaped;
    "wrist_and_yaw" (sec. 3.2): the wrist's path is shaped, and the yaw follows a rectangular
    rate (gamma_f - gamma_s) / T over the unshaped time T (eq. 21), shaped by the rotation
    shaper. A shaped rectangular rate is a staircase, whose steps no jerk-limited joint can
    follow, so it is smoothed by two moving averages of tau = sqrt(4 dOmega_max / J_min) seconds
    (yaw jerk at most about J_min / 4; linear filters commute with the shaper: its zero at the
    mode stays).
    """
    kin = robot.fk(s.q)
    yaw = np.unwrap(kin.yaw)
    if spec.suppression.decomposition == "wrist_and_yaw":
        p_sh = shaping.shape(kin.frames[:, robot.wrist_index], dt, trans)
        ramp = yaw[0] + (yaw[-1] - yaw[0]) * s.times / s.times[-1]
        smooth = shaping.exponential(2 * math.pi / yaw_smoothing(robot, s, rot))
        y_sh = shaping.shape(shaping.shape(shaping.shape(ramp, dt, rot), dt, smooth), dt, smooth)
    else:
        p_sh = shaping.shape(kin.container_position, dt, trans)
        y_sh = shaping.shape(yaw, dt, rot)
    # at rest after the longer of the two, up to the next sample of the returned grid
    k = max(int(round(spec.sample_period / dt)), 1)
    n = int(math.ceil((max(p_sh.shape[0], y_sh.shape[0]) - 1) / k)) * k + 1
    p_sh, y_sh = _held(p_sh, n), _held(y_sh, n)
    if spec.suppression.decomposition == "wrist_and_yaw":
        heading = np.stack([np.cos(y_sh), np.sin(y_sh), np.zeros_like(y_sh)], axis=1)
        p_sh = p_sh + robot.hand_length * heading
    # the joint path shaped alike: near the IK of the shaped poses (FK is smooth over the
    # shaper's window), where a numerical IK starts (robots.urdf)
    seed = _held(shaping.shape(s.q, dt, trans)[:n], n) if robot.ik_seeded else None
    try:
        q = robot.ik_path(p_sh, y_sh, reference=s.q[0], seed=seed)
    except UnreachableError as e:
        raise VerificationFailed(f"the shaped path leaves the workspace: {e}") from e
    return derivatives(q, dt)


def _held(x: np.ndarray, n: int) -> np.ndarray:
    """``x`` (m, ...) held at its last sample to n samples (m <= n)."""
    return np.concatenate([x, np.repeat(x[-1:], n - x.shape[0], axis=0)])


def _resolve_limits(robot, used: nlp.Limits, faults, report, unshaped) -> tuple[nlp.Limits, str]:
    """The NLP's limits for a re-solve after a geometric fault, and what changed: a shaped path
    that cut out of a joint's range (no report: the IK failed there) moves that joint's bound
    inside the unshaped path; lost clearance raises the margin by CLEARANCE_MARGIN."""
    if report is None and faults[0].subject in robot.joint_names:
        j = robot.joint_names.index(faults[0].subject)
        used, side = _inside(used, j, unshaped.q[:, j])
        bound = math.degrees(getattr(used, f"position_{side}")[j])
        return used, f"joint {faults[0].subject}'s {side} limit at {bound:.1f} deg"
    used = replace(used, clearance_margin=used.clearance_margin + defaults.CLEARANCE_MARGIN)
    return used, f"clearance margin {used.clearance_margin * 1000:.0f} mm"


def _inside(lim: nlp.Limits, j: int, q_j: np.ndarray) -> tuple[nlp.Limits, str]:
    """``lim`` with joint j's bound on the side its path ``q_j`` (m,) [rad] comes nearest moved
    SHAPED_LIMIT_STEP inside that path's extreme (a shaped path's averaging moved it out of
    range there); returns the limits and the side ("lower" or "upper")."""
    lo, hi = lim.position_lower.copy(), lim.position_upper.copy()
    step = defaults.SHAPED_LIMIT_STEP
    if q_j.min() - lo[j] < hi[j] - q_j.max():
        lo[j] = min(max(lo[j], q_j.min()) + step, hi[j])
        return replace(lim, position_lower=lo), "lower"
    hi[j] = max(min(hi[j], q_j.max()) - step, lo[j])
    return replace(lim, position_upper=hi), "upper"


def residual_allowed(spec: PlanSpec, residual: float) -> float:
    """The largest residual sway [rad] that a faster re-timing of a shaped motion may leave:
    SHAPE_RETIME_RESIDUAL_GROWTH x ``residual`` [rad], that of the motion it would replace, or
    the request's ``residual_tolerance_deg`` where that is larger (what methods "nlp" and "dp"
    return as calm). Without that floor, a motion 0.05 deg from rest was refused for one 0.01
    deg from rest (random scenes 14, 16, 21 and 28 of bench/scenes.py: the re-timing NLP's
    motions 5-6 % faster, refused at 0.049-0.091 deg against 0.011-0.047 allowed)."""
    return max(
        defaults.SHAPE_RETIME_RESIDUAL_GROWTH * residual,
        math.radians(spec.suppression.residual_tolerance_deg),
    )


def retime_for_shaping(
    robot,
    traj,
    spec,
    lim,
    pend,
    dt,
    trans,
    rot,
    window: int,
    deadline: float,
    cancel=None,
    start: np.ndarray | None = None,
    iterations: int = defaults.SHAPE_RETIME_ITERATIONS,
    enough: float = 0.0,
):
    """Repair of a shaped motion that exceeds a velocity or jerk limit: re-time the unshaped NLP
    motion by a smooth stretch sigma(u) = dt'/dt, then shape again (the shaping still cancels the
    sway: it acts on whatever motion it is given).

    Only the shaped motion is executed, so the unshaped one may run faster than its own limits
    where every shaped sample it feeds has headroom. A fixed-point iteration in two phases:
    first a shaped sample at t over its limit slows the unshaped samples at t - t_i that feed
    it, each by the shaper's weight A_i (the shaper's adjoint, normalised by the weight that has
    arrived by t), until a motion passes; then every unshaped sample also moves a fraction
    SHAPE_RETIME_GAIN of the way (in log) towards the largest ratio of the shaped samples it
    feeds being 1: faster where all of them have headroom (down to sigma = SHAPE_RETIME_MIN),
    slower where one is over. At a fixed point every unshaped sample feeds a shaped sample at a
    limit. Step and stretch are filtered by a box, so sigma stays smooth and the re-timed jerk
    bounded. An iterate within SHAPE_RETIME_FINISH of the limits is finished by a uniform
    stretch to them and verified on the dense grid. A faster motion shakes the liquid more, and
    a shaper that leaves a residual by design (EI: V of the unshaped one) leaves more: the
    fastest verified motion whose simulated residual is within residual_allowed of that of the
    first verified one (slowed only) is kept. The iteration stops once
    SHAPE_RETIME_STALL iterations in a row gave no faster verified motion, or, before any,
    once the unshaped motion is stretched past MAX_UNIFORM_STRETCH on average (measured: a
    candidate whose shaped path ran E2 at 105 x its velocity limit took 4 iterations up to a
    15.6 s motion before its path left the workspace).

    ``start``: a stretch to begin from (m,) (a nearby plan's, planner.library, resampled onto
    this motion's clock), else none (sigma = 1); ``iterations``: at most this many;
    ``enough``: a motion time [s] (a nearby plan's) at which the first verified motion ends
    the iteration.
    Returns (final, report, unshaped, iterations, sway, stretch) of that motion (stretch: its
    sigma (n,) on the NLP clock's dt grid), or None (also when the shaped path loses
    clearance: that repair is a re-solve).
    """
    n = int(round(traj.duration / dt)) + 1
    sigma = np.ones(n)
    if start is not None:
        sigma = np.interp(np.linspace(0.0, 1.0, n), np.linspace(0.0, 1.0, start.size), start)
    width = max(int(round(defaults.SHAPE_RETIME_SMOOTHING / dt)), 1)
    margin = 1.0 + defaults.SHAPE_RETIME_MARGIN
    if isinstance(trans, shaping.Shaper):
        impulses = list(zip(trans.amplitudes, trans.times, strict=True))
    else:  # a filter (the exponential one): its taps on the grid are its impulses
        taps = trans.kernel(dt)
        impulses = [(a, i * dt) for i, a in enumerate(taps) if a > 0.0]
    found = []  # verified motions, each faster than the one before

    def shaped(stretch):
        u = derivatives(spline.warped(traj, stretch, dt, spec.sample_period), dt)
        return post_shape(robot, u, spec, dt, trans, rot), u

    for it in range(1, iterations + 1):
        if time.perf_counter() > deadline or (cancel is not None and cancel.is_set()):
            break
        try:
            final, unshaped = shaped(sigma)
            ratio = limit_ratio(final, lim)
            peak = float(ratio.max())
            if peak < 1.0 + defaults.SHAPE_RETIME_FINISH:
                used = sigma if peak <= 1.0 else sigma * peak * margin
                trial = (final, unshaped) if peak <= 1.0 else shaped(used)
                report = dense_check(robot, trial[0], spec, lim)
                if report.ok and (not found or trial[0].times[-1] < found[-1][0].times[-1]):
                    found.append((trial[0], report, trial[1], it, used))
                    if trial[0].times[-1] <= enough:
                        break  # as fast as the nearby plan's: what more iterations would find
                elif geometric(report):
                    break
        except VerificationFailed:  # the shaped path left the workspace
            break
        if found and it - found[-1][3] >= defaults.SHAPE_RETIME_STALL:
            break  # no faster verified motion for that many iterations: it has settled
        t = dt * np.arange(ratio.size)
        arrived = sum(a * (t >= ti - 1e-12) for a, ti in impulses)
        excess = np.maximum(ratio * margin - 1.0, 0.0) / arrived
        feed = np.zeros(ratio.size)
        for a, ti in impulses:
            k = int(round(ti / dt))
            feed[: ratio.size - k] += a * excess[k:]
        seen = np.lib.stride_tricks.sliding_window_view(
            np.concatenate([ratio, np.zeros(window)]), window + 1
        ).max(axis=1)
        step = np.log1p(feed)
        if found:  # two-sided once a verified motion is in hand
            toward = defaults.SHAPE_RETIME_GAIN * np.log(np.maximum(seen, 0.3))
            step = np.where(seen < 1.0, toward, np.maximum(toward, step))
        step = np.interp(
            spline.warp_clock(sigma, dt), t, box_smooth(box_smooth(step, width), width)
        )
        sigma = np.maximum(sigma * np.exp(step), defaults.SHAPE_RETIME_MIN)
        sigma = box_smooth(np.pad(sigma, width, mode="edge"), width)[width:-width]
        if not found and float(np.mean(sigma)) > defaults.MAX_UNIFORM_STRETCH:
            break  # longer than the slowest uniform slow-down tried: diverging (a broken path)
    if not found:
        return None
    first = sway_of(robot, found[0][0].q, dt, pend)
    allowed = residual_allowed(spec, first.residual)
    for cand in reversed(found[1:]):  # fastest first
        sway = sway_of(robot, cand[0].q, dt, pend)
        if sway.residual <= allowed:
            return (*cand[:4], sway, cand[4])
    return (*found[0][:4], first, found[0][4])


def timed_for_shaping(
    robot,
    traj,
    spec,
    lim,
    pend,
    dt,
    trans,
    rot,
    need,
    limit_sway,
    deadline,
    rt=None,
    cancel=None,
    warm: tuple | None = None,
):
    """Repair of a shaped motion that exceeds a velocity or jerk limit: the re-timing of the
    NLP's path whose shaped motion ends first (planner.shapetime), within the uniform slow-down
    ``need`` that would hold the limits, from the primal-dual solution ``warm`` of a nearby
    plan's if given. Returns ((final, report, timing, sway), "") once the dense check passes and the
    simulated residual is at most ``limit_sway`` [rad], else (None, why not)."""
    try:
        half = 0.5 * pend.period
        timing = shapetime.fastest(
            robot, traj, trans, rot, lim, half, need, deadline, rt, cancel, warm
        )
    except UnreachableError:
        return None, "the re-timing NLP's guess left the workspace"
    if timing.status not in (nlp.SolveStatus.SOLVED, nlp.SolveStatus.ACCEPTABLE):
        worst = timing.worst
        where = "" if worst is None else f", worst: {worst.block} row at {worst.label}"
        return None, (
            f"the re-timing NLP ended {timing.status.value} after {timing.iterations} "
            f"iterations{where}"
        )
    k = fine_dt(spec.sample_period)[1]  # dense samples per returned one
    n = k * int(math.ceil(timing.duration / (k * dt) - 1e-9))
    times = dt * np.arange(n + 1)
    final = verify.Samples(times, *timing.evaluate(times))
    report = dense_check(robot, final, spec, lim)
    if not report.ok:
        return None, f"the re-timing NLP's motion failed the dense check ({report.failures[0]})"
    sway = sway_of(robot, final.q, dt, pend)
    if sway.residual > limit_sway:
        return None, (
            f"the re-timing NLP's motion ({final.times[-1]:.3f} s) was refused: residual "
            f"{sway.residual_deg:.3f} deg over {math.degrees(limit_sway):.3f}"
        )
    return (final, report, timing, sway), ""


def repair_shaped(
    robot, traj, spec, lim, pend, dt, shapers, shaped, need, deadline, rt, cancel, warm=None
):
    """The faster of the two re-timings of the NLP motion for a shaped motion ``shaped`` that
    breaks a velocity or jerk limit: the NLP of planner.shapetime (tried when the uniform
    slow-down ``need`` is at most MAX_UNIFORM_STRETCH, its residual held to
    residual_allowed of that of ``shaped``) and the fixed-point iteration of
    retime_for_shaping, the two side by side. Returns (final, report, sway, what was done,
    library.Retiming) or None.

    Measured on the reference case (with the post): the NLP's motion is 6-12 % faster with ZV,
    ZVD and EI on the seed pendulum and container, but only with ZVD on the pendulum (3.680
    against 3.890 s) is its residual within that bound (bench/methods.py). The NLP is
    skipped when the deadline leaves less than SHAPE_TIMING_SOLVE_BUDGET seconds, plus
    SHAPE_TIMING_BUILD_BUDGET when it is not built yet (a build cannot be stopped; it is then
    built in the background for the next request of the same structure).

    ``warm``: what won on a nearby plan (planner.library.Retiming): that re-timing alone, from
    where the nearby plan's ended (the fixed point for at most SHAPE_RETIME_WARM_ITERATIONS);
    both as above if it finds no verified motion."""
    earlier = None  # why the re-timing NLP from the nearby plan's solution failed
    if warm is not None:
        again, earlier = _warm_repair(
            robot, traj, spec, lim, pend, dt, shapers, shaped, need, deadline, rt, cancel, warm
        )
        if again is not None:
            return again
    trans, rot, window = shapers
    motion = (robot, traj, spec, lim, pend, dt, trans, rot)  # what both re-timings take first
    run_nlp = need <= defaults.MAX_UNIFORM_STRETCH
    if run_nlp:
        half = 0.5 * pend.period
        budget = defaults.SHAPE_TIMING_SOLVE_BUDGET
        ready = shapetime.is_built(robot, traj, trans, rot, half, need, lim, rt)
        if not ready:
            budget += defaults.SHAPE_TIMING_BUILD_BUDGET
        left = deadline - time.perf_counter()
        run_nlp = left >= budget  # a build cannot be stopped once under way
        if not run_nlp and not ready:
            shapetime.build_in_background(robot, traj, trans, rot, half, need, lim, rt)
    # the re-timing NLP (IPOPT releases the GIL) on a thread of its own while the fixed point
    # runs here: the plan waits for the slower of the two instead of their sum (the fixed
    # point takes 0.2-1.6 s on bench/scenes.py's random scenes); the fixed point solves no NLP,
    # and any other solve of the process waits for planner.nlp.IPOPT_LOCK
    with ThreadPoolExecutor(1, thread_name_prefix="retiming-nlp") as pool:
        job = None
        if run_nlp:
            limit = residual_allowed(spec, sway_of(robot, shaped.q, dt, pend).residual)
            job = pool.submit(timed_for_shaping, *motion, need, limit, deadline, rt, cancel)
        try:
            retimed = retime_for_shaping(*motion, window, deadline, cancel)
        finally:
            timed, why = job.result() if job is not None else (None, "")
    given_up(cancel)
    said = "" if earlier is None else f"; {earlier}"
    found = [] if retimed is None else [_fixed_point_found(traj, retimed, after=said)]
    if need > defaults.MAX_UNIFORM_STRETCH:
        return found[0] if found else None
    if not run_nlp:
        if not found:
            return None
        final, report, sway, how, _ = found[0]
        later = "" if ready else " (it is being built for the next request)"
        skipped = f"the re-timing NLP was skipped: {left:.1f} s of the deadline left"
        # nothing kept for a near repeat: the fixed point won by default, not by comparison
        return final, report, sway, f"{how}; {skipped}, {budget:.0f} s needed{later}", None
    if timed is not None:
        out = _timing_found(traj, timed, "" if earlier is None else f", from its guess{said}")
        if found and found[0][0].times[-1] <= out[0].times[-1]:
            why = f"the re-timing NLP's motion ({out[0].times[-1]:.3f} s) was not faster"
        else:
            return out
    if not found:
        return None
    final, report, sway, how, kept = found[0]
    return final, report, sway, f"{how}; {why}", kept


def _fixed_point_found(traj, retimed, warm: str = "", after: str = "") -> tuple:
    """repair_shaped's result of a retime_for_shaping success (``warm``: said of its start,
    ``after``: said after what was done)."""
    final, report, _, iterations, sway, stretch = retimed
    how = (
        f"re-timed the NLP motion before shaping ({iterations} iteration"
        f"{'' if iterations == 1 else 's'}{warm}; slowed where the shaped motion was too fast, "
        f"sped up where it had headroom){after}"
    )
    kept = library.Retiming("fixed_point", traj.duration, stretch, motion_time=final.times[-1])
    return final, report, sway, how, kept


def _timing_found(traj, timed, warm: str = "") -> tuple:
    """repair_shaped's result of a timed_for_shaping success."""
    final, report, timing, sway = timed
    how = (
        f"re-timed the NLP path so that its shaped motion ends first within the limits "
        f"(an NLP on a {timing.h * 1000:.1f} ms grid, {timing.iterations} iterations{warm})"
    )
    kept = library.Retiming("timing_nlp", traj.duration, solution=timing.solution)
    return final, report, sway, how, kept


def _warm_repair(
    robot, traj, spec, lim, pend, dt, shapers, shaped, need, deadline, rt, cancel, warm
):
    """The re-timing that won on a nearby plan, from where it ended there: the fixed point of
    retime_for_shaping from that plan's stretch (at most SHAPE_RETIME_WARM_ITERATIONS), or the
    re-timing NLP from that plan's primal-dual solution (when it is built and the deadline
    leaves SHAPE_TIMING_SOLVE_BUDGET; its warm variant built now if need be). Returns
    (repair_shaped's result or None, why the warm re-timing NLP failed, or None when it was not
    run); after such a failure both re-timings run from their own starts (repair_shaped), the
    NLP from its guess beside the fixed point (bench/latency.py plan: a warm solution 20 ms
    slower than the cold one, refused for its residual; the cold one won)."""
    trans, rot, window = shapers
    motion = (robot, traj, spec, lim, pend, dt, trans, rot)  # what both re-timings take first
    if warm.kind == "fixed_point":
        start, most = warm.stretch, defaults.SHAPE_RETIME_WARM_ITERATIONS
        # the nearby plan's motion time, scaled to this NLP motion, and one step more
        enough = warm.motion_time * traj.duration / warm.duration + dt
        retimed = retime_for_shaping(
            *motion, window, deadline, cancel, start=start, iterations=most, enough=enough
        )
        given_up(cancel)
        if retimed is None:
            return None, None
        found = _fixed_point_found(traj, retimed, ", from a nearby plan's stretch")
        why = "the re-timing NLP was not run: on the nearby plan the fixed point won"
        return (*found[:3], f"{found[3]}; {why}", found[4]), None
    half = 0.5 * pend.period
    # its warm variant, if a plan just before left it building in the background, is built
    # or waited for here: 0.9 s (bench/nlp_memory.py), where the cold solve from its guess
    # took 4-5 s on bench/latency.py's first pendulum repeat; while the expanded NLP is
    # being built, the quick build's warm variant serves (planner.shapetime._usable)
    ready = shapetime.is_built(robot, traj, trans, rot, half, need, lim, rt)
    if not ready or deadline - time.perf_counter() < defaults.SHAPE_TIMING_SOLVE_BUDGET:
        return None, None
    limit = residual_allowed(spec, sway_of(robot, shaped.q, dt, pend).residual)
    timed, why = timed_for_shaping(*motion, need, limit, deadline, rt, cancel, warm.solution)
    given_up(cancel)
    if timed is not None:
        return _timing_found(traj, timed, ", from a nearby plan's"), None
    return None, f"from the nearby plan's solution, {why}"


def slowed_down(traj, k: float, dt: float, spec: PlanSpec) -> verify.Samples:
    """The NLP motion ``traj`` slowed uniformly by ``k`` (its clock k x longer), sampled every
    ``dt`` [s] with its derivatives."""
    slow = np.full(int(round(traj.duration / dt)) + 1, k)
    return derivatives(spline.warped(traj, slow, dt, spec.sample_period), dt)


def _shaped_slowed(robot, traj, spec, lim, dt, trans, rot, k: float):
    """(shaped motion, its dense report) of the NLP motion ``traj`` slowed by ``k``, or None
    when the shaped path leaves a joint's range (its IK fails)."""
    try:
        final = post_shape(robot, slowed_down(traj, k, dt, spec), spec, dt, trans, rot)
    except VerificationFailed:
        return None
    return final, dense_check(robot, final, spec, lim)


def slowed_clear(robot, traj, spec, lim, dt, trans, rot, stretch: float, deadline: float):
    """The NLP motion ``traj`` slowed uniformly beyond ``stretch`` (by SHAPED_SLOWDOWNS, to at
    most MAX_UNIFORM_STRETCH) until its shaped path keeps clear and inside the joint ranges:
    the repair of a geometric fault of the shaping when the re-solve for it fails. Shaping
    averages the path over the shaper's duration, so the shaped path strays from the NLP's
    (which keeps its margin) by about its acceleration times the shaper's variance, which a
    slow-down cuts faster than it slows (the reference case: 71 mm, 26 mm 2 x slower;
    tests/planner/test_pipeline.py). Random scene 38 of bench/scenes.py plans this way.
    Returns (stretch, shaped motion, its dense report) once no geometric fault is left (a limit
    may be), else None; the slow-down is then narrowed by SHAPED_SLOWDOWN_BISECTIONS halvings
    of the step from the last one that failed."""

    def shaped_at(k):
        checked = _shaped_slowed(robot, traj, spec, lim, dt, trans, rot, k)
        return None if checked is None or geometric(checked[1]) else (k, *checked)

    failed, found = stretch, None
    for factor in defaults.SHAPED_SLOWDOWNS:
        k = stretch * factor
        if k > defaults.MAX_UNIFORM_STRETCH + 1e-9 or time.perf_counter() > deadline:
            return None
        found = shaped_at(k)
        if found is not None:
            break
        failed = k
    if found is None:
        return None
    for _ in range(defaults.SHAPED_SLOWDOWN_BISECTIONS):
        if time.perf_counter() > deadline:
            break
        closer = shaped_at(0.5 * (failed + found[0]))
        if closer is None:
            failed = 0.5 * (failed + found[0])
        else:
            found = closer
    return found


class LastResort(VerificationFailed):
    """No verified motion from this candidate, but ``resort()`` may give one (_last_resort: a
    slower motion, or a fresh solve), which run_method takes only when no candidate verified
    (it costs motion time, and the time it takes is then taken from no faster candidate)."""

    def __init__(self, message: str, resort):
        super().__init__(message)
        self.resort = resort


def _last_resort(ctx: Context, cand, original, tighter, traj, trans, rot, stretch, notes):
    """LastResort.resort: the slowed motion (_slowed_outcome); where no slow-down keeps the
    shaped path clear (the NLP's own path runs at the fault, random scene 32 of
    bench/scenes.py: E1 at its bound), the structured guesses solved afresh with the ``tighter``
    limits the failed re-solve had, each shaped and verified as a candidate of its own."""
    slowed = _slowed_outcome(ctx, cand, original, traj, trans, rot, stretch, notes)
    if slowed is not None:
        return slowed
    robot, q0, qf, spec, _, _, _, deadline = ctx.parts
    try:
        fresh = solve_nlp(robot, q0, qf, spec, tighter, deadline, ctx.rt, ctx.cancel)
    except (SolverFailed, VerificationFailed):
        return None
    why = Note("resolved", f"{notes[-1].text}; solved afresh from the guesses with it instead")
    for c in fresh:
        try:
            out = suppress_and_verify(ctx, c)
        except VerificationFailed:
            continue
        return replace(out, notes=(why, *out.notes))
    return None


def _slowed_outcome(ctx: Context, cand, original, traj, trans, rot, stretch, notes):
    """The Outcome of the NLP motion ``traj`` slowed uniformly until its shaped path keeps clear
    and in range (slowed_clear), and further when a limit is left over; None if none verifies
    within MAX_UNIFORM_STRETCH."""
    robot, _, _, spec, lim, _, dt, deadline = ctx.parts
    found = slowed_clear(robot, traj, spec, lim, dt, trans, rot, stretch, deadline)
    if found is None:
        return None
    k, final, report = found
    for _ in range(2):  # a velocity or jerk limit left: the uniform slow-down it needs
        if report.ok:
            break
        k *= uniform_need(report)
        if k > defaults.MAX_UNIFORM_STRETCH or time.perf_counter() > deadline:
            return None
        checked = _shaped_slowed(robot, traj, spec, lim, dt, trans, rot, k)
        if checked is None:
            return None
        final, report = checked
    if not report.ok:
        return None
    last = notes[-1]
    text = (
        f"{last.text}; no other candidate verified, so the NLP motion was slowed uniformly by "
        f"{k:.3f}: its shaped path strays less from the NLP's"
    )
    notes = (*notes[:-1], Note("slowed", text, last.faults))
    return Outcome(cand, final, original, report, notes)


def suppress_and_verify(ctx: Context, cand: Candidate) -> Outcome:
    """Methods "shape" and "none" on one NLP solution, verified; repaired when it fails. A joint
    too fast after shaping re-times the unshaped motion (repair_shaped; a uniform slow-down if
    that finds nothing); lost clearance re-solves the NLP with a larger margin, and where that
    solve fails, a LastResort: the NLP motion slowed until its shaped path keeps clear, or the
    guesses solved afresh with the tighter limits."""
    robot, q0, qf, spec, lim, pend, dt, deadline = ctx.parts
    notes = (
        [] if cand.name == "straight" else [Note("initial_guess", f"initial guess: {cand.name}")]
    )
    notes += cand.notes
    original = verify.Samples.of_spline(cand.solution.trajectory.on_grid(spec.sample_period), dt)
    traj, used = cand.solution.trajectory, cand.limits
    stretch = 1.0
    shaping_on = spec.suppression.method == "shape"
    if shaping_on:  # designed once, for the NLP's own timing
        trans, rot, chosen = _shapers(robot, spec, pend, original)
        notes += [Note("shaper_chosen", chosen)] if chosen else []
        wrist = spec.suppression.decomposition == "wrist_and_yaw"
        extra = 2 * yaw_smoothing(robot, original, rot) if wrist else 0.0
        window = int(math.ceil((max(trans.duration, rot.duration) + extra) / dt))
    for attempt in range(REPAIR_ATTEMPTS + 1):
        given_up(ctx.cancel)
        if traj is cand.solution.trajectory and stretch == 1.0:
            unshaped = original  # the NLP solution as solved: already sampled above
        elif stretch == 1.0:
            unshaped = verify.Samples.of_spline(traj.on_grid(spec.sample_period), dt)
        else:
            unshaped = slowed_down(traj, stretch, dt, spec)
        try:
            final = post_shape(robot, unshaped, spec, dt, trans, rot) if shaping_on else unshaped
            report = dense_check(robot, final, spec, lim)
            faults = report.faults
        except VerificationFailed as e:
            report, faults = None, (path_fault(str(e), getattr(e.__cause__, "joint", None)),)
        failures = tuple(f.message for f in faults)
        if not failures:
            return Outcome(cand, final, original, report, tuple(notes))
        if attempt == REPAIR_ATTEMPTS or time.perf_counter() > deadline:
            break
        limits_only = report is not None and not geometric(report)
        need = uniform_need(report) if report is not None else math.inf
        if limits_only and shaping_on and stretch == 1.0:
            warm = cand.retiming if traj is cand.solution.trajectory else None
            repaired = repair_shaped(
                robot,
                traj,
                spec,
                lim,
                pend,
                dt,
                (trans, rot, window),
                final,
                need,
                deadline,
                ctx.rt,
                ctx.cancel,
                warm,
            )
            if repaired is not None:
                final, report, sway, how, kept = repaired
                added = final.times[-1] - original.times[-1]
                text = f"repair {attempt + 1}: {how}, {added:+.3f} s with the shaper"
                notes.append(Note("shaping_retimed", text, faults))
                return Outcome(cand, final, original, report, tuple(notes), sway, kept)
        if limits_only:
            if stretch * need > defaults.MAX_UNIFORM_STRETCH:
                failures = (
                    f"only a {stretch * need:.1f} x slow-down would hold the limits (at most "
                    f"{defaults.MAX_UNIFORM_STRETCH:.1f} x is tried)",
                    *failures,
                )
                break
            stretch *= need
            text = f"repair {attempt + 1}: slowed the NLP motion uniformly by {stretch:.3f}"
            notes.append(Note("slowed", text, faults))
        else:
            tighter, how = _resolve_limits(robot, used, faults, report, unshaped)
            try:
                traj = resolve_with(robot, q0, qf, spec, tighter, traj, deadline, ctx.rt)
            except SolverFailed as e:
                if not shaping_on:
                    raise
                why = f"repair {attempt + 1}: the re-solve with {how} failed ({e})"
                slower = (traj, trans, rot, stretch, [*notes, Note("slowed", why, faults)])
                resort = partial(_last_resort, ctx, cand, original, tighter, *slower)
                raise LastResort(str(e), resort) from e
            used, stretch = tighter, 1.0
            notes.append(Note("resolved", f"repair {attempt + 1}: re-solved with {how}", faults))
    raise VerificationFailed(
        f"no verified trajectory after {attempt} repair{'' if attempt == 1 else 's'}: "
        + "; ".join(failures)
    )
