"""Does the liquid stay in? The free-surface height at the container wall against the rim.

Two independent estimates along a container motion, in transit and in the rest window after it:

- the multi-mode mass-spring-damper model of seed 003 (eq. 3 for each mode n and each horizontal
  axis, driven by the container's acceleration) and its wall height (eq. 4). The container is
  axisymmetric, so the modal displacements along x and y add as vectors: the highest point of
  the wall is |sum_n g_n (x_n, y_n)| with g_n = 8 tanh(xi_n h / R) / (xi_n (xi_n^2 - 1));
- the simulated nonlinear spherical pendulum of the first mode: its bob's horizontal offset
  L sin(theta) is the first mode's displacement, so eq. 4 gives g_1 L sin(theta)
  = 8 R sin(theta) / (xi_1^2 (xi_1^2 - 1)) = 0.987 R sin(theta) (L = g / omega_1^2, seed 003 eq. 1).
  At small angles this is the height of a plane surface normal to the pendulum, R tan(theta),
  to 1.3 %; at large angles it is lower (tests/planner/test_spill.py says by how much).

The wave must stay below the freeboard (height - fill_height) less ``spill_margin`` in both.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import signal
from scipy.interpolate import CubicSpline

from planner import defaults
from planner.pendulum import SwayHistory
from planner.slosh import Container, SloshMode, modes
from planner.tilt import relative_angles
from robots.base import container_rotations


@dataclass(frozen=True)
class WaveHistory:
    """Wall height of the free surface above rest along a motion, then its rest window.

    times: (n,) [s]; model: (n,) [m] from the multi-mode model (seed 003 eqs. 3-4);
    pendulum: (n,) [m] from the nonlinear pendulum's angle; motion_end [s].
    """

    times: np.ndarray
    model: np.ndarray
    pendulum: np.ndarray
    motion_end: float

    @property
    def height(self) -> np.ndarray:
        """(n,) [m] the larger of the two estimates."""
        return np.maximum(self.model, self.pendulum)

    @property
    def peak(self) -> float:
        """Highest wave while the container moves [m]."""
        return float(self.height[self.times <= self.motion_end + 1e-12].max())

    @property
    def residual(self) -> float:
        """Highest wave after the motion ends [m]."""
        return float(self.height[self.times >= self.motion_end - 1e-12].max())

    @property
    def peak_time(self) -> float:
        return float(self.times[np.argmax(self.height)])


@dataclass(frozen=True)
class SpillReport:
    """The wave against the rim: peak (transit) and residual (rest) wave height [m], both
    estimates at the worst instant, freeboard [m], the margin [m] it must keep; ok when the
    highest wave is at most ``freeboard - margin``."""

    wave: WaveHistory
    freeboard: float
    margin: float

    @property
    def allowed(self) -> float:
        return self.freeboard - self.margin

    @property
    def worst(self) -> float:
        return max(self.wave.peak, self.wave.residual)

    @property
    def ok(self) -> bool:
        return self.worst <= self.allowed

    def message(self) -> str:
        """Why the liquid would spill (empty when it would not)."""
        if self.ok:
            return ""
        return (
            f"the liquid would spill: a {self.worst * 1000:.1f} mm wave at the wall at "
            f"t = {self.wave.peak_time:.2f} s against {self.freeboard * 1000:.1f} mm of freeboard "
            f"less the {self.margin * 1000:.1f} mm spill_margin"
        )


def wall_gains(container: Container, slosh_modes: tuple[SloshMode, ...]) -> np.ndarray:
    """(n_modes,) g_n of seed 003 eq. 4 [-]: wall height per metre of modal displacement."""
    xi = np.array([m.xi for m in slosh_modes])
    return 8.0 / (xi * (xi**2 - 1.0)) * np.tanh(xi * container.fill_height / container.radius)


def modal_displacements(
    times: np.ndarray, acc_xy: np.ndarray, slosh_modes: tuple[SloshMode, ...]
) -> np.ndarray:
    """Seed 003 eq. 3 for every mode along x and y, from rest, one linear system:
    x_n'' + 2 zeta_n omega_n x_n' + omega_n^2 x_n = -a (acceleration piecewise linear between
    samples, discretised exactly by scipy's lsim).

    times: (m,) uniform [s]; acc_xy: (m, 2) [m/s^2], or (m, n_modes, 2) a drive per mode;
    returns (m, n_modes, 2) [m].
    """
    k = len(slosh_modes)
    a_mat = np.zeros((4 * k, 4 * k))
    b_mat = np.zeros((4 * k, 2 * k))
    c_mat = np.zeros((2 * k, 4 * k))
    for n, mode in enumerate(slosh_modes):
        for axis in range(2):
            i = 2 * (2 * n + axis)  # states [x, x'] of mode n along this axis
            a_mat[i, i + 1] = 1.0
            a_mat[i + 1, i] = -(mode.omega**2)
            a_mat[i + 1, i + 1] = -2.0 * mode.zeta * mode.omega
            b_mat[i + 1, 2 * n + axis] = -1.0
            c_mat[2 * n + axis, i] = 1.0
    acc = np.asarray(acc_xy, dtype=float)
    if acc.ndim == 2:
        acc = np.repeat(acc[:, None, :], k, axis=1)
    sys = signal.StateSpace(a_mat, b_mat, c_mat, np.zeros((2 * k, 2 * k)))
    _, y, _ = signal.lsim(sys, acc.reshape(len(times), 2 * k), times, interp=True)
    return np.asarray(y).reshape(len(times), k, 2)


def tilted_drive(
    times: np.ndarray,
    acc: np.ndarray,
    axes: np.ndarray,
    gravity: float,
    slosh_modes: tuple[SloshMode, ...],
) -> np.ndarray:
    """(m, n_modes, 2) [m/s^2] the drive of each mode of a tilting container, in its frame:
    f_lat - L_n u_xy'' (see :func:`wave`). times: (m,) [s]; acc: (m, 3) the container centre's
    acceleration [m/s^2]; axes: (m, 3) its unit axis u; gravity [m/s^2]."""
    force = acc + np.array([0.0, 0.0, gravity])
    frames = container_rotations(np.zeros(len(times)), axes)
    lateral = np.einsum("mji,mj->mi", frames, force)[:, :2]
    turn = CubicSpline(times, axes[:, :2], bc_type="clamped")(times, 2)  # u_xy'' [1/s^2]
    lengths = np.array([m.pendulum_length for m in slosh_modes])
    return lateral[:, None, :] - lengths[None, :, None] * turn[:, None, :]


def wave(
    times: np.ndarray,
    positions: np.ndarray,
    sway: SwayHistory,
    container: Container,
    n_modes: int = defaults.SPILL_MODES,
    residual_window: float = defaults.RESIDUAL_WINDOW,
    axes: np.ndarray | None = None,
) -> WaveHistory:
    """Wall height along a container motion and its rest window.

    times: (m,) uniform [s]; positions: (m, 3) container centre [m] (at rest at both ends);
    sway: the simulated pendulum of the same motion (planner.pendulum.simulate). The
    acceleration is that of the same clamped cubic spline the pendulum simulation follows.

    axes: (m, 3) the container's axis u when it tilts (default upright). Each mode is then
    taken as a pendulum of length L_n = g / omega_n^2 hung from the container centre (the first
    one is the simulated pendulum), whose offset from the container axis obeys, linearised,
    x_n'' + 2 zeta_n omega_n x_n' + omega_n^2 x_n = -(f_lat - L_n u_xy''): f_lat is the
    lateral part of the specific force a + g e_z in the container's frame (a_xy upright, zero
    along the apparent gravity) and L_n u_xy'' the turning of the axis (derived here: seed 003's
    model is for translation; tests/planner/test_tilt.py checks it against the simulated
    pendulum). The pendulum's angle is taken from the container axis.
    """
    t = np.asarray(times, dtype=float)
    dt = float(t[1] - t[0])
    acc = CubicSpline(t, np.asarray(positions, dtype=float), bc_type="clamped")(t, 2)
    ms = modes(container, n_modes)
    if axes is None:
        drive = acc[:, :2]
        angle = np.interp(t, sway.times, sway.angles)
    else:
        drive = tilted_drive(t, acc, np.asarray(axes, dtype=float), container.gravity, ms)
        directions = np.column_stack([np.interp(t, sway.times, d) for d in sway.directions.T])
        angle = relative_angles(directions, axes)
    n_rest = max(int(round(residual_window / dt)), 1)
    all_t = np.concatenate([t, t[-1] + dt * np.arange(1, n_rest + 1)])
    drive = np.concatenate([drive, np.zeros((n_rest, *drive.shape[1:]))])
    angle = np.concatenate([angle, np.interp(all_t[t.size :], sway.times, sway.angles)])
    x = modal_displacements(all_t, drive, ms)  # (n, k, 2)
    model = np.linalg.norm(np.einsum("nka,k->na", x, wall_gains(container, ms)), axis=1)
    gain_1 = wall_gains(container, ms[:1])[0] * ms[0].pendulum_length
    return WaveHistory(all_t, model, gain_1 * np.sin(np.minimum(angle, 0.5 * math.pi)), t[-1])


def check(wave_history: WaveHistory, container: Container, margin: float) -> SpillReport:
    """The rim rule: the wave stays below the freeboard less ``margin`` [m]."""
    return SpillReport(wave_history, container.freeboard, margin)


def allowed_sway(container: Container, margin: float) -> float:
    """The largest pendulum angle [rad] whose wave (the pendulum estimate) keeps ``margin`` [m]
    below the rim; 0 when the freeboard is not above the margin."""
    ms = modes(container, 1)
    gain = wall_gains(container, ms)[0] * ms[0].pendulum_length  # [m] of wave per unit sin
    room = container.freeboard - margin
    return math.asin(min(max(room, 0.0) / gain, 1.0))
