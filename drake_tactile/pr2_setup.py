"""The PR2 as an exploration robot: spec, gains and its counterbalance.

The model itself and its kinematic helpers live in :mod:`drake_tactile.pr2`;
this module turns them into the :class:`RobotSpec` the systems use, so the
PR2 runs through the same estimator, strategy and controllers as the
cylinder robot.
"""

from __future__ import annotations

import numpy as np
from pydrake.math import RigidTransform, RollPitchYaw

from drake_tactile import pr2
from drake_tactile.robots import PointingSpec, RobotSpec, make_parser

# Joint PD gains of the right arm, shoulder to wrist [N m/rad], [N m s/rad].
# The damping is bounded by the explicit 1 kHz loop: Kd dt / I_eff < 2 on
# the light wrist links.
ARM_KP = np.array([150.0, 150.0, 60.0, 60.0, 20.0, 20.0, 6.0])
ARM_KD = np.array([8.0, 8.0, 2.0, 2.0, 0.5, 0.5, 0.2])
# Isotropic tip damping added as d J^T J [N s/m]: with it the contact push
# presses about equally hard in every direction (the diagonal joint damping
# alone gave 33-160 N s/m depending on the direction).
CARTESIAN_DAMPING = 100.0
# Posture regulariser of the IK (the paper's y_ref = q0) [-].
ARM_POSTURE = 1e-3
# Palm x axis (the ball's approach axis) pointing straight down.
POINTING_WEIGHT = 0.05
JOINT_LIMIT_WEIGHT = 10.0
# Joint-limit band [rad]: the limit task starts pulling this far inside
# (0.25 slowed the greedy run to 2.1 m in 160 s).
JOINT_LIMIT_MARGIN = 0.05
# Tip-height limit task (robot.min_tip_height): weight and band [m].
# Measured on pr2_bowl_greedy (3 m, compliance gamma 1, one run each):
# weight 100 gave 673 points and final U 0.07 against 501 / 0.16 with the
# RobotSpec default 10; a 2 cm band got the ball stuck inside the bowl.
# (At gamma 1 the ball still sank ~3.7 cm through the band at either
# weight; the scenarios' compliance 0.8 is what keeps it up.)
HEIGHT_LIMIT_WEIGHT = 100.0
HEIGHT_LIMIT_MARGIN = 0.01


def add_robot(plant, scenario) -> pr2.Pr2Handles:
    """Adds the PR2 (base welded, torso fixed) to an unfinalized plant."""
    r = scenario.robot
    base = RigidTransform(RollPitchYaw(0.0, 0.0, r.base_yaw), r.base_position)
    return pr2.add_pr2(
        plant, make_parser(plant), base_pose=base, torso_height=r.torso_height
    )


def robot_spec(plant, scenario, handles: pr2.Pr2Handles) -> RobotSpec:
    """The PR2's spec; the initial arm posture puts the ball at the start."""
    context = plant.CreateDefaultContext()
    q_arm = pr2.solve_arm_ik_for_ball(
        plant,
        context,
        np.asarray(scenario.robot.initial_tip_position, dtype=float),
        pointing_down=True,
        handles=handles,
    )
    handles.set_arm_positions(plant, context, q_arm)
    q0 = plant.GetPositions(context)
    controlled = handles.arm_position_indices()
    nv = plant.num_velocities()
    kp = np.zeros(nv)
    kd = np.zeros(nv)
    kp[handles.arm_velocity_indices()] = ARM_KP
    kd[handles.arm_velocity_indices()] = ARM_KD
    lower, upper = handles.arm_position_limits()
    return RobotSpec(
        name="pr2",
        model_instance=handles.model_instance,
        tip_body=handles.ball_body,
        tip_radius=handles.ball_radius,
        controlled=np.asarray(controlled),
        q_nominal=q0,
        kp=kp,
        kd=kd,
        posture_stiffness=np.full(len(controlled), ARM_POSTURE),
        posture_damping=np.full(len(controlled), ARM_POSTURE),
        lower=np.asarray(lower, float),
        upper=np.asarray(upper, float),
        controller_gravity_compensation=False,
        pointing=PointingSpec(
            frame=handles.palm_frame,
            tool_axis=np.array([1.0, 0.0, 0.0]),
            target_axis=np.array([0.0, 0.0, -1.0]),
            weight=POINTING_WEIGHT,
            damping=POINTING_WEIGHT,
        ),
        joint_limit_weight=JOINT_LIMIT_WEIGHT,
        joint_limit_margin=JOINT_LIMIT_MARGIN,
        min_tip_height=scenario.robot.min_tip_height,
        max_tip_height=scenario.robot.max_tip_height,
        height_limit_weight=HEIGHT_LIMIT_WEIGHT,
        height_limit_margin=HEIGHT_LIMIT_MARGIN,
        cartesian_damping=CARTESIAN_DAMPING,
    )


def add_counterbalance(builder, plant, spec: RobotSpec):
    """The PR2 arm's spring counterbalance, fed to applied generalized force."""
    handles = pr2.find_pr2_handles(plant)
    counterbalance = builder.AddNamedSystem(
        "counterbalance", pr2.Pr2Counterbalance(plant=plant, handles=handles)
    )
    builder.Connect(plant.get_state_output_port(), counterbalance.GetInputPort("state"))
    builder.Connect(
        counterbalance.GetOutputPort("generalized_force"),
        plant.get_applied_generalized_force_input_port(),
    )
    return counterbalance
