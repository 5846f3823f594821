"""Step 1 of a plan: the robot, its limits and the liquid's pendulum from the request; start and
goal to joints by IK; unreachable, in-collision or contradictory input refused with a clear
error."""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, replace

import numpy as np

import robots
import robots.registry
from planner import (
    nlp,
    slosh,
)
from planner.errors import (
    GoalInCollision,
    Infeasible,
    InvalidInput,
    InvalidRobot,
    StartInCollision,
    UnreachableGoal,
    UnreachableStart,
    WouldSpill,
)
from planner.geometry import capsule_clearance
from planner.pendulum import Pendulum
from planner.pipeline.checks import Context, fine_dt
from planner.runtime import Runtime
from planner.spec import (
    DECOMPOSITIONS,
    METHODS,
    JointTarget,
    PlanSpec,
)
from robots.base import Robot, UnreachableError
from robots.urdf import ArmDescription, RobotModelError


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


@dataclass(frozen=True)
class Prepared:
    """A request made ready to plan: the context every later step reads (its spec with the
    segments filled in), ``loaded``: the note of a newly loaded custom robot (else empty), and
    the response's stride k on the dense grid."""

    context: Context
    loaded: str
    k: int


def _check_names(spec: PlanSpec) -> None:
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


def prepare(spec: PlanSpec, deadline: float, rt: Runtime, cancel=None) -> Prepared:
    """Step 1: every check of the request that needs no NLP, in the order a user fixes them;
    ``deadline``: the plan's (a perf_counter time); ``rt``: the runtime the plan uses;
    ``cancel``: set when the request is given up (planner.cancel)."""
    _check_names(spec)
    robot, loaded = robot_of(spec.robot)
    if spec.segments is None:
        spec = replace(spec, segments=robot.default_segments)
    lim = limits_of(robot, spec)
    pend = pendulum_of(spec.liquid)
    check_freeboard(spec)
    q0, qf = endpoints(robot, spec, lim)
    check_clear(robot, q0, spec, "start")
    check_clear(robot, qf, spec, "goal")
    if np.allclose(q0, qf, atol=1e-9):
        raise InvalidInput(
            "start and goal are the same configuration: nothing to plan", field="goal"
        )
    dt, k = fine_dt(spec.sample_period)
    ctx = Context(robot, spec, lim, pend, q0, qf, dt, deadline, rt, cancel)
    return Prepared(ctx, loaded, k)
