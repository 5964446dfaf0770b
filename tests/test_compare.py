"""The Fig. 3e/f comparison on a small budget: real probing and real runs."""

import json

import numpy as np
import pytest

from drake_tactile.compare import LIFT_COST, compare

N_PROBES = 15
MAX_TRAVEL = 0.3
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def result(tmp_path_factory):
    out = tmp_path_factory.mktemp("compare")
    record = compare(
        "box", out, seed=0, n_probes=N_PROBES, max_travel=MAX_TRAVEL, progress=False
    )
    return out, record


def test_writes_four_methods_and_plots(result):
    out, record = result
    assert json.loads((out / "compare.json").read_text()) == record
    assert set(record["methods"]) == {"random", "active", "greedy", "global"}
    for name in ("compare_uncertainty.png", "compare_hausdorff.png"):
        data = (out / name).read_bytes()
        assert data.startswith(PNG_MAGIC) and len(data) > 10_000
    for name in ("greedy", "global"):
        assert (out / name / "run.json").exists()


def test_curves_are_monotone_in_travel_and_scored(result):
    _, record = result
    for name, curve in record["methods"].items():
        travel = np.array(curve["travel_m"])
        assert len(travel) > 0, name
        assert np.all(np.diff(travel) >= 0.0), name
        for key in ("uncertainty", "hausdorff_m", "p95_m", "mean_distance_m"):
            assert len(curve[key]) == len(travel), (name, key)
        assert curve["uncertainty"][-1] > 0.0, name
        assert 0.0 < curve["hausdorff_m"][-1] < 1.0, name
    # Measured: after 15 probes (8.4-9 m of travel) Hausdorff 11-12 cm, U
    # 0.75 (random) and 0.40 (active); after 0.3 m of sliding, of which
    # 0.15 m is the approach, one face is known: Hausdorff 25-33 cm, U 2.1-2.8.
    methods = record["methods"]
    for name in ("random", "active"):
        assert 0.05 < methods[name]["hausdorff_m"][-1] < 0.2, name
        assert 0.2 < methods[name]["uncertainty"][-1] < 1.2, name
    for name in ("greedy", "global"):
        assert 0.2 < methods[name]["hausdorff_m"][-1] < 0.4, name
        assert 1.5 < methods[name]["uncertainty"][-1] < 3.5, name
    # Active probing, which always touches the most uncertain vertex, ends
    # with the lower U (the paper's ordering of the two baselines).
    assert methods["active"]["uncertainty"][-1] < methods["random"]["uncertainty"][-1]
    for name in ("greedy", "global"):
        curve = record["methods"][name]
        assert curve["kind"] == "sliding"
        assert curve["travel_m"][-1] >= MAX_TRAVEL
    common = record["at_common_travel"]
    assert common["travel_m"] == pytest.approx(
        min(c["travel_m"][-1] for c in record["methods"].values())
    )


def _last_at_or_before(curve: dict, key: str, travel: float):
    """The curve's last recorded (not None) value at or before ``travel``."""
    rows = [
        (t, v)
        for t, v in zip(curve["travel_m"], curve[key], strict=True)
        if v is not None and t <= travel + 1e-9
    ]
    return rows[-1][1] if rows else None


def test_values_at_common_travel(result):
    """The shortest run sets the common travel (here a sliding run, 0.3 m);
    every method reports its last value recorded by then. Point probing has
    none: its first touch costs the lift (0.2 m) plus at least the start's
    distance to the box (0.17 m), more than 0.3 m."""
    _, record = result
    methods, common = record["methods"], record["at_common_travel"]
    ends = {name: c["travel_m"][-1] for name, c in methods.items()}
    assert common["travel_m"] == min(ends.values())
    assert min(ends, key=ends.get) in ("greedy", "global")
    start = np.array(record["travel_cost"]["start"])
    lower, upper = np.array(record["object"]["bounds"])
    gap = np.linalg.norm(np.maximum(0.0, np.maximum(lower - start, start - upper)))
    assert LIFT_COST + gap > common["travel_m"]
    for name, curve in methods.items():
        for key in ("uncertainty", "hausdorff_m", "p95_m", "mean_distance_m"):
            expected = _last_at_or_before(curve, key, common["travel_m"])
            assert common["methods"][name][key] == expected, (name, key)
        if curve["kind"] == "point_probing":
            assert common["methods"][name]["uncertainty"] is None
        else:
            assert common["methods"][name]["uncertainty"] is not None


