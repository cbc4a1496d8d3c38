"""The scalar executor: one display-file instruction at a time, a handler registered per opcode.

This is the reference executor (``step``, control flow, faults, the sorted colour
order); the bulk executor (``devices.random_scan.bulk``) must agree with it to the bit.

Dispatch is built from the one opcode table, ``devices.isa.DISPLAY_ISA`` (py65's way):
each handler is registered with ``@_handles("MNEMONIC", ...)`` and ``_DECODE`` -- one
entry per opcode: handler, largest legal immediate, fixed length -- is checked against
the table when the module is imported (every opcode has exactly one handler).

Before a handler runs, the executor decodes centrally, as the table says: an opcode
the table does not define, or an immediate above the opcode's ``imm_max`` (0 for an
opcode without an immediate), is ILLEGAL_INSTRUCTION (1 cycle, PC unchanged); operand
words past the end of display memory are an ADDRESS fault (1 cycle).  A handler then
returns ``(cycles, next_pc, beam_on_motions, beam_motion, sync)`` or raises
``_ProcessorFault``.

Timing model (every number is a ``VectorTiming`` field; all in DP clock cycles):

* each word fetched costs one memory cycle;
* a vector or move of Euclidean length ``L`` screen units costs
  ``ceil(L / slew_units_per_cycle)`` cycles of beam motion;
* a move (beam off) adds ``settle_cycles`` for the deflection amplifiers to settle;
* a POINT adds ``point_dwell_cycles`` with the beam on;
* TEXT costs ``char_overhead_cycles`` per character plus the motion of its strokes
  (pen-up moves inside a character slew, but need no settling);
* while a segment transformation is not the identity, every transformed
  coordinate pair costs ``transform_cycles`` more (the matrix multiplier);
* END_FRAME waits for the next refresh sync (``refresh_period_ns``).
"""
from __future__ import annotations

import math

import numpy as np

from devices.isa import DISPLAY_ISA
from devices.random_scan.curve_generator import curve_motion
from devices.random_scan.sampling import KIND_DOT, KIND_JOINED, KIND_STROKE, KIND_VECTOR
from devices.random_scan.timing import (DISPLAY_FILE_ORDER, FIXED_ONE, IDENTITY, SORTED_BY_COLOUR, STATE_FIELDS,
                                        Fault)


class _ProcessorFault(Exception):
    """Raised by a handler: the fault register's new value and the cycles spent."""

    def __init__(self, code: int, cycles: int):
        self.code = code
        self.cycles = cycles


_DISPATCH = DISPLAY_ISA.dispatch()
_handles = _DISPATCH.handles


def _signed(v: int) -> int:
    return v - 0x10000 if v & 0x8000 else v


# Each handler: (processor, pc, immediate, words, start_ns) -> (cycles, next pc, segs, motion, sync).
# segs: beam-on motions (x0, y0, x1, y1, t0, t1, kind); motion: (t0, t1, x0, y0, x1, y1, on) for beam_at
# (a curve's with its CurvePath as an 8th element: see processor.motion_at).

@_handles("NOP")
def _nop(p, pc, imm, words, start):
    return 1, pc + 1, None, None, False


@_handles("HALT")
def _halt(p, pc, imm, words, start):
    p.halted = True
    return 1, pc + 1, None, None, False


@_handles("END_FRAME")
def _end_frame(p, pc, imm, words, start):
    if p.colour_order == SORTED_BY_COLOUR and p._next_colour_pass():
        return 1 + p.timing.colour_settle_cycles, p.pc, None, None, False
    p.colours_seen = p.colours_done = 0
    if p.single_pass:
        p.halted = True             # idle until the controller restarts it
        p.frames += 1
        return 1, pc + 1, None, None, False
    return 1, pc + 1, None, None, True


_MOVE, _LINE, _POINT = 0, 1, 2


def _beam_to(p, pc, start, x1, y1, what):
    """MOVE / LINE / POINT to (x1, y1) (already transformed): the beam's motion and its cost."""
    tm = p.timing
    cyc = 3
    if p.transform != IDENTITY:
        cyc += tm.transform_cycles
    x0, y0 = p.beam_x, p.beam_y
    if p._deferred(what == _MOVE):
        p.beam_x, p.beam_y = x1, y1
        p.pen_down = False
        return cyc, pc + 3, None, None, False
    if what == _POINT and p.displaced:
        x0, y0 = p.phys_x, p.phys_y      # go straight from the real beam to the dot
        p.displaced = False
    else:
        cyc = p._catch_up(start, cyc)
    move = tm.motion_cycles(math.hypot(x1 - x0, y1 - y0))
    t0 = start + cyc * tm.cycle_ns
    if what == _LINE:
        cyc += move
        t1 = start + cyc * tm.cycle_ns
        segs = [(x0, y0, x1, y1, t0, t1, KIND_JOINED if p.pen_down else KIND_VECTOR)]
        motion = (t0, t1, x0, y0, x1, y1, True)
        p.pen_down = True
    else:
        cyc += move + tm.settle_cycles
        segs = None
        motion = (t0, t0 + move * tm.cycle_ns, x0, y0, x1, y1, False)
        if what == _POINT:
            tp = start + cyc * tm.cycle_ns
            cyc += tm.point_dwell_cycles
            segs = [(x1, y1, x1, y1, tp, start + cyc * tm.cycle_ns, KIND_DOT)]
            motion = (t0, start + cyc * tm.cycle_ns, x0, y0, x1, y1, False)
        p.pen_down = False
    p.beam_x, p.beam_y = x1, y1
    return cyc, pc + 3, segs, motion, False


