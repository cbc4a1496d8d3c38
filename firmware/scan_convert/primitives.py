"""Scan conversion for raster workstations: output primitives turned into frame-buffer pixels.

Pixel coordinates here are frame-buffer columns ``x`` and rows ``y`` (row 0 at the
top, the first line the raster scans); pixel ``(x, y)`` is the sample point
``(x, y)``.  Display-file coordinates (1024 x 1024 units, y up) are mapped by
``units_to_pixels`` exactly as ``docs/architecture.md`` maps them for the CRT:
column ``x * W // 1024``, row ``(1023 - y) * H // 1024``.

Primitives (all vectorised; no Python loop over pixels):

* ``bresenham`` / ``bresenham_segments`` -- J. E. Bresenham's line algorithm
  (IBM Systems Journal 4(1), 1965), integer-exact in all eight octants.  The loop
  steps the major axis one pixel at a time and moves the minor axis when the
  decision variable ``D`` (start ``2 dm - dM``, ``+2 dm`` per step, ``-2 dM`` per
  minor step) is positive.  Unrolled, the minor offset after ``i`` steps is
  ``floor((2 i dm + dM - 1) / (2 dM))`` -- the pixel nearest the true line, ties
  going to the smaller offset -- which numpy computes for every pixel at once.
  The line is traced from its first end point.
* ``polyline`` with line styles (pixel patterns, phase carried across vertices),
  ``polymarker`` (GKS marker types 1-5), ``text`` (the stroke character ROM of
  ``devices.chargen``), ``fill_area`` (scan-line polygon fill, even-odd rule;
  interior styles HOLLOW, SOLID, PATTERN, HATCH), ``cell_array``.

The display file reaches these through the display processor: see
``firmware.scan_convert.renderer`` (``RasterRenderer``, ``RasterWorkstation``).
"""
from __future__ import annotations

import numpy as np

from devices import chargen
from devices.framebuffer import FrameBuffer, FrameBufferError
from firmware import halftone, isa
from firmware.gks_errors import LINETYPE_NOT_SUPPORTED, GKSError

SCREEN_UNITS = 1024

# Work budgets (issue 11): a fill's spans are counted before any is built -- one crossing per
# edge per scan line it spans, from the edges' row ranges clipped to the frame buffer, O(edges +
# rows) -- and a fill that would need more than MAX_FILL_SPANS spans (or a HOLLOW outline of more
# than MAX_OUTLINE_PIXELS pixels) is refused, GKS 300, before anything is allocated for it.  The
# scan-line x edge intersection matrix is built in blocks of at most _SPAN_BLOCK_CELLS.  On a
# 1024-row frame buffer the span budget admits any polygon of up to 4,096 edges.
MAX_FILL_SPANS = 1 << 21
MAX_OUTLINE_PIXELS = 1 << 22
_SPAN_BLOCK_CELLS = 1 << 20

# Line-style pixel patterns (1 = pixel written), repeated along the line's pixels.
# Index = SET_LINESTYLE immediate = GKS linetype - 1.
LINE_PATTERNS = {
    "SOLID": "1",
    "DASHED": "1111111100000000",        # 8 on, 8 off
    "DOTTED": "1000",                    # 1 on, 3 off
    "DASH_DOT": "1111111000100000",      # 7 on, 3 off, 1 on, 5 off
}
_PATTERN_BITS = [np.array([c == "1" for c in LINE_PATTERNS[name]], dtype=bool) for name in isa.LINESTYLES]

MARKER_TYPES = {1: "DOT", 2: "PLUS", 3: "ASTERISK", 4: "CIRCLE", 5: "DIAGONAL_CROSS"}
INTERIOR_STYLES = ("HOLLOW", "SOLID", "PATTERN", "HATCH")
HATCH_STYLES = ("HORIZONTAL", "VERTICAL", "DIAGONAL_45", "DIAGONAL_135", "CROSS", "DIAGONAL_CROSS")


# ------------------------------------------------------------------ coordinates
def units_to_pixels(x, y, width: int, height: int):
    """Display-file units (y up, 0..1023) -> frame-buffer (column, row), integer floor."""
    x = np.asarray(x, dtype=np.int64)
    y = np.asarray(y, dtype=np.int64)
    return (x * width) // SCREEN_UNITS, ((SCREEN_UNITS - 1 - y) * height) // SCREEN_UNITS


