"""Scenario loading: shipped files, overrides, and clear errors."""

import dataclasses as dc
import subprocess
import sys
from pathlib import Path

import pytest

from drake_tactile.scenario import (
    SCENARIO_DIR,
    ScenarioError,
    load_scenario,
    override_scenario,
    scenario_names,
)

ROOT = Path(__file__).resolve().parent.parent


def test_every_shipped_scenario_loads():
    names = scenario_names()
    assert {"box_greedy", "box_global"} <= set(names)
    for name in names:
        scenario = load_scenario(name)
        assert scenario.name == name
        assert scenario.base_dir == str(SCENARIO_DIR)


def test_load_by_path_and_by_string(tmp_path):
    path = tmp_path / "mine.yaml"
    path.write_text("name: mine\nstrategy: {kind: global}\n")
    assert load_scenario(path).strategy.kind == "global"
    assert load_scenario("name: inline\nseed: 7").seed == 7


@pytest.mark.parametrize(
    "text, fragment",
    [
        ("name: x\nstrategy: {kind: sideways}", "unknown strategy 'sideways'"),
        ("name: x\nstrategy: {wiggle: 1}", "wiggle"),
        ("name: x\ngp: {length_scale: -1}", "gp.length_scale"),
        ("name: x\nrobot: {approach_direction: [0, 0, 0]}", "approach_direction"),
        ("name: x\nstrategy: {acquisition: normal_finding}", "desired_normals"),
        (
            "name: x\nrobot: {min_tip_height: 0.58, max_tip_height: 0.59}",
            "max_tip_height",
        ),
    ],
)
def test_bad_scenarios_raise_one_line_errors(text, fragment):
    with pytest.raises(ScenarioError) as info:
        load_scenario(text)
    assert fragment in str(info.value)
    assert "\n" not in str(info.value)


@pytest.mark.parametrize(
    "text, fragment",
    [
        ("name: x\ncontroller: 3", "plain value 3"),
        ("name: x\nseed: abc", "abc"),
        ("name: x\nstrategy: {desired_normals: 3}", "not iterable"),
    ],
)
def test_wrongly_typed_sections_raise_scenario_errors(text, fragment):
    """Shapes pydrake's loader rejects with AssertionError / TypeError."""
    with pytest.raises(ScenarioError, match="bad scenario") as info:
        load_scenario(text)
    assert fragment in str(info.value) and "\n" not in str(info.value)


def test_override_merges_dotted_keys_into_a_copy():
    base = load_scenario("pr2_bowl_normal_finding")
    changed = override_scenario(
        base,
        [
            "controller.compliance=0.5",
            "strategy.desired_normals=[[0, 1, 0]]",
            "robot.max_tip_height=null",
            "stop.max_travel=1.5",
        ],
    )
    assert changed.controller.compliance == 0.5
    assert changed.strategy.desired_normals == [[0.0, 1.0, 0.0]]
    assert changed.robot.max_tip_height is None
    assert changed.stop.max_travel == 1.5
    # Everything else, in the same sections too, is the file's.
    assert changed.controller.max_step == base.controller.max_step == 0.02
    assert changed.robot.min_tip_height == base.robot.min_tip_height
    assert changed.strategy.z_limit == base.strategy.z_limit
    assert changed.object == base.object
    # The input is not modified.
    assert base.controller.compliance == 0.8
    assert base.robot.max_tip_height == 0.615


