"""An animated GIF of a finished run's learned surface growing.

``animate_run(run_dir, out_path)`` reads a run folder (``run.json``,
``scenario.yaml``, ``data.npz``), refits the GP on the first ``n_k`` of its
observations for each of ``frames`` frames, extracts the surface as the run
did (the scenario's GP parameters, grid spacing and extraction box) and
draws each frame like ``surface.png``: the learned surface coloured by its
GP variance (red high, blue low) over the true object, one viewpoint, the
same axes and camera in every frame, the travel and the time in the title.

The frames are states the run went through: the GP's observations are in
the order they came, and ``run.json`` has the number of them at every GP
tick. The frames are spread evenly over the ticks from the first
on-surface observation (the first model with a surface) to the end; the
last frame is the model of all of ``data.npz``, so its surface is the
run's ``surface.obj``. The same folder gives the same GIF, byte for byte.
"""

from __future__ import annotations

import dataclasses
import io
import json
import zipfile
from pathlib import Path

import matplotlib
import numpy as np

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

__all__ = ["Animation", "animate_run"]

# The viewpoint (elevation, azimuth) [deg]: surface.png's first one.
_VIEW = (25, -60)


@dataclasses.dataclass(frozen=True)
class Animation:
    """What :func:`animate_run` drew, one entry per frame.

    Attributes:
        path: the GIF written.
        n_points: the GP observations each frame's model was fitted on (the
            last is all of ``data.npz``).
        n_vertices: the vertices of each frame's learned surface (0: none).
        travel_m: the probe's travel at each frame [m].
        time_s: the simulated time at each frame [s] (None for a probing run).
    """

    path: Path
    n_points: tuple[int, ...]
    n_vertices: tuple[int, ...]
    travel_m: tuple[float, ...]
    time_s: tuple[float | None, ...]


def _load(run_dir: Path):
    """The run's scenario, run.json record, GP points and targets; raises
    FileNotFoundError / ValueError (one line) for a folder with no finished
    run."""
    from drake_tactile.show import _scenario

    if not run_dir.is_dir():
        raise FileNotFoundError(f"no run folder {run_dir}")
    if not (run_dir / "run.json").exists():
        raise FileNotFoundError(
            f"no finished run in {run_dir}: no run.json (the run is still going, "
            "or it ended before writing its results)"
        )
    try:
        record = json.loads((run_dir / "run.json").read_text())
    except ValueError as e:
        raise ValueError(f"{run_dir / 'run.json'} is not a run record: {e}") from e
    if not (
        isinstance(record, dict)
        and isinstance(record.get("samples"), list)
        and isinstance(record.get("summary"), dict)
    ):
        raise ValueError(f"{run_dir / 'run.json'} is not a run record")
    if not (run_dir / "data.npz").exists():
        raise FileNotFoundError(f"no data.npz in {run_dir}: the run wrote no results")
    try:
        with np.load(run_dir / "data.npz") as data:
            points = np.asarray(data["points"], dtype=float)
            targets = np.asarray(data["targets"], dtype=float)
    except (OSError, ValueError, KeyError, zipfile.BadZipFile) as e:
        raise ValueError(f"{run_dir / 'data.npz'} is unreadable: {e}") from e
    if points.ndim != 2 or points.shape[1] != 3 or targets.shape != (len(points),):
        raise ValueError(f"{run_dir / 'data.npz'} holds no GP observations")
    return _scenario(run_dir), record, points, targets


def _states(record: dict, targets: np.ndarray) -> list[tuple[int, float, float | None]]:
    """(observations, travel, time) of every model the run had from its
    first on-surface observation on, the last one all of ``targets`` at the
    run's end."""
    on_surface = np.flatnonzero(targets == 0.0)
    if len(on_surface) == 0:
        raise ValueError("the run touched nothing: it has no surface to animate")
    first, total = int(on_surface[0]) + 1, len(targets)
    states = []
    try:
        for sample in record["samples"]:
            n = int(sample["n_points"])
            if first <= n < total and (not states or n > states[-1][0]):
                states.append((n, float(sample["travel_m"]), sample.get("time_s")))
        summary = record["summary"]
        states.append((total, float(summary["travel_m"]), summary.get("sim_time_s")))
    except (KeyError, TypeError, ValueError) as e:
        raise ValueError(f"run.json is not a run record: {e!r}") from e
    return states


