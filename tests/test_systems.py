"""Unit tests of each LeafSystem on its own (real plants, real Simulators).

Every system is built for real, given a context, its inputs fixed with
``FixValue`` and advanced in a ``Simulator``; the outputs are checked against
closed forms, hand computations or finite differences.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest
from pydrake.common.value import AbstractValue
from pydrake.geometry import Meshcat
from pydrake.multibody.plant import (
    AddMultibodyPlant,
    MultibodyPlant,
    MultibodyPlantConfig,
)
from pydrake.multibody.tree import JacobianWrtVariable
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import BasicVector, DiagramBuilder, LeafSystem
from pydrake.systems.primitives import LogVectorOutput

from drake_tactile.acquisition import NormalFindingAcquisition, VarianceAcquisition
from drake_tactile.control.limit_force import LimitForceConfig
from drake_tactile.gpis import GPImplicitSurface
from drake_tactile.objects import make_object
from drake_tactile.robots.cylinder import add_to_plant as add_cylinder_robot
from drake_tactile.robots.cylinder import make_spec as cylinder_robot_spec
from drake_tactile.scenario import (
    ControllerConfig,
    GpConfig,
    Scenario,
    SensorConfig,
    StrategyConfig,
)
from drake_tactile.scene import add_scene
from drake_tactile.strategies import (
    FrontierStrategy,
    direction_along_path,
    greedy_direction,
    normal_servo_direction,
    tangent_basis,
)
from drake_tactile.surface import SurfaceMesh, extract_surface, uncertainty_measure
from drake_tactile.systems.gp_estimator import GpSurfaceEstimator
from drake_tactile.systems.joint_controller import JointPdLimitForceController
from drake_tactile.systems.monitor import EffortMonitor, ExplorationMonitor
from drake_tactile.systems.strategy import ExplorationStrategy
from drake_tactile.systems.tactile_sensor import add_tactile_sensor
from drake_tactile.systems.task_space import TaskSpaceController
from drake_tactile.systems.visualizer import PREFIX, SurfaceVisualizer

G = 9.81
TIP_RADIUS = 0.02
# The paper's box (section VII-A), centred at the origin: faces at
# x, y = +-0.25 and z = +-0.125.
BOX_SIZE = (0.5, 0.5, 0.25)
# Masses of the cylinder robot (models/cylinder_robot): three 0.1 kg
# prismatic links, two 0.1 kg rotation links, the 0.5 kg tool, the 0.05 kg tip.
TIP_MASS = 0.05
MASS_BELOW_Z_JOINT = 0.1 + 0.1 + 0.1 + 0.5 + 0.05


# ---------------------------------------------------------------------------
# Helpers


def fibonacci_sphere(n: int, radius: float, hemisphere: bool = False):
    """(n, 3) nearly uniform points on a sphere (upper half when hemisphere)."""
    k = np.arange(n) + 0.5
    z = 1.0 - k / n if hemisphere else 1.0 - 2.0 * k / n
    r = np.sqrt(1.0 - z**2)
    phi = np.pi * (1.0 + math.sqrt(5.0)) * k
    return radius * np.column_stack([r * np.cos(phi), r * np.sin(phi), z])


def hemisphere_gp(n: int = 40, radius: float = 0.1) -> GPImplicitSurface:
    """A GP that has only seen the upper half of a sphere at the origin."""
    gp = GPImplicitSurface(length_scale=0.2, noise_std=0.3, prior_mean=1.0)
    gp.add(fibonacci_sphere(n, radius, hemisphere=True), np.zeros(n))
    return gp


def fd_gradient(f, x, h=1e-6):
    """Central finite-difference gradient (3,) of a scalar f at x (3,)."""
    g = np.zeros(3)
    for i in range(3):
        e = np.zeros(3)
        e[i] = h
        g[i] = (f(x + e) - f(x - e)) / (2.0 * h)
    return g


def cylinder_scenario(tip=(0.05, -0.3, 0.03)) -> Scenario:
    scenario = Scenario()
    scenario.robot.initial_tip_position = list(tip)
    return scenario


def cylinder_plant(tip=(0.05, -0.3, 0.03)):
    """A finalized discrete plant with only the cylinder robot, and its spec."""
    plant = MultibodyPlant(time_step=1e-3)
    scenario = cylinder_scenario(tip)
    handles = add_cylinder_robot(plant, scenario)
    plant.Finalize()
    spec = cylinder_robot_spec(plant, scenario, handles)
    plant.SetDefaultPositions(spec.q_nominal)
    return plant, spec, scenario


def tool_axis_in_world(plant, spec, q) -> np.ndarray:
    ctx = plant.CreateDefaultContext()
    plant.SetPositions(ctx, q)
    R = spec.pointing.frame.CalcPoseInWorld(ctx).rotation().matrix()
    return R @ spec.pointing.tool_axis


class _HoldController(LeafSystem):
    """Test rig: constant joint forces on the translations plus a stiff PD on
    the rotations (so friction cannot roll the tip), optional gravity
    compensation, and damping on the translations so the rig settles."""

    def __init__(self, plant, q_hold, push, compensate_gravity=True):
        super().__init__()
        self._plant = plant
        self._ctx = plant.CreateDefaultContext()
        self._q_hold = np.asarray(q_hold, float)
        self._push = np.asarray(push, float)
        self._gravity = compensate_gravity
        self._B = plant.MakeActuationMatrix()
        n = plant.num_positions() + plant.num_velocities()
        self._state = self.DeclareVectorInputPort("state", n)
        self.DeclareVectorOutputPort("actuation", self._B.shape[1], self._calc)

    def _calc(self, context, output):
        s = self._state.Eval(context)
        nq = self._plant.num_positions()
        q, v = s[:nq], s[nq:]
        tau = np.zeros(nq)
        if self._gravity:
            self._plant.SetPositions(self._ctx, q)
            tau -= self._plant.CalcGravityGeneralizedForces(self._ctx)
        tau[:3] += self._push - 20.0 * v[:3]
        tau[3:] += 20.0 * (self._q_hold[3:] - q[3:]) - 1.0 * v[3:]
        output.SetFromVector(self._B.T @ tau)


def sensor_rig(tmp_path, tip, push, compensate_gravity=True):
    """Plant with the box and the cylinder robot, one TactileSensor per mode."""
    builder = DiagramBuilder()
    plant, _ = AddMultibodyPlant(MultibodyPlantConfig(time_step=1e-3), builder)
    add_scene(plant, make_object("box", size=BOX_SIZE), tmp_path)
    scenario = cylinder_scenario(tip)
    handles = add_cylinder_robot(plant, scenario)
    plant.Finalize()
    spec = cylinder_robot_spec(plant, scenario, handles)
    plant.SetDefaultPositions(spec.q_nominal)
    sensors = {}
    for mode in ("contact_point", "wrist_force"):
        sensors[mode] = add_tactile_sensor(
            builder,
            plant,
            tip_body=spec.tip_body,
            tip_radius=spec.tip_radius,
            config=SensorConfig(mode=mode, force_threshold=1.0),
            name=mode,
        )
    hold = builder.AddSystem(
        _HoldController(plant, spec.q_nominal, push, compensate_gravity)
    )
    builder.Connect(plant.get_state_output_port(), hold.get_input_port())
    builder.Connect(hold.get_output_port(), plant.get_actuation_input_port())
    diagram = builder.Build()
    simulator = Simulator(diagram)
    return diagram, simulator, plant, sensors


def read_sensor(sensor, root_context) -> dict:
    ctx = sensor.GetMyContextFromRoot(root_context)
    return {
        name: np.array(sensor.GetOutputPort(name).Eval(ctx))
        for name in ("in_contact", "contact_point", "contact_force", "tip_position")
    }


# ---------------------------------------------------------------------------
# TactileSensor


def test_sensor_sees_nothing_in_free_space(tmp_path):
    diagram, simulator, plant, sensors = sensor_rig(
        tmp_path, tip=(0.05, -0.40, 0.03), push=np.zeros(3)
    )
    simulator.AdvanceTo(0.2)
    context = simulator.get_context()
    q = plant.GetPositions(plant.GetMyContextFromRoot(context))
    for mode, sensor in sensors.items():
        r = read_sensor(sensor, context)
        assert r["in_contact"][0] == 0.0, mode
        np.testing.assert_allclose(r["tip_position"], q[:3], atol=1e-12)
        # Gravity compensated and at rest: the wrist reading, with the tip's
        # weight calibrated out, is zero too.
        np.testing.assert_allclose(r["contact_force"], 0.0, atol=1e-6, err_msg=mode)
    point = read_sensor(sensors["contact_point"], context)["contact_point"]
    np.testing.assert_allclose(point, q[:3], atol=1e-12)


def test_wrist_reading_is_compensated_for_the_tips_inertia(tmp_path):
    # Pushed sideways through free space the robot accelerates; the weld
    # carries the tip's m a, which a wrist force/torque sensor must not
    # report as contact.
    diagram, simulator, plant, sensors = sensor_rig(
        tmp_path, tip=(0.05, -0.40, 0.03), push=np.array([40.0, 0.0, 0.0])
    )
    simulator.AdvanceTo(0.02)
    context = simulator.get_context()
    plant_context = plant.GetMyContextFromRoot(context)
    tip = plant.GetBodyByName("tip")
    A = plant.get_body_spatial_accelerations_output_port().Eval(plant_context)[
        int(tip.index())
    ]
    inertial = tip.default_mass() * A.translational()
    assert np.linalg.norm(inertial) > 0.5  # what an uncompensated sensor reads
    r = read_sensor(sensors["wrist_force"], context)
    np.testing.assert_allclose(r["contact_force"], 0.0, atol=1e-6)
    assert r["in_contact"][0] == 0.0


def test_sensor_pushed_against_the_side_face(tmp_path):
    # Gravity compensated; 2.5 N pushes the tip into the -y face (at y = -0.25)
    # and 0.3 N sideways along +x, inside the friction cone (mu = 0.3). In
    # static equilibrium the object pushes back with exactly minus that.
    push = np.array([0.3, 2.5, 0.0])
    diagram, simulator, plant, sensors = sensor_rig(
        tmp_path, tip=(0.05, -0.268, 0.03), push=push
    )
    simulator.AdvanceTo(1.0)
    context = simulator.get_context()
    v = plant.GetVelocities(plant.GetMyContextFromRoot(context))
    assert np.abs(v).max() < 1e-3  # settled (SAP friction creeps a little)
    cp = read_sensor(sensors["contact_point"], context)
    wf = read_sensor(sensors["wrist_force"], context)
    centre = cp["tip_position"]
    assert -0.27 < centre[1] < -0.265  # a few mm of penetration

    for r in (cp, wf):
        assert r["in_contact"][0] == 1.0
        # Outward from the object (-y), equal and opposite to the push.
        np.testing.assert_allclose(r["contact_force"], -push, atol=0.02)

    # The contact-results point lies on the rigid face, opposite the centre.
    np.testing.assert_allclose(cp["contact_point"][1], -0.25, atol=1e-6)
    np.testing.assert_allclose(cp["contact_point"][[0, 2]], centre[[0, 2]], atol=1e-3)
    # The wrist reading puts the point on the tip sphere, on the line of action
    # of the force: within the penetration depth of the face point.
    np.testing.assert_allclose(
        np.linalg.norm(wf["contact_point"] - centre), TIP_RADIUS, atol=1e-9
    )
    np.testing.assert_allclose(wf["contact_point"], cp["contact_point"], atol=3e-3)
    # With friction the force is not central: the frictionless answer
    # c - r f/|f| would be r tan(friction angle) ~ 2.4 mm off in x; the
    # wrist reading's torque puts the point back under the centre.
    f = wf["contact_force"]
    frictionless = centre - TIP_RADIUS * f / np.linalg.norm(f)
    assert abs(frictionless[0] - centre[0]) > 2e-3
    assert abs(wf["contact_point"][0] - cp["contact_point"][0]) < 1e-3


def test_sensor_tip_resting_on_the_top_face(tmp_path):
    # No gravity compensation: the tip rests on the top face (z = 0.125) and
    # carries everything outboard of the z joint, 0.85 kg. The wrist reading
    # must include the contact force on the tip only, i.e. the same 8.34 N once
    # the tip's own weight is calibrated out.
    diagram, simulator, plant, sensors = sensor_rig(
        tmp_path,
        tip=(0.05, -0.1, 0.125 + TIP_RADIUS - 0.001),
        push=np.zeros(3),
        compensate_gravity=False,
    )
    simulator.AdvanceTo(1.0)
    context = simulator.get_context()
    expected = np.array([0.0, 0.0, MASS_BELOW_Z_JOINT * G])
    cp = read_sensor(sensors["contact_point"], context)
    wf = read_sensor(sensors["wrist_force"], context)
    centre = cp["tip_position"]
    for r in (cp, wf):
        assert r["in_contact"][0] == 1.0
        np.testing.assert_allclose(r["contact_force"], expected, atol=0.02)
    np.testing.assert_allclose(cp["contact_point"][2], 0.125, atol=1e-6)
    np.testing.assert_allclose(cp["contact_point"][:2], centre[:2], atol=1e-4)
    np.testing.assert_allclose(
        wf["contact_point"], centre - [0, 0, TIP_RADIUS], atol=1e-4
    )
    np.testing.assert_allclose(wf["contact_point"], cp["contact_point"], atol=5e-3)


@pytest.mark.parametrize("push, expected", [(0.9, 0.0), (1.1, 1.0)])
def test_sensor_contact_flag_is_the_1N_threshold(tmp_path, push, expected):
    # Statics again: the force read equals the push, just below or above the
    # paper's 1 N threshold; both modes flag it alike.
    diagram, simulator, plant, sensors = sensor_rig(
        tmp_path, tip=(0.05, -0.2695, 0.03), push=np.array([0.0, push, 0.0])
    )
    simulator.AdvanceTo(1.0)
    for mode, sensor in sensors.items():
        r = read_sensor(sensor, simulator.get_context())
        np.testing.assert_allclose(r["contact_force"], [0.0, -push, 0.0], atol=0.01)
        assert r["in_contact"][0] == expected, mode


# ---------------------------------------------------------------------------
# GpSurfaceEstimator

_SMALL_WORKSPACE = dict(
    workspace_lower=[-0.2, -0.2, -0.2],
    workspace_upper=[0.2, 0.2, 0.2],
    surface_resolution=0.02,
)


def estimator_sim(config: GpConfig):
    estimator = GpSurfaceEstimator(config=config)
    simulator = Simulator(estimator)
    context = simulator.get_mutable_context()
    return estimator, simulator, context


def fix_reading(estimator, context, in_contact, point, tip):
    estimator.GetInputPort("in_contact").FixValue(context, [float(in_contact)])
    estimator.GetInputPort("contact_point").FixValue(context, np.asarray(point))
    estimator.GetInputPort("tip_position").FixValue(context, np.asarray(tip))


def gp_mean_by_hand(points, values, length, sigma, m, Q):
    """Eq. (2) with the kernel (7), straight from the paper."""
    K = (np.sum((points[:, None] - points[None]) ** 2, axis=2) + length**2) ** -0.5
    b = np.linalg.solve(K + sigma**2 * np.eye(len(points)), values - m)
    kappa = (np.sum((Q[:, None] - points[None]) ** 2, axis=2) + length**2) ** -0.5
    return m + kappa @ b


def test_estimator_adds_one_point_per_tick():
    estimator, simulator, context = estimator_sim(GpConfig(**_SMALL_WORKSPACE))
    fix_reading(estimator, context, 1, [0.1, 0.0, 0.0], [0.12, 0.0, 0.0])
    assert estimator.GetOutputPort("num_points").Eval(context)[0] == 0
    assert estimator.GetOutputPort("has_surface").Eval(context)[0] == 0
    simulator.AdvanceTo(1.0 + 1e-6)  # ticks at 0, 0.2, ..., 1.0
    assert estimator.GetOutputPort("num_points").Eval(context)[0] == 6
    gp = estimator.GetOutputPort("gp_model").Eval(context)
    assert gp.num_points == 6
    simulator.AdvanceTo(1.2 - 1e-6)
    assert estimator.GetOutputPort("num_points").Eval(context)[0] == 6
    simulator.AdvanceTo(1.2 + 1e-6)
    assert estimator.GetOutputPort("num_points").Eval(context)[0] == 7


def test_estimator_labels_points_by_the_contact_flag():
    config = GpConfig(length_scale=0.15, noise_std=0.25, prior_mean=1.0)
    estimator, simulator, context = estimator_sim(config)
    rng = np.random.default_rng(7)
    flags = [0, 0, 1, 0, 1, 1, 0]
    expected_points, expected_values = [], []
    for k, flag in enumerate(flags):
        point, tip = rng.normal(scale=0.1, size=3), rng.normal(scale=0.1, size=3)
        fix_reading(estimator, context, flag, point, tip)
        expected_points.append(point if flag else tip)
        expected_values.append(0.0 if flag else 1.0)
        # has_surface turns on with the first on-surface point, not before.
        assert estimator.GetOutputPort("has_surface").Eval(context)[0] == float(
            any(flags[:k])
        )
        simulator.AdvanceTo(0.2 * k + 0.1)
    gp = estimator.GetOutputPort("gp_model").Eval(context)
    P, Y = np.array(expected_points), np.array(expected_values)
    np.testing.assert_array_equal(gp.points, P)
    np.testing.assert_array_equal(gp.values, Y)
    assert estimator.GetOutputPort("num_points").Eval(context)[0] == len(flags)
    assert estimator.GetOutputPort("has_surface").Eval(context)[0] == 1.0
    # The model is the GP of the paper with the configured hyperparameters.
    Q = rng.normal(scale=0.15, size=(20, 3))
    np.testing.assert_allclose(
        gp.mean(Q), gp_mean_by_hand(P, Y, 0.15, 0.25, 1.0, Q), rtol=1e-10
    )


def test_estimator_extracts_the_surface_every_surface_period():
    config = GpConfig(surface_period=0.4, **_SMALL_WORKSPACE)
    estimator, simulator, context = estimator_sim(config)
    points = fibonacci_sphere(12, 0.1)

    def version():
        return estimator.GetOutputPort("surface_version").Eval(context)[0]

    # Free space only: the extraction event does nothing.
    fix_reading(estimator, context, 0, np.zeros(3), [0.0, 0.0, 0.3])
    simulator.AdvanceTo(0.5)
    assert version() == 0
    assert math.isnan(estimator.GetOutputPort("uncertainty").Eval(context)[0])
    assert estimator.GetOutputPort("surface_mesh").Eval(context).is_empty

    models = {}
    for k in range(3, 3 + len(points)):  # ticks at 0.6, 0.8, ...
        fix_reading(estimator, context, 1, points[k - 3], np.zeros(3))
        simulator.AdvanceTo(0.2 * k + 0.1)
        models[k] = estimator.GetOutputPort("gp_model").Eval(context)
    # Extractions at 0.8, 1.2, ..., 2.8 after the first contact point (0.6).
    assert version() == 6
    mesh = estimator.GetOutputPort("surface_mesh").Eval(context)
    assert not mesh.is_empty
    u = estimator.GetOutputPort("uncertainty").Eval(context)[0]
    # The last extraction (t = 2.8) used the model as of the start of that
    # tick: all points up to the t = 2.6 tick (simultaneous unrestricted
    # updates read the pre-update state).
    gp = models[13]
    expected = extract_surface(gp, np.array([[-0.2] * 3, [0.2] * 3]), 0.02)
    np.testing.assert_allclose(mesh.vertices, expected.vertices, atol=1e-12)
    np.testing.assert_allclose(u, uncertainty_measure(expected), rtol=1e-12)
    # A sphere of radius 0.1 seen from 12 points: the surface is near it.
    radii = np.linalg.norm(mesh.vertices, axis=1)
    assert np.all(np.abs(radii - 0.1) < 0.05)
    assert 0.0 < u < 1.0 / config.length_scale


def test_estimator_model_output_is_a_snapshot():
    estimator, simulator, context = estimator_sim(GpConfig(**_SMALL_WORKSPACE))
    points = fibonacci_sphere(10, 0.1)
    fix_reading(estimator, context, 1, points[0], np.zeros(3))
    simulator.AdvanceTo(0.5)  # ticks at 0, 0.2, 0.4
    early = estimator.GetOutputPort("gp_model").Eval(context)
    assert early.num_points == 3
    early_points = np.array(early.points)
    Q = fibonacci_sphere(15, 0.15)
    early_mean = early.mean(Q)
    for k in range(3, 10):
        fix_reading(estimator, context, 1, points[k], np.zeros(3))
        simulator.AdvanceTo(0.2 * k + 0.1)
    late = estimator.GetOutputPort("gp_model").Eval(context)
    assert late.num_points == 10
    # The earlier snapshot is untouched by the later appends (copy-on-write).
    assert early.num_points == 3
    np.testing.assert_array_equal(early.points, early_points)
    np.testing.assert_array_equal(early.mean(Q), early_mean)
    assert not np.allclose(late.mean(Q), early_mean)


def test_estimator_drops_the_parts_no_contact_came_near():
    """gp.touched_part_radius in a Simulator: the surface port and U (8)
    leave out the far-field part of a real run's data (tests/data)."""
    data = np.load(Path(__file__).parent / "data" / "ur5_cylinder_250_points.npz")
    results = {}
    for radius in (0.0, 0.05):
        config = GpConfig(
            workspace_lower=[0.2, -0.2, 0.02],
            workspace_upper=[0.8, 0.4, 0.4],
            surface_resolution=0.01,
            update_period=10.0,
            surface_period=1.0,
            touched_part_radius=radius,
        )
        estimator, simulator, context = estimator_sim(config)
        estimator.set_observations(context, data["points"], data["targets"])
        # One tick (t = 0) adds the run's first observation, the start in
        # free space, once more; the extraction at t = 1 reads that model.
        fix_reading(estimator, context, 0, np.zeros(3), data["points"][0])
        simulator.AdvanceTo(1.1)
        assert estimator.GetOutputPort("surface_version").Eval(context)[0] == 1
        results[radius] = (
            estimator.GetOutputPort("surface_mesh").Eval(context),
            estimator.GetOutputPort("uncertainty").Eval(context)[0],
        )
    (full, u_full), (touched, u_touched) = results[0.0], results[0.05]
    gp = GPImplicitSurface(length_scale=0.2, noise_std=0.3, prior_mean=1.0)
    gp.add(data["points"], data["targets"])
    gp.add(data["points"][:1], [1.0])
    expected = extract_surface(gp, np.array([[0.2, -0.2, 0.02], [0.8, 0.4, 0.4]]), 0.01)
    np.testing.assert_allclose(full.vertices, expected.vertices, atol=1e-12)
    assert u_full == pytest.approx(uncertainty_measure(expected))
    # The far part (x < 0.25, by the robot) is gone, and most of U with it.
    assert np.any(full.vertices[:, 0] < 0.25)
    assert not np.any(touched.vertices[:, 0] < 0.25)
    assert 0 < len(touched.vertices) < len(full.vertices)
    assert u_full > 5 * u_touched
    assert u_touched == pytest.approx(uncertainty_measure(touched))


