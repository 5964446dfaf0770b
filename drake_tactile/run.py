"""Run one exploration: simulate, sample, score, and write the results.

``run(scenario, out_dir)`` reads top to bottom: build the diagram, advance
the simulator one GP tick at a time, log a sample per tick (with the surface
metrics whenever the estimator re-extracted the surface), stop at the travel
budget, the time budget or the uncertainty threshold, then write

- ``run.json``: the scenario, one sample per GP update, and a summary;
- ``surface.obj``: the final learned surface;
- ``data.npz``: the tactile points and their targets;
- ``surface.png``: the final learned surface in variance colours beside the
  true object, from two viewpoints;
- ``uncertainty.png`` and ``hausdorff.png``: U and the surface error against
  travel length (the paper's Fig. 3e/f);
- ``meshcat.html``: the Meshcat recording, when visualizing.
"""

from __future__ import annotations

import dataclasses as dc
import json
import math
import os
import shutil
import sys
import time
from pathlib import Path

import numpy as np
from pydrake.systems.analysis import Simulator

from drake_tactile.coverage import Reach, RunCoverage, reach_of, score_run
from drake_tactile.diagram import (
    build_exploration_diagram,
)
from drake_tactile.faults import nudge_moves
from drake_tactile.gpis import GPImplicitSurface, fit_length_scale
from drake_tactile.metrics import surface_error, surface_path_length, true_normal
from drake_tactile.probing import LIFT_COST, probing_bounds, run_point_probing
from drake_tactile.push import PushResult, run_push
from drake_tactile.robots.registry import get_robot
from drake_tactile.scenario import (
    PROBING_STRATEGIES,
    Scenario,
    first_line,
    load_scenario,
    scenario_object,
    scenario_to_dict,
    touched_part_radius,
)
from drake_tactile.scene import FREE_JOINT, FREE_START_FRAME
from drake_tactile.surface import (
    SurfaceMesh,
    covered_fraction,
    learned_surface,
    uncertainty_measure,
)
from drake_tactile.systems.sensor_faults import nudge_object
from drake_tactile.systems.visualizer import camera_pose, show_unlearned

__all__ = [
    "ObjectMotion",
    "Resume",
    "Sample",
    "coverage_of_run",
    "load_resume",
    "request_stop",
    "run",
]

# Chordal tolerance of the true object's mesh in surface.png [m].
SURFACE_PNG_CHORD = 3e-3
# The Meshcat button that ends a run cleanly.
STOP_BUTTON = "Stop"
# The tactile data and the samples, appended during the run (_RunLog).
TACTILE_LOG = "tactile_log.csv"
SAMPLES_LOG = "samples.jsonl"
# The scenario as run, written when a run starts (what --resume reads).
SCENARIO_FILE = "scenario.yaml"
# Surface-error sampling density while running (the final score uses the
# metrics module's denser default).
LOOP_SAMPLES_PER_M2 = 3e4
# The stop reason of a normal-finding run whose goals are all found.
ALL_FOUND = "all normals found"
# The stop reason of stop.covered_fraction.
LEARNED_SURFACE_COVERED = "learned surface covered"
# A free object's run ends when it has tilted this far [deg] (the floating
# joint's roll-pitch-yaw meet their singularity at 90), or its centre of
# mass has dropped below its support's top (off the support).
OBJECT_TILT_DEG = 60.0
OBJECT_FELL = "object fell off its support"
OBJECT_TIPPED = "object tipped over"


@dc.dataclass
class Sample:
    """One row of run.json's samples (one per GP update)."""

    time_s: float
    travel_m: float
    n_points: int
    uncertainty: float | None
    hausdorff_m: float | None
    p95_m: float | None
    mean_distance_m: float | None
    in_contact: bool
    contact_force_n: float
    acquisition: float | None = None
    goal_index: int | None = None
    # Share of the reachable true surface learned so far (coverage.py),
    # filled in when the run ends.
    coverage: float | None = None


class _RunLog:
    """Appends every new GP observation to ``tactile_log.csv`` (columns x,
    y, z [m], target (0 surface, 1 free space), t [s]) and every sample to
    ``samples.jsonl`` as the run goes, flushed each GP tick, so that even a
    killed process leaves what it had learned up to the last tick. A resumed
    run starts both files from what it resumes."""

    def __init__(self, path: Path, samples_path: Path, resume: Resume | None):
        self._file = open(path, "w")
        self._file.write("x_m,y_m,z_m,target,time_s\n")
        self._samples = open(samples_path, "w")
        self.rows = 0
        if resume is not None:
            self._write_rows(resume.points, resume.values, resume.time_s)
            for sample in resume.samples:
                self._samples.write(json.dumps(sample) + "\n")
        self._file.flush()
        self._samples.flush()

    def _write_rows(self, points, values, time_s: float) -> None:
        for p, v in zip(points, values, strict=True):
            self._file.write(f"{p[0]:.9g},{p[1]:.9g},{p[2]:.9g},{v:g},{time_s:.3f}\n")
        self.rows += len(points)

    def record(self, sample: Sample, gp) -> None:
        """The sample, and the model's observations not yet written."""
        self.catch_up(gp, sample.time_s)
        self._samples.write(json.dumps(dc.asdict(sample)) + "\n")
        self._samples.flush()

    def catch_up(self, gp, time_s: float) -> None:
        """Writes the model's observations not yet in the log: each tick,
        and once more when the loop ends, however it ended (an interrupt
        can land between a tick's step and its record)."""
        if gp.num_points > self.rows:
            self._write_rows(
                np.asarray(gp.points)[self.rows :],
                np.asarray(gp.values)[self.rows :],
                time_s,
            )
            self._file.flush()

    def close(self) -> None:
        self._file.close()
        self._samples.close()


