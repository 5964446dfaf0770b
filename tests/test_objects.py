"""Ground-truth shapes (the objects package) and mesh helpers (geometry.py)."""

from __future__ import annotations

import json
import math

import igl
import numpy as np
import pytest

from drake_tactile import geometry as G
from drake_tactile.objects import (
    SHAPES,
    Box,
    Cylinder,
    Ellipsoid,
    MeshObject,
    SaladBowl,
    Sphere,
    make_object,
)


@pytest.fixture(scope="module")
def sphere_obj_path(tmp_path_factory):
    path = tmp_path_factory.mktemp("meshes") / "sphere.obj"
    Sphere(radius=0.15, position=(0.0, 0.0, 0.0)).write_mesh(path, resolution=5e-4)
    return path


def _shapes(sphere_obj_path=None):
    shapes = {
        "box": Box(),
        "box_support": Box(
            size=(0.3, 0.2, 0.1), position=(0.1, -0.2, 0.35), on_support=True
        ),
        "sphere": Sphere(radius=0.15, position=(0.2, 0.1, 0.5)),
        "cylinder": Cylinder(
            radius=0.08, height=0.2, position=(0.0, 0.1, 0.1), on_support=True
        ),
        "ellipsoid": Ellipsoid(radii=(0.2, 0.12, 0.07), position=(0.05, 0.0, 0.3)),
        "bowl": SaladBowl(position=(0.1, 0.0, 0.45)),
        "bowl_over": SaladBowl(position=(0.0, -0.1, 0.5), upside_down=True),
    }
    if sphere_obj_path is not None:
        shapes["mesh"] = MeshObject(sphere_obj_path, position=(0.0, 0.0, 0.2))
    return shapes


@pytest.fixture(scope="module")
def shapes(sphere_obj_path):
    return _shapes(sphere_obj_path)


ANALYTIC = [
    "box",
    "box_support",
    "sphere",
    "cylinder",
    "ellipsoid",
    "bowl",
    "bowl_over",
]
ALL = [*ANALYTIC, "mesh"]


