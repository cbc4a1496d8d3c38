"""The pygame view: a tube shown in real time, paced without changing what the machine computes.

The window advances each machine by ``min(wall dt, cap) * speed`` of simulated
time per frame, or steps it one display-processor instruction or one refresh
frame at a time; keys act on the focused workstation.  Tests run under SDL's
dummy video driver and drive the window with real pygame events; one test
opens a real X window under Xvfb and captures it from the X server.
"""
import os
import random
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pygame
import pytest

from emulator import window as W
from emulator.demo import run_demo
from emulator.machine import Machine
from emulator.png import read_png
from firmware import isa

REPO = Path(__file__).resolve().parents[2]
PERIOD_NS = 16_666_700          # VectorTiming.refresh_period_ns: the 60 Hz line sync


def small_machine(**kw):
    return Machine(width=256, height=256, **kw)


@pytest.fixture
def make_window(tmp_path):
    made = []

    def make(machines=None, **kw):
        if machines is None:
            machines = [small_machine()]
        kw.setdefault("size", (640, 400))
        kw.setdefault("screenshot_dir", tmp_path)
        kw.setdefault("record_dir", tmp_path)
        win = W.Window(machines, headless=True, **kw)
        made.append(win)
        return win

    yield make
    for win in made:
        win.close()


def lines_until_ready(child, seconds: float) -> list[str]:
    """What a window started in a child process printed until it said "ready" (asserted)."""
    said = []
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        line = child.stdout.readline()
        if not line:
            break
        said.append(line.strip())
        if line.strip() == "ready":
            break
    assert "ready" in said, (said, child.stderr.read() if child.poll() is not None else "")
    return said


def key(k, unicode="", mod=0):
    return pygame.event.Event(pygame.KEYDOWN, key=k, mod=mod, unicode=unicode)


def press(win, k, unicode="", mod=0):
    """Post a KEYDOWN the way SDL does and let the window take it in one frame of no wall time."""
    pygame.event.post(key(k, unicode, mod))
    win.frame(0.0)


# One vector from the origin (where the beam rests after reset) to (300, 400):
#   00000  LINE_ABS 300, 400     3 fetch cycles + ceil(500 / 5) slew cycles = 103
#   00003  END_FRAME
#   00004  JUMP 0
ONE_VECTOR = isa.words(isa.encode("LINE_ABS", 300, 400), isa.encode("END_FRAME"), isa.encode("JUMP", 0))


def test_each_frame_advances_wall_dt_times_speed_and_space_pauses(make_window):
    """Space stops simulated time for the focused machine; Space again lets it run on."""
    win = make_window()
    m = win.view.machine
    win.frame(0.01)
    assert m.time_ns == 10_000_000
    press(win, pygame.K_SPACE, " ")
    assert win.view.paused
    win.frame(0.05)
    assert m.time_ns == 10_000_000
    press(win, pygame.K_SPACE, " ")
    win.frame(0.05)
    assert m.time_ns == 60_000_000


def test_a_stalled_frame_advances_at_most_the_cap(make_window):
    win = make_window(max_frame_s=0.1)
    win.frame(3.0)                      # e.g. the window was dragged for three seconds
    assert win.view.machine.time_ns == 100_000_000


def test_period_steps_exactly_one_instruction(make_window):
    """'.' executes one instruction: +1 instruction, +103 cycles for the 500-unit vector, beam at its end."""
    win = make_window()
    m = win.view.machine
    m.load(ONE_VECTOR)
    p = m.processor
    press(win, pygame.K_PERIOD, ".")
    assert win.view.paused                      # stepping stops the free run
    assert p.instructions == 1
    assert p.cycles == 103
    assert m.time_ns == 103 * 100               # 100 ns display-processor cycles
    assert p.pc == 3
    assert m.beam == (300.0, 400.0, False)
    assert win.handle_key(".") == 1             # END_FRAME: one fetch cycle
    assert p.instructions == 2 and p.cycles == 104 and p.waiting_sync


