"""Any arm from its URDF or SDFormat file (robot.kind "arm"): the
description loader on files written here and on real descriptions, the
derived gains in closed loop, a Panda exploring a case no scenario ships,
and bad input."""

import math
import subprocess
import sys

import igl
import numpy as np
import pytest
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import RevoluteJoint, SpatialInertia, UnitInertia
from pydrake.systems.analysis import Simulator
from pydrake.systems.controllers import PidController
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

from drake_tactile.diagram import build_exploration_diagram
from drake_tactile.robots.arm import derived_gains
from drake_tactile.robots.description import (
    DescriptionError,
    installed_packages,
    prepare_description,
    resolve_url,
)
from drake_tactile.run import run
from drake_tactile.scenario import load_scenario, override_scenario

PACKAGES = installed_packages()
needs_robots = pytest.mark.skipif(
    "example-robot-data" not in PACKAGES,
    reason="example-robot-data is not installed (pip install -e '.[robots]')",
)

SMALL_URDF = """<?xml version="1.0"?>
<robot name="small">
  <link name="base"><inertial><mass value="2"/>
    <inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/>
    </inertial></link>
  <link name="link1">
    <visual><geometry><mesh filename="link1.stl"/></geometry></visual>
    <collision><geometry><mesh filename="link1.stl"/></geometry></collision>
    <inertial><mass value="1"/>
    <inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/>
    </inertial></link>
  <link name="link2"><inertial><mass value="1"/>
    <inertia ixx="0.001" iyy="0.001" izz="0.01" ixy="0" ixz="0" iyz="0"/>
    </inertial></link>
  <link name="link3"><inertial><mass value="0.5"/>
    <inertia ixx="0.002" iyy="0.002" izz="0.002" ixy="0" ixz="0" iyz="0"/>
    </inertial></link>
  <link name="finger"><inertial><mass value="0.1"/>
    <inertia ixx="1e-4" iyy="1e-4" izz="1e-4" ixy="0" ixz="0" iyz="0"/>
    </inertial></link>
  <joint name="j1" type="revolute"><parent link="base"/><child link="link1"/>
    <axis xyz="0 0 1"/><limit lower="-2" upper="2" effort="40" velocity="2"/></joint>
  <joint name="j2" type="revolute"><parent link="link1"/><child link="link2"/>
    <origin xyz="0 0 0.3"/><axis xyz="0 1 0"/>
    <limit lower="-1.5" upper="1.5" effort="30" velocity="2"/></joint>
  <joint name="j3" type="revolute"><parent link="link2"/><child link="link3"/>
    <origin xyz="0 0 0.3"/><axis xyz="0 1 0"/>
    <limit lower="-2.5" upper="2.5" effort="10" velocity="2"/></joint>
  <joint name="finger_joint" type="prismatic"><parent link="link3"/>
    <child link="finger"/><axis xyz="1 0 0"/>
    <limit lower="0" upper="0.04" effort="20" velocity="0.2"/></joint>
</robot>
"""


def _small_model(tmp_path, text=SMALL_URDF):
    V = np.array([[0, 0, 0], [0.05, 0, 0], [0, 0.05, 0], [0, 0, 0.05]], float)
    F = np.array([[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]])
    igl.write_triangle_mesh(str(tmp_path / "link1.stl"), V, F)
    path = tmp_path / "small.urdf"
    path.write_text(text)
    return path


