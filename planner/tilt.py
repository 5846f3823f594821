"""Tilting compensation (seed 001 sec. 3.2): the container's axis follows its liquid.

Seed 001 aligns the vessel with the virtual pendulum of the first sloshing mode, whose angles it
estimates from the quasi-static balance of eqs. 11-14 (the axis along the apparent gravity
(x'', y'', g + z''), eq. 13), and turns the vessel by eq. 15. Measured on the reference case
(bench/tilt.py), that quasi-static axis leaves 3.0 deg of the 15.5 deg sway relative to the
container in transit (81 % less): the shaped motion makes the pendulum swing about the apparent
gravity, not sit on it. Here the axis follows the pendulum itself, as the linear model (seed 003
eq. 3 for the first mode, the bob's offset x, L sin(theta) = x) gives it from the pivot's
acceleration; the nonlinear pendulum simulated in verification then sways 1.1 deg relative to the
container (93 % less). The linear pendulum is a second-order low pass of the acceleration, so
the axis is smooth where the path is (its third derivative is bounded by the path's jerk), which
is what jerk-limited joints need (seed 001 notes that eq. 13 on an unfiltered path is not).

That tilt turns with about the pivot's jerk over the pendulum length, many times what a
wrist has to spare on a time-optimal path (bench/tilt_jerk.py). bounded_offsets plans instead
the tilt that keeps the liquid closest to the axis while the joints stay within their limits:
a linear program over a B-spline tilt, the joints moved by the tilt's first-order map.

At the end of the motion the container must be upright and still: the pendulum's state there
(zero after a shaper tuned to it, small otherwise) is removed over the last pendulum period by
a C2 blend, so axis, rate and angular acceleration are zero at the end.
"""

from __future__ import annotations

import numpy as np
from scipy import optimize, signal, sparse
from scipy.interpolate import BSpline, CubicSpline

from planner import defaults
from planner.pendulum import Pendulum


def _smoothstep(s: np.ndarray) -> np.ndarray:
    """C2 ramp 0 -> 1 on [0, 1] (zero first and second derivatives at both ends)."""
    s = np.clip(s, 0.0, 1.0)
    return s**3 * (10.0 - 15.0 * s + 6.0 * s**2)


def pendulum_offsets(times: np.ndarray, acc_xy: np.ndarray, pend: Pendulum) -> np.ndarray:
    """(3, m, 2) the linear pendulum's bob offset x / L (the sin(theta) components) and its
    first two time derivatives [1/s, 1/s^2], from rest: x'' + 2 zeta omega x' + omega^2 x = -a
    (seed 003 eq. 3 for the first mode; acceleration piecewise linear between samples,
    discretised exactly by scipy's lsim; x'' from the equation itself).

    times: (m,) uniform [s]; acc_xy: (m, 2) [m/s^2] horizontal pivot acceleration."""
    w, z = pend.omega, pend.damping_ratio
    block = [[0.0, 1.0], [-(w**2), -2.0 * z * w]]
    a_mat = np.block([[np.array(block), np.zeros((2, 2))], [np.zeros((2, 2)), np.array(block)]])
    b_mat = np.array([[0.0, 0.0], [-1.0, 0.0], [0.0, 0.0], [0.0, -1.0]])
    sys = signal.StateSpace(a_mat, b_mat, np.eye(4), np.zeros((4, 2)))
    _, _, states = signal.lsim(sys, acc_xy, times, interp=True)
    x, xd = states[:, [0, 2]], states[:, [1, 3]]
    xdd = -acc_xy - 2.0 * z * w * xd - w**2 * x
    return np.stack([x, xd, xdd]) / pend.length


def _blend_out(times: np.ndarray, offsets: np.ndarray, span: float) -> np.ndarray:
    """The offsets x (m, 2) less a C2 blend of their end state's Taylor polynomial over the last
    ``span`` seconds: the result and its first two derivatives are zero at times[-1].
    offsets: (3, m, 2), x and its two derivatives (pendulum_offsets)."""
    x, xd, xdd = offsets
    t = (times - times[-1])[:, None]
    taylor = x[-1] + xd[-1] * t + 0.5 * xdd[-1] * t**2
    return x - _smoothstep(1.0 + t / span) * taylor


