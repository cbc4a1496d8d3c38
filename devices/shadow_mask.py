"""The shadow-mask colour CRT: three guns, a perforated mask, and a screen of phosphor dots.

Three electron guns (red, green, blue) share one deflection yoke.  A thin steel
*shadow mask* a short distance behind the screen is perforated with holes; the
three beams cross at each hole from slightly different angles, so each beam
passes the hole and lands on a dot of *its own* phosphor only -- the other two
dots of the triad are in that beam's shadow.  Most of the beam current hits the
steel: the holes pass only ~15-20 % of it (typical delta-gun masks, which is
why shadow-mask tubes needed far more beam current than monochrome ones).

Mask types (``mask``):

* ``"delta"``           -- delta-gun tube: round holes on a triangular (hexagonal)
                           lattice, each hole serving a triangle of R, G, B dots.
* ``"aperture_grille"`` -- Trinitron-style: vertical slits, phosphor in vertical
                           R, G, B stripes.
* ``"slot"``            -- in-line gun slot mask: vertical slots broken by bridges,
                           adjacent columns staggered by half a slot.

The mask pitch is physical: ``dot_pitch_mm`` (the distance between neighbouring
dots of one colour, which on a delta mask is the hole spacing) on a face
``screen_width_mm`` wide; the default is a 14-inch colour monitor of the VGA
era, 0.28 mm on 264 mm, about 943 triads across (see ``DOT_PITCH_MM``).
``triads_across`` (the number of triads, i.e. hole columns, across the screen
width) overrides both.  A triad is ``width / triads_across`` render pixels
wide: the dots are drawn as dots from about 4 render pixels per triad (a
render about 3,800 pixels across at the default pitch); at fewer they blend,
as they do for a viewer at arm's length.  ``transmission`` is each gun's share of the screen that its
beam reaches through the mask (= mask open area), default 0.2.
``convergence_error_px`` gives, per gun, how far (dx, dy render pixels) its beam
lands from where it should: a misconverged tube shows colour fringes at edges.

Rendering: the tube is drawn at ``width`` x ``height`` *render pixels*, an
integer multiple of the raster it is driven by (``raster_width`` x
``raster_height``), so zoomed in (several render pixels per triad) the dot
structure is visible.  Each raster pixel's spot covers its block of render
pixels; the light a gun leaves there is the spot's current times the mask
coverage of that gun's phosphor dots.

Persistence: each gun's phosphor decays exponentially (``decay_to_10pct_s``);
P22-family screens (sulphide / oxysulphide): the europium red decays to 10 %
in about a millisecond, the sulphide green and blue in tens of microseconds
(order-of-magnitude values from the phosphor data sheets; a parameter here).
Like ``devices.crt``, the state is kept lazily scaled and ``image`` shows what a
viewer perceives (a leaky integrator of ``eye_tau_s``), exact for exponentials.

It takes the raster scan-out's colour interface: ``excite_lines(rows, rgb, t_ns)``.
"""
from __future__ import annotations

import math

import numpy as np

from devices.crt import shown_area

GUNS = ("red", "green", "blue")
MASK_TYPES = ("delta", "aperture_grille", "slot")
DEFAULT_TRANSMISSION = 0.2          # typical delta-gun shadow masks pass ~15-20 % of the beam current
# The default mask: a 14-inch VGA/SVGA colour monitor of around 1990.  0.28 mm is the dot pitch
# monitor data sheets of that time quote most often (nearest dots of one colour; on a delta mask the
# hole spacing).  A 14-inch tube shows about a 13-inch (330 mm) diagonal; a 4:3 picture on it is
# 0.8 x 330 = 264 mm wide (derived from the diagonal, not a quoted figure), so 264 / 0.28 = 943
# triads across.  (Before this, the default was width / 4 triads: 320 across a 1280-pixel render,
# a 0.83 mm pitch on that face -- three times too coarse.)
DOT_PITCH_MM = 0.28
SCREEN_WIDTH_MM = 264.0
# Decay to 10 % of initial light (s), red / green / blue: P22 sulphide/oxysulphide family (approximate).
P22_DECAY_TO_10PCT_S = (1.0e-3, 60e-6, 25e-6)
EYE_TAU_S = 1.0 / 50.0
REFERENCE_REFRESH_HZ = 60.0
TONE_GAIN = 2.5
RESCALE_AFTER_TAU = 20.0
SLOT_FILL = 0.8                     # slot mask: slot length / vertical slot pitch (rest is bridge)
SUPERSAMPLE = 4                     # mask coverage is averaged over SUPERSAMPLE^2 points per render pixel


