"""Triangle-mesh helpers over libigl (no pydrake).

Everything here works on plain arrays: ``vertices`` is ``(V, 3)`` float and
``faces`` is ``(F, 3)`` int, triangles counter-clockwise seen from outside.

What libigl (``import igl``) does:

* closest points: :class:`TriangleMesh` builds one ``igl.AABB`` tree and
  reuses it for every ``closest_point`` call; a one-off query is
  ``igl.point_mesh_squared_distance`` (exact; degenerate triangles count
  as segments or points);
* signed distance of a watertight mesh, sign by angle-weighted
  pseudo-normals (Baerentzen & Aanaes 2005): ``igl.signed_distance`` with
  ``SIGNED_DISTANCE_TYPE_PSEUDONORMAL``; small batches use the same test
  (``igl.pseudonormal_test``) on the kept tree, with identical results;
* reading ``.obj`` (polygons fan-triangulated, negative indices) and
  ``.stl`` (ASCII or binary): ``igl.read_triangle_mesh``; writing ``.obj``
  with 17 significant digits (an exact round trip): ``igl.writeOBJ``;
* measures: ``igl.doublearea``, ``igl.per_face_normals``, ``igl.centroid``
  (enclosed volume);
* watertightness: ``igl.is_boundary_edge``, ``igl.is_edge_manifold`` and the
  directed edges ``igl.oriented_facets``.

What stays here, because no library does it the way the project needs:

* :func:`sample_triangles` draws from the caller's ``np.random.Generator``
  (the metrics' seeded stream; ``igl.random_points_on_mesh`` has its own C++
  generator, so every recorded metric value would change);
* :func:`weld_vertices` keeps the vertices in order of first occurrence
  (``igl.remove_duplicate_vertices`` sorts them, which would reorder the
  analytic shapes' meshes and the scene files written from them);
* :func:`chordal_subdivisions`, a tessellation count for curved shapes.
"""

from __future__ import annotations

import math
import pathlib

import igl
import numpy as np

__all__ = [
    "TriangleMesh",
    "check_watertight",
    "chordal_subdivisions",
    "face_areas",
    "face_normals",
    "hull_volume_ratio",
    "load_mesh",
    "mesh_area",
    "mesh_volume",
    "remove_degenerate_faces",
    "sample_triangles",
    "watertight_defect",
    "weld_vertices",
    "write_obj",
]


def _as_mesh_arrays(vertices, faces) -> tuple[np.ndarray, np.ndarray]:
    V = np.ascontiguousarray(vertices, dtype=float).reshape(-1, 3)
    F = np.ascontiguousarray(faces, dtype=np.int64).reshape(-1, 3)
    if F.size and (F.min() < 0 or F.max() >= len(V)):
        raise ValueError("face index out of range of the vertex array")
    return V, F


def _as_points(points) -> np.ndarray:
    return np.ascontiguousarray(points, dtype=float).reshape(-1, 3)


# --------------------------------------------------------------------------
# elementary measures
# --------------------------------------------------------------------------
def face_areas(vertices, faces) -> np.ndarray:
    """Triangle areas ``(F,)``."""
    V, F = _as_mesh_arrays(vertices, faces)
    return 0.5 * igl.doublearea(V, F) if len(F) else np.zeros(0)


def face_normals(vertices, faces) -> np.ndarray:
    """Unit face normals ``(F, 3)`` (right-hand rule); zero rows for
    degenerate (zero-area) triangles."""
    V, F = _as_mesh_arrays(vertices, faces)
    return igl.per_face_normals(V, F, np.zeros(3)) if len(F) else np.zeros((0, 3))


def mesh_area(vertices, faces) -> float:
    """Total surface area."""
    return float(face_areas(vertices, faces).sum())


def mesh_volume(vertices, faces) -> float:
    """Signed enclosed volume (positive for a closed, outward-oriented mesh)."""
    V, F = _as_mesh_arrays(vertices, faces)
    return float(igl.centroid(V, F)[1]) if len(F) else 0.0


