"""Laser-scan display: a large stored picture written on photochromic film by a deflected laser, projected.

How the hardware works (the course notes: "laser is deflected by a pair of tiny mirrors to
trace out the desired image on a sheet of photochromic film ... light from the laser leaves a
dark spot on the transparent film ... a light projection system is used to project the image
onto a screen, which may be as large as 3 x 4 feet"; "high resolution (100 dots per inch)",
"permanent in the sense that fresh film is required for a different image"):

* The laser writes vector by vector, slowly: the film needs its exposure per dot, and the
  mirrors are mechanical.  Each dot darkens the moment the spot passes it and stays dark:
  the picture is stored, like a storage tube's, with no refresh and no flicker.
* The picture is large: 4096 x 4096 dots at the notes' 100 dots per inch is 41 inches
  square, the notes' 3 x 4 foot screen.  The emulator's view is the projection reduced 4:1
  (1024 x 1024): a view pixel is as dark as the share of its 4 x 4 film dots that are dark,
  a line one dot wide across it (4 of its 16 dots) showing full dark.
* Erase is of the whole film only (fresh film into the gate, or the whole photochromic sheet
  cleared), and it is long: during ``erase_ns`` nothing can be written; dots the laser
  would write then are lost (the firmware waits for the end of the erase instead).  The
  old picture bleaches away during the erase (shown fading linearly to clear film).

Figures without a source found here are assumptions, stated so: writing speed 100,000 dots a
second (2.5 m/s on the 100-dpi projected screen), whole-film erase 1 s.

Coordinates handed to ``write_vectors`` are view pixels (column, row from the top), as a
display processor writes them into any tube; this module imports only numpy
(and ``devices.crt.shown_area`` for the projection at a shown size).
"""
from __future__ import annotations

import numpy as np

from devices.crt import shown_area

# the projection lamp through clear film (warm white) and the film's dark dots: our rendering choice
LAMP_RGB = np.array([0.96, 0.93, 0.82], dtype=np.float32)
DARK_RGB = np.array([0.10, 0.06, 0.12], dtype=np.float32)      # photochromic dye: a deep violet-black


