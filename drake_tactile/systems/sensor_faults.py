"""Faults: between the touch sensor and its readers, a push on the tip,
and the object nudged in the context (``scenario.faults``)."""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.multibody.math import SpatialForce
from pydrake.multibody.plant import ExternallyAppliedSpatialForce
from pydrake.systems.framework import LeafSystem, ValueProducer

from drake_tactile import faults
from drake_tactile.scenario import FaultConfig

__all__ = [
    "SensorFaults",
    "TipPush",
    "nudge_object",
]


class SensorFaults(LeafSystem):
    """What a faulty sensor reports, from the true reading (issue 14).

    Adds noise to the force and the contact point, drops readings (no
    contact, zero force, and ``reading_valid`` 0: the reading never came)
    and reports spurious contacts in free space, as
    :mod:`drake_tactile.faults` describes; ``in_contact`` is the corrupted
    force's magnitude against the threshold, as the sensor's own flag is.
    Every draw is a function of the seed and the plant step (``time /
    time_step``), so the output at a time does not depend on how often it
    was evaluated.

    .. pydrake_system::

        name: SensorFaults
        input_ports:
        - contact_point
        - contact_force
        - tip_position
        output_ports:
        - in_contact
        - contact_point
        - contact_force
        - reading_valid
    """

    def __init__(
        self,
        *,
        config: FaultConfig,
        seed: int,
        time_step: float,
        force_threshold: float,
        tip_radius: float,
    ):
        super().__init__()
        self._config = config
        self._seed = int(seed)
        self._time_step = float(time_step)
        self._threshold = float(force_threshold)
        self._radius = float(tip_radius)
        point = self.DeclareVectorInputPort("contact_point", 3)
        force = self.DeclareVectorInputPort("contact_force", 3)
        tip = self.DeclareVectorInputPort("tip_position", 3)
        self._inputs = (point, force, tip)
        self._reading = self.DeclareCacheEntry(
            description="faulty_reading",
            value_producer=ValueProducer(
                allocate=lambda: AbstractValue.Make(
                    faults.Reading(np.zeros(3), np.zeros(3))
                ),
                calc=self._calc_reading,
            ),
            prerequisites_of_calc={self.time_ticket()}
            | {self.input_port_ticket(p.get_index()) for p in self._inputs},
        )
        reading = {self._reading.ticket()}
        self.DeclareVectorOutputPort(
            "in_contact",
            1,
            lambda c, out: out.SetAtIndex(
                0,
                float(np.linalg.norm(self._reading.Eval(c).force) > self._threshold),
            ),
            prerequisites_of_calc=reading,
        )
        self.DeclareVectorOutputPort(
            "contact_point",
            3,
            lambda c, out: out.SetFromVector(self._reading.Eval(c).point),
            prerequisites_of_calc=reading,
        )
        self.DeclareVectorOutputPort(
            "contact_force",
            3,
            lambda c, out: out.SetFromVector(self._reading.Eval(c).force),
            prerequisites_of_calc=reading,
        )
        self.DeclareVectorOutputPort(
            "reading_valid",
            1,
            lambda c, out: out.SetAtIndex(0, float(self._reading.Eval(c).valid)),
            prerequisites_of_calc=reading,
        )

    def _calc_reading(self, context, value):
        c = self._config
        t = context.get_time()
        step = round(t / self._time_step)
        point_port, force_port, tip_port = self._inputs
        force = np.array(force_port.Eval(context))
        point = np.array(point_port.Eval(context))
        if float(np.linalg.norm(force)) <= self._threshold:
            spurious = faults.spurious_reading(
                tip_port.Eval(context),
                seed=self._seed,
                t=t,
                radius=self._radius,
                magnitude=c.spurious_force,
                fraction=c.spurious_fraction,
                duration=c.spurious_duration,
            )
            if spurious is not None:
                force, point = spurious.force, spurious.point
        # One draw decides the dropout: the force reads zero and the reading
        # is flagged missing.
        valid = not faults.dropout_active(
            self._seed, t, c.dropout_fraction, c.dropout_duration
        )
        force = (
            faults.corrupt_force(
                force,
                seed=self._seed,
                step=step,
                t=t,
                noise_std=c.force_noise_std,
                dropout_fraction=0.0,  # decided above
                dropout_duration=c.dropout_duration,
            )
            if valid
            else np.zeros(3)
        )
        point = faults.corrupt_point(
            point, seed=self._seed, step=step, noise_std=c.point_noise_std
        )
        value.set_value(faults.Reading(force=force, point=point, valid=valid))