def test_a_small_urdf_is_prepared_as_described(tmp_path):
    """No transmissions, a free base, an STL visual, a finger joint and an
    inertia breaking the triangle inequality: the chain is j1-j3, the
    finger welded, the STL shown as an OBJ, the inertia fixed (each said in
    one line); Drake then parses a 3-DoF arm with valid inertias."""
    path = _small_model(tmp_path)
    prepared = prepare_description(
        path, base_link="base", tip_link="link3", packages={}, cache_dir=tmp_path / "c"
    )
    assert prepared.chain == ("j1", "j2", "j3")
    assert prepared.effort_limits == (40.0, 30.0, 10.0)
    notes = "\n".join(prepared.notes)
    assert "welded 1 joint(s) off the chain at zero: finger_joint" in notes
    assert "1 STL converted to OBJ" in notes
    assert "link 'link2': principal moments [0.001, 0.001, 0.01] broke" in notes
    assert "dropped the robot's 1 collision geometries" in notes
    assert len(list((tmp_path / "c").glob("*.obj"))) == 1
    plant = MultibodyPlant(1e-3)
    (instance,) = Parser(plant).AddModelsFromString(prepared.text, prepared.format)
    plant.WeldFrames(plant.world_frame(), plant.GetFrameByName("base", instance))
    plant.Finalize()
    assert plant.num_positions() == 3 and plant.num_actuators() == 0
    for name in ("link1", "link2", "link3", "finger"):
        inertia = plant.GetBodyByName(name).default_spatial_inertia()
        assert inertia.IsPhysicallyValid(), name
    # The fixed inertia: the two smaller moments raised to meet I1 + I2 = I3.
    moments = np.linalg.eigvalsh(
        plant.GetBodyByName("link2").default_rotational_inertia().CopyToFullMatrix3()
    )
    assert moments[0] + moments[1] == pytest.approx(moments[2], rel=1e-6)
    assert moments[2] == pytest.approx(0.01)


# SMALL_URDF in SDFormat: the same links, joints, limits and inertias, with
# a joint to the world, a Gazebo plugin and a free base's pose.
SMALL_SDF = """<?xml version="1.0"?>
<sdf version="1.9">
  <model name="small">
    <plugin name="gazebo_ros_control" filename="libgazebo_ros_control.so"/>
    <joint name="to_world" type="fixed"><parent>world</parent><child>base</child>
    </joint>
    <link name="base"><inertial><mass>2</mass><inertia><ixx>0.01</ixx>
      <iyy>0.01</iyy><izz>0.01</izz></inertia></inertial></link>
    <link name="link1">
      <visual name="v"><geometry><mesh><uri>link1.stl</uri></mesh></geometry>
      </visual>
      <collision name="c"><geometry><mesh><uri>link1.stl</uri></mesh></geometry>
      </collision>
      <inertial><mass>1</mass><inertia><ixx>0.01</ixx><iyy>0.01</iyy>
      <izz>0.01</izz></inertia></inertial></link>
    <link name="link2"><pose>0 0 0.3 0 0 0</pose><inertial><mass>1</mass>
      <inertia><ixx>0.001</ixx><iyy>0.001</iyy><izz>0.01</izz></inertia>
      </inertial></link>
    <link name="link3"><pose>0 0 0.6 0 0 0</pose><inertial><mass>0.5</mass>
      <inertia><ixx>0.002</ixx><iyy>0.002</iyy><izz>0.002</izz></inertia>
      </inertial></link>
    <link name="finger"><pose>0 0 0.6 0 0 0</pose><inertial><mass>0.1</mass>
      <inertia><ixx>1e-4</ixx><iyy>1e-4</iyy><izz>1e-4</izz></inertia>
      </inertial></link>
    <joint name="j1" type="revolute"><parent>base</parent><child>link1</child>
      <axis><xyz>0 0 1</xyz><limit><lower>-2</lower><upper>2</upper>
      <effort>40</effort><velocity>2</velocity></limit></axis></joint>
    <joint name="j2" type="revolute"><parent>link1</parent><child>link2</child>
      <axis><xyz>0 1 0</xyz><limit><lower>-1.5</lower><upper>1.5</upper>
      <effort>30</effort><velocity>2</velocity></limit></axis></joint>
    <joint name="j3" type="revolute"><parent>link2</parent><child>link3</child>
      <axis><xyz>0 1 0</xyz><limit><lower>-2.5</lower><upper>2.5</upper>
      <effort>10</effort><velocity>2</velocity></limit></axis></joint>
    <joint name="finger_joint" type="prismatic"><parent>link3</parent>
      <child>finger</child><axis><xyz>1 0 0</xyz><limit><lower>0</lower>
      <upper>0.04</upper><effort>20</effort></limit></axis></joint>
  </model>
</sdf>
"""


def _parsed(prepared, base="base"):
    plant = MultibodyPlant(1e-3)
    (instance,) = Parser(plant).AddModelsFromString(prepared.text, prepared.format)
    plant.WeldFrames(plant.world_frame(), plant.GetFrameByName(base, instance))
    plant.Finalize()
    return plant


