"""One workstation as the window shows it, without pygame: pacing, the per-refresh driver, pen, recording.

``View`` holds what the window keeps per workstation; the window
(``emulator.window``) draws it.  Everything here runs headless, so tests and
tools can drive a view exactly as the window would.

Pacing never changes simulated results.  A machine is only ever moved forward
by ``run``/``run_until``/``step`` (or its server's ``step``); each window
frame advances it by ``Pacer.frame_ns`` (``min(wall dt, max_frame_s) * speed``),
and the ``driver`` callback (the demo's display-file changes) is called at
whole refresh periods of *simulated* time.  So the same sequence of simulated
advances gives the same cycles and pixels as a headless machine advanced by
the same amounts (``View.log`` records them; ``replay`` applies them).

What a view shows (a ``Machine``, or a Tektronix terminal's face) offers:
``time_ns``, ``run_until``, ``step``, ``refresh_period_ns``, ``screen``,
``beam``, ``phosphor_name``, ``phosphor_selectable``, ``set_phosphor``,
``set_pen(x, y)`` / ``set_pen(None)``, ``takes_keys``, ``status_lines()``,
``listing(before, after)``, ``display_file`` and ``program_counter``.
"""
from __future__ import annotations

import sys
from pathlib import Path

from devices.phosphor import PHOSPHORS
from emulator import echo
from emulator.clock import Pacer
from emulator.png import write_png
from emulator.recording import Recorder

# GKS input classes (ISO 7942; firmware.interpreter.input): what the window's mouse and keys are
LOCATOR, CHOICE, PICK, STRING = 1, 4, 5, 6
DEFAULT_RECORD_LIMIT = 600             # pictures per recording, at most (20 s at 30 per simulated second)
DEFAULT_RECORD_FPS = 30.0              # pictures per simulated second


