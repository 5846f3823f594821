"""The trajectory NLP of seed 000 eqs. 17-20 in CasADi, solved by IPOPT.

Formulation (equivalent to seed eq. 18): a C2 cubic spline is piecewise constant jerk, so the
decision variables are the segment durations h_i, the interior knot states (q, q', q'') of every
active joint (the free via points) and the constant jerk J_i of each segment; the "continuity"
block integrates each segment exactly and equates its end with the next knot. Start and goal
states (q at rest, q' = q'' = 0) are parameters, so the two virtual points of the seed are not
needed: with n segments each joint has n - 3 free degrees of freedom, as in seed eq. 20.

Constraints, each a named block so that a failure can say which block and knot:
- ``velocity``: the quadratic q'(t) of every segment, split into ``VELOCITY_PIECES`` pieces whose
  Bernstein control points are bounded: by the convex hull property the bound holds over the whole
  segment, not only at samples;
- ``position``: the Bernstein control points of the cubic q(t), likewise (sound between knots);
- jerk: simple bounds on J_i (exact: the jerk is constant on a segment);
- ``tilt``: the container axis within the tilt tolerance at the collision samples;
- ``clearance``: capsule-capsule distance >= margin at ``SAMPLES_PER_SEGMENT`` samples per segment
  for every robot capsule and every obstacle.

The NLP is built once per :class:`Shape` with every number as a parameter or a bound, and cached;
a cache hit never calls ``casadi.nlpsol``.
"""

from __future__ import annotations

import math
import threading
import time
from dataclasses import dataclass, field
from enum import Enum

import casadi as ca
import numpy as np

from planner import defaults
from planner.geometry import Capsule, segment_distance_casadi
from planner.spline import SplineTrajectory
from robots.base import Robot


@dataclass(frozen=True)
class Shape:
    """What fixes the NLP's structure; everything else is a parameter."""

    robot: str
    n_segments: int
    n_obstacles: int
    samples_per_segment: int = defaults.SAMPLES_PER_SEGMENT
    velocity_pieces: int = defaults.VELOCITY_PIECES
    checked_capsules: tuple[str, ...] | None = None  # robot capsules kept clear; None: all


@dataclass(frozen=True)
class Limits:
    """Joint limits (n_joints,) [rad, rad/s, rad/s^3], clearance margin [m], tilt [rad]."""

    position_lower: np.ndarray
    position_upper: np.ndarray
    velocity: np.ndarray
    jerk: np.ndarray
    clearance_margin: float = defaults.CLEARANCE_MARGIN
    tilt_tolerance: float = math.radians(defaults.TILT_TOLERANCE_DEG)

    @classmethod
    def of(cls, robot: Robot, velocity_scale: float = 1.0, **kw) -> Limits:
        return cls(
            robot.position_lower,
            robot.position_upper,
            robot.velocity_limits * velocity_scale,
            robot.jerk_limits,
            **kw,
        )


@dataclass(frozen=True)
class Problem:
    """One planning problem: q_start, q_goal (n_joints,) [rad] at rest; obstacles; limits;
    the floor height [m]."""

    q_start: np.ndarray
    q_goal: np.ndarray
    obstacles: tuple[Capsule, ...]
    limits: Limits
    accel_weight: float = defaults.ACCEL_WEIGHT
    floor: float = defaults.FLOOR_Z  # [m] no capsule may go below this plane; -inf: no floor


class SolveStatus(Enum):
    SOLVED = "solved"
    ACCEPTABLE = "acceptable"
    INFEASIBLE = "infeasible"
    MAX_ITERATIONS = "max_iterations"
    TIME_LIMIT = "time_limit"
    FAILED = "failed"