@pytest.mark.parametrize("target", [1.0, 0.3])
def test_estimator_adds_the_tip_centre_beside_each_contact_when_asked(target):
    config = GpConfig(
        tip_free_space_in_contact=True,
        tip_free_space_target=target,
        **_SMALL_WORKSPACE,
    )
    estimator, simulator, context = estimator_sim(config)
    contact, tip, free = [0.1, 0.0, 0.0], [0.13, 0.0, 0.0], [0.0, 0.0, 0.19]
    fix_reading(estimator, context, 1, contact, tip)
    simulator.AdvanceTo(0.1)  # the tick at 0: contact point, then tip centre
    fix_reading(estimator, context, 0, contact, free)
    simulator.AdvanceTo(0.3)  # the tick at 0.2: out of contact, the tip alone
    gp = estimator.GetOutputPort("gp_model").Eval(context)
    np.testing.assert_array_equal(gp.points, [contact, tip, free])
    np.testing.assert_array_equal(gp.values, [0.0, target, 1.0])
    assert estimator.GetOutputPort("num_points").Eval(context)[0] == 3


def ring_readings(tip_ratio: float):
    """(contact, tip centre) pairs round a 12 cm ring at three heights, each
    tip centre at ``tip_ratio`` times the ring's radius from its axis (> 1:
    touched from outside, < 1: from inside)."""
    angles = np.linspace(0.0, 2.0 * math.pi, 60, endpoint=False)
    outward = np.array([[math.cos(a), math.sin(a), 0.0] for a in angles])
    return [
        (0.12 * e + [0.0, 0.0, z], 0.12 * tip_ratio * e + [0.0, 0.0, z])
        for z in (0.0, 0.02, 0.04)
        for e in outward
    ]


def gp_from_readings(config: GpConfig, readings):
    """The estimator's model after one in-contact tick per reading; checks
    that the contacts lie on the zero level (within the noise)."""
    estimator, simulator, context = estimator_sim(config)
    for k, (contact, tip) in enumerate(readings):
        fix_reading(estimator, context, 1, contact, tip)
        simulator.AdvanceTo(0.2 * k + 0.1)
    gp = estimator.GetOutputPort("gp_model").Eval(context)
    contacts = np.array([c for c, _ in readings])
    assert np.max(np.abs(gp.mean(contacts))) < 0.1
    return gp


def test_tip_centres_beside_contacts_tell_the_gp_the_inside_from_the_outside():
    """A band of contacts round a wall (the ball circling a bowl, 3 cm
    ball): from the contacts alone the GP mean stays near 0 inside the ring
    and 30 cm above it (no side is told, so a zero level wanders there);
    with each contact's tip centre at target 1 the ring's inside reads
    clearly inside and the space above clearly empty."""
    readings = ring_readings(0.15 / 0.12)
    centre, above = np.zeros((1, 3)), np.array([[0.0, 0.0, 0.3]])
    means = {}
    for with_tips in (False, True):
        config = GpConfig(
            tip_free_space_in_contact=with_tips,
            surface_period=1e6,
            **_SMALL_WORKSPACE,
        )
        gp = gp_from_readings(config, readings)
        assert gp.num_points == len(readings) * (2 if with_tips else 1)
        means[with_tips] = (gp.mean(centre)[0], gp.mean(above)[0])
    assert abs(means[False][0]) < 0.35 and abs(means[False][1]) < 0.5
    assert means[True][0] < -1.0 and means[True][1] > 0.9


