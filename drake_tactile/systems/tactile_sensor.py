"""The touch sensor: a contact flag, point and force at the robot's tip."""

from __future__ import annotations

import numpy as np
from pydrake import symbolic
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.multibody.plant import ContactResults
from pydrake.systems.framework import Diagram, DiagramBuilder, LeafSystem, ValueProducer
from pydrake.systems.primitives import SymbolicVectorSystem
from pydrake.systems.sensors import Accelerometer

from drake_tactile.scenario import SensorConfig
from drake_tactile.tactile import contact_point_on_sphere

__all__ = [
    "ContactConfirmation",
    "ReadingHold",
    "TactileSensor",
    "add_tactile_sensor",
]


class TactileSensor(LeafSystem):
    """Reports whether, where and how hard the tip touches something.

    Two modes (``SensorConfig.mode``):

    - ``contact_point``: the plant's contact results; the point is the
      force-weighted centroid of the tip's contact patches.
    - ``wrist_force``: what the PR2 had. The reaction force and torque of
      the weld between the tip and the wrist (a simulated force/torque
      sensor) give the line of action of the contact force; the contact
      point is where that line enters the known tip sphere. The force is
      compensated for the tip's load, as force/torque sensors are: its
      weight and its inertia, m times the proper acceleration (a - g) that
      an accelerometer at the tip's centre of mass reads (``tip_acceleration``,
      Drake's ``Accelerometer``). Without the inertia term the arm's
      vibration reads as contact: a 500 Hz vibration of 20 um gives the 50 g
      ball an m a of 10 N, which the limit-force law fed back. The torque
      is not compensated for the tip's angular inertia (the ball's is
      1.8e-5 kg m^2); it only places the 5 Hz contact point.

    Contact is declared when the force magnitude exceeds the threshold (the
    paper: 1 N). ``contact_force`` is the force the object applies to the tip,
    in world; ``tip_position`` is the tip sphere's centre.

    .. pydrake_system::

        name: TactileSensor
        input_ports:
        - body_poses
        - contact_results
        - reaction_forces
        - tip_acceleration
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
        self._tip_mass = tip_body.default_mass()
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
            com = np.asarray(tip_body.default_com(), dtype=float)
            if np.linalg.norm(com) > 1e-9:
                raise ValueError(
                    "wrist_force mode needs the tip's centre of mass at its body origin"
                )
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
        self._tip_acceleration = self.DeclareVectorInputPort("tip_acceleration", 3)
        # Narrow prerequisites per mode. The wrist mode's reading does not
        # list ``tip_acceleration``: Drake's Accelerometer declares its
        # output with the default prerequisites (all sources), and in this
        # diagram its value was marked stale between the two reads of every
        # step (the actuation, then the controllers' discrete updates)
        # although its inputs and the time had not changed (cache probes);
        # listing it computed the reading twice per step, 7 % of the PR2
        # loop's wall time. The accelerometer's value is a function of the
        # tip pose and of the plant's sampled step (its accelerations port),
        # as the reaction forces are, and both of those are listed;
        # :func:`add_tactile_sensor` wires it that way.
        if self._wrist is not None:
            source = self._reaction_forces
        else:
            source = self._contact_results
        # The tip's pose is looked up here, once per step (the port's value
        # is the list of all body poses, which costs a conversion on every
        # Eval), and ``tip_position`` is the reading's centre.
        reading_prerequisites = {
            self.input_port_ticket(self._body_poses.get_index()),
            self.input_port_ticket(source.get_index()),
        }
        self._reading = self.DeclareCacheEntry(
            description="reading",
            value_producer=ValueProducer(
                allocate=lambda: AbstractValue.Make(
                    (0.0, np.zeros(3), np.zeros(3), ("point", np.zeros(3)))
                ),
                calc=self._calc_reading,
            ),
            prerequisites_of_calc=reading_prerequisites,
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
            "tip_position", 3, self._calc_tip_position, prerequisites_of_calc=reading
        )

    def _calc_reading(self, context, value):
        """(magnitude, force, centre, point or torque) at this step.

        The wrist mode stores the torque and leaves the contact point to
        ``_calc_point``: the force is read every step (the limit-force law
        runs at 1 kHz), the point only at the estimator's 5 Hz.
        """
        pose = self._body_poses.Eval(context)[self._tip_index]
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
            w = float(np.sqrt(f @ f))  # np.linalg.norm's value, cheaper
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
            w = float(np.sqrt(f @ f))  # np.linalg.norm's value, cheaper
            weighted += w * info.contact_point()
            weight += w
        if weight > 0.0:
            point = weighted / weight
        else:
            point = centre.copy()
        return total, point

    def _read_wrist(self, context, pose):
        """Force on the tip and torque about its centre, from the weld's reaction.

        Newton for the tip body B (centre of mass at its origin):
        m a = f_weld + f_contact + m g, so f_contact = m (a - g) - f_weld,
        with a - g the accelerometer's reading.
        """
        ordinal, R_BJc = self._wrist
        coeffs = self._reaction_forces.Eval(context)[ordinal].get_coeffs()
        if not coeffs.any():
            # Sampled ports read zero before the plant's first step.
            return np.zeros(3), np.zeros(3)
        R_WB = pose.rotation().matrix()
        R = R_WB @ R_BJc
        # coeffs: the weld's SpatialForce on the tip, [torque; force].
        proper = R_WB @ self._tip_acceleration.Eval(context)
        force = self._tip_mass * proper - R @ coeffs[3:]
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
        output.SetFromVector(self._reading.Eval(context)[2])


class ContactConfirmation(Diagram):
    """The contact flag, set only once the force has stayed above the
    threshold for ``confirm_time`` [s] (counted at every plant step) and
    cleared at once when it falls below: a debounce against noise that
    crosses the threshold for a reading or two. Without it, a 0.3 N
    per-axis force noise crossed the 1 N threshold at a 5 Hz sample during
    the approach and the GP started from a phantom surface in free space
    (docs/reliability.md).

    With n = confirm_time / period and c the number of periodic updates in
    a row (at most n) that saw the force above the threshold, the flag is 1
    when the force is above it now and c = n. The rule is one Drake
    ``SymbolicVectorSystem`` (c+ = above ? min(c + 1, n) : 0), evaluated in
    C++, so nothing of it runs in Python at the plant's 1 kHz
    (docs/history/performance-2026-12-23.md: 17 us per step as a Python
    LeafSystem, 3 us so).

    .. pydrake_system::

        name: ContactConfirmation
        input_ports:
        - contact_force
        output_ports:
        - in_contact
    """

    def __init__(self, *, force_threshold: float, confirm_time: float, period: float):
        super().__init__()
        needed = float(max(1, round(float(confirm_time) / float(period))))
        force = symbolic.MakeVectorVariable(3, "contact_force")
        count = symbolic.Variable("steps_above")
        magnitude = symbolic.sqrt(force[0] ** 2 + force[1] ** 2 + force[2] ** 2)
        above = magnitude > float(force_threshold)
        rule = SymbolicVectorSystem(
            state=[count],
            input=force,
            dynamics=[
                symbolic.if_then_else(above, symbolic.min(count + 1.0, needed), 0.0)
            ],
            output=[
                symbolic.if_then_else(
                    symbolic.logical_and(above, count >= needed), 1.0, 0.0
                )
            ],
            time_period=float(period),
        )
        builder = DiagramBuilder()
        builder.AddNamedSystem("confirmation_rule", rule)
        builder.ExportInput(rule.get_input_port(), "contact_force")
        builder.ExportOutput(rule.get_output_port(), "in_contact")
        builder.BuildInto(self)


class ReadingHold(LeafSystem):
    """The robot's side of a sensor that sometimes misses a reading: while
    ``reading_valid`` is 0 it reports the last reading that came, for at
    most ``hold_time`` [s] of missing readings in a row (counted at every
    plant step); after that, and before any reading came, it passes the
    missing reading on (zero force, no contact). A controller that took a
    missing reading for "no contact" pushed in for the 20 ms of a dropout
    and overshot the force limit when the reading came back
    (docs/reliability.md).

    .. pydrake_system::

        name: ReadingHold
        input_ports:
        - contact_point
        - contact_force
        - reading_valid
        output_ports:
        - in_contact
        - contact_point
        - contact_force
        - missing_readings

    ``missing_readings`` counts the plant steps whose reading was missing
    so far (run.json's ``summary.faults.missing_readings``).
    """

    def __init__(self, *, force_threshold: float, hold_time: float, period: float):
        super().__init__()
        self._threshold = float(force_threshold)
        self._max_missing = round(float(hold_time) / float(period))
        self._point = self.DeclareVectorInputPort("contact_point", 3)
        self._force = self.DeclareVectorInputPort("contact_force", 3)
        self._valid = self.DeclareVectorInputPort("reading_valid", 1)
        # The last reading that came (point, force), how many readings in a
        # row have been missing since (inf: none came yet) and how many have
        # been missing in all.
        initial = np.zeros(8)
        initial[6] = np.inf
        self._last = self.DeclareDiscreteState(initial)
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._update)
        # (point, force) reported now, computed once per step.
        self._reported = self.DeclareCacheEntry(
            description="reported_reading",
            value_producer=ValueProducer(
                allocate=lambda: AbstractValue.Make(np.zeros(6)),
                calc=lambda c, value: value.set_value(self._held(c)),
            ),
            prerequisites_of_calc={
                self.discrete_state_ticket(self._last),
                self.input_port_ticket(self._point.get_index()),
                self.input_port_ticket(self._force.get_index()),
                self.input_port_ticket(self._valid.get_index()),
            },
        )
        held = {self._reported.ticket()}
        self.DeclareVectorOutputPort(
            "in_contact",
            1,
            lambda c, out: out.SetAtIndex(
                0,
                float(np.linalg.norm(self._reported.Eval(c)[3:6]) > self._threshold),
            ),
            prerequisites_of_calc=held,
        )
        self.DeclareVectorOutputPort(
            "contact_point",
            3,
            lambda c, out: out.SetFromVector(self._reported.Eval(c)[0:3]),
            prerequisites_of_calc=held,
        )
        self.DeclareVectorOutputPort(
            "contact_force",
            3,
            lambda c, out: out.SetFromVector(self._reported.Eval(c)[3:6]),
            prerequisites_of_calc=held,
        )
        self.DeclareVectorOutputPort(
            "missing_readings",
            1,
            lambda c, out: out.SetAtIndex(
                0, c.get_discrete_state(self._last).get_value()[7]
            ),
            prerequisites_of_calc={self.discrete_state_ticket(self._last)},
        )

    def _came(self, context) -> bool:
        return self._valid.Eval(context)[0] > 0.5

    def _held(self, context) -> np.ndarray:
        """(point, force) reported now."""
        if not self._came(context):
            last = context.get_discrete_state(self._last).get_value()
            # This step's reading is missing too: last[6] + 1 in a row.
            if last[6] + 1.0 <= self._max_missing:
                return last[0:6]
        return np.concatenate([self._point.Eval(context), self._force.Eval(context)])

    def _update(self, context, discrete_state):
        last = np.array(context.get_discrete_state(self._last).get_value())
        if self._came(context):
            last[0:3] = self._point.Eval(context)
            last[3:6] = self._force.Eval(context)
            last[6] = 0.0
        else:
            last[6] += 1.0
            last[7] += 1.0
        discrete_state.get_mutable_vector(self._last).SetFromVector(last)


def add_tactile_sensor(
    builder, plant, *, tip_body, tip_radius: float, config: SensorConfig, name: str
) -> TactileSensor:
    """Adds a :class:`TactileSensor` named ``name`` and the accelerometer it
    reads (``{name}_accelerometer``, at the tip's centre), wired to ``plant``."""
    sensor = builder.AddNamedSystem(
        name,
        TactileSensor(
            plant=plant, tip_body=tip_body, tip_radius=tip_radius, config=config
        ),
    )
    accelerometer = builder.AddNamedSystem(
        f"{name}_accelerometer",
        Accelerometer(
            body=tip_body,
            X_BS=RigidTransform(),
            gravity_vector=plant.gravity_field().gravity_vector(),
        ),
    )
    connect = builder.Connect
    for port, sink in [
        (plant.get_body_poses_output_port(), sensor.GetInputPort("body_poses")),
        (
            plant.get_contact_results_output_port(),
            sensor.GetInputPort("contact_results"),
        ),
        (
            plant.get_reaction_forces_output_port(),
            sensor.GetInputPort("reaction_forces"),
        ),
        (
            plant.get_body_poses_output_port(),
            accelerometer.GetInputPort("body_poses"),
        ),
        (
            plant.get_body_spatial_velocities_output_port(),
            accelerometer.GetInputPort("body_spatial_velocities"),
        ),
        (
            plant.get_body_spatial_accelerations_output_port(),
            accelerometer.GetInputPort("body_spatial_accelerations"),
        ),
        (
            accelerometer.GetOutputPort("measurement"),
            sensor.GetInputPort("tip_acceleration"),
        ),
    ]:
        connect(port, sink)
    return sensor
