"""Exploration strategies: greedy projected gradient (25)-(28), global Dijkstra (29).

Greedy (section VI-A): the one-step query path x0 + d t, |d| = alpha, that
maximises the linearised acquisition on the linearised surface is the
acquisition gradient projected onto the estimated tangent plane, eq. (28):

    d* = alpha P_n grad a / |P_n grad a|,   P_n = I - n n^T   (15).

Global (section VI-B): the geodesic from the current position to the maximum
of the acquisition on the estimated surface, with distances warped by 1/a,
eq. (29), solved with Dijkstra on the marching-cubes mesh and followed with a
receding horizon.

Frontier (not in the paper; docs/decisions.md, "Going where it never
touched"): the greedy step while it finds new ground, and when the tip
re-treads ground it covered earlier, a shortest path on the learned surface
to the nearest vertex no contact has come near (:class:`FrontierStrategy`).

No pydrake import; meshes only need ``vertices`` (V, 3) and ``faces`` (F, 3).
"""

from __future__ import annotations

import dataclasses as dc

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import dijkstra
from scipy.spatial import cKDTree

from drake_tactile.acquisition import Acquisition, as_points

__all__ = [
    "FrontierPlan",
    "FrontierStrategy",
    "GlobalPlan",
    "GlobalStrategy",
    "GreedyStrategy",
    "arc_lengths",
    "direction_along_path",
    "edge_weights",
    "greedy_direction",
    "mesh_edges",
    "mesh_graph_weights",
    "normal_servo_direction",
    "point_at_arc_length",
    "positive_weights",
    "receding_horizon",
    "tangent_basis",
    "uncovered_vertices",
]

# A projected gradient is "vanishing" when |P grad a| <= max(_ABS_TOL,
# _REL_TOL * |grad a|): relative, because an acquisition gradient that is
# (numerically) parallel to the normal has no meaningful tangential part
# whatever its size; absolute, for a gradient that is itself zero.
_REL_TOL = 1e-9
_ABS_TOL = 1e-15


def _vector3(v, name: str) -> np.ndarray:
    a = np.asarray(v, dtype=float).reshape(-1)
    if a.shape != (3,):
        raise ValueError(f"{name} must have 3 entries, got shape {a.shape}")
    return a


def _unit_normal(normal) -> np.ndarray | None:
    n = _vector3(normal, "normal")
    norm = float(np.linalg.norm(n))
    if not np.isfinite(norm) or norm <= 1e-12:
        return None
    return n / norm


def tangent_basis(normal) -> tuple[np.ndarray, np.ndarray]:
    """A deterministic orthonormal basis (t1, t2) of the plane orthogonal to n.

    t1 = normalize(e x n) where e is the coordinate axis least aligned with n
    (the first such axis on ties); t2 = n x t1, so (t1, t2, n) is
    right-handed. A zero normal is treated as +z.
    """
    n = _unit_normal(normal)
    if n is None:
        n = np.array([0.0, 0.0, 1.0])
    e = np.zeros(3)
    e[int(np.argmin(np.abs(n)))] = 1.0
    t1 = np.cross(e, n)
    t1 /= np.linalg.norm(t1)
    t2 = np.cross(n, t1)
    return t1, t2


def _project(n: np.ndarray | None, v: np.ndarray) -> np.ndarray:
    """P_n v = (I - n n^T) v (eq. 15); the identity when n is None."""
    if n is None:
        return v.copy()
    return v - n * float(n @ v)


