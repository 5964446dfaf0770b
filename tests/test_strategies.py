"""Tests for drake_tactile.strategies: greedy (28), global Dijkstra (29) and
the coverage-seeking frontier strategy."""

from __future__ import annotations

import types

import numpy as np
import pytest
from scipy.integrate import quad
from scipy.sparse.csgraph import connected_components

from drake_tactile.acquisition import Acquisition, VarianceAcquisition, as_points
from drake_tactile.strategies import (
    FrontierStrategy,
    GlobalStrategy,
    GreedyStrategy,
    arc_lengths,
    direction_along_path,
    edge_weights,
    greedy_direction,
    mesh_edges,
    mesh_graph_weights,
    normal_servo_direction,
    point_at_arc_length,
    positive_weights,
    receding_horizon,
    tangent_basis,
    uncovered_vertices,
)

# ---------------------------------------------------------------------------
# Greedy direction (28).


def _random_unit(rng):
    v = rng.normal(size=3)
    return v / np.linalg.norm(v)


@pytest.mark.parametrize("seed", range(8))
def test_greedy_direction_maximises_linearised_objective(seed):
    rng = np.random.default_rng(seed)
    n = _random_unit(rng) * rng.uniform(0.5, 3.0)  # any length
    g = rng.normal(size=3)
    alpha = 0.04
    d = greedy_direction(n, g, alpha)
    n_hat = n / np.linalg.norm(n)
    assert abs(d @ n_hat) < 1e-12
    assert np.linalg.norm(d) == pytest.approx(alpha, rel=1e-12)
    # Dense sweep of tangent directions of length alpha: none beats d on (27).
    t1, t2 = tangent_basis(n)
    theta = np.linspace(0.0, 2.0 * np.pi, 7200, endpoint=False)
    T = alpha * (np.cos(theta)[:, None] * t1 + np.sin(theta)[:, None] * t2)
    objective = T @ g
    assert g @ d >= objective.max() - 1e-12
    best = T[int(np.argmax(objective))]
    assert np.linalg.norm(best - d) < alpha * 2.0 * np.pi / 7200 * 1.01


def test_tangent_basis_is_orthonormal_and_deterministic():
    for n in ([0, 0, 1], [1, 0, 0], [0.3, -0.2, 0.9], [0, 0, 0]):
        t1, t2 = tangent_basis(n)
        nn = np.asarray(n, float)
        nn = (
            nn / np.linalg.norm(nn) if np.linalg.norm(nn) > 0 else np.array([0, 0, 1.0])
        )
        B = np.vstack([t1, t2, nn])
        np.testing.assert_allclose(B @ B.T, np.eye(3), atol=1e-12)
        assert np.linalg.det(B) == pytest.approx(1.0)
        # A function of the direction only: the normal's length does not matter.
        s1, s2 = tangent_basis(2.5 * np.asarray(n, float))
        np.testing.assert_allclose(s1, t1, atol=1e-15)
        np.testing.assert_allclose(s2, t2, atol=1e-15)


_S10, _S94 = np.sqrt(10.0), np.sqrt(9.4)


@pytest.mark.parametrize(
    "n, t1, t2",
    [
        # t1 = e x n / |e x n| with e the axis least aligned with n (the first
        # on ties), t2 = n x t1: worked out by hand from the docstring.
        ([0, 0, 1], [0, -1, 0], [1, 0, 0]),  # e = x
        ([0, 0, -2], [0, 1, 0], [1, 0, 0]),  # e = x, any length
        ([1, 0, 0], [0, 0, -1], [0, 1, 0]),  # e = y (first of the tie y, z)
        ([0, 1, 0], [0, 0, 1], [1, 0, 0]),  # e = x
        # e = y: e x n = (0.9, 0, -0.3); n x (3, 0, -1) = (0.2, 3, 0.6).
        (
            [0.3, -0.2, 0.9],
            [3 / _S10, 0, -1 / _S10],
            [0.2 / _S94, 3 / _S94, 0.6 / _S94],
        ),
        ([0, 0, 0], [0, -1, 0], [1, 0, 0]),  # zero normal: as +z
    ],
)
def test_tangent_basis_is_the_documented_choice(n, t1, t2):
    got1, got2 = tangent_basis(n)
    np.testing.assert_allclose(got1, t1, atol=1e-12)
    np.testing.assert_allclose(got2, t2, atol=1e-12)


