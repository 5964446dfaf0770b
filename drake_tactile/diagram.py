"""The one builder: plant, scene, robot and the exploration systems.

``build_exploration_diagram(scenario, meshcat=None)`` assembles

    plant --contact/poses/wrist--> tactile_sensor --> gp_estimator (5 Hz)
        --> strategy --> task_space_controller (100 Hz)
        --> joint_controller (1 kHz) --> plant

(plus ``tactile_sensor_accelerometer``, Drake's Accelerometer at the tip,
whose reading the wrist mode uses to take the tip's load out), with named
subsystems and exported ports, and, when a Meshcat is given, the plant's
MeshcatVisualizer and the SurfaceVisualizer. The robot comes from the
registry by ``robot.kind`` (:mod:`drake_tactile.robots`): it adds itself to
the plant, gives its spec, and adds any systems of its own (the PR2's
counterbalance); nothing here knows which robot it is.
"""

from __future__ import annotations

import dataclasses as dc

import numpy as np
from pydrake.multibody.plant import AddMultibodyPlant
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

from drake_tactile.contact_settings import multibody_plant_config, set_probe_contact
from drake_tactile.robots.registry import get_robot
from drake_tactile.scenario import Scenario, scenario_object
from drake_tactile.scene import (
    FreeBody,
    add_free_object_joint,
    add_scene,
    filter_free_object_contact,
    free_body_inertia,
)
from drake_tactile.systems.gp_estimator import GpSurfaceEstimator
from drake_tactile.systems.joint_controller import JointPdLimitForceController
from drake_tactile.systems.monitor import EffortMonitor, ExplorationMonitor
from drake_tactile.systems.sensor_faults import SensorFaults, TipPush
from drake_tactile.systems.strategy import ExplorationStrategy
from drake_tactile.systems.tactile_sensor import (
    ContactConfirmation,
    ReadingHold,
    add_tactile_sensor,
)
from drake_tactile.systems.task_space import TaskSpaceController

SUBSYSTEMS = (
    "plant",
    "scene_graph",
    "tactile_sensor",
    "tactile_sensor_accelerometer",
    "gp_estimator",
    "strategy",
    "task_space_controller",
    "joint_controller",
    "monitor",
)

#: The source of the push command with a push (scenario.push): a
#: ConstantVectorSource of [active, n_d (3)] whose value a run sets.
PUSH_COMMAND = "push_command"

__all__ = [
    "PUSH_COMMAND",
    "EXPORTED_OUTPUTS",
    "SUBSYSTEMS",
    "add_robot_in_scene",
    "build_exploration_diagram",
    "free_object_body",
    "graphviz_with_rates",
    "system_rates",
]

EXPORTED_OUTPUTS = {
    "tactile_sensor": ("in_contact", "contact_point", "contact_force", "tip_position"),
    "gp_estimator": (
        "gp_model",
        "num_points",
        "has_surface",
        "surface_mesh",
        "uncertainty",
        "surface_version",
    ),
    "strategy": ("direction", "acquisition_value", "goal_index"),
    "task_space_controller": ("desired_state", "surface_normal"),
    "joint_controller": ("actuation", "limit_force_state"),
    "monitor": ("travel", "max_contact_force", "first_contact_time"),
}


def _holds_missing_readings(scenario) -> bool:
    """Whether the robot side knows about missing readings: with dropouts
    on and ``sensor.hold_missing_time`` > 0, ReadingHold keeps the last
    reading for the GP and the controllers, and while a reading is missing
    the joint controller presses with the last force felt instead of
    pushing on (JointPdLimitForceController's pause_on_missing_reading)."""
    return (
        scenario.faults.sensor_faults_on()
        and scenario.faults.dropout_fraction > 0
        and scenario.sensor.hold_missing_time > 0
    )