_IPOPT_STATUS = {
    "Solve_Succeeded": SolveStatus.SOLVED,
    "Solved_To_Acceptable_Level": SolveStatus.ACCEPTABLE,
    "Infeasible_Problem_Detected": SolveStatus.INFEASIBLE,
    "Maximum_Iterations_Exceeded": SolveStatus.MAX_ITERATIONS,
    "Maximum_WallTime_Exceeded": SolveStatus.TIME_LIMIT,
    "Maximum_CpuTime_Exceeded": SolveStatus.TIME_LIMIT,
}


@dataclass(frozen=True)
class Violation:
    """The worst violated constraint row: block name, its label (segment/knot/...), amount."""

    block: str
    label: str
    amount: float


@dataclass(frozen=True)
class SolveStats:
    status: SolveStatus
    return_status: str
    iterations: int
    solve_time: float  # [s] wall time of the IPOPT call
    cache_hit: bool
    objective: float
    max_violation: float
    worst: Violation | None

    @property
    def success(self) -> bool:
        return (
            self.status in (SolveStatus.SOLVED, SolveStatus.ACCEPTABLE)
            and self.max_violation <= defaults.SOLVE_FEASIBILITY_TOL
        )


@dataclass(frozen=True)
class Solution:
    trajectory: SplineTrajectory
    stats: SolveStats
    x: np.ndarray = field(repr=False)
    lam_g: np.ndarray = field(repr=False)


@dataclass
class _Block:
    name: str
    rows: list = field(default_factory=list)  # expressions
    labels: list = field(default_factory=list)
    kind: list = field(default_factory=list)  # per row: key into the bound table


# Decision variables are solved for in these units, so that all are of order one for IPOPT:
# durations [0.5 s], knot positions [rad], velocities [rad/s], accelerations [4 rad/s^2],
# jerks [10 rad/s^3].
VARIABLE_SCALE = {"h": 0.5, "P": 1.0, "V": 1.0, "A": 4.0, "J": 10.0}