def test_greedy_vanishing_gradient_keeps_previous_projected():
    n = np.array([0.0, 0.0, 1.0])
    previous = np.array([0.03, 0.0, 0.01])  # slightly off the new plane
    for g in (np.array([0.0, 0.0, 2.0]), np.zeros(3), np.array([1e-14, 0, 1.0])):
        d = greedy_direction(n, g, 0.05, previous=previous)
        np.testing.assert_allclose(d, [0.05, 0.0, 0.0], atol=1e-15)


def test_greedy_vanishing_gradient_without_previous_uses_tangent_basis():
    n = np.array([0.2, -0.1, 1.0])
    g = 3.0 * n
    d = greedy_direction(n, g, 0.04)
    np.testing.assert_allclose(d, 0.04 * tangent_basis(n)[0], atol=1e-15)
    # A previous direction along the normal is not usable either.
    d2 = greedy_direction(n, g, 0.04, previous=n)
    np.testing.assert_allclose(d2, d, atol=1e-15)


def test_greedy_small_but_meaningful_gradient_is_not_vanishing():
    n = np.array([0.0, 0.0, 1.0])
    g = np.array([0.0, 1e-6, 1e-3])  # tangential part 1e-3 of |g|
    d = greedy_direction(n, g, 0.04, previous=np.array([1.0, 0, 0]))
    np.testing.assert_allclose(d, [0.0, 0.04, 0.0], atol=1e-15)


def test_greedy_reversal_guard():
    n = np.array([0.0, 0.0, 1.0])
    previous = np.array([0.04, 0.0, 0.0])
    # New direction (-1, 0.2, 0): cosine -0.98 < -0.5, so the previous stays.
    g = np.array([-1.0, 0.2, 0.3])
    d = greedy_direction(n, g, 0.04, previous=previous)
    np.testing.assert_allclose(d, previous, atol=1e-15)
    # Previous off the new tangent plane: projected and rescaled.
    n2 = np.array([0.0, 0.1, 1.0])
    d = greedy_direction(n2, g, 0.04, previous=previous)
    assert abs(d @ n2) < 1e-15
    assert np.linalg.norm(d) == pytest.approx(0.04)
    assert d[0] > 0.0399
    # Cosine -0.4 > -0.5: no reversal, the projected gradient wins.
    g3 = np.array([-0.4, np.sqrt(1 - 0.16), 0.0])
    d = greedy_direction(n, g3, 0.04, previous=previous)
    np.testing.assert_allclose(d, 0.04 * g3, atol=1e-15)
    # The guard can be switched off.
    d = greedy_direction(n, g, 0.04, previous=previous, reversal_cosine=None)
    np.testing.assert_allclose(d, 0.04 * np.array([-1.0, 0.2, 0]) / np.hypot(1, 0.2))


def test_greedy_direction_validates():
    with pytest.raises(ValueError):
        greedy_direction([0, 0, 1], [1, 0, 0], 0.0)
    with pytest.raises(ValueError):
        greedy_direction([0, 0, 1], [1, 0], 0.1)
    # A zero normal means no tangent plane (P = I).
    d = greedy_direction([0, 0, 0], [0, 0, 2.0], 0.1)
    np.testing.assert_allclose(d, [0, 0, 0.1])


class _PlaneGP:
    """Test double: a GP whose normal is fixed (a plane) at every point."""

    def __init__(self, normal):
        self._n = np.asarray(normal, float) / np.linalg.norm(normal)

    def normal(self, Q):
        return np.tile(self._n, (as_points(Q).shape[0], 1))


class _LinearAcquisition(Acquisition):
    """a(x) = w . x; gradient w everywhere."""

    def __init__(self, w):
        self.w = np.asarray(w, float)

    def value(self, gp, X):
        return as_points(X) @ self.w

    def gradient(self, gp, X):
        return np.tile(self.w, (as_points(X).shape[0], 1))


