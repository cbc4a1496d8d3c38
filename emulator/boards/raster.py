"""Raster boards: the firmware scan-converts the display file into a frame buffer; the scan-out paints the tube.

``RasterBoard`` is a monochrome monitor (any phosphor); ``ShadowMaskBoard`` a
colour tube with three guns and a mask of triads.  Both keep the same display
file of segments; the firmware re-renders a double-buffered 8-bit frame
buffer in video memory whenever it changes, and the scan-out (VGA timing by
default) reads each line from video memory as the beam scans it.
"""
from __future__ import annotations

from contextlib import contextmanager

import numpy as np

from devices.crt import CRT
from devices.framebuffer import FrameBuffer, VideoMemory
from devices.memory import DEFAULT_WORDS
from devices.raster_scan import PREVIEW_160x120_60, VGA_640x480_60, RasterScan, RasterTiming
from devices.shadow_mask import ShadowMaskCRT
from emulator.boards.base import MAX_TUBE_SIDE, TUBE_UNITS, BoardBase
from firmware.scan_convert import RasterRenderer, RasterWorkstation


def raster_timing(timing) -> RasterTiming:
    """A raster board's timing (VGA 640 x 480 at 60 Hz by default), checked."""
    tm = timing or VGA_640x480_60
    if not isinstance(tm, RasterTiming):
        raise ValueError("a raster device's timing is a devices.raster_scan.RasterTiming")
    return tm


def square_viewport(tm: RasterTiming) -> tuple[int, int, int]:
    """The square tube face on the 4:3 raster: its largest centred square (column, row, side), as
    a GKS workstation transformation keeps the aspect ratio."""
    side = min(tm.h_active, tm.v_active)
    return (tm.h_active - side) // 2, (tm.v_active - side) // 2, side


