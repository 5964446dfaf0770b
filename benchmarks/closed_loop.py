"""Real-time factor of the exploration loop, against baselines in the same run.

    OPENBLAS_NUM_THREADS=1 .venv/bin/python benchmarks/closed_loop.py \\
        [--scenario box_greedy pr2_bowl_greedy] [--sim-time 20 | --whole]

Measured: the full exploration diagram of a scenario (sensor, 5 Hz GP,
strategy, 100 Hz IK, 1 kHz Python PD + limit force), over its first
``--sim-time`` seconds or, with ``--whole``, over a whole run (until the
scenario's travel budget or time limit, as ``drake-tactile explore`` stops).

Baselines, the same plant and scene with no exploration system in the loop:

- ``replay`` (the issue's "same scene and contact, the robot driven without
  the exploration systems"): the actuation the loop commanded at every plant
  step, recorded in a second run of the loop and fed back to the bare plant
  as a zero-order hold (Drake's ``TrajectorySource``), with the robot's own
  C++ systems (the PR2's counterbalance). The plant then retraces the loop's
  motion and contact; the benchmark checks that its final state equals the
  loop's, to the bit, and says so.
- ``constant``: the cylinder robot's tip pressed on the object by a constant
  force (contact, but no sliding); the PR2 held at its start posture above
  the bowl (no contact at all). The older baseline, kept for comparison.

Prints each diagram's wall time and real-time factor and, as its last line,
the loop's cost over each baseline. Machines here are noisy: compare ratios.
"""

from __future__ import annotations

import argparse
import os
import time

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402
from pydrake.systems.analysis import Simulator  # noqa: E402
from pydrake.systems.framework import DiagramBuilder, EventStatus  # noqa: E402
from pydrake.systems.primitives import (  # noqa: E402
    ConstantVectorSource,
    TrajectorySource,
)
from pydrake.trajectories import PiecewisePolynomial  # noqa: E402

from drake_tactile.diagram import (  # noqa: E402
    add_robot_in_scene,
    build_exploration_diagram,
)
from drake_tactile.scenario import load_scenario  # noqa: E402


def _timed(diagram, end_time: float, monitor=None) -> tuple[float, np.ndarray]:
    """Wall time of ``AdvanceTo(end_time)`` from the default context, and
    the plant's state at the end."""
    simulator = Simulator(diagram)
    if monitor is not None:
        simulator.set_monitor(monitor)
    simulator.Initialize()
    start = time.perf_counter()
    simulator.AdvanceTo(end_time)
    wall = time.perf_counter() - start
    plant = diagram.GetSubsystemByName("plant")
    context = plant.GetMyContextFromRoot(simulator.get_context())
    return wall, plant.GetPositionsAndVelocities(context).copy()


def whole_run_time(scenario) -> float:
    """The simulated time at which ``drake-tactile explore`` would stop the
    scenario (travel budget or time limit), advancing as it does, one GP
    period at a time; also warms the caches for the timed runs."""
    diagram = build_exploration_diagram(scenario)
    simulator = Simulator(diagram)
    simulator.Initialize()
    travel = diagram.GetOutputPort("travel")
    context = simulator.get_context()
    stop, period = scenario.stop, scenario.gp.update_period
    k = 0
    while True:
        k += 1
        t_next = k * period + 0.5 * scenario.time_step
        if t_next > stop.max_sim_time + 1e-9:
            return (k - 1) * period + 0.5 * scenario.time_step
        simulator.AdvanceTo(t_next)
        if travel.Eval(context)[0] >= stop.max_travel:
            return t_next


def recorded_actuation(scenario, end_time: float):
    """The loop's actuation at every plant step up to ``end_time``: (times,
    values (nu, steps), the plant's final state). A simulator monitor reads
    the exported ``actuation`` at the end of every step that ends on a
    plant step time k h: that context is the one the plant's update at k h
    reads it from (a cached value, so the run is the same run). Steps that
    end elsewhere (the 5 Hz events at j 0.2 s fall an ulp beside some k h)
    are skipped: the plant does not read its input there."""
    diagram = build_exploration_diagram(scenario)
    port = diagram.GetOutputPort("actuation")
    h = scenario.time_step
    times: list[float] = []
    values: list[np.ndarray] = []

    def record(context):
        t = context.get_time()
        if round(t / h) * h == t:
            if times and t <= times[-1]:
                times.pop()
                values.pop()
            times.append(t)
            values.append(port.Eval(context).copy())
        return EventStatus.Succeeded()

    _, final = _timed(diagram, end_time, monitor=record)
    return np.array(times), np.array(values).T, final


