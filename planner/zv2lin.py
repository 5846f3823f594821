"""ZV2lin: a three-impulse shaper for a pendulum carried round a vertical axis (seed 000 sec. 2.2).

When the container hangs at radius r from a vertical axis and the motion is a yaw command, the
support's acceleration has a centripetal part quadratic in the angular velocity Omega and the
sway frequency splits as Omega grows, so a linear shaper no longer cancels the sway exactly
(Lawrence and Singhose 2010). The design here is numerical, on the nonlinear spherical pendulum:
the yaw rate is a rectangular command of magnitude Omega convolved with three impulses
(A_1..A_3 >= 0, sum 1, t_1 = 0 <= t_2 <= t_3 <= one damped period). The amplitudes and times
minimise the sway left after the whole shaped command (start, slewing, stop) for the given yaw
travel, plus a small weight on t_3 so the shaper is as short as the residual allows (Nelder-Mead
from the ZVD and ZV shapers). A single shaper cannot cancel the start and the stop separately:
the centripetal terms make the stop the time reverse of the start, so the design is for the
complete move. As Omega -> 0 the problem is linear and the optimum cancels the mode at omega
exactly, like ZV.
"""

from __future__ import annotations

import math
import time

import casadi as ca
import numpy as np
from scipy.optimize import minimize

from planner import cache, defaults
from planner.errors import InvalidInput
from planner.shaping import Shaper, damped_period, k_factor

DURATION_WEIGHT = 1e-6  # price of one more period of shaper, in units of the unshaped residual^2


@cache.memo(1)
def _integrator() -> ca.Function:
    """CVODES over one piece of constant yaw rate, time scaled to [0, 1]:
    x = [n, n'], p = [duration, rate, gamma0, radius, length, 2 zeta omega0, g]."""
    x = ca.SX.sym("x", 6)
    p = ca.SX.sym("p", 7)
    dur, rate, gam0, radius, length, c, g = (p[i] for i in range(7))
    tau = ca.SX.sym("tau")
    n = x[:3] / ca.norm_2(x[:3])
    nd = x[3:]
    gam = gam0 + rate * dur * tau
    acc = -radius * rate**2 * ca.vertcat(ca.cos(gam), ca.sin(gam), 0)
    force = (ca.vertcat(0, 0, -g) - acc) / length
    ndd = force - ca.dot(n, force) * n - ca.dot(nd, nd) * n - c * (nd - ca.dot(n, nd) * n)
    dae = {"x": x, "p": p, "t": tau, "ode": dur * ca.vertcat(nd, ndd)}
    opts = {"abstol": 1e-11, "reltol": 1e-9, "max_num_steps": 1_000_000}
    return ca.integrator("yaw_piece", "cvodes", dae, 0.0, 1.0, opts)


def _steps(y, gamma, delta_rate, radius, length):
    """Velocity step of the pivot: the bob's inertial velocity is continuous, so n' jumps."""
    n = y[:3] / np.linalg.norm(y[:3])
    dv = radius * delta_rate * np.array([-math.sin(gamma), math.cos(gamma), 0.0])
    nd = y[3:] - dv / length
    y = y.copy()
    y[3:] = nd - (n @ nd) * n
    return y


def _run(y, gamma, rate, segments, length, zeta, omega0, radius, g):
    """Apply rate steps at the given times; segments: [(time of the step, rate after it), ...]."""
    t = 0.0
    c = 2.0 * zeta * omega0
    integ = _integrator()
    for t_next, new_rate in segments:
        if t_next > t:
            par = [t_next - t, rate, gamma, radius, length, c, g]
            y = np.asarray(integ(x0=y, p=par)["xf"]).ravel()
            gamma += rate * (t_next - t)
            t = t_next
        y = _steps(y, gamma, new_rate - rate, radius, length)
        rate = new_rate
    return y, gamma, rate, t


def command_residual(
    amps,
    times,
    omega0: float,
    zeta: float,
    rate: float,
    radius: float,
    travel: float,
    g: float = defaults.GRAVITY,
) -> float:
    """Sway amplitude [rad] left once the arm stops, for a yaw of ``travel`` [rad] commanded as
    a rectangular rate ``rate`` [rad/s] convolved with the impulses (amps, times [s]). The
    pivot circles the axis at ``radius``; the amplitude comes from the energy left at rest."""
    length = g / omega0**2
    duration = travel / rate
    events = sorted(
        [(t, a * rate) for t, a in zip(times, amps, strict=True)]
        + [(t + duration, -a * rate) for t, a in zip(times, amps, strict=True)]
    )
    rates = np.cumsum([d for _, d in events])
    rest = np.array([0.0, 0.0, -1.0, 0.0, 0.0, 0.0])
    segments = [(t, r) for (t, _), r in zip(events, rates, strict=True)]
    y, *_ = _run(rest, 0.0, 0.0, segments, length, zeta, omega0, radius, g)
    nd = y[3:]
    energy = 0.5 * length**2 * (nd @ nd) + g * length * (y[2] / np.linalg.norm(y[:3]) + 1.0)
    return math.acos(max(-1.0, 1.0 - energy / (g * length)))


_DESIGNS: cache.BuildCache = cache.BuildCache("zv2lin", 256)  # by the rounded inputs