def compensation_axes(times: np.ndarray, positions: np.ndarray, pend: Pendulum) -> np.ndarray:
    """(m, 3) unit container axes that follow the linear pendulum of the first mode along a
    container path (the pivot at the container frame origin), upright at both ends.

    times: (m,) uniform [s]; positions: (m, 3) [m], at rest at both ends. The acceleration is
    that of the same clamped cubic spline that the pendulum simulation follows."""
    t = np.asarray(times, dtype=float)
    acc = CubicSpline(t, np.asarray(positions, dtype=float)[:, :2], bc_type="clamped")(t, 2)
    off = _blend_out(t, pendulum_offsets(t, acc, pend), min(pend.period, 0.5 * float(t[-1])))
    s = np.linalg.norm(off, axis=1)
    limit = np.sin(np.radians(defaults.TILT_COMPENSATION_MAX_DEG))  # a smooth saturation
    off = off * (limit * np.tanh(s / limit) / np.maximum(s, 1e-300))[:, None]
    # the bob hangs at -off horizontally from below the pivot: the axis leans the other way
    axes = np.column_stack([-off, np.sqrt(1.0 - np.sum(off**2, axis=1))])
    return axes


def relative_angles(directions: np.ndarray, axes: np.ndarray) -> np.ndarray:
    """(m,) angle [rad] between the pendulum and the container axis: between the bob direction
    n (m, 3) and -axis (m, 3); equal to planner.pendulum.sway_angle for an upright container."""
    d = np.asarray(directions, dtype=float)
    a = np.asarray(axes, dtype=float)
    cross = np.linalg.norm(np.cross(d, -a), axis=-1)
    return np.arctan2(cross, np.sum(d * -a, axis=-1))


def relative_in_transit(sway, times: np.ndarray, axes: np.ndarray) -> np.ndarray:
    """(m,) angle [rad] between a simulated pendulum (planner.pendulum.SwayHistory) and the
    container axis at its samples up to the end of the motion; axes (n, 3) at ``times`` (n,)."""
    moving = sway.times <= sway.motion_end + 1e-12
    at = np.column_stack([np.interp(sway.times[moving], times, a) for a in axes.T])
    return relative_angles(sway.directions[moving], at)


