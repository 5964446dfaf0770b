"""Bad input: a one-line error and exit status 2 from the CLI, before any
output folder is written (a ValueError from the API)."""

import subprocess
import sys

import numpy as np
import pytest

from drake_tactile.cli import main
from drake_tactile.gpis import GPImplicitSurface
from drake_tactile.scenario import (
    ObjectConfig,
    ScenarioError,
    load_scenario,
    override_scenario,
    validate_scenario,
)

BOX_OBJ = """v -0.1 -0.1 -0.1
v 0.1 -0.1 -0.1
v 0.1 0.1 -0.1
v -0.1 0.1 -0.1
v -0.1 -0.1 0.1
v 0.1 -0.1 0.1
v 0.1 0.1 0.1
v -0.1 0.1 0.1
f 1 3 2
f 1 4 3
f 5 6 7
f 5 7 8
f 1 2 6
f 1 6 5
f 3 4 8
f 3 8 7
f 2 3 7
f 2 7 6
f 1 5 8
f 1 8 4
"""


def _explore(tmp_path, capsys, *args):
    out = tmp_path / "out"
    code = main(["explore", "--no-meshcat", "--quiet", "--out", str(out), *args])
    err = capsys.readouterr().err.strip()
    return code, err, out


def _assert_refused(code, err, out, fragment):
    assert code == 2
    assert err.startswith("drake-tactile: error:") and "\n" not in err
    assert fragment in err, err
    assert not out.exists()


def test_malformed_yaml_file_is_one_line_and_status_2(tmp_path):
    path = tmp_path / "bad.yaml"
    path.write_text("not: [valid\n")
    result = subprocess.run(
        [
            sys.executable,
            "-m",
            "drake_tactile.cli",
            "explore",
            "--scenario",
            str(path),
            "--no-meshcat",
            "--out",
            str(tmp_path / "out"),
        ],
        capture_output=True,
        text=True,
    )
    assert result.returncode == 2
    assert result.stderr.count("\n") == 1 and "Traceback" not in result.stderr
    assert "malformed YAML" in result.stderr
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize(
    "assignment, fragment",
    [
        ("controller.no_such_gain=1", "no_such_gain"),  # unknown key
        ("gp.length_scale=abc", "length_scale"),  # wrong type
        ("gp.length_scale=-0.2", "gp.length_scale must be a positive number"),
        ("gp.noise_std=0", "gp.noise_std must be a positive number"),
        ("controller.force_limit=0", "controller.force_limit must be a positive"),
        ("gp.workspace_lower=[0.5, -0.45, -0.3]", "workspace_lower must be below"),
        ("strategy.kind=sideways", "unknown strategy 'sideways'"),
        ("strategy.replan_period=0", "strategy.replan_period must be a positive"),
        ("object.size=[-0.1, 0.2, 0.2]", "bad object: box size"),
        ("object.position=[2.0, 0.0, 0.0]", "lies outside the workspace"),
        ("robot.initial_tip_position=[0.0, 0.0, 0.0]", "lies inside the object"),
        ("faults.dropout_fraction=1.5", "faults.dropout_fraction must be in [0, 1]"),
        ("faults.force_noise_std=-0.1", "faults.force_noise_std must be a number"),
        ("faults.push_duration=0", "faults.push_duration must be a positive"),
        ("faults.nudge_offset=[0.02, 0.0]", "faults.nudge_offset"),
        ("sensor.hold_missing_time=-0.01", "sensor.hold_missing_time must be a"),
        ("plant.contact_model=soft", "unknown plant.contact_model 'soft'"),
        ("plant.object_contact_triangles=0.5", "object_contact_triangles"),
    ],
)
def test_bad_values_are_refused_before_any_output(
    tmp_path, capsys, assignment, fragment
):
    code, err, out = _explore(
        tmp_path, capsys, "--scenario", "box_greedy", "--set", assignment
    )
    _assert_refused(code, err, out, fragment)


