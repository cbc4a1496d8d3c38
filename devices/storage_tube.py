"""Direct-view bistable storage tube (DVST), Tektronix 611 / 4010 / 4014 style.

How the hardware works (Tektronix "Three kinds of storage", Tekscope July 1972;
the 4010/4014 user manuals):

* A *writing gun* draws vectors with a focused beam.  Where the charge it lays
  down on the storage target (the phosphor-dielectric mesh) exceeds the
  *storage threshold*, the target flips to its written (positive) state.
* Two *flood guns* spray the whole face with slow electrons.  They hold written
  areas written (those glow steadily: the stored picture stays with no refresh)
  and unwritten areas dark, apart from a faint background glow over the whole
  screen (the characteristic look of a storage tube).
* A trace whose charge stays below the threshold is not stored: the phosphor
  (P1) glows where the beam passed and fades like an ordinary CRT.  The 4014's
  *write-through* mode uses a reduced beam current on purpose, so that a cursor
  or a moving object can be refreshed by the host without being stored.  The
  charge needed per unit area is fixed, so a trace drawn too fast (or with a
  defocused, wider spot) fails to store.
* *Erase* is whole-screen only: the target is driven so that the whole face
  writes (a bright green flash over the full screen), then it is brought back
  below the retention level and the screen goes dark.  There is no selective
  erase.  The erase takes a fixed time during which nothing can be written.

Model (what is exact and what is a choice):

* Stored state is a boolean mask (``stored_mask()``); stored pixels glow at
  ``stored_level``, others at ``background_level``.  A stored picture costs
  nothing per frame: ``advance_to`` does no per-pixel work, and ``image()`` is
  one copy of a maintained RGB picture plus the few live transient pixels.
* Whether a vector stores is decided per vector from its charge density:
  effective writing speed = speed * (spot width / focused spot width) /
  (relative beam current); it stores iff that is <= ``max_stored_writing_speed_cm_per_ms``.
  Charge from separate vectors does not add up (the flood beam discharges a
  sub-threshold charge; two crossing write-through vectors do not store).
* Non-stored light (write-through traces, and the glare of the writing beam
  itself on stored traces) decays exponentially with the P1 time constant.  It
  is kept sparse: the lit pixels and their light at one reference time.  A sum
  of exponentials with one time constant is one exponential, so merging new
  samples into that list and scaling it to any later time is exact.
* Erase: ``erase(t_ns)`` clears the stored mask at ``t_ns``; the screen shows the
  flash profile during [t_ns, t_ns + erase_ns) and the background after.  Any
  beam sample with a time before the end of the latest erase is LOST (not
  deferred): on the real terminal the tube simply cannot write then (the 4010
  "had no input buffer, so if you erased the screen, incoming characters would be
  lost" -- Wikipedia talk page, Tektronix 4010).  Deferring is a terminal policy
  (``emulator.tek_terminal``), not a property of the tube.

Coordinates are tube pixels: float column x (0 = left edge), float row y
(0 = top edge), as in ``devices.crt.CRT.deposit``.  A sample lights pixel
(floor(x), floor(y)).

This module never reads the wall clock and imports only numpy and ``devices.phosphor``.
"""

from __future__ import annotations

import math

import numpy as np

from devices.crt import shown_area
from devices.phosphor import get_phosphor

__all__ = [
    "MODE_STORE",
    "MODE_WRITE_THROUGH",
    "MODE_DEFOCUSED",
    "MODE_NAMES",
    "P1_DECAY_TO_10PCT_NS",
    "P1_RGB",
    "StorageTube",
]

# tubes up to this many pixels keep _group_pixels' scratch table from the start (4 bytes a pixel)
STAMP_AHEAD_PIXELS = 1 << 22

# Z-axis (beam) modes of the writing gun.
MODE_STORE = 0          # normal z-axis: focused, full current, stores
MODE_WRITE_THROUGH = 1  # 4014 write-thru: reduced current, visible but below threshold
MODE_DEFOCUSED = 2      # 4014 defocused z-axis: wider spot, same current

MODE_NAMES = {
    "store": MODE_STORE,
    "normal": MODE_STORE,
    "write_through": MODE_WRITE_THROUGH,
    "write-through": MODE_WRITE_THROUGH,
    "defocused": MODE_DEFOCUSED,
}

