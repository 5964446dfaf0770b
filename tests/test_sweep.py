"""Sweeps: spec loading, the case product, running (local and Ray), resuming
and the report."""

import csv
import dataclasses as dc
import json
import os
import re
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from drake_tactile import sweep as sweep_module
from drake_tactile.scenario import ScenarioError, load_scenario
from drake_tactile.sweep import (
    case_row,
    expand_cases,
    load_sweep_index,
    load_sweep_spec,
    report,
    run_sweep,
)
from drake_tactile.sweep import execute as sweep_execute

ROOT = Path(__file__).resolve().parent.parent
SMOKE = ROOT / "sweeps" / "smoke.yaml"
CLI = [sys.executable, "-m", "drake_tactile.cli"]
# Columns that differ between two runs of the same case (timings).
TIMING_COLUMNS = {"wall_time_s", "realtime_factor"}


def _spec(tmp_path, text, name="spec.yaml"):
    path = tmp_path / name
    path.write_text(text)
    return path


def _rows(path):
    with open(path) as f:
        return list(csv.DictReader(f))


def _without_timing(rows):
    return [{k: v for k, v in r.items() if k not in TIMING_COLUMNS} for r in rows]


# ---- spec loading -----------------------------------------------------------
@pytest.mark.parametrize(
    "text, message",
    [
        ("scenario: box_greedy\nbogus: 1\n", "bogus"),
        ("scenario: box_greedy\nseeds: []\n", "seeds must not be empty"),
        ("seeds: [1, 1]\n", "distinct"),
        ("strategies: [sideways]\n", "unknown strategy 'sideways'"),
        (
            "placement: {offset_lower: [0, 0, 0.1], offset_upper: [0, 0, 0]}\n",
            "offset_lower must not exceed",
        ),
        ("placement: {yaw_lower: 1.0, yaw_upper: 0.0}\n", "yaw_lower"),
        (
            "size: {scale_lower: 0.0, scale_upper: 1.0}\n",
            "scale_lower must be positive",
        ),
        ("overrides: {controller.compliance: []}\n", "non-empty list"),
        ("objects: [{shape: box, colour: red}]\n", "colour"),
        ("seeds: [not, [valid\n", "bad sweep spec"),
    ],
)
def test_bad_specs_are_refused_with_one_line(tmp_path, text, message):
    with pytest.raises(ScenarioError, match=message) as info:
        load_sweep_spec(_spec(tmp_path, text))
    assert "\n" not in str(info.value)


def test_bad_override_key_is_refused_before_anything_runs(tmp_path):
    spec, base = load_sweep_spec(
        _spec(tmp_path, "overrides: {controller.no_such_gain: [1, 2]}\n")
    )
    with pytest.raises(ScenarioError, match="no_such_gain"):
        expand_cases(spec, base)


def test_cli_refuses_a_bad_spec_with_status_2(tmp_path):
    spec = _spec(tmp_path, "seeds: []\n")
    result = subprocess.run(
        [*CLI, "sweep", str(spec), "--out", str(tmp_path / "out")],
        capture_output=True,
        text=True,
    )
    assert result.returncode == 2
    assert result.stderr.strip().count("\n") == 0
    assert "seeds must not be empty" in result.stderr
    assert not (tmp_path / "out").exists()


# ---- the case product -------------------------------------------------------
PRODUCT_SPEC = """
name: product
scenario: box_greedy
objects:
  - {shape: box, size: [0.4, 0.3, 0.2]}
  - {shape: sphere, radius: 0.15}
  - {shape: sphere, radius: 0.1}
placement:
  offset_lower: [-0.05, -0.04, 0.0]
  offset_upper: [0.05, 0.04, 0.01]
  yaw_lower: -1.0
  yaw_upper: 1.0
size: {scale_lower: 0.8, scale_upper: 1.2}
seeds: [0, 1, 2]
strategies: [greedy, global, random, active]
overrides:
  controller.compliance: [0.8, 1.0]
"""


def test_case_product_is_the_axes_product_and_deterministic(tmp_path):
    spec, base = load_sweep_spec(_spec(tmp_path, PRODUCT_SPEC))
    cases = expand_cases(spec, base)
    assert len(cases) == 3 * 4 * 2 * 3
    assert len({c.case_id for c in cases}) == len(cases)
    assert expand_cases(spec, base) == cases  # same again, to the bit
    assert {c.object_label for c in cases} == {"box", "sphere1", "sphere2"}
    for c in cases:
        s = load_scenario(c.scenario_yaml)
        assert -0.05 <= c.offset[0] <= 0.05 and -0.04 <= c.offset[1] <= 0.04
        assert 0.0 <= c.offset[2] <= 0.01
        assert -1.0 <= c.yaw <= 1.0 and 0.8 <= c.scale <= 1.2
        assert s.seed == c.seed
        assert s.strategy.kind in (
            "greedy",
            "global",
            "random_probing",
            "active_probing",
        )
        assert s.controller.compliance == float(c.overrides[0].split("=")[1])
        if c.object_label == "box":
            np.testing.assert_allclose(
                s.object.size, np.round(c.scale * np.array([0.4, 0.3, 0.2]), 6)
            )
            np.testing.assert_allclose(s.object.position, c.offset)
            assert s.object.yaw == pytest.approx(c.yaw)
    # One placement per (object, seed), shared by every strategy and override.
    by_key = {}
    for c in cases:
        by_key.setdefault((c.object_label, c.seed), set()).add(
            (c.offset, c.yaw, c.scale)
        )
    assert all(len(v) == 1 for v in by_key.values())
    placements = {k: next(iter(v)) for k, v in by_key.items()}
    assert len(set(placements.values())) == len(placements)  # all differ


