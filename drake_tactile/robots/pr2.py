"""The simplified PR2 of the paper's real-robot experiment (section VII-B).

Loads ``models/pr2/pr2.sdf`` (our own model, numbers from the PR2 robot
description; see ``docs/pr2_model.md``) into a MultibodyPlant and provides
the few robot-specific pieces the rest of the project needs:

- :func:`add_pr2`: parse, weld the base (or add a planar x/y/theta base),
  weld the torso at a height and the head and left arm at fixed poses, and
  return :class:`Pr2Handles` (right-arm joints, ball, tool frame, ...).
- :func:`counterbalance_torque` / :class:`Pr2Counterbalance`: the PR2's
  passive spring counterbalance, idealised as exact gravity compensation of
  the arm joints, for the plant's *applied generalized force* input (it
  bypasses the actuator effort limits, as a spring would).
- :func:`solve_arm_ik_for_ball`: a right-arm configuration that puts the
  ball centre at a point with the palm x axis pointing down.
- :data:`ROBOT`: the PR2 as an exploration robot (``robot.kind: pr2``):
  :func:`add_to_plant`, :func:`make_spec` (gains, tasks, the start posture)
  and :func:`add_systems` (the counterbalance), so it runs through the same
  estimator, strategy and controllers as the cylinder robot.

The probe ball replaces the right gripper: its centre is on the palm x axis
0.15 m beyond ``r_wrist_roll_joint`` and it is the only geometry of the
model with a proximity (collision) role; it is compliant hydroelastic.
"""

from __future__ import annotations

import dataclasses as dc
import math
import re
from pathlib import Path

import numpy as np
from pydrake.common.eigen_geometry import AngleAxis
from pydrake.geometry import GeometryId, SceneGraph
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix
from pydrake.multibody.inverse_kinematics import InverseKinematics
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import (
    FixedOffsetFrame,
    Frame,
    Joint,
    JointActuator,
    ModelInstanceIndex,
    PrismaticJoint,
    RevoluteJoint,
    RigidBody,
    SpatialInertia,
    UnitInertia,
    WeldJoint,
)
from pydrake.solvers import Solve
from pydrake.systems.controllers import InverseDynamics
from pydrake.systems.framework import Context, Diagram, DiagramBuilder
from pydrake.systems.primitives import MatrixGain

from drake_tactile.robots.common import (
    MODELS_DIR,
    PACKAGE_XML,
    PointingSpec,
    Robot,
    RobotSpec,
    add_probe_sphere,
    make_parser,
)

# --- files -----------------------------------------------------------------

#: The model file on disk (``PACKAGE_XML`` registers its package).
PR2_SDF_PATH = MODELS_DIR / "pr2" / "pr2.sdf"
#: The model's package URL (the parser needs ``PACKAGE_XML`` registered).
PR2_SDF_URL = "package://drake_tactile/pr2/pr2.sdf"
#: Name of the model instance created by :func:`add_pr2`.
MODEL_NAME = "pr2"

# --- names -----------------------------------------------------------------

#: The seven right-arm joints, base to wrist (the controlled chain).
RIGHT_ARM_JOINTS = (
    "r_shoulder_pan_joint",
    "r_shoulder_lift_joint",
    "r_upper_arm_roll_joint",
    "r_elbow_flex_joint",
    "r_forearm_roll_joint",
    "r_wrist_flex_joint",
    "r_wrist_roll_joint",
)
#: The left arm's joints (mirror of the right arm), base to wrist.
LEFT_ARM_JOINTS = tuple("l" + name[1:] for name in RIGHT_ARM_JOINTS)
HEAD_JOINTS = ("head_pan_joint", "head_tilt_joint")
TORSO_JOINT = "torso_lift_joint"
#: Joints of the planar base added by ``add_pr2(..., planar_base=True)``.
BASE_JOINTS = ("base_x_joint", "base_y_joint", "base_theta_joint")

BASE_FRAME = "base_footprint"
PALM_BODY = "r_gripper_palm_link"
TOOL_FRAME = "r_gripper_tool_frame"
BALL_BODY = "r_ball_link"
#: Touch-sensor frame at the ball centre (attached to ``BALL_BODY``).
BALL_FRAME = "ball"
#: The weld between palm and ball (its reaction force is a wrist F/T reading).
BALL_JOINT = "r_ball_joint"

# The (model, notes) whose notes this process has printed.
_REPORTED: set = set()

# --- numbers ---------------------------------------------------------------

