"""The direct-view bistable storage tube (devices/storage_tube.py).

A trace written with enough charge stores and stays lit, held by the flood guns,
with no refresh; a trace below the storage threshold (write-through, too fast,
defocused) glows and fades like P1; erase flashes the whole face and clears it,
and nothing can be written while it runs.
"""
import math

import numpy as np
import pytest

from devices.storage_tube import (MODE_DEFOCUSED, MODE_STORE, MODE_WRITE_THROUGH,
                                  StorageTube)

MS = 1_000_000


def tube(**kw):
    # 256 x 195 pixels on a 38.6 cm face: 0.151 cm per pixel, 1-pixel stored line
    return StorageTube(256, 195, **kw)


def test_stored_vector_stays_without_refresh():
    """A horizontal vector drawn at 20 cm/ms (below the 40 cm/ms limit) stores,
    and an hour later it is still lit at the stored level over a faint glow."""
    t = tube()
    px = t.px_per_cm
    length_px = 100.0
    dur = int(length_px / px / 20.0 * MS)            # 20 cm/ms
    stored = t.write_vectors(10.0, 50.5, 110.0, 50.5, 0, dur)
    assert stored.tolist() == [True]
    t.advance_to(3600 * 1000 * MS)
    mask = t.stored_mask()
    assert mask[50, 10:111].all() and mask.sum() == 101   # columns 10..110 (end points lit), row 50
    lum = t.luminance()
    assert lum[50, 50] == pytest.approx(t.stored_level)
    assert lum[10, 10] == pytest.approx(t.background_level)
    img = t.image()
    assert img[50, 50, 1] > img[10, 10, 1] > 0            # stored brighter than the glow
    assert img[50, 50, 1] > img[50, 50, 0]                # green phosphor


def test_write_through_fades_like_p1():
    """Write-through light is not stored; it falls to 10 % in the P1 decay time
    and is gone after a second."""
    t = tube()
    t.write_vectors(10.0, 20.5, 60.0, 20.5, 0, 1 * MS, "write_through")
    assert not t.stored_mask().any()
    l0 = t.luminance()[20, 30] - t.background_level
    assert l0 > 0.3
    t.advance_to(1 * MS + t.p1_decay_to_10pct_ns)
    l1 = t.luminance()[20, 30] - t.background_level
    assert l1 / l0 == pytest.approx(0.1, rel=1e-3)
    t.advance_to(1000 * MS)
    assert t.transient_pixels == 0
    assert (t.image() == t.image()[0, 0]).all()           # uniform background again


def test_too_fast_vector_does_not_store():
    """Charge per unit length falls with speed: at 80 cm/ms (twice the limit)
    the trace is visible but not stored."""
    t = tube()
    cm = 10.0
    dur = int(cm / 80.0 * MS)
    stored = t.write_vectors(0.0, 100.5, cm * t.px_per_cm, 100.5, 0, dur)
    assert stored.tolist() == [False]
    assert not t.stored_mask().any()
    assert t.luminance()[100, 20] > t.background_level + 0.3


def test_defocused_spot_is_wider_and_stores_only_when_slow():
    """Defocused mode spreads the charge over a 3x wider spot: at 20 cm/ms it
    falls below threshold (not stored, wide glow); at 10 cm/ms it stores, wide."""
    t = StorageTube(1024, 780)                 # 0.0377 cm/px: focused line 1 px, defocused 3 px
    cm = 5.0
    x1 = cm * t.px_per_cm
    fast = t.write_vectors(0.0, 100.5, x1, 100.5, 0, int(cm / 20.0 * MS), "defocused")
    assert fast.tolist() == [False]
    col = t.luminance()[95:106, 50] - t.background_level
    assert (col > 0.05).sum() == 3
    slow = t.write_vectors(0.0, 300.5, x1, 300.5, 1 * MS, 1 * MS + int(cm / 10.0 * MS), MODE_DEFOCUSED)
    assert slow.tolist() == [True]
    assert t.stored_mask()[295:306, 50].sum() == 3
    focused = t.write_vectors(0.0, 500.5, x1, 500.5, 2 * MS, 2 * MS + int(cm / 10.0 * MS))
    assert focused.tolist() == [True]
    assert t.stored_mask()[495:506, 50].sum() == 1