def test_comma_steps_one_refresh_frame(make_window):
    win = make_window()
    m = win.view.machine
    m.load(ONE_VECTOR)
    p = m.processor
    press(win, pygame.K_COMMA, ",")
    assert m.time_ns == PERIOD_NS
    assert p.frames == 1
    press(win, pygame.K_COMMA, ",")
    assert m.time_ns == 2 * PERIOD_NS and p.frames == 2
    assert p.refresh_hz == pytest.approx(1e9 / PERIOD_NS)


def test_brackets_set_slow_motion_down_to_a_thousandth_of_real_time(make_window):
    """At x1/1000 one 1/60 s window frame is 16.667 us of simulated time: the beam is seen mid-vector."""
    win = make_window()
    m = win.view.machine
    # 00000  LINE_ABS 1000, 0    3 + 200 cycles: the beam slews for 20 us from t = 300 ns
    m.load(isa.words(isa.encode("LINE_ABS", 1000, 0), isa.encode("END_FRAME"), isa.encode("JUMP", 0)))
    press(win, pygame.K_RIGHTBRACKET, "]")
    assert win.view.speed == 2
    for _ in range(len(W.SPEEDS) + 2):
        press(win, pygame.K_LEFTBRACKET, "[")
    assert win.view.speed == pytest.approx(1 / 1000)
    assert win.view.slow_motion
    win.frame(1 / 60)
    assert m.time_ns == 16_667
    x, y, on = m.beam
    assert on and y == 0.0
    assert x == pytest.approx((16_667 - 300) / 20_000 * 1000)
    # the beam spot is marked on the tube: a white ring of radius 5 around the beam's pixel
    px, py = win.units_to_pixel(0, x, y)
    box = pygame.surfarray.array3d(win.surface)[px - 6:px + 7, py - 6:py + 7]
    assert (box == 255).all(axis=2).sum() >= 8
    assert not (box[6, 6] == 255).all()           # a ring: the spot itself stays visible
    for _ in range(len(W.SPEEDS) + 2):
        press(win, pygame.K_RIGHTBRACKET, "]")
    assert win.view.speed == 8 and not win.view.slow_motion


def test_measured_speed_is_simulated_seconds_per_wall_second(make_window):
    win = make_window()
    v = win.view
    v.note_wall(10.0)
    v.advance(50_000_000)
    v.note_wall(10.5)
    assert v.measured_speed() == pytest.approx(0.1)


def test_p_cycles_the_phosphor_through_every_type(make_window):
    win = make_window()
    m = win.view.machine
    names = sorted(W.PHOSPHORS)
    start = m.crt.phosphor.name
    seen = []
    for _ in names:
        press(win, pygame.K_p, "p")
        seen.append(m.crt.phosphor.name)
    assert seen[-1] == start
    assert sorted(seen) == names
    assert seen[0] == names[(names.index(start) + 1) % len(names)]


def test_s_saves_the_tube_as_a_png(make_window, tmp_path):
    win = make_window()
    m = win.view.machine
    W.demo_setup(m)
    win.frame(0.03)
    path = win.handle_event(key(pygame.K_s, "s"))
    assert Path(path).parent == tmp_path
    saved = read_png(path)
    assert saved.shape == (256, 256, 3)
    assert np.array_equal(saved, m.screen)
    assert saved.max() > 100                       # the demo's picture, not a dark tube


def test_shift_s_saves_the_whole_window(make_window, tmp_path):
    win = make_window()
    win.frame(0.0)
    path = win.handle_event(key(pygame.K_s, "S", pygame.KMOD_LSHIFT))
    assert read_png(path).shape == (400, 640, 3)


