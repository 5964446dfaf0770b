"""Fault injection (issue 14): the pure draws, the fault systems in a real
Simulator, and a faulty closed-loop run that still explores."""

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

from drake_tactile import faults
from drake_tactile.diagram import build_exploration_diagram
from drake_tactile.run import run
from drake_tactile.scenario import (
    FaultConfig,
    load_scenario,
    override_scenario,
    scenario_object,
)
from drake_tactile.systems.sensor_faults import SensorFaults, nudge_object


def test_draws_depend_only_on_their_key():
    a = faults.draw(3, faults.FORCE_NOISE, 17).standard_normal(3)
    faults.draw(3, faults.FORCE_NOISE, 18).standard_normal(3)  # in between
    b = faults.draw(3, faults.FORCE_NOISE, 17).standard_normal(3)
    np.testing.assert_array_equal(a, b)
    others = [
        faults.draw(4, faults.FORCE_NOISE, 17),
        faults.draw(3, faults.POINT_NOISE, 17),
        faults.draw(3, faults.FORCE_NOISE, 16),
    ]
    for g in others:
        assert not np.allclose(g.standard_normal(3), a)


def test_window_fraction_and_noise_statistics():
    # 20000 windows at 10 %: the binomial's standard deviation is 0.2 %.
    times = (np.arange(20000) + 0.5) * 0.02
    active = [faults.window_active(1, faults.DROPOUT, t, 0.02, 0.1) for t in times]
    assert abs(np.mean(active) - 0.1) < 0.01
    # A window is one decision: every time inside it agrees.
    w = next(i for i, a in enumerate(active) if a)
    for t in np.linspace(w * 0.02, (w + 1) * 0.02, 7)[:-1]:
        assert faults.window_active(1, faults.DROPOUT, t, 0.02, 0.1)
    f = np.array([1.0, -2.0, 3.0])
    noisy = np.array(
        [
            faults.corrupt_force(
                f,
                seed=0,
                step=k,
                t=0.0,
                noise_std=0.3,
                dropout_fraction=0.0,
                dropout_duration=0.02,
            )
            for k in range(4000)
        ]
    )
    np.testing.assert_allclose(noisy.mean(axis=0), f, atol=0.03)
    np.testing.assert_allclose(noisy.std(axis=0), 0.3, rtol=0.05)
    dropped = faults.corrupt_force(
        f,
        seed=0,
        step=0,
        t=0.0,
        noise_std=0.3,
        dropout_fraction=1.0,
        dropout_duration=0.02,
    )
    np.testing.assert_array_equal(dropped, np.zeros(3))


def test_spurious_reading_is_a_contact_on_the_tip_sphere():
    centre = np.array([0.1, 0.2, 0.3])
    r = faults.spurious_reading(
        centre,
        seed=2,
        t=1.234,
        radius=0.025,
        magnitude=2.0,
        fraction=1.0,
        duration=0.2,
    )
    assert np.linalg.norm(r.force) == pytest.approx(2.0)
    assert np.linalg.norm(r.point - centre) == pytest.approx(0.025)
    # The object that would push the tip this way sits against the force.
    assert (r.point - centre) @ r.force < 0
    assert (
        faults.spurious_reading(
            centre,
            seed=2,
            t=1.234,
            radius=0.025,
            magnitude=2.0,
            fraction=0.0,
            duration=0.2,
        )
        is None
    )


def _faults_in_simulator(config, force, point=(0.0, 0.0, 0.0), tip=(0.0, 0.0, 0.5)):
    builder = DiagramBuilder()
    system = builder.AddSystem(
        SensorFaults(
            config=config,
            seed=5,
            time_step=1e-3,
            force_threshold=1.0,
            tip_radius=0.02,
        )
    )
    for name, value in [
        ("contact_force", force),
        ("contact_point", point),
        ("tip_position", tip),
    ]:
        source = builder.AddSystem(ConstantVectorSource(np.asarray(value, float)))
        builder.Connect(source.get_output_port(), system.GetInputPort(name))
    diagram = builder.Build()
    simulator = Simulator(diagram)
    return simulator, system


def _read(simulator, system, t):
    simulator.AdvanceTo(t)
    context = system.GetMyContextFromRoot(simulator.get_context())
    return {
        name: np.array(system.GetOutputPort(name).Eval(context))
        for name in ("in_contact", "contact_force", "contact_point")
    }


