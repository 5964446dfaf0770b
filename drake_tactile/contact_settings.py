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

Point contact: Drake's point-pair queries treat a mesh as its convex hull
(a ball floating in the empty middle of the salad bowl is reported 6.5 cm
deep in it), so ``contact_model: point`` is refused on an object whose mesh
is not convex, and ``point_on_convex`` picks point contact on the convex
objects and ``hydroelastic_with_fallback`` on the others. That is a choice
of the simulator from the world's geometry; nothing of it reaches the
robot's controllers or strategies.
"""

from __future__ import annotations

from pydrake.geometry import RoleAssign
from pydrake.multibody.plant import MultibodyPlantConfig

from drake_tactile.scenario import PlantConfig, is_convex

__all__ = [
    "drake_contact_model",
    "multibody_plant_config",
    "set_probe_contact",
]


def drake_contact_model(settings: PlantConfig, obj=None) -> str:
    """Drake's contact model for ``settings.contact_model``: for
    ``point_on_convex``, point contact when ``obj`` (a
    :class:`~drake_tactile.objects.base.GroundTruthObject`) is convex and
    ``hydroelastic_with_fallback`` when not. Plain ``point`` on an object
    that is not convex is refused by scenario validation."""
    model = settings.contact_model
    if model != "point_on_convex":
        return model
    if obj is None:
        raise ValueError("plant.contact_model point_on_convex needs the object")
    return "point" if is_convex(obj) else "hydroelastic_with_fallback"


def multibody_plant_config(
    time_step: float, plant: PlantConfig, obj=None
) -> MultibodyPlantConfig:
    """Drake's plant config from the scenario's time step and ``plant:``
    section (every other field at Drake's default); ``obj`` as in
    :func:`drake_contact_model`."""
    return MultibodyPlantConfig(
        time_step=time_step,
        discrete_contact_approximation=plant.discrete_contact_approximation,
        contact_surface_representation=plant.contact_surface_representation,
        contact_model=drake_contact_model(plant, obj),
    )


def set_probe_contact(plant, scene_graph, probe_body, settings: PlantConfig) -> int:
    """Replaces the resolution hint and the modulus of ``probe_body``'s
    compliant hydroelastic geometries, and the point-contact stiffness and
    the Hunt-Crossley dissipation of all its collision geometries, where
    ``settings`` gives them (None keeps the model's). Call before any
    context of the diagram exists (the tetrahedral mesh is built when the
    role is assigned). Returns how many geometries were changed; raises
    ValueError when the probe has none to change."""
    hydroelastic = {
        "resolution_hint": settings.probe_resolution_hint,
        "hydroelastic_modulus": settings.probe_modulus,
    }
    hydroelastic = {k: float(v) for k, v in hydroelastic.items() if v is not None}
    material = {
        "point_contact_stiffness": settings.probe_point_stiffness,
        "hunt_crossley_dissipation": settings.probe_dissipation,
    }
    material = {k: float(v) for k, v in material.items() if v is not None}
    if not hydroelastic and not material:
        return 0
    inspector = scene_graph.model_inspector()
    changed = compliant_changed = 0
    for geometry_id in plant.GetCollisionGeometriesForBody(probe_body):
        props = inspector.GetProximityProperties(geometry_id)
        compliant = props is not None and props.HasProperty(
            "hydroelastic", "hydroelastic_modulus"
        )
        if props is None or not (material or compliant):
            continue  # rigid, and no point stiffness or dissipation asked
        props = props.__class__(props)
        for key, value in hydroelastic.items() if compliant else ():
            props.UpdateProperty("hydroelastic", key, value)
        for key, value in material.items():
            props.UpdateProperty("material", key, value)
        scene_graph.AssignRole(
            plant.get_source_id(), geometry_id, props, RoleAssign.kReplace
        )
        changed += 1
        compliant_changed += compliant
    if changed == 0 or (hydroelastic and compliant_changed == 0):
        raise ValueError(
            f"plant.probe_*: the probe body '{probe_body.name()}' has no "
            "compliant hydroelastic geometry to change"
        )
    return changed
