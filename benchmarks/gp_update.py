"""Benchmark: incremental GP update and narrow-band surface extraction.

Run on one core:  OPENBLAS_NUM_THREADS=1 .venv/bin/python benchmarks/gp_update.py

Measures
  * appending one observation to a model of N = 500, 2000, 5000 points
    (median over several appends, each to its own unshared copy so the
    factor size is exactly N), against a full ``scipy.linalg.cho_factor`` +
    ``cho_solve`` refit at the same N; also an append that first has to copy
    the shared buffer (copy-on-write after another snapshot appended);
  * ``extract_surface`` on a 64^3 grid over a 0.5 m box at N = 2000 (points on
    a 0.15 m sphere plus free-space points), dense grid versus narrow band.

The last line reads
  ``append speedup at N=5000: <x>  narrow-band speedup at N=2000: <y>``.
"""

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import statistics  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402
from scipy.linalg import cho_factor, cho_solve  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from drake_tactile.gpis import GPImplicitSurface  # noqa: E402
from drake_tactile.surface import extract_surface  # noqa: E402

LENGTH_SCALE, NOISE = 0.2, 0.3


def sphere(rng, n, radius):
    d = rng.standard_normal((n, 3))
    return radius * d / np.linalg.norm(d, axis=1, keepdims=True)


def dataset(rng, n, radius=0.15):
    """n points: 90 % on a sphere (c = 0), 10 % in free space (c = 1)."""
    n_free = n // 10
    X = np.vstack([sphere(rng, n - n_free, radius), sphere(rng, n_free, 2 * radius)])
    X += rng.normal(0.0, 0.002, X.shape)
    Y = np.r_[np.zeros(n - n_free), np.ones(n_free)]
    return X, Y


def sqdist(A, B):
    d2 = (A * A).sum(1)[:, None] + (B * B).sum(1)[None, :] - 2.0 * (A @ B.T)
    return np.maximum(d2, 0.0, out=d2)


def timed(f, repeats):
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        f()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def bench_append(rng, n, repeats=9):
    X, Y = dataset(rng, n)
    gp = GPImplicitSurface(LENGTH_SCALE, NOISE)
    gp.add(X, Y)
    new = sphere(rng, repeats, 0.15)

    append, fork_append = [], []
    for x in new:
        own = gp._fork(extra_rows=1)  # unshared buffer with room: in-place append
        t0 = time.perf_counter()
        own.add(x, 0.0)
        append.append(time.perf_counter() - t0)
        # Copy-on-write: another snapshot of `own`'s parent already appended.
        base = gp._fork(extra_rows=1)
        base.copy().add(x + 0.01, 1.0)
        late = base.copy()
        t0 = time.perf_counter()
        late.add(x, 0.0)
        fork_append.append(time.perf_counter() - t0)

    # Full refit at the same N: Cholesky of G plus b = G^-1 (Y - m).
    d2 = sqdist(X, X)
    G = 1.0 / np.sqrt(d2 + LENGTH_SCALE**2) + NOISE**2 * np.eye(n)
    del d2

    def refit():
        c = cho_factor(G, lower=True, check_finite=False)
        return cho_solve(c, Y - 1.0, check_finite=False)

    refit_time = timed(refit, 3 if n <= 2000 else 2)
    # Check the incremental model against the refit.
    b = refit()
    Q = sphere(rng, 50, 0.2)
    dq = sqdist(Q, X)
    ref = 1.0 + (1.0 / np.sqrt(dq + LENGTH_SCALE**2)) @ b
    err = float(np.abs(gp.mean(Q) - ref).max())
    return statistics.median(append), statistics.median(fork_append), refit_time, err


def bench_surface(rng, n=2000):
    X, Y = dataset(rng, n)
    gp = GPImplicitSurface(LENGTH_SCALE, NOISE)
    gp.add(X, Y)
    bounds = np.array([[-0.25] * 3, [0.25] * 3])
    dense_stats, band_stats = {}, {}
    dense_mesh = extract_surface(
        gp, bounds, 64, narrow_band=False, with_variance=False, stats=dense_stats
    )
    band_mesh = extract_surface(
        gp, bounds, 64, narrow_band=True, with_variance=False, stats=band_stats
    )
    same = (
        dense_mesh.vertices.shape == band_mesh.vertices.shape
        and np.array_equal(dense_mesh.faces, band_mesh.faces)
        and float(np.abs(dense_mesh.vertices - band_mesh.vertices).max()) < 1e-9
    )
    t_dense = timed(
        lambda: extract_surface(gp, bounds, 64, narrow_band=False, with_variance=False),
        3,
    )
    t_band = timed(
        lambda: extract_surface(gp, bounds, 64, narrow_band=True, with_variance=False),
        7,
    )
    t_var = timed(lambda: gp.variance(band_mesh.vertices), 3)
    return dense_stats, band_stats, dense_mesh, same, t_dense, t_band, t_var


def main():
    rng = np.random.default_rng(0)
    threads = os.environ.get("OPENBLAS_NUM_THREADS")
    print(f"OPENBLAS_NUM_THREADS={threads}")
    print("GP append (one observation) vs full refit")
    print(
        f"{'N':>6} {'append [ms]':>12} {'cow append [ms]':>16} "
        f"{'refit [ms]':>11} {'speedup':>8} {'max |dmean|':>12}"
    )
    speedups = {}
    for n in (500, 2000, 5000):
        t_app, t_fork, t_refit, err = bench_append(rng, n)
        speedups[n] = t_refit / t_app
        print(
            f"{n:>6} {t_app * 1e3:>12.2f} {t_fork * 1e3:>16.2f} "
            f"{t_refit * 1e3:>11.1f} {speedups[n]:>8.1f} {err:>12.1e}"
        )
    print(
        "  append = GPImplicitSurface.add of one point (factor row + b);"
        " cow = after copying a shared buffer;"
    )
    print(
        "  refit = cho_factor + cho_solve of the N x N matrix G (kernel matrix"
        " not counted)."
    )

    dense_stats, band_stats, mesh, same, t_dense, t_band, t_var = bench_surface(rng)
    y = t_dense / t_band
    print("extract_surface at N=2000, 64^3 grid over a 0.5 m box, mean only")
    print(f"{'mode':>12} {'evaluated nodes':>16} {'time [s]':>9}")
    print(f"{'dense':>12} {dense_stats['evaluated_nodes']:>16d} {t_dense:>9.3f}")
    print(f"{'narrow band':>12} {band_stats['evaluated_nodes']:>16d} {t_band:>9.3f}")
    print(
        f"  {mesh.vertices.shape[0]} vertices, {mesh.faces.shape[0]} faces; "
        f"narrow band identical to dense: {same}; "
        f"{dense_stats['evaluated_nodes'] / band_stats['evaluated_nodes']:.1f}x "
        f"fewer kernel rows"
    )
    print(
        f"  variance at the {mesh.vertices.shape[0]} vertices (either mode): "
        f"{t_var:.3f} s"
    )
    print(
        f"append speedup at N=5000: {speedups[5000]:.1f}  "
        f"narrow-band speedup at N=2000: {y:.1f}"
    )


if __name__ == "__main__":
    main()
