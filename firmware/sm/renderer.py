"""The ``gpu`` board's firmware: the display file through the one executor, vectors binned into work
items, SIMT kernels scan-converting them on the SMs into the frame buffer in their DRAM.

``SMRenderer`` is a ``firmware.scan_convert.RasterRenderer`` -- the same pass of the display
processor over the display file into a ``RasterSink`` (transforms, calls, text placement,
faults: one reader of the display file) -- whose scan conversion runs on the GPU instead of
numpy on the controller:

1. *binning* (here, on the controller, vectorised): each beam-on motion's pixels -- Bresenham's
   from its first pixel written (the second when it is joined to the last vector: its first is
   that one's end, written once) -- are clipped to the frame buffer in closed form and cut into
   runs of at most ``RUN_PIXELS``; each run is a work item of 8 words: pixels, the first one's
   byte address, the byte steps of the major and minor axes, the minor axis's slope and the
   run's first remainder as 32-bit fractions, its line-style pattern turned to the run's phase
   (the phase runs on along joined vectors of one run of equal attributes, as on the raster
   device) and its colour (``SMRenderer.runs``);
2. the work items are written into DRAM after the two frame buffers, each warp's fields side by
   side (a field of 32 threads is one 128-byte line);
3. ``line.asm`` is launched with one thread per run (192 per block: 2 SMs hold 3,072): each
   thread steps its address along the major axis, and along the minor one when its fraction
   wraps, and writes its pixels with STB -- no clip tests, four pixels a turn.  (``start_stepped`` /
   ``step_cycle``: the same re-render with its kernel run one SM cycle at a time.)

Coverage is the raster device's pixel for pixel.  Where they differ: pixels that several
vectors of *different colours* cover take the colour of whichever thread stored last (on
the raster device: the vector drawn last); runs are ordered by their length, not by the display
file.  Within a warp the higher lane wins; across warps issue order decides.  Intensity is not
shown (as on the raster's 8-bit indexed buffer).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from devices.sm.asm import assemble
from firmware.scan_convert.primitives import _PATTERN_BITS, MAX_LINE_PIXELS, clip_steps
from firmware.scan_convert.renderer import RasterRenderer, RenderStats

KERNEL_DIR = Path(__file__).parent
ITEM_WORDS = 8
BLOCK_THREADS = 192
RUN_PIXELS = 64         # the most pixels one thread of line.asm writes
# the most pixels one pass draws on the SMs: each is simulated cycle by cycle (about 650,000 a wall
# second here), so a pass that would write more (a host's polyline of thousands of vectors across
# the screen) draws this many and reports WORK_LIMIT, as one that runs away reports RUNAWAY
MAX_PASS_PIXELS = 1 << 20
BIN_VECTORS = 8192      # vectors binned at a time: their runs (64 bytes each, a vector's part on the
                        # frame buffer cut in 64s) take a few MB whatever the pass holds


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


def fixed_point(s, m, M):
    """Pixel ``s`` of vectors of major extent ``M`` and minor extent ``m`` (arrays): its minor offset
    floor((2 s m + M - 1) / 2 M), and the line kernel's 32-bit fraction there and its growth per
    pixel, K (see ``SMRenderer.runs``; K = 0 when the minor axis moves every pixel or never)."""
    num = 2 * s * m + M - 1
    den = np.maximum(2 * M, 1)
    off = np.where(M > 0, num // den, 0)
    rem = np.where(M > 0, num % den, 0)
    frac = ((rem << 32) + den - 1) // den
    slope = np.where((m == M) | (m == 0), 0, ((m << 32) + M - 1) // np.maximum(M, 1))
    return off, frac, slope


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
        self.fb_base = 0
        self.launches = 0
        self.kernel_cycles = 0
        self.draw_cycles = self.draw_bytes = 0      # the last pass's launches before a stepped one
        self.over_budget = False                    # the last pass had more than MAX_PASS_PIXELS
        self.last_launch = None
        self._stepping = False              # render(): start the kernel, do not run it (start_stepped)
        self.stepped: RenderStats | None = None     # a re-render whose kernel runs cycle by cycle

    def work_items(self, rows: np.ndarray, run_pixels: int = RUN_PIXELS) -> np.ndarray:
        """The work items of one pass's beam-on motions (the binning step): (warps, 8, 32) uint32,
        field f of a warp's 32 threads in ``[w, f]`` (``line.asm``'s layout), padded with empty
        items to whole blocks.  See ``runs`` for what they hold."""
        return self._items(self.runs(rows, run_pixels))

    @staticmethod
    def _items(runs: np.ndarray) -> np.ndarray:
        n = runs.shape[0]
        threads = max(BLOCK_THREADS, -(-n // BLOCK_THREADS) * BLOCK_THREADS)
        items = np.zeros((threads, ITEM_WORDS), dtype=np.int64)
        items[:n] = runs
        return (items & 0xFFFFFFFF).astype(np.uint32).reshape(-1, 32, ITEM_WORDS).transpose(0, 2, 1).copy()

    def runs(self, rows: np.ndarray, run_pixels: int = RUN_PIXELS, phase=None) -> np.ndarray:
        """(N, 8) int64: one row per run of at most ``run_pixels`` pixels that a thread of
        ``line.asm`` writes -- n, first pixel's byte address, major and minor byte steps, K,
        first fraction, pattern, colour (the kernel's fields).

        Every vector is Bresenham's from its first pixel written (1 when joined) to its end: pixel i
        of a vector of major extent M and minor extent m is ``i`` along the major axis and
        ``off(i) = floor((2 i m + M - 1) / (2 M))`` along the minor one (firmware.scan_convert's
        closed form).  It is clipped here: both coordinates are monotonic in i, so the pixels
        inside are one range [i0, i1] of i, found in integers from the inverse of ``off`` (off(i)
        >= t exactly when i >= ceil((2 M t - M + 1) / (2 m)); off(i) <= t exactly when
        i <= floor((2 M t + M) / (2 m))).  The range is cut into runs; a run from pixel s starts at
        off(s) with the remainder r = (2 s m + M - 1) mod 2 M, and the kernel's 32-bit fraction
        stands for r / 2 M: it starts at ceil(2^32 r / 2 M) and grows by K = ceil(2^32 m / M) a
        pixel, the minor axis moving when it wraps.  Rounding up both keeps the fraction at or
        above the exact value and less than (j + 1) / 2^32 above it after j steps, while the exact
        value is at least 1 / 2 M short of the next integer: so for j < 2^31 / M (runs of
        ``run_pixels`` <= 2^31 / M, else of one pixel) the fraction wraps exactly where the
        remainder does.  (m = M, a diagonal, moves the minor axis every pixel: both steps in the
        major one, K = 0.)

        Runs are ordered solid before styled, longest first, so that a warp's threads take the
        same path for as many turns: a pixel that runs of different colours share takes the colour
        of the thread that stores last (on the raster device: of the vector drawn last).
        ``phase``: the vectors' line-style phases (``Vectors.style_phase``) when ``rows`` are part
        of a pass (``_draw`` bins a long pass in pieces)."""
        n = len(rows)
        empty = np.zeros((0, ITEM_WORDS), dtype=np.int64)
        if not n:
            return empty
        fb = self.fb
        vec = self.vectors(rows)
        joined, style, colour = vec.first, vec.style, vec.colour
        c0, r0, c1, r1 = vec.c0, vec.r0, vec.c1, vec.r1
        dx, dy = c1 - c0, r1 - r0
        ax, ay = np.abs(dx), np.abs(dy)
        M = np.maximum(ax, ay)
        m = np.minimum(ax, ay)
        if int(M.max()) >= MAX_LINE_PIXELS:         # RasterRenderer._in_range keeps such vectors out
            raise ValueError(f"a vector of {int(M.max())} pixels: beyond the drawing processor's range")
        # runs of ``run_pixels``, or as many as the fractions are exact for (M run <= 2^31): a
        # vector a transformation threw far off the frame buffer has short runs
        run = np.clip((1 << 31) // np.maximum(M, 1), 1, run_pixels)
        # the line style's phase (as on the raster): pixel i of a vector takes the style at phase + i
        if phase is None:
            phase = vec.style_phase()
        # the axes: A major, B minor; their starts, signs, sizes and byte steps
        xmaj = ax >= ay
        W, H, stride = fb.width, fb.height, fb.stride_bytes
        A0, B0 = np.where(xmaj, c0, r0), np.where(xmaj, r0, c0)
        sA, sB = np.where(xmaj, np.sign(dx), np.sign(dy)), np.where(xmaj, np.sign(dy), np.sign(dx))
        stepA = sA * np.where(xmaj, 1, stride)
        stepB = sB * np.where(xmaj, stride, 1)
        # clipping: the range of i on the frame buffer (the raster device's own clip_steps)
        i0, i1 = clip_steps(c0, r0, c1, r1, W, H, joined)
        count = np.maximum(i1 - i0 + 1, 0)
        # the runs
        pieces = -(-count // run)
        v = np.repeat(np.arange(n), pieces)
        if not v.size:
            return empty
        k = np.arange(v.size) - np.repeat(np.cumsum(pieces) - pieces, pieces)
        s = i0[v] + k * run[v]
        cnt = np.minimum(run[v], i1[v] - s + 1)
        Mv, mv = M[v], m[v]
        off, frac, slope = fixed_point(s, mv, Mv)
        a = A0[v] + sA[v] * s
        b = B0[v] + sB[v] * off
        x, y = np.where(xmaj[v], a, b), np.where(xmaj[v], b, a)
        diagonal = (mv == Mv) & (Mv > 0)
        major = stepA[v] + np.where(diagonal, stepB[v], 0)
        # the style: bit 31 of (pattern << (pixels left)) is the style at phase + (s + j) for
        # pixel j of the run (pixels left: cnt - j), i.e. the repeated style turned right by T
        rep = np.array([p[0] for p in self.patterns], dtype=np.uint64)[style[v]]
        turn = ((s + cnt - 31 + phase[v]) % 32).astype(np.uint64)
        bits = ((rep >> turn) | (rep << (np.uint64(32) - turn))) & np.uint64(0xFFFFFFFF)
        pattern = np.where(style[v] == 0, 0xFFFFFFFF, bits.astype(np.int64))
        out = np.stack([cnt, self.fb_base + y * stride + x, major, stepB[v], slope, frac, pattern, colour[v]], axis=1)
        order = np.lexsort((-cnt, style[v] != 0))
        return out[order]

    def _batches(self, rows: np.ndarray, capacity: int):
        """The pass's runs, binned BIN_VECTORS vectors at a time (so binning needs bounded memory
        whatever the pass holds), in launches of at most ``capacity`` runs, in drawing order."""
        phase = self.vectors(rows).style_phase()
        pending = []
        held = pixels = 0
        self.over_budget = False
        for v0 in range(0, len(rows), BIN_VECTORS):
            runs = self.runs(rows[v0:v0 + BIN_VECTORS], phase=phase[v0:v0 + BIN_VECTORS])
            total = np.cumsum(runs[:, 0]) + pixels
            if total.size and total[-1] > MAX_PASS_PIXELS:
                runs = runs[:int(np.searchsorted(total, MAX_PASS_PIXELS, side="right"))]
                self.over_budget = True
            pixels = int(total[runs.shape[0] - 1]) if runs.shape[0] else pixels
            while runs.shape[0]:
                take = runs[:capacity - held]
                runs = runs[take.shape[0]:]
                pending.append(take)
                held += take.shape[0]
                if held == capacity:
                    yield np.concatenate(pending)
                    pending, held = [], 0
            if self.over_budget:
                break
        if held:
            yield np.concatenate(pending)

    def _draw(self, rows: np.ndarray, st: RenderStats, buffer) -> int:
        """Bin the pass's vectors into runs and launch ``line.asm`` on them: once, or, when the runs
        are more than the work area after the frame buffers holds, in as many launches as it
        takes, one after another (a later launch's pixels over an earlier one's, as later
        vectors over earlier ones on the raster device).  Returns the bytes stored."""
        st.primitives = len(rows)
        self.draw_cycles = self.draw_bytes = 0
        if not len(rows):
            return 0
        fb = self.fb
        self.fb_base = fb.base_addresses[fb._buffer(buffer)]
        dram = self.gpu.dram
        capacity = (dram.size - self.work_base) // (ITEM_WORDS * 4) // BLOCK_THREADS * BLOCK_THREADS
        if capacity < BLOCK_THREADS:
            raise ValueError("no room for one block of work items after the frame buffers")
        batches = self._batches(rows, capacity)
        batch = next(batches, None)
        while batch is not None:
            following = next(batches, None)
            if following is None and self.over_budget and st.fault is None:
                st.fault = "WORK_LIMIT"                 # all binned: the pass went over the budget
            items = self._items(batch)
            dram.words[self.work_base // 4:self.work_base // 4 + items.size] = items.reshape(-1)
            params = [self.work_base]
            grid = items.shape[0] * 32 // BLOCK_THREADS
            if self._stepping and following is None:
                self.gpu.begin(self.kernel, grid, BLOCK_THREADS, params)    # the last launch, stepped
                return self.draw_bytes
            result = self.gpu.launch_kernel(self.kernel, grid, BLOCK_THREADS, params)
            self._launched(result)
            self.draw_cycles += result.cycles
            self.draw_bytes += int(result.counters["bytes_stored"])
            batch = following
        return self.draw_bytes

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
            st.cycles = st.clear_cycles + st.words_fetched * self.cost.word_fetch_cycles + self.draw_cycles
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
        st.pixels_written = self.draw_bytes + int(result.counters["bytes_stored"])
        st.cycles = st.clear_cycles + st.words_fetched * self.cost.word_fetch_cycles + self.draw_cycles + result.cycles
        self.last_stats = st
        return st
