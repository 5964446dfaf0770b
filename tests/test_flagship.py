"""The flagship, ``pr2_bowl_greedy`` exactly as shipped, on its own bowl:
its first 40 s of simulated time, with the bounds that run shows.

Measured (2026-12-23): 1.32 m of travel, 387 points, contact in 96 % of
the samples after the first touch (at 1.15 s), largest force 3.15 N, U
2.91 -> 0.265, coverage 92 %. Each bound fails when one of the shipped
settings the PR2's robustness rests on is undone (the same 40 s):

- no normal hold (``controller.normal_hold_weight=0``): coverage 79 %,
  U 0.94, 3.86 N;
- the old contact push of 5 cm/s (``controller.push_speed=0.05``):
  contact 72 %;
- the old limit-force gain 40: U 0.37.
"""

import pytest

from drake_tactile.run import run
from drake_tactile.scenario import load_scenario

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def summary(tmp_path_factory):
    scenario = load_scenario("pr2_bowl_greedy")
    scenario.stop.max_sim_time = 40.0
    return run(scenario, tmp_path_factory.mktemp("flagship"), progress=False)["summary"]


def test_the_flagship_touches_early_and_keeps_contact(summary):
    assert summary["first_contact_time_s"] < 2.0
    assert summary["contact_fraction"] >= 0.93
    assert summary["max_contact_force_n"] <= 3.5  # limit 3 N; 1.5x is 4.5 N


def test_the_flagship_goes_round_its_bowl_and_learns_it(summary):
    assert summary["travel_m"] >= 1.2
    assert summary["coverage"] >= 0.9
    assert summary["final_uncertainty"] < 0.3
    assert summary["reachable_fraction"] > 0.3  # the outer wall above z_limit
