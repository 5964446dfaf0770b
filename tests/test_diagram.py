"""Diagram-level tests: the builder, the closed loop, determinism, Meshcat."""

from __future__ import annotations

import math

import numpy as np
import pytest
from meshcat_html import static_html_paths
from pydrake.geometry import Meshcat
from pydrake.systems.analysis import Simulator

from drake_tactile import diagram as diagram_module
from drake_tactile.diagram import EXPORTED_OUTPUTS, build_exploration_diagram
from drake_tactile.scenario import load_scenario, scenario_names, scenario_object

# 3 cm from the -y face of the box (at y = -0.25) to the tip sphere
# (radius 2 cm): first contact after ~0.6 s at the 5 cm/s approach.
NEAR_START = [0.05, -0.30, 0.03]
TIP_RADIUS = 0.02
OUR_SYSTEMS = (
    "tactile_sensor",
    "gp_estimator",
    "strategy",
    "task_space_controller",
    "joint_controller",
    "monitor",
)


# Exported output port -> the subsystem whose port it is.
CALLER_PORTS = {
    "in_contact": "tactile_sensor",
    "contact_point": "tactile_sensor",
    "contact_force": "tactile_sensor",
    "tip_position": "tactile_sensor",
    "gp_model": "gp_estimator",
    "num_points": "gp_estimator",
    "has_surface": "gp_estimator",
    "surface_mesh": "gp_estimator",
    "uncertainty": "gp_estimator",
    "surface_version": "gp_estimator",
    "direction": "strategy",
    "acquisition_value": "strategy",
    "goal_index": "strategy",
    "desired_state": "task_space_controller",
    "surface_normal": "task_space_controller",
    "actuation": "joint_controller",
    "limit_force_state": "joint_controller",
    "travel": "monitor",
    "max_contact_force": "monitor",
    "first_contact_time": "monitor",
    "robot_state": "plant",
}


def box_greedy(start=NEAR_START):
    scenario = load_scenario("box_greedy")
    scenario.robot.initial_tip_position = list(start)
    return scenario


def subsystem_names(diagram) -> set[str]:
    return {s.get_name() for s in diagram.GetSystems()}


# ---------------------------------------------------------------------------
# The builder


@pytest.mark.parametrize("name", scenario_names())
def test_builds_every_shipped_scenario(name, tmp_path):
    scenario = load_scenario(name)
    diagram = build_exploration_diagram(scenario, scene_dir=tmp_path)
    expected = set(diagram_module.SUBSYSTEMS)
    if scenario.robot.kind == "pr2":
        expected.add("counterbalance")
    if scenario.sensor.contact_confirm_time > 0:  # the cylinder scenarios
        expected.add("contact_confirmation")
    if scenario.push.on():
        expected.add("push_command")
    assert subsystem_names(diagram) == expected
    assert diagram.get_name() == "drake_tactile_exploration"

    context = diagram.CreateDefaultContext()
    # The exported outputs are exactly the ones callers wire (run.py, the
    # apps, the benchmarks), written out here rather than read back from the
    # builder's own table.
    exported_names = {
        diagram.get_output_port(i).get_name() for i in range(diagram.num_output_ports())
    }
    assert exported_names == set(CALLER_PORTS)
    for port, system_name in CALLER_PORTS.items():
        if system_name == "plant":
            continue
        system = diagram.GetSubsystemByName(system_name)
        sub_context = system.GetMyContextFromRoot(context)
        exported = diagram.GetOutputPort(port).Eval(context)
        own = system.GetOutputPort(port).Eval(sub_context)
        if isinstance(own, np.ndarray):
            np.testing.assert_array_equal(exported, own)
        else:
            assert type(exported) is type(own)
    # Every port a caller needs is exported by name, and is the named
    # subsystem's own port.
    for system_name, ports in EXPORTED_OUTPUTS.items():
        system = diagram.GetSubsystemByName(system_name)
        sub_context = system.GetMyContextFromRoot(context)
        for port in ports:
            assert diagram.HasOutputPort(port), port
            exported = diagram.GetOutputPort(port).Eval(context)
            own = system.GetOutputPort(port).Eval(sub_context)
            if isinstance(own, np.ndarray):
                np.testing.assert_array_equal(exported, own)
            else:
                assert type(exported) is type(own)
    assert diagram.HasOutputPort("robot_state")
    plant = diagram.GetSubsystemByName("plant")
    np.testing.assert_array_equal(
        diagram.GetOutputPort("robot_state").Eval(context),
        plant.GetPositionsAndVelocities(plant.GetMyContextFromRoot(context)),
    )
    # Nothing dangles: every input of the exploration systems is wired, and
    # the plant is actuated.
    for system_name in OUR_SYSTEMS:
        system = diagram.GetSubsystemByName(system_name)
        sub_context = system.GetMyContextFromRoot(context)
        for i in range(system.num_input_ports()):
            port = system.get_input_port(i)
            assert port.HasValue(sub_context), f"{system_name}.{port.get_name()}"
    assert plant.get_actuation_input_port().HasValue(
        plant.GetMyContextFromRoot(context)
    )
    # The loop rates of section V-B: IK at 100 Hz, joint PD/limit force at
    # the plant step (1 kHz).
    ik = diagram.GetSubsystemByName("task_space_controller")
    assert ik.GetUniquePeriodicDiscreteUpdateAttribute().period_sec() == (
        scenario.controller.period
    )
    joint = diagram.GetSubsystemByName("joint_controller")
    assert joint.GetUniquePeriodicDiscreteUpdateAttribute().period_sec() == (
        scenario.time_step
    )
    assert plant.time_step() == scenario.time_step


