"""A case of a shipped sweep, run as the sweep draws it: the closed-loop
tests' cases that no scenario ships."""

from drake_tactile.run import run
from drake_tactile.scenario import load_scenario, override_scenario
from drake_tactile.sweep import expand_cases, load_sweep_spec


def run_sweep_case(sweep: str, case_id: str, out, travel: float = 1.5, overrides=()):
    """One case of a shipped sweep, as the sweep draws it, cut to ``travel``
    (and with ``overrides``).

    Returns the scenario, the run's summary and its U samples."""
    spec, base = load_sweep_spec(sweep)
    case = next(c for c in expand_cases(spec, base) if c.case_id == case_id)
    assert case.scale != 1.0 and case.yaw != 0.0  # not a shipped object
    scenario = override_scenario(
        load_scenario(case.scenario_yaml), [f"stop.max_travel={travel}", *overrides]
    )
    record = run(scenario, out, progress=False)
    u = [s["uncertainty"] for s in record["samples"] if s["uncertainty"] is not None]
    return scenario, record["summary"], u