#: Ball centre beyond ``r_wrist_roll_joint`` along the palm x axis [m].
BALL_OFFSET = 0.15
#: Ball radius written in the SDFormat file [m].
DEFAULT_BALL_RADIUS = 0.03
#: Torso lift range of the model [m].
TORSO_LIMITS = (0.0, 0.31)
#: The paper's exploration torso height (docs/pr2_model.md) [m].
EXPLORATION_TORSO_HEIGHT = 0.10

#: The bowl placement that fits the paper's z_limit = 0.56 m, in
#: base_footprint coordinates with the torso at 0.10 m [m].
TABLE_TOP_Z = 0.52
BOWL_RIM_Z = 0.61
BOWL_CENTER_XY = (0.55, -0.19)

#: The PR2 "tucked" left arm (pr2_tuck_arms), in LEFT_ARM_JOINTS order [rad].
LEFT_ARM_TUCKED = (
    0.06024,
    1.248526,
    1.78907,
    -1.683386,
    -1.7343417,
    -0.0962141,
    -0.0864407,
)
#: A right-arm posture with the ball centre 10 cm above the bowl rim over the
#: bowl centre, (0.55, -0.19, 0.71), palm pointing down, torso at 0.10 m
#: (from :func:`solve_arm_ik_for_ball`), in RIGHT_ARM_JOINTS order [rad].
RIGHT_ARM_OVER_BOWL = (-0.5297, -0.1921, -1.9209, -1.5525, -1.356, -1.2308, 0.0)

_HEAD_DEFAULT = (0.0, 0.0)


@dc.dataclass(frozen=True)
class Pr2Handles:
    """What :func:`add_pr2` added to the plant.

    Index helpers (``arm_*_indices``) need a finalized plant. The joint
    objects belong to the plant: never keep a ``Pr2Handles`` in a system's
    abstract state (deep copies would clone the plant).
    """

    model_instance: ModelInstanceIndex
    #: The seven right-arm joints in RIGHT_ARM_JOINTS order.
    arm_joints: tuple[Joint, ...]
    #: Their actuators, same order; ``effort_limit()`` holds the limits.
    arm_actuators: tuple[JointActuator, ...]
    #: The probe ball and its centre frame (``BALL_FRAME``).
    ball_body: RigidBody
    ball_frame: Frame
    ball_radius: float
    #: The ball's collision geometry, or None if the plant has no SceneGraph.
    ball_geometry: GeometryId | None
    #: ``r_gripper_tool_frame``, (0.18, 0, 0) in the palm frame.
    tool_frame: Frame
    #: Body frame of ``r_gripper_palm_link``; its x axis is the ball's approach.
    palm_frame: Frame
    #: ``base_footprint``.
    base_frame: Frame
    torso_height: float
    #: The planar base joints (x, y, theta), empty when the base is welded.
    base_joints: tuple[Joint, ...]
    #: Torso, head and left-arm joints left movable (``weld_fixed_joints=False``);
    #: the caller must hold them. Empty by default.
    held_joints: tuple[Joint, ...]
    #: Joints whose gravity load the counterbalance cancels: the right arm,
    #: plus the left arm when it is left movable.
    counterbalanced_joints: tuple[Joint, ...]

    def arm_position_indices(self) -> np.ndarray:
        """Indices (7,) of the right-arm joints in the plant's q."""
        return np.array([j.position_start() for j in self.arm_joints])

    def arm_velocity_indices(self) -> np.ndarray:
        """Indices (7,) of the right-arm joints in the plant's v."""
        return np.array([j.velocity_start() for j in self.arm_joints])

    def arm_actuation_indices(self) -> np.ndarray:
        """Indices (7,) of the right-arm actuators in the plant's full u."""
        return np.array([a.input_start() for a in self.arm_actuators])

    def arm_position_limits(self) -> tuple[np.ndarray, np.ndarray]:
        """Lower and upper position limits (7,), (7,) [rad]; +-inf if none."""
        lower = np.array([j.position_lower_limits()[0] for j in self.arm_joints])
        upper = np.array([j.position_upper_limits()[0] for j in self.arm_joints])
        return lower, upper

    def arm_velocity_limits(self) -> np.ndarray:
        """Symmetric velocity limits (7,) [rad/s]."""
        return np.array([j.velocity_upper_limits()[0] for j in self.arm_joints])

    def arm_effort_limits(self) -> np.ndarray:
        """Actuator effort limits (7,) [N m]."""
        return np.array([a.effort_limit() for a in self.arm_actuators])

    def get_arm_positions(self, plant: MultibodyPlant, context: Context) -> np.ndarray:
        """Right-arm joint positions (7,) from a plant context."""
        return plant.GetPositions(context)[self.arm_position_indices()]

    def set_arm_positions(self, plant: MultibodyPlant, context: Context, q_arm) -> None:
        """Writes right-arm joint positions (7,) into a plant context."""
        q = plant.GetPositions(context).copy()
        q[self.arm_position_indices()] = np.asarray(q_arm, dtype=float)
        plant.SetPositions(context, q)


