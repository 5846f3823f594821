"""robots.urdf: URDF arms through pinocchio (FK, IK, capsules, validation)."""

import math
import pathlib

import casadi as ca
import numpy as np
import pinocchio as pin
import pytest
import scipy.optimize

import robots
from robots import capsules, registry
from robots.base import ContainerGeometry, ContainerPose, Robot, UnreachableError
from robots.urdf import RobotModelError, URDFArm

ARMS = ("ur5", "panda")


def _random_q(robot, rng, n):
    return rng.uniform(robot.position_lower, robot.position_upper, (n, robot.n_joints))


def test_registry_knows_the_built_in_arms():
    assert set(robots.names()) >= {"pa10", "ur5", "panda"}
    for name in ARMS:
        arm = robots.get(name)
        assert isinstance(arm, Robot) and arm is robots.get(name)
    assert robots.get("ur5").n_joints == 6 and robots.get("panda").n_joints == 7
    assert "panda_finger_joint1" not in robots.get("panda").joint_names  # off the chain: locked


@pytest.mark.parametrize("name", ARMS)
def test_fk_equals_pinocchio(name):
    """The numpy and the CasADi FK against pinocchio's own, on random configurations: the
    container frame (tool frame times the mount, in the base frame) and every capsule end."""
    arm = robots.get(name)
    model, data = arm.model, arm.model.createData()
    rng = np.random.default_rng(3)
    q = _random_q(arm, rng, 200)
    kin = arm.fk(q)
    base = model.getFrameId(arm.desc.base_frame)
    tool = model.getFrameId(arm.desc.tool_frame)
    for i in range(q.shape[0]):
        pin.framesForwardKinematics(model, data, q[i])
        inv = np.linalg.inv(data.oMf[base].homogeneous)
        t = inv @ data.oMf[tool].homogeneous @ arm.desc.mount.matrix()
        np.testing.assert_allclose(kin.container_position[i], t[:3, 3], atol=1e-9)
        np.testing.assert_allclose(kin.container_rotation[i], t[:3, :3], atol=1e-9)
        for k, spec in enumerate(arm.desc.capsules):
            frame = inv @ data.oMf[model.getFrameId(spec.frame)].homogeneous
            cap = arm.link_capsules[k]
            for end, col in ((spec.a, cap.frame_a), (spec.b, cap.frame_b)):
                np.testing.assert_allclose(
                    kin.frames[i, col], frame[:3, :3] @ end + frame[:3, 3], atol=1e-9
                )
        frames, rot = arm.fk_casadi()(ca.DM(q[i]))
        np.testing.assert_allclose(np.asarray(frames).T, kin.frames[i], atol=1e-9)
        np.testing.assert_allclose(np.asarray(rot), kin.container_rotation[i], atol=1e-9)


@pytest.mark.parametrize("name", ARMS)
def test_capsules_enclose_the_collision_geometry(name):
    """Every vertex of every collision mesh and every sphere and cylinder of the collision URDF
    lies inside its link's capsule in the data file (the refit prints the same figure)."""
    arm = robots.get(name)
    cfg = __import__("json").loads((registry.DATA / f"{name}.json").read_text())
    root = registry.example_robot_data()
    geometry = capsules.link_geometry(
        (root / "robots" / cfg["collision_urdf"]).read_text(), [str(root.parent)]
    )
    worst = -math.inf
    for spec in arm.desc.capsules:
        pts, rho = geometry[spec.frame]
        out = capsules.protrusion(pts, rho, np.array(spec.a), np.array(spec.b), spec.radius)
        worst = max(worst, out)
    print(f"{name}: largest protrusion {worst * 1000:.4f} mm")
    assert worst <= 1e-6


