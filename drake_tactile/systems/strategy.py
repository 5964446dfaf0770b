"""The exploration strategy: where to slide next (section VI)."""

from __future__ import annotations

import dataclasses as dc

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import EventStatus, LeafSystem

from drake_tactile.acquisition import (
    NormalFindingAcquisition,
    RangeRestriction,
    VarianceAcquisition,
)
from drake_tactile.scenario import StrategyConfig
from drake_tactile.strategies import (
    FrontierStrategy,
    GlobalStrategy,
    direction_along_path,
    greedy_direction,
    normal_servo_direction,
    receding_horizon,
)
from drake_tactile.surface import extract_surface

__all__ = [
    "ExplorationStrategy",
    "make_acquisition",
]

# Normal finding: above this acquisition value the greedy step may turn back
# (no reversal guard). Measured on sphere_normal_finding's set-up with
# converged_value 0.95: with the guard throughout, the tip overshot goal 1
# and went round the sphere (1.18 m of travel, shortest path 0.13 m);
# without the guard, 0.19 m.
NORMAL_FINDING_FREE_TURN = 0.5


def make_acquisition(config: StrategyConfig, desired_normal=None):
    """The acquisition of the scenario, with the range restriction (31) if set."""
    if config.acquisition == "normal_finding":
        base = NormalFindingAcquisition(desired_normal)
    else:
        base = VarianceAcquisition(single_precision=config.single_precision)
    if config.z_limit is not None:
        return RangeRestriction(base, z_limit=config.z_limit, c=config.z_penalty)
    return base


@dc.dataclass(frozen=True)
class _FrontierMemory:
    """What the frontier strategy carries from one check to the next."""

    # gp.num_points at the last checks, oldest first.
    counts: tuple[int, ...] = ()
    # Targets given up on (never reached within the patience).
    avoid: tuple[tuple[float, float, float], ...] = ()
    # The current target's position, and since when it has been the target.
    target: tuple[float, float, float] | None = None
    since: float = 0.0


