"""The slosh a container motion causes: the wave at the wall and the pendulum's sway.

Two independent estimates on the same motion, as the plan pipeline verifies its motions
(planner/spill.py): the multi-mode mass-spring-damper model (seed 003 eqs. 3-4) for the wave
height at the wall, and the simulated nonlinear spherical pendulum of the first mode for the
sway (taken from the container's axis when it tilts, seed 001 sec. 3.2). Reported in transit,
in the rest window after the motion, and during each stop.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from planner import pendulum, spill
from planner.pendulum import Pendulum, SwayHistory
from planner.slosh import Container
from planner.tilt import relative_angles


@dataclass(frozen=True)
class StopReport:
    """The liquid during one stop: waypoint index, arrival and departure [s] (in position and
    leaving), the highest wave at the wall [m] (either estimate) and the largest sway [rad]."""

    waypoint: int
    arrival: float
    departure: float
    wave: float
    sway: float


@dataclass(frozen=True)
class Prediction:
    """wave: the wall height (model and pendulum estimates) over the motion and its rest window;
    sway: the simulated pendulum; angles: (n,) [rad] its sway from the container axis (from
    the vertical when upright) on ``wave.times``; stops: the inner stops."""

    wave: spill.WaveHistory
    sway: SwayHistory
    angles: np.ndarray
    stops: tuple[StopReport, ...]

    @property
    def moving(self) -> np.ndarray:
        return self.wave.times <= self.wave.motion_end + 1e-12

    @property
    def peak_wave_model(self) -> float:
        """Highest wave at the wall in transit by the linear model (seed 003 eq. 4) [m]."""
        return float(self.wave.model[self.moving].max())

    @property
    def residual_wave_model(self) -> float:
        """... and in the rest window after the motion [m]."""
        return float(self.wave.model[self.wave.times >= self.wave.motion_end - 1e-12].max())

    @property
    def peak_sway(self) -> float:
        """Largest sway in transit, from the container axis [rad]."""
        return float(self.angles[self.moving].max())

    @property
    def residual_sway(self) -> float:
        return float(self.angles[self.wave.times >= self.wave.motion_end - 1e-12].max())


def predict(times, positions, axes, container: Container, pend: Pendulum, legs, spec):
    """The prediction on a motion: times (n,) [s], positions (n, 3) [m], axes (n, 3) or None;
    ``legs``: the design's LegReports (a stop lasts from one leg's arrival to the next leg's
    start); ``spec``: n_modes, residual_window, dt and the waypoints' stops."""
    sway = pendulum.simulate(times, positions, pend, spec.residual_window)
    wave = spill.wave(times, positions, sway, container, spec.n_modes, spec.residual_window, axes)
    if axes is None:
        angles = sway.angles
    else:
        rest = np.repeat([[0.0, 0.0, 1.0]], sway.times.size - times.size, axis=0)
        angles = relative_angles(sway.directions, np.vstack([axes, rest]))
    angles = np.interp(wave.times, sway.times, angles)
    stops = []
    inner = [k for k, s in enumerate(spec.stops) if s is not None and 0 < k < len(spec.stops) - 1]
    for i, (leg, nxt) in enumerate(zip(legs[:-1], legs[1:], strict=True)):
        arrival = leg.start * spec.dt + leg.duration
        departure = nxt.start * spec.dt
        inside = (wave.times >= arrival - 1e-12) & (wave.times <= departure + 1e-12)
        stops.append(
            StopReport(
                waypoint=inner[i],
                arrival=arrival,
                departure=departure,
                wave=float(wave.height[inside].max()) if inside.any() else math.nan,
                sway=float(angles[inside].max()) if inside.any() else math.nan,
            )
        )
    return Prediction(wave, sway, angles, tuple(stops))
