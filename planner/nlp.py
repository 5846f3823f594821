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
  for every robot capsule and every obstacle;
- ``floor``: every distinct moving capsule end above the floor plane at the samples;
- with ``Shape.sway`` (method "nlp"): ``pivot`` (the lifted pivot velocity J(q) q' at each sample),
  ``sway`` (the container's linearised pendulum, one exact step per sample interval) and
  ``residual`` (its end state within the tolerance); see :meth:`BuiltNLP._sway_rows`;
- with ``Shape.sway_tilt`` (method "nlp" with a tilt): ``follow`` (the container axis within
  TILT_FOLLOW_DEG of the pendulum at each sample, :meth:`BuiltNLP._follow_rows`), the ``tilt``
  rows then only bounding the tilt by TILT_COMPENSATION_MAX_DEG.

The NLP is built once per :class:`Shape` with every number as a parameter or a bound, and cached,
with every IPOPT variant it runs (from a guess or warm from a primal-dual solution, with the
approximate or the exact Hessian); a cache hit never calls ``casadi.nlpsol``.
"""

from __future__ import annotations

import math
import threading
import time
from dataclasses import dataclass, field, replace
from enum import Enum

import casadi as ca
import numpy as np

from planner import cache, defaults, runtime
from planner.cancel import Cancel
from planner.defaults import GRAVITY
from planner.geometry import Capsule, segment_distance_casadi
from planner.runtime import Runtime
from planner.spline import SplineTrajectory, made_consistent, uniform_stretch
from robots.base import ContainerGeometry, Robot


@dataclass(frozen=True)
class Shape:
    """What fixes the NLP's structure; everything else is a parameter."""

    robot: str
    n_segments: int
    n_obstacles: int
    samples_per_segment: int = defaults.SAMPLES_PER_SEGMENT
    velocity_pieces: int = defaults.VELOCITY_PIECES
    checked_capsules: tuple[str, ...] | None = None  # robot capsules kept clear; None: all
    sway: bool = False  # method "nlp": the container's linearised pendulum inside the NLP
    # ... and that many more pendulums, detuned to the frequency band's ends (SwayModel.band),
    # whose end states must be near rest too: robustness to frequency error (issue 23)
    sway_band: int = 0
    # ... and the container's axis follows that pendulum at the samples (tilting compensation,
    # seed 001 sec. 3.2, planned with the motion: the "follow" block), instead of upright
    sway_tilt: bool = False
    # the Lagrangian Hessian IPOPT steps with holds the clearance rows' second derivatives
    # (exact Newton steps); without them it is an approximation, see BuiltNLP._hessian
    clearance_curvature: bool = False


@dataclass(frozen=True)
class Limits:
    """Joint limits (n_joints,) [rad, rad/s, rad/s^3, rad/s^2 (inf: none)], clearance margin
    [m], tilt [rad]."""

    position_lower: np.ndarray
    position_upper: np.ndarray
    velocity: np.ndarray
    jerk: np.ndarray
    clearance_margin: float = defaults.CLEARANCE_MARGIN
    tilt_tolerance: float = math.radians(defaults.TILT_TOLERANCE_DEG)
    acceleration: np.ndarray | None = None  # None: no limit

    @property
    def accel(self) -> np.ndarray:
        """(n_joints,) [rad/s^2], inf where there is no limit."""
        return (
            np.full(self.velocity.shape, np.inf) if self.acceleration is None else self.acceleration
        )

    @classmethod
    def of(cls, robot: Robot, velocity_scale: float = 1.0, **kw) -> Limits:
        return cls(
            robot.position_lower,
            robot.position_upper,
            robot.velocity_limits * velocity_scale,
            robot.jerk_limits,
            acceleration=robot.acceleration_limits,
            **kw,
        )


@dataclass(frozen=True)
class Problem:
    """One planning problem: q_start, q_goal (n_joints,) [rad] at rest; obstacles; limits;
    the floor height [m]; the carried container (its capsule's radius and length are
    parameters)."""

    q_start: np.ndarray
    q_goal: np.ndarray
    obstacles: tuple[Capsule, ...]
    limits: Limits
    accel_weight: float = defaults.ACCEL_WEIGHT
    floor: float = defaults.FLOOR_Z  # [m] no capsule may go below this plane; -inf: no floor
    sway: SwayModel | None = None  # required by a Shape with sway
    container: ContainerGeometry = field(default_factory=ContainerGeometry)


@dataclass(frozen=True)
class SwayModel:
    """The container's pendulum for method "nlp" (a Shape with ``sway``).

    omega [rad/s], damping_ratio [-], length [m] of the pendulum; residual: largest sway the
    model may leave after the motion [rad]; peak: bound on each horizontal sway component at the
    samples in transit [rad] (inf: none); offset: (4,) added to the model's end state
    [u_x, w_x, u_y, w_y] [m, m/s] before the residual row (the simulated minus the modelled end
    state of a previous solve: a defect correction for what the linear model leaves out).
    """

    omega: float
    damping_ratio: float
    length: float
    residual: float
    peak: float = math.inf
    offset: np.ndarray = field(default_factory=lambda: np.zeros(4))
    # frequencies [rad/s] of the detuned pendulums of a Shape with sway_band (the band's ends)
    # and the largest sway [rad] each may leave after the motion (linear model, no correction)
    band: tuple[float, ...] = ()
    band_residual: float = math.inf
    band_offset: tuple[np.ndarray, ...] = ()  # (4,) each: their defect corrections, as offset
    # a Shape with sway_tilt: (n_samples, 2) [m] added to the bob's offset (u_x, u_y) at each
    # sample in the follow rows (the simulated minus the modelled, as offset); None: zeros
    follow_offset: np.ndarray | None = None


class SolveStatus(Enum):
    SOLVED = "solved"
    ACCEPTABLE = "acceptable"
    INFEASIBLE = "infeasible"
    MAX_ITERATIONS = "max_iterations"
    TIME_LIMIT = "time_limit"
    FAILED = "failed"


IPOPT_STATUS = {
    "User_Requested_Stop": SolveStatus.TIME_LIMIT,  # DeadlineCallback: past the deadline
    "Solve_Succeeded": SolveStatus.SOLVED,
    "Solved_To_Acceptable_Level": SolveStatus.ACCEPTABLE,
    "Infeasible_Problem_Detected": SolveStatus.INFEASIBLE,
    "Maximum_Iterations_Exceeded": SolveStatus.MAX_ITERATIONS,
    "Maximum_WallTime_Exceeded": SolveStatus.TIME_LIMIT,
    "Maximum_CpuTime_Exceeded": SolveStatus.TIME_LIMIT,
}


IPOPT_LOCK = threading.Lock()
"""One IPOPT solve at a time in a process: MUMPS, its linear solver, is not thread-safe
(coin-or/Ipopt#733). A plan's guesses are solved in processes for it (planner.workers); within
a process, the re-timing NLP runs on a thread beside the fixed point, and a server with
SLOSH_WORKERS above 1 plans in threads, whose solves this lock takes in turn."""


def run_ipopt(solver: ca.Function, **args) -> dict:
    """``solver(**args)`` under IPOPT_LOCK: every IPOPT solve of the planner goes through here."""
    with IPOPT_LOCK:
        return solver(**args)


class DeadlineCallback(ca.Callback):
    """IPOPT's iteration callback: asks it to stop at its next iteration once ``deadline``
    (time.perf_counter) has passed, ``cancel`` (planner.cancel.Cancel) is set or ``iterations``
    iterations are done, so a request's deadline, or its end, also bounds the solve under way,
    and a solve can be given a budget that does not depend on the machine's load. Set by
    BuiltNLP.solve under the NLP's lock."""

    def __init__(self, n_x: int, n_g: int, n_p: int):
        ca.Callback.__init__(self)
        self._sizes = {"x": n_x, "lam_x": n_x, "g": n_g, "lam_g": n_g, "lam_p": n_p, "f": 1}
        self.deadline = math.inf
        self.cancel: Cancel | None = None
        self.iterations = math.inf
        self.calls = 0
        self.construct("deadline", {})

    def arm(self, deadline: float, cancel: Cancel | None, iterations: float) -> None:
        """Bound the next solve (and its exact-Hessian finish): its end time, its cancel flag,
        its iterations in all."""
        self.deadline, self.cancel, self.iterations, self.calls = deadline, cancel, iterations, 0

    def get_n_in(self):
        return ca.nlpsol_n_out()

    def get_n_out(self):
        return 1

    def get_name_in(self, i):
        return ca.nlpsol_out(i)

    def get_name_out(self, i):
        return "stop"

    def get_sparsity_in(self, i):
        return ca.Sparsity.dense(self._sizes[ca.nlpsol_out(i)], 1)

    def eval(self, arg):
        self.calls += 1
        late = time.perf_counter() > self.deadline or self.calls > self.iterations
        return [1 if late or (self.cancel is not None and self.cancel.is_set()) else 0]


@dataclass(frozen=True)
class Violation:
    """The worst violated constraint row: block name, its label (segment/knot/...), amount."""

    block: str
    label: str
    amount: float


def ipopt_options(max_iter: int, **extra) -> dict:
    """The IPOPT options every NLP of the planner shares (silent, the planner's tolerance, the
    longest deadline as a backstop wall-time cap; a solve's own deadline stops it through
    DeadlineCallback), with ``extra`` added."""
    return {
        "print_time": False,
        "ipopt.print_level": 0,
        "ipopt.sb": "yes",
        "ipopt.max_iter": max_iter,
        "ipopt.tol": defaults.IPOPT_TOL,
        "ipopt.max_wall_time": defaults.MAX_DEADLINE,
        **extra,
    }


def worst_row(viol: np.ndarray, blocks) -> Violation:
    """The constraint row furthest outside its bounds, named. viol: (n_g,) how far each row is
    outside [lbg, ubg] (0 inside); blocks: (name, size, label) in row order, label(i) naming
    row i of its block."""
    row = int(np.argmax(viol))
    amount = float(viol[row])
    for name, size, label in blocks:
        if row < size:
            return Violation(name, label(row), amount)
        row -= size
    raise AssertionError("row outside every block")


@dataclass(frozen=True)
class Layout:
    """The decision vector, declared once: its named parts in order, each (name, size, scale):
    IPOPT solves for x / scale, so that every part is of order one."""

    parts: tuple[tuple[str, int, float], ...]

    def slice(self, name: str) -> slice:
        start = 0
        for part, size, _ in self.parts:
            if part == name:
                return slice(start, start + size)
            start += size
        raise KeyError(name)

    @property
    def size(self) -> int:
        return sum(size for _, size, _ in self.parts)

    @property
    def scale(self) -> np.ndarray:
        return np.concatenate([np.full(size, sc, dtype=float) for _, size, sc in self.parts])

    def join(self, values: dict) -> np.ndarray:
        """One vector from each part's values (arrays of its size, or a scalar for all)."""
        return np.concatenate(
            [np.broadcast_to(np.asarray(values[p], dtype=float), (n,)) for p, n, _ in self.parts]
        )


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
    eval_time: float = 0.0  # [s] of solve_time in CasADi's functions (f, g, their derivatives,
    # the Hessian); the rest is IPOPT's own (linear algebra, line search)
    build_time: float = 0.0  # [s] spent building this NLP for this solve (0 on a cache hit)
    salvaged: bool = False  # an unconverged iterate made consistent (BuiltNLP.salvaged)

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
    x: np.ndarray = field(repr=False)  # the scaled decision vector
    lam_g: np.ndarray = field(repr=False)
    lam_x: np.ndarray = field(repr=False)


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
# method "nlp": the pendulum states [u_x, w_x, u_y, w_y] in units of [0.1 L m, 1 m/s, ...]
SWAY_SCALE = np.array([0.1, 1.0, 0.1, 1.0])
# the follow rows' squared sine of the angle off the axis, in units of sin(1 deg)^2
FOLLOW_ROW_SCALE = 1.0 / math.sin(math.radians(1.0)) ** 2


BLOCKS = (
    "continuity",
    "velocity",
    "position",
    "sample",
    "tilt",
    "floor",
    "clearance",
    "pivot",
    "sway",
    "residual",
    "follow",
)  # the constraint blocks, in the order of g


@dataclass(frozen=True)
class _Symbols:
    """The NLP's decision variables as IPOPT sees them (scaled: h_s (n,), p_s, v_s, a_s
    (nj, n - 1), j_s (nj, n)), the durations h [s] and jerks [rad/s^3] in SI units, the
    spline's knot states P, V, A (nj, n + 1) [rad, rad/s, rad/s^2] with the start and the goal,
    and the problem's parameters."""

    h_s: ca.SX
    p_s: ca.SX
    v_s: ca.SX
    a_s: ca.SX
    j_s: ca.SX
    h: ca.SX
    jerk: ca.SX
    P: ca.SX
    V: ca.SX
    A: ca.SX
    q0: ca.SX
    qf: ca.SX
    obs: ca.SX  # (7, n_obstacles): a, b [m], radius [m]
    w_a: ca.SX  # the acceleration weight of the objective
    c_radius: ca.SX  # [m]
    c_half: ca.SX  # [m]

    @staticmethod
    def of(nj: int, n: int, n_obstacles: int) -> _Symbols:
        sc = VARIABLE_SCALE
        h_s, p_s = ca.SX.sym("h", n), ca.SX.sym("P", nj, n - 1)
        v_s, a_s = ca.SX.sym("V", nj, n - 1), ca.SX.sym("A", nj, n - 1)
        j_s = ca.SX.sym("J", nj, n)
        q0, qf = ca.SX.sym("q_start", nj), ca.SX.sym("q_goal", nj)
        zeros = ca.SX.zeros(nj, 1)
        return _Symbols(
            h_s,
            p_s,
            v_s,
            a_s,
            j_s,
            h=sc["h"] * h_s,
            jerk=sc["J"] * j_s,
            P=ca.horzcat(q0, sc["P"] * p_s, qf),
            V=ca.horzcat(zeros, sc["V"] * v_s, zeros),
            A=ca.horzcat(zeros, sc["A"] * a_s, zeros),
            q0=q0,
            qf=qf,
            obs=ca.SX.sym("obstacles", 7, n_obstacles),
            w_a=ca.SX.sym("w_a"),
            c_radius=ca.SX.sym("container_radius"),
            c_half=ca.SX.sym("container_half_segment"),
        )

    def segment(self, i: int) -> tuple:
        """(duration, q, q', q'', jerk) of segment i, at its start."""
        return self.h[i], self.P[:, i], self.V[:, i], self.A[:, i], self.jerk[:, i]


@dataclass
class _Samples:
    """The lifted configurations (nj,) of the collision and tilt samples and their labels;
    for method "nlp" their lifted pivot velocities (3,) and the pendulum's grid."""

    configs: list = field(default_factory=list)
    labels: list = field(default_factory=list)
    velocities: list = field(default_factory=list)
    pivot: list = field(default_factory=list)  # ((variable, expression), step [s], label)
    axes: list = field(default_factory=list)  # the container axis (3,) at each sample


class BuiltNLP:
    """An IPOPT solver for one :class:`Shape`; call :meth:`solve` with a :class:`Problem`.

    Built once per shape, one method per block of constraint rows (``_continuity_rows`` to
    ``_sway_rows``), every number a parameter."""

    def __init__(self, robot: Robot, shape: Shape):
        t0 = time.perf_counter()
        self.robot, self.shape = robot, shape
        self.n, self.nj = shape.n_segments, robot.n_joints
        v = _Symbols.of(self.nj, self.n, shape.n_obstacles)
        blocks = {k: _Block(k) for k in BLOCKS}
        self._continuity_rows(v, blocks["continuity"])
        self._velocity_rows(v, blocks["velocity"])
        self._position_rows(v, blocks["position"])
        samples = self._sample_rows(v, blocks)
        configs = [v.q0, *samples.configs, v.qf]
        caps = [robot.capsules_casadi(q, v.c_radius, v.c_half) for q in configs]
        self._floor_rows(samples, caps, blocks["floor"])
        self._clearance_rows(v, samples, caps, blocks["clearance"])
        self._assemble(v, samples, blocks)
        self._stop = DeadlineCallback(self.n_x, self.n_g, self.n_p)
        self._opts = {**self._options(), "iteration_callback": self._stop}
        self._build_variants()
        self._lock = threading.Lock()
        self.build_time = time.perf_counter() - t0

    # --- the objective and one method per block of rows --------------------------------------
    def _objective(self, v: _Symbols):
        """The total time plus w_a times the integral of the squared acceleration (exact for
        the cubic pieces)."""
        objective = ca.sum1(v.h)
        for i in range(self.n):
            hi, _, _, a, j = v.segment(i)
            objective += v.w_a * ca.sum1(a**2 * hi + a * j * hi**2 + j**2 * hi**3 / 3)
        return objective

    def _continuity_rows(self, v: _Symbols, block: _Block) -> None:
        """The position, velocity and acceleration at each segment's end equal the next knot's."""
        names = self.robot.joint_names
        for i in range(self.n):
            hi, p, vel, a, j = v.segment(i)
            ends = (
                p + vel * hi + a * hi**2 / 2 + j * hi**3 / 6 - v.P[:, i + 1],
                vel + a * hi + j * hi**2 / 2 - v.V[:, i + 1],
                a + j * hi - v.A[:, i + 1],
            )
            for what, e in zip(("q", "q'", "q''"), ends, strict=True):
                for jj in range(self.nj):
                    self._add(block, e[jj], f"segment {i} {what} {names[jj]}", "eq")

    def _velocity_rows(self, v: _Symbols, block: _Block) -> None:
        """The velocity limits on the Bernstein control points of each of the
        ``velocity_pieces`` pieces of a segment's quadratic velocity (sound: the curve lies in
        their hull)."""
        names, pieces = self.robot.joint_names, self.shape.velocity_pieces
        for i in range(self.n):
            hi, _, vel, a, j = v.segment(i)
            for k in range(pieces):
                ta, tb = hi * k / pieces, hi * (k + 1) / pieces
                va = vel + a * ta + j * ta**2 / 2
                aa = a + j * ta
                ctrl = [va + aa * (tb - ta) / 2] + ([va] if k > 0 else [])
                for c in ctrl:
                    for jj in range(self.nj):
                        self._add(block, c[jj], f"segment {i} {names[jj]}", ("vel", jj))

    def _position_rows(self, v: _Symbols, block: _Block) -> None:
        """The position limits on the inner Bernstein control points of each cubic."""
        names = self.robot.joint_names
        for i in range(self.n):
            hi, p, vel, a, _ = v.segment(i)
            b1 = p + vel * hi / 3
            b2 = p + 2 * vel * hi / 3 + a * hi**2 / 6
            for c in (b1, b2):
                for jj in range(self.nj):
                    self._add(block, c[jj], f"segment {i} {names[jj]}", ("pos", jj))

    def _sample_rows(self, v: _Symbols, blocks: dict[str, _Block]) -> _Samples:
        """Blocks "sample", "tilt" and "pivot": ``samples_per_segment`` samples a segment for
        the tilt and the clearance, on lifted configurations q_s (decision variables tied to
        the spline by the "sample" block): the FK-heavy rows then depend on a few variables
        each, which keeps the Lagrangian Hessian small and cheap. Method "nlp" lifts the
        pivot's velocity J(q) q' at each sample too."""
        names, m, nj = self.robot.joint_names, self.shape.samples_per_segment, self.nj
        out = _Samples()
        for i in range(self.n):
            hi, p, vel, a, j = v.segment(i)
            for s in range(1, m + 1):
                if i == self.n - 1 and s == m:
                    continue  # the goal itself is fixed and checked before solving
                tau = hi * s / m
                q = ca.SX.sym(f"q_{i}_{s}", nj)
                out.configs.append(q)
                label = f"segment {i} sample {s}/{m}"
                tied = p + vel * tau + a * tau**2 / 2 + j * tau**3 / 6 - q
                for jj in range(nj):
                    self._add(blocks["sample"], tied[jj], f"{label} {names[jj]}", "eq")
                frames, rot = self.robot.fk_casadi()(q)
                tilt_kind = "tilt_max" if self.shape.sway_tilt else "tilt"
                self._add(blocks["tilt"], rot[2, 2], label, tilt_kind)
                out.axes.append(rot[:, 2])
                out.labels.append(label)
                if self.shape.sway:  # the pivot's velocity J(q) q' at the sample, lifted
                    qd = vel + a * tau + j * tau**2 / 2
                    pv = ca.SX.sym(f"pivot velocity {label}", 3)
                    out.velocities.append(pv)
                    expr = ca.jtimes(frames[:, -1], q, qd)
                    for c in range(3):
                        self._add(blocks["pivot"], pv[c] - expr[c], f"{label} v_{'xyz'[c]}", "eq")
                    out.pivot.append(((pv, expr), hi / m, label))
        return out

    def _checked(self) -> list[int]:
        """The indices of the capsules kept clear (``Shape.checked_capsules``)."""
        only = self.shape.checked_capsules
        return [
            k for k, name in enumerate(self.robot.capsule_names) if only is None or name in only
        ]

    def _floor_rows(self, samples: _Samples, caps: list, block: _Block) -> None:
        """Every capsule end that moves stays above the floor at every sample: one row per
        distinct end (links share their joint ends), with the largest radius at that end."""
        robot = self.robot
        for s, label in enumerate(samples.labels):
            ends: list[list] = []
            for k in self._checked():
                a_, b_, cr = caps[s + 1][k]
                for e_idx, (end, z) in enumerate((("a", a_[2]), ("b", b_[2]))):
                    if not (robot.floor_ends[k, e_idx] and ca.depends_on(z, samples.configs[s])):
                        continue
                    same = next((e for e in ends if ca.is_equal(e[0], z)), None)
                    if same is None:
                        ends.append([z, cr, f"{label} {robot.capsule_names[k]} end {end}"])
                    elif cr > same[1]:
                        same[1:] = [cr, f"{label} {robot.capsule_names[k]} end {end}"]
            for z, cr, name in ends:
                self._add(block, z - cr, name, "floor")

    def _clearance_rows(self, v: _Symbols, samples: _Samples, caps: list, block: _Block) -> None:
        """The clearance over every interval between consecutive samples (start and goal
        included): the capsule swept between two samples lies within half the larger endpoint
        travel of the capsule through the midpoints (exact for a linear sweep), so a thin
        obstacle cannot slip between samples."""
        names, labels, obs = self.robot.capsule_names, samples.labels, v.obs
        for s in range(len(caps) - 1):
            label = f"interval {s} ({'start' if s == 0 else labels[s - 1]} -> "
            label += f"{'goal' if s == len(caps) - 2 else labels[s]})"
            for k in self._checked():
                (a0, b0, cr), (a1, b1, _) = caps[s][k], caps[s + 1][k]
                sweep = 0.5 * ca.sqrt(ca.sumsqr(a1 - a0) + ca.sumsqr(b1 - b0) + 1e-12)
                for o in range(self.shape.n_obstacles):
                    d = segment_distance_casadi(
                        (a0 + a1) / 2, (b0 + b1) / 2, obs[0:3, o], obs[3:6, o]
                    )
                    name = f"{label} {names[k]} vs obstacle {o}"
                    self._add(block, d - cr - obs[6, o] - sweep, name, "clear")

    def _assemble(self, v: _Symbols, samples: _Samples, blocks: dict[str, _Block]) -> None:
        """The pendulum's blocks (method "nlp"), then x, p, f, g and the decision layout."""
        shape, n, nj, sc = self.shape, self.n, self.nj, VARIABLE_SCALE
        lifted = samples.configs
        self._n_follow_par = 8 + 5 * shape.sway_band + (1 if shape.sway_band else 0)
        follow = 2 * len(lifted) if shape.sway_tilt else 0  # the follow rows' corrections
        self._n_sway_par = self._n_follow_par + follow
        sway_par = ca.SX.sym("sway", self._n_sway_par)
        x_main = ca.vertcat(
            v.h_s, ca.vec(v.p_s), ca.vec(v.v_s), ca.vec(v.a_s), ca.vec(v.j_s), *lifted
        )
        sway_vars, pivot_vel = [], ca.vertcat(*samples.velocities)
        if shape.sway:
            rest = ca.SX.zeros(3)
            goal = ((rest, rest), v.h[n - 1] / shape.samples_per_segment, "goal")  # at rest
            sway_vars, explicit, band_ends = self._sway_rows(
                [*samples.pivot, goal], blocks, sway_par
            )
            if shape.sway_tilt:
                self._follow_rows(samples, sway_vars, sway_par, blocks["follow"])
        self.blocks = [b for b in blocks.values() if b.rows]
        g = ca.vertcat(*[r for b in self.blocks for r in b.rows])
        self.n_samples = len(lifted)
        self.n_sway = 4 * len(sway_vars)
        self.n_pivot = pivot_vel.numel()
        x = ca.vertcat(x_main, pivot_vel, *sway_vars)
        size = nj * (n - 1)
        # the order of x above; the sway states are scaled by the pendulum length in their
        # rows (_sway_scale), not here
        self.layout = Layout(
            (
                ("h", n, sc["h"]),
                ("P", size, sc["P"]),
                ("V", size, sc["V"]),
                ("A", size, sc["A"]),
                ("J", nj * n, sc["J"]),
                ("samples", nj * len(lifted), 1.0),
                ("pivot", self.n_pivot, 1.0),
                ("sway", 4 * len(sway_vars), 1.0),
            )
        )
        assert self.layout.size == x.numel()
        self._scale = self.layout.scale
        par = ca.vertcat(v.q0, v.qf, ca.vec(v.obs), v.w_a, v.c_radius, v.c_half)
        if shape.sway:
            self._sway_fn = ca.Function("sway_states", [x_main, par, sway_par], explicit)
            par = ca.vertcat(par, sway_par)
            if shape.sway_band:
                self._band_fn = ca.Function("band_ends", [x, par], [ca.horzcat(*band_ends)])
        self.n_x, self.n_g, self.n_p = x.numel(), g.numel(), par.numel()
        self._g_fn = ca.Function("g", [x, par], [g])
        self._problem = {"x": x, "p": par, "f": self._objective(v), "g": g}

    # --- IPOPT --------------------------------------------------------------------------------
    def _options(self) -> dict:
        """IPOPT's options for this NLP (the caller adds its iteration callback)."""
        opts = ipopt_options(
            defaults.IPOPT_MAX_ITER,
            **{
                "ipopt.constr_viol_tol": defaults.SOLVE_FEASIBILITY_TOL,
                "ipopt.mu_strategy": "adaptive",
                # measured on the reference case: MUMPS's own scaling of the KKT matrix took
                # 45 % of its time, IPOPT's step is as good without it (the same iterates); the
                # residual check of each step is skipped too (MUMPS solves these systems to full
                # accuracy)
                "ipopt.mumps_scaling": 0,
                "ipopt.fast_step_computation": "yes",
            },
        )
        if not self.shape.sway:
            # IPOPT's barrier update never falls back to its monotone mode. Measured on the 14
            # two-post scenes of bench/scenes.py: 14 solved instead of 13, median plan 7.7
            # instead of 8.4 s, the 13 motions 2 % faster in all; the reference plan 0.63
            # instead of 0.93 s (its third guess 73 instead of 168 iterations, its first 67
            # instead of 62)
            opts["ipopt.adaptive_mu_globalization"] = "never-monotone-mode"
        else:
            # measured: 60-70 iterations from the plain solution instead of 70-130 on the
            # reference cases (the plain NLP lands on poorer local optima with it)
            opts["ipopt.alpha_for_y"] = "safer-min-dual-infeas"
        return opts

    @property
    def memory_estimate(self) -> float:
        """The bytes this NLP holds [B]: NLP_BYTES_PER_INSTRUCTION times the instructions of
        the functions of its IPOPT variants (bench/nlp_memory.py: 1.00-1.17 x the resident
        memory that a build of 100-280 MB adds, pa10, ur5 and panda, with and without the
        pendulum; half that of the 24 MB one, whose overhead it does not count)."""
        count = 0
        for solver in self._solvers.values():
            for name in ("nlp_f", "nlp_g", "nlp_grad_f", "nlp_jac_g", "nlp_hess_l"):
                count += solver.get_function(name).n_instructions()
        return defaults.NLP_BYTES_PER_INSTRUCTION * count

    def _build_variants(self) -> None:
        """Every variant IPOPT runs on this NLP, built here so that a cache hit never calls
        nlpsol; they share the derivative functions (each alone costs 0.2-0.7 s to build)."""
        self._solvers: dict[tuple[bool, bool], ca.Function] = {}
        shared = self._first_derivatives()
        for exact, hess in self._hessians().items():
            for warm in (False, True):
                self._build_solver(warm, exact, {"hess_lag": hess, **shared})
        self.solver = self._solvers[False, self.shape.clearance_curvature]

    def _blocks_rows(self):
        """(block, slice of g) of every block with rows, in the order of g."""
        start = 0
        for b in self.blocks:
            rows = slice(start, start + len(b.rows))
            start = rows.stop
            if rows.start < rows.stop:
                yield b, rows

    def _first_derivatives(self) -> dict[str, ca.Function]:
        """The constraints' Jacobian and the objective's gradient, as nlpsol's ``jac_g`` and
        ``grad_f`` take them. The Jacobian is stacked block by block: measured on method "nlp"
        with the band (10 segments, one post), 0.55 s against 2.6 s for CasADi's Jacobian of all
        rows at once, and 6 % fewer instructions."""
        x, p, f, g = (self._problem[k] for k in ("x", "p", "f", "g"))
        jac = ca.vertcat(*[ca.jacobian(g[rows], x) for _, rows in self._blocks_rows()])
        return {
            "jac_g": ca.Function("nlp_jac_g", [x, p], [g, jac], ["x", "p"], ["g", "jac_g_x"]),
            "grad_f": ca.Function(
                "nlp_grad_f", [x, p], [f, ca.gradient(f, x)], ["x", "p"], ["f", "grad_f_x"]
            ),
        }

    def _hessians(self) -> dict[bool, ca.Function]:
        """The Lagrangian Hessian (upper triangle, as IPOPT takes it), exact (key True) and,
        unless the shape keeps the clearance curvature, without the clearance rows' second
        derivatives (key False). Those are 97 % of the exact Hessian's instructions (the FK
        curvature of two configurations through the segment distance, for every capsule and
        obstacle); measured on the reference case, the full NLP started from the coarse solution
        reaches the same optimum without them in 23-25 iterations instead of 26-33, at half the
        time an iteration. IPOPT still checks the exact KKT conditions: only its steps change.

        The Hessian is summed block by block: CasADi differentiates each block's rows apart
        faster than all of them at once (measured, method "nlp" with the band, 10 segments, one
        post: 5.5 s for the blocks' pieces against 8.3 s for the whole Lagrangian, and the
        variant without the clearance curvature is then a sum of pieces already made)."""
        x, p, f, g = (self._problem[k] for k in ("x", "p", "f", "g"))
        lam_f, lam_g = ca.SX.sym("lam_f"), ca.SX.sym("lam_g", self.n_g)
        rest, clearance = ca.hessian(lam_f * f, x)[0], ca.SX(self.n_x, self.n_x)
        for b, rows in self._blocks_rows():
            part = ca.hessian(ca.dot(lam_g[rows], g[rows]), x)[0]
            if b.name == "clearance":
                clearance += part
            else:
                rest += part
        variants = {True: rest + clearance}
        if not self.shape.clearance_curvature:
            variants[False] = rest
        return {
            exact: ca.Function(
                "nlp_hess_l",
                [x, p, lam_f, lam_g],
                [ca.triu(h)],
                ["x", "p", "lam_f", "lam_g"],
                ["triu_hess_gamma_x_x"],
            )
            for exact, h in variants.items()
        }

    def _sway_rows(self, pivot, blocks, par):
        """Method "nlp": the linearised pendulum of the container on the sample grid.

        Per horizontal axis, u = L th is the bob's offset from the pivot: u'' = -w2 u - 2 zeta
        omega u' - a, w2 = (g + a_z) / L (seed 001 eq. 6), a_z the mean vertical acceleration
        of the step. With w = u' + v the bob's own velocity (v the pivot's), the state [u, w]
        obeys x' = A x + B v, A = [[0, 1], [-w2, -2 zeta omega]], B = [-1, 2 zeta omega]: only
        the pivot velocity J(q) q' drives it (lifted, the ``pivot`` block), no second derivative
        of the FK. Between samples v is a parabola through its two end values with the curvature
        of the neighbouring second differences, and the step integrates that exactly
        (:func:`_polynomial_hold`), so it is accurate at any omega dt. The states are NLP
        variables tied by the ``sway`` block (multiple shooting); the end state plus ``offset``
        must have an amplitude within ``residual`` (the ``residual`` block). At rest w = u', so
        the amplitude is sqrt(u^2 + (u'/omega)^2) / L per axis.

        Returns the state variables and the same states as explicit expressions (for the guess).
        """
        omega, zeta, length, offset, residual = par[0], par[1], par[2], par[3:7], par[7]
        step = _polynomial_hold()
        scale = ca.DM(SWAY_SCALE) * ca.vertcat(length, 1, length, 1)
        dts = [d for _, d, _ in pivot]
        variables = []

        def recursion_for(omega):
            return lambda vel, state_of: recursion(vel, state_of, omega)

        def recursion(vel, state_of, omega=omega):
            """The states along the grid driven by ``vel``; state_of(k, x) is the state the next
            step starts from (the variable, or the explicit expression itself)."""
            vel = [ca.SX.zeros(3), *vel]
            # v'' at every grid point by the 3-point formula; at the start and the goal (at
            # rest) that of the neighbour
            curv = [
                2
                * ((vel[k + 1] - vel[k]) / dts[k] - (vel[k] - vel[k - 1]) / dts[k - 1])
                / (dts[k] + dts[k - 1])
                for k in range(1, len(vel) - 1)
            ]
            curv = [curv[0], *curv, curv[-1]]
            state, out = ca.SX.zeros(4), []
            for k, delta in enumerate(dts):
                v0, v1 = vel[k], vel[k + 1]
                # (g + a_z) / g; the floor only guards IPOPT's trial steps from a falling pivot
                gain = ca.fmax(1 + (v1[2] - v0[2]) / (delta * GRAVITY), 0.1)
                phi, g0, g1, g2 = step(delta, omega**2 * gain, zeta * omega)
                kappa = (curv[k] + curv[k + 1]) / 2
                nxt = ca.vertcat(
                    *[
                        phi @ state[2 * c : 2 * c + 2] + g0 * v0[c] + g1 * v1[c] + g2 * kappa[c]
                        for c in range(2)
                    ]
                )
                out.append(nxt)
                state = state_of(k, nxt)
            return out

        def lifted(k, nxt):
            label = pivot[k][2]
            x_s = ca.SX.sym(f"sway {label}", 4)  # scaled, as IPOPT sees it
            variables.append(x_s)
            gap = scale * x_s - nxt
            for c, name in enumerate(("u_x", "w_x", "u_y", "w_y")):
                self._add(blocks["sway"], gap[c], f"{label} {name}", "eq")
            return scale * x_s

        recursion([v for (v, _), _, _ in pivot], lifted)
        explicit = recursion([e for (_, e), _, _ in pivot], lambda _k, nxt: nxt)
        state = scale * variables[-1]
        end = state + offset
        # each of u_x, u'_x / omega, u_y, u'_y / omega within L residual / 2: linear rows, and
        # the amplitude sqrt of their sum of squares / L is within the residual
        for c, name in enumerate(("u_x", "u'_x / omega", "u_y", "u'_y / omega")):
            value = end[c] / (omega if c % 2 else 1)
            self._add(blocks["residual"], value / (length * residual), f"end {name}", "residual")
        # the detuned pendulums (the band's ends): their states as explicit expressions of the
        # lifted pivot velocities (a stable linear recursion, no new variables; lifting them as
        # variables made IPOPT stall on the seed cup), the end of each plus its offset within
        # the band residual (par[8:8+k] their frequencies, par[8+k] that residual,
        # par[9+k+4b:13+k+4b] the offset of pendulum b)
        n_band = self.shape.sway_band
        band_ends = []
        for b in range(n_band):
            omega_b, residual_b = par[8 + b], par[8 + n_band]
            offset_b = par[9 + n_band + 4 * b : 13 + n_band + 4 * b]
            length_b = GRAVITY / omega_b**2
            raw = recursion_for(omega_b)([v for (v, _), _, _ in pivot], lambda _k, nxt: nxt)[-1]
            band_ends.append(raw)
            end_b = raw + offset_b
            for c, name in enumerate(("u_x", "u'_x / omega", "u_y", "u'_y / omega")):
                value = end_b[c] / (omega_b if c % 2 else 1)
                self._add(
                    blocks["residual"],
                    value / (length_b * residual_b),
                    f"band {b} end {name}",
                    "residual",
                )
        expr = [e for (_, e), _, _ in pivot[:-1]]
        return variables, [ca.vertcat(*expr), ca.horzcat(*explicit)], band_ends

    def _follow_rows(self, samples: _Samples, sway_vars: list, par, block: _Block) -> None:
        """Tilting compensation planned with the motion (seed 001 sec. 3.2): at each sample the
        container axis points from the pendulum's bob to its pivot, so the liquid barely moves
        relative to the container. The bob hangs at (u_x, u_y) off the pivot, so the axis is
        (-u_x, -u_y, sqrt(L^2 - u^2)) / L: rows a_x + u_x / L and a_y + u_y / L within
        sin(TILT_FOLLOW_DEG). Tilting about the pivot (the container frame's origin) leaves
        the pendulum's motion as it was: its model and rows are the upright ones. The bob's
        offset of each row is corrected by SwayModel.follow_offset (the simulated nonlinear
        pendulum minus the model at the samples of a previous solve): at the seed cup's 13-16
        deg of sway the linear model's offsets were 0.6 deg off the simulated ones."""
        length = par[2]
        scale = ca.DM(SWAY_SCALE) * ca.vertcat(length, 1, length, 1)
        at = self._n_follow_par
        for k, (axis, label) in enumerate(zip(samples.axes, samples.labels, strict=True)):
            state = scale * sway_vars[k]
            off = [axis[c // 2] + (state[c] + par[at + 2 * k + c // 2]) / length for c in (0, 2)]
            row = (off[0] ** 2 + off[1] ** 2) * FOLLOW_ROW_SCALE
            self._add(block, row, f"{label} off the axis", "follow")

    @staticmethod
    def _add(block: _Block, expr, label: str, kind) -> None:
        block.rows.append(expr)
        block.labels.append(label)
        block.kind.append(kind)

    # --- numbers of one problem -------------------------------------------------------------
    def bounds(self, prob: Problem) -> tuple[np.ndarray, ...]:
        lim = prob.limits
        n, m = self.n, self.n_samples
        sway = np.zeros(0)
        if self.shape.sway:
            peak = self._sway(prob).peak / SWAY_SCALE[0]  # |u| <= L peak, in units of 0.1 L
            sway = np.tile([peak, np.inf, peak, np.inf], self.n_sway // 4)
        # the acceleration is linear on a segment: bounded at the knots, it is bounded
        lower = {
            "h": 1e-3,
            "P": np.tile(lim.position_lower, n - 1),
            "V": np.tile(-lim.velocity, n - 1),
            "A": np.tile(-lim.accel, n - 1),
            "J": np.tile(-lim.jerk, n),
            "samples": np.tile(lim.position_lower, m),
            "pivot": -np.inf,
            "sway": -sway,
        }
        upper = {
            "h": 60.0,
            "P": np.tile(lim.position_upper, n - 1),
            "V": np.tile(lim.velocity, n - 1),
            "A": np.tile(lim.accel, n - 1),
            "J": np.tile(lim.jerk, n),
            "samples": np.tile(lim.position_upper, m),
            "pivot": np.inf,
            "sway": sway,
        }
        lbx, ubx = self.layout.join(lower), self.layout.join(upper)
        follow = math.sin(math.radians(defaults.TILT_FOLLOW_DEG))
        table = {
            "eq": (0.0, 0.0),
            "tilt": (math.cos(defaults.TILT_NLP_FRACTION * lim.tilt_tolerance), np.inf),
            "tilt_max": (math.cos(math.radians(defaults.TILT_COMPENSATION_MAX_DEG)), np.inf),
            "follow": (-np.inf, follow**2 * FOLLOW_ROW_SCALE),
            "clear": (lim.clearance_margin, np.inf),
            "floor": (prob.floor + lim.clearance_margin, np.inf),
            "residual": (-0.5, 0.5),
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
        c = prob.container
        par = np.concatenate(
            [
                prob.q_start,
                prob.q_goal,
                obs.ravel(order="F"),
                [prob.accel_weight, c.radius, c.half_segment],
            ]
        )
        return np.concatenate([par, self._sway_parameters(prob)]) if self.shape.sway else par

    def _sway(self, prob: Problem) -> SwayModel:
        if prob.sway is None:
            raise ValueError("this NLP shape has the pendulum inside: the problem needs its sway")
        return prob.sway

    def _sway_parameters(self, prob: Problem) -> np.ndarray:
        m = self._sway(prob)
        par = np.concatenate([[m.omega, m.damping_ratio, m.length], m.offset, [m.residual]])
        if self.shape.sway_band:
            par = np.concatenate([par, self._band_parameters(m)])
        if not self.shape.sway_tilt:
            return par
        follow = np.zeros((self.n_samples, 2))
        if m.follow_offset is not None:
            if m.follow_offset.shape != follow.shape:
                raise ValueError(f"this NLP shape needs {follow.shape} follow offsets")
            follow = m.follow_offset
        return np.concatenate([par, follow.ravel()])

    def _band_parameters(self, m: SwayModel) -> np.ndarray:
        if len(m.band) != self.shape.sway_band or not math.isfinite(m.band_residual):
            raise ValueError(f"this NLP shape needs {self.shape.sway_band} band frequencies")
        offsets = m.band_offset or tuple(np.zeros(4) for _ in m.band)
        return np.concatenate([m.band, [m.band_residual], *offsets])

    @staticmethod
    def _sway_scale(model: SwayModel) -> np.ndarray:
        return SWAY_SCALE * np.array([model.length, 1.0, model.length, 1.0])

    def sway_states(self, x: np.ndarray, model: SwayModel) -> np.ndarray:
        """(n_grid, 4) the model's [u_x, w_x, u_y, w_y] at the samples after the start (the
        goal last) of a (scaled) solution vector [m, m/s]."""
        return x[self.n_x - self.n_sway :].reshape(-1, 4) * self._sway_scale(model)

    def band_end_states(self, x: np.ndarray, prob: Problem) -> np.ndarray:
        """(n_band, 4) the band pendulums' modelled end states [u_x, w_x, u_y, w_y] [m, m/s] of
        a (scaled) solution vector, before their offsets."""
        return np.asarray(self._band_fn(x, self.parameters(prob))).T

    def pack(self, traj: SplineTrajectory, prob: Problem | None = None) -> np.ndarray:
        """Decision vector (scaled) of a trajectory with this shape's number of segments; with
        the pendulum inside, its states are the model's along ``traj`` (needs ``prob``)."""
        inner = slice(1, self.n)
        main = (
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
            / self._scale[: self.layout.slice("samples").stop]
        )
        if not self.shape.sway:
            return main
        par = self.parameters(prob)
        k = self._n_sway_par
        vel, states = (np.asarray(e).T.ravel() for e in self._sway_fn(main, par[:-k], par[-k:]))
        scaled = states.reshape(-1, 4) / self._sway_scale(self._sway(prob))
        return np.concatenate([main, vel, scaled.ravel()])

    def sample_times(self, traj: SplineTrajectory) -> np.ndarray:
        """(n_samples,) this shape's sample instants on ``traj`` [s] (the goal left out)."""
        m = self.shape.samples_per_segment
        knots = traj.knot_times
        t = [knots[i] + traj.durations[i] * s / m for i in range(self.n) for s in range(1, m + 1)]
        return np.array(t[:-1])

    def _sample_configs(self, traj: SplineTrajectory) -> np.ndarray:
        """(n_samples, n_joints) the trajectory at this shape's sample instants."""
        return traj.evaluate(self.sample_times(traj))[0]

    def unpack(self, x: np.ndarray, prob: Problem) -> SplineTrajectory:
        nj = self.nj
        x = x * self._scale

        def part(name):
            return x[self.layout.slice(name)].reshape(-1, nj)

        h = x[self.layout.slice("h")]
        pi, vi, ai, jerks = part("P"), part("V"), part("A"), part("J")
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
        return worst_row(viol, [(b.name, len(b.rows), b.labels.__getitem__) for b in self.blocks])

    def salvaged(self, sol: Solution, prob: Problem) -> Solution | None:
        """The iterate of a solve that IPOPT ended short of convergence (its iteration limit, or
        a failure other than infeasibility) as a consistent spline (spline.made_consistent),
        slowed uniformly where the correction passed a rate limit, when that slow-down and every
        row of this NLP then hold to SALVAGE_VIOLATION; None otherwise. Its stats keep
        IPOPT's status (``success`` stays false) and give the consistent spline's violation; the
        dense check then judges the motion as any other.

        Measured on bench/scenes.py random scene 36 (two posts): every guess of the 6-segment
        NLP ran to 398-600 iterations and stopped with its worst row 0.06-0.34 mm inside the
        10 mm clearance margin, and each of those motions passes the dense check."""
        if not salvageable(sol):
            return None
        traj = made_consistent(sol.trajectory)
        if traj.knot_continuity_error() > defaults.SOLVE_FEASIBILITY_TOL:
            return None
        # the correction may pass a rate limit that the iterate touched by a hair: slowed to it
        lim = prob.limits
        vel, acc, jerk = traj.peaks()
        slower = max(
            1.0,
            uniform_stretch(
                float(np.max(vel / lim.velocity)),
                float(np.max(acc / lim.accel)),
                float(np.max(jerk / lim.jerk)),
            ),
        )
        if slower > 1.0 + defaults.SALVAGE_VIOLATION:
            return None
        if slower > 1.0:
            traj = traj.time_scaled(slower * (1.0 + 1e-9))
        x = self.pack(traj, prob)
        worst = self.worst_violation(x, prob)
        amount = 0.0 if worst is None else worst.amount
        if amount > defaults.SALVAGE_VIOLATION:
            return None
        stats = replace(sol.stats, max_violation=amount, worst=worst, salvaged=True)
        return replace(sol, trajectory=traj, stats=stats, x=x)

    def _build_solver(self, warm: bool, exact: bool, functions: dict) -> ca.Function:
        """IPOPT on this NLP started from a guess, or (``warm``) from a previous primal-dual
        solution, where a re-solve after a small change of the parameters takes a few
        iterations; with the approximate Hessian at most APPROX_HESSIAN_MAX_ITER iterations
        (then the exact one finishes, see :meth:`solve`)."""
        opts = {**self._opts, **functions}
        if not exact:
            opts["ipopt.max_iter"] = defaults.APPROX_HESSIAN_MAX_ITER
        if warm:
            opts["ipopt.warm_start_init_point"] = "yes"
            for what in ("", "mult_", "slack_"):
                opts[f"ipopt.warm_start_{what}bound_push"] = defaults.WARM_BOUND_PUSH
        name = f"trajectory_{'warm' if warm else 'cold'}_{'exact' if exact else 'approx'}"
        self._solvers[warm, exact] = ca.nlpsol(name, "ipopt", self._problem, opts)
        return self._solvers[warm, exact]

    def solve(
        self,
        prob: Problem,
        guess: SplineTrajectory,
        cache_hit: bool = True,
        warm: Solution | None = None,
        deadline: float = math.inf,
        exact: bool = False,
        cancel: Cancel | None = None,
        iterations: float = math.inf,
    ) -> Solution:
        """Solve from ``guess`` (a trajectory with this shape's segments), or from the primal and
        dual solution ``warm`` of a previous solve of this NLP (``guess`` is then ignored), with
        the exact Hessian if ``exact``. A solve with the approximate Hessian that runs out of
        iterations is finished by the exact one from where it stopped (near some optima the
        approximate one converges only linearly); a warm start of a redundant arm
        (WARM_EXACT_MIN_JOINTS) uses the exact one from the start. IPOPT stops at its first
        iteration after ``deadline`` (time.perf_counter), once ``cancel`` is set or after
        ``iterations`` iterations in all, status TIME_LIMIT."""
        lbx, ubx, lbg, ubg = self.bounds(prob)
        par = self.parameters(prob)
        with self._lock:
            if warm is None:
                start = {"x0": np.clip(self.pack(guess, prob), lbx, ubx)}
            else:
                start = {"x0": warm.x, "lam_x0": warm.lam_x, "lam_g0": warm.lam_g}
            redundant = self.nj >= defaults.WARM_EXACT_MIN_JOINTS
            exact = exact or self.shape.clearance_curvature or (warm is not None and redundant)
            self._stop.arm(deadline, cancel, iterations)
            t0 = time.perf_counter()
            solver = self._solvers[warm is not None, exact]
            res = run_ipopt(solver, p=par, lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg, **start)
            st = solver.stats()
            its, evals = st.get("iter_count", 0), _eval_time(st)
            if not exact and st.get("return_status") == "Maximum_Iterations_Exceeded":
                solver = self._solvers[True, True]
                start = {"x0": res["x"], "lam_x0": res["lam_x"], "lam_g0": res["lam_g"]}
                res = run_ipopt(solver, p=par, lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg, **start)
                st = solver.stats()
                its, evals = its + st.get("iter_count", 0), evals + _eval_time(st)
            elapsed = time.perf_counter() - t0
        x = np.asarray(res["x"]).ravel()
        worst = self.worst_violation(x, prob)
        ret = st.get("return_status", "unknown")
        stats = SolveStats(
            status=IPOPT_STATUS.get(ret, SolveStatus.FAILED),
            return_status=ret,
            iterations=int(its),
            solve_time=elapsed,
            cache_hit=cache_hit,
            objective=float(res["f"]),
            max_violation=0.0 if worst is None else worst.amount,
            worst=worst,
            eval_time=evals,
            build_time=0.0 if cache_hit else self.build_time,
        )
        lam_g, lam_x = (np.asarray(res[k]).ravel() for k in ("lam_g", "lam_x"))
        return Solution(self.unpack(x, prob), stats, x, lam_g, lam_x)


def salvageable(sol: Solution) -> bool:
    """Whether BuiltNLP.salvaged may keep ``sol``: IPOPT ended at its iteration limit or failed
    otherwise than by infeasibility (not stopped by a deadline or left unbuilt: asking for the
    NLP of an unbuilt stage would build it)."""
    return sol.stats.status in (SolveStatus.MAX_ITERATIONS, SolveStatus.FAILED)


def _eval_time(stats: dict) -> float:
    """[s] of a solve in CasADi's functions (f, g, their derivatives, the Hessian)."""
    return sum(v for k, v in stats.items() if k.startswith("t_wall_nlp_"))


def _polynomial_hold() -> ca.Function:
    """(delta, w2, sigma) -> (Phi, Gamma0, Gamma1, Gamma2) of x' = A x + B v, A = [[0, 1],
    [-w2, -2 sigma]], B = [-1, 2 sigma], over one step with v(t) = v0 (1 - t/delta) +
    v1 t/delta + (kappa / 2) t (t - delta): x(delta) = Phi x(0) + Gamma0 v0 + Gamma1 v1 +
    Gamma2 kappa (see BuiltNLP._sway_rows; w2 = (g + a_z) / L, sigma = zeta omega).

    Phi = e^(A delta) in closed form (underdamped). With s = delta - t and M_k the integral of
    s^k e^(A s) over [0, delta] (M1 = A^-1 (Phi - I), M2 = A^-1 (delta Phi - M1), M3 = A^-1
    (delta^2 Phi - 2 M2)): Gamma0 = M2 B / delta, Gamma1 = (M1 - M2 / delta) B, Gamma2 =
    (M3 - delta M2) B / 2.
    """
    delta, w2, sigma = (ca.SX.sym(k) for k in ("delta", "w2", "sigma"))
    wd = ca.sqrt(w2 - sigma**2)
    c, s = ca.cos(wd * delta), ca.sin(wd * delta)
    decay = ca.exp(-sigma * delta)
    phi = decay * ca.vertcat(
        ca.horzcat(c + sigma / wd * s, s / wd),
        ca.horzcat(-w2 / wd * s, c - sigma / wd * s),
    )
    a_inv = ca.vertcat(ca.horzcat(-2 * sigma, -1), ca.horzcat(w2, 0)) / w2
    b = ca.vertcat(-1, 2 * sigma)
    m1 = a_inv @ (phi - ca.SX.eye(2))
    m2 = a_inv @ (delta * phi - m1)
    m3 = a_inv @ (delta**2 * phi - 2 * m2)
    return ca.Function(
        "polynomial_hold",
        [delta, w2, sigma],
        [phi, m2 @ b / delta, (m1 - m2 / delta) @ b, (m3 - delta * m2) @ b / 2],
    )


def coarse(shape: Shape) -> Shape:
    """The same NLP with COARSE_SAMPLES_PER_SEGMENT collision and tilt samples a segment and the
    exact Hessian: solved first from a structured guess, its solution starts the full NLP (see
    solve_staged). Measured: without the clearance curvature the coarse stage from a guess takes
    more iterations (73 instead of 39 on the reference case) or lands on a poorer optimum."""
    return replace(
        shape, samples_per_segment=defaults.COARSE_SAMPLES_PER_SEGMENT, clearance_curvature=True
    )


def solve_staged(
    robot: Robot,
    shape: Shape,
    prob: Problem,
    guess: SplineTrajectory,
    deadline: float = math.inf,
    rt: Runtime | None = None,
) -> Solution:
    """Solve ``shape`` from a rough guess in two stages: its coarse NLP from the guess, then the
    full NLP from that solution (from the guess if the coarse one fails). The coarse NLP has a
    third of the FK rows and finds the homotopy class cheaply; the full one then only polishes.
    Measured on the seed reference case: 42 + 25 iterations (0.19 s) instead of 128 (0.70 s)
    and a better optimum (bench/latency.py). See coarse_stage and full_stage."""
    pre = coarse_stage(robot, shape, prob, guess, deadline, rt)
    return full_stage(robot, shape, prob, guess, pre, deadline, rt)


def coarse_stage(
    robot: Robot,
    shape: Shape,
    prob: Problem,
    guess: SplineTrajectory,
    deadline: float = math.inf,
    rt: Runtime | None = None,
    cancel: Cancel | None = None,
) -> Solution:
    """The first stage of :func:`solve_staged`: the coarse NLP of ``shape`` from ``guess``;
    a solve that IPOPT ends short of convergence is returned salvaged when it can be
    (BuiltNLP.salvaged), so that the full stage starts from it."""
    rough_shape = coarse(shape)
    if not affordable(robot, rough_shape, deadline, rt):
        return _unbuilt(guess)
    rough, hit = get(robot, rough_shape, rt)
    sol = rough.solve(prob, guess, cache_hit=hit, deadline=deadline, cancel=cancel)
    if sol.stats.success:
        return sol
    # an iterate left at the iteration limit, nearly feasible, still starts the full stage well
    # (measured on the UR5 example: the guesses "straight" and "retracted" stop there at the
    # optimum's 0.985 s)
    return rough.salvaged(sol, prob) or sol


def full_stage(
    robot: Robot,
    shape: Shape,
    prob: Problem,
    guess: SplineTrajectory,
    pre: Solution,
    deadline: float = math.inf,
    rt: Runtime | None = None,
    cancel: Cancel | None = None,
) -> Solution:
    """The second stage of :func:`solve_staged`: the full NLP from the coarse solution ``pre``
    (or its salvaged iterate, BuiltNLP.salvaged; from ``guess`` if ``pre`` failed). The stats
    add up both stages (iterations, time); a coarse solve stopped by the deadline is returned
    as it is (the full NLP would stop too)."""
    if pre.stats.status is SolveStatus.TIME_LIMIT:
        return pre
    if not affordable(robot, shape, deadline, rt):
        return _unbuilt(pre.trajectory if pre.stats.success else guess)
    full, hit = get(robot, shape, rt)
    polished = pre.stats.success or pre.stats.salvaged
    start = pre.trajectory if polished else guess
    # the approximate Hessian polishes a coarse solution well, but from a raw guess it may
    # stall where the exact one converges (measured: 12 segments, guess inward-deep)
    sol = full.solve(
        prob, start, cache_hit=hit, deadline=deadline, exact=not polished, cancel=cancel
    )
    stats = replace(
        sol.stats,
        iterations=pre.stats.iterations + sol.stats.iterations,
        solve_time=pre.stats.solve_time + sol.stats.solve_time,
        eval_time=pre.stats.eval_time + sol.stats.eval_time,
        cache_hit=hit and pre.stats.cache_hit,
        build_time=pre.stats.build_time + sol.stats.build_time,
    )
    return replace(sol, stats=stats)


def same_optimum(a: Solution, b: Solution) -> bool:
    """Whether two successful solutions of one NLP are one local optimum (their variables within
    SAME_OPTIMUM_TOL): the full stage from either would end at the same place."""
    return (
        a.stats.success
        and b.stats.success
        and a.x.shape == b.x.shape
        and float(np.max(np.abs(a.x - b.x))) < defaults.SAME_OPTIMUM_TOL
    )


def get(robot: Robot, shape: Shape, rt: Runtime | None = None) -> tuple[BuiltNLP, bool]:
    """The NLP of ``shape`` for ``robot``, built on first use in ``rt``'s cache (default: this
    process's runtime); returns (nlp, cache_hit). See planner.cache for the bound, the per-key
    lock and the key."""
    rt = rt or runtime.default()

    def build() -> BuiltNLP:
        built = BuiltNLP(robot, shape)
        family = _family(robot, shape)
        rate = built.build_time / shape.n_segments
        rt.build_rates[family] = max(rt.build_rates.get(family, 0.0), rate)
        return built

    return rt.nlps.get(cache.key(robot, shape), build)


NOT_BUILT = "Not_Built_Before_Deadline"  # a stage's return status when affordable() said no


def affordable(robot: Robot, shape: Shape, deadline: float, rt: Runtime | None = None) -> bool:
    """Whether the NLP of ``shape`` is built in ``rt``'s cache, or its build should end before
    ``deadline`` (time.perf_counter): a build cannot be stopped once begun. Its time is
    estimated from the builds of its family (the same shape on other segments) in this
    process: the slowest seconds per segment seen times its segments (bench/nlp_memory.py on
    2026-12-21, the PA10's full NLP on 4-10 segments: 0.33-0.49 s a segment with one obstacle,
    0.51-0.71 s with two; a rate known within 1.5 x, where the load changes it more). A
    family never built is affordable. Measured on
    bench/scenes.py's scene 31: two workers began the 8-segment NLP at 23.5 s of a 30 s
    deadline and built it for 7.3 and 8.5 s, so the plan answered at 32-38 s."""
    rt = rt or runtime.default()
    if math.isinf(deadline) or cache.key(robot, shape) in rt.nlps:
        return True
    rate = rt.build_rates.get(_family(robot, shape))
    return rate is None or time.perf_counter() + rate * shape.n_segments <= deadline


def _family(robot: Robot, shape: Shape) -> tuple:
    """The key of the shapes that differ from ``shape`` in their segments only."""
    return cache.key(robot, replace(shape, n_segments=0))


def _unbuilt(guess: SplineTrajectory) -> Solution:
    """A stage whose NLP would not be built before the deadline: not solved, status TIME_LIMIT
    (so the stages after it and the plan stop as at a deadline)."""
    stats = SolveStats(SolveStatus.TIME_LIMIT, NOT_BUILT, 0, 0.0, False, math.nan, math.inf, None)
    none = np.empty(0)
    return Solution(guess, stats, none, none, none)