@pytest.mark.parametrize(
    "scenario, assignment, fragment",
    [
        (
            "pr2_bowl_greedy",
            "controller.implicit_joint_damping=true",
            "implicit_joint_damping is available for the",
        ),
        (
            "box_greedy",
            "controller.implicit_damping_joints=elbow",
            "unknown controller.implicit_damping_joints 'elbow'",
        ),
        (
            "sphere_normal_finding",
            "strategy.desired_normals=[[0, 0, 0]]",
            "a desired normal must be nonzero",
        ),
        ("pr2_pot_push", "push.speed=-1", "push.speed must be a positive"),
        (
            "pr2_bowl_greedy",
            "plant.contact_model=point",
            "plant.contact_model point: the salad_bowl is not convex",
        ),
        (
            "sphere_normal_finding",
            "strategy.kind=frontier",
            "strategy.kind frontier explores for coverage: it needs acquisition",
        ),
    ],
)
def test_values_wrong_for_the_scenario_are_refused(
    tmp_path, capsys, scenario, assignment, fragment
):
    code, err, out = _explore(
        tmp_path, capsys, "--scenario", scenario, "--set", assignment
    )
    _assert_refused(code, err, out, fragment)


def test_unknown_object_is_refused(tmp_path, capsys):
    code, err, out = _explore(
        tmp_path, capsys, "--scenario", "box_greedy", "--object", "teapot"
    )
    _assert_refused(code, err, out, "unknown object 'teapot'")


@pytest.mark.parametrize(
    "content, fragment",
    [
        (None, "not found"),
        ("", "object.obj: the file is empty"),
        # One face missing: not watertight.
        ("\n".join(BOX_OBJ.splitlines()[:-1]) + "\n", "watertight"),
        # Every face reversed: inside-out.
        (
            "".join(
                f"f {' '.join(line.split()[:0:-1])}\n"
                if line[0] == "f"
                else line + "\n"
                for line in BOX_OBJ.splitlines()
            ),
            "inside-out",
        ),
    ],
)
def test_bad_mesh_files_are_refused(tmp_path, capsys, content, fragment):
    path = tmp_path / "object.obj"
    if content is not None:
        path.write_text(content)
    code, err, out = _explore(
        tmp_path, capsys, "--scenario", "box_greedy", "--object", str(path)
    )
    assert code == 2 and "\n" not in err and not out.exists()
    assert fragment in err, err


def test_a_good_mesh_file_passes_the_same_checks(tmp_path):
    path = tmp_path / "object.obj"
    path.write_text(BOX_OBJ)
    scenario = load_scenario("box_greedy")
    scenario.object = ObjectConfig(shape="mesh", path=str(path))
    validate_scenario(scenario)  # no error
    scenario.robot.initial_tip_position = [0.05, 0.05, 0.05]
    with pytest.raises(ScenarioError, match="inside the object"):
        validate_scenario(scenario)


def test_bad_sweep_object_is_refused_before_anything_runs(tmp_path, capsys):
    spec = tmp_path / "spec.yaml"
    spec.write_text("objects: [{shape: sphere, radius: -0.1}]\nstrategies: [random]\n")
    out = tmp_path / "sweep"
    code = main(["sweep", str(spec), "--out", str(out)])
    err = capsys.readouterr().err.strip()
    _assert_refused(code, err, out, "sphere radius")


@pytest.mark.parametrize("bad", [np.nan, np.inf])
def test_gp_refuses_non_finite_data(bad):
    gp = GPImplicitSurface(length_scale=0.2, noise_std=0.3)
    with pytest.raises(ValueError, match="NaN or inf"):
        gp.add(np.array([[0.0, bad, 0.0]]), np.array([0.0]))
    with pytest.raises(ValueError, match="NaN or inf"):
        gp.add(np.array([[0.0, 0.0, 0.0]]), np.array([bad]))
    assert gp.num_points == 0


def test_api_raises_value_error():
    with pytest.raises(ValueError):
        override_scenario(load_scenario("box_greedy"), ["gp.noise_std=0"])
    assert issubclass(ScenarioError, ValueError)
