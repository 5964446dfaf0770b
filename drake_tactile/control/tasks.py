"""Task maps and the GP-parameterised exploration tasks, eqs. (11)-(16).

A task ``i`` is the linearisation of a task map ``y = phi_i(q)`` at the
current configuration ``q0``: its Jacobian ``J_i`` (d, n), its value
``phi_i(q0)`` (d,), optional references ``y_ref`` / ``ydot_ref`` and the
importance matrices ``K_p^i``, ``K_d^i`` (d, d) of eq. (17). ``solve_ik`` in
``control.ik`` turns a list of them into joint references, eqs. (18)-(19).

Normals ``n`` are the GP's outward surface normals ``n_F`` (eq. (5)): they
point from the object into free space, so ``-n`` points toward the object.
Every function normalises ``n`` itself and raises ``ValueError`` for a zero
vector (the GP returns zero rows where its gradient vanishes; the caller must
decide what to do there).

No pydrake here: the Drake layer computes positions, rotations and Jacobians
and passes numpy arrays in.
"""

from __future__ import annotations

import dataclasses as dc

import numpy as np

__all__ = [
    "BASIS_SINGULAR_DIRECTION",
    "Task",
    "blend_normal",
    "contact_velocity_task",
    "force_gate",
    "height_limit_task",
    "height_limited_direction",
    "height_limited_normal",
    "joint_limit_task",
    "measured_contact_normal",
    "pointing_task",
    "posture_task",
    "projected_reference",
    "skew",
    "tangent_basis",
    "tangent_position_task",
    "tangent_projector",
    "tangent_stiffness",
]

_EYE3 = np.eye(3)


def _unit(v: np.ndarray, name: str = "n") -> np.ndarray:
    """``v / |v|`` for a 3-vector; ValueError if ``v`` is (nearly) zero."""
    v = np.asarray(v, dtype=float).reshape(3)
    norm = float(np.sqrt(v @ v))
    if not norm > 1e-12:
        raise ValueError(f"{name} must be a non-zero 3-vector, got {v!r}")
    return v / norm


def skew(v: np.ndarray) -> np.ndarray:
    """The cross-product matrix ``[v]x`` (3, 3), with ``[v]x w = v x w``."""
    x, y, z = np.asarray(v, dtype=float).reshape(3)
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


# ---------------------------------------------------------------------------
# Tangent basis (13), projector (15), stiffness (12)-(14), reference (16)

# The one normal direction at which ``tangent_basis`` is discontinuous. It is
# deliberately oblique (not a face, edge or corner normal of an axis-aligned
# box, and pointing downward, where a supported object has no surface).
BASIS_SINGULAR_DIRECTION = np.array([-1.0, -2.0, -3.0]) / np.sqrt(14.0)


def _rotation_to_minus_z(s: np.ndarray) -> np.ndarray:
    """A fixed rotation R (3, 3) with ``R s = -e_z`` (Rodrigues' formula)."""
    target = np.array([0.0, 0.0, -1.0])
    axis = np.cross(s, target)
    sin = np.linalg.norm(axis)
    cos = float(s @ target)
    k = skew(axis / sin)
    return _EYE3 + sin * k + (1.0 - cos) * (k @ k)


_R_BASIS = _rotation_to_minus_z(BASIS_SINGULAR_DIRECTION)


def tangent_basis(n: np.ndarray) -> np.ndarray:
    """The eigenvector matrix ``V = (n, t1, t2)`` of eq. (13), shape (3, 3).

    Columns are orthonormal and right-handed (``t2 = n x t1``, det V = +1).
    The basis is a smooth function of ``n`` everywhere except at the single
    direction ``n = BASIS_SINGULAR_DIRECTION`` = -(1, 2, 3)/sqrt(14): it is
    Frisvad's branch-free construction (singular at -e_z) expressed in a
    fixed frame rotated so that the singularity sits at that oblique, downward
    direction. Within ~1e-5 rad of it a fixed fallback tangent is used.

    Only the plane spanned by (t1, t2) is used by the controller:
    ``tangent_stiffness`` and ``tangent_projector`` do not depend on how t1,
    t2 are rotated in it, so they are continuous for every ``n``.
    """
    n = _unit(n)
    x, y, z = _R_BASIS @ n  # in the rotated frame the singularity is at -e_z
    if 1.0 + z > 1e-10:
        a = 1.0 / (1.0 + z)
        b = -x * y * a
        t1r = np.array([1.0 - x * x * a, b, -x])
    else:
        t1r = np.array([1.0, 0.0, 0.0])
    t1 = _R_BASIS.T @ t1r
    t1 -= (t1 @ n) * n  # Gram-Schmidt clean-up of rounding errors
    t1 /= np.sqrt(t1 @ t1)
    t2 = np.cross(n, t1)
    return np.column_stack((n, t1, t2))


