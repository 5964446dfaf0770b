"""The PR2 from its own description (robot.model: pr2.urdf of
example-robot-data) against our model (models/pr2/pr2.sdf): the same arm,
the real robot's masses, and the same closed loop.

Our model's right arm was written from pr2_facts; the real description must
give the same ball pose at any arm configuration (so every task and limit
of the scenarios means the same), the same limits and effort limits, and it
must differ in the mass matrix (its gripper and products of inertia), or
the option would load our model twice.
"""

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

from drake_tactile.diagram import add_robot_in_scene, build_exploration_diagram
from drake_tactile.robots import pr2
from drake_tactile.robots.description import installed_packages
from drake_tactile.scenario import ScenarioError, load_scenario, override_scenario

pytestmark = pytest.mark.skipif(
    "example-robot-data" not in installed_packages(),
    reason="example-robot-data is not installed (pip install -e '.[robots]')",
)

REAL = f"robot.model={pr2.PR2_URDF_URL}"


def _built(assignments):
    scenario = override_scenario(load_scenario("pr2_bowl_greedy"), assignments)
    plant, _, _, spec, handles = add_robot_in_scene(DiagramBuilder(), scenario)
    return plant, spec, handles


@pytest.fixture(scope="module")
def both():
    return _built([]), _built([REAL])


def test_the_real_arm_puts_the_ball_where_ours_does(both):
    (p0, s0, h0), (p1, s1, h1) = both
    assert p1.num_positions() == p0.num_positions() == 7
    np.testing.assert_allclose(s1.q_nominal, s0.q_nominal, atol=1e-9)  # same start
    for limits in zip(h0.arm_position_limits(), h1.arm_position_limits(), strict=True):
        np.testing.assert_array_equal(*limits)
    np.testing.assert_array_equal(h1.arm_effort_limits(), h0.arm_effort_limits())
    c0, c1 = p0.CreateDefaultContext(), p1.CreateDefaultContext()
    lower, upper = (np.clip(x, -3.0, 3.0) for x in h0.arm_position_limits())
    rng = np.random.default_rng(0)
    for _ in range(200):
        q = rng.uniform(lower, upper)
        h0.set_arm_positions(p0, c0, q)
        h1.set_arm_positions(p1, c1, q)
        for f0, f1 in ((h0.ball_frame, h1.ball_frame), (h0.palm_frame, h1.palm_frame)):
            np.testing.assert_allclose(
                f1.CalcPoseInWorld(c1).GetAsMatrix4(),
                f0.CalcPoseInWorld(c0).GetAsMatrix4(),
                atol=1e-12,
            )
    M0, M1 = p0.CalcMassMatrix(c0), p1.CalcMassMatrix(c1)
    assert np.abs(M1 - M0).max() > 0.01 * np.abs(M0).max()


def test_only_the_ball_touches_on_the_real_robot(both):
    _, (plant, spec, handles) = both
    assert plant.GetCollisionGeometriesForBody(handles.ball_body)
    others = [
        plant.get_body(b).name()
        for b in plant.GetBodyIndices(handles.model_instance)
        if plant.GetCollisionGeometriesForBody(plant.get_body(b))
        and plant.get_body(b).name() != pr2.BALL_BODY
    ]
    assert others == []
    assert plant.GetVisualGeometriesForBody(plant.GetBodyByName("r_upper_arm_link"))


@pytest.mark.slow
def test_the_real_pr2_touches_and_slides_on_the_bowl(tmp_path):
    """pr2_bowl_greedy on the real description, its first 20 s: the ball
    reaches the bowl, keeps contact and stays under 1.5x the force limit."""
    scenario = override_scenario(load_scenario("pr2_bowl_greedy"), [REAL])
    diagram = build_exploration_diagram(scenario, scene_dir=tmp_path)
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    in_contact, forces = [], []
    for k in range(1, 201):
        simulator.AdvanceTo(0.1 * k)
        in_contact.append(diagram.GetOutputPort("in_contact").Eval(context)[0])
        forces.append(diagram.GetOutputPort("max_contact_force").Eval(context)[0])
    first = diagram.GetOutputPort("first_contact_time").Eval(context)[0]
    assert 0.0 < first < 6.0
    after = np.array(in_contact)[int(10 * first) + 10 :]
    assert after.mean() > 0.85
    assert max(forces) < 1.5 * scenario.controller.force_limit


def test_a_description_that_is_no_pr2_is_refused_naming_the_field():
    url = "package://example-robot-data/robots/panda_description/urdf/panda.urdf"
    with pytest.raises(ScenarioError, match="robot.model panda.urdf is no PR2"):
        override_scenario(load_scenario("pr2_bowl_greedy"), [f"robot.model={url}"])
