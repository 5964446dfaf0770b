"""The shape interface every ground-truth object implements
(:class:`GroundTruthObject`), and the argument checks the shapes share."""

from __future__ import annotations

import abc
import math
import pathlib

import numpy as np

from drake_tactile import geometry

__all__ = [
    "DEFAULT_CHORD_TOLERANCE",
    "GroundTruthObject",
]

DEFAULT_CHORD_TOLERANCE = 5e-4
"""Default max chordal error [m] of ``triangle_mesh()`` for curved shapes."""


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
