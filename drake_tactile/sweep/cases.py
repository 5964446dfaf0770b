"""A sweep's cases: the product of its axes, each object placed and sized by a
draw from the case's seed (the same for every strategy and override of that
seed), and the status a finished case left in its ``case.json``."""

import copy
import dataclasses as dc
import json
import re
import zlib
from pathlib import Path

import numpy as np
from pydrake.common.yaml import yaml_dump_typed

from drake_tactile.scenario import (
    ObjectConfig,
    PlacementError,
    ScenarioError,
    first_line,
    load_scenario,
    override_scenario,
    validate_scenario,
)
from drake_tactile.sweep.spec import _STRATEGY_ALIASES, SweepSpec

__all__ = [
    "Case",
    "expand_cases",
]

# Object parameters a size scale multiplies (lengths; a bowl's wall
# thickness stays what it is).
_SCALED_FIELDS = ("size", "radius", "height", "radii", "diameter")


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