def _absolute(what):
    def handler(p, pc, imm, words, start):
        x, y = _signed(words[pc + 1]), _signed(words[pc + 2])
        if p.transform != IDENTITY:
            x, y = p._xf(x, y)
        return _beam_to(p, pc, start, x, y, what)
    return handler


def _relative(what):
    def handler(p, pc, imm, words, start):
        dx, dy = _signed(words[pc + 1]), _signed(words[pc + 2])
        if p.transform != IDENTITY:
            dx, dy = p._xf_rel(dx, dy)
        return _beam_to(p, pc, start, p.beam_x + dx, p.beam_y + dy, what)
    return handler


_handles("MOVE_ABS")(_absolute(_MOVE))
_handles("LINE_ABS")(_absolute(_LINE))
_handles("POINT")(_absolute(_POINT))
_handles("MOVE_REL")(_relative(_MOVE))
_handles("LINE_REL")(_relative(_LINE))


@_handles("TEXT")
def _text(p, pc, imm, words, start):
    nwords = (imm + 1) // 2
    raw = bytearray()
    for i in range(1, nwords + 1):
        raw += words[pc + i].to_bytes(2, "big")
    text = bytes(raw[:imm])
    if any(ch < 0x20 or ch > 0x7E for ch in text):
        raise _ProcessorFault(Fault.ILLEGAL_INSTRUCTION, 1)     # the generator has no such character
    nxt = pc + 1 + nwords
    cyc = 1 + nwords
    p.pen_down = False
    if p._deferred(False):
        dx, dy = p._text_advance(len(text))
        p.beam_x, p.beam_y = int(round(p.beam_x + dx)), int(round(p.beam_y + dy))
        return cyc, nxt, None, None, False
    cyc = p._catch_up(start, cyc)
    segs, cyc, motion = p._text(text.decode("ascii"), start, cyc)
    return cyc, nxt, segs, motion, False


def _curve(length):
    def handler(p, pc, imm, words, start):
        ops = tuple(_signed(words[pc + i]) for i in range(1, length))
        c = curve_motion(p.timing, words[pc] >> 10, imm, ops, p.transform, p.linestyle, p.pen_down)
        x0, y0 = p.beam_x, p.beam_y
        x1, y1 = x0 + c.dx, y0 + c.dy
        if p._deferred(False):
            p.beam_x, p.beam_y = x1, y1
            p.pen_down = False
            return c.fetch_cycles, pc + length, None, None, False
        lead = p._catch_up(start, 0)            # cycles before the curve's own (sorted order)
        t = start + lead * p.timing.cycle_ns
        if len(c.rows):
            rows = np.empty((len(c.rows), 13), dtype=np.float64)
            rows[:, 0:4] = c.rows[:, 0:4] + (x0, y0, x0, y0)
            rows[:, 4:6] = c.rows[:, 4:6] + t
            rows[:, 6] = c.rows[:, 6]
            rows[:, 7:13] = (p.intensity, 0, p.blink, p.colour, p.name, pc)   # dashes already cut
            p._push_segments(rows)
        p.beam_x, p.beam_y = x1, y1
        p.pen_down = True
        tm = p.timing
        motion = (t + c.fetch_cycles * tm.cycle_ns, t + c.cycles * tm.cycle_ns, x0, y0, x1, y1, True)
        if c.path is not None:
            motion += (c.path,)                 # beam_at follows the curve, not its chord
        return lead + c.cycles, pc + length, None, motion, False
    return handler


_handles("ARC")(_curve(DISPLAY_ISA["ARC"].length(0)))
_handles("BEZIER")(_curve(DISPLAY_ISA["BEZIER"].length(0)))


def _register(name):
    def handler(p, pc, imm, words, start):
        setattr(p, name, imm)
        return 1, pc + 1, None, None, False
    return handler


