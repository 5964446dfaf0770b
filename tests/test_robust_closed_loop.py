"""Each robot in closed loop on a case no scenario ships, 1.5 m of travel.

- The cylinder robot: an ellipsoid placed, turned and scaled as
  sweeps/robust_cylinder_paper.yaml draws it (case ellipsoid_greedy_s2: offset
  (-0.4, 1.4, 2.4) cm, yaw 6.24 rad, scale 1.15).
- The PR2 with its shipped, object-agnostic set (pr2_bowl_greedy: start,
  height limits and extraction box from the table and the arm's reach; the
  height wall, the lost-contact normal, sliding along the limits, the tip
  centres beside the contacts, the 7 cm/s push, limit-force gain 50 and
  the normal hold) in
  sweeps/robust_pr2.yaml: a salad bowl 27.6 x 8.2 cm (bowl 2 of the sweep
  scaled 0.92), moved and turned (case salad_bowl2_greedy_s2).
"""

import pytest
from sweep_cases import run_sweep_case


@pytest.mark.slow
def test_cylinder_robot_on_an_unseen_placement_and_size(tmp_path):
    scenario, summary, u = run_sweep_case(
        "robust_cylinder_paper", "ellipsoid_greedy_s2", tmp_path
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
