"""Running a sweep's cases: on local processes or a Ray cluster, each an
ordinary exploration in its own folder, resumable (:func:`run_sweep`)."""

import concurrent.futures as cf
import dataclasses as dc
import json
import multiprocessing
import os
import signal
import sys
import time
from pathlib import Path

from drake_tactile.run import request_stop, run, write_text_atomic
from drake_tactile.scenario import (
    first_line,
    load_scenario,
)
from drake_tactile.sweep.cases import Case, _case_status, expand_cases
from drake_tactile.sweep.report import report
from drake_tactile.sweep.spec import load_sweep_spec

__all__ = [
    "run_case",
    "run_sweep",
]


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
