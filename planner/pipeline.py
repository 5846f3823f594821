"""plan(spec) -> PlanResult: the whole data flow of one plan, and nothing else.

1. robot, limits and slosh pendulum from the spec; start and goal to joints by IK; reject
   unreachable, in-collision or contradictory input with a clear error.
2. The NLP from several structured initial guesses; every IPOPT success is verified on the dense
   grid and the fastest verified one is kept.
3. Suppression: "none" keeps it; "shape" shapes the container's translation and yaw in task space
   (seed 000 sec. 3) and maps every sample back to joints by IK.
4. The final trajectory is verified on the dense grid (limits, clearance, tilt, floor); if it fails,
   it is repaired (the NLP's path re-timed before shaping, a larger margin, a uniform slow-down)
   and checked again; an unverified trajectory is never returned.
5. Metrics from a simulation of the nonlinear spherical pendulum on the final container motion.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, replace

import numpy as np

import robots
import robots.registry
from planner import (
    band,
    defaults,
    guess,
    nlp,
    retime,
    shapetime,
    shaping,
    slosh,
    spill,
    spline,
    tilt,
    verify,
    workers,
)
from planner.errors import (
    DeadlineExceeded,
    GoalInCollision,
    Infeasible,
    InvalidInput,
    InvalidRobot,
    PlannerError,
    SolverFailed,
    StartInCollision,
    UnreachableGoal,
    UnreachableStart,
    VerificationFailed,
    WouldSpill,
)
from planner.geometry import capsule_clearance, segment_distance
from planner.pendulum import Pendulum, simulate
from planner.spec import (
    DECOMPOSITIONS,
    METHODS,
    JointTarget,
    Metrics,
    PlanResult,
    PlanSpec,
    SloshModel,
)
from robots.base import Robot, UnreachableError
from robots.urdf import ArmDescription, RobotModelError

REPAIR_ATTEMPTS = 4


def robot_of(which) -> tuple[Robot, str]:
    """The robot of a request: a registry name, or its own URDF description (loaded once per
    description, robots.registry.custom); returns (robot, a note for a newly loaded one)."""
    if isinstance(which, ArmDescription):
        t0 = time.perf_counter()
        try:
            robot, cached = robots.registry.custom(which)
        except RobotModelError as e:
            raise InvalidRobot(f"robot.{e.element}: {e}", field=f"robot.{e.element}") from None
        took = time.perf_counter() - t0
        return robot, "" if cached else f"robot {robot.name} loaded from its URDF in {took:.2f} s"
    try:
        return robots.get(which), ""
    except KeyError:
        raise InvalidInput(
            f"unknown robot {which!r}; known: {', '.join(robots.names())}", field="robot"
        ) from None


def pendulum_of(liquid) -> Pendulum:
    """The equivalent pendulum of the first sloshing mode, or the explicit pendulum."""
    if isinstance(liquid, Pendulum):
        return liquid
    mode = slosh.modes(liquid, 1)[0]
    return Pendulum(mode.pendulum_length, mode.zeta, liquid.gravity)


def limits_of(robot: Robot, spec: PlanSpec) -> nlp.Limits:
    if not (math.isfinite(spec.velocity_scale) and 0.0 < spec.velocity_scale <= 1.0):
        raise Infeasible(
            f"velocity_scale must be in (0, 1], got {spec.velocity_scale!r}", field="velocity_scale"
        )
    if not (math.isfinite(spec.tilt_tolerance) and spec.tilt_tolerance > 0.0):
        raise Infeasible(
            f"tilt tolerance must be positive, got {math.degrees(spec.tilt_tolerance)!r} deg",
            field="tilt_tolerance",
        )
    if not (math.isfinite(spec.clearance_margin) and spec.clearance_margin >= 0.0):
        raise Infeasible(
            f"clearance margin must be >= 0, got {spec.clearance_margin!r} m",
            field="clearance_margin",
        )
    lim = nlp.Limits.of(
        robot,
        velocity_scale=spec.velocity_scale,
        clearance_margin=spec.clearance_margin,
        tilt_tolerance=spec.tilt_tolerance,
    )
    validate_limits(robot, lim)
    return lim


def validate_limits(robot: Robot, lim: nlp.Limits) -> None:
    """Contradictory limits are an Infeasible error naming the joint."""
    for j, name in enumerate(robot.joint_names):
        if not lim.position_lower[j] < lim.position_upper[j]:
            raise Infeasible(
                f"joint {name}: lower position limit {lim.position_lower[j]:.4f} rad is not below "
                f"the upper {lim.position_upper[j]:.4f} rad",
                field="limits",
            )
        for what, value in (("velocity", lim.velocity[j]), ("jerk", lim.jerk[j])):
            if not (math.isfinite(value) and value > 0.0):
                raise Infeasible(
                    f"joint {name}: {what} limit must be positive, got {value!r}", field="limits"
                )


def resolve(robot: Robot, end, reference, which: str, lim: nlp.Limits) -> np.ndarray:
    """Joint configuration of a start or goal (IK of a container pose, or joints as given)."""
    err = UnreachableStart if which == "start" else UnreachableGoal
    if isinstance(end, JointTarget):
        q = np.asarray(end.q, dtype=float)
        if q.shape != (robot.n_joints,):
            raise InvalidInput(
                f"{which}.joints must have {robot.n_joints} values "
                f"({', '.join(robot.joint_names)}), "
                f"got {q.size}",
                field=f"{which}.joints",
            )
        for j, name in enumerate(robot.joint_names):
            if not lim.position_lower[j] <= q[j] <= lim.position_upper[j]:
                raise err(
                    f"{which}: joint {name} = {q[j]:.4f} rad is outside its limits "
                    f"[{lim.position_lower[j]:.4f}, {lim.position_upper[j]:.4f}] rad",
                    field=f"{which}.joints",
                )
        tilt = float(robot.fk(q).tilt[0])
        if tilt > lim.tilt_tolerance:
            raise err(
                f"{which}: the container tilts {math.degrees(tilt):.2f} deg in this configuration "
                f"(tolerance {math.degrees(lim.tilt_tolerance):.2f} deg)",
                field=f"{which}.joints",
            )
        return q
    try:
        return robot.ik(end, reference=reference)
    except UnreachableError as e:
        pos = ", ".join(f"{x:.3f}" for x in end.position)
        raise err(f"{which} pose ({pos}) m, yaw {end.yaw:.3f} rad: {e}", field=which) from None


def endpoints(robot: Robot, spec: PlanSpec, lim: nlp.Limits) -> tuple[np.ndarray, np.ndarray]:
    """Start and goal joints (n_joints,) [rad] of a spec by IK, the goal on the start's branch."""
    q0 = resolve(robot, spec.start, None, "start", lim)
    return q0, resolve(robot, spec.goal, q0, "goal", lim)