def add_pr2(
    plant: MultibodyPlant,
    parser: Parser,
    *,
    base_pose: RigidTransform | None = None,
    planar_base: bool = False,
    torso_height: float = EXPLORATION_TORSO_HEIGHT,
    ball_radius: float = DEFAULT_BALL_RADIUS,
    right_arm_positions=RIGHT_ARM_OVER_BOWL,
    left_arm_positions=LEFT_ARM_TUCKED,
    head_positions=_HEAD_DEFAULT,
    weld_fixed_joints: bool = True,
    model_path=None,
    cache_dir=None,
) -> Pr2Handles:
    """Adds the PR2 to an unfinalized plant and returns its handles.

    Args:
        plant: the (unfinalized) plant; register it with a SceneGraph first
            if the ball should collide.
        parser: a Parser for ``plant``; ``PACKAGE_XML`` is registered in its
            package map if it is not already.
        base_pose: pose of ``base_footprint`` in world (default identity).
            With ``planar_base`` only its translation and yaw are used.
        planar_base: False welds the base at ``base_pose``; True adds the
            PR2's planar base, prismatic x, prismatic y, revolute theta
            (``BASE_JOINTS``, actuated, no limits) starting at ``base_pose``.
        torso_height: torso lift position [m], within ``TORSO_LIMITS``.
        ball_radius: probe ball radius [m]; its centre stays 0.15 m beyond
            the wrist roll joint.
        right_arm_positions: default right-arm positions (7,) [rad].
        left_arm_positions: left-arm positions (7,) [rad] (default tucked).
        head_positions: head pan and tilt (2,) [rad].
        weld_fixed_joints: True (default) replaces the torso, head and
            left-arm joints (and their actuators) by welds with the same
            names at the given positions, so the only degrees of freedom are
            the seven right-arm joints (plus the base with ``planar_base``)
            and the model's actuation vector is exactly the right arm.
            False keeps them as actuated joints with those default
            positions; the caller must hold them (``Pr2Handles.held_joints``).
        model_path: None loads our model (``models/pr2/pr2.sdf``); the path
            of the PR2's own ``pr2.urdf`` loads that instead, prepared by
            :func:`~drake_tactile.robots.description.prepare_description`
            (its visual meshes converted into ``cache_dir``), with the ball
            of our model welded to its palm (:func:`_add_ball`) and an
            actuator per right-arm joint with the file's effort limit.

    Returns:
        The handles; ``plant`` is not finalized.
    """
    if plant.is_finalized():
        raise ValueError("add_pr2 needs an unfinalized plant")
    if not TORSO_LIMITS[0] <= torso_height <= TORSO_LIMITS[1]:
        raise ValueError(f"torso_height {torso_height} outside {TORSO_LIMITS}")
    if ball_radius <= 0.0:
        raise ValueError("ball_radius must be positive")
    base_pose = RigidTransform() if base_pose is None else base_pose

    package_map = parser.package_map()
    if not package_map.Contains("drake_tactile"):
        package_map.AddPackageXml(str(PACKAGE_XML))
    if model_path is not None:
        if not weld_fixed_joints:
            raise ValueError("a PR2 from pr2.urdf needs weld_fixed_joints=True")
        instance = _add_pr2_description(
            plant, parser, model_path, cache_dir, ball_radius
        )
    elif math.isclose(ball_radius, DEFAULT_BALL_RADIUS, rel_tol=0.0, abs_tol=1e-12):
        (instance,) = parser.AddModels(url=PR2_SDF_URL)
    else:
        text = _sdf_with_ball_radius(PR2_SDF_PATH.read_text(), ball_radius)
        (instance,) = parser.AddModelsFromString(text, "sdf")

    base_frame = plant.GetFrameByName(BASE_FRAME, instance)
    base_joints: tuple[Joint, ...] = ()
    if planar_base:
        base_joints = _add_planar_base(plant, instance, base_frame, base_pose)
    else:
        plant.WeldFrames(plant.world_frame(), base_frame, base_pose)

    fixed = [(TORSO_JOINT, torso_height)]
    fixed += list(zip(HEAD_JOINTS, _check_len(head_positions, 2, "head"), strict=True))
    fixed += list(
        zip(LEFT_ARM_JOINTS, _check_len(left_arm_positions, 7, "left arm"), strict=True)
    )
    held: list[Joint] = []
    for name, value in fixed:
        joint = plant.GetJointByName(name, instance)
        if weld_fixed_joints:
            _replace_by_weld(plant, joint, value)
        else:
            _set_default(joint, value)
            held.append(joint)

    arm_joints = tuple(plant.GetJointByName(n, instance) for n in RIGHT_ARM_JOINTS)
    for joint, value in zip(
        arm_joints, _check_len(right_arm_positions, 7, "right arm"), strict=True
    ):
        _set_default(joint, value)
    arm_actuators = tuple(_actuator_of(plant, j) for j in arm_joints)
    counterbalanced = arm_joints
    if not weld_fixed_joints:
        counterbalanced += tuple(
            plant.GetJointByName(n, instance) for n in LEFT_ARM_JOINTS
        )

    ball_body = plant.GetBodyByName(BALL_BODY, instance)
    ball_geometry = None
    if plant.geometry_source_is_registered():
        ids = plant.GetCollisionGeometriesForBody(ball_body)
        ball_geometry = ids[0] if ids else None
    return Pr2Handles(
        model_instance=instance,
        arm_joints=arm_joints,
        arm_actuators=arm_actuators,
        ball_body=ball_body,
        ball_frame=plant.GetFrameByName(BALL_FRAME, instance),
        ball_radius=float(ball_radius),
        ball_geometry=ball_geometry,
        tool_frame=plant.GetFrameByName(TOOL_FRAME, instance),
        palm_frame=plant.GetBodyByName(PALM_BODY, instance).body_frame(),
        base_frame=base_frame,
        torso_height=float(torso_height),
        base_joints=base_joints,
        held_joints=tuple(held),
        counterbalanced_joints=counterbalanced,
    )


