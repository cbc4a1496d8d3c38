"""The SMs' memory: DRAM channels with row buffers, the coalescer, and banked shared memory.

Global memory is a byte array shared by every SM (and, on the ``gpu`` board, by the raster
scan-out: it is a ``devices.framebuffer.VideoMemory``'s bytes).  A warp's access is
*coalesced*: the byte addresses of its active lanes are grouped into 128-byte lines, and
within a line into the 32-byte sectors touched; each line is one *transaction* to one DRAM
channel carrying only its sectors (Fermi-style uncached global access: the CUDA C
Programming Guide's "coalescing" rules for compute capability 2.x with L1 bypassed, 32-byte
segments).

DRAM timing: a line's channel is ``(addr // interleave) % channels``; inside the channel
its bank and row follow from the remaining address bits.  A channel serves transactions in
arrival order, one at a time: a transaction starts when the channel is free, pays
``row_miss_cycles`` if its bank has another row open, then holds the channel for
``ceil(bytes / bytes_per_cycle)`` cycles; its data arrives ``base_latency`` cycles after
the transfer ends.  So bandwidth (bytes per cycle per channel) and latency are separate,
and streams of hits to an open row run at full bandwidth.  A load is served when it issues
(its register waits for the data); a store is *posted* (``DRAM.post``: nothing waits for it)
and the posted stores are served together, in order, before anything reads the channels
(``DRAM.flush``, numpy over all their lines): the same cycles as serving each at once.

Shared memory: 32 banks of 4-byte words (bank = word address mod 32).  A warp's access is
served in as many passes as the largest number of *distinct* words any one bank is asked
for: lanes that read the same word share one pass (broadcast), so a conflict-free access
is one pass and a stride-2 word access two.
"""
from __future__ import annotations

import numpy as np

from devices.framebuffer import VideoMemory
from devices.sm.config import DRAMConfig


FLUSH_IN_PYTHON = 256      # posted addresses up to which ``flush`` serves them one access at a time


class SMMemoryFault(IndexError):
    """An access outside memory or not aligned to its size."""


