"""Post-shaping whose input is re-timed by an NLP so that the shaped motion holds every limit.

Seed 000 sec. 3 shapes the container path of the NLP solution. The shaped path cuts corners, and
near the base axis that drives a joint past its velocity or jerk limit. The shaper cancels the
sway of whatever motion it is given, so the input may be any re-timing s(t) of the NLP's path:
only the shaped motion is executed. This module finds the fastest one as an NLP.

On a grid t_k = k h of the input (h divides half the damped period, so the impulses of the ZV
family fall on it), s_k = s(k h) is the NLP clock reached at t_k (s_0 = 0, s_k = S from step n
on). The shaped pose at t_m is the FIR of the container path p(s), psi(s) (seed 000 sec. 2,
Fig. 2, the convolution, on a grid; sec. 3 shapes every axis alike):

    x_m = sum_j c_j p(s_{m-j}),   psi_m = sum_j r_j psi(s_{m-j})

with c, r the taps of the translation and the yaw shaper. Its joint configuration q_m (a
decision variable) satisfies FK(q_m) = (x_m, psi_m, upright): the IK of the seed, as equality
rows (so a start or goal given in joints a little off upright makes it infeasible; measured:
an inequality within the tilt bound instead lets IPOPT end at 5.32 s on the reference case).
The executed motion is the uniform cubic B-spline with control points q_m (three rest points
at either end): its velocity is a convex combination of (q_{m+1} - q_m) / h, its
acceleration one of (q_{m+2} - 2 q_{m+1} + q_m) / h^2 (a linear B-spline), and its jerk is
(q_{m+3} - 3 q_{m+2} + 3 q_{m+1} - q_m) / h^3, piecewise constant, so rows on those
differences hold the limits on the whole continuous motion, not at samples only (the
acceleration rows only for a robot with acceleration limits).

One solve: the input may take up to ``stretch`` x the NLP's duration, the uniform slow-down that
holds every limit (so the guess, that slow-down, is feasible), and the objective, the integral
of the path still to go, makes it end as early as it can. The shaper leaves a null space (it
cancels every odd multiple of its mode) in which s may wander; the executed motion is built
from the q_m, not from s, so that does no harm.
"""

from __future__ import annotations

import math
import threading
import time
from dataclasses import dataclass, field
from functools import partial

import casadi as ca
import numpy as np
from scipy.interpolate import BSpline

from planner import cache, defaults, runtime, shaping
from planner.cancel import Cancel
from planner.nlp import (
    IPOPT_STATUS,
    DeadlineCallback,
    Limits,
    SolveStatus,
    Violation,
    ipopt_options,
    run_ipopt,
    worst_row,
)
from planner.retime import spline_casadi, spline_parameters
from planner.runtime import Runtime
from planner.spline import SplineTrajectory
from robots.base import Robot

REST = 3  # control points at rest at either end of the cubic B-spline


@dataclass(frozen=True)
class ShapedTiming:
    """A re-timed, shaped motion.

    h: grid step [s]; clock: (n + 1,) the input's NLP clock s_k at k h [s]; control:
    (n_control, n_joints) the B-spline's control points [rad], REST at rest at each end;
    status, iterations, solve_time [s]: the IPOPT run; worst: its worst violated row, if any."""

    h: float
    clock: np.ndarray
    control: np.ndarray
    status: SolveStatus
    iterations: int
    solve_time: float
    worst: Violation | None = None
    # the IPOPT solution (x, lam_g, lam_x) it came from: a warm start for a nearby plan's
    solution: tuple[np.ndarray, np.ndarray, np.ndarray] | None = field(default=None, repr=False)

    @property
    def duration(self) -> float:
        """[s] from the first to the last control point that moves."""
        return self.h * (self.control.shape[0] - REST)

    def evaluate(self, times: np.ndarray) -> tuple[np.ndarray, ...]:
        """q, q', q'', q''' (m, n_joints) at times (m,) [s], exact (at rest beyond the end)."""
        knots = self.h * np.arange(-REST, self.control.shape[0] + 1)
        spl = BSpline(knots, self.control, 3, extrapolate=False)
        t = np.clip(np.asarray(times, dtype=float), 0.0, self.duration)
        moving = (np.asarray(times) < self.duration)[:, None]
        return (spl(t), *(spl(t, d) * moving for d in (1, 2, 3)))


