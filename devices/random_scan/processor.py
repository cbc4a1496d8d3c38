"""The display processor itself: registers, the run loop and the clock it keeps.

``RandomScanProcessor`` joins the rooms of the processor (each a mixin in its own module):

* ``executor.ScalarExecutor`` -- one instruction at a time, a handler per opcode;
* ``bulk.BulkExecutor`` -- straight-line runs with numpy;
* ``replay.FrameReplay`` -- recorded frames replayed while memory is unchanged;
* ``light_pen.LightPen`` -- the pen's photocell and latch;
* ``sampling.BeamOutput`` -- beam samples for a phosphor, or vectors for a sink.
"""
from __future__ import annotations


from devices.memory import DisplayMemory
from devices.random_scan.bulk import _BULK_IMM_MAX, BulkExecutor
from devices.random_scan.curve_generator import path_at
from devices.random_scan.executor import ScalarExecutor
from devices.random_scan.light_pen import LightPen
from devices.random_scan.replay import FrameReplay
from devices.random_scan.sampling import BeamOutput, VectorSink
from devices.random_scan.timing import (DISPLAY_FILE_ORDER, IDENTITY, OPCODE, SORTED_BY_COLOUR, STATE_FIELDS,
                                        TUBE_UNITS, Fault, VectorTiming)


def motion_at(motion: tuple, t: int) -> tuple[float, float, bool]:
    """Where a beam motion record puts the beam at time ``t`` (screen units) and whether it is lit.

    A record is ``(t0, t1, x0, y0, x1, y1, on)``: from (x0, y0) at t0 to (x1, y1) at t1 in a
    straight line, lit if ``on``; before t0 (the instruction's fetch) the beam waits at its
    start, blanked; from t1 on it is at the end, blanked.  A curve's record (ARC, BEZIER) has
    an 8th element, its ``curve_generator.CurvePath`` relative to (t0, x0, y0): the beam is on
    the generator's step chords, interpolated within a step, and lit only in the steps the line
    style lights.  Every executor (one at a time, bulk, replay) and the VCD trace read the
    beam through this one function.
    """
    t0, t1, x0, y0, x1, y1, on = motion[:7]
    if t >= t1 or t1 <= t0:
        return float(x1), float(y1), bool(on and t0 <= t < t1)
    if t < t0:                      # the instruction's fetch: the beam waits where it was, blanked
        return float(x0), float(y0), False
    if len(motion) > 7:
        dx, dy, lit = path_at(motion[7], t - t0)
        return float(x0 + dx), float(y0 + dy), bool(on and lit)
    f = (t - t0) / (t1 - t0)
    return x0 + (x1 - x0) * f, y0 + (y1 - y0) * f, bool(on)


