"""Writes ``bent_tube.obj``: a non-convex test object for the sweeps.

A tube of radius ``TUBE_RADIUS`` bent along a horizontal half circle of
radius ``BEND_RADIUS`` (a U seen from above) with round ends: the set of
points within ``TUBE_RADIUS`` of the arc. Its signed distance is closed form
(distance to the arc minus the tube radius), so the mesh is the zero level
set of that function by marching cubes (scikit-image) on a grid of
``SPACING``, watertight by construction. The inside of the U is the concave
part a sliding probe has to follow. The object frame is the bend's centre.

Run from the repository root: ``python models/objects/make_bent_tube.py``.
"""

from pathlib import Path

import numpy as np
from skimage.measure import marching_cubes

TUBE_RADIUS = 0.05
BEND_RADIUS = 0.14
SPACING = 0.005


def bent_tube_signed_distance(P: np.ndarray) -> np.ndarray:
    """Signed distance (m,) of points P (m, 3) to the tube (negative inside).

    The arc is the half circle of radius BEND_RADIUS in the z = 0 plane with
    y >= 0 (angles 0 to pi about the z axis).
    """
    P = np.asarray(P, dtype=float)
    x, y, z = P[:, 0], P[:, 1], P[:, 2]
    rho = np.hypot(x, y)
    on_arc = y >= 0.0
    to_arc = np.hypot(rho - BEND_RADIUS, z)
    ends = np.array([[BEND_RADIUS, 0.0, 0.0], [-BEND_RADIUS, 0.0, 0.0]])
    to_ends = np.min(np.linalg.norm(P[:, None, :] - ends[None], axis=2), axis=1)
    return np.where(on_arc, to_arc, to_ends) - TUBE_RADIUS


def bent_tube_mesh(spacing: float = SPACING):
    """(V, F) of the tube's surface, triangles counter-clockwise outside."""
    margin = TUBE_RADIUS + 2 * spacing
    lower = np.array([-BEND_RADIUS - margin, -margin, -margin])
    upper = np.array([BEND_RADIUS + margin, BEND_RADIUS + margin, margin])
    axes = [
        np.arange(lo, hi + spacing / 2, spacing)
        for lo, hi in zip(lower, upper, strict=True)
    ]
    grid = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1)
    sd = bent_tube_signed_distance(grid.reshape(-1, 3)).reshape(grid.shape[:3])
    V, F, _, _ = marching_cubes(sd, level=0.0, spacing=(spacing,) * 3)
    V = V + lower
    # With gradient_direction "descent" (the default) marching_cubes winds
    # the triangles counter-clockwise seen from the larger values, here the
    # outside (checked: the mesh's volume is positive).
    return V, F


def main() -> None:
    V, F = bent_tube_mesh()
    path = Path(__file__).resolve().parent / "bent_tube.obj"
    with open(path, "w") as f:
        f.write(
            f"# drake-tactile bent tube: tube radius {TUBE_RADIUS} m along a half"
            f" circle of radius {BEND_RADIUS} m (models/objects/make_bent_tube.py)\n"
        )
        for v in V:
            f.write(f"v {v[0]:.6f} {v[1]:.6f} {v[2]:.6f}\n")
        for t in F:
            f.write(f"f {t[0] + 1} {t[1] + 1} {t[2] + 1}\n")
    print(f"wrote {path}: {len(V)} vertices, {len(F)} triangles")


if __name__ == "__main__":
    main()
