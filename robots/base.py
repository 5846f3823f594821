"""The robot protocol that planner/ relies on, and the small types it speaks in.

A robot carries a container, upright unless a tilt is asked for. Its kinematics are exposed
twice: as CasADi functions (symbolic, for the NLP) and as batched numpy (for dense
verification); a new robot (e.g. a URDF through pinocchio) implements this protocol and nothing
in planner/ changes.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from functools import cached_property
from typing import Protocol, runtime_checkable

import casadi as ca
import numpy as np


class UnreachableError(ValueError):
    """A container pose that no configuration within the joint limits reaches.

    ``joint`` names the joint at fault when one is (a limit), ``None`` when the pose is out of
    the arm's reach.
    """

    def __init__(self, message: str, joint: str | None = None):
        super().__init__(message)
        self.joint = joint


@dataclass(frozen=True)
class LinkCapsule:
    """A robot capsule between the origins of two kinematic frames, given as their indices in
    ``Kinematics.frames`` (and the columns of ``fk_casadi``'s frames). radius [m]."""

    name: str
    frame_a: int
    frame_b: int
    radius: float


@dataclass(frozen=True)
class ContainerGeometry:
    """The carried container: radius [m], height [m] of its wall; its centre is the container
    frame origin (the slosh pendulum's pivot). The default is the seed 000 cup."""

    radius: float = 0.075
    height: float = 0.25

    @property
    def half_segment(self) -> float:
        """Half the length [m] of the segment of the capsule that encloses the cylinder: shorter
        than the cylinder by one radius at each end (the rim corners stand out by
        (sqrt 2 - 1) r); zero for a squat container, whose capsule is a sphere."""
        return max(0.5 * self.height - self.radius, 0.0)

    @property
    def extent(self) -> float:
        """Largest distance [m] of the capsule's surface from the container centre."""
        return self.half_segment + self.radius


@dataclass(frozen=True)
class ContainerPose:
    """position: (3,) container centre in the world [m]; yaw: heading about world z [rad]."""

    position: np.ndarray
    yaw: float


@dataclass(frozen=True)
class Kinematics:
    """Batched forward kinematics.

    frames: (m, n_frames, 3) origins of the frames the capsules use [m];
    container_rotation: (m, 3, 3) container frame in the world (column 2 is the container axis).
    """

    frames: np.ndarray
    container_rotation: np.ndarray

    @property
    def container_position(self) -> np.ndarray:
        """(m, 3) [m]"""
        return self.frames[:, -1]

    @property
    def tilt(self) -> np.ndarray:
        """(m,) angle of the container axis off the world z axis [rad]."""
        return np.arccos(np.clip(self.container_rotation[:, 2, 2], -1.0, 1.0))

    @property
    def yaw(self) -> np.ndarray:
        """(m,) heading of the container's x axis in the world xy plane [rad]."""
        return np.arctan2(self.container_rotation[:, 1, 0], self.container_rotation[:, 0, 0])


def container_rotations(yaws: np.ndarray, axes: np.ndarray | None = None) -> np.ndarray:
    """(m, 3, 3) container frames of a heading ``yaws`` (m,) [rad] whose axis is tilted to the
    unit vectors ``axes`` (m, 3) (default upright) by the smallest rotation, about the horizontal
    line normal to both: R = Rot(z -> u) Rz(yaw).

    Rot(z -> u) is seed 001 eq. 15, Rz(phi) Ry(-theta) Rz(-phi) with theta the tilt and phi the
    azimuth of eq. 14 (tests/robots/test_tilt_ik.py checks that they agree); written with
    Rodrigues' formula, I c + [s k]x + (s k)(s k)^T / (1 + c) with s k = (-u_y, u_x, 0), which
    has no singularity at upright (theta = 0, phi undefined) as eq. 15's Rz(-phi) intends."""
    yaw = np.atleast_1d(np.asarray(yaws, dtype=float))
    c, s = np.cos(yaw), np.sin(yaw)
    rz = np.zeros((yaw.size, 3, 3))
    rz[:, 0, 0], rz[:, 0, 1], rz[:, 1, 0], rz[:, 1, 1], rz[:, 2, 2] = c, -s, s, c, 1.0
    if axes is None:
        return rz
    u = np.asarray(axes, dtype=float).reshape(-1, 3)
    ux, uy, uz = u[:, 0], u[:, 1], u[:, 2]
    tilt = np.zeros((u.shape[0], 3, 3))
    w = 1.0 / (1.0 + uz)
    tilt[:, 0, 0], tilt[:, 0, 1], tilt[:, 0, 2] = uz + w * uy**2, -w * ux * uy, ux
    tilt[:, 1, 0], tilt[:, 1, 1], tilt[:, 1, 2] = -w * ux * uy, uz + w * ux**2, uy
    tilt[:, 2, 0], tilt[:, 2, 1], tilt[:, 2, 2] = -ux, -uy, uz
    return tilt @ rz


@runtime_checkable
class Robot(Protocol):
    """What planner/ needs of a robot arm (all arrays over the active joints).

    The container is not part of the robot: its capsule comes from the request
    (``ContainerGeometry``) and is placed at the container frame that the FK gives.
    """

    name: str
    joint_names: tuple[str, ...]
    frame_names: tuple[str, ...]  # the frames of Kinematics.frames, the container frame last
    position_lower: np.ndarray  # (n_joints,) [rad]
    position_upper: np.ndarray  # (n_joints,) [rad]
    velocity_limits: np.ndarray  # (n_joints,) [rad/s]
    jerk_limits: np.ndarray  # (n_joints,) [rad/s^3]
    acceleration_limits: np.ndarray  # (n_joints,) [rad/s^2], inf where none
    default_segments: int  # cubic segments of the NLP when the request gives none
    link_capsules: tuple[LinkCapsule, ...]
    hand_length: float  # [m] wrist centre to container centre, horizontal when upright
    reach_centre: np.ndarray  # (3,) [m] every robot capsule stays within reach(c) of it
    wrist_index: int  # index of the wrist centre in Kinematics.frames
    ik_seeded: bool  # whether ik_path starts from its ``seed`` (else a caller need not make one)

    @property
    def n_joints(self) -> int: ...

    @property
    def capsule_names(self) -> tuple[str, ...]:
        """Names of the robot capsules, the container last, in the order of ``capsules``."""

    def reach(self, container: ContainerGeometry) -> float:
        """Radius [m] round ``reach_centre`` that no capsule (``container``'s included) leaves."""

    def fk_casadi(self) -> ca.Function:
        """q (n_joints,) -> frames (3, n_frames) [m], container_rotation (3, 3)."""

    def fk(self, q: np.ndarray) -> Kinematics:
        """q: (m, n_joints) or (n_joints,) [rad]."""

    def ik(self, pose: ContainerPose, reference: np.ndarray | None = None) -> np.ndarray:
        """Joint configuration (n_joints,) [rad] of an upright container pose, on the branch
        nearest ``reference``; raises UnreachableError naming what is wrong."""

    def ik_batch(
        self, positions: np.ndarray, yaws: np.ndarray, reference: np.ndarray | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """ik() of independent upright poses (m, 3) [m], (m,) [rad] at once, each on the branch
        nearest ``reference`` ((n_joints,) or (m, n_joints) [rad]): q (m, n_joints) [rad] and
        ok (m,) bool (False where the pose is not reached; q is then the closest found, or NaN
        from an arm whose IK finds none)."""

    def ik_path(
        self, positions: np.ndarray, yaws: np.ndarray, reference=None, axes=None, seed=None
    ) -> np.ndarray:
        """IK of a path of container poses (m, 3), (m,) -> (m, n_joints), on one branch; the
        container axis is ``axes`` (m, 3) (unit vectors, default upright: the world z axis),
        reached by the smallest rotation from upright (:func:`container_rotations`). ``seed``
        (m, n_joints) [rad]: a joint path near the answer on that branch (a numerical IK may
        start there; one it does not lead to a continuous path is ignored)."""

    def ik_near(
        self, positions: np.ndarray, yaws: np.ndarray, references: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """Local IK of independent upright poses (m, 3) [m], (m,) [rad], each from its own
        reference (m, n_joints) [rad], with no restarts: q (m, n_joints) [rad] and ok (m,) bool
        (False where the pose is not reached on its reference's branch). For searches that
        grow a path pose by pose (planner.search)."""

    @property
    def floor_ends(self) -> np.ndarray:
        """(k, 2) bool: the capsule ends (a, b) that the floor is checked against."""

    @property
    def digest(self) -> str:
        """A hash of what a compiled NLP bakes in of this robot (its kinematics and capsules):
        the key of its builds in planner.cache, equal for two instances of one model."""

    def describe(self) -> dict:
        """base_frame, tool_frame, mount (robots.urdf.Mount), limit_sources {kind: text}."""

    def lowest(self, a: np.ndarray, b: np.ndarray, radii: np.ndarray) -> np.ndarray:
        """(..., k) lowest point [m] of each capsule over its floor-checked ends."""

    def capsules_casadi(self, q, radius, half) -> list[tuple]:
        """Every capsule for a symbolic q: [(a (3,), b (3,), radius [m]), ...], the same order
        as ``capsules``; the container's ``radius`` and ``half`` segment [m] may be symbols."""

    def capsules(
        self, q: np.ndarray, container: ContainerGeometry
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Every capsule, ``container`` last, for a batch q (m, n_joints):
        a (m, k, 3), b (m, k, 3) [m], radii (k,) [m]."""


class CapsuleArm:
    """The capsule methods of :class:`Robot`, shared by every arm: link capsules between FK frame
    origins, and the container's capsule along the container frame's z axis (seed 000's cup
    or the request's container)."""

    link_capsules: tuple[LinkCapsule, ...]
    ik_seeded = False  # an analytic IK needs no seed

    @property
    def capsule_names(self) -> tuple[str, ...]:
        return tuple(c.name for c in self.link_capsules) + ("container",)

    @cached_property
    def digest(self) -> str:
        """sha256 of the FK's CasADi graph (serialised: every joint placement, axis and fixed
        transform), the link capsules, the floor-checked ends and the joint names."""
        text = "\n".join(
            [
                self.fk_casadi().serialize(),
                repr(self.link_capsules),
                repr(self.floor_ends.tolist()),
                repr(tuple(self.joint_names)),
            ]
        )
        return hashlib.sha256(text.encode()).hexdigest()[:16]

    def ik_batch(
        self, positions: np.ndarray, yaws: np.ndarray, reference: np.ndarray | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """Robot.ik_batch by one ik() a pose (an arm with a batched IK overrides it)."""
        pos = np.atleast_2d(np.asarray(positions, dtype=float))
        refs = [reference] * len(pos) if reference is None or np.ndim(reference) == 1 else reference
        return self._one_by_one(
            pos, np.atleast_1d(yaws), refs, np.full((len(pos), self.n_joints), np.nan)
        )

    def ik_near(
        self, positions: np.ndarray, yaws: np.ndarray, references: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """Robot.ik_near by one ik() a pose (an arm with a batched IK overrides it)."""
        refs = np.array(references, dtype=float)
        return self._one_by_one(positions, yaws, refs, refs.copy())

    def _one_by_one(self, positions, yaws, references, q: np.ndarray):
        """ik() of each pose from its reference into q (m, n_joints), left as it is where the
        pose is not reached: (q, ok (m,))."""
        ok = np.zeros(len(q), dtype=bool)
        for i, (p, yaw) in enumerate(zip(positions, yaws, strict=True)):
            try:
                q[i] = self.ik(ContainerPose(p, float(yaw)), reference=references[i])
                ok[i] = True
            except UnreachableError:
                pass
        return q, ok

    @cached_property
    def floor_ends(self) -> np.ndarray:
        """(k, 2) which capsule ends (a, b; the container last) the floor is checked against:
        those whose height moves by more than their capsule's radius over the joint ranges. An
        end that stays at the base's height (the shoulder of an arm standing on its base, whose
        collision geometry reaches the mounting plane) cannot be lowered by any motion, so the
        NLP, the dense check and the start/goal check all leave it out."""
        rng = np.random.default_rng(0)
        q = rng.uniform(self.position_lower, self.position_upper, (64, len(self.joint_names)))
        a, b, radii = self.capsules(q, ContainerGeometry())
        return np.stack([np.ptp(a[..., 2], axis=0), np.ptp(b[..., 2], axis=0)], 1) > radii[:, None]

    def lowest(self, a: np.ndarray, b: np.ndarray, radii: np.ndarray) -> np.ndarray:
        """(..., k) lowest point [m] of each capsule over its floor-checked ends (inf: none)."""
        ends = self.floor_ends
        za = np.where(ends[:, 0], a[..., 2], np.inf)
        zb = np.where(ends[:, 1], b[..., 2], np.inf)
        return np.minimum(za, zb) - radii

    def capsules_casadi(self, q, radius, half) -> list[tuple]:
        frames, rot = self.fk_casadi()(q)
        out = [(frames[:, c.frame_a], frames[:, c.frame_b], c.radius) for c in self.link_capsules]
        centre, axis = frames[:, -1], rot[:, 2]
        return out + [(centre - half * axis, centre + half * axis, radius)]

    def capsules(
        self, q: np.ndarray, container: ContainerGeometry
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        kin = self.fk(q)
        a = [kin.frames[:, c.frame_a] for c in self.link_capsules]
        b = [kin.frames[:, c.frame_b] for c in self.link_capsules]
        half = container.half_segment * kin.container_rotation[:, :, 2]
        centre = kin.container_position
        radii = np.array([c.radius for c in self.link_capsules] + [container.radius])
        return np.stack(a + [centre - half], axis=1), np.stack(b + [centre + half], axis=1), radii