def test_greedy_strategy_step_uses_normal_and_gradient():
    gp = _PlaneGP([0.0, 0.0, 1.0])
    strategy = GreedyStrategy(_LinearAcquisition([1.0, 1.0, 5.0]), alpha=0.04)
    d = strategy.step(gp, np.zeros(3))
    np.testing.assert_allclose(d, 0.04 * np.array([1, 1, 0]) / np.sqrt(2))
    # Reversal guard on by default...
    strategy_rev = GreedyStrategy(_LinearAcquisition([-1.0, -1.0, 0.0]), alpha=0.04)
    np.testing.assert_allclose(strategy_rev.step(gp, np.zeros(3), previous=d), d)
    # ...and off on request.
    off = GreedyStrategy(_LinearAcquisition([-1, -1, 0]), reversal_guard=False)
    np.testing.assert_allclose(off.step(gp, np.zeros(3), previous=d), -d)


# ---------------------------------------------------------------------------
# Global strategy (29).


def _grid_mesh(nx, ny, h=0.01, offset=(0.0, 0.0, 0.0)):
    xs, ys = np.meshgrid(np.arange(nx) * h, np.arange(ny) * h, indexing="ij")
    V = np.column_stack([xs.ravel(), ys.ravel(), np.zeros(nx * ny)]) + offset
    idx = np.arange(nx * ny).reshape(nx, ny)
    F = []
    for i in range(nx - 1):
        for j in range(ny - 1):
            a, b, c, d = idx[i, j], idx[i + 1, j], idx[i + 1, j + 1], idx[i, j + 1]
            F += [(a, b, c), (a, c, d)]
    return types.SimpleNamespace(vertices=V, faces=np.array(F, dtype=np.int64))


class _TableAcquisition(Acquisition):
    """a at each mesh vertex given by a table (nearest vertex lookup)."""

    def __init__(self, vertices, values):
        self.V = np.asarray(vertices, float)
        self.a = np.asarray(values, float)

    def value(self, gp, X):
        P = as_points(X)
        k = np.argmin(((P[:, None, :] - self.V[None]) ** 2).sum(-1), axis=1)
        return self.a[k]

    def gradient(self, gp, X):
        return np.zeros_like(as_points(X))


def _brute_force_shortest(nv, edges, weights, s, t):
    """Enumerates every simple path from s to t; returns (cost, path)."""
    adj = {i: [] for i in range(nv)}
    for (i, j), w in zip(edges, weights, strict=True):
        adj[i].append((j, w))
        adj[j].append((i, w))
    best = [np.inf, None]

    def dfs(v, visited, cost, path):
        if cost >= best[0]:
            return
        if v == t:
            best[0], best[1] = cost, list(path)
            return
        for u, w in adj[v]:
            if u not in visited:
                visited.add(u)
                path.append(u)
                dfs(u, visited, cost + w, path)
                path.pop()
                visited.remove(u)

    dfs(s, {s}, 0.0, [s])
    return best[0], best[1]


def test_mesh_edges_unique():
    mesh = _grid_mesh(2, 2)
    E = mesh_edges(mesh.faces)
    assert E.tolist() == [[0, 1], [0, 2], [0, 3], [1, 3], [2, 3]]
    assert mesh_edges(np.zeros((0, 3))).shape == (0, 2)


@pytest.mark.parametrize(
    "a_i,a_j", [(0.3, 0.7), (1.0, 1.0), (0.5, 0.5 * (1 + 1e-7)), (1e-4, 2.0)]
)
def test_edge_weight_matches_quadrature(a_i, a_j):
    L = 0.037
    expected, _ = quad(
        lambda t: L / (a_i + t * (a_j - a_i)), 0.0, 1.0, epsabs=0, epsrel=1e-12
    )
    got = edge_weights(np.array([L]), np.array([a_i]), np.array([a_j]))[0]
    assert got == pytest.approx(expected, rel=1e-9)
    # Symmetric in its endpoints.
    back = edge_weights(np.array([L]), np.array([a_j]), np.array([a_i]))[0]
    assert back == pytest.approx(got, rel=1e-9)