def _continue_from(diagram, context, resume: Resume) -> None:
    """Sets a new run's context to go on from ``resume``: the GP's
    observations, the monitor's travel and peak force, the robot's state."""
    estimator = diagram.GetSubsystemByName("gp_estimator")
    estimator.set_observations(
        estimator.GetMyMutableContextFromRoot(context), resume.points, resume.values
    )
    monitor = diagram.GetSubsystemByName("monitor")
    first = resume.first_contact_time_s
    monitor.set_progress(
        monitor.GetMyMutableContextFromRoot(context),
        travel=resume.travel_m,
        max_contact_force=resume.max_contact_force_n,
        first_contact_time=np.nan if first is None else first - resume.time_s,
    )
    if resume.robot_state is not None:
        plant = diagram.GetSubsystemByName("plant")
        plant.SetPositionsAndVelocities(
            plant.GetMyMutableContextFromRoot(context), resume.robot_state
        )


def _finite_or_none(value):
    value = float(value)
    return value if math.isfinite(value) else None


class _Progress:
    """A tqdm bar over the travel budget on stderr (quiet when not a terminal)."""

    def __init__(self, enabled: bool, total: float):
        from tqdm import tqdm

        self._total = total
        self._bar = tqdm(
            total=total,
            bar_format="{l_bar}{bar}| {n:.2f}/{total:.1f} m [{elapsed}]{postfix}",
            disable=not (enabled and sys.stderr.isatty()),
            dynamic_ncols=True,
        )

    def update(self, travel: float, t: float, n: int, u) -> None:
        if self._bar.disable:
            return
        self._bar.n = min(travel, self._total)
        u_text = f"{u:.3f}" if u is not None else "-"
        self._bar.set_postfix_str(f"t={t:.1f} s points={n} U={u_text}")

    def close(self) -> None:
        self._bar.close()


@dc.dataclass
class Resume:
    """What an interrupted run left in its folder (:func:`load_resume`)."""

    # The GP's observations in order: (k, 3) points, (k,) targets.
    points: np.ndarray
    values: np.ndarray
    # run.json's (or samples.jsonl's) samples so far, as dicts.
    samples: list[dict]
    # The plant's state when the run stopped, or None (a killed run).
    robot_state: np.ndarray | None
    # Simulated time already run [s], travel [m], peak force [N].
    time_s: float
    travel_m: float
    max_contact_force_n: float
    # Time of the first contact [s] (in the run's clock), or None.
    first_contact_time_s: float | None


def load_resume(out_dir: str | Path) -> tuple[Scenario, Resume]:
    """The scenario and the state of the run in ``out_dir``, to go on with.

    Reads ``scenario.yaml`` (written when a run starts), then ``data.npz``
    and ``run.json`` when the run ended by itself, by Ctrl-C, SIGTERM or the
    Stop button (they hold the robot's last state too), else, when the logs
    hold more samples than run.json (a killed run, or one killed after a
    resume), ``tactile_log.csv`` and ``samples.jsonl``: the robot restarts
    from its start pose, the model and the travel go on. Raises ValueError
    (FileNotFoundError) naming what is missing.
    """
    out = Path(out_dir)
    if not (out / SCENARIO_FILE).exists():
        raise FileNotFoundError(f"nothing to resume in {out}: no {SCENARIO_FILE}")
    scenario = load_scenario(out / SCENARIO_FILE)
    if scenario.strategy.kind in PROBING_STRATEGIES:
        raise ValueError("point-probing runs cannot be resumed; run them again")
    if scenario.strategy.acquisition == "normal_finding":
        raise ValueError("normal-finding runs cannot be resumed (the goal order)")
    robot_state = None
    logged = []
    if (out / SAMPLES_LOG).exists():
        for line in (out / SAMPLES_LOG).read_text().splitlines():
            try:
                logged.append(json.loads(line))
            except ValueError:  # a line cut by the kill
                break
    record = None
    if (out / "run.json").exists() and (out / "data.npz").exists():
        record = json.loads((out / "run.json").read_text())
        if len(record["samples"]) < len(logged):
            record = None  # older than the logs
    if record is not None:
        samples, summary = record["samples"], record["summary"]
        with np.load(out / "data.npz") as data:
            points, values = data["points"], data["targets"]
            if "robot_state" in data:
                robot_state = data["robot_state"]
        first_contact = summary.get("first_contact_time_s")
        max_force = summary.get("max_contact_force_n") or 0.0
    else:
        samples = logged
        rows = np.zeros((0, 4))
        if (out / TACTILE_LOG).exists():
            text = (out / TACTILE_LOG).read_text().splitlines()[1:]
            rows = np.array(
                [
                    [float(v) for v in line.split(",")[:4]]
                    for line in text
                    if line.count(",") == 4
                ],
                dtype=float,
            ).reshape(-1, 4)
        # Keep the observations the last complete sample had.
        n = samples[-1]["n_points"] if samples else len(rows)
        points, values = rows[:n, :3], rows[:n, 3]
        contacts = [x["time_s"] for x in samples if x["in_contact"]]
        first_contact = contacts[0] if contacts else None
        max_force = max((x["contact_force_n"] for x in samples), default=0.0)
    if len(points) == 0:
        raise ValueError(f"nothing to resume in {out}: no tactile data")
    last = samples[-1] if samples else {"time_s": 0.0, "travel_m": 0.0}
    return scenario, Resume(
        points=np.asarray(points, dtype=float),
        values=np.asarray(values, dtype=float),
        samples=samples,
        robot_state=None if robot_state is None else np.asarray(robot_state),
        time_s=float(last["time_s"]),
        travel_m=float(last["travel_m"]),
        max_contact_force_n=float(max_force),
        first_contact_time_s=first_contact,
    )


# A stop asked for by a signal handler (the CLI's SIGTERM, a sweep worker's
# SIGINT / SIGTERM), with the KeyboardInterrupt message it raised. The
# handler's own KeyboardInterrupt can be lost: Python runs a handler between
# any two bytecodes, also inside a finalizer, whose exceptions are only
# printed (seen once on a PR2 sweep, whose two workers went on simulating).
# The loop raises it again at its next 5 Hz tick, in its own frame.
_stop_request: str | None = None


