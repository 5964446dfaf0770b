"""Meshcat's Stop button ends a run cleanly, with its results written.

The click comes the way a browser sends it: a websocket client connects to
the run's Meshcat server and sends the msgpack message
{"type": "button", "name": "Stop"}.
"""

import base64
import json
import os
import re
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from meshcat_html import static_html_paths

from drake_tactile.run import STOP_BUTTON, TACTILE_LOG

ROOT = Path(__file__).resolve().parent.parent


def _fixstr(text: str) -> bytes:
    data = text.encode()
    assert len(data) < 32
    return bytes([0xA0 | len(data)]) + data


def button_message(name: str) -> bytes:
    """msgpack of {"type": "button", "name": name} (a fixmap of fixstrs)."""
    return (
        bytes([0x82])
        + _fixstr("type")
        + _fixstr("button")
        + _fixstr("name")
        + (_fixstr(name))
    )


def send_websocket_message(port: int, payload: bytes) -> None:
    """A minimal websocket client (RFC 6455): handshake, one masked binary
    frame, close."""
    with socket.create_connection(("localhost", port), timeout=10) as s:
        key = base64.b64encode(os.urandom(16)).decode()
        s.sendall(
            (
                f"GET / HTTP/1.1\r\nHost: localhost:{port}\r\n"
                "Upgrade: websocket\r\nConnection: Upgrade\r\n"
                f"Sec-WebSocket-Key: {key}\r\nSec-WebSocket-Version: 13\r\n\r\n"
            ).encode()
        )
        reply = b""
        while b"\r\n\r\n" not in reply:
            chunk = s.recv(4096)
            assert chunk, "Meshcat closed the connection during the handshake"
            reply += chunk
        assert reply.startswith(b"HTTP/1.1 101"), reply[:200]
        mask = os.urandom(4)
        assert len(payload) < 126
        frame = bytes([0x82, 0x80 | len(payload)]) + mask
        frame += bytes(b ^ mask[i % 4] for i, b in enumerate(payload))
        s.sendall(frame)
        time.sleep(0.5)  # let the server read it before the close


@pytest.mark.slow
def test_stop_button_ends_the_run_with_results_written(tmp_path):
    out = tmp_path / "run"
    process = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "drake_tactile.cli",
            "explore",
            "--scenario",
            "sphere_greedy",
            "--max-travel",
            "50",
            "--quiet",
            "--out",
            str(out),
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env={**os.environ, "OPENBLAS_NUM_THREADS": "1"},
    )
    try:
        line = process.stdout.readline()
        match = re.search(r"Meshcat: http://localhost:(\d+)", line)
        assert match, line
        port = int(match.group(1))
        deadline = time.monotonic() + 300
        log = out / TACTILE_LOG
        while not (log.exists() and len(log.read_text().splitlines()) > 10):
            assert process.poll() is None, process.communicate()
            assert time.monotonic() < deadline
            time.sleep(0.2)
        send_websocket_message(port, button_message(STOP_BUTTON))
        stdout, stderr = process.communicate(timeout=120)
    finally:
        if process.poll() is None:
            process.kill()
    assert process.returncode == 0, stderr
    assert "Done (stopped by user)" in stdout
    summary = json.loads((out / "run.json").read_text())["summary"]
    assert summary["stop_reason"] == "stopped by user"
    assert summary["travel_m"] < 50.0
    data = np.load(out / "data.npz")
    assert len(data["points"]) == summary["n_points"] >= 10
    assert (out / "meshcat.html").stat().st_size > 100_000


def test_scenario_camera_frames_the_run():
    from drake_tactile.scenario import ScenarioError, load_scenario, override_scenario
    from drake_tactile.systems.visualizer import camera_pose

    scenario = load_scenario("box_greedy")
    position, target = camera_pose(scenario)
    # The default: front right above the workspace, looking at its centre.
    np.testing.assert_allclose(target, [0.0, 0.0, 0.0])
    assert position[0] > 0 and position[1] < 0 and position[2] > 0
    framed = override_scenario(
        scenario,
        ["viewer.camera_position=[1.0, 2.0, 1.5]", "viewer.camera_target=[0, 0, 0.1]"],
    )
    position, target = camera_pose(framed)
    np.testing.assert_array_equal(position, [1.0, 2.0, 1.5])
    np.testing.assert_array_equal(target, [0.0, 0.0, 0.1])
    with pytest.raises(ScenarioError, match="viewer.camera_position"):
        override_scenario(scenario, ["viewer.camera_position=[1.0, .nan, 1.5]"])


