"""The planner's request and result types (frozen dataclasses; the API converts to and from them).

Shapes and units: q (n_samples, n_joints) [rad], positions (n_samples, 3) [m], times [s].
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from planner import defaults
from planner.geometry import Capsule
from planner.nlp import SolveStats
from planner.notes import Note
from planner.pendulum import Pendulum
from planner.slosh import Container
from robots.base import ContainerGeometry, ContainerPose
from robots.urdf import ArmDescription


@dataclass(frozen=True)
class JointTarget:
    """A configuration of all active joints, (n_joints,) [rad]."""

    q: np.ndarray


Endpoint = ContainerPose | JointTarget
Liquid = Container | Pendulum

METHODS = ("none", "shape", "dp", "nlp", "auto")


DECOMPOSITIONS = ("container", "wrist_and_yaw")


@dataclass(frozen=True)
class Suppression:
    """method: "none"; "shape" (task-space post-shaping, seed 000 sec. 3); "dp" (re-timing of
    the NLP path by dynamic programming, seed 002, planner/retime.py); "nlp" (the container's
    pendulum inside the trajectory NLP, planner/nlp.py); "auto" (each of AUTO_METHODS as the
    deadline allows, the fastest calm over the band wins, pipeline.run_auto);
    shaper: translation shaper ("auto": chosen from the frequency band, planner.band), and
    rotation_shaper: yaw shaper (names of planner.shaping);
    decomposition: "container" shapes the container pivot's path and its yaw; "wrist_and_yaw"
    (seed 000 sec. 3.2) shapes the wrist's path and gives the yaw a rectangular rate profile
    over the unshaped time (eq. 21), shaped with the rotation shaper;
    residual_tolerance_deg: largest simulated residual sway "dp" and "nlp" return [deg]; a
    faster re-timing of a shaped motion within it is kept (method_shape.residual_allowed);
    max_sway_deg: "nlp" holds each horizontal sway component below this in transit [deg] (None:
    the default, lowered for a container to what keeps the wave below the rim);
    tilt: tilting compensation (seed 001 sec. 3.2, planner/tilt.py): the container's axis
    follows its liquid's pendulum in transit, upright at rest;
    omega_range: the band of sloshing frequencies [rad/s] the plan must be calm over (None: the
    motion's vertical-acceleration sweep widened by BAND_MARGIN, planner/band.py); shaper
    "auto" chooses from it."""

    method: str = "shape"
    shaper: str = "auto"
    rotation_shaper: str = "zvd"
    decomposition: str = "container"
    residual_tolerance_deg: float = defaults.RESIDUAL_TOLERANCE_DEG
    max_sway_deg: float | None = None
    tilt: bool = False
    omega_range: tuple[float, float] | None = None


@dataclass(frozen=True)
class PlanSpec:
    robot: str | ArmDescription  # a registry name, or a request's own URDF arm
    start: Endpoint
    goal: Endpoint
    obstacles: tuple[Capsule, ...] = ()
    liquid: Liquid = field(default_factory=lambda: Pendulum(length=0.2))
    suppression: Suppression = field(default_factory=Suppression)
    segments: int | None = None  # cubic segments of the NLP; None: the robot's default
    sample_period: float = defaults.SAMPLE_PERIOD
    clearance_margin: float = defaults.CLEARANCE_MARGIN
    tilt_tolerance: float = math.radians(defaults.TILT_TOLERANCE_DEG)
    velocity_scale: float = 1.0
    floor: float = defaults.FLOOR_Z
    deadline: float = defaults.DEADLINE  # [s] wall time for the whole plan
    spill_margin: float = defaults.SPILL_MARGIN  # [m] the wave keeps this far below the rim

    @property
    def container(self) -> ContainerGeometry:
        """The carried container's capsule: the request's container, else (a pendulum only)
        the seed 000 cup of robots.base.ContainerGeometry."""
        if isinstance(self.liquid, Container):
            return ContainerGeometry(self.liquid.radius, self.liquid.height)
        return ContainerGeometry()


@dataclass(frozen=True)
class SloshModel:
    """The pendulum used: omega [rad/s], zeta, pendulum_length [m]; the band of frequencies
    [rad/s] that the final motion's vertical accelerations sweep (seed 000 sec. 4); the band
    [rad/s] it was checked over for robustness (the request's, or the sweep widened)."""

    omega: float
    zeta: float
    pendulum_length: float
    omega_min: float
    omega_max: float
    band_min: float = 0.0  # [rad/s] the band the plan must be calm over (planner.band)
    band_max: float = 0.0


@dataclass(frozen=True)
class Metrics:
    """motion_time [s]; motion_time_unshaped [s] of the NLP solution; sway angles [deg] of the
    simulated nonlinear spherical pendulum (residual: largest in the 5 s after the end);
    min_clearance [m] on the dense grid; ratios: largest |q'| / limit and |q'''| / limit;
    wave heights [m] at the container wall above rest (planner.spill), None for a pendulum."""

    motion_time: float
    motion_time_unshaped: float
    residual_sway_deg: float
    residual_sway_unshaped_deg: float
    max_sway_deg: float
    min_clearance: float
    max_velocity_ratio: float
    max_jerk_ratio: float
    max_tilt_deg: float
    max_wave_height: float | None = None  # [m] at the wall in transit; None: no container
    residual_wave_height: float | None = None  # [m] at the wall after the motion
    freeboard: float | None = None  # [m] height - fill_height
    max_relative_sway_deg: float = 0.0  # [deg] in transit, off the container axis (tilted or not)
    # [deg] residual of the pendulum detuned to the band's two ends (slosh_model.band_min/max)
    residual_sway_band_deg: tuple[float, float] = (0.0, 0.0)


@dataclass(frozen=True)
class PlanResult:
    """times (m,) uniform with the sample period from 0; q, qd, qdd (m, n_joints);
    container_positions (m, 3) [m], container_yaw (m,) [rad] and container_axes (m, 3) (unit,
    the world z axis unless tilted) on the same grid;
    knot_times (n + 1,), knot_positions (n + 1, n_joints) of the NLP spline."""

    method: str  # the suppression method of the returned motion ("auto" names its choice)
    joint_names: tuple[str, ...]
    times: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    container_positions: np.ndarray
    container_yaw: np.ndarray
    container_axes: np.ndarray
    knot_times: np.ndarray
    knot_positions: np.ndarray
    slosh_model: SloshModel
    metrics: Metrics
    solver: SolveStats
    notes: tuple[Note, ...] = ()  # rendered by str() for the response
    # what a viewer draws: every capsule (the container last) at each returned sample,
    # capsule_a, capsule_b (m, k, 3) [m], capsule_radii (k,) [m], capsule_names (k,);
    # the simulated sway of the returned and of the NLP motion (motion, then the rest window),
    # sway_times (s,) [s], sway_deg (s,), sway_unshaped_times, sway_unshaped_deg [deg];
    # the wave at the wall, wave_times (w,) [s], wave_height (w,) [m] (empty for a pendulum)
    capsule_names: tuple[str, ...] = ()
    capsule_a: np.ndarray = field(default_factory=lambda: np.zeros((0, 0, 3)))
    capsule_b: np.ndarray = field(default_factory=lambda: np.zeros((0, 0, 3)))
    capsule_radii: np.ndarray = field(default_factory=lambda: np.zeros(0))
    sway_times: np.ndarray = field(default_factory=lambda: np.zeros(0))
    sway_deg: np.ndarray = field(default_factory=lambda: np.zeros(0))
    sway_unshaped_times: np.ndarray = field(default_factory=lambda: np.zeros(0))
    sway_unshaped_deg: np.ndarray = field(default_factory=lambda: np.zeros(0))
    wave_times: np.ndarray = field(default_factory=lambda: np.zeros(0))
    wave_height: np.ndarray = field(default_factory=lambda: np.zeros(0))
    # [s] per stage: ik (start and goal), nlp (every guess, with its dense check),
    # suppression (the method with its repairs, dense checks and the rim rule), simulation
    # (the metrics' pendulum runs), total
    timings: dict[str, float] = field(default_factory=dict)
