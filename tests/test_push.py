"""The push after normal finding (scenario.push), run as a user runs it."""

import json

import numpy as np
import pytest
from meshcat_html import static_html_paths

from drake_tactile.control.push_force import advance_push_reference, push_force
from drake_tactile.push import push_direction, rotation_angle_deg
from drake_tactile.run import run
from drake_tactile.scenario import ScenarioError, load_scenario, override_scenario
from drake_tactile.sweep.criteria import (
    MAX_FORCE_RATIO,
    MAX_PUSH_DIRECTION_DEG,
    MAX_PUSH_DISTANCE_ERROR,
    MAX_PUSH_ROTATION_DEG,
    _push_figures,
)


def test_the_push_spring_is_clipped_and_its_reference_cannot_run_away():
    assert push_force(0.03, 0.01, 500.0, 15.0) == pytest.approx(10.0)
    assert push_force(0.10, 0.0, 500.0, 15.0) == 15.0
    assert push_force(0.0, 0.01, 500.0, 15.0) == 0.0  # never pulls
    ref = 0.0
    for _ in range(1000):  # a blocked push: the tip stays at 0 for 1 s
        ref = advance_push_reference(
            ref, 0.0, speed=0.05, dt=1e-3, stiffness=500.0, limit=15.0
        )
    assert ref == pytest.approx(15.0 / 500.0)
    free = advance_push_reference(
        0.01, 0.01, speed=0.05, dt=1e-3, stiffness=500.0, limit=15.0
    )
    assert free == pytest.approx(0.01 + 0.05e-3)


def test_direction_and_rotation_helpers():
    np.testing.assert_allclose(push_direction([0, -2, 0]), [0, 1, 0])
    assert rotation_angle_deg([0, 0, 0.1], [0, 0, 0.1 + np.radians(7)]) == (
        pytest.approx(7.0)
    )


@pytest.mark.slow
def test_a_push_no_scenario_ships_moves_the_object_as_commanded(tmp_path):
    # The cylinder robot on a smaller, lighter cylinder off the nominal spot,
    # a goal 45 deg round the other way and a longer push.
    scenario = override_scenario(
        load_scenario("cylinder_floor_push"),
        [
            "object.radius=0.1",
            "object.position=[0.02, -0.01, 0.1]",
            "object.mass=1.5",
            "object.friction=0.4",
            "strategy.desired_normals=[[1.0, -1.0, 0.0]]",
            "push.distance=0.08",
        ],
    )
    summary = run(scenario, tmp_path, progress=False)["summary"]
    push = summary["push"]
    assert summary["stop_reason"] == "push: distance reached"
    assert push["contact_held"]
    np.testing.assert_allclose(push["direction"], np.array([-1, 1, 0]) / np.sqrt(2))
    assert abs(push["object_along_push_m"] - 0.08) <= MAX_PUSH_DISTANCE_ERROR * 0.08
    assert push["direction_error_deg"] <= MAX_PUSH_DIRECTION_DEG
    assert push["object_rotation_deg"] < MAX_PUSH_ROTATION_DEG
    # The cylinder needs 5.9 N to slide: more than the exploration's 2 N.
    assert 1.5 * 0.4 * 9.81 * 0.9 < push["max_force_n"]
    assert push["max_force_n"] <= MAX_FORCE_RATIO * push["force_limit_n"]
    assert _push_figures(push)["pass_push"]
    # The exploration before it left the object where it was.
    assert summary["object_motion"]["max_displacement_m"] < 0.005


def test_a_push_that_moves_nothing_fails_the_criterion():
    push = {
        "end_reason": "time budget",
        "commanded_distance_m": 0.05,
        "force_limit_n": 15.0,
        "max_force_n": 14.0,
        "contact_held": True,
        "object_along_push_m": 0.001,
        "direction_error_deg": 3.0,
        "object_rotation_deg": 0.5,
    }
    assert not _push_figures(push)["pass_push"]
    assert _push_figures({**push, "object_along_push_m": 0.045})["pass_push"]
    assert not _push_figures({**push, "object_along_push_m": None})["pass_push"]


def test_push_needs_normal_finding_and_positive_values():
    with pytest.raises(ScenarioError) as info:
        override_scenario(load_scenario("box_greedy"), ["push.distance=0.05"])
    assert "normal_finding" in str(info.value)
    with pytest.raises(ScenarioError) as info:
        override_scenario(
            load_scenario("pr2_pot_push"),
            ["object.free=false", "object.mass=null"],
        )
    assert "push.distance needs object.free: true" in str(info.value)
    with pytest.raises(ScenarioError) as info:
        override_scenario(load_scenario("pr2_pot_push"), ["push.force_limit=0"])
    assert "push.force_limit must be a positive number" in str(info.value)


def test_shipped_push_scenarios_name_a_push():
    for name in ("pr2_pot_push", "cylinder_floor_push"):
        s = load_scenario(name)
        assert s.push.on() and s.object.free


@pytest.mark.slow
def test_meshcat_shows_the_push_and_its_recording_replays_it(tmp_path):
    from pydrake.geometry import Meshcat

    meshcat = Meshcat()
    run(load_scenario("cylinder_floor_push"), tmp_path, meshcat=meshcat, progress=False)
    for name in ("direction", "goal_normal", "object_start"):
        assert meshcat.HasPath(f"/drake/push/{name}"), name
    html = (tmp_path / "meshcat.html").read_text()
    commands = static_html_paths(html)
    for name in ("direction", "goal_normal", "object_start"):
        assert f"/drake/push/{name}".encode() in commands, name
    # Hidden until the push begins, in the recording's animation.
    assert b"visible" in commands


def test_a_case_that_never_reached_its_push_fails_it(tmp_path):
    from drake_tactile.sweep.criteria import case_row

    (tmp_path / "case.json").write_text(json.dumps({"status": "done"}))
    summary = {
        "stop_reason": "travel budget",
        "travel_m": 3.0,
        "n_points": 100,
        "contact_fraction": 0.95,
        "max_contact_force_n": 3.1,
        "force_limit_n": 3.0,
        "coverage": 0.5,
    }
    record = {
        "scenario": {"push": {"distance": 0.05}},
        "samples": [],
        "summary": summary,
    }
    (tmp_path / "run.json").write_text(json.dumps(record))
    case = {
        "case_id": "c",
        "group": "g",
        "object_label": "pot",
        "strategy": "greedy",
        "seed": 0,
        "overrides": [],
        "offset": [0, 0, 0],
        "yaw": 0.0,
        "scale": 1.0,
    }
    row = case_row(case, tmp_path)
    assert row["pass_push"] is False
    assert row["push_end"] == "no push (travel budget)"
    record["scenario"]["push"]["distance"] = 0.0
    (tmp_path / "run.json").write_text(json.dumps(record))
    assert "pass_push" not in case_row(case, tmp_path)
