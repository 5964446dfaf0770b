"""Nothing lost: a run stopped by Ctrl-C, SIGTERM or SIGKILL, or failing in
a later stage, leaves what it had learned."""

import csv
import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

CLI = [sys.executable, "-m", "drake_tactile.cli"]
ENV = {**os.environ, "OPENBLAS_NUM_THREADS": "1"}
SHORT = ["--scenario", "sphere_greedy", "--no-meshcat", "--quiet"]


def _log_rows(out):
    try:
        with open(out / "tactile_log.csv") as f:
            return list(csv.DictReader(f))
    except FileNotFoundError:
        return []


def _start(out, *extra):
    return subprocess.Popen(
        [*CLI, "explore", *SHORT, "--out", str(out), *extra],
        env=ENV,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


def _wait_for_rows(process, out, n, timeout=240.0):
    deadline = time.monotonic() + timeout
    while len(_log_rows(out)) < n:
        assert process.poll() is None, process.communicate()
        assert time.monotonic() < deadline, "the run logged too few points"
        time.sleep(0.2)


@pytest.fixture(scope="module")
def uninterrupted(tmp_path_factory):
    """The same scenario run to its (short) budget, for comparison."""
    out = tmp_path_factory.mktemp("full") / "run"
    result = subprocess.run(
        [*CLI, "explore", *SHORT, "--max-travel", "0.4", "--out", str(out)],
        env=ENV,
        capture_output=True,
        text=True,
    )
    assert result.returncode == 0, result.stderr
    return out


@pytest.mark.slow
@pytest.mark.parametrize(
    "sig, code, reason",
    [
        (signal.SIGINT, 130, "interrupted"),
        (signal.SIGTERM, 143, "terminated (SIGTERM)"),
    ],
)
def test_a_stopped_run_writes_what_it_learned(
    tmp_path, uninterrupted, sig, code, reason
):
    out = tmp_path / "run"
    process = _start(out, "--max-travel", "50")
    _wait_for_rows(process, out, 8)
    process.send_signal(sig)
    _, err = process.communicate(timeout=120)
    assert process.returncode == code, err
    assert "Traceback" not in err
    record = json.loads((out / "run.json").read_text())
    assert record["summary"]["stop_reason"] == reason
    data = np.load(out / "data.npz")
    assert len(data["points"]) == record["summary"]["n_points"] >= 8
    # The log holds every point the model had at its last update.
    rows = _log_rows(out)
    assert len(rows) == len(data["points"])
    # ... and they are the points an uninterrupted run collects first.
    full = np.load(uninterrupted / "data.npz")["points"]
    n = min(len(full), len(rows))
    np.testing.assert_array_equal(data["points"][:n], full[:n])
    assert (out / "surface.obj").exists()


@pytest.mark.slow
def test_a_killed_run_leaves_its_tactile_log(tmp_path, uninterrupted):
    out = tmp_path / "run"
    process = _start(out, "--max-travel", "50")
    # Past the first touch (about 15 free-space points on the approach).
    _wait_for_rows(process, out, 25)
    process.kill()  # SIGKILL: no handler runs
    process.communicate(timeout=60)
    assert not (out / "run.json").exists()
    rows = _log_rows(out)
    assert len(rows) >= 25
    logged = np.array(
        [[float(r["x_m"]), float(r["y_m"]), float(r["z_m"])] for r in rows]
    )
    full = np.load(uninterrupted / "data.npz")["points"]
    n = min(len(full), len(logged))
    # Written with 9 significant digits.
    np.testing.assert_allclose(logged[:n], full[:n], rtol=0, atol=1e-8)
    targets = [float(r["target"]) for r in rows]
    assert set(targets) <= {0.0, 1.0} and 0.0 in targets


@pytest.mark.slow
def test_a_failing_plot_stage_keeps_the_results(tmp_path):
    out = tmp_path / "run"
    out.mkdir()
    (out / "uncertainty.png").mkdir()  # the plot cannot be written there
    result = subprocess.run(
        [*CLI, "explore", *SHORT, "--max-travel", "0.1", "--out", str(out)],
        env=ENV,
        capture_output=True,
        text=True,
    )
    assert result.returncode == 2
    assert result.stderr.count("\n") == 1 and "Traceback" not in result.stderr
    record = json.loads((out / "run.json").read_text())
    assert record["summary"]["stop_reason"] == "travel budget"
    assert any(e.startswith("outputs:") for e in record["summary"]["errors"])
    assert len(np.load(out / "data.npz")["points"]) == record["summary"]["n_points"]
    assert not list(out.glob("*.tmp*"))


def _listening_addresses(port):
    """Local IPv4/IPv6 addresses listening on ``port`` (from /proc/net)."""
    found = []
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        try:
            lines = open(table).read().splitlines()[1:]
        except OSError:
            continue
        for line in lines:
            local, state = line.split()[1], line.split()[3]
            address, hex_port = local.split(":")
            if state == "0A" and int(hex_port, 16) == port:  # LISTEN
                found.append(address)
    return found


def test_meshcat_listens_on_localhost_only_unless_asked():
    from drake_tactile.cli import start_meshcat

    meshcat = start_meshcat()
    assert _listening_addresses(meshcat.port()) == ["0100007F"]  # 127.0.0.1
    anywhere = start_meshcat("*")
    assert set(_listening_addresses(anywhere.port())) & {"00000000", "0" * 32}
