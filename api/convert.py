"""Conversion between the API's pydantic models and the planner's dataclasses."""

from __future__ import annotations

import math

import numpy as np

from api import schemas
from planner import band, defaults, shaping
from planner.errors import InvalidInput
from planner.geometry import Capsule
from planner.pendulum import Pendulum
from planner.slosh import Container, SloshMode
from planner.spec import JointTarget, PlanResult, PlanSpec, Suppression
from robots.base import ContainerPose, Robot
from robots.urdf import ArmDescription, CapsuleSpec, Mount


def _endpoint(e: schemas.Pose | schemas.Joints):
    if isinstance(e, schemas.Joints):
        return JointTarget(np.array(e.joints, dtype=float))
    return ContainerPose(np.array(e.position, dtype=float), float(e.yaw))


def container(c: schemas.ContainerIn, rim: bool = True) -> Container:
    """The planner's container; without ``rim`` (only its modes are asked for) a container with
    no height given is taken as filled to the brim rather than refused."""
    kw = {k: v for k, v in c.model_dump().items() if v is not None and k != "fill_height_range"}
    if not rim:
        kw.setdefault("height", max(c.fill_height, defaults.CONTAINER_HEIGHT))
    return Container(**kw)


def _liquid(liq: schemas.ContainerLiquid | schemas.PendulumLiquid):
    if isinstance(liq, schemas.PendulumLiquid):
        return Pendulum(liq.pendulum.length, liq.pendulum.damping_ratio)
    return container(liq.container)


def omega_range(req: schemas.PlanRequest) -> tuple[float, float] | None:
    """The band [rad/s] of suppression.omega_range or of liquid.container.fill_height_range."""
    asked = req.suppression.omega_range
    fills = getattr(getattr(req.liquid, "container", None), "fill_height_range", None)
    if asked is not None and fills is not None:
        raise InvalidInput(
            "give suppression.omega_range or liquid.container.fill_height_range, not both",
            field="suppression.omega_range",
        )
    if fills is not None:
        return band.of_fill_range(container(req.liquid.container), tuple(fills))
    return None if asked is None else band.check_range(tuple(asked), "suppression.omega_range")


def robot_description(r: schemas.CustomRobotIn) -> ArmDescription:
    """A request's own robot as the planner's ArmDescription."""
    n_active = None if r.jerk_limits is None else len(r.jerk_limits)
    return ArmDescription(
        name=r.name,
        urdf=r.urdf,
        base_frame=r.base_frame,
        tool_frame=r.tool_frame,
        mount=Mount(tuple(r.mount.xyz), tuple(r.mount.rpy)),
        capsules=tuple(
            CapsuleSpec(c.name, c.frame, tuple(c.a), tuple(c.b), c.radius)
            for c in (r.capsules or ())
        ),
        jerk_limits=tuple(r.jerk_limits) if n_active else (defaults.CUSTOM_JERK_LIMIT,),
        acceleration_limits=None if r.acceleration_limits is None else tuple(r.acceleration_limits),
        reference=None if r.reference is None else tuple(r.reference),
        locked_joints=tuple(r.locked_joints.items()),
        limit_sources=(
            ("position", "the request's URDF"),
            ("velocity", "the request's URDF"),
            ("jerk", "the request" if n_active else f"default {defaults.CUSTOM_JERK_LIMIT}"),
        ),
    )


def plan_spec(req: schemas.PlanRequest, default_deadline: float = defaults.DEADLINE) -> PlanSpec:
    return PlanSpec(
        robot=req.robot if isinstance(req.robot, str) else robot_description(req.robot),
        start=_endpoint(req.start),
        goal=_endpoint(req.goal),
        obstacles=tuple(
            Capsule(np.array(o.a, dtype=float), np.array(o.b, dtype=float), o.radius)
            for o in req.obstacles
        ),
        liquid=_liquid(req.liquid),
        suppression=Suppression(
            req.suppression.method,
            req.suppression.shaper,
            req.suppression.rotation_shaper,
            req.suppression.decomposition,
            req.suppression.residual_tolerance_deg,
            req.suppression.max_sway_deg,
            req.suppression.tilt,
            omega_range(req),
        ),
        segments=req.segments,
        sample_period=req.sample_period,
        clearance_margin=req.clearance_margin,
        tilt_tolerance=math.radians(req.tilt_tolerance_deg),
        velocity_scale=req.velocity_scale,
        floor=-math.inf if req.floor is None else req.floor,
        deadline=default_deadline if req.deadline is None else req.deadline,
        spill_margin=req.spill_margin,
    )


def rounded(x: np.ndarray, digits: int = 5) -> list:
    return np.round(np.asarray(x, dtype=float), digits).tolist()


