"""`drake-tactile animate DIR`: a GIF of a finished run's learned surface
growing, from a real short exploration."""

import json
import shutil
import subprocess
import sys

import numpy as np
import pytest
from PIL import Image, ImageSequence

from drake_tactile.animate import animate_run
from drake_tactile.cli import main
from drake_tactile.geometry import load_mesh
from drake_tactile.run import run
from drake_tactile.scenario import load_scenario

pytestmark = pytest.mark.slow

FRAMES = 12


@pytest.fixture(scope="module")
def finished_run(tmp_path_factory):
    """box_greedy for 8 simulated seconds: it touches the box at about 3 s
    and then adds two observations per GP tick, two dozen models with a
    surface."""
    out = tmp_path_factory.mktemp("animate") / "run"
    scenario = load_scenario("box_greedy")
    scenario.stop.max_sim_time = 8.0
    run(scenario, out, progress=False)
    return out


@pytest.fixture(scope="module")
def animation(finished_run, tmp_path_factory):
    path = tmp_path_factory.mktemp("gif") / "growth.gif"
    return animate_run(finished_run, path, frames=FRAMES)


def _frames(path) -> list[np.ndarray]:
    with Image.open(path) as gif:
        return [np.asarray(f.convert("RGB")) for f in ImageSequence.Iterator(gif)]


def _learned_panel(frame: np.ndarray) -> np.ndarray:
    """The upper panel (the learned surface) without the figure's title,
    which changes every frame anyway."""
    h = frame.shape[0]
    return frame[int(0.1 * h) : int(0.5 * h)]


def _changed(a: np.ndarray, b: np.ndarray) -> float:
    """The fraction of pixels that differ between two pictures by more than
    each frame's own palette moves a colour (each frame has its own 256
    colours: the same surface comes out a few levels apart)."""
    return float(np.mean(np.abs(a - b).max(axis=-1) > 24))


def test_the_gif_has_the_frames_asked_and_the_surface_changes(animation):
    frames = _frames(animation.path)
    assert len(frames) == FRAMES == len(animation.n_points)
    assert Image.open(animation.path).info["loop"] == 0
    # The learned surface itself changes from frame to frame, not only the
    # title: every frame's model has more observations than the one before.
    assert all(np.diff(animation.n_points) > 0)
    panels = [_learned_panel(f).astype(int) for f in frames]
    changed = [_changed(a, b) for a, b in zip(panels[:-1], panels[1:], strict=True)]
    assert min(changed) > 5e-4, changed
    assert _changed(panels[0], panels[-1]) > 0.02
    assert animation.path.stat().st_size < 1_500_000


def test_the_last_frame_is_the_runs_surface(finished_run, animation):
    """The last frame's model is all of data.npz, its surface the run's
    surface.obj; the first is the first with an on-surface observation."""
    summary = json.loads((finished_run / "run.json").read_text())["summary"]
    with np.load(finished_run / "data.npz") as data:
        targets = data["targets"]
    V, _ = load_mesh(finished_run / "surface.obj")
    assert animation.n_points[-1] == summary["n_points"] == len(targets)
    assert animation.n_vertices[-1] == len(V) > 0
    assert animation.travel_m[-1] == pytest.approx(summary["travel_m"])
    assert animation.time_s[-1] == pytest.approx(summary["sim_time_s"])
    assert animation.n_points[0] == int(np.flatnonzero(targets == 0.0)[0]) + 1
    assert len(set(animation.n_vertices)) > 1


def test_the_same_run_gives_the_same_gif(finished_run, animation, tmp_path):
    again = animate_run(finished_run, tmp_path / "again.gif", frames=FRAMES)
    assert again.path.read_bytes() == animation.path.read_bytes()


def test_the_command_writes_growth_gif_in_the_run(finished_run, tmp_path):
    run_dir = tmp_path / "run"
    shutil.copytree(finished_run, run_dir)
    result = subprocess.run(
        [sys.executable, "-m", "drake_tactile.cli", "animate", str(run_dir)],
        capture_output=True,
        text=True,
        stdin=subprocess.DEVNULL,
        timeout=120,
    )
    assert result.returncode == 0, result.stderr
    assert f"Wrote {run_dir / 'growth.gif'} ({FRAMES} frames" in result.stdout
    assert len(_frames(run_dir / "growth.gif")) == FRAMES


def _unfinished(finished_run, tmp_path):
    """A run still going: its scenario.yaml, no run.json or data.npz yet."""
    folder = tmp_path / "unfinished"
    folder.mkdir()
    shutil.copy(finished_run / "scenario.yaml", folder)
    return folder


def _no_data(finished_run, tmp_path):
    folder = tmp_path / "no_data"
    shutil.copytree(finished_run, folder)
    (folder / "data.npz").unlink()
    return folder


@pytest.mark.parametrize(
    "case, extra, fragment",
    [
        ("missing", [], "no run folder"),
        ("unfinished", [], "no finished run in"),
        ("no_data", [], "no data.npz in"),
        ("finished", ["--frames", "0"], "--frames must be at least 1, got 0"),
        ("finished", ["--frames", "many"], "--frames takes a whole number"),
        ("finished", ["--frames", "1000"], "ask for at most"),
        ("finished", ["--out", "growth.png"], "give a .gif path"),
    ],
)
def test_bad_input_is_one_line_and_status_2(
    finished_run, tmp_path, capsys, case, extra, fragment
):
    run_dir = {
        "missing": lambda: tmp_path / "nothing_here",
        "unfinished": lambda: _unfinished(finished_run, tmp_path),
        "no_data": lambda: _no_data(finished_run, tmp_path),
        "finished": lambda: finished_run,
    }[case]()
    out = tmp_path / "out" / "growth.gif"
    if "--out" in extra:
        extra = ["--out", str(tmp_path / extra[1])]
    code = main(["animate", str(run_dir), "--out", str(out), *extra])
    err = capsys.readouterr().err
    assert code == 2
    assert err.startswith("drake-tactile: error:") and err.count("\n") == 1, err
    assert fragment in err, err
    assert "Traceback" not in err
    assert not out.exists()


def test_a_bad_frames_value_from_the_shell(tmp_path):
    """As a user types it: one line on stderr, status 2, no traceback."""
    result = subprocess.run(
        [
            sys.executable,
            "-m",
            "drake_tactile.cli",
            "animate",
            str(tmp_path),
            "--frames",
            "-3",
        ],
        capture_output=True,
        text=True,
        stdin=subprocess.DEVNULL,
        timeout=120,
    )
    assert result.returncode == 2
    assert result.stderr == (
        "drake-tactile: error: --frames must be at least 1, got -3\n"
    )
