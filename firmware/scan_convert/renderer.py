"""The raster workstation's display-file renderer: the display processor drives the scan converter.

A raster workstation keeps the same display file as a vector one, and reads it
the same way: ``RasterRenderer`` runs the display processor
(``devices.random_scan.RandomScanProcessor``, single pass, as a storage tube's
controller does) with a ``RasterSink`` in place of a tube.  The processor
decodes and executes every instruction -- transforms, calls, faults, the
character generator's text placement -- and hands the sink what the beam
would have drawn: vectors, dots and character strokes in screen units, each
with the registers in force (intensity, line style, colour).  The sink only
scan-converts (``firmware.scan_convert.primitives``): Bresenham lines through
the viewport, line-style pixel patterns, 1-bit dither for intensity.

Fill areas need nothing of their own here: the display-code compiler writes a
fill area as its boundary plus parallel scan-line vectors (``firmware.displaycode``:
SOLID every unit row, HATCH every 8 units), and those are vectors like any other.

The picture's rules (as before the renderer went through the processor):

* a vector drawn on from the end of the last one (``KIND_JOINED``: no move, dot
  or text between) skips its first pixel (the shared vertex is written once)
  and continues the line-style pattern; any other vector, a dot, or a change of
  colour, intensity or line style starts the pattern afresh;
* character strokes are solid whatever the line style, their end points the
  character generator's (floored to whole screen units);
* pixels are written in the order the beam drew them (the last write wins).

``RasterWorkstation`` re-renders after segment delete / rename / visibility /
priority changes and counts the cost (``RasterCostModel``).
"""
from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from devices.framebuffer import FrameBuffer
from devices.memory import DisplayMemory
from devices.random_scan import (IDENTITY, KIND_JOINED, KIND_STROKE, Fault, RandomScanProcessor,
                                 VectorTiming)
from firmware.scan_convert.primitives import _PATTERN_BITS, bresenham_segments, clip_steps, plot, units_to_pixels

# fault register values of the display processor, by the names RenderStats.fault has always used
FAULT_NAMES = {Fault.STACK_OVERFLOW: "STACK_OVERFLOW", Fault.STACK_UNDERFLOW: "STACK_UNDERFLOW",
               Fault.ILLEGAL_INSTRUCTION: "ILLEGAL_INSTRUCTION", Fault.ADDRESS: "ADDRESS",
               Fault.COLOUR_INDEX: "COLOUR_INDEX"}
# The drawing processor's display-processor timing: only its stack depth matters here (the
# raster's cost is RasterCostModel's, counted from what the pass did, not the DP's cycles).
RASTER_DP_TIMING = VectorTiming(stack_depth=16)
_NO_ROWS = np.zeros((0, 13), dtype=np.float64)
# an end point further off than this (in display units, 65,536 screens) is beyond the drawing
# processor's range: the vector is not drawn and the pass reports VECTOR_RANGE (scan conversion
# is exact in 64-bit integers up to 2^30 pixels a vector, primitives.MAX_LINE_PIXELS)
MAX_END_UNITS = float(1 << 26)


@dataclass(frozen=True)
class RasterCostModel:
    """Cycle cost of rasterising a display file on the workstation's drawing processor.

    * every display-file word fetched: ``word_fetch_cycles`` (as on the display processor)
    * every primitive (vector, point, character stroke): ``primitive_setup_cycles``
      (transform the end points, set up Bresenham's deltas and decision variable)
    * every pixel written: ``pixel_write_cycles`` (one frame-buffer memory cycle;
      the read-modify-write of packed sub-byte pixels is counted the same)
    * clearing the draw buffer before a re-render: ``bytes / clear_bytes_per_cycle``
      (a block fill over a 32-bit memory bus).
    """

    word_fetch_cycles: int = 1
    primitive_setup_cycles: int = 8
    pixel_write_cycles: int = 1
    clear_bytes_per_cycle: int = 4
    cycle_ns: int = 100                    # a 10 MHz drawing processor




@dataclass
class RenderStats:
    words_fetched: int = 0
    instructions: int = 0
    primitives: int = 0
    pixels_written: int = 0
    clear_cycles: int = 0
    cycles: int = 0
    fault: str | None = None