def greedy_direction(
    normal,
    gradient,
    alpha: float,
    previous=None,
    reversal_cosine: float | None = -0.5,
) -> np.ndarray:
    """The greedy exploration direction of eq. (28), with a reversal guard.

    d* = alpha P_n grad a / |P_n grad a| with the tangent projector
    P_n = I - n n^T of eq. (15). It maximises grad a^T d over the tangent
    directions of length alpha, eq. (27).

    Special cases (all results have length alpha and lie on the tangent plane):

    - Vanishing projected gradient, |P_n grad a| <= max(1e-15, 1e-9 |grad a|)
      (e.g. a flat acquisition, or its gradient along the normal): the
      previous direction projected onto the new tangent plane, rescaled to
      alpha; with no usable previous direction (None, or parallel to n), the
      first vector t1 of :func:`tangent_basis` times alpha.
    - Reversal guard (drake_notes, "Guard greedy against reversal"): if the
      new direction has cosine < ``reversal_cosine`` with ``previous``, the
      previous direction projected onto the new tangent plane (rescaled to
      alpha) is kept instead, which stops the tip shuttling back and forth
      when the GP normal wobbles. ``reversal_cosine=None`` disables the guard.
    - A zero or non-finite normal means no tangent plane: P_n = I.

    Args:
        normal: (3,) estimated surface normal n_F(x0) (any length).
        gradient: (3,) acquisition gradient grad a(x0).
        alpha: step length [m], > 0.
        previous: (3,) the previous direction, or None.
        reversal_cosine: the reversal threshold in [-1, 1], or None.

    Returns:
        (3,) the direction d.
    """
    alpha = float(alpha)
    if not np.isfinite(alpha) or alpha <= 0.0:
        raise ValueError(f"alpha must be finite and > 0, got {alpha}")
    n = _unit_normal(normal)
    g = _vector3(gradient, "gradient")
    if not np.all(np.isfinite(g)):
        g = np.zeros(3)

    prev_projected = None
    if previous is not None:
        prev = _vector3(previous, "previous")
        if np.all(np.isfinite(prev)):
            p = _project(n, prev)
            pn = float(np.linalg.norm(p))
            if pn > max(_ABS_TOL, _REL_TOL * float(np.linalg.norm(prev))):
                prev_projected = alpha * p / pn

    pg = _project(n, g)
    pg_norm = float(np.linalg.norm(pg))
    if pg_norm <= max(_ABS_TOL, _REL_TOL * float(np.linalg.norm(g))):
        if prev_projected is not None:
            return prev_projected
        return alpha * tangent_basis(normal)[0]

    d = alpha * pg / pg_norm
    if reversal_cosine is not None and prev_projected is not None:
        prev = _vector3(previous, "previous")
        cosine = float(d @ prev) / (alpha * float(np.linalg.norm(prev)))
        if cosine < float(reversal_cosine):
            return prev_projected
    return d


def normal_servo_direction(
    measured_normal,
    desired_normal,
    alpha: float,
    *,
    full_speed_sine: float = 0.17365,
) -> np.ndarray:
    """Greedy normal finding (28)/(30) on the measured contact normal.

    With the measured outward normal n_m in place of the GP normal n_F in
    (30), a = <u, n_m> for u = n_d / |n_d|. On a convex surface the
    normal turns toward the direction of motion, so the tangent direction
    that raises a fastest is the tangential part of u,
    t = (I - n_m n_m^T) u (the curvature of (30)'s gradient, H / |g|, is a
    positive multiple of the identity on a sphere; the paper's greedy normal
    finding assumes convexity too, section VI). The step is

        d = alpha min(1, |t| / s0) t / |t|,   |t| = sin(angle(n_m, n_d)),

    full length alpha while the normal is more than asin(s0) from n_d
    (s0 = ``full_speed_sine``, 0.17365: 10 degrees) and shrinking linearly
    with sin(angle) inside, so the tip settles on the goal instead of
    sliding through it. At n_m = n_d it is zero; at n_m = -n_d (t = 0, the
    goal on the far side) it is alpha times the first tangent of
    :func:`tangent_basis`. A zero measured normal gives a zero step.

    Args:
        measured_normal: (3,) n_m (any length), e.g. the tip centre minus
            the contact point.
        desired_normal: (3,) n_d (any nonzero length).
        alpha: step length [m], > 0.
        full_speed_sine: s0 in (0, 1].

    Returns:
        (3,) the direction d, on the tangent plane of n_m.
    """
    alpha = float(alpha)
    if not np.isfinite(alpha) or alpha <= 0.0:
        raise ValueError(f"alpha must be finite and > 0, got {alpha}")
    s0 = float(full_speed_sine)
    if not (np.isfinite(s0) and 0.0 < s0 <= 1.0):
        raise ValueError(f"full_speed_sine must be in (0, 1], got {s0}")
    u = _unit_normal(desired_normal)
    if u is None:
        raise ValueError("desired_normal must be finite and nonzero")
    n = _unit_normal(measured_normal)
    if n is None:
        return np.zeros(3)
    t = _project(n, u)
    sine = float(np.linalg.norm(t))
    if sine <= 1e-12:
        if float(n @ u) > 0.0:
            return np.zeros(3)
        return alpha * tangent_basis(n)[0]
    return alpha * min(1.0, sine / s0) * t / sine


