"""Point probing against sliding: the paper's Fig. 3e/f (section VII-A).

``compare(shape, out)`` puts four exploration methods on one travel axis:

- ``random`` and ``active`` point probing
  (:func:`drake_tactile.probing.run_point_probing`) under the paper's
  travel-cost model, which favours probing: the robot moves in a straight
  line from one touch to the next (even through the object) plus 20 cm per
  lift-off and touch-down, starting from the sliding robot's start position;
- ``greedy`` (28) and ``global`` (29) sliding: closed-loop runs of the
  ``box_greedy`` / ``box_global`` scenarios (:func:`drake_tactile.run.run`)
  with the object replaced, or existing run directories (``sliding_runs``).

Every method is scored the same way: the uncertainty measure U (8) and the
surface error (Hausdorff, 95th percentile, mean) of the GP's zero level set,
with the scenario's GP parameters, marching-cubes spacing and in-loop
surface-error sampling density. The probing estimate is extracted inside the
object's bounds grown by :data:`PROBING_MARGIN`. U is recorded after every
probe, the surface error at up to :data:`PROBING_METRIC_EVALS` probes; a
sliding curve has a point at every surface extraction of the run plus the
run's final score.

Writes ``compare.json`` (every curve and the values at the longest travel all
methods reach), ``compare_uncertainty.png`` and ``compare_hausdorff.png``.
"""

from __future__ import annotations

import dataclasses as dc
import json
import math
import sys
from pathlib import Path

import numpy as np

from drake_tactile.probing import (
    LIFT_COST,
    PROBING_MARGIN,
    probing_bounds,
    run_point_probing,
)
from drake_tactile.scenario import (
    ObjectConfig,
    load_scenario,
    scenario_object,
    validate_scenario,
)

__all__ = ["LIFT_COST", "PROBING_MARGIN", "PROBING_METRIC_EVALS", "compare"]

# The surface error of a probing run is evaluated at most this many times.
PROBING_METRIC_EVALS = 20
# Surface-error sampling density [1/m^2], the one run.py uses in its loop.
METRIC_SAMPLES_PER_M2 = 3e4

SLIDING_SCENARIOS = {"greedy": "box_greedy", "global": "box_global"}
LABELS = {
    "random": "random point probing",
    "active": "active point probing",
    "greedy": "greedy sliding (28)",
    "global": "global sliding (29)",
}
_CURVE_KEYS = ("uncertainty", "hausdorff_m", "p95_m", "mean_distance_m")


def _finite_or_none(value):
    if value is None:
        return None
    value = float(value)
    return value if math.isfinite(value) else None


def _scenario_for(name: str, shape: str, seed: int, max_travel: float | None):
    """A shipped sliding scenario with the object replaced by ``shape``."""
    scenario = load_scenario(name)
    if shape != scenario.object.shape:
        scenario.object = ObjectConfig(
            shape=shape, position=list(scenario.object.position)
        )
    scenario.seed = seed
    if max_travel is not None:
        scenario.stop.max_travel = float(max_travel)
    validate_scenario(scenario)
    return scenario


def _probing_curve(obj, scenario, mode: str, n_probes: int, seed: int) -> dict:
    """One point-probing run under the paper's travel-cost model."""
    result = run_point_probing(
        obj,
        mode=mode,
        n_probes=n_probes,
        seed=seed,
        gp_params=scenario.gp.model_params(),
        bounds=probing_bounds(obj),
        resolution=scenario.gp.surface_resolution,
        start=scenario.robot.initial_tip_position,
        lift_cost=LIFT_COST,
        metrics_every=max(1, math.ceil(n_probes / PROBING_METRIC_EVALS)),
        samples_per_m2=METRIC_SAMPLES_PER_M2,
        z_min=scenario.strategy.z_limit,
    )
    # compare.json key -> ProbingResult field
    fields = dict(
        zip(_CURVE_KEYS, ("uncertainty", "hausdorff", "p95", "mean"), strict=True)
    )
    return {
        "kind": "point_probing",
        "label": LABELS[mode],
        "n_probes": len(result),
        "lift_cost_m": LIFT_COST,
        "travel_m": [float(t) for t in result.travel_m],
        "n_points": [int(p) for p in result.n_points],
        **{
            key: [_finite_or_none(v) for v in getattr(result, field)]
            for key, field in fields.items()
        },
    }