def test_a_lower_tip_target_shrinks_the_phantom_behind_a_wall_seen_from_inside():
    """The ball inside a ring-shaped wall (a bowl explored from within): the
    contacts on the ring, each tip centre 3 cm further in. Nothing was
    seen outside, yet with tip target 1 the mean stays below 0 (solid) far
    out, 60 cm from the axis: the GP carries the steep 0-to-1 step across
    the tip's radius on outward. With target 0.3 the step is gentler and
    the mean is back above 0 (free) there, while the inside still reads
    free and the contacts stay on the zero level."""
    readings = ring_readings(0.09 / 0.12)
    far, inside = np.array([[0.6, 0.0, 0.02]]), np.array([[0.0, 0.0, 0.02]])
    far_mean = {}
    for target in (1.0, 0.3):
        config = GpConfig(
            tip_free_space_in_contact=True,
            tip_free_space_target=target,
            surface_period=1e6,
            **_SMALL_WORKSPACE,
        )
        gp = gp_from_readings(config, readings)
        far_mean[target] = gp.mean(far)[0]
        assert gp.mean(inside)[0] > 0.5
    assert far_mean[1.0] < -0.5 and far_mean[0.3] > 0.0


@pytest.mark.parametrize("in_contact", [0, 1])
def test_estimator_rejects_a_nan_observation(in_contact):
    estimator, simulator, context = estimator_sim(GpConfig())
    bad = [np.nan, 0.0, 0.0]
    if in_contact:
        fix_reading(estimator, context, 1, bad, np.zeros(3))
    else:
        fix_reading(estimator, context, 0, np.zeros(3), bad)
    with pytest.raises(ValueError, match="non-finite"):
        simulator.AdvanceTo(0.1)


# ---------------------------------------------------------------------------
# ExplorationStrategy

_SPHERE_WORKSPACE = np.array([[-0.2, -0.2, -0.2], [0.2, 0.2, 0.2]])
# A contact point on the equator of the half-seen sphere, slightly off-axis.
_EQUATOR = np.array([0.1 * math.cos(0.3), 0.1 * math.sin(0.3), 0.0])


def strategy_sim(
    config: StrategyConfig, gp, x, has_surface=1.0, in_contact=1.0, tip=None
):
    strategy = ExplorationStrategy(
        config=config, update_period=0.2, workspace=_SPHERE_WORKSPACE
    )
    simulator = Simulator(strategy)
    context = simulator.get_mutable_context()
    strategy.GetInputPort("gp_model").FixValue(context, AbstractValue.Make(gp))
    strategy.GetInputPort("has_surface").FixValue(context, [has_surface])
    strategy.GetInputPort("in_contact").FixValue(context, [in_contact])
    strategy.GetInputPort("contact_point").FixValue(context, x)
    if tip is not None:
        strategy.GetInputPort("tip_position").FixValue(context, tip)
    return strategy, simulator, context


@pytest.mark.parametrize("single_precision", [False, True])
def test_greedy_direction_is_eq_28(single_precision):
    gp = hemisphere_gp()
    alpha = 0.04
    config = StrategyConfig(
        kind="greedy", alpha=alpha, single_precision=single_precision
    )
    strategy, simulator, context = strategy_sim(config, gp, _EQUATOR)
    np.testing.assert_array_equal(strategy.GetOutputPort("direction").Eval(context), 0)
    simulator.AdvanceTo(0.1)  # the t = 0 tick
    d = np.array(strategy.GetOutputPort("direction").Eval(context))

    # Eq. (28) by hand, with finite-difference gradients of eqs. (2) and (3)
    # of the float64 model; the float32 solves agree to ~1e-5 of alpha.
    x = _EQUATOR
    g_mean = fd_gradient(lambda p: gp.mean(p)[0], x)
    n = g_mean / np.linalg.norm(g_mean)
    g_var = fd_gradient(lambda p: gp.variance(p)[0], x)
    P = np.eye(3) - np.outer(n, n)
    expected = alpha * P @ g_var / np.linalg.norm(P @ g_var)
    np.testing.assert_allclose(d, expected, atol=1e-6 if single_precision else 1e-7)
    np.testing.assert_allclose(np.linalg.norm(d), alpha, rtol=1e-12)
    assert abs(d @ n) < 1e-9
    # ... and exactly the library's step at that precision.
    acquisition = VarianceAcquisition(single_precision=single_precision)
    np.testing.assert_allclose(
        d,
        greedy_direction(gp.normal(x)[0], acquisition.gradient(gp, x)[0], alpha),
        atol=1e-15,
    )
    # Toward the unseen lower half, where the variance is high.
    assert d[2] < -0.9 * alpha
    value = strategy.GetOutputPort("acquisition_value").Eval(context)[0]
    np.testing.assert_allclose(value, acquisition.value(gp, x)[0], rtol=1e-15)
    np.testing.assert_allclose(
        value, gp.variance(x)[0], rtol=1e-4 if single_precision else 1e-12
    )
    # With the model unchanged, the next tick keeps the direction.
    simulator.AdvanceTo(0.3)
    np.testing.assert_allclose(
        strategy.GetOutputPort("direction").Eval(context), d, atol=1e-15
    )


def test_frontier_takes_the_greedy_step_until_it_re_treads_then_the_path():
    # The half-seen sphere: its upper half is covered (contacts 4 cm apart),
    # the lower half, extrapolated, is not. The tip at 45 degrees north.
    gp = hemisphere_gp()
    x = 0.1 * np.array([math.cos(0.3), math.sin(0.3), 1.0]) / math.sqrt(2.0)
    x = x * 0.1 / np.linalg.norm(x)
    config = StrategyConfig(
        kind="frontier",
        replan_period=1.0,
        frontier_recent_time=1.0,
        frontier_patience=2.0,
    )
    strategy, simulator, context = strategy_sim(config, gp, x)

    def direction():
        return np.array(strategy.GetOutputPort("direction").Eval(context))

    variance = VarianceAcquisition(single_precision=config.single_precision)
    greedy = greedy_direction(
        gp.normal(x)[0], variance.gradient(gp, x)[0], config.alpha
    )
    # At t = 0 no contact is older than frontier_recent_time: the greedy step.
    simulator.AdvanceTo(0.5)
    np.testing.assert_allclose(direction(), greedy, atol=1e-15)
    # At t = 1 s every contact is old and one lies within 5 cm of the tip:
    # the path to the nearest vertex no contact came near, as the library
    # plans it on the same mesh, taken alpha ahead in the tangent plane.
    simulator.AdvanceTo(1.5)
    mesh = extract_surface(gp, _SPHERE_WORKSPACE, 0.03, with_variance=False)
    plan = FrontierStrategy(radius=0.05).plan(mesh, x, gp.points)
    target = mesh.vertices[plan.target]
    assert np.linalg.norm(gp.points - target, axis=1).min() > 0.05
    assert target[2] < x[2] - 0.02  # down, toward the unseen half
    d = direction_along_path(plan.path, x, config.alpha)
    n = gp.normal(x)[0]
    d -= (d @ n) * n
    np.testing.assert_allclose(direction(), config.alpha * d / np.linalg.norm(d))
    assert np.linalg.norm(direction() - greedy) > 0.01
    # The tip never gets there: after frontier_patience (the checks at 1 and
    # 2 s chose it, the one at 3 s gives it up) the greedy step for a tick,
    # then a path to another target.
    simulator.AdvanceTo(3.5)
    np.testing.assert_allclose(direction(), greedy, atol=1e-15)
    simulator.AdvanceTo(4.5)
    assert np.linalg.norm(direction() - greedy) > 0.01
    # In the uncovered half the tip finds new ground: the greedy step again.
    south = np.array([0.0, 0.0, -0.1])
    strategy.GetInputPort("contact_point").FixValue(context, south)
    simulator.AdvanceTo(5.5)
    expected = greedy_direction(
        gp.normal(south)[0],
        variance.gradient(gp, south)[0],
        config.alpha,
        previous=direction(),
    )
    np.testing.assert_allclose(direction(), expected, atol=1e-15)


def test_strategy_waits_for_a_surface():
    strategy, simulator, context = strategy_sim(
        StrategyConfig(kind="greedy"), hemisphere_gp(), _EQUATOR, has_surface=0.0
    )
    simulator.AdvanceTo(0.5)
    np.testing.assert_array_equal(strategy.GetOutputPort("direction").Eval(context), 0)
    strategy.GetInputPort("has_surface").FixValue(context, [1.0])
    simulator.AdvanceTo(0.7)
    d = strategy.GetOutputPort("direction").Eval(context)
    np.testing.assert_allclose(np.linalg.norm(d), 0.04, rtol=1e-12)


def normal_finding_config(goals, **kw) -> StrategyConfig:
    return StrategyConfig(
        kind="greedy",
        acquisition="normal_finding",
        desired_normals=[list(map(float, g)) for g in goals],
        converged_value=0.95,
        converged_time=1.0,
        **kw,
    )


def test_normal_finding_switches_goal_after_converged_time():
    gp = hemisphere_gp()
    n = gp.normal(_EQUATOR)[0]
    strategy, simulator, context = strategy_sim(
        normal_finding_config([n, -n]), gp, _EQUATOR
    )

    def goal():
        return strategy.GetOutputPort("goal_index").Eval(context)[0]

    def value():
        return strategy.GetOutputPort("acquisition_value").Eval(context)[0]

    # a = <n_d, n_F> / |n_d| = 1 at the contact point (30): above 0.95 from
    # the t = 0 tick on, so 1 s has been accumulated at the fifth tick (0.8).
    simulator.AdvanceTo(0.1)
    assert goal() == 0
    np.testing.assert_allclose(value(), 1.0, atol=1e-12)
    simulator.AdvanceTo(0.8 - 1e-6)
    assert goal() == 0
    simulator.AdvanceTo(0.8 + 1e-6)
    assert goal() == 1
    # The second goal is the opposite normal: a = -1 there, never converges.
    simulator.AdvanceTo(1.1)
    np.testing.assert_allclose(value(), -1.0, atol=1e-12)
    simulator.AdvanceTo(3.0)
    assert goal() == 1
    assert np.linalg.norm(strategy.GetOutputPort("direction").Eval(context)) > 0


def test_normal_finding_needs_contact_and_holds_still_when_done():
    gp = hemisphere_gp()
    n = gp.normal(_EQUATOR)[0]
    # Out of contact the timer never runs.
    strategy, simulator, context = strategy_sim(
        normal_finding_config([n]), gp, _EQUATOR, in_contact=0.0
    )
    simulator.AdvanceTo(2.0)
    assert strategy.GetOutputPort("goal_index").Eval(context)[0] == 0
    # In contact: found after 1 s; with every goal found, d = 0.
    strategy.GetInputPort("in_contact").FixValue(context, [1.0])
    simulator.AdvanceTo(2.0 + 0.8 - 1e-6)
    assert strategy.GetOutputPort("goal_index").Eval(context)[0] == 0
    simulator.AdvanceTo(2.0 + 0.8 + 1e-6)
    assert strategy.GetOutputPort("goal_index").Eval(context)[0] == 1
    np.testing.assert_array_equal(strategy.GetOutputPort("direction").Eval(context), 0)


@pytest.mark.parametrize("feedback", ["gp", "contact"])
def test_normal_finding_on_the_measured_normal(feedback):
    """normal_feedback "contact": in contact, (30) reads the measured normal
    unit(tip - contact point), not the GP's, and greedy steps with
    normal_servo_direction. The tip sits on a surface tilted 30 deg from the
    GP normal and the goal is that surface's normal: found after 1 s on the
    measured normal; never on the GP's (a = cos 30 < 0.95)."""
    gp = hemisphere_gp()
    x, r, alpha = _EQUATOR, 0.03, 0.04
    n_gp = gp.normal(x)[0]
    t1, _ = tangent_basis(n_gp)
    n_m = math.cos(math.radians(30)) * n_gp + math.sin(math.radians(30)) * t1
    w = tangent_basis(n_m)[0]
    goal_far = math.cos(math.radians(40)) * n_m + math.sin(math.radians(40)) * w
    config = normal_finding_config([n_m, goal_far], normal_feedback=feedback)
    config.alpha = alpha
    strategy, simulator, context = strategy_sim(config, gp, x, tip=x + r * n_m)

    def out(name):
        return np.array(strategy.GetOutputPort(name).Eval(context))

    simulator.AdvanceTo(0.1)
    if feedback == "gp":
        np.testing.assert_allclose(out("acquisition_value")[0], n_gp @ n_m, 1e-12)
        simulator.AdvanceTo(3.0)
        assert out("goal_index")[0] == 0
        return
    np.testing.assert_allclose(out("acquisition_value")[0], 1.0, atol=1e-12)
    np.testing.assert_array_equal(out("direction"), 0.0)  # at the goal: hold
    simulator.AdvanceTo(0.8 + 1e-6)
    assert out("goal_index")[0] == 1
    # The second goal, 40 deg away: a = cos 40 and the servo's full step.
    simulator.AdvanceTo(1.1)
    u = goal_far / np.linalg.norm(goal_far)
    np.testing.assert_allclose(
        out("acquisition_value")[0], math.cos(math.radians(40)), atol=1e-12
    )
    np.testing.assert_allclose(
        out("direction"), normal_servo_direction(n_m, u, alpha), atol=1e-15
    )
    assert np.linalg.norm(out("direction")) == pytest.approx(alpha)
    # Out of contact the GP's step (28) again, as with feedback "gp".
    servo_step = out("direction")
    strategy.GetInputPort("in_contact").FixValue(context, [0.0])
    simulator.AdvanceTo(1.3)
    acquisition = NormalFindingAcquisition(goal_far)
    value, gradient = acquisition.value_and_gradient(gp, x)
    np.testing.assert_allclose(out("acquisition_value")[0], value[0], rtol=1e-12)
    expected = greedy_direction(
        n_gp,
        gradient[0],
        alpha,
        servo_step,
        reversal_cosine=None if value[0] >= 0.5 else -0.5,
    )
    np.testing.assert_allclose(out("direction"), expected, atol=1e-12)
    assert not np.allclose(expected, servo_step, atol=1e-3)


