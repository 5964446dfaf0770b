"""Figures of one run: U and surface error against travel (Fig. 3e/f)."""

from __future__ import annotations

from pathlib import Path

import matplotlib
import numpy as np

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def _series(samples, key):
    rows = [(s["travel_m"], s[key]) for s in samples if s.get(key) is not None]
    return [r[0] for r in rows], [r[1] for r in rows]


def plot_run(record: dict, out: Path) -> list[Path]:
    """Writes uncertainty.png, hausdorff.png (and acquisition.png if present)."""
    out = Path(out)
    samples = record["samples"]
    written = []

    fig, ax = plt.subplots(figsize=(5, 3.5))
    ax.plot(*_series(samples, "uncertainty"), marker=".")
    ax.set_xlabel("travel length [m]")
    ax.set_ylabel("uncertainty measure U (8)")
    ax.set_title(record["scenario"]["name"])
    ax.grid(True, alpha=0.3)
    fig.tight_layout()
    fig.savefig(out / "uncertainty.png", dpi=110)
    plt.close(fig)
    written.append(out / "uncertainty.png")

    fig, ax = plt.subplots(figsize=(5, 3.5))
    for key, label in [
        ("hausdorff_m", "Hausdorff"),
        ("p95_m", "95th percentile"),
        ("mean_distance_m", "mean"),
    ]:
        x, y = _series(samples, key)
        ax.plot(x, [100 * v for v in y], marker=".", label=label)
    ax.set_xlabel("travel length [m]")
    ax.set_ylabel("surface error [cm]")
    ax.set_title(record["scenario"]["name"])
    ax.legend()
    ax.grid(True, alpha=0.3)
    fig.tight_layout()
    fig.savefig(out / "hausdorff.png", dpi=110)
    plt.close(fig)
    written.append(out / "hausdorff.png")

    if record["scenario"]["strategy"]["acquisition"] == "normal_finding":
        fig, ax = plt.subplots(figsize=(5, 3.5))
        ax.plot(*_series(samples, "acquisition"), marker=".")
        ax.set_xlabel("travel length [m]")
        ax.set_ylabel("normal-finding acquisition a (30)")
        ax.set_ylim(-1.05, 1.05)
        ax.grid(True, alpha=0.3)
        fig.tight_layout()
        fig.savefig(out / "acquisition.png", dpi=110)
        plt.close(fig)
        written.append(out / "acquisition.png")
    return written


def _lambert(verts, faces, elev: float, azim: float) -> np.ndarray:
    """(F,) shading in [0.35, 1] of each face lit from the viewer's side
    (two-sided: matplotlib's depth sort can draw a back face in front)."""
    tri = verts[faces]
    normals = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    normals /= np.maximum(np.linalg.norm(normals, axis=1, keepdims=True), 1e-15)
    e, a = np.radians(elev + 20.0), np.radians(azim - 30.0)
    light = np.array([np.cos(e) * np.cos(a), np.cos(e) * np.sin(a), np.sin(e)])
    return 0.35 + 0.65 * np.abs(normals @ light)


def plot_surface(
    mesh,
    true_vertices,
    true_faces,
    prior_variance: float,
    path: Path,
    title: str = "",
    *,
    unlearned=None,
    coverage: float | None = None,
) -> Path:
    """Writes ``surface.png``: the learned surface coloured by its GP variance
    (red high, blue low, as in Meshcat) above the true object, from two
    viewpoints, on the same axes; on the true object, the reachable surface
    the run did not learn in orange.

    Args:
        mesh: the learned SurfaceMesh (with ``variance``).
        true_vertices, true_faces: the true object's triangle mesh.
        prior_variance: the variance that maps to full red (the GP prior's).
        path: the PNG to write.
        unlearned: (k, 3) reachable true points not learned (coverage.py).
        coverage: the run's coverage, for the panel's title.
    """
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    from drake_tactile.systems.visualizer import variance_colors

    V = np.asarray(mesh.vertices)
    F = np.asarray(mesh.faces)
    TV, TF = np.asarray(true_vertices), np.asarray(true_faces)
    lower = np.minimum(V.min(axis=0), TV.min(axis=0)) if len(V) else TV.min(axis=0)
    upper = np.maximum(V.max(axis=0), TV.max(axis=0)) if len(V) else TV.max(axis=0)
    centre, half = 0.5 * (lower + upper), 0.5 * float(np.max(upper - lower))
    fig = plt.figure(figsize=(9, 8))
    views = ((25, -60), (25, 120))
    truth = "true object"
    U = np.zeros((0, 3)) if unlearned is None else np.asarray(unlearned).reshape(-1, 3)
    if unlearned is not None:
        truth += ", orange: reachable, not learned"
        if coverage is not None:
            truth += f" (coverage {100 * coverage:.0f} %)"
    U = U[:: max(1, -(-len(U) // 4000))]
    for row, (what, verts, faces) in enumerate(
        (("learned surface, coloured by GP variance", V, F), (truth, TV, TF))
    ):
        for col, (elev, azim) in enumerate(views):
            ax = fig.add_subplot(2, 2, 2 * row + col + 1, projection="3d")
            if len(faces):
                if row == 0 and mesh.variance is not None:
                    face_var = np.asarray(mesh.variance)[faces].mean(axis=1)
                    colours = variance_colors(face_var, prior_variance).T
                else:
                    colours = np.tile([0.7, 0.7, 0.72], (len(faces), 1))
                colours = colours * _lambert(verts, faces, elev, azim)[:, None]
                ax.add_collection3d(
                    Poly3DCollection(
                        verts[faces],
                        facecolors=colours,
                        edgecolor="none",
                        linewidth=0.0,
                        antialiased=False,
                        alpha=1.0 if row == 0 or not len(U) else 0.3,
                    )
                )
            if row == 1 and len(U):
                ax.scatter(*U.T, s=4, c="darkorange", depthshade=False, lw=0, alpha=1.0)
            for axis, c in zip("xyz", centre, strict=True):
                getattr(ax, f"set_{axis}lim")(c - half, c + half)
            ax.set_box_aspect((1, 1, 1))
            ax.view_init(elev=elev, azim=azim)
            ax.set_xlabel("x [m]", fontsize=7)
            ax.set_ylabel("y [m]", fontsize=7)
            ax.set_zlabel("z [m]", fontsize=7)
            ax.tick_params(labelsize=6)
            ax.set_title(f"{what}\n(azimuth {azim} deg)", fontsize=8)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)
    return Path(path)
