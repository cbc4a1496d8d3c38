"""What every board has in common: display memory with its segment store, the listing, the views.

A board subclass builds its tube, its display hardware and its firmware in
``__init__`` and overrides what differs (``run_until``, ``step``,
``at_sync``, ``beam``, the status lines).  The capability flags are class
attributes, so the window and the interpreter read them instead of guessing.
"""
from __future__ import annotations

import numpy as np

from devices.memory import DEFAULT_WORDS, DisplayMemory
from emulator.listing import Listing
from emulator.png import write_png
from firmware.segments import SegmentStore

TUBE_UNITS = 1024
MIN_TUBE_SIDE = 16                   # pixels; below this nothing of the display file can be seen
MAX_TUBE_SIDE = 8192                 # pixels; a tube's layers are float arrays: 8192^2 x 4 B = 256 MiB each


class BoardBase:
    """Display memory + segment store; the parts every board shares (see ``devices.board.Board``)."""

    has_light_pen = False
    has_program_counter = False
    phosphor_selectable = False
    tube_phosphor = ""               # what the tube's own screen is, when it is not selectable
    hardware_name = "display hardware"   # what reads the display file, for the registers panel

    def __init__(self, device: str, ws_type: int, memory_words: int = DEFAULT_WORDS):
        self.device = device
        self.ws_type = int(ws_type)
        self.memory = DisplayMemory(memory_words)
        # a sixteenth of display memory for the refresh program (84 segments in 16 K words)
        self.display_file = SegmentStore(self.memory, refresh_words=max(1024, memory_words // 16))
        self.firmware = None         # device firmware beyond the segment store
        self._listing = Listing()
        self._pen = None             # where the light pen is held (screen units), or None

    # ----------------------------------------------------------------- sizes and timing
    @classmethod
    def default_tube_size(cls, timing=None) -> tuple[int, int]:
        """The tube's pixels when none are asked for."""
        return (1024, 1024)

    @classmethod
    def tube_size(cls, width: int | None, height: int | None, timing=None) -> tuple[int, int]:
        """The tube's pixels for a request of ``width`` and/or ``height`` (None: from the default's
        aspect); a size the tube cannot take is a ``ValueError`` that says what it can."""
        dw, dh = cls.default_tube_size(timing)
        if width is None and height is None:
            return dw, dh
        if height is None:
            height = max(1, round(width * dh / dw))
        elif width is None:
            width = max(1, round(height * dw / dh))
        width, height = int(width), int(height)
        for side in (width, height):
            if not MIN_TUBE_SIDE <= side <= MAX_TUBE_SIDE:
                raise ValueError(f"tube size {width}x{height}: each side is {MIN_TUBE_SIDE}..{MAX_TUBE_SIDE} pixels")
        return width, height

    @classmethod
    def preview_options(cls) -> dict:
        """``Machine`` options for a small, quick picture of this device (thumbnails, golden images)."""
        return {"width": 128, "height": 128}

    @classmethod
    def make_timing(cls, **overrides):
        """The display hardware's timing with ``overrides`` (refresh_hz, clock_mhz, slew_units_per_us)."""
        given = sorted(k for k, v in overrides.items() if v is not None)
        if given:
            raise ValueError(f"a {cls.__name__} takes no timing options ({', '.join(given)})")
        return None

    # ----------------------------------------------------------------- time
    @property
    def time_ns(self) -> int:
        return self.processor.time_ns

    @property
    def timing(self):
        return self.processor.timing

    def run_until(self, t_ns: int) -> None:
        self.processor.run_until(int(t_ns))

    @property
    def settled(self) -> bool:
        """A refreshed board shows every change in its next refresh: nothing is outstanding."""
        return True

    def settle(self, limit_ns: int) -> bool:
        return self.settled

    # ------------------------------------------------------------ light pen
    def set_pen(self, position) -> None:
        """A board without a pen circuit sees nothing; the position is only remembered."""
        self._pen = position

    @property
    def light_pen(self):
        return self._pen

    @property
    def pen_hit(self):
        return None

    @property
    def pen_hits(self) -> int:
        return 0

    @property
    def program_counter(self) -> int | None:
        return None

    def pixel_index(self, x_units: float, y_units: float) -> int | None:
        """The colour index the board's frame buffer holds at a point of the face (newest complete
        picture), or None: this board keeps no frame buffer."""
        return None

    def load(self, words, addr: int = 0) -> None:
        raise ValueError(f"a {self.device} board has no display processor to load a program into; "
                         "build its display file with at_sync()")

    # --------------------------------------------------------------- views
    def listing(self, before: int, after: int):
        return self._listing.lines(self.memory, self.display_file, self.program_counter, before, after)

    def counters(self) -> dict[str, int]:
        return {"frames": int(self.processor.frames)}

    @property
    def screen(self) -> np.ndarray:
        """The tube at this instant, as seen by a viewer: H x W x 3 uint8 (C-contiguous)."""
        return np.ascontiguousarray(self.crt.image(), dtype=np.uint8)

    def image(self, size=None) -> np.ndarray:
        """The tube as ``screen``, or shown at ``size=(w, h)``: h x w x 3 uint8 (``Tube.image``)."""
        if size is None:
            return self.screen
        return np.ascontiguousarray(self.crt.image(size=size), dtype=np.uint8)

    def screenshot(self, path) -> str:
        return str(write_png(path, self.screen))

    @property
    def phosphor_name(self) -> str:
        if self.phosphor_selectable:
            return self.crt.phosphor.name
        return self.tube_phosphor

    @property
    def phosphor_description(self) -> str:
        return self.crt.phosphor.description if self.phosphor_selectable else ""

    def set_phosphor(self, name: str) -> None:
        if not self.phosphor_selectable:
            raise ValueError(f"the {self.device} tube's phosphors are part of it and cannot be changed")
        self.crt.set_phosphor(name)
