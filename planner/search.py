"""A collision-free path of upright container poses from start to goal, for any robot: the
NLP's initial guess where the structured guesses (planner.guess) miss (issue 19).

The search runs over a lattice of container poses round the robot's base axis: the bearing
(SEARCH_BEARINGS round the circle, the start's among them), the reach and the height (steps of
SEARCH_STEP [m] through the start's) and the hand's heading relative to the radial direction
(SEARCH_HEADINGS of them, the start's among them). A lattice pose is reached by the robot's
local IK from the configuration of the pose it is reached from (``Robot.ik_near``), so a path
keeps one IK branch; the configuration must clear every obstacle and the floor by the
clearance margin plus SEARCH_CLEARANCE, and so must the joint-space segment from its parent,
sampled every SEARCH_EDGE_STEP [rad] of its largest joint travel. The order is best first (A*
over lattice steps, an L1 heuristic to the goal's pose, the bearing counted the shorter way
round either direction; SEARCH_BATCH poses expanded together, one batched IK). The goal is
reached when a pose next to it has a clear segment to the goal's configuration. The path is
then shortened (every waypoint that a clear segment can skip is dropped).

A search that runs out of lattice poses, from the start and then from the goal (their IK
branches may differ), has shown that no path exists on the lattice: the scene is blocked to
the lattice's resolution and within its heights (``Found.exhausted``), and ``Found.blocker``
names the obstacle and the capsule that stopped the most poses. A search cut short (budget,
deadline, cancel) claims nothing.
"""

from __future__ import annotations

import heapq
import math
import time
from collections import Counter
from dataclasses import dataclass, replace

import numpy as np

from planner.cancel import Cancel
from planner.geometry import capsule_clearance
from robots.base import ContainerGeometry, ContainerPose, Robot

SEARCH_BEARINGS = 36  # bearings round the base (10 deg apart)
SEARCH_STEP = 0.1  # [m] between the lattice's reaches and heights
SEARCH_HEADINGS = 4  # hand headings relative to the radial direction (90 deg apart)
SEARCH_RISE = 0.35  # [m] the lattice reaches this far above the higher of start and goal
SEARCH_MIN_REACH = 0.1  # [m] nearest lattice pose to the base axis
SEARCH_CLEARANCE = 0.01  # [m] more than the NLP's clearance margin, at poses and segments
SEARCH_EDGE_STEP = 0.025  # [rad] largest joint travel between two checked configurations
SEARCH_MAX_JUMP = 2.0  # [rad] a lattice step moving a joint more than this changed branch
SEARCH_BATCH = 24  # poses expanded together
SEARCH_BUDGET = 10.0  # [s] at most, besides the plan's deadline
SEARCH_GREED = 1.5  # weight of the heuristic (> 1: fewer poses expanded, paths a little longer)


@dataclass(frozen=True)
class Found:
    """What a search found. waypoints: (k, n_joints) [rad], start and goal included, or None;
    exhausted: no path on the lattice, from the start or from the goal (every lattice pose next
    to a reached one was tried, each once, from the first reached pose next to it);
    blocker: (obstacle index, or -1 for the floor; capsule name) that stopped the most poses;
    poses: lattice poses reached; seconds: its wall time [s]."""

    waypoints: np.ndarray | None
    exhausted: bool
    blocker: tuple[int, str] | None
    poses: int
    seconds: float


@dataclass(frozen=True)
class Scene:
    """What the search must clear: obstacles (capsules), the container, the floor height [m]
    and the clearance [m] a configuration keeps."""

    obstacles: tuple
    container: ContainerGeometry
    floor: float
    clearance: float


def clearance(robot: Robot, q: np.ndarray, scene: Scene) -> tuple[np.ndarray, np.ndarray]:
    """Smallest clearance [m] of each configuration q (m, n_joints) to every obstacle and the
    floor, and what it is: obstacle index * k + capsule (k capsules), or n_obstacles * k +
    capsule for the floor. (m,), (m,) int."""
    a, b, radii = robot.capsules(q, scene.container)
    k = radii.size
    worst = robot.lowest(a, b, radii) - scene.floor  # (m, k)
    best = np.min(worst, axis=1)
    code = len(scene.obstacles) * k + np.argmin(worst, axis=1)
    for i, o in enumerate(scene.obstacles):
        c = capsule_clearance(a, b, radii, o.a, o.b, o.radius)
        j = np.argmin(c, axis=1)
        v = c[np.arange(len(c)), j]
        closer = v < best
        best = np.where(closer, v, best)
        code = np.where(closer, i * k + j, code)
    return best, code


