"""Sweeps: one exploration per case over objects, placements, sizes, seeds,
strategies and free overrides, run on local processes or a Ray cluster.

A sweep spec (YAML, :class:`SweepSpec`, loaded with ``yaml_load_typed`` like
a scenario, so unknown keys are errors) names a base scenario and the axes.
The cases are the product ``objects x strategies x overrides x seeds``; the
placement (an offset of the object's position and a yaw) and the size (a
uniform scale) are random draws from the case's seed and object, the same
for every strategy and override of that seed, so strategies are compared on
the same placements.

Every case is an ordinary exploration (:func:`drake_tactile.run.run`) in its
own folder ``DIR/cases/CASE/``: ``scenario.yaml`` (the resolved scenario:
``drake-tactile explore --scenario DIR/cases/CASE/scenario.yaml`` reproduces
it), the run's outputs, and ``case.json`` (status, one-line error, wall
time), written last and atomically: a case without it did not finish and is
run again by the next invocation, as is a failed one or one whose scenario
changed. :func:`report` aggregates the finished cases into
``DIR/summary.csv``, ``DIR/summary.md`` and one figure per object.

The robustness criteria of a sliding case (point probing has no contact
force and passes none): contact in >= 90 % of the 5 Hz samples after the
first touch, largest 1 kHz contact force <= 1.5x the limit, U falling at
least 5x from 1 m of travel to the end, coverage (the share of the
object's reachable surface touched, :mod:`drake_tactile.coverage`) at least
:data:`MIN_COVERAGE` at the end, and the learned surface's F-score at 2 cm
at least :data:`MIN_FSCORE_2CM`. A run.json written before coverage existed
is scored from its case's files when the report is built.
"""

import concurrent.futures as cf
import copy
import csv
import dataclasses as dc
import json
import math
import multiprocessing
import os
import re
import signal
import sys
import time
import zlib
from pathlib import Path

import numpy as np
from pydrake.common.yaml import yaml_dump, yaml_dump_typed, yaml_load, yaml_load_typed

from drake_tactile.run import request_stop, run, write_text_atomic
from drake_tactile.scenario import (
    ObjectConfig,
    PlacementError,
    ScenarioError,
    first_line,
    load_scenario,
    override_scenario,
    validate_scenario,
)

__all__ = [
    "CRITERIA",
    "SweepSpec",
    "expand_cases",
    "load_sweep_index",
    "load_sweep_spec",
    "report",
    "run_sweep",
]

SWEEP_DIR = Path(__file__).resolve().parent.parent / "sweeps"
# Travel lengths at which a case's figures are reported [m].
REPORT_TRAVELS = (1.0, 2.0, 4.0, 8.0)
# Levels whose first crossing is reported as "travel needed".
HAUSDORFF_LEVELS_M = (0.10, 0.05, 0.02)
UNCERTAINTY_LEVELS = (0.5, 0.2, 0.1)
# The robustness criteria: name -> description.
CRITERIA = {
    "contact": "contact >= 90 % after the first touch",
    "force": "largest contact force <= 1.5x the limit",
    "u_drop": "U falls >= 5x from 1 m to the end",
    "coverage": "coverage >= 90 % of the reachable surface",
    "shape": "F-score at 2 cm >= 0.85",
}
MIN_CONTACT_FRACTION = 0.9
MAX_FORCE_RATIO = 1.5
MIN_U_DROP = 5.0
# Coverage and the learned surface's F-score at 2 cm at the end of a run
# (docs/decisions.md, "Coverage").
MIN_COVERAGE = 0.9
MIN_FSCORE_2CM = 0.85
# Normal finding (30): a case passes when every desired normal is declared
# found, the true surface normal at each goal point lies within this angle
# of n_d, and the travel to each goal is within this multiple of the
# shortest path on the true surface from where the search for it began.
MAX_GOAL_ANGLE_DEG = 10.0
MAX_GOAL_TRAVEL_RATIO = 2.0
# Object parameters a size scale multiplies (lengths; a bowl's wall
# thickness stays what it is).
_SCALED_FIELDS = ("size", "radius", "height", "radii", "diameter")
# Scenario strategies the `strategies` axis accepts, with short names.
_STRATEGY_ALIASES = {
    "greedy": "greedy",
    "global": "global",
    "random": "random_probing",
    "active": "active_probing",
    "random_probing": "random_probing",
    "active_probing": "active_probing",
}


@dc.dataclass
class PlacementRange:
    """Random placement of the object, drawn per case seed."""

    # Offset of the object's position: lower and upper corner [m].
    offset_lower: list[float] = dc.field(default_factory=lambda: [0.0, 0.0, 0.0])
    offset_upper: list[float] = dc.field(default_factory=lambda: [0.0, 0.0, 0.0])
    # Yaw about the vertical axis through the object's position [rad],
    # added to the object's own yaw.
    yaw_lower: float = 0.0
    yaw_upper: float = 0.0


@dc.dataclass
class SizeRange:
    """Random uniform scale of the object's lengths, drawn per case seed."""

    # [-]
    scale_lower: float = 1.0
    scale_upper: float = 1.0


@dc.dataclass
class SweepSpec:
    """A set of explorations: the base scenario and the axes of the product."""

    # A short name for reports.
    name: str = "sweep"
    # Base scenario: a shipped name or a YAML file (relative to the spec).
    scenario: str = "box_greedy"
    # Fixed overrides applied to every case, "KEY=VALUE" as with --set.
    set: list[str] = dc.field(default_factory=list)
    # Objects (as in a scenario's `object:`; a mesh path is relative to the
    # spec); empty = the base scenario's object.
    objects: list[ObjectConfig] = dc.field(default_factory=list)
    placement: PlacementRange = dc.field(default_factory=PlacementRange)
    size: SizeRange = dc.field(default_factory=SizeRange)
    # Case seeds: each seeds the scenario and draws a placement and size.
    seeds: list[int] = dc.field(default_factory=lambda: [0])
    # greedy, global, random (probing), active (probing); empty = the
    # base scenario's strategy.
    strategies: list[str] = dc.field(default_factory=list)
    # Free axes: a dotted scenario key -> the values it takes (YAML values).
    overrides: dict[str, list[str]] = dc.field(default_factory=dict)
    # Also run the base scenario itself, unchanged but for `set`, as case
    # "base" (e.g. the shipped demo among its variations).
    include_base: bool = False


