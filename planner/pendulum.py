"""Spherical pendulum on a moving support: the equivalent model of the first sloshing mode.

The bob hangs at ``L n`` from the pivot, ``n`` a unit vector (down at rest: n = (0, 0, -1)).
With the support acceleration ``a`` (3-D, vertical included) and gravity ``g_vec = (0, 0, -g)``,

    n'' = P(n) (g_vec - a) / L - |n'|^2 n - 2 zeta omega_0 n',   P(n) = I - n n^T,

which is seed 000 eq. 4 / seed 001 eqs. 3-5 / seed 002 eqs. 1-2 written without Euler angles, so
the simulator has no singularity. The CasADi forms (for the NLP) use the angles
n = (sin th cos ph, sin ph, -cos th cos ph): th sways in the x-z plane, ph out of it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca
import numpy as np
from scipy.integrate import solve_ivp
from scipy.interpolate import CubicSpline

from planner import cache, defaults
from planner.errors import InvalidInput
from planner.slosh import SloshMode


@dataclass(frozen=True)
class Pendulum:
    """length: L [m]; damping_ratio: zeta [-]; gravity: g [m/s^2]."""

    length: float
    damping_ratio: float = 0.0
    gravity: float = defaults.GRAVITY

    def __post_init__(self) -> None:
        if not (math.isfinite(self.length) and self.length > 0.0):
            raise InvalidInput(
                f"pendulum length must be positive, got {self.length!r} m", field="length"
            )
        if not (math.isfinite(self.damping_ratio) and 0.0 <= self.damping_ratio < 1.0):
            raise InvalidInput(
                f"damping_ratio must be in [0, 1), got {self.damping_ratio!r}",
                field="damping_ratio",
            )

    @classmethod
    def from_mode(cls, mode: SloshMode, gravity: float = defaults.GRAVITY) -> Pendulum:
        return cls(length=mode.pendulum_length, damping_ratio=mode.zeta, gravity=gravity)

    @property
    def omega(self) -> float:
        """Undamped natural frequency sqrt(g / L) [rad/s] (seed 000 eq. 5)."""
        return math.sqrt(self.gravity / self.length)

    @property
    def damped_omega(self) -> float:
        return self.omega * math.sqrt(1.0 - self.damping_ratio**2)

    @property
    def period(self) -> float:
        """Damped period [s]."""
        return 2.0 * math.pi / self.damped_omega


@dataclass(frozen=True)
class SwayHistory:
    """Simulated sway of the pendulum.

    times: (n,) [s], motion then a rest window; angles: (n,) sway from the vertical [rad];
    directions: (n, 3) unit bob direction n; motion_end [s];
    peak: largest angle while the support moves [rad];
    residual: largest angle in the window after the motion ends [rad].
    """

    times: np.ndarray
    angles: np.ndarray
    directions: np.ndarray
    motion_end: float
    peak: float
    residual: float

    @property
    def peak_deg(self) -> float:
        return math.degrees(self.peak)

    @property
    def residual_deg(self) -> float:
        return math.degrees(self.residual)


def _rhs(pendulum: Pendulum, acc):
    g_vec = np.array([0.0, 0.0, -pendulum.gravity])
    inv_l = 1.0 / pendulum.length
    c = 2.0 * pendulum.damping_ratio * pendulum.omega

    def f(t, y):
        n, nd = y[:3], y[3:]
        n = n / np.linalg.norm(n)
        force = (g_vec - acc(t)) * inv_l
        ndd = force - (n @ force) * n - (nd @ nd) * n
        if c:
            ndd -= c * (nd - (n @ nd) * n)
        return np.concatenate([nd, ndd])

    return f


def sway_angle(directions: np.ndarray) -> np.ndarray:
    """Angle between the bob direction and straight down [rad], accurate at small angles."""
    d = np.asarray(directions)
    return np.arctan2(np.hypot(d[..., 0], d[..., 1]), -d[..., 2])


def energy(directions: np.ndarray, rates: np.ndarray, pendulum: Pendulum) -> np.ndarray:
    """Energy per unit mass of the bob on a fixed support: L^2 |n'|^2 / 2 + g L n_z [J/kg]."""
    length = pendulum.length
    return (
        0.5 * length**2 * np.sum(rates**2, axis=-1) + pendulum.gravity * length * directions[..., 2]
    )


