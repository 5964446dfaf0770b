"""Pure geometry of the touch sensor: where on the tip sphere a force acts."""

from __future__ import annotations

import numpy as np

__all__ = [
    "contact_point_on_sphere",
]


def contact_point_on_sphere(centre, radius, force, torque) -> np.ndarray:
    """Contact point on a sphere from a force/torque reading at its centre.

    A single contact force f acting at p satisfies torque = (p - c) x f, so
    p lies on the line of action c + (f x torque)/|f|^2 + s f. The contact
    point is where that line enters the sphere against the force (the
    object pushes into the tip): the root with (p - c) . f < 0. Without
    friction the torque vanishes and p = c - r f/|f|. Returns the centre
    when the force is zero.

    Args:
      centre: (3,) sphere centre; radius: sphere radius [m].
      force: (3,) force on the tip [N]; torque: (3,) torque about the centre [N m].
    Returns:
      (3,) contact point.
    """
    c = np.asarray(centre, dtype=float)
    f = np.asarray(force, dtype=float)
    tau = np.asarray(torque, dtype=float)
    ff = float(f @ f)
    if not np.isfinite(ff) or ff < 1e-18:
        return c.copy()
    u = f / np.sqrt(ff)
    offset = np.cross(f, tau) / ff  # closest point of the line to the centre
    dist2 = float(offset @ offset)
    if dist2 >= radius * radius:
        # The torque is inconsistent with a surface contact (noise): fall back
        # to the frictionless answer.
        return c - radius * u
    s = -np.sqrt(radius * radius - dist2)
    return c + offset + s * u
