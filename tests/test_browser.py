"""The Meshcat visualization in a real headless Chromium.

A short exploration runs with a live Meshcat; Chromium (Debian package
``chromium``, software WebGL) then screenshots the saved ``meshcat.html`` and
the live page, and the screenshots must show the variance-coloured learned
surface (red to blue through purple, green channel low, a colour neither the
grey box, the grey background nor the red robot has) and the red robot.

The live page's Stop button is pressed by Chromium itself: a ``drake-tactile
explore`` subprocess serves Meshcat, Chromium opens it, driven over the
DevTools protocol on a pipe (``--remote-debugging-pipe``: JSON messages on
file descriptors 3 and 4, no extra package), its screenshot must show the
scene, and mouse events open the controls panel and click ``Stop``.
"""

import base64
import json
import os
import re
import select
import shlex
import shutil
import subprocess
import sys
import time

import numpy as np
import pytest
from matplotlib import image as mpimg
from meshcat_html import static_html_commands
from pydrake.geometry import Meshcat

from drake_tactile.run import STOP_BUTTON, TACTILE_LOG, run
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
]
# Seen at the default camera after 0.3 m of travel: ~1600 surface-coloured
# and ~1000 robot-red pixels of 1280 x 800.
MIN_SURFACE_PIXELS = 300
MIN_RED_PIXELS = 100
# How long a page may take to show the scene [s], and Chromium starts
# before a page that hangs the DevTools pipe counts as failed.
SCREENSHOT_DEADLINE = 60.0
CHROMIUM_ATTEMPTS = 3

# make test runs these apart from the other tests (Makefile): Chromium
# renders in software and is starved beside a busy second test process.
pytestmark = [pytest.mark.slow, pytest.mark.browser]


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
    """Chromium's screenshot of ``url`` once it shows the scene.

    Over the DevTools pipe (:class:`DevTools`): the page is opened and
    screenshotted every second until :func:`_scene_problem` finds nothing
    missing, or for ``SCREENSHOT_DEADLINE`` s; the last screenshot is
    returned. The one-shot ``--screenshot --virtual-time-budget`` run this
    replaced hung at random on these pages (2 of 10 runs here on one file,
    and on 2026-12-21 one of four 40 s attempts in a row, the machine
    otherwise idle), because the page never settles: Meshcat keeps drawing.
    """

    def drawn(devtools):
        deadline = time.monotonic() + SCREENSHOT_DEADLINE
        while True:
            pixels = devtools.screenshot()
            if _scene_problem(pixels) is None or time.monotonic() > deadline:
                return pixels
            time.sleep(1.0)

    return _in_chromium(chromium, url, tmp_path, name, drawn)


def _in_chromium(chromium: str, url: str, tmp_path, name: str, action):
    """``action(devtools)`` on ``url`` opened in a fresh headless Chromium;
    a Chromium that hangs its DevTools pipe is replaced, up to
    ``CHROMIUM_ATTEMPTS`` times. Returns what ``action`` returns."""
    for attempt in range(CHROMIUM_ATTEMPTS):
        devtools = DevTools(chromium, tmp_path / f"profile_{name}_{attempt}")
        try:
            devtools.open(url)
            return action(devtools)
        except (TimeoutError, EOFError):
            if attempt == CHROMIUM_ATTEMPTS - 1:
                raise
        finally:
            devtools.close()
    raise AssertionError("unreachable")


def _scene_problem(pixels: np.ndarray) -> str | None:
    """What the screenshot lacks of the scene, or None when it is drawn."""
    if pixels.std() <= 0.05:
        return "blank screenshot"
    r, g, b = pixels[..., 0], pixels[..., 1], pixels[..., 2]
    surface = (r > g + 0.12) & (b > g + 0.12)
    robot = (r > g + 0.3) & (r > b + 0.3)
    if surface.sum() < MIN_SURFACE_PIXELS:
        return f"surface pixels {surface.sum()}"
    if robot.sum() < MIN_RED_PIXELS:
        return f"red pixels {robot.sum()}"
    return None


def _assert_scene_drawn(pixels: np.ndarray) -> None:
    # The page's viewport: the 1280 x 800 window less Chromium's frame.
    assert pixels.shape[1] == 1280 and pixels.shape[0] > 600, pixels.shape
    problem = _scene_problem(pixels)
    assert problem is None, problem


def _kind(command: bytes) -> str:
    match = re.match(rb"\x83\xa4type[\xa0-\xbf]([a-z_]+)", command)
    return match.group(1).decode() if match else ""


def test_static_html_has_surface_objects_and_animation(explored):
    out, _, _ = explored
    html = (out / "meshcat.html").read_text()
    assert not re.search(r"<script[^>]+src=[\"']https?:", html), "needs the network"
    commands = static_html_commands(html)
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


