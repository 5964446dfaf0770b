"""Any arm from its URDF or SDFormat file (``robot.kind: arm``): the
description made ready (:mod:`drake_tactile.robots.description`), a probe
sphere welded to
``tip_link``, and everything else derived from the model.

- **Chain and limits**: the movable joints from ``base_link`` to
  ``tip_link`` (or ``robot.joints``), their position limits and, for the
  actuator added to each, the file's effort limit.
- **Base**: ``base_link`` welded to the world at ``robot.base_pose``.
- **Probe**: a solid sphere of ``robot.probe.radius`` and ``.mass`` whose
  centre sits at ``robot.probe.offset`` in the tip link's frame, welded
  there (the weld ``probe_weld`` is what ``sensor.mode: wrist_force``
  reads), with the PR2 ball's compliant hydroelastic contact; the only
  geometry of the robot that touches anything.
- **Start posture**: inverse kinematics puts the probe's centre at
  ``robot.initial_tip_position`` with its axis (the offset's direction) along
  ``robot.tip_pointing``, inside the joint limits.
- **Gains**: joint j's PD gains from the mass matrix M(q0) at the start
  posture and one bandwidth for every arm, :data:`BANDWIDTH_HZ` (omega):
  kp_j = M_jj omega^2 and kd_j = 2 M_jj omega (critical damping of the
  joint's own inertia); an isotropic damping at the probe of
  2 zeta omega m_tip (:data:`TIP_DAMPING_RATIO`, m_tip the probe's
  effective mass, :func:`tip_mass`); the IK's posture weights are
  proportional to M_jj. Gravity compensation comes from the plant.
"""

from __future__ import annotations

import dataclasses as dc
from pathlib import Path

import numpy as np
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.multibody.inverse_kinematics import InverseKinematics
from pydrake.multibody.tree import SpatialInertia, UnitInertia, WeldJoint
from pydrake.solvers import Solve

from drake_tactile.robots.common import (
    PointingSpec,
    Robot,
    RobotSpec,
    add_probe_sphere,
    tip_jacobian,
)
from drake_tactile.robots.description import (
    PreparedArm,
    mesh_cache_dir,
    prepare_robot,
)

__all__ = ["BANDWIDTH_HZ", "ROBOT", "ArmHandles", "derived_gains", "tip_mass"]

#: Bandwidth of every joint's PD loop [Hz] (kp = M omega^2, kd = 2 M omega).
BANDWIDTH_HZ = 2.0
#: The IK posture regulariser of the heaviest joint (the PR2's value).
POSTURE_WEIGHT = 1e-3
#: Weight of the pointing task (the PR2's value).
POINTING_WEIGHT = 0.05
#: Damping ratio of the isotropic damping at the probe
#: (RobotSpec.cartesian_damping = 2 zeta omega m_tip, m_tip the probe's
#: effective mass at the start posture). On a Panda box run (40-60 s, one
#: each): without it contact 76 %, with 30 N s/m (zeta 0.5) 97 %, with
#: 100 N s/m the probe crawled (0.9 m in 60 s).
TIP_DAMPING_RATIO = 0.5
JOINT_LIMIT_WEIGHT = 10.0
JOINT_LIMIT_MARGIN = 0.05
MODEL_NAME = "arm"
# The (model, notes) whose notes this process has printed.
_REPORTED: set = set()


@dc.dataclass(frozen=True)
class ArmHandles:
    """What ``add_to_plant`` hands to ``make_spec`` (never in a state)."""

    model_instance: object
    prepared: PreparedArm
    probe_body: object
    tool_axis: np.ndarray  # the probe's axis in the tip link's frame


def _tool_axis(offset) -> np.ndarray:
    offset = np.asarray(offset, dtype=float)
    n = np.linalg.norm(offset)
    return offset / n if n > 1e-9 else np.array([0.0, 0.0, 1.0])


