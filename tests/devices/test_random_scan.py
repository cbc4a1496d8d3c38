"""The random-scan display processor, as its manual would describe it.

Timing (``VectorTiming()`` defaults): one cycle is 100 ns; every word fetched
costs a cycle; the beam slews 5 screen units per cycle; a move adds 10 cycles
of settling; a POINT dwells 4 cycles; END_FRAME waits for the 60 Hz sync.
"""
import numpy as np
import pytest

from devices.crt import CRT
from devices.memory import DisplayMemory
from devices.random_scan import OPCODE, Fault, RandomScanProcessor, VectorTiming
from firmware import isa
from firmware.isa import encode as e


def processor(*program, size=1024, crt_px=256, **kw):
    memory = DisplayMemory(size)
    memory.write(0, isa.words(*program))
    crt = CRT(crt_px, crt_px, "P31")
    return RandomScanProcessor(memory, crt, **kw), memory, crt


def test_the_executor_dispatches_on_the_firmware_opcode_table():
    assert OPCODE == {m: op.code for m, op in isa.BY_MNEMONIC.items()}


def test_cycle_cost_of_each_instruction():
    # 0000 MOVE_ABS 100, 100     3 + ceil(141.4/5)=29 + settle 10  = 42
    # 0003 LINE_ABS 200, 100     3 + 100/5                         = 23
    # 0006 LINE_REL 0, 100       3 + 20                            = 23
    # 0009 POINT 200, 200        3 + 0 + 10 + dwell 4              = 17
    # 000C SET_INTENSITY 3                                         = 1
    # 000D NOP                                                     = 1
    # 000E SET_NAME 7                                              = 2
    # 0010 CALL 0x14                                               = 3
    # 0012 HALT                                                    = 1
    # 0013 NOP (skipped)
    # 0014 RETURN                                                  = 2
    p, _, _ = processor(e("MOVE_ABS", 100, 100), e("LINE_ABS", 200, 100), e("LINE_REL", 0, 100),
                        e("POINT", 200, 200), e("SET_INTENSITY", imm=3), e("NOP"), e("SET_NAME", 7),
                        e("CALL", 0x14), e("HALT"), e("NOP"), e("RETURN"))
    costs = [p.step() for _ in range(10)]
    assert costs == [42, 23, 23, 17, 1, 1, 2, 3, 2, 1]
    assert p.halted and p.fault == Fault.NONE
    assert p.cycles == sum(costs)
    assert p.time_ns == sum(costs) * 100
    assert (p.intensity, p.name, p.stack) == (3, 7, ())


def test_jump_and_transform_costs():
    # 0000 SET_TRANSFORM 2.0, 0, 0, 2.0, 10, 0   7 cycles
    # 0007 LINE_ABS 50, 0   -> (110, 0), from (0, 0): 3 + 2 (multiplier) + ceil(110/5) = 27
    # 000A JUMP 0x000A      2 cycles, forever
    p, _, _ = processor(e("SET_TRANSFORM", 8192, 0, 0, 8192, 10, 0), e("LINE_ABS", 50, 0), e("JUMP", 0x0A))
    assert [p.step(), p.step(), p.step(), p.step()] == [7, 27, 2, 2]
    assert (p.beam_x, p.beam_y, p.pc) == (110, 0, 0x0A)


def test_text_costs_its_strokes():
    # 'L' at size 0 (2 units per grid step) from the beam at (100, 100):
    # fetch 2, pen-up to (100, 116) 4, stroke down 12 units 3, stroke right 8 units 2, overhead 2 = 13
    p, _, _ = processor(e("MOVE_ABS", 100, 100), e("TEXT", text="L"), e("HALT"))
    p.step()
    assert p.step() == 13
    assert (p.beam_x, p.beam_y) == (112, 100)      # advanced one 12-unit character pitch


