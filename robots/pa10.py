"""Mitsubishi PA10-7C (seed 000 Tables 1-2) with S3 locked at 0: six active joints.

Frames are the standard DH frames 0..7 of seed 000 Table 2. The wrist centre is the origin of
frame 5, the container centre the origin of frame 7 (0.2 m beyond the wrist along the last link,
the W2 axis z7). The container frame has x along z7 (its yaw is the heading of the last link) and
its axis z along x7, so the container is upright when x7 is the world z axis and the last link is
horizontal.
"""

from __future__ import annotations

import math

import casadi as ca
import numpy as np

from robots import dh
from robots.base import (
    CapsuleArm,
    ContainerGeometry,
    ContainerPose,
    Kinematics,
    LinkCapsule,
    UnreachableError,
    container_rotations,
)

DH_ROWS = (
    dh.DHRow(math.pi / 2, 0.315, 0.0),  # S1
    dh.DHRow(-math.pi / 2, 0.0, 0.0),  # S2
    dh.DHRow(math.pi / 2, 0.45, 0.0),  # S3 (locked at 0)
    dh.DHRow(-math.pi / 2, 0.0, 0.0),  # E1
    dh.DHRow(math.pi / 2, 0.5, 0.0),  # E2
    dh.DHRow(-math.pi / 2, 0.0, 0.0),  # W1
    dh.DHRow(0.0, 0.2, 0.0),  # W2
)
ACTIVE = (0, 1, 3, 4, 5, 6)  # indices of S1, S2, E1, E2, W1, W2 in the 7-joint chain
L1, L2, L3, HAND = 0.315, 0.45, 0.5, 0.2
# container frame in frame 7: columns x_c = z7, y_c = -y7, z_c = x7
R7C = np.array([[0.0, 0.0, 1.0], [0.0, -1.0, 0.0], [1.0, 0.0, 0.0]])
CAPSULE_FRAMES = (1, 3, 5, 7)  # the DH frames whose origins the capsules join


def _full(q):
    """Insert the locked S3 = 0 into active joint angles (casadi or numpy, last axis)."""
    if isinstance(q, (ca.SX, ca.MX)):
        return ca.vertcat(q[0], q[1], 0, q[2], q[3], q[4], q[5])
    q = np.asarray(q, dtype=float)
    return np.insert(q, 2, 0.0, axis=-1)


def _arm(pos: np.ndarray, rot: np.ndarray):
    """Position IK of container poses (m, 3) with rotations (m, 3, 3), elbow-up (seed 000 eqs.
    11-12): S1, S2, E1 (m,) [rad] (E1 NaN where the wrist is out of reach), the wrist's
    rotation 4R7 (m, 3, 3) (eq. 13) and the wrist's distance from the shoulder (m,) [m]."""
    w = pos - HAND * rot[:, :, 0]
    xw, yw, zw = w[:, 0], w[:, 1], w[:, 2]
    r = np.hypot(xw, yw)
    d = (r**2 + (zw - L1) ** 2 - L2**2 - L3**2) / (2 * L2 * L3)
    d = np.where((d < -1.0) | (d > 1.0) | (r < 1e-9), np.nan, d)
    q1 = np.arctan2(yw, xw)
    q4 = -np.arccos(d)
    q2 = np.arctan2(zw - L1, r) - np.arctan2(L3 * np.sin(q4), L2 + L3 * np.cos(q4)) - math.pi / 2
    zeros = np.zeros_like(q1)
    r04 = dh.transforms_numpy(DH_ROWS[:4], np.stack([q1, q2, zeros, q4], axis=1))[:, 4, :3, :3]
    r47 = np.swapaxes(r04, 1, 2) @ rot @ R7C.T
    return q1, q2, q4, r47, np.sqrt(r**2 + (zw - L1) ** 2)


def _within(q, lo, hi) -> np.ndarray:
    return (q >= lo - 1e-12) & (q <= hi + 1e-12)


def _wrist(r47: np.ndarray, sign: float, e2_ref):
    """E2, W1, W2 (m,) [rad] of the wrist branch ``sign`` (eqs. 14-16, see PA10.ik_path); where
    the wrist is singular only E2 + W2 is determined, and E2 is kept at ``e2_ref``."""
    q6 = sign * np.arccos(np.clip(r47[:, 2, 2], -1.0, 1.0))
    q5 = np.arctan2(-sign * r47[:, 1, 2], -sign * r47[:, 0, 2])
    q7 = np.arctan2(-sign * r47[:, 2, 1], sign * r47[:, 2, 0])
    singular = np.abs(np.sin(q6)) < 1e-9
    if np.any(singular):
        total = np.arctan2(r47[:, 1, 0], r47[:, 0, 0])
        q5 = np.where(singular, e2_ref, q5)
        q7 = np.where(singular, total - q5, q7)
    return q5, q6, q7


