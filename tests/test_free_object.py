"""Free objects (``object.free``): a body resting on its support.

In a real Simulator with the scene's own geometry (the object's mesh for
the probe, its compliant hull on the rigid support): at rest it stays at
rest; pushed sideways at its centre of mass it holds below Coulomb's
limit mu m g and slides above it, with the acceleration (F - mu m g) / m
of the closed form; its inertia is the solid's; a run reports its motion.
"""

import json

import numpy as np
import pytest
from pydrake.multibody.math import SpatialForce
from pydrake.multibody.plant import (
    AddMultibodyPlant,
    ExternallyAppliedSpatialForce,
    MultibodyPlantConfig,
)
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

from drake_tactile.objects import make_object
from drake_tactile.run import run
from drake_tactile.scenario import ScenarioError, load_scenario, override_scenario
from drake_tactile.scene import (
    FREE_JOINT,
    add_free_object_joint,
    add_scene,
    filter_free_object_contact,
    free_body_inertia,
    support_hull,
)

GRAVITY = 9.81
SIZE = (0.20, 0.15, 0.10)


def _box():
    # The robust_pr2 sweep's box, standing on a table at 0.52 m.
    return make_object(
        "box", size=list(SIZE), position=[0.55, -0.19, 0.57], on_support=True
    )


def _resting(mass, friction, push=0.0, seconds=1.0, tmp_path=None):
    """The box's centre-of-mass displacement [m] and rotation [rad] after
    ``seconds`` under a horizontal force ``push`` [N] along +x at its
    centre of mass, starting at rest where the scene puts it."""
    obj = _box()
    body_inertia = free_body_inertia(*obj.triangle_mesh(), mass=mass, density=None)
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlant(
        MultibodyPlantConfig(time_step=1e-3), builder
    )
    add_scene(plant, obj, tmp_path, friction=friction, free_body=body_inertia)
    joint = add_free_object_joint(plant, body_inertia)
    plant.Finalize()
    filter_free_object_contact(plant, scene_graph)
    diagram = builder.Build()
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    plant_context = plant.GetMyContextFromRoot(context)
    force = ExternallyAppliedSpatialForce()
    force.body_index = plant.GetBodyByName("object").index()
    force.p_BoBq_B = np.zeros(3)  # the body's origin is its centre of mass
    force.F_Bq_W = SpatialForce(np.zeros(3), [push, 0.0, 0.0])
    plant.get_applied_spatial_force_input_port().FixValue(plant_context, [force])
    simulator.AdvanceTo(seconds)
    return joint.get_translation(plant_context), joint.get_angles(plant_context)


def test_a_free_object_at_rest_stays_at_rest(tmp_path):
    shift, angles = _resting(mass=1.0, friction=0.3, seconds=3.0, tmp_path=tmp_path)
    assert np.linalg.norm(shift) < 1e-4
    assert np.max(np.abs(angles)) < np.radians(0.05)


@pytest.mark.parametrize("friction", [0.3, 0.8])
def test_it_holds_below_the_friction_limit_and_slides_above(tmp_path, friction):
    # A quarter second: the box slides 3-8 cm, well inside the support
    # (which reaches 25 cm past it; off its edge the box would tip).
    mass, seconds = 1.5, 0.25
    limit = friction * mass * GRAVITY
    held, _ = _resting(mass, friction, 0.8 * limit, seconds, tmp_path / "held")
    assert abs(held[0]) < 1e-3
    push = 1.3 * limit
    slid, angles = _resting(mass, friction, push, seconds, tmp_path / "slid")
    expected = 0.5 * (push - limit) / mass * seconds**2
    assert slid[0] == pytest.approx(expected, rel=0.05)
    assert abs(slid[1]) < 0.1 * expected
    assert np.max(np.abs(angles)) < np.radians(1.0)


def test_inertia_is_the_solid_boxs():
    mass = 2.0
    body = free_body_inertia(*_box().triangle_mesh(), mass=mass, density=None)
    a, b, c = SIZE
    assert body.mass == pytest.approx(mass)
    np.testing.assert_allclose(body.com, [0.55, -0.19, 0.57], atol=1e-9)
    expected = mass / 12 * np.array([b * b + c * c, a * a + c * c, a * a + b * b])
    np.testing.assert_allclose(np.diag(body.inertia), expected, rtol=1e-6)
    density = free_body_inertia(*_box().triangle_mesh(), mass=None, density=500.0)
    assert density.mass == pytest.approx(500.0 * a * b * c)


def test_the_support_hull_keeps_the_lowest_points_and_few_corners():
    V, _ = make_object(
        "salad_bowl", diameter=0.30, height=0.09, position=[0.55, -0.19, 0.52]
    ).triangle_mesh()
    corners, faces = support_hull(V, max_vertices=64)
    assert len(corners) <= 64
    assert corners[:, 2].min() == pytest.approx(V[:, 2].min())
    # Closed and outward: the divergence theorem's volume is positive.
    a, b, c = (corners[faces[:, k]] for k in range(3))
    assert np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6 > 0