def tangent_projector(n: np.ndarray) -> np.ndarray:
    """``P_n = I_3 - n n^T`` of eq. (15), shape (3, 3); symmetric, P n = 0."""
    n = _unit(n)
    return _EYE3 - np.outer(n, n)


def tangent_stiffness(n: np.ndarray, k: float) -> np.ndarray:
    """``K = V diag(0, k, k) V^T`` of eqs. (12)-(14), shape (3, 3).

    Because t1, t2 share the eigenvalue k this equals ``k (I - n n^T)``, which
    is how it is computed (no basis needed, continuous in n everywhere).
    """
    return float(k) * tangent_projector(n)


def projected_reference(
    x: np.ndarray,
    n: np.ndarray,
    d: np.ndarray,
    max_step: float | None = None,
) -> np.ndarray:
    """Position reference ``x_ref = x + P_n d`` of eq. (16), shape (3,).

    "If x_ref is remote, the actual reference is interpolated and always
    projected to the tangent plane": the projected step ``P_n d`` is scaled
    down to length ``max_step`` [m] when it is longer (direction kept), so
    ``x_ref - x`` always lies in the tangent plane at ``x``.
    """
    x = np.asarray(x, dtype=float).reshape(3)
    step = tangent_projector(n) @ np.asarray(d, dtype=float).reshape(3)
    if max_step is not None:
        if max_step < 0.0:
            raise ValueError(f"max_step must be >= 0, got {max_step}")
        length = float(np.sqrt(step @ step))
        if length > max_step:
            step *= max_step / length
    return x + step


def force_gate(force: float, full_force: float) -> float:
    """``clip(F / F_full, 0, 1)``: scale for the tangential step.

    The prototype multiplies the sideways step ``P_n d`` by this gate (with
    F_full = 1.5 N) so that the tip cannot slide faster than the contact push
    re-establishes contact (edges). It is continuous in F: no switching.
    """
    if not full_force > 0.0:
        raise ValueError(f"full_force must be > 0, got {full_force}")
    return float(np.clip(force / full_force, 0.0, 1.0))


def height_limited_direction(
    d: np.ndarray,
    z: float,
    z_min: float | None,
    z_max: float | None,
    margin: float,
) -> np.ndarray:
    """The strategy's direction d (3,) without its part into a height limit.

    Inside the band ``[z_min, z_min + margin]`` (the band where the
    height-limit task pulls) a downward ``d_z`` is scaled by
    ``1 - w``, ``w = clip((z_min + margin - z) / margin, 0, 1)``; mirrored
    at ``z_max``. The strategy does not know the limits (the paper: "the
    exploration strategy does not recognize these limits"); without this
    its direction kept pointing into the limit and the tip crawled against
    it (a ball on a bowl's inner floor at 1 mm/s), with it the step slides
    along the limit. Continuous in d and z; d is unchanged outside the
    bands and where it points away from the limit.
    """
    if not margin > 0.0:
        raise ValueError("margin must be > 0")
    d = np.array(d, dtype=float).reshape(3)
    if z_min is not None and d[2] < 0.0:
        w = min(max((z_min + margin - z) / margin, 0.0), 1.0)
        d[2] *= 1.0 - w
    if z_max is not None and d[2] > 0.0:
        w = min(max((z - (z_max - margin)) / margin, 0.0), 1.0)
        d[2] *= 1.0 - w
    return d