def test_normal_finding_keeps_holding_still_after_the_last_goal():
    """BUG (strategy.py, ExplorationStrategy._update): once every goal is found
    the greedy direction is zeroed only on the tick of the switch; the next
    tick recomputes greedy_direction for the last goal (the `kind == "greedy"`
    branch runs whatever the goal index), so the robot slides on.
    """
    gp = hemisphere_gp()
    n = gp.normal(_EQUATOR)[0]
    strategy, simulator, context = strategy_sim(
        normal_finding_config([n]), gp, _EQUATOR
    )
    simulator.AdvanceTo(0.8 + 1e-6)
    assert strategy.GetOutputPort("goal_index").Eval(context)[0] == 1
    np.testing.assert_array_equal(strategy.GetOutputPort("direction").Eval(context), 0)
    simulator.AdvanceTo(2.0)  # five more ticks with every goal found
    assert strategy.GetOutputPort("goal_index").Eval(context)[0] == 1
    np.testing.assert_array_equal(strategy.GetOutputPort("direction").Eval(context), 0)


def _tangential_step_by_hand(gp, x, alpha, acquisition):
    """Eq. (28) for a scalar acquisition(p), by finite differences."""
    g_mean = fd_gradient(lambda p: gp.mean(p)[0], x)
    n = g_mean / np.linalg.norm(g_mean)
    g = fd_gradient(acquisition, x)
    g = g - (g @ n) * n
    return alpha * g / np.linalg.norm(g)


@pytest.mark.parametrize("below", [0.05, -0.05])
def test_strategy_applies_the_range_restriction(below):
    """z_limit set: the strategy slides on a~ = V_F + P, eqs. (31)-(32), with
    P = -c (z - z_limit)^2 below the limit. 5 cm below it (c = 100) the
    penalty's upward pull beats the variance's downward one and d turns up;
    above the limit nothing changes."""
    gp = hemisphere_gp()
    x, alpha, c = _EQUATOR, 0.04, 100.0
    z_limit = x[2] + below
    strategy, simulator, context = strategy_sim(
        StrategyConfig(
            kind="greedy",
            alpha=alpha,
            z_limit=z_limit,
            z_penalty=c,
            single_precision=False,  # compared with float64 to 1e-12
        ),
        gp,
        x,
    )
    simulator.AdvanceTo(0.1)
    d = np.array(strategy.GetOutputPort("direction").Eval(context))
    value = strategy.GetOutputPort("acquisition_value").Eval(context)[0]

    def restricted(p):
        return gp.variance(p)[0] - c * min(p[2] - z_limit, 0.0) ** 2

    unrestricted = _tangential_step_by_hand(gp, x, alpha, lambda p: gp.variance(p)[0])
    assert unrestricted[2] < -0.9 * alpha  # toward the unseen lower half
    np.testing.assert_allclose(value, restricted(x), rtol=1e-12)
    if below > 0:
        assert value == pytest.approx(gp.variance(x)[0] - c * below**2, rel=1e-12)
        np.testing.assert_allclose(
            d, _tangential_step_by_hand(gp, x, alpha, restricted), atol=1e-6
        )
        assert d[2] > 0.5 * alpha
    else:
        assert value == gp.variance(x)[0]
        np.testing.assert_allclose(d, unrestricted, atol=1e-6)


def _on_hemisphere(polar: float, azimuth: float = 0.3, radius: float = 0.1):
    return radius * np.array(
        [
            math.sin(polar) * math.cos(azimuth),
            math.sin(polar) * math.sin(azimuth),
            math.cos(polar),
        ]
    )


@pytest.mark.parametrize("goal_polar_deg, near", [(80.0, True), (20.0, False)])
def test_normal_finding_drops_the_reversal_guard_near_its_goal(goal_polar_deg, near):
    """Normal finding (30) turns back freely once a >= 0.5 (near the goal, a
    turn is right: the maximum is there), and keeps the reversal guard below.
    At the equator with n_d the GP normal 10 deg away (a ~ 0.98) and 70 deg
    away (a ~ 0.34): the first tick's step d is eq. (28) by hand; with the
    previous direction set to -d, the next tick turns back to d near the
    goal, and keeps -d far from it."""
    gp = hemisphere_gp()
    x, alpha = _EQUATOR, 0.04
    n_d = gp.normal(_on_hemisphere(math.radians(goal_polar_deg)))[0]
    config = normal_finding_config([n_d], alpha=alpha)
    strategy, simulator, context = strategy_sim(config, gp, x, in_contact=0.0)
    simulator.AdvanceTo(0.1)
    value = strategy.GetOutputPort("acquisition_value").Eval(context)[0]
    np.testing.assert_allclose(value, n_d @ gp.normal(x)[0], rtol=1e-12)
    assert (value >= 0.5) == near and (0.9 < value if near else value < 0.45)
    d = np.array(strategy.GetOutputPort("direction").Eval(context))
    np.testing.assert_allclose(
        d,
        _tangential_step_by_hand(gp, x, alpha, lambda p: n_d @ gp.normal(p)[0]),
        atol=1e-6,
    )
    # The previous direction pointed the other way (the tip overshot).
    state = context.get_mutable_discrete_state(0)
    for i in range(3):
        state.SetAtIndex(i, -d[i])
    simulator.AdvanceTo(0.3)
    again = np.array(strategy.GetOutputPort("direction").Eval(context))
    np.testing.assert_allclose(again, d if near else -d, atol=1e-12)
    assert strategy.GetOutputPort("goal_index").Eval(context)[0] == 0


def _greedy_by_hand(gp, x, alpha):
    """Eq. (28) with finite-difference gradients of the GP mean and variance."""
    g_mean = fd_gradient(lambda p: gp.mean(p)[0], x)
    n = g_mean / np.linalg.norm(g_mean)
    P = np.eye(3) - np.outer(n, n)
    g_var = P @ fd_gradient(lambda p: gp.variance(p)[0], x)
    return alpha * g_var / np.linalg.norm(g_var)


def _mesh_graph_by_hand(V, faces, a):
    """Adjacency {i: [(j, w)]} of the mesh edges, w = int_0^1 L / a(t) dt for a
    linear along the edge (29a): L (ln a_j - ln a_i) / (a_j - a_i)."""
    adjacency = {i: [] for i in range(len(V))}
    edges = set()
    for f in faces:
        for i, j in ((f[0], f[1]), (f[1], f[2]), (f[2], f[0])):
            if i != j:
                edges.add((min(i, j), max(i, j)))
    for i, j in edges:
        L = float(np.linalg.norm(V[j] - V[i]))
        if abs(a[j] - a[i]) < 1e-12 * a[i]:
            w = L / a[i]
        else:
            w = L * (math.log(a[j]) - math.log(a[i])) / (a[j] - a[i])
        adjacency[i].append((j, w))
        adjacency[j].append((i, w))
    return adjacency


def _dijkstra_by_hand(adjacency, source):
    import heapq

    dist = {source: 0.0}
    queue = [(0.0, source)]
    while queue:
        d, i = heapq.heappop(queue)
        if d > dist[i]:
            continue
        for j, w in adjacency[i]:
            if d + w < dist.get(j, math.inf):
                dist[j] = d + w
                heapq.heappush(queue, (d + w, j))
    return dist


def _point_ahead(path, s):
    """The point at arc length s along a polyline (k, 3), walking its legs."""
    for p, q in zip(path[:-1], path[1:], strict=True):
        leg = float(np.linalg.norm(q - p))
        if s <= leg:
            return p + (s / leg) * (q - p)
        s -= leg
    return path[-1]


def _global_strategy_sim(gp, x, horizon, alpha=0.04):
    config = StrategyConfig(
        kind="global",
        alpha=alpha,
        horizon=horizon,
        replan_period=1.0,
        plan_resolution=0.03,
    )
    return strategy_sim(config, gp, x)


def test_global_strategy_follows_its_plan():
    """The planned path (29) checked independently. With a horizon longer
    than the plan: it starts at the contact point, runs along mesh edges from
    the nearest vertex to the largest-variance vertex (on the unseen lower
    half), and its warped length is the shortest one, by a Dijkstra written
    here on edge costs by the closed form. With a 10 cm horizon: the first
    10 cm of that path, and d points alpha along it, in the tangent plane."""
    gp = hemisphere_gp()
    alpha = 0.04
    mesh = extract_surface(gp, _SPHERE_WORKSPACE, 0.03, with_variance=False)
    V = mesh.vertices
    a = gp.variance(V)  # the acquisition (9) at the planning mesh's vertices
    graph = _mesh_graph_by_hand(V, mesh.faces, a)
    cost = {(i, j): w for i in graph for j, w in graph[i]}
    start = int(np.argmin(np.linalg.norm(V - _EQUATOR, axis=1)))
    from_start = _dijkstra_by_hand(graph, start)
    target = max(from_start, key=lambda i: a[i])
    assert V[target][2] < -0.05  # the unseen lower half

    strategy, simulator, context = _global_strategy_sim(gp, _EQUATOR, horizon=1.0)
    np.testing.assert_array_equal(strategy.GetOutputPort("direction").Eval(context), 0)
    simulator.AdvanceTo(0.1)  # the first replan, at t = 0
    assert context.num_abstract_states() == 1
    plan = np.array(context.get_abstract_state(0).get_value())
    np.testing.assert_array_equal(plan[0], _EQUATOR)
    vertices = [int(np.flatnonzero(np.all(V == p, axis=1))[0]) for p in plan[1:]]
    assert vertices[0] == start and vertices[-1] == target
    assert all(e in cost for e in zip(vertices[:-1], vertices[1:], strict=True))
    warped = sum(cost[e] for e in zip(vertices[:-1], vertices[1:], strict=True))
    assert warped == pytest.approx(from_start[target], rel=1e-9)
    assert np.linalg.norm(np.diff(plan, axis=0), axis=1).sum() < 1.0  # uncut

    strategy, simulator, context = _global_strategy_sim(gp, _EQUATOR, horizon=0.1)
    simulator.AdvanceTo(0.1)
    d = np.array(strategy.GetOutputPort("direction").Eval(context))
    path = np.array(context.get_abstract_state(0).get_value())
    legs = np.linalg.norm(np.diff(path, axis=0), axis=1)
    assert legs.sum() == pytest.approx(0.1, rel=1e-12)
    np.testing.assert_array_equal(path[:-1], plan[: len(path) - 1])
    np.testing.assert_allclose(path[-1], _point_ahead(plan, 0.1), atol=1e-15)
    # d: the part of the vector to the point alpha ahead in the tangent plane
    # (16), rescaled to alpha.
    np.testing.assert_allclose(np.linalg.norm(d), alpha, rtol=1e-12)
    n = gp.normal(_EQUATOR)[0]
    ahead = _point_ahead(path, alpha) - _EQUATOR
    expected = ahead - (ahead @ n) * n
    np.testing.assert_allclose(
        d, alpha * expected / np.linalg.norm(expected), atol=1e-12
    )
    assert abs(d @ n) < 1e-12
    assert d[2] < 0


def test_global_strategy_falls_back_to_greedy_and_replans_on_its_period():
    gp = hemisphere_gp()
    alpha = 0.04
    strategy, simulator, context = _global_strategy_sim(gp, _EQUATOR, 0.1, alpha)

    def direction():
        return np.array(strategy.GetOutputPort("direction").Eval(context))

    def path():
        return np.array(context.get_abstract_state(0).get_value())

    simulator.AdvanceTo(0.1)
    first = path()
    # The tip reaches the end of the planned path: nothing is left to follow,
    # so d is the greedy step (28) of the last 5 Hz tick (at t = 0, at the
    # equator) until the next re-plan.
    end = first[-1].copy()
    strategy.GetInputPort("contact_point").FixValue(context, end)
    # (float32 variance solves, the default: ~1e-5 of alpha from float64)
    np.testing.assert_allclose(
        direction(), _greedy_by_hand(gp, _EQUATOR, alpha), atol=1e-6
    )
    # The ticks at 0.2 ... 0.8 s take the greedy step at the new point; the
    # plan stays as it was (re-planned once a second).
    simulator.AdvanceTo(0.99)
    np.testing.assert_array_equal(path(), first)
    np.testing.assert_allclose(direction(), _greedy_by_hand(gp, end, alpha), atol=1e-7)
    # At t = 1 s a new plan from where the tip is now, and d follows it.
    simulator.AdvanceTo(1.01)
    second = path()
    np.testing.assert_array_equal(second[0], end)
    assert not np.array_equal(second, first)
    n = gp.normal(end)[0]
    ahead = _point_ahead(second, alpha) - end
    expected = ahead - (ahead @ n) * n
    np.testing.assert_allclose(
        direction(), alpha * expected / np.linalg.norm(expected), atol=1e-12
    )


