"""The touch sensor: a contact flag, point and force at the robot's tip."""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.multibody.plant import ContactResults
from pydrake.systems.framework import LeafSystem, ValueProducer

from drake_tactile.scenario import SensorConfig
from drake_tactile.tactile import contact_point_on_sphere


class TactileSensor(LeafSystem):
    """Reports whether, where and how hard the tip touches something.

    Two modes (``SensorConfig.mode``):

    - ``contact_point``: the plant's contact results; the point is the
      force-weighted centroid of the tip's contact patches.
    - ``wrist_force``: what the PR2 had. The reaction force and torque of
      the weld between the tip and the wrist (a simulated force/torque
      sensor, with the tip's weight calibrated out) give the line of
      action of the contact force; the contact point is where that line
      enters the known tip sphere.

    Contact is declared when the force magnitude exceeds the threshold (the
    paper: 1 N). ``contact_force`` is the force the object applies to the tip,
    in world; ``tip_position`` is the tip sphere's centre.

    .. pydrake_system::

        name: TactileSensor
        input_ports:
        - body_poses
        - contact_results
        - reaction_forces
        output_ports:
        - in_contact
        - contact_point
        - contact_force
        - tip_position
    """

    def __init__(self, *, plant, tip_body, tip_radius: float, config: SensorConfig):
        super().__init__()
        self._config = config
        self._tip_index = int(tip_body.index())
        self._tip_radius = float(tip_radius)
        self._tip_weight = tip_body.default_mass() * np.array([0.0, 0.0, -9.81])
        inspector_ids = plant.GetCollisionGeometriesForBody(tip_body)
        self._tip_geometries = {int(g.get_value()) for g in inspector_ids}
        self._wrist = None
        if config.mode == "wrist_force":
            # The reaction-force port is indexed by joint ordinal (the position
            # in GetJointIndices()), which differs from JointIndex once joints
            # were removed (the PR2 replaces joints by welds).
            ordinals = {int(j): k for k, j in enumerate(plant.GetJointIndices())}
            welds = [
                plant.get_joint(j)
                for j in plant.GetJointIndices()
                if plant.get_joint(j).child_body().index() == tip_body.index()
            ]
            if not welds:
                raise ValueError("wrist_force mode needs a joint with the tip as child")
            joint = welds[0]
            X_BJc = joint.frame_on_child().GetFixedPoseInBodyFrame()
            self._wrist = (ordinals[int(joint.index())], X_BJc.rotation().matrix())

        self._body_poses = self.DeclareAbstractInputPort(
            "body_poses", AbstractValue.Make([RigidTransform()])
        )
        self._contact_results = self.DeclareAbstractInputPort(
            "contact_results", AbstractValue.Make(ContactResults())
        )
        self._reaction_forces = self.DeclareAbstractInputPort(
            "reaction_forces", plant.get_reaction_forces_output_port().Allocate()
        )
        # The tip's pose, looked up once per step (the port's value is the
        # list of all body poses, which costs a conversion on every Eval).
        self._tip_pose_cache = self.DeclareCacheEntry(
            description="tip_pose",
            value_producer=ValueProducer(
                allocate=lambda: AbstractValue.Make(RigidTransform()),
                calc=lambda context, value: value.set_value(
                    self._body_poses.Eval(context)[self._tip_index]
                ),
            ),
            prerequisites_of_calc={
                self.input_port_ticket(self._body_poses.get_index())
            },
        )
        self._reading = self.DeclareCacheEntry(
            description="reading",
            value_producer=ValueProducer(
                allocate=lambda: AbstractValue.Make(
                    (0.0, np.zeros(3), np.zeros(3), ("point", np.zeros(3)))
                ),
                calc=self._calc_reading,
            ),
            prerequisites_of_calc={
                self._tip_pose_cache.ticket(),
                self.input_port_ticket(self._contact_results.get_index()),
                self.input_port_ticket(self._reaction_forces.get_index()),
            },
        )
        reading = {self._reading.ticket()}
        self.DeclareVectorOutputPort(
            "in_contact", 1, self._calc_in_contact, prerequisites_of_calc=reading
        )
        self.DeclareVectorOutputPort(
            "contact_point", 3, self._calc_point, prerequisites_of_calc=reading
        )
        self.DeclareVectorOutputPort(
            "contact_force", 3, self._calc_force, prerequisites_of_calc=reading
        )
        self.DeclareVectorOutputPort(
            "tip_position",
            3,
            self._calc_tip_position,
            prerequisites_of_calc={self._tip_pose_cache.ticket()},
        )

    def _tip_pose(self, context) -> RigidTransform:
        return self._tip_pose_cache.Eval(context)

    def _calc_reading(self, context, value):
        """(magnitude, force, centre, point or torque) at this step.

        The wrist mode stores the torque and leaves the contact point to
        ``_calc_point``: the force is read every step (the limit-force law
        runs at 1 kHz), the point only at the estimator's 5 Hz.
        """
        pose = self._tip_pose(context)
        centre = pose.translation()
        if self._config.mode == "wrist_force":
            force, torque = self._read_wrist(context, pose)
            extra = ("torque", torque)
        else:
            force, point = self._read_contacts(context, centre)
            extra = ("point", point)
        magnitude = float(np.sqrt(force @ force))
        value.set_value((magnitude, force, centre, extra))

    def _read_contacts(self, context, centre):
        results = self._contact_results.Eval(context)
        total = np.zeros(3)
        weighted = np.zeros(3)
        weight = 0.0
        for i in range(results.num_hydroelastic_contacts()):
            info = results.hydroelastic_contact_info(i)
            surface = info.contact_surface()
            ids = (int(surface.id_M().get_value()), int(surface.id_N().get_value()))
            if ids[0] in self._tip_geometries:
                sign = 1.0
            elif ids[1] in self._tip_geometries:
                sign = -1.0
            else:
                continue
            f = sign * info.F_Ac_W().translational()
            total += f
            w = float(np.linalg.norm(f))
            weighted += w * surface.centroid()
            weight += w
        for i in range(results.num_point_pair_contacts()):
            info = results.point_pair_contact_info(i)
            if int(info.bodyB_index()) == self._tip_index:
                sign = 1.0
            elif int(info.bodyA_index()) == self._tip_index:
                sign = -1.0
            else:
                continue
            f = sign * info.contact_force()
            total += f
            w = float(np.linalg.norm(f))
            weighted += w * info.contact_point()
            weight += w
        if weight > 0.0:
            point = weighted / weight
        else:
            point = centre.copy()
        return total, point

    def _read_wrist(self, context, pose):
        """Force on the tip and torque about its centre, from the weld's reaction."""
        ordinal, R_BJc = self._wrist
        coeffs = self._reaction_forces.Eval(context)[ordinal].get_coeffs()
        if not coeffs.any():
            # Sampled ports read zero before the plant's first step.
            return np.zeros(3), np.zeros(3)
        R = pose.rotation().matrix() @ R_BJc
        # The weld's force on the tip balances contact and the tip's weight
        # (coeffs: the SpatialForce's [torque; force]).
        force = -(R @ coeffs[3:]) - self._tip_weight
        torque = -(R @ coeffs[:3])
        return force, torque

    def _calc_in_contact(self, context, output):
        magnitude = self._reading.Eval(context)[0]
        output.SetAtIndex(0, float(magnitude > self._config.force_threshold))

    def _calc_point(self, context, output):
        _, force, centre, (kind, value) = self._reading.Eval(context)
        if kind == "point":
            output.SetFromVector(value)
        else:
            output.SetFromVector(
                contact_point_on_sphere(centre, self._tip_radius, force, value)
            )

    def _calc_force(self, context, output):
        output.SetFromVector(self._reading.Eval(context)[1])

    def _calc_tip_position(self, context, output):
        output.SetFromVector(self._tip_pose(context).translation())