class RasterBoard(BoardBase):
    """A frame-buffer display: display file -> scan conversion -> video memory -> scan-out -> tube."""

    hardware_name = "raster scan-out"

    phosphor_selectable = True
    tube_scale = 1                   # tube pixels per raster pixel (default tube size)

    def __init__(self, device: str, ws_type: int, *, phosphor: str = "P31", width: int | None = None,
                 height: int | None = None, memory_words: int = DEFAULT_WORDS, timing=None, **tube_options):
        super().__init__(device, ws_type, memory_words)
        self.tube_options = self.check_tube_options(tube_options)
        tm = raster_timing(timing)
        buffer_bytes = tm.h_active * tm.v_active          # 8 bits per pixel
        self.video_memory = VideoMemory(2 * buffer_bytes)
        self.framebuffer = FrameBuffer(self.video_memory, tm.h_active, tm.v_active, 8,
                                       base_addresses=(0, buffer_bytes))
        width, height = self.tube_size(width, height, tm)
        self.crt = self.make_tube(width, height, phosphor, tm)
        self.power_on(RasterRenderer(self.memory, self.framebuffer, viewport=square_viewport(tm)), tm)

    def power_on(self, renderer, tm: RasterTiming) -> None:
        """The firmware on ``renderer`` and the scan-out: the frame buffer's colour table holds the
        renderer's colours (index -> RGB), the display file is rendered once, the beam starts."""
        for i, rgb in enumerate(renderer.colour_table):
            self.framebuffer.set_colour_representation(i, *(int(c) / 255 for c in rgb))
        self.firmware = RasterWorkstation(self.display_file, renderer)
        self.firmware.regenerate("power on")
        self.processor = RasterScan(self.framebuffer, self.crt, tm, energy_per_pixel=self.gun_drive())

    def make_tube(self, width: int, height: int, phosphor: str, timing: RasterTiming):
        return CRT(width=width, height=height, phosphor=phosphor)

    tube_option_names: tuple[str, ...] = ()

    @classmethod
    def check_tube_options(cls, options: dict) -> dict:
        unknown = sorted(set(options) - set(cls.tube_option_names))
        if unknown:
            raise TypeError(f"a {cls.__name__} takes no option {', '.join(unknown)}"
                            + (f" (it takes {', '.join(cls.tube_option_names)})" if cls.tube_option_names else ""))
        return dict(options)

    @classmethod
    def default_tube_size(cls, timing=None) -> tuple[int, int]:
        tm = timing or VGA_640x480_60
        return cls.tube_scale * tm.h_active, cls.tube_scale * tm.v_active

    @classmethod
    def preview_options(cls) -> dict:
        return {"timing": PREVIEW_160x120_60}

    def gun_drive(self) -> float:
        """Beam energy per pixel at full intensity (1.0: as a vector drawn at the slew rate)."""
        return 1.0

    # ----------------------------------------------------------------- time
    @property
    def refresh_period_ns(self) -> int:
        """One raster frame."""
        tm = self.processor.timing
        return int(tm.time_of_cycle(tm.cycles_per_frame))

    def step(self) -> int:
        """Scan one line; its cost in pixel-clock cycles."""
        tm = self.processor.timing
        line = tm.h_total
        nxt = (self.processor.cycle // line + 1) * line
        self.processor.run_until(int(tm.time_of_cycle(nxt)))
        return line

    @contextmanager
    def at_sync(self):
        """Render into the hidden buffer; the scan-out swaps it in at vertical blank."""
        yield self.display_file
        self.firmware.flush()

    def pixel_index(self, x_units: float, y_units: float) -> int:
        """The frame buffer's colour index at a point: the buffer being drawn if a swap is pending
        (the newest complete picture), else the displayed one."""
        fb = self.framebuffer
        col, row = self.firmware.renderer.to_pixels(np.array([x_units]), np.array([y_units]))
        col = int(np.clip(col[0], 0, fb.width - 1))
        row = int(np.clip(row[0], 0, fb.height - 1))
        return int(fb.read_pixel(col, row, fb.draw_buffer if fb.swap_pending else fb.displayed))

    def pixel_block(self, x_units: float, y_units: float, columns: int, rows: int, dcol: int = 0, drow: int = 0):
        """INQUIRE PIXEL ARRAY: ``rows`` x ``columns`` colour indices from ``dcol``, ``drow`` pixels right
        of and below the one holding the point, rightwards and downwards (-1 off the frame buffer), from
        the same buffer as ``pixel_index``; ``columns == rows == 0``: that pixel's (column, row)."""
        fb = self.framebuffer
        col, row = (int(v[0]) for v in self.firmware.renderer.to_pixels(np.array([x_units]), np.array([y_units])))
        if not columns and not rows:
            return col, row
        cs, rs = col + dcol + np.arange(columns), row + drow + np.arange(rows)
        okc, okr = (cs >= 0) & (cs < fb.width), (rs >= 0) & (rs < fb.height)
        out = np.full((rows, columns), -1, dtype=np.int64)
        if okc.any() and okr.any():
            out[np.ix_(okr, okc)] = fb.read_rows(rs[okr], fb.draw_buffer if fb.swap_pending else fb.displayed)[:, cs[okc]]
        return out

    def load(self, words, addr: int = 0) -> None:
        """Write raw display-file words at ``addr`` and render from there (one pass, to END_FRAME or
        HALT), into the frame buffer shown from the next vertical blank."""
        self.memory.write(addr, words)
        self.firmware.renderer.start_addr = int(addr)
        self.firmware.regenerate("load")

    # --------------------------------------------------------------- views
    @property
    def beam(self) -> tuple[float, float, bool]:
        b = self.processor.beam_at()
        tm = self.processor.timing
        # in blanking the beam is off the visible raster: report the nearest edge
        row = tm.v_active - 1 if b.row is None else min(b.row, tm.v_active - 1)
        col0, row0, side = self.firmware.renderer.viewport
        x = (min(b.pixel, tm.h_active - 1) - col0) * TUBE_UNITS / side
        y = TUBE_UNITS - 1 - (row - row0) * TUBE_UNITS / side
        return float(x), float(y), bool(b.visible)

    def counters(self) -> dict[str, int]:
        p, fw = self.processor, self.firmware
        return {"frames": int(p.frames), "swaps": int(self.framebuffer.swaps), "lines_fetched": int(p.lines_fetched),
                "bytes_fetched": int(p.bytes_fetched), "re_renders": int(fw.regenerations),
                "render_cycles": int(fw.total_cycles)}

    def status_lines(self) -> list[str]:
        p = self.processor
        b = p.beam_at()
        fw = self.firmware
        tm = p.timing
        return [
            f"raster {tm.name}  pixel clock {tm.pixel_clock_hz / 1e6:.3f} MHz",
            f"line {b.line}  pixel {b.pixel}  {'visible' if b.visible else 'blanking'}",
            f"frames {p.frames:,}  {tm.frame_rate_hz:.2f} Hz  swaps {self.framebuffer.swaps}",
            f"lines fetched {p.lines_fetched:,}  bytes {p.bytes_fetched:,}",
            f"re-renders {fw.regenerations}  cycles {fw.total_cycles:,}  pixels {fw.total_pixels:,}",
        ]

    def summary(self) -> str:
        p = self.processor
        return (f"simulated {self.time_ns / 1e9:.3f} s, {p.frames} raster frames, "
                f"{self.firmware.regenerations} re-renders ({self.firmware.total_cycles} cycles)")


class ShadowMaskBoard(RasterBoard):
    """A shadow-mask colour tube: three guns, a mask of triads, rendered at twice the raster."""

    phosphor_selectable = False
    tube_phosphor = "P22 triads"
    tube_scale = 2                   # so that the triads show

    @classmethod
    def tube_size(cls, width, height, timing=None) -> tuple[int, int]:
        w, h = super().tube_size(width, height, timing)
        tm = timing or VGA_640x480_60
        if w % tm.h_active or h % tm.v_active or w // tm.h_active != h // tm.v_active:
            sizes = ", ".join(f"{k * tm.h_active}x{k * tm.v_active}" for k in (1, 2, 3)
                              if k * tm.h_active <= MAX_TUBE_SIDE)
            raise ValueError(f"tube size {w}x{h}: a shadow-mask tube is a whole multiple of its "
                             f"{tm.h_active}x{tm.v_active} raster ({sizes})")
        return w, h

    # the mask's geometry (devices.shadow_mask.ShadowMaskCRT): Machine(device="shadow-mask", dot_pitch_mm=0.84)
    tube_option_names = ("dot_pitch_mm", "screen_width_mm", "triads_across", "mask", "transmission")

    def make_tube(self, width: int, height: int, phosphor: str, timing: RasterTiming):
        return ShadowMaskCRT(width, height, raster_width=timing.h_active, raster_height=timing.v_active,
                             **self.tube_options)

    def gun_drive(self) -> float:
        # a shadow mask passes ~20 % of the beam: its guns are driven harder to make up for it
        return 1.0 / float(np.mean(self.crt.mean_transmission()))
