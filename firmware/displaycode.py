"""The display-code compiler: GKS output primitives (in screen units) to display-file words.

Coordinates arrive already transformed to screen units (integers 0..1023 on
the tube face; anything that fits an int16 is accepted, values outside
-32768..32767 are clamped to int16, floats are rounded to the nearest unit).
All coordinates are emitted as absolute MOVE_ABS / LINE_ABS / POINT operands:
exact, position independent (segments are moved by DELETE) and simple to read
in a disassembly.  Long inputs are built with numpy, never one Python step
per point.

``DisplayCode`` is a builder: each method appends instructions and returns
the builder, ``words()`` gives the whole program as ``numpy.uint16``::

    code = DisplayCode().set_intensity(7).polyline([[0, 0], [100, 0], [100, 100]], linetype=2)
    store.append(code.words())

The builder remembers the line style and character size it has set and only
emits SET_LINESTYLE / SET_CHARSIZE when they change; it knows nothing of the
display processor's registers at the point where its code will be called, so
the first primitive of a builder always sets them.

Fill area on a vector display (documented choice): HOLLOW draws the closed
boundary; SOLID and HATCH draw the boundary plus parallel fill vectors whose
spans are found by scan-line intersection with the even-odd (parity) rule.
SOLID uses horizontal scan lines every ``solid_spacing_units`` (default 1:
every unit row is covered); HATCH uses lines every ``hatch_spacing_units``
(default 8) in the direction(s) of the hatch style index (1 horizontal,
2 vertical, 3 +45 degrees, 4 -45 degrees, 5 horizontal + vertical cross hatch,
6 diagonal cross hatch).  Scan lines lie on multiples of the spacing measured
from the screen origin, so neighbouring areas' hatching lines up.  Successive
scan lines alternate direction (boustrophedon) to keep beam moves short.
PATTERN (style 2) is not supported: GKS error 83.

Work budget (the raster scan converter's, issue 11): the spans of a fill are counted before
any is built (``fill_span_count`` over the scan lines of each direction, O(edges + scan
lines)); a fill needing more than ``MAX_FILL_SPANS`` of them, over all its directions, is
GKS 300 with nothing built, whether it comes from ``fill_area`` or from a direct call of
``scanline_spans``.  The scan-line x edge matrix is built in blocks of ``_SPAN_BLOCK_CELLS``.
"""
from __future__ import annotations

import math

import numpy as np

from firmware import isa
from firmware.gks_errors import LINETYPE_NOT_SUPPORTED, LINETYPE_ZERO, GKSError
from firmware.scan_convert.primitives import MAX_FILL_SPANS, fill_span_count

INT16_MIN, INT16_MAX = -0x8000, 0x7FFF

_OP = {m: op.code << isa.OPCODE_SHIFT for m, op in isa.BY_MNEMONIC.items()}

# GKS linetypes 1..4 (ISO 7942: solid, dashed, dotted, dashed-dotted) map onto
# SET_LINESTYLE 0..3, which the ISA orders the same way.
LINETYPES = {1: "SOLID", 2: "DASHED", 3: "DOTTED", 4: "DASH_DOT"}
assert all(isa.LINESTYLES[k - 1] == v for k, v in LINETYPES.items())

# GKS marker types 1..5 (ISO 7942): dot, plus sign, asterisk, circle, diagonal cross.
MARKER_TYPES = {1: "dot", 2: "plus", 3: "asterisk", 4: "circle", 5: "cross"}
DEFAULT_MARKER_SIZE_UNITS = 8          # full width of a marker, in screen units
CIRCLE_SIDES = 12                      # circle marker drawn as a regular 12-gon

# GKS interior styles (ISO 7942): HOLLOW 0, SOLID 1, PATTERN 2, HATCH 3.
INTERIOR_STYLES = {"HOLLOW": 0, "SOLID": 1, "PATTERN": 2, "HATCH": 3}
HATCH_STYLES = {1: (0,), 2: (90,), 3: (45,), 4: (-45,), 5: (0, 90), 6: (45, -45)}
DEFAULT_HATCH_SPACING_UNITS = 8
DEFAULT_SOLID_SPACING_UNITS = 1
MAX_TEXT_CHARS = isa.IMM_MASK          # TEXT's count immediate holds up to 1023 characters
MAX_COLOUR_INDEX = isa.IMM_MASK        # SET_COLOUR's immediate