@dc.dataclass(frozen=True)
class Case:
    """One exploration of a sweep."""

    case_id: str
    # Group label for the report: object / strategy [/ overrides].
    group: str
    object_label: str
    strategy: str
    seed: int
    # "KEY=VALUE" assignments of the free axes.
    overrides: tuple[str, ...]
    offset: tuple[float, float, float]
    yaw: float
    scale: float
    # The resolved scenario as YAML.
    scenario_yaml: str
    # Why the case cannot run (its scenario fails validation, e.g. a drawn
    # placement puts the object over the robot's start), or None.
    invalid: str | None = None


def load_sweep_spec(name_or_path: str | Path) -> tuple[SweepSpec, Path]:
    """Loads a spec by path (or a shipped name in ``sweeps/``).

    Returns the spec and the directory its relative paths refer to. Raises
    ScenarioError (a ValueError) with a one-line message on any fault.
    """
    path = Path(name_or_path)
    if not path.exists() and (SWEEP_DIR / f"{name_or_path}.yaml").exists():
        path = SWEEP_DIR / f"{name_or_path}.yaml"
    if not path.exists():
        raise ScenarioError(f"sweep spec not found: {name_or_path}")
    what = f"bad sweep spec {name_or_path}"
    try:
        raw = yaml_load(data=path.read_text()) or {}
    except Exception as e:  # PyYAML's YAMLError; PyYAML is not imported here
        raise ScenarioError(f"{what}: {first_line(e)}") from None
    if not isinstance(raw, dict):
        raise ScenarioError(f"{what}: expected a mapping at the top level")
    # Override values are free YAML; the typed schema holds them as text.
    overrides = raw.get("overrides") or {}
    if not isinstance(overrides, dict):
        raise ScenarioError(f"{what}: overrides must map a key to a list of values")
    for key, values in overrides.items():
        if not isinstance(values, list) or not values:
            raise ScenarioError(f"{what}: overrides.{key} must be a non-empty list")
    raw["overrides"] = {
        str(k): [json.dumps(v) for v in values] for k, values in overrides.items()
    }
    try:
        spec = yaml_load_typed(schema=SweepSpec, data=yaml_dump(raw))
    except AssertionError as e:
        raise ScenarioError(f"{what}: a section got the plain value {e}") from None
    except (RuntimeError, ValueError, TypeError) as e:
        raise ScenarioError(f"{what}: {first_line(e)}") from None
    _validate_spec(spec, what)
    return spec, path.resolve().parent


def _validate_spec(spec: SweepSpec, what: str) -> None:
    def check(ok, message):
        if not ok:
            raise ScenarioError(f"{what}: {message}")

    check(len(spec.seeds) > 0, "seeds must not be empty")
    check(len(set(spec.seeds)) == len(spec.seeds), "seeds must be distinct")
    for s in spec.strategies:
        check(
            s in _STRATEGY_ALIASES,
            f"unknown strategy '{s}'; use greedy, global, random or active",
        )
    p = spec.placement
    for name in ("offset_lower", "offset_upper"):
        values = getattr(p, name)
        check(
            len(values) == 3 and all(math.isfinite(v) for v in values),
            f"placement.{name} must be 3 finite numbers",
        )
    check(
        all(a <= b for a, b in zip(p.offset_lower, p.offset_upper, strict=True)),
        "placement.offset_lower must not exceed offset_upper",
    )
    check(
        math.isfinite(p.yaw_lower)
        and math.isfinite(p.yaw_upper)
        and p.yaw_lower <= p.yaw_upper,
        "placement.yaw_lower must be finite and not exceed yaw_upper",
    )
    sz = spec.size
    check(
        math.isfinite(sz.scale_lower)
        and math.isfinite(sz.scale_upper)
        and 0 < sz.scale_lower <= sz.scale_upper,
        "size.scale_lower must be positive and not exceed scale_upper",
    )


def _object_label(entry: ObjectConfig) -> str:
    if entry.shape == "mesh" and entry.path:
        return Path(entry.path).stem
    return entry.shape


def _object_labels(objects: list[ObjectConfig]) -> list[str]:
    """Shape names (mesh file stems), numbered where a name repeats."""
    labels = [_object_label(o) for o in objects]
    counts = {label: labels.count(label) for label in labels}
    seen: dict[str, int] = {}
    out = []
    for label in labels:
        if counts[label] > 1:
            seen[label] = seen.get(label, 0) + 1
            label = f"{label}{seen[label]}"
        out.append(label)
    return out


def _draw_placement(spec: SweepSpec, seed: int, label: str):
    """(offset, yaw, scale) for a case: deterministic in (seed, object)."""
    rng = np.random.default_rng([int(seed), zlib.crc32(label.encode())])
    lo = np.asarray(spec.placement.offset_lower, dtype=float)
    hi = np.asarray(spec.placement.offset_upper, dtype=float)
    offset = lo + (hi - lo) * rng.random(3)
    yaw = spec.placement.yaw_lower + (
        spec.placement.yaw_upper - spec.placement.yaw_lower
    ) * float(rng.random())
    scale = spec.size.scale_lower + (
        spec.size.scale_upper - spec.size.scale_lower
    ) * float(rng.random())
    # Rounded so that the recorded scenario reads back to the same bits.
    return (
        tuple(round(float(v), 6) for v in offset),
        round(yaw, 6),
        round(scale, 6),
    )