def request_stop(message: str = "") -> None:
    """Asks the running :func:`run` to stop at its next GP tick as Ctrl-C
    would (``message`` "SIGTERM": stop reason "terminated (SIGTERM)")."""
    global _stop_request
    _stop_request = message


def run(
    scenario: Scenario,
    out_dir: str | Path,
    *,
    meshcat=None,
    progress: bool = True,
    resume: Resume | None = None,
) -> dict:
    """Runs one exploration and writes its results to ``out_dir``.

    The steps: build the diagram (:class:`_Exploration`), step it one GP
    period at a time and sample each tick until a stop rule holds
    (:func:`_explore`), score the final surface (:func:`_final_scores`),
    summarise (:func:`_summary`) and write everything
    (:func:`_write_outputs`). An error or an interrupt during the loop is
    re-raised only once what was learned is written.

    With ``resume`` (:func:`load_resume`) it goes on from an interrupted
    run: the GP starts from its observations, the robot from its last state
    (when saved; else from the start pose), the travel, the samples and the
    simulated time continue, and the stop budgets count from the start of
    the first run. The controllers' own states (the IK's held reference,
    the limit-force integral, the strategy's last direction) start afresh,
    so a resumed run is close to, not identical with, an uninterrupted one.

    Returns the dict written to ``run.json``.
    """
    out = Path(out_dir)
    created = not out.exists()
    out.mkdir(parents=True, exist_ok=True)
    if scenario.strategy.kind in PROBING_STRATEGIES:
        return _run_probing(scenario, out)
    from pydrake.common.yaml import yaml_dump_typed

    write_text_atomic(out / SCENARIO_FILE, yaml_dump_typed(scenario))
    try:
        ex = _Exploration(scenario, out, meshcat, resume)
    except ValueError:  # e.g. an arm's start out of reach: leave no folder
        if created:
            shutil.rmtree(out, ignore_errors=True)
        raise
    loop = _explore(ex, out, meshcat, progress, resume)
    final = _final_scores(ex, loop.samples)
    record = {
        "scenario": scenario_to_dict(scenario),
        "samples": [dc.asdict(s) for s in loop.samples],
        "summary": _summary(ex, loop, final),
    }
    failure = _write_outputs(
        out,
        record,
        final.gp,
        final.mesh,
        meshcat,
        ex.obj,
        ex.robot_state(),
        final.coverage,
    )
    pending = loop.pending_error or final.pending_error
    if pending is not None:
        raise pending
    if failure is not None:
        raise failure
    return record


class _Exploration:
    """One run's diagram in its simulator, the true object, and how to read
    the diagram's exported ports and score a surface against the object."""

    def __init__(self, scenario: Scenario, out: Path, meshcat, resume):
        self.scenario = scenario
        self.obj = scenario_object(scenario)
        self.diagram = build_exploration_diagram(
            scenario, meshcat, scene_dir=out / "scene"
        )
        self.simulator = Simulator(self.diagram)
        self.context = self.simulator.get_mutable_context()
        self.t0 = 0.0 if resume is None else resume.time_s
        if resume is not None:
            _continue_from(self.diagram, self.context, resume)
        # With a push: the model as it was when the push began (the points
        # the push touches lie on an object it moves), else None.
        self.model_at_push = None
        self.free_joint = None
        if scenario.object.free:
            plant = self.diagram.GetSubsystemByName("plant")
            self.free_joint = (plant, plant.GetJointByName(FREE_JOINT))
            # The joint's world frame sits at the starting centre of mass.
            start = plant.GetFrameByName(FREE_START_FRAME)
            self.free_com = start.GetFixedPoseInBodyFrame().translation()
            # The centre of mass below the support's top: off the support.
            self.fall_depth = float(self.free_com[2] - self.obj.support_height)

    def model(self):
        """The GP model the run keeps: the diagram's, or with a push the one
        from when the push began (see ``model_at_push``)."""
        if self.model_at_push is not None:
            return self.model_at_push
        return self.port("gp_model")

    def object_coordinates(self):
        """A free object's six joint coordinates now, or None if welded."""
        if self.free_joint is None:
            return None
        plant, joint = self.free_joint
        plant_context = plant.GetMyContextFromRoot(self.context)
        return np.concatenate(
            [joint.get_translation(plant_context), joint.get_angles(plant_context)]
        )

    def port(self, name: str):
        return self.diagram.GetOutputPort(name).Eval(self.context)

    def robot_state(self):
        """The robot's state, or None from a broken simulation (the model
        is kept then, not the robot)."""
        try:
            return np.array(self.port("robot_state"))
        except Exception:
            return None

    def score(self, mesh, **density):
        """Surface error against the true object (the bowl: above z_limit)."""
        return surface_error(
            mesh,
            self.obj,
            ignore_support=True,
            z_min=self.scenario.strategy.z_limit,
            seed=self.scenario.seed,
            **density,
        )


@dc.dataclass
class ObjectMotion:
    """A free object's motion during the exploration, read at every GP tick
    (5 Hz): the largest displacement of its centre of mass [m] and rotation
    [deg] from where it started, and its pose at the end (the centre of
    mass's displacement and roll, pitch, yaw from the free joint). A push
    after it reports its own motion (summary.push)."""

    max_displacement_m: float = 0.0
    max_rotation_deg: float = 0.0
    final_displacement: list = dc.field(default_factory=lambda: [0.0, 0.0, 0.0])
    final_rpy_deg: list = dc.field(default_factory=lambda: [0.0, 0.0, 0.0])

    def update(self, q: np.ndarray) -> None:
        """Takes the free joint's six coordinates (xyz [m], rpy [rad])."""
        from pydrake.math import RollPitchYaw

        shift = np.asarray(q[:3], dtype=float)
        angle = RollPitchYaw(q[3:6]).ToRotationMatrix().ToAngleAxis().angle()
        self.max_displacement_m = max(
            self.max_displacement_m, float(np.linalg.norm(shift))
        )
        self.max_rotation_deg = max(self.max_rotation_deg, float(np.degrees(angle)))
        self.final_displacement = shift.tolist()
        self.final_rpy_deg = np.degrees(np.asarray(q[3:6], dtype=float)).tolist()

    def stop_reason(self, q: np.ndarray, fall_depth: float) -> str | None:
        """Why the run cannot go on with the object (the free joint's
        coordinates ``q``): it tipped over, or it fell off its support (its
        centre of mass ``fall_depth`` [m] below where it started, the
        support's top)."""
        roll, pitch = float(q[3]), float(q[4])
        if math.cos(roll) * math.cos(pitch) < math.cos(math.radians(OBJECT_TILT_DEG)):
            return OBJECT_TIPPED
        if q[2] < -fall_depth:
            return OBJECT_FELL
        return None

    def summary(self) -> dict:
        return {
            "max_displacement_m": self.max_displacement_m,
            "max_rotation_deg": self.max_rotation_deg,
            "final_displacement_m": self.final_displacement,
            "final_rpy_deg": self.final_rpy_deg,
            "final_distance_m": float(np.linalg.norm(self.final_displacement)),
            "sampled": "every GP tick",
        }


