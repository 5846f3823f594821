"""Pydantic v2 models of the HTTP API v1 (the contract in ARCHITECTURE.md)."""

from __future__ import annotations

import math
from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field

from planner import defaults

Finite = Annotated[float, Field(allow_inf_nan=False)]
Positive = Annotated[float, Field(gt=0, allow_inf_nan=False)]
Vec3 = Annotated[list[Finite], Field(min_length=3, max_length=3)]
ShaperName = Literal["zv", "zvd", "zvdd", "ei", "ei2", "exp"]
RotationShaperName = Literal["zv", "zvd", "zvdd", "ei", "ei2", "exp", "zv2lin"]


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid")


class Pose(_Strict):
    """An upright container pose: centre position [m] and yaw about world z [rad]."""

    position: Vec3
    yaw: Annotated[float, Field(ge=-4 * math.pi, le=4 * math.pi, allow_inf_nan=False)] = 0.0


class Joints(_Strict):
    """A configuration of every active joint [rad], in the robot's joint order."""

    joints: Annotated[list[Finite], Field(min_length=1, max_length=16)]


class Obstacle(_Strict):
    """A capsule: segment a-b [m] and radius [m] (a == b is a sphere)."""

    a: Vec3
    b: Vec3
    radius: Annotated[float, Field(gt=0, le=10, allow_inf_nan=False)]


class ContainerIn(_Strict):
    radius: Annotated[float, Field(gt=0, le=5, allow_inf_nan=False)]
    fill_height: Annotated[float, Field(gt=0, le=10, allow_inf_nan=False)]
    height: Annotated[float, Field(gt=0, le=10, allow_inf_nan=False)] | None = None
    kinematic_viscosity: Annotated[float, Field(gt=0, le=1, allow_inf_nan=False)] | None = None
    gravity: Annotated[float, Field(gt=0, le=100, allow_inf_nan=False)] | None = None


class PendulumIn(_Strict):
    length: Annotated[float, Field(gt=0, le=100, allow_inf_nan=False)]
    damping_ratio: Annotated[float, Field(ge=0, lt=1, allow_inf_nan=False)] = 0.0


class ContainerLiquid(_Strict):
    container: ContainerIn


class PendulumLiquid(_Strict):
    pendulum: PendulumIn


class SuppressionIn(_Strict):
    """method: "shape" post-shapes the NLP motion (seed 000); "dp" re-times the NLP path by
    dynamic programming (seed 002); "nlp" plans with the container's pendulum inside the NLP
    (on 10 segments, whatever ``segments`` says: that field sizes the plain NLP it starts from);
    "none" returns the NLP motion as it is. residual_tolerance_deg: the largest simulated
    residual sway "dp" and "nlp" accept; max_sway_deg: "nlp"'s bound on each horizontal sway
    component during the motion (default 10 deg, lower when a container's wave would reach its
    rim)."""

    method: Literal["none", "shape", "dp", "nlp"] = "shape"
    shaper: ShaperName = "zvd"
    rotation_shaper: RotationShaperName = "zvd"
    decomposition: Literal["container", "wrist_and_yaw"] = "container"
    residual_tolerance_deg: Annotated[float, Field(gt=0.0, le=10.0, allow_inf_nan=False)] = (
        defaults.RESIDUAL_TOLERANCE_DEG
    )
    max_sway_deg: Annotated[float, Field(gt=0.0, le=30.0, allow_inf_nan=False)] | None = None


PLAN_EXAMPLE = {
    "robot": "pa10",
    "start": {"position": [0.3, -1.0, 0.2], "yaw": -1.5708},
    "goal": {"position": [0.7, 0.5, 0.2], "yaw": 0.0},
    "obstacles": [{"a": [0.5, -0.3, 0.0], "b": [0.5, -0.3, 1.0], "radius": 0.05}],
    "liquid": {"pendulum": {"length": 0.2}},
    "suppression": {"method": "shape", "shaper": "zvd", "rotation_shaper": "zvd"},
    "segments": 6,
    "sample_period": 0.01,
}