def check_linetype(linetype, function: str) -> None:
    """ISO 7942 Annex B: GKS 63 for linetype 0, 64 for one this workstation does not have (1..4)."""
    number = isinstance(linetype, (int, float, np.number)) and not isinstance(linetype, bool)
    if number and linetype == 0:
        raise GKSError(LINETYPE_ZERO, function, "linetype 0")
    if not (number and linetype in LINETYPES):
        raise GKSError(LINETYPE_NOT_SUPPORTED, function, f"linetype {linetype!r}; this workstation has 1..4")


def _marker_template(kind: str) -> tuple[np.ndarray, np.ndarray]:
    """(mnemonic codes (K,), offsets (K, 2) in units of half the marker size) of one marker."""
    r = np.sqrt(0.5)
    if kind == "dot":
        return np.array([_OP["POINT"]]), np.array([[0.0, 0.0]])
    plus = [("MOVE_ABS", -1, 0), ("LINE_ABS", 1, 0), ("MOVE_ABS", 0, -1), ("LINE_ABS", 0, 1)]
    cross = [("MOVE_ABS", -r, -r), ("LINE_ABS", r, r), ("MOVE_ABS", -r, r), ("LINE_ABS", r, -r)]
    if kind == "plus":
        steps = plus
    elif kind == "cross":
        steps = [(m, x / r, y / r) for m, x, y in cross]     # corners at the full half-size
    elif kind == "asterisk":
        steps = plus + cross
    elif kind == "circle":
        angle = np.linspace(0.0, 2 * np.pi, CIRCLE_SIDES + 1)
        steps = [("MOVE_ABS", 1.0, 0.0)] + [("LINE_ABS", np.cos(a), np.sin(a)) for a in angle[1:]]
    else:
        raise KeyError(kind)
    return (np.array([_OP[m] for m, _, _ in steps]),
            np.array([[x, y] for _, x, y in steps], dtype=np.float64))


_MARKERS = {k: _marker_template(v) for k, v in MARKER_TYPES.items()}


SMALL_POINTS = 16     # below this, plain Python beats numpy's per-call cost
TUBE_MIN, TUBE_MAX = 0, 1023           # the tube face, display-file units (docs/architecture.md)


def clip_vectors(p: np.ndarray, lo: int = TUBE_MIN, hi: int = TUBE_MAX) -> tuple[np.ndarray, np.ndarray]:
    """A polyline's vectors clipped to the square ``lo..hi`` (Liang-Barsky, all vectors at once).

    Returns ``(ops, xy)``: MOVE_ABS/LINE_ABS opcode words and their end points, a MOVE_ABS
    wherever the visible part of the line starts afresh.  Whatever the host sent, no vector
    left reaches outside the tube, so no later stage samples or stores more than the tube.
    """
    a = p[:-1].astype(np.float64)
    d = p[1:].astype(np.float64) - a
    t0 = np.zeros(len(a))
    t1 = np.ones(len(a))
    ok = np.ones(len(a), dtype=bool)
    for k in (0, 1):
        for q_sign, bound in ((-1.0, lo), (1.0, hi)):
            pk = q_sign * d[:, k]
            qk = q_sign * (bound - a[:, k])          # inside when pk * t <= qk
            par = pk == 0
            ok &= ~(par & (qk < 0))
            with np.errstate(divide="ignore", invalid="ignore"):
                r = np.where(par, 0.0, qk / np.where(par, 1.0, pk))
            t0 = np.where(~par & (pk < 0), np.maximum(t0, r), t0)
            t1 = np.where(~par & (pk > 0), np.minimum(t1, r), t1)
    ok &= t0 <= t1
    idx = np.flatnonzero(ok)
    if not len(idx):
        return np.zeros(0, dtype=np.int64), np.zeros((0, 2), dtype=np.int64)
    start = np.clip(np.rint(a[idx] + t0[idx, None] * d[idx]), lo, hi).astype(np.int64)
    end = np.clip(np.rint(a[idx] + t1[idx, None] * d[idx]), lo, hi).astype(np.int64)
    # a vector continues the line if the one before it was visible up to its end and it starts
    # at its own beginning
    cont = np.zeros(len(idx), dtype=bool)
    cont[1:] = (idx[1:] == idx[:-1] + 1) & (t1[idx[:-1]] >= 1.0) & (t0[idx[1:]] <= 0.0)
    move = ~cont
    n = len(idx) + int(move.sum())
    line_pos = np.cumsum(1 + move) - 1
    ops = np.full(n, _OP["LINE_ABS"], dtype=np.int64)
    xy = np.empty((n, 2), dtype=np.int64)
    xy[line_pos] = end
    ops[line_pos[move] - 1] = _OP["MOVE_ABS"]
    xy[line_pos[move] - 1] = start[move]
    return ops, xy


