"""The 100 Hz task-space controller: the GP-parameterised tasks and IK (V-A/B)."""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.multibody.tree import JacobianWrtVariable
from pydrake.systems.framework import EventStatus, LeafSystem

from drake_tactile.control.ik import solve_ik
from drake_tactile.control.tasks import (
    blend_normal,
    contact_velocity_task,
    force_gate,
    height_limit_task,
    height_limited_direction,
    height_limited_normal,
    joint_limit_task,
    measured_contact_normal,
    pointing_task,
    posture_task,
    projected_reference,
    tangent_position_task,
)
from drake_tactile.robots.common import RobotSpec, tip_kinematics
from drake_tactile.scenario import ControllerConfig

__all__ = [
    "TaskSpaceController",
]


class TaskSpaceController(LeafSystem):
    """Solves the IK (17)-(19) for q*, qdot* every ``period`` (the paper: 100 Hz).

    Tasks, all parameterised by the GP normal n_F evaluated at the tip at
    100 Hz:

    - contact keeping (11): velocity ``push_speed`` along -n_F (with
      ``normal_hold_weight`` > 0 its position part also holds the tip's
      normal coordinate where it is in (18));
    - tangent-plane position task (12)-(14) toward the projected reference
      (16) x + P_n (g d), where d is the strategy's direction and the force
      gate g = clip(|F| / gate_force, 0, 1) shortens the sideways step when
      the contact is light (no switching);
    - a posture task (the paper's regulariser, y_ref = q0);
    - the robot's optional pointing, joint-limit and tip-height-limit tasks.

    With ``measured_normal_weight`` w > 0, a measured normal m is blended
    into n_F, unit((1 - w) n_F + w m) (off by default: the paper's pure GP
    tasks): in contact (force above ``contact_threshold``) the contact
    force's direction, or with ``measured_normal_source`` "contact_point"
    the direction from the sensor's ``contact_point`` to the tip centre,
    which friction does not tilt; after lift-off, with
    ``lost_contact_normal``, the direction from the last measured contact
    point to the tip centre (``tasks.measured_contact_normal``), so m does
    not jump at lift-off and the push heads back to where the object was
    last felt. With
    ``slide_along_height_limits`` the strategy's direction loses its part
    into a height limit inside the limit's band; with
    ``level_push_at_height_limits`` the tasks' normal does too, so the push
    -n does not press the tip into the limit (``surface_normal``, for the
    compliance, stays the unlevelled one). With ``height_wall_only``
    (and the joint controller's height wall on) the IK's height-limit task
    is left out: the wall alone holds the limits.

    Before the first contact (``has_surface`` = 0) n_F is undefined; the
    controller then pushes along ``approach_direction``, the only prior the
    paper allows. Joints outside ``spec.controlled`` are held at their
    nominal values. ``surface_normal`` is the n_F used, for the compliance
    projector (23) of the joint controller.

    With ``push`` (a :class:`~drake_tactile.scenario.PushConfig`) the
    system has a ``push_command`` input, [active, n_d (3)]: while active
    the tasks' normal is n_d, the contact task pushes along -n_d at
    ``push.speed`` and the tangent task gets no step (it only damps the
    tip's motion across -n_d).

    .. pydrake_system::

        name: TaskSpaceController
        input_ports:
        - robot_state
        - gp_model
        - has_surface
        - direction
        - contact_force
        - contact_point
        - push_command (with push)
        output_ports:
        - desired_state
        - surface_normal
    """

    def __init__(
        self,
        *,
        plant,
        spec: RobotSpec,
        config: ControllerConfig,
        approach_direction,
        contact_threshold: float = 1.0,
        push=None,
    ):
        super().__init__()
        self._contact_threshold = float(contact_threshold)
        self._plant = plant
        self._plant_context = plant.CreateDefaultContext()
        self._spec = spec
        self._config = config
        self._nq = plant.num_positions()
        self._nv = plant.num_velocities()
        if self._nq != self._nv:
            raise ValueError("TaskSpaceController needs qdot = v (no free bodies)")
        approach = np.asarray(approach_direction, dtype=float)
        self._approach = approach / np.linalg.norm(approach)
        self._tip_frame = spec.tip_body.body_frame()
        self._world = plant.world_frame()
        self._cols = np.asarray(spec.controlled, dtype=int)

        self._robot_state = self.DeclareVectorInputPort(
            "robot_state", self._nq + self._nv
        )
        self._gp_model = self.DeclareAbstractInputPort(
            "gp_model", AbstractValue.Make(object())
        )
        self._has_surface = self.DeclareVectorInputPort("has_surface", 1)
        self._direction = self.DeclareVectorInputPort("direction", 3)
        self._contact_force = self.DeclareVectorInputPort("contact_force", 3)
        # Read only with measured_normal_source "contact_point".
        self._contact_point = self.DeclareVectorInputPort("contact_point", 3)
        self._push = push
        self._push_command = (
            None if push is None else self.DeclareVectorInputPort("push_command", 4)
        )

        x0 = np.concatenate([spec.q_nominal, np.zeros(self._nv)])
        self._desired = self.DeclareDiscreteState(x0)
        self._normal = self.DeclareDiscreteState(-self._approach)
        # [the last measured contact point (3), 1 once there is one]; kept
        # for lost_contact_normal only.
        self._last_contact = self.DeclareDiscreteState(np.zeros(4))
        self.DeclarePeriodicDiscreteUpdateEvent(config.period, 0.0, self._update)
        self.DeclareStateOutputPort("desired_state", self._desired)
        self.DeclareStateOutputPort("surface_normal", self._normal)

    def _kinematics(self, q):
        return tip_kinematics(self._plant, self._plant_context, self._tip_frame, q)

    def _update(self, context, discrete_state):
        spec, c = self._spec, self._config
        state = self._robot_state.Eval(context)
        q = state[: self._nq]
        x, J = self._kinematics(q)
        cols = self._cols
        Jc = J[:, cols]
        qc = q[cols]

        exploring = self._has_surface.Eval(context)[0] > 0.5
        limited = spec.min_tip_height is not None or spec.max_tip_height is not None
        n = context.get_discrete_state(self._normal).get_value().copy()
        step = np.zeros(3)
        if exploring:
            gp = self._gp_model.Eval(context)
            g = gp.normal(x)[0]
            if np.linalg.norm(g) > 0.5:
                n = g
            f = self._contact_force.Eval(context)
            force = float(np.linalg.norm(f))
            if c.measured_normal_weight > 0:
                kept = context.get_discrete_state(self._last_contact).get_value()
                remembered = c.lost_contact_normal and kept[3] > 0.5
                measured, point = measured_contact_normal(
                    x,
                    f,
                    kept[:3] if remembered else None,
                    threshold=self._contact_threshold,
                    tip_radius=spec.tip_radius,
                    contact_point=(
                        self._contact_point.Eval(context)
                        if c.measured_normal_source == "contact_point"
                        and force > self._contact_threshold
                        else None
                    ),
                )
                if point is not None and c.lost_contact_normal:
                    discrete_state.get_mutable_vector(self._last_contact).SetFromVector(
                        np.append(point, 1.0)
                    )
                if measured is not None:
                    n = blend_normal(n, measured, c.measured_normal_weight)
            direction = self._direction.Eval(context)
            if c.slide_along_height_limits and limited:
                direction = height_limited_direction(
                    direction,
                    float(x[2]),
                    spec.min_tip_height,
                    spec.max_tip_height,
                    spec.height_limit_margin,
                )
            step = force_gate(force, c.gate_force) * direction
            n_compliance = n
            if c.level_push_at_height_limits and limited:
                n = height_limited_normal(
                    n,
                    float(x[2]),
                    spec.min_tip_height,
                    spec.max_tip_height,
                    spec.height_limit_margin,
                )
        else:
            n = -self._approach
            n_compliance = n

        push_speed = c.push_speed
        if self._push_command is not None:
            command = self._push_command.Eval(context)
            if command[0] > 0.5:  # the push: against n_d, holding the place
                n = n_compliance = np.asarray(command[1:4], dtype=float)
                step = np.zeros(3)
                push_speed = self._push.speed
        tasks = [
            contact_velocity_task(
                x, Jc, n, push_speed, c.push_weight, c.normal_hold_weight
            ),
            tangent_position_task(
                x,
                Jc,
                n,
                projected_reference(x, n, step, c.max_step),
                c.tangent_stiffness,
                c.tangent_damping,
            ),
            posture_task(qc, qc, spec.posture_stiffness, spec.posture_damping),
        ]
        if spec.pointing is not None:
            tasks.append(self._pointing_task(q, n, cols))
        if spec.joint_limit_weight > 0:
            tasks.append(
                joint_limit_task(
                    qc,
                    spec.lower,
                    spec.upper,
                    spec.joint_limit_margin,
                    spec.joint_limit_weight,
                )
            )
        if limited and not (c.height_wall_only and c.height_wall_stiffness > 0):
            # With height_wall_only the joint controller's 1 kHz wall holds
            # the limits alone. Beside the wall this task cancelled the push
            # back to an object the ball had lost: past a pot's far edge, the
            # arm stretched, raising the ball meant straightening the elbow
            # against its limit while the push bent it, and the ball stood
            # still for 180 s (docs/decisions.md).
            tasks.append(
                height_limit_task(
                    x,
                    Jc,
                    spec.min_tip_height,
                    spec.height_limit_margin,
                    spec.height_limit_weight,
                    z_max=spec.max_tip_height,
                )
            )
        q_star_c, qdot_star_c = solve_ik(tasks, qc)

        desired = np.concatenate([spec.q_nominal, np.zeros(self._nv)])
        desired[cols] = q_star_c
        desired[self._nq + cols] = qdot_star_c
        discrete_state.get_mutable_vector(self._desired).SetFromVector(desired)
        discrete_state.get_mutable_vector(self._normal).SetFromVector(n_compliance)
        return EventStatus.Succeeded()

    def _pointing_task(self, q, n, cols):
        p = self._spec.pointing
        plant, ctx = self._plant, self._plant_context
        R = p.frame.CalcPoseInWorld(ctx).rotation().matrix()
        J_w = plant.CalcJacobianAngularVelocity(
            ctx, JacobianWrtVariable.kV, p.frame, self._world, self._world
        )[:, cols]
        target = n if p.follow_normal else p.target_axis
        return pointing_task(R, J_w, p.tool_axis, target, p.weight, p.damping)
