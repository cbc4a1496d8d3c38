"""Waveform traces (emulator/trace.py): a VCD of the display hardware, read back and checked cycle by cycle.

Every trace here is written by the emulator (``pyvcd``) and read back with an
independent reader (``vcdvcd``); what it says is checked against a second
machine driven one ``step()`` at a time: the instant each instruction begins,
its address, where the beam is at every cycle boundary, when it is lit.
"""
from __future__ import annotations

import math
import re
from bisect import bisect_right
from pathlib import Path

import pytest

from emulator.__main__ import main
from emulator.machine import Machine
from emulator.trace import read_vcd
from tools.asm import assemble

vcdvcd = pytest.importorskip("vcdvcd")

README = Path(__file__).resolve().parents[2] / "README.md"
SQUARE_ASM = re.search(r"```\n(; a square.*?)```", README.read_text(), flags=re.S).group(1)
SQUARE = assemble(SQUARE_ASM)
CYCLE_NS = 100                                   # the display processor's 10 MHz clock
DP = "afterglow.random_scan.display_processor."


def read_back(path, scope=DP) -> dict[str, list[tuple[int, float]]]:
    """The trace as vcdvcd reads it: signal -> [(t, value)], vectors as ints, reals as floats."""
    v = vcdvcd.VCDVCD(str(path))
    out = {}
    for full in v.signals:
        if full.startswith(scope):
            kind = v[full].var_type
            conv = float if kind == "real" else (lambda s: int(s, 2))
            out[full[len(scope):]] = [(int(t), conv(x)) for t, x in v[full].tv]
    return out


def value_at(changes, t):
    """A VCD signal's value at ``t``: the last change at or before it."""
    i = bisect_right([c[0] for c in changes], t) - 1
    return changes[i][1]


