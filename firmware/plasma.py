"""Firmware of a GKS workstation on a plasma panel: selective erase, shared cells rewritten.

A plasma panel keeps its picture with no refresh, like a storage tube, but it can erase
single cells.  The firmware keeps the segment store as every workstation does and, for each
visible segment, the cells its code lights (``firmware.vector_trace.SegmentCells``: the
display processor runs the segment into vectors, a line generator steps them into cells).
What a change costs on the panel:

* new output (``append``) and a segment made visible: *write* the cells that were dark
  (a cell already lit by another segment is not pulsed again);
* DELETE SEGMENT of a visible segment, visibility set to invisible: *selectively erase* that
  segment's cells -- every cell of its vectors, as the line generator steps along them in
  erase mode -- and then *rewrite* the erased cells that another visible segment still
  lights.  Nothing else on the screen is touched (the storage tube erases the whole face
  and redraws everything);
* a new segment transformation of a visible segment: erase it (with the rewrite), then write
  it where it now is;
* CLEAR WORKSTATION: one *bulk erase* of the whole panel;
* RENAME, priority, detectability: the cells stay as they are (a panel draws no overlap
  order); highlighting cannot blink on a memory panel and is recorded only.

Every pulse is scheduled on the panel's one addressing channel when the change is made,
after the pulses before it; ``draws``, ``erases``, ``rewritten`` and the panel's own counters
say what the changes cost.
"""
from __future__ import annotations

import numpy as np

from devices.plasma import PlasmaPanel
from firmware.segments import IDENTITY_MATRIX, SegmentStore, encode_transform
from firmware.vector_trace import TRACE_LIMIT_NS, SegmentCells, line_cells

LOADED = -1          # SegmentCells' key of a program loaded by ``load`` (no segment has a negative name)


def trace_program(cells: SegmentCells, addr: int) -> np.ndarray:
    """The cells a display file loaded at ``addr`` lights in one pass of the display processor
    (from ``addr`` to its first END_FRAME or HALT; a program that never gets there is cut off after
    ``TRACE_LIMIT_NS`` of the tracer's clock and keeps what it drew), from the processor's reset
    registers: beam at the origin, identity matrix.  ``afterglow run`` on a dot-addressed device."""
    p = cells.processor
    p.restart(int(addr), stack=(), name=0, blink=0, intensity=7, linestyle=0, charsize=0, colour=1,
              beam_x=0, beam_y=0, transform=encode_transform(IDENTITY_MATRIX))
    p.run_to_sync(max(p.time_ns, p.busy_until_ns) + TRACE_LIMIT_NS)
    p.halted = True                      # stopped again until the store's next change traces a segment
    v = cells.recorder.take()
    if cells.offset != (0, 0):
        v = v + np.array([cells.offset[0], cells.offset[1]] * 2, dtype=np.float64)
    return line_cells(v, cells.width, cells.height)


def show_program(cells: SegmentCells, addr: int) -> tuple[np.ndarray, np.ndarray]:
    """Trace the program at ``addr`` into ``cells`` in place of any program loaded before:
    (cells that light up, cells of the old program that no longer anything lights)."""
    old, _ = cells.hide(LOADED)
    new = trace_program(cells, addr)
    cells.cells[LOADED] = new
    cells.count[new] += 1
    lit_now = new[cells.count[new] == 1]
    dark_now = old[cells.count[old] == 0] if old.size else old
    return lit_now, dark_now


class PlasmaFirmware:
    """Keeps a plasma panel's cells in step with the segment store (see the module docstring)."""

    def __init__(self, store: SegmentStore, panel: PlasmaPanel):
        self.store = store
        self.panel = panel
        self.segment_cells = SegmentCells(store, panel.width, panel.height)
        self.draws = 0               # segments (or appended output) written
        self.erases = 0              # selective erases of a segment
        self.rewritten = 0           # cells rewritten because another segment shares them
        self.bulk_erases = 0
        self.last_job = None         # (what, cells erased, cells written, start ns, end ns)
        store.listeners.append(self._changed)

    # ------------------------------------------------------------ store events
    def _changed(self, event: str, **d) -> None:
        if event == "append":
            if self.segment_cells.visible(d["name"]):
                self.draw(d["name"])
        elif event == "visibility":
            if d["visible"] and not d["was"]:
                self.draw(d["name"])
            elif d["was"] and not d["visible"]:
                self.erase(d["name"])
        elif event == "delete":
            if d.get("visible", True):
                self.erase(d["name"])
        elif event == "transform":
            if d.get("visible", True):
                self.erase(d["name"])
                self.draw(d["name"])
        elif event == "rename":
            self.segment_cells.rename(d["old"], d["new"])
        elif event == "clear":
            self.segment_cells.clear()
            t0 = max(self.panel.time_ns, self.panel.busy_until_ns)
            end = self.panel.bulk_erase(t0)
            self.bulk_erases += 1
            self.last_job = ("bulk erase", self.panel.width * self.panel.height, 0, t0, end)
        # create, close, priority, detectability, highlighting: the cells stand

    # ------------------------------------------------------------ jobs
    def draw(self, name: int) -> int:
        """Write the cells segment ``name`` lights that are dark; returns when the pulses end."""
        cells = self.segment_cells.show(name)
        t0 = max(self.panel.time_ns, self.panel.busy_until_ns)
        end = self.panel.write_cells(cells, t0)
        self.draws += 1
        self.last_job = (f"draw {name}", 0, int(cells.size), t0, end)
        return end

    def erase(self, name: int) -> int:
        """Selectively erase segment ``name``'s cells, then rewrite those another segment shares."""
        cells, shared = self.segment_cells.hide(name)
        t0 = max(self.panel.time_ns, self.panel.busy_until_ns)
        self.panel.erase_cells(cells, t0)
        end = self.panel.write_cells(shared, t0)
        self.erases += 1
        self.rewritten += int(shared.size)
        self.last_job = (f"erase {name}", int(cells.size), int(shared.size), t0, end)
        return end

    def load(self, addr: int) -> int:
        """A display file loaded at ``addr`` (raw words, ``afterglow run``): its cells are traced and
        written (the cells of a program loaded before that it does not light are erased first);
        returns when the pulses end."""
        lit, dark = show_program(self.segment_cells, addr)
        t0 = max(self.panel.time_ns, self.panel.busy_until_ns)
        self.panel.erase_cells(dark, t0)
        end = self.panel.write_cells(lit, t0)
        self.draws += 1
        self.last_job = (f"load {addr}", int(dark.size), int(lit.size), t0, end)
        return end

    def lit(self) -> np.ndarray:
        """H x W bool: the cells the display file lights (what the panel shows once idle)."""
        return self.segment_cells.lit()
