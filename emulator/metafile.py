"""Replay a GKS metafile into an emulated machine (``afterglow play FILE.gksm --device D``).

A metafile (``emulator.gks.metafile``; written by a workstation of category MO) holds the
COMMAND payloads GKS sent, each with its simulated time (when it reaches a workstation over
the MO's line; a version 1 file: the host's wall clock).  ``play_metafile`` gives
them to the workstation firmware's interpreter in-process (``firmware.interpreter``), the
way ``emulator.workstation`` gives it what arrives over a line, and applies them at the
machine's refresh sync: the display file is the one a live session on a line would build,
word for word, on whatever device the machine is.

Times: item ``k`` recorded at ``t_k`` ns of simulated time is given to the firmware at
simulated time ``start + t_k / speed`` (``speed=None`` is 1.0, the recorded speed);
``speed=math.inf`` gives every item at once (as fast as possible, in batches of
``firmware.interpreter.MAX_PENDING``).  The machine is run on to each item's time.

A metafile that breaks (truncated, or an item whose CRC does not match) raises
``MetafileError`` (GKS 163, naming the item and its byte offset) after every item before
it has been applied; ``error.replayed`` is the ``PlayResult`` of those.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

from emulator.gks.metafile import USER_ITEM_TYPES, MetafileError, MetafileReader, reply_error
from firmware.interpreter import MAX_PENDING, Interpreter


@dataclass
class PlayResult:
    items: int = 0                                   # items given to the firmware
    start_ns: int = 0                                # simulated time the replay began
    end_ns: int = 0                                  # simulated time after the last item was applied
    recorded_ns: int = 0                             # the last item's recorded time
    errors: list = field(default_factory=list)       # (item index, GKSError) the firmware replied


class MetafilePlayer:
    """A metafile replayed into ``machine`` as simulated time passes.

    ``run_until(t_ns)`` gives the firmware every item due by ``t_ns`` (each at its own time) and
    runs the machine to ``t_ns``; ``step(ns)`` is the same ``ns`` on from now (the window's
    runner for ``play --window``: the window's pacing moves simulated time, the player hands
    each item over when it is due); ``run()`` plays the whole file.  Memory is bounded: items are
    read one at a time and at most ``MAX_PENDING`` wait for the firmware.

    Where the file breaks, ``error`` holds the ``MetafileError`` (every item before it has been
    applied) and no more items come; ``run()`` raises it."""

    def __init__(self, path, machine, speed: float | None = None, *, progress=None,
                 interpreter: Interpreter | None = None):
        if speed is None:
            speed = 1.0
        if isinstance(speed, bool) or not isinstance(speed, (int, float)) or not speed > 0 or math.isnan(speed):
            raise ValueError(f"speed {speed!r}: give a factor > 0 (1 is the recorded speed) or math.inf")
        self.speed = speed
        self.machine = machine
        self.reader = MetafileReader(path)
        self.interp = interpreter if interpreter is not None else Interpreter(machine)
        self.result = PlayResult(start_ns=int(machine.time_ns))
        self.result.end_ns = self.result.start_ns
        self.progress = progress
        self.error: MetafileError | None = None
        self.finished = False                        # every item given (or the file broke)
        self._pending: list[int] = []                # item indices in interp.pending, in order
        self._next = None                            # the next item, read but not yet due

    @property
    def total_bytes(self) -> int:
        return len(self.reader.data)

    def _due_ns(self, item) -> int:
        if math.isinf(self.speed):
            return self.result.start_ns
        return self.result.start_ns + int(item.time_ns / self.speed)

    def _apply(self) -> None:
        replies = self.interp.apply()
        for index, reply in zip(self._pending, replies):
            error = reply_error(reply)
            if error is not None:
                self.result.errors.append((index, error))
        del self._pending[:len(replies)]
        self.result.end_ns = int(self.machine.time_ns)
        if self.progress is not None:
            self.progress(self.reader.pos, self.total_bytes, self.result.end_ns)

    def _peek(self):
        """The next item that is no user item (None at the end, or where the file breaks)."""
        while self._next is None and not self.finished:
            try:
                item = self.reader.next_item()
            except MetafileError as e:
                self.error = e
                self.finished = True
                return None
            if item is None:
                self.finished = True
            elif item.item_type not in USER_ITEM_TYPES:     # WRITE ITEM TO GKSM's: the program's, not GKS's
                self._next = item
        return self._next

    def run_until(self, t_ns: int | None = None) -> None:
        """Give every item due by ``t_ns`` (None: every item) and run the machine on to ``t_ns``."""
        m = self.machine
        while True:
            item = self._peek()
            if item is None:
                break
            due = self._due_ns(item)
            if t_ns is not None and due > t_ns:
                break
            if due > m.time_ns:
                if self._pending:
                    self._apply()
                if due > m.time_ns:
                    m.run_until(due)
            if len(self.interp.pending) >= MAX_PENDING:
                self._apply()
            if not self.interp.submit(item.payload):    # only a REQUEST waiting could hold the queue
                self._apply()
                self.interp.submit(item.payload)
            self._pending.append(item.index)
            self._next = None
            self.result.items += 1
            self.result.recorded_ns = item.time_ns
        if self._pending:
            self._apply()
        if t_ns is not None and t_ns > m.time_ns:
            m.run_until(t_ns)

    def step(self, ns: int) -> None:
        """``ns`` of simulated time on from the machine's now (a window's runner)."""
        self.run_until(int(self.machine.time_ns) + int(ns))

    def run(self) -> PlayResult:
        """The whole file; raises its ``MetafileError`` (``.replayed``: what was applied) where it breaks."""
        self.run_until(None)
        if self.error is not None:
            self.error.replayed = self.result
            raise self.error
        return self.result


def play_metafile(path, machine, speed: float | None = None, *, progress=None,
                  interpreter: Interpreter | None = None) -> PlayResult:
    """Replay the metafile at ``path`` into ``machine`` (an ``emulator.machine.Machine``).

    ``speed``: None (recorded speed), a factor > 0 (2.0 twice as fast), or ``math.inf``
    (as fast as possible).  ``progress(done_bytes, total_bytes, sim_ns)`` (optional) is
    called after every applied batch.  Returns a ``PlayResult``; the firmware's error
    replies (a GKS error number for an item) are in ``result.errors``, in item order."""
    return MetafilePlayer(path, machine, speed, progress=progress, interpreter=interpreter).run()