class ExplorationStrategy(LeafSystem):
    """Outputs the exploration direction d that the controller projects (16).

    - ``greedy``: every ``update_period`` the step d* of eq. (28), the
      acquisition gradient projected on the estimated tangent plane with
      length alpha, with the reversal guard of :func:`greedy_direction`.
    - ``global``: every ``replan_period`` a Dijkstra path (29) on the current
      surface mesh toward the acquisition's maximum, cut to ``horizon``
      (receding horizon); d points from the tip to the path ``alpha`` ahead.
      Where the path is used up before the next re-plan (or the target is
      where the tip already is), the greedy step fills in.
    - ``frontier`` (not in the paper): the greedy step; every
      ``replan_period``, when a contact older than ``frontier_recent_time``
      lies within ``frontier_radius`` of the tip (it re-treads covered
      ground), the path of :class:`~drake_tactile.strategies.FrontierStrategy`
      to the nearest learned-surface vertex no contact has come near, cut
      to ``horizon`` and followed as the global strategy's; a target not
      reached within ``frontier_patience`` is given up.

    With the normal-finding acquisition (30) the desired normals are visited
    in order: a goal counts as found once a > ``converged_value`` for
    ``converged_time``; then the next one becomes active. ``goal_index`` is
    the active goal (equal to the number of goals once all are found) and
    ``acquisition_value`` the acquisition at the contact point. With
    ``normal_feedback: contact`` the normal in (30) is, while in contact,
    the measured one, ``tip_position - contact_point`` (the tip is a
    sphere), so a goal is declared where the touched surface has n_d; the
    greedy step is then :func:`normal_servo_direction`. Out of contact, and
    for the global strategy's path, the GP normal is used as before.

    .. pydrake_system::

        name: ExplorationStrategy
        input_ports:
        - gp_model
        - has_surface
        - in_contact
        - contact_point
        - tip_position
        output_ports:
        - direction
        - acquisition_value
        - goal_index
    """

    def __init__(self, *, config: StrategyConfig, update_period: float, workspace):
        super().__init__()
        self._config = config
        self._workspace = np.asarray(workspace, dtype=float).reshape(2, 3)
        goals = [np.asarray(n, float) for n in config.desired_normals]
        if config.acquisition == "normal_finding":
            # (Each NormalFindingAcquisition refuses a zero n_d.)
            self._acquisitions = [make_acquisition(config, n) for n in goals]
            self._goal_units = [n / np.linalg.norm(n) for n in goals]
        else:
            self._acquisitions = [make_acquisition(config)]
            self._goal_units = []
        self._gp_model = self.DeclareAbstractInputPort(
            "gp_model", AbstractValue.Make(object())
        )
        self._has_surface = self.DeclareVectorInputPort("has_surface", 1)
        self._in_contact = self.DeclareVectorInputPort("in_contact", 1)
        self._contact_point = self.DeclareVectorInputPort("contact_point", 3)
        # Read only with normal_feedback "contact".
        self._tip_position = self.DeclareVectorInputPort("tip_position", 3)

        # [d (3), acquisition value, goal index, time above threshold]
        self._state = self.DeclareDiscreteState(6)
        self._path = self.DeclareAbstractState(AbstractValue.Make(np.zeros((0, 3))))
        self.DeclarePeriodicUnrestrictedUpdateEvent(update_period, 0.0, self._update)
        self._update_period = update_period
        if config.kind == "global":
            self._planners = [
                GlobalStrategy(a, horizon=config.horizon) for a in self._acquisitions
            ]
            self.DeclarePeriodicUnrestrictedUpdateEvent(
                config.replan_period, 0.0, self._replan
            )
        if config.kind == "frontier":
            self._frontier = FrontierStrategy(
                radius=config.frontier_radius, z_limit=config.z_limit
            )
            self._memory = self.DeclareAbstractState(
                AbstractValue.Make(_FrontierMemory())
            )
            self.DeclarePeriodicUnrestrictedUpdateEvent(
                config.replan_period, 0.0, self._replan_frontier
            )
        self.DeclareVectorOutputPort(
            "direction",
            3,
            self._calc_direction,
            prerequisites_of_calc={
                self.discrete_state_ticket(self._state),
                self.abstract_state_ticket(self._path),
                self._contact_point.ticket(),
                self._gp_model.ticket(),
            },
        )
        self.DeclareVectorOutputPort(
            "acquisition_value",
            1,
            lambda c, out: out.SetAtIndex(0, c.get_discrete_state(self._state)[3]),
            prerequisites_of_calc={self.discrete_state_ticket(self._state)},
        )
        self.DeclareVectorOutputPort(
            "goal_index",
            1,
            lambda c, out: out.SetAtIndex(0, c.get_discrete_state(self._state)[4]),
            prerequisites_of_calc={self.discrete_state_ticket(self._state)},
        )

    @property
    def num_goals(self) -> int:
        return len(self._acquisitions)

    def _active(self, goal: int):
        return self._acquisitions[min(goal, len(self._acquisitions) - 1)]

    def _update(self, context, state):
        if self._has_surface.Eval(context)[0] < 0.5:
            return EventStatus.DidNothing()
        gp = self._gp_model.Eval(context)
        x = self._contact_point.Eval(context)
        s = context.get_discrete_state(self._state).get_value().copy()
        goal = int(s[4])
        acquisition = self._active(goal)
        value, gradient = acquisition.value_and_gradient(gp, x)
        s[3] = float(value[0])
        finding = self._config.acquisition == "normal_finding"
        if finding and goal >= self.num_goals:
            s[:3] = 0.0  # all goals found: hold still on the last one
            state.get_mutable_discrete_state(self._state).set_value(s)
            return EventStatus.Succeeded()
        in_contact = finding and self._in_contact.Eval(context)[0] > 0.5
        measured = None
        if finding and in_contact and self._config.normal_feedback == "contact":
            m = self._tip_position.Eval(context) - x
            length = float(np.linalg.norm(m))
            if length > 1e-9:
                measured = m / length
                goal_unit = self._goal_units[min(goal, self.num_goals - 1)]
                s[3] = float(measured @ goal_unit)
        # The greedy step (28); for the global strategy it is the fallback.
        # The reversal guard keeps the search from shuttling on a wobbling GP
        # normal. Normal finding drops it near its goal (a >= 0.5): at the
        # maximum of a turning back is right, and the guard would carry the
        # tip past the goal.
        previous = s[:3] if np.any(s[:3]) else None
        normal = gp.normal(x)[0]
        near_goal = finding and s[3] >= NORMAL_FINDING_FREE_TURN
        if measured is not None and self._config.kind == "greedy":
            s[:3] = normal_servo_direction(
                measured,
                goal_unit,
                self._config.alpha,
                full_speed_sine=np.sin(np.radians(self._config.servo_slowdown_deg)),
            )
        else:
            s[:3] = greedy_direction(
                normal,
                gradient[0],
                self._config.alpha,
                previous,
                reversal_cosine=None if near_goal else -0.5,
            )
        if finding:
            if in_contact and s[3] > self._config.converged_value:
                s[5] += self._update_period
            else:
                s[5] = 0.0
            if s[5] >= self._config.converged_time - 1e-9:
                s[4] = goal + 1
                s[5] = 0.0
                # A new goal starts afresh (the reversal guard must not keep
                # the old goal's heading); after the last one, hold still.
                s[:3] = 0.0
        state.get_mutable_discrete_state(self._state).set_value(s)
        return EventStatus.Succeeded()

    def _replan(self, context, state):
        if self._has_surface.Eval(context)[0] < 0.5:
            return EventStatus.DidNothing()
        gp = self._gp_model.Eval(context)
        mesh = extract_surface(
            gp,
            self._workspace,
            float(self._config.plan_resolution),
            with_variance=False,
        )
        if mesh.is_empty:
            return EventStatus.DidNothing()
        x = self._contact_point.Eval(context)
        goal = int(context.get_discrete_state(self._state)[4])
        planner = self._planners[min(goal, len(self._planners) - 1)]
        path = planner.plan(gp, mesh, x)
        state.get_mutable_abstract_state(self._path).set_value(
            planner.receding_horizon(path, self._config.horizon)
        )
        return EventStatus.Succeeded()

    def _replan_frontier(self, context, state):
        if self._has_surface.Eval(context)[0] < 0.5:
            return EventStatus.DidNothing()
        config = self._config
        gp = self._gp_model.Eval(context)
        x = self._contact_point.Eval(context)
        memory = context.get_abstract_state(self._memory).get_value()
        keep = max(1, int(round(config.frontier_recent_time / config.replan_period)))
        counts = (*memory.counts, gp.num_points)[-(keep + 1) :]
        old = counts[0] if len(counts) > keep else 0
        points, values = gp.points, gp.values
        contacts = points[values == 0.0]
        old_contacts = points[:old][values[:old] == 0.0]
        retreading = len(old_contacts) > 0 and bool(
            np.min(np.linalg.norm(old_contacts - x, axis=1)) < config.frontier_radius
        )
        path, target, since, avoid = np.zeros((0, 3)), None, 0.0, memory.avoid
        if retreading:
            mesh = extract_surface(
                gp, self._workspace, float(config.plan_resolution), with_variance=False
            )
            plan = (
                None
                if mesh.is_empty
                else self._frontier.plan(mesh, x, contacts, np.array(avoid))
            )
            if plan is not None:
                now = context.get_time()
                end = plan.path[-1]
                same = memory.target is not None and (
                    np.linalg.norm(end - memory.target) <= config.frontier_radius
                )
                target = memory.target if same else tuple(float(v) for v in end)
                since = memory.since if same else now
                if now - since >= config.frontier_patience - 1e-9:
                    avoid, target = (*avoid, target), None
                else:
                    path = receding_horizon(plan.path, config.horizon)
        state.get_mutable_abstract_state(self._memory).set_value(
            _FrontierMemory(counts=counts, avoid=avoid, target=target, since=since)
        )
        state.get_mutable_abstract_state(self._path).set_value(path)
        return EventStatus.Succeeded()

    def _calc_direction(self, context, output):
        s = context.get_discrete_state(self._state).get_value()
        if self._config.kind in ("global", "frontier"):
            path = context.get_abstract_state(self._path).get_value()
            if len(path) >= 2 and int(s[4]) < self.num_goals:
                x = self._contact_point.Eval(context)
                d = direction_along_path(path, x, self._config.alpha)
                # Only the tangential part moves the tip (16): the planning
                # mesh is a coarse, older surface estimate, so its path can
                # point into or out of the current tangent plane.
                n = self._gp_model.Eval(context).normal(x)[0]
                d = d - (d @ n) * n
                norm = np.linalg.norm(d)
                if norm > 0.25 * self._config.alpha:
                    output.SetFromVector(d * (self._config.alpha / norm))
                    return
            # No path yet, its end is reached, or it leaves the tangent plane
            # (the target is here, or the planning mesh is off): take the
            # greedy step until the next re-plan.
        output.SetFromVector(s[:3])