def grid_step(half_period: float, step: float = defaults.SHAPE_TIMING_STEP) -> float:
    """The largest h <= step that divides half the damped period [s]."""
    return half_period / math.ceil(half_period / step - 1e-9)


def taps(shaper, h: float) -> tuple[tuple[int, ...], np.ndarray]:
    """The shaper's FIR taps on the grid h: the steps that carry weight, and their weights. The
    steps are the NLP's structure (three for ZVD on its grid), the weights its parameters."""
    k = shaper.kernel(h)
    steps = np.flatnonzero(np.abs(k) > 1e-12)
    return tuple(int(i) for i in steps), k[steps]


def _sparse(a: np.ndarray) -> ca.DM:
    """A constant matrix as a sparse CasADi DM (a dense one makes every product dense)."""
    cols, rows = np.nonzero(a.T)  # column-major: the order of a Sparsity's nonzeros
    sp = ca.Sparsity.triplet(a.shape[0], a.shape[1], rows.tolist(), cols.tolist())
    return ca.DM(sp, a[rows, cols].tolist())


def _difference(n: int, order: int) -> np.ndarray:
    """(n, n - order): x @ D is the order-th forward difference of the columns of x (k, n)."""
    d = np.eye(n)
    for k in range(order):
        d = d @ (np.eye(n - k, n - k - 1, -1) - np.eye(n - k, n - k - 1))
    return d


