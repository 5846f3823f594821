"""Pydantic v2 models of the HTTP API v1 (the contract in ARCHITECTURE.md).

Every field says what it is, its unit and its default; the numeric ranges come from
planner.defaults, where the planner checks the same ranges. Numbers refuse booleans (JSON
``false`` is not 0 here).
"""

from __future__ import annotations

import math
from typing import Annotated, Any, Literal

from pydantic import BaseModel, BeforeValidator, ConfigDict, Field

from planner import defaults, shaping
from planner.spec import DECOMPOSITIONS, METHODS


def _not_bool(value: Any) -> Any:
    if isinstance(value, bool):
        raise ValueError("a number is expected, not a boolean")
    return value


NoBool = BeforeValidator(_not_bool)  # after Field(...): runs first, keeps the JSON schema


def Number(description: str, optional: bool = False, **kw) -> Any:  # noqa: N802 (a type)
    """A finite float (never a boolean) with its description and bounds; ``optional``: or
    null (the description then stands on the field, not inside its anyOf)."""
    if optional:
        inner = Annotated[float, Field(allow_inf_nan=False, **kw), NoBool]
        return Annotated[inner | None, Field(description=description)]
    return Annotated[float, Field(description=description, allow_inf_nan=False, **kw), NoBool]


def Integer(description: str, optional: bool = False, **kw) -> Any:  # noqa: N802
    if optional:
        inner = Annotated[int, Field(**kw), NoBool]
        return Annotated[inner | None, Field(description=description)]
    return Annotated[int, Field(description=description, **kw), NoBool]


Finite = Annotated[float, Field(allow_inf_nan=False), NoBool]
Vec3 = Annotated[list[Finite], Field(min_length=3, max_length=3)]
Pair = Annotated[list[Finite], Field(min_length=2, max_length=2)]
PlanShaperName = Literal[("auto", *shaping.TRANSLATION_SHAPERS)]  # type: ignore[valid-type]
RotationShaperName = Literal[shaping.YAW_SHAPERS]  # type: ignore[valid-type]
MethodName = Literal[METHODS]  # type: ignore[valid-type]
DecompositionName = Literal[DECOMPOSITIONS]  # type: ignore[valid-type]


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid")


class Pose(_Strict):
    """An upright container pose: its centre (the slosh pendulum's pivot) and its heading."""

    position: Vec3 = Field(description="container centre in the robot base frame [m]")
    yaw: Number(
        "heading of the container's x axis about the world z axis [rad] (radians, not degrees)",
        ge=-4 * math.pi,
        le=4 * math.pi,
    ) = 0.0


class Joints(_Strict):
    """A configuration of every active joint, in the robot's joint order (GET /v1/robots)."""

    joints: Annotated[
        list[Finite],
        Field(min_length=1, max_length=16, description="joint positions [rad], one per joint"),
    ]


class Obstacle(_Strict):
    """A capsule: the segment a-b swept by a sphere of ``radius`` (a == b is a sphere)."""

    a: Vec3 = Field(description="one end of the segment [m], robot base frame")
    b: Vec3 = Field(description="the other end [m]")
    radius: Number("radius [m]", gt=0, le=10)


class ContainerIn(_Strict):
    """An upright cylindrical container partly filled with liquid. Its capsule (radius, height)
    is checked for collisions; the freeboard height - fill_height bounds the wave at the wall."""

    radius: Number("inner radius R [m]", ge=defaults.MIN_LENGTH, le=5)
    fill_height: Number("liquid depth at rest h [m]", ge=defaults.MIN_LENGTH, le=10)
    height: Number(
        f"wall height [m]; default {defaults.CONTAINER_HEIGHT} m. A fill_height above it is "
        "refused (422)",
        ge=defaults.MIN_LENGTH,
        le=10,
        optional=True,
    ) = None
    kinematic_viscosity: Number(
        f"liquid's kinematic viscosity [m^2/s]; default water at 20 degC "
        f"({defaults.WATER_KINEMATIC_VISCOSITY})",
        gt=0,
        le=1,
        optional=True,
    ) = None
    gravity: Number(
        f"gravitational acceleration [m/s^2]; default {defaults.GRAVITY}",
        ge=defaults.MIN_GRAVITY,
        le=100,
        optional=True,
    ) = None
    fill_height_range: Pair | None = Field(
        None,
        description="[low, high] fill heights [m] the cell may see from cycle to cycle: the plan "
        "is made calm over the first mode's frequencies between them (instead of "
        "suppression.omega_range, not with it); the rim is checked at fill_height; default null",
    )


