"""How the window puts a frame on the display: what the user sees is the window's own pixels.

A frame is drawn in two steps: ``_compose`` reads everything it shows from the views and
their machines (tube images, panel lines, status line, overlays), ``_paint`` draws that and
nothing else; a window on a display starts computing the next frame in a thread between the
two (``_Ahead``), so the machines move on while the frame is painted and presented.  The
frame shown is the same, pixel for pixel and line for line of its panels, as one drawn with
nothing moving on.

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
import pygame
import pytest

from emulator import window as W
from emulator.machine import Machine
from emulator.png import read_png
from tests.emulator.test_window import lines_until_ready, read_xwd

REPO = Path(__file__).resolve().parents[2]


def _demo_window(**kw):
    """A headless window on the demo's segments (the display file changes every refresh)."""
    m = Machine(width=512, height=512)
    W.demo_setup(m)
    return W.Window([m], drivers=W.demo_driver(30), headless=True, size=(900, 560), **kw)


def _pixels(win) -> np.ndarray:
    return pygame.surfarray.array3d(win.surface).copy()


def test_a_frame_composed_before_the_machine_moves_on_is_painted_as_it_was(monkeypatch):
    """Compose, advance the machine a frame (as the thread ahead does), paint: the window shows
    exactly what ``draw`` shows with the machine left where it was, frame after frame; drawn
    after the advance instead, it would show something else."""
    a, b = _demo_window(), _demo_window()
    try:
        seen = []
        for k in range(8):
            shown = a._compose()
            a.advance(1 / 60)                      # the machine moves on before the frame is painted
            a._paint(shown)
            b.draw()
            assert np.array_equal(_pixels(a), _pixels(b)), k
            assert a._shown["panel"][1] == b._shown["panel"][1]
            assert a._shown["status"] == b._shown["status"]
            seen.append(_pixels(b))
            b.advance(1 / 60)
        assert not np.array_equal(seen[-1], seen[-2])           # the frames do change
        b.draw()                                                # b drawn after its advance ...
        assert not np.array_equal(_pixels(b), seen[-1])         # ... is not the frame composed before
    finally:
        a.close()
        b.close()


def test_presenting_ahead_the_panels_and_status_show_their_own_frame():
    """Frame for frame, a window that computes the next frame while it paints this one shows the
    same panel lines and status time as one that does not, though its machine is a frame on."""
    windows = [_demo_window(), _demo_window()]
    windows[1].present_ahead = True
    try:
        for k in range(8):
            done = [w.frame(1 / 60) for w in windows]
            plain, ahead = windows
            assert done[0] == done[1]
            assert ahead.view.machine.time_ns == plain.view.machine.time_ns + done[0][0]
            assert ahead._shown["panel"][1] == plain._shown["panel"][1], k
            t = f"t = {plain.view.machine.time_ns / 1e9:.6f} s"
            assert t in plain._shown["status"][1] and t in ahead._shown["status"][1]
            status = plain.layout_rects()[2]
            assert np.array_equal(_pixels(plain)[:, :status.y], _pixels(ahead)[:, :status.y])
        segments = [line for y, line in plain._shown["panel"][1].items() if "SEGMENT" in str(line)]
        assert segments                                         # the segment table is on the panel
    finally:
        for w in windows:
            w.close()


def test_an_error_while_painting_waits_for_the_thread_ahead(monkeypatch):
    """A frame that fails while painting returns only when the thread ahead has finished (no
    thread is left running the machine)."""
    win = _demo_window()
    win.present_ahead = True
    try:
        win.frame(1 / 60)
        threads = []
        real = W._Ahead

        def spy(*args):
            threads.append(real(*args))
            return threads[-1]

        def broken(frame):
            raise RuntimeError("painting failed")

        monkeypatch.setattr(W, "_Ahead", spy)
        monkeypatch.setattr(win, "_paint", broken)
        with pytest.raises(RuntimeError, match="painting failed"):
            win.frame(1 / 60)
        assert threads and not threads[0]._thread.is_alive()
    finally:
        win.close()


def test_only_a_window_on_x11_chooses_how_its_surface_is_presented(monkeypatch):
    """SDL_FRAMEBUFFER_ACCELERATION is set (to 0) only by a window on X11 (the test under Xvfb
    below); elsewhere, here SDL's dummy driver with and without ``headless``, it is left alone
    (SDL's Wayland driver, for one, has no surface of its own to present without a renderer)."""
    monkeypatch.setenv(W.FRAMEBUFFER_HINT, "unset")        # (restored after the test)
    monkeypatch.delenv(W.FRAMEBUFFER_HINT)
    monkeypatch.setenv("SDL_VIDEODRIVER", "dummy")
    for headless in (True, False):
        W.Window([Machine(width=256, height=256)], headless=headless, size=(320, 240)).close()
        assert W.FRAMEBUFFER_HINT not in os.environ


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
        said = lines_until_ready(child, 60)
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
    variable unset: the window sets it to 0) and through SDL's renderer (set to 1 by the user:
    the window keeps it)."""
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
