"""The streaming multiprocessor: warps, schedulers, scoreboards, SIMT stacks, pipelines, counters.

How a warp executes
-------------------
A *warp* is ``warp_size`` threads (lanes) that share one program counter.  Its *SIMT
stack* holds entries ``[pc, reconvergence pc, active mask]``; the top entry is what runs.
A guarded branch whose lanes disagree sets the top entry's pc to the branch's
reconvergence point (the immediate post-dominator the assembler wrote into the BRA) and
pushes the taken path, then the fall-through path on top of it: fall-through runs first,
then the taken path, and when a path's pc reaches its entry's reconvergence pc the entry
is popped and the lanes run on together.  EXIT removes its lanes from every entry; an
entry whose mask empties is popped; the warp ends when its stack is empty.

Issue: every cycle each warp scheduler picks one warp of its own (warp slot ``w`` belongs
to scheduler ``w % schedulers``) whose next instruction

* has its operands ready: the per-warp *scoreboard* records the cycle each register and
  predicate's pending write completes; an instruction waits for its sources (RAW) and for
  its destination (WAW) to be written;
* finds its pipeline free: ALU, SFU, LSU (global memory) and SHM (shared memory) each
  accept one warp instruction per *initiation interval* (``warp_size / units``, more for a
  memory access that needs several transactions or passes);
* is not waiting at a barrier.

Loose round-robin (``lrr``) takes the first such warp after the one it issued last;
greedy-then-oldest (``gto``) keeps issuing the same warp until it stalls, then the oldest
ready one.  A result is ready ``ii - 1 + latency`` cycles after issue (the last lane group
enters the pipeline ``ii - 1`` cycles after the first).

Values and timing are separate.  Instructions that touch memory, branch, exit, wait at a
barrier or read the clock execute at issue, in issue order.  Register-only instructions do not
execute when they issue: their values depend only on the warp's own registers, so they are
computed when something needs them -- an address, a guard, a stored word, the end of the warp's
straight-line *segment* (``SM._catch_up``) -- and then for every warp whose segment covers the
same instruction, in one numpy operation over a (warps x lanes) slice of the register file.
A segment may be computed before its instructions issue (its path and lanes cannot change
until the warp issues the instruction that ends it), never after that instruction: mid-run a
warp's registers may already hold results its timing has not issued yet; they are exact at
every instruction that reads them and when the warp ends.  The
timing never depends on these values; ``devices.sm.reference`` is the scalar executor that
checks them, and the tests keep the cycles the executor gave before it ran values ahead.

Cycles are counted only where something changes: when no warp can issue, the SM jumps to
the next cycle at which one can, and the skipped cycles are counted as stalls by reason.
"""
from __future__ import annotations

from bisect import bisect_left
from functools import reduce
from operator import or_

import numpy as np

from devices.sm.config import SMConfig
from devices.sm.isa import N_PREDS, N_REGS, NO_RECONVERGE, PT, SIMT_ISA, SPECIAL_REGISTERS, UNSIGNED
from devices.sm.memory import DRAM, SMMemoryFault, bank_conflict_degree, coalesce_lists

ALU, SFU, LSU, SHM, CTRL = range(5)
UNITS = ("ALU", "SFU", "LSU", "SHM", "CTRL")
_UNIT = {n: i for i, n in enumerate(UNITS)}
PRED_BASE = N_REGS                      # scoreboard index of P0
STALL_REASONS = ("dependency", "memory", "pipe_busy", "barrier", "idle")
INF = 1 << 62

U32, I32, F32 = np.uint32, np.int32, np.float32
# A float result that is NaN is the canonical NaN, as NVIDIA GPUs write it (the PTX ISA manual:
# FP32 NaN results are 0x7FFFFFFF, payloads are not propagated); numpy's payload would depend
# on which SIMD loop ran.
CANONICAL_NAN = np.array(0x7FFFFFFF, dtype=U32).view(F32)[()]


class SMFault(RuntimeError):
    """A kernel fault: bad memory access, illegal instruction, runaway or deadlock."""


# ====================================================================== the operations
def _f2i(a):
    f = a.astype(np.float64)
    t = np.clip(np.trunc(f), -2147483648.0, 2147483647.0)
    t = np.where(np.isnan(f), 0.0, t)
    return t.astype(np.int64).astype(I32)


def _sra(a, b):
    return np.right_shift(a, np.bitwise_and(b, 31).astype(I32))


def _fmin(a, b):
    """The smaller; NaN loses to a number; equal values (+0 and -0) give the second operand."""
    return np.where(np.isnan(b) | (a < b), a, b)


def _fmax(a, b):
    return np.where(np.isnan(b) | (a > b), a, b)


_CMP = (np.less, np.less_equal, np.greater, np.greater_equal, np.equal, np.not_equal)

# mnemonic -> (source view, destination view, function of the source arrays)
# views: "u" uint32, "s" int32, "f" float32, "p" predicate
_OPS = {
    "MOV": ("u", "u", lambda a: a),
    "IADD": ("u", "u", np.add), "ISUB": ("u", "u", np.subtract), "IMUL": ("u", "u", np.multiply),
    "IMAD": ("u", "u", lambda a, b, c: a * b + c),
    "IMIN": ("s", "s", np.minimum), "IMAX": ("s", "s", np.maximum),
    "AND": ("u", "u", np.bitwise_and), "OR": ("u", "u", np.bitwise_or), "XOR": ("u", "u", np.bitwise_xor),
    "SHL": ("u", "u", lambda a, b: np.left_shift(a, np.bitwise_and(b, 31))),
    "SHR": ("u", "u", lambda a, b: np.right_shift(a, np.bitwise_and(b, 31))),
    "SRA": ("s", "s", _sra),
    "FADD": ("f", "f", np.add), "FSUB": ("f", "f", np.subtract), "FMUL": ("f", "f", np.multiply),
    "FFMA": ("f", "f", lambda a, b, c: (a.astype(np.float64) * b + c).astype(F32)),
    "FMIN": ("f", "f", _fmin), "FMAX": ("f", "f", _fmax),
    "I2F": ("s", "f", lambda a: a.astype(F32)),
    "F2I": ("f", "s", _f2i),
    "RCP": ("f", "f", lambda a: F32(1.0) / a),
    "RSQ": ("f", "f", lambda a: F32(1.0) / np.sqrt(a)),
}


