"""Tests for drake_tactile.acquisition: eqs. (9), (30), (31)-(32)."""

from __future__ import annotations

import numpy as np
import pytest

from drake_tactile.acquisition import (
    Acquisition,
    NormalFindingAcquisition,
    RangeRestriction,
    VarianceAcquisition,
    make_acquisition,
    range_potential,
    range_potential_gradient,
)
from drake_tactile.gpis import GPImplicitSurface

RADIUS = 0.1


def _fibonacci_sphere(n, radius):
    i = np.arange(n) + 0.5
    phi = np.arccos(1.0 - 2.0 * i / n)
    theta = np.pi * (1.0 + 5.0**0.5) * i
    return radius * np.column_stack(
        [np.cos(theta) * np.sin(phi), np.sin(theta) * np.sin(phi), np.cos(phi)]
    )


@pytest.fixture(scope="module")
def gp():
    """The paper's GP (l = 0.2, sigma_n = 0.3) on a sphere, few free points."""
    model = GPImplicitSurface(length_scale=0.2, noise_std=0.3, prior_mean=1.0)
    surface = _fibonacci_sphere(40, RADIUS)
    free = _fibonacci_sphere(6, 2.0 * RADIUS)
    model.add(surface, np.zeros(len(surface)))
    model.add(free, np.ones(len(free)))
    return model