def test_beam_position_at_a_given_cycle():
    # MOVE_ABS 100,100 ends at cycle 42; LINE_ABS 200,100 fetches for 3 cycles and
    # then slews from cycle 45 to cycle 65: at cycle 55 the beam is half-way, lit.
    p, _, _ = processor(e("MOVE_ABS", 100, 100), e("LINE_ABS", 200, 100), e("HALT"))
    p.run_until(55 * 100)
    x, y, on = p.beam_at()
    assert (x, y, on) == (150.0, 100.0, True)
    p.run_until(65 * 100)
    assert p.beam_at() == (200.0, 100.0, False)
    # asked about the LINE's fetch cycles (42..45), the beam waits at the MOVE's end, blanked
    assert [p.beam_at(c * 100) for c in (42, 43, 44)] == [(100.0, 100.0, False)] * 3
    assert p.beam_at(45 * 100) == (100.0, 100.0, True)          # the slew begins, lit


def test_the_beam_lights_only_what_it_has_drawn_so_far():
    p, _, crt = processor(e("MOVE_ABS", 0, 512), e("LINE_ABS", 1000, 512), e("HALT"), crt_px=1024)
    move = 3 + 103 + 10          # ceil(hypot(0, 512)/5) = 103
    p.run_until((move + 3 + 100) * 100)      # half-way along the 200-cycle vector
    row = crt.luminance()[511]
    lit = np.flatnonzero(row > row.max() * 1e-3)
    assert lit.min() <= 1 and 495 <= lit.max() <= 505


def test_call_stack_overflow_is_a_fault_not_a_crash():
    # 0000 CALL 0   recursing: the ninth CALL overflows the 8-deep stack
    p, _, _ = processor(e("CALL", 0))
    p.run_until(10_000)
    assert p.halted and p.fault == Fault.STACK_OVERFLOW and p.fault_name == "stack overflow"
    assert len(p.stack) == 8
    assert p.instructions == 9


def test_return_with_an_empty_stack_underflows():
    p, _, _ = processor(e("RETURN"))
    p.run_until(1000)
    assert p.halted and p.fault == Fault.STACK_UNDERFLOW


def test_illegal_opcode_and_running_off_memory_are_faults():
    p, memory, _ = processor(e("NOP"))
    memory.write(0, [0x3F << 10])
    p.run_until(1000)
    assert p.fault == Fault.ILLEGAL_INSTRUCTION and p.pc == 0
    p2, _, _ = processor(e("MOVE_ABS", 1, 1), size=3)
    p2.run_until(100_000)
    assert p2.fault == Fault.ADDRESS and p2.pc == 3


def test_end_frame_waits_for_the_refresh_sync():
    p, _, _ = processor(e("LINE_ABS", 100, 0), e("END_FRAME"), e("JUMP", 0))
    p.run_until(10_000_000)
    assert p.waiting_sync and p.frames == 1
    p.run_until(VectorTiming().refresh_period_ns + 1)
    assert not p.waiting_sync
    p.run_until(5 * VectorTiming().refresh_period_ns)
    assert p.frames == 5
    assert p.refresh_hz == pytest.approx(60.0, abs=0.01)


def _vectors(n, seed=3):
    rng = np.random.default_rng(seed)
    prog = [e("MOVE_ABS", 512, 512)]
    for _ in range(n):
        prog.append(e("LINE_REL", int(rng.integers(-60, 61)), int(rng.integers(-60, 61))))
        prog.append(e("MOVE_ABS", int(rng.integers(100, 900)), int(rng.integers(100, 900))))
    return prog + [e("END_FRAME"), e("JUMP", 0)]


def test_a_long_display_file_refreshes_below_60_hz():
    """Slow vector generation: 2,500 scattered vectors take more than a 1/60 s period."""
    p, _, _ = processor(*_vectors(2500), size=16384, crt_px=128)
    p.run_until(10 * VectorTiming().refresh_period_ns)
    assert p.refresh_hz == pytest.approx(30.0, abs=0.01)       # every other line sync
    q, _, _ = processor(*_vectors(100), size=8192, crt_px=128)
    q.run_until(10 * VectorTiming().refresh_period_ns)
    assert q.refresh_hz == pytest.approx(60.0, abs=0.01)