def height_limited_normal(
    n: np.ndarray,
    z: float,
    z_min: float | None,
    z_max: float | None,
    margin: float,
) -> np.ndarray:
    """The outward normal n (3,) whose push -n has lost its part into a limit.

    The contact push of (11) acts along -n. Inside a height limit's band the
    part of -n that points into the limit is scaled down as
    :func:`height_limited_direction` scales the strategy's direction, and
    the result is normalised again: at the lower limit a push down a
    flaring wall or back to a contact below the limit becomes a horizontal
    push, which reaches the object instead of pressing the tip into the
    limit. Where nothing is left (a push straight into the limit) n is
    returned unchanged. Continuous in n and z away from that case.
    """
    n = _unit(n)
    push = height_limited_direction(-n, z, z_min, z_max, margin)
    norm = float(np.sqrt(push @ push))
    if not norm > 1e-3:
        return n
    return -push / norm


def measured_contact_normal(
    x: np.ndarray,
    force: np.ndarray,
    last_contact: np.ndarray | None,
    *,
    threshold: float,
    tip_radius: float,
    contact_point: np.ndarray | None = None,
) -> tuple[np.ndarray | None, np.ndarray | None]:
    """The measured outward normal at the tip centre x, and the contact point.

    In contact (``|f| > threshold``) the normal is the contact force's
    direction ``m = f / |f|`` and the contact point is ``p_c = x - r m`` on
    the tip sphere of radius r. Given the sensor's ``contact_point`` p
    instead, the normal is ``m = unit(x - p)`` and ``p_c = p``: for a sphere
    that is the surface normal, whatever the friction, while the force leans
    back against the sliding by up to atan(mu). Out of contact the normal
    continues as ``m = unit(x - p_c)`` from the last contact point: at
    lift-off that is the last force direction (no jump), and afterwards the
    contact push along -n (11) heads back to where the object was last
    felt, round an edge the tip slid off, instead of along a GP normal
    extrapolated past it. Returns ``(m, p_c)`` (p_c the point to keep), or
    ``(None, last_contact)`` before any contact or with the tip at p_c.
    """
    f = np.asarray(force, dtype=float).reshape(3)
    x = np.asarray(x, dtype=float).reshape(3)
    magnitude = float(np.sqrt(f @ f))
    if magnitude > threshold:
        if contact_point is not None:
            p = np.asarray(contact_point, dtype=float).reshape(3)
            v = x - p
            norm = float(np.sqrt(v @ v))
            if norm > 1e-9:
                return v / norm, p
        m = f / magnitude
        return m, x - tip_radius * m
    if last_contact is None:
        return None, None
    v = x - np.asarray(last_contact, dtype=float).reshape(3)
    norm = float(np.sqrt(v @ v))
    if not norm > 1e-9:
        return None, last_contact
    return v / norm, last_contact


def blend_normal(n: np.ndarray, measured: np.ndarray, weight: float) -> np.ndarray:
    """``unit((1 - w) n + w m)``: a measured normal m blended into n.

    Both unit outward normals (3,), used as given (not normalised again, so
    the result is bit for bit the blend the controller always computed);
    ``weight`` w in [0, 1]; where the blend (nearly) vanishes (``m = -n``
    at w = 1/2) n is kept.
    """
    if not 0.0 <= weight <= 1.0:
        raise ValueError(f"weight must be in [0, 1], got {weight}")
    n = np.asarray(n, dtype=float).reshape(3)
    blend = (1.0 - weight) * n + weight * np.asarray(measured, float).reshape(3)
    norm = float(np.sqrt(blend @ blend))
    return blend / norm if norm > 1e-6 else n


# ---------------------------------------------------------------------------
# The task record


