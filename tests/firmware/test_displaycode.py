"""The display-code compiler: GKS output primitives in screen units to display-file words.

A polyline is a MOVE_ABS to its first point and a LINE_ABS to every next one,
after SET_LINESTYLE for its GKS linetype.  Markers are POINTs or short solid
vectors centred on each point.  Text is a MOVE_ABS and TEXT instructions of
at most 1023 characters.  A fill area is its closed outline, plus, for SOLID
and HATCH, fill vectors found by scan-line intersection (even-odd rule).
"""
import numpy as np
import pytest

from devices.memory import DisplayMemory
from firmware import isa
from firmware.displaycode import DisplayCode, scanline_spans
from firmware.gks_errors import GKSError
from firmware.segments import SegmentStore, check_segment_code


def listing(code):
    return [str(i) for i in isa.disassemble(code.words())]


def test_polyline_is_linestyle_move_then_lines():
    code = DisplayCode().polyline([[10, 20], [30, 40], [50, 60]], linetype=2)
    assert listing(code) == ["SET_LINESTYLE 1", "MOVE_ABS 10, 20", "LINE_ABS 30, 40", "LINE_ABS 50, 60"]
    assert code.words().dtype == np.uint16 and len(code) == 10


def test_linestyle_is_emitted_only_when_it_changes():
    code = DisplayCode().polyline([[0, 0], [1, 1]]).polyline([[2, 2], [3, 3]]).polyline([[4, 4], [5, 5]], 4)
    assert listing(code) == ["SET_LINESTYLE 0", "MOVE_ABS 0, 0", "LINE_ABS 1, 1",
                             "MOVE_ABS 2, 2", "LINE_ABS 3, 3",
                             "SET_LINESTYLE 3", "MOVE_ABS 4, 4", "LINE_ABS 5, 5"]


def test_polyline_coordinates_round_clamp_to_int16_and_clip_to_the_tube():
    """(1.4, 2.6) rounds to (1, 3); (-40000, 40000) clamps to (-32768, 32767), and the vector
    is clipped where it leaves the tube (x = 0, y = 3 + 32764/32769 -> 4): nothing off the
    tube is stored, whatever the host sent (issue 11)."""
    code = DisplayCode().polyline([[1.4, 2.6], [-40000, 40000]])
    assert listing(code)[1:] == ["MOVE_ABS 1, 3", "LINE_ABS 0, 4"]
    code = DisplayCode().polyline([[-500, 100], [2000, 100], [2000, 900], [500, 900]])
    assert listing(code)[1:] == ["MOVE_ABS 0, 100", "LINE_ABS 1023, 100", "MOVE_ABS 1023, 900", "LINE_ABS 500, 900"]


def test_polyline_errors():
    with pytest.raises(GKSError) as e:
        DisplayCode().polyline([[0, 0]])
    assert e.value.number == 100
    with pytest.raises(GKSError) as e:
        DisplayCode().polyline([[0, 0], [1, 1]], linetype=0)
    assert e.value.number == 63
    with pytest.raises(GKSError) as e:
        DisplayCode().polyline([[0, 0], [1, 1]], linetype=5)
    assert e.value.number == 64
    with pytest.raises(ValueError):
        DisplayCode().polyline([[0, 0], [1, float("inf")]])
    with pytest.raises(ValueError):
        DisplayCode().polyline([0, 1, 2, 3])


def test_polyline_of_10000_points_is_built_exactly():
    rng = np.random.default_rng(1)
    pts = rng.integers(0, 1024, size=(10_000, 2))
    w = DisplayCode().polyline(pts).words()
    assert w.size == 1 + 3 * 10_000
    body = w[1:].reshape(-1, 3)
    assert body[0, 0] == isa.encode("MOVE_ABS", 0, 0)[0]
    assert np.all(body[1:, 0] == isa.encode("LINE_ABS", 0, 0)[0])
    np.testing.assert_array_equal(body[:, 1:], pts)
    check_segment_code(w)                                 # whole, legal, position independent