def test_graph_weights_symmetric_and_closed_form():
    mesh = _grid_mesh(3, 2)
    rng = np.random.default_rng(0)
    a = rng.uniform(0.1, 1.0, size=6)
    W = mesh_graph_weights(mesh, a)
    assert (W != W.T).nnz == 0
    E = mesh_edges(mesh.faces)
    assert W.nnz == 2 * len(E)
    for i, j in E:
        L = np.linalg.norm(mesh.vertices[j] - mesh.vertices[i])
        expected, _ = quad(
            lambda t, i=i, j=j, L=L: L / (a[i] + t * (a[j] - a[i])), 0, 1
        )
        assert W[i, j] == pytest.approx(expected, rel=1e-8)


def test_positive_weights_modes():
    a = np.array([-1.0, 0.0, 1.0])
    shifted = positive_weights(a)
    eps = 1e-3 * 2.0 + 1e-12
    np.testing.assert_allclose(shifted, [eps, 1.0 + eps, 2.0 + eps])
    v = np.array([0.1, 0.2])
    np.testing.assert_array_equal(positive_weights(v), v)  # already positive
    np.testing.assert_allclose(positive_weights(v, "shift"), v - 0.1 + 1e-4 + 1e-12)
    with pytest.raises(ValueError):
        positive_weights(a, "raw")
    with pytest.raises(ValueError):
        positive_weights(a, "bogus")
    np.testing.assert_allclose(
        positive_weights([np.nan, 1.0, 2.0]), positive_weights([1.0, 1.0, 2.0])
    )


@pytest.mark.parametrize("seed", range(4))
def test_global_plan_matches_brute_force(seed):
    rng = np.random.default_rng(seed)
    mesh = _grid_mesh(3, 4, h=0.02)
    nv = len(mesh.vertices)
    a = rng.uniform(0.05, 1.0, size=nv)
    acq = _TableAcquisition(mesh.vertices, a)
    x0 = mesh.vertices[0] + np.array([0.003, -0.002, 0.004])
    details = GlobalStrategy(acq).plan_details(None, mesh, x0)
    assert details.start == 0
    assert details.target == int(np.argmax(a))
    E = mesh_edges(mesh.faces)
    L = np.linalg.norm(mesh.vertices[E[:, 1]] - mesh.vertices[E[:, 0]], axis=1)
    w = edge_weights(L, a[E[:, 0]], a[E[:, 1]])
    cost, path = _brute_force_shortest(nv, E.tolist(), w, details.start, details.target)
    assert details.cost == pytest.approx(cost, rel=1e-12)
    assert details.vertex_path.tolist() == path
    # The returned path: x0, then the vertices from start to target.
    P = GlobalStrategy(acq).plan(None, mesh, x0)
    np.testing.assert_array_equal(P[0], x0)
    np.testing.assert_array_equal(P[1:], mesh.vertices[path])


def test_global_plan_prefers_high_acquisition_detour():
    # A 2 x 5 strip: the straight row y=0 has a low-acquisition vertex in the
    # middle, so the warped geodesic detours over the high row y=h.
    mesh = _grid_mesh(5, 2, h=0.01)
    a = np.full(10, 1.0)
    a[4] = 1e-3  # vertex (2, 0)
    a[8] = 5.0  # target (4, 0)
    acq = _TableAcquisition(mesh.vertices, a)
    d = GlobalStrategy(acq).plan_details(None, mesh, mesh.vertices[0])
    assert d.vertex_path[0] == 0 and d.vertex_path[-1] == 8
    assert 4 not in d.vertex_path.tolist()
    # At the start vertex already: no duplicate x0.
    assert len(d.path) == len(d.vertex_path)


def _two_islands():
    """Two 3 x 3 grid meshes 1 m apart as one mesh: vertices 0-8 and 9-17."""
    m1 = _grid_mesh(3, 3)
    m2 = _grid_mesh(3, 3, offset=(1.0, 0.0, 0.0))
    mesh = types.SimpleNamespace(
        vertices=np.vstack([m1.vertices, m2.vertices]),
        faces=np.vstack([m1.faces, m2.faces + 9]),
    )
    return mesh, m1