def add_robot_in_scene(builder, scenario, *, scene_dir=None):
    """Adds the plant, the scenario's object and robot to ``builder`` and
    finalizes the plant, at the robot's start posture.

    Returns ``(plant, scene_graph, robot, spec, handles)``: the robot from
    the registry, its :class:`~drake_tactile.robots.common.RobotSpec` and
    the handles its ``add_systems`` takes. The exploration diagram is built
    on it, and so is anything that wants the same plant without the
    exploration systems (``benchmarks/closed_loop.py``'s baselines).
    """
    obj = scenario_object(scenario)
    plant, scene_graph = AddMultibodyPlant(
        multibody_plant_config(scenario.time_step, scenario.plant, obj), builder
    )
    free = free_object_body(scenario, obj)
    add_scene(
        plant,
        obj,
        scene_dir,
        contact_triangles=scenario.plant.object_contact_triangles,
        friction=scenario.object.friction,
        probe_friction=scenario.object.probe_friction,
        free_body=free,
    )
    robot = get_robot(scenario.robot.kind)
    handles = robot.add_to_plant(plant, scenario)
    free_joint = None if free is None else add_free_object_joint(plant, free)
    plant.Finalize()
    spec = robot.make_spec(plant, scenario, handles)
    set_probe_contact(plant, scene_graph, spec.tip_body, scenario.plant)
    if free_joint is not None:  # the object starts where the scenario put it
        filter_free_object_contact(plant, scene_graph)
        start = free_joint.position_start()
        spec.q_nominal[start : start + free_joint.num_positions()] = 0.0
    plant.SetDefaultPositions(spec.q_nominal)
    return plant, scene_graph, robot, spec, handles


def free_object_body(scenario, obj) -> FreeBody | None:
    """The free object's inertia (``object.free``), or None when welded."""
    if not scenario.object.free:
        return None
    return free_body_inertia(
        *obj.triangle_mesh(),
        mass=scenario.object.mass,
        density=scenario.object.density,
    )


def build_exploration_diagram(
    scenario, meshcat=None, *, scene_dir=None, keep_surfaces: bool = True
):
    """Builds the exploration diagram for a scenario; returns the Diagram.

    The steps, in this order: the plant, object and robot
    (:func:`add_robot_in_scene`); the loop's systems; what the GP and the
    controllers read (the sensor, or the sensor through the scenario's
    faults); the wiring of the loop; the robot's own systems; the exported
    ports; Meshcat.

    Args:
      scenario: a :class:`drake_tactile.scenario.Scenario`.
      meshcat: a ``pydrake.geometry.Meshcat`` to visualize in, or None.
      scene_dir: where the object's generated mesh and SDFormat go
        (a fresh temporary directory when None).
      keep_surfaces: keep every learned surface in Meshcat for a
        recording's replay (False: each replaces the last, for live viewing
        without a recording; the memory then stays flat).
    """
    builder = DiagramBuilder()
    plant, scene_graph, robot, spec, handles = add_robot_in_scene(
        builder, scenario, scene_dir=scene_dir
    )
    loop = _add_loop_systems(builder, scenario, plant, spec)
    reading = _add_reading(builder, scenario, spec, loop)
    if scenario.faults.push_on():
        _add_tip_push(builder, scenario, plant, spec, loop.sensor)
    contact_flag = _contact_flag(builder, scenario, reading)
    _wire_loop(builder, plant, loop, reading, contact_flag)
    if scenario.push.on():
        # [active, n_d], off: the run switches it on in its context when the
        # last goal is found (drake_tactile.push.set_push_command).
        command = builder.AddNamedSystem(
            PUSH_COMMAND, ConstantVectorSource(np.zeros(4))
        )
        for system in (loop.task_space, loop.joint):
            builder.Connect(
                command.get_output_port(), system.GetInputPort(PUSH_COMMAND)
            )
    if scenario.faults.any_on():
        _add_effort_monitor(builder, scenario, plant, spec, loop.joint)
    robot.add_systems(builder, plant, spec, handles)
    _export_outputs(builder, plant)
    if meshcat is not None:
        from drake_tactile.systems.visualizer import add_visualization

        add_visualization(
            builder, scene_graph, meshcat, scenario, spec, keep_surfaces=keep_surfaces
        )
    diagram = builder.Build()
    diagram.set_name("drake_tactile_exploration")
    return diagram


@dc.dataclass(frozen=True)
class _Loop:
    """The loop's systems, as :func:`_add_loop_systems` adds them."""

    sensor: object
    estimator: GpSurfaceEstimator
    strategy: ExplorationStrategy
    task_space: TaskSpaceController
    joint: JointPdLimitForceController
    monitor: ExplorationMonitor


