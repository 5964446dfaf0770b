"""The benchmarks run in the suite only with their smallest arguments (their
real runs take minutes and print ratios): each must stay runnable and print
its ratio line; the closed-loop benchmark's baseline is checked in
detail."""

import importlib.util
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

BENCHMARKS = sorted(
    (Path(__file__).resolve().parent.parent / "benchmarks").glob("*.py")
)


# Each benchmark with its smallest arguments, and the ratio line it must
# print (measured on a 2-core machine: 1-14 s each).
RUNS = {
    "closed_loop": (["--sim-time", "1"], r"^loop/plant: box [\d.]+x  pr2 [\d.]+x"),
    "gp_update": ([], r"^append speedup at N=5000: [\d.]+  narrow-band speedup"),
    "mesh_query": (["--repeats", "1"], r"^speedup closest: [\d.]+  signed: [\d.]+"),
    "soak": (
        ["--sim-minutes", "0.05", "--every", "1"],
        r"^soak: n \d+ -> \d+; update cost x[\d.]+ against n\^2 x[\d.]+",
    ),
    "strategy_scaling": (
        ["--repeats", "1", "--sizes", "200"],
        r"^greedy step at N=5000 float32: [\d.]+ ms warm",
    ),
}


def test_every_benchmark_is_run_below():
    assert sorted(RUNS) == [p.stem for p in BENCHMARKS]


@pytest.mark.parametrize("name", sorted(RUNS))
def test_benchmark_runs_and_prints_its_ratios(name):
    """Each benchmark's ``main`` as a user runs it, with its smallest
    arguments: it exits 0 and ends with the ratio line it is for."""
    args, last_line = RUNS[name]
    path = Path(__file__).resolve().parent.parent / "benchmarks" / f"{name}.py"
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1")
    result = subprocess.run(
        [sys.executable, str(path), *args],
        capture_output=True,
        text=True,
        env=env,
        timeout=600,
    )
    assert result.returncode == 0, result.stderr[-2000:]
    assert re.search(last_line, result.stdout, re.M), result.stdout[-2000:]


def _load(name):
    path = Path(__file__).resolve().parent.parent / "benchmarks" / f"{name}.py"
    spec = importlib.util.spec_from_file_location(f"benchmark_{name}", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_closed_loop_replay_retraces_the_loop_in_contact():
    """The closed-loop benchmark's baseline (the bare plant driven by the
    loop's recorded actuation) must be the same motion and contact as the
    loop, or its ratio measures something else: the replay ends in the
    loop's plant state to the bit, with the tip pressing on the box (first
    contact is at about 3 s). It also says the actuation port is the only
    way the exploration systems drive the plant. The same actuation one
    plant step late does not retrace it: the recording is aligned to the
    step that reads it."""
    from pydrake.systems.analysis import Simulator

    from drake_tactile.scenario import load_scenario

    bench = _load("closed_loop")
    scenario = load_scenario("box_greedy")
    # Half a step past 4 s, as the runs end: the plant's update at 4 s then
    # reads the last recorded value.
    end = 4.0 + 0.5 * scenario.time_step
    times, values, loop_final = bench.recorded_actuation(scenario, end)
    assert times[0] == 0.0 and len(times) == round(4.0 / scenario.time_step) + 1
    assert np.all(np.diff(times) > 0.0)

    diagram = bench.replay_diagram(scenario, times, values)
    simulator = Simulator(diagram)
    simulator.AdvanceTo(end)
    plant = diagram.GetSubsystemByName("plant")
    context = plant.GetMyContextFromRoot(simulator.get_context())
    np.testing.assert_array_equal(plant.GetPositionsAndVelocities(context), loop_final)
    contacts = plant.get_contact_results_output_port().Eval(context)
    assert contacts.num_hydroelastic_contacts() + contacts.num_point_pair_contacts() > 0

    late = np.concatenate([values[:, :1], values[:, :-1]], axis=1)
    _, late_final = bench._timed(bench.replay_diagram(scenario, times, late), end)
    assert not np.array_equal(late_final, loop_final)


def test_closed_loop_breakdown_times_each_callback_once_per_step():
    """``--breakdown``'s timers see the 1 kHz callbacks once per plant step
    and the 100 Hz IK once per period, their self times add up to less
    than the run's wall time, and the systems' methods are restored
    afterwards (a later diagram runs untimed)."""
    from drake_tactile.diagram import build_exploration_diagram
    from drake_tactile.scenario import load_scenario
    from drake_tactile.systems.joint_controller import JointPdLimitForceController

    bench = _load("closed_loop")
    original = JointPdLimitForceController._calc_actuation
    scenario = load_scenario("box_greedy")
    end = 0.5 + 0.5 * scenario.time_step
    with bench.timed_callbacks() as totals:
        assert JointPdLimitForceController._calc_actuation is not original
        wall, _ = bench._timed(build_exploration_diagram(scenario), end)
    steps = round(0.5 / scenario.time_step)
    calls = {key: n for key, (_, n) in totals.items()}
    # Updates at t = 0, h, ..., 0.5 s; the actuation at every plant step.
    assert calls["JointPdLimitForceController._update_force"] == steps + 1
    assert calls["ExplorationMonitor._update"] == steps + 1
    assert calls["JointPdLimitForceController._calc_actuation"] in (steps, steps + 1)
    assert calls["TaskSpaceController._update"] == 51
    seconds = [s for s, _ in totals.values()]
    assert all(s >= 0.0 for s in seconds) and 0.0 < sum(seconds) < wall
    assert JointPdLimitForceController._calc_actuation is original
    assert bench.timer_overhead() > 0.0


def test_closed_loop_reports_and_changes_the_plant_settings():
    """``--set plant.*`` reaches the plant the loop runs on (the line of
    settings says so, and the settings change the run: the probe with a
    stiffer modulus ends elsewhere than the shipped one), and
    ``--shipped-too`` times the shipped loop beside it."""
    bench = _load("closed_loop")
    scenario = bench.override_scenario(
        bench.load_scenario("box_greedy"), ["plant.probe_modulus=4e6"]
    )
    assert bench.plant_settings(scenario).endswith(
        "probe resolution the model's, modulus 4e+06 Pa, point stiffness Drake's, "
        "dissipation the model's; object contact mesh full"
    )
    _, stiff = bench._timed(bench.build_exploration_diagram(scenario), 4.0)
    _, shipped = bench._timed(
        bench.build_exploration_diagram(bench.load_scenario("box_greedy")), 4.0
    )
    assert not np.array_equal(stiff, shipped)
    path = Path(__file__).resolve().parent.parent / "benchmarks" / "closed_loop.py"
    result = subprocess.run(
        [
            sys.executable,
            str(path),
            "--scenario",
            "box_greedy",
            "--sim-time",
            "0.5",
            "--set",
            "plant.discrete_contact_approximation=similar",
            "--shipped-too",
        ],
        capture_output=True,
        text=True,
        env=dict(os.environ, OPENBLAS_NUM_THREADS="1"),
        timeout=600,
    )
    assert result.returncode == 0, result.stderr[-2000:]
    assert "box_greedy plant: time step 1 ms, similar solver" in result.stdout
    assert re.search(
        r"the settings run the loop [\d.]+x as fast as shipped \(time "
        r"step 1 ms, lagged solver",
        result.stdout,
    ), result.stdout
