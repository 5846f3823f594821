"""POST /v1/motion-laws: a container motion without a robot (planner/motion).

Its request and response models, their conversion to and from ``planner.motion.design``, and
the route (included by api/app.py, whose error handlers answer for it).
"""

from __future__ import annotations

import math
from typing import Annotated, Literal

import numpy as np
from fastapi import APIRouter
from pydantic import BaseModel, ConfigDict, Field, model_validator
from scipy.spatial.transform import Rotation

from api import convert
from api.schemas import ContainerIn, Integer, Number, Vec3, _Strict
from planner import defaults
from planner.motion import design, laws
from robots.base import container_rotations

LawName = Literal[tuple(laws.LAWS)]  # type: ignore[valid-type]
MotionMethodName = Literal[design.METHODS]  # type: ignore[valid-type]


class Waypoint(_Strict):
    """A station of a 3-D container path."""

    position: Vec3 = Field(description="container centre [m]")
    stop: Number(
        "time at rest here [s]; null (default): an inner waypoint the motion passes through "
        "without stopping (the first and last waypoints are always rest points, a stop there "
        "is ignored)",
        ge=0,
        le=3600,
        optional=True,
    ) = None


class LimitsIn(_Strict):
    """Bounds of the container path (norms over the axes). Without a duration they set the
    law's length; with one, they only shape a double_s or a bspline."""

    velocity: Number(f"[m/s]; default {defaults.MOTION_VELOCITY}", gt=0, le=100) = (
        defaults.MOTION_VELOCITY
    )
    acceleration: Number(f"[m/s^2]; default {defaults.MOTION_ACCELERATION}", gt=0, le=1000) = (
        defaults.MOTION_ACCELERATION
    )
    jerk: Number(f"[m/s^3]; default {defaults.MOTION_JERK}", gt=0, le=1e6) = defaults.MOTION_JERK


class MotionIncludeIn(_Strict):
    samples: bool = Field(True, description="the motion's samples (times, position, ...)")
    slosh: bool = Field(True, description="the wave and sway histories (10 ms grid)")


EXAMPLE = {
    "stroke": 1.0,
    "duration": 1.0,
    "law": "poly5",
    "method": "zv",
    "container": {"radius": 0.046, "fill_height": 0.0752, "height": 0.2},
}


# exactly one geometry, in the schema too (clients and fuzzers see what the validator checks)
ONE_GEOMETRY = [
    {
        "required": ["stroke"],
        "properties": {"stroke": {"type": "number"}, "waypoints": {"type": "null"}},
    },
    {
        "required": ["waypoints"],
        "properties": {"waypoints": {"type": "array"}, "stroke": {"type": "null"}},
    },
]


class MotionLawRequest(_Strict):
    model_config = ConfigDict(
        extra="forbid", json_schema_extra={"examples": [EXAMPLE], "oneOf": ONE_GEOMETRY}
    )

    stroke: Number(
        "length of a 1-D move along x [m] (a linear axis, seed 003), at least 1e-6 m; give this "
        "or waypoints",
        ge=defaults.MOTION_MIN_STEP,
        le=100,
        optional=True,
    ) = None
    waypoints: Annotated[list[Waypoint], Field(min_length=2, max_length=100)] | None = Field(
        None,
        description="3-D stations, at least 2; legs end at the waypoints with a stop (seed 001 "
        "sec. 4.4); give this or stroke",
    )
    container: ContainerIn = Field(description="the container and its liquid")
    law: LawName = Field(
        "poly5",
        description='base law of each leg: "poly5", "modified_trapezoid", "double_s" (straight '
        'legs between two points) or "bspline" (the uniform cubic B-spline through inner '
        'waypoints); not used by method "fir", which builds its own; default "poly5"',
    )
    method: MotionMethodName = Field(
        "zv",
        description='anti-slosh filter against the first mode: "none", a shaper ("zv", "zvd", '
        '"zvdd", "ei", "ei2"), "exp" (seed 001 eqs. 8-10), "iir" or "iir3" (seed 003 eqs. 8-9), '
        '"fir" (seed 003 sec. 3.4, three windows from a step); default "zv" (seed 003\'s advice '
        "for a prescribed duration)",
    )
    limits: LimitsIn = Field(default_factory=LimitsIn, description="path limits")
    duration: Number(
        "prescribed duration [s] of a single leg (seed 003 sec. 4): the base law is shortened "
        "so that the filtered motion ends then; default null: as fast as the limits allow, "
        "plus the filter's delay",
        gt=0,
        le=600,
        optional=True,
    ) = None
    tau: Number(
        f'"iir", "iir3": the response pole [1/s]; default {defaults.IIR_TAU_PER_OMEGA} omega '
        "(seed 003 used 40-100 1/s)",
        gt=0,
        le=1e4,
        optional=True,
    ) = None
    omega: Number(
        "frequency [rad/s] the filter is tuned to; default the container's first mode (the "
        "prediction always uses the container's own modes)",
        ge=defaults.MIN_OMEGA,
        le=1e4,
        optional=True,
    ) = None
    zeta: Number(
        "damping ratio the filter is tuned to [-]; default the container's first mode's",
        ge=0,
        lt=1,
        optional=True,
    ) = None
    tilt: bool = Field(
        False,
        description="tilt the container after its liquid (seed 001 sec. 3.2): the response "
        "gives its orientation per sample",
    )
    sample_period: Number(
        f"the drive's sample period [s]; default {defaults.MOTION_DT}", ge=1e-4, le=0.05
    ) = defaults.MOTION_DT
    n_modes: Integer(
        f"sloshing modes of the wave prediction; default {defaults.SPILL_MODES}", ge=1, le=10
    ) = defaults.SPILL_MODES
    residual_window: Number(
        f"rest after the motion over which the residual is measured [s]; default "
        f"{defaults.RESIDUAL_WINDOW}",
        gt=0,
        le=60,
    ) = defaults.RESIDUAL_WINDOW
    settle_tolerance: Number(
        f'in-position window [m]: an "iir" motion ends once within it (its tail creeps on '
        f"below it); default {defaults.MOTION_SETTLE_TOLERANCE}",
        gt=0,
        le=0.01,
    ) = defaults.MOTION_SETTLE_TOLERANCE
    spill_margin: Number(
        f"the predicted wave must stay this far below the rim [m]; default {defaults.SPILL_MARGIN}",
        ge=0,
        le=1,
    ) = defaults.SPILL_MARGIN
    allow_spill: bool = Field(
        False,
        description="return the motion even if the predicted wave reaches the rim less "
        "spill_margin (a study of a fast law); default false: 422 would_spill",
    )
    include: MotionIncludeIn = Field(
        default_factory=MotionIncludeIn, description="optional parts of the response"
    )

    @model_validator(mode="after")
    def _one_geometry(self):
        if (self.stroke is None) == (self.waypoints is None):
            raise ValueError("give exactly one of stroke [m] and waypoints")
        return self