def test_probing_respects_the_travel_cost_model(result):
    _, record = result
    start = np.array(record["travel_cost"]["start"])
    lower, upper = np.array(record["object"]["bounds"])
    # The first touch is at least the start's distance to the box away.
    gap = np.linalg.norm(np.maximum(0.0, np.maximum(lower - start, start - upper)))
    diagonal = np.linalg.norm(upper - lower)
    for name in ("random", "active"):
        curve = record["methods"][name]
        travel = np.array(curve["travel_m"])
        assert curve["kind"] == "point_probing"
        assert len(travel) == N_PROBES
        assert travel[0] >= LIFT_COST + gap - 1e-9
        steps = np.diff(travel)
        # Straight lines between surface points plus 20 cm per probe.
        assert np.all(steps >= LIFT_COST - 1e-12)
        assert np.all(steps <= LIFT_COST + diagonal + 1e-9)
        assert np.all(travel >= LIFT_COST * np.arange(1, N_PROBES + 1))
        # Each touch adds a surface point (and usually a free-space point).
        n = np.array(curve["n_points"])
        assert np.all(np.diff(n) >= 1) and np.all(np.diff(n) <= 2)
        u = np.array([v for v in curve["uncertainty"] if v is not None])
        assert len(u) == N_PROBES
        assert u[-1] < u[0]


def test_reuses_existing_runs(result, tmp_path):
    out, _ = result
    runs = {"greedy": out / "greedy", "global": out / "global"}
    record = compare("box", tmp_path, n_probes=2, sliding_runs=runs, progress=False)
    assert set(record["methods"]) == {"random", "active", "greedy", "global"}
    assert not (tmp_path / "greedy").exists()
    original = json.loads((out / "compare.json").read_text())
    assert record["methods"]["greedy"] == original["methods"]["greedy"]


def test_rejects_runs_of_another_object_or_missing(result, tmp_path):
    out, _ = result
    with pytest.raises(ValueError, match="explored a box"):
        compare(
            "sphere", tmp_path, sliding_runs={"greedy": out / "greedy"}, progress=False
        )
    with pytest.raises(FileNotFoundError, match="no run.json"):
        compare(
            "box", tmp_path, sliding_runs={"greedy": tmp_path / "nope"}, progress=False
        )


def _hand_made_run(directory, kind: str, travel, uncertainty, hausdorff, final):
    """A run.json as run.py writes it, with curves chosen by hand.

    ``final`` is (travel, U) of the run's final score, with Hausdorff U / 10;
    the p95 and mean distance of a row are half and a quarter of its
    Hausdorff distance.
    """
    samples = []
    for t, u, h in zip(travel, uncertainty, hausdorff, strict=True):
        samples.append(
            {
                "time_s": 10 * t,
                "travel_m": t,
                "n_points": int(100 * t),
                "uncertainty": u,
                "hausdorff_m": h,
                "p95_m": None if h is None else h / 2,
                "mean_distance_m": None if h is None else h / 4,
                "in_contact": True,
                "contact_force_n": 3.0,
            }
        )
    t_end, u_end = final
    summary = {
        "stop_reason": "travel budget",
        "travel_m": t_end,
        "n_points": int(100 * t_end),
        "final_uncertainty": u_end,
        "final_hausdorff_m": u_end / 10,
        "final_p95_m": u_end / 20,
        "final_mean_distance_m": u_end / 40,
    }
    record = {
        "scenario": {"object": {"shape": "box"}, "strategy": {"kind": kind}},
        "samples": samples,
        "summary": summary,
    }
    directory.mkdir(parents=True)
    (directory / "run.json").write_text(json.dumps(record))


