"""Solids of revolution from a 2-D profile of segments and arcs: the
cylinder and the salad bowl of the paper's PR2 experiment."""

from __future__ import annotations

import math

import numpy as np
from scipy.optimize import brentq

from drake_tactile import geometry
from drake_tactile.objects.base import GroundTruthObject, _positive

__all__ = [
    "Cylinder",
    "SaladBowl",
]

_TWO_PI = 2.0 * math.pi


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