def test_replayed_frames_are_exactly_the_executed_frames():
    """The frame-trace fast path must give the same cycles, registers and pixels as execution."""
    prog = _vectors(200) + []
    fast, _, crt_fast = processor(*prog, size=4096)
    slow, _, crt_slow = processor(*prog, size=4096, replay_frames=False)
    for t in (3_000_000, 16_000_000, 40_000_123, 100_000_000, 100_000_000, 170_000_001):
        fast.run_until(t)
        slow.run_until(t)
        assert fast.state() == slow.state()
        assert (fast.cycles, fast.instructions, fast.frames) == (slow.cycles, slow.instructions, slow.frames)
        assert fast.beam_at() == slow.beam_at()
    np.testing.assert_array_equal(crt_fast.luminance(), crt_slow.luminance())


def test_a_memory_write_mid_frame_takes_effect_at_once():
    prog = _vectors(300)
    fast, mem_fast, crt_fast = processor(*prog, size=4096)
    slow, mem_slow, crt_slow = processor(*prog, size=4096, replay_frames=False)
    for p in (fast, slow):
        p.run_until(3 * VectorTiming().refresh_period_ns + 2_000_000)
    for mem in (mem_fast, mem_slow):
        mem.write(1, [700, 700])        # the first MOVE_ABS now goes elsewhere
    for p in (fast, slow):
        p.run_until(6 * VectorTiming().refresh_period_ns)
    assert fast.state() == slow.state() and fast.cycles == slow.cycles
    np.testing.assert_array_equal(crt_fast.luminance(), crt_slow.luminance())


def test_blinking_vectors_are_dark_in_the_off_half_of_the_blink_period():
    p, _, crt = processor(e("SET_BLINK", imm=1), e("MOVE_ABS", 0, 500), e("LINE_ABS", 1000, 500),
                          e("END_FRAME"), e("JUMP", 0))
    period = VectorTiming().refresh_period_ns
    p.run_until(5 * period + 500_000)       # 0.5 ms after a refresh in the on half (t < 0.25 s)
    on = crt.luminance().max()
    p.run_until(20 * period + 500_000)      # the same instant of a refresh in the off half (1/3 s)
    off = crt.luminance().max()
    assert on > 0 and off < 1e-3 * on


def test_dashed_lines_light_part_of_their_length():
    def lit(style):
        p, _, crt = processor(e("SET_LINESTYLE", imm=style), e("MOVE_ABS", 0, 512),
                              e("LINE_ABS", 1000, 512), e("HALT"), crt_px=1024)
        p.run_until(1_000_000)
        row = crt.luminance()[511]
        return int((row > 0.5 * row.max()).sum())
    solid, dashed, dotted = lit(0), lit(1), lit(2)
    assert solid > 990
    assert dashed == pytest.approx(solid * 24 / 40, rel=0.05)
    assert dotted == pytest.approx(solid * 4 / 16, rel=0.1)


def test_time_never_runs_backwards():
    p, _, _ = processor(e("HALT"))
    p.run_until(1000)
    with pytest.raises(ValueError):
        p.run_until(999)


# ---------------------------------------------------------------- bulk execution
# Straight runs of drawing instructions (a segment body between CALL and RETURN) are
# executed with numpy, all at once; the one-instruction-at-a-time executor
# (``bulk_execution=False``) is the reference they must match bit for bit.

from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from devices.beam_penetration import BEAM_PENETRATION_TIMING, BeamPenetrationCRT  # noqa: E402

_coord = st.integers(-100, 1100)
_delta = st.integers(-300, 300)
_straight = st.one_of(
    st.tuples(st.sampled_from(["MOVE_ABS", "LINE_ABS", "POINT"]), _coord, _coord).map(lambda a: e(*a)),
    st.tuples(st.sampled_from(["MOVE_REL", "LINE_REL"]), _delta, _delta).map(lambda a: e(*a)),
    st.text(st.characters(min_codepoint=0x20, max_codepoint=0x7E), max_size=6).map(lambda s: e("TEXT", text=s)),
    st.integers(0, 7).map(lambda v: e("SET_INTENSITY", imm=v)),
    st.integers(0, 3).map(lambda v: e("SET_LINESTYLE", imm=v)),
    st.integers(0, 3).map(lambda v: e("SET_CHARSIZE", imm=v)),
    st.integers(0, 3).map(lambda v: e("SET_COLOUR", imm=v)),
    st.just(e("NOP")),
)
_transform = st.one_of(st.none(), st.tuples(*[st.integers(-6000, 6000)] * 4, st.integers(-300, 300),
                                            st.integers(-300, 300)))


