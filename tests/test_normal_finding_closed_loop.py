"""Normal finding (30) in the closed loop: the cylinder robot on a sphere.

The shipped ``sphere_normal_finding`` scenario runs as `drake-tactile explore`
runs it (``run.run``): the tip meets the sphere, then slides to each desired
normal in turn, and the run ends when the last one is found.
"""

import pytest

from drake_tactile.run import run
from drake_tactile.scenario import load_scenario

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def record(tmp_path_factory):
    scenario = load_scenario("sphere_normal_finding")
    return run(scenario, tmp_path_factory.mktemp("nf"), progress=False)


def test_both_normals_are_found_and_the_run_ends(record):
    summary = record["summary"]
    assert summary["stop_reason"] == "all normals found"
    goals = summary["normal_goals"]
    assert [g["found"] for g in goals] == [True, True]
    # Goals are declared in order, the last one at the end of the run.
    assert goals[0]["found_time_s"] < goals[1]["found_time_s"]
    assert goals[1]["found_time_s"] == pytest.approx(summary["sim_time_s"])
    assert summary["contact_fraction"] > 0.9


def test_goals_are_reached_along_short_paths_with_the_estimated_normal(record):
    for goal in record["summary"]["normal_goals"]:
        # converged_value = cos(10 deg): the GP normal is within 10 deg of n_d.
        assert goal["estimated_angle_deg"] <= 10.0 + 1e-6
        # The greedy path is a small multiple of the true shortest path
        # (measured: 0.20 vs 0.09 m and 0.37 vs 0.23 m), not a tour round
        # the sphere (0.94 m).
        assert goal["travel_m"] < 3.0 * goal["shortest_path_m"]
        # The young GP's normal leads the true one (measured 24 and 20 deg):
        # the learned surface curves faster than the sphere near the data.
        assert goal["angle_error_deg"] < 35.0