def test_global_plan_stays_in_start_component():
    mesh, _ = _two_islands()
    a = np.full(18, 0.5)
    a[4] = 0.9  # best vertex of the start's island
    a[13] = 10.0  # global maximum on the other island
    acq = _TableAcquisition(mesh.vertices, a)
    d = GlobalStrategy(acq).plan_details(None, mesh, [0.0, 0.0, 0.0])
    assert d.target == 4
    assert np.isfinite(d.cost)
    # Starting on the other island reaches the global maximum.
    d2 = GlobalStrategy(acq).plan_details(None, mesh, [1.0, 0.0, 0.0])
    assert d2.target == 13


def test_global_plan_with_negative_acquisition_and_empty_mesh():
    mesh = _grid_mesh(3, 3)
    a = np.linspace(-1.0, 1.0, 9)
    d = GlobalStrategy(_TableAcquisition(mesh.vertices, a)).plan_details(
        None, mesh, mesh.vertices[0]
    )
    assert d.target == 8 and np.isfinite(d.cost) and d.cost > 0
    empty = types.SimpleNamespace(
        vertices=np.zeros((0, 3)), faces=np.zeros((0, 3), int)
    )
    with pytest.raises(ValueError, match="empty"):
        GlobalStrategy(VarianceAcquisition()).plan(None, empty, np.zeros(3))


# ---------------------------------------------------------------------------
# Receding horizon and path following.


def _zigzag():
    return np.array(
        [
            [0.0, 0, 0],
            [0.03, 0, 0],
            [0.03, 0.04, 0],
            [0.03, 0.04, 0.05],
            [0.1, 0.04, 0.05],
        ]
    )


# The zigzag's legs are 3, 4, 5 and 7 cm long (vertices at arc length 0, 0.03,
# 0.07, 0.12, 0.19): the cut paths below are worked out by hand.
_ZIGZAG_CUTS = {
    0.0: [[0, 0, 0]],
    0.01: [[0, 0, 0], [0.01, 0, 0]],
    0.03: [[0, 0, 0], [0.03, 0, 0]],
    0.05: [[0, 0, 0], [0.03, 0, 0], [0.03, 0.02, 0]],
    0.07: [[0, 0, 0], [0.03, 0, 0], [0.03, 0.04, 0]],
    0.1299: [
        [0, 0, 0],
        [0.03, 0, 0],
        [0.03, 0.04, 0],
        [0.03, 0.04, 0.05],
        [0.0399, 0.04, 0.05],
    ],
    0.19: _zigzag().tolist(),
}


@pytest.mark.parametrize("length", [0.0, 0.01, 0.03, 0.05, 0.07, 0.1299, 0.19])
def test_receding_horizon_length(length):
    path = _zigzag()
    cut = receding_horizon(path, length)
    total = arc_lengths(path)[-1]
    assert arc_lengths(cut)[-1] == pytest.approx(min(length, total), abs=1e-14)
    # Every kept point but the last is a vertex of the original path.
    for p in cut[:-1]:
        assert np.min(np.linalg.norm(path - p, axis=1)) == 0.0
    np.testing.assert_allclose(cut, _ZIGZAG_CUTS[length], rtol=0, atol=1e-15)
    # The path point at that arc length, by hand, is where the cut ends.
    np.testing.assert_allclose(
        point_at_arc_length(path, length), _ZIGZAG_CUTS[length][-1], atol=1e-15
    )


def test_receding_horizon_whole_path_when_shorter():
    path = _zigzag()
    np.testing.assert_array_equal(receding_horizon(path, 10.0), path)
    np.testing.assert_array_equal(receding_horizon(path[:1], 0.1), path[:1])
    with pytest.raises(ValueError):
        receding_horizon(path, -0.1)


