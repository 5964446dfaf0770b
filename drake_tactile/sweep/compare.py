"""Two sweeps of the same cases side by side: the judgement of a change.

A change to the loop is judged on a sweep run before and after it (the
project's rule: pass rate, median and worst case, from the same day).
:func:`compare_sweeps` pairs the finished cases of two sweep folders by
case id and writes, as Markdown,

- per sweep: the pass count of each robustness criterion and of all of them,
  the largest contact force (median and worst, with its case), the lowest
  contact fraction, U's fall from 1 m to the end, coverage, the F-score at
  2 cm and Hausdorff at the end, and,
  for fault runs, the commanded torque over the effort limit and the GP's
  condition number;
- paired over the common cases: in how many the second sweep is lower
  (force, Hausdorff) or higher (contact, U's fall), and the median paired
  difference, so that a shift of the whole distribution shows even where
  the pass counts tie;
- the cases whose pass or fail changed, criterion by criterion.

``drake-tactile sweep --compare BEFORE AFTER`` prints it.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from drake_tactile.sweep.criteria import CRITERIA, case_row
from drake_tactile.sweep.report import load_sweep_index

__all__ = ["compare_sweeps", "sweep_rows"]


def sweep_rows(out: str | Path) -> tuple[str, dict[str, dict]]:
    """(name, {case_id: summary row}) of the sweep in ``out``, from its
    cases' run.json files (as ``drake-tactile sweep --report`` reads them)."""
    out = Path(out)
    index = load_sweep_index(out)
    rows = {
        case["case_id"]: case_row(case, out / "cases" / case["case_id"])
        for case in index["cases"]
    }
    return index["name"], rows


def _u_fall(row: dict) -> float | None:
    u1, u_end = row.get("U_1m"), row.get("U_end")
    if u1 is None or u_end is None or u_end <= 0.0:
        return None
    return u1 / u_end


def _values(rows: list[dict], key) -> list[tuple[float, str]]:
    """(value, case_id) of the rows where ``key`` (a column or a function of
    the row) is known."""
    out = []
    for r in rows:
        v = key(r) if callable(key) else r.get(key)
        if v is not None:
            out.append((float(v), r["case_id"]))
    return out


def _count(rows: list[dict], key: str) -> str:
    known = [r[key] for r in rows if r.get(key) is not None]
    return f"{sum(known)}/{len(known)}" if known else "-"


def _median_and_extreme(pairs, unit, scale, spec, worst) -> str:
    if not pairs:
        return "-"
    v = np.array([p[0] for p in pairs]) * scale
    pick = int(np.argmax(v) if worst == "max" else np.argmin(v))
    return (
        f"{format(float(np.median(v)), spec)}{unit} "
        f"({'worst' if worst == 'max' else 'lowest'} "
        f"{format(float(v[pick]), spec)}{unit}, `{pairs[pick][1]}`)"
    )


def _figures(rows: list[dict]) -> list[tuple[str, str]]:
    """(label, text) of one sweep's figures over ``rows``."""
    sliding = [r for r in rows if r.get("pass_all") is not None]
    done = [r for r in rows if r["status"] == "done"]
    lines = [("cases finished", f"{len(done)}/{len(rows)}")]
    if sliding:
        lines.append((f"all {len(CRITERIA)} criteria", _count(sliding, "pass_all")))
        lines += [
            (text, _count(sliding, "pass_" + key)) for key, text in CRITERIA.items()
        ]
        lines += [
            (
                "largest contact force, median",
                _median_and_extreme(
                    _values(sliding, "max_contact_force_n"), " N", 1.0, ".2f", "max"
                ),
            ),
            (
                "contact after the first touch, median",
                _median_and_extreme(
                    _values(sliding, "contact_fraction"), " %", 100.0, ".1f", "min"
                ),
            ),
            (
                "U at 1 m / U at the end, median",
                _median_and_extreme(_values(sliding, _u_fall), "x", 1.0, ".1f", "min"),
            ),
        ]
    for label, key, unit, scale, spec in (
        ("coverage at the end, median", "coverage_end", " %", 100.0, ".1f"),
        ("F-score at 2 cm, median", "fscore_2cm", "", 1.0, ".2f"),
    ):
        pairs = _values(done, key)
        if pairs:
            lines.append((label, _median_and_extreme(pairs, unit, scale, spec, "min")))
    lines.append(
        (
            "Hausdorff at the end, median",
            _median_and_extreme(
                _values(done, "hausdorff_end"), " cm", 100.0, ".2f", "max"
            ),
        )
    )
    effort = _values(done, "max_effort_ratio")
    if effort:
        over = sum(v > 1.0 for v, _ in effort)
        lines.append(
            (
                "commanded torque / effort limit, median",
                _median_and_extreme(effort, "", 1.0, ".2f", "max")
                + f"; over a limit in {over}/{len(effort)}",
            )
        )
    condition = _values(done, "gp_condition_number")
    if condition:
        lines.append(
            ("GP condition number, max", f"{max(v for v, _ in condition):.3g}")
        )
    rtf = _values(done, "realtime_factor")
    if rtf:
        lines.append(
            ("real-time factor, median", f"{np.median([v for v, _ in rtf]):.2f}")
        )
    wall = _values(done, "wall_time_s")
    if wall:
        lines.append(
            ("sum of the cases' wall times", f"{sum(v for v, _ in wall):.0f} s")
        )
    return lines


