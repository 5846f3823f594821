"""Tilting compensation of a method's verified motion (seed 001 sec. 3.2): a tilt planned
within the joints' limits on the motion as it is, or re-planned slower until the liquid stays
close to the container axis; the tilt that follows the liquid exactly where that fails."""

from __future__ import annotations

import math
import time
from dataclasses import replace

import numpy as np
from scipy.interpolate import CubicSpline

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
from planner.pendulum import simulate
from planner.pipeline.checks import (
    Candidate,
    Context,
    Outcome,
    dense_check,
    derivatives,
    geometric,
    slowed,
    sway_grid,
    uniform_need,
)
from planner.pipeline.methods import own_timing, run_method
from robots.base import UnreachableError


def _verified(ctx: Context, outcome: Outcome, axes: np.ndarray, note: str):
    """The outcome's container path with its axis along ``axes`` (m, 3): mapped to joints by IK
    on the motion's branch (from the upright joints as seed) and checked on the dense grid
    against those axes. Returns (the tilted outcome, its dense report)."""
    robot, final = ctx.robot, outcome.final
    kin = robot.fk(final.q)
    try:
        q = robot.ik_path(
            kin.container_position,
            np.unwrap(kin.yaw),
            reference=final.q[0],
            axes=axes,
            seed=final.q,
        )
    except UnreachableError as e:
        raise VerificationFailed(f"tilt: the tilted path leaves the workspace: {e}") from None
    motion = derivatives(q, ctx.dt)
    report = dense_check(robot, motion, ctx.spec, ctx.lim, axes=axes)
    peak = math.degrees(float(np.arccos(np.clip(axes[:, 2], -1.0, 1.0)).max()))
    notes = (*outcome.notes, Note("tilt", f"{note}, up to {peak:.1f} deg off upright"))
    return replace(outcome, final=motion, report=report, notes=notes), report


def tilted(ctx: Context, outcome: Outcome) -> tuple[Outcome, verify.Report]:
    """Tilting compensation that follows the liquid's linear pendulum exactly (planner/tilt.py):
    the same container path, whatever joint jerk it takes. The pivot's path is unchanged, so
    the simulated sway (in the world) is too. Returns (the tilted outcome, its dense report)."""
    final = outcome.final
    pos = ctx.robot.fk(final.q).container_position
    axes = tilt.compensation_axes(final.times, pos, ctx.pend)
    return _verified(ctx, outcome, axes, "tilt: the container follows its liquid")


