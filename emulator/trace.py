"""Waveform traces: a Value Change Dump (IEEE 1364 VCD) of the display hardware's signals.

``write_trace(machine, "out.vcd", from_ns, to_ns)`` (or ``machine.trace(...)``,
or ``afterglow trace prog.asm -o out.vcd``) runs the machine on from where it is
and writes what a logic analyser clipped to the board would have recorded
between ``from_ns`` and ``to_ns`` of simulated time, with the timescale 1 ns, so
every timestamp is the simulated nanosecond itself.  Open the file in GTKWave
(or any VCD viewer); show ``beam_x``/``beam_y`` as analog to see the deflection
ramps.  The writer is the ``pyvcd`` package; ``read_vcd`` reads a trace back.

Display-processor boards (random-scan, beam-penetration), scope
``afterglow.<device>.display_processor``:

================  =======  =================================================================
signal            width    changes
================  =======  =================================================================
``pc``            16       at the first fetch cycle of each instruction: its address
``opcode``        6        with ``pc``: bits 15..10 of the instruction word
``mnemonic``      string   with ``pc``: ``LINE_REL`` ...
``instructions``  integer  with ``pc``: instructions begun since the processor was built
``beam_x``,       real     the deflection, screen units, once per display-processor cycle
``beam_y``                 while the beam moves (``beam_at`` at each cycle boundary)
``beam_on``       1        1 while the beam is unblanked: a vector, a TEXT instruction, a
                           POINT's dwell
``intensity``     3        registers, at the end of the instruction that loads them
``colour``        10
``name``          16
``blink``         1
``stack_depth``   4        return addresses on the stack, after CALL / RETURN
``waiting_sync``  1        1 from the end of END_FRAME to the refresh sync that ends the wait
``refresh_sync``  1        one-cycle pulse at every tick of the refresh (line) clock
``pen_hit``       1        one-cycle pulse at the instant the light pen latches
``fault``         8        the fault register (``devices.random_scan.Fault``)
================  =======  =================================================================

Raster boards (raster, shadow-mask), scope ``afterglow.<device>.scan_out``:
``line`` (scan line of the field, changing at its first pixel clock), ``visible``
(the pixel-clock enable: 1 while visible pixels are scanned), ``hsync``,
``vsync``, ``frame`` (fields begun), ``buffer_swap`` (a one-pixel-clock pulse at
the start of vertical blanking when the frame buffers were swapped) and
``displayed_buffer``.

How it is measured: the display processor is stepped one instruction at a time
(``RandomScanProcessor.step``, the reference executor) through the window, so
the trace is the very instruction sequence and timing that ``step()`` gives;
whole frames before ``from_ns`` are run at full speed.  The raster's signals
follow from its ``RasterTiming``; the machine is run to each vertical blank to
see whether the buffers swapped.

A storage tube (dvst) is not traced: its controller starts and stops the display
processor by itself, between steps this module cannot see.  TEXT is traced as one
beam-on ramp from where it starts to where it leaves the beam (as ``beam_at``
reports it), not stroke by stroke.  A curve (ARC, BEZIER) is traced along the curve
generator's steps (``beam_x``/``beam_y`` where ``beam_at`` puts the beam on them at each
cycle boundary), ``beam_on`` 1 in the steps its line style lights and 0 in its gaps.
"""
from __future__ import annotations

import heapq
import itertools
import math
from pathlib import Path

import numpy as np

from devices.isa import DISPLAY_ISA
from devices.random_scan.processor import motion_at
from devices.raster_scan import beam_at_cycle

TIMESCALE = "1 ns"