class GreedyStrategy:
    """Greedy exploration, section VI-A: repeated one-step paths (25)-(28).

    Args:
        acquisition: the :class:`~drake_tactile.acquisition.Acquisition`.
        alpha: the step length of eq. (25) [m]; the paper used 0.04.
        reversal_guard: keep the previous direction when the new one reverses
            it (cosine < ``reversal_cosine``), see :func:`greedy_direction`.
        reversal_cosine: the reversal threshold.
    """

    def __init__(
        self,
        acquisition: Acquisition,
        alpha: float = 0.04,
        reversal_guard: bool = True,
        reversal_cosine: float = -0.5,
    ):
        if not np.isfinite(alpha) or alpha <= 0.0:
            raise ValueError(f"alpha must be finite and > 0, got {alpha}")
        self.acquisition = acquisition
        self.alpha = float(alpha)
        self.reversal_guard = bool(reversal_guard)
        self.reversal_cosine = float(reversal_cosine)

    def step(self, gp, x, previous=None) -> np.ndarray:
        """The direction d (3,) at x (3,) from the GP normal and grad a (28)."""
        P = as_points(x)[:1]
        normal = np.asarray(gp.normal(P), dtype=float).reshape(-1, 3)[0]
        gradient = np.asarray(self.acquisition.gradient(gp, P), dtype=float).reshape(
            -1, 3
        )[0]
        return greedy_direction(
            normal,
            gradient,
            self.alpha,
            previous=previous,
            reversal_cosine=self.reversal_cosine if self.reversal_guard else None,
        )


# ---------------------------------------------------------------------------
# Global strategy (29).


def mesh_edges(faces) -> np.ndarray:
    """The unique undirected edges (E, 2) of a triangle list (F, 3), i < j.

    Degenerate edges (a face repeating a vertex) are dropped.
    """
    F = np.asarray(faces, dtype=np.int64).reshape(-1, 3)
    if F.size == 0:
        return np.zeros((0, 2), dtype=np.int64)
    E = np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]], axis=0)
    E = np.sort(E, axis=1)
    E = E[E[:, 0] != E[:, 1]]
    return np.unique(E, axis=0)


def positive_weights(values, positivity: str = "auto") -> np.ndarray:
    """Maps acquisition values (V,) to a strictly positive function for (29).

    The warped length of eq. (29) integrates 1/a, so a must be positive. The
    variance (9) already is; a general acquisition such as normal finding (30)
    in [-1, 1] or one with the range potential (32) is not. The map:

    - ``"auto"``: the values unchanged when all are finite and > 0, else
      ``"shift"``;
    - ``"shift"``: a' = a - min(a) + eps with eps = 1e-3 (max(a) - min(a)) +
      1e-12, so the best vertex keeps the smallest warp, the worst vertex
      costs about 1000 times as much per metre as the best one, and a
      constant acquisition gives (large but) equal weights;
    - ``"raw"``: the values unchanged; ValueError if any is <= 0.

    Non-finite values (a GP evaluated far out) are replaced by the finite
    minimum first (by 0 if none is finite).
    """
    a = np.asarray(values, dtype=float).reshape(-1).copy()
    finite = np.isfinite(a)
    if not np.all(finite):
        a[~finite] = a[finite].min() if np.any(finite) else 0.0
    if positivity not in ("auto", "shift", "raw"):
        raise ValueError(
            f"positivity must be 'auto', 'shift' or 'raw', got {positivity!r}"
        )
    if a.size == 0:
        return a
    if positivity == "raw":
        if np.any(a <= 0.0):
            raise ValueError("positivity='raw' needs a strictly positive acquisition")
        return a
    if positivity == "auto" and np.all(a > 0.0):
        return a
    lo, hi = float(a.min()), float(a.max())
    return a - lo + (1e-3 * (hi - lo) + 1e-12)


