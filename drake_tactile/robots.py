"""Robots: model loading, the touch-sensor frame, gains and task settings.

A :class:`RobotSpec` is everything the controllers need to know about a
robot, so the systems stay robot-agnostic: the PR2 and the paper's cylinder
robot run through the same estimator, strategy and controllers.
"""

from __future__ import annotations

import dataclasses as dc
from pathlib import Path

import numpy as np
from pydrake.multibody.parsing import Parser
from pydrake.multibody.tree import JacobianWrtVariable

MODELS_DIR = Path(__file__).resolve().parent.parent / "models"
CYLINDER_URL = "package://drake_tactile/cylinder_robot/cylinder_robot.sdf"
CYLINDER_TIP_RADIUS = 0.02


_ORIGIN = np.zeros(3)


def tip_kinematics(plant, context, frame, q) -> tuple[np.ndarray, np.ndarray]:
    """Sets q in ``context``; returns the frame origin (3,) and J_pos (3, nv).

    The translational Jacobian is with respect to v (= qdot for the robots
    here), expressed in world: the ``J_pos`` of eqs. (11)-(23).
    """
    J = tip_jacobian(plant, context, frame, q)
    world = plant.world_frame()
    x = plant.CalcPointsPositions(context, frame, _ORIGIN, world).reshape(3)
    return x, J


def tip_jacobian(plant, context, frame, q) -> np.ndarray:
    """Sets q in ``context``; returns J_pos (3, nv) of ``tip_kinematics``
    alone (the 1 kHz PD needs no position)."""
    plant.SetPositions(context, q)
    world = plant.world_frame()
    return plant.CalcJacobianTranslationalVelocity(
        context, JacobianWrtVariable.kV, frame, _ORIGIN, world, world
    )


def make_parser(plant) -> Parser:
    """A Parser that knows the ``drake_tactile`` package (models ship in-repo)."""
    parser = Parser(plant)
    parser.package_map().AddPackageXml(str(MODELS_DIR / "package.xml"))
    return parser


@dc.dataclass
class PointingSpec:
    """Orientation task: keep `tool_axis` of `frame` along `target_axis` (world)."""

    frame: object
    tool_axis: np.ndarray
    target_axis: np.ndarray
    weight: float = 1.0
    damping: float = 1.0
    # When set, the target axis follows the outward GP normal instead.
    follow_normal: bool = False


@dc.dataclass
class RobotSpec:
    """What the controllers need to know about one robot in a finalized plant."""

    name: str
    model_instance: object
    tip_body: object
    tip_radius: float
    # Generalized positions the IK moves (indices into q); the rest are held.
    controlled: np.ndarray
    # Initial / nominal configuration of the whole plant (nq,).
    q_nominal: np.ndarray
    # Joint PD gains over all velocities (nv,).
    kp: np.ndarray
    kd: np.ndarray
    # Posture-task weights over the controlled joints.
    posture_stiffness: np.ndarray
    posture_damping: np.ndarray
    # Joint limits over the controlled joints (inf for none).
    lower: np.ndarray
    upper: np.ndarray
    # Whether the joint controller adds gravity compensation (otherwise a
    # counterbalance system feeds the applied generalized force input).
    controller_gravity_compensation: bool = True
    pointing: PointingSpec | None = None
    joint_limit_weight: float = 0.0
    joint_limit_margin: float = 0.05
    # Isotropic task-space damping at the tip [N s/m], mapped to the joints as
    # J^T d J and added to the diagonal kd; None = kd alone (see controller.md).
    cartesian_damping: float | None = None
    # Workspace limit task on the tip height (None = off), margin [m], weight.
    min_tip_height: float | None = None
    max_tip_height: float | None = None
    height_limit_margin: float = 0.01
    height_limit_weight: float = 10.0


def add_cylinder_robot(plant, scenario) -> dict:
    """Adds the paper's 6-DoF cylinder robot; returns what finalize needs."""
    parser = make_parser(plant)
    (instance,) = parser.AddModelsFromUrl(CYLINDER_URL)
    return {"model_instance": instance}


def cylinder_robot_spec(plant, scenario, handles) -> RobotSpec:
    """The cylinder robot's spec; call after ``plant.Finalize()``."""
    c = scenario.controller
    instance = handles["model_instance"]
    tip = plant.GetBodyByName("tip", instance)
    q0 = np.zeros(plant.num_positions())
    start = np.asarray(scenario.robot.initial_tip_position, dtype=float)
    if scenario.start_jitter > 0:
        rng = np.random.default_rng(scenario.seed)
        start = start + rng.normal(0.0, scenario.start_jitter, 3)
    names = ["x_joint", "y_joint", "z_joint", "roll_joint", "pitch_joint", "yaw_joint"]
    joints = [plant.GetJointByName(n, instance) for n in names]
    for joint, value in zip(joints, [*start, 0.0, 0.0, 0.0], strict=True):
        q0[joint.position_start()] = value
    controlled = np.array([j.position_start() for j in joints])
    kp = np.array([c.kp_translation] * 3 + [c.kp_rotation] * 3)
    kd = np.array([c.kd_translation] * 3 + [c.kd_rotation] * 3)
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