def _delta_dots(px, py, pitch, radius, gun):
    """True where (px, py) lies on a phosphor dot of ``gun`` of a delta-triad screen.

    Holes sit on a triangular lattice: rows ``pitch * sqrt(3) / 2`` apart, holes
    ``pitch`` apart in a row, odd rows shifted by half a pitch.  The three dots
    of a triad sit ``pitch / 3`` from the hole's axis at 0, 120 and 240 degrees,
    so all dots together form a finer triangular lattice ``pitch / sqrt(3)`` apart
    (turned 30 degrees from the hole lattice) and no two dots touch.
    """
    row_h = pitch * math.sqrt(3) / 2
    ang = math.radians(120 * gun)
    ox, oy = pitch / 3 * math.cos(ang), -pitch / 3 * math.sin(ang)   # screen rows grow downwards
    qx, qy = px - ox, py - oy
    j0 = np.floor(qy / row_h)
    hit = np.zeros(np.broadcast(px, py).shape, dtype=bool)
    for j in (j0, j0 + 1):
        shift = (j % 2) * (pitch / 2)
        cx = np.round((qx - shift) / pitch) * pitch + shift
        cy = j * row_h
        hit |= (qx - cx) ** 2 + (qy - cy) ** 2 <= radius * radius
    return hit


