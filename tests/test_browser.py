"""An exported Meshcat recording renders in headless Chromium with the network off."""

import base64
import re
import shutil
import subprocess

import numpy as np
import pytest

from rover.scenario import resolve
from systems.recording import record_html
from systems.simulation import mode_speeds

CHROMIUM = shutil.which("chromium") or "/usr/bin/chromium"
pytestmark = pytest.mark.browser


@pytest.fixture(scope="module")
def recording(tmp_path_factory):
    path = tmp_path_factory.mktemp("recording") / "turn.html"
    planned = np.column_stack([np.linspace(0.0, 0.2, 20), np.linspace(0.0, -0.1, 20)])
    result = record_html(mode_speeds("unequal", resolve("prototype")), 4.0, path,
                         extra_path=planned)
    return path, result


def test_static_html_embeds_its_scripts_and_scene(recording):
    """StaticHtml inlines the meshcat bundle and the scene: nothing is fetched from the
    network to show it (its only URLs are a WebXR controller CDN used in VR sessions)."""
    html = recording[0].read_text(encoding="utf-8")
    assert not re.search(r"<script[^>]*\ssrc=", html)
    assert not re.search(r"<link[^>]*href=\"https?:", html)
    assert "MeshCat.Viewer" in html  # the inline bundle's global is used in the page
    fetched = re.findall(r'fetch\("([^"]*)"', html)
    assert fetched and all(url.startswith("data:") for url in fetched)  # inline data only
    scene = b"".join(base64.b64decode(url.split(",", 1)[1]) for url in fetched
                     if url.startswith("data:application/octet-binary;base64,"))
    for name in (b"left_screw", b"right_screw", b"/drake/paths/driven",
                 b"/drake/paths/planned", b"animation"):
        assert name in scene, name


def test_recording_renders_offline_in_headless_chromium(recording, tmp_path):
    if not shutil.which(CHROMIUM):
        pytest.skip("chromium is not installed (.ci/run installs Debian's chromium)")
    shot = tmp_path / "shot.png"
    cmd = [CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic",
           "--no-first-run", "--disable-background-networking", "--disable-component-update",
           "--disable-sync", f"--user-data-dir={tmp_path / 'profile'}",
           # Network off: every host name fails to resolve and no proxy can be reached.
           "--host-resolver-rules=MAP * ~NOTFOUND", "--proxy-server=127.0.0.1:9",
           f"--screenshot={shot}", "--window-size=800,600", "--virtual-time-budget=6000",
           # Without it, Chromium 156 under virtual time hangs in about one run in three on
           # this page (WebGL animating every frame); with it, 20 runs in 20 finished.
           "--run-all-compositor-stages-before-draw",
           recording[0].as_uri()]
    subprocess.run(cmd, check=True, capture_output=True, timeout=120)
    import matplotlib.image

    image = matplotlib.image.imread(shot)[..., :3]
    assert image.shape[:2] == (600, 800)
    colours = np.unique((image * 255).astype(np.uint8).reshape(-1, 3), axis=0)
    assert len(colours) > 200  # shaded bodies, soil, blades: not a blank or flat page
    assert image.std() > 0.05
    # The blades' hand colours (orange dextral, green sinistral) are on screen.
    r, g, b = image[..., 0], image[..., 1], image[..., 2]
    assert np.count_nonzero((r > 0.6) & (g < 0.55) & (b < 0.25)) > 100  # orange