class View:
    """One workstation in the window: its machine, pacing, pen and recording state.

    ``driver(machine, frame)`` is called after every whole refresh period of
    simulated time (``frame`` = 1, 2, ...), exactly as ``emulator.demo.run_demo``
    calls its ``on_frame``.  ``link_stats`` is a callable returning the bytes
    received on the link (an int, or a dict with ``"bytes_received"``), or an
    object with such a ``stats`` dict (``firmware.link.LinkEndpoint``); without
    one the view reports 0.  ``runner(ns)`` advances simulated time instead of
    ``machine.run`` (a served workstation: the server runs the machine and its
    serial line together).
    """

    def __init__(self, machine, name: str = "ws1", driver=None, link_stats=None,
                 speed: float = 1.0, keep_log: bool = False, runner=None, input_sink=None):
        self.machine = machine
        self.runner = runner
        # input_sink(input_class, trigger=..., x_units=..., y_units=..., choice=...): a served GKS
        # workstation's input devices (the firmware's INJECT INPUT at the machine's time)
        self.input_sink = input_sink
        self.name = name
        self.driver = driver
        self.link_stats = link_stats
        self.pacer = Pacer(speed)
        self.pacer.set_speed_index(self.pacer.speed_index)    # the window steps through SPEEDS
        self.pen: tuple[float, float] | None = None     # light pen, screen units (y up)
        self.pen_pressed = False
        self.driver_frames = 0
        self.next_driver_ns = machine.time_ns + machine.refresh_period_ns
        self.log: list[tuple] | None = [] if keep_log else None
        self.recorder: Recorder | None = None          # the tube recorded in simulated time
        self.recording_path: Path | None = None
        self.last_recording: str | None = None
        self.record_limit = DEFAULT_RECORD_LIMIT
        self.last_screenshot: str | None = None
        self._screen_key = None
        self._screen = None
        self._native = None

    # ------------------------------------------------------------ speed (the pacer's)
    @property
    def speed(self) -> float:
        """The speed factor asked for: simulated seconds per wall second."""
        return self.pacer.speed

    @property
    def paused(self) -> bool:
        return self.pacer.paused

    @paused.setter
    def paused(self, value: bool) -> None:
        self.pacer.paused = bool(value)

    def slower(self) -> None:
        self.pacer.slower()

    def faster(self) -> None:
        self.pacer.faster()

    @property
    def slow_motion(self) -> bool:
        return self.pacer.slow_motion

    def measured_speed(self) -> float | None:
        """Simulated seconds advanced per wall second over the last second or so (None: too few samples)."""
        return self.pacer.measured_speed()

    def note_wall(self, wall_s: float) -> None:
        self.pacer.note(wall_s, self.machine.time_ns)

    # ------------------------------------------------------------ advancing simulated time
    def _log(self, *entry) -> None:
        if self.log is not None:
            self.log.append(entry)

    def _run_to(self, t_ns: int) -> None:
        m = self.machine
        if t_ns > m.time_ns:
            self._log("run", t_ns - m.time_ns)
            if self.runner is not None:
                self.runner(t_ns - m.time_ns)
            else:
                m.run_until(t_ns)

    def _call_driver_if_due(self) -> None:
        m = self.machine
        while self.driver is not None and m.time_ns >= self.next_driver_ns:
            self.driver_frames += 1
            self._log("driver", self.driver_frames)
            self.driver(m, self.driver_frames)
            self.next_driver_ns = m.time_ns + m.refresh_period_ns

    def advance(self, ns: int) -> None:
        """Run the machine forward ``ns`` nanoseconds, calling the driver at each refresh period."""
        ns = int(ns)
        if ns < 0:
            raise ValueError("a view only runs its machine forward")
        target = self.machine.time_ns + ns
        while True:
            # stop at each picture of a recording and each refresh period of the driver on the way
            nxt = target
            if self.recorder is not None and self.recorder.due(target):
                nxt = min(nxt, self.recorder.next_ns)
            if self.driver is not None and self.next_driver_ns <= nxt:
                nxt = self.next_driver_ns
            self._run_to(nxt)
            self._capture_if_due()
            self._call_driver_if_due()
            if nxt >= target:
                break

    def advance_frame(self, wall_dt_s: float, max_frame_s: float) -> int:
        """One window frame's worth of simulated time (nothing while paused); returns the ns run."""
        ns = self.pacer.frame_ns(wall_dt_s, max_frame_s)
        if ns:
            self.advance(ns)
        return ns

    def step_instruction(self) -> int:
        """Execute one display-processor instruction (pauses the view); returns its cycles."""
        self.paused = True
        self._log("step")
        cycles = self.machine.step()
        self._call_driver_if_due()
        return cycles

    def step_frame(self) -> None:
        """Run one refresh period of simulated time (pauses the view); a recording goes on through it."""
        self.paused = True
        self.advance(self.machine.refresh_period_ns)

    def next_phosphor(self) -> str:
        names = sorted(PHOSPHORS)
        current = self.machine.phosphor_name
        if not self.machine.phosphor_selectable:
            return current
        name = names[(names.index(current) + 1) % len(names)] if current in names else names[0]
        self._log("phosphor", name)
        self.machine.set_phosphor(name)
        self._screen_key = None
        return name

    # ------------------------------------------------------------ the pen
    def hold_pen(self, position: tuple[float, float]) -> None:
        """The mouse is over the tube at ``position`` (screen units): the pen (or crosshair) follows,
        and so does a served workstation's GKS locator."""
        self.pen = position
        self.machine.set_pen(*position)
        if self.input_sink is not None:
            self.input_sink(LOCATOR, trigger=False, x_units=position[0], y_units=position[1])

    def press_pen(self) -> None:
        """The mouse button: the pen's tip switch, and the locator's trigger (GKS input)."""
        self.pen_pressed = True
        if self.input_sink is not None and self.pen is not None:
            self.input_sink(LOCATOR, trigger=True, x_units=self.pen[0], y_units=self.pen[1])
            if self.machine.has_light_pen:
                self.input_sink(PICK, trigger=True, x_units=self.pen[0], y_units=self.pen[1])

    def choose(self, number: int) -> int:
        """A function key: GKS CHOICE ``number`` on a served workstation."""
        if self.input_sink is not None:
            self.input_sink(CHOICE, trigger=True, choice=int(number))
        return int(number)

    # ------------------------------------------------------------ the keyboard as STRING device
    def takes_string(self) -> bool:
        """A served workstation's STRING device is active (a REQUEST STRING waits, or EVENT/SAMPLE
        mode): the keyboard types into it instead of giving window commands."""
        return self.input_sink is not None and echo.string_active(self)

    def type_key(self, key: str, text: str = "") -> bool:
        """One key for the string device: a printable character is typed, ``"backspace"`` takes the
        last one back, ``"return"`` is the device's trigger (it ends the string).  False (nothing
        done) when the string device is not active."""
        if not self.takes_string():
            return False
        if key == "return":
            self.input_sink(STRING, trigger=True, text="")
        elif key == "backspace":
            self.input_sink(STRING, trigger=False, text="\b")
        elif text and text.isprintable() and " " <= text <= "~":
            self.input_sink(STRING, trigger=False, text=text)
        else:
            return False
        return True

    def echo(self) -> dict:
        """What the workstation echoes now (``emulator.echo``): lines in tube units, the string's text."""
        return echo.echo_of(self)

    def lift_pen(self) -> None:
        """The mouse left this tube: the light pen is off the face (it sees nothing)."""
        if self.pen is None:
            return
        self.pen = None
        self.pen_pressed = False
        self.machine.set_pen(None)

    # ------------------------------------------------------------ pictures
    @property
    def screen_key(self):
        """What ``screen`` was last computed for: (simulated ns, phosphor, size or None)."""
        return self._screen_key

    def screen(self, size=None):
        """The tube image now (``machine.screen``), computed once per simulated instant; with
        ``size=(w, h)`` (at most the tube's pixels) the picture as shown at that size
        (``machine.image(size)``: rendered at that size, not rendered whole and scaled)."""
        m = self.machine
        key = (m.time_ns, m.phosphor_name, None if size is None else tuple(size))
        if key != self._screen_key:
            self._screen = m.screen if size is None else m.image(size)
            self._screen_key = key
            if size is None:
                self._native = self._screen.shape[1::-1]
        return self._screen

    @property
    def native_size(self) -> tuple[int, int]:
        """(width, height) of the tube's own picture, in pixels."""
        if self._native is None:
            self._native = self.machine.screen.shape[1::-1]
        return self._native

    def screenshot(self, directory) -> str:
        path = Path(directory) / f"afterglow-{self.name}-{self.machine.time_ns:012d}ns.png"
        self.last_screenshot = str(write_png(path, self.screen()))
        return self.last_screenshot

    def start_recording(self, root, fps: float = DEFAULT_RECORD_FPS) -> Path:
        """Record the tube from now at ``fps`` pictures per *simulated* second; ``stop_recording``
        writes them as an animated PNG in ``root`` that plays at the hardware's real speed."""
        root = Path(root)
        n = 0
        while (root / f"afterglow-{self.name}-rec{n:03d}.png").exists():
            n += 1
        self.recording_path = root / f"afterglow-{self.name}-rec{n:03d}.png"
        self.recorder = Recorder(fps, start_ns=self.machine.time_ns, max_frames=self.record_limit)
        self.recorder.capture(self.machine)
        return self.recording_path

    @property
    def recording(self) -> bool:
        return self.recorder is not None

    @property
    def recorded(self) -> int:
        return 0 if self.recorder is None else len(self.recorder.frames)

    def stop_recording(self) -> Path | None:
        """Stop and write the animation; returns its path (None if nothing was being recorded)."""
        rec, path = self.recorder, self.recording_path
        self.recorder = self.recording_path = None
        if rec is None:
            return None
        rec.save(path)
        self.last_recording = str(path)
        return path

    def _capture_if_due(self) -> None:
        rec = self.recorder
        if rec is not None and rec.due(self.machine.time_ns):
            rec.capture(self.machine)
            if rec.full:
                d = self.stop_recording()
                print(f"recording stopped after {rec.max_frames} frames: {d}", file=sys.stderr)

    # ------------------------------------------------------------ link
    def link_bytes_received(self) -> int:
        src = self.link_stats
        if src is None:
            return 0
        if callable(src):
            value = src()
        elif isinstance(src, dict):
            value = src
        else:
            value = src.stats
        if isinstance(value, dict):
            value = value.get("bytes_received", 0)
        return int(value or 0)


def replay(machine, log, driver=None) -> None:
    """Apply a ``View.log`` to a headless machine: the same simulated advances, the same pixels."""
    for entry in log:
        kind = entry[0]
        if kind == "run":
            machine.run(entry[1])
        elif kind == "step":
            machine.step()
        elif kind == "driver":
            driver(machine, entry[1])
        elif kind == "phosphor":
            machine.set_phosphor(entry[1])
        else:
            raise ValueError(f"unknown log entry {entry!r}")
