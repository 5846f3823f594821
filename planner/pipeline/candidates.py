"""Step 2 of a plan: the trajectory NLP from several structured initial guesses (solved side by
side in worker processes); every IPOPT success verified on the dense grid, tightened and solved
again where the path between the NLP's samples fails."""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, replace

import numpy as np

import robots
import robots.registry
from planner import (
    cache,
    defaults,
    guess,
    library,
    nlp,
    runtime,
    search,
    verify,
)
from planner.cancel import Cancel
from planner.errors import (
    DeadlineExceeded,
    Infeasible,
    PathBlocked,
    SolverFailed,
)
from planner.geometry import segment_distance
from planner.notes import Note
from planner.pipeline.checks import Candidate, dense_check
from planner.runtime import Runtime
from planner.spec import (
    PlanSpec,
)
from robots.base import Robot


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


SEARCHED = "path search"  # the name of the guess from planner.search
WARM = ", warm-started from a nearby plan"  # added to the name of a warm-started candidate


def warm_started(
    robot: Robot,
    q0,
    qf,
    spec: PlanSpec,
    lim: nlp.Limits,
    entry: library.Entry,
    deadline: float,
    rt: Runtime,
    cancel: Cancel | None = None,
) -> list[Candidate]:
    """The NLP solved once from a nearby plan's solution (planner.library) instead of from the
    structured guesses: its knots moved by the change of start and goal (blended linearly in
    time), its multipliers as they were. Returns the candidate if it passes the dense check
    (with its re-solves, as every candidate), else [] (the plan then solves from its guesses).
    It is solved where the NLP is built (Runtime.run): here if this process holds it, else in
    a worker, where the guesses of the nearby plan were solved."""
    prob = replace(problem(robot, q0, qf, spec, lim), limits=entry.limits)
    if len(prob.obstacles) != entry.shape.n_obstacles:
        return []
    here = not _registered(robot) or cache.key(robot, entry.shape) in rt.nlps
    moved = moved_knots(entry.solution.trajectory, q0 - entry.q0, qf - entry.qf)
    task = (robot if here else robot.name, entry.shape, prob, moved, entry.solution)
    sol, checked = rt.run(_warm_task, (*task, spec, lim, deadline), here, cancel)
    given_up(cancel)
    if checked is None:
        return []
    sol, used, rep, notes = checked
    if not rep.ok:
        return []
    text = (
        f"warm-started from a plan solved before, start and goal within "
        f"{math.degrees(entry.distance(q0, qf)):.2f} deg on every joint "
        f"({sol.stats.iterations} IPOPT iterations)"
    )
    notes = (Note("warm_start", text), *notes)
    return [
        Candidate(
            sol,
            entry.name + WARM,
            used,
            notes,
            retiming=entry.retiming,
            sway=entry.sway,
            dp=entry.dp,
        )
    ]


def remember(
    robot: Robot,
    q0,
    qf,
    spec: PlanSpec,
    lim: nlp.Limits,
    cand: Candidate,
    retiming,
    motion_time: float,
    rt: Runtime,
    sway: library.SwayStart | None = None,
    key=None,
    dp: library.DPStart | None = None,
) -> None:
    """Keep the candidate a verified plan came from in ``rt``'s library (planner.library), with
    what method "shape" did to it (``retiming``), method "nlp" solved from it (``sway``) or
    method "dp" re-timed (``dp``) and
    its final motion time [s], for its near repeats, under ``key`` (library.key of ``spec`` if
    None)."""
    n_obstacles = len(reachable(robot, spec, lim.clearance_margin))
    shape = nlp.Shape(robot.name, cand.solution.trajectory.n_segments, n_obstacles)
    entry = library.Entry(
        np.asarray(q0, dtype=float),
        np.asarray(qf, dtype=float),
        cand.solution,
        cand.name.removesuffix(WARM),
        cand.limits,
        shape,
        retiming=retiming,
        motion_time=motion_time,
        sway=sway,
        dp=dp,
    )
    key = library.key(robot, spec) if key is None else key
    rt.library.add(key, entry, warm=cand.name.endswith(WARM))


