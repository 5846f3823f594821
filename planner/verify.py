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


GEOMETRIC = frozenset({"tilt", "floor", "clearance"})  # faults of the path itself


@dataclass(frozen=True)
class Fault:
    """One violated check, as a value: kind ("velocity", "acceleration", "jerk" (amount: the
    ratio to the limit), "position" (rad beyond), "tilt" (deg), "floor" (m, the lowest point),
    "clearance" (m)); subject: the joint, or the capsule (and obstacle); time [s] of the worst
    sample (nan: the worst joint over the whole motion); message: the same in words."""

    kind: str
    subject: str
    amount: float
    time: float
    message: str

    @property
    def geometric(self) -> bool:
        """A fault of the path (clearance, floor, tilt), which no re-timing mends."""
        return self.kind in GEOMETRIC


@dataclass(frozen=True)
class Report:
    """What the dense check found; ``faults`` lists every violated check, empty when ok.

    velocity_ratio, jerk_ratio: (n_joints,) max |q'| / limit, max |q'''| / limit;
    min_clearance [m] and where it occurs; max_tilt [rad]; position_excess [rad] beyond the limits.
    """

    velocity_ratio: np.ndarray
    jerk_ratio: np.ndarray
    position_excess: float
    min_clearance: float
    min_clearance_at: str
    max_tilt: float
    faults: tuple[Fault, ...]
    acceleration_ratio: np.ndarray | None = None  # (n_joints,) max |q''| / limit (0: none)

    @property
    def ok(self) -> bool:
        return not self.faults

    @property
    def failures(self) -> tuple[str, ...]:
        """The faults in words, for notes and errors."""
        return tuple(f.message for f in self.faults)

    @property
    def kinds(self) -> frozenset[str]:
        return frozenset(f.kind for f in self.faults)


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
    faults = []
    vel = np.max(np.abs(s.qd), axis=0) / limits.velocity
    jerk = np.max(np.abs(s.qddd), axis=0) / limits.jerk
    acc = np.max(np.abs(s.qdd), axis=0) / limits.accel
    for what, ratio in (("velocity", vel), ("acceleration", acc), ("jerk", jerk)):
        for j in np.flatnonzero(ratio > 1.0 + defaults.LIMIT_TOL):
            msg = f"joint {names[j]} {what} reaches {ratio[j]:.4f} x its limit"
            faults.append(Fault(what, names[j], float(ratio[j]), math.nan, msg))
    excess = np.maximum(s.q - limits.position_upper, limits.position_lower - s.q)
    worst_pos = float(excess.max())
    if worst_pos > defaults.POSITION_TOL:
        j = int(np.argmax(excess.max(axis=0)))
        msg = f"joint {names[j]} leaves its position limits by {worst_pos:.2e} rad"
        faults.append(Fault("position", names[j], worst_pos, math.nan, msg))
    kin = robot.fk(s.q)
    if axes is None:
        off = kin.tilt
    else:
        cos = np.einsum("mi,mi->m", kin.container_rotation[:, :, 2], axes)
        off = np.arccos(np.clip(cos, -1.0, 1.0))
    tilt = float(off.max())
    if tilt > limits.tilt_tolerance + math.radians(defaults.TILT_VERIFY_SLACK_DEG):
        what = "tilts" if axes is None else "is off its compensating tilt by"
        at = float(s.times[np.argmax(off)])
        msg = f"container {what} {math.degrees(tilt):.3f} deg at t = {at:.3f} s"
        faults.append(Fault("tilt", "container", math.degrees(tilt), at, msg))
    a, b, radii = robot.capsules(s.q, container or ContainerGeometry())
    cap_names = robot.capsule_names
    lowest = robot.lowest(a, b, radii)  # (m, k)
    if lowest.min() < floor - 1e-9:
        i, k = np.unravel_index(np.argmin(lowest), lowest.shape)
        msg = (
            f"{cap_names[k]} reaches {lowest[i, k]:.3f} m, below the floor at {floor:.3f} m "
            f"(t = {s.times[i]:.3f} s)"
        )
        faults.append(Fault("floor", cap_names[k], float(lowest[i, k]), float(s.times[i]), msg))
    min_clear, where, subject, when = math.inf, "no obstacles", "", math.nan
    if obstacles:
        for o, obs in enumerate(obstacles):
            c = capsule_clearance(a, b, radii, obs.a, obs.b, obs.radius)  # (m, k)
            idx = np.unravel_index(np.argmin(c), c.shape)
            if c[idx] < min_clear:
                min_clear = float(c[idx])
                subject, when = f"{cap_names[idx[1]]} vs obstacle {o}", float(s.times[idx[0]])
                where = f"{subject} at t = {when:.3f} s"
        if min_clear < required_clearance - 1e-9:
            msg = f"clearance {min_clear * 1000:.1f} mm: {where}"
            faults.append(Fault("clearance", subject, min_clear, when, msg))
    return Report(vel, jerk, worst_pos, min_clear, where, tilt, tuple(faults), acc)