def test_r_records_an_animation_in_simulated_time(make_window, tmp_path):
    """R starts a recording at 30 pictures per *simulated* second, whatever the window's frame rate;
    R again writes it as an animated PNG whose frames last 1/30 s: it plays at the hardware's speed."""
    from PIL import Image

    win = make_window(drivers=W.demo_driver(120, spin_every=1))    # the spinner turns every refresh
    W.demo_setup(win.view.machine)
    press(win, pygame.K_r, "r")
    assert win.view.recording
    for _ in range(6):
        win.frame(1 / 60)                       # 0.1 s of simulated time at x1
    path = win.handle_key("r")
    assert not win.view.recording and path.parent == tmp_path and path.suffix == ".png"
    assert win.view.last_recording == str(path)
    with Image.open(path) as im:
            # pictures at t = 0, 1/30, 2/30, 3/30 s, each shown for 1/30 s
        assert im.n_frames == 4
        durations = []
        for i in range(im.n_frames):
            im.seek(i)
            durations.append(im.info["duration"])
    assert durations == pytest.approx([1000 / 30] * 4)
    # the same advances headless give the same pictures
    second = win.handle_key("r")
    assert second != path


def test_a_recording_stops_by_itself_at_its_limit(make_window):
    win = make_window(record_limit=3)
    press(win, pygame.K_r, "r")
    for _ in range(10):
        win.frame(1 / 60)
    assert not win.view.recording and win.view.last_recording is not None


def test_panels_help_and_full_screen_toggle(make_window):
    win = make_window()
    for k, attr in ((pygame.K_l, "show_listing"), (pygame.K_t, "show_segments"), (pygame.K_g, "show_registers")):
        assert getattr(win, attr)
        press(win, k, chr(k))
        assert not getattr(win, attr)
    tube, panel, status = win.layout_rects()
    assert panel.w == 0 and tube.w == 640            # all panels off: the tube gets the width
    press(win, pygame.K_g, "g")
    tube, panel, _ = win.layout_rects()
    assert panel.w > 0 and tube.w + panel.w == 640
    press(win, pygame.K_SLASH, "?", pygame.KMOD_LSHIFT)
    assert win.show_help
    press(win, pygame.K_h, "h")
    assert not win.show_help
    press(win, pygame.K_f, "f")
    assert win.fullscreen and win.surface.get_size() == pygame.display.get_desktop_sizes()[0]
    press(win, pygame.K_f, "f")
    assert not win.fullscreen and win.surface.get_size() == (640, 400)
    press(win, pygame.K_ESCAPE)
    assert not win.running


def test_listing_follows_the_program_counter(make_window):
    """The display-file panel lists instructions around the PC, the PC's own line marked."""
    win = make_window()
    m = win.view.machine
    W.demo_setup(m)
    for _ in range(5):
        win.handle_key(".")
        lines = m.listing(3, 6)
        pcs = [(a, t) for a, t, is_pc, _ in lines if is_pc]
        pc = m.processor.pc
        assert pcs == [(pc, isa.format_instruction(isa.decode_at(m.memory.words, pc)))]
        addrs = [a for a, _, _, _ in lines]
        assert addrs == sorted(addrs)
    # the refresh program calls the first segment: its code is listed under its label
    first = m.display_file.segments[0]
    labels = {a: label for a, _, _, label in m.listing(10_000, 10_000) if label}
    assert labels[first.start] == f"segment {first.name}"


def test_link_bytes_come_from_a_callback_or_a_link_endpoint(make_window):
    class Endpoint:
        stats = {"bytes_received": 1234, "bytes_sent": 5}

    win = make_window([small_machine(), small_machine()], link_stats=[lambda: 77, Endpoint()])
    assert win.views[0].link_bytes_received() == 77
    assert win.views[1].link_bytes_received() == 1234
    assert make_window().view.link_bytes_received() == 0


def test_several_workstations_tab_moves_the_focus_and_keys_act_on_it(make_window):
    a, b = small_machine(), small_machine()
    a.load(ONE_VECTOR)
    b.load(ONE_VECTOR)
    win = make_window([a, b])
    win.frame(0.0)
    assert len(win._tiles) == 2                  # tiled side by side
    press(win, pygame.K_TAB)
    assert win.focus == 1
    press(win, pygame.K_PERIOD, ".")
    assert (a.processor.instructions, b.processor.instructions) == (0, 1)
    win.frame(0.01)
    assert a.time_ns == 10_000_000 and b.time_ns == 103 * 100     # b is paused by its step
    press(win, pygame.K_w, "w")
    assert win.layout == "tabs" and [i for i, _ in win._tiles] == [1]


