"""The cathode-ray tube: beam energy in, phosphor light out, decaying exactly in simulated time.

Contract (docs/architecture.md)::

    crt = CRT(width=1024, height=1024, phosphor="P31")
    crt.time_ns                  # the instant the stored light refers to
    crt.advance_to(t_ns)         # decay everything from time_ns to t_ns (never backwards)
    crt.deposit(x, y, t_ns, energy)   # samples with t_ns <= time_ns, each decayed from its own t
    crt.luminance()              # H x W float32, instantaneous emitted light (linear)
    crt.image()                  # H x W x 3 uint8, what an eye or a camera sees
    crt.image(out=buffer)        #   ... written into a caller's H x W x 3 uint8 array
    crt.image(size=(w, h))       # h x w x 3 uint8, the picture as shown at that size (w <= W, h <= H)
    crt.set_phosphor(name); crt.clear()

How the tube keeps its state
----------------------------
Every decay component k of every phosphor layer has its own *channel* A_k; a
sample of energy E deposited at time t adds ``E * weight_k`` decayed to now,
``E * weight_k * exp(-(time_ns - t) / tau_k)``. The light emitted now is
``sum_k A_k``. Because each component is a pure exponential, the decay is
exact whatever the step sizes of ``advance_to``.

The channels are kept *lazily scaled*: channel k stores its values as of a
reference instant ``t_ref_k``; the true value is ``stored * exp(-(time_ns -
t_ref_k) / tau_k)``. ``advance_to`` therefore costs nothing for a channel
until its scale has fallen by ``exp(-RESCALE_AFTER_TAU)``; then the channel is
rescaled in place (float32, no allocation) and its reference moves to now.
Deposits are weighted by ``exp((t - t_ref_k) / tau_k)``, bounded by the same
limit, so float32 never overflows. The scale is computed from the integer
nanosecond difference each time, so splitting a step changes nothing.

Channels are stored in *banks*: two channels of similar time constant share
one complex64 array (real and imaginary part), so that one ``np.add.at``
scatters a sample into both at once (the scatter is the cost of a deposit);
an odd channel out -- the fastest, which dies first -- has a float32 bank of
its own. Only the spot classes that have been lit are rescaled. A pair's
weights are worked out by complex arithmetic too (``age * (a + ib) + (c + id)``
is the two channels' float32 arithmetic, part by part, in one pass). A bank's
rows are ``BANK_ROW_PAD`` values longer than the screen's: rows a power of two
of bytes apart share the processor's cache sets, and a steep line, one row per
sample, then costs the scatter several times more. A sample's place in a bank is
``class * H * stride + row * stride + column``, worked out in int32 from
coordinates checked to be on the screen.

Float32 has no flush-to-zero in numpy, and arithmetic on denormal numbers is
some twenty times slower than on normal ones, so the tube flushes light that
is far below anything visible: a deposit whose stored weight would be under
``exp(FLUSH_BELOW_LN)`` (1.8e-35 of a unit hit) adds nothing, and a channel
whose every value has decayed below float32's smallest normal number (known
from a running upper bound of what was deposited into it) is zeroed instead
of multiplied.

The beam spot
-------------
The spot is a Gaussian whose width grows with beam current. Blurring at
deposit time would cost a stencil per sample, so deposits are sorted into
three *spot classes* by energy per sample (callers sample the beam at a fixed
time step, so energy per sample is proportional to beam current):
``energy < spot_energy_edges[0]`` is a dim, narrow spot, up to
``spot_energy_edges[1]`` the normal spot, above it a bright, wide one. Each
class keeps its own area of every channel and is blurred with its own spot
(``spot_sigma_px``) when the picture is read out. The blur keeps energy, so a
wider spot is also dimmer at its centre. Brightness where the beam dwells
comes for free: a slow beam leaves more samples, hence more energy, per pixel.

The read-out blur has the variance of the class's Gaussian sampled at pixel
centres (sigma^2 for a spot of a pixel or more; less for a narrower one) and is
built from binomial [1, 2, 1] / 4 passes (each adds 1/2 px^2 of variance; a repeated
binomial converges on the Gaussian) plus, for the remainder, one 3-tap
[a, 1 - 2a, a] pass (variance 2a). A pass is two whole-image additions, so the
cost grows with sigma^2, not with the kernel's width. The classes share the
work: the widest class is blurred by the difference of its variance and the
next one's, the next class is added and the sum blurred on, and so on
(a Gaussian of variance v1 followed by one of v2 is a Gaussian of v1 + v2).
The composite stays within a few per cent of the sampled Gaussian's peak. The
read-out runs in strips of rows (``STRIP_PIXELS``) so that its work stays in
the processor's cache; each strip computes the few rows of its neighbours the
vertical passes reach, so strips join without a seam.

What the eye sees
-----------------
A fast phosphor (P31, P4) has faded to 10 % a third of a millisecond after
the beam leaves, so the *instantaneous* emission (``luminance``) shows only a
comet at the beam. ``image`` models a viewer instead: a leaky integrator of
time constant ``eye_tau_s`` (1/50 s) applied to the emitted light,

    P(t) = (1 / tau_e) * integral L(s) exp(-(t - s) / tau_e) ds .

For one component ``E w exp(-a / tau)`` of age a this is exactly
``E w tau / (tau_e - tau) * (exp(-a / tau_e) - exp(-a / tau))``, so one
extra channel per layer (decaying with tau_e) makes the perceived image exact
and as cheap as the phosphor itself.

Tone map and exposure: the time-average of P is the emitted light averaged
over time. The exposure is set so that a line drawn at full intensity
(energy 1.0 per pixel of its length, with the normal spot) refreshed at
60 Hz has a time-averaged perceived value of 1.0 at its centre; the tone
curve ``255 * (1 - exp(-TONE_GAIN * value))`` maps that to 234 (92 %). At
30 Hz refresh the average halves and a fast phosphor's perceived brightness
swings within each frame (the integrator forgets 80 % of a flash in 1/30 s):
that swing is the flicker a viewer sees. The curve is applied through a
lookup table of ``TONE_LUT_SIZE`` steps (within one 8-bit level of the
curve), far cheaper than an exponential per pixel and channel.

The picture at the size it is shown
-----------------------------------
``image(size=(w, h))`` makes the picture a window shows in w x h pixels without making the
full one: each spot class's channels are combined at the tube's resolution (the one pass
that reads them), averaged over the area of each shown pixel (``AreaAverage``: a box as
wide as a shown pixel below ``TENT_FROM`` tube pixels a shown one, a tent above, whose
extra spread the spot's blur gives up), blurred with the spot's variance in shown pixels
(sigma^2 / s^2; the blur's passes as a banded matrix folded into the averaging's, so each
class costs two banded products and the classes are simply added) and tone-mapped at the
shown size.  Averaging the light
before the tone curve is what an eye does with detail it cannot resolve; it makes the
picture a little brighter than the full one averaged level by level where the curve bends
within a shown pixel (tests/devices/test_crt_shown_size.py states by how much).
"""
from __future__ import annotations

import math

import numpy as np

from devices.phosphor import Phosphor, get_phosphor

EYE_TAU_S = 1.0 / 50.0           # viewer's integration time (flicker fusion of a relaxed eye)
REFERENCE_REFRESH_HZ = 60.0      # the refresh rate that looks "full brightness"
TONE_GAIN = 2.5                  # tone curve: 1 - exp(-gain * value)
RESCALE_AFTER_TAU = 20.0         # rescale a lazily scaled channel after e^-20 of decay
DEFAULT_SPOT_SIGMA_PX = (0.6, 1.0, 1.7)    # dim / normal / bright spot, on a 1024-pixel tube
DEFAULT_SPOT_ENERGY_EDGES = (0.5, 2.0)     # energy per sample that separates the classes
MIN_SPOT_SIGMA_PX = 0.25         # a narrower spot lights a single pixel
FLUSH_BELOW_LN = -80.0           # stored weights under e^-80 are flushed to zero (see above)
TONE_LUT_SIZE = 65536            # steps of the tone-curve lookup table
STRIP_PIXELS = 1 << 16           # read-out works in strips of about this many pixels
# samples deposited at once (their work buffers are some 40 bytes each): samples in band order
# (``deposit_indexed``) gain from chunks that stay in the processor's cache; samples in any order
# (``deposit``) do not, measured, and go in larger ones
DEPOSIT_CHUNK = 1 << 18
INDEXED_CHUNK = 1 << 16
INDEX_BLOCK = 1 << 16            # a deposit's pixel index is worked out in blocks of this many samples
# a bank's rows are longer than the screen's by this many values (the pad stays dark): rows a
# power of two of bytes apart map to the same cache sets. Measured on a 1024-column tube, the
# scatter of a vertical line costs 3.7 times as much unpadded, that of random vectors 1.3 times;
# 8 was as good as any of 2 to 24 and better than 1, 32 or 64
BANK_ROW_PAD = 8
TONE_TOP_VALUE = 16.0            # perceived values above this are shown as this (16x overexposed)