class _Built:
    """The NLP for one (robot, segments, steps, tap steps of either shaper); every number is a
    parameter.

    par = [spline parameters, c, r (the tap weights), q_start, q_goal, velocity, jerk,
    acceleration (inf: none), S, h, psi_0, psi travel]; ``accel``: whether the acceleration
    rows are built (without them a Panda's re-timed motion reached 6.5-9.7 x its acceleration
    limits on examples/panda_transfer.json); ``expand``: whether IPOPT's functions are expanded
    into scalar expressions. Expanded, the build takes about 10 x longer (2.5-5.5 s against
    0.26-0.57 s on 150-300 steps, bench/nlp_memory.py) and an iteration 1.5-2.5 x less
    (IPOPT's Hessian of the Lagrangian 5 x less): a first request of a structure solves the
    quick build, and the expanded one is built in the background for the requests after it
    (:func:`fastest`)."""

    def __init__(
        self,
        robot: Robot,
        n_segments: int,
        n_steps: int,
        trans_steps,
        rot_steps,
        accel: bool,
        expand: bool = True,
    ):
        nj = robot.n_joints
        n_taps = max(trans_steps[-1], rot_steps[-1]) + 1
        self.n_steps, self.n_taps, self.nj = n_steps, n_taps, nj
        self.n_shaped = n_steps + n_taps - 1
        n_spl = n_segments + 1 + 4 * nj * n_segments
        fk = robot.fk_casadi()

        spl, s_sym = ca.SX.sym("spl", n_spl), ca.SX.sym("s")
        big_s, psi0, travel = ca.SX.sym("S"), ca.SX.sym("psi0"), ca.SX.sym("travel")
        frames, rot = fk(spline_casadi(s_sym, spl, n_segments, nj))
        ref = psi0 + travel * s_sym / big_s  # the yaw relative to a ramp: no branch cut on it
        rel = ca.atan2(
            rot[1, 0] * ca.cos(ref) - rot[0, 0] * ca.sin(ref),
            rot[0, 0] * ca.cos(ref) + rot[1, 0] * ca.sin(ref),
        )
        path = ca.Function(
            "container_path",
            [s_sym, spl, big_s, psi0, travel],
            [ca.vertcat(frames[:, -1], ref + rel)],
        )
        q_sym, x_sym, y_sym = ca.SX.sym("q", nj), ca.SX.sym("x", 3), ca.SX.sym("psi")
        frames, rot = fk(q_sym)
        pose = ca.Function(
            "pose_rows",
            [q_sym, x_sym, y_sym],
            [
                ca.vertcat(
                    frames[:, -1] - x_sym,
                    rot[1, 0] * ca.cos(y_sym) - rot[0, 0] * ca.sin(y_sym),
                    rot[0, 2],
                    rot[1, 2],
                )
            ],
        )

        names = ("spl", "c", "r", "q0", "qf", "v", "j", "a", "S", "h", "psi0", "travel")
        sizes = (n_spl, len(trans_steps), len(rot_steps), nj, nj, nj, nj, nj, 1, 1, 1, 1)
        self.n_par = sum(sizes)
        par = ca.MX.sym("par", self.n_par)
        p, at = {}, 0  # the parameter vector's parts by name
        for name, size in zip(names, sizes, strict=True):
            p[name], at = par[at : at + size], at + size
        s_in = ca.MX.sym("s", n_steps - 1)
        q_m = ca.MX.sym("q", nj, self.n_shaped)

        def at_clock(s_row):
            return path.map(s_row.numel())(s_row, p["spl"], p["S"], p["psi0"], p["travel"])

        ends = at_clock(ca.horzcat(0, p["S"]))
        inner = at_clock(s_in.T)
        # the path at k = -(n_taps - 1) .. n_steps + n_taps - 2 (p(0) before the input, p(S)
        # after), shifted by each tap's step: constant sparse matrices, one product each
        n_full = n_steps + 2 * n_taps - 2
        place = np.zeros((2, n_full))
        place[0, :n_taps], place[1, n_taps + n_steps - 1 :] = 1.0, 1.0
        full = ends @ _sparse(place) + inner @ _sparse(np.eye(n_steps - 1, n_full, n_taps))

        def shifted(steps, weights, rows):
            return sum(
                weights[i]
                * (full[rows, :] @ _sparse(np.eye(n_full, self.n_shaped, j - n_taps + 1)))
                for i, j in enumerate(steps)
            )

        shaped_x = shifted(trans_steps, p["c"], slice(0, 3))
        shaped_y = shifted(rot_steps, p["r"], 3)
        rows_pose = pose.map(self.n_shaped)(q_m, shaped_x, shaped_y)
        ctrl = ca.horzcat(ca.repmat(p["q0"], 1, REST), q_m, ca.repmat(p["qf"], 1, REST))
        n_ctrl = self.n_shaped + 2 * REST
        vel = ca.diag(1 / (p["v"] * p["h"])) @ (ctrl @ _sparse(_difference(n_ctrl, 1)))
        jerk = ca.diag(1 / (p["j"] * p["h"] ** 3)) @ (ctrl @ _sparse(_difference(n_ctrl, 3)))
        acc = ca.diag(1 / (p["a"] * p["h"] ** 2)) @ (ctrl @ _sparse(_difference(n_ctrl, 2)))
        acc = acc if accel else ca.MX(nj, 0)
        s_full = ca.vertcat(0, s_in, p["S"])
        objective = ca.sum1(p["S"] - s_in) * p["h"] / p["S"]
        self.blocks = (
            ("pose", rows_pose.numel()),
            ("velocity", vel.numel()),
            ("jerk", jerk.numel()),
            ("acceleration", acc.numel()),
            ("monotone", n_steps),
        )
        g = ca.vertcat(
            ca.vec(rows_pose),
            ca.vec(vel),
            ca.vec(jerk),
            ca.vec(acc),
            s_full[1:] - s_full[:-1],
        )
        x = ca.vertcat(s_in, ca.vec(q_m))
        self.n_x = x.numel()
        opts = ipopt_options(
            defaults.SHAPE_TIMING_MAX_ITER,
            **{"expand": expand, "ipopt.mumps_pivot_order": defaults.SHAPE_TIMING_MUMPS_ORDER},
        )
        self.g_fn = ca.Function("shaped_timing_rows", [x, par], [g])
        self.stop = DeadlineCallback(self.n_x, g.numel(), self.n_par)
        opts["iteration_callback"] = self.stop
        self._problem, self._opts = {"x": x, "f": objective, "g": g, "p": par}, opts
        self.solver = ca.nlpsol("shaped_timing", "ipopt", self._problem, opts)
        self.expanded = expand
        self._warm: ca.Function | None = None
        self._warm_lock = threading.Lock()  # one build of the warm variant
        self.lock = threading.Lock()

    def build_warm(self) -> ca.Function:
        """IPOPT on this NLP from a previous primal-dual solution, for a nearby plan's re-timing
        (planner.library), with mu_init 1e-6: 13 instead of 17 (1e-5) iterations from a plan
        with its goal 4 mm off on the reference case, and IPOPT's tol SHAPE_TIMING_WARM_TOL
        (the motion is judged on its grid and verified afterwards). Built once; it shares the
        cold solver's derivative functions."""
        with self._warm_lock:
            if self._warm is None:
                opts = {
                    **self._opts,
                    "ipopt.warm_start_init_point": "yes",
                    "ipopt.mu_init": 1e-6,
                    "ipopt.tol": defaults.SHAPE_TIMING_WARM_TOL,
                }
                for what in ("", "mult_", "slack_"):
                    opts[f"ipopt.warm_start_{what}bound_push"] = defaults.WARM_BOUND_PUSH
                for name, fn in (("hess_lag", "hess_l"), ("jac_g", "jac_g"), ("grad_f", "grad_f")):
                    opts[name] = self.solver.get_function(f"nlp_{fn}")
                self._warm = ca.nlpsol("shaped_timing_warm", "ipopt", self._problem, opts)
            return self._warm

    @property
    def warm_ready(self) -> bool:
        return self._warm is not None

    @property
    def memory_estimate(self) -> float:
        """The bytes this NLP holds with its warm variant [B], which is counted before it is
        built (it shares the derivative functions and has its own objective and rows):
        SHAPE_TIMING_BYTES_PER_INSTRUCTION times their instructions (bench/nlp_memory.py:
        0.98-1.10 x the resident memory that a build of 150-330 MB adds); a quick build's by
        its grid steps (its instructions are the unexpanded graph's, a few thousand)."""
        if not self.expanded:
            return (
                defaults.SHAPE_TIMING_QUICK_BYTES
                + defaults.SHAPE_TIMING_QUICK_BYTES_PER_STEP * self.n_steps
            )
        own = ("nlp_f", "nlp_g")
        count = sum(
            self.solver.get_function(name).n_instructions() * (2 if name in own else 1)
            for name in (*own, "nlp_grad_f", "nlp_jac_g", "nlp_hess_l")
        )
        return defaults.SHAPE_TIMING_BYTES_PER_INSTRUCTION * count

    def worst_violation(self, x, par, lbg, ubg) -> Violation | None:
        """The row furthest outside its bounds at x, named by block and sample (or step)."""
        g = np.asarray(self.g_fn(x, par)).ravel()
        viol = np.maximum(lbg - g, 0.0) + np.maximum(g - ubg, 0.0)
        if viol.size == 0 or viol.max() <= defaults.SOLVE_FEASIBILITY_TOL:
            return None

        def labeller(name):
            per = {"pose": 6, "velocity": self.nj, "acceleration": self.nj, "jerk": self.nj}
            what = "step" if name in per and name != "pose" else "sample"
            per = per.get(name, 1)
            return lambda row: f"{what} {row // per}"

        return worst_row(viol, [(name, size, labeller(name)) for name, size in self.blocks])

    def bounds(self, n_end: int, big_s: float, lim: Limits):
        """lbx, ubx, lbg, ubg with the input at S from step n_end on."""
        lo_s = np.zeros(self.n_steps - 1)
        lo_s[n_end - 1 :] = big_s
        lbx = np.concatenate([lo_s, np.tile(lim.position_lower, self.n_shaped)])
        ubx = np.concatenate(
            [np.full(self.n_steps - 1, big_s), np.tile(lim.position_upper, self.n_shaped)]
        )
        sizes = dict(self.blocks)
        limited = sizes["velocity"] + sizes["jerk"] + sizes["acceleration"]
        lbg = np.concatenate([np.zeros(sizes["pose"]), -np.ones(limited), np.zeros(self.n_steps)])
        ubg = np.concatenate(
            [np.zeros(sizes["pose"]), np.ones(limited), np.full(self.n_steps, np.inf)]
        )
        return lbx, ubx, lbg, ubg