def test_the_mouse_is_a_light_pen_in_screen_units(make_window):
    win = make_window([small_machine(), small_machine()])
    win.frame(0.0)
    index, rect = win._tiles[1]
    pygame.event.post(pygame.event.Event(pygame.MOUSEMOTION, pos=rect.center, rel=(0, 0), buttons=(0, 0, 0)))
    win.frame(0.0)
    x, y = win.views[1].pen
    assert x == pytest.approx(512, abs=1024 / rect.w + 1) and y == pytest.approx(512, abs=1024 / rect.h + 1)
    assert win.views[0].pen is None
    pygame.event.post(pygame.event.Event(pygame.MOUSEBUTTONDOWN, pos=rect.topleft, button=1))
    win.frame(0.0)
    x, y = win.views[1].pen
    assert win.focus == 1 and win.views[1].pen_pressed
    assert x < 1024 / rect.w + 1 and y > 1023 - 1024 / rect.h - 1       # top left: x 0, y 1023 (y up)
    pygame.event.post(pygame.event.Event(pygame.MOUSEMOTION, pos=(1, 1), rel=(0, 0), buttons=(0, 0, 0)))
    win.frame(0.0)
    assert win.views[1].pen is None                  # off the tubes


def test_pacing_never_changes_the_pixels(make_window):
    """Uneven wall time, pauses, steps and a phosphor change: a headless replay gives the same tube."""
    m = small_machine()
    W.demo_setup(m)
    driver = W.demo_driver(frames=30)
    win = make_window([m], drivers=driver, keep_log=True)
    rng = random.Random(7)
    for i in range(40):
        if i == 10:
            win.handle_key(".")
            win.handle_key(".")
            win.handle_key(",")
            win.handle_key("space")
        if i == 25:
            win.handle_key("p")
        win.advance(rng.uniform(0.0, 0.04))
    win.frame(0.0)
    assert win.view.driver_frames > 10
    twin = small_machine()
    W.demo_setup(twin)
    W.replay(twin, win.view.log, driver)
    assert twin.time_ns == m.time_ns
    assert twin.processor.cycles == m.processor.cycles
    assert np.array_equal(twin.screen, m.screen)


def test_the_driver_sees_the_same_instants_as_the_headless_demo(make_window):
    """The demo's display file changes at the same simulated instants, window or not."""
    frames = 12
    seen_headless = []
    headless = small_machine()
    run_demo(headless, frames=frames, on_frame=lambda mm, f: seen_headless.append((f, mm.time_ns)))
    seen_window = []
    driver = W.demo_driver(frames=frames)
    shot = {}

    def watching(mm, f):
        driver(mm, f)
        seen_window.append((f, mm.time_ns))
        if f == frames:
            shot["screen"] = mm.screen

    m = small_machine()
    W.demo_setup(m)
    win = make_window([m], drivers=watching)
    rng = random.Random(3)
    while win.view.driver_frames < frames:
        win.advance(rng.uniform(0.001, 0.03))
    assert seen_window[:frames] == seen_headless
    assert np.array_equal(shot["screen"], headless.screen)


def test_display_available_is_false_without_a_display(monkeypatch):
    monkeypatch.setenv("SDL_VIDEODRIVER", "dummy")
    assert W.display_available() is False
    if sys.platform.startswith("linux"):
        monkeypatch.delenv("SDL_VIDEODRIVER")
        monkeypatch.delenv("DISPLAY", raising=False)
        monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
        assert W.display_available() is False


def test_bad_arguments_are_refused():
    with pytest.raises(ValueError):
        W.Window([], headless=True)
    with pytest.raises(ValueError):
        W.Window([small_machine()], headless=True, layout="grid")
    v = W.View(small_machine())
    with pytest.raises(ValueError):
        v.advance(-1)
    assert v.machine.time_ns == 0


