"""How much of the object's reachable surface a run has learned, and the
standard shape scores (F-score, Chamfer distance) of its learned surface.

U (8) averages the GP variance over the surface that has been *extracted*;
where the robot never went the mean stays near its prior, no surface is
extracted and the region drops out of U instead of raising it. Coverage
scores the true object instead, so an untouched part counts against a run.

Reachable (:func:`reachable`). A true surface point ``p`` with outward
normal ``n`` is reachable when the probe touching there, its centre at
``c = p + r n`` (``r`` the probe radius), could be there:

* ``p`` and ``c`` lie inside the scenario's workspace box (``gp.workspace``:
  the region the robot reaches and the surface is extracted in);
* ``c`` lies inside the height band ``robot.min_tip_height`` ..
  ``robot.max_tip_height`` (when set) and ``p`` at or above the range
  restriction ``strategy.z_limit`` (31)-(32) (when set);
* the probe there is clear of the object: ``signed_distance(c) >=``
  :data:`CLEARANCE` ``r`` (a hollow narrower than the probe is not
  reachable);
* ``p`` is not on the support face (the floor or table face is never
  explored; :meth:`GroundTruthObject.sample_surface` leaves it out).

The arm's own links and joint limits are not modelled: the workspace box is
the scenario's statement of where the robot reaches.

Learned (:func:`first_touch_index`). A reachable point is learned once a
contact (a GP observation with target 0, eq. (1)) lies within
``touch_radius`` of it; coverage is the learned share of the reachable area
(the samples are uniform by area). Because the GP's data are kept in the
order they came, the index of the first contact within the radius gives the
coverage after any number of observations, hence a coverage curve against
travel at no extra cost (:func:`coverage_after`). The radius is
:data:`TOUCH_RADIUS`, 5 cm, a quarter of the paper's length scale, the same
for every scenario; docs/decisions.md ("Coverage") gives the measurements
it was chosen on.

Shape scores (:func:`shape_scores`), as in published tactile reconstruction
work: with ``tau`` a tolerance, *precision* is the share of the learned
surface (area-uniform samples plus its vertices, those above the support
band and ``z_min`` as in :func:`drake_tactile.metrics.surface_error`)
within ``tau`` of the true surface, *recall* the share of the reachable true
surface within ``tau`` of the learned one, and the F-score their harmonic
mean. The Chamfer distance is the mean of the two directed mean distances
(learned -> true, reachable true -> learned), in metres.

Pure numpy / scipy / libigl (no Drake); deterministic for a given ``seed``.
"""

from __future__ import annotations

import dataclasses as dc
import math

import numpy as np
from scipy.spatial import cKDTree

from .metrics import (
    DEFAULT_SAMPLES_PER_M2,
    SUPPORT_BAND,
    distance_to_mesh,
    estimate_samples,
    mesh_arrays,
    sample_count,
    true_area,
    true_normal,
)

__all__ = [
    "CLEARANCE",
    "F_SCORE_TOLERANCES",
    "TOUCH_RADIUS",
    "Reach",
    "ReachableSurface",
    "RunCoverage",
    "ShapeScores",
    "coverage_after",
    "first_touch_index",
    "reach_of",
    "reachable",
    "reachable_mask",
    "score_run",
    "shape_scores",
    "unlearned_points",
]

CLEARANCE = 0.9
"""The probe at a reachable point may come this fraction of its radius close
to the object (1 would ask for exact tangency, which numerics break)."""

TOUCH_RADIUS = 0.05
"""A true point is learned once a contact lies within this distance [m] of
it: a quarter of the paper's length scale l = 0.2 m, and fixed, so that
runs with another l are judged by the same measure (docs/decisions.md,
"Coverage")."""

F_SCORE_TOLERANCES = (0.01, 0.02)
"""The tolerances [m] of the reported F-scores."""


@dc.dataclass(frozen=True)
class Reach:
    """Where the probe can be: what a scenario states before any touch."""

    probe_radius: float
    workspace_lower: np.ndarray
    workspace_upper: np.ndarray
    min_tip_height: float | None = None
    max_tip_height: float | None = None
    z_limit: float | None = None

    def __post_init__(self):
        if not self.probe_radius > 0:
            raise ValueError(f"probe_radius must be positive, got {self.probe_radius}")
        for name in ("workspace_lower", "workspace_upper"):
            value = np.asarray(getattr(self, name), dtype=float).reshape(3)
            object.__setattr__(self, name, value)


@dc.dataclass(frozen=True)
class ReachableSurface:
    """Area-uniform samples of the true surface (support face excluded)."""

    points: np.ndarray  # (m, 3)
    normals: np.ndarray  # (m, 3) outward
    reachable: np.ndarray  # (m,) bool

    @property
    def reachable_points(self) -> np.ndarray:
        return self.points[self.reachable]

    @property
    def reachable_fraction(self) -> float:
        return float(self.reachable.mean()) if len(self.reachable) else 0.0