def _placed_object(entry: ObjectConfig, offset, yaw, scale, base_dir: Path):
    if entry.path is not None and not Path(entry.path).is_absolute():
        entry = dc.replace(entry, path=str((base_dir / entry.path).resolve()))
    obj = dc.replace(entry)
    obj.position = [
        round(p + d, 6) for p, d in zip(entry.position, offset, strict=True)
    ]
    total_yaw = (entry.yaw or 0.0) + yaw
    obj.yaw = round(total_yaw, 6) if total_yaw else None
    if scale != 1.0:
        if obj.shape == "mesh":
            obj.scale = round(scale * (entry.scale or 1.0), 6)
        for name in _SCALED_FIELDS:
            value = getattr(obj, name)
            if isinstance(value, list):
                setattr(obj, name, [round(scale * v, 6) for v in value])
            elif value is not None:
                setattr(obj, name, round(scale * value, 6))
    if scale != 1.0:
        # An object standing on a support keeps standing on it: scaling
        # about the object's origin would move its base (a box's origin is
        # its centre), so shift it back down to where it stood.
        from drake_tactile.objects import make_object

        before = make_object(entry.shape, **_unplaced(entry)).support_height
        after = make_object(obj.shape, **_unplaced(obj)).support_height
        if before is not None and after is not None:
            obj.position[2] = round(obj.position[2] + before - after, 6)
    return obj


def _unplaced(entry: ObjectConfig) -> dict:
    params = entry.params()
    params.pop("position", None)
    params.pop("yaw", None)
    return params


def _slug(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9.=+-]+", "_", text).strip("_")


def expand_cases(
    spec: SweepSpec, base_dir: Path, extra_set: list[str] | tuple = ()
) -> list[Case]:
    """The spec's cases, in a deterministic order, each scenario validated.

    A case whose drawn placement or size puts the object over the robot's
    start or out of the workspace (a PlacementError) keeps the one-line
    reason in ``invalid``: the sweep records it as failed without running
    it. Any other invalid case, or no runnable case at all, is a fault of
    the spec: ScenarioError (naming the case when it is a placement).
    """
    base_path = spec.scenario
    if Path(base_path).suffix in (".yaml", ".yml"):
        base_path = str((base_dir / base_path).resolve())
    fixed = [*spec.set, *extra_set]
    base = load_scenario(base_path)
    if fixed:
        base = override_scenario(base, fixed)
    objects = spec.objects or [base.object]
    labels = _object_labels(objects)
    strategies = [_STRATEGY_ALIASES[s] for s in spec.strategies] or [base.strategy.kind]
    axes = [
        [f"{key}={value}" for value in values] for key, values in spec.overrides.items()
    ]
    combos = [()]
    for axis in axes:
        combos = [(*c, a) for c in combos for a in axis]

    cases = []
    if spec.include_base:
        validate_scenario(base)
        cases.append(
            Case(
                case_id="base",
                group=f"base ({base.name})",
                object_label="base",
                strategy=base.strategy.kind,
                seed=base.seed,
                overrides=(),
                offset=(0.0, 0.0, 0.0),
                yaw=0.0,
                scale=1.0,
                scenario_yaml=yaml_dump_typed(base),
            )
        )
    for entry, label in zip(objects, labels, strict=True):
        for strategy in strategies:
            for combo in combos:
                for seed in spec.seeds:
                    offset, yaw, scale = _draw_placement(spec, seed, label)
                    scenario = copy.deepcopy(base)
                    scenario.object = _placed_object(
                        entry, offset, yaw, scale, base_dir
                    )
                    scenario.strategy.kind = strategy
                    scenario.seed = int(seed)
                    if combo:
                        scenario = override_scenario(scenario, combo)
                    short = strategy.removesuffix("_probing")
                    parts = [label, short, *combo]
                    case_id = _slug("__".join([*parts, f"s{seed}"]))
                    scenario.name = f"{spec.name}/{case_id}"
                    try:
                        validate_scenario(scenario)
                        invalid = None
                    except PlacementError as e:  # other faults refuse the spec
                        invalid = first_line(e)
                    cases.append(
                        Case(
                            case_id=case_id,
                            group=" / ".join(parts),
                            object_label=label,
                            strategy=short,
                            seed=int(seed),
                            overrides=tuple(combo),
                            offset=offset,
                            yaw=yaw,
                            scale=scale,
                            scenario_yaml=yaml_dump_typed(scenario),
                            invalid=invalid,
                        )
                    )
    if cases and all(c.invalid for c in cases):
        raise ScenarioError(f"case {cases[0].case_id}: {cases[0].invalid}")
    ids = [c.case_id for c in cases]
    if len(set(ids)) != len(ids):
        raise ScenarioError("two cases of the sweep got the same name")
    return cases


# ---- running ---------------------------------------------------------------
def _case_status(case_dir: Path) -> dict | None:
    try:
        return json.loads((case_dir / "case.json").read_text())
    except (OSError, ValueError):
        return None


def _is_finished(case_dir: Path, case: Case) -> bool:
    status = _case_status(case_dir)
    if status is None or status.get("status") != "done":
        return False
    try:
        recorded = (case_dir / "scenario.yaml").read_text()
    except OSError:
        return False
    if recorded == case.scenario_yaml:
        return True
    # The same scenario written by another version (e.g. a field added
    # since, at its default), or from a checkout in another folder, is
    # still the same case.
    try:
        return _same_scenario(
            load_scenario(recorded), load_scenario(case.scenario_yaml)
        )
    except ValueError:
        return False


