"""Benchmark: the metric's mesh queries, hand-written numpy (before) vs libigl.

Run on one core:  OPENBLAS_NUM_THREADS=1 .venv/bin/python benchmarks/mesh_query.py

"Before" is ``drake_tactile/geometry.py`` and ``metrics.py`` as they were at
commit ``BASELINE`` (the hand-written closest-point search with its own
bucketed k-d trees, pseudo-normal signed distance with a winding-number
fallback), read with ``git show`` into a temporary package; "after" is the
working tree (libigl). Both run in this process on the same inputs.

Measures, median of ``--repeats`` runs each:
  * closest point (unsigned distance) of 20,000 points near the surface of a
    ~15k-triangle mesh (the salad bowl, 0.1 mm chords), tree built in the
    call, as ``surface_error`` does for its truth -> estimate direction;
  * signed distance of the same points (a mesh ground-truth object's query);
  * 200 calls of 6 points each on a kept mesh (the probing baseline's
    pattern: the acceleration structure is reused across calls);
  * a whole ``surface_error`` call: a ~5000-vertex marching-cubes estimate of
    a 15 cm sphere scored against the analytic sphere.

libigl's threads are limited to one (``IGL_NUM_THREADS=1``, set before the
import) unless ``--igl-threads`` says otherwise, so both sides use one core.
The last line reads ``speedup closest: <a>  signed: <b>  small batches: <c>
surface_error: <d>``.
"""

from __future__ import annotations

import argparse
import os
import sys

_parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
_parser.add_argument("--repeats", type=int, default=3)
_parser.add_argument("--igl-threads", type=int, default=1)
_args = _parser.parse_args()
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ["IGL_NUM_THREADS"] = str(_args.igl_threads)

import importlib.util  # noqa: E402
import statistics  # noqa: E402
import subprocess  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import igl  # noqa: E402
import numpy as np  # noqa: E402
from skimage.measure import marching_cubes  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from drake_tactile import geometry, metrics  # noqa: E402
from drake_tactile.objects import SaladBowl, Sphere  # noqa: E402

BASELINE = "8400e8c"  # the last commit with the hand-written geometry.py


def load_baseline(tmp: Path):
    """(geometry, metrics) modules of BASELINE as package ``_baseline``."""
    pkg = tmp / "_baseline"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    for name in ("geometry", "metrics"):
        src = subprocess.run(
            ["git", "show", f"{BASELINE}:drake_tactile/{name}.py"],
            cwd=ROOT,
            check=True,
            capture_output=True,
            text=True,
        ).stdout
        (pkg / f"{name}.py").write_text(src)
    spec = importlib.util.spec_from_file_location(
        "_baseline", pkg / "__init__.py", submodule_search_locations=[str(pkg)]
    )
    module = importlib.util.module_from_spec(spec)
    sys.modules["_baseline"] = module
    spec.loader.exec_module(module)
    import _baseline.geometry as old_geometry
    import _baseline.metrics as old_metrics

    return old_geometry, old_metrics


def timed(fn, repeats: int):
    """(median wall time [s], last result)."""
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), out


def marching_cubes_estimate(obj, spacing: float):
    lo = obj.bounds[0] - 2 * spacing
    n = np.ceil((obj.bounds[1] - obj.bounds[0] + 4 * spacing) / spacing).astype(int)
    axes = [lo[i] + spacing * np.arange(n[i] + 1) for i in range(3)]
    X = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    sd = obj.signed_distance(X).reshape(n + 1)
    V, F, _, _ = marching_cubes(sd, 0.0, spacing=(spacing,) * 3)
    return V + lo, F.astype(np.int64)


def main() -> None:
    reps = _args.repeats
    with tempfile.TemporaryDirectory() as tmp:
        old_geometry, old_metrics = load_baseline(Path(tmp))
    print(
        f"before: {BASELINE} (numpy/scipy), after: working tree (libigl); "
        f"IGL_NUM_THREADS={os.environ['IGL_NUM_THREADS']}, "
        f"median of {reps}"
    )
    rng = np.random.default_rng(0)
    bowl = SaladBowl()
    V, F = bowl.triangle_mesh(1e-4)
    P = bowl.sample_surface(20_000, rng, include_support=True)
    P += rng.normal(scale=0.005, size=P.shape)  # within ~1 cm of the surface
    print(f"mesh: salad bowl, {len(F)} triangles; {len(P)} query points")
    rows = []

    def row(name, t_old, t_new, diff):
        rows.append(t_old / t_new)
        print(
            f"{name:<38} before {t_old:8.3f} s  after {t_new:7.3f} s  "
            f"ratio {t_old / t_new:6.1f}  max |diff| {diff:.1e}"
        )

    t_old, (_, d_old, _) = timed(
        lambda: old_geometry.TriangleMesh(V, F).closest_point(P), reps
    )
    t_new, (sq, _, _) = timed(lambda: igl.point_mesh_squared_distance(P, V, F), reps)
    row("closest point, 20k points", t_old, t_new, np.abs(np.sqrt(sq) - d_old).max())

    t_old, s_old = timed(
        lambda: old_geometry.TriangleMesh(V, F).signed_distance(P), reps
    )
    t_new, s_new = timed(lambda: geometry.TriangleMesh(V, F).signed_distance(P), reps)
    row("signed distance, 20k points", t_old, t_new, np.abs(s_new - s_old).max())

    batches = [P[6 * i : 6 * i + 6] for i in range(200)]
    old_mesh = old_geometry.TriangleMesh(V, F)
    new_mesh = geometry.TriangleMesh(V, F)
    old_mesh.signed_distance(P[:1])  # build the kept structures first
    new_mesh.signed_distance(P[:1])
    t_old, b_old = timed(lambda: [old_mesh.signed_distance(b) for b in batches], reps)
    t_new, b_new = timed(lambda: [new_mesh.signed_distance(b) for b in batches], reps)
    diff = np.abs(np.concatenate(b_new) - np.concatenate(b_old)).max()
    row("signed distance, 200 calls x 6 points", t_old, t_new, diff)

    sphere = Sphere(radius=0.15, position=(0.1, -0.05, 0.4))
    est = marching_cubes_estimate(sphere, 0.0092)
    t_old, e_old = timed(lambda: old_metrics.surface_error(est, sphere), reps)
    t_new, e_new = timed(lambda: metrics.surface_error(est, sphere), reps)
    diff = max(
        abs(a - b)
        for a, b in zip(e_old.as_dict().values(), e_new.as_dict().values(), strict=True)
    )
    print(
        f"estimate: {len(est[0])} vertices, {len(est[1])} triangles; "
        f"hausdorff {e_new.hausdorff * 1e3:.3f} mm"
    )
    row("surface_error, whole call", t_old, t_new, diff)
    print(
        f"speedup closest: {rows[0]:.1f}  signed: {rows[1]:.1f}  "
        f"small batches: {rows[2]:.1f}  surface_error: {rows[3]:.1f}"
    )


if __name__ == "__main__":
    main()