@dc.dataclass(frozen=True, eq=False)
class Task:
    """One linearised task of eq. (17) at the current configuration q0.

    Attributes:
        jacobian: ``J_phi`` (d, n).
        value: ``phi(q0)`` (d,).
        position_ref: ``y_ref`` (d,), or None: the task then takes no part in
            the position system (18).
        velocity_ref: ``ydot_ref`` (d,), or None, meaning ``ydot_ref = 0``:
            the task still enters the velocity system (19) through its
            damping (it damps its own task velocity). Give it zero damping to
            leave it out.
        stiffness: ``K_p^i`` (d, d), symmetric positive semi-definite.
        damping: ``K_d^i`` (d, d), symmetric positive semi-definite.

    1-D ``stiffness`` / ``damping`` (d,) are accepted and stored as diagonal
    matrices.
    """

    jacobian: np.ndarray
    value: np.ndarray
    position_ref: np.ndarray | None
    velocity_ref: np.ndarray | None
    stiffness: np.ndarray
    damping: np.ndarray

    def __post_init__(self) -> None:
        jac = np.atleast_2d(np.asarray(self.jacobian, dtype=float))
        d = jac.shape[0]
        set_ = object.__setattr__
        set_(self, "jacobian", jac)
        set_(self, "value", _vector(self.value, d, "value"))
        if self.position_ref is not None:
            set_(self, "position_ref", _vector(self.position_ref, d, "position_ref"))
        if self.velocity_ref is not None:
            set_(self, "velocity_ref", _vector(self.velocity_ref, d, "velocity_ref"))
        set_(self, "stiffness", _weight_matrix(self.stiffness, d, "stiffness"))
        set_(self, "damping", _weight_matrix(self.damping, d, "damping"))

    @property
    def dim(self) -> int:
        """Task dimension d."""
        return self.jacobian.shape[0]


def _vector(v, d: int, name: str) -> np.ndarray:
    v = np.asarray(v, dtype=float).reshape(-1)
    if v.shape != (d,):
        raise ValueError(f"{name} must have shape ({d},), got {v.shape}")
    return v


def _weight_matrix(k, d: int, name: str) -> np.ndarray:
    k = np.asarray(k, dtype=float)
    if k.ndim == 0:
        k = np.full(d, float(k))
    if k.ndim == 1:
        k = np.diag(k)
    if k.shape != (d, d):
        raise ValueError(f"{name} must have shape ({d}, {d}) or ({d},), got {k.shape}")
    return k


# ---------------------------------------------------------------------------
# Task constructors


def contact_velocity_task(
    x: np.ndarray,
    J_pos: np.ndarray,
    n: np.ndarray,
    push_speed: float,
    weight: float,
    hold_weight: float = 0.0,
) -> Task:
    """Maintaining contact, eq. (11): ``y = -n^T x``, velocity reference only.

    Args:
        x: end-effector (tip) position (3,).
        J_pos: its translational Jacobian (3, n).
        n: GP outward surface normal at x (3,); normalised here.
        push_speed: ``ydot_ref`` [m/s]; positive moves the tip along ``-n``,
            toward the object (the paper's recovery behaviour off-surface).
        weight: ``K_d`` (scalar) of this 1-D task.
        hold_weight: ``K_p`` (scalar) of a position part ``y_ref = y(q0)``
            that holds the tip's normal coordinate where it is in (18)
            (default 0: no position part).

    The normal is held constant over one control step, so the Jacobian is
    ``-n^T J_pos`` (1, n); the term ``-x^T dn/dx J_pos`` is dropped. By
    default the task has no position part (``K_p = 0``, no ``y_ref``): the
    normal direction is left free in (18), as the zero eigenvalue of (14)
    intends. Free, it is decided by whatever other task reaches it: on the
    PR2 the pointing task, against the weak posture regulariser, moved q*
    5-19 cm along n and back between consecutive IK steps
    (docs/controller.md). ``hold_weight > 0`` pins it to the tip's current
    normal coordinate, so q* moves the tip along the tangent plane only
    and the push lives in qdot* (19) alone.
    """
    if not hold_weight >= 0.0:
        raise ValueError("hold_weight must be >= 0")
    n = _unit(n)
    x = np.asarray(x, dtype=float).reshape(3)
    value = np.array([-(n @ x)])
    return Task(
        jacobian=-(n @ np.asarray(J_pos, dtype=float)).reshape(1, -1),
        value=value,
        position_ref=value if hold_weight > 0.0 else None,
        velocity_ref=np.array([float(push_speed)]),
        stiffness=np.array([[float(hold_weight)]]),
        damping=np.array([[float(weight)]]),
    )


