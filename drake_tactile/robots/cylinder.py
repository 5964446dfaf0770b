"""The paper's 6-DoF simulation robot (section VII-A): a sphere-tipped tool
on x, y, z, roll, pitch and yaw joints (``models/cylinder_robot/``)."""

from __future__ import annotations

import numpy as np

from drake_tactile.robots.common import PointingSpec, Robot, RobotSpec, make_parser

CYLINDER_URL = "package://drake_tactile/cylinder_robot/cylinder_robot.sdf"
CYLINDER_TIP_RADIUS = 0.02
JOINTS = ("x_joint", "y_joint", "z_joint", "roll_joint", "pitch_joint", "yaw_joint")
#: The joints ``controller.implicit_damping_joints: wrist`` damps in the plant.
WRIST_JOINTS = JOINTS[3:]


def _joint_damping(scenario) -> np.ndarray:
    c = scenario.controller
    return np.array([c.kd_translation] * 3 + [c.kd_rotation] * 3)


def add_to_plant(plant, scenario) -> dict:
    """Adds the cylinder robot to an unfinalized plant; returns its handles.

    With ``controller.implicit_joint_damping`` the joints' viscous damping
    is the controller's Kd (the model file's is zero), which the discrete
    plant integrates implicitly: every joint's, or with
    ``implicit_damping_joints: wrist`` the roll, pitch and yaw joints' only.
    """
    parser = make_parser(plant)
    (instance,) = parser.AddModelsFromUrl(CYLINDER_URL)
    c = scenario.controller
    if c.implicit_joint_damping:
        damped = WRIST_JOINTS if c.implicit_damping_joints == "wrist" else JOINTS
        for name, damping in zip(JOINTS, _joint_damping(scenario), strict=True):
            if name in damped:
                plant.GetJointByName(name, instance).set_default_damping(float(damping))
    return {"model_instance": instance}


def make_spec(plant, scenario, handles) -> RobotSpec:
    """The cylinder robot's spec; call after ``plant.Finalize()``."""
    c = scenario.controller
    instance = handles["model_instance"]
    tip = plant.GetBodyByName("tip", instance)
    q0 = np.zeros(plant.num_positions())
    start = np.asarray(scenario.robot.initial_tip_position, dtype=float)
    if scenario.start_jitter > 0:
        rng = np.random.default_rng(scenario.seed)
        start = start + rng.normal(0.0, scenario.start_jitter, 3)
    joints = [plant.GetJointByName(n, instance) for n in JOINTS]
    for joint, value in zip(joints, [*start, 0.0, 0.0, 0.0], strict=True):
        q0[joint.position_start()] = value
    controlled = np.array([j.position_start() for j in joints])
    # Over all of the plant's velocities: a free object's come after the
    # robot's six, with no gain.
    velocities = [j.velocity_start() for j in joints]
    kp = np.zeros(plant.num_velocities())
    kp[velocities] = [c.kp_translation] * 3 + [c.kp_rotation] * 3
    kd = np.zeros(plant.num_velocities())
    kd[velocities] = _joint_damping(scenario)
    plant_damping = None
    if c.implicit_joint_damping:
        # What add_to_plant gave the joints: the plant applies -Kd qdot, the
        # controller keeps Kd qdot*.
        plant_damping = np.zeros(plant.num_velocities())
        for joint in joints:
            plant_damping[joint.velocity_start()] = joint.default_damping()
    posture = np.array([c.posture_weight] * 3 + [c.posture_rotation_weight] * 3)
    return RobotSpec(
        name="cylinder",
        model_instance=instance,
        tip_body=tip,
        tip_radius=CYLINDER_TIP_RADIUS,
        controlled=controlled,
        q_nominal=q0,
        kp=kp,
        kd=kd,
        posture_stiffness=posture,
        posture_damping=posture,
        plant_joint_damping=plant_damping,
        lower=np.full(6, -np.inf),
        upper=np.full(6, np.inf),
        controller_gravity_compensation=True,
        pointing=PointingSpec(
            frame=plant.GetFrameByName("tool", instance),
            tool_axis=np.array([0.0, 0.0, 1.0]),
            target_axis=-np.asarray(scenario.robot.approach_direction, float),
            weight=0.05,
            damping=0.05,
            follow_normal=True,
        ),
        min_tip_height=scenario.robot.min_tip_height,
        max_tip_height=scenario.robot.max_tip_height,
    )


ROBOT = Robot(
    kind="cylinder",
    add_to_plant=add_to_plant,
    make_spec=make_spec,
    probe_radius=lambda scenario: CYLINDER_TIP_RADIUS,
)