def moved_knots(traj, d0: np.ndarray, df: np.ndarray):
    """``traj`` with its knots moved by d0 at the start, df at the goal and the linear blend of
    the two (in time) between: a start for the NLP of a nearby start and goal."""
    s = (traj.knot_times / traj.duration)[:, None]
    return replace(
        traj,
        positions=traj.positions + (1.0 - s) * d0 + s * df,
    )


def solve_nlp(
    robot: Robot,
    q0,
    qf,
    spec: PlanSpec,
    lim: nlp.Limits,
    deadline: float,
    rt: Runtime | None = None,
    cancel: Cancel | None = None,
    more_segments: tuple[int, ...] = (),
) -> list[Candidate]:
    """Solve from every structured guess; the trajectories that pass the dense check, fastest
    first (distinct local optima: post-shaping may favour a slower one).

    The guesses are solved side by side (``rt``'s workers) in two rounds: every coarse stage,
    then the full stage and the dense check of each distinct coarse optimum (a guess whose coarse
    stage meets an earlier guess's would only repeat its full stage: on the reference case two
    of the three guesses meet there). Each round is a race (Runtime.race): once a guess has
    won it, the others go on for GUESS_GRACE_FACTOR times its time (at least GUESS_GRACE_MIN),
    then stop; a guess that slow has not been the fastest motion on any bench case, and on the
    UR5 example two of them ran to IPOPT's iteration limit (bench/racing.py).

    When no structured guess gives a verified motion round obstacles, the path search
    (planner.search) gives one more guess; a search that exhausts its lattice raises
    PathBlocked, naming the obstacle that stopped most of its poses. Then, while none is
    verified, the NLP is solved again on each of ``more_segments`` cubic segments (a request
    that leaves its segments to the planner: 6 segments cannot follow every detour), from the
    structured guesses and the search's path; the candidates' trajectories carry their
    segments."""
    rt = rt or runtime.default()
    prob = problem(robot, q0, qf, spec, lim)
    near = prob.obstacles
    # a worker finds the robot by name: one the registry does not hold is solved here
    here = not _registered(robot)
    who = robot if here else robot.name
    found, last, statuses, found_path = [], None, [], None
    for n in (spec.segments, *more_segments):
        if found or time.perf_counter() > deadline:
            break
        shape = nlp.Shape(robot.name, n, len(near))
        cands = guess.candidates(robot, q0, qf, n, lim.velocity, lim.jerk, near, spec.container)
        rounds = _Rounds(who, here, shape, prob, spec, lim, deadline, rt, cancel)
        if n != spec.segments and found_path is not None and found_path.waypoints is not None:
            cands.append(_searched_guess(found_path, n, lim))
        if n != spec.segments:
            cands = [(f"{name}, {n} segments", g) for name, g in cands]
        found, last_n, statuses_n = rounds.solve(cands)
        last, statuses = last_n or last, statuses + statuses_n
        if found or not near or found_path is not None or time.perf_counter() > deadline:
            continue
        found_path = _searched(robot, q0, qf, spec, lim, near, deadline, cancel)
        given_up(cancel)
        if found_path.exhausted:
            break
        if found_path.waypoints is not None:
            found, last_n, statuses_n = rounds.solve([_searched_guess(found_path, n, lim)])
            last, statuses = last_n or last, statuses + statuses_n
    if found:
        return sorted(found, key=lambda b: b.solution.trajectory.duration)
    if found_path is not None and found_path.exhausted:
        raise _blocked(spec, lim, near, found_path)
    unbuilt = last is not None and last.stats.return_status == nlp.NOT_BUILT
    if last is None or unbuilt or time.perf_counter() > deadline:
        why = (
            f" (its last try, on {last.trajectory.n_segments} cubic segments, needed an NLP "
            "whose build would have ended past it)"
            if unbuilt
            else ""
        )
        raise DeadlineExceeded(
            f"no verified trajectory within the {spec.deadline:.1f} s deadline{why}; send a "
            f"longer deadline (at most {defaults.MAX_DEADLINE:.0f} s)"
        )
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
    missed = (
        "; the path search found a collision-free path, so the scene is feasible and the NLP "
        "missed it"
        if found_path is not None and found_path.waypoints is not None
        else ""
    )
    raise SolverFailed(
        f"IPOPT found no verified solution from {len(statuses)} initial guesses "
        f"(last: {last.stats.return_status}){where}{hint}{missed}",
        field=field,
    )