def test_paper_fig3_expands_to_the_cases_of_the_readmes_claim():
    """The README's Fig. 3 claim compares sliding and probing at 8 m on five
    objects, five seeds each, every strategy on the same placements, the box
    of the paper (50 x 50 x 25 cm, unscaled) among them."""
    spec, base = load_sweep_spec("paper_fig3")
    cases = expand_cases(spec, base)
    assert len(cases) == 5 * 4 * 5
    labels = ["box", "sphere", "cylinder", "ellipsoid", "bent_tube"]
    assert sorted({c.object_label for c in cases}) == sorted(labels)
    kinds = {"greedy", "global", "random_probing", "active_probing"}
    for label in labels:
        for seed in range(5):
            same = [c for c in cases if c.object_label == label and c.seed == seed]
            scenarios = [load_scenario(c.scenario_yaml) for c in same]
            assert {s.strategy.kind for s in scenarios} == kinds
            assert len({(c.offset, c.yaw, c.scale) for c in same}) == 1
            for s in scenarios:
                assert s.stop.max_travel == 8.0 and s.robot.kind == "cylinder"
                assert s.seed == seed
    box = load_scenario(next(c for c in cases if c.object_label == "box").scenario_yaml)
    assert box.object.shape == "box" and box.object.size == [0.5, 0.5, 0.25]
    assert all(c.scale == 1.0 and max(map(abs, c.offset)) <= 0.02 for c in cases)


def test_fixed_set_and_cli_set_reach_every_case(tmp_path):
    spec, base = load_sweep_spec(SMOKE)
    cases = expand_cases(spec, base, ["controller.force_limit=2.5"])
    for c in cases:
        s = load_scenario(c.scenario_yaml)
        assert s.stop.max_travel == 0.3  # the spec's own `set`
        assert s.controller.force_limit == 2.5


# ---- running ----------------------------------------------------------------
@pytest.fixture(scope="module")
def smoke_sweep(tmp_path_factory):
    """The smoke sweep run once with 2 local workers, as a user runs it."""
    out = tmp_path_factory.mktemp("smoke") / "sweep"
    result = subprocess.run(
        [*CLI, "sweep", str(SMOKE), "--out", str(out), "--workers", "2"],
        capture_output=True,
        text=True,
        env={**os.environ, "OPENBLAS_NUM_THREADS": "1"},
    )
    assert result.returncode == 0, result.stderr
    return out, result


@pytest.mark.slow
def test_smoke_sweep_runs_end_to_end(smoke_sweep):
    out, result = smoke_sweep
    assert "4 cases, 0 already finished, 4 to run on 2 processes" in result.stdout
    assert re.search(r"^Ran 4 cases in \d+ s of wall time$", result.stdout, re.M)
    rows = _rows(out / "summary.csv")
    assert [r["case_id"] for r in rows] == [
        "sphere_greedy_s0",
        "sphere_greedy_s1",
        "sphere_random_s0",
        "sphere_random_s1",
    ]
    for r in rows:
        assert r["status"] == "done"
        case = out / "cases" / r["case_id"]
        record = json.loads((case / "run.json").read_text())
        assert float(r["travel_m"]) == record["summary"]["travel_m"] >= 0.3
        assert int(r["n_points"]) == record["summary"]["n_points"] > 0
        assert (case / "surface.obj").stat().st_size > 0
    for r in rows:  # every criterion, recomputed from the case's run.json
        s = json.loads((out / "cases" / r["case_id"] / "run.json").read_text())
        s = s["summary"]
        assert float(r["coverage_end"]) == pytest.approx(s["coverage"])
        assert 0.0 < s["coverage"] <= 1.0 and 0.0 < s["reachable_fraction"] <= 1.0
        if r["strategy"] == "random":  # point probing has no criteria
            assert r["pass_all"] == r["pass_coverage"] == r["pass_shape"] == ""
            continue
        u1, u_end = float(r["U_1m"]) if r["U_1m"] else None, float(r["U_end"])
        expected = {
            "pass_contact": s["contact_fraction"] >= 0.9,
            "pass_force": s["max_contact_force_n"] <= 1.5 * s["force_limit_n"],
            "pass_u_drop": u1 is not None and u1 >= 5.0 * u_end,
            "pass_coverage": s["coverage"] >= 0.9,
            "pass_shape": s["fscore_2cm"] >= 0.85,
        }
        for key, value in expected.items():
            assert r[key] == str(value), (r["case_id"], key)
        assert r["pass_all"] == str(all(expected.values()))
    assert (out / "figure_sphere.png").stat().st_size > 10_000
    text = (out / "summary.md").read_text()
    assert "| sphere / greedy | 2 |" in text and "| sphere / random | 2 |" in text