def edge_weights(lengths, a_i, a_j) -> np.ndarray:
    """Line integrals of 1/a along straight edges with a linear in between.

    For a(t) = a_i + t (a_j - a_i), t in [0, 1], and edge length L:

        int_0^1 L / a(t) dt = L (ln a_j - ln a_i) / (a_j - a_i),

    evaluated stably as L log1p(u) / (a_i u) with u = (a_j - a_i) / a_i, and
    with the series L (1 - u/2 + u^2/3) / a_i for |u| < 1e-5 (-> L / a_i at
    a_i = a_j). Needs a_i, a_j > 0.
    """
    L = np.asarray(lengths, dtype=float)
    ai = np.asarray(a_i, dtype=float)
    aj = np.asarray(a_j, dtype=float)
    u = (aj - ai) / ai
    small = np.abs(u) < 1e-5
    factor = np.empty_like(u)
    us = u[small]
    factor[small] = 1.0 - us / 2.0 + us * us / 3.0
    ub = u[~small]
    factor[~small] = np.log1p(ub) / ub
    return L * factor / ai


def mesh_graph_weights(mesh, vertex_acquisition, positivity: str = "auto"):
    """The weighted mesh graph (V, E, W) of section VI-B.

    Args:
        mesh: anything with ``vertices`` (V, 3) and ``faces`` (F, 3).
        vertex_acquisition: (V,) the acquisition at the vertices; mapped to a
            positive function with :func:`positive_weights`.
        positivity: see :func:`positive_weights`.

    Returns:
        A symmetric ``scipy.sparse.csr_matrix`` (V, V); entry (i, j) for each
        mesh edge is the line integral of 1/a along the edge
        (:func:`edge_weights`), floored at 1e-300 so that zero-length
        (duplicate-vertex) edges stay edges.
    """
    V = np.asarray(mesh.vertices, dtype=float).reshape(-1, 3)
    nv = V.shape[0]
    a = np.asarray(vertex_acquisition, dtype=float).reshape(-1)
    if a.shape != (nv,):
        raise ValueError(
            f"vertex_acquisition must have one value per vertex ({nv}), "
            f"got shape {a.shape}"
        )
    E = mesh_edges(mesh.faces)
    if E.size and (E.min() < 0 or E.max() >= nv):
        raise ValueError("mesh faces index vertices out of range")
    if E.shape[0] == 0:
        return sp.csr_matrix((nv, nv))
    a = positive_weights(a, positivity)
    i, j = E[:, 0], E[:, 1]
    lengths = np.linalg.norm(V[j] - V[i], axis=1)
    w = np.maximum(edge_weights(lengths, a[i], a[j]), 1e-300)
    rows = np.concatenate([i, j])
    cols = np.concatenate([j, i])
    return sp.csr_matrix((np.concatenate([w, w]), (rows, cols)), shape=(nv, nv))


