"""Tests for drake_tactile.probing: random / active touch probing (Fig. 3e/f)."""

from __future__ import annotations

import numpy as np
import pytest

from drake_tactile.gpis import GPImplicitSurface
from drake_tactile.objects import make_object
from drake_tactile.probing import ProbingResult, run_point_probing
from drake_tactile.surface import extract_surface

RES = 16  # coarse marching-cubes grid: nodes along the longest axis


@pytest.fixture(scope="module")
def sphere():
    return make_object("sphere", radius=0.15)


class _Scripted:
    """A ground-truth object whose random surface samples are scripted."""

    def __init__(self, obj, samples):
        self._obj = obj
        self._samples = list(np.asarray(samples, float))

    def sample_surface(self, n, rng=None, include_support=False):
        assert n == 1
        return self._samples.pop(0)[None, :]

    def __getattr__(self, name):
        return getattr(self._obj, name)


def _dense_variance(X, Q, length=0.2, noise=0.3):
    """GP variance (3) at Q (m, 3) from data X (n, 3) by a dense solve."""

    def k(A, B):
        d2 = ((A[:, None, :] - B[None, :, :]) ** 2).sum(-1)
        return 1.0 / np.sqrt(d2 + length**2)

    G = k(X, X) + noise**2 * np.eye(len(X))
    Kq = k(Q, X)
    return 1.0 / length - np.einsum("ij,ji->i", Kq, np.linalg.solve(G, Kq.T))


def _assert_same(a: ProbingResult, b: ProbingResult):
    for field in ("travel_m", "n_points", "uncertainty", "points", "targets", "active"):
        np.testing.assert_array_equal(getattr(a, field), getattr(b, field))


def test_travel_cost_hand_computed(sphere):
    r = 0.15
    samples = [[r, 0, 0], [0, r, 0], [0, 0, r]]
    obj = _Scripted(sphere, samples)
    start = np.array([0.0, 0.0, 0.5])
    res = run_point_probing(
        obj,
        mode="random",
        n_probes=3,
        seed=0,
        start=start,
        resolution=RES,
        metrics=False,
    )
    d1 = np.hypot(r, 0.5)  # start -> (r, 0, 0)
    d2 = r * np.sqrt(2.0)  # straight through the object
    d3 = r * np.sqrt(2.0)
    expected = np.cumsum([d1 + 0.2, d2 + 0.2, d3 + 0.2])
    np.testing.assert_allclose(res.travel_m, expected, rtol=0, atol=1e-12)
    np.testing.assert_allclose(res.points, samples, atol=1e-12)
    # Each touch adds the surface point and one free point 3 cm out.
    assert res.n_points.tolist() == [2, 4, 6]
    gp = res.gp
    np.testing.assert_allclose(gp.points[1], [r + 0.03, 0, 0], atol=1e-9)
    np.testing.assert_array_equal(gp.values, [0, 1, 0, 1, 0, 1])
    # Without a start the first probe costs only the lift.
    res = run_point_probing(
        _Scripted(sphere, samples), n_probes=3, seed=0, resolution=RES, metrics=False
    )
    np.testing.assert_allclose(res.travel_m, expected - d1, atol=1e-12)
    # The lift cost is a parameter.
    res = run_point_probing(
        _Scripted(sphere, samples),
        n_probes=3,
        start=start,
        lift_cost=0.0,
        resolution=RES,
        metrics=False,
    )
    np.testing.assert_allclose(res.travel_m, np.cumsum([d1, d2, d3]), atol=1e-12)


@pytest.mark.parametrize("mode", ["random", "active"])
def test_deterministic_per_seed(sphere, mode):
    kw = dict(mode=mode, n_probes=8, resolution=RES, metrics=False, eval_every=2)
    a = run_point_probing(sphere, seed=4, **kw)
    b = run_point_probing(sphere, seed=4, **kw)
    _assert_same(a, b)
    c = run_point_probing(sphere, seed=5, **kw)
    assert not np.array_equal(a.points, c.points)
    assert len(a) == 8
    # Evaluated every second probe (and at the last), nan elsewhere.
    assert np.all(np.isnan(a.uncertainty[::2]))
    assert np.all(np.isfinite(a.uncertainty[1::2]))
    # Points are on the true surface.
    np.testing.assert_allclose(sphere.signed_distance(a.points), 0.0, atol=1e-12)