def bounded(ctx: Context, outcome: Outcome) -> tuple[Outcome, verify.Report] | None:
    """Tilting compensation within the joints' limits (planner.tilt.bounded_offsets): on a
    TILT_GRID_DT grid, the tilt that keeps the liquid closest to the container axis with every
    joint's velocity, acceleration and jerk within TILT_LIMIT_FRACTION of its limit (or within
    the upright motion's own, where that is higher). The joints move by the tilt's first-order
    map (central differences of ik_path with the container tilted by TILT_MAP_STEP more and
    less about each horizontal axis), taken about the last program's tilt: a sequence of
    linear programs. A dense check that finds a joint over a limit tightens that joint's cap
    by the excess, up to TILT_BOUNDED_ATTEMPTS programs in all. The motion's timing is
    unchanged. Returns (the tilted outcome, its dense report), None if HiGHS finds no tilt."""
    robot, final, lim = ctx.robot, outcome.final, ctx.lim
    t_end = float(final.times[-1])
    k = max(int(math.ceil(t_end / defaults.TILT_GRID_DT)), 8)
    tc = np.linspace(0.0, t_end, k + 1)
    h = float(tc[1] - tc[0])
    kin = robot.fk(final.q)
    pos, yaw = kin.container_position, np.unwrap(kin.yaw)
    acc = CubicSpline(final.times, pos[:, :2], bc_type="clamped")(final.times, 2)
    liquid = tilt.pendulum_offsets(final.times, acc, ctx.pend)[0]

    def grid(x):
        return np.stack([np.interp(tc, final.times, col) for col in np.atleast_2d(x.T)], 1)

    qc, pc, yc, target = grid(final.q), grid(pos), grid(yaw)[:, 0], grid(liquid)

    def tilted_ik(off, seed):
        up = np.sqrt(np.clip(1.0 - np.sum(off**2, axis=1), 0.0, 1.0))
        try:
            return robot.ik_path(
                pc, yc, reference=seed[0], axes=np.column_stack([-off, up]), seed=seed
            )
        except UnreachableError as e:
            raise VerificationFailed(f"tilt: a tilted pose leaves the workspace: {e}") from None

    def linearised(off, q_off):  # q(c) = base + maps c about the tilt ``off``
        maps = np.empty((k + 1, robot.n_joints, 2))
        for a in range(2):
            d = np.zeros((k + 1, 2))
            d[:, a] = defaults.TILT_MAP_STEP
            sides = []
            for sign in (1.0, -1.0):  # one-sided where a joint's range ends (nlp rides them)
                try:
                    sides.append(tilted_ik(off + sign * d, q_off))
                except VerificationFailed:
                    sides.append(q_off)
            if sides[0] is q_off and sides[1] is q_off:
                raise VerificationFailed("tilt: the path cannot tilt either way about an axis")
            width = (2.0 - (sides[0] is q_off) - (sides[1] is q_off)) * defaults.TILT_MAP_STEP
            maps[:, :, a] = (sides[0] - sides[1]) / width
        return q_off - np.einsum("kjc,kc->kj", maps, off), maps

    # the upright motion's envelopes: about each grid point (velocity, acceleration), on each
    # interval (jerk); and the magnitudes each may reach
    node = np.minimum(np.rint(final.times / h).astype(int), k)
    span = np.minimum((final.times / h).astype(int), k - 1)
    env = []
    for x, bins, m in ((final.qd, node, k + 1), (final.qdd, node, k + 1), (final.qddd, span, k)):
        lo, hi = np.full((m, x.shape[1]), np.inf), np.full((m, x.shape[1]), -np.inf)
        np.minimum.at(lo, bins, x)
        np.maximum.at(hi, bins, x)
        env += [lo, hi]
    frac = np.full((3, robot.n_joints), defaults.TILT_LIMIT_FRACTION)  # velocity, acc., jerk
    limits = np.stack([lim.velocity, lim.accel, lim.jerk])
    own = [np.maximum(np.abs(env[2 * d]), np.abs(env[2 * d + 1])) for d in range(3)]
    bound = math.sin(math.radians(defaults.TILT_COMPENSATION_MAX_DEG))
    base, maps = linearised(np.zeros((k + 1, 2)), qc)
    for _ in range(defaults.TILT_BOUNDED_ATTEMPTS):
        moved = [e + d for e, d in zip(env, _rates(base - qc, h), strict=True)]
        caps = (
            lim.position_lower,
            lim.position_upper,
            *(np.maximum(frac[d] * limits[d], own[d]) for d in range(3)),
        )
        spline, worst, excess = tilt.bounded_offsets(h, target, base, maps, moved, caps, bound)
        if not math.isfinite(excess):
            return None
        dense = spline(np.clip(final.times, 0.0, tc[-1]))
        up = np.sqrt(np.clip(1.0 - np.sum(dense**2, axis=1), 0.0, 1.0))
        left = 100.0 * worst / max(float(np.linalg.norm(target, axis=1).max()), 1e-12)
        text = (
            f"tilt: the container follows its liquid within the joints' limits (by the linear "
            f"model its offset from the axis stays within {left:.0f} % of the upright one)"
        )
        result, report = _verified(ctx, outcome, np.column_stack([-dense, up]), text)
        if report.ok or geometric(report) or time.perf_counter() > ctx.deadline:
            break
        names = list(robot.joint_names)
        for f in report.faults:
            if f.kind in ("velocity", "acceleration", "jerk") and f.subject in names:
                row = ("velocity", "acceleration", "jerk").index(f.kind)
                frac[row, names.index(f.subject)] *= 0.98 / f.amount
        off = spline(tc)
        base, maps = linearised(off, tilted_ik(off, base + np.einsum("kjc,kc->kj", maps, off)))
    return result, report


def _rates(x: np.ndarray, h: float) -> list[np.ndarray]:
    """The velocity, acceleration (k, n) and jerk (k - 1, n) of values x (k, n) on a grid of
    step h, by the differences of planner.tilt.bounded_offsets, each twice (as the lowest and
    the highest of an envelope)."""
    pad = np.vstack([x[:1], x, x[-1:]])
    v = (pad[2:] - pad[:-2]) / (2 * h)
    a = (pad[2:] - 2 * pad[1:-1] + pad[:-2]) / h**2
    j = (pad[3:] - 3 * pad[2:-1] + 3 * pad[1:-2] - pad[:-3]) / h**3
    return [v, v, a, a, j, j]


def _planned_note(ctx: Context, outcome: Outcome) -> Note:
    """What a tilt planned inside the NLP gave: the liquid's peak off the container axis in
    transit, against its peak sway in the world (the sway an upright container would see on
    this path), from the outcome's own simulated sway (on the grid of sway_grid)."""
    t, _, axes = sway_grid(ctx.robot, outcome.final.q, ctx.dt, axes=True)
    relative = float(tilt.relative_in_transit(outcome.sway, t, axes).max())
    world = outcome.sway.peak
    tilt_deg = math.degrees(float(np.arccos(np.clip(axes[:, 2], -1.0, 1.0)).max()))
    return Note(
        "tilt",
        f"tilt: planned in the NLP; the liquid stays within {math.degrees(relative):.2f} deg of "
        f"the container axis in transit ({100 * relative / max(world, 1e-12):.0f} % of its "
        f"{math.degrees(world):.2f} deg off the vertical), the container up to {tilt_deg:.1f} "
        "deg off upright",
    )