def test_cli_compare_reports_a_hand_made_case(tmp_path):
    """`drake-tactile compare --runs ...` as a user runs it, on two sliding
    runs whose curves are known. ``greedy``: U = 1 / (1 + 10 t) every 5 cm up
    to 10 m, every third row unscored (the in-loop metrics run less often)
    and on every fourth the surface error undefined (null in run.json, as
    when nothing lies above z_min). ``global`` ends first, at 0.7 m, which so
    is the common travel (3 probes cost at least 3 x 0.2 m of lifts plus the
    start's 0.17 m to the box). There each reported value is the last one
    recorded at or before 0.7 m: by hand, greedy's U of row 13 (0.70 m) and
    its surface error of row 11 (0.60 m); global's final score."""
    import os
    import subprocess
    import sys
    from pathlib import Path

    travel = [round(0.05 * k, 2) for k in range(1, 201)]
    u = [None if k % 3 == 0 else 1.0 / (1.0 + 10.0 * t) for k, t in enumerate(travel)]
    h = [None if v is None or k % 4 == 1 else v / 10 for k, v in enumerate(u)]
    _hand_made_run(tmp_path / "greedy", "greedy", travel, u, h, (10.5, 0.001))
    short = travel[:13]
    _hand_made_run(
        tmp_path / "global",
        "global",
        short,
        [2.0 / (1.0 + 10.0 * t) for t in short],
        [0.2 / (1.0 + 10.0 * t) for t in short],
        (0.7, 0.15),
    )
    out = tmp_path / "cmp"
    exe = Path(sys.executable).parent / "drake-tactile"
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1")
    env.pop("DRAKE_TACTILE_DEBUG", None)
    proc = subprocess.run(
        [
            str(exe),
            "compare",
            "--object",
            "box",
            "--probes",
            "3",
            "--out",
            str(out),
            "--runs",
            f"greedy={tmp_path / 'greedy'}",
            f"global={tmp_path / 'global'}",
        ],
        capture_output=True,
        text=True,
        env=env,
        timeout=120,
    )
    assert proc.returncode == 0, proc.stderr
    record = json.loads((out / "compare.json").read_text())
    methods, common = record["methods"], record["at_common_travel"]
    assert common["travel_m"] == 0.7
    assert travel[13] == 0.7 and u[13] is not None and h[13] is None
    assert u[11] is not None and h[11] is not None and h[12] is None
    assert common["methods"]["greedy"] == {
        "uncertainty": u[13],
        "hausdorff_m": h[11],
        "p95_m": h[11] / 2,
        "mean_distance_m": h[11] / 4,
    }
    assert common["methods"]["global"] == {
        "uncertainty": 0.15,
        "hausdorff_m": 0.015,
        "p95_m": 0.15 / 20,
        "mean_distance_m": 0.15 / 40,
    }
    # Greedy's curve: its scored rows, then the run's final score.
    assert methods["greedy"]["travel_m"][-1] == 10.5
    assert methods["greedy"]["uncertainty"][-1] == 0.001
    assert len(methods["greedy"]["travel_m"]) == sum(v is not None for v in u) + 1
    for name in ("random", "active"):
        assert min(methods[name]["travel_m"]) > 0.7
        assert common["methods"][name]["uncertainty"] is None
    # What it prints: the common travel and each method's U and Hausdorff.
    lines = proc.stdout.splitlines()
    assert "At 0.70 m of travel:" in lines
    for label, u_text, h_text in (
        ("greedy sliding (28)", f"U {u[13]:.4f}", f"Hausdorff {h[11]:.3f} m"),
        ("global sliding (29)", "U 0.1500", "Hausdorff 0.015 m"),
        ("random point probing", "U n/a", "Hausdorff n/a m"),
    ):
        (row,) = [
            line
            for line in lines
            if line.strip().startswith(label) and "Hausdorff" in line
        ]
        assert u_text in " ".join(row.split()) and h_text in " ".join(row.split())
    assert str(out.resolve()) in proc.stdout
    # A malformed --runs is one line on stderr, no traceback.
    bad = subprocess.run(
        [str(exe), "compare", "--out", str(tmp_path / "x"), "--runs", "greedy"],
        capture_output=True,
        text=True,
        env=env,
        timeout=120,
    )
    assert bad.returncode != 0
    assert len(bad.stderr.strip().splitlines()) == 1 and "NAME=DIR" in bad.stderr