# ---------------------------------------------------------------------------
# TaskSpaceController

_TIP = np.array([0.1 * math.cos(0.3) + 0.02, 0.1 * math.sin(0.3), 0.01])


def task_space_sim(
    has_surface,
    direction,
    force,
    q_rot=(0.1, -0.2, 0.3),
    spec_changes=None,
    config=None,
):
    plant, spec, _ = cylinder_plant(tip=_TIP)
    if spec_changes:
        spec = dataclasses.replace(spec, **spec_changes)
    config = config or ControllerConfig()
    controller = TaskSpaceController(
        plant=plant, spec=spec, config=config, approach_direction=[0.0, 1.0, 0.0]
    )
    simulator = Simulator(controller)
    context = simulator.get_mutable_context()
    q = spec.q_nominal.copy()
    q[3:] = q_rot
    v = np.array([0.01, -0.02, 0.005, 0.1, 0.0, -0.1])
    controller.GetInputPort("robot_state").FixValue(context, np.concatenate([q, v]))
    gp = hemisphere_gp()
    controller.GetInputPort("gp_model").FixValue(context, AbstractValue.Make(gp))
    controller.GetInputPort("has_surface").FixValue(context, [float(has_surface)])
    controller.GetInputPort("direction").FixValue(context, np.asarray(direction))
    controller.GetInputPort("contact_force").FixValue(context, np.asarray(force))
    simulator.AdvanceTo(0.005)  # the t = 0 update only
    desired = np.array(controller.GetOutputPort("desired_state").Eval(context))
    normal = np.array(controller.GetOutputPort("surface_normal").Eval(context))
    return plant, spec, config, gp, q, desired[:6], desired[6:], normal


def tip_jacobian(plant, spec, q):
    ctx = plant.CreateDefaultContext()
    plant.SetPositions(ctx, q)
    W = plant.world_frame()
    x = plant.CalcPointsPositions(ctx, spec.tip_body.body_frame(), np.zeros(3), W)
    J = plant.CalcJacobianTranslationalVelocity(
        ctx, JacobianWrtVariable.kV, spec.tip_body.body_frame(), np.zeros(3), W, W
    )
    return x.reshape(3), J


@pytest.mark.parametrize("force_fraction, gate", [(0.5, 0.5), (1.5, 1.0)])
def test_task_space_ik_satisfies_the_tasks(force_fraction, gate):
    force_magnitude = force_fraction * ControllerConfig().gate_force
    d = np.array([0.008, -0.016, -0.028])  # shorter than max_step: not clipped
    force = force_magnitude * np.array([0.6, 0.0, 0.8])
    plant, spec, config, gp, q, q_star, qdot_star, n_used = task_space_sim(
        1.0, d, force
    )
    x, J = tip_jacobian(plant, spec, q)
    np.testing.assert_allclose(x, _TIP, atol=1e-12)
    n = gp.normal(x)[0]
    np.testing.assert_allclose(n_used, n, atol=1e-15)
    P = np.eye(3) - np.outer(n, n)
    w_t = config.posture_weight  # translation posture weight, 1e-4

    # Velocity system (19): the contact task's push along -n, weighed against
    # the translation posture damping; no tangential velocity.
    tip_velocity = J @ qdot_star
    w_c = config.push_weight
    np.testing.assert_allclose(
        n @ tip_velocity, -config.push_speed * w_c / (w_c + w_t), rtol=1e-10
    )
    np.testing.assert_allclose(P @ tip_velocity, 0.0, atol=1e-12)

    # Position system (18): the translation joints step by the projected,
    # force-gated reference step of eq. (16), k / (k + w) of it.
    k = config.tangent_stiffness
    step = q_star[:3] - q[:3]
    np.testing.assert_allclose(step, k / (k + w_t) * gate * P @ d, atol=1e-12)
    assert abs(step @ n) < 1e-12
    # The pointing task turns the tool axis toward n.
    a0 = tool_axis_in_world(plant, spec, q)
    a1 = tool_axis_in_world(plant, spec, q_star)
    assert a1 @ n > a0 @ n


_LIMIT_D = np.array([0.008, -0.016, -0.028])


def _limited_step(spec_changes):
    """q* - q of the task-space controller with the tip on the GP surface, a
    full force gate and the robot spec changed as given; and the GP normal."""
    force = 1.5 * ControllerConfig().gate_force * np.array([0.6, 0.0, 0.8])
    plant, spec, config, gp, q, q_star, qdot_star, n = task_space_sim(
        1.0, _LIMIT_D, force, spec_changes=spec_changes
    )
    return q_star - q, qdot_star, n, config, spec


def _translation_step_by_hand(config, n, limit_row, limit_stiffness, residual):
    """The position system (18) on the translation joints, by hand: the
    cylinder's tip moves with them one to one (J = [I 0]) and its rotations
    do not move it, so the tangent task k P_n, the posture w I and one limit
    row K e e^T (toward the band, by ``residual``) give
    (k P + w I + K e e^T) dq = k P d + K residual e."""
    k, w = config.tangent_stiffness, config.posture_weight
    P = np.eye(3) - np.outer(n, n)
    e = np.eye(3)[limit_row]
    A = k * P + w * np.eye(3) + limit_stiffness * np.outer(e, e)
    return np.linalg.solve(A, k * P @ _LIMIT_D + limit_stiffness * residual * e)


@pytest.mark.parametrize(
    "changes, row, penetration, sign",
    [
        # The tip (z = 0.01 m) 5 mm above z_max: 1.5 cm past the band's edge
        # (margin 1 cm), pushed down.
        ({"max_tip_height": 0.005}, 2, 0.015, -1.0),
        # 5 mm below z_min: 1.5 cm short of the band, pushed up.
        ({"min_tip_height": 0.015}, 2, 0.015, 1.0),
        # The x joint 2 cm from its upper limit (margin 5 cm): 3 cm into the
        # band, pulled back.
        (
            {
                "lower": np.r_[-1.0, np.full(5, -np.inf)],
                "upper": np.r_[_TIP[0] + 0.02, np.full(5, np.inf)],
                "joint_limit_weight": 50.0,
            },
            0,
            0.03,
            -1.0,
        ),
    ],
)
def test_task_space_enforces_the_height_and_joint_limits(
    changes, row, penetration, sign
):
    """The robot's tip-height and joint-limit tasks act inside the 100 Hz
    system: q* moves the joint (the tip) by the closed form of the position
    system with the limit row's stiffness weight (v / margin)^2; the
    rotations and the velocity command are those without the limit."""
    free, free_qdot, n, config, spec = _limited_step(None)
    step, qdot, n_limited, _, spec = _limited_step(changes)
    np.testing.assert_array_equal(n_limited, n)
    if row == 2:
        weight, margin = spec.height_limit_weight, spec.height_limit_margin
    else:
        weight, margin = spec.joint_limit_weight, spec.joint_limit_margin
    stiffness = weight * (penetration / margin) ** 2
    expected = _translation_step_by_hand(config, n, row, stiffness, sign * penetration)
    np.testing.assert_allclose(step[:3], expected, atol=1e-12)
    # Without the limit the same formula with no limit row: the limit moved it.
    np.testing.assert_allclose(
        free[:3], _translation_step_by_hand(config, n, row, 0.0, 0.0), atol=1e-12
    )
    # The limit row draws the joint toward the band's edge, q + sign v.
    edge = sign * penetration
    assert abs(step[row] - edge) < abs(free[row] - edge) - 1e-3
    np.testing.assert_allclose(step[3:], free[3:], atol=1e-12)
    np.testing.assert_allclose(qdot, free_qdot, atol=1e-12)


def test_task_space_limits_are_inert_inside_their_bands():
    free, free_qdot, *_ = _limited_step(None)
    inside = {
        "min_tip_height": -0.2,
        "max_tip_height": 0.2,
        "lower": np.full(6, -2.0),
        "upper": np.full(6, 2.0),
        "joint_limit_weight": 50.0,
    }
    step, qdot, *_ = _limited_step(inside)
    np.testing.assert_allclose(step, free, atol=1e-15)
    np.testing.assert_allclose(qdot, free_qdot, atol=1e-15)


def test_task_space_approaches_before_the_first_surface():
    d = np.array([0.01, -0.02, -0.035])  # ignored until has_surface
    plant, spec, config, gp, q, q_star, qdot_star, n_used = task_space_sim(
        0.0, d, np.zeros(3)
    )
    approach = np.array([0.0, 1.0, 0.0])
    np.testing.assert_allclose(n_used, -approach)
    _, J = tip_jacobian(plant, spec, q)
    w = config.push_weight
    np.testing.assert_allclose(
        J @ qdot_star,
        approach * config.push_speed * w / (w + config.posture_weight),
        atol=1e-12,
    )
    np.testing.assert_allclose(q_star[:3], q[:3], atol=1e-12)


# ---------------------------------------------------------------------------
# JointPdLimitForceController


def joint_controller(plant, spec, config=None):
    return JointPdLimitForceController(
        plant=plant, spec=spec, config=config or ControllerConfig(), time_step=1e-3
    )


def test_joint_pd_torque_is_eqs_20_to_22():
    plant, spec, _ = cylinder_plant()
    config = ControllerConfig(compliance=0.8)
    controller = joint_controller(plant, spec, config)
    context = controller.CreateDefaultContext()
    rng = np.random.default_rng(11)
    q = spec.q_nominal + np.r_[rng.normal(scale=0.02, size=3), 0.1, -0.2, 0.3]
    v = rng.normal(scale=0.05, size=6)
    q_star = q + rng.normal(scale=0.01, size=6)
    qdot_star = rng.normal(scale=0.05, size=6)
    n = np.array([0.3, -0.8, 0.5])
    n /= np.linalg.norm(n)
    controller.GetInputPort("robot_state").FixValue(context, np.r_[q, v])
    controller.GetInputPort("desired_state").FixValue(context, np.r_[q_star, qdot_star])
    controller.GetInputPort("surface_normal").FixValue(context, n)
    controller.GetInputPort("contact_force").FixValue(context, np.zeros(3))
    u = np.array(controller.GetOutputPort("actuation").Eval(context))

    # By hand: the tip sits at the rotation centre, so J_pos = [I 0] and
    # p = J^T n = (n, 0) (23); P = I - gamma p p^T / p^T p (22);
    # Kp_hat = P Kp P (21); only the stiffness is projected (20).
    kp = np.r_[[config.kp_translation] * 3, [config.kp_rotation] * 3]
    kd = np.r_[[config.kd_translation] * 3, [config.kd_rotation] * 3]
    p = np.r_[n, 0.0, 0.0, 0.0]
    P = np.eye(6) - config.compliance * np.outer(p, p) / (p @ p)
    kp_hat = P @ np.diag(kp) @ P
    tau = kp_hat @ (q_star - q) + kd * (qdot_star - v)
    # Gravity compensation: everything outboard of the z joint, 0.85 kg.
    tau[2] += MASS_BELOW_Z_JOINT * G
    # The actuators are in joint order (x, y, z, roll, pitch, yaw).
    np.testing.assert_allclose(u, tau, rtol=1e-12, atol=1e-9)


def test_joint_pd_cartesian_compliance_mode():
    """compliance_mode=cartesian: Kp_hat of cartesian_compliant_stiffness,
    so a purely normal joint offset of the tip makes no stiffness torque."""
    plant, spec, _ = cylinder_plant()
    config = ControllerConfig(compliance=1.0, compliance_mode="cartesian")
    controller = joint_controller(plant, spec, config)
    context = controller.CreateDefaultContext()
    q = spec.q_nominal + np.r_[0.01, -0.02, 0.0, 0.1, -0.2, 0.3]
    n = np.array([0.3, -0.8, 0.5])
    n /= np.linalg.norm(n)
    controller.GetInputPort("robot_state").FixValue(context, np.r_[q, np.zeros(6)])
    controller.GetInputPort("surface_normal").FixValue(context, n)
    controller.GetInputPort("contact_force").FixValue(context, np.zeros(3))
    kp = np.r_[[config.kp_translation] * 3, [config.kp_rotation] * 3]
    gravity = np.zeros(6)
    gravity[2] = MASS_BELOW_Z_JOINT * G

    def torque(dq):
        controller.GetInputPort("desired_state").FixValue(
            context, np.r_[q + dq, np.zeros(6)]
        )
        return np.array(controller.GetOutputPort("actuation").Eval(context)) - gravity

    # The tip sits at the rotation centre: J_pos = [I 0], K_x = 300 I.
    normal = np.r_[0.01 * n, 0.0, 0.0, 0.0]
    np.testing.assert_allclose(torque(normal), 0.0, atol=1e-9)
    tangent = np.cross(n, [0.0, 0.0, 1.0])
    sideways = np.r_[0.01 * tangent, 0.0, 0.0, 0.0]
    np.testing.assert_allclose(torque(sideways), kp * sideways, rtol=1e-9, atol=1e-9)
    rotation = np.r_[0.0, 0.0, 0.0, 0.02, 0.0, 0.0]
    np.testing.assert_allclose(torque(rotation), kp * rotation, rtol=1e-9, atol=1e-9)