def tangent_position_task(
    x: np.ndarray,
    J_pos: np.ndarray,
    n: np.ndarray,
    x_ref: np.ndarray,
    k_p: float,
    k_d: float,
    velocity_ref: np.ndarray | None = None,
) -> Task:
    """End-effector position task in the tangent plane, eqs. (12)-(14).

    ``phi = x`` (3,), Jacobian ``J_pos`` (3, n), ``K_p = k_p (I - n n^T)``,
    ``K_d = k_d (I - n n^T)``: no stiffness or damping along the normal, so
    it does not fight the contact task. ``x_ref`` is usually
    ``projected_reference(x, n, d, max_step)`` (16). ``velocity_ref`` (3,)
    defaults to None (= zero tangential velocity reference).
    """
    J_pos = np.asarray(J_pos, dtype=float)
    return Task(
        jacobian=J_pos,
        value=np.asarray(x, dtype=float).reshape(3),
        position_ref=np.asarray(x_ref, dtype=float).reshape(3),
        velocity_ref=velocity_ref,
        stiffness=tangent_stiffness(n, k_p),
        damping=tangent_stiffness(n, k_d),
    )


def posture_task(
    q0: np.ndarray,
    q_nominal: np.ndarray,
    stiffness_weights,
    damping_weights,
) -> Task:
    """The regulariser ``phi(q) = q`` that makes (18)-(19) well posed.

    ``y_ref = q_nominal`` (n,), ``ydot_ref = 0``; weights are scalars or
    per-joint vectors (n,). The paper's choice is ``q_nominal = q0`` (pure
    regularisation, no pull toward a home pose). Any other ``q_nominal``
    pulls the robot toward it with the given (small) weights.
    """
    q0 = np.asarray(q0, dtype=float).reshape(-1)
    nq = q0.shape[0]
    return Task(
        jacobian=np.eye(nq),
        value=q0,
        position_ref=np.asarray(q_nominal, dtype=float).reshape(nq),
        velocity_ref=np.zeros(nq),
        stiffness=np.broadcast_to(np.asarray(stiffness_weights, float), (nq,)),
        damping=np.broadcast_to(np.asarray(damping_weights, float), (nq,)),
    )


def pointing_task(
    R_tool: np.ndarray,
    J_rot: np.ndarray,
    tool_axis: np.ndarray,
    target_axis: np.ndarray,
    k_p: float,
    k_d: float,
) -> Task:
    """Keep a tool axis pointing along a world axis (the PR2's "point down").

    Task map: the world-frame tool axis ``a(q) = R(q) a_tool`` (3,). With the
    world angular velocity ``w = J_rot qdot``, ``adot = w x a = -[a]x J_rot
    qdot``, so the Jacobian is ``-[a]x J_rot`` (3, n). Reference: the unit
    ``target_axis`` (3,), ``ydot_ref = 0``; ``K_p = k_p I``, ``K_d = k_d I``.
    The error component along ``a`` is invisible to the Jacobian (rotations
    cannot change |a|), so only the tilt is corrected. Local: at exactly
    ``a = -target`` the gradient vanishes; start near the target.

    Args:
        R_tool: world-from-tool rotation matrix (3, 3).
        J_rot: world angular-velocity Jacobian of the tool (3, n).
        tool_axis: the axis in the tool frame (3,), e.g. the ball's approach
            axis; normalised here.
        target_axis: the world direction (3,), e.g. (0, 0, -1).
    """
    a = np.asarray(R_tool, dtype=float) @ _unit(tool_axis, "tool_axis")
    return Task(
        jacobian=-skew(a) @ np.asarray(J_rot, dtype=float),
        value=a,
        position_ref=_unit(target_axis, "target_axis"),
        velocity_ref=np.zeros(3),
        stiffness=np.full(3, float(k_p)),
        damping=np.full(3, float(k_d)),
    )


