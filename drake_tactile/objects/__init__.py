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

The package: :mod:`~drake_tactile.objects.base` (the interface),
:mod:`~drake_tactile.objects.analytic` (box, sphere, ellipsoid),
:mod:`~drake_tactile.objects.revolution` (cylinder, salad bowl) and
:mod:`~drake_tactile.objects.mesh` (a mesh file).
"""

from __future__ import annotations

import inspect

from drake_tactile.objects.analytic import Box, Ellipsoid, Sphere
from drake_tactile.objects.base import DEFAULT_CHORD_TOLERANCE, GroundTruthObject
from drake_tactile.objects.mesh import MeshObject
from drake_tactile.objects.revolution import Cylinder, SaladBowl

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
