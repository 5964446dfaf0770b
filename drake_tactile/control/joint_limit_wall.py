"""A virtual wall before each joint's hard limit, added to the joint torque
at 1 kHz (the joint-space sibling of control/height_wall.py).

The IK's joint-limit task (``tasks.joint_limit_task``) keeps the *reference*
q* inside the limits, but the joint follows q* only through the compliant
PD (20)-(23), whose stiffness the projector removes along the contact
direction. On the PR2 the contact force can then swing a light joint into
its hard stop: in a measured robust_pr2_unseen case the wrist flex reached
its limit at 2.4 rad/s and the stop turned the ball's 3.15 N into a 5.84 N
spike within a millisecond (docs/controller.md). The wall acts in a band of
width ``b`` inside each finite limit, outside the projector:

    v   = (q - (upper - b))_+  or  ((lower + b) - q)_+     depth in the band [rad]
    tau = -/+ max(k v + d s(v) qdot_in, 0)                  [N m]
    s(v)= min(v / b, 1)                                     damping ramp

``qdot_in`` is the joint's speed toward the limit. The torque is continuous
in the state (zero at the band's edge, the damping fading in across it) and
never pushes a joint toward its limit.
"""

from __future__ import annotations

import numpy as np

__all__ = ["joint_limit_wall_torque"]


def joint_limit_wall_torque(
    q: np.ndarray,
    qdot: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    *,
    band: float,
    stiffness: float,
    damping: float,
) -> np.ndarray:
    """The wall's torque on each joint (> 0 toward +q); infinite limits
    give none."""
    if not band > 0.0:
        raise ValueError("band must be > 0")
    if stiffness < 0.0 or damping < 0.0:
        raise ValueError("stiffness and damping must be >= 0")
    q = np.asarray(q, dtype=float)
    qdot = np.asarray(qdot, dtype=float)
    with np.errstate(invalid="ignore"):
        over = np.nan_to_num(q - (np.asarray(upper) - band), nan=0.0, neginf=0.0)
        under = np.nan_to_num((np.asarray(lower) + band) - q, nan=0.0, neginf=0.0)
    over = np.maximum(over, 0.0)
    under = np.maximum(under, 0.0)
    push_down = np.maximum(
        stiffness * over + damping * np.minimum(over / band, 1.0) * qdot, 0.0
    )
    push_up = np.maximum(
        stiffness * under - damping * np.minimum(under / band, 1.0) * qdot, 0.0
    )
    return np.where(over > 0.0, -push_down, 0.0) + np.where(under > 0.0, push_up, 0.0)
