"""Benchmark of the pygame view: window frames per wall second on a busy display file.

``run()`` returns (wall time, ``time.perf_counter``; SDL's dummy video driver):

* ``window_fps_2k``: window frames per wall second (events, advance simulated time at
  x1, draw the 1024 x 1024 P31 tube shown at 769 x 769 in a 1280 x 800 window, all
  three panels on, flip) with a display file of 2,000 vectors: random walks of LINE_REL
  vectors of mean length 100 screen units.  Each frame advances 1/60 s and a 40th of the
  display processor's refresh period (``frame_wall_s``), so the 80 frames measured meet the
  refresh at 40 phases evenly spread, twice over, as a window paced by the wall clock
  meets it at every phase (what a frame's advance costs depends on where in the
  refresh it ends: about 1.3 ms in step with it, 2 to 6 ms out of step).  The five
  frames before (warm-up) advance 1/60 s each whatever the wall clock says, so the
  phases are the same in every run, headless or on Xvfb.
* ``tube_image_ms_2k``: of one frame, the milliseconds spent in ``Machine.screen``
  (``CRT.image``: the eye-integrated, tone-mapped tube image).
* ``advance_ms_2k``: milliseconds per frame running the machine (``Machine.run_until``).
* ``draw_other_ms_2k``: the rest of a frame (scaling, blitting, panels, flip).
* ``frame_cpu_ms_2k``: processor time of one frame, all threads (``time.process_time``).
* ``tube_shown``: the size the tube is shown at, pixels.
* ``window_fps_2k_x11``: the same frames *presented* on a real X server (Xvfb at 1400 x 900,
  the window 1400 x 900): what a user sees in the status line. ``None`` with
  ``window_x11_reason`` when no X server can be started (Debian's xvfb is not installed).
  The window hands its surface to the X server as it is (``SDL_FRAMEBUFFER_ACCELERATION``
  0, what ``Window`` sets unless the environment says otherwise).
* ``worker_cpu_ms_2k_x11``: of a frame on Xvfb, the processor time of the thread that
  computes the next frame while this one is painted and presented (advance, tube image);
  ``frame_cpu_ms_2k_x11``, ``tube_shown_x11``: those figures of the frames on Xvfb.
* ``window_fps_2k_x11_renderer``: the same on Xvfb with ``SDL_FRAMEBUFFER_ACCELERATION=1``:
  the surface presented through SDL's 3-D renderer (here Mesa's software one), what SDL
  chooses by itself on a display without a GPU; ``frame_cpu_ms_2k_x11_renderer`` its
  processor time a frame (the renderer's threads are the process's).
* ``..._whole_scaled``: the same figures, in the same run, of a window that renders the
  tube whole (1024 x 1024) and scales it to the size shown (``tube_at_shown_size=False``,
  what the window did before it rendered the tube at the size it shows it).
"""
from __future__ import annotations

import os
import time

import numpy as np

os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
os.environ.setdefault("SDL_AUDIODRIVER", "dummy")

VECTORS = 2000
MEAN_LENGTH_UNITS = 100
WALKS = 20
FRAMES = 80
PHASES = 40                   # frames per sweep of the refresh's phase (FRAMES: two sweeps)


def frame_wall_s(machine) -> float:
    """The wall time each measured frame stands for: 1/60 s and a ``PHASES``-th of the
    machine's refresh period, so that successive frames end at phases of the refresh
    spread evenly over it (a fixed 1/60 s would end every frame at nearly the same one)."""
    return 1.0 / 60.0 + machine.refresh_period_ns / PHASES / 1e9


def random_walk_words(vectors: int = VECTORS, mean_length_units: float = MEAN_LENGTH_UNITS,
                      walks: int = WALKS, seed: int = 1) -> np.ndarray:
    """Display code: ``walks`` random walks of LINE_REL vectors that stay on the 1024-unit tube face."""
    from firmware import isa

    rng = np.random.default_rng(seed)
    out = [isa.encode("SET_INTENSITY", imm=6)]
    per_walk = vectors // walks
    for w in range(walks):
        x, y = (int(v) for v in rng.integers(100, 924, size=2))
        out.append(isa.encode("MOVE_ABS", x, y))
        for _ in range(per_walk):
            length = rng.uniform(0.5, 1.5) * mean_length_units
            angle = rng.uniform(0, 2 * np.pi)
            dx, dy = int(round(length * np.cos(angle))), int(round(length * np.sin(angle)))
            if not 0 <= x + dx <= 1023:          # reflect at the edge of the tube face
                dx = -dx
            if not 0 <= y + dy <= 1023:
                dy = -dy
            x, y = x + dx, y + dy
            out.append(isa.encode("LINE_REL", dx, dy))
    return isa.words(*out)


def build_machine():
    from emulator.machine import Machine

    m = Machine(width=1024, height=1024, phosphor="P31")
    with m.at_sync() as store:
        store.create_segment(1)
        store.append(random_walk_words())
        store.close_segment()
    return m


