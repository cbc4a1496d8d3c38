"""What the beam draws: beam-on motions, beam samples for a phosphor, whole vectors for a sink.

Every executor (one instruction at a time, bulk) records the beam-on motions of the
instructions it executes as rows of a float64 array, one row per vector, dot or
character stroke, in screen units (y up), times in ns:

    column  0..3   x0, y0, x1, y1
            4, 5   t0, t1          (the beam is on from t0 to t1)
            6      kind            KIND_VECTOR, KIND_DOT, KIND_STROKE (character generator),
                                   KIND_JOINED (a vector drawn on from the end of the last one:
                                   no move, dot or text between them)
            7..10  intensity, linestyle, blink, colour  (registers in force)
            11     name register   (0 while a bulk run is cached: set when committed)
            12     address of the instruction drawing it

A processor on a phosphor tube turns them into beam samples (``_sample``: about one per
tube pixel, with energy, blink, colour and the light-pen tag) and deposits them as time
reaches them (``_deposit_until``).  A processor with a ``VectorSink`` hands the finished
rows to the sink instead (``_write_vectors_until``): a storage tube (``StorageTubeWriter``,
whole vectors with their dashes) or a raster's scan converter (``firmware.scan_convert``).

The sample budget (bounded by construction, whatever the display file holds)
---------------------------------------------------------------------------
* The vector generator is clipped at the deflection limits before it is sampled: only
  the samples of a motion that fall within ``CLIP_MARGIN_UNITS`` of the tube face are
  made (the same samples, at the same nanoseconds, as sampling the whole motion and
  dropping those the tube would drop), so one motion makes at most
  ``max_samples_per_motion`` samples (about 1,470 on a 1024 x 1024 tube), however far
  a segment transformation moved it off the tube.
* Samples are made in batches of at most ``SAMPLE_BATCH`` (plus one motion's worth):
  beam-on motions wait as rows (13 float64, 104 bytes each, bounded by display memory
  and ``MAX_TRACE``) until simulated time reaches them, and are sampled and deposited
  one batch at a time; each sample still decays from its own nanosecond.  Small
  batches are sampled at once, exactly as before.
* A replayed frame's samples are made once, at its first replay (rows too, within the
  budget below), and kept as ``BandedSlice``s: time slices of at most ``SAMPLE_BATCH``
  samples whose places on the tube are worked out once (``CRT.pixel_index``) and which
  are handed to the tube ordered by band of screen rows, so that its scatter walks its
  memory in order instead of jumping about it.  The order is stable, so the samples that
  land on one pixel still add up in time order and the picture is the same to the last
  bit; the light pen, which follows the beam from sample to sample, sees them in time order.
* A recorded frame keeps its samples for replay only up to ``REPLAY_SAMPLE_BUDGET``;
  its rows are kept instead (sampled again on each replay, batch by batch), and a frame
  whose cached samples would pass the budget is not kept for replay at all.
"""
from __future__ import annotations

import math
from typing import Protocol

import numpy as np

from devices.random_scan.timing import LINESTYLE_PATTERNS, TUBE_UNITS

KIND_VECTOR, KIND_DOT, KIND_STROKE, KIND_JOINED = 0, 1, 2, 3

SAMPLE_BATCH = 1 << 18              # beam samples made and deposited at once, at most (~9 MB)
REPLAY_SAMPLE_BUDGET = 1 << 20      # samples one recorded frame may keep for replay (~61 MB with their places)
# the vector generator is sampled within this far of the tube face (screen units): the tube
# drops samples off its face, and the light pen (aperture 6 units) sees a little beyond it
CLIP_MARGIN_UNITS = 8.0
SEGMENT_COLUMNS = ("x0", "y0", "x1", "y1", "t0", "t1", "kind", "intensity", "linestyle", "blink", "colour",
                   "name", "address")


BAND_COUNT = 256                    # a replayed frame's samples are ordered by up to this many bands of rows


class _Chunks(list):
    """A batch of sample chunks deposited one after the other (``BeamOutput._next_batch``)."""