@pytest.mark.slow
def test_report_scores_a_sweep_recorded_before_coverage(smoke_sweep, tmp_path):
    """``sweep --report DIR`` on cases whose run.json has no coverage (a
    sweep run by an older version) scores them from their folders: the same
    figures the runs wrote, curve included."""
    out0, _ = smoke_sweep
    out = tmp_path / "sweep"
    shutil.copytree(out0, out)
    keys = ("coverage", "fscore_2cm", "chamfer_m", "reachable_fraction")
    wrote = {}
    for path in out.glob("cases/*/run.json"):
        record = json.loads(path.read_text())
        wrote[path.parent.name] = record
        old = {
            "scenario": record["scenario"],
            "samples": [
                {k: v for k, v in x.items() if k != "coverage"}
                for x in record["samples"]
            ],
            "summary": {
                k: v
                for k, v in record["summary"].items()
                if k not in keys
                and not k.startswith(("fscore", "precision", "recall"))
                and k != "coverage_touch_radius_m"
            },
        }
        path.write_text(json.dumps(old))
    (out / "summary.md").unlink()
    result = subprocess.run(
        [*CLI, "sweep", "--report", str(out)], capture_output=True, text=True
    )
    assert result.returncode == 0, result.stderr
    assert "4 done, 0 failed of 4 cases; all criteria met in" in result.stdout
    assert (out / "summary.md").exists()
    for r in _rows(out / "summary.csv"):
        s = wrote[r["case_id"]]["summary"]
        # surface.obj keeps 6 decimals: the rescored figures agree closely.
        assert float(r["coverage_end"]) == pytest.approx(s["coverage"], abs=1e-9)
        assert float(r["fscore_2cm"]) == pytest.approx(s["fscore_2cm"], abs=0.01)
        assert float(r["chamfer_m"]) == pytest.approx(s["chamfer_m"], rel=0.01)
    # The coverage after every sample, rescored from the folder.
    records = {}
    for case in load_sweep_index(out)["cases"]:
        case_row(case, out / "cases" / case["case_id"], records)
    for case_id, record in records.items():
        expected = [x["coverage"] for x in wrote[case_id]["samples"]]
        assert [x["coverage"] for x in record["samples"]] == expected
    # A spec beside --report is refused in one line.
    both = subprocess.run(
        [*CLI, "sweep", str(SMOKE), "--report", str(out)],
        capture_output=True,
        text=True,
    )
    assert both.returncode == 2
    assert both.stderr.strip().splitlines() == [
        "drake-tactile: error: give either a sweep spec or --report DIR, not both"
    ]


@pytest.mark.slow
def test_case_scenario_reproduces_the_case(smoke_sweep, tmp_path):
    out, _ = smoke_sweep
    case = out / "cases" / "sphere_greedy_s1"
    result = subprocess.run(
        [
            *CLI,
            "explore",
            "--scenario",
            str(case / "scenario.yaml"),
            "--no-meshcat",
            "--quiet",
            "--out",
            str(tmp_path / "again"),
        ],
        capture_output=True,
        text=True,
    )
    assert result.returncode == 0, result.stderr
    again = json.loads((tmp_path / "again" / "run.json").read_text())
    first = json.loads((case / "run.json").read_text())
    assert again["samples"] == first["samples"]
    assert again["scenario"] == first["scenario"]


@pytest.mark.slow
def test_second_invocation_runs_nothing_and_a_killed_case_runs_again(
    smoke_sweep, tmp_path
):
    out0, _ = smoke_sweep
    out = tmp_path / "sweep"
    shutil.copytree(out0, out)
    stamps = {p: p.stat().st_mtime_ns for p in out.glob("cases/*/run.json")}
    summary = run_sweep(SMOKE, out, workers=2, progress=False)
    assert summary["n_done"] == 4
    assert {p: p.stat().st_mtime_ns for p in out.glob("cases/*/run.json")} == stamps

    # A case killed mid-run: no case.json, a half-written run.json.
    killed = out / "cases" / "sphere_greedy_s0"
    (killed / "case.json").unlink()
    (killed / "run.json").write_text('{"samples": [')
    report(out, progress=False)
    rows = {r["case_id"]: r for r in _rows(out / "summary.csv")}
    assert rows["sphere_greedy_s0"]["status"] == "incomplete"
    run_sweep(SMOKE, out, workers=1, progress=False)
    rows = {r["case_id"]: r for r in _rows(out / "summary.csv")}
    assert all(r["status"] == "done" for r in rows.values())
    for p, stamp in stamps.items():
        assert (p.stat().st_mtime_ns == stamp) == (p.parent != killed)
    # The re-run case gives the same result as the first time.
    before = _without_timing(_rows(out0 / "summary.csv"))
    assert _without_timing(_rows(out / "summary.csv")) == before


@pytest.mark.slow
def test_a_failing_case_is_recorded_the_sweep_goes_on_and_runs_it_again(tmp_path):
    """A case whose run raises (here: a file stands where its run writes
    its scene folder) is recorded as failed with a one-line error, the other
    case still runs, and the CLI's exit status says a case failed; once the
    cause is gone the next invocation runs the failed case again, and only
    that one."""
    spec = _spec(
        tmp_path,
        """
name: failing
scenario: sphere_greedy
set: ["stop.max_travel=0.05"]
objects:
  - {shape: sphere, radius: 0.1}
  - {shape: sphere, radius: 0.12}
strategies: [greedy]
""",
    )
    out = tmp_path / "out"
    sweep = [*CLI, "sweep", str(spec), "--out", str(out), "--workers", "1"]
    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1"}
    first = subprocess.run(sweep, capture_output=True, text=True, env=env)
    assert first.returncode == 0, first.stderr
    case = out / "cases" / "sphere1_greedy_s0"
    (case / "case.json").unlink()
    shutil.rmtree(case / "scene")
    (case / "scene").write_text("in the way")
    second = subprocess.run(sweep, capture_output=True, text=True, env=env)
    assert second.returncode == 1, second.stderr
    assert "1 already finished, 1 to run" in second.stdout
    rows = {r["case_id"]: r for r in _rows(out / "summary.csv")}
    assert rows["sphere1_greedy_s0"]["status"] == "failed"
    assert "\n" not in rows["sphere1_greedy_s0"]["error"]
    assert "scene" in rows["sphere1_greedy_s0"]["error"]
    assert rows["sphere2_greedy_s0"]["status"] == "done"
    assert "## Failed cases" in (out / "summary.md").read_text()
    # The cause removed, the failed case is run again and the sweep is whole.
    (case / "scene").unlink()
    done = subprocess.run(sweep, capture_output=True, text=True, env=env)
    assert done.returncode == 0, done.stderr
    assert "1 already finished, 1 to run" in done.stdout
    rows = {r["case_id"]: r for r in _rows(out / "summary.csv")}
    assert {r["status"] for r in rows.values()} == {"done"}


