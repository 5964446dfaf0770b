"""GP implicit surface (gpis.py) against dense solves and finite differences."""

import copy

import numpy as np
import pytest

from drake_tactile.gpis import (
    GPImplicitSurface,
    fit_length_scale,
    log_marginal_likelihood,
)

L_SCALE, NOISE, PRIOR = 0.2, 0.3, 1.0


def dense_kernel(A, B, length_scale=L_SCALE):
    d2 = ((A[:, None, :] - B[None, :, :]) ** 2).sum(-1)
    return 1.0 / np.sqrt(d2 + length_scale**2)


def dense_posterior(X, Y, Q, length_scale=L_SCALE, noise=NOISE, prior=PRIOR):
    """Eqs. (2), (3) by a direct dense solve."""
    G = dense_kernel(X, X, length_scale) + noise**2 * np.eye(len(X))
    Kq = dense_kernel(Q, X, length_scale)
    mean = prior + Kq @ np.linalg.solve(G, Y - prior)
    var = 1.0 / length_scale - np.einsum("ij,ji->i", Kq, np.linalg.solve(G, Kq.T))
    return mean, var


def sphere_points(rng, n, radius, centre=(0.0, 0.0, 0.0)):
    d = rng.standard_normal((n, 3))
    return radius * d / np.linalg.norm(d, axis=1, keepdims=True) + np.asarray(centre)


def central_difference(f, Q, h=1e-5):
    cols = []
    for j in range(3):
        e = np.zeros(3)
        e[j] = h
        cols.append((f(Q + e) - f(Q - e)) / (2 * h))
    return np.stack(cols, axis=-1)


@pytest.fixture
def data():
    rng = np.random.default_rng(0)
    centre = np.array([0.6, -0.1, 0.7])  # away from the origin on purpose
    X = np.vstack(
        [sphere_points(rng, 60, 0.15, centre), sphere_points(rng, 15, 0.3, centre)]
    )
    Y = np.r_[np.zeros(60), np.ones(15)]
    Q = centre + rng.uniform(-0.35, 0.35, (40, 3))
    return X, Y, Q


@pytest.fixture
def gp(data):
    X, Y, _ = data
    model = GPImplicitSurface(L_SCALE, NOISE, PRIOR)
    model.add(X, Y)
    return model


def test_mean_and_variance_match_dense_solve(gp, data):
    X, Y, Q = data
    mean, var = dense_posterior(X, Y, Q)
    np.testing.assert_allclose(gp.mean(Q), mean, rtol=1e-10, atol=1e-10)
    np.testing.assert_allclose(gp.variance(Q), var, rtol=1e-9, atol=1e-10)
    np.testing.assert_allclose(gp.mean(Q, single_precision=True), mean, atol=1e-4)


def test_gradients_match_central_differences(gp, data):
    _, _, Q = data
    g = gp.mean_gradient(Q)
    np.testing.assert_allclose(
        g, central_difference(gp.mean, Q), rtol=1e-6, atol=1e-6 * np.abs(g).max()
    )
    gv = gp.variance_gradient(Q)
    np.testing.assert_allclose(
        gv, central_difference(gp.variance, Q), rtol=1e-6, atol=1e-6 * np.abs(gv).max()
    )
    H = gp.mean_hessian(Q)
    np.testing.assert_allclose(
        H,
        central_difference(gp.mean_gradient, Q),
        rtol=1e-5,
        atol=1e-6 * np.abs(H).max(),
    )
    np.testing.assert_allclose(H, H.transpose(0, 2, 1), atol=1e-10 * np.abs(H).max())


def test_normal_is_unit_and_parallel_to_gradient(gp, data):
    _, _, Q = data
    n = gp.normal(Q)
    g = gp.mean_gradient(Q)
    np.testing.assert_allclose(np.linalg.norm(n, axis=1), 1.0, rtol=1e-12)
    np.testing.assert_allclose(np.cross(n, g), 0.0, atol=1e-12 * np.abs(g).max())
    assert (np.einsum("ij,ij->i", n, g) > 0).all()


def test_normal_is_zero_where_gradient_vanishes():
    gp = GPImplicitSurface()
    gp.add([[0.1, 0, 0], [-0.1, 0, 0]], [0.0, 0.0])
    # By symmetry the gradient vanishes at the midpoint.
    np.testing.assert_array_equal(gp.normal([0.0, 0.0, 0.0]), np.zeros((1, 3)))
    assert np.linalg.norm(gp.normal([0.0, 0.05, 0.0])) == pytest.approx(1.0)