def segments_clear(robot: Robot, qa: np.ndarray, qb: np.ndarray, scene: Scene):
    """Whether each joint-space segment qa -> qb (m, n_joints) clears the scene between its
    ends (the ends are checked by the caller), and the blame code of its worst sample."""
    m = len(qa)
    if m == 0:
        return np.zeros(0, dtype=bool), np.zeros(0, dtype=int)
    travel = float(np.max(np.abs(qb - qa)))
    n = min(max(math.ceil(travel / SEARCH_EDGE_STEP), 1), 64)
    if n == 1:
        return np.ones(m, dtype=bool), np.full(m, -1)
    t = np.arange(1, n)[None, :, None] / n
    q = (qa[:, None] + t * (qb - qa)[:, None]).reshape(-1, qa.shape[1])
    c, code = clearance(robot, q, scene)
    c, code = c.reshape(m, n - 1), code.reshape(m, n - 1)
    j = np.argmin(c, axis=1)
    return c.min(axis=1) >= scene.clearance, code[np.arange(m), j]


def _polar(pose, centre: np.ndarray) -> tuple[float, float, float, float]:
    """(reach [m], bearing [rad], height [m], heading relative to the bearing [rad])."""
    x, y = np.asarray(pose.position, dtype=float)[:2] - centre
    theta = math.atan2(y, x)
    return math.hypot(x, y), theta, float(pose.position[2]), float(pose.yaw) - theta


def _index(angle: float, origin: float, count: int) -> float:
    """Fractional index of an angle on a circle of ``count`` steps from ``origin``."""
    return (angle - origin) / (2 * math.pi / count) % count


