"""What every step of a plan shares: the dense check, sampled motions and their derivatives, the
simulated sway, the frequency band of a motion, and the NLP candidate type."""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from planner import (
    band,
    defaults,
    library,
    nlp,
    shaping,
    slosh,
    spill,
    verify,
)
from planner.cancel import Cancel
from planner.notes import Note
from planner.pendulum import Pendulum, SwayHistory, simulate
from planner.runtime import Runtime
from planner.spec import (
    PlanSpec,
)
from planner.spline import uniform_stretch
from robots.base import Robot


@dataclass(frozen=True)
class Candidate:
    """An NLP solution that passed the dense check; ``limits``: the ones its NLP was solved with
    (the request's, or tightened where the path between the NLP's samples failed); ``notes``
    say how."""

    solution: nlp.Solution
    name: str
    limits: nlp.Limits
    notes: tuple[Note, ...] = ()
    method: str = ""  # the suppression method that made the final motion ("auto" chooses)
    # what method "shape" did on the nearby plan this candidate was warm-started from
    retiming: library.Retiming | None = None
    # what method "nlp" solved on that plan (its pendulum NLP starts from it)
    sway: library.SwayStart | None = None
    # what method "dp" re-timed on that plan (its first horizon and inputs)
    dp: library.DPStart | None = None


@dataclass(frozen=True)
class Context:
    """What the suppression steps of one plan read: the robot; the request (``spec``; a re-plan
    makes it gentler, "auto" sets its method); its joint limits; the liquid's pendulum; start
    and goal q0, qf: (n_joints,) [rad]; the dense grid's period dt [s]; the deadline (a
    time.perf_counter time); the runtime (planner.runtime)."""

    robot: Robot
    spec: PlanSpec
    lim: nlp.Limits
    pend: Pendulum
    q0: np.ndarray
    qf: np.ndarray
    dt: float
    deadline: float
    rt: Runtime  # the build caches and the worker pool the plan uses
    cancel: Cancel | None = None  # set when the plan's request is given up (504, disconnect)

    @property
    def parts(self) -> tuple:
        """(robot, q0, qf, spec, lim, pend, dt, deadline), the order the helpers take them in."""
        return self.robot, self.q0, self.qf, self.spec, self.lim, self.pend, self.dt, self.deadline

    def with_method(self, method: str) -> Context:
        """The context with the request's suppression method replaced ("auto" tries several)."""
        suppression = replace(self.spec.suppression, method=method)
        return replace(self, spec=replace(self.spec, suppression=suppression))


@dataclass(frozen=True)
class Outcome:
    """A suppression method's verified motion.

    candidate: the NLP solution it came from (its ``method`` set by "auto"); final: the motion on
    the dense grid; unshaped: the NLP motion the method started from; report: the final
    motion's dense check; notes: what the method did; sway: the final motion's simulated sway
    (None until simulated); retiming: how method "shape" re-timed the NLP motion (None: it
    did not), kept for the near repeats of this plan (planner.library); plain and sway_start:
    method "nlp"'s plain NLP candidate and what its pendulum NLP solved, kept for the same;
    tilted: the motion tilts the container itself (method "nlp" plans the tilting
    compensation inside its NLP), so no tilt is added after it."""

    candidate: Candidate
    final: verify.Samples
    unshaped: verify.Samples
    report: verify.Report
    notes: tuple[Note, ...]
    sway: SwayHistory | None = None
    retiming: library.Retiming | None = None
    plain: Candidate | None = None
    sway_start: library.SwayStart | None = None
    tilted: bool = False
    dp_start: library.DPStart | None = None  # what method "dp" re-timed, kept for the same


def dense_check(robot: Robot, s: verify.Samples, spec: PlanSpec, lim: nlp.Limits, axes=None):
    """verify.check of a motion against the request's obstacles, floor and container (its axis
    against ``axes`` (m, 3) when a tilting compensation commands them)."""
    return verify.check(
        robot, s, spec.obstacles, lim, floor=spec.floor, container=spec.container, axes=axes
    )


def fine_dt(sample_period: float) -> tuple[float, int]:
    k = max(int(math.ceil(sample_period / defaults.VERIFY_DT - 1e-9)), 1)
    return sample_period / k, k


def derivatives(q: np.ndarray, dt: float) -> verify.Samples:
    """Velocities, accelerations and jerks of a sampled path at rest at both ends (central
    differences on a grid padded with the resting ends)."""
    pad = np.vstack([np.repeat(q[:1], 3, axis=0), q, np.repeat(q[-1:], 3, axis=0)])
    qd = np.gradient(pad, dt, axis=0)
    qdd = np.gradient(qd, dt, axis=0)
    qddd = np.gradient(qdd, dt, axis=0)
    inner = slice(3, 3 + q.shape[0])
    t = dt * np.arange(q.shape[0])
    return verify.Samples(t, q, qd[inner], qdd[inner], qddd[inner])


