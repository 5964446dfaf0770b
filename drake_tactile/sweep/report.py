"""The sweep report: ``summary.csv``, ``summary.md`` and one figure per
object, from the finished cases (:func:`report`)."""

import csv
import json
import math
import os
from pathlib import Path

import numpy as np

from drake_tactile.run import write_text_atomic
from drake_tactile.sweep.cases import _slug
from drake_tactile.sweep.criteria import (
    _PLOTTED,
    CRITERIA,
    HAUSDORFF_LEVELS_M,
    MAX_FORCE_RATIO,
    MAX_GOAL_ANGLE_DEG,
    MAX_GOAL_TRAVEL_RATIO,
    MAX_PUSH_DIRECTION_DEG,
    MAX_PUSH_DISTANCE_ERROR,
    MAX_PUSH_ROTATION_DEG,
    MAX_REST_DISPLACEMENT_M,
    MAX_REST_ROTATION_DEG,
    REPORT_TRAVELS,
    UNCERTAINTY_LEVELS,
    _curve,
    case_row,
)

__all__ = [
    "load_sweep_index",
    "report",
]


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
    free = [r for r in done if r.get("object_at_rest") is not None]
    if free:
        lines += _free_object_lines(free)
    pushed = [r for r in done if r.get("pass_push") is not None]
    if pushed:
        lines += _push_lines(pushed)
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


def _free_object_lines(rows: list[dict]) -> list[str]:
    """The free-object section of summary.md: how often the object stayed
    put, per group, and the cases that moved it most."""
    lines = [
        "## Free objects",
        "",
        f"Left within {1000 * MAX_REST_DISPLACEMENT_M:g} mm and "
        f"{MAX_REST_ROTATION_DEG:g} deg: {_rate(rows, 'object_at_rest')}. "
        "The surface scores are against the object where it started.",
        "",
        "| group | n | left in place | largest displacement [mm] "
        "| largest rotation [deg] | distance at the end [mm] |",
        "|---|---|---|---|---|---|",
    ]
    groups: dict[str, list[dict]] = {}
    for r in rows:
        groups.setdefault(r["group"], []).append(r)
    for group, rs in groups.items():
        moved = [r["object_max_displacement_m"] for r in rs]
        turned = [r["object_max_rotation_deg"] for r in rs]
        final = [r["object_final_distance_m"] for r in rs]
        lines.append(
            f"| {group} | {len(rs)} | {_rate(rs, 'object_at_rest')} "
            f"| {_median_iqr(moved, '.3g', 1000)} | {_median_iqr(turned)} "
            f"| {_median_iqr(final, '.3g', 1000)} |"
        )
    worst = max(rows, key=lambda r: r["object_max_displacement_m"])
    lines += [
        "",
        f"Moved most: `{worst['case_id']}`, "
        f"{1000 * worst['object_max_displacement_m']:.1f} mm and "
        f"{worst['object_max_rotation_deg']:.1f} deg (stop: {worst['stop_reason']}).",
        "",
    ]
    return lines


def _push_lines(rows: list[dict]) -> list[str]:
    """The push section of summary.md: the pass rate, the figures and the
    cases that failed."""
    lines = [
        "## Push",
        "",
        "| criterion | pass rate |",
        "|---|---|",
        f"| moved within {100 * MAX_PUSH_DISTANCE_ERROR:g} % of the distance along "
        f"-n_d, within {MAX_PUSH_DIRECTION_DEG:g} deg of -n_d, turned less than "
        f"{MAX_PUSH_ROTATION_DEG:g} deg, force within {MAX_FORCE_RATIO:g}x the "
        f"push's limit | {_rate(rows, 'pass_push')} |",
        "",
    ]
    for key, what, spec, scale in (
        ("push_object_along_m", "Moved along -n_d [mm]", ".3g", 1000),
        ("push_direction_error_deg", "Angle to -n_d [deg]", ".3g", 1),
        ("push_rotation_deg", "Rotation [deg]", ".3g", 1),
        ("push_max_force_n", "Largest force [N]", ".3g", 1),
    ):
        values = [r[key] for r in rows if r[key] is not None]
        if values:
            lines.append(f"- {what}: {_median_iqr(values, spec, scale)}")
    failed = [r for r in rows if not r["pass_push"]]
    if failed:
        lines += [
            "",
            "Failed: "
            + ", ".join(f"`{r['case_id']}` ({r['push_end']})" for r in failed)
            + ".",
        ]
    return [*lines, ""]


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