def _key(
    robot: Robot, n_segments: int, n_steps: int, trans_steps, rot_steps, accel, expand=True
) -> tuple:
    """The cache key of the NLP of this structure (with the acceleration rows or not, its
    functions expanded or not)."""
    return cache.key(robot, n_segments, n_steps, trans_steps, rot_steps, accel, expand)


def built(
    robot: Robot,
    n_segments: int,
    n_steps: int,
    trans_steps,
    rot_steps,
    accel: bool = False,
    rt: Runtime | None = None,
    expand: bool = True,
) -> _Built:
    """The NLP of this structure (``accel``: with acceleration rows; ``expand``: see _Built),
    built on first use in ``rt``'s cache (default: this process's runtime;
    SHAPE_TIMING_CACHE_SIZE of them, the least recently used evicted)."""
    rt = rt or runtime.default()
    args = (robot, n_segments, n_steps, trans_steps, rot_steps, accel, expand)
    return rt.timings.get(_key(*args), lambda: _Built(*args))[0]


def _usable(args: tuple, rt: Runtime) -> _Built:
    """The expanded NLP of structure ``args`` if it is built, else the quick build (built now
    if need be: 0.26-0.57 s, bench/nlp_memory.py)."""
    if _key(*args) in rt.timings:
        return built(*args, rt=rt)
    return built(*args, rt=rt, expand=False)


