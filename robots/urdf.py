"""Any serial arm from its URDF, through pinocchio: CasADi and numpy FK, numerical upright IK.

The chain runs from ``base_frame`` to ``tool_frame``; the URDF parser folds fixed joints into
frames; every joint off that chain (fingers, a mobile base) and every ``locked_joints`` entry is
locked by ``pinocchio.buildReducedModel``. Both FKs are generated from the reduced pinocchio
model (joint placements, joint axes, frame placements), one homogeneous transform per joint:

    T_k = T_{k-1} M_k exp(axis_k q_k),   point = T_{joint} p_local,

and ``tests/robots/test_urdf.py`` checks them against ``pinocchio.framesForwardKinematics``.
The container frame is the tool frame times the ``mount`` (xyz, rpy: URDF convention).
"""

from __future__ import annotations

import hashlib
import math
from dataclasses import dataclass, field, replace

import casadi as ca
import numpy as np

from robots.base import (
    CapsuleArm,
    ContainerGeometry,
    ContainerPose,
    Kinematics,
    LinkCapsule,
    UnreachableError,
    container_rotations,
)

REVOLUTE = {"JointModelRX": (1, 0, 0), "JointModelRY": (0, 1, 0), "JointModelRZ": (0, 0, 1)}
IK_TOL = 1e-10  # [m, rad] residual of a converged IK
IK_ITERATIONS = 60
IK_NEAR_ITERATIONS = 20  # of ik_near, from a reference one search step away
IK_SEEDS = 8  # random seeds besides the reference (then 4 x as many)
IK_NULL_GAIN = 1.0  # a redundant arm's null space moves this fraction of its way to the
IK_NULL_SETTLED = 1e-8  # reference a step, until that way is this short [rad] (or 10 steps are
# left); the Panda's interior solutions of tests/robots took 9-26 steps with 1, 10-32 with 0.8,
# 19-52 with 0.5
IK_COARSE = 25  # ik_path solves every IK_COARSE-th pose in sequence, then all from them
IK_SEED_REACH = 0.3  # [rad] ik_path from a seed: no joint ends further than this from its seed
IK_SEED_STEP = 2.0  # ... and no step between samples over this many times the seed's largest


class RobotModelError(ValueError):
    """A URDF or robot description that cannot be used; ``element`` names the part at fault."""

    def __init__(self, message: str, element: str):
        super().__init__(message)
        self.element = element


def rpy_matrix(rpy) -> np.ndarray:
    """URDF's fixed-axis roll-pitch-yaw: Rz(yaw) Ry(pitch) Rx(roll)."""
    r, p, y = (float(v) for v in rpy)
    cr, sr, cp, sp, cy, sy = (
        math.cos(r),
        math.sin(r),
        math.cos(p),
        math.sin(p),
        math.cos(y),
        math.sin(y),
    )
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


@dataclass(frozen=True)
class Mount:
    """The container frame in the tool frame: xyz [m], rpy [rad] (URDF convention)."""

    xyz: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def matrix(self) -> np.ndarray:
        t = np.eye(4)
        t[:3, :3] = rpy_matrix(self.rpy)
        t[:3, 3] = self.xyz
        return t


@dataclass(frozen=True)
class CapsuleSpec:
    """A link capsule: segment a-b [m] in the frame ``frame`` of the URDF, radius [m]."""

    name: str
    frame: str
    a: tuple[float, float, float]
    b: tuple[float, float, float]
    radius: float


