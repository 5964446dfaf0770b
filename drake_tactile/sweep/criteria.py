"""The robustness criteria and one case's row of figures (:func:`case_row`),
read from the case's ``run.json``."""

import json
import math
from pathlib import Path

from drake_tactile.scenario import (
    first_line,
)
from drake_tactile.sweep.cases import _case_status

__all__ = [
    "CRITERIA",
    "MAX_FORCE_RATIO",
    "MAX_GOAL_ANGLE_DEG",
    "MAX_GOAL_TRAVEL_RATIO",
    "MAX_REST_DISPLACEMENT_M",
    "MAX_PUSH_DIRECTION_DEG",
    "MAX_PUSH_DISTANCE_ERROR",
    "MAX_PUSH_ROTATION_DEG",
    "MAX_REST_ROTATION_DEG",
    "MIN_CONTACT_FRACTION",
    "MIN_COVERAGE",
    "MIN_FSCORE_2CM",
    "MIN_U_DROP",
    "REPORT_TRAVELS",
    "case_row",
]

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


# A free object (object.free) counts as left in place when its centre of
# mass moved at most this far and it turned at most this much in the run.
MAX_REST_DISPLACEMENT_M = 0.005


MAX_REST_ROTATION_DEG = 2.0


# A push (scenario.push) passes when the object moved along -n_d within
# this share of the commanded distance, its displacement within this angle
# of -n_d, it turned less than this, and the largest contact force stayed
# within MAX_FORCE_RATIO of the push's limit.
MAX_PUSH_DISTANCE_ERROR = 0.2


MAX_PUSH_DIRECTION_DEG = 15.0


MAX_PUSH_ROTATION_DEG = 15.0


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
    "final_length_scale_m",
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
    if s.get("object_motion"):
        row.update(_motion_figures(s["object_motion"]))
    if s.get("push"):
        row.update(_push_figures(s["push"]))
    elif (record.get("scenario", {}).get("push") or {}).get("distance", 0) > 0:
        # A push was asked for, but the run ended before its last goal.
        row.update(push_end=f"no push ({s.get('stop_reason')})", pass_push=False)
        for key in _PUSH_KEYS:
            row[key] = None
    return row


_PUSH_KEYS = (
    "push_object_along_m",
    "push_direction_error_deg",
    "push_rotation_deg",
    "push_max_force_n",
    "push_contact_held",
)


def _push_figures(push: dict) -> dict:
    """A push's columns and its pass (MAX_PUSH_* above); a push that never
    moved a free object fails."""
    along, angle = push.get("object_along_push_m"), push.get("direction_error_deg")
    turned, distance = push.get("object_rotation_deg"), push["commanded_distance_m"]
    moved = along is not None and angle is not None
    return {
        "push_end": push["end_reason"],
        "push_object_along_m": along,
        "push_direction_error_deg": angle,
        "push_rotation_deg": turned,
        "push_max_force_n": push["max_force_n"],
        "push_contact_held": push["contact_held"],
        "pass_push": bool(
            moved
            and abs(along - distance) <= MAX_PUSH_DISTANCE_ERROR * distance
            and angle <= MAX_PUSH_DIRECTION_DEG
            and turned < MAX_PUSH_ROTATION_DEG
            and push["max_force_n"] <= MAX_FORCE_RATIO * push["force_limit_n"]
        ),
    }


def _motion_figures(motion: dict) -> dict:
    """A free object's columns: how far it moved and turned, and whether it
    stayed within MAX_REST_DISPLACEMENT_M and MAX_REST_ROTATION_DEG."""
    moved, turned = motion["max_displacement_m"], motion["max_rotation_deg"]
    return {
        "object_max_displacement_m": moved,
        "object_max_rotation_deg": turned,
        "object_final_distance_m": motion["final_distance_m"],
        "object_at_rest": moved <= MAX_REST_DISPLACEMENT_M
        and turned <= MAX_REST_ROTATION_DEG,
    }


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