def test_an_sdformat_arm_is_prepared_as_its_urdf_twin(tmp_path):
    """SMALL_SDF prepared: the same chain, effort limits, welded finger,
    converted STL and fixed inertia as SMALL_URDF, the joint to the world
    and the plugin dropped, and no actuator from Drake's SDFormat parser
    (which adds one for every joint with an effort limit). Parsed, the two
    are one robot: the same link poses and mass matrix at random joint
    angles."""
    urdf = prepare_description(
        _small_model(tmp_path),
        base_link="base",
        tip_link="link3",
        packages={},
        cache_dir=tmp_path / "c",
    )
    sdf_path = tmp_path / "small.sdf"
    sdf_path.write_text(SMALL_SDF)
    sdf = prepare_description(
        sdf_path,
        base_link="base",
        tip_link="link3",
        packages={},
        cache_dir=tmp_path / "c",
    )
    assert sdf.format == "sdf" and urdf.format == "urdf"
    assert sdf.chain == urdf.chain == ("j1", "j2", "j3")
    assert sdf.effort_limits == urdf.effort_limits
    notes = "\n".join(sdf.notes)
    assert "dropped the joint 'to_world' to the world" in notes
    assert "welded 1 joint(s) off the chain at zero: finger_joint" in notes
    assert "1 STL converted to OBJ" in notes
    assert "link 'link2': principal moments [0.001, 0.001, 0.01] broke" in notes
    assert "plugin" not in sdf.text
    plants = [_parsed(urdf), _parsed(sdf)]
    assert [p.num_positions() for p in plants] == [3, 3]
    assert [p.num_actuators() for p in plants] == [0, 0]
    contexts = [p.CreateDefaultContext() for p in plants]
    rng = np.random.default_rng(0)
    for _ in range(20):
        q = rng.uniform(-1.4, 1.4, 3)
        for plant, context in zip(plants, contexts, strict=True):
            plant.SetPositions(context, q)
        for link in ("link1", "link2", "link3", "finger"):
            X = [
                p.EvalBodyPoseInWorld(c, p.GetBodyByName(link)).GetAsMatrix4()
                for p, c in zip(plants, contexts, strict=True)
            ]
            np.testing.assert_allclose(X[0], X[1], atol=1e-12, err_msg=link)
        M = [p.CalcMassMatrix(c) for p, c in zip(plants, contexts, strict=True)]
        np.testing.assert_allclose(M[0], M[1], rtol=1e-9, atol=1e-12)


@needs_robots  # the Panda scenario's settings
def test_an_sdformat_arm_runs_in_the_exploration_loop(tmp_path):
    """The SDFormat arm in the Panda scenario's loop, started with the
    probe pointing ahead (+x, towards the box): in a real Simulator the
    controller drives the probe ahead along the approach direction at
    about the push speed, and the welded finger stays welded."""
    _small_model(tmp_path)
    (tmp_path / "small.sdf").write_text(SMALL_SDF)
    scenario = override_scenario(
        load_scenario("panda_box_greedy"),
        [
            f"robot.model={tmp_path / 'small.sdf'}",
            "robot.base_link=base",
            "robot.tip_link=link3",
            "robot.probe.offset=[0, 0, 0.1]",
            "robot.initial_tip_position=[0.27, 0.0, 0.55]",
            "robot.tip_pointing=[1, 0, 0.07]",
            "robot.max_tip_height=0.7",
        ],
    )
    diagram = build_exploration_diagram(scenario)
    simulator = Simulator(diagram)
    plant = diagram.GetSubsystemByName("plant")
    context = plant.GetMyContextFromRoot(simulator.get_context())
    probe = plant.GetBodyByName("probe")
    start = plant.EvalBodyPoseInWorld(context, probe).translation()
    np.testing.assert_allclose(start, [0.27, 0.0, 0.55], atol=1e-3)
    simulator.AdvanceTo(1.0)
    moved = plant.EvalBodyPoseInWorld(context, probe).translation() - start
    travel = diagram.GetOutputPort("travel").Eval(simulator.get_context())[0]
    speed = scenario.controller.push_speed
    assert 0.3 * speed < travel < 1.5 * speed
    assert moved[0] > 0.5 * travel and abs(moved[1]) < 1e-6
    assert plant.num_positions() == 3


