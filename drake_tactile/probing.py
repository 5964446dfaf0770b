"""Point-probing baselines of Fig. 3e/f: random and active touch probing.

The paper compares its path querying with touch probing (refs. [3], [4], [6])
under a travel-cost model biased in favour of probing (section VII-A): the
robot travels straight from one sampling point to the next, even through the
object, plus ``lift_cost`` = 20 cm for the lift-off and touch-down of each
sample. This module simulates that model on a ground-truth object:

- ``mode="random"``: each target is a uniformly random point of the true
  surface (``obj.sample_surface``, support face excluded);
- ``mode="active"``: each target is the vertex of maximal GP variance on the
  current estimated surface (``surface.extract_surface``), i.e. the
  maximum of the acquisition (9) (ref. [3]); random while there is no
  surface yet.

A touch at target t adds the on-surface point x = ``obj.closest_point(t)``
(GP target 0) and, like a real approach that senses free space until
contact, one free-space point (GP target 1) ``free_offset`` back along the
approach: along ``-approach_direction`` when given (e.g. (0, 0, -1) for
top-down probing), otherwise along the true outward surface normal at x (the
gradient of ``obj.signed_distance``, by central differences). The free point
is kept only where it really is free (signed distance >= offset / 4); its
offset is halved up to three times before it is dropped (e.g. on a box side
face under top-down probing, or inside a bowl).

Travel: with x_0 = ``start`` (x_0 = x_1 when None, so the first probe costs
only ``lift_cost``), travel_k = sum_{i <= k} (|x_i - x_{i-1}| + lift_cost).

No pydrake import; deterministic for a seed.
"""

from __future__ import annotations

import dataclasses as dc

import numpy as np

from drake_tactile.gpis import GPImplicitSurface
from drake_tactile.surface import extract_surface, uncertainty_measure

__all__ = [
    "LIFT_COST",
    "PROBING_MARGIN",
    "ProbingResult",
    "probing_bounds",
    "run_point_probing",
]

# The paper's extra travel per probe for lift-off and touch-down [m].
LIFT_COST = 0.2
# Probing estimates are extracted in the object's bounds grown by this [m].
PROBING_MARGIN = 0.15


def probing_bounds(obj) -> np.ndarray:
    """(2, 3) the box a probing estimate is extracted in: the object's
    bounds grown by :data:`PROBING_MARGIN`."""
    lower, upper = np.asarray(obj.bounds, dtype=float).reshape(2, 3)
    return np.vstack([lower - PROBING_MARGIN, upper + PROBING_MARGIN])


@dc.dataclass
class ProbingResult:
    """Per-probe records of :func:`run_point_probing` (k probes).

    Attributes:
        travel_m: (k,) cumulative travel after each probe [m].
        n_points: (k,) GP data points (surface + free) after each probe.
        uncertainty: (k,) U of eq. (8) after each probe; nan where not
            evaluated (or no surface).
        hausdorff: (k,) Hausdorff surface error [m]; nan where not evaluated.
        p95: (k,) 95th-percentile surface error [m]; nan where not evaluated.
        mean: (k,) mean surface error [m]; nan where not evaluated.
        points: (k, 3) the touched surface points.
        targets: (k, 3) the chosen targets (random surface points, or the
            maximum-variance mesh vertices).
        active: (k,) bool, whether the target came from the GP (active mode
            with a surface) rather than a random draw.
        gp: the final GP model (not compared).
    """

    travel_m: np.ndarray
    n_points: np.ndarray
    uncertainty: np.ndarray
    hausdorff: np.ndarray
    p95: np.ndarray
    mean: np.ndarray
    points: np.ndarray
    targets: np.ndarray
    active: np.ndarray
    gp: object = dc.field(default=None, repr=False, compare=False)

    def __len__(self) -> int:
        return int(self.travel_m.shape[0])