class PendulumIn(_Strict):
    """The liquid as a spherical pendulum only (no rim: no wave height is checked)."""

    length: Number("pendulum length L [m] (omega = sqrt(g / L))", ge=defaults.MIN_LENGTH, le=100)
    damping_ratio: Number("damping ratio zeta [-]; default 0", ge=0, lt=1) = 0.0


class ContainerLiquid(_Strict):
    container: ContainerIn = Field(description="the container and its liquid")


class PendulumLiquid(_Strict):
    pendulum: PendulumIn = Field(description="the equivalent pendulum of the liquid")


class SuppressionIn(_Strict):
    """How the sloshing is suppressed."""

    method: MethodName = Field(
        "shape",
        description='"shape" post-shapes the time-optimal motion in task space (seed 000, the '
        'default); "nlp" plans with the liquid\'s pendulum inside the NLP (10 segments); "dp" '
        're-times the NLP path by dynamic programming (seed 002); "none" returns the NLP motion; '
        '"auto" tries shape, nlp and dp as the deadline allows and returns the fastest whose '
        "worst residual over the frequency band is within residual_tolerance_deg (else the "
        "calmest); send a deadline of 30 s or more with it",
    )
    shaper: PlanShaperName = Field(
        "auto",
        description='translation shaper of "shape"; default "auto": the shortest of zv, zvd, '
        "ei, zvdd, ei2 that leaves at most 5 % of the unshaped residual over the frequency band "
        "(omega_range), tuned to the band's centre",
    )
    rotation_shaper: RotationShaperName = Field(
        "zvd", description='yaw shaper of "shape"; default "zvd"; "zv2lin" (seed 000 sec. 3.2)'
    )
    decomposition: DecompositionName = Field(
        "container",
        description='what "shape" shapes: "container" (its centre and yaw; default) or '
        '"wrist_and_yaw" (seed 000 sec. 3.2)',
    )
    residual_tolerance_deg: Number(
        f'largest simulated residual sway "nlp" and "dp" accept [deg]; "shape" keeps a '
        "faster re-timing of its shaped motion whose residual is within it (or within 1.25 x "
        f"the residual of the motion it replaces); default {defaults.RESIDUAL_TOLERANCE_DEG}",
        gt=0.0,
        le=10.0,
    ) = defaults.RESIDUAL_TOLERANCE_DEG
    max_sway_deg: Number(
        f'"nlp": bound on each horizontal sway component in transit [deg]; default '
        f"{defaults.SWAY_PEAK_DEG}, lower for a container where the wave would reach the rim",
        gt=0.0,
        le=30.0,
        optional=True,
    ) = None
    omega_range: Pair | None = Field(
        None,
        description="[low, high] sloshing frequencies [rad/s] the plan must be calm over: shaper "
        '"auto" chooses from it, method "auto" ranks by its worst residual and '
        'metrics.residual_sway_band_deg reports its two ends; methods "nlp" and "dp" are made '
        "robust over it only when it is given; default null: the band the motion's vertical "
        "acceleration sweeps, 5 % wider on each side (or the frequencies of "
        "liquid.container.fill_height_range)",
    )
    tilt: bool = Field(
        False,
        description="tilting compensation (seed 001 sec. 3.2): in transit the container's axis "
        "follows its liquid (the first mode's pendulum), so the liquid barely moves relative to "
        "the container; upright at rest. Works with every method. Method nlp plans the tilt "
        "inside its NLP (the axis within 1 deg of its pendulum at the NLP's samples, the motion "
        "timed for it: on the reference case 1.02-1.10 x the upright motion, 91 % less sway "
        "relative to the container); the other methods tilt their motion afterwards within the "
        "joints' limits and are slowed until the liquid stays close to the axis (see notes); "
        "default false",
    )


class MountIn(_Strict):
    """The container frame in the tool frame (URDF convention)."""

    xyz: Vec3 = Field([0.0, 0.0, 0.0], description="origin in the tool frame [m]; default 0")
    rpy: Vec3 = Field(
        [0.0, 0.0, 0.0], description="roll, pitch, yaw about the tool frame's fixed axes [rad]"
    )


class CapsuleIn(_Strict):
    """A link capsule: segment a-b in a URDF frame, and its radius."""

    name: Annotated[str, Field(min_length=1, max_length=64)] = Field(description="its name")
    frame: Annotated[str, Field(min_length=1, max_length=128)] = Field(
        description="the URDF link (or frame) the ends are given in"
    )
    a: Vec3 = Field(description="one end in that frame [m]")
    b: Vec3 = Field(description="the other end [m]")
    radius: Number("[m]", gt=0, le=2)