@dc.dataclass
class _LoopResult:
    """What :func:`_explore` gathered: the samples, why it stopped, the
    wall time it spent simulating and scoring, the normal-finding goal
    marks, and an error or interrupt to re-raise once all is written."""

    samples: list
    reason: str = "time budget"
    sim_wall: float = 0.0
    metric_wall: float = 0.0
    # Normal finding: (travel, contact point, time, acquisition) where each
    # goal began / ended; at an end the acquisition is the found goal's a.
    goal_marks: list = dc.field(default_factory=list)
    pending_error: BaseException | None = None
    # A free object's motion (object.free), else None.
    motion: ObjectMotion | None = None
    # The push after the last goal (scenario.push), else None.
    push: PushResult | None = None
    # Why a free object ends the run (ObjectMotion.stop_reason), else None.
    object_stop: str | None = None
    # The largest contact force before a push began (None: no push).
    explore_max_force: float | None = None


def _nudge_schedule(scenario: Scenario, t0: float):
    """The object nudge's step times after ``t0`` and its move per plant
    step (one equal move per step over ``faults.nudge_duration``)."""
    faults = scenario.faults
    if not faults.nudge_on():
        return [], np.zeros(3)
    times, step = nudge_moves(
        faults.nudge_offset,
        start=faults.nudge_time,
        duration=faults.nudge_duration,
        time_step=scenario.time_step,
    )
    return [float(t) for t in times if t >= t0], step


def _explore(ex: _Exploration, out: Path, meshcat, progress, resume) -> _LoopResult:
    """Steps the diagram one GP period at a time, samples each tick (the
    surface scored whenever the GP extracts a new one), logs it, and stops
    at the first stop rule that holds, an interrupt or an error."""
    global _stop_request
    scenario, context, stop = ex.scenario, ex.context, ex.scenario.stop
    _start_meshcat(scenario, meshcat)
    ex.simulator.Initialize()
    result = _LoopResult(
        samples=[] if resume is None else [Sample(**x) for x in resume.samples],
        motion=None if ex.free_joint is None else ObjectMotion(),
    )
    bar = _Progress(progress, stop.max_travel)
    log = _RunLog(out / TACTILE_LOG, out / SAMPLES_LOG, resume)
    nudges = _nudge_schedule(scenario, ex.t0)
    seen = {"version": 0, "goal": 0}
    _stop_request = None
    k = 0
    try:
        while True:
            if _stop_request is not None:
                raise KeyboardInterrupt(_stop_request)
            k += 1
            t_next = k * scenario.gp.update_period + 0.5 * scenario.time_step
            if ex.t0 + t_next > stop.max_sim_time + 1e-9:
                break
            _advance(ex, t_next, nudges, result)
            sample, u = _tick(ex, result, seen)
            bar.update(sample.travel_m, sample.time_s, sample.n_points, u)
            log.record(sample, ex.port("gp_model"))
            reason = result.object_stop or _stop_rule(
                scenario, sample, u, meshcat, seen.get("covered")
            )
            if reason == ALL_FOUND and scenario.push.on():
                # The exploration's own peak and model: the push reports its
                # own force, and what it touches lies on an object it moves.
                result.explore_max_force = float(ex.port("max_contact_force")[0])
                log.catch_up(ex.port("gp_model"), ex.t0 + float(context.get_time()))
                ex.model_at_push = ex.port("gp_model").copy()
                start = time.perf_counter()
                result.push = run_push(ex, meshcat, stop_check=_push_stop(meshcat))
                result.sim_wall += time.perf_counter() - start
                reason = f"push: {result.push.end_reason}"
            if reason is not None:
                result.reason = reason
                break
    except KeyboardInterrupt as e:  # Ctrl-C, or SIGTERM through the CLI
        result.pending_error = e
        result.reason = "terminated (SIGTERM)" if str(e) == "SIGTERM" else "interrupted"
    except Exception as e:
        if ex.free_joint is not None and "RpyFloatingMobilizer" in str(e):
            # The object turned through the joint's singularity between two
            # ticks: it has tipped over; the run ends as the rule above.
            result.reason = OBJECT_TIPPED
        else:
            result.pending_error = e
            result.reason = f"error: {type(e).__name__}: {first_line(e)}"
    finally:
        try:
            log.catch_up(ex.model(), ex.t0 + float(context.get_time()))
        except Exception:  # a broken simulation: the log keeps what it has
            pass
        log.close()
        if meshcat is not None:
            meshcat.DeleteButton(STOP_BUTTON)
    bar.close()
    return result


def _push_stop(meshcat):
    """What the push checks as it goes: an interrupt or SIGTERM's stop
    request (raised as in the loop), or Meshcat's Stop button."""

    def check() -> str | None:
        if _stop_request is not None:
            raise KeyboardInterrupt(_stop_request)
        if meshcat is not None and meshcat.GetButtonClicks(STOP_BUTTON) > 0:
            return "stopped by user"
        return None

    return check


