"""Triangle-mesh helpers (pure numpy/scipy, no pydrake).

Everything here works on plain arrays: ``vertices`` is ``(V, 3)`` float and
``faces`` is ``(F, 3)`` int, triangles counter-clockwise seen from outside.

Main entry points

* :func:`face_areas`, :func:`face_normals`, :func:`mesh_area`,
  :func:`mesh_volume` -- elementary measures.
* :func:`sample_triangles` -- area-uniform samples on a triangle mesh.
* :func:`closest_point_on_triangles` -- vectorised exact point/triangle
  closest point (Ericson, *Real-Time Collision Detection* 5.1.5), pairwise.
* :class:`TriangleMesh` -- a mesh with an acceleration structure for exact
  closest-point queries of many points (``closest_point``), the generalised
  winding number and the exact signed distance of a watertight mesh (sign by
  angle-weighted pseudo-normals, Baerentzen & Aanaes 2005, with a winding
  number fallback where the pseudo-normal test is ambiguous).
* :func:`load_mesh` (``.obj``, ASCII and binary ``.stl``), :func:`write_obj`,
  :func:`write_stl`.
* :func:`watertight_defect` / :func:`check_watertight` -- every undirected
  edge shared by exactly two faces, traversed once in each direction.

The closest-point search is exact: triangles are bucketed by their bounding
radius ``r_t`` (max distance from centroid to a vertex), each bucket gets a
``cKDTree`` over its centroids; an upper bound ``ub`` on the distance comes
from a few nearest centroids, and every triangle with
``|p - c_t| - r_t <= ub`` (a valid lower bound on its distance) is then
tested exactly.  No triangle that could be closest is ever skipped.
"""

from __future__ import annotations

import itertools
import math
import pathlib
import struct

import numpy as np
from scipy.spatial import cKDTree

__all__ = [
    "TriangleMesh",
    "check_watertight",
    "chordal_subdivisions",
    "closest_point_on_segments",
    "closest_point_on_triangles",
    "face_areas",
    "face_normals",
    "load_mesh",
    "mesh_area",
    "mesh_volume",
    "remove_degenerate_faces",
    "sample_triangles",
    "watertight_defect",
    "weld_vertices",
    "write_obj",
    "write_stl",
]

# Feature codes returned by closest_point_on_triangles.
FACE, VERT_A, VERT_B, VERT_C, EDGE_AB, EDGE_BC, EDGE_CA = range(7)


# --------------------------------------------------------------------------
# elementary measures
# --------------------------------------------------------------------------
def _as_mesh_arrays(vertices, faces) -> tuple[np.ndarray, np.ndarray]:
    V = np.asarray(vertices, dtype=float).reshape(-1, 3)
    F = np.asarray(faces, dtype=np.int64).reshape(-1, 3)
    if F.size and (F.min() < 0 or F.max() >= len(V)):
        raise ValueError("face index out of range of the vertex array")
    return V, F


def _face_cross(V: np.ndarray, F: np.ndarray) -> np.ndarray:
    a, b, c = V[F[:, 0]], V[F[:, 1]], V[F[:, 2]]
    return np.cross(b - a, c - a)


def face_areas(vertices, faces) -> np.ndarray:
    """Triangle areas ``(F,)``."""
    V, F = _as_mesh_arrays(vertices, faces)
    return 0.5 * np.linalg.norm(_face_cross(V, F), axis=1)


def face_normals(vertices, faces) -> np.ndarray:
    """Unit face normals ``(F, 3)`` (right-hand rule); zero rows for
    degenerate (zero-area) triangles."""
    V, F = _as_mesh_arrays(vertices, faces)
    n = _face_cross(V, F)
    norm = np.linalg.norm(n, axis=1)
    out = np.zeros_like(n)
    ok = norm > 0
    out[ok] = n[ok] / norm[ok, None]
    return out


def mesh_area(vertices, faces) -> float:
    """Total surface area."""
    return float(face_areas(vertices, faces).sum())


