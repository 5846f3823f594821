"""Standard Denavit-Hartenberg chains: A_i = Rz(theta) Tz(d) Tx(a) Rx(alpha) (seed 000 eq. 9).

The same chain in three independent forms: CasADi (symbolic, for the NLP), numpy (batched, for
dense verification) and a pinocchio model (the reference the other two are checked against).
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np


@dataclass(frozen=True)
class DHRow:
    """alpha [rad], d [m], a [m], theta_offset [rad] of one revolute joint."""

    alpha: float
    d: float
    a: float
    theta_offset: float = 0.0


def transforms_casadi(rows: tuple[DHRow, ...], q) -> list:
    """Frames 0..n as 4x4 CasADi matrices; q: (n,) joint angles [rad] (SX or MX)."""
    out = [ca.SX.eye(4) if isinstance(q, ca.SX) else ca.MX.eye(4)]
    for i, row in enumerate(rows):
        th = q[i] + row.theta_offset
        ct, st = ca.cos(th), ca.sin(th)
        ca_, sa = np.cos(row.alpha), np.sin(row.alpha)
        a_i = ca.vertcat(
            ca.horzcat(ct, -st * ca_, st * sa, row.a * ct),
            ca.horzcat(st, ct * ca_, -ct * sa, row.a * st),
            ca.horzcat(0, sa, ca_, row.d),
            ca.horzcat(0, 0, 0, 1),
        )
        out.append(out[-1] @ a_i)
    return out


def transforms_numpy(rows: tuple[DHRow, ...], q: np.ndarray) -> np.ndarray:
    """Frames 0..n for a batch: q (m, n) [rad] -> (m, n + 1, 4, 4)."""
    q = np.atleast_2d(np.asarray(q, dtype=float))
    m = q.shape[0]
    out = np.empty((m, len(rows) + 1, 4, 4))
    out[:, 0] = np.eye(4)
    for i, row in enumerate(rows):
        th = q[:, i] + row.theta_offset
        ct, st = np.cos(th), np.sin(th)
        ca_, sa = np.cos(row.alpha), np.sin(row.alpha)
        a_i = np.zeros((m, 4, 4))
        a_i[:, 0, 0], a_i[:, 0, 1], a_i[:, 0, 2], a_i[:, 0, 3] = ct, -st * ca_, st * sa, row.a * ct
        a_i[:, 1, 0], a_i[:, 1, 1], a_i[:, 1, 2], a_i[:, 1, 3] = st, ct * ca_, -ct * sa, row.a * st
        a_i[:, 2, 1], a_i[:, 2, 2], a_i[:, 2, 3] = sa, ca_, row.d
        a_i[:, 3, 3] = 1.0
        out[:, i + 1] = out[:, i] @ a_i
    return out


def pinocchio_model(rows: tuple[DHRow, ...]):
    """A pinocchio model of the chain: one revolute-z joint per row, placed by the previous row's
    fixed part Tz(d) Tx(a) Rx(alpha); frame ``dh{i}`` is DH frame i."""
    import pinocchio as pin

    model = pin.Model()
    parent = 0
    placement = pin.SE3.Identity()
    for i, row in enumerate(rows):
        joint_placement = placement * pin.SE3(_rz(row.theta_offset), np.zeros(3))
        parent = model.addJoint(parent, pin.JointModelRZ(), joint_placement, f"j{i + 1}")
        rot = _rx(row.alpha)
        placement = pin.SE3(rot, np.array([row.a, 0.0, row.d]))
        model.addFrame(pin.Frame(f"dh{i + 1}", parent, placement, pin.FrameType.OP_FRAME))
    return model


def _rx(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def _rz(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