class LaserScanFilm:
    """A ``film_dots`` square photochromic film, projected onto a ``width`` x ``height`` view."""

    def __init__(self, width: int = 1024, height: int = 1024, *, film_dots: int = 4096,
                 dots_per_inch: float = 100.0, writing_speed_dots_per_s: int = 100_000,
                 erase_ns: int = 1_000_000_000):
        self.width, self.height = int(width), int(height)
        self.film_dots = int(film_dots)
        if self.film_dots % self.width or self.film_dots % self.height:
            raise ValueError("the film's dots must be a whole multiple of the view")
        self.reduction = (self.film_dots // self.width, self.film_dots // self.height)
        self.dots_per_inch = float(dots_per_inch)
        self.writing_speed_dots_per_s = int(writing_speed_dots_per_s)
        self.erase_ns = int(erase_ns)
        self.time_ns = 0
        self.erase_start_ns = None
        self.erase_end_ns = 0
        self.erase_count = 0
        self.dots_lost = 0               # dots the laser passed during an erase
        self.vectors_written = 0
        self.dots_written = 0
        self.write_ns = 0                # time the laser spent writing (beam on)
        self.last_vectors = None         # (t_start, t_end) arrays of the latest batch
        self._dark = np.zeros(self.film_dots * self.film_dots, dtype=bool)
        self._count = np.zeros(self.height * self.width, dtype=np.int32)   # dark dots per view pixel
        self._pending: list[tuple[np.ndarray, np.ndarray]] = []          # (dots, times) not yet reached
        self._bleaching = self._count                                    # the picture an erase is clearing

    @property
    def size_inches(self) -> float:
        return self.film_dots / self.dots_per_inch

    @property
    def writing_speed_units_per_ns(self) -> float:
        """The laser's speed in display-file units (1024 across the film) per ns."""
        return self.writing_speed_dots_per_s * 1024 / self.film_dots / 1e9

    # ------------------------------------------------------------------ writing
    def write_vectors(self, x0, y0, x1, y1, t_start_ns, t_end_ns, mode="store") -> np.ndarray:
        """The laser traces N vectors (view pixels); each dot darkens when the spot reaches it."""
        x0 = np.atleast_1d(np.asarray(x0, dtype=np.float64))
        n = x0.size
        y0, x1, y1 = (np.broadcast_to(np.asarray(a, dtype=np.float64), (n,)) for a in (y0, x1, y1))
        ts = np.broadcast_to(np.asarray(t_start_ns, dtype=np.int64), (n,))
        te = np.broadcast_to(np.asarray(t_end_ns, dtype=np.int64), (n,))
        if not n:
            return np.zeros(0, bool)
        kx, ky = self.reduction
        c0, r0 = np.floor(x0 * kx).astype(np.int64), np.floor(y0 * ky).astype(np.int64)
        c1, r1 = np.floor(x1 * kx).astype(np.int64), np.floor(y1 * ky).astype(np.int64)
        steps = np.maximum(np.abs(c1 - c0), np.abs(r1 - r0))
        m = steps + 1
        vec = np.repeat(np.arange(n), m)
        k = np.arange(int(m.sum())) - np.repeat(np.cumsum(m) - m, m)
        den = np.maximum(steps, 1)[vec]
        cols = c0[vec] + np.floor((c1 - c0)[vec] * k / den + 0.5).astype(np.int64)
        rows = r0[vec] + np.floor((r1 - r0)[vec] * k / den + 0.5).astype(np.int64)
        times = ts[vec] + ((te - ts)[vec] * k) // den
        inside = (cols >= 0) & (cols < self.film_dots) & (rows >= 0) & (rows < self.film_dots)
        alive = inside & (times >= self.erase_end_ns)
        self.dots_lost += int((inside & ~alive).sum())
        order = np.argsort(times[alive], kind="stable")
        self._pending.append(((rows[alive] * self.film_dots + cols[alive])[order], times[alive][order]))
        self.vectors_written += n
        self.dots_written += int(alive.sum())
        self.write_ns += int((te - ts).sum())
        self.last_vectors = (ts.copy(), te.copy())
        self.advance_to(max(self.time_ns, int(te.max())))      # dots already passed darken now
        return np.ones(n, dtype=bool)

    def advance_to(self, t_ns: int) -> None:
        t = int(t_ns)
        if t < self.time_ns:
            raise ValueError(f"advance_to({t}) is before the film's time {self.time_ns}")
        self.time_ns = t
        keep = []
        for dots, times in self._pending:
            n = int(np.searchsorted(times, t, side="right"))
            if n:
                self._darken(dots[:n])
            if n < times.size:
                keep.append((dots[n:], times[n:]))
        self._pending = keep

    def _darken(self, dots: np.ndarray) -> None:
        new = np.unique(dots[~self._dark[dots]])
        if not new.size:
            return
        self._dark[new] = True
        rows, cols = np.divmod(new, self.film_dots)
        kx, ky = self.reduction
        np.add.at(self._count, (rows // ky) * self.width + cols // kx, 1)

    # ------------------------------------------------------------------ erase
    def is_erasing(self, t_ns: int | None = None) -> bool:
        t = self.time_ns if t_ns is None else int(t_ns)
        return self.erase_start_ns is not None and self.erase_start_ns <= t < self.erase_end_ns

    def erase(self, t_ns: int) -> int:
        """Erase the whole film from ``t_ns``; returns when the laser may write again."""
        t = int(t_ns)
        self.advance_to(max(t, self.time_ns))
        if self.is_erasing(t):
            return self.erase_end_ns
        self.erase_start_ns, self.erase_end_ns = t, t + self.erase_ns
        self.erase_count += 1
        self._bleaching = self._count.copy()
        self._dark[...] = False
        self._count[...] = 0
        self._pending = []
        return self.erase_end_ns

    # ------------------------------------------------------------------ read-out
    def dark_dots(self) -> int:
        return int(np.count_nonzero(self._dark))

    def film(self) -> np.ndarray:
        """film_dots x film_dots bool: the dark dots (a view, do not modify)."""
        return self._dark.reshape(self.film_dots, self.film_dots)

    def image(self, size=None) -> np.ndarray:
        """H x W x 3 uint8: the projection (during an erase, the old picture bleaching away).

        With ``size=(w, h)`` (at most the projection's pixels) the projection as shown at that
        size: each shown pixel's darkening averaged over its area, then coloured."""
        kx, ky = self.reduction
        count, fade = self._count, 1.0
        if self.is_erasing():
            count = self._bleaching
            fade = 1.0 - (self.time_ns - self.erase_start_ns) / self.erase_ns
        dark = np.minimum(count.reshape(self.height, self.width) / np.float32(max(kx, ky)), 1.0) * np.float32(fade)
        if size is not None:
            area, _ = shown_area(self, self.height, self.width, size)
            if area is not None:
                dark = area(np.ascontiguousarray(dark, dtype=np.float32))
        rgb = LAMP_RGB + (DARK_RGB - LAMP_RGB) * dark[:, :, None].astype(np.float32)
        return np.clip(rgb * 255 + 0.5, 0, 255).astype(np.uint8)

    def clear(self) -> None:
        self._dark[...] = False
        self._count[...] = 0
        self._pending = []
        self.erase_start_ns = None
