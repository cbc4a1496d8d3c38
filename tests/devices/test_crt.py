"""The cathode-ray tube.

The beam deposits energy at exact simulated times; every phosphor component
decays from the instant its energy arrived. ``luminance`` is the light the
screen emits now; ``image`` is what a viewer's eye (integrating over about
1/50 s) sees, tone-mapped to 8 bits.
"""
import numpy as np
import pytest

from devices.crt import CRT, gaussian_blur
from devices.phosphor import PHOSPHORS

MS = 1_000_000
US = 1_000


def one_sample(crt, x, y, t_ns, energy=1.0):
    crt.deposit(np.array([x], float), np.array([y], float), np.array([t_ns], np.int64),
                np.array([energy], np.float32))


def sharp_crt(phosphor="P31", size=32):
    """A small tube with a point-sharp spot, so one pixel holds one sample's light."""
    return CRT(size, size, phosphor, spot_sigma_px=(0.0, 0.0, 0.0))


def test_a_new_tube_is_dark_at_time_zero():
    crt = CRT(16, 8)
    assert crt.time_ns == 0
    assert crt.luminance().shape == (8, 16) and crt.luminance().dtype == np.float32
    assert not crt.luminance().any()
    img = crt.image()
    assert img.shape == (8, 16, 3) and img.dtype == np.uint8 and not img.any()


@pytest.mark.parametrize("name", ["P1", "P31", "P39", "P4"])
def test_single_layer_phosphor_is_at_half_brightness_one_half_life_after_a_hit(name):
    crt = sharp_crt(name)
    one_sample(crt, 5.5, 7.5, 0)
    at_hit = crt.luminance()[7, 5]
    assert at_hit == pytest.approx(1.0, rel=1e-6)    # energy 1 -> r(0) = 1 for these tables
    crt.advance_to(round(PHOSPHORS[name].half_life_s * 1e9))
    assert crt.luminance()[7, 5] == pytest.approx(0.5 * at_hit, rel=0.01)


def test_p7_blue_flash_is_gone_after_1ms_while_the_yellow_green_afterglow_remains():
    crt = sharp_crt("P7")
    one_sample(crt, 3, 3, 0)
    perceived = crt.perceived()
    crt.advance_to(1 * MS)
    lum = crt.luminance()[3, 3]
    blue, afterglow = PHOSPHORS["P7"].layers
    assert lum == pytest.approx(afterglow.response(np.array([1e-3]))[0], rel=1e-4)
    assert blue.response(np.array([1e-3]))[0] < 1e-12
    img = crt.image()[3, 3]
    assert img[0] > 0 and img[1] > img[2]            # the eye sees yellow-green, not blue
    crt.advance_to(5_000 * MS)
    assert crt.luminance()[3, 3] > 0                 # still glowing after 5 s


def test_decay_is_exact_however_advance_to_is_split():
    one_step, many_steps = sharp_crt("P7"), sharp_crt("P7")
    for crt in (one_step, many_steps):
        one_sample(crt, 4, 4, 0)
    one_step.advance_to(250 * MS)
    for t in np.cumsum([1, 7 * US, 3 * MS, 17 * MS, 100 * MS, 10 * MS]):
        many_steps.advance_to(int(t))
    many_steps.advance_to(250 * MS)
    assert many_steps.luminance()[4, 4] == pytest.approx(one_step.luminance()[4, 4], rel=1e-5)
    np.testing.assert_allclose(many_steps.perceived(), one_step.perceived(), rtol=1e-4, atol=1e-12)
    expected = PHOSPHORS["P7"].response(np.array([0.25]))[0]
    assert one_step.luminance()[4, 4] == pytest.approx(expected, rel=1e-4)


def test_a_sample_decays_from_its_own_time_not_from_the_batch_time():
    crt = sharp_crt("P31")
    crt.advance_to(2 * MS)
    crt.deposit(np.array([1.0, 2.0]), np.array([1.0, 1.0]),
                np.array([2 * MS - 500 * US, 2 * MS], np.int64), np.ones(2, np.float32))
    lum = crt.luminance()
    r = PHOSPHORS["P31"].response(np.array([500e-6, 0.0]))
    assert lum[1, 1] == pytest.approx(r[0], rel=1e-4)
    assert lum[1, 2] == pytest.approx(r[1], rel=1e-6)


