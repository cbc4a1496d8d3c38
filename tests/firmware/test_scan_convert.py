"""Scan conversion on a raster workstation: Bresenham lines, styled polylines, markers, stroke
text, even-odd polygon fill, cell arrays, and a renderer that follows the display file like the
display processor and re-renders the frame buffer after every segment change."""
import numpy as np
import pytest

from devices.framebuffer import FrameBuffer, VideoMemory
from devices.memory import DisplayMemory
from firmware import isa
from firmware import scan_convert as sc
from firmware.gks_errors import GKSError


def fb_of(w=32, h=24, bpp=8, double=False):
    n = FrameBuffer.bytes_needed(w, h, bpp)
    return FrameBuffer(VideoMemory(2 * n), w, h, bpp, (0, n) if double else (0,))


def textbook_bresenham(x0, y0, x1, y1):
    """The integer loop, reflected into every octant (the reference the vector form must match)."""
    dx, dy = abs(x1 - x0), abs(y1 - y0)
    sx, sy = (1 if x1 >= x0 else -1), (1 if y1 >= y0 else -1)
    steep = dy > dx
    if steep:
        dx, dy = dy, dx
    d = 2 * dy - dx
    x, y, out = x0, y0, []
    for _ in range(dx + 1):
        out.append((x, y))
        if d > 0:
            if steep:
                x += sx
            else:
                y += sy
            d -= 2 * dx
        d += 2 * dy
        if steep:
            y += sy
        else:
            x += sx
    return out


def pts(xs, ys):
    return list(zip(xs.tolist(), ys.tolist()))


# (0,0) -> (5,2) by hand: D = -1, 3, -3, 1, -5, -1: y steps after pixels 1 and 3.
FIRST_OCTANT = [(0, 0), (1, 0), (2, 1), (3, 1), (4, 2), (5, 2)]


@pytest.mark.parametrize("sx,sy,swap", [(1, 1, False), (1, 1, True), (-1, 1, True), (-1, 1, False),
                                        (-1, -1, False), (-1, -1, True), (1, -1, True), (1, -1, False)])
def test_bresenham_in_all_eight_octants(sx, sy, swap):
    expect = [((b, a) if swap else (a, b)) for a, b in FIRST_OCTANT]
    expect = [(sx * a, sy * b) for a, b in expect]
    x1, y1 = expect[-1]
    assert pts(*sc.bresenham(0, 0, x1, y1)) == expect
    assert pts(*sc.bresenham(10, 20, 10 + x1, 20 + y1)) == [(10 + a, 20 + b) for a, b in expect]


def test_horizontal_vertical_diagonal_and_single_point():
    assert pts(*sc.bresenham(2, 3, 6, 3)) == [(2, 3), (3, 3), (4, 3), (5, 3), (6, 3)]
    assert pts(*sc.bresenham(4, 5, 4, 2)) == [(4, 5), (4, 4), (4, 3), (4, 2)]
    assert pts(*sc.bresenham(0, 0, -3, 3)) == [(0, 0), (-1, 1), (-2, 2), (-3, 3)]
    assert pts(*sc.bresenham(7, 7, 7, 7)) == [(7, 7)]


def test_vector_form_matches_the_textbook_loop_on_many_lines():
    rng = np.random.default_rng(3)
    segs = rng.integers(-40, 40, (400, 4))
    xs, ys, seg, step = sc.bresenham_segments(segs)
    for k in range(len(segs)):
        sel = seg == k
        assert pts(xs[sel], ys[sel]) == textbook_bresenham(*segs[k].tolist())
        assert step[sel].tolist() == list(range(sel.sum()))