@pytest.mark.slow
def test_ray_gives_the_same_summary_as_local_workers(smoke_sweep, tmp_path):
    pytest.importorskip("ray", reason="the Ray extra is not installed")
    out0, _ = smoke_sweep
    out = tmp_path / "ray"
    result = subprocess.run(
        [
            *CLI,
            "sweep",
            str(SMOKE),
            "--out",
            str(out),
            "--ray-address",
            "local",
            "--workers",
            "2",
        ],
        capture_output=True,
        text=True,
    )
    assert result.returncode == 0, result.stderr
    assert "to run on Ray (local)" in result.stdout
    assert _without_timing(_rows(out / "summary.csv")) == _without_timing(
        _rows(out0 / "summary.csv")
    )


# ---- the report ---------------------------------------------------------------
# Hand-made curves of (travel, value): U falling 10x from 1 m to the end,
# and a Hausdorff distance ending at 4 cm.
U_10X = [(0.5, 2.0), (1.2, 1.0), (3.0, 0.1)]
H_A = [(0.5, 0.30), (1.2, 0.12), (3.0, 0.04)]


def _fake_case(
    out,
    case_id,
    group,
    strategy,
    *,
    u,
    h,
    contact,
    force,
    travel,
    faults=None,
    coverage=0.95,
):
    """A finished case with a hand-made run.json: U and Hausdorff at the
    given travels (lists of (travel, value)), coverage rising linearly to
    ``coverage``, summary figures as given."""
    d = out / "cases" / case_id
    d.mkdir(parents=True)
    samples = [
        {
            "travel_m": t,
            "uncertainty": uv,
            "hausdorff_m": hv,
            "p95_m": hv,
            "mean_distance_m": hv / 2,
            **({} if coverage is None else {"coverage": coverage * (k + 1) / len(u)}),
        }
        for k, ((t, uv), (_, hv)) in enumerate(zip(u, h, strict=True))
    ]
    summary = {
        "travel_m": travel,
        "n_points": 10,
        "contact_fraction": contact,
        "max_contact_force_n": force,
        "force_limit_n": 3.0,
        "final_uncertainty": u[-1][1],
        "final_hausdorff_m": h[-1][1],
        "final_p95_m": h[-1][1],
        "final_mean_distance_m": h[-1][1] / 2,
        "realtime_factor": 1.0,
        "stop_reason": "travel budget",
        "fscore_2cm": 0.9,
        "chamfer_m": 0.01,
    }
    if coverage is not None:
        summary["coverage"] = coverage
    if faults is not None:
        summary["faults"] = faults
    (d / "run.json").write_text(json.dumps({"samples": samples, "summary": summary}))
    (d / "case.json").write_text(json.dumps({"status": "done", "wall_time_s": 1.0}))
    return {
        "case_id": case_id,
        "group": group,
        "object_label": "box",
        "strategy": strategy,
        "seed": 0,
        "overrides": [],
        "offset": [0, 0, 0],
        "yaw": 0.0,
        "scale": 1.0,
    }


