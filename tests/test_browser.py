"""An exported Meshcat recording renders in headless Chromium with the network off, and
what it shows at the start and at the end of the animation: the rover (its orange and green
blades), the planned (cyan) and driven (magenta) paths, the goal (yellow), the ruts."""

import base64
import os
import re
import shutil
import signal
import subprocess

import numpy as np
import pytest

from rover.scenario import resolve
from systems.recording import record_html
from systems.simulation import mode_speeds

CHROMIUM = shutil.which("chromium") or "/usr/bin/chromium"
pytestmark = pytest.mark.browser
TITLE = "forward: a planned path and the run"


@pytest.fixture(scope="module")
def recording(tmp_path_factory):
    path = tmp_path_factory.mktemp("recording") / "forward.html"
    planned = np.column_stack([np.linspace(0.0, 0.5, 20), np.linspace(0.0, -0.2, 20)])
    result = record_html(mode_speeds("counter-rotate", resolve("prototype")), 15.0, path,
                         extra_path=planned, goal=(0.5, -0.2, -0.5), title=TITLE)
    return path, result


def test_static_html_embeds_its_scripts_and_scene(recording):
    """StaticHtml inlines the meshcat bundle and the scene: nothing is fetched from the
    network to show it (its only URLs are a WebXR controller CDN used in VR sessions)."""
    html = recording[0].read_text(encoding="utf-8")
    assert not re.search(r"<script[^>]*\ssrc=", html)
    assert not re.search(r"<link[^>]*href=\"https?:", html)
    assert "MeshCat.Viewer" in html  # the inline bundle's global is used in the page
    assert f"<title>{TITLE}</title>" in html and html.count(TITLE) == 2  # page and overlay
    fetched = re.findall(r'fetch\("([^"]*)"', html)
    assert fetched and all(url.startswith("data:") for url in fetched)  # inline data only
    scene = b"".join(base64.b64decode(url.split(",", 1)[1]) for url in fetched
                     if url.startswith("data:application/octet-binary;base64,"))
    for name in (b"left_screw", b"right_screw", b"/drake/paths/driven",
                 b"/drake/paths/planned", b"/drake/ruts/left", b"/drake/ruts/right",
                 b"/drake/goal/disc", b"animation"):
        assert name in scene, name


def screenshot(path, tmp_path, fragment):
    if not shutil.which(CHROMIUM):
        pytest.skip("chromium is not installed (.ci/run installs Debian's chromium)")
    shot = tmp_path / f"shot-{fragment}.png"
    cmd = [CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic",
           "--no-first-run", "--disable-background-networking", "--disable-component-update",
           "--disable-sync", f"--user-data-dir={tmp_path / 'profile'}",
           # Network off: every host name fails to resolve and no proxy can be reached.
           "--host-resolver-rules=MAP * ~NOTFOUND", "--proxy-server=127.0.0.1:9",
           f"--screenshot={shot}", "--window-size=800,600", "--virtual-time-budget=6000",
           # Without it, Chromium 156 under virtual time hangs in about one run in three on
           # this page (WebGL animating every frame); with it, 20 runs in 20 finished.
           "--run-all-compositor-stages-before-draw",
           f"{path.as_uri()}#t={fragment}"]
    # It still hangs now and then when the machine is loaded (once in a full suite run on
    # two busy cores): a hung Chromium is killed with its helpers and started again.
    for _ in range(3):
        proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                                start_new_session=True)
        try:
            proc.wait(timeout=60)
            break
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    else:
        pytest.fail("Chromium hung three times (60 s each)")
    assert proc.returncode == 0, f"Chromium exited {proc.returncode}"
    import matplotlib.image

    return matplotlib.image.imread(shot)[..., :3]


def pixels(image):
    """Pixel counts of the colours drawn: blades, paths, goal, ruts."""
    r, g, b = image[..., 0], image[..., 1], image[..., 2]
    return {
        "orange blades": np.count_nonzero((r > 0.6) & (g > 0.25) & (g < 0.55) & (b < 0.25)),
        "green blades": np.count_nonzero((g > 0.35) & (g > r + 0.15) & (g > b + 0.1)),
        "cyan planned path": np.count_nonzero((g > 0.7) & (b > 0.75) & (r < 0.65) & (g > r + 0.2)),
        "magenta driven path": np.count_nonzero((r > 0.7) & (b > 0.6) & (g < 0.4)),
        "yellow goal": np.count_nonzero((r > 0.85) & (g > 0.8) & (b < 0.47)),
        "brown ruts": np.count_nonzero((r > 0.2) & (r < 0.45) & (g > 0.13) & (g < 0.32)
                                       & (b < 0.22) & (r > g) & (g > b)),
    }


@pytest.mark.parametrize("fragment", ["0", "end"])
def test_rover_paths_goal_and_ruts_in_frame_at_start_and_end(recording, tmp_path, fragment):
    image = screenshot(recording[0], tmp_path, fragment)
    assert image.shape[:2] == (600, 800)
    colours = np.unique((image * 255).astype(np.uint8).reshape(-1, 3), axis=0)
    assert len(colours) > 200  # shaded bodies, soil, blades: not a blank or flat page
    counts = pixels(image)
    least = {"orange blades": 100, "green blades": 100, "cyan planned path": 150,
             "magenta driven path": 150, "yellow goal": 100, "brown ruts": 100}
    missing = {k: counts[k] for k, n in least.items() if counts[k] < n}
    assert not missing, (fragment, counts)


def test_the_rover_moves_between_start_and_end(recording, tmp_path):
    """The two ends of the animation differ where the rover is: the fragment seeks."""
    start, end = (screenshot(recording[0], tmp_path, f) for f in ("0", "end"))
    blades = [np.argwhere((im[..., 0] > 0.6) & (im[..., 1] > 0.25) & (im[..., 1] < 0.55)
                          & (im[..., 2] < 0.25)).mean(axis=0) for im in (start, end)]
    assert np.linalg.norm(blades[1] - blades[0]) > 10.0  # pixels