def _trace(simulator, system, steps, dt=1e-3):
    """The system's outputs at every plant step (1 ms) up to ``steps``."""
    rows = []
    for k in range(1, steps + 1):
        out = _read(simulator, system, k * dt)
        valid = system.GetOutputPort("reading_valid").Eval(
            system.GetMyContextFromRoot(simulator.get_context())
        )
        rows.append((k * dt, out, valid[0]))
    return rows


def test_sensor_faults_in_a_simulator():
    # Dropouts on a steady 3 N contact, 30 % of 20 ms windows: a reading is
    # missing for whole windows (all 20 steps of one, none of the next),
    # about 30 % of them, and a missing one is no contact and zero force;
    # the others are the true reading, untouched.
    config = FaultConfig(dropout_fraction=0.3, dropout_duration=0.02)
    simulator, system = _faults_in_simulator(config, [0.0, 0.0, 3.0])
    rows = _trace(simulator, system, 4000)
    by_window = {}
    for t, out, valid in rows:
        by_window.setdefault(int(np.floor(t / 0.02 + 1e-9)), set()).add(valid)
        if valid == 0.0:
            assert out["in_contact"][0] == 0.0
            np.testing.assert_array_equal(out["contact_force"], np.zeros(3))
        else:
            assert out["in_contact"][0] == 1.0
            np.testing.assert_array_equal(out["contact_force"], [0.0, 0.0, 3.0])
    assert all(len(v) == 1 for v in by_window.values())
    missing = np.mean([v == {0.0} for v in by_window.values()])
    assert 0.2 < missing < 0.4  # 200 windows: 0.3 +- 0.03
    # Noise, 0.5 N on the force and 4 mm on the point per axis: zero mean,
    # the stated spread, independent axes, over 4000 plant steps.
    config = FaultConfig(force_noise_std=0.5, point_noise_std=0.004)
    simulator, system = _faults_in_simulator(config, [0.0, 0.0, 3.0], [0, 0, 0.48])
    rows = _trace(simulator, system, 4000)
    df = np.array([r[1]["contact_force"] for r in rows]) - [0.0, 0.0, 3.0]
    dp = np.array([r[1]["contact_point"] for r in rows]) - [0.0, 0.0, 0.48]
    for d, sigma in ((df, 0.5), (dp, 0.004)):
        assert np.all(np.abs(d.mean(axis=0)) < 4 * sigma / np.sqrt(len(d)))
        np.testing.assert_allclose(d.std(axis=0), sigma, rtol=0.05)
        corr = np.corrcoef(d.T)
        assert np.all(np.abs(corr[np.triu_indices(3, 1)]) < 0.1)
    assert all(r[2] == 1.0 for r in rows)
    # Spurious contacts happen in free space only.
    config = FaultConfig(spurious_fraction=1.0)
    simulator, system = _faults_in_simulator(config, [0.0, 0.0, 0.0])
    out = _read(simulator, system, 0.3)
    assert out["in_contact"][0] == 1.0
    assert np.linalg.norm(out["contact_point"] - [0.0, 0.0, 0.5]) == pytest.approx(0.02)
    simulator, system = _faults_in_simulator(config, [0.0, 0.0, 3.0], [0, 0, 0.48])
    out = _read(simulator, system, 0.3)
    np.testing.assert_array_equal(out["contact_force"], [0.0, 0.0, 3.0])
    np.testing.assert_array_equal(out["contact_point"], [0.0, 0.0, 0.48])


def test_nudge_moves_the_object_in_the_context():
    scenario = load_scenario("box_greedy")
    diagram = build_exploration_diagram(scenario)
    context = diagram.CreateDefaultContext()
    scene_graph = diagram.GetSubsystemByName("scene_graph")
    sg_context = scene_graph.GetMyContextFromRoot(context)
    obj_top = np.array(scenario.object.position) + [0, 0, scenario.object.size[2] / 2]
    above = obj_top + [0.0, 0.0, 0.05]

    def distance():
        query = scene_graph.get_query_output_port().Eval(sg_context)
        return min(d.distance for d in query.ComputeSignedDistanceToPoint(above))

    before = distance()
    assert before == pytest.approx(0.05, abs=1e-6)
    nudge_object(diagram, context, [0.0, 0.0, 0.01])
    assert distance() == pytest.approx(before - 0.01, abs=1e-6)