def check_clear(robot: Robot, q: np.ndarray, spec: PlanSpec, which: str) -> None:
    """Start and goal must keep the clearance margin to every obstacle and to the floor."""
    err = StartInCollision if which == "start" else GoalInCollision
    a, b, radii = robot.capsules(q[None], spec.container)
    for o, obs in enumerate(spec.obstacles):
        c = capsule_clearance(a[0], b[0], radii, obs.a, obs.b, obs.radius)
        k = int(np.argmin(c))
        if c[k] < spec.clearance_margin:
            raise err(
                f"{which}: {robot.capsule_names[k]} is {c[k] * 1000:.1f} mm from obstacle {o} "
                f"(margin {spec.clearance_margin * 1000:.1f} mm)",
                field=f"obstacles[{o}]",
            )
    low = robot.lowest(a[0], b[0], radii)
    k = int(np.argmin(low))
    if low[k] < spec.floor:
        raise err(
            f"{which}: {robot.capsule_names[k]} reaches below the floor (z = {low[k]:.3f} m)",
            field=which,
        )


@dataclass(frozen=True)
class _Best:
    """An NLP solution that passed the dense check; ``limits``: the ones its NLP was solved with
    (the request's, or tightened where the path between the NLP's samples failed); ``notes``
    say how."""

    solution: nlp.Solution
    name: str
    limits: nlp.Limits
    notes: tuple[str, ...] = ()
    method: str = ""  # the suppression method that made the final motion ("auto" chooses)


def dense_check(robot: Robot, s: verify.Samples, spec: PlanSpec, lim: nlp.Limits, axes=None):
    """verify.check of a motion against the request's obstacles, floor and container (its axis
    against ``axes`` (m, 3) when a tilting compensation commands them)."""
    return verify.check(
        robot, s, spec.obstacles, lim, floor=spec.floor, container=spec.container, axes=axes
    )


def problem(robot: Robot, q0, qf, spec: PlanSpec, lim: nlp.Limits, **kw) -> nlp.Problem:
    """The NLP problem of a request: the obstacles any configuration could touch, the floor and
    the request's container."""
    near = reachable(robot, spec, lim.clearance_margin)
    return nlp.Problem(q0, qf, near, lim, floor=spec.floor, container=spec.container, **kw)


def reachable(robot: Robot, spec: PlanSpec, margin: float) -> tuple:
    """The obstacles that some configuration could come within ``margin`` of (with the request's
    container); the others cannot constrain the NLP (the dense check still tests every one)."""
    c, reach = robot.reach_centre, robot.reach(spec.container)
    return tuple(
        o for o in spec.obstacles if segment_distance(c, c, o.a, o.b) - o.radius <= reach + margin
    )


def solve_nlp(
    robot: Robot, q0, qf, spec: PlanSpec, lim: nlp.Limits, deadline: float
) -> list[_Best]:
    """Solve from every structured guess; the trajectories that pass the dense check, fastest
    first (distinct local optima: post-shaping may favour a slower one).

    The guesses are solved side by side (planner.workers) in two rounds: every coarse stage,
    then the full stage and the dense check of each distinct coarse optimum (a guess whose coarse
    stage meets an earlier guess's would only repeat its full stage: on the reference case two
    of the three guesses meet there)."""
    prob = problem(robot, q0, qf, spec, lim)
    near = prob.obstacles
    shape = nlp.Shape(robot.name, spec.segments, len(near))
    cands = guess.candidates(
        robot, q0, qf, spec.segments, lim.velocity, lim.jerk, near, spec.container
    )
    # a worker finds the robot by name: one the registry does not hold is solved here
    here = not _registered(robot)
    who = robot if here else robot.name
    pres = workers.map_ordered(
        _coarse_task, [(who, shape, prob, g, deadline) for _, g in cands], here=here
    )
    distinct = []
    for (name, g), pre in zip(cands, pres, strict=True):
        if not any(nlp.same_optimum(pre, k[2]) for k in distinct):
            distinct.append((name, g, pre))
    tasks = [(who, shape, prob, g, pre, spec, lim, deadline) for _, g, pre in distinct]
    found, last, statuses = [], None, []
    outs = workers.map_ordered(_full_task, tasks, here=here)
    for (name, _, _), (sol, checked) in zip(distinct, outs, strict=True):
        last = sol
        statuses.append(sol.stats.status)
        if checked is None:
            continue
        sol, used, rep, notes = checked
        if rep.ok and not any(
            abs(b.solution.trajectory.duration - sol.trajectory.duration) < 1e-4 for b in found
        ):
            found.append(_Best(sol, name, used, notes))
    if found:
        return sorted(found, key=lambda b: b.solution.trajectory.duration)
    if last is None or time.perf_counter() > deadline:
        raise DeadlineExceeded(f"no verified trajectory within the {spec.deadline:.1f} s deadline")
    worst = last.stats.worst
    where = (
        f"; worst violation: {worst.block} at {worst.label} ({worst.amount:.2e})" if worst else ""
    )
    few = spec.segments < defaults.SEGMENTS and bool(near)
    hint = (
        f"; {spec.segments} cubic segments may not keep the container upright round the "
        f"obstacles (on the seed reference case 3 and 4 find none): try {defaults.SEGMENTS} "
        "or more"
        if few
        else ""
    )
    field = "segments" if few else None
    if all(s is nlp.SolveStatus.INFEASIBLE for s in statuses):
        raise Infeasible(f"no trajectory satisfies every constraint{where}{hint}", field=field)
    raise SolverFailed(
        f"IPOPT found no verified solution from {len(statuses)} initial guesses "
        f"(last: {last.stats.return_status}){where}{hint}",
        field=field,
    )


def _registered(robot: Robot) -> bool:
    try:
        return robots.get(robot.name) is robot
    except KeyError:
        return False


def _robot(who) -> Robot:
    """A task's robot: its registry name (in a worker), or the robot itself (solved here)."""
    return robots.get(who) if isinstance(who, str) else who


def _coarse_task(task) -> nlp.Solution:
    """Round one of solve_nlp (in a worker): the coarse stage from one guess."""
    who, shape, prob, g, deadline = task
    return nlp.coarse_stage(_robot(who), shape, prob, g, deadline)


