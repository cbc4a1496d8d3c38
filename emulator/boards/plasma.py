"""The plasma-panel board: a PLATO IV style panel whose cells are its own memory.

The firmware (``firmware.plasma.PlasmaFirmware``) writes each segment's cells once and, for
DELETE SEGMENT, erases only that segment's cells and rewrites those another visible segment
shares.  The panel's addressing channel (one cell per pulse) is the display hardware.
"""
from __future__ import annotations

from contextlib import contextmanager

from devices.memory import DEFAULT_WORDS
from devices.plasma import PlasmaPanel, PlasmaTiming
from emulator.boards.base import TUBE_UNITS, BoardBase
from firmware.plasma import PlasmaFirmware


class PanelAddressing:
    """The panel's address drivers as the board's display hardware: one cell pulse at a time."""

    def __init__(self, panel: PlasmaPanel):
        self.panel = panel
        self.timing = panel.timing

    @property
    def time_ns(self) -> int:
        return self.panel.time_ns

    @property
    def frames(self) -> int:
        """Refresh periods elapsed (the panel itself needs no refresh)."""
        return self.panel.time_ns // self.timing.refresh_period_ns

    def run_until(self, t_ns: int) -> None:
        self.panel.advance_to(int(t_ns))

    def beam_at(self, t_ns: int | None = None):
        """The cell being addressed: (column, row) or None when the drivers are idle."""
        return self.panel.address_at(t_ns)


class PlasmaBoard(BoardBase):
    """A 512 x 512 AC plasma panel (PLATO IV) with selective erase."""

    hardware_name = "plasma address drivers"
    tube_phosphor = "neon (orange glow)"

    def __init__(self, device: str, ws_type: int, *, phosphor: str = "P31", width: int | None = None,
                 height: int | None = None, memory_words: int = DEFAULT_WORDS, timing=None):
        super().__init__(device, ws_type, memory_words)
        if timing is not None and not isinstance(timing, PlasmaTiming):
            raise ValueError("a plasma panel's timing is a devices.plasma.PlasmaTiming")
        side = 512 if width is None else int(width)
        self.crt = PlasmaPanel(side, side if height is None else int(height), timing or PlasmaTiming())
        self.processor = PanelAddressing(self.crt)
        self.firmware = PlasmaFirmware(self.display_file, self.crt)

    # ----------------------------------------------------------------- time
    @property
    def refresh_period_ns(self) -> int:
        return self.crt.timing.refresh_period_ns

    def step(self) -> int:
        """Run to the end of the next address pulse (one refresh period when the drivers are idle); its ns."""
        p = self.crt
        t0 = p.time_ns
        nxt = p.next_pulse_end() if p.busy else None
        nxt = t0 + self.refresh_period_ns if nxt is None else nxt
        p.advance_to(nxt)
        return nxt - t0

    @property
    def settled(self) -> bool:
        """The address drivers have written every cell they were given."""
        return self.crt.time_ns >= self.crt.busy_until_ns

    def settle(self, limit_ns: int) -> bool:
        self.run_until(max(self.time_ns, min(int(limit_ns), self.crt.busy_until_ns)))
        return self.settled

    @contextmanager
    def at_sync(self):
        """A plasma panel has no refresh: wait only while its address drivers are pulsing."""
        self.crt.advance_to(max(self.crt.time_ns, self.crt.busy_until_ns))
        yield self.display_file

    def load(self, words, addr: int = 0) -> None:
        """Write raw display-file words at ``addr``; the firmware traces them once (to END_FRAME or
        HALT) and the address drivers write their cells: the panel keeps them with no refresh."""
        self.memory.write(addr, words)
        self.firmware.load(int(addr))

    # --------------------------------------------------------------- views
    @property
    def beam(self) -> tuple[float, float, bool]:
        at = self.crt.address_at()
        if at is None:
            return 0.0, 0.0, False
        col, row = at
        return (float(col * TUBE_UNITS / self.crt.width),
                float(TUBE_UNITS - 1 - row * TUBE_UNITS / self.crt.height), True)

    def counters(self) -> dict[str, int]:
        p, fw = self.crt, self.firmware
        return {"frames": int(self.processor.frames), "cells_lit": p.lit_cells, "cells_written": p.cells_written,
                "cells_erased": p.cells_erased, "cells_rewritten": fw.rewritten, "bulk_erases": p.bulk_erases,
                "address_ns": int(p.address_ns), "draws": fw.draws, "erases": fw.erases}

    def status_lines(self) -> list[str]:
        p, fw, tm = self.crt, self.firmware, self.crt.timing
        at = p.address_at()
        job = fw.last_job
        lines = [
            f"plasma {p.width} x {p.height} cells  {p.lines_per_inch:.0f} lines/inch  {p.size_inches:.1f} in",
            f"sustain {tm.sustain_hz / 1000:.0f} kHz  flashes/cell {p.sustain_flashes():,}  no refresh",
            f"write {tm.write_ns / 1000:.0f} us/cell  erase {tm.erase_ns / 1000:.0f} us/cell  "
            + (f"addressing ({at[0]}, {at[1]})" if at else "idle"),
            f"lit {p.lit_cells:,}  written {p.cells_written:,}  erased {p.cells_erased:,}  "
            f"rewritten {fw.rewritten:,}",
            f"draws {fw.draws}  selective erases {fw.erases}  bulk {p.bulk_erases}  "
            f"busy {p.address_ns / 1e9:.3f} s",
        ]
        if job:
            lines.append(f"last: {job[0]}  -{job[1]} +{job[2]} cells  {(job[4] - job[3]) / 1e6:.2f} ms")
        return lines

    def summary(self) -> str:
        p, fw = self.crt, self.firmware
        return (f"simulated {self.time_ns / 1e9:.3f} s, {p.lit_cells} cells lit, {p.cells_written} written, "
                f"{p.cells_erased} selectively erased ({fw.rewritten} shared cells rewritten), "
                f"addressing {p.address_ns / 1e9:.3f} s")