class RandomScanProcessor(ScalarExecutor, BulkExecutor, FrameReplay, LightPen, BeamOutput):
    """The display processor of a random-scan (calligraphic) display.

    ``crt`` is any tube with the ``devices.crt.CRT`` interface
    (``advance_to``, ``deposit``, ``width``, ``height``), or None with a ``sink``.
    ``sink``: a ``VectorSink`` handed the beam's vectors whole instead of beam samples
    (a storage tube's board passes a ``StorageTubeWriter``; a raster's its scan converter).
    ``colour_entries``: the size of the colour table SET_COLOUR indexes (a raster
    workstation's); a larger index is a COLOUR_INDEX fault.  None: any 10-bit index.
    """

    MAX_TRACE = 250_000          # instructions recorded per frame at most
    BULK_MIN_INSTRUCTIONS = 8    # shorter straight runs are executed one instruction at a time
    MAX_CACHED_SAMPLES = 4_000_000   # beam samples of executed runs kept for re-use (~120 MB)

    def __init__(self, memory: DisplayMemory, crt, timing: VectorTiming = VectorTiming(),
                 start_addr: int = 0, chargen=None, replay_frames: bool = True,
                 colour_order: str = DISPLAY_FILE_ORDER, single_pass: bool = False,
                 bulk_execution: bool = True, pen_aperture_units: float = 6.0, pen_resolve_ns: int = 1000,
                 sink: VectorSink | None = None, colour_entries: int | None = None):
        if colour_order not in (DISPLAY_FILE_ORDER, SORTED_BY_COLOUR):
            raise ValueError(f"colour_order must be {DISPLAY_FILE_ORDER!r} or {SORTED_BY_COLOUR!r}")
        self.colour_order = colour_order
        # bulk_execution: straight-line runs (segment bodies) are executed with numpy, all of a
        # run's instructions at once; False: always one at a time (the reference executor)
        self.bulk_execution = bulk_execution
        self._runs: dict = {}       # decoded straight-line runs by start address
        self._cached_samples = 0
        self._no_run = (-1, set())
        self._last_run = None
        self._len_gen = -1
        self._len_list: list[int] = []
        # single_pass: END_FRAME stops the processor (a storage tube's controller draws the
        # display file once and waits for ``restart``) instead of waiting for the refresh sync
        self.single_pass = single_pass
        self.sink = sink
        self.vector_sink = sink is not None
        self._colour_entries = None
        self._bulk_imm_max = _BULK_IMM_MAX      # largest immediate of each straight-line opcode
        self.colour_entries = colour_entries
        self.words_fetched = 0      # display-file words fetched by the instructions executed
        self.colour_switches = 0    # beam-voltage changes (each costs timing.colour_settle_cycles)
        self.memory = memory
        self.replay_frames = replay_frames and not single_pass   # False: execute every frame
        self.crt = crt
        self.timing = timing
        self.start_addr = start_addr
        if chargen is None:
            from devices import chargen as _chargen
            chargen = _chargen
        self.chargen = chargen
        self._sx = crt.width / TUBE_UNITS if crt is not None else 1.0
        self._sy = crt.height / TUBE_UNITS if crt is not None else 1.0
        self.time_ns = 0            # the machine has been run up to here
        self.busy_until_ns = 0      # end of the last instruction executed (>= time_ns, or a sync wait)
        self.cycles = 0             # DP cycles spent executing instructions (not waiting)
        self.frames = 0             # END_FRAMEs executed
        self.instructions = 0
        self.last_frame_ns = None   # duration of the last complete frame (entry to sync)
        self._init_pen(pen_aperture_units, pen_resolve_ns)
        self.reset()


    @property
    def colour_entries(self) -> int | None:
        """Entries of the colour table SET_COLOUR indexes (None: any index the immediate holds)."""
        return self._colour_entries

    @colour_entries.setter
    def colour_entries(self, entries: int | None) -> None:
        if entries == self._colour_entries:
            return
        self._colour_entries = None if entries is None else int(entries)
        imm_max = _BULK_IMM_MAX.copy()
        if entries is not None:
            imm_max[OPCODE["SET_COLOUR"]] = min(int(entries) - 1, int(imm_max[OPCODE["SET_COLOUR"]]))
        self._bulk_imm_max = imm_max
        self._len_gen = -1          # the bulk length table follows
        self._runs.clear()
        self._no_run = (-1, set())
        self._last_run = None

    # ------------------------------------------------------------------ state
    def reset(self) -> None:
        self.pc = self.start_addr
        self.beam_x = 0
        self.beam_y = 0
        self.intensity = 7
        self.linestyle = 0
        self.blink = 0
        self.name = 0
        self.charsize = 0
        self.colour = 0
        self.voltage = 0            # colour the beam voltage is set for (beam-penetration tubes)
        self.pass_colour = 0        # sorted order: the colour this pass of the frame draws
        self.colours_seen = 0       # sorted order: bit mask of colours met this frame
        self.colours_done = 0       # sorted order: bit mask of colours already drawn this frame
        self.displaced = False      # sorted order: the beam is not where the display file thinks
        self.phys_x = 0             # ... it is here instead
        self.phys_y = 0
        self.pen_down = False       # the last beam motion was a vector: the next one joins it
        self.transform = IDENTITY
        self.stack: tuple[int, ...] = ()
        self.halted = False
        self.fault = Fault.NONE
        self.waiting_sync = False
        self._frame_start_ns = self.busy_until_ns
        self._traces: dict = {}
        self._trace: _FrameTrace | None = None      # being recorded
        self._replay: _FrameTrace | None = None     # being replayed
        self._replay_t0 = 0
        self._pending: list = []    # beam not yet deposited, in time order: sample chunks, rows to sample
        self._pending_samples = 0   # samples in _pending (bounded: sampling.SAMPLE_BATCH)
        self._words_gen = -1
        self._words: list[int] = []
        self._last_motion = None    # the last instruction's motion record, for beam_at (``motion_at``)
        self._segbuf: list = []     # beam-on motions not yet turned into samples (tuples) ...
        self._segchunks: list = []  # ... and, before those, arrays of them from bulk runs
        self._segrows = 0           # rows in _segchunks
        self._pending_vectors = None    # vector-sink tubes: finished motions not yet written
        self._trace_chunks: list = []
        self._start_trace()

    def state(self) -> tuple:
        return tuple(getattr(self, f) for f in STATE_FIELDS)

    def _set_state(self, state: tuple) -> None:
        for f, v in zip(STATE_FIELDS, state):
            setattr(self, f, v)

    @property
    def fault_name(self) -> str:
        return Fault.NAMES[self.fault]

    @property
    def running(self) -> bool:
        return not self.halted


    # --------------------------------------------------------------- running
    def run_until(self, t_ns: int) -> None:
        """Run the display processor and the beam up to simulated time ``t_ns``."""
        t_ns = int(t_ns)
        if t_ns < self.time_ns:
            raise ValueError("simulated time cannot go backwards")
        while not self.halted:
            if self._replay is not None:
                if self._replay.generation != self.memory.generation:
                    self._leave_replay()
                    continue
                if self.busy_until_ns >= t_ns:
                    break
                self._replay_until(t_ns)
            elif self.waiting_sync:
                if self._next_sync(self.busy_until_ns) > t_ns:
                    break
                self._sync()
            elif self.busy_until_ns >= t_ns:
                break
            else:
                self._execute(t_ns)
        self.time_ns = t_ns
        if self._segbuf or self._segchunks:
            self._flush_segments(relative_to=None)
        self._deposit_until(t_ns)

    def step(self) -> int:
        """Execute exactly one instruction; return its cycle count.

        Time advances to the end of that instruction (after a pending END_FRAME
        sync wait, the wait comes first).
        """
        if self.halted:
            return 0
        if self.busy_until_ns > self.time_ns:
            self.run_until(self.busy_until_ns)
        if self._replay is not None:
            self._leave_replay()
        if self.waiting_sync:
            self._sync()
        before = self.cycles
        self._execute_one()
        self.run_until(self.busy_until_ns)
        return self.cycles - before

    def run_to_sync(self, limit_ns: int | None = None) -> bool:
        """Run until the processor waits at END_FRAME for the refresh sync (or halts).

        Gives up at ``limit_ns`` (default: two refresh periods from now), for a
        display file that never reaches END_FRAME.  Returns whether it is waiting.
        """
        if limit_ns is None:
            limit_ns = max(self.busy_until_ns, self.time_ns) + 2 * self.timing.refresh_period_ns
        while not self.waiting_sync and not self.halted and self.busy_until_ns < limit_ns:
            if self._replay is not None:
                if self._replay.generation != self.memory.generation:
                    self._leave_replay()
                    continue
                end_abs = self._replay_t0 + self._replay.cycles * self.timing.cycle_ns
                self.run_until(max(end_abs, self.time_ns))
                continue
            self._execute(limit_ns)
        self.run_until(max(self.time_ns, min(self.busy_until_ns, limit_ns)))
        return self.waiting_sync

    def run_pass(self, max_instructions: int | None = None) -> bool:
        """Single-pass controllers: execute until the processor stops (END_FRAME, HALT or a
        fault), at most about ``max_instructions`` more instructions (a bulk run is finished
        whole), then hand the beam's work to the tube or sink.  Time advances to the end of
        the last instruction.  Returns whether the processor stopped (False: still running,
        e.g. a display file that loops without END_FRAME)."""
        far = 1 << 62
        budget = None if max_instructions is None else self.instructions + int(max_instructions)
        if self._replay is not None:
            self._leave_replay()
        while not self.halted and not self.waiting_sync:
            if budget is not None and self.instructions >= budget:
                break
            self._execute(far)
        self.run_until(max(self.time_ns, self.busy_until_ns))
        return self.halted or self.waiting_sync

    # ------------------------------------------------------------ beam view
    def beam_at(self, t_ns: int | None = None) -> tuple[float, float, bool]:
        """Beam position (screen units) and whether it is on, at time ``t_ns`` (default: now).

        Within the last instruction that moved the beam (``motion_at``): on a vector's line,
        on a curve's path (the generator's steps), blanked in its fetch cycles, at its end after."""
        t = self.time_ns if t_ns is None else int(t_ns)
        m = self._last_motion
        if m is None:
            return float(self.beam_x), float(self.beam_y), False
        return motion_at(m, t)

    @property
    def refresh_hz(self) -> float | None:
        """Refresh rate achieved by the last complete frame (sync to sync)."""
        if not self.last_frame_ns:
            return None
        return 1e9 / self.last_frame_ns

    # ----------------------------------------------------------- internals
    def _fetch_words(self) -> list[int]:
        if self._words_gen != self.memory.generation:
            self._words = self.memory.words.tolist()
            self._words_gen = self.memory.generation
        return self._words

    def _next_sync(self, t: int) -> int:
        p = self.timing.refresh_period_ns
        return -(-t // p) * p

    def _sync(self) -> None:
        """The END_FRAME wait is over at the next sync: a new frame begins."""
        # hand the finished frame's beam to the tube before starting the next one
        if self._segbuf or self._segchunks:
            self._flush_segments(relative_to=None)
        if self._pending:
            self._deposit_until(max(self.busy_until_ns, self.crt.time_ns))
        t = self._next_sync(self.busy_until_ns)
        self.last_frame_ns = t - self._frame_start_ns
        self.busy_until_ns = t
        self._frame_start_ns = t
        self.waiting_sync = False
        self._last_motion = None
        self._start_trace()


    def restart(self, pc: int, stack: tuple = (), **registers) -> None:
        """Start the stopped processor at ``pc`` (single-pass controllers), with ``registers``
        (e.g. ``name``, ``blink``, ``transform``) set first.  Time goes on from where it is."""
        self.pen_down = False       # the beam was blanked while the processor stood
        for name, value in registers.items():
            if name not in STATE_FIELDS:
                raise ValueError(f"no register {name!r}")
            setattr(self, name, value)
        self.pc = int(pc)
        self.stack = tuple(stack)
        self.halted = False
        self.fault = Fault.NONE
        self.waiting_sync = False
        self.busy_until_ns = max(self.busy_until_ns, self.time_ns)
        self._frame_start_ns = self.busy_until_ns
        self._start_trace()