@pytest.mark.parametrize("name", scenario_names())
def test_every_scenario_simulates(name, tmp_path):
    scenario = load_scenario(name)
    diagram = build_exploration_diagram(scenario, scene_dir=tmp_path)
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    x0 = np.array(diagram.GetOutputPort("robot_state").Eval(context))
    tip0 = np.array(diagram.GetOutputPort("tip_position").Eval(context))
    # The robot starts where the scenario puts its tip.
    np.testing.assert_allclose(tip0, scenario.robot.initial_tip_position, atol=1e-3)
    simulator.AdvanceTo(0.45)
    x = np.array(diagram.GetOutputPort("robot_state").Eval(context))
    assert np.all(np.isfinite(x))
    assert not np.array_equal(x, x0)  # it moves (the approach)
    # Ticks at 0, 0.2, 0.4.
    assert diagram.GetOutputPort("num_points").Eval(context)[0] == 3
    tip = np.array(diagram.GetOutputPort("tip_position").Eval(context))
    assert np.linalg.norm(tip - tip0) < 0.05


# ---------------------------------------------------------------------------
# The closed loop


@pytest.fixture(scope="module")
def closed_loop(tmp_path_factory):
    """box_greedy from 3 cm off the -y face, 6.8 s, sampled at 20 Hz."""
    scenario = box_greedy()
    obj = scenario_object(scenario)
    diagram = build_exploration_diagram(
        scenario, scene_dir=tmp_path_factory.mktemp("scene")
    )
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()

    def out(name):
        return np.array(diagram.GetOutputPort(name).Eval(context))

    rows, extractions = [], []
    for k in range(1, 137):
        t = 0.05 * k
        simulator.AdvanceTo(t)
        tip = out("tip_position")
        rows.append(
            [
                t,
                out("in_contact")[0],
                np.linalg.norm(out("contact_force")),
                out("has_surface")[0],
                obj.signed_distance(tip)[0] - TIP_RADIUS,
                *tip,
            ]
        )
        if k % 20 == 10:  # t = 0.5, 1.5, ...: between extractions (every 2 s)
            extractions.append((out("surface_version")[0], out("uncertainty")[0]))
    return {
        "scenario": scenario,
        "object": obj,
        "rows": np.array(rows),
        "extractions": extractions,
        "gp": diagram.GetOutputPort("gp_model").Eval(context),
        "first_contact_time": out("first_contact_time")[0],
        "max_contact_force": out("max_contact_force")[0],
        "travel": out("travel")[0],
        "limit_force_state": out("limit_force_state"),
    }