def test_cartesian_compliance_needs_stiffness_on_every_joint():
    plant, spec, _ = cylinder_plant()
    kp = np.array(spec.kp, dtype=float)
    kp[4] = 0.0
    with pytest.raises(ValueError, match="positive stiffness on every joint"):
        joint_controller(
            plant,
            dataclasses.replace(spec, kp=kp),
            ControllerConfig(compliance_mode="cartesian"),
        )


def test_joint_controller_holds_the_robot_against_gravity():
    # q* = q, qdot* = 0, and the compliance direction along z (a floor
    # normal): the z stiffness is projected away, so only the gravity
    # compensation keeps the robot from falling.
    builder = DiagramBuilder()
    plant, spec, _ = cylinder_plant()
    plant = builder.AddSystem(plant)
    controller = builder.AddSystem(joint_controller(plant, spec))
    builder.Connect(
        plant.get_state_output_port(), controller.GetInputPort("robot_state")
    )
    builder.Connect(
        controller.GetOutputPort("actuation"), plant.get_actuation_input_port()
    )
    builder.ExportInput(controller.GetInputPort("desired_state"), "desired_state")
    builder.ExportInput(controller.GetInputPort("surface_normal"), "surface_normal")
    builder.ExportInput(controller.GetInputPort("contact_force"), "contact_force")
    diagram = builder.Build()
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    x0 = np.r_[spec.q_nominal, np.zeros(6)]
    diagram.GetInputPort("desired_state").FixValue(context, x0)
    diagram.GetInputPort("surface_normal").FixValue(context, [0.0, 0.0, 1.0])
    diagram.GetInputPort("contact_force").FixValue(context, np.zeros(3))
    simulator.AdvanceTo(1.0)
    x = plant.GetPositionsAndVelocities(plant.GetMyContextFromRoot(context))
    np.testing.assert_allclose(x, x0, atol=1e-9)


def wrist_spin(implicit: bool, duration: float = 0.05, joints: str = "all"):
    """The cylinder robot alone, its PD holding a pose with the pitch at
    1.32 rad (76 deg, near the roll-pitch-yaw gimbal lock), started with
    roll and yaw turning at +-0.2 rad/s (the mode in which they cancel at
    the tool). Returns the wrist speeds (3, steps) and commanded wrist
    torques (3, steps), one column per 1 ms."""
    builder = DiagramBuilder()
    plant = builder.AddSystem(MultibodyPlant(time_step=1e-3))
    scenario = cylinder_scenario()
    scenario.controller.implicit_joint_damping = implicit
    scenario.controller.implicit_damping_joints = joints
    handles = add_cylinder_robot(plant, scenario)
    plant.Finalize()
    spec = cylinder_robot_spec(plant, scenario, handles)
    controller = builder.AddSystem(joint_controller(plant, spec, scenario.controller))
    builder.Connect(
        plant.get_state_output_port(), controller.GetInputPort("robot_state")
    )
    builder.Connect(
        controller.GetOutputPort("actuation"), plant.get_actuation_input_port()
    )
    for port in ("desired_state", "surface_normal", "contact_force"):
        builder.ExportInput(controller.GetInputPort(port), port)
    states = LogVectorOutput(plant.get_state_output_port(), builder, 1e-3)
    torques = LogVectorOutput(controller.GetOutputPort("actuation"), builder, 1e-3)
    diagram = builder.Build()
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    q0 = spec.q_nominal.copy()
    q0[4] = 1.32
    v0 = np.r_[0.0, 0.0, 0.0, 0.2, 0.0, -0.2]
    plant_context = plant.GetMyMutableContextFromRoot(context)
    plant.SetPositions(plant_context, q0)
    plant.SetVelocities(plant_context, v0)
    diagram.GetInputPort("desired_state").FixValue(context, np.r_[q0, np.zeros(6)])
    diagram.GetInputPort("surface_normal").FixValue(context, [0.0, 0.0, 1.0])
    diagram.GetInputPort("contact_force").FixValue(context, np.zeros(3))
    simulator.AdvanceTo(duration)
    return states.FindLog(context).data()[9:12], torques.FindLog(context).data()[3:6]


def test_explicit_wrist_damping_spins_up_near_gimbal_lock():
    """Kd = 1 N m s/rad applied from the step's starting velocity on a mode
    of effective inertia ~3e-4 kg m^2: kd dt / I > 2, so the damping
    amplifies the roll-yaw spin about 2x per step until the commanded
    torque passes the 50 N m effort limit (docs/reliability.md)."""
    speeds, torques = wrist_spin(implicit=False, duration=0.01)
    assert np.abs(speeds[:, 8]).max() > 100 * 0.2
    assert np.abs(torques).max() > 50.0


@pytest.mark.parametrize("joints", ["all", "wrist"])
def test_implicit_joint_damping_damps_the_wrist_near_gimbal_lock(joints):
    """The same start with the damping in the plant's joint model, which
    the discrete solver integrates implicitly (on every joint, or on the
    wrist's only): the spin decays and the controller commands only the
    stiffness and gravity torques."""
    speeds, torques = wrist_spin(implicit=True, joints=joints)
    assert np.abs(speeds[:, 2]).max() < 0.2
    assert np.abs(speeds[:, -1]).max() < 0.01
    assert np.abs(torques).max() < 0.01


@pytest.mark.parametrize("joints", ["all", "wrist"])
def test_implicit_joint_damping_keeps_only_the_reference_damping_in_the_pd(joints):
    """(20) split: the controller applies Kd qdot* - (Kd - D) qdot and the
    plant -D qdot, with D = Kd on every joint, or on the wrist's only (the
    arm's x, y, z damping then stays the controller's)."""
    plant = MultibodyPlant(time_step=1e-3)
    scenario = cylinder_scenario()
    scenario.controller.implicit_joint_damping = True
    scenario.controller.implicit_damping_joints = joints
    handles = add_cylinder_robot(plant, scenario)
    plant.Finalize()
    spec = cylinder_robot_spec(plant, scenario, handles)
    c = scenario.controller
    kd = np.r_[[c.kd_translation] * 3, [c.kd_rotation] * 3]
    D = kd if joints == "all" else np.r_[0.0, 0.0, 0.0, [c.kd_rotation] * 3]
    context = plant.CreateDefaultContext()
    damping = np.concatenate(
        [plant.get_joint(i).GetDampingVector(context) for i in plant.GetJointIndices()]
    )
    np.testing.assert_array_equal(damping, D)
    np.testing.assert_array_equal(spec.plant_joint_damping, D)
    np.testing.assert_array_equal(spec.kd, kd)
    controller = joint_controller(plant, spec, c)
    ctx = controller.CreateDefaultContext()
    q = spec.q_nominal
    v = np.r_[0.01, -0.02, 0.03, 0.1, -0.2, 0.3]
    qdot_star = np.r_[0.05, 0.0, -0.05, 0.0, 0.1, 0.0]
    controller.GetInputPort("robot_state").FixValue(ctx, np.r_[q, v])
    controller.GetInputPort("desired_state").FixValue(ctx, np.r_[q, qdot_star])
    controller.GetInputPort("surface_normal").FixValue(ctx, [0.0, 0.0, 1.0])
    controller.GetInputPort("contact_force").FixValue(ctx, np.zeros(3))
    u = np.array(controller.GetOutputPort("actuation").Eval(ctx))
    u[2] -= MASS_BELOW_Z_JOINT * G
    np.testing.assert_allclose(u, kd * qdot_star - (kd - D) * v, rtol=1e-12, atol=1e-12)


def test_effort_monitor_counts_the_plants_joint_damping_as_the_controllers():
    limits = np.array([10.0, 5.0])
    B = np.array([[1.0, 0.0], [0.0, 0.0], [0.0, 1.0]])  # 3 velocities, 2 motors
    damping = np.array([2.0, 7.0, 4.0])
    monitor = EffortMonitor(
        effort_limits=limits,
        period=1e-3,
        joint_damping=damping,
        actuation_matrix=B,
        num_positions=4,
    )
    context = monitor.CreateDefaultContext()
    u = np.array([1.0, -1.0])
    v = np.array([0.5, 100.0, 0.5])
    monitor.GetInputPort("actuation").FixValue(context, u)
    monitor.GetInputPort("robot_state").FixValue(context, np.r_[np.zeros(4), v])
    updated = monitor.EvalUniquePeriodicDiscreteUpdate(context)
    # Motor 0: |1 - 2 * 0.5| / 10 = 0; motor 1: |-1 - 4 * 0.5| / 5 = 0.6.
    assert updated.get_vector(0).GetAtIndex(0) == pytest.approx(0.6)


def test_limit_force_law_pulls_back_above_the_limit():
    plant, spec, _ = cylinder_plant()
    config = ControllerConfig()
    law = LimitForceConfig(
        force_limit=config.force_limit,
        gain=config.limit_force_gain,
        decay_time=config.limit_force_decay_time,
        proportional_gain=config.limit_force_proportional_gain,
    )
    controller = joint_controller(plant, spec, config)
    simulator = Simulator(controller)
    context = simulator.get_mutable_context()
    q = spec.q_nominal
    controller.GetInputPort("robot_state").FixValue(context, np.r_[q, np.zeros(6)])
    # Pushing into the -y face: q* is 1 cm deeper than q along +y.
    q_star = q + np.r_[0.0, 0.01, 0.0, 0.0, 0.0, 0.0]
    controller.GetInputPort("desired_state").FixValue(
        context, np.r_[q_star, 0.0, 0.05, 0.0, 0.0, 0.0, 0.0]
    )
    controller.GetInputPort("surface_normal").FixValue(context, [0.0, -1.0, 0.0])
    controller.GetInputPort("contact_force").FixValue(context, np.zeros(3))

    def actuation():
        return np.array(controller.GetOutputPort("actuation").Eval(context))

    def state():
        return np.array(controller.GetOutputPort("limit_force_state").Eval(context))

    u_free = actuation()
    simulator.AdvanceTo(0.0505)  # 51 updates (t = 0, ..., 0.050) at zero force
    np.testing.assert_array_equal(state()[0], 0.0)
    np.testing.assert_array_equal(actuation(), u_free)

    # 5 N from the object (outward, -y), 2 N above the 3 N limit.
    F = 5.0
    controller.GetInputPort("contact_force").FixValue(context, [0.0, -F, 0.0])
    simulator.AdvanceTo(0.1005)  # 50 updates, t = 0.051, ..., 0.100
    e = state()[0]
    np.testing.assert_allclose(e, 50 * 1e-3 * (F - config.force_limit), rtol=1e-9)
    np.testing.assert_allclose(state()[1:4], [0.0, -1.0, 0.0], atol=1e-15)
    # u_f = (k_f e + k_p (F - F_lim)) J^T n_c with J^T n_c = (0, -1, 0, 0, 0, 0):
    # a pull back out of the object, against the push (+y).
    pull = config.limit_force_gain * e + config.limit_force_proportional_gain * (
        F - config.force_limit
    )
    jt_nc = np.array([0.0, -1.0, 0.0, 0.0, 0.0, 0.0])
    du = actuation() - u_free
    np.testing.assert_allclose(du, pull * jt_nc, atol=1e-9)
    assert du @ jt_nc > 10.0
    assert actuation()[1] < u_free[1]

    # The integral saturates at the anti-windup bound ...
    simulator.AdvanceTo(0.2005)
    np.testing.assert_allclose(state()[0], law.max_state, rtol=1e-12)
    # ... and releases exponentially (tau = 0.2 s) once the force is gone,
    # keeping the last measured normal.
    controller.GetInputPort("contact_force").FixValue(context, np.zeros(3))
    simulator.AdvanceTo(0.3005)  # 100 updates, t = 0.201, ..., 0.300
    np.testing.assert_allclose(
        state()[0], law.max_state * math.exp(-0.1 / law.decay_time), rtol=1e-9
    )
    np.testing.assert_allclose(state()[1:4], [0.0, -1.0, 0.0], atol=1e-15)


def limit_force_rig(config, qdot_star):
    """The joint controller on the cylinder robot at rest in a Simulator,
    its reference at q with ``qdot_star`` and the surface normal -y."""
    plant, spec, _ = cylinder_plant()
    controller = joint_controller(plant, spec, config)
    simulator = Simulator(controller)
    context = simulator.get_mutable_context()
    q = spec.q_nominal
    controller.GetInputPort("robot_state").FixValue(context, np.r_[q, np.zeros(6)])
    controller.GetInputPort("desired_state").FixValue(context, np.r_[q, qdot_star])
    controller.GetInputPort("surface_normal").FixValue(context, [0.0, -1.0, 0.0])
    return controller, simulator, context