class RasterSink:
    """The display processor's ``VectorSink`` on a raster workstation: keeps one pass's beam-on
    motions (rows as in ``devices.random_scan.sampling``) for the scan converter."""

    def __init__(self):
        self._chunks: list[np.ndarray] = []

    def advance_to(self, t_ns: int) -> None:
        pass                                # a frame buffer holds its pixels: nothing decays

    def vectors(self, rows: np.ndarray) -> None:
        self._chunks.append(rows)

    def take(self) -> np.ndarray:
        """Everything handed over since the last ``take``, in drawing order."""
        chunks, self._chunks = self._chunks, []
        if not chunks:
            return _NO_ROWS
        return chunks[0] if len(chunks) == 1 else np.vstack(chunks)


class RasterRenderer:
    """Rasterise the display file in ``memory`` (refresh program at address 0) into ``fb``.

    The display processor runs the program once (to END_FRAME or HALT) into a
    ``RasterSink``; its faults (bad address, illegal instruction, stack
    overflow/underflow, a colour index beyond the table) and a runaway program
    (more than ``max_instructions`` without stopping) end the pass and are reported
    in ``RenderStats.fault``; the frame buffer then holds what was drawn so far.
    SET_NAME and SET_BLINK have no effect on a raster picture.

    Colour: SET_COLOUR's index goes to the frame buffer as a colour index (<= 8 bpp;
    indices beyond the table are a fault) or, on 24 bits, through ``colour_table``
    (index -> RGB bytes).  Intensity (SET_INTENSITY 0..7): dithered on 1-bit buffers,
    scales the RGB on 24-bit buffers, not shown on 2..8-bit indexed buffers.  A pass
    starts with colour 1, intensity 7, solid lines, character size 0, no transform.
    """

    def __init__(self, memory, fb: FrameBuffer, cost: RasterCostModel = RasterCostModel(), *,
                 colour_table=None, background=0, stack_depth: int = 16,
                 max_instructions: int = 200_000, viewport=None):
        self.memory = memory
        self.fb = fb
        # where the 1024 x 1024-unit face lands: None = the whole frame buffer (stretched to
        # its shape), or (column, row, size) of a square of pixels (the GKS workstation
        # transformation keeps the aspect ratio: the largest square of the display surface)
        self.viewport = None if viewport is None else tuple(int(v) for v in viewport)
        self.cost = cost
        self.background = background
        self.stack_depth = int(stack_depth)
        self.max_instructions = int(max_instructions)
        if colour_table is None:
            colour_table = np.array([[0, 0, 0], [255, 255, 255], [255, 0, 0], [0, 255, 0], [0, 0, 255],
                                     [255, 255, 0], [0, 255, 255], [255, 0, 255]], dtype=np.uint8)
        self.colour_table = np.asarray(colour_table, dtype=np.uint8).reshape(-1, 3)
        self.last_stats: RenderStats | None = None
        # a plain word array (no DisplayMemory) is copied into a memory of its own at each render
        self._display_memory = memory if hasattr(memory, "generation") else DisplayMemory(max(1, len(memory)))
        self.sink = RasterSink()
        self.processor = RandomScanProcessor(self._display_memory, None,
                                             replace(RASTER_DP_TIMING, stack_depth=self.stack_depth),
                                             single_pass=True, replay_frames=False, sink=self.sink)
        self.processor.halted = True        # idle until a render starts it
        self.start_addr = 0                 # where each pass starts: the refresh program (or a loaded program)

    # -------------------------------------------------------------- pass
    def render(self, swap: bool = True, clear: bool = True, buffer=None) -> RenderStats:
        """One full pass over the display file into the draw buffer, then request a swap."""
        fb = self.fb
        st = RenderStats()
        if clear:
            fb.clear(self.background, buffer)
            st.clear_cycles = -(-fb.bytes_per_buffer // self.cost.clear_bytes_per_cycle)
        self._run_pass(st)
        st.pixels_written = self._draw(self._in_range(self.sink.take(), st), st, buffer)
        c = self.cost
        st.cycles = (st.words_fetched * c.word_fetch_cycles + st.primitives * c.primitive_setup_cycles
                     + st.pixels_written * c.pixel_write_cycles + st.clear_cycles)
        if swap:
            fb.request_swap()
        self.last_stats = st
        return st

    def render_time_ns(self, stats: RenderStats) -> int:
        return stats.cycles * self.cost.cycle_ns

    def _run_pass(self, st: RenderStats) -> None:
        """The display processor's one pass over the display file, into the sink."""
        mem = self._display_memory
        if mem is not self.memory:
            mem.write(0, np.asarray(self.memory, dtype=np.uint16)[:mem.size])
        p = self.processor
        fb = self.fb
        p.colour_entries = fb.colour_entries if fb.bits_per_pixel <= 8 else self.colour_table.shape[0]
        words0, instructions0 = p.words_fetched, p.instructions
        p.restart(self.start_addr, intensity=7, colour=1, linestyle=0, blink=0, charsize=0, name=0,
                  transform=IDENTITY, beam_x=0, beam_y=0, voltage=1)
        stopped = p.run_pass(self.max_instructions)
        st.words_fetched = p.words_fetched - words0
        st.instructions = p.instructions - instructions0
        if not stopped:
            st.fault = "RUNAWAY"
            p.halted = True
        elif p.fault != Fault.NONE:
            st.fault = FAULT_NAMES[p.fault]

    @staticmethod
    def _in_range(rows: np.ndarray, st: RenderStats) -> np.ndarray:
        """The beam-on motions whose ends are within ``MAX_END_UNITS`` (NaN is not); if any is not,
        the pass's fault is VECTOR_RANGE (unless it has one already) and the rest are drawn."""
        ok = (np.abs(rows[:, 0:4]) <= MAX_END_UNITS).all(axis=1)
        if ok.all():
            return rows
        if st.fault is None:
            st.fault = "VECTOR_RANGE"
        return rows[ok]

    def vectors(self, rows: np.ndarray) -> "Vectors":
        """One pass's beam-on motions as scan conversion reads them (``Vectors``)."""
        kind = rows[:, 6].astype(np.int64)
        style = np.where(kind == KIND_STROKE, 0, rows[:, 8].astype(np.int64))    # strokes are solid
        colour, intensity = rows[:, 10].astype(np.int64), rows[:, 7].astype(np.int64)
        ends = np.floor(rows[:, 0:4]).astype(np.int64)              # strokes: the generator's floats
        c0, r0 = self.to_pixels(ends[:, 0], ends[:, 1])
        c1, r1 = self.to_pixels(ends[:, 2], ends[:, 3])
        change = np.ones(len(rows), dtype=bool)
        change[1:] = (colour[1:] != colour[:-1]) | (intensity[1:] != intensity[:-1]) | (style[1:] != style[:-1])
        return Vectors((kind == KIND_JOINED).astype(np.int64), style, colour, intensity, c0, r0, c1, r1, change)

    def to_pixels(self, x, y):
        """Display-file units -> frame-buffer (column, row) through the viewport."""
        if self.viewport is None:
            return units_to_pixels(x, y, self.fb.width, self.fb.height)
        col0, row0, n = self.viewport
        cols, rows = units_to_pixels(x, y, n, n)
        return cols + col0, rows + row0

    def _draw(self, rows: np.ndarray, st: RenderStats, buffer) -> int:
        """Scan-convert one pass's beam-on motions, all at once, in drawing order; returns the
        pixels written."""
        st.primitives = len(rows)
        if not len(rows):
            return 0
        fb = self.fb
        v = self.vectors(rows)
        style, colour, intensity, change = v.style, v.colour, v.intensity, v.change
        # only the steps on the frame buffer are made (a joined vector's vertex is written once,
        # by the vector before it): a vector thrown far off costs what its visible part costs
        i0, i1 = clip_steps(v.c0, v.r0, v.c1, v.r1, fb.width, fb.height, v.first)
        xs, ys, seg, step = bresenham_segments(np.stack([v.c0, v.r0, v.c1, v.r1], axis=1), i0, i1)
        if (style != 0).any():
            phase = v.style_phase()[seg] + step
            on = np.ones(xs.size, dtype=bool)
            pix_style = style[seg]
            for code in np.unique(style[style != 0]).tolist():
                bits = _PATTERN_BITS[code]
                sel = pix_style == code
                on[sel] = bits[phase[sel] % bits.size]
            xs, ys, seg = xs[on], ys[on], seg[on]
        # plot run by run (a run shares colour, intensity and line style: pixels_written counts
        # each run's distinct pixels, as the drawing processor writes them)
        starts = np.flatnonzero(change[1:]) + 1
        bounds = np.searchsorted(seg, np.concatenate(([0], starts, [len(rows)])))
        run_rows = np.concatenate(([0], starts))
        written = 0
        for r, a, b in zip(run_rows.tolist(), bounds[:-1].tolist(), bounds[1:].tolist()):
            if a == b:
                continue
            c, level = int(colour[r]), int(intensity[r])
            if fb.bits_per_pixel == 24:
                rgb = np.rint(self.colour_table[c].astype(np.float64) * level / 7).astype(np.int64)
                written += plot(fb, xs[a:b], ys[a:b], rgb, buffer, function="render")
            elif level == 0 and fb.bits_per_pixel == 1:
                continue
            else:
                written += plot(fb, xs[a:b], ys[a:b], c, buffer, intensity=level / 7, function="render")
        return written


@dataclass
class Vectors:
    """One pass's beam-on motions as scan conversion reads them (``RasterRenderer.vectors``): per
    vector its first step written (1: joined to the vector before, whose end it shares), line
    style (0 for character strokes), colour, intensity, end points in frame-buffer pixels, and
    whether a run of equal attributes starts at it."""

    first: np.ndarray
    style: np.ndarray
    colour: np.ndarray
    intensity: np.ndarray
    c0: np.ndarray
    r0: np.ndarray
    c1: np.ndarray
    r1: np.ndarray
    change: np.ndarray

    def style_phase(self) -> np.ndarray:
        """Per vector, the line style's phase at its step 0: pixel i of vector v takes the style at
        ``phase[v] + i``.  The phase counts the pixels written (steps ``first..M``) since the run of
        equal attributes began or the last vector not joined to the one before it, and runs on
        over pixels off the frame buffer as over those on it."""
        M = np.maximum(np.abs(self.c1 - self.c0), np.abs(self.r1 - self.r0))
        kept = M + 1 - self.first
        start = np.cumsum(kept) - kept
        reset_at = np.where(self.change | (self.first == 0), start, 0)
        return start - np.maximum.accumulate(reset_at) - self.first


class RasterWorkstation:
    """A raster workstation's firmware: every change that alters the picture re-renders the
    whole frame buffer from the display file (a raster screen cannot erase one segment
    selectively), and the cost of each regeneration is counted.

    It listens to the segment store: changes mark the picture out of date, and ``flush``
    renders once for however many changes came since (the machine flushes after each
    batch of display-file edits).  The segment operations below are the store's, each
    followed by a flush.
    """

    # events of firmware.segments.SegmentStore that change a raster picture
    PICTURE_EVENTS = frozenset({"append", "delete", "rename", "visibility", "priority", "transform", "clear"})

    def __init__(self, store, renderer: RasterRenderer):
        self.store = store
        self.renderer = renderer
        self.regenerations = 0
        self.total_cycles = 0
        self.total_pixels = 0
        self.history: list[tuple[str, RenderStats]] = []
        self.dirty: list[str] = []          # events since the last render
        # the workstation's 3-D picture: scene3d(renderer) draws its meshes into the draw buffer
        # after each 2-D pass (set by firmware.interpreter.three_d; None: no 3-D)
        self.scene3d = None
        store.listeners.append(self._changed)

    def _changed(self, event: str, **details) -> None:
        if event in self.PICTURE_EVENTS:
            self.dirty.append(event)

    def flush(self) -> RenderStats | None:
        """Re-render if anything changed since the last render."""
        if not self.dirty:
            return None
        reason = self.dirty[-1] if len(set(self.dirty)) == 1 else "+".join(sorted(set(self.dirty)))
        return self.regenerate(reason)

    def regenerate(self, reason: str = "redraw") -> RenderStats:
        self.dirty = []
        if self.scene3d is None:
            st = self.renderer.render()
        else:
            # the 3-D picture (firmware.interpreter.three_d) after the 2-D pass, into the same
            # draw buffer, before the swap
            st = self.renderer.render(swap=False)
            self.scene3d(self.renderer)
            self.renderer.fb.request_swap()
        self.regenerations += 1
        self.total_cycles += st.cycles
        self.total_pixels += st.pixels_written
        self.history.append((reason, st))
        return st

    def delete_segment(self, name: int) -> RenderStats:
        self.store.delete_segment(name)
        return self.flush()

    def rename_segment(self, old: int, new: int) -> RenderStats:
        self.store.rename_segment(old, new)
        return self.flush()

    def set_visibility(self, name: int, visible: bool) -> RenderStats:
        self.store.set_visibility(name, visible)
        return self.flush()

    def set_segment_priority(self, name: int, priority: float) -> RenderStats:
        self.store.set_segment_priority(name, priority)
        return self.flush()

    def set_segment_transformation(self, name: int, matrix) -> RenderStats:
        self.store.set_segment_transformation(name, matrix)
        return self.flush()
