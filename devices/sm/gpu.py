"""Several SMs over one DRAM: kernel launch, the block scheduler, the global cycle order.

A launch is a 1-D grid of ``grid`` blocks of ``block`` threads; ``params`` (32-bit words)
are the constant bank every thread reads with ``LDC``.  Blocks go to the SMs breadth
first (block 0 to SM 0, block 1 to SM 1, ...) while they fit (warp slots, block slots,
shared memory); when a block finishes, the next waiting block takes its place on the same
SM the cycle after.

The SMs advance in global cycle order: the SM with the earliest next cycle runs that
cycle (ties: the lower SM number), so their DRAM requests reach the shared channels in
time order and the same inputs give the same cycles, every run.
"""
from __future__ import annotations

import heapq
from operator import itemgetter
from dataclasses import dataclass, field

import numpy as np

from devices.framebuffer import VideoMemory
from devices.sm.config import SMConfig
from devices.sm.core import SM, SMFault, decode_kernel
from devices.sm.memory import DRAM


@dataclass
class Launch:
    kernel: object
    code: list
    grid: int
    block_threads: int
    params: np.ndarray
    shared_words: int
    start_cycle: int
    next_block: int = 0


@dataclass
class LaunchResult:
    cycles: int
    start_cycle: int
    end_cycle: int
    counters: dict = field(default_factory=dict)

    @property
    def ipc(self) -> float:
        return self.counters.get("issued", 0) / max(self.cycles, 1)


