"""Real-time factor of the exploration loop, against baselines in the same run.

    OPENBLAS_NUM_THREADS=1 .venv/bin/python benchmarks/closed_loop.py \\
        [--scenario box_greedy pr2_bowl_greedy panda_box_greedy]
        [--sim-time 20 | --whole] [--set plant.KEY=VALUE ... [--shipped-too]]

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
  the bowl (no contact at all); an arm (robot.kind "arm") held at its start
  posture by its gravity torques. The older baseline, kept for comparison.

Prints the plant settings each scenario ran with (its ``plant:`` section,
changed with ``--set``; ``--shipped-too`` also times the loop as shipped
and prints the speed-up of the settings over it), each diagram's wall time
and real-time factor and, as its last line,
the loop's cost over each baseline. Machines here are noisy: compare ratios.

``--breakdown`` runs the loop once more with a timer around every Python
method of the project's systems (``drake_tactile.systems``) and prints
each system's self time per plant step (a callback's time less that of
the Python callbacks it calls; the C++ work it triggers, such as the
plant's contact results on the sensor's first read, counts as its own),
then the budget the issue's real-time factor target (2 on the box, 1.5
on the PR2) leaves the exploration systems on this machine: 1 / target
less the replay's wall time per simulated second. The timed run is a
fourth run: the loop and baseline times above are untimed. The timer's
own cost inside each timed interval (about 0.3 us per call, measured
first) is taken off; over whole runs the timed run has taken up to a
third longer than the untimed loop (docs/performance.md), so read its
times as upper bounds.
"""

from __future__ import annotations

import argparse
import collections
import contextlib
import importlib
import inspect
import os
import pkgutil
import time

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402
from pydrake.systems.analysis import Simulator  # noqa: E402
from pydrake.systems.framework import (  # noqa: E402
    DiagramBuilder,
    EventStatus,
    LeafSystem,
)
from pydrake.systems.primitives import (  # noqa: E402
    ConstantVectorSource,
    TrajectorySource,
)
from pydrake.trajectories import PiecewisePolynomial  # noqa: E402

from drake_tactile.diagram import (  # noqa: E402
    add_robot_in_scene,
    build_exploration_diagram,
)
from drake_tactile.scenario import (  # noqa: E402
    load_scenario,
    override_scenario,
)

#: The issue's real-time factor targets, per robot.
TARGET_REALTIME_FACTOR = {"box": 2.0, "pr2": 1.5}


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
    elif scenario.robot.kind == "arm":
        # Held at its start posture: the gravity torques there, constant.
        context = plant.CreateDefaultContext()
        plant.SetPositions(context, spec.q_nominal)
        tau = -plant.CalcGravityGeneralizedForces(context)
        push = np.linalg.pinv(plant.MakeActuationMatrix()) @ tau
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


def _project_leaf_systems() -> list[type]:
    """The LeafSystem classes of ``drake_tactile.systems``."""
    import drake_tactile.systems as package

    classes = []
    for info in pkgutil.iter_modules(package.__path__):
        module = importlib.import_module(f"{package.__name__}.{info.name}")
        for _, cls in inspect.getmembers(module, inspect.isclass):
            if cls.__module__ == module.__name__ and issubclass(cls, LeafSystem):
                classes.append(cls)
    return classes


def _timer(totals: dict, child_time: list):
    """A decorator factory: ``wrap(key, f)`` adds f's self time and calls
    to ``totals[key]``; ``child_time`` is the stack of open calls."""

    def wrap(key, method):
        def timed(*args, **kwargs):
            start = time.perf_counter()
            child_time.append(0.0)
            try:
                return method(*args, **kwargs)
            finally:
                elapsed = time.perf_counter() - start
                entry = totals[key]
                entry[0] += elapsed - child_time.pop()
                entry[1] += 1
                if child_time:
                    child_time[-1] += elapsed

        return timed

    return wrap


def timer_overhead(calls: int = 20000) -> float:
    """The self time [s] the timer records per call of a function that does
    nothing: its own cost inside the timed interval, taken off each
    method's total by :func:`callback_breakdown`."""
    totals: dict[str, list] = collections.defaultdict(lambda: [0.0, 0])
    nothing = _timer(totals, [])("nothing", lambda: None)
    for _ in range(calls):
        nothing()
    return totals["nothing"][0] / calls


@contextlib.contextmanager
def timed_callbacks():
    """Within it, every private method of the project's LeafSystems
    (``_calc_actuation``, ``_update`` ...) adds its self time [s] and its
    calls to the dict it yields, keyed ``"Class._method"``: [seconds,
    calls]. Systems must be built inside it (Drake keeps the callbacks it
    was given at construction). The methods are restored on exit."""
    totals: dict[str, list] = collections.defaultdict(lambda: [0.0, 0])
    wrap = _timer(totals, [])
    originals = []
    for cls in _project_leaf_systems():
        for name, member in list(vars(cls).items()):
            if name.startswith("_") and not name.startswith("__"):
                if inspect.isfunction(member):
                    originals.append((cls, name, member))
                    setattr(cls, name, wrap(f"{cls.__name__}.{name}", member))
    try:
        yield totals
    finally:
        for cls, name, member in originals:
            setattr(cls, name, member)


def callback_breakdown(scenario, end_time: float) -> tuple[float, dict[str, float]]:
    """The loop's wall time with the timers on, and each system's Python
    self time [s] up to ``end_time``: summed over its methods, less the
    timer's own cost per call (:func:`timer_overhead`)."""
    overhead = timer_overhead()
    with timed_callbacks() as totals:
        wall, _ = _timed(build_exploration_diagram(scenario), end_time)
    per_system: dict[str, float] = collections.defaultdict(float)
    for key, (seconds, calls) in totals.items():
        per_system[key.split(".")[0]] += max(seconds - calls * overhead, 0.0)
    return wall, dict(per_system)