# Paired figures: label, column (or function), unit, scale, format, and
# whether a lower value is the better one.
_PAIRED = (
    ("largest contact force", "max_contact_force_n", " N", 1.0, "+.2f", True),
    ("contact after the first touch", "contact_fraction", " %", 100.0, "+.1f", False),
    ("U at 1 m / U at the end", _u_fall, "x", 1.0, "+.2f", False),
    ("Hausdorff at the end", "hausdorff_end", " cm", 100.0, "+.2f", True),
    ("coverage at the end", "coverage_end", " %", 100.0, "+.1f", False),
    ("F-score at 2 cm", "fscore_2cm", "", 1.0, "+.3f", False),
)


def _paired_lines(before: dict, after: dict, common: list[str]) -> list[str]:
    lines = [
        "| paired over the common cases | better after | worse after | equal "
        "| median change (after - before) |",
        "|---|---:|---:|---:|---:|",
    ]
    for label, key, unit, scale, spec, lower_is_better in _PAIRED:
        diffs = []
        for case_id in common:
            b = _values([before[case_id]], key)
            a = _values([after[case_id]], key)
            if b and a:
                diffs.append(scale * (a[0][0] - b[0][0]))
        if not diffs:
            continue
        d = np.array(diffs)
        better = int(np.sum(d < 0) if lower_is_better else np.sum(d > 0))
        worse = int(np.sum(d > 0) if lower_is_better else np.sum(d < 0))
        lines.append(
            f"| {label} | {better} | {worse} | {len(d) - better - worse} "
            f"| {format(float(np.median(d)), spec)}{unit} |"
        )
    return lines if len(lines) > 2 else []


def _criterion_value(row: dict, key: str) -> str:
    if key == "contact":
        return f"{100 * row['contact_fraction']:.1f} %"
    if key == "force":
        return f"{row['max_contact_force_n']:.2f} N"
    if key == "coverage":
        value = row.get("coverage_end")
        return "-" if value is None else f"{100 * value:.1f} %"
    if key == "shape":
        value = row.get("fscore_2cm")
        return "-" if value is None else f"F {value:.2f}"
    fall = _u_fall(row)
    return "-" if fall is None else f"{fall:.1f}x"


def _changed_lines(before, after, common, names) -> list[str]:
    changed = []
    for case_id in common:
        b, a = before[case_id], after[case_id]
        for key, text in CRITERIA.items():
            pb, pa = b.get("pass_" + key), a.get("pass_" + key)
            if pb is None or pa is None or pb == pa:
                continue
            changed.append(
                f"| `{case_id}` | {text} "
                f"| {'pass' if pb else 'FAIL'} {_criterion_value(b, key)} "
                f"| {'pass' if pa else 'FAIL'} {_criterion_value(a, key)} |"
            )
    if not changed:
        return ["No case changed between pass and fail on any criterion."]
    return [
        "Cases that changed between pass and fail:",
        "",
        f"| case | criterion | {names[0]} | {names[1]} |",
        "|---|---|---|---|",
        *changed,
    ]


def compare_sweeps(before: str | Path, after: str | Path) -> str:
    """The Markdown comparison of two sweep folders (see the module doc).

    Raises:
        FileNotFoundError: a folder holds no sweep.
        ValueError: the two sweeps share no case.
    """
    name_b, rows_b = sweep_rows(before)
    name_a, rows_a = sweep_rows(after)
    common = [c for c in rows_b if c in rows_a]
    if not common:
        raise ValueError(
            f"the sweeps in {before} and {after} share no case id; "
            "compare two runs of the same spec"
        )
    names = (str(before), str(after))
    fb = _figures([rows_b[c] for c in common])
    fa = _figures([rows_a[c] for c in common])
    labels = {label: text for label, text in fb}
    after_text = {label: text for label, text in fa}
    only_b = len(rows_b) - len(common)
    only_a = len(rows_a) - len(common)
    title = f"`{name_b}`" if name_b == name_a else f"`{name_b}` and `{name_a}`"
    lines = [f"# Sweeps {title} compared: {len(common)} common cases", ""]
    if only_b or only_a:
        lines += [
            f"Left out: {only_b} case(s) only in {names[0]}, {only_a} only "
            f"in {names[1]}.",
            "",
        ]
    lines += [f"| | {names[0]} | {names[1]} |", "|---|---|---|"]
    for label in list(labels) + [k for k in after_text if k not in labels]:
        lines.append(
            f"| {label} | {labels.get(label, '-')} | {after_text.get(label, '-')} |"
        )
    both_done = [
        c
        for c in common
        if rows_b[c]["status"] == "done" and rows_a[c]["status"] == "done"
    ]
    paired = _paired_lines(rows_b, rows_a, both_done)
    if paired:
        lines += ["", *paired]
    lines += ["", *_changed_lines(rows_b, rows_a, both_done, names)]
    return "\n".join(lines) + "\n"
