"""A watertight triangle mesh from a file (.obj or .stl) as the object."""

from __future__ import annotations

import math
import pathlib

import numpy as np

from drake_tactile import geometry
from drake_tactile.objects.base import GroundTruthObject, _positive

__all__ = [
    "MeshObject",
]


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

    def __init__(self, path, position=(0.0, 0.0, 0.0), support_height=None, scale=1.0):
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
