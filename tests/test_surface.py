"""Surface extraction (surface.py): narrow band == dense grid, U of eq. (8)."""

import math
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial import cKDTree

from drake_tactile.gpis import GPImplicitSurface
from drake_tactile.surface import (
    SurfaceMesh,
    covered_fraction,
    extract_surface,
    learned_surface,
    touched_parts,
    uncertainty_measure,
)

BOUNDS = np.array([[-0.25, -0.25, -0.25], [0.25, 0.25, 0.25]])


def sphere_points(rng, n, radius):
    d = rng.standard_normal((n, 3))
    return radius * d / np.linalg.norm(d, axis=1, keepdims=True)


def box_points(rng, n, half):
    half = np.asarray(half)
    P = rng.uniform(-1, 1, (n, 3))
    axis = rng.integers(0, 3, n)
    rows = np.arange(n)
    P[rows, axis] = np.sign(P[rows, axis])
    return P * half


def learned(surface_points, rng):
    free = sphere_points(rng, 30, 0.3)
    gp = GPImplicitSurface()
    gp.add(
        np.vstack([surface_points, free]),
        np.r_[np.zeros(len(surface_points)), np.ones(len(free))],
    )
    return gp


@pytest.fixture(scope="module")
def sphere_gp():
    rng = np.random.default_rng(0)
    return learned(sphere_points(rng, 300, 0.15), rng)


@pytest.fixture(scope="module")
def box_gp():
    rng = np.random.default_rng(1)
    return learned(box_points(rng, 400, (0.12, 0.09, 0.07)), rng)


@pytest.mark.parametrize("name", ["sphere_gp", "box_gp"])
def test_narrow_band_equals_dense_grid(name, request):
    gp = request.getfixturevalue(name)
    dense_stats, band_stats = {}, {}
    dense = extract_surface(gp, BOUNDS, 48, narrow_band=False, stats=dense_stats)
    band = extract_surface(gp, BOUNDS, 48, narrow_band=True, stats=band_stats)
    assert not dense.is_empty
    assert band.vertices.shape == dense.vertices.shape
    np.testing.assert_allclose(band.vertices, dense.vertices, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(band.faces, dense.faces)
    np.testing.assert_allclose(band.variance, dense.variance, rtol=1e-9)
    assert dense_stats["evaluated_nodes"] == dense_stats["grid_nodes"] == 48**3
    assert band_stats["evaluated_nodes"] * 5 < band_stats["grid_nodes"]


def test_sphere_mesh_geometry_and_orientation(sphere_gp):
    mesh = extract_surface(sphere_gp, BOUNDS, 0.01)
    r = np.linalg.norm(mesh.vertices, axis=1)
    np.testing.assert_allclose(r, 0.15, atol=0.01)
    assert mesh.area == pytest.approx(4 * math.pi * 0.15**2, rel=0.05)
    np.testing.assert_allclose(sphere_gp.mean(mesh.vertices), 0.0, atol=1e-3)
    v, f = mesh.vertices, mesh.faces
    normals = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])
    big = np.linalg.norm(normals, axis=1) > 1e-12
    grad = sphere_gp.mean_gradient(v[f].mean(axis=1))
    assert (np.einsum("ij,ij->i", normals, grad)[big] > 0).all()
    np.testing.assert_allclose(mesh.variance, sphere_gp.variance(mesh.vertices))
    # Closed surface: every edge is shared by exactly two faces.
    e = np.sort(np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]]), axis=1)
    _, counts = np.unique(e, axis=0, return_counts=True)
    assert (counts == 2).all()
    assert len(mesh.edges()) == len(counts)


def test_resolution_int_is_node_count_and_float_is_spacing(sphere_gp):
    bounds = np.array([[-0.25, -0.25, -0.2], [0.25, 0.25, 0.2]])
    by_count, by_spacing = {}, {}
    extract_surface(sphere_gp, bounds, 26, with_variance=False, stats=by_count)
    extract_surface(sphere_gp, bounds, 0.02, with_variance=False, stats=by_spacing)
    assert by_count["grid_nodes"] == by_spacing["grid_nodes"] == 26 * 26 * 21


def test_no_zero_crossing_gives_empty_mesh(sphere_gp):
    empty_gp = GPImplicitSurface()
    for narrow_band in (True, False):
        assert extract_surface(empty_gp, BOUNDS, 16, narrow_band=narrow_band).is_empty
        # A box inside the sphere: the mean is negative everywhere.
        inner = extract_surface(
            sphere_gp, [[-0.05] * 3, [0.05] * 3], 12, narrow_band=narrow_band
        )
        assert inner.is_empty and inner.vertices.shape == (0, 3)
    assert math.isnan(uncertainty_measure(SurfaceMesh.empty()))


def test_without_variance(sphere_gp):
    mesh = extract_surface(sphere_gp, BOUNDS, 24, with_variance=False)
    assert mesh.variance is None and not mesh.is_empty
    with pytest.raises(ValueError):
        uncertainty_measure(mesh)


