"""Property-based tests (hypothesis): the GP and the strategies on awkward
data give finite numbers or a clear ValueError, never NaN."""

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from drake_tactile.gpis import GPImplicitSurface
from drake_tactile.strategies import (
    greedy_direction,
    receding_horizon,
    tangent_basis,
)

SETTINGS = settings(
    max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow]
)
coordinate = st.floats(-1e3, 1e3, allow_nan=False, allow_infinity=False)
point = st.tuples(coordinate, coordinate, coordinate)
vector = st.tuples(*[st.floats(-10, 10, allow_nan=False, allow_infinity=False)] * 3)


def _data(draw_points, kind):
    """Point sets of the awkward kinds the issue names."""
    P = np.asarray(draw_points, dtype=float)
    if kind == "duplicate":
        P = np.vstack([P, P])
    elif kind == "collinear":
        t = np.linspace(0.0, 1.0, len(P))[:, None]
        P = P[0] + t * (P[-1] - P[0] + np.array([1e-3, 0.0, 0.0]))
    elif kind == "single":
        P = P[:1]
    return P


@SETTINGS
@given(
    points=st.lists(point, min_size=1, max_size=12),
    kind=st.sampled_from(["plain", "duplicate", "collinear", "single"]),
    length_scale=st.floats(1e-4, 1e4),
    noise=st.floats(1e-3, 10.0),
    query=st.lists(point, min_size=1, max_size=5),
)
def test_gp_queries_stay_finite(points, kind, length_scale, noise, query):
    P = _data(points, kind)
    values = (np.arange(len(P)) % 2).astype(float)
    gp = GPImplicitSurface(length_scale=length_scale, noise_std=noise)
    gp.add(P, values)
    Q = np.asarray(query, dtype=float)
    mean, var = gp.mean(Q), gp.variance(Q)
    assert np.all(np.isfinite(mean)) and np.all(np.isfinite(var))
    # The predictive variance lies between 0 and the prior's k(x, x) = 1 / l
    # (the inverse-multiquadric kernel (7)).
    assert np.all(var >= -1e-9 / length_scale)
    assert np.all(var <= (1.0 + 1e-9) / length_scale)
    assert np.all(np.isfinite(gp.mean_gradient(Q)))
    assert np.all(np.isfinite(gp.variance_gradient(Q)))
    normals = gp.normal(Q)
    assert np.all(np.isfinite(normals))
    lengths = np.linalg.norm(normals, axis=1)
    # Unit where the gradient is resolvable, zero where it vanishes.
    assert np.all((np.abs(lengths - 1.0) < 1e-6) | (lengths < 1e-6))


@SETTINGS
@given(
    points=st.lists(point, min_size=1, max_size=6),
    far=st.floats(1e5, 1e12),
)
def test_gp_far_outside_its_data_returns_the_prior(points, far):
    """The kernel's 1/r tail: the mean's deviation from the prior shrinks
    tenfold when the query goes ten times farther; the variance tends to
    the prior's 1 / l."""
    gp = GPImplicitSurface(length_scale=0.2, noise_std=0.3)
    gp.add(np.asarray(points, dtype=float), np.zeros(len(points)))
    direction = np.array([[1.0, -1.0, 1.0]])
    near = abs(gp.mean(far * direction)[0] - 1.0)
    farther = abs(gp.mean(10 * far * direction)[0] - 1.0)
    assert np.isfinite(near) and near < 1e-2
    assert farther == pytest.approx(near / 10, rel=0.05, abs=1e-15)
    assert gp.variance(far * direction)[0] == pytest.approx(5.0, abs=1e-6)


@pytest.mark.parametrize("bad", [0.0, -1.0, np.nan, np.inf])
def test_gp_refuses_bad_hyperparameters(bad):
    with pytest.raises(ValueError):
        GPImplicitSurface(length_scale=bad)
    with pytest.raises(ValueError):
        GPImplicitSurface(noise_std=bad)


@SETTINGS
@given(
    normal=vector,
    gradient=vector,
    previous=st.one_of(st.none(), vector),
    alpha=st.floats(1e-6, 1.0),
)
def test_greedy_direction_is_a_tangent_step_of_length_alpha(
    normal, gradient, previous, alpha
):
    d = greedy_direction(
        np.array(normal),
        np.array(gradient),
        alpha,
        previous=None if previous is None else np.array(previous),
    )
    assert np.all(np.isfinite(d))
    assert np.linalg.norm(d) == pytest.approx(alpha, rel=1e-9)
    n = np.array(normal)
    if np.linalg.norm(n) > 1e-6:
        assert abs(d @ n) / np.linalg.norm(n) <= 1e-9 * max(1.0, alpha) + 1e-12


@SETTINGS
@given(normal=vector, gradient=vector, alpha=st.floats(1e-6, 1.0))
def test_greedy_direction_climbs_the_projected_gradient(normal, gradient, alpha):
    """Without a previous direction, (28) is the steepest tangent ascent:
    d . grad a = alpha |P_n grad a|, the largest any tangent step of length
    alpha achieves (27)."""
    n, g = np.array(normal), np.array(gradient)
    assume(np.linalg.norm(n) > 1e-3)
    u = n / np.linalg.norm(n)
    projected = g - (g @ u) * u
    assume(np.linalg.norm(projected) > 1e-6 * max(1.0, np.linalg.norm(g)))
    d = greedy_direction(n, g, alpha)
    assert d @ g == pytest.approx(alpha * np.linalg.norm(projected), rel=1e-7)
    assert d @ g > 0.0


@SETTINGS
@given(normal=vector)
def test_tangent_basis_is_orthonormal_or_refused(normal):
    n = np.array(normal)
    assume(np.linalg.norm(n) > 1e-9)
    t1, t2 = tangent_basis(n)
    u = n / np.linalg.norm(n)
    V = np.column_stack([u, t1, t2])
    np.testing.assert_allclose(V.T @ V, np.eye(3), atol=1e-9)


def test_tangent_basis_of_a_zero_normal_is_that_of_z():
    for bad in (np.zeros(3), np.array([np.nan, 0.0, 0.0])):
        t1, t2 = tangent_basis(bad)
        np.testing.assert_allclose(np.cross(t1, t2), [0.0, 0.0, 1.0], atol=1e-12)


@SETTINGS
@given(
    path=st.lists(point, min_size=1, max_size=8),
    length=st.floats(0.0, 1e4),
)
def test_receding_horizon_is_a_prefix_no_longer_than_asked(path, length):
    P = np.asarray(path, dtype=float)
    cut = receding_horizon(P, length)
    assert np.all(np.isfinite(cut))
    np.testing.assert_array_equal(cut[0], P[0])
    total = float(np.sum(np.linalg.norm(np.diff(cut, axis=0), axis=1)))
    whole = float(np.sum(np.linalg.norm(np.diff(P, axis=0), axis=1)))
    # Exactly the length asked for (or the whole path when it is shorter) ...
    assert total == pytest.approx(min(length, whole), rel=1e-9, abs=1e-9)
    # ... along the path itself: its vertices but the last are the path's,
    # and the last lies on the path's segment that follows them.
    k = len(cut) - 1
    np.testing.assert_array_equal(cut[:k], P[:k])
    if k < len(P):
        a, b = P[k - 1] if k else P[0], P[k]
        ab = b - a
        t = 0.0 if ab @ ab == 0 else float((cut[k] - a) @ ab / (ab @ ab))
        assert -1e-9 <= t <= 1 + 1e-9
        np.testing.assert_allclose(cut[k], a + t * ab, atol=1e-9 * max(1.0, whole))
