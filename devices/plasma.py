"""AC plasma display panel with inherent memory (the PLATO IV panel).

How the hardware works (Bitzer & Slottow, "The plasma display panel — a digitally addressable
display with inherent memory", AFIPS FJCC 1966; the PLATO IV terminal's Owens-Illinois
"Digivue" panel):

* Two glass plates with parallel electrodes, rows on one and columns on the other, coated
  with a dielectric; neon-based gas between them.  Every crossing is a *cell* (PLATO IV: 512
  x 512 cells on an 8.5-inch square, about 60 lines per inch -- Stifle, "The PLATO IV
  student terminal", CERL report X-15, 1971).
* A *sustain* voltage, a square wave on all electrodes (tens of kHz), is below the firing
  voltage: a cell that is OFF stays off.  A cell that is ON has wall charge on its dielectric
  which adds to the sustain voltage, so it fires again every half cycle and re-deposits its
  wall charge: the cell is *bistable* and the panel is its own memory.  It needs no refresh;
  each lit cell flashes twice per sustain cycle, far above flicker fusion, so the picture is
  steady (the orange neon glow, Ne 585-640 nm).
* *Write*: an address pulse added on one row and one column electrode fires only the cell at
  their crossing (half-select on each): that one cell turns ON.  *Selective erase*: a pulse
  timed to neutralise the wall charge turns that one cell OFF.  Cells are addressed one at a
  time, each pulse with its time cost; a *bulk erase* clears the whole panel at once.

Model:

* ``cells`` state is an H x W bool array; every address pulse is scheduled at an exact time on
  the panel's one addressing channel (pulses are serial: a write takes ``write_ns``, an
  erase ``erase_ns``), and the cell changes state at the end of its pulse.  ``address``
  returns when the pulse train ends; the cells change as ``advance_to`` reaches each pulse.
* Light: a lit cell shows the neon orange at ``on_level``, the panel's dark cells a faint
  ``off_level`` (the glow of the keep-alive / priming discharge).  Sustain flashes are not
  drawn one by one: at ``sustain_hz`` they are averaged by the eye (and counted).
* Figures without a source found here are stated as assumptions: write and erase pulses of
  20 us (a PLATO IV panel wrote of the order of 50,000 cells per second), sustain 50 kHz,
  bulk erase 1 ms.

This module imports only numpy and never reads the wall clock.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from devices.crt import shown_area

# neon's orange glow (strongest lines 585-640 nm) on an sRGB screen: our rendering choice
NEON_RGB = np.array([1.0, 0.45, 0.08], dtype=np.float32)


@dataclass(frozen=True)
class PlasmaTiming:
    """Timing of the panel's addressing and sustain."""

    write_ns: int = 20_000          # one write address pulse (assumption, see the module docstring)
    erase_ns: int = 20_000          # one selective-erase address pulse (assumption)
    bulk_erase_ns: int = 1_000_000  # erase every cell at once (assumption)
    sustain_hz: int = 50_000        # sustain square wave; a lit cell flashes twice per cycle (assumption)
    # the display's idea of a frame, for the emulator's pacing (a plasma panel has no refresh)
    refresh_period_ns: int = 16_666_700


