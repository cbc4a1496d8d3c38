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


def play_metafile(path, machine, speed: float | None = None, *, progress=None,
                  interpreter: Interpreter | None = None) -> PlayResult:
    """Replay the metafile at ``path`` into ``machine`` (an ``emulator.machine.Machine``).

    ``speed``: None (recorded speed), a factor > 0 (2.0 twice as fast), or ``math.inf``
    (as fast as possible).  ``progress(done_bytes, total_bytes, sim_ns)`` (optional) is
    called after every applied batch.  Returns a ``PlayResult``; the firmware's error
    replies (a GKS error number for an item) are in ``result.errors``, in item order."""
    if speed is None:
        speed = 1.0
    if isinstance(speed, bool) or not isinstance(speed, (int, float)) or not speed > 0 or math.isnan(speed):
        raise ValueError(f"speed {speed!r}: give a factor > 0 (1 is the recorded speed) or math.inf")
    reader = MetafileReader(path)
    interp = interpreter if interpreter is not None else Interpreter(machine)
    result = PlayResult(start_ns=int(machine.time_ns))
    result.end_ns = result.start_ns
    pending: list[int] = []                          # item indices in interp.pending, in order
    total = len(reader.data)

    def apply() -> None:
        replies = interp.apply()
        for index, reply in zip(pending, replies):
            error = reply_error(reply)
            if error is not None:
                result.errors.append((index, error))
        del pending[:len(replies)]
        result.end_ns = int(machine.time_ns)
        if progress is not None:
            progress(reader.pos, total, result.end_ns)

    try:
        for item in reader:
            if item.item_type in USER_ITEM_TYPES:       # WRITE ITEM TO GKSM's: the program's, not GKS's
                continue
            due = result.start_ns if math.isinf(speed) else result.start_ns + int(item.time_ns / speed)
            if due > machine.time_ns:
                if pending:
                    apply()
                if due > machine.time_ns:
                    machine.run_until(due)
            if len(interp.pending) >= MAX_PENDING:
                apply()
            if not interp.submit(item.payload):     # only a REQUEST waiting could hold the queue
                apply()
                interp.submit(item.payload)
            pending.append(item.index)
            result.items += 1
            result.recorded_ns = item.time_ns
    except MetafileError as e:
        if pending:
            apply()
        e.replayed = result
        raise
    if pending:
        apply()
    return result