def test_closed_loop_approach(closed_loop):
    r = closed_loop["rows"]
    c = closed_loop["scenario"].controller
    t, y = r[:, 0], r[:, 6]
    # Before the first surface the controller pushes along the approach
    # direction (+y) at push_speed (the posture weight takes 1e-4 of it) and
    # nothing else moves.
    before = t <= 0.5
    assert np.all(r[before, 3] == 0.0)
    assert np.all(r[before, 1] == 0.0)
    i, j = np.searchsorted(t, [0.2 - 1e-9, 0.5 - 1e-9])
    speed = (y[j] - y[i]) / (t[j] - t[i])
    np.testing.assert_allclose(
        speed,
        c.push_speed * c.push_weight / (c.push_weight + c.posture_weight),
        rtol=1e-3,
    )
    np.testing.assert_allclose(r[before, 5], NEAR_START[0], atol=1e-9)
    np.testing.assert_allclose(r[before, 7], NEAR_START[2], atol=1e-9)
    # 3 cm at 5 cm/s, plus the velocity loop's lag and the hydroelastic
    # penetration needed for 1 N.
    first = closed_loop["first_contact_time"]
    assert 0.6 < first < 0.66
    # has_surface at the first 5 Hz tick after that contact.
    np.testing.assert_array_equal(r[t >= 0.85, 3], 1.0)
    assert np.all(r[t < 0.8 - 1e-9, 3] == 0.0)


def test_closed_loop_keeps_contact(closed_loop):
    r = closed_loop["rows"]
    t = r[:, 0]
    first = closed_loop["first_contact_time"]
    after = t > first
    # The tip never lifts off: at every 20 Hz sample after touchdown it is
    # pressed into the box (the hydroelastic tip penetrates by ~1.5 mm at 3 N).
    gap = r[after, 4]
    assert gap.max() < 0.0
    assert gap.min() > -0.004
    # The 1 N contact flag at the 5 Hz samples over the 6 s after first
    # contact (light-contact dips below 1 N at the first edge and touchdown).
    five_hz = np.isclose(np.mod(t + 1e-6, 0.2), 1e-6, atol=1e-5)
    window = five_hz & after & (t <= first + 6.0)
    assert window.sum() == 30
    assert r[window, 1].mean() >= 0.8
    # The limit-force law holds the force near its 3 N limit.
    limit = closed_loop["scenario"].controller.force_limit
    in_contact = window & (r[:, 1] == 1.0)
    assert abs(np.median(r[in_contact, 2]) - limit) < 0.2
    assert closed_loop["max_contact_force"] < limit + 1.0
    # It slides: a tip path longer than the 3 cm approach plus ~7 cm/s.
    assert closed_loop["travel"] > 0.4
    tip = r[:, 5:8]
    assert np.linalg.norm(tip[-1] - tip[np.searchsorted(t, first)]) > 0.15


def test_closed_loop_tactile_points_lie_on_the_box(closed_loop):
    gp = closed_loop["gp"]
    obj = closed_loop["object"]
    values = np.asarray(gp.values)
    sd = obj.signed_distance(np.asarray(gp.points))
    surface = values == 0.0
    # One point per 5 Hz tick (t = 0, ..., 6.8; some ticks split from the
    # 1 ms steps), the ones in contact on the box's faces.
    assert 34 <= gp.num_points <= 36
    assert surface.sum() >= 0.75 * gp.num_points
    assert np.abs(sd[surface]).max() < 1e-3
    # Free-space points are tip centres outside the box.
    assert sd[~surface].min() > TIP_RADIUS - 0.005


def test_closed_loop_uncertainty_decreases(closed_loop):
    versions, u = zip(*closed_loop["extractions"], strict=True)
    # Extractions every surface_period = 2 s once there is a surface point:
    # none at t = 0.5, 1.5; one at 2.0, 4.0, 6.0.
    assert versions == (0, 0, 1, 1, 2, 2, 3)
    assert math.isnan(u[0]) and math.isnan(u[1])
    assert np.all(np.isfinite(u[2:]))
    # U is not monotone (the estimated surface grows as the tip slides on),
    # but the 5 Hz points cut it well below the first estimate's.
    assert u[4] < 0.75 * u[2]
    assert u[6] < 0.75 * u[2]


