"""planner.library: near repeats of a solved plan warm-start from it, and are verified as every
plan is; the library is bounded and keyed by everything but start, goal and deadline."""

import dataclasses
import math
import re

import numpy as np
import pytest

from planner import defaults, pipeline, runtime
from planner.library import Entry, Library, key
from planner.slosh import Container
from planner.spec import Suppression
from robots import registry
from robots.base import ContainerPose
from tests.factories import seed_reference_spec

R = defaults.LIBRARY_JOINT_RADIUS


def _entry(q0, qf, name="inward", motion_time=3.0) -> Entry:
    q0, qf = np.asarray(q0, float), np.asarray(qf, float)
    return Entry(q0, qf, None, name, None, None, motion_time=motion_time)


def test_the_nearest_entry_within_the_radius_on_every_joint_is_found():
    lib = Library(8)
    q0, qf = np.zeros(6), np.ones(6)
    lib.add("k", _entry(q0, qf, "a"))
    lib.add("k", _entry(q0 + 0.6 * R, qf, "b"))
    assert lib.near("k", q0 + 0.1 * R, qf).name == "a"
    assert lib.near("k", q0 + 0.5 * R, qf - 0.2 * R).name == "b"
    moved = qf.copy()
    moved[3] += 1.01 * R  # one joint beyond the radius is enough to miss
    assert lib.near("k", q0, moved) is None
    assert lib.near("other scene", q0, qf) is None
    assert lib.near("k", np.zeros(7), np.ones(7)) is None  # another arm's joints
    assert (lib.hits, lib.misses) == (2, 3)


def test_a_near_repeat_replaces_its_entry_and_the_oldest_is_evicted():
    lib = Library(2)
    lib.add("k", _entry(np.zeros(6), np.ones(6), "first"))
    lib.add("k", _entry(np.full(6, 0.4 * R), np.ones(6), "repeat"))  # within half the radius
    assert len(lib) == 1 and lib.near("k", np.zeros(6), np.ones(6)).name == "repeat"
    lib.add("k", _entry(np.full(6, 1.0), np.ones(6), "second"))
    lib.near("k", np.zeros(6), np.ones(6))  # "repeat" is now the most recently used
    lib.add("k", _entry(np.full(6, 2.0), np.ones(6), "third"))
    assert len(lib) == 2
    assert lib.near("k", np.full(6, 1.0), np.ones(6)) is None  # "second" went
    assert lib.near("k", np.zeros(6), np.ones(6)).name == "repeat"
    empty = Library(0)
    empty.add("k", _entry(np.zeros(6), np.ones(6)))
    assert len(empty) == 0
    with pytest.raises(ValueError):
        Library(-1)


def test_a_slower_or_warm_started_repeat_does_not_replace_the_kept_plan():
    """A warm start that fell into a slower optimum must not hand it on to later repeats, and
    a warm-started plan does not replace the plan solved from its guesses it came from."""
    lib = Library(4)
    lib.add("k", _entry(np.zeros(6), np.ones(6), "fast", 3.00))
    lib.add("k", _entry(np.full(6, 0.1 * R), np.ones(6), "slow", 3.10))
    assert len(lib) == 1 and lib.near("k", np.zeros(6), np.ones(6)).name == "fast"
    lib.add("k", _entry(np.full(6, 0.1 * R), np.ones(6), "as fast", 3.02))  # within 1 %
    assert len(lib) == 1 and lib.near("k", np.zeros(6), np.ones(6)).name == "as fast"
    lib.add("k", _entry(np.full(6, 0.2 * R), np.ones(6), "warm", 2.9), warm=True)
    assert len(lib) == 1 and lib.near("k", np.zeros(6), np.ones(6)).name == "as fast"
    lib.add("k", _entry(np.full(6, 0.7 * R), np.ones(6), "warm, further", 2.9), warm=True)
    assert len(lib) == 2  # beyond half the radius of every entry: a neighbourhood of its own


