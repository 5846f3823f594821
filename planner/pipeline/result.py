"""The last step of a plan: the figures of the verified motion (the simulated sway of the final
and the unsuppressed motion, the frequency band and the detuned residuals, the clearance, the
wave) and the result on the response's grid."""

from __future__ import annotations

import math
import time

import numpy as np

from planner import slosh, tilt
from planner.notes import Note
from planner.pipeline.checks import band_sways, motion_band, sway_of, vertical_acceleration
from planner.pipeline.inputs import Prepared
from planner.pipeline.methods import own_timing
from planner.spec import Metrics, PlanResult, SloshModel


def assemble(p: Prepared, outcome, wave, spill_notes: list, marks: tuple) -> PlanResult:
    """The PlanResult of a verified outcome; ``wave``: its spill report (None for a pendulum);
    ``marks``: perf_counter times of the plan's start, and of the end of its input checks, of
    its NLP and of its suppression."""
    ctx = p.context
    robot, spec, pend, dt, k = ctx.robot, ctx.spec, ctx.pend, ctx.dt, p.k
    best, final, unshaped, report, sway = (
        outcome.candidate,
        outcome.final,
        outcome.unshaped,
        outcome.report,
        outcome.sway,
    )
    notes = [*([Note("robot_loaded", p.loaded)] if p.loaded else []), *outcome.notes, *spill_notes]
    if not best.solution.stats.cache_hit:
        took = best.solution.stats.build_time
        built = f"the NLP of this problem shape was built for this request ({took:.1f} s)"
        notes.append(Note("nlp_built", built))
    if wave is None:
        no_rim = "pendulum only: no container rim was given, so no wave height was checked"
        notes.append(Note("no_rim", no_rim))
    # without suppression (and no repair) the final motion is the unshaped one: simulated once
    sway_unshaped = sway if unshaped is final else sway_of(robot, unshaped.q, dt, pend)
    kin = robot.fk(final.q)  # once, on the dense grid; the response takes every k-th sample
    axes = kin.container_rotation[:, :, 2]
    relative = tilt.relative_in_transit(sway, final.times, axes)
    z_acc = vertical_acceleration(kin.container_position[:, 2], dt)
    w_lo, w_hi = slosh.frequency_band(pend.omega, z_acc, pend.gravity)
    robust = motion_band(spec, pend, z_acc)
    at_ends = band_sways(robot, final.q, dt, pend, (robust.low, robust.high))
    cap_a, cap_b, cap_r = robot.capsules(final.q[::k], spec.container)
    t_begin, t_ik, t_nlp, t_suppression = marks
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
            if own_timing(method)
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
