"""Real-time factor of the exploration loop, against a baseline in the same run.

    OPENBLAS_NUM_THREADS=1 .venv/bin/python benchmarks/closed_loop.py [--sim-time 20]

Baseline: the same plant and scene with the robot under constant inputs, no
Python systems in the loop: the cylinder robot's tip pressed on the object by
a constant force (hydroelastic contact throughout); the PR2 held at its start
posture above the bowl (no contact, so the ratio also contains the contact).
Measured: the full exploration diagram of a scenario (sensor, 5 Hz GP,
strategy, 100 Hz IK, 1 kHz Python PD + limit force). Prints both real-time
factors and, as its last line, the cost ratio (how many times slower the
full loop is than the bare plant). Machines here are noisy: compare ratios.
"""

from __future__ import annotations

import argparse
import os
import time

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402
from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlantConfig  # noqa: E402
from pydrake.systems.analysis import Simulator  # noqa: E402
from pydrake.systems.framework import DiagramBuilder  # noqa: E402
from pydrake.systems.primitives import ConstantVectorSource  # noqa: E402

from drake_tactile.diagram import build_exploration_diagram  # noqa: E402
from drake_tactile.robots import cylinder, pr2  # noqa: E402
from drake_tactile.scenario import load_scenario, scenario_object  # noqa: E402
from drake_tactile.scene import add_scene  # noqa: E402


def _rtf(diagram, sim_time: float) -> tuple[float, float]:
    simulator = Simulator(diagram)
    simulator.Initialize()
    start = time.perf_counter()
    simulator.AdvanceTo(sim_time)
    wall = time.perf_counter() - start
    return sim_time / wall, wall


def baseline_diagram(scenario):
    """The scenario's plant and scene with the robot under constant inputs."""
    if scenario.robot.kind == "pr2":
        return _pr2_baseline_diagram(scenario)
    return _cylinder_baseline_diagram(scenario)


def _pr2_baseline_diagram(scenario):
    """Plant + scene + PR2 held still at its start posture (ball above the
    bowl, no contact): zero actuation and the counterbalance of that
    posture as a constant applied force."""
    builder = DiagramBuilder()
    plant, _ = AddMultibodyPlant(
        MultibodyPlantConfig(time_step=scenario.time_step), builder
    )
    add_scene(plant, scenario_object(scenario))
    handles = pr2.add_to_plant(plant, scenario)
    plant.Finalize()
    spec = pr2.make_spec(plant, scenario, handles)
    plant.SetDefaultPositions(spec.q_nominal)
    context = plant.CreateDefaultContext()
    hold = pr2.counterbalance_torque(plant, context, handles)
    zero = builder.AddSystem(ConstantVectorSource(np.zeros(plant.num_actuators())))
    builder.Connect(zero.get_output_port(), plant.get_actuation_input_port())
    source = builder.AddSystem(ConstantVectorSource(hold))
    builder.Connect(
        source.get_output_port(), plant.get_applied_generalized_force_input_port()
    )
    return builder.Build()


def _cylinder_baseline_diagram(scenario):
    """Plant + scene + cylinder robot pressed on the object by a constant force."""
    builder = DiagramBuilder()
    plant, _ = AddMultibodyPlant(
        MultibodyPlantConfig(time_step=scenario.time_step), builder
    )
    add_scene(plant, scenario_object(scenario))
    handles = cylinder.add_to_plant(plant, scenario)
    plant.Finalize()
    spec = cylinder.make_spec(plant, scenario, handles)
    plant.SetDefaultPositions(spec.q_nominal)
    # Gravity on z and a 3 N push along the approach: the tip rests on the object.
    push = np.zeros(plant.num_actuators())
    push[:3] = 3.0 * np.asarray(scenario.robot.approach_direction, float)
    push[2] += 9.81 * sum(
        plant.get_body(b).default_mass()
        for b in plant.GetBodyIndices(spec.model_instance)
    )
    source = builder.AddSystem(ConstantVectorSource(push))
    builder.Connect(source.get_output_port(), plant.get_actuation_input_port())
    return builder.Build()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="box_greedy")
    parser.add_argument("--sim-time", type=float, default=20.0)
    args = parser.parse_args()
    scenario = load_scenario(args.scenario)
    base_rtf, base_wall = _rtf(baseline_diagram(scenario), args.sim_time)
    full_rtf, full_wall = _rtf(build_exploration_diagram(scenario), args.sim_time)
    print(f"{'diagram':<32}{'wall [s]':>10}{'real-time factor':>18}")
    print(f"{'plant + scene (baseline)':<32}{base_wall:>10.2f}{base_rtf:>18.2f}")
    print(f"{'full exploration loop':<32}{full_wall:>10.2f}{full_rtf:>18.2f}")
    print(
        f"full loop costs {full_wall / base_wall:.2f}x the bare plant; "
        f"real-time factor {full_rtf:.2f}"
    )


if __name__ == "__main__":
    main()
