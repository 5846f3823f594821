import numpy as np
import pytest

from planner.spline import SplineTrajectory, made_consistent


def _spline(rng, n=5, nj=3):
    """A C2 spline built by integrating random jerks from rest."""
    h = rng.uniform(0.2, 0.6, n)
    jerks = rng.normal(size=(n, nj))
    p, v, a = [rng.normal(size=nj)], [np.zeros(nj)], [np.zeros(nj)]
    for i in range(n):
        hi, j = h[i], jerks[i]
        p.append(p[-1] + v[-1] * hi + a[-1] * hi**2 / 2 + j * hi**3 / 6)
        v.append(v[-1] + a[-1] * hi + j * hi**2 / 2)
        a.append(a[-1] + j * hi)
    return SplineTrajectory(h, np.array(p), np.array(v), np.array(a), jerks)


def test_evaluation_matches_knots_and_derivatives():
    tr = _spline(np.random.default_rng(1))
    assert tr.knot_continuity_error() < 1e-12
    q, qd, qdd, _ = tr.evaluate(tr.knot_times)
    np.testing.assert_allclose(q, tr.positions, atol=1e-12)
    np.testing.assert_allclose(qd, tr.velocities, atol=1e-12)
    np.testing.assert_allclose(qdd, tr.accelerations, atol=1e-12)
    # derivatives against central differences of the positions
    t = np.linspace(0.01, tr.duration - 0.01, 300)
    eps = 1e-5
    qp, qm = tr.evaluate(t + eps)[0], tr.evaluate(t - eps)[0]
    np.testing.assert_allclose((qp - qm) / (2 * eps), tr.evaluate(t)[1], atol=1e-6)


def test_c2_continuity_at_knots():
    tr = _spline(np.random.default_rng(2))
    eps = 1e-9
    for tk in tr.knot_times[1:-1]:
        left, right = tr.evaluate([tk - eps]), tr.evaluate([tk + eps])
        for k in range(3):
            np.testing.assert_allclose(left[k], right[k], atol=1e-6)


def test_rest_outside_and_grid():
    tr = _spline(np.random.default_rng(3))
    q, qd, _, qddd = tr.evaluate([-1.0, tr.duration + 1.0])
    np.testing.assert_allclose(q, tr.positions[[0, -1]])
    assert np.all(qd == 0) and np.all(qddd == 0)
    g = tr.on_grid(0.01)
    assert g.duration == pytest.approx(round(g.duration / 0.01) * 0.01, abs=1e-12)
    assert tr.duration <= g.duration < tr.duration + 0.01
    assert np.all(np.abs(g.velocities) <= np.abs(tr.velocities) + 1e-15)  # slowed, never sped up


def test_refined_is_the_same_motion_on_more_segments():
    tr = _spline(np.random.default_rng(4))
    fine = tr.refined(9)
    assert fine.n_segments == 9 and fine.knot_continuity_error() < 1e-12
    assert fine.durations.max() <= tr.durations.max()
    t = np.linspace(0.0, tr.duration, 777)
    for a, b in zip(tr.evaluate(t), fine.evaluate(t), strict=True):
        np.testing.assert_allclose(a, b, atol=1e-12)
    np.testing.assert_array_equal(tr.refined(tr.n_segments).durations, tr.durations)


@pytest.mark.parametrize("c", [0.6, 1.0, 1.7])
def test_uniform_warp_is_the_motion_on_a_scaled_clock(c):
    """A constant stretch c (below 1: faster) gives q(t / c), padded at rest to the period."""
    from planner.spline import warped

    traj = _spline(np.random.default_rng(3))
    dt, period = 1e-3, 0.01
    m = int(round(traj.duration / dt)) + 1
    q = warped(traj, np.full(m, c), dt, period)
    t = dt * np.arange(q.shape[0])
    end = (m - 1) * dt  # the original grid's last sample (this spline does not end at rest)
    assert t[-1] == pytest.approx(np.ceil(c * end / period - 1e-9) * period, abs=1e-9)
    expect = traj.evaluate(np.minimum(t / c, end))[0]
    np.testing.assert_allclose(q, expect, atol=1e-9)


def _weighted(tr, t_unit):
    """The interior knot states and the jerks, each in radians of position (made_consistent's
    weights)."""
    inner = slice(1, tr.n_segments)
    return np.concatenate(
        [
            tr.positions[inner].ravel(),
            (tr.velocities[inner] * t_unit).ravel(),
            (tr.accelerations[inner] * t_unit**2).ravel(),
            (tr.jerks * t_unit**3).ravel(),
        ]
    )


def test_made_consistent_is_the_nearest_c2_spline_with_the_same_ends():
    """An iterate with mismatched knots (what IPOPT leaves at its iteration limit) becomes a C2
    spline with the same ends; being a projection onto the consistent splines, it is no further
    from any consistent spline (here the unperturbed one) than the iterate was."""
    rng = np.random.default_rng(5)
    tr = _spline(rng, n=6, nj=4)
    np.testing.assert_allclose(made_consistent(tr).positions, tr.positions, atol=1e-12)
    inner = slice(1, tr.n_segments)
    off = SplineTrajectory(
        tr.durations,
        np.vstack(
            [
                tr.positions[:1],
                tr.positions[inner] + 1e-3 * rng.normal(size=(5, 4)),
                tr.positions[-1:],
            ]
        ),
        tr.velocities,
        tr.accelerations
        + np.vstack([np.zeros((1, 4)), 1e-2 * rng.normal(size=(5, 4)), np.zeros((1, 4))]),
        tr.jerks + 1e-1 * rng.normal(size=tr.jerks.shape),
    )
    assert off.knot_continuity_error() > 1e-3
    fixed = made_consistent(off)
    assert fixed.knot_continuity_error() < 1e-12
    for ends in ("positions", "velocities", "accelerations"):
        np.testing.assert_array_equal(getattr(fixed, ends)[[0, -1]], getattr(tr, ends)[[0, -1]])
    t_unit = float(np.mean(tr.durations))
    ref = _weighted(tr, t_unit)
    assert np.linalg.norm(_weighted(fixed, t_unit) - ref) <= np.linalg.norm(
        _weighted(off, t_unit) - ref
    )
    np.testing.assert_allclose(made_consistent(fixed).jerks, fixed.jerks, atol=1e-9)


def test_peaks_are_the_largest_rates_on_a_dense_grid():
    tr = _spline(np.random.default_rng(6), n=7, nj=3)
    vel, acc, jerk = tr.peaks()
    grid = np.concatenate([np.linspace(0.0, tr.duration, 200001), tr.knot_times])
    _, qd, qdd, qddd = tr.evaluate(grid)
    np.testing.assert_allclose(vel, np.abs(qd).max(axis=0), rtol=1e-8)
    np.testing.assert_allclose(acc, np.abs(qdd).max(axis=0), rtol=1e-8)
    np.testing.assert_allclose(jerk, np.abs(qddd).max(axis=0), rtol=1e-12)
