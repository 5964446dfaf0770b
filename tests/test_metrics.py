"""Surface error metrics (metrics.py)."""

from __future__ import annotations

import json
import math
from types import SimpleNamespace

import numpy as np
import pytest
from skimage.measure import marching_cubes

from drake_tactile.metrics import SUPPORT_BAND, SurfaceError, surface_error
from drake_tactile.objects import Box, SaladBowl, Sphere


def _marching_cubes_mesh(obj, spacing):
    lo = obj.bounds[0] - 2 * spacing
    n = np.ceil((obj.bounds[1] - obj.bounds[0] + 4 * spacing) / spacing).astype(int) + 1
    axes = [lo[i] + spacing * np.arange(n[i]) for i in range(3)]
    X = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    sd = obj.signed_distance(X).reshape(n)
    V, F, _, _ = marching_cubes(sd, 0.0, spacing=(spacing,) * 3)
    return SimpleNamespace(vertices=V + lo, faces=F)


@pytest.fixture(scope="module")
def sphere():
    return Sphere(radius=0.15, position=(0.1, -0.05, 0.4))


@pytest.mark.parametrize("spacing", [0.003, 0.005])
def test_marching_cubes_sphere_scores_under_5mm(sphere, spacing):
    mesh = _marching_cubes_mesh(sphere, spacing)
    err = surface_error(mesh, sphere)
    assert err.hausdorff < 5e-3
    assert err.hausdorff == max(err.estimate_to_truth, err.truth_to_estimate)
    assert err.mean <= err.p95 <= err.hausdorff
    assert err.hausdorff < 1e-3  # MC of an exact SDF is in fact much better


def test_scaled_sphere_scores_known_offset(sphere):
    V, F = sphere.triangle_mesh(resolution=2e-4)
    c = sphere.position
    big = (V - c) * (0.16 / 0.15) + c  # radius 0.16: 1 cm everywhere
    err = surface_error((big, F), sphere)
    assert err.hausdorff == pytest.approx(0.01, abs=3e-4)
    assert err.estimate_to_truth == pytest.approx(0.01, abs=1e-9)  # vertices on r=0.16
    assert err.truth_to_estimate == pytest.approx(0.01, abs=3e-4)
    assert err.mean == pytest.approx(0.01, abs=3e-4)
    assert err.p95 == pytest.approx(0.01, abs=3e-4)
    # a translation by 1 cm: the directed distances are both 1 cm at worst
    moved = V + [0.01, 0.0, 0.0]
    err = surface_error((moved, F), sphere)
    assert err.hausdorff == pytest.approx(0.01, abs=3e-4)
    assert err.mean < 0.0075


def test_exact_mesh_scores_chordal_error_only():
    b = Box(size=(0.5, 0.5, 0.25), position=(0, 0, 0))
    err = surface_error(b.triangle_mesh(), b)
    assert err.hausdorff < 1e-12
    bowl = SaladBowl(position=(0, 0, 0.5))
    err = surface_error(bowl.triangle_mesh(), bowl)
    assert err.hausdorff < 5e-4


def test_accepts_surface_mesh_like_objects_and_is_deterministic(sphere):
    V, F = sphere.triangle_mesh(resolution=2e-3)
    mesh = SimpleNamespace(vertices=V, faces=F, variance=None)
    a = surface_error(mesh, sphere, seed=3)
    b = surface_error((V, F), sphere, seed=3)
    assert a == b
    c = surface_error(mesh, sphere, seed=4)
    assert c.hausdorff == pytest.approx(a.hausdorff, abs=2e-4)
    assert isinstance(a, SurfaceError)
    with pytest.raises(dataclasses_frozen_error()):
        a.hausdorff = 0.0


def dataclasses_frozen_error():
    import dataclasses

    return dataclasses.FrozenInstanceError