class BuiltNLP:
    """An IPOPT solver for one :class:`Shape`; call :meth:`solve` with a :class:`Problem`."""

    def __init__(self, robot: Robot, shape: Shape):
        t0 = time.perf_counter()
        self.robot, self.shape = robot, shape
        n, nj, m = shape.n_segments, robot.n_joints, shape.samples_per_segment
        self.n, self.nj = n, nj
        sc = VARIABLE_SCALE
        h_s = ca.SX.sym("h", n)
        p_s = ca.SX.sym("P", nj, n - 1)
        v_s = ca.SX.sym("V", nj, n - 1)
        a_s = ca.SX.sym("A", nj, n - 1)
        j_s = ca.SX.sym("J", nj, n)
        h, p_int, v_int = sc["h"] * h_s, sc["P"] * p_s, sc["V"] * v_s
        a_int, jerk = sc["A"] * a_s, sc["J"] * j_s
        q0 = ca.SX.sym("q_start", nj)
        qf = ca.SX.sym("q_goal", nj)
        obs = ca.SX.sym("obstacles", 7, shape.n_obstacles)
        w_a = ca.SX.sym("w_a")
        zeros = ca.SX.zeros(nj, 1)
        P = ca.horzcat(q0, p_int, qf)
        V = ca.horzcat(zeros, v_int, zeros)
        A = ca.horzcat(zeros, a_int, zeros)

        blocks = {
            k: _Block(k)
            for k in ("continuity", "velocity", "position", "sample", "tilt", "floor", "clearance")
        }
        lifted, sample_labels = [], []
        names = robot.joint_names
        objective = ca.sum1(h)
        for i in range(n):
            hi, p, v, a, j = h[i], P[:, i], V[:, i], A[:, i], jerk[:, i]
            objective += w_a * ca.sum1(a**2 * hi + a * j * hi**2 + j**2 * hi**3 / 3)
            ends = (
                p + v * hi + a * hi**2 / 2 + j * hi**3 / 6 - P[:, i + 1],
                v + a * hi + j * hi**2 / 2 - V[:, i + 1],
                a + j * hi - A[:, i + 1],
            )
            for what, e in zip(("q", "q'", "q''"), ends, strict=True):
                for jj in range(nj):
                    self._add(blocks["continuity"], e[jj], f"segment {i} {what} {names[jj]}", "eq")
            # velocity: Bernstein control points of each piece of the quadratic q'(t)
            pieces = shape.velocity_pieces
            for k in range(pieces):
                ta, tb = hi * k / pieces, hi * (k + 1) / pieces
                va = v + a * ta + j * ta**2 / 2
                aa = a + j * ta
                ctrl = [va + aa * (tb - ta) / 2] + ([va] if k > 0 else [])
                for c in ctrl:
                    for jj in range(nj):
                        self._add(
                            blocks["velocity"], c[jj], f"segment {i} {names[jj]}", ("vel", jj)
                        )
            # position: Bernstein control points of the cubic q(t)
            b1 = p + v * hi / 3
            b2 = p + 2 * v * hi / 3 + a * hi**2 / 6
            for c in (b1, b2):
                for jj in range(nj):
                    self._add(blocks["position"], c[jj], f"segment {i} {names[jj]}", ("pos", jj))
            # samples for tilt and clearance, on lifted configurations q_s (decision variables
            # tied to the spline by the "sample" block): the FK-heavy rows then depend on a few
            # variables each, which keeps the Lagrangian Hessian small and cheap
            for s in range(1, m + 1):
                if i == n - 1 and s == m:
                    continue  # the goal itself is fixed and checked before solving
                tau = hi * s / m
                q = ca.SX.sym(f"q_{i}_{s}", nj)
                lifted.append(q)
                label = f"segment {i} sample {s}/{m}"
                tied = p + v * tau + a * tau**2 / 2 + j * tau**3 / 6 - q
                for jj in range(nj):
                    self._add(blocks["sample"], tied[jj], f"{label} {names[jj]}", "eq")
                _, rot = robot.fk_casadi()(q)
                self._add(blocks["tilt"], rot[2, 2], label, "tilt")
                sample_labels.append(label)
        # clearance over every interval between consecutive samples (start and goal included):
        # the capsule swept between two samples lies within half the larger endpoint travel of
        # the capsule through the midpoints (exact for a linear sweep), so a thin obstacle cannot
        # slip between samples
        configs = [q0, *lifted, qf]
        caps = [robot.capsules_casadi(q) for q in configs]
        checked = [
            k
            for k, name in enumerate(robot.capsule_names)
            if shape.checked_capsules is None or name in shape.checked_capsules
        ]
        for s, label in enumerate(sample_labels):
            for k in checked:
                a_, b_, cr = caps[s + 1][k]
                for end, z in (("a", a_[2]), ("b", b_[2])):
                    name = f"{label} {robot.capsule_names[k]} end {end}"
                    self._add(blocks["floor"], z - cr, name, "floor")
        for s in range(len(configs) - 1):
            label = f"interval {s} ({'start' if s == 0 else sample_labels[s - 1]} -> "
            label += f"{'goal' if s == len(configs) - 2 else sample_labels[s]})"
            for k in checked:
                (a0, b0, cr), (a1, b1, _) = caps[s][k], caps[s + 1][k]
                sweep = 0.5 * ca.sqrt(ca.sumsqr(a1 - a0) + ca.sumsqr(b1 - b0) + 1e-12)
                for o in range(shape.n_obstacles):
                    d = segment_distance_casadi(
                        (a0 + a1) / 2, (b0 + b1) / 2, obs[0:3, o], obs[3:6, o]
                    )
                    self._add(
                        blocks["clearance"],
                        d - cr - obs[6, o] - sweep,
                        f"{label} {robot.capsule_names[k]} vs obstacle {o}",
                        "clear",
                    )
        self.blocks = [b for b in blocks.values() if b.rows]
        g = ca.vertcat(*[r for b in self.blocks for r in b.rows])
        self.n_samples = len(lifted)
        x = ca.vertcat(h_s, ca.vec(p_s), ca.vec(v_s), ca.vec(a_s), ca.vec(j_s), *lifted)
        size = nj * (n - 1)
        self._scale = np.concatenate(
            [
                np.full(n, sc["h"]),
                np.full(size, sc["P"]),
                np.full(size, sc["V"]),
                np.full(size, sc["A"]),
                np.full(nj * n, sc["J"]),
                np.ones(nj * len(lifted)),
            ]
        )
        par = ca.vertcat(q0, qf, ca.vec(obs), w_a)
        self.n_x, self.n_g, self.n_p = x.numel(), g.numel(), par.numel()
        self._g_fn = ca.Function("g", [x, par], [g])
        opts = {
            "ipopt.print_level": 0,
            "ipopt.sb": "yes",
            "print_time": False,
            "ipopt.max_iter": defaults.IPOPT_MAX_ITER,
            "ipopt.tol": defaults.IPOPT_TOL,
            "ipopt.constr_viol_tol": defaults.SOLVE_FEASIBILITY_TOL,
            "ipopt.max_wall_time": defaults.DEADLINE,
            "ipopt.mu_strategy": "adaptive",
        }
        self.solver = ca.nlpsol(
            "trajectory", "ipopt", {"x": x, "p": par, "f": objective, "g": g}, opts
        )
        self._lock = threading.Lock()
        self.build_time = time.perf_counter() - t0

    @staticmethod
    def _add(block: _Block, expr, label: str, kind) -> None:
        block.rows.append(expr)
        block.labels.append(label)
        block.kind.append(kind)

    # --- numbers of one problem -------------------------------------------------------------
    def bounds(self, prob: Problem) -> tuple[np.ndarray, ...]:
        lim = prob.limits
        n, nj = self.n, self.nj
        lbx = np.concatenate(
            [
                np.full(n, 1e-3),
                np.tile(lim.position_lower, n - 1),
                np.tile(-lim.velocity, n - 1),
                np.full(nj * (n - 1), -np.inf),
                np.tile(-lim.jerk, n),
                np.tile(lim.position_lower, self.n_samples),
            ]
        )
        ubx = -lbx
        ubx[self.n_x - nj * self.n_samples :] = np.tile(lim.position_upper, self.n_samples)
        ubx[:n] = 60.0
        ubx[n : n + nj * (n - 1)] = np.tile(lim.position_upper, n - 1)
        table = {
            "eq": (0.0, 0.0),
            "tilt": (math.cos(defaults.TILT_NLP_FRACTION * lim.tilt_tolerance), np.inf),
            "clear": (lim.clearance_margin, np.inf),
            "floor": (prob.floor + lim.clearance_margin, np.inf),
        }
        lbg, ubg = [], []
        for b in self.blocks:
            for kind in b.kind:
                if isinstance(kind, tuple):
                    what, jj = kind
                    lo, hi = (
                        (-lim.velocity[jj], lim.velocity[jj])
                        if what == "vel"
                        else (lim.position_lower[jj], lim.position_upper[jj])
                    )
                else:
                    lo, hi = table[kind]
                lbg.append(lo)
                ubg.append(hi)
        return lbx / self._scale, ubx / self._scale, np.array(lbg), np.array(ubg)

    def parameters(self, prob: Problem) -> np.ndarray:
        obs = np.zeros((7, self.shape.n_obstacles))
        for o, c in enumerate(prob.obstacles):
            obs[:, o] = np.concatenate([c.a, c.b, [c.radius]])
        return np.concatenate(
            [prob.q_start, prob.q_goal, obs.ravel(order="F"), [prob.accel_weight]]
        )

    def pack(self, traj: SplineTrajectory) -> np.ndarray:
        """Decision vector (scaled) of a trajectory with this shape's number of segments."""
        inner = slice(1, self.n)
        return (
            np.concatenate(
                [
                    traj.durations,
                    traj.positions[inner].ravel(),
                    traj.velocities[inner].ravel(),
                    traj.accelerations[inner].ravel(),
                    traj.jerks.ravel(),
                    self._sample_configs(traj).ravel(),
                ]
            )
            / self._scale
        )

    def _sample_configs(self, traj: SplineTrajectory) -> np.ndarray:
        """(n_samples, n_joints) the trajectory at this shape's sample instants."""
        m = self.shape.samples_per_segment
        knots = traj.knot_times
        t = [knots[i] + traj.durations[i] * s / m for i in range(self.n) for s in range(1, m + 1)]
        return traj.evaluate(np.array(t[:-1]))[0]

    def unpack(self, x: np.ndarray, prob: Problem) -> SplineTrajectory:
        n, nj = self.n, self.nj
        x = x * self._scale
        k = n * 0 + n
        size = nj * (n - 1)
        h = x[:n]
        pi = x[k : k + size].reshape(n - 1, nj)
        vi = x[k + size : k + 2 * size].reshape(n - 1, nj)
        ai = x[k + 2 * size : k + 3 * size].reshape(n - 1, nj)
        jerks = x[k + 3 * size : k + 3 * size + n * nj].reshape(n, nj)
        z = np.zeros((1, nj))
        return SplineTrajectory(
            durations=h.copy(),
            positions=np.vstack([prob.q_start, pi, prob.q_goal]),
            velocities=np.vstack([z, vi, z]),
            accelerations=np.vstack([z, ai, z]),
            jerks=jerks.copy(),
        )

    def worst_violation(self, x: np.ndarray, prob: Problem) -> Violation | None:
        lbx, ubx, lbg, ubg = self.bounds(prob)
        g = np.asarray(self._g_fn(x, self.parameters(prob))).ravel()
        viol = np.maximum(lbg - g, 0.0) + np.maximum(g - ubg, 0.0)
        bound_viol = float(np.max(np.maximum(lbx - x, 0.0) + np.maximum(x - ubx, 0.0)))
        if viol.size == 0 or viol.max() <= 0.0:
            return Violation("bounds", "decision variables", bound_viol) if bound_viol > 0 else None
        row = int(np.argmax(viol))
        for b in self.blocks:
            if row < len(b.rows):
                return Violation(b.name, b.labels[row], float(viol.max()))
            row -= len(b.rows)
        raise AssertionError("row outside every block")

    def solve(self, prob: Problem, guess: SplineTrajectory, cache_hit: bool = True) -> Solution:
        """Solve from ``guess`` (a trajectory with this shape's segments)."""
        lbx, ubx, lbg, ubg = self.bounds(prob)
        x0 = np.clip(self.pack(guess), lbx, ubx)
        par = self.parameters(prob)
        with self._lock:
            t0 = time.perf_counter()
            res = self.solver(x0=x0, p=par, lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg)
            elapsed = time.perf_counter() - t0
            st = self.solver.stats()
        x = np.asarray(res["x"]).ravel()
        worst = self.worst_violation(x, prob)
        ret = st.get("return_status", "unknown")
        stats = SolveStats(
            status=_IPOPT_STATUS.get(ret, SolveStatus.FAILED),
            return_status=ret,
            iterations=int(st.get("iter_count", 0)),
            solve_time=elapsed,
            cache_hit=cache_hit,
            objective=float(res["f"]),
            max_violation=0.0 if worst is None else worst.amount,
            worst=worst,
        )
        return Solution(self.unpack(x, prob), stats, x, np.asarray(res["lam_g"]).ravel())


_CACHE: dict[tuple, BuiltNLP] = {}
_CACHE_LOCK = threading.Lock()


def get(robot: Robot, shape: Shape) -> tuple[BuiltNLP, bool]:
    """The NLP of ``shape``, built on first use; returns (nlp, cache_hit)."""
    key = (robot.name, id(robot), shape)
    with _CACHE_LOCK:
        built = _CACHE.get(key)
        if built is not None:
            return built, True
        built = BuiltNLP(robot, shape)
        _CACHE[key] = built
        return built, False