class PlasmaPanel:
    """A ``width`` x ``height`` AC plasma panel (PLATO IV: 512 x 512 at 60 lines per inch)."""

    def __init__(self, width: int = 512, height: int = 512, timing: PlasmaTiming = PlasmaTiming(), *,
                 lines_per_inch: float = 60.0, on_level: float = 1.0, off_level: float = 0.04):
        self.width, self.height = int(width), int(height)
        self.timing = timing
        self.lines_per_inch = float(lines_per_inch)
        self.on_level, self.off_level = float(on_level), float(off_level)
        self.time_ns = 0
        self.busy_until_ns = 0           # end of the last address pulse scheduled
        self._cells = np.zeros(self.height * self.width, dtype=bool)
        self._pending: list[tuple[np.ndarray, np.ndarray, bool]] = []   # (cells, pulse end times, state)
        self.cells_written = 0           # write pulses (cells turned on)
        self.cells_erased = 0            # selective-erase pulses
        self.bulk_erases = 0
        self.address_ns = 0              # time spent addressing (pulses and bulk erases)
        self._last = None                # (cells, end times) of the latest pulse train, for ``beam_at``
        self._on_rgb = np.clip(np.rint(255 * on_level * NEON_RGB), 0, 255).astype(np.uint8)
        self._off_rgb = np.clip(np.rint(255 * off_level * NEON_RGB), 0, 255).astype(np.uint8)

    @property
    def size_inches(self) -> float:
        """Side of the face: 512 cells at 60 lines per inch is 8.5 inches."""
        return self.width / self.lines_per_inch

    # ------------------------------------------------------------------ addressing
    def address(self, cells, on: bool, t_ns: int) -> int:
        """Pulse ``cells`` (flat indices, in order) ON (write) or OFF (selective erase), one at a
        time, starting at ``t_ns`` or when the previous pulses end; returns when the last ends."""
        cells = np.asarray(cells, dtype=np.int64).reshape(-1)
        start = max(int(t_ns), self.busy_until_ns, self.time_ns)
        if not cells.size:
            return start
        if cells.min() < 0 or cells.max() >= self._cells.size:
            raise ValueError("cell address outside the panel")
        pulse = self.timing.write_ns if on else self.timing.erase_ns
        ends = start + pulse * np.arange(1, cells.size + 1, dtype=np.int64)
        self._pending.append((cells, ends, bool(on)))
        self._last = (cells, ends, pulse)
        self.busy_until_ns = int(ends[-1])
        self.address_ns += pulse * cells.size
        if on:
            self.cells_written += int(cells.size)
        else:
            self.cells_erased += int(cells.size)
        return self.busy_until_ns

    def write_cells(self, cells, t_ns: int) -> int:
        return self.address(cells, True, t_ns)

    def erase_cells(self, cells, t_ns: int) -> int:
        return self.address(cells, False, t_ns)

    def bulk_erase(self, t_ns: int) -> int:
        """Every cell OFF at once (after the pulses already scheduled); returns when it is done."""
        start = max(int(t_ns), self.busy_until_ns, self.time_ns)
        end = start + self.timing.bulk_erase_ns
        self._pending.append((np.arange(self._cells.size, dtype=np.int64), np.full(1, end), False))
        self._last = None
        self.busy_until_ns = end
        self.address_ns += self.timing.bulk_erase_ns
        self.bulk_erases += 1
        return end

    @property
    def busy(self) -> bool:
        return self.busy_until_ns > self.time_ns

    # ------------------------------------------------------------------ time
    def advance_to(self, t_ns: int) -> None:
        """Let time pass: address pulses that end by ``t_ns`` take effect.  Lit cells need nothing."""
        t = int(t_ns)
        if t < self.time_ns:
            raise ValueError(f"advance_to({t}) is before the panel's time {self.time_ns}")
        self.time_ns = t
        pending = self._pending
        while pending:
            cells, ends, on = pending[0]
            if ends.size == 1 and cells.size > 1:        # a bulk erase: all at its end
                if ends[0] > t:
                    break
                self._cells[...] = on
                pending.pop(0)
                continue
            n = int(np.searchsorted(ends, t, side="right"))
            if n:
                self._cells[cells[:n]] = on
            if n < ends.size:
                pending[0] = (cells[n:], ends[n:], on)
                break
            pending.pop(0)

    def sustain_flashes(self) -> int:
        """Discharges of one lit cell so far: two per sustain cycle."""
        return 2 * self.timing.sustain_hz * self.time_ns // 1_000_000_000

    def next_pulse_end(self) -> int | None:
        """End of the first scheduled pulse still to come (a bulk erase counts as one), or None."""
        for cells, ends, _ in self._pending:
            i = int(np.searchsorted(ends, self.time_ns, side="right"))
            if i < ends.size:
                return int(ends[i])
        return None

    def address_at(self, t_ns: int | None = None):
        """(column, row) of the cell being pulsed at ``t_ns`` (default now), or None when idle."""
        t = self.time_ns if t_ns is None else int(t_ns)
        if self._last is None or t >= self._last[1][-1]:
            return None
        cells, ends, pulse = self._last
        i = int(np.searchsorted(ends, t, side="right"))
        if t < ends[i] - pulse:
            return None
        row, col = divmod(int(cells[i]), self.width)
        return col, row

    # ------------------------------------------------------------------ read-out
    def cells(self) -> np.ndarray:
        """H x W bool: which cells are ON now (a copy)."""
        return self._cells.reshape(self.height, self.width).copy()

    @property
    def lit_cells(self) -> int:
        return int(np.count_nonzero(self._cells))

    def image(self, size=None) -> np.ndarray:
        """H x W x 3 uint8: lit cells neon orange, the rest dark (steady: no refresh, no flicker).

        With ``size=(w, h)`` (at most the panel's cells) the panel as shown at that size: the
        lit part of each shown pixel's area, between the dark and the lit colour."""
        on = self._cells.reshape(self.height, self.width)
        if size is not None:
            area, (w, h) = shown_area(self, self.height, self.width, size)
            if area is not None:
                lit = area(on.astype(np.float32))[:, :, None]
                off = self._off_rgb.astype(np.float32)
                rgb = off + lit * (self._on_rgb.astype(np.float32) - off) + np.float32(0.5)
                return np.clip(rgb, 0, 255).astype(np.uint8)
        return np.where(on[:, :, None], self._on_rgb, self._off_rgb)

    def clear(self) -> None:
        """Power on: every cell off, nothing pending (keeps time)."""
        self._cells[...] = False
        self._pending = []
        self._last = None
        self.busy_until_ns = self.time_ns
