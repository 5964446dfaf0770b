"""`drake-tactile show DIR`: a finished run in Meshcat again, without
re-simulating."""

import http.client
import json
import shutil
import subprocess
import sys

import numpy as np
import pytest
from pydrake.geometry import Meshcat

from drake_tactile.geometry import load_mesh
from drake_tactile.run import run
from drake_tactile.scenario import load_scenario
from drake_tactile.show import PREFIX, show, shown_run

RUN_MESHCAT = {}


@pytest.fixture(scope="module")
def finished_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("show") / "run"
    scenario = load_scenario("sphere_greedy")
    scenario.stop.max_travel = 0.3
    RUN_MESHCAT["meshcat"] = Meshcat()
    run(scenario, out, meshcat=RUN_MESHCAT["meshcat"], progress=False)
    return out


@pytest.mark.slow
def test_the_run_leaves_the_unlearned_surface_in_its_meshcat(finished_run):
    """The run itself draws the reachable surface it did not learn (as show
    does), before its recording is written."""
    from drake_tactile.systems.visualizer import UNLEARNED_PATH

    summary = json.loads((finished_run / "run.json").read_text())["summary"]
    assert summary["coverage"] < 1.0
    assert RUN_MESHCAT["meshcat"].HasPath(UNLEARNED_PATH)


@pytest.mark.slow
def test_show_draws_the_run_and_serves_its_recording(finished_run):
    meshcat, url, server = show(finished_run)
    try:
        for name in (
            "true_object",
            "learned_surface",
            "surface_points",
            "free_points",
            "unlearned",
        ):
            assert meshcat.HasPath(f"{PREFIX}/{name}"), name
        for name in ("bar", "label", "max"):
            assert meshcat.HasPath(f"/legend/{name}"), name
        # The local server, asked as a browser asks it.
        host_port, path = url.removeprefix("http://").split("/", 1)
        host, port = host_port.split(":")
        connection = http.client.HTTPConnection(host, int(port), timeout=10)
        connection.request("GET", "/" + path)
        response = connection.getresponse()
        assert response.status == 200
        served = response.read()
        connection.close()
        assert served == (finished_run / "meshcat.html").read_bytes()
    finally:
        server.shutdown()


def _show_cli(run_dir, *args):
    """``drake-tactile show RUN_DIR ARGS`` as a user runs it, no terminal."""
    return subprocess.run(
        [sys.executable, "-m", "drake_tactile.cli", "show", str(run_dir), *args],
        capture_output=True,
        text=True,
        stdin=subprocess.DEVNULL,
        timeout=120,
    )


@pytest.mark.slow
def test_show_from_the_cli_without_a_terminal(finished_run):
    result = _show_cli(finished_run)
    assert result.returncode == 0, result.stderr
    assert "Meshcat: http://localhost:" in result.stdout
    assert "meshcat.html" in result.stdout


def test_show_refuses_a_folder_without_a_run(tmp_path):
    result = subprocess.run(
        [sys.executable, "-m", "drake_tactile.cli", "show", str(tmp_path)],
        capture_output=True,
        text=True,
        stdin=subprocess.DEVNULL,
    )
    assert result.returncode == 2 and "no run in" in result.stderr


@pytest.mark.slow
def test_show_draws_the_surface_and_the_points_the_run_wrote(finished_run):
    """The surface shown is the one the run's data give (its surface.obj),
    the points are the GP's, and the orange layer is the reachable surface
    the run's coverage says it did not learn."""
    shown = shown_run(finished_run)
    summary = json.loads((finished_run / "run.json").read_text())["summary"]
    V, F = load_mesh(finished_run / "surface.obj")
    assert len(shown.mesh.faces) == len(F) > 0
    np.testing.assert_allclose(
        np.sort(shown.mesh.vertices, axis=0), np.sort(V, axis=0), atol=1e-6
    )
    assert len(shown.points) == summary["n_points"]
    assert int(np.sum(shown.targets == 0.0)) == summary["n_surface_points"]
    assert 0.0 < summary["coverage"] < 1.0
    assert len(shown.unlearned) > 0
    # The orange points lie on the true object, moved aside with it.
    obj_points = shown.unlearned - shown.aside
    sphere_radius = load_scenario(finished_run / "scenario.yaml").object.radius
    centre = np.asarray(load_scenario(finished_run / "scenario.yaml").object.position)
    np.testing.assert_allclose(
        np.linalg.norm(obj_points - centre, axis=1), sphere_radius, atol=1e-6
    )


@pytest.mark.slow
def test_show_without_a_recording_or_a_scenario_file(finished_run, tmp_path):
    partial = tmp_path / "run"
    shutil.copytree(finished_run, partial)
    (partial / "meshcat.html").unlink()
    (partial / "scenario.yaml").unlink()  # the scenario in run.json serves
    meshcat, url, server = show(partial)
    assert url is None and server is None
    assert meshcat.HasPath(f"{PREFIX}/learned_surface")
    (partial / "data.npz").unlink()
    result = _show_cli(partial)
    assert result.returncode == 2
    assert result.stderr.strip().splitlines() == [
        f"drake-tactile: error: no data.npz in {partial}: the run wrote no results"
    ]


@pytest.mark.slow
def test_meshcat_host_on_explore_and_show(finished_run, tmp_path):
    """--meshcat-host puts Meshcat (and show's recording server) on the
    address asked for, not on the default localhost."""
    cli = [sys.executable, "-m", "drake_tactile.cli"]
    shown = _show_cli(finished_run, "--meshcat-host", "127.0.0.1")
    assert shown.returncode == 0, shown.stderr
    assert "Meshcat: http://127.0.0.1:" in shown.stdout
    assert "Recording: http://127.0.0.1:" in shown.stdout
    explored = subprocess.run(
        [
            *cli,
            "explore",
            "--scenario",
            "sphere_greedy",
            "--sim-time",
            "0.5",
            "--quiet",
            "--meshcat-host",
            "127.0.0.1",
            "--out",
            str(tmp_path / "run"),
        ],
        capture_output=True,
        text=True,
        stdin=subprocess.DEVNULL,
        timeout=300,
    )
    assert explored.returncode == 0, explored.stderr
    assert "Meshcat: http://127.0.0.1:" in explored.stdout
    assert (tmp_path / "run" / "meshcat.html").exists()


def test_a_probing_run_is_shown_with_the_surface_it_wrote(tmp_path):
    """A probing run extracts its surface in the object's probing bounds,
    not the workspace; show must draw that same surface."""
    # The PR2's workspace box starts at 0.54 m, the bowl's probing box at
    # 0.37 m: the two extractions differ.
    scenario = load_scenario("pr2_bowl_greedy")
    scenario.strategy.kind = "random_probing"
    scenario.stop.max_travel = 1.0
    run(scenario, tmp_path, progress=False)
    V, _ = load_mesh(tmp_path / "surface.obj")
    shown = shown_run(tmp_path)
    assert len(shown.mesh.vertices) == len(V)
    np.testing.assert_allclose(
        np.sort(np.asarray(shown.mesh.vertices), axis=0), np.sort(V, axis=0), atol=1e-6
    )