def hull_volume_ratio(vertices, faces) -> float:
    """The closed mesh's enclosed volume over its convex hull's (scipy's
    Qhull), in (0, 1]: 1 for a convex mesh, less the more it is hollowed."""
    from scipy.spatial import ConvexHull

    V, F = _as_mesh_arrays(vertices, faces)
    return abs(mesh_volume(V, F)) / ConvexHull(V).volume


# --------------------------------------------------------------------------
# sampling
# --------------------------------------------------------------------------
def sample_triangles(
    vertices,
    faces,
    n: int,
    rng: np.random.Generator,
    *,
    return_faces: bool = False,
):
    """``n`` points uniform by area on the triangles, drawn from ``rng``.

    Returns ``(n, 3)`` points, and with ``return_faces`` also the ``(n,)``
    face index of each sample.
    """
    V, F = _as_mesh_arrays(vertices, faces)
    n = int(n)
    if n < 0:
        raise ValueError(f"number of samples must be >= 0, got {n}")
    if n == 0:
        empty = np.zeros((0, 3))
        return (empty, np.zeros(0, dtype=np.int64)) if return_faces else empty
    cdf = np.cumsum(face_areas(V, F))
    if not len(F) or cdf[-1] <= 0:
        raise ValueError("cannot sample a mesh with zero area")
    idx = np.searchsorted(cdf, rng.random(n) * cdf[-1], side="right")
    idx = np.minimum(idx, len(F) - 1)
    u = rng.random(n)
    v = rng.random(n)
    flip = u + v > 1.0
    u[flip], v[flip] = 1.0 - u[flip], 1.0 - v[flip]
    a, b, c = V[F[idx, 0]], V[F[idx, 1]], V[F[idx, 2]]
    pts = a + u[:, None] * (b - a) + v[:, None] * (c - a)
    if return_faces:
        return pts, idx
    return pts


# --------------------------------------------------------------------------
# topology
# --------------------------------------------------------------------------
def weld_vertices(vertices, faces, tol: float = 0.0):
    """Merge duplicate vertices (exactly equal, or within ``tol`` after
    snapping to a grid of spacing ``tol``), keeping the first occurrence of
    each, in order.  Returns ``(V, F)``."""
    V, F = _as_mesh_arrays(vertices, faces)
    if not len(V):
        return V, F
    key = V if tol <= 0 else np.round(V / tol)
    _, first, inverse = np.unique(key, axis=0, return_index=True, return_inverse=True)
    order = np.argsort(first, kind="stable")
    rank = np.empty_like(order)
    rank[order] = np.arange(len(order))
    return V[first[order]], rank[inverse.reshape(-1)][F]


def remove_degenerate_faces(faces) -> np.ndarray:
    """Drop faces that repeat a vertex index."""
    F = np.asarray(faces, dtype=np.int64).reshape(-1, 3)
    return F[(F[:, 0] != F[:, 1]) & (F[:, 1] != F[:, 2]) & (F[:, 2] != F[:, 0])]


def watertight_defect(faces) -> str | None:
    """``None`` if the mesh is closed and consistently oriented (each
    undirected edge used by exactly two faces, once in each direction),
    otherwise a short description of the first defect found."""
    F = np.ascontiguousarray(faces, dtype=np.int64).reshape(-1, 3)
    if not len(F):
        return "mesh has no faces"
    if len(remove_degenerate_faces(F)) != len(F):
        return "mesh has faces with repeated vertex indices"
    boundary, edges, _ = igl.is_boundary_edge(F)
    if boundary.any():
        return (
            f"{int(boundary.sum())} boundary edge(s) "
            f"(e.g. vertices {edges[boundary][0].tolist()})"
        )
    if not igl.is_edge_manifold(F)[0]:
        return "non-manifold edge(s) (an edge shared by more than two faces)"
    directed = igl.oriented_facets(F)
    if len(np.unique(directed, axis=0)) != len(directed):
        return (
            "inconsistent face orientation "
            "(an edge is traversed twice in the same direction)"
        )
    return None


def check_watertight(faces, what: str = "mesh") -> None:
    """Raise ``ValueError`` unless the mesh is watertight and consistently
    oriented."""
    defect = watertight_defect(faces)
    if defect is not None:
        raise ValueError(f"{what} is not watertight: {defect}")