# Colour of P1 phosphor (peak ~525 nm, yellowish green; CIE x 0.218 y 0.712):
# relative R, G, B of the emitted light as shown on an sRGB screen (our choice of
# rendering, green-on-dark like a 4014).
P1_RGB = np.array([0.25, 1.0, 0.35], dtype=np.float32)

_NS_PER_MS = 1_000_000

# P1's time to fall to 10 %, from the one phosphor table (devices.phosphor: Tektronix
# "CRT Data" phosphor decay table, 1966, 27 ms).
P1_DECAY_TO_10PCT_NS = round(dict(get_phosphor("P1").published_decay_s)[0.1] * 1e9)


def _disk_offsets(radius_px: float) -> tuple[np.ndarray, np.ndarray]:
    """Pixel offsets (drow, dcol) of a disk-shaped spot of the given radius."""
    r = int(math.floor(radius_px + 0.5))
    if r <= 0:
        return np.zeros(1, np.int64), np.zeros(1, np.int64)
    d = np.arange(-r, r + 1)
    dy, dx = np.meshgrid(d, d, indexing="ij")
    keep = dx * dx + dy * dy <= radius_px * radius_px + 0.5
    return dy[keep].astype(np.int64), dx[keep].astype(np.int64)


class StorageTube:
    """A DVST of ``width`` x ``height`` pixels (4010: 1024x780 addressable,
    4014: 4096x3120 with 12-bit addressing).

    Parameters (defaults model a 4014-class 19-inch tube scaled to ``width``):

    screen_width_cm
        Width of the useful screen.  19-inch diagonal at 4:3 gives about 38.6 cm
        (4014); 11-inch gives about 22.4 cm (4010 / 611).  Derived from the
        diagonals, not a quoted spec.
    stored_line_width_cm
        Width of a stored line.  Tek 613 (same bistable technology): "stored
        resolution is 200 x 266 line pairs" on 15 cm x 20 cm (tekwiki, 613), i.e.
        0.075 cm per line pair, so about 0.0375 cm per line.
    defocus_factor
        Spot width multiplier in defocused mode (assumption: 3).
    max_stored_writing_speed_cm_per_ms
        Fastest focused full-current trace that still stores.  No Tektronix
        figure was found; 40 cm/ms is an assumption that stores the 4014's
        vectors (``emulator.tek_terminal`` writes at 20 cm/ms) with margin 2.
    write_through_current
        Relative beam current in write-through mode (assumption 0.1: below the
        threshold at any speed above 4 cm/ms).
    erase_ns
        Erase time.  The issue specifies about half a second for the 4010/4014;
        the Tek 613 storage display unit quotes "Erase time is approximately 0.9
        seconds" (tekwiki, 613), and the 4010 "screen erase took a considerable
        fraction of a second" (Wikipedia talk, Tektronix 4010).  Default 0.5 s.
    flash_fraction
        Part of the erase interval during which the whole face glows at
        ``flash_level``; the light then falls linearly to the background.
    p1_decay_to_10pct_ns
        P1 is a medium-persistence phosphor (EIA TEP116 class M: 10 % after 1 ms
        to 100 ms).  The default is P1's 10 % time in the one phosphor table,
        ``devices.phosphor`` (Tektronix "CRT Data" decay table, 1966: 27 ms).
        The tube keeps one exponential through that point (a sum of exponentials
        with one time constant stays one exponential, which keeps the sparse
        transient list exact); it then passes 1 % at 54 ms and 0.1 % at 81 ms
        where the table has 60 ms and 95 ms.  (Before the table was merged the
        tube assumed 24 ms.)
    """

    def __init__(
        self,
        width: int = 1024,
        height: int = 780,
        *,
        screen_width_cm: float = 38.6,
        stored_line_width_cm: float = 0.0375,
        defocus_factor: float = 3.0,
        max_stored_writing_speed_cm_per_ms: float = 40.0,
        write_through_current: float = 0.1,
        erase_ns: int = 500 * _NS_PER_MS,
        flash_fraction: float = 0.2,
        p1_decay_to_10pct_ns: int = P1_DECAY_TO_10PCT_NS,
        background_level: float = 0.12,
        stored_level: float = 0.85,
        flash_level: float = 1.0,
        write_through_level: float = 0.6,
        writing_beam_level: float = 1.0,
        sample_step_px: float = 0.7,
    ):
        width = int(width)
        height = int(height)
        if width < 1 or height < 1 or width * height > 64_000_000:
            raise ValueError(f"tube size {width}x{height} out of range")
        if not (erase_ns > 0 and screen_width_cm > 0 and stored_line_width_cm > 0):
            raise ValueError("erase_ns, screen_width_cm and stored_line_width_cm must be > 0")
        self.width = width
        self.height = height
        self.screen_width_cm = float(screen_width_cm)
        self.px_per_cm = width / self.screen_width_cm
        self.stored_line_width_cm = float(stored_line_width_cm)
        self.defocus_factor = float(defocus_factor)
        self.max_stored_writing_speed_cm_per_ms = float(max_stored_writing_speed_cm_per_ms)
        self.write_through_current = float(write_through_current)
        self.erase_ns = int(erase_ns)
        self.flash_fraction = float(flash_fraction)
        self.p1_decay_to_10pct_ns = int(p1_decay_to_10pct_ns)
        self.tau_ns = self.p1_decay_to_10pct_ns / math.log(10.0)
        self.background_level = float(background_level)
        self.stored_level = float(stored_level)
        self.flash_level = float(flash_level)
        self.write_through_level = float(write_through_level)
        self.writing_beam_level = float(writing_beam_level)
        self.sample_step_px = float(sample_step_px)

        line_px = self.stored_line_width_cm * self.px_per_cm
        self._spot = {
            MODE_STORE: _disk_offsets((line_px - 1.0) / 2.0),
            MODE_WRITE_THROUGH: _disk_offsets((line_px - 1.0) / 2.0),
            MODE_DEFOCUSED: _disk_offsets((line_px * self.defocus_factor - 1.0) / 2.0),
        }
        self._current = {
            MODE_STORE: 1.0,
            MODE_WRITE_THROUGH: self.write_through_current,
            MODE_DEFOCUSED: 1.0,
        }
        self._width_factor = {MODE_STORE: 1.0, MODE_WRITE_THROUGH: 1.0,
                              MODE_DEFOCUSED: self.defocus_factor}
        self._level = {MODE_STORE: self.writing_beam_level,
                       MODE_WRITE_THROUGH: self.write_through_level,
                       MODE_DEFOCUSED: self.write_through_level * 0.7}

        self.time_ns = 0
        self.erase_start_ns: int | None = None
        self.erase_end_ns = 0          # samples before this instant are lost
        self.erase_count = 0
        self.samples_lost = 0          # beam samples that fell in an erase interval
        self.vectors_stored = 0
        self.vectors_not_stored = 0

        # (the tube's memory is written here, once, so that the first picture does not pay for
        # the operating system handing out its pages)
        self._stored = np.empty((height, width), dtype=bool)
        self._stored.fill(False)
        self._stored_flat = self._stored.reshape(-1)
        self._blank = True              # nothing stored since the last erase or clear
        self._bg_rgb = self._rgb_of(self.background_level)
        self._stored_rgb = self._rgb_of(self.stored_level)
        self._rgb = np.empty((height, width, 3), dtype=np.uint8)
        self._fill_rgb(self._bg_rgb)
        self._rgb_flat = self._rgb.reshape(-1, 3)
        self._dirty: list[np.ndarray] = []      # flat pixels stored since the last image()
        self._dirty_count = 0
        self._full_dirty = True
        self._generation = 0            # counts changes of the stored picture (_shown_cache's key)
        self._shown_cache = None        # (key, shown-size image) of a still picture
        self._last_out = None
        self._last_u = np.zeros(0, dtype=np.int64)
        self._stamp = None              # scratch table of _group_pixels (made when first needed)
        if width * height <= STAMP_AHEAD_PIXELS:
            self._stamp = np.zeros(width * height, dtype=np.int32)
            self._stamp.fill(0)
        levels = np.arange(256, dtype=np.float32) / np.float32(255.0)
        self._lut = [np.clip(np.rint(255.0 * levels * P1_RGB[c]), 0, 255).astype(np.uint8)
                     for c in range(3)]

        # Sparse transient light.  All of it decays with the same time constant, so
        # per pixel the sum of many exponentials is one exponential: we keep, for
        # each lit pixel (sorted unique flat index), its light at one reference
        # time; the light at any later t is that times exp(-(t - ref) / tau).
        self._tr_u = np.zeros(0, dtype=np.int64)
        self._tr_a = np.zeros(0, dtype=np.float32)
        self._tr_ref_ns = 0
        self._tr_pruned_ns = 0
        # A transient is invisible (< 1/1024 of full light) after this long.
        self._tr_life_ns = int(self.tau_ns * math.log(1024.0 * max(1.0, self.writing_beam_level,
                                                                   self.write_through_level)))

    # ------------------------------------------------------------------ helpers
    def _fill_rgb(self, rgb) -> None:
        """The whole maintained picture one colour (a row, then rows copied: no 3-element loop)."""
        self._rgb[0] = rgb
        self._rgb[1:] = self._rgb[0]

    @staticmethod
    def _rgb_of(level: float) -> np.ndarray:
        return np.clip(np.rint(255.0 * level * P1_RGB), 0, 255).astype(np.uint8)

    def _modes_array(self, mode, n: int) -> np.ndarray:
        if isinstance(mode, str):
            if mode not in MODE_NAMES:
                raise ValueError(f"unknown beam mode {mode!r}; expected one of {sorted(MODE_NAMES)}")
            return np.full(n, MODE_NAMES[mode], dtype=np.int64)
        m = np.asarray(mode)
        if m.ndim == 0:
            m = np.full(n, int(m), dtype=np.int64)
        m = m.astype(np.int64, copy=False)
        if m.shape != (n,):
            raise ValueError("mode must be a name, a code, or one code per vector")
        if n and (m.min() < MODE_STORE or m.max() > MODE_DEFOCUSED):
            raise ValueError("beam mode codes are 0 (store), 1 (write-through), 2 (defocused)")
        return m

    def is_erasing(self, t_ns: int | None = None) -> bool:
        """True while an erase is in progress at ``t_ns`` (default: now)."""
        t = self.time_ns if t_ns is None else int(t_ns)
        return self.erase_start_ns is not None and self.erase_start_ns <= t < self.erase_end_ns

    @property
    def ready_ns(self) -> int:
        """First instant at which the tube can write again (end of the last erase)."""
        return self.erase_end_ns

    # ------------------------------------------------------------------ time
    def advance_to(self, t_ns: int) -> None:
        """Move the tube's clock to ``t_ns`` (>= time_ns).  No per-pixel work:
        the stored picture needs no refresh; dead transients are dropped."""
        t = int(t_ns)
        if t < self.time_ns:
            raise ValueError(f"advance_to({t}) is before the tube's time {self.time_ns}")
        self.time_ns = t
        if self._tr_u.size:
            self._prune()

    @property
    def transient_pixels(self) -> int:
        """How many pixels hold non-stored (fading) light."""
        return int(self._tr_u.size)

    def _prune(self) -> None:
        """Drop pixels whose fading light is below 1/1024 (cheap: at most every 10 ms)."""
        if self.time_ns - self._tr_pruned_ns < 10_000_000:
            return
        self._tr_pruned_ns = self.time_ns
        age = self.time_ns - self._tr_ref_ns
        if age >= self._tr_life_ns:
            self._tr_u = self._tr_u[:0]
            self._tr_a = self._tr_a[:0]
            return
        f = math.exp(-age / self.tau_ns)
        keep = self._tr_a * np.float32(f) >= np.float32(1.0 / 1024.0)
        if not keep.all():
            self._tr_u = self._tr_u[keep]
            self._tr_a = self._tr_a[keep]

    # ------------------------------------------------------------------ writing
    def write_vectors(self, x0, y0, x1, y1, t_start_ns, t_end_ns, mode="store") -> np.ndarray:
        """Write N vectors with the writing gun, all at once.

        x0, y0, x1, y1: float pixel coordinates (column, row from top), arrays of
        length N (or scalars); t_start_ns, t_end_ns: int64 beam times of each
        vector (t_end >= t_start; a zero-length vector is a point, dwelling for
        t_end - t_start); mode: "store" / "write_through" / "defocused", or one
        code per vector (MODE_STORE, MODE_WRITE_THROUGH, MODE_DEFOCUSED).

        Returns a bool array: which vectors stored.  If t_end is past the tube's
        time, the tube's clock moves to the end of the batch.  Samples falling
        before the end of the last erase are lost (see module docstring).
        """
        x0 = np.atleast_1d(np.asarray(x0, dtype=np.float64))
        n = x0.size
        y0 = np.broadcast_to(np.asarray(y0, dtype=np.float64), (n,))
        x1 = np.broadcast_to(np.asarray(x1, dtype=np.float64), (n,))
        y1 = np.broadcast_to(np.asarray(y1, dtype=np.float64), (n,))
        ts = np.broadcast_to(np.asarray(t_start_ns, dtype=np.int64), (n,))
        te = np.broadcast_to(np.asarray(t_end_ns, dtype=np.int64), (n,))
        modes = self._modes_array(mode, n)
        if n == 0:
            return np.zeros(0, dtype=bool)
        if np.any(te < ts):
            raise ValueError("each vector needs t_end_ns >= t_start_ns")
        if not (np.isfinite(x0).all() and np.isfinite(y0).all()
                and np.isfinite(x1).all() and np.isfinite(y1).all()):
            raise ValueError("vector coordinates must be finite")
        t_last = int(te.max())
        if t_last > self.time_ns:
            self.advance_to(t_last)

        dx = x1 - x0
        dy = y1 - y0
        length_px = np.hypot(dx, dy)
        dur_ns = (te - ts).astype(np.float64)

        # Storage decision from charge density (effective writing speed).
        spot_cm = self.stored_line_width_cm
        length_cm = length_px / self.px_per_cm
        # The charge density follows the beam's writing speed: a moving beam's speed is its own
        # (a curve generator's tiny steps write at the beam's speed, not each as a dot); a point,
        # where the beam stands, is swept over one spot width in its dwell time.
        sweep_cm = np.where(length_cm > 0, length_cm, spot_cm)
        speed_cm_per_ms = sweep_cm / np.maximum(dur_ns, 1.0) * _NS_PER_MS
        one_mode = int(modes[0]) if (modes == modes[0]).all() else None
        if one_mode is not None:        # (the same products as with per-vector arrays)
            eff_speed = speed_cm_per_ms * self._width_factor[one_mode] / self._current[one_mode]
        else:
            current = np.choose(modes, [self._current[0], self._current[1], self._current[2]])
            widthf = np.choose(modes, [self._width_factor[0], self._width_factor[1], self._width_factor[2]])
            eff_speed = speed_cm_per_ms * widthf / current
        stores = eff_speed <= self.max_stored_writing_speed_cm_per_ms

        # Sample every vector at <= sample_step_px (vectorised over all vectors): sample k of a
        # vector of nsamp is at k / (nsamp - 1) of its length and of its time.
        nsamp = np.maximum(1, np.ceil(length_px / self.sample_step_px).astype(np.int64) + 1)
        total = int(nsamp.sum())
        vec = np.repeat(np.arange(n), nsamp)
        if total == 2 * n and (nsamp == 2).all():
            # every vector is shorter than a sample step: its two ends (the common case of a
            # plotted curve of many tiny vectors), without the per-sample bookkeeping
            frac = np.zeros(total)
            frac[1::2] = 1.0
        else:
            first = np.cumsum(nsamp) - nsamp
            k = np.arange(total, dtype=np.int64) - first.take(vec)
            frac = k / np.maximum(nsamp - 1, 1).take(vec)
        sx = dx.take(vec)
        sx *= frac
        sx += x0.take(vec)
        sy = dy.take(vec)
        sy *= frac
        sy += y0.take(vec)
        st = dur_ns.take(vec)
        st *= frac
        st = np.rint(st, out=st).astype(np.int64)
        st += ts.take(vec)

        if int(st.min()) < self.erase_end_ns:
            alive = st >= self.erase_end_ns
            self.samples_lost += int((~alive).sum())
            vec, sx, sy, st = vec[alive], sx[alive], sy[alive], st[alive]
            # A vector none of whose samples survived did not store.
            survived = np.zeros(n, dtype=bool)
            survived[vec] = True
            stores &= survived

        col = np.floor(sx, out=sx).astype(np.int64)
        row = np.floor(sy, out=sy).astype(np.int64)
        all_store = bool(stores.all())
        sstore = None if all_store else stores[vec]
        smode = None if one_mode is not None else modes[vec]

        def select(m, stored):
            """Samples of mode m that stored (or did not): a mask, True (all) or None (none)."""
            if one_mode is not None and m != one_mode:
                return None
            if all_store:
                sel = True if stored else None
            else:
                sel = sstore if stored else ~sstore
            if one_mode is None:
                sel = (smode == m) if sel is True else (None if sel is None else sel & (smode == m))
            if sel is None or sel is True:
                return sel
            return sel if sel.any() else None

        # Stored traces: set the mesh, update the maintained picture (each newly stored pixel once).
        for m in (MODE_STORE, MODE_WRITE_THROUGH, MODE_DEFOCUSED):
            sel = select(m, True)
            if sel is None:
                continue
            flat = self._stencil(row, col, m) if sel is True else self._stencil(row[sel], col[sel], m)
            flat = flat[~self._stored_flat[flat]]       # pixels stored already stay as they are
            if flat.size:
                self._stored_flat[flat] = True
                self._blank = False
                at = flat * 3
                rgb = self._rgb.reshape(-1)
                for c in range(3):                      # one byte plane at a time
                    rgb[at + c] = self._stored_rgb[c]
                self._mark_dirty(flat)

        # Transient light: write-through / non-stored traces with their spot, and
        # the glare of the writing beam on stored traces (centre pixel only).
        parts_f, parts_t, parts_l = [], [], []
        for m in (MODE_STORE, MODE_WRITE_THROUGH, MODE_DEFOCUSED):
            sel = select(m, False)
            if sel is not None:
                r, c, t = (row, col, st) if sel is True else (row[sel], col[sel], st[sel])
                flat, reps = self._stencil(r, c, m, with_reps=True)
                parts_f.append(flat)
                parts_t.append(t if reps is None else np.repeat(t, reps))
                parts_l.append(np.full(flat.size, self._level[m], np.float32))
        glare = self.writing_beam_level - self.stored_level
        if glare > 0 and (all_store or sstore.any()):
            if all_store:
                r, c, t = row, col, st
            else:
                r, c, t = row[sstore], col[sstore], st[sstore]
            inside = self._inside(r, c)
            if inside is None:
                parts_f.append(r * self.width + c)
                parts_t.append(t)
            else:
                parts_f.append(r[inside] * self.width + c[inside])
                parts_t.append(t[inside])
            parts_l.append(np.full(parts_f[-1].size, glare, np.float32))
        if parts_f:
            if len(parts_f) == 1:
                self._add_transient(parts_f[0], parts_t[0], parts_l[0])
            else:
                self._add_transient(np.concatenate(parts_f), np.concatenate(parts_t),
                                    np.concatenate(parts_l))

        ns = int(stores.sum())
        self.vectors_stored += ns
        self.vectors_not_stored += n - ns
        return stores

    def _inside(self, r, c):
        """Mask of the pixels (r, c) on the screen; None when all are."""
        if (r.size == 0 or (int(r.min()) >= 0 and int(r.max()) < self.height
                            and int(c.min()) >= 0 and int(c.max()) < self.width)):
            return None
        return (r >= 0) & (r < self.height) & (c >= 0) & (c < self.width)

    def _mark_dirty(self, flat) -> None:
        self._generation += 1
        if self._full_dirty:
            return
        self._dirty.append(flat)
        self._dirty_count += int(flat.size)
        if self._dirty_count > self.width * self.height // 8:
            self._full_dirty = True
            self._dirty = []
            self._dirty_count = 0

    def _stencil(self, row, col, mode, with_reps=False):
        dr, dc = self._spot[mode]
        if dr.size == 1:
            r, c = row, col
            reps = 1
        else:
            r = (row[:, None] + dr[None, :]).reshape(-1)
            c = (col[:, None] + dc[None, :]).reshape(-1)
            reps = dr.size
        inside = self._inside(r, c)
        flat = r * self.width + c
        if inside is None:
            if with_reps:
                return flat, (None if reps == 1 else np.full(row.size, reps, dtype=np.int64))
            return flat
        if with_reps:
            # keep per-sample bookkeeping aligned: times are repeated per offset
            if reps == 1:
                return flat[inside], inside.astype(np.int64)
            return flat[inside], inside.reshape(-1, reps).sum(axis=1)
        return flat[inside]

    def _add_transient(self, flat, t, level) -> None:
        """Add fading light ``level`` at pixels ``flat`` deposited at times ``t``."""
        if flat.size == 0:
            return
        t = np.asarray(t, dtype=np.int64)
        level = np.broadcast_to(np.asarray(level, dtype=np.float32), t.shape)
        ref = max(self._tr_ref_ns, int(t.max()))
        live = t > ref - self._tr_life_ns
        if not live.all():
            flat, t, level = flat[live], t[live], level[live]
            if flat.size == 0:
                return
        light = (level * np.exp((t - ref) / self.tau_ns)).astype(np.float32)
        old_a = self._tr_a
        if old_a.size and ref != self._tr_ref_ns:
            old_a = old_a * np.float32(math.exp((self._tr_ref_ns - ref) / self.tau_ns))
        idx = np.concatenate([self._tr_u, flat.astype(np.int64, copy=False)])
        w = np.concatenate([old_a, light])
        u, inv = self._group_pixels(idx)
        self._tr_u = u
        # (each pixel's light summed in the order of the samples, as np.unique's grouping would)
        self._tr_a = np.bincount(inv, weights=w, minlength=u.size).astype(np.float32)
        self._tr_ref_ns = ref

    def _group_pixels(self, idx):
        """``np.unique(idx, return_inverse=True)`` for pixel indices, sorting only the distinct
        pixels (a plotted curve lights the same few pixels again and again)."""
        m = idx.size
        if m < 1024:
            return np.unique(idx, return_inverse=True)
        stamp = self._stamp
        if stamp is None:
            stamp = self._stamp = np.empty(self.width * self.height, dtype=np.int32)
        pos = np.arange(m, dtype=np.int32)
        stamp[idx] = pos                    # (whichever occurrence is written last)
        owner = stamp[idx]                  # one occurrence of each pixel stands for all of them
        first = np.flatnonzero(owner == pos)
        order = np.argsort(idx[first])
        u = idx[first[order]]
        rank = np.empty(m, dtype=np.int64)
        rank[first[order]] = np.arange(u.size)
        return u, rank[owner]

    # ------------------------------------------------------------------ erase
    def erase(self, t_ns: int) -> int:
        """Start a whole-screen erase at ``t_ns``; returns the instant the tube is
        ready to write again (t_ns + erase_ns).  The stored picture is gone from
        t_ns; the face flashes and then settles to the background glow."""
        t = int(t_ns)
        if t < self.time_ns:
            raise ValueError(f"erase({t}) is before the tube's time {self.time_ns}")
        self.advance_to(t)
        if self.is_erasing(t):
            # The erase circuit is already running: a second request changes nothing.
            return self.erase_end_ns
        self.erase_start_ns = t
        self.erase_end_ns = t + self.erase_ns
        self.erase_count += 1
        if not self._blank:
            self._stored.fill(False)
            self._fill_rgb(self._bg_rgb)
            self._blank = True
        self._generation += 1
        self._full_dirty = True
        self._dirty = []
        return self.erase_end_ns

    def _erase_level(self, t: int) -> float:
        """Whole-face light during an erase, at time t (erase in progress)."""
        u = (t - self.erase_start_ns) / self.erase_ns
        if u < self.flash_fraction:
            return self.flash_level
        f = (u - self.flash_fraction) / max(1e-9, 1.0 - self.flash_fraction)
        return self.flash_level + (self.background_level - self.flash_level) * f

    # ------------------------------------------------------------------ read-out
    def stored_mask(self) -> np.ndarray:
        """H x W bool: which points of the storage target are written (a copy)."""
        return self._stored.copy()

    def _transient_light(self):
        """Flat pixel indices (unique) and their fading light at time_ns."""
        if not self._tr_u.size:
            return None, None
        age = self.time_ns - self._tr_ref_ns
        if age >= self._tr_life_ns:
            return None, None
        return self._tr_u, self._tr_a * np.float32(math.exp(-age / self.tau_ns))

    def luminance(self) -> np.ndarray:
        """H x W float32: light emitted at time_ns (1.0 = flash level)."""
        if self.is_erasing():
            out = np.full((self.height, self.width), self._erase_level(self.time_ns), np.float32)
        else:
            out = np.where(self._stored, np.float32(self.stored_level),
                           np.float32(self.background_level)).astype(np.float32)
        u, light = self._transient_light()
        if u is not None:
            flat = out.reshape(-1)
            flat[u] = flat[u] + light.astype(np.float32)
        return out

    def image(self, out: np.ndarray | None = None, size=None) -> np.ndarray:
        """H x W x 3 uint8: what the eye sees at time_ns (green on dark).

        With ``out`` (an H x W x 3 uint8 array the caller keeps and does not
        modify), successive calls only patch what changed since the previous
        call into the same ``out``: the pixels stored since, and the fading
        light's pixels.  A stored picture is thus not redrawn every frame.

        With ``size=(w, h)`` (at most the tube's pixels) the face as shown at that size,
        h x w x 3: its light (``luminance``) averaged over each shown pixel, then coloured.
        A still picture (nothing stored, erased or fading since the last such call at this
        size) is not averaged again: it is the same picture.
        """
        if size is not None:
            area, (w, h) = shown_area(self, self.height, self.width, size)
            if area is not None:
                if out is None:
                    out = np.empty((h, w, 3), dtype=np.uint8)
                elif out.shape != (h, w, 3) or out.dtype != np.uint8:
                    raise ValueError(f"out must be a {h}x{w}x3 uint8 array")
                still = not self.is_erasing() and self._transient_light()[0] is None
                key = (w, h, self.stored_level, self.background_level, self._generation)
                cache = self._shown_cache
                if still and cache is not None and cache[0] == key:
                    np.copyto(out, cache[1])
                    return out
                level = area(self.luminance())
                q = np.minimum(np.maximum(level, 0.0) * np.float32(255.0) + np.float32(0.5),
                               np.float32(255.0)).astype(np.uint8)
                for c in range(3):
                    np.take(self._lut[c], q, out=out[:, :, c])
                self._shown_cache = (key, out.copy()) if still else None
                return out
        reuse = out is not None and out is self._last_out and not self._full_dirty
        if out is None:
            out = np.empty((self.height, self.width, 3), dtype=np.uint8)
        elif out.shape != (self.height, self.width, 3) or out.dtype != np.uint8:
            raise ValueError(f"out must be a {self.height}x{self.width}x3 uint8 array")
        erasing = self.is_erasing()
        flat = out.reshape(-1)
        if erasing:
            level = self._erase_level(self.time_ns)
            out[...] = self._rgb_of(level)
            self._full_dirty = True
        elif reuse:
            patch = self._dirty + [self._last_u]
            if patch:
                at = np.concatenate(patch) * 3
                src = self._rgb.reshape(-1)
                for c in range(3):
                    flat[at + c] = src[at + c]
        else:
            np.copyto(out, self._rgb)
        self._dirty = []
        self._dirty_count = 0
        self._last_out = out if not erasing else None
        self._full_dirty = erasing
        self._last_u = np.zeros(0, dtype=np.int64)
        u, light = self._transient_light()
        if u is not None:
            if erasing:
                base = np.float32(level)
            else:
                base = np.where(self._stored_flat[u], np.float32(self.stored_level),
                                np.float32(self.background_level))
            # light -> 8-bit level -> P1 colour through a 256-entry table, one channel at a time
            q = np.minimum((base + light) * np.float32(255.0) + np.float32(0.5),
                           np.float32(255.0)).astype(np.uint8)
            at = u * 3
            for c in range(3):
                flat[at + c] = self._lut[c][q]
            if self._last_out is out:
                self._last_u = u
        return out

    def clear(self) -> None:
        """Power-on state: nothing stored, no light, no erase running (keeps time)."""
        self._generation += 1
        self._stored.fill(False)
        self._fill_rgb(self._bg_rgb)
        self._blank = True
        self._tr_u = self._tr_u[:0]
        self._tr_a = self._tr_a[:0]
        self.erase_start_ns = None
        self._full_dirty = True
        self._dirty = []
