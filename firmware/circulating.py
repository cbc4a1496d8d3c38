"""Firmware of a GKS workstation whose frame buffer circulates (a drum track, line shift registers).

The segment store is kept as on every workstation; ``firmware.vector_trace.SegmentCells``
knows which pixels each visible segment lights.  A change to the display file becomes the
pixels whose value changes (new output lit; a removed segment's pixels that no other visible
segment lights, cleared), and those are written through the memory's one write port.  A
circulating memory is written only where its words pass the head or tap, so the firmware
sorts its writes by how soon each word comes round (``sweep_order``): a whole change lands
in at most one pass, plus a pass for each extra pixel at the same angle.  Nothing is redrawn
that did not change: the cost is the wait for the words, not the pixels' number.
"""
from __future__ import annotations

import numpy as np

from devices.drum import CirculatingFrameBuffer
from firmware.plasma import show_program
from firmware.segments import SegmentStore
from firmware.vector_trace import SegmentCells


class CirculatingRasterFirmware:
    """Keeps a circulating frame buffer in step with the segment store."""

    def __init__(self, store: SegmentStore, memory: CirculatingFrameBuffer, now, viewport=None):
        self.store = store
        self.memory = memory
        self.now = now                   # callable: the board's simulated time (ns)
        fb = memory.fb
        self.segment_cells = SegmentCells(store, fb.width, fb.height, viewport=viewport)
        self.updates = 0                 # write batches sent
        self.last_update = None          # (what, pixels, ns from request to the last word landed)
        store.listeners.append(self._changed)

    def _changed(self, event: str, **d) -> None:
        sc = self.segment_cells
        if event == "append":
            if self.segment_cells.visible(d["name"]):
                self._write(f"draw {d['name']}", sc.show(d["name"]), 1)
        elif event == "visibility":
            if d["visible"] and not d["was"]:
                self._write(f"draw {d['name']}", sc.show(d["name"]), 1)
            elif d["was"] and not d["visible"]:
                self._remove(d["name"])
        elif event == "delete":
            if d.get("visible", True):
                self._remove(d["name"])
        elif event == "transform":
            if d.get("visible", True):
                cells, _ = sc.hide(d["name"])
                lit = sc.show(d["name"])
                dark = cells[sc.count[cells] == 0]
                self._write(f"move {d['name']}", np.concatenate([dark, lit]),
                            np.concatenate([np.zeros(dark.size, np.uint8), np.ones(lit.size, np.uint8)]))
        elif event == "rename":
            sc.rename(d["old"], d["new"])
        elif event == "clear":
            self._write("clear", sc.clear(), 0)

    def load(self, addr: int) -> None:
        """A display file loaded at ``addr`` (raw words, ``afterglow run``): the pixels it lights are
        written (those of a program loaded before that it does not light, cleared), each word when
        it comes round."""
        lit, dark = show_program(self.segment_cells, addr)
        self._write(f"load {addr}", np.concatenate([dark, lit]),
                    np.concatenate([np.zeros(dark.size, np.uint8), np.ones(lit.size, np.uint8)]))

    def _remove(self, name: int) -> None:
        cells, shared = self.segment_cells.hide(name)
        dark = np.setdiff1d(cells, shared, assume_unique=True)
        self._write(f"erase {name}", dark, 0)

    def _write(self, what: str, cells: np.ndarray, values) -> None:
        cells = np.asarray(cells, dtype=np.int64)
        if not cells.size:
            return
        w = self.memory.fb.width
        ys, xs = np.divmod(cells, w)
        values = np.broadcast_to(np.asarray(values, dtype=np.uint8), cells.shape)
        t = int(self.now())
        order = self.memory.sweep_order(xs, ys, t)
        cycles = self.memory.write(xs[order], ys[order], values[order], t)
        self.updates += 1
        landed = int(self.memory.timing.time_of_cycle(int(cycles.max()) + 1))
        self.last_update = (what, int(cells.size), landed - t)

    def lit(self) -> np.ndarray:
        return self.segment_cells.lit()
