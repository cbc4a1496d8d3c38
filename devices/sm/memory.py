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
and streams of hits to an open row run at full bandwidth.

Shared memory: 32 banks of 4-byte words (bank = word address mod 32).  A warp's access is
served in as many passes as the largest number of *distinct* words any one bank is asked
for: lanes that read the same word share one pass (broadcast), so a conflict-free access
is one pass and a stride-2 word access two.
"""
from __future__ import annotations

import numpy as np

from devices.framebuffer import VideoMemory
from devices.sm.config import DRAMConfig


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
        self.channel_free = [0] * c.channels
        self.open_row = [[-1] * c.banks for _ in range(c.channels)]
        self.transactions = 0
        self.sectors = 0
        self.bytes_moved = 0
        self.row_hits = 0
        self.row_misses = 0
        self.busy_cycles = 0             # summed over channels

    @property
    def size(self) -> int:
        return int(self.bytes.size)

    def reset_counters(self) -> None:
        self.transactions = self.sectors = self.bytes_moved = self.row_hits = self.row_misses = 0
        self.busy_cycles = 0

    def counters(self) -> dict[str, int]:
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
        """Serve one line's ``n_sectors`` sectors arriving at cycle ``arrival``; the cycle its data is back."""
        c = self.config
        ch, bank, row = self.locate(line_addr)
        start = max(arrival, self.channel_free[ch])
        rows = self.open_row[ch]
        if rows[bank] == row:
            self.row_hits += 1
            penalty = 0
        else:
            self.row_misses += 1
            penalty = c.row_miss_cycles
            rows[bank] = row
        nbytes = n_sectors * c.sector_bytes
        transfer = -(-nbytes // c.bytes_per_cycle)
        end = start + penalty + transfer
        self.channel_free[ch] = end
        self.transactions += 1
        self.sectors += n_sectors
        self.bytes_moved += nbytes
        self.busy_cycles += penalty + transfer
        return end + c.base_latency

    def serve(self, lines, sectors, first_arrival: int) -> int:
        """Serve one warp access's lines in order, line ``k`` arriving at ``first_arrival + k``:
        ``transaction`` for each, in one loop; the cycle the last data is back."""
        c = self.config
        il, nch, rowb, nb = c.interleave_bytes, c.channels, c.row_bytes, c.banks
        sb, bpc, miss_cycles = c.sector_bytes, c.bytes_per_cycle, c.row_miss_cycles
        free, open_row = self.channel_free, self.open_row
        hits = busy = nsec = 0
        end = 0
        arrival = first_arrival
        if not isinstance(lines, list):
            lines, sectors = lines.tolist(), sectors.tolist()
        for addr, ns in zip(lines, sectors):
            chunk, within = divmod(addr, il)
            ch = chunk % nch
            row_index = ((chunk // nch) * il + within) // rowb
            bank = row_index % nb
            row = row_index // nb
            rows = open_row[ch]
            start = free[ch]
            if arrival > start:
                start = arrival
            transfer = -(-(ns * sb) // bpc)
            if rows[bank] == row:
                hits += 1
                d = transfer
            else:
                rows[bank] = row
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