class BandedSlice:
    """One time slice (at most ``SAMPLE_BATCH`` samples) of a replayed frame's beam, made once.

    ``samples``: ``(x, y, t, e, blink, colour, tag)`` in time order, times relative to the
    frame; for the tube, ``index`` (``CRT.pixel_index``, None if the tube cannot say or a
    sample is off the screen), ``t`` and ``e`` ordered stably by band of rows, ``pos`` the
    time-order position of each of them, ``span`` their extremes (times relative)."""

    __slots__ = ("samples", "index", "t", "e", "pos", "span", "blinks")

    def __init__(self, samples, crt, key):
        self.samples = samples
        t, e = samples[2], samples[3]
        self.blinks = bool(samples[4].any())
        self.index = self.t = self.e = self.pos = self.span = None
        if not (hasattr(crt, "pixel_index") and not getattr(crt, "colour_planes", None)):
            return
        index, span = crt.pixel_index(samples[0], samples[1], e)
        if len(index) and index.min() < 0:
            return                      # some off the screen: deposited the ordinary way
        order = np.argsort(key, kind="stable")      # a radix sort on bytes
        self.index, self.t, self.e = index[order], t[order], e[order]
        self.pos = order.astype(np.int32)
        self.span = (int(t[0]), int(t[-1])) + span[2:]

    def __len__(self) -> int:
        return len(self.samples[2])


class PendingSlice:
    """A ``BandedSlice`` queued ``dt`` ns on: its samples ``i0 <= position < i1`` (time order)
    are not deposited yet."""

    __slots__ = ("band", "dt", "i0", "i1")

    def __init__(self, band: BandedSlice, dt: int):
        self.band, self.dt, self.i0, self.i1 = band, int(dt), 0, len(band)

    def __len__(self) -> int:
        return self.i1 - self.i0

    def cut(self, t_ns: int) -> int:
        """Time-order position after the last sample at or before ``t_ns`` (within i0..i1)."""
        k = int(np.searchsorted(self.band.samples[2], t_ns - self.dt, side="right"))
        return min(max(k, self.i0), self.i1)

    def time_order(self, i0: int, i1: int) -> tuple:
        """Samples i0..i1 in time order, times absolute."""
        x, y, t, e, blink, colour, tag = (a[i0:i1] for a in self.band.samples)
        return x, y, t + self.dt, e, blink, colour, tag


