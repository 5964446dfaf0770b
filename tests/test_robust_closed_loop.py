"""Each robot in closed loop on a case no scenario ships, 1.5 m of travel.

- The cylinder robot: an ellipsoid placed, turned and scaled as
  sweeps/robust_cylinder.yaml draws it (case ellipsoid_greedy_s2: offset
  (-0.4, 1.4, 2.4) cm, yaw 6.24 rad, scale 1.15).
- The PR2 with its shipped, object-agnostic set (pr2_bowl_greedy: start,
  height limits and extraction box from the table and the arm's reach; the
  height wall, the lost-contact normal, sliding along the limits, the tip
  centres beside the contacts, the 7 cm/s push, limit-force gain 50 and
  the normal hold) in
  sweeps/robust_pr2.yaml: a salad bowl 27.6 x 8.2 cm (bowl 2 of the sweep
  scaled 0.92), moved and turned (case salad_bowl2_greedy_s2).
"""

import numpy as np
import pytest

from drake_tactile.coverage import unlearned_points
from drake_tactile.run import run, scenario_reach
from drake_tactile.scenario import load_scenario, override_scenario, scenario_object
from drake_tactile.sweep import expand_cases, load_sweep_spec


def run_sweep_case(sweep: str, case_id: str, out, travel: float = 1.5, overrides=()):
    """One case of a shipped sweep, as the sweep draws it, cut to ``travel``
    (and with ``overrides``).

    Returns the scenario, the run's summary and its U samples."""
    spec, base = load_sweep_spec(sweep)
    case = next(c for c in expand_cases(spec, base) if c.case_id == case_id)
    assert case.scale != 1.0 and case.yaw != 0.0  # not a shipped object
    scenario = override_scenario(
        load_scenario(case.scenario_yaml), [f"stop.max_travel={travel}", *overrides]
    )
    record = run(scenario, out, progress=False)
    u = [s["uncertainty"] for s in record["samples"] if s["uncertainty"] is not None]
    return scenario, record["summary"], u


@pytest.mark.slow
def test_cylinder_robot_on_an_unseen_placement_and_size(tmp_path):
    scenario, summary, u = run_sweep_case(
        "robust_cylinder", "ellipsoid_greedy_s2", tmp_path
    )
    limit = scenario.controller.force_limit
    # Measured (2026-12-16): contact 100 %, largest force 3.05 N, U 2.83 -> 1.31.
    assert summary["contact_fraction"] >= 0.9
    assert summary["max_contact_force_n"] <= 1.5 * limit
    assert summary["final_uncertainty"] < 0.6 * u[0]
    assert summary["travel_m"] >= 1.5


@pytest.mark.slow
def test_pr2_on_an_unseen_bowl_with_nothing_taken_from_it(tmp_path):
    scenario, summary, u = run_sweep_case(
        "robust_pr2", "salad_bowl2_greedy_s2", tmp_path
    )
    assert scenario.controller.height_wall_stiffness > 0
    limit = scenario.controller.force_limit
    # Measured (2026-12-16, c314d45, an Intel machine): contact 94 %,
    # largest force 3.64 N, U 2.89 -> 0.143, 41 s simulated. Measured
    # (2026-12-20, 002757f, with the levelled push, an AMD machine): contact
    # 91.9 %, 4.10 N, U 2.89 -> 0.967, 51 s simulated; without the levelled
    # push on that machine U was 1.10 at 1.5 m. The same code runs
    # differently on the two CPUs (docs/results.md), and U on a bowl falls
    # in steps as sheets of the extrapolated surface vanish. Measured
    # (2026-12-21, ac5bcb3, the AMD machine, with the tip centres beside
    # the contacts, which keep those sheets away): contact 93.9 %, 3.53 N,
    # U 2.99 -> 0.086, 41 s simulated; so the bound is the sweep's 5x.
    # Measured (2026-12-22, the AMD machine, the push at 7 cm/s and the
    # limit-force gain 50): contact 97.0 %, 3.64 N, U 2.87 -> 0.075, 40 s
    # simulated. With the normal hold as well (same day): contact 98.6 %,
    # 3.15 N, U 2.93 -> 0.321, 45 s simulated.
    assert scenario.gp.tip_free_space_in_contact
    assert summary["contact_fraction"] >= 0.9
    assert summary["max_contact_force_n"] <= 1.5 * limit
    assert summary["final_uncertainty"] < 0.2 * u[0]
    assert summary["travel_m"] >= 1.5


@pytest.mark.slow
def test_the_frontier_strategy_reaches_what_the_greedy_left_untouched(tmp_path):
    # robust_cylinder's cylinder_greedy_s2 (scale 0.93, turned 1.6 rad), cut
    # to 4.5 m. Measured (2026-12-24): the greedy (28) covers 78 % and
    # leaves a part of the cylinder no contact came within 10 cm of; the
    # frontier strategy, the same until it re-treads (about 3.5 m), 92 %.
    runs = {}
    for kind in ("greedy", "frontier"):
        out = tmp_path / kind
        scenario, summary, _ = run_sweep_case(
            "robust_cylinder",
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