def test_the_key_is_the_scene_and_the_options_not_start_goal_or_deadline():
    import robots

    robot = robots.get("pa10")
    spec = seed_reference_spec()
    other_goal = ContainerPose(np.array([0.7, 0.45, 0.2]), 0.1)
    assert key(robot, spec) == key(robot, dataclasses.replace(spec, goal=other_goal))
    assert key(robot, spec) == key(robot, dataclasses.replace(spec, deadline=55.0))
    moved = (dataclasses.replace(spec.obstacles[0], radius=0.06),)
    assert key(robot, spec) != key(robot, dataclasses.replace(spec, obstacles=moved))
    assert key(robot, spec) != key(robot, dataclasses.replace(spec, segments=8))
    assert key(robot, spec) != key(robot, dataclasses.replace(spec, clearance_margin=0.02))
    assert key(robot, spec) != key(robots.get("ur5"), spec)


def _moved_goal(spec, dx: float, dy: float = 0.0):
    g = spec.goal
    return dataclasses.replace(spec, goal=ContainerPose(g.position + [dx, dy, 0.0], g.yaw))


@pytest.mark.slow
def test_a_near_repeat_warm_starts_and_is_as_good_as_a_cold_plan():
    """The seed reference case with the seed 000 container, method shape: a plan, then its goal
    moved 4 mm. The repeat is solved from the first plan (a note says so, a few IPOPT
    iterations) and passes the checks; it ends within 1 % of the motion time of the same
    request planned cold, with no more than 1.25 x its residual sway. A goal 0.3 m away plans
    cold."""
    spec = seed_reference_spec(
        liquid=Container(radius=0.075, fill_height=0.17),
        suppression=Suppression("shape", "zvd", "zvd"),
        deadline=120.0,
    )
    rt = runtime.default()
    first = pipeline.plan(spec)
    assert len(rt.library) == 1
    near = _moved_goal(spec, 0.004)
    warm = pipeline.plan(near)
    kinds = [n.kind for n in warm.notes]
    assert "warm_start" in kinds and "initial_guess" in kinds
    assert warm.solver.iterations < first.solver.iterations
    m = warm.metrics
    assert m.max_velocity_ratio <= 1.0 + 1e-6 and m.max_jerk_ratio <= 1.0 + 1e-6
    assert m.min_clearance >= spec.clearance_margin - 1e-6
    assert m.max_tilt_deg <= math.degrees(spec.tilt_tolerance) + 1e-3
    assert np.linalg.norm(warm.container_positions[-1] - near.goal.position) < 1e-5
    assert m.residual_wave_height is not None
    rt.library.clear()
    cold = pipeline.plan(near)
    assert "warm_start" not in [n.kind for n in cold.notes]
    assert m.motion_time <= 1.01 * cold.metrics.motion_time
    assert m.residual_sway_deg <= 1.25 * cold.metrics.residual_sway_deg
    far = _moved_goal(spec, -0.3, 0.3)  # the library's own lookup, not a fourth plan
    robot = registry.get("pa10")
    q0 = robot.ik(far.start)
    assert rt.library.near(key(robot, far), q0, robot.ik(far.goal, reference=q0)) is None
    assert rt.library.near(key(robot, near), cold.q[0], cold.q[-1]) is not None