def _full_task(task) -> tuple:
    """Round two of solve_nlp (in a worker): the full stage from one coarse solution and, if it
    succeeded, the dense check (with its re-solves); returns (solution, checked or None)."""
    who, shape, prob, g, pre, spec, lim, deadline = task
    robot = _robot(who)
    sol = nlp.full_stage(robot, shape, prob, g, pre, deadline)
    if not sol.stats.success:
        return sol, None
    return sol, _verified(robot, shape, prob, sol, spec, lim, deadline)


def _tightened(used: nlp.Limits, lim: nlp.Limits, report: verify.Report) -> nlp.Limits | None:
    """The NLP's limits ``used`` tightened after its solution failed the dense check between the
    NLP's samples: the tilt tolerance scaled by the overshoot of the dense tilt over the request's
    (to TIGHTEN_TILT of it), the clearance margin raised by CLEARANCE_MARGIN (clearance or
    floor). None when a joint limit failed: the NLP bounds those soundly, no tightening mends it."""
    if not report.failures or not all(_geometric((f,)) for f in report.failures):
        return None
    out = used
    if any("tilt" in f for f in report.failures):
        scale = defaults.TIGHTEN_TILT * lim.tilt_tolerance / report.max_tilt
        out = replace(out, tilt_tolerance=out.tilt_tolerance * scale)
    if any("clearance" in f or "floor" in f for f in report.failures):
        out = replace(out, clearance_margin=out.clearance_margin + defaults.CLEARANCE_MARGIN)
    return out


def _verified(robot: Robot, shape: nlp.Shape, prob: nlp.Problem, sol, spec, lim, deadline):
    """The dense check of an NLP solution; one whose path fails between the NLP's samples (a
    tilt or a clearance the samples do not see) is solved again from itself with that bound
    tightened, at most NLP_TIGHTEN_ATTEMPTS times. Returns (solution, its NLP's limits, the
    report against the request's limits ``lim``, notes)."""
    used, notes = prob.limits, []

    def check(s):
        samples = verify.Samples.of_spline(s.trajectory)
        return dense_check(robot, samples, spec, lim)

    rep = check(sol)
    for _ in range(defaults.NLP_TIGHTEN_ATTEMPTS):
        tight = None if rep.ok or time.perf_counter() > deadline else _tightened(used, lim, rep)
        if tight is None:
            break
        built, hit = nlp.get(robot, shape)
        again = built.solve(replace(prob, limits=tight), sol.trajectory, hit, deadline=deadline)
        if not again.stats.success:
            break
        notes.append(
            f"NLP solved again with tilt tolerance {math.degrees(tight.tilt_tolerance):.3f} deg "
            f"and clearance margin {tight.clearance_margin * 1000:.0f} mm "
            f"({'; '.join(rep.failures)} between its samples)"
        )
        sol, used, rep = again, tight, check(again)
    return sol, used, rep, tuple(notes)


def resolve_with(robot: Robot, q0, qf, spec: PlanSpec, lim: nlp.Limits, warm, deadline: float):
    """One solve warm-started from a previous trajectory (a repair with other limits)."""
    prob = problem(robot, q0, qf, spec, lim)
    built, hit = nlp.get(robot, nlp.Shape(robot.name, spec.segments, len(prob.obstacles)))
    sol = built.solve(prob, warm, cache_hit=hit, deadline=deadline)
    if sol.stats.status is nlp.SolveStatus.TIME_LIMIT:
        raise DeadlineExceeded(f"repair solve stopped at the {spec.deadline:.1f} s deadline")
    if not sol.stats.success:
        raise SolverFailed(f"repair solve failed: {sol.stats.return_status}")
    return sol.trajectory


def _fine_dt(sample_period: float) -> tuple[float, int]:
    k = max(int(math.ceil(sample_period / defaults.VERIFY_DT - 1e-9)), 1)
    return sample_period / k, k


def _derivatives(q: np.ndarray, dt: float) -> verify.Samples:
    """Velocities, accelerations and jerks of a sampled path at rest at both ends (central
    differences on a grid padded with the resting ends)."""
    pad = np.vstack([np.repeat(q[:1], 3, axis=0), q, np.repeat(q[-1:], 3, axis=0)])
    qd = np.gradient(pad, dt, axis=0)
    qdd = np.gradient(qd, dt, axis=0)
    qddd = np.gradient(qdd, dt, axis=0)
    inner = slice(3, 3 + q.shape[0])
    t = dt * np.arange(q.shape[0])
    return verify.Samples(t, q, qd[inner], qdd[inner], qddd[inner])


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


def yaw_travel(robot: Robot, s: verify.Samples) -> float:
    """Net yaw of a motion [rad], unwrapped along the whole path (it may exceed pi)."""
    yaw = np.unwrap(robot.fk(s.q).yaw)
    return float(yaw[-1] - yaw[0])


def vertical_acceleration(z: np.ndarray, dt: float, filt=None) -> np.ndarray:
    """(m,) the container's vertical acceleration [m/s^2] from its heights z (m,) [m] on a grid
    of dt [s] (second differences), the heights first smoothed by ``filt`` if given."""
    if filt is not None:
        z = shaping.shape(z, dt, filt)
    return np.gradient(np.gradient(z, dt), dt)


def motion_band(spec: PlanSpec, pend: Pendulum, z_acc: np.ndarray) -> band.Band:
    """The band a motion with vertical accelerations z_acc must be calm over (planner.band)."""
    return band.of_motion(spec.suppression.omega_range, pend.omega, z_acc, pend.gravity)


def band_sways(robot: Robot, q: np.ndarray, dt: float, pend: Pendulum, omegas) -> list:
    """The simulated sway of a motion with the pendulum detuned to each of ``omegas`` [rad/s]."""
    return [_sway(robot, q, dt, band.detuned(pend, w)) for w in omegas]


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
    p_sh = np.vstack([p_sh, np.repeat(p_sh[-1:], n - p_sh.shape[0], axis=0)])
    y_sh = np.concatenate([y_sh, np.repeat(y_sh[-1:], n - y_sh.shape[0])])
    if spec.suppression.decomposition == "wrist_and_yaw":
        heading = np.stack([np.cos(y_sh), np.sin(y_sh), np.zeros_like(y_sh)], axis=1)
        p_sh = p_sh + robot.hand_length * heading
    try:
        q = robot.ik_path(p_sh, y_sh, reference=s.q[0])
    except UnreachableError as e:
        raise VerificationFailed(f"the shaped path leaves the workspace: {e}") from None
    return _derivatives(q, dt)