def _same_scenario(a, b) -> bool:
    """Whether two scenarios run the same: equal, or equal but for
    ``base_dir``, which only resolves a relative mesh path (a sweep's cases
    hold absolute ones)."""
    if a == b:
        return True
    relative_mesh = (
        a.object.shape == "mesh" and not Path(a.object.path or "").is_absolute()
    )
    return not relative_mesh and dc.replace(a, base_dir=b.base_dir) == b


def run_case(case_dir: str) -> dict:
    """Runs the case in ``case_dir`` (its ``scenario.yaml``) and writes
    ``case.json``. An exception is recorded, not raised. Returns the status."""
    global _case_running
    if _worker_stopping:
        _exit_stopped_worker()
    case_dir = Path(case_dir)
    (case_dir / "case.json").unlink(missing_ok=True)
    start = time.perf_counter()
    status = {"case_id": case_dir.name, "status": "done", "error": None}
    try:
        scenario = load_scenario(case_dir / "scenario.yaml")
        _case_running = True
        run(scenario, case_dir, meshcat=None, progress=False)
    except Exception as e:
        status.update(status="failed", error=f"{type(e).__name__}: {first_line(e)}")
    except KeyboardInterrupt:
        if _worker_stopping:  # a sweep worker's Ctrl-C or SIGTERM
            _exit_stopped_worker()
        raise
    finally:
        _case_running = False
    status["wall_time_s"] = time.perf_counter() - start
    write_text_atomic(case_dir / "case.json", json.dumps(status, indent=1))
    return status


def _record_not_run(case_dir: Path, reason: str) -> None:
    """case.json of a case that cannot run (its scenario is invalid)."""
    status = {
        "case_id": case_dir.name,
        "status": "failed",
        "error": f"not run: {reason}",
        "wall_time_s": 0.0,
    }
    write_text_atomic(case_dir / "case.json", json.dumps(status, indent=1))


def _single_thread_env() -> dict:
    return {
        name: "1"
        for name in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")
    }


class _Bar:
    """tqdm over cases with done / running / failed; quiet off a terminal."""

    def __init__(self, total: int, enabled: bool):
        from tqdm import tqdm

        self._bar = tqdm(
            total=total,
            unit="case",
            disable=not (enabled and sys.stderr.isatty()),
            dynamic_ncols=True,
        )
        self.done = self.failed = self.running = 0
        self._show()

    def _show(self):
        self._bar.set_postfix(
            done=self.done, running=self.running, failed=self.failed, refresh=True
        )

    def started(self, n: int = 1):
        self.running += n
        self._show()

    def finished(self, status: dict):
        self.running -= 1
        if status["status"] == "done":
            self.done += 1
        else:
            self.failed += 1
        self._bar.update(1)
        self._show()

    def close(self):
        self._bar.close()


# In a worker process: whether a case is running, and whether it is stopping
# (see _stop_worker_run).
_case_running = False
_worker_stopping = False


def _stop_worker_run(signum, frame):
    """A worker's SIGINT / SIGTERM: the first one stops the running case the
    way Ctrl-C stops ``explore`` (the run writes what it learned, with its
    stop reason); later ones are ignored so that the writing completes (on
    Ctrl-C in a terminal a worker gets SIGINT and then the sweep's SIGTERM)."""
    global _worker_stopping
    first = not _worker_stopping
    _worker_stopping = True
    if not first or not _case_running:
        return  # between cases: run_case ends the worker before the next
    message = "SIGTERM" if signum == signal.SIGTERM else ""
    request_stop(message)  # in case this KeyboardInterrupt is lost
    raise KeyboardInterrupt(message)


def _exit_stopped_worker() -> None:
    """Ends a sweep worker that was stopped, once its case has written what
    it learned. Left alone it would go on: the executor's worker loop
    survives the KeyboardInterrupt and takes the next case queued for it,
    also after the sweep itself has gone (seen 2026-12-22: after a PR2
    sweep's SIGTERM its two workers ran the queued cases for 30 min)."""
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(1)


def _init_worker() -> None:
    signal.signal(signal.SIGINT, _stop_worker_run)
    signal.signal(signal.SIGTERM, _stop_worker_run)


def _run_local(dirs: list[str], workers: int, bar: _Bar) -> None:
    """Runs the cases on ``workers`` fresh processes, one BLAS thread each.

    Stopped (Ctrl-C, or SIGTERM through the CLI), it cancels the cases not
    started and stops the running ones at once: each writes its partial
    run.json (stop reason "interrupted" or "terminated (SIGTERM)") and no
    case.json, so the next invocation runs it again.
    """
    os.environ.update(_single_thread_env())
    if workers <= 1:
        for d in dirs:
            bar.started()
            bar.finished(run_case(d))
        return
    # "spawn": no forked copy of this process's pydrake or BLAS state.
    context = multiprocessing.get_context("spawn")
    with cf.ProcessPoolExecutor(
        max_workers=workers, mp_context=context, initializer=_init_worker
    ) as pool:
        pending = {pool.submit(run_case, d) for d in dirs}
        bar.started(min(workers, len(dirs)))
        try:
            while pending:
                finished, pending = cf.wait(pending, return_when=cf.FIRST_COMPLETED)
                for future in finished:
                    bar.finished(future.result())
                    if bar.running < min(workers, len(pending)):
                        bar.started()
        except BaseException:
            for future in pending:
                future.cancel()
            # The running cases would otherwise go on to their end (a
            # SIGTERM reaches this process only): stop them now.
            for child in multiprocessing.active_children():
                child.terminate()
            raise