def test_uncertainty_measure_is_area_weighted_piecewise_linear_mean():
    # Two triangles: a unit right triangle (area 0.5) and a bigger one (area 2).
    vertices = np.array(
        [[0, 0, 0], [1, 0, 0], [0, 1, 0], [3, 0, 0], [5, 0, 0], [3, 2, 0]], dtype=float
    )
    faces = np.array([[0, 1, 2], [3, 4, 5]])
    variance = np.array([1.0, 2.0, 3.0, 0.0, 0.0, 3.0])
    mesh = SurfaceMesh(vertices, faces, variance)
    np.testing.assert_allclose(mesh.face_areas(), [0.5, 2.0])
    assert mesh.area == pytest.approx(2.5)
    assert uncertainty_measure(mesh) == pytest.approx((0.5 * 2.0 + 2.0 * 1.0) / 2.5)
    constant = SurfaceMesh(vertices, faces, np.full(6, 0.7))
    assert uncertainty_measure(constant) == pytest.approx(0.7)


def _area_uniform_samples(mesh, n, rng):
    """(n, 3) points spread uniformly by area over the mesh's triangles."""
    V, F = mesh.vertices, mesh.faces
    a, b, c = V[F[:, 0]], V[F[:, 1]], V[F[:, 2]]
    area = 0.5 * np.linalg.norm(np.cross(b - a, c - a), axis=1)
    face = rng.choice(len(F), size=n, p=area / area.sum())
    r1, r2 = np.sqrt(rng.uniform(size=n)), rng.uniform(size=n)
    return (
        (1 - r1)[:, None] * a[face]
        + (r1 * (1 - r2))[:, None] * b[face]
        + (r1 * r2)[:, None] * c[face]
    )


def test_uncertainty_measure_on_extracted_sphere(sphere_gp):
    mesh = extract_surface(sphere_gp, BOUNDS, 32)
    u = uncertainty_measure(mesh)
    assert mesh.variance.min() <= u <= mesh.variance.max()


def test_uncertainty_measure_is_the_surface_mean_of_the_gp_variance():
    """U (8) is the integral of V_F over S over |S|: on a sphere seen only from
    above, a Monte Carlo mean of the GP's own variance over the extracted
    surface (area-uniform samples) gives the same number."""
    rng = np.random.default_rng(3)
    top = sphere_points(rng, 400, 0.15)
    gp = learned(top[top[:, 2] > 0.03], rng)
    mesh = extract_surface(gp, BOUNDS, 40)
    u = uncertainty_measure(mesh)
    var = gp.variance(_area_uniform_samples(mesh, 400_000, rng))
    # The variance differs a lot over the surface (the unseen bottom), so a
    # mean that weighs the vertices wrongly would land elsewhere.
    assert var.max() > 3.0 * var.min()
    standard_error = var.std() / np.sqrt(len(var))
    tolerance = 4.0 * standard_error + 1e-3 * u
    assert u == pytest.approx(var.mean(), abs=tolerance)
    # The tolerance is tight enough to tell U from the plain mean over the
    # vertices (marching cubes spreads them unevenly; 2 % off here).
    assert abs(mesh.variance.mean() - u) > tolerance


def test_surface_mesh_helpers():
    tet_v = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], dtype=float)
    tet_f = np.array([[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]])
    mesh = SurfaceMesh(tet_v, tet_f, None)
    edges = mesh.edges()
    assert edges.shape == (6, 2) and (edges[:, 0] < edges[:, 1]).all()
    assert not mesh.is_empty
    empty = SurfaceMesh.empty()
    assert empty.is_empty and empty.area == 0.0
    assert empty.edges().shape == (0, 2) and empty.face_areas().shape == (0,)
    with pytest.raises(ValueError):
        SurfaceMesh(tet_v, np.array([[0, 1, 4]]), None)
    with pytest.raises(ValueError):
        SurfaceMesh(tet_v, tet_f, np.zeros(3))


@pytest.mark.parametrize(
    "bounds, resolution",
    [
        (np.zeros((3, 3)), 10),
        ([[0, 0, 0], [0, 1, 1]], 10),
        ([[0, 0, 0], [1, 1, np.nan]], 10),
        (BOUNDS, 1),
        (BOUNDS, 0.0),
        (BOUNDS, -0.1),
        (BOUNDS, True),
    ],
)
def test_bad_grid_arguments_raise(sphere_gp, bounds, resolution):
    with pytest.raises(ValueError):
        extract_surface(sphere_gp, bounds, resolution)


def _square_mesh(n: int = 100) -> SurfaceMesh:
    """The unit square z = 0 as 2 n^2 triangles."""
    xs, ys = np.meshgrid(np.linspace(0, 1, n + 1), np.linspace(0, 1, n + 1))
    V = np.column_stack([xs.ravel(), ys.ravel(), np.zeros(xs.size)])
    idx = np.arange(V.shape[0]).reshape(n + 1, n + 1)
    a, b = idx[:-1, :-1].ravel(), idx[:-1, 1:].ravel()
    c, d = idx[1:, 1:].ravel(), idx[1:, :-1].ravel()
    return SurfaceMesh(
        V, np.vstack([np.column_stack([a, b, c]), np.column_stack([a, c, d])])
    )


