"""Capsules and the exact distance between two segments, in numpy (batched) and in CasADi.

Closest points of segments p1 + s d1 and p2 + t d2, s, t in [0, 1], after Ericson, Real-Time
Collision Detection, sec. 5.1.9; the CasADi form uses the same case analysis with if_else, so it
is differentiable wherever the closest points are unique and not at a clamping switch.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

EPS = 1e-24  # [m^2] squared length below which a segment is a point
PARALLEL = 1e-12  # relative |d1 x d2|^2 below which two segments count as parallel


@dataclass(frozen=True)
class Capsule:
    """Segment a-b (3,) [m] swept by a sphere of ``radius`` [m]; a == b is a sphere."""

    a: np.ndarray
    b: np.ndarray
    radius: float


def segment_distance(p1, q1, p2, q2) -> np.ndarray:
    """Distance [m] between segments p1-q1 and p2-q2; arrays (..., 3), broadcast."""
    p1, q1, p2, q2 = (np.asarray(x, dtype=float) for x in (p1, q1, p2, q2))
    d1, d2, r = q1 - p1, q2 - p2, p1 - p2
    a = np.sum(d1 * d1, axis=-1)
    e = np.sum(d2 * d2, axis=-1)
    f = np.sum(d2 * r, axis=-1)
    c = np.sum(d1 * r, axis=-1)
    b = np.sum(d1 * d2, axis=-1)
    a_ok, e_ok = a > EPS, e > EPS
    a_safe, e_safe = np.where(a_ok, a, 1.0), np.where(e_ok, e, 1.0)
    denom = a * e - b * b
    s = np.where(
        denom > PARALLEL * np.maximum(a * e, EPS),
        (b * f - c * e) / np.where(denom > 0, denom, 1.0),
        0.0,
    )
    s = np.clip(s, 0.0, 1.0)
    t = (b * s + f) / e_safe
    s = np.where(
        t < 0.0,
        np.clip(-c / a_safe, 0.0, 1.0),
        np.where(t > 1.0, np.clip((b - c) / a_safe, 0.0, 1.0), s),
    )
    t = np.clip(t, 0.0, 1.0)
    # degenerate segments (points)
    s = np.where(a_ok, np.where(e_ok, s, np.clip(-c / a_safe, 0.0, 1.0)), 0.0)
    t = np.where(e_ok, np.where(a_ok, t, np.clip(f / e_safe, 0.0, 1.0)), 0.0)
    diff = p1 + d1 * s[..., None] - p2 - d2 * t[..., None]
    best = np.linalg.norm(diff, axis=-1)
    # near-parallel pairs: the closest points may sit at an end the case analysis did not pick
    ends = (
        _point_segment(p1, p2, d2, e),
        _point_segment(q1, p2, d2, e),
        _point_segment(p2, p1, d1, a),
        _point_segment(q2, p1, d1, a),
    )
    return np.minimum.reduce([best, *ends])


def _point_segment(x, p, d, dd) -> np.ndarray:
    """Distance from points x to segments p + u d, u in [0, 1]; dd = |d|^2."""
    u = np.clip(np.sum((x - p) * d, axis=-1) / np.where(dd > EPS, dd, 1.0), 0.0, 1.0)
    return np.linalg.norm(x - p - d * u[..., None], axis=-1)


def capsule_clearance(a1, b1, r1, a2, b2, r2) -> np.ndarray:
    """Surface-to-surface distance of two capsules [m] (negative when they overlap)."""
    return segment_distance(a1, b1, a2, b2) - np.asarray(r1) - np.asarray(r2)


def segment_distance_casadi(p1, q1, p2, q2, smoothing: float = 1e-6):
    """CasADi distance between segments (3x1 expressions), sqrt(|.|^2 + smoothing^2) so that its
    gradient stays finite when the segments touch."""
    d1, d2, r = q1 - p1, q2 - p2, p1 - p2
    a = ca.dot(d1, d1)
    e = ca.dot(d2, d2)
    f = ca.dot(d2, r)
    c = ca.dot(d1, r)
    b = ca.dot(d1, d2)
    a_safe = ca.fmax(a, EPS)
    e_safe = ca.fmax(e, EPS)
    denom = a * e - b * b

    def clamp(x):
        return ca.fmin(ca.fmax(x, 0.0), 1.0)

    s = ca.if_else(
        denom > 1e-9 * a_safe * e_safe, clamp((b * f - c * e) / ca.fmax(denom, EPS)), 0.0
    )
    t = (b * s + f) / e_safe
    s = ca.if_else(t < 0.0, clamp(-c / a_safe), ca.if_else(t > 1.0, clamp((b - c) / a_safe), s))
    t = clamp(t)
    s = ca.if_else(e > EPS, s, clamp(-c / a_safe))
    t = ca.if_else(e > EPS, t, 0.0)
    diff = p1 + d1 * s - p2 - d2 * t
    return ca.sqrt(ca.dot(diff, diff) + smoothing**2)