def test_nudge_moves_once_per_plant_step():
    times, move = faults.nudge_moves(
        [0.02, 0.0, -0.01], start=10.0, duration=0.5, time_step=1e-3
    )
    assert len(times) == 500
    np.testing.assert_allclose(np.diff(times), 1e-3, rtol=1e-9)
    assert times[0] == 10.0 and times[-1] < 10.5
    np.testing.assert_allclose(len(times) * move, [0.02, 0.0, -0.01], rtol=1e-12)
    # Shorter than a step: one move of the whole offset.
    times, move = faults.nudge_moves(
        [0.0, 0.0, 0.02], start=1.0, duration=1e-4, time_step=1e-3
    )
    assert list(times) == [1.0]
    np.testing.assert_array_equal(move, [0.0, 0.0, 0.02])


@pytest.mark.slow
def test_a_nudge_into_the_tip_keeps_the_force_bounded(tmp_path):
    """The box lifted 2 cm into the tip in 0.5 s, while the tip slides on
    its top: the force stays within 1.5x the limit. (When the nudge moved
    the box in 50 jumps of 0.4 mm, this run peaked at 5.78 N at the first
    jump, against 3.29 N with one move per plant step.)"""
    scenario = override_scenario(
        load_scenario("box_greedy"),
        [
            "stop.max_sim_time=7.0",
            "faults.nudge_offset=[0.0, 0.0, 0.02]",
            "faults.nudge_time=6.0",
        ],
    )
    record = run(scenario, tmp_path, progress=False)
    s = record["summary"]
    assert s["first_contact_time_s"] < 6.0
    assert s["max_contact_force_n"] <= 1.5 * s["force_limit_n"]
    touching = [x["in_contact"] for x in record["samples"] if x["time_s"] > 6.0]
    assert len(touching) >= 4 and all(touching)
    # The contacts after the nudge lie on the moved box, 2 cm above the
    # box where it was (whose top they would be 2 cm outside of).
    log = np.loadtxt(tmp_path / "tactile_log.csv", delimiter=",", skiprows=1)
    after = log[(log[:, 3] == 0.0) & (log[:, 4] > 6.5), :3]
    before = log[(log[:, 3] == 0.0) & (log[:, 4] < 6.0), :3]
    assert len(after) >= 2 and len(before) >= 2
    box = scenario_object(scenario)
    moved = override_scenario(
        scenario, [f"object.position={[0.0, 0.0, 0.02]}"]
    )  # the box's position is the origin
    np.testing.assert_allclose(box.signed_distance(before), 0.0, atol=1e-3)
    np.testing.assert_allclose(
        scenario_object(moved).signed_distance(after), 0.0, atol=1e-3
    )
    np.testing.assert_allclose(box.signed_distance(after), 0.02, atol=1e-3)


# A 0.8 m box run with noise on the force and the point, spurious contacts
# and a push.
EVERY_FAULT_BUT_DROPOUTS = [
    "stop.max_travel=0.8",
    "faults.force_noise_std=0.3",
    "faults.point_noise_std=0.002",
    "faults.spurious_fraction=0.05",
    "faults.push_force=[0.0, 0.0, 30.0]",
    "faults.push_start=6.0",
]


def _contact_distances(out, scenario):
    """The true signed distances of a run's contact points (target 0)."""
    data = np.load(out / "data.npz")
    contacts = data["points"][data["targets"] == 0.0]
    return contacts, scenario_object(scenario).signed_distance(contacts)


@pytest.mark.slow
def test_a_faulty_run_still_explores(tmp_path):
    """Force and point noise, spurious contacts and a push in one box run:
    the noise reaches the GP (its contact points leave the true surface by
    about the 2 mm of the point noise, where a fault-free run's lie on
    it), the true force stays bounded, contact comes back after the push,
    the GP stays well conditioned and U falls (dropouts on top: the next
    test)."""
    scenario = override_scenario(
        load_scenario("box_greedy"),
        EVERY_FAULT_BUT_DROPOUTS,
    )
    record = run(scenario, tmp_path / "faulty", progress=False)
    clean_scenario = override_scenario(
        load_scenario("box_greedy"), EVERY_FAULT_BUT_DROPOUTS[:1]
    )
    run(clean_scenario, tmp_path / "clean", progress=False)
    noisy, d_noisy = _contact_distances(tmp_path / "faulty", scenario)
    clean, d_clean = _contact_distances(tmp_path / "clean", clean_scenario)
    # Measured: the spread 1.9 mm against 0.0 mm; 30 and 33 contacts.
    assert np.std(d_clean) < 1e-4 and np.max(np.abs(d_clean)) < 1e-3
    assert 0.001 < np.std(d_noisy) < 0.003
    assert len(noisy) >= 20 and len(clean) >= 20
    n = min(len(noisy), len(clean))
    assert not np.allclose(noisy[:n], clean[:n], atol=1e-4)
    s = record["summary"]
    assert s["max_contact_force_n"] <= 1.5 * s["force_limit_n"]
    assert s["faults"]["push_lost_contact"]
    assert s["faults"]["push_regain_contact_s"] is not None
    assert s["faults"]["push_regain_contact_s"] < 2.0
    # Measured 2074; a GP fed the noise without its sigma_n would not be.
    assert s["faults"]["gp_condition_number"] < 1e4
    assert 0.0 < s["faults"]["max_effort_ratio"] <= 1.0
    u = [x["uncertainty"] for x in record["samples"] if x["uncertainty"] is not None]
    # Measured: 3.03 -> 1.76 over the 0.8 m (3.07 -> 0.81 without faults).
    assert np.all(np.isfinite(u)) and u[-1] < 0.7 * u[0]