def _expanded(args: tuple, rt: Runtime) -> None:
    """Build the expanded NLP of structure ``args`` and its warm variant (for the requests
    after one that solved the quick build); the quick build then gives up its cache place."""
    built(*args, rt=rt).build_warm()
    rt.timings.discard(_key(*args, False))


def structure(traj: SplineTrajectory, trans, rot, half_period: float, stretch: float):
    """(n_end, n_steps, h, translation taps, yaw taps) of the NLP for one re-timing."""
    h = grid_step(half_period)
    n_end = math.ceil(stretch * traj.duration / h)
    mult = defaults.SHAPE_TIMING_STEP_MULTIPLE
    return n_end, mult * math.ceil(n_end / mult), h, taps(trans, h), taps(rot, h)


def _key_args(
    robot: Robot, traj: SplineTrajectory, trans, rot, half_period, stretch, lim: Limits
) -> tuple:
    _, n_steps, _, (c_steps, _), (r_steps, _) = structure(traj, trans, rot, half_period, stretch)
    accel = bool(np.isfinite(lim.accel).any())
    return robot, traj.n_segments, n_steps, c_steps, r_steps, accel


def is_built(
    robot: Robot, traj: SplineTrajectory, trans, rot, half_period, stretch, lim, rt: Runtime
) -> bool:
    """Whether :func:`fastest` with these arguments would find its NLP built already (the
    expanded build or the quick one)."""
    args = _key_args(robot, traj, trans, rot, half_period, stretch, lim)
    return any(_key(*args, expand) in rt.timings for expand in (True, False))


def build_in_background(
    robot: Robot, traj: SplineTrajectory, trans, rot, half_period, stretch, lim, rt: Runtime
) -> None:
    """Start building the NLP that :func:`fastest` with these arguments needs, for a later
    request (a request without the time for a build goes on without it)."""
    args = _key_args(robot, traj, trans, rot, half_period, stretch, lim)
    rt.in_background(lambda: built(*args, rt=rt))


def _path_numeric(robot: Robot, traj: SplineTrajectory, s: np.ndarray) -> np.ndarray:
    """(m, 4) container position [m] and unwrapped yaw [rad] at the NLP clock s (m,) [s]."""
    kin = robot.fk(traj.evaluate(np.clip(s, 0.0, traj.duration))[0])
    return np.hstack([kin.container_position, np.unwrap(kin.yaw)[:, None]])


