"""The PR2 model (models/pr2/pr2.sdf) and drake_tactile.robots.pr2, on real Drake.

Numbers checked against the PR2 facts (docs/pr2_model.md).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from pydrake.geometry import (
    AddRigidHydroelasticProperties,
    Box,
    ProximityProperties,
    Role,
)
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph, MultibodyPlant
from pydrake.systems.analysis import Simulator
from pydrake.systems.controllers import PidController
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, LogVectorOutput

from drake_tactile.robots import pr2

REPO = Path(__file__).resolve().parent.parent

# joint: (lower, upper, velocity, effort, damping); None = continuous.
RIGHT_ARM_TABLE = {
    "r_shoulder_pan_joint": (-2.2853981634, 0.714601836603, 2.088, 30, 10),
    "r_shoulder_lift_joint": (-0.5236, 1.3963, 2.082, 30, 10),
    "r_upper_arm_roll_joint": (-3.9, 0.8, 3.27, 30, 0.1),
    "r_elbow_flex_joint": (-2.3213, 0.0, 3.3, 30, 1),
    "r_forearm_roll_joint": (None, None, 3.6, 30, 0.1),
    "r_wrist_flex_joint": (-2.094, 0.0, 3.078, 10, 0.1),
    "r_wrist_roll_joint": (None, None, 3.6, 10, 0.1),
}
# Ball centre over the bowl: 10 cm above the rim for the IK test, and 7 cm
# above it (tool frame near z = 0.65) for the hold test.
BALL_ABOVE_RIM = (*pr2.BOWL_CENTER_XY, pr2.BOWL_RIM_Z + 0.10)
BALL_HOLD = (*pr2.BOWL_CENTER_XY, 0.68)


def _raw_plant():
    """The model parsed as is, through the package URL (floating base)."""
    plant = MultibodyPlant(time_step=1e-3)
    parser = Parser(plant)
    parser.package_map().AddPackageXml(str(REPO / "models" / "package.xml"))
    (instance,) = parser.AddModels(url="package://drake_tactile/pr2/pr2.sdf")
    return plant, instance


def _pr2_plant(**kwargs):
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, time_step=1e-3)
    handles = pr2.add_pr2(plant, Parser(plant), **kwargs)
    return builder, plant, scene_graph, handles


@pytest.fixture(scope="module")
def exploration():
    """Finalized plant in the exploration set-up (torso 0.10, base at origin)."""
    _, plant, scene_graph, handles = _pr2_plant()
    plant.Finalize()
    return plant, scene_graph, handles


def test_model_parses_with_the_tabled_joints():
    plant, instance = _raw_plant()
    names = {plant.get_joint(i).name() for i in plant.GetJointIndices()}
    expected = {
        pr2.TORSO_JOINT,
        *pr2.HEAD_JOINTS,
        *pr2.RIGHT_ARM_JOINTS,
        *pr2.LEFT_ARM_JOINTS,
    }
    assert expected <= names
    actuated = {
        plant.get_joint_actuator(i).joint().name(): plant.get_joint_actuator(i)
        for i in plant.GetJointActuatorIndices()
    }
    # Every movable joint has an actuator with its effort limit.
    assert set(actuated) == expected
    for name, (lower, upper, velocity, effort, damping) in RIGHT_ARM_TABLE.items():
        joint = plant.GetJointByName(name, instance)
        assert joint.type_name() == "revolute"
        if lower is None:
            assert joint.position_lower_limits()[0] == -math.inf
            assert joint.position_upper_limits()[0] == math.inf
        else:
            assert joint.position_lower_limits()[0] == pytest.approx(lower)
            assert joint.position_upper_limits()[0] == pytest.approx(upper)
        assert joint.velocity_upper_limits()[0] == pytest.approx(velocity)
        assert joint.velocity_lower_limits()[0] == pytest.approx(-velocity)
        assert joint.default_damping_vector()[0] == pytest.approx(damping)
        assert actuated[name].effort_limit() == pytest.approx(effort)
        left = plant.GetJointByName("l" + name[1:], instance)
        assert actuated[left.name()].effort_limit() == pytest.approx(effort)
    torso = plant.GetJointByName(pr2.TORSO_JOINT, instance)
    assert torso.type_name() == "prismatic"
    assert torso.position_lower_limits()[0] == pytest.approx(0.0)
    assert torso.position_upper_limits()[0] == pytest.approx(0.31)
    assert actuated[pr2.TORSO_JOINT].effort_limit() == pytest.approx(10000)
    # The left arm mirrors the right: shoulder pan limits are reflected.
    l_pan = plant.GetJointByName("l_shoulder_pan_joint", instance)
    assert l_pan.position_lower_limits()[0] == pytest.approx(-0.714601836603)
    assert l_pan.position_upper_limits()[0] == pytest.approx(2.2853981634)
    mass = plant.GetBodyByName("r_upper_arm_link", instance).default_mass()
    assert mass == pytest.approx(6.018)


def test_forward_kinematics_at_zero_matches_the_facts():
    _, plant, _, handles = _pr2_plant(torso_height=0.0, right_arm_positions=[0] * 7)
    plant.Finalize()
    context = plant.CreateDefaultContext()

    def p(name):
        return plant.GetFrameByName(name).CalcPoseInWorld(context).translation()

    np.testing.assert_allclose(
        p("base_link"), [0, 0, 0.051], atol=1e-9
    )  # base_footprint -> base_link
    np.testing.assert_allclose(
        p("r_shoulder_pan_link"), [-0.05, -0.188, 0.7907], atol=1e-4
    )
    np.testing.assert_allclose(p("l_shoulder_pan_link")[1], 0.188, atol=1e-9)
    assert p("r_elbow_flex_link")[0] == pytest.approx(0.45, abs=1e-4)
    assert p("r_wrist_roll_link")[0] == pytest.approx(0.771, abs=1e-4)
    tool = handles.tool_frame.CalcPoseInWorld(context).translation()
    np.testing.assert_allclose(tool, [0.951, -0.188, 0.7907], atol=1e-4)
    ball = handles.ball_frame.CalcPoseInWorld(context).translation()
    np.testing.assert_allclose(ball, [0.771 + pr2.BALL_OFFSET, -0.188, 0.790675])


def test_shoulder_lift_positive_lowers_the_tool(exploration):
    plant, _, handles = exploration
    context = plant.CreateDefaultContext()
    handles.set_arm_positions(plant, context, np.zeros(7))
    z0 = handles.tool_frame.CalcPoseInWorld(context).translation()[2]
    handles.set_arm_positions(plant, context, [0, 0.3, 0, 0, 0, 0, 0])
    z1 = handles.tool_frame.CalcPoseInWorld(context).translation()[2]
    assert z1 < z0 - 0.1
    handles.set_arm_positions(plant, context, [0, 0, 0, -0.3, 0, 0, 0])
    assert handles.tool_frame.CalcPoseInWorld(context).translation()[2] > z0 + 0.05


def test_add_pr2_leaves_only_the_right_arm_movable(exploration):
    plant, _, handles = exploration
    assert plant.num_positions() == 7
    assert plant.num_actuated_dofs() == 7
    assert [j.name() for j in handles.arm_joints] == list(pr2.RIGHT_ARM_JOINTS)
    np.testing.assert_array_equal(handles.arm_actuation_indices(), np.arange(7))
    np.testing.assert_allclose(
        handles.arm_effort_limits(), [v[3] for v in RIGHT_ARM_TABLE.values()]
    )
    # The torso, head and left-arm joints became welds with the same names.
    torso = plant.GetJointByName(pr2.TORSO_JOINT)
    assert torso.type_name() == "weld"
    context = plant.CreateDefaultContext()
    z = plant.GetFrameByName("r_shoulder_pan_link").CalcPoseInWorld(context)
    assert z.translation()[2] == pytest.approx(0.790675 + 0.10)
    assert plant.GetJointByName("l_elbow_flex_joint").type_name() == "weld"
    assert handles.held_joints == ()


def test_only_the_ball_collides_and_it_is_compliant_hydroelastic(exploration):
    plant, scene_graph, handles = exploration
    ball = handles.ball_frame.CalcPoseInWorld(
        plant.CreateDefaultContext()
    ).translation()
    inspector = scene_graph.model_inspector()
    proximity = inspector.GetAllGeometryIds(Role.kProximity)
    assert proximity == [handles.ball_geometry]
    props = inspector.GetProximityProperties(handles.ball_geometry)
    assert props.GetProperty("hydroelastic", "hydroelastic_modulus") == pytest.approx(
        1e6
    )
    assert props.GetProperty("hydroelastic", "resolution_hint") == pytest.approx(0.01)
    assert props.GetProperty("material", "hunt_crossley_dissipation") == pytest.approx(
        5
    )
    friction = props.GetProperty("material", "coulomb_friction")
    assert friction.dynamic_friction() == pytest.approx(0.3)
    assert inspector.GetShape(handles.ball_geometry).radius() == pytest.approx(0.03)

    # Compliant: against a rigid hydroelastic slab it yields a contact surface
    # (rigid-rigid would fall back to a point pair).
    builder2, plant2, scene_graph2, handles2 = _pr2_plant()
    slab = ProximityProperties()
    AddRigidHydroelasticProperties(0.01, slab)
    top = ball[2] - 0.03 + 0.005
    plant2.RegisterCollisionGeometry(
        plant2.world_body(),
        RigidTransform([ball[0], ball[1], top - 0.05]),
        Box(0.3, 0.3, 0.1),
        "slab",
        slab,
    )
    plant2.Finalize()
    diagram = builder2.Build()
    root = diagram.CreateDefaultContext()
    query = scene_graph2.get_query_output_port().Eval(
        scene_graph2.GetMyContextFromRoot(root)
    )
    surfaces, pairs = query.ComputeContactSurfacesWithFallback(
        plant2.get_contact_surface_representation()
    )
    assert len(surfaces) == 1 and len(pairs) == 0
    assert handles2.ball_geometry in (surfaces[0].id_M(), surfaces[0].id_N())


def test_ik_reaches_ten_centimetres_above_the_bowl_rim(exploration):
    plant, _, handles = exploration
    context = plant.CreateDefaultContext()
    q = pr2.solve_arm_ik_for_ball(plant, context, BALL_ABOVE_RIM)
    lower, upper = handles.arm_position_limits()
    assert np.all(q >= lower) and np.all(q <= upper)
    handles.set_arm_positions(plant, context, q)
    ball = handles.ball_frame.CalcPoseInWorld(context).translation()
    np.testing.assert_allclose(ball, BALL_ABOVE_RIM, atol=1e-3)
    approach = handles.palm_frame.CalcPoseInWorld(context).rotation().col(0)
    assert math.degrees(math.acos(-approach[2])) < 30.0
    # The shipped posture over the bowl is this solution.
    handles.set_arm_positions(plant, context, pr2.RIGHT_ARM_OVER_BOWL)
    ball = handles.ball_frame.CalcPoseInWorld(context).translation()
    np.testing.assert_allclose(ball, BALL_ABOVE_RIM, atol=2e-3)


def test_without_counterbalance_the_shoulder_needs_more_than_its_limit(exploration):
    plant, _, handles = exploration
    context = plant.CreateDefaultContext()
    q = pr2.solve_arm_ik_for_ball(plant, context, BALL_HOLD)
    handles.set_arm_positions(plant, context, q)
    tau = pr2.static_arm_torque(plant, context, handles)
    assert abs(tau[1]) > 30.0  # shoulder lift, limit 30 N m (facts: 34-44)
    cb = pr2.counterbalance_torque(plant, context, handles)
    assert cb.shape == (plant.num_velocities(),)
    # Without handles the PR2 is found by name.
    np.testing.assert_array_equal(pr2.counterbalance_torque(plant, context), cb)
    np.testing.assert_allclose(cb[handles.arm_velocity_indices()], tau)
    np.testing.assert_allclose(
        cb + plant.CalcGravityGeneralizedForces(context), 0.0, atol=1e-12
    )


@pytest.mark.parametrize(
    "planar_base, fraction", [(False, 1.0), (False, 0.7), (True, 1.0)]
)
def test_counterbalance_system_matches_the_function(planar_base, fraction):
    """The system (Drake's InverseDynamics, plus a MatrixGain unless it
    counterbalances every joint fully) equals counterbalance_torque."""
    _, plant, _, handles = _pr2_plant(
        planar_base=planar_base, weld_fixed_joints=not planar_base
    )
    plant.Finalize()
    system = pr2.Pr2Counterbalance(plant=plant, handles=handles, fraction=fraction)
    has_gain = any(s.get_name() == "selection" for s in system.GetSystems())
    assert has_gain == (planar_base or fraction != 1.0)
    system_context = system.CreateDefaultContext()
    plant_context = plant.CreateDefaultContext()
    rng = np.random.default_rng(3)
    for _ in range(3):
        x = rng.uniform(-1.0, 1.0, plant.num_multibody_states())
        plant.SetPositionsAndVelocities(plant_context, x)
        expected = pr2.counterbalance_torque(
            plant, plant_context, handles, fraction=fraction
        )
        system.GetInputPort("state").FixValue(system_context, x)
        got = system.GetOutputPort("generalized_force").Eval(system_context)
        np.testing.assert_allclose(got, expected, rtol=0, atol=1e-12)
        assert np.abs(expected).max() > 1.0  # gravity is really there


def _hold(with_counterbalance: bool, duration: float = 1.0):
    """Joint PD (within the effort limits) at the hold pose, from a small
    offset, for ``duration`` seconds; returns ball drift and PD torques."""
    builder, plant, _, handles = _pr2_plant()
    plant.Finalize()
    q_goal = pr2.solve_arm_ik_for_ball(plant, plant.CreateDefaultContext(), BALL_HOLD)
    kp = np.array([100.0, 100.0, 30.0, 30.0, 10.0, 10.0, 5.0])
    kd = np.array([10.0, 10.0, 3.0, 3.0, 1.0, 1.0, 0.5])
    pd = builder.AddSystem(PidController(kp, np.zeros(7), kd))
    goal = builder.AddSystem(
        ConstantVectorSource(np.concatenate([q_goal, np.zeros(7)]))
    )
    builder.Connect(plant.get_state_output_port(), pd.get_input_port_estimated_state())
    builder.Connect(goal.get_output_port(), pd.get_input_port_desired_state())
    builder.Connect(pd.get_output_port_control(), plant.get_actuation_input_port())
    if with_counterbalance:
        cb = builder.AddSystem(pr2.Pr2Counterbalance(plant=plant, handles=handles))
        builder.Connect(plant.get_state_output_port(), cb.GetInputPort("state"))
        builder.Connect(
            cb.GetOutputPort("generalized_force"),
            plant.get_applied_generalized_force_input_port(),
        )
    torques = LogVectorOutput(pd.get_output_port_control(), builder, 1e-3)
    diagram = builder.Build()
    simulator = Simulator(diagram)
    root = simulator.get_mutable_context()
    context = plant.GetMyMutableContextFromRoot(root)
    handles.set_arm_positions(plant, context, q_goal)
    goal_ball = handles.ball_frame.CalcPoseInWorld(context).translation()
    handles.set_arm_positions(plant, context, q_goal + 0.01)
    simulator.AdvanceTo(duration)
    drift = np.linalg.norm(
        handles.ball_frame.CalcPoseInWorld(context).translation() - goal_ball
    )
    return drift, torques.FindLog(root).data(), handles.arm_effort_limits()


def test_counterbalance_holds_a_static_pose_over_the_bowl():
    drift, u, effort = _hold(with_counterbalance=True)
    assert drift < 0.003
    assert np.all(np.abs(u).max(axis=1) <= effort)
    # The same PD without the counterbalance saturates and the arm sags.
    drift, u, effort = _hold(with_counterbalance=False)
    assert drift > 0.05
    assert np.abs(u[1]).max() > effort[1]


def test_planar_base_movable_joints_and_ball_radius():
    base = RigidTransform(RotationMatrix.MakeZRotation(0.3), [0.2, 0.1, 0.0])
    builder, plant, scene_graph, handles = _pr2_plant(
        base_pose=base, planar_base=True, weld_fixed_joints=False, ball_radius=0.04
    )
    plant.Finalize()
    # 3 base + torso + 2 head + 2 x 7 arms.
    assert plant.num_positions() == 20
    assert plant.num_actuated_dofs() == 20
    assert [j.name() for j in handles.base_joints] == list(pr2.BASE_JOINTS)
    assert len(handles.held_joints) == 10
    context = plant.CreateDefaultContext()
    X = handles.base_frame.CalcPoseInWorld(context)
    assert X.IsNearlyEqualTo(base, 1e-12)
    torso = plant.GetJointByName(pr2.TORSO_JOINT)
    assert torso.GetOnePosition(context) == pytest.approx(0.10)
    shape = scene_graph.model_inspector().GetShape(handles.ball_geometry)
    assert shape.radius() == pytest.approx(0.04)
    # Both arms are counterbalanced; base, torso and head are not.
    cb = pr2.counterbalance_torque(plant, context, handles)
    held = {j.velocity_start() for j in handles.counterbalanced_joints}
    others = [i for i in range(plant.num_velocities()) if i not in held]
    np.testing.assert_array_equal(cb[others], 0.0)
    assert abs(cb[plant.GetJointByName("l_shoulder_lift_joint").velocity_start()]) > 1
    found = pr2.find_pr2_handles(plant, scene_graph)
    assert found.ball_radius == pytest.approx(0.04)
    assert len(found.counterbalanced_joints) == 14


def test_no_shipped_file_downloads_remote_models():
    """No model, scenario or code loads Drake's remote models package.

    Tests are skipped: they may spell the URL to look for it.
    """
    needle = "package://" + "drake_models"
    model_suffixes = {".sdf", ".urdf", ".xml", ".yaml", ".yml", ".dmd", ".obj"}
    hits = []
    for path in REPO.rglob("*"):
        parts = path.relative_to(REPO).parts
        if not path.is_file() or parts[0] in {".venv", ".git", "tests"}:
            continue
        shipped = parts[0] in {"models", "scenarios", "drake_tactile", "apps"}
        if not (shipped or path.suffix in model_suffixes) or "__pycache__" in parts:
            continue
        if needle in path.read_text(errors="ignore"):
            hits.append(str(path.relative_to(REPO)))
    assert hits == []


def test_tip_jacobian_matches_finite_differences_of_the_tip_position(exploration):
    """J_pos of the 1 kHz PD (``tip_jacobian``) is ``tip_kinematics``' J and
    the derivative of its tip position."""
    from drake_tactile.robots.common import tip_jacobian, tip_kinematics

    plant, _, handles = exploration
    context = plant.CreateDefaultContext()
    frame = handles.tool_frame
    q = np.array([-0.3, 0.2, -1.0, -1.2, 0.4, -0.6, 0.3])
    x, J = tip_kinematics(plant, context, frame, q)
    np.testing.assert_array_equal(tip_jacobian(plant, context, frame, q), J)
    h = 1e-6
    fd = np.empty_like(J)
    for k in range(len(q)):
        e = np.zeros(len(q))
        e[k] = h
        fd[:, k] = (
            tip_kinematics(plant, context, frame, q + e)[0]
            - tip_kinematics(plant, context, frame, q - e)[0]
        ) / (2 * h)
    np.testing.assert_allclose(J, fd, atol=1e-8)
    assert np.linalg.norm(J) > 0.1
