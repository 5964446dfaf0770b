"""Going where the robot never touched, in closed loop (issue 32): the
frontier strategy on a case where the paper's greedy step leaves a part
untouched, and the stop rule on the robot's own view of its coverage."""

import numpy as np
import pytest
from sweep_cases import run_sweep_case

from drake_tactile.coverage import unlearned_points
from drake_tactile.geometry import load_mesh
from drake_tactile.gpis import GPImplicitSurface, fit_length_scale
from drake_tactile.run import LEARNED_SURFACE_COVERED, run, scenario_reach
from drake_tactile.scenario import load_scenario, override_scenario, scenario_object
from drake_tactile.show import shown_run
from drake_tactile.surface import (
    SurfaceMesh,
    covered_fraction,
    extract_surface,
    uncertainty_measure,
)


@pytest.mark.slow
def test_the_frontier_strategy_reaches_what_the_greedy_left_untouched(tmp_path):
    # robust_cylinder_paper's cylinder_greedy_s2 (scale 0.93, turned 1.6 rad), cut
    # to 4.5 m. Measured (2026-12-24): the greedy (28) covers 78 % and
    # leaves a part of the cylinder no contact came within 10 cm of; the
    # frontier strategy, the same until it re-treads (about 3.5 m), 92 %.
    runs = {}
    for kind in ("greedy", "frontier"):
        out = tmp_path / kind
        scenario, summary, _ = run_sweep_case(
            "robust_cylinder_paper",
            "cylinder_greedy_s2",
            out,
            travel=4.5,
            overrides=[f"strategy.kind={kind}"],
        )
        data = np.load(out / "data.npz")
        runs[kind] = (summary, data["points"], data["targets"])
        assert summary["contact_fraction"] >= 0.9
        assert summary["max_contact_force_n"] <= 1.5 * scenario.controller.force_limit
    obj, reach = scenario_object(scenario), scenario_reach(scenario)
    greedy, frontier = runs["greedy"], runs["frontier"]
    assert greedy[0]["coverage"] < 0.85
    assert frontier[0]["coverage"] >= greedy[0]["coverage"] + 0.1
    # A part the greedy never came near: reachable points 10 cm from its
    # every contact.
    far = unlearned_points(obj, reach, greedy[1], greedy[2], touch_radius=0.1)
    assert len(far) >= 20
    # The frontier strategy touched most of it.
    reached = unlearned_points(obj, reach, frontier[1], frontier[2])
    still = (np.linalg.norm(far[:, None] - reached[None], axis=2) < 1e-12).any(1)
    assert still.mean() <= 0.2, f"{still.sum()} of {len(far)} still untouched"


@pytest.mark.slow
def test_a_run_stops_once_it_has_touched_what_it_learned(tmp_path):
    # A 10 cm sphere (not shipped), the frontier strategy, a 4 m budget and
    # stop.covered_fraction 0.95. Measured (2026-12-24): it stops at 2.46 m,
    # with 99 % of the true surface within 5 cm of a contact.
    scenario = override_scenario(
        load_scenario("sphere_greedy"),
        [
            "object.radius=0.1",
            "strategy.kind=frontier",
            "stop.covered_fraction=0.95",
            "stop.max_travel=4.0",
        ],
    )
    record = run(scenario, tmp_path, progress=False)
    summary = record["summary"]
    assert summary["stop_reason"] == LEARNED_SURFACE_COVERED
    assert summary["travel_m"] < 3.5
    assert summary["coverage"] >= 0.95
    # What the robot judged by: its learned surface, touched within 5 cm.
    data = np.load(tmp_path / "data.npz")
    contacts = data["points"][data["targets"] == 0.0]
    V, F = load_mesh(tmp_path / "surface.obj")
    learned = SurfaceMesh(V, F)
    assert covered_fraction(learned, contacts, scenario.strategy.frontier_radius) > 0.9


@pytest.mark.slow
def test_the_final_surface_takes_the_length_scale_the_data_prefer(tmp_path):
    # The 10 cm sphere over 1.5 m with gp.refit_length_scales: the loop runs
    # at the paper's l = 0.2 m; the final surface is the GP's at the length
    # scale of the largest marginal likelihood, and U (8) the loop model's.
    # (On the cylinder robot's data the fit prefers 0.2 itself, so the grid
    # leaves it out here.)
    grid = [0.14, 0.1, 0.05]
    scenario = override_scenario(
        load_scenario("sphere_greedy"),
        ["object.radius=0.1", "stop.max_travel=1.5", f"gp.refit_length_scales={grid}"],
    )
    summary = run(scenario, tmp_path, progress=False)["summary"]
    data = np.load(tmp_path / "data.npz")
    P, y = data["points"], data["targets"]
    best, _ = fit_length_scale(P, y, grid, noise_std=0.3, prior_mean=1.0)
    assert summary["final_length_scale_m"] == best
    bounds = np.array([scenario.gp.workspace_lower, scenario.gp.workspace_upper])

    def surface(length_scale):
        gp = GPImplicitSurface(length_scale=length_scale, noise_std=0.3)
        gp.add(P, y)
        return extract_surface(gp, bounds, scenario.gp.surface_resolution)

    V, F = load_mesh(tmp_path / "surface.obj")
    fitted = surface(best)
    assert len(V) == len(fitted.vertices)
    np.testing.assert_allclose(
        np.sort(V, axis=0), np.sort(fitted.vertices, axis=0), atol=1e-6
    )
    assert summary["final_uncertainty"] == pytest.approx(
        uncertainty_measure(surface(scenario.gp.length_scale)), rel=1e-12
    )
    # `drake-tactile show` draws the same surface.
    assert len(shown_run(tmp_path).mesh.vertices) == len(V)
