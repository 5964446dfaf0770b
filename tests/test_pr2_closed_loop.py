"""The PR2 closed loop on the salad bowl: it reaches the bowl and keeps contact.

A short run of the shipped greedy bowl scenario (wrist force/torque sensing,
the range restriction, the measured-normal blend): the ball touches the bowl
within the approach, keeps the 1 N contact for most of the following
seconds, and the limit-force law keeps the force bounded.
"""

from __future__ import annotations

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator

from drake_tactile.diagram import build_exploration_diagram
from drake_tactile.scenario import load_scenario
from drake_tactile.scene import scenario_object

pytestmark = pytest.mark.slow

# Simulated seconds (about as many wall seconds at the PR2's real-time rate).
SIM_TIME = 6.0
WINDOW = 4.0


@pytest.fixture(scope="module")
def pr2_run(tmp_path_factory):
    scenario = load_scenario("pr2_bowl_greedy")
    obj = scenario_object(scenario)
    diagram = build_exploration_diagram(
        scenario, scene_dir=tmp_path_factory.mktemp("scene")
    )
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()

    def out(name):
        return np.array(diagram.GetOutputPort(name).Eval(context))

    rows = []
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
    return {
        "scenario": scenario,
        "rows": np.array(rows),
        "first_contact_time": float(out("first_contact_time")[0]),
        "max_contact_force": float(out("max_contact_force")[0]),
        "travel": float(out("travel")[0]),
    }


def test_pr2_reaches_the_bowl(pr2_run):
    # The ball starts about 2 cm from the near wall and approaches at the
    # 5 cm/s push: first contact (> 1 N) measured at 0.40 s.
    first = pr2_run["first_contact_time"]
    assert np.isfinite(first)
    assert first < 1.0


def test_pr2_keeps_contact_with_bounded_force(pr2_run):
    r = pr2_run["rows"]
    t = r[:, 0]
    first = pr2_run["first_contact_time"]
    window = (t > first) & (t <= first + WINDOW)
    # Measured with the shipped settings (50 Hz samples over the 4 s after
    # touchdown): contact 0.80 (the 1 N flag dips while the first GP
    # normals settle), median force in contact 3.01 N, peak 3.05 N, ball
    # centre 27.8-29.1 mm from the bowl, 0.25 m travel in 6 s. The settings
    # before (no measured-normal blend, 4 cm steps, gamma 1, soft height
    # limit): contact 0.77, median 5.9 N, peak 38 N (the ball slid down the
    # flaring wall onto the table), lift-off to 42 mm.
    assert r[window, 1].mean() >= 0.75
    limit = pr2_run["scenario"].controller.force_limit
    assert abs(np.median(r[window & (r[:, 1] == 1.0), 2]) - limit) < 0.5
    assert pr2_run["max_contact_force"] < 2.0 * limit
    # The ball stays on the bowl: its centre within 5 mm of one radius
    # from the surface, so it neither lifts off nor digs in.
    radius = 0.03
    assert np.all(np.abs(r[window, 3] - radius) < 0.005)
    assert pr2_run["travel"] > 0.15