def print_breakdown(scenario, end: float, replay_wall: float, label: str) -> None:
    """Prints :func:`callback_breakdown` per plant step, and the budget the
    issue's real-time factor target leaves the exploration systems."""
    steps = round(end / scenario.time_step)
    wall, per_system = callback_breakdown(scenario, end)
    total = sum(per_system.values())
    print(f"  Python self time per plant step (a run with timers: {wall:.2f} s):")
    for name, seconds in sorted(per_system.items(), key=lambda kv: -kv[1]):
        print(f"    {name:<40}{1e6 * seconds / steps:>8.1f} us")
    print(f"    {'all':<40}{1e6 * total / steps:>8.1f} us")
    target = TARGET_REALTIME_FACTOR.get(label)
    if target is None:
        return
    budget = 1.0 / target - replay_wall / end  # s per simulated s
    print(
        f"  real-time factor {target:g} leaves the exploration systems "
        f"{1e6 * budget / steps * end:.0f} us per plant step beyond the plant "
        f"(the replay runs at {end / replay_wall:.2f}); their Python alone "
        f"took {1e6 * total / steps:.0f} us"
    )


def plant_settings(scenario) -> str:
    """The plant's contact settings a run uses, as one line: the
    scenario's ``plant:`` section with the model's values where it gives
    none."""
    p = scenario.plant
    hint = p.probe_resolution_hint
    modulus = p.probe_modulus
    triangles = p.object_contact_triangles
    stiffness, dissipation = p.probe_point_stiffness, p.probe_dissipation
    return (
        f"time step {1e3 * scenario.time_step:g} ms, "
        f"{p.discrete_contact_approximation} solver, {p.contact_model}, "
        f"{p.contact_surface_representation} surfaces; probe resolution "
        + ("the model's" if hint is None else f"{hint:g} m")
        + ", modulus "
        + ("the model's" if modulus is None else f"{modulus:g} Pa")
        + ", point stiffness "
        + ("Drake's" if stiffness is None else f"{stiffness:g} N/m")
        + ", dissipation "
        + ("the model's" if dissipation is None else f"{dissipation:g} s/m")
        + "; object contact mesh "
        + ("full" if triangles is None else f"<= {triangles} triangles")
    )


def measure(
    scenario_name: str,
    whole: bool,
    sim_time: float,
    breakdown: bool = False,
    assignments=(),
    shipped_too: bool = False,
) -> tuple[float, float]:
    """Runs one scenario's loop and its baselines and prints their times;
    returns the loop's cost over the replay and over the constant inputs.

    ``assignments`` (``KEY=VALUE``, as ``drake-tactile explore --set``)
    change the scenario, e.g. its ``plant:`` section; with ``shipped_too``
    the loop also runs as shipped, over the same span, and the speed-up
    over it is printed."""
    shipped = load_scenario(scenario_name)
    scenario = override_scenario(shipped, list(assignments))
    end = whole_run_time(scenario) if whole else sim_time
    print(f"{scenario_name} plant: {plant_settings(scenario)}")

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
    if shipped_too:
        shipped_wall, _ = _timed(build_exploration_diagram(shipped), end)
        print(
            f"  {'full exploration loop as shipped':<44}{shipped_wall:>10.2f}"
            f"{end / shipped_wall:>18.2f}"
        )
        print(
            f"  the settings run the loop {shipped_wall / loop_wall:.2f}x as fast "
            f"as shipped ({plant_settings(shipped)})"
        )
    if breakdown:
        print_breakdown(scenario, end, replay_wall, _label(scenario_name, scenario))
    return loop_wall / replay_wall, loop_wall / constant_wall


def _label(name: str, scenario) -> str:
    """``pr2``, ``box``, an arm's scenario name up to its first ``_``
    (``panda``) or the scenario's name, for the last line."""
    if scenario.robot.kind == "pr2":
        return "pr2"
    if scenario.robot.kind == "arm":
        return name.split("_")[0]
    return "box" if name.startswith("box") else name


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--scenario",
        nargs="+",
        default=["box_greedy", "pr2_bowl_greedy", "panda_box_greedy"],
    )
    span = parser.add_mutually_exclusive_group()
    span.add_argument("--sim-time", type=float, default=20.0)
    span.add_argument(
        "--whole",
        action="store_true",
        help="a whole run: until the scenario's travel budget or time limit",
    )
    parser.add_argument(
        "--breakdown",
        action="store_true",
        help="one more loop run, with each Python callback timed (module docstring)",
    )
    parser.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="change every scenario as explore --set does, e.g. "
        "plant.discrete_contact_approximation=similar",
    )
    parser.add_argument(
        "--shipped-too",
        action="store_true",
        help="with --set: also time the loop as shipped, the same span, and "
        "print the speed-up over it",
    )
    args = parser.parse_args()
    ratios = {}
    for name in args.scenario:
        label = _label(name, load_scenario(name))
        ratios[label] = measure(
            name, args.whole, args.sim_time, args.breakdown, args.set, args.shipped_too
        )
    replay = "  ".join(f"{k} {r:.2f}x" for k, (r, _) in ratios.items())
    constant = "  ".join(f"{k} {c:.2f}x" for k, (_, c) in ratios.items())
    print(f"loop/plant: {replay}  (constant inputs: {constant})")


if __name__ == "__main__":
    main()