_LN_FLT_MIN = math.log(float(np.finfo(np.float32).tiny))     # -87.3: float32's smallest normal
_LEVEL_TOP = math.log(255.0 / 0.5) / TONE_GAIN               # value the curve shows as 255


# ---------------------------------------------------------------------- the spot
def gaussian_kernel(sigma_px: float) -> np.ndarray:
    """Normalised 1-D Gaussian taps out to 3 sigma (a single tap for a spot under 0.25 px)."""
    if sigma_px < MIN_SPOT_SIGMA_PX:
        return np.ones(1, dtype=np.float32)
    radius = int(math.ceil(3.0 * sigma_px))
    u = np.arange(-radius, radius + 1, dtype=np.float64)
    k = np.exp(-0.5 * (u / sigma_px) ** 2)
    return (k / k.sum()).astype(np.float32)


def _spot_variance(sigma_px: float) -> float:
    """Variance (px^2) of the spot: that of the Gaussian sampled at pixel centres.

    For a spot of a pixel or more this is sigma^2; a narrower one puts less light
    into the neighbouring pixels than sigma^2 would say (0.25 px: almost none).
    """
    k = gaussian_kernel(sigma_px).astype(np.float64)
    u = np.arange(len(k)) - len(k) // 2
    v = float((k * u * u).sum())
    return v if v > 1e-6 else 0.0


def _blur_plan(variance: float):
    """``(units, r)``: variance = units * 1/2 (binomial [1,2,1] passes) + 2a (one [a, 1-2a, a]).

    The 3-tap pass is applied unnormalised as ``[r, 1, r]`` with ``r = a / (1 - 2a)``
    (0 when there is no remainder). Returns also the gain of the unnormalised passes
    along one axis.
    """
    units = int(variance / 0.5 + 1e-9)
    rest = variance - 0.5 * units
    r = 0.0
    if rest > 1e-6:
        a = rest / 2.0
        r = a / (1.0 - 2.0 * a)
    return units, r, 4.0 ** units * (1.0 + 2.0 * r)


def spot_kernel(sigma_px: float) -> np.ndarray:
    """The normalised 1-D taps of the spot blur the tube applies for ``sigma_px``."""
    units, r, _ = _blur_plan(_spot_variance(sigma_px))
    k = np.ones(1)
    for _ in range(units):
        k = np.convolve(k, [1.0, 2.0, 1.0])
    if r:
        k = np.convolve(k, [r, 1.0, r])
    return (k / k.sum()).astype(np.float32)


class _SpotBlur:
    """Separable binomial blur of an H x W float32 image in place, zero outside the screen.

    Keeps its own work buffers, so a blur allocates nothing. ``apply`` returns the
    gain of the unnormalised passes (the caller divides it out, or folds it into a scale).
    """

    def __init__(self, height: int, width: int):
        self._work = np.empty((height, width), dtype=np.float32)
        self._column = np.empty(height, dtype=np.float32)
        self.row = np.empty(width, dtype=np.float32)

    def apply(self, img: np.ndarray, variance: float, variance_y: float | None = None) -> float:
        """Blur ``img`` (C-contiguous, at most as many rows as the buffers; same width) with
        ``variance`` along its rows and ``variance_y`` (default the same) along its columns."""
        n = img.shape[0]
        self.work = self._work[:n]
        self.column = self._column[:n]
        units, r, gain = _blur_plan(variance)
        units_y, r_y, gain_y = (units, r, gain) if variance_y is None else _blur_plan(variance_y)
        for _ in range(units):
            self._binomial_rows(img)
        if r:
            self._three_tap_rows(img, r)
        for _ in range(units_y):
            self._binomial_columns(img)
        if r_y:
            self._three_tap_columns(img, r_y)
        return gain * gain_y

    def _binomial_rows(self, a: np.ndarray) -> None:
        # [1, 1] to the right then [1, 1] to the left = [1, 2, 1], each one flat addition
        b = self.work
        af, bf = a.reshape(-1), b.reshape(-1)
        np.add(af[1:], af[:-1], out=bf[1:])
        b[:, 0] = a[:, 0]                          # nothing comes in from the left edge
        np.copyto(self.column, a[:, -1])
        np.add(bf[:-1], bf[1:], out=af[:-1])
        np.add(b[:, -1], self.column, out=a[:, -1])    # right edge: a[-2] + 2 a[-1]

    def _binomial_columns(self, a: np.ndarray) -> None:
        b = self.work
        w = a.shape[1]
        af, bf = a.reshape(-1), b.reshape(-1)
        np.add(af[w:], af[:-w], out=bf[w:])
        b[0] = a[0]
        np.copyto(self.row, a[-1])
        np.add(bf[:-w], bf[w:], out=af[:-w])
        np.add(b[-1], self.row, out=a[-1])

    def _three_tap_rows(self, a: np.ndarray, r: float) -> None:
        if a.shape[1] < 2:
            return                                 # both neighbours are off the screen
        b = self.work
        af, bf = a.reshape(-1), b.reshape(-1)
        np.add(af[:-2], af[2:], out=bf[1:-1])
        b[:, 0] = a[:, 1]
        b[:, -1] = a[:, -2]
        np.multiply(b, np.float32(r), out=b)
        np.add(a, b, out=a)

    def _three_tap_columns(self, a: np.ndarray, r: float) -> None:
        if a.shape[0] < 2:
            return
        b = self.work
        np.add(a[:-2], a[2:], out=b[1:-1])
        b[0] = a[1]
        b[-1] = a[-2]
        np.multiply(b, np.float32(r), out=b)
        np.add(a, b, out=a)


def gaussian_blur(img: np.ndarray, sigma_px: float) -> np.ndarray:
    """Blur an H x W image with the tube's spot of ``sigma_px`` (energy kept; numpy only).

    The spot is the binomial approximation of a Gaussian of the same variance
    (see ``spot_kernel``); light that falls off the screen is lost.
    """
    variance = _spot_variance(sigma_px)
    out = np.array(img, dtype=np.float32, copy=True)
    if variance == 0.0 or out.size == 0:
        return out
    gain = _SpotBlur(*out.shape).apply(out, variance)
    out *= np.float32(1.0 / gain)
    return out


# ---------------------------------------------------------------------- the picture at a size
AREA_ROW_BLOCK = 8               # shown rows made by one product (the band of tube rows it reads)
AREA_COLUMN_BLOCK = 16           # shown columns made by one product
BLAS_ONE_THREAD = 200_000        # multiply-adds of a matrix product below OpenBLAS's threading threshold
TENT_FROM = 1.5                  # tube pixels a shown pixel from which the average is a tent (below)


def check_shown_size(size, width: int, height: int) -> tuple[int, int]:
    """``(w, h)`` of a picture shown at ``size``: whole pixels, at least 1, at most the tube's own."""
    try:
        w, h = size
    except (TypeError, ValueError):
        raise ValueError(f"size is (width, height) in pixels, got {size!r}") from None
    if int(w) != w or int(h) != h or not (1 <= w <= width and 1 <= h <= height):
        raise ValueError(f"a {width} x {height} tube shows its picture at 1..{width} x 1..{height} "
                         f"whole pixels (it is not made larger than it is), got {size!r}")
    return int(w), int(h)