def _outward_normal(obj, x: np.ndarray, h: float = 1e-5) -> np.ndarray:
    """The gradient of the true signed distance at x (3,), normalised."""
    offsets = np.vstack([np.eye(3) * h, -np.eye(3) * h])
    d = np.asarray(obj.signed_distance(x[None, :] + offsets), dtype=float)
    g = (d[:3] - d[3:]) / (2.0 * h)
    norm = float(np.linalg.norm(g))
    if not np.isfinite(norm) or norm <= 1e-12:
        return np.zeros(3)
    return g / norm


def _free_point(obj, x, back, offset):
    """A free-space point x + s back (s = offset, offset/2, ...), or None."""
    if not np.any(back):
        return None
    s = float(offset)
    for _ in range(4):
        q = x + s * back
        if float(np.asarray(obj.signed_distance(q[None, :]))[0]) >= 0.25 * s:
            return q
        s *= 0.5
    return None


def _default_bounds(obj) -> np.ndarray:
    b = np.asarray(obj.bounds, dtype=float).reshape(2, 3)
    margin = 0.2 * float(np.max(b[1] - b[0])) + 0.02
    return np.vstack([b[0] - margin, b[1] + margin])


def _random_target(obj, rng) -> np.ndarray:
    return np.asarray(obj.sample_surface(1, rng), dtype=float).reshape(3)


def _active_target(obj, gp, mesh):
    """The maximal-variance vertex whose true closest point is not support."""
    V = np.asarray(mesh.vertices, dtype=float)
    var = mesh.variance
    var = np.asarray(gp.variance(V) if var is None else var, dtype=float)
    var = np.where(np.isfinite(var), var, -np.inf)
    if getattr(obj, "support_height", None) is not None:
        closest = np.asarray(obj.closest_point(V), dtype=float)
        on_support = np.asarray(obj.is_support(closest, 1e-6), dtype=bool)
        var = np.where(on_support, -np.inf, var)
    if not np.any(np.isfinite(var)):
        return None
    return V[int(np.argmax(var))].copy()