class CustomRobotIn(_Strict):
    """The request's own serial arm, from its URDF (GET /v1/robots lists the built-in ones).
    Its NLPs are built on first use and kept for the next request of the same description."""

    urdf: Annotated[str, Field(min_length=1, max_length=900_000)] = Field(
        description="the URDF XML text; every joint of the chain needs <limit lower upper velocity>"
    )
    name: Annotated[str, Field(min_length=1, max_length=32, pattern=r"^[A-Za-z0-9_.-]+$")] = Field(
        "custom", description='a name for notes and logs; default "custom"'
    )
    base_frame: Annotated[str, Field(min_length=1, max_length=128)] = Field(
        description="the frame positions are given in (usually the base link)"
    )
    tool_frame: Annotated[str, Field(min_length=1, max_length=128)] = Field(
        description="the frame the container is mounted on"
    )
    mount: MountIn = Field(MountIn(), description="the container frame in the tool frame")
    capsules: Annotated[list[CapsuleIn], Field(max_length=32)] | None = Field(
        None,
        description="link capsules; default: fitted to the URDF's collision primitives (a mesh "
        "cannot come with a request)",
    )
    jerk_limits: Annotated[list[Finite], Field(min_length=1, max_length=16)] | None = Field(
        None,
        description=f"per joint [rad/s^3]; default {defaults.CUSTOM_JERK_LIMIT} on every joint",
    )
    acceleration_limits: Annotated[list[Finite], Field(min_length=1, max_length=16)] | None = Field(
        None, description="per joint [rad/s^2]; default none"
    )
    locked_joints: dict[str, Finite] = Field(
        {}, description="joints held fixed at the given position [rad or m]; default none"
    )
    reference: Annotated[list[Finite], Field(min_length=1, max_length=16)] | None = Field(
        None,
        description="posture the IK starts from and resolves redundancy towards [rad]; "
        "default all zero",
    )


class IncludeIn(_Strict):
    """What the response carries beyond the figures and the trajectory."""

    container_path: bool = Field(True, description="the container centre along the motion")
    knots: bool = Field(True, description="the NLP spline's knots")
    capsules: bool = Field(
        False, description="every capsule's end points at each trajectory point (for a viewer)"
    )
    sway: bool = Field(
        False, description="the simulated sway and the wave at the wall against time"
    )


PLAN_EXAMPLE = {
    "robot": "pa10",
    "start": {"position": [0.3, -1.0, 0.2], "yaw": -1.5708},
    "goal": {"position": [0.7, 0.5, 0.2], "yaw": 0.0},
    "obstacles": [{"a": [0.5, -0.3, 0.0], "b": [0.5, -0.3, 1.0], "radius": 0.05}],
    "liquid": {"container": {"radius": 0.075, "fill_height": 0.17}},
    "suppression": {"method": "shape", "shaper": "zvd", "rotation_shaper": "zvd"},
    "segments": 6,
    "sample_period": 0.01,
}