def test_direction_along_path():
    path = np.array([[0.0, 0, 0], [0.1, 0, 0], [0.1, 0.1, 0]])
    # On the path at s = 0.02: 0.05 ahead is (0.07, 0, 0).
    np.testing.assert_allclose(
        direction_along_path(path, [0.02, 0, 0], 0.05), [0.05, 0, 0], atol=1e-15
    )
    # Off the path: closest point (0.02, 0, 0), target (0.07, 0, 0).
    np.testing.assert_allclose(
        direction_along_path(path, [0.02, 0.01, 0.0], 0.05),
        [0.05, -0.01, 0],
        atol=1e-15,
    )
    # Around the corner: s0 = 0.09, target at s = 0.14 -> (0.1, 0.04, 0).
    np.testing.assert_allclose(
        direction_along_path(path, [0.09, 0, 0], 0.05), [0.01, 0.04, 0], atol=1e-15
    )
    # Clamped at the end.
    np.testing.assert_allclose(
        direction_along_path(path, [0.1, 0.09, 0], 0.05), [0, 0.01, 0], atol=1e-15
    )
    np.testing.assert_allclose(
        direction_along_path(path[:1], [1, 1, 1], 0.05), [-1, -1, -1]
    )


# ---------------------------------------------------------------------------
# On a real GP and its marching-cubes surface.