def test_polymarker_dot_is_a_point():
    code = DisplayCode().polymarker([[5, 6], [7, 8]], marker_type=1)
    assert listing(code) == ["POINT 5, 6", "POINT 7, 8"]


def test_polymarker_plus_and_cross():
    assert listing(DisplayCode().polymarker([[100, 100]], 2, size_units=8)) == [
        "SET_LINESTYLE 0", "MOVE_ABS 96, 100", "LINE_ABS 104, 100", "MOVE_ABS 100, 96", "LINE_ABS 100, 104"]
    assert listing(DisplayCode().polymarker([[100, 100]], 5, size_units=8)) == [
        "SET_LINESTYLE 0", "MOVE_ABS 96, 96", "LINE_ABS 104, 104", "MOVE_ABS 96, 104", "LINE_ABS 104, 96"]


def test_polymarker_asterisk_is_plus_and_diagonals_and_circle_is_a_closed_12_gon():
    star = DisplayCode().polymarker([[0, 0]], 3, size_units=20).words()
    assert len(isa.disassemble(star)) == 1 + 8
    circle = isa.disassemble(DisplayCode().polymarker([[50, 50]], 4, size_units=20).words())[1:]
    assert [i.op.mnemonic for i in circle] == ["MOVE_ABS"] + ["LINE_ABS"] * 12
    pts = np.array([i.operands for i in circle])
    assert tuple(pts[0]) == tuple(pts[-1]) == (60, 50)
    assert np.all(np.abs(np.hypot(pts[:, 0] - 50, pts[:, 1] - 50) - 10) <= 0.75)


def test_polymarker_of_many_points_repeats_the_template():
    pts = np.array([[10, 10], [500, 600], [1000, 20]])
    w = DisplayCode().polymarker(pts, 2, size_units=4).words()[1:].reshape(3, 4, 3)
    np.testing.assert_array_equal(w[:, 0, 1:], pts + [-2, 0])
    np.testing.assert_array_equal(w[:, 3, 1:], pts + [0, 2])


def test_polymarker_errors():
    for kwargs, number in (({"marker_type": 0}, 69), ({"marker_type": 6}, 70), ({"size_units": -1}, 71)):
        with pytest.raises(GKSError) as e:
            DisplayCode().polymarker([[0, 0]], **kwargs)
        assert e.value.number == number
    with pytest.raises(GKSError) as e:
        DisplayCode().polymarker(np.zeros((0, 2)))
    assert e.value.number == 100


def test_text_is_move_and_text():
    code = DisplayCode().text(100, 200, "HELLO", char_size=2)
    assert listing(code) == ["SET_CHARSIZE 2", "MOVE_ABS 100, 200", 'TEXT "HELLO"']


def test_text_longer_than_1023_characters_is_split():
    s = "AB" * 1100                                        # 2200 characters
    ins = isa.disassemble(DisplayCode().text(0, 0, s).words())
    assert [i.op.mnemonic for i in ins] == ["MOVE_ABS", "TEXT", "TEXT", "TEXT"]
    assert [len(i.text) for i in ins[1:]] == [1023, 1023, 154]
    assert "".join(i.text for i in ins[1:]) == s


def test_text_with_nonprintable_character_is_error_101():
    code = DisplayCode()
    with pytest.raises(GKSError) as e:
        code.text(0, 0, "BELL\x07")
    assert e.value.number == 101
    with pytest.raises(GKSError):
        code.text(0, 0, "caf\u00e9")
    assert len(code) == 0
    with pytest.raises(ValueError):
        code.text(0, 0, "A", char_size=4)


def test_intensity_and_colour():
    code = DisplayCode().set_intensity(7).set_colour(3)
    assert listing(code) == ["SET_INTENSITY 7", "SET_COLOUR 3"]
    with pytest.raises(ValueError):
        DisplayCode().set_intensity(8)
    with pytest.raises(GKSError) as e:
        DisplayCode().set_colour(-1)
    assert e.value.number == 92
    with pytest.raises(GKSError) as e:
        DisplayCode().set_colour(1024)
    assert e.value.number == 93


SQUARE = [[0, 0], [10, 0], [10, 10], [0, 10]]