def find_pr2_handles(
    plant: MultibodyPlant, scene_graph: SceneGraph | None = None
) -> Pr2Handles:
    """Rebuilds the handles of the PR2 added by :func:`add_pr2` to ``plant``.

    For callers that only have the plant. ``ball_radius`` is read from the
    ball's collision sphere when ``scene_graph`` is given and is
    ``DEFAULT_BALL_RADIUS`` otherwise; ``torso_height`` is read from the
    torso weld (``nan`` when the torso joint is movable).
    """
    instance = plant.GetModelInstanceByName(MODEL_NAME)
    arm_joints = tuple(plant.GetJointByName(n, instance) for n in RIGHT_ARM_JOINTS)
    movable = {
        n: plant.GetJointByName(n, instance)
        for n in (TORSO_JOINT, *HEAD_JOINTS, *LEFT_ARM_JOINTS)
        if plant.GetJointByName(n, instance).num_velocities() > 0
    }
    torso = plant.GetJointByName(TORSO_JOINT, instance)
    torso_height = (
        float(torso.X_FM().translation()[2])
        if isinstance(torso, WeldJoint)
        else float("nan")
    )
    base_joints = tuple(
        plant.GetJointByName(n, instance)
        for n in BASE_JOINTS
        if plant.HasJointNamed(n, instance)
    )
    ball_body = plant.GetBodyByName(BALL_BODY, instance)
    ball_geometry = None
    if plant.geometry_source_is_registered():
        ids = plant.GetCollisionGeometriesForBody(ball_body)
        ball_geometry = ids[0] if ids else None
    left = tuple(movable[n] for n in LEFT_ARM_JOINTS if n in movable)
    return Pr2Handles(
        model_instance=instance,
        arm_joints=arm_joints,
        arm_actuators=tuple(_actuator_of(plant, j) for j in arm_joints),
        ball_body=ball_body,
        ball_frame=plant.GetFrameByName(BALL_FRAME, instance),
        ball_radius=_ball_radius_from_scene_graph(scene_graph, ball_geometry),
        ball_geometry=ball_geometry,
        tool_frame=plant.GetFrameByName(TOOL_FRAME, instance),
        palm_frame=plant.GetBodyByName(PALM_BODY, instance).body_frame(),
        base_frame=plant.GetFrameByName(BASE_FRAME, instance),
        torso_height=torso_height,
        base_joints=base_joints,
        held_joints=tuple(movable.values()),
        counterbalanced_joints=arm_joints + left,
    )


# --- counterbalance --------------------------------------------------------