def _pick_frames(states: list, frames: int) -> list:
    """``frames`` of ``states`` spread evenly, the last one included."""
    if isinstance(frames, bool) or not isinstance(frames, int | np.integer):
        raise ValueError(f"frames must be a whole number, got {frames!r}")
    if frames < 1:
        raise ValueError(f"frames must be at least 1, got {frames}")
    if frames > len(states):
        raise ValueError(
            f"the run has {len(states)} surface states; ask for at most "
            f"{len(states)} frames, not {frames}"
        )
    if frames == 1:
        return [states[-1]]
    picks = np.round(np.linspace(0, len(states) - 1, frames)).astype(int)
    return [states[i] for i in picks]


def _title(name: str, n: int, travel: float, time_s) -> str:
    when = f", t = {time_s:.1f} s" if time_s is not None else ""
    return f"{name}: travel {travel:.2f} m{when}, {n} points"


def _draw_mesh(ax, verts, faces, colours) -> None:
    """The faces turned away from the viewer (darker), then the ones turned
    toward it over them: matplotlib sorts polygons by their centres only,
    and would draw a large back face over a front one."""
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    elev, azim = np.radians(_VIEW)
    eye = np.array(
        [np.cos(elev) * np.cos(azim), np.cos(elev) * np.sin(azim), np.sin(elev)]
    )
    tri = verts[faces]
    front = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]) @ eye > 0.0
    ax.computed_zorder = False
    for zorder, chosen, shade in ((1, ~front, 0.6), (2, front, 1.0)):
        if np.any(chosen):
            ax.add_collection3d(
                Poly3DCollection(
                    tri[chosen],
                    facecolors=shade * colours[chosen],
                    edgecolor="none",
                    linewidth=0.0,
                    antialiased=False,
                    zorder=zorder,
                )
            )


def _render(mesh, true_mesh, touched, prior, limits, title, figsize, dpi):
    """One frame (an RGB PIL image): the learned surface over the true
    object with the on-surface points ``touched`` so far, from
    :data:`_VIEW`, in the cube ``limits``."""
    from PIL import Image

    from drake_tactile.plots import _lambert
    from drake_tactile.systems.visualizer import variance_colors

    elev, azim = _VIEW
    fig = plt.figure(figsize=figsize)
    panels = (
        ("learned surface, coloured by GP variance", mesh.vertices, mesh.faces),
        ("true object, black: the points touched so far", *true_mesh),
    )
    for row, (what, verts, faces) in enumerate(panels):
        ax = fig.add_subplot(2, 1, row + 1, projection="3d")
        verts, faces = np.asarray(verts), np.asarray(faces)
        if len(faces):
            if row == 0:
                face_var = np.asarray(mesh.variance)[faces].mean(axis=1)
                colours = variance_colors(face_var, prior).T
            else:
                colours = np.tile([0.7, 0.7, 0.72], (len(faces), 1))
            colours = colours * _lambert(verts, faces, elev, azim)[:, None]
            _draw_mesh(ax, verts, faces, colours)
        if row == 1 and len(touched):
            ax.scatter(*touched.T, s=3.0, c="black", lw=0, depthshade=False, zorder=3)
        for axis, (lo, hi) in zip("xyz", limits.T, strict=True):
            getattr(ax, f"set_{axis}lim")(lo, hi)
        ax.set_box_aspect((1, 1, 1))
        ax.view_init(elev=elev, azim=azim)
        for axis in "xyz":
            getattr(ax, f"set_{axis}label")(f"{axis} [m]", fontsize=6, labelpad=-4)
        ax.tick_params(labelsize=5, pad=-2)
        ax.set_title(what, fontsize=7, pad=0)
    fig.suptitle(title, fontsize=8)
    fig.subplots_adjust(left=0.0, right=1.0, bottom=0.02, top=0.92, hspace=0.08)
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=dpi)
    plt.close(fig)
    buffer.seek(0)
    with Image.open(buffer) as image:
        return image.convert("RGB")