def _design(omega0: float, zeta: float, rate: float, radius: float, travel: float):
    period = damped_period(omega0, zeta)

    def unpack(x):
        a1, a2, t2, t3 = x
        return np.array([a1, a2, 1.0 - a1 - a2]), np.array([0.0, t2 * period, t3 * period])

    unshaped = command_residual([1.0], [0.0], omega0, zeta, rate, radius, travel) ** 2

    def cost(x):
        amps, times = unpack(x)
        if amps.min() < 0.0 or not 0.0 <= x[2] <= x[3] <= 1.0:
            return 1.0 + float(np.sum(np.minimum(amps, 0.0) ** 2))  # outside: worse than unshaped
        r = command_residual(amps, times, omega0, zeta, rate, radius, travel)
        return r**2 / unshaped + DURATION_WEIGHT * x[3]

    k = k_factor(zeta)
    starts = [
        np.array([1.0, 2 * k, k * k]) / (1 + k) ** 2,  # ZVD
        np.array([1.0, k * (1 - 1e-3), k * 1e-3]) / (1 + k),  # ZV (a vanishing third impulse)
    ]
    starts = [
        np.array([a[0], a[1], 0.5, 1.0 if i == 0 else 0.5 + 1e-3]) for i, a in enumerate(starts)
    ]
    best = None
    for x0 in starts:
        res = minimize(
            cost, x0, method="Nelder-Mead", options={"xatol": 1e-6, "fatol": 1e-10, "maxiter": 400}
        )
        if best is None or res.fun < best.fun:
            best = res
    amps, times = unpack(best.x)
    return tuple(amps / amps.sum()), tuple(times)


def zv2lin(
    omega: float,
    zeta: float = 0.0,
    angular_velocity: float = 0.5,
    radius: float = 0.2,
    travel: float = math.pi / 2,
) -> Shaper:
    """ZV2lin for the pendulum (omega [rad/s], zeta) at ``radius`` [m] from the yaw axis, for a
    yaw of ``travel`` [rad] at ``angular_velocity`` [rad/s]. Designs are cached by the rounded
    parameters; ``params["design_time_s"]`` is the time this call spent designing (0: cached)."""
    for name, v, lo, unit in (
        ("omega", omega, defaults.MIN_OMEGA, "rad/s"),
        ("angular_velocity", abs(angular_velocity), defaults.MIN_ANGULAR_VELOCITY, "rad/s"),
        ("radius", radius, defaults.MIN_LENGTH, "m"),
    ):
        if not (math.isfinite(v) and v >= lo):
            raise InvalidInput(
                f"{name} must be a finite number >= {lo} {unit}, got {v!r} {unit}", field=name
            )
    if not (math.isfinite(zeta) and 0.0 <= zeta < 1.0):
        raise InvalidInput(f"zeta must be in [0, 1), got {zeta!r}", field="zeta")
    if not (math.isfinite(travel) and abs(travel) > 0.0):
        raise InvalidInput(f"travel must be a nonzero finite angle, got {travel!r}", field="travel")
    periods = omega * abs(travel / angular_velocity) / (2.0 * math.pi)
    if periods > defaults.ZV2LIN_MAX_PERIODS:
        raise InvalidInput(
            f"zv2lin is designed by simulating the pendulum over the yaw: {periods:.0f} periods "
            f"(omega {omega:g} rad/s over {abs(travel / angular_velocity):.2f} s of yaw) is more "
            f"than {defaults.ZV2LIN_MAX_PERIODS}; a ZV or ZVD shaper does as well for so slow a "
            "yaw",
            field="omega",
        )
    key = (
        round(omega, 4),
        round(zeta, 5),
        round(abs(angular_velocity), 4),
        round(radius, 4),
        round(abs(travel), 4),
    )
    t0 = time.perf_counter()
    try:
        (amps, times), cached = _DESIGNS.get(key, lambda: _design(*key))
    except RuntimeError as e:  # CVODES gave up on the pendulum over the yaw
        raise InvalidInput(
            f"zv2lin: the pendulum over the yaw could not be simulated for omega {omega:g} "
            f"rad/s, {angular_velocity:g} rad/s, radius {radius:g} m ({str(e)[-80:]})",
            field="omega",
        ) from None
    took = time.perf_counter() - t0
    return Shaper(
        "zv2lin",
        np.array(amps),
        np.array(times),
        {
            "omega": omega,
            "zeta": zeta,
            "angular_velocity": angular_velocity,
            "radius": radius,
            "travel": travel,
            "design_time_s": 0.0 if cached else took,
        },
    )


def rotation_path(
    travel: float,
    rate: float,
    radius: float,
    shaper: Shaper | None,
    dt: float = 1e-3,
    start_yaw: float = 0.0,
) -> tuple[np.ndarray, np.ndarray]:
    """Pivot path of a hand rotation about a fixed wrist at the origin: the yaw follows a
    rectangular rate ``rate`` for ``travel`` / ``rate`` seconds (seed 000 eq. 21), shaped by
    ``shaper`` (None: unshaped). Returns times (m,) [s] and positions (m, 3) [m] on a grid dt;
    shaping the piecewise-linear yaw is exact on the grid (planner.shaping.shape)."""
    from planner.shaping import shape

    duration = abs(travel) / rate
    n = int(math.ceil(duration / dt))
    t = dt * np.arange(n + 1)
    yaw = start_yaw + math.copysign(1.0, travel) * np.minimum(rate * t, abs(travel))
    if shaper is not None:
        yaw = shape(yaw, dt, shaper)
    times = dt * np.arange(yaw.size)
    pos = radius * np.stack([np.cos(yaw), np.sin(yaw), np.zeros_like(yaw)], axis=1)
    return times, pos
