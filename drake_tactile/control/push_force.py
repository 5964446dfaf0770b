"""The push's force along -n_d (``scenario.push``), designed here.

The exploration's contact task pushes by a velocity through the joint
damping, which the limit-force law caps at 3 N: enough to keep contact,
not to move an object whose friction on the table is larger. During a
push the joint controller adds a Cartesian force along the push direction
d = -n_d: a spring of stiffness k from the tip to a reference that leaves
the tip's start at the push speed,

    f = clip(k (s_ref - s), 0, F_push)      along d   [N]
    s = (x - x_0) . d                          the tip's progress   [m]
    ds_ref/dt = v_push, with s_ref <= s + F_push / k    (anti-windup)

so the tip follows the reference wherever the object gives way and presses
with at most F_push where it does not, and the reference never runs more
than F_push / k ahead (a blocked push does not store a lunge).
"""

from __future__ import annotations

__all__ = ["advance_push_reference", "push_force"]


def push_force(
    reference: float, progress: float, stiffness: float, limit: float
) -> float:
    """The spring's force along d [N], between 0 and ``limit``."""
    return min(max(stiffness * (reference - progress), 0.0), limit)


def advance_push_reference(
    reference: float,
    progress: float,
    *,
    speed: float,
    dt: float,
    stiffness: float,
    limit: float,
) -> float:
    """The reference after ``dt`` at ``speed``, at most ``limit / stiffness``
    ahead of the tip's progress."""
    return min(reference + speed * dt, progress + limit / stiffness)