def _cube(meshes, true_vertices) -> np.ndarray:
    """(2, 3) one cube around the true object and every frame's surface."""
    clouds = [np.asarray(true_vertices)] + [
        np.asarray(m.vertices) for m in meshes if not m.is_empty
    ]
    lower = np.min([c.min(axis=0) for c in clouds], axis=0)
    upper = np.max([c.max(axis=0) for c in clouds], axis=0)
    centre, half = 0.5 * (lower + upper), 0.5 * float(np.max(upper - lower))
    return np.array([centre - half, centre + half])


def animate_run(
    run_dir: str | Path,
    out_path: str | Path,
    *,
    frames: int = 12,
    figsize: tuple[float, float] = (4.2, 6.4),
    dpi: int = 90,
    frame_ms: int = 600,
    last_frame_ms: int = 2500,
) -> Animation:
    """Writes an animated GIF of the learned surface of the run in
    ``run_dir`` growing; returns what it drew (:class:`Animation`).

    Args:
        run_dir: a finished run's folder (``run.json``, ``scenario.yaml`` or
            the scenario in ``run.json``, ``data.npz``).
        out_path: the GIF to write (its folder is created).
        frames: how many frames: models spread evenly over the run's GP
            ticks from its first on-surface observation, the last one of all
            its observations; at most the number of such ticks.
        figsize: the figure's size [in]; with ``dpi``, the GIF's pixels.
        dpi: the figure's resolution [dots per inch].
        frame_ms: how long each frame shows [ms].
        last_frame_ms: how long the last frame shows before the loop
            starts again [ms].

    Raises FileNotFoundError / ValueError (with a one-line message) for a
    folder that holds no finished run, a run with no on-surface
    observation, or a bad ``frames``.
    """
    from drake_tactile.gpis import GPImplicitSurface
    from drake_tactile.run import SURFACE_PNG_CHORD, run_surface
    from drake_tactile.scenario import scenario_object
    from drake_tactile.show import extraction_bounds

    run_dir, out_path = Path(run_dir), Path(out_path)
    if out_path.suffix.lower() != ".gif":
        raise ValueError(f"the animation is a GIF: give a .gif path, not {out_path}")
    scenario, record, points, targets = _load(run_dir)
    chosen = _pick_frames(_states(record, targets), frames)
    obj = scenario_object(scenario)
    bounds = extraction_bounds(scenario, obj)
    params = scenario.gp.model_params()
    meshes = []
    for n, _, _ in chosen:
        # The GP's observations are in insertion order: its first n are the
        # model the run had after n of them.
        gp = GPImplicitSurface(**params)
        gp.add(points[:n], targets[:n])
        meshes.append(run_surface(scenario, gp, bounds))
    true_mesh = obj.triangle_mesh(SURFACE_PNG_CHORD)
    limits = _cube(meshes, true_mesh[0])
    prior = 1.0 / scenario.gp.length_scale
    images = [
        _render(
            mesh,
            true_mesh,
            points[:n][targets[:n] == 0.0],
            prior,
            limits,
            _title(scenario.name, n, travel, time_s),
            figsize,
            dpi,
        )
        for mesh, (n, travel, time_s) in zip(meshes, chosen, strict=True)
    ]
    from PIL import Image

    # One adaptive palette per frame, without dithering (smaller, and the
    # same bytes for the same pictures).
    palette = [
        image.quantize(256, method=Image.Quantize.MEDIANCUT, dither=Image.Dither.NONE)
        for image in images
    ]
    out_path.parent.mkdir(parents=True, exist_ok=True)
    palette[0].save(
        out_path,
        save_all=True,
        append_images=palette[1:],
        duration=[frame_ms] * (len(palette) - 1) + [last_frame_ms],
        loop=0,
        optimize=False,
        disposal=1,
    )
    return Animation(
        path=out_path,
        n_points=tuple(int(n) for n, _, _ in chosen),
        n_vertices=tuple(len(m.vertices) for m in meshes),
        travel_m=tuple(float(t) for _, t, _ in chosen),
        time_s=tuple(None if t is None else float(t) for _, _, t in chosen),
    )
