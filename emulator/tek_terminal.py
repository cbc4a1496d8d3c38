"""TekTerminal: a Tektronix 4010/4014 terminal in simulated time.

Glues the byte interpreter (``firmware.tek.TekParser``), the storage tube
(``devices.storage_tube.StorageTube``) and the simulated clock:

* bytes arrive at a baud rate (10 bit times per byte: start, 8 data, stop; at
  9600 baud one byte every 10/9600 s) or all at once (``baud=None``: unlimited,
  for tests and benchmarks);
* the terminal's vector generator draws each vector, point and character stroke
  at a finite speed, one after another, so a plot builds up at the speed of the
  real terminal; a byte that completes a command while the generator is still
  busy waits for it;
* ESC FF erases the tube (about half a second, see devices.storage_tube); the
  bytes that arrive meanwhile are deferred (``erase_policy="defer"``: the host
  waited, as real host software did with fill characters or flow control) or
  lost (``"lose"``: the bare 4010, which "had no input buffer, so if you erased the
  screen, incoming characters would be lost", Wikipedia talk, Tektronix 4010);
* GIN: ``set_crosshair(x, y)`` then ``press_key(key)`` returns the report bytes.
  While GIN is on the crosshair is refreshed by the terminal in write-through
  mode (it never stores).

Coordinates given to and reported by this class are 4014 12-bit units
(x 0..4095, y 0..3119 visible, origin bottom-left).  A tube of W x H pixels maps
(x, y) to column x * W / 4096 and row (3119 - y) * H / 3120.

Typical use::

    term = TekTerminal()                       # 1024 x 780 tube, unlimited baud
    term.feed(open("plot.tek", "rb").read())
    term.run_until(term.idle_ns + 10**9)
    term.screenshot("plot.png")
"""

from __future__ import annotations

import math
import os

import numpy as np

from devices.storage_tube import MODE_DEFOCUSED, MODE_STORE, MODE_WRITE_THROUGH, StorageTube
from emulator.png import write_png
from firmware import tek

__all__ = ["TekTerminal", "TekDisplay", "write_png", "play_file", "DASH_PATTERNS_UNITS"]

_NS_PER_S = 1_000_000_000
_NS_PER_US = 1_000

# Primitive kinds on the vector generator's timeline.
_LIT, _MOVE, _POINT, _ERASE = 0, 1, 2, 3

# Dash patterns (on, off, on, off ...) in 12-bit units.  The 4014 offers these
# five line types [4014 manual p. 3-25]; the exact lengths are our choice.
DASH_PATTERNS_UNITS = {
    1: (4, 28),               # dotted
    2: (4, 28, 64, 28),       # dot-dash
    3: (48, 32),              # short dash
    4: (128, 48),             # long dash
}

_Z_MODES = np.array([MODE_STORE, MODE_WRITE_THROUGH, MODE_DEFOCUSED], dtype=np.int64)   # z-axis code -> tube mode
_ZAXIS_TO_TUBE = {tek.ZAXIS_NORMAL: MODE_STORE, tek.ZAXIS_WRITE_THROUGH: MODE_WRITE_THROUGH,
                  tek.ZAXIS_DEFOCUSED: MODE_DEFOCUSED}


def _load_default_font():
    try:
        from devices import chargen  # written by another engineer; optional until merged
    except ImportError:
        return None
    if not hasattr(chargen, "strokes") or not hasattr(chargen, "ADVANCE"):
        return None
    return chargen