def _inside(p: np.ndarray) -> bool:
    return bool(p.size == 0 or (p.min() >= TUBE_MIN and p.max() <= TUBE_MAX))


def clip_polygon(p: np.ndarray, lo: int = TUBE_MIN, hi: int = TUBE_MAX) -> np.ndarray:
    """A polygon clipped to the square ``lo..hi`` (Sutherland-Hodgman): the part of its
    interior on the tube, so that fill spans are computed for the tube's scan lines only."""
    poly = [tuple(map(float, v)) for v in p]
    for k in (0, 1):
        for bound, keep in ((lo, lambda v, b=lo, k=k: v[k] >= b), (hi, lambda v, b=hi, k=k: v[k] <= b)):
            out = []
            for i, cur in enumerate(poly):
                prev = poly[i - 1]
                if keep(cur) != keep(prev):
                    t = (bound - prev[k]) / (cur[k] - prev[k])
                    out.append(tuple(prev[j] + t * (cur[j] - prev[j]) for j in (0, 1)))
                if keep(cur):
                    out.append(cur)
            poly = out
            if not poly:
                return np.zeros((0, 2), dtype=np.int64)
    return np.clip(np.rint(np.array(poly)), lo, hi).astype(np.int64)


def _coords(points, function: str, min_points: int) -> np.ndarray:
    """Points as an (N, 2) int64 array clamped to int16; GKS 100 if there are too few."""
    p = np.asarray(points)
    if p.ndim == 2 and p.shape[1] == 2 and min_points <= p.shape[0] <= SMALL_POINTS:
        # the same rounding (half to even) and clamping as below, without numpy's overheads
        flat = p.ravel().tolist()
        if p.dtype.kind != "i":
            if not all(map(math.isfinite, flat)):
                raise ValueError(f"{function}: coordinates must be finite")
            flat = [round(v) for v in flat]
        flat = [INT16_MIN if v < INT16_MIN else INT16_MAX if v > INT16_MAX else v for v in flat]
        return np.array(flat, dtype=np.int64).reshape(-1, 2)
    if p.size == 0:
        p = p.reshape(0, 2)
    if p.ndim != 2 or p.shape[1] != 2:
        raise ValueError(f"{function}: points must be an N x 2 array, got shape {p.shape}")
    if p.shape[0] < min_points:
        raise GKSError(100, function, f"{p.shape[0]} points; at least {min_points} needed")
    if not np.issubdtype(p.dtype, np.integer):
        p = p.astype(np.float64)
        if not np.all(np.isfinite(p)):
            raise ValueError(f"{function}: coordinates must be finite")
        p = np.rint(np.clip(p, INT16_MIN, INT16_MAX))
    return np.clip(p, INT16_MIN, INT16_MAX).astype(np.int64)


def _instructions(opwords: np.ndarray, xy: np.ndarray) -> np.ndarray:
    """Interleave opcode words (N,) with their two operands (N, 2) into 3N words."""
    out = np.empty((opwords.shape[0], 3), dtype=np.int64)
    out[:, 0] = opwords
    out[:, 1:] = xy
    return (out.reshape(-1) & isa.WORD_MASK).astype(np.uint16)


