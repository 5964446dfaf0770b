"""Ground-truth shapes shared by the simulator and the metrics (no pydrake).

Every shape implements :class:`GroundTruthObject`:

* ``signed_distance(P) -> (m,)`` exact Euclidean signed distance, negative
  inside.  ``P`` is ``(m, 3)`` or a single point ``(3,)`` (treated as
  ``m = 1``; the result is then shape ``(1,)``).
* ``closest_point(P) -> (m, 3)`` exact closest point on the surface.
* ``sample_surface(n, rng, include_support=False) -> (n, 3)`` uniform by
  area; without ``include_support`` the face resting on the support plane
  (floor / table top) is excluded.
* ``is_support(P, tol=1e-3) -> (m,) bool`` points on that contact face.
* ``support_height`` z of the support plane, or ``None`` in free space.
* ``bounds -> (2, 3)`` axis-aligned bounds (lower, upper) in world.
* ``triangle_mesh(resolution=None) -> (V, F)`` watertight, outward CCW
  triangles in world coordinates.  ``resolution`` is the maximum chordal
  deviation [m] from the exact surface for curved shapes (default
  :data:`DEFAULT_CHORD_TOLERANCE` = 0.5 mm); boxes and loaded meshes are
  returned exactly and ignore it.
* ``write_mesh(path) -> pathlib.Path`` writes that mesh as ``.obj``.
* ``name``, ``describe()`` (a JSON-ready dict), ``volume``, ``area``.

``position`` places the object frame origin in the world and ``yaw``
(``make_object(..., yaw=...)``) turns the object about the vertical axis
through it; with yaw 0 every shape is axis aligned.  What the origin is
depends on the shape and is documented per class.  :func:`make_object`
builds a shape by name.

Exactness: box, sphere, cylinder and the salad bowl have closed-form
distances (the two solids of revolution via exact distances to line segments
and circular arcs of their 2-D meridian profile); the ellipsoid uses Eberly's
robust bisection ("Distance from a point to an ellipse, an ellipsoid, or a
hyperellipsoid", 2013) to machine precision; a mesh object is exact for its
triangles (see :mod:`drake_tactile.geometry`).
"""

from __future__ import annotations

import abc
import inspect
import math
import pathlib

import numpy as np
from scipy.optimize import brentq
from scipy.special import elliprg

from . import geometry

__all__ = [
    "DEFAULT_CHORD_TOLERANCE",
    "Box",
    "Cylinder",
    "Ellipsoid",
    "GroundTruthObject",
    "MeshObject",
    "SaladBowl",
    "Sphere",
    "make_object",
    "SHAPES",
]

DEFAULT_CHORD_TOLERANCE = 5e-4
"""Default max chordal error [m] of ``triangle_mesh()`` for curved shapes."""

_TWO_PI = 2.0 * math.pi


# --------------------------------------------------------------------------
# small helpers
# --------------------------------------------------------------------------
def _points(P) -> np.ndarray:
    P = np.asarray(P, dtype=float)
    if P.shape == (3,):
        return P.reshape(1, 3)
    if P.ndim != 2 or P.shape[1] != 3:
        raise ValueError(f"points must have shape (m, 3) or (3,), got {P.shape}")
    return P


def _vec3(v, what: str) -> np.ndarray:
    a = np.asarray(v, dtype=float)
    if a.shape != (3,) or not np.all(np.isfinite(a)):
        raise ValueError(f"{what} must be 3 finite numbers, got {v!r}")
    return a


def _positive(x, what: str) -> float:
    try:
        v = float(x)
    except (TypeError, ValueError):
        raise ValueError(f"{what} must be a positive number, got {x!r}") from None
    if not (math.isfinite(v) and v > 0):
        raise ValueError(f"{what} must be a positive number, got {x!r}")
    return v


def _positive3(v, what: str) -> np.ndarray:
    a = np.asarray(v, dtype=float)
    if a.shape != (3,) or not np.all(np.isfinite(a)) or np.any(a <= 0):
        raise ValueError(f"{what} must be 3 positive numbers, got {v!r}")
    return a


def _rng(rng) -> np.random.Generator:
    if isinstance(rng, np.random.Generator):
        return rng
    return np.random.default_rng(rng)


def _count(n) -> int:
    n_int = int(n)
    if n_int != n or n_int < 0:
        raise ValueError(f"number of samples must be a non-negative integer, got {n!r}")
    return n_int


def _tolerance(resolution) -> float:
    if resolution is None:
        return DEFAULT_CHORD_TOLERANCE
    return _positive(resolution, "mesh resolution (max chordal error)")


