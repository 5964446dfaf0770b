"""Pure numpy task-space control math of the paper's section V.

``tasks`` (11)-(16), ``ik`` (17)-(19), ``joint_pd`` (20)-(23),
``limit_force`` (V-C) and ``height_wall`` (a 1 kHz limit outside the
compliance projector, docs/controller.md section 7); see
docs/controller.md.
"""

from drake_tactile.control.ik import solve_ik
from drake_tactile.control.joint_pd import (
    compliance_projector,
    compliant_stiffness,
    contact_compliance_direction,
    pd_torque,
)
from drake_tactile.control.limit_force import (
    LimitForceConfig,
    limit_force_pull,
    limit_force_torque,
    limit_force_update,
)
from drake_tactile.control.tasks import (
    Task,
    contact_velocity_task,
    force_gate,
    joint_limit_task,
    pointing_task,
    posture_task,
    projected_reference,
    tangent_basis,
    tangent_position_task,
    tangent_projector,
    tangent_stiffness,
)

__all__ = [
    "LimitForceConfig",
    "Task",
    "compliance_projector",
    "compliant_stiffness",
    "contact_compliance_direction",
    "contact_velocity_task",
    "force_gate",
    "joint_limit_task",
    "limit_force_pull",
    "limit_force_torque",
    "limit_force_update",
    "pd_torque",
    "pointing_task",
    "posture_task",
    "projected_reference",
    "solve_ik",
    "tangent_basis",
    "tangent_position_task",
    "tangent_projector",
    "tangent_stiffness",
]