class _Problem:
    """One re-timing problem: the built NLP, its parameters, and a guess from any input."""

    def __init__(self, robot, traj, trans, rot, lim, half_period, stretch, rt=None):
        self.robot, self.traj, self.lim = robot, traj, lim
        self.n_end, _, self.h, (_, c_weights), (_, r_weights) = structure(
            traj, trans, rot, half_period, stretch
        )
        self.trans, self.rot = trans, rot
        self.q0, self.qf = traj.positions[0], traj.positions[-1]
        self.args = _key_args(robot, traj, trans, rot, half_period, stretch, lim)
        self.nlp = _usable(self.args, rt or runtime.default())
        yaw = _path_numeric(robot, traj, np.linspace(0.0, traj.duration, 200))[:, 3]
        self.par = np.concatenate(
            [
                spline_parameters(traj),
                c_weights,
                r_weights,
                self.q0,
                self.qf,
                lim.velocity,
                lim.jerk,
                lim.accel,
                [traj.duration, self.h, yaw[0], yaw[-1] - yaw[0]],
            ]
        )

    def shaped_ik(self, clock: np.ndarray) -> np.ndarray:
        """IK (n_shaped, n_joints) of the shaped path of an input clock (n_steps + 1,)."""
        path = _path_numeric(self.robot, self.traj, clock)
        n = self.nlp.n_shaped

        def at_rest(x):  # each shaper's output, at rest to the NLP's n_shaped samples
            return np.concatenate([x, np.repeat(x[-1:], max(n - x.shape[0], 0), axis=0)])[:n]

        x = at_rest(shaping.shape(path[:, :3], self.h, self.trans))
        y = at_rest(shaping.shape(path[:, 3], self.h, self.rot))
        return self.robot.ik_path(x, y, reference=self.q0)

    def solve(self, n_end: int, clock: np.ndarray, deadline: float, cancel=None, warm=None):
        """One IPOPT run with the input at S from step n_end, from the input ``clock``, or
        from ``warm``, a nearby plan's ShapedTiming.solution (its clock scaled to this NLP
        motion's duration, its configurations re-projected onto this path, its multipliers as
        they were)."""
        nlp = self.nlp
        lbx, ubx, lbg, ubg = nlp.bounds(n_end, self.traj.duration, self.lim)
        with nlp.lock:
            if warm is None:
                solver = nlp.solver
                x0 = np.concatenate([clock[1:-1], self.shaped_ik(clock).ravel()])
                start = {"x0": np.clip(x0, lbx, ubx)}
            else:
                solver = nlp.build_warm()
                x0, lam_g, lam_x = warm
                x0 = x0.copy()
                x0[: nlp.n_steps - 1] *= self.traj.duration / max(x0[nlp.n_steps - 2], 1e-9)
                # the configurations re-projected onto this path at the scaled clock: the
                # nearby plan's own are off this goal's path (bench: max 47 -> 24 iterations)
                clock = np.concatenate([[0.0], x0[: nlp.n_steps - 1], [self.traj.duration]])
                x0[nlp.n_steps - 1 :] = self.shaped_ik(clock).ravel()
                start = {"x0": np.clip(x0, lbx, ubx), "lam_g0": lam_g, "lam_x0": lam_x}
            nlp.stop.deadline, nlp.stop.cancel = deadline, cancel
            t0 = time.perf_counter()
            res = run_ipopt(solver, p=self.par, lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg, **start)
            elapsed = time.perf_counter() - t0
            st = solver.stats()
        x = np.asarray(res["x"]).ravel()
        solution = (x, *(np.asarray(res[k]).ravel() for k in ("lam_g", "lam_x")))
        status = IPOPT_STATUS.get(st.get("return_status", ""), SolveStatus.FAILED)
        clock = np.concatenate([[0.0], x[: nlp.n_steps - 1], [self.traj.duration]])
        q = x[nlp.n_steps - 1 :].reshape(nlp.n_shaped, nlp.nj)
        worst = nlp.worst_violation(x, self.par, lbg, ubg)
        return status, int(st.get("iter_count", 0)), elapsed, clock, q, worst, solution

    def uniform(self, n_end: int) -> np.ndarray:
        """The NLP's clock slowed uniformly to end at step n_end."""
        k = np.arange(self.nlp.n_steps + 1)
        return self.traj.duration * np.minimum(k / n_end, 1.0)

    def timing(self, status, iterations, solve_time, clock, q, worst, solution) -> ShapedTiming:
        """The ShapedTiming of a solve: its control points ending at the last one that moves,
        the ones after it set to the goal."""
        ctrl = _trimmed(
            np.vstack([np.repeat(self.q0[None], REST, 0), q, np.repeat(self.qf[None], REST, 0)]),
            self.h,
            self.lim,
        )
        return ShapedTiming(self.h, clock, ctrl, status, iterations, solve_time, worst, solution)