def _run_ray(dirs: list[str], address: str, workers: int, bar: _Bar) -> None:
    """Runs the cases as Ray tasks (``address`` "local" starts a local Ray).

    Each task reads and writes its case folder, so on a cluster of several
    machines every node must see the sweep directory at the same path (a
    shared filesystem).
    """
    try:
        import ray
    except ImportError:
        raise RuntimeError("--ray-address needs Ray: pip install -e '.[ray]'") from None
    env = {"env_vars": _single_thread_env()}
    if address == "local":
        ray.init(
            num_cpus=workers,
            include_dashboard=False,
            runtime_env=env,
            logging_level="ERROR",
            log_to_driver=False,
        )
    else:
        ray.init(address=address, runtime_env=env, logging_level="ERROR")
    try:
        task = ray.remote(num_cpus=1)(run_case)
        pending = [task.remote(d) for d in dirs]
        bar.started(min(workers, len(dirs)))
        while pending:
            finished, pending = ray.wait(pending, num_returns=1)
            bar.finished(ray.get(finished[0]))
            if bar.running < min(workers, len(pending)):
                bar.started()
    finally:
        ray.shutdown()


def run_sweep(
    spec_path: str | Path,
    out: str | Path,
    *,
    workers: int | None = None,
    ray_address: str | None = None,
    extra_set: list[str] | tuple = (),
    progress: bool = True,
) -> dict:
    """Runs every unfinished case of a sweep and writes the report.

    Cases already finished with the same scenario are skipped; incomplete,
    failed and changed ones run (again). Returns :func:`report`'s summary.
    """
    spec, base_dir = load_sweep_spec(spec_path)
    cases = expand_cases(spec, base_dir, extra_set)
    workers = workers or os.cpu_count() or 1
    if workers < 1:
        raise ValueError(f"--workers must be at least 1, got {workers}")
    out = Path(out)
    cases_dir = out / "cases"
    cases_dir.mkdir(parents=True, exist_ok=True)
    index = {
        "name": spec.name,
        "spec": str(Path(spec_path).resolve()),
        "extra_set": list(extra_set),
        "cases": [
            {k: v for k, v in dc.asdict(c).items() if k != "scenario_yaml"}
            for c in cases
        ],
    }
    write_text_atomic(out / "sweep.json", json.dumps(index, indent=1))
    todo, invalid = [], []
    for case in cases:
        case_dir = cases_dir / case.case_id
        if _is_finished(case_dir, case):
            continue
        case_dir.mkdir(exist_ok=True)
        write_text_atomic(case_dir / "scenario.yaml", case.scenario_yaml)
        if case.invalid:
            _record_not_run(case_dir, case.invalid)
            invalid.append(case)
            continue
        todo.append(str(case_dir))
    if progress:
        if invalid:
            print(
                f"Sweep '{spec.name}': {len(invalid)} case(s) cannot run and are "
                f"recorded as failed, e.g. {invalid[0].case_id}: {invalid[0].invalid}",
                flush=True,
            )
        print(
            f"Sweep '{spec.name}': {len(cases)} cases, "
            f"{len(cases) - len(todo) - len(invalid)} "
            f"already finished, {len(todo)} to run on "
            + (
                f"Ray ({ray_address})"
                if ray_address
                else f"{workers} process{'es' if workers > 1 else ''}"
            ),
            flush=True,
        )
    bar = _Bar(len(todo), progress)
    start = time.monotonic()
    try:
        if todo and ray_address:
            _run_ray(todo, ray_address, workers, bar)
        elif todo:
            _run_local(todo, workers, bar)
    finally:
        bar.close()
    if progress and todo:
        print(
            f"Ran {len(todo)} case{'s' if len(todo) > 1 else ''} in "
            f"{time.monotonic() - start:.0f} s of wall time",
            flush=True,
        )
    return report(out, progress=progress)


# ---- reporting -------------------------------------------------------------
def _curve(record: dict, key: str) -> list[tuple[float, float]]:
    """(travel, value) of the scored samples, ending with the final score."""
    rows = [
        (float(s["travel_m"]), float(s[key]))
        for s in record["samples"]
        if s.get(key) is not None
    ]
    final_key = {
        "uncertainty": "final_uncertainty",
        "hausdorff_m": "final_hausdorff_m",
        "p95_m": "final_p95_m",
        "mean_distance_m": "final_mean_distance_m",
        "coverage": "coverage",
    }[key]
    final = record["summary"].get(final_key)
    travel = float(record["summary"]["travel_m"])
    if final is not None and (not rows or travel > rows[-1][0]):
        rows.append((travel, float(final)))
    return rows


def _first_at_or_past(curve, travel: float):
    """The value of the first point at or past ``travel`` (None if none)."""
    for t, v in curve:
        if t >= travel - 1e-9:
            return v
    return None


def _travel_to_reach(curve, level: float):
    """Travel of the first point at or below ``level``; inf if never."""
    for t, v in curve:
        if v <= level:
            return t
    return math.inf


_KEYS = (
    ("U", "uncertainty"),
    ("hausdorff", "hausdorff_m"),
    ("p95", "p95_m"),
    ("mean", "mean_distance_m"),
    ("coverage", "coverage"),
)
# The curves drawn in a sweep's figures.
_PLOTTED = tuple(k for k in _KEYS if k[0] in ("U", "hausdorff", "p95", "coverage"))
# The shape scores of the final surface (coverage.shape_scores) in a row.
_SHAPE_KEYS = (
    "fscore_1cm",
    "fscore_2cm",
    "precision_2cm",
    "recall_2cm",
    "chamfer_m",
    "reachable_fraction",
)


