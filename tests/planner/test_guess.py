import numpy as np
import pytest

import robots
from planner import guess, pipeline
from tests.factories import seed_reference_spec, two_posts_spec

ROBOT = robots.get("pa10")


def _candidates(spec):
    lim = pipeline.limits_of(ROBOT, spec)
    q0 = pipeline.resolve(ROBOT, spec.start, None, "start", lim)
    qf = pipeline.resolve(ROBOT, spec.goal, q0, "goal", lim)
    return guess.candidates(ROBOT, q0, qf, spec.segments, lim.velocity, lim.jerk, spec.obstacles)


def test_two_posts_get_a_waypoint_at_each_bearing_first():
    """With two posts between the start and goal bearings, the first guesses go through a
    waypoint at each post's own bearing, in sweep order, with the container inside its near face
    by the inset (the whole arm lies in S1's vertical plane: only a retracted arm passes a
    post); they are tried first."""
    spec = two_posts_spec()
    names = [n for n, _ in _candidates(spec)]
    assert names[: len(guess.BEARING_INSET)] == [f"bearings {i:.2f}" for i in guess.BEARING_INSET]
    lim = pipeline.limits_of(ROBOT, spec)
    q0 = pipeline.resolve(ROBOT, spec.start, None, "start", lim)
    qf = pipeline.resolve(ROBOT, spec.goal, q0, "goal", lim)
    ends = ROBOT.fk(np.vstack([q0, qf])).container_position
    (rs, ts), (rg, tg) = [(float(np.hypot(*p[:2])), float(np.arctan2(p[1], p[0]))) for p in ends]
    span = float(np.angle(np.exp(1j * (tg - ts))))
    centres = [(o.a + o.b) / 2 for o in spec.obstacles]
    order = np.argsort([np.angle(np.exp(1j * (np.arctan2(c[1], c[0]) - ts))) for c in centres])
    rm = (rs + rg) / 2
    for inset in guess.BEARING_INSET:
        ways = guess._bearing_waypoints(ROBOT, q0, spec.obstacles, ts, span, rm, 0.2, inset)
        assert len(ways) == 3 and np.array_equal(ways[0], q0)
        p = ROBOT.fk(np.vstack(ways[1:])).container_position
        for k, o in zip(order, range(2), strict=True):
            c, post = centres[k], spec.obstacles[k]
            assert np.arctan2(p[o, 1], p[o, 0]) == pytest.approx(np.arctan2(c[1], c[0]), abs=1e-9)
            assert np.hypot(p[o, 0], p[o, 1]) <= np.hypot(c[0], c[1]) - post.radius - inset + 1e-9


def test_one_post_keeps_the_mid_way_detours():
    names = [n for n, _ in _candidates(seed_reference_spec())]
    assert names == ["inward", "inward-deep", "retracted"]
