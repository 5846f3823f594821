import dataclasses
import math

import numpy as np
import pytest

from planner import errors, pipeline
from planner.geometry import Capsule
from planner.slosh import Container
from planner.spec import JointTarget, Suppression
from robots.base import ContainerPose
from tests.factories import SEED_PENDULUM, seed_reference_spec


def test_unreachable_goal_names_the_problem():
    spec = seed_reference_spec(goal=ContainerPose(np.array([2.0, 0.5, 0.2]), 0.0))
    with pytest.raises(
        errors.UnreachableGoal, match=r"goal pose \(2.000, 0.500, 0.200\).*reaches"
    ) as e:
        pipeline.plan(spec)
    assert e.value.code == "unreachable_goal"


def test_start_inside_an_obstacle():
    post = Capsule(np.array([0.3, -1.0, 0.0]), np.array([0.3, -1.0, 0.5]), 0.03)
    spec = seed_reference_spec(obstacles=(post,))
    with pytest.raises(errors.StartInCollision, match="container .* obstacle 0") as e:
        pipeline.plan(spec)
    assert e.value.code == "start_in_collision"


def test_goal_below_the_floor():
    spec = seed_reference_spec(goal=ContainerPose(np.array([0.7, 0.5, 0.05]), 0.0))
    with pytest.raises(errors.GoalInCollision, match="floor"):
        pipeline.plan(spec)


@pytest.mark.parametrize(
    ("overrides", "match"),
    [
        ({"velocity_scale": 0.0}, "velocity_scale"),
        ({"velocity_scale": 2.0}, "velocity_scale"),
        ({"tilt_tolerance": 0.0}, "tilt"),
        ({"clearance_margin": -0.01}, "margin"),
    ],
)
def test_contradictory_limits(overrides, match):
    with pytest.raises(errors.Infeasible, match=match) as e:
        pipeline.plan(seed_reference_spec(**overrides))
    assert e.value.code == "infeasible"


def test_contradictory_joint_limits_name_the_joint():
    import robots
    from planner import nlp

    robot = robots.get("pa10")
    lim = nlp.Limits.of(robot)
    bad = dataclasses.replace(lim, jerk=np.array([15, 15, 0.0, 15, 15, 15]))
    with pytest.raises(errors.Infeasible, match="joint E1: jerk"):
        pipeline.validate_limits(robot, bad)
    swapped = dataclasses.replace(lim, position_lower=lim.position_upper)
    with pytest.raises(errors.Infeasible, match="joint S1"):
        pipeline.validate_limits(robot, swapped)


def test_joint_targets_are_checked():
    with pytest.raises(errors.InvalidInput, match="6 values"):
        pipeline.plan(seed_reference_spec(start=JointTarget(np.zeros(5))))
    with pytest.raises(errors.UnreachableStart, match="joint S2"):
        pipeline.plan(seed_reference_spec(start=JointTarget(np.array([0, 2.0, -1, 0, 0, 0]))))
    with pytest.raises(errors.UnreachableStart, match="tilts"):
        pipeline.plan(seed_reference_spec(start=JointTarget(np.array([0, -1.0, -1, 0, 0.3, 0]))))


def test_unknown_method_and_robot():
    with pytest.raises(errors.InvalidInput, match="method"):
        pipeline.plan(seed_reference_spec(suppression=Suppression("magic")))
    with pytest.raises(errors.InvalidInput, match="known: pa10"):
        pipeline.plan(seed_reference_spec(robot="ur5"))


def test_pendulum_of_container_is_the_first_mode():
    c = Container(radius=0.075, fill_height=0.17)
    p = pipeline.pendulum_of(c)
    assert p.omega == pytest.approx(
        math.sqrt(9.81 * 1.8412 / 0.075 * math.tanh(1.8412 * 0.17 / 0.075)), rel=1e-4
    )
    assert pipeline.pendulum_of(SEED_PENDULUM) is SEED_PENDULUM


def test_obstacles_out_of_reach_do_not_enter_the_nlp():
    import robots

    robot = robots.get("pa10")
    far = Capsule(np.array([5.0, 0.0, 0.0]), np.array([5.0, 0.0, 1.0]), 0.1)
    near = Capsule(np.array([0.5, -0.3, 0.0]), np.array([0.5, -0.3, 1.0]), 0.05)
    assert pipeline.reachable(robot, (far, near), 0.01) == (near,)
