"""Normal finding (30) in the closed loop: the cylinder robot on a sphere,
the PR2 on a pot standing on the table.

The shipped ``sphere_normal_finding`` and ``pr2_pot_normal_finding``
scenarios run as `drake-tactile explore` runs them (``run.run``): the tip
meets the object, then slides to each desired normal in turn, and the run
ends when the last one is found.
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


def test_goals_are_reached_along_short_paths_with_the_true_normal(record):
    """Declared on the measured normal (normal_feedback: contact), each goal
    has the true normal within 10 deg of n_d, reached along a path within
    2x the shortest on the sphere (issue 12's criterion). With the GP's
    normal (the paper's, "gp") the true normal was 13-28 deg off in the
    sweep of this set-up, and the path 1.9-7x the shortest."""
    for goal in record["summary"]["normal_goals"]:
        # converged_value = cos(10 deg): the measured normal within 10 deg.
        assert goal["estimated_angle_deg"] <= 10.0 + 1e-6
        assert goal["angle_error_deg"] < 10.0
        assert goal["travel_m"] < 2.0 * goal["shortest_path_m"]


@pytest.fixture(scope="module")
def pr2_record(tmp_path_factory):
    scenario = load_scenario("pr2_pot_normal_finding")
    return run(scenario, tmp_path_factory.mktemp("pr2_nf"), progress=False)


def test_pr2_finds_both_normals_on_the_pot_where_the_true_normal_has_them(
    pr2_record,
):
    """The PR2 with nothing taken from the pot: each goal is declared on the
    measured normal, so the true normal there is within 10 deg of n_d, and
    the ball got there along a path within 2x the shortest on the pot (issue
    12's normal-finding criterion), with the force bounded."""
    summary = pr2_record["summary"]
    assert summary["stop_reason"] == "all normals found"
    goals = summary["normal_goals"]
    assert [g["found"] for g in goals] == [True, True]
    for goal in goals:
        assert goal["angle_error_deg"] < 10.0
        assert goal["travel_m"] < 2.0 * goal["shortest_path_m"]
    assert summary["contact_fraction"] > 0.9
    assert summary["max_contact_force_n"] <= 1.5 * 3.0