def add_to_plant(plant, scenario) -> ArmHandles:
    """Adds the arm of ``scenario.robot`` and its probe to an unfinalized
    plant, printing one line for each change made to its description."""
    from pydrake.multibody.parsing import Parser

    r = scenario.robot
    path, prepared = prepare_robot(r, Path(scenario.base_dir or "."), mesh_cache_dir())
    if (path, prepared.notes) not in _REPORTED:  # once per process, not per build
        _REPORTED.add((path, prepared.notes))
        for note in prepared.notes:
            print(f"robot.model {path.name}: {note}", flush=True)
    parser = Parser(plant, MODEL_NAME)
    (instance,) = parser.AddModelsFromString(prepared.text, prepared.format)
    base = plant.GetFrameByName(r.base_link, instance)
    X_WB = RigidTransform(RollPitchYaw(r.base_pose.rpy), r.base_pose.xyz)
    plant.WeldFrames(plant.world_frame(), base, X_WB)
    for name, effort in zip(prepared.chain, prepared.effort_limits, strict=True):
        plant.AddJointActuator(
            f"{name}_actuator", plant.GetJointByName(name, instance), effort
        )
    radius, mass = float(r.probe.radius), float(r.probe.mass)
    probe = plant.AddRigidBody(
        "probe",
        instance,
        SpatialInertia(mass, np.zeros(3), UnitInertia.SolidSphere(radius)),
    )
    tip = plant.GetBodyByName(r.tip_link, instance)
    plant.AddJoint(
        WeldJoint(
            "probe_weld",
            tip.body_frame(),
            probe.body_frame(),
            RigidTransform(np.asarray(r.probe.offset, dtype=float)),
        )
    )
    # The PR2 ball's contact; a hint of a third of the radius.
    add_probe_sphere(plant, probe, radius, resolution_hint=radius / 3.0, name="probe")
    return ArmHandles(instance, prepared, probe, _tool_axis(r.probe.offset))


def _chain_joints(plant, handles: ArmHandles):
    return [
        plant.GetJointByName(n, handles.model_instance) for n in handles.prepared.chain
    ]


def start_posture(plant, scenario, handles: ArmHandles) -> np.ndarray:
    """The positions (nq,) that put the probe at ``initial_tip_position``
    pointing along ``tip_pointing``, inside the joint limits (the feasible
    solution of lowest cost over a few seeds). Raises ValueError naming the
    fields when none is found."""
    r = scenario.robot
    target = np.asarray(r.initial_tip_position, dtype=float)
    pointing = np.asarray(r.tip_pointing, dtype=float)
    pointing = pointing / np.linalg.norm(pointing)
    joints = _chain_joints(plant, handles)
    index = np.array([j.position_start() for j in joints])
    lower = np.array([j.position_lower_limits()[0] for j in joints])
    upper = np.array([j.position_upper_limits()[0] for j in joints])
    lower = np.where(np.isfinite(lower), lower + JOINT_LIMIT_MARGIN, -np.pi)
    upper = np.where(np.isfinite(upper), upper - JOINT_LIMIT_MARGIN, np.pi)
    middle = 0.5 * (lower + upper)
    rng = np.random.default_rng(0)
    seeds = [middle, np.clip(np.zeros(len(joints)), lower, upper)]
    seeds += [rng.uniform(lower, upper) for _ in range(6)]
    context = plant.CreateDefaultContext()
    probe = handles.probe_body.body_frame()
    best = None
    for seed in seeds:
        ik = InverseKinematics(plant, context, with_joint_limits=False)
        q = ik.q()
        prog = ik.get_mutable_prog()
        prog.AddBoundingBoxConstraint(lower, upper, q[index])
        ik.AddPositionConstraint(
            probe, np.zeros(3), plant.world_frame(), target - 1e-4, target + 1e-4
        )
        ik.AddAngleBetweenVectorsConstraint(
            plant.world_frame(), pointing, probe, handles.tool_axis, 0.0, 0.15
        )
        ik.AddAngleBetweenVectorsCost(
            plant.world_frame(), pointing, probe, handles.tool_axis, 1.0
        )
        prog.AddQuadraticErrorCost(1e-3 * np.eye(len(index)), middle, q[index])
        guess = np.zeros(plant.num_positions())
        guess[index] = seed
        result = Solve(prog, guess)
        if result.is_success() and (
            best is None or result.get_optimal_cost() < best[0]
        ):
            best = (result.get_optimal_cost(), result.GetSolution(q))
    if best is None:
        raise ValueError(
            f"robot.initial_tip_position {target.tolist()} is out of the arm's "
            "reach with the probe along robot.tip_pointing "
            f"{pointing.round(3).tolist()} (no inverse-kinematics solution inside "
            "the joint limits)"
        )
    return best[1]