def _limit_ratio(final: verify.Samples, lim) -> np.ndarray:
    """Per sample, the largest of |q'| / limit, (|q''| / limit)^(1/2) and (|jerk| / limit)^(1/3)
    over the joints: the factor by which time must stretch there (a stretch c divides q' by c,
    q'' by c^2 and the jerk by c^3)."""
    return np.maximum.reduce(
        [
            np.max(np.abs(final.qd) / lim.velocity, axis=1),
            np.max(np.abs(final.qdd) / lim.accel, axis=1) ** (1 / 2),
            np.max(np.abs(final.qddd) / lim.jerk, axis=1) ** (1 / 3),
        ]
    )


def uniform_need(report: verify.Report) -> float:
    """The uniform slow-down that brings a motion within its velocity and jerk limits (a stretch
    c divides q' by c and the jerk by c^3), with 1 % to spare."""
    acc = 0.0 if report.acceleration_ratio is None else float(report.acceleration_ratio.max())
    return 1.01 * max(
        float(report.velocity_ratio.max()), acc**0.5, float(report.jerk_ratio.max()) ** (1 / 3)
    )


def _geometric(failures) -> bool:
    """Whether a dense check failed on the path itself (clearance, floor, tilt), which no
    re-timing mends, rather than on a velocity or jerk limit only."""
    return any(w in f for f in failures for w in ("clearance", "floor", "tilt"))


def _box(x: np.ndarray, width: int) -> np.ndarray:
    return np.convolve(x, np.ones(width + 1) / (width + 1), mode="same")


