import math

import casadi as ca
import numpy as np
import pinocchio as pin
import pytest

import robots
from robots import dh, pa10
from robots.base import ContainerGeometry, ContainerPose, Robot, UnreachableError

ROBOT = robots.get("pa10")


def test_registry():
    assert robots.names() == ("pa10", "panda", "ur5")
    assert robots.get("pa10") is ROBOT
    assert isinstance(ROBOT, Robot)
    with pytest.raises(KeyError, match="known: pa10, panda, ur5"):
        robots.get("kuka")


def test_seed_joint_configurations_give_seed_wrist_positions():
    """Seed 000 sec. 3.1: theta_START and theta_END (S1, S2, E1) put the wrist where it says."""
    for s123, wrist in (
        ([-1.21, -1.25, -0.87], [0.3, -0.8, 0.2]),
        ([0.79, -0.97, -1.44], [0.5, 0.5, 0.2]),
    ):
        q = np.array([*s123, 0.3, -0.7, 1.1])  # the wrist joints do not move the wrist centre
        np.testing.assert_allclose(ROBOT.fk(q).frames[0, 2], wrist, atol=0.01)


def _random_q(rng, n):
    return rng.uniform(ROBOT.position_lower, ROBOT.position_upper, (n, 6))


def test_casadi_numpy_and_pinocchio_fk_agree():
    rng = np.random.default_rng(7)
    qs = _random_q(rng, 200)
    model = dh.pinocchio_model(pa10.DH_ROWS)
    data = model.createData()
    fk = ROBOT.fk_casadi()
    kin = ROBOT.fk(qs)
    ids = [model.getFrameId(f"dh{i}") for i in pa10.CAPSULE_FRAMES]
    for i, q in enumerate(qs):
        frames, rot = fk(q)
        np.testing.assert_allclose(np.asarray(frames).T, kin.frames[i], atol=1e-12)
        np.testing.assert_allclose(np.asarray(rot), kin.container_rotation[i], atol=1e-12)
        pin.framesForwardKinematics(model, data, np.insert(q, 2, 0.0))
        for k, fid in enumerate(ids):
            np.testing.assert_allclose(data.oMf[fid].translation, kin.frames[i, k], atol=1e-9)
        r7 = data.oMf[model.getFrameId("dh7")].rotation
        np.testing.assert_allclose(r7 @ pa10.R7C, kin.container_rotation[i], atol=1e-9)


def test_ik_then_fk_on_1000_random_reachable_poses():
    rng = np.random.default_rng(3)
    done = 0
    while done < 1000:
        pos = np.array([rng.uniform(-1.1, 1.1), rng.uniform(-1.1, 1.1), rng.uniform(-0.3, 1.2)])
        yaw = rng.uniform(-math.pi, math.pi)
        try:
            q = ROBOT.ik(ContainerPose(pos, yaw))
        except UnreachableError:
            continue
        kin = ROBOT.fk(q)
        assert np.all(q >= ROBOT.position_lower) and np.all(q <= ROBOT.position_upper)
        np.testing.assert_allclose(kin.container_position[0], pos, atol=1e-6)
        assert abs(math.remainder(kin.yaw[0] - yaw, 2 * math.pi)) < 1e-6
        assert kin.tilt[0] < 1e-6
        assert q[2] < 0  # elbow-up branch of the seed (E1 < 0; S2 < 0 unless the wrist is high)
        done += 1


def test_ik_path_stays_on_one_branch():
    t = np.linspace(0, 1, 400)
    pos = np.stack([0.3 + 0.4 * t, -1.0 + 1.5 * t, 0.2 + 0.2 * np.sin(np.pi * t)], axis=1)
    yaw = -math.pi / 2 + math.pi / 2 * t
    q = ROBOT.ik_path(pos, yaw)
    assert np.max(np.abs(np.diff(q, axis=0))) < 0.05
    np.testing.assert_allclose(ROBOT.fk(q).container_position, pos, atol=1e-9)
    # the path IK equals the pose-by-pose IK with the previous sample as reference
    ref = None
    for i in (0, 100, 399):
        ref = ROBOT.ik(ContainerPose(pos[i], yaw[i]), reference=q[i])
        np.testing.assert_allclose(ref, q[i], atol=1e-9)