def _sliding_curve(run_dir: Path, name: str, shape: str) -> dict:
    """The curve of one closed-loop run, read from its run.json."""
    path = Path(run_dir) / "run.json"
    if not path.exists():
        raise FileNotFoundError(f"no run.json in sliding run '{name}': {run_dir}")
    record = json.loads(path.read_text())
    run_shape = record["scenario"]["object"]["shape"]
    if run_shape != shape:
        raise ValueError(
            f"sliding run '{name}' explored a {run_shape}, not a {shape}: {run_dir}"
        )
    rows = [s for s in record["samples"] if s.get("uncertainty") is not None]
    summary = record["summary"]
    final = {
        "travel_m": summary["travel_m"],
        "n_points": summary["n_points"],
        "uncertainty": summary["final_uncertainty"],
        "hausdorff_m": summary["final_hausdorff_m"],
        "p95_m": summary.get("final_p95_m"),
        "mean_distance_m": summary.get("final_mean_distance_m"),
    }
    # The run's final score (a fresh extraction, denser error sampling) ends
    # the curve unless the last extraction happened at the very end.
    if final["uncertainty"] is not None and (
        not rows or final["travel_m"] > rows[-1]["travel_m"]
    ):
        rows.append(final)
    strategy = record["scenario"]["strategy"]["kind"]
    return {
        "kind": "sliding",
        "label": LABELS.get(name, name),
        "strategy": strategy,
        "run_dir": str(Path(run_dir).resolve()),
        "stop_reason": summary.get("stop_reason"),
        "travel_m": [float(r["travel_m"]) for r in rows],
        "n_points": [int(r["n_points"]) for r in rows],
        **{key: [_finite_or_none(r.get(key)) for r in rows] for key in _CURVE_KEYS},
    }


def _value_at(curve: dict, key: str, travel: float):
    """The last value of ``key`` recorded at or before ``travel``."""
    value = None
    for t, v in zip(curve["travel_m"], curve[key], strict=True):
        if t > travel + 1e-9:
            break
        if v is not None:
            value = v
    return value


def _at_common_travel(methods: dict) -> dict:
    """Each method's values at the longest travel every method reached."""
    ends = [c["travel_m"][-1] for c in methods.values() if c["travel_m"]]
    if len(ends) < len(methods):
        return {"travel_m": None, "methods": {}}
    travel = min(ends)
    return {
        "travel_m": travel,
        "methods": {
            name: {key: _value_at(c, key, travel) for key in _CURVE_KEYS}
            for name, c in methods.items()
        },
    }


