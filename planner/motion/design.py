"""A container motion without a robot: legs, their anti-slosh filter, stops, tilt, prediction.

``design(spec)`` sequences the steps: split the waypoints into legs at their stops, build each
leg's base law and filter it (seed 003 sec. 4 for a prescribed duration), join the legs with the
stops, tilt the container after its liquid on request (seed 001 sec. 3.2), and predict the slosh
on the result (``prediction``).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from planner import defaults, shaping, spill, tilt
from planner.errors import InvalidInput, VerificationFailed, WouldSpill
from planner.motion import filters, laws
from planner.motion.prediction import Prediction, predict
from planner.pendulum import Pendulum
from planner.slosh import Container, SloshMode, modes

METHODS = ("none", "zv", "zvd", "zvdd", "ei", "ei2", "exp", "iir", "iir3", "fir")


@dataclass(frozen=True)
class MotionSpec:
    """What to move and how.

    points: (m, d) [m] the stroke's ends ([[0], [stroke]], d = 1) or the waypoints (d = 3);
    stops: (m,) [s] time at rest at each point, None at an inner point the motion passes through
    (the first and last points are always rest points; a stop there is ignored); law: a name of
    ``laws.LAWS``; method: one of ``METHODS``; duration [s]: prescribed (one leg only) or None;
    tau [1/s]: the IIR pole (default IIR_TAU_PER_OMEGA omega); omega [rad/s], zeta: the mode
    to suppress when not the container's first; dt: the drive's sample period [s].
    """

    points: np.ndarray
    container: Container
    stops: tuple = ()
    law: str = "poly5"
    method: str = "none"
    limits: laws.Limits = field(default_factory=laws.Limits)
    duration: float | None = None
    tau: float | None = None
    omega: float | None = None
    zeta: float | None = None
    tilt: bool = False
    dt: float = defaults.MOTION_DT
    n_modes: int = defaults.SPILL_MODES
    residual_window: float = defaults.RESIDUAL_WINDOW
    settle_tolerance: float = defaults.MOTION_SETTLE_TOLERANCE
    spill_margin: float = defaults.SPILL_MARGIN
    allow_spill: bool = False


@dataclass(frozen=True)
class LegReport:
    """One leg: its start sample, the base law's duration [s], the filtered leg's duration
    [s] (in position within the settle tolerance) and the filter's delay [s]."""

    start: int
    base_duration: float
    duration: float

    @property
    def delay(self) -> float:
        return self.duration - self.base_duration


@dataclass(frozen=True)
class MotionLaw:
    """The designed motion on the drive's grid.

    times: (n,) [s]; positions, velocities, accelerations, jerks: (n, d) [m, m/s, m/s^2,
    m/s^3] (the derivatives are central differences of the samples, as the drive sees them);
    axes: (n, 3) the container axis, or None upright; duration [s]: in position within the
    settle tolerance; legs; mode: the container's first mode; omega [rad/s], zeta, tau [1/s]:
    what the filter is tuned to; prediction: the slosh on this motion; spill: the rim rule.
    """

    times: np.ndarray
    positions: np.ndarray
    velocities: np.ndarray
    accelerations: np.ndarray
    jerks: np.ndarray
    axes: np.ndarray | None
    duration: float
    legs: tuple[LegReport, ...]
    mode: SloshMode
    omega: float
    zeta: float
    tau: float | None
    prediction: Prediction
    spill: spill.SpillReport


def _legs(spec: MotionSpec) -> list[tuple[np.ndarray, float]]:
    """The waypoints split at their stops: (points of the leg, stop after it [s])."""
    pts = np.asarray(spec.points, dtype=float)
    stops = list(spec.stops) or [None] * pts.shape[0]
    if len(stops) != pts.shape[0]:
        raise InvalidInput(
            f"{len(stops)} stops for {pts.shape[0]} waypoints: give one per waypoint",
            field="waypoints",
        )
    out, begin = [], 0
    for i in range(1, pts.shape[0]):
        if i == pts.shape[0] - 1 or stops[i] is not None:
            dwell = 0.0 if i == pts.shape[0] - 1 else float(stops[i])
            out.append((pts[begin : i + 1], dwell))
            begin = i
    return out


def _settled(x: np.ndarray, tolerance: float) -> int:
    """Index of the first sample after which the motion stays within ``tolerance`` [m] of
    its last sample."""
    err = np.max(np.abs(x - x[-1]), axis=1)
    far = np.nonzero(err > tolerance)[0]
    return int(far[-1]) + 1 if far.size else 0


