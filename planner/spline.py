"""Cubic-spline joint trajectories: n cubic segments joined C2 at the knots (seed 000 eq. 17).

A C2 cubic spline is piecewise constant jerk, so a segment is fixed by its start state
(q, q', q'') and its jerk; this is the form the NLP optimises (equivalent to seed eq. 18, see
planner/nlp.py).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class SplineTrajectory:
    """Joint trajectory of n cubic segments.

    durations: (n,) segment durations h_i [s]; positions, velocities, accelerations:
    (n + 1, n_joints) knot states [rad, rad/s, rad/s^2]; jerks: (n, n_joints) constant jerk of each
    segment [rad/s^3]. The state at knot i + 1 is the start state of segment i integrated over h_i.
    """

    durations: np.ndarray
    positions: np.ndarray
    velocities: np.ndarray
    accelerations: np.ndarray
    jerks: np.ndarray

    @property
    def knot_times(self) -> np.ndarray:
        """(n + 1,) [s], starting at 0."""
        return np.concatenate([[0.0], np.cumsum(self.durations)])

    @property
    def duration(self) -> float:
        return float(np.sum(self.durations))

    @property
    def n_segments(self) -> int:
        return int(self.durations.size)

    def evaluate(self, t) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """q, q', q'', q''' at times t (m,) [s] -> four (m, n_joints) arrays; clamps outside
        [0, duration] to rest at the ends."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        knots = self.knot_times
        seg = np.clip(np.searchsorted(knots, t, side="right") - 1, 0, self.n_segments - 1)
        tau = np.clip(t - knots[seg], 0.0, self.durations[seg])[:, None]
        p, v, a, j = (
            self.positions[seg],
            self.velocities[seg],
            self.accelerations[seg],
            self.jerks[seg],
        )
        q = p + v * tau + a * tau**2 / 2 + j * tau**3 / 6
        qd = v + a * tau + j * tau**2 / 2
        qdd = a + j * tau
        qddd = np.array(j)
        after = t > knots[-1]
        before = t < 0.0
        q[after] = self.positions[-1]
        for arr in (qd, qdd, qddd):
            arr[after | before] = 0.0
        q[before] = self.positions[0]
        return q, qd, qdd, qddd

    def sample(self, dt: float) -> tuple[np.ndarray, tuple[np.ndarray, ...]]:
        """Uniform grid 0, dt, ..., ending at or just after the motion; returns (times, states)."""
        n = int(math.ceil(self.duration / dt - 1e-9))
        t = dt * np.arange(n + 1)
        return t, self.evaluate(t)

    def time_scaled(self, factor: float) -> SplineTrajectory:
        """The same path, ``factor`` times slower (factor > 1 lowers velocity by 1/factor,
        acceleration by 1/factor^2, jerk by 1/factor^3)."""
        return SplineTrajectory(
            durations=self.durations * factor,
            positions=self.positions,
            velocities=self.velocities / factor,
            accelerations=self.accelerations / factor**2,
            jerks=self.jerks / factor**3,
        )

    def refined(self, n_segments: int) -> SplineTrajectory:
        """The same motion on ``n_segments`` >= n segments: the longest segment is halved until
        there are enough (a cubic split in two is two cubics with the same jerk: exact)."""
        h, p, v, a, j = (
            list(self.durations),
            list(self.positions),
            list(self.velocities),
            list(self.accelerations),
            list(self.jerks),
        )
        while len(h) < n_segments:
            i = int(np.argmax(h))
            half = h[i] / 2
            q, qd, qdd = (
                p[i] + v[i] * half + a[i] * half**2 / 2 + j[i] * half**3 / 6,
                v[i] + a[i] * half + j[i] * half**2 / 2,
                a[i] + j[i] * half,
            )
            h[i : i + 1] = [half, half]
            p.insert(i + 1, q)
            v.insert(i + 1, qd)
            a.insert(i + 1, qdd)
            j.insert(i + 1, j[i])
        return SplineTrajectory(*(np.array(x) for x in (h, p, v, a, j)))

    def on_grid(self, dt: float) -> SplineTrajectory:
        """Stretched (never sped up) so that the motion ends exactly on a multiple of dt."""
        n = max(int(math.ceil(self.duration / dt - 1e-9)), 1)
        return self.time_scaled(n * dt / self.duration)

    def peaks(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(n_joints,) each: the largest |q'|, |q''| and jerk magnitude over the motion, exactly
        (q'' is linear on a segment, largest at an end; q' quadratic, largest at an end or where
        q'' = 0). The segment ends count as well as the knots (they differ on an inconsistent
        spline)."""
        h = self.durations[:, None]
        v, a, j = self.velocities[:-1], self.accelerations[:-1], self.jerks
        safe = np.where(j == 0.0, 1.0, j)
        tau = np.where(j == 0.0, 0.0, np.clip(-a / safe, 0.0, h))
        vertex = v + a * tau + j * tau**2 / 2
        ends_v, ends_a = v + a * h + j * h**2 / 2, a + j * h
        vel = np.max(np.abs(np.concatenate([self.velocities, vertex, ends_v])), axis=0)
        acc = np.max(np.abs(np.concatenate([self.accelerations, ends_a])), axis=0)
        return vel, acc, np.max(np.abs(j), axis=0)

    def knot_continuity_error(self) -> float:
        """Largest mismatch between each integrated segment end and the next knot state."""
        h = self.durations[:, None]
        p, v, a, j = self.positions[:-1], self.velocities[:-1], self.accelerations[:-1], self.jerks
        err_p = p + v * h + a * h**2 / 2 + j * h**3 / 6 - self.positions[1:]
        err_v = v + a * h + j * h**2 / 2 - self.velocities[1:]
        err_a = a + j * h - self.accelerations[1:]
        return float(max(np.abs(err_p).max(), np.abs(err_v).max(), np.abs(err_a).max()))


def uniform_stretch(velocity_ratio: float, acceleration_ratio: float, jerk_ratio: float) -> float:
    """The uniform slow-down c that brings a motion's largest velocity, acceleration and jerk
    ratios to their limits to 1 (SplineTrajectory.time_scaled: a stretch c divides q' by c, q''
    by c^2 and the jerk by c^3)."""
    return max(velocity_ratio, acceleration_ratio**0.5, jerk_ratio ** (1 / 3))


def made_consistent(traj: SplineTrajectory) -> SplineTrajectory:
    """The C2 spline nearest to ``traj`` on its durations: its interior knot states and its jerks
    moved by the least (weighted) amount that makes every segment end exactly at the next knot,
    the end knots kept (the start and goal at rest).

    For fixed durations the knot conditions are linear, segment i: s_(i+1) = Phi(h_i) s_i +
    Gamma(h_i) J_i with s = (q, q', q''), Phi = [[1, h, h^2/2], [0, 1, h], [0, 0, 1]], Gamma =
    (h^3/6, h^2/2, h); so the correction is the minimum-norm solution of C d = -r (r: the
    mismatches, C: the conditions' matrix, the same for every joint), each unknown weighted by
    the mean duration T to its power (q, q' T, q'' T^2, J T^3: a change of each in radians of
    position). An IPOPT iterate stopped short of feasibility (iteration limit) becomes a motion
    the dense check can judge: its knot mismatches are the continuity rows' violation."""
    h = np.asarray(traj.durations, dtype=float)
    n = h.size
    nj = traj.positions.shape[1]
    t_unit = float(np.mean(h))
    n_states = 3 * (n - 1)
    cols = n_states + n
    c = np.zeros((3 * n, cols))
    weight = np.concatenate([np.tile([1.0, t_unit, t_unit**2], n - 1), np.full(n, t_unit**3)])
    states = np.stack([traj.positions, traj.velocities, traj.accelerations], axis=1)  # (n+1,3,nj)
    r = np.zeros((3 * n, nj))
    for i, hi in enumerate(h):
        phi = np.array([[1.0, hi, hi**2 / 2], [0.0, 1.0, hi], [0.0, 0.0, 1.0]])
        gamma = np.array([hi**3 / 6, hi**2 / 2, hi])
        rows = slice(3 * i, 3 * i + 3)
        r[rows] = states[i + 1] - phi @ states[i] - np.outer(gamma, traj.jerks[i])
        if i + 1 < n:  # s_(i+1) is unknown
            c[rows, 3 * i : 3 * i + 3] += np.eye(3)
        if i > 0:  # s_i is unknown
            c[rows, 3 * (i - 1) : 3 * i] -= phi
        c[rows, n_states + i] = -gamma
    scaled = c / weight  # unknowns y = weight * d
    y = np.linalg.lstsq(scaled, -r, rcond=None)[0]
    d = y / weight[:, None]
    out = states.copy()
    out[1:n] += d[:n_states].reshape(n - 1, 3, nj)
    return SplineTrajectory(
        durations=h.copy(),
        positions=out[:, 0],
        velocities=out[:, 1],
        accelerations=out[:, 2],
        jerks=traj.jerks + d[n_states:],
    )


def from_samples(
    times: np.ndarray, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray
) -> SplineTrajectory:
    """A C2 spline whose knots take the given states; each segment's jerk is the mean jerk
    (qdd[i+1] - qdd[i]) / h_i. Used for initial guesses (knot states need not be consistent)."""
    h = np.diff(times)
    jerks = (qdd[1:] - qdd[:-1]) / h[:, None]
    return SplineTrajectory(h, np.asarray(q), np.asarray(qd), np.asarray(qdd), jerks)


def warp_clock(slowdown: np.ndarray, dt: float) -> np.ndarray:
    """The re-timed clock t'(t) = integral of the slow-down, at the samples dt * arange(m)."""
    return np.concatenate([[0.0], np.cumsum(0.5 * (slowdown[1:] + slowdown[:-1]) * dt)])


def warped(traj: SplineTrajectory, slowdown: np.ndarray, dt: float, period: float) -> np.ndarray:
    """Positions of ``traj`` re-timed by a local slow-down, sampled every dt.

    slowdown: (m,) factor > 0 on the grid dt * arange(m) of the original time (dt'/dt, the
    local stretch of time; below 1 the motion runs faster); the warped motion is padded at rest
    to a multiple of ``period``.
    Returns (n, n_joints) positions on the new uniform grid.
    """
    from scipy.interpolate import CubicSpline

    t = dt * np.arange(slowdown.size)
    warped_t = warp_clock(slowdown, dt)
    total = warped_t[-1]
    n_steps = int(math.ceil(total / period - 1e-9) * round(period / dt))
    grid = dt * np.arange(n_steps + 1)
    # the inverse time map must be smooth (C2), or the warped motion's jerk spikes at every sample
    back = CubicSpline(warped_t, t, bc_type=((1, 1.0 / slowdown[0]), (1, 1.0 / slowdown[-1])))
    return traj.evaluate(np.clip(back(np.minimum(grid, total)), 0.0, traj.duration))[0]
