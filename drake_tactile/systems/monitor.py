"""Run bookkeeping: the tip's path length and the peak contact force."""

from __future__ import annotations

import math

import numpy as np
from pydrake.systems.framework import EventStatus, LeafSystem

__all__ = [
    "EffortMonitor",
    "ExplorationMonitor",
]


class ExplorationMonitor(LeafSystem):
    """Integrates the tip's path length and tracks the peak contact force.

    Sampled every ``period`` (the plant step, so force peaks are not missed).
    ``travel`` is the x axis of the paper's Fig. 3e/f. ``max_contact_force``
    is the largest |F| seen from ``settle_time`` after the first contact
    (the touchdown transient is excluded), and ``first_contact_time`` is NaN
    until the force first exceeds ``contact_threshold``.

    .. pydrake_system::

        name: ExplorationMonitor
        input_ports:
        - tip_position
        - contact_force
        output_ports:
        - travel
        - max_contact_force
        - first_contact_time
    """

    _TRAVEL, _LAST, _HAS_LAST, _MAX_FORCE, _FIRST = 0, slice(1, 4), 4, 5, 6

    def __init__(
        self, *, period: float, contact_threshold: float, settle_time: float = 0.5
    ):
        super().__init__()
        self._threshold = float(contact_threshold)
        self._settle = float(settle_time)
        self._tip_position = self.DeclareVectorInputPort("tip_position", 3)
        self._contact_force = self.DeclareVectorInputPort("contact_force", 3)
        initial = np.zeros(7)
        initial[self._FIRST] = np.nan
        self._state = self.DeclareDiscreteState(initial)
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._update)
        for name, index in [
            ("travel", self._TRAVEL),
            ("max_contact_force", self._MAX_FORCE),
            ("first_contact_time", self._FIRST),
        ]:
            self.DeclareVectorOutputPort(
                name,
                1,
                lambda c, out, i=index: out.SetAtIndex(
                    0, c.get_discrete_state(self._state)[i]
                ),
                prerequisites_of_calc={self.discrete_state_ticket(self._state)},
            )

    def set_progress(
        self,
        context,
        *,
        travel: float,
        max_contact_force: float,
        first_contact_time: float,
    ):
        """Continues an earlier run's bookkeeping in ``context`` (a resumed
        run): its travel, peak force and first contact time (in this run's
        clock, so negative; NaN when there was none)."""
        s = context.get_discrete_state(self._state).get_value().copy()
        s[self._TRAVEL] = travel
        s[self._MAX_FORCE] = max_contact_force
        s[self._FIRST] = first_contact_time
        context.get_mutable_discrete_state(self._state).SetFromVector(s)

    def _update(self, context, discrete_state):
        s = context.get_discrete_state(self._state).get_value().copy()
        x = self._tip_position.Eval(context)
        if s[self._HAS_LAST] > 0.5:
            step = x - s[self._LAST]
            s[self._TRAVEL] += float(np.sqrt(step @ step))
        s[self._LAST] = x
        s[self._HAS_LAST] = 1.0
        f = self._contact_force.Eval(context)
        force = float(np.sqrt(f @ f))
        t = context.get_time()
        # Python floats and math.isnan: the same values as numpy's scalars,
        # at a fraction of their cost at 1 kHz.
        first = float(s[self._FIRST])
        if math.isnan(first) and force > self._threshold:
            s[self._FIRST] = first = t
        if not math.isnan(first) and t >= first + self._settle:
            if force > s[self._MAX_FORCE]:
                s[self._MAX_FORCE] = force
        discrete_state.get_mutable_vector(self._state).SetFromVector(s)
        return EventStatus.Succeeded()


class EffortMonitor(LeafSystem):
    """The largest |u_i| / effort limit_i of the commanded actuation at
    every plant step, against the robot's JointActuator effort limits
    (issue 14). MultibodyPlant clips the actuation it applies at those
    limits (checked: a 10 N m command on a 1 N m actuator accelerates as
    1 N m, TAMSI and SAP), so the applied torques are always within them;
    a ratio above 1 says the controller asked for more and saturated.

    When part of the controller's damping is the plant's joint damping
    (``controller.implicit_joint_damping``), pass ``joint_damping`` (nv,)
    and ``actuation_matrix`` B (nv, nu) (and ``num_positions`` when nq !=
    nv): the monitored torque is then u - B^T (d * v), what a motor would
    have to produce, with v read from the port ``robot_state`` [q, v].

    .. pydrake_system::

        name: EffortMonitor
        input_ports:
        - actuation
        - robot_state (only with joint_damping)
        output_ports:
        - max_effort_ratio
    """

    def __init__(
        self,
        *,
        effort_limits,
        period: float,
        joint_damping=None,
        actuation_matrix=None,
        num_positions: int | None = None,
    ):
        super().__init__()
        limits = np.asarray(effort_limits, dtype=float)
        self._inverse = np.where(np.isfinite(limits), 1.0 / limits, 0.0)
        self._actuation = self.DeclareVectorInputPort("actuation", len(limits))
        self._state = None
        if joint_damping is not None:
            damping = np.asarray(joint_damping, dtype=float)
            B = np.asarray(actuation_matrix, dtype=float)
            if B.shape != (damping.shape[0], len(limits)):
                raise ValueError(
                    f"actuation_matrix must be {(damping.shape[0], len(limits))}, "
                    f"got {B.shape}"
                )
            # Actuation-space damping torque per unit velocity: B^T diag(d).
            self._damping_map = B.T * damping
            nv = damping.shape[0]
            self._nq = nv if num_positions is None else int(num_positions)
            self._state = self.DeclareVectorInputPort("robot_state", self._nq + nv)
        self._max = self.DeclareDiscreteState(1)
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._update)
        self.DeclareVectorOutputPort(
            "max_effort_ratio",
            1,
            lambda c, out: out.SetFromVector(c.get_discrete_state(self._max).value()),
            prerequisites_of_calc={self.discrete_state_ticket(self._max)},
        )

    def _update(self, context, discrete_state):
        u = self._actuation.Eval(context)
        if self._state is not None:
            v = self._state.Eval(context)[self._nq :]
            u = u - self._damping_map @ v
        ratio = float(np.max(np.abs(u) * self._inverse))
        previous = context.get_discrete_state(self._max)[0]
        discrete_state.get_mutable_vector(self._max).SetAtIndex(0, max(previous, ratio))