# ------------------------------------------------------------------ Bresenham
MAX_LINE_PIXELS = 1 << 30        # clip_steps' integer arithmetic is exact below this (2^62 products)


def clip_steps(x0, y0, x1, y1, width: int, height: int, first=0):
    """The steps ``[i0, i1]`` of Bresenham lines (int arrays of end points, pixels) that lie on a
    ``width`` x ``height`` frame buffer, from step ``first`` (1: the first end point is not
    written); ``i1 < i0`` when none do.

    Step i of a line of major extent M and minor extent m is i along the major axis and
    ``off(i) = floor((2 i m + M - 1) / (2 M))`` along the minor one (``bresenham_segments``).
    Both coordinates are monotonic in i, so the steps inside are one range, found in integers
    from the inverse of ``off``: off(i) >= t exactly when i >= ceil((2 M t - M + 1) / (2 m)), and
    off(i) <= t exactly when i <= floor((2 M t + M) / (2 m)).  Exact for M < ``MAX_LINE_PIXELS``."""
    x0, y0, x1, y1 = (np.asarray(a, dtype=np.int64) for a in (x0, y0, x1, y1))
    dx, dy = x1 - x0, y1 - y0
    ax, ay = np.abs(dx), np.abs(dy)
    M, m = np.maximum(ax, ay), np.minimum(ax, ay)
    xmaj = ax >= ay
    A0, B0 = np.where(xmaj, x0, y0), np.where(xmaj, y0, x0)
    sA, sB = np.where(xmaj, np.sign(dx), np.sign(dy)), np.where(xmaj, np.sign(dy), np.sign(dx))
    NA, NB = np.where(xmaj, width, height), np.where(xmaj, height, width)
    # the major axis: A0 + sA i in [0, NA)
    inside_a = (A0 >= 0) & (A0 < NA)
    lo = np.where(sA > 0, -A0, np.where(sA < 0, A0 - NA + 1, np.where(inside_a, 0, M + 1)))
    hi = np.where(sA > 0, NA - 1 - A0, np.where(sA < 0, A0, M))
    # the minor one: off(i) in [tlo, thi]
    tlo = np.where(sB >= 0, -B0, B0 - NB + 1)
    thi = np.where(sB >= 0, NB - 1 - B0, B0)
    mm = np.maximum(m, 1)
    ilo = -((-(2 * M * tlo - M + 1)) // (2 * mm))
    ihi = (2 * M * thi + M) // (2 * mm)
    inside_b = (B0 >= 0) & (B0 < NB)
    ilo = np.where(m > 0, ilo, np.where(inside_b, 0, M + 1))
    ihi = np.where(m > 0, ihi, M)
    i0 = np.maximum.reduce([np.broadcast_to(np.asarray(first, dtype=np.int64), M.shape), lo, ilo])
    i1 = np.minimum.reduce([M, hi, ihi])
    return i0, i1


def bresenham_segments(segments, first=None, last=None):
    """Pixels of many lines at once: ``segments`` (N, 4) int ``x0, y0, x1, y1``.

    Returns ``(xs, ys, seg, step)``: int64 pixel coordinates in drawing order,
    the index of the line each pixel belongs to and its step number along it
    (0 at the first end point).  Every line has ``max(|dx|, |dy|) + 1`` pixels,
    or with ``first`` / ``last`` (int arrays, e.g. ``clip_steps``) only its steps
    ``first..last``: a line is never expanded beyond what is wanted of it.
    """
    s = np.asarray(segments, dtype=np.int64).reshape(-1, 4)
    if s.shape[0] == 0:
        e = np.zeros(0, dtype=np.int64)
        return e, e, e, e
    x0, y0, x1, y1 = s.T
    dx, dy = x1 - x0, y1 - y0
    ax, ay = np.abs(dx), np.abs(dy)
    sx, sy = np.sign(dx), np.sign(dy)
    major = np.maximum(ax, ay)
    minor = np.minimum(ax, ay)
    i0 = np.zeros_like(major) if first is None else np.asarray(first, dtype=np.int64)
    i1 = major if last is None else np.asarray(last, dtype=np.int64)
    counts = np.maximum(i1 - i0 + 1, 0)
    seg = np.repeat(np.arange(s.shape[0]), counts)
    starts = np.cumsum(counts) - counts
    step = np.arange(int(counts.sum()), dtype=np.int64) - np.repeat(starts - i0, counts)
    M = major[seg]
    m = minor[seg]
    off = np.where(M > 0, (2 * step * m + M - 1) // np.maximum(2 * M, 1), 0)
    x_major = ax[seg] >= ay[seg]
    xs = x0[seg] + sx[seg] * np.where(x_major, step, off)
    ys = y0[seg] + sy[seg] * np.where(x_major, off, step)
    return xs, ys, seg, step


def bresenham(x0: int, y0: int, x1: int, y1: int):
    """The pixels (xs, ys) of one Bresenham line from (x0, y0) to (x1, y1), in drawing order."""
    xs, ys, _, _ = bresenham_segments([[x0, y0, x1, y1]])
    return xs, ys


# ------------------------------------------------------------------ helpers
def _check_linestyle(style) -> int:
    if isinstance(style, str):
        key = style.upper()
        if key not in isa.LINESTYLES:
            raise GKSError(LINETYPE_NOT_SUPPORTED, "polyline", f"line style {style!r} not one of {isa.LINESTYLES}")
        return isa.LINESTYLES.index(key)
    style = int(style)
    if not 0 <= style < len(isa.LINESTYLES):
        raise GKSError(LINETYPE_NOT_SUPPORTED, "polyline",
                       f"line style index {style} (linetype {style + 1}) outside 0..{len(isa.LINESTYLES) - 1}")
    return style


def _colour_value(fb: FrameBuffer, colour, function: str):
    """Validate a colour for ``fb``: an index (<= 8 bpp) or an RGB triple / 0xRRGGBB (24 bpp)."""
    try:
        return fb._check_values(colour, 1)[:1]
    except FrameBufferError as err:
        raise GKSError(err.gks_error or 93, function, str(err)) from None


def plot(fb: FrameBuffer, xs, ys, colour, buffer=None, *, intensity: float = 1.0,
         function: str = "plot") -> int:
    """Write ``colour`` at the pixels (xs, ys) that lie on the frame buffer (others are clipped).

    ``intensity`` < 1 on a 1-bit frame buffer is shown by ordered dither (4 x 4 Bayer):
    only the pixels the dither lights are written.  Returns the pixels written.
    """
    value = _colour_value(fb, colour, function)
    xs = np.asarray(xs, dtype=np.int64)
    ys = np.asarray(ys, dtype=np.int64)
    keep = (xs >= 0) & (xs < fb.width) & (ys >= 0) & (ys < fb.height)
    if fb.bits_per_pixel == 1 and intensity < 1.0:
        keep &= halftone.dither_mask(max(0.0, float(intensity)), xs, ys, 4)
    if not keep.all():
        xs, ys = xs[keep], ys[keep]
    if xs.size == 0:
        return 0
    vals = np.broadcast_to(value[0], (xs.size, 3) if fb.bits_per_pixel == 24 else (xs.size,))
    return fb.write_pixels(xs, ys, vals, buffer)


def _styled(xs, ys, phase_index, style: int):
    """Keep the pixels whose pattern bit (at ``phase_index``) is set."""
    if style == 0:
        return xs, ys
    bits = _PATTERN_BITS[style]
    on = bits[phase_index % bits.size]
    return xs[on], ys[on]


# ------------------------------------------------------------------ polyline / markers / text
def polyline_pixels(points, linestyle=0, phase: int = 0):
    """Pixels of a polyline through integer ``points`` (N, 2), styled.

    Interior vertices are written once (each segment after the first skips its
    first pixel) and the pattern runs on across vertices.  Returns
    ``(xs, ys, next_phase)``.
    """
    style = _check_linestyle(linestyle)
    p = np.asarray(points, dtype=np.int64).reshape(-1, 2)
    if p.shape[0] < 2:
        raise GKSError(100, "polyline", f"a polyline needs at least 2 points, got {p.shape[0]}")
    segs = np.concatenate([p[:-1], p[1:]], axis=1)
    xs, ys, seg, step = bresenham_segments(segs)
    keep = (seg == 0) | (step > 0)
    xs, ys = xs[keep], ys[keep]
    idx = phase + np.arange(xs.size)
    sx, sy = _styled(xs, ys, idx, style)
    return sx, sy, int(phase + xs.size)


def polyline(fb: FrameBuffer, points, colour=1, linestyle=0, buffer=None, *, phase: int = 0,
             intensity: float = 1.0) -> int:
    """Draw a polyline through pixel ``points`` (N, 2); returns the pixels written."""
    xs, ys, _ = polyline_pixels(points, linestyle, phase)
    return plot(fb, xs, ys, colour, buffer, intensity=intensity, function="polyline")


def circle_pixels(cx: int, cy: int, r: int):
    """Pixels nearest a circle of radius ``r`` (8-way symmetric; one octant computed)."""
    r = int(r)
    if r <= 0:
        return np.array([cx], dtype=np.int64), np.array([cy], dtype=np.int64)
    a = np.arange(int(np.floor(r / np.sqrt(2))) + 1, dtype=np.int64)
    # y with x^2 + y^2 nearest r^2: the midpoint test (y - 1/2)^2 < r^2 - x^2 <= (y + 1/2)^2
    b = np.floor(np.sqrt(np.maximum(r * r - a * a, 0)) + 0.5).astype(np.int64)
    xs = np.concatenate([a, b, -a, -b, a, b, -a, -b])
    ys = np.concatenate([b, a, b, a, -b, -a, -b, -a])
    return cx + xs, cy + ys


def marker_pixels(marker_type: int, x: int, y: int, size_px: int = 3):
    """Pixels of one GKS marker centred at (x, y); ``size_px`` is the half-size in pixels."""
    mt = int(marker_type)
    if mt == 0:
        raise GKSError(69, "polymarker", "marker type is zero")
    if mt not in MARKER_TYPES:
        raise GKSError(70, "polymarker", f"marker type {mt} not one of {sorted(MARKER_TYPES)}")
    r = int(size_px)
    if r < 0:
        raise GKSError(71, "polymarker", "marker size is negative")
    if mt == 1:
        return np.array([x], dtype=np.int64), np.array([y], dtype=np.int64)
    if mt == 4:
        return circle_pixels(x, y, r)
    plus = [[x - r, y, x + r, y], [x, y - r, x, y + r]]
    cross = [[x - r, y - r, x + r, y + r], [x - r, y + r, x + r, y - r]]
    segs = {2: plus, 3: plus + cross, 5: cross}[mt]
    xs, ys, _, _ = bresenham_segments(segs)
    return xs, ys


def polymarker(fb: FrameBuffer, points, colour=1, marker_type: int = 3, size_px: int = 3,
               buffer=None) -> int:
    """Draw a marker at each pixel point (N, 2); returns the pixels written."""
    p = np.asarray(points, dtype=np.int64).reshape(-1, 2)
    if p.shape[0] < 1:
        raise GKSError(100, "polymarker", "no points")
    mx, my = marker_pixels(marker_type, 0, 0, size_px)
    xs = (p[:, 0:1] + mx[None, :]).reshape(-1)
    ys = (p[:, 1:2] + my[None, :]).reshape(-1)
    return plot(fb, xs, ys, colour, buffer, function="polymarker")


def text_segments(text: str, x: int, y: int, scale: int = 1) -> np.ndarray:
    """(K, 4) pixel segments of ``text`` in the stroke font; (x, y) is the lower-left pixel of the
    first cell, ``scale`` pixels per grid step; glyph y goes up the screen (rows decrease)."""
    try:
        g = chargen.glyph_strokes(text, int(scale), 0, 0)
    except ValueError as err:
        raise GKSError(101, "text", str(err)) from None
    g = np.asarray(g, dtype=np.int64).reshape(-1, 4)
    out = np.empty_like(g)
    out[:, 0::2] = x + g[:, 0::2]
    out[:, 1::2] = y - g[:, 1::2]
    return out


def text(fb: FrameBuffer, x: int, y: int, string: str, colour=1, scale: int = 1, buffer=None) -> int:
    """Draw ``string`` with the stroke character generator; returns the pixels written."""
    xs, ys, _, _ = bresenham_segments(text_segments(string, x, y, scale))
    return plot(fb, xs, ys, colour, buffer, function="text")


# ------------------------------------------------------------------ fill area
def _polygon_edges(vertices):
    """Edges (p0, p1) of one closed polygon (N, 2) or of a list of closed contours."""
    if isinstance(vertices, (list, tuple)) and vertices and np.ndim(vertices[0]) == 2:
        contours = [np.asarray(c, dtype=np.float64).reshape(-1, 2) for c in vertices]
    else:
        contours = [np.asarray(vertices, dtype=np.float64).reshape(-1, 2)]
    for c in contours:
        if c.shape[0] < 3:
            raise GKSError(100, "fill_area", f"a fill area needs at least 3 points, got {c.shape[0]}")
        if not np.all(np.isfinite(c)):
            raise GKSError(100, "fill_area", "vertices must be finite")
    p0 = np.concatenate(contours)
    p1 = np.concatenate([np.roll(c, -1, axis=0) for c in contours])
    return p0, p1


def fill_span_count(vertices, height: int | None = None) -> int:
    """At most how many spans ``even_odd_spans`` builds for ``vertices`` (rows clipped to
    ``[0, height)``): the sum over scan lines of half the edges crossing each, counted per edge
    from its row range (a difference array over the rows), without building anything."""
    p0, p1 = _polygon_edges(vertices)
    return _span_bound(*_live_edges(p0, p1), height)[0]


def _live_edges(p0, p1):
    ylo = np.minimum(p0[:, 1], p1[:, 1])
    yhi = np.maximum(p0[:, 1], p1[:, 1])
    live = yhi > ylo
    return p0[live], p1[live], ylo[live], yhi[live]


def _span_bound(p0, p1, ylo, yhi, height):
    """(spans bound, r0, r1): the rows [r0, r1) the fill covers and at most how many spans it has."""
    if p0.shape[0] == 0:
        return 0, 0, 0
    r0 = int(np.ceil(ylo.min()))
    r1 = int(np.ceil(yhi.max()))             # exclusive
    if height is not None:
        r0, r1 = max(r0, 0), min(r1, int(height))
    if r1 <= r0:
        return 0, r0, r0
    # edge e crosses the rows ceil(ylo) .. ceil(yhi) - 1, clipped to [r0, r1)
    first = np.clip(np.ceil(ylo), r0, r1).astype(np.int64) - r0
    end = np.clip(np.ceil(yhi), r0, r1).astype(np.int64) - r0
    diff = np.zeros(r1 - r0 + 1, dtype=np.int64)
    np.add.at(diff, first, 1)
    np.add.at(diff, end, -1)
    crossings = np.cumsum(diff[:-1])
    return int((crossings // 2).sum()), r0, r1


def even_odd_spans(vertices, height: int | None = None):
    """Scan-line spans of a polygon by the even-odd rule.

    ``vertices`` (N, 2) in pixel coordinates (closing edge implied), or a list of
    such contours (holes are inner contours: even-odd needs no orientation).  Each scan
    line ``y`` crosses the edges whose y-range is ``[y_lo, y_hi)`` (half open, so
    a vertex is counted once and horizontal edges not at all); the sorted
    crossings pair up as (enter, leave) and pixel ``x`` is inside when
    ``enter <= x < leave``.  Returns ``(rows, x_start, x_end)`` with half-open
    column ranges, one entry per span.  More than ``MAX_FILL_SPANS`` spans (counted
    first, see ``fill_span_count``) is GKS 300, with nothing built.
    """
    p0, p1 = _polygon_edges(vertices)
    p0, p1, ylo, yhi = _live_edges(p0, p1)
    bound, r0, r1 = _span_bound(p0, p1, ylo, yhi, height)
    e = np.zeros(0, dtype=np.int64)
    if bound == 0:
        return e, e, e
    if bound > MAX_FILL_SPANS:
        raise GKSError(300, "fill_area", f"the fill would need up to {bound:,} spans over {r1 - r0} scan lines "
                                         f"and {p0.shape[0]} edges; the budget is {MAX_FILL_SPANS:,}")
    dy = p1[:, 1] - p0[:, 1]
    slope = (p1[:, 0] - p0[:, 0]) / dy
    block = max(1, _SPAN_BLOCK_CELLS // p0.shape[0])
    out_r, out_a, out_b = [], [], []
    for b0 in range(r0, r1, block):
        yy = np.arange(b0, min(r1, b0 + block), dtype=np.float64)[:, None]
        active = (yy >= ylo[None, :]) & (yy < yhi[None, :])
        xc = p0[None, :, 0] + (yy - p0[None, :, 1]) * slope[None, :]
        xc = np.where(active, np.ceil(xc), np.inf)       # first pixel at or right of the crossing
        xc.sort(axis=1)
        enter, leave = xc[:, 0::2], xc[:, 1::2]
        if leave.shape[1] < enter.shape[1]:
            enter = enter[:, :leave.shape[1]]
        ok = np.isfinite(leave) & (leave > enter)
        ri, ci = np.nonzero(ok)
        out_r.append((ri + b0).astype(np.int64))
        out_a.append(enter[ri, ci].astype(np.int64))
        out_b.append(leave[ri, ci].astype(np.int64))
    return np.concatenate(out_r), np.concatenate(out_a), np.concatenate(out_b)


def spans_to_pixels(rows, x_start, x_end, width: int | None = None):
    """Expand half-open spans into pixel coordinate arrays (clipped to ``[0, width)``)."""
    rows, a, b = (np.asarray(v, dtype=np.int64) for v in (rows, x_start, x_end))
    if width is not None:
        a, b = np.clip(a, 0, width), np.clip(b, 0, width)
    n = np.maximum(b - a, 0)
    total = int(n.sum())
    if total == 0:
        e = np.zeros(0, dtype=np.int64)
        return e, e
    idx = np.repeat(np.arange(rows.size), n)
    starts = np.cumsum(n) - n
    xs = a[idx] + np.arange(total) - starts[idx]
    return xs, rows[idx]


def hatch_mask(xs, ys, style: str, spacing_px: int = 8) -> np.ndarray:
    """True on the hatch lines of ``style`` (anchored at pixel (0, 0))."""
    s = int(spacing_px)
    if s <= 0:
        raise ValueError("hatch spacing must be positive")
    key = str(style).upper()
    if key not in HATCH_STYLES:
        raise GKSError(83, "fill_area", f"hatch style {style!r} not one of {HATCH_STYLES}")
    h = ys % s == 0
    v = xs % s == 0
    d45 = (xs + ys) % s == 0          # rows grow downwards: x + y constant rises to the right
    d135 = (xs - ys) % s == 0
    return {"HORIZONTAL": h, "VERTICAL": v, "DIAGONAL_45": d45, "DIAGONAL_135": d135,
            "CROSS": h | v, "DIAGONAL_CROSS": d45 | d135}[key]


def fill_area(fb: FrameBuffer, vertices, colour=1, interior: str = "SOLID", buffer=None, *,
              pattern=None, hatch: str = "CROSS", hatch_spacing_px: int = 8,
              pattern_origin=(0, 0)) -> int:
    """Fill a polygon (even-odd rule) with an interior style; returns the pixels written.

    HOLLOW draws the boundary (closed polyline through the rounded vertices); SOLID
    writes ``colour``; PATTERN tiles ``pattern`` (2-D array of colour indices, or of RGB
    triples on 24 bits) from ``pattern_origin``; HATCH writes ``colour`` on hatch lines.
    """
    style = str(interior).upper()
    if style not in INTERIOR_STYLES:
        raise GKSError(83, "fill_area", f"interior style {interior!r} not one of {INTERIOR_STYLES}")
    if style == "HOLLOW":
        p0, p1 = _polygon_edges(vertices)
        segs = np.rint(np.concatenate([p0, p1], axis=1))
        n_pixels = float(np.sum(np.maximum(np.abs(segs[:, 2] - segs[:, 0]), np.abs(segs[:, 3] - segs[:, 1])) + 1))
        if n_pixels > MAX_OUTLINE_PIXELS:
            raise GKSError(300, "fill_area", f"the outline would need {n_pixels:,.0f} pixels; "
                                             f"the budget is {MAX_OUTLINE_PIXELS:,}")
        segs = segs.astype(np.int64)
        xs, ys, _, _ = bresenham_segments(segs)
        return plot(fb, xs, ys, colour, buffer, function="fill_area")
    if style == "PATTERN":
        if pattern is None:
            raise GKSError(83, "fill_area", "PATTERN interior style needs a pattern array")
        pat = np.asarray(pattern)
        if pat.ndim < 2 or pat.shape[0] == 0 or pat.shape[1] == 0:
            raise GKSError(83, "fill_area", "pattern must be a non-empty 2-D array")
        try:
            fb._check_values(pat.reshape(-1, 3) if fb.bits_per_pixel == 24 else pat.reshape(-1), pat[..., 0].size
                             if fb.bits_per_pixel == 24 else pat.size)
        except FrameBufferError as err:
            raise GKSError(err.gks_error or 93, "fill_area", str(err)) from None
    else:
        _colour_value(fb, colour, "fill_area")
    rows, a, b = even_odd_spans(vertices, fb.height)
    xs, ys = spans_to_pixels(rows, a, b, fb.width)
    if xs.size == 0:
        return 0
    if style == "SOLID":
        return plot(fb, xs, ys, colour, buffer, function="fill_area")
    if style == "HATCH":
        on = hatch_mask(xs, ys, hatch, hatch_spacing_px)
        return plot(fb, xs[on], ys[on], colour, buffer, function="fill_area")
    ph, pw = pat.shape[0], pat.shape[1]
    ox, oy = int(pattern_origin[0]), int(pattern_origin[1])
    vals = pat[(ys - oy) % ph, (xs - ox) % pw]
    return fb.write_pixels(xs, ys, vals, buffer)


def cell_array(fb: FrameBuffer, p, q, colours, buffer=None) -> int:
    """GKS CELL ARRAY: the rectangle with corners ``p`` and ``q`` (pixel coordinates) is divided
    into ``colours.shape[:2]`` = (ny, nx) cells, cell [0, 0] at corner ``p``; every pixel whose
    sample point lies in the rectangle (half open) takes the colour of the cell it falls in."""
    c = np.asarray(colours)
    if c.ndim < 2 or c.shape[0] == 0 or c.shape[1] == 0:
        raise GKSError(91, "cell_array", "colour array dimensions are invalid")
    ny, nx = c.shape[0], c.shape[1]
    (px, py), (qx, qy) = p, q
    if px == qx or py == qy:
        raise GKSError(51, "cell_array", "the cell rectangle is empty")
    x_lo, x_hi = int(np.ceil(min(px, qx))), int(np.ceil(max(px, qx)))
    y_lo, y_hi = int(np.ceil(min(py, qy))), int(np.ceil(max(py, qy)))
    x_lo, x_hi = max(x_lo, 0), min(x_hi, fb.width)
    y_lo, y_hi = max(y_lo, 0), min(y_hi, fb.height)
    if x_hi <= x_lo or y_hi <= y_lo:
        return 0
    xs = np.arange(x_lo, x_hi)
    ys = np.arange(y_lo, y_hi)
    ci = np.clip(np.floor((xs - px) / (qx - px) * nx).astype(np.int64), 0, nx - 1)
    cj = np.clip(np.floor((ys - py) / (qy - py) * ny).astype(np.int64), 0, ny - 1)
    gx, gy = np.meshgrid(xs, ys)
    vals = c[cj[:, None], ci[None, :]]
    vals = vals.reshape(-1, 3) if fb.bits_per_pixel == 24 else vals.reshape(-1)
    try:
        return fb.write_pixels(gx.reshape(-1), gy.reshape(-1), vals, buffer)
    except FrameBufferError as err:
        raise GKSError(err.gks_error or 93, "cell_array", str(err)) from None