def test_hollow_fill_area_is_the_closed_outline():
    assert listing(DisplayCode().fill_area(SQUARE, "HOLLOW")) == [
        "SET_LINESTYLE 0", "MOVE_ABS 0, 0", "LINE_ABS 10, 0", "LINE_ABS 10, 10", "LINE_ABS 0, 10", "LINE_ABS 0, 0"]


def test_hatch_fill_adds_scan_lines_alternating_direction():
    out = listing(DisplayCode().fill_area(SQUARE, "HATCH", hatch_style=1, hatch_spacing_units=4))
    assert out[6:] == ["MOVE_ABS 0, 0", "LINE_ABS 10, 0",
                       "MOVE_ABS 10, 4", "LINE_ABS 0, 4",
                       "MOVE_ABS 0, 8", "LINE_ABS 10, 8"]


def test_scanline_spans_of_a_concave_polygon_use_the_even_odd_rule():
    """A U shape: the scan line through both arms has two spans, the one through the base has one."""
    u_shape = [[0, 0], [30, 0], [30, 30], [20, 30], [20, 10], [10, 10], [10, 30], [0, 30]]
    spans = scanline_spans(u_shape, 5, 0)
    by_y = {}
    for (x0, y0), (x1, y1) in spans.tolist():
        assert y0 == y1
        by_y.setdefault(y0, []).append(tuple(sorted((x0, x1))))
    assert by_y[5] == [(0, 30)]
    assert sorted(by_y[20]) == [(0, 10), (20, 30)]
    assert set(by_y) == {0, 5, 10, 15, 20, 25}


def test_triangle_spans_shrink_towards_the_apex():
    spans = scanline_spans([[0, 0], [20, 0], [10, 20]], 5, 0)
    widths = [abs(b[0] - a[0]) for a, b in spans.tolist()]
    assert widths == [20, 16, 10, 4]


def test_vertical_and_diagonal_hatching():
    vertical = scanline_spans(SQUARE, 4, 90)
    assert sorted(tuple(map(tuple, s)) for s in vertical.tolist()) == [((4, 10), (4, 0)), ((8, 0), (8, 10))]
    diag = scanline_spans(SQUARE, 4, 45)
    for (x0, y0), (x1, y1) in diag.tolist():
        assert x1 - x0 == y1 - y0                          # every span runs at +45 degrees
    assert len(DisplayCode().fill_area(SQUARE, "HATCH", hatch_style=5, hatch_spacing_units=4).words()) > \
        len(DisplayCode().fill_area(SQUARE, "HATCH", hatch_style=1, hatch_spacing_units=4).words())


def test_solid_fill_covers_every_unit_row():
    spans = scanline_spans([[0, 0], [100, 0], [100, 50], [0, 50]], 1, 0)
    assert spans.shape == (50, 2, 2)
    np.testing.assert_array_equal(np.sort(spans[:, 0, 1]), np.arange(50))
    code = DisplayCode().fill_area([[0, 0], [100, 0], [100, 50], [0, 50]], 1)
    assert len(code) == 1 + 5 * 3 + 50 * 6


def test_fill_area_errors():
    for style in ("PATTERN", 2, 7, "GRADIENT"):
        with pytest.raises(GKSError) as e:
            DisplayCode().fill_area(SQUARE, style)
        assert e.value.number == 83
    with pytest.raises(GKSError) as e:
        DisplayCode().fill_area(SQUARE, "HATCH", hatch_style=9)
    assert e.value.number == 83
    with pytest.raises(GKSError) as e:
        DisplayCode().fill_area([[0, 0], [1, 1]])
    assert e.value.number == 100
    with pytest.raises(ValueError):
        DisplayCode().fill_area(SQUARE, "HATCH", hatch_spacing_units=0)


def test_compiled_code_is_accepted_by_the_segment_store():
    """Everything the compiler emits is position-independent segment code."""
    code = (DisplayCode().set_intensity(4).polyline([[0, 0], [1023, 1023]], 3)
            .polymarker([[5, 5], [9, 9]], 4).text(10, 10, "GKS", 1)
            .fill_area([[100, 100], [300, 120], [200, 400]], "HATCH", hatch_style=6))
    memory = DisplayMemory(4096)
    store = SegmentStore(memory)
    store.create_segment(1)
    store.append(code.words())
    np.testing.assert_array_equal(store.segment_words(1)[:-1], code.words())