def _segmented(bodies, transforms):
    """Refresh program CALLing each body (after SET_TRANSFORM, if given), then the bodies + RETURN."""
    top, seg, addr = [], [], 64 * len(bodies) + 8
    for body, xf in zip(bodies, transforms):
        if xf is not None:
            top.append(e("SET_TRANSFORM", *xf))
        top.append(e("CALL", addr))
        code = isa.words(*body, e("RETURN"))
        seg.append((addr, code))
        addr += len(code)
    return isa.words(*top, e("END_FRAME"), e("JUMP", 0)), seg


def _pair(bodies, transforms, timing=VectorTiming(), tube=lambda: CRT(128, 128, "P31")):
    """The same display file in a bulk processor (every run of 1+ instructions in bulk, frames
    replayed) and in the reference processor (one instruction at a time, no replay)."""
    top, segs = _segmented(bodies, transforms)
    out = []
    for bulk in (True, False):
        memory = DisplayMemory(8192)
        memory.write(0, top)
        for addr, code in segs:
            memory.write(addr, code)
        crt = tube()
        p = RandomScanProcessor(memory, crt, timing, bulk_execution=bulk, replay_frames=bulk)
        p.BULK_MIN_INSTRUCTIONS = 1
        out.append((p, memory, crt))
    return out


def _assert_same(fast, slow):
    assert fast.state() == slow.state()
    assert (fast.cycles, fast.instructions, fast.frames, fast.colour_switches, fast.busy_until_ns) == \
        (slow.cycles, slow.instructions, slow.frames, slow.colour_switches, slow.busy_until_ns)
    assert fast.beam_at() == slow.beam_at()
    assert_same_beam_through_the_last_motion(fast, slow)


def assert_same_beam_through_the_last_motion(fast, slow, n=16):
    """``beam_at`` the same at ``n`` + 2 instants from before the last beam motion to after it (on a
    curve's path, if it is a curve: bulk and replayed records carry the path as executed ones do)."""
    m = slow._last_motion
    if m is None:
        assert fast._last_motion is None
        return
    assert fast._last_motion[:7] == m[:7] and len(fast._last_motion) == len(m)
    for t in np.linspace(m[0] - 150, m[1] + 150, n + 2).astype(np.int64).tolist():
        assert fast.beam_at(t) == slow.beam_at(t), t


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(bodies=st.lists(st.lists(_straight, min_size=1, max_size=25), min_size=1, max_size=3),
       transforms=st.lists(_transform, min_size=3, max_size=3),
       instants=st.lists(st.integers(1, 40_000_000), min_size=1, max_size=5),
       colour_settle=st.sampled_from([0, 37]))
def test_bulk_execution_matches_one_instruction_at_a_time(bodies, transforms, instants, colour_settle):
    """Cycles, counters, registers, the beam at every instant asked for, and the tube's
    light are the same to the last bit, with and without a segment transformation."""
    timing = VectorTiming(colour_settle_cycles=colour_settle)
    (fast, _, crt_fast), (slow, _, crt_slow) = _pair(bodies, transforms, timing)
    for t in sorted(instants) + [45_000_000]:
        fast.run_until(t)
        slow.run_until(t)
        _assert_same(fast, slow)
    assert fast._runs, "the bulk executor was used"
    np.testing.assert_array_equal(crt_fast.luminance(), crt_slow.luminance())


def _long_segment(n=60, seed=5, curves=False):
    rng = np.random.default_rng(seed)
    body = [e("SET_INTENSITY", imm=5), e("MOVE_ABS", 100, 100)]
    for i in range(n):
        body.append(e("LINE_ABS", int(rng.integers(0, 1024)), int(rng.integers(0, 1024))) if i % 3
                    else e("LINE_REL", int(rng.integers(-80, 81)), int(rng.integers(-80, 81))))
        if curves and i % 7 == 3:
            body.append(e("ARC", int(rng.integers(-90, 91)), int(rng.integers(-90, 91)), int(rng.integers(-9000, 9000)))
                        if i % 2 else e("BEZIER", *(int(v) for v in rng.integers(-200, 201, 6)),
                                        imm=int(rng.integers(1, 30))))
        if i % 17 == 5:
            body += [e("SET_LINESTYLE", imm=i % 4), e("TEXT", text="AB"), e("SET_COLOUR", imm=i % 4)]
    return body


