"""Frame replay: a refresh frame recorded once and replayed while display memory is unchanged.

The processor records each frame of the refresh program as a *trace* --
per-instruction end times and register snapshots, plus every beam sample of the
frame as numpy arrays.  When the next frame starts in the same state with display
memory unchanged (its ``generation``), the trace is replayed instead of re-executed:
beam samples are handed to the CRT in bulk, and registers are looked up at the
instant asked for (``searchsorted`` on the instruction start times).  Any write to
display memory ends the replay at the current instruction (``_leave_replay``).

Records come in blocks: instructions executed one at a time (``_ScalarBlock``, a
register snapshot each) or straight-line runs executed in bulk (``_BulkBlock``,
registers as numpy columns).
"""
from __future__ import annotations

import numpy as np

from devices.random_scan.sampling import BandedSlice, PendingSlice, band_slices


class _ScalarBlock:
    """Trace records of instructions executed one at a time: one register snapshot each."""

    __slots__ = ("start_rel", "end_rel", "states", "motions", "switches", "words")

    def __init__(self):
        self.start_rel: list[int] = []
        self.end_rel: list[int] = []
        self.states: list[tuple] = []
        self.motions: list = []
        self.switches: list[int] = []       # colour switches since the frame entry, after each
        self.words: list[int] = []          # words fetched since the frame entry, after each

    def __len__(self) -> int:
        return len(self.states)

    def arrays(self):
        has_motion = np.fromiter((m is not None for m in self.motions), dtype=bool, count=len(self.motions))
        return (np.asarray(self.start_rel, dtype=np.int64), np.asarray(self.end_rel, dtype=np.int64),
                np.asarray(self.switches, dtype=np.int64), has_motion, np.asarray(self.words, dtype=np.int64))

    def state(self, i: int) -> tuple:
        return self.states[i]

    def motion(self, i: int):
        return self.motions[i]


class _BulkBlock:
    """Trace records of a straight-line run executed in bulk: registers as columns (numpy arrays);
    a snapshot tuple is made only when one is asked for."""

    __slots__ = ("start_rel", "end_rel", "switches", "has_motion", "template", "columns", "motion_cols", "words",
                 "paths")

    def __init__(self, start_rel, end_rel, switches, has_motion, template, columns, motion_cols, words,
                 paths=None):
        self.start_rel = start_rel
        self.end_rel = end_rel
        self.switches = switches
        self.words = words                  # words fetched since the frame entry, after each
        self.has_motion = has_motion
        self.template = template            # the registers a straight-line run does not change
        self.columns = columns              # (position in _STATE_FIELDS, array) of those it does
        self.motion_cols = motion_cols      # t0, t1 (frame-relative), x0, y0, x1, y1, beam on
        self.paths = paths or {}            # curves: index -> CurvePath (the records' 8th element)

    def __len__(self) -> int:
        return len(self.start_rel)

    def arrays(self):
        return self.start_rel, self.end_rel, self.switches, self.has_motion, self.words

    def state(self, i: int) -> tuple:
        s = list(self.template)
        for pos, col in self.columns:
            s[pos] = int(col[i])
        return tuple(s)

    def motion(self, i: int):
        if not self.has_motion[i]:
            return None
        t0, t1, x0, y0, x1, y1, on = (int(c[i]) for c in self.motion_cols)
        path = self.paths.get(i)
        return (t0, t1, x0, y0, x1, y1, bool(on)) + (() if path is None else (path,))