def case_row(case: dict, case_dir: Path, records: dict | None = None) -> dict:
    """One summary.csv row: the case, its figures and its criteria; its
    run.json record goes into ``records[case_id]`` when given."""
    row = {
        "case_id": case["case_id"],
        "group": case["group"],
        "object": case["object_label"],
        "strategy": case["strategy"],
        "seed": case["seed"],
        "overrides": " ".join(case["overrides"]),
        "offset_x_m": case["offset"][0],
        "offset_y_m": case["offset"][1],
        "offset_z_m": case["offset"][2],
        "yaw_rad": case["yaw"],
        "scale": case["scale"],
    }
    status = _case_status(case_dir)
    row["status"] = "incomplete" if status is None else status["status"]
    row["error"] = None if status is None else status.get("error")
    record = None
    if row["status"] == "done":
        try:
            record = json.loads((case_dir / "run.json").read_text())
        except (OSError, ValueError) as e:
            row.update(status="failed", error=f"run.json unreadable: {e}")
    if record is None:
        return row
    if "coverage" not in record["summary"]:
        try:
            _add_coverage(record, case_dir)
        except Exception as e:  # its folder lacks what scoring needs: say so
            record["summary"]["coverage"] = None
            row["error"] = f"coverage not scored: {type(e).__name__}: {first_line(e)}"
    if records is not None:
        records[case["case_id"]] = record
    s = record["summary"]
    row.update(
        stop_reason=s.get("stop_reason"),
        travel_m=s.get("travel_m"),
        n_points=s.get("n_points"),
        contact_fraction=s.get("contact_fraction"),
        max_contact_force_n=s.get("max_contact_force_n"),
        force_limit_n=s.get("force_limit_n"),
    )
    curves = {name: _curve(record, key) for name, key in _KEYS}
    for name, _ in _KEYS:
        for travel in REPORT_TRAVELS:
            row[f"{name}_{travel:g}m"] = _first_at_or_past(curves[name], travel)
        row[f"{name}_end"] = curves[name][-1][1] if curves[name] else None
    for level in HAUSDORFF_LEVELS_M:
        row[f"travel_to_hausdorff_{100 * level:g}cm_m"] = _travel_to_reach(
            curves["hausdorff"], level
        )
    for level in UNCERTAINTY_LEVELS:
        row[f"travel_to_U_{level:g}_m"] = _travel_to_reach(curves["U"], level)
    for key in _SHAPE_KEYS:
        row[key] = s.get(key)
    row["wall_time_s"] = None if status is None else status.get("wall_time_s")
    row["realtime_factor"] = s.get("realtime_factor")
    faults = s.get("faults") or {}  # only runs with a fault switched on
    for key in ("max_effort_ratio", "gp_condition_number", "push_regain_contact_s"):
        if key in faults:
            row[key] = faults[key]
    sliding = s.get("contact_fraction") is not None
    if sliding:
        u1, u_end = row["U_1m"], row["U_end"]
        row["pass_contact"] = s["contact_fraction"] >= MIN_CONTACT_FRACTION
        row["pass_force"] = (
            s["max_contact_force_n"] <= MAX_FORCE_RATIO * s["force_limit_n"]
        )
        row["pass_u_drop"] = bool(
            u1 is not None and u_end is not None and u1 >= MIN_U_DROP * u_end
        )
        row["pass_coverage"] = bool(
            s.get("coverage") is not None and s["coverage"] >= MIN_COVERAGE
        )
        row["pass_shape"] = bool(
            s.get("fscore_2cm") is not None and s["fscore_2cm"] >= MIN_FSCORE_2CM
        )
        row["pass_all"] = all(row["pass_" + key] for key in CRITERIA)
    if s.get("normal_goals"):
        row.update(_normal_goal_figures(s["normal_goals"]))
    return row


def _add_coverage(record: dict, case_dir: Path) -> None:
    """Scores the coverage of a run recorded before coverage existed, from
    its folder (scenario.yaml, data.npz, surface.obj), into ``record``."""
    from drake_tactile.run import coverage_of_run

    coverage = coverage_of_run(case_dir, record)
    record["summary"].update(coverage.summary)
    for sample, value in zip(record["samples"], coverage.curve, strict=True):
        sample["coverage"] = value


def _normal_goal_figures(goals: list[dict]) -> dict:
    """The normal-finding columns of a case: goals found, the worst true
    angle to n_d and the worst travel over shortest path, and the pass."""
    found = [g for g in goals if g.get("found")]
    angles = [g["angle_error_deg"] for g in found]
    ratios = []
    for g in found:
        shortest, travel = g["shortest_path_m"], g["travel_m"]
        if shortest > 1e-9:
            ratios.append(travel / shortest)
        else:  # found where its search began
            ratios.append(1.0 if travel <= 1e-9 else math.inf)
    return {
        "goals_found": len(found),
        "goals": len(goals),
        "worst_goal_angle_deg": max(angles) if angles else None,
        "worst_goal_travel_ratio": max(ratios) if ratios else None,
        "pass_normal_goals": len(found) == len(goals)
        and all(a <= MAX_GOAL_ANGLE_DEG for a in angles)
        and all(r <= MAX_GOAL_TRAVEL_RATIO for r in ratios),
    }


def _fmt(value, spec=".3g"):
    if value is None:
        return "-"
    if isinstance(value, float) and math.isinf(value):
        return "not within budget"
    return format(value, spec)


def _median_iqr(values, spec=".3g", scale=1.0) -> str:
    v = np.array([scale * x for x in values if x is not None], dtype=float)
    if v.size == 0:
        return "-"
    q1, med, q3 = np.percentile(v, [25, 50, 75])
    return (
        f"{_fmt(float(med), spec)} [{_fmt(float(q1), spec)}, {_fmt(float(q3), spec)}]"
    )


def _travel_median(values) -> str:
    """Median travel to a level, "not within budget" where fewer than half
    of the cases reached it; with the count that did."""
    v = np.array([x for x in values if x is not None], dtype=float)
    if v.size == 0:
        return "-"
    reached = int(np.sum(np.isfinite(v)))
    med = float(np.median(v))  # inf counts as "above every finite value"
    return f"{_fmt(med, '.2f')} ({reached}/{v.size})"


def _rate(rows, key) -> str:
    values = [r[key] for r in rows if r.get(key) is not None]
    if not values:
        return "n/a"
    return f"{100 * sum(values) / len(values):.0f} % ({sum(values)}/{len(values)})"