class PlanRequest(_Strict):
    """A transfer: start and goal, obstacles, the liquid, and how to suppress its sloshing."""

    model_config = ConfigDict(extra="forbid", json_schema_extra={"examples": [PLAN_EXAMPLE]})

    robot: Annotated[str, Field(min_length=1, max_length=64)] | CustomRobotIn = Field(
        "pa10",
        description="a built-in robot (GET /v1/robots) or the request's own URDF arm; default "
        '"pa10"',
    )
    start: Pose | Joints = Field(description="start: a container pose or joint positions")
    goal: Pose | Joints = Field(description="goal: a container pose or joint positions")
    obstacles: Annotated[list[Obstacle], Field(max_length=32)] = Field(
        [], description="capsule obstacles; default none"
    )
    liquid: ContainerLiquid | PendulumLiquid = Field(
        ContainerLiquid(container=ContainerIn(radius=0.075, fill_height=0.17)),
        description="the liquid: a container (default: seed 000's, R 0.075 m, 0.17 m of water, "
        "0.25 m high) or a pendulum",
    )
    suppression: SuppressionIn = Field(SuppressionIn(), description="the suppression method")
    segments: Integer(
        "cubic-spline segments of the NLP; default the robot's (6; 8 for a robot with "
        "acceleration limits), then 8 and 10 when no initial guess gives a verified motion on "
        "those; with method none, round obstacles, the fastest candidate on fewer than 8 is "
        "also refined on 8 (the reference case: 2.883 s on 6, 2.70 s refined; the note "
        "refinement_deferred when its NLP is still being built); a request that sets it gets "
        "that many only",
        ge=3,
        le=24,
        optional=True,
    ) = None
    sample_period: Number(
        f"time step of the returned trajectory [s]; default {defaults.SAMPLE_PERIOD}",
        ge=0.001,
        le=0.1,
    ) = defaults.SAMPLE_PERIOD
    clearance_margin: Number(
        f"smallest distance kept to every obstacle and to the floor [m]; default "
        f"{defaults.CLEARANCE_MARGIN}",
        ge=0,
        le=0.5,
    ) = defaults.CLEARANCE_MARGIN
    tilt_tolerance_deg: Number(
        f"largest tilt of the container axis off vertical [deg]; default "
        f"{defaults.TILT_TOLERANCE_DEG}",
        gt=0,
        le=10,
    ) = defaults.TILT_TOLERANCE_DEG
    velocity_scale: Number(
        "fraction of every joint velocity limit the motion may use [-]; default 1", gt=0, le=1
    ) = 1.0
    floor: Number(
        f"height of the floor plane no capsule may go below [m]; default "
        f"{defaults.FLOOR_Z}; null: no floor",
        ge=-10,
        le=10,
        optional=True,
    ) = defaults.FLOOR_Z
    deadline: Number(
        f"wall time for the whole plan [s], counted from the request's arrival (queueing "
        f"included): the answer, 200 or 504, comes within it; default the server's "
        f"(SLOSH_DEADLINE, {defaults.DEADLINE})",
        gt=0,
        le=defaults.MAX_DEADLINE,
        optional=True,
    ) = None
    include: IncludeIn = Field(
        IncludeIn(), description="leave out the container path or the knots for a small response"
    )
    spill_margin: Number(
        f"how far the wave at the wall stays below the rim [m]; default {defaults.SPILL_MARGIN}",
        ge=0,
        le=1,
    ) = defaults.SPILL_MARGIN


class TrajectoryPoint(BaseModel):
    positions: list[float] = Field(description="joint positions [rad]")
    velocities: list[float] = Field(description="joint velocities [rad/s]")
    accelerations: list[float] = Field(description="joint accelerations [rad/s^2]")
    time_from_start: float = Field(description="[s]")


class Trajectory(BaseModel):
    """The joint trajectory; mirrors ROS trajectory_msgs/JointTrajectory."""

    joint_names: list[str] = Field(description="the robot's active joints, in order")
    points: list[TrajectoryPoint] = Field(description="uniform in time, sample_period apart")


class ContainerPath(BaseModel):
    """The container centre along the returned trajectory (forward kinematics)."""

    times: list[float] = Field(description="[s], the trajectory's")
    positions: list[list[float]] = Field(description="container centre [m] per time")
    yaw: list[float] = Field(description="container heading [rad], unwrapped")
    axes: list[list[float]] = Field(
        description="container axis per time (unit vector in the world; [0, 0, 1] upright, "
        "tilted by suppression.tilt)"
    )


class Knots(BaseModel):
    """The knots of the NLP's cubic spline (before suppression)."""

    times: list[float] = Field(description="[s]")
    positions: list[list[float]] = Field(description="joint positions [rad] per knot")


class SloshModelOut(BaseModel):
    """The first sloshing mode used, as a pendulum."""

    omega: float = Field(description="natural frequency [rad/s]")
    zeta: float = Field(description="damping ratio [-]")
    pendulum_length: float = Field(description="[m]")
    omega_min: float = Field(
        description="lowest frequency the motion's vertical acceleration "
        "sweeps (seed 000 sec. 4) [rad/s]"
    )
    omega_max: float = Field(description="highest such frequency [rad/s]")
    band_min: float = Field(
        description="low end of the band the plan was made and checked calm over [rad/s] "
        "(suppression.omega_range, or the sweep 5 % wider)"
    )
    band_max: float = Field(description="its high end [rad/s]")