@pytest.mark.slow
def test_a_near_repeat_whose_warm_start_stalls_is_solved_from_its_moved_knots():
    """The reference case (method none, 6 segments), then its goal moved 18 mm: from the kept
    multipliers IPOPT ran to its 360-iteration limit there (2.3-3.4 s, measured 2026-12-25),
    nearing another optimum; now it stops after WARM_MAX_ITER and solves from the moved knots
    alone (13-19 iterations at every distance), to a motion within 1 % of the kept one."""
    spec = seed_reference_spec(
        liquid=Container(radius=0.075, fill_height=0.17), suppression=Suppression("none")
    )
    first = pipeline.plan(spec)
    near = pipeline.plan(_moved_goal(spec, 0.018))
    text = next(n.text for n in near.notes if n.kind == "warm_start")
    its = int(re.search(r"\((\d+) IPOPT iterations", text)[1])
    assert its <= 80  # 30 from the multipliers at most, then 13-19 from the knots
    assert (
        abs(near.metrics.motion_time - first.metrics.motion_time)
        <= 0.01 * first.metrics.motion_time
    )
    m = near.metrics
    assert m.max_velocity_ratio <= 1.0 + 1e-6 and m.max_jerk_ratio <= 1.0 + 1e-6
    assert m.min_clearance >= spec.clearance_margin - 1e-6


@pytest.mark.slow
def test_a_near_repeat_of_method_nlp_starts_its_pendulum_nlp_from_the_kept_one():
    """Method "nlp" keeps what its pendulum NLP solved (its solution and the simulator's
    corrections) with the plan: a repeat with the goal moved 4 mm solves that NLP from it in a
    few iterations, where the plan solved it from the plain motion in 80-100, and is as calm,
    within 1 % of the motion time (measured in-process, 2026-12-20: 0.4-0.7 s a repeat instead
    of 4.7-5.6 s, the seed cup and the 0.2 m pendulum)."""
    spec = seed_reference_spec(
        liquid=Container(radius=0.075, fill_height=0.17),
        suppression=Suppression("nlp"),
        deadline=120.0,
    )

    def iterations(result):
        texts = [n.text for n in result.notes if n.kind == "nlp_solve"]
        return texts, [int(m[1]) for t in texts if (m := re.search(r"\((\d+) iterations", t))]

    first = pipeline.plan(spec)
    near_spec = _moved_goal(spec, 0.004)
    near = pipeline.plan(near_spec)
    texts, its = iterations(near)
    assert texts[0].startswith("started from a nearby plan's pendulum NLP")
    assert its and sum(its) < 0.3 * iterations(first)[1][0]
    m = near.metrics
    assert m.residual_sway_deg <= spec.suppression.residual_tolerance_deg
    assert m.motion_time <= 1.01 * first.metrics.motion_time
    assert m.max_velocity_ratio <= 1.0 + 1e-6 and m.max_jerk_ratio <= 1.0 + 1e-6
    assert m.min_clearance >= spec.clearance_margin - 1e-6
    assert np.linalg.norm(near.container_positions[-1] - near_spec.goal.position) < 1e-5


@pytest.mark.slow
def test_method_dp_and_auto_keep_every_method_s_start_for_their_near_repeats():
    """Method "dp" keeps its horizon and inputs with the plan: a repeat with the goal moved 4 mm
    starts its recursion there and converges in fewer iterations to as fast and calm a motion
    (over HTTP on 2026-12-25: 16-22 iterations instead of 35-45, 0.73-1.12 s a repeat instead
    of 1.5-1.8 s). Method "auto" keeps what each of its methods did, not only the winner's
    (its repeats 5.3-6.1 s before, 0.88-1.67 s after)."""
    spec = seed_reference_spec(
        liquid=Container(radius=0.075, fill_height=0.17),
        suppression=Suppression("dp"),
        deadline=120.0,
    )

    def dp_iterations(result):
        text = next(n.text for n in result.notes if n.text.startswith("dp: re-timed"))
        return text, int(re.search(r"in (\d+) iterations", text)[1])

    first = pipeline.plan(spec)
    near = pipeline.plan(_moved_goal(spec, 0.004))
    text, its = dp_iterations(near)
    assert "from a nearby plan's re-timing" in text
    assert its < dp_iterations(first)[1]
    assert near.metrics.motion_time <= 1.01 * first.metrics.motion_time
    assert near.metrics.residual_sway_deg <= spec.suppression.residual_tolerance_deg
    auto = dataclasses.replace(spec, suppression=Suppression("auto"))
    pipeline.plan(auto)
    robot = registry.get("pa10")
    q0 = robot.ik(auto.start)
    entry = runtime.default().library.near(key(robot, auto), q0, robot.ik(auto.goal, reference=q0))
    assert entry is not None and entry.sway is not None and entry.dp is not None