def test_determinism(tmp_path):
    states = []
    for k in range(2):
        diagram = build_exploration_diagram(box_greedy(), scene_dir=tmp_path / str(k))
        simulator = Simulator(diagram)
        simulator.AdvanceTo(2.0)
        context = simulator.get_context()
        gp = diagram.GetOutputPort("gp_model").Eval(context)
        states.append(
            (
                np.array(diagram.GetOutputPort("robot_state").Eval(context)),
                np.array(gp.points),
                np.array(diagram.GetOutputPort("limit_force_state").Eval(context)),
            )
        )
    # Contact happened, so the whole loop took part.
    assert states[0][1].shape[0] >= 10
    for a, b in zip(states[0], states[1], strict=True):
        assert np.array_equal(a, b)


# ---------------------------------------------------------------------------
# Meshcat


def test_meshcat_shows_the_exploration(tmp_path):
    meshcat = Meshcat()
    diagram = build_exploration_diagram(box_greedy(), meshcat, scene_dir=tmp_path)
    assert "surface_visualizer" in subsystem_names(diagram)
    simulator = Simulator(diagram)
    simulator.AdvanceTo(2.3)  # first contact at ~0.63, first surface at 2.0
    paths = [
        "/drake_tactile/arrows/normal",
        "/drake_tactile/arrows/variance_gradient",
        "/drake_tactile/arrows/projected_gradient",
        "/drake_tactile/arrows/direction",
        "/drake_tactile/surface/0000",
        "/drake_tactile/path/00000",
    ]
    for path in paths:
        assert meshcat.HasPath(path), path
    assert not meshcat.HasPath("/drake_tactile/surface/0001")
    assert meshcat.HasPath("/drake/illustration")
    commands = static_html_paths(meshcat.StaticHtml())
    for path in paths:
        assert path.encode() in commands, path


def _wiring(diagram) -> dict[tuple[str, str], tuple[str, str]]:
    """(system, input port) -> (system, output port), by name."""
    return {
        (dst.get_name(), dst.get_input_port(i).get_name()): (
            src.get_name(),
            src.get_output_port(o).get_name(),
        )
        for (dst, i), (src, o) in diagram.connection_map().items()
    }


@pytest.mark.parametrize(
    "faults, reader",
    [
        # Noise and spurious contacts: the faulty reading itself.
        (
            ["faults.force_noise_std=0.3", "faults.spurious_fraction=0.05"],
            "sensor_faults",
        ),
        # Dropouts: the faulty reading through the hold of the last good one.
        (
            ["faults.point_noise_std=0.002", "faults.dropout_fraction=0.1"],
            "reading_hold",
        ),
    ],
)
def test_sensor_faults_sit_between_the_sensor_and_every_reader(
    faults, reader, tmp_path
):
    """With sensor faults on, the GP, the strategy and both controllers read
    the faulty reading (never the sensor itself), which reads the sensor;
    the monitor, which scores the run, still reads the true sensor."""
    from drake_tactile.scenario import override_scenario

    scenario = override_scenario(load_scenario("box_greedy"), faults)
    wiring = _wiring(build_exploration_diagram(scenario, scene_dir=tmp_path))
    for port in ("contact_point", "contact_force", "tip_position"):
        assert wiring[("sensor_faults", port)] == ("tactile_sensor", port)
    readers = {
        ("gp_estimator", "contact_point"),
        ("strategy", "contact_point"),
        ("task_space_controller", "contact_point"),
        ("task_space_controller", "contact_force"),
        ("joint_controller", "contact_force"),
        ("contact_confirmation", "contact_force"),
    }
    for dst in readers:
        assert wiring[dst] == (reader, dst[1]), dst
    if reader == "reading_hold":
        for port in ("contact_point", "contact_force", "reading_valid"):
            assert wiring[("reading_hold", port)] == ("sensor_faults", port)
        assert wiring[("joint_controller", "reading_valid")] == (
            "sensor_faults",
            "reading_valid",
        )
    assert wiring[("monitor", "contact_force")] == ("tactile_sensor", "contact_force")
    # Without faults, the same readers read the sensor.
    plain = _wiring(
        build_exploration_diagram(load_scenario("box_greedy"), scene_dir=tmp_path)
    )
    for dst in readers:
        assert plain[dst] == ("tactile_sensor", dst[1]), dst
