"""The scenario's plant: section reaches Drake's plant, in a real Simulator.

A compliant hydroelastic ball (the probe's 3 cm radius) rests on a rigid
floor under its weight. Hydroelastic theory gives its depth in closed form:
the compliant sphere's pressure E (R - |x|) / R integrated over the disc
where it meets the plane is F = pi E d^2 for a small depth d, so
d = sqrt(m g / (pi E)). The modulus the section sets must move the depth by
that law, a finer resolution hint must give a finer contact surface, and
the decimated contact mesh must be what the plant touches.
"""

import numpy as np
import pytest
from pydrake.geometry import (
    AddCompliantHydroelasticProperties,
    AddContactMaterial,
    AddRigidHydroelasticProperties,
    Box,
    ProximityProperties,
    Role,
    Sphere,
)
from pydrake.math import RigidTransform
from pydrake.multibody.plant import (
    AddMultibodyPlant,
    CoulombFriction,
    MultibodyPlantConfig,
)
from pydrake.multibody.tree import SpatialInertia
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

from drake_tactile.contact_settings import multibody_plant_config, set_probe_contact
from drake_tactile.diagram import add_robot_in_scene
from drake_tactile.objects import make_object
from drake_tactile.scenario import (
    PlantConfig,
    ScenarioError,
    load_scenario,
    override_scenario,
)
from drake_tactile.scene import decimated_mesh

RADIUS = 0.03
MASS = 0.3
GRAVITY = 9.81


def _material(props):
    AddContactMaterial(
        dissipation=5.0, friction=CoulombFriction(0.3, 0.3), properties=props
    )
    return props


def _resting_ball(settings: PlantConfig):
    """(depth [m], faces of the contact surface) of the ball at rest."""
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlant(
        MultibodyPlantConfig(time_step=1e-3), builder
    )
    ball = plant.AddRigidBody("ball", SpatialInertia.SolidSphereWithMass(MASS, RADIUS))
    soft = ProximityProperties()
    AddCompliantHydroelasticProperties(0.01, 1e6, soft)
    plant.RegisterCollisionGeometry(
        ball, RigidTransform(), Sphere(RADIUS), "ball", _material(soft)
    )
    hard = ProximityProperties()
    AddRigidHydroelasticProperties(0.01, hard)
    plant.RegisterCollisionGeometry(
        plant.world_body(),
        RigidTransform([0, 0, -0.05]),
        Box(1, 1, 0.1),
        "floor",
        _material(hard),
    )
    plant.Finalize()
    set_probe_contact(plant, scene_graph, ball, settings)
    simulator = Simulator(builder.Build())
    context = plant.GetMyContextFromRoot(simulator.get_mutable_context())
    plant.SetFreeBodyPose(context, ball, RigidTransform([0, 0, RADIUS]))
    simulator.AdvanceTo(1.5)
    z = plant.EvalBodyPoseInWorld(context, ball).translation()[2]
    contacts = plant.get_contact_results_output_port().Eval(context)
    assert contacts.num_hydroelastic_contacts() == 1
    faces = contacts.hydroelastic_contact_info(0).contact_surface().num_faces()
    return RADIUS - z, faces


@pytest.mark.parametrize("modulus", [1e6, 4e6])
def test_probe_modulus_sets_the_depth_of_the_closed_form(modulus):
    depth, _ = _resting_ball(
        PlantConfig(probe_modulus=modulus, probe_resolution_hint=0.005)
    )
    expected = np.sqrt(MASS * GRAVITY / (np.pi * modulus))
    assert depth == pytest.approx(expected, rel=0.15)


def test_finer_probe_resolution_gives_a_finer_contact_surface():
    coarse = _resting_ball(PlantConfig(probe_resolution_hint=0.03))[1]
    fine = _resting_ball(PlantConfig(probe_resolution_hint=0.005))[1]
    assert fine > 3 * coarse


def test_no_probe_fields_leave_the_geometry_alone():
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlant(
        MultibodyPlantConfig(time_step=1e-3), builder
    )
    ball = plant.AddRigidBody("ball", SpatialInertia.SolidSphereWithMass(1, 0.1))
    plant.Finalize()
    assert set_probe_contact(plant, scene_graph, ball, PlantConfig()) == 0
    with pytest.raises(ValueError, match="no compliant hydroelastic geometry"):
        set_probe_contact(plant, scene_graph, ball, PlantConfig(probe_modulus=2e6))


def test_defaults_are_drakes_own():
    """A scenario without plant: runs with Drake's defaults, so it stays
    bit-identical to the runs before the section existed."""
    config = multibody_plant_config(1e-3, PlantConfig())
    assert config.__repr__() == MultibodyPlantConfig(time_step=1e-3).__repr__()


def test_the_section_reaches_the_plant(tmp_path):
    scenario = override_scenario(
        load_scenario("pr2_bowl_greedy"),
        [
            "plant.discrete_contact_approximation=similar",
            "plant.probe_modulus=2.5e6",
            "plant.object_contact_triangles=400",
        ],
    )
    builder = DiagramBuilder()
    plant, scene_graph, _, spec, _ = add_robot_in_scene(
        builder, scenario, scene_dir=tmp_path
    )
    assert plant.get_discrete_contact_approximation().name == "kSimilar"
    inspector = scene_graph.model_inspector()
    (probe,) = plant.GetCollisionGeometriesForBody(spec.tip_body)
    props = inspector.GetProximityProperties(probe)
    assert props.GetProperty("hydroelastic", "hydroelastic_modulus") == 2.5e6
    (contact,) = plant.GetCollisionGeometriesForBody(plant.GetBodyByName("object"))
    assert str(inspector.GetShape(contact).source().path()).endswith(
        "object_contact.obj"
    )
    (visual,) = plant.GetVisualGeometriesForBody(plant.GetBodyByName("object"))
    assert str(inspector.GetShape(visual).source().path()).endswith("object.obj")
    assert inspector.GetProperties(visual, Role.kIllustration) is not None


def test_decimated_mesh_is_closed_and_close_to_the_full_one():
    import igl

    V, F = make_object("salad_bowl").triangle_mesh()
    U, G = decimated_mesh(V, F, 800)
    assert len(G) <= 800 < len(F)
    boundary = igl.boundary_facets(np.asfortranarray(G, dtype=np.int32))[0]
    assert len(boundary) == 0  # closed: every edge shared by two triangles
    distance, _, _ = igl.point_mesh_squared_distance(U, V, F)
    assert np.sqrt(distance.max()) < 0.01
    assert decimated_mesh(V, F, len(F))[1] is F


@pytest.mark.parametrize(
    "assignment, message",
    [
        ("plant.discrete_contact_approximation=fast", "unknown plant.discrete"),
        ("plant.contact_model=soft", "unknown plant.contact_model"),
        ("plant.contact_surface_representation=quad", "unknown plant.contact_surf"),
        ("plant.probe_resolution_hint=0", "plant.probe_resolution_hint must be"),
        ("plant.probe_modulus=-1", "plant.probe_modulus must be"),
        ("plant.object_contact_triangles=2", "plant.object_contact_triangles must"),
    ],
)
def test_bad_plant_values_are_refused(assignment, message):
    with pytest.raises(ScenarioError, match=message):
        override_scenario(load_scenario("box_greedy"), [assignment])
