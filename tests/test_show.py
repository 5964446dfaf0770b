"""`drake-tactile show DIR`: a finished run in Meshcat again, without
re-simulating."""

import http.client
import subprocess
import sys

import pytest
from pydrake.geometry import Meshcat

from drake_tactile.run import run
from drake_tactile.scenario import load_scenario
from drake_tactile.show import PREFIX, show


@pytest.fixture(scope="module")
def finished_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("show") / "run"
    scenario = load_scenario("sphere_greedy")
    scenario.stop.max_travel = 0.3
    run(scenario, out, meshcat=Meshcat(), progress=False)
    return out


@pytest.mark.slow
def test_show_draws_the_run_and_serves_its_recording(finished_run):
    meshcat, url, server = show(finished_run)
    try:
        for name in ("true_object", "learned_surface", "surface_points", "free_points"):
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


@pytest.mark.slow
def test_show_from_the_cli_without_a_terminal(finished_run):
    result = subprocess.run(
        [sys.executable, "-m", "drake_tactile.cli", "show", str(finished_run)],
        capture_output=True,
        text=True,
        stdin=subprocess.DEVNULL,
        timeout=120,
    )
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
