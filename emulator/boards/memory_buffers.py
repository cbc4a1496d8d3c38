"""Frame buffers of circulating memory: a drum track, or one shift register per line.

The display file is kept as on every workstation; the firmware
(``firmware.circulating.CirculatingRasterFirmware``) writes the pixels a change alters into
the circulating memory, each word when it comes round; the raster scan-out
(``devices.raster_scan.RasterScan``) reads the memory in step with its rotation and paints
the tube.  What a student sees: the picture is the same as a RAM frame buffer's, but every
update waits for the memory (counters ``wait_ns``, ``last_update_ns``).
"""
from __future__ import annotations

from contextlib import contextmanager


from devices.crt import CRT
from devices.drum import DrumFrameBuffer
from devices.framebuffer import FrameBuffer, VideoMemory
from devices.memory import DEFAULT_WORDS
from devices.raster_scan import PREVIEW_160x120_60, VGA_640x480_60, RasterScan, RasterTiming
from devices.shift_register import ShiftRegisterFrameBuffer
from emulator.boards.base import TUBE_UNITS, BoardBase
from firmware.circulating import CirculatingRasterFirmware


class CirculatingRasterBoard(BoardBase):
    """A 1-bit raster whose frame buffer circulates past one tap (``make_memory`` says how)."""

    hardware_name = "raster scan-out"
    phosphor_selectable = True

    def __init__(self, device: str, ws_type: int, *, phosphor: str = "P31", width: int | None = None,
                 height: int | None = None, memory_words: int = DEFAULT_WORDS, timing=None):
        super().__init__(device, ws_type, memory_words)
        tm = timing or VGA_640x480_60
        if not isinstance(tm, RasterTiming):
            raise ValueError(f"a {device} display's timing is a devices.raster_scan.RasterTiming")
        self.video_memory = VideoMemory(FrameBuffer.bytes_needed(tm.h_active, tm.v_active, 1))
        self.framebuffer = FrameBuffer(self.video_memory, tm.h_active, tm.v_active, 1)
        self.circulating = self.make_memory(self.framebuffer, tm)
        width, height = self.tube_size(width, height, tm)
        self.crt = CRT(width=width, height=height, phosphor=phosphor)
        self.processor = RasterScan(self.framebuffer, self.crt, tm)
        side = min(tm.h_active, tm.v_active)     # the square face on the raster's largest centred square
        self.viewport = ((tm.h_active - side) // 2, (tm.v_active - side) // 2, side)
        self.firmware = CirculatingRasterFirmware(self.display_file, self.circulating, lambda: self.time_ns,
                                                  viewport=self.viewport)

    def make_memory(self, fb: FrameBuffer, tm: RasterTiming):
        raise NotImplementedError

    @classmethod
    def default_tube_size(cls, timing=None) -> tuple[int, int]:
        tm = timing or VGA_640x480_60
        return tm.h_active, tm.v_active

    @classmethod
    def preview_options(cls) -> dict:
        return {"timing": PREVIEW_160x120_60}

    # ----------------------------------------------------------------- time
    @property
    def refresh_period_ns(self) -> int:
        tm = self.processor.timing
        return int(tm.time_of_cycle(tm.cycles_per_frame))

    def run_until(self, t_ns: int) -> None:
        """Scan out to ``t_ns``; each word is stored after the scan has read the cycle it lands at and
        before the scan next fetches its row (the same picture as storing it at its own cycle).
        Writes are stored in as few batches as that allows: about one per frame."""
        scan, mem, tm = self.processor, self.circulating, self.processor.timing
        t_ns = int(t_ns)
        end = tm.cycle_at(t_ns) + 1
        while True:
            cycles, fetch = mem.pending_windows(end)
            if not cycles.size:
                break
            p = min(int(fetch.min()) - 1, end - 1)
            scan.run_until(int(tm.time_of_cycle(p)))
            mem.apply_until(p)
        scan.run_until(t_ns)

    def step(self) -> int:
        """Scan one line; its cost in pixel-clock cycles."""
        tm = self.processor.timing
        nxt = (self.processor.cycle // tm.h_total + 1) * tm.h_total
        self.run_until(int(tm.time_of_cycle(nxt)) - 1)
        return tm.h_total

    @contextmanager
    def at_sync(self):
        """The host waits while the memory's write port is still landing earlier writes."""
        ready = self.circulating.busy_until_ns()
        if ready > self.time_ns:
            self.run_until(ready)
        yield self.display_file

    def load(self, words, addr: int = 0) -> None:
        """Write raw display-file words at ``addr``; the firmware traces them once (to END_FRAME or
        HALT) and writes their pixels into the circulating memory as its words come round."""
        self.memory.write(addr, words)
        self.firmware.load(int(addr))

    # --------------------------------------------------------------- views
    @property
    def beam(self) -> tuple[float, float, bool]:
        b = self.processor.beam_at()
        tm = self.processor.timing
        row = tm.v_active - 1 if b.row is None else min(b.row, tm.v_active - 1)
        col0, row0, side = self.viewport
        x = (min(b.pixel, tm.h_active - 1) - col0) * TUBE_UNITS / side
        y = TUBE_UNITS - 1 - (row - row0) * TUBE_UNITS / side
        return float(x), float(y), bool(b.visible)

    def counters(self) -> dict[str, int]:
        m, fw, p = self.circulating, self.firmware, self.processor
        last = fw.last_update[2] if fw.last_update else 0
        return {"frames": int(p.frames), "lines_fetched": int(p.lines_fetched),
                "words_written": m.words_written, "pixels_written": m.pixels_written,
                "pending_words": m.pending_words, "updates": fw.updates,
                "wait_ns": int(round(m.wait_cycles * 1e9 / p.timing.pixel_clock_hz)), "last_update_ns": int(last)}

    def _write_lines(self) -> list[str]:
        m, fw, tm = self.circulating, self.firmware, self.processor.timing
        avg = m.wait_cycles / m.words_written * tm.pixel_ns / 1000 if m.words_written else 0.0
        lines = [f"words written {m.words_written:,}  pixels {m.pixels_written:,}  pending {m.pending_words:,}",
                 f"waited {m.wait_cycles * tm.pixel_ns / 1e6:.3f} ms  ({avg:.2f} us a word)"]
        if fw.last_update:
            what, n, ns = fw.last_update
            lines.append(f"last: {what}  {n} px landed in {ns / 1e6:.3f} ms")
        return lines

    def summary(self) -> str:
        m, tm = self.circulating, self.processor.timing
        return (f"simulated {self.time_ns / 1e9:.3f} s, {self.processor.frames} raster frames, "
                f"{m.words_written} {m.kind} words written, waiting {m.wait_cycles * tm.pixel_ns / 1e6:.3f} ms")


class DrumBoard(CirculatingRasterBoard):
    """The frame on a drum track turning once per frame (3,600 rpm at 60 Hz), 16 pixels a word."""

    def make_memory(self, fb: FrameBuffer, tm: RasterTiming):
        return DrumFrameBuffer(fb, tm)

    def status_lines(self) -> list[str]:
        m, p = self.circulating, self.processor
        return [f"drum {m.rpm:,.0f} rpm  1 rev/frame {m.period_ns / 1e6:.3f} ms  {m.word_pixels} px/word",
                f"head at {m.head_angle(max(p.cycle - 1, 0)):.3f} rev  line {p.beam_at().line}  "
                f"avg latency {m.period_ns / 2e6:.3f} ms",
                f"frames {p.frames:,}  {p.timing.frame_rate_hz:.2f} Hz  lines read {p.lines_fetched:,}",
                ] + self._write_lines()


class ShiftRegisterBoard(CirculatingRasterBoard):
    """One circulating shift register per line (800 stages at VGA timing), clocked at 25.175 MHz."""

    def make_memory(self, fb: FrameBuffer, tm: RasterTiming):
        return ShiftRegisterFrameBuffer(fb, tm)

    def status_lines(self) -> list[str]:
        m, p = self.circulating, self.processor
        tm = p.timing
        return [f"shift registers {m.registers} x {m.stages} stages  clock {tm.pixel_clock_hz / 1e6:.3f} MHz",
                f"column at tap {m.at_tap(max(p.cycle - 1, 0))}  line {p.beam_at().line}  "
                f"max wait {m.period_ns / 1000:.2f} us (one line)",
                f"frames {p.frames:,}  {tm.frame_rate_hz:.2f} Hz  lines read {p.lines_fetched:,}",
                ] + self._write_lines()