def _end(x: np.ndarray, spec: MotionSpec, filt) -> float:
    """When a filtered leg ends [s]: its last moving sample, or with an IIR filter the time it is
    in position within the settle tolerance (its tail creeps on below it)."""
    move = float(np.max(np.abs(x[-1] - x[0]))) or 1.0
    iir = isinstance(filt, filters.IIRFilter)
    return _settled(x, spec.settle_tolerance if iir else 1e-12 * move) * spec.dt


def _filtered_leg(points, spec: MotionSpec, filt, mode: tuple, base_duration):
    """(positions (n, d), base duration [s]) of one leg through its filter; mode: (omega
    [rad/s], zeta, damped period [s]) suppressed."""
    omega, zeta, period = mode
    if spec.method == "fir":
        if points.shape[0] != 2:
            raise InvalidInput(
                'method "fir" builds a straight leg between two points; give the inner '
                "waypoints a stop",
                field="method",
            )
        length = float(laws.checked_steps(points)[0])
        lim = spec.limits
        dur = None if base_duration is None else base_duration + period
        widths = filters.fir_widths(length, period, lim.velocity, lim.acceleration, lim.jerk, dur)
        x = filters.fir_chain(points[0], points[1], widths, omega, zeta, spec.dt)
        return x, widths[0] + widths[1]
    base = laws.leg(spec.law, points, spec.limits, base_duration, spec.dt)
    x = base.positions if filt is None else filters.apply(filt, base.positions, spec.dt)
    return x, base.duration


def _leg_to_duration(points, spec: MotionSpec, filt, mode: tuple):
    """One leg made to end at the prescribed duration (seed 003 sec. 4): the base law shortened
    by the filter's delay (known for a shaper, a window and the FIR chain; measured for an IIR
    filter), then by what the drive's grid adds, until the leg ends no later than the duration
    and at most MOTION_DURATION_TOLERANCE earlier (seed 003 iterates its IIR filter to 1 ms)."""
    target = spec.duration
    known = 0.0 if filt is None else filters.delay(filt)
    if spec.method == "fir":
        known = mode[2]
    base = target - (known or 0.0)
    for _ in range(defaults.MOTION_DURATION_ITERATIONS):
        if base <= 0.0:
            raise InvalidInput(_too_short(spec, filt, known), field="duration")
        x, b = _filtered_leg(points, spec, filt, mode, base)
        got = _end(x, spec, filt)
        if target - defaults.MOTION_DURATION_TOLERANCE <= got <= target + 1e-9:
            return x, b
        base -= got - target
    raise InvalidInput(
        f"the filtered law did not settle to {target:.3f} s within "
        f"{defaults.MOTION_DURATION_ITERATIONS} re-timings (last {got:.4f} s)",
        field="duration",
    )


def _too_short(spec: MotionSpec, filt, known: float | None) -> str:
    if known is None:
        return (
            f"duration {spec.duration:.3f} s is too short for the IIR filter with tau "
            f"{filt.tau:.1f} 1/s: its delay leaves the base law no time; raise the duration or tau"
        )
    return (
        f"duration {spec.duration:.3f} s is not longer than the {spec.method} filter's delay "
        f"{known:.3f} s (plus a sample period): the base law would have no time left"
    )


def _verify(positions: np.ndarray, spec: MotionSpec, j: np.ndarray, legs, reports) -> None:
    """The independent end checks: the samples start and end at the first and last point and at
    rest there, and every waypoint with a stop is held for its stop (``legs``: the points and
    stop of each leg, ``reports``: where each starts)."""
    pts = np.asarray(spec.points, dtype=float)
    scale = max(float(np.max(np.abs(pts))), 1.0)
    faults = []
    if np.max(np.abs(positions[0] - pts[0])) > 1e-9 * scale:
        faults.append("the motion does not start at the first point")
    if np.max(np.abs(positions[-1] - pts[-1])) > 1e-9 * scale:
        faults.append("the motion does not end at the last point")
    # from rest, a jerk-bounded motion moves at most j dt^3 / 6 in its first sample
    step = float(np.max(np.abs(j))) * spec.dt**3 + 1e-12 * scale
    first, last = np.abs(positions[1] - positions[0]), np.abs(positions[-1] - positions[-2])
    if max(first.max(), last.max()) > step:
        faults.append("the motion is not at rest at its ends (a step in its first or last sample)")
    if not np.all(np.isfinite(positions)):
        faults.append("the motion has non-finite samples")
    for (points, dwell), nxt in zip(legs[:-1], reports[1:], strict=True):
        held = positions[nxt.start - int(round(dwell / spec.dt)) : nxt.start + 1]
        if np.max(np.abs(held - points[-1])) > 1e-9 * scale:
            faults.append(f"the motion is not at rest at {points[-1]} for its {dwell} s stop")
    if faults:
        raise VerificationFailed("; ".join(faults), field="motion")


