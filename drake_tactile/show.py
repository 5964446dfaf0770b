"""Look at a finished run again, without re-simulating it.

``show(run_dir)`` serves two things on this machine:

- a live Meshcat with the run's final learned surface (coloured by its GP
  variance, red high, blue low, as during the run) beside the true object
  (moved aside along +x by its extent plus a margin, grey), and the
  tactile points on the learned one (on-surface dark, free-space light);
- the reachable part of the true object the run did not learn, as orange
  points on it (:mod:`drake_tactile.coverage`);
- the variance legend (``/legend``: the colour bar from blue, 0, to red,
  the prior variance 1/l, its text, and a black mark at the learned
  surface's largest variance), as during the run;
- the run's ``meshcat.html`` recording, replayable offline, over a small
  HTTP server (when the run was made with Meshcat).

Everything comes from the run folder: ``scenario.yaml`` (or the scenario in
``run.json``), ``data.npz`` for the GP's observations and
``meshcat.html``.
"""

from __future__ import annotations

import functools
import http.server
import json
import threading
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from drake_tactile.gpis import GPImplicitSurface
from drake_tactile.scenario import Scenario, load_scenario, scenario_object

PREFIX = "/drake_tactile_show"


def _scenario(run_dir: Path) -> Scenario:
    if (run_dir / "scenario.yaml").exists():
        return load_scenario(run_dir / "scenario.yaml")
    if (run_dir / "run.json").exists():
        from pydrake.common.yaml import yaml_dump

        record = json.loads((run_dir / "run.json").read_text())
        return load_scenario(yaml_dump(record["scenario"]))
    raise FileNotFoundError(f"no run in {run_dir} (no scenario.yaml or run.json)")


def _serve(directory: Path, host: str):
    """An HTTP server for ``directory`` on a free port, in a daemon thread."""
    handler = functools.partial(
        http.server.SimpleHTTPRequestHandler, directory=str(directory)
    )
    handler.log_message = lambda *args, **kwargs: None  # quiet
    server = http.server.ThreadingHTTPServer((host, 0), handler)
    threading.Thread(target=server.serve_forever, daemon=True).start()
    return server


def extraction_bounds(scenario: Scenario, obj) -> np.ndarray:
    """(2, 3) the box a run extracted its surface in: the GP's workspace
    for a sliding run (the GP estimator's and the run's final box), the
    object's :func:`~drake_tactile.probing.probing_bounds` for a probing
    run."""
    from drake_tactile.probing import probing_bounds
    from drake_tactile.scenario import PROBING_STRATEGIES

    if scenario.strategy.kind in PROBING_STRATEGIES:
        return probing_bounds(obj)
    return np.array([scenario.gp.workspace_lower, scenario.gp.workspace_upper])


@dataclass(frozen=True)
class ShownRun:
    """What :func:`show` draws, computed from a run folder alone."""

    scenario: Scenario
    obj: object  # the true object (GroundTruthObject), where it was
    mesh: object  # the learned surface (SurfaceMesh) the run's data give
    points: np.ndarray  # the GP's observations
    targets: np.ndarray
    true_vertices: np.ndarray  # the true object, moved aside by ``aside``
    true_faces: np.ndarray
    aside: np.ndarray
    unlearned: np.ndarray  # reachable true points not learned, moved aside
    length_scale: float  # the GP's, the run's final surface's (gp.refit_length_scales)


def final_length_scale(run_dir: Path, scenario: Scenario) -> float:
    """The length scale of a run's final surface: run.json's
    ``final_length_scale_m``, else (a run from before it, or none written)
    the scenario's."""
    try:
        record = json.loads((Path(run_dir) / "run.json").read_text())
        value = record["summary"]["final_length_scale_m"]
    except (OSError, ValueError, KeyError, TypeError):
        return scenario.gp.length_scale
    return float(value) if value else scenario.gp.length_scale


