"""Figures of one run: U and surface error against travel (Fig. 3e/f)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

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