@pytest.mark.parametrize("cap", [False, True])
def test_limit_force_cap_leaves_no_pull_after_lift_off(cap):
    """controller.limit_force_cap_at_force in the 1 kHz controller: after
    0.1 s at 5 N the state e is the same either way; once the force is gone
    the stored pull k_f e is still applied without the cap and not with it,
    and in contact the torque is the uncapped one (k_f e < F)."""
    config = ControllerConfig(limit_force_cap_at_force=cap)
    controller, simulator, context = limit_force_rig(
        config, [0.0, 0.05, 0.0, 0.0, 0.0, 0.0]
    )
    controller.GetInputPort("contact_force").FixValue(context, np.zeros(3))
    u_free = np.array(controller.GetOutputPort("actuation").Eval(context))
    F = 5.0
    controller.GetInputPort("contact_force").FixValue(context, [0.0, -F, 0.0])
    simulator.AdvanceTo(0.0205)  # 21 updates at 5 N
    e = controller.GetOutputPort("limit_force_state").Eval(context)[0]
    np.testing.assert_allclose(e, 21e-3 * (F - config.force_limit), rtol=1e-9)
    jt_nc = np.array([0.0, -1.0, 0.0, 0.0, 0.0, 0.0])
    du = np.array(controller.GetOutputPort("actuation").Eval(context)) - u_free
    pull = config.limit_force_gain * e + config.limit_force_proportional_gain * (
        F - config.force_limit
    )
    np.testing.assert_allclose(du, pull * jt_nc, atol=1e-9)
    # Lift-off: no force, e still stored (released over tau = 0.2 s).
    controller.GetInputPort("contact_force").FixValue(context, np.zeros(3))
    assert controller.GetOutputPort("limit_force_state").Eval(context)[0] == e
    du = np.array(controller.GetOutputPort("actuation").Eval(context)) - u_free
    expected = 0.0 if cap else config.limit_force_gain * e
    np.testing.assert_allclose(du, expected * jt_nc, atol=1e-9)


def test_limit_force_filter_low_passes_the_force_the_law_reads():
    """limit_force_filter_time tau: the law reads f_k = f_k-1 + w (F - f_k-1),
    w = dt / (tau + dt); a 500 Hz alternating reading (the wrist sensor's
    chatter) is cut to w / (2 - w) of its size and does not engage the law.
    """
    tau, dt = 0.005, 1e-3
    config = ControllerConfig(limit_force_filter_time=tau)
    controller, simulator, context = limit_force_rig(config, np.zeros(6))
    port = controller.GetInputPort("contact_force")
    port.FixValue(context, np.zeros(3))

    def state():
        return np.array(controller.GetOutputPort("limit_force_state").Eval(context))

    w = dt / (tau + dt)
    # A 6 N reading flipping sign every step, for 0.2 s: the filtered force
    # stays below the 3 N limit, so e stays 0.
    for k in range(200):
        port.FixValue(context, [0.0, 6.0 * (-1) ** k, 0.0])
        simulator.AdvanceTo((k + 1) * dt - 5e-4)
        assert abs(state()[5]) <= 6.0 * w + 1e-12  # its largest: the first step
    np.testing.assert_allclose(abs(state()[5]), 6.0 * w / (2.0 - w), rtol=1e-6)
    assert state()[0] == 0.0
    # A 5 N step: the filtered force rises as 5 (1 - (1 - w)^k).
    start = state()[4:7]
    port.FixValue(context, [0.0, -5.0, 0.0])
    t0 = context.get_time()
    simulator.AdvanceTo(t0 + 10 * dt)
    expected = -5.0 + (start[1] + 5.0) * (1.0 - w) ** 10
    np.testing.assert_allclose(state()[5], expected, rtol=1e-9)
    # Without the filter the law reads the raw force: one update stores it.
    raw, raw_sim, raw_context = limit_force_rig(ControllerConfig(), np.zeros(6))
    raw.GetInputPort("contact_force").FixValue(raw_context, [0.0, -5.0, 0.0])
    raw_sim.AdvanceTo(0.5 * dt)  # the update at t = 0
    raw_state = raw.GetOutputPort("limit_force_state").Eval(raw_context)
    np.testing.assert_array_equal(raw_state[4:7], [0.0, -5.0, 0.0])


# ---------------------------------------------------------------------------
# ExplorationMonitor


class _Signals(LeafSystem):
    """Test source: the tip on a circle and a contact force profile in time."""

    def __init__(self, radius, omega, force_profile):
        super().__init__()
        self._radius, self._omega, self._force = radius, omega, force_profile
        self.DeclareVectorOutputPort("tip_position", BasicVector(3), self._tip)
        self.DeclareVectorOutputPort("contact_force", BasicVector(3), self._contact)

    def _tip(self, context, output):
        t = context.get_time()
        r, w = self._radius, self._omega
        output.SetFromVector([r * math.cos(w * t), r * math.sin(w * t), 0.3])

    def _contact(self, context, output):
        output.SetFromVector([0.0, 0.0, self._force(context.get_time())])


def monitor_sim(period, threshold, settle, radius, omega, force_profile):
    builder = DiagramBuilder()
    signals = builder.AddSystem(_Signals(radius, omega, force_profile))
    monitor = builder.AddSystem(
        ExplorationMonitor(
            period=period, contact_threshold=threshold, settle_time=settle
        )
    )
    for name in ("tip_position", "contact_force"):
        builder.Connect(signals.GetOutputPort(name), monitor.GetInputPort(name))
    for name in ("travel", "max_contact_force", "first_contact_time"):
        builder.ExportOutput(monitor.GetOutputPort(name), name)
    diagram = builder.Build()
    simulator = Simulator(diagram)
    return diagram, simulator


def test_monitor_integrates_the_path_length():
    period, radius, omega = 0.01, 0.2, 1.5
    diagram, simulator = monitor_sim(period, 1.0, 0.5, radius, omega, lambda t: 0.0)
    context = simulator.get_mutable_context()
    assert diagram.GetOutputPort("travel").Eval(context)[0] == 0.0
    simulator.AdvanceTo(1.0 + period / 2)  # samples at 0, 0.01, ..., 1.0
    travel = diagram.GetOutputPort("travel").Eval(context)[0]
    # 100 chords of the circle, each 2 r sin(omega dt / 2).
    chord = 2.0 * radius * math.sin(omega * period / 2.0)
    np.testing.assert_allclose(travel, 100 * chord, rtol=1e-9)
    np.testing.assert_allclose(travel, radius * omega * 1.0, rtol=1e-4)
    assert math.isnan(diagram.GetOutputPort("first_contact_time").Eval(context)[0])
    assert diagram.GetOutputPort("max_contact_force").Eval(context)[0] == 0.0


def test_monitor_first_contact_and_peak_force():
    # A 2 N/s ramp from t = 0.2 (crosses 1.45 N at t = 0.925), a peak of 6 N
    # at t = 2.3, then down to 2 N.
    def force(t):
        if t < 2.0:
            return max(0.0, 2.0 * (t - 0.2))
        return max(2.0, 6.0 - 8.0 * abs(t - 2.3))

    period = 0.01
    diagram, simulator = monitor_sim(period, 1.45, 0.5, 0.1, 0.0, force)
    context = simulator.get_mutable_context()

    def out(name):
        return diagram.GetOutputPort(name).Eval(context)[0]

    simulator.AdvanceTo(0.9 + period / 2)
    assert math.isnan(out("first_contact_time"))
    simulator.AdvanceTo(1.2 + period / 2)
    # First sample strictly above the threshold: t = 0.93 (F = 1.46 N).
    np.testing.assert_allclose(out("first_contact_time"), 0.93, atol=1e-9)
    # The peak is only recorded from settle_time (0.5 s) after first contact.
    assert out("max_contact_force") == 0.0
    simulator.AdvanceTo(3.0 + period / 2)
    samples = [force(k * period) for k in range(143, 301)]  # t >= 0.93 + 0.5
    np.testing.assert_allclose(out("max_contact_force"), max(samples), rtol=1e-12)
    np.testing.assert_allclose(out("max_contact_force"), 6.0, atol=1e-9)
    # Travel of a resting tip is zero.
    assert out("travel") == 0.0


# ---------------------------------------------------------------------------
# SurfaceVisualizer


@pytest.fixture(scope="module")
def meshcat():
    return Meshcat()


def surface_visualizer_sim(meshcat, **kwargs):
    """A SurfaceVisualizer in a Simulator with its inputs fixed (no surface
    yet); returns the visualizer, the simulator and the hemisphere GP."""
    gp = hemisphere_gp()
    visualizer = SurfaceVisualizer(meshcat=meshcat, period=0.1, chunk=5, **kwargs)
    simulator = Simulator(visualizer)
    context = simulator.get_mutable_context()
    visualizer.GetInputPort("surface_mesh").FixValue(
        context, AbstractValue.Make(SurfaceMesh.empty())
    )
    visualizer.GetInputPort("surface_version").FixValue(context, [0.0])
    visualizer.GetInputPort("gp_model").FixValue(context, AbstractValue.Make(gp))
    visualizer.GetInputPort("tip_position").FixValue(context, _TIP)
    visualizer.GetInputPort("contact_point").FixValue(context, _EQUATOR)
    visualizer.GetInputPort("surface_normal").FixValue(context, [1.0, 0.0, 0.0])
    visualizer.GetInputPort("direction").FixValue(context, [0.0, 0.0, -0.04])
    simulator.Initialize()
    return visualizer, simulator, gp


def test_surface_visualizer_draws_into_meshcat(meshcat):
    visualizer, simulator, gp = surface_visualizer_sim(meshcat)
    context = simulator.get_mutable_context()
    mesh = extract_surface(gp, _SPHERE_WORKSPACE, 0.02)
    for name in ("normal", "variance_gradient", "projected_gradient", "direction"):
        assert meshcat.HasPath(f"{PREFIX}/arrows/{name}")
    assert not meshcat.HasPath(f"{PREFIX}/surface/0000")
    simulator.AdvanceTo(0.25)
    assert not meshcat.HasPath(f"{PREFIX}/surface/0000")
    visualizer.GetInputPort("surface_mesh").FixValue(context, AbstractValue.Make(mesh))
    visualizer.GetInputPort("surface_version").FixValue(context, [1.0])
    simulator.AdvanceTo(0.65)
    assert meshcat.HasPath(f"{PREFIX}/surface/0000")
    assert not meshcat.HasPath(f"{PREFIX}/surface/0001")
    # 40 tactile points, drawn once at least `chunk` are new.
    assert meshcat.HasPath(f"{PREFIX}/points/00000")
    # Seven publishes (0, 0.1, ..., 0.6): one path chunk of five segments.
    assert meshcat.HasPath(f"{PREFIX}/path/00000")
    assert not meshcat.HasPath(f"{PREFIX}/path/00001")


@pytest.mark.parametrize("keep", [True, False])
def test_surface_visualizer_keeps_past_surfaces_only_when_asked(meshcat, keep):
    """keep_surfaces (a recording's replay) leaves every surface in Meshcat;
    without it each new surface deletes the last, so memory stays flat."""
    visualizer, simulator, gp = surface_visualizer_sim(meshcat, keep_surfaces=keep)
    context = simulator.get_mutable_context()
    mesh = extract_surface(gp, _SPHERE_WORKSPACE, 0.02)
    visualizer.GetInputPort("surface_mesh").FixValue(context, AbstractValue.Make(mesh))
    for version in (1.0, 2.0, 3.0):
        visualizer.GetInputPort("surface_version").FixValue(context, [version])
        simulator.AdvanceTo(simulator.get_context().get_time() + 0.15)
    assert meshcat.HasPath(f"{PREFIX}/surface/0002")
    for past in ("0000", "0001"):
        assert meshcat.HasPath(f"{PREFIX}/surface/{past}") == keep


def measured_normal_sim(config, force, contact_point=None):
    """One t = 0 update of a TaskSpaceController at the nominal pose over
    the hemisphere GP, in contact with ``force``; returns the GP, the tip
    centre and the ``surface_normal`` output. ``contact_point``, if given,
    maps (tip centre, spec) to the sensor's contact point."""
    plant, spec, _ = cylinder_plant(tip=_TIP)
    controller = TaskSpaceController(
        plant=plant, spec=spec, config=config, approach_direction=[0.0, 1.0, 0.0]
    )
    simulator = Simulator(controller)
    context = simulator.get_mutable_context()
    q = spec.q_nominal.copy()
    controller.GetInputPort("robot_state").FixValue(
        context, np.concatenate([q, np.zeros(6)])
    )
    gp = hemisphere_gp()
    controller.GetInputPort("gp_model").FixValue(context, AbstractValue.Make(gp))
    controller.GetInputPort("has_surface").FixValue(context, [1.0])
    controller.GetInputPort("direction").FixValue(context, np.zeros(3))
    controller.GetInputPort("contact_force").FixValue(context, force)
    x, _ = tip_jacobian(plant, spec, q)
    if contact_point is not None:
        controller.GetInputPort("contact_point").FixValue(
            context, contact_point(x, spec)
        )
    simulator.AdvanceTo(0.005)
    n = np.array(controller.GetOutputPort("surface_normal").Eval(context))
    return gp, x, n