@pytest.mark.slow
def test_a_run_reports_the_objects_motion(tmp_path):
    scenario = override_scenario(
        load_scenario("pr2_bowl_greedy"),
        [
            "object.free=true",
            "object.mass=3",
            "object.friction=0.8",
            "stop.max_sim_time=6",
        ],
    )
    record = run(scenario, tmp_path / "heavy", progress=False)
    motion = record["summary"]["object_motion"]
    # A 3 kg bowl with mu 0.8 does not move under the 3 N probe.
    assert motion["max_displacement_m"] < 0.005
    assert motion["max_rotation_deg"] < 2.0
    written = json.loads((tmp_path / "heavy" / "run.json").read_text())
    assert written["summary"]["object_motion"] == motion
    light = override_scenario(
        scenario, ["object.mass=0.3", "object.friction=0.3", "stop.max_sim_time=8"]
    )
    moved = run(light, tmp_path / "light", progress=False)["summary"]
    # A 0.3 kg one does, and the run still ends and is scored.
    assert moved["object_motion"]["max_displacement_m"] > 0.005 or (
        moved["object_motion"]["max_rotation_deg"] > 2.0
    )
    assert moved["stop_reason"] == "time budget"


def test_a_welded_object_has_no_free_joint_or_motion(tmp_path):
    scenario = override_scenario(
        load_scenario("pr2_bowl_greedy"), ["stop.max_sim_time=0.4"]
    )
    record = run(scenario, tmp_path, progress=False)
    assert "object_motion" not in record["summary"]
    from drake_tactile.diagram import build_exploration_diagram

    for free in (False, True):
        s = override_scenario(scenario, [f"object.free={str(free).lower()}"])
        plant = build_exploration_diagram(s, scene_dir=tmp_path / str(free))
        plant = plant.GetSubsystemByName("plant")
        assert plant.HasJointNamed(FREE_JOINT) == free
        assert plant.num_positions() == plant.num_velocities()


@pytest.mark.parametrize(
    "assignment, message",
    [
        (["object.mass=2"], "object.mass is for a free object"),
        (
            ["object.free=true", "object.mass=-1"],
            "object.mass must be a number in [0.01, 1000]",
        ),
        (
            ["object.free=true", "object.mass=1", "object.density=500"],
            "both given",
        ),
        (["object.friction=0"], "object.friction must be a number in (0, 2]"),
        (
            [
                "object.free=true",
                "faults.nudge_offset=[0.01, 0, 0]",
                "faults.nudge_time=1",
                "faults.nudge_duration=0.5",
            ],
            "leave the nudge out",
        ),
    ],
)
def test_bad_free_object_values_are_refused(assignment, message):
    with pytest.raises(ScenarioError) as info:
        override_scenario(load_scenario("pr2_bowl_greedy"), assignment)
    assert message in str(info.value)


def test_a_floating_object_cannot_be_free():
    with pytest.raises(ScenarioError) as info:
        override_scenario(load_scenario("sphere_greedy"), ["object.free=true"])
    assert "stands on a support" in str(info.value)


def test_a_run_ends_when_the_object_falls_off_or_tips_over():
    from drake_tactile.run import OBJECT_FELL, OBJECT_TIPPED, ObjectMotion

    motion, depth = ObjectMotion(), 0.04  # the centre of mass 4 cm up
    assert motion.stop_reason(np.zeros(6), depth) is None
    assert motion.stop_reason(np.array([0.3, 0, -0.03, 0, 0, 3.0]), depth) is None
    assert motion.stop_reason(np.array([0, 0, -0.05, 0, 0, 0]), depth) == OBJECT_FELL
    tilt = np.radians(59.0)
    assert motion.stop_reason(np.array([0, 0, 0, tilt, 0, 0]), depth) is None
    tipped = np.array([0, 0, 0, 0, np.radians(61.0), 0])
    assert motion.stop_reason(tipped, depth) == OBJECT_TIPPED
    # Tilted by roll and pitch together: cos(roll) cos(pitch) < cos(60 deg)
    # (46 deg each: 0.483 < 0.5).
    both = np.radians(46.0)
    assert motion.stop_reason(np.array([0, 0, 0, both, both, 0]), depth) == (
        OBJECT_TIPPED
    )
    # A tall object toppled onto its support has dropped and tilted: tipped.
    toppled = np.array([0, 0, -0.15, np.radians(90.0), 0, 0])
    assert motion.stop_reason(toppled, 0.2) == OBJECT_TIPPED


@pytest.mark.parametrize(
    "assignment, message",
    [
        (["strategy.kind=random_probing"], "object.free is for a sliding run"),
        (["controller.compliance_mode=cartesian"], "use 'joint' with object.free"),
        (["object.mass=5000"], "object.mass must be a number in [0.01, 1000]"),
        (["object.mass=null", "object.density=1e-9"], "object.density must be"),
    ],
)
def test_free_object_combinations_that_cannot_work_are_refused(assignment, message):
    with pytest.raises(ScenarioError) as info:
        override_scenario(
            load_scenario("pr2_bowl_greedy"), ["object.free=true", *assignment]
        )
    assert message in str(info.value)
