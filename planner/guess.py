"""Initial guesses for the non-convex trajectory NLP.

An obstacle splits the solution space, so one straight-line guess falls into poor local minima;
the planner solves from several structured guesses and keeps the best (see pipeline/candidates.py).
Each guess is a joint-space polyline through waypoints, timed by a quintic s(t) whose duration
respects the velocity and jerk limits, sampled at n + 1 uniform knots.
"""

from __future__ import annotations

import numpy as np

from planner.spline import SplineTrajectory, from_samples
from robots.base import ContainerGeometry, ContainerPose


def _quintic(u):
    s = 10 * u**3 - 15 * u**4 + 6 * u**5
    sd = 30 * u**2 - 60 * u**3 + 30 * u**4
    sdd = 60 * u - 180 * u**2 + 120 * u**3
    return s, sd, sdd


def through_waypoints(
    waypoints: np.ndarray, n_segments: int, velocity: np.ndarray, jerk: np.ndarray
) -> SplineTrajectory:
    """Guess through joint-space waypoints (k, n_joints), first and last at rest.

    The duration makes the quintic's peak rate 1.875 L_j / T and peak jerk 60 L_j / T^3 meet the
    limits, L_j the polyline length of joint j.
    """
    w = np.asarray(waypoints, dtype=float)
    seg_len = np.abs(np.diff(w, axis=0))  # (k-1, nj)
    total = seg_len.sum(axis=0)
    duration = max(
        float(np.max(1.875 * total / velocity)), float(np.max((60 * total / jerk) ** (1 / 3))), 0.2
    )
    # path parameter of each waypoint: proportional to the largest normalised joint travel
    step = np.max(seg_len / np.maximum(total, 1e-9), axis=1) + 1e-9
    s_way = np.concatenate([[0.0], np.cumsum(step)]) / step.sum()
    t = np.linspace(0.0, duration, n_segments + 1)
    s, sd, sdd = _quintic(t / duration)
    sd, sdd = sd / duration, sdd / duration**2
    idx = np.clip(np.searchsorted(s_way, s, side="right") - 1, 0, len(w) - 2)
    slope = (w[idx + 1] - w[idx]) / (s_way[idx + 1] - s_way[idx])[:, None]
    q = w[idx] + slope * (s - s_way[idx])[:, None]
    q[-1] = w[-1]
    qd = slope * sd[:, None]
    qdd = slope * sdd[:, None]
    return from_samples(t, q, qd, qdd)


def _polar(p: np.ndarray) -> tuple[float, float]:
    return float(np.hypot(p[0], p[1])), float(np.arctan2(p[1], p[0]))


INWARD_REACH = 0.45  # of the mean start/goal radius: the "inward" detour's, and the largest
# reach of a bearing waypoint

# (radius as a fraction of the mean start/goal radius, yaw relative to the radial direction)
DETOURS = (
    ("inward", INWARD_REACH, np.pi),
    ("inward-deep", 0.3, np.pi),
    ("retracted", 0.58, 0.0),
)


# obstacles between the start and goal bearings: one waypoint at each one's bearing, the
# container this far [m] inside its near face (the wrist 0.2 m further out, hand pointing back)
BEARING_INSET = (0.2, 0.35)


def _bearing_waypoints(robot, q_start, obstacles, ts, span, rm, zm, inset):
    """Joint waypoints that pass every obstacle between the start bearing ``ts`` and ``ts +
    span`` at its own bearing, retracted inside it (``rm``: the mean start/goal radius, ``zm``:
    the height [m]): with two or more posts one mid-way detour is rarely enough (the whole arm
    lies in the vertical plane of S1, so it must be inside a post to pass it)."""

    marks = []
    for o in obstacles:
        r_o, t_o = _polar((o.a + o.b) / 2)
        u = float(np.angle(np.exp(1j * (t_o - ts)))) / span if abs(span) > 1e-6 else -1.0
        if 0.02 < u < 0.98:
            marks.append((u, t_o, r_o - o.radius))
    if len(marks) < 2:
        return None
    ways = [q_start]
    for _, t_o, face in sorted(marks):
        reach = max(min(INWARD_REACH * rm, face - inset), 0.1)
        pos = np.array([reach * np.cos(t_o), reach * np.sin(t_o), zm])
        ways.append(robot.ik(ContainerPose(pos, t_o + np.pi), reference=ways[-1]))
    return ways


def _collides(robot, traj: SplineTrajectory, obstacles, container, dt: float = 0.01) -> bool:
    from planner.geometry import capsule_clearance

    q = traj.sample(dt)[1][0]
    a, b, radii = robot.capsules(q, container)
    return any(
        float(capsule_clearance(a, b, radii, o.a, o.b, o.radius).min()) < 0 for o in obstacles
    )


def candidates(
    robot,
    q_start: np.ndarray,
    q_goal: np.ndarray,
    n_segments: int,
    velocity,
    jerk,
    obstacles=(),
    container: ContainerGeometry | None = None,
) -> list[tuple[str, SplineTrajectory]]:
    """Structured initial guesses: the straight joint-space line (unless it hits an obstacle);
    with two or more obstacles between the start and goal bearings, a waypoint at each one's
    bearing inside it (BEARING_INSET); and with obstacles one waypoint halfway round the base
    (in cylindrical coordinates) at several reaches and hand headings (pulled in with the hand
    pointing back to the base, deeper, or retracted with the hand pointing out)."""
    from robots.base import UnreachableError

    straight = through_waypoints(np.vstack([q_start, q_goal]), n_segments, velocity, jerk)
    if not obstacles:
        return [("straight", straight)]
    out = (
        []
        if _collides(robot, straight, obstacles, container or ContainerGeometry())
        else [("straight", straight)]
    )
    kin = robot.fk(np.vstack([q_start, q_goal]))
    (rs, ts), (rg, tg) = _polar(kin.container_position[0]), _polar(kin.container_position[1])
    span = float(np.angle(np.exp(1j * (tg - ts))))  # the shorter way round the base
    tm = ts + span / 2
    zm = float(kin.container_position[:, 2].mean())
    rm = (rs + rg) / 2
    for inset in BEARING_INSET:  # first: with two posts or more the detours below rarely pass
        try:
            ways = _bearing_waypoints(robot, q_start, obstacles, ts, span, rm, zm, inset)
        except UnreachableError:
            continue
        if ways is not None:
            traj = through_waypoints(np.vstack([*ways, q_goal]), n_segments, velocity, jerk)
            out.append((f"bearings {inset:.2f}", traj))
    for name, frac, heading in DETOURS:
        pos = np.array([frac * rm * np.cos(tm), frac * rm * np.sin(tm), zm])
        try:
            q_mid = robot.ik(ContainerPose(pos, tm + heading), reference=q_start)
        except UnreachableError:
            continue
        way = np.vstack([q_start, q_mid, q_goal])
        out.append((name, through_waypoints(way, n_segments, velocity, jerk)))
    return out or [("straight", straight)]
