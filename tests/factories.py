"""Problem factories shared by the tests: the seed cases, in one place."""

from __future__ import annotations

import math
import pathlib

import numpy as np

from planner import defaults
from planner.pendulum import Pendulum

SEED_PENDULUM = Pendulum(length=0.2)  # seed 000 section 3.1: omega 7.0 rad/s, zeta 0
# the deadline of every test plan: the longest a request may ask for, because the deadline
# decides which repairs a plan has time for (the re-timing NLP, dp's horizons), and a test's
# result must not depend on how fast or how loaded the machine is
TEST_DEADLINE = defaults.MAX_DEADLINE


def rest_to_rest(distance: float = 0.5, duration: float = 1.0, dt: float = 0.01, axis: int = 0):
    """Quintic rest-to-rest move along one axis: times (n,), positions (n, 3)."""
    t = np.arange(0.0, duration + dt / 2, dt)
    s = t / duration
    pos = np.zeros((t.size, 3))
    pos[:, axis] = distance * (10 * s**3 - 15 * s**4 + 6 * s**5)
    return t, pos


def seed_reference_request(**overrides) -> dict:
    """The seed 000 sections 3.1-3.2 case as container poses (wrist + 0.2 m along the hand)."""
    req = {
        "robot": "pa10",
        "start": {"position": [0.3, -1.0, 0.2], "yaw": -math.pi / 2},
        "goal": {"position": [0.7, 0.5, 0.2], "yaw": 0.0},
        "obstacles": [{"a": [0.5, -0.3, 0.0], "b": [0.5, -0.3, 1.0], "radius": 0.05}],
        "liquid": {"pendulum": {"length": 0.2}},
        "suppression": {"method": "none"},
        "segments": 6,
        "sample_period": 0.01,
    }
    req.update(overrides)
    return req


def scara_urdf() -> str:
    """tests/data/scara.urdf: a four-joint SCARA (a slide among them) of collision cylinders."""
    return (pathlib.Path(__file__).parent / "data" / "scara.urdf").read_text()


def scara_request(**robot_overrides) -> dict:
    """A request with its own robot, the SCARA, from its URDF (``robot_overrides`` change the
    robot's fields)."""
    robot = {
        "urdf": scara_urdf(),
        "name": "scara",
        "base_frame": "base_link",
        "tool_frame": "flange",
        "mount": {"xyz": [0.0, 0.0, -0.15]},
        "reference": [0.3, 0.6, 0.1, 0.0],
    }
    robot.update(robot_overrides)
    return {
        "robot": robot,
        "start": {"position": [0.5, -0.3, 0.3], "yaw": 0.0},
        "goal": {"position": [0.3, 0.5, 0.35], "yaw": 1.0},
        "suppression": {"method": "shape"},
        "deadline": TEST_DEADLINE,
    }


def seed_reference_spec(**overrides):
    """The same case as a planner PlanSpec."""
    from planner.geometry import Capsule
    from planner.spec import PlanSpec, Suppression
    from robots.base import ContainerPose

    fields = dict(
        robot="pa10",
        start=ContainerPose(np.array([0.3, -1.0, 0.2]), -math.pi / 2),
        goal=ContainerPose(np.array([0.7, 0.5, 0.2]), 0.0),
        obstacles=(Capsule(np.array([0.5, -0.3, 0.0]), np.array([0.5, -0.3, 1.0]), 0.05),),
        liquid=SEED_PENDULUM,
        suppression=Suppression("none"),
        segments=6,
        deadline=TEST_DEADLINE,
    )
    fields.update(overrides)
    return PlanSpec(**fields)


def jerk_limited_time(distance: float, v_max: float, j_max: float) -> float:
    """Minimum rest-to-rest time of one joint with velocity and jerk limits (no acceleration
    limit): jerk +J, -J, (cruise), -J, +J. Written out independently of the planner."""
    d = abs(distance)
    if d >= 2 * v_max**1.5 / j_max**0.5:
        return d / v_max + 2 * math.sqrt(v_max / j_max)
    return 4 * (d / (2 * j_max)) ** (1 / 3)


