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

At the end of the motion the container must be upright and still: the pendulum's state there
(zero after a shaper tuned to it, small otherwise) is removed over the last pendulum period by
a C2 blend, so axis, rate and angular acceleration are zero at the end.
"""

from __future__ import annotations

import numpy as np
from scipy import signal
from scipy.interpolate import CubicSpline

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