def _add_loop_systems(builder, scenario, plant, spec) -> _Loop:
    """The sensor, the 5 Hz GP and strategy, the 100 Hz IK, the 1 kHz joint
    controller and the monitor, named as ``SUBSYSTEMS``."""
    sensor = add_tactile_sensor(
        builder,
        plant,
        tip_body=spec.tip_body,
        tip_radius=spec.tip_radius,
        config=scenario.sensor,
        name="tactile_sensor",
    )
    estimator = builder.AddNamedSystem(
        "gp_estimator", GpSurfaceEstimator(config=scenario.gp)
    )
    workspace = np.array([scenario.gp.workspace_lower, scenario.gp.workspace_upper])
    strategy = builder.AddNamedSystem(
        "strategy",
        ExplorationStrategy(
            config=scenario.strategy,
            update_period=scenario.gp.update_period,
            workspace=workspace,
        ),
    )
    task_space = builder.AddNamedSystem(
        "task_space_controller",
        TaskSpaceController(
            plant=plant,
            spec=spec,
            config=scenario.controller,
            approach_direction=scenario.robot.approach_direction,
            contact_threshold=scenario.sensor.force_threshold,
            push=scenario.push if scenario.push.on() else None,
        ),
    )
    joint = builder.AddNamedSystem(
        "joint_controller",
        JointPdLimitForceController(
            plant=plant,
            spec=spec,
            config=scenario.controller,
            time_step=scenario.time_step,
            pause_on_missing_reading=_holds_missing_readings(scenario),
            push=scenario.push if scenario.push.on() else None,
        ),
    )
    monitor = builder.AddNamedSystem(
        "monitor",
        ExplorationMonitor(
            period=scenario.time_step,
            contact_threshold=scenario.sensor.force_threshold,
        ),
    )
    return _Loop(sensor, estimator, strategy, task_space, joint, monitor)


def _add_reading(builder, scenario, spec, loop: _Loop):
    """What the GP and the controllers read: the sensor, or the sensor seen
    through the scenario's faults (``SensorFaults``, then ``ReadingHold``
    when missing readings are held). The monitor and the exported ports
    always read the true sensor."""
    sensor, connect = loop.sensor, builder.Connect
    if not scenario.faults.sensor_faults_on():
        return sensor
    reading = builder.AddNamedSystem(
        "sensor_faults",
        SensorFaults(
            config=scenario.faults,
            seed=scenario.seed,
            time_step=scenario.time_step,
            force_threshold=scenario.sensor.force_threshold,
            tip_radius=spec.tip_radius,
        ),
    )
    for name in ("contact_point", "contact_force", "tip_position"):
        connect(sensor.GetOutputPort(name), reading.GetInputPort(name))
    if not _holds_missing_readings(scenario):
        return reading
    hold = builder.AddNamedSystem(
        "reading_hold",
        ReadingHold(
            force_threshold=scenario.sensor.force_threshold,
            hold_time=scenario.sensor.hold_missing_time,
            period=scenario.time_step,
        ),
    )
    for name in ("contact_point", "contact_force", "reading_valid"):
        connect(reading.GetOutputPort(name), hold.GetInputPort(name))
    connect(
        reading.GetOutputPort("reading_valid"),
        loop.joint.GetInputPort("reading_valid"),
    )
    return hold


def _add_tip_push(builder, scenario, plant, spec, sensor) -> None:
    """The scenario's push on the tip (``faults.push_force``)."""
    faults = scenario.faults
    push = builder.AddNamedSystem(
        "tip_push",
        TipPush(
            tip_body=spec.tip_body,
            force=faults.push_force,
            start=faults.push_start,
            duration=faults.push_duration,
            period=scenario.time_step,
            contact_threshold=scenario.sensor.force_threshold,
        ),
    )
    builder.Connect(
        sensor.GetOutputPort("contact_force"), push.GetInputPort("contact_force")
    )
    builder.Connect(
        push.GetOutputPort("applied_spatial_force"),
        plant.get_applied_spatial_force_input_port(),
    )


def _contact_flag(builder, scenario, reading):
    """The in-contact flag the GP and the strategy read: the reading's, or
    debounced by ``ContactConfirmation`` (``sensor.contact_confirm_time``)."""
    if scenario.sensor.contact_confirm_time <= 0:
        return reading.GetOutputPort("in_contact")
    confirm = builder.AddNamedSystem(
        "contact_confirmation",
        ContactConfirmation(
            force_threshold=scenario.sensor.force_threshold,
            confirm_time=scenario.sensor.contact_confirm_time,
            period=scenario.time_step,
        ),
    )
    builder.Connect(
        reading.GetOutputPort("contact_force"), confirm.GetInputPort("contact_force")
    )
    return confirm.GetOutputPort("in_contact")