class TipPush(LeafSystem):
    """An external force on the tip body from ``start`` for ``duration``
    [s] (issue 14's push that knocks the tip off the surface), for the
    plant's ``applied_spatial_force`` input; it also times, from the true
    contact force at every plant step, when contact was lost after the
    push began and when it came back after the push ended (NaN: not yet).

    .. pydrake_system::

        name: TipPush
        input_ports:
        - contact_force
        output_ports:
        - applied_spatial_force
        - contact_lost_time
        - contact_regained_time
    """

    def __init__(
        self,
        *,
        tip_body,
        force,
        start: float,
        duration: float,
        period: float,
        contact_threshold: float,
    ):
        super().__init__()
        self._start = float(start)
        self._end = float(start) + float(duration)
        self._threshold = float(contact_threshold)
        push = ExternallyAppliedSpatialForce()
        push.body_index = tip_body.index()
        push.p_BoBq_B = np.zeros(3)
        push.F_Bq_W = SpatialForce(np.zeros(3), np.asarray(force, dtype=float))
        self._push = [push]
        self.DeclareAbstractOutputPort(
            "applied_spatial_force",
            lambda: AbstractValue.Make([ExternallyAppliedSpatialForce()]),
            self._calc,
            prerequisites_of_calc={self.time_ticket()},
        )
        self._contact_force = self.DeclareVectorInputPort("contact_force", 3)
        self._times = self.DeclareDiscreteState(np.full(2, np.nan))
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._update)
        for index, name in enumerate(("contact_lost_time", "contact_regained_time")):
            self.DeclareVectorOutputPort(
                name,
                1,
                lambda c, out, i=index: out.SetAtIndex(
                    0, c.get_discrete_state(self._times)[i]
                ),
                prerequisites_of_calc={self.discrete_state_ticket(self._times)},
            )

    def _calc(self, context, output):
        t = context.get_time()
        output.set_value(self._push if self._start <= t < self._end else [])

    def _update(self, context, discrete_state):
        t = context.get_time()
        lost, regained = context.get_discrete_state(self._times).get_value()
        f = self._contact_force.Eval(context)
        touching = float(np.sqrt(f @ f)) > self._threshold
        if t >= self._start and np.isnan(lost) and not touching:
            lost = t
        elif not np.isnan(lost) and np.isnan(regained) and t >= self._end and touching:
            regained = t
        discrete_state.get_mutable_vector(self._times).SetFromVector([lost, regained])


def nudge_object(diagram, root_context, offset) -> None:
    """Moves the object's geometry by ``offset`` [m] in ``root_context``
    (SceneGraph's context-level ChangeShape: contact and the picture
    change; the plant model, and the object the run is scored against,
    do not)."""
    plant = diagram.GetSubsystemByName("plant")
    scene_graph = diagram.GetSubsystemByName("scene_graph")
    context = scene_graph.GetMyMutableContextFromRoot(root_context)
    inspector = scene_graph.get_query_output_port().Eval(context).inspector()
    body = plant.GetBodyByName("object")
    X_WF = plant.EvalBodyPoseInWorld(plant.GetMyContextFromRoot(root_context), body)
    # The shift in world, seen from the object's frame F.
    X_FF = X_WF.inverse() @ RigidTransform(np.asarray(offset, dtype=float)) @ X_WF
    frame = plant.GetBodyFrameIdOrThrow(body.index())
    for geometry in inspector.GetGeometries(frame):
        scene_graph.ChangeShape(
            context,
            plant.get_source_id(),
            geometry,
            inspector.GetShape(geometry),
            X_FF @ inspector.GetPoseInFrame(geometry),
        )
    # ChangeShape does not invalidate SceneGraph's cached world poses
    # (measured: the query kept the old pose until the plant's state
    # changed); writing the same positions back does, without changing them.
    plant_context = plant.GetMyMutableContextFromRoot(root_context)
    plant.SetPositions(plant_context, plant.GetPositions(plant_context))