class MetricsOut(BaseModel):
    """What the independent checks measured on the returned motion (1 ms grid)."""

    motion_time: float = Field(description="duration of the returned motion [s]")
    motion_time_unshaped: float = Field(description="duration of the NLP motion [s]")
    residual_sway_deg: float = Field(
        description="largest sway of the simulated nonlinear pendulum in the 5 s after the "
        "motion [deg]"
    )
    residual_sway_unshaped_deg: float = Field(description="the same for the NLP motion [deg]")
    residual_sway_band_deg: list[float] = Field(
        description="the residual [deg] simulated with the pendulum detuned to the band's two "
        "ends (slosh_model.band_min, band_max): how calm the liquid is if its frequency is off"
    )
    max_sway_deg: float = Field(description="largest sway while moving [deg]")
    max_relative_sway_deg: float = Field(
        description="largest sway while moving, measured from the container axis [deg]: the "
        "liquid's motion relative to the container (equal to max_sway_deg within the tilt "
        "tolerance when the container stays upright; much lower with suppression.tilt)"
    )
    min_clearance: float | None = Field(
        description="smallest distance of any capsule to any obstacle [m]; null: no obstacle"
    )
    max_velocity_ratio: float = Field(description="largest |joint velocity| / limit [-]")
    max_jerk_ratio: float = Field(description="largest |joint jerk| / limit [-]")
    max_tilt_deg: float = Field(
        description="largest tilt of the container axis off the world z axis [deg] (within "
        "tilt_tolerance_deg, or the compensating tilt with suppression.tilt)"
    )
    max_wave_height: float | None = Field(
        None,
        description="highest free surface at the wall above rest while moving [m] (the larger "
        "of the multi-mode model, seed 003 eq. 4, and the pendulum); null: pendulum only",
    )
    residual_wave_height: float | None = Field(
        None, description="the same in the 5 s after the motion [m]; null: pendulum only"
    )
    freeboard: float | None = Field(
        None, description="height - fill_height [m]; null: pendulum only (no rim)"
    )


class SolverOut(BaseModel):
    """IPOPT's outcome for the NLP that the returned motion comes from."""

    status: str = Field(description="IPOPT's return status")
    success: bool = Field(
        description="IPOPT converged; false on a 200 when IPOPT stopped short of convergence "
        "with a nearly feasible last iterate, which was made a consistent spline and passed every "
        "check (see notes)"
    )
    iterations: int = Field(description="IPOPT iterations, every stage")
    solve_time_s: float = Field(description="[s]")
    cache_hit: bool = Field(description="the NLP was built before this request")


class TimingsOut(BaseModel):
    """Where the plan's wall time went [s]."""

    ik: float = Field(description="start and goal to joints, and their collision check [s]")
    nlp: float = Field(
        description="the trajectory NLP from every initial guess, each with its dense check [s]"
    )
    suppression: float = Field(
        description="the method, its repairs and dense checks, and the rim rule [s]"
    )
    simulation: float = Field(description="the pendulum simulations of the metrics [s]")
    total: float = Field(description="the whole plan, queueing left out [s]")


class CapsulesOut(BaseModel):
    """Every capsule at each trajectory point: the robot's links, the container last."""

    names: list[str] = Field(description="capsule names, the container last")
    radii: list[float] = Field(description="[m] per capsule")
    a: list[list[list[float]]] = Field(
        description="one end [m] of each capsule at each trajectory point (point, capsule, xyz)"
    )
    b: list[list[list[float]]] = Field(description="the other end [m], the same layout")


class SwayOut(BaseModel):
    """The simulated nonlinear pendulum and the wave at the wall, in transit and in the 5 s
    after the motion (the residual window), on a grid of at most 10 ms."""

    times: list[float] = Field(description="[s] of the returned motion's sway")
    sway_deg: list[float] = Field(description="sway of the returned motion [deg]")
    unshaped_times: list[float] = Field(description="[s] of the NLP motion's sway")
    unshaped_sway_deg: list[float] = Field(
        description="sway of the NLP motion before suppression [deg]"
    )
    wave_times: list[float] = Field(description="[s]; empty for a pendulum")
    wave_height: list[float] = Field(
        description="free surface at the wall above rest [m] (the larger of the two estimates)"
    )
    wave_allowed: float | None = Field(
        description="freeboard less spill_margin [m]: the wave must stay below; null: pendulum"
    )


class PlanResponse(BaseModel):
    """A verified plan: the figures first, then the trajectory."""

    method: str = Field(
        description='the suppression method of the returned motion (the one "auto" chose)'
    )
    metrics: MetricsOut
    slosh_model: SloshModelOut
    solver: SolverOut
    timings: TimingsOut
    notes: list[str] = Field(description="what the planner did beyond the plain solve")
    trajectory: Trajectory
    container: ContainerPath | None = Field(description="null when include.container_path is false")
    knots: Knots | None = Field(description="null when include.knots is false")
    capsules: CapsulesOut | None = Field(None, description="null unless include.capsules is true")
    sway: SwayOut | None = Field(None, description="null unless include.sway is true")