def test_registers_and_beam_inside_a_bulk_run_are_exact_at_every_instant():
    """Stopped at any instant inside a run, the processor shows the registers and the beam of
    the instruction in progress, exactly as when executing one instruction at a time."""
    (fast, _, crt_fast), (slow, _, crt_slow) = _pair([_long_segment(curves=True)],
                                                     [(4096, 300, -200, 4096, 20, 10)])
    curves = 0
    for t in range(2_000, 400_000, 7_919):
        fast.run_until(t)
        slow.run_until(t)
        _assert_same(fast, slow)
        assert fast.beam_at(t - 333) == slow.beam_at(t - 333)
        curves += len(slow._last_motion) == 8
    assert curves >= 3                  # stopped inside or just after an ARC or BEZIER (4 of 50 stops)
    np.testing.assert_array_equal(crt_fast.luminance(), crt_slow.luminance())


def test_a_memory_write_inside_a_bulk_run_takes_effect_from_the_next_instruction():
    """A write while the processor is in the middle of a segment body changes what it draws
    from the next instruction fetched; instructions already executed stand."""
    for frame_offset in (0, 3 * VectorTiming().refresh_period_ns):   # while executing, while replaying
        (fast, mem_fast, crt_fast), (slow, mem_slow, crt_slow) = _pair([_long_segment()], [None])
        t = frame_offset + 150_000
        for p in (fast, slow):
            p.run_until(t)
        _assert_same(fast, slow)
        pc = fast.pc
        for mem in (mem_fast, mem_slow):
            mem.write(pc + 1, [900, 40])         # the operands of the next instruction (a coordinate one or not)
            mem.write(pc + 30, [e("LINE_ABS", 10, 1000)[0]])   # and an opcode further along the run
        for t2 in (t + 1, t + 20_000, t + 300_000, frame_offset + 40_000_000):
            fast.run_until(t2)
            slow.run_until(t2)
            _assert_same(fast, slow)
        np.testing.assert_array_equal(crt_fast.luminance(), crt_slow.luminance())


@pytest.mark.parametrize("single_pass", [False, True])
def test_bulk_runs_on_a_beam_penetration_tube_switch_colours_like_the_reference(single_pass):
    tube = lambda: BeamPenetrationCRT(128, 128)      # noqa: E731
    (fast, _, crt_fast), (slow, _, crt_slow) = _pair([_long_segment(90, seed=9)], [None],
                                                     BEAM_PENETRATION_TIMING, tube)
    for p in (fast, slow):
        p.single_pass = single_pass
        p.replay_frames = p.replay_frames and not single_pass
    for t in (123_456, 5_000_000, 50_000_000):
        fast.run_until(t)
        slow.run_until(t)
        _assert_same(fast, slow)
    # SET_COLOUR 1, 2, 3, 0, 1 in the body: 5 voltage changes in the first pass, 4 in each later
    # one (it starts at 1 already); single pass: one pass, then the processor stops
    assert fast.colour_switches == 5 + 4 * (fast.frames - 1) and fast.halted == single_pass
    np.testing.assert_array_equal(crt_fast.image(), crt_slow.image())


def test_segments_called_in_a_new_order_draw_exactly_as_executed_afresh():
    """A new refresh program calling the same segment bodies in another order (a priority change):
    the bodies' work is re-used at its new times, and matches the reference to the bit."""
    bodies = [_long_segment(40, seed=s) for s in (1, 2, 3)]
    (fast, mem_fast, crt_fast), (slow, mem_slow, crt_slow) = _pair(bodies, [None, (4096, 0, 0, 4096, 7, -3), None])
    period = VectorTiming().refresh_period_ns
    for p in (fast, slow):
        p.run_until(2 * period + 1)
    top, segs = _segmented(bodies, [None, (4096, 0, 0, 4096, 7, -3), None])
    calls = [i for i in range(0, len(top) - 3) if top[i] >> 10 == OPCODE["CALL"]]
    reordered = list(top)
    reordered[calls[0] + 1], reordered[calls[-1] + 1] = top[calls[-1] + 1], top[calls[0] + 1]
    for mem in (mem_fast, mem_slow):
        mem.write(0, reordered)
    for t in (2 * period + 200_000, 3 * period + 123_457, 6 * period + 5):
        fast.run_until(t)
        slow.run_until(t)
        _assert_same(fast, slow)
    np.testing.assert_array_equal(crt_fast.luminance(), crt_slow.luminance())