def derived_gains(mass_diagonal, bandwidth_hz: float = BANDWIDTH_HZ):
    """(kp, kd) of joints with the inertias ``mass_diagonal`` (M_jj) for the
    PD bandwidth ``bandwidth_hz``: kp = M omega^2, kd = 2 M omega."""
    m = np.asarray(mass_diagonal, dtype=float)
    omega = 2.0 * np.pi * float(bandwidth_hz)
    return m * omega**2, 2.0 * m * omega


def tip_mass(M, J) -> float:
    """The probe's effective mass [kg]: 3 / trace(J M^-1 J^T), the harmonic
    mean of the operational-space inertia's eigenvalues."""
    return 3.0 / float(np.trace(J @ np.linalg.solve(M, J.T)))


def make_spec(plant, scenario, handles: ArmHandles) -> RobotSpec:
    """The arm's spec; call after ``plant.Finalize()``."""
    q0 = start_posture(plant, scenario, handles)
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, q0)
    joints = _chain_joints(plant, handles)
    controlled = np.array([j.position_start() for j in joints])
    velocities = np.array([j.velocity_start() for j in joints])
    M = plant.CalcMassMatrix(context)
    m = np.diag(M)[velocities]
    kp = np.zeros(plant.num_velocities())
    kd = np.zeros(plant.num_velocities())
    kp[velocities], kd[velocities] = derived_gains(m, BANDWIDTH_HZ)
    posture = POSTURE_WEIGHT * m / np.max(m)
    J = tip_jacobian(plant, context, handles.probe_body.body_frame(), q0)
    m_tip = tip_mass(M, J)
    omega = 2.0 * np.pi * BANDWIDTH_HZ
    r = scenario.robot
    return RobotSpec(
        name=MODEL_NAME,
        model_instance=handles.model_instance,
        tip_body=handles.probe_body,
        tip_radius=float(r.probe.radius),
        controlled=controlled,
        q_nominal=q0,
        kp=kp,
        kd=kd,
        posture_stiffness=posture,
        posture_damping=posture,
        lower=np.array([j.position_lower_limits()[0] for j in joints]),
        upper=np.array([j.position_upper_limits()[0] for j in joints]),
        controller_gravity_compensation=True,
        pointing=PointingSpec(
            frame=handles.probe_body.body_frame(),
            tool_axis=handles.tool_axis,
            target_axis=np.asarray(r.tip_pointing, dtype=float)
            / np.linalg.norm(r.tip_pointing),
            weight=POINTING_WEIGHT,
            damping=POINTING_WEIGHT,
        ),
        joint_limit_weight=JOINT_LIMIT_WEIGHT,
        joint_limit_margin=JOINT_LIMIT_MARGIN,
        min_tip_height=r.min_tip_height,
        max_tip_height=r.max_tip_height,
        cartesian_damping=2.0 * TIP_DAMPING_RATIO * omega * m_tip,
    )


ROBOT = Robot(
    kind="arm",
    add_to_plant=add_to_plant,
    make_spec=make_spec,
    probe_radius=lambda scenario: float(scenario.robot.probe.radius),
)