class DevTools:
    """Headless Chromium driven over the DevTools protocol on a pipe.

    Chromium reads commands on its fd 3 and writes replies on fd 4 (JSON,
    each message ended by a NUL byte). Every call has a timeout: headless
    Chromium can hang under load (see :func:`_screenshot`)."""

    def __init__(self, chromium: str, profile):
        to_chromium, commands = os.pipe()
        replies, from_chromium = os.pipe()
        command = shlex.join(
            [
                chromium,
                *CHROMIUM_FLAGS,
                "--remote-debugging-pipe",
                f"--user-data-dir={profile}",
                "about:blank",
            ]
        )
        self._process = subprocess.Popen(
            ["bash", "-c", f"exec 3<&{to_chromium} 4>&{from_chromium}; exec {command}"],
            pass_fds=(to_chromium, from_chromium),
            stdin=subprocess.DEVNULL,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
        os.close(to_chromium)
        os.close(from_chromium)
        self._commands, self._replies = commands, replies
        self._buffer = b""
        self._id = 0
        self.session = None

    def call(self, method: str, params=None, *, timeout: float = 30.0) -> dict:
        self._id += 1
        message = {"id": self._id, "method": method, "params": params or {}}
        if self.session is not None and not method.startswith("Target."):
            message["sessionId"] = self.session
        os.write(self._commands, json.dumps(message).encode() + b"\0")
        deadline = time.monotonic() + timeout
        while True:
            while b"\0" in self._buffer:
                raw, self._buffer = self._buffer.split(b"\0", 1)
                reply = json.loads(raw)
                if reply.get("id") == self._id:
                    assert "error" not in reply, (method, reply["error"])
                    return reply["result"]
            left = deadline - time.monotonic()
            if left <= 0:
                raise TimeoutError(f"Chromium did not answer {method}")
            ready, _, _ = select.select([self._replies], [], [], left)
            if ready:
                chunk = os.read(self._replies, 1 << 16)
                if not chunk:
                    raise EOFError("Chromium closed its DevTools pipe")
                self._buffer += chunk

    def open(self, url: str) -> None:
        target = self.call("Target.createTarget", {"url": url})["targetId"]
        self.session = self.call(
            "Target.attachToTarget", {"targetId": target, "flatten": True}
        )["sessionId"]

    def evaluate(self, expression: str, timeout: float = 30.0):
        result = self.call(
            "Runtime.evaluate",
            {"expression": expression, "returnByValue": True},
            timeout=timeout,
        )
        return result["result"].get("value")

    def screenshot(self) -> np.ndarray:
        data = self.call("Page.captureScreenshot", {"format": "png"}, timeout=60)
        import io

        return mpimg.imread(io.BytesIO(base64.b64decode(data["data"])))[..., :3]

    def click(self, x: float, y: float) -> None:
        """A left click as a mouse makes it: press and release at (x, y)."""
        for kind in ("mousePressed", "mouseReleased"):
            self.call(
                "Input.dispatchMouseEvent",
                {"type": kind, "x": x, "y": y, "button": "left", "clickCount": 1},
            )

    def close(self) -> None:
        for fd in (self._commands, self._replies):
            os.close(fd)
        self._process.kill()
        self._process.wait()


# The centre of the visible element that a user sees as ``text`` in
# Meshcat's controls (dat.GUI): the "Open Controls" bar, a button's row.
_FIND = """(() => {
  const text = %s;
  const rows = [...document.querySelectorAll(".dg .close-button, .dg li.cr")]
    .filter(e => e.textContent.trim() === text);
  for (const e of rows) {
    const r = e.getBoundingClientRect();
    if (r.width > 0 && r.height > 0) return [r.x + r.width / 2, r.y + r.height / 2];
  }
  return null;
})()"""


def _press_stop(devtools: DevTools, deadline: float) -> np.ndarray:
    """Waits for the live scene and the Stop button, screenshots the page,
    then clicks Open Controls (when the panel is closed) and Stop; returns
    the screenshot."""
    while devtools.evaluate(_FIND % json.dumps(STOP_BUTTON)) is None:
        where = devtools.evaluate(_FIND % json.dumps("Open Controls"))
        if where is not None:
            devtools.click(*where)
        assert time.monotonic() < deadline, "no Stop button in the live page"
        time.sleep(0.5)
    time.sleep(2.0)  # a few frames of the live scene
    pixels = devtools.screenshot()
    devtools.click(*devtools.evaluate(_FIND % json.dumps(STOP_BUTTON)))
    return pixels


def test_chromium_presses_stop_in_the_live_page(chromium, tmp_path):
    out = tmp_path / "run"
    process = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "drake_tactile.cli",
            "explore",
            "--scenario",
            "box_greedy",
            "--max-travel",
            "50",
            "--quiet",
            "--out",
            str(out),
        ],
        stdin=subprocess.DEVNULL,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env={**os.environ, "OPENBLAS_NUM_THREADS": "1"},
    )
    try:
        line = process.stdout.readline()
        match = re.search(r"Meshcat: (http://localhost:\d+)", line)
        assert match, line
        url = match.group(1)
        # Until the tip touched and the first surface is drawn (box_greedy:
        # 4.0 s; the log has a row per tactile point at 5 Hz).
        deadline = time.monotonic() + 300
        log = out / TACTILE_LOG
        while not (log.exists() and len(log.read_text().splitlines()) > 25):
            assert process.poll() is None, process.communicate()
            assert time.monotonic() < deadline
            time.sleep(0.2)
        pixels = _in_chromium(
            chromium,
            url,
            tmp_path,
            "stop",
            lambda devtools: _press_stop(devtools, time.monotonic() + 90),
        )
        stdout, stderr = process.communicate(timeout=180)
    finally:
        if process.poll() is None:
            process.kill()
    # The live page showed the scene: the variance-coloured surface and the
    # red robot.
    _assert_scene_drawn(pixels)
    assert process.returncode == 0, stderr
    assert "Done (stopped by user)" in stdout
    summary = json.loads((out / "run.json").read_text())["summary"]
    assert summary["stop_reason"] == "stopped by user"
    assert summary["travel_m"] < 50.0
    assert len(np.load(out / "data.npz")["points"]) == summary["n_points"] > 20
    assert (out / "meshcat.html").stat().st_size > 100_000