# --------------------------------------------------------------------------
# base class
# --------------------------------------------------------------------------
class GroundTruthObject(abc.ABC):
    """An exactly known, rigid solid in world coordinates.

    The object frame is the world frame turned by ``yaw`` about z and
    translated by ``position``: world = R_z(yaw) local + position. Distances
    are invariant under that rigid motion, so every exact local query stays
    exact in the world.
    """

    name: str = "object"

    def __init__(self, position=(0.0, 0.0, 0.0)):
        self._position = _vec3(position, "position")
        self._yaw = 0.0
        # Rows are world vectors: local = (P - p) @ R, world = local @ R.T + p.
        self._rotation = np.eye(3)
        self._mesh_cache: dict[float | None, tuple[np.ndarray, np.ndarray]] = {}

    def _set_yaw(self, yaw: float) -> None:
        """Turns the object by ``yaw`` [rad] about the vertical axis through
        ``position`` (used by :func:`make_object`)."""
        yaw = float(yaw)
        if not math.isfinite(yaw):
            raise ValueError(f"yaw must be a finite angle [rad], got {yaw}")
        c, s = math.cos(yaw), math.sin(yaw)
        self._yaw = yaw
        self._rotation = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        self._mesh_cache.clear()

    def _to_local(self, P) -> np.ndarray:
        Q = _points(P) - self._position
        return Q if self._yaw == 0.0 else Q @ self._rotation

    def _to_world(self, Q: np.ndarray) -> np.ndarray:
        W = Q if self._yaw == 0.0 else Q @ self._rotation.T
        return W + self._position

    # ---- to implement (object frame: see the class docstring)
    @abc.abstractmethod
    def _closest_local(self, Q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(closest points (m,3), signed distances (m,)) in the object frame."""

    @abc.abstractmethod
    def _sample_local(
        self, n: int, rng: np.random.Generator, include_support: bool
    ) -> np.ndarray: ...

    @abc.abstractmethod
    def _mesh_local(self, tol: float) -> tuple[np.ndarray, np.ndarray]: ...

    @abc.abstractmethod
    def _bounds_local(self) -> np.ndarray: ...

    @abc.abstractmethod
    def _params(self) -> dict: ...

    def _sd_local(self, Q: np.ndarray) -> np.ndarray:
        return self._closest_local(Q)[1]

    def _support_local(self, Q: np.ndarray, tol: float) -> np.ndarray:
        return np.zeros(len(Q), dtype=bool)

    # ---- public API ------------------------------------------------------
    @property
    def position(self) -> np.ndarray:
        """World position of the object frame origin (copy)."""
        return self._position.copy()

    @property
    def yaw(self) -> float:
        """Rotation of the object frame about the world z axis [rad]."""
        return self._yaw

    @property
    def support_height(self) -> float | None:
        """z of the support plane the object stands on; ``None`` when the
        object is held in free space."""
        return None

    @property
    def bounds(self) -> np.ndarray:
        """``(2, 3)`` world axis-aligned bounds (lower, upper); for a turned
        object, the bounds of its finest triangle mesh."""
        if self._yaw == 0.0:
            return self._bounds_local() + self._position
        V, _ = self.triangle_mesh(DEFAULT_CHORD_TOLERANCE / 10)
        return np.array([V.min(axis=0), V.max(axis=0)])

    def signed_distance(self, P) -> np.ndarray:
        """Exact Euclidean signed distance ``(m,)``, negative inside."""
        return self._sd_local(self._to_local(P))

    def closest_point(self, P) -> np.ndarray:
        """Exact closest surface point ``(m, 3)``."""
        cp, _ = self._closest_local(self._to_local(P))
        return self._to_world(cp)

    def closest_point_and_distance(self, P) -> tuple[np.ndarray, np.ndarray]:
        """``(closest point (m,3), signed distance (m,))`` in one pass."""
        cp, sd = self._closest_local(self._to_local(P))
        return self._to_world(cp), sd

    def sample_surface(
        self, n: int, rng=None, include_support: bool = False
    ) -> np.ndarray:
        """``n`` points uniform by area on the surface (``(n, 3)``).

        ``rng`` is a ``np.random.Generator`` (an int seed or ``None`` is
        accepted too).  With ``include_support=False`` the face lying on the
        support plane is excluded (objects in free space have none).
        """
        n = _count(n)
        if n == 0:
            return np.zeros((0, 3))
        return self._to_world(self._sample_local(n, _rng(rng), bool(include_support)))

    def is_support(self, P, tol: float = 1e-3) -> np.ndarray:
        """``(m,)`` bool: points within ``tol`` of the support-plane contact
        face (all ``False`` in free space)."""
        Q = self._to_local(P)
        if self.support_height is None:
            return np.zeros(len(Q), dtype=bool)
        return self._support_local(Q, float(tol))

    def triangle_mesh(
        self, resolution: float | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """Watertight outward-CCW triangle mesh ``(V (V,3), F (F,3))`` in
        world coordinates; ``resolution`` = max chordal error [m]."""
        key = None if resolution is None else float(resolution)
        if key not in self._mesh_cache:
            V, F = self._mesh_local(_tolerance(resolution))
            self._mesh_cache[key] = (V, F)
        V, F = self._mesh_cache[key]
        return self._to_world(V), F.copy()

    def write_mesh(self, path, resolution: float | None = None) -> pathlib.Path:
        """Write ``triangle_mesh(resolution)`` (world coordinates) as a
        watertight ``.obj``; returns the path.  Parent dirs are created."""
        p = pathlib.Path(path)
        if p.suffix.lower() != ".obj":
            raise ValueError(f"write_mesh writes .obj files, got {p}")
        V, F = self.triangle_mesh(resolution)
        return geometry.write_obj(
            p, V, F, header=f"drake-tactile ground truth: {self.describe()}"
        )

    @property
    def volume(self) -> float:
        """Enclosed volume [m^3]."""
        V, F = self.triangle_mesh(DEFAULT_CHORD_TOLERANCE / 10)
        return geometry.mesh_volume(V, F)

    @property
    def area(self) -> float:
        """Total surface area [m^2] (including any support face)."""
        V, F = self.triangle_mesh(DEFAULT_CHORD_TOLERANCE / 10)
        return geometry.mesh_area(V, F)

    def describe(self) -> dict:
        """JSON-ready summary for run.json."""
        d = {"shape": self.name}
        d.update(self._params())
        d["position"] = [float(x) for x in self._position]
        d["yaw"] = self._yaw
        sh = self.support_height
        d["support_height"] = None if sh is None else float(sh)
        return d

    def __repr__(self) -> str:
        args = ", ".join(
            f"{k}={v!r}" for k, v in self.describe().items() if k != "shape"
        )
        return f"{type(self).__name__}({args})"


# --------------------------------------------------------------------------
# box
# --------------------------------------------------------------------------
# two triangles per face: -z, +z, -y, +y, +x, -x (vertex ids as in Box._mesh_local)
# fmt: off
_BOX_FACES = np.array(
    [[0, 2, 1], [0, 3, 2], [4, 5, 6], [4, 6, 7], [0, 1, 5], [0, 5, 4],
     [2, 3, 7], [2, 7, 6], [1, 2, 6], [1, 6, 5], [0, 4, 7], [0, 7, 3]],
    dtype=np.int64,
)
# fmt: on


class Box(GroundTruthObject):
    """Axis-aligned box; ``position`` is the box centre.

    ``Box(size=(0.5, 0.5, 0.25))`` is the paper's simulated object.  With
    ``on_support=True`` it stands on a floor at ``z = position_z - size_z/2``
    (``support_height``) and the bottom face is the support face.
    """

    name = "box"

    def __init__(
        self, size=(0.5, 0.5, 0.25), position=(0.0, 0.0, 0.0), on_support=False
    ):
        super().__init__(position)
        self.size = _positive3(size, "box size")
        self.half = self.size / 2.0
        self.on_support = bool(on_support)

    @property
    def support_height(self):
        if not self.on_support:
            return None
        return float(self._position[2] - self.half[2])

    def _params(self):
        return {"size": self.size.tolist(), "on_support": self.on_support}

    def _bounds_local(self):
        return np.stack([-self.half, self.half])

    def _sd_local(self, Q):
        q = np.abs(Q) - self.half
        outside = np.linalg.norm(np.maximum(q, 0.0), axis=1)
        inside = np.minimum(q.max(axis=1), 0.0)
        return outside + inside

    def _closest_local(self, Q):
        h = self.half
        q = np.abs(Q) - h
        cp = np.clip(Q, -h, h)
        inside = np.all(q <= 0, axis=1)
        if inside.any():
            qi = q[inside]
            k = np.argmax(qi, axis=1)
            rows = np.flatnonzero(inside)
            s = np.where(Q[rows, k] < 0, -1.0, 1.0)
            cp[rows, k] = s * h[k]
        return cp, self._sd_local(Q)

    def _faces(self):
        """(axis, sign, area) for the six faces; face 0 is the bottom."""
        sx, sy, sz = self.size
        return [
            (2, -1.0, sx * sy),
            (2, 1.0, sx * sy),
            (1, -1.0, sx * sz),
            (1, 1.0, sx * sz),
            (0, -1.0, sy * sz),
            (0, 1.0, sy * sz),
        ]

    def _sample_local(self, n, rng, include_support):
        faces = self._faces()
        if self.on_support and not include_support:
            faces = faces[1:]
        areas = np.array([f[2] for f in faces])
        which = rng.choice(len(faces), size=n, p=areas / areas.sum())
        P = (rng.random((n, 3)) * 2.0 - 1.0) * self.half
        for i, (axis, sign, _) in enumerate(faces):
            sel = which == i
            P[sel, axis] = sign * self.half[axis]
        return P

    def _support_local(self, Q, tol):
        h = self.half
        return (
            (np.abs(Q[:, 2] + h[2]) <= tol)
            & (np.abs(Q[:, 0]) <= h[0] + tol)
            & (np.abs(Q[:, 1]) <= h[1] + tol)
        )

    def _mesh_local(self, tol):
        hx, hy, hz = self.half
        V = np.array(
            [
                [-hx, -hy, -hz],
                [hx, -hy, -hz],
                [hx, hy, -hz],
                [-hx, hy, -hz],
                [-hx, -hy, hz],
                [hx, -hy, hz],
                [hx, hy, hz],
                [-hx, hy, hz],
            ]
        )
        return V, _BOX_FACES.copy()

    @property
    def volume(self):
        return float(np.prod(self.size))

    @property
    def area(self):
        sx, sy, sz = self.size
        return float(2 * (sx * sy + sx * sz + sy * sz))


# --------------------------------------------------------------------------
# geodesic spheres (for sphere and ellipsoid meshes)
# --------------------------------------------------------------------------
def _icosahedron() -> tuple[np.ndarray, np.ndarray]:
    t = (1.0 + math.sqrt(5.0)) / 2.0
    V = np.array(
        [
            [-1, t, 0],
            [1, t, 0],
            [-1, -t, 0],
            [1, -t, 0],
            [0, -1, t],
            [0, 1, t],
            [0, -1, -t],
            [0, 1, -t],
            [t, 0, -1],
            [t, 0, 1],
            [-t, 0, -1],
            [-t, 0, 1],
        ],
        dtype=float,
    )
    F = np.array(
        [
            [0, 11, 5],
            [0, 5, 1],
            [0, 1, 7],
            [0, 7, 10],
            [0, 10, 11],
            [1, 5, 9],
            [5, 11, 4],
            [11, 10, 2],
            [10, 7, 6],
            [7, 1, 8],
            [3, 9, 4],
            [3, 4, 2],
            [3, 2, 6],
            [3, 6, 8],
            [3, 8, 9],
            [4, 9, 5],
            [2, 4, 11],
            [6, 2, 10],
            [8, 6, 7],
            [9, 8, 1],
        ],
        dtype=np.int64,
    )
    V /= np.linalg.norm(V, axis=1, keepdims=True)
    # make every face outward (robust to the table's orientation)
    n = np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]])
    flip = np.einsum("ij,ij->i", n, V[F].mean(axis=1)) < 0
    F[flip] = F[flip][:, ::-1]
    return V, F


def _geodesic_sphere(freq: int) -> tuple[np.ndarray, np.ndarray]:
    """Unit geodesic sphere: icosahedron faces split into ``freq**2``
    triangles, projected onto the sphere."""
    V0, F0 = _icosahedron()
    n = int(freq)
    ij = [(i, j) for i in range(n + 1) for j in range(n + 1 - i)]
    loc = {p: k for k, p in enumerate(ij)}
    tri = []
    for i in range(n):
        for j in range(n - i):
            tri.append((loc[i, j], loc[i + 1, j], loc[i, j + 1]))
            if i + j <= n - 2:
                tri.append((loc[i + 1, j], loc[i + 1, j + 1], loc[i, j + 1]))
    ij = np.array(ij, dtype=float) / n
    tri = np.array(tri, dtype=np.int64)
    A, B, C = V0[F0[:, 0]], V0[F0[:, 1]], V0[F0[:, 2]]
    pts = (
        A[:, None, :]
        + ij[None, :, 0, None] * (B - A)[:, None, :]
        + ij[None, :, 1, None] * (C - A)[:, None, :]
    )
    pts = pts.reshape(-1, 3)
    pts /= np.linalg.norm(pts, axis=1, keepdims=True)
    faces = (tri[None, :, :] + (np.arange(len(F0)) * len(ij))[:, None, None]).reshape(
        -1, 3
    )
    V, F = geometry.weld_vertices(pts, faces, tol=1e-9)
    return V, F


def _max_chord_error(sd_fn, V, F) -> float:
    """Max |sd| over a few barycentric points per face (centroid, edge
    midpoints, interior points)."""
    bary = np.array(
        [
            [1 / 3, 1 / 3, 1 / 3],
            [0.5, 0.5, 0],
            [0, 0.5, 0.5],
            [0.5, 0, 0.5],
            [2 / 3, 1 / 6, 1 / 6],
            [1 / 6, 2 / 3, 1 / 6],
            [1 / 6, 1 / 6, 2 / 3],
        ]
    )
    T = V[F]  # (F,3,3)
    pts = np.einsum("bk,fkd->fbd", bary, T).reshape(-1, 3)
    return float(np.abs(sd_fn(pts)).max())


def _refined_geodesic(sd_fn, scale: np.ndarray, rmax: float, tol: float):
    """Geodesic sphere mapped by ``scale`` with chordal error <= tol."""
    theta = math.acos(max(-1.0, 1.0 - tol / rmax)) if tol < rmax else 1.0
    freq = max(1, int(1.05 / max(theta * math.sqrt(3.0), 1e-9)))
    while True:
        V, F = _geodesic_sphere(freq)
        V = V * scale
        if _max_chord_error(sd_fn, V, F) <= tol or freq > 400:
            return V, F
        freq = max(freq + 1, int(freq * 1.1))


# --------------------------------------------------------------------------
# sphere and ellipsoid
# --------------------------------------------------------------------------
class Sphere(GroundTruthObject):
    """Sphere of ``radius``; ``position`` is its centre.  Free space (no
    support face)."""

    name = "sphere"

    def __init__(self, radius=0.15, position=(0.0, 0.0, 0.0)):
        super().__init__(position)
        self.radius = _positive(radius, "sphere radius")

    def _params(self):
        return {"radius": self.radius}

    def _bounds_local(self):
        r = self.radius
        return np.array([[-r, -r, -r], [r, r, r]])

    def _sd_local(self, Q):
        return np.linalg.norm(Q, axis=1) - self.radius

    def _closest_local(self, Q):
        n = np.linalg.norm(Q, axis=1)
        u = np.zeros_like(Q)
        ok = n > 0
        u[ok] = Q[ok] / n[ok, None]
        u[~ok] = (1.0, 0.0, 0.0)
        return self.radius * u, n - self.radius

    def _sample_local(self, n, rng, include_support):
        g = rng.normal(size=(n, 3))
        nrm = np.linalg.norm(g, axis=1, keepdims=True)
        while np.any(nrm == 0):  # pragma: no cover - probability zero
            bad = nrm[:, 0] == 0
            g[bad] = rng.normal(size=(int(bad.sum()), 3))
            nrm = np.linalg.norm(g, axis=1, keepdims=True)
        return self.radius * g / nrm

    def _mesh_local(self, tol):
        r = self.radius
        return _refined_geodesic(self._sd_local, np.array([r, r, r]), r, tol)

    @property
    def volume(self):
        return 4.0 / 3.0 * math.pi * self.radius**3

    @property
    def area(self):
        return 4.0 * math.pi * self.radius**2


def _bisect_root(
    nums: list[np.ndarray], offs: list[float], g: np.ndarray
) -> np.ndarray:
    """Eberly's GetRoot, written in u = s + 1 to avoid cancellation.

    Solves sum_i (n_i / (u + o_i))^2 = 1 for u > 0, where o_i = r_i - 1 >= 0
    (o_last = 0, n_last = z_last > 0).  The root is bracketed by
    [z_last, 1] (g < 0) or [z_last, |n|] (g >= 0); bisection (geometric while
    the bracket spans more than a factor 4) to full relative precision.
    """
    u0 = nums[-1].copy()
    length = np.sqrt(sum(n * n for n in nums))
    u1 = np.where(g < 0, 1.0, np.maximum(length, u0))
    active = np.ones(len(g), dtype=bool)
    eps = np.finfo(float).eps
    u = 0.5 * (u0 + u1)
    for _ in range(2200):
        u = np.where(u1 > 4.0 * u0, np.sqrt(u0 * u1), 0.5 * (u0 + u1))
        f = sum((n / (u + o)) ** 2 for n, o in zip(nums, offs, strict=True)) - 1.0
        done = (u <= u0) | (u >= u1) | (f == 0) | (u1 - u0 <= 2.0 * eps * u)
        active &= ~done
        if not active.any():
            break
        u0 = np.where(active & (f > 0), u, u0)
        u1 = np.where(active & (f < 0), u, u1)
    return u


def _ellipse_closest(e0: float, e1: float, y0: np.ndarray, y1: np.ndarray):
    """Closest point on the ellipse (x0/e0)^2 + (x1/e1)^2 = 1 (e0 >= e1 > 0)
    to first-quadrant points (y0, y1 >= 0).  Eberly's algorithm."""
    x0 = np.empty_like(y0)
    x1 = np.empty_like(y1)
    gen = (y1 > 0) & (y0 > 0)
    if gen.any():
        a0, a1 = y0[gen], y1[gen]
        z0, z1 = a0 / e0, a1 / e1
        g = z0 * z0 + z1 * z1 - 1.0
        r0 = (e0 / e1) ** 2
        o0 = (e0 - e1) * (e0 + e1) / (e1 * e1)  # r0 - 1 without cancellation
        u = _bisect_root([r0 * z0, z1], [o0, 0.0], g)
        b0 = r0 * a0 / (u + o0)
        b1 = a1 / u
        on = g == 0
        b0[on], b1[on] = a0[on], a1[on]
        x0[gen], x1[gen] = b0, b1
    m = (y1 > 0) & (y0 <= 0)
    x0[m], x1[m] = 0.0, e1
    m = y1 <= 0
    if m.any():
        numer0 = e0 * y0[m]
        denom0 = e0 * e0 - e1 * e1
        inner = numer0 < denom0
        xde0 = np.where(inner, numer0 / (denom0 if denom0 > 0 else 1.0), 1.0)
        b0 = np.where(inner, e0 * xde0, e0)
        b1 = np.where(inner, e1 * np.sqrt(np.maximum(0.0, 1.0 - xde0 * xde0)), 0.0)
        x0[m], x1[m] = b0, b1
    return x0, x1


def _ellipsoid_closest(e: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Closest point on the ellipsoid with semi-axes e0 >= e1 >= e2 > 0 to
    first-octant points y (m,3) >= 0.  Eberly's algorithm."""
    e0, e1, e2 = (float(v) for v in e)
    y0, y1, y2 = y[:, 0], y[:, 1], y[:, 2]
    x = np.zeros_like(y)
    p0, p1, p2 = y0 > 0, y1 > 0, y2 > 0
    m = p2 & p1 & p0
    if m.any():
        a = y[m]
        z = a / e
        g = (z * z).sum(axis=1) - 1.0
        r0, r1 = (e0 / e2) ** 2, (e1 / e2) ** 2
        o0 = (e0 - e2) * (e0 + e2) / (e2 * e2)
        o1 = (e1 - e2) * (e1 + e2) / (e2 * e2)
        u = _bisect_root([r0 * z[:, 0], r1 * z[:, 1], z[:, 2]], [o0, o1, 0.0], g)
        b = np.stack(
            [r0 * a[:, 0] / (u + o0), r1 * a[:, 1] / (u + o1), a[:, 2] / u],
            axis=1,
        )
        b[g == 0] = a[g == 0]
        x[m] = b
    m = p2 & p1 & ~p0
    if m.any():
        x[m, 1], x[m, 2] = _ellipse_closest(e1, e2, y1[m], y2[m])
    m = p2 & ~p1 & p0
    if m.any():
        x[m, 0], x[m, 2] = _ellipse_closest(e0, e2, y0[m], y2[m])
    m = p2 & ~p1 & ~p0
    x[m, 2] = e2
    m = ~p2
    if m.any():
        rows = np.flatnonzero(m)
        d0, d1 = e0 * e0 - e2 * e2, e1 * e1 - e2 * e2
        n0, n1 = e0 * y0[rows], e1 * y1[rows]
        cand = (n0 < d0) & (n1 < d1)
        with np.errstate(divide="ignore", invalid="ignore"):
            xd0 = np.where(cand, n0 / (d0 if d0 > 0 else 1.0), 0.0)
            xd1 = np.where(cand, n1 / (d1 if d1 > 0 else 1.0), 0.0)
        discr = 1.0 - xd0 * xd0 - xd1 * xd1
        ok = cand & (discr > 0)
        r_ok = rows[ok]
        x[r_ok, 0] = e0 * xd0[ok]
        x[r_ok, 1] = e1 * xd1[ok]
        x[r_ok, 2] = e2 * np.sqrt(discr[ok])
        r_no = rows[~ok]
        if len(r_no):
            x[r_no, 0], x[r_no, 1] = _ellipse_closest(e0, e1, y0[r_no], y1[r_no])
            x[r_no, 2] = 0.0
    return x


class Ellipsoid(GroundTruthObject):
    """Axis-aligned ellipsoid with semi-axes ``radii`` (x, y, z);
    ``position`` is its centre.  Free space (no support face).

    Closest points are exact (Eberly's robust 1-D root find by bisection to
    full double precision), not an approximation.
    """

    name = "ellipsoid"

    def __init__(self, radii=(0.2, 0.15, 0.1), position=(0.0, 0.0, 0.0)):
        super().__init__(position)
        self.radii = _positive3(radii, "ellipsoid radii")
        self._perm = np.argsort(-self.radii, kind="stable")
        self._e = self.radii[self._perm]

    def _params(self):
        return {"radii": self.radii.tolist()}

    def _bounds_local(self):
        return np.stack([-self.radii, self.radii])

    def _closest_local(self, Q):
        Qp = Q[:, self._perm]
        sgn = np.where(Qp < 0, -1.0, 1.0)
        xp = _ellipsoid_closest(self._e, np.abs(Qp)) * sgn
        cp = np.empty_like(xp)
        cp[:, self._perm] = xp
        dist = np.linalg.norm(Q - cp, axis=1)
        inside = ((Q / self.radii) ** 2).sum(axis=1) < 1.0
        return cp, np.where(inside, -dist, dist)

    def _sample_local(self, n, rng, include_support):
        a, b, c = self.radii
        gmax = max(b * c, a * c, a * b)
        out = np.empty((0, 3))
        while len(out) < n:
            k = int(1.3 * (n - len(out))) + 16
            u = rng.normal(size=(k, 3))
            u /= np.linalg.norm(u, axis=1, keepdims=True)
            g = np.sqrt(
                (b * c * u[:, 0]) ** 2 + (a * c * u[:, 1]) ** 2 + (a * b * u[:, 2]) ** 2
            )
            keep = rng.random(k) * gmax < g
            out = np.concatenate([out, u[keep] * self.radii])
        return out[:n]

    def _mesh_local(self, tol):
        return _refined_geodesic(
            self._sd_local, self.radii, float(self.radii.max()), tol
        )

    @property
    def volume(self):
        return 4.0 / 3.0 * math.pi * float(np.prod(self.radii))

    @property
    def area(self):
        # S = 4 pi abc R_G(a^-2, b^-2, c^-2) (Carlson's symmetric integral)
        a, b, c = self.radii
        return float(4.0 * math.pi * a * b * c * elliprg(a**-2, b**-2, c**-2))


# --------------------------------------------------------------------------
# solids of revolution: exact distances from a 2-D (r, z) meridian profile
# --------------------------------------------------------------------------
def _right_normal(t: np.ndarray) -> np.ndarray:
    """Outward normal of a profile traversed with the solid on its left."""
    return np.array([t[1], -t[0]])


class _Segment:
    """Profile line segment p0 -> p1 in the (r, z) half-plane."""

    def __init__(self, p0, p1):
        self.p0 = np.asarray(p0, float)
        self.p1 = np.asarray(p1, float)
        d = self.p1 - self.p0
        self.length = float(np.hypot(*d))
        self.normal = _right_normal(d / self.length)
        self.start, self.end = self.p0, self.p1
        self.normal_start = self.normal_end = self.normal
        self.rmax = float(max(self.p0[0], self.p1[0]))

    def closest(self, q):
        d = self.p1 - self.p0
        t = ((q - self.p0) @ d) / (d @ d)
        end = np.where(t <= 0, -1, np.where(t >= 1, 1, 0)).astype(np.int8)
        t = np.clip(t, 0.0, 1.0)
        c = self.p0 + t[:, None] * d
        return c, end, np.broadcast_to(self.normal, c.shape)

    def point(self, u):
        return self.p0 + np.asarray(u)[:, None] * (self.p1 - self.p0)

    @property
    def revolved_area(self):
        return math.pi * (self.p0[0] + self.p1[0]) * self.length

    def volume_term(self):
        """Integral of r^2 dz along the segment."""
        r0, dr = self.p0[0], self.p1[0] - self.p0[0]
        return (self.p1[1] - self.p0[1]) * (r0 * r0 + r0 * dr + dr * dr / 3.0)

    def polyline(self, tol, max_len):
        k = max(1, math.ceil(self.length / max_len - 1e-9))
        return self.point(np.linspace(0.0, 1.0, k + 1))


class _Arc:
    """Profile circular arc, centre ``c``, radius ``rho``, traversed from
    angle phi0 to phi1 (counter-clockwise if phi1 > phi0)."""

    def __init__(self, center, rho, phi0, phi1):
        self.c = np.asarray(center, float)
        self.rho = float(rho)
        self.phi0, self.phi1 = float(phi0), float(phi1)
        self.s = 1.0 if self.phi1 > self.phi0 else -1.0
        self.lo = min(self.phi0, self.phi1)
        self.span = abs(self.phi1 - self.phi0)
        self.start = self._at(self.phi0)
        self.end = self._at(self.phi1)
        self.normal_start = self.s * np.array(
            [math.cos(self.phi0), math.sin(self.phi0)]
        )
        self.normal_end = self.s * np.array([math.cos(self.phi1), math.sin(self.phi1)])
        self.length = self.rho * self.span
        rs = [self.start[0], self.end[0]]
        if (0.0 - self.lo) % _TWO_PI <= self.span:
            rs.append(self.c[0] + self.rho)
        self.rmax = float(max(rs))

    def _at(self, phi):
        return self.c + self.rho * np.array([math.cos(phi), math.sin(phi)])

    def closest(self, q):
        v = q - self.c
        ang = np.arctan2(v[:, 1], v[:, 0])
        a = self.lo + np.mod(ang - self.lo, _TWO_PI)
        inside = a <= self.lo + self.span
        u = np.stack([np.cos(a), np.sin(a)], axis=1)
        c = self.c + self.rho * u
        n = self.s * u
        d_start = np.sum((q - self.start) ** 2, axis=1)
        d_end = np.sum((q - self.end) ** 2, axis=1)
        use_end = d_end < d_start
        out = ~inside
        c[out & ~use_end] = self.start
        c[out & use_end] = self.end
        end = np.zeros(len(q), dtype=np.int8)
        end[out & ~use_end] = -1
        end[out & use_end] = 1
        return c, end, n

    def point(self, u):
        phi = self.phi0 + np.asarray(u) * (self.phi1 - self.phi0)
        return self.c + self.rho * np.stack([np.cos(phi), np.sin(phi)], axis=1)

    @property
    def revolved_area(self):
        d = self.phi1 - self.phi0
        val = self.c[0] * d + self.rho * (math.sin(self.phi1) - math.sin(self.phi0))
        return _TWO_PI * self.rho * abs(val)

    def volume_term(self):
        """Integral of r^2 dz along the arc (Gauss-Legendre, exact to
        rounding for this smooth integrand)."""
        x, w = np.polynomial.legendre.leggauss(64)
        half = 0.5 * (self.phi1 - self.phi0)
        phi = self.phi0 + half * (x + 1.0)
        r = self.c[0] + self.rho * np.cos(phi)
        dz = self.rho * np.cos(phi)
        return float(half * np.sum(w * r * r * dz))

    def polyline(self, tol, max_len):
        k = geometry.chordal_subdivisions(
            self.rho, self.span, tol, max_step=math.pi / 8
        )
        k = max(k, math.ceil(self.length / max_len - 1e-9))
        return self.point(np.linspace(0.0, 1.0, k + 1))


def _mirrored(e, height: float):
    """Profile element ``e`` mirrored in the plane ``z = height / 2`` and
    traversed the other way (so a mirrored, reversed chain keeps the solid on
    its left)."""
    if isinstance(e, _Segment):
        return _Segment((e.p1[0], height - e.p1[1]), (e.p0[0], height - e.p0[1]))
    return _Arc((e.c[0], height - e.c[1]), e.rho, -e.phi1, -e.phi0)


class _Profile:
    """Open profile chain from the axis (r = 0) back to the axis, with the
    solid on its left; the solid is the region it bounds with the axis."""

    def __init__(self, elements, support: int | tuple[int, ...] | None = None):
        self.elements = list(elements)
        if isinstance(support, int):
            support = (support,)
        self.support = None if support is None else list(support)
        n = len(self.elements)
        for i in range(n - 1):
            gap = np.hypot(*(self.elements[i].end - self.elements[i + 1].start))
            assert gap < 1e-9, "profile elements must be connected"
        # pseudo-normal at each element's (start, end); the chain ends on the
        # axis use the element normal (the surface is smooth there in 3-D)
        self.corner = []
        for i, e in enumerate(self.elements):
            ns = e.normal_start
            ne = e.normal_end
            if i > 0:
                ns = self.elements[i - 1].normal_end + e.normal_start
            if i < n - 1:
                ne = e.normal_end + self.elements[i + 1].normal_start
            self.corner.append((ns / np.hypot(*ns), ne / np.hypot(*ne)))
        self.rmax = max(e.rmax for e in self.elements)

    def closest(self, q: np.ndarray):
        """(closest (m,2), signed distance (m,)) for points with r >= 0."""
        best_d = np.full(len(q), np.inf)
        best_c = np.empty_like(q)
        best_n = np.empty_like(q)
        for i, e in enumerate(self.elements):
            c, end, n = e.closest(q)
            n = np.array(n, copy=True)
            ns, ne = self.corner[i]
            n[end == -1] = ns
            n[end == 1] = ne
            d = np.sum((q - c) ** 2, axis=1)
            better = d < best_d
            best_d[better] = d[better]
            best_c[better] = c[better]
            best_n[better] = n[better]
        dist = np.sqrt(best_d)
        sign = np.where(np.sum((q - best_c) * best_n, axis=1) < 0, -1.0, 1.0)
        return best_c, sign * dist

    def areas(self, include_support: bool) -> np.ndarray:
        a = np.array([e.revolved_area for e in self.elements])
        if not include_support and self.support is not None:
            a[self.support] = 0.0
        return a

    def sample(self, n: int, rng: np.random.Generator, include_support: bool):
        areas = self.areas(include_support)
        which = rng.choice(len(self.elements), size=n, p=areas / areas.sum())
        rz = np.empty((n, 2))
        for i, e in enumerate(self.elements):
            idx = np.flatnonzero(which == i)
            got = np.empty((0, 2))
            while len(got) < len(idx):
                k = int(2.2 * (len(idx) - len(got))) + 16
                pts = e.point(rng.random(k))  # uniform in arc length
                keep = rng.random(k) * e.rmax < pts[:, 0]  # density ~ r
                got = np.concatenate([got, pts[keep]])
            rz[idx] = got[: len(idx)]
        theta = rng.random(n) * _TWO_PI
        return np.stack(
            [rz[:, 0] * np.cos(theta), rz[:, 0] * np.sin(theta), rz[:, 1]], axis=1
        )

    @property
    def volume(self):
        return math.pi * sum(e.volume_term() for e in self.elements)

    def mesh(self, tol: float):
        n_theta = geometry.chordal_subdivisions(self.rmax, _TWO_PI, tol / 2)
        n_theta = max(16, 4 * math.ceil(n_theta / 4))
        max_len = _TWO_PI * self.rmax / n_theta
        pts = [self.elements[0].polyline(tol / 2, max_len)]
        for e in self.elements[1:]:
            pts.append(e.polyline(tol / 2, max_len)[1:])
        poly = np.concatenate(pts)
        return _revolve(poly, n_theta)


def _revolve(poly: np.ndarray, n_theta: int):
    """Surface of revolution of a profile polyline (solid on its left),
    points with r == 0 become poles.  Outward CCW triangles."""
    theta = np.arange(n_theta) * (_TWO_PI / n_theta)
    ct, st = np.cos(theta), np.sin(theta)
    verts = []
    rings = []  # per profile point: array of vertex ids (len 1 for a pole)
    nv = 0
    for r, z in poly:
        if r <= 1e-12:
            verts.append(np.array([[0.0, 0.0, z]]))
            rings.append(np.array([nv]))
            nv += 1
        else:
            verts.append(np.stack([r * ct, r * st, np.full(n_theta, z)], axis=1))
            rings.append(nv + np.arange(n_theta))
            nv += n_theta
    faces = []
    k = np.arange(n_theta)
    k1 = (k + 1) % n_theta
    for i in range(len(poly) - 1):
        a_ring, b_ring = rings[i], rings[i + 1]
        if len(a_ring) == 1 and len(b_ring) == 1:
            raise ValueError("profile runs along the axis")
        if len(a_ring) == 1:
            p = a_ring[0]
            faces.append(np.stack([np.full(n_theta, p), b_ring[k1], b_ring[k]], axis=1))
        elif len(b_ring) == 1:
            p = b_ring[0]
            faces.append(np.stack([a_ring[k], a_ring[k1], np.full(n_theta, p)], axis=1))
        else:
            a, b = a_ring[k], a_ring[k1]
            c, d = b_ring[k1], b_ring[k]
            faces.append(np.stack([a, b, d], axis=1))
            faces.append(np.stack([b, c, d], axis=1))
    return np.concatenate(verts), np.concatenate(faces).astype(np.int64)


class _RevolutionObject(GroundTruthObject):
    """Solid of revolution about the object-frame z axis."""

    _profile: _Profile

    def _closest_local(self, Q):
        r = np.hypot(Q[:, 0], Q[:, 1])
        th = np.arctan2(Q[:, 1], Q[:, 0])
        c, sd = self._profile.closest(np.stack([r, Q[:, 2]], axis=1))
        cp = np.stack([c[:, 0] * np.cos(th), c[:, 0] * np.sin(th), c[:, 1]], axis=1)
        return cp, sd

    def _sample_local(self, n, rng, include_support):
        return self._profile.sample(
            n, rng, include_support or self.support_height is None
        )

    def _mesh_local(self, tol):
        return self._profile.mesh(tol)

    def _support_local(self, Q, tol):
        """Points within ``tol`` of a support element (in the meridian plane,
        which is the 3-D distance for a surface of revolution)."""
        rz = np.stack([np.hypot(Q[:, 0], Q[:, 1]), Q[:, 2]], axis=1)
        near = np.zeros(len(Q), dtype=bool)
        for i in self._profile.support:
            c = self._profile.elements[i].closest(rz)[0]
            near |= np.sum((rz - c) ** 2, axis=1) <= tol * tol
        return near

    @property
    def volume(self):
        return self._profile.volume

    @property
    def area(self):
        return float(self._profile.areas(True).sum())


class Cylinder(_RevolutionObject):
    """Upright cylinder (axis along z); ``position`` is its centre.

    With ``on_support=True`` it stands on a floor at
    ``z = position_z - height/2`` and the bottom disc is the support face.
    """

    name = "cylinder"

    def __init__(
        self, radius=0.1, height=0.2, position=(0.0, 0.0, 0.0), on_support=False
    ):
        super().__init__(position)
        self.radius = _positive(radius, "cylinder radius")
        self.height = _positive(height, "cylinder height")
        self.on_support = bool(on_support)
        r, h = self.radius, self.height / 2.0
        self._profile = _Profile(
            [
                _Segment((0.0, -h), (r, -h)),
                _Segment((r, -h), (r, h)),
                _Segment((r, h), (0.0, h)),
            ],
            support=0,
        )

    @property
    def support_height(self):
        if not self.on_support:
            return None
        return float(self._position[2] - self.height / 2.0)

    def _params(self):
        return {
            "radius": self.radius,
            "height": self.height,
            "on_support": self.on_support,
        }

    def _bounds_local(self):
        r, h = self.radius, self.height / 2.0
        return np.array([[-r, -r, -h], [r, r, h]])


class SaladBowl(_RevolutionObject):
    """The paper's salad bowl (section VII-B): 30 cm across the rim, 9 cm
    tall, standing on a table.  ``position`` is the centre of its foot on the
    table top, so ``support_height = position_z``; the foot's bottom disc is
    the support face.

    Solid of revolution of this closed meridian profile (object frame, r
    outward, z up):

    * foot: flat disc ``z = 0``, ``r <= foot_diameter/2``;
    * outer wall: a circular arc centred on the axis at ``(0, z_c)`` with
      radius ``rho`` (a spherical zone) from the foot edge up to the rim;
    * rim: a half circle of diameter ``wall_thickness`` (rounded rim) whose
      highest point is at ``z = height`` and outermost point at
      ``r = diameter/2``;
    * inner wall: the concentric arc of radius ``rho - wall_thickness``
      (uniform wall thickness) down to
    * inner floor: flat disc ``z = wall_thickness``.

    ``z_c`` and ``rho`` are solved so that the profile meets those
    dimensions exactly.  The bowl is open on top (hollow, non-convex);
    distances and closest points are exact (distance to segments and arcs in
    the meridian plane, rotated back).

    ``upside_down=True`` turns the same bowl over: it rests on its rim,
    ``position`` is the centre of the rim circle on the table top, and the
    profile is mirrored in ``z = height / 2`` (the foot becomes the flat top
    at ``z = height``).  The hollow then faces the table and can never be
    touched: the inner wall and floor are its support part (excluded from
    ``sample_surface`` and flagged by ``is_support``), and what is left is a
    convex dome.
    """

    name = "salad_bowl"

    def __init__(
        self,
        diameter=0.30,
        height=0.09,
        wall_thickness=0.006,
        foot_diameter=0.10,
        position=(0.0, 0.0, 0.0),
        upside_down=False,
    ):
        super().__init__(position)
        D = _positive(diameter, "salad bowl diameter")
        H = _positive(height, "salad bowl height")
        t = _positive(wall_thickness, "salad bowl wall_thickness")
        fd = _positive(foot_diameter, "salad bowl foot_diameter")
        self.diameter, self.height = D, H
        self.wall_thickness, self.foot_diameter = t, fd
        R, rf = D / 2.0, fd / 2.0
        if t >= H / 3.0 or t >= R / 3.0:
            raise ValueError(
                f"salad bowl wall_thickness {t} too large for height {H} / diameter {D}"
            )
        if rf >= R - 2.0 * t:
            raise ValueError(
                f"salad bowl foot_diameter {fd} must be smaller than diameter - 4*wall "
                f"({D - 4 * t})"
            )
        mr, mz = R - t / 2.0, H - t / 2.0  # rim half-circle centre

        def g(zc):
            return (math.hypot(rf, zc) - t / 2.0) ** 2 - mr**2 - (mz - zc) ** 2

        lo = mz
        if g(lo) >= 0:
            raise ValueError(
                f"salad bowl of diameter {D}, height {H}, foot {fd} would be deeper "
                "than a hemisphere; use a larger diameter or a smaller height/foot"
            )
        hi = lo + max(R, H)
        while g(hi) <= 0:
            hi = lo + 2.0 * (hi - lo)
        zc = brentq(g, lo, hi, xtol=1e-15, rtol=4 * np.finfo(float).eps, maxiter=200)
        rho = math.hypot(rf, zc)
        rho_i = rho - t
        phi_f = math.atan2(-zc, rf)
        phi_rim = math.atan2(mz - zc, mr)
        s_if = (t - zc) / rho_i
        phi_if = math.asin(max(-1.0, min(1.0, s_if)))
        r_if = rho_i * math.cos(phi_if)
        if not (phi_f < phi_rim and phi_if < phi_rim and r_if > 0):
            raise ValueError(
                f"inconsistent salad bowl dimensions (diameter {D}, height {H}, "
                f"wall {t}, foot {fd})"
            )
        self.zc, self.rho = zc, rho
        outer = _Arc((0.0, zc), rho, phi_f, phi_rim)
        rim = _Arc((mr, mz), t / 2.0, phi_rim, phi_rim + math.pi)
        inner = _Arc((0.0, zc), rho_i, phi_rim, phi_if)
        foot = _Segment((0.0, 0.0), outer.start)
        floor = _Segment(inner.end, (0.0, t))
        # snap the exact junction points so the chain is connected
        rim.start, rim.end = outer.end, inner.start
        self.upside_down = bool(upside_down)
        if self.upside_down:
            # Mirror z -> H - z and reverse the chain (the mirror flips the
            # side the solid is on, the reversal flips it back).  Resting on
            # its rim, the bowl's hollow faces the table: inner wall and
            # floor can never be touched and count as the support part.
            chain = [_mirrored(e, H) for e in (floor, inner, rim, outer, foot)]
            for a, b in zip(chain[:-1], chain[1:], strict=True):
                b.start = a.end
            self._profile = _Profile(chain, support=(0, 1))
        else:
            self._profile = _Profile([foot, outer, rim, inner, floor], support=(0,))
        self.inner_floor_radius = r_if

    @property
    def support_height(self):
        return float(self._position[2])

    def _params(self):
        return {
            "diameter": self.diameter,
            "height": self.height,
            "wall_thickness": self.wall_thickness,
            "foot_diameter": self.foot_diameter,
            "upside_down": self.upside_down,
        }

    def _bounds_local(self):
        R = self.diameter / 2.0
        return np.array([[-R, -R, 0.0], [R, R, self.height]])


# --------------------------------------------------------------------------
# arbitrary watertight meshes
# --------------------------------------------------------------------------
class MeshObject(GroundTruthObject):
    """Any watertight ``.obj`` / ``.stl`` mesh.

    The file's coordinates are the object frame; ``position`` translates it
    into the world.  ``support_height`` (world z, or ``None``) declares the
    plane it stands on; triangles lying in that plane (within 10 um) and
    facing down form the support face.
    ``scale`` multiplies the file's coordinates (about the object frame's
    origin) before anything else.

    Raises ``FileNotFoundError`` for a missing file and ``ValueError`` for a
    mesh that is not watertight and consistently oriented, or inside-out.
    """

    name = "mesh"
    _SUPPORT_PLANE_TOL = 1e-5

    def __init__(
        self, path, position=(0.0, 0.0, 0.0), support_height=None, scale=1.0
    ):
        super().__init__(position)
        self.path = pathlib.Path(path)
        self.scale = _positive(scale, "mesh scale")
        V, F = geometry.load_mesh(self.path)
        V = V * self.scale
        geometry.check_watertight(F, what=f"mesh {self.path}")
        mesh = geometry.TriangleMesh(V, F)
        if mesh.volume < 0:
            # Refused rather than repaired: a file whose faces all point
            # inward is more likely a wrong export than an intent.
            raise ValueError(
                f"mesh {self.path} is inside-out (its faces point inward, "
                "negative volume); reverse the order of every face's vertices"
            )
        self._mesh = mesh
        if support_height is None:
            self._support_height = None
            self._support_faces = np.zeros(len(mesh.faces), dtype=bool)
        else:
            sh = float(support_height)
            if not math.isfinite(sh):
                raise ValueError(
                    f"support_height must be finite or None, got {support_height!r}"
                )
            self._support_height = sh
            zl = sh - self._position[2]
            fz = mesh.vertices[mesh.faces, 2]
            n = mesh.face_normals()
            self._support_faces = np.all(
                np.abs(fz - zl) <= self._SUPPORT_PLANE_TOL, axis=1
            ) & (n[:, 2] < -0.999)
        self._areas = mesh.face_areas()

    @property
    def support_height(self):
        return self._support_height

    def _params(self):
        return {"path": str(self.path), "scale": self.scale}

    def _bounds_local(self):
        return self._mesh.bounds

    def _closest_local(self, Q):
        sd, cp = self._mesh.signed_distance(Q, return_closest=True)
        return cp, sd

    def _sample_local(self, n, rng, include_support):
        w = self._areas.copy()
        if not include_support:
            w[self._support_faces] = 0.0
        if w.sum() <= 0:
            raise ValueError("mesh has no surface area to sample")
        keep = np.flatnonzero(w > 0)
        return geometry.sample_triangles(
            self._mesh.vertices, self._mesh.faces[keep], n, rng
        )

    def _support_local(self, Q, tol):
        _, dist, face = self._mesh.closest_point(Q)
        zl = self._support_height - self._position[2]
        return (dist <= tol) & self._support_faces[face] & (np.abs(Q[:, 2] - zl) <= tol)

    def _mesh_local(self, tol):
        return self._mesh.vertices.copy(), self._mesh.faces.copy()

    def triangle_mesh(self, resolution=None):
        """The loaded mesh in world coordinates (``resolution`` is ignored)."""
        return super().triangle_mesh(None)

    @property
    def volume(self):
        return self._mesh.volume

    @property
    def area(self):
        return float(self._areas.sum())


# --------------------------------------------------------------------------
# factory
# --------------------------------------------------------------------------
SHAPES: dict[str, type[GroundTruthObject]] = {
    "box": Box,
    "sphere": Sphere,
    "cylinder": Cylinder,
    "ellipsoid": Ellipsoid,
    "salad_bowl": SaladBowl,
    "mesh": MeshObject,
}


def make_object(shape: str, **params) -> GroundTruthObject:
    """Build a ground-truth object by name.

    ``shape`` is one of ``box, sphere, cylinder, ellipsoid, salad_bowl,
    mesh`` (case-insensitive, ``-`` accepted for ``_``); ``params`` are the
    constructor's keyword arguments, plus ``yaw`` [rad], a turn about the
    vertical axis through ``position`` (see :class:`GroundTruthObject`).
    Unknown shapes or parameters raise ``ValueError`` listing the valid ones.
    """
    key = str(shape).strip().lower().replace("-", "_")
    if key not in SHAPES:
        raise ValueError(f"unknown shape {shape!r}; valid shapes: {', '.join(SHAPES)}")
    cls = SHAPES[key]
    valid = [p for p in inspect.signature(cls.__init__).parameters if p != "self"]
    valid.append("yaw")
    unknown = sorted(set(params) - set(valid))
    if unknown:
        raise ValueError(
            f"unknown parameter(s) {', '.join(unknown)} for shape {key!r}; "
            f"valid: {', '.join(valid)}"
        )
    yaw = params.pop("yaw", 0.0)
    obj = cls(**params)
    if yaw:
        obj._set_yaw(yaw)
    return obj