# ---------------------------------------------------------------- the light pen
# A photocell in the pen sees the phosphor flash when the beam passes under it; the
# processor then latches its name register (loaded by SET_NAME before each segment:
# the segment's name if it is detectable, else 0), the beam position and the address
# of the instruction drawing.  Only a nonzero name register can be picked.

def _pen_display(name=7, blink=0, **kw):
    """SET_NAME name ; [SET_BLINK] ; CALL 100 ; END_FRAME ; JUMP 0 -- the body at 100:
    MOVE_ABS 100,500 ; LINE_ABS 900,500 ; RETURN."""
    top = [e("SET_NAME", name)] + ([e("SET_BLINK", imm=1)] if blink else []) + \
          [e("CALL", 100), e("END_FRAME"), e("JUMP", 0)]
    p, memory, crt = processor(*top, **kw)
    memory.write(100, isa.words(e("MOVE_ABS", 100, 500), e("LINE_ABS", 900, 500), e("RETURN")))
    return p


def test_the_pen_latches_the_segment_name_when_the_beam_passes_under_it():
    """First frame: SET_NAME 0-200 ns, CALL 200-500 ns, MOVE_ABS from (0,0) to (100,500):
    3 + ceil(509.9 / 5) + 10 = 115 cycles, 500-12,000 ns; LINE_ABS fetches 3 cycles and
    slews 800 units in 160 cycles, 12,300-28,300 ns.  A pen of 6 units' aperture at
    (500, 500) sees the beam enter at x = 494, 394/800 of the way: t = 12,300 + 7,880 ns."""
    p = _pen_display(name=7)
    p.light_pen = (500, 500)
    p.run_until(1_000_000)
    assert p.pen_hits == 1
    t, name, x, y = p.pen_hit
    assert name == 7 and 12_300 <= t <= 28_300
    assert abs(t - 20_180) <= 40 and x == pytest.approx(494, abs=0.1) and y == pytest.approx(500)
    assert p.pen_hit_address == 103                  # the LINE_ABS at 103 was drawing
    p.run_until(3 * VectorTiming().refresh_period_ns + 1_000_000)
    assert p.pen_hits == 4 and p.pen_hit[0] > 3 * VectorTiming().refresh_period_ns   # once a frame


def test_an_undetectable_segment_or_empty_space_is_never_picked():
    undetectable = _pen_display(name=0)
    undetectable.light_pen = (500, 500)
    elsewhere = _pen_display(name=7)
    elsewhere.light_pen = (500, 520)                 # 20 units above the vector
    lifted = _pen_display(name=7)
    for p in (undetectable, elsewhere, lifted):
        p.run_until(5 * VectorTiming().refresh_period_ns)
        assert p.pen_hits == 0 and p.pen_hit is None


def test_a_coarse_tube_leaves_no_holes_between_beam_samples():
    """On a 64-pixel tube the samples lie 16 units apart, more than the 12-unit aperture;
    the beam still passes continuously under the pen between two of them."""
    for x in range(480, 520, 3):
        p = _pen_display(name=7, crt_px=64)
        p.light_pen = (x, 503)
        p.run_until(1_000_000)
        # the beam enters the aperture where it is 6 units from the pen: x - sqrt(36 - 9)
        assert p.pen_hits == 1 and p.pen_hit[2] == pytest.approx(x - 27 ** 0.5, abs=0.01)


def test_a_blinking_segment_in_its_dark_half_is_not_seen():
    """Highlighting blinks at 2 Hz, lit for the first 250 ms of each 500 ms: the pen sees
    the 15 frames of the lit half (syncs 0 .. 14 start before 250 ms) and none of the dark."""
    p = _pen_display(name=7, blink=1)
    p.light_pen = (500, 500)
    p.run_until(249_000_000)
    assert p.pen_hits == 15
    p.run_until(499_000_000)
    assert p.pen_hits == 15
    p.run_until(520_000_000)
    assert p.pen_hits == 17 and p.pen_hit[0] > 500_000_000