_DP_SIGNALS = (            # name, VCD type, size
    ("pc", "wire", 16), ("opcode", "wire", 6), ("mnemonic", "string", None),
    ("instructions", "integer", 32), ("beam_x", "real", None), ("beam_y", "real", None),
    ("beam_on", "wire", 1), ("intensity", "wire", 3), ("colour", "wire", 10), ("name", "wire", 16),
    ("blink", "wire", 1), ("stack_depth", "wire", 4), ("waiting_sync", "wire", 1),
    ("refresh_sync", "wire", 1), ("pen_hit", "wire", 1), ("fault", "wire", 8),
)
_RASTER_SIGNALS = (
    ("line", "wire", 11), ("visible", "wire", 1), ("hsync", "wire", 1), ("vsync", "wire", 1),
    ("frame", "integer", 32), ("buffer_swap", "wire", 1), ("displayed_buffer", "wire", 1),
)


class _Dump:
    """Value changes in time order into a ``pyvcd`` writer, for the window [from_ns, to_ns].

    Changes may be offered slightly out of order (a pulse's end, a sync tick): they are
    held in a heap and written once nothing earlier can come (``release(t)``: nothing
    before ``t`` will be offered any more).  Changes before ``from_ns`` only set the
    values the dump starts with."""

    def __init__(self, path, scope: tuple[str, ...], signals, from_ns: int, to_ns: int, initial: dict):
        self.path = Path(path)
        self.scope = scope
        self.signals = signals
        self.from_ns = int(from_ns)
        self.to_ns = int(to_ns)
        self.state = dict(initial)
        self._heap: list = []
        self._seq = itertools.count()
        self._writer = None
        self._vars: dict = {}
        self._file = None

    def at(self, t: int, name: str, value) -> None:
        heapq.heappush(self._heap, (int(t), next(self._seq), name, value))

    def release(self, t: int) -> None:
        """Write every change before ``t``."""
        heap = self._heap
        while heap and heap[0][0] < t:
            when, _, name, value = heapq.heappop(heap)
            self._emit(when, name, value)

    def _emit(self, t: int, name: str, value) -> None:
        if t > self.to_ns:
            return
        if t < self.from_ns:
            self.state[name] = value
            return
        if self._writer is None:
            self._open()
        self._writer.change(self._vars[name], t, value)

    def _open(self) -> None:
        from vcd import VCDWriter

        self._file = open(self.path, "w")
        self._writer = VCDWriter(self._file, timescale=TIMESCALE, init_timestamp=self.from_ns,
                                 date="simulated time (no wall clock)", version="afterglow trace")
        for name, kind, size in self.signals:
            kw = {} if size is None else {"size": size}
            init = self.state.get(name)
            self._vars[name] = self._writer.register_var(".".join(self.scope), name, kind, init=init, **kw)

    def close(self) -> Path:
        self.release(self.to_ns + 1)
        if self._writer is None:
            self._open()
        self._writer.close(self.to_ns)
        self._file.close()
        return self.path


def write_trace(machine, path, from_ns: int, to_ns: int) -> Path:
    """Run ``machine`` on to ``to_ns`` and write a VCD of its display hardware from ``from_ns``.

    ``from_ns`` may not lie before the machine's present time (simulated time does not
    run backwards); the machine ends at ``to_ns`` (or at the end of the last instruction
    begun by then).  Returns the path written."""
    from_ns, to_ns = int(from_ns), int(to_ns)
    if to_ns < from_ns:
        raise ValueError(f"--to-ns {to_ns} is before --from-ns {from_ns}")
    if from_ns < machine.time_ns:
        raise ValueError(f"the machine is at {machine.time_ns} ns already: a trace cannot start at {from_ns} ns")
    scope_device = machine.device.replace("-", "_")
    if machine.raster:
        return _trace_raster(machine, path, from_ns, to_ns, ("afterglow", scope_device, "scan_out"))
    if machine.processor.single_pass:
        raise ValueError(f"a {machine.device} board's controller starts and stops its display processor "
                         "by itself: it cannot be traced (a refresh display or a raster can)")
    return _trace_processor(machine, path, from_ns, to_ns, ("afterglow", scope_device, "display_processor"))


# ----------------------------------------------------------------- display processor
def _registers(p) -> dict:
    return {"intensity": int(p.intensity), "colour": int(p.colour), "name": int(p.name),
            "blink": int(p.blink), "stack_depth": len(p.stack), "fault": int(p.fault)}


