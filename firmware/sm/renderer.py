"""The ``gpu`` board's firmware: the display file through the one executor, vectors binned into work
items, SIMT kernels scan-converting them on the SMs into the frame buffer in their DRAM.

``SMRenderer`` is a ``firmware.scan_convert.RasterRenderer`` -- the same pass of the display
processor over the display file into a ``RasterSink`` (transforms, calls, text placement,
faults: one reader of the display file) -- whose scan conversion runs on the GPU instead of
numpy on the controller:

1. *binning* (here, on the controller, vectorised): each beam-on motion becomes a 32-byte work
   item -- end points through the viewport in frame-buffer pixels, whether its first pixel is
   the last vector's end (joined: written once), its colour, and its line-style pattern
   repeated to 32 bits and turned to the phase of its first pixel (the phase runs on along
   joined vectors of one run of equal attributes, as on the raster device), so that pixel i
   of the vector takes bit i mod 32;
2. the work items are written into DRAM after the two frame buffers;
3. ``line.asm`` is launched with one thread per vector (128 per block): each thread walks its
   vector with Bresenham's algorithm and writes its pixels with STB.  (``start_stepped`` /
   ``step_cycle``: the same re-render with its kernel run one SM cycle at a time.)

Coverage is the raster device's pixel for pixel.  Where they differ: pixels that several
vectors of *different colours* cover take the colour of whichever thread stored last (on
the raster device: the vector drawn last).  Within a warp the higher lane wins; across warps
issue order decides.  Intensity is not shown (as on the raster's 8-bit indexed buffer).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from devices.random_scan import KIND_JOINED, KIND_STROKE
from devices.sm.asm import assemble
from firmware.scan_convert.primitives import _PATTERN_BITS
from firmware.scan_convert.renderer import RasterRenderer, RenderStats

KERNEL_DIR = Path(__file__).parent
ITEM_WORDS = 8
BLOCK_THREADS = 128


def load_kernel(name: str):
    """Assemble ``firmware/sm/<name>.asm``."""
    path = KERNEL_DIR / f"{name}.asm"
    return assemble(path.read_text(), source=str(path), name=name)


def _patterns():
    """Per line style: (its bits repeated to 32 as an integer, its length); every length divides 32."""
    out = []
    for bits in _PATTERN_BITS:
        if 32 % bits.size:
            raise ValueError(f"a line style of {bits.size} pixels does not repeat in 32 bits")
        out.append((int(sum(1 << i for i in range(32) if bits[i % bits.size])), int(bits.size)))
    return out


class SMRenderer(RasterRenderer):
    """Rasterise the display file on the SMs of ``gpu`` into ``fb`` (which lives in ``gpu``'s DRAM)."""

    def __init__(self, memory, fb, gpu, work_base: int, **kw):
        super().__init__(memory, fb, **kw)
        if fb.bits_per_pixel != 8 or fb.layout != "packed":
            raise ValueError("the SM renderer draws 8-bit packed frame buffers")
        if fb.memory is not gpu.dram.memory:
            raise ValueError("the frame buffer must live in the SMs' DRAM")
        self.gpu = gpu
        self.work_base = int(work_base)
        self.kernel = load_kernel("line")
        self.patterns = _patterns()
        self.launches = 0
        self.kernel_cycles = 0
        self.last_launch = None
        self._stepping = False              # render(): start the kernel, do not run it (start_stepped)
        self.stepped: RenderStats | None = None     # a re-render whose kernel runs cycle by cycle

    def work_items(self, rows: np.ndarray) -> np.ndarray:
        """(N, 8) uint32 work items of one pass's beam-on motions (the binning step)."""
        n = len(rows)
        kind = rows[:, 6].astype(np.int64)
        stroke = kind == KIND_STROKE
        joined = kind == KIND_JOINED
        intensity = rows[:, 7].astype(np.int64)
        style = np.where(stroke, 0, rows[:, 8].astype(np.int64))
        colour = rows[:, 10].astype(np.int64)
        ends = np.floor(rows[:, 0:4]).astype(np.int64)
        c0, r0 = self.to_pixels(ends[:, 0], ends[:, 1])
        c1, r1 = self.to_pixels(ends[:, 2], ends[:, 3])
        major = np.maximum(np.abs(c1 - c0), np.abs(r1 - r0))
        kept = major + 1 - joined
        change = np.ones(n, dtype=bool)
        change[1:] = (colour[1:] != colour[:-1]) | (intensity[1:] != intensity[:-1]) | (style[1:] != style[:-1])
        first = np.cumsum(kept) - kept
        reset_at = np.where(change | ~joined, first, 0)
        phase = first - np.maximum.accumulate(reset_at)
        # the style repeated to 32 bits (every length divides 32) and turned so that bit (i mod 32)
        # is pixel i of the vector: pixel ``joined`` (the first written) takes the style at ``phase``
        rep = np.array([p[0] for p in self.patterns], dtype=np.uint64)[style]
        turn = ((phase - joined) % 32).astype(np.uint64)
        bits = ((rep >> turn) | (rep << (np.uint64(32) - turn))) & np.uint64(0xFFFFFFFF)
        items = np.stack([c0, r0, c1, r1, joined.astype(np.int64), colour, bits.astype(np.int64),
                          np.zeros(n, dtype=np.int64)], axis=1)
        return (items & 0xFFFFFFFF).astype(np.uint32)

    def _draw(self, rows: np.ndarray, st: RenderStats, buffer) -> int:
        st.primitives = len(rows)
        if not len(rows):
            return 0
        fb = self.fb
        items = self.work_items(rows)
        n = items.shape[0]
        dram = self.gpu.dram
        if self.work_base + items.nbytes > dram.size:
            raise ValueError(f"{n} work items do not fit in DRAM after the frame buffers")
        dram.words[self.work_base // 4:self.work_base // 4 + items.size] = items.reshape(-1)
        b = fb._buffer(buffer)
        params = [n, self.work_base, fb.base_addresses[b], fb.stride_bytes, fb.width, fb.height]
        grid = -(-n // BLOCK_THREADS)
        if self._stepping:
            self.gpu.begin(self.kernel, grid, BLOCK_THREADS, params)
            return 0
        result = self.gpu.launch_kernel(self.kernel, grid, BLOCK_THREADS, params)
        self._launched(result)
        return int(result.counters["bytes_stored"])

    def _launched(self, result) -> None:
        self.gpu.dram.memory.touch()
        self.launches += 1
        self.kernel_cycles += result.cycles
        self.last_launch = result

    def render(self, swap: bool = True, clear: bool = True, buffer=None) -> RenderStats:
        self.complete_stepped()
        st = super().render(swap, clear, buffer)
        if self.last_launch is not None and st.primitives:
            # the SMs' cycles replace the drawing processor's pixel writes
            st.cycles = st.clear_cycles + st.words_fetched * self.cost.word_fetch_cycles + self.last_launch.cycles
        return st

    # ------------------------------------------------------------ the window's single step
    def start_stepped(self) -> RenderStats:
        """Begin a re-render (clear, the display processor's pass, binning) whose kernel runs
        only as ``step_cycle`` is called; no swap is requested (``complete_stepped`` returns the
        stats when the kernel has finished)."""
        self.complete_stepped()
        self._stepping = True
        try:
            st = super().render(swap=False)
        finally:
            self._stepping = False
        if self.gpu.running:
            self.stepped = st
        return st

    def step_cycle(self) -> int | None:
        """One cycle of the stepped launch's SMs (None: none is running)."""
        if self.stepped is None:
            return None
        c = self.gpu.step_cycle()
        self.gpu.dram.memory.touch()
        return c

    @property
    def stepped_done(self) -> bool:
        return self.stepped is not None and not self.gpu.running

    def complete_stepped(self) -> RenderStats | None:
        """Run the stepped launch to its end (if one is running) and account it; its stats."""
        st = self.stepped
        if st is None:
            return None
        self.stepped = None
        result = self.gpu.run() if self.gpu.running else self.gpu.result
        self._launched(result)
        st.pixels_written = int(result.counters["bytes_stored"])
        st.cycles = st.clear_cycles + st.words_fetched * self.cost.word_fetch_cycles + result.cycles
        self.last_stats = st
        return st