# --------------------------------------------------------------------------- a real X window

def read_xwd(data: bytes) -> np.ndarray:
    """An X Window Dump (X11 XWDFile.h: 25 big-endian CARD32 header fields) of a 24-bit TrueColor screen."""
    h = np.frombuffer(data[:100], dtype=">u4")
    header_size, version, width, height = int(h[0]), int(h[1]), int(h[4]), int(h[5])
    byte_order, bpp, bytes_per_line, ncolors = int(h[7]), int(h[11]), int(h[12]), int(h[19])
    masks = int(h[14]), int(h[15]), int(h[16])
    assert version == 7 and bpp in (24, 32), (version, bpp)
    offset = header_size + 12 * ncolors
    nbytes = bpp // 8
    rows = np.frombuffer(data, dtype=np.uint8, count=height * bytes_per_line, offset=offset)
    pix = rows.reshape(height, bytes_per_line)[:, :width * nbytes].reshape(height, width, nbytes).astype(np.uint32)
    if byte_order == 1:                                  # MSBFirst: most significant byte first
        pix = pix[:, :, ::-1]
    px = sum(pix[:, :, i] << (8 * i) for i in range(nbytes))
    out = np.zeros((height, width, 3), dtype=np.uint8)
    for c, mask in enumerate(masks):
        shift = (mask & -mask).bit_length() - 1
        out[:, :, c] = (px & mask) >> shift
    return out


CHILD = r"""
import sys, time
from pathlib import Path
from emulator.machine import Machine
from emulator import window as W
stop = Path(sys.argv[1])
print("available", W.display_available(), flush=True)
m = Machine(width=512, height=512)
W.demo_setup(m)
win = W.Window([m], drivers=W.demo_driver(60), size=(900, 560))
import pygame
print("driver", pygame.display.get_driver(), flush=True)
win.run(frames=12)
print("ready", flush=True)
t0 = time.monotonic()
while not stop.exists() and time.monotonic() - t0 < 20:
    win.run(frames=1)
win.close()
"""