def run_point_probing(
    obj,
    *,
    mode: str = "random",
    n_probes: int = 40,
    seed: int = 0,
    gp_params: dict | None = None,
    bounds=None,
    resolution=24,
    approach_direction=None,
    start=None,
    lift_cost: float = 0.2,
    eval_every: int = 1,
    metrics: bool = True,
    metrics_every: int | None = None,
    samples_per_m2: float | None = None,
    z_min: float | None = None,
    free_offset: float = 0.03,
    narrow_band: bool = True,
) -> ProbingResult:
    """Runs random or active touch probing on a ground-truth object.

    Args:
        obj: a ground-truth object (``objects.GroundTruthObject``).
        mode: ``"random"`` or ``"active"``, see the module docstring.
        n_probes: the number of touches.
        seed: seeds the random targets (``numpy.random.default_rng``) and the
            surface-error sampling.
        gp_params: keyword arguments of ``GPImplicitSurface``; defaults to the
            paper's ``length_scale=0.2, noise_std=0.3``.
        bounds: (2, 3) surface-extraction box; defaults to ``obj.bounds``
            grown by 20 % of its largest extent + 2 cm.
        resolution: grid spacing [m] (float) or node count (int) for
            ``extract_surface``.
        approach_direction: (3,) fixed touch approach direction, or None for
            approaching along the true surface normal.
        start: (3,) the robot's position before the first probe, or None.
        lift_cost: extra travel per sample for lift-off and touch-down [m].
        eval_every: evaluate U and the surface error every this many probes
            (and after the last one).
        metrics: also evaluate ``metrics.surface_error`` (Hausdorff etc.).
        metrics_every: evaluate the surface error only every this many probes
            (and after the last one); a multiple of ``eval_every`` is natural.
            Defaults to ``eval_every``.
        samples_per_m2: surface-error sampling density (the metrics module's
            default when None); z_min: score only above this height.
        free_offset: distance of the free-space point from the touch [m].
        narrow_band: passed to ``extract_surface``.

    Returns:
        A :class:`ProbingResult` with one row per probe.
    """
    if mode not in ("random", "active"):
        raise ValueError(f"mode must be 'random' or 'active', got {mode!r}")
    n_probes = int(n_probes)
    if n_probes < 0:
        raise ValueError(f"n_probes must be >= 0, got {n_probes}")
    eval_every = int(eval_every)
    if eval_every < 1:
        raise ValueError(f"eval_every must be >= 1, got {eval_every}")
    metrics_every = eval_every if metrics_every is None else int(metrics_every)
    if metrics_every < 1:
        raise ValueError(f"metrics_every must be >= 1, got {metrics_every}")
    density = {} if samples_per_m2 is None else {"samples_per_m2": samples_per_m2}
    if not np.isfinite(lift_cost) or lift_cost < 0.0:
        raise ValueError(f"lift_cost must be finite and >= 0, got {lift_cost}")
    back = None
    if approach_direction is not None:
        a = np.asarray(approach_direction, dtype=float).reshape(3)
        norm = float(np.linalg.norm(a))
        if not np.isfinite(norm) or norm <= 1e-12:
            raise ValueError("approach_direction must be nonzero and finite")
        back = -a / norm
    params = {"length_scale": 0.2, "noise_std": 0.3}
    if gp_params:
        params.update(gp_params)
    bounds = _default_bounds(obj) if bounds is None else np.asarray(bounds, float)
    surface_error = None
    if metrics:
        from drake_tactile.metrics import surface_error  # lazy: optional floor

    rng = np.random.default_rng(seed)
    gp = GPImplicitSurface(**params)

    travel = np.zeros(n_probes)
    n_points = np.zeros(n_probes, dtype=np.int64)
    uncertainty = np.full(n_probes, np.nan)
    hausdorff = np.full(n_probes, np.nan)
    p95 = np.full(n_probes, np.nan)
    mean = np.full(n_probes, np.nan)
    points = np.zeros((n_probes, 3))
    targets = np.zeros((n_probes, 3))
    active = np.zeros(n_probes, dtype=bool)

    x_prev = None if start is None else np.asarray(start, dtype=float).reshape(3)
    total = 0.0
    mesh = None  # the surface of the current GP, when already extracted
    for k in range(n_probes):
        target = None
        if mode == "active" and gp.num_points > 0:
            if mesh is None:
                mesh = extract_surface(
                    gp, bounds, resolution, narrow_band=narrow_band, with_variance=True
                )
            if not mesh.is_empty:
                target = _active_target(obj, gp, mesh)
        active[k] = target is not None
        if target is None:
            target = _random_target(obj, rng)
        x = np.asarray(obj.closest_point(target[None, :]), dtype=float).reshape(3)

        if x_prev is None:
            x_prev = x
        total += float(np.linalg.norm(x - x_prev)) + float(lift_cost)
        x_prev = x

        direction = _outward_normal(obj, x) if back is None else back
        q = _free_point(obj, x, direction, free_offset)
        if q is None:
            gp.add(x[None, :], np.zeros(1))
        else:
            gp.add(np.vstack([x, q]), np.array([0.0, 1.0]))
        mesh = None

        travel[k] = total
        n_points[k] = gp.num_points
        points[k] = x
        targets[k] = target
        if (k + 1) % eval_every == 0 or k == n_probes - 1:
            mesh = extract_surface(
                gp, bounds, resolution, narrow_band=narrow_band, with_variance=True
            )
            if not mesh.is_empty:
                uncertainty[k] = float(uncertainty_measure(mesh))
                due = (k + 1) % metrics_every == 0 or k == n_probes - 1
                if surface_error is not None and due:
                    err = surface_error(
                        mesh,
                        obj,
                        ignore_support=True,
                        z_min=z_min,
                        seed=seed,
                        **density,
                    )
                    hausdorff[k] = float(err.hausdorff)
                    p95[k] = float(err.p95)
                    mean[k] = float(err.mean)

    return ProbingResult(
        travel_m=travel,
        n_points=n_points,
        uncertainty=uncertainty,
        hausdorff=hausdorff,
        p95=p95,
        mean=mean,
        points=points,
        targets=targets,
        active=active,
        gp=gp,
    )