class LegOut(BaseModel):
    start: float = Field(description="when the leg starts [s]")
    base_duration: float = Field(description="the base law's duration [s]")
    duration: float = Field(description="the filtered leg's duration [s]")
    delay: float = Field(description="what the filter added [s]")


class StopOut(BaseModel):
    waypoint: int = Field(description="index of the waypoint")
    arrival: float = Field(description="[s]")
    departure: float = Field(description="[s]")
    residual_wave: float = Field(description="highest wave at the wall during the stop [m]")
    residual_sway_deg: float = Field(description="largest pendulum sway during the stop [deg]")


class MotionSlosh(BaseModel):
    """The predicted slosh: the multi-mode model's wave at the wall (seed 003 eqs. 3-4), the
    nonlinear pendulum's sway and its wave estimate (planner/spill.py), in transit and after."""

    omega: float = Field(description="the container's first mode [rad/s]")
    zeta: float = Field(description="its damping ratio [-]")
    filter_omega: float = Field(description="the frequency the filter is tuned to [rad/s]")
    filter_zeta: float = Field(description="the damping ratio it is tuned to [-]")
    peak_wave_model: float = Field(description="highest wave in transit, linear model [m]")
    residual_wave_model: float = Field(description="the same after the motion [m]")
    peak_wave: float = Field(description="highest wave in transit, larger of both estimates [m]")
    residual_wave: float = Field(description="the same after the motion [m]")
    peak_sway_deg: float = Field(
        description="largest sway in transit, from the container axis [deg]"
    )
    residual_sway_deg: float = Field(description="largest sway after the motion [deg]")
    freeboard: float = Field(description="height - fill_height [m]")
    within_rim: bool = Field(description="the highest wave stays below freeboard - spill_margin")
    stops: list[StopOut] = Field(description="the inner stops, in order")
    times: list[float] | None = Field(description="[s], 10 ms; null unless include.slosh")
    wave_model: list[float] | None = Field(description="[m] per time")
    wave_pendulum: list[float] | None = Field(description="[m] per time")
    sway_deg: list[float] | None = Field(description="[deg] per time")


class MotionSamples(BaseModel):
    """The motion on the drive's grid; the derivatives are central differences of the samples."""

    times: list[float] = Field(description="[s]")
    position: list[list[float]] = Field(description="[m] per time (1 axis for a stroke, else 3)")
    velocity: list[list[float]] = Field(description="[m/s]")
    acceleration: list[list[float]] = Field(description="[m/s^2]")
    jerk: list[list[float]] = Field(description="[m/s^3]")
    orientation: list[list[float]] | None = Field(
        description="container orientation quaternion (x, y, z, w) per time; null: upright"
    )


