"""The 100 Hz inverse-kinematics step, eqs. (17)-(19).

Linearising every task at q0, ``phi_i(q) ~ phi_i(q0) + J_i (q - q0)``, the
weighted least-squares problem (17) splits into two normal-equation systems:

    A_p q*    = sum_i J_i^T K_p^i (y_i_ref - phi_i(q0) + J_i q0)     (18)
    A_d qdot* = sum_i J_i^T K_d^i ydot_i_ref                         (19)
    A_{p,d}   = sum_i J_i^T K_{p,d}^i J_i

Conventions (see ``Task``):

- a task whose ``position_ref`` is None takes no part in (18) (as if
  ``K_p^i = 0``), whatever its stiffness;
- a task whose ``velocity_ref`` is None enters (19) with ``ydot_ref = 0``:
  its damping still adds ``J^T K_d J`` to ``A_d`` (it damps its own task
  velocity), as the paper's posture task does. Zero damping leaves it out.

Both systems need a full-rank regulariser: add ``posture_task`` with
positive stiffness and damping weights on every joint.
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np
from scipy.linalg import LinAlgError, cho_factor, cho_solve

from drake_tactile.control.tasks import Task

__all__ = ["solve_ik"]

# A Cholesky pivot below this fraction of the largest one (squared: an
# eigenvalue ratio of ~1e-14) counts as singular.
_RELATIVE_PIVOT_TOL = 1e-7


def _solve_spd(A: np.ndarray, b: np.ndarray, which: str) -> np.ndarray:
    """Solve ``A x = b`` for symmetric positive definite A via Cholesky."""
    try:
        factor = cho_factor(A, lower=True, overwrite_a=True, check_finite=False)
    except LinAlgError:
        factor = None
    if factor is not None:
        pivots = np.abs(np.diag(factor[0]))
        if pivots.min() > _RELATIVE_PIVOT_TOL * pivots.max():
            return cho_solve(factor, b, overwrite_b=True, check_finite=False)
    raise ValueError(
        f"IK system A_{which} = sum J^T K_{which} J is singular: the tasks do not "
        f"constrain every joint. Add a posture_task with positive "
        f"{'stiffness' if which == 'p' else 'damping'} weights on all joints."
    )


def solve_ik(tasks: Iterable[Task], q0: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Joint references ``(q*, qdot*)`` (n,), (n,) from eqs. (18) and (19).

    Args:
        tasks: linearised tasks at ``q0``, each with a Jacobian (d_i, n).
        q0: the configuration the tasks were linearised at (n,).

    Raises:
        ValueError: if ``A_p`` or ``A_d`` is singular (no posture task), or a
            Jacobian has the wrong number of columns.
    """
    q0 = np.asarray(q0, dtype=float).reshape(-1)
    nq = q0.shape[0]
    A_p = np.zeros((nq, nq))
    b_p = np.zeros(nq)
    A_d = np.zeros((nq, nq))
    b_d = np.zeros(nq)
    for task in tasks:
        J = task.jacobian
        if J.shape[1] != nq:
            raise ValueError(
                f"task Jacobian has {J.shape[1]} columns, expected {nq} (len(q0))"
            )
        if J.shape[0] == 0:
            continue
        if task.position_ref is not None:
            JtK = J.T @ task.stiffness
            A_p += JtK @ J
            b_p += JtK @ (task.position_ref - task.value + J @ q0)
        JtK = J.T @ task.damping
        A_d += JtK @ J
        if task.velocity_ref is not None:
            b_d += JtK @ task.velocity_ref
    q_star = _solve_spd(A_p, b_p, "p")
    qdot_star = _solve_spd(A_d, b_d, "d")
    return q_star, qdot_star