def test_capsule_fit_is_tight_on_a_known_shape():
    """Points of a cylinder of radius 0.05 and length 0.3: a capsule round its axis, no larger
    than the obvious one (radius 0.05 along the axis, 0.3 long), containing every point."""
    ang = np.linspace(0, 2 * math.pi, 200, endpoint=False)
    ring = np.c_[0.05 * np.cos(ang), 0.05 * np.sin(ang)]
    pts = np.vstack([np.c_[ring, np.full(200, z)] for z in (-0.15, 0.15)]) + [0.1, 0.2, 0.3]
    a, b, r = capsules.fit(pts)
    assert r == pytest.approx(0.05, abs=1e-3)
    axis = (b - a) / np.linalg.norm(b - a)
    assert abs(axis[2]) == pytest.approx(1.0, abs=1e-9)
    length = np.linalg.norm(b - a)
    assert math.pi * r**2 * length + 4 / 3 * math.pi * r**3 <= (
        math.pi * 0.05**2 * 0.3 + 4 / 3 * math.pi * 0.05**3 + 1e-12
    )
    assert capsules.protrusion(pts, None, a, b, r) <= 1e-12


def _upright_poses(arm, rng, n):
    """Reachable upright poses: random configurations projected to upright by the IK's own
    Newton step from there (a pose some configuration within the limits reaches)."""
    q = _random_q(arm, rng, 4 * n)
    kin = arm.fk(q)
    pos, yaw = kin.container_position, kin.yaw
    q_up, err = arm._newton(q, pos, yaw, q)
    ok = (err < 1e-10) & (pos[:, 2] > 0.05)
    return pos[ok][:n], yaw[ok][:n]


@pytest.mark.slow
@pytest.mark.parametrize("name", ARMS)
def test_ik_round_trips_1000_upright_poses(name):
    arm = robots.get(name)
    pos, yaw = _upright_poses(arm, np.random.default_rng(7), 1000)
    assert len(pos) == 1000
    q, ok = arm.ik_batch(pos, yaw)
    assert ok.all()
    kin = arm.fk(q)
    assert np.all(q >= arm.position_lower - 1e-12) and np.all(q <= arm.position_upper + 1e-12)
    worst = float(np.linalg.norm(kin.container_position - pos, axis=1).max())
    assert np.hypot(*kin.container_rotation[:, :2, 2].T).max() < 1e-8  # arccos: 1.5e-8 grain
    assert np.abs(np.remainder(kin.yaw - yaw + np.pi, 2 * np.pi) - np.pi).max() < 1e-8
    print(f"{name}: worst FK(IK(x)) error {worst:.2e} m")
    assert worst < 1e-6


def test_a_redundant_arm_s_ik_is_pulled_to_its_reference_and_converges():
    """The Panda's null space is pulled towards the reference posture without leaking into the
    pose: the answer is the configuration of that pose nearest the reference along its
    self-motion (the pull's projected gradient vanishes there), and the Gauss-Newton steps
    converge while the pull runs. With the damped projector the pull held the example's start
    at a residual of 1.4e-7 until the pull's last iteration (55 steps of 60; now 15)."""
    arm = robots.get("panda")
    pos, yaw = _upright_poses(arm, np.random.default_rng(5), 30)
    steps = []
    real = arm._residual

    def counted(q, *args, **kwargs):
        steps.append(len(q))
        return real(q, *args, **kwargs)

    reached, counts = 0, []
    for i in range(len(pos)):  # one pose at a time, from the reference alone
        arm._residual = counted
        steps.clear()
        try:
            q, err = arm._newton(arm.reference[None], pos[i : i + 1], yaw[i : i + 1], arm.reference)
        finally:
            del arm._residual
        margin = np.minimum(q[0] - arm.position_lower, arm.position_upper - q[0]).min()
        if err[0] > 1e-10 or margin < 0.01:  # not reached from this seed, or near a limit
            continue
        reached += 1
        counts.append(len(steps))
        _, jac = arm._residual(q, pos[i : i + 1], yaw[i : i + 1])
        null = np.eye(arm.n_joints) - np.linalg.pinv(jac[0]) @ jac[0]
        assert np.abs(null @ (arm.reference - q[0])).max() < 1e-6
    assert reached >= 8
    assert max(counts) <= 30, counts  # 53-55 with the damped projector