def test_incremental_equals_batch_after_500_single_appends():
    rng = np.random.default_rng(1)
    X = sphere_points(rng, 500, 0.15) + rng.normal(0, 0.01, (500, 3))
    Y = (rng.uniform(size=500) < 0.2).astype(float)
    inc = GPImplicitSurface()
    for x, y in zip(X, Y, strict=True):
        inc.add(x, y)
    batch = GPImplicitSurface()
    batch.add(X, Y)
    assert inc.num_points == batch.num_points == 500
    Q = rng.uniform(-0.3, 0.3, (50, 3))
    mean, var = dense_posterior(X, Y, Q)
    for model in (inc, batch):
        assert np.abs(model.mean(Q) - mean).max() <= 1e-9 * np.abs(mean).max()
        assert np.abs(model.variance(Q) - var).max() <= 1e-9 * np.abs(var).max()
    assert np.abs(inc.mean(Q) - batch.mean(Q)).max() <= 1e-9 * np.abs(mean).max()


def test_multi_point_adds_of_mixed_sizes():
    rng = np.random.default_rng(2)
    X = rng.uniform(-0.2, 0.2, (200, 3))
    Y = rng.integers(0, 2, 200).astype(float)
    gp = GPImplicitSurface(0.15, 0.2, 1.0)
    start = 0
    for k in (1, 3, 7, 8, 20, 1, 60, 100):
        gp.add(X[start : start + k], Y[start : start + k])
        start += k
    assert gp.num_points == 200
    Q = rng.uniform(-0.3, 0.3, (30, 3))
    mean, var = dense_posterior(X, Y, Q, 0.15, 0.2, 1.0)
    np.testing.assert_allclose(gp.mean(Q), mean, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(gp.variance(Q), var, rtol=1e-9, atol=1e-9)
    np.testing.assert_array_equal(gp.points, X)
    np.testing.assert_array_equal(gp.values, Y)


def test_appends_larger_than_the_block_size_match_a_dense_solve():
    """One add of more points than the blocked update's largest block
    (gpis._BLOCK_MAX = 2048) is split into blocks; the model must still be
    the dense posterior: on a fresh model (a last block of one point) and
    after a few row-by-row appends (every block with earlier rows)."""
    from drake_tactile import gpis

    block = gpis._BLOCK_MAX
    assert block == 2048
    rng = np.random.default_rng(7)
    n = block + 57
    X = sphere_points(rng, n, 0.15) + rng.normal(0.0, 0.02, (n, 3))
    Y = (rng.uniform(size=n) < 0.3).astype(float)
    Q = rng.uniform(-0.3, 0.3, (40, 3))

    fresh = GPImplicitSurface()
    fresh.add(X[: block + 1], Y[: block + 1])
    after_rows = GPImplicitSurface()
    after_rows.add(X[:5], Y[:5])  # below _BLOCK_MIN: row by row
    after_rows.add(X[5:], Y[5:])  # blocks [5, 2053) and [2053, 2105)
    for model, m in ((fresh, block + 1), (after_rows, n)):
        assert model.num_points == m
        mean, var = dense_posterior(X[:m], Y[:m], Q)
        np.testing.assert_allclose(model.mean(Q), mean, rtol=0, atol=1e-9)
        np.testing.assert_allclose(model.variance(Q), var, rtol=0, atol=1e-9)
        np.testing.assert_array_equal(model.points, X[:m])


def test_sphere_interior_is_negative_and_far_field_tends_to_prior():
    rng = np.random.default_rng(3)
    X = np.vstack([sphere_points(rng, 200, 0.15), sphere_points(rng, 6, 0.35)])
    Y = np.r_[np.zeros(200), np.ones(6)]
    gp = GPImplicitSurface()
    gp.add(X, Y)
    assert gp.mean([0.0, 0.0, 0.0])[0] < 0
    far = gp.mean([[50.0, 0, 0], [0, -50.0, 0], [0, 0, 200.0]])
    np.testing.assert_allclose(far, 1.0, atol=0.05)
    assert abs(gp.mean([0, 0, 2000.0])[0] - 1.0) < abs(far[2] - 1.0) + 1e-12
    # On the sphere the mean is near zero and the normal points outward.
    S = sphere_points(rng, 20, 0.15)
    assert np.abs(gp.mean(S)).max() < 0.1
    assert (np.einsum("ij,ij->i", gp.normal(S), S) > 0.9 * 0.15).all()


def test_empty_model():
    gp = GPImplicitSurface(length_scale=0.25, prior_mean=0.7)
    Q = np.array([[0.0, 0, 0], [1.0, 2.0, 3.0]])
    np.testing.assert_array_equal(gp.mean(Q), [0.7, 0.7])
    np.testing.assert_array_equal(gp.variance(Q), [4.0, 4.0])
    for f, shape in (
        (gp.mean_gradient, (2, 3)),
        (gp.variance_gradient, (2, 3)),
        (gp.normal, (2, 3)),
        (gp.mean_hessian, (2, 3, 3)),
    ):
        out = f(Q)
        assert out.shape == shape and not out.any()
    assert gp.num_points == 0 and gp.points.shape == (0, 3) and gp.values.shape == (0,)


def test_single_point_queries_and_empty_queries(gp):
    q = np.array([0.55, -0.1, 0.75])
    assert gp.mean(q).shape == (1,)
    assert gp.variance(q).shape == (1,)
    assert gp.mean_gradient(q).shape == (1, 3)
    assert gp.normal(q).shape == (1, 3)
    assert gp.variance_gradient(q).shape == (1, 3)
    assert gp.mean_hessian(q).shape == (1, 3, 3)
    np.testing.assert_allclose(gp.mean(q), gp.mean(q[None]))
    assert gp.mean(np.zeros((0, 3))).shape == (0,)
    assert gp.mean_hessian(np.zeros((0, 3))).shape == (0, 3, 3)


def test_views_and_hyperparameters_are_read_only(gp):
    with pytest.raises(ValueError):
        gp.points[0, 0] = 1.0
    with pytest.raises(ValueError):
        gp.values[0] = 1.0
    with pytest.raises(AttributeError):
        gp.length_scale = 1.0
    assert (gp.length_scale, gp.noise_std, gp.prior_mean) == (L_SCALE, NOISE, PRIOR)


@pytest.mark.parametrize(
    "kwargs",
    [
        {"length_scale": 0.0},
        {"length_scale": -1.0},
        {"noise_std": 0.0},
        {"noise_std": float("nan")},
        {"length_scale": float("inf")},
        {"prior_mean": float("nan")},
    ],
)
def test_bad_hyperparameters_raise(kwargs):
    with pytest.raises(ValueError):
        GPImplicitSurface(**kwargs)


@pytest.mark.parametrize(
    "points, values",
    [
        (np.zeros((3, 2)), np.zeros(3)),  # wrong width
        (np.zeros((3, 3)), np.zeros(2)),  # mismatched counts
        (np.zeros((3, 3)), np.zeros((3, 1))),  # values not 1-D
        (np.zeros((2, 3, 3)), np.zeros(2)),  # too many dimensions
        ([[0.0, np.nan, 0.0]], [0.0]),
        ([[0.0, np.inf, 0.0]], [0.0]),
        ([[0.0, 0.0, 0.0]], [np.nan]),
        (np.zeros(3), np.zeros(2)),
    ],
)
def test_bad_observations_raise(points, values):
    gp = GPImplicitSurface()
    with pytest.raises(ValueError):
        gp.add(points, values)
    assert gp.num_points == 0


@pytest.mark.parametrize(
    "Q",
    [
        np.zeros((4, 2)),
        np.zeros(4),
        np.zeros((2, 3, 3)),
        [[0.0, np.nan, 0.0]],
        [np.inf, 0.0, 0.0],
    ],
)
def test_bad_queries_raise(gp, Q):
    for f in (
        gp.mean,
        gp.variance,
        gp.mean_gradient,
        gp.normal,
        gp.variance_gradient,
        gp.mean_hessian,
    ):
        with pytest.raises(ValueError):
            f(Q)


def test_copy_on_write_snapshots():
    rng = np.random.default_rng(4)
    X = rng.uniform(-0.2, 0.2, (40, 3))
    Y = rng.integers(0, 2, 40).astype(float)
    Q = rng.uniform(-0.3, 0.3, (25, 3))
    original = GPImplicitSurface()
    original.add(X[:20], Y[:20])
    snapshot = original.copy()
    assert snapshot._buf is original._buf
    mean_before = snapshot.mean(Q)

    original.add(X[20:30], Y[20:30])  # appends in place into the shared buffer
    assert original._buf is snapshot._buf and original.num_points == 30
    assert snapshot.num_points == 20
    np.testing.assert_array_equal(snapshot.mean(Q), mean_before)
    np.testing.assert_allclose(
        snapshot.mean(Q), dense_posterior(X[:20], Y[:20], Q)[0], rtol=1e-10
    )

    # The snapshot appends too: it must copy the buffer, not overwrite row 20.
    idx = np.r_[0:20, 30:40]
    snapshot.add(X[30:40], Y[30:40])
    assert snapshot._buf is not original._buf
    for model, rows in ((original, np.arange(30)), (snapshot, idx)):
        mean, var = dense_posterior(X[rows], Y[rows], Q)
        np.testing.assert_allclose(model.mean(Q), mean, rtol=1e-10, atol=1e-10)
        np.testing.assert_allclose(model.variance(Q), var, rtol=1e-9, atol=1e-10)
        np.testing.assert_array_equal(model.points, X[rows])

    # Single-point appends on both branches, past the buffer's capacity.
    for i in range(40):
        original.add(X[i] + 0.01, 1.0)
        snapshot.add(X[i] - 0.01, 0.5)
    np.testing.assert_allclose(
        snapshot.mean(Q),
        dense_posterior(
            np.vstack([X[idx], X - 0.01]), np.r_[Y[idx], np.full(40, 0.5)], Q
        )[0],
        rtol=1e-9,
        atol=1e-9,
    )
    np.testing.assert_allclose(
        original.mean(Q),
        dense_posterior(np.vstack([X[:30], X + 0.01]), np.r_[Y[:30], np.ones(40)], Q)[
            0
        ],
        rtol=1e-9,
        atol=1e-9,
    )


def test_deepcopy_shares_buffers(gp, data):
    _, _, Q = data
    gp.variance(Q)  # builds the cached square factor
    clone = copy.deepcopy(gp)
    assert clone is not gp
    assert clone._buf is gp._buf
    assert clone._b is gp._b
    assert clone._square is gp._square
    assert copy.deepcopy({"model": gp})["model"]._buf is gp._buf
    clone.add([0.6, -0.1, 0.7], 0.0)
    assert gp.num_points == clone.num_points - 1
    assert not np.array_equal(clone.mean(Q), gp.mean(Q))


def test_condition_number_and_bytes_against_a_dense_matrix(gp, data):
    # The packed factor alone holds n (n + 1) / 2 doubles; a query caches
    # the unpacked (n, n) factor, which the count then includes.
    X, _, _ = data
    n = gp.num_points
    before = gp.nbytes
    assert before >= 8 * n * (n + 1) // 2
    gp.variance(X[:2])
    assert gp.nbytes >= before + 8 * n * n
    assert GPImplicitSurface().nbytes == 0
    assert GPImplicitSurface().written_nbytes == 0
    # Written: the packed factors' n(n+1)/2 entries (float64 and float32),
    # n rows of 3 + 1 + 5 + 1 doubles, b (n) and the cached (n, n) squares.
    squares = sum(sq.nbytes for sq in (gp._square, gp._square32) if sq is not None)
    assert gp.written_nbytes == (12 * (n * (n + 1) // 2) + 8 * 11 * n + squares)
    assert gp.written_nbytes <= gp.nbytes
    K = dense_kernel(X, X) + NOISE**2 * np.eye(len(X))
    assert gp.condition_number() == pytest.approx(np.linalg.cond(K), rel=1e-8)
    assert GPImplicitSurface().condition_number() == 1.0


def _grown_in_every_way(rng):
    """A model built by a blocked add, single appends, and a copy-on-write
    branch (so the float32 factor is written by every path that writes the
    float64 one), with the same points in a dense solve."""
    X = np.vstack([sphere_points(rng, 70, 0.15), sphere_points(rng, 20, 0.3)])
    Y = np.r_[np.zeros(70), np.ones(20)]
    model = GPImplicitSurface(L_SCALE, NOISE, PRIOR)
    model.add(X[:40], Y[:40])  # blocked
    other = model.copy()
    other.add(X[40] + 0.05, 1.0)  # commits row 40 to the shared buffer
    for i in range(40, 90):  # the model now copies, then appends row by row
        model.add(X[i], Y[i])
    return model, X, Y


def test_single_precision_variance_matches_the_dense_solve():
    """The float32 factor gives eq. (3) and its gradient (6) to ~1e-5 of the
    float64 model, on the one-point (packed) and the many-point (square)
    path, for a model grown by every update path."""
    rng = np.random.default_rng(7)
    model, X, Y = _grown_in_every_way(rng)
    Q = rng.uniform(-0.3, 0.3, (30, 3))
    _, var = dense_posterior(X, Y, Q)
    grad64 = model.variance_gradient(Q)
    many = model.variance(Q, single_precision=True)
    np.testing.assert_allclose(many, var, rtol=1e-4, atol=1e-6)
    assert np.abs(many - var).max() > 0  # it really is another computation
    many_grad = model.variance_gradient(Q, single_precision=True)
    scale = np.abs(grad64).max()
    np.testing.assert_allclose(many_grad, grad64, atol=1e-4 * scale)
    for q, v, g in zip(Q, var, grad64, strict=True):
        one_v, one_g = model.variance_and_gradient(q, single_precision=True)
        assert one_v.shape == (1,) and one_g.shape == (1, 3)
        np.testing.assert_allclose(one_v[0], v, rtol=1e-4, atol=1e-6)
        np.testing.assert_allclose(one_g[0], g, atol=1e-4 * scale)


def test_variance_and_gradient_is_the_two_calls_bit_for_bit(gp, data):
    _, _, Q = data
    for single in (False, True):
        v, g = gp.variance_and_gradient(Q, single_precision=single)
        np.testing.assert_array_equal(v, gp.variance(Q, single_precision=single))
        np.testing.assert_array_equal(
            g, gp.variance_gradient(Q, single_precision=single)
        )
        v1, g1 = gp.variance_and_gradient(Q[3], single_precision=single)
        np.testing.assert_array_equal(v1, gp.variance(Q[3], single_precision=single))
        np.testing.assert_array_equal(
            g1, gp.variance_gradient(Q[3], single_precision=single)
        )
    empty = GPImplicitSurface(L_SCALE, NOISE, PRIOR)
    v, g = empty.variance_and_gradient(Q, single_precision=True)
    np.testing.assert_array_equal(v, 1.0 / L_SCALE)
    np.testing.assert_array_equal(g, 0.0)


def test_single_precision_leaves_the_float64_queries_alone(gp, data):
    """The float32 queries cache their own square factor; the float64 ones
    give the same bits before and after."""
    _, _, Q = data
    before = gp.variance(Q), gp.variance_gradient(Q), gp.mean(Q)
    gp.variance(Q, single_precision=True)
    assert gp._square32 is not None and gp._square32.dtype == np.float32
    after = gp.variance(Q), gp.variance_gradient(Q), gp.mean(Q)
    for a, b in zip(before, after, strict=True):
        np.testing.assert_array_equal(a, b)


# ---------------------------------------------------------------------------
# Type-II maximum likelihood of the length scale.


def _dense_log_marginal_likelihood(P, y, length_scale, noise_std, prior_mean):
    d2 = ((P[:, None, :] - P[None]) ** 2).sum(-1)
    G = 1.0 / np.sqrt(d2 + length_scale**2) + noise_std**2 * np.eye(len(P))
    r = y - prior_mean
    _, logdet = np.linalg.slogdet(G)
    return (
        -0.5 * r @ np.linalg.solve(G, r)
        - 0.5 * logdet
        - 0.5 * len(P) * np.log(2 * np.pi)
    )


@pytest.mark.parametrize("length_scale", [0.05, 0.2, 0.7])
def test_log_marginal_likelihood_is_the_closed_form(length_scale):
    rng = np.random.default_rng(3)
    P = rng.uniform(-0.3, 0.3, size=(60, 3))
    y = (rng.uniform(size=60) < 0.5).astype(float)
    value = log_marginal_likelihood(
        P, y, length_scale=length_scale, noise_std=0.3, prior_mean=1.0
    )
    expected = _dense_log_marginal_likelihood(P, y, length_scale, 0.3, 1.0)
    assert value == pytest.approx(expected, rel=1e-10)


@pytest.mark.parametrize("true_scale", [0.06, 0.12, 0.25])
def test_the_fitted_length_scale_is_the_one_the_data_came_from(true_scale):
    # Data drawn from the GP prior of eq. (7) at one length scale: the fit
    # over a grid picks it.
    rng = np.random.default_rng(0)
    P = rng.uniform(-0.4, 0.4, size=(400, 3))
    d2 = ((P[:, None, :] - P[None]) ** 2).sum(-1)
    G = 1.0 / np.sqrt(d2 + true_scale**2) + 0.3**2 * np.eye(len(P))
    y = 1.0 + np.linalg.cholesky(G) @ rng.normal(size=len(P))
    grid = [0.03, 0.06, 0.12, 0.25, 0.5]
    best, lml = fit_length_scale(P, y, grid, noise_std=0.3, prior_mean=1.0)
    assert best == true_scale
    assert lml[grid.index(best)] == max(lml)
    with pytest.raises(ValueError, match="at least one"):
        fit_length_scale(P, y, [], noise_std=0.3, prior_mean=1.0)