class Ins:
    """One decoded instruction with everything the issue logic needs, built once per kernel."""

    __slots__ = ("pc", "d", "mnem", "unit", "ii", "latency", "srcs", "deps", "dsts", "batch", "guarded",
                 "run", "kind", "rdelay", "outside", "stop", "store")

    def __init__(self, pc: int, word: int, cfg: SMConfig):
        d = SIMT_ISA.decode(int(word))
        self.pc, self.d, self.mnem = pc, d, d.op.mnemonic
        self.unit = _UNIT[d.op.unit]
        self.ii = {ALU: cfg.alu_ii, SFU: cfg.sfu_ii, LSU: cfg.lsu_ii, SHM: cfg.lsu_ii, CTRL: 1}[self.unit]
        self.latency = {ALU: cfg.alu_latency, SFU: cfg.sfu_latency, LSU: cfg.lsu_latency,
                        SHM: cfg.shared_latency, CTRL: cfg.ctrl_latency}[self.unit]
        self.guarded = not (d.guard == PT and not d.negate)
        f = d.op.form
        srcs, dsts = [], []
        if f == "rd,ra":
            srcs = [d.ra]
        elif f == "rd,ra,rb":
            srcs = [d.ra] + ([d.rb] if d.imm is None else [])
        elif f == "rd,ra,rb,rc":
            srcs = [d.ra, d.rb, d.rc]
        elif f == "rd,imm16":
            srcs = [d.rd]
        elif f == "rd,ra,rb,p":
            srcs = [d.ra, d.rb] + ([PRED_BASE + (d.rc & 7)] if (d.rc & 7) != PT else [])
        elif f == "pd,ra,rb":
            srcs = [d.ra, d.rb]
        elif f == "rd,[ra+imm]":
            srcs = [d.ra]
        elif f == "[ra+imm],rd":
            srcs = [d.ra, d.rd]
        if f == "pd,ra,rb":
            dsts = [PRED_BASE + (d.rd & 7)]
        elif f not in ("[ra+imm],rd", "target", "none"):
            dsts = [d.rd]
        if self.guarded:
            srcs.append(PRED_BASE + d.guard)
        self.srcs, self.dsts = tuple(srcs), tuple(dsts)
        self.deps = tuple(dict.fromkeys(srcs + dsts))
        m = self.mnem
        self.kind = "_do_CLOCK" if m == "S2R" else "_do_" + m     # the SM's handler of a non-deferred op
        self.batch = m not in ("BRA", "EXIT", "BAR", "LDG", "STG", "STB", "LDS", "STS") and not (
            m == "S2R" and SPECIAL_REGISTERS[d.ra] == "SR_CLOCK")
        if m == "S2R" and d.ra >= len(SPECIAL_REGISTERS):
            raise SMFault(f"S2R of unknown special register {d.ra} at {pc}")
        if f == "pd,ra,rb" and (d.rc & 7) >= len(_CMP):
            raise SMFault(f"{m} with unknown comparison {d.rc} at {pc}")
        self.run = _make_runner(self) if self.batch and m != "NOP" else None
        self.rdelay = self.ii - 1 + self.latency      # issue to result ready
        # touches state outside its SM: the shared DRAM, or (EXIT) may finish a block, which
        # takes the launch's next waiting block
        self.outside = m in ("LDG", "STG", "STB", "EXIT")
        self.store = m in ("STG", "STB", "STS")      # reads registers, writes none: values may run past it


_VIEW = {"u": "R", "s": "Ri", "f": "Rf"}


def _make_runner(ins: Ins):
    """A function (sm, sel, mask) that executes ``ins`` for the warps ``sel`` of an SM at once."""
    d = ins.d
    m = ins.mnem
    guarded, guard, neg = ins.guarded, d.guard, d.negate
    rd, ra, rb, rc = d.rd, d.ra, d.rb, d.rc

    def views(sm, kind):
        return getattr(sm, _VIEW[kind])

    def finish(sm, sel, mask, res, dst_kind, reg):
        if guarded:
            g = sm.P[guard, sel]
            if neg:
                g = ~g
            mask = g if mask is None else mask & g
        if dst_kind == "p":
            dst = sm.P
        elif dst_kind == "f":
            res = np.where(np.isnan(res), CANONICAL_NAN, res)
            dst = sm.Rf
        else:
            dst = views(sm, dst_kind)
        if mask is None:
            dst[reg, sel] = res
        elif isinstance(sel, slice):
            np.copyto(dst[reg, sel], res, where=mask, casting="unsafe")
        else:
            dst[reg, sel] = np.where(mask, res, dst[reg, sel])

    if m == "MOVI":
        val = U32(d.imm & 0xFFFFFFFF)
        return lambda sm, sel, mask: finish(sm, sel, mask, val, "u", rd)
    if m == "MOVHI":
        hi = U32((d.imm << 16) & 0xFFFFFFFF)
        return lambda sm, sel, mask: finish(sm, sel, mask, (sm.R[rd, sel] & U32(0xFFFF)) | hi, "u", rd)
    if m == "LDC":
        idx = d.imm
        return lambda sm, sel, mask: finish(sm, sel, mask, sm.constants[idx], "u", rd)
    if m == "S2R":
        name = SPECIAL_REGISTERS[ra]

        def s2r(sm, sel, mask):
            lane = sm.lane_u32[None, :]
            col = (lambda a: a[sel][:, None])
            if name == "SR_LANEID":
                v = np.broadcast_to(lane, sm.R[rd, sel].shape)
            elif name == "SR_WARPID":
                v = col(sm.slot_wid)
            elif name == "SR_TID":
                v = col(sm.slot_wid) * U32(sm.warp_size) + lane
            elif name == "SR_NTID":
                v = col(sm.slot_ntid)
            elif name == "SR_CTAID":
                v = col(sm.slot_ctaid)
            elif name == "SR_NCTAID":
                v = col(sm.slot_nctaid)
            elif name == "SR_SMID":
                v = U32(sm.sm_id)
            else:   # SR_GTID
                v = col(sm.slot_ctaid) * col(sm.slot_ntid) + col(sm.slot_wid) * U32(sm.warp_size) + lane
            finish(sm, sel, mask, v, "u", rd)
        return s2r
    if m == "SELP":
        p = rc & 7

        def selp(sm, sel, mask):
            finish(sm, sel, mask, np.where(sm.P[p, sel], sm.R[ra, sel], sm.R[rb, sel]), "u", rd)
        return selp
    if m in ("ISETP", "FSETP"):
        cmp = _CMP[rc & 7]
        kind = "f" if m == "FSETP" else ("u" if rc & UNSIGNED else "s")
        pd = rd & 7

        def setp(sm, sel, mask):
            v = views(sm, kind)
            finish(sm, sel, mask, cmp(v[ra, sel], v[rb, sel]), "p", pd)
        return setp
    src_kind, dst_kind, fn = _OPS[m]
    f = d.op.form
    if f == "rd,ra":
        return lambda sm, sel, mask: finish(sm, sel, mask, fn(views(sm, src_kind)[ra, sel]), dst_kind, rd)
    if f == "rd,ra,rb,rc":
        def three(sm, sel, mask):
            v = views(sm, src_kind)
            finish(sm, sel, mask, fn(v[ra, sel], v[rb, sel], v[rc, sel]), dst_kind, rd)
        return three
    if d.imm is not None:
        imm = {"u": U32(d.imm & 0xFFFFFFFF), "s": I32(d.imm), "f": F32(d.imm)}[src_kind]
        return lambda sm, sel, mask: finish(sm, sel, mask, fn(views(sm, src_kind)[ra, sel], imm), dst_kind, rd)

    def two(sm, sel, mask):
        v = views(sm, src_kind)
        finish(sm, sel, mask, fn(v[ra, sel], v[rb, sel]), dst_kind, rd)
    return two


