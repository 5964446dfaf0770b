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

The package, along its concepts: :mod:`~drake_tactile.sweep.spec` (the spec
and its validation), :mod:`~drake_tactile.sweep.cases` (case expansion),
:mod:`~drake_tactile.sweep.execute` (local and Ray execution),
:mod:`~drake_tactile.sweep.criteria` (the criteria and a case's row),
:mod:`~drake_tactile.sweep.report` (the report) and
:mod:`~drake_tactile.sweep.compare` (two sweeps side by side).
"""

from drake_tactile.sweep.cases import Case, expand_cases
from drake_tactile.sweep.compare import compare_sweeps
from drake_tactile.sweep.criteria import CRITERIA, case_row
from drake_tactile.sweep.execute import run_sweep
from drake_tactile.sweep.report import load_sweep_index, report
from drake_tactile.sweep.spec import (
    PlacementRange,
    SizeRange,
    SweepSpec,
    load_sweep_spec,
)

__all__ = [
    "CRITERIA",
    "Case",
    "PlacementRange",
    "SizeRange",
    "SweepSpec",
    "case_row",
    "compare_sweeps",
    "expand_cases",
    "load_sweep_index",
    "load_sweep_spec",
    "report",
    "run_sweep",
]