def test_an_sdformat_chain_joint_without_an_effort_limit_is_refused(tmp_path):
    path = tmp_path / "small.sdf"
    path.write_text(SMALL_SDF.replace("<effort>10</effort>", ""))
    with pytest.raises(DescriptionError, match=r"joint 'j3' states no effort limit"):
        prepare_description(
            path, base_link="base", tip_link="link3", packages={}, cache_dir=None
        )


@pytest.mark.parametrize(
    "change, field",
    [
        (("", ""), "robot.base_link 'nowhere' is not a link"),
        (('effort="10"', 'effort="0"'), "joint 'j3' states no effort limit"),
        (('<mass value="0.5"/>', '<mass value="-0.5"/>'), "link 'link3' has a neg"),
    ],
)
def test_a_description_that_cannot_be_used_is_refused_naming_it(
    tmp_path, change, field
):
    path = _small_model(tmp_path, SMALL_URDF.replace(*change))
    base = "nowhere" if change == ("", "") else "base"
    with pytest.raises(DescriptionError, match=field.replace("(", r"\(")):
        prepare_description(
            path, base_link=base, tip_link="link3", packages={}, cache_dir=None
        )


def test_a_short_chain_and_a_tip_off_the_chain_are_refused(tmp_path):
    path = _small_model(tmp_path)
    with pytest.raises(DescriptionError, match="has 2 movable joint"):
        prepare_description(
            path, base_link="base", tip_link="link2", packages={}, cache_dir=None
        )
    with pytest.raises(DescriptionError, match="not downstream of robot.base_link"):
        prepare_description(
            path, base_link="link2", tip_link="link1", packages={}, cache_dir=None
        )


@needs_robots
@pytest.mark.parametrize(
    "url, base, tip, chain, first_limits",
    [
        (
            "panda_description/urdf/panda.urdf",
            "panda_link0",
            "panda_link8",
            [f"panda_joint{k}" for k in range(1, 8)],
            (-2.8973, 2.8973, 87.0),
        ),
        (
            "ur_description/urdf/ur5_robot.urdf",
            "base_link",
            "tool0",
            [
                "shoulder_pan_joint",
                "shoulder_lift_joint",
                "elbow_joint",
                "wrist_1_joint",
                "wrist_2_joint",
                "wrist_3_joint",
            ],
            (-2 * math.pi, 2 * math.pi, 150.0),
        ),
        (
            "xarm_description/urdf/xarm7.urdf",
            "link_base",
            "link7",
            [f"joint{k}" for k in range(1, 8)],
            (-2 * math.pi, 2 * math.pi, 50.0),
        ),
    ],
)
def test_real_descriptions_load_with_the_chain_and_limits_of_the_file(
    tmp_path, url, base, tip, chain, first_limits
):
    path = resolve_url(f"package://example-robot-data/robots/{url}", PACKAGES, tmp_path)
    prepared = prepare_description(
        path, base_link=base, tip_link=tip, packages=PACKAGES, cache_dir=tmp_path
    )
    assert list(prepared.chain) == chain
    plant = MultibodyPlant(1e-3)
    (instance,) = Parser(plant).AddModelsFromString(prepared.text, prepared.format)
    plant.WeldFrames(plant.world_frame(), plant.GetFrameByName(base, instance))
    plant.Finalize()
    assert plant.num_positions() == len(chain)
    joint = plant.GetJointByName(chain[0], instance)
    lower, upper, effort = first_limits
    assert joint.position_lower_limits()[0] == pytest.approx(lower, abs=1e-3)
    assert joint.position_upper_limits()[0] == pytest.approx(upper, abs=1e-3)
    assert prepared.effort_limits[0] == effort


