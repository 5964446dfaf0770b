"""Zero level set of the GP mean and the uncertainty measure U, eqs. (1), (8).

The estimated surface ``{x : mu_F(x) = 0}`` is extracted with marching cubes
(``skimage.measure.marching_cubes``) on a regular grid. Evaluating the GP mean
is the cost (a 64^3 grid at n = 2000 observations is ~5e8 kernel entries), so
by default the grid is filled coarse-to-fine (``narrow_band=True``):

1. The mean is evaluated exactly on a coarse sub-grid (stride ``s0``, a power
   of two with ``s0 * h <= 0.35 l``).
2. At each finer level (stride halved) node values are first interpolated
   trilinearly from the coarser level. Every cell whose corner values change
   sign, or whose corners come close to zero compared with their spread (a
   local Lipschitz margin, ``min|v| <= eta * (max v - min v)``), gets its
   corners evaluated exactly; this repeats until every such cell has exact
   corners. Because a cell that shares a face with a sign change also sees
   that sign change, the loop follows every surface piece found at the
   coarser level through the whole fine grid.
3. Skipped nodes keep their interpolated values. Interpolation never creates
   a sign change inside a cell whose coarse corners agree (a constant fill
   would invent a surface at the band's edge), so marching cubes only meets
   cells whose eight corners are exact and returns the dense grid's surface.

Surface pieces smaller than a coarse cell that never come close to a coarse
node can be missed; the margin in step 2 makes this unlikely for GP means,
which vary on the kernel's length scale.

Vertex positions are recomputed in float64 from the exact corner values
(marching cubes works in float32 internally).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree
from skimage.measure import marching_cubes

__all__ = [
    "SurfaceMesh",
    "covered_fraction",
    "extract_surface",
    "learned_surface",
    "touched_parts",
    "uncertainty_measure",
]

# Coarsest narrow-band grid spacing, as a fraction of the kernel length scale.
_COARSE_SPACING = 0.35
# Margins eta for the coarsest and the finer narrow-band levels.
_ETA_COARSE = 1.0
_ETA_FINE = 0.25

_CORNERS = [(i, j, k) for i in (0, 1) for j in (0, 1) for k in (0, 1)]


@dataclasses.dataclass(frozen=True)
class SurfaceMesh:
    """Triangle mesh of the estimated surface.

    Attributes:
        vertices: (V, 3) positions [m].
        faces: (F, 3) vertex indices, counter-clockwise seen from outside, so
            the right-hand normal points toward increasing GP mean (free space).
        variance: (V,) GP variance (3) at the vertices, or None.
    """

    vertices: np.ndarray
    faces: np.ndarray
    variance: np.ndarray | None = None

    def __post_init__(self):
        v = np.asarray(self.vertices, dtype=np.float64).reshape(-1, 3)
        f = np.asarray(self.faces, dtype=np.int64).reshape(-1, 3)
        if f.size and (f.min() < 0 or f.max() >= v.shape[0]):
            raise ValueError("faces refer to vertices that do not exist")
        var = self.variance
        if var is not None:
            var = np.asarray(var, dtype=np.float64)
            if var.shape != (v.shape[0],):
                raise ValueError(
                    f"variance must have shape ({v.shape[0]},), got {var.shape}"
                )
        object.__setattr__(self, "vertices", v)
        object.__setattr__(self, "faces", f)
        object.__setattr__(self, "variance", var)

    @staticmethod
    def empty() -> SurfaceMesh:
        """A mesh with no vertices and no faces."""
        return SurfaceMesh(np.zeros((0, 3)), np.zeros((0, 3), dtype=np.int64), None)

    @property
    def is_empty(self) -> bool:
        return self.faces.shape[0] == 0

    def face_areas(self) -> np.ndarray:
        """Triangle areas, (F,) [m^2]."""
        v = self.vertices
        a, b, c = v[self.faces[:, 0]], v[self.faces[:, 1]], v[self.faces[:, 2]]
        return 0.5 * np.linalg.norm(np.cross(b - a, c - a), axis=1)

    @property
    def area(self) -> float:
        """Total surface area [m^2]."""
        return float(self.face_areas().sum())

    def edges(self) -> np.ndarray:
        """Unique undirected edges (E, 2), each sorted (low index first)."""
        f = self.faces
        e = np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]])
        e.sort(axis=1)
        return np.unique(e, axis=0) if e.size else np.zeros((0, 2), dtype=np.int64)


def uncertainty_measure(mesh: SurfaceMesh) -> float:
    """Uncertainty measure U, eq. (8): integral of V_F over S divided by |S|.

    The variance is taken piecewise linear on the triangles, so each face
    contributes its area times the mean of its three vertex variances.
    Returns nan for an empty (or zero-area) mesh.
    """
    if mesh.is_empty:
        return math.nan
    if mesh.variance is None:
        raise ValueError("mesh has no vertex variance; extract it with_variance=True")
    areas = mesh.face_areas()
    total = areas.sum()
    if total <= 0.0:
        return math.nan
    return float(areas @ mesh.variance[mesh.faces].mean(axis=1) / total)


def covered_fraction(
    mesh: SurfaceMesh, contacts, radius: float, z_min: float | None = None
) -> float:
    """The share of the learned surface's area within ``radius`` of a contact.

    The robot's own estimate of how much of what it has learned it has
    touched (the true object's share is ``coverage.py``'s): a face counts
    when its centroid lies within ``radius`` of one of ``contacts`` (k, 3);
    faces whose centroid lies below ``z_min`` (the range restriction
    (31)-(32)) are left out. Returns nan for an empty (or zero-area) mesh.
    """
    if mesh.is_empty:
        return math.nan
    centroids = mesh.vertices[mesh.faces].mean(axis=1)
    areas = mesh.face_areas()
    if z_min is not None:
        areas = np.where(centroids[:, 2] >= z_min, areas, 0.0)
    total = areas.sum()
    if total <= 0.0:
        return math.nan
    C = np.asarray(contacts, dtype=float).reshape(-1, 3)
    if not len(C):
        return 0.0
    distance, _ = cKDTree(C).query(centroids, distance_upper_bound=float(radius))
    return float(areas[np.isfinite(distance)].sum() / total)


def touched_parts(mesh: SurfaceMesh, contacts, radius: float) -> SurfaceMesh:
    """The connected parts of ``mesh`` that come within ``radius`` of one of
    ``contacts`` (k, 3); ``mesh`` itself when ``radius`` <= 0 or every part
    does.

    Far from the data the mean (2) is ``m + sum_i b_i k(x, x_i)`` with the
    slowly decaying kernel (7); with hundreds of observations close together
    the weights b_i are large and cancel only roughly, and the mean can
    cross zero far from every contact: a part of the zero level set (1) that
    no contact came near is not something learned (docs/decisions.md,
    "Parts no contact came near"). Parts share vertices through faces; the
    vertex variance is kept.
    """
    radius = float(radius)
    if radius <= 0.0 or mesh.is_empty:
        return mesh
    C = np.asarray(contacts, dtype=float).reshape(-1, 3)
    if not len(C):
        return SurfaceMesh.empty()
    n = len(mesh.vertices)
    F = mesh.faces
    edges = coo_matrix(
        (np.ones(F.size), (F.ravel(), np.roll(F, 1, axis=1).ravel())),
        shape=(n, n),
    )
    parts, label = connected_components(edges, directed=False)
    distance, _ = cKDTree(C).query(mesh.vertices, distance_upper_bound=radius)
    touched = np.zeros(parts, dtype=bool)
    touched[label[np.isfinite(distance)]] = True
    if touched.all():
        return mesh
    keep = touched[label]
    if not keep.any():
        return SurfaceMesh.empty()
    index = np.cumsum(keep) - 1
    faces = index[F[keep[F[:, 0]]]]
    variance = None if mesh.variance is None else mesh.variance[keep]
    return SurfaceMesh(mesh.vertices[keep], faces, variance)


def learned_surface(
    gp, bounds, resolution, *, touched_part_radius: float = 0.0
) -> SurfaceMesh:
    """A run's learned surface: :func:`extract_surface` of ``gp`` (with the
    vertex variance), then its :func:`touched_parts` within
    ``touched_part_radius`` of the on-surface observations (target 0)."""
    mesh = extract_surface(gp, bounds, resolution)
    contacts = np.asarray(gp.points)[np.asarray(gp.values) == 0.0]
    return touched_parts(mesh, contacts, touched_part_radius)


# --------------------------------------------------------------------- grid
def _grid(bounds, resolution) -> tuple[np.ndarray, float, tuple[int, int, int]]:
    """Lower corner (3,), spacing h [m] and node counts of the sampling grid.

    The grid starts at the lower corner and has spacing h on every axis; it
    covers the box up to at most h short of the upper corner.
    """
    b = np.asarray(bounds, dtype=np.float64)
    if b.shape != (2, 3):
        raise ValueError(f"bounds must have shape (2, 3), got {b.shape}")
    if not np.isfinite(b).all():
        raise ValueError("bounds contain NaN or inf")
    lo, hi = b
    ext = hi - lo
    if (ext <= 0).any():
        raise ValueError("bounds: upper corner must exceed the lower one on every axis")
    if isinstance(resolution, (bool, np.bool_)):
        raise ValueError("resolution must be a spacing (float) or a node count (int)")
    if isinstance(resolution, (int, np.integer)):
        if resolution < 2:
            raise ValueError(
                f"resolution as a node count must be >= 2, got {resolution}"
            )
        h = float(ext.max()) / (int(resolution) - 1)
    else:
        h = float(resolution)
        if not math.isfinite(h) or h <= 0:
            raise ValueError(
                f"resolution as a spacing must be positive, got {resolution!r}"
            )
    counts = np.maximum(np.floor(ext / h + 1e-9).astype(int) + 1, 2)
    return lo.copy(), h, tuple(int(c) for c in counts)


def _level_indices(n: int, stride: int) -> np.ndarray:
    idx = np.arange(0, n, stride)
    if idx[-1] != n - 1:
        idx = np.append(idx, n - 1)
    return idx


def _interp_axis(V: np.ndarray, parent: np.ndarray, child: np.ndarray, axis: int):
    """Linear interpolation of V along one axis from parent to child indices."""
    j = np.clip(np.searchsorted(parent, child, side="right") - 1, 0, len(parent) - 2)
    t = (child - parent[j]) / (parent[j + 1] - parent[j])
    shape = [1, 1, 1]
    shape[axis] = -1
    t = t.reshape(shape)
    a = np.take(V, j, axis=axis)
    b = np.take(V, j + 1, axis=axis)
    return a * (1.0 - t) + b * t


def _active_cells(V: np.ndarray, eta: float) -> np.ndarray:
    """Cells (shape - 1) that may hold a zero crossing.

    A sign change uses marching cubes' own classification (float32 value > 0);
    with eta > 0 a cell also counts when its corner nearest to zero is within
    eta times the corner spread.
    """
    pos = V.astype(np.float32) > 0
    nx, ny, nz = V.shape
    any_pos = np.zeros((nx - 1, ny - 1, nz - 1), dtype=bool)
    all_pos = np.ones_like(any_pos)
    for i, j, k in _CORNERS:
        c = pos[i : nx - 1 + i, j : ny - 1 + j, k : nz - 1 + k]
        any_pos |= c
        all_pos &= c
    active = any_pos & ~all_pos
    if eta > 0:
        cmin = np.full(any_pos.shape, np.inf)
        cmax = np.full(any_pos.shape, -np.inf)
        for i, j, k in _CORNERS:
            c = V[i : nx - 1 + i, j : ny - 1 + j, k : nz - 1 + k]
            np.minimum(cmin, c, out=cmin)
            np.maximum(cmax, c, out=cmax)
        near = np.minimum(np.abs(cmin), np.abs(cmax))
        active |= near <= eta * (cmax - cmin)
    return active


def _cell_corners(active: np.ndarray) -> np.ndarray:
    """Node mask of all corners of the active cells."""
    nx, ny, nz = active.shape
    nodes = np.zeros((nx + 1, ny + 1, nz + 1), dtype=bool)
    for i, j, k in _CORNERS:
        nodes[i : nx + i, j : ny + j, k : nz + k] |= active
    return nodes


def _narrow_band_volume(gp, lo, h, counts, stats) -> np.ndarray | None:
    """Fine-grid volume whose sign-change cells all have exact GP means."""
    longest = max(counts) - 1
    stride = 1
    while 2 * stride * h <= _COARSE_SPACING * gp.length_scale and 4 * stride <= longest:
        stride *= 2
    strides = []
    while stride >= 1:
        strides.append(stride)
        stride //= 2
    prev = None
    evaluated = 0
    for level, s in enumerate(strides):
        idx = [_level_indices(n, s) for n in counts]
        if prev is None:
            nodes = np.stack(np.meshgrid(*idx, indexing="ij"), axis=-1).reshape(-1, 3)
            V = gp.mean(lo + h * nodes).reshape(tuple(len(i) for i in idx))
            evaluated += V.size
            E = np.ones(V.shape, dtype=bool)
        else:
            V, E, pidx = prev
            for axis in range(3):
                V = _interp_axis(V, pidx[axis], idx[axis], axis)
            # Exact nodes of the parent level sit on the child grid too.
            pos = [np.searchsorted(idx[a], pidx[a]) for a in range(3)]
            Echild = np.zeros(V.shape, dtype=bool)
            Echild[np.ix_(*pos)] = E
            E = Echild
        eta = _ETA_COARSE if level == 0 else _ETA_FINE
        while True:
            need = _cell_corners(_active_cells(V, eta)) & ~E
            if not need.any():
                break
            i, j, k = np.nonzero(need)
            pts = lo + h * np.stack([idx[0][i], idx[1][j], idx[2][k]], axis=1)
            V[i, j, k] = gp.mean(pts)
            E[i, j, k] = True
            evaluated += i.size
        if level == 0 and not _active_cells(V, eta).any():
            stats["evaluated_nodes"] = evaluated
            return None
        prev = (V, E, idx)
    stats["evaluated_nodes"] = evaluated
    return prev[0]


def _refine_vertices(verts: np.ndarray, V: np.ndarray) -> np.ndarray:
    """Vertex grid coordinates recomputed in float64 on their crossing edges."""
    out = verts.astype(np.float64)
    base = np.floor(out)
    frac = out - base
    on_edge = frac > 0
    rows = np.nonzero(on_edge.any(axis=1))[0]
    axis = np.argmax(on_edge[rows], axis=1)
    i0 = base[rows].astype(np.int64)
    i1 = i0.copy()
    i1[np.arange(rows.size), axis] += 1
    inside = (i1 < np.array(V.shape)).all(axis=1)
    rows, axis, i0, i1 = rows[inside], axis[inside], i0[inside], i1[inside]
    v0 = V[i0[:, 0], i0[:, 1], i0[:, 2]]
    v1 = V[i1[:, 0], i1[:, 1], i1[:, 2]]
    ok = v0 != v1
    t = np.clip(v0[ok] / (v0[ok] - v1[ok]), 0.0, 1.0)
    r = rows[ok]
    out[r, axis[ok]] = i0[ok, axis[ok]] + t
    return out


def extract_surface(
    gp,
    bounds,
    resolution,
    *,
    narrow_band: bool = True,
    with_variance: bool = True,
    stats: dict | None = None,
) -> SurfaceMesh:
    """Zero level set of the GP mean by marching cubes (section III).

    Args:
        gp: a ``GPImplicitSurface`` (anything with ``mean(Q)`` and
            ``variance(Q)``, ``length_scale``).
        bounds: (2, 3) lower and upper corner of the sampled box [m].
        resolution: a float is the grid spacing [m]; an int is the number of
            grid nodes along the longest axis of the box.
        narrow_band: fill the grid coarse-to-fine (see the module docstring);
            gives the same mesh as the dense grid at a fraction of the cost.
        with_variance: evaluate the GP variance (3) at the vertices.
        stats: if given, filled with ``grid_nodes`` and ``evaluated_nodes``.

    Returns:
        The mesh; ``SurfaceMesh.empty()`` if the mean has no zero crossing.
    """
    lo, h, counts = _grid(bounds, resolution)
    info = {"grid_nodes": int(np.prod(counts))}
    if narrow_band:
        V = _narrow_band_volume(gp, lo, h, counts, info)
    else:
        nodes = np.stack(
            np.meshgrid(*[np.arange(n) for n in counts], indexing="ij"), axis=-1
        ).reshape(-1, 3)
        V = gp.mean(lo + h * nodes).reshape(counts)
        info["evaluated_nodes"] = V.size
    if stats is not None:
        stats.update(info)
    if V is None:
        return SurfaceMesh.empty()
    pos = V.astype(np.float32) > 0
    if pos.all() or not pos.any():
        return SurfaceMesh.empty()
    verts, faces, _, _ = marching_cubes(V, 0.0, gradient_direction="descent")
    verts = lo + h * _refine_vertices(verts, V)
    faces = faces.astype(np.int64)
    keep = (
        (faces[:, 0] != faces[:, 1])
        & (faces[:, 1] != faces[:, 2])
        & (faces[:, 2] != faces[:, 0])
    )
    faces = faces[keep]
    variance = gp.variance(verts) if with_variance else None
    return SurfaceMesh(verts, faces, variance)
