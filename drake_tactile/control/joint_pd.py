"""The 1 kHz joint-space PD law with directional compliance, eqs. (20)-(23).

    u      = Kp_hat (q* - q) + Kd (qdot* - qdot) + u_f                (20)
    Kp_hat = P Kp_base P                                              (21)
    P      = I_n - gamma p (p^T p)^-1 p^T                             (22)
    p      = J_pos^T n_F                                              (23)

Only the stiffness is projected: the prototype never moved with ``Kd``
projected too (plausibly because the contact task's push lives in ``qdot*``
and the damping torque along p is what realises it). Gravity compensation is not part of
this law; the Drake layer adds it.
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "cartesian_compliant_stiffness",
    "compliance_projector",
    "compliant_stiffness",
    "contact_compliance_direction",
    "pd_torque",
]


def compliance_projector(p: np.ndarray, gamma: float) -> np.ndarray:
    """``P = I - gamma p p^T / (p^T p)`` of eq. (22), shape (n, n).

    Removes the fraction ``gamma`` in [0, 1] of the range of p (n,):
    ``P p = (1 - gamma) p`` and P is the identity on the complement of p.
    For gamma = 1 it is an orthogonal projector. ``p = 0`` (no contact
    direction, e.g. a Jacobian blind to the normal) gives the identity.
    """
    p = np.asarray(p, dtype=float).reshape(-1)
    if not 0.0 <= gamma <= 1.0:
        raise ValueError(f"gamma must lie in [0, 1], got {gamma}")
    eye = _identity(p.shape[0])
    pp = float(p @ p)
    if pp > 1e-24:
        return eye - (gamma / pp) * (p[:, None] * p)  # np.outer, without its overhead
    return eye.copy()


_IDENTITIES: dict[int, np.ndarray] = {}


def _identity(n: int) -> np.ndarray:
    """A read-only ``np.eye(n)``, made once per size (the 1 kHz PD asks for
    it at every step)."""
    eye = _IDENTITIES.get(n)
    if eye is None:
        eye = _IDENTITIES[n] = np.eye(n)
        eye.flags.writeable = False
    return eye


def compliant_stiffness(kp_base, p: np.ndarray, gamma: float) -> np.ndarray:
    """``Kp_hat = P Kp_base P`` of eq. (21), shape (n, n).

    ``kp_base`` is the hand-tuned joint stiffness: a vector (n,) (diagonal)
    or a matrix (n, n). ``p``, ``gamma`` as in ``compliance_projector``.
    """
    P = compliance_projector(p, gamma)
    kp_base = np.asarray(kp_base, dtype=float)
    if kp_base.ndim <= 1:
        # P diag(k) P without forming diag(k); a scalar k broadcasts too.
        return (P * kp_base) @ P
    return P @ kp_base @ P


def cartesian_compliant_stiffness(
    kp_base, J_pos: np.ndarray, n: np.ndarray, gamma: float
) -> np.ndarray:
    """A joint stiffness whose tip stiffness is compliant along n only, (n, n).

    ``Kp_hat = Kp - gamma J^T (K_x - P_t K_x P_t) J`` with the tip's
    Cartesian stiffness ``K_x = (J Kp^-1 J^T)^-1`` and ``P_t = I - n n^T``.
    By the Woodbury identity the tip stiffness of ``Kp_hat`` is exactly
    ``(1 - gamma) K_x + gamma P_t K_x P_t``: at gamma = 1 a normal
    displacement produces no force at all and a tangential one no normal
    force, while the arm's null-space stiffness is Kp's. The paper's
    ``P Kp P`` of (21)-(23) removes only the *normal* force of a normal
    displacement; when K_x is not isotropic (the PR2's joint gains span
    150 to 6 N m/rad) the tangential force of that displacement stays and
    can cancel the sideways push (docs/controller.md).

    Args:
        kp_base: joint stiffness, a scalar, a vector (n,) (diagonal) or a
            matrix (n, n), symmetric positive definite.
        J_pos: the tip's translational Jacobian (3, n).
        n: the surface normal (3,); normalised here.
        gamma: compliance in [0, 1].
    """
    if not 0.0 <= gamma <= 1.0:
        raise ValueError(f"gamma must lie in [0, 1], got {gamma}")
    J = np.asarray(J_pos, dtype=float)
    kp = np.asarray(kp_base, dtype=float)
    if kp.ndim == 0:
        kp = np.full(J.shape[1], float(kp))
    Kp = np.diag(kp) if kp.ndim == 1 else kp
    n = np.asarray(n, dtype=float).reshape(3)
    norm = float(np.sqrt(n @ n))
    if norm < 1e-12 or gamma == 0.0:
        return Kp.copy()
    n = n / norm
    K_x = np.linalg.pinv(J @ np.linalg.solve(Kp, J.T), hermitian=True)
    P_t = np.eye(3) - np.outer(n, n)
    removed = K_x - P_t @ K_x @ P_t
    return Kp - gamma * (J.T @ removed @ J)


def contact_compliance_direction(J_pos: np.ndarray, n: np.ndarray) -> np.ndarray:
    """``p = J_pos^T n`` of eq. (23), shape (n,): the joint-space image of n.

    ``J_pos`` (3, n) is the tip's translational Jacobian, ``n`` (3,) the
    surface normal (its sign and scale do not matter in (22)).
    """
    return np.asarray(J_pos, dtype=float).T @ np.asarray(n, dtype=float).reshape(3)


def pd_torque(
    q_star: np.ndarray,
    q: np.ndarray,
    qdot_star: np.ndarray,
    qdot: np.ndarray,
    kp_hat: np.ndarray,
    kd,
    u_f: np.ndarray | None = None,
) -> np.ndarray:
    """Joint torque ``u`` (n,) of eq. (20).

    Args:
        q_star, qdot_star: IK references (n,) from ``solve_ik``.
        q, qdot: measured joint state (n,).
        kp_hat: stiffness (n, n), usually ``compliant_stiffness(...)``.
        kd: damping, a vector (n,) (diagonal) or matrix (n, n); NOT projected.
        u_f: additional force-control torque (n,), e.g. the limit-force law.
    """
    u = np.asarray(kp_hat, dtype=float) @ (np.subtract(q_star, q))
    kd = np.asarray(kd, dtype=float)
    dv = np.subtract(qdot_star, qdot)
    u += kd @ dv if kd.ndim == 2 else kd * dv
    if u_f is not None:
        u += u_f
    return u