def shown_run(run_dir: str | Path) -> ShownRun:
    """The layers of a finished run (:class:`ShownRun`). Raises
    FileNotFoundError / ValueError for a folder that holds no run."""
    from drake_tactile.coverage import unlearned_points
    from drake_tactile.run import run_surface, scenario_reach

    run_dir = Path(run_dir)
    scenario = _scenario(run_dir)
    if not (run_dir / "data.npz").exists():
        raise FileNotFoundError(f"no data.npz in {run_dir}: the run wrote no results")
    with np.load(run_dir / "data.npz") as data:
        points, targets = data["points"], data["targets"]
    length_scale = final_length_scale(run_dir, scenario)
    gp = GPImplicitSurface(
        **{**scenario.gp.model_params(), "length_scale": length_scale}
    )
    gp.add(points, targets)
    obj = scenario_object(scenario)
    mesh = run_surface(scenario, gp, extraction_bounds(scenario, obj))
    V, F = obj.triangle_mesh()
    lower, upper = obj.bounds
    aside = np.array([1.3 * float(upper[0] - lower[0]) + 0.05, 0.0, 0.0])
    unlearned = unlearned_points(
        obj, scenario_reach(scenario), points, targets, seed=scenario.seed
    )
    return ShownRun(
        scenario,
        obj,
        mesh,
        points,
        targets,
        V + aside,
        F,
        aside,
        unlearned + aside,
        length_scale,
    )


def show(run_dir: str | Path, *, host: str = "localhost"):
    """Draws the run in ``run_dir`` into a new Meshcat and serves its
    recording; returns ``(meshcat, recording_url or None, server or None)``.
    Raises FileNotFoundError / ValueError for a folder that holds no run."""
    from pydrake.geometry import Meshcat, MeshcatParams, Rgba
    from pydrake.perception import BaseField, Fields, PointCloud

    from drake_tactile.systems.visualizer import (
        LEGEND,
        draw_variance_legend,
        legend_frame,
        mark_pose,
        show_unlearned,
        variance_colors,
    )

    run_dir = Path(run_dir)
    shown = shown_run(run_dir)
    mesh, aside = shown.mesh, shown.aside
    points, targets = shown.points, shown.targets
    V, F = shown.true_vertices, shown.true_faces
    lower, upper = shown.obj.bounds

    meshcat = Meshcat(MeshcatParams(host=host))
    meshcat.SetTriangleMesh(
        f"{PREFIX}/true_object", V.T, F.T, Rgba(0.72, 0.72, 0.76, 1.0)
    )
    show_unlearned(meshcat, shown.unlearned, path=f"{PREFIX}/unlearned")
    if not mesh.is_empty:
        meshcat.SetTriangleColorMesh(
            f"{PREFIX}/learned_surface",
            np.asfortranarray(mesh.vertices.T, dtype=float),
            np.asfortranarray(mesh.faces.T, dtype=np.int32),
            np.asfortranarray(variance_colors(mesh.variance, 1.0 / shown.length_scale)),
        )
    for name, target, rgba in (
        ("surface_points", 0.0, Rgba(0.1, 0.1, 0.1, 1.0)),
        ("free_points", 1.0, Rgba(0.85, 0.85, 0.85, 1.0)),
    ):
        chosen = points[targets == target]
        cloud = PointCloud(len(chosen), Fields(BaseField.kXYZs))
        cloud.mutable_xyzs()[:] = chosen.T
        meshcat.SetObject(f"{PREFIX}/{name}", cloud, point_size=0.006, rgba=rgba)
    centre = 0.5 * (lower + upper) + 0.5 * aside
    size = float(np.max(upper - lower)) + float(aside[0])
    camera = (centre + size * np.array([0.1, -1.3, 0.8]), centre)
    meshcat.SetCameraPose(*camera)
    prior = 1.0 / shown.length_scale
    frame = legend_frame(lower, upper + aside, *camera)
    draw_variance_legend(meshcat, frame, prior)
    if not mesh.is_empty:
        meshcat.SetTransform(
            f"{LEGEND}/max", mark_pose(frame, prior, float(np.max(mesh.variance)))
        )
        meshcat.SetProperty(f"{LEGEND}/max", "visible", True)

    url, server = None, None
    if (run_dir / "meshcat.html").exists():
        server = _serve(run_dir, host)
        url = f"http://{host}:{server.server_address[1]}/meshcat.html"
    return meshcat, url, server