def decode_kernel(words, cfg: SMConfig) -> list[Ins]:
    """The kernel's instructions; each knows ``stop``: how far a warp's values may run ahead of its
    issue from there -- the first address at or after it that is neither register-only nor a store,
    or that overwrites a register (or predicate) a store before it in between reads (the store
    must read the value it would at its issue), or the kernel's end.  A store writes no register,
    so the values after it do not wait for it: only its sources must outlive it."""
    code = [Ins(pc, w, cfg) for pc, w in enumerate(words)]
    stop = len(code)
    next_write: dict[int, int] = {}             # register -> the first instruction after here writing it
    for ins in reversed(code):
        if ins.store:
            war = min((next_write.get(r, len(code)) for r in ins.srcs), default=len(code))
            stop = min(stop, war)
        elif not ins.batch:
            stop = ins.pc
        ins.stop = stop
        for r in ins.dsts:
            next_write[r] = ins.pc
    return code


# ====================================================================== warps and blocks
class Warp:
    __slots__ = ("slot", "block", "wid", "age", "stack", "reg_ready", "reg_unit", "ready", "ins", "mask",
                 "at_barrier", "done", "full", "issued", "done_cycle", "sched", "li")

    def __init__(self, slot, block, wid, age, mask, sched):
        self.slot, self.block, self.wid, self.age = slot, block, wid, age
        self.stack = [[0, -1, mask]]
        self.reg_ready = [0] * (N_REGS + N_PREDS)
        self.reg_unit = [ALU] * (N_REGS + N_PREDS)
        self.ready = 0
        self.ins = None
        self.mask = mask
        self.full = mask
        self.at_barrier = False
        self.done = False
        self.issued = 0
        self.done_cycle = 0
        self.sched = sched
        self.li = 0                 # index in its scheduler's live list (SM.advance)

    @property
    def pc(self) -> int | None:
        return self.stack[-1][0] if self.stack else None


class Block:
    __slots__ = ("index", "warps", "live", "arrived", "shared", "launch_cycle", "done_cycle")

    def __init__(self, index, shared_words, cycle):
        self.index = index
        self.warps: list[Warp] = []
        self.live = 0
        self.arrived = 0
        self.shared = np.zeros(shared_words, dtype=U32)
        self.launch_cycle = cycle
        self.done_cycle = cycle