@pytest.mark.slow
def test_spurious_contacts_reach_the_gp_away_from_the_object(tmp_path):
    """Before the first touch (about 3 s on the box) the tip is in free
    space: with spurious contacts in half the windows the GP gets contact
    points off the object (on the tip's sphere), a fault-free run none."""
    sets = ["stop.max_sim_time=2.6"]
    faulty = override_scenario(
        load_scenario("box_greedy"), [*sets, "faults.spurious_fraction=0.5"]
    )
    clean = override_scenario(load_scenario("box_greedy"), sets)
    run(faulty, tmp_path / "faulty", progress=False)
    run(clean, tmp_path / "clean", progress=False)
    _, d_faulty = _contact_distances(tmp_path / "faulty", faulty)
    _, d_clean = _contact_distances(tmp_path / "clean", clean)
    assert len(d_clean) == 0
    assert len(d_faulty) >= 2 and np.all(d_faulty > 0.01)


@pytest.mark.slow
def test_dropouts_on_top_of_the_other_faults_keep_the_force_bounded(tmp_path):
    """The run above with dropouts (5 % of 20 ms windows) too: the robot
    holds the last reading and stops pushing while one is missing, so the
    true force stays within 1.5x the limit. (A missing reading read as
    zero gave 4.67 N here; held, with the push going on, 4.91 N;
    docs/reliability.md.)"""
    scenario = override_scenario(
        load_scenario("box_greedy"),
        [*EVERY_FAULT_BUT_DROPOUTS, "faults.dropout_fraction=0.05"],
    )
    record = run(scenario, tmp_path, progress=False)
    s = record["summary"]
    # Readings went missing: about 5 % of the plant steps (500 windows of
    # 20 ms in 10 s: 0.05 +- 0.01), counted by the hold that covered them.
    steps = round(s["sim_time_s"] / scenario.time_step)
    assert 0.02 * steps < s["faults"]["missing_readings"] < 0.09 * steps
    assert s["faults"]["missing_readings"] % 20 == 0  # whole windows
    assert s["max_contact_force_n"] <= 1.5 * s["force_limit_n"]
    assert s["faults"]["push_regain_contact_s"] is not None
    assert s["faults"]["gp_condition_number"] < 1e4
    u = [x["uncertainty"] for x in record["samples"] if x["uncertainty"] is not None]
    assert np.all(np.isfinite(u)) and u[-1] < u[0]


def _confirmation_flags(breaks, values, steps: int) -> dict[int, float]:
    """ContactConfirmation's flag (1 N, 5 ms, 1 kHz) at each step k in
    1 .. steps - 1, fed the force held piecewise as ``values`` (3, m) from
    ``breaks`` (m,)."""
    from pydrake.systems.primitives import TrajectorySource
    from pydrake.trajectories import PiecewisePolynomial

    from drake_tactile.systems.tactile_sensor import ContactConfirmation

    builder = DiagramBuilder()
    source = builder.AddSystem(
        TrajectorySource(PiecewisePolynomial.ZeroOrderHold(breaks, values))
    )
    confirm = builder.AddSystem(
        ContactConfirmation(force_threshold=1.0, confirm_time=0.005, period=1e-3)
    )
    builder.Connect(source.get_output_port(), confirm.GetInputPort("contact_force"))
    simulator = Simulator(builder.Build())
    flags = {}
    for k in range(1, steps):
        simulator.AdvanceTo(k * 1e-3)
        context = confirm.GetMyContextFromRoot(simulator.get_context())
        flags[k] = confirm.GetOutputPort("in_contact").Eval(context)[0]
    return flags