# --------------------------------------------------------------------------
# queries
# --------------------------------------------------------------------------
class TriangleMesh:
    """A triangle mesh with exact closest-point / signed-distance queries.

    ``TriangleMesh(vertices, faces, require_watertight=False)``.  With
    ``require_watertight`` a mesh that is not closed and consistently oriented
    raises ``ValueError``.  Signed distance needs a watertight mesh; it is
    negative inside (for an inward-oriented mesh, negative ``volume``, the sign
    flips; ``MeshObject`` refuses such files).  The libigl AABB tree is built on
    the first query and kept.
    """

    # Up to this many points, signed_distance finds the closest points on the
    # kept tree and tests each one's pseudo-normal (~10 us a point); above,
    # igl.signed_distance, which builds its own tree (~15 ms at 15k
    # triangles) but then runs the test in C++, is faster.
    _SMALL_BATCH = 1000

    def __init__(self, vertices, faces, *, require_watertight: bool = False):
        V, F = _as_mesh_arrays(vertices, faces)
        self.vertices = V
        self.faces = F
        self.watertight_defect = watertight_defect(F)
        if require_watertight and self.watertight_defect is not None:
            raise ValueError(f"mesh is not watertight: {self.watertight_defect}")
        self._tree = None
        self._normals = None

    @property
    def is_watertight(self) -> bool:
        return self.watertight_defect is None

    @property
    def is_empty(self) -> bool:
        return len(self.faces) == 0

    def face_areas(self) -> np.ndarray:
        return face_areas(self.vertices, self.faces)

    def face_normals(self) -> np.ndarray:
        return face_normals(self.vertices, self.faces)

    @property
    def area(self) -> float:
        return float(self.face_areas().sum())

    @property
    def volume(self) -> float:
        return mesh_volume(self.vertices, self.faces)

    @property
    def bounds(self) -> np.ndarray:
        if not len(self.faces):
            return np.full((2, 3), np.nan)
        used = self.vertices[np.unique(self.faces)]
        return np.stack([used.min(axis=0), used.max(axis=0)])

    def sample(self, n: int, rng: np.random.Generator, *, return_faces=False):
        return sample_triangles(
            self.vertices, self.faces, n, rng, return_faces=return_faces
        )

    def _closest(self, P: np.ndarray):
        if self.is_empty:
            raise ValueError("closest point on an empty mesh")
        if self._tree is None:
            self._tree = igl.AABB()
            self._tree.init(self.vertices, self.faces)
        sq, face, cp = self._tree.squared_distance(self.vertices, self.faces, P)
        return cp, np.sqrt(sq), face

    def closest_point(self, points):
        """Exact closest points ``(m, 3)``, distances ``(m,)`` and the face
        index ``(m,)`` of each."""
        return self._closest(_as_points(points))

    def signed_distance(self, points, *, return_closest: bool = False):
        """Exact signed distance (negative inside) to a watertight mesh.

        With ``return_closest`` also returns the closest points ``(m, 3)``.
        """
        P = _as_points(points)
        if self.is_empty:
            raise ValueError("signed distance to an empty mesh")
        if self.watertight_defect is not None:
            raise ValueError(
                f"signed distance needs a watertight mesh: {self.watertight_defect}"
            )
        V, F = self.vertices, self.faces
        if len(P) > self._SMALL_BATCH:
            sd, _, cp, _ = igl.signed_distance(
                P, V, F, igl.SIGNED_DISTANCE_TYPE_PSEUDONORMAL
            )
        else:
            cp, dist, face = self._closest(P)
            if self._normals is None:
                fn = igl.per_face_normals(V, F, np.zeros(3))
                vn = igl.per_vertex_normals(
                    V, F, igl.PER_VERTEX_NORMALS_WEIGHTING_TYPE_ANGLE, fn
                )
                en, _, emap = igl.per_edge_normals(
                    V, F, igl.PER_EDGE_NORMALS_WEIGHTING_TYPE_UNIFORM
                )
                self._normals = (fn, vn, en, emap)
            sign = np.array(
                [
                    self._pseudonormal_sign(P[i : i + 1], cp[i : i + 1], f)
                    for i, f in enumerate(face)
                ]
            )
            sd = sign * dist
        sd = np.where(sd == 0.0, 0.0, sd)  # no -0.0 on the surface
        if return_closest:
            return sd, cp
        return sd

    _ONE_FACE = np.array([[0, 1, 2]])
    _ONE_FACE_EDGES = np.array([[0], [1], [2]])

    def _pseudonormal_sign(self, q, c, f) -> float:
        """igl.pseudonormal_test for the closest point c (1, 3) on face f,
        given that face's own rows of the mesh and its normals (passing the
        whole mesh copies it on every call); same arithmetic, same sign."""
        fn, vn, en, emap = self._normals
        f = int(f)
        corners = self.faces[f]
        edges = emap[[f, len(self.faces) + f, 2 * len(self.faces) + f]]
        return igl.pseudonormal_test(
            self.vertices[corners],
            self._ONE_FACE,
            fn[f : f + 1],
            vn[corners],
            en[edges],
            self._ONE_FACE_EDGES,
            q,
            c,
            0,
        )[0]


