"""The plant's contact settings: the scenario's ``plant:`` section applied.

Drake's ``MultibodyPlantConfig`` carries the contact solver, the contact
model and the surface representation; the probe's hydroelastic properties
(its tetrahedral mesh's resolution hint and its modulus) are replaced on
the probe's collision geometry after the robot is added. The object's
decimated contact mesh is :func:`drake_tactile.scene.add_scene`'s.

Only the probe is compliant hydroelastic; the object and the table are
rigid hydroelastic, and no robot link has a proximity role (every robot
module gives collision only to the probe), so the table cannot be spared
any contact query: only the probe touches it already.
"""

from __future__ import annotations

from pydrake.geometry import RoleAssign
from pydrake.multibody.plant import MultibodyPlantConfig

from drake_tactile.scenario import PlantConfig

__all__ = [
    "multibody_plant_config",
    "set_probe_contact",
]


def multibody_plant_config(
    time_step: float, plant: PlantConfig
) -> MultibodyPlantConfig:
    """Drake's plant config from the scenario's time step and ``plant:``
    section (every other field at Drake's default)."""
    return MultibodyPlantConfig(
        time_step=time_step,
        discrete_contact_approximation=plant.discrete_contact_approximation,
        contact_surface_representation=plant.contact_surface_representation,
        contact_model=plant.contact_model,
    )


def set_probe_contact(plant, scene_graph, probe_body, settings: PlantConfig) -> int:
    """Replaces the resolution hint and the modulus of ``probe_body``'s
    compliant hydroelastic geometries where ``settings`` gives them (None
    keeps the model's). Call before any context of the diagram exists (the
    tetrahedral mesh is built when the role is assigned). Returns how many
    geometries were changed; raises ValueError when the probe has none."""
    changes = {
        "resolution_hint": settings.probe_resolution_hint,
        "hydroelastic_modulus": settings.probe_modulus,
    }
    changes = {k: float(v) for k, v in changes.items() if v is not None}
    if not changes:
        return 0
    inspector = scene_graph.model_inspector()
    changed = 0
    for geometry_id in plant.GetCollisionGeometriesForBody(probe_body):
        props = inspector.GetProximityProperties(geometry_id)
        if props is None or not props.HasProperty(
            "hydroelastic", "hydroelastic_modulus"
        ):
            continue  # not compliant: a rigid geometry has no modulus
        props = props.__class__(props)
        for key, value in changes.items():
            props.UpdateProperty("hydroelastic", key, value)
        scene_graph.AssignRole(
            plant.get_source_id(), geometry_id, props, RoleAssign.kReplace
        )
        changed += 1
    if changed == 0:
        raise ValueError(
            f"plant.probe_*: the probe body '{probe_body.name()}' has no "
            "compliant hydroelastic geometry to change"
        )
    return changed
