"""The pygame view: one or more workstations' tubes in real time, with the display processor's panels.

This is the only module of the project that imports pygame.  A ``Window``
shows one or more ``emulator.machine.Machine`` objects (each would be on its
own serial link), tiled side by side or in tabs::

    from emulator.machine import Machine
    from emulator.window import Window, run_window, display_available

    w = Window([Machine()], headless=True)     # SDL's dummy driver: no screen needed
    w.frame(1 / 60)                            # one window frame: events, advance, draw
    w.handle_key("space")                      # the same as pressing Space

Beside the tube, panels show the display-file listing (disassembly around
the display processor's program counter, the PC line highlighted), the
segment table, and the registers and counters; a status line shows simulated
time and the measured speed ("x N real time": simulated seconds advanced per
wall second).

Pacing never changes simulated results.  A machine is only ever moved forward
by ``Machine.run``/``run_until``/``step``; each window frame advances it by
``min(wall dt, max_frame_s) * speed`` nanoseconds of simulated time, and the
per-refresh ``driver`` callback (the demo's display-file changes) is called
at whole refresh periods of *simulated* time.  So the same sequence of
simulated advances gives the same cycles and pixels as a headless machine
advanced by the same amounts (``View.log`` records them, for tests).

A frame presents only what changed since the last one (the tiles of a tube image
whose pixels differ from those shown, the panel lines whose text changed, the status
line).  A tube shown smaller than its own pixels is rendered at the size it is shown
(``Machine.image(size)``: its light averaged over each shown pixel before the tone
curve), not rendered whole and then scaled.  A frame is read from the machines first
(tube images, panel and status text, overlays: ``Window._compose``) and then painted
from what was read (``Window._paint``).  A window on a display (``present_ahead``; not a
headless one) computes the next frame's advance, tube image and scaling in a thread
while it paints and presents this one: between frames its machines are a frame ahead
of the picture, and a key that changes how time runs (pause, speed) acts one frame
later than headless; what a frame shows is the same either way.  On X11 the window's
surface goes to the X server as it is, not through SDL's 3-D renderer (unless
``SDL_FRAMEBUFFER_ACCELERATION`` says otherwise).

Keys (they act on the focused workstation; ``KEY_HELP`` is the table the
help overlay shows)::

    Space  pause / run            .  step one instruction     ,  step one refresh frame
    [ ]    slower / faster (x1/1000 .. x8 real time)           P  next phosphor
    S      save a PNG of the tube  Shift+S  PNG of the whole window
    R      start / stop recording an animation (simulated time)  F  full screen
    L T G  listing / segment table / registers panel           H ?  this help
    Tab    next workstation        W  tiles / tabs             Esc Q  quit
    M      a 3-D demo scene: next shading / hidden-surface method

The mouse is a light pen on the tube under it: its position is stored on the
view (``View.pen``, screen units, y up), drawn as a crosshair and handed to the
machine (``machine.set_pen``); when the mouse leaves the tube the pen is lifted
(``machine.lift_pen``).  The registers panel shows the last pick (the segment the
pen saw and when, from ``Machine.status_lines``).
"""
from __future__ import annotations

import math
import os
import sys
import threading
import time
from collections import deque
from pathlib import Path

os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")
import numpy as np  # noqa: E402
import pygame  # noqa: E402  (the one module that imports pygame)

from devices.phosphor import PHOSPHORS  # noqa: E402,F401  (the phosphors the P key cycles through)
from emulator.echo import ECHO_COLOUR, status_text as echo_status  # noqa: E402
from emulator.clock import SPEEDS, speed_label  # noqa: E402,F401
from emulator.png import write_png  # noqa: E402
from emulator.view import DEFAULT_RECORD_LIMIT, View, replay  # noqa: E402,F401  (the window's views)

TUBE_UNITS = 1024

DEFAULT_MAX_FRAME_S = 0.25             # a stalled window frame advances at most this much wall time

KEY_HELP = (
    ("Space", "pause / run"),
    (".", "step one display-processor instruction"),
    (",", "step one refresh frame"),
    ("[  ]", "slower / faster (x1/1000 .. x8 real time)"),
    ("P", "next phosphor (the new screen starts dark)"),
    ("S", "save a PNG of the tube"),
    ("Shift+S", "save a PNG of the whole window"),
    ("R", "start / stop recording an animated PNG in simulated time"),
    ("F", "full screen on / off"),
    ("L", "display-file listing panel"),
    ("T", "segment table panel"),
    ("G", "registers and counters panel"),
    ("Tab", "focus the next workstation"),
    ("W", "tiles / tabs"),
    ("M", "3-D scene: next shading / hidden-surface method"),
    ("H  ?", "this help"),
    ("mouse", "light pen (crosshair); a served workstation's GKS locator"),
    ("F1..F12", "a served workstation's GKS CHOICE 1..12"),
    ("keys", "while a GKS STRING is active: typed into it (Return ends, Backspace edits)"),
    ("Esc  Q", "quit"),
)

# colours of the panels (the tube itself is the CRT model's image, untouched)
BG = (8, 10, 12)
PANEL_BG = (18, 22, 26)
FG = (190, 200, 190)
DIM = (110, 120, 115)
ACCENT = (120, 255, 150)
PC_BG = (40, 90, 55)
FOCUS = (90, 200, 120)
WARN = (255, 170, 80)


FRAME_BUDGET_S = 1 / 60          # above this a frame drops the tube's smooth scaling
FRAMEBUFFER_HINT = "SDL_FRAMEBUFFER_ACCELERATION"     # SDL: how the window's surface is presented