@pytest.mark.parametrize(
    "assignment, fragment",
    [
        ("controller.complance=1", "complance"),
        ("controller.compliance=abc", "abc"),
        ("controller.compliance=[1", "bad YAML value"),
        ("controller=3", "plain value 3"),
        ("controller", "KEY=VALUE"),
        ("=3", "KEY=VALUE"),
        ("controller..compliance=1", "KEY=VALUE"),
        ("gp.length_scale=-1", "gp.length_scale"),
        ("strategy.kind=zigzag", "unknown strategy"),
        ("strategy.horizon=0", "strategy.horizon must be a positive"),
        ("strategy.frontier_radius=-0.05", "strategy.frontier_radius must be"),
        ("strategy.frontier_patience=0", "strategy.frontier_patience must be"),
        ("gp.refit_length_scales=[0.1, -0.2]", "gp.refit_length_scales must be"),
        ("gp.touched_part_radius=-0.05", "gp.touched_part_radius must be"),
        ("stop.covered_fraction=1.5", "stop.covered_fraction must be in (0, 1]"),
        ("controller.compliance_mode=cart", "unknown controller.compliance_mode"),
        ("gp.tip_free_space_target=0", "gp.tip_free_space_target"),
        ("gp.tip_free_space_target=1.5", "gp.tip_free_space_target"),
        (
            "controller.measured_normal_source=torque",
            "unknown controller.measured_normal_source",
        ),
    ],
)
def test_bad_overrides_raise_one_line_errors(assignment, fragment):
    with pytest.raises(ScenarioError) as info:
        override_scenario(load_scenario("box_greedy"), [assignment])
    assert fragment in str(info.value)
    assert "\n" not in str(info.value)


def test_unknown_name_lists_shipped_scenarios():
    with pytest.raises(ScenarioError, match="box_greedy"):
        load_scenario("no_such_scenario")


def _cli(*args):
    return subprocess.run(
        [sys.executable, "-m", "drake_tactile.cli", *args],
        capture_output=True,
        text=True,
        cwd=ROOT,
        timeout=120,
    )


@pytest.mark.parametrize(
    "args, fragment",
    [
        (["explore", "--scenario", "nope", "--no-meshcat"], "unknown scenario"),
        (
            ["explore", "--scenario", "box_greedy", "--object", "teapot"],
            "unknown object",
        ),
        (
            ["explore", "--scenario", "box_greedy", "--object", "missing.obj"],
            "mesh file not found",
        ),
        (
            ["explore", "--scenario", "box_greedy", "--set", "gp.lenght_scale=1"],
            "lenght_scale",
        ),
        (
            ["explore", "--scenario", "box_greedy", "--set", "controller=3"],
            "plain value 3",
        ),
    ],
)
def test_cli_bad_input_is_one_line_and_nonzero(args, fragment, tmp_path):
    result = _cli(*args, "--out", str(tmp_path))
    assert result.returncode == 2
    assert fragment in result.stderr
    assert "Traceback" not in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1


def test_cli_unknown_strategy_is_rejected(tmp_path):
    result = _cli("explore", "--scenario", "box_greedy", "--strategy", "zigzag")
    assert result.returncode != 0
    assert "invalid choice: 'zigzag'" in result.stderr
    assert "Traceback" not in result.stderr


def test_no_model_refers_to_drake_models():
    """Nothing may download at run time: no package://drake_models anywhere."""
    offenders = []
    for folder in ("models", "scenarios", "drake_tactile", "apps"):
        for path in (ROOT / folder).rglob("*"):
            if path.is_file() and path.suffix in {
                ".sdf",
                ".urdf",
                ".xml",
                ".yaml",
                ".py",
                ".obj",
                ".dmd",
            }:
                if "package://drake_models" in path.read_text(errors="ignore"):
                    offenders.append(str(path.relative_to(ROOT)))
    assert offenders == []


def test_the_pr2s_object_agnostic_scenarios_share_one_parameter_set():
    """Issue 12 asks for one set of parameters per robot: the PR2's
    scenarios for objects it has not seen (the greedy flagship and the pot's
    normal finding) differ only in the object, the strategy and the budget,
    not in what the robot, its sensor, its controller or its GP do."""
    greedy = load_scenario("pr2_bowl_greedy")
    pot = load_scenario("pr2_pot_normal_finding")
    for section in ("robot", "sensor", "controller", "gp"):
        assert dc.asdict(getattr(greedy, section)) == dc.asdict(
            getattr(pot, section)
        ), section
    assert greedy.object != pot.object