@pytest.fixture(scope="module")
def sphere_gp_and_mesh():
    from drake_tactile.gpis import GPImplicitSurface
    from drake_tactile.surface import extract_surface

    rng = np.random.default_rng(0)
    d = rng.normal(size=(25, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    d = d[d[:, 2] > -0.3]  # leave the bottom unexplored: high variance there
    gp = GPImplicitSurface(length_scale=0.2, noise_std=0.3)
    gp.add(0.1 * d, np.zeros(len(d)))
    gp.add(0.14 * d[:5], np.ones(5))
    mesh = extract_surface(gp, [[-0.25] * 3, [0.25] * 3], 20)
    assert not mesh.is_empty
    return gp, mesh


def test_greedy_strategy_on_gp(sphere_gp_and_mesh):
    gp, _ = sphere_gp_and_mesh
    strategy = GreedyStrategy(VarianceAcquisition(), alpha=0.04)
    x = np.array([0.0, 0.1, 0.0])
    d = strategy.step(gp, x)
    n = gp.normal(x)[0]
    assert abs(d @ n) < 1e-12 and np.linalg.norm(d) == pytest.approx(0.04)
    # A step increases the variance (to first order, by alpha |P grad V|).
    g = gp.variance_gradient(x)[0]
    assert d @ g > 0
    assert gp.variance(x + 1e-3 * d / 0.04)[0] > gp.variance(x)[0]


def test_global_strategy_on_gp_mesh(sphere_gp_and_mesh):
    gp, mesh = sphere_gp_and_mesh
    strategy = GlobalStrategy(VarianceAcquisition(), horizon=0.05)
    x0 = np.array([0.0, 0.0, 0.105])
    details = strategy.plan_details(gp, mesh, x0)
    V = mesh.vertices
    assert details.start == int(np.argmin(np.linalg.norm(V - x0, axis=1)))
    var = gp.variance(V)
    # The target is the most uncertain vertex of the start's component (here
    # the lower part of the estimated surface).
    W = mesh_graph_weights(mesh, var)
    _, labels = connected_components(W, directed=False)
    same = labels == labels[details.start]
    assert details.target == int(np.flatnonzero(same)[np.argmax(var[same])])
    assert V[details.target][2] < 0.0
    # Consecutive path vertices are mesh edges.
    edges = {tuple(e) for e in mesh.edges().tolist()}
    vp = details.vertex_path
    for i, j in zip(vp[:-1], vp[1:], strict=True):
        assert (min(i, j), max(i, j)) in edges
    np.testing.assert_array_equal(details.path[0], x0)
    short = strategy.horizon_path(gp, mesh, x0)
    assert arc_lengths(short)[-1] == pytest.approx(0.05)
    np.testing.assert_array_equal(strategy.receding_horizon(details.path), short)
    cut = strategy.receding_horizon(details.path, 0.03)
    assert arc_lengths(cut)[-1] == pytest.approx(0.03)
    d = direction_along_path(details.path, x0, 0.02)
    assert 0.0 < np.linalg.norm(d) <= 0.02 + 1e-12  # x0 is the path's start


# ---------------------------------------------------------------------------
# normal_servo_direction: greedy normal finding on the measured normal


def _unit(v):
    v = np.asarray(v, float)
    return v / np.linalg.norm(v)


@pytest.mark.parametrize("angle_deg", [3.0, 9.0, 10.0, 20.0, 60.0, 120.0, 179.0])
def test_normal_servo_steps_along_the_tangential_part_of_the_goal(angle_deg):
    """d = alpha min(1, sin(theta) / s0) t / |t| with t = (I - n n^T) u: on
    the tangent plane of n, in the plane of n and n_d, toward n_d; full
    length beyond asin(0.17365) (10 deg), shorter linearly in sin(theta)
    inside it."""
    theta = np.radians(angle_deg)
    n = _unit([0.3, -0.2, 0.9])
    t1, t2 = tangent_basis(n)
    w = _unit(0.6 * t1 + 0.8 * t2)
    u = np.cos(theta) * n + np.sin(theta) * w  # n_d at angle theta from n
    alpha = 0.04
    d = normal_servo_direction(n, 2.5 * u, alpha)
    assert abs(d @ n) < 1e-15
    np.testing.assert_allclose(
        d, alpha * min(1.0, np.sin(theta) / 0.17365) * w, rtol=1e-12, atol=1e-15
    )


def test_normal_servo_at_and_opposite_the_goal_and_bad_input():
    n = _unit([0.0, -1.0, 1.0])
    np.testing.assert_array_equal(normal_servo_direction(n, 3 * n, 0.04), 0.0)
    # The goal on the far side: any tangent, at full length.
    d = normal_servo_direction(n, -n, 0.04)
    np.testing.assert_allclose(d, 0.04 * tangent_basis(n)[0], rtol=1e-15)
    np.testing.assert_array_equal(normal_servo_direction(np.zeros(3), n, 0.04), 0)
    with pytest.raises(ValueError, match="desired_normal"):
        normal_servo_direction(n, np.zeros(3), 0.04)
    with pytest.raises(ValueError, match="alpha"):
        normal_servo_direction(n, n, 0.0)
    with pytest.raises(ValueError, match="full_speed_sine"):
        normal_servo_direction(n, n, 0.04, full_speed_sine=0.0)


@pytest.mark.parametrize("radii", [(0.15, 0.15, 0.15), (0.2, 0.15, 0.1)])
def test_normal_servo_slides_to_the_goal_along_a_short_path(radii):
    """Stepped on a convex surface (an ellipsoid, the step projected back
    onto it), the servo ends where the true normal is n_d, along a path
    close to the shortest one (the great-circle arc on the sphere: within
    2 %)."""
    a = np.asarray(radii)

    def project(p):  # radial projection onto x^T diag(1/a^2) x = 1
        return p / np.sqrt(np.sum((p / a) ** 2))

    def normal(p):
        return _unit(p / a**2)

    x = project(np.array([0.0, -1.0, 0.05]))
    goal = _unit([1.0, -1.0, 0.5])
    travel, path = 0.0, [x]
    for _ in range(2000):
        d = normal_servo_direction(normal(x), goal, 0.004)
        if np.linalg.norm(d) < 1e-6:
            break
        x_new = project(x + d)
        travel += np.linalg.norm(x_new - x)
        x = x_new
        path.append(x)
    assert np.degrees(np.arccos(normal(x) @ goal)) < 0.1
    start, end = path[0], path[-1]
    if len(set(radii)) == 1:  # the shortest path is the great-circle arc
        arc = radii[0] * np.arccos(_unit(start) @ _unit(end))
        assert travel < 1.02 * arc
    # No geodesic at hand on the ellipsoid: against the chord (on the
    # sphere the arc is 1.03x the chord here; the servo gives 1.03x on both).
    assert travel < 1.05 * np.linalg.norm(end - start)


# ---------------------------------------------------------------------------
# Frontier strategy.


@pytest.mark.parametrize("seed", range(3))
def test_uncovered_vertices_is_the_distance_test(seed):
    rng = np.random.default_rng(seed)
    V = rng.uniform(-0.2, 0.2, size=(300, 3))
    C = rng.uniform(-0.2, 0.2, size=(40, 3))
    d = np.linalg.norm(V[:, None] - C[None], axis=2).min(axis=1)
    np.testing.assert_array_equal(uncovered_vertices(V, C, 0.05), d > 0.05)
    assert uncovered_vertices(V, np.zeros((0, 3)), 0.05).all()


def _frontier_brute_force(mesh, x0, frontier):
    """The nearest frontier vertex by path length, every simple path tried."""
    V = mesh.vertices
    E = mesh_edges(mesh.faces)
    L = np.linalg.norm(V[E[:, 1]] - V[E[:, 0]], axis=1)
    start = int(np.argmin(np.linalg.norm(V - x0, axis=1)))
    best = (np.inf, None, None)
    for t in np.flatnonzero(frontier):
        cost, path = _brute_force_shortest(len(V), E.tolist(), L, start, int(t))
        if cost < best[0]:
            best = (cost, int(t), path)
    return best


@pytest.mark.parametrize("seed", range(3))
def test_frontier_plan_goes_to_the_nearest_uncovered_vertex(seed):
    rng = np.random.default_rng(seed)
    mesh = _grid_mesh(4, 3, h=0.02)
    V = mesh.vertices
    # Contacts over the strip x <= 0.02, plus a few random ones elsewhere.
    contacts = np.vstack([V[V[:, 0] <= 0.021], rng.uniform(0, 0.06, size=(2, 3))])
    contacts[-2:, 2] = 0.0
    strategy = FrontierStrategy(radius=0.015)
    frontier = strategy.frontier(V, contacts)
    assert frontier.any() and not frontier.all()
    x0 = V[1] + np.array([0.002, 0.001, 0.0])
    plan = strategy.plan(mesh, x0, contacts)
    cost, target, path = _frontier_brute_force(mesh, x0, frontier)
    assert plan.target == target
    np.testing.assert_array_equal(plan.path[0], x0)
    np.testing.assert_array_equal(plan.path[1:], V[path])
    assert plan.length == pytest.approx(cost + np.linalg.norm(x0 - V[1]))
    assert np.linalg.norm(contacts - V[target], axis=1).min() > 0.015


def test_frontier_plan_honours_z_limit_avoid_and_full_coverage():
    mesh = _grid_mesh(5, 2, h=0.02)
    V = mesh.vertices
    V[:, 2] = V[:, 0]  # a ramp: height grows with x
    contacts = V[:2]  # the x = 0 end is covered
    strategy = FrontierStrategy(radius=0.015)
    near = strategy.plan(mesh, V[0], contacts)
    assert V[near.target, 0] == pytest.approx(0.02)  # the next column
    # Below the range restriction nothing counts: the target moves up.
    high = FrontierStrategy(radius=0.015, z_limit=0.05).plan(mesh, V[0], contacts)
    assert V[high.target, 0] == pytest.approx(0.06)
    # A target given up on is not chosen again, nor its neighbours within radius.
    avoid = V[near.target][None]
    other = strategy.plan(mesh, V[0], contacts, avoid)
    assert np.linalg.norm(V[other.target] - avoid[0]) > 0.015
    # Everything covered, or an empty mesh: no plan.
    assert strategy.plan(mesh, V[0], V) is None
    empty = types.SimpleNamespace(vertices=np.zeros((0, 3)), faces=np.zeros((0, 3)))
    assert strategy.plan(empty, V[0], contacts) is None
    with pytest.raises(ValueError, match="radius"):
        FrontierStrategy(radius=0.0)


def test_frontier_plan_stays_in_the_tips_component():
    mesh, m1 = _two_islands()
    strategy = FrontierStrategy(radius=0.005)
    # The tip's island is covered; the other is not: nothing to reach.
    assert strategy.plan(mesh, [0.0, 0.0, 0.0], m1.vertices) is None
    plan = strategy.plan(mesh, [1.0, 0.0, 0.0], m1.vertices)
    assert plan.target >= 9