def _write_csv(rows: list[dict], path: Path) -> None:
    columns: list[str] = []
    for row in rows:
        columns.extend(k for k in row if k not in columns)
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=columns, restval="")
        writer.writeheader()
        for row in rows:
            writer.writerow({k: "" if v is None else v for k, v in row.items()})
    os.replace(tmp, path)


def _summary_markdown(name: str, rows: list[dict]) -> str:
    done = [r for r in rows if r["status"] == "done"]
    failed = [r for r in rows if r["status"] == "failed"]
    lines = [
        f"# Sweep `{name}`",
        "",
        f"{len(rows)} cases: {len(done)} done, {len(failed)} failed, "
        f"{len(rows) - len(done) - len(failed)} not finished. Figures are "
        "median [interquartile range] over the finished cases of a group; "
        "travel to a level is the median travel to its first crossing, "
        'with how many cases reached it ("not within budget" when fewer '
        "than half did).",
        "",
    ]
    sliding = [r for r in done if r.get("pass_all") is not None]
    if sliding:
        worst = max(
            sliding, key=lambda r: r["max_contact_force_n"] / r["force_limit_n"]
        )
        lines += [
            "## Robustness criteria (sliding cases)",
            "",
            "| criterion | pass rate |",
            "|---|---|",
            *[
                f"| {text} | {_rate(sliding, 'pass_' + key)} |"
                for key, text in CRITERIA.items()
            ],
            f"| all {len(CRITERIA)} | {_rate(sliding, 'pass_all')} |",
            "",
            f"Largest force: {worst['max_contact_force_n']:.2f} N "
            f"({worst['max_contact_force_n'] / worst['force_limit_n']:.2f}x the "
            f"limit) in `{worst['case_id']}`.",
            "",
        ]
    finding = [r for r in done if r.get("pass_normal_goals") is not None]
    if finding:
        lines += _normal_finding_lines(finding)
    groups: dict[str, list[dict]] = {}
    for r in done:
        groups.setdefault(r["group"], []).append(r)
    if groups:
        lines += [
            "## Per group",
            "",
            "| group | n | travel [m] | points | contact [%] | max force [N] "
            "| U at 1 m | U at end | Hausdorff at end [cm] | p95 at end [cm] "
            "| mean at end [cm] | coverage [%] | F-score 2 cm | Chamfer [cm] "
            "| real-time factor | all criteria |",
            "|" + "---|" * 16,
        ]
        for group, rs in groups.items():
            lines.append(
                f"| {group} | {len(rs)} | {_median_iqr([r['travel_m'] for r in rs])} "
                f"| {_median_iqr([r['n_points'] for r in rs], '.0f')} "
                f"| {_median_iqr([r['contact_fraction'] for r in rs], '.0f', 100)} "
                f"| {_median_iqr([r['max_contact_force_n'] for r in rs])} "
                f"| {_median_iqr([r['U_1m'] for r in rs])} "
                f"| {_median_iqr([r['U_end'] for r in rs])} "
                f"| {_median_iqr([r['hausdorff_end'] for r in rs], '.3g', 100)} "
                f"| {_median_iqr([r['p95_end'] for r in rs], '.3g', 100)} "
                f"| {_median_iqr([r['mean_end'] for r in rs], '.3g', 100)} "
                f"| {_median_iqr([r['coverage_end'] for r in rs], '.0f', 100)} "
                f"| {_median_iqr([r['fscore_2cm'] for r in rs], '.2f')} "
                f"| {_median_iqr([r['chamfer_m'] for r in rs], '.2f', 100)} "
                f"| {_median_iqr([r['realtime_factor'] for r in rs])} "
                f"| {_rate(rs, 'pass_all')} |"
            )
        lines += [
            "",
            "## Figures at fixed travel (median [IQR])",
            "",
            "| group | "
            + " | ".join(f"U at {t:g} m" for t in REPORT_TRAVELS)
            + " | "
            + " | ".join(f"Hausdorff at {t:g} m [cm]" for t in REPORT_TRAVELS)
            + " | "
            + " | ".join(f"coverage at {t:g} m [%]" for t in REPORT_TRAVELS)
            + " |",
            "|" + "---|" * (1 + 3 * len(REPORT_TRAVELS)),
        ]
        for group, rs in groups.items():
            u = [_median_iqr([r[f"U_{t:g}m"] for r in rs]) for t in REPORT_TRAVELS]
            h = [
                _median_iqr([r[f"hausdorff_{t:g}m"] for r in rs], ".3g", 100)
                for t in REPORT_TRAVELS
            ]
            c = [
                _median_iqr([r[f"coverage_{t:g}m"] for r in rs], ".0f", 100)
                for t in REPORT_TRAVELS
            ]
            lines.append(f"| {group} | " + " | ".join(u + h + c) + " |")
        hk = [f"travel_to_hausdorff_{100 * v:g}cm_m" for v in HAUSDORFF_LEVELS_M]
        uk = [f"travel_to_U_{v:g}_m" for v in UNCERTAINTY_LEVELS]
        lines += [
            "",
            "## Travel needed [m]",
            "",
            "| group | "
            + " | ".join(f"Hausdorff {100 * v:g} cm" for v in HAUSDORFF_LEVELS_M)
            + " | "
            + " | ".join(f"U {v:g}" for v in UNCERTAINTY_LEVELS)
            + " |",
            "|" + "---|" * (1 + len(hk) + len(uk)),
        ]
        for group, rs in groups.items():
            cells = [_travel_median([r[k] for r in rs]) for k in hk + uk]
            lines.append(f"| {group} | " + " | ".join(cells) + " |")
    if failed:
        lines += ["", "## Failed cases", ""]
        lines += [f"- `{r['case_id']}`: {r['error']}" for r in failed]
    return "\n".join(lines) + "\n"