def _start_meshcat(scenario: Scenario, meshcat) -> None:
    """Frames the scene, starts the recording and adds the stop button,
    which ends the run as the travel budget would (read every GP tick)."""
    if meshcat is None:
        return
    meshcat.SetCameraPose(*camera_pose(scenario))
    meshcat.StartRecording(set_visualizations_while_recording=True)
    meshcat.AddButton(STOP_BUTTON)


def _advance(ex: _Exploration, t_next: float, nudges, result: _LoopResult) -> None:
    """Advances the simulator to ``t_next``, moving the object at each of
    the nudge's step times on the way (``nudges``: the pending times and
    the move per step, from :func:`_nudge_schedule`)."""
    times, step = nudges
    start = time.perf_counter()
    while times and times[0] <= ex.t0 + t_next:
        ex.simulator.AdvanceTo(max(times.pop(0) - ex.t0, ex.context.get_time()))
        nudge_object(ex.diagram, ex.context, step)
    ex.simulator.AdvanceTo(t_next)
    result.sim_wall += time.perf_counter() - start


def _tick(ex: _Exploration, result: _LoopResult, seen: dict):
    """One GP tick's sample: the new surface scored if the GP extracted one
    (``seen`` holds the last surface version and goal index), the sample
    appended and the normal-finding goal marks kept. Returns the sample
    and U (None when not finite)."""
    errors = None
    version = int(ex.port("surface_version")[0])
    if version != seen["version"]:
        seen["version"] = version
        mesh = ex.port("surface_mesh")
        if not mesh.is_empty:
            start = time.perf_counter()
            errors = ex.score(mesh, samples_per_m2=LOOP_SAMPLES_PER_M2)
            result.metric_wall += time.perf_counter() - start
            if ex.scenario.stop.covered_fraction is not None:
                seen["covered"] = _learned_covered(ex.scenario, mesh, ex.model())
    u = _finite_or_none(ex.port("uncertainty")[0])
    sample = _sample(ex, errors, u)
    result.samples.append(sample)
    if result.motion is not None:
        q = ex.object_coordinates()
        result.motion.update(q)
        result.object_stop = result.motion.stop_reason(q, ex.fall_depth)
    mark = (sample.travel_m, np.array(ex.port("contact_point")), sample.time_s)
    if not result.goal_marks and sample.in_contact:
        result.goal_marks.append((*mark, None))
    if sample.goal_index != seen["goal"]:
        seen["goal"] = sample.goal_index
        result.goal_marks.append((*mark, sample.acquisition))
    return sample, u


def _learned_covered(scenario: Scenario, mesh, gp) -> float:
    """The share of the learned surface the robot has touched
    (surface.covered_fraction), for ``stop.covered_fraction``."""
    return covered_fraction(
        mesh,
        gp.points[gp.values == 0.0],
        scenario.strategy.frontier_radius,
        z_min=scenario.strategy.z_limit,
    )


def _sample(ex: _Exploration, errors, u) -> Sample:
    """The sample of the GP tick the diagram has just reached; ``errors``
    is the new surface's score, or None when the tick made none, and ``u``
    the GP's U (8) at the tick."""
    return Sample(
        time_s=round(ex.t0 + float(ex.context.get_time()), 6),
        travel_m=float(ex.port("travel")[0]),
        n_points=int(ex.port("num_points")[0]),
        uncertainty=u if errors is not None else None,
        hausdorff_m=_finite_or_none(errors.hausdorff) if errors else None,
        p95_m=_finite_or_none(errors.p95) if errors else None,
        mean_distance_m=_finite_or_none(errors.mean) if errors else None,
        in_contact=bool(ex.port("in_contact")[0] > 0.5),
        contact_force_n=float(np.linalg.norm(ex.port("contact_force"))),
        acquisition=_finite_or_none(ex.port("acquisition_value")[0]),
        goal_index=int(ex.port("goal_index")[0]),
    )


def _stop_rule(
    scenario: Scenario, sample: Sample, u, meshcat, covered=None
) -> str | None:
    """Why the run stops after ``sample``, or None to go on (the time
    budget is the loop's own); ``covered`` is the learned surface's touched
    share at the last extraction, when ``stop.covered_fraction`` is set."""
    if sample.travel_m >= scenario.stop.max_travel:
        return "travel budget"
    if u is not None and u < scenario.stop.min_uncertainty:
        return "uncertainty threshold"
    limit = scenario.stop.covered_fraction
    if limit is not None and covered is not None and covered >= limit:
        return LEARNED_SURFACE_COVERED
    if scenario.strategy.acquisition == "normal_finding" and sample.goal_index >= len(
        scenario.strategy.desired_normals
    ):
        return ALL_FOUND
    if meshcat is not None and meshcat.GetButtonClicks(STOP_BUTTON) > 0:
        return "stopped by user"
    return None


@dc.dataclass
class _FinalScores:
    """The final model, its surface (extracted once more at the scenario's
    resolution), U (8) and errors over it, the coverage, and what failed
    while scoring (the run keeps what was learned and says so)."""

    gp: object
    mesh: SurfaceMesh
    # The final surface's length scale (gp.refit_length_scales), or the
    # model's own.
    length_scale: float
    uncertainty: float | None = None
    errors: object = None
    coverage: RunCoverage | None = None
    failures: list = dc.field(default_factory=list)
    pending_error: BaseException | None = None


def refit_surface(scenario: Scenario, points, values, bounds):
    """The length scale of ``gp.refit_length_scales`` the data make most
    likely (gpis.fit_length_scale) and the learned surface of the GP at it
    over ``bounds`` (:func:`run_surface`): a run's final learned surface
    when the scenario has them."""
    gp = scenario.gp
    length_scale, _ = fit_length_scale(
        points,
        values,
        gp.refit_length_scales,
        noise_std=gp.noise_std,
        prior_mean=gp.prior_mean,
    )
    model = GPImplicitSurface(**{**gp.model_params(), "length_scale": length_scale})
    model.add(points, values)
    return length_scale, run_surface(scenario, model, bounds)