class DisplayCode:
    """A builder of display code for one segment (or the unsegmented area)."""

    def __init__(self):
        self._chunks: list[np.ndarray] = []
        self._linestyle: int | None = None
        self._char_size: int | None = None

    # ------------------------------------------------------------------ output
    def words(self) -> np.ndarray:
        """Everything built so far as one uint16 array."""
        if not self._chunks:
            return np.zeros(0, dtype=np.uint16)
        return np.concatenate(self._chunks)

    def __len__(self) -> int:
        return sum(int(c.size) for c in self._chunks)

    def _emit(self, words) -> None:
        self._chunks.append(np.asarray(words, dtype=np.uint16))

    def _set_linestyle(self, style: int) -> None:
        if self._linestyle != style:
            self._emit(isa.encode("SET_LINESTYLE", imm=style))
            self._linestyle = style

    # ------------------------------------------------------------------ attributes
    def set_intensity(self, level: int) -> "DisplayCode":
        """Beam intensity level 0..7 (SET_INTENSITY)."""
        if isinstance(level, bool) or not isinstance(level, (int, np.integer)) \
                or not 0 <= level < isa.INTENSITY_LEVELS:
            raise ValueError(f"intensity level {level!r} outside 0..{isa.INTENSITY_LEVELS - 1}")
        self._emit(isa.encode("SET_INTENSITY", imm=int(level)))
        return self

    def set_colour(self, index: int) -> "DisplayCode":
        """Colour index (SET_COLOUR): GKS 92 if negative, 93 above the 10-bit immediate."""
        if isinstance(index, bool) or not isinstance(index, (int, np.integer)):
            raise GKSError(93, "SET COLOUR", f"colour index {index!r} is not an integer")
        if index < 0:
            raise GKSError(92, "SET COLOUR", f"colour index {index}")
        if index > MAX_COLOUR_INDEX:
            raise GKSError(93, "SET COLOUR", f"colour index {index} > {MAX_COLOUR_INDEX}")
        self._emit(isa.encode("SET_COLOUR", imm=int(index)))
        return self

    def set_char_size(self, size: int) -> "DisplayCode":
        """Character size 0..3 (SET_CHARSIZE), emitted only when it changes."""
        if isinstance(size, bool) or not isinstance(size, (int, np.integer)) \
                or not 0 <= size < isa.CHAR_SIZES:
            raise ValueError(f"character size {size!r} outside 0..{isa.CHAR_SIZES - 1}")
        if self._char_size != int(size):
            self._emit(isa.encode("SET_CHARSIZE", imm=int(size)))
            self._char_size = int(size)
        return self

    # ------------------------------------------------------------------ primitives
    def polyline(self, points, linetype: int = 1) -> "DisplayCode":
        """POLYLINE: SET_LINESTYLE (if changed), MOVE_ABS to the first point, LINE_ABS to each next one.

        GKS 100 for fewer than 2 points, 63 for linetype 0, 64 for a linetype other than 1..4.
        """
        fn = "POLYLINE"
        check_linetype(linetype, fn)
        p = _coords(points, fn, 2)
        self._set_linestyle(int(linetype) - 1)
        if _inside(p):
            ops = np.full(p.shape[0], _OP["LINE_ABS"], dtype=np.int64)
            ops[0] = _OP["MOVE_ABS"]
        else:                                           # off the tube: clipped to it
            ops, p = clip_vectors(p)
            if not len(ops):
                return self
        self._emit(_instructions(ops, p))
        return self

    def curve(self, words, linetype: int = 1) -> "DisplayCode":
        """Curve-hardware words (``firmware.curvecode``: MOVE_ABS + ARC or BEZIER) in the polyline's
        line style; the caller has checked that the curve stays on the tube."""
        check_linetype(linetype, "GENERALIZED DRAWING PRIMITIVE")
        self._set_linestyle(int(linetype) - 1)
        self._emit(words)
        return self

    def polylines(self, strokes) -> "DisplayCode":
        """Separate solid vectors, (N, 2, 2) end points: MOVE_ABS + LINE_ABS each, no line
        style (stroke text and hatching are drawn solid)."""
        s = np.asarray(strokes, dtype=np.float64).reshape(-1, 2, 2)
        if not len(s):
            return self
        p = _coords(s.reshape(-1, 2), "TEXT", 2)
        self._set_linestyle(0)
        if not _inside(p):                              # each stroke clipped to the tube on its own
            q = p.reshape(-1, 2, 2)
            pieces = [clip_vectors(v) for v in q]
            ops = np.concatenate([o for o, _ in pieces]) if pieces else np.zeros(0, np.int64)
            if not len(ops):
                return self
            self._emit(_instructions(ops, np.concatenate([x for _, x in pieces])))
            return self
        ops = np.tile(np.array([_OP["MOVE_ABS"], _OP["LINE_ABS"]], dtype=np.int64), len(s))
        self._emit(_instructions(ops, p))
        return self

    def polymarker(self, points, marker_type: int = 3,
                   size_units: float = DEFAULT_MARKER_SIZE_UNITS) -> "DisplayCode":
        """POLYMARKER: each marker built from POINT (dot) or short solid vectors around its point.

        ``size_units`` is the full width of a marker.  GKS 100 for no points, 69 for marker
        type 0, 70 for a type other than 1..5, 71 for a negative size.
        """
        fn = "POLYMARKER"
        if marker_type == 0:
            raise GKSError(69, fn, "marker type 0")
        if marker_type not in MARKER_TYPES:
            raise GKSError(70, fn, f"marker type {marker_type!r}; this workstation has 1..5")
        if not np.isfinite(size_units) or size_units < 0:
            raise GKSError(71, fn, f"marker size {size_units!r}")
        p = _coords(points, fn, 1)
        # GKS clips markers by their position: a marker whose point is off the tube is not drawn
        p = p[(p >= TUBE_MIN).all(axis=1) & (p <= TUBE_MAX).all(axis=1)]
        if not len(p):
            return self
        size_units = min(float(size_units), float(TUBE_MAX + 1))
        ops, offsets = _MARKERS[int(marker_type)]
        if marker_type != 1:
            self._set_linestyle(0)                        # markers are always drawn solid
        delta = np.rint(offsets * (size_units / 2.0)).astype(np.int64)       # (K, 2)
        xy = np.clip(p[:, None, :] + delta[None, :, :], INT16_MIN, INT16_MAX)  # (N, K, 2)
        opwords = np.broadcast_to(ops, (p.shape[0], ops.shape[0]))
        self._emit(_instructions(opwords.reshape(-1), xy.reshape(-1, 2)))
        return self

    def text(self, x: int, y: int, string: str, char_size: int | None = None) -> "DisplayCode":
        """TEXT: SET_CHARSIZE (if given and changed), MOVE_ABS (x, y), then TEXT instructions of
        at most 1023 characters each (the beam advances, so the pieces join up).

        Only printable ASCII (0x20..0x7E) can be drawn by the character generator: GKS 101 otherwise.
        """
        fn = "TEXT"
        if not isinstance(string, str):
            raise GKSError(101, fn, f"text must be a str, got {type(string).__name__}")
        bad = [i for i, ch in enumerate(string) if not " " <= ch <= "~"]
        if bad:
            raise GKSError(101, fn, f"character {string[bad[0]]!r} at position {bad[0]} is not printable ASCII")
        if char_size is not None:
            self.set_char_size(char_size)
        if not string:
            return self
        p = _coords([[x, y]], fn, 1)
        out = [_instructions(np.array([_OP["MOVE_ABS"]]), p)]
        for i in range(0, len(string), MAX_TEXT_CHARS):
            out.append(np.asarray(isa.encode("TEXT", text=string[i:i + MAX_TEXT_CHARS]), dtype=np.uint16))
        self._emit(np.concatenate(out))
        return self

    def fill_area(self, points, interior_style="HOLLOW", hatch_style: int = 1,
                  hatch_spacing_units: int = DEFAULT_HATCH_SPACING_UNITS,
                  solid_spacing_units: int = DEFAULT_SOLID_SPACING_UNITS) -> "DisplayCode":
        """FILL AREA on a vector display (see the module docstring for the method).

        ``interior_style``: "HOLLOW"/"SOLID"/"HATCH" or GKS numbers 0/1/3; "PATTERN" (2) and
        anything else is GKS 83.  GKS 100 for fewer than 3 points.
        """
        fn = "FILL AREA"
        style = INTERIOR_STYLES.get(interior_style.upper()) if isinstance(interior_style, str) else interior_style
        if style not in (0, 1, 3) or isinstance(style, bool):
            raise GKSError(83, fn, f"interior style {interior_style!r}; this workstation has HOLLOW, SOLID, HATCH")
        if style == 3 and hatch_style not in HATCH_STYLES:
            raise GKSError(83, fn, f"hatch style {hatch_style!r}; this workstation has 1..6")
        spacing = solid_spacing_units if style == 1 else hatch_spacing_units
        if style != 0 and not (isinstance(spacing, (int, np.integer)) and spacing >= 1):
            raise ValueError(f"{fn}: line spacing {spacing!r} must be a whole number of units >= 1")
        p = _coords(points, fn, 3)
        closed = np.vstack([p, p[:1]])
        if _inside(p):
            ops = np.full(closed.shape[0], _OP["LINE_ABS"], dtype=np.int64)
            ops[0] = _OP["MOVE_ABS"]
            chunks = [_instructions(ops, closed)]
        else:                  # off the tube: the outline clipped, the interior of the tube's part
            ops, xy = clip_vectors(closed)
            chunks = [_instructions(ops, xy)] if len(ops) else []
            p = clip_polygon(p)
            if len(p) < 3:
                if chunks:
                    self._set_linestyle(0)
                    self._emit(np.concatenate(chunks))
                return self
        angles = (0,) if style == 1 else (HATCH_STYLES[hatch_style] if style == 3 else ())
        _check_span_budget(sum(scanline_span_count(p, int(spacing), a) for a in angles), p.shape[0], fn)
        self._set_linestyle(0)                          # boundary and fill vectors are drawn solid
        for angle in angles:
            spans = scanline_spans(p, int(spacing), angle)
            if spans.shape[0]:
                ops = np.tile([_OP["MOVE_ABS"], _OP["LINE_ABS"]], spans.shape[0])
                chunks.append(_instructions(ops, spans.reshape(-1, 2)))
        if chunks:
            self._emit(np.concatenate(chunks))
        return self