def test_empty_mesh_gives_nan(sphere):
    err = surface_error(
        SimpleNamespace(vertices=np.zeros((0, 3)), faces=np.zeros((0, 3), int)), sphere
    )
    assert all(math.isnan(getattr(err, f)) for f in ("hausdorff", "p95", "mean"))
    assert math.isnan(err.estimate_to_truth) and math.isnan(err.truth_to_estimate)
    d = err.as_dict()
    assert d == dict.fromkeys(d)
    assert json.dumps(d).count("null") == 5


def test_ignore_support_drops_the_unexplored_floor():
    """An estimate that closes the box 5 mm below the floor is perfect once
    the support face and the band above the floor are ignored."""
    box = Box(size=(0.4, 0.4, 0.2), position=(0, 0, 0.1), on_support=True)
    est = Box(size=(0.4, 0.4, 0.205), position=(0, 0, 0.0975))
    V, F = est.triangle_mesh()
    err = surface_error((V, F), box)
    assert err.hausdorff < 1e-9
    err_all = surface_error((V, F), box, ignore_support=False)
    assert err_all.hausdorff == pytest.approx(0.005, abs=1e-9)
    # an estimate error inside the band is not scored; just above it, it is
    assert SUPPORT_BAND == pytest.approx(0.01)
    exact_V, exact_F = box.triangle_mesh()
    for z, scored in ((0.0085, False), (0.0115, True)):
        # The exact box plus a 4 mm sliver 5 mm off its +x face, from
        # z - 1 mm to z + 1 mm above the floor (support_height 0).
        sliver = np.array(
            [
                [0.205, -0.002, z - 0.001],
                [0.205, 0.002, z - 0.001],
                [0.205, 0.0, z + 0.001],
            ]
        )
        V2 = np.vstack([exact_V, sliver])
        F2 = np.vstack([exact_F, [[len(exact_V), len(exact_V) + 1, len(exact_V) + 2]]])
        err = surface_error((V2, F2), box)
        if scored:
            assert err.estimate_to_truth == pytest.approx(0.005, abs=1e-9)
            assert err.hausdorff == pytest.approx(0.005, abs=1e-9)
        else:
            assert err.hausdorff < 1e-9
        # Not ignoring the support, the sliver always counts.
        err_all = surface_error((V2, F2), box, ignore_support=False)
        assert err_all.estimate_to_truth == pytest.approx(0.005, abs=1e-9)
    # The band is a parameter: 5 mm lets the lower sliver count too.
    err = surface_error((V2 - [0, 0, 0.003], F2), box, support_band=0.005)
    assert err.estimate_to_truth == pytest.approx(0.005, abs=1e-9)


def test_z_min_scores_only_the_part_above():
    """Bowl estimate wrong by 1 cm low down, exact above z_min."""
    z0 = 0.5
    bowl = SaladBowl(position=(0, 0, z0))
    V, F = bowl.triangle_mesh()
    z_min = z0 + 0.05
    V = V.copy()
    low = V[:, 2] < z_min - 0.01
    r = np.hypot(V[low, 0], V[low, 1])
    grow = np.where(r > 0, 0.01 / np.maximum(r, 1e-12), 0.0)
    V[low, :2] *= 1 + grow[:, None]  # push the low part 1 cm outward
    V[low & (np.hypot(V[:, 0], V[:, 1]) == 0), 2] -= 0.01
    full = surface_error((V, F), bowl)
    above = surface_error((V, F), bowl, z_min=z_min)
    assert full.hausdorff > 7e-3
    assert above.hausdorff < 1e-3
    # nothing above a z_min over the object: undefined, not zero
    none = surface_error((V, F), bowl, z_min=z0 + 1.0)
    assert math.isnan(none.hausdorff)


def test_samples_per_m2_validated(sphere):
    V, F = sphere.triangle_mesh(resolution=2e-3)
    with pytest.raises(ValueError):
        surface_error((V, F), sphere, samples_per_m2=0)
