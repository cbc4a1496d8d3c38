"""The gpu board's line kernel and its binning: the raster device's pixels, clipped on the controller.

``SMRenderer.runs`` clips every vector to the frame buffer and cuts what is inside into runs
that one thread of ``firmware/sm/line.asm`` walks with one address register and a 32-bit
fraction.  These tests replay the runs as the kernel walks them and compare with the raster
device's scan conversion (``RasterRenderer``) of the same beam motions -- vectors that leave
the frame buffer on every side, joined vectors, every line style with its phase running on
along joined vectors -- then run the kernel itself on the SMs.
"""
from __future__ import annotations

import numpy as np
import pytest

from devices.framebuffer import FrameBuffer, VideoMemory
from devices.random_scan import KIND_JOINED, KIND_STROKE
from devices.sm.config import SMConfig
from devices.sm.gpu import GPU
from firmware.scan_convert.renderer import RasterRenderer, RenderStats
from firmware.sm.renderer import RUN_PIXELS, SMRenderer, fixed_point

M32 = 0xFFFFFFFF
W, H = 100, 70
KIND_VECTOR = 0


def _boards(width=W, height=H, work_bytes=1 << 16):
    buf = -(-width * height // 128) * 128
    vm = VideoMemory(2 * buf + work_bytes)
    gpu = GPU(SMConfig(), n_sms=2, memory=vm)
    fb = FrameBuffer(vm, width, height, 8, base_addresses=(0, buf))
    sm = SMRenderer(np.zeros(16, dtype=np.uint16), fb, gpu, 2 * buf)
    fb_r = FrameBuffer(VideoMemory(buf), width, height, 8)
    raster = RasterRenderer(np.zeros(16, dtype=np.uint16), fb_r)
    return sm, raster


def _rows(rng, n, lo=-700, hi=1800, styles=True, colours=(1,)):
    """Beam-on motions (columns as the display processor's sink hands them over): random polylines
    of joined vectors, some starting anew, in units that reach well past the face on every side."""
    rows = np.zeros((n, 13))
    pos = rng.integers(lo, hi, 2)
    style = colour = 0
    for k in range(n):
        fresh = k == 0 or rng.random() < 0.25
        if fresh:
            pos = rng.integers(lo, hi, 2)
            style = int(rng.integers(0, 4)) if styles else 0
            colour = int(rng.choice(colours))
        step = rng.integers(-300, 301, 2) if rng.random() < 0.8 else rng.integers(-3, 4, 2)
        end = np.clip(pos + step, lo, hi)
        kind = KIND_VECTOR if fresh else (KIND_STROKE if rng.random() < 0.1 else KIND_JOINED)
        rows[k, 0:4] = (pos[0], pos[1], end[0], end[1])
        rows[k, 6], rows[k, 7], rows[k, 8], rows[k, 10] = kind, 7, style, colour
        pos = end
    return rows


def _walk(runs):
    """The pixels ``line.asm`` writes for ``runs``: (byte address, colour), walked as the kernel does."""
    out = []
    for n, addr, major, minor, slope, frac, pattern, colour in (runs & M32).tolist():
        left = n
        while left > 0:
            if pattern == M32 or (pattern << (left & 31)) & 0x80000000:
                out.append((addr, colour))
            addr = (addr + major) & M32
            frac = (frac + slope) & M32
            if frac < slope:                     # the fraction wrapped: the minor axis moves
                addr = (addr + minor) & M32
            left -= 1
    return out


def _raster_pixels(raster, rows):
    fb = raster.fb
    fb.clear(0)
    raster._draw(rows, RenderStats(), None)
    return fb.pixels(fb.draw_buffer)


@pytest.mark.parametrize("seed", range(12))
def test_the_runs_are_the_raster_devices_pixels_clipped_to_the_frame_buffer(seed):
    rng = np.random.default_rng(seed)
    sm, raster = _boards()
    rows = _rows(rng, 60)
    expected = _raster_pixels(raster, rows)
    sm.fb_base = sm.fb.base_addresses[0]
    runs = sm.runs(rows)
    assert (runs[:, 0] >= 1).all() and (runs[:, 0] <= RUN_PIXELS).all()
    got = np.zeros((H, W), dtype=np.uint8)
    for addr, colour in _walk(runs):
        offset = addr - sm.fb_base
        assert 0 <= offset < W * H                  # clipped on the controller: never outside
        got[offset // W, offset % W] = colour
    assert (got == expected).all()


def test_a_vector_crossing_the_whole_buffer_is_clipped_at_both_ends_and_cut_into_runs():
    sm, raster = _boards()
    rows = np.zeros((2, 13))
    rows[0, 0:4] = (-2000, -900, 3000, 1900)          # shallow, far outside at both ends
    rows[1, 0:4] = (300, -5000, 520, 6000)            # steep
    rows[:, 7], rows[:, 10] = 7, 1
    sm.fb_base = 0
    runs = sm.runs(rows)
    # cut into runs: as many pixels as each vector has inside (the two share the pixel where they cross)
    inside = sum(int((_raster_pixels(raster, rows[k:k + 1]) > 0).sum()) for k in range(2))
    assert len(runs) > 2 and runs[:, 0].sum() == inside
    got = np.zeros(W * H, dtype=np.uint8)
    for addr, colour in _walk(runs):
        got[addr] = colour
    assert (got.reshape(H, W) == _raster_pixels(raster, rows)).all()


def test_vectors_wholly_outside_give_no_runs():
    sm, _ = _boards()
    rows = np.zeros((3, 13))
    rows[0, 0:4] = (-900, 100, -50, 800)
    rows[1, 0:4] = (1100, 1100, 1500, 1400)
    rows[2, 0:4] = (-300, 1200, 1400, 1300)             # passes above the face
    rows[:, 7], rows[:, 10] = 7, 1
    sm.fb_base = 0
    assert sm.runs(rows).shape == (0, 8)


def test_the_fraction_wraps_exactly_where_bresenhams_remainder_does():
    # the run's 32-bit fraction starts at ceil(2^32 r / 2M) and grows by ceil(2^32 m / M): its wraps
    # are the minor axis's steps of floor((2 i m + M - 1) / 2M), for every slope and start, up to
    # RUN_PIXELS steps, small vectors exhaustively and long ones sampled up to 2^24 pixels
    rng = np.random.default_rng(7)
    Ms = np.concatenate([np.arange(1, 48), rng.integers(48, 1 << 24, 300)])
    for M in Ms.tolist():
        m = np.arange(M + 1) if M < 48 else np.concatenate([[0, 1, M - 1, M], rng.integers(0, M, 20)])
        s = np.arange(M + 1) if M < 48 else rng.integers(0, M + 1, 20)
        mm, ss = (a.ravel() for a in np.meshgrid(m, s))
        off0, frac, slope = fixed_point(ss, mm, np.full_like(ss, M))
        assert (off0 == (2 * ss * mm + M - 1) // (2 * M)).all()
        assert (frac < 1 << 32).all() and (slope < 1 << 32).all()
        slope = np.where(mm == M, 1 << 32, slope)    # (the kernel steps a diagonal's minor axis with its major)
        j = np.arange(RUN_PIXELS)
        wraps = (frac[:, None] + j[None, :] * slope[:, None]) >> 32
        exact = (2 * (ss[:, None] + j) * mm[:, None] + M - 1) // (2 * M) - off0[:, None]
        assert (wraps == exact).all(), M


def test_a_vector_thrown_far_off_the_buffer_is_cut_into_short_runs_and_a_huge_one_refused():
    # M = ~2^27 pixels: too long for runs of RUN_PIXELS with 32-bit fractions, so its part inside
    # is runs of 2^31 // M pixels (here 10) -- the closed form's pixels, checked here in Python integers
    sm, _ = _boards()
    rows = np.zeros((1, 13))
    x0, y0, x1, y1 = -(1 << 30), 300, (1 << 30) + 12345, 700
    rows[0, 0:4] = (x0, y0, x1, y1)
    rows[0, 7], rows[0, 10] = 7, 1
    sm.fb_base = 0
    runs = sm.runs(rows)
    assert len(runs) and runs[:, 0].max() == 10
    c0, r0 = (int(v[0]) for v in sm.to_pixels(np.array([x0]), np.array([y0])))
    c1, r1 = (int(v[0]) for v in sm.to_pixels(np.array([x1]), np.array([y1])))
    M, m = c1 - c0, abs(r1 - r0)
    sy = -1 if r1 < r0 else 1
    expected = set()
    for x in range(W):
        i = x - c0
        y = r0 + sy * ((2 * i * m + M - 1) // (2 * M))
        if 0 <= y < H:
            expected.add(y * W + x)
    assert {a for a, _ in _walk(runs)} == expected and len(expected) > 50
    rows[0, 2] = float(1 << 40)
    with pytest.raises(ValueError, match="range"):       # the pass keeps such vectors out (VECTOR_RANGE)
        sm.runs(rows)


@pytest.mark.parametrize("seed", range(3))
def test_the_kernel_on_the_sms_draws_the_raster_devices_pixels(seed):
    rng = np.random.default_rng(100 + seed)
    sm, raster = _boards(160, 120)
    rows = _rows(rng, 90)
    expected = _raster_pixels(raster, rows)
    fb = sm.fb
    fb.clear(0)
    written = sm._draw(rows, RenderStats(), None)
    assert (fb.pixels(fb.draw_buffer) == expected).all()
    assert written == sm.last_launch.counters["bytes_stored"] > 0


def test_more_runs_than_dram_holds_are_drawn_in_several_launches():
    # room for 192 work items after the frame buffers: 80 long vectors are cut into more runs
    # than that, so they are launched 192 at a time, one launch after another -- the same pixels,
    # the line style's phase running on across launches, and a later vector over an earlier one
    rng = np.random.default_rng(5)
    sm, raster = _boards(160, 120, work_bytes=192 * 32)
    rows = _rows(rng, 80, lo=0, hi=1023, styles=True)
    diagonals = np.where(np.arange(80)[:, None] % 2, [0, 0, 1023, 1023], [0, 1023, 1023, 0])
    rows[:, 0:4] = diagonals + rng.integers(-40, 40, (80, 4))
    assert len(sm.runs(rows)) > 192
    expected = _raster_pixels(raster, rows)
    fb = sm.fb
    fb.clear(0)
    launches = sm.launches
    written = sm._draw(rows, RenderStats(), None)
    assert (fb.pixels(fb.draw_buffer) == expected).all()
    assert sm.launches - launches == -(-len(sm.runs(rows)) // 192) >= 2
    assert written == sm.draw_bytes > 0
    many = np.repeat(rows, 4, axis=0)                          # 320 vectors: still drawn, in more launches
    fb.clear(0)
    sm._draw(many, RenderStats(), None)
    assert (fb.pixels(fb.draw_buffer) == _raster_pixels(raster, many)).all()


def test_a_pass_over_the_pixel_budget_draws_the_budget_and_reports_work_limit(monkeypatch):
    """Every pixel on the SMs is simulated cycle by cycle, so a pass draws at most MAX_PASS_PIXELS
    (a host's polyline of thousands of screen-crossing vectors would otherwise take minutes): the
    runs up to the budget are drawn, in drawing order, and the pass's fault says WORK_LIMIT."""
    import firmware.sm.renderer as renderer
    monkeypatch.setattr(renderer, "MAX_PASS_PIXELS", 3000)
    sm, raster = _boards(160, 120)
    rows = np.zeros((60, 13))
    rows[:, 0], rows[:, 2] = 0, 1023                                # 60 separate 160-pixel lines
    rows[:, 1] = rows[:, 3] = 40 + 15 * np.arange(60)
    rows[:, 7], rows[:, 10] = 7, 1
    st = RenderStats()
    fb = sm.fb
    fb.clear(0)
    written = sm._draw(rows, st, None)
    assert st.fault == "WORK_LIMIT" and 0 < written <= 3000
    assert fb.pixels(fb.draw_buffer).astype(bool).sum() == written
    st = RenderStats()
    sm._draw(rows[:10], st, None)                                   # 1,600 pixels: within it
    assert st.fault is None