def _normal_finding_lines(rows: list[dict]) -> list[str]:
    """The normal-finding section of summary.md: the rate and worst cases."""
    lines = [
        "## Normal finding",
        "",
        "| criterion | pass rate |",
        "|---|---|",
        f"| every goal found, true normal within {MAX_GOAL_ANGLE_DEG:g} deg of "
        f"n_d, travel within {MAX_GOAL_TRAVEL_RATIO:g}x the shortest true path "
        f"| {_rate(rows, 'pass_normal_goals')} |",
        "",
    ]
    missed = [r for r in rows if r["goals_found"] < r["goals"]]
    if missed:
        lines.append(
            "Goals not found: "
            + ", ".join(
                f"`{r['case_id']}` ({r['goals_found']}/{r['goals']})" for r in missed
            )
            + "."
        )
    for key, what, unit in (
        ("worst_goal_angle_deg", "Largest true angle to n_d", " deg"),
        ("worst_goal_travel_ratio", "Largest travel over shortest path", "x"),
    ):
        scored = [r for r in rows if r[key] is not None]
        if scored:
            worst = max(scored, key=lambda r, key=key: r[key])
            median = _median_iqr([r[key] for r in scored])
            lines.append(
                f"{what}: {_fmt(worst[key])}{unit} in `{worst['case_id']}` "
                f"(median [IQR] over the cases: {median})."
            )
    return [*lines, ""]


def _plot_object(label: str, curves_by_group: dict, path: Path) -> None:
    """U, Hausdorff, p95 and coverage against travel: median and IQR band
    per group."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    panels = (
        ("U", "uncertainty measure U (8)", 1.0, True),
        ("hausdorff", "Hausdorff distance [cm]", 100.0, False),
        ("p95", "95th percentile error [cm]", 100.0, False),
        ("coverage", "coverage of the reachable surface [%]", 100.0, False),
    )
    fig, axes = plt.subplots(1, 4, figsize=(18, 4))
    for ax, (name, ylabel, scale, log) in zip(axes, panels, strict=True):
        for group, cases in curves_by_group.items():
            curves = [c[name] for c in cases if c[name]]
            if not curves:
                continue
            end = max(c[-1][0] for c in curves)
            grid = np.linspace(0.0, end, 200)
            values = np.full((len(curves), grid.size), np.nan)
            for i, c in enumerate(curves):
                t = np.array([p[0] for p in c])
                v = np.array([p[1] for p in c])
                # The last value at or before each grid travel, within the run.
                k = np.searchsorted(t, grid, side="right") - 1
                ok = (k >= 0) & (grid <= t[-1] + 1e-9)
                values[i, ok] = scale * v[k[ok]]
            enough = np.sum(np.isfinite(values), axis=0) * 2 >= len(curves)
            if not np.any(enough):
                continue
            q1, med, q3 = np.nanpercentile(values[:, enough], [25, 50, 75], axis=0)
            # Few scored points (point probing): mark the medians.
            sparse = np.mean([len(c) for c in curves]) < 10
            (line,) = ax.plot(
                grid[enough],
                med,
                marker="o" if sparse else None,
                markevery=max(1, int(np.sum(enough)) // 20) if sparse else None,
                markersize=3,
                label=f"{group} (n={len(curves)})",
            )
            ax.fill_between(grid[enough], q1, q3, color=line.get_color(), alpha=0.2)
        if log:
            ax.set_yscale("log")
        ax.set_xlabel("travel length [m]")
        ax.set_ylabel(ylabel)
        ax.grid(True, alpha=0.3)
    axes[0].legend(fontsize=7)
    fig.suptitle(f"{label}: median and interquartile range over cases")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def load_sweep_index(out: str | Path) -> dict:
    """The index (``sweep.json``) of the sweep written to ``out``: its name
    and cases. Raises FileNotFoundError, with a one-line message, when
    ``out`` holds no sweep."""
    out = Path(out)
    try:
        return json.loads((out / "sweep.json").read_text())
    except (OSError, ValueError):
        raise FileNotFoundError(f"no sweep in {out} (sweep.json missing)") from None


def report(out: str | Path, *, progress: bool = True) -> dict:
    """Rebuilds summary.csv, summary.md and the figures from the finished
    cases of the sweep in ``out``. Returns {"rows": [...], "n_done": ...}."""
    out = Path(out)
    index = load_sweep_index(out)
    rows, curves, records = [], {}, {}
    for case in index["cases"]:
        case_dir = out / "cases" / case["case_id"]
        row = case_row(case, case_dir, records)
        rows.append(row)
        if row["status"] == "done":
            record = records[case["case_id"]]
            curves.setdefault(case["object_label"], {}).setdefault(
                " / ".join(case["group"].split(" / ")[1:]) or case["group"], []
            ).append({name: _curve(record, key) for name, key in _PLOTTED})
    _write_csv(rows, out / "summary.csv")
    write_text_atomic(out / "summary.md", _summary_markdown(index["name"], rows))
    figures = []
    for label, by_group in curves.items():
        path = out / f"figure_{_slug(label)}.png"
        _plot_object(label, by_group, path)
        figures.append(path)
    n_done = sum(r["status"] == "done" for r in rows)
    n_failed = sum(r["status"] == "failed" for r in rows)
    if progress:
        sliding = [r for r in rows if r.get("pass_all") is not None]
        passed = sum(r["pass_all"] for r in sliding)
        crit = f"; all criteria met in {passed}/{len(sliding)}" if sliding else ""
        print(
            f"{n_done} done, {n_failed} failed of {len(rows)} cases{crit}. "
            f"Wrote {out.resolve()}/summary.csv, summary.md and "
            f"{len(figures)} figure(s)",
            flush=True,
        )
    return {
        "rows": rows,
        "n_done": n_done,
        "n_failed": n_failed,
        "figures": [str(p) for p in figures],
    }