def test_the_small_polyline_fast_path_rounds_and_clamps_exactly_like_numpy(monkeypatch):
    """A few points take a plain-Python path: half-to-even rounding and int16 clamping
    must be those of the numpy path, for every kind of input."""
    from firmware import displaycode as D

    rng = np.random.default_rng(5)
    cases = []
    for n in range(2, D.SMALL_POINTS + 1):
        cases.append(rng.normal(0, 30000, (n, 2)))                      # beyond int16 both ways
        cases.append(np.round(rng.normal(0, 500, (n, 2))) + 0.5)        # exact halves
        cases.append(rng.integers(-70000, 70000, (n, 2)))               # integers beyond int16
    fast = [D._coords(c, "POLYLINE", 2) for c in cases]
    with pytest.raises(ValueError):
        D._coords(np.array([[0.0, np.inf], [1.0, 1.0]]), "POLYLINE", 2)
    monkeypatch.setattr(D, "SMALL_POINTS", 0)
    slow = [D._coords(c, "POLYLINE", 2) for c in cases]
    for f, s_ in zip(fast, slow):
        np.testing.assert_array_equal(f, s_)
    with pytest.raises(ValueError):
        D._coords(np.array([[0.0, np.nan], [1.0, 1.0]]), "POLYLINE", 2)


def test_linetype_errors_are_the_numbers_of_iso_7942_annex_b_on_every_path():
    """63 "Linetype is equal to zero", 64 "Specified linetype is not supported on this
    workstation": the display-code compiler (polyline and curve), the raster scan converter and
    the host's function table all raise the same two numbers, named once in gks_errors."""
    from firmware import gks_errors
    from firmware import scan_convert as sc
    from firmware.protocol import FUNCTIONS, FunctionId
    from tests.firmware.test_scan_convert import fb_of

    assert (gks_errors.LINETYPE_ZERO, gks_errors.LINETYPE_NOT_SUPPORTED) == (63, 64)
    assert gks_errors.message(63) == "Linetype is equal to zero"
    assert gks_errors.message(64) == "Specified linetype is not supported on this workstation"
    cases = [(lambda t: DisplayCode().polyline([[0, 0], [1, 1]], linetype=t), "POLYLINE"),
             (lambda t: DisplayCode().curve([], linetype=t), "GENERALIZED DRAWING PRIMITIVE")]
    for build, fn in cases:
        for linetype, number in ((0, 63), (0.0, 63), (5, 64), (-1, 64), (True, 64), ("1", 64), (None, 64)):
            with pytest.raises(GKSError) as e:
                build(linetype)
            assert (e.value.number, e.value.function) == (number, fn), linetype
            assert e.value.message == gks_errors.message(number)
    with pytest.raises(GKSError) as e:
        sc.polyline(fb_of(), [(0, 0), (1, 1)], linestyle=4)          # linetype 5
    assert e.value.number == gks_errors.LINETYPE_NOT_SUPPORTED
    checks = [r.number for r in FUNCTIONS[FunctionId.SET_LINETYPE].rules if r.allowed is None]
    assert checks == [gks_errors.LINETYPE_ZERO]                    # what the host checks before sending


def test_the_host_library_raises_the_same_linetype_numbers():
    """SET LINETYPE over the line: 0 is 63 (the function table's rule), a linetype no int16 can
    carry is 64; a linetype the workstation lacks (5) is accepted and drawn as linetype 1 (ISO 7942)."""
    from emulator import gks
    from tests.served import served_workstation

    g, machine, server = served_workstation(prefix="linetype-numbers")
    for linetype, number in ((0, 63), (70_000, 64)):
        with pytest.raises(gks.GKSError) as e:
            g.set_linetype(linetype)
        assert e.value.number == number
    g.set_linetype(5)
    g.polyline([0.1, 0.9], [0.5, 0.5])
    g.emergency_close_gks()
