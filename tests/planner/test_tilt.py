"""Tilting compensation (seed 001 sec. 3.2): the rotation, the tilted IK, the compensating axis,
the wave model of a tilting container, and a tilted plan."""

import math
from dataclasses import replace

import numpy as np
import pytest

from planner import pipeline, spill, tilt
from planner.pendulum import Pendulum, simulate
from planner.slosh import Container, modes
from planner.spec import Suppression
from robots import registry
from robots.base import container_rotations
from tests.factories import SEED_PENDULUM, rest_to_rest, seed_reference_spec

SEED_CUP = Container(radius=0.075, fill_height=0.17, height=0.25)


def _rz(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _ry(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def test_the_smallest_rotation_is_seed_001_eq_15_with_the_angles_of_eqs_13_14():
    """Eqs. 13-14 give theta and phi from the acceleration; eq. 15's Rz(phi) Ry(-theta) Rz(-phi)
    turns the vessel's axis to (x'', y'', g + z'') / norm, as container_rotations does."""
    rng = np.random.default_rng(3)
    g = 9.81
    for _ in range(50):
        acc = rng.normal(0.0, 3.0, 3)
        yaw = rng.uniform(-math.pi, math.pi)
        theta = math.atan(math.hypot(acc[0], acc[1]) / (g + acc[2]))  # eq. 13
        phi = math.pi + math.atan2(acc[1], acc[0])  # eq. 14
        eq15 = _rz(phi) @ _ry(-theta) @ _rz(-phi)
        axis = np.array([acc[0], acc[1], g + acc[2]]) / np.linalg.norm([acc[0], acc[1], g + acc[2]])
        np.testing.assert_allclose(eq15[:, 2], axis, atol=1e-12)
        ours = container_rotations(np.array([yaw]), axis[None])[0]
        np.testing.assert_allclose(ours, eq15 @ _rz(yaw), atol=1e-12)
    # upright, eq. 15 is the identity whatever phi (the reason for its Rz(-phi))
    np.testing.assert_allclose(
        container_rotations(np.array([0.3]), np.array([[0, 0, 1.0]]))[0], _rz(0.3)
    )


@pytest.mark.parametrize("name", ["pa10", "ur5", "panda"])
def test_ik_path_reaches_tilted_poses_on_one_branch(name):
    robot = registry.get(name)
    m = 300
    s = np.linspace(0.0, 1.0, m)
    pos = np.array([0.6, -0.2, 0.35]) + s[:, None] * np.array([-0.1, 0.5, -0.05])
    yaw = 0.4 * s
    theta, phi = np.radians(15.0) * np.sin(np.pi * s), 2.0 * s
    axes = np.stack([np.sin(theta) * np.cos(phi), np.sin(theta) * np.sin(phi), np.cos(theta)], 1)
    q = robot.ik_path(pos, yaw, axes=axes)
    kin = robot.fk(q)
    np.testing.assert_allclose(kin.container_position, pos, atol=1e-9)
    np.testing.assert_allclose(kin.container_rotation, container_rotations(yaw, axes), atol=1e-8)
    assert np.abs(np.diff(q, axis=0)).max() < 0.02  # no branch jump between samples


def test_compensation_axes_follow_the_pendulum_and_are_upright_and_still_at_the_ends():
    pend = Pendulum.from_mode(modes(SEED_CUP, 1)[0])
    t, pos = rest_to_rest(0.3, 1.2, dt=0.002)
    axes = tilt.compensation_axes(t, pos, pend)
    np.testing.assert_allclose(axes[[0, -1]], [[0, 0, 1.0], [0, 0, 1.0]], atol=1e-9)
    rate = np.gradient(axes, t, axis=0)
    # still at the end: the rate there (a finite difference, O(dt^2)) is tiny next to its peak
    assert np.abs(rate[-1]).max() < 0.02 * np.abs(rate).max()
    sway = simulate(t, pos, pend)
    moving = sway.times <= t[-1] + 1e-12
    rel = tilt.relative_angles(sway.directions[moving], axes)
    # the liquid hardly moves relative to the tilting container (linear vs nonlinear pendulum)
    # until the last pendulum period, where the container turns upright under a swinging liquid
    # (this unshaped move leaves a residual: the tilt does not cancel it, a shaper does)
    before = t < t[-1] - pend.period
    assert rel[before].max() < 0.05 * sway.peak
    # eq. 13's quasi-static axis (apparent gravity) leaves much more of the swing
    acc = np.gradient(np.gradient(pos, t, axis=0), t, axis=0)
    quasi = np.column_stack([acc[:, 0], acc[:, 1], pend.gravity + acc[:, 2]])
    quasi /= np.linalg.norm(quasi, axis=1, keepdims=True)
    assert (
        tilt.relative_angles(sway.directions[moving], quasi)[before].max() > 3 * rel[before].max()
    )


def test_the_tilted_wave_model_matches_the_simulated_pendulum_relative_to_the_container():
    """The derived drive f_lat - L u_xy'' of the first mode against the nonlinear pendulum's bob
    offset in the container's frame, on a small move with an arbitrary smooth tilt (5 deg
    sideways and back): the model's offset is L (T^T n)_xy. Without the axis-turning term it is
    far off, so the term is needed."""
    ms = modes(SEED_CUP, 1)
    pend = Pendulum.from_mode(ms[0])
    t, pos = rest_to_rest(0.05, 1.5, dt=0.002)
    bump = np.radians(5.0) * np.sin(np.pi * t / t[-1]) ** 4
    axes = np.stack([np.zeros_like(t), np.sin(bump), np.cos(bump)], 1)
    acc = np.gradient(np.gradient(pos, t, axis=0), t, axis=0)
    sway = simulate(t, pos, pend)
    n = sway.directions[: t.size]
    frames = container_rotations(np.zeros(t.size), axes)
    offset = ms[0].pendulum_length * np.einsum("mji,mj->mi", frames, n)[:, :2]
    drive = spill.tilted_drive(t, acc, axes, SEED_CUP.gravity, ms)
    x = spill.modal_displacements(t, drive, ms)[:, 0]
    scale = np.abs(offset).max()
    assert np.abs(x - offset).max() < 0.05 * scale
    no_turn = (replace(ms[0], pendulum_length=0.0),)  # the same drive without L u_xy''
    x_wrong = spill.modal_displacements(t, spill.tilted_drive(t, acc, axes, 9.81, no_turn), ms)
    assert np.abs(x_wrong[:, 0] - offset).max() > 3 * np.abs(x - offset).max()


@pytest.mark.slow
def test_a_tilted_plan_keeps_the_liquid_still_relative_to_the_container():
    """The reference case with the seed cup, "shape": with the tilt the sway relative to the
    container in transit is at least 90 % lower and the residual no worse, in a motion at most
    1.5 x as long (the jerk-bounded tilt on a slowed motion; the tilt that followed the liquid
    exactly needed 2.0 x); the container is upright at rest and the returned joints move
    within their velocity limits."""
    spec = seed_reference_spec(liquid=SEED_CUP, suppression=Suppression("shape"))
    upright = pipeline.plan(spec)
    tilted = pipeline.plan(replace(spec, suppression=Suppression("shape", tilt=True)))
    m0, m1 = upright.metrics, tilted.metrics
    assert m1.max_relative_sway_deg <= 0.1 * m0.max_relative_sway_deg
    assert m1.motion_time <= 1.5 * m0.motion_time
    assert m1.residual_sway_deg <= m0.residual_sway_deg
    assert m1.max_wave_height < m0.max_wave_height
    assert m1.max_tilt_deg > 1.0  # it did tilt
    np.testing.assert_allclose(tilted.container_axes[[0, -1]], [[0, 0, 1.0]] * 2, atol=1e-6)
    robot = registry.get("pa10")
    assert np.all(np.abs(tilted.qd) <= robot.velocity_limits * (1 + 1e-6))
    assert any(n.kind == "tilt" for n in tilted.notes)


@pytest.mark.slow
def test_nlp_plans_the_tilt_inside_its_nlp_and_the_liquid_follows_the_container():
    """Method "nlp" with a tilt (the container's axis tied to its pendulum at the NLP's samples,
    planner.nlp "follow" rows), the reference case with the 0.2 m pendulum: re-simulated from
    the returned joints alone (FK and the nonlinear pendulum, not the planner's metrics), the
    liquid stays within 1.2 deg of the container axis in transit, at most 10 % of the upright
    plan's sway, in a motion at most 1.1 x as long, calm at rest, upright at both ends.
    Measured when written: 1.06 against 12.17 deg, 3.19 against 3.13 s."""
    spec = seed_reference_spec(suppression=Suppression("nlp"))
    upright = pipeline.plan(spec)
    tilted = pipeline.plan(replace(spec, suppression=Suppression("nlp", tilt=True)))
    robot = registry.get("pa10")
    kin = robot.fk(tilted.q)
    sway = simulate(tilted.times, kin.container_position, SEED_PENDULUM)
    axes = kin.container_rotation[:, :, 2]
    relative = math.degrees(tilt.relative_in_transit(sway, tilted.times, axes).max())
    assert relative <= 1.2
    assert relative <= 0.1 * upright.metrics.max_relative_sway_deg
    assert relative == pytest.approx(tilted.metrics.max_relative_sway_deg, abs=0.05)
    assert tilted.metrics.motion_time <= 1.1 * upright.metrics.motion_time
    tol = spec.suppression.residual_tolerance_deg
    assert sway.residual_deg <= tol
    assert tilted.metrics.max_tilt_deg > 5.0  # it did tilt, as far as the liquid swings
    np.testing.assert_allclose(axes[[0, -1]], [[0, 0, 1.0]] * 2, atol=1e-6)
    assert any("planned in the NLP" in n.text for n in tilted.notes)


def _lp_case(jerk: float):
    """A 3 s sway of the seed cup's pendulum to follow with two 'joints' that are the tilt's
    two offsets themselves (maps the identity), at rest, the jerk capped at ``jerk``."""
    h, k = 0.02, 151
    t = h * np.arange(k)
    target = np.column_stack([0.2 * np.sin(2 * np.pi * t / 0.8), 0.1 * np.sin(2 * np.pi * t / 1.2)])
    target *= np.sin(np.pi * t / t[-1])[:, None] ** 2
    maps = np.broadcast_to(np.eye(2), (k, 2, 2))
    zero = [np.zeros((k, 2))] * 4 + [np.zeros((k - 1, 2))] * 2
    caps = (np.full(2, -1.0), np.full(2, 1.0), np.full(2, np.inf), np.full(2, np.inf))
    caps = (*caps, np.full(2, jerk))
    return t, target, tilt.bounded_offsets(h, target, np.zeros((k, 2)), maps, zero, caps, 0.5)


@pytest.mark.parametrize("jerk", [20.0, 200.0, 5000.0])
def test_the_bounded_tilt_holds_its_jerk_cap_and_follows_as_closely_as_it_can(jerk):
    """The linear program's tilt, checked on a 1 ms grid by the B-spline's own derivatives: its
    jerk within the cap (the third difference of the control points is the spline's jerk,
    exactly), zero with its first two derivatives at both ends; the relative offset at the grid
    points within the reported worst (the octagon: at most 1 / cos 22.5 deg over); the worst
    falls as the cap rises, to nearly nothing when the cap is no constraint."""
    t, target, (spline, worst, excess) = _lp_case(jerk)
    assert excess == 0.0
    fine = np.linspace(0.0, t[-1], 3001)
    assert np.abs(spline(fine, 3)).max() <= jerk * (1 + 1e-6)
    for d in range(3):
        np.testing.assert_allclose(spline(np.array([0.0, t[-1]]), d), 0.0, atol=1e-9)
    rel = np.linalg.norm(target - spline(t), axis=1).max()
    assert rel <= worst / math.cos(math.pi / 8) + 1e-9
    assert worst < np.linalg.norm(target, axis=1).max()
    worse = _lp_case(jerk / 2)[2][1]
    assert worse >= worst - 1e-9
    if jerk >= 5000.0:
        assert worst < 0.01 * np.linalg.norm(target, axis=1).max()


def test_the_bounded_tilt_keeps_a_joint_within_the_cap_left_by_the_upright_motion():
    """A joint whose upright motion already uses part of its jerk: the tilt's part is held to
    what is left (cap less the upright envelope), and where the upright motion alone is at the
    cap the tilt cannot add to it."""
    t, target, _ = _lp_case(1.0)
    k, h = t.size, t[1] - t[0]
    maps = np.zeros((k, 1, 2))
    maps[:, 0, 0] = 2.0  # one joint, turned twice as far as the x offset
    used = np.full((k - 1, 1), 30.0)  # the upright jerk on every interval
    env = [np.zeros((k, 1))] * 4 + [-used, used]
    caps = (np.full(1, -9.0), np.full(1, 9.0), np.full(1, np.inf), np.full(1, np.inf), 50.0)
    spline, _, excess = tilt.bounded_offsets(h, target, np.zeros((k, 1)), maps, env, caps, 0.5)
    assert excess < 1e-9
    joint_jerk = 2.0 * spline(np.linspace(0.0, t[-1], 3001), 3)[:, 0]
    assert np.all(joint_jerk <= 20.0 * (1 + 1e-6))  # 50 less the upright 30 upwards
    assert np.all(joint_jerk >= -80.0 * (1 + 1e-6))  # and 50 + 30 downwards
    assert joint_jerk.max() > 19.0  # it uses what is left


@pytest.mark.slow
def test_a_deadline_during_the_slower_re_plans_keeps_the_tilt_in_hand(monkeypatch):
    """The deadline stops the first slower re-plan (its run_method raises as a deadline would):
    the full-speed bounded tilt comes back, verified, its note saying a longer deadline gives
    a closer one."""
    from planner.errors import DeadlineExceeded
    from planner.pipeline import tilting

    real, calls = tilting.run_method, []

    def cut(ctx, candidates):
        calls.append(len(calls))
        if len(calls) > 1:
            raise DeadlineExceeded("stopped by the test's deadline")
        return real(ctx, candidates)

    monkeypatch.setattr(tilting, "run_method", cut)
    spec = seed_reference_spec(liquid=SEED_CUP, suppression=Suppression("shape", tilt=True))
    r = pipeline.plan(spec)
    assert len(calls) == 2  # the method at full speed, then the re-plan the deadline stopped
    assert r.metrics.max_relative_sway_deg < r.metrics.max_sway_deg
    assert r.metrics.max_tilt_deg > 1.0
    assert r.metrics.max_velocity_ratio <= 1.0 + 1e-6 and r.metrics.max_jerk_ratio <= 1.0 + 1e-6
    (note,) = [n for n in r.notes if n.text.startswith("tilt: the liquid stays within")]
    assert "send a longer deadline" in note.text and note.kind == "tilt"