def _within_rates(ctrl: np.ndarray, h: float, lim: Limits) -> bool:
    """Whether the cubic B-spline on control points ctrl (m, n_joints) with step h [s] holds the
    velocity, acceleration and jerk limits (its first, second and third differences / h^k)."""
    slack = 1.0 + 0.5 * defaults.LIMIT_TOL
    return all(
        np.all(np.abs(np.diff(ctrl, k, axis=0)) <= bound * h**k * slack)
        for k, bound in ((1, lim.velocity), (2, lim.accel), (3, lim.jerk))
    )


def _trimmed(ctrl: np.ndarray, h: float, lim: Limits) -> np.ndarray:
    """Control points (m, n_joints) cut REST points after the last one that is more than
    POSITION_TOL from the goal, those set to the goal exactly. Setting them moves each by up to
    POSITION_TOL, which changes a third difference by up to 8 POSITION_TOL / h^3: 1.3 rad/s^3 on
    a 0.018 s grid, where the NLP's jerk rows hold a joint at its limit (measured: random scenes
    20 and 23 of bench/scenes.py at 1.0006 x its jerk limit, refused by the dense check). So the
    cut moves later, where the points lie nearer the goal, until the limits hold; at the latest,
    the NLP's own control points are kept."""
    goal = ctrl[-1]
    moving = np.flatnonzero(np.abs(ctrl - goal).max(axis=1) > defaults.POSITION_TOL)
    for last in range(moving[-1], ctrl.shape[0] - REST):
        out = ctrl[: last + REST + 1].copy()
        out[last + 1 :] = goal
        if _within_rates(out[max(last - 3, 0) :], h, lim):
            return out
    return ctrl


def fastest(
    robot: Robot,
    traj: SplineTrajectory,
    trans,
    rot,
    lim: Limits,
    half_period: float,
    stretch: float,
    deadline: float = math.inf,
    rt: Runtime | None = None,
    cancel: Cancel | None = None,
    warm: tuple | None = None,
) -> ShapedTiming:
    """The re-timing of ``traj``'s path whose shaped motion ends first within ``stretch`` x its
    duration (see the module's docstring); its status says whether IPOPT solved it.
    IPOPT starts from the uniform slow-down, or from ``warm``, the primal-dual solution of a
    nearby plan's re-timing of the same structure (planner.library).

    trans, rot: the translation and yaw shapers (planner.shaping); half_period: half the damped
    period of the mode [s]; stretch: a uniform slow-down that holds every limit after shaping;
    deadline: a time.perf_counter() value at which IPOPT stops (status TIME_LIMIT); rt: the
    runtime whose cache holds the NLP (default: this process's); cancel: a flag that stops
    IPOPT too (planner.cancel)."""
    prob = _Problem(robot, traj, trans, rot, lim, half_period, stretch, rt)
    if warm is not None and warm[0].size != prob.nlp.n_x:
        warm = None  # another structure: a cold start
    timing = prob.timing(*prob.solve(prob.n_end, prob.uniform(prob.n_end), deadline, cancel, warm))
    rt = rt or runtime.default()
    # for the near repeats of this plan, off the request's time, begun after its solve (begun
    # before it, the first reference plan took 2 s more in-process)
    if not prob.nlp.expanded:
        rt.in_background(partial(_expanded, prob.args, rt))
    elif not prob.nlp.warm_ready:
        rt.in_background(prob.nlp.build_warm)
    return timing