@dc.dataclass(frozen=True)
class GlobalPlan:
    """One solution of (29) on the mesh graph.

    Attributes:
        path: (k, 3) the planned path: x0 (when not already at the start
            vertex) followed by the vertex positions from start to target.
        vertex_path: (j,) the mesh vertex indices from start to target.
        start: the vertex nearest x0.
        target: the vertex of maximal acquisition in start's component.
        cost: the warped length (29a) of the vertex path.
        vertex_acquisition: (V,) the acquisition values at the vertices.
    """

    path: np.ndarray
    vertex_path: np.ndarray
    start: int
    target: int
    cost: float
    vertex_acquisition: np.ndarray


class GlobalStrategy:
    """Global exploration, section VI-B: Dijkstra geodesics of (29).

    ``plan`` solves (29) on the current surface mesh: the target x* is the
    vertex of maximal acquisition (29d), the start the vertex nearest x0
    (29c), edge weights the line integral of 1/a (29a). ``receding_horizon``
    keeps the first ``horizon`` metres of it.

    Disconnected meshes (marching cubes often yields small islands): the
    target is chosen among the vertices reachable from the start vertex, so
    the path always exists; a larger maximum on another island is ignored
    until the robot's component reaches it.

    Args:
        acquisition: the :class:`~drake_tactile.acquisition.Acquisition`.
        horizon: the receding-horizon path length [m].
        positivity: how a non-positive acquisition is mapped to weights, see
            :func:`positive_weights`.
    """

    def __init__(
        self, acquisition: Acquisition, horizon: float = 0.1, positivity="auto"
    ):
        if not np.isfinite(horizon) or horizon <= 0.0:
            raise ValueError(f"horizon must be finite and > 0, got {horizon}")
        positive_weights(np.ones(1), positivity)  # validates the option
        self.acquisition = acquisition
        self.horizon = float(horizon)
        self.positivity = positivity

    def plan_details(self, gp, mesh, x0) -> GlobalPlan:
        """Solves (29) on ``mesh`` from ``x0`` (3,); see :class:`GlobalPlan`."""
        V = np.asarray(mesh.vertices, dtype=float).reshape(-1, 3)
        F = np.asarray(mesh.faces).reshape(-1, 3)
        if V.shape[0] == 0 or F.shape[0] == 0:
            raise ValueError("cannot plan a global path on an empty mesh")
        x0 = _vector3(x0, "x0")
        a = np.asarray(self.acquisition.value(gp, V), dtype=float).reshape(-1)
        W = mesh_graph_weights(mesh, a, self.positivity)
        start = int(cKDTree(V).query(x0)[1])
        dist, pred = dijkstra(
            W, directed=False, indices=start, return_predecessors=True
        )
        reachable = np.isfinite(dist)
        scores = np.where(np.isfinite(a), a, -np.inf)
        scores = np.where(reachable, scores, -np.inf)
        target = int(np.argmax(scores)) if np.any(np.isfinite(scores)) else start
        vertex_path = [target]
        while vertex_path[-1] != start:
            p = int(pred[vertex_path[-1]])
            if p < 0:  # cannot happen for a reachable target
                raise RuntimeError("broken Dijkstra predecessor chain")
            vertex_path.append(p)
        vertex_path = np.array(vertex_path[::-1], dtype=np.int64)
        path = V[vertex_path]
        if np.linalg.norm(x0 - path[0]) > 1e-9:
            path = np.vstack([x0, path])
        return GlobalPlan(
            path=path,
            vertex_path=vertex_path,
            start=start,
            target=target,
            cost=float(dist[target]),
            vertex_acquisition=a,
        )

    def plan(self, gp, mesh, x0) -> np.ndarray:
        """The planned path (k, 3) from x0 to the acquisition maximum (29)."""
        return self.plan_details(gp, mesh, x0).path

    def receding_horizon(self, path, length: float | None = None) -> np.ndarray:
        """:func:`receding_horizon` of ``path`` at ``length`` (default ``horizon``)."""
        return receding_horizon(path, self.horizon if length is None else length)

    def horizon_path(self, gp, mesh, x0) -> np.ndarray:
        """The first ``horizon`` metres of :meth:`plan`, (j, 3)."""
        return receding_horizon(self.plan(gp, mesh, x0), self.horizon)