_handles("SET_INTENSITY")(_register("intensity"))
_handles("SET_LINESTYLE")(_register("linestyle"))
_handles("SET_BLINK")(_register("blink"))
_handles("SET_CHARSIZE")(_register("charsize"))


@_handles("SET_COLOUR")
def _set_colour(p, pc, imm, words, start):
    if p.colour_entries is not None and imm >= p.colour_entries:
        raise _ProcessorFault(Fault.COLOUR_INDEX, 1)
    p.colour = imm
    cyc = 1
    if p.colour_order == DISPLAY_FILE_ORDER and imm != p.voltage:
        # switch the beam voltage now and wait for it to settle
        p.voltage = imm
        p.colour_switches += 1
        cyc += p.timing.colour_settle_cycles
    return cyc, pc + 1, None, None, False


@_handles("JUMP")
def _jump(p, pc, imm, words, start):
    return 2, words[pc + 1], None, None, False


@_handles("CALL")
def _call(p, pc, imm, words, start):
    if len(p.stack) >= p.timing.stack_depth:
        raise _ProcessorFault(Fault.STACK_OVERFLOW, 3)
    p.stack = p.stack + (pc + 2,)
    return 3, words[pc + 1], None, None, False


@_handles("RETURN")
def _return(p, pc, imm, words, start):
    if not p.stack:
        raise _ProcessorFault(Fault.STACK_UNDERFLOW, 2)
    nxt = p.stack[-1]
    p.stack = p.stack[:-1]
    return 2, nxt, None, None, False


@_handles("SET_NAME")
def _set_name(p, pc, imm, words, start):
    p.name = words[pc + 1]
    return 2, pc + 2, None, None, False


@_handles("SET_TRANSFORM")
def _set_transform(p, pc, imm, words, start):
    p.transform = tuple(_signed(words[pc + i]) for i in range(1, 7))
    return 7, pc + 7, None, None, False


# one entry per opcode: (handler, largest legal immediate, length in words or 0 if variable)
_DECODE = [None if fn is None else (fn, DISPLAY_ISA.opcodes[code].imm_max,
                                    0 if DISPLAY_ISA.opcodes[code].variable else DISPLAY_ISA.opcodes[code].length(0))
           for code, fn in enumerate(_DISPATCH.table())]
HANDLERS = {DISPLAY_ISA.opcodes[code].mnemonic: fn for code, fn in _DISPATCH.handlers.items()}