def test_report_medians_and_criteria_against_hand_computed_values(tmp_path):
    out = tmp_path / "sweep"
    cases = [
        # U at 1 m -> end: 1.0 -> 0.1 (10x), 0.8 -> 0.2 (4x), 0.6 -> 0.1 (6x).
        _fake_case(
            out,
            "a",
            "box / greedy",
            "greedy",
            u=U_10X,
            h=H_A,
            contact=0.95,
            force=4.4,
            travel=3.0,
        ),
        _fake_case(
            out,
            "b",
            "box / greedy",
            "greedy",
            u=[(0.6, 2.0), (1.0, 0.8), (3.1, 0.2)],
            h=[(0.6, 0.30), (1.0, 0.09), (3.1, 0.06)],
            contact=0.85,
            force=3.1,
            travel=3.1,
            coverage=0.5,
        ),
        _fake_case(
            out,
            "c",
            "box / greedy",
            "greedy",
            u=[(0.4, 1.5), (1.5, 0.6), (3.2, 0.1)],
            h=[(0.4, 0.20), (1.5, 0.08), (3.2, 0.01)],
            contact=0.99,
            force=4.6,
            travel=3.2,
            coverage=0.92,
        ),
    ]
    (out / "sweep.json").write_text(json.dumps({"name": "hand", "cases": cases}))
    result = report(out, progress=False)
    rows = {r["case_id"]: r for r in result["rows"]}
    assert rows["a"]["U_1m"] == 1.0 and rows["b"]["U_1m"] == 0.8
    assert rows["c"]["U_1m"] == 0.6
    assert [rows[k]["pass_u_drop"] for k in "abc"] == [True, False, True]
    assert [rows[k]["pass_contact"] for k in "abc"] == [True, False, True]
    # 1.5x 3 N = 4.5 N.
    assert [rows[k]["pass_force"] for k in "abc"] == [True, True, False]
    # Coverage >= 90 %: 0.95, 0.5, 0.92; at 1 m the first sample past it
    # (a: 2/3 of 0.95; b: the second of three samples, 2/3 of 0.5).
    assert [rows[k]["pass_coverage"] for k in "abc"] == [True, False, True]
    assert rows["a"]["coverage_1m"] == pytest.approx(0.95 * 2 / 3)
    assert rows["b"]["coverage_1m"] == pytest.approx(0.5 * 2 / 3)
    assert [rows[k]["pass_all"] for k in "abc"] == [True, False, False]
    # Hausdorff 10 cm first reached at 3.0, 1.0 and 1.5 m; 5 cm at 3.0, never, 3.2.
    assert rows["a"]["travel_to_hausdorff_10cm_m"] == 3.0
    assert rows["b"]["travel_to_hausdorff_5cm_m"] == float("inf")
    assert rows["a"]["hausdorff_2m"] == 0.04  # the first point at or past 2 m
    assert rows["a"]["hausdorff_4m"] is None  # never travelled 4 m
    text = (out / "summary.md").read_text()
    # Medians: U at 1 m 0.8 [0.7, 0.9]; U at end 0.1 [0.1, 0.15]; force 4.4.
    assert "| 0.8 [0.7, 0.9] | 0.1 [0.1, 0.15] |" in text
    assert "| 4.4 [3.75, 4.5] |" in text
    assert "| all 5 | 33 % (1/3) |" in text
    assert "| coverage >= 90 % of the reachable surface | 67 % (2/3) |" in text
    # Travel to 10 cm: median of (3.0, 1.0, 1.5) = 1.5; to 5 cm: (3.0, inf,
    # 3.2) -> 3.2 with 2 of 3 reaching it; to 2 cm: only c -> not within budget.
    assert "| 1.50 (3/3) | 3.20 (2/3) | not within budget (1/3) |" in text
    assert "4.60 N (1.53x the limit) in `c`" in text
    csv_rows = _rows(out / "summary.csv")
    assert [r["pass_all"] for r in csv_rows] == ["True", "False", "False"]
    # Case a with 85 % coverage meets the other three criteria but not all.
    record = json.loads((out / "cases" / "a" / "run.json").read_text())
    record["summary"]["coverage"] = 0.85
    (out / "cases" / "a" / "run.json").write_text(json.dumps(record))
    row = case_row(cases[0], out / "cases" / "a")
    assert row["pass_u_drop"] and row["pass_contact"] and row["pass_force"]
    assert row["pass_shape"]  # F-score 0.9 >= 0.85
    assert not row["pass_coverage"] and not row["pass_all"]
    # ... and with its coverage back but an F-score of 0.8, not either.
    record["summary"].update(coverage=0.95, fscore_2cm=0.8)
    (out / "cases" / "a" / "run.json").write_text(json.dumps(record))
    row = case_row(cases[0], out / "cases" / "a")
    assert row["pass_coverage"] and not row["pass_shape"] and not row["pass_all"]


def test_a_case_that_cannot_be_scored_for_coverage_keeps_its_row(tmp_path):
    """A run.json without coverage whose folder lacks the files to score it
    (no scenario.yaml, no data.npz): the report still has its row, says why
    in its error column, and the coverage criterion fails."""
    out = tmp_path / "sweep"
    case = _fake_case(
        out,
        "a",
        "box / greedy",
        "greedy",
        u=U_10X,
        h=H_A,
        contact=0.95,
        force=3.0,
        travel=3.0,
        coverage=None,
    )
    (out / "sweep.json").write_text(json.dumps({"name": "hand", "cases": [case]}))
    (row,) = report(out, progress=False)["rows"]
    assert row["status"] == "done" and row["coverage_end"] is None
    assert row["error"].startswith("coverage not scored: ")
    assert row["pass_contact"] and not row["pass_coverage"] and not row["pass_all"]


def _compared_pair(tmp_path):
    """Two hand-made sweeps of cases a, b, c (and d only in the second):
    the second lowers the forces, keeps contact in b, loses U's fall in c
    and the commanded torques fall under the effort limits."""
    u_10x = U_10X
    u_4x = [(0.6, 2.0), (1.0, 0.8), (3.1, 0.2)]
    h = H_A
    before_specs = {
        "a": dict(u=u_10x, h=h, contact=0.95, force=4.4, effort=1.2),
        "b": dict(u=u_4x, h=h[:2] + [(3.1, 0.06)], contact=0.85, force=3.1, effort=0.5),
        "c": dict(
            u=[(0.4, 1.5), (1.5, 0.6), (3.2, 0.1)],
            h=h[:2] + [(3.2, 0.01)],
            contact=0.99,
            force=4.6,
            effort=2.0,
        ),
    }
    after_specs = {
        "a": dict(before_specs["a"], force=3.0, h=h[:2] + [(3.0, 0.05)], effort=0.1),
        "b": dict(before_specs["b"], contact=0.92, effort=0.2, coverage=0.8),
        "c": dict(
            before_specs["c"],
            u=[(0.4, 1.5), (1.5, 0.6), (3.2, 0.2)],
            force=4.4,
            effort=0.3,
        ),
        "d": dict(before_specs["a"]),
    }
    dirs = []
    for name, specs in (("before", before_specs), ("after", after_specs)):
        out = tmp_path / name
        cases = []
        for case_id, s in specs.items():
            faults = {"max_effort_ratio": s["effort"], "gp_condition_number": 1e4}
            cases.append(
                _fake_case(
                    out,
                    case_id,
                    "box / greedy",
                    "greedy",
                    u=s["u"],
                    h=s["h"],
                    contact=s["contact"],
                    force=s["force"],
                    travel=3.0,
                    faults=faults,
                    coverage=s.get("coverage", 0.95),
                )
            )
        (out / "sweep.json").write_text(json.dumps({"name": "hand", "cases": cases}))
        dirs.append(out)
    return dirs