def _area_weights(n_in: int, n_out: int, i0: int, i1: int, tent_from: float = math.inf):
    """Rows i0..i1 of the matrix that makes ``n_in`` pixels ``n_out`` (s = n_in / n_out tube
    pixels a shown pixel).  Returns (first, end, weights): shown pixel i is the weighted mean of
    tube pixels first..end.

    Below ``TENT_FROM`` tube pixels a shown one, shown pixel i is the mean of the light over the
    area it covers, [i s, (i + 1) s), a tube pixel it covers in part weighted by the part (a box
    as wide as a shown pixel: variance s^2 / 12 tube pixels^2).  From ``TENT_FROM`` on a box
    loses too much of where within it the light fell (a spot moves by up to s / 2), so the
    weights are a tent twice as wide, centred on the shown pixel (linear interpolation's
    transpose: variance s^2 / 6), and the spot blur after it is narrowed by the difference
    (``area_extra_variance``).  (The CRT's read-out does this, ``tent_from=TENT_FROM``; a
    picture with no blur after it to narrow keeps the box: the default.)
    """
    s = n_in / n_out
    if s >= tent_from:
        first = max(0, int(math.floor((i0 - 0.5) * s)))
        end = min(n_in, int(math.ceil((i1 + 0.5) * s)) + 1)
        centre = (np.arange(i0, i1, dtype=np.float64)[:, None] + 0.5) * s
        x = np.arange(first, end, dtype=np.float64)[None, :] + 0.5
        weight = np.clip(1.0 - np.abs(x - centre) / s, 0.0, None)
    else:
        first = int(math.floor(i0 * s + 1e-9))
        end = min(n_in, int(math.ceil(i1 * s - 1e-9)))
        lo = np.arange(i0, i1, dtype=np.float64)[:, None] * s
        x = np.arange(first, end, dtype=np.float64)[None, :]
        weight = np.clip(np.minimum(lo + s, x + 1.0) - np.maximum(lo, x), 0.0, None)
    return first, end, (weight / weight.sum(axis=1, keepdims=True)).astype(np.float32)


def area_extra_variance(n_in: int, n_out: int) -> float:
    """Variance (shown pixels^2) the averaging adds beyond a box as wide as a shown pixel."""
    return 1.0 / 12.0 if n_out < n_in and n_in / n_out >= TENT_FROM else 0.0


def _spot_taps(variance: float) -> np.ndarray:
    """The normalised taps of ``_SpotBlur`` for ``variance`` along one axis (float64)."""
    units, r, gain = _blur_plan(variance)
    k = np.ones(1)
    for _ in range(units):
        k = np.convolve(k, [1.0, 2.0, 1.0])
    if r:
        k = np.convolve(k, [r, 1.0, r])
    return k / gain


class _BlurRows:
    """Rows of ``_SpotBlur``'s passes along one axis of n pixels as a matrix (normalised).

    Away from the ends a row is the spot's taps (``_spot_taps``); within the taps' reach of an
    end each pass has lost what it carried beyond it, as the passes do, so those rows come
    from the passes applied to a short stretch of pixels with the same end (the passes are
    polynomials of one tridiagonal matrix, so the matrix is symmetric and the far end is the
    near one mirrored).
    """

    def __init__(self, n: int, variance: float):
        self.n = n
        self.taps = _spot_taps(variance)
        self.reach = c = len(self.taps) // 2
        m = min(n, 4 * c + 2)
        eye = np.eye(m, dtype=np.float32)
        gain = _SpotBlur(m, m).apply(eye, variance, 0.0)
        self.edge = eye.astype(np.float64) / gain      # its first c rows: the rows by the near end
        self.short = m == n                            # the whole axis is this short stretch

    def rows(self, i0: int, i1: int, e0: int, e1: int) -> np.ndarray:
        """The matrix's rows i0..i1, columns e0..e1 (which hold all of those rows' taps)."""
        n, c = self.n, self.reach
        out = np.zeros((i1 - i0, e1 - e0))
        for i in range(i0, i1):
            if self.short:
                out[i - i0] = self.edge[i, e0:e1]
            elif i < c:
                out[i - i0, :min(e1, 2 * c + 1) - e0] = self.edge[i, e0:min(e1, 2 * c + 1)]
            elif i >= n - c:
                j = n - 1 - i                           # the mirrored row of the near end
                lo = max(e0, n - (2 * c + 1))
                out[i - i0, lo - e0:e1 - e0] = self.edge[j, n - 1 - (e1 - 1):n - lo][::-1]
            else:
                out[i - i0, i - c - e0:i + c + 1 - e0] = self.taps
        return out


def _blurred_area_weights(n_in: int, n_out: int, i0: int, i1: int, tent_from: float, variance: float,
                          blur: "_BlurRows | None" = None):
    """``_area_weights`` followed by the spot blur of ``variance`` (shown pixels^2) along the
    same axis, as one matrix: rows i0..i1 of B R, B = ``blur`` (``_BlurRows``)."""
    if variance <= 0.0:
        return _area_weights(n_in, n_out, i0, i1, tent_from)
    c = blur.reach
    e0, e1 = max(0, i0 - c), min(n_out, i1 + c)
    first, end, base = _area_weights(n_in, n_out, e0, e1, tent_from)
    weights = blur.rows(i0, i1, e0, e1) @ base.astype(np.float64)
    used = np.flatnonzero(weights.any(axis=0))
    a, b = int(used[0]), int(used[-1]) + 1
    return first + a, first + b, weights[:, a:b].astype(np.float32)