def test_covered_fraction_is_the_touched_share_of_the_area():
    mesh = _square_mesh()
    # Contacts every 5 mm over x <= 0.3: with a 1 cm radius the faces whose
    # centroids lie at x <= 0.31 count, 31 % of the area (to the grid's 1 cm).
    g = np.arange(0, 1.0001, 0.005)
    X, Y = np.meshgrid(g[g <= 0.3 + 1e-9], g)
    contacts = np.column_stack([X.ravel(), Y.ravel(), np.zeros(X.size)])
    assert covered_fraction(mesh, contacts, 0.01) == pytest.approx(0.31, abs=0.01)
    # Every contact within the radius of every face: all of it.
    assert covered_fraction(mesh, [[0.5, 0.5, 0.0]], 1.0) == pytest.approx(1.0)
    # Tilted so that z = x: below z_min = 0.5 nothing counts, and above it
    # no face was touched.
    tilted = SurfaceMesh(mesh.vertices + mesh.vertices[:, [2, 2, 0]], mesh.faces)
    lifted = contacts + contacts[:, [2, 2, 0]]
    assert covered_fraction(tilted, lifted, 0.01) == pytest.approx(0.31, abs=0.01)
    assert covered_fraction(tilted, lifted, 0.01, z_min=0.5) == 0.0
    assert covered_fraction(mesh, np.zeros((0, 3)), 0.01) == 0.0
    assert math.isnan(covered_fraction(SurfaceMesh.empty(), contacts, 0.01))


# The first 250 observations of a UR5 run (robust_ur5's cylinder_greedy_s0
# at 2026-12-24's main): 121 contacts on a 11 cm pot and the tip centres
# beside them, in their order.
_UR5_POINTS = Path(__file__).parent / "data" / "ur5_cylinder_250_points.npz"
# ur5_bowl_greedy's workspace and resolution.
_UR5_WORKSPACE = np.array([[0.2, -0.2, 0.02], [0.8, 0.4, 0.4]])


def test_touched_parts_keeps_the_parts_a_contact_came_near():
    square = _square_mesh(10)
    other = SurfaceMesh(square.vertices + [2.0, 0.0, 0.0], square.faces)
    n = len(square.vertices)
    both = SurfaceMesh(
        np.vstack([square.vertices, other.vertices]),
        np.vstack([square.faces, other.faces + n]),
        np.arange(2 * n, dtype=float),
    )
    near_other = [[2.5, 0.5, 0.05]]
    kept = touched_parts(both, near_other, 0.1)
    # The second square, re-indexed, with its own variances.
    np.testing.assert_array_equal(kept.vertices, other.vertices)
    np.testing.assert_array_equal(kept.faces, square.faces)
    np.testing.assert_array_equal(kept.variance, np.arange(n, 2 * n))
    assert kept.area == pytest.approx(1.0)
    # 5 cm off the plane is beyond a 4 cm radius: no part is touched.
    assert touched_parts(both, near_other, 0.04).is_empty
    # Both touched, or the radius 0 (off): the mesh itself.
    assert touched_parts(both, near_other + [[0.5, 0.5, 0.0]], 0.1) is both
    assert touched_parts(both, near_other, 0.0) is both
    assert touched_parts(both, np.zeros((0, 3)), 0.1).is_empty


def test_the_far_field_shell_of_a_real_run_is_no_learned_part():
    data = np.load(_UR5_POINTS)
    P, y = data["points"], data["targets"]
    gp = GPImplicitSurface(length_scale=0.2, noise_std=0.3, prior_mean=1.0)
    gp.add(P, y)
    full = extract_surface(gp, _UR5_WORKSPACE, 0.01)
    contacts = cKDTree(P[y == 0.0])
    # The zero level set has a part at the workspace's face on the robot's
    # side, 20 cm from the nearest contact, with the variance near the prior.
    far = contacts.query(full.vertices)[0] > 0.1
    assert far.any() and np.all(full.vertices[far, 0] < 0.25)
    assert full.variance[far].mean() > 10 * full.variance[~far].mean()
    learned = learned_surface(gp, _UR5_WORKSPACE, 0.01, touched_part_radius=0.05)
    # The part round the pot is kept whole; the far one is dropped, and with
    # it most of U.
    assert len(learned.vertices) == np.sum(~far)
    assert contacts.query(learned.vertices)[0].max() < 0.05
    assert uncertainty_measure(full) > 5 * uncertainty_measure(learned)
    # Without the radius: the paper's surface.
    plain = learned_surface(gp, _UR5_WORKSPACE, 0.01)
    np.testing.assert_array_equal(plain.vertices, full.vertices)