def post_near_start_spec(**overrides):
    """The reference case with its post moved next to the start, at (0.45, -0.75): the NLP's
    optimum holds the tilt at its samples, but its container tilts 1.026 deg between two of
    them (the tolerance is 1 deg)."""
    from planner.geometry import Capsule

    post = Capsule(np.array([0.45, -0.75, 0.0]), np.array([0.45, -0.75, 1.0]), 0.05)
    return seed_reference_spec(obstacles=(post,), **overrides)


SCENE_4 = (  # bench/scenes.py, scene 4, as drawn (the optimum is sensitive to the 4th digit)
    (0.4762116963688949, -0.44056573937504484, 0.030353820766275175),
    (0.5239541317341978, 0.05621221642132379, 0.03601820171960986),
)


SCENE_14 = (  # bench/scenes.py, scene 14, rounded to 0.1 mm: as drawn no guess solves it in 30 s
    (0.4582, -0.2652, 0.0354),
    (0.4861, 0.3315, 0.0472),
)


def two_posts_spec(scene=SCENE_4, **overrides):
    """The reference start and goal with two vertical posts (x, y, radius) [m] between their
    bearings. Scene 4: the mid-way detours alone found 5.722 s, a waypoint at each post's
    bearing 4.320 s (5.302 s with the posts rounded to 0.1 mm)."""
    from planner.geometry import Capsule

    posts = tuple(Capsule(np.array([x, y, 0.0]), np.array([x, y, 1.0]), r) for x, y, r in scene)
    return seed_reference_spec(obstacles=posts, **overrides)


def random_scene_2_spec(**overrides):
    """Scene 2 of ``bench/scenes.py random`` (seed 1902), one post: no guess's 6-segment NLP
    converges (IPOPT stops at its iteration limit, nearly feasible); the structured guesses
    converge on 8."""
    from planner.geometry import Capsule
    from planner.spec import PlanSpec, Suppression
    from robots.base import ContainerPose

    x, y = 0.3928181692186416, 0.2837058726897863
    fields = dict(
        robot="pa10",
        start=ContainerPose(np.array([0.6435092126, -0.0471794945, 0.2025952430]), -0.2146500906),
        goal=ContainerPose(np.array([0.0298342606, 0.7290375393, 0.2931255173]), 1.7365328814),
        obstacles=(Capsule(np.array([x, y, 0.0]), np.array([x, y, 1.0]), 0.0424561571),),
        liquid=SEED_PENDULUM,
        suppression=Suppression("none"),
        deadline=120.0,
    )
    fields.update(overrides)
    return PlanSpec(**fields)


def random_scene_38_spec(**overrides):
    """Scene 38 of ``bench/scenes.py random`` (seed 1938), a low box of two capsules between
    start and goal, the seed pendulum, method "shape": the NLP's motion verifies, its shaped
    path swings joint E1 out of its range, and the re-solve for it fails."""
    from planner.geometry import Capsule
    from planner.spec import PlanSpec, Suppression
    from robots.base import ContainerPose

    z = 0.09816497
    fields = dict(
        robot="pa10",
        start=ContainerPose(np.array([-0.18842266, 0.52170043, 0.32542861]), 2.140995656163593),
        goal=ContainerPose(np.array([-0.54576797, -0.48071065, 0.26625561]), 3.8369325469198214),
        obstacles=(
            Capsule(
                np.array([-0.62903324, 0.13208265, z]),
                np.array([-0.61095069, -0.19966949, z]),
                0.04,
            ),
            Capsule(
                np.array([-0.70891467, 0.12772862, z]),
                np.array([-0.69083211, -0.20402353, z]),
                0.04,
            ),
        ),
        liquid=SEED_PENDULUM,
        suppression=Suppression("shape"),
        deadline=120.0,
    )
    fields.update(overrides)
    return PlanSpec(**fields)
