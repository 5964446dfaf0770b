"""coverage.py against closed forms: reachability on the bowl, the touched
share of a sphere, and the shape scores of a sphere learned too large."""

import math

import numpy as np
import pytest

from drake_tactile.coverage import (
    Reach,
    coverage_after,
    first_touch_index,
    reachable,
    reachable_mask,
    score_run,
    shape_scores,
)
from drake_tactile.metrics import true_normal
from drake_tactile.objects import make_object

# The PR2 flagship's reach: the 3 cm ball, the extraction box, the height
# band from the table and the range restriction (scenarios/pr2_bowl_greedy).
PR2_REACH = Reach(
    probe_radius=0.03,
    workspace_lower=[0.25, -0.55, 0.54],
    workspace_upper=[0.85, 0.15, 0.80],
    min_tip_height=0.575,
    max_tip_height=0.80,
    z_limit=0.56,
)
FREE_REACH = Reach(
    probe_radius=0.02, workspace_lower=[-1, -1, -1], workspace_upper=[1, 1, 1]
)


def _bowl():
    return make_object(
        "salad_bowl", diameter=0.30, height=0.09, position=[0.55, -0.19, 0.52]
    )


def _on_surface(obj, points):
    P = obj.closest_point(np.asarray(points, dtype=float))
    return P, true_normal(obj, P)


def test_bowl_reachability_outer_wall_yes_inside_low_and_support_no():
    bowl = _bowl()
    c = np.array([0.55, -0.19])
    # Outer wall 1 cm below the rim (z 0.60), seen from outside along +-x/+-y.
    outer = [
        [c[0] + 0.5 * s[0], c[1] + 0.5 * s[1], 0.60]
        for s in ((1, 0), (-1, 0), (0, 1), (0, -1))
    ]
    P, N = _on_surface(bowl, outer)
    assert np.all(np.abs(P[:, 2] - 0.60) < 0.01)
    assert reachable_mask(bowl, P, N, PR2_REACH).all()
    # The inner floor (z = 0.526): the ball's centre there is below the band.
    floor, n_floor = _on_surface(bowl, [[0.55, -0.19, 0.53]])
    assert floor[0, 2] == pytest.approx(0.526, abs=1e-6)
    assert n_floor[0] == pytest.approx([0, 0, 1], abs=1e-6)
    assert not reachable_mask(bowl, floor, n_floor, PR2_REACH).any()
    # The outer wall below z_limit (z 0.545) is not reachable either.
    xs = 0.55 + np.linspace(0.0, 0.2, 4001)
    line = np.c_[xs, np.full_like(xs, -0.19), np.full_like(xs, 0.545)]
    x_wall = xs[np.flatnonzero(bowl.signed_distance(line) <= 0.0).max()]
    low, n_low = _on_surface(bowl, [[x_wall + 0.002, -0.19, 0.545]])
    assert low[0, 2] < 0.56
    assert not reachable_mask(bowl, low, n_low, PR2_REACH).any()
    # Without the band and the restriction, the same low wall is reachable.
    free = Reach(0.03, PR2_REACH.workspace_lower - 1, PR2_REACH.workspace_upper + 1)
    assert reachable_mask(bowl, low, n_low, free).all()
    # The support face (the foot's disc on the table) is never sampled.
    surface = reachable(bowl, PR2_REACH, seed=0)
    radial = np.hypot(*(surface.points[:, :2] - [0.55, -0.19]).T)
    on_foot = (surface.points[:, 2] < 0.5205) & (radial < 0.05 - 0.001)
    assert not on_foot.any()  # the disc is 4 % of the bowl's area
    assert 0.2 < surface.reachable_fraction < 0.6
    R = surface.reachable_points
    assert R[:, 2].min() >= 0.56 and R[:, 2].max() <= 0.61 + 1e-9


def test_a_probe_that_would_sit_inside_the_object_is_not_clear():
    ring = make_object("cylinder", radius=0.2, height=0.3)
    P, N = _on_surface(ring, [[0.3, 0.0, 0.0]])
    assert reachable_mask(ring, P, N, FREE_REACH).all()
    # The same point with its normal turned inward: the ball would sit
    # inside the object, so it is not clear.
    assert not reachable_mask(ring, P, -N, FREE_REACH).any()


