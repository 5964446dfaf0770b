"""Surface error between an estimated mesh and the ground-truth object.

``surface_error(mesh, obj)`` measures both directions on dense samples:

* estimate -> truth: the estimated mesh's vertices plus area-uniform samples
  on its triangles, each scored by the exact ``|obj.signed_distance|``;
* truth -> estimate: area-uniform samples of the true surface, each scored by
  the exact distance to the estimated triangle mesh (libigl's
  ``point_mesh_squared_distance``, an AABB tree over the triangles).

``hausdorff`` is the larger of the two directed maxima (the paper's
Hausdorff metric, Fig. 3f); ``p95`` and ``mean`` pool the point distances of
both directions.

Filters

* ``ignore_support`` (default): when the object stands on a support plane,
  estimate points lower than ``support_band`` (1 cm, :data:`SUPPORT_BAND`)
  above ``obj.support_height`` are dropped (the floor/table is never
  explored, so the estimate's closure there is not scored), and true samples
  exclude the support face.
* ``z_min``: additionally keep only points with ``z >= z_min`` in both
  directions (e.g. the part of the bowl above the paper's ``z_limit``).

The filters select *query points*; the target of each direction is always
the whole other surface.  An empty estimated mesh (no triangles) gives all
``nan`` fields, as does a direction left with no points after filtering for
its own field and ``hausdorff``; callers write ``nan`` as JSON ``null``
(see :meth:`SurfaceError.as_dict`).  Deterministic for a given ``seed``.
"""

from __future__ import annotations

import dataclasses
import math

import igl
import numpy as np

from .geometry import face_areas, sample_triangles

__all__ = [
    "DEFAULT_SAMPLES_PER_M2",
    "SUPPORT_BAND",
    "SurfaceError",
    "distance_to_mesh",
    "estimate_samples",
    "mesh_arrays",
    "sample_count",
    "surface_error",
    "true_area",
    "true_normal",
]

DEFAULT_SAMPLES_PER_M2 = 1.0e5
"""Sample density of both surfaces (about one point per 3.2 mm square)."""

SUPPORT_BAND = 0.01
"""Height band [m] above the support plane excluded from the estimate."""

_MIN_SAMPLES = 2000
_MAX_SAMPLES = 400_000


@dataclasses.dataclass(frozen=True)
class SurfaceError:
    hausdorff: float  # max of the two directed distances [m]
    p95: float  # 95th percentile of the pooled point distances [m]
    mean: float  # mean of the pooled distances [m]
    estimate_to_truth: float  # directed Hausdorff: estimated mesh -> true surface
    truth_to_estimate: float  # directed: true surface -> estimated mesh

    def as_dict(self) -> dict[str, float | None]:
        """Field dict with ``nan`` mapped to ``None`` (JSON ``null``)."""
        return {
            f.name: (None if math.isnan(v) else float(v))
            for f in dataclasses.fields(self)
            for v in [getattr(self, f.name)]
        }

    @classmethod
    def nan(cls) -> SurfaceError:
        n = float("nan")
        return cls(n, n, n, n, n)


def mesh_arrays(mesh) -> tuple[np.ndarray, np.ndarray]:
    """(V, F) arrays of a mesh object (``vertices``, ``faces``) or a tuple."""
    if hasattr(mesh, "vertices") and hasattr(mesh, "faces"):
        V, F = mesh.vertices, mesh.faces
    else:
        V, F = mesh
    V = np.asarray(V, dtype=float).reshape(-1, 3)
    F = np.asarray(F, dtype=np.int64).reshape(-1, 3)
    return V, F


def sample_count(area: float, density: float) -> int:
    """Samples for a surface of ``area`` at ``density``, clamped to a range."""
    n = int(math.ceil(area * density)) if area > 0 else 0
    return int(min(_MAX_SAMPLES, max(_MIN_SAMPLES, n))) if n > 0 else 0


def true_area(obj) -> float:
    """The object's surface area (from its mesh where it has no formula)."""
    try:
        return float(obj.area)
    except (AttributeError, NotImplementedError):
        V, F = obj.triangle_mesh()
        return float(face_areas(V, F).sum())


def estimate_samples(
    V,
    F,
    rng,
    samples_per_m2: float,
    *,
    support_height=None,
    z_min=None,
    band=SUPPORT_BAND,
) -> np.ndarray:
    """The points an estimated mesh (V, F) is scored at: its used vertices
    and area-uniform samples on its triangles (drawn from ``rng``), less
    those within ``band`` above ``support_height`` or below ``z_min``."""
    used = np.unique(F)
    points = [V[used]]
    n = sample_count(float(face_areas(V, F).sum()), samples_per_m2)
    if n:
        points.append(sample_triangles(V, F, n, rng))
    E = np.concatenate(points)
    keep = np.ones(len(E), dtype=bool)
    if support_height is not None:
        keep &= E[:, 2] >= support_height + band
    if z_min is not None:
        keep &= E[:, 2] >= z_min
    return E[keep]


def distance_to_mesh(points, V, F) -> np.ndarray:
    """(m,) distance of ``points`` to the triangle mesh (V, F) (libigl's
    AABB tree); to its used vertices when every triangle is degenerate."""
    P = np.ascontiguousarray(np.asarray(points, dtype=float).reshape(-1, 3))
    if not len(P):
        return np.zeros(0)
    target = F if face_areas(V, F).sum() > 0 else np.unique(F).reshape(-1, 1)
    sq, _, _ = igl.point_mesh_squared_distance(P, V, target)
    return np.sqrt(sq)