def run_surface(scenario: Scenario, gp, bounds) -> SurfaceMesh:
    """The learned surface of ``gp`` over ``bounds`` at the scenario's
    resolution, cut to the parts a contact came near for a sliding run
    (scenario.touched_part_radius)."""
    return learned_surface(
        gp,
        bounds,
        scenario.gp.surface_resolution,
        touched_part_radius=touched_part_radius(scenario),
    )


def _final_scores(ex: _Exploration, samples: list) -> _FinalScores:
    """Scores the final model; each sample gets the coverage it had."""
    scenario = ex.scenario
    gp = ex.model()
    final = _FinalScores(gp=gp, mesh=SurfaceMesh.empty(), length_scale=gp.length_scale)
    bounds = np.array([scenario.gp.workspace_lower, scenario.gp.workspace_upper])
    try:
        if ex.port("has_surface")[0] > 0.5:
            final.mesh = run_surface(scenario, final.gp, bounds)
        if not final.mesh.is_empty:
            final.uncertainty = uncertainty_measure(final.mesh)
        if scenario.gp.refit_length_scales and not final.mesh.is_empty:
            final.length_scale, final.mesh = refit_surface(
                scenario, final.gp.points, final.gp.values, bounds
            )
        if not final.mesh.is_empty:
            final.errors = ex.score(final.mesh)
    except Exception as e:  # keep what was learned; say what failed
        final.failures.append(f"final scoring: {type(e).__name__}: {first_line(e)}")
        final.pending_error = e
    try:
        final.coverage = score_coverage(
            scenario,
            ex.obj,
            final.mesh,
            final.gp.points,
            final.gp.values,
            [s.n_points for s in samples],
        )
        for sample, value in zip(samples, final.coverage.curve, strict=True):
            sample.coverage = value
    except Exception as e:  # keep what was learned; say what failed
        final.failures.append(f"coverage: {type(e).__name__}: {first_line(e)}")
        final.pending_error = final.pending_error or e
    return final


def _summary(ex: _Exploration, loop: _LoopResult, final: _FinalScores) -> dict:
    """run.json's summary: how the run stopped, the final scores, contact
    and force, the wall times; the faults and the normal goals when the
    scenario has them."""
    scenario, context, samples = ex.scenario, ex.context, loop.samples
    gp, errors = final.gp, final.errors
    first_contact = _finite_or_none(ex.t0 + ex.port("first_contact_time")[0])
    after = [
        s for s in samples if first_contact is not None and s.time_s >= first_contact
    ]

    def error(name):
        return _finite_or_none(getattr(errors, name)) if errors else None

    summary = {
        "stop_reason": loop.reason,
        "travel_m": samples[-1].travel_m if samples else 0.0,
        "sim_time_s": ex.t0 + float(context.get_time()),
        "n_points": int(gp.num_points),
        "n_surface_points": int(np.sum(np.asarray(gp.values) == 0.0)),
        "final_uncertainty": _finite_or_none(final.uncertainty)
        if final.uncertainty is not None
        else None,
        "final_length_scale_m": float(final.length_scale),
        "final_hausdorff_m": error("hausdorff"),
        # The two directions of the Hausdorff distance: how far the learned
        # surface strays from the object (estimate_to_truth) and how far
        # the object's surface lies from the learned one (truth_to_estimate:
        # large where a part was never touched).
        "final_estimate_to_truth_m": error("estimate_to_truth"),
        "final_truth_to_estimate_m": error("truth_to_estimate"),
        "final_p95_m": error("p95"),
        "final_mean_distance_m": error("mean"),
        **(final.coverage.summary if final.coverage else {}),
        "first_contact_time_s": first_contact,
        # With a push, the exploration's peak (the push's is summary.push's).
        "max_contact_force_n": float(ex.port("max_contact_force")[0])
        if loop.explore_max_force is None
        else loop.explore_max_force,
        "force_limit_n": scenario.controller.force_limit,
        "contact_fraction": (
            sum(s.in_contact for s in after) / len(after) if after else 0.0
        ),
        "wall_time_s": loop.sim_wall + loop.metric_wall,
        "simulation_wall_time_s": loop.sim_wall,
        "metrics_wall_time_s": loop.metric_wall,
        "realtime_factor": float(context.get_time()) / loop.sim_wall
        if loop.sim_wall > 0
        else 0.0,
    }
    if scenario.faults.any_on():
        summary["faults"] = _fault_summary(ex.diagram, context, scenario.faults, gp)
    if scenario.strategy.acquisition == "normal_finding":
        summary["normal_goals"] = _normal_goals(
            scenario, ex.obj, loop.goal_marks, summary["travel_m"]
        )
    if loop.push is not None:
        summary["push"] = loop.push.summary()
    if loop.motion is not None:
        # The scores above are against the object where it started.
        summary["object_motion"] = loop.motion.summary()
    summary["errors"] = final.failures
    return summary