def test_dashed_and_dotted_polylines_are_pixel_patterns_continuing_across_vertices():
    fb = fb_of()
    n = sc.polyline(fb, [(0, 0), (19, 0), (19, 11)], colour=5, linestyle="DASHED")
    lit = np.argwhere(fb.pixels() == 5)
    # the path has 20 + 11 = 31 pixels (the corner once); 8 on, 8 off, 8 on: pixels 0-7, 16-23
    row0 = sorted(x for y, x in lit if y == 0)
    col19 = sorted(y for y, x in lit if x == 19 and y > 0)
    assert row0 == list(range(8)) + [16, 17, 18, 19]
    assert col19 == [1, 2, 3, 4]                  # path pixels 20..23 are rows 1..4 of the column
    assert n == 16
    fb = fb_of()
    sc.polyline(fb, [(0, 2), (15, 2)], colour=1, linestyle=2)          # DOTTED: 1 on 3 off
    assert np.nonzero(fb.pixels()[2])[0].tolist() == [0, 4, 8, 12]
    with pytest.raises(GKSError) as err:
        sc.polyline(fb, [(0, 0), (1, 1)], linestyle=9)
    assert err.value.number == 64                 # ISO 7942: linetype not supported
    with pytest.raises(GKSError) as err:
        sc.polyline(fb, [(0, 0)])
    assert err.value.number == 100


def test_polymarkers():
    fb = fb_of()
    assert sc.polymarker(fb, [(5, 5), (20, 10)], colour=3, marker_type=2, size_px=2) == 18   # plus: 9 each
    assert fb.read_pixel(3, 5) == 3 and fb.read_pixel(5, 7) == 3 and fb.read_pixel(4, 4) == 0
    fb = fb_of()
    sc.polymarker(fb, [(10, 10)], marker_type=5, size_px=1)                # x: 5 pixels
    assert np.argwhere(fb.pixels()).tolist() == [[9, 9], [9, 11], [10, 10], [11, 9], [11, 11]]
    fb = fb_of()
    sc.polymarker(fb, [(10, 10)], marker_type=4, size_px=5)                # circle through (15, 10), (13, 14)
    p = fb.pixels()
    assert p[10, 15] and p[10, 5] and p[5, 10] and p[14, 13] and not p[10, 10]
    for bad, number in ((0, 69), (7, 70)):
        with pytest.raises(GKSError) as err:
            sc.polymarker(fb, [(1, 1)], marker_type=bad)
        assert err.value.number == number


def test_stroke_text_letter_i():
    """'I' = strokes (1,8)-(3,8), (2,8)-(2,2), (1,2)-(3,2) on the character grid; cell corner at
    pixel (0, 10), glyph y up: top bar row 2, stem column 2 rows 2..8, bottom bar row 8."""
    fb = fb_of()
    assert sc.text(fb, 0, 10, "I", colour=1) == 11
    lit = {(int(x), int(y)) for y, x in np.argwhere(fb.pixels())}
    expect = {(1, 2), (2, 2), (3, 2), (1, 8), (2, 8), (3, 8)} | {(2, r) for r in range(2, 9)}
    assert lit == expect
    with pytest.raises(GKSError) as err:
        sc.text(fb, 0, 10, "\x07")
    assert err.value.number == 101


def test_fill_rectangle_half_open_and_triangle():
    fb = fb_of()
    assert sc.fill_area(fb, [(2, 2), (6, 2), (6, 5), (2, 5)], colour=4) == 12      # columns 2..5, rows 2..4
    assert np.argwhere(fb.pixels()).min(axis=0).tolist() == [2, 2]
    assert np.argwhere(fb.pixels()).max(axis=0).tolist() == [4, 5]
    rows, a, b = sc.even_odd_spans([(0, 0), (8, 0), (0, 8)])
    # row y: crossings at x = 0 and x = 8 - y -> pixels 0 .. 7 - y
    assert rows.tolist() == list(range(8)) and a.tolist() == [0] * 8 and b.tolist() == [8 - y for y in range(8)]


def test_even_odd_fill_leaves_holes_and_overlaps_empty():
    fb = fb_of()
    outer = [(0, 0), (10, 0), (10, 10), (0, 10)]
    inner = [(3, 3), (7, 3), (7, 7), (3, 7)]
    assert sc.fill_area(fb, [outer, inner], colour=1) == 100 - 16
    p = fb.pixels()
    assert p[3:7, 3:7].sum() == 0 and p[2, 2] == 1 and p[7, 7] == 1
    fb = fb_of()
    assert sc.fill_area(fb, [[(0, 0), (6, 0), (6, 6), (0, 6)], [(3, 3), (9, 3), (9, 9), (3, 9)]], colour=1) == 54
    assert fb.pixels()[3:6, 3:6].sum() == 0                                     # covered twice: outside
    # a self-intersecting pentagram: the points are inside, the central pentagon is not
    star = [(16, 0), (22, 18), (7, 7), (25, 7), (10, 18)]
    fb = fb_of()
    sc.fill_area(fb, star, colour=1)
    p = fb.pixels()
    assert p[10, 16] == 0 and p[2, 16] == 1 and p[8, 9] == 1 and p[16, 21] == 1