@pytest.mark.parametrize("name", ARMS)
def test_ik_batch_gives_the_answers_of_one_ik_a_pose(name):
    """The batched IK takes each pose's steps as ik() of that pose alone: the same answers, an
    unreached pose flagged (ik raises there), per-pose references honoured."""
    arm = robots.get(name)
    pos, yaw = _upright_poses(arm, np.random.default_rng(3), 12)
    far = np.vstack([pos, [[5.0, 0.0, 0.5]]])
    refs = np.vstack(
        [arm.reference] * 6
        + [np.clip(arm.reference + 0.3, arm.position_lower, arm.position_upper)] * 7
    )
    q, ok = arm.ik_batch(far, np.r_[yaw, 0.0], refs)
    assert ok.tolist() == [True] * 12 + [False]
    for i in range(12):
        np.testing.assert_array_equal(q[i], arm.ik(ContainerPose(pos[i], float(yaw[i])), refs[i]))
    with pytest.raises(UnreachableError):
        arm.ik(ContainerPose(far[12], 0.0))


@pytest.mark.parametrize("name", ARMS)
def test_ik_path_stays_on_its_branch(name):
    """A 2 s arc of upright poses at 1 ms: consecutive solutions stay close (no branch jump)
    and every pose is reached."""
    arm = robots.get(name)
    kin = arm.fk(arm.reference)
    start = kin.container_position[0]
    t = np.linspace(0.0, 1.0, 2001)
    s = 10 * t**3 - 15 * t**4 + 6 * t**5
    pos = start + np.outer(s, [-0.1, 0.25, 0.05])
    yaw = kin.yaw[0] + 0.5 * s
    q = arm.ik_path(pos, yaw, reference=arm.reference)
    back = arm.fk(q)
    assert np.abs(back.container_position - pos).max() < 1e-8
    assert np.hypot(*back.container_rotation[:, :2, 2].T).max() < 1e-8
    assert np.abs(np.diff(q, axis=0)).max() < 0.01  # rad per 1 ms sample
    first = arm.ik(ContainerPose(pos[0], yaw[0]), arm.reference)
    np.testing.assert_allclose(q[0], first, atol=1e-9)


def _arc(arm):
    """ik_path's test arc: 2 s of upright poses at 1 ms from the reference posture's pose."""
    kin = arm.fk(arm.reference)
    t = np.linspace(0.0, 1.0, 2001)
    s = 10 * t**3 - 15 * t**4 + 6 * t**5
    pos = kin.container_position[0] + np.outer(s, [-0.1, 0.25, 0.05])
    return pos, kin.yaw[0] + 0.5 * s


@pytest.mark.parametrize("name", ARMS)
def test_ik_path_from_a_seed_gives_the_path_of_the_sequence(name):
    """A seed near the answer (the sequence's path, each joint off by up to 0.05 rad, smoothly)
    gives that path again in one batched solve, equal to 1e-8 rad; a 7-joint arm's seeded path
    is the configuration nearest the seed at each pose instead (its redundancy: checked against
    scipy's SLSQP on that problem) and as smooth as the sequence's (third differences). A seed
    on no branch of the path (2 rad off) is ignored, and the sequence's path comes back."""
    arm = robots.get(name)
    pos, yaw = _arc(arm)
    q = arm.ik_path(pos, yaw, reference=arm.reference)
    wobble = 0.05 * np.sin(np.linspace(0.0, 3.0, len(q)))[:, None] * np.ones(arm.n_joints)
    seed = q + wobble
    seeded = arm.ik_path(pos, yaw, reference=arm.reference, seed=seed)
    back = arm.fk(seeded)
    assert np.abs(back.container_position - pos).max() < 1e-8
    assert np.hypot(*back.container_rotation[:, :2, 2].T).max() < 1e-8
    assert np.abs(np.diff(seeded, axis=0)).max() < 0.01
    if arm.n_joints == 6:
        np.testing.assert_allclose(seeded, q, atol=1e-8)
    else:
        third = np.abs(np.diff(seeded, 3, axis=0)).max()
        assert third <= 1.01 * np.abs(np.diff(q, 3, axis=0)).max() + 1e-12
        for i in (500, 1000, 1500):
            nearest = _nearest_configuration(arm, pos[i], yaw[i], seed[i])
            gap = np.linalg.norm(seeded[i] - seed[i]) - np.linalg.norm(nearest - seed[i])
            assert -1e-9 < gap < 1e-4 * np.linalg.norm(nearest - seed[i])
    far = arm.ik_path(pos, yaw, reference=arm.reference, seed=q + 2.0)
    np.testing.assert_allclose(far, q, atol=1e-12)