def mask_coverage(width: int, height: int, triads_across: float, mask: str = "delta",
                  transmission: float = DEFAULT_TRANSMISSION, supersample: int = SUPERSAMPLE) -> np.ndarray:
    """(3, height, width) float32: fraction of each render pixel covered by each gun's phosphor dots."""
    if mask not in MASK_TYPES:
        raise ValueError(f"mask {mask!r} not one of {MASK_TYPES}")
    if not 0 < transmission < 1 / 3:
        raise ValueError("mask transmission per gun must lie in (0, 1/3): three guns share the open area")
    if not triads_across > 0:
        raise ValueError("triads_across must be positive")
    pitch = width / float(triads_across)         # render pixels per triad, horizontally
    ss = int(supersample)
    sub = (np.arange(ss) + 0.5) / ss
    out = np.zeros((3, height, width), dtype=np.float32)
    xs = (np.arange(width)[:, None] + sub[None, :]).reshape(-1)                 # (W*ss,)
    chunk = max(1, 2_000_000 // max(1, xs.size * ss))
    for r0 in range(0, height, chunk):
        r1 = min(height, r0 + chunk)
        ys = (np.arange(r0, r1)[:, None] + sub[None, :]).reshape(-1)            # (rows*ss,)
        py, px = ys[:, None], xs[None, :]
        for g in range(3):
            if mask == "delta":
                radius = pitch * math.sqrt(transmission * math.sqrt(3) / 2 / math.pi)
                hit = _delta_dots(px, py, pitch, radius, g)
            elif mask == "aperture_grille":
                centre = (g + 0.5) / 3
                hit = np.broadcast_to(np.abs(((px / pitch - centre + 0.5) % 1.0) - 0.5) <= transmission / 2,
                                      (py.shape[0], px.shape[1]))
            else:
                centre = (g + 0.5) / 3
                width_frac = transmission / SLOT_FILL
                col = np.floor(px / pitch)
                in_col = np.abs(((px / pitch - centre + 0.5) % 1.0) - 0.5) <= width_frac / 2
                phase = (py / pitch + 0.5 * (col % 2)) % 1.0
                hit = in_col & (phase < SLOT_FILL)
            out[g, r0:r1] = hit.reshape(r1 - r0, ss, width, ss).mean(axis=(1, 3))
    return out


class ShadowMaskCRT:
    """A shadow-mask colour tube of ``width`` x ``height`` render pixels."""

    def __init__(self, width: int, height: int, *, raster_width: int | None = None,
                 raster_height: int | None = None, triads_across: float | None = None,
                 dot_pitch_mm: float = DOT_PITCH_MM, screen_width_mm: float = SCREEN_WIDTH_MM,
                 mask: str = "delta", transmission: float = DEFAULT_TRANSMISSION,
                 convergence_error_px=((0, 0), (0, 0), (0, 0)),
                 decay_to_10pct_s=P22_DECAY_TO_10PCT_S, eye_tau_s: float = EYE_TAU_S,
                 exposure: float = 1.0, time_ns: int = 0):
        width, height = int(width), int(height)
        raster_width = width if raster_width is None else int(raster_width)
        raster_height = height if raster_height is None else int(raster_height)
        if width <= 0 or height <= 0 or raster_width <= 0 or raster_height <= 0:
            raise ValueError("sizes must be positive")
        if width % raster_width or height % raster_height:
            raise ValueError(f"render size {width} x {height} must be a whole multiple of the raster "
                             f"{raster_width} x {raster_height}")
        self.scale_x, self.scale_y = width // raster_width, height // raster_height
        self.width, self.height = width, height
        self.raster_width, self.raster_height = raster_width, raster_height
        if triads_across is None:
            if not (dot_pitch_mm > 0 and screen_width_mm > 0):
                raise ValueError("dot_pitch_mm and screen_width_mm must be positive")
            triads_across = screen_width_mm / dot_pitch_mm
        self.triads_across = float(triads_across)
        self.screen_width_mm = float(screen_width_mm)
        self.mask_type = mask
        self.transmission = float(transmission)
        conv = np.asarray(convergence_error_px, dtype=np.float64)
        if conv.shape != (3, 2) or not np.all(np.isfinite(conv)):
            raise ValueError("convergence_error_px needs one (dx, dy) per gun")
        self.convergence_error_px = tuple((int(round(dx)), int(round(dy))) for dx, dy in conv)
        decay = tuple(float(d) for d in decay_to_10pct_s)
        if len(decay) != 3 or min(decay) <= 0:
            raise ValueError("decay_to_10pct_s needs three positive times (red, green, blue)")
        if not eye_tau_s > 0 or not exposure > 0:
            raise ValueError("eye_tau_s and exposure must be positive")
        self.decay_to_10pct_s = decay
        self.eye_tau_s = float(eye_tau_s)
        self.exposure = float(exposure)
        self.coverage = mask_coverage(width, height, self.triads_across, mask, self.transmission)
        tau_s = np.array(decay) / math.log(10.0)
        if np.any(np.abs(tau_s - self.eye_tau_s) < 1e-3 * self.eye_tau_s):
            raise ValueError("a phosphor decay constant equals the eye's time constant")
        # channels: 0..2 the guns' phosphor light stores, 3..5 the eye's integrators of them
        self._tau_ns = np.concatenate([tau_s, np.full(3, self.eye_tau_s)]) * 1e9
        self._state = np.zeros((6, height, width), dtype=np.float32)
        self._time_ns = int(time_ns)
        self._t_ref_ns = np.full(6, self._time_ns, dtype=np.int64)
        self.pixels_excited = 0

    # ------------------------------------------------------------------ properties
    @property
    def time_ns(self) -> int:
        return self._time_ns

    @property
    def dot_pitch_mm(self) -> float:
        """The mask's pitch on the stated face width (``screen_width_mm`` / ``triads_across``)."""
        return self.screen_width_mm / self.triads_across

    @property
    def mask_pitch_px(self) -> float:
        """Render pixels per triad, horizontally."""
        return self.width / self.triads_across

    def mean_transmission(self) -> np.ndarray:
        """(3,) fraction of the screen each gun's beam reaches through the mask."""
        return self.coverage.mean(axis=(1, 2))

    # ------------------------------------------------------------------ time
    def advance_to(self, t_ns) -> None:
        t = int(t_ns)
        if t < self._time_ns:
            raise ValueError(f"the tube cannot go back in time: advance_to({t}) < time_ns {self._time_ns}")
        self._time_ns = t
        age = (t - self._t_ref_ns) / self._tau_ns
        for j in np.nonzero(age > RESCALE_AFTER_TAU)[0]:
            self._state[j] *= np.float32(math.exp(-age[j]))
            self._t_ref_ns[j] = t

    def _scales(self) -> np.ndarray:
        return np.exp(-(self._time_ns - self._t_ref_ns) / self._tau_ns)

    # ------------------------------------------------------------------ beams
    def excite_lines(self, rows, rgb, t_ns) -> None:
        """Excite raster lines: ``rows`` (n,) raster rows, ``rgb`` (n, raster_width, 3) beam
        currents of the three guns in [0, 1], ``t_ns`` (n, raster_width) int64 pixel times,
        every one <= ``time_ns``.  Vectorised over all lines; each gun lights only its own
        phosphor dots (the mask coverage), displaced by its convergence error."""
        rows = np.asarray(rows, dtype=np.int64)
        rgb = np.asarray(rgb, dtype=np.float32)
        t = np.asarray(t_ns, dtype=np.int64)
        n = rows.size
        if rgb.shape != (n, self.raster_width, 3) or t.shape != (n, self.raster_width):
            raise ValueError("excite_lines needs rows (n,), rgb (n, raster_width, 3), t_ns (n, raster_width)")
        if n == 0:
            return
        if int(t.max()) > self._time_ns:
            raise ValueError("pixel times later than time_ns: advance_to the end of the batch first")
        if rows.min() < 0 or rows.max() >= self.raster_height:
            raise ValueError("raster rows outside the tube")
        sx, sy = self.scale_x, self.scale_y
        # Decay weights, separable: exact per line, per-pixel offset taken from the first line
        # (pixel offsets within a line differ between lines by at most 1 ns of rounding).
        t_line = t[:, 0]
        dt_px = (t[0] - t[0, 0]).astype(np.float64)
        contiguous = n == 1 or bool(np.all(np.diff(rows) == 1))
        for g in range(3):
            v = rgb[:, :, g]
            if not v.any():
                continue
            for j in (g, g + 3):                     # the phosphor store and the eye integrator
                tau = self._tau_ns[j]
                w_line = np.exp((t_line - self._t_ref_ns[j]) / tau).astype(np.float32)
                w_px = np.exp(dt_px / tau).astype(np.float32)
                e = v * w_line[:, None] * w_px[None, :]
                self._add_gun(j, g, rows, e, sx, sy, contiguous)
        self.pixels_excited += n * self.raster_width

    def _add_gun(self, j, g, rows, e, sx, sy, contiguous) -> None:
        dx, dy = self.convergence_error_px[g]
        up = e
        if sy > 1:
            up = np.repeat(up, sy, axis=0)
        if sx > 1:
            up = np.repeat(up, sx, axis=1)
        W, H = self.width, self.height
        c0, c1 = max(0, dx), min(W, W + dx)            # destination columns
        s0, s1 = c0 - dx, c1 - dx                      # source columns
        if c1 <= c0:
            return
        if contiguous:
            r0 = int(rows[0]) * sy + dy
            r1 = r0 + up.shape[0]
            a, b = max(0, r0), min(H, r1)
            if b <= a:
                return
            src = up[a - r0:b - r0, s0:s1]
            self._state[j, a:b, c0:c1] += self.coverage[g, a:b, c0:c1] * src
            return
        tr = (rows[:, None] * sy + np.arange(sy)[None, :]).reshape(-1) + dy
        ok = (tr >= 0) & (tr < H)
        tr = tr[ok]
        src = up[ok][:, s0:s1]
        self._state[j, tr, c0:c1] += self.coverage[g, tr, c0:c1] * src

    # ------------------------------------------------------------------ read-out
    def gun_light(self) -> np.ndarray:
        """(3, H, W) float32: light each gun's phosphor emits at ``time_ns`` (linear, per unit time
        relative to the excitation: energy E leaves E / tau now, decaying with tau)."""
        s = self._scales()
        out = np.empty((3, self.height, self.width), dtype=np.float32)
        for g in range(3):
            out[g] = self._state[g] * np.float32(s[g] * 1e9 / self._tau_ns[g])
        return out

    def luminance(self) -> np.ndarray:
        """H x W float32: the light the screen emits now, all three phosphors together."""
        return self.gun_light().sum(axis=0)

    def perceived(self) -> np.ndarray:
        """(3, H, W) float32: each phosphor's light as integrated by a viewer's eye (leaky, eye_tau_s).

        For an excitation E of age a: ``E / (tau_e - tau) * (exp(-a / tau_e) - exp(-a / tau))``.
        """
        s = self._scales()
        out = np.empty((3, self.height, self.width), dtype=np.float32)
        te = self._tau_ns[3]
        for g in range(3):
            k = 1e9 / (te - self._tau_ns[g])
            out[g] = self._state[g + 3] * np.float32(s[g + 3] * k) - self._state[g] * np.float32(s[g] * k)
        return np.maximum(out, 0.0)

    def image(self, size=None) -> np.ndarray:
        """H x W x 3 uint8: what a viewer sees.  Exposure: a full-on dot refreshed at 60 Hz
        averages a perceived 1.0, tone-mapped by ``255 * (1 - exp(-TONE_GAIN * v))``.

        With ``size=(w, h)`` (at most the tube's pixels) the picture as shown at that size:
        each gun's perceived light averaged over each shown pixel (triads and all), then
        tone-mapped."""
        p = self.perceived()
        if size is not None:
            area, (w, h) = shown_area(self, self.height, self.width, size)
            if area is not None:
                small = np.empty((3, h, w), dtype=np.float32)
                for g in range(3):
                    area(p[g], small[g])
                p = small
        rgb = np.moveaxis(p, 0, -1) * np.float32(-TONE_GAIN * self.exposure / REFERENCE_REFRESH_HZ)
        np.exp(rgb, out=rgb)
        return np.clip(255.0 * (1.0 - rgb) + 0.5, 0, 255).astype(np.uint8)

    def clear(self) -> None:
        self._state.fill(0)
        self._t_ref_ns[:] = self._time_ns