def test_samples_outside_the_screen_are_dropped_without_error():
    crt = sharp_crt(size=8)
    crt.deposit(np.array([-0.5, 8.0, 3.0, 100.0, np.nan, 2.0]),
                np.array([1.0, 1.0, -1.0, 2.0, 2.0, 2.0]),
                np.zeros(6, np.int64), np.ones(6, np.float32))
    lum = crt.luminance()
    assert np.count_nonzero(lum) == 1 and lum[2, 2] == pytest.approx(1.0)
    crt.deposit(np.array([-5.0]), np.array([-5.0]), np.zeros(1, np.int64), np.ones(1, np.float32))
    assert np.count_nonzero(crt.luminance()) == 1


def test_a_brighter_sample_has_a_wider_spot():
    crt = CRT(64, 64, "P31", spot_sigma_px=(0.6, 1.0, 2.0), spot_energy_edges=(0.5, 2.0))
    one_sample(crt, 16, 32, 0, energy=1.0)           # normal spot
    one_sample(crt, 48, 32, 0, energy=4.0)           # bright beam: wide spot
    lum = crt.luminance()
    normal = lum[32, 10:23] / lum[32, 16]
    bright = lum[32, 42:55] / lum[32, 48]
    assert bright[3] > normal[3] and bright[9] > normal[9]     # 3 px off centre
    width = lambda row: np.count_nonzero(row > 0.1)
    assert width(bright) > width(normal)
    # the blur keeps the beam's energy on the screen
    assert lum[:, :32].sum() == pytest.approx(1.0, rel=1e-4)
    assert lum[:, 32:].sum() == pytest.approx(4.0, rel=1e-4)


def test_gaussian_blur_spreads_a_point_symmetrically_and_keeps_its_energy():
    img = np.zeros((21, 21), np.float32)
    img[10, 10] = 1.0
    out = gaussian_blur(img, 1.5)
    assert out.sum() == pytest.approx(1.0, rel=1e-5)
    np.testing.assert_allclose(out, out.T, atol=1e-7)
    np.testing.assert_allclose(out, out[::-1, ::-1], atol=1e-7)
    assert out[10, 10] == out.max()


def test_the_beam_is_brighter_where_it_dwells():
    crt = CRT(64, 64, "P31")
    fast = np.linspace(0, 63, 64)
    slow = np.linspace(0, 63, 640)                   # ten samples per pixel: a slow sweep
    crt.deposit(fast, np.full(64, 10.0), np.zeros(64, np.int64), np.ones(64, np.float32))
    crt.deposit(slow, np.full(640, 40.0), np.zeros(640, np.int64), np.ones(640, np.float32))
    lum = crt.luminance()
    assert lum[40, 5:60].mean() == pytest.approx(10 * lum[10, 5:60].mean(), rel=0.02)