def _wire_loop(builder, plant, loop: _Loop, reading, contact_flag) -> None:
    """Sensor -> GP -> strategy -> IK -> joint controller -> plant, and the
    monitor on the true sensor."""
    sensor, estimator, strategy = loop.sensor, loop.estimator, loop.strategy
    task_space, joint, monitor = loop.task_space, loop.joint, loop.monitor
    state = plant.get_state_output_port()
    for port, system, name in [
        (contact_flag, estimator, "in_contact"),
        (reading.GetOutputPort("contact_point"), estimator, "contact_point"),
        (sensor.GetOutputPort("tip_position"), estimator, "tip_position"),
        (estimator.GetOutputPort("gp_model"), strategy, "gp_model"),
        (estimator.GetOutputPort("has_surface"), strategy, "has_surface"),
        (contact_flag, strategy, "in_contact"),
        (reading.GetOutputPort("contact_point"), strategy, "contact_point"),
        (sensor.GetOutputPort("tip_position"), strategy, "tip_position"),
        (state, task_space, "robot_state"),
        (estimator.GetOutputPort("gp_model"), task_space, "gp_model"),
        (estimator.GetOutputPort("has_surface"), task_space, "has_surface"),
        (strategy.GetOutputPort("direction"), task_space, "direction"),
        (reading.GetOutputPort("contact_force"), task_space, "contact_force"),
        (reading.GetOutputPort("contact_point"), task_space, "contact_point"),
        (state, joint, "robot_state"),
        (task_space.GetOutputPort("desired_state"), joint, "desired_state"),
        (task_space.GetOutputPort("surface_normal"), joint, "surface_normal"),
        (reading.GetOutputPort("contact_force"), joint, "contact_force"),
        (sensor.GetOutputPort("tip_position"), monitor, "tip_position"),
        (sensor.GetOutputPort("contact_force"), monitor, "contact_force"),
    ]:
        builder.Connect(port, system.GetInputPort(name))
    builder.Connect(joint.GetOutputPort("actuation"), plant.get_actuation_input_port())


def _add_effort_monitor(builder, scenario, plant, spec, joint) -> None:
    """Torque against the effort limits, for runs with faults."""
    effort = builder.AddNamedSystem(
        "effort_monitor",
        EffortMonitor(
            effort_limits=[
                plant.get_joint_actuator(i).effort_limit()
                for i in plant.GetJointActuatorIndices()
            ],
            period=scenario.time_step,
            joint_damping=spec.plant_joint_damping,
            actuation_matrix=plant.MakeActuationMatrix(),
            num_positions=plant.num_positions(),
        ),
    )
    builder.Connect(joint.GetOutputPort("actuation"), effort.GetInputPort("actuation"))
    if spec.plant_joint_damping is not None:
        builder.Connect(
            plant.get_state_output_port(), effort.GetInputPort("robot_state")
        )


def _export_outputs(builder, plant) -> None:
    """The ports of ``EXPORTED_OUTPUTS``, by name, and the robot's state."""
    for system_name, ports in EXPORTED_OUTPUTS.items():
        system = builder.GetSubsystemByName(system_name)
        for port in ports:
            builder.ExportOutput(system.GetOutputPort(port), port)
    builder.ExportOutput(plant.get_state_output_port(), "robot_state")


def _hz(period: float) -> str:
    rate = 1.0 / period
    return f"{rate / 1000:g} kHz" if rate >= 1000 else f"{rate:g} Hz"


def system_rates(scenario: Scenario) -> dict[str, str]:
    """How often each of the builder's systems runs, for labels: the plant's
    step and the periods the builder gives the systems (name -> text)."""
    step = _hz(scenario.time_step)
    gp = scenario.gp
    strategy = _hz(gp.update_period)
    if scenario.strategy.kind == "global":
        strategy += f", replans every {scenario.strategy.replan_period:g} s"
    if scenario.strategy.kind == "frontier":
        strategy += (
            f", checks for re-treading every {scenario.strategy.replan_period:g} s"
        )
    return {
        "plant": f"{step} (discrete, time step {1e3 * scenario.time_step:g} ms)",
        "tactile_sensor": f"{step} (an output of the plant state)",
        "tactile_sensor_accelerometer": f"{step} (an output of the plant state)",
        "gp_estimator": f"{_hz(gp.update_period)}, surface every "
        f"{gp.surface_period:g} s",
        "strategy": strategy,
        "task_space_controller": _hz(scenario.controller.period),
        "joint_controller": f"{step} (torque: an output of the plant state)",
        "monitor": step,
        "sensor_faults": f"{step} (an output of the sensor's reading)",
        "tip_push": step,
        "effort_monitor": step,
        "contact_confirmation": step,
        "reading_hold": step,
    }


def graphviz_with_rates(diagram, scenario: Scenario, max_depth: int = 1) -> str:
    """Drake's Graphviz text of the diagram with each system's rate added
    under its name (see :func:`system_rates`)."""
    text = diagram.GetGraphvizString(max_depth=max_depth)
    for name, rate in system_rates(scenario).items():
        text = text.replace(f"name={name}\n", f"name={name}<BR/><I>{rate}</I>\n")
    return text