def test_a_real_window_under_xvfb_shows_the_glow(tmp_path):
    """An X server in memory: the window opens on it, and a capture of the X screen shows P31 green."""
    if not shutil.which("Xvfb"):
        pytest.skip("Xvfb is not installed (Debian: apt-get install -y xvfb)")
    if not shutil.which("xwd"):
        pytest.skip("xwd is not installed (Debian: apt-get install -y x11-apps)")
    xvfb = subprocess.Popen(["Xvfb", "-displayfd", "1", "-screen", "0", "1024x640x24", "-nolisten", "tcp"],
                            stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    child = None
    try:
        number = xvfb.stdout.readline().strip()      # Xvfb picks a free display and tells its number
        assert number.isdigit(), "Xvfb did not start"
        env = dict(os.environ, DISPLAY=f":{number}", SDL_VIDEODRIVER="x11", SDL_AUDIODRIVER="dummy",
                   PYTHONPATH=str(REPO))
        stop = tmp_path / "stop"
        child = subprocess.Popen([sys.executable, "-c", CHILD, str(stop)], cwd=REPO, env=env,
                                 stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        said = lines_until_ready(child, 30)
        assert "available True" in said and "driver x11" in said
        dump = subprocess.run(["xwd", "-root", "-silent", "-display", f":{number}"],
                              capture_output=True, check=True, timeout=20).stdout
        stop.touch()
        assert child.wait(timeout=20) == 0
        img = read_xwd(dump).astype(int)
        assert img.shape == (640, 1024, 3)
        r, g, b = img[:, :, 0], img[:, :, 1], img[:, :, 2]
        glow = (g > 120) & (g > r + 40) & (g > b + 40)       # P31 green (530 nm) lines of the demo
        assert glow.sum() > 2000
        # the glow is on the tube (left part of the window), not in the text panels
        ys, xs = np.nonzero(glow)
        assert np.median(xs) < 560
    finally:
        if child is not None and child.poll() is None:
            child.kill()
            child.wait()
        xvfb.terminate()
        xvfb.wait(timeout=10)


def test_a_tektronix_terminal_in_the_window_takes_the_mouse_as_its_gin_crosshair():
    """ESC SUB puts the 4014 in GIN mode: the mouse moves the crosshair, a key sends the report."""
    from emulator.tek_terminal import TekDisplay, TekTerminal
    from firmware import tek

    term = TekTerminal()
    shown = TekDisplay(term)
    term.feed(b"\x1d" + tek.encode_address(0, 0) + tek.encode_address(4000, 3000) + b"\x1f", now_ns=0)
    win = W.Window([shown], headless=True)
    try:
        win.run(5)
        term.feed(b"\x1b\x1a", now_ns=term.now_ns)          # ESC SUB: GIN mode
        win.run(2)
        assert shown.gin_active
        rect = dict(win._tiles)[0]
        pos = (rect.x + rect.w // 4, rect.y + rect.h // 2)    # a quarter across, half-way down
        win.handle_event(pygame.event.Event(pygame.MOUSEMOTION, pos=pos, rel=(0, 0), buttons=(0, 0, 0)))
        assert abs(term.crosshair_x - 1024) <= 8 and abs(term.crosshair_y - 1560) <= 8
        reply = win.handle_event(pygame.event.Event(pygame.KEYDOWN, key=pygame.K_a, mod=0, unicode="a"))
        assert reply == tek.gin_report(ord("a"), term.crosshair_x, term.crosshair_y, b"\r")
        assert not shown.gin_active and bytes(term.output).endswith(reply)
        assert any("GIN" in line or "mode" in line for line in shown.status_lines())
    finally:
        win.close()


def test_the_mouse_over_a_random_scan_tube_is_the_machines_light_pen(make_window):
    """Moving the mouse over the tube holds the light pen there (the machine senses it);
    leaving the tube, or the window, lifts it.  The registers panel shows the last pick."""
    from firmware.displaycode import DisplayCode
    m = small_machine()
    with m.at_sync() as store:
        store.create_segment(4)
        store.append(DisplayCode().polyline(np.array([[0, 512], [1023, 512]])).words())
        store.close_segment()
        store.set_detectability(4, True)
    win = make_window([m])
    win.frame(0.0)
    _, rect = win._tiles[0]
    pygame.event.post(pygame.event.Event(pygame.MOUSEMOTION, pos=rect.center, rel=(0, 0), buttons=(0, 0, 0)))
    win.frame(0.0)
    assert m.light_pen == win.views[0].pen and m.light_pen is not None
    x, y = m.light_pen
    assert abs(y - 512) < 1024 / rect.h + 1
    m.run_frames(2)
    assert m.pen_hit is not None and m.pen_hit[1] == 4
    lines = [text for text, _ in win._register_lines(win.views[0])]
    assert any(text.startswith("pick segment 4 at ") for text in lines)
    pygame.event.post(pygame.event.Event(pygame.MOUSEMOTION, pos=(rect.right + 5, rect.bottom + 5),
                                         rel=(0, 0), buttons=(0, 0, 0)))
    win.frame(0.0)
    assert m.light_pen is None and win.views[0].pen is None
    pygame.event.post(pygame.event.Event(pygame.MOUSEMOTION, pos=rect.center, rel=(0, 0), buttons=(0, 0, 0)))
    win.frame(0.0)
    assert m.light_pen is not None
    if hasattr(pygame, "WINDOWLEAVE"):
        pygame.event.post(pygame.event.Event(pygame.WINDOWLEAVE))
        win.frame(0.0)
        assert m.light_pen is None


@pytest.mark.parametrize("device", __import__("emulator.registry", fromlist=["names"]).names())
def test_every_device_shows_in_the_window_with_its_panels(make_window, device):
    """Each board of the registry runs the demo in the window; the registers panel is the board's
    own status lines, the listing is its own, and stepping works whatever the hardware."""
    from emulator import registry

    m = Machine(device=device, **registry.entry(device).board_class().preview_options())
    win = make_window([m], drivers=W.demo_driver(30))
    W.demo_setup(m)
    for _ in range(3):
        win.frame(1 / 60)
    shown = [line for line, _ in win._register_lines(win.view)]
    assert shown[0].startswith(f"ws1  {device}  {m.hardware_name}")
    assert shown[1:1 + len(m.status_lines())] == m.status_lines()
    t = m.time_ns
    win.handle_key(".")                                  # one unit of the hardware's work
    win.handle_key(",")                                  # one refresh period
    assert m.time_ns > t and win.view.paused
    assert all(isinstance(a, int) and isinstance(text, str) for a, text, _, _ in m.listing(4, 8))


def test_the_mouse_and_function_keys_are_a_served_workstations_gks_input(make_window):
    """Over a served workstation the mouse is the GKS locator (a click its trigger) and F1..F12 are
    CHOICE 1..12, delivered to the firmware's input devices at the machine's simulated time."""
    from emulator import gks
    from emulator.serial_link import open_channel
    from emulator.workstation import WorkstationServer

    m = small_machine()
    server = WorkstationServer(m, open_channel("emu://window-input"))
    g = gks.GKS()
    g.open_gks()
    g.open_workstation(1, "emu://window-input", idle=lambda: server.step(1_000_000), timeout_s=5)
    try:
        g.activate_workstation(1)
        g.set_locator_mode(1, 1, gks.SAMPLE)
        win = make_window([m], runners=[server.step], input_sinks=[server.consumer.interpreter.inject_at_units])
        win.frame(0.0)
        tube = dict(win._tiles)[0]
        pos = (tube.x + tube.w // 4, tube.y + tube.h // 4)               # a quarter in from the top left
        pygame.event.post(pygame.event.Event(pygame.MOUSEMOTION, pos=pos, rel=(0, 0), buttons=(0, 0, 0)))
        win.frame(1 / 60)
        tnr, (x, y) = g.sample_locator(1, 1)
        assert x == pytest.approx(0.25, abs=0.01) and y == pytest.approx(0.75, abs=0.01)
        g.set_choice_mode(1, 1, gks.EVENT)
        win.handle_event(pygame.event.Event(pygame.KEYDOWN, key=pygame.K_F3, mod=0, unicode=""))
        win.frame(1 / 60)
        assert g.await_event(1.0)[:2] == (1, gks.input.CHOICE)
        assert g.get_choice() == (gks.OK, 3)
    finally:
        g.emergency_close_gks()


def test_m_steps_a_3d_scenes_shading_and_method(make_window):
    from devices.raster_scan import PREVIEW_160x120_60
    from emulator.demo import _cube_interpreters, run_demo

    m = run_demo(Machine("raster", timing=PREVIEW_160x120_60), frames=1, scene="cube")
    win = make_window([m])
    assert win.handle_key("m") == "3-D: flat shading, zbuffer"
    assert _cube_interpreters[m].shading3d == "flat"
    assert any(k == "M" for k, _ in W.KEY_HELP)


def test_changed_boxes_cover_every_pixel_that_changed_and_nothing_when_none_did():
    rng = np.random.default_rng(1)
    for h, w in ((256, 256), (195, 256), (300, 417), (33, 65)):
        a = rng.integers(0, 255, (h, w, 3), dtype=np.uint8)
        b = a.copy()
        assert W.changed_boxes(a, b) == []
        ys, xs = rng.integers(0, h, 6), rng.integers(0, w, 6)
        b[ys, xs, rng.integers(0, 3, 6)] ^= 1
        boxes = W.changed_boxes(a, b)
        assert boxes and all(0 <= x0 < x1 <= w and 0 <= y0 < y1 <= h for x0, y0, x1, y1 in boxes)
        for y, x in zip(ys.tolist(), xs.tolist()):
            assert any(x0 <= x < x1 and y0 <= y < y1 for x0, y0, x1, y1 in boxes)


def test_a_paused_window_presents_nothing_of_the_tube_or_panels(make_window):
    """Only what changed is presented: with the view paused the tube and the panels stay as
    they are (the status line still shows the frame rate)."""
    win = make_window()
    win.run(3)
    win.handle_key(" ")                          # pause
    win.frame(1 / 60)
    _, tube = win._tiles[0]
    tube_area, panel, status = win.layout_rects()
    changed = win.draw()
    assert changed is not None
    assert all(not r.colliderect(tube) and not r.colliderect(panel) for r in changed)


def test_presenting_ahead_shows_the_same_frames(make_window):
    """A window on a display computes the next frame while it presents one; frame for frame it
    shows the same simulated instants and the same pixels as one that does not (and between
    frames its machine is already one frame on)."""
    shots = []
    for ahead in (False, True):
        win = make_window()
        win.present_ahead = ahead
        done = [win.frame(1 / 60) for _ in range(6)]
        status = win.layout_rects()[2]               # (its frame rate and speed are the wall clock's)
        shots.append((done, win.view.machine.time_ns, pygame.surfarray.array3d(win.surface)[:, :status.y].copy()))
        win.close()
    assert shots[0][0] == shots[1][0] and shots[1][1] == shots[0][1] + shots[0][0][-1][0]
    assert np.array_equal(shots[0][2], shots[1][2])


def _box_scaled(full, w, h):
    """The full picture averaged over the area of each of w x h shown pixels (float64)."""
    def box(n_in, n_out):
        s = n_in / n_out
        lo = np.arange(n_out)[:, None] * s
        x = np.arange(n_in)[None, :]
        return np.clip(np.minimum(lo + s, x + 1.0) - np.maximum(lo, x), 0.0, None) / s
    ry, rx = box(full.shape[0], h), box(full.shape[1], w)
    return np.stack([ry @ full[:, :, k].astype(np.float64) @ rx.T for k in range(3)], axis=-1)


@pytest.mark.parametrize("device", __import__("emulator.registry", fromlist=["names"]).names())
def test_a_tube_shown_smaller_than_its_pixels_is_rendered_at_the_size_shown(make_window, device):
    """The window asks the tube for its picture at the size of the rectangle it shows it in
    (``Machine.image(size)``) and blits that unscaled; the picture is the whole one averaged
    over each shown pixel (mean within a level; where the tone curve bends, brighter)."""
    m = Machine(device=device)
    win = make_window([m], drivers=W.demo_driver(30), panels=False)
    W.demo_setup(m)
    for _ in range(4):
        win.frame(1 / 60)
    _, rect = win._tiles[0]
    nw, nh = win.view.native_size
    assert rect.w < nw and rect.h < nh
    assert win.view.screen_key[2] == rect.size
    shown = m.image(rect.size)
    assert shown.shape == (rect.h, rect.w, 3)
    on_window = pygame.surfarray.array3d(win.surface)[rect.x:rect.right, rect.y:rect.bottom].transpose(1, 0, 2)
    assert np.array_equal(on_window, shown)
    d = shown.astype(np.float64) - _box_scaled(m.screen, rect.w, rect.h)
    assert np.abs(d).mean() <= 1.0 and d.mean() >= -0.1, (np.abs(d).mean(), d.mean())
    assert np.array_equal(m.image((nw, nh)), m.screen)


def test_a_window_can_still_scale_the_whole_tube(make_window):
    """``tube_at_shown_size=False``: the whole picture, scaled by pygame (the old way; the
    benchmark's comparison); a tube shown larger than its pixels is always scaled up."""
    m = Machine(width=1024, height=1024)
    W.demo_setup(m)
    win = make_window([m], drivers=W.demo_driver(30), tube_at_shown_size=False)
    for _ in range(3):
        win.frame(1 / 60)
    assert win.view.screen_key[2] is None
    small = small_machine()
    win2 = make_window([small])
    win2.frame(1 / 60)
    _, rect = win2._tiles[0]
    assert rect.w > 256 and win2.view.screen_key[2] is None