@pytest.mark.slow
def test_a_warm_start_of_another_scene_is_never_tried():
    """An entry is found only for the same obstacles: the post moved 1 cm plans cold."""
    spec = seed_reference_spec(deadline=120.0)
    pipeline.plan(spec)
    post = spec.obstacles[0]
    moved = dataclasses.replace(post, a=post.a + [0.01, 0, 0], b=post.b + [0.01, 0, 0])
    again = pipeline.plan(dataclasses.replace(spec, obstacles=(moved,)))
    assert "warm_start" not in [n.kind for n in again.notes]
    assert len(runtime.default().library) == 2


@pytest.mark.slow
def test_a_refused_warm_re_timing_is_solved_again_from_its_guess(monkeypatch):
    """bench/latency.py plan: on one near repeat of the pendulum case the re-timing NLP from
    the nearby plan's solution ended 20 ms slower than from its guess, with a residual over its
    bound, and the fixed point (0.2 s slower a motion, 2 s more work) was taken. Such a refusal,
    forced here, now runs the same NLP from its guess (beside the fixed point), which won on
    the nearby plan."""
    from planner.pipeline import method_shape

    real = method_shape.timed_for_shaping

    def refused_when_warm(*args, **kwargs):
        if len(args) > 13 and args[13] is not None:  # the nearby plan's primal-dual solution
            return None, "forced refusal"
        return real(*args, **kwargs)

    spec = seed_reference_spec(suppression=Suppression("shape", "zvd", "zvd"), deadline=120.0)
    first = pipeline.plan(spec)
    runtime.default().wait_for_background()  # the warm variant, built after the first solve
    monkeypatch.setattr(method_shape, "timed_for_shaping", refused_when_warm)
    near = pipeline.plan(_moved_goal(spec, 0.004))
    repair = " ".join(n.text for n in near.notes if n.kind == "shaping_retimed")
    assert "forced refusal" in repair and "from its guess" in repair
    assert "re-timed the NLP path" in repair  # the NLP's motion, not the fixed point's
    assert near.metrics.motion_time <= 1.01 * first.metrics.motion_time
    assert near.metrics.max_velocity_ratio <= 1.0 + 1e-6


def test_a_near_repeat_builds_the_warm_re_timing_it_needs():
    """A near repeat sent while the re-timing NLP's warm variant is not built yet (a plan just
    before leaves it building in the background) builds it, 0.9 s, and warm-starts the
    re-timing from the nearby plan's solution; it went cold from its guess before (4-5 s on
    bench/latency.py's first pendulum repeat)."""
    spec = seed_reference_spec(suppression=Suppression("shape", "zvd", "zvd"), deadline=120.0)
    first = pipeline.plan(spec)
    rt = runtime.default()
    rt.wait_for_background()
    timings = list(rt.timings._values.values())  # noqa: SLF001
    for built in timings:
        built._warm = None  # noqa: SLF001  as if its background build had not begun
    near = pipeline.plan(_moved_goal(spec, 0.004))
    repair = " ".join(n.text for n in near.notes if n.kind == "shaping_retimed")
    assert "re-timed the NLP path" in repair and "from a nearby plan's" in repair
    assert any(built.warm_ready for built in timings)
    # its looser tolerance (SHAPE_TIMING_WARM_TOL) costs no motion time on the 29.9 ms grid
    assert near.metrics.motion_time <= first.metrics.motion_time + 1e-9
    assert near.metrics.residual_sway_deg <= 1.25 * first.metrics.residual_sway_deg