def _nearest_configuration(arm, pos, yaw, seed):
    """The upright configuration at (pos, yaw) nearest ``seed`` (Euclidean, in joint space), by
    scipy's SLSQP from the seed: an independent solution of what a seeded ik_path does."""

    def error(x):
        kin = arm.fk(x[None])
        turn = np.angle(np.exp(1j * (kin.yaw[0] - yaw)))
        return np.r_[kin.container_position[0] - pos, kin.container_rotation[0, :2, 2], turn]

    best = scipy.optimize.minimize(
        lambda x: np.sum((x - seed) ** 2),
        seed,
        constraints={"type": "eq", "fun": error},
        method="SLSQP",
        options={"ftol": 1e-14, "maxiter": 500},
    )
    assert best.success and np.abs(error(best.x)).max() < 1e-10
    return best.x


def test_unreachable_pose_says_how_far():
    arm = robots.get("ur5")
    with pytest.raises(UnreachableError, match="mm away"):
        arm.ik(ContainerPose(np.array([2.5, 0.0, 0.3]), 0.0))


def test_the_container_capsule_follows_the_mount():
    arm = robots.get("ur5")
    pot = ContainerGeometry(radius=0.1, height=0.3)
    a, b, radii = arm.capsules(arm.reference[None], pot)
    axis = b[0, -1] - a[0, -1]
    np.testing.assert_allclose(axis / np.linalg.norm(axis), [0, 0, 1], atol=1e-6)  # upright
    assert np.linalg.norm(axis) == pytest.approx(0.3 - 0.2) and radii[-1] == 0.1
    assert np.linalg.norm(a[0, :-1] - arm.reach_centre, axis=-1).max() + 0.1 < arm.reach(pot)


def _ur5_text():
    return (registry.example_robot_data() / "robots/ur_description/urdf/ur5_robot.urdf").read_text()


@pytest.mark.parametrize(
    ("edit", "tool", "element"),
    [
        (lambda x: x[: len(x) // 2], "tool0", "urdf"),
        (lambda x: x, "tool9", "tool_frame"),
        (lambda x: x.replace('velocity="3.15"', 'velocity="0"', 1), "tool0", "shoulder_pan_joint"),
    ],
)
def test_bad_urdfs_name_the_element(edit, tool, element):
    from robots.urdf import ArmDescription, Mount

    desc = ArmDescription(
        name="mine",
        urdf=edit(_ur5_text()),
        base_frame="base_link",
        tool_frame=tool,
        mount=Mount(),
        capsules=(),
        jerk_limits=(50.0,) * 6,
    )
    with pytest.raises(RobotModelError) as e:
        URDFArm(desc)
    assert e.value.element == element


def test_a_directory_of_robots_joins_the_registry(tmp_path):
    """SLOSH_ROBOTS_DIR: NAME.json with its URDF relative to the folder becomes robot NAME."""
    import json
    import shutil

    here = pathlib.Path(__file__).parents[1] / "data" / "scara.urdf"
    shutil.copy(here, tmp_path / "scara.urdf")
    cfg = {
        "urdf": "scara.urdf",
        "base_frame": "base_link",
        "tool_frame": "flange",
        "mount": {"xyz": [0, 0, -0.15]},
        "jerk_limits": [40.0],
        "reference": [0.3, 0.6, 0.1, 0.0],
    }
    (tmp_path / "myscara.json").write_text(json.dumps(cfg))
    try:
        assert registry.load_directory(tmp_path) == ("myscara",)
        arm = robots.get("myscara")
        assert arm.joint_names == ("shoulder", "elbow", "slide", "wrist")
        assert list(arm.jerk_limits) == [40.0] * 4 and len(arm.link_capsules) == 3
    finally:
        registry._FACTORIES.pop("myscara", None)
        registry._INSTANCES.pop("myscara", None)
