"""The limit-force law u_f of eq. (20), section V-C (designed here).

The paper only names the controller ("limits forces to a desired reference
without the need of switching controllers for the free and constrained
motion"). This is the integral law of the sliding prototype
(docs/controller.md):

    state      e >= 0                               [N s]
    F > F_lim: de/dt = F - F_lim                    (grow while above the limit)
    F <= F_lim: de/dt = -min(F_lim - F, e / tau)    (release)
    torque     u_f = (k_f e + k_p (F - F_lim)_+) J_pos^T n_c    [N m] or [N]
               (with ``cap_at_force``: min(k_f e, F) in place of k_f e)

``F`` is the measured normal contact force magnitude (>= 0) and ``n_c`` the
measured *outward* contact normal (unit, from the object toward the tip: the
direction of the contact force on the tip). ``k_f e`` is a Cartesian force
[N] on the tip along ``+n_c``, i.e. it pulls the tip back off the object,
against the contact task's push along ``-n``.

The prototype released with ``de/dt = -e / tau`` for every ``F <= F_lim``.
The default release rate ``min(F_lim - F, e / tau)`` is that law wherever
``F <= F_lim - e / tau`` (all of free space for ``e < tau F_lim``) and, in the
thin band just below the limit, an integrator's linear unloading. It makes
de/dt continuous in F (the prototype's rate jumps from 0 to -e/tau at F_lim) and
removes the small limit cycle around F_lim. ``smooth_release=False`` gives
the prototype's law exactly.
"""

from __future__ import annotations

import dataclasses as dc
import math

import numpy as np

__all__ = [
    "LimitForceConfig",
    "limit_force_pull",
    "limit_force_torque",
    "limit_force_update",
]


@dc.dataclass(frozen=True)
class LimitForceConfig:
    """Parameters of the limit-force law (prototype values as defaults)."""

    # The normal contact force the law caps, F_lim [N].
    force_limit: float = 3.0
    # k_f [1/s]: Cartesian pull-back force per unit of the integral state,
    # f_pull = k_f e [N] with e in [N s]. With 50, a 2 N excess is cancelled
    # after e = 0.04 N s, i.e. ~20 ms of a 2 N overshoot.
    gain: float = 50.0
    # tau [s]: release time constant of e once the force is below the limit.
    decay_time: float = 0.2
    # k_p [-]: immediate pull-back per newton of excess force, (F - F_lim)_+.
    # It is continuous in F (zero at and below the limit), so it adds no
    # switching; it halves a sudden overshoot while the integral catches up.
    proportional_gain: float = 0.0
    # Anti-windup bound on e [N s]; the pull never exceeds gain * max_state
    # (10 N with the defaults).
    max_state: float = 0.2
    # True: release at min(F_lim - F, e / tau) (continuous in F); False: the
    # prototype's e / tau.
    smooth_release: bool = True
    # True: the integral pull is min(k_f e, F), never more than the force
    # felt, so the stored state cannot pull the tip off the object or hold it
    # off after lift-off (in steady contact k_f e = F_push - F_lim < F, and
    # the cap is inactive); False: k_f e.
    cap_at_force: bool = False

    def __post_init__(self) -> None:
        if not self.force_limit > 0.0:
            raise ValueError("force_limit must be > 0")
        if not self.gain >= 0.0:
            raise ValueError("gain must be >= 0")
        if not self.decay_time > 0.0:
            raise ValueError("decay_time must be > 0")
        if not self.proportional_gain >= 0.0:
            raise ValueError("proportional_gain must be >= 0")
        if not self.max_state >= 0.0:
            raise ValueError("max_state must be >= 0")


def limit_force_update(
    e: float, force: float, dt: float, config: LimitForceConfig
) -> float:
    """Advance the integral state e [N s] by dt [s] with F [N] held constant.

    Exact solution of the law's ODE over the step (not forward Euler), then
    clipped to ``[0, config.max_state]``:

    - ``F > F_lim``: ``e + (F - F_lim) dt``;
    - ``F <= F_lim``, prototype release: ``e exp(-dt / tau)``;
    - ``F <= F_lim``, smooth release with ``a = F_lim - F``: linear descent
      ``e - a t`` while ``e > tau a``, then ``tau a exp(-(t - t1) / tau)``.

    e stays exactly 0 while ``F <= F_lim`` if it starts at 0.
    """
    if dt < 0.0:
        raise ValueError(f"dt must be >= 0, got {dt}")
    e = float(e)
    excess = float(force) - config.force_limit
    tau = config.decay_time
    if excess > 0.0:
        e_new = e + excess * dt
    elif not config.smooth_release:
        e_new = e * math.exp(-dt / tau)
    else:
        a = -excess  # >= 0
        e_knee = tau * a  # below this, the release is exponential
        if e <= e_knee:
            e_new = e * math.exp(-dt / tau)
        else:
            t_linear = (e - e_knee) / a if a > 0.0 else math.inf
            if t_linear >= dt:
                e_new = e - a * dt
            else:
                e_new = e_knee * math.exp(-(dt - t_linear) / tau)
    return min(max(e_new, 0.0), config.max_state)


def limit_force_pull(e: float, config: LimitForceConfig, force: float = 0.0) -> float:
    """The Cartesian pull-back force ``k_f e + k_p (F - F_lim)_+`` [N]
    (``min(k_f e, F) + ...`` with ``config.cap_at_force``)."""
    force = float(force)
    excess = max(force - config.force_limit, 0.0)
    integral = config.gain * float(e)
    if config.cap_at_force:
        integral = min(integral, max(force, 0.0))
    return integral + config.proportional_gain * excess


def limit_force_torque(
    e: float,
    J_pos: np.ndarray,
    contact_normal: np.ndarray,
    config: LimitForceConfig,
    force: float = 0.0,
) -> np.ndarray:
    """``u_f = (k_f e + k_p (F - F_lim)_+) J_pos^T n_c`` (n,): pulls back along n_c.

    Args:
        e: integral state from ``limit_force_update`` [N s].
        J_pos: translational Jacobian of the contact point / tip (3, n).
        contact_normal: the measured outward contact normal n_c (3,),
            normalised here. While e > 0 after contact is lost, pass the last
            measured normal (a zero normal gives zero torque and would make
            u_f jump).
        force: the measured force magnitude F [N] for the proportional part.
    """
    J_pos = np.asarray(J_pos, dtype=float)
    n = np.asarray(contact_normal, dtype=float).reshape(3)
    norm = float(np.sqrt(n @ n))
    pull = limit_force_pull(e, config, force)
    if pull <= 0.0 or norm < 1e-12:
        return np.zeros(J_pos.shape[1])
    return (pull / norm) * (J_pos.T @ n)