def test_active_targets_max_variance_vertex(sphere):
    res = run_point_probing(
        sphere, mode="active", n_probes=6, seed=1, resolution=RES, metrics=False
    )
    # The first probe is random (no surface yet), the others come from the GP.
    assert res.active.tolist() == [False] + [True] * 5
    rnd = run_point_probing(
        sphere, mode="random", n_probes=6, seed=1, resolution=RES, metrics=False
    )
    assert not rnd.active.any()
    # The touch is the true closest point of the chosen target.
    np.testing.assert_allclose(
        res.points, sphere.closest_point(res.targets), atol=1e-12
    )
    # Each active target is the vertex of largest GP variance on the surface
    # extracted from the points gathered so far: the variance (3) here by a
    # dense solve with the paper's kernel (7), l = 0.2, sigma_n = 0.3.
    X, y = np.asarray(res.gp.points), np.asarray(res.gp.values)
    lower, upper = np.asarray(sphere.bounds, float)
    margin = 0.2 * np.max(upper - lower) + 0.02  # the documented default bounds
    bounds = np.vstack([lower - margin, upper + margin])
    for k in range(1, 6):
        n = res.n_points[k - 1]
        gp = GPImplicitSurface(length_scale=0.2, noise_std=0.3)
        gp.add(X[:n], y[:n])
        V = extract_surface(gp, bounds, RES, with_variance=False).vertices
        variance = _dense_variance(X[:n], V)
        target = res.targets[k]
        # (a GP built in one go: the same surface to rounding)
        gap = np.linalg.norm(V - target, axis=1)
        assert gap.min() < 1e-9, "the target is not a vertex of the surface"
        assert variance[np.argmin(gap)] >= variance.max() - 1e-9
        # ... and it is where the data is not: far from every touch so far.
        nearest = np.min(np.linalg.norm(res.points[:k] - target, axis=1))
        assert nearest > 0.1


def test_active_reduces_uncertainty_faster_than_random(sphere):
    kw = dict(n_probes=40, resolution=RES, metrics=False, eval_every=5)
    U = {}
    for mode in ("random", "active"):
        runs = [run_point_probing(sphere, mode=mode, seed=s, **kw) for s in (0, 1)]
        U[mode] = np.array([r.uncertainty[4::5] for r in runs])  # after 5, ..., 40
        assert np.all(np.isfinite(U[mode]))
        # U decreases overall: the last value far below the first.
        assert np.all(U[mode][:, -1] < 0.2 * U[mode][:, 0])
    # Active probing lowers U strictly after every 5 probes...
    assert np.all(np.diff(U["active"], axis=1) < 0.0)
    # ...and faster than random probing, at every checkpoint and seed.
    assert np.all(U["active"] < U["random"])
    assert U["active"][:, -1].mean() < 0.8 * U["random"][:, -1].mean()


def test_top_down_approach_drops_blocked_free_points(sphere):
    res = run_point_probing(
        sphere,
        n_probes=12,
        seed=2,
        approach_direction=(0.0, 0.0, -1.0),
        resolution=RES,
        metrics=False,
    )
    gp = res.gp
    free = gp.points[gp.values == 1.0]
    # Every kept free point is above its touch and really in free space.
    assert np.all(sphere.signed_distance(free) > 0.0)
    lower = np.sum(res.points[:, 2] < -0.01)
    assert lower > 0
    assert res.n_points[-1] <= 2 * 12 - lower


def test_metrics_are_evaluated(sphere):
    pytest.importorskip("drake_tactile.metrics")
    res = run_point_probing(sphere, n_probes=6, seed=0, resolution=RES, eval_every=3)
    for field in ("hausdorff", "p95", "mean"):
        v = getattr(res, field)
        assert np.all(np.isnan(v[[0, 1, 3, 4]]))
        assert np.all(np.isfinite(v[[2, 5]]))
    assert np.all(res.hausdorff[[2, 5]] >= res.p95[[2, 5]])
    assert np.all(res.p95[[2, 5]] >= res.mean[[2, 5]])


def test_box_on_support_never_touches_support(sphere):
    box = make_object("box", size=(0.2, 0.2, 0.1), on_support=True)
    for mode in ("random", "active"):
        res = run_point_probing(
            box, mode=mode, n_probes=10, seed=0, resolution=RES, metrics=False
        )
        assert not np.any(box.is_support(res.points, 1e-6))


def test_validation(sphere):
    with pytest.raises(ValueError, match="mode"):
        run_point_probing(sphere, mode="greedy", n_probes=1, metrics=False)
    with pytest.raises(ValueError):
        run_point_probing(sphere, n_probes=1, eval_every=0, metrics=False)
    with pytest.raises(ValueError):
        run_point_probing(
            sphere, n_probes=1, approach_direction=(0, 0, 0), metrics=False
        )
    empty = run_point_probing(sphere, n_probes=0, metrics=False)
    assert len(empty) == 0 and empty.points.shape == (0, 3)
