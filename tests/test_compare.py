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
    for name in ("greedy", "global"):
        curve = record["methods"][name]
        assert curve["kind"] == "sliding"
        assert curve["travel_m"][-1] >= MAX_TRAVEL
    common = record["at_common_travel"]
    assert common["travel_m"] == pytest.approx(
        min(c["travel_m"][-1] for c in record["methods"].values())
    )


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
