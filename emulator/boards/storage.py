"""The storage-tube board: a DVST keeps what the display processor writes, with no refresh.

The display processor runs the display file in single pass, writing vectors
into the storage target (``StorageTube.write_vectors``); the firmware
(``firmware.dvst.StorageTubeFirmware``) draws new output once and, for a
change that takes something away, erases the whole screen and redraws.
"""
from __future__ import annotations

from contextlib import contextmanager

from devices.random_scan import StorageTubeWriter
from devices.storage_tube import StorageTube
from emulator.boards.vector import VectorBoard
from firmware.dvst import DVST_TIMING, StorageTubeFirmware


class StorageTubeBoard(VectorBoard):
    """A Tektronix-style direct-view storage tube behind a single-pass display processor."""

    default_timing = DVST_TIMING
    single_pass = True
    tube_phosphor = "P1 storage target"

    def __init__(self, device: str, ws_type: int, **kw):
        super().__init__(device, ws_type, **kw)
        self.firmware = StorageTubeFirmware(self.display_file, self.processor, self.crt)

    def make_tube(self, width: int, height: int, phosphor: str):
        return StorageTube(width=width, height=height)

    def make_sink(self, tube):
        return StorageTubeWriter(tube)          # whole vectors into the storage target

    def run_until(self, t_ns: int) -> None:
        self.firmware.run_until(int(t_ns))

    @contextmanager
    def at_sync(self):
        """A storage tube has no refresh: wait only while the controller is drawing."""
        p = self.processor
        self.firmware.finish_drawing(max(p.time_ns, p.busy_until_ns) + 60 * p.timing.refresh_period_ns)
        yield self.display_file

    @property
    def settled(self) -> bool:
        """Nothing queued, no erase running or waiting, the display processor done drawing."""
        return self.firmware.idle

    def settle(self, limit_ns: int) -> bool:
        self.firmware.run_to_idle(int(limit_ns))
        if not self.firmware.idle and self.time_ns < limit_ns:
            self.run_until(int(limit_ns))           # still erasing or drawing at the limit
        return self.firmware.idle

    def counters(self) -> dict[str, int]:
        fw = self.firmware
        return super().counters() | {"erases": fw.erases, "redraws": fw.redraws, "draws": fw.draws}

    def status_lines(self) -> list[str]:
        fw = self.firmware
        return super().status_lines() + [
            f"erases {fw.erases}  redraws {fw.redraws}  draws {fw.draws}  busy {fw.busy_ns / 1e9:.3f} s"]
