"""The 1 kHz joint PD with compliance projector and the limit-force law."""

from __future__ import annotations

import dataclasses as dc

import numpy as np
from pydrake.systems.framework import EventStatus, LeafSystem

from drake_tactile.control.height_wall import height_wall_force, height_wall_torque
from drake_tactile.control.joint_limit_wall import joint_limit_wall_torque
from drake_tactile.control.joint_pd import (
    cartesian_compliant_stiffness,
    compliant_stiffness,
    contact_compliance_direction,
    pd_torque,
)
from drake_tactile.control.limit_force import (
    LimitForceConfig,
    limit_force_torque,
    limit_force_update,
)
from drake_tactile.control.push_force import advance_push_reference, push_force
from drake_tactile.robots.common import RobotSpec, tip_jacobian, tip_kinematics
from drake_tactile.scenario import ControllerConfig

__all__ = [
    "JointPdLimitForceController",
]


class JointPdLimitForceController(LeafSystem):
    """u = Kp_hat (q* - q) + Kd (qdot* - qdot) + u_f + u_w - tau_g, eqs. (20)-(23).

    - Kp_hat = P Kp_base P with P = I - gamma p p^T / p^T p and
      p = J_pos^T n_F (21)-(23): compliance toward the object. Only the
      stiffness is projected, not the damping (see docs/controller.md).
    - Kd is the robot's diagonal joint damping, plus, when the spec sets a
      ``cartesian_damping`` d, the isotropic tip damping mapped to the joints,
      d J_pos^T J_pos: the contact push Kd (qdot* - qdot) then presses with
      d * push_speed whatever the arm's posture. When the spec has a
      ``plant_joint_damping`` D (controller.implicit_joint_damping), the
      plant's joint model applies -D qdot, integrated implicitly by the
      discrete solver, and this law leaves that part out: Kd qdot* - (Kd -
      D) qdot.
    - u_f is the limit-force law (docs/controller.md): an integral state e,
      advanced every ``time_step`` from the measured contact force
      (low-passed when ``limit_force_filter_time`` > 0), pulls
      the tip back along the measured contact normal while the force
      exceeds ``force_limit``; it is zero in free space, so nothing switches.
    - u_w is the optional virtual wall on the tip height
      (``config.height_wall_stiffness`` > 0, control/height_wall.py): a
      vertical spring-damper at the spec's ``min_tip_height`` /
      ``max_tip_height`` that the compliance projector does not weaken; and
      the optional wall before each controlled joint's hard limit
      (``config.joint_limit_wall_band`` > 0, control/joint_limit_wall.py).
    - tau_g cancels gravity on the robot when ``spec`` asks the controller to
      compensate it (the cylinder robot); the PR2's counterbalance is a
      separate system.

    With ``pause_on_missing_reading`` the controller has a ``reading_valid``
    input (0 while the sensor delivers nothing, a dropout): during such a
    step the PD's reference is the current state (q* = q, qdot* = 0: no push
    and no step, only damping), u_f is J^T (-F) with F the contact force
    read (the last one that came, held by ReadingHold), and the
    limit-force state is held: a controller that cannot feel the contact
    presses with the force it last felt instead of pushing on blind
    (docs/reliability.md).

    With ``push`` (a :class:`~drake_tactile.scenario.PushConfig`) the
    controller has a ``push_command`` input, [active, n_d (3)]: while active
    the limit-force law's limit is ``push.force_limit``, and the torque adds
    J_pos^T f d along d = -n_d, a spring from the tip to a reference moving
    at ``push.speed`` (:mod:`drake_tactile.control.push_force`; its state is
    the reference's progress and the tip where the push began).

    The torque is a stateless output port of the current state, so it runs
    once per plant step with no extra delay (see drake_notes).

    .. pydrake_system::

        name: JointPdLimitForceController
        input_ports:
        - robot_state
        - desired_state
        - surface_normal
        - contact_force
        - reading_valid (only with pause_on_missing_reading)
        - push_command (only with push: [active, n_d]; the push's force limit)
        output_ports:
        - actuation
        - limit_force_state
    """

    def __init__(
        self,
        *,
        plant,
        spec: RobotSpec,
        config: ControllerConfig,
        time_step: float,
        pause_on_missing_reading: bool = False,
        push=None,
    ):
        super().__init__()
        self._plant = plant
        self._plant_context = plant.CreateDefaultContext()
        self._spec = spec
        self._config = config
        self._nq = plant.num_positions()
        self._nv = plant.num_velocities()
        self._tip_frame = spec.tip_body.body_frame()
        # Actuation u maps to generalized forces by B; B is a selection matrix.
        self._B = plant.MakeActuationMatrix()
        self._kp = np.asarray(spec.kp, dtype=float)
        self._kd = np.asarray(spec.kd, dtype=float)
        self._kd_matrix = np.diag(self._kd)
        self._plant_damping = (
            None
            if spec.plant_joint_damping is None
            else np.asarray(spec.plant_joint_damping, dtype=float)
        )
        if config.compliance_mode == "cartesian" and not np.all(self._kp > 0.0):
            raise ValueError(
                "compliance_mode 'cartesian' needs a positive stiffness on every "
                f"joint; the robot's kp is {self._kp.tolist()}"
            )
        self._limit = LimitForceConfig(
            force_limit=config.force_limit,
            gain=config.limit_force_gain,
            decay_time=config.limit_force_decay_time,
            proportional_gain=config.limit_force_proportional_gain,
            cap_at_force=config.limit_force_cap_at_force,
        )
        # During a push (push_command active) the law's limit is the push's.
        self._push_limit = (
            None
            if push is None
            else dc.replace(self._limit, force_limit=push.force_limit)
        )
        self._dt = float(time_step)
        self._joint_wall = config.joint_limit_wall_band > 0.0
        if self._joint_wall and self._nq != self._nv:
            raise ValueError("joint_limit_wall_band needs nq == nv")
        self._controlled = np.asarray(spec.controlled, dtype=int)
        self._wall = config.height_wall_stiffness > 0.0 and (
            spec.min_tip_height is not None or spec.max_tip_height is not None
        )

        n = self._nq + self._nv
        self._robot_state = self.DeclareVectorInputPort("robot_state", n)
        self._desired_state = self.DeclareVectorInputPort("desired_state", n)
        self._surface_normal = self.DeclareVectorInputPort("surface_normal", 3)
        self._contact_force = self.DeclareVectorInputPort("contact_force", 3)
        self._reading_valid = (
            self.DeclareVectorInputPort("reading_valid", 1)
            if pause_on_missing_reading
            else None
        )
        self._push_command = (
            None if push is None else self.DeclareVectorInputPort("push_command", 4)
        )
        # Low-pass weight of the force the law reads (1 = the raw reading).
        tau_f = float(config.limit_force_filter_time)
        self._filter = self._dt / (tau_f + self._dt) if tau_f > 0.0 else 1.0
        # limit_force_state: [e, last measured contact normal (3), the force
        # the law read at the last update (3), filtered or raw]
        self._force_state = self.DeclareDiscreteState(
            np.array([0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0])
        )
        # push_state: [pushing, the reference's progress s_ref, the tip where
        # the push began (3)], only with a push.
        self._push = push
        self._push_state = (
            None if push is None else self.DeclareDiscreteState(np.zeros(5))
        )
        self.DeclarePeriodicDiscreteUpdateEvent(self._dt, 0.0, self._update_force)
        self.DeclareVectorOutputPort(
            "actuation",
            self._B.shape[1],
            self._calc_actuation,
            prerequisites_of_calc={
                self._robot_state.ticket(),
                self._desired_state.ticket(),
                self._surface_normal.ticket(),
                self._contact_force.ticket(),
                self.discrete_state_ticket(self._force_state),
            }
            | (
                {self.discrete_state_ticket(self._push_state)}
                if self._push_state is not None
                else set()
            )
            | ({self._reading_valid.ticket()} if self._reading_valid else set())
            | ({self._push_command.ticket()} if self._push_command else set()),
        )
        self.DeclareStateOutputPort("limit_force_state", self._force_state)

    def _missing(self, context) -> bool:
        """Whether this step's reading never came (pause_on_missing_reading)."""
        return self._reading_valid is not None and (
            self._reading_valid.Eval(context)[0] < 0.5
        )

    def _pushing(self, context):
        """The push direction d = -n_d while the push command is on, else
        None (always None without a push)."""
        if self._push_command is None:
            return None
        command = self._push_command.Eval(context)
        return -np.asarray(command[1:4]) if command[0] > 0.5 else None

    def _limit_for(self, d) -> LimitForceConfig:
        """The limit-force law's settings: the push's while it pushes."""
        return self._limit if d is None else self._push_limit

    def _update_force(self, context, discrete_state):
        if self._missing(context):
            return EventStatus.DidNothing()
        s = context.get_discrete_state(self._force_state).get_value()
        f = self._read_force(context, s)
        magnitude = float(np.sqrt(f @ f))  # np.linalg.norm, cheaper at 1 kHz
        normal = f / magnitude if magnitude > 1e-6 else s[1:4]
        d = self._pushing(context)
        e = limit_force_update(s[0], magnitude, self._dt, self._limit_for(d))
        discrete_state.get_mutable_vector(self._force_state).SetFromVector(
            np.concatenate([[e], normal, f])
        )
        if self._push_state is not None:
            self._update_push(context, discrete_state, d)
        return EventStatus.Succeeded()

    def _update_push(self, context, discrete_state, d):
        """Starts the push's reference at the tip, or advances it (d: the
        push direction, None when not pushing)."""
        state = context.get_discrete_state(self._push_state).get_value().copy()
        if d is None:
            state[:] = 0.0
        else:
            q = self._robot_state.Eval(context)[: self._nq]
            x, _ = tip_kinematics(self._plant, self._plant_context, self._tip_frame, q)
            if state[0] < 0.5:
                state[:] = [1.0, 0.0, *x]
            else:
                state[1] = advance_push_reference(
                    state[1],
                    float((x - state[2:5]) @ d),
                    speed=self._push.speed,
                    dt=self._dt,
                    stiffness=self._push.stiffness,
                    limit=self._push.force_limit,
                )
        discrete_state.get_mutable_vector(self._push_state).SetFromVector(state)

    def _push_torque(self, context, d, x, J):
        """The push spring's torque J^T f d along d, or None before the push
        state has started."""
        state = context.get_discrete_state(self._push_state).get_value()
        if state[0] < 0.5:
            return None
        f = push_force(
            state[1],
            float((x - state[2:5]) @ d),
            self._push.stiffness,
            self._push.force_limit,
        )
        return J.T @ (f * d)

    def _read_force(self, context, s):
        """The contact force the law reads: raw, or low-passed from s[4:7]."""
        f = self._contact_force.Eval(context)
        if self._filter >= 1.0:
            return np.asarray(f, dtype=float)
        return s[4:7] + self._filter * (f - s[4:7])

    def _calc_actuation(self, context, output):
        state = self._robot_state.Eval(context)
        desired = self._desired_state.Eval(context)
        q, v = state[: self._nq], state[self._nq :]
        missing = self._missing(context)
        if missing:
            desired = np.concatenate([q, np.zeros(self._nv)])
        plant, ctx = self._plant, self._plant_context
        d = self._pushing(context)
        if self._wall or d is not None:
            x, J = tip_kinematics(plant, ctx, self._tip_frame, q)
        else:
            J = tip_jacobian(plant, ctx, self._tip_frame, q)
        normal = self._surface_normal.Eval(context)
        if self._config.compliance_mode == "cartesian":
            kp_hat = cartesian_compliant_stiffness(
                self._kp, J, normal, self._config.compliance
            )
        else:
            p = contact_compliance_direction(J, normal)
            kp_hat = compliant_stiffness(self._kp, p, self._config.compliance)
        s = context.get_discrete_state(self._force_state).get_value()
        # From the pre-update state: the value _update_force stores at this
        # step, so the proportional term acts without a step's delay.
        f = self._read_force(context, s)
        force = float(np.sqrt(f @ f))
        if missing:
            # Press back with the last force that came (the held reading):
            # quasi-statically the contact force stays what it was.
            u_f = -(J.T @ f)
        else:
            u_f = limit_force_torque(s[0], J, s[1:4], self._limit_for(d), force)
        kd = self._kd
        if self._spec.cartesian_damping is not None:
            kd = self._kd_matrix + self._spec.cartesian_damping * (J.T @ J)
        if self._wall:
            spec = self._spec
            f_wall = height_wall_force(
                float(x[2]),
                float(J[2] @ v),
                z_min=spec.min_tip_height,
                z_max=spec.max_tip_height,
                stiffness=self._config.height_wall_stiffness,
                damping=self._config.height_wall_damping,
                margin=spec.height_limit_margin,
            )
            u_f = u_f + height_wall_torque(f_wall, J)
        if self._joint_wall:
            c, i = self._config, self._controlled
            u_f[i] += joint_limit_wall_torque(
                q[i],
                v[i],
                self._spec.lower,
                self._spec.upper,
                band=c.joint_limit_wall_band,
                stiffness=c.joint_limit_wall_stiffness,
                damping=c.joint_limit_wall_damping,
            )
        if d is not None:
            pushed = self._push_torque(context, d, x, J)
            if pushed is not None:
                u_f = u_f + pushed
        tau = pd_torque(desired[: self._nq], q, desired[self._nq :], v, kp_hat, kd, u_f)
        if self._plant_damping is not None:
            tau += self._plant_damping * v  # the plant applies -D v itself
        if self._spec.controller_gravity_compensation:
            tau -= plant.CalcGravityGeneralizedForces(ctx)
        output.SetFromVector(self._B.T @ tau)