def test_ik_chooses_the_configuration_nearest_the_reference():
    pose = ContainerPose(np.array([0.6, 0.2, 0.4]), 0.3)
    a = ROBOT.ik(pose, reference=np.array([0, 0, -2, 0.0, 0.8, 3.1]))
    b = ROBOT.ik(pose, reference=np.array([0, 0, -2, 3.2, -0.8, 0.0]))
    assert a[4] > 0 > b[4]  # the two wrist branches
    assert abs(a[3] - 0.0) < 0.5 and abs(b[3] - 3.2) < 0.5  # E2 nearest its reference
    for q in (a, b):
        np.testing.assert_allclose(ROBOT.fk(q).container_position[0], pose.position, atol=1e-9)


@pytest.mark.parametrize(
    ("pos", "match"),
    [([3.0, 0.0, 0.3], "reaches"), ([0.2, 0.0, 0.3], "axis"), ([np.nan, 0, 0], "finite")],
)
def test_unreachable_poses_are_named(pos, match):
    with pytest.raises(UnreachableError, match=match):
        ROBOT.ik(ContainerPose(np.array(pos, dtype=float), 0.0))


def test_ik_batch_is_one_ik_a_pose():
    """The PA10's ik_batch (CapsuleArm's loop over its analytic ik): the same answers, an
    unreachable pose flagged with NaN joints."""
    pos = np.array([[0.6, 0.2, 0.3], [3.0, 0.0, 0.3], [0.4, -0.5, 0.5]])
    q, ok = ROBOT.ik_batch(pos, np.array([0.0, 0.0, 1.0]))
    assert ok.tolist() == [True, False, True]
    assert np.isnan(q[1]).all()
    np.testing.assert_array_equal(q[2], ROBOT.ik(ContainerPose(pos[2], 1.0)))


def test_joint_limit_is_named():
    # straight behind the base: S1 = 180 deg exceeds its 177 deg limit
    with pytest.raises(UnreachableError, match="S1") as e:
        ROBOT.ik(ContainerPose(np.array([-0.8, -0.001, 0.3]), math.pi))
    assert e.value.joint == "S1"


def test_capsules():
    q = ROBOT.ik(ContainerPose(np.array([0.3, -1.0, 0.2]), -math.pi / 2))
    a, b, radii = ROBOT.capsules(q[None], ContainerGeometry())
    assert ROBOT.capsule_names == ("upper_arm", "forearm", "hand", "container")
    np.testing.assert_allclose(radii, [0.06, 0.05, 0.04, 0.075])
    np.testing.assert_allclose(a[0, 0], [0, 0, 0.315], atol=1e-12)  # upper arm from frame 1
    np.testing.assert_allclose(b[0, 2], [0.3, -1.0, 0.2], atol=1e-9)  # hand ends at the container
    axis = b[0, 3] - a[0, 3]
    np.testing.assert_allclose(axis / np.linalg.norm(axis), [0, 0, 1], atol=1e-9)  # upright
    assert np.linalg.norm(axis) + 2 * 0.075 == pytest.approx(0.25)  # the container's height
    cup = ContainerGeometry()
    sym = ROBOT.capsules_casadi(ca.DM(q), cup.radius, cup.half_segment)
    for k, (sa, sb, r) in enumerate(sym):
        np.testing.assert_allclose(np.asarray(sa).ravel(), a[0, k], atol=1e-12)
        np.testing.assert_allclose(np.asarray(sb).ravel(), b[0, k], atol=1e-12)
        assert r == radii[k]


def test_every_capsule_stays_within_the_reach_sphere():
    """The bound planner/ uses to drop obstacles no configuration can touch."""
    rng = np.random.default_rng(11)
    q = _random_q(rng, 5000)
    pot = ContainerGeometry(radius=0.2, height=0.3)
    a, b, radii = ROBOT.capsules(q, pot)
    far = (
        np.maximum(
            np.linalg.norm(a - ROBOT.reach_centre, axis=-1),
            np.linalg.norm(b - ROBOT.reach_centre, axis=-1),
        )
        + radii
    )
    assert far.max() <= ROBOT.reach(pot) + 1e-9
    assert far.max() > 0.95 * ROBOT.reach(pot)  # and it is not loose


def test_described_mount_is_the_container_frame():
    from robots.urdf import rpy_matrix

    np.testing.assert_allclose(rpy_matrix(ROBOT.describe()["mount"].rpy), pa10.R7C, atol=1e-12)