def yaw_travel(robot: Robot, s: verify.Samples) -> float:
    """Net yaw of a motion [rad], unwrapped along the whole path (it may exceed pi)."""
    yaw = np.unwrap(robot.fk(s.q).yaw)
    return float(yaw[-1] - yaw[0])


def vertical_acceleration(z: np.ndarray, dt: float, filt=None) -> np.ndarray:
    """(m,) the container's vertical acceleration [m/s^2] from its heights z (m,) [m] on a grid
    of dt [s] (second differences), the heights first smoothed by ``filt`` if given."""
    if filt is not None:
        z = shaping.shape(z, dt, filt)
    return np.gradient(np.gradient(z, dt), dt)


def motion_band(spec: PlanSpec, pend: Pendulum, z_acc: np.ndarray) -> band.Band:
    """The band a motion with vertical accelerations z_acc must be calm over (planner.band)."""
    return band.of_motion(spec.suppression.omega_range, pend.omega, z_acc, pend.gravity)


def band_sways(robot: Robot, q: np.ndarray, dt: float, pend: Pendulum, omegas) -> list:
    """The simulated sway of a motion with the pendulum detuned to each of ``omegas`` [rad/s]."""
    return [sway_of(robot, q, dt, band.detuned(pend, w)) for w in omegas]


def limit_ratio(final: verify.Samples, lim) -> np.ndarray:
    """Per sample, the largest of |q'| / limit, (|q''| / limit)^(1/2) and (|jerk| / limit)^(1/3)
    over the joints: the factor by which time must stretch there (a stretch c divides q' by c,
    q'' by c^2 and the jerk by c^3)."""
    return np.maximum.reduce(
        [
            np.max(np.abs(final.qd) / lim.velocity, axis=1),
            np.max(np.abs(final.qdd) / lim.accel, axis=1) ** (1 / 2),
            np.max(np.abs(final.qddd) / lim.jerk, axis=1) ** (1 / 3),
        ]
    )


def uniform_need(report: verify.Report) -> float:
    """The uniform slow-down that brings a motion within its velocity and jerk limits (a stretch
    c divides q' by c and the jerk by c^3), with 1 % to spare."""
    acc = 0.0 if report.acceleration_ratio is None else float(report.acceleration_ratio.max())
    return 1.01 * uniform_stretch(
        float(report.velocity_ratio.max()), acc, float(report.jerk_ratio.max())
    )


def geometric(report) -> bool:
    """Whether a dense check (a verify.Report) failed on the path itself (clearance, floor,
    tilt), which no re-timing mends, rather than on a velocity or jerk limit only."""
    return any(f.geometric for f in report.faults)


def box_smooth(x: np.ndarray, width: int) -> np.ndarray:
    return np.convolve(x, np.ones(width + 1) / (width + 1), mode="same")


def sway_grid(robot: Robot, q: np.ndarray, dt: float, axes: bool = False) -> tuple:
    """The container path of a dense motion on a grid of at most 10 ms: times (m,) [s],
    positions (m, 3) [m] (and with ``axes`` the container axes (m, 3))."""
    step = max(int(round(0.01 / dt)), 1)
    qs = q[::step]
    if (q.shape[0] - 1) % step:
        qs = np.vstack([qs, q[-1:]])
    kin = robot.fk(qs)
    t = dt * step * np.arange(qs.shape[0])
    if axes:
        return t, kin.container_position, kin.container_rotation[:, :, 2]
    return t, kin.container_position


def sway_of(robot: Robot, q: np.ndarray, dt: float, pend: Pendulum):
    """Simulated sway of the container's pendulum, on a grid of at most 10 ms."""
    return simulate(*sway_grid(robot, q, dt), pend)


def liquid_check(robot: Robot, q: np.ndarray, dt: float, spec: PlanSpec, sway):
    """The rim rule on a final motion (planner.spill): the wave of the request's container,
    from its simulated sway ``sway`` and the multi-mode model; None for a pendulum only (no rim
    to check)."""
    if not isinstance(spec.liquid, slosh.Container):
        return None
    t, pos, axes = sway_grid(robot, q, dt, axes=True)
    wave = spill.wave(t, pos, sway, spec.liquid, axes=axes if spec.suppression.tilt else None)
    return spill.check(wave, spec.liquid, spec.spill_margin)


def slowed(candidates, slow: float) -> list:
    """The NLP candidates, each motion ``slow`` times slower (accelerations 1 / slow^2)."""
    return [
        replace(c, solution=replace(c.solution, trajectory=c.solution.trajectory.time_scaled(slow)))
        for c in candidates
    ]