def test_derived_gains_give_the_bandwidth_they_were_derived_for():
    """One joint of inertia I about a vertical axis under kp = I w^2,
    kd = 2 I w, stepped to 0.1 rad in a real Simulator: its response is the
    critically damped 0.1 (1 - (1 + w t) e^(-w t)) of that w (2 Hz)."""
    inertia, bandwidth = 0.8, 2.0
    builder = DiagramBuilder()
    plant = builder.AddSystem(MultibodyPlant(1e-4))
    body = plant.AddRigidBody(
        "link", SpatialInertia(1.0, np.zeros(3), UnitInertia(inertia, inertia, inertia))
    )
    joint = plant.AddJoint(
        RevoluteJoint("j", plant.world_frame(), body.body_frame(), [0, 0, 1])
    )
    plant.AddJointActuator("a", joint)
    plant.Finalize()
    kp, kd = derived_gains([inertia], bandwidth)
    pid = builder.AddSystem(PidController(kp, np.zeros(1), kd))
    target = builder.AddSystem(ConstantVectorSource([0.1, 0.0]))
    builder.Connect(plant.get_state_output_port(), pid.get_input_port_estimated_state())
    builder.Connect(target.get_output_port(), pid.get_input_port_desired_state())
    builder.Connect(pid.get_output_port_control(), plant.get_actuation_input_port())
    diagram = builder.Build()
    simulator = Simulator(diagram)
    omega = 2 * math.pi * bandwidth
    for t in (0.05, 0.1, 0.2, 0.4, 0.8):
        simulator.AdvanceTo(t)
        q = plant.GetPositions(plant.GetMyContextFromRoot(simulator.get_context()))
        expected = 0.1 * (1 - (1 + omega * t) * math.exp(-omega * t))
        assert q[0] == pytest.approx(expected, abs=0.002), t
    # A quarter of the bandwidth is visibly slower: the test tells them apart.
    assert 0.1 * (1 - (1 + omega / 4 * 0.2) * math.exp(-omega / 4 * 0.2)) < 0.03


@needs_robots
@pytest.mark.slow
def test_a_panda_explores_a_pot_no_scenario_ships(tmp_path):
    """The Panda scenario's settings on a 14 cm pot at another spot, 30 s:
    it touches within 2 s, keeps contact, stays under 1.5x the force limit,
    U falls and it covers most of the pot. Measured (2026-12-23): contact
    96 %, 3.86 N, U 3.12 -> 0.021, coverage 89 %, F-score 0.98."""
    scenario = override_scenario(
        load_scenario("panda_box_greedy"),
        [
            "object.shape=cylinder",
            "object.size=null",
            "object.radius=0.07",
            "object.height=0.12",
            "object.position=[0.47, 0.03, 0.06]",
            "stop.max_sim_time=30",
        ],
    )
    s = run(scenario, tmp_path, progress=False)["summary"]
    assert s["first_contact_time_s"] < 2.0
    assert s["contact_fraction"] >= 0.93
    assert s["max_contact_force_n"] <= 1.5 * s["force_limit_n"]
    assert s["final_uncertainty"] < 0.05
    assert s["coverage"] >= 0.85 and s["fscore_2cm"] >= 0.9


CLI = [sys.executable, "-m", "drake_tactile.cli"]


@needs_robots
@pytest.mark.parametrize(
    "override, message",
    [
        ("robot.model=nowhere/arm.urdf", "robot.model: file not found:"),
        (
            "robot.model=package://no-such-robots/arm.urdf",
            "unknown package 'no-such-robots'",
        ),
        ("robot.tip_link=panda_link99", "robot.tip_link 'panda_link99' is not a link"),
        (
            "robot.base_link=panda_hand",
            "robot.tip_link 'panda_link8' is not downstream",
        ),
        ("robot.tip_link=panda_link2", "has 2 movable joint(s); at least 3"),
        ("robot.probe.radius=0", "robot.probe.radius must be a number > 0"),
        (
            "robot.initial_tip_position=[2.0, 0.0, 0.3]",
            "robot.initial_tip_position [2.0, 0.0, 0.3] is out of the arm's reach",
        ),
    ],
)
def test_bad_arm_input_is_one_line_naming_the_field(tmp_path, override, message):
    out = tmp_path / "out"
    result = subprocess.run(
        [
            *CLI,
            "explore",
            "--scenario",
            "panda_box_greedy",
            "--set",
            override,
            "--no-meshcat",
            "--quiet",
            "--out",
            str(out),
        ],
        capture_output=True,
        text=True,
    )
    assert result.returncode == 2, result.stderr
    lines = [x for x in result.stderr.splitlines() if not x.startswith("WARNING")]
    assert len(lines) == 1 and message in lines[0], result.stderr
    assert not out.exists()
