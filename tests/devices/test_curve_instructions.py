"""The display processor's curve hardware: ARC (the arc DDA) and BEZIER (forward differencing).

Timing (``VectorTiming()`` defaults): 100 ns cycles, every word fetched a cycle, the
curve generator 16 steps per cycle and the beam never faster than 5 units per cycle.
"""
import math
from fractions import Fraction

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from devices.crt import CRT
from devices.isa import ARC_MAX_STEPS
from devices.memory import DisplayMemory
from devices.random_scan import KIND_JOINED, KIND_VECTOR, RandomScanProcessor, VectorTiming
from devices.random_scan.curve_generator import arc_dda
from firmware import isa
from firmware.isa import encode as e
from tests.devices.test_random_scan import assert_same_beam_through_the_last_motion


class ListSink:
    def __init__(self):
        self.rows = []

    def advance_to(self, t_ns):
        pass

    def vectors(self, rows):
        self.rows.append(np.array(rows))

    def all(self):
        return np.vstack(self.rows) if self.rows else np.zeros((0, 13))


def single_pass(*program, **kw):
    memory = DisplayMemory(1024)
    memory.write(0, isa.words(*program))
    sink = ListSink()
    return RandomScanProcessor(memory, None, single_pass=True, sink=sink, **kw), sink


def notes_dda_corrected(x, y, x0, y0, sweep_rad):
    """The notes' arc DDA as corrected, written plainly: a step counter, dA = A/n, + sign."""
    d_a = min(0.1, 1 / (3.2 * (abs(x - x0) + abs(y - y0))))
    n = math.ceil(abs(sweep_rad) / d_a)
    d_a = sweep_rad / n
    pts = [(x, y)]
    for _ in range(n):
        x, y = x - (y - y0) * d_a, y + (x - x0) * d_a
        pts.append((x, y))
    return pts


