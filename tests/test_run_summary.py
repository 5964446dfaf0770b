"""run.py's normal-finding summary: travel, shortest true path, angle error."""

import math
from pathlib import Path

import numpy as np
import pytest

from drake_tactile.gpis import GPImplicitSurface
from drake_tactile.metrics import surface_path_length, true_normal
from drake_tactile.objects import make_object
from drake_tactile.run import _normal_goals, refit_surface, run_surface
from drake_tactile.scenario import load_scenario, override_scenario


def test_normal_goals_on_a_sphere_against_closed_forms():
    scenario = load_scenario("pr2_bowl_normal_finding")
    scenario.strategy.desired_normals = [[0.0, -1.0, 0.0], [0.0, 1.0, 0.1]]
    sphere = make_object("sphere", radius=0.15)
    start = np.array([-0.15, 0.0, 0.0])
    goal_1 = np.array([0.0, -0.15, 0.0])  # a quarter great circle away
    # (travel, contact point, time, acquisition when the goal was declared)
    a_found = math.cos(math.radians(8.0))
    marks = [(0.5, start, 3.0, None), (0.9, goal_1, 12.0, a_found)]
    goals = _normal_goals(scenario, sphere, marks, total_travel=1.4)
    first, second = goals
    assert first["found"] and not second["found"]
    assert first["travel_m"] == pytest.approx(0.4)
    assert first["shortest_path_m"] == pytest.approx(math.pi / 2 * 0.15, rel=0.01)
    assert first["angle_error_deg"] == pytest.approx(0.0, abs=1e-3)
    assert first["found_time_s"] == 12.0
    assert first["estimated_angle_deg"] == pytest.approx(8.0)
    # The unfinished goal reports the travel since it became active.
    assert second["travel_m"] == pytest.approx(0.5)
    assert second["shortest_path_m"] is None and second["angle_error_deg"] is None
    assert second["estimated_angle_deg"] is None


def test_true_normal_and_surface_path_on_a_box():
    box = make_object("box")
    np.testing.assert_allclose(true_normal(box, [[0.3, 0.0, 0.01]])[0], [1, 0, 0])
    # Around one edge: from the +x face centre to the top face centre.
    d = surface_path_length(box, [0.25, 0.0, 0.0], [0.0, 0.0, 0.125], resolution=0.005)
    assert d == pytest.approx(0.125 + 0.25, rel=0.01)


def test_a_runs_learned_surface_is_cut_as_its_scenario_says():
    """run_surface / refit_surface with ur5_bowl_greedy's
    touched_part_radius on a real run's data (tests/data): the sliding run
    cuts the far part, a probing baseline and radius 0 keep it."""
    data = np.load(Path(__file__).parent / "data" / "ur5_cylinder_250_points.npz")
    P, y = data["points"], data["targets"]
    scenario = load_scenario("ur5_bowl_greedy")
    assert scenario.gp.touched_part_radius == 0.05
    bounds = np.array([scenario.gp.workspace_lower, scenario.gp.workspace_upper])
    gp = GPImplicitSurface(**scenario.gp.model_params())
    gp.add(P, y)

    def nearest_robot_x(mesh):
        return float(mesh.vertices[:, 0].min())

    assert nearest_robot_x(run_surface(scenario, gp, bounds)) > 0.35
    probing = override_scenario(scenario, ["strategy.kind=random_probing"])
    every = override_scenario(scenario, ["gp.touched_part_radius=0"])
    assert nearest_robot_x(run_surface(probing, gp, bounds)) < 0.25
    assert nearest_robot_x(run_surface(every, gp, bounds)) < 0.25
    # The final surface at the fitted length scale is cut the same way (a
    # grid of one: l = 0.2 m, at which the far part exists).
    one = ["gp.refit_length_scales=[0.2]"]
    _, final = refit_surface(override_scenario(scenario, one), P, y, bounds)
    _, final_every = refit_surface(override_scenario(every, one), P, y, bounds)
    assert nearest_robot_x(final) > 0.35
    assert nearest_robot_x(final_every) < 0.25