def joint_limit_task(
    q0: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    margin: float | np.ndarray,
    weight: float,
    damping_weight: float = 0.0,
) -> Task:
    """One-sided joint-limit task, inert in the interior.

    Rows: ``phi_j(q) = q_j`` for every joint j with both limits finite
    (continuous joints, with infinite limits, have no row; d may be 0).
    Let ``lo = lower + margin``, ``hi = upper - margin`` (the safe interval)
    and the penetration ``v_j = max(lo_j - q0_j, q0_j - hi_j, 0)`` [rad or m].

    - reference ``y_ref = clip(q0, lo, hi)``: the nearest safe value, so the
      residual ``y_ref - q0`` is zero in the interior;
    - stiffness ``K_p = diag(weight * (v / margin)^2)``: zero inside, it grows
      smoothly (C1) from the edge of the safe band and reaches ``weight`` at
      the hard limit, and keeps growing beyond it (barrier-like, but finite);
    - damping ``K_d = diag(damping_weight * (v / margin)^2)`` with
      ``ydot_ref = 0`` (default 0: no part in the velocity system).

    In the IK the restoring pull on q* is then ~ weight (v/margin)^2 v: C2 in
    q0 at the band's edge, so nothing switches. ``weight`` sets the priority
    relative to the other tasks (make it large against the posture weights).
    A margin larger than half the range makes the band's edges cross; it is
    clipped so that ``lo <= hi``.
    """
    q0 = np.asarray(q0, dtype=float).reshape(-1)
    nq = q0.shape[0]
    lower = np.broadcast_to(np.asarray(lower, dtype=float), (nq,))
    upper = np.broadcast_to(np.asarray(upper, dtype=float), (nq,))
    margin = np.broadcast_to(np.asarray(margin, dtype=float), (nq,))
    if np.any(margin <= 0.0):
        raise ValueError("margin must be > 0")
    if np.any(lower > upper):
        raise ValueError("lower limits must not exceed upper limits")
    rows = np.flatnonzero(np.isfinite(lower) & np.isfinite(upper))
    mid = 0.5 * (lower[rows] + upper[rows])
    lo = np.minimum(lower[rows] + margin[rows], mid)
    hi = np.maximum(upper[rows] - margin[rows], mid)
    q = q0[rows]
    q_ref = np.clip(q, lo, hi)
    ramp = (np.abs(q - q_ref) / margin[rows]) ** 2
    jac = np.zeros((rows.size, nq))
    jac[np.arange(rows.size), rows] = 1.0
    return Task(
        jacobian=jac,
        value=q,
        position_ref=q_ref,
        velocity_ref=np.zeros(rows.size),
        stiffness=np.diag(float(weight) * ramp),
        damping=np.diag(float(damping_weight) * ramp),
    )


def height_limit_task(
    x: np.ndarray,
    J_pos: np.ndarray,
    z_min: float | None,
    margin: float,
    weight: float,
    z_max: float | None = None,
) -> Task:
    """Limits on the tip height, ``z_min <= z <= z_max`` (a workspace limit).

    The Cartesian analogue of ``joint_limit_task``: the 1-D task map is the
    tip height ``z = x_3`` with Jacobian ``J_pos[2]`` (1, n). With the safe
    band ``[lo, hi] = [z_min + margin, z_max - margin]`` (either side may be
    absent) and the penetration ``v`` of z beyond it, the reference is z
    clipped to the band and the stiffness ``weight (v/margin)^2``: zero
    inside the band, growing smoothly outside it, so nothing switches. The
    lower side is how the controller honours the range restriction (31)-(32)
    that the strategy only discourages ("even with a limit task in the
    controller framework, the exploration strategy does not recognize these
    limits"); the upper side keeps a probe from rolling over an object's
    edge.
    """
    if not margin > 0.0:
        raise ValueError("margin must be > 0")
    if z_min is None and z_max is None:
        raise ValueError("height_limit_task needs z_min, z_max or both")
    lo = -np.inf if z_min is None else float(z_min) + float(margin)
    hi = np.inf if z_max is None else float(z_max) - float(margin)
    if not lo <= hi:
        raise ValueError(
            f"height limits leave no band: z_min {z_min} + margin > "
            f"z_max {z_max} - margin"
        )
    x = np.asarray(x, dtype=float).reshape(3)
    J_pos = np.asarray(J_pos, dtype=float)
    z = float(x[2])
    v = max(lo - z, 0.0) + max(z - hi, 0.0)
    return Task(
        jacobian=J_pos[2:3, :],
        value=np.array([z]),
        position_ref=np.array([min(max(z, lo), hi)]),
        velocity_ref=None,
        stiffness=np.array([[float(weight) * (v / margin) ** 2]]),
        damping=np.zeros((1, 1)),
    )