def _plot(methods: dict, key: str, ylabel: str, scale: float, log: bool, path: Path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4))
    for curve in methods.values():
        rows = [
            (t, scale * v)
            for t, v in zip(curve["travel_m"], curve[key], strict=True)
            if v is not None
        ]
        if not rows:
            continue
        x, y = zip(*rows, strict=True)
        probing = curve["kind"] == "point_probing"
        ax.plot(
            x,
            y,
            linestyle="--" if probing else "-",
            marker="o" if probing else ".",
            markersize=3,
            label=curve["label"],
        )
    if log:
        ax.set_yscale("log")
    ax.set_xlabel("travel length [m]")
    ax.set_ylabel(ylabel)
    ax.grid(True, alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def compare(
    shape: str,
    out: Path,
    *,
    seed: int = 0,
    n_probes: int = 60,
    max_travel: float | None = None,
    sliding_runs: dict[str, str | Path] | None = None,
    progress: bool = True,
) -> dict:
    """Runs the Fig. 3e/f comparison on one object and writes it to ``out``.

    Args:
        shape: the object (``box``, ``sphere``, ...); the paper's box when
            ``box``, otherwise the shape's defaults at the scenario's position.
        out: output directory (created).
        seed: seeds the probes, the sliding runs and the error sampling.
        n_probes: touches per point-probing method.
        max_travel: travel budget of the sliding runs [m]; None keeps the
            scenarios' budget. Not used with ``sliding_runs``.
        sliding_runs: name -> directory of an existing run (with run.json)
            to use instead of running ``greedy`` and ``global`` here.
        progress: print one line per method, and on a terminal a tqdm bar
            over the methods (and each sliding run's travel bar).

    Returns:
        The dict written to compare.json: ``methods`` maps a method name to
        its curves (``travel_m`` non-decreasing, ``n_points``,
        ``uncertainty``, ``hausdorff_m``, ``p95_m``, ``mean_distance_m``;
        ``None`` where not evaluated), ``at_common_travel`` the values at the
        longest travel every method reached.
    """
    out = Path(out)
    n_probes = int(n_probes)
    if n_probes < 1:
        raise ValueError(f"n_probes must be at least 1, got {n_probes}")
    if max_travel is not None and not (math.isfinite(max_travel) and max_travel > 0):
        raise ValueError(f"max_travel must be a positive number, got {max_travel}")
    out.mkdir(parents=True, exist_ok=True)
    from tqdm import tqdm

    n_methods = 2 + (len(SLIDING_SCENARIOS) if sliding_runs is None else 0)
    bar = tqdm(
        total=n_methods,
        bar_format="{l_bar}{bar}| {n_fmt}/{total_fmt} methods [{elapsed}]",
        disable=not (progress and sys.stderr.isatty()),
        dynamic_ncols=True,
    )

    def say(text):
        if progress:
            bar.write(text)  # above the bar; a plain print off a terminal
            sys.stdout.flush()

    base = _scenario_for("box_greedy", shape, seed, max_travel)
    obj = scenario_object(base)
    sliding: dict[str, dict] = {}
    for name, run_dir in (sliding_runs or {}).items():
        if name in ("random", "active"):
            raise ValueError(f"sliding run name '{name}' clashes with a probing method")
        sliding[name] = _sliding_curve(Path(run_dir), name, shape)

    methods: dict[str, dict] = {}
    for mode in ("random", "active"):
        say(f"{LABELS[mode]}: {n_probes} probes ...")
        methods[mode] = _probing_curve(obj, base, mode, n_probes, seed)
        bar.update()

    if sliding_runs is None:
        from drake_tactile.run import run

        for name, scenario_name in SLIDING_SCENARIOS.items():
            scenario = _scenario_for(scenario_name, shape, seed, max_travel)
            say(f"{LABELS[name]}: up to {scenario.stop.max_travel:g} m of travel ...")
            run(scenario, out / name, meshcat=None, progress=progress)
            sliding[name] = _sliding_curve(out / name, name, shape)
            bar.update()
    bar.close()
    methods.update(sliding)

    record = {
        "object": dc.asdict(base.object) | {"bounds": np.asarray(obj.bounds).tolist()},
        "seed": seed,
        "travel_cost": {
            "model": "straight line between probes plus lift_cost_m per probe",
            "lift_cost_m": LIFT_COST,
            "start": list(base.robot.initial_tip_position),
        },
        "scoring": {
            "gp": base.gp.model_params(),
            "surface_resolution_m": base.gp.surface_resolution,
            "probing_bounds": probing_bounds(obj).tolist(),
            "metric_samples_per_m2": METRIC_SAMPLES_PER_M2,
        },
        "methods": methods,
        "at_common_travel": _at_common_travel(methods),
    }
    (out / "compare.json").write_text(json.dumps(record, indent=1))
    _plot(
        methods,
        "uncertainty",
        "uncertainty measure U (8)",
        1.0,
        True,
        out / "compare_uncertainty.png",
    )
    _plot(
        methods,
        "hausdorff_m",
        "Hausdorff distance [cm]",
        100.0,
        False,
        out / "compare_hausdorff.png",
    )
    common = record["at_common_travel"]
    if common["travel_m"] is not None:
        say(f"At {common['travel_m']:.2f} m of travel:")
        for name, values in common["methods"].items():
            u, h = values["uncertainty"], values["hausdorff_m"]
            say(
                f"  {LABELS.get(name, name):24s} U "
                f"{'n/a' if u is None else format(u, '.4f'):>7s}  Hausdorff "
                f"{'n/a' if h is None else format(h, '.3f'):>6s} m"
            )
    say(
        f"Wrote {out.resolve()}/compare.json, compare_uncertainty.png, "
        "compare_hausdorff.png"
    )
    return record
