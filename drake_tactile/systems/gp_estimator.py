"""The 5 Hz loop that turns tactile readings into a GP implicit surface."""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import EventStatus, LeafSystem

from drake_tactile.gpis import GPImplicitSurface
from drake_tactile.scenario import GpConfig
from drake_tactile.surface import SurfaceMesh, learned_surface, uncertainty_measure

__all__ = [
    "FREE_SPACE",
    "GpSurfaceEstimator",
    "ON_SURFACE",
]

ON_SURFACE = 0.0
FREE_SPACE = 1.0


class GpSurfaceEstimator(LeafSystem):
    """Collects the tactile points of each tick and keeps the GP model, eqs. (1)-(7).

    Every ``update_period`` (the paper: 0.2 s) it adds the contact point with
    target 0 when ``in_contact`` is set, and otherwise the tip centre with
    target 1 (free space); with ``tip_free_space_in_contact`` a contact also
    adds the tip centre, with target ``tip_free_space_target``. The model
    lives in abstract state as a cheap copy-on-write snapshot (see
    :meth:`GPImplicitSurface.copy`); readers of ``gp_model`` must never
    mutate it.

    Every ``surface_period`` it extracts the zero level set (marching cubes)
    and the uncertainty measure (8), on the parts a contact came within
    ``touched_part_radius`` of when that is set (surface.touched_parts);
    ``uncertainty`` is NaN until a surface
    exists, and ``surface_version`` counts the extractions (readers use it to
    tell a new surface from the last one: port values are copies).

    .. pydrake_system::

        name: GpSurfaceEstimator
        input_ports:
        - in_contact
        - contact_point
        - tip_position
        output_ports:
        - gp_model
        - num_points
        - has_surface
        - surface_mesh
        - uncertainty
        - surface_version
    """

    def __init__(self, *, config: GpConfig):
        super().__init__()
        self._config = config
        self._bounds = np.array([config.workspace_lower, config.workspace_upper])
        self._in_contact = self.DeclareVectorInputPort("in_contact", 1)
        self._contact_point = self.DeclareVectorInputPort("contact_point", 3)
        self._tip_position = self.DeclareVectorInputPort("tip_position", 3)

        model = GPImplicitSurface(**config.model_params())
        self._model = self.DeclareAbstractState(AbstractValue.Make(model))
        self._surface = self.DeclareAbstractState(
            AbstractValue.Make((SurfaceMesh.empty(), float("nan"), 0))
        )
        self.DeclarePeriodicUnrestrictedUpdateEvent(
            config.update_period, 0.0, self._add_observation
        )
        self.DeclarePeriodicUnrestrictedUpdateEvent(
            config.surface_period, config.surface_period, self._extract
        )
        self.DeclareStateOutputPort("gp_model", self._model)
        model_ticket = {self.abstract_state_ticket(self._model)}
        self.DeclareVectorOutputPort(
            "num_points",
            1,
            lambda context, out: out.SetAtIndex(
                0, self._model_value(context).num_points
            ),
            prerequisites_of_calc=model_ticket,
        )
        self.DeclareVectorOutputPort(
            "has_surface",
            1,
            lambda context, out: out.SetAtIndex(
                0, float(self._has_surface(self._model_value(context)))
            ),
            prerequisites_of_calc=model_ticket,
        )
        self.DeclareAbstractOutputPort(
            "surface_mesh",
            lambda: AbstractValue.Make(SurfaceMesh.empty()),
            lambda context, out: out.set_value(self._surface_value(context)[0]),
            prerequisites_of_calc={self.abstract_state_ticket(self._surface)},
        )
        self.DeclareVectorOutputPort(
            "uncertainty",
            1,
            lambda context, out: out.SetAtIndex(0, self._surface_value(context)[1]),
            prerequisites_of_calc={self.abstract_state_ticket(self._surface)},
        )
        self.DeclareVectorOutputPort(
            "surface_version",
            1,
            lambda context, out: out.SetAtIndex(0, self._surface_value(context)[2]),
            prerequisites_of_calc={self.abstract_state_ticket(self._surface)},
        )

    def set_observations(self, context, points, values) -> None:
        """Starts the model in ``context`` from earlier observations (a
        resumed run): points (k, 3) with targets (k,), in their order."""
        model = self._model_value(context).copy()
        model.add(np.asarray(points, dtype=float), np.asarray(values, dtype=float))
        context.get_mutable_abstract_state(self._model).set_value(model)

    def _model_value(self, context) -> GPImplicitSurface:
        return context.get_abstract_state(self._model).get_value()

    @staticmethod
    def _has_surface(model: GPImplicitSurface) -> bool:
        """Whether any on-surface point has been observed."""
        return bool(np.any(np.asarray(model.values) == ON_SURFACE))

    def _surface_value(self, context):
        return context.get_abstract_state(self._surface).get_value()

    def _add_observation(self, context, state):
        tip = self._tip_position.Eval(context)
        if self._in_contact.Eval(context)[0] > 0.5:
            points, targets = [self._contact_point.Eval(context)], [ON_SURFACE]
            if self._config.tip_free_space_in_contact:
                points.append(tip)
                targets.append(float(self._config.tip_free_space_target))
        else:
            points, targets = [tip], [FREE_SPACE]
        points = np.reshape(points, (-1, 3))
        if not np.all(np.isfinite(points)):
            raise ValueError(f"non-finite tactile observation {points.tolist()}")
        model = self._model_value(context).copy()
        model.add(points, np.array(targets))
        state.get_mutable_abstract_state(self._model).set_value(model)
        return EventStatus.Succeeded()

    def _extract(self, context, state):
        model = self._model_value(context)
        if not self._has_surface(model):
            return EventStatus.DidNothing()
        mesh = learned_surface(
            model,
            self._bounds,
            float(self._config.surface_resolution),
            touched_part_radius=self._config.touched_part_radius,
        )
        version = self._surface_value(context)[2] + 1
        u = uncertainty_measure(mesh) if not mesh.is_empty else np.nan
        value = (mesh, u, version)
        state.get_mutable_abstract_state(self._surface).set_value(value)
        return EventStatus.Succeeded()