class ErrorDetail(BaseModel):
    code: str = Field(description="stable machine-readable code, e.g. unreachable_goal")
    message: str = Field(description="what is wrong, naming the field, the value and the unit")


class ErrorBody(BaseModel):
    """Every error the service sends has this body."""

    error: ErrorDetail


class LinkCapsuleOut(BaseModel):
    name: str = Field(description="the link")
    frames: list[str] = Field(description="the two frames whose origins the segment joins")
    radius: float = Field(description="[m]")


class MountOut(BaseModel):
    xyz: list[float] = Field(description="container frame origin in the tool frame [m]")
    rpy: list[float] = Field(description="its roll, pitch, yaw in the tool frame [rad] (URDF)")


class RobotOut(BaseModel):
    """A robot the service knows."""

    name: str = Field(description='the value of "robot" in a plan request')
    joint_names: list[str] = Field(description="the active joints, in trajectory order")
    position_limits: list[list[float]] = Field(description="[lower, upper] per joint [rad]")
    velocity_limits: list[float] = Field(description="per joint [rad/s]")
    acceleration_limits: list[float | None] = Field(
        description="per joint [rad/s^2]; null: none (the seed 000 PA10)"
    )
    jerk_limits: list[float] = Field(description="per joint [rad/s^3]")
    link_capsules: list[LinkCapsuleOut] = Field(
        description="the robot's collision capsules (the container's comes from the request)"
    )
    base_frame: str = Field(description="the frame positions are given in")
    tool_frame: str = Field(description="the frame the container is mounted on")
    mount: MountOut = Field(description="the default container frame in the tool frame")
    limit_sources: dict[str, str] = Field(description="where each kind of limit comes from")


class SloshModesRequest(_Strict):
    model_config = ConfigDict(
        extra="forbid",
        json_schema_extra={
            "examples": [{"container": {"radius": 0.075, "fill_height": 0.17}, "n_modes": 2}]
        },
    )

    container: ContainerIn
    n_modes: Integer("how many asymmetric modes; default 1", ge=1, le=20) = 1


class SloshModeOut(BaseModel):
    omega: float = Field(description="natural frequency [rad/s] (seed 001 eq. 1)")
    frequency_hz: float = Field(description="[Hz]")
    zeta: float = Field(description="damping ratio [-] (seed 001/003 eq. 2)")
    pendulum_length: float = Field(description="g / omega^2 [m]")
    mass_fraction: float = Field(description="sloshing mass / liquid mass [-]")


class SloshModesResponse(BaseModel):
    modes: list[SloshModeOut] = Field(description="the asymmetric modes, lowest first")


class ShaperRequest(_Strict):
    model_config = ConfigDict(
        extra="forbid", json_schema_extra={"examples": [{"type": "zvd", "omega": 7.0, "zeta": 0.0}]}
    )

    type: RotationShaperName = Field(description="the shaper")
    omega: Number("natural frequency [rad/s]", ge=defaults.MIN_OMEGA, le=1e4)
    zeta: Number("damping ratio [-]; default 0", ge=0, lt=1) = 0.0
    vibration: Number(
        f"ei, ei2: tolerable residual vibration [-]; default {defaults.EI_VIBRATION}",
        ge=defaults.MIN_VIBRATION,
        lt=0.5,
        optional=True,
    ) = None
    angular_velocity: Number(
        "zv2lin (required): yaw rate [rad/s]",
        ge=defaults.MIN_ANGULAR_VELOCITY,
        le=10,
        optional=True,
    ) = None
    radius: Number(
        "zv2lin (required): pendulum distance from the yaw axis [m]",
        ge=defaults.MIN_LENGTH,
        le=5,
        optional=True,
    ) = None
    travel: Number(
        "zv2lin: yaw travel [rad]; default pi/2", gt=0, le=4 * math.pi, optional=True
    ) = None


class ShaperResponse(BaseModel):
    """Impulse amplitudes and times [s]; for the exponential filter ("exp") its impulse response
    integrated over 100 equal steps of its period (weights at the step starts)."""

    amplitudes: list[float] = Field(description="[-], summing to 1")
    times: list[float] = Field(description="[s]")
    duration: float = Field(description="the shaper's length (its delay) [s]")
