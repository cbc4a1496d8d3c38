"""Bulk execution: straight-line runs of the display file executed with numpy, all at once.

A changed display file is executed in bulk where it is straight-line code
(``bulk_execution``, on by default): a run of MOVE/LINE/POINT/TEXT/SET_*/NOP
instructions (the opcodes the table marks ``straight``) -- typically a segment body
between CALL and RETURN -- is decoded at once (instruction starts by one walk over a
per-word length table derived from ``devices.isa.DISPLAY_ISA``), and its beam end points
(absolute moves set, relative moves add), cycle counts, start and end times, registers
in force (forward fill) and beam-on motions come out of numpy array operations that
repeat the scalar executor's arithmetic, so the two agree to the bit; only the
instructions that start before the instant asked for are committed, so a run can stop
anywhere inside.  Decoded runs are kept while their words are unchanged, and each
run's execution (times relative to its start, with its beam samples) is kept per entry
registers: after a change that leaves a segment's code alone (a new priority, a new
refresh program), its body is neither executed nor sampled again.  Control flow,
faults, the sorted colour order and ``step`` use the one-instruction-at-a-time executor.
"""
from __future__ import annotations

import math

import numpy as np

from devices.isa import DISPLAY_ISA
from devices.memory import DisplayMemory
from devices.random_scan.curve_generator import CURVE_CODES, curve_motion
from devices.random_scan.replay import _BulkBlock
from devices.random_scan.sampling import KIND_DOT, KIND_JOINED, KIND_STROKE, KIND_VECTOR
from devices.random_scan.timing import DISPLAY_FILE_ORDER, FIXED_ONE, IDENTITY, OPCODE, STATE_FIELDS

# Straight-line instructions (no control flow, no faults once decoded): the bulk executor
# runs a sequence of them with numpy.  Length in words (TEXT: 1 + its text words) and the
# largest legal immediate of each, both from the one opcode table; length 0 = not straight-line.
_BULK_LENGTH = DISPLAY_ISA.length_table(straight_only=True)
_BULK_IMM_MAX = DISPLAY_ISA.imm_max_table()
MAX_RUN_INSTRUCTIONS = 16384     # a longer straight run is executed as several bulk runs