def retime_for_shaping(robot, traj, spec, lim, pend, dt, trans, rot, window: int, deadline: float):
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
    fastest verified motion whose simulated residual is at most SHAPE_RETIME_RESIDUAL_GROWTH
    times that of the first verified one (slowed only) is kept.

    Returns (final, report, unshaped, iterations, sway) of that motion, or None (also when the
    shaped path loses clearance: that repair is a re-solve).
    """
    n = int(round(traj.duration / dt)) + 1
    sigma = np.ones(n)
    width = max(int(round(defaults.SHAPE_RETIME_SMOOTHING / dt)), 1)
    margin = 1.0 + defaults.SHAPE_RETIME_MARGIN
    if isinstance(trans, shaping.Shaper):
        impulses = list(zip(trans.amplitudes, trans.times, strict=True))
    else:  # a filter (the exponential one): its taps on the grid are its impulses
        taps = trans.kernel(dt)
        impulses = [(a, i * dt) for i, a in enumerate(taps) if a > 0.0]
    found = []  # verified motions, each faster than the one before

    def shaped(stretch):
        u = _derivatives(spline.warped(traj, stretch, dt, spec.sample_period), dt)
        return post_shape(robot, u, spec, dt, trans, rot), u

    for it in range(1, defaults.SHAPE_RETIME_ITERATIONS + 1):
        if time.perf_counter() > deadline:
            break
        try:
            final, unshaped = shaped(sigma)
            ratio = _limit_ratio(final, lim)
            peak = float(ratio.max())
            if peak < 1.0 + defaults.SHAPE_RETIME_FINISH:
                trial = (final, unshaped) if peak <= 1.0 else shaped(sigma * peak * margin)
                report = dense_check(robot, trial[0], spec, lim)
                if report.ok and (not found or trial[0].times[-1] < found[-1][0].times[-1]):
                    found.append((trial[0], report, trial[1], it))
                elif _geometric(report.failures):
                    break
        except VerificationFailed:  # the shaped path left the workspace
            break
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
        step = np.interp(spline.warp_clock(sigma, dt), t, _box(_box(step, width), width))
        sigma = np.maximum(sigma * np.exp(step), defaults.SHAPE_RETIME_MIN)
        sigma = _box(np.pad(sigma, width, mode="edge"), width)[width:-width]
    if not found:
        return None
    first = _sway(robot, found[0][0].q, dt, pend)
    allowed = defaults.SHAPE_RETIME_RESIDUAL_GROWTH * first.residual
    for cand in reversed(found[1:]):  # fastest first
        sway = _sway(robot, cand[0].q, dt, pend)
        if sway.residual <= allowed:
            return (*cand, sway)
    return (*found[0], first)


def timed_for_shaping(robot, traj, spec, lim, pend, dt, trans, rot, need, limit_sway, deadline):
    """Repair of a shaped motion that exceeds a velocity or jerk limit: the re-timing of the
    NLP's path whose shaped motion ends first (planner.shapetime), within the uniform slow-down
    ``need`` that would hold the limits. Returns ((final, report, timing, sway), "") once the
    dense check passes and the simulated residual is at most ``limit_sway`` [rad], else
    (None, why not)."""
    try:
        timing = shapetime.fastest(robot, traj, trans, rot, lim, 0.5 * pend.period, need, deadline)
    except UnreachableError:
        return None, "the re-timing NLP's guess left the workspace"
    if timing.status not in (nlp.SolveStatus.SOLVED, nlp.SolveStatus.ACCEPTABLE):
        worst = timing.worst
        where = "" if worst is None else f", worst: {worst.block} row at {worst.label}"
        return None, (
            f"the re-timing NLP ended {timing.status.value} after {timing.iterations} "
            f"iterations{where}"
        )
    k = _fine_dt(spec.sample_period)[1]  # dense samples per returned one
    n = k * int(math.ceil(timing.duration / (k * dt) - 1e-9))
    times = dt * np.arange(n + 1)
    final = verify.Samples(times, *timing.evaluate(times))
    report = dense_check(robot, final, spec, lim)
    if not report.ok:
        return None, f"the re-timing NLP's motion failed the dense check ({report.failures[0]})"
    sway = _sway(robot, final.q, dt, pend)
    if sway.residual > limit_sway:
        return None, (
            f"the re-timing NLP's motion ({final.times[-1]:.3f} s) was refused: residual "
            f"{sway.residual_deg:.3f} deg over {math.degrees(limit_sway):.3f}"
        )
    return (final, report, timing, sway), ""


def repair_shaped(robot, traj, spec, lim, pend, dt, shapers, shaped, need, deadline):
    """The faster of the two re-timings of the NLP motion for a shaped motion ``shaped`` that
    breaks a velocity or jerk limit: the NLP of planner.shapetime (tried when the uniform
    slow-down ``need`` is at most MAX_UNIFORM_STRETCH, its residual held to
    SHAPE_RETIME_RESIDUAL_GROWTH x that of ``shaped``) and the fixed-point iteration of
    retime_for_shaping. Returns (final, report, sway, what was done) or None.

    Measured on the reference case (with the post): the NLP's motion is 6-12 % faster with ZV,
    ZVD and EI on the seed pendulum and container, but only with ZVD on the pendulum (3.670
    against 3.890 s) is its residual within that bound (bench/methods.py). The NLP is
    skipped when the deadline leaves less than SHAPE_TIMING_SOLVE_BUDGET seconds, plus
    SHAPE_TIMING_BUILD_BUDGET when it is not built yet (a build cannot be stopped; it is then
    built in the background for the next request of the same structure)."""
    trans, rot, window = shapers
    found = []
    retimed = retime_for_shaping(robot, traj, spec, lim, pend, dt, trans, rot, window, deadline)
    if retimed is not None:
        final, report, _, iterations, sway = retimed
        how = (
            f"re-timed the NLP motion before shaping ({iterations} iterations; slowed where the "
            f"shaped motion was too fast, sped up where it had headroom)"
        )
        found.append((final, report, sway, how))
    if need > defaults.MAX_UNIFORM_STRETCH:
        return found[0] if found else None
    half = 0.5 * pend.period
    budget = defaults.SHAPE_TIMING_SOLVE_BUDGET
    ready = shapetime.is_built(robot, traj, trans, rot, half, need)
    if not ready:
        budget += defaults.SHAPE_TIMING_BUILD_BUDGET
    left = deadline - time.perf_counter()
    if left < budget:  # a build cannot be stopped once under way
        if not ready:
            shapetime.build_in_background(robot, traj, trans, rot, half, need)
        if not found:
            return None
        final, report, sway, how = found[0]
        later = "" if ready else " (it is being built for the next request)"
        skipped = f"the re-timing NLP was skipped: {left:.1f} s of the deadline left"
        return final, report, sway, f"{how}; {skipped}, {budget:.0f} s needed{later}"
    limit = defaults.SHAPE_RETIME_RESIDUAL_GROWTH * _sway(robot, shaped.q, dt, pend).residual
    timed, why = timed_for_shaping(
        robot, traj, spec, lim, pend, dt, trans, rot, need, limit, deadline
    )
    if timed is not None:
        final, report, timing, sway = timed
        how = (
            f"re-timed the NLP path so that its shaped motion ends first within the limits "
            f"(an NLP on a {timing.h * 1000:.1f} ms grid, {timing.iterations} iterations)"
        )
        if found and found[0][0].times[-1] <= final.times[-1]:
            why = f"the re-timing NLP's motion ({final.times[-1]:.3f} s) was not faster"
        else:
            return final, report, sway, how
    if not found:
        return None
    final, report, sway, how = found[0]
    return final, report, sway, f"{how}; {why}"


def suppress_and_verify(robot, q0, qf, spec, lim, pend, cand: _Best, dt, deadline):
    """Suppression of one NLP solution, verified; repaired when it fails. A joint too fast after
    shaping re-times the unshaped motion (repair_shaped; a uniform slow-down if that finds
    nothing); lost clearance re-solves the NLP with a larger margin."""
    notes = [] if cand.name == "straight" else [f"initial guess: {cand.name}"]
    notes += cand.notes
    original = verify.Samples.of_spline(cand.solution.trajectory.on_grid(spec.sample_period), dt)
    traj, margin = cand.solution.trajectory, cand.limits.clearance_margin
    stretch = 1.0
    shaping_on = spec.suppression.method == "shape"
    if shaping_on:  # designed once, for the NLP's own timing
        trans, rot, chosen = _shapers(robot, spec, pend, original)
        notes += [chosen] if chosen else []
        wrist = spec.suppression.decomposition == "wrist_and_yaw"
        extra = 2 * yaw_smoothing(robot, original, rot) if wrist else 0.0
        window = int(math.ceil((max(trans.duration, rot.duration) + extra) / dt))
    for attempt in range(REPAIR_ATTEMPTS + 1):
        if traj is cand.solution.trajectory and stretch == 1.0:
            unshaped = original  # the NLP solution as solved: already sampled above
        elif stretch == 1.0:
            unshaped = verify.Samples.of_spline(traj.on_grid(spec.sample_period), dt)
        else:
            slow = np.full(int(round(traj.duration / dt)) + 1, stretch)
            unshaped = _derivatives(spline.warped(traj, slow, dt, spec.sample_period), dt)
        try:
            final = post_shape(robot, unshaped, spec, dt, trans, rot) if shaping_on else unshaped
            report = dense_check(robot, final, spec, lim)
            failures = report.failures
        except VerificationFailed as e:
            report, failures = None, (str(e),)
        if not failures:
            return cand, final, original, report, notes, None
        if attempt == REPAIR_ATTEMPTS or time.perf_counter() > deadline:
            break
        limits_only = report is not None and not _geometric(failures)
        need = uniform_need(report) if report is not None else math.inf
        if limits_only and shaping_on and stretch == 1.0:
            repaired = repair_shaped(
                robot, traj, spec, lim, pend, dt, (trans, rot, window), final, need, deadline
            )
            if repaired is not None:
                final, report, sway, how = repaired
                notes.append(
                    f"repair {attempt + 1}: {how}, {final.times[-1] - original.times[-1]:+.3f} s "
                    f"with the shaper ({'; '.join(failures)})"
                )
                return cand, final, original, report, notes, sway
        if limits_only:
            if stretch * need > defaults.MAX_UNIFORM_STRETCH:
                failures = (
                    f"only a {stretch * need:.1f} x slow-down would hold the limits (at most "
                    f"{defaults.MAX_UNIFORM_STRETCH:.1f} x is tried)",
                    *failures,
                )
                break
            stretch *= need
            notes.append(
                f"repair {attempt + 1}: slowed the NLP motion uniformly by {stretch:.3f} "
                f"({'; '.join(failures)})"
            )
        else:
            margin += defaults.CLEARANCE_MARGIN
            tight = replace(cand.limits, clearance_margin=margin)
            traj = resolve_with(robot, q0, qf, spec, tight, traj, deadline)
            stretch = 1.0
            notes.append(
                f"repair {attempt + 1}: re-solved with clearance margin {margin * 1000:.0f} mm "
                f"({'; '.join(failures)})"
            )
    raise VerificationFailed(
        f"no verified trajectory after {attempt} repair{'' if attempt == 1 else 's'}: "
        + "; ".join(failures)
    )


def retime_and_verify(robot, spec, lim, pend, cand: _Best, dt, deadline):
    """Method "dp" (seed 002): re-time the NLP's path so that the pendulum ends at rest. The
    horizon grows from the NLP's duration in quarter periods; the first re-timing whose joint
    motion passes the dense check and whose simulated residual is within the tolerance wins."""
    traj = cand.solution.trajectory
    original = verify.Samples.of_spline(traj.on_grid(spec.sample_period), dt)
    tol = math.radians(spec.suppression.residual_tolerance_deg)
    step = max(pend.period / 4, spec.sample_period)
    tried = []
    asked, ends, band_tol = spec.suppression.omega_range, (), math.inf
    if asked is not None:  # calm over the request's band: pendulums at its ends in the penalty
        ends = tuple(band.detuned(pend, w) for w in asked)
        band_tol = defaults.SWAY_MODEL_FRACTION * _band_allowance(robot, original, dt, pend, tol)
    for k in range(1, (2 if ends else 1) * defaults.DP_HORIZONS + 1):
        if time.perf_counter() > deadline:
            raise DeadlineExceeded(
                f"dp: no re-timing passed within the {spec.deadline:.1f} s deadline "
                f"({'; '.join(tried) or 'none tried'})"
            )
        n = math.ceil((traj.duration + k * step) / spec.sample_period - 1e-9)
        horizon = n * spec.sample_period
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
        sway = _sway(robot, q, dt, pend)
        if sway.residual > tol:
            tried.append(
                f"{horizon:.2f} s: simulated residual {math.degrees(sway.residual):.3f} deg"
            )
            continue
        notes = [*cand.notes, f"dp: re-timed over {horizon:.2f} s in {ret.iterations} iterations"]
        if ends:
            notes.append(
                f"dp: calm over {asked[0]:.2f}-{asked[1]:.2f} rad/s (model residual at its ends "
                + ", ".join(f"{math.degrees(b):.3f}" for b in ret.band_sway)
                + " deg)"
            )
        return cand, final, original, report, notes, sway
    raise VerificationFailed(
        "dp: no re-timing of the NLP path met the limits and the residual tolerance "
        f"({'; '.join(tried)})"
    )


def sway_bound(spec: PlanSpec, pend: Pendulum) -> float:
    """The "nlp" bound on each horizontal sway component in transit [rad]: the request's (else
    SWAY_PEAK_DEG), and for a container at most the rim rule's (planner.spill.allowed_sway: the
    pendulum's wave keeps the spill margin below the rim), divided by sqrt 2 since both
    components together reach up to sqrt 2 times the bound."""
    bound = _requested_sway(spec)
    if isinstance(spec.liquid, slosh.Container):
        rim = spill.allowed_sway(spec.liquid, spec.spill_margin) / math.sqrt(2)
        bound = min(bound, rim)
    return bound


def _requested_sway(spec: PlanSpec) -> float:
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


def sway_model(spec: PlanSpec, pend: Pendulum) -> nlp.SwayModel:
    """The pendulum of method "nlp" for a request, before any correction by the simulator."""
    tol = math.radians(spec.suppression.residual_tolerance_deg)
    return nlp.SwayModel(
        pend.omega,
        pend.damping_ratio,
        pend.length,
        defaults.SWAY_MODEL_FRACTION * tol,
        sway_bound(spec, pend),
    )


def sway_warm_start(
    robot: Robot, prob: nlp.Problem, traj: spline.SplineTrajectory, n: int, deadline=math.inf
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
    plain, hit = nlp.get(robot, nlp.Shape(robot.name, n, len(prob.obstacles)))
    sol = plain.solve(prob, start, cache_hit=hit, deadline=deadline)
    return sol.trajectory if sol.stats.success else start


def _band_allowance(robot: Robot, original: verify.Samples, dt: float, pend: Pendulum, tol):
    """The residual [rad] a motion robust over a band may leave at the band's ends: ROBUST_RESIDUAL
    of the unsuppressed motion's simulated residual, at least the tolerance ``tol`` [rad]."""
    return max(tol, defaults.ROBUST_RESIDUAL * _sway(robot, original.q, dt, pend).residual)