@pytest.mark.parametrize("rho", [0.03, 0.05])
def test_half_a_sphere_touched_gives_the_zone_within_the_touch_radius(rho):
    """Contacts cover the upper hemisphere densely: a lower point is within
    ``rho`` of one when its chord to the equator is, i.e. down to the angle
    2 asin(rho / 2R) below it; that zone is (1 + sin theta) / 2 of the area."""
    R = 0.15
    sphere = make_object("sphere", radius=R)
    surface = reachable(sphere, FREE_REACH, seed=1)
    assert surface.reachable.all()
    pts = surface.reachable_points
    rng = np.random.default_rng(2)
    upper = sphere.sample_surface(40_000, rng)
    upper[:, 2] = np.abs(upper[:, 2])
    first = first_touch_index(pts, upper, np.zeros(len(upper)), rho)
    theta = 2 * math.asin(rho / (2 * R))
    expected = 0.5 * (1 + math.sin(theta))
    assert coverage_after(first, [len(upper)])[0] == pytest.approx(expected, abs=0.01)
    # Free-space observations (target 1) teach nothing here.
    ones = first_touch_index(pts, upper, np.ones(len(upper)), rho)
    assert coverage_after(ones, [len(upper)])[0] == 0.0
    # The whole sphere touched: all of it.
    whole = sphere.sample_surface(40_000, rng)
    everything = first_touch_index(pts, whole, np.zeros(len(whole)), rho)
    assert coverage_after(everything, [len(whole)])[0] == pytest.approx(1.0, abs=1e-3)


def test_the_coverage_curve_follows_the_order_of_the_observations():
    sphere = make_object("sphere", radius=0.15)
    pts = reachable(sphere, FREE_REACH, seed=3).reachable_points
    # Touch the +x pole, a free-space point, the +x pole again, the -x pole.
    X = np.array([[0.15, 0, 0], [0.5, 0, 0], [0.15, 0, 0], [-0.15, 0, 0]])
    y = np.array([0.0, 1.0, 0.0, 0.0])
    first = first_touch_index(pts, X, y, 0.05)
    cap = 0.5 * (1 - math.cos(2 * math.asin(0.05 / 0.3)))  # a cap's share
    curve = coverage_after(first, [0, 1, 2, 3, 4])
    assert curve[0] == 0.0
    assert curve[1] == pytest.approx(cap, abs=0.004)
    assert curve[2] == curve[3] == curve[1]
    assert curve[4] == pytest.approx(2 * cap, abs=0.006)


@pytest.mark.parametrize("delta", [0.005, 0.015])
def test_shape_scores_of_a_sphere_learned_too_large(delta):
    """Every learned point lies ``delta`` off the true sphere and back:
    precision and recall are 1 at a tolerance above delta, 0 below, and the
    Chamfer distance is delta."""
    R = 0.15
    sphere = make_object("sphere", radius=R)
    learned = make_object("sphere", radius=R + delta).triangle_mesh(0.0002)
    truth = reachable(sphere, FREE_REACH, seed=4).reachable_points
    scores = shape_scores(learned, sphere, truth, tolerances=(0.01, 0.02), seed=5)
    above = [tau > delta for tau in (0.01, 0.02)]
    for k, ok in enumerate(above):
        assert scores.precision[k] == (1.0 if ok else 0.0)
        assert scores.recall[k] == (1.0 if ok else 0.0)
        assert scores.fscore[k] == (1.0 if ok else 0.0)
    assert scores.chamfer == pytest.approx(delta, rel=0.03)
    # An empty learned surface recalls nothing and has no precision.
    empty = shape_scores((np.zeros((0, 3)), np.zeros((0, 3), int)), sphere, truth)
    assert empty.recall == (0.0, 0.0) and all(math.isnan(p) for p in empty.precision)


def test_half_a_sphere_learned_recalls_half_with_full_precision():
    R = 0.15
    sphere = make_object("sphere", radius=R)
    V, F = sphere.triangle_mesh(0.0002)
    keep = np.all(V[F][:, :, 2] >= 0.0, axis=1)  # the upper hemisphere's faces
    truth = reachable(sphere, FREE_REACH, seed=6).reachable_points
    scores = shape_scores((V, F[keep]), sphere, truth, tolerances=(0.01,), seed=7)
    assert scores.precision[0] == 1.0
    # Recall: the upper half and the zone within 1 cm below the rim.
    expected = 0.5 * (1 + math.sin(math.asin(0.01 / R)))
    assert scores.recall[0] == pytest.approx(expected, abs=0.01)
    f = 2 * expected / (1 + expected)
    assert scores.fscore[0] == pytest.approx(f, abs=0.01)


def test_score_run_puts_the_figures_together():
    sphere = make_object("sphere", radius=0.15)
    rng = np.random.default_rng(8)
    X = sphere.sample_surface(20_000, rng)
    run = score_run(
        sphere,
        FREE_REACH,
        sphere.triangle_mesh(0.001),
        X,
        np.zeros(len(X)),
        [0, 10_000, 20_000],
        seed=9,
    )
    s = run.summary
    assert s["coverage"] == pytest.approx(1.0, abs=1e-3)
    assert s["reachable_fraction"] == 1.0
    assert s["coverage_touch_radius_m"] == pytest.approx(0.05)
    assert s["fscore_1cm"] == pytest.approx(1.0) and s["chamfer_m"] < 0.002
    assert run.curve[0] == 0.0 and run.curve[-1] == s["coverage"]
    assert len(run.unlearned) < 0.002 * len(X)