class TekTerminal:
    """A Tektronix 4010/4014 terminal with a storage tube, in simulated time.

    width, height: tube pixels (1024 x 780 is one pixel per 10-bit address;
        4096 x 3120 one per 12-bit address).
    baud: line speed in bit/s (10 bits per byte), or None for unlimited.
    font: a stroke font module (``strokes(code) -> (K, 4)`` x0, y0, x1, y1 on a grid,
        ``ADVANCE``, ``CELL_HEIGHT``; y up) or None for no glyphs (characters are
        still placed, recorded in ``characters`` and advance the cursor);
        "auto" uses ``devices.chargen`` when it is available.
    writing_speed_cm_per_ms: vector generator writing speed (assumption, 20 cm/ms:
        a full-width 4014 vector in about 2 ms; no Tektronix figure found).
    settle: beam settling per move, from the Tek 613 storage display unit
        (tekwiki, 613): 14 us + 6 us per cm for the first 2 cm, 3 us per cm beyond.
    point_dwell_ns: beam dwell for one plotted point (assumption 20 us).
    erase_policy: "defer" or "lose" (bytes arriving during an erase).
    parser: "fast" (``firmware.tek.FastTekParser``: runs of graph-mode addresses decoded
        with numpy and handed on as arrays) or "reference" (``TekParser``, byte at a time);
        both give the same commands (tests/firmware/test_tek_fast.py).
    """

    def __init__(
        self,
        *,
        width: int = 1024,
        height: int = 780,
        baud: float | None = None,
        font="auto",
        font_y_up: bool = True,
        tube: StorageTube | None = None,
        writing_speed_cm_per_ms: float = 20.0,
        point_dwell_ns: int = 20 * _NS_PER_US,
        erase_policy: str = "defer",
        gin_terminator: bytes = b"\r",
        crosshair_refresh_hz: float = 50.0,
        record_limit: int = 1_000_000,
        parser: str = "fast",
        **tube_kwargs,
    ):
        if parser not in ("fast", "reference"):
            raise ValueError("parser must be 'fast' (firmware.tek.FastTekParser) or 'reference' (TekParser)")
        if erase_policy not in ("defer", "lose"):
            raise ValueError("erase_policy must be 'defer' or 'lose'")
        if baud is not None and not (baud > 0):
            raise ValueError("baud must be > 0 or None (unlimited)")
        if not writing_speed_cm_per_ms > 0:
            raise ValueError("writing_speed_cm_per_ms must be > 0")
        self.tube = tube if tube is not None else StorageTube(width, height, **tube_kwargs)
        self.width = self.tube.width
        self.height = self.tube.height
        self.baud = baud
        self.byte_ns = None if baud is None else 10.0 * _NS_PER_S / float(baud)
        self._bit_ns_num = None if baud is None else 10 * _NS_PER_S  # byte k at t0 + k*10e9//baud
        self.font = _load_default_font() if font == "auto" else font
        self.font_y_up = bool(font_y_up)
        self.writing_speed_cm_per_ms = float(writing_speed_cm_per_ms)
        self.point_dwell_ns = int(point_dwell_ns)
        self.erase_policy = erase_policy
        self.crosshair_refresh_hz = float(crosshair_refresh_hz)
        self.record_limit = int(record_limit)
        parser_cls = tek.FastTekParser if parser == "fast" else tek.TekParser
        self.parser = parser_cls(gin_terminator=gin_terminator)
        self.gin_terminator = self.parser.gin_terminator
        self._cm_per_unit = self.tube.screen_width_cm / 4096.0

        self.now_ns = 0               # the terminal's clock (last run_until)
        self.line_free_ns = 0         # when the serial line can deliver the next byte
        self.busy_until_ns = 0        # when the vector generator is free
        self.bytes_received = 0
        self.bytes_lost = 0
        self.vector_count = 0
        self.bell_count = 0
        # decoded graph vectors (x0, y0, x1, y1, style, zaxis): see ``vectors``
        self._vectors: list[tuple] = []
        self._vector_chunks: list = []     # recorded but not yet turned into tuples (arrays or lists)
        self._vectors_recorded = 0
        self.points: list[tuple] = []      # decoded points (x, y, zaxis)
        self.characters: list[tuple] = []  # (code, x, y, size)
        self.output = bytearray()          # bytes sent to the host, not yet read
        self.gin_active = False
        self._gin_since_ns = 0
        self.crosshair_x = 2048
        self.crosshair_y = 1560
        self._pending: list[dict] = []
        self._glyph_cache: dict = {}
        self._beam = (0, self.parser.y)   # where the vector generator left the beam

    # ------------------------------------------------------------------ input
    def feed(self, data, now_ns: int | None = None) -> bytes:
        """Bytes from the host, starting to arrive at ``now_ns`` (default: the
        terminal clock, or when the line is free).  Returns the reply bytes the
        terminal generates (also appended to ``output``)."""
        data = bytes(data)
        if not data:
            return b""
        t0 = self.now_ns if now_ns is None else int(now_ns)
        t0 = max(t0, self.line_free_ns)
        n = len(data)
        if self.byte_ns is None:
            arrival = np.full(n, t0, dtype=np.int64)
            self.line_free_ns = t0
        else:
            # byte k is complete (stop bit received) (k + 1) byte times after t0
            # byte k (1-based) has arrived floor(k * 10e9 / baud) ns after t0, as devices.uart
            k = np.arange(1, n + 1, dtype=np.int64)
            if float(self.baud).is_integer():
                arrival = t0 + (k * self._bit_ns_num) // int(self.baud)
            else:
                arrival = t0 + np.floor(k * self.byte_ns).astype(np.int64)
            self.line_free_ns = int(arrival[-1])
        self.bytes_received += n
        replies = bytearray()
        if self.erase_policy == "defer":
            self._interpret(data, arrival, replies)
        else:
            start = 0
            while start < n:
                ff = data.find(b"\x0c", start)
                end = n if ff < 0 else ff + 1
                erase_end = self._interpret(data[start:end], arrival[start:end], replies)
                start = end
                if erase_end is not None and start < n:
                    # bytes that arrive while the tube erases are lost
                    skip = int(np.searchsorted(arrival[start:], erase_end, side="left"))
                    self.bytes_lost += skip
                    start += skip
        self.output += replies
        return bytes(replies)

    @property
    def vectors(self) -> list[tuple]:
        """The decoded graph vectors (x0, y0, x1, y1, style, zaxis) in 12-bit units, in stream
        order, as a list of tuples (the first ``record_limit`` or so; recording stops after the
        feed that reaches it).  Runs of vectors are kept as arrays and turned into tuples only
        here, when the list is read."""
        if self._vector_chunks:
            out = self._vectors
            for c in self._vector_chunks:
                if isinstance(c, list):
                    out += c
                else:
                    x0, y0, x1, y1, style, z = c
                    n = len(x0)
                    out += zip(x0.tolist(), y0.tolist(), x1.tolist(), y1.tolist(), [style] * n, [z] * n)
            self._vector_chunks.clear()
        return self._vectors

    @property
    def backlog_ns(self) -> int:
        """Beam work queued beyond the terminal's clock (what its input buffer holds, in time)."""
        return max(0, self.busy_until_ns - self.now_ns)

    @property
    def pending_primitives(self) -> int:
        """Vectors, points, characters and erases parsed but not yet drawn."""
        return sum(len(b["t1"]) - b["pos"] for b in self._pending)

    def read_output(self) -> bytes:
        """Take the bytes the terminal has sent to the host."""
        out = bytes(self.output)
        self.output.clear()
        return out

    @property
    def idle_ns(self) -> int:
        """When the terminal will have drawn everything received so far."""
        return max(self.busy_until_ns, self.line_free_ns, self.tube.ready_ns)

    # ------------------------------------------------------------------ interpretation
    def _glyph(self, code: int, size: int):
        key = (code, size)
        g = self._glyph_cache.get(key)
        if g is None:
            g = np.zeros((0, 4), dtype=np.float64)
            if self.font is not None:
                try:
                    s = np.asarray(self.font.strokes(code), dtype=np.float64).reshape(-1, 4)
                except Exception:     # a font without this code: nothing drawn
                    s = np.zeros((0, 4))
                hsize = tek.CHAR_SIZES[size][0]
                scale = hsize / float(self.font.ADVANCE)
                g = s * scale
                if not self.font_y_up:
                    top = float(getattr(self.font, "CELL_HEIGHT", 0)) * scale
                    g[:, 1] = top - g[:, 1]
                    g[:, 3] = top - g[:, 3]
            self._glyph_cache[key] = g
        return g

    def _interpret(self, data: bytes, arrival: np.ndarray, replies: bytearray):
        """Parse ``data`` and schedule what it draws.  Returns the end time of the
        last erase in it (or None).

        With the run parser (``FastTekParser``) runs of graph-mode vectors and points
        arrive as arrays and go to the timeline as arrays; everything else goes through
        the per-command path, in stream order."""
        rec = self._vectors_recorded < self.record_limit
        feed_segments = getattr(self.parser, "feed_segments", None)
        if feed_segments is None:
            segs = [(tek.SEG_COMMANDS, self.parser.feed(data), self.parser.offsets)]
        else:
            segs = feed_segments(data)
        parts = []                     # (kind, x0, y0, x1, y1, z, byte index) arrays, in order
        for seg in segs:
            k = seg[0]
            if k == tek.SEG_VECTORS and not (seg[6] and seg[6] in DASH_PATTERNS_UNITS):
                _, x0, y0, x1, y1, offs, style, z = seg
                n = offs.size
                self.vector_count += n
                if rec:
                    self._vector_chunks.append((x0, y0, x1, y1, style, z))
                    self._vectors_recorded += n
                parts.append((np.full(n, _LIT, np.int64), x0, y0, x1, y1, np.full(n, z, np.int64), offs))
                self._beam = (int(x1[-1]), int(y1[-1]))
            elif k == tek.SEG_POINTS:
                _, x, y, offs, z = seg
                n = offs.size
                room = self.record_limit - len(self.points)
                if room > 0:
                    self.points += zip(x[:room].tolist(), y[:room].tolist(), [z] * min(n, room))
                bx, by = self._beam
                kind = np.empty(2 * n, np.int64)
                kind[0::2], kind[1::2] = _MOVE, _POINT
                px = np.repeat(x, 2)
                py = np.repeat(y, 2)
                sx = np.concatenate(([bx], px[:-1]))
                sy = np.concatenate(([by], py[:-1]))
                sx[1::2], sy[1::2] = x, y
                zz = np.zeros(2 * n, np.int64)
                zz[1::2] = z
                parts.append((kind, sx, sy, px, py, zz, np.repeat(offs, 2)))
                self._beam = (int(x[-1]), int(y[-1]))
            else:
                if k == tek.SEG_COMMANDS:
                    cmds, offs = seg[1], seg[2]
                else:                  # dashed vectors: the per-command path cuts the dashes
                    _, x0, y0, x1, y1, o, style, z = seg
                    n = o.size
                    cmds = list(zip([tek.VECTOR] * n, x0.tolist(), y0.tolist(), x1.tolist(), y1.tolist(),
                                    [style] * n, [z] * n))
                    offs = o.tolist()
                part = self._commands(cmds, offs, arrival, replies, rec)
                if part is not None:
                    parts.append(part)
        if not parts:
            return None
        if len(parts) == 1:
            kind, x0, y0, x1, y1, z, idx = parts[0]
        else:
            kind, x0, y0, x1, y1, z, idx = (np.concatenate(c) for c in zip(*parts))
        f = np.float64
        return self._schedule(np.asarray(kind, np.int64), np.asarray(x0, f), np.asarray(y0, f),
                              np.asarray(x1, f), np.asarray(y1, f), np.asarray(z, np.int64),
                              arrival[np.asarray(idx, np.int64)])

    def _commands(self, cmds, offs, arrival, replies, rec):
        """The per-command path: the primitives of ``cmds`` as arrays (or None)."""
        kinds: list[int] = []
        xs0: list[float] = []
        ys0: list[float] = []
        xs1: list[float] = []
        ys1: list[float] = []
        zs: list[int] = []
        arr_idx: list[int] = []
        bx, by = self._beam
        rec_list: list[tuple] = []
        for ci, c in enumerate(cmds):
            op = c[0]
            if op is tek.VECTOR:
                _, x0, y0, x1, y1, style, z = c
                self.vector_count += 1
                if rec:
                    rec_list.append((x0, y0, x1, y1, style, z))
                if style and style in DASH_PATTERNS_UNITS:
                    for sx0, sy0, sx1, sy1 in _dash_segments(x0, y0, x1, y1,
                                                             DASH_PATTERNS_UNITS[style]):
                        if (sx0, sy0) != (bx, by):
                            kinds.append(_MOVE); xs0.append(bx); ys0.append(by)
                            xs1.append(sx0); ys1.append(sy0); zs.append(z); arr_idx.append(offs[ci])
                        kinds.append(_LIT); xs0.append(sx0); ys0.append(sy0); xs1.append(sx1)
                        ys1.append(sy1); zs.append(z); arr_idx.append(offs[ci])
                        bx, by = sx1, sy1
                    if (bx, by) != (x1, y1):
                        kinds.append(_MOVE); xs0.append(bx); ys0.append(by); xs1.append(x1)
                        ys1.append(y1); zs.append(z); arr_idx.append(offs[ci])
                else:
                    kinds.append(_LIT); xs0.append(x0); ys0.append(y0); xs1.append(x1)
                    ys1.append(y1); zs.append(z); arr_idx.append(offs[ci])
                bx, by = x1, y1
            elif op is tek.MOVE:
                kinds.append(_MOVE); xs0.append(bx); ys0.append(by); xs1.append(c[1])
                ys1.append(c[2]); zs.append(0); arr_idx.append(offs[ci])
                bx, by = c[1], c[2]
            elif op is tek.POINT:
                if len(self.points) < self.record_limit:
                    self.points.append((c[1], c[2], c[3]))
                kinds.append(_POINT); xs0.append(c[1]); ys0.append(c[2]); xs1.append(c[1])
                ys1.append(c[2]); zs.append(c[3]); arr_idx.append(offs[ci])
                bx, by = c[1], c[2]
            elif op is tek.CHAR:
                _, code, cx, cy, size, z = c
                if len(self.characters) < self.record_limit:
                    self.characters.append((code, cx, cy, size))
                g = self._glyph(code, size)
                for s in g:
                    sx0, sy0, sx1, sy1 = cx + s[0], cy + s[1], cx + s[2], cy + s[3]
                    kinds.append(_MOVE); xs0.append(bx); ys0.append(by); xs1.append(sx0)
                    ys1.append(sy0); zs.append(z); arr_idx.append(offs[ci])
                    kinds.append(_LIT); xs0.append(sx0); ys0.append(sy0); xs1.append(sx1)
                    ys1.append(sy1); zs.append(z); arr_idx.append(offs[ci])
                    bx, by = sx1, sy1
                # the beam goes on (dark) to the next character position
                bx, by = cx + tek.CHAR_SIZES[size][0], cy
            elif op is tek.ERASE:
                kinds.append(_ERASE); xs0.append(bx); ys0.append(by); xs1.append(0)
                ys1.append(self.parser.home_y()); zs.append(0); arr_idx.append(offs[ci])
                bx, by = 0, self.parser.home_y()
            elif op is tek.BELL:
                self.bell_count += 1
            elif op is tek.REPLY:
                replies += c[1]
            elif op is tek.GIN_ON:
                self.gin_active = True
                self._gin_since_ns = int(arrival[offs[ci]])
            elif op is tek.GIN_OFF:
                self.gin_active = False
            elif op is tek.GIN_REPORT:
                self.gin_active = False
                replies += tek.gin_report(None, self.crosshair_x, self.crosshair_y, self.gin_terminator)
        self._beam = (bx, by)
        if rec_list:
            self._vector_chunks.append(rec_list)
            self._vectors_recorded += len(rec_list)
        if not kinds:
            return None
        return (np.array(kinds, np.int64), np.array(xs0, np.float64), np.array(ys0, np.float64),
                np.array(xs1, np.float64), np.array(ys1, np.float64), np.array(zs, np.int64),
                np.array(arr_idx, np.int64))

    def _schedule(self, kind, x0, y0, x1, y1, z, arrival):
        """Give every primitive its beam times (one generator, in order) and queue it."""
        length_cm = np.hypot(x1 - x0, y1 - y0) * self._cm_per_unit
        # settling (Tek 613): 14 us + 6 us/cm up to 2 cm, 3 us/cm beyond
        settle_ns = (14_000.0 + 6_000.0 * np.minimum(length_cm, 2.0)
                     + 3_000.0 * np.maximum(length_cm - 2.0, 0.0))
        write_ns = length_cm / self.writing_speed_cm_per_ms * 1e6
        dur = np.where(kind == _LIT, 14_000.0 + write_ns, settle_ns)
        dur = np.where(kind == _POINT, float(self.point_dwell_ns), dur)
        dur = np.where(kind == _ERASE, float(self.tube.erase_ns), dur)
        dur = np.rint(dur).astype(np.int64)
        # t_end[i] = max(arrival[i], t_end[i-1]) + dur[i], as a vectorised max-plus scan
        csum = np.cumsum(dur)
        cprev = csum - dur
        start_floor = np.maximum.accumulate(arrival - cprev)
        t_end = csum + np.maximum(start_floor, self.busy_until_ns)
        t_start = t_end - dur
        self.busy_until_ns = int(t_end[-1])
        self._pending.append(dict(kind=kind, x0=x0, y0=y0, x1=x1, y1=y1, z=z,
                                  t0=t_start, t1=t_end, pos=0))
        er = np.flatnonzero(kind == _ERASE)
        if er.size:
            return int(t_end[er[-1]])
        return None

    # ------------------------------------------------------------------ time
    def run_until(self, t_ns: int) -> None:
        """Advance the terminal to ``t_ns``: everything the vector generator has
        finished by then is on the tube."""
        t = int(t_ns)
        if t < self.now_ns:
            raise ValueError(f"run_until({t}) is before the terminal's time {self.now_ns}")
        while self._pending:
            b = self._pending[0]
            t1 = b["t1"]
            stop = int(np.searchsorted(t1, t, side="right"))
            if stop < t1.size and b["kind"][stop] == _ERASE and b["t0"][stop] <= t:
                stop += 1          # an erase takes effect when it starts
            pos = b["pos"]
            if stop > pos:
                self._execute(b, pos, stop)
                b["pos"] = stop
            if stop < t1.size:
                break
            self._pending.pop(0)
        if self.gin_active:
            self._refresh_crosshair(t)
        self.tube.advance_to(max(t, self.tube.time_ns))
        self.now_ns = t

    def _execute(self, b, lo, hi):
        kind = b["kind"][lo:hi]
        er = np.flatnonzero(kind == _ERASE)
        cuts = [lo] + [lo + int(e) for e in er] + [hi]
        for k in range(len(cuts) - 1):
            a, e = cuts[k], cuts[k + 1]
            if k > 0:
                # an erase primitive sits at index a
                self.tube.erase(max(int(b["t0"][a]), self.tube.time_ns))
                a += 1
            if e > a:
                self._write(b, a, e)

    def _write(self, b, a, e):
        kind = b["kind"][a:e]
        sel = np.flatnonzero((kind == _LIT) | (kind == _POINT))
        if not sel.size:
            return
        sel += a
        sx = self.width / 4096.0
        sy = self.height / 3120.0
        x0 = b["x0"].take(sel)
        x0 *= sx
        x1 = b["x1"].take(sel)
        x1 *= sx
        y0 = 3119.0 - b["y0"].take(sel)
        y0 *= sy
        y1 = 3119.0 - b["y1"].take(sel)
        y1 *= sy
        modes = _Z_MODES.take(np.clip(b["z"].take(sel), 0, 2))
        t0, t1 = b["t0"].take(sel), b["t1"].take(sel)
        # in batches of at most WRITE_BATCH_PX pixels of path (the tube rasterises a batch at once)
        length = np.cumsum(np.hypot(x1 - x0, y1 - y0) + 1.0)
        cuts = np.searchsorted(length, np.arange(1, int(length[-1] // WRITE_BATCH_PX) + 1) * WRITE_BATCH_PX)
        lo = 0
        for hi in list(cuts) + [len(x0)]:
            hi = max(int(hi), lo + 1) if lo < len(x0) else lo
            if hi > lo:
                self.tube.write_vectors(x0[lo:hi], y0[lo:hi], x1[lo:hi], y1[lo:hi], t0[lo:hi], t1[lo:hi],
                                        modes[lo:hi])
            lo = hi

    def _refresh_crosshair(self, t: int) -> None:
        """The terminal refreshes the crosshair in write-through mode (never stored)."""
        if self.crosshair_refresh_hz <= 0:
            return
        period = int(_NS_PER_S / self.crosshair_refresh_hz)
        first = max(self._gin_since_ns, t - 8 * period, self.now_ns)
        k0 = -(-first // period)
        k1 = t // period
        if k1 < k0:
            return
        times = np.arange(k0, k1 + 1, dtype=np.int64) * period
        n = times.size
        cx = self.crosshair_x * self.width / 4096.0
        cy = (3119.0 - self.crosshair_y) * self.height / 3120.0
        x0 = np.concatenate([np.zeros(n), np.full(n, cx)])
        x1 = np.concatenate([np.full(n, self.width - 1e-6), np.full(n, cx)])
        y0 = np.concatenate([np.full(n, cy), np.zeros(n)])
        y1 = np.concatenate([np.full(n, cy), np.full(n, self.height - 1e-6)])
        tt = np.concatenate([times, times])
        self.tube.write_vectors(x0, y0, x1, y1, tt, tt + 1_000_000, MODE_WRITE_THROUGH)

    # ------------------------------------------------------------------ GIN
    def set_crosshair(self, x: int, y: int) -> None:
        """Move the crosshair (thumbwheels / mouse) to (x, y) in 12-bit units."""
        self.crosshair_x = max(0, min(4095, int(x)))
        self.crosshair_y = max(0, min(3119, int(y)))

    def press_key(self, key) -> bytes:
        """A key pressed on the keyboard.  In GIN mode the terminal sends the key,
        then Hi-X, Lo-X, Hi-Y, Lo-Y of the crosshair and the terminator, and leaves
        GIN mode; otherwise the key itself goes to the host."""
        k = key if isinstance(key, int) else ord(key)
        k &= 0x7F
        if self.gin_active:
            reply = tek.gin_report(k, self.crosshair_x, self.crosshair_y, self.gin_terminator)
            self.gin_active = False
            self.parser.gin = 0
        else:
            reply = bytes((k,))
        self.output += reply
        return reply

    # ------------------------------------------------------------------ output
    @property
    def screen(self) -> np.ndarray:
        """H x W x 3 uint8: the tube face at the terminal's time."""
        return self.tube.image()

    def screenshot(self, path) -> None:
        write_png(path, self.screen)

    def pump(self, chunk: bytes, now_ns: int) -> bytes:
        """One service step for a live link: take ``chunk`` received at ``now_ns``,
        run to ``now_ns`` and return the bytes to send back to the host."""
        self.feed(chunk, now_ns=now_ns)
        self.run_until(max(now_ns, self.now_ns))
        return self.read_output()


WRITE_BATCH_PX = 1 << 17         # pixels of path handed to the storage tube at once


def _dash_segments(x0, y0, x1, y1, pattern):
    """On-segments of a dashed vector (pattern restarts at each vector's start)."""
    length = math.hypot(x1 - x0, y1 - y0)
    if length == 0:
        return [(x0, y0, x1, y1)]
    period = float(sum(pattern))
    starts = []
    acc = 0.0
    for i in range(0, len(pattern), 2):
        starts.append((acc, acc + pattern[i]))
        acc += pattern[i] + pattern[i + 1]
    n_periods = int(math.ceil(length / period))
    base = np.arange(n_periods, dtype=np.float64)[:, None] * period
    on = np.array(starts, dtype=np.float64)[None, :, :] + base[:, :, None]
    on = on.reshape(-1, 2)
    on = on[on[:, 0] < length]
    on[:, 1] = np.minimum(on[:, 1], length)
    ux, uy = (x1 - x0) / length, (y1 - y0) / length
    return [(x0 + ux * a, y0 + uy * a, x0 + ux * b, y0 + uy * b) for a, b in on]


PLAY_CHUNK_BYTES = 1 << 14          # play reads its file this much at a time
PLAY_BACKLOG_NS = 200_000_000       # ... and lets the beam fall at most this far behind the line


def play_file(path, *, device: str = "dvst", protocol: str = "tek", baud: float | None = None,
              screenshot: str | None = None, width: int = 1024, height: int = 780,
              settle_s: float = 1.0, erase_policy: str = "defer", font="auto", progress=None,
              terminal: "TekTerminal | None" = None) -> TekTerminal:
    """``python -m emulator play FILE --device dvst --protocol tek [--baud N]
    --headless --screenshot out.png``: replay a Tek 4010/4014 byte stream.

    The stream is fed from t = 0 (at ``baud``, or all at once), the terminal runs
    until it has drawn everything plus ``settle_s`` (write-through light and the
    writing beam's glare fade), and the screen is saved if ``screenshot`` is given.

    Bounded: the file is read ``PLAY_CHUNK_BYTES`` at a time, and the next chunk is read
    only when the beam is less than ``PLAY_BACKLOG_NS`` behind the line (a real
    terminal's input buffer), so memory does not grow with the file.  The picture is the
    one of feeding the whole file at once: a byte that arrives while the vector generator
    is still busy waits for it either way.  ``progress(done_bytes, total_bytes, sim_ns)``
    is called after each chunk.  ``terminal``: play into this terminal (a window's).
    """
    if device != "dvst" or protocol != "tek":
        raise ValueError("play_file handles --device dvst --protocol tek only")
    term = terminal or TekTerminal(width=width, height=height, baud=baud, erase_policy=erase_policy, font=font)
    with open(path, "rb") as f:
        total = os.fstat(f.fileno()).st_size
        done = 0
        first = True
        while True:
            chunk = f.read(PLAY_CHUNK_BYTES)
            if not chunk:
                break
            # all at once (no baud): every byte has arrived at t = 0, however late it is read
            term.feed(chunk, now_ns=0 if first or term.byte_ns is None else None)
            first = False
            done += len(chunk)
            # let the beam catch up with the line (never past the last byte's arrival)
            target = min(term.line_free_ns if term.byte_ns is not None else term.busy_until_ns,
                         term.busy_until_ns - PLAY_BACKLOG_NS)
            if target > term.now_ns:
                term.run_until(target)
            if progress is not None:
                progress(done, total, term.now_ns)
    term.run_until(max(term.now_ns, term.idle_ns + int(settle_s * _NS_PER_S)))
    if screenshot:
        term.screenshot(screenshot)
    return term


class TekPlayer:
    """A file played onto a terminal as simulated time passes (the window's runner for
    ``play --window``): ``step(ns)`` reads the next chunks only while the beam is less than
    ``PLAY_BACKLOG_NS`` behind, so a window shows the drawing as it happens, in bounded memory."""

    def __init__(self, path, terminal: TekTerminal):
        self.terminal = terminal
        self._file = open(path, "rb")
        self.total = os.fstat(self._file.fileno()).st_size
        self.done = 0

    def step(self, ns: int) -> None:
        term = self.terminal
        target = term.now_ns + int(ns)
        while self._file is not None and term.backlog_ns < PLAY_BACKLOG_NS:
            chunk = self._file.read(PLAY_CHUNK_BYTES)
            if not chunk:
                self._file.close()
                self._file = None
                break
            term.feed(chunk, now_ns=max(term.now_ns, term.line_free_ns))
            self.done += len(chunk)
        term.run_until(target)


class TekDisplay:
    """A Tektronix terminal as the window shows a workstation: its clock, its tube, its registers,
    the mouse as the GIN crosshair and the keyboard as the terminal's keyboard in GIN mode.

    It has no display file (``display_file`` and ``program_counter`` are None): a 4014
    stores what the line sends and keeps nothing else.
    """

    device = "tek4014"
    display_file = None
    memory = None
    program_counter = None
    phosphor_selectable = False
    phosphor_name = "P1 storage target"
    phosphor_description = ""
    hardware_name = "terminal"
    takes_keys = True                       # in GIN mode the keyboard answers the host
    refresh_period_ns = 16_666_700          # the window's notion of a frame; the tube needs no refresh

    def __init__(self, terminal: TekTerminal):
        self.terminal = terminal
        self.crt = terminal.tube

    @property
    def time_ns(self) -> int:
        return int(self.terminal.now_ns)

    def run_until(self, t_ns: int) -> None:
        if t_ns > self.time_ns:
            self.terminal.run_until(int(t_ns))

    def run(self, ns: int) -> None:
        self.run_until(self.time_ns + int(ns))

    def step(self) -> int:
        """One millisecond of terminal time (a terminal has no instructions to step)."""
        self.run(1_000_000)
        return 0

    @property
    def screen(self) -> np.ndarray:
        return np.ascontiguousarray(self.terminal.screen)

    def image(self, size=None) -> np.ndarray:
        """The face as ``screen``, or shown at ``size=(w, h)`` (``StorageTube.image``)."""
        return self.screen if size is None else np.ascontiguousarray(self.terminal.tube.image(size=size))

    @property
    def beam(self) -> tuple[float, float, bool]:
        p = self.terminal.parser
        return p.x / 4.0, p.y * 1024.0 / 3120.0, False

    def set_phosphor(self, name) -> None:
        raise ValueError("a storage tube's phosphor is part of its storage target")

    def status_lines(self) -> list[str]:
        t, p = self.terminal, self.terminal.parser
        mode = {tek.ALPHA: "alpha", tek.GRAPH: "graph", tek.POINT_PLOT: "point plot",
                tek.SPECIAL_POINT_PLOT: "special point plot", tek.INCREMENTAL: "incremental plot"}.get(p.mode, str(p.mode))
        return [
            f"mode {mode}{'  GIN (keys go to the host)' if t.gin_active else ''}",
            f"cursor x {p.x}  y {p.y} (12-bit)  char size {p.size}",
            f"crosshair x {t.crosshair_x}  y {t.crosshair_y}",
            f"bytes {t.bytes_received:,}  lost {t.bytes_lost:,}  vectors {t.vector_count:,}",
            f"erases {t.tube.erase_count}  {'ERASING' if t.tube.is_erasing() else ''}",
        ]

    # -- the window's mouse and keyboard
    def set_pen(self, x_units: float | None = None, y_units: float | None = None) -> None:
        """The mouse moves the GIN crosshair (screen units of the window -> 12-bit addresses);
        when it leaves the tube (``set_pen(None)``) the crosshair stays where it was."""
        if x_units is None or y_units is None:
            return
        self.terminal.set_crosshair(int(x_units * 4), int(y_units * 3120 / 1024))

    def listing(self, before: int, after: int) -> list:
        """A terminal keeps no display file: nothing to list."""
        return []

    @property
    def gin_active(self) -> bool:
        return bool(self.terminal.gin_active)

    def key(self, char: str) -> bytes:
        """A key typed at the terminal: in GIN mode it ends the crosshair report."""
        return self.terminal.press_key(char)
