"""A virtual wall on the tip height, added to the joint torque at 1 kHz.

The tip-height limit task of the IK (``tasks.height_limit_task``) acts only
through the joint stiffness, and the compliance projector (21)-(23) removes
most of that stiffness along ``p = J^T n`` whenever the surface normal n has
a vertical part (the foot of a bowl's wall, the lower edge of a box). The
contact push along -n then drives the tip through the limit and squeezes it
onto the table (docs/history/decisions-2026-12-23.md).
The wall is a Cartesian spring-damper on the tip height that bypasses the
projector:

    v   = (z_min - z)_+ + (z - z_max)_+                 penetration [m]
    f_z = sign * max(k v - d s(v) zdot_in, 0)           [N], along +z at z_min
    s(v)= min(v / margin, 1)                            damping ramp
    u_w = f_z J_z^T                                     [N m] or [N]

``zdot_in`` is the tip's speed into the wall (-zdot at the floor). The force
is continuous in the state (zero at the wall's face, the damping fading in
over ``margin``) and never pulls the tip into the wall.
"""

from __future__ import annotations

import numpy as np

__all__ = ["height_wall_force", "height_wall_torque"]


def height_wall_force(
    z: float,
    zdot: float,
    *,
    z_min: float | None,
    z_max: float | None,
    stiffness: float,
    damping: float,
    margin: float,
) -> float:
    """The wall's vertical force on the tip [N] (> 0 up, < 0 down)."""
    if not margin > 0.0:
        raise ValueError("margin must be > 0")
    if stiffness < 0.0 or damping < 0.0:
        raise ValueError("stiffness and damping must be >= 0")
    if z_min is not None and z < z_min:
        v = z_min - z
        return max(stiffness * v - damping * min(v / margin, 1.0) * zdot, 0.0)
    if z_max is not None and z > z_max:
        v = z - z_max
        return -max(stiffness * v + damping * min(v / margin, 1.0) * zdot, 0.0)
    return 0.0


def height_wall_torque(force: float, J_pos: np.ndarray) -> np.ndarray:
    """``f_z J_pos[2]^T`` (n,): the joint torque of a vertical tip force."""
    return float(force) * np.asarray(J_pos, dtype=float)[2]
