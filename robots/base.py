"""The robot protocol that planner/ relies on, and the small types it speaks in.

A robot carries an upright container. Its kinematics are exposed twice: as CasADi functions
(symbolic, for the NLP) and as batched numpy (for dense verification); a new robot (e.g. a URDF
through pinocchio) implements this protocol and nothing in planner/ changes.
"""

from __future__ import annotations

from dataclasses import dataclass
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
    """A robot capsule between the origins of two kinematic frames. radius [m]."""

    name: str
    frame_a: int
    frame_b: int
    radius: float


@dataclass(frozen=True)
class ContainerGeometry:
    """The carried container: radius [m], height [m]; its centre is the container frame origin."""

    radius: float = 0.075
    height: float = 0.25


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


@runtime_checkable
class Robot(Protocol):
    """What planner/ needs of a robot arm (all arrays over the active joints)."""

    name: str
    joint_names: tuple[str, ...]
    position_lower: np.ndarray  # (n_joints,) [rad]
    position_upper: np.ndarray  # (n_joints,) [rad]
    velocity_limits: np.ndarray  # (n_joints,) [rad/s]
    jerk_limits: np.ndarray  # (n_joints,) [rad/s^3]
    link_capsules: tuple[LinkCapsule, ...]
    container: ContainerGeometry
    hand_length: float  # [m] wrist centre to container centre, horizontal when upright
    reach_centre: np.ndarray  # (3,) [m] every robot capsule stays within reach_radius of it
    reach_radius: float  # [m]
    wrist_index: int  # index of the wrist centre in Kinematics.frames

    @property
    def n_joints(self) -> int: ...

    @property
    def capsule_names(self) -> tuple[str, ...]:
        """Names of the robot capsules, the container last, in the order of ``capsules``."""

    def fk_casadi(self) -> ca.Function:
        """q (n_joints,) -> frames (3, n_frames) [m], container_rotation (3, 3)."""

    def fk(self, q: np.ndarray) -> Kinematics:
        """q: (m, n_joints) or (n_joints,) [rad]."""

    def ik(self, pose: ContainerPose, reference: np.ndarray | None = None) -> np.ndarray:
        """Joint configuration (n_joints,) [rad] of an upright container pose, on the branch
        nearest ``reference``; raises UnreachableError naming what is wrong."""

    def ik_path(self, positions: np.ndarray, yaws: np.ndarray, reference=None) -> np.ndarray:
        """IK of a path of upright poses (m, 3), (m,) -> (m, n_joints), on one branch."""

    def capsules_casadi(self, q) -> list[tuple]:
        """Every robot capsule for a symbolic q: [(a (3,), b (3,), radius [m]), ...], the same
        order as ``capsules``."""

    def capsules(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Every robot capsule, the container included, for a batch q (m, n_joints):
        a (m, k, 3), b (m, k, 3) [m], radii (k,) [m]."""
