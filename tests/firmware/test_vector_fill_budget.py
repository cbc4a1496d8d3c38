"""The vector fill's span budget: the raster scan converter's mechanism (issue 11) on the tubes.

A vector workstation fills an area with scan-line vectors (``firmware.displaycode``): the spans
are counted from the edges' ranges across the scan lines before any is built, and a fill that
needs more than ``MAX_FILL_SPANS`` of them, over all its hatch directions, is GKS 300 with
nothing built -- from ``DisplayCode.fill_area`` or from ``scanline_spans`` called directly.
The hostile case is the 510-vertex comb whose teeth run the whole 16-bit range: every one of
its 65,536 unit scan lines crosses 255 teeth, about 8.4 million spans (1.5 GB to build).
"""
import numpy as np
import pytest

from firmware import displaycode as dc
from firmware.displaycode import DisplayCode, scanline_span_count, scanline_spans
from firmware.gks_errors import GKSError
from firmware.scan_convert.primitives import MAX_FILL_SPANS
from tests.firmware.test_fill_budget import comb, measured

SQUARE = np.array([[100, 100], [300, 100], [300, 200], [100, 200]])


def test_the_spans_are_counted_before_any_is_built_and_the_count_bounds_what_is_built():
    assert scanline_span_count(SQUARE, 1, 0) == len(scanline_spans(SQUARE, 1, 0)) == 100
    assert scanline_span_count(SQUARE, 1, 90) == len(scanline_spans(SQUARE, 1, 90)) == 200
    assert scanline_span_count(SQUARE, 8, 0) == len(scanline_spans(SQUARE, 8, 0)) == 12   # 104, 112 .. 192
    for angle in (45, -45):
        built = len(scanline_spans(SQUARE, 3, angle))
        assert built <= scanline_span_count(SQUARE, 3, angle) <= built + 2
    c = comb(lo=0, hi=1023)
    assert len(scanline_spans(c, 1, 0)) <= scanline_span_count(c, 1, 0) <= 256 * 1024


@pytest.mark.parametrize("angle", [0, 90, 45, -45])
def test_the_hostile_comb_is_refused_at_once_by_a_direct_call(angle):
    teeth = comb()[:, ::-1] if angle == 90 else comb()        # teeth across the scan lines
    err, dt, peak_mb = measured(lambda: scanline_spans(teeth, 1, angle))
    assert isinstance(err, GKSError) and err.number == 300, err
    assert "Storage overflow" in str(err) and f"{MAX_FILL_SPANS:,}" in str(err)
    assert scanline_span_count(teeth, 1, angle) > 4_000_000
    assert dt < 1.0 and peak_mb < 20, (dt, peak_mb)


def test_coordinates_beyond_int16_in_a_direct_call_are_refused_without_a_row_table():
    huge = comb().astype(np.float64) * 1e9
    err, dt, peak_mb = measured(lambda: scanline_spans(huge, 1, 0))
    assert isinstance(err, GKSError) and err.number == 300
    assert dt < 1.0 and peak_mb < 20, (dt, peak_mb)
    with pytest.raises(GKSError) as e:
        scanline_spans([[0, 0], [1, np.nan], [2, 0]], 1, 0)
    assert e.value.number == 100


def test_fill_area_takes_the_comb_clamped_to_int16_in_bounded_time_and_memory():
    """Through the compiler the comb's coordinates are clamped to int16 and the polygon clipped to
    the tube; on the tube face the same comb is 255 teeth over 1,024 lines, within the budget."""
    for points in (comb(), comb(lo=-40000, hi=40000), comb(lo=0, hi=1023)):
        code, dt, peak_mb = measured(lambda: DisplayCode().fill_area(points, "SOLID"))
        assert isinstance(code, DisplayCode) and len(code) > 0
        assert dt < 5.0 and peak_mb < 150, (dt, peak_mb)


def test_a_hatch_is_budgeted_over_all_its_directions_before_any_is_built(monkeypatch):
    monkeypatch.setattr(dc, "MAX_FILL_SPANS", 250)
    ok = DisplayCode().fill_area(SQUARE, "HATCH", hatch_style=1, hatch_spacing_units=1)        # 100 lines
    assert len(ok) > 100 * 6
    code = DisplayCode()
    with pytest.raises(GKSError) as e:
        code.fill_area(SQUARE, "HATCH", hatch_style=5, hatch_spacing_units=1)                # 100 + 200
    assert e.value.number == 300 and e.value.function == "FILL AREA"
    assert "300 scan-line vectors" in str(e.value)
    assert len(code) == 0                                  # nothing built, not even the outline


def test_a_fill_on_the_tube_beyond_the_budget_is_gks_300_from_the_compiler_with_nothing_built():
    """A library caller is not held to one 4 KB message: a 10,000-vertex comb on the tube face
    (5,000 edges from bottom to top) needs 2,500 spans on each of its 1,023 unit lines, more
    than the budget."""
    teeth = comb(10_000, lo=0, hi=1023)
    code = DisplayCode()
    err, dt, peak_mb = measured(lambda: code.fill_area(teeth, "SOLID"))
    assert isinstance(err, GKSError) and err.number == 300, err
    assert len(code) == 0
    assert dt < 1.0 and peak_mb < 20, (dt, peak_mb)
    assert len(DisplayCode().fill_area(teeth, "HOLLOW")) > 10_000 * 3          # the outline alone is no fill