# ---------------------------------------------------------------------------
# Frontier strategy (coverage; not in the paper).


def uncovered_vertices(vertices, contacts, radius: float) -> np.ndarray:
    """(V,) bool: the vertices farther than ``radius`` from every contact.

    The same test as the coverage score's "learned" (``coverage.py``), here
    on the learned surface, which the robot has, instead of the true one.
    """
    V = np.asarray(vertices, dtype=float).reshape(-1, 3)
    C = np.asarray(contacts, dtype=float).reshape(-1, 3)
    if not len(C) or not len(V):
        return np.ones(len(V), dtype=bool)
    distance, _ = cKDTree(C).query(V, distance_upper_bound=float(radius))
    return ~np.isfinite(distance)


@dc.dataclass(frozen=True)
class FrontierPlan:
    """One frontier path on the mesh graph.

    Attributes:
        path: (k, 3) x0 (when not at the start vertex), then the vertices
            from the start vertex to the target.
        target: the frontier vertex the path ends at.
        length: the path's length on the mesh [m].
    """

    path: np.ndarray
    target: int
    length: float


class FrontierStrategy:
    """Coverage-seeking exploration on the learned surface (not in the paper).

    The greedy step (28) climbs the variance (9) locally; with the
    inverse-multiquadric kernel the variance is flat far from the data and a
    local climb can circle over ground it has covered while a part of the
    object stays untouched (docs/decisions.md, "Coverage"). Frontier-based
    exploration (Yamauchi, 1997) on the learned surface: a vertex of the
    marching-cubes mesh is a *frontier* vertex when no contact lies within
    ``radius`` of it; :meth:`plan` gives the shortest path on the mesh graph
    (Dijkstra with the edges' lengths, the unwarped (29)) from the vertex
    nearest x0 to the nearest frontier vertex of its component.

    Frontier vertices below ``z_limit`` (the range restriction (31)-(32))
    and within ``radius`` of an ``avoid`` point (targets given up on) do not
    count.

    Args:
        radius: a contact covers the surface within this distance [m].
        z_limit: no frontier below this height [m]; None = none.
    """

    def __init__(self, *, radius: float = 0.05, z_limit: float | None = None):
        if not np.isfinite(radius) or radius <= 0.0:
            raise ValueError(f"radius must be finite and > 0, got {radius}")
        self.radius = float(radius)
        self.z_limit = None if z_limit is None else float(z_limit)

    def frontier(self, vertices, contacts, avoid=None) -> np.ndarray:
        """(V,) bool: the frontier vertices of ``vertices`` (see the class)."""
        V = np.asarray(vertices, dtype=float).reshape(-1, 3)
        mask = uncovered_vertices(V, contacts, self.radius)
        if self.z_limit is not None:
            mask &= V[:, 2] >= self.z_limit
        if avoid is not None and len(avoid):
            mask &= uncovered_vertices(V, avoid, self.radius)
        return mask

    def plan(self, mesh, x0, contacts, avoid=None) -> FrontierPlan | None:
        """The path to the nearest frontier vertex, or None when the tip's
        component of ``mesh`` has none (the learned surface is covered)."""
        V = np.asarray(mesh.vertices, dtype=float).reshape(-1, 3)
        if V.shape[0] == 0:
            return None
        x0 = _vector3(x0, "x0")
        frontier = self.frontier(V, contacts, avoid)
        if not np.any(frontier):
            return None
        W = mesh_graph_weights(mesh, np.ones(V.shape[0]))
        start = int(cKDTree(V).query(x0)[1])
        dist, pred = dijkstra(
            W, directed=False, indices=start, return_predecessors=True
        )
        cost = np.where(frontier & np.isfinite(dist), dist, np.inf)
        target = int(np.argmin(cost))
        if not np.isfinite(cost[target]):
            return None
        vertex_path = [target]
        while vertex_path[-1] != start:
            vertex_path.append(int(pred[vertex_path[-1]]))
        path = V[np.array(vertex_path[::-1], dtype=np.int64)]
        if np.linalg.norm(x0 - path[0]) > 1e-9:
            path = np.vstack([x0, path])
        return FrontierPlan(
            path=path, target=target, length=float(arc_lengths(path)[-1])
        )