def _spatial(positions: np.ndarray) -> np.ndarray:
    """(n, 3) [m] a stroke (n, 1) along x, or the waypoints' positions as they are."""
    if positions.shape[1] == 3:
        return positions
    return np.column_stack([positions[:, 0], np.zeros((positions.shape[0], 2))])


def design(spec: MotionSpec) -> MotionLaw:
    """The motion of ``spec`` (see the module's docstring)."""
    if spec.method not in METHODS:
        raise InvalidInput(
            f"unknown method {spec.method!r}; available: {', '.join(METHODS)}", field="method"
        )
    mode = modes(spec.container, 1)[0]
    if not mode.zeta < 1.0:
        raise InvalidInput(
            f"the container's first mode is overdamped (zeta {mode.zeta:.2f} with kinematic "
            f"viscosity {spec.container.kinematic_viscosity:g} m^2/s, radius "
            f"{spec.container.radius:g} m): the liquid does not slosh, and the model is outside "
            "its range",
            field="container.kinematic_viscosity",
        )
    omega = mode.omega if spec.omega is None else spec.omega
    zeta = mode.zeta if spec.zeta is None else spec.zeta
    period = shaping.damped_period(omega, zeta)
    filt = None
    if spec.method not in ("none", "fir"):
        filt = filters.design(spec.method, omega, zeta, spec.tau)
    legs = _legs(spec)
    if spec.duration is not None and spec.duration < 2.0 * spec.dt:
        raise InvalidInput(
            f"duration {spec.duration:.3g} s is shorter than two sample periods "
            f"({2.0 * spec.dt:.3g} s): no motion fits in it",
            field="duration",
        )
    if spec.duration is not None and len(legs) > 1:
        raise InvalidInput(
            f"a prescribed duration is for one leg; these waypoints make {len(legs)} legs "
            "(at their stops)",
            field="duration",
        )
    positions, reports = None, []
    for points, dwell in legs:
        if spec.duration is None:
            x, base = _filtered_leg(points, spec, filt, (omega, zeta, period), None)
        else:
            x, base = _leg_to_duration(points, spec, filt, (omega, zeta, period))
        start = 0 if positions is None else positions.shape[0] - 1  # x[0] is the last sample
        laws.budget(
            (start + x.shape[0]) * spec.dt + dwell + spec.residual_window,
            spec.dt,
            "stroke" if points.shape[1] == 1 else "waypoints",
            "with its stops and residual_window; shorten them, or raise the limits or the "
            "sample_period",
        )
        positions = x if positions is None else np.vstack([positions[:-1], x])
        reports.append(LegReport(start, base, _end(x, spec, filt)))
        positions = np.vstack([positions, np.repeat(x[-1:], int(round(dwell / spec.dt)), axis=0)])
    if positions.shape[0] < 3:  # at rest on a sample or two: the differences need three
        positions = np.vstack([positions, np.repeat(positions[-1:], 3, axis=0)])
    times = spec.dt * np.arange(positions.shape[0])
    v = np.gradient(positions, spec.dt, axis=0)
    a = np.gradient(v, spec.dt, axis=0)
    j = np.gradient(a, spec.dt, axis=0)
    pos3 = _spatial(positions)
    pend = Pendulum.from_mode(mode, spec.container.gravity)
    axes = tilt.compensation_axes(times, pos3, pend) if spec.tilt else None
    _verify(positions, spec, j, legs, reports)
    prediction = predict(times, pos3, axes, spec.container, pend, reports, spec)
    rim = spill.check(prediction.wave, spec.container, spec.spill_margin)
    if not (rim.ok or spec.allow_spill):
        raise WouldSpill(
            rim.message() + ": lengthen the motion, choose another method, or send "
            "allow_spill to get the prediction anyway",
            field="container.height",
        )
    last = reports[-1]
    return MotionLaw(
        times=times,
        positions=positions,
        velocities=v,
        accelerations=a,
        jerks=j,
        axes=axes,
        duration=last.start * spec.dt + last.duration,
        legs=tuple(reports),
        mode=mode,
        omega=omega,
        zeta=zeta,
        tau=getattr(filt, "tau", None),
        prediction=prediction,
        spill=rim,
    )
