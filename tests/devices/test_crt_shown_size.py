"""The tube's picture at the size it is shown: ``CRT.image(size=(w, h))``.

A window shows a 1024-pixel tube in some 600-900 pixels.  Rather than blur and tone-map
a million pixels and then scale the result, the tube averages its light over the area of
each shown pixel (each spot class's combined channels, before the spot blur), blurs with
the spot's variance in shown pixels (sigma^2 / s^2 for s tube pixels a shown pixel) and
tone-maps what is shown.  What a viewer would see: the picture agrees with the full one
averaged over the same areas (as a smooth scaler averages it) except where the tone curve
bends within one shown pixel -- the curve of the mean light is brighter than the mean of
the curve (Jensen), so the shown picture is never darker on the whole.

Tolerance (levels of 0..255, vectors at the three spot classes' energies, the sizes a
window shows a tube at, 1.18 to 2 tube pixels a shown one):

* mean absolute difference at most 4 levels (P31, P1, P7: under 2.5; P4, white and
  tone-mapped on all three channels, the most),
* 99.9 % of values within 32 levels, none more than 64 (a line's centre a shown pixel
  covers in part, where the curve bends most),
* the mean difference between -0.25 and +3 levels (brighter, as the curve says, never darker).
"""
import numpy as np
import pytest

from devices.crt import TENT_FROM, AreaAverage, CRT, check_shown_size

FRAME_NS = 16_666_667


def box_average(n_in: int, n_out: int) -> np.ndarray:
    """The reference: n_out x n_in exact area weights (shown pixel i covers [i s, (i + 1) s))."""
    s = n_in / n_out
    lo = np.arange(n_out)[:, None] * s
    x = np.arange(n_in)[None, :]
    return np.clip(np.minimum(lo + s, x + 1.0) - np.maximum(lo, x), 0.0, None) / s


def scaled(full: np.ndarray, w: int, h: int) -> np.ndarray:
    """The full picture averaged to w x h, level by level (float64)."""
    ry, rx = box_average(full.shape[0], h), box_average(full.shape[1], w)
    return np.stack([ry @ full[:, :, k].astype(np.float64) @ rx.T for k in range(3)], axis=-1)


def lit_tube(phosphor: str, width: int = 1024, height: int = 1024, vectors: int = 240, seed: int = 5) -> CRT:
    """A tube a frame after drawing ``vectors`` random vectors, a third at each spot class's energy."""
    rng = np.random.default_rng(seed)
    crt = CRT(width, height, phosphor)
    xs, ys, es = [], [], []
    for i in range(vectors):
        x0, x1 = rng.uniform(0, width - 1, 2)
        y0, y1 = rng.uniform(0, height - 1, 2)
        n = int(np.hypot(x1 - x0, y1 - y0)) + 1
        u = np.linspace(0.0, 1.0, n)
        xs.append(x0 + (x1 - x0) * u)
        ys.append(y0 + (y1 - y0) * u)
        es.append(np.full(n, (0.3, 1.0, 3.0)[i % 3]))
    x, y, e = np.concatenate(xs), np.concatenate(ys), np.concatenate(es)
    crt.advance_to(FRAME_NS)
    crt.deposit(x, y, np.linspace(0, FRAME_NS, x.size).astype(np.int64), e)
    crt.advance_to(FRAME_NS + 1_000_000)
    return crt


@pytest.mark.parametrize("phosphor", ["P31", "P1", "P4", "P7"])
def test_the_shown_picture_is_the_full_one_averaged_within_the_stated_tolerance(phosphor):
    crt = lit_tube(phosphor)
    full = crt.image()
    assert full.mean() > 10                      # lit: the comparison means something
    for w in (869, 769, 640, 512):
        shown = crt.image(size=(w, w))
        assert shown.shape == (w, w, 3) and shown.dtype == np.uint8 and shown.flags.c_contiguous
        d = shown.astype(np.float64) - scaled(full, w, w)
        assert np.abs(d).mean() <= 4.0, (w, np.abs(d).mean())
        assert np.quantile(np.abs(d), 0.999) <= 32, w
        assert np.abs(d).max() <= 64, w
        assert -0.25 <= d.mean() <= 3.0, (w, d.mean())


def test_a_tube_of_another_shape_is_shown_at_another_aspect():
    crt = lit_tube("P31", 640, 480, vectors=120)
    full = crt.image()
    for w, h in ((544, 408), (426, 320), (600, 300)):
        d = crt.image(size=(w, h)).astype(np.float64) - scaled(full, w, h)
        assert np.abs(d).mean() <= 4.0 and np.abs(d).max() <= 64, (w, h)


def test_the_tubes_own_size_is_the_full_picture_bit_for_bit():
    for phosphor in ("P31", "P7"):
        crt = lit_tube(phosphor, vectors=30)
        full = crt.image()
        assert np.array_equal(crt.image(size=(1024, 1024)), full)
        out = np.empty_like(full)
        assert crt.image(out, size=(1024, 1024)) is out and np.array_equal(out, full)