# --------------------------------------------------------------------------
# file I/O
# --------------------------------------------------------------------------
def load_mesh(path, *, require_watertight: bool = False):
    """Load a triangle mesh from ``.obj`` or ``.stl`` (ASCII or binary).

    Duplicate vertices are welded (exact match) and faces repeating a vertex
    are dropped, then unused vertices removed.  Returns ``(V, F)``.

    Raises ``FileNotFoundError`` for a missing file, ``ValueError`` for an
    unknown extension, a malformed or empty file, or (with
    ``require_watertight``) a mesh that is not closed and consistently
    oriented.
    """
    p = pathlib.Path(path)
    if not p.is_file():
        raise FileNotFoundError(f"mesh file not found: {p}")
    ext = p.suffix.lower()
    if ext not in (".obj", ".stl"):
        raise ValueError(
            f"unsupported mesh format '{p.suffix}' ({p}); use .obj or .stl"
        )
    if p.stat().st_size == 0:
        raise ValueError(f"{p}: the file is empty")
    try:
        V, F = igl.read_triangle_mesh(p)
    except (RuntimeError, ValueError) as exc:
        reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise ValueError(f"{p}: not a readable {ext} mesh ({reason})") from None
    V, F = np.reshape(V, (-1, 3)), np.reshape(F, (-1, 3))
    if F.size and (F.min() < 0 or F.max() >= len(V)):
        raise ValueError(f"{p}: face index out of range of the {len(V)} vertices")
    V, F = weld_vertices(V, F)
    F = remove_degenerate_faces(F)
    if not len(F):
        raise ValueError(f"{p}: mesh has no (non-degenerate) faces")
    V, F, _, _ = igl.remove_unreferenced(V, F)
    if require_watertight:
        check_watertight(F, what=f"mesh {p}")
    return V, F


def write_obj(path, vertices, faces, *, header: str | None = None) -> pathlib.Path:
    """Write a Wavefront ``.obj`` (17 significant digits, so a round trip is
    exact) with an optional ``#`` comment header.  Creates parent
    directories; returns the path."""
    V, F = _as_mesh_arrays(vertices, faces)
    p = pathlib.Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    igl.writeOBJ(p, V, F)
    if header:
        comment = "".join(f"# {h}\n" for h in header.splitlines())
        p.write_text(comment + p.read_text(encoding="utf-8"), encoding="utf-8")
    return p


def chordal_subdivisions(
    radius: float, span: float, tol: float, max_step: float = math.pi
) -> int:
    """Number of equal chords approximating an arc of ``radius`` and angular
    ``span`` with sagitta <= ``tol`` and angle step <= ``max_step``."""
    if radius <= 0 or span <= 0:
        return 1
    if tol >= radius:
        step = max_step
    else:
        step = min(max_step, 2.0 * math.acos(1.0 - tol / radius))
    return max(1, math.ceil(span / step - 1e-12))