# ---------------------------------------------------------------------------
# Polyline helpers.


def _polyline(path) -> np.ndarray:
    P = np.asarray(path, dtype=float)
    if P.ndim != 2 or P.shape[1] != 3 or P.shape[0] == 0:
        raise ValueError(f"path must be a nonempty (k, 3) array, got {P.shape}")
    return P


def arc_lengths(path) -> np.ndarray:
    """Cumulative arc length (k,) along a polyline (k, 3), starting at 0."""
    P = _polyline(path)
    seg = np.linalg.norm(np.diff(P, axis=0), axis=1)
    return np.concatenate([[0.0], np.cumsum(seg)])


def point_at_arc_length(path, s: float) -> np.ndarray:
    """The point (3,) at arc length s along the polyline, clamped to its ends."""
    P = _polyline(path)
    S = arc_lengths(P)
    s = float(np.clip(s, 0.0, S[-1]))
    if P.shape[0] == 1 or s >= S[-1]:
        return P[-1].copy()
    j = int(np.searchsorted(S, s, side="right") - 1)
    j = min(max(j, 0), P.shape[0] - 2)
    L = S[j + 1] - S[j]
    t = 0.0 if L <= 0.0 else (s - S[j]) / L
    return P[j] + t * (P[j + 1] - P[j])


def receding_horizon(path, length: float) -> np.ndarray:
    """The first part (j, 3) of ``path`` with arc length exactly ``length``.

    Keeps the vertices with arc length < ``length`` and ends with the point
    linearly interpolated at arc length ``length``; returns (a copy of) the
    whole path when it is shorter. ``length = 0`` gives the first point.
    """
    P = _polyline(path)
    length = float(length)
    if not np.isfinite(length) or length < 0.0:
        raise ValueError(f"length must be finite and >= 0, got {length}")
    S = arc_lengths(P)
    if length >= S[-1]:
        return P.copy()
    keep = P[S < length]
    if keep.shape[0] == 0:
        return P[:1].copy()
    return np.vstack([keep, point_at_arc_length(P, length)])


def _closest_arc_length(P: np.ndarray, S: np.ndarray, x: np.ndarray) -> float:
    """Arc length of the polyline point closest to x (first one on ties)."""
    if P.shape[0] == 1:
        return 0.0
    A, B = P[:-1], P[1:]
    AB = B - A
    L2 = np.einsum("ij,ij->i", AB, AB)
    t = np.einsum("ij,ij->i", x[None, :] - A, AB)
    t = np.where(L2 > 0.0, t / np.where(L2 > 0.0, L2, 1.0), 0.0)
    t = np.clip(t, 0.0, 1.0)
    Q = A + t[:, None] * AB
    d2 = np.einsum("ij,ij->i", Q - x, Q - x)
    k = int(np.argmin(d2))
    return float(S[k] + t[k] * (S[k + 1] - S[k]))


def direction_along_path(path, x, lookahead: float) -> np.ndarray:
    """The vector (3,) from x to the path point ``lookahead`` metres ahead.

    "Ahead" is measured along the path from the path point closest to x; the
    look-ahead point is clamped to the path's end, so near (or past) the end
    the vector points to the end (and is zero exactly there). Turns a
    planned path into an exploration direction d (a pure-pursuit rule).
    """
    P = _polyline(path)
    x = _vector3(x, "x")
    lookahead = float(lookahead)
    if not np.isfinite(lookahead) or lookahead < 0.0:
        raise ValueError(f"lookahead must be finite and >= 0, got {lookahead}")
    S = arc_lengths(P)
    s0 = _closest_arc_length(P, S, x)
    return point_at_arc_length(P, s0 + lookahead) - x