def test_a_quarter_circle_takes_503_dda_steps_in_36_cycles():
    # 0000 MOVE_ABS 600, 500     3 + ceil(781.0/5) + settle 10 = 170
    # 0003 ARC -100, 0, 4096     centre (500, 500), a quarter turn counter-clockwise
    #      dA = min(0.1, 1/(3.2*100)) = 1/320; n = ceil((pi/2)*320) = ceil(502.65) = 503 steps
    #      cycles: 4 words + max(ceil(503/16) = 32, ceil(157.1/5) = 32) = 36
    # 0007 HALT
    p, sink = single_pass(e("MOVE_ABS", 600, 500), e("ARC", -100, 0, 4096), e("HALT"))
    assert p.step() == 3 + math.ceil(math.hypot(600, 500) / 5) + 10 == 170
    assert p.step() == 36
    assert (p.beam_x, p.beam_y, p.pen_down) == (500, 600, True)
    p.step()
    rows = sink.all()
    assert len(rows) == 503
    ref = np.array(notes_dda_corrected(600.0, 500.0, 500.0, 500.0, math.pi / 2))
    assert len(ref) == 504
    np.testing.assert_allclose(rows[:, 0:2], ref[:-1], atol=1e-9)       # the beam path, step by step
    np.testing.assert_allclose(rows[:-1, 2:4], ref[1:-1], atol=1e-9)
    assert tuple(rows[-1, 2:4]) == (500.0, 600.0)                       # the last point, rounded
    r = np.hypot(ref[:, 0] - 500, ref[:, 1] - 500)
    assert r[0] == 100 and 0 < r[-1] - 100 < 0.25                       # grows by sqrt(1 + dA^2) a step
    # step k ends at floor(k * 32 cycles * 100 ns / 503) after the 4 fetch cycles
    t_start = 170 * 100
    k = np.arange(1, 504)
    np.testing.assert_array_equal(rows[:, 5], t_start + 400 + (k * 3200) // 503)
    assert rows[0, 4] == t_start + 400
    assert rows[0, 6] == KIND_VECTOR and (rows[1:, 6] == KIND_JOINED).all()


def test_the_sign_slip_of_the_notes_would_leave_the_circle():
    """With the notes' in-place ``y = y - (x - x0) dA`` the point does not turn about the centre."""
    x, y, d_a = 100.0, 0.0, 1 / 320
    for _ in range(503):
        x = x - y * d_a
        y = y - x * d_a
    z = arc_dda(-100, 0, 4096)
    assert abs(z[-1] - 100j) < 0.3                                     # ours: a quarter turn on
    assert math.hypot(x, y - 100) > 100                                 # theirs: turned the wrong way


def test_arc_step_count_follows_the_radius_and_the_counter_caps_it():
    assert len(arc_dda(-1, 0, 4096)) - 1 == 16                          # dA capped at 0.1: ceil(15.7)
    assert len(arc_dda(-10, -10, -8192)) - 1 == math.ceil(math.pi * 64)
    assert len(arc_dda(-30000, -30000, 32767)) - 1 == ARC_MAX_STEPS
    assert len(arc_dda(-100, 0, 0)) == 1                                 # no sweep: no steps


def test_a_cubic_bezier_of_known_control_points_is_exact_at_every_step():
    # 0000 MOVE_ABS 100, 100
    # 0003 BEZIER 4, 0, 300, 300, 300, 300, 0    P0 (100,100) P1 (100,400) P2 (400,400) P3 (400,100)
    #      4 steps; polygon path length: the 4 chords; cycles 7 + 4 set-up + ceil(L/5)
    # 000A HALT
    p, sink = single_pass(e("MOVE_ABS", 100, 100), e("BEZIER", 0, 300, 300, 300, 300, 0, imm=4), e("HALT"))
    p.step()
    cyc = p.step()
    p.step()
    rows = sink.all()
    ctrl = [(100, 100), (100, 400), (400, 400), (400, 100)]

    def bernstein(u):
        w = [(1 - u) ** 3, 3 * u * (1 - u) ** 2, 3 * u ** 2 * (1 - u), u ** 3]
        return tuple(sum(wi * c[j] for wi, c in zip(w, ctrl)) for j in (0, 1))

    want = [bernstein(Fraction(k, 4)) for k in range(5)]
    assert want[2] == (250, 325)
    got = [tuple(r[0:2]) for r in rows] + [tuple(rows[-1, 2:4])]
    assert got == [(float(x), float(y)) for x, y in want]
    length = sum(math.dist(want[k], want[k + 1]) for k in range(4))
    assert cyc == 11 + math.ceil(length / 5) == 11 + 118
    assert (p.beam_x, p.beam_y) == (400, 100)


def test_curves_through_the_segment_transformation_and_their_cost():
    # SET_TRANSFORM 2.0 x, 1.0 y: the arc DDA runs in display-file units, every point through the
    # matrix: a circle of radius 50 becomes an ellipse 100 wide; the multiplier adds 2 cycles
    p, sink = single_pass(e("SET_TRANSFORM", 8192, 0, 0, 4096, 0, 0), e("MOVE_ABS", 300, 500),
                          e("ARC", -50, 0, 8192), e("BEZIER", 0, 10, 10, 10, 10, 0, imm=2), e("HALT"))
    costs = [p.step() for _ in range(5)]
    rows = sink.all()
    n = math.ceil(math.pi * 160)
    arc = rows[:n]
    assert arc[:, 0].min() == pytest.approx(400, abs=1.5) and arc[:, 1].max() == pytest.approx(550, abs=0.8)
    # MOVE_ABS 300,500 lands at (600, 500); half a turn about 50 units to the left (100 on the
    # screen), the radius grown about half a unit by the DDA, ends at x = 399; the Bezier adds 2 x 10
    assert (p.beam_x, p.beam_y) == (399 + 20, 500)
    length = np.hypot(arc[:, 2] - arc[:, 0], arc[:, 3] - arc[:, 1]).sum()
    assert costs[2] == 4 + 2 + max(math.ceil(n / 16), math.ceil(length / 5 - 1e-9))
    assert costs[3] == 7 + 4 + 3 * 2 + math.ceil(np.hypot(rows[n:, 2] - rows[n:, 0],
                                                          rows[n:, 3] - rows[n:, 1]).sum() / 5 - 1e-9)


def test_a_dashed_arc_is_dashed_along_the_arc():
    p, sink = single_pass(e("SET_LINESTYLE", imm=1), e("MOVE_ABS", 600, 500), e("ARC", -100, 0, 16384),
                          e("HALT"))
    for _ in range(4):
        p.step()
    rows = sink.all()
    steps = len(arc_dda(-100, 0, 16384)) - 1
    assert 0.5 < len(rows) / steps < 0.7                                # dashes 24 on of every 40
    assert (rows[:, 8] == 0).all()                                      # handed on already dashed
    starts = rows[:, 6] == KIND_VECTOR
    assert starts.sum() == math.ceil(2 * math.pi * 100 / 40)            # one dash per period


def test_an_arc_in_sorted_colour_order_is_drawn_in_its_colour_pass():
    prog = [e("SET_COLOUR", imm=1), e("MOVE_ABS", 600, 500), e("ARC", -100, 0, 4096),
            e("SET_COLOUR", imm=0), e("LINE_ABS", 0, 0), e("END_FRAME"), e("JUMP", 0)]
    memory = DisplayMemory(256)
    memory.write(0, isa.words(*prog))
    from devices.beam_penetration import BEAM_PENETRATION_TIMING, BeamPenetrationCRT
    crt = BeamPenetrationCRT(128, 128)
    p = RandomScanProcessor(memory, crt, BEAM_PENETRATION_TIMING, colour_order="sorted")
    p.run_until(20_000_000)
    assert p.fault == 0 and p.frames >= 1
    img = crt.luminance()
    # the arc's top end (500, 600) is lit
    assert img[int((1023 - 600) * 128 / 1024), int(500 * 128 / 1024)].sum() > 0


# ------------------------------------------------------------------ where the beam is during a curve
def _chord_distance(x, y, a, b):
    """Distance of (x, y) from the straight line through a and b."""
    (ax, ay), (bx, by) = a, b
    return abs((bx - ax) * (y - ay) - (by - ay) * (x - ax)) / math.dist(a, b)


def test_during_an_arc_beam_at_is_on_the_circle_not_on_the_chord():
    # MOVE_ABS 600, 500 ends at 17,000 ns; the ARC's 4 fetch cycles blank the beam to 17,400,
    # its 503 steps run lit to 20,600 (step k ends at 17,400 + floor(k * 3200 / 503)); HALT
    p, _ = single_pass(e("MOVE_ABS", 600, 500), e("ARC", -100, 0, 4096), e("HALT"))
    p.step()
    p.step()
    t0, t1 = 17_400, 20_600
    assert [p.beam_at(t) for t in (17_000, 17_100, 17_399)] == [(600.0, 500.0, False)] * 3   # fetching
    ref = np.array(notes_dda_corrected(600.0, 500.0, 500.0, 500.0, math.pi / 2))
    # at the end of every step the beam is at that DDA point, to the bit of the generator's sums
    k = np.arange(503)
    at_steps = np.array([p.beam_at(int(t))[:2] for t in t0 + (k * 3200) // 503])
    np.testing.assert_allclose(at_steps, ref[:-1], atol=1e-9)
    # at every cycle boundary of the beam's 32 cycles: on the circle of radius 100 about (500, 500)
    # within the DDA's own error (the radius grows by sqrt(1 + dA^2) a step: under 0.25 unit over a
    # quarter turn; a chord of a 0.31-unit step sags 1e-4 inside), lit, and turning counter-clockwise
    cycles = [p.beam_at(t) for t in range(t0, t1, 100)]
    xy = np.array([c[:2] for c in cycles])
    r = np.hypot(xy[:, 0] - 500, xy[:, 1] - 500)
    assert all(c[2] for c in cycles)
    assert r.min() >= 100 - 1e-3 and r.max() < 100.25
    angle = np.arctan2(xy[:, 1] - 500, xy[:, 0] - 500)
    assert angle[0] == 0 and (np.diff(angle) > 0).all()
    # ... not on the chord from (600, 500) to (500, 600): half way round the arc bulges 29 units out
    mid = p.beam_at((t0 + t1) // 2)
    assert _chord_distance(mid[0], mid[1], (600, 500), (500, 600)) > 28
    # within a step, the beam is on that step's chord, a fraction of the way along
    ta, tb = t0 + (100 * 3200) // 503, t0 + (101 * 3200) // 503
    x, y, on = p.beam_at(ta + 2)
    f = 2 / (tb - ta)
    assert on and (x, y) == pytest.approx(tuple(ref[100] + (ref[101] - ref[100]) * f), abs=1e-9)
    # at the end: the end point, rounded to the beam register's whole units; blanked after
    assert p.beam_at(t1) == (500.0, 600.0, False)
    assert p.beam_at(t1 - 1)[2] and math.dist(p.beam_at(t1 - 1)[:2], (500, 600)) < 0.4
    assert p.beam_at(50_000) == (500.0, 600.0, False)


def test_beam_at_on_a_bezier_passes_through_its_exact_points():
    p, _ = single_pass(e("MOVE_ABS", 100, 100), e("BEZIER", 0, 300, 300, 300, 300, 0, imm=4), e("HALT"))
    p.step()
    cyc = p.step()
    start = p.busy_until_ns - cyc * 100
    t0, t1 = start + 11 * 100, p.busy_until_ns
    beam = (t1 - t0)
    pts = [p.beam_at(t0 + (k * beam) // 4) for k in range(5)]     # the ends of its 4 steps
    # the Bernstein form at u = k/4 of P0 (100,100) P1 (100,400) P2 (400,400) P3 (400,100), exactly
    assert [pt[:2] for pt in pts] == [(100.0, 100.0), (146.875, 268.75), (250.0, 325.0), (353.125, 268.75),
                                      (400.0, 100.0)]
    assert all(pt[2] for pt in pts[:4]) and not pts[4][2]
    # half way through step 1 the beam is half way along its chord, not on the P0-P3 chord (y = 100)
    x, y, on = p.beam_at(t0 + (beam // 4 + beam // 2) // 2)
    assert on and y > 250 and (x, y) == pytest.approx((198.4375, 296.875), abs=1.5)


def test_a_dashed_arc_moves_the_beam_along_the_arc_dark_in_the_gaps():
    # a full circle, dashed (24 units on of every 40): 16 dashes; the beam keeps to the circle in the
    # gaps, blanked, and is lit exactly while the rows handed to the tube are being drawn
    p, sink = single_pass(e("SET_LINESTYLE", imm=1), e("MOVE_ABS", 600, 500), e("ARC", -100, 0, 16384),
                          e("HALT"))
    for _ in range(3):
        p.step()
    rows = sink.all()
    t0, t1 = p._last_motion[:2]
    ts = np.arange(t0, t1, 10)
    beam = [p.beam_at(int(t)) for t in ts]
    lit = np.array([b[2] for b in beam])
    drawn = ((rows[:, 4][None, :] <= ts[:, None]) & (ts[:, None] < rows[:, 5][None, :])).any(axis=1)
    np.testing.assert_array_equal(lit, drawn)
    assert 0.5 < lit.mean() < 0.7 and (~lit).sum() > 100
    xy = np.array([b[:2] for b in beam])
    r = np.hypot(xy[:, 0] - 500, xy[:, 1] - 500)
    assert np.abs(r - 100).max() < 1.0             # a whole turn: the DDA's radius grows under 1 unit
    gaps = xy[~lit]
    assert np.ptp(gaps[:, 0]) > 190 and np.ptp(gaps[:, 1]) > 190      # the gaps are all the way round


def test_bulk_and_replayed_frames_put_the_beam_on_the_curve_where_one_at_a_time_does():
    """A segment body with an arc (dashed) and a Bezier, run in bulk and replayed, against the
    reference executor: ``beam_at`` at every 50 ns through both curves, frame after frame."""
    body = [e("MOVE_ABS", 600, 500), e("SET_LINESTYLE", imm=1), e("ARC", -100, 0, 6000),
            e("SET_LINESTYLE", imm=0), e("BEZIER", 0, 300, 300, 300, 300, 0, imm=9)]
    procs = []
    for bulk, replay in ((True, True), (False, True), (False, False)):
        memory = DisplayMemory(4096)
        memory.write(0, isa.words(e("CALL", 256), e("END_FRAME"), e("JUMP", 0)))
        memory.write(256, isa.words(*body, e("RETURN")))
        p = RandomScanProcessor(memory, CRT(64, 64, "P31"), bulk_execution=bulk, replay_frames=replay)
        p.BULK_MIN_INSTRUCTIONS = 1
        procs.append(p)
    bulk, replayed, ref = procs
    period = ref.timing.refresh_period_ns
    paths = {"bulk": 0, "replay": 0}
    for frame in range(4):
        for offset in range(17_500, 80_000, 2_500):          # inside the arc, then the Bezier
            t = frame * period + offset
            for p in procs:
                p.run_until(t)
            m = ref._last_motion
            assert len(m) == 8                              # a curve's record: with its path
            if len(bulk._last_motion) == 8 and bulk._runs:
                paths["replay" if bulk._replay is not None else "bulk"] += 1
            want = [ref.beam_at(int(u)) for u in range(m[0] - 200, m[1] + 200, 50)]
            for p in (bulk, replayed):
                assert p._last_motion[:7] == m[:7]
                assert [p.beam_at(int(u)) for u in range(m[0] - 200, m[1] + 200, 50)] == want
    assert paths["bulk"] and paths["replay"]
    assert replayed._traces and not ref._traces


# ------------------------------------------------------------------ every device, bulk and replay
_curve = st.one_of(
    st.tuples(st.integers(-200, 200), st.integers(-200, 200), st.integers(-20000, 20000))
      .map(lambda a: e("ARC", *a)),
    st.tuples(*[st.integers(-300, 300)] * 6, st.integers(0, 40)).map(lambda a: e("BEZIER", *a[:6], imm=a[6])),
)
_other = st.one_of(
    st.tuples(st.sampled_from(["MOVE_ABS", "LINE_ABS"]), st.integers(0, 1000), st.integers(0, 1000))
      .map(lambda a: e(*a)),
    st.tuples(st.integers(-100, 100), st.integers(-100, 100)).map(lambda a: e("LINE_REL", *a)),
    st.integers(0, 3).map(lambda v: e("SET_LINESTYLE", imm=v)),
    st.integers(0, 7).map(lambda v: e("SET_INTENSITY", imm=v)),
    st.just(e("TEXT", text="A")),
)


def _pair(body, xf):
    out = []
    for bulk in (True, False):
        memory = DisplayMemory(4096)
        top = ([e("SET_TRANSFORM", *xf)] if xf else []) + [e("CALL", 256), e("END_FRAME"), e("JUMP", 0)]
        memory.write(0, isa.words(*top))
        memory.write(256, isa.words(*body, e("RETURN")))
        crt = CRT(128, 128, "P31")
        p = RandomScanProcessor(memory, crt, bulk_execution=bulk, replay_frames=bulk)
        p.BULK_MIN_INSTRUCTIONS = 1
        out.append((p, crt))
    return out


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(body=st.lists(st.one_of(_curve, _other), min_size=2, max_size=12).filter(
           lambda b: any(w[0] >> 10 in (0x13, 0x14) for w in b)),
       xf=st.one_of(st.none(), st.tuples(*[st.integers(-6000, 6000)] * 4, st.integers(-50, 50),
                                         st.integers(-50, 50))),
       instants=st.lists(st.integers(1, 40_000_000), min_size=1, max_size=4))
def test_bulk_and_replay_run_curves_exactly_as_one_instruction_at_a_time(body, xf, instants):
    (fast, crt_fast), (slow, crt_slow) = _pair([e("MOVE_ABS", 500, 500)] + body, xf)
    for t in sorted(instants) + [60_000_000]:
        fast.run_until(t)
        slow.run_until(t)
        assert fast.state() == slow.state()
        assert (fast.cycles, fast.instructions, fast.frames, fast.busy_until_ns) == \
            (slow.cycles, slow.instructions, slow.frames, slow.busy_until_ns)
        assert fast.beam_at() == slow.beam_at()
        assert_same_beam_through_the_last_motion(fast, slow)
    assert fast._runs and fast._traces
    np.testing.assert_array_equal(crt_fast.luminance(), crt_slow.luminance())


def test_raster_and_storage_tube_draw_curves_through_the_same_executor():
    from emulator.machine import Machine
    prog = isa.words(e("MOVE_ABS", 612, 512), e("ARC", -100, 0, 16384), e("END_FRAME"), e("JUMP", 0))
    for device in ("random-scan", "dvst", "raster"):
        m = Machine(device=device, width=256, height=256)
        m.load(prog)
        m.run_frames(3)
        if device == "raster":                  # the frame buffer, through the renderer's viewport
            fb = m.board.framebuffer
            img = fb.pixels(fb.displayed).astype(np.float64)
            col0, row0, side = m.board.firmware.renderer.viewport
        else:
            img = np.asarray(m.screen, dtype=np.float64).sum(axis=2)
            col0, row0, side = 0, 0, img.shape[0]
        lit = np.argwhere(img > img.max() * 0.3)
        # every lit pixel lies on the circle of radius 100 units about (512, 512)
        ux = (lit[:, 1] - col0 + 0.5) * 1024 / side
        uy = 1023 - (lit[:, 0] - row0 + 0.5) * 1024 / side
        r = np.hypot(ux - 512, uy - 512)
        assert len(lit) > 50, device
        assert np.abs(r - 100).max() < 8, device
        assert np.ptp(ux) > 190 and np.ptp(uy) > 190, device          # all the way round


def test_an_arc_of_no_sweep_costs_its_words_and_draws_nothing_in_any_line_style():
    for style in (0, 1):
        p, sink = single_pass(e("SET_LINESTYLE", imm=style), e("MOVE_ABS", 10, 10), e("ARC", 0, 0, 0), e("HALT"))
        p.step()
        p.step()
        assert p.step() == 4 and (p.beam_x, p.beam_y) == (10, 10)
        p.step()
        assert len(sink.all()) == 0