def test_erase_flashes_then_clears_and_loses_writes():
    """ESC FF on a 4014: the whole face flashes, then goes dark over erase_ns
    (0.5 s); vectors written meanwhile are lost; afterwards the tube writes again."""
    t = tube()
    t.write_vectors([10.0, 10.0], [10.5, 60.5], [200.0, 200.0], [10.5, 60.5], [0, 2 * MS], [MS, 3 * MS])
    assert t.stored_mask().sum() == 2 * 191            # columns 10..200 on two rows
    ready = t.erase(10 * MS)
    assert ready == 10 * MS + t.erase_ns == 510 * MS
    assert not t.stored_mask().any()                     # no selective erase: all gone
    t.advance_to(100 * MS)                               # writing-beam glare has faded
    assert t.is_erasing()
    assert np.allclose(t.luminance(), t.flash_level)     # the green flash
    stored = t.write_vectors(10.0, 100.5, 200.0, 100.5, 300 * MS, 301 * MS)
    assert stored.tolist() == [False] and t.samples_lost > 0
    t.advance_to(400 * MS)
    mid = t.luminance()[0, 0]
    assert t.background_level < mid < t.flash_level      # fading towards dark
    t.advance_to(ready)
    assert not t.is_erasing()
    assert np.allclose(t.luminance(), t.background_level)
    assert not t.stored_mask().any()
    stored = t.write_vectors(10.0, 100.5, 200.0, 100.5, ready, ready + MS)
    assert stored.tolist() == [True]


def test_batch_equals_one_at_a_time():
    """write_vectors is vectorised: one call with N vectors stores exactly what
    N calls with one vector each store."""
    rng = np.random.default_rng(5)
    n = 40
    x0, y0 = rng.uniform(0, 256, n), rng.uniform(0, 195, n)
    x1, y1 = rng.uniform(0, 256, n), rng.uniform(0, 195, n)
    ts = np.arange(n, dtype=np.int64) * 20 * MS
    te = ts + 10 * MS
    a, b = tube(), tube()
    a.write_vectors(x0, y0, x1, y1, ts, te)
    for i in range(n):
        b.write_vectors(x0[i], y0[i], x1[i], y1[i], ts[i], te[i])
    assert (a.stored_mask() == b.stored_mask()).all()
    assert a.stored_mask().sum() > 500


def test_patched_image_equals_fresh_image():
    """image(out) patches the caller's buffer; it must equal a fresh image at every step."""
    t = StorageTube(128, 97)
    out = np.empty((97, 128, 3), np.uint8)
    rng = np.random.default_rng(1)
    now = 0
    for step in range(30):
        now += 7 * MS
        t.advance_to(now)
        if step % 3 == 0:
            t.write_vectors(rng.uniform(0, 128, 3), rng.uniform(0, 97, 3), rng.uniform(0, 128, 3),
                            rng.uniform(0, 97, 3), now, now + MS, rng.integers(0, 3, 3))
        if step == 20:
            t.erase(t.time_ns)
        t.image(out)
        assert (out == t.image()).all(), step


def test_a_still_picture_at_the_shown_size_is_the_picture_worked_out_afresh():
    """The face shown smaller than the tube (``image(size=...)``) is averaged again only when
    something changed: a still stored picture is kept; a new trace, fading light, an erase, or
    other levels all show at once.  At every step it equals the picture of a fresh tube in the
    same state (whose first shown picture cannot come from a kept one)."""
    def fresh_shown(t):
        t._shown_cache = None
        return t.image(size=(64, 48))

    t = StorageTube(128, 97)
    rng = np.random.default_rng(2)
    now = 0
    computed = 0
    real_luminance = t.luminance

    def counting_luminance():
        nonlocal computed
        computed += 1
        return real_luminance()
    t.luminance = counting_luminance
    for step in range(40):
        now += 30 * MS                                # a fading trace is gone after ~81 ms
        t.advance_to(now)
        if step % 10 == 0:
            t.write_vectors(rng.uniform(0, 128, 2), rng.uniform(0, 97, 2), rng.uniform(0, 128, 2),
                            rng.uniform(0, 97, 2), now, now + MS, MODE_STORE)
        if step == 25:
            t.erase(t.time_ns)
        if step == 33:
            t.stored_level *= 0.8
        shown = t.image(size=(64, 48))
        before = computed
        assert (shown == fresh_shown(t)).all(), step
        assert computed == before + 1
    # of the 40 shown pictures, those while a trace faded (4 from each of the writes at steps 0,
    # 10 and 20) or the face was erased (from step 25 to the end) were averaged again: 12 + 15;
    # the still ones were not
    assert computed - 40 == 27
    t.advance_to(now + 2000 * MS)
    first = t.image(size=(64, 48))
    before = computed
    assert (t.image(size=(64, 48)) == first).all() and computed == before


