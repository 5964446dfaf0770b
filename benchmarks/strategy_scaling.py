"""Benchmark: the strategies past 2000 tactile points (issue: speed).

Run on one core:
  OPENBLAS_NUM_THREADS=1 .venv/bin/python benchmarks/strategy_scaling.py

A GP of N points explored on the paper's 50 x 50 x 25 cm box (surface
points, and free-space points 3 cm off the surface, two to one), in the
box scenario's workspace. Measures, median over repeats:
  * one global replan at N = 2000, 5000, 10000, exactly what the
    ExplorationStrategy system does every replan period: the planning
    surface (marching cubes at plan_resolution, no variance), the
    acquisition (9) on its vertices, the mesh graph, Dijkstra and the
    receding-horizon cut (29); split into its parts;
  * one greedy step query at N = 5000 (the GP normal, the variance
    gradient and the projection of (28)), the strategy system's per-tick
    work: on a model whose factor is already unpacked ("warm"), and on a
    fresh model version (one point appended, as the 5 Hz GP update makes
    every tick), which for the float64 solves includes unpacking the factor.

Both in float64 and with the float32 solves the strategies use by default
(``strategy.single_precision``); the last line is the shipped default.

The paper reports that its global strategy slows down past 2000 points;
this measures where ours stands. Times are absolute (no baseline ratio:
there is no second implementation to pair with); run it alone on the
machine. The last line reads
  ``global replan at N=5000: <t> s (surface <a> s, plan <b> s; float64 <d>
  s)  greedy step at N=5000: <c> ms (...)`` (on one line).
"""

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse  # noqa: E402
import statistics  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from drake_tactile.acquisition import make_acquisition  # noqa: E402
from drake_tactile.gpis import GPImplicitSurface  # noqa: E402
from drake_tactile.objects import Box  # noqa: E402
from drake_tactile.strategies import GlobalStrategy, GreedyStrategy  # noqa: E402
from drake_tactile.surface import extract_surface  # noqa: E402

# The box scenario's workspace and the global strategy's defaults.
WORKSPACE = np.array([[-0.45, -0.45, -0.3], [0.45, 0.45, 0.3]])
PLAN_RESOLUTION = 0.03
HORIZON = 0.10


def explored_gp(n: int, seed: int = 0) -> GPImplicitSurface:
    """A GP of n points on and just off the paper's box."""
    rng = np.random.default_rng(seed)
    box = Box(size=(0.5, 0.5, 0.25))
    n_surface = (2 * n) // 3
    surface = box.sample_surface(n_surface, rng)
    offset = box.sample_surface(n - n_surface, rng)
    # Move each free point 3 cm out, away from the box's centre.
    centre_dir = offset / np.linalg.norm(offset, axis=1, keepdims=True)
    free = offset + 0.03 * centre_dir
    gp = GPImplicitSurface(length_scale=0.2, noise_std=0.3)
    gp.add(
        np.vstack([surface, free]),
        np.concatenate([np.zeros(n_surface), np.ones(n - n_surface)]),
    )
    return gp


def timed(fn, repeats: int):
    times, result = [], None
    for _ in range(repeats):
        start = time.perf_counter()
        result = fn()
        times.append(time.perf_counter() - start)
    return statistics.median(times), result


def greedy_tick_times(gp, acquisition, points):
    """Median greedy step [s] on gp (warm caches) and on fresh versions."""
    greedy = GreedyStrategy(acquisition, alpha=0.04)
    greedy.step(gp, points[0])  # warm-up: builds the caches this model uses
    warm = []
    for p in points:
        start = time.perf_counter()
        greedy.step(gp, p)
        warm.append(time.perf_counter() - start)
    fresh = []
    for p in points[:10]:
        model = gp.copy()
        model.add(p, 0.0)  # a new version: its caches are empty
        start = time.perf_counter()
        greedy.step(model, p)
        fresh.append(time.perf_counter() - start)
    return statistics.median(warm), statistics.median(fresh)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--sizes", type=int, nargs="+", default=[2000, 5000, 10000])
    args = parser.parse_args()
    precisions = {
        "float64": make_acquisition("variance"),
        "float32": make_acquisition("variance", single_precision=True),
    }
    x0 = np.array([0.0, -0.27, 0.0])  # on the box's -y face, 2 cm out
    results = {}
    for n in args.sizes:
        gp = explored_gp(n)

        def surface(gp=gp):
            return extract_surface(gp, WORKSPACE, PLAN_RESOLUTION, with_variance=False)

        t_surface, mesh = timed(surface, args.repeats)
        plans = {
            name: GlobalStrategy(acquisition, horizon=HORIZON).plan_details(
                gp, mesh, x0
            )
            for name, acquisition in precisions.items()
        }
        a64 = plans["float64"].vertex_acquisition
        a32 = plans["float32"].vertex_acquisition
        print(
            f"N={n:6d} float32 against float64 on {len(a64)} vertices: variance "
            f"max abs diff {np.abs(a32 - a64).max():.2e} (max relative "
            f"{(np.abs(a32 - a64) / a64).max():.2e}), same target vertex: "
            f"{plans['float32'].target == plans['float64'].target}",
            flush=True,
        )
        for name, acquisition in precisions.items():
            planner = GlobalStrategy(acquisition, horizon=HORIZON)

            def plan(gp=gp, mesh=mesh, planner=planner):
                return planner.receding_horizon(planner.plan(gp, mesh, x0))

            t_plan, path = timed(plan, args.repeats)
            results[n, name] = (t_surface, t_plan)
            print(
                f"N={n:6d} {name}: replan {t_surface + t_plan:7.3f} s = surface "
                f"{t_surface:.3f} s ({len(mesh.vertices)} vertices) + acquisition, "
                f"graph, Dijkstra, cut {t_plan:.3f} s (path {len(path)} points)",
                flush=True,
            )
    n_greedy = 5000
    gp = explored_gp(n_greedy)
    rng = np.random.default_rng(1)
    points = Box(size=(0.5, 0.5, 0.25)).sample_surface(50, rng) * 1.05
    turns = []
    for p in points:
        d64, d32 = (
            GreedyStrategy(a, alpha=0.04).step(gp, p) for a in precisions.values()
        )
        cosine = float(d64 @ d32) / float(np.linalg.norm(d64) * np.linalg.norm(d32))
        turns.append(np.degrees(np.arccos(min(1.0, cosine))))
    print(
        f"greedy step at N={n_greedy}: float32 direction within "
        f"{max(turns):.2e} degrees of float64's (largest of 50)"
    )
    greedy = {}
    for name, acquisition in precisions.items():
        warm, fresh = greedy_tick_times(gp, acquisition, points)
        greedy[name] = warm, fresh
        print(
            f"greedy step at N={n_greedy} {name}: {1e3 * warm:.2f} ms warm "
            f"(median of 50), {1e3 * fresh:.2f} ms on a new model version "
            "(median of 10)",
            flush=True,
        )
    if (5000, "float32") in results:
        t_surface, t_plan = results[5000, "float32"]
        t64 = sum(results[5000, "float64"])
        warm, fresh = greedy["float32"]
        print(
            f"global replan at N=5000: {t_surface + t_plan:.3f} s (surface "
            f"{t_surface:.3f} s, plan {t_plan:.3f} s; float64 {t64:.3f} s)  "
            f"greedy step at N={n_greedy}: {1e3 * warm:.2f} ms "
            f"({1e3 * fresh:.2f} ms on a new version; float64 "
            f"{1e3 * greedy['float64'][0]:.2f} / {1e3 * greedy['float64'][1]:.2f} ms)"
        )


if __name__ == "__main__":
    main()