def stepped(words, until_ns, **machine_kw):
    """Step a fresh machine through ``words`` up to ``until_ns``: per instruction (start, pc, end),
    and the beam (x, y, on) at every cycle boundary of every instruction, as ``beam_at`` says."""
    m = Machine(width=64, height=64, **machine_kw)
    m.load(words)
    p = m.processor
    instructions, beam = [], {}
    while True:
        period = p.timing.refresh_period_ns
        start = -(-p.busy_until_ns // period) * period if p.waiting_sync else p.busy_until_ns
        if start > until_ns:
            return m, instructions, beam
        pc = p.pc
        cycles = m.step()
        end = start + cycles * CYCLE_NS
        assert m.time_ns == end
        instructions.append((start, pc, end))
        for t in range(start, end, CYCLE_NS):
            beam[t] = p.beam_at(t)


def test_the_readme_square_traced_by_the_cli_matches_step_cycle_for_cycle(tmp_path):
    """`afterglow trace square.asm --from-ns 0 --to-ns 40000000 -o square.vcd`: two frames and a bit."""
    src = tmp_path / "square.asm"
    src.write_text(SQUARE_ASM)
    out = tmp_path / "square.vcd"
    assert main(["trace", str(src), "--device", "random-scan", "--from-ns", "0", "--to-ns", "40000000",
                 "-o", str(out)]) == 0
    sig = read_back(out)
    _, instructions, beam = stepped(SQUARE, 40_000_000)

    # the PC changes at the first cycle of every instruction, to that instruction's address
    assert sig["pc"] == [(t, pc) for t, pc, _ in instructions]
    # (and every instruction shows, even one at the same address as the last: the counter)
    assert [t for t, _ in sig["instructions"]] == [t for t, _, _ in instructions]
    assert [n for _, n in sig["instructions"]] == list(range(1, len(instructions) + 1))
    # the first frame: SET_INTENSITY 1 cycle, MOVE_ABS 42, four LINE_REL 163, TEXT 98, END_FRAME 1 ...
    assert [end - start for start, _, end in instructions[:9]] == [1 * CYCLE_NS, 42 * CYCLE_NS] + \
        [163 * CYCLE_NS] * 4 + [98 * CYCLE_NS, CYCLE_NS, 2 * CYCLE_NS]
    # ... then the JUMP back waits for the sync, which comes at 1/60 s
    assert instructions[8][0] == 16_666_700

    # the beam: at every cycle boundary of every instruction, where beam_at puts it and lit as
    # beam_at says (blanked in a vector's three fetch cycles, where it waits at its start point)
    lines = [start for start, pc, _ in instructions if SQUARE[pc] >> 10 == 0x06]
    texts = [start for start, pc, _ in instructions if SQUARE[pc] >> 10 == 0x08]
    fetching = {t + k * CYCLE_NS for t in lines for k in range(3)}
    assert fetching and not any(beam[t][2] for t in fetching if t in beam)
    for t, (x, y, on) in beam.items():
        assert value_at(sig["beam_x"], t) == pytest.approx(x, abs=1e-9), t
        assert value_at(sig["beam_y"], t) == pytest.approx(y, abs=1e-9), t
        assert value_at(sig["beam_on"], t) == int(on), t
    # lit for exactly the four sides and the text, each frame: from the end of each LINE_REL's
    # fetch to its end, and for the whole TEXT instruction (not resolved stroke by stroke)
    on = [(t0, t1) for (t0, v), (t1, _) in zip(sig["beam_on"][1::2], sig["beam_on"][2::2])]
    assert on == sorted([(t + 3 * CYCLE_NS, t + 163 * CYCLE_NS) for t in lines] +
                        [(t, t + 98 * CYCLE_NS) for t in texts])

    # END_FRAME's wait, and the line clock's one-cycle ticks every 16,666,700 ns
    waits = [t for t, v in sig["waiting_sync"] if v == 1]
    assert waits == [end for start, pc, end in instructions if SQUARE[pc] >> 10 == 0x02]
    assert sig["refresh_sync"] == [(0, 1), (100, 0), (16_666_700, 1), (16_666_800, 0),
                                   (33_333_400, 1), (33_333_500, 0)]


def test_a_window_later_in_time_starts_with_the_values_then(tmp_path):
    """From 16.70 ms to 16.75 ms: the first frame runs at full speed, the dump starts mid-vector."""
    m = Machine(width=64, height=64)
    m.load(SQUARE)
    m.trace(tmp_path / "w.vcd", from_ns=16_700_000, to_ns=16_750_000)
    sig = read_back(tmp_path / "w.vcd")
    _, instructions, beam = stepped(SQUARE, 16_750_000)
    assert sig["pc"][0][0] == 16_700_000
    inside = [(t, pc) for t, pc, _ in instructions if 16_700_000 < t <= 16_750_000]
    assert sig["pc"][1:] == inside
    current = max(i for i in instructions if i[0] <= 16_700_000)
    assert sig["pc"][0] == (16_700_000, current[1])         # the instruction under way at from_ns
    t0 = 16_700_000
    assert sig["beam_x"][0] == (t0, pytest.approx(beam[t0][0]))
    assert m.time_ns == 16_750_000


def test_registers_change_at_the_end_of_the_instruction_that_loads_them(tmp_path):
    # 0000  SET_NAME 5          2 cycles
    # 0002  SET_BLINK 1         1
    # 0003  CALL 0007           3: stack depth 1
    # 0005  SET_COLOUR 3        1
    # 0006  HALT                1
    # 0007  RETURN              2: stack depth 0
    words = [0x3C00, 5, 0x2C01, 0x3400, 7, 0x4403, 0x0400, 0x3800]
    m = Machine(width=64, height=64)
    m.load(words)
    m.trace(tmp_path / "r.vcd", 0, 2_000)
    sig = read_back(tmp_path / "r.vcd")
    assert sig["pc"] == [(0, 0), (200, 2), (300, 3), (600, 7), (800, 5), (900, 6)]
    assert sig["name"] == [(0, 0), (200, 5)]
    assert sig["blink"] == [(0, 0), (300, 1)]
    assert sig["stack_depth"] == [(0, 0), (600, 1), (800, 0)]
    assert sig["colour"] == [(0, 0), (900, 3)]
    assert m.processor.halted


def test_the_light_pen_pulse_is_at_the_instant_it_latches(tmp_path):
    # 0000  SET_NAME 9 ; 0002  MOVE_ABS 100, 500 ; 0005  LINE_ABS 900, 500 ; 0008  END_FRAME ; 0009  JUMP 0
    words = [0x3C00, 9, 0x0C00, 100, 500, 0x1000, 900, 500, 0x0800, 0x3000, 0]
    m = Machine(width=64, height=64)
    m.load(words)
    m.set_pen(500, 500)
    m.trace(tmp_path / "p.vcd", 0, 30_000_000)
    sig = read_back(tmp_path / "p.vcd")
    reference = Machine(width=64, height=64)
    reference.load(words)
    reference.set_pen(500, 500)
    for _ in range(4):
        reference.step()
    t_hit = reference.pen_hit[0]
    # LINE_ABS lights the beam at 12,000 ns (SET_NAME 2 cycles, MOVE_ABS 3 + 102 + 10, 3 fetches)
    # and sweeps at 5 units a cycle: it reaches x = 500 at 20,000 ns, the pen's 6-unit aperture before
    assert 19_000 < t_hit <= 20_000
    assert sig["pen_hit"][:3] == [(0, 0), (t_hit, 1), (t_hit + CYCLE_NS, 0)]
    assert len([1 for _, v in sig["pen_hit"] if v]) == 2      # once per refresh


def test_a_raster_trace_shows_scan_lines_pixel_clock_enable_and_the_buffer_swap(tmp_path):
    m = Machine(device="raster")
    with m.at_sync() as store:                 # a change: rendered into the hidden buffer ...
        from firmware.displaycode import DisplayCode
        store.create_segment(1)
        store.append(DisplayCode().polyline([[100, 100], [900, 900]]).words())
        store.close_segment()
    m.trace(tmp_path / "r.vcd", 0, 17_000_000)
    sig = read_back(tmp_path / "r.vcd", "afterglow.raster.scan_out.")
    tm = m.processor.timing                    # VGA: 800 clocks a line, 640 visible, 525 lines
    lines = sig["line"]
    assert [t for t, _ in lines[:4]] == [tm.time_of_cycle(k * 800) for k in range(4)]
    assert [v for _, v in lines[:526]] == list(range(525)) + [0]
    visible = sig["visible"]
    assert visible[:3] == [(0, 1), (tm.time_of_cycle(640), 0), (tm.time_of_cycle(800), 1)]
    frame_ns = tm.time_of_cycle(525 * 800)
    assert len([1 for t, v in visible if v and t < frame_ns]) == 480       # 480 visible lines a frame
    vblank = tm.time_of_cycle(480 * 800)
    # ... and swapped in at the start of vertical blanking
    assert sig["buffer_swap"] == [(0, 0), (vblank, 1), (tm.time_of_cycle(480 * 800 + 1), 0)]
    assert sig["displayed_buffer"] == [(0, 0), (vblank, 1)] and m.framebuffer.swaps == 1
    assert [t for t, v in sig["vsync"] if v] == [tm.time_of_cycle((480 + 10) * 800)]


def test_read_vcd_reads_what_vcdvcd_reads(tmp_path):
    m = Machine(width=64, height=64)
    m.load(SQUARE)
    path = m.trace(tmp_path / "s.vcd", 0, 100_000)
    ours, theirs = read_vcd(path), read_back(path)
    assert set(theirs) <= set(ours) and ours["mnemonic"][:3] == [(0, "SET_INTENSITY"), (100, "MOVE_ABS"),
                                                                 (4_300, "LINE_REL")]
    for name, changes in theirs.items():
        if name == "mnemonic":
            continue                                              # vcdvcd reads no string variables
        assert [(t, pytest.approx(v)) for t, v in changes] == ours[name], name


def test_what_cannot_be_traced_is_one_clear_error(tmp_path, capsys):
    src = tmp_path / "square.asm"
    src.write_text(SQUARE_ASM)
    with pytest.raises(SystemExit) as e:
        main(["trace", str(src), "--device", "dvst", "-o", str(tmp_path / "d.vcd")])
    assert e.value.code == 2 and "cannot be traced" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["trace", str(src), "--from-ns", "10", "--to-ns", "5"])
    assert "--to-ns 5 is before --from-ns 10" in capsys.readouterr().err
    m = Machine(width=64, height=64)
    m.run(1_000)
    with pytest.raises(ValueError, match="cannot start at 0 ns"):
        m.trace(tmp_path / "x.vcd", 0, 2_000)