def sway_and_verify(robot, q0, qf, spec, lim, pend, cand: _Best, dt, deadline):
    """Method "nlp": the trajectory NLP with the container's pendulum inside, on
    ``SWAY_SEGMENTS`` segments whatever the request's, warm-started from the plain NLP solution
    (brought to those segments and solved plain first). The pendulum model is linear; the
    simulated nonlinear one corrects its end state (the simulated minus the modelled) and the NLP
    is solved again from its own primal-dual solution, until the simulated residual is below
    ``SWAY_ACCEPT_FRACTION`` of the tolerance. Returned: the last solution that passed the dense
    check with a simulated residual within the tolerance."""
    k = int(round(spec.sample_period / dt))
    n = defaults.SWAY_SEGMENTS
    prob = problem(robot, q0, qf, spec, cand.limits)
    near = prob.obstacles
    warm = sway_warm_start(robot, prob, cand.solution.trajectory, n, deadline)
    notes = [*cand.notes, f"nlp: pendulum inside the NLP, {n} segments"]
    asked = spec.suppression.omega_range
    shape = nlp.Shape(robot.name, n, len(near), sway=True, sway_band=0 if asked is None else 2)
    built, hit = nlp.get(robot, shape)
    tol = math.radians(spec.suppression.residual_tolerance_deg)
    model = sway_model(spec, pend)
    original = verify.Samples.of_spline(cand.solution.trajectory.on_grid(spec.sample_period), dt)
    allowed, ends = math.inf, []
    if asked is not None:  # robust over the request's band: its two ends near rest too
        allowed = _band_allowance(robot, original, dt, pend, tol)
        ends = [band.detuned(pend, w) for w in asked]
        # the band models are linear and get no correction: a margin below the allowance
        model = replace(
            model, band=tuple(asked), band_residual=defaults.BAND_MODEL_FRACTION * allowed
        )
        notes.append(
            f"nlp: robust over {asked[0]:.2f}-{asked[1]:.2f} rad/s (pendulums at both ends "
            f"within {math.degrees(allowed):.3f} deg, {100 * defaults.ROBUST_RESIDUAL:.0f} % of "
            f"the unsuppressed residual)"
        )
    sol, passed, tried = None, None, []
    for attempt in range(defaults.SWAY_CORRECTIONS + 1):
        if time.perf_counter() > deadline:
            tried.append("deadline reached")
            break
        # the first solve from the plain motion, else from it slowed down (IPOPT can stall
        # from one and not the other); corrections from the previous primal-dual solution
        starts = (warm, warm.time_scaled(defaults.SWAY_RETRY_SLOWDOWN)) if sol is None else (warm,)
        if sol is None and asked is not None:  # robust: IPOPT stalls from the plain motion on
            starts = starts[::-1]  # the seed cup and converges from the slowed one
        for i, start in enumerate(starts):
            # each start gets its share of the time left: IPOPT can stall from one start (the
            # seed cup over a +-10 % band from the plain motion) and converge from the next
            left = deadline - time.perf_counter()
            last = i == len(starts) - 1
            share = time.perf_counter() + (
                left if last else min(left / 2, defaults.SWAY_START_BUDGET)
            )
            sol_k = built.solve(
                replace(prob, sway=model), start, cache_hit=hit, warm=sol, deadline=share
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
        report = dense_check(robot, final, spec, lim)
        sway = _sway(robot, final.q, dt, pend)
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
        if not report.failures and residual <= tol and (band_ok or passed is None):
            passed = (_Best(sol, cand.name, cand.limits), final, original, report, sway)
            if residual <= defaults.SWAY_ACCEPT_FRACTION * tol and band_ok:
                break
        offset = _sway_end_state(robot, sol.trajectory, pend) - built.sway_states(sol.x, model)[-1]
        model = replace(model, offset=offset)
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
    best, final, original, report, sway = passed
    return best, final, original, report, notes + tried, sway


def _sway_grid(robot: Robot, q: np.ndarray, dt: float, axes: bool = False) -> tuple:
    """The container path of a dense motion on a grid of at most 10 ms: times (m,) [s],
    positions (m, 3) [m] (and with ``axes`` the container axes (m, 3))."""
    step = max(int(round(0.01 / dt)), 1)
    qs = q[::step]
    if (q.shape[0] - 1) % step:
        qs = np.vstack([qs, q[-1:]])
    kin = robot.fk(qs)
    t = dt * step * np.arange(qs.shape[0])
    if axes:
        return t, kin.container_position, kin.container_rotation[:, :, 2]
    return t, kin.container_position


def _sway(robot: Robot, q: np.ndarray, dt: float, pend: Pendulum):
    """Simulated sway of the container's pendulum, on a grid of at most 10 ms."""
    return simulate(*_sway_grid(robot, q, dt), pend)


def liquid_check(robot: Robot, q: np.ndarray, dt: float, spec: PlanSpec, sway):
    """The rim rule on a final motion (planner.spill): the wave of the request's container,
    from its simulated sway ``sway`` and the multi-mode model; None for a pendulum only (no rim
    to check)."""
    if not isinstance(spec.liquid, slosh.Container):
        return None
    t, pos, axes = _sway_grid(robot, q, dt, axes=True)
    wave = spill.wave(t, pos, sway, spec.liquid, axes=axes if spec.suppression.tilt else None)
    return spill.check(wave, spec.liquid, spec.spill_margin)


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
        outcome = (*outcome[:5], _sway(robot, outcome[1].q, dt, pend))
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


def _slowed(candidates, slow: float) -> list:
    """The NLP candidates, each motion ``slow`` times slower (accelerations 1 / slow^2)."""
    return [
        replace(c, solution=replace(c.solution, trajectory=c.solution.trajectory.time_scaled(slow)))
        for c in candidates
    ]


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
    motion = _derivatives(q, dt)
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
            or _geometric(report.failures)
            or spec.suppression.method == "nlp"  # its timing is its own: a slower NLP
            # motion does not slow it
        ):
            break
        slow *= min(max(1.02 * uniform_need(report), 1.05), defaults.TILT_MAX_SLOWDOWN)
        notes.append(
            f"tilt: {'; '.join(report.failures)}; planned again from the NLP motion "
            f"{slow:.2f} x slower"
        )
        outcome = run_method(
            robot, q0, qf, spec, lim, pend, _slowed(candidates, slow), dt, deadline
        )
    raise VerificationFailed(
        f"tilt: no tilted motion passed the dense check ({'; '.join(report.failures)})"
    )