# ====================================================================== the SM
class SM:
    """One streaming multiprocessor; ``devices.sm.gpu.GPU`` drives several over one DRAM."""

    def __init__(self, sm_id: int, config: SMConfig, dram: DRAM, gpu=None):
        c = self.config = config
        self.sm_id = sm_id
        self.dram = dram
        self.gpu = gpu
        W, L = c.max_warps, c.warp_size
        self.warp_size = L
        self.R = np.zeros((N_REGS, W, L), dtype=U32)
        self.Ri = self.R.view(I32)
        self.Rf = self.R.view(F32)
        self.P = np.zeros((N_PREDS, W, L), dtype=bool)
        self.P[PT] = True
        self.slot_wid = np.zeros(W, dtype=U32)
        self.slot_ctaid = np.zeros(W, dtype=U32)
        self.slot_ntid = np.zeros(W, dtype=U32)
        self.slot_nctaid = np.zeros(W, dtype=U32)
        self.lane_u32 = np.arange(L, dtype=U32)
        self.lane_bits = (np.uint64(1) << np.arange(L, dtype=np.uint64))
        self.full_mask = (1 << L) - 1
        self.constants = np.zeros(c.constant_words, dtype=U32)
        self.warps: list[Warp | None] = [None] * W
        self.blocks: list[Block] = []
        ns = c.schedulers
        self.sched_slots = [list(range(s, W, ns)) for s in range(ns)]
        self.unit_free = [[0] * len(UNITS) for _ in range(ns)]
        self.rr_next = [0] * ns
        self.gto_last: list[Warp | None] = [None] * ns
        self.gto = c.policy == "gto"
        self.code: list[Ins] = []
        # value run-ahead (see ``_catch_up``): per slot, the next instruction whose values are not
        # yet computed, the end of the straight-line segment they may run to, its lanes
        self.vpc = np.zeros(W, dtype=np.int64)
        self.vlim = np.zeros(W, dtype=np.int64)
        self.vmask = np.zeros((W, L), dtype=bool)
        self.vfull = np.zeros(W, dtype=bool)
        self._vmask_int = [0] * W                  # vmask's rows as lane masks
        self.cycle = 0
        self.next_cycle = 0
        self.age = 0
        self.trace: list | None = None
        self._mask_cache: dict[int, np.ndarray] = {}
        self._live_dirty = True
        self._live_pos: list[list[int]] = [[] for _ in range(ns)]
        self._live_w: list[list[Warp]] = [[] for _ in range(ns)]
        self._live_ready: list[list[int]] = [[] for _ in range(ns)]   # INF at a barrier
        self._live_unit: list[list[int]] = [[] for _ in range(ns)]
        self._last_reason = "idle"
        self.reset_counters()

    # ------------------------------------------------------------ counters
    def reset_counters(self) -> None:
        self.issued = 0
        self.thread_instructions = 0
        self.busy_cycles = 0
        self.unit_issues = [0] * len(UNITS)
        self.stalls = dict.fromkeys(STALL_REASONS, 0)
        self.shared_passes = 0
        self.shared_conflict_passes = 0
        self.global_transactions = 0
        self.global_requests = 0
        self.blocks_done = 0
        self.bytes_stored = 0
        self.last_done_cycle = 0

    def counters(self) -> dict[str, int]:
        out = {"issued": self.issued, "thread_instructions": self.thread_instructions,
               "busy_cycles": self.busy_cycles, "shared_passes": self.shared_passes,
               "shared_conflict_passes": self.shared_conflict_passes,
               "global_transactions": self.global_transactions, "global_requests": self.global_requests,
               "blocks_done": self.blocks_done, "bytes_stored": self.bytes_stored}
        out.update({f"issued_{u.lower()}": n for u, n in zip(UNITS, self.unit_issues)})
        out.update({f"stall_{r}": n for r, n in self.stalls.items()})
        return out

    @property
    def resident_warps(self) -> list[Warp]:
        return [w for w in self.warps if w is not None]

    @property
    def busy(self) -> bool:
        return bool(self.blocks)

    # ------------------------------------------------------------ blocks
    def free_slots(self) -> list[int]:
        return [i for i, w in enumerate(self.warps) if w is None]

    def can_take(self, warps_per_block: int, shared_words: int) -> bool:
        c = self.config
        used_shared = sum(b.shared.size for b in self.blocks)
        return (len(self.blocks) < c.max_blocks and len(self.free_slots()) >= warps_per_block
                and (used_shared + shared_words) * 4 <= c.shared_bytes)

    def launch_block(self, launch, index: int, cycle: int) -> Block:
        """Make block ``index`` of ``launch`` resident from ``cycle``: fresh registers, new warps."""
        L = self.warp_size
        nthreads = launch.block_threads
        nwarps = -(-nthreads // L)
        slots = self.free_slots()[:nwarps]
        b = Block(index, launch.shared_words, cycle)
        for wid, slot in enumerate(slots):
            lanes = min(L, nthreads - wid * L)
            mask = (1 << lanes) - 1
            w = Warp(slot, b, wid, self.age, mask, slot % self.config.schedulers)
            self.age += 1
            w.ready = cycle
            self.R[:, slot] = 0
            self.P[:PT, slot] = False
            self.slot_wid[slot] = wid
            self.slot_ctaid[slot] = index
            self.slot_ntid[slot] = nthreads
            self.slot_nctaid[slot] = launch.grid
            self.vpc[slot] = self.vlim[slot] = 0
            self.warps[slot] = w
            self._live_dirty = True
            b.warps.append(w)
            self._prepare(w, cycle - 1)
        b.live = len(b.warps)
        self.blocks.append(b)
        return b

    # ------------------------------------------------------------ deferred execution
    def _bool_mask(self, m: int) -> np.ndarray:
        a = self._mask_cache.get(m)
        if a is None:
            a = ((np.uint64(m) >> np.arange(self.warp_size, dtype=np.uint64)) & np.uint64(1)).astype(bool)
            if len(self._mask_cache) < 4096:
                self._mask_cache[m] = a
        return a

    def flush(self) -> None:
        """Compute every value the resident warps' straight-line segments have left to compute."""
        for w in self.warps:
            if w is not None and not w.done:
                self._catch_up(w)

    def _catch_up(self, w: Warp, upto: int | None = None) -> None:
        """Compute ``w``'s register values up to its segment's end (or to address ``upto``: a global
        access needs only the values before it, and computing no further leaves more warps to join
        the next computation), and those of every other warp whose segment covers the same
        addresses on the way: one numpy operation per address over all the warps there.

        Register-only instructions (``Ins.batch``) are not executed when they issue: their values
        depend only on the warp's own registers, which nothing else writes, so they can be computed
        later -- or earlier: a warp's *segment* is the straight line from its current pc to the next
        instruction that is neither register-only nor a store (a load, branch, exit, barrier, clock
        read), or that overwrites a source of a store before it that has not issued (``Ins.stop``;
        when that store issues the segment runs on: ``_store_issued``), or to its SIMT stack
        entry's reconvergence point, whichever comes first; until the warp issues that instruction
        or reaches that point its path and its active lanes cannot change (a store changes neither,
        and writes no register), so its values may be computed for the whole segment at any time,
        even before the timing model issues them.  They are computed when they are needed -- an instruction that reads values
        (an address, a guard of a branch or exit, a stored word) or the end of the segment -- and then
        for every warp at once.  The timing never depends on them.
        """
        s = w.slot
        vpc, vlim = self.vpc, self.vlim
        target = int(vlim[s])
        if upto is not None and upto < target:
            target = upto
        if vpc[s] >= target:
            return
        code = self.code
        vmask, vfull = self.vmask, self.vfull
        # the warps with values to compute below ``target``: slots, from where, to where; they
        # run together, each from where it joins until its segment (or ``target``) ends
        ks = ((vpc < vlim) & (vpc < target)).nonzero()[0]
        frm = vpc[ks]
        to = np.minimum(vlim[ks], target)
        points = sorted(set(frm.tolist()) | set(to.tolist()))
        for a, b in zip(points, points[1:]):
            # [a, b): the same warps throughout
            g = ks[(frm <= a) & (to > a)]
            if not g.size:
                continue
            lo, hi = int(g[0]), int(g[-1]) + 1
            idx = slice(lo, hi)             # numpy is much faster on a slice than on gathered rows
            if hi - lo == g.size:
                mask = None if vfull[idx].all() else vmask[idx]
            else:                           # the slots between that are not running: masked off
                mask = np.zeros((hi - lo, self.warp_size), dtype=bool)
                mask[g - lo] = vmask[g]
            for q in range(a, b):
                run = code[q].run
                if run is not None:
                    run(self, idx, mask)
        vpc[ks] = to

    def _segment(self, w: Warp) -> None:
        """``w``'s stack top changed: finish the old segment's values, start the new one."""
        s = w.slot
        if self.vpc[s] < self.vlim[s]:
            self._catch_up(w)
        if not w.stack:
            self.vpc[s] = self.vlim[s] = 0
            return
        pc, r, m = w.stack[-1]
        lim = self.code[pc].stop if 0 <= pc < len(self.code) else pc
        if pc <= r < lim:
            lim = r
        self.vpc[s] = pc
        self.vlim[s] = lim
        if lim > pc and self._vmask_int[s] != m:
            self._vmask_int[s] = m
            self.vfull[s] = m == self.full_mask
            self.vmask[s] = self._bool_mask(m)

    # ------------------------------------------------------------ one cycle
    def step(self, t: int) -> int | None:
        """Run cycle ``t``; the next cycle at which this SM has something to do (None: idle)."""
        self.cycle = t
        issued = False
        nsched = len(self.sched_slots)
        for s in range(nsched):
            w = self._select(s, t)
            if w is not None:
                self._issue(w, t, s)
                issued = True
            elif self.blocks:
                r = self._last_reason = self._stall_reason(s, t)
                self.stalls[r] += 1
        self._live_dirty = True                 # SM.advance's lists are not kept up to date here
        if not self.blocks:
            return None
        self.busy_cycles += 1
        if issued:
            return t + 1
        nxt = self._next_issue_time(t)
        if nxt >= INF:
            raise SMFault(f"SM {self.sm_id}: deadlock at cycle {t} (every warp waits at a barrier)")
        if nxt > t + 1:
            gap = nxt - t - 1
            self.busy_cycles += gap
            if nsched == 1:
                self.stalls[self._last_reason] += gap
            else:
                for s in range(nsched):
                    self.stalls[self._stall_reason(s, t + 1)] += gap
        return nxt

    # ------------------------------------------------------------ many cycles at once
    def _refresh_live(self) -> None:
        """Per scheduler, the warps that can still issue, in slot order: their positions in the
        scheduler's slot list, the cycle each may issue (INF at a barrier), its next instruction's unit."""
        warps = self.warps
        for s, slots in enumerate(self.sched_slots):
            pos, ws, rl, ul = self._live_pos[s], self._live_w[s], self._live_ready[s], self._live_unit[s]
            pos.clear()
            ws.clear()
            rl.clear()
            ul.clear()
            for i, slot in enumerate(slots):
                w = warps[slot]
                if w is not None and not w.done:
                    w.li = len(ws)
                    pos.append(i)
                    ws.append(w)
                    rl.append(INF if w.at_barrier else w.ready)
                    ul.append(w.ins.unit)
        self._live_dirty = False

    def advance(self, t: int, limit: int, horizon: tuple[int, int] | None = None) -> int | None:
        """Run cycle ``t`` and the cycles after it while they touch nothing outside this SM.

        The same cycles as calling ``step`` for each of them: ``t`` is this SM's turn in the
        global cycle order; a later cycle runs here only if no warp issues an instruction
        at it that reaches outside the SM (a global load or store -- the shared DRAM -- or
        an EXIT, which may finish a block and take the launch's next one).  Nothing another
        SM does can change this SM's state (blocks go to the SM that finished one; DRAM
        answers are fixed at issue), so running those cycles before the other SMs catch up
        changes nothing; the first cycle that reaches outside is returned for its turn.
        ``horizon``: (cycle, SM) of the other SMs' earliest next turn, if known: an instruction
        that reaches outside runs here too while it comes before that turn in the global order
        (nothing the other SMs do can come earlier).
        Returns the next cycle to run (None: idle); stops after ``limit``.
        """
        if len(self.sched_slots) != 1:
            return self.step(t)
        self.cycle = t
        code = self.code
        ncode = len(code)
        uf = self.unit_free[0]
        stalls = self.stalls
        gto = self.gto
        gto_last = self.gto_last
        trace = self.trace
        unit_issues = self.unit_issues
        nslots = len(self.sched_slots[0])
        sm_id = self.sm_id
        issued_n = thr = busy = 0
        first = True
        last = t
        hz_t, hz_sm = horizon if horizon is not None else (INF, 0)
        if self._live_dirty:
            self._refresh_live()
        lw, rl, ul, lp = self._live_w[0], self._live_ready[0], self._live_unit[0], self._live_pos[0]
        n = len(lw)
        k = bisect_left(lp, self.rr_next[0])
        try:
            while True:
                if not first and t > limit:
                    return t
                if self._live_dirty:
                    self._refresh_live()        # the same lists, refilled
                    n = len(lw)
                    k = bisect_left(lp, self.rr_next[0])
                w = None
                if gto:
                    g = gto_last[0]
                    if g is not None and rl[g.li] <= t and uf[ul[g.li]] <= t:
                        w = g
                    else:
                        age = INF
                        for i in range(n):
                            if rl[i] <= t and uf[ul[i]] <= t:
                                x = lw[i]
                                if x.age < age:
                                    age = x.age
                                    w = x
                elif n:
                    # loose round-robin: the first ready warp from the one after the last issued
                    for i in range(k, n):
                        if rl[i] <= t and uf[ul[i]] <= t:
                            w = lw[i]
                            break
                    else:
                        for i in range(k):
                            if rl[i] <= t and uf[ul[i]] <= t:
                                w = lw[i]
                                break
                if w is not None:
                    ins = w.ins
                    if ins.outside and not first and (t > hz_t or (t == hz_t and sm_id > hz_sm)):
                        return t
                    last = t
                    if gto:
                        gto_last[0] = w
                    else:
                        wpos = lp[i] + 1
                        self.rr_next[0] = wpos if wpos < nslots else 0
                        k = i + 1                   # = bisect_left(lp, rr_next): positions ascend
                    top = w.stack[-1]
                    pc = top[0]
                    mask = top[2]
                    issued_n += 1
                    w.issued += 1
                    thr += mask.bit_count()
                    unit_issues[ins.unit] += 1
                    if trace is not None:
                        trace.append((t, sm_id, w.block.index, w.wid, pc, mask))
                    if ins.batch:
                        unit = ins.unit
                        uf[unit] = t + ins.ii
                        ready = t + ins.rdelay
                        rr = w.reg_ready
                        for r in ins.dsts:
                            rr[r] = ready
                            w.reg_unit[r] = unit
                        pc += 1
                        top[0] = pc
                        if pc == top[1] or pc >= ncode:
                            self._prepare(w, t, True)
                        else:
                            ins = code[pc]
                            w.ins = ins
                            ready = t + 1
                            for r in ins.deps:
                                if rr[r] > ready:
                                    ready = rr[r]
                            w.ready = ready
                        rl[w.li] = w.ready
                        ul[w.li] = w.ins.unit
                    else:
                        self.cycle = t
                        getattr(self, ins.kind)(w, ins, t, 0, top)
                        if not w.done:
                            if ins.store:
                                self._store_issued(w)
                                self._prepare(w, t, False)
                            else:
                                self._prepare(w, t, True)
                        if not self.blocks:
                            return None
                        if not self._live_dirty:
                            rl[w.li] = INF if w.at_barrier else w.ready
                            ul[w.li] = w.ins.unit
                    busy += 1
                    t += 1
                    first = False
                    continue
                last = t
                if not self.blocks:
                    return None
                # nobody issues: the warp that can issue soonest (the first in slot order) says why
                best = INF
                bw = None
                anybar = False
                for i in range(n):
                    r = rl[i]
                    if r >= INF:
                        anybar = True           # only a warp at a barrier waits for ever
                        continue
                    u = uf[ul[i]]
                    if u > r:
                        r = u
                    if r < best:
                        best = r
                        bw = lw[i]
                if bw is not None:
                    if bw.ready > t:
                        deps = bw.ins.deps
                        reason = "dependency"
                        if deps:
                            rr = bw.reg_ready
                            worst = deps[0]
                            for r in deps:
                                if rr[r] > rr[worst]:
                                    worst = r
                            if bw.reg_unit[worst] == LSU:
                                reason = "memory"
                    else:
                        reason = "pipe_busy"
                else:
                    reason = "barrier" if anybar else "idle"
                self._last_reason = reason
                if best >= INF:
                    stalls[reason] += 1
                    busy += 1
                    raise SMFault(f"SM {self.sm_id}: deadlock at cycle {t} (every warp waits at a barrier)")
                nxt = best if best > t + 1 else t + 1
                stalls[reason] += nxt - t
                busy += nxt - t
                t = nxt
                first = False
        finally:
            self.cycle = last
            self.issued += issued_n
            self.thread_instructions += thr
            self.busy_cycles += busy

    def _select(self, s: int, t: int) -> Warp | None:
        warps = self.warps
        uf = self.unit_free[s]
        if self.gto:
            w = self.gto_last[s]
            if w is not None and not w.at_barrier and w.ready <= t and uf[w.ins.unit] <= t:
                return w
            best = None
            for slot in self.sched_slots[s]:
                w = warps[slot]
                if w is None or w.at_barrier or w.ready > t or uf[w.ins.unit] > t:
                    continue
                if best is None or w.age < best.age:
                    best = w
            if best is not None:
                self.gto_last[s] = best
            return best
        slots = self.sched_slots[s]
        n = len(slots)
        start = self.rr_next[s]
        for k in range(n):
            i = start + k
            if i >= n:
                i -= n
            w = warps[slots[i]]
            if w is None or w.at_barrier or w.ready > t or uf[w.ins.unit] > t:
                continue
            self.rr_next[s] = i + 1 if i + 1 < n else 0
            return w
        return None

    def _next_issue_time(self, t: int) -> int:
        best = INF
        for w in self.warps:
            if w is None or w.at_barrier:
                continue
            e = max(w.ready, self.unit_free[w.sched][w.ins.unit], t + 1)
            if e < best:
                best = e
        return best

    def _stall_reason(self, s: int, t: int) -> str:
        reason, best = "idle", INF
        for slot in self.sched_slots[s]:
            w = self.warps[slot]
            if w is None:
                continue
            if w.at_barrier:
                if reason == "idle":
                    reason = "barrier"
                continue
            e = max(w.ready, self.unit_free[s][w.ins.unit])
            if e < best:
                best = e
                if w.ready > t:
                    worst = max(w.ins.deps, key=lambda r: w.reg_ready[r]) if w.ins.deps else None
                    reason = "memory" if worst is not None and w.reg_unit[worst] == LSU else "dependency"
                else:
                    reason = "pipe_busy"
        return reason

    # ------------------------------------------------------------ issue
    def _issue(self, w: Warp, t: int, s: int) -> None:
        ins = w.ins
        top = w.stack[-1]
        pc = top[0]
        mask = top[2]
        self.issued += 1
        w.issued += 1
        self.thread_instructions += mask.bit_count()
        self.unit_issues[ins.unit] += 1
        if self.trace is not None:
            self.trace.append((t, self.sm_id, w.block.index, w.wid, pc, mask))
        if ins.batch:
            self.unit_free[s][ins.unit] = t + ins.ii
            ready = t + ins.ii - 1 + ins.latency
            for r in ins.dsts:
                w.reg_ready[r] = ready
                w.reg_unit[r] = ins.unit
            top[0] = pc + 1
            changed = False
        else:
            getattr(self, ins.kind)(w, ins, t, s, top)
            changed = not ins.store
            if ins.store and not w.done:
                self._store_issued(w)
        if not w.done:
            self._prepare(w, t, changed)

    def _store_issued(self, w: Warp) -> None:
        """``w``'s store has issued (read its registers): its segment of values may now run on past
        the instructions that overwrite them -- to where a segment starting after the store stops
        (``Ins.stop``; its stack entry's reconvergence point at most)."""
        s = w.slot
        pc, r, m = w.stack[-1]
        lim = self.code[pc].stop if pc < len(self.code) else pc
        if pc <= r < lim:
            lim = r
        if lim > self.vlim[s]:
            self.vlim[s] = lim
            if self._vmask_int[s] != m:
                self._vmask_int[s] = m
                self.vfull[s] = m == self.full_mask
                self.vmask[s] = self._bool_mask(m)

    def _prepare(self, w: Warp, t: int, changed: bool = True) -> None:
        """Pop finished stack entries; find the warp's next instruction and when it may issue.
        ``changed``: the stack top changed (a new value segment starts)."""
        st = w.stack
        while st:
            top = st[-1]
            if top[2] == 0 or (top[0] == top[1] and top[1] >= 0):
                st.pop()
                changed = True
                continue
            break
        if changed:
            self._segment(w)
        if not st:
            self._warp_done(w, t)
            return
        pc = st[-1][0]
        if not 0 <= pc < len(self.code):
            raise SMFault(f"SM {self.sm_id} block {w.block.index} warp {w.wid}: pc {pc} outside the kernel")
        ins = self.code[pc]
        w.ins = ins
        w.mask = st[-1][2]
        ready = t + 1
        rr = w.reg_ready
        for r in ins.deps:
            if rr[r] > ready:
                ready = rr[r]
        w.ready = ready

    def _lanes(self, w: Warp, ins: Ins, mask: int) -> np.ndarray:
        """Bool lane mask: active and guard true (the warp's values computed first)."""
        self._catch_up(w)
        m = self._bool_mask(mask)
        if ins.guarded:
            g = self.P[ins.d.guard, w.slot]
            m = m & (~g if ins.d.negate else g)
        return m

    def _mask_int(self, b: np.ndarray) -> int:
        return int.from_bytes(np.packbits(b, bitorder="little").tobytes(), "little")

    # control
    def _guard_mask(self, w, ins, m: int) -> int:
        """The active lanes ``m`` whose guard is true, as a lane mask (the warp's values first)."""
        self._catch_up(w)
        d = ins.d
        g = self.P[d.guard, w.slot]
        if d.negate:
            g = ~g
        if m == self.full_mask:
            if g.all():
                return m
            if not g.any():
                return 0
        return self._mask_int(g) & m

    def _do_BRA(self, w, ins, t, s, top):
        d = ins.d
        pc = top[0]
        if not ins.guarded:
            top[0] = d.target
            return
        m = top[2]
        taken = self._guard_mask(w, ins, m)
        if taken == m:
            top[0] = d.target
        elif taken == 0:
            top[0] = pc + 1
        else:
            r = -1 if d.reconverge == NO_RECONVERGE else d.reconverge
            top[0] = r
            w.stack.append([d.target, r, taken])
            w.stack.append([pc + 1, r, m & ~taken])

    def _do_EXIT(self, w, ins, t, s, top):
        m = top[2]
        ex = self._guard_mask(w, ins, m) if ins.guarded else m
        top[0] += 1
        for e in w.stack:
            e[2] &= ~ex
        if not any(e[2] for e in w.stack):
            w.stack.clear()
            w.done_cycle = max(t + 1, max(w.reg_ready))
            self._warp_done(w, t)

    def _do_BAR(self, w, ins, t, s, top):
        top[0] += 1
        b = w.block
        w.at_barrier = True
        b.arrived += 1
        self._check_barrier(b, t)

    def _check_barrier(self, b: Block, t: int) -> None:
        if b.arrived and b.arrived >= b.live:
            b.arrived = 0
            self._live_dirty = True
            for x in b.warps:
                if x.at_barrier:
                    x.at_barrier = False
                    x.ready = max(x.ready, t + 1)

    def _do_CLOCK(self, w, ins, t, s, top):
        m = self._lanes(w, ins, top[2])
        self.R[ins.d.rd, w.slot, m] = t & 0xFFFFFFFF
        self._alu_done(w, ins, t, s, top)

    def _alu_done(self, w, ins, t, s, top):
        self.unit_free[s][ins.unit] = t + ins.ii
        for r in ins.dsts:
            w.reg_ready[r] = t + ins.ii - 1 + ins.latency
            w.reg_unit[r] = ins.unit
        top[0] += 1

    # memory
    def _addresses(self, w, ins, top, size):
        """(lanes, byte addresses) of the access: every lane (a slice) when all are active."""
        d = ins.d
        if top[2] == self.full_mask and not ins.guarded:
            self._catch_up(w)
            lanes = slice(None)
        else:
            lanes = self._lanes(w, ins, top[2]).nonzero()[0]
        addr = self.R[d.ra, w.slot, lanes].astype(np.int64)
        addr += d.imm
        addr &= 0xFFFFFFFF
        return lanes, addr

    def _check(self, w, ins, addr, size, limit, space):
        if addr.size and (addr.max() + size > limit or (size > 1 and (addr & (size - 1)).any())):
            bad = addr[(addr + size > limit) | (addr & (size - 1) != 0)][0] if size > 1 else addr.max()
            raise SMMemoryFault(f"SM {self.sm_id} block {w.block.index} warp {w.wid} pc {ins.pc}: "
                                f"{ins.mnem} at {space} byte address {int(bad):#x} (size {limit:#x})")

    def _global_addresses(self, w, ins, top, size):
        """(lanes, byte addresses, the same as a list) of a global access, checked; (None, None, [])
        when no lane is active and guarded true."""
        d = ins.d
        m = top[2]
        self._catch_up(w, ins.pc)
        if m == self.full_mask and not ins.guarded:
            lanes = slice(None)
        else:
            b = self._bool_mask(m)
            if ins.guarded:
                g = self.P[d.guard, w.slot]
                b = b & (~g if d.negate else g)
            lanes = b.nonzero()[0]
            if not lanes.size:
                return None, None, []
        addr = self.R[d.ra, w.slot, lanes].astype(np.int64)
        if d.imm:
            addr += d.imm
            addr &= 0xFFFFFFFF
        lst = addr.tolist()
        if max(lst) + size > self.dram.size or (size > 1 and reduce(or_, lst) & (size - 1)):
            self._check(w, ins, addr, size, self.dram.size, "global")
        return lanes, addr, lst

    def _global(self, w, ins, t, s, top, addr, writes_reg):
        c = self.config.dram
        lat = self.config.lsu_latency
        half = lat // 2
        self.global_requests += 1
        if writes_reg:                  # a load: its register waits for the last line's data
            lines, sectors = coalesce_lists(addr, c.line_bytes, c.sector_bytes) if addr else ([], [])
            n = len(lines)
            done = t + lat
            if n:
                back = self.dram.serve(lines, sectors, t + half) + (lat - half)
                if back > done:
                    done = back
            r = ins.d.rd
            w.reg_ready[r] = done
            w.reg_unit[r] = LSU
        else:                           # a store: nothing waits for it; served with the next (DRAM.post)
            lb = c.line_bytes
            n = len({a // lb for a in addr})
            if n:
                self.dram.post(addr, t + half)
        self.global_transactions += n
        self.unit_free[s][LSU] = t + max(ins.ii, n)
        top[0] += 1

    def _do_LDG(self, w, ins, t, s, top):
        lanes, addr, lst = self._global_addresses(w, ins, top, 4)
        if lst:
            addr >>= 2
            self.R[ins.d.rd, w.slot, lanes] = self.dram.words[addr]
        self._global(w, ins, t, s, top, lst, True)

    def _do_STG(self, w, ins, t, s, top):
        lanes, addr, lst = self._global_addresses(w, ins, top, 4)
        if lst:
            addr >>= 2
            self.dram.words[addr] = self.R[ins.d.rd, w.slot, lanes]
            self.dram.memory.touch()
            self.bytes_stored += 4 * len(lst)
        self._global(w, ins, t, s, top, lst, False)

    def _do_STB(self, w, ins, t, s, top):
        lanes, addr, lst = self._global_addresses(w, ins, top, 1)
        if lst:
            self.dram.bytes[addr] = self.R[ins.d.rd, w.slot, lanes]      # the low byte (an unsafe cast)
            self.bytes_stored += len(lst)
            self.dram.memory.touch()
        self._global(w, ins, t, s, top, lst, False)

    def _shared(self, w, ins, t, s, top, addr, writes_reg):
        deg = bank_conflict_degree(addr >> 2, self.config.shared_banks)
        passes = max(deg, 1)
        self.shared_passes += passes
        self.shared_conflict_passes += passes - 1
        occupancy = ins.ii * passes
        self.unit_free[s][SHM] = t + occupancy
        if writes_reg:
            r = ins.d.rd
            w.reg_ready[r] = t + occupancy - 1 + ins.latency
            w.reg_unit[r] = SHM
        top[0] += 1

    def _do_LDS(self, w, ins, t, s, top):
        lanes, addr = self._addresses(w, ins, top, 4)
        sh = w.block.shared
        self._check(w, ins, addr, 4, sh.size * 4, "shared")
        self.R[ins.d.rd, w.slot, lanes] = sh[addr >> 2]
        self._shared(w, ins, t, s, top, addr, True)

    def _do_STS(self, w, ins, t, s, top):
        lanes, addr = self._addresses(w, ins, top, 4)
        sh = w.block.shared
        self._check(w, ins, addr, 4, sh.size * 4, "shared")
        sh[addr >> 2] = self.R[ins.d.rd, w.slot, lanes]
        self._shared(w, ins, t, s, top, addr, False)

    # ------------------------------------------------------------ ends
    def _warp_done(self, w: Warp, t: int) -> None:
        if w.done:
            return
        self._segment(w)                    # its last values (the registers stay for inspection)
        w.done = True
        self._live_dirty = True
        w.ready = INF                       # never selected again (its slot frees with its block)
        w.done_cycle = max(w.done_cycle, t + 1, max(w.reg_ready))
        b = w.block
        b.live -= 1
        b.done_cycle = max(b.done_cycle, w.done_cycle)
        self.last_done_cycle = max(self.last_done_cycle, w.done_cycle)
        if self.gto_last[w.sched] is w:
            self.gto_last[w.sched] = None
        if b.live == 0:
            for x in b.warps:
                self.warps[x.slot] = None
            self.blocks.remove(b)
            self.blocks_done += 1
            if self.gpu is not None:
                self.gpu.block_finished(self, b, t + 1)
        else:
            self._check_barrier(b, t)

    # ------------------------------------------------------------ views
    def warp_states(self) -> list[tuple[int, int, int | None, int, str]]:
        """(block, warp, pc, active mask, state) of every resident warp, in slot order."""
        out = []
        for w in self.warps:
            if w is None:
                continue
            state = "barrier" if w.at_barrier else ("ready" if w.ready <= self.cycle else "waiting")
            out.append((w.block.index, w.wid, w.pc, w.stack[-1][2] if w.stack else 0, state))
        return out
