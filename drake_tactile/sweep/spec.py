"""The sweep spec: :class:`SweepSpec` (YAML, loaded with ``yaml_load_typed``
like a scenario, so unknown keys are errors) and its validation."""

import dataclasses as dc
import json
import math
from pathlib import Path

from pydrake.common.yaml import yaml_dump, yaml_load, yaml_load_typed

from drake_tactile.scenario import (
    ObjectConfig,
    ScenarioError,
    first_line,
)

__all__ = [
    "PlacementRange",
    "SWEEP_DIR",
    "SizeRange",
    "SweepSpec",
    "load_sweep_spec",
]

SWEEP_DIR = Path(__file__).resolve().parents[2] / "sweeps"


# Scenario strategies the `strategies` axis accepts, with short names.
_STRATEGY_ALIASES = {
    "greedy": "greedy",
    "global": "global",
    "frontier": "frontier",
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
