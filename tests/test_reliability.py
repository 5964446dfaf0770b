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


def _default_sigint():
    # A suite started in the background by a shell without job control
    # inherits SIGINT ignored, and so would the run (Python then installs
    # no KeyboardInterrupt handler): give the run the terminal's default.
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _start(out, *extra):
    return subprocess.Popen(
        [*CLI, "explore", *SHORT, "--out", str(out), *extra],
        env=ENV,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        preexec_fn=_default_sigint,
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


@pytest.mark.slow
def test_a_stop_request_ends_the_run_at_its_next_tick(tmp_path):
    """request_stop, which the signal handlers call beside raising
    KeyboardInterrupt: if that exception is lost (raised inside a finalizer,
    say), the loop still stops at its next 5 Hz tick, as a SIGTERM would,
    writing what it learned. Here the request alone, from another thread
    once the run has points, no exception."""
    import threading

    from drake_tactile.run import request_stop, run
    from drake_tactile.scenario import load_scenario, override_scenario

    scenario = override_scenario(load_scenario("sphere_greedy"), ["stop.max_travel=50"])
    out = tmp_path / "run"

    def stop_once_touched():
        deadline = time.monotonic() + 240.0
        while len(_log_rows(out)) < 12 and time.monotonic() < deadline:
            time.sleep(0.1)
        request_stop("SIGTERM")

    watcher = threading.Thread(target=stop_once_touched, daemon=True)
    watcher.start()
    with pytest.raises(KeyboardInterrupt, match="SIGTERM"):
        run(scenario, out, progress=False)
    watcher.join(timeout=5.0)
    summary = json.loads((out / "run.json").read_text())["summary"]
    assert summary["stop_reason"] == "terminated (SIGTERM)"
    assert summary["travel_m"] < 50.0
    points = np.load(out / "data.npz")["points"]
    assert len(points) == summary["n_points"] >= 12
    # The next run starts without the old request.
    again = run(
        override_scenario(scenario, ["stop.max_travel=0.05"]),
        tmp_path / "again",
        progress=False,
    )
    assert again["summary"]["stop_reason"] == "travel budget"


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


@pytest.mark.slow
def test_a_run_resumed_at_its_middle_is_close_to_an_uninterrupted_one(
    tmp_path, uninterrupted
):
    """--resume continues a run stopped at 0.4 m to 0.8 m. Its first half is
    the stopped run's to the bit; the whole is close to a run that went to
    0.8 m at once but not identical: the IK's held reference, the
    limit-force integral and the strategy's last direction restart, and the
    resumed simulation's clock (so its event times) starts again at 0."""
    import shutil

    half = tmp_path / "half"
    shutil.copytree(uninterrupted, half)
    before = json.loads((half / "run.json").read_text())
    result = subprocess.run(
        [
            *CLI,
            "explore",
            "--resume",
            str(half),
            "--max-travel",
            "0.8",
            "--no-meshcat",
            "--quiet",
        ],
        env=ENV,
        capture_output=True,
        text=True,
    )
    assert result.returncode == 0, result.stderr
    assert "Resuming at 0.4" in result.stdout
    resumed = json.loads((half / "run.json").read_text())
    full_out = tmp_path / "full"
    result = subprocess.run(
        [*CLI, "explore", *SHORT, "--max-travel", "0.8", "--out", str(full_out)],
        env=ENV,
        capture_output=True,
        text=True,
    )
    assert result.returncode == 0, result.stderr
    full = json.loads((full_out / "run.json").read_text())

    n = len(before["samples"])
    assert resumed["samples"][:n] == before["samples"] == full["samples"][:n]
    times = [s["time_s"] for s in resumed["samples"]]
    travels = [s["travel_m"] for s in resumed["samples"]]
    assert np.all(np.diff(times) > 0) and np.all(np.diff(travels) >= 0)
    a, b = resumed["summary"], full["summary"]
    assert a["travel_m"] >= 0.8 and b["travel_m"] >= 0.8
    # Measured: 49 vs 47 points, U 1.33 vs 1.24, 9.4 vs 9.2 s simulated.
    assert a["n_points"] == pytest.approx(b["n_points"], rel=0.15)
    assert a["final_uncertainty"] == pytest.approx(b["final_uncertainty"], rel=0.25)
    assert a["sim_time_s"] == pytest.approx(b["sim_time_s"], rel=0.15)
    assert a["contact_fraction"] > 0.9
    data = np.load(half / "data.npz")
    np.testing.assert_array_equal(
        data["points"][: before["summary"]["n_points"]],
        np.load(uninterrupted / "data.npz")["points"],
    )


@pytest.mark.slow
def test_a_killed_run_resumes_from_its_logs(tmp_path):
    """No run.json, no robot state: the robot restarts from its start pose,
    the model keeps every logged point and the travel goes on."""
    out = tmp_path / "run"
    process = _start(out, "--max-travel", "50")
    _wait_for_rows(process, out, 25)
    process.kill()
    process.communicate(timeout=60)
    rows = np.array(
        [[float(r[k]) for k in ("x_m", "y_m", "z_m", "target")] for r in _log_rows(out)]
    )
    logged = len(rows)
    samples = [json.loads(x) for x in (out / "samples.jsonl").read_text().splitlines()]
    result = subprocess.run(
        [
            *CLI,
            "explore",
            "--resume",
            str(out),
            "--max-travel",
            str(samples[-1]["travel_m"] + 0.1),
            "--no-meshcat",
            "--quiet",
        ],
        env=ENV,
        capture_output=True,
        text=True,
    )
    assert result.returncode == 0, result.stderr
    assert "(robot from its start)" in result.stdout
    record = json.loads((out / "run.json").read_text())

    def without_coverage(rows):  # filled in when a run ends, not in the log
        return [{k: v for k, v in r.items() if k != "coverage"} for r in rows]

    assert without_coverage(record["samples"][: len(samples)]) == without_coverage(
        samples
    )
    assert all(s["coverage"] is not None for s in record["samples"])
    # The resumed model starts with every logged point, in the logged order.
    data = np.load(out / "data.npz")
    np.testing.assert_allclose(data["points"][:logged], rows[:, :3], atol=1e-6)
    np.testing.assert_array_equal(data["targets"][:logged], rows[:, 3])
    assert record["summary"]["n_points"] > min(logged, samples[-1]["n_points"])
    assert record["summary"]["travel_m"] >= samples[-1]["travel_m"] + 0.1


def test_resume_needs_a_run_folder(tmp_path, capsys):
    from drake_tactile.cli import main

    code = main(["explore", "--resume", str(tmp_path), "--no-meshcat"])
    err = capsys.readouterr().err
    assert code == 2 and "nothing to resume" in err and "\n" not in err.strip()