def test_contact_confirmation_needs_a_sustained_force():
    # 3 N along z for one step at 0.05 s (a noise spike), then from 0.100 s
    # to 0.200 s (a contact); zero otherwise.
    breaks = [0.0, 0.05, 0.051, 0.1, 0.2, 0.3]
    values = np.zeros((3, len(breaks)))
    values[2, [1, 3]] = 3.0
    flags = _confirmation_flags(breaks, values, 300)
    assert all(flags[k] == 0.0 for k in range(40, 60))  # the spike is ignored
    assert all(flags[k] == 0.0 for k in range(100, 104))  # not yet confirmed
    assert all(flags[k] == 1.0 for k in range(105, 200))  # confirmed
    assert all(flags[k] == 0.0 for k in range(200, 300))  # cleared at once


def test_contact_confirmation_follows_its_rule_on_a_random_force():
    # The rule written out, on a random force held for one 1 ms step each:
    # the flag is 1 at step k exactly when |f| > 1 N at k and at each of
    # the n = 5 periodic updates before it (steps k - 5 .. k - 1).
    rng = np.random.default_rng(3)
    steps = 400
    force = rng.normal(size=(3, steps + 1))
    force *= np.where(rng.random(steps + 1) < 0.85, 2.0, 0.2) / np.linalg.norm(
        force, axis=0
    )
    above = np.linalg.norm(force, axis=0) > 1.0
    by_step = _confirmation_flags(1e-3 * np.arange(steps + 1), force, steps)
    flags = [by_step[k] for k in range(1, steps)]
    expected = [float(k >= 5 and above[k - 5 : k + 1].all()) for k in range(1, steps)]
    assert flags == expected
    assert 0 < sum(flags) < above.sum()  # the rule bites both ways here


def test_reading_hold_keeps_the_last_reading_for_the_hold_time():
    from pydrake.systems.primitives import MatrixGain, TrajectorySource
    from pydrake.trajectories import PiecewisePolynomial

    from drake_tactile.systems.tactile_sensor import ReadingHold

    # A reading per 1 ms step: force 2 + 10 t along z, point (t, 0, 0);
    # missing (zero, reading_valid 0) at steps 0-4, 100-129 and 200-202.
    missing = set(range(0, 5)) | set(range(100, 130)) | set(range(200, 203))
    steps = np.arange(301)
    t = steps * 1e-3
    came = np.array([k not in missing for k in steps], dtype=float)
    values = np.zeros((7, len(steps)))
    values[0] = t * came
    values[5] = (2.0 + 10.0 * t) * came
    values[6] = came
    builder = DiagramBuilder()
    source = builder.AddSystem(
        TrajectorySource(PiecewisePolynomial.ZeroOrderHold(t, values))
    )
    hold = builder.AddSystem(
        ReadingHold(force_threshold=1.0, hold_time=0.010, period=1e-3)
    )
    for name, rows in [
        ("contact_point", range(0, 3)),
        ("contact_force", range(3, 6)),
        ("reading_valid", [6]),
    ]:
        select = np.zeros((len(rows), 7))
        for i, r in enumerate(rows):
            select[i, r] = 1.0
        gain = builder.AddSystem(MatrixGain(select))
        builder.Connect(source.get_output_port(), gain.get_input_port())
        builder.Connect(gain.get_output_port(), hold.GetInputPort(name))
    simulator = Simulator(builder.Build())
    out = {}
    for k in range(1, 300):
        simulator.AdvanceTo(k * 1e-3)
        context = hold.GetMyContextFromRoot(simulator.get_context())
        out[k] = (
            hold.GetOutputPort("in_contact").Eval(context)[0],
            hold.GetOutputPort("contact_point").Eval(context)[0],
            hold.GetOutputPort("contact_force").Eval(context)[2],
        )
    # Before any reading came there is nothing to hold.
    assert all(out[k] == (0.0, 0.0, 0.0) for k in range(1, 5))
    # Readings that come pass through unchanged.
    for k in (5, 50, 99, 130, 199, 203, 250):
        assert out[k] == pytest.approx((1.0, k * 1e-3, 2.0 + 10.0 * k * 1e-3))
    # Ten missing readings in a row (10 ms) read as the last one (step 99),
    # the eleventh and later as what the sensor gave: nothing.
    for k in range(100, 110):
        assert out[k] == pytest.approx((1.0, 0.099, 2.99))
    assert all(out[k] == (0.0, 0.0, 0.0) for k in range(110, 130))
    # A later gap holds the reading before it (step 199).
    for k in range(200, 203):
        assert out[k] == pytest.approx((1.0, 0.199, 3.99))