class GPU:
    """``n_sms`` streaming multiprocessors sharing the DRAM ``memory`` (bytes, or a ``VideoMemory``)."""

    def __init__(self, config: SMConfig = SMConfig(), n_sms: int = 1, memory: VideoMemory | int = 1 << 20):
        if n_sms < 1:
            raise ValueError("a GPU has at least one SM")
        self.config = config
        self.dram = DRAM(memory, config.dram)
        self.sms = [SM(i, config, self.dram, self) for i in range(n_sms)]
        self.cycle = 0
        self.now = 0                    # the next cycle ``step_cycle`` runs
        self.launch: Launch | None = None
        self.launches = 0
        self.kernel_cycles = 0
        self._heap: list[tuple[int, int]] = []
        self._decoded: dict[int, tuple[object, list]] = {}
        # run: each SM runs ahead over the cycles that touch nothing outside it (SM.advance);
        # False: one SM cycle per step of the global order, as ``step`` does (the same cycles)
        self.fast = True

    # ------------------------------------------------------------ launch
    def start(self, kernel, grid: int, block: int, params=(), shared_bytes: int = 0) -> Launch:
        """Make a launch ready to run (``step`` / ``run``); the previous one must have finished."""
        if self.running:
            raise SMFault("a kernel is still running")
        c = self.config
        grid, block = int(grid), int(block)
        warps = -(-block // c.warp_size)
        if grid < 1 or block < 1 or warps > c.max_warps:
            raise ValueError(f"grid {grid} x block {block}: need 1.. blocks of 1..{c.max_warps * c.warp_size} threads")
        if shared_bytes < 0 or shared_bytes > c.shared_bytes or shared_bytes % 4:
            raise ValueError(f"shared memory per block is whole words up to {c.shared_bytes} bytes")
        p = np.asarray([int(v) & 0xFFFFFFFF for v in params], dtype=np.uint32)
        if p.size > c.constant_words:
            raise ValueError(f"at most {c.constant_words} parameter words")
        key = id(kernel)
        cached = self._decoded.get(key)
        if cached is None or cached[0] is not kernel:
            cached = (kernel, decode_kernel(kernel.words, c))
            self._decoded[key] = cached
        code = cached[1]
        launch = Launch(kernel, code, grid, block, p, shared_bytes // 4, self.cycle)
        self.launch = launch
        self.launches += 1
        for sm in self.sms:
            sm.code = code
            sm.constants[:] = 0
            sm.constants[:p.size] = p
        progress = True
        while launch.next_block < grid and progress:
            progress = False
            for sm in self.sms:
                if launch.next_block < grid and sm.can_take(warps, launch.shared_words):
                    sm.launch_block(launch, launch.next_block, self.cycle)
                    launch.next_block += 1
                    progress = True
        self._heap = [(self.cycle, sm.sm_id) for sm in self.sms if sm.busy]
        heapq.heapify(self._heap)
        self.now = self.cycle
        return launch

    def block_finished(self, sm: SM, block, cycle: int) -> None:
        """An SM's block is done: give that SM the next waiting blocks that fit."""
        launch = self.launch
        warps = -(-launch.block_threads // self.config.warp_size)
        while launch.next_block < launch.grid and sm.can_take(warps, launch.shared_words):
            sm.launch_block(launch, launch.next_block, cycle)
            launch.next_block += 1

    @property
    def running(self) -> bool:
        return bool(self._heap)

    # ------------------------------------------------------------ running
    def step(self) -> int | None:
        """Run one SM cycle (the earliest SM's next cycle); that cycle, or None when the launch is done."""
        if not self._heap:
            return None
        t, i = heapq.heappop(self._heap)
        with np.errstate(all="ignore"):
            nxt = self.sms[i].step(t)
        if nxt is not None:
            heapq.heappush(self._heap, (nxt, i))
        self.cycle = max(self.cycle, t)
        if not self._heap:
            self._finish()
        return t

    def step_cycle(self) -> int | None:
        """Run one cycle of the SMs' clock, ``now``: every SM's work at that cycle (an SM whose warps
        all wait does nothing: a stall cycle), then ``now`` moves on by one.  The cycle run, or None
        when no launch is running.  Stall cycles are counted when the SM finds it cannot issue,
        for the whole wait at once (as ``step`` counts them)."""
        if not self._heap:
            return None
        c = self.now
        while self._heap and self._heap[0][0] <= c:
            self.step()
        self.now = max(self.now, c + 1)
        return c

    def run(self, max_cycles: int = 50_000_000) -> LaunchResult:
        """Run the launch to its end; its cycles and counters."""
        launch = self.launch
        if launch is None:
            raise SMFault("nothing launched")
        limit = launch.start_cycle + int(max_cycles)
        heap = self._heap
        sms = self.sms
        pop, push = heapq.heappop, heapq.heappush
        trace = sms[0].trace
        mark = len(trace) if trace is not None else 0
        with np.errstate(all="ignore"):
            while heap:
                t, i = pop(heap)
                if t > limit:
                    heap.clear()
                    raise SMFault(f"runaway kernel: still running after {max_cycles} cycles")
                nxt = sms[i].advance(t, limit, heap[0] if heap else None) if self.fast else sms[i].step(t)
                if nxt is not None:
                    push(heap, (nxt, i))
            if self.fast and trace is not None and len(sms) > 1:
                # SMs run ahead of each other over cycles that stay inside them: put the
                # issues back in global cycle order (SM number within a cycle), as ``step`` records them
                trace[mark:] = sorted(trace[mark:], key=itemgetter(0, 1))
            self._finish()
        return self.result

    def _finish(self) -> None:
        for sm in self.sms:
            sm.flush()
        launch = self.launch
        end = max([launch.start_cycle] + [sm.last_done_cycle for sm in self.sms])
        self.cycle = max(self.cycle, end)
        self.now = max(self.now, self.cycle)
        self.kernel_cycles += end - launch.start_cycle
        self.result = LaunchResult(end - launch.start_cycle, launch.start_cycle, end, self.counters())

    def launch_kernel(self, kernel, grid: int, block: int, params=(), shared_bytes: int = 0,
                      max_cycles: int = 50_000_000) -> LaunchResult:
        """``start`` then ``run``: one kernel launch to completion, counters for that launch only."""
        self.begin(kernel, grid, block, params, shared_bytes)
        return self.run(max_cycles)

    def begin(self, kernel, grid: int, block: int, params=(), shared_bytes: int = 0) -> Launch:
        """``start`` with the counters zeroed: a launch whose cycles ``step`` / ``step_cycle`` / ``run``
        then run (``launch_kernel`` without the run: the window's single step)."""
        if self.running:
            raise SMFault("a kernel is still running")
        for sm in self.sms:
            sm.reset_counters()
            sm.last_done_cycle = self.cycle
        self.dram.reset_counters()
        return self.start(kernel, grid, block, params, shared_bytes)

    # ------------------------------------------------------------ counters
    def counters(self) -> dict[str, int]:
        out: dict[str, int] = {}
        for sm in self.sms:
            for k, v in sm.counters().items():
                out[k] = out.get(k, 0) + v
        out.update(self.dram.counters())
        return out

    def trace_on(self) -> list:
        """Record (cycle, SM, block, warp, pc, mask) of every issue from now on; the shared list."""
        t: list = []
        for sm in self.sms:
            sm.trace = t
        return t