def test_legend_bar_ends_are_the_colour_map_at_0_and_the_prior():
    from drake_tactile.scenario import load_scenario, scenario_object
    from drake_tactile.systems.visualizer import (
        camera_pose,
        legend_bar,
        legend_frame,
        legend_lines,
        variance_colors,
    )

    scenario = load_scenario("box_greedy")
    prior = 1.0 / scenario.gp.length_scale  # 5
    lower, upper = scenario_object(scenario).bounds
    position, target = camera_pose(scenario)
    frame = legend_frame(lower, upper, position, target)
    V, F, colors, variance = legend_bar(frame, prior)
    assert V.shape[0] == 3 and F.shape[0] == 3 and colors.shape == V.shape
    height = (V.T - frame.origin) @ frame.up
    bottom, top = np.argmin(height), np.argmax(height)
    assert variance[bottom] == 0.0 and variance[top] == prior
    np.testing.assert_allclose(colors[:, bottom], variance_colors([0.0], prior)[:, 0])
    np.testing.assert_allclose(colors[:, top], variance_colors([prior], prior)[:, 0])
    assert colors[2, bottom] == 1.0 and colors[0, bottom] == 0.0  # blue
    assert colors[0, top] == 1.0 and colors[2, top] == 0.0  # red
    assert height[top] == pytest.approx(frame.height)
    # Beside the object, on the camera's right, facing the camera.
    right_of_object = (V.T - 0.5 * (lower + upper)) @ frame.right
    assert right_of_object.min() > 0.5 * np.abs(frame.right) @ (upper - lower)
    facing = np.cross(frame.right, frame.up)
    view = (position - target) / np.linalg.norm(position - target)
    assert facing @ view == pytest.approx(1.0)
    top_line, bottom_line, _ = legend_lines(prior)
    assert "red: 5 " in top_line and "blue: 0 " in bottom_line


@pytest.mark.slow
def test_legend_in_the_scene_tracks_the_surface_variance():
    """In a box_greedy diagram with Meshcat, after the first surface (4 s):
    the legend's bar, label and mark are in the scene tree and in the
    recording, and the mark and the "variance max" slider carry the largest
    GP variance on the drawn surface."""
    from pydrake.geometry import Meshcat
    from pydrake.systems.analysis import Simulator

    from drake_tactile.diagram import build_exploration_diagram
    from drake_tactile.scenario import load_scenario
    from drake_tactile.systems.visualizer import LEGEND, LEGEND_SLIDER

    scenario = load_scenario("box_greedy")
    meshcat = Meshcat()
    diagram = build_exploration_diagram(scenario, meshcat)
    simulator = Simulator(diagram)
    meshcat.StartRecording(set_visualizations_while_recording=True)
    simulator.Initialize()
    visualizer = diagram.GetSubsystemByName("surface_visualizer")
    assert visualizer.variance_max is None
    simulator.AdvanceTo(4.25)
    context = simulator.get_context()
    assert diagram.GetOutputPort("surface_version").Eval(context)[0] >= 1
    for name in ("bar", "label", "max"):
        assert meshcat.HasPath(f"{LEGEND}/{name}"), name
    mesh = diagram.GetOutputPort("surface_mesh").Eval(context)
    gp = diagram.GetOutputPort("gp_model").Eval(context)
    prior = 1.0 / gp.length_scale
    # The colours come from the extraction's vertex variance; the GP itself
    # agrees at the vertices (measured 3.971 against 3.950).
    assert visualizer.variance_max == float(np.max(mesh.variance))
    assert visualizer.variance_max == pytest.approx(
        float(np.max(gp.variance(mesh.vertices))), abs=0.1
    )
    assert 0.0 < visualizer.variance_max < prior
    assert meshcat.GetSliderValue(LEGEND_SLIDER) == pytest.approx(
        visualizer.variance_max, abs=prior / 1000
    )
    meshcat.StopRecording()
    meshcat.PublishRecording()
    html = meshcat.StaticHtml()
    commands = static_html_paths(html)
    for needle in (b"/legend/bar", b"/legend/label", b"legend_label.png"):
        assert needle in commands, needle