def test_compare_sweeps_against_hand_computed_figures(tmp_path):
    from drake_tactile.sweep import compare_sweeps

    before, after = _compared_pair(tmp_path)
    text = compare_sweeps(before, after)
    assert "# Sweeps `hand` compared: 3 common cases" in text
    assert f"Left out: 0 case(s) only in {before}, 1 only in {after}." in text
    rows = {
        line.split(" | ")[0].lstrip("| "): line.split(" | ")[1:]
        for line in text.splitlines()
        if line.startswith("| ")
    }
    # Before: a passes all, b misses contact and U (4x), c the force (4.6 N).
    # After: b keeps contact, c is under 4.5 N but U falls only 3x.
    assert rows["all 5 criteria"] == ["1/3", "1/3 |"]
    assert rows["contact >= 90 % after the first touch"] == ["2/3", "3/3 |"]
    assert rows["largest contact force <= 1.5x the limit"] == ["2/3", "3/3 |"]
    assert rows["U falls >= 5x from 1 m to the end"] == ["2/3", "1/3 |"]
    assert rows["largest contact force, median"] == [
        "4.40 N (worst 4.60 N, `c`)",
        "3.10 N (worst 4.40 N, `c`) |",
    ]
    assert rows["commanded torque / effort limit, median"] == [
        "1.20 (worst 2.00, `c`); over a limit in 2/3",
        "0.20 (worst 0.30, `c`); over a limit in 0/3 |",
    ]
    # Paired: force lower in a (-1.4) and c (-0.2), equal in b; contact up
    # 7 points in b; Hausdorff up 1 cm in a; U's fall down from 6x to 3x in c.
    assert rows["largest contact force"] == ["2", "0", "1", "-0.20 N |"]
    assert rows["contact after the first touch"] == ["1", "0", "2", "+0.0 % |"]
    assert rows["Hausdorff at the end"] == ["0", "1", "2", "+0.00 cm |"]
    assert rows["U at 1 m / U at the end"] == ["0", "1", "2", "+0.00x |"]
    # Coverage falls from 95 % to 80 % in b.
    assert rows["coverage at the end, median"] == [
        "95.0 % (lowest 95.0 %, `a`)",
        "95.0 % (lowest 80.0 %, `b`) |",
    ]
    assert rows["coverage at the end"] == ["0", "1", "2", "+0.0 % |"]
    changed = [line for line in text.splitlines() if line.startswith("| `")]
    assert changed == [
        f"| `b` | {sweep_module.CRITERIA['contact']} | FAIL 85.0 % | pass 92.0 % |",
        f"| `b` | {sweep_module.CRITERIA['coverage']} | pass 95.0 % | FAIL 80.0 % |",
        f"| `c` | {sweep_module.CRITERIA['force']} | FAIL 4.60 N | pass 4.40 N |",
        f"| `c` | {sweep_module.CRITERIA['u_drop']} | pass 6.0x | FAIL 3.0x |",
    ]


def test_cli_compares_two_sweeps_and_refuses_a_folder_without_one(tmp_path):
    before, after = _compared_pair(tmp_path)
    ok = subprocess.run(
        [*CLI, "sweep", "--compare", str(before), str(after)],
        capture_output=True,
        text=True,
    )
    assert ok.returncode == 0, ok.stderr
    assert "| all 5 criteria | 1/3 | 1/3 |" in ok.stdout
    missing = tmp_path / "nothing"
    bad = subprocess.run(
        [*CLI, "sweep", "--compare", str(before), str(missing)],
        capture_output=True,
        text=True,
    )
    assert bad.returncode == 2
    assert bad.stderr.strip().splitlines() == [
        f"drake-tactile: error: no sweep in {missing} (sweep.json missing)"
    ]


# Expanding paper_fig3, robust_cylinder_paper and robust_cylinder validates
# 100, 50 and 25 cases with yawed ellipsoids (their bounds and signed
# distances are meshed), 20-50 s each; all three run in full in
# docs/results.md, so the suite leaves them out.
_SLOW_TO_EXPAND = {"paper_fig3", "robust_cylinder_paper", "robust_cylinder"}