def display_available() -> bool:
    """Whether a real display exists for a window.

    False when SDL is told to use its dummy/offscreen driver, or (on Linux and
    other X11/Wayland systems) when neither ``DISPLAY`` nor ``WAYLAND_DISPLAY``
    is set; otherwise SDL's video subsystem is initialised to make sure a
    non-dummy driver really works (an unreachable X server gives False).
    """
    driver = os.environ.get("SDL_VIDEODRIVER", "").lower()
    if driver in ("dummy", "offscreen"):
        return False
    unix_like = sys.platform not in ("win32", "darwin")
    if unix_like and not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        return False
    was_init = pygame.display.get_init()
    try:
        if not was_init:
            pygame.display.init()
        name = (pygame.display.get_driver() or "").lower()
        return name not in ("dummy", "offscreen", "")
    except pygame.error:
        return False
    finally:
        if not was_init and pygame.display.get_init():
            pygame.display.quit()


def changed_boxes(new: np.ndarray, old: np.ndarray, tile: int = 32, most: int = 64) -> list:
    """Boxes ``(x0, y0, x1, y1)`` (pixels, end exclusive) covering every pixel where the images
    ``new`` and ``old`` (H x W x 3) differ: tiles of ``tile`` pixels, joined along each row of
    tiles; [] when they are the same, one box round everything when more than ``most``."""
    h, w = new.shape[:2]
    rb, cb = -(-h // tile), -(-w // tile)
    whole_rows, whole_cols = h // tile, w // tile
    row_bytes = w * new.shape[2]
    ne = np.not_equal(new.reshape(h, row_bytes), old.reshape(h, row_bytes))
    # first the rows of each row of tiles together (an OR along the outer axis: whole rows at
    # a time), then the bytes of each tile's columns
    rows = np.empty((rb, row_bytes), dtype=bool)
    if whole_rows:
        np.logical_or.reduce(ne[:whole_rows * tile].reshape(whole_rows, tile, row_bytes), axis=1,
                             out=rows[:whole_rows])
    if whole_rows < rb:
        np.logical_or.reduce(ne[whole_rows * tile:], axis=0, out=rows[-1])
    hit = np.empty((rb, cb), dtype=bool)
    split = whole_cols * tile * new.shape[2]
    if whole_cols:
        np.logical_or.reduce(rows[:, :split].reshape(rb, whole_cols, split // whole_cols), axis=2,
                             out=hit[:, :whole_cols])
    if whole_cols < cb:
        np.logical_or.reduce(rows[:, split:], axis=1, out=hit[:, -1])
    if not hit.any():
        return []
    # runs of changed tiles along each row of tiles: where the row (padded with an unchanged
    # tile each end) steps up and down; row by row, in order
    edges = np.zeros((rb, cb + 2), dtype=np.int8)
    edges[:, 1:-1] = hit
    step = np.diff(edges, axis=1)
    r0, c0 = np.nonzero(step == 1)
    _, c1 = np.nonzero(step == -1)
    x0, x1 = c0 * tile, np.minimum(w, c1 * tile)
    y0, y1 = r0 * tile, np.minimum(h, (r0 + 1) * tile)
    if len(x0) > most:
        return [(int(x0.min()), int(y0.min()), int(x1.max()), int(y1.max()))]
    return list(zip(x0.tolist(), y0.tolist(), x1.tolist(), y1.tolist()))


class _Tube:
    """One tube of a composed frame: where it goes, its image (and the image scaled to the
    rectangle, when that was made ahead), and what is drawn over it, as of that frame."""

    def __init__(self, index: int, rect: pygame.Rect, image: np.ndarray, smooth: bool, scaled=None):
        self.index, self.rect, self.image, self.smooth, self.scaled = index, rect, image, smooth, scaled
        self.ask = None                 # the size its picture was asked at (None: whole)
        self.labelled = self.focused = self.overlays = False
        self.name = ""
        self.beam = None                # (x, y, on) in slow motion
        self.pen = None
        self.pen_pressed = False
        self.echo: list = []
        self.recording = False
        self.boxes = None               # where it differs from the image shown (None: drawn whole)


class _Frame:
    """What one window frame shows (``Window._compose``), read from the views and machines
    at one instant; ``Window._paint`` draws it from this alone."""

    def __init__(self):
        self.full = False
        self.tube_area = self.panel = self.status = None
        self.tabs: list | None = None   # (name, focused) of each workstation, in tabs
        self.tubes: list[_Tube] = []
        self.panel_lines: dict | None = None
        self.status_text = ""
        self.help = False


class _Ahead:
    """The next frame's simulated time (and the tube images it shows) computed in a thread while
    the window draws and presents this one (from what ``Window._compose`` read before the thread
    started: the thread changes the machines, not that).  pygame lets go of the interpreter
    while the X server takes a frame, numpy while it works on whole images.  ``result`` waits
    for it: nothing else runs the machines concurrently, but between frames they are one frame
    ahead of the picture, and the next frame's keys act on the frame after it (one frame later
    than a window that does not present ahead; a headless window does not)."""

    def __init__(self, window: "Window", wall_dt_s: float, targets: list):
        self._window = window
        self._wall_dt_s = wall_dt_s
        self._targets = targets
        self._done = None
        self._error = None
        self._thread = threading.Thread(target=self._run, name="afterglow-frame-ahead", daemon=True)
        self._thread.start()

    def _run(self) -> None:
        cpu = time.thread_time()
        try:
            w = self._window
            self._done = w.advance(self._wall_dt_s)
            for target in self._targets:
                w._prepare_tube(*target)
        except BaseException as e:        # handed to the window's thread by result()
            self._error = e
        finally:
            self._window.ahead_cpu_s += time.thread_time() - cpu

    def wait(self) -> None:
        self._thread.join()

    def result(self) -> list[int]:
        self._thread.join()
        if self._error is not None:
            raise self._error
        return self._done


class Window:
    """A pygame window showing one or more machines (see the module docstring for keys).

    ``headless=True`` uses SDL's dummy video driver (tests, benchmarks, docs).
    ``size`` is the window size in pixels; ``layout`` is ``"tiles"`` or
    ``"tabs"``; ``screenshot_dir``/``record_dir`` are where 'S' and 'R' write;
    ``smooth_scaling`` filters the tube image when it is scaled to fit (False:
    nearest pixel, ~6 ms a frame cheaper for a 1024-pixel tube); while frames
    take longer than ``FRAME_BUDGET_S`` the window scales without the filter
    (``over_budget``), so a busy display file keeps the window at 60 fps.
    ``tube_at_shown_size`` (default): a tube shown smaller than its own pixels is
    rendered at the size it is shown (``Machine.image(size)``) rather than rendered
    whole and scaled; a tube shown larger is rendered whole and scaled up.
    """

    def __init__(self, machines, *, names=None, drivers=None, link_stats=None, runners=None, input_sinks=None,
                 size=(1280, 800),
                 headless: bool = False, layout: str = "tiles", panels: bool = True,
                 speed: float = 1.0, screenshot_dir=".", record_dir=".",
                 record_limit: int = DEFAULT_RECORD_LIMIT, max_frame_s: float = DEFAULT_MAX_FRAME_S,
                 keep_log: bool = False, title: str = "Afterglow", font_px: int = 14,
                 smooth_scaling: bool = True, tube_at_shown_size: bool = True):
        machines = list(machines) if isinstance(machines, (list, tuple)) else [machines]
        if not machines:
            raise ValueError("a window needs at least one machine")
        if layout not in ("tiles", "tabs"):
            raise ValueError("layout is 'tiles' or 'tabs'")
        n = len(machines)
        names = list(names) if names is not None else [f"ws{i + 1}" for i in range(n)]
        drivers = drivers if isinstance(drivers, (list, tuple)) else [drivers] * n
        links = link_stats if isinstance(link_stats, (list, tuple)) else [link_stats] * n
        runners = runners if isinstance(runners, (list, tuple)) else [runners] * n
        sinks = input_sinks if isinstance(input_sinks, (list, tuple)) else [input_sinks] * n
        if not (len(names) == len(drivers) == len(links) == len(runners) == len(sinks) == n):
            raise ValueError("names, drivers, link_stats, runners and input_sinks need one entry per machine")
        self.views = [View(m, names[i], drivers[i], links[i], speed, keep_log, runners[i], input_sink=sinks[i])
                      for i, m in enumerate(machines)]
        self.focus = 0
        self.layout = layout
        self.show_listing = self.show_segments = self.show_registers = bool(panels)
        self.show_help = False
        self.fullscreen = False
        self.running = True
        self.headless = bool(headless)
        self.screenshot_dir = Path(screenshot_dir)
        self.record_dir = Path(record_dir)
        self.max_frame_s = float(max_frame_s)
        self.smooth_scaling = bool(smooth_scaling)
        self.tube_at_shown_size = bool(tube_at_shown_size)
        # frame time, smoothed: when a frame takes longer than FRAME_BUDGET_S, the tube is
        # scaled to fit without filtering (a tenth of the cost) until there is room again
        self.frame_s = 0.0
        self.over_budget = False
        self.frames = 0
        self.fps = 0.0
        self.last_window_screenshot: str | None = None
        for v in self.views:
            v.record_limit = int(record_limit)
        if self.headless:
            if pygame.display.get_init() and pygame.display.get_driver() != "dummy":
                pygame.display.quit()
            os.environ["SDL_VIDEODRIVER"] = "dummy"
        pygame.display.init()
        if not self.headless and pygame.display.get_driver() == "x11":
            # the window's surface goes to the X server as it is (MIT-SHM), not through a
            # streaming texture of a 3-D renderer: SDL's best guess here picks the renderer,
            # which is software (llvmpipe) on a display without a GPU and costs more processor
            # time than the tube does; the pixels shown are the same.  Set the variable to
            # choose otherwise (SDL_HINT_FRAMEBUFFER_ACCELERATION, read when the window opens).
            # (Only X11: SDL's Wayland driver has no surface of its own to present.)
            os.environ.setdefault(FRAMEBUFFER_HINT, "0")
        pygame.font.init()
        self._windowed_size = tuple(int(s) for s in size)
        flags = 0 if self.headless else pygame.RESIZABLE
        self.surface = pygame.display.set_mode(self._windowed_size, flags)
        pygame.display.set_caption(title)
        self.font = self._load_font(font_px)
        self.line_h = self.font.get_linesize()
        self._text_cache: dict = {}
        self._tiles: list[tuple[int, pygame.Rect]] = []
        self._shown: dict = {}          # what is on the window now (tubes, panel lines, status)
        self._fps_t = deque(maxlen=60)
        self._last_wall = None
        # a window on a display presents a frame while the next one is computed (``_Ahead``)
        self.present_ahead = not self.headless
        self._ahead = None
        self._prepared: dict = {}       # view -> its tube made ready ahead (_prepare_tube)
        self.ahead_cpu_s = 0.0          # processor time the frames computed ahead took, in all

    @staticmethod
    def _load_font(px: int):
        path = pygame.font.match_font("dejavusansmono,liberationmono,notosansmono,freemono,monospace")
        try:
            return pygame.font.Font(path, px)
        except (OSError, pygame.error, TypeError):
            return pygame.font.Font(None, px + 4)

    @property
    def view(self) -> View:
        """The focused workstation."""
        return self.views[self.focus]

    # ------------------------------------------------------------------ events
    def handle_key(self, key: str, shift: bool = False):
        """Act on one key by name (``"space"``, ``"."``, ``"p"``, ...); returns what it produced, if anything."""
        v = self.view
        key = key.lower() if len(key) == 1 else key
        if key == "space":
            v.paused = not v.paused
        elif key == ".":
            return v.step_instruction()
        elif key == ",":
            v.step_frame()
        elif key == "[":
            v.slower()
        elif key == "]":
            v.faster()
        elif key == "p":
            return v.next_phosphor()
        elif key == "s" and shift:
            return self.save_window_png()
        elif key == "s":
            path = v.screenshot(self.screenshot_dir)
            print(f"screenshot: {path}", file=sys.stderr)
            return path
        elif key == "r":
            if not v.recording:
                d = v.start_recording(self.record_dir)
                print(f"recording {v.name} at 30 pictures per simulated second (at most {v.record_limit}); "
                      f"R again writes {d}", file=sys.stderr)
                return d
            n = v.recorded
            d = v.stop_recording()
            print(f"recording stopped after {n} pictures: {d}", file=sys.stderr)
            return d
        elif key == "f":
            self.toggle_fullscreen()
        elif key == "l":
            self.show_listing = not self.show_listing
        elif key == "t":
            self.show_segments = not self.show_segments
        elif key == "g":
            self.show_registers = not self.show_registers
        elif key in ("h", "?"):
            self.show_help = not self.show_help
        elif key == "tab":
            self.focus = (self.focus + (-1 if shift else 1)) % len(self.views)
        elif key == "w":
            self.layout = "tabs" if self.layout == "tiles" else "tiles"
        elif key == "m":
            from emulator.demo import cycle_3d          # a 3-D demo scene: next shading / method
            return cycle_3d(v.machine)
        elif key in ("escape", "q"):
            self.running = False
        return None

    _KEYS = {pygame.K_SPACE: "space", pygame.K_PERIOD: ".", pygame.K_COMMA: ",",
             pygame.K_LEFTBRACKET: "[", pygame.K_RIGHTBRACKET: "]", pygame.K_TAB: "tab",
             pygame.K_ESCAPE: "escape", pygame.K_SLASH: "/"}

    _STRING_KEYS = {pygame.K_RETURN: "return", pygame.K_KP_ENTER: "return", pygame.K_BACKSPACE: "backspace"}

    def handle_event(self, event):
        """Dispatch one pygame event; returns what a key produced (a path, cycles), if anything."""
        if event.type == pygame.QUIT:
            self.running = False
        elif event.type == pygame.KEYDOWN:
            uni = getattr(event, "unicode", "")
            if self.view.machine.takes_keys and uni and uni.isprintable():
                return self.view.machine.key(uni)      # a Tektronix terminal in GIN mode takes the key
            if self.view.type_key(self._STRING_KEYS.get(event.key, ""), uni):
                return None                            # typed into the GKS string device (emulator.echo)
            if pygame.K_F1 <= event.key <= pygame.K_F12 and self.view.input_sink is not None:
                return self.view.choose(event.key - pygame.K_F1 + 1)     # function keys: GKS CHOICE
            mods = getattr(event, "mod", 0)
            shift = bool(mods & pygame.KMOD_SHIFT)
            name = self._KEYS.get(event.key)
            if name is None and 0 < event.key < 0x110000 and chr(event.key).isalnum():
                name = chr(event.key)
            uni = getattr(event, "unicode", "")
            if uni == "?" or (name == "/" and shift):
                name = "?"
            if name is not None:
                return self.handle_key(name, shift)
        elif event.type in (pygame.MOUSEMOTION, pygame.MOUSEBUTTONDOWN, pygame.MOUSEBUTTONUP):
            self._pen_event(event)
        elif event.type == getattr(pygame, "WINDOWLEAVE", -1):
            for v in self.views:                    # the mouse left the window: every pen is lifted
                self._lift_pen(v)
        elif event.type == pygame.VIDEORESIZE and not self.fullscreen:
            self._windowed_size = (max(320, event.w), max(240, event.h))
            if not self.headless:
                self.surface = pygame.display.set_mode(self._windowed_size, pygame.RESIZABLE)
        return None

    def _pen_event(self, event) -> None:
        pos = event.pos
        hit = None
        for i, rect in self._tiles:
            if rect.collidepoint(pos):
                hit = i
        for i, v in enumerate(self.views):
            if i != hit:
                self._lift_pen(v)
        if hit is None:
            return
        v = self.views[hit]
        v.hold_pen(self.pixel_to_units(hit, pos))      # a terminal's GIN crosshair follows the mouse too
        if event.type == pygame.MOUSEBUTTONDOWN:
            self.focus = hit
            v.press_pen()
        elif event.type == pygame.MOUSEBUTTONUP:
            v.pen_pressed = False

    @staticmethod
    def _lift_pen(v: View) -> None:
        v.lift_pen()

    def pixel_to_units(self, index: int, pos) -> tuple[float, float]:
        """Window pixel -> screen units (0..1023, y up) on the tube of view ``index``."""
        rect = dict(self._tiles)[index]
        x = (pos[0] - rect.x + 0.5) * TUBE_UNITS / rect.w
        y = TUBE_UNITS - (pos[1] - rect.y + 0.5) * TUBE_UNITS / rect.h
        return (min(max(x, 0.0), TUBE_UNITS - 1.0), min(max(y, 0.0), TUBE_UNITS - 1.0))

    def units_to_pixel(self, index: int, x: float, y: float) -> tuple[int, int]:
        rect = dict(self._tiles)[index]
        return (rect.x + int(x * rect.w / TUBE_UNITS), rect.y + int((TUBE_UNITS - 1 - y) * rect.h / TUBE_UNITS))

    def toggle_fullscreen(self) -> None:
        self.fullscreen = not self.fullscreen
        try:
            if self.fullscreen:
                self.surface = pygame.display.set_mode((0, 0), pygame.FULLSCREEN)
            else:
                flags = 0 if self.headless else pygame.RESIZABLE
                self.surface = pygame.display.set_mode(self._windowed_size, flags)
                if self.surface.get_size() != self._windowed_size:
                    # some drivers keep the full-screen size: open the window afresh
                    caption = pygame.display.get_caption()[0]
                    pygame.display.quit()
                    pygame.display.init()
                    self.surface = pygame.display.set_mode(self._windowed_size, flags)
                    pygame.display.set_caption(caption)
        except pygame.error as exc:       # no full-screen mode on this display
            self.fullscreen = False
            print(f"full screen not available: {exc}", file=sys.stderr)

    # ------------------------------------------------------------------ one frame
    def advance(self, wall_dt_s: float) -> list[int]:
        """Advance every running view by ``min(wall_dt_s, max_frame_s) * speed``; returns the ns of each."""
        return [v.advance_frame(wall_dt_s, self.max_frame_s) for v in self.views]

    def frame(self, wall_dt_s: float | None = None) -> list[int]:
        """One window frame: handle pending events, advance simulated time, draw, flip.

        ``wall_dt_s`` defaults to the wall time since the previous frame (the
        pacing of a real window); tests and headless runs pass a fixed value.
        With ``present_ahead`` the simulated time of this frame was advanced by the
        frame before (``_Ahead``), and the next frame's is advanced in a thread from
        when this frame has been read from the machines (``_compose``) until it has been
        painted and presented; the frame returns when that thread has finished.
        """
        now = time.perf_counter()
        if wall_dt_s is None:
            wall_dt_s = 0.0 if self._last_wall is None else now - self._last_wall
        self._last_wall = now
        for event in pygame.event.get():
            self.handle_event(event)
        done, self._ahead = self._ahead, None
        if done is None:
            done = self.advance(wall_dt_s)
        for v in self.views:
            v.note_wall(now)
        shown = self._compose()
        worker = None
        if self.present_ahead and self.running:
            worker = _Ahead(self, wall_dt_s, self._ahead_targets(shown))
        try:
            changed = self._paint(shown)
            if changed is None:
                pygame.display.flip()
            else:
                pygame.display.update(changed)
        except BaseException:
            if worker is not None:
                worker.wait()            # the machines are left to no thread but this one
            raise
        if worker is not None:
            self._ahead = worker.result()
        spent = time.perf_counter() - now
        self.frame_s = spent if self.frames == 0 else 0.9 * self.frame_s + 0.1 * spent
        if self.over_budget:
            self.over_budget = self.frame_s > 0.7 * FRAME_BUDGET_S
        else:
            self.over_budget = self.frame_s > FRAME_BUDGET_S
        self.frames += 1
        self._fps_t.append(now)
        if len(self._fps_t) > 1 and self._fps_t[-1] > self._fps_t[0]:
            self.fps = (len(self._fps_t) - 1) / (self._fps_t[-1] - self._fps_t[0])
        return done

    def run(self, frames: int | None = None, fps_limit: int = 60, wall_dt_s: float | None = None,
            until=None) -> "Window":
        """Show frames until the window is closed (or ``frames`` have been shown, or ``until(window)``
        is true).

        A real window paces by the wall clock (at most ``fps_limit`` frames per
        second); a headless one advances ``wall_dt_s`` (default 1/60 s) per frame.
        """
        if wall_dt_s is None and self.headless:
            wall_dt_s = 1.0 / 60.0
        clock = pygame.time.Clock()
        n = 0
        while self.running and (frames is None or n < frames) and not (until is not None and until(self)):
            self.frame(wall_dt_s)
            n += 1
            if not self.headless and fps_limit:
                clock.tick(fps_limit)
        return self

    def close(self) -> None:
        for v in self.views:
            if v.recording:
                v.stop_recording()
        pygame.display.quit()

    def save_window_png(self, path=None) -> str:
        """A PNG of the whole window (tubes, panels, status line) as drawn last."""
        if path is None:
            path = self.screenshot_dir / f"afterglow-window-{self.view.machine.time_ns:012d}ns.png"
        rgb = pygame.surfarray.array3d(self.surface).transpose(1, 0, 2)
        self.last_window_screenshot = str(write_png(path, rgb))
        return self.last_window_screenshot

    # ------------------------------------------------------------------ drawing
    def _text(self, s: str, colour=FG):
        key = (s, colour)
        surf = self._text_cache.get(key)
        if surf is None:
            if len(self._text_cache) > 4000:
                self._text_cache.clear()
            surf = self.font.render(s, True, colour)
            self._text_cache[key] = surf
        return surf

    def _panels_on(self) -> bool:
        return self.show_listing or self.show_segments or self.show_registers

    def layout_rects(self):
        """(tube area, panel column, status line) rectangles for the current window size."""
        w, h = self.surface.get_size()
        status_h = self.line_h + 6
        panel_w = min(460, max(300, w // 3)) if self._panels_on() else 0
        tube_area = pygame.Rect(0, 0, w - panel_w, h - status_h)
        return tube_area, pygame.Rect(w - panel_w, 0, panel_w, h - status_h), pygame.Rect(0, h - status_h, w, status_h)

    def draw(self) -> list | None:
        """Draw the window; returns the rectangles that changed (None: all of it).

        The whole window is redrawn when its layout changes (or help is up); otherwise only
        what changed since the last frame: the tiles of a tube image whose pixels differ from
        those shown, the panel lines whose text changed, the status line when it changed.
        Drawing is in two steps: ``_compose`` reads what the frame shows from the views and
        their machines (tube images, panel and status text, overlays), ``_paint`` puts it on
        the window from that alone; between the two a window on a display starts computing
        the next frame (``frame``).
        """
        return self._paint(self._compose())

    def shown_views(self) -> list[int]:
        """The views whose tubes the window shows (all of them tiled; the focused one in tabs)."""
        return [self.focus] if self.layout == "tabs" or len(self.views) == 1 else list(range(len(self.views)))

    def _compose(self) -> "_Frame":
        """What this frame shows, read from the views and machines now: after this nothing of
        the frame is read from them (``_paint`` draws it while the next frame may be computed)."""
        surf = self.surface
        f = _Frame()
        f.tube_area, f.panel, f.status = self.layout_rects()
        layout = (surf.get_size(), self.layout, self.focus, self._panels_on(), self.show_help, len(self.views))
        f.full = layout != getattr(self, "_last_layout", None) or self.show_help
        self._last_layout = layout
        if f.full:
            self._shown = {}             # nothing drawn before is known to be on the window now
        self._compose_tubes(f)
        f.panel_lines = self._panel_lines(f.panel) if self._panels_on() else None
        f.status_text = self._status_text()
        f.help = self.show_help
        return f

    def _compose_tubes(self, f: "_Frame") -> None:
        """The shown tubes of frame ``f``: where each goes, its image, its overlays."""
        self._tiles = []
        area = f.tube_area
        if self.layout == "tabs" or len(self.views) == 1:
            shown = [self.focus]
            if len(self.views) > 1:
                f.tabs = [(v.name, i == self.focus) for i, v in enumerate(self.views)]
                area = pygame.Rect(area.x, area.y + self.line_h + 2, area.w, area.h - self.line_h - 2)
            cells = [area]
        else:
            shown = list(range(len(self.views)))
            cols = math.ceil(math.sqrt(len(shown)))
            rows = math.ceil(len(shown) / cols)
            cw, ch = area.w // cols, area.h // rows
            cells = [pygame.Rect(area.x + (k % cols) * cw, area.y + (k // cols) * ch, cw, ch)
                     for k in range(len(shown))]
        smooth = self.smooth_scaling and not self.over_budget
        for i, cell in zip(shown, cells):
            v = self.views[i]
            nw, nh = v.native_size
            scale = min((cell.w - 8) / nw, (cell.h - 8) / nh)
            tw, th = max(1, int(nw * scale)), max(1, int(nh * scale))
            rect = pygame.Rect(cell.x + (cell.w - tw) // 2, cell.y + (cell.h - th) // 2, tw, th)
            ask = self._shown_size(v, (tw, th))
            img = v.screen(ask)
            self._tiles.append((i, rect))
            ready = self._prepared.pop(i, None)
            if ready is not None and not (ready[0] is img and ready[4] == v.screen_key
                                          and ready[1] == (tw, th) and ready[2] == smooth):
                ready = None
            t = _Tube(i, rect, img, smooth, None if ready is None else ready[3])
            t.ask = ask
            t.labelled = len(self.views) > 1
            t.name, t.focused = v.name, i == self.focus
            t.overlays = t.labelled or self._has_overlays(v)
            if v.slow_motion:
                t.beam = v.machine.beam
            t.pen, t.pen_pressed = v.pen, v.pen_pressed
            t.echo = list(v.echo()["lines"])               # prompt and echo, not in the display file
            t.recording = v.recording
            f.tubes.append(t)
        self._prepared.clear()                             # (the views not shown now)

    def _paint(self, f: "_Frame") -> list | None:
        """Put frame ``f`` (``_compose``) on the window; returns the rectangles that changed
        (None: all of it).  It reads nothing from the views or machines."""
        self._find_changes(f)
        if f.full:
            self.surface.fill(BG)
        changed = self._draw_tubes(f)
        if f.panel_lines is not None:
            changed += self._draw_panels(f.panel, f.panel_lines)
        changed += self._draw_status(f.status, f.status_text)
        if f.help:
            self._draw_help()
        if f.full:
            return None
        return changed

    def _find_changes(self, f: "_Frame") -> None:
        """For each tube of frame ``f`` shown as it was last (same place, scaling, no overlays
        then or now): the boxes where its image differs from the one shown (``_Tube.boxes``)."""
        for t in f.tubes:
            last = self._shown.get(("tube", t.index))
            img = t.image
            if (last is not None and not t.overlays and not last["overlays"] and last["rect"] == t.rect
                    and last["smooth"] == t.smooth and last["image"].shape == img.shape):
                t.boxes = [] if last["image"] is img else changed_boxes(img, last["image"])
            else:
                t.boxes = None

    def _draw_tubes(self, f: "_Frame") -> list:
        """Draw each shown tube of frame ``f``; returns the rectangles of the window that changed."""
        changed = []
        full, area = f.full, f.tube_area
        if f.tabs:
            x = area.x + 4
            for name, focused in f.tabs:
                t = self._text(f" {name} ", ACCENT if focused else DIM)
                if focused:
                    pygame.draw.rect(self.surface, PANEL_BG, (x, area.y, t.get_width(), self.line_h))
                self.surface.blit(t, (x, area.y))
                x += t.get_width() + 6
        for t in f.tubes:
            i, rect, img, smooth = t.index, t.rect, t.image, t.smooth
            tw, th = rect.size
            ih, iw = img.shape[:2]
            key = ("tube", i)
            last = self._shown.get(key)
            if t.boxes is not None:
                boxes = t.boxes
                if boxes:
                    scaled = self._scaled(img, (tw, th), smooth) if t.scaled is None else t.scaled
                    whole, parts = pygame.Rect(0, 0, tw, th), []
                    for x0, y0, x1, y1 in boxes:
                        part = pygame.Rect(math.floor(x0 * tw / iw) - 2, math.floor(y0 * th / ih) - 2, 0, 0)
                        part.width = math.ceil(x1 * tw / iw) + 2 - part.x
                        part.height = math.ceil(y1 * th / ih) + 2 - part.y
                        part = part.clip(whole)
                        parts.append((scaled, (rect.x + part.x, rect.y + part.y), part))
                        changed.append(part.move(rect.x, rect.y))
                    self.surface.blits(parts, doreturn=False)
                last["image"] = img          # (a view's image is a new array at each instant)
                continue
            # the whole tube: its margin (where overlays and labels were) cleared first
            spot = rect.inflate(24, 24).clip(area)
            if not full:
                self.surface.fill(BG, spot)
                if last is not None:
                    changed.append(last["rect"].inflate(24, 24).clip(area))
            self.surface.blit(self._scaled(img, (tw, th), smooth) if t.scaled is None else t.scaled, rect.topleft)
            if t.labelled:
                pygame.draw.rect(self.surface, FOCUS if t.focused else PANEL_BG, rect.inflate(4, 4), 1)
                self.surface.blit(self._text(t.name, FOCUS if t.focused else DIM), (rect.x + 4, rect.y + 2))
            self._draw_overlays(t)
            changed.append(spot)
            self._shown[key] = {"rect": rect, "overlays": t.overlays, "smooth": smooth, "image": img}
        return changed

    def _ahead_targets(self, f: "_Frame") -> list:
        """What the next frame's tubes are prepared for (``_Ahead``): per tube of frame ``f``,
        (view, size asked of its picture, size shown, smooth scaling)."""
        return [(t.index, t.ask, t.rect.size, t.smooth) for t in f.tubes]

    def _prepare_tube(self, i: int, ask, size, smooth: bool) -> None:
        """Ahead of drawing (``_Ahead``): view i's tube image asked at ``ask`` and, when it is
        not shown at its own size, scaled to ``size`` (the size it was shown at last)."""
        v = self.views[i]
        img = v.screen(ask)
        scaled = self._scaled(img, size, smooth) if img.shape[1::-1] != tuple(size) else None
        self._prepared[i] = (img, tuple(size), smooth, scaled, v.screen_key)

    def _shown_size(self, v: View, size):
        """The size to ask the tube's picture at, shown at ``size``: that size when it is smaller
        than the tube's own (``tube_at_shown_size``), else None (the whole picture, scaled)."""
        nw, nh = v.native_size
        if self.tube_at_shown_size and size[0] <= nw and size[1] <= nh and tuple(size) != (nw, nh):
            return tuple(size)
        return None

    @staticmethod
    def _scaled(img: np.ndarray, size, smooth: bool):
        """The tube image as a surface of ``size`` (the image itself when no scaling is needed)."""
        ih, iw = img.shape[:2]
        src = pygame.image.frombuffer(img, (iw, ih), "RGB")
        if tuple(size) == (iw, ih):
            return src
        return (pygame.transform.smoothscale if smooth else pygame.transform.scale)(src, size)

    def _has_overlays(self, v: View) -> bool:
        """Whether ``_draw_overlays`` draws anything over this view's tube (then the tube is
        redrawn whole each frame: what an overlay covered last frame must come back)."""
        return bool(v.slow_motion or v.pen is not None or v.recording)

    def _draw_overlays(self, t: "_Tube") -> None:
        surf, i, rect = self.surface, t.index, t.rect
        if t.beam is not None:
            bx, by, on = t.beam
            px, py = self.units_to_pixel(i, bx, by)
            colour = (255, 255, 255) if on else (255, 90, 90)
            pygame.draw.circle(surf, colour, (px, py), 5, 1)
            pygame.draw.line(surf, colour, (px - 8, py), (px - 6, py))
            pygame.draw.line(surf, colour, (px + 6, py), (px + 8, py))
        if t.pen is not None:
            px, py = self.units_to_pixel(i, *t.pen)
            colour = (255, 230, 120) if t.pen_pressed else (220, 220, 255)
            surf.set_clip(rect)
            pygame.draw.line(surf, colour, (px - 12, py), (px - 3, py))
            pygame.draw.line(surf, colour, (px + 3, py), (px + 12, py))
            pygame.draw.line(surf, colour, (px, py - 12), (px, py - 3))
            pygame.draw.line(surf, colour, (px, py + 3), (px, py + 12))
            surf.set_clip(None)
        surf.set_clip(rect)
        for (x0, y0), (x1, y1) in t.echo:
            pygame.draw.line(surf, ECHO_COLOUR, self.units_to_pixel(i, x0, y0), self.units_to_pixel(i, x1, y1))
        surf.set_clip(None)
        if t.recording:
            pygame.draw.circle(surf, (230, 40, 40), (rect.right - 12, rect.y + 12), 6)

    def _draw_panels(self, panel: pygame.Rect, lines: dict) -> list:
        """Draw the panel column's ``lines`` (``_panel_lines``); returns the rectangles that
        changed (only the lines whose text or highlight changed since the last frame, unless
        the panel moved)."""
        surf = self.surface
        last = self._shown.get("panel")
        lh = self.line_h
        surf.set_clip(panel)
        try:
            if last is None or last[0] != panel:
                pygame.draw.rect(surf, PANEL_BG, panel)
                for y, line in lines.items():
                    self._draw_panel_line(panel, y, line)
                self._shown["panel"] = (panel, lines)
                return [panel]
            old = last[1]
            changed = []
            if old == lines:
                return changed
            for y in sorted(set(old) | set(lines)):
                line = lines.get(y)
                if old.get(y) == line:
                    continue
                strip = pygame.Rect(panel.x, y, panel.w, lh).clip(panel)
                pygame.draw.rect(surf, PANEL_BG, strip)
                if line is not None:
                    self._draw_panel_line(panel, y, line)
                changed.append(strip)
            self._shown["panel"] = (panel, lines)
            return changed
        finally:
            surf.set_clip(None)

    def _draw_panel_line(self, panel: pygame.Rect, y: int, line) -> None:
        bar, texts = line
        if bar is not None:
            pygame.draw.rect(self.surface, bar, (panel.x + 2, y, panel.w - 4, self.line_h))
        for x, text, colour in texts:
            self.surface.blit(self._text(text, colour), (x, y))

    def _panel_lines(self, panel: pygame.Rect) -> dict:
        """What the panels show: ``{y: (highlight colour or None, ((x, text, colour), ...))}``."""
        lines = {}

        def put(y, text, colour, bar=None):
            lines[y] = (bar, ((x, text, colour),))

        v = self.view
        x, y = panel.x + 8, panel.y + 6
        lh = self.line_h
        bottom = panel.bottom - 4
        if self.show_registers:
            for line, colour in self._register_lines(v):
                put(y, line, colour)
                y += lh
            y += lh // 2
        if self.show_segments:
            put(y, "SEGMENT TABLE", ACCENT)
            y += lh
            put(y, "name  start  size vis hi  pri det", DIM)
            y += lh
            store = v.machine.display_file
            pc = v.machine.program_counter
            pc = -1 if pc is None else pc
            rows = store.segments if store is not None else []
            room = max(1, (bottom - y) // lh - (8 if self.show_listing else 0))
            for s in rows[:room]:
                inside = s.start <= pc < s.end
                line = (f"{s.name:>4} {s.start:>6} {s.size:>5}  {'y' if s.visible else '-'}  "
                        f"{'y' if s.highlighted else '-'} {s.priority:>5.2f}  {'y' if s.detectable else '-'}")
                put(y, line, FG, PC_BG if inside else None)
                y += lh
            if len(rows) > room:
                put(y, f"  ... {len(rows) - room} more", DIM)
                y += lh
            if not rows:
                put(y, "  (no segments)", DIM)
                y += lh
            y += lh // 2
        if self.show_listing:
            put(y, "DISPLAY FILE", ACCENT)
            y += lh
            n = max(1, (bottom - y) // lh)
            before = min(n // 3, 8)
            for addr, text, is_pc, label in v.machine.listing(before, n - before):
                if y + lh > bottom:
                    break
                if label is not None and not is_pc and y + 2 * lh <= bottom:
                    put(y, f"; {label}", DIM)
                    y += lh
                put(y, f"{'>' if is_pc else ' '}{addr:05d}  {text}", ACCENT if is_pc else FG,
                    PC_BG if is_pc else None)
                y += lh
        return lines

    def _register_lines(self, v: View):
        m = v.machine
        yield (f"{v.name}  {m.device}  {m.hardware_name}", ACCENT)
        for line in m.status_lines():
            yield (line, WARN if "FAULT" in line else FG)
        yield (f"link bytes received {v.link_bytes_received():,}", FG)
        yield (f"phosphor {m.phosphor_name}  {m.phosphor_description}"[:60], FG)
        pen = "-" if v.pen is None else f"{v.pen[0]:.0f}, {v.pen[1]:.0f}{' (pressed)' if v.pen_pressed else ''}"
        yield (f"light pen {pen}", FG)

    def _status_text(self) -> str:
        v = self.view
        m = v.machine
        measured = v.measured_speed()
        meas = "-" if measured is None else (f"x{measured:.3g}")
        parts = [f"{v.name}", f"t = {m.time_ns / 1e9:.6f} s",
                 f"{meas} real time (set {speed_label(v.speed)})",
                 "PAUSED" if v.paused else "running", f"{self.fps:.0f} fps"]
        if v.recording:
            parts.append(f"REC {v.recorded}/{v.record_limit}")
        if echo_status(v):
            parts.append(echo_status(v))                    # the string device's echo
        parts.append("H: help")
        return "   ".join(parts)

    def _draw_status(self, rect: pygame.Rect, text: str) -> list:
        if self._shown.get("status") == (rect, text):
            return []
        self._shown["status"] = (rect, text)
        pygame.draw.rect(self.surface, PANEL_BG, rect)
        self.surface.blit(self._text(text, FG), (rect.x + 8, rect.y + 3))
        return [rect]

    def _draw_help(self) -> None:
        w, h = self.surface.get_size()
        lh = self.line_h
        box = pygame.Rect(0, 0, min(w - 40, 560), lh * (len(KEY_HELP) + 3))
        box.center = (w // 2, h // 2)
        overlay = pygame.Surface(box.size, pygame.SRCALPHA)
        overlay.fill((10, 14, 12, 225))
        self.surface.blit(overlay, box.topleft)
        pygame.draw.rect(self.surface, FOCUS, box, 1)
        y = box.y + lh // 2
        self.surface.blit(self._text("KEYS (they act on the focused workstation)", ACCENT), (box.x + 12, y))
        y += lh * 3 // 2
        for key, what in KEY_HELP:
            self.surface.blit(self._text(f"{key:>8}  {what}", FG), (box.x + 12, y))
            y += lh


def demo_driver(frames: int = 120, spin_every: int | None = None, scene: str = "segments"):
    """The demo's display-file changes as a per-refresh driver (``emulator.demo.SCENES``).

    Set the display file up first with ``demo_setup(machine)``.
    """
    from emulator import demo

    step = demo.SCENES[scene][1]
    every = () if spin_every is None else (spin_every,)

    def driver(machine, frame: int) -> None:
        step(machine, frame, frames, *every)

    return driver


def demo_setup(machine, scene: str = "segments") -> None:
    """The demo's first display file (``emulator.demo.SCENES``)."""
    from emulator import demo

    demo.SCENES[scene][0](machine)


def run_window(machines, frames: int | None = None, driver=None, headless: bool = False,
               setup=None, screenshot=None, until=None, record=None, record_fps: float = 30.0,
               **options) -> Window:
    """Open a window on ``machines`` (one Machine or a list) and run it.

    ``driver(machine, frame)`` is called after each refresh period of simulated
    time (per machine); ``setup(machine)`` once per machine before the first
    frame.  ``frames`` is the number of window frames to show (None: until the
    window is closed or ``until(window)`` is true).  ``screenshot`` (a path)
    saves a PNG of the whole window after the last frame; ``record`` (a .gif or
    .png path) records the first machine's tube in simulated time, written when
    the window closes.  Other keyword options go to ``Window``.  Returns the
    (closed) Window, whose views hold the machines' final state.
    """
    machines = list(machines) if isinstance(machines, (list, tuple)) else [machines]
    if setup is not None:
        for m in machines:
            setup(m)
    win = Window(machines, drivers=driver, headless=headless, **options)
    if record is not None:
        v = win.views[0]
        v.start_recording(".", fps=record_fps)
        v.recording_path = Path(record)
    try:
        win.run(frames, until=until)
        if screenshot is not None:
            print(win.save_window_png(screenshot))
    finally:
        win.close()
        if record is not None and win.views[0].last_recording:
            print(win.views[0].last_recording)
    return win


def run_demo_window(machines, demo_frames: int = 120, frames: int | None = None, headless: bool = False,
                    until_demo_frames: int | None = None, scene: str = "segments", **options) -> Window:
    """The built-in demo in a window: what ``python -m emulator demo`` runs where a display exists.

    ``until_demo_frames``: close the window when the demo has run that many refresh periods."""
    until = None
    if until_demo_frames is not None:
        until = lambda win: all(v.driver_frames >= until_demo_frames for v in win.views)  # noqa: E731
    return run_window(machines, frames=frames, driver=demo_driver(demo_frames, scene=scene), headless=headless,
                      setup=lambda m: demo_setup(m, scene), until=until, **options)
