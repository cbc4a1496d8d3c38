"""The front class: one emulated graphics workstation, headless or in a window.

``Machine(device="random-scan", phosphor="P31")`` assembles display memory,
the firmware's segment store (the display file), the display hardware and the
tube, all on one integer simulated clock in nanoseconds::

    m = Machine()
    m.run(ns=16_666_700)       # one refresh period of simulated time
    m.step()                   # one display-processor instruction; returns its cycles
    m.screen                   # H x W x 3 uint8: what the tube shows now
    m.image(size=(w, h))       # h x w x 3 uint8: the same shown at a smaller size, rendered at it
    m.screenshot("out.png")

Nothing here reads the wall clock: the same calls give the same cycles and
the same pixels on every run.
"""
from __future__ import annotations

import numpy as np

from devices.memory import DEFAULT_WORDS
from emulator import registry

TUBE_UNITS = 1024


def __getattr__(name):
    # ``DEVICES``: every registered device, read from the registry at the time of asking
    if name == "DEVICES":
        return registry.names()
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


class Machine:
    """An emulated workstation: the board of ``device`` (display memory + firmware + display hardware + tube).

    Parameters: ``device`` (a name in ``emulator.registry``), ``phosphor`` (a
    name from ``devices.phosphor.PHOSPHORS``; a beam-penetration, storage or
    shadow-mask tube has its own phosphors), ``width``/``height`` of the tube
    image in pixels, ``memory_words`` of display memory, ``timing`` of the
    display hardware (a vector generator's ``VectorTiming``, a raster's
    ``RasterTiming``), and the board's own options (``colour_order`` of a
    beam-penetration display: "display-file" or "sorted").

    Raster devices ("raster": a monochrome monitor, "shadow-mask": a colour
    tube) keep the same display file; the firmware scan-converts it into a
    double-buffered 8-bit frame buffer in video memory whenever it changes,
    and the scan-out paints the tube line by line.  Their tube is as large as
    the raster (default VGA 640 x 480; a shadow-mask tube renders at twice
    that, so the triads show) unless ``width``/``height`` say otherwise.

    Parts only one family has (``framebuffer``, ``video_memory``, ``firmware``)
    are the board's: ``machine.framebuffer`` reads ``machine.board.framebuffer``.
    """

    def __init__(self, device: str = "random-scan", phosphor: str = "P31", width: int | None = None,
                 height: int | None = None, memory_words: int = DEFAULT_WORDS, timing=None, **options):
        entry = registry.entry(device)
        self.device = device
        self.board = entry.board_class()(device, entry.ws_type, phosphor=phosphor, width=width, height=height,
                                         memory_words=memory_words, timing=timing, **options)

    def __getattr__(self, name):
        # only called for what Machine itself does not define: the board's own parts
        if name == "board":
            raise AttributeError(name)
        return getattr(self.board, name)

    # --------------------------------------------------------------- parts
    @property
    def ws_type(self) -> int:
        """The GKS workstation type of this device (``emulator.registry``)."""
        return self.board.ws_type

    @property
    def memory(self):
        return self.board.memory

    @property
    def display_file(self):
        """The firmware's segment store (``firmware.segments.SegmentStore``)."""
        return self.board.display_file

    @property
    def processor(self):
        return self.board.processor

    @property
    def crt(self):
        return self.board.crt

    @property
    def raster(self) -> bool:
        """Whether the display hardware scans a frame buffer (it walks no display file itself)."""
        return not self.board.has_program_counter

    # ----------------------------------------------------------------- time
    @property
    def time_ns(self) -> int:
        return self.board.time_ns

    @property
    def timing(self):
        """The display processor's ``VectorTiming``, or the raster's ``RasterTiming``."""
        return self.board.processor.timing

    @property
    def refresh_period_ns(self) -> int:
        """One refresh period: the vector display's sync period, or one raster frame."""
        return self.board.refresh_period_ns

    def run(self, ns: int) -> None:
        """Run ``ns`` nanoseconds of simulated time."""
        if ns < 0:
            raise ValueError("cannot run backwards")
        self.run_until(self.time_ns + int(ns))

    def run_until(self, t_ns: int) -> None:
        self.board.run_until(int(t_ns))

    def run_frames(self, n: int) -> None:
        """Run ``n`` refresh periods of simulated time (``refresh_period_ns`` each)."""
        self.run(n * self.refresh_period_ns)

    def step(self) -> int:
        """Execute one display-processor instruction (raster devices: scan one line);
        return its cost in cycles (pixel-clock cycles on a raster)."""
        return self.board.step()

    # ------------------------------------------------------------ firmware
    def at_sync(self):
        """Change the display file where the hardware allows it (a context manager yielding the store).

        A refresh display's firmware updates display memory between frames, so
        the processor never runs half-moved code: the machine runs on (in
        simulated time) to the end of the current frame, then yields.  A
        storage tube waits only while its controller draws; a raster renders
        into the hidden buffer, swapped in at vertical blank.
        """
        return self.board.at_sync()

    def load(self, words, addr: int = 0) -> None:
        """Write raw display-file words at ``addr`` and restart the processor there (tests, tools)."""
        self.board.load(words, addr)

    # --------------------------------------------------------------- views
    @property
    def beam(self) -> tuple[float, float, bool]:
        """Beam position in screen units and whether it is on, now."""
        return self.board.beam

    @property
    def has_light_pen(self) -> bool:
        """A refresh vector display's processor senses a light pen (a storage tube or a raster does not)."""
        return self.board.has_light_pen

    @property
    def light_pen(self) -> tuple[float, float] | None:
        """Where the light pen is held to the face, screen units (y up); None when lifted."""
        return self.board.light_pen

    @light_pen.setter
    def light_pen(self, position) -> None:
        if position is None:
            self.set_pen(None)
        else:
            self.set_pen(*position)

    def set_pen(self, x_units: float | None = None, y_units: float | None = None) -> None:
        """Hold the light pen to the face at (``x_units``, ``y_units``); ``set_pen(None)`` lifts it.

        From then on the display processor notes every time the pen sees the beam
        draw a detectable segment (``pen_hit``, ``pen_hits``)."""
        if x_units is None and y_units is None:
            position = None
        elif x_units is None or y_units is None:
            raise ValueError("give both x_units and y_units, or neither to lift the pen")
        else:
            position = (float(x_units), float(y_units))
        self.board.set_pen(position)

    def lift_pen(self) -> None:
        self.set_pen(None)

    @property
    def pen_hit(self) -> tuple[int, int, float, float] | None:
        """The latest light-pen detection: (t_ns, segment name, x_units, y_units), or None."""
        return self.board.pen_hit

    @property
    def pen_hits(self) -> int:
        """Light-pen detections so far (one per pass of the beam under the pen)."""
        return self.board.pen_hits

    def pixel_index(self, x_units: float, y_units: float) -> int | None:
        """The colour index a frame-buffer board stores at a point (None: no frame buffer)."""
        return self.board.pixel_index(x_units, y_units)

    @property
    def program_counter(self) -> int | None:
        """The display processor's PC (None on a raster display, which has none)."""
        return self.board.program_counter

    takes_keys = False               # a Machine has no keyboard (a Tektronix terminal does)

    @property
    def hardware_name(self) -> str:
        """What reads the display file: "display processor", "raster scan-out", ..."""
        return self.board.hardware_name

    def status_lines(self) -> list[str]:
        """Registers and counters of the display hardware, one line each (the window's panel)."""
        return self.board.status_lines()

    def summary(self) -> str:
        """One line for the command line: what ran, in simulated time."""
        return self.board.summary()

    def counters(self) -> dict[str, int]:
        """The display hardware's counters by name."""
        return self.board.counters()

    def listing(self, before: int, after: int) -> list[tuple[int, str, bool, str | None]]:
        """The display-file listing around the PC: (address, text, is_pc, region label)."""
        return self.board.listing(before, after)

    @property
    def screen(self) -> np.ndarray:
        """The tube at this instant, as seen by a viewer: H x W x 3 uint8 (C-contiguous)."""
        return self.board.screen

    def image(self, size=None) -> np.ndarray:
        """The tube now, as ``screen``; with ``size=(w, h)`` (at most the tube's pixels) the picture
        as shown at that size, rendered at it (``devices.board.Tube.image``), h x w x 3 uint8."""
        return self.board.image(size)

    def screenshot(self, path) -> str:
        return self.board.screenshot(path)

    @property
    def phosphor_name(self) -> str:
        """The tube's phosphor: a name from ``PHOSPHORS``, or what the tube's own screen is."""
        return self.board.phosphor_name

    @property
    def phosphor_description(self) -> str:
        return self.board.phosphor_description

    @property
    def phosphor_selectable(self) -> bool:
        return self.board.phosphor_selectable

    def set_phosphor(self, name: str) -> None:
        self.board.set_phosphor(name)

    def svg_text(self) -> str:
        """The visible segments as an SVG document (``emulator.svg``; EXPORT SVG over the wire)."""
        from emulator.svg import svg_text

        return svg_text(self)

    def export_svg(self, path) -> str:
        """The visible segments as SVG (``emulator.svg``): vectors with their styles, colours, dots, text."""
        from emulator.svg import export_svg

        return export_svg(self, path)

    def trace(self, path, from_ns: int | None = None, to_ns: int | None = None, *, ns: int | None = None):
        """Run on and write a waveform trace (VCD, timescale 1 ns) of the display hardware's signals
        from ``from_ns`` (default: now) to ``to_ns`` (or ``ns`` from ``from_ns``); the path written.
        ``emulator.trace`` lists the signals."""
        from emulator.trace import write_trace

        start = self.time_ns if from_ns is None else int(from_ns)
        if to_ns is None:
            to_ns = start + (self.refresh_period_ns if ns is None else int(ns))
        return write_trace(self, path, start, int(to_ns))