def test_interior_styles_hollow_pattern_hatch():
    sq = [(0, 0), (8, 0), (8, 8), (0, 8)]
    fb = fb_of()
    assert sc.fill_area(fb, sq, colour=2, interior="HOLLOW") == 32                # the 9 x 9 outline
    fb = fb_of()
    assert sc.fill_area(fb, sq, colour=2, interior="HATCH", hatch="HORIZONTAL", hatch_spacing_px=4) == 16
    assert np.nonzero(fb.pixels().any(axis=1))[0].tolist() == [0, 4]
    fb = fb_of()
    sc.fill_area(fb, sq, interior="PATTERN", pattern=[[1, 2], [3, 4]])
    assert fb.pixels()[:2, :2].tolist() == [[1, 2], [3, 4]] and fb.pixels()[7, 7] == 4
    with pytest.raises(GKSError) as err:
        sc.fill_area(fb, sq, interior="GRADIENT")
    assert err.value.number == 83


def test_cell_array_maps_cells_to_pixels():
    fb = fb_of()
    sc.cell_array(fb, (2, 2), (6, 6), [[1, 2], [3, 4]])
    p = fb.pixels()
    assert p[2:4, 2:4].tolist() == [[1, 1], [1, 1]] and p[2, 4] == 2 and p[5, 2] == 3 and p[5, 5] == 4
    assert p[6, 6] == 0 and p.astype(bool).sum() == 16


def test_one_bit_intensity_is_dithered():
    fb = fb_of(32, 4, 1)
    sc.polyline(fb, [(0, 0), (31, 0)], intensity=0.5)      # level 8 of 16: row 0 of the 4x4 Bayer tile
    assert np.nonzero(fb.pixels()[0])[0].tolist() == list(range(0, 32, 2))


# ------------------------------------------------------------------ the display-file renderer
def load(memory, addr, *instructions):
    words = isa.words(*instructions)
    memory.write(addr, words)
    return addr + words.size