@dataclass(frozen=True)
class ArmDescription:
    """Everything that makes a URDF a planning robot (robots/data/*.json hold the built-in ones).

    jerk_limits, acceleration_limits: (n_joints,) [rad/s^3], [rad/s^2] (inf: none);
    reference: (n_joints,) [rad] the posture IK resolves redundancy towards and seeds from;
    limit_sources: where each limit comes from, for GET /v1/robots and the README.
    """

    name: str
    urdf: str = field(repr=False)
    base_frame: str
    tool_frame: str
    mount: Mount
    capsules: tuple[CapsuleSpec, ...]
    jerk_limits: tuple[float, ...]
    acceleration_limits: tuple[float, ...] | None = None
    reference: tuple[float, ...] | None = None
    locked_joints: tuple[tuple[str, float], ...] = ()
    limit_sources: tuple[tuple[str, str], ...] = ()
    segments: int | None = None  # the NLP's default; None: 6, or 8 with acceleration limits

    @property
    def digest(self) -> str:
        """A hash of the whole description: the NLP cache key of a custom robot."""
        text = repr(
            (
                self.urdf,
                self.base_frame,
                self.tool_frame,
                self.mount,
                self.capsules,
                self.jerk_limits,
                self.acceleration_limits,
                self.reference,
                self.locked_joints,
            )
        )
        return hashlib.sha256(text.encode()).hexdigest()[:16]


def load_model(urdf: str):
    """The pinocchio model of a URDF text; RobotModelError naming the problem."""
    import pinocchio as pin

    try:
        return pin.buildModelFromXML(urdf)
    except (RuntimeError, ValueError) as e:
        raise RobotModelError(f"the URDF could not be parsed: {e}", "urdf") from None


def _frame_id(model, name: str, what: str) -> int:
    if not model.existFrame(name):
        known = ", ".join(f.name for f in model.frames if f.name != "universe")
        raise RobotModelError(f"{what} {name!r} is not a frame of the URDF; frames: {known}", what)
    return model.getFrameId(name)


def reduced_chain(model, base_frame: str, tool_frame: str, locked: dict[str, float]):
    """The model with only the joints from the base frame to the tool frame free."""
    import pinocchio as pin

    base = model.frames[_frame_id(model, base_frame, "base_frame")].parentJoint
    tool = model.frames[_frame_id(model, tool_frame, "tool_frame")].parentJoint
    chain = set(model.supports[tool]) - set(model.supports[base])
    for name in locked:
        if not model.existJointName(name):
            raise RobotModelError(
                f"locked joint {name!r} is not a joint of the URDF", "locked_joints"
            )
    keep = [j for j in sorted(chain) if model.names[j] not in locked]
    if not keep:
        raise RobotModelError(
            f"no joint moves the tool frame {tool_frame!r} relative to {base_frame!r}", "tool_frame"
        )
    q_lock = pin.neutral(model)
    for name, value in locked.items():
        j = model.getJointId(name)
        q_lock[model.joints[j].idx_q] = value
    lock = [j for j in range(1, model.njoints) if j not in keep]
    return pin.buildReducedModel(model, lock, q_lock) if lock else model


def _axis(joint) -> tuple[str, np.ndarray]:
    name = joint.shortname()
    if name in REVOLUTE:
        return "R", np.array(REVOLUTE[name], dtype=float)
    if name == "JointModelRevoluteUnaligned":
        return "R", np.asarray(joint.extract().axis, dtype=float)
    if name in ("JointModelPX", "JointModelPY", "JointModelPZ"):
        return "P", np.eye(3)["XYZ".index(name[-1])]
    if name == "JointModelPrismaticUnaligned":
        return "P", np.asarray(joint.extract().axis, dtype=float)
    raise RobotModelError(
        f"joint type {name} is not supported (revolute or prismatic with limits only; a "
        "continuous joint needs <limit lower upper>, i.e. type revolute)",
        "urdf",
    )


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a x b over the last axis (3) with broadcasting; np.cross's axis handling costs more
    than the product on the IK's small batches."""
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], axis=-1)


def _skew_exp(axis: np.ndarray, c, s):
    """Rotation about a unit axis by an angle with cosine c, sine s (Rodrigues), numpy/casadi."""
    x, y, z = axis
    v = 1 - c
    return [
        [c + x * x * v, x * y * v - z * s, x * z * v + y * s],
        [y * x * v + z * s, c + y * y * v, y * z * v - x * s],
        [z * x * v - y * s, z * y * v + x * s, c + z * z * v],
    ]