class _FrameTrace:
    """One recorded frame: from an entry state to END_FRAME (or HALT/fault).

    Records come in blocks (instructions executed one at a time, or straight-line
    runs executed in bulk); ``finish`` joins their times into arrays, so that the
    instruction running at an instant is found by ``searchsorted``.
    """

    __slots__ = ("generation", "entry", "blocks", "n", "start_arr", "end_arr", "switch_arr", "words_arr",
                 "motion_idx", "block_off", "samples", "ends_with_sync", "cycles", "kept_samples",
                 "banded")

    def __init__(self, generation, entry):
        self.generation = generation
        self.entry = entry
        self.blocks: list = []
        self.n = 0                          # instructions recorded
        self.start_arr = None
        self.end_arr = None
        self.switch_arr = None
        self.words_arr = None
        self.motion_idx = None              # index of the last instruction with a beam motion, <= i
        self.block_off = None
        self.samples = None             # the frame's beam: sample chunks and rows (times relative)
        self.kept_samples = 0           # samples in ``samples`` (bounded: REPLAY_SAMPLE_BUDGET)
        self.banded = False             # ``samples`` made ready for replay (``_ready_for_replay``)
        self.ends_with_sync = False
        self.cycles = 0

    def add_scalar(self, start_rel, end_rel, state, motion, switches, words) -> None:
        blocks = self.blocks
        if not blocks or not isinstance(blocks[-1], _ScalarBlock):
            blocks.append(_ScalarBlock())
        b = blocks[-1]
        b.start_rel.append(start_rel)
        b.end_rel.append(end_rel)
        b.states.append(state)
        b.motions.append(motion)
        b.switches.append(switches)
        b.words.append(words)
        self.n += 1

    def add_bulk(self, block: _BulkBlock) -> None:
        self.blocks.append(block)
        self.n += len(block)

    def finish(self, cycle_ns: int) -> None:
        parts = [b.arrays() for b in self.blocks]
        if parts:
            start, end, switches, has, words = (np.concatenate(a) for a in zip(*parts))
        else:
            start = end = switches = words = np.zeros(0, dtype=np.int64)
            has = np.zeros(0, dtype=bool)
        self.start_arr, self.end_arr, self.switch_arr, self.words_arr = start, end, switches, words
        idx = np.where(has, np.arange(len(has)), -1)
        self.motion_idx = np.maximum.accumulate(idx) if len(idx) else idx
        self.block_off = np.cumsum([0] + [len(b) for b in self.blocks[:-1]]).astype(np.int64)
        self.cycles = int(end[-1]) // cycle_ns if len(end) else 0

    def _block(self, i: int):
        k = int(np.searchsorted(self.block_off, i, side="right")) - 1
        return self.blocks[k], i - int(self.block_off[k])

    def state(self, i: int) -> tuple:
        b, j = self._block(i)
        return b.state(j)

    def last_motion(self, i: int):
        """The beam motion of the last instruction up to ``i`` that moved the beam (None if none)."""
        j = int(self.motion_idx[i])
        if j < 0:
            return None
        b, k = self._block(j)
        return b.motion(k)