def refine_shapes(robot: Robot, n_obstacles: int) -> list[nlp.Shape]:
    """The NLPs (coarse and full) that refine a candidate of ``robot`` round ``n_obstacles``
    obstacles on REFINE_SEGMENTS segments (none without obstacles, or when the robot's default
    has as many)."""
    if robot.default_segments >= defaults.REFINE_SEGMENTS or not n_obstacles:
        return []
    shape = nlp.Shape(robot.name, defaults.REFINE_SEGMENTS, n_obstacles)
    return [nlp.coarse(shape), shape]


def build_refinement(robot: Robot, spec: PlanSpec, rt: Runtime | None = None) -> None:
    """Build in this process the NLPs that would refine the candidates of ``spec`` (none when
    it sets its segments): a one-shot process (the CLI) has no later request to build them for
    in the background, as a server's plans do."""
    if spec.segments is None:
        n_obstacles = len(reachable(robot, spec, spec.clearance_margin))
        for shape in refine_shapes(robot, n_obstacles):
            nlp.get(robot, shape, rt)


def refined(
    robot: Robot,
    q0,
    qf,
    spec: PlanSpec,
    lim: nlp.Limits,
    cands: list[Candidate],
    t_begin: float,
    deadline: float,
    rt: Runtime,
    cancel: Cancel | None = None,
) -> list[Candidate]:
    """Step 2b (a request that leaves its segments to the planner, a method that refines):
    the fastest candidate ``cands[0]``, from the guesses or warm-started from a nearby plan,
    solved again on the segments of refine_shapes round the obstacles in reach (both stages,
    in this process) from its own spline split exactly (SplineTrajectory.refined): a feasible
    start in the larger NLP, whose extra knots let the path bend closer round the obstacles.
    It may take REFINE_TIME_FACTOR times the step before it (since ``t_begin``, at least
    REFINE_TIME_MIN).
    Returns ``cands`` with the refined candidate first if it passes the dense check and is
    faster. When this process has not built the two NLPs yet, they are built in the
    background for the requests after this one (a build takes seconds) and the candidate gets
    a note saying so. Nothing changes without obstacles, for a robot whose default has as many
    segments, or when the candidate has as many or more."""
    prob = problem(robot, q0, qf, spec, lim)
    best = cands[0]
    shapes = refine_shapes(robot, len(prob.obstacles))
    n = shapes[1].n_segments if shapes else 0
    if not shapes or best.solution.trajectory.n_segments >= n:
        return cands
    if not all(cache.key(robot, s) in rt.nlps for s in shapes):
        rt.in_background(lambda: [nlp.get(robot, s, rt) for s in shapes])
        text = (
            f"not refined on {n} cubic segments: the NLPs that refine a motion round "
            f"{len(prob.obstacles)} obstacles are being built for the requests after this one"
        )
        return [replace(best, notes=(*best.notes, Note("refinement_deferred", text))), *cands[1:]]
    now = time.perf_counter()
    budget = max(defaults.REFINE_TIME_MIN, defaults.REFINE_TIME_FACTOR * (now - t_begin))
    until = min(deadline, now + budget)
    rounds = _Rounds(robot, True, shapes[1], prob, spec, lim, until, rt, cancel)
    name = f"{best.name.removesuffix(WARM)}, refined on {n} segments"
    out, _, _ = rounds.solve([(name, best.solution.trajectory.refined(n))])
    given_up(cancel)
    before = best.solution.trajectory.duration
    warm = tuple(note for note in best.notes if note.kind == "warm_start")  # where it began
    faster = [
        replace(c, notes=(*warm, *c.notes))
        for c in out
        if c.solution.trajectory.duration < before - 1e-4
    ]
    return sorted([*faster, *cands], key=lambda b: b.solution.trajectory.duration)