def counterbalance_torque(
    plant: MultibodyPlant,
    context: Context,
    handles: Pr2Handles | None = None,
    *,
    fraction: float = 1.0,
) -> np.ndarray:
    """The arm counterbalance as a generalized force (nv,) [N m].

    ``tau = -fraction * tau_g(q)`` on the velocity entries of
    ``handles.counterbalanced_joints`` (the right arm, and the left arm when
    it is movable) and zero elsewhere, where ``tau_g`` is
    ``plant.CalcGravityGeneralizedForces(context)``. With ``fraction = 1``
    this idealises the PR2's passive spring counterbalance as cancelling
    gravity on the arm exactly (the real spring cancels most of it). Feed it
    to ``plant.get_applied_generalized_force_input_port()``, not to the
    actuation input, so the actuator effort limits do not clamp it.

    Args:
        plant: a finalized plant holding the PR2.
        context: the plant's context (positions are read).
        handles: from :func:`add_pr2`; found by name when None.
        fraction: share of the arm's gravity load cancelled [-].
    """
    if handles is None:
        handles = find_pr2_handles(plant)
    indices = _velocity_indices(handles.counterbalanced_joints)
    tau_g = plant.CalcGravityGeneralizedForces(context)
    tau = np.zeros(plant.num_velocities())
    tau[indices] = -fraction * tau_g[indices]
    return tau


def static_arm_torque(
    plant: MultibodyPlant, context: Context, handles: Pr2Handles | None = None
) -> np.ndarray:
    """Joint torques (7,) that hold the right arm still against gravity
    without a counterbalance, ``-tau_g`` on the right-arm joints [N m]."""
    if handles is None:
        handles = find_pr2_handles(plant)
    tau_g = plant.CalcGravityGeneralizedForces(context)
    return -tau_g[handles.arm_velocity_indices()]


class Pr2Counterbalance(Diagram):
    """The PR2 arm counterbalance, :func:`counterbalance_torque` as a system.

    ``state`` is the plant's full state (``plant.get_state_output_port()``);
    ``generalized_force`` (nv,) goes to the plant's
    ``get_applied_generalized_force_input_port()`` (through an Adder if other
    applied forces share that port).

    It is assembled from Drake's C++ systems, so nothing of it runs in
    Python at the plant's 1 kHz: ``InverseDynamics`` in gravity-compensation
    mode gives ``-tau_g(q)`` on every joint, and a ``MatrixGain`` keeps
    ``fraction`` of the counterbalanced joints' entries (left out when that
    is every joint at fraction 1, as for the welded-base PR2 here). Like
    :func:`counterbalance_torque` it uses the plant's default parameters,
    so parameter changes made in the diagram's context (e.g. masses) are
    not seen.

    .. pydrake_system::

        name: Pr2Counterbalance
        input_ports:
        - state
        output_ports:
        - generalized_force
    """

    def __init__(
        self,
        *,
        plant: MultibodyPlant,
        handles: Pr2Handles | None = None,
        fraction: float = 1.0,
    ):
        super().__init__()
        if not plant.is_finalized():
            raise ValueError("Pr2Counterbalance needs a finalized plant")
        handles = find_pr2_handles(plant) if handles is None else handles
        nv = plant.num_velocities()
        selection = np.zeros((nv, nv))
        indices = _velocity_indices(handles.counterbalanced_joints)
        selection[indices, indices] = float(fraction)
        builder = DiagramBuilder()
        gravity = builder.AddNamedSystem(
            "gravity_compensation",
            InverseDynamics(
                plant, InverseDynamics.InverseDynamicsMode.kGravityCompensation
            ),
        )
        builder.ExportInput(gravity.get_input_port_estimated_state(), "state")
        output = gravity.get_output_port_generalized_force()
        if not np.array_equal(selection, np.eye(nv)):
            gain = builder.AddNamedSystem("selection", MatrixGain(selection))
            builder.Connect(output, gain.get_input_port())
            output = gain.get_output_port()
        builder.ExportOutput(output, "generalized_force")
        builder.BuildInto(self)


# --- inverse kinematics ----------------------------------------------------