class PA10(CapsuleArm):
    """The PA10-7C carrying an upright cylindrical container; implements robots.base.Robot."""

    name = "pa10"
    joint_names = ("S1", "S2", "E1", "E2", "W1", "W2")
    position_upper = np.radians([177.0, 91.0, 137.0, 255.0, 165.0, 360.0])  # seed 000 Table 1
    position_lower = -position_upper
    velocity_limits = np.array([1.0, 1.0, 2.0, 2 * math.pi, 2 * math.pi, 2 * math.pi])
    jerk_limits = np.full(6, 15.0)  # seed 000: "15 m/s^3", i.e. rad/s^3 on every joint
    acceleration_limits = np.full(6, np.inf)  # seed 000 bounds none
    default_segments = 6  # seed 000
    hand_length = HAND
    reach_centre = np.array([0.0, 0.0, L1])  # the shoulder
    wrist_index = CAPSULE_FRAMES.index(5)
    frame_names = tuple(f"dh{i}" for i in CAPSULE_FRAMES[:-1]) + ("container",)
    # between the origins of DH frames 1-3, 3-5 and 5-7 (columns of Kinematics.frames)
    link_capsules = (
        LinkCapsule("upper_arm", 0, 1, 0.06),
        LinkCapsule("forearm", 1, 2, 0.05),
        LinkCapsule("hand", 2, 3, 0.04),
    )

    def __init__(self):
        q = ca.SX.sym("q", 6)
        frames = dh.transforms_casadi(DH_ROWS, _full(q))
        pos = ca.horzcat(*[frames[i][:3, 3] for i in CAPSULE_FRAMES])
        rot = frames[7][:3, :3] @ ca.DM(R7C)
        self._fk = ca.Function("pa10_fk", [q], [pos, rot], ["q"], ["frames", "container_rotation"])

    @property
    def n_joints(self) -> int:
        return 6

    def describe(self) -> dict:
        from robots.urdf import Mount

        return {
            "base_frame": "dh0",
            "tool_frame": "dh7",
            "mount": Mount(rpy=(math.pi, -math.pi / 2, 0.0)),  # R7C: x_c = z7, y_c = -y7, z_c = x7
            "limit_sources": {
                "position": "seed 000 Table 1",
                "velocity": "seed 000 Table 1",
                "acceleration": "none (seed 000 bounds none)",
                "jerk": "seed 000: 15 rad/s^3 on every joint",
            },
        }

    def reach(self, container: ContainerGeometry) -> float:
        """Shoulder to wrist, wrist to container centre (the hand is perpendicular to the
        container axis), then the container capsule's far end."""
        return L2 + L3 + math.hypot(HAND, container.half_segment) + container.radius

    def fk_casadi(self) -> ca.Function:
        return self._fk

    def fk(self, q: np.ndarray) -> Kinematics:
        t = dh.transforms_numpy(DH_ROWS, _full(np.atleast_2d(q)))
        return Kinematics(
            frames=t[:, list(CAPSULE_FRAMES)][..., :3, 3], container_rotation=t[:, 7, :3, :3] @ R7C
        )

    def wrist_position(self, pose: ContainerPose) -> np.ndarray:
        """Wrist centre (frame 5 origin) of an upright container pose [m]."""
        heading = np.array([math.cos(pose.yaw), math.sin(pose.yaw), 0.0])
        return np.asarray(pose.position, dtype=float) - HAND * heading

    def ik(self, pose: ContainerPose, reference: np.ndarray | None = None) -> np.ndarray:
        """Analytic IK of one upright container pose; see :meth:`ik_path`."""
        pos = np.asarray(pose.position, dtype=float)
        if pos.shape != (3,):
            raise UnreachableError(f"container position must have 3 values, got {pos.size}")
        return self.ik_path(pos[None], np.array([pose.yaw]), reference)[0]

    def ik_path(
        self, positions: np.ndarray, yaws: np.ndarray, reference=None, axes=None, seed=None
    ) -> np.ndarray:
        """Analytic IK of a path of container poses (seed 000 eqs. 11-16), elbow-up (``seed``
        is not needed and not used).

        positions: (m, 3) [m]; yaws: (m,) [rad]; axes: (m, 3) unit container axes (default
        upright; robots.base.container_rotations); returns (m, 6) [rad]. The wrist centre is
        HAND behind the container centre along the container's x axis (horizontal when upright).
        Position: S1 = atan2(y_w, x_w), E1 = -acos(D) (E1 < 0), S2 from eq. 11 with the printed
        "mu/2" read as pi/2 (S2 < 0). Orientation: 4R7 = (0R4)^T 0R7 (eq. 13) is
        Rz(E2) Ry(-W1) Rz(W2) for this DH table, so for either wrist branch s = +-1
        W1 = s acos(4R7[3,3]), E2 = atan2(-s 4R7[2,3], -s 4R7[1,3]),
        W2 = atan2(-s 4R7[3,2], s 4R7[3,1])
        (eqs. 14-16 up to their +-pi). The branch and the 2 pi shifts of E2 and W2 are those within
        the limits nearest ``reference`` (default zero) at the first pose; along the path every
        joint is unwrapped, so consecutive samples stay on one branch.
        """
        pos = np.atleast_2d(np.asarray(positions, dtype=float))
        yaw = np.atleast_1d(np.asarray(yaws, dtype=float))
        if not (np.all(np.isfinite(pos)) and np.all(np.isfinite(yaw))):
            raise UnreachableError("container pose must be finite")
        ref = np.zeros(6) if reference is None else np.asarray(reference, dtype=float)
        if axes is not None and not np.all(np.isfinite(axes)):
            raise UnreachableError("container axes must be finite")
        rot = container_rotations(yaw, axes)
        q1, q2, q4, r47, reach = _arm(pos, rot)
        bad = np.flatnonzero(~np.isfinite(q4))
        if bad.size:
            i = int(bad[0])
            w = pos[i] - HAND * rot[i, :, 0]
            raise UnreachableError(
                f"wrist at ({w[0]:.3f}, {w[1]:.3f}, {w[2]:.3f}) m is {reach[i]:.3f} m from the "
                f"shoulder (axis distance {np.hypot(w[0], w[1]):.3f} m); the arm reaches "
                f"{L3 - L2:.3f} to {L2 + L3:.3f} m off the S1 axis"
            )
        q1 = np.unwrap(q1)
        for i, qi in ((0, q1), (1, q2), (2, q4)):
            self._check_limit(i, qi)
        best, best_cost, why = None, math.inf, "W1"
        for sign in (1.0, -1.0):
            q5, q6, q7 = _wrist(r47, sign, ref[3])
            q5, q7 = np.unwrap(q5), np.unwrap(q7)
            q5 += 2 * math.pi * round((ref[3] - q5[0]) / (2 * math.pi))
            q7 += 2 * math.pi * round((ref[5] - q7[0]) / (2 * math.pi))
            q = np.stack([q1, q2, q4, q5, q6, q7], axis=1)
            for j in (3, 5):  # the nearest shift may leave the limits: try the neighbours
                q = self._shift_into_limits(q, j)
            lo, hi = self.position_lower, self.position_upper
            outside = np.any((q < lo - 1e-12) | (q > hi + 1e-12), axis=0)
            if np.any(outside):
                why = self.joint_names[int(np.argmax(outside))]
                continue
            cost = float(np.sum((q[0] - ref) ** 2))
            if cost < best_cost:
                best, best_cost = q, cost
        if best is None:
            raise UnreachableError(
                f"no wrist configuration (E2, W1, W2) within the joint limits (joint {why})", why
            )
        return best

    def ik_near(
        self, positions: np.ndarray, yaws: np.ndarray, references: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """Robot.ik_near, analytic and batched: each pose on the wrist branch, and the 2 pi
        shifts of E2 and W2, nearest its own reference within the limits."""
        pos, ref = np.asarray(positions, dtype=float), np.asarray(references, dtype=float)
        q1, q2, q4, r47, _ = _arm(pos, container_rotations(np.asarray(yaws, dtype=float)))
        lo, hi = self.position_lower, self.position_upper
        q1 = q1 + 2 * math.pi * np.round((ref[:, 0] - q1) / (2 * math.pi))
        best, cost = np.array(ref), np.full(len(ref), np.inf)
        for sign in (1.0, -1.0):
            q5, q6, q7 = _wrist(np.nan_to_num(r47), sign, ref[:, 3])
            q = np.stack([q1, q2, q4, q5, q6, q7], axis=1)
            for j in (3, 5):  # the shift nearest the reference, else its neighbours in limits
                chosen = q[:, j] + 2 * math.pi * np.round((ref[:, j] - q[:, j]) / (2 * math.pi))
                for k in (-1.0, 1.0):
                    shifted = chosen + 2 * math.pi * k
                    use = ~_within(chosen, lo[j], hi[j]) & _within(shifted, lo[j], hi[j])
                    chosen = np.where(use, shifted, chosen)
                q[:, j] = chosen
            inside = np.all(_within(q, lo, hi), axis=1) & np.isfinite(q4)
            c = np.where(inside, np.sum((q - ref) ** 2, axis=1), np.inf)
            better = c < cost
            best[better], cost[better] = q[better], c[better]
        return best, np.isfinite(cost)

    def _shift_into_limits(self, q: np.ndarray, j: int) -> np.ndarray:
        lo, hi = self.position_lower[j], self.position_upper[j]
        for k in (0.0, -1.0, 1.0):
            shifted = q[:, j] + 2 * math.pi * k
            if np.all((shifted >= lo - 1e-12) & (shifted <= hi + 1e-12)):
                q = q.copy()
                q[:, j] = shifted
                return q
        return q

    def _check_limit(self, i: int, values: np.ndarray) -> None:
        lo, hi = self.position_lower[i], self.position_upper[i]
        out = np.flatnonzero((values < lo) | (values > hi))
        if out.size:
            name, value = self.joint_names[i], float(values[out[0]])
            where = f" at pose {out[0]}" if values.size > 1 else ""
            raise UnreachableError(
                f"joint {name} would be {math.degrees(value):.1f} deg{where}, outside its limits "
                f"[{math.degrees(lo):.0f}, {math.degrees(hi):.0f}] deg",
                name,
            )