@dataclass(frozen=True)
class _Rounds:
    """The two raced rounds of solve_nlp over a list of named guesses."""

    who: object
    here: bool
    shape: nlp.Shape
    prob: nlp.Problem
    spec: PlanSpec
    lim: nlp.Limits
    deadline: float
    rt: Runtime
    cancel: Cancel | None

    def solve(self, cands: list) -> tuple[list[Candidate], object, list]:
        """(verified candidates, the last full-stage solution or None, its statuses)."""
        head = (self.who, self.shape, self.prob)
        coarse = [(*head, g, self.deadline) for _, g in cands]
        pres = self.rt.race(_coarse_task, coarse, _coarse_won, _grace, self.here, self.cancel)
        given_up(self.cancel)
        distinct = []
        for (name, g), pre in zip(cands, pres, strict=True):
            if not any(nlp.same_optimum(pre, k[2]) for k in distinct):
                distinct.append((name, g, pre))
        rest = (self.spec, self.lim, self.deadline)
        tasks = [(*head, g, pre, *rest) for _, g, pre in distinct]
        found, last, statuses = [], None, []
        outs = self.rt.race(_full_task, tasks, _full_won, _grace, self.here, self.cancel)
        given_up(self.cancel)
        for (name, _, _), (sol, checked) in zip(distinct, outs, strict=True):
            last = sol
            statuses.append(sol.stats.status)
            if checked is None:
                continue
            sol, used, rep, notes = checked
            if rep.ok and not any(
                abs(b.solution.trajectory.duration - sol.trajectory.duration) < 1e-4 for b in found
            ):
                found.append(Candidate(sol, name, used, notes))
        return found, last, statuses


def _searched(robot, q0, qf, spec, lim, near, deadline, cancel) -> search.Found:
    """The path search (planner.search) round ``near``, clear by the NLP's margin and more."""
    scene = search.Scene(
        near, spec.container, spec.floor, lim.clearance_margin + search.SEARCH_CLEARANCE
    )
    return search.path(robot, q0, qf, scene, deadline, cancel)


def _searched_guess(found: search.Found, n: int, lim: nlp.Limits) -> tuple:
    """The named initial guess on ``n`` segments through the search's waypoints."""
    return SEARCHED, guess.through_waypoints(found.waypoints, n, lim.velocity, lim.jerk)


