"""The Meshcat visualization in a real headless Chromium.

A short exploration runs with a live Meshcat; Chromium (Debian package
``chromium``, software WebGL) then screenshots the saved ``meshcat.html`` and
the live page, and the screenshots must show the variance-coloured learned
surface (red to blue through purple, green channel low, a colour neither the
grey box, the grey background nor the red robot has) and the red robot.
"""

import base64
import os
import re
import shutil
import subprocess

import numpy as np
import pytest
from matplotlib import image as mpimg
from pydrake.geometry import Meshcat

from drake_tactile.run import run
from drake_tactile.scenario import load_scenario

# The flags from docs (drake_notes, Meshcat section), minus the per-call ones.
CHROMIUM_FLAGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--window-size=1280,800",
    "--virtual-time-budget=10000",
]
# Seen at the default camera after 0.3 m of travel: ~1600 surface-coloured
# and ~1000 robot-red pixels of 1280 x 800.
MIN_SURFACE_PIXELS = 300
MIN_RED_PIXELS = 100
# Per Chromium run [s], and runs before a screenshot counts as failed.
SCREENSHOT_TIMEOUT = 40
SCREENSHOT_ATTEMPTS = 4

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def chromium():
    """The chromium executable: a failure in CI when missing, else a skip."""
    path = shutil.which("chromium")
    if path is None:
        if os.environ.get("CI"):
            pytest.fail(
                "chromium is not installed; CI must provide it (.ci/run installs it)",
                pytrace=False,
            )
        pytest.skip("chromium not installed (apt-get install chromium)")
    return path


@pytest.fixture(scope="module")
def explored(tmp_path_factory):
    """A 0.3 m exploration drawn into a Meshcat that stays alive."""
    out = tmp_path_factory.mktemp("browser_run")
    scenario = load_scenario("box_greedy")
    scenario.stop.max_travel = 0.3
    meshcat = Meshcat()
    record = run(scenario, out, meshcat=meshcat, progress=False)
    yield out, meshcat, record


def _screenshot(chromium: str, url: str, tmp_path, name: str) -> np.ndarray:
    """Chromium's screenshot of ``url``.

    Headless Chromium (software WebGL) hangs at random on these pages:
    measured here, 2 of 10 runs on the same file never finished within 30 s,
    while the others took 1.6-10 s. A run that has not finished in
    ``SCREENSHOT_TIMEOUT`` is killed and tried again with a fresh profile,
    up to ``SCREENSHOT_ATTEMPTS`` times. A run that ends and draws nothing
    still fails.
    """
    png = tmp_path / f"{name}.png"
    for attempt in range(SCREENSHOT_ATTEMPTS):
        profile = tmp_path / f"profile_{name}_{attempt}"
        try:
            proc = subprocess.run(
                [
                    chromium,
                    *CHROMIUM_FLAGS,
                    f"--user-data-dir={profile}",
                    f"--screenshot={png}",
                    url,
                ],
                capture_output=True,
                text=True,
                timeout=SCREENSHOT_TIMEOUT,
            )
        except subprocess.TimeoutExpired:
            if attempt == SCREENSHOT_ATTEMPTS - 1:
                raise
            continue
        break
    assert proc.returncode == 0 and png.exists(), proc.stderr[-2000:]
    pixels = mpimg.imread(png)[..., :3]  # float RGB in [0, 1]
    assert pixels.shape == (800, 1280, 3)
    return pixels


def _assert_scene_drawn(pixels: np.ndarray) -> None:
    assert pixels.std() > 0.05, "blank screenshot"
    r, g, b = pixels[..., 0], pixels[..., 1], pixels[..., 2]
    surface = (r > g + 0.12) & (b > g + 0.12)
    robot = (r > g + 0.3) & (r > b + 0.3)
    assert surface.sum() >= MIN_SURFACE_PIXELS, f"surface pixels {surface.sum()}"
    assert robot.sum() >= MIN_RED_PIXELS, f"red pixels {robot.sum()}"


def _commands(html: str) -> list[bytes]:
    """The msgpack Meshcat commands StaticHtml() inlines as data: URLs."""
    blobs = re.findall(r"data:application/octet-binary;base64,([A-Za-z0-9+/=]+)", html)
    return [base64.b64decode(blob) for blob in blobs]


def _kind(command: bytes) -> str:
    match = re.match(rb"\x83\xa4type[\xa0-\xbf]([a-z_]+)", command)
    return match.group(1).decode() if match else ""


def test_static_html_has_surface_objects_and_animation(explored):
    out, _, _ = explored
    html = (out / "meshcat.html").read_text()
    assert not re.search(r"<script[^>]+src=[\"']https?:", html), "needs the network"
    commands = _commands(html)
    objects = b"".join(c for c in commands if _kind(c) == "set_object")
    for path in (
        b"/drake_tactile/surface/0000",
        b"/drake_tactile/path/00000",
        b"/drake_tactile/points/00000",
        b"/drake_tactile/arrows/normal",
    ):
        assert path in objects, path
    animations = [c for c in commands if _kind(c) == "set_animation"]
    assert len(animations) == 1
    animation = animations[0]
    # The surface and path appear over time (visibility tracks); the robot
    # and the arrows move (transform tracks).
    for path in (
        b"/drake_tactile/surface/0000",
        b"/drake_tactile/path/00000",
        b"/drake_tactile/arrows/normal",
        b"/drake/illustration/cylinder_robot",
    ):
        assert path in animation, path
    assert b"visible" in animation and b"quaternion" in animation


def test_static_html_renders_surface_and_robot(chromium, explored, tmp_path):
    out, _, _ = explored
    pixels = _screenshot(
        chromium, (out / "meshcat.html").resolve().as_uri(), tmp_path, "static"
    )
    _assert_scene_drawn(pixels)


def test_live_meshcat_renders_surface_and_robot(chromium, explored, tmp_path):
    _, meshcat, _ = explored
    pixels = _screenshot(chromium, meshcat.web_url(), tmp_path, "live")
    _assert_scene_drawn(pixels)
