import casadi as ca
import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from planner import geometry

coord = st.floats(-2.0, 2.0, allow_nan=False)
point = st.tuples(coord, coord, coord)


def _brute(p1, q1, p2, q2, n=2001):
    s = np.linspace(0, 1, n)[:, None]
    a = p1 + s * (q1 - p1)
    # for each sample on segment 1, the exact distance to segment 2 (point-segment, clamped)
    d2 = q2 - p2
    L = d2 @ d2
    t = np.clip(((a - p2) @ d2) / L, 0, 1) if L > 0 else np.zeros(n)
    return np.min(np.linalg.norm(a - (p2 + t[:, None] * d2), axis=1))


@settings(max_examples=200, deadline=None)
@given(point, point, point, point)
def test_segment_distance_against_brute_force(p1, q1, p2, q2):
    p1, q1, p2, q2 = map(np.array, (p1, q1, p2, q2))
    d = geometry.segment_distance(p1, q1, p2, q2)
    brute = _brute(p1, q1, p2, q2)
    assert d <= brute + 1e-9  # exact minimum is never above a sampled one
    assert brute - d <= np.linalg.norm(q1 - p1) / 2000 + 1e-9  # and within the sampling step


def test_special_cases():
    z = np.zeros(3)
    e = np.eye(3)
    assert geometry.segment_distance(z, e[2], e[0], e[0] + e[2]) == 1.0  # parallel
    assert geometry.segment_distance(z, z, e[0], e[0]) == 1.0  # two points
    assert geometry.segment_distance(z, z, e[0] - e[1], e[0] + e[1]) == 1.0  # point vs segment
    assert geometry.segment_distance(-e[0], e[0], -e[1] + e[2], e[1] + e[2]) == 1.0  # crossing
    assert geometry.capsule_clearance(z, e[2], 0.1, e[0], e[0] + e[2], 0.2) == 0.7
    # batched
    d = geometry.segment_distance(np.zeros((5, 3)), np.tile(e[2], (5, 1)), e[0], e[0] + e[2])
    np.testing.assert_allclose(d, 1.0)


def test_casadi_distance_equals_numpy():
    x = ca.SX.sym("x", 12)
    f = ca.Function(
        "d", [x], [geometry.segment_distance_casadi(x[0:3], x[3:6], x[6:9], x[9:12], 0.0)]
    )
    rng = np.random.default_rng(0)
    pts = rng.normal(size=(500, 4, 3))
    pts[:100, 3] = pts[:100, 2]  # spheres
    pts[100:200, 3] = pts[100:200, 2] + (pts[100:200, 1] - pts[100:200, 0])  # parallel
    expected = geometry.segment_distance(pts[:, 0], pts[:, 1], pts[:, 2], pts[:, 3])
    got = np.array([float(f(p.ravel())) for p in pts])
    np.testing.assert_allclose(got, expected, atol=1e-9)
    # differentiable: the gradient is finite even at contact (smoothing)
    g = ca.Function(
        "g",
        [x],
        [ca.gradient(geometry.segment_distance_casadi(x[0:3], x[3:6], x[6:9], x[9:12]), x)],
    )
    touching = np.array([0, 0, 0, 0, 0, 1, 0, 0, 0.5, 1, 0, 0.5], dtype=float)
    assert np.all(np.isfinite(np.asarray(g(touching))))