def line_brightness_over_a_refresh(phosphor, refresh_hz, frames):
    """Perceived brightness at a line's centre, sampled 8 times per frame in the last second."""
    crt = CRT(64, 64, phosphor)
    period = round(1e9 / refresh_hz)
    xs = np.arange(64) + 0.5
    seen = []
    for frame in range(frames):
        start = frame * period
        crt.advance_to(start + 64 * 20)
        crt.deposit(xs, np.full(64, 32.5), start + np.arange(64, dtype=np.int64) * 20,
                    np.ones(64, np.float32))
        if frame >= frames - refresh_hz:
            for k in range(8):
                crt.advance_to(start + 64 * 20 + k * period // 8)
                seen.append(int(crt.image()[32, 32, 1]))
    return np.array(seen)


def test_a_line_refreshed_at_60hz_looks_near_full_brightness():
    seen = line_brightness_over_a_refresh("P31", 60, 120)
    assert 215 <= seen.mean() <= 245


def test_30hz_refresh_of_a_fast_phosphor_flickers_and_a_long_one_does_not():
    fast_30 = line_brightness_over_a_refresh("P31", 30, 60)
    fast_60 = line_brightness_over_a_refresh("P31", 60, 120)
    slow_30 = line_brightness_over_a_refresh("P39", 30, 60)
    swing = lambda s: s.max() - s.min()
    assert swing(fast_30) > 60                        # a visible brightness swing each frame
    assert swing(fast_30) > 2 * swing(fast_60)
    assert swing(slow_30) < swing(fast_30) / 3
    assert fast_30.mean() < fast_60.mean()


def test_a_fast_phosphor_emits_only_at_the_end_of_the_beam_path_but_the_eye_sees_the_line():
    crt = CRT(64, 64, "P31", spot_sigma_px=(0.0, 0.0, 0.0))
    xs = np.arange(64) + 0.5                         # a 6.4 ms sweep, 100 us per pixel
    crt.advance_to(6_400 * US)
    crt.deposit(xs, np.full(64, 20.0), np.arange(64, dtype=np.int64) * 100 * US,
                np.ones(64, np.float32))
    lum = crt.luminance()[20]
    assert lum[63] > 20 * lum[10]                    # a comet: bright only at the head
    img = crt.image()[20, :, 1]
    assert img[10] > 0.3 * img[63]                   # the viewer still sees the whole line


def test_two_identical_runs_give_identical_images():
    def run():
        crt = CRT(48, 48, "P7")
        rng = np.random.default_rng(7)
        for batch in range(5):
            crt.advance_to((batch + 1) * MS)
            n = 500
            crt.deposit(rng.uniform(-2, 50, n), rng.uniform(-2, 50, n),
                        rng.integers(batch * MS, (batch + 1) * MS + 1, n),
                        rng.uniform(0, 3, n).astype(np.float32))
        crt.advance_to(9 * MS)
        return crt.image(), crt.luminance()
    (a, la), (b, lb) = run(), run()
    assert np.array_equal(a, b) and np.array_equal(la, lb)
    assert a.any()


def test_advance_to_refuses_to_go_backwards():
    crt = CRT(8, 8)
    crt.advance_to(5 * MS)
    with pytest.raises(ValueError, match="back in time"):
        crt.advance_to(5 * MS - 1)
    assert crt.time_ns == 5 * MS
    crt.advance_to(5 * MS)                           # standing still is allowed


def test_a_sample_from_the_future_is_refused_and_changes_nothing():
    crt = sharp_crt(size=8)
    with pytest.raises(ValueError, match="later than time_ns"):
        one_sample(crt, 1, 1, 10)
    assert not crt.luminance().any()
    with pytest.raises(ValueError):
        crt.deposit(np.zeros(2), np.zeros(3), np.zeros(2, np.int64), np.ones(2, np.float32))
    with pytest.raises(ValueError):
        one_sample(crt, 1, 1, 0, energy=-1.0)
    with pytest.raises(ValueError):
        crt.deposit(np.zeros(1), np.zeros(1), np.zeros(1), np.ones(1, np.float32))   # float times
    assert not crt.luminance().any()


def test_clear_darkens_the_screen_and_set_phosphor_changes_the_tube():
    crt = sharp_crt("P31", size=8)
    one_sample(crt, 2, 2, 0)
    crt.advance_to(1 * MS)
    crt.clear()
    assert not crt.luminance().any() and crt.time_ns == 1 * MS
    crt.set_phosphor("P7")
    assert crt.phosphor.name == "P7"
    one_sample(crt, 2, 2, crt.time_ns)
    assert crt.luminance()[2, 2] == pytest.approx(1.0, rel=1e-4)
    with pytest.raises(ValueError, match="unknown phosphor"):
        crt.set_phosphor("P999")
    assert crt.phosphor.name == "P7" and crt.luminance()[2, 2] > 0


def test_long_runs_stay_exact_through_internal_rescaling():
    """Buffers are rescaled lazily; after many e-foldings the light is still the exact curve."""
    crt = sharp_crt("P39")
    one_sample(crt, 1, 1, 0)
    for k in range(1, 200):
        crt.advance_to(k * 10 * MS)
    expected = PHOSPHORS["P39"].response(np.array([1.99]))[0]
    assert crt.luminance()[1, 1] == pytest.approx(expected, rel=1e-3)


def test_the_picture_follows_the_tone_curve_within_one_level():
    """image() is 255 * (1 - exp(-2.5 * v)) of the eye's value v times each layer's colour."""
    from devices.crt import TONE_GAIN
    for name in ("P31", "P4", "P7"):
        crt = CRT(64, 48, name)
        rng = np.random.default_rng(3)
        crt.advance_to(4 * MS)
        crt.deposit(rng.uniform(0, 64, 3000), rng.uniform(0, 48, 3000),
                    rng.integers(0, 4 * MS + 1, 3000), rng.uniform(0, 3, 3000).astype(np.float32))
        crt.advance_to(5 * MS)
        v = crt.perceived() * crt._exposure_scale
        rgb = sum(v[li][:, :, None] * np.asarray(layer.rgb)
                  for li, layer in enumerate(crt.phosphor.layers))
        expected = np.clip(255.0 * (1.0 - np.exp(-TONE_GAIN * rgb)) + 0.5, 0, 255).astype(int)
        img = crt.image()
        assert np.abs(img.astype(int) - expected).max() <= 1, name
        assert img.max() > 200 and (img == 0).any()
        out = np.full((48, 64, 3), 7, np.uint8)
        assert crt.image(out=out) is out and np.array_equal(out, img)
    with pytest.raises(ValueError):
        crt.image(out=np.zeros((64, 48, 3), np.uint8))


def test_a_picture_larger_than_a_read_out_strip_is_blurred_seamlessly(monkeypatch):
    """The read-out works in strips of rows; the spot crosses strip edges as if there were none,
    and the three spot classes, blurred together, are each close to their sampled Gaussian."""
    import devices.crt as crt_module
    from devices.crt import gaussian_kernel
    sigmas = (0.6, 1.0, 1.7)
    rng = np.random.default_rng(5)
    n = 20000
    x, y = rng.uniform(0, 256, n), rng.uniform(0, 320, n)
    e = rng.choice(np.float32([0.25, 1.0, 3.0]), n)        # all three spot classes

    def picture():
        crt = CRT(256, 320, "P31", spot_sigma_px=sigmas)
        crt.deposit(x, y, np.zeros(n, np.int64), e)
        return crt.luminance(), crt.image()

    in_strips = picture()                                  # 320 rows: several strips
    monkeypatch.setattr(crt_module, "STRIP_PIXELS", 1 << 30)
    whole = picture()
    assert np.array_equal(in_strips[0], whole[0]) and np.array_equal(in_strips[1], whole[1])
    truth = np.zeros((320, 256))
    for k, (lo, hi) in enumerate(((0, 0.5), (0.5, 2.0), (2.0, 9.0))):
        one = CRT(256, 320, "P31", spot_sigma_px=(0.0, 0.0, 0.0))
        pick = (e >= lo) & (e < hi)
        one.deposit(x[pick], y[pick], np.zeros(pick.sum(), np.int64), e[pick])
        taps = gaussian_kernel(sigmas[k]).astype(float)
        rows = np.apply_along_axis(np.convolve, 1, one.luminance(), taps, mode="same")
        truth += np.apply_along_axis(np.convolve, 0, rows, taps, mode="same")
    lum = in_strips[0]
    inner = (slice(8, -8), slice(8, -8))
    assert lum[inner].sum() == pytest.approx(truth[inner].sum(), rel=1e-4)
    assert np.abs(lum - truth)[8:-8, 8:-8].max() < 0.04 * truth.max()


def test_the_spot_blur_has_the_variance_of_the_sampled_gaussian():
    from devices.crt import gaussian_kernel, spot_kernel
    for sigma in (0.3, 0.6, 1.0, 1.7, 2.5):
        k, g = spot_kernel(sigma).astype(float), gaussian_kernel(sigma).astype(float)
        var = lambda taps: float((taps * (np.arange(len(taps)) - len(taps) // 2) ** 2).sum())
        assert k.sum() == pytest.approx(1.0) and var(k) == pytest.approx(var(g), rel=1e-4)
        assert np.array_equal(k, k[::-1])


def test_long_gone_light_is_exactly_black_and_the_tube_forgets_its_spot_classes():
    """Light far below anything float32 can hold is flushed to zero, not kept as denormals."""
    crt = CRT(32, 32, "P31")
    crt.advance_to(50 * MS)
    # a sweep 50 ms long: the fast component of its first samples is e^-360 down, flushed
    t = np.linspace(0, 50 * MS, 500).astype(np.int64)
    crt.deposit(np.linspace(0, 31, 500), np.full(500, 16.0), t, np.ones(500, np.float32))
    layer = PHOSPHORS["P31"].layers[0]
    sharp = CRT(32, 32, "P31", spot_sigma_px=(0, 0, 0))
    sharp.advance_to(50 * MS)
    sharp.deposit(np.linspace(0, 31, 500), np.full(500, 16.0), t, np.ones(500, np.float32))
    row = sharp.luminance()[16]
    ages = (50 * MS - t) * 1e-9
    expected = np.bincount(np.linspace(0, 31, 500).astype(int), layer.response(ages), minlength=32)
    np.testing.assert_allclose(row, expected, rtol=1e-4)
    crt.advance_to(5_000 * MS)
    assert not crt.luminance().any() and not crt.image().any()
    assert all(crt._bank_empty) and not crt._class_used.any()


def _random_samples(rng, n, now, size=128):
    x = rng.uniform(-6, size + 6, n)            # a few off the screen, as the vector generator's margin
    y = rng.uniform(-6, size + 6, n)
    t = now - np.sort(rng.integers(0, 3_000_000, n))[::-1]
    e = rng.choice([0.3, 0.875, 1.0, 2.5], n).astype(np.float32)
    return x, y, t, e


def test_how_a_batch_is_split_changes_nothing_to_the_last_bit():
    """Each sample's weight depends on its own time and energy and on time_ns alone: one call,
    three calls (one of them all of one energy, one all of one instant) or the samples reordered
    with each pixel's samples still in time order leave the very same stored light."""
    rng = np.random.default_rng(11)
    now = 5_000_000
    x, y, t, e = _random_samples(rng, 20_000, now)
    e[5000:9000] = 0.875                        # a part of one energy
    t[9000:12000] = t[9000]                     # a part of one instant
    one, three, reordered = (CRT(128, 128, "P31") for _ in range(3))
    for c in (one, three, reordered):
        c.advance_to(now)
    one.deposit(x, y, t, e)
    for a, b in ((0, 5000), (5000, 9000), (9000, 20_000)):
        three.deposit(x[a:b], y[a:b], t[a:b], e[a:b])
    order = np.argsort(np.clip(y, 0, 127).astype(int) // 8, kind="stable")   # by band of rows
    reordered.deposit(x[order], y[order], t[order], e[order])
    for c in (three, reordered):
        c.advance_to(now + 1_000_000)
    one.advance_to(now + 1_000_000)
    for c in (three, reordered):
        np.testing.assert_array_equal(c.luminance(), one.luminance())
        np.testing.assert_array_equal(c.image(), one.image())


def test_samples_placed_once_deposit_exactly_as_the_samples_themselves():
    """``pixel_index`` works out where each sample lands (-1 off the screen); ``deposit_indexed``
    of the on-screen ones, with their times offset, is ``deposit`` of them all, to the last bit."""
    rng = np.random.default_rng(12)
    now = 7_000_000
    x, y, t, e = _random_samples(rng, 30_000, now)
    x[:3] = (-0.5, np.nan, 128.0)
    crt_a, crt_b = CRT(128, 128, "P31"), CRT(128, 128, "P31")
    index, _ = crt_a.pixel_index(x, y, e)
    off = (x < 0) | (x >= 128) | (y < 0) | (y >= 128) | np.isnan(x)
    assert np.array_equal(index < 0, off) and index[:3].tolist() == [-1, -1, -1]
    on = ~off
    span = crt_b.index_span(index[on], e[on], int(t[on].min()), int(t[on].max()))
    offset = 1_000_000
    for c in (crt_a, crt_b):
        c.advance_to(now)
    crt_a.deposit(x, y, t, e)
    crt_b.deposit_indexed(index[on], t[on] - offset, e[on], span, t_offset=offset)
    assert np.array_equal(crt_a._class_used, crt_b._class_used)
    for c in (crt_a, crt_b):
        c.advance_to(now + 500_000)
    np.testing.assert_array_equal(crt_a.luminance(), crt_b.luminance())
    with pytest.raises(ValueError):             # the span says when the samples are: not after time_ns
        crt_b.deposit_indexed(index[on], t[on], e[on], (now + 10**9, now + 10**9) + span[2:])


def test_the_screen_ends_exactly_at_its_last_column_and_row():
    """A sample lands on the pixel its coordinates fall in (floor), up to a hair below the
    width and height; at the width or height, below zero (by however little), at infinity or
    NaN it is off the screen. -0.0 is column 0. Float32 and integer coordinates land alike."""
    w, h = 1024, 6                                  # rows a power of two of bytes long
    below_w, below_h = np.nextafter(float(w), 0.0), np.nextafter(float(h), 0.0)
    x = np.array([below_w, -0.0, 0.0, 5.5, w, -1e-300, np.inf, -np.inf, np.nan, 17.0])
    y = np.array([below_h, 0.0, 3.0, 2.0, 1.0, 1.0, 1.0, 1.0, 1.0, h])
    crt = CRT(w, h, "P31", spot_sigma_px=(0.0, 0.0, 0.0))
    crt.deposit(x, y, np.zeros(len(x), np.int64), np.ones(len(x), np.float32))
    lum = crt.luminance()
    lit = sorted(zip(*np.nonzero(lum)))
    assert lit == [(0, 0), (2, 5), (3, 0), (h - 1, w - 1)]
    assert np.allclose(lum[tuple(np.transpose(lit))], 1.0)
    for xs, ys in ((np.array([1023.0, 0.0, 5.0]), np.array([5.0, 3.0, 2.0])),
                   (np.array([1023, 0, 5]), np.array([5, 3, 2]))):
        other = CRT(w, h, "P31", spot_sigma_px=(0.0, 0.0, 0.0))
        as_float64 = CRT(w, h, "P31", spot_sigma_px=(0.0, 0.0, 0.0))
        for tube, xx, yy in ((other, xs.astype(np.float32) if xs.dtype.kind == "f" else xs, ys),
                             (as_float64, xs.astype(float), ys.astype(float))):
            tube.deposit(xx, yy, np.zeros(3, np.int64), np.ones(3, np.float32))
        np.testing.assert_array_equal(other.luminance(), as_float64.luminance())


def test_one_sample_a_nanosecond_late_refuses_the_whole_batch_and_keeps_the_picture():
    crt = CRT(64, 64, "P31")
    crt.advance_to(10 * MS)
    one_sample(crt, 10, 10, 9 * MS)
    before = crt.luminance()
    n = 50_000
    t = np.linspace(0, 10 * MS, n).astype(np.int64)
    t[n // 2] = 10 * MS + 1
    with pytest.raises(ValueError, match="later than time_ns"):
        crt.deposit(np.full(n, 30.0), np.full(n, 30.0), t, np.ones(n, np.float32))
    np.testing.assert_array_equal(crt.luminance(), before)


def test_times_of_any_integer_type_give_the_same_light():
    rng = np.random.default_rng(3)
    now = 3 * MS
    x, y, t, e = _random_samples(rng, 5000, now, size=64)
    tubes = [CRT(64, 64, "P31") for _ in range(3)]
    for tube, times in zip(tubes, (t, t.astype(np.uint64), t.astype(np.int32))):
        tube.advance_to(now)
        tube.deposit(x, y, times, e)
    for tube in tubes[1:]:
        np.testing.assert_array_equal(tube.luminance(), tubes[0].luminance())


def test_the_sizes_a_deposit_is_worked_in_change_nothing_to_the_last_bit(monkeypatch):
    """Chunks of samples and blocks of the pixel index are sizes of work, not of meaning: small
    ones (and a batch too large for one chunk, whose times are then checked from the times
    themselves) leave the same light, off-screen samples and mixed spot classes included."""
    import devices.crt as crt_module
    rng = np.random.default_rng(13)
    now = 6 * MS
    x, y, t, e = _random_samples(rng, 30_000, now)
    default = CRT(128, 128, "P31")
    default.advance_to(now)
    default.deposit(x, y, t, e)
    monkeypatch.setattr(crt_module, "DEPOSIT_CHUNK", 4096)
    monkeypatch.setattr(crt_module, "INDEX_BLOCK", 1000)
    small = CRT(128, 128, "P31")
    small.advance_to(now)
    small.deposit(x, y, t, e)
    np.testing.assert_array_equal(small._class_used, default._class_used)
    for tube in (default, small):
        tube.advance_to(now + 2 * MS)
    np.testing.assert_array_equal(small.luminance(), default.luminance())
    np.testing.assert_array_equal(small.image(), default.image())