class _Run:
    """A decoded straight-line run of the display file: instruction starts and fields as arrays."""

    __slots__ = ("starts", "nxt", "op", "imm", "a1", "a2", "texts", "lo", "hi", "snapshot", "generation",
                 "first_abs", "results", "curves")

    def __init__(self, words: np.ndarray, starts: list[int], generation: int):
        size = len(words)
        s = np.asarray(starts, dtype=np.int64)
        w = words[s].astype(np.int64)
        self.starts = s
        self.op = w >> 10
        self.imm = w & 0x3FF
        length = _BULK_LENGTH[self.op]
        text = self.op == OPCODE["TEXT"]
        length[text] = 1 + (self.imm[text] + 1) // 2
        self.nxt = s + length
        a1 = words[np.minimum(s + 1, size - 1)].astype(np.int64)
        a2 = words[np.minimum(s + 2, size - 1)].astype(np.int64)
        self.a1 = a1 - ((a1 & 0x8000) << 1)          # signed 16-bit operands
        self.a2 = a2 - ((a2 & 0x8000) << 1)
        self.texts = {}
        self.curves = {}                    # ARC / BEZIER: their signed operand words, by index
        for i in np.flatnonzero(np.isin(self.op, CURVE_CODES)).tolist():
            p, m = int(s[i]), int(length[i])
            self.curves[i] = tuple(int(v) - ((int(v) & 0x8000) << 1) for v in words[p + 1:p + m].tolist())
        for i in np.flatnonzero(text).tolist():
            p, n = int(s[i]), int(self.imm[i])
            raw = words[p + 1:p + 1 + (n + 1) // 2].astype(">u2").tobytes()[:n]
            self.texts[i] = raw
        self.lo = int(s[0])
        self.hi = int(self.nxt[-1])
        self.snapshot = words[self.lo:self.hi].copy()
        self.generation = generation
        absolute = np.flatnonzero((self.op == OPCODE["MOVE_ABS"]) | (self.op == OPCODE["LINE_ABS"]) | (self.op == OPCODE["POINT"]))
        self.first_abs = int(absolute[0]) if len(absolute) else None
        self.results: dict = {}             # executions of the run: by start index and entry registers

    def valid(self, memory: DisplayMemory) -> bool:
        """Still what display memory holds (checked word by word after any write)."""
        if self.generation != memory.generation:
            if not np.array_equal(memory.words[self.lo:self.hi], self.snapshot):
                return False
            self.generation = memory.generation
        return True


class _RunResult:
    """A straight-line run executed from given registers: per-instruction arrays, times relative
    to the run's start, its beam-on motions and (made when first needed) their beam samples."""

    __slots__ = ("n", "cum", "start", "end", "switch", "xa", "ya", "xb", "yb", "regs", "has_motion", "on",
                 "m_t0", "m_t1", "rows", "owner", "pcs", "samples", "words", "n_samples", "paths")

    def __init__(self):
        self.samples = None
        self.n_samples = None        # beam samples of the whole run (counted when first needed)


# registers a straight-line run changes, in the order of _RunResult's (pcs, xa, ya) + regs
_RUN_FIELDS = ("pc", "beam_x", "beam_y", "intensity", "linestyle", "blink", "charsize", "colour", "voltage",
               "pen_down")


def _ffill(mask: np.ndarray, values: np.ndarray, entry: int) -> np.ndarray:
    """The register a sequence of loads (``values`` where ``mask``) leaves after each instruction."""
    if not mask.any():
        return np.full(len(mask), entry, dtype=np.int64)
    j = np.where(mask, np.arange(len(mask)), -1)
    np.maximum.accumulate(j, out=j)
    return np.where(j >= 0, values[np.maximum(j, 0)], entry)


def _last_index(mask: np.ndarray) -> np.ndarray:
    """Index of the last True at or before each position (-1 if none)."""
    j = np.where(mask, np.arange(len(mask)), -1)
    return np.maximum.accumulate(j) if len(j) else j


class BulkExecutor:
    """The numpy executor of straight-line runs (mixed into ``RandomScanProcessor``)."""

    def _execute(self, limit_ns: int) -> None:
        """Execute the instruction at the PC, or (in bulk) every instruction of the straight-line
        run there that starts before ``limit_ns``."""
        if not (self.bulk_execution and self.colour_order == DISPLAY_FILE_ORDER and self._execute_bulk(limit_ns)):
            self._execute_one()

    def _run_at(self, pc: int):
        """The decoded straight-line run from ``pc`` and the index of ``pc`` in it, or None."""
        mem = self.memory
        run = self._last_run
        if run is not None and run.lo <= pc < run.hi and run.valid(mem):
            i = int(np.searchsorted(run.starts, pc))
            if i < len(run.starts) and run.starts[i] == pc:
                return run, i
        run = self._runs.get(pc)
        if run is None or not run.valid(mem):
            if self._no_run[0] == mem.generation and pc in self._no_run[1]:
                return None
            run = self._decode_run(pc)
            if run is None:
                if self._no_run[0] != mem.generation:
                    self._no_run = (mem.generation, set())
                self._no_run[1].add(pc)      # no straight-line instruction here (this generation)
                return None
            if len(self._runs) > 4096:
                self._runs.clear()
            self._runs[pc] = run
        self._last_run = run
        return run, 0

    def _decode_run(self, pc: int):
        """Find the instruction starts of the straight-line run at ``pc`` and decode them."""
        mem = self.memory
        words = mem.words
        if self._len_gen != mem.generation:
            # length of the straight-line instruction starting at each word (0: not one)
            w = words.astype(np.int64)
            op, imm = w >> 10, w & 0x3FF
            length = _BULK_LENGTH[op]
            text = op == OPCODE["TEXT"]
            length[text] = 1 + (imm[text] + 1) // 2
            length[imm > self._bulk_imm_max[op]] = 0
            length[np.arange(len(w)) + length > len(w)] = 0     # operands past the end of memory
            self._len_list = length.tolist() + [0]
            self._len_gen = mem.generation
        lens = self._len_list
        starts = []
        p = pc
        for _ in range(MAX_RUN_INSTRUCTIONS):
            n = lens[p]
            if not n:
                break
            starts.append(p)
            p += n
        if not starts:
            return None
        run = _Run(words, starts, mem.generation)
        # a TEXT with a character the generator does not have is a fault: the run ends before it
        for i, raw in sorted(run.texts.items()):
            if any(ch < 0x20 or ch > 0x7E for ch in raw):
                return _Run(words, starts[:i], mem.generation) if i else None
        return run

    def _execute_bulk(self, limit_ns: int) -> bool:
        """Execute the straight-line run at the PC with numpy, up to the first instruction that
        starts at or after ``limit_ns``; exactly as ``_execute_one`` would, instruction by instruction.
        Returns False (nothing done) if there is no run long enough here."""
        pc = self.pc
        if not 0 <= pc < self.memory.size:
            return False
        got = self._run_at(pc)
        if got is None:
            return False
        run, i0 = got
        n = len(run.starts) - i0
        if n < self.BULK_MIN_INSTRUCTIONS:
            return False
        if i0 == 0 and run.first_abs is not None and run.first_abs < min(8, n - 1):
            # up to the run's first absolute move the beam depends on where it came from: those
            # few instructions one at a time; from there on the run's work does not, and is cached
            return False
        key = (i0, self.beam_x, self.beam_y, self.intensity, self.linestyle, self.blink, self.charsize,
               self.colour, self.voltage, self.transform, self.pen_down)
        res = run.results.get(key)
        if res is None:
            if self._cached_samples > self.MAX_CACHED_SAMPLES:
                for r in self._runs.values():
                    r.results.clear()
                if self._last_run is not None:
                    self._last_run.results.clear()
                self._cached_samples = 0
            if len(run.results) >= 4:
                run.results.clear()
            res = run.results[key] = self._compute_run(run, i0)
        self._commit_run(res, limit_ns)
        return True

    def _compute_run(self, run: "_Run", i0: int) -> "_RunResult":
        """Execute the run from its instruction ``i0`` in the current registers, all at once; times
        relative to the run's start."""
        n = len(run.starts) - i0
        tm = self.timing
        ns = tm.cycle_ns
        op, imm, a1, a2 = run.op[i0:], run.imm[i0:], run.a1[i0:], run.a2[i0:]
        is_line = (op == OPCODE["LINE_ABS"]) | (op == OPCODE["LINE_REL"])
        is_move = (op == OPCODE["MOVE_ABS"]) | (op == OPCODE["MOVE_REL"])
        is_point = op == OPCODE["POINT"]
        is_rel = (op == OPCODE["MOVE_REL"]) | (op == OPCODE["LINE_REL"])
        is_coord = is_line | is_move | is_point
        is_text = op == OPCODE["TEXT"]
        is_colour = op == OPCODE["SET_COLOUR"]
        is_curve = np.isin(op, CURVE_CODES)
        is_rel = is_rel | is_curve              # a curve moves the beam by its end point
        ident = self.transform == IDENTITY
        if ident:
            vx, vy = a1.copy(), a2.copy()
        else:
            a, b, c, d, tx, ty = (int(v) for v in self.transform)
            vx = (a * a1 + b * a2) // FIXED_ONE
            vy = (c * a1 + d * a2) // FIXED_ONE
            vx = np.where(is_rel, vx, vx + tx)
            vy = np.where(is_rel, vy, vy + ty)

        # registers in force at (after) each instruction
        intensity = _ffill(op == OPCODE["SET_INTENSITY"], imm, self.intensity)
        linestyle = _ffill(op == OPCODE["SET_LINESTYLE"], imm, self.linestyle)
        blink = _ffill(op == OPCODE["SET_BLINK"], imm, self.blink)
        charsize = _ffill(op == OPCODE["SET_CHARSIZE"], imm, self.charsize)
        colour = _ffill(is_colour, imm, self.colour)
        voltage = _ffill(is_colour, imm, self.voltage)      # display-file order: switched at once
        volt_before = np.concatenate(([self.voltage], voltage[:-1]))
        # vectors drawn on from the end of the last one: no move, dot or text since it (KIND_JOINED)
        pen_down = _ffill(is_coord | is_text | is_curve, (is_line | is_curve).astype(np.int64), int(self.pen_down))
        pen_before = np.concatenate(([int(self.pen_down)], pen_down[:-1])) != 0
        joined = is_line & pen_before
        curves = []
        curve_fetch = np.zeros(n, dtype=np.int64)
        for i in np.flatnonzero(is_curve).tolist():
            cm = curve_motion(tm, int(op[i]), int(imm[i]), run.curves[i0 + i], self.transform,
                              int(linestyle[i]), bool(pen_before[i]))
            vx[i], vy[i] = cm.dx, cm.dy
            curve_fetch[i] = cm.fetch_cycles
            curves.append((i, cm))
        switch = is_colour & (imm != volt_before)

        # beam after each instruction: absolute moves (and TEXT) set it, relative ones add
        bx0, by0 = self.beam_x, self.beam_y
        reset = (is_coord & ~is_rel) | is_text
        cx = np.cumsum(np.where(is_rel, vx, 0))
        cy = np.cumsum(np.where(is_rel, vy, 0))
        r = _last_index(reset)
        base_x = np.where(reset, vx, 0)
        base_y = np.where(reset, vy, 0)
        texts = []
        for i in np.flatnonzero(is_text).tolist():
            j = int(r[i - 1]) if i else -1
            if i == 0:
                xb, yb = bx0, by0
            elif j >= 0:
                xb, yb = int(base_x[j] + cx[i - 1] - cx[j]), int(base_y[j] + cy[i - 1] - cy[j])
            else:
                xb, yb = bx0 + int(cx[i - 1]), by0 + int(cy[i - 1])
            res = self._text_strokes(run.texts[i0 + i].decode("ascii"), xb, yb, int(charsize[i]))
            base_x[i], base_y[i] = res[5], res[6]
            texts.append((i, res))
        rc = np.maximum(r, 0)
        xa = np.where(r >= 0, base_x[rc] + cx - cx[rc], bx0 + cx)
        ya = np.where(r >= 0, base_y[rc] + cy - cy[rc], by0 + cy)
        xb = np.concatenate(([bx0], xa[:-1]))
        yb = np.concatenate(([by0], ya[:-1]))

        # cycles of each instruction
        ddx = (xa - xb).astype(np.float64)
        ddy = (ya - yb).astype(np.float64)
        length = np.hypot(ddx, ddy)
        q = length / tm.slew_units_per_cycle - 1e-9
        move = np.where(length > 0, np.ceil(q), 0).astype(np.int64)
        # where the beam motion is within a hair of a whole number of cycles, use the scalar
        # executor's own expression so that the count is the same to the last bit
        for i in np.flatnonzero(is_coord & (length > 0) & (np.abs(q - np.rint(q)) < 1e-6)).tolist():
            move[i] = tm.motion_cycles(math.hypot(int(xa[i] - xb[i]), int(ya[i] - yb[i])))
        fetch = 3 + (0 if ident else tm.transform_cycles)
        cyc = np.where(is_coord, fetch + move, 1)
        cyc += (is_move | is_point) * tm.settle_cycles + is_point * tm.point_dwell_cycles
        if tm.colour_settle_cycles:
            cyc += switch * tm.colour_settle_cycles
        for i, res in texts:
            cyc[i] = 1 + (int(imm[i]) + 1) // 2 + res[4]
        for i, cm in curves:
            cyc[i] = cm.cycles
        cum = np.cumsum(cyc)
        end = cum * ns                      # times relative to the start of the run
        start = end - cyc * ns

        # beam motions (for beam_at) and beam-on segments (for the tube)
        t_slew = start + fetch * ns
        m_t0 = np.where(is_text, start, np.where(is_curve, start + curve_fetch * ns, t_slew))
        m_t1 = np.where(is_move, t_slew + move * ns, end)
        has_motion = is_coord | is_text | is_curve
        on = is_line | is_text | is_curve
        lines = np.flatnonzero(is_line)
        points = np.flatnonzero(is_point)
        # the name register column is 0 here (a run does not change it): set when committed
        addr = run.starts[i0:]
        regs = lambda i: (intensity[i], linestyle[i], blink[i], colour[i], np.zeros(len(i)), addr[i])  # noqa: E731
        seg = [np.column_stack((xb[lines], yb[lines], xa[lines], ya[lines], t_slew[lines], end[lines],
                                np.where(joined[lines], KIND_JOINED, KIND_VECTOR), *regs(lines))),
               np.column_stack((xa[points], ya[points], xa[points], ya[points],
                                end[points] - tm.point_dwell_cycles * ns, end[points],
                                np.full(len(points), KIND_DOT), *regs(points)))]
        owner = [lines, points]
        for i, (p0, p1, offs, draw_c, *_rest) in texts:
            if p0 is None:
                continue
            t0 = start[i] + (1 + (int(imm[i]) + 1) // 2 + offs) * ns
            m = len(p0)
            seg.append(np.column_stack((p0, p1, t0, t0 + draw_c * ns, np.full(m, KIND_STROKE),
                                        *(np.full(m, v[i]) for v in (intensity, linestyle, blink, colour)),
                                        np.zeros(m), np.full(m, addr[i]))))
            owner.append(np.full(m, i))
        for i, cm in curves:
            m = len(cm.rows)
            if not m:
                continue
            r = cm.rows
            seg.append(np.column_stack((r[:, 0] + xb[i], r[:, 1] + yb[i], r[:, 2] + xb[i], r[:, 3] + yb[i],
                                        r[:, 4] + start[i], r[:, 5] + start[i], r[:, 6],
                                        np.full(m, intensity[i]), np.zeros(m), np.full(m, blink[i]),
                                        np.full(m, colour[i]), np.zeros(m), np.full(m, addr[i]))))
            owner.append(np.full(m, i))
        rows = np.concatenate(seg).astype(np.float64)
        owner = np.concatenate(owner)
        if len(seg) > 2 or (len(lines) and len(points)):
            order = np.argsort(owner, kind="stable")
            rows, owner = rows[order], owner[order]
        res = _RunResult()
        res.n, res.cum, res.start, res.end, res.switch = n, cum, start, end, switch
        res.xa, res.ya, res.xb, res.yb = xa, ya, xb, yb
        res.regs = (intensity, linestyle, blink, charsize, colour, voltage, pen_down)
        res.words = np.cumsum(run.nxt[i0:] - run.starts[i0:])      # words fetched, after each
        res.has_motion, res.on, res.m_t0, res.m_t1 = has_motion, on, m_t0, m_t1
        res.rows, res.owner, res.pcs = rows, owner, run.nxt[i0:] & 0xFFFF
        res.paths = {i: cm.path for i, cm in curves if cm.path is not None}    # beam_at on the curves
        return res

    def _commit_run(self, res: "_RunResult", limit_ns: int) -> None:
        """Make the first instructions of a computed run (those starting before ``limit_ns``) happen:
        counters, registers, the trace, and the beam for the tube."""
        start0 = self.busy_until_ns
        k = int(np.searchsorted(res.start, limit_ns - start0, side="left"))
        last = k - 1
        intensity, linestyle, blink, charsize, colour, voltage, pen_down = res.regs
        tr = self._trace
        if tr is not None:
            if tr.n + k > self.MAX_TRACE:
                self._trace = None
            else:
                shift = start0 - self._frame_start_ns
                cols = (res.pcs, res.xa, res.ya) + res.regs
                columns = tuple((STATE_FIELDS.index(f), c[:k]) for f, c in zip(_RUN_FIELDS, cols))
                switches = (self.colour_switches - self._entry_switches) + np.cumsum(res.switch[:k])
                words = (self.words_fetched - self._entry_words) + res.words[:k]
                tr.add_bulk(_BulkBlock(res.start[:k] + shift, res.end[:k] + shift, switches, res.has_motion[:k],
                                       self.state(), columns,
                                       (res.m_t0[:k] + shift, res.m_t1[:k] + shift, res.xb[:k], res.yb[:k],
                                        res.xa[:k], res.ya[:k], res.on[:k]), words,
                                       {i: q for i, q in res.paths.items() if i < k}))
        self.cycles += int(res.cum[last])
        self.instructions += k
        self.words_fetched += int(res.words[last])
        self.busy_until_ns = start0 + int(res.end[last])
        self.colour_switches += int(res.switch[:k].sum())
        self.pc = int(res.pcs[last])
        self.beam_x, self.beam_y = int(res.xa[last]), int(res.ya[last])
        self.intensity, self.linestyle, self.blink = int(intensity[last]), int(linestyle[last]), int(blink[last])
        self.charsize, self.colour, self.voltage = int(charsize[last]), int(colour[last]), int(voltage[last])
        self.pen_down = bool(pen_down[last])
        moved = np.flatnonzero(res.has_motion[:k])
        if len(moved):
            j = int(moved[-1])
            self._last_motion = (start0 + int(res.m_t0[j]), start0 + int(res.m_t1[j]), int(res.xb[j]),
                                 int(res.yb[j]), int(res.xa[j]), int(res.ya[j]), bool(res.on[j]))
            if j in res.paths:
                self._last_motion += (res.paths[j],)
        if k == res.n and not self.vector_sink and res.n_samples is None:
            res.n_samples = int(self._sample_counts(res.rows)[0].sum()) if len(res.rows) else 0
        if k == res.n and not self.vector_sink and res.n_samples <= self.SAMPLE_BATCH:
            # the whole run: its beam samples are made once (times relative to the run) and shifted
            # (a run with more samples than one batch goes the row path: sampled batch by batch)
            if res.samples is None:
                res.samples = self._sample(res.rows) if len(res.rows) else None
                self._cached_samples += 0 if res.samples is None else len(res.samples[0])
            if res.samples is not None:
                if self._segbuf or self._segchunks:
                    self._flush_segments(relative_to=None)      # the beam before this run first
                x, y, t, e, b, c, g = res.samples
                if self.name:
                    g = g | np.uint32(self.name << 16)      # the name register in force
                s = (x, y, t + start0, e, b, c, g)
                self._append_pending(s)
                if self._trace is not None:
                    self._trace_chunks.append(s)
            return
        cut = int(np.searchsorted(res.owner, k, side="left"))
        if cut:
            rows = res.rows[:cut].copy()
            rows[:, 4:6] += start0
            rows[:, 11] = self.name
            self._push_segments(rows)
            if len(self._segbuf) + self._segrows >= 4096:
                self._flush_segments(relative_to=None)