def _trace_processor(machine, path, from_ns: int, to_ns: int, scope) -> Path:
    p = machine.processor
    tm = p.timing
    cyc = tm.cycle_ns
    period = tm.refresh_period_ns
    # whole refresh periods before the window at full speed: the last sync at or before from_ns
    last_sync = (from_ns // period) * period
    if last_sync > machine.time_ns:
        machine.run_until(last_sync)
    bx, by, on = p.beam_at()
    initial = {"beam_x": float(bx), "beam_y": float(by), "beam_on": int(on), "refresh_sync": 0,
               "pen_hit": 0, "waiting_sync": int(p.waiting_sync), "instructions": int(p.instructions),
               **_registers(p)}
    dump = _Dump(path, scope, _DP_SIGNALS, from_ns, to_ns, initial)
    # the refresh (line) clock ticks, one-cycle pulses
    k = -(-machine.time_ns // period)
    while k * period <= to_ns:
        dump.at(k * period, "refresh_sync", 1)
        dump.at(k * period + cyc, "refresh_sync", 0)
        k += 1
    words = machine.memory.words
    motion = p._last_motion              # the record ``beam_at`` interpolates (t0, t1, x0, y0, x1, y1, on)
    hits = p.pen_hits
    dwell_ns = tm.point_dwell_cycles * cyc
    point = DISPLAY_ISA["POINT"].code
    while not p.halted:
        start = -(-p.busy_until_ns // period) * period if p.waiting_sync else max(p.busy_until_ns, p.time_ns)
        if start > to_ns:
            break
        dump.release(start)
        pc = int(p.pc)
        word = int(words[pc]) if 0 <= pc < words.size else 0
        op = word >> 10
        dump.at(start, "waiting_sync", 0)
        dump.at(start, "pc", pc)
        dump.at(start, "opcode", op)
        dump.at(start, "mnemonic", DISPLAY_ISA.opcodes[op].mnemonic if DISPLAY_ISA.opcodes[op] else "ILLEGAL")
        before = motion
        cycles = p.step()
        end = start + cycles * cyc
        dump.at(start, "instructions", int(p.instructions))
        motion = p._last_motion
        if motion is not None and motion is not before:
            _beam_path(dump, motion, cyc)
            t0, t1, lit = motion[0], motion[1], motion[6]
            if lit and len(motion) > 7:             # a curve: lit in the steps its line style lights
                for a, b in _lit_spans(motion[7]):
                    dump.at(t0 + a, "beam_on", 1)
                    dump.at(t0 + b, "beam_on", 0)
            elif lit:
                dump.at(t0, "beam_on", 1)
                dump.at(t1, "beam_on", 0)
            elif op == point:
                dump.at(end - dwell_ns, "beam_on", 1)
                dump.at(end, "beam_on", 0)
        for name, value in _registers(p).items():
            dump.at(end, name, value)
        if p.waiting_sync:
            dump.at(end, "waiting_sync", 1)
        if p.pen_hits != hits:
            hits = p.pen_hits
            t_hit = int(p.pen_hit[0])
            dump.at(t_hit, "pen_hit", 1)
            dump.at(t_hit + cyc, "pen_hit", 0)
    if machine.time_ns < to_ns:
        machine.run_until(to_ns)
    return dump.close()


def _beam_path(dump: _Dump, motion, cycle_ns: int) -> None:
    """The deflection once per cycle of a motion, as ``beam_at`` gives it at each cycle boundary
    (``motion_at``: on a vector's line, on a curve's generator steps), and at its end."""
    t0, t1 = motion[0], motion[1]
    n = max(0, math.ceil((t1 - t0) / cycle_ns))
    for i in range(n + 1):
        t = min(t0 + i * cycle_ns, t1)
        x, y, _ = motion_at(motion, t)
        dump.at(t, "beam_x", float(x))
        dump.at(t, "beam_y", float(y))


def _lit_spans(path) -> list[tuple[int, int]]:
    """A curve's lit stretches, (start, end) ns from the beam motion's start: runs of lit steps."""
    lit = np.concatenate(([False], path.lit, [False])).astype(np.int8)
    edge = np.flatnonzero(np.diff(lit))
    t = path.t
    return list(zip(t[edge[0::2]].tolist(), t[edge[1::2]].tolist()))


# ----------------------------------------------------------------- raster scan-out
def _trace_raster(machine, path, from_ns: int, to_ns: int, scope) -> Path:
    scan = machine.processor
    fb = machine.framebuffer
    tm = scan.timing
    ht = tm.h_total
    vs0 = tm.v_active_field + tm.v_front_porch
    first = max(0, tm.cycle_at(from_ns))
    line0 = first // ht                      # absolute line (of all fields) holding from_ns
    start_field = line0 // tm.v_total
    b = beam_at_cycle(tm, first)
    initial = {"buffer_swap": 0, "displayed_buffer": int(fb.displayed), "frame": int(start_field),
               "line": b.line, "visible": int(b.visible), "hsync": int(b.h_sync), "vsync": int(b.v_sync)}
    dump = _Dump(path, scope, _RASTER_SIGNALS, from_ns, to_ns, initial)
    swaps = fb.swaps
    absolute_line = line0
    while True:
        c = absolute_line * ht
        t = tm.time_of_cycle(c)
        if t > to_ns:
            break
        dump.release(t)
        field, line = divmod(absolute_line, tm.v_total)
        dump.at(t, "line", line)
        if line == 0:
            dump.at(t, "frame", field)
        dump.at(t, "visible", int(line < tm.v_active_field))
        if line < tm.v_active_field:
            dump.at(tm.time_of_cycle(c + tm.h_active), "visible", 0)
        hs = c + tm.h_active + tm.h_front_porch
        dump.at(tm.time_of_cycle(hs), "hsync", 1)
        dump.at(tm.time_of_cycle(hs + tm.h_sync), "hsync", 0)
        if line == vs0:
            dump.at(t, "vsync", 1)
        elif line == vs0 + tm.v_sync:
            dump.at(t, "vsync", 0)
        if line == tm.v_active_field:
            # the start of vertical blanking: the scan-out swaps a pending buffer here
            if machine.time_ns < t:
                machine.run_until(t)
            if fb.swaps != swaps:
                swaps = fb.swaps
                dump.at(t, "buffer_swap", 1)
                dump.at(tm.time_of_cycle(c + 1), "buffer_swap", 0)
                dump.at(t, "displayed_buffer", int(fb.displayed))
        absolute_line += 1
    if machine.time_ns < to_ns:
        machine.run_until(to_ns)
    return dump.close()


# ----------------------------------------------------------------- reading
def read_vcd(path) -> dict[str, list[tuple[int, object]]]:
    """Every signal of a VCD file (by its name, without the scope) as ``[(t, value), ...]`` in time
    order, the first entry its value at the start of the dump; read with ``pyvcd``'s tokenizer.

    Vectors read as ``int`` (or a str holding ``x``/``z``), reals as ``float``, strings as ``str``."""
    from vcd.reader import TokenKind, tokenize

    names: dict[str, list[str]] = {}
    out: dict[str, list] = {}
    t = 0
    with open(path, "rb") as f:
        for tok in tokenize(f):
            kind = tok.kind
            if kind is TokenKind.VAR:
                names.setdefault(tok.data.id_code, []).append(tok.data.reference)
                out[tok.data.reference] = []
            elif kind is TokenKind.CHANGE_TIME:
                t = tok.data
            elif kind in (TokenKind.CHANGE_SCALAR, TokenKind.CHANGE_VECTOR, TokenKind.CHANGE_REAL,
                          TokenKind.CHANGE_STRING):
                value = tok.data.value
                if kind is TokenKind.CHANGE_SCALAR:
                    value = int(value) if value in ("0", "1") else value
                for name in names.get(tok.data.id_code, ()):
                    out[name].append((t, value))
    return out