def solve_arm_ik_for_ball(
    plant: MultibodyPlant,
    context: Context,
    target_position,
    pointing_down: bool = True,
    *,
    handles: Pr2Handles | None = None,
    max_tilt: float = math.radians(30.0),
    position_tolerance: float = 1e-4,
    joint_limit_margin: float = 0.05,
    seeds=None,
) -> np.ndarray:
    """Right-arm positions (7,) that put the ball centre at a point.

    Solves a nonlinear program with
    ``pydrake.multibody.inverse_kinematics.InverseKinematics``: the ball
    centre within ``position_tolerance`` of ``target_position`` (3,) in
    world; with ``pointing_down`` the palm x axis within ``max_tilt`` of
    world -z, and a cost ``1 - cos(tilt)`` preferring straight down; joint
    limits shrunk by ``joint_limit_margin``; a small cost pulling toward the
    seed. All other plant positions stay at their values in ``context``,
    which is not modified. Several seeds are tried (default: the current
    arm positions, ``RIGHT_ARM_OVER_BOWL`` and a few others); the feasible
    solution with the lowest cost wins.

    Raises:
        RuntimeError: if no seed gives a feasible solution.
    """
    if handles is None:
        handles = find_pr2_handles(plant)
    target = np.asarray(target_position, dtype=float).reshape(3)
    ik_context = context.Clone()
    q_now = plant.GetPositions(ik_context)
    arm = handles.arm_position_indices()
    if seeds is None:
        seeds = [
            q_now[arm],
            np.array(RIGHT_ARM_OVER_BOWL),
            np.array([-0.5, 0.3, -0.5, -1.8, 0.5, -1.0, 0.0]),
            np.array([0.0, 0.9, 0.0, -0.8, 0.0, -1.3, 0.0]),
            np.array([-1.0, 0.2, -1.2, -1.5, 1.2, -1.0, 0.0]),
        ]
    lower, upper = handles.arm_position_limits()
    lower = np.where(np.isfinite(lower), lower + joint_limit_margin, -2.0 * np.pi)
    upper = np.where(np.isfinite(upper), upper - joint_limit_margin, 2.0 * np.pi)
    others = np.setdiff1d(np.arange(plant.num_positions()), arm)

    best = None
    for seed in seeds:
        seed_arm = np.clip(np.asarray(seed, dtype=float), lower, upper)
        ik = InverseKinematics(plant, ik_context, with_joint_limits=False)
        q = ik.q()
        prog = ik.get_mutable_prog()
        prog.AddBoundingBoxConstraint(lower, upper, q[arm])
        if len(others):
            prog.AddBoundingBoxConstraint(q_now[others], q_now[others], q[others])
        ik.AddPositionConstraint(
            frameB=handles.ball_frame,
            p_BQ=np.zeros(3),
            frameA=plant.world_frame(),
            p_AQ_lower=target - position_tolerance,
            p_AQ_upper=target + position_tolerance,
        )
        if pointing_down:
            ik.AddAngleBetweenVectorsConstraint(
                frameA=plant.world_frame(),
                na_A=np.array([0.0, 0.0, -1.0]),
                frameB=handles.palm_frame,
                nb_B=np.array([1.0, 0.0, 0.0]),
                angle_lower=0.0,
                angle_upper=max_tilt,
            )
            ik.AddAngleBetweenVectorsCost(
                frameA=plant.world_frame(),
                na_A=np.array([0.0, 0.0, -1.0]),
                frameB=handles.palm_frame,
                nb_B=np.array([1.0, 0.0, 0.0]),
                c=1.0,
            )
        prog.AddQuadraticErrorCost(1e-3 * np.eye(len(arm)), seed_arm, q[arm])
        guess = q_now.copy()
        guess[arm] = seed_arm
        result = Solve(prog, guess)
        if not result.is_success():
            continue
        cost = result.get_optimal_cost()
        if best is None or cost < best[0]:
            best = (cost, result.GetSolution(q)[arm])
    if best is None:
        raise RuntimeError(
            f"no right-arm configuration puts the ball at {target}"
            + (" pointing down" if pointing_down else "")
        )
    return best[1]


# --- the PR2 as an exploration robot --------------------------------------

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


def add_to_plant(plant, scenario) -> Pr2Handles:
    """Adds the PR2 (base welded, torso fixed) to an unfinalized plant: our
    model, or the description ``robot.model`` names (``PR2_URDF_URL``)."""
    r = scenario.robot
    base = RigidTransform(RollPitchYaw(0.0, 0.0, r.base_yaw), r.base_position)
    model_path = cache_dir = None
    if r.model is not None:
        from drake_tactile.robots.description import (
            installed_packages,
            mesh_cache_dir,
            resolve_url,
        )

        model_path = resolve_url(
            r.model, installed_packages(), Path(scenario.base_dir or ".")
        )
        cache_dir = mesh_cache_dir()
    return add_pr2(
        plant,
        make_parser(plant),
        base_pose=base,
        torso_height=r.torso_height,
        model_path=model_path,
        cache_dir=cache_dir,
    )