@pytest.fixture(scope="module")
def queries():
    """Points near the sphere surface (radius 0.09 .. 0.11)."""
    rng = np.random.default_rng(3)
    d = rng.normal(size=(12, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    return d * rng.uniform(0.9 * RADIUS, 1.1 * RADIUS, size=(12, 1))


def _central_difference(f, X, h=1e-6):
    G = np.zeros_like(X)
    for k in range(3):
        e = np.zeros(3)
        e[k] = h
        G[:, k] = (f(X + e) - f(X - e)) / (2.0 * h)
    return G


def _assert_gradient(acq, gp, X, h=1e-6, rtol=1e-5):
    analytic = acq.gradient(gp, X)
    numeric = _central_difference(lambda P: acq.value(gp, P), X, h)
    assert analytic.shape == X.shape
    scale = np.max(np.abs(numeric))
    assert scale > 0.0
    np.testing.assert_allclose(analytic, numeric, rtol=rtol, atol=rtol * scale)


def test_shapes_and_single_point(gp, queries):
    acq = VarianceAcquisition()
    assert acq.value(gp, queries).shape == (12,)
    assert acq.gradient(gp, queries).shape == (12, 3)
    assert acq.value(gp, queries[0]).shape == (1,)
    assert acq.gradient(gp, queries[0]).shape == (1, 3)
    v, g = acq.value_and_gradient(gp, queries)
    np.testing.assert_array_equal(v, acq.value(gp, queries))
    np.testing.assert_array_equal(g, acq.gradient(gp, queries))


def test_variance_is_gp_variance(gp, queries):
    acq = VarianceAcquisition()
    np.testing.assert_array_equal(acq.value(gp, queries), gp.variance(queries))
    np.testing.assert_array_equal(
        acq.gradient(gp, queries), gp.variance_gradient(queries)
    )


def test_variance_gradient_finite_difference(gp, queries):
    _assert_gradient(VarianceAcquisition(), gp, queries)


def test_single_precision_variance_acquisition(gp, queries):
    """The float32 option: the GP's float32 solves, within 1e-4 relative of
    the float64 acquisition; value_and_gradient is the two calls; a model
    without the option (duck typing) still gets float64."""
    exact = VarianceAcquisition()
    fast = make_acquisition("variance", single_precision=True)
    assert isinstance(fast, VarianceAcquisition) and fast.single_precision
    for X in (queries, queries[0]):
        v, g = fast.value_and_gradient(gp, X)
        np.testing.assert_array_equal(v, gp.variance(X, single_precision=True))
        np.testing.assert_array_equal(g, fast.gradient(gp, X))
        np.testing.assert_allclose(v, exact.value(gp, X), rtol=1e-4)
        scale = np.abs(exact.gradient(gp, X)).max()
        np.testing.assert_allclose(g, exact.gradient(gp, X), atol=1e-4 * scale)

    class Float64Only:
        def variance(self, Q):
            return gp.variance(Q)

        def variance_gradient(self, Q):
            return gp.variance_gradient(Q)

    v, g = exact.value_and_gradient(Float64Only(), queries)
    np.testing.assert_array_equal(v, gp.variance(queries))
    np.testing.assert_array_equal(g, gp.variance_gradient(queries))


@pytest.mark.parametrize("n_d", [(0.0, -1.0, 0.1), (0.0, 1.0, 0.1), (1.0, 2.0, -3.0)])
def test_normal_finding_gradient_finite_difference(gp, queries, n_d):
    acq = NormalFindingAcquisition(n_d)
    _assert_gradient(acq, gp, queries)
    v, g = acq.value_and_gradient(gp, queries)
    np.testing.assert_array_equal(v, acq.value(gp, queries))
    np.testing.assert_array_equal(g, acq.gradient(gp, queries))
    assert np.all(np.abs(v) <= 1.0 + 1e-12)


def test_normal_finding_value_is_one_at_desired_normal(gp, queries):
    n_f = gp.normal(queries)
    for x, n in zip(queries, n_f, strict=True):
        acq = NormalFindingAcquisition(3.7 * n)  # only the direction matters
        v, g = acq.value_and_gradient(gp, x)
        assert v[0] == pytest.approx(1.0, abs=1e-12)
        # A maximum over normals: the tangential part of n_d vanishes.
        np.testing.assert_allclose(g[0], 0.0, atol=1e-9)
        assert acq.converged(v[0])
        opposite = NormalFindingAcquisition(-n)
        assert opposite.value(gp, x)[0] == pytest.approx(-1.0, abs=1e-12)
        assert not opposite.converged(opposite.value(gp, x)[0])


def test_normal_finding_on_sphere_points_outward(gp):
    # The GP of a sphere has (close to) radial normals.
    acq = NormalFindingAcquisition([0.0, 0.0, 1.0])
    top = acq.value(gp, [0.0, 0.0, RADIUS])[0]
    side = acq.value(gp, [RADIUS, 0.0, 0.0])[0]
    bottom = acq.value(gp, [0.0, 0.0, -RADIUS])[0]
    assert top > 0.99 and abs(side) < 0.1 and bottom < -0.99


@pytest.mark.parametrize("bad", [(0.0, 0.0, 0.0), (np.nan, 0.0, 1.0), (1.0, 0.0)])
def test_normal_finding_validates(bad):
    with pytest.raises(ValueError):
        NormalFindingAcquisition(bad)


def test_range_potential_values():
    X = np.array([[0.0, 0.0, 0.7], [1.0, 2.0, 0.56], [0.0, 0.0, 0.5], [0, 0, 0.46]])
    P = range_potential(X, z_limit=0.56, c=100.0)
    np.testing.assert_allclose(P, [0.0, 0.0, -100 * 0.06**2, -100 * 0.1**2])
    G = range_potential_gradient(X, z_limit=0.56, c=100.0)
    np.testing.assert_allclose(G[:, :2], 0.0)
    np.testing.assert_allclose(G[:, 2], [0.0, 0.0, 12.0, 20.0])
    assert range_potential([0, 0, 0.56], 0.56, 100.0).shape == (1,)


def test_range_potential_is_c1_at_limit():
    z_limit, c = 0.3, 50.0
    for eps in (1e-3, 1e-5, 1e-7):
        below = np.array([0.0, 0.0, z_limit - eps])
        above = np.array([0.0, 0.0, z_limit + eps])
        assert range_potential(above, z_limit, c)[0] == 0.0
        assert range_potential(below, z_limit, c)[0] == pytest.approx(-c * eps**2)
        # The derivative tends to 0 from below: continuous.
        assert range_potential_gradient(below, z_limit, c)[0, 2] == pytest.approx(
            2 * c * eps
        )
        assert range_potential_gradient(above, z_limit, c)[0, 2] == 0.0
    # One-sided difference quotients at the limit both vanish.
    h = 1e-6
    at = np.array([[0.0, 0.0, z_limit]])
    up = (
        range_potential(at + [0, 0, h], z_limit, c) - range_potential(at, z_limit, c)
    ) / h
    down = (
        range_potential(at, z_limit, c) - range_potential(at - [0, 0, h], z_limit, c)
    ) / h
    assert abs(up[0]) < 1e-12 and abs(down[0]) < 1e-3


def test_range_restriction_gradient_finite_difference(gp, queries):
    # z_limit in the middle of the sphere so points lie on both sides.
    for base in (VarianceAcquisition(), NormalFindingAcquisition([0, 1, 0.1])):
        acq = RangeRestriction(base, z_limit=0.0, c=10.0)
        X = queries[np.abs(queries[:, 2]) > 1e-3]  # away from the C^2 kink
        _assert_gradient(acq, gp, X)
        expected = base.value(gp, X) + range_potential(X, 0.0, 10.0)
        np.testing.assert_allclose(acq.value(gp, X), expected)
        v, g = acq.value_and_gradient(gp, X)
        np.testing.assert_allclose(v, acq.value(gp, X))
        np.testing.assert_allclose(g, acq.gradient(gp, X))
        # Above the limit the base acquisition is unchanged.
        high = X[X[:, 2] > 0]
        np.testing.assert_array_equal(acq.value(gp, high), base.value(gp, high))


def test_range_restriction_validates():
    with pytest.raises(TypeError):
        RangeRestriction(object(), 0.0, 1.0)
    with pytest.raises(ValueError):
        RangeRestriction(VarianceAcquisition(), 0.0, -1.0)
    with pytest.raises(ValueError):
        RangeRestriction(VarianceAcquisition(), np.inf, 1.0)


def test_make_acquisition():
    assert isinstance(make_acquisition("variance"), VarianceAcquisition)
    nf = make_acquisition("normal_finding", desired_normal=(0, -1, 0.1))
    assert isinstance(nf, NormalFindingAcquisition)
    np.testing.assert_allclose(nf.desired_normal, [0, -1, 0.1])
    assert isinstance(
        make_acquisition("Normal-Finding", desired_normal=(0, 0, 1)), Acquisition
    )
    rr = make_acquisition("variance", z_limit=0.56, c=100.0)
    assert isinstance(rr, RangeRestriction)
    assert rr.z_limit == 0.56 and rr.c == 100.0
    assert isinstance(rr.base, VarianceAcquisition)
    assert isinstance(make_acquisition("variance", z_limit=None), VarianceAcquisition)
    with pytest.raises(ValueError, match="unknown acquisition kind"):
        make_acquisition("entropy")
    with pytest.raises(ValueError, match="desired_normal"):
        make_acquisition("normal_finding")
    with pytest.raises(ValueError, match="unexpected"):
        make_acquisition("variance", desired_normal=(0, 0, 1))