class FrameReplay:
    """Recording and replaying frames (mixed into ``RandomScanProcessor``)."""

    def _start_trace(self) -> None:
        self._frame_entry = self.state()
        self._entry_switches = self.colour_switches
        self._entry_words = self.words_fetched
        entry = (self.memory.generation, self._frame_entry)
        cached = self._traces.get(entry) if self.replay_frames else None
        if cached is not None:
            self._replay = cached
            self._replay_t0 = self.busy_until_ns
            self._replay_cycles0 = self.cycles
            self._replay_switches0 = self.colour_switches
            self._replay_instr0 = self.instructions
            self._replay_words0 = self.words_fetched
            self._trace = None
            if not cached.banded:
                self._ready_for_replay(cached)
            self._queue_samples(cached.samples, self._replay_t0)
        else:
            self._replay = None
            self._trace = _FrameTrace(self.memory.generation, entry) if self.replay_frames else None

    def _replay_until(self, t_ns: int) -> None:
        """Advance through the replayed frame: to its end if that is before ``t_ns``."""
        tr = self._replay
        end_abs = self._replay_t0 + tr.cycles * self.timing.cycle_ns
        if end_abs <= t_ns:
            self._replay_goto(tr.n)
            self._replay = None
            if tr.ends_with_sync:
                self.frames += 1
                self.waiting_sync = True
            else:
                self._start_trace()
        else:
            self._replay_goto(self._replay_index(t_ns))
            self.busy_until_ns = max(self.busy_until_ns, t_ns)

    def _replay_index(self, t_ns: int) -> int:
        """Number of recorded instructions that have started before ``t_ns``."""
        rel = t_ns - self._replay_t0
        return int(np.searchsorted(self._replay.start_arr, rel, side="left"))

    def _replay_goto(self, idx: int) -> None:
        """Registers, counters and beam as after the first ``idx`` instructions of the replayed frame."""
        tr = self._replay
        self.instructions = self._replay_instr0 + idx
        if idx:
            end_rel = int(tr.end_arr[idx - 1])
            self.cycles = self._replay_cycles0 + end_rel // self.timing.cycle_ns
            self.colour_switches = self._replay_switches0 + int(tr.switch_arr[idx - 1])
            self.words_fetched = self._replay_words0 + int(tr.words_arr[idx - 1])
            self._set_state(tr.state(idx - 1))
            self.busy_until_ns = self._replay_t0 + end_rel
            m = tr.last_motion(idx - 1)
            if m is not None:       # times frame-relative; a curve's path (8th element) is time-relative
                self._last_motion = (m[0] + self._replay_t0, m[1] + self._replay_t0) + m[2:]
        else:
            self.cycles = self._replay_cycles0
            self.colour_switches = self._replay_switches0
            self.words_fetched = self._replay_words0
            self._set_state(tr.entry[1])
            self.busy_until_ns = self._replay_t0

    def _leave_replay(self) -> None:
        """Display memory changed mid-frame: continue by executing from the current instruction."""
        t = max(self.time_ns, self.busy_until_ns)
        self._replay_goto(self._replay_index(t))
        # drop queued beam of instructions that will now be executed afresh
        busy = self.busy_until_ns
        kept = []
        for chunk in self._pending:
            if isinstance(chunk, PendingSlice):
                chunk.i1 = chunk.cut(busy)
                if len(chunk):
                    kept.append(chunk)
                continue
            if not isinstance(chunk, tuple):
                # rows not yet sampled: those finished by now stay rows; one under way is sampled
                done = chunk[:, 5] <= busy
                if done.any():
                    kept.append(chunk[done])
                across = (chunk[:, 4] <= busy) & ~done
                if not across.any():
                    continue
                chunk = self._sample(chunk[across])
            keep = chunk[2] <= busy
            if keep.all():
                kept.append(chunk)
            elif keep.any():
                kept.append(tuple(a[keep] for a in chunk))
        self._pending = kept
        self._pending_samples = sum(len(c[0]) if isinstance(c, tuple) else len(c)
                                    for c in kept if not isinstance(c, np.ndarray))
        self._replay = None
        self._trace = None      # a frame entered mid-way is not cacheable

    def _record(self, start: int, end: int, motion) -> None:
        tr = self._trace
        if tr is None:
            return
        if tr.n >= self.MAX_TRACE:
            self._trace = None
            return
        base = self._frame_start_ns
        if motion is not None:
            motion = (motion[0] - base, motion[1] - base) + motion[2:]
        tr.add_scalar(start - base, end - base, self.state(), motion, self.colour_switches - self._entry_switches,
                      self.words_fetched - self._entry_words)

    def _finish_trace(self, ends_with_sync: bool, samples) -> None:
        tr = self._trace
        if tr is None:
            return
        self._trace = None
        # the budget of kept samples (sampling.REPLAY_SAMPLE_BUDGET): rows cost little, samples much
        kept = sum(len(c[0]) for c in samples or () if isinstance(c, tuple))
        if kept > self.REPLAY_SAMPLE_BUDGET:
            return                      # too big to keep: the frame is executed again next time
        tr.ends_with_sync = ends_with_sync
        tr.finish(self.timing.cycle_ns)
        tr.samples = samples
        tr.kept_samples = kept
        if len(self._traces) > 8 or kept + sum(t.kept_samples for t in self._traces.values()) \
                > self.REPLAY_SAMPLE_BUDGET:
            self._traces.clear()
        self._traces[tr.entry] = tr

    def _ready_for_replay(self, tr) -> None:
        """First replay of a frame: its beam becomes samples all made (rows too, within the budget
        of kept samples), in time slices of a batch each, in band order for the tube's scatter
        (``sampling.band_slices``); a frame over the budget keeps its rows, sampled on each replay."""
        tr.banded = True
        chunks = tr.samples
        if not chunks:
            return
        rows = [c for c in chunks if not isinstance(c, tuple)]
        extra = sum(int(self._sample_counts(r)[0].sum()) for r in rows)
        others = sum(t.kept_samples for t in self._traces.values() if t is not tr)
        if rows and tr.kept_samples + extra + others > self.REPLAY_SAMPLE_BUDGET:
            return
        parts = [c if isinstance(c, tuple) else self._sample(c) for c in chunks]
        whole = parts[0] if len(parts) == 1 else tuple(np.concatenate(a) for a in zip(*parts))
        tr.samples = band_slices(whole, self.crt, self.SAMPLE_BATCH) if self.crt is not None else [whole]
        tr.kept_samples += extra

    def _queue_samples(self, samples, t0: int) -> None:
        """Queue a recorded frame's samples (chunks, times relative to the frame) from ``t0``."""
        for chunk in samples or ():
            if isinstance(chunk, BandedSlice):
                self._pending.append(PendingSlice(chunk, t0))
                self._pending_samples += len(chunk)
            elif isinstance(chunk, tuple):
                x, y, t, e, blink, colour, tag = chunk
                self._append_pending((x, y, t + t0, e, blink, colour, tag))
            else:
                rows = chunk.copy()
                rows[:, 4:6] += t0
                self._pending.append(rows)