def test_renderer_follows_calls_and_counts_the_cost():
    """Refresh program:   0: CALL 100 / END_FRAME / JUMP 0
       Segment at 100:   MOVE_ABS 0,1023 / LINE_ABS 1023,1023 / SET_COLOUR 2 / LINE_REL 0,-1024 / RETURN
       On a 32 x 32 frame buffer: unit (x, y) -> column x*32//1024, row (1023-y)*32//1024."""
    mem = DisplayMemory(256)
    load(mem, 0, isa.encode("CALL", 100), isa.encode("END_FRAME"), isa.encode("JUMP", 0))
    load(mem, 100, isa.encode("MOVE_ABS", 0, 1023), isa.encode("LINE_ABS", 1023, 1023),
         isa.encode("SET_COLOUR", imm=2), isa.encode("LINE_REL", 0, -1024), isa.encode("RETURN"))
    fb = fb_of(32, 32, 8, double=True)
    r = sc.RasterRenderer(mem, fb)
    st = r.render()
    p = fb.pixels(fb.draw_buffer)
    # the corner pixel belongs to the first vector (a joined vector skips its first pixel);
    # the second ends at y = -1, row 32, below the screen: clipped
    assert (p[0] == 1).all()
    assert (p[1:, 31] == 2).all() and p[1:, :31].sum() == 0
    assert st.pixels_written == 32 + 31 and st.primitives == 2 and st.fault is None
    assert st.words_fetched == 2 + 1 + 3 + 3 + 1 + 3 + 1       # CALL, END_FRAME, segment words
    c = r.cost
    assert st.cycles == (st.words_fetched * c.word_fetch_cycles + 2 * c.primitive_setup_cycles
                         + 63 * c.pixel_write_cycles + 32 * 32 // c.clear_bytes_per_cycle)
    assert fb.swap_pending


def test_renderer_faults_are_reported_not_raised():
    mem = DisplayMemory(64)
    load(mem, 0, isa.encode("CALL", 0))                       # calls itself until the stack overflows
    st = sc.RasterRenderer(mem, fb_of(), stack_depth=4).render()
    assert st.fault == "STACK_OVERFLOW"
    mem = DisplayMemory(64)
    load(mem, 0, isa.encode("RETURN"))
    assert sc.RasterRenderer(mem, fb_of()).render().fault == "STACK_UNDERFLOW"
    mem = DisplayMemory(64)
    mem.write(0, [0xFC00])                                    # opcode 63 does not exist
    assert sc.RasterRenderer(mem, fb_of()).render().fault == "ILLEGAL_INSTRUCTION"


def test_clip_steps_are_the_steps_on_the_frame_buffer():
    """``clip_steps``: of every line, exactly the steps whose pixels lie on the frame buffer, found
    in closed form (checked against the expanded line), from step 1 when the first is skipped."""
    rng = np.random.default_rng(11)
    ends = rng.integers(-60, 100, (400, 4))
    ends[:40] = rng.integers(-100_000, 100_000, (40, 4))           # long lines through the buffer
    first = rng.integers(0, 2, 400)
    i0, i1 = sc.clip_steps(*ends.T, 37, 23, first)
    xs, ys, seg, step = sc.bresenham_segments(ends)
    on = (xs >= 0) & (xs < 37) & (ys >= 0) & (ys < 23) & (step >= first[seg])
    for v in range(400):
        steps = step[(seg == v) & on]
        if steps.size:
            assert (i0[v], i1[v]) == (steps.min(), steps.max()) and steps.size == i1[v] - i0[v] + 1, v
        else:
            assert i1[v] < i0[v], v
    cx, cy, cseg, cstep = sc.bresenham_segments(ends, i0, i1)
    assert sorted(zip(cseg.tolist(), cstep.tolist())) == sorted(zip(seg[on].tolist(), step[on].tolist()))
    assert (cx == xs[on][np.lexsort((step[on], seg[on]))]).all()


def test_a_vector_thrown_far_off_costs_its_visible_part_and_one_beyond_range_is_a_fault():
    """The renderer makes only the pixels of a vector that are on the frame buffer: a vector from a
    million units off (a transformation and relative moves can throw the beam there) draws its
    visible part at once, its line style in phase with its first step.  An end beyond MAX_END_UNITS is out of the
    drawing processor's range: that vector is not drawn, the pass says VECTOR_RANGE, the rest is."""
    from firmware.scan_convert.renderer import MAX_END_UNITS
    mem = DisplayMemory(256)
    load(mem, 0, isa.encode("SET_LINESTYLE", imm=2), isa.encode("MOVE_ABS", 0, 512),
         isa.encode("LINE_ABS", 1023, 512), isa.encode("END_FRAME"), isa.encode("JUMP", 3))
    fb = fb_of(32, 32)
    r = sc.RasterRenderer(mem, fb)
    near = r.render()
    dashes = fb.pixels(fb.draw_buffer).copy()
    from firmware.scan_convert.primitives import _PATTERN_BITS
    far = np.zeros((1, 13))
    far[0, 7], far[0, 8], far[0, 10] = 7, 2, 1
    far[0, 0:4] = (-1_000_000 * 1024 - 7, 512, 1023, 512)          # 32 million pixels, 32 visible
    fb.clear(0)
    r._draw(far, sc.RenderStats(), None)
    (c0,), (row,) = r.to_pixels(np.array([far[0, 0]]), np.array([512.0]))
    bits = _PATTERN_BITS[2]
    expected = bits[(np.arange(32) - c0) % bits.size]                # column c is step c - c0
    assert (fb.pixels(fb.draw_buffer)[row].astype(bool) == expected).all() and near.fault is None
    rows = np.zeros((2, 13))
    rows[:, 7], rows[:, 8], rows[:, 10] = 7, 2, 1
    rows[:, 0:4] = (0, 512, 0, 512)
    rows[1, 0:4] = (0, 512, 1023, 512)
    rows[0, 0] = -2 * MAX_END_UNITS
    fb.clear(0)
    st = sc.RenderStats()
    r._draw(r._in_range(rows, st), st, None)
    assert st.fault == "VECTOR_RANGE" and (fb.pixels(fb.draw_buffer) == dashes).all()


def test_segment_changes_re_render_the_frame_buffer_and_count_the_cost():
    segments = pytest.importorskip("firmware.segments")
    mem = DisplayMemory(4096)
    store = segments.SegmentStore(mem)
    # segment 1: horizontal line across the middle in colour 1; segment 2: vertical line in colour 2
    store.create_segment(1)
    store.append(isa.words(isa.encode("SET_COLOUR", imm=1), isa.encode("MOVE_ABS", 0, 512),
                           isa.encode("LINE_ABS", 1023, 512)))
    store.close_segment()
    store.create_segment(2)
    store.append(isa.words(isa.encode("SET_COLOUR", imm=2), isa.encode("MOVE_ABS", 512, 0),
                           isa.encode("LINE_ABS", 512, 1023)))
    store.close_segment()
    fb = fb_of(32, 32, 8)
    ws = sc.RasterWorkstation(store, sc.RasterRenderer(mem, fb))
    first = ws.regenerate()
    cross = (15, 16)                                  # row (1023-512)*32//1024 = 15, column 16
    assert fb.read_pixel(16, 15) == 2                 # equal priority: the later segment on top
    st = ws.set_segment_priority(1, 0.9)
    assert fb.read_pixel(16, 15) == 1 and st.pixels_written == first.pixels_written
    st = ws.delete_segment(2)
    assert fb.read_pixel(16, 15) == 1                 # re-rendered: the crossing keeps segment 1's pixel
    assert (fb.pixels() == 2).sum() == 0 and st.pixels_written == 32
    st = ws.rename_segment(1, 7)
    assert st.pixels_written == 32 and (fb.pixels() == 1).sum() == 32
    st = ws.set_visibility(7, False)
    assert fb.pixels().sum() == 0 and st.pixels_written == 0
    assert ws.regenerations == 5
    assert ws.total_pixels == first.pixels_written * 2 + 32 + 32 + 0
    assert ws.total_cycles == sum(s.cycles for _, s in ws.history)
    with pytest.raises(GKSError):
        ws.delete_segment(99)                          # no such segment: nothing re-rendered
    assert ws.regenerations == 5


def test_the_renderer_runs_the_display_processor_and_reports_its_faults_by_name():
    """The pass is the display processor's own (single pass): a colour index beyond the frame
    buffer's table is its COLOUR_INDEX fault, a program that never reaches END_FRAME is RUNAWAY;
    what was drawn before the fault stays drawn."""
    mem = DisplayMemory(64)
    load(mem, 0, isa.encode("MOVE_ABS", 0, 512), isa.encode("LINE_ABS", 1023, 512),
         isa.encode("SET_COLOUR", imm=300), isa.encode("LINE_ABS", 0, 0), isa.encode("END_FRAME"))
    fb = fb_of(32, 32, 8)                                     # 256 colour indices
    r = sc.RasterRenderer(mem, fb)
    st = r.render()
    assert st.fault == "COLOUR_INDEX" and st.primitives == 1 and st.pixels_written == 32
    assert r.processor.single_pass and r.processor.vector_sink
    mem = DisplayMemory(64)
    load(mem, 0, isa.encode("NOP"), isa.encode("JUMP", 0))
    st = sc.RasterRenderer(mem, fb_of(), max_instructions=500).render()
    assert st.fault == "RUNAWAY" and st.instructions == 500


def test_a_joined_polyline_keeps_its_dash_pattern_across_the_vertex():
    """MOVE_ABS 0,1023 / SET_LINESTYLE 2 (dotted: 1 on, 3 off) / LINE_ABS 160,1023 / LINE_ABS 320,1023:
    on a 64-pixel-wide buffer the vectors cover columns 0..10 and 10..20; the second skips the
    shared column 10 and carries the pattern on, so columns 0, 4, 8, 12, 16, 20 are lit."""
    mem = DisplayMemory(64)
    load(mem, 0, isa.encode("MOVE_ABS", 0, 1023), isa.encode("SET_LINESTYLE", imm=2),
         isa.encode("LINE_ABS", 160, 1023), isa.encode("LINE_ABS", 320, 1023), isa.encode("END_FRAME"))
    fb = fb_of(64, 8, 8)
    st = sc.RasterRenderer(mem, fb).render(swap=False)
    assert np.flatnonzero(fb.pixels(fb.draw_buffer)[0]).tolist() == [0, 4, 8, 12, 16, 20]
    assert st.pixels_written == 6 and st.primitives == 2