def test_replayed_bulk_and_one_at_a_time_frames_give_the_same_pen_hits():
    body = _long_segment(80, seed=3)
    top = isa.words(e("SET_NAME", 9), e("CALL", 64), e("END_FRAME"), e("JUMP", 0))
    seen = []
    for bulk, replay in ((True, True), (True, False), (False, False)):
        memory = DisplayMemory(4096)
        memory.write(0, top)
        memory.write(64, isa.words(*body, e("RETURN")))
        p = RandomScanProcessor(memory, CRT(128, 128, "P31"), bulk_execution=bulk, replay_frames=replay)
        p.BULK_MIN_INSTRUCTIONS = 1
        p.light_pen = (512, 512)
        hits = []
        for t in range(1, 12):
            p.run_until(t * 7_000_000 + 123)
            hits.append((p.pen_hits, p.pen_hit, p.pen_hit_address))
        seen.append(hits)
    assert seen[0][-1][0] >= 5, "the pen sees the segment every frame"
    assert seen[0] == seen[1] == seen[2]


def test_the_latch_holds_the_first_detection_after_it_is_armed():
    p = _pen_display(name=7)
    p.light_pen = (500, 500)
    period = VectorTiming().refresh_period_ns
    p.run_until(period + 100_000)                   # two frames seen
    p.arm_pen()
    assert p.pen_latch is None
    p.run_until(5 * period)
    t, name, x, y, address = p.pen_latch
    assert name == 7 and address == 103 and 2 * period < t < 2 * period + 100_000
    assert p.pen_hits == 5 and p.pen_hit[0] > 4 * period   # the latch keeps the first, pen_hit the latest
    p.light_pen = None                               # lifted: nothing more is seen
    p.run_until(8 * period)
    assert p.pen_hits == 5
    with pytest.raises(ValueError):
        p.light_pen = (float("nan"), 3)


# ---------------------------------------------------------------- decoding by the table
def test_an_immediate_the_table_does_not_allow_is_an_illegal_instruction():
    """The executor decodes as ``devices.isa.DISPLAY_ISA`` says: NOP has no immediate, so the
    word 0x0001 (NOP with immediate 1) faults, 1 cycle, PC unchanged -- as the disassembler
    calls it illegal; SET_BLINK takes 0..1, so SET_BLINK 2 (0x2C02) faults too."""
    for word in (0x0001, (isa.SET_BLINK.code << 10) | 2):
        p, memory, _ = processor(e("HALT"))
        memory.write(0, [word])
        with pytest.raises(isa.ISAError):
            isa.decode_at(memory.words, 0)
        assert p.step() == 1
        assert p.fault == Fault.ILLEGAL_INSTRUCTION and p.pc == 0


def test_words_fetched_counts_every_word_of_every_instruction_executed():
    # 0000 CALL 6 (2 words) / 0002 END_FRAME (1) / 0003 JUMP 0 (2) / 0005 NOP
    # 0006 MOVE_ABS (3) / LINE_ABS (3) x 10 / TEXT "HI" (2) / RETURN (1): 14 + 3 per frame
    body = [e("MOVE_ABS", 0, 0)] + [e("LINE_ABS", 50 * i, 40) for i in range(10)] + [e("TEXT", text="HI"),
                                                                                     e("RETURN")]
    per_frame = 2 + 1 + 2 + 3 + 30 + 2 + 1
    for bulk in (True, False):
        p, memory, _ = processor(e("CALL", 6), e("END_FRAME"), e("JUMP", 0), e("NOP"), *body,
                                 bulk_execution=bulk, replay_frames=bulk)
        p.run_until(int(4.5 * VectorTiming().refresh_period_ns))    # frames 2..4 are replayed
        assert p.frames == 5 and p.words_fetched == 5 * per_frame - 2   # the 5th JUMP is still to come


class _Sink:
    """A VectorSink that keeps what it is handed."""

    def __init__(self):
        self.rows = []

    def advance_to(self, t_ns):
        pass

    def vectors(self, rows):
        self.rows.append(rows.copy())