def _query_points(obj, n, seed=0, margin=0.05):
    rng = np.random.default_rng(seed)
    lo, hi = obj.bounds
    P = rng.uniform(lo - margin, hi + margin, size=(n, 3))
    # plus points right next to the surface, on both sides
    S = obj.sample_surface(n // 2, rng, include_support=True)
    P2 = S + rng.normal(scale=2e-3, size=S.shape)
    return np.concatenate([P, P2])


def _fd_gradient(f, P, h=1e-6):
    g = np.empty_like(P)
    for k in range(3):
        e = np.zeros(3)
        e[k] = h
        g[:, k] = (f(P + e) - f(P - e)) / (2 * h)
    return g


# ---------------------------------------------------------------------------
# signed distance / closest point: generic properties
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("key", ALL)
def test_closest_point_lies_on_surface_and_matches_distance(shapes, key):
    obj = shapes[key]
    P = _query_points(obj, 1500)
    cp, sd = obj.closest_point_and_distance(P)
    assert cp.shape == P.shape and sd.shape == (len(P),)
    np.testing.assert_allclose(obj.signed_distance(P), sd, atol=0)
    np.testing.assert_allclose(obj.closest_point(P), cp, atol=0)
    assert np.abs(obj.signed_distance(cp)).max() < 1e-9
    np.testing.assert_allclose(np.linalg.norm(P - cp, axis=1), np.abs(sd), atol=1e-12)


@pytest.mark.parametrize("key", ALL)
def test_signed_distance_gradient_is_unit_and_closest_is_p_minus_sd_n(shapes, key):
    obj = shapes[key]
    P = _query_points(obj, 400, seed=1)
    sd = obj.signed_distance(P)
    P = P[np.abs(sd) > 1e-4]  # FD stencil must not straddle the surface
    sd = sd[np.abs(sd) > 1e-4]
    g = _fd_gradient(obj.signed_distance, P)
    gn = np.linalg.norm(g, axis=1)
    assert gn.max() < 1 + 1e-5  # 1-Lipschitz everywhere
    smooth = np.abs(gn - 1) < 1e-5
    assert smooth.mean() > 0.95  # unit except on the (measure-zero) medial set
    cp = obj.closest_point(P[smooth])
    np.testing.assert_allclose(cp, P[smooth] - sd[smooth, None] * g[smooth], atol=2e-6)


def test_single_point_input(shapes):
    for obj in shapes.values():
        p = obj.bounds[1] + 0.1
        assert obj.signed_distance(p).shape == (1,)
        assert obj.closest_point(p).shape == (1, 3)
        assert obj.is_support(p).shape == (1,)
    with pytest.raises(ValueError):
        Sphere().signed_distance(np.zeros((4, 2)))


# ---------------------------------------------------------------------------
# closed forms
# ---------------------------------------------------------------------------
def test_box_closed_form():
    b = Box(size=(0.5, 0.5, 0.25), position=(1.0, 2.0, 3.0))
    c = np.array([1.0, 2.0, 3.0])
    P = c + np.array(
        [
            [0, 0, 0],
            [1, 0, 0],
            [0, 0, 0.2],
            [0.3, 0.3, 0.2],
            [0.2, 0.1, 0.05],
            [0, 0, -0.125],
        ]
    )
    expect = [-0.125, 0.75, 0.075, math.sqrt(0.05**2 * 2 + 0.075**2), -0.05, 0.0]
    np.testing.assert_allclose(b.signed_distance(P), expect, atol=1e-15)
    np.testing.assert_allclose(
        b.closest_point(P[[1, 3, 4]]),
        c + np.array([[0.25, 0, 0], [0.25, 0.25, 0.125], [0.25, 0.1, 0.05]]),
    )
    assert b.support_height is None
    bs = Box(position=(0, 0, 0.125), on_support=True)
    assert bs.support_height == pytest.approx(0.0)
    np.testing.assert_allclose(bs.bounds, [[-0.25, -0.25, 0], [0.25, 0.25, 0.25]])
    assert bs.volume == pytest.approx(0.0625) and bs.area == pytest.approx(1.0)


def test_sphere_cylinder_closed_forms():
    s = Sphere(radius=0.15, position=(0.1, 0.2, 0.3))
    rng = np.random.default_rng(3)
    P = rng.normal(size=(100, 3)) * 0.3 + s.position
    np.testing.assert_allclose(
        s.signed_distance(P), np.linalg.norm(P - s.position, axis=1) - 0.15, atol=1e-15
    )
    assert s.closest_point(s.position)[0] == pytest.approx(s.position + [0.15, 0, 0])

    cyl = Cylinder(radius=0.1, height=0.2, position=(0, 0, 1.0), on_support=True)
    assert cyl.support_height == pytest.approx(0.9)
    P = np.array(
        [[0, 0, 1.0], [0.3, 0, 1.0], [0, 0, 1.5], [0.2, 0, 1.3], [0.05, 0, 1.05]]
    )
    expect = [-0.1, 0.2, 0.4, math.hypot(0.1, 0.2), -0.05]
    np.testing.assert_allclose(cyl.signed_distance(P), expect, atol=1e-15)
    assert cyl.volume == pytest.approx(math.pi * 0.01 * 0.2)
    assert cyl.area == pytest.approx(2 * math.pi * 0.1 * 0.2 + 2 * math.pi * 0.01)


def test_ellipsoid_exact():
    e = Ellipsoid(radii=(0.2, 0.12, 0.05), position=(0.0, 0.0, 0.0))
    P = np.array(
        [[0.3, 0, 0], [0, 0.2, 0], [0, 0, -0.15], [0, 0, 0], [0.05, 0, 0], [0, 0, 1]]
    )
    # inside on the major axis, near the centre, the closest point leaves the
    # axis: d^2 = e2^2 (1 - x^2 / (e0^2 - e2^2))
    inner = -0.05 * math.sqrt(1 - 0.05**2 / (0.2**2 - 0.05**2))
    expect = [0.1, 0.08, 0.1, -0.05, inner, 0.95]
    np.testing.assert_allclose(e.signed_distance(P), expect, atol=1e-14)
    # globally optimal: never farther than any surface sample, and the
    # residual is normal to the surface at the closest point
    rng = np.random.default_rng(4)
    P = np.concatenate(
        [
            rng.uniform(-0.3, 0.3, size=(800, 3)),
            rng.uniform(-1, 1, size=(400, 3)) * e.radii,
        ]
    )
    cp, sd = e.closest_point_and_distance(P)
    S = e.sample_surface(100_000, rng)
    from scipy.spatial import cKDTree

    d, _ = cKDTree(S).query(P)
    assert np.all(np.abs(sd) <= d + 1e-12)
    normal = cp / e.radii**2
    normal /= np.linalg.norm(normal, axis=1, keepdims=True)
    assert np.abs(np.cross(P - cp, normal)).max() < 1e-12
    # a spheroid/sphere degenerates gracefully
    r = Ellipsoid(radii=(0.15, 0.15, 0.15), position=(0.1, 0, 0))
    s = Sphere(0.15, position=(0.1, 0, 0))
    np.testing.assert_allclose(r.signed_distance(P), s.signed_distance(P), atol=1e-14)
    assert e.volume == pytest.approx(4 / 3 * math.pi * 0.2 * 0.12 * 0.05)
    V, F = e.triangle_mesh(1e-4)
    assert e.area == pytest.approx(G.mesh_area(V, F), rel=2e-3)
    assert r.area == pytest.approx(s.area, rel=1e-12)


@pytest.mark.parametrize(
    "radii", [(0.2, 0.12, 0.05), (0.1, 0.1, 0.05), (0.05, 0.1, 0.1)]
)
def test_ellipsoid_special_points(radii):
    """Points on the coordinate planes/axes, near the centre (where a naive
    s + 1 loses all precision) and very far away."""
    e = Ellipsoid(radii=radii, position=(0.0, 0.0, 0.0))
    rng = np.random.default_rng(14)
    P = rng.uniform(-0.3, 0.3, size=(1000, 3))
    P *= rng.integers(0, 2, size=P.shape)  # zero random coordinates
    P = np.concatenate([P, 1e-9 * P, 1e4 * P, np.zeros((1, 3))])
    cp, sd = e.closest_point_and_distance(P)
    assert np.all(np.isfinite(cp))
    assert np.abs(e.signed_distance(cp)).max() < 1e-12
    assert sd[-1] == pytest.approx(-min(radii))


# ---------------------------------------------------------------------------
# salad bowl
# ---------------------------------------------------------------------------
def test_salad_bowl_shape_and_hollowness():
    z0 = 0.45
    b = SaladBowl(position=(0.0, 0.0, z0))
    t = b.wall_thickness
    assert b.support_height == pytest.approx(z0)
    np.testing.assert_allclose(b.bounds, [[-0.15, -0.15, z0], [0.15, 0.15, z0 + 0.09]])
    # just above the inner floor, at the centre: outside (open, hollow bowl)
    assert b.signed_distance([0.0, 0.0, z0 + t + 0.005])[0] == pytest.approx(0.005)
    # inside the floor and inside the wall
    assert b.signed_distance([0.0, 0.0, z0 + t / 2])[0] == pytest.approx(-t / 2)
    mid = b.rho - t / 2  # mid-wall radius of the spherical zone
    ang = -0.6
    p_wall = [mid * math.cos(ang), 0.0, z0 + b.zc + mid * math.sin(ang)]
    assert b.signed_distance(p_wall)[0] == pytest.approx(-t / 2)
    # rim: highest point and outer diameter are exactly the nominal ones
    S = b.sample_surface(20_000, np.random.default_rng(0))
    assert S[:, 2].max() == pytest.approx(z0 + 0.09, abs=2e-4)
    assert np.hypot(S[:, 0], S[:, 1]).max() == pytest.approx(0.15, abs=2e-4)
    assert b.signed_distance([0.0, 0.15, z0 + 0.09 - t / 2])[0] == pytest.approx(
        0, abs=1e-12
    )
    assert b.signed_distance([0.0, 0.0, z0 + 0.09 - 1e-9])[0] > 0  # open top
    # foot disc is the support face
    foot = b.is_support([[0.04, 0.0, z0], [0.0, 0.0, z0 + t], [0.1, 0.0, z0]])
    assert foot.tolist() == [True, False, False]
    assert 0 < b.volume < math.pi * 0.15**2 * 0.09 / 4


def test_salad_bowl_upside_down_is_the_mirror_image():
    z0, H = 0.45, 0.09
    up = SaladBowl(position=(0.0, 0.0, z0))
    over = SaladBowl(position=(0.0, 0.0, z0), upside_down=True)
    t = over.wall_thickness
    assert over.support_height == pytest.approx(z0)
    np.testing.assert_allclose(over.bounds, up.bounds)
    rng = np.random.default_rng(4)
    P = rng.uniform(up.bounds[0] - 0.03, up.bounds[1] + 0.03, size=(3000, 3))
    mirror = P * [1.0, 1.0, -1.0] + [0.0, 0.0, 2 * z0 + H]
    np.testing.assert_allclose(
        over.signed_distance(P), up.signed_distance(mirror), atol=1e-12
    )
    assert over.volume == pytest.approx(up.volume, rel=1e-12)
    assert over.area == pytest.approx(up.area, rel=1e-12)
    # the top (the foot) is solid; below it, the hollow facing the table
    assert over.signed_distance([0.0, 0.0, z0 + H + 0.01])[0] == pytest.approx(0.01)
    assert over.signed_distance([0.0, 0.0, z0 + H - t / 2])[0] == pytest.approx(-t / 2)
    assert over.signed_distance([0.0, 0.0, z0 + 0.02])[0] > 0.0
    # the hollow (inner floor and wall) is the part that can never be touched
    hollow = over.is_support(
        [[0.0, 0.0, z0 + H - t], [0.0, 0.0, z0 + H], [0.155, 0.0, z0 + 0.005]]
    )
    assert hollow.tolist() == [True, False, False]
    S = over.sample_surface(5000, rng)
    assert not over.is_support(S, 1e-9).any()
    S_all = over.sample_surface(5000, rng, include_support=True)
    assert over.is_support(S_all, 1e-9).mean() > 0.3


def test_salad_bowl_rejects_bad_dimensions():
    with pytest.raises(ValueError, match="diameter"):
        SaladBowl(diameter=-0.3)
    with pytest.raises(ValueError, match="hemisphere"):
        SaladBowl(diameter=0.1, height=0.2, foot_diameter=0.02)
    with pytest.raises(ValueError, match="foot_diameter"):
        SaladBowl(foot_diameter=0.3)
    with pytest.raises(ValueError, match="wall_thickness"):
        SaladBowl(wall_thickness=0.05)


# ---------------------------------------------------------------------------
# sampling
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("key", ALL)
def test_samples_lie_on_surface(shapes, key):
    obj = shapes[key]
    rng = np.random.default_rng(5)
    S = obj.sample_surface(3000, rng, include_support=True)
    assert S.shape == (3000, 3)
    assert np.abs(obj.signed_distance(S)).max() < 1e-9
    assert obj.sample_surface(0, rng).shape == (0, 3)
    # deterministic given the generator state
    np.testing.assert_array_equal(
        obj.sample_surface(10, np.random.default_rng(1)),
        obj.sample_surface(10, np.random.default_rng(1)),
    )


@pytest.mark.parametrize("key", ["sphere", "cylinder", "ellipsoid", "bowl"])
def test_sampling_is_area_uniform(shapes, key):
    """Fraction of samples in a region == fraction of the (fine) tessellated
    area in that region."""
    obj = shapes[key]
    rng = np.random.default_rng(6)
    n = 40_000
    S = obj.sample_surface(n, rng, include_support=True)
    V, F = obj.triangle_mesh(2e-4)
    cen = V[F].mean(axis=1)
    areas = G.face_areas(V, F)
    lo, hi = obj.bounds
    for axis in range(3):
        cut = lo[axis] + 0.7 * (hi[axis] - lo[axis])
        expect = areas[cen[:, axis] > cut].sum() / areas.sum()
        got = np.mean(S[:, axis] > cut)
        sigma = math.sqrt(expect * (1 - expect) / n)
        assert abs(got - expect) < 5 * sigma + 2e-3, (axis, got, expect)


def test_box_face_counts_proportional_to_area():
    b = Box(size=(0.5, 0.3, 0.1))
    n = 60_000
    S = b.sample_surface(n, np.random.default_rng(7))
    h = b.half
    areas = {0: 0.3 * 0.1, 1: 0.5 * 0.1, 2: 0.5 * 0.3}
    total = 2 * sum(areas.values())
    for axis, a in areas.items():
        for sign in (-1, 1):
            count = np.sum(np.isclose(S[:, axis], sign * h[axis], atol=0, rtol=1e-12))
            p = a / total
            assert abs(count / n - p) < 5 * math.sqrt(p * (1 - p) / n)


@pytest.mark.parametrize("key", ["box_support", "cylinder", "bowl"])
def test_support_face_excluded_from_samples(shapes, key):
    obj = shapes[key]
    rng = np.random.default_rng(8)
    S = obj.sample_surface(20_000, rng)
    assert not obj.is_support(S, tol=1e-9).any()
    S_all = obj.sample_surface(20_000, rng, include_support=True)
    frac = obj.is_support(S_all, tol=1e-9).mean()
    V, F = obj.triangle_mesh(2e-4)
    cen = V[F].mean(axis=1)
    a = G.face_areas(V, F)
    expect = a[np.abs(cen[:, 2] - obj.support_height) < 1e-9].sum() / a.sum()
    assert expect > 0.01
    assert abs(frac - expect) < 5 * math.sqrt(expect / 20_000) + 1e-3


def test_free_space_objects_have_no_support(shapes):
    for key in ["box", "sphere", "ellipsoid", "mesh"]:
        obj = shapes[key]
        assert obj.support_height is None
        assert not obj.is_support(obj.sample_surface(100, 0)).any()


# ---------------------------------------------------------------------------
# triangle meshes
# ---------------------------------------------------------------------------
def _assert_watertight(V, F):
    d = igl.oriented_facets(F)
    und, cnt = np.unique(np.sort(d, axis=1), axis=0, return_counts=True)
    assert np.all(cnt == 2), "every edge shared by exactly two faces"
    assert len(np.unique(d, axis=0)) == len(d), "consistent orientation"
    assert G.watertight_defect(F) is None
    assert np.all(G.face_areas(V, F) > 0)


@pytest.mark.parametrize("key", ANALYTIC)
def test_triangle_mesh_watertight_outward_accurate(shapes, key):
    obj = shapes[key]
    V, F = obj.triangle_mesh()
    _assert_watertight(V, F)
    vol = G.mesh_volume(V, F)
    assert vol > 0
    assert vol == pytest.approx(obj.volume, rel=1e-2)
    assert np.abs(obj.signed_distance(V)).max() < 1e-9  # vertices on the surface
    # outward: centroid + small step along the face normal is outside
    n = G.face_normals(V, F)
    c = V[F].mean(axis=1)
    assert np.all(obj.signed_distance(c + 1e-4 * n) > obj.signed_distance(c))
    # chordal accuracy (default <= 0.5 mm, and the resolution argument)
    assert np.abs(obj.signed_distance(c)).max() <= 5e-4
    V2, F2 = obj.triangle_mesh(resolution=2e-3)
    assert np.abs(obj.signed_distance(V2[F2].mean(axis=1))).max() <= 2e-3


def test_hull_volume_ratio_of_two_cubes_is_two_thirds():
    """Two unit cubes a unit apart fill 2 of the 3 of their hull's box; one
    cube fills all of its own; the shipped bowl is far from convex."""
    V, F = Box(size=[1.0, 1.0, 1.0]).triangle_mesh()
    assert G.hull_volume_ratio(V, F) == pytest.approx(1.0, abs=1e-12)
    two = np.vstack([V, V + [2.0, 0.0, 0.0]])
    faces = np.vstack([F, F + len(V)])
    assert G.hull_volume_ratio(two, faces) == pytest.approx(2.0 / 3.0, abs=1e-12)
    assert G.hull_volume_ratio(*SaladBowl().triangle_mesh()) < 0.5


def test_sphere_mesh_within_1mm_and_volume_converges():
    s = Sphere()
    V, F = s.triangle_mesh()
    assert np.abs(s.signed_distance(V[F].mean(axis=1))).max() < 1e-3
    assert len(F) < 10_000
    V2, F2 = s.triangle_mesh(resolution=1e-4)
    coarse = abs(G.mesh_volume(V, F) / s.volume - 1)
    assert abs(G.mesh_volume(V2, F2) / s.volume - 1) < coarse


def test_write_mesh_round_trip(tmp_path, shapes):
    for key in ["box_support", "bowl", "ellipsoid"]:
        obj = shapes[key]
        p = obj.write_mesh(tmp_path / "sub" / f"{key}.obj")
        assert p.exists()
        V, F = G.load_mesh(p, require_watertight=True)
        V0, F0 = obj.triangle_mesh()
        np.testing.assert_array_equal(V, V0)
        np.testing.assert_array_equal(F, F0)
    with pytest.raises(ValueError):
        shapes["box"].write_mesh(tmp_path / "x.stl")


def _write_ascii_stl(path, V, F):
    """ASCII STL with every digit (libigl's ASCII writer keeps 7)."""
    lines = ["solid test"]
    for t in V[F].tolist():
        lines += ["facet normal 0 0 0", "outer loop"]
        lines += [f"vertex {x!r} {y!r} {z!r}" for x, y, z in t]
        lines += ["endloop", "endfacet"]
    path.write_text("\n".join([*lines, "endsolid test"]) + "\n")
    return path


def test_stl_round_trip_binary_and_ascii(tmp_path):
    V0, F0 = Cylinder().triangle_mesh(resolution=2e-3)
    for binary in (True, False):
        p = tmp_path / f"c{int(binary)}.stl"
        if binary:
            igl.writeSTL(str(p), V0, F0, True)
        else:
            _write_ascii_stl(p, V0, F0)
        V, F = G.load_mesh(p, require_watertight=True)
        assert len(V) == len(V0) and len(F) == len(F0)
        atol = 1e-7 if binary else 0
        np.testing.assert_allclose(V[F], V0[F0], atol=atol)


def test_obj_polygons_and_negative_indices(tmp_path):
    p = tmp_path / "quad.obj"
    p.write_text(
        "# a unit cube with quads\n"
        "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0 0 1\nv 1 0 1\nv 1 1 1\nv 0 1 1\n"
        "f 1 4 3 2\nf 5/1 6/1 7/1 8/1\nf 1//1 2//1 6//1 5//1\nf 3 4 8 7\n"
        "f 2 3 7 6\nf -8 -4 -1 -5\n"
    )
    V, F = G.load_mesh(p, require_watertight=True)
    assert len(F) == 12
    assert G.mesh_volume(V, F) == pytest.approx(1.0)


# ---------------------------------------------------------------------------
# mesh objects and loading errors
# ---------------------------------------------------------------------------
def test_mesh_object_matches_sphere(sphere_obj_path):
    m = MeshObject(sphere_obj_path, position=(0.1, 0.0, 0.2))
    s = Sphere(0.15, position=(0.1, 0.0, 0.2))
    P = _query_points(s, 2000, seed=9, margin=0.1)
    diff = np.abs(m.signed_distance(P) - s.signed_distance(P))
    assert diff.max() <= 5e-4 + 1e-12  # tessellation (chordal) error
    assert m.volume == pytest.approx(s.volume, rel=1e-2)
    np.testing.assert_allclose(m.bounds, s.bounds, atol=1e-12)
    assert m.describe()["shape"] == "mesh"


def test_mesh_object_support_face(tmp_path):
    b = Box(size=(0.2, 0.2, 0.1), position=(0.0, 0.0, 0.05), on_support=True)
    p = b.write_mesh(tmp_path / "box.obj")
    m = MeshObject(p, support_height=0.0)
    S = m.sample_surface(5000, 0)
    assert not m.is_support(S, tol=1e-9).any()
    assert m.is_support([[0.0, 0.0, 0.0], [0.0, 0.0, 0.1]]).tolist() == [True, False]
    P = _query_points(b, 500, seed=10)
    np.testing.assert_allclose(m.signed_distance(P), b.signed_distance(P), atol=1e-12)


def test_inside_out_mesh_is_refused(tmp_path):
    V, F = Sphere(0.1).triangle_mesh(2e-3)
    assert MeshObject(G.write_obj(tmp_path / "out.obj", V, F)).signed_distance(
        [0.0, 0.0, 0.0]
    )[0] < -0.09
    p = G.write_obj(tmp_path / "inv.obj", V, F[:, ::-1])
    with pytest.raises(ValueError, match="inside-out") as info:
        MeshObject(p)
    assert "\n" not in str(info.value)


def test_missing_mesh_file(tmp_path):
    missing = tmp_path / "nope.obj"
    with pytest.raises(FileNotFoundError, match="nope.obj"):
        MeshObject(missing)
    with pytest.raises(FileNotFoundError) as info:
        G.load_mesh(missing)
    assert "\n" not in str(info.value)


def test_non_watertight_mesh_rejected(tmp_path):
    V, F = Box().triangle_mesh()
    p = G.write_obj(tmp_path / "open.obj", V, F[:-1])
    with pytest.raises(ValueError, match="not watertight"):
        MeshObject(p)
    with pytest.raises(ValueError, match="not watertight"):
        G.load_mesh(p, require_watertight=True)
    bad = tmp_path / "bad.xyz"
    bad.write_text("x")
    with pytest.raises(ValueError, match="unsupported"):
        G.load_mesh(bad)


# ---------------------------------------------------------------------------
# factory and validation
# ---------------------------------------------------------------------------
def test_make_object(sphere_obj_path):
    assert isinstance(make_object("box", size=(1, 1, 1), on_support=True), Box)
    assert isinstance(make_object("salad-bowl", position=(0, 0, 0.5)), SaladBowl)
    assert isinstance(make_object("Sphere", radius=0.1), Sphere)
    assert isinstance(make_object("mesh", path=sphere_obj_path), MeshObject)
    valid = {"box", "sphere", "cylinder", "ellipsoid", "salad_bowl", "mesh"}
    assert set(SHAPES) == valid
    with pytest.raises(ValueError, match="valid shapes: box, sphere") as info:
        make_object("torus")
    assert "\n" not in str(info.value)
    with pytest.raises(ValueError, match="valid: radius, position"):
        make_object("sphere", radius=0.1, size=3)


@pytest.mark.parametrize(
    "shape,params",
    [
        ("box", {"size": (0.5, -0.5, 0.25)}),
        ("box", {"size": (0.5, 0.5)}),
        ("sphere", {"radius": 0.0}),
        ("sphere", {"radius": float("nan")}),
        ("sphere", {"position": (0, 0)}),
        ("cylinder", {"height": -1}),
        ("ellipsoid", {"radii": (1, 1, 0)}),
        ("salad_bowl", {"height": "tall"}),
    ],
)
def test_invalid_parameters(shape, params):
    with pytest.raises(ValueError):
        make_object(shape, **params)


def test_describe_is_json(shapes):
    for obj in shapes.values():
        d = obj.describe()
        assert d["shape"] == obj.name
        json.dumps(d)
        assert len(d["position"]) == 3
    assert shapes["bowl"].describe()["support_height"] == pytest.approx(0.45)


# ---------------------------------------------------------------------------
# geometry helpers
# ---------------------------------------------------------------------------
_ONE_TRIANGLE = np.array([[0, 1, 2]])


def _closest_on_triangle(P, a, b, c):
    """Closest points (m, 3) on the one triangle abc: libigl's point-triangle
    distance without a tree search over many triangles."""
    return igl.point_mesh_squared_distance(P, np.array([a, b, c]), _ONE_TRIANGLE)[2]


def test_point_triangle_closest_matches_brute_force():
    rng = np.random.default_rng(11)
    m = 300
    A, B, C = (rng.normal(size=(m, 3)) for _ in range(3))
    C[:20] = A[:20] + 0.5 * (B[:20] - A[:20])  # degenerate (collinear)
    P = rng.normal(size=(m, 3)) * 1.5
    cp = np.concatenate(
        [_closest_on_triangle(P[i : i + 1], A[i], B[i], C[i]) for i in range(m)]
    )
    k = 120
    u, v = np.meshgrid(np.linspace(0, 1, k), np.linspace(0, 1, k))
    keep = u + v <= 1
    u, v = u[keep], v[keep]
    grid = (
        A[:, None]
        + u[None, :, None] * (B - A)[:, None]
        + v[None, :, None] * (C - A)[:, None]
    )
    brute = np.linalg.norm(grid - P[:, None], axis=2).min(axis=1)
    exact = np.linalg.norm(cp - P, axis=1)
    assert np.all(exact <= brute + 1e-12)
    assert np.all(brute - exact < 0.05)


def test_accelerated_closest_point_matches_brute_force():
    rng = np.random.default_rng(12)
    V = rng.normal(size=(150, 3))
    F = G.remove_degenerate_faces(rng.integers(0, 150, size=(400, 3)))
    V[:10] *= 5.0  # a few very large triangles
    mesh = G.TriangleMesh(V, F)
    P = rng.normal(size=(700, 3)) * 2
    cp, dist, face = mesh.closest_point(P)
    A, B, C = V[F[:, 0]], V[F[:, 1]], V[F[:, 2]]
    best = np.full(len(P), np.inf)
    for i in range(len(F)):
        q = _closest_on_triangle(P, A[i], B[i], C[i])
        best = np.minimum(best, np.linalg.norm(P - q, axis=1))
    np.testing.assert_allclose(dist, best, atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(P - cp, axis=1), dist, atol=1e-12)


def test_accelerated_closest_point_many_equidistant_triangles():
    """Near the centre of a fine sphere mesh every triangle is a candidate
    (the tree search must not skip the closest one)."""
    V, F = Sphere(0.15).triangle_mesh(1e-4)
    mesh = G.TriangleMesh(V, F)
    rng = np.random.default_rng(15)
    P = np.concatenate([rng.normal(scale=1e-3, size=(20, 3)), np.zeros((1, 3))])
    _, dist, _ = mesh.closest_point(P)
    best = np.min(
        [np.linalg.norm(P - _closest_on_triangle(P, *V[f]), axis=1) for f in F],
        axis=0,
    )
    np.testing.assert_allclose(dist, best, atol=1e-14)


def test_mesh_signed_distance_sign_agrees_with_winding_number():
    V, F = SaladBowl().triangle_mesh(2e-3)
    mesh = G.TriangleMesh(V, F, require_watertight=True)
    rng = np.random.default_rng(13)
    P = rng.uniform(mesh.bounds[0] - 0.02, mesh.bounds[1] + 0.02, size=(1500, 3))
    sd = mesh.signed_distance(P)
    w = igl.winding_number(V, F, P)
    assert np.all(np.abs(w - np.round(w)) < 1e-6)
    np.testing.assert_array_equal(sd < 0, w > 0.5)
    with pytest.raises(ValueError, match="not watertight"):
        G.TriangleMesh(V, F[:-3], require_watertight=True)


def test_sample_triangles_uniform():
    V = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 0], [3, 0, 0], [0, 0, 1.0]])
    F = np.array([[0, 1, 2], [3, 4, 5]])  # areas 0.5 and 1.5
    P, f = G.sample_triangles(V, F, 20_000, np.random.default_rng(0), return_faces=True)
    assert abs(np.mean(f == 1) - 0.75) < 0.015
    assert np.all(P[f == 0, 2] == 0) and np.all(P[f == 1, 1] == 0)
    assert np.all(P[f == 0, 0] + P[f == 0, 1] <= 1 + 1e-12)