def _sway_out(r: PlanResult, allowed: float | None) -> schemas.SwayOut:
    return schemas.SwayOut(
        times=rounded(r.sway_times, 4),
        sway_deg=rounded(r.sway_deg, 4),
        unshaped_times=rounded(r.sway_unshaped_times, 4),
        unshaped_sway_deg=rounded(r.sway_unshaped_deg, 4),
        wave_times=rounded(r.wave_times, 4),
        wave_height=rounded(r.wave_height, 6),
        wave_allowed=allowed,
    )


def plan_response(
    r: PlanResult, include: schemas.IncludeIn | None = None, spill_margin: float | None = None
) -> schemas.PlanResponse:
    """The response; ``include`` may leave out the container path and the knots, and add the
    capsules and the sway for a viewer; ``spill_margin`` [m] gives the allowed wave."""
    include = include or schemas.IncludeIn()
    points = [
        schemas.TrajectoryPoint(
            positions=r.q[i].tolist(),
            velocities=r.qd[i].tolist(),
            accelerations=r.qdd[i].tolist(),
            time_from_start=float(r.times[i]),
        )
        for i in range(r.times.size)
    ]
    m = r.metrics
    return schemas.PlanResponse(
        method=r.method,
        trajectory=schemas.Trajectory(joint_names=list(r.joint_names), points=points),
        container=schemas.ContainerPath(
            times=r.times.tolist(),
            positions=r.container_positions.tolist(),
            yaw=r.container_yaw.tolist(),
            axes=r.container_axes.tolist(),
        )
        if include.container_path
        else None,
        knots=schemas.Knots(times=r.knot_times.tolist(), positions=r.knot_positions.tolist())
        if include.knots
        else None,
        slosh_model=schemas.SloshModelOut(**vars(r.slosh_model)),
        metrics=schemas.MetricsOut(
            **{
                **vars(m),
                "min_clearance": None if math.isinf(m.min_clearance) else m.min_clearance,
                "residual_sway_band_deg": list(m.residual_sway_band_deg),
            }
        ),
        solver=schemas.SolverOut(
            status=r.solver.return_status,
            success=r.solver.success,
            iterations=r.solver.iterations,
            solve_time_s=r.solver.solve_time,
            cache_hit=r.solver.cache_hit,
        ),
        timings=schemas.TimingsOut(**r.timings),
        notes=[str(n) for n in r.notes],
        capsules=schemas.CapsulesOut(
            names=list(r.capsule_names),
            radii=r.capsule_radii.tolist(),
            a=rounded(r.capsule_a),
            b=rounded(r.capsule_b),
        )
        if include.capsules
        else None,
        sway=_sway_out(
            r,
            None if m.freeboard is None or spill_margin is None else m.freeboard - spill_margin,
        )
        if include.sway
        else None,
    )


def robot_out(robot: Robot) -> schemas.RobotOut:
    info = robot.describe()
    return schemas.RobotOut(
        name=robot.name,
        joint_names=list(robot.joint_names),
        position_limits=np.stack([robot.position_lower, robot.position_upper], axis=1).tolist(),
        velocity_limits=robot.velocity_limits.tolist(),
        acceleration_limits=[
            None if math.isinf(a) else float(a) for a in robot.acceleration_limits
        ],
        jerk_limits=robot.jerk_limits.tolist(),
        link_capsules=[
            {
                "name": c.name,
                "frames": [robot.frame_names[c.frame_a], robot.frame_names[c.frame_b]],
                "radius": c.radius,
            }
            for c in robot.link_capsules
        ],
        base_frame=info["base_frame"],
        tool_frame=info["tool_frame"],
        mount={"xyz": list(info["mount"].xyz), "rpy": list(info["mount"].rpy)},
        limit_sources=info["limit_sources"],
    )


def mode_out(m: SloshMode) -> schemas.SloshModeOut:
    return schemas.SloshModeOut(
        omega=m.omega,
        frequency_hz=m.frequency_hz,
        zeta=m.zeta,
        pendulum_length=m.pendulum_length,
        mass_fraction=m.mass_fraction,
    )


def shaper_out(req: schemas.ShaperRequest) -> schemas.ShaperResponse:
    kw = {}
    if req.vibration is not None and req.type in ("ei", "ei2"):
        kw = {"vibration": req.vibration}
    if req.type == "zv2lin":
        if req.angular_velocity is None or req.radius is None:
            raise InvalidInput("zv2lin needs angular_velocity [rad/s] and radius [m]", field="type")
        kw = {"angular_velocity": req.angular_velocity, "radius": req.radius}
        if req.travel is not None:
            kw["travel"] = req.travel
    f = shaping.design(req.type, req.omega, req.zeta, **kw)
    if isinstance(f, shaping.Shaper):
        return schemas.ShaperResponse(
            amplitudes=f.amplitudes.tolist(), times=f.times.tolist(), duration=f.duration
        )
    dt = f.duration / 100
    taps = f.kernel(dt)
    return schemas.ShaperResponse(
        amplitudes=taps.tolist(), times=(dt * np.arange(taps.size)).tolist(), duration=f.duration
    )
