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

import numpy as np
import pytest

from drake_tactile.run import STOP_BUTTON, TACTILE_LOG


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
    from drake_tactile.run import camera_pose
    from drake_tactile.scenario import ScenarioError, load_scenario, override_scenario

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