class MotionLawResponse(BaseModel):
    duration: float = Field(
        description="when the motion ends [s] (an iir motion: in position within settle_tolerance)"
    )
    sample_period: float = Field(description="[s]")
    law: str = Field(description='the base law ("fir" for the FIR chain)')
    method: str = Field(description="the anti-slosh filter")
    tau: float | None = Field(description="the IIR pole [1/s]; null for other methods")
    max_velocity: float = Field(description="largest path speed [m/s]")
    max_acceleration: float = Field(description="[m/s^2]")
    max_jerk: float = Field(description="[m/s^3]")
    max_tilt_deg: float = Field(description="largest tilt off upright [deg]")
    legs: list[LegOut] = Field(description="the legs between stops")
    slosh: MotionSlosh
    samples: MotionSamples | None = Field(description="null unless include.samples")


def spec_of(req: MotionLawRequest) -> design.MotionSpec:
    if req.stroke is not None:
        points, stops = np.array([[0.0], [req.stroke]]), ()
    else:
        points = np.array([w.position for w in req.waypoints], dtype=float)
        stops = tuple(w.stop for w in req.waypoints)
    lim = req.limits
    return design.MotionSpec(
        points=points,
        container=convert.container(req.container),
        stops=stops,
        law=req.law,
        method=req.method,
        limits=laws.Limits(lim.velocity, lim.acceleration, lim.jerk),
        duration=req.duration,
        tau=req.tau,
        omega=req.omega,
        zeta=req.zeta,
        tilt=req.tilt,
        dt=req.sample_period,
        n_modes=req.n_modes,
        residual_window=req.residual_window,
        settle_tolerance=req.settle_tolerance,
        spill_margin=req.spill_margin,
        allow_spill=req.allow_spill,
    )


def _norm_max(x: np.ndarray) -> float:
    return float(np.linalg.norm(x, axis=1).max())


def _slosh_out(r: design.MotionLaw, include: bool) -> MotionSlosh:
    p = r.prediction
    wave = p.wave
    step = max(int(round(0.01 / (wave.times[1] - wave.times[0]))), 1)
    pick = slice(None, None, step)
    return MotionSlosh(
        omega=r.mode.omega,
        zeta=r.mode.zeta,
        filter_omega=r.omega,
        filter_zeta=r.zeta,
        peak_wave_model=p.peak_wave_model,
        residual_wave_model=p.residual_wave_model,
        peak_wave=wave.peak,
        residual_wave=wave.residual,
        peak_sway_deg=math.degrees(p.peak_sway),
        residual_sway_deg=math.degrees(p.residual_sway),
        freeboard=r.spill.freeboard,
        within_rim=r.spill.ok,
        stops=[
            StopOut(
                waypoint=s.waypoint,
                arrival=s.arrival,
                departure=s.departure,
                residual_wave=s.wave,
                residual_sway_deg=math.degrees(s.sway),
            )
            for s in p.stops
        ],
        times=convert.rounded(wave.times[pick], 6) if include else None,
        wave_model=convert.rounded(wave.model[pick], 7) if include else None,
        wave_pendulum=convert.rounded(wave.pendulum[pick], 7) if include else None,
        sway_deg=convert.rounded(np.degrees(p.angles[pick]), 5) if include else None,
    )


def _orientation(axes: np.ndarray | None) -> list | None:
    if axes is None:
        return None
    frames = container_rotations(np.zeros(axes.shape[0]), axes)
    return convert.rounded(Rotation.from_matrix(frames).as_quat(), 9)


def response_of(req: MotionLawRequest, r: design.MotionLaw) -> MotionLawResponse:
    tilt = 0.0 if r.axes is None else math.degrees(float(np.arccos(r.axes[:, 2].min())))
    samples = None
    if req.include.samples:
        samples = MotionSamples(
            times=convert.rounded(r.times, 6),
            position=convert.rounded(r.positions, 9),
            velocity=convert.rounded(r.velocities, 7),
            acceleration=convert.rounded(r.accelerations, 5),
            jerk=convert.rounded(r.jerks, 3),
            orientation=_orientation(r.axes),
        )
    return MotionLawResponse(
        duration=r.duration,
        sample_period=req.sample_period,
        law="fir" if req.method == "fir" else req.law,
        method=req.method,
        tau=r.tau,
        max_velocity=_norm_max(r.velocities),
        max_acceleration=_norm_max(r.accelerations),
        max_jerk=_norm_max(r.jerks),
        max_tilt_deg=tilt,
        legs=[
            LegOut(
                start=leg.start * req.sample_period,
                base_duration=leg.base_duration,
                duration=leg.duration,
                delay=leg.delay,
            )
            for leg in r.legs
        ],
        slosh=_slosh_out(r, req.include.slosh),
        samples=samples,
    )


router = APIRouter()


@router.post(
    "/v1/motion-laws",
    response_model=MotionLawResponse,
    responses={},  # filled by api/app.py with the shared error statuses
)
def motion_laws(req: MotionLawRequest) -> MotionLawResponse:
    """A container motion without a robot: a base law per leg, its anti-slosh filter, stops,
    an optional prescribed duration and tilt, and the predicted slosh (seed 001, seed 003)."""
    return response_of(req, design.design(spec_of(req)))