_DIRECTIONS = {0: (1.0, 0.0), 90: (0.0, 1.0), 45: (np.sqrt(0.5), np.sqrt(0.5)), -45: (np.sqrt(0.5), -np.sqrt(0.5))}
_SPAN_BLOCK_CELLS = 1 << 20             # scan lines x edges built at once by scanline_spans


def _scan_frame(points, spacing_units: int, angle_deg: int):
    """(u, v): the vertices rotated into the scan frame (u along the scan lines, v across)."""
    if angle_deg not in _DIRECTIONS:
        raise ValueError(f"scan-line direction {angle_deg!r} not one of {sorted(_DIRECTIONS)}")
    if not (isinstance(spacing_units, (int, np.integer)) and spacing_units >= 1):
        raise ValueError(f"line spacing {spacing_units!r} must be a whole number of units >= 1")
    c, s = _DIRECTIONS[angle_deg]
    p = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    if p.shape[0] < 3 or not np.isfinite(p).all():
        raise GKSError(100, "FILL AREA", f"a fill area needs at least 3 finite points, got {p.shape[0]}")
    return p[:, 0] * c + p[:, 1] * s, -p[:, 0] * s + p[:, 1] * c


def scanline_span_count(points, spacing_units: int, angle_deg: int = 0) -> int:
    """At most how many spans ``scanline_spans`` builds, counted without building any: half the
    edges crossing each scan line, summed (the scan converter's ``fill_span_count`` in the scan
    frame, where scan line k lies at v = k * spacing).  A polygon crossing more scan lines than
    the budget has spans answers just that number of lines (each line between its extremes
    crosses the boundary twice), so the count itself is O(edges + min(lines, budget))."""
    u, v = _scan_frame(points, spacing_units, angle_deg)
    lines = math.floor(v.max() / spacing_units) - math.ceil(v.min() / spacing_units) + 1
    if lines <= 0:
        return 0
    if lines > MAX_FILL_SPANS:
        return int(lines)
    return fill_span_count(np.column_stack((u, v / spacing_units)))