class DRAM:
    """Global memory of the SMs: bytes (a ``VideoMemory``), channels, banks and their open rows."""

    def __init__(self, memory: VideoMemory | int, config: DRAMConfig = DRAMConfig()):
        self.memory = memory if isinstance(memory, VideoMemory) else VideoMemory(int(memory))
        if self.memory.size % 4:
            raise ValueError("global memory is whole 32-bit words")
        self.config = config
        self.bytes = self.memory.data
        self.words = self.memory.data.view("<u4")
        c = config
        self._free = [0] * c.channels                  # the cycle each channel is next free
        self._open = [-1] * (c.channels * c.banks)      # open row of bank b of channel ch: [ch * banks + b]
        # stores posted and not yet served (``post``): their byte addresses, end to end; each
        # access's address count and first arrival cycle
        self._post_addr: list[int] = []
        self._post_n: list[int] = []
        self._post_first: list[int] = []
        self.transactions = 0
        self.sectors = 0
        self.bytes_moved = 0
        self.row_hits = 0
        self.row_misses = 0
        self.busy_cycles = 0             # summed over channels

    @property
    def channel_free(self) -> list[int]:
        """The cycle each channel is next free (posted stores served first)."""
        self.flush()
        return self._free

    @property
    def open_row(self) -> list[list[int]]:
        """Per channel, the open row of each bank (-1: none); posted stores served first."""
        self.flush()
        nb = self.config.banks
        return [self._open[ch * nb:(ch + 1) * nb] for ch in range(self.config.channels)]

    @property
    def size(self) -> int:
        return int(self.bytes.size)

    def reset_counters(self) -> None:
        self.flush()                    # posted stores count where they were issued
        self.transactions = self.sectors = self.bytes_moved = self.row_hits = self.row_misses = 0
        self.busy_cycles = 0

    def counters(self) -> dict[str, int]:
        self.flush()
        return {"dram_transactions": self.transactions, "dram_sectors": self.sectors,
                "dram_bytes": self.bytes_moved, "dram_row_hits": self.row_hits,
                "dram_row_misses": self.row_misses, "dram_busy_cycles": self.busy_cycles}

    def locate(self, addr: int) -> tuple[int, int, int]:
        """(channel, bank, row) of byte address ``addr``."""
        c = self.config
        chunk, within = divmod(int(addr), c.interleave_bytes)
        channel = chunk % c.channels
        local = (chunk // c.channels) * c.interleave_bytes + within
        row_index = local // c.row_bytes
        return channel, row_index % c.banks, row_index // c.banks

    def transaction(self, line_addr: int, n_sectors: int, arrival: int) -> int:
        """Serve one line's ``n_sectors`` sectors arriving at cycle ``arrival``; the cycle its data is back.
        (The model written out once, line by line: ``serve`` and ``flush`` are tested against it.)"""
        c = self.config
        self.flush()
        ch, bank, row = self.locate(line_addr)
        start = max(arrival, self._free[ch])
        if self._open[ch * c.banks + bank] == row:
            self.row_hits += 1
            penalty = 0
        else:
            self.row_misses += 1
            penalty = c.row_miss_cycles
            self._open[ch * c.banks + bank] = row
        nbytes = n_sectors * c.sector_bytes
        transfer = -(-nbytes // c.bytes_per_cycle)
        end = start + penalty + transfer
        self._free[ch] = end
        self.transactions += 1
        self.sectors += n_sectors
        self.bytes_moved += nbytes
        self.busy_cycles += penalty + transfer
        return end + c.base_latency

    def serve(self, lines, sectors, first_arrival: int) -> int:
        """Serve one warp access's lines in order, line ``k`` arriving at ``first_arrival + k``:
        ``transaction`` for each, in one loop; the cycle the last data is back."""
        if self._post_n:
            self.flush()
        return self._serve(lines, sectors, first_arrival)

    def _serve(self, lines, sectors, first_arrival: int) -> int:
        c = self.config
        il, nch, rowb, nb = c.interleave_bytes, c.channels, c.row_bytes, c.banks
        sb, bpc, miss_cycles = c.sector_bytes, c.bytes_per_cycle, c.row_miss_cycles
        free, open_row = self._free, self._open
        hits = busy = nsec = 0
        end = 0
        arrival = first_arrival
        if not isinstance(lines, list):
            lines, sectors = lines.tolist(), sectors.tolist()
        for addr, ns in zip(lines, sectors):
            chunk, within = divmod(addr, il)
            ch = chunk % nch
            row_index = ((chunk // nch) * il + within) // rowb
            bank = ch * nb + row_index % nb
            row = row_index // nb
            start = free[ch]
            if arrival > start:
                start = arrival
            transfer = -(-(ns * sb) // bpc)
            if open_row[bank] == row:
                hits += 1
                d = transfer
            else:
                open_row[bank] = row
                d = miss_cycles + transfer
            e = start + d
            free[ch] = e
            if e > end:
                end = e
            busy += d
            nsec += ns
            arrival += 1
        n = len(lines)
        self.row_hits += hits
        self.row_misses += n - hits
        self.transactions += n
        self.sectors += nsec
        self.bytes_moved += nsec * sb
        self.busy_cycles += busy
        return end + c.base_latency


    # ------------------------------------------------------------ posted stores
    def post(self, addresses: list, first_arrival: int) -> None:
        """A warp's store to the byte ``addresses`` (a list; the access's lines arrive from
        ``first_arrival`` on, one a cycle, as in ``serve``): served later, by ``flush``.

        A store's data is in memory when it issues (the SM writes it); nothing waits for its
        transactions to be served -- only the channels' and banks' state (and the counters) carry
        them to the accesses after it.  So they are served in one go, in the order they were posted,
        before anything reads that state: a load's ``serve``, ``transaction``, ``counters``,
        ``channel_free``, ``open_row`` (the same cycles as serving each at once)."""
        self._post_addr.extend(addresses)
        self._post_n.append(len(addresses))
        self._post_first.append(first_arrival)

    def flush(self) -> None:
        """Serve the posted stores, in order: ``serve`` of each one's lines (coalesced, ascending),
        computed over all their lines at once.

        In posting order the lines of one bank are a run of hits and misses (a line hits when the
        line before it on its bank, or the bank's open row, is its row), and the lines of one
        channel follow ``e_k = max(a_k, e_(k-1)) + d_k`` (``a`` arrival, ``d`` row-miss penalty plus
        transfer, ``e_(-1)`` the channel's free cycle), whose solution is
        ``e_k = D_k + max(e_(-1), max_(j<=k) (a_j - D_(j-1)))`` with ``D`` the running sum of ``d``
        on that channel: a cumulative sum and a cumulative maximum per channel."""
        if not self._post_n:
            return
        c = self.config
        sb, per, lb = c.sector_bytes, c.line_bytes // c.sector_bytes, c.line_bytes
        if len(self._post_addr) <= FLUSH_IN_PYTHON:          # a few: numpy's set-up costs more
            addrs, k = self._post_addr, 0
            for n, first in zip(self._post_n, self._post_first):
                lines, sectors = coalesce_lists(addrs[k:k + n], lb, sb)
                self._serve(lines, sectors, first)
                k += n
            self._post_addr, self._post_n, self._post_first = [], [], []
            return
        addr = np.array(self._post_addr, dtype=np.int64)
        sizes = np.array(self._post_n, dtype=np.int64)
        firsts = np.array(self._post_first, dtype=np.int64)
        self._post_addr, self._post_n, self._post_first = [], [], []
        span = self.size // sb + 1
        req = np.repeat(np.arange(sizes.size, dtype=np.int64), sizes)
        key = req * span + addr // sb
        key.sort()                                      # each access's sectors, ascending, access by access
        if key.size > 1:
            keep = np.empty(key.size, dtype=bool)
            keep[0] = True
            np.not_equal(key[1:], key[:-1], out=keep[1:])
            key = key[keep]
        r, sec = np.divmod(key, span)
        line = sec // per
        new = np.ones(key.size, dtype=bool)
        new[1:] = (line[1:] != line[:-1]) | (r[1:] != r[:-1])
        starts = np.flatnonzero(new)
        n = starts.size
        ns = np.diff(np.append(starts, key.size))       # sectors per line
        lr = r[starts]
        idx = np.arange(n, dtype=np.int64)
        first_new = np.ones(n, dtype=bool)
        first_new[1:] = lr[1:] != lr[:-1]
        arrival = firsts[lr] + idx - np.maximum.accumulate(np.where(first_new, idx, 0))
        chunk, within = np.divmod(line[starts] * lb, c.interleave_bytes)
        ch = chunk % c.channels
        row_index = ((chunk // c.channels) * c.interleave_bytes + within) // c.row_bytes
        bank = ch * c.banks + row_index % c.banks
        row = row_index // c.banks
        # row-buffer hits: each line against the line before it on its bank
        small = np.int16 if c.channels * c.banks < (1 << 15) else np.int64      # (a radix sort)
        o = np.argsort(bank.astype(small), kind="stable")
        bs, rs = bank[o], row[o]
        head = np.ones(n, dtype=bool)
        head[1:] = bs[1:] != bs[:-1]
        tail = np.ones(n, dtype=bool)
        tail[:-1] = head[1:]
        open_rows = np.array(self._open, dtype=np.int64)
        prev = np.empty(n, dtype=np.int64)
        prev[1:] = rs[:-1]
        prev[head] = open_rows[bs[head]]
        hit = np.empty(n, dtype=bool)
        hit[o] = prev == rs
        open_rows[bs[tail]] = rs[tail]
        d = -(-(ns * sb) // c.bytes_per_cycle) + np.where(hit, 0, c.row_miss_cycles)
        # the channels: e = D + max(free, cummax(a - D + d)) per channel
        o = np.argsort(ch.astype(small), kind="stable")
        cs, ds, a_s = ch[o], d[o], arrival[o]
        head = np.ones(n, dtype=bool)
        head[1:] = cs[1:] != cs[:-1]
        tail = np.ones(n, dtype=bool)
        tail[:-1] = head[1:]
        D = np.cumsum(ds)
        D -= np.maximum.accumulate(np.where(head, D - ds, 0))     # D is non-decreasing: d >= 1
        x = a_s - D + ds
        group = np.cumsum(head) - 1
        big = int(x.max() - x.min()) + 1
        x += group * big                                    # a cumulative maximum that restarts per channel
        cm = np.maximum.accumulate(x) - group * big
        e = D + np.maximum(np.array(self._free, dtype=np.int64)[cs], cm)
        free = self._free
        for k, v in zip(cs[tail].tolist(), e[tail].tolist()):
            free[k] = v
        self._open = open_rows.tolist()
        h = int(hit.sum())
        self.row_hits += h
        self.row_misses += n - h
        self.transactions += n
        self.sectors += int(key.size)
        self.bytes_moved += int(key.size) * sb
        self.busy_cycles += int(d.sum())


def coalesce_lists(addresses: list, line_bytes: int = 128, sector_bytes: int = 32) -> tuple[list, list]:
    """``coalesce`` of a Python list of byte addresses (one warp's: a few dozen, where plain Python
    beats numpy's call overhead): (line addresses ascending, sectors per line) as lists."""
    lines: list[int] = []
    counts: list[int] = []
    per = line_bytes // sector_bytes
    last = -1
    for sec in sorted({a // sector_bytes for a in addresses}):
        line = sec // per
        if line == last:
            counts[-1] += 1
        else:
            lines.append(line * line_bytes)
            counts.append(1)
            last = line
    return lines, counts


def coalesce(addresses: np.ndarray, line_bytes: int = 128, sector_bytes: int = 32):
    """Group byte addresses into lines: (line addresses ascending, sectors touched per line)."""
    a = np.asarray(addresses, dtype=np.int64)
    if a.size == 0:
        e = np.zeros(0, dtype=np.int64)
        return e, e
    s = a // sector_bytes
    lo, hi = int(s.min()), int(s.max())
    if hi - lo < 256:                        # a compact access: count sectors without sorting
        sectors = np.flatnonzero(np.bincount(s - lo, minlength=hi - lo + 1)) + lo
    else:
        sectors = np.unique(s)
    lines = sectors * sector_bytes // line_bytes
    if lines[0] == lines[-1]:                # one line (a coalesced warp)
        return lines[:1] * line_bytes, np.array([lines.size], dtype=np.int64)
    new = np.empty(lines.size, dtype=bool)
    new[0] = True
    np.not_equal(lines[1:], lines[:-1], out=new[1:])
    starts = np.flatnonzero(new)
    ends = np.empty_like(starts)
    ends[:-1] = starts[1:]
    ends[-1] = lines.size
    return lines[starts] * line_bytes, ends - starts


def bank_conflict_degree(word_addresses: np.ndarray, banks: int = 32) -> int:
    """Passes a shared-memory access needs: the most distinct words asked of one bank (0 if none)."""
    w = np.unique(np.asarray(word_addresses, dtype=np.int64))
    if w.size == 0:
        return 0
    return int(np.bincount(w % banks, minlength=banks).max())
