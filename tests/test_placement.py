"""Objects turned about the vertical axis (``yaw``), as sweeps place them."""

import importlib.util
import math
from pathlib import Path

import numpy as np
import pytest

from drake_tactile.objects import make_object
from drake_tactile.scenario import load_scenario, override_scenario, scenario_object

ROOT = Path(__file__).resolve().parent.parent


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


def test_mesh_scale_multiplies_the_file_coordinates():
    path = ROOT / "models" / "objects" / "bent_tube.obj"
    one = make_object("mesh", path=path)
    big = make_object("mesh", path=path, scale=1.2)
    rng = np.random.default_rng(3)
    X = rng.uniform(one.bounds[0] - 0.05, one.bounds[1] + 0.05, (300, 3))
    np.testing.assert_allclose(
        big.signed_distance(1.2 * X), 1.2 * one.signed_distance(X), atol=1e-12
    )
    assert big.volume == pytest.approx(1.2**3 * one.volume, rel=1e-9)


def test_shipped_bent_tube_is_its_closed_form_within_the_grid_error():
    """The shipped mesh: watertight (it loads), the analytic tube's volume
    within 1 %, and its distances within 0.5 mm of the closed form."""
    spec = importlib.util.spec_from_file_location(
        "make_bent_tube", ROOT / "models" / "objects" / "make_bent_tube.py"
    )
    tube = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(tube)
    obj = make_object("mesh", path=ROOT / "models" / "objects" / "bent_tube.obj")
    r, R = tube.TUBE_RADIUS, tube.BEND_RADIUS
    volume = math.pi * r**2 * math.pi * R + 4.0 / 3.0 * math.pi * r**3
    assert obj.volume == pytest.approx(volume, rel=0.01)
    rng = np.random.default_rng(4)
    X = rng.uniform(obj.bounds[0] - 0.05, obj.bounds[1] + 0.05, (3000, 3))
    error = np.abs(obj.signed_distance(X) - tube.bent_tube_signed_distance(X))
    assert error.max() < 5e-4
    # Non-convex: the middle of the U lies outside the tube, inside its hull.
    assert obj.signed_distance([0.0, 0.0, 0.0])[0] > 0.05


def test_a_long_inline_yaml_scenario_loads():
    """YAML text longer than a file name can be (it once raised OSError)."""
    from pydrake.common.yaml import yaml_dump_typed

    text = yaml_dump_typed(load_scenario("pr2_bowl_greedy"))
    assert len(text) > 1000
    assert load_scenario(text).robot.kind == "pr2"