def _run_probing(scenario: Scenario, out: Path) -> dict:
    """A point-probing baseline (Fig. 3e/f) with run()'s outputs.

    Random or active touch probing (:func:`drake_tactile.probing.run_point_probing`)
    under the paper's travel-cost model: straight lines between touches from
    the robot's start plus :data:`~drake_tactile.probing.LIFT_COST` per
    touch, until the travel budget is spent (the probe that crosses it is
    the last). No closed loop, so there are no forces, contact fractions or
    simulated time; the estimate is extracted in the object's bounds grown by
    :data:`~drake_tactile.probing.PROBING_MARGIN`, as ``compare`` does, and
    scored like a sliding run (U after every probe, the surface error with
    the loop's sampling density, the final estimate with the dense default).
    """
    start = time.perf_counter()
    obj = scenario_object(scenario)
    gp_params = scenario.gp.model_params()
    bounds = probing_bounds(obj)
    budget = scenario.stop.max_travel
    result = run_point_probing(
        obj,
        mode=scenario.strategy.kind.removesuffix("_probing"),
        # Every probe costs at least LIFT_COST: enough to cross the budget.
        n_probes=math.ceil(budget / LIFT_COST) + 1,
        seed=scenario.seed,
        gp_params=gp_params,
        bounds=bounds,
        resolution=scenario.gp.surface_resolution,
        start=scenario.robot.initial_tip_position,
        lift_cost=LIFT_COST,
        samples_per_m2=LOOP_SAMPLES_PER_M2,
        z_min=scenario.strategy.z_limit,
    )
    n = int(np.searchsorted(result.travel_m, budget - 1e-12) + 1)
    samples = _probing_samples(result, min(n, len(result)))
    # The model of the first n probes: the GP's data are in insertion order.
    n = len(samples)
    m = int(result.n_points[n - 1])
    gp = GPImplicitSurface(**gp_params)
    gp.add(np.asarray(result.gp.points)[:m], np.asarray(result.gp.values)[:m])
    mesh = run_surface(scenario, gp, bounds)
    uncertainty = None if mesh.is_empty else uncertainty_measure(mesh)
    length_scale = gp.length_scale
    if scenario.gp.refit_length_scales and not mesh.is_empty:
        length_scale, mesh = refit_surface(scenario, gp.points, gp.values, bounds)
    errors = None
    if not mesh.is_empty:
        errors = surface_error(
            mesh,
            obj,
            ignore_support=True,
            z_min=scenario.strategy.z_limit,
            seed=scenario.seed,
        )
    coverage = score_coverage(
        scenario, obj, mesh, gp.points, gp.values, [x["n_points"] for x in samples]
    )
    for sample, value in zip(samples, coverage.curve, strict=True):
        sample["coverage"] = value
    wall = time.perf_counter() - start
    summary = _probing_summary(
        scenario, samples, gp, (uncertainty, length_scale), errors, coverage, wall
    )
    record = {
        "scenario": scenario_to_dict(scenario),
        "samples": samples,
        "summary": summary,
    }
    failure = _write_outputs(out, record, gp, mesh, None, obj, coverage=coverage)
    if failure is not None:
        raise failure
    return record


def _probing_samples(result, n: int) -> list[dict]:
    """The first ``n`` probes of a probing result as run.json samples (no
    closed loop: no time, contact or force)."""
    return [
        {
            "probe": k,
            "time_s": None,
            "travel_m": float(result.travel_m[k]),
            "n_points": int(result.n_points[k]),
            "uncertainty": _finite_or_none(result.uncertainty[k]),
            "hausdorff_m": _finite_or_none(result.hausdorff[k]),
            "p95_m": _finite_or_none(result.p95[k]),
            "mean_distance_m": _finite_or_none(result.mean[k]),
            "in_contact": None,
            "contact_force_n": None,
        }
        for k in range(n)
    ]


def _probing_summary(scenario, samples, gp, final, errors, coverage, wall) -> dict:
    """run.json's summary of a probing run (``final``: U at the end and the
    final surface's length scale); the closed loop's fields are None."""
    uncertainty, length_scale = final
    budget = scenario.stop.max_travel
    return {
        "stop_reason": (
            "travel budget" if samples[-1]["travel_m"] >= budget else "probes used"
        ),
        "travel_m": samples[-1]["travel_m"],
        "sim_time_s": None,
        "n_probes": len(samples),
        "n_points": int(gp.num_points),
        "n_surface_points": int(np.sum(np.asarray(gp.values) == 0.0)),
        "final_uncertainty": None
        if uncertainty is None
        else _finite_or_none(uncertainty),
        "final_length_scale_m": float(length_scale),
        "final_hausdorff_m": _finite_or_none(errors.hausdorff) if errors else None,
        "final_estimate_to_truth_m": (
            _finite_or_none(errors.estimate_to_truth) if errors else None
        ),
        "final_truth_to_estimate_m": (
            _finite_or_none(errors.truth_to_estimate) if errors else None
        ),
        "final_p95_m": _finite_or_none(errors.p95) if errors else None,
        "final_mean_distance_m": _finite_or_none(errors.mean) if errors else None,
        **coverage.summary,
        "first_contact_time_s": None,
        "max_contact_force_n": None,
        "force_limit_n": scenario.controller.force_limit,
        "contact_fraction": None,
        "lift_cost_m": LIFT_COST,
        "wall_time_s": wall,
        "simulation_wall_time_s": None,
        "metrics_wall_time_s": None,
        "realtime_factor": None,
    }


def scenario_reach(scenario) -> Reach:
    """Where the scenario's probe can be (coverage.Reach): its robot's probe
    radius, its workspace box, height band and range restriction."""
    return reach_of(scenario, get_robot(scenario.robot.kind).probe_radius(scenario))


def score_coverage(scenario, obj, mesh, points, values, counts) -> RunCoverage:
    """Coverage and the shape scores of a run (coverage.score_run) with the
    scenario's reach, from the GP's data ``points`` / ``values`` in the order
    they came, and the coverage after each of ``counts`` observations."""
    return score_run(
        obj,
        scenario_reach(scenario),
        mesh,
        np.asarray(points),
        np.asarray(values),
        counts,
        z_min=scenario.strategy.z_limit,
        seed=scenario.seed,
    )


def coverage_of_run(out_dir: str | Path, record: dict) -> RunCoverage:
    """Coverage and the shape scores of a finished run in ``out_dir`` whose
    ``record`` (its run.json) has none: a run from before they existed.
    Scored from the folder's scenario.yaml, data.npz and surface.obj, the
    curve over the record's samples."""
    from drake_tactile.geometry import load_mesh

    out = Path(out_dir)
    scenario = load_scenario(out / SCENARIO_FILE)
    data = np.load(out / "data.npz")
    try:
        V, F = load_mesh(out / "surface.obj")
    except ValueError:  # an empty surface
        V, F = np.zeros((0, 3)), np.zeros((0, 3), dtype=np.int64)

    counts = [int(x["n_points"]) for x in record["samples"]]
    obj = scenario_object(scenario)
    return score_coverage(
        scenario, obj, (V, F), data["points"], data["targets"], counts
    )