def surface_error(
    mesh,
    obj,
    *,
    ignore_support: bool = True,
    z_min: float | None = None,
    samples_per_m2: float = DEFAULT_SAMPLES_PER_M2,
    seed: int = 0,
    support_band: float = SUPPORT_BAND,
) -> SurfaceError:
    """Hausdorff / p95 / mean distance between ``mesh`` and ``obj``.

    ``mesh`` is anything with ``vertices (V,3)`` and ``faces (F,3)`` (e.g.
    ``surface.SurfaceMesh``) or a ``(V, F)`` tuple; ``obj`` a
    :class:`drake_tactile.objects.GroundTruthObject`.  See the module
    docstring for the sampling and the filters.
    """
    if not samples_per_m2 > 0:
        raise ValueError(f"samples_per_m2 must be positive, got {samples_per_m2!r}")
    V, F = mesh_arrays(mesh)
    if len(F) == 0 or len(V) == 0:
        return SurfaceError.nan()
    rng = np.random.default_rng(seed)
    sh = obj.support_height if ignore_support else None
    E = estimate_samples(
        V, F, rng, samples_per_m2, support_height=sh, z_min=z_min, band=support_band
    )
    d_et = np.abs(obj.signed_distance(E)) if len(E) else np.zeros(0)
    n_true = sample_count(true_area(obj), samples_per_m2)
    T = obj.sample_surface(n_true, rng, include_support=not ignore_support)
    if z_min is not None:
        T = T[T[:, 2] >= z_min]
    d_te = distance_to_mesh(T, V, F)

    e2t = float(d_et.max()) if len(d_et) else float("nan")
    t2e = float(d_te.max()) if len(d_te) else float("nan")
    pooled = np.concatenate([d_et, d_te])
    if len(pooled):
        p95 = float(np.percentile(pooled, 95))
        mean = float(pooled.mean())
    else:
        p95 = mean = float("nan")
    haus = max(e2t, t2e) if not (math.isnan(e2t) or math.isnan(t2e)) else float("nan")
    return SurfaceError(
        hausdorff=haus,
        p95=p95,
        mean=mean,
        estimate_to_truth=e2t,
        truth_to_estimate=t2e,
    )


def true_normal(obj, points, step: float = 1e-5) -> np.ndarray:
    """(m, 3) outward unit normals of ``obj`` at (or near) ``points``.

    The normalised central-difference gradient of the object's exact signed
    distance, evaluated at the closest surface points.
    """
    P = np.asarray(obj.closest_point(np.atleast_2d(points)), dtype=float)
    g = np.zeros_like(P)
    for k in range(3):
        e = np.zeros(3)
        e[k] = step
        g[:, k] = (obj.signed_distance(P + e) - obj.signed_distance(P - e)) / (2 * step)
    norm = np.linalg.norm(g, axis=1, keepdims=True)
    return g / np.where(norm > 0, norm, 1.0)


def surface_path_length(
    obj, start, goal, *, resolution: float = 0.003, rings: int = 2
) -> float:
    """Shortest path length on the true surface between two points [m].

    Dijkstra on a fine tessellation of the object (its ``triangle_mesh``,
    split to edges no longer than ``resolution``), between the vertices
    nearest the two points' closest surface points. Each vertex is joined to
    every vertex within ``rings`` edge rings by a straight chord, so the path
    is not confined to the mesh edges' directions (a pure edge path
    overestimated a quarter great circle of a 15 cm sphere by 10 %; with two
    rings the error was 0.1 %, the chords running just inside the surface).
    The support face is part of the surface.
    """
    from scipy.sparse import coo_matrix, identity
    from scipy.sparse.csgraph import dijkstra
    from scipy.spatial import cKDTree

    V, F = obj.triangle_mesh()
    V, F = _split_long_edges(np.asarray(V, float), np.asarray(F, np.int64), resolution)
    n = len(V)
    ring = (igl.adjacency_matrix(F) > 0).astype(np.int8)
    reach = identity(n, dtype=np.int8, format="csr") + ring
    near = reach
    for _ in range(rings - 1):
        near = ((near @ reach) > 0).astype(np.int8)
    near = near.tocoo()
    keep = near.row < near.col
    i, j = near.row[keep], near.col[keep]
    w = np.linalg.norm(V[i] - V[j], axis=1)
    graph = coo_matrix((w, (i, j)), shape=(n, n)).tocsr()
    ends = obj.closest_point(np.array([start, goal], dtype=float))
    _, (a, b) = cKDTree(V).query(ends)
    return float(dijkstra(graph, directed=False, indices=int(a))[int(b)])


def _split_long_edges(V, F, max_edge: float, max_rounds: int = 12):
    """Splits every triangle into four at its edge midpoints
    (``igl.upsample``) until all edges are <= max_edge."""
    for _ in range(max_rounds):
        if np.linalg.norm(V[F] - V[np.roll(F, -1, axis=1)], axis=2).max() <= max_edge:
            break
        V, F = igl.upsample(V, F, 1)
    return V, F