def make_spec(plant, scenario, handles: Pr2Handles) -> RobotSpec:
    """The PR2's spec; the initial arm posture puts the ball at the start."""
    context = plant.CreateDefaultContext()
    q_arm = solve_arm_ik_for_ball(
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


def add_systems(builder, plant, spec: RobotSpec, handles: Pr2Handles):
    """The arm's spring counterbalance, fed to applied generalized force (the
    spec leaves gravity compensation out of the joint controller)."""
    counterbalance = builder.AddNamedSystem(
        "counterbalance", Pr2Counterbalance(plant=plant, handles=handles)
    )
    builder.Connect(plant.get_state_output_port(), counterbalance.GetInputPort("state"))
    builder.Connect(
        counterbalance.GetOutputPort("generalized_force"),
        plant.get_applied_generalized_force_input_port(),
    )
    return counterbalance


ROBOT = Robot(
    kind="pr2",
    add_to_plant=add_to_plant,
    make_spec=make_spec,
    add_systems=add_systems,
    probe_radius=lambda scenario: DEFAULT_BALL_RADIUS,
)


# --- helpers ---------------------------------------------------------------


def _check_len(values, n: int, what: str) -> np.ndarray:
    values = np.asarray(values, dtype=float).reshape(-1)
    if values.shape != (n,):
        raise ValueError(f"{what} positions need {n} values, got {values.shape}")
    return values


def _velocity_indices(joints) -> np.ndarray:
    return np.array(
        [j.velocity_start() + k for j in joints for k in range(j.num_velocities())],
        dtype=int,
    )


def _actuator_of(plant: MultibodyPlant, joint: Joint) -> JointActuator:
    for index in plant.GetJointActuatorIndices():
        actuator = plant.get_joint_actuator(index)
        if actuator.joint().index() == joint.index():
            return actuator
    raise ValueError(f"joint {joint.name()} has no actuator")


def _set_default(joint: Joint, value: float) -> None:
    joint.set_default_positions(np.array([float(value)]))


def _replace_by_weld(plant: MultibodyPlant, joint: Joint, value: float) -> None:
    """Replaces a 1-DoF joint (and its actuator) by a weld with the same name
    holding the joint's frames at position ``value``."""
    name = joint.name()
    frame_on_parent = joint.frame_on_parent()
    frame_on_child = joint.frame_on_child()
    if isinstance(joint, RevoluteJoint):
        X_FM = RigidTransform(
            RotationMatrix(AngleAxis(value, joint.revolute_axis())), np.zeros(3)
        )
    elif isinstance(joint, PrismaticJoint):
        X_FM = RigidTransform(value * joint.translation_axis())
    else:
        raise TypeError(f"cannot weld joint {name} of type {joint.type_name()}")
    for index in plant.GetJointActuatorIndices():
        actuator = plant.get_joint_actuator(index)
        if actuator.joint().index() == joint.index():
            plant.RemoveJointActuator(actuator)
    plant.RemoveJoint(joint)
    plant.AddJoint(WeldJoint(name, frame_on_parent, frame_on_child, X_FM))


def _add_planar_base(
    plant: MultibodyPlant,
    instance: ModelInstanceIndex,
    base_frame: Frame,
    base_pose: RigidTransform,
) -> tuple[Joint, ...]:
    """World -> base_x_link -> base_y_link -> base_footprint: prismatic x,
    prismatic y, revolute theta about z, each actuated without limits. The
    two intermediate bodies are massless."""
    rpy = RollPitchYaw(base_pose.rotation())
    if abs(rpy.roll_angle()) > 1e-9 or abs(rpy.pitch_angle()) > 1e-9:
        raise ValueError("a planar base needs a base_pose with zero roll and pitch")
    x, y, z = base_pose.translation()
    link_x = plant.AddRigidBody("base_x_link", instance, SpatialInertia.Zero())
    link_y = plant.AddRigidBody("base_y_link", instance, SpatialInertia.Zero())
    plane = plant.AddFrame(
        FixedOffsetFrame("base_plane", plant.world_frame(), RigidTransform([0, 0, z]))
    )
    jx = plant.AddJoint(
        PrismaticJoint(BASE_JOINTS[0], plane, link_x.body_frame(), [1.0, 0.0, 0.0])
    )
    jy = plant.AddJoint(
        PrismaticJoint(
            BASE_JOINTS[1], link_x.body_frame(), link_y.body_frame(), [0.0, 1.0, 0.0]
        )
    )
    jt = plant.AddJoint(
        RevoluteJoint(BASE_JOINTS[2], link_y.body_frame(), base_frame, [0.0, 0.0, 1.0])
    )
    for joint, value in ((jx, x), (jy, y), (jt, rpy.yaw_angle())):
        _set_default(joint, value)
        plant.AddJointActuator(joint.name(), joint)
    return jx, jy, jt


#: The PR2's own description, shipped by example-robot-data (``robot.model``).
PR2_URDF_URL = "package://example-robot-data/robots/pr2_description/urdf/pr2.urdf"
#: The ball's mass and mesh resolution (``models/pr2/pr2.sdf``'s r_ball_link;
#: its contact is ``common.PROBE_*``).
BALL_MASS = 0.05
BALL_RESOLUTION_HINT = 0.01


def prepare_pr2_description(model_path, cache_dir=None):
    """:func:`~drake_tactile.robots.description.prepare_description` of a
    PR2 description: the right arm from ``base_footprint`` to the palm is
    the chain, the torso, head and left arm stay movable (:func:`add_pr2`
    welds them where the scenario puts them), everything else is welded.
    ``cache_dir`` None checks the file only."""
    from drake_tactile.robots.description import (
        installed_packages,
        prepare_description,
    )

    return prepare_description(
        Path(model_path),
        base_link=BASE_FRAME,
        tip_link=PALM_BODY,
        joints=list(RIGHT_ARM_JOINTS),
        packages=installed_packages(),
        cache_dir=cache_dir,
        keep_movable=(TORSO_JOINT, *HEAD_JOINTS, *LEFT_ARM_JOINTS),
    )


def _add_pr2_description(plant, parser, model_path, cache_dir, ball_radius):
    """Parses the prepared ``pr2.urdf`` into the plant (its notes printed
    once per process), with our ball and the arm's actuators."""
    prepared = prepare_pr2_description(model_path, cache_dir)
    key = (str(model_path), prepared.notes)
    if key not in _REPORTED:
        _REPORTED.add(key)
        for note in prepared.notes:
            print(f"robot.model {Path(model_path).name}: {note}", flush=True)
    (instance,) = parser.AddModelsFromString(prepared.text, prepared.format)
    for name, effort in zip(prepared.chain, prepared.effort_limits, strict=True):
        plant.AddJointActuator(name, plant.GetJointByName(name, instance), effort)
    _add_ball(plant, instance, ball_radius)
    return instance


def _add_ball(plant, instance, radius: float) -> None:
    """The probe ball of our model on a PR2 parsed from its description:
    ``BALL_BODY`` welded (``BALL_JOINT``) ``BALL_OFFSET`` along the palm's x
    axis, the frames ``BALL_FRAME`` at its centre and ``TOOL_FRAME`` where
    our model has it when the description lacks it, and its compliant
    hydroelastic sphere, the only geometry that touches."""
    palm = plant.GetBodyByName(PALM_BODY, instance)
    ball = plant.AddRigidBody(
        BALL_BODY,
        instance,
        SpatialInertia(BALL_MASS, np.zeros(3), UnitInertia.SolidSphere(radius)),
    )
    plant.AddJoint(
        WeldJoint(
            BALL_JOINT,
            palm.body_frame(),
            ball.body_frame(),
            RigidTransform([BALL_OFFSET, 0.0, 0.0]),
        )
    )
    plant.AddFrame(FixedOffsetFrame(BALL_FRAME, ball.body_frame(), RigidTransform()))
    if not plant.HasFrameNamed(TOOL_FRAME, instance):
        plant.AddFrame(
            FixedOffsetFrame(
                TOOL_FRAME, palm.body_frame(), RigidTransform([0.18, 0.0, 0.0])
            )
        )
    add_probe_sphere(
        plant, ball, radius, resolution_hint=BALL_RESOLUTION_HINT, name="ball"
    )


_BALL_LINK_RE = re.compile(r'(<link name="r_ball_link">.*?</link>)', re.DOTALL)


def _sdf_with_ball_radius(text: str, radius: float) -> str:
    """The model text with the ball's radius and inertia replaced."""
    match = _BALL_LINK_RE.search(text)
    if match is None:
        raise RuntimeError("r_ball_link not found in the PR2 model")
    block = match.group(1)
    mass = float(re.search(r"<mass>([^<]+)</mass>", block).group(1))
    inertia = 0.4 * mass * radius**2
    block = re.sub(r"<radius>[^<]+</radius>", f"<radius>{radius:.10g}</radius>", block)
    for axis in ("ixx", "iyy", "izz"):
        block = re.sub(
            rf"<{axis}>[^<]+</{axis}>", f"<{axis}>{inertia:.10g}</{axis}>", block
        )
    return text[: match.start(1)] + block + text[match.end(1) :]


def _ball_radius_from_scene_graph(scene_graph, geometry: GeometryId | None) -> float:
    if scene_graph is None or geometry is None:
        return DEFAULT_BALL_RADIUS
    shape = scene_graph.model_inspector().GetShape(geometry)
    return float(shape.radius())
