"""Rest-to-rest base motion laws, sampled on a drive's grid.

Every law has one signature, ``law(points, limits, duration, dt) -> Leg``: ``points`` (m, d) [m]
are the leg's start, via points and end; ``limits`` bound the path's speed, acceleration and
jerk (the norms over the axes) when ``duration`` [s] is None; a prescribed ``duration`` sets the
law's length instead (the limits then only shape a double-S or a B-spline). The straight-line
laws (poly5, modified trapezoid, double-S) move along the segment between two points; the
uniform cubic B-spline passes through any number of via points (seed 001 sec. 4.4).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy.interpolate import BSpline
from scipy.linalg import solve_banded

from planner import defaults
from planner.errors import InvalidInput


@dataclass(frozen=True)
class Limits:
    """Bounds of the container path: velocity [m/s], acceleration [m/s^2], jerk [m/s^3]."""

    velocity: float = defaults.MOTION_VELOCITY
    acceleration: float = defaults.MOTION_ACCELERATION
    jerk: float = defaults.MOTION_JERK

    def __post_init__(self) -> None:
        for name in ("velocity", "acceleration", "jerk"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise InvalidInput(
                    f"limits.{name} must be a positive finite number, got {value!r}",
                    field=f"limits.{name}",
                )


@dataclass(frozen=True)
class Leg:
    """A rest-to-rest motion on a grid of period dt.

    positions: (n, d) [m], sample k at k dt, the last one at the end point and every earlier one
    before or at ``duration``; duration: the exact time [s] the law reaches its end (at most one
    sample before (n - 1) dt)."""

    positions: np.ndarray
    duration: float


def budget(seconds: float, dt: float, field: str, hint: str) -> None:
    """Refuse a motion (or a part of one) longer than MOTION_MAX_SAMPLES samples: a bound on the
    work and the response, checked before its samples are made; ``hint`` says what to change."""
    if not (seconds / dt <= defaults.MOTION_MAX_SAMPLES):
        raise InvalidInput(
            f"{field}: the motion would take {seconds:.4g} s, more than "
            f"{defaults.MOTION_MAX_SAMPLES} samples of {dt * 1e3:g} ms: {hint}",
            field=field,
        )


def grid(duration: float, dt: float) -> np.ndarray:
    """(n,) sample times [s] k dt up to the first at or after ``duration``."""
    budget(duration, dt, "limits", "raise the limits or shorten the path")
    n = math.ceil(duration / dt - 1e-9)
    return dt * np.arange(n + 1)


def _line(points: np.ndarray, law: str) -> tuple[np.ndarray, np.ndarray, float]:
    """Start, unit direction and length of a straight leg (exactly two points)."""
    if points.shape[0] != 2:
        raise InvalidInput(
            f"law {law!r} moves in a straight line between two points, got {points.shape[0]} "
            'points in one leg: give the inner ones a stop, or use law "bspline"',
            field="law",
        )
    delta = points[1] - points[0]
    length = checked_steps(points)[0]
    return points[0], delta / length, length


def checked_steps(points) -> np.ndarray:
    """(m - 1,) [m] the distances between a leg's successive points (m, d); InvalidInput when
    one is shorter than MOTION_MIN_STEP (the points coincide, for a drive)."""
    steps = np.linalg.norm(np.diff(np.asarray(points, dtype=float), axis=0), axis=1)
    if np.any(steps < defaults.MOTION_MIN_STEP):
        raise InvalidInput(
            f"two successive waypoints of a leg lie {float(steps.min()):.3g} m apart, less than "
            f"{defaults.MOTION_MIN_STEP:g} m: merge them and give the merged one the sum of "
            "their stops",
            field="waypoints",
        )
    return steps


def _sampled(line, progress: Callable, length: float, duration: float, dt: float) -> Leg:
    """A straight leg (start, direction, length of ``_line``) whose distance along the line at
    time t is length * progress(t / T)."""
    start, direction, _ = line
    tau = np.minimum(grid(duration, dt) / duration, 1.0)
    s = length * progress(tau)
    return Leg(start + s[:, None] * direction, duration)


def _fixed_shape_duration(length: float, coeffs, limits: Limits) -> float:
    """Shortest duration of a law whose peaks are c_v L/T, c_a L/T^2, c_j L/T^3."""
    c_v, c_a, c_j = coeffs
    return max(
        c_v * length / limits.velocity,
        math.sqrt(c_a * length / limits.acceleration),
        (c_j * length / limits.jerk) ** (1.0 / 3.0),
    )


def _check_duration(duration: float, law: str) -> None:
    if not (math.isfinite(duration) and duration > 0.0):
        raise InvalidInput(
            f"law {law!r} needs a positive duration, got {duration!r} s", field="duration"
        )


# ---- poly5 ----------------------------------------------------------------------------------

POLY5_PEAKS = (15.0 / 8.0, 10.0 / math.sqrt(3.0), 60.0)  # c_v, c_a, c_j


def poly5_progress(tau: np.ndarray) -> np.ndarray:
    """10 tau^3 - 15 tau^4 + 6 tau^5: zero velocity and acceleration at both ends."""
    return tau**3 * (10.0 - 15.0 * tau + 6.0 * tau**2)


def poly5(points, limits: Limits, duration: float | None, dt: float) -> Leg:
    line = _line(points, "poly5")
    t = _fixed_shape_duration(line[2], POLY5_PEAKS, limits) if duration is None else duration
    _check_duration(t, "poly5")
    return _sampled(line, poly5_progress, line[2], t, dt)


# ---- modified trapezoid -----------------------------------------------------------------------


def _modtrap_constants() -> tuple[float, float]:
    """Peak acceleration A and half-way position of the unit modified trapezoid.

    Eight equal parts of T/8 (seed 003 sec. 3, Biagiotti and Melchiorri's modified trapezoid):
    a = A sin(4 pi t) on the first, A on the next two, A cos(4 pi (t - 3/8)) on the fourth, and
    the second half antisymmetric. Integrated in closed form with A = 1, then A is set so that
    the position at t = 1/2 is 1/2.
    """
    k = 4.0 * math.pi
    p1, v1 = (0.125 - 1.0 / k) / k, 1.0 / k
    p2, v2 = p1 + v1 * 0.25 + 0.25**2 / 2.0, v1 + 0.25
    p3 = p2 + v2 * 0.125 + 1.0 / k**2
    return 0.5 / p3, p3


_MT_A, _ = _modtrap_constants()
_MT_K = 4.0 * math.pi
MODTRAP_PEAKS = (_MT_A * (0.25 + 2.0 / _MT_K), _MT_A, _MT_A * _MT_K)  # 2.0, 4.888, 61.4


def _modtrap_first_half(tau: np.ndarray) -> np.ndarray:
    a, k = _MT_A, _MT_K
    p1, v1 = a * (0.125 - 1.0 / k) / k, a / k
    p2, v2 = p1 + v1 * 0.25 + a * 0.25**2 / 2.0, v1 + a * 0.25
    u1, u2, u3 = tau, tau - 0.125, tau - 0.375
    return np.select(
        [tau <= 0.125, tau <= 0.375],
        [a * (u1 - np.sin(k * u1) / k) / k, p1 + v1 * u2 + a * u2**2 / 2.0],
        p2 + v2 * u3 + a * (1.0 - np.cos(k * u3)) / k**2,
    )


def modtrap_progress(tau: np.ndarray) -> np.ndarray:
    """The unit modified trapezoid; the second half is s(tau) = 1 - s(1 - tau)."""
    tau = np.asarray(tau, dtype=float)
    return np.where(tau <= 0.5, _modtrap_first_half(tau), 1.0 - _modtrap_first_half(1.0 - tau))


def modified_trapezoid(points, limits: Limits, duration: float | None, dt: float) -> Leg:
    line = _line(points, "modified_trapezoid")
    t = _fixed_shape_duration(line[2], MODTRAP_PEAKS, limits) if duration is None else duration
    _check_duration(t, "modified_trapezoid")
    return _sampled(line, modtrap_progress, line[2], t, dt)


# ---- double-S -------------------------------------------------------------------------------


def double_s_times(length: float, limits: Limits) -> tuple[float, float, float]:
    """(T_j, T_a, T_v) [s] of the rest-to-rest double-S velocity law over ``length`` [m]: jerk
    phase, acceleration phase (jerk phases included) and cruise (Biagiotti and Melchiorri,
    Trajectory Planning for Automatic Machines and Robots, sec. 3.4, v0 = v1 = 0)."""
    v, a, j = limits.velocity, limits.acceleration, limits.jerk
    if v * j >= a * a:
        tj, ta = a / j, a / j + v / a
    else:
        tj = math.sqrt(v / j)
        ta = 2.0 * tj
    tv = length / v - ta
    if tv < 0.0:  # the velocity limit is not reached
        tv = 0.0
        tj = a / j
        ta = (a * a / j + math.sqrt((a * a / j) ** 2 + 4.0 * a * length)) / (2.0 * a)
        if ta < 2.0 * tj:  # nor the acceleration limit
            tj = (length / (2.0 * j)) ** (1.0 / 3.0)
            ta = 2.0 * tj
    return tj, ta, tv


def _piecewise_jerk(t: np.ndarray, knots: np.ndarray, jerks: np.ndarray) -> np.ndarray:
    """Position of a motion from rest at 0 whose jerk is jerks[i] on [knots[i], knots[i+1]]."""
    p = v = a = 0.0
    out = np.zeros_like(t)
    for i, j in enumerate(jerks):
        t0, t1 = knots[i], knots[i + 1]
        inside = (t >= t0) & (t <= t1)
        u = t[inside] - t0
        out[inside] = p + v * u + a * u**2 / 2.0 + j * u**3 / 6.0
        h = t1 - t0
        p, v, a = p + v * h + a * h**2 / 2.0 + j * h**3 / 6.0, v + a * h + j * h**2 / 2.0, a + j * h
    out[t > knots[-1]] = p
    return out


def double_s_progress(length: float, limits: Limits) -> tuple[Callable, float]:
    """The double-S as progress(tau) in [0, 1] and its duration [s]."""
    tj, ta, tv = double_s_times(length, limits)
    jerk = limits.jerk
    if ta < 2.0 * tj:
        raise AssertionError("double-S phases inconsistent")
    # seven phases: +j, 0, -j, cruise, -j, 0, +j
    spans = np.array([tj, ta - 2.0 * tj, tj, tv, tj, ta - 2.0 * tj, tj])
    knots = np.concatenate([[0.0], np.cumsum(spans)])
    jerks = jerk * np.array([1.0, 0.0, -1.0, 0.0, -1.0, 0.0, 1.0])
    total = float(knots[-1])
    end = _piecewise_jerk(np.array([total]), knots, jerks)[0]

    def progress(tau):
        return _piecewise_jerk(np.asarray(tau, dtype=float) * total, knots, jerks) / end

    return progress, total


def double_s(points, limits: Limits, duration: float | None, dt: float) -> Leg:
    """The double-S within the limits; a prescribed duration scales it in time (its peaks then
    scale by T0/T, (T0/T)^2, (T0/T)^3)."""
    line = _line(points, "double_s")
    progress, natural = double_s_progress(line[2], limits)
    t = natural if duration is None else duration
    _check_duration(t, "double_s")
    return _sampled(line, progress, line[2], t, dt)


# ---- uniform cubic B-spline through via points (seed 001 sec. 4.4) ---------------------------


def bspline_curve(points: np.ndarray) -> BSpline:
    """The uniform cubic B-spline on unit knot spacing that starts and ends at rest at the
    first and last point and passes through the inner ones.

    The end control points are tripled (zero velocity and acceleration there); inner via
    point i (1 <= i <= m - 2) is reached at knot i + 1, so the curve spans m + 1 knot
    intervals: two points give three intervals, the step through a chain of three moving
    averages that seed 001 generates its B-splines with. The inner control points solve the
    tridiagonal system (c_{i+1} + 4 c_{i+2} + c_{i+3}) / 6 = p_i.
    """
    p = np.asarray(points, dtype=float)
    m, d = p.shape
    ctrl = np.empty((m + 4, d))
    ctrl[:3] = p[0]
    ctrl[-3:] = p[-1]
    inner = m - 2
    if inner > 0:
        rhs = 6.0 * p[1:-1].copy()
        rhs[0] -= p[0]
        rhs[-1] -= p[-1]
        bands = np.zeros((3, inner))
        bands[0, 1:] = 1.0
        bands[1, :] = 4.0
        bands[2, :-1] = 1.0
        ctrl[3:-3] = solve_banded((1, 1), bands, rhs)
    knots = np.arange(ctrl.shape[0] + 4, dtype=float) - 3.0
    return BSpline(knots, ctrl, 3, extrapolate=False)


def bspline_peaks(curve: BSpline) -> tuple[float, float, float]:
    """Largest speed, acceleration and jerk norms of the unit-spaced curve (the acceleration is
    piecewise linear and the jerk piecewise constant, so knots and midpoints hold their peaks;
    the speed is sampled 64 times per interval)."""
    span = curve.t[-4]
    u = np.linspace(0.0, span, int(64 * span) + 1)
    mids = np.arange(span) + 0.5
    speed = np.linalg.norm(curve(u, 1), axis=1).max()
    acc = np.linalg.norm(curve(np.arange(span + 1.0), 2), axis=1).max()
    jerk = np.linalg.norm(curve(mids, 3), axis=1).max()
    return float(speed), float(acc), float(jerk)


def bspline(points, limits: Limits, duration: float | None, dt: float) -> Leg:
    """Seed 001 sec. 4.4: the uniform B-spline through the leg's points, its knot spacing the
    shortest within the limits, or ``duration`` / (m + 1)."""
    p = np.asarray(points, dtype=float)
    checked_steps(p)
    curve = bspline_curve(p)
    span = float(curve.t[-4])
    if duration is None:
        v1, a1, j1 = bspline_peaks(curve)
        spacing = max(
            v1 / limits.velocity,
            math.sqrt(a1 / limits.acceleration),
            (j1 / limits.jerk) ** (1.0 / 3.0),
        )
        duration = spacing * span
    _check_duration(duration, "bspline")
    u = np.minimum(grid(duration, dt) / duration, 1.0) * span
    return Leg(curve(u), duration)


LAWS: dict[str, Callable[..., Leg]] = {
    "poly5": poly5,
    "modified_trapezoid": modified_trapezoid,
    "double_s": double_s,
    "bspline": bspline,
}


def leg(law: str, points, limits: Limits, duration: float | None, dt: float) -> Leg:
    """The base law ``law`` over one leg (see the module's docstring)."""
    try:
        make = LAWS[law]
    except KeyError:
        raise InvalidInput(
            f"unknown law {law!r}; available: {', '.join(LAWS)}", field="law"
        ) from None
    return make(np.atleast_2d(np.asarray(points, dtype=float)), limits, duration, dt)
