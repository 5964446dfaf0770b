"""`drake-tactile diagram`: the system diagram with its rates, as a user
draws it."""

import shutil
import subprocess
import sys

import pytest

CLI = [sys.executable, "-m", "drake_tactile.cli"]


def _diagram(tmp_path, scenario, name):
    out = tmp_path / name
    result = subprocess.run(
        [*CLI, "diagram", "--scenario", scenario, "--out", str(out)],
        capture_output=True,
        text=True,
    )
    assert result.returncode == 0, result.stderr
    return out, result


@pytest.mark.parametrize(
    "scenario, rates",
    [
        ("box_greedy", ["5 Hz, surface every 2 s", "100 Hz", "1 kHz"]),
        ("box_global", ["5 Hz, replans every 1 s"]),
        ("pr2_bowl_greedy", ["100 Hz", "1 kHz"]),
    ],
)
def test_dot_file_labels_every_system_with_its_rate(tmp_path, scenario, rates):
    out, result = _diagram(tmp_path, scenario, "diagram.svg")
    dot = out.with_suffix(".dot").read_text()
    for name in (
        "plant",
        "tactile_sensor",
        "gp_estimator",
        "strategy",
        "task_space_controller",
        "joint_controller",
        "monitor",
    ):
        assert f"name={name}<BR/><I>" in dot, name
    for rate in rates:
        assert rate in dot
    if scenario.startswith("pr2"):
        assert "counterbalance" in dot


def test_svg_is_rendered_when_graphviz_is_there(tmp_path):
    out, result = _diagram(tmp_path, "box_greedy", "diagram.svg")
    if shutil.which("dot") is None:
        assert "dot -Tsvg" in result.stdout  # says how to render it
        pytest.skip("Graphviz's dot is not installed (apt install graphviz)")
    svg = out.read_text()
    assert svg.lstrip().startswith("<?xml") and "<svg" in svg
    assert "gp_estimator" in svg and "5 Hz" in svg


def test_bad_output_suffix_is_refused(tmp_path):
    result = subprocess.run(
        [*CLI, "diagram", "--scenario", "box_greedy", "--out", str(tmp_path / "d.txt")],
        capture_output=True,
        text=True,
    )
    assert result.returncode == 2 and "must end in" in result.stderr