def _inside(P: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    return np.all((P >= lower) & (P <= upper), axis=1)


def reachable_mask(obj, points, normals, reach: Reach) -> np.ndarray:
    """(m,) bool: which surface ``points`` (with outward ``normals``) the
    probe can touch (the module docstring's definition)."""
    P = np.atleast_2d(np.asarray(points, dtype=float))
    N = np.atleast_2d(np.asarray(normals, dtype=float))
    r = float(reach.probe_radius)
    C = P + r * N
    ok = _inside(P, reach.workspace_lower, reach.workspace_upper)
    ok &= _inside(C, reach.workspace_lower, reach.workspace_upper)
    if reach.min_tip_height is not None:
        ok &= C[:, 2] >= reach.min_tip_height
    if reach.max_tip_height is not None:
        ok &= C[:, 2] <= reach.max_tip_height
    if reach.z_limit is not None:
        ok &= P[:, 2] >= reach.z_limit
    if ok.any():
        clear = np.asarray(obj.signed_distance(C[ok]), dtype=float) >= CLEARANCE * r
        ok[np.flatnonzero(ok)] = clear
    return ok


def reachable(
    obj,
    reach: Reach,
    *,
    samples_per_m2: float = DEFAULT_SAMPLES_PER_M2,
    seed: int = 0,
) -> ReachableSurface:
    """Samples ``obj``'s surface by area and marks the reachable samples."""
    rng = np.random.default_rng(seed)
    P = obj.sample_surface(sample_count(true_area(obj), samples_per_m2), rng)
    if not len(P):
        empty = np.zeros((0, 3))
        return ReachableSurface(empty, empty, np.zeros(0, dtype=bool))
    N = true_normal(obj, P)
    return ReachableSurface(P, N, reachable_mask(obj, P, N, reach))


def first_touch_index(points, observations, targets, radius: float) -> np.ndarray:
    """(m,) int: for each of ``points``, the index into ``observations`` of
    the first contact (target 0) within ``radius``; ``len(observations)``
    where none is.

    Coverage after the first ``n`` observations is then the share of points
    whose index is below ``n`` (:func:`coverage_after`).
    """
    P = np.atleast_2d(np.asarray(points, dtype=float))
    X = np.asarray(observations, dtype=float).reshape(-1, 3)
    y = np.asarray(targets, dtype=float).reshape(-1)
    first = np.full(len(P), len(X), dtype=np.int64)
    contacts = np.flatnonzero(y == 0.0)
    if not len(P) or not len(contacts):
        return first
    tree = cKDTree(X[contacts])
    for i, near in enumerate(tree.query_ball_point(P, r=float(radius))):
        if near:
            first[i] = contacts[min(near)]
    return first


def coverage_after(first_index: np.ndarray, counts) -> np.ndarray:
    """Coverage (share of the points) after each of ``counts`` observations."""
    first = np.sort(np.asarray(first_index).reshape(-1))
    counts = np.asarray(counts, dtype=np.int64)
    if not len(first):
        return np.full(counts.shape, np.nan)
    return np.searchsorted(first, counts, side="left") / len(first)


@dc.dataclass(frozen=True)
class ShapeScores:
    """F-scores at :data:`F_SCORE_TOLERANCES`, their parts, and the Chamfer
    distance; ``nan`` where a side has no points."""

    precision: tuple[float, ...]
    recall: tuple[float, ...]
    fscore: tuple[float, ...]
    chamfer: float

    def as_dict(self, tolerances=F_SCORE_TOLERANCES) -> dict[str, float | None]:
        """``fscore_2cm``, ``precision_2cm``, ``recall_2cm``, ..., ``chamfer_m``
        (``nan`` as ``None``)."""
        out = {}
        for k, tau in enumerate(tolerances):
            tag = f"{100 * tau:g}cm"
            out[f"fscore_{tag}"] = _or_none(self.fscore[k])
            out[f"precision_{tag}"] = _or_none(self.precision[k])
            out[f"recall_{tag}"] = _or_none(self.recall[k])
        out["chamfer_m"] = _or_none(self.chamfer)
        return out


def _or_none(value) -> float | None:
    """``value`` as a float, ``None`` for ``None`` or ``nan`` (JSON null)."""
    return None if value is None or math.isnan(value) else float(value)


def _fscore(p: float, r: float) -> float:
    if math.isnan(p) or math.isnan(r):
        return math.nan
    return 2 * p * r / (p + r) if p + r > 0 else 0.0


def shape_scores(
    mesh,
    obj,
    truth_points,
    *,
    tolerances=F_SCORE_TOLERANCES,
    z_min: float | None = None,
    samples_per_m2: float = DEFAULT_SAMPLES_PER_M2,
    seed: int = 0,
    support_band: float = SUPPORT_BAND,
) -> ShapeScores:
    """Precision, recall and F-score at each tolerance, and the Chamfer
    distance, of the learned ``mesh`` against ``obj`` (the module docstring).

    ``truth_points`` are the true points recall is measured on (the
    reachable samples of :func:`reachable`).
    """
    V, F = mesh_arrays(mesh)
    T = np.atleast_2d(np.asarray(truth_points, dtype=float)).reshape(-1, 3)
    n_tol = len(tolerances)
    if len(F) == 0 or len(V) == 0:
        recall = tuple(0.0 if len(T) else math.nan for _ in tolerances)
        return ShapeScores((math.nan,) * n_tol, recall, (math.nan,) * n_tol, math.nan)
    E = estimate_samples(
        V,
        F,
        np.random.default_rng(seed),
        samples_per_m2,
        support_height=obj.support_height,
        z_min=z_min,
        band=support_band,
    )
    d_et = np.abs(np.asarray(obj.signed_distance(E), dtype=float)) if len(E) else None
    d_te = distance_to_mesh(T, V, F) if len(T) else None
    precision = tuple(
        math.nan if d_et is None else float(np.mean(d_et <= tau)) for tau in tolerances
    )
    recall = tuple(
        math.nan if d_te is None else float(np.mean(d_te <= tau)) for tau in tolerances
    )
    fscore = tuple(_fscore(p, r) for p, r in zip(precision, recall, strict=True))
    chamfer = (
        math.nan
        if d_et is None or d_te is None
        else 0.5 * (float(d_et.mean()) + float(d_te.mean()))
    )
    return ShapeScores(precision, recall, fscore, chamfer)


def reach_of(scenario, probe_radius: float) -> Reach:
    """The :class:`Reach` a scenario states (its workspace box, height band
    and range restriction) for a probe of ``probe_radius``."""
    return Reach(
        probe_radius=probe_radius,
        workspace_lower=scenario.gp.workspace_lower,
        workspace_upper=scenario.gp.workspace_upper,
        min_tip_height=scenario.robot.min_tip_height,
        max_tip_height=scenario.robot.max_tip_height,
        z_limit=scenario.strategy.z_limit,
    )


@dc.dataclass(frozen=True)
class RunCoverage:
    """A run's coverage figures (:func:`score_run`)."""

    # For run.json's summary: coverage, reachable_fraction,
    # coverage_touch_radius_m and the ShapeScores fields.
    summary: dict
    # Coverage after each sample's observations (None where undefined).
    curve: list
    # (k, 3) reachable true points not learned at the end (for the figures).
    unlearned: np.ndarray


def _touched(obj, reach, observations, targets, touch_radius, seed):
    """The reachable surface and each reachable point's first touch."""
    surface = reachable(obj, reach, seed=seed)
    first = first_touch_index(
        surface.reachable_points, observations, targets, touch_radius
    )
    return surface, first


def unlearned_points(
    obj, reach: Reach, observations, targets, *, touch_radius=TOUCH_RADIUS, seed=0
) -> np.ndarray:
    """(k, 3) the reachable true points no contact came within
    ``touch_radius`` of: :class:`RunCoverage`'s ``unlearned`` alone."""
    surface, first = _touched(obj, reach, observations, targets, touch_radius, seed)
    return surface.reachable_points[first >= len(np.asarray(targets).reshape(-1))]


def score_run(
    obj,
    reach: Reach,
    mesh,
    observations,
    targets,
    counts,
    *,
    touch_radius: float = TOUCH_RADIUS,
    z_min: float | None = None,
    seed: int = 0,
) -> RunCoverage:
    """A run's coverage and shape scores, and its coverage after each of
    ``counts`` observations (one per sample).

    ``observations`` / ``targets`` are the GP's data in the order they came;
    ``mesh`` the final learned surface.
    """
    surface, first = _touched(obj, reach, observations, targets, touch_radius, seed)
    R = surface.reachable_points
    n = len(np.asarray(targets).reshape(-1))
    curve = coverage_after(first, counts)
    final = coverage_after(first, [n])[0]
    scores = shape_scores(mesh, obj, R, z_min=z_min, seed=seed)
    summary = {
        "coverage": _or_none(final),
        "reachable_fraction": _or_none(surface.reachable_fraction),
        "coverage_touch_radius_m": float(touch_radius),
        **scores.as_dict(),
    }
    return RunCoverage(summary, [_or_none(v) for v in curve], R[first >= n])
