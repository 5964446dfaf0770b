"""Shapes with closed forms: the box, the sphere and the ellipsoid."""

from __future__ import annotations

import math

import numpy as np
from scipy.special import elliprg

from drake_tactile import geometry
from drake_tactile.objects.base import GroundTruthObject, _positive, _positive3

__all__ = [
    "Box",
    "Ellipsoid",
    "Sphere",
]

# two triangles per face: -z, +z, -y, +y, +x, -x (vertex ids as in Box._mesh_local)
# fmt: off
_BOX_FACES = np.array(
    [[0, 2, 1], [0, 3, 2], [4, 5, 6], [4, 6, 7], [0, 1, 5], [0, 5, 4],
     [2, 3, 7], [2, 7, 6], [1, 2, 6], [1, 6, 5], [0, 4, 7], [0, 7, 3]],
    dtype=np.int64,
)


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