def integrate(
    times: np.ndarray,
    acceleration,
    pendulum: Pendulum,
    y0: np.ndarray | None = None,
    max_step: float = np.inf,
) -> np.ndarray:
    """Integrate the direction-vector model (DOP853); returns the states (len(times), 6).

    acceleration: callable t -> (3,) support acceleration [m/s^2]; y0: [n, n'], default at rest.
    """
    y0 = np.array([0.0, 0.0, -1.0, 0.0, 0.0, 0.0]) if y0 is None else np.asarray(y0, dtype=float)
    sol = solve_ivp(
        _rhs(pendulum, acceleration),
        (float(times[0]), float(times[-1])),
        y0,
        method="DOP853",
        t_eval=times,
        rtol=defaults.SIM_RTOL,
        atol=defaults.SIM_ATOL,
        max_step=max_step,
    )
    if not sol.success:
        raise RuntimeError(f"pendulum integration failed: {sol.message}")
    return sol.y.T


@cache.memo(8)
def _chunk(substeps: int, n: int) -> ca.Function:
    """(y0 (6,), a (3, n + 1), [1/L, 2 zeta omega, g, h]) -> states (6, n) after each of n
    intervals of length h: ``substeps`` classic RK4 steps an interval, the support acceleration
    linear within it (exact for the clamped cubic spline of the pivot path, whose second
    derivative is piecewise linear). Compiled once; a loop in CasADi's virtual machine."""
    y = ca.SX.sym("y", 6)
    a0, a1 = ca.SX.sym("a0", 3), ca.SX.sym("a1", 3)
    par = ca.SX.sym("par", 4)
    inv_l, c, g, h = par[0], par[1], par[2], par[3]

    def rhs(yy, acc):
        n = yy[:3] / ca.norm_2(yy[:3])
        nd = yy[3:]
        force = (ca.vertcat(0, 0, -g) - acc) * inv_l
        ndd = force - ca.dot(n, force) * n - ca.dot(nd, nd) * n - c * (nd - ca.dot(n, nd) * n)
        return ca.vertcat(nd, ndd)

    step = h / substeps
    state = y
    for k in range(substeps):
        s0, s1 = k / substeps, (k + 1) / substeps
        acc0, acc1 = a0 + s0 * (a1 - a0), a0 + s1 * (a1 - a0)
        mid = 0.5 * (acc0 + acc1)
        k1 = rhs(state, acc0)
        k2 = rhs(state + 0.5 * step * k1, mid)
        k3 = rhs(state + 0.5 * step * k2, mid)
        k4 = rhs(state + step * k3, acc1)
        state = state + step / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    interval = ca.Function("pendulum_interval", [y, a0, a1, par], [state])
    return interval.mapaccum("pendulum_chunk", n, [0], [0])


def integrate_sampled(
    acc: np.ndarray, dt: float, pendulum: Pendulum, y0: np.ndarray | None = None
) -> np.ndarray:
    """States (m, 6) [n, n'] at m uniform samples of period dt [s] from ``y0`` (default at rest):
    the direction-vector model driven by the support acceleration ``acc`` (m, 3) [m/s^2], linear
    between samples, by fixed-step RK4 (SIM_SUBSTEPS per sample). Agrees with :func:`integrate`
    (DOP853, rtol 1e-9) to 1e-6 deg on the reference plans (tests/planner/test_pendulum.py)
    at a small fraction of its time (bench/latency.py)."""
    a = np.asarray(acc, dtype=float)
    m = a.shape[0]
    y = np.array([0.0, 0.0, -1.0, 0.0, 0.0, 0.0]) if y0 is None else np.asarray(y0, dtype=float)
    par = [
        1.0 / pendulum.length,
        2.0 * pendulum.damping_ratio * pendulum.omega,
        pendulum.gravity,
        dt,
    ]
    chunk = defaults.SIM_CHUNK
    fn = _chunk(defaults.SIM_SUBSTEPS, chunk)
    out = [y[None]]
    for start in range(0, m - 1, chunk):
        seg = a[start : start + chunk + 1]
        if seg.shape[0] < chunk + 1:  # pad the last chunk; its extra states are dropped
            seg = np.vstack([seg, np.repeat(seg[-1:], chunk + 1 - seg.shape[0], axis=0)])
        states = np.asarray(fn(y, seg[:-1].T, seg[1:].T, par)).T
        take = min(chunk, m - 1 - start)
        out.append(states[:take])
        y = states[take - 1]
    return np.vstack(out)


