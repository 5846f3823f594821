"""The path search (planner.search): its batched local IK, its paths checked independently on
a fine joint grid, and its proof that walls block a scene."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest

import robots
from planner import search
from planner.geometry import Capsule, capsule_clearance
from robots.base import CapsuleArm, ContainerGeometry, ContainerPose

MARGIN = 0.01  # [m] the NLP's clearance margin; the search keeps SEARCH_CLEARANCE more


def _post(r: float, bearing: float, radius: float) -> Capsule:
    x, y = r * math.cos(bearing), r * math.sin(bearing)
    return Capsule(np.array([x, y, 0.0]), np.array([x, y, 2.0]), radius)


def _wall(bearing: float) -> list[Capsule]:
    """A wall of touching posts along a bearing, from near the base to beyond the reach."""
    return [_post(r, bearing, 0.11) for r in np.arange(0.3, 1.5, 0.2)]


def _ends(robot, bearing: float, r: float = 0.6, z: float = 0.3):
    poses = [ContainerPose(np.array([r * math.cos(b), r * math.sin(b), z]), b) for b in bearing]
    q0 = robot.ik(poses[0])
    return q0, robot.ik(poses[1], reference=q0)


def _scene(obstacles) -> search.Scene:
    return search.Scene(
        tuple(obstacles), ContainerGeometry(), 0.0, MARGIN + search.SEARCH_CLEARANCE
    )


def _fine_clearance(robot, waypoints: np.ndarray, obstacles, step: float = 0.002) -> float:
    """The polyline's smallest clearance [m] to the obstacles and the floor, every ``step``
    [rad] of its largest joint travel (independent of the search's own sampling)."""
    qs = []
    for qa, qb in zip(waypoints[:-1], waypoints[1:], strict=True):
        n = max(int(np.ceil(np.max(np.abs(qb - qa)) / step)), 1)
        qs.append(qa + np.linspace(0.0, 1.0, n + 1)[:, None] * (qb - qa))
    q = np.vstack(qs)
    a, b, radii = robot.capsules(q, ContainerGeometry())
    worst = float(np.min(robot.lowest(a, b, radii)))
    for o in obstacles:
        worst = min(worst, float(capsule_clearance(a, b, radii, o.a, o.b, o.radius).min()))
    return worst


@pytest.mark.parametrize("name", ["pa10", "ur5"])
def test_ik_near_reaches_each_pose_from_its_own_reference(name):
    robot = robots.get(name)
    rng = np.random.default_rng(3)
    q_ref = robot.ik(ContainerPose(np.array([0.6, 0.1, 0.3]), 0.2))
    m = 60
    pos = np.array([0.6, 0.1, 0.3]) + rng.uniform(-0.2, 0.2, (m, 3))
    pos[-1] = [3.0, 0.0, 0.3]  # out of reach
    yaw = 0.2 + rng.uniform(-1.0, 1.0, m)
    refs = q_ref + rng.normal(0.0, 0.05, (m, robot.n_joints))
    q, ok = robot.ik_near(pos, yaw, refs)
    assert not ok[-1] and ok.sum() > m // 2
    kin = robot.fk(q[ok])
    np.testing.assert_allclose(kin.container_position, pos[ok], atol=1e-8)
    np.testing.assert_allclose(np.cos(kin.yaw - yaw[ok]), 1.0, atol=1e-8)
    assert np.all(q >= robot.position_lower - 1e-9) and np.all(q <= robot.position_upper + 1e-9)
    if name == "pa10":  # the analytic batch is ik() pose by pose, on the same branches
        q_loop, ok_loop = CapsuleArm.ik_near(robot, pos, yaw, refs)
        assert np.array_equal(ok, ok_loop)
        np.testing.assert_allclose(q[ok], q_loop[ok], atol=1e-12)


def test_a_path_round_two_posts_clears_them_between_its_waypoints():
    robot = robots.get("pa10")
    q0, qf = _ends(robot, (-1.2, 0.6))
    posts = [_post(0.6, -0.6, 0.05), _post(0.55, 0.0, 0.05)]
    straight = np.vstack([q0, qf])
    assert _fine_clearance(robot, straight, posts) < 0  # the straight line hits a post
    found = search.path(robot, q0, qf, _scene(posts), math.inf, budget=math.inf)
    assert found.waypoints is not None and not found.exhausted
    np.testing.assert_array_equal(found.waypoints[0], q0)
    np.testing.assert_array_equal(found.waypoints[-1], qf)
    assert _fine_clearance(robot, found.waypoints, posts) >= MARGIN


def test_two_walls_block_the_pa10_and_the_search_says_so():
    """Walls on both sides of the start: the search tries every lattice pose it can reach and
    names a wall. (The PA10's S1 stops at +-177 deg, so a path round through 180 deg is
    blocked by the joint limits as well.)"""
    robot = robots.get("pa10")
    q0, qf = _ends(robot, (-1.2, 1.2))
    walls = _wall(0.0) + _wall(math.pi)
    # no time limit: a search cut short claims nothing (next test), and this machine is shared
    found = search.path(robot, q0, qf, _scene(walls), math.inf, budget=math.inf)
    assert found.waypoints is None and found.exhausted
    obstacle, capsule = found.blocker
    assert 0 <= obstacle < len(walls) and capsule in robot.capsule_names


def test_a_search_cut_short_claims_nothing():
    robot = robots.get("pa10")
    q0, qf = _ends(robot, (-1.2, 1.2))
    found = search.path(robot, q0, qf, _scene(_wall(0.0) + _wall(math.pi)), time.perf_counter())
    assert found.waypoints is None and not found.exhausted


def test_the_search_serves_a_urdf_arm_too():
    """The UR5 (numerical IK, planner.search through Robot.ik_near) round a post in its way."""
    robot = robots.get("ur5")
    q0, qf = _ends(robot, (-0.8, 0.8), r=0.5)
    post = [_post(0.5, 0.0, 0.05)]
    assert _fine_clearance(robot, np.vstack([q0, qf]), post) < 0
    found = search.path(robot, q0, qf, _scene(post), math.inf, budget=math.inf)
    assert found.waypoints is not None
    assert _fine_clearance(robot, found.waypoints, post) >= MARGIN