def replay_diagram(scenario, times: np.ndarray, values: np.ndarray):
    """The bare plant and scene (with the robot's own systems) driven by a
    recorded actuation, held constant over each plant step."""
    builder = DiagramBuilder()
    plant, _, robot, spec, handles = add_robot_in_scene(builder, scenario)
    robot.add_systems(builder, plant, spec, handles)
    # A zero-order hold holds its second-to-last value up to and past its
    # last break, so the last recorded value gets a segment of its own.
    times = np.append(times, times[-1] + scenario.time_step)
    values = np.hstack([values, values[:, -1:]])
    source = builder.AddNamedSystem(
        "recorded_actuation",
        TrajectorySource(PiecewisePolynomial.ZeroOrderHold(times, values)),
    )
    builder.Connect(source.get_output_port(), plant.get_actuation_input_port())
    return builder.Build()


def constant_diagram(scenario):
    """The older baseline: the plant and scene with the robot under constant
    inputs (see the module docstring)."""
    builder = DiagramBuilder()
    plant, _, robot, spec, handles = add_robot_in_scene(builder, scenario)
    if scenario.robot.kind == "pr2":
        # Held still above the bowl: zero actuation and the counterbalance
        # of the start posture as a constant applied force.
        from drake_tactile.robots import pr2

        context = plant.CreateDefaultContext()
        hold = pr2.counterbalance_torque(plant, context, handles)
        push = np.zeros(plant.num_actuators())
        source = builder.AddSystem(ConstantVectorSource(hold))
        builder.Connect(
            source.get_output_port(), plant.get_applied_generalized_force_input_port()
        )
    else:
        # Gravity on z and a 3 N push along the approach: the tip rests on
        # the object.
        push = np.zeros(plant.num_actuators())
        push[:3] = 3.0 * np.asarray(scenario.robot.approach_direction, float)
        push[2] += 9.81 * sum(
            plant.get_body(b).default_mass()
            for b in plant.GetBodyIndices(spec.model_instance)
        )
    source = builder.AddSystem(ConstantVectorSource(push))
    builder.Connect(source.get_output_port(), plant.get_actuation_input_port())
    return builder.Build()


def measure(scenario_name: str, whole: bool, sim_time: float) -> tuple[float, float]:
    """Runs one scenario's loop and its baselines and prints their times;
    returns the loop's cost over the replay and over the constant inputs."""
    scenario = load_scenario(scenario_name)
    end = whole_run_time(scenario) if whole else sim_time

    loop_wall, loop_final = _timed(build_exploration_diagram(scenario), end)
    times, values, recorded_final = recorded_actuation(scenario, end)
    replay_wall, replay_final = _timed(replay_diagram(scenario, times, values), end)
    constant_wall, _ = _timed(constant_diagram(scenario), end)

    same_run = np.array_equal(recorded_final, loop_final)
    retraced = np.array_equal(replay_final, loop_final)
    gap = float(np.max(np.abs(replay_final - loop_final)))
    print(
        f"{scenario_name}: {end:.3f} s simulated, {len(times)} plant steps; "
        f"the recording run ended in the timed loop's state: {same_run}"
    )
    print(f"  {'diagram':<44}{'wall [s]':>10}{'real-time factor':>18}")
    for name, wall in [
        ("full exploration loop", loop_wall),
        ("plant replaying the loop's actuation", replay_wall),
        ("plant under constant inputs", constant_wall),
    ]:
        print(f"  {name:<44}{wall:>10.2f}{end / wall:>18.2f}")
    print(
        "  the replay retraced the loop: "
        + ("final state equal to the bit" if retraced else f"NO (max |dx| {gap:.3g})")
    )
    return loop_wall / replay_wall, loop_wall / constant_wall


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--scenario", nargs="+", default=["box_greedy", "pr2_bowl_greedy"]
    )
    span = parser.add_mutually_exclusive_group()
    span.add_argument("--sim-time", type=float, default=20.0)
    span.add_argument(
        "--whole",
        action="store_true",
        help="a whole run: until the scenario's travel budget or time limit",
    )
    args = parser.parse_args()
    ratios = {}
    for name in args.scenario:
        robot = load_scenario(name).robot.kind
        label = "pr2" if robot == "pr2" else "box" if name.startswith("box") else name
        ratios[label] = measure(name, args.whole, args.sim_time)
    replay = "  ".join(f"{k} {r:.2f}x" for k, (r, _) in ratios.items())
    constant = "  ".join(f"{k} {c:.2f}x" for k, (_, c) in ratios.items())
    print(f"loop/plant: {replay}  (constant inputs: {constant})")


if __name__ == "__main__":
    main()
