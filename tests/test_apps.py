"""apps/explore.py as a user runs it: a subprocess on a tiny travel budget."""

import json
import math
import os
import re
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
    # Measured (0.3 m, the first 0.15 m of it the approach): one extraction
    # in the loop, at 4.0 s, after one face was touched: U 3.07, Hausdorff
    # 25 cm (the GP's blob around that face against the whole box).
    assert len(scored) == 1
    assert 2.6 < scored[0]["uncertainty"] < 3.6
    assert 0.20 < scored[0]["hausdorff_m"] < 0.30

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
    # Measured at the end: U 2.11 (below the in-loop 3.07: more points),
    # Hausdorff 32.6 cm, all of it from the box's far side to the estimate;
    # the estimate strays at most the box's half height (12.5 cm) from the
    # box: it cuts through the box's inside, never farther out.
    assert 1.6 < summary["final_uncertainty"] < scored[0]["uncertainty"]
    assert 0.28 < summary["final_hausdorff_m"] < 0.37
    assert summary["final_hausdorff_m"] == summary["final_truth_to_estimate_m"]
    assert summary["final_estimate_to_truth_m"] == pytest.approx(0.125, abs=0.005)
    assert summary["force_limit_n"] == scenario["controller"]["force_limit"]
    assert 0 < summary["max_contact_force_n"] < 5 * summary["force_limit_n"]
    # The limit-force law holds the push at the limit (measured 3.03 N).
    limit = summary["force_limit_n"]
    assert 0.95 * limit < summary["max_contact_force_n"] < 1.1 * limit
    assert 0 < summary["contact_fraction"] <= 1
    assert summary["contact_fraction"] > 0.6  # measured 0.73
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
    for name in ("uncertainty.png", "hausdorff.png", "surface.png"):
        assert (out / name).read_bytes().startswith(b"\x89PNG")
    assert not (out / "meshcat.html").exists()
    # surface.png: the learned surface in variance colours (red and blue
    # through purple, green low) above the grey true object.
    from matplotlib import image

    pixels = image.imread(out / "surface.png")[..., :3]
    top, bottom = np.split(pixels[: 2 * (len(pixels) // 2)], 2)
    r, g, b = (top[..., i] for i in range(3))
    assert np.sum((r > g + 0.1) & (b > g + 0.1)) > 1000
    r, g, b = (bottom[..., i] for i in range(3))
    grey = (np.abs(r - g) < 0.03) & (np.abs(b - g) < 0.05) & (g < 0.8) & (g > 0.2)
    assert np.sum(grey) > 1000
    assert np.sum((r > g + 0.1) & (b > g + 0.1)) < 50


def test_same_seed_gives_identical_samples(first_run, tmp_path):
    _, record = first_run
    again = _explore(tmp_path / "b", "--seed", str(record["scenario"]["seed"]))
    assert again["scenario"] == record["scenario"]
    assert again["samples"] == record["samples"]
    for key in ("travel_m", "n_points", "final_uncertainty", "final_hausdorff_m"):
        assert again["summary"][key] == record["summary"][key]


def _settled_forces(record) -> np.ndarray:
    """Contact forces [N] of the 5 Hz samples in the first 0.5 s of contact.

    The tip rests on the first face there (the first surface, and so the
    first sideways step, comes later), pressed by the 5 N push that the
    limit-force law caps.
    """
    t0 = record["summary"]["first_contact_time_s"]
    rows = [s for s in record["samples"] if t0 <= s["time_s"] <= t0 + 0.5]
    assert rows and all(s["in_contact"] for s in rows)
    return np.array([s["contact_force_n"] for s in rows])


def test_set_overrides_reach_the_run(tmp_path, first_run):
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
    # ... and the override changed what the robot did: the contact force
    # settles at the new limit, 2.5 N, where the scenario's own run settles
    # at 3 N (measured 2.56, 2.54 N against 3.05, 3.04 N).
    _, default = first_run
    np.testing.assert_allclose(_settled_forces(record), 2.5, atol=0.1)
    np.testing.assert_allclose(_settled_forces(default), 3.0, atol=0.1)
    assert 2.45 < record["summary"]["max_contact_force_n"] < 2.65
    assert 2.95 < default["summary"]["max_contact_force_n"] < 3.15


# The scenario's box, centred at the origin: half extents [m].
BOX_HALF = np.array([0.25, 0.25, 0.125])


def _read_obj(path: Path):
    V, F = [], []
    for line in path.read_text().splitlines():
        if line.startswith("v "):
            V.append([float(x) for x in line.split()[1:4]])
        elif line.startswith("f "):
            F.append([int(x.split("/")[0]) - 1 for x in line.split()[1:4]])
    return np.array(V), np.array(F)


def _box_signed_distance(P: np.ndarray) -> np.ndarray:
    q = np.abs(P) - BOX_HALF
    outside = np.linalg.norm(np.maximum(q, 0.0), axis=1)
    return outside + np.minimum(q.max(axis=1), 0.0)


def _box_surface_grid(h: float) -> np.ndarray:
    """Cell centres of a grid of spacing ~h on each of the box's six faces."""
    points = []
    for axis in range(3):
        a, b = [k for k in range(3) if k != axis]
        na, nb = (np.ceil(2 * BOX_HALF[[a, b]] / h)).astype(int)
        u = (np.arange(na) + 0.5) / na * 2 * BOX_HALF[a] - BOX_HALF[a]
        v = (np.arange(nb) + 0.5) / nb * 2 * BOX_HALF[b] - BOX_HALF[b]
        U, W = (g.ravel() for g in np.meshgrid(u, v, indexing="ij"))
        for side in (-1.0, 1.0):
            P = np.zeros((U.size, 3))
            P[:, a], P[:, b], P[:, axis] = U, W, side * BOX_HALF[axis]
            points.append(P)
    return np.vstack(points)


def _triangle_samples(V, F, density, rng):
    a, b, c = V[F[:, 0]], V[F[:, 1]], V[F[:, 2]]
    area = 0.5 * np.linalg.norm(np.cross(b - a, c - a), axis=1)
    n = int(area.sum() * density)
    face = rng.choice(len(F), size=n, p=area / area.sum())
    r1, r2 = np.sqrt(rng.uniform(size=n)), rng.uniform(size=n)
    return (
        (1 - r1)[:, None] * a[face]
        + (r1 * (1 - r2))[:, None] * b[face]
        + (r1 * r2)[:, None] * c[face]
    )


def test_final_scores_match_an_independent_recomputation(first_run):
    """Score surface.obj against the box anew: the box's closed-form signed
    distance at the estimate's vertices and dense samples of its triangles,
    and, the other way, a regular grid on the box's faces against a dense
    point cloud of the estimate (an upper bound of the distance to the mesh,
    tight to the cloud's ~1 mm spacing)."""
    from scipy.spatial import cKDTree

    out, record = first_run
    summary = record["summary"]
    V, F = _read_obj(out / "surface.obj")
    assert len(F) > 100
    rng = np.random.default_rng(11)
    density = 1e5  # samples per m^2, as run.py's final score
    estimate = np.vstack([V, _triangle_samples(V, F, density, rng)])
    d_et = np.abs(_box_signed_distance(estimate))
    cloud = np.vstack([V, _triangle_samples(V, F, 1e6, rng)])
    d_te, _ = cKDTree(cloud).query(_box_surface_grid(density**-0.5))
    assert summary["final_estimate_to_truth_m"] == pytest.approx(d_et.max(), abs=3e-3)
    assert summary["final_truth_to_estimate_m"] == pytest.approx(d_te.max(), abs=3e-3)
    assert summary["final_hausdorff_m"] == pytest.approx(
        max(d_et.max(), d_te.max()), abs=3e-3
    )
    pooled = np.concatenate([d_et, d_te])
    assert summary["final_p95_m"] == pytest.approx(np.percentile(pooled, 95), rel=0.01)
    assert summary["final_mean_distance_m"] == pytest.approx(pooled.mean(), rel=0.01)
    # The final U (8): the area-weighted mean of the GP variance on the
    # learned surface, here from the GP rebuilt out of data.npz by a dense
    # solve (kernel (7), the scenario's l, sigma_n and prior mean).
    gp = record["scenario"]["gp"]
    data = np.load(out / "data.npz")
    X = data["points"]
    l2, s2 = gp["length_scale"] ** 2, gp["noise_std"] ** 2

    def kernel(A, B):
        d2 = ((A[:, None, :] - B[None, :, :]) ** 2).sum(-1)
        return 1.0 / np.sqrt(d2 + l2)

    G = kernel(X, X) + s2 * np.eye(len(X))
    Q = _triangle_samples(V, F, 2e4, rng)
    Kq = kernel(Q, X)
    var = 1.0 / gp["length_scale"] - np.einsum("ij,ji->i", Kq, np.linalg.solve(G, Kq.T))
    assert summary["final_uncertainty"] == pytest.approx(var.mean(), rel=0.02)


# box_greedy's start and approach (scenarios/box_greedy.yaml), the tip
# sphere's radius and the approach speed (controller.push_speed) [m, m/s].
START = np.array([0.05, -0.42, 0.03])
TIP_RADIUS = 0.02
PUSH_SPEED = 0.05


def _first_contact_time_by_hand(tip_centre_y: float) -> float:
    """When the tip, moving from START along +y at the push speed, gets its
    centre to ``tip_centre_y``."""
    return (tip_centre_y - START[1]) / PUSH_SPEED


@pytest.fixture(scope="module")
def greedy_to_threshold(tmp_path_factory):
    """box_greedy up to 1 m, stopped by U < 1.2 (measured: U 3.07 at 4 s,
    1.68 at 6 s, 1.005 at 8 s, so the stop comes at the 8 s extraction)."""
    out = tmp_path_factory.mktemp("threshold")
    return _explore(out, "--max-travel", "1.0", "--set", "stop.min_uncertainty=1.2")


def test_min_uncertainty_stops_the_run_at_the_first_U_below_it(
    greedy_to_threshold, first_run
):
    record = greedy_to_threshold
    summary, samples = record["summary"], record["samples"]
    assert summary["stop_reason"] == "uncertainty threshold"
    assert summary["travel_m"] < 1.0
    scored = [s for s in samples if s["uncertainty"] is not None]
    assert len(scored) >= 2
    # The last sample is the first one whose U is below the threshold.
    assert samples[-1]["uncertainty"] is not None
    assert scored[-1]["uncertainty"] < 1.2
    assert all(s["uncertainty"] >= 1.2 for s in scored[:-1])
    # Up to there, the same run as without the threshold.
    _, shorter = first_run
    n = len(shorter["samples"])
    assert samples[:n] == shorter["samples"]


def test_another_seed_changes_only_the_error_sampling(first_run, tmp_path):
    """The seed seeds the metrics' sampling (and a start jitter, 0 here): with
    --seed 3 the robot does the same, the surface errors come out slightly
    different."""
    _, record = first_run
    assert record["scenario"]["seed"] == 0
    other = _explore(tmp_path / "seed3", "--seed", "3")
    assert other["scenario"]["seed"] == 3
    metric_keys = {"hausdorff_m", "p95_m", "mean_distance_m", "coverage"}
    changed = 0
    assert len(other["samples"]) == len(record["samples"])
    for a, b in zip(record["samples"], other["samples"], strict=True):
        assert {k: v for k, v in a.items() if k not in metric_keys} == {
            k: v for k, v in b.items() if k not in metric_keys
        }
        if a["hausdorff_m"] is not None:
            changed += a["hausdorff_m"] != b["hausdorff_m"]
            for key in metric_keys:
                assert b[key] == pytest.approx(a[key], abs=5e-3)
    assert changed >= 1
    assert other["summary"]["final_hausdorff_m"] != pytest.approx(
        record["summary"]["final_hausdorff_m"], abs=1e-9
    )
    assert other["summary"]["final_hausdorff_m"] == pytest.approx(
        record["summary"]["final_hausdorff_m"], abs=5e-3
    )


def test_strategy_flag_runs_the_global_strategy(greedy_to_threshold, tmp_path):
    """--strategy global: the same robot as greedy until the first surface
    (nothing to plan on before), then another path."""
    record = _explore(
        tmp_path / "global", "--strategy", "global", "--max-travel", "0.6"
    )
    assert record["summary"]["stop_reason"] == "travel budget"
    greedy = greedy_to_threshold["samples"]
    first_surface = min(s["time_s"] for s in greedy if s["uncertainty"] is not None)
    pairs = list(zip(record["samples"], greedy, strict=False))
    before = [(a, b) for a, b in pairs if a["time_s"] < first_surface]
    after = [(a, b) for a, b in pairs if a["time_s"] > first_surface + 0.5]
    assert before and after
    assert all(a == b for a, b in before)
    assert any(abs(a["travel_m"] - b["travel_m"]) > 1e-3 for a, b in after)


def test_object_flag_explores_that_object(first_run, tmp_path):
    """--object sphere: the tip meets a 15 cm sphere at the origin, where the
    scenario's box stood: later (its surface is 10 cm farther along the
    approach), and every tactile point lies on the sphere."""
    out = tmp_path / "sphere"
    record = _explore(out, "--object", "sphere")
    assert record["summary"]["stop_reason"] == "travel budget"
    data = np.load(out / "data.npz")
    touched = data["points"][data["targets"] == 0.0]
    assert len(touched) >= 2
    np.testing.assert_allclose(np.linalg.norm(touched, axis=1), 0.15, atol=2e-3)
    # First contact when the tip sphere reaches the object, by hand: the
    # sphere's surface at (x, z) = (0.05, 0.03) of the approach line, grown
    # by the tip radius; the box's -y face at y = -0.25.
    y_sphere = -math.sqrt((0.15 + TIP_RADIUS) ** 2 - START[0] ** 2 - START[2] ** 2)
    t_sphere = _first_contact_time_by_hand(y_sphere)  # 5.21 s (measured 5.25)
    t_box = _first_contact_time_by_hand(-0.25 - TIP_RADIUS)  # 3.0 s (3.03)
    assert record["summary"]["first_contact_time_s"] == pytest.approx(t_sphere, abs=0.1)
    _, box = first_run
    assert box["summary"]["first_contact_time_s"] == pytest.approx(t_box, abs=0.1)


# The shipped scenarios, as README.md lists them.
DOCUMENTED_SCENARIOS = {
    "box_greedy",
    "box_global",
    "box_floor_greedy",
    "sphere_greedy",
    "sphere_normal_finding",
    "pr2_bowl_greedy",
    "pr2_bowl_normal_finding",
    "pr2_pot_normal_finding",
}


def _cli(*args: str, timeout: float = 120.0):
    """The installed ``drake-tactile`` entry point, as a user runs it."""
    exe = Path(sys.executable).parent / "drake-tactile"
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1")
    env.pop("DRAKE_TACTILE_DEBUG", None)
    return subprocess.run(
        [str(exe), *args],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=timeout,
    )


def test_cli_scenarios_lists_the_shipped_scenarios():
    proc = _cli("scenarios", timeout=60)
    assert proc.returncode == 0, proc.stderr
    names = proc.stdout.split()
    assert names == sorted(names) and len(set(names)) == len(names)
    assert DOCUMENTED_SCENARIOS <= set(names)
    assert set(names) == {p.stem for p in (ROOT / "scenarios").glob("*.yaml")}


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


def test_gp_estimator_in_your_own_diagram_app():
    """apps/gp_in_your_diagram.py as a user runs it: one tactile point per
    0.2 s tick over its 12 s (t = 0 included), and a learned surface that
    lies on the scripted 10 cm sphere where it was touched."""
    app = ROOT / "apps" / "gp_in_your_diagram.py"
    result = subprocess.run(
        [sys.executable, str(app)], capture_output=True, text=True, timeout=300
    )
    assert result.returncode == 0, result.stderr
    text = result.stdout
    assert f"tactile points: {round(12.0 / 0.2) + 1}" in text
    u = float(re.search(r"uncertainty U \(8\): ([0-9.]+)", text).group(1))
    median, worst = map(
        float, re.search(r"median ([0-9.]+) cm, max ([0-9.]+) cm", text).groups()
    )
    n_near = int(re.search(r"touches: (\d+) vertices", text).group(1))
    assert n_near > 100
    # Measured: U 0.11, median 0.05 cm, max 0.39 cm.
    assert 0.0 < u < 0.3
    assert median < 0.2 and worst < 1.0


def test_controllers_in_your_own_diagram_app():
    """apps/controllers_in_your_diagram.py as a user runs it: the cylinder
    robot, the sensor, the GP and the two controllers in the user's diagram,
    steered by a constant +x. The tip meets the box's -y face when its
    centre, moving at the push speed from y = -0.35, reaches y = -0.27, keeps
    contact while sliding, and the limit-force law holds the push near the
    3 N limit."""
    app = ROOT / "apps" / "controllers_in_your_diagram.py"
    proc = _app(app, timeout=120)
    assert proc.returncode == 0, proc.stderr
    text = proc.stdout
    t0 = float(re.search(r"first contact at ([0-9.]+) s", text).group(1))
    contact = float(re.search(r"first touch: ([0-9.]+) %", text).group(1))
    force, limit = map(
        float, re.search(r"touch: ([0-9.]+) N \(limit ([0-9.]+) N\)", text).groups()
    )
    slid = float(re.search(r"slid along \+x: (-?[0-9.]+) cm", text).group(1))
    # By hand: (-0.25 - 0.02 - (-0.35)) / 0.05 = 1.6 s (measured 1.63).
    assert t0 == pytest.approx(1.6, abs=0.1)
    # Measured: contact 100 %, largest force 3.03 N, 21.1 cm along +x.
    assert limit == 3.0
    assert contact > 90.0
    assert 0.8 * limit < force < 1.5 * limit
    assert 10.0 < slid < 30.0
