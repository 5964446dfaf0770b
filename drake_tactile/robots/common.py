"""What every robot shares: the spec the systems read, the tip Jacobian,
the model parser and the :class:`Robot` interface the builder calls.

A :class:`RobotSpec` is everything the controllers need to know about a
robot, so the systems stay robot-agnostic: the PR2 and the paper's cylinder
robot run through the same estimator, strategy and controllers.
"""

from __future__ import annotations

import dataclasses as dc
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from pydrake.geometry import (
    AddCompliantHydroelasticProperties,
    AddContactMaterial,
    ProximityProperties,
    Sphere,
)
from pydrake.math import RigidTransform
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import CoulombFriction
from pydrake.multibody.tree import JacobianWrtVariable

__all__ = [
    "MODELS_DIR",
    "PACKAGE_XML",
    "PROBE_DISSIPATION",
    "PROBE_FRICTION",
    "PROBE_MODULUS",
    "PointingSpec",
    "Robot",
    "RobotSpec",
    "add_probe_sphere",
    "make_parser",
    "no_extra_systems",
    "tip_jacobian",
    "tip_kinematics",
]

#: ``models/`` (holds ``package.xml`` of the ROS-style package ``drake_tactile``).
MODELS_DIR = Path(__file__).resolve().parents[2] / "models"
#: The package manifest to register with ``PackageMap.AddPackageXml``.
PACKAGE_XML = MODELS_DIR / "package.xml"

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
    parser.package_map().AddPackageXml(str(PACKAGE_XML))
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
    # Whether the joint controller adds gravity compensation (otherwise the
    # robot's own systems, e.g. the PR2's counterbalance, feed the applied
    # generalized force input).
    controller_gravity_compensation: bool = True
    pointing: PointingSpec | None = None
    joint_limit_weight: float = 0.0
    joint_limit_margin: float = 0.05
    # Isotropic task-space damping at the tip [N s/m], mapped to the joints as
    # J^T d J and added to the diagonal kd; None = kd alone (see controller.md).
    cartesian_damping: float | None = None
    # Viscous damping the plant's joint model applies on each velocity (nv,)
    # [N s/m or N m s/rad]: the -Kd qdot part of (20)'s damping, moved there
    # (controller.implicit_joint_damping), which the joint controller then
    # leaves out; None = none. The effort monitor counts it as the
    # controller's torque.
    plant_joint_damping: np.ndarray | None = None
    # Workspace limit task on the tip height (None = off), margin [m], weight.
    min_tip_height: float | None = None
    max_tip_height: float | None = None
    height_limit_margin: float = 0.01
    height_limit_weight: float = 10.0


def no_extra_systems(builder, plant, spec: RobotSpec, handles) -> None:
    """The default :attr:`Robot.add_systems`: the robot needs nothing more."""


@dc.dataclass(frozen=True)
class Robot:
    """One kind of robot (a scenario's ``robot.kind``), as the builder uses it.

    ``build_exploration_diagram`` calls, in this order:

    1. ``add_to_plant(plant, scenario) -> handles`` on the unfinalized plant:
       parse the model, weld what is fixed; ``handles`` is whatever the robot
       wants back later (it must never go into a system's state).
    2. ``make_spec(plant, scenario, handles) -> RobotSpec`` after
       ``plant.Finalize()``: tip, gains, tasks, initial posture.
    3. ``add_systems(builder, plant, spec, handles)`` once the exploration
       systems are wired: anything else the robot needs in the diagram (the
       PR2's counterbalance on the applied generalized force input).

    ``probe_radius(scenario) -> float`` is the probe's radius [m] without
    building a plant (coverage scores where the probe's centre can be).
    """

    kind: str
    add_to_plant: Callable[[Any, Any], Any]
    make_spec: Callable[[Any, Any, Any], RobotSpec]
    probe_radius: Callable[[Any], float]
    add_systems: Callable[[Any, Any, RobotSpec, Any], None] = no_extra_systems


#: The probe ball's contact, as models/pr2/pr2.sdf states it for the PR2's
#: ball: compliant hydroelastic, modulus [Pa], Hunt-Crossley dissipation
#: [s/m], Coulomb friction (static = dynamic).
PROBE_MODULUS = 1e6
PROBE_DISSIPATION = 5.0
PROBE_FRICTION = 0.3
PROBE_RGBA = (0.85, 0.1, 0.1, 1.0)


def add_probe_sphere(plant, body, radius: float, *, resolution_hint: float, name: str):
    """Registers a probe sphere of ``radius`` at ``body``'s origin: a
    compliant-hydroelastic collision geometry with the probe's contact
    (``PROBE_*``; the only geometry of a robot that touches anything) and a
    red visual. Does nothing when the plant has no SceneGraph."""
    if not plant.geometry_source_is_registered():
        return
    props = ProximityProperties()
    AddCompliantHydroelasticProperties(resolution_hint, PROBE_MODULUS, props)
    AddContactMaterial(
        dissipation=PROBE_DISSIPATION,
        friction=CoulombFriction(PROBE_FRICTION, PROBE_FRICTION),
        properties=props,
    )
    plant.RegisterCollisionGeometry(body, RigidTransform(), Sphere(radius), name, props)
    plant.RegisterVisualGeometry(
        body, RigidTransform(), Sphere(radius), name, np.array(PROBE_RGBA)
    )
