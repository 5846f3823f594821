"""Independent checks of a finished trajectory on a dense grid (1 ms by default).

Nothing here shares code with the NLP's constraints: limits are read off the evaluated
trajectory, clearance comes from the numpy capsule distance of the numpy FK.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from planner import defaults
from planner.geometry import Capsule, capsule_clearance
from planner.nlp import Limits
from planner.spline import SplineTrajectory
from robots.base import ContainerGeometry, Robot


@dataclass(frozen=True)
class Samples:
    """A trajectory on a uniform grid: times (m,) [s]; q, qd, qdd, qddd (m, n_joints)."""

    times: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    qddd: np.ndarray

    @classmethod
    def of_spline(cls, traj: SplineTrajectory, dt: float = defaults.VERIFY_DT) -> Samples:
        t, (q, qd, qdd, qddd) = traj.sample(dt)
        return cls(t, q, qd, qdd, qddd)


@dataclass(frozen=True)
class Report:
    """What the dense check found; ``failures`` lists every violated check, empty when ok.

    velocity_ratio, jerk_ratio: (n_joints,) max |q'| / limit, max |q'''| / limit;
    min_clearance [m] and where it occurs; max_tilt [rad]; position_excess [rad] beyond the limits.
    """

    velocity_ratio: np.ndarray
    jerk_ratio: np.ndarray
    position_excess: float
    min_clearance: float
    min_clearance_at: str
    max_tilt: float
    failures: tuple[str, ...]
    acceleration_ratio: np.ndarray | None = None  # (n_joints,) max |q''| / limit (0: none)

    @property
    def ok(self) -> bool:
        return not self.failures


def check(
    robot: Robot,
    s: Samples,
    obstacles: tuple[Capsule, ...],
    limits: Limits,
    required_clearance: float = 0.0,
    floor: float = defaults.FLOOR_Z,
    container: ContainerGeometry | None = None,
    axes: np.ndarray | None = None,
) -> Report:
    """Check joint position, velocity and jerk limits, clearance >= ``required_clearance`` of every
    robot capsule and of the ``container``'s (default: the seed 000 cup) to every obstacle and
    to the floor, and the container tilt: its axis off ``axes`` (m, 3), the axis commanded by a
    tilting compensation (default: upright, the world z axis)."""
    names = robot.joint_names
    failures = []
    vel = np.max(np.abs(s.qd), axis=0) / limits.velocity
    jerk = np.max(np.abs(s.qddd), axis=0) / limits.jerk
    acc = np.max(np.abs(s.qdd), axis=0) / limits.accel
    for what, ratio in (("velocity", vel), ("acceleration", acc), ("jerk", jerk)):
        for j in np.flatnonzero(ratio > 1.0 + defaults.LIMIT_TOL):
            failures.append(f"joint {names[j]} {what} reaches {ratio[j]:.4f} x its limit")
    excess = np.maximum(s.q - limits.position_upper, limits.position_lower - s.q)
    worst_pos = float(excess.max())
    if worst_pos > defaults.POSITION_TOL:
        j = int(np.argmax(excess.max(axis=0)))
        failures.append(f"joint {names[j]} leaves its position limits by {worst_pos:.2e} rad")
    kin = robot.fk(s.q)
    if axes is None:
        off = kin.tilt
    else:
        cos = np.einsum("mi,mi->m", kin.container_rotation[:, :, 2], axes)
        off = np.arccos(np.clip(cos, -1.0, 1.0))
    tilt = float(off.max())
    if tilt > limits.tilt_tolerance + math.radians(defaults.TILT_VERIFY_SLACK_DEG):
        what = "tilts" if axes is None else "is off its compensating tilt by"
        failures.append(
            f"container {what} {math.degrees(tilt):.3f} deg at t = {s.times[np.argmax(off)]:.3f} s"
        )
    a, b, radii = robot.capsules(s.q, container or ContainerGeometry())
    cap_names = robot.capsule_names
    lowest = robot.lowest(a, b, radii)  # (m, k)
    if lowest.min() < floor - 1e-9:
        i, k = np.unravel_index(np.argmin(lowest), lowest.shape)
        failures.append(
            f"{cap_names[k]} reaches {lowest[i, k]:.3f} m, below the floor at {floor:.3f} m "
            f"(t = {s.times[i]:.3f} s)"
        )
    min_clear, where = math.inf, "no obstacles"
    if obstacles:
        for o, obs in enumerate(obstacles):
            c = capsule_clearance(a, b, radii, obs.a, obs.b, obs.radius)  # (m, k)
            idx = np.unravel_index(np.argmin(c), c.shape)
            if c[idx] < min_clear:
                min_clear = float(c[idx])
                where = f"{cap_names[idx[1]]} vs obstacle {o} at t = {s.times[idx[0]]:.3f} s"
        if min_clear < required_clearance - 1e-9:
            failures.append(f"clearance {min_clear * 1000:.1f} mm: {where}")
    return Report(vel, jerk, worst_pos, min_clear, where, tilt, tuple(failures), acc)