def _gentler(spec: PlanSpec, pend: Pendulum, candidates, slow: float, sway_scale: float):
    """The request and NLP candidates of a run that raises a lower wave: each candidate's
    motion ``slow`` times slower (accelerations 1 / slow^2: what "shape", "dp" and "none"
    start from), and "nlp"'s bound on the sway in transit scaled by ``sway_scale``."""
    cands = _slowed(candidates, slow)
    if spec.suppression.method == "nlp":
        bound = math.degrees(sway_bound(spec, pend) * sway_scale)
        spec = replace(spec, suppression=replace(spec.suppression, max_sway_deg=bound))
    return spec, cands


def _rim_bound(spec: PlanSpec, pend: Pendulum) -> float | None:
    """The "nlp" sway bound [rad] when the rim rule, not the request or the default, sets it."""
    if spec.suppression.method != "nlp" or not isinstance(spec.liquid, slosh.Container):
        return None
    bound = sway_bound(spec, pend)
    return bound if bound < _requested_sway(spec) else None


def check_freeboard(spec: PlanSpec) -> None:
    """Every motion raises some wave: a freeboard not above the spill margin keeps none in."""
    if not (math.isfinite(spec.spill_margin) and spec.spill_margin >= 0.0):
        raise InvalidInput(
            f"spill_margin must be >= 0, got {spec.spill_margin!r} m", field="spill_margin"
        )
    c = spec.liquid
    if isinstance(c, slosh.Container) and c.freeboard <= spec.spill_margin:
        raise WouldSpill(
            f"the freeboard ({c.freeboard * 1000:.1f} mm: height {c.height} m - fill_height "
            f"{c.fill_height} m) is not above the spill_margin ({spec.spill_margin * 1000:.1f} "
            "mm): no motion keeps the liquid in",
            field="liquid.container.height",
        )