def _fault_summary(diagram, context, faults, gp) -> dict:
    """What the faults did: the GP's conditioning at the end, the largest
    joint torque over its effort limit, with dropouts held the number of
    plant steps whose reading was missing and, with a push, whether the tip
    lost contact after the push began and how long after the push's start
    contact was back (the true sensor, every step)."""
    effort = diagram.GetSubsystemByName("effort_monitor")
    ratio = effort.GetOutputPort("max_effort_ratio").Eval(
        effort.GetMyContextFromRoot(context)
    )[0]
    summary = {
        "gp_condition_number": _finite_or_none(gp.condition_number()),
        "max_effort_ratio": _finite_or_none(float(ratio)),
    }
    if diagram.HasSubsystemNamed("reading_hold"):
        hold = diagram.GetSubsystemByName("reading_hold")
        summary["missing_readings"] = int(
            hold.GetOutputPort("missing_readings").Eval(
                hold.GetMyContextFromRoot(context)
            )[0]
        )
    if faults.push_on():
        push = diagram.GetSubsystemByName("tip_push")
        push_context = push.GetMyContextFromRoot(context)
        lost = push.GetOutputPort("contact_lost_time").Eval(push_context)[0]
        back = push.GetOutputPort("contact_regained_time").Eval(push_context)[0]
        summary["push_lost_contact"] = bool(np.isfinite(lost))
        summary["push_regain_contact_s"] = _finite_or_none(
            round(float(back) - faults.push_start, 6)
        )
    return summary


def _normal_goals(scenario, obj, marks, total_travel) -> list[dict]:
    """One entry per desired normal: travel, shortest true path, angle error.

    Goal k starts where goal k-1 was declared found (goal 0 at the first
    contact) and ends where the strategy declared it found. The shortest
    path is measured on the true surface between those contact points;
    ``angle_error_deg`` is the angle between n_d and the true surface normal
    at the goal point, ``estimated_angle_deg`` the angle between n_d and the
    normal the strategy read there when the goal was declared (arccos of the
    acquisition): the GP normal, or with ``strategy.normal_feedback:
    contact`` the measured one.
    """
    goals = []
    for k, n_d in enumerate(scenario.strategy.desired_normals):
        n_d = np.asarray(n_d, dtype=float)
        entry = {
            "desired_normal": n_d.tolist(),
            "found": k + 1 < len(marks),
            "found_time_s": None,
            "travel_m": None,
            "shortest_path_m": None,
            "angle_error_deg": None,
            "estimated_angle_deg": None,
        }
        if k < len(marks):
            start_travel, start_point, _, _ = marks[k]
            if k + 1 < len(marks):
                end_travel, end_point, end_time, value = marks[k + 1]
                normal = true_normal(obj, end_point)[0]
                cosine = float(np.clip(normal @ n_d / np.linalg.norm(n_d), -1, 1))
                entry.update(
                    found_time_s=end_time,
                    travel_m=end_travel - start_travel,
                    shortest_path_m=surface_path_length(obj, start_point, end_point),
                    angle_error_deg=float(np.degrees(np.arccos(cosine))),
                    estimated_angle_deg=None
                    if value is None
                    else float(np.degrees(np.arccos(np.clip(value, -1.0, 1.0)))),
                )
            else:
                entry["travel_m"] = total_travel - start_travel
        goals.append(entry)
    return goals


def write_text_atomic(path: Path, text: str) -> None:
    """Writes ``text`` to ``path`` through a temporary file and a rename, so
    that ``path`` is never half written."""
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(text)
    os.replace(tmp, path)


def _write_outputs(
    out: Path,
    record: dict,
    gp,
    mesh: SurfaceMesh,
    meshcat,
    obj,
    robot_state=None,
    coverage: RunCoverage | None = None,
) -> Exception | None:
    """Writes run.json, data.npz and surface.obj (atomically), then the plots
    (surface.png: the learned surface beside the true object ``obj``, with
    the reachable part not learned marked) and the Meshcat recording (the
    same marks as a point cloud). A failure in those later stages is recorded in
    run.json's ``summary.errors`` and returned, not raised."""
    write_text_atomic(out / "run.json", json.dumps(record, indent=1))
    tmp = out / "data.tmp.npz"
    arrays = {"points": np.asarray(gp.points), "targets": np.asarray(gp.values)}
    if robot_state is not None:
        arrays["robot_state"] = np.asarray(robot_state)
    np.savez(tmp, **arrays)
    os.replace(tmp, out / "data.npz")
    tmp = out / "surface.tmp.obj"
    write_obj(tmp, mesh)
    os.replace(tmp, out / "surface.obj")
    failure = None
    try:
        from drake_tactile.plots import plot_run, plot_surface

        plot_run(record, out)
        unlearned = None if coverage is None else coverage.unlearned
        plot_surface(
            mesh,
            *obj.triangle_mesh(SURFACE_PNG_CHORD),
            1.0 / (record["summary"].get("final_length_scale_m") or gp.length_scale),
            out / "surface.png",
            title=record["scenario"]["name"],
            unlearned=unlearned,
            coverage=record["summary"].get("coverage"),
        )
        if meshcat is not None:
            if unlearned is not None:
                show_unlearned(meshcat, unlearned)
            meshcat.StopRecording()
            meshcat.PublishRecording()
            write_text_atomic(out / "meshcat.html", meshcat.StaticHtml())
    except Exception as e:
        failure = e
        record["summary"].setdefault("errors", []).append(
            f"outputs: {type(e).__name__}: {first_line(e)}"
        )
        write_text_atomic(out / "run.json", json.dumps(record, indent=1))
    return failure


def write_obj(path: Path, mesh: SurfaceMesh) -> None:
    """Writes a SurfaceMesh as a Wavefront .obj (empty file for an empty mesh)."""
    with open(path, "w") as f:
        f.write("# drake-tactile learned surface (GP zero level set)\n")
        for v in mesh.vertices:
            f.write(f"v {v[0]:.6f} {v[1]:.6f} {v[2]:.6f}\n")
        for face in mesh.faces:
            f.write(f"f {face[0] + 1} {face[1] + 1} {face[2] + 1}\n")