def band_slices(samples: tuple, crt, size: int = SAMPLE_BATCH) -> list:
    """A frame's samples (time order) as ``BandedSlice``s of ``size``, ordered for the tube
    ``crt`` by band of ``height / BAND_COUNT`` (at least 8) rows; [samples] if they are not in
    time order."""
    t = samples[2]
    if len(t) > 1 and (t[1:] < t[:-1]).any():
        return [samples]
    height = crt.height
    rows_per_band = max(8, -(-height // BAND_COUNT))
    band = np.multiply(samples[1], 1.0 / rows_per_band)       # (only a sort key: rounding is no matter)
    np.clip(band, 0, 255, out=band)
    key = band.astype(np.uint8)
    return [BandedSlice(tuple(a[k0:k0 + size] for a in samples), crt, key[k0:k0 + size])
            for k0 in range(0, len(t), size)]


class VectorSink(Protocol):
    """Takes the beam's finished motions whole (rows as in the module docstring), in time order."""

    def advance_to(self, t_ns: int) -> None:
        """Simulated time has reached ``t_ns`` (rows handed over end at or before it)."""

    def vectors(self, rows: np.ndarray) -> None:
        """Beam-on motions the beam has finished, in the order it drew them."""


class StorageTubeWriter:
    """The ``VectorSink`` of a storage tube (a tube with ``write_vectors``): whole vectors, split into
    their line-style dashes, in tube pixels; SET_INTENSITY 0..2 draws below the storage threshold
    (write-through), 3..7 stores."""

    def __init__(self, tube):
        self.tube = tube
        self.sx = tube.width / TUBE_UNITS
        self.sy = tube.height / TUBE_UNITS

    def advance_to(self, t_ns: int) -> None:
        self.tube.advance_to(t_ns)

    def vectors(self, rows: np.ndarray) -> None:
        v = dash_pieces(rows)
        sx, sy = self.sx, self.sy
        modes = np.where(v[:, 7] <= 2, "write_through", "store")
        for mode in ("store", "write_through"):
            sel = modes == mode
            if sel.any():
                w = v[sel]
                self.tube.write_vectors(w[:, 0] * sx, (TUBE_UNITS - 1 - w[:, 1]) * sy,
                                        w[:, 2] * sx, (TUBE_UNITS - 1 - w[:, 3]) * sy,
                                        w[:, 4].astype(np.int64), w[:, 5].astype(np.int64), mode=mode)


class BeamOutput:
    """The processor's beam output: buffered motions -> samples for the tube, or rows for a sink.

    Attributes (set by the processor): ``crt``, ``sink`` (None: a phosphor tube), ``vector_sink``,
    ``_sx``/``_sy`` (tube pixels per screen unit), the buffers ``_segbuf`` / ``_segchunks`` /
    ``_pending`` / ``_pending_vectors`` / ``_trace_chunks``.

    ``_pending`` is the beam not yet deposited, in time order: sample chunks (7-tuples of
    arrays) and rows not yet sampled (2-D float64 arrays, columns as in the module
    docstring); ``_pending_samples`` counts the samples in it.
    """

    SAMPLE_BATCH = SAMPLE_BATCH
    REPLAY_SAMPLE_BUDGET = REPLAY_SAMPLE_BUDGET

    def _append_pending(self, s) -> None:
        if s[0].size:
            self._pending.append(s)
            self._pending_samples += len(s[0])

    @property
    def max_samples_per_motion(self) -> int:
        """The most samples one beam motion makes (the clip box's diagonal, in tube pixels, and two)."""
        side = TUBE_UNITS + 2 * CLIP_MARGIN_UNITS
        return int(math.ceil(math.hypot(side * self._sx, side * self._sy))) + 4

    @property
    def pending_samples(self) -> int:
        """Beam samples made and not yet deposited (at most ``SAMPLE_BATCH`` + one motion's)."""
        return self._pending_samples

    def _flush_segments(self, relative_to):
        """Turn buffered beam-on motions into samples (or queue them as rows), for the CRT.

        Returns the whole frame's beam (sample chunks and rows) relative to ``relative_to``
        (for the trace) when asked, else None.
        """
        rows = self._take_segments()
        chunks = self._trace_chunks
        if rows is not None and self.vector_sink:
            old = self._pending_vectors
            self._pending_vectors = rows if old is None or not len(old) else np.vstack((old, rows))
            return None
        if rows is not None:
            n = int(self._sample_counts(rows)[0].sum())
            if self._pending_samples + n <= self.SAMPLE_BATCH:
                s = self._sample(rows)
                self._append_pending(s)
                if self._trace is not None:
                    chunks.append(s)
            else:
                self._pending.append(rows)
                if self._trace is not None:
                    chunks.append(rows)
        if relative_to is None:
            return None
        if self._trace is None:
            chunks.clear()
            return None
        out = []
        for c in chunks:
            if isinstance(c, tuple):
                x, y, t, e, b, col, g = c
                out.append((x, y, t - relative_to, e, b, col, g))
            else:
                r = c.copy()
                r[:, 4:6] -= relative_to
                out.append(r)
        chunks.clear()
        return out

    def _take_segments(self):
        """All buffered beam-on motions as one float64 array (columns as in ``_sample``), or None."""
        chunks = self._segchunks
        if self._segbuf:
            chunks.append(np.asarray(self._segbuf, dtype=np.float64))
            self._segbuf.clear()
        if not chunks:
            return None
        rows = chunks[0] if len(chunks) == 1 else np.vstack(chunks)
        chunks.clear()
        self._segrows = 0
        return rows

    def _push_segments(self, rows: np.ndarray) -> None:
        """Buffer beam-on motions of a bulk run (after those of instructions executed before it)."""
        if self._segbuf:
            self._segchunks.append(np.asarray(self._segbuf, dtype=np.float64))
            self._segrows += len(self._segbuf)
            self._segbuf.clear()
        self._segchunks.append(rows)
        self._segrows += len(rows)


    def _write_vectors_until(self, t_ns: int) -> None:
        """Vector sinks: hand over every vector the beam has finished by ``t_ns``."""
        segs = self._pending_vectors
        self.sink.advance_to(t_ns)
        if segs is None or not len(segs):
            return
        done = segs[:, 5] <= t_ns
        if done.any():
            self.sink.vectors(segs[done] if not done.all() else segs)
            self._pending_vectors = segs[~done]

    def _next_batch(self, t_ns: int):
        """The next batch of samples up to ``t_ns`` (at most ``SAMPLE_BATCH``, or one motion's more),
        taken from the head of ``_pending``; rows reached are sampled on the way.  None: no more."""
        parts = []
        room = self.SAMPLE_BATCH
        pending = self._pending
        while pending and room > 0:
            chunk = pending[0]
            if isinstance(chunk, PendingSlice):
                # a replayed frame's slice: the part time has reached, as a batch of its own
                if parts:
                    break
                k = chunk.cut(t_ns)
                if k == chunk.i0:
                    break
                batch = (chunk, chunk.i0, k)
                self._pending_samples -= k - chunk.i0
                if k == chunk.i1:
                    pending.pop(0)
                else:
                    chunk.i0 = k
                return batch
            if not isinstance(chunk, tuple):
                # rows waiting: sample those time has reached, a batch's worth at a time
                if chunk[0, 4] > t_ns:
                    break
                reached = int(np.searchsorted(chunk[:, 4], t_ns, side="right"))
                counts = np.cumsum(self._sample_counts(chunk[:reached])[0])
                k = max(1, int(np.searchsorted(counts, room, side="right")))
                s = self._sample(chunk[:k])
                if k == len(chunk):
                    pending.pop(0)
                else:
                    pending[0] = chunk[k:]
                if s[0].size:
                    pending.insert(0, s)
                    self._pending_samples += len(s[0])
                continue
            n = int(np.searchsorted(chunk[2], t_ns, side="right"))
            if n > room:
                if parts:
                    break
                n = room
            if n == len(chunk[2]):
                parts.append(chunk)
                pending.pop(0)
                room -= n
                continue
            if n:
                parts.append(tuple(a[:n] for a in chunk))
                pending[0] = tuple(a[n:] for a in chunk)
            break
        if not parts:
            return None
        n = sum(len(p[2]) for p in parts)
        self._pending_samples -= n
        if len(parts) == 1:
            return parts[0]
        if self.light_pen is None:
            # the chunks one after the other: the tube's deposit is the same however a batch is
            # split (the light pen, which follows the beam across chunks, gets them joined)
            return _Chunks(parts)
        return tuple(np.concatenate(a) for a in zip(*parts))

    def _deposit_until(self, t_ns: int) -> None:
        if self.vector_sink:
            return self._write_vectors_until(t_ns)
        self.crt.advance_to(t_ns)
        # the samples up to t_ns, in batches of at most SAMPLE_BATCH (one batch, the same arrays
        # however they were chunked, whenever they fit)
        while True:
            batch = self._next_batch(t_ns)
            if batch is None:
                return
            if isinstance(batch, _Chunks):
                for chunk in batch:
                    self._deposit_samples(chunk)
            elif len(batch) == 3:
                self._deposit_slice(*batch)
            else:
                self._deposit_samples(batch)

    def _deposit_samples(self, samples) -> None:
        """Hand samples ``(x, y, t, e, blink, colour, tag)`` (time order) to the pen and the tube."""
        x, y, t, e, blink, colour, tag = samples
        if not len(t):
            return
        energy = e
        if blink.any():
            p = self.timing.blink_period_ns
            off = blink & ((t % p) >= p // 2)
            energy = np.where(off, np.float32(0), energy)
        if self.light_pen is not None:
            self._sense_pen(x, y, t, energy, tag)
        if getattr(self.crt, "colour_planes", None):
            self.crt.deposit(x, y, t, energy, colour=colour)
        else:
            self.crt.deposit(x, y, t, energy)

    def _deposit_slice(self, chunk: "PendingSlice", i0: int, i1: int) -> None:
        """Deposit samples i0..i1 (time order) of a replayed frame's slice: in band order, with
        their places on the tube known, unless something needs them in time order."""
        band = chunk.band
        colour_planes = getattr(self.crt, "colour_planes", None)
        if band.index is None or band.blinks or colour_planes or self.light_pen is not None:
            s = chunk.time_order(i0, i1)
            x, y, t, e, blink, colour, tag = s
            energy = e
            if band.blinks:
                p = self.timing.blink_period_ns
                off = blink & ((t % p) >= p // 2)
                energy = np.where(off, np.float32(0), energy)
            if self.light_pen is not None:
                self._sense_pen(x, y, t, energy, tag)       # the pen follows the beam in time order
            if band.index is None or band.blinks or colour_planes:
                if colour_planes:
                    self.crt.deposit(x, y, t, energy, colour=colour)
                else:
                    self.crt.deposit(x, y, t, energy)
                return
        dt = chunk.dt
        if i0 == 0 and i1 == len(band):
            index, t, e, span = band.index, band.t, band.e, band.span
        else:
            sel = band.pos >= i0 if i0 else None
            below = band.pos < i1
            sel = below if sel is None else (sel & below)
            index, t, e = band.index[sel], band.t[sel], band.e[sel]
            times = band.samples[2]
            span = self.crt.index_span(index, e, int(times[i0]), int(times[i1 - 1]))
        span = (span[0] + dt, span[1] + dt) + span[2:]
        self.crt.deposit_indexed(index, t, e, span, t_offset=dt)

    def _sample_counts(self, segs: np.ndarray):
        """Per motion: the samples it makes inside the clip box, the index of its first, and its
        whole count ``n`` (about one per pixel of its length, however much of it is on the tube)."""
        x0, y0, x1, y1 = segs[:, 0], segs[:, 1], segs[:, 2], segs[:, 3]
        sx, sy = self._sx, self._sy
        dx, dy = x1 - x0, y1 - y0
        n = np.maximum(1, np.ceil(np.hypot(dx * sx, dy * sy)).astype(np.int64))
        n[segs[:, 6] == KIND_DOT] = 1
        # Liang-Barsky: the part f in [lo, hi] of the motion inside the clip box
        m = CLIP_MARGIN_UNITS
        lo = np.zeros(len(segs))
        hi = np.ones(len(segs))
        with np.errstate(divide="ignore", invalid="ignore"):
            for p0, d in ((x0, dx), (y0, dy)):
                a = (-m - p0) / d
                b = (TUBE_UNITS - 1 + m - p0) / d
                still = d == 0
                outside = still & ((p0 < -m) | (p0 > TUBE_UNITS - 1 + m))
                lo = np.where(still, lo, np.maximum(lo, np.minimum(a, b)))
                hi = np.where(still, hi, np.minimum(hi, np.maximum(a, b)))
                hi = np.where(outside, -1.0, hi)
        # sample k sits at f = (k + 0.5) / n: the indices within [lo, hi], a sample wider each side
        k0 = np.maximum(0, np.floor(lo * n - 0.5).astype(np.int64) - 1)
        k1 = np.minimum(n, np.ceil(np.minimum(hi, 1.0) * n - 0.5).astype(np.int64) + 2)
        count = np.where(hi >= lo, np.maximum(0, k1 - k0), 0)
        return count, k0, n

    def _sample(self, segs: np.ndarray):
        """Beam samples (about one per pixel) along beam-on motions, vectorised over all of them.

        ``segs``: beam-on motions, one row each (columns in the module docstring).
        Each sample carries a tag ``name << 16 | address`` (int32): what the light-pen
        circuit latches when the pen sees that sample.  Energy of a sample is beam power
        (relative: (level + 1) / 8, so 1.0 at intensity 7) times the time the beam
        spends on it, in units of the time it spends on one pixel at the slew rate.
        Only the samples near the tube face are made (``_sample_counts``).
        """
        x0, y0, x1, y1, t0, t1, kind, inten, style, blink, colour, name, addr = segs.T
        sx, sy = self._sx, self._sy
        dx, dy = x1 - x0, y1 - y0
        cnt, k0, n = self._sample_counts(segs)
        total = int(cnt.sum())
        idx = np.repeat(np.arange(len(segs)), cnt)
        first = np.cumsum(cnt) - cnt
        f = np.arange(total) - first[idx] + k0[idx] + 0.5
        f /= n[idx]
        styled = (style != 0) & (kind != KIND_DOT) & (kind != KIND_STROKE)    # GKS: text is never dashed
        if styled.any():
            # line styles: keep the samples in the pattern's on-intervals (distance along the vector)
            length_units = np.hypot(dx, dy)
            keep = np.ones(total, dtype=bool)
            for code, pattern in LINESTYLE_PATTERNS.items():
                if pattern is None:
                    continue
                sel = (style == code) & styled
                if not sel.any():
                    continue
                sel = np.flatnonzero(sel[idx])
                period, ons = pattern
                phase = (length_units[idx[sel]] * f[sel]) % period
                on = np.zeros(phase.shape, dtype=bool)
                for lo, hi in ons:
                    on |= (phase >= lo) & (phase < hi)
                keep[sel[~on]] = False
            idx, f = idx[keep], f[keep]
        px = dx[idx]
        px *= f
        px += x0[idx]
        px *= sx
        py = dy[idx]
        py *= f
        py += y0[idx]
        np.subtract(TUBE_UNITS - 1, py, out=py)
        py *= sy
        dur = t1 - t0
        # whole nanoseconds from the motion's start: the same samples whenever the motion happens
        tf = dur[idx]
        tf *= f
        ts = tf.astype(np.int64)
        ts += t0.astype(np.int64)[idx]
        power = (inten + 1.0) / 8.0
        # energy 1.0 per pixel for a full-intensity vector drawn at the slew rate
        # (the CRT's exposure reference); a dwelling beam deposits more
        ns_per_px = self.timing.cycle_ns / (self.timing.slew_units_per_cycle * max(sx, sy))
        energy = (power * dur / n / ns_per_px).astype(np.float32)[idx]
        blink_s = blink.astype(bool)[idx]
        colour_s = colour.astype(np.int16)[idx]
        tag_s = ((name.astype(np.uint32) << np.uint32(16)) | addr.astype(np.uint32))[idx]
        if len(ts) > 1 and (ts[1:] < ts[:-1]).any():
            order = np.argsort(ts, kind="stable")
            return (px[order], py[order], ts[order], energy[order], blink_s[order], colour_s[order],
                    tag_s[order])
        return px, py, ts, energy, blink_s, colour_s, tag_s


def dash_pieces(segs: np.ndarray) -> np.ndarray:
    """Split styled vectors (column 8: line style) into their lit dashes, timed along the vector."""
    style = segs[:, 8].astype(np.int64)
    styled = (style != 0) & (segs[:, 6] != KIND_DOT) & (segs[:, 6] != KIND_STROKE)   # text strokes stay solid
    if not styled.any():
        return segs
    out = [segs[~styled]]
    for code, pattern in LINESTYLE_PATTERNS.items():
        sel = styled & (style == code)
        if pattern is None or not sel.any():
            continue
        v = segs[sel]
        period, ons = pattern
        length = np.hypot(v[:, 2] - v[:, 0], v[:, 3] - v[:, 1])
        periods = np.maximum(1, np.ceil(length / period).astype(np.int64))
        for lo, hi in ons:
            idx = np.repeat(np.arange(len(v)), periods)
            k = np.arange(periods.sum()) - np.repeat(np.cumsum(periods) - periods, periods)
            a = k * period + lo
            b = np.minimum(k * period + hi, length[idx])
            keep = b > a
            idx, a, b = idx[keep], a[keep], b[keep]
            f0 = a / np.maximum(length[idx], 1e-9)
            f1 = b / np.maximum(length[idx], 1e-9)
            w = v[idx].copy()
            dx, dy, dt = v[idx, 2] - v[idx, 0], v[idx, 3] - v[idx, 1], v[idx, 5] - v[idx, 4]
            w[:, 0], w[:, 1] = v[idx, 0] + dx * f0, v[idx, 1] + dy * f0
            w[:, 2], w[:, 3] = v[idx, 0] + dx * f1, v[idx, 1] + dy * f1
            w[:, 4], w[:, 5] = np.floor(v[idx, 4] + dt * f0), np.floor(v[idx, 4] + dt * f1)
            out.append(w)
    return np.vstack(out)