def keep_in(robot, q0, qf, spec: PlanSpec, lim, pend, candidates, dt, deadline):
    """run_method, then the rim rule: a motion whose wave would reach the rim less the spill
    margin is planned again gentler (the linear model's wave scales with the accelerations, so
    the NLP motion is slowed by 1.05 sqrt(wave / allowed) and "nlp"'s sway bound lowered by
    1.05 wave / allowed), at most SPILL_ATTEMPTS times. Returns (outcome, spill report or None,
    notes); raises WouldSpill when no verified motion keeps the liquid in."""
    try:
        outcome, notes = run_tilted(robot, q0, qf, spec, lim, pend, candidates, dt, deadline)
    except VerificationFailed as e:
        rim = _rim_bound(spec, pend)
        if rim is None:
            raise
        raise WouldSpill(
            f"nlp: no verified motion holds the sway to {math.degrees(rim):.2f} deg, which keeps "
            f"the wave {spec.spill_margin * 1000:.1f} mm below the rim ({e})"
        ) from None
    report = liquid_check(robot, outcome[1].q, dt, spec, outcome[5])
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
        notes.append(f"spill: {report.message()}; planned again {how}")
        gentle_spec, cands = _gentler(spec, pend, candidates, slow, scale)
        try:
            outcome, more = run_tilted(robot, q0, qf, gentle_spec, lim, pend, cands, dt, deadline)
            notes += more
        except (VerificationFailed, SolverFailed, DeadlineExceeded) as e:
            raise WouldSpill(f"{report.message()}; a gentler motion failed: {e}") from None
        report = liquid_check(robot, outcome[1].q, dt, spec, outcome[5])
    raise WouldSpill(f"{report.message()}, after {defaults.SPILL_ATTEMPTS} gentler plans")


def plan(spec: PlanSpec) -> PlanResult:
    """Plan, suppress, verify: a trajectory is returned only after every check passed."""
    t_begin = time.perf_counter()
    deadline = t_begin + spec.deadline
    if spec.suppression.decomposition not in DECOMPOSITIONS:
        raise InvalidInput(
            f"suppression.decomposition {spec.suppression.decomposition!r} is not available; "
            f"use one of {DECOMPOSITIONS}",
            field="suppression.decomposition",
        )
    if spec.suppression.method not in METHODS:
        raise InvalidInput(
            f"suppression.method {spec.suppression.method!r} is not available; "
            f"use one of {METHODS}",
            field="suppression.method",
        )
    robot, loaded = robot_of(spec.robot)
    if spec.segments is None:
        spec = replace(spec, segments=robot.default_segments)
    lim = limits_of(robot, spec)
    pend = pendulum_of(spec.liquid)
    check_freeboard(spec)
    q0, qf = endpoints(robot, spec, lim)
    check_clear(robot, q0, spec, "start")
    check_clear(robot, qf, spec, "goal")
    t_ik = time.perf_counter()
    if np.allclose(q0, qf, atol=1e-9):
        raise InvalidInput(
            "start and goal are the same configuration: nothing to plan", field="goal"
        )
    dt, k = _fine_dt(spec.sample_period)
    candidates = solve_nlp(robot, q0, qf, spec, lim, deadline)
    t_nlp = time.perf_counter()
    outcome, wave, spill_notes = keep_in(robot, q0, qf, spec, lim, pend, candidates, dt, deadline)
    t_suppression = time.perf_counter()
    best, final, unshaped, report, notes, sway = outcome
    notes = [*([loaded] if loaded else []), *notes, *spill_notes]
    if not best.solution.stats.cache_hit:
        took = best.solution.stats.build_time
        notes.append(f"the NLP of this problem shape was built for this request ({took:.1f} s)")
    if wave is None:
        notes.append("pendulum only: no container rim was given, so no wave height was checked")
    # without suppression (and no repair) the final motion is the unshaped one: simulated once
    sway_unshaped = sway if unshaped is final else _sway(robot, unshaped.q, dt, pend)
    kin = robot.fk(final.q)  # once, on the dense grid; the response takes every k-th sample
    axes = kin.container_rotation[:, :, 2]
    moving = sway.times <= sway.motion_end + 1e-12
    relative = tilt.relative_angles(
        sway.directions[moving],
        np.column_stack([np.interp(sway.times[moving], final.times, a) for a in axes.T]),
    )
    z_acc = vertical_acceleration(kin.container_position[:, 2], dt)
    w_lo, w_hi = slosh.frequency_band(pend.omega, z_acc, pend.gravity)
    robust = motion_band(spec, pend, z_acc)
    at_ends = band_sways(robot, final.q, dt, pend, (robust.low, robust.high))
    cap_a, cap_b, cap_r = robot.capsules(final.q[::k], spec.container)
    t_end = time.perf_counter()
    timings = {
        "ik": t_ik - t_begin,
        "nlp": t_nlp - t_ik,
        "suppression": t_suppression - t_nlp,
        "simulation": t_end - t_suppression,
        "total": t_end - t_begin,
    }
    metrics = Metrics(
        motion_time=float(final.times[-1]),
        motion_time_unshaped=float(unshaped.times[-1]),
        residual_sway_deg=sway.residual_deg,
        residual_sway_unshaped_deg=sway_unshaped.residual_deg,
        max_sway_deg=sway.peak_deg,
        min_clearance=report.min_clearance,
        max_velocity_ratio=float(report.velocity_ratio.max()),
        max_jerk_ratio=float(report.jerk_ratio.max()),
        max_tilt_deg=math.degrees(float(kin.tilt.max())),
        max_wave_height=None if wave is None else wave.wave.peak,
        residual_wave_height=None if wave is None else wave.wave.residual,
        freeboard=None if wave is None else wave.freeboard,
        max_relative_sway_deg=math.degrees(float(relative.max())),
        residual_sway_band_deg=tuple(h.residual_deg for h in at_ends),
    )
    method = best.method or spec.suppression.method
    return PlanResult(
        method=method,
        joint_names=robot.joint_names,
        times=final.times[::k],
        q=final.q[::k],
        qd=final.qd[::k],
        qdd=final.qdd[::k],
        container_positions=kin.container_position[::k],
        container_yaw=np.unwrap(kin.yaw)[::k],
        container_axes=axes[::k],
        knot_times=(
            best.solution.trajectory
            if method == "nlp"
            else best.solution.trajectory.on_grid(spec.sample_period)
        ).knot_times,
        knot_positions=best.solution.trajectory.positions,
        slosh_model=SloshModel(
            pend.omega, pend.damping_ratio, pend.length, w_lo, w_hi, robust.low, robust.high
        ),
        metrics=metrics,
        solver=best.solution.stats,
        notes=tuple(notes),
        timings=timings,
        capsule_names=robot.capsule_names,
        capsule_a=cap_a,
        capsule_b=cap_b,
        capsule_radii=cap_r,
        sway_times=sway.times,
        sway_deg=np.degrees(sway.angles),
        sway_unshaped_times=sway_unshaped.times,
        sway_unshaped_deg=np.degrees(sway_unshaped.angles),
        wave_times=np.zeros(0) if wave is None else wave.wave.times,
        wave_height=np.zeros(0) if wave is None else wave.wave.height,
    )


__all__ = ["plan", "PlannerError"]
