"""The PR2 closed loop on the salad bowl: it reaches the bowl and keeps contact.

A short run of the greedy bowl scenario as it was tuned on that bowl
(``tests/data/pr2_bowl_tuned.yaml``: wrist force/torque sensing, the range
restriction, the measured-normal blend, a start 2 cm from the wall): the
ball touches the bowl within the approach, keeps the 1 N contact for most of
the following seconds, and the limit-force law keeps the force bounded. The
shipped, object-agnostic scenario is tested on a bowl it has not seen in
tests/test_robust_closed_loop.py.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator

from drake_tactile.diagram import build_exploration_diagram
from drake_tactile.robots import pr2
from drake_tactile.scenario import load_scenario, scenario_object

TUNED = Path(__file__).parent / "data" / "pr2_bowl_tuned.yaml"

pytestmark = pytest.mark.slow

# Simulated seconds (about as many wall seconds at the PR2's real-time rate).
SIM_TIME = 6.0
WINDOW = 4.0


@pytest.fixture(scope="module")
def pr2_run(tmp_path_factory):
    scenario = load_scenario(TUNED)
    obj = scenario_object(scenario)
    diagram = build_exploration_diagram(
        scenario, scene_dir=tmp_path_factory.mktemp("scene")
    )
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    plant = diagram.GetSubsystemByName("plant")
    plant_context = plant.GetMyContextFromRoot(context)
    ball = plant.GetBodyByName(pr2.BALL_BODY)
    ball_geometries = {
        int(g.get_value()) for g in plant.GetCollisionGeometriesForBody(ball)
    }

    def out(name):
        return np.array(diagram.GetOutputPort(name).Eval(context))

    def force_on_ball():
        """The plant's hydroelastic contact force on the ball (the truth)."""
        results = plant.get_contact_results_output_port().Eval(plant_context)
        total = np.zeros(3)
        for i in range(results.num_hydroelastic_contacts()):
            info = results.hydroelastic_contact_info(i)
            surface = info.contact_surface()
            f = info.F_Ac_W().translational()
            if int(surface.id_M().get_value()) in ball_geometries:
                total += f
            elif int(surface.id_N().get_value()) in ball_geometries:
                total -= f
        return total

    rows, wrist_error = [], []
    for k in range(1, int(round(SIM_TIME / 0.02)) + 1):
        t = 0.02 * k
        simulator.AdvanceTo(t)
        tip = out("tip_position")
        rows.append(
            [
                t,
                out("in_contact")[0],
                np.linalg.norm(out("contact_force")),
                obj.signed_distance(tip)[0],
                *tip,
            ]
        )
        wrist_error.append(np.linalg.norm(out("contact_force") - force_on_ball()))
    return {
        "scenario": scenario,
        "rows": np.array(rows),
        "wrist_error": np.array(wrist_error),
        "first_contact_time": float(out("first_contact_time")[0]),
        "max_contact_force": float(out("max_contact_force")[0]),
        "travel": float(out("travel")[0]),
    }


def test_pr2_reaches_the_bowl(pr2_run):
    # The ball starts about 2 cm from the near wall and approaches at the
    # 5 cm/s push: first contact (> 1 N) measured at 0.34 s.
    first = pr2_run["first_contact_time"]
    assert np.isfinite(first)
    assert first < 1.0


def test_wrist_reading_is_the_contact_force_on_the_ball(pr2_run):
    # The wrist force/torque reading, compensated for the ball's weight and
    # inertia, is the contact force the plant applies to the ball (Newton
    # for the ball), at every sample, in contact and off it. Measured: the
    # vectors differ by at most 12 mN at these 50 Hz samples (the
    # magnitudes by at most 1.5 mN at every 1 ms step from 0.5 to 6 s);
    # without the inertia term, by 0.82 N here, and by the ball's whole
    # m a (10 N) in a 500 Hz vibration (docs/decisions.md).
    assert pr2_run["wrist_error"].max() < 0.05


def test_pr2_keeps_contact_with_bounded_force(pr2_run):
    r = pr2_run["rows"]
    t = r[:, 0]
    first = pr2_run["first_contact_time"]
    window = (t > first) & (t <= first + WINDOW)
    # Measured with the shipped settings (50 Hz samples over the 4 s after
    # touchdown): contact 0.92 (the 1 N flag dips while the first GP
    # normals settle), median force in contact 3.02 N, peak 3.46 N (3.49 N
    # at 1 kHz), ball centre 27.6-30.1 mm from the bowl, 0.28 m travel in
    # 6 s. Started 5 mm lower (z 0.585), the first steps led down the
    # flaring wall and squeezed the ball against the table: 7.1 N, the
    # centre 53 mm from the bowl. Older settings (no measured-normal blend,
    # 4 cm steps, gamma 1, soft height limit): contact 0.77, median 5.9 N,
    # peak 38 N (the ball slid down the flaring wall onto the table),
    # lift-off to 42 mm.
    assert r[window, 1].mean() >= 0.75
    limit = pr2_run["scenario"].controller.force_limit
    assert abs(np.median(r[window & (r[:, 1] == 1.0), 2]) - limit) < 0.5
    assert pr2_run["max_contact_force"] < 2.0 * limit
    # The ball stays on the bowl: its centre within 5 mm of one radius
    # from the surface, so it neither lifts off nor digs in.
    radius = 0.03
    assert np.all(np.abs(r[window, 3] - radius) < 0.005)
    assert pr2_run["travel"] > 0.15