def _fitted_capsules(urdf: str, model) -> tuple[CapsuleSpec, ...]:
    """A capsule per link that the chain moves, fitted to its collision geometry of the URDF
    (primitives; meshes need files a request cannot carry)."""
    import pinocchio as pin

    from robots import capsules

    links = [f.name for f in model.frames if f.type == pin.FrameType.BODY and f.parentJoint > 0]
    try:
        fitted = capsules.fitted(urdf, links)
    except ValueError as e:
        raise RobotModelError(str(e), "capsules") from None
    if not fitted:
        raise RobotModelError(
            "no link moved by the chain has collision geometry: give capsules", "capsules"
        )
    return tuple(
        CapsuleSpec(c["name"], c["frame"], tuple(c["a"]), tuple(c["b"]), c["radius"])
        for c in fitted
    )


class URDFArm(CapsuleArm):
    """A serial arm from an ArmDescription; implements robots.base.Robot."""

    def __init__(self, desc: ArmDescription):
        import pinocchio as pin

        self.desc = desc
        self.name = desc.name
        full = load_model(desc.urdf)
        self.model = reduced_chain(full, desc.base_frame, desc.tool_frame, dict(desc.locked_joints))
        m = self.model
        nj = m.nq
        if m.nv != nj:
            raise RobotModelError("every joint of the chain must have one coordinate", "urdf")
        self.joint_names = tuple(m.names[1:])
        self.kinds, self.axes, self.placements = [], [], []
        for j in range(1, m.njoints):
            kind, axis = _axis(m.joints[j])
            self.kinds.append(kind)
            self.axes.append(axis / np.linalg.norm(axis))
            self.placements.append(np.asarray(m.jointPlacements[j].homogeneous))
            if m.parents[j] != j - 1:
                raise RobotModelError("the chain must be serial", "urdf")
        self._axes = np.array(self.axes)
        self._revolute = np.array([k == "R" for k in self.kinds])
        # Rodrigues' terms of every joint axis a: R = c I + s [a]x + (1 - c) a a^T
        self._rodrigues = [
            (np.cross(np.eye(3), a), np.outer(a, a))
            for a in self.axes  # rows e_i x a: [a]x
        ]
        self.position_lower = np.asarray(m.lowerPositionLimit, dtype=float).copy()
        self.position_upper = np.asarray(m.upperPositionLimit, dtype=float).copy()
        self.velocity_limits = np.asarray(m.velocityLimit, dtype=float).copy()
        for k, name in enumerate(self.joint_names):
            lo, hi, v = self.position_lower[k], self.position_upper[k], self.velocity_limits[k]
            if not (np.isfinite(lo) and np.isfinite(hi) and lo < hi):
                raise RobotModelError(f"joint {name}: no finite position limits in the URDF", name)
            if not (np.isfinite(v) and v > 0):
                raise RobotModelError(f"joint {name}: no positive velocity limit in the URDF", name)
        if not desc.capsules:
            desc = replace(desc, capsules=_fitted_capsules(desc.urdf, m))
            self.desc = desc
        jerk = desc.jerk_limits * nj if len(desc.jerk_limits) == 1 else desc.jerk_limits
        self.jerk_limits = self._per_joint(jerk, "jerk_limits")
        acc = desc.acceleration_limits
        self.acceleration_limits = (
            np.full(nj, np.inf) if acc is None else self._per_joint(acc, "acceleration_limits")
        )
        # bench/optimality.py: with acceleration limits 6 segments end 3.5-4.7 % above the
        # time optimum (Ruckig) on the Panda's moves, 8 segments within 0.1 %
        self.default_segments = desc.segments or (6 if acc is None else 8)
        data = m.createData()
        pin.framesForwardKinematics(m, data, pin.neutral(m))
        self._base_inv = np.linalg.inv(data.oMf[m.getFrameId(desc.base_frame)].homogeneous)
        tool = m.frames[m.getFrameId(desc.tool_frame)]
        # points: capsule ends, then the wrist (last joint's origin), then the container centre
        points, capsules = [], []
        for c in desc.capsules:
            f = m.frames[_frame_id(m, c.frame, f"capsule {c.name} frame")]
            for end in (c.a, c.b):
                local = f.placement.homogeneous @ np.array([*end, 1.0])
                points.append((f.parentJoint, local[:3]))
            capsules.append(LinkCapsule(c.name, len(points) - 2, len(points) - 1, c.radius))
        self.link_capsules = tuple(capsules)
        points.append((nj, np.zeros(3)))
        self.wrist_index = len(points) - 1
        self._container_joint = tool.parentJoint
        self._container_local = tool.placement.homogeneous @ desc.mount.matrix()
        points.append((self._container_joint, self._container_local[:3, 3]))
        self._points = points
        self.frame_names = tuple(f"{c.name}.{e}" for c in desc.capsules for e in "ab") + (
            "wrist",
            "container",
        )
        self.reference = (
            np.zeros(nj)
            if desc.reference is None
            else self._per_joint(desc.reference, "reference", positive=False)
        )
        self.reach_centre = self._transforms(np.zeros((1, nj)))[0, 1, :3, 3]  # first joint
        self._fk = self._build_casadi()
        kin = self.fk(self.reference)
        self.hand_length = float(np.hypot(*(kin.container_position[0] - kin.frames[0, -2])[:2]))
        self._arm_reach = self._reach_bound()

    def _per_joint(self, values, what: str, positive: bool = True) -> np.ndarray:
        arr = np.asarray(values, dtype=float)
        if (
            arr.shape != (len(self.joint_names),)
            or not np.all(np.isfinite(arr))
            or (positive and not np.all(arr > 0))
        ):
            kind = "positive" if positive else "finite"
            raise RobotModelError(
                f"{what} needs {len(self.joint_names)} {kind} values "
                f"({', '.join(self.joint_names)}), got {np.atleast_1d(arr).tolist()}",
                what,
            )
        return arr

    @property
    def n_joints(self) -> int:
        return len(self.joint_names)

    def describe(self) -> dict:
        d = self.desc
        return {
            "base_frame": d.base_frame,
            "tool_frame": d.tool_frame,
            "mount": d.mount,
            "limit_sources": dict(d.limit_sources),
        }

    # --- forward kinematics ---------------------------------------------------------------
    def _transforms(self, q: np.ndarray) -> np.ndarray:
        """(m, n_joints + 1, 4, 4): the universe (the base frame) and every joint frame."""
        q = np.atleast_2d(np.asarray(q, dtype=float))
        m = q.shape[0]
        out = np.empty((m, self.n_joints + 1, 4, 4))
        out[:, 0] = self._base_inv
        for k in range(self.n_joints):
            motion = np.zeros((m, 4, 4))
            motion[:, 3, 3] = 1.0
            if self.kinds[k] == "R":
                c, s = np.cos(q[:, k])[:, None, None], np.sin(q[:, k])[:, None, None]
                skew, outer = self._rodrigues[k]
                motion[:, :3, :3] = c * np.eye(3) + s * skew + (1 - c) * outer
            else:
                motion[:, :3, :3] = np.eye(3)
                motion[:, :3, 3] = q[:, k, None] * self.axes[k]
            out[:, k + 1] = out[:, k] @ self.placements[k] @ motion
        return out

    def fk(self, q: np.ndarray) -> Kinematics:
        t = self._transforms(q)
        pts = np.stack([t[:, j, :3, :3] @ p + t[:, j, :3, 3] for j, p in self._points], axis=1)
        rot = t[:, self._container_joint, :3, :3] @ self._container_local[:3, :3]
        return Kinematics(frames=pts, container_rotation=rot)

    def _build_casadi(self) -> ca.Function:
        q = ca.SX.sym("q", self.n_joints)
        frames = [ca.SX(self._base_inv)]
        for k in range(self.n_joints):
            if self.kinds[k] == "R":
                rows = _skew_exp(self.axes[k], ca.cos(q[k]), ca.sin(q[k]))
                rot = ca.vertcat(*[ca.horzcat(*row) for row in rows])
                motion = ca.vertcat(ca.horzcat(rot, ca.SX.zeros(3, 1)), ca.SX([[0, 0, 0, 1]]))
            else:
                motion = ca.SX.eye(4)
                motion[:3, 3] = q[k] * ca.DM(self.axes[k])
            frames.append(frames[-1] @ ca.DM(self.placements[k]) @ motion)
        pts = ca.horzcat(
            *[frames[j][:3, :3] @ ca.DM(p) + frames[j][:3, 3] for j, p in self._points]
        )
        rot = frames[self._container_joint][:3, :3] @ ca.DM(self._container_local[:3, :3])
        return ca.Function("arm_fk", [q], [pts, rot], ["q"], ["frames", "container_rotation"])

    def fk_casadi(self) -> ca.Function:
        return self._fk

    def _reach_bound(self) -> float:
        """Largest distance of any point (capsule ends, container centre) from reach_centre:
        the sum of the lengths of the chain from the first joint on, a sound bound."""
        lengths = [np.linalg.norm(self.placements[k][:3, 3]) for k in range(1, self.n_joints)]
        per_point = []
        for j, p in self._points:
            per_point.append(sum(lengths[: max(j - 1, 0)]) + np.linalg.norm(p))
        radii = max((c.radius for c in self.link_capsules), default=0.0)
        return float(max(per_point)) + radii

    def reach(self, container: ContainerGeometry) -> float:
        return self._arm_reach + container.extent

    # --- inverse kinematics ---------------------------------------------------------------
    def _residual(self, q: np.ndarray, pos: np.ndarray, yaw: np.ndarray, axes=None):
        """Batched residual e (m, 6) of a pose [position error, x and y of the container axis
        off its target u (default upright), yaw error about u] and its Jacobian (m, 6, n_joints)
        (geometric, exact for the position and axis rows; the yaw row is exact when the axis is
        on target)."""
        t = self._transforms(q)
        tc = t[:, self._container_joint] @ self._container_local
        p, rot = tc[:, :3, 3], tc[:, :3, :3]
        z = rot[:, :, 2]
        target = container_rotations(yaw, axes)
        u, x_t = target[:, :, 2], target[:, :, 0]
        x = rot[:, :, 0]
        yaw_err = np.arctan2(
            np.einsum("mi,mi->m", _cross(x_t, x), u), np.einsum("mi,mi->m", x_t, x)
        )
        e = np.concatenate([p - pos, (z - u)[:, :2], yaw_err[:, None]], axis=1)
        frames = t[:, 1:]  # (m, n, 4, 4) joint frames
        axes_w = np.einsum("mnij,nj->mni", frames[:, :, :3, :3], self._axes)  # world joint axes
        rev = self._revolute[None, :, None]
        lin = np.where(rev, _cross(axes_w, p[:, None] - frames[:, :, :3, 3]), axes_w)
        tilt = np.where(rev, _cross(axes_w, z[:, None]), 0.0)[..., :2]
        ang = np.where(rev[..., 0], np.einsum("mni,mi->mn", axes_w, u), 0.0)
        jac = np.concatenate([lin, tilt, ang[..., None]], axis=2).transpose(0, 2, 1)
        return e, jac

    def _newton(
        self,
        q,
        pos,
        yaw,
        reference,
        iterations=IK_ITERATIONS,
        groups=None,
        axes=None,
        null_pull=True,
    ):
        """Damped Gauss-Newton on a batch, within the joint limits (a joint at a limit that the
        step would push out is taken out of that step, so the others make up for it); a
        redundant arm's null space pulls towards ``reference`` ((n,) or (m, n)); without
        ``null_pull`` every step is the least-squares one, so a redundant arm converges to about the
        configuration nearest its start (a smooth function of it: see ik_path). ``groups``
        (m,) int: the rows of a group (the seeds of one pose) stop together once any of them
        has converged, so a batch of poses takes the steps that each would take alone. Returns
        q (m, n) and the final residual norms (m,)."""
        q = np.array(q, dtype=float)
        ref = np.broadcast_to(np.asarray(reference, dtype=float), q.shape)
        lo, hi = self.position_lower, self.position_upper
        eye = np.eye(6)
        act = np.arange(len(q))  # the rows still stepping
        norms = np.empty(len(q))  # each row's residual norm at its q
        for it in range(iterations):
            ax = None if axes is None else axes[act]
            e, jac = self._residual(q[act], pos[act], yaw[act], ax)
            err = np.linalg.norm(e, axis=1)
            norms[act] = err
            drift = np.zeros((act.size, self.n_joints))
            if null_pull and self.n_joints > 6 and it < iterations - 10:  # then pure Gauss-Newton
                # the pull towards the reference projected on the null space with a damping of
                # 1e-12 (exact to that): the step's damped projector (1e-6) leaked it into the
                # pose, a residual of 1.4e-7 that held the Panda example's start above IK_TOL
                # until the pull's last iteration (55 steps of 60, 31-35 ms); numpy's pinv
                # (an SVD a row) was as exact and 2 x slower on a batch of 300 poses
                qa, toward = q[act], ref[act] - q[act]
                free = np.ones_like(qa, dtype=bool)
                for _ in range(2):  # the second pass without the joints the limits block
                    jf = jac * free[:, None, :]
                    jft = np.swapaxes(jf, 1, 2)
                    exact = jft @ np.linalg.solve(jf @ jft + 1e-12 * eye, jf)
                    null = free[:, :, None] * np.eye(self.n_joints) - exact
                    drift = (null @ toward[..., None])[..., 0]
                    blocked = ((qa <= lo) & (drift < 0)) | ((qa >= hi) & (drift > 0))
                    if not np.any(blocked):
                        break
                    free &= ~blocked
            # converged: the pose reached and the pull settled (the pose's configuration
            # nearest the reference along its self-motion)
            done = (err < IK_TOL) & (np.abs(drift).max(axis=1) <= IK_NULL_SETTLED)
            if groups is None:
                keep = np.full(act.size, not np.all(done))
            else:
                reached = np.zeros(int(groups.max()) + 1, dtype=bool)
                np.logical_or.at(reached, groups[act], done)
                keep = ~reached[groups[act]]
            if not np.any(keep):
                return q, norms  # no row stepped since its residual above
            act, e, jac, err, drift = act[keep], e[keep], jac[keep], err[keep], drift[keep]
            qa = q[act]
            damp = (1e-6 + np.minimum(err, 1.0) ** 2 * 1e-2)[:, None, None] * eye
            for _ in range(2):  # the second pass without the joints blocked by a limit
                jt = np.swapaxes(jac, 1, 2)
                jjt = jac @ jt + damp
                step = -(jt @ np.linalg.solve(jjt, e[..., None]))[..., 0]
                blocked = ((qa <= lo) & (step < 0)) | ((qa >= hi) & (step > 0))
                if not np.any(blocked):
                    break
                jac = jac * ~blocked[:, None, :]
            step += IK_NULL_GAIN * drift
            scale = np.minimum(1.0, 0.5 / np.maximum(np.abs(step).max(axis=1), 1e-12))
            q[act] = np.clip(qa + scale[:, None] * step, lo, hi)
        # out of iterations: the rows that stepped last, at where they ended
        e, _ = self._residual(q[act], pos[act], yaw[act], None if axes is None else axes[act])
        norms[act] = np.linalg.norm(e, axis=1)
        return q, norms

    def _seeds(self, reference: np.ndarray, count: int, salt: int) -> np.ndarray:
        """(m, count + 2, n) seeds of m poses: each pose's reference (m, n), the robot's
        reference posture and ``count`` random configurations round the pose's reference (the
        same offsets for every pose)."""
        rng = np.random.default_rng(salt)
        lo, hi = self.position_lower, self.position_upper
        span = np.minimum(hi - lo, 2 * math.pi)
        mid = np.clip(reference, lo, hi)[:, None, :]
        rand = np.clip(mid + (rng.random((count, self.n_joints)) - 0.5) * span, lo, hi)
        fixed = np.broadcast_to(np.clip(self.reference, lo, hi), mid.shape)
        return np.concatenate([mid, fixed, rand], axis=1)

    def ik(self, pose: ContainerPose, reference: np.ndarray | None = None) -> np.ndarray:
        """Numerical IK of one upright container pose (ik_batch of one pose); raises
        UnreachableError saying how far the closest configuration found is."""
        pos = np.asarray(pose.position, dtype=float)
        if pos.shape != (3,) or not (np.all(np.isfinite(pos)) and math.isfinite(pose.yaw)):
            raise UnreachableError("container pose must be 3 finite coordinates and a finite yaw")
        q, ok = self.ik_batch(pos[None], np.array([pose.yaw]), reference)
        if ok[0]:
            return q[0]
        e, _ = self._residual(q, pos[None], np.array([pose.yaw]))
        raise UnreachableError(
            f"no configuration within the joint limits holds the container upright there: the "
            f"closest found is {np.linalg.norm(e[0, :3]) * 1000:.1f} mm away and tilts "
            f"{math.degrees(math.asin(min(np.linalg.norm(e[0, 3:5]), 1.0))):.1f} deg"
        )

    def ik_batch(
        self, positions: np.ndarray, yaws: np.ndarray, reference: np.ndarray | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """Robot.ik_batch: damped Gauss-Newton of every pose from its reference, the robot's
        reference posture and IK_SEEDS random seeds at once, then, for the poses none reached,
        from 4 x as many for twice as long; each pose's solution nearest its reference
        (default: the robot's reference posture), polished by 5 steps. The same answers as
        one ik() a pose, about 40 x faster for 1000 poses of the Panda."""
        pos = np.atleast_2d(np.asarray(positions, dtype=float))
        yaw = np.atleast_1d(np.asarray(yaws, dtype=float))
        m = len(pos)
        ref = self.reference if reference is None else np.asarray(reference, dtype=float)
        ref = np.broadcast_to(ref, (m, self.n_joints)).astype(float)
        q = np.array(ref)
        ok = np.zeros(m, dtype=bool)
        best_err = np.full(m, np.inf)
        todo = np.arange(m)
        for count, iterations, salt in (
            (IK_SEEDS, IK_ITERATIONS, 0),
            (4 * IK_SEEDS, 2 * IK_ITERATIONS, 1),
        ):
            if not todo.size:
                break
            seeds = self._seeds(ref[todo], count, salt)  # (k, s, n)
            k, s = seeds.shape[:2]
            rows = np.repeat(todo, s)
            qs, err = self._newton(
                seeds.reshape(k * s, -1),
                pos[rows],
                yaw[rows],
                ref[rows],
                iterations,
                groups=np.repeat(np.arange(k), s),
            )
            qs, err = qs.reshape(k, s, -1), err.reshape(k, s)
            dist = np.sum((qs - ref[todo][:, None]) ** 2, axis=2)
            pick = np.argmin(np.where(err < 1e-8, dist, np.inf), axis=1)
            found = err[np.arange(k), pick] < 1e-8
            closest = np.argmin(err, axis=1)
            pick = np.where(found, pick, closest)
            chosen = qs[np.arange(k), pick]
            better = err[np.arange(k), pick] < best_err[todo]
            q[todo[better]] = chosen[better]
            best_err[todo[better]] = err[np.arange(k), pick][better]
            ok[todo[found]] = True
            todo = todo[~found]
        done = np.flatnonzero(ok)
        if done.size:
            q[done] = self._newton(
                q[done], pos[done], yaw[done], ref[done], 5, groups=np.arange(done.size)
            )[0]
        return q, ok

    def ik_near(
        self, positions: np.ndarray, yaws: np.ndarray, references: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """Robot.ik_near: one batched Gauss-Newton, each pose from its own reference; a pose
        that IK_NEAR_ITERATIONS do not reach is not on that reference's branch nearby."""
        ref = np.clip(np.asarray(references, dtype=float), self.position_lower, self.position_upper)
        if not len(ref):
            return ref, np.zeros(0, dtype=bool)
        pos, yaw = np.asarray(positions, float), np.asarray(yaws, float)
        q, err = self._newton(ref, pos, yaw, ref, IK_NEAR_ITERATIONS)
        return q, err < 1e-8

    def ik_path(
        self, positions: np.ndarray, yaws: np.ndarray, reference=None, axes=None, seed=None
    ) -> np.ndarray:
        """IK of a path of container poses on one branch: every IK_COARSE-th pose in sequence,
        each from the one before (the first from the upright IK nearest ``reference``), then
        every pose from the interpolation of those. ``axes`` (m, 3): the container axis of each
        pose (default upright). With ``seed`` (m, n_joints), every pose from its seed at once
        first (one batched Gauss-Newton, about 4 x faster on a shaped path): kept when every pose
        converges within IK_SEED_REACH of its seed and no step between samples passes
        IK_SEED_STEP x the seed's largest (so the path stays on the seed's branch), else the
        sequence above. From a seed every step is the least-squares one (no pull of the null
        space), so a redundant arm ends at about the configuration nearest its seed, a smooth
        function of the seed: the Panda's shaped path follows its shaped joint path. (With the
        pull towards the seed stopped at convergence, the null space moved from pose to pose
        by whatever each pose's last steps left, and the Panda example's shaped path broke its
        acceleration limits 1.41 x, its jerk limits up to 36 x.)"""
        pos = np.atleast_2d(np.asarray(positions, dtype=float))
        yaw = np.atleast_1d(np.asarray(yaws, dtype=float))
        u = None if axes is None else np.atleast_2d(np.asarray(axes, dtype=float))
        if not (np.all(np.isfinite(pos)) and np.all(np.isfinite(yaw))) or (
            u is not None and not np.all(np.isfinite(u))
        ):
            raise UnreachableError("container pose must be finite")
        n = pos.shape[0]
        if seed is not None and self.ik_seeded:
            out = self._from_seed(pos, yaw, u, np.asarray(seed, dtype=float))
            if out is not None:
                return out
        idx = np.unique(np.r_[np.arange(0, n, IK_COARSE), n - 1])
        q0 = self.ik(ContainerPose(pos[idx[0]], float(yaw[idx[0]])), reference)
        if u is not None:  # the first pose may be tilted: from its upright solution
            q0, err = self._newton(q0[None], pos[:1], yaw[:1], q0, axes=u[:1])
            if err[0] > 1e-8:
                raise UnreachableError(f"the first pose of the path is not reached ({err[0]:.1e})")
            q0 = q0[0]
        q = [q0]
        for i in idx[1:]:
            ui = None if u is None else u[i : i + 1]
            qi, err = self._newton(q[-1][None], pos[i][None], yaw[i : i + 1], q[-1], axes=ui)
            if err[0] > 1e-8:
                raise UnreachableError(
                    f"pose {i} of the path ({', '.join(f'{v:.3f}' for v in pos[i])}) m is not "
                    f"reached on the branch of the path ({err[0]:.1e} residual)"
                )
            q.append(qi[0])
        coarse = np.array(q)
        seed = np.stack(
            [np.interp(np.arange(n), idx, coarse[:, k]) for k in range(self.n_joints)], 1
        )
        out, err = self._newton(seed, pos, yaw, seed, axes=u)
        bad = np.flatnonzero(err > 1e-8)
        if bad.size:
            i = int(bad[0])
            raise UnreachableError(f"pose {i} of the path is not reached ({err[i]:.1e} residual)")
        return out

    @property
    def ik_seeded(self) -> bool:
        """Whether ik_path starts from its seed (every URDF arm does)."""
        return True

    def _from_seed(self, pos, yaw, axes, seed: np.ndarray) -> np.ndarray | None:
        """ik_path's batched Gauss-Newton of every pose from its seed, or None (see there)."""
        if seed.shape != (pos.shape[0], self.n_joints) or not np.all(np.isfinite(seed)):
            return None
        seed = np.clip(seed, self.position_lower, self.position_upper)
        q, err = self._newton(seed, pos, yaw, seed, axes=axes, null_pull=False)
        if np.any(err > 1e-8) or np.abs(q - seed).max() > IK_SEED_REACH:
            return None
        if len(q) > 1:
            allowed = IK_SEED_STEP * max(float(np.abs(np.diff(seed, axis=0)).max()), 1e-3)
            if float(np.abs(np.diff(q, axis=0)).max()) > allowed:
                return None
        return q