class _Lattice:
    """Container poses (bearing, reach, height, heading) by integer index round the base axis
    through ``centre`` (2,) [m]; the start's pose is on the lattice."""

    def __init__(self, centre, start, goal, reach: float, floor: float):
        self.centre = np.asarray(centre, dtype=float)[:2]
        rs, self.theta0, zs, self.h0 = _polar(start, self.centre)
        self.goal = _polar(goal, self.centre)
        z_top = max(zs, self.goal[2]) + SEARCH_RISE
        z_low = max(floor, min(zs, self.goal[2]) - SEARCH_STEP)
        radii = rs + SEARCH_STEP * np.arange(-30, 31)
        self.radii = radii[(radii >= SEARCH_MIN_REACH) & (radii <= reach)]
        heights = zs + SEARCH_STEP * np.arange(-30, 31)
        self.heights = heights[(heights >= z_low - 1e-9) & (heights <= z_top)]
        j0, k0 = int(np.argmin(abs(self.radii - rs))), int(np.argmin(abs(self.heights - zs)))
        self.start = (0, j0, k0, 0)
        self.goal_cells = self._around(self.goal)

    def _around(self, polar) -> set:
        """The lattice cells next to a pose (each index rounded down and up)."""
        r, t, z, h = polar
        fb = _index(t, self.theta0, SEARCH_BEARINGS)
        fh = _index(h, self.h0, SEARCH_HEADINGS)
        fr = float(np.interp(r, self.radii, np.arange(len(self.radii))))
        fz = float(np.interp(z, self.heights, np.arange(len(self.heights))))
        return {
            (b % SEARCH_BEARINGS, j, k, h_ % SEARCH_HEADINGS)
            for b in {math.floor(fb), math.ceil(fb)}
            for j in {math.floor(fr), math.ceil(fr)}
            for k in {math.floor(fz), math.ceil(fz)}
            for h_ in {math.floor(fh), math.ceil(fh)}
        }

    def poses(self, cells: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Positions (m, 3) [m] and yaws (m,) [rad] of lattice cells (m, 4)."""
        theta = self.theta0 + cells[:, 0] * (2 * math.pi / SEARCH_BEARINGS)
        r, z = self.radii[cells[:, 1]], self.heights[cells[:, 2]]
        x, y = self.centre[0] + r * np.cos(theta), self.centre[1] + r * np.sin(theta)
        yaw = theta + self.h0 + cells[:, 3] * (2 * math.pi / SEARCH_HEADINGS)
        return np.stack([x, y, z], axis=1), yaw

    def neighbours(self, cell: tuple) -> list[tuple]:
        b, j, k, h = cell
        out = [((b + d) % SEARCH_BEARINGS, j, k, h) for d in (-1, 1)]
        out += [(b, j, k, (h + d) % SEARCH_HEADINGS) for d in (-1, 1)]
        out += [(b, j + d, k, h) for d in (-1, 1) if 0 <= j + d < len(self.radii)]
        out += [(b, j, k + d, h) for d in (-1, 1) if 0 <= k + d < len(self.heights)]
        return out

    def heuristic(self, cell: tuple) -> float:
        """Lattice steps to the goal's pose, at least."""
        r, t, z, h = self.goal
        db = abs(cell[0] - _index(t, self.theta0, SEARCH_BEARINGS))
        dh = abs(cell[3] - _index(h, self.h0, SEARCH_HEADINGS))
        return (
            min(db, SEARCH_BEARINGS - db)
            + min(dh, SEARCH_HEADINGS - dh)
            + abs(r - self.radii[cell[1]]) / SEARCH_STEP
            + abs(z - self.heights[cell[2]]) / SEARCH_STEP
        )


def path(
    robot: Robot,
    q_start: np.ndarray,
    q_goal: np.ndarray,
    scene: Scene,
    deadline: float,
    cancel: Cancel | None = None,
    budget: float = SEARCH_BUDGET,
) -> Found:
    """Search a collision-free path from q_start to q_goal (n_joints,) [rad] (both clear of
    ``scene``), until it is found, the lattice is exhausted, ``deadline`` (perf_counter) or
    ``budget`` [s] passes, or ``cancel`` is set. A search from the start that exhausts its
    lattice is run again from the goal (whose IK branch may be another): the scene is blocked
    only when both are exhausted."""
    t0 = time.perf_counter()
    stop = min(deadline, t0 + budget)
    q_start, q_goal = (np.asarray(q, dtype=float) for q in (q_start, q_goal))
    ahead = _grow(robot, q_start, q_goal, scene, stop, cancel)
    if not ahead.exhausted:
        return replace(ahead, seconds=time.perf_counter() - t0)
    back = _grow(robot, q_goal, q_start, scene, stop, cancel)
    way = None if back.waypoints is None else back.waypoints[::-1].copy()
    blocker = ahead.blocker if back.exhausted else back.blocker
    poses = ahead.poses + back.poses
    return Found(way, back.exhausted, blocker, poses, time.perf_counter() - t0)


def _grow(robot: Robot, q_start, q_goal, scene: Scene, stop: float, cancel) -> Found:
    """The search from q_start on its IK branch (see :func:`path`); each lattice pose is tried
    once, from the first reached pose next to it."""
    t0 = time.perf_counter()
    kin = robot.fk(np.vstack([q_start, q_goal]))
    ends = [ContainerPose(kin.container_position[i], float(kin.yaw[i])) for i in (0, 1)]
    lat = _Lattice(robot.reach_centre, ends[0], ends[1], robot.reach(scene.container), scene.floor)
    qs, cells, parents, steps = [q_start], [lat.start], [-1], [0]
    seen, blame = {lat.start}, Counter()
    heap = [(SEARCH_GREED * lat.heuristic(lat.start), 0)]
    while heap:
        if time.perf_counter() > stop or (cancel is not None and cancel.is_set()):
            return _found(robot, None, False, blame, scene, len(qs), t0)
        batch = [heapq.heappop(heap)[1] for _ in range(min(SEARCH_BATCH, len(heap)))]
        new, froms = [], []
        for n in batch:
            for c in lat.neighbours(cells[n]):
                if c not in seen:
                    seen.add(c)
                    new.append(c)
                    froms.append(n)
        if not new:
            continue
        refs = np.stack([qs[n] for n in froms])
        q, ok = robot.ik_near(*lat.poses(np.array(new)), refs)
        ok &= np.max(np.abs(q - refs), axis=1) <= SEARCH_MAX_JUMP
        c, code = clearance(robot, q, scene)
        blame.update(code[ok & (c < scene.clearance)].tolist())
        ok &= c >= scene.clearance
        idx = np.flatnonzero(ok)
        fine, code = segments_clear(robot, refs[idx], q[idx], scene)
        blame.update(code[~fine].tolist())
        joined = []
        for i in idx[fine]:
            qs.append(q[i])
            cells.append(new[i])
            parents.append(froms[i])
            steps.append(steps[froms[i]] + 1)
            node = len(qs) - 1
            heapq.heappush(heap, (steps[node] + SEARCH_GREED * lat.heuristic(new[i]), node))
            if new[i] in lat.goal_cells:
                joined.append(node)
        if joined:
            last = np.stack([qs[n] for n in joined])
            ends_clear, _ = segments_clear(robot, last, np.tile(q_goal, (len(joined), 1)), scene)
            for n, good in zip(joined, ends_clear, strict=True):
                if good:
                    chain = [n]
                    while parents[chain[-1]] >= 0:
                        chain.append(parents[chain[-1]])
                    way = np.vstack([*(qs[i] for i in reversed(chain)), q_goal])
                    return _found(
                        robot, shortened(robot, way, scene), False, blame, scene, len(qs), t0
                    )
    return _found(robot, None, True, blame, scene, len(qs), t0)


def shortened(robot: Robot, way: np.ndarray, scene: Scene) -> np.ndarray:
    """The waypoints (k, n_joints) with every one dropped that a clear segment can skip: from
    each kept waypoint, the farthest later one it reaches by a clear segment."""
    out, i = [way[0]], 0
    while i < len(way) - 1:
        later = way[i + 1 :]
        fine, _ = segments_clear(robot, np.tile(way[i], (len(later), 1)), later, scene)
        fine[0] = True  # consecutive waypoints were checked by the search
        i += 1 + int(np.flatnonzero(fine)[-1])
        out.append(way[i])
    return np.vstack(out)


def _found(robot, waypoints, exhausted, blame: Counter, scene: Scene, poses, t0) -> Found:
    blocker = None
    if blame:
        code = blame.most_common(1)[0][0]
        k = len(robot.capsule_names)
        obstacle = code // k
        blocker = (
            obstacle if obstacle < len(scene.obstacles) else -1,
            robot.capsule_names[code % k],
        )
    return Found(waypoints, exhausted, blocker, poses, time.perf_counter() - t0)