def _blocked(spec: PlanSpec, lim: nlp.Limits, near: tuple, found: search.Found) -> PathBlocked:
    """The error of a scene whose search exhausted its lattice."""
    field, what = None, ""
    if found.blocker is not None:
        i, capsule = found.blocker
        if i >= 0:
            index = next(j for j, o in enumerate(spec.obstacles) if o is near[i])
            field, what = f"obstacles[{index}]", f"obstacle {index} against the {capsule}"
        else:
            field, what = "floor", f"the floor against the {capsule}"
        what = f"; what stopped most of its poses: {what}"
    return PathBlocked(
        f"no collision-free path of upright container poses from start to goal: a search of "
        f"{found.poses} poses ({search.SEARCH_BEARINGS} bearings, reach and height every "
        f"{search.SEARCH_STEP * 1000:.0f} mm, {search.SEARCH_HEADINGS} hand headings, "
        f"{(lim.clearance_margin + search.SEARCH_CLEARANCE) * 1000:.0f} mm clearance) found none"
        f"{what}",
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


def given_up(cancel: Cancel | None) -> None:
    """DeadlineExceeded once the plan's request is given up (its ``cancel`` set)."""
    if cancel is not None and cancel.is_set():
        raise DeadlineExceeded("the plan was given up (its deadline passed or its client left)")


def _grace(elapsed: float) -> float:
    """How long [s] the other guesses of a round may go on once one has won (Runtime.race):
    GUESS_GRACE_FACTOR times the winner's time, at least GUESS_GRACE_MIN. On the UR5 example
    two full stages from solved coarse stages run to IPOPT's iteration limit (86 and 21 s on
    a slow day) while the third converges in 0.6 s; a round waits for its slowest task."""
    return max(defaults.GUESS_GRACE_MIN, defaults.GUESS_GRACE_FACTOR * elapsed)


def _coarse_won(pre: nlp.Solution) -> bool:
    return pre.stats.success


def _full_won(out: tuple) -> bool:
    _, checked = out
    return checked is not None and checked[2].ok


def _coarse_task(task, cancel=None, rt: Runtime | None = None) -> nlp.Solution:
    """Round one of solve_nlp (in a worker: its own runtime): the coarse stage from a guess,
    stopped once ``cancel`` is set."""
    who, shape, prob, g, deadline = task
    return nlp.coarse_stage(_robot(who), shape, prob, g, deadline, rt, cancel)


def _full_task(task, cancel=None, rt: Runtime | None = None) -> tuple:
    """Round two of solve_nlp (in a worker: its own runtime): the full stage from one coarse
    solution (stopped once ``cancel`` is set) and, if it succeeded, the dense check (with its
    re-solves); returns (solution, checked or None)."""
    who, shape, prob, g, pre, spec, lim, deadline = task
    robot = _robot(who)
    sol = nlp.full_stage(robot, shape, prob, g, pre, deadline, rt, cancel)
    return _checked(robot, shape, prob, sol, spec, lim, deadline, rt)


def _warm_task(task, cancel=None, rt: Runtime | None = None) -> tuple:
    """warm_started's solve (in a worker: its own runtime): the NLP from a kept solution
    ``kept`` with its knots ``moved`` and its multipliers, for at most WARM_MAX_ITER
    iterations; if that does not converge, from the moved knots alone (IPOPT's cold start);
    then, if it succeeded, the dense check (with its re-solves); returns (solution, checked or
    None) as _full_task.

    Measured on the reference case (method none, 6 segments, the goal moved 3-24 mm in 3 mm
    steps, in-process): from the multipliers 5, 7, 26, 114 iterations, then 360 (the iteration
    limit, 2.3-3.4 s) from 15 mm on; from the moved knots alone 13-19 iterations (0.07-0.10
    s) at every distance, the same 2.882-2.885 s motions."""
    who, shape, prob, moved, kept, spec, lim, deadline = task
    robot = _robot(who)
    built, hit = nlp.get(robot, shape, rt)
    start = replace(kept, x=built.pack(moved, prob))
    sol = built.solve(
        prob,
        moved,
        hit,
        warm=start,
        deadline=deadline,
        cancel=cancel,
        iterations=defaults.WARM_MAX_ITER,
    )
    if not sol.stats.success and not (cancel is not None and cancel.is_set()):
        first = sol.stats.iterations
        sol = built.solve(prob, moved, True, deadline=deadline, cancel=cancel)
        sol = replace(sol, stats=replace(sol.stats, iterations=first + sol.stats.iterations))
    if cancel is not None and cancel.is_set():  # given up: not worth its dense check
        return sol, None
    return _checked(robot, shape, prob, sol, spec, lim, deadline, rt)


def _checked(robot, shape, prob, sol, spec, lim, deadline, rt) -> tuple:
    """(solution, _verified's result), or (solution, None) when the solve failed: the end of
    every worker task that solves one NLP. A solve that stopped short of convergence with an
    iterate that is nearly feasible (BuiltNLP.salvaged) goes on as that iterate made
    consistent: the dense check decides, and the candidate's notes say so."""
    if not sol.stats.success:
        # only a solve that ran holds its NLP: a stage left unbuilt at the deadline must not be
        # built here (bench/scenes.py random scene 32 answered 11.7 s late)
        if not nlp.salvageable(sol):
            return sol, None
        kept = nlp.get(robot, shape, rt)[0].salvaged(sol, prob)
        if kept is None:
            return sol, None
        sol = kept
    return sol, _verified(robot, shape, prob, sol, spec, lim, deadline, rt)


def tightened(used: nlp.Limits, lim: nlp.Limits, report: verify.Report) -> nlp.Limits | None:
    """The NLP's limits ``used`` tightened after its solution failed the dense check between the
    NLP's samples: the tilt tolerance scaled by the overshoot of the dense tilt over the request's
    (to TIGHTEN_TILT of it), the clearance margin raised by CLEARANCE_MARGIN (clearance or
    floor). None when a joint limit failed: the NLP bounds those soundly, no tightening mends it."""
    if not report.faults or not all(f.geometric for f in report.faults):
        return None
    out = used
    if "tilt" in report.kinds:
        scale = defaults.TIGHTEN_TILT * lim.tilt_tolerance / report.max_tilt
        out = replace(out, tilt_tolerance=out.tilt_tolerance * scale)
    if report.kinds & {"clearance", "floor"}:
        out = replace(out, clearance_margin=out.clearance_margin + defaults.CLEARANCE_MARGIN)
    return out


def _verified(robot: Robot, shape: nlp.Shape, prob: nlp.Problem, sol, spec, lim, deadline, rt):
    """The dense check of an NLP solution; one whose path fails between the NLP's samples (a
    tilt or a clearance the samples do not see) is solved again from itself with that bound
    tightened, at most NLP_TIGHTEN_ATTEMPTS times. Returns (solution, its NLP's limits, the
    report against the request's limits ``lim``, notes)."""
    used, notes = prob.limits, []
    if sol.stats.salvaged:
        worst = sol.stats.worst
        row = f"{worst.block} at {worst.label}, {worst.amount:.1e}" if worst else "none"
        text = (
            f"IPOPT stopped short of convergence ({sol.stats.return_status}, "
            f"{sol.stats.iterations} iterations); its last iterate, made a consistent spline "
            f"(worst NLP row: {row}), was checked on the dense grid instead"
        )
        notes.append(Note("nlp_salvaged", text))

    def check(s):
        samples = verify.Samples.of_spline(s.trajectory)
        return dense_check(robot, samples, spec, lim)

    rep = check(sol)
    for _ in range(defaults.NLP_TIGHTEN_ATTEMPTS):
        tight = None if rep.ok or time.perf_counter() > deadline else tightened(used, lim, rep)
        if tight is None:
            break
        built, hit = nlp.get(robot, shape, rt)
        tight_prob = replace(prob, limits=tight)
        again = built.solve(tight_prob, sol.trajectory, hit, deadline=deadline)
        if not again.stats.success:
            again = built.salvaged(again, tight_prob)
            if again is None:
                break
        text = (
            f"NLP solved again with tilt tolerance {math.degrees(tight.tilt_tolerance):.3f} deg "
            f"and clearance margin {tight.clearance_margin * 1000:.0f} mm, for what failed "
            "between its samples"
            + (", its iterate salvaged (see nlp_salvaged)" if again.stats.salvaged else "")
        )
        notes.append(Note("nlp_tightened", text, rep.faults))
        sol, used, rep = again, tight, check(again)
    return sol, used, rep, tuple(notes)


def resolve_with(
    robot: Robot,
    q0,
    qf,
    spec: PlanSpec,
    lim: nlp.Limits,
    warm,
    deadline: float,
    rt: Runtime | None = None,
):
    """One solve warm-started from a previous trajectory (a repair with other limits), on the
    warm trajectory's segments."""
    prob = problem(robot, q0, qf, spec, lim)
    shape = nlp.Shape(robot.name, warm.n_segments, len(prob.obstacles))
    built, hit = nlp.get(robot, shape, rt)
    sol = built.solve(prob, warm, cache_hit=hit, deadline=deadline)
    if sol.stats.status is nlp.SolveStatus.TIME_LIMIT:
        raise DeadlineExceeded(f"repair solve stopped at the {spec.deadline:.1f} s deadline")
    if not sol.stats.success:
        raise SolverFailed(f"repair solve failed: {sol.stats.return_status}")
    return sol.trajectory
