"""The scan converter's span budget (issue 11, item 2).

One 4 KB FILL AREA -- a 510-vertex comb whose teeth reach the ends of the 16-bit range -- used to
build about 16 million spans before anything refused it.  The fill's spans are now counted from
the edges' row ranges (clipped to the frame buffer) before any is built: within the budget the
intersection matrix is built in bounded blocks, beyond it the fill is GKS 300 with nothing built.
Over the line the same comb is clipped to the tube in the firmware before its spans are found.
"""
import time
import tracemalloc

import numpy as np
import pytest

from devices.framebuffer import FrameBuffer, VideoMemory
from firmware import protocol as P
from firmware import scan_convert as sc
from firmware.gks_errors import GKSError
from firmware.scan_convert import primitives
from tests.served import served_workstation

INT16 = (-32768, 32767)


def comb(n=510, lo=INT16[0], hi=INT16[1]):
    """The hostile comb: ``n`` vertices, ``n/2`` teeth running the whole 16-bit range in y, spaced
    across it in x (a square wave: every scan line crosses all ``n/2`` vertical edges)."""
    xs = np.repeat(np.linspace(lo, hi, n // 2), 2)
    ys = np.tile([lo, hi, hi, lo], n // 4 + 1)[:xs.size]
    return np.c_[xs, ys]


def fb_of(w, h, bpp=8):
    n = FrameBuffer.bytes_needed(w, h, bpp)
    return FrameBuffer(VideoMemory(n), w, h, bpp, (0,))


def measured(fn):
    """(result or the GKSError raised, seconds, peak traced MB)."""
    tracemalloc.start()
    t = time.perf_counter()
    try:
        out = fn()
    except GKSError as e:
        out = e
    dt = time.perf_counter() - t
    peak = tracemalloc.get_traced_memory()[1] / 2**20
    tracemalloc.stop()
    return out, dt, peak


def test_the_spans_of_a_fill_are_counted_before_any_is_built():
    square = np.array([[2, 2], [20, 2], [20, 12], [2, 12]], dtype=float)
    assert sc.fill_span_count(square) == len(sc.even_odd_spans(square)[0]) == 10
    assert sc.fill_span_count(square, height=5) == 3                         # rows clipped first
    ring = [np.array([[0, 0], [30, 0], [30, 30], [0, 30]], float), np.array([[10, 10], [20, 10], [20, 20], [10, 20]], float)]
    assert sc.fill_span_count(ring) == len(sc.even_odd_spans(ring)[0]) == 30 + 10  # two spans where the hole is


def test_the_comb_without_a_frame_buffer_is_refused_at_once_with_nothing_built():
    err, dt, peak_mb = measured(lambda: sc.even_odd_spans(comb()))
    assert isinstance(err, GKSError) and err.number == 300, err
    assert "spans" in str(err) and f"{primitives.MAX_FILL_SPANS:,}" in str(err)
    assert sc.fill_span_count(comb()) > 8_000_000                            # what it used to build
    assert dt < 1.0 and peak_mb < 20, (dt, peak_mb)


def test_the_comb_on_a_frame_buffer_fills_in_bounded_time_and_memory():
    fb = fb_of(512, 512)
    written, dt, peak_mb = measured(lambda: sc.fill_area(fb, comb(), colour=3))
    assert 0 < written == np.count_nonzero(fb.pixels() == 3)                  # the teeth on the frame buffer
    assert dt < 5.0 and peak_mb < 150, (dt, peak_mb)
    # the same comb over the frame buffer itself: 255 teeth in 711 columns, about half ink
    written, dt, peak_mb = measured(lambda: sc.fill_area(fb, comb(lo=-100, hi=611), colour=5))
    assert 0.35 * 512 * 512 < written < 0.65 * 512 * 512
    assert dt < 5.0 and peak_mb < 150, (dt, peak_mb)


def test_blocking_the_intersection_matrix_changes_no_span(monkeypatch):
    rng = np.random.default_rng(4)
    poly = rng.random((300, 2)) * 200 - 20
    whole = sc.even_odd_spans(poly, 150)
    monkeypatch.setattr(primitives, "_SPAN_BLOCK_CELLS", 1000)               # blocks of three rows
    blocked = sc.even_odd_spans(poly, 150)
    assert all(np.array_equal(a, b) for a, b in zip(whole, blocked)) and whole[0].size > 1000


def test_a_hollow_outline_beyond_its_pixel_budget_is_refused():
    err, dt, peak_mb = measured(lambda: sc.fill_area(fb_of(64, 64), comb(), interior="HOLLOW"))
    assert isinstance(err, GKSError) and err.number == 300 and "outline" in str(err)
    assert dt < 1.0 and peak_mb < 20


@pytest.mark.parametrize("device", ["random-scan", "raster"])
def test_the_comb_over_the_line_costs_little_and_changes_nothing_else(device):
    """A hand-made client (no host clipping) sends the comb as one FILL AREA in NDC reaching the
    16-bit ends of screen space: the firmware clips it to the tube first (four teeth are on it);
    the reply comes quickly and the segment already stored is intact."""
    g, machine, server = served_workstation(device)
    g.create_segment(1)
    g.polyline([0.1, 0.9], [0.1, 0.9])
    g.close_segment()
    g.update_workstation(1)
    g.set_fill_area_interior_style(1)                                        # SOLID
    g.create_segment(2)
    ws = g._ws[1]
    t0 = time.perf_counter()
    tracemalloc.start()
    ws.send(P.encode_points_command(P.FunctionId.FILL_AREA, comb() / 1024.0), P.FunctionId.FILL_AREA)
    ws.flush()
    peak_mb = tracemalloc.get_traced_memory()[1] / 2**20
    tracemalloc.stop()
    dt = time.perf_counter() - t0
    g.close_segment()
    g.update_workstation(1)
    assert list(g._errors) == [] and g.inquire_segment_names() == [1, 2]   # the tube's few teeth, stored
    assert dt < 10.0 and peak_mb < 200, (dt, peak_mb)
    # the worst a 4 KB frame can hold: the comb inside the tube, 255 teeth on every scan line
    g.create_segment(3)
    t0 = time.perf_counter()
    tracemalloc.start()
    ws.send(P.encode_points_command(P.FunctionId.FILL_AREA, comb(lo=0, hi=1023) / 1024.0), P.FunctionId.FILL_AREA)
    ws.flush()
    peak_mb = tracemalloc.get_traced_memory()[1] / 2**20
    tracemalloc.stop()
    dt = time.perf_counter() - t0
    refused = g.take_errors()
    assert [e.number for e in refused] == [301] and "do not fit" in str(refused[0])   # too big to store
    assert dt < 10.0 and peak_mb < 200, (dt, peak_mb)
    g.close_segment()
    assert {1, 2} <= set(machine.display_file.names())                      # and nothing else lost
    g.deactivate_workstation(1)
    g.close_workstation(1)