def _relative_peak(ctx: Context, motion: verify.Samples) -> float:
    """Peak angle [rad] in transit of the simulated pendulum off the container axis."""
    t, pos, axes = sway_grid(ctx.robot, motion.q, ctx.dt, axes=True)
    return float(tilt.relative_in_transit(simulate(t, pos, ctx.pend), t, axes).max())


def run_tilted(ctx: Context, candidates: list[Candidate]) -> tuple[Outcome, list[str]]:
    """run_method, then the tilting compensation when the request asks for it: the
    jerk-bounded tilt (``bounded``) of the method's motion, and, while the liquid's sway
    relative to the container stays above TILT_RELATIVE_TARGET of the upright motion's peak,
    of the method's motion re-planned from the NLP motion slowed by each of TILT_SLOWDOWNS
    (the tilt's joints then have more of their limits to spare); the first that reaches the
    target, else the one with the least relative sway. Where no bounded tilt passes the dense
    check, and on a redundant arm (whose IK resolves each tilted path's redundancy on its own,
    so the first-order joint map does not hold: the Panda's tilted joints reached 1.2-4.9 x
    their acceleration limits), the tilt that follows the liquid exactly (``tilted``),
    re-planned slower until it holds the limits (at most TILT_ATTEMPTS times, each by at most
    TILT_MAX_SLOWDOWN). With a verified tilt in hand, a re-plan that would not end before
    the deadline (taking as long as the one before) is not started, and one the deadline stops
    is dropped: the tilt in hand comes back, its note saying that a longer deadline would
    give a closer one. A motion that tilts the container itself (``Outcome.tilted``: method
    "nlp" plans the tilt inside its NLP) is returned as it is, with a note of its relative
    sway. Returns (outcome, notes)."""
    spec = ctx.spec
    began = time.perf_counter()
    outcome = run_method(ctx, candidates)
    if not spec.suppression.tilt:
        return outcome, []
    if outcome.tilted:  # method "nlp" tilted the container in its NLP
        return outcome, [_planned_note(ctx, outcome)]
    first, upright = outcome, _relative_peak(ctx, outcome.final)
    best, notes, cut = None, [], None
    slows = (1.0,) if own_timing(spec.suppression.method) else (1.0, *defaults.TILT_SLOWDOWNS)
    if ctx.robot.n_joints > 6:  # a redundant arm's tilted IK does not follow the map
        slows = ()
    for slow in slows:
        if slow > 1.0:
            now = time.perf_counter()
            # with a tilt in hand, no re-plan that the deadline would cut (as long as the last)
            if now > ctx.deadline or (best is not None and 2 * now - began > ctx.deadline):
                cut = slow
                break
            began = now
            try:
                outcome = run_method(ctx, slowed(candidates, slow))
            except DeadlineExceeded:
                if best is None:
                    raise
                cut = slow
                break
        try:
            tilted_ = bounded(ctx, outcome)
        except VerificationFailed:  # a tilted path left the joint ranges: try the next
            continue
        if tilted_ is None or not tilted_[1].ok:
            continue
        result = tilted_[0]
        peak = _relative_peak(ctx, result.final)
        if peak >= (upright if slow == 1.0 else _relative_peak(ctx, outcome.final)):
            continue  # no room for a tilt that helps
        if best is None or peak < best[0]:
            best = (peak, slow, result)
        if peak <= defaults.TILT_RELATIVE_TARGET * upright:
            break
    if best is not None:
        peak, slow, result = best
        target = defaults.TILT_RELATIVE_TARGET
        text = (
            f"tilt: the liquid stays within {math.degrees(peak):.2f} deg of the container axis "
            f"in transit ({100 * peak / upright:.0f} % of the {math.degrees(upright):.2f} deg "
            "of the upright motion at full speed)"
        )
        if slow > 1.0:
            text += f", planned again from the NLP motion {slow:.2f} x slower"
        if peak > target * upright and cut is not None:
            text += (
                f"; the {spec.deadline:.0f} s deadline left no time to plan it {cut:.2f} x "
                f"slower: send a longer deadline for a tilt within {target:.0%}"
            )
        elif peak > target * upright and len(slows) > 1:
            text += f"; within {target:.0%} it needs a motion slower than {slows[-1]:.2f} x"
        elif peak > target * upright:
            text += f"; within {target:.0%} it needs a slower motion, which nlp does not re-plan"
        notes.append(Note("tilt_replanned" if slow > 1.0 else "tilt", text))
        return result, notes
    slow, outcome = 1.0, first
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