def _check_span_budget(bound: int, edges: int, function: str) -> None:
    if bound > MAX_FILL_SPANS:
        raise GKSError(300, function, f"the fill would need up to {bound:,} scan-line vectors over {edges} edges; "
                                      f"the budget is {MAX_FILL_SPANS:,}")


def scanline_spans(points, spacing_units: int, angle_deg: int = 0) -> np.ndarray:
    """Interior spans of a polygon along parallel scan lines, by scan-line intersection.

    Scan lines run in direction ``angle_deg`` (0, 90, 45 or -45) and lie on
    multiples of ``spacing_units`` across that direction, measured from the
    screen origin.  The polygon (vertices ``points``, implicitly closed) is
    intersected with every scan line; an edge counts on the half-open interval
    [lower end, upper end) of its cross coordinate, so a vertex on a scan line
    is counted once and horizontal edges never; sorted crossings are paired
    (even-odd rule).  Returns an (S, 2, 2) int64 array of span endpoints
    ``[[x0, y0], [x1, y1]]`` rounded to screen units, in beam order (scan lines
    in ascending order, alternate lines reversed); spans that round to a single
    point are dropped (the boundary covers them).  More than ``MAX_FILL_SPANS`` spans (counted
    first, ``scanline_span_count``) is GKS 300 with nothing built.
    """
    _check_span_budget(scanline_span_count(points, spacing_units, angle_deg), len(points), "FILL AREA")
    c, s = _DIRECTIONS[angle_deg]
    p = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    # Rotate into the scan frame: u along the scan line, v across it.
    u, v = _scan_frame(p, spacing_units, angle_deg)
    u0, v0 = u, v
    u1, v1 = np.roll(u, -1), np.roll(v, -1)
    lo, hi = np.minimum(v0, v1), np.maximum(v0, v1)
    first = np.ceil(v.min() / spacing_units)
    last = np.floor(v.max() / spacing_units)
    if last < first:
        return np.zeros((0, 2, 2), dtype=np.int64)
    lines = np.arange(first, last + 1) * spacing_units                      # (M,)
    spans_u, spans_v = [], []
    block = max(1, _SPAN_BLOCK_CELLS // max(1, p.shape[0]))                  # bound the M x E matrix
    dv = np.where(v1 != v0, v1 - v0, 1.0)
    for b in range(0, lines.size, block):
        ys = lines[b:b + block, None]                                        # (m, 1)
        hit = (lo[None, :] <= ys) & (ys < hi[None, :])                       # (m, E)
        x = u0[None, :] + (ys - v0[None, :]) * ((u1 - u0) / dv)[None, :]
        x = np.where(hit, x, np.inf)
        x.sort(axis=1)
        count = hit.sum(axis=1)
        k = int(count.max()) if count.size else 0
        if k < 2:
            continue
        x = x[:, :k - k % 2]
        left, right = x[:, 0::2], x[:, 1::2]                                 # (m, k/2)
        valid = np.isfinite(right)
        rows = np.broadcast_to(np.arange(b, b + ys.shape[0])[:, None], left.shape)
        spans_u.append(np.stack([left[valid], right[valid]], axis=1))
        spans_v.append(np.stack([lines[rows[valid]], rows[valid].astype(np.float64)], axis=1))
    if not spans_u:
        return np.zeros((0, 2, 2), dtype=np.int64)
    su = np.concatenate(spans_u)                                             # (S, 2) u0, u1
    sv = np.concatenate(spans_v)                                             # (S, 2) v, row
    row = sv[:, 1].astype(np.int64)
    odd = (row % 2) == 1
    su[odd] = su[odd][:, ::-1]                                               # reverse direction on odd lines
    order = np.lexsort((np.where(odd, -su[:, 0], su[:, 0]), row))
    su, vv = su[order], sv[order, 0]
    # Back to screen coordinates.
    ends = np.empty((su.shape[0], 2, 2), dtype=np.float64)
    ends[:, :, 0] = su * c - vv[:, None] * s
    ends[:, :, 1] = su * s + vv[:, None] * c
    ends = np.clip(np.rint(ends), INT16_MIN, INT16_MAX).astype(np.int64)
    keep = np.any(ends[:, 0] != ends[:, 1], axis=1)
    return ends[keep]