class AreaAverage:
    """An H x W float32 picture made ``h`` x ``w`` by averaging over area (``h <= H``, ``w <= W``).

    Each shown pixel is the mean of the tube's pixels under it, those it covers only in part
    weighted by the part (a box filter as wide as a shown pixel, what a camera of coarser pixels
    would integrate; from ``tent_from`` tube pixels a shown one, a tent: ``_area_weights``).  Separable: the rows first, then the columns, each a banded matrix product
    done in blocks (``AREA_ROW_BLOCK``, ``AREA_COLUMN_BLOCK``) so that little of the band is zeros.
    Light is kept: the mean of the shown picture is the mean of the tube's.  With ``blur_x``,
    ``blur_y`` (shown pixels^2) the spot blur the picture gets after the averaging is folded
    into the same products (``_blurred_area_weights``): a blurred picture at no extra pass.
    """

    def __init__(self, height: int, width: int, h: int, w: int, tent_from: float = math.inf,
                 blur_x: float = 0.0, blur_y: float = 0.0, rows: np.ndarray | None = None):
        self.height, self.width, self.h, self.w = height, width, h, w
        by = _BlurRows(h, blur_y) if blur_y > 0 else None
        bx = _BlurRows(w, blur_x) if blur_x > 0 else None
        self.row_blocks = []            # (i0, i1, first tube row, end tube row, weights)
        for i0 in range(0, h, AREA_ROW_BLOCK):
            i1 = min(h, i0 + AREA_ROW_BLOCK)
            self.row_blocks.append((i0, i1) + _blurred_area_weights(height, h, i0, i1, tent_from, blur_y, by))
        self.column_blocks = []         # (j0, j1, first tube column, end tube column, weights^T)
        for j0 in range(0, w, AREA_COLUMN_BLOCK):
            j1 = min(w, j0 + AREA_COLUMN_BLOCK)
            c0, c1, m = _blurred_area_weights(width, w, j0, j1, tent_from, blur_x, bx)
            self.column_blocks.append((j0, j1, c0, c1, np.ascontiguousarray(m.T)))
        self.rows = np.empty((h, width), dtype=np.float32) if rows is None else rows

    def chunks(self, most_rows: int):
        """Row blocks grouped so that each group reads at most about ``most_rows`` tube rows:
        ``(first tube row, end tube row, blocks)``."""
        out, group = [], []
        for block in self.row_blocks:
            if group and block[3] - group[0][2] > most_rows:
                out.append((group[0][2], group[-1][3], group))
                group = []
            group.append(block)
        if group:
            out.append((group[0][2], group[-1][3], group))
        return out

    def rows_from(self, src: np.ndarray, first: int, blocks) -> None:
        """Shown rows of ``blocks`` from ``src``, the tube's rows from ``first`` on (all columns)."""
        width = src.shape[1]
        for i0, i1, r0, r1, m in blocks:
            # under OpenBLAS's threading threshold (see columns_to): a wide band in column parts
            step = max(1, BLAS_ONE_THREAD // max(1, (i1 - i0) * (r1 - r0)))
            if step >= width:
                np.matmul(m, src[r0 - first:r1 - first], out=self.rows[i0:i1])
                continue
            for c0 in range(0, width, step):
                np.matmul(m, src[r0 - first:r1 - first, c0:c0 + step], out=self.rows[i0:i1, c0:c0 + step])

    def columns_to(self, dst: np.ndarray) -> None:
        """dst (h x w) = the shown rows made so far, averaged along each row."""
        for j0, j1, c0, c1, m in self.column_blocks:
            # products kept under OpenBLAS's threading threshold (m * n * k < 2^18): two threads
            # spinning for a share of a product this small cost more than they bring
            step = max(1, BLAS_ONE_THREAD // max(1, (j1 - j0) * (c1 - c0)))
            for i0 in range(0, self.h, step):
                np.matmul(self.rows[i0:i0 + step, c0:c1], m, out=dst[i0:i0 + step, j0:j1])

    def __call__(self, src: np.ndarray, dst: np.ndarray | None = None) -> np.ndarray:
        """The whole H x W ``src`` averaged to h x w (into ``dst`` when given)."""
        if dst is None:
            dst = np.empty((self.h, self.w), dtype=np.float32)
        self.rows_from(src, 0, self.row_blocks)
        self.columns_to(dst)
        return dst


def shown_area(owner, height: int, width: int, size) -> tuple[AreaAverage | None, tuple[int, int]]:
    """For a tube's ``image(size=...)``: ``(AreaAverage from height x width to size, (w, h))``,
    the averager kept on ``owner`` while that size is asked for; ``(None, (width, height))``
    when the size is the tube's own (the full picture).  A size it cannot show is a ValueError."""
    w, h = check_shown_size(size, width, height)
    if (w, h) == (width, height):
        return None, (w, h)
    area = owner.__dict__.get("_shown_area")
    if area is None or (area.height, area.width, area.h, area.w) != (height, width, h, w):
        area = owner.__dict__["_shown_area"] = AreaAverage(height, width, h, w)
    return area, (w, h)


class _ShownBuffers:
    """Work buffers of ``CRT.image`` at one shown size (kept while that size is asked for)."""

    def __init__(self, crt: "CRT", w: int, h: int):
        self.size = (w, h)
        self.height, self.width = crt.height, crt.width
        self.rows = np.empty((h, crt.width), dtype=np.float32)
        self.chunk_rows = max(16, STRIP_PIXELS // crt.width)
        self.areas = {}                 # (blur_x, blur_y) -> (AreaAverage, its chunks)
        self.comb = self.comb_term = np.empty((0, crt.width), dtype=np.float32)
        self.comb_pair = np.empty((0, crt.width), dtype=np.complex64)
        self.acc = [np.empty((h, w), dtype=np.float32) for _ in crt.phosphor.layers]
        self.term = np.empty((h, w), dtype=np.float32)
        self.strip_rows = max(1, STRIP_PIXELS // w)
        n = min(h, self.strip_rows)
        self.index = np.empty((n, w), dtype=np.intp)
        self.levels = np.empty((n, w), dtype="<u4")
        self.mix = np.empty((n, w), dtype=np.float32)
        self.mix_term = np.empty((n, w), dtype=np.float32)

    def area(self, blur_x: float, blur_y: float):
        """The averaging with a spot blur folded in, and its row chunks (made once per blur)."""
        key = (round(blur_x, 9), round(blur_y, 9))
        got = self.areas.get(key)
        if got is None:
            w, h = self.size
            area = AreaAverage(self.height, self.width, h, w, TENT_FROM, blur_x, blur_y, rows=self.rows)
            chunks = area.chunks(self.chunk_rows)
            most = max(c[1] - c[0] for c in chunks)
            if self.comb.shape[0] < most:
                self.comb = np.empty((most, self.width), dtype=np.float32)
                self.comb_term = np.empty((most, self.width), dtype=np.float32)
                self.comb_pair = np.empty((most, self.width), dtype=np.complex64)
            got = self.areas[key] = (area, chunks)
        return got


# ---------------------------------------------------------------------- the tube
class _Scratch:
    """Work buffers for deposits of up to ``size`` samples, kept between calls."""

    def __init__(self, size: int = 0):
        size = size or DEPOSIT_CHUNK
        self.size = size
        self.index = np.empty(size, dtype=np.intp)
        self.row = np.empty(size, dtype=np.int32)
        self.column = np.empty(size, dtype=np.int32)
        self.age = np.empty(size, dtype=np.float32)
        self.arg = np.empty(size, dtype=np.float32)
        self.mask = np.empty(size, dtype=bool)
        self.mask2 = np.empty(2 * size, dtype=bool)
        self.pair = np.empty(size, dtype=np.complex64)
        self.single = np.empty(size, dtype=np.float32)


class CRT:
    """A monochrome (or multi-layer) phosphor tube of ``width`` x ``height`` pixels."""

    SPOT_CLASSES = 3

    def __init__(self, width: int = 1024, height: int = 1024, phosphor="P31", *,
                 spot_sigma_px=None, spot_energy_edges=DEFAULT_SPOT_ENERGY_EDGES,
                 eye_tau_s: float = EYE_TAU_S, exposure: float = 1.0, time_ns: int = 0):
        if int(width) != width or int(height) != height or width < 1 or height < 1:
            raise ValueError(f"a CRT needs a positive whole number of pixels, got {width} x {height}")
        self.width = int(width)
        self.height = int(height)
        if spot_sigma_px is None:
            scale = max(self.width, self.height) / 1024.0
            spot_sigma_px = tuple(s * scale for s in DEFAULT_SPOT_SIGMA_PX)
        spot_sigma_px = tuple(float(s) for s in spot_sigma_px)
        if len(spot_sigma_px) != self.SPOT_CLASSES or min(spot_sigma_px) < 0:
            raise ValueError("spot_sigma_px needs three non-negative widths (dim, normal, bright)")
        edges = tuple(float(e) for e in spot_energy_edges)
        if len(edges) != self.SPOT_CLASSES - 1 or not 0 < edges[0] < edges[1]:
            raise ValueError("spot_energy_edges needs two increasing positive energies")
        if not eye_tau_s > 0:
            raise ValueError("eye_tau_s must be positive")
        if not exposure > 0:
            raise ValueError("exposure must be positive")
        if int(time_ns) != time_ns or time_ns < 0:
            raise ValueError("time_ns is a non-negative whole number of nanoseconds")
        self.spot_sigma_px = spot_sigma_px
        self.spot_energy_edges = edges
        self.eye_tau_s = float(eye_tau_s)
        self.exposure = float(exposure)
        self._time_ns = int(time_ns)
        self._variance = tuple(_spot_variance(s) for s in spot_sigma_px)
        self._kernels = [spot_kernel(s) for s in spot_sigma_px]
        self._scratch = _Scratch()
        self._build(get_phosphor(phosphor))

    # ------------------------------------------------------------------ state layout
    def _build(self, phosphor: Phosphor) -> None:
        tau_e = self.eye_tau_s
        channels = []        # (tau_s, gain, kind, layer_index, eye_coefficient)
        for li, layer in enumerate(phosphor.layers):
            eye_gain = 0.0
            for comp in layer.components:
                if abs(comp.tau_s - tau_e) < 1e-3 * tau_e:
                    raise ValueError(f"{phosphor.name}: a decay constant equals the eye's time constant")
                coef = comp.tau_s / (tau_e - comp.tau_s)
                eye_gain += coef * comp.weight
                channels.append((comp.tau_s, comp.weight, "phosphor", li, coef))
            channels.append((tau_e, eye_gain, "eye", li, 0.0))
        self.phosphor = phosphor
        self._channels = channels
        self._strip_rows = 0          # read-out work buffers, made by _strips
        self._shown = None            # ... and those of a picture at a shown size (_ShownBuffers)
        n = len(channels)
        c, h, w = self.SPOT_CLASSES, self.height, self.width
        # banks: sort by time constant, the fastest alone if the count is odd, the rest in pairs
        order = sorted(range(n), key=lambda j: channels[j][0])
        groups = []
        if n % 2:
            groups.append([order[0]])
            order = order[1:]
        groups += [order[i:i + 2] for i in range(0, len(order), 2)]
        self._bank_channels = groups
        self._bank_of = [0] * n
        for b, g in enumerate(groups):
            for j in g:
                self._bank_of[j] = b
        self._bank_data = []       # (class, row, col) complex64 (two channels) or float32 (one)
        self._bank_flat = []       # 1-D view of the whole bank (deposit index includes the class)
        self._bank_class_flat = []  # per class 1-D view
        self._bank_rows = []       # (class, row, k * col) float32 view for rescaling
        self._bank_factor = []     # interleaved factor row of a pair
        self._bank_empty = []
        self._view = [None] * n    # channel j's stored values as a (class, row, col) float32 view
        # a bank's rows are BANK_ROW_PAD values longer than the screen's (the pad stays dark)
        stride = w + BANK_ROW_PAD
        self._stride = stride                # a deposit's index: class * H * stride + row * stride + column
        if c * h * stride >= 2 ** 31:
            raise ValueError(f"a CRT of {w} x {h} pixels is too large (its index must fit in 32 bits)")
        self._x_bits = int(np.float64(w).view(np.uint64))
        self._y_bits = int(np.float64(h).view(np.uint64))
        for g in groups:
            if len(g) == 2:
                data = np.zeros((c, h, stride), dtype=np.complex64)
                self._view[g[0]] = data.real[:, :, :w]
                self._view[g[1]] = data.imag[:, :, :w]
                rows = data.view(np.float32)
                factor = np.ones(2 * stride, dtype=np.float32)
            else:
                data = np.zeros((c, h, stride), dtype=np.float32)
                self._view[g[0]] = data[:, :, :w]
                rows = data
                factor = None
            self._bank_data.append(data)
            self._bank_flat.append(data.reshape(-1))
            self._bank_class_flat.append([data[k].reshape(-1) for k in range(c)])
            self._bank_rows.append(rows)
            self._bank_factor.append(factor)
            self._bank_empty.append(True)
        self._tau_ns = [ch[0] * 1e9 for ch in channels]
        self._sign = [float(np.sign(ch[1])) for ch in channels]
        self._log_gain = [math.log(abs(ch[1])) if ch[1] != 0 else 0.0 for ch in channels]
        self._t_ref_ns = [self._time_ns] * n
        self._bound = [0.0] * n     # upper bound of |stored value| of each channel
        self._class_used = np.zeros(c, dtype=bool)
        # read-out coefficients of each channel (true values)
        self._lum_coef = [1.0 if ch[2] == "phosphor" else 0.0 for ch in channels]
        self._eye_coef = [[(1.0 if ch[2] == "eye" else -ch[4]) if ch[3] == li else 0.0
                           for ch in channels] for li in range(len(phosphor.layers))]
        # exposure: 60 Hz refresh of a full-intensity line -> time-average perceived 1.0
        k_normal = float(self._kernels[1][len(self._kernels[1]) // 2])
        self._exposure_scale = self.exposure / (REFERENCE_REFRESH_HZ * phosphor.integrated_light * k_normal)
        self._build_tone(phosphor)

    def _build_tone(self, phosphor: Phosphor) -> None:
        """Lookup tables of the tone curve: entry i shows a perceived value (i + 1/2) / scale."""
        layers = phosphor.layers
        if len(layers) == 1:
            rgb = np.asarray(layers[0].rgb, dtype=np.float64)
            dimmest = float(rgb[rgb > 0].min())
            top = min(_LEVEL_TOP / dimmest, TONE_TOP_VALUE)
        else:
            rgb = None
            top = _LEVEL_TOP          # per output channel: rgb weights are applied first
        self._tone_scale = (TONE_LUT_SIZE - 1) / top
        v = (np.arange(TONE_LUT_SIZE, dtype=np.float64) + 0.5) / self._tone_scale
        if rgb is None:
            level = 255.0 * (1.0 - np.exp(-TONE_GAIN * v)) + 0.5
            self._tone_lut = np.clip(level, 0, 255).astype(np.uint8)
        else:
            level = 255.0 * (1.0 - np.exp(-TONE_GAIN * v[:, None] * rgb[None, :])) + 0.5
            lv = np.clip(level, 0, 255).astype(np.uint32)
            self._tone_lut = (lv[:, 0] | (lv[:, 1] << 8) | (lv[:, 2] << 16)).astype("<u4")
        # output channels no layer emits into stay black
        self._dark_rgb = [all(layer.rgb[k] == 0 for layer in layers) for k in range(3)]

    def _scale(self, j: int) -> float:
        return math.exp(-(self._time_ns - self._t_ref_ns[j]) / self._tau_ns[j])

    # ------------------------------------------------------------------ time
    @property
    def time_ns(self) -> int:
        """The simulated instant that the stored light refers to."""
        return self._time_ns

    def advance_to(self, t_ns) -> None:
        """Let the phosphor decay from ``time_ns`` to ``t_ns`` (which must not be earlier)."""
        t = int(t_ns)
        if t != t_ns:
            raise ValueError(f"advance_to takes whole nanoseconds, got {t_ns!r}")
        if t < self._time_ns:
            raise ValueError(f"the tube cannot go back in time: advance_to({t}) < time_ns {self._time_ns}")
        self._time_ns = t
        for b in range(len(self._bank_channels)):
            self._maybe_rescale(b)
        if all(self._bank_empty):
            self._class_used[:] = False

    def _maybe_rescale(self, b: int) -> None:
        chs = self._bank_channels[b]
        now = self._time_ns
        if self._bank_empty[b]:
            for j in chs:
                self._t_ref_ns[j] = now
            return
        decay = [(now - self._t_ref_ns[j]) / self._tau_ns[j] for j in chs]
        if max(decay) <= RESCALE_AFTER_TAU:
            return
        factors = []
        for j, e in zip(chs, decay):
            bound = self._bound[j]
            if bound <= 0.0 or math.log(bound) - e < _LN_FLT_MIN:
                f = 0.0          # every value is now below float32's smallest normal number
            else:
                f = math.exp(-e)
            factors.append(f)
            self._bound[j] = bound * f
            self._t_ref_ns[j] = now
        data, rows = self._bank_data[b], self._bank_rows[b]
        used = np.flatnonzero(self._class_used)
        if not any(factors):
            for k in used:
                data[k].fill(0)
            self._bank_empty[b] = True
            return
        # a factor below float32's normal range is applied in two steps (no denormal factor)
        steps = 2 if min(f for f in factors if f > 0) < 1e-30 else 1
        if len(chs) == 2:
            fr = self._bank_factor[b]
            fr[0::2] = factors[0] ** (1.0 / steps)
            fr[1::2] = factors[1] ** (1.0 / steps)
        else:
            fr = np.float32(factors[0] ** (1.0 / steps))
        for _ in range(steps):
            for k in used:
                np.multiply(rows[k], fr, out=rows[k])

    # ------------------------------------------------------------------ beam
    def deposit(self, x, y, t_ns, energy) -> None:
        """Add beam samples: pixel coordinates (column, row), sample times, energy per sample.

        Every ``t_ns`` must be <= ``time_ns``; each sample is decayed from its own
        time to ``time_ns``. Samples outside the screen are dropped. Energy 1.0 per
        pixel of path is a full-intensity line.

        The samples are checked whole first (nothing is deposited from a batch with a
        bad sample), then worked through in chunks of at most ``DEPOSIT_CHUNK``.  A
        sample's weight depends only on its own time and energy and on ``time_ns``, so
        how a batch is chunked (or split into calls at the same ``time_ns``) changes
        nothing, and each pixel adds its samples in the order they are given.
        """
        x = np.asarray(x)
        y = np.asarray(y)
        t = np.asarray(t_ns)
        e = np.asarray(energy, dtype=np.float32)
        n = x.shape[0] if x.ndim == 1 else -1
        if x.ndim != 1 or y.shape != x.shape or t.shape != x.shape or e.shape != x.shape:
            raise ValueError("deposit needs four 1-D arrays of equal length (x, y, t_ns, energy)")
        if n == 0:
            return
        s = self._scratch
        age = None
        if n <= DEPOSIT_CHUNK and t.dtype == np.int64:
            # the age in whole ns (exact in int64), then float32: once, for the checks and the weights
            age = s.age[:n]
            np.subtract(t, self._time_ns, out=age, casting="unsafe")
        plan = self._deposit_plan(n, t, e, None, age)
        if plan is None:
            return
        if t.dtype != np.int64:
            t = t.astype(np.int64)                 # other integers: checked (none after time_ns), exact
        banks, e_one, (e_min, e_max) = plan
        lo, hi = self.spot_energy_edges
        if e_max < lo:
            cls = 0
        elif e_min >= hi:
            cls = 2
        elif e_min >= lo and e_max < hi:
            cls = 1
        else:
            cls = None                             # decided chunk by chunk
        w, h = self.width, self.height
        chunk = DEPOSIT_CHUNK
        for c0 in range(0, n, chunk):
            xs, ys, ts, es = x[c0:c0 + chunk], y[c0:c0 + chunk], t[c0:c0 + chunk], e[c0:c0 + chunk]
            index = self._chunk_index(s, xs, ys, es, cls)
            if index is None:                      # some samples are off the screen: drop them
                inside = (xs >= 0) & (xs < w) & (ys >= 0) & (ys < h)    # NaN coordinates are dropped too
                xs, ys, ts, es = xs[inside], ys[inside], ts[inside], es[inside]
                if age is not None:
                    age = age[inside]
                if not xs.size:
                    continue
                index = self._chunk_index(s, xs, ys, es, cls, on_screen=True)
            self._scatter_chunk(s, index, ts, es, banks, cls, e_one, age=age)

    def _inside(self, xs, ys) -> bool:
        """Whether every sample of a chunk is on the screen (False: some may not be).

        For float64 coordinates one reduction per axis: the bits of a float64 that is +0 or
        more, read as an unsigned integer, grow with its value, and those of a negative number
        (-0 too), of NaN and of infinity are above the bits of the screen's width, so
        ``0 <= x < W`` for all ``x`` if the largest bits are below those of ``W`` (a -0 is
        then sorted out by the exact test, as a NaN is)."""
        if xs.dtype == np.float64 and ys.dtype == np.float64:
            return bool(xs.view(np.uint64).max() < self._x_bits and ys.view(np.uint64).max() < self._y_bits)
        return bool(xs.min() >= 0 and xs.max() < self.width and ys.min() >= 0 and ys.max() < self.height)

    def pixel_index(self, x, y, energy):
        """Where ``deposit`` puts each sample: ``(index, span)`` for ``deposit_indexed``.

        ``index`` (int64): the sample's place in a bank, ``row * stride + column`` plus its spot
        class times ``H * stride`` (``stride``: a bank row, W and a pad), -1 for a sample off the
        screen; ``span`` = (t_min, t_max, e_min, e_max,
        classes used) of those samples with the times left out (None, None): see
        ``deposit_indexed``.  A caller that deposits the same samples again and again (a
        replayed frame) works this out once.
        """
        x = np.asarray(x)
        y = np.asarray(y)
        e = np.asarray(energy, dtype=np.float32)
        w, h = self.width, self.height
        lo, hi = self.spot_energy_edges
        with np.errstate(invalid="ignore"):         # NaN and far-off coordinates: off the screen
            index = y.astype(np.int64)              # truncation is floor on the screen
            index *= self._stride
            index += x.astype(np.int64)
        np.add(index, self._stride * h, out=index, where=e >= lo)
        np.add(index, self._stride * h, out=index, where=e >= hi)
        off = ~((x >= 0) & (x < w) & (y >= 0) & (y < h))
        if off.any():
            index[off] = -1
        return index, self.index_span(index, e)

    def index_span(self, index, energy, t_min=None, t_max=None):
        """The ``span`` of samples at ``index`` (from ``pixel_index``) with these energies."""
        wh = self._stride * self.height
        n = len(index)
        n1, n2 = np.count_nonzero(index >= wh), np.count_nonzero(index >= 2 * wh)
        e_min, e_max = (float(energy.min()), float(energy.max())) if n else (0.0, 0.0)
        return (t_min, t_max, e_min, e_max, (n1 < n, n1 > n2, n2 > 0))

    def deposit_indexed(self, index, t_ns, energy, span, t_offset: int = 0) -> None:
        """``deposit`` of samples whose places ``pixel_index`` has worked out (none off the screen).

        The samples are at ``t_ns + t_offset``; ``span`` = (t_min, t_max, e_min, e_max, classes
        used): their extremes (times with the offset), exact (they decide the same things
        ``deposit`` decides from the samples). The result is the same as ``deposit`` of the
        samples, to the last bit.
        """
        t = np.asarray(t_ns)
        e = np.asarray(energy, dtype=np.float32)
        n = index.shape[0]
        if t.shape != index.shape or e.shape != index.shape or not np.issubdtype(t.dtype, np.integer):
            raise ValueError("deposit_indexed needs index, integer t_ns and energy of equal length")
        if n == 0:
            return
        plan = self._deposit_plan(n, t, e, span)
        if plan is None:
            return
        banks, e_one, _ = plan
        self._class_used |= np.asarray(span[4], dtype=bool)
        s = self._scratch
        chunk = INDEXED_CHUNK
        for c0 in range(0, n, chunk):
            self._scatter_chunk(s, index[c0:c0 + chunk], t[c0:c0 + chunk], e[c0:c0 + chunk], banks, None,
                                e_one, int(t_offset))

    def _deposit_plan(self, n, t, e, span, age=None):
        """Check a batch's times and energies and plan its channels' weights (None: no light).

        ``age``: the samples' ``t - time_ns`` in float32 if the caller has worked it out; the
        extremes are then read from it (half the bytes of ``t``): the sign of the largest is
        exact, and both are widened by float32's rounding where they only bound something."""
        now = self._time_ns
        if span is None:
            if t.dtype.kind not in "iu":
                raise ValueError("t_ns must be integer nanoseconds")
            if age is not None:
                lo, hi = float(age.min()), float(age.max())
                late = hi > 0.0
                lo -= abs(lo) * 2.0 ** -23
                hi += abs(hi) * 2.0 ** -23
            else:
                t_min, t_max = int(t.min()), int(t.max())
                lo, hi, late = t_min - now, t_max - now, t_max > now
            e_min, e_max = float(e.min()), float(e.max())
        else:
            t_min, t_max, e_min, e_max = span[:4]
            lo, hi, late = t_min - now, t_max - now, t_max > now
        if late:
            raise ValueError(f"sample at t={int(t.max()) if span is None else t_max} ns is later than "
                             f"time_ns={now}: advance_to the end of the batch first")
        if not (e_min >= 0.0 and e_max < np.inf):
            raise ValueError("energy must be finite and non-negative")
        if e_max == 0.0:
            return None                            # no beam current, no light
        # every sample's weight is worked out the same way whatever else is in the batch (so that
        # how the beam is batched changes nothing, to the last bit): energy multiplies it, unless
        # every sample has the same (then a scalar does, or nothing for energy 1)
        e_one = None if e_min != e_max else np.float32(e_max)
        # per channel, once per call: the ln of the stored weight of a unit sample deposited
        # now, whether anything is left after the flush, and whether some samples are flushed
        banks = []
        for b, chs in enumerate(self._bank_channels):
            plan = []
            for j in chs:
                sign = self._sign[j]
                tau = self._tau_ns[j]
                ln_now = (now - self._t_ref_ns[j]) / tau + self._log_gain[j]
                ln_max = hi / tau + ln_now
                if sign == 0.0 or ln_max < FLUSH_BELOW_LN:
                    plan.append(None)
                    continue
                # an upper bound of what the samples add (those dropped off the screen too)
                self._bound[j] += n * math.exp(ln_max) * e_max
                plan.append((sign, np.float32(1.0 / tau), np.float32(ln_now),
                             lo / tau + ln_now < FLUSH_BELOW_LN))
            if any(p is not None for p in plan):
                banks.append((b, plan))
        if not banks:
            return None
        return banks, e_one, (e_min, e_max)

    def _chunk_index(self, s, x, y, e, cls, on_screen=False):
        """The scatter index of a chunk of samples (with the class offset if ``cls`` is None), or
        None if some are off the screen (unless the caller knows they are ``on_screen``).

        The pixel index ``row * stride + column`` is worked out in blocks of ``INDEX_BLOCK``
        samples, each checked and cast while its coordinates are in the processor's cache
        (truncation is floor here: coordinates are >= 0, and on the screen, so int32 holds them).
        """
        m = x.shape[0]
        row, column, index = s.row[:m], s.column[:m], s.index[:m]
        stride = self._stride
        for b0 in range(0, m, INDEX_BLOCK):
            b1 = b0 + INDEX_BLOCK
            xb, yb = x[b0:b1], y[b0:b1]
            if not (on_screen or self._inside(xb, yb)):
                return None
            r, c = row[b0:b1], column[b0:b1]
            np.copyto(r, yb, casting="unsafe")
            r *= stride
            np.copyto(c, xb, casting="unsafe")
            r += c
            np.copyto(index[b0:b1], r)             # (np.add.at is quicker with a native index)
        if cls is None:
            # spot class by energy per sample: the class offset joins the index
            lo, hi = self.spot_energy_edges
            mask = s.mask[:m]
            n_at_least = []
            for edge in (lo, hi):
                np.greater_equal(e, edge, out=mask)
                n_at_least.append(np.count_nonzero(mask))
                np.multiply(mask, stride * self.height, out=row)
                index += row
            n_lo, n_hi = n_at_least
            used = self._class_used
            used[0] |= n_lo < m
            used[1] |= n_lo > n_hi
            used[2] |= n_hi > 0
        else:
            self._class_used[cls] = True
        return index

    def _scatter_chunk(self, s, index, t, e, banks, cls, e_one, t_offset=0, age=None) -> None:
        """Weigh a chunk of samples (at most ``DEPOSIT_CHUNK``, at ``t + t_offset``; their
        ``age`` if it is worked out already) and scatter them into the banks."""
        m = index.shape[0]
        if age is None:
            age = s.age[:m]
            # the age in whole ns (exact in int64 whatever the offset), then float32
            np.subtract(t, self._time_ns - t_offset, out=age, casting="unsafe")       # <= 0
        for b, plan in banks:
            if len(plan) == 2:
                weights = s.pair[:m]
                self._pair_weights(weights, plan, e, age, e_one)
            else:
                weights = s.single[:m]
                self._channel_weights(weights, plan[0], e, age, e_one)
            target = self._bank_flat[b] if cls is None else self._bank_class_flat[b][cls]
            np.add.at(target, index, weights)
            self._bank_empty[b] = False

    def _pair_weights(self, out, plan, e, age, e_one) -> None:
        """Write the stored weights of a pair's two channels into ``out`` (complex64: the first
        channel in the real part, the second in the imaginary part), the very float32 arithmetic
        of ``_channel_weights`` for each: complex arithmetic does both parts in one pass.

        ``age * (a + ib)`` is ``age * a + i age * b`` exactly (the imaginary part of ``age`` is 0,
        and ``0 * b`` is 0 for the finite ``b``), a complex scalar adds part by part, and the
        exponential runs over both parts at once (the float32 view is contiguous)."""
        m = out.shape[0]
        inv = [p[1] if p is not None else np.float32(0.0) for p in plan]
        ln = [p[2] if p is not None else np.float32(0.0) for p in plan]
        np.multiply(age, np.complex64(complex(inv[0], inv[1])), out=out)
        np.add(out, np.complex64(complex(ln[0], ln[1])), out=out)
        arg = out.view(np.float32)
        if any(p is not None and p[3] for p in plan):
            mask = self._scratch.mask2[:2 * m]
            np.less(arg, np.float32(FLUSH_BELOW_LN), out=mask)
            np.copyto(arg, -np.inf, where=mask)          # exp(-inf) = 0, no denormals
        np.exp(arg, out=arg)
        if e_one is None:
            np.multiply(out, e, out=out)                 # (w0 + i w1) (e + 0i): w0 e + i w1 e exactly
        elif e_one != 1.0:
            np.multiply(arg, e_one, out=arg)
        parts = arg.reshape(m, 2)
        for k, p in enumerate(plan):
            if p is None:
                parts[:, k].fill(0.0)
            elif p[0] < 0:
                np.negative(parts[:, k], out=parts[:, k])

    def _channel_weights(self, out, plan, e, age, e_one) -> None:
        """Write one channel's stored weight of every sample of a chunk into ``out``:
        ``sign * E * exp(age / tau + ln_now)`` in float32, the same arithmetic for every sample."""
        sign, inv_tau, ln_now, flushing = plan
        m = out.shape[0]
        # (numpy's vectorised exp needs a contiguous output: a pair's part is strided)
        arg = out if out.flags.c_contiguous else self._scratch.arg[:m]
        np.multiply(age, inv_tau, out=arg)
        arg += ln_now
        if flushing:
            mask = self._scratch.mask[:m]
            np.less(arg, np.float32(FLUSH_BELOW_LN), out=mask)
            np.copyto(arg, -np.inf, where=mask)          # exp(-inf) = 0, no denormals
        np.exp(arg, out=arg)
        if e_one is None:
            np.multiply(arg, e, out=out)
        elif e_one != 1.0:
            np.multiply(arg, e_one, out=out)             # the same product as with the array
        elif arg is not out:
            np.copyto(out, arg)
        if sign < 0:
            np.negative(out, out=out)

    # ------------------------------------------------------------------ read-out
    def _plan(self, coefficients):
        """What a read-out has to add and blur: None when nothing is lit.

        Returns ``(live, stages, halo)``: ``live`` the channels with their coefficient
        times scale, ``stages`` (class, variance to blur after adding it, gain of
        the passes from this stage on) widest class first, and ``halo`` the rows a
        strip needs beyond its own for the vertical passes.
        """
        live = []
        for j, coef in enumerate(coefficients):
            if coef == 0.0 or self._bank_empty[self._bank_of[j]]:
                continue
            s = coef * self._scale(j)
            if s != 0.0:
                live.append((j, s))
        used = [k for k in range(self.SPOT_CLASSES) if self._class_used[k]]
        if not live or not used:
            return None
        used.sort(key=lambda k: -self._variance[k])
        stages = []
        halo = 0
        for i, k in enumerate(used):
            following = self._variance[used[i + 1]] if i + 1 < len(used) else 0.0
            dv = self._variance[k] - following
            gain = 1.0
            if dv > 0:
                units, r, gain = _blur_plan(dv)
                gain *= gain
                halo += units + (1 if r else 0)
            stages.append([k, dv, gain])
        g = 1.0
        for stage in reversed(stages):
            g *= stage[2]
            stage[2] = g
        return live, stages, halo

    def _strips(self, halo: int):
        """Row ranges ``(r0, r1, lo, hi)``: a strip's own rows and the rows computed for it."""
        rows = max(1, STRIP_PIXELS // self.width)
        need = min(self.height, rows + 2 * halo)
        if self._strip_rows < need:
            shape = (need, self.width)
            self._strip_acc = [np.empty(shape, dtype=np.float32)
                               for _ in range(len(self.phosphor.layers))]
            self._strip_term = np.empty(shape, dtype=np.float32)
            self._strip_mix = np.empty(shape, dtype=np.float32)
            self._strip_index = np.empty(shape, dtype=np.intp)
            self._strip_levels = np.empty(shape, dtype="<u4")
            self._blur = _SpotBlur(need, self.width)
            self._strip_rows = need
        for r0 in range(0, self.height, rows):
            r1 = min(self.height, r0 + rows)
            yield r0, r1, max(0, r0 - halo), min(self.height, r1 + halo)

    def _render_rows(self, plan, unit: float, dst: np.ndarray, lo: int, hi: int) -> None:
        """dst = rows lo..hi of unit * sum over classes of spot_c(sum_j coef_j * channel j).

        The vertical passes treat lo and hi as the screen's edges, so rows within the
        plan's halo of an edge that is not the screen's are wrong: callers use the inside.
        """
        live, stages, _ = plan
        term = self._strip_term[:hi - lo]
        first = True
        for k, dv, gain in stages:
            for j, s in live:
                coef = np.float32(s * unit / gain)
                src = self._view[j][k, lo:hi]
                if first:
                    np.multiply(src, coef, out=dst)
                    first = False
                else:
                    np.multiply(src, coef, out=term)
                    np.add(dst, term, out=dst)
            if dv > 0:
                self._blur.apply(dst, dv)

    def _render(self, dst: np.ndarray, coefficients, unit: float) -> bool:
        """dst (H x W) = the whole rendered picture; False (dst untouched) when nothing is lit."""
        plan = self._plan(coefficients)
        if plan is None:
            return False
        for r0, r1, lo, hi in self._strips(plan[2]):
            acc = self._strip_acc[0][:hi - lo]
            self._render_rows(plan, unit, acc, lo, hi)
            np.copyto(dst[r0:r1], acc[r0 - lo:r1 - lo])
        return True

    def luminance(self) -> np.ndarray:
        """H x W float32: the light the screen emits at ``time_ns`` (linear, all layers)."""
        out = np.empty((self.height, self.width), dtype=np.float32)
        if not self._render(out, self._lum_coef, 1.0):
            out.fill(0.0)
        return out

    def perceived(self) -> np.ndarray:
        """L x H x W float32: each layer's light as integrated by the eye (leaky, ``eye_tau_s``)."""
        layers = np.empty((len(self.phosphor.layers), self.height, self.width), dtype=np.float32)
        for li, coefficients in enumerate(self._eye_coef):
            if not self._render(layers[li], coefficients, 1.0):
                layers[li].fill(0.0)
        return np.maximum(layers, 0.0, out=layers)

    def image(self, out: np.ndarray | None = None, size=None) -> np.ndarray:
        """H x W x 3 uint8: what a viewer sees at ``time_ns`` (eye integration, tone-mapped).

        With ``out`` (a C-contiguous H x W x 3 uint8 array) the picture is written there.
        The picture is made in strips of rows small enough to stay in the processor's cache.

        With ``size=(w, h)`` (at most the tube's own pixels) the picture is the one shown
        at that size: ``h x w x 3`` (``out`` then that shape).  The light is averaged over the
        area of each shown pixel first (``AreaAverage``: combined channels of each spot class,
        before the spot blur), blurred with the spot's variance in shown pixels (sigma^2 / s^2
        for s tube pixels per shown pixel; folded into the averaging's products) and
        tone-mapped; so it costs what the shown area costs, not the tube's, beyond the pass
        that reads the tube's light and the averaging's products.
        It agrees with the full picture area-averaged to that size except where the tone
        curve bends over a pixel's area (the mean of the light against the mean of the levels;
        tests/devices/test_crt_shown_size.py states the tolerance).  The tube's own size is
        the full picture, bit for bit.
        """
        h, w = self.height, self.width
        if size is not None:
            sw, sh = check_shown_size(size, w, h)
            if (sw, sh) != (w, h):
                return self._image_shown(out, sw, sh)
        out, fresh, plans, lit = self._image_start(out, w, h)
        if not lit:
            return out
        layers = self.phosphor.layers
        unit = self._exposure_scale * self._tone_scale
        halo = max(plans[li][2] for li in lit)
        mixes = self._mixes(lit, out, fresh)
        for r0, r1, lo, hi in self._strips(halo):
            n, a, b = r1 - r0, r0 - lo, r1 - lo
            for li in lit:
                self._render_rows(plans[li], unit, self._strip_acc[li][:hi - lo], lo, hi)
            inner = [None] * len(layers)
            for li in lit:
                inner[li] = self._strip_acc[li][a:b]
            self._tone_rows(out, r0, r1, inner, mixes, self._strip_index[:n], self._strip_levels[:n],
                            self._strip_mix[:n], self._strip_term[:n])
        return out

    @staticmethod
    def _check_out(out, w: int, h: int) -> None:
        if (not isinstance(out, np.ndarray) or out.shape != (h, w, 3) or out.dtype != np.uint8
                or not out.flags.c_contiguous or not out.flags.writeable):
            raise ValueError(f"image(out=) needs a writeable C-contiguous {h} x {w} x 3 uint8 array")

    def _mixes(self, lit, out: np.ndarray, fresh: bool):
        """Per output channel k: the lit layers that emit into it (channels none does are zeroed)."""
        layers = self.phosphor.layers
        mixes = [[(li, np.float32(layers[li].rgb[k])) for li in lit if layers[li].rgb[k] > 0]
                 for k in range(3)]
        for k in range(3):
            if not mixes[k] and not (fresh and self._dark_rgb[k]):
                out[:, :, k] = 0
        return mixes

    def _tone_rows(self, out, r0: int, r1: int, inner, mixes, index, levels, mix, term) -> None:
        """Rows r0..r1 of ``out`` from the layers' rendered values ``inner`` (n x W each, changed)."""
        n, w = r1 - r0, out.shape[1]
        top = np.float32(TONE_LUT_SIZE - 1)
        lut = self._tone_lut
        if len(inner) == 1:
            # value -> lookup index (negative values and NaN clip to entry 0)
            rendered = inner[0]
            np.minimum(rendered, top, out=rendered)
            np.copyto(index, rendered, casting="unsafe")
            np.take(lut, index, out=levels, mode="clip")
            # bytes R, G as one little-endian 16-bit word per pixel, then B
            rg = np.ndarray((n, w), dtype="<u2", buffer=out, offset=3 * w * r0, strides=(3 * w, 3))
            np.copyto(rg, levels, casting="unsafe")
            if mixes[2]:
                np.copyto(out[r0:r1, :, 2], levels.view(np.uint8).reshape(n, w, 4)[:, :, 2])
            return
        # several layers: mixed per output channel, then tone-mapped channel by channel
        byte = levels.view(np.uint8).reshape(-1)[:n * w].reshape(n, w)
        for k in range(3):
            if not mixes[k]:
                continue
            for i, (li, weight) in enumerate(mixes[k]):
                src = inner[li]
                if i == 0:
                    np.multiply(src, weight, out=mix)
                else:
                    np.multiply(src, weight, out=term)
                    np.add(mix, term, out=mix)
            np.minimum(mix, top, out=mix)
            np.copyto(index, mix, casting="unsafe")
            np.take(lut, index, out=byte, mode="clip")
            np.copyto(out[r0:r1, :, k], byte)

    def _shown_buffers(self, w: int, h: int) -> _ShownBuffers:
        if self._shown is None or self._shown.size != (w, h):
            self._shown = _ShownBuffers(self, w, h)
        return self._shown

    def _image_start(self, out, w: int, h: int):
        """The output of a read-out of w x h pixels (``out`` checked, or a new one, and whether it
        is fresh), the layers' read-out plans and which layers are lit (none: ``out`` is black)."""
        if out is None:
            out = (np.zeros if any(self._dark_rgb) else np.empty)((h, w, 3), dtype=np.uint8)
            fresh = True
        else:
            self._check_out(out, w, h)
            fresh = False
        plans = [self._plan(coefficients) for coefficients in self._eye_coef]
        lit = [li for li, plan in enumerate(plans) if plan is not None]
        if not lit:
            out.fill(0)
        return out, fresh, plans, lit

    def _image_shown(self, out, w: int, h: int) -> np.ndarray:
        """``image(size=(w, h))`` below the tube's own size (see ``image``)."""
        out, fresh, plans, lit = self._image_start(out, w, h)
        if not lit:
            return out
        layers = self.phosphor.layers
        buf = self._shown_buffers(w, h)
        # each class's spot in shown pixels along each axis (s tube pixels a shown pixel:
        # sigma^2 / s^2), less what the tent's own spread already gives it; the blur is folded
        # into the class's averaging, so the classes are simply added
        fx, fy = (w / self.width) ** 2, (h / self.height) ** 2
        ex, ey = area_extra_variance(self.width, w), area_extra_variance(self.height, h)
        unit = self._exposure_scale * self._tone_scale
        for li in lit:
            live, stages, _ = plans[li]
            acc = buf.acc[li]
            for i, (k, _, _) in enumerate(stages):
                v = self._variance[k]
                area = buf.area(max(0.0, v * fx - ex), max(0.0, v * fy - ey))
                self._area_combined(live, k, unit, buf, area, acc if i == 0 else buf.term)
                if i:
                    np.add(acc, buf.term, out=acc)
        mixes = self._mixes(lit, out, fresh)
        for r0 in range(0, h, buf.strip_rows):
            r1 = min(h, r0 + buf.strip_rows)
            n = r1 - r0
            inner = [None] * len(layers)
            for li in lit:
                inner[li] = buf.acc[li][r0:r1]
            self._tone_rows(out, r0, r1, inner, mixes, buf.index[:n], buf.levels[:n],
                            buf.mix[:n], buf.mix_term[:n])
        return out

    def _area_combined(self, live, k: int, scale: float, buf: _ShownBuffers, area, dst: np.ndarray) -> None:
        """dst (shown size) = the area average (blurred) of sum_j coef_j * scale * channel j of
        spot class k; ``area`` is ``buf.area(...)``: the averaging and its row chunks."""
        area, chunks = area
        # channels sharing a bank are combined in one complex product: for the pair a + ib,
        # Re((a + ib)(c_a - i c_b)) = c_a a + c_b b, one pass over the bank instead of three
        # (no BLAS here: OpenBLAS would share a product this size among spinning threads)
        coef = {j: s * scale for j, s in live}
        terms = []
        for b, chs in enumerate(self._bank_channels):
            mine = [j for j in chs if j in coef]
            if len(mine) == 2:
                terms.append((b, np.complex64(complex(coef[chs[0]], -coef[chs[1]]))))
            elif mine:
                terms.append((mine[0], np.float32(coef[mine[0]])))
        for first, end, blocks in chunks:
            n = end - first
            comb, term = buf.comb[:n], buf.comb_term[:n]
            for i, (which, c) in enumerate(terms):
                if isinstance(c, np.complex64):
                    pair = buf.comb_pair[:n]
                    np.multiply(self._bank_data[which][k, first:end, :self.width], c, out=pair)
                    if i == 0:
                        np.copyto(comb, pair.real)
                    else:
                        np.add(comb, pair.real, out=comb)
                elif i == 0:
                    np.multiply(self._view[which][k, first:end], c, out=comb)
                else:
                    np.multiply(self._view[which][k, first:end], c, out=term)
                    np.add(comb, term, out=comb)
            area.rows_from(comb, first, blocks)
        area.columns_to(dst)

    # ------------------------------------------------------------------ tube changes
    def set_phosphor(self, name) -> None:
        """Fit a tube with another phosphor; the new screen starts dark at the same time."""
        self._build(get_phosphor(name))

    def clear(self) -> None:
        """Darken the whole screen at once (all stored light gone); time stays where it is."""
        for data in self._bank_data:
            data.fill(0)
        n = len(self._channels)
        self._bank_empty = [True] * len(self._bank_data)
        self._class_used[:] = False
        self._t_ref_ns = [self._time_ns] * n
        self._bound = [0.0] * n
