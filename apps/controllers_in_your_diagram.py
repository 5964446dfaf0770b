"""Use drake-tactile's robot and controllers inside your own Drake diagram.

Your diagram: a MultibodyPlant with drake-tactile's 6-DoF cylinder robot
and the paper's 50 x 50 x 25 cm box, the TactileSensor, the GpSurfaceEstimator, the
100 Hz TaskSpaceController and the 1 kHz JointPdLimitForceController, and
in place of an exploration strategy a direction of your own (a constant
+x: slide sideways along the box's -y face). The tip approaches along +y,
touches, and once the GP has a surface slides along +x, pressed at the
force limit by the limit-force law. The script prints when the tip first
touched, how much of the time after that it kept contact, the largest
contact force from 0.5 s after the first touch (1 kHz) against the limit,
and how far it slid.

Run from a checkout:
  .venv/bin/python apps/controllers_in_your_diagram.py [--sim-time 6]

docs/tutorial.md walks through it; drake_tactile/diagram.py wires the same
systems (and the strategy) for the shipped scenarios.
"""

import argparse

import numpy as np
from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlantConfig
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, VectorLogSink

from drake_tactile.robots.registry import get_robot
from drake_tactile.scenario import (
    ControllerConfig,
    GpConfig,
    ObjectConfig,
    RobotConfig,
    Scenario,
    scenario_object,
)
from drake_tactile.scene import add_scene
from drake_tactile.systems.gp_estimator import GpSurfaceEstimator
from drake_tactile.systems.joint_controller import JointPdLimitForceController
from drake_tactile.systems.tactile_sensor import add_tactile_sensor
from drake_tactile.systems.task_space import TaskSpaceController

# The box's -y face is at y = -0.25; the tip (radius 2 cm) starts 8 cm off it.
BOX_SIZE = [0.5, 0.5, 0.25]
START = [0.0, -0.35, 0.0]
SLIDE_DIRECTION = [1.0, 0.0, 0.0]  # your "strategy": slide along +x


def my_scenario() -> Scenario:
    """The settings the robot and the systems read, as dataclasses (the
    controller's gains and force limit are the defaults: 3 N)."""
    # A sideways reference step of 2 cm (the default 4 cm): with a constant
    # direction and a young GP the default slid at ~7 cm/s and kept contact
    # only 76 % of the time (measured); with 2 cm, 100 % at ~5 cm/s.
    controller = ControllerConfig(max_step=0.02)
    return Scenario(
        name="controllers_in_your_diagram",
        object=ObjectConfig(shape="box", size=BOX_SIZE),
        robot=RobotConfig(
            kind="cylinder", initial_tip_position=START, approach_direction=[0, 1, 0]
        ),
        controller=controller,
        gp=GpConfig(
            workspace_lower=[-0.4, -0.4, -0.3],
            workspace_upper=[0.4, 0.4, 0.3],
            surface_resolution=0.03,
            surface_period=1.0,
        ),
    )


def build(scenario: Scenario):
    """Your diagram; returns (diagram, contact force log, tip position log)."""
    builder = DiagramBuilder()
    plant, _ = AddMultibodyPlant(
        MultibodyPlantConfig(time_step=scenario.time_step), builder
    )
    add_scene(plant, scenario_object(scenario))  # the box, rigid hydroelastic
    robot = get_robot(scenario.robot.kind)  # drake_tactile/robots/cylinder.py
    handles = robot.add_to_plant(plant, scenario)
    plant.Finalize()
    spec = robot.make_spec(plant, scenario, handles)  # tip, joints, gains, start
    plant.SetDefaultPositions(spec.q_nominal)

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
    direction = builder.AddNamedSystem(
        "my_direction", ConstantVectorSource(SLIDE_DIRECTION)
    )
    task_space = builder.AddNamedSystem(
        "task_space_controller",
        TaskSpaceController(
            plant=plant,
            spec=spec,
            config=scenario.controller,
            approach_direction=scenario.robot.approach_direction,
            contact_threshold=scenario.sensor.force_threshold,
        ),
    )
    joint = builder.AddNamedSystem(
        "joint_controller",
        JointPdLimitForceController(
            plant=plant,
            spec=spec,
            config=scenario.controller,
            time_step=scenario.time_step,
        ),
    )
    connect = builder.Connect
    for name in ("in_contact", "contact_point", "tip_position"):
        connect(sensor.GetOutputPort(name), estimator.GetInputPort(name))
    connect(plant.get_state_output_port(), task_space.GetInputPort("robot_state"))
    for name in ("gp_model", "has_surface"):
        connect(estimator.GetOutputPort(name), task_space.GetInputPort(name))
    connect(direction.get_output_port(), task_space.GetInputPort("direction"))
    force = sensor.GetOutputPort("contact_force")
    connect(force, task_space.GetInputPort("contact_force"))
    connect(
        sensor.GetOutputPort("contact_point"), task_space.GetInputPort("contact_point")
    )
    connect(plant.get_state_output_port(), joint.GetInputPort("robot_state"))
    for name in ("desired_state", "surface_normal"):
        connect(task_space.GetOutputPort(name), joint.GetInputPort(name))
    connect(force, joint.GetInputPort("contact_force"))
    connect(joint.GetOutputPort("actuation"), plant.get_actuation_input_port())
    robot.add_systems(builder, plant, spec, handles)  # the cylinder adds none

    # Log the contact force and the tip at the plant's 1 kHz.
    force_log = builder.AddSystem(VectorLogSink(3, scenario.time_step))
    connect(force, force_log.get_input_port())
    tip_log = builder.AddSystem(VectorLogSink(3, scenario.time_step))
    connect(sensor.GetOutputPort("tip_position"), tip_log.get_input_port())
    return builder.Build(), force_log, tip_log


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sim-time", type=float, default=6.0, help="[s]")
    args = parser.parse_args()
    scenario = my_scenario()
    diagram, force_log, tip_log = build(scenario)
    simulator = Simulator(diagram)
    simulator.AdvanceTo(args.sim_time)
    context = simulator.get_context()
    forces = force_log.FindLog(context)
    tips = tip_log.FindLog(context)
    t = forces.sample_times()
    magnitude = np.linalg.norm(forces.data(), axis=0)
    touching = magnitude > scenario.sensor.force_threshold
    limit = scenario.controller.force_limit
    if not touching.any():
        print("no contact")
        return
    t0 = t[np.argmax(touching)]
    after = t >= t0
    settled = t >= t0 + 0.5
    x = tips.data()[0]
    print(f"first contact at {t0:.3f} s")
    print(f"contact after the first touch: {100 * touching[after].mean():.1f} %")
    print(
        f"largest contact force from 0.5 s after the first touch: "
        f"{magnitude[settled].max():.2f} N (limit {limit:g} N)"
    )
    print(f"slid along +x: {100 * (x[-1] - x[after][0]):.1f} cm")


if __name__ == "__main__":
    main()