def test_signed_distance_small_and_large_batches_agree_to_the_bit():
    """Small batches test the pseudo-normal on the kept tree, large ones call
    igl.signed_distance: the same numbers either way."""
    V, F = SaladBowl().triangle_mesh(2e-3)
    mesh = G.TriangleMesh(V, F, require_watertight=True)
    rng = np.random.default_rng(16)
    P = rng.uniform(mesh.bounds[0] - 0.02, mesh.bounds[1] + 0.02, size=(2500, 3))
    P[:10] = V[:10]  # on the surface: 0, not -0
    n = G.TriangleMesh._SMALL_BATCH
    assert len(P) > n
    whole, cp = mesh.signed_distance(P, return_closest=True)
    parts = [
        mesh.signed_distance(P[i : i + n], return_closest=True)
        for i in range(0, len(P), n)
    ]
    np.testing.assert_array_equal(np.concatenate([s for s, _ in parts]), whole)
    np.testing.assert_array_equal(np.concatenate([c for _, c in parts]), cp)
    assert not np.signbit(whole[:10]).any()


@pytest.mark.parametrize(
    "name,content,match",
    [
        ("empty.obj", "", "empty"),
        ("empty.stl", "", "empty"),
        ("garbage.stl", "not an stl file " * 8, "not a readable .stl"),
        ("range.obj", "v 0 0 0\nv 1 0 0\nf 1 2 3\n", "out of range"),
        ("nofaces.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\n", "no .*faces"),
    ],
)
def test_bad_mesh_files_give_one_line_errors(tmp_path, name, content, match):
    p = tmp_path / name
    p.write_text(content)
    with pytest.raises(ValueError, match=match) as info:
        MeshObject(p)
    assert "\n" not in str(info.value) and str(p) in str(info.value)


def test_inconsistently_oriented_mesh_rejected(tmp_path):
    V, F = Box().triangle_mesh()
    F = F.copy()
    F[3] = F[3, ::-1]
    p = G.write_obj(tmp_path / "flip.obj", V, F)
    with pytest.raises(ValueError, match="not watertight: inconsistent") as info:
        MeshObject(p)
    assert "\n" not in str(info.value)