def bounded_offsets(
    h: float,
    target: np.ndarray,
    q: np.ndarray,
    maps: np.ndarray,
    envelopes: tuple[np.ndarray, ...],
    caps: tuple[np.ndarray, ...],
    limit: float,
) -> tuple[BSpline, float, float]:
    """The container tilt that keeps the liquid closest to the container axis within the
    joints' limits: a linear program (scipy's HiGHS) on a uniform grid of k points, step h.

    The tilt is given by offsets c(t) (the axis is (-c, sqrt(1 - |c|^2)), as in
    compensation_axes), a uniform cubic B-spline of t whose control points (one a grid point)
    are the variables: its velocity and acceleration at a grid point are the central first and
    second differences of the control points, and its jerk on an interval is their third
    difference over h^3, exactly. The joints move by q + maps c to first order in c, and their
    tilt part is taken as the B-spline with control points maps c, so its derivatives are
    those differences too. The program minimises the largest relative offset |target - c| at
    the grid points (an octagon round it, within 8 % of the circle) with every joint's
    position within its range and its velocity, acceleration (at the grid points) and jerk (on
    the intervals) within the caps, each added to the envelope of the path without the tilt
    there. The tilt and its first two derivatives are zero at both ends; each control point
    is within ``limit``. Where the program has no solution, the tilt is zero.

    h: [s]; target: (k, 2) the liquid's offsets (pendulum_offsets' x / L) at h * arange(k);
    q: (k, n) [rad] the joints without the tilt there; maps: (k, n, 2) [rad] dq/dc;
    envelopes: (lowest, highest) velocity (k, n), acceleration (k, n) and jerk (k - 1, n) of
    the joints without the tilt, about each grid point and on each interval [rad/s^d], in that
    order (six arrays); caps: lower and upper positions (n,) [rad], then the velocity,
    acceleration and jerk that each of those rows may reach in magnitude, (n,) or of their
    envelope's shape [rad/s^d] (inf: none).

    The caps are soft: one variable, the largest excess over them (in rad for a position, as a
    fraction of the cap for a rate), costs TILT_EXCESS_WEIGHT times the relative offset, so
    the program always has a solution, and where the upright motion (or the tilt it is
    linearised about) already passes a cap it finds the tilt that passes it least. Returns (c
    as a BSpline of t [s] with values (2,), the largest relative offset at the grid points,
    the largest excess: 0 when every cap holds; inf and no tilt if HiGHS found no solution)."""
    k, n = q.shape
    lower, upper, *rates = caps
    rows, rhs = [], []

    def add(mat, bound, e=0.0, scale=None):
        """Rows mat c - e * err - scale * excess <= bound over the variables (c_x, c_y, err,
        excess); a joint row (``scale``: its cap, the unit of the excess) only where the box
        |c| <= limit leaves it binding (most joints are far from most caps most of the time)."""
        bound = np.asarray(bound, dtype=float)
        keep = np.isfinite(bound)
        if scale is not None:
            keep &= abs(mat).sum(axis=1).A1 * limit > bound
        keep = np.flatnonzero(keep)
        if keep.size:
            extra = np.zeros((keep.size, 2))
            extra[:, 0] = -e
            if scale is not None:
                extra[:, 1] = -np.broadcast_to(scale, bound.shape)[keep]
            rows.append(sparse.hstack([mat[keep], sparse.csr_matrix(extra)]))
            rhs.append(bound[keep])

    # the spline's values at the grid points, (c[i-1] + 4 c[i] + c[i+1]) / 6 (c zero outside)
    value = sparse.diags([1.0, 4.0, 1.0], [-1, 0, 1], shape=(k, k)) / 6.0
    for ang in np.arange(4) * np.pi / 4:  # the relative offset within err in four directions
        d = sparse.hstack([np.cos(ang) * value, np.sin(ang) * value]).tocsr()
        proj = target @ np.array([np.cos(ang), np.sin(ang)])
        add(-d, -proj, e=1.0)  # proj - d.c <= err
        add(d, proj, e=1.0)  # d.c - proj <= err

    def joints(weights):  # (n m, 2 k): per joint, the m rows ``weights`` of maps_j c
        return sparse.hstack(
            [
                sparse.vstack([weights @ sparse.diags(maps[:, j, a]) for j in range(n)])
                for a in range(2)
            ]
        ).tocsr()

    at = joints(value)
    flat = q.T.reshape(-1)
    add(at, np.repeat(upper, k) - flat, scale=1.0)  # the excess in rad
    add(-at, flat - np.repeat(lower, k), scale=1.0)
    stencils = (  # the control points' differences (c zero outside the grid)
        sparse.diags([-0.5, 0.5], [-1, 1], shape=(k, k)) / h,
        sparse.diags([1.0, -2.0, 1.0], [-1, 0, 1], shape=(k, k)) / h**2,
        sparse.diags([-1.0, 3.0, -3.0, 1.0], [-1, 0, 1, 2], shape=(k - 1, k)) / h**3,
    )
    for d, (stencil, cap) in enumerate(zip(stencils, rates, strict=True)):
        low, high = envelopes[2 * d].T.reshape(-1), envelopes[2 * d + 1].T.reshape(-1)
        cap = np.broadcast_to(cap, (stencil.shape[0], n)).T.reshape(-1)
        mat = joints(stencil)
        add(mat, cap - high, scale=cap)  # the excess as a fraction of the cap
        add(-mat, cap + low, scale=cap)
    bounds = [(-limit, limit)] * (2 * k) + [(0.0, None), (0.0, None)]
    for axis in range(2):
        for i in (0, 1, 2, k - 3, k - 2, k - 1):
            bounds[axis * k + i] = (0.0, 0.0)
    cost = np.zeros(2 * k + 2)
    cost[-2:] = 1.0, defaults.TILT_EXCESS_WEIGHT
    a_ub = sparse.vstack(rows).tocsc()
    res = optimize.linprog(
        cost, A_ub=a_ub, b_ub=np.concatenate(rhs), bounds=bounds, method="highs-ipm"
    )
    ctrl = np.zeros((k + 2, 2))  # c[-1] .. c[k], the outer two zero
    if res.status == 0:
        ctrl[1:-1] = np.column_stack([res.x[:k], res.x[k : 2 * k]])
        worst, excess = float(res.x[-2]), float(res.x[-1])
    else:
        worst, excess = float(np.linalg.norm(target, axis=1).max()), np.inf
    knots = h * (np.arange(k + 6) - 3.0)  # B_i centred on grid point i - 1
    return BSpline(knots, ctrl, 3), worst, excess  # extrapolated within rounding of the end
