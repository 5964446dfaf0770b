"""The PR2's greedy exploration of the salad bowl as `drake-tactile explore`
runs it, its first 1.2 m, with the scenario as it was tuned on that bowl
(``tests/data/pr2_bowl_tuned.yaml``; the shipped flagship is the
object-agnostic set, tested in tests/test_robust_closed_loop.py).

What the paper's Fig. 4a shows and the scenario reproduces: the
uncertainty measure U (8) falls steadily while the ball slides over the
bowl, and the learned surface closes in on the bowl above z_limit.
"""

from pathlib import Path

import numpy as np
import pytest

from drake_tactile.run import run
from drake_tactile.scenario import load_scenario

pytestmark = pytest.mark.slow

TRAVEL = 1.2
TUNED = Path(__file__).parent / "data" / "pr2_bowl_tuned.yaml"


@pytest.fixture(scope="module")
def record(tmp_path_factory):
    scenario = load_scenario(TUNED)
    scenario.stop.max_travel = TRAVEL
    return run(scenario, tmp_path_factory.mktemp("pr2_greedy"), progress=False)


def test_uncertainty_falls_steadily(record):
    U = np.array(
        [s["uncertainty"] for s in record["samples"] if s["uncertainty"] is not None]
    )
    # Measured: U from 2.07 at the first surface to 0.157 at 1.14 m, each
    # extraction at least 0.014 below the one before: U falls at every
    # extraction (strictly; a rise of any size fails).
    assert len(U) >= 10
    assert U[0] > 1.5
    assert np.all(np.diff(U) < 0.0)
    assert U[-1] < 0.15 * U[0]


def test_contact_is_kept_and_the_force_bounded(record):
    summary = record["summary"]
    assert summary["stop_reason"] == "travel budget"
    assert summary["contact_fraction"] > 0.85
    assert summary["max_contact_force_n"] < 2.0 * summary["force_limit_n"]
    # Measured at 1.2 m: contact 97 %, largest force 3.5 N, and every part
    # of the bowl above z_limit within 3.5 cm of the learned surface.
    assert summary["final_truth_to_estimate_m"] < 0.05