def test_bad_input_is_rejected_without_changing_state():
    t = tube()
    t.write_vectors(0.0, 0.5, 100.0, 0.5, 0, MS)
    before = t.stored_mask()
    with pytest.raises(ValueError):
        t.write_vectors(0.0, 5.5, 10.0, 5.5, 10, 5)          # ends before it starts
    with pytest.raises(ValueError):
        t.write_vectors(0.0, 5.5, 10.0, 5.5, 0, 5, "bright")  # no such beam mode
    with pytest.raises(ValueError):
        t.write_vectors(math.nan, 5.5, 10.0, 5.5, 0, 5)
    with pytest.raises(ValueError):
        t.advance_to(-1)
    with pytest.raises(ValueError):
        StorageTube(0, 10)
    assert (t.stored_mask() == before).all()
    assert MODE_STORE == 0 and MODE_WRITE_THROUGH == 1 and MODE_DEFOCUSED == 2


def test_the_tube_takes_p1_from_the_one_phosphor_table():
    """P1 falls to 10 % in 27 ms (Tektronix "CRT Data", 1966), the figure devices.phosphor holds;
    the tube's one exponential and the table's two-term P1 fit agree at that point to 1 %."""
    from devices.phosphor import get_phosphor
    from devices.storage_tube import P1_DECAY_TO_10PCT_NS

    p1 = get_phosphor("P1")
    assert P1_DECAY_TO_10PCT_NS == 27 * MS == round(dict(p1.published_decay_s)[0.1] * 1e9)
    t = tube()
    assert t.p1_decay_to_10pct_ns == 27 * MS
    assert p1.time_to_fraction_s(0.1) * 1e9 == pytest.approx(t.p1_decay_to_10pct_ns, rel=0.01)


def test_fading_light_is_grouped_by_pixel_exactly_as_a_sort_would():
    """The tube groups many samples of a few pixels without sorting them all (a plotted curve
    lights the same pixels again and again): the same pixels and the same grouping as np.unique."""
    t = tube()
    rng = np.random.default_rng(4)
    idx = rng.integers(0, 256 * 195, 50_000)
    idx[::3] = idx[0]                            # one pixel hit very often
    u, inv = t._group_pixels(idx)
    u_ref, inv_ref = np.unique(idx, return_inverse=True)
    assert np.array_equal(u, u_ref) and np.array_equal(inv, inv_ref)


def test_a_curve_of_tiny_vectors_stores_the_same_as_its_vectors_one_by_one():
    """Vectors shorter than a sample step (a plotted curve: gnuplot's are a tenth of a pixel) are
    written by their two ends at once; the stored picture is that of writing them separately."""
    rng = np.random.default_rng(6)
    n = 400
    x0 = 20 + np.cumsum(rng.uniform(0, 0.3, n))
    y0 = 100 + 40 * np.sin(x0 / 9)
    x1, y1 = x0 + 0.2, y0 + 0.1
    ts = 10**9 + np.arange(n, dtype=np.int64) * 40_000
    a, b = tube(), tube()
    a.write_vectors(x0, y0, x1, y1, ts, ts + 30_000, "store")
    for k in range(0, n, 7):
        b.write_vectors(x0[k:k + 7], y0[k:k + 7], x1[k:k + 7], y1[k:k + 7], ts[k:k + 7], ts[k:k + 7] + 30_000,
                        "store")
    assert np.array_equal(a.stored_mask(), b.stored_mask()) and a.stored_mask().sum() > 50
    assert a.vectors_stored == b.vectors_stored == n
    assert np.array_equal(a.image(), b.image())


def test_erasing_a_blank_tube_costs_nothing_and_a_written_one_goes_dark():
    t = tube()
    t.erase(0)                                    # nothing stored: nothing to clear
    t.write_vectors(10, 10, 200, 10, 600_000_000, 610_000_000, "store")      # 2.9 cm/ms: stores
    assert t.stored_mask().any()
    end = t.erase(700_000_000)
    t.advance_to(end + 1)
    assert not t.stored_mask().any()
    img = t.image()
    assert (img == img[0, 0]).all() and img[0, 0].tolist() == t._bg_rgb.tolist()