def measure(headless: bool = True, size=(1280, 800), tube_at_shown_size: bool = True) -> dict:
    from emulator.window import Window

    m = build_machine()
    win = Window([m], headless=headless, size=size, panels=True, tube_at_shown_size=tube_at_shown_size)
    spent = {"image": 0.0, "advance": 0.0}

    def timed(fn, what):
        def wrapper(*args, **kwargs):
            t0 = time.perf_counter()
            result = fn(*args, **kwargs)
            spent[what] += time.perf_counter() - t0
            return result
        return wrapper

    try:
        win.run(frames=5, wall_dt_s=1.0 / 60.0)  # warm up (frame trace recorded, fonts cached), not wall-paced
        step = frame_wall_s(m)
        m.crt.image = timed(m.crt.image, "image")
        m.run_until = timed(m.run_until, "advance")
        ahead0 = win.ahead_cpu_s
        cpu0 = time.process_time()
        t0 = time.perf_counter()
        for _ in range(FRAMES):
            win.frame(step)
        wall = time.perf_counter() - t0
        cpu = time.process_time() - cpu0
        frame_ms = wall / FRAMES * 1e3
        image_ms = spent["image"] / FRAMES * 1e3
        advance_ms = spent["advance"] / FRAMES * 1e3
        return {
            "window_fps_2k": FRAMES / wall,
            "tube_image_ms_2k": image_ms,
            "advance_ms_2k": advance_ms,
            "draw_other_ms_2k": frame_ms - image_ms - advance_ms,
            "frame_cpu_ms_2k": cpu / FRAMES * 1e3,
            "worker_cpu_ms_2k": (win.ahead_cpu_s - ahead0) / FRAMES * 1e3,
            "tube_shown": list(win._tiles[0][1].size),
        }
    finally:
        win.close()


def _x11(tube_at_shown_size: bool = True, env: dict | None = None) -> tuple[dict | None, str]:
    """``measure`` in a child process on an Xvfb display of 1400 x 900 (window 1400 x 900);
    ``env``: variables set for it besides."""
    import json
    import shutil
    import subprocess
    import sys

    if shutil.which("Xvfb") is None:
        return None, "Xvfb is not installed (Debian package xvfb)"
    display = f":{90 + os.getpid() % 9}"
    xvfb = subprocess.Popen(["Xvfb", display, "-screen", "0", "1400x900x24", "-nolisten", "tcp"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        time.sleep(1.0)                          # let the server come up
        if xvfb.poll() is not None:
            return None, "Xvfb did not start"
        env = dict(os.environ, DISPLAY=display, SDL_VIDEODRIVER="x11", **(env or {}))
        code = ("import json; from tools.bench.window import measure; "
                f"print(json.dumps(measure(headless=False, size=(1400, 900), tube_at_shown_size={tube_at_shown_size})))")
        out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=300)
        if out.returncode != 0:
            return None, "the window did not open on Xvfb: " + out.stderr.strip().splitlines()[-1:][0]
        return json.loads(out.stdout.strip().splitlines()[-1]), ""
    finally:
        xvfb.terminate()
        xvfb.wait(timeout=10)


def _x11_fps() -> tuple[float | None, str]:
    """``window_fps_2k`` measured on an Xvfb display of 1400 x 900 (None and why, without one)."""
    result, reason = _x11()
    return (None if result is None else result["window_fps_2k"]), reason


def run() -> dict:
    result = measure()
    whole = measure(tube_at_shown_size=False)
    result["window_fps_2k_whole_scaled"] = whole["window_fps_2k"]
    result["frame_cpu_ms_2k_whole_scaled"] = whole["frame_cpu_ms_2k"]
    result["tube_image_ms_2k_whole_scaled"] = whole["tube_image_ms_2k"]
    x11, reason = _x11()
    result["window_fps_2k_x11"] = None if x11 is None else x11["window_fps_2k"]
    if x11 is None:
        result["window_x11_reason"] = reason
        return result
    result["worker_cpu_ms_2k_x11"] = x11["worker_cpu_ms_2k"]
    result["frame_cpu_ms_2k_x11"] = x11["frame_cpu_ms_2k"]
    result["tube_shown_x11"] = x11["tube_shown"]
    x11_whole, _ = _x11(tube_at_shown_size=False)
    if x11_whole is not None:
        result["window_fps_2k_x11_whole_scaled"] = x11_whole["window_fps_2k"]
        result["worker_cpu_ms_2k_x11_whole_scaled"] = x11_whole["worker_cpu_ms_2k"]
    renderer, _ = _x11(env={"SDL_FRAMEBUFFER_ACCELERATION": "1"})
    if renderer is not None:
        result["window_fps_2k_x11_renderer"] = renderer["window_fps_2k"]
        result["frame_cpu_ms_2k_x11_renderer"] = renderer["frame_cpu_ms_2k"]
    return result
