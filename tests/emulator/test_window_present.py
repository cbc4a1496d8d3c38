"""How the window puts a frame on the display: what the user sees is the window's own pixels.

SDL presents a window's surface either as it is (on X11: MIT-SHM, the surface's pixels
handed to the X server) or through a streaming texture of a 3-D renderer ("framebuffer
acceleration", SDL_HINT_FRAMEBUFFER_ACCELERATION).  On a display without a GPU the
renderer is software (Mesa's llvmpipe) and costs more processor time than the tube, so a
window asks for the first unless the user has chosen; the screen shows the same pixels
either way, which a capture of an X server in memory (Xvfb) checks here.
"""
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from emulator import window as W
from emulator.machine import Machine
from emulator.png import read_png
from tests.emulator.test_window import read_xwd

REPO = Path(__file__).resolve().parents[2]


def test_a_window_on_a_display_presents_its_surface_as_it_is_unless_told(monkeypatch):
    """Without SDL_FRAMEBUFFER_ACCELERATION set, a window on a display sets it to 0 (no 3-D
    renderer between the surface and the display); a value the user set is kept, and a headless
    window leaves it alone."""
    monkeypatch.setenv(W.FRAMEBUFFER_HINT, "unset")        # (restored after the test)
    monkeypatch.delenv(W.FRAMEBUFFER_HINT)
    W.Window([Machine(width=256, height=256)], headless=True, size=(320, 240)).close()
    assert W.FRAMEBUFFER_HINT not in os.environ
    monkeypatch.setenv("SDL_VIDEODRIVER", "dummy")          # "on a display" of SDL's dummy driver
    W.Window([Machine(width=256, height=256)], size=(320, 240)).close()
    assert os.environ[W.FRAMEBUFFER_HINT] == "0"
    monkeypatch.setenv(W.FRAMEBUFFER_HINT, "opengl")
    W.Window([Machine(width=256, height=256)], size=(320, 240)).close()
    assert os.environ[W.FRAMEBUFFER_HINT] == "opengl"


CHILD = r"""
import os, sys, time
from pathlib import Path
from emulator.machine import Machine
from emulator import window as W
stop, png = Path(sys.argv[1]), sys.argv[2]
m = Machine(width=512, height=512)
W.demo_setup(m)
win = W.Window([m], drivers=W.demo_driver(60), size=(900, 560))
import pygame
print("driver", pygame.display.get_driver(), "hint", os.environ.get(W.FRAMEBUFFER_HINT), flush=True)
for _ in range(12):
    win.frame(1 / 60)
win.save_window_png(png)                     # the window's surface as presented last
print("ready", flush=True)
t0 = time.monotonic()
while not stop.exists() and time.monotonic() - t0 < 30:
    pygame.event.pump()                      # (no frame: the screen stays as presented)
    time.sleep(0.02)
win.close()
"""


def _shown_on_x(number: str, tmp_path: Path, hint: str | None):
    """(the X server's screen, the window's surface, what the child said) for a window on
    display ``number`` with SDL_FRAMEBUFFER_ACCELERATION ``hint`` (None: not set)."""
    env = dict(os.environ, DISPLAY=f":{number}", SDL_VIDEODRIVER="x11", SDL_AUDIODRIVER="dummy",
               PYTHONPATH=str(REPO))
    env.pop(W.FRAMEBUFFER_HINT, None)
    if hint is not None:
        env[W.FRAMEBUFFER_HINT] = hint
    stop, png = tmp_path / f"stop-{hint}", tmp_path / f"window-{hint}.png"
    child = subprocess.Popen([sys.executable, "-c", CHILD, str(stop), str(png)], cwd=REPO, env=env,
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        said = []
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:
            line = child.stdout.readline()
            if not line:
                break
            said.append(line.strip())
            if line.strip() == "ready":
                break
        assert "ready" in said, (said, child.stderr.read() if child.poll() is not None else "")
        time.sleep(0.2)
        dump = subprocess.run(["xwd", "-root", "-silent", "-display", f":{number}"],
                              capture_output=True, check=True, timeout=20).stdout
        stop.touch()
        assert child.wait(timeout=30) == 0
    finally:
        if child.poll() is None:
            child.kill()
            child.wait()
    return read_xwd(dump), read_png(png), said


def test_the_x_server_shows_the_windows_pixels_with_or_without_a_renderer(tmp_path):
    """On Xvfb the screen is the window's surface pixel for pixel, presented as it is (the
    default the window sets) and through SDL's renderer (the variable set to 1 by the user)."""
    if not shutil.which("Xvfb"):
        pytest.skip("Xvfb is not installed (Debian: apt-get install -y xvfb)")
    if not shutil.which("xwd"):
        pytest.skip("xwd is not installed (Debian: apt-get install -y x11-apps)")
    xvfb = subprocess.Popen(["Xvfb", "-displayfd", "1", "-screen", "0", "900x560x24", "-nolisten", "tcp"],
                            stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    try:
        number = xvfb.stdout.readline().strip()
        assert number.isdigit(), "Xvfb did not start"
        for hint, said_hint in ((None, "0"), ("1", "1")):
            screen, surface, said = _shown_on_x(number, tmp_path, hint)
            assert f"driver x11 hint {said_hint}" in said
            assert surface.shape == (560, 900, 3) and screen.shape == surface.shape
            assert np.count_nonzero(surface[:, :, 1] > 120) > 1000      # the demo's P31 green and the panels
            assert np.array_equal(screen, surface), np.argwhere((screen != surface).any(axis=2))[:5]
    finally:
        xvfb.terminate()
        xvfb.wait(timeout=10)