def test_a_curve_is_traced_along_the_curve_generator_steps_lit_only_in_its_dashes(tmp_path):
    """A quarter circle (solid), then a half circle dashed (24 units on of every 40): the deflection
    at every cycle boundary is where ``beam_at`` puts the beam -- on the circle, not the chord --
    and ``beam_on`` goes off in the dashes' gaps."""
    from firmware import isa
    from firmware.isa import encode as e
    words = isa.words(e("MOVE_ABS", 600, 500), e("ARC", -100, 0, 4096), e("SET_LINESTYLE", imm=1),
                      e("ARC", 0, -100, 8192), e("END_FRAME"), e("JUMP", 0))
    m = Machine(width=64, height=64)
    m.load(words)
    m.trace(tmp_path / "c.vcd", 0, 60_000)
    sig = read_back(tmp_path / "c.vcd")
    ref, instructions, beam = stepped(words, 60_000)
    for t, (x, y, on) in beam.items():
        assert value_at(sig["beam_x"], t) == pytest.approx(x, abs=1e-9), t
        assert value_at(sig["beam_y"], t) == pytest.approx(y, abs=1e-9), t
        assert value_at(sig["beam_on"], t) == int(on), t
    # MOVE_ABS 17,000 ns; the first ARC blanks 4 fetch cycles, then is lit 32 cycles to 20,600
    arc = [(t, x, y) for t, (x, y, on) in beam.items() if 17_400 <= t < 20_600]
    assert len(arc) == 32
    r = [math.hypot(x - 500, y - 500) for _, x, y in arc]
    assert min(r) >= 100 - 1e-3 and max(r) < 100.25                 # the DDA's radius, not the chord's
    assert [v for t, v in sig["beam_on"] if 17_400 <= t <= 20_600] == [1, 0]
    # the second (dashed) ARC (at address 8), about (500, 500) from (500, 600) half way round: 314
    # units in dashes 24 on of every 40 -- eight dashes, the beam still on the circle in the gaps
    [(start, _, end)] = [i for i in instructions if i[1] == 8]
    on = [(t, v) for t, v in sig["beam_on"] if start < t <= end]
    assert [v for _, v in on] == [1, 0] * 8
    half = [(x, y, lit) for t, (x, y, lit) in beam.items() if start + 400 <= t < end]
    assert any(lit for *_, lit in half) and not all(lit for *_, lit in half)
    assert max(abs(math.hypot(x - 500, y - 500) - 100) for x, y, _ in half) < 0.5
