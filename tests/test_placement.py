"""Objects turned about the vertical axis (``yaw``), as sweeps place them."""

import math

import numpy as np
import pytest

from drake_tactile.objects import make_object
from drake_tactile.scenario import load_scenario, override_scenario
from drake_tactile.scene import scenario_object


def _turn(points, yaw, about):
    c, s = math.cos(yaw), math.sin(yaw)
    R = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    return (np.asarray(points) - about) @ R.T + about


@pytest.mark.parametrize(
    "shape, params",
    [
        ("box", {"size": [0.4, 0.2, 0.1]}),
        ("ellipsoid", {"radii": [0.2, 0.1, 0.05]}),
        ("cylinder", {"radius": 0.1, "height": 0.3}),
    ],
)
def test_turned_object_is_the_axis_aligned_one_moved_rigidly(shape, params):
    """sd_turned(R x + p) = sd(x + p) for every x: distances survive the turn."""
    p = np.array([0.1, -0.2, 0.3])
    yaw = 0.7
    straight = make_object(shape, position=p, **params)
    turned = make_object(shape, position=p, yaw=yaw, **params)
    rng = np.random.default_rng(1)
    X = p + 0.3 * rng.normal(size=(400, 3))
    np.testing.assert_allclose(
        turned.signed_distance(_turn(X, yaw, p)),
        straight.signed_distance(X),
        atol=1e-12,
    )
    np.testing.assert_allclose(
        turned.closest_point(_turn(X, yaw, p)),
        _turn(straight.closest_point(X), yaw, p),
        atol=1e-12,
    )
    # Samples and mesh vertices lie on the turned surface, not the straight one.
    samples = turned.sample_surface(200, rng=2)
    assert np.abs(turned.signed_distance(samples)).max() < 1e-12
    if shape != "cylinder":  # a solid of revolution looks the same turned
        assert np.abs(straight.signed_distance(samples)).max() > 1e-3
    V, _ = turned.triangle_mesh()
    assert np.abs(turned.signed_distance(V)).max() < 1e-9
    assert turned.describe()["yaw"] == yaw


def test_turned_box_bounds_are_its_rotated_corners():
    box = make_object("box", size=[0.4, 0.2, 0.1], yaw=math.pi / 2)
    np.testing.assert_allclose(
        box.bounds, [[-0.1, -0.2, -0.05], [0.1, 0.2, 0.05]], atol=1e-12
    )
    quarter = make_object("box", size=[0.2, 0.2, 0.1], yaw=math.pi / 4)
    half_diagonal = 0.1 * math.sqrt(2.0)
    np.testing.assert_allclose(quarter.bounds[1][:2], [half_diagonal] * 2, atol=1e-12)


def test_scenario_yaw_reaches_the_object():
    scenario = override_scenario(load_scenario("box_greedy"), ["object.yaw=0.5"])
    obj = scenario_object(scenario)
    assert obj.yaw == 0.5
    # A corner of the straight box is outside the turned one.
    assert obj.signed_distance([0.25, 0.25, 0.0])[0] > 0.0


def test_yaw_must_be_finite():
    with pytest.raises(ValueError, match="yaw"):
        make_object("box", yaw=float("nan"))