class ScalarExecutor:
    """One instruction at a time (mixed into ``RandomScanProcessor``)."""

    def _execute_one(self) -> None:
        words = self._fetch_words()
        size = len(words)
        pc = self.pc
        start = self.busy_until_ns
        if not 0 <= pc < size:
            self._fault(Fault.ADDRESS)
            return self._end_instruction(start, 0, pc, None, None, False)
        w = words[pc]
        imm = w & 0x3FF
        entry = _DECODE[w >> 10]
        if entry is None or imm > entry[1]:
            self._fault(Fault.ILLEGAL_INSTRUCTION)
            return self._end_instruction(start, 1, pc, None, None, False)
        length = entry[2] or 1 + (imm + 1) // 2
        if pc + length > size:
            self._fault(Fault.ADDRESS)
            return self._end_instruction(start, 1, pc, None, None, False)
        self.words_fetched += length
        try:
            cyc, nxt, segs, motion, sync = entry[0](self, pc, imm, words, start)
        except _ProcessorFault as f:
            self._fault(f.code)
            return self._end_instruction(start, f.cycles, pc, None, None, False)
        self.pc = nxt & 0xFFFF
        self._end_instruction(start, cyc, pc, segs, motion, sync)

    def _end_instruction(self, start, cyc, pc, segs, motion, sync) -> None:
        tm = self.timing
        end = start + cyc * tm.cycle_ns
        self.cycles += cyc
        self.instructions += 1
        self.busy_until_ns = end
        if motion is not None:
            self._last_motion = motion
        self._record(start, end, motion)
        if segs:
            self._segbuf.extend((s[0], s[1], s[2], s[3], s[4], s[5], s[6], self.intensity,
                                 self.linestyle, self.blink, self.colour, self.name, pc) for s in segs)
        if sync:
            self.frames += 1
            self.waiting_sync = True
        if sync or self.halted:
            samples = self._flush_segments(relative_to=self._frame_start_ns)
            self._finish_trace(sync, samples)
        elif len(self._segbuf) + self._segrows >= 4096:
            self._flush_segments(relative_to=None)

    def _xf(self, x: int, y: int) -> tuple[int, int]:
        a, b, c, d, tx, ty = self.transform
        return (a * x + b * y) // FIXED_ONE + tx, (c * x + d * y) // FIXED_ONE + ty

    def _xf_rel(self, dx: int, dy: int) -> tuple[int, int]:
        a, b, c, d, _, _ = self.transform
        return (a * dx + b * dy) // FIXED_ONE, (c * dx + d * dy) // FIXED_ONE

    def _fault(self, code: int) -> None:
        self.fault = code
        self.halted = True

    def _deferred(self, is_move: bool) -> bool:
        """Sorted order: moves, and primitives of another colour than this pass, only move the
        display file's idea of the beam; the real beam goes there when something is drawn."""
        if self.colour_order != SORTED_BY_COLOUR:
            return False
        if not is_move:
            self.colours_seen |= 1 << self.colour
            if self.colour == self.pass_colour:
                return False
        if not self.displaced:
            self.phys_x, self.phys_y = self.beam_x, self.beam_y
            self.displaced = True
        return True

    def _catch_up(self, start: int, cyc: int) -> int:
        """Move the real beam to the display file's position (blanked, settling) before drawing."""
        if not self.displaced:
            return cyc
        tm = self.timing
        self.displaced = False
        dist = math.hypot(self.beam_x - self.phys_x, self.beam_y - self.phys_y)
        return cyc + tm.motion_cycles(dist) + tm.settle_cycles

    def _next_colour_pass(self) -> bool:
        """At END_FRAME in sorted order: start the frame again for the next colour met, if any."""
        self.colours_done |= 1 << self.pass_colour
        remaining = self.colours_seen & ~self.colours_done
        if not remaining:
            return False
        colour = (remaining & -remaining).bit_length() - 1
        if not self.displaced:
            self.phys_x, self.phys_y = self.beam_x, self.beam_y
            self.displaced = True
        entry = dict(zip(STATE_FIELDS, self._frame_entry))
        for f in ("pc", "beam_x", "beam_y", "intensity", "linestyle", "blink", "name",
                  "charsize", "colour", "transform", "stack"):
            setattr(self, f, entry[f])
        self.pass_colour = self.voltage = colour
        self.colour_switches += 1
        return True

    # ------------------------------------------------ text (the character generator)
    def _text_advance(self, n: int) -> tuple[float, float]:
        a, _, c, _, _, _ = self.transform
        return self.chargen.advance_units(n, self.charsize, a, c, FIXED_ONE)

    def _text(self, text: str, start: int, cyc: int):
        """Strokes of ``text`` from the character generator, placed at the beam, timed stroke by stroke."""
        tm = self.timing
        x0, y0 = self.beam_x, self.beam_y
        p0, p1, offs, draw_c, extra, end_x, end_y = self._text_strokes(text, x0, y0, self.charsize)
        segs = []
        if p0 is not None:
            t0 = start + (cyc + offs) * tm.cycle_ns
            t1 = t0 + draw_c * tm.cycle_ns
            segs = [(p0[i, 0], p0[i, 1], p1[i, 0], p1[i, 1], int(t0[i]), int(t1[i]), KIND_STROKE)
                    for i in range(len(p0))]
        cyc += extra
        self.beam_x, self.beam_y = end_x, end_y
        motion = (start, start + cyc * tm.cycle_ns, x0, y0, end_x, end_y, True)
        return segs, cyc, motion

    def _text_strokes(self, text: str, x0: int, y0: int, charsize: int):
        """The character generator's strokes for ``text`` with the beam at (x0, y0) (placed by
        ``devices.chargen.place_text``, under the transform), timed.

        Returns stroke start and end points (None if there are no strokes), the cycle at
        which each stroke starts counted from the first pen-up move, each stroke's
        cycles, the cycles of the whole text (strokes, pen-up moves, per-character
        overhead) and the beam position after it (advanced by the character pitch).
        Both executors (one instruction at a time and in bulk) use this, so they agree
        to the bit.
        """
        tm = self.timing
        a, b, c, d, _, _ = self.transform
        m = np.array([[a, b], [c, d]], dtype=np.float64) / FIXED_ONE
        p0, p1, end_x, end_y = self.chargen.place_text(text, x0, y0, charsize, m)
        offs = draw_c = None
        if p0 is not None:
            draw = np.hypot(*(p1 - p0).T)
            # pen-up moves between strokes that do not join
            prev_end = np.vstack(([x0, y0], p1[:-1]))
            gap = np.hypot(*(p0 - prev_end).T)
            draw_c = np.ceil(draw / tm.slew_units_per_cycle - 1e-9).astype(np.int64)
            gap_c = np.ceil(gap / tm.slew_units_per_cycle - 1e-9).astype(np.int64)
            offs = np.cumsum(gap_c) + np.concatenate(([0], np.cumsum(draw_c)[:-1]))
            extra = int(gap_c.sum() + draw_c.sum()) + len(text) * tm.char_overhead_cycles
        else:
            extra = len(text) * tm.char_overhead_cycles
        return p0, p1, offs, draw_c, extra, end_x, end_y