@pytest.mark.parametrize("beta", [0.0, 0.5, 1.0])
def test_task_space_blends_the_measured_contact_normal(beta):
    """measured_normal_weight mixes the contact force direction into n_F."""
    force = np.array([0.0, 0.0, 3.0])  # the object pushes the tip straight up
    gp, x, n = measured_normal_sim(ControllerConfig(measured_normal_weight=beta), force)
    n_gp = gp.normal(x)[0]
    expected = (1 - beta) * n_gp + beta * force / 3.0
    np.testing.assert_allclose(n, expected / np.linalg.norm(expected), atol=1e-12)


@pytest.mark.parametrize("source", ["force", "contact_point"])
def test_task_space_reads_the_measured_normal_from_its_source(source):
    """A force leaning back 17 deg against the sliding (friction 0.3) and the
    contact point straight below the tip: with ``measured_normal_source``
    "contact_point" the blended normal uses the point's direction, which
    is the true one, and ignores the force's."""
    config = ControllerConfig(measured_normal_weight=1.0, measured_normal_source=source)
    force = 3.0 * np.array([-0.3, 0.0, 1.0])
    _, _, n = measured_normal_sim(
        config, force, lambda x, spec: x - spec.tip_radius * np.array([0, 0, 1.0])
    )
    expected = force / np.linalg.norm(force) if source == "force" else [0.0, 0.0, 1.0]
    np.testing.assert_allclose(n, expected, atol=1e-12)


def test_task_space_cuts_a_remote_reference_to_max_step():
    """Eq. (16): a remote reference is interpolated, still on the tangent plane."""
    d = np.array([0.05, -0.1, -0.15])  # far longer than max_step
    force = 3.0 * np.array([0.6, 0.0, 0.8])
    plant, spec, config, gp, q, q_star, _, _ = task_space_sim(1.0, d, force)
    x, _ = tip_jacobian(plant, spec, q)
    n = gp.normal(x)[0]
    step = q_star[:3] - q[:3]
    k, w_t = config.tangent_stiffness, config.posture_weight
    np.testing.assert_allclose(
        np.linalg.norm(step), k / (k + w_t) * config.max_step, rtol=1e-9
    )
    assert abs(step @ n) < 1e-12


def push_the_z_joint_down(plant, spec, config, **kwargs):
    """The cylinder robot alone with its joint controller, the z joint (the
    tip height) pushed down: qdot* = -5 cm/s, a floor normal, no contact
    force (and ``reading_valid`` 1 when the controller has it). Returns the
    simulator, the plant and the controller; the diagram exports the
    controller's inputs by name."""
    builder = DiagramBuilder()
    plant = builder.AddSystem(plant)
    controller = builder.AddSystem(
        JointPdLimitForceController(
            plant=plant, spec=spec, config=config, time_step=1e-3, **kwargs
        )
    )
    builder.Connect(
        plant.get_state_output_port(), controller.GetInputPort("robot_state")
    )
    builder.Connect(
        controller.GetOutputPort("actuation"), plant.get_actuation_input_port()
    )
    inputs = [
        controller.get_input_port(i).get_name()
        for i in range(controller.num_input_ports())
    ]
    for name in inputs[1:]:
        builder.ExportInput(controller.GetInputPort(name), name)
    diagram = builder.Build()
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    push = np.r_[spec.q_nominal, 0.0, 0.0, -0.05, 0.0, 0.0, 0.0]
    diagram.GetInputPort("desired_state").FixValue(context, push)
    diagram.GetInputPort("surface_normal").FixValue(context, [0.0, 0.0, 1.0])
    diagram.GetInputPort("contact_force").FixValue(context, np.zeros(3))
    if "reading_valid" in inputs:
        diagram.GetInputPort("reading_valid").FixValue(context, [1.0])
    return simulator, plant, controller


@pytest.mark.parametrize("wall", [0.0, 2000.0])
def test_height_wall_holds_the_tip_where_the_compliance_gives_way(wall):
    """The tip pushed down (qdot* = -5 cm/s in z) against a floor normal
    with gamma = 1: the projector removes every bit of vertical stiffness,
    so the height limit of the IK could not act. The 1 kHz wall holds the
    tip at z_min - F/k with F = kd * 5 cm/s (closed form, at rest);
    without it the tip sinks freely."""
    plant, spec, _ = cylinder_plant()
    z0 = float(spec.q_nominal[2])
    spec = dataclasses.replace(spec, min_tip_height=z0 - 0.01)
    config = ControllerConfig(
        compliance=1.0, height_wall_stiffness=wall, height_wall_damping=50.0
    )
    simulator, plant, controller = push_the_z_joint_down(plant, spec, config)
    context = simulator.get_mutable_context()
    simulator.AdvanceTo(2.0)
    q = plant.GetPositions(plant.GetMyContextFromRoot(context))
    z = q[2]  # the cylinder robot's z joint is the tip height
    if wall > 0.0:
        force = config.kd_translation * 0.05
        assert z == pytest.approx(spec.min_tip_height - force / wall, abs=1e-5)
        assert z > spec.min_tip_height - 0.003
    else:
        assert z < spec.min_tip_height - 0.05


@pytest.mark.parametrize("wall", [0.0, 2000.0])
def test_joint_limit_wall_stops_a_joint_before_its_limit(wall):
    """The cylinder robot's z joint pushed down (qdot* = -5 cm/s) with the
    projector removing all of its stiffness, as in the height-wall test,
    toward a lower joint limit 3 cm below: the 1 kHz joint-limit wall, a
    1 cm band inside the limit, holds it at (lower + band) - F/k with
    F = kd * 5 cm/s (closed form, at rest); without it the joint runs
    through the limit (the plant has none on this joint)."""
    plant, spec, _ = cylinder_plant()
    z0 = float(spec.q_nominal[2])
    lower = np.array(spec.lower, dtype=float)
    lower[2] = z0 - 0.03
    spec = dataclasses.replace(spec, lower=lower)
    config = ControllerConfig(
        compliance=1.0,
        joint_limit_wall_band=0.01 if wall > 0.0 else 0.0,
        joint_limit_wall_stiffness=wall,
        joint_limit_wall_damping=50.0,
    )
    simulator, plant, controller = push_the_z_joint_down(plant, spec, config)
    context = simulator.get_mutable_context()
    simulator.AdvanceTo(2.0)
    z = plant.GetPositions(plant.GetMyContextFromRoot(context))[2]
    if wall > 0.0:
        force = config.kd_translation * 0.05
        assert z == pytest.approx(lower[2] + 0.01 - force / wall, abs=1e-5)
    else:
        assert z < lower[2] - 0.02


@pytest.mark.parametrize("remember", [False, True])
def test_task_space_lost_contact_normal_points_back_to_the_last_contact(remember):
    """After lift-off the blended task normal is the GP normal alone, or,
    with ``lost_contact_normal``, blended with the direction from the last
    contact point to the tip: the push -n then heads back to the object."""
    plant, spec, _ = cylinder_plant(tip=_TIP)
    beta = 0.5
    config = ControllerConfig(measured_normal_weight=beta, lost_contact_normal=remember)
    controller = TaskSpaceController(
        plant=plant, spec=spec, config=config, approach_direction=[0.0, 1.0, 0.0]
    )
    simulator = Simulator(controller)
    context = simulator.get_mutable_context()
    q = spec.q_nominal.copy()
    gp = hemisphere_gp()
    controller.GetInputPort("gp_model").FixValue(context, AbstractValue.Make(gp))
    controller.GetInputPort("has_surface").FixValue(context, [1.0])
    controller.GetInputPort("direction").FixValue(context, np.zeros(3))
    controller.GetInputPort("robot_state").FixValue(context, np.r_[q, np.zeros(6)])
    force = np.array([0.0, -3.0, 0.0])  # in contact, pushed back along -y
    controller.GetInputPort("contact_force").FixValue(context, force)
    simulator.AdvanceTo(0.005)  # one update at t = 0
    x0, _ = tip_jacobian(plant, spec, q)
    contact = x0 - spec.tip_radius * np.array([0.0, -1.0, 0.0])
    # Lift-off, the tip moved 2 cm along +x.
    q_off = q.copy()
    q_off[0] += 0.02
    controller.GetInputPort("robot_state").FixValue(context, np.r_[q_off, np.zeros(6)])
    controller.GetInputPort("contact_force").FixValue(context, np.zeros(3))
    simulator.AdvanceTo(0.015)  # the update at t = 0.01
    n = np.array(controller.GetOutputPort("surface_normal").Eval(context))
    x1, _ = tip_jacobian(plant, spec, q_off)
    n_gp = gp.normal(x1)[0]
    if remember:
        m = (x1 - contact) / np.linalg.norm(x1 - contact)
        expected = (1 - beta) * n_gp + beta * m
        expected /= np.linalg.norm(expected)
    else:
        expected = n_gp
    np.testing.assert_allclose(n, expected, atol=1e-12)


@pytest.mark.parametrize("level", [False, True])
def test_level_push_at_height_limits_pushes_horizontally_at_the_floor(level):
    """The tip at its lower height limit against a wall whose outward normal
    tilts up (measured force along (0.6, 0, 0.8)): the push (11) asks for
    push_speed along -n, down into the limit; with
    ``level_push_at_height_limits`` it asks for the same speed horizontally,
    toward the wall. The compliance normal (``surface_normal``) is the
    unlevelled one either way."""
    n = np.array([0.6, 0.0, 0.8])
    config = ControllerConfig(
        measured_normal_weight=1.0, level_push_at_height_limits=level
    )
    low = {"min_tip_height": _TIP[2]}
    plant, spec, config, _, q, _, qdot, normal = task_space_sim(
        1.0, np.zeros(3), 3.0 * n, spec_changes=low, config=config
    )
    _, J = tip_jacobian(plant, spec, q)
    push = np.array([1.0, 0.0, 0.0]) if level else n
    # (to the IK's regularisation, 1e-4 relative)
    np.testing.assert_allclose(
        J @ qdot, -config.push_speed * push, rtol=1e-3, atol=1e-6
    )
    np.testing.assert_allclose(normal, n, atol=1e-12)


def test_height_wall_only_leaves_the_ik_height_task_out():
    """Below its band the IK's height-limit task moves q*; with the joint
    controller's wall on and ``height_wall_only`` the task is left out and
    q*, qdot* are those of a robot without height limits."""
    d = np.array([0.02, 0.0, -0.01])
    force = 3.0 * np.array([0.6, 0.0, 0.8])
    z = _TIP[2]
    low = {"min_tip_height": z + 0.005}  # the tip 1.5 cm below the band's top
    free = task_space_sim(1.0, d, force)
    limited = task_space_sim(1.0, d, force, spec_changes=low)
    wall = ControllerConfig(height_wall_stiffness=2000.0)
    beside = task_space_sim(1.0, d, force, spec_changes=low, config=wall)
    wall_only = dataclasses.replace(wall, height_wall_only=True)
    walled = task_space_sim(1.0, d, force, spec_changes=low, config=wall_only)
    # By default the wall joins the IK task; height_wall_only drops the task.
    np.testing.assert_array_equal(beside[5], limited[5])
    assert np.abs(limited[5] - free[5]).max() > 1e-4  # the task acts
    np.testing.assert_array_equal(walled[5], free[5])
    np.testing.assert_array_equal(walled[6], free[6])


@pytest.mark.parametrize("valid", [1.0, 0.0])
def test_joint_controller_presses_with_the_last_force_while_a_reading_is_missing(
    valid,
):
    """The cylinder robot's z joint in free space, pushed down (qdot* =
    -5 cm/s) with the projector removing its stiffness, the sensor reading
    2 N upward (under the 3 N limit, so the limit-force law adds nothing).
    With the reading there the joint settles at the push speed, 5 cm/s;
    with it missing (``reading_valid`` 0) the reference is the current state
    and the controller presses down with the 2 N it reads, so the joint
    settles where the damping balances that: 2 N / kd (closed forms). Then
    5 N (over the limit) for 50 ms: the limit-force integral grows only
    while readings come."""
    plant, spec, _ = cylinder_plant()
    config = ControllerConfig(compliance=1.0)
    simulator, plant, controller = push_the_z_joint_down(
        plant, spec, config, pause_on_missing_reading=True
    )
    context = simulator.get_mutable_context()
    diagram = simulator.get_system()
    diagram.GetInputPort("contact_force").FixValue(context, [0.0, 0.0, 2.0])
    diagram.GetInputPort("reading_valid").FixValue(context, [valid])
    simulator.AdvanceTo(1.0)
    zdot = plant.GetVelocities(plant.GetMyContextFromRoot(context))[2]
    diagram.GetInputPort("contact_force").FixValue(context, [0.0, 0.0, 5.0])
    e0 = controller.GetOutputPort("limit_force_state").Eval(
        controller.GetMyContextFromRoot(context)
    )[0]
    simulator.AdvanceTo(1.05)
    e = controller.GetOutputPort("limit_force_state").Eval(
        controller.GetMyContextFromRoot(context)
    )[0]
    if valid:
        assert zdot == pytest.approx(-0.05, rel=0.02)
        assert e != e0
    else:
        assert zdot == pytest.approx(-2.0 / config.kd_translation, rel=0.02)
        assert e == e0