def test_light_is_kept_and_a_dim_picture_agrees_closely():
    """Where the tone curve is still straight (a dim picture) averaging first changes nothing
    but rounding: the same mean, and every shown pixel within a few levels."""
    rng = np.random.default_rng(2)
    crt = CRT(1024, 1024, "P31")
    n = 100_000
    crt.advance_to(FRAME_NS)
    crt.deposit(rng.uniform(0, 1023, n), rng.uniform(0, 1023, n), np.sort(rng.integers(0, FRAME_NS, n)),
                np.full(n, 0.05))
    crt.advance_to(FRAME_NS + 1_000_000)
    full = crt.image()
    for w in (869, 512):
        d = crt.image(size=(w, w)).astype(np.float64) - scaled(full, w, w)
        assert abs(d.mean()) < 0.1 and np.abs(d).mean() < 0.6 and np.abs(d).max() <= 12


@pytest.mark.parametrize("w", [869, 512, 341])
def test_a_spot_stays_where_it_was_drawn(w):
    """Averaging before the blur must not move the light: the centre of one spot, in tube
    pixels, is where the full picture has it, within a tenth of a tube pixel (a box as wide as
    a shown pixel would move it by up to half a shown pixel -- at 512 of 1024, half a tube
    pixel; from TENT_FROM tube pixels a shown one the average is a tent, which does not)."""
    s = 1024 / w
    yy, xx = np.mgrid[:1024, :1024] + 0.5
    sy, sx = (np.mgrid[:w, :w] + 0.5) * s
    for x in (500.0, 501.0, 502.0, 503.0):
        crt = CRT(1024, 1024, "P31")
        crt.advance_to(100)
        crt.deposit(np.full(40, x), np.full(40, 301.0), np.full(40, 50), np.full(40, 1.0))   # a dwell
        crt.advance_to(1000)
        full = crt.image()[:, :, 1].astype(np.float64)
        shown = crt.image(size=(w, w))[:, :, 1].astype(np.float64)
        assert shown.sum() > 0
        at_full = ((full * xx).sum() / full.sum(), (full * yy).sum() / full.sum())
        at_shown = ((shown * sx).sum() / shown.sum(), (shown * sy).sum() / shown.sum())
        assert abs(at_shown[0] - at_full[0]) <= 0.1 and abs(at_shown[1] - at_full[1]) <= 0.1, (x, at_shown, at_full)


def test_a_dark_tube_is_black_at_any_size_and_out_is_checked():
    crt = CRT(256, 256, "P4")
    assert not crt.image(size=(100, 80)).any()
    out = np.full((80, 100, 3), 7, np.uint8)
    assert crt.image(out, size=(100, 80)) is out and not out.any()
    with pytest.raises(ValueError, match="80 x 100 x 3"):
        crt.image(np.empty((100, 80, 3), np.uint8), size=(100, 80))


@pytest.mark.parametrize("size", [(0, 10), (10, 0), (257, 100), (100, 300), (10.5, 3), "big", (1, 2, 3), None])
def test_a_size_it_cannot_show_is_refused(size):
    crt = CRT(256, 256, "P31")
    if size is None:
        assert crt.image(size=None).shape == (256, 256, 3)
        return
    with pytest.raises(ValueError):
        crt.image(size=size)
    with pytest.raises(ValueError):
        check_shown_size(size, 256, 256)


def test_a_phosphor_change_or_a_new_size_gets_its_own_buffers():
    crt = lit_tube("P31", 512, 512, vectors=30)
    a = crt.image(size=(300, 300)).copy()
    assert crt.image(size=(200, 150)).shape == (150, 200, 3)
    assert np.array_equal(crt.image(size=(300, 300)), a)          # the same picture again
    crt.set_phosphor("P7")                                         # two layers now, dark
    assert not crt.image(size=(300, 300)).any()


def test_area_average_keeps_the_mean_and_a_flat_field():
    rng = np.random.default_rng(1)
    src = rng.random((480, 640)).astype(np.float32)
    for h, w, tent in ((400, 533, np.inf), (240, 320, np.inf), (240, 320, TENT_FROM), (77, 501, TENT_FROM)):
        area = AreaAverage(480, 640, h, w, tent)
        out = area(src)
        assert out.shape == (h, w)
        if tent == np.inf:
            np.testing.assert_allclose(out, box_average(480, h) @ src.astype(np.float64) @ box_average(640, w).T,
                                       rtol=0, atol=2e-6)
        assert abs(out.mean() - src.mean()) < 0.01
        flat = area(np.full((480, 640), 0.75, np.float32))
        np.testing.assert_allclose(flat, 0.75, rtol=1e-5)


def test_the_blur_folded_into_the_averaging_is_the_spots_blur_after_it():
    """One product per axis does both: the same as averaging and then blurring with the tube's
    binomial passes (light carried beyond the screen's edges lost as those passes lose it)."""
    from devices.crt import _SpotBlur

    rng = np.random.default_rng(4)
    src = rng.random((96, 120)).astype(np.float32)
    for h, w, vx, vy in ((80, 100, 0.72, 0.72), (40, 61, 2.0, 0.3), (95, 17, 3.7, 1.1), (7, 9, 0.72, 2.0)):
        blurred = AreaAverage(96, 120, h, w)(src)
        gain = _SpotBlur(h, w).apply(blurred, vx, vy)
        np.testing.assert_allclose(AreaAverage(96, 120, h, w, blur_x=vx, blur_y=vy)(src), blurred / gain,
                                   rtol=0, atol=2e-6)