def test_a_sink_is_handed_vectors_dots_and_strokes_with_the_registers_in_force():
    """MOVE_ABS 100,100 / LINE_ABS 200,100 / SET_COLOUR 3 / LINE_REL 0,50 / POINT 10,10 /
    LINE_ABS 20,20 / TEXT "I" / END_FRAME: the second vector continues the first (joined),
    the one after the dot does not; the character's strokes are KIND_STROKE."""
    from devices import chargen
    from devices.random_scan import KIND_DOT, KIND_JOINED, KIND_STROKE, KIND_VECTOR
    for bulk in (True, False):
        memory = DisplayMemory(256)
        memory.write(0, isa.words(e("MOVE_ABS", 100, 100), e("LINE_ABS", 200, 100), e("SET_COLOUR", imm=3),
                                  e("LINE_REL", 0, 50), e("POINT", 10, 10), e("LINE_ABS", 20, 20),
                                  e("TEXT", text="I"), e("END_FRAME")))
        sink = _Sink()
        p = RandomScanProcessor(memory, None, single_pass=True, sink=sink, bulk_execution=bulk)
        p.BULK_MIN_INSTRUCTIONS = 1
        assert p.run_pass() and p.frames == 1 and p.vector_sink
        rows = np.vstack(sink.rows)
        kinds = rows[:, 6].astype(int).tolist()
        n_strokes = int(chargen.STROKE_COUNT[ord("I")])
        assert kinds == [KIND_VECTOR, KIND_JOINED, KIND_DOT, KIND_VECTOR] + [KIND_STROKE] * n_strokes
        assert rows[:4, :4].tolist() == [[100, 100, 200, 100], [200, 100, 200, 150], [10, 10, 10, 10],
                                         [10, 10, 20, 20]]
        assert rows[:, 10].tolist() == [0] + [3] * (3 + n_strokes)          # colour register
        assert rows[:, 12].tolist()[:4] == [3, 7, 10, 13]                    # instruction addresses
        assert (rows[1:, 4] >= rows[:-1, 5]).all()                           # in drawing order


def test_a_colour_table_bounds_set_colour_and_a_looping_pass_is_reported():
    memory = DisplayMemory(64)
    memory.write(0, isa.words(*[e("NOP")] * 9, e("SET_COLOUR", imm=8), e("END_FRAME")))
    for bulk in (True, False):
        p = RandomScanProcessor(memory, None, single_pass=True, sink=_Sink(), colour_entries=8,
                                bulk_execution=bulk)
        assert p.run_pass()
        assert p.fault == Fault.COLOUR_INDEX and p.pc == 9 and p.fault_name == "colour index outside the colour table"
    memory.write(0, isa.words(e("JUMP", 0)))
    p = RandomScanProcessor(memory, None, single_pass=True, sink=_Sink())
    assert not p.run_pass(max_instructions=100) and p.instructions == 100 and not p.halted


def test_a_replayed_frame_of_many_batches_is_the_executed_frame_to_the_last_bit():
    """A replayed frame's samples are made once and handed to the tube in time slices ordered by
    band of rows (so that its scatter walks memory in order): each pixel still adds its samples
    in time order, so the light is the executed frame's exactly, at any instant, mid-frame too."""
    prog = _vectors(400, seed=8)
    fast, _, crt_fast = processor(*prog, size=4096)
    slow, _, crt_slow = processor(*prog, size=4096, replay_frames=False)
    for p in (fast, slow):
        p.SAMPLE_BATCH = 2048                   # many slices a frame (the batch of a 1024 tube is 256 k)
    period = VectorTiming().refresh_period_ns
    for t in (2 * period + 3_000_001, 4 * period + 9_999_999, 6 * period, 6 * period + 123_457):
        fast.run_until(t)
        slow.run_until(t)
        assert fast.state() == slow.state()
        np.testing.assert_array_equal(crt_fast.luminance(), crt_slow.luminance())
    slices = [c for tr in fast._traces.values() if tr.banded for c in tr.samples]
    assert len(slices) > 1 and all(type(c).__name__ == "BandedSlice" for c in slices)    # it was replayed