def simulate(
    times: np.ndarray,
    pivot_positions: np.ndarray,
    pendulum: Pendulum,
    residual_window: float = defaults.RESIDUAL_WINDOW,
) -> SwayHistory:
    """Sway of the pendulum whose pivot follows a uniformly sampled path, then rests at its end.

    times: (n,) uniform [s]; pivot_positions: (n, 3) [m]. The path is interpolated by a cubic
    spline with zero end velocities (its acceleration is continuous, piecewise linear); after
    ``times[-1]`` the pivot rests for ``residual_window`` seconds.
    """
    t = np.asarray(times, dtype=float)
    p = np.asarray(pivot_positions, dtype=float)
    if t.ndim != 1 or p.shape != (t.size, 3) or t.size < 2:
        raise InvalidInput(f"need times (n,) and positions (n, 3), got {t.shape} and {p.shape}")
    dt = float(t[1] - t[0])
    moving = integrate_sampled(CubicSpline(t, p, bc_type="clamped")(t, 2), dt, pendulum)
    n_rest = max(int(round(residual_window / dt)), 1)
    resting = integrate_sampled(np.zeros((n_rest + 1, 3)), dt, pendulum, y0=moving[-1])
    states = np.vstack([moving, resting[1:]])
    all_t = np.concatenate([t, t[-1] + dt * np.arange(1, n_rest + 1)])
    angles = sway_angle(states[:, :3])
    return SwayHistory(
        times=all_t,
        angles=angles,
        directions=states[:, :3],
        motion_end=float(t[-1]),
        peak=float(np.max(angles[: t.size])),
        residual=float(np.max(angles[t.size - 1 :])),
    )


def _angle_direction(th, ph):
    return ca.vertcat(ca.sin(th) * ca.cos(ph), ca.sin(ph), -ca.cos(th) * ca.cos(ph))


def nonlinear_rhs(x, a, length, damping, gravity):
    """xdot of the nonlinear spherical pendulum in angles (CasADi expressions).

    x = [th, th', ph, ph'] [rad, rad/s]; a: (3,) support acceleration [m/s^2]; damping is
    2 zeta omega_0 [1/s]. Derived from the direction-vector model by projecting n'' onto the
    tangent basis dn/d(th, ph) (exact; singular only at ph = +-pi/2).
    """
    th, thd, ph, phd = x[0], x[1], x[2], x[3]
    q = ca.vertcat(th, ph)
    qd = ca.vertcat(thd, phd)
    n = _angle_direction(th, ph)
    jac = ca.jacobian(n, q)
    nd = jac @ qd
    jdot_qd = ca.jacobian(nd, q) @ qd
    rhs = (ca.vertcat(0, 0, -gravity) - a) / length - damping * nd - jdot_qd
    qdd = ca.solve(jac.T @ jac, jac.T @ rhs)
    return ca.vertcat(thd, qdd[0], phd, qdd[1])


def casadi_nonlinear(pendulum: Pendulum) -> ca.Function:
    """Nonlinear spherical pendulum in angles: xdot = f(x, a), see :func:`nonlinear_rhs`."""
    x = ca.SX.sym("x", 4)
    a = ca.SX.sym("a", 3)
    c = 2.0 * pendulum.damping_ratio * pendulum.omega
    xdot = nonlinear_rhs(x, a, pendulum.length, c, pendulum.gravity)
    return ca.Function("pendulum_nonlinear", [x, a], [ca.simplify(xdot)], ["x", "a"], ["xdot"])


def casadi_linear(pendulum: Pendulum) -> ca.Function:
    """Linearised form: two planar pendulums (seed 001 eq. 6) with the effective gravity g + a_z.

    th'' + 2 zeta omega_0 th' + (g + a_z) / L th = -a_x / L (likewise ph with a_y).
    """
    x = ca.SX.sym("x", 4)
    a = ca.SX.sym("a", 3)
    length = pendulum.length
    c = 2.0 * pendulum.damping_ratio * pendulum.omega
    k = (pendulum.gravity + a[2]) / length
    xdot = ca.vertcat(
        x[1], -c * x[1] - k * x[0] - a[0] / length, x[3], -c * x[3] - k * x[2] - a[1] / length
    )
    return ca.Function("pendulum_linear", [x, a], [xdot], ["x", "a"], ["xdot"])


def angles_to_sway(x: np.ndarray) -> np.ndarray:
    """Sway angle [rad] of angle states (..., 4) [th, th', ph, ph']: cos(sway) = cos th cos ph."""
    x = np.asarray(x)
    return sway_angle(
        np.stack(
            [
                np.sin(x[..., 0]) * np.cos(x[..., 2]),
                np.sin(x[..., 2]),
                -np.cos(x[..., 0]) * np.cos(x[..., 2]),
            ],
            axis=-1,
        )
    )