class PlanRequest(_Strict):
    model_config = ConfigDict(extra="forbid", json_schema_extra={"examples": [PLAN_EXAMPLE]})

    robot: Annotated[str, Field(min_length=1, max_length=64)] = "pa10"
    start: Pose | Joints
    goal: Pose | Joints
    obstacles: Annotated[list[Obstacle], Field(max_length=32)] = []
    liquid: ContainerLiquid | PendulumLiquid = ContainerLiquid(
        container=ContainerIn(radius=0.075, fill_height=0.17)
    )
    suppression: SuppressionIn = SuppressionIn()
    segments: Annotated[int, Field(ge=3, le=24)] = 6
    sample_period: Annotated[float, Field(ge=0.001, le=0.1, allow_inf_nan=False)] = 0.01
    clearance_margin: Annotated[float, Field(ge=0, le=0.5, allow_inf_nan=False)] = 0.01
    tilt_tolerance_deg: Annotated[float, Field(gt=0, le=10, allow_inf_nan=False)] = 1.0
    velocity_scale: Annotated[float, Field(gt=0, le=1, allow_inf_nan=False)] = 1.0
    floor: Annotated[float, Field(ge=-10, le=10, allow_inf_nan=False)] | None = 0.0
    deadline: Annotated[float, Field(gt=0, le=120, allow_inf_nan=False)] | None = None


class TrajectoryPoint(BaseModel):
    positions: list[float]
    velocities: list[float]
    accelerations: list[float]
    time_from_start: float


class Trajectory(BaseModel):
    """Mirrors ROS trajectory_msgs/JointTrajectory."""

    joint_names: list[str]
    points: list[TrajectoryPoint]


class ContainerPath(BaseModel):
    times: list[float]
    positions: list[list[float]]
    yaw: list[float]


class Knots(BaseModel):
    times: list[float]
    positions: list[list[float]]


class SloshModelOut(BaseModel):
    omega: float
    zeta: float
    pendulum_length: float
    omega_min: float
    omega_max: float


class MetricsOut(BaseModel):
    motion_time: float
    motion_time_unshaped: float
    residual_sway_deg: float
    residual_sway_unshaped_deg: float
    max_sway_deg: float
    min_clearance: float | None
    max_velocity_ratio: float
    max_jerk_ratio: float
    max_tilt_deg: float


class SolverOut(BaseModel):
    status: str
    success: bool
    iterations: int
    solve_time_s: float
    cache_hit: bool


class PlanResponse(BaseModel):
    trajectory: Trajectory
    container: ContainerPath
    knots: Knots
    slosh_model: SloshModelOut
    metrics: MetricsOut
    solver: SolverOut
    notes: list[str]


class ErrorDetail(BaseModel):
    code: str
    message: str


class ErrorBody(BaseModel):
    error: ErrorDetail


class RobotOut(BaseModel):
    name: str
    joint_names: list[str]
    position_limits: list[list[float]]
    velocity_limits: list[float]
    jerk_limits: list[float]
    link_capsules: list[dict]


class SloshModesRequest(_Strict):
    model_config = ConfigDict(
        extra="forbid",
        json_schema_extra={
            "examples": [{"container": {"radius": 0.075, "fill_height": 0.17}, "n_modes": 2}]
        },
    )

    container: ContainerIn
    n_modes: Annotated[int, Field(ge=1, le=20)] = 1


class SloshModeOut(BaseModel):
    omega: float
    frequency_hz: float
    zeta: float
    pendulum_length: float
    mass_fraction: float


class SloshModesResponse(BaseModel):
    modes: list[SloshModeOut]


class ShaperRequest(_Strict):
    model_config = ConfigDict(
        extra="forbid", json_schema_extra={"examples": [{"type": "zvd", "omega": 7.0, "zeta": 0.0}]}
    )

    type: RotationShaperName
    omega: Annotated[float, Field(gt=0, le=1e4, allow_inf_nan=False)]
    zeta: Annotated[float, Field(ge=0, lt=1, allow_inf_nan=False)] = 0.0
    vibration: Annotated[float, Field(gt=0, lt=0.5, allow_inf_nan=False)] | None = None
    # zv2lin: yaw rate [rad/s], pendulum radius from the yaw axis [m], yaw travel [rad]
    angular_velocity: Annotated[float, Field(gt=0, le=10, allow_inf_nan=False)] | None = None
    radius: Annotated[float, Field(gt=0, le=5, allow_inf_nan=False)] | None = None
    travel: Annotated[float, Field(gt=0, le=4 * math.pi, allow_inf_nan=False)] | None = None


class ShaperResponse(BaseModel):
    """Impulse amplitudes and times [s]; for the exponential filter ("exp") its impulse response
    integrated over 100 equal steps of its period (weights at the step starts)."""

    amplitudes: list[float]
    times: list[float]
    duration: float
