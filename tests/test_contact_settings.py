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


def _resting_ball(settings: PlantConfig, floor_point_stiffness: float | None = None):
    """(depth [m], faces of the contact surface) of the ball at rest; under
    point contact (``settings.contact_model``) the faces are None."""
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlant(
        MultibodyPlantConfig(time_step=1e-3, contact_model=settings.contact_model),
        builder,
    )
    ball = plant.AddRigidBody("ball", SpatialInertia.SolidSphereWithMass(MASS, RADIUS))
    soft = ProximityProperties()
    AddCompliantHydroelasticProperties(0.01, 1e6, soft)
    plant.RegisterCollisionGeometry(
        ball, RigidTransform(), Sphere(RADIUS), "ball", _material(soft)
    )
    hard = ProximityProperties()
    AddRigidHydroelasticProperties(0.01, hard)
    if floor_point_stiffness is not None:
        hard.AddProperty("material", "point_contact_stiffness", floor_point_stiffness)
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
    if settings.contact_model == "point":
        assert contacts.num_point_pair_contacts() == 1
        assert contacts.num_hydroelastic_contacts() == 0
        return RADIUS - z, None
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


@pytest.mark.parametrize("stiffness", [2000.0, 8000.0])
def test_probe_point_stiffness_sets_the_depth_of_the_closed_form(stiffness):
    """Under point contact the ball's stiffness k and the floor's k_f act
    in series (Drake combines them as k k_f / (k + k_f)), so at rest the
    depth is m g (1 / k + 1 / k_f)."""
    floor = 1e5
    depth, _ = _resting_ball(
        PlantConfig(
            contact_model="point", probe_point_stiffness=stiffness, probe_dissipation=20
        ),
        floor_point_stiffness=floor,
    )
    expected = MASS * GRAVITY * (1 / stiffness + 1 / floor)
    assert depth == pytest.approx(expected, rel=0.01)


def test_point_on_convex_takes_point_contact_on_convex_objects_only(tmp_path):
    """The box (convex) gets point contact; the salad bowl, whose hollow a
    point query would see as its convex hull, keeps hydroelastic contact;
    the probe's point stiffness and dissipation reach its geometry."""
    settings = [
        "plant.contact_model=point_on_convex",
        "plant.probe_point_stiffness=3000",
        "plant.probe_dissipation=20",
    ]
    models = {}
    for name in ("box_greedy", "pr2_bowl_greedy"):
        scenario = override_scenario(load_scenario(name), settings)
        plant, scene_graph, _, spec, _ = add_robot_in_scene(
            DiagramBuilder(), scenario, scene_dir=tmp_path / name
        )
        models[name] = plant.get_contact_model().name
        (probe,) = plant.GetCollisionGeometriesForBody(spec.tip_body)
        props = scene_graph.model_inspector().GetProximityProperties(probe)
        assert props.GetProperty("material", "point_contact_stiffness") == 3000.0
        assert props.GetProperty("material", "hunt_crossley_dissipation") == 20.0
    assert models == {
        "box_greedy": "kPoint",
        "pr2_bowl_greedy": "kHydroelasticWithFallback",
    }


def test_a_ball_in_the_bowls_hollow_touches_its_convex_hull_under_point_contact(
    tmp_path,
):
    """Why point contact is refused on a hollow object: Drake's point-pair
    query reports a ball floating in the middle of the salad bowl, clear of
    every wall, as deep inside it."""
    from pydrake.geometry import Mesh

    bowl = make_object("salad_bowl")
    lower, upper = bowl.bounds
    centre = 0.5 * (lower + upper)
    assert bowl.signed_distance(centre[None])[0] > RADIUS  # clear of the walls
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlant(
        MultibodyPlantConfig(time_step=1e-3, contact_model="point"), builder
    )
    path = bowl.write_mesh(tmp_path / "bowl.obj")
    plant.RegisterCollisionGeometry(
        plant.world_body(), RigidTransform(), Mesh(str(path)), "bowl",
        CoulombFriction(0.3, 0.3),
    )
    ball = plant.AddRigidBody("ball", SpatialInertia.SolidSphereWithMass(MASS, RADIUS))
    plant.RegisterCollisionGeometry(
        ball, RigidTransform(), Sphere(RADIUS), "ball", CoulombFriction(0.3, 0.3)
    )
    plant.Finalize()
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    plant.SetFreeBodyPose(
        plant.GetMyContextFromRoot(context), ball, RigidTransform(centre)
    )
    query = scene_graph.get_query_output_port().Eval(
        scene_graph.GetMyContextFromRoot(context)
    )
    (pair,) = query.ComputePointPairPenetration()
    assert pair.depth > RADIUS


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
        ("plant.probe_point_stiffness=0", "plant.probe_point_stiffness must be"),
        ("plant.probe_dissipation=-1", "plant.probe_dissipation must be a number"),
    ],
)
def test_bad_plant_values_are_refused(assignment, message):
    with pytest.raises(ScenarioError, match=message):
        override_scenario(load_scenario("box_greedy"), [assignment])
