"""apps/explore.py as a user runs it: a subprocess on a tiny travel budget."""

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parent.parent
EXPLORE = ROOT / "apps" / "explore.py"
MAX_TRAVEL = 0.3

pytestmark = pytest.mark.slow
SAMPLE_KEYS = {
    "time_s",
    "travel_m",
    "n_points",
    "uncertainty",
    "hausdorff_m",
    "p95_m",
    "mean_distance_m",
    "in_contact",
    "contact_force_n",
}
SUMMARY_KEYS = {
    "travel_m",
    "n_points",
    "final_uncertainty",
    "final_hausdorff_m",
    "max_contact_force_n",
    "force_limit_n",
    "contact_fraction",
    "wall_time_s",
    "realtime_factor",
}


def _python(*args: str, timeout: float = 120.0):
    """``python ARGS`` in the project root, as a user runs it."""
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1")
    env.pop("DRAKE_TACTILE_DEBUG", None)
    return subprocess.run(
        [sys.executable, *args],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=timeout,
    )


def _app(script: Path, *args: str, timeout: float = 120.0):
    return _python(str(script), *args, timeout=timeout)


def _explore(out: Path, *extra: str):
    proc = _app(
        EXPLORE,
        "--scenario",
        "box_greedy",
        "--out",
        str(out),
        "--max-travel",
        str(MAX_TRAVEL),
        "--no-meshcat",
        "--quiet",
        *extra,
    )
    assert proc.returncode == 0, proc.stderr
    return json.loads((out / "run.json").read_text())


@pytest.fixture(scope="module")
def first_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("explore_a")
    return out, _explore(out)


def test_run_json_has_the_documented_shape(first_run):
    out, record = first_run
    assert set(record) >= {"scenario", "samples", "summary"}
    scenario = record["scenario"]
    assert scenario["name"] == "box_greedy"
    assert scenario["stop"]["max_travel"] == MAX_TRAVEL
    samples = record["samples"]
    assert len(samples) > 5
    for s in samples:
        assert SAMPLE_KEYS <= set(s)
        assert isinstance(s["in_contact"], bool)
        assert s["contact_force_n"] >= 0.0
    times = np.array([s["time_s"] for s in samples])
    travel = np.array([s["travel_m"] for s in samples])
    assert np.all(np.diff(times) > 0) and np.all(np.diff(travel) >= 0)
    scored = [s for s in samples if s["uncertainty"] is not None]
    assert scored, "no sample carries the surface metrics"
    for s in scored:
        assert s["uncertainty"] > 0 and 0 < s["hausdorff_m"] < 1
        assert 0 <= s["mean_distance_m"] <= s["p95_m"] <= s["hausdorff_m"] + 1e-9

    summary = record["summary"]
    assert SUMMARY_KEYS <= set(summary)
    assert summary["travel_m"] >= MAX_TRAVEL
    assert summary["travel_m"] == pytest.approx(travel[-1])
    assert abs(summary["n_points"] - len(samples)) <= 1
    assert math.isfinite(summary["final_uncertainty"])
    assert summary["final_uncertainty"] > 0
    assert 0 < summary["final_hausdorff_m"] < 1
    assert summary["final_hausdorff_m"] == max(
        summary["final_estimate_to_truth_m"], summary["final_truth_to_estimate_m"]
    )
    assert summary["force_limit_n"] == scenario["controller"]["force_limit"]
    assert 0 < summary["max_contact_force_n"] < 5 * summary["force_limit_n"]
    assert 0 < summary["contact_fraction"] <= 1
    assert summary["wall_time_s"] > 0 and summary["realtime_factor"] > 0


def test_run_writes_surface_data_and_plots(first_run):
    out, record = first_run
    lines = (out / "surface.obj").read_text().splitlines()
    assert any(line.startswith("v ") for line in lines)
    assert any(line.startswith("f ") for line in lines)
    data = np.load(out / "data.npz")
    points, targets = data["points"], data["targets"]
    assert points.shape == (record["summary"]["n_points"], 3)
    assert targets.shape == (len(points),)
    assert set(np.unique(targets)) <= {0.0, 1.0} and np.any(targets == 0.0)
    for name in ("uncertainty.png", "hausdorff.png"):
        assert (out / name).read_bytes().startswith(b"\x89PNG")
    assert not (out / "meshcat.html").exists()


def test_same_seed_gives_identical_samples(first_run, tmp_path):
    _, record = first_run
    again = _explore(tmp_path / "b", "--seed", str(record["scenario"]["seed"]))
    assert again["scenario"] == record["scenario"]
    assert again["samples"] == record["samples"]
    for key in ("travel_m", "n_points", "final_uncertainty", "final_hausdorff_m"):
        assert again["summary"][key] == record["summary"][key]


def test_set_overrides_reach_the_run(tmp_path):
    """--set changes the scenario the run uses, and run.json records it."""
    record = _explore(
        tmp_path / "set",
        "--set",
        "controller.force_limit=2.5",
        "--set",
        "gp.noise_std=0.25",
    )
    assert record["scenario"]["controller"]["force_limit"] == 2.5
    assert record["scenario"]["gp"]["noise_std"] == 0.25
    assert record["summary"]["force_limit_n"] == 2.5
    # The rest of the file's settings are kept.
    assert record["scenario"]["controller"]["push_speed"] == 0.05


@pytest.mark.parametrize(
    "args, needle",
    [
        (["--scenario", "box_greedy", "--object", "teapot"], "teapot"),
        (["--scenario", "nope"], "nope"),
    ],
)
def test_bad_input_is_one_line_without_traceback(args, needle, tmp_path):
    proc = _app(EXPLORE, *args, "--out", str(tmp_path / "x"), "--no-meshcat", "--quiet")
    assert proc.returncode != 0
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    assert needle in lines[0] and "Traceback" not in proc.stderr


def test_apps_print_their_docstring_as_help():
    for script in ("explore.py", "compare.py"):
        proc = _app(ROOT / "apps" / script, "--help", timeout=60)
        assert proc.returncode == 0
        assert "Usage:" in proc.stdout and "--out" in proc.stdout


def test_demo_runs_the_pr2_bowl_flagship(tmp_path):
    """`make demo` runs `drake-tactile demo`: the PR2 salad-bowl exploration."""
    out = tmp_path / "demo"
    proc = _python(
        "-m",
        "drake_tactile.cli",
        "demo",
        "--no-meshcat",
        "--quiet",
        "--sim-time",
        "4",
        "--out",
        str(out),
        timeout=180,
    )
    assert proc.returncode == 0, proc.stderr
    record = json.loads((out / "run.json").read_text())
    assert record["scenario"]["name"] == "pr2_bowl_greedy"
    assert record["scenario"]["robot"]["kind"] == "pr2"
    assert record["summary"]["stop_reason"] == "time budget"
    assert str(out.resolve()) in proc.stdout