def mesh_volume(vertices, faces) -> float:
    """Signed enclosed volume (positive for a closed, outward-oriented mesh)."""
    V, F = _as_mesh_arrays(vertices, faces)
    if not len(F):
        return 0.0
    a, b, c = V[F[:, 0]], V[F[:, 1]], V[F[:, 2]]
    return float(np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6.0)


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
    """``n`` points uniform by area on the triangles.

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
# exact closest points (pairwise, vectorised)
# --------------------------------------------------------------------------
def _dot(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    return np.einsum("ij,ij->i", x, y)


def closest_point_on_segments(
    P: np.ndarray, A: np.ndarray, B: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Closest point on segment ``A[i]B[i]`` to ``P[i]``; returns the point
    ``(m, 3)`` and the parameter ``t`` in ``[0, 1]``."""
    d = B - A
    dd = _dot(d, d)
    with np.errstate(invalid="ignore", divide="ignore"):
        t = np.where(dd > 0, _dot(P - A, d) / np.where(dd > 0, dd, 1.0), 0.0)
    t = np.clip(t, 0.0, 1.0)
    return A + t[:, None] * d, t


def closest_point_on_triangles(
    P: np.ndarray, A: np.ndarray, B: np.ndarray, C: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Exact closest point on triangle ``(A[i], B[i], C[i])`` to ``P[i]``.

    Vectorised form of Ericson's Voronoi-region algorithm.  Returns the
    points ``(m, 3)`` and a feature code ``(m,)``: ``FACE`` (0, interior),
    ``VERT_A/B/C`` (1-3) or ``EDGE_AB/BC/CA`` (4-6).  Degenerate (zero-area)
    triangles are handled as the union of their three edges.
    """
    P = np.asarray(P, float)
    A = np.asarray(A, float)
    B = np.asarray(B, float)
    C = np.asarray(C, float)
    m = len(P)
    ab = B - A
    ac = C - A
    ap = P - A
    d1 = _dot(ab, ap)
    d2 = _dot(ac, ap)
    bp = P - B
    d3 = _dot(ab, bp)
    d4 = _dot(ac, bp)
    cp = P - C
    d5 = _dot(ab, cp)
    d6 = _dot(ac, cp)
    vc = d1 * d4 - d3 * d2
    vb = d5 * d2 - d1 * d6
    va = d3 * d6 - d5 * d4

    out = np.empty((m, 3))
    code = np.full(m, -1, dtype=np.int8)
    todo = np.ones(m, dtype=bool)

    def assign(mask, pts, c):
        sel = todo & mask
        out[sel] = pts[sel] if pts.ndim == 2 else pts
        code[sel] = c
        todo[sel] = False

    with np.errstate(invalid="ignore", divide="ignore"):
        assign((d1 <= 0) & (d2 <= 0), A, VERT_A)
        assign((d3 >= 0) & (d4 <= d3), B, VERT_B)
        assign((d6 >= 0) & (d5 <= d6), C, VERT_C)
        m_ab = (vc <= 0) & (d1 >= 0) & (d3 <= 0) & (d1 - d3 > 0)
        v = np.where(m_ab, d1 / np.where(m_ab, d1 - d3, 1.0), 0.0)
        assign(m_ab, A + v[:, None] * ab, EDGE_AB)
        m_ac = (vb <= 0) & (d2 >= 0) & (d6 <= 0) & (d2 - d6 > 0)
        w = np.where(m_ac, d2 / np.where(m_ac, d2 - d6, 1.0), 0.0)
        assign(m_ac, A + w[:, None] * ac, EDGE_CA)
        e43 = d4 - d3
        e56 = d5 - d6
        m_bc = (va <= 0) & (e43 >= 0) & (e56 >= 0) & (e43 + e56 > 0)
        w = np.where(m_bc, e43 / np.where(m_bc, e43 + e56, 1.0), 0.0)
        assign(m_bc, B + w[:, None] * (C - B), EDGE_BC)
        denom = va + vb + vc
        m_in = denom > 0
        inv = np.where(m_in, 1.0 / np.where(m_in, denom, 1.0), 0.0)
        v = vb * inv
        w = vc * inv
        assign(m_in, A + v[:, None] * ab + w[:, None] * ac, FACE)

    if todo.any():  # degenerate triangles (or numerically ambiguous cases)
        idx = np.flatnonzero(todo)
        p = P[idx]
        best_d = np.full(len(idx), np.inf)
        best = np.empty((len(idx), 3))
        best_c = np.empty(len(idx), dtype=np.int8)
        for s0, s1, ecode, c0, c1 in (
            (A, B, EDGE_AB, VERT_A, VERT_B),
            (B, C, EDGE_BC, VERT_B, VERT_C),
            (C, A, EDGE_CA, VERT_C, VERT_A),
        ):
            q, t = closest_point_on_segments(p, s0[idx], s1[idx])
            d = np.einsum("ij,ij->i", p - q, p - q)
            better = d < best_d
            best_d[better] = d[better]
            best[better] = q[better]
            c = np.where(t <= 0, c0, np.where(t >= 1, c1, ecode))
            best_c[better] = c[better]
        out[idx] = best
        code[idx] = best_c
    return out, code


# --------------------------------------------------------------------------
# mesh topology helpers
# --------------------------------------------------------------------------
def weld_vertices(vertices, faces, tol: float = 0.0):
    """Merge duplicate vertices (exactly equal, or within ``tol`` after
    snapping to a grid of spacing ``tol``).  Returns ``(V, F)``."""
    V, F = _as_mesh_arrays(vertices, faces)
    if not len(V):
        return V, F
    key = V if tol <= 0 else np.round(V / tol)
    _, first, inverse = np.unique(key, axis=0, return_index=True, return_inverse=True)
    inverse = inverse.reshape(-1)
    # keep the vertices in order of first occurrence
    order = np.argsort(first, kind="stable")
    rank = np.empty_like(order)
    rank[order] = np.arange(len(order))
    return V[first[order]], rank[inverse][F]


def remove_degenerate_faces(faces) -> np.ndarray:
    """Drop faces that repeat a vertex index."""
    F = np.asarray(faces, dtype=np.int64).reshape(-1, 3)
    keep = (F[:, 0] != F[:, 1]) & (F[:, 1] != F[:, 2]) & (F[:, 2] != F[:, 0])
    return F[keep]


def _directed_edges(F: np.ndarray) -> np.ndarray:
    return np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]])


def watertight_defect(faces) -> str | None:
    """``None`` if the mesh is closed and consistently oriented (each
    undirected edge used by exactly two faces, once in each direction),
    otherwise a short description of the first defect found."""
    F = np.asarray(faces, dtype=np.int64).reshape(-1, 3)
    if not len(F):
        return "mesh has no faces"
    if len(remove_degenerate_faces(F)) != len(F):
        return "mesh has faces with repeated vertex indices"
    d = _directed_edges(F)
    _, dcount = np.unique(d, axis=0, return_counts=True)
    u = np.sort(d, axis=1)
    uniq, ucount = np.unique(u, axis=0, return_counts=True)
    bad = ucount != 2
    if bad.any():
        n_open = int((ucount == 1).sum())
        n_nm = int((ucount > 2).sum())
        return (
            f"{n_open} boundary edge(s) and {n_nm} non-manifold edge(s) "
            f"(e.g. vertices {uniq[bad][0].tolist()})"
        )
    if (dcount != 1).any():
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
# accelerated queries
# --------------------------------------------------------------------------
class TriangleMesh:
    """A triangle mesh with exact closest-point / signed-distance queries.

    ``TriangleMesh(vertices, faces, require_watertight=False)``.  With
    ``require_watertight`` a mesh that is not closed and consistently oriented
    raises ``ValueError``.  Signed distance needs a watertight mesh; it is
    negative inside (for an inward-oriented mesh the sign flips -- orient it
    with :meth:`oriented_outward` first).
    """

    _PAIR_BUDGET = 400_000  # exact point/triangle tests per batch
    _CHUNK = 2048
    _BRUTE_FORCE_FACES = 48
    _KNN = 16

    def __init__(self, vertices, faces, *, require_watertight: bool = False):
        V, F = _as_mesh_arrays(vertices, faces)
        self.vertices = V
        self.faces = F
        self.watertight_defect = watertight_defect(F) if len(F) else "mesh has no faces"
        if require_watertight and self.watertight_defect is not None:
            raise ValueError(f"mesh is not watertight: {self.watertight_defect}")
        self._accel = None
        self._pseudo = None

    # ---- basic properties -------------------------------------------------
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
        used = (
            self.vertices[np.unique(self.faces)] if len(self.faces) else self.vertices
        )
        if not len(used):
            return np.full((2, 3), np.nan)
        return np.stack([used.min(axis=0), used.max(axis=0)])

    def oriented_outward(self) -> TriangleMesh:
        """This mesh, or a copy with flipped faces if its volume is negative."""
        if self.volume >= 0:
            return self
        return TriangleMesh(self.vertices, self.faces[:, ::-1])

    def sample(self, n: int, rng: np.random.Generator, *, return_faces=False):
        return sample_triangles(
            self.vertices, self.faces, n, rng, return_faces=return_faces
        )

    # ---- acceleration structure ------------------------------------------
    def _build_accel(self):
        V, F = self.vertices, self.faces
        A, B, C = V[F[:, 0]], V[F[:, 1]], V[F[:, 2]]
        cen = (A + B + C) / 3.0
        rad = np.sqrt(
            np.maximum.reduce(
                [
                    np.einsum("ij,ij->i", A - cen, A - cen),
                    np.einsum("ij,ij->i", B - cen, B - cen),
                    np.einsum("ij,ij->i", C - cen, C - cen),
                ]
            )
        )
        rmax = float(rad.max()) if len(rad) else 0.0
        # bucket by bounding radius in powers of two; sparse levels are merged
        # into the next coarser one (valid: a bucket uses its max radius)
        if rmax > 0:
            with np.errstate(divide="ignore"):
                lvl = np.floor(-np.log2(np.maximum(rad, 1e-300) / rmax))
            lvl = np.clip(lvl, 0, 11).astype(int)
        else:
            lvl = np.zeros(len(rad), dtype=int)
        thresh = max(256, len(F) // 20)
        levels = sorted(np.unique(lvl).tolist())
        for k in reversed(levels[1:]):
            if np.count_nonzero(lvl == k) < thresh:
                coarser = max(j for j in levels if j < k)
                lvl[lvl == k] = coarser
                levels.remove(k)
        buckets = []
        for k in levels:
            idx = np.flatnonzero(lvl == k)
            buckets.append((idx, cKDTree(cen[idx]), float(rad[idx].max())))
        self._accel = (A, B, C, cen, rad, buckets)

    def closest_point(self, points) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Exact closest point on the mesh for each query point.

        Returns ``(closest (m,3), distance (m,), face_index (m,))``.
        """
        P = np.asarray(points, dtype=float).reshape(-1, 3)
        if self.is_empty:
            raise ValueError("closest point on an empty mesh")
        cp, dist, face, _ = self._closest(P)
        return cp, dist, face

    def _closest(self, P: np.ndarray):
        if self._accel is None:
            self._build_accel()
        m = len(P)
        cp = np.empty((m, 3))
        dist = np.empty(m)
        face = np.empty(m, dtype=np.int64)
        code = np.empty(m, dtype=np.int8)
        for s in range(0, m, self._CHUNK):
            sl = slice(s, min(m, s + self._CHUNK))
            cp[sl], dist[sl], face[sl], code[sl] = self._closest_chunk(P[sl])
        return cp, dist, face, code

    def _exact_pairs(self, P, qi, ti):
        A, B, C = self._accel[:3]
        pts, code = closest_point_on_triangles(P[qi], A[ti], B[ti], C[ti])
        diff = P[qi] - pts
        return pts, np.einsum("ij,ij->i", diff, diff), code

    def _closest_chunk(self, P: np.ndarray):
        A, B, C, cen, rad, buckets = self._accel
        m = len(P)
        nf = len(A)
        if nf <= self._BRUTE_FORCE_FACES:  # tiny meshes: test every triangle
            q = np.repeat(np.arange(m), nf)
            t = np.tile(np.arange(nf), m)
            pts, d2, code = self._exact_pairs(P, q, t)
            best = np.argmin(d2.reshape(m, nf), axis=1) + np.arange(m) * nf
            return pts[best], np.sqrt(d2[best]), t[best], code[best]
        # 1) K nearest centroids per bucket (one dense tree query); an upper
        #    bound ub on the distance from the exact distance to the first few
        knn = []
        qs, ts = [], []
        for idx, tree, _ in buckets:
            k = min(self._KNN, len(idx))
            dd, nn = tree.query(P, k=k)
            dd = np.asarray(dd).reshape(m, k)
            nn = np.asarray(nn).reshape(m, k)
            knn.append((dd, nn))
            k0 = min(3, k)
            qs.append(np.repeat(np.arange(m), k0))
            ts.append(idx[nn[:, :k0].reshape(-1)])
        qi = np.concatenate(qs)
        ti = np.concatenate(ts)
        pts, d2, code = self._exact_pairs(P, qi, ti)
        ub2 = np.full(m, np.inf)
        np.minimum.at(ub2, qi, d2)
        ub = np.sqrt(ub2) * (1 + 1e-12) + 1e-15
        all_q, all_t, all_p, all_d, all_c = [qi], [ti], [pts], [d2], [code]

        def add(q, t):
            # keep triangles whose lower bound |p - c| - r does not exceed ub
            lb = np.linalg.norm(P[q] - cen[t], axis=1) - rad[t]
            keep = lb <= ub[q]
            q, t = q[keep], t[keep]
            if len(q):
                p2, dd, cc = self._exact_pairs(P, q, t)
                all_q.append(q)
                all_t.append(t)
                all_p.append(p2)
                all_d.append(dd)
                all_c.append(cc)

        # 2) every triangle with |p - c| <= ub + r_bucket: from the K nearest
        #    when they cover that ball, else from a ball query
        for (idx, tree, rb), (dd, nn) in zip(buckets, knn, strict=True):
            radius = ub + rb
            k = dd.shape[1]
            inball = dd[:, 3:] <= radius[:, None]
            rows, cols = np.nonzero(inball)
            add(rows, idx[nn[rows, cols + 3]])
            over = np.flatnonzero(dd[:, -1] <= radius) if k < len(idx) else []
            if not len(over):
                continue
            Po, ro = P[over], radius[over]
            counts = tree.query_ball_point(Po, ro, return_length=True)
            start = 0
            while start < len(over):
                csum = np.cumsum(counts[start:])
                stop = start + max(1, int(np.searchsorted(csum, self._PAIR_BUDGET)))
                stop = min(stop, len(over))
                lists = tree.query_ball_point(Po[start:stop], ro[start:stop])
                lens = np.fromiter(map(len, lists), dtype=np.int64, count=len(lists))
                if lens.sum():
                    flat = np.fromiter(
                        itertools.chain.from_iterable(lists),
                        dtype=np.int64,
                        count=int(lens.sum()),
                    )
                    add(np.repeat(over[start:stop], lens), idx[flat])
                start = stop
        q = np.concatenate(all_q)
        t = np.concatenate(all_t)
        d = np.concatenate(all_d)
        order = np.lexsort((t, d, q))
        q_sorted = q[order]
        first = order[np.r_[True, q_sorted[1:] != q_sorted[:-1]]]
        # every query has at least its initial candidates, so `first` is (m,)
        pts = np.concatenate(all_p)[first]
        codes = np.concatenate(all_c)[first]
        return pts, np.sqrt(d[first]), t[first], codes

    # ---- inside / outside ------------------------------------------------
    def winding_number(self, points, chunk: int = 256) -> np.ndarray:
        """Generalised winding number (van Oosterom-Strackee solid angles);
        ~1 inside, ~0 outside a closed outward-oriented mesh.  O(m F)."""
        P = np.asarray(points, dtype=float).reshape(-1, 3)
        V, F = self.vertices, self.faces
        A, B, C = V[F[:, 0]], V[F[:, 1]], V[F[:, 2]]
        out = np.empty(len(P))
        step = max(1, int(2_000_000 // max(1, len(F))))
        step = min(step, chunk) if chunk else step
        for s in range(0, len(P), step):
            p = P[s : s + step, None, :]
            a = A[None] - p
            b = B[None] - p
            c = C[None] - p
            la = np.linalg.norm(a, axis=2)
            lb = np.linalg.norm(b, axis=2)
            lc = np.linalg.norm(c, axis=2)
            num = np.einsum("qfi,qfi->qf", a, np.cross(b, c))
            den = (
                la * lb * lc
                + np.einsum("qfi,qfi->qf", a, b) * lc
                + np.einsum("qfi,qfi->qf", b, c) * la
                + np.einsum("qfi,qfi->qf", c, a) * lb
            )
            out[s : s + step] = np.arctan2(num, den).sum(axis=1) / (2.0 * np.pi)
        return out

    def _build_pseudo_normals(self):
        V, F = self.vertices, self.faces
        fn = face_normals(V, F)
        # angle-weighted vertex pseudo-normals
        vn = np.zeros_like(V)
        for k in range(3):
            p0 = V[F[:, k]]
            e1 = V[F[:, (k + 1) % 3]] - p0
            e2 = V[F[:, (k + 2) % 3]] - p0
            n1 = np.linalg.norm(e1, axis=1)
            n2 = np.linalg.norm(e2, axis=1)
            with np.errstate(invalid="ignore", divide="ignore"):
                cosang = _dot(e1, e2) / (n1 * n2)
            ang = np.arccos(np.clip(np.nan_to_num(cosang, nan=1.0), -1.0, 1.0))
            np.add.at(vn, F[:, k], ang[:, None] * fn)
        # edge pseudo-normals: sum of the normals of the faces sharing the edge
        d = _directed_edges(F)  # row r belongs to face r % F
        key = np.sort(d, axis=1)
        uniq, inv = np.unique(key, axis=0, return_inverse=True)
        inv = inv.reshape(-1)
        en = np.zeros((len(uniq), 3))
        fidx = np.tile(np.arange(len(F)), 3)
        np.add.at(en, inv, fn[fidx])
        # per face, the edge id of AB, BC, CA
        nF = len(F)
        face_edge = np.stack([inv[:nF], inv[nF : 2 * nF], inv[2 * nF :]], axis=1)
        self._pseudo = (fn, vn, en, face_edge)

    def signed_distance(self, points, *, return_closest: bool = False):
        """Exact signed distance (negative inside) to a watertight mesh.

        With ``return_closest`` also returns the closest points ``(m, 3)``.
        """
        P = np.asarray(points, dtype=float).reshape(-1, 3)
        if self.is_empty:
            raise ValueError("signed distance to an empty mesh")
        if self.watertight_defect is not None:
            raise ValueError(
                f"signed distance needs a watertight mesh: {self.watertight_defect}"
            )
        if self._pseudo is None:
            self._build_pseudo_normals()
        fn, vn, en, face_edge = self._pseudo
        cp, dist, face, code = self._closest(P)
        n = np.empty((len(P), 3))
        c = code.astype(int)
        m_face = c == FACE
        n[m_face] = fn[face[m_face]]
        for vcode, k in ((VERT_A, 0), (VERT_B, 1), (VERT_C, 2)):
            sel = c == vcode
            n[sel] = vn[self.faces[face[sel], k]]
        for ecode, k in ((EDGE_AB, 0), (EDGE_BC, 1), (EDGE_CA, 2)):
            sel = c == ecode
            n[sel] = en[face_edge[face[sel], k]]
        s = _dot(P - cp, n)
        sign = np.sign(s)
        scale = np.linalg.norm(n, axis=1) * dist
        ambiguous = (np.abs(s) <= 1e-9 * scale) & (dist > 1e-12)
        if ambiguous.any():
            w = self.winding_number(P[ambiguous])
            sign[ambiguous] = np.where(w > 0.5, -1.0, 1.0)
        sd = sign * dist
        sd[dist == 0] = 0.0
        if return_closest:
            return sd, cp
        return sd


# --------------------------------------------------------------------------
# file I/O
# --------------------------------------------------------------------------
def _require_file(path) -> pathlib.Path:
    p = pathlib.Path(path)
    if not p.is_file():
        raise FileNotFoundError(f"mesh file not found: {p}")
    return p


def _load_obj(p: pathlib.Path) -> tuple[np.ndarray, np.ndarray]:
    verts: list[list[float]] = []
    tris: list[list[int]] = []
    with p.open("r", encoding="utf-8", errors="replace") as fh:
        for lineno, line in enumerate(fh, 1):
            parts = line.split()
            if not parts:
                continue
            tag = parts[0]
            try:
                if tag == "v":
                    verts.append([float(x) for x in parts[1:4]])
                    if len(verts[-1]) != 3:
                        raise ValueError("vertex needs 3 coordinates")
                elif tag == "f":
                    idx = []
                    for tok in parts[1:]:
                        i = int(tok.split("/")[0])
                        idx.append(i - 1 if i > 0 else len(verts) + i)
                    if len(idx) < 3:
                        raise ValueError("face needs >= 3 vertices")
                    for j in range(1, len(idx) - 1):
                        tris.append([idx[0], idx[j], idx[j + 1]])
            except ValueError as exc:
                raise ValueError(f"{p}:{lineno}: malformed OBJ line ({exc})") from None
    V = np.asarray(verts, dtype=float).reshape(-1, 3)
    F = np.asarray(tris, dtype=np.int64).reshape(-1, 3)
    if F.size and (F.min() < 0 or F.max() >= len(V)):
        raise ValueError(f"{p}: face index out of range")
    return V, F


def _load_stl(p: pathlib.Path) -> tuple[np.ndarray, np.ndarray]:
    data = p.read_bytes()
    tri = None
    if len(data) >= 84:
        (count,) = struct.unpack("<I", data[80:84])
        if len(data) == 84 + 50 * count:
            rec = np.dtype([("n", "<f4", 3), ("v", "<f4", (3, 3)), ("attr", "<u2")])
            arr = np.frombuffer(data, dtype=rec, count=count, offset=84)
            tri = arr["v"].astype(float)
    if tri is None:
        text = data.decode("ascii", errors="replace")
        if not text.lstrip().lower().startswith("solid"):
            raise ValueError(f"{p}: not a valid ASCII or binary STL file")
        coords = []
        for lineno, line in enumerate(text.splitlines(), 1):
            parts = line.split()
            if parts and parts[0].lower() == "vertex":
                try:
                    coords.append([float(x) for x in parts[1:4]])
                except ValueError:
                    raise ValueError(f"{p}:{lineno}: malformed STL vertex") from None
        if len(coords) % 3:
            raise ValueError(f"{p}: STL vertex count is not a multiple of 3")
        tri = np.asarray(coords, dtype=float).reshape(-1, 3, 3)
    V = tri.reshape(-1, 3)
    F = np.arange(len(V), dtype=np.int64).reshape(-1, 3)
    return V, F


def load_mesh(path, *, require_watertight: bool = False):
    """Load a triangle mesh from ``.obj`` or ``.stl`` (ASCII or binary).

    Duplicate vertices are welded (exact match) and faces repeating a vertex
    are dropped, then unused vertices removed.  Returns ``(V, F)``.

    Raises ``FileNotFoundError`` for a missing file, ``ValueError`` for an
    unknown extension, a malformed file, or (with ``require_watertight``) a
    mesh that is not closed and consistently oriented.
    """
    p = _require_file(path)
    ext = p.suffix.lower()
    if ext == ".obj":
        V, F = _load_obj(p)
    elif ext == ".stl":
        V, F = _load_stl(p)
    else:
        raise ValueError(
            f"unsupported mesh format '{p.suffix}' ({p}); use .obj or .stl"
        )
    V, F = weld_vertices(V, F)
    F = remove_degenerate_faces(F)
    if not len(F):
        raise ValueError(f"{p}: mesh has no (non-degenerate) faces")
    used, F = np.unique(F, return_inverse=True)
    V = V[used]
    F = F.reshape(-1, 3)
    if require_watertight:
        check_watertight(F, what=f"mesh {p}")
    return V, F


def write_obj(path, vertices, faces, *, header: str | None = None) -> pathlib.Path:
    """Write a Wavefront ``.obj`` (vertices with 17 significant digits, so a
    round trip is exact).  Creates parent directories; returns the path."""
    V, F = _as_mesh_arrays(vertices, faces)
    p = pathlib.Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    lines = []
    if header:
        lines.extend(f"# {h}" for h in header.splitlines())
    lines.extend(f"v {x!r} {y!r} {z!r}" for x, y, z in V.tolist())
    lines.extend(f"f {a} {b} {c}" for a, b, c in (F + 1).tolist())
    p.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return p


def write_stl(path, vertices, faces, *, binary: bool = True) -> pathlib.Path:
    """Write an ``.stl`` file (binary by default, else ASCII)."""
    V, F = _as_mesh_arrays(vertices, faces)
    p = pathlib.Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    n = face_normals(V, F)
    tri = V[F]
    if binary:
        rec = np.dtype([("n", "<f4", 3), ("v", "<f4", (3, 3)), ("attr", "<u2")])
        arr = np.zeros(len(F), dtype=rec)
        arr["n"] = n
        arr["v"] = tri
        header = b"drake-tactile binary STL".ljust(80, b" ")
        p.write_bytes(header + struct.pack("<I", len(F)) + arr.tobytes())
    else:
        out = ["solid drake_tactile"]
        for nn, t in zip(n.tolist(), tri.tolist(), strict=True):
            out.append(f"  facet normal {nn[0]!r} {nn[1]!r} {nn[2]!r}")
            out.append("    outer loop")
            out.extend(f"      vertex {x!r} {y!r} {z!r}" for x, y, z in t)
            out.append("    endloop")
            out.append("  endfacet")
        out.append("endsolid drake_tactile")
        p.write_text("\n".join(out) + "\n", encoding="ascii")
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