@pytest.mark.parametrize(
    "path",
    [
        p
        for p in sorted((ROOT / "sweeps").glob("*.yaml"))
        if p.stem not in _SLOW_TO_EXPAND
    ],
    ids=lambda p: p.stem,
)
def test_shipped_sweeps_expand_into_runnable_cases(path):
    """A shipped spec gives distinct cases, every one of which can run and
    loads as a scenario."""
    spec, base = load_sweep_spec(path)
    cases = expand_cases(spec, base)
    assert cases and len({c.case_id for c in cases}) == len(cases)
    valid = [c for c in cases if c.invalid is None]
    assert len(valid) == len(cases), [c.invalid for c in cases if c.invalid]
    for case in valid[:: max(1, len(valid) // 5)]:
        load_scenario(case.scenario_yaml)


def test_a_case_that_cannot_run_is_recorded_and_the_others_run(tmp_path):
    """A drawn object that swallows the robot's start is a case that cannot
    run: recorded as failed with the reason, not run, while the valid case
    runs; the report lists it; exit status 1 (a case failed). When no case
    can run, the spec itself is at fault: refused before anything runs."""
    from drake_tactile.cli import main

    spec = _spec(
        tmp_path,
        """
name: partly
scenario: sphere_greedy
set: ["stop.max_travel=0.05"]
objects:
  - {shape: sphere, radius: 0.1}
  - {shape: sphere, radius: 0.5}
strategies: [random]
""",
    )
    spec_obj, base = load_sweep_spec(spec)
    cases = {c.case_id: c for c in expand_cases(spec_obj, base)}
    assert cases["sphere1_random_s0"].invalid is None
    assert "inside the object" in cases["sphere2_random_s0"].invalid
    out = tmp_path / "out"
    assert main(["sweep", str(spec), "--out", str(out), "--workers", "1"]) == 1
    rows = {r["case_id"]: r for r in _rows(out / "summary.csv")}
    assert rows["sphere1_random_s0"]["status"] == "done"
    assert rows["sphere2_random_s0"]["status"] == "failed"
    assert rows["sphere2_random_s0"]["error"].startswith("not run: ")
    assert not (out / "cases" / "sphere2_random_s0" / "run.json").exists()
    text = (out / "summary.md").read_text()
    assert "- `sphere2_random_s0`: not run: " in text

    only_bad = _spec(
        tmp_path,
        """
name: none
scenario: sphere_greedy
objects:
  - {shape: sphere, radius: 0.5}
strategies: [random]
""",
        name="none.yaml",
    )
    spec_obj, base = load_sweep_spec(only_bad)
    with pytest.raises(ScenarioError, match="case sphere_random_s0: .*inside"):
        expand_cases(spec_obj, base)


def _goal(found, angle=None, travel=None, shortest=None):
    return {
        "desired_normal": [0.0, -1.0, 0.0],
        "found": found,
        "angle_error_deg": angle,
        "travel_m": travel,
        "shortest_path_m": shortest,
    }


def test_report_scores_normal_finding_against_hand_computed_values(tmp_path):
    """Every goal found, its true normal within 10 deg of n_d and its travel
    within 2x the shortest true path (issue 12), per case and as a rate."""
    out = tmp_path / "sweep"
    goals = {
        "ok": [_goal(True, 3.0, 0.30, 0.20), _goal(True, 9.5, 0.50, 0.26)],
        "far": [_goal(True, 2.0, 0.30, 0.20), _goal(True, 1.0, 0.61, 0.30)],
        "tilted": [_goal(True, 10.5, 0.10, 0.10), _goal(True, 0.0, 0.2, 0.2)],
        "missed": [_goal(True, 4.0, 0.25, 0.25), _goal(False, travel=2.0)],
    }
    cases = []
    for case_id, case_goals in goals.items():
        cases.append(
            _fake_case(
                out,
                case_id,
                "sphere / greedy",
                "greedy",
                u=[(0.5, 1.0), (1.0, 0.5)],
                h=[(0.5, 0.1), (1.0, 0.05)],
                contact=0.95,
                force=3.0,
                travel=1.0,
            )
        )
        record = json.loads((out / "cases" / case_id / "run.json").read_text())
        record["summary"]["normal_goals"] = case_goals
        (out / "cases" / case_id / "run.json").write_text(json.dumps(record))
    (out / "sweep.json").write_text(json.dumps({"name": "nf", "cases": cases}))
    rows = {r["case_id"]: r for r in report(out, progress=False)["rows"]}
    assert [rows[k]["pass_normal_goals"] for k in goals] == [True, False, False, False]
    assert rows["ok"]["worst_goal_angle_deg"] == 9.5
    assert rows["ok"]["worst_goal_travel_ratio"] == pytest.approx(0.5 / 0.26)
    assert rows["far"]["worst_goal_travel_ratio"] == pytest.approx(0.61 / 0.30)
    assert rows["missed"]["goals_found"] == 1 and rows["missed"]["goals"] == 2
    text = (out / "summary.md").read_text()
    assert "| 25 % (1/4) |" in text
    assert "Goals not found: `missed` (1/2)." in text
    assert "Largest true angle to n_d: 10.5 deg in `tilted`" in text
    # Ratios 1.92, 2.03, 1.0, 1.0 -> the worst 2.03 in `far`, median 1.46.
    assert "Largest travel over shortest path: 2.03x in `far`" in text
    assert "(median [IQR] over the cases: 1.46 [1, 1.95])" in text


def test_a_case_recorded_by_an_older_version_counts_as_finished(tmp_path):
    """A scenario.yaml without a field added since (at its default) is the
    same case; one with a changed value is not."""
    spec, base = load_sweep_spec(SMOKE)
    case = expand_cases(spec, base)[0]
    d = tmp_path / case.case_id
    d.mkdir()
    (d / "case.json").write_text(json.dumps({"status": "done"}))
    older = "\n".join(
        line
        for line in case.scenario_yaml.splitlines()
        if not line.startswith("viewer")
    )
    assert older != case.scenario_yaml
    (d / "scenario.yaml").write_text(older)
    assert sweep_execute._is_finished(d, case)
    (d / "scenario.yaml").write_text(
        case.scenario_yaml.replace("force_limit: 3.0", "force_limit: 2.0")
    )
    assert not sweep_execute._is_finished(d, case)


def test_a_case_resolved_in_another_checkout_counts_as_finished(tmp_path):
    """A sweep resumed from a copy of the code in another folder: the
    recorded scenario differs in base_dir alone (it once re-ran every case),
    which no sweep case needs (its mesh paths are absolute)."""
    spec, base = load_sweep_spec(SMOKE)
    case = expand_cases(spec, base)[0]
    d = tmp_path / case.case_id
    d.mkdir()
    (d / "case.json").write_text(json.dumps({"status": "done"}))
    scenario = load_scenario(case.scenario_yaml)
    assert scenario.base_dir and scenario.object.shape != "mesh"
    elsewhere = case.scenario_yaml.replace(
        f"base_dir: {scenario.base_dir}", "base_dir: /another/checkout/scenarios"
    )
    assert elsewhere != case.scenario_yaml
    (d / "scenario.yaml").write_text(elsewhere)
    assert sweep_execute._is_finished(d, case)
    # A relative mesh path is resolved from base_dir: there it matters.
    a = dc.replace(
        scenario, object=dc.replace(scenario.object, shape="mesh", path="m.obj")
    )
    assert not sweep_execute._same_scenario(a, dc.replace(a, base_dir="/elsewhere"))
    assert sweep_execute._same_scenario(a, dc.replace(a))


@pytest.mark.slow
def test_sigterm_stops_a_parallel_sweep_at_once_and_keeps_what_it_learned(tmp_path):
    """SIGTERM reaches the sweep's own process only: it must stop its running
    cases too, not wait for them to reach their budget (50 m here, an hour
    each). Each writes a partial run.json with its stop reason and no
    case.json (so a resume runs it again); the CLI says so on one line. The
    workers end with it: none goes on to the cases still queued (the
    executor had queued one more per worker; before the fix its workers
    ran those on after the sweep had gone)."""
    process, out = _start_long_sweep(tmp_path, seeds=4)
    try:
        _stop_a_long_sweep(process, out)
        # No worker left in the sweep's process group, and the queued
        # cases never started.
        deadline = time.monotonic() + 30
        while _group_alive(process.pid):
            assert time.monotonic() < deadline, "a worker outlived its sweep"
            time.sleep(0.2)
        for seed in (2, 3):
            case = out / "cases" / f"sphere_greedy_s{seed}"
            assert not (case / "tactile_log.csv").exists()
    finally:
        _kill_group(process)  # a failed test leaves no sweep or worker behind
    _assert_every_case_incomplete(out)


def _start_long_sweep(tmp_path, seeds: int, **popen):
    """A sweep of ``seeds`` sphere cases of 50 m each (an hour), on 2
    workers in its own process group (for the clean-up)."""
    spec = _spec(
        tmp_path,
        f"""
name: long
scenario: sphere_greedy
set: ["stop.max_travel=50"]
objects:
  - {{shape: sphere, radius: 0.12}}
seeds: {list(range(seeds))}
strategies: [greedy]
""",
    )
    out = tmp_path / "out"
    process = subprocess.Popen(
        [*CLI, "sweep", str(spec), "--out", str(out), "--workers", "2"],
        env={**os.environ, "OPENBLAS_NUM_THREADS": "1"},
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
        **popen,
    )
    return process, out


def _kill_group(process) -> None:
    try:
        os.killpg(process.pid, signal.SIGKILL)
    except ProcessLookupError:
        pass


def _assert_every_case_incomplete(out) -> None:
    report(out, progress=False)
    rows = {r["case_id"]: r for r in _rows(out / "summary.csv")}
    assert {r["status"] for r in rows.values()} == {"incomplete"}


def _default_sigint():
    # A suite started in the background inherits SIGINT ignored; a sweep
    # started from a terminal has the default.
    signal.signal(signal.SIGINT, signal.SIG_DFL)


@pytest.mark.slow
def test_ctrl_c_stops_a_parallel_sweep_and_keeps_what_it_learned(tmp_path):
    """Ctrl-C in a terminal signals the sweep and its workers at once: the
    running cases write what they learned (no case.json),
    and the CLI exits 130 with one line."""
    process, out = _start_long_sweep(tmp_path, seeds=2, preexec_fn=_default_sigint)
    try:
        # A worker stops on the first signal it handles: its own SIGINT or
        # the SIGTERM the sweep then sends it (seen either way).
        _stop_a_long_sweep(
            process, out, signal.SIGINT, 130, ("interrupted", "terminated (SIGTERM)")
        )
    finally:
        _kill_group(process)  # a failed test leaves no sweep or worker behind
    _assert_every_case_incomplete(out)


def _group_alive(pgid: int) -> bool:
    """Whether a process of group ``pgid`` still runs (zombies do not count:
    an orphan's exit status waits for an init that may not reap it)."""
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[2]) == pgid and fields[0] != "Z":
            return True
    return False


def _stop_a_long_sweep(
    process, out, sig=signal.SIGTERM, code=143, reason=("terminated (SIGTERM)",)
):
    logs = [
        out / "cases" / f"sphere_greedy_s{seed}" / "tactile_log.csv" for seed in (0, 1)
    ]
    deadline = time.monotonic() + 240
    # Both cases running, each past a few tactile points.
    while not all(p.exists() and len(p.read_text().splitlines()) > 4 for p in logs):
        assert process.poll() is None, process.communicate()
        assert time.monotonic() < deadline, "the cases did not start"
        time.sleep(0.2)
    if sig == signal.SIGINT:  # Ctrl-C: the terminal signals the whole group
        os.killpg(process.pid, sig)
    else:
        process.send_signal(sig)
    stopped = time.monotonic()
    _, err = process.communicate(timeout=120)
    assert time.monotonic() - stopped < 60  # not an hour
    assert process.returncode == code, err
    assert "Traceback" not in err
    assert ("terminated" if sig == signal.SIGTERM else "interrupted") in err
    for log in logs:
        case = log.parent
        record = json.loads((case / "run.json").read_text())
        assert record["summary"]["stop_reason"] in reason
        # What it learned: at least every point of its log (the log, the
        # SIGKILL safety net, may miss the point of the tick it was stopped
        # in), and at least the 4 waited for.
        n_logged = len(log.read_text().splitlines()) - 1
        assert record["summary"]["n_points"] >= n_logged >= 4
        assert not (case / "case.json").exists()
