"""Drum and shift-register boards: the demo's display file on circulating frame buffers.

The 1024-unit face is the raster's centred 480 x 480 square (columns 80..559): unit x lands
in column 80 + x * 480 // 1024, unit y in row (1023 - y) * 480 // 1024.
"""
import numpy as np
import pytest

from emulator.demo import run_demo
from emulator.machine import Machine
from firmware.displaycode import DisplayCode

LINE, REV = 800, 800 * 525


def _segment(store, name, points):
    store.create_segment(name)
    store.append(DisplayCode().polyline(points).words())
    store.close_segment()


def _settle(m):
    m.run_until(max(m.time_ns, m.circulating.busy_until_ns()))
    m.run_frames(2)                      # every word landed; two scans later the tube shows them


def test_shift_register_one_pixel_update_costs_up_to_one_line_period():
    m = Machine(device="shift-register")
    m.run_until(m.timing.time_of_cycle(250) - 1)          # the taps hold column 249
    with m.at_sync() as store:
        _segment(store, 1, [[0, 0], [0, 0]])              # one dot: column 80, row 479
    assert m.firmware.last_update[1] == 1
    assert m.circulating.last_wait_cycles == (80 - 250) % LINE      # 630 cycles, 25.0 us
    assert m.firmware.last_update[2] < m.circulating.period_ns
    _settle(m)
    assert m.framebuffer.read_pixel(80, 479) == 1 and m.screen[479, 80].max() > 100


def test_shift_register_tap_reads_before_it_writes():
    """A pixel of the line being scanned, written as it passes the tap, shows from the next frame."""
    m = Machine(device="shift-register")
    tm = m.timing
    row = 240
    m.run_until(tm.time_of_cycle(row * LINE + 10) - 1)    # scanning line 240, column 9
    x_units = (300 - 80) * 1024 // 480 + 1                 # lands in column 300
    y_units = 1023 - row * 1024 // 480 - 1
    with m.at_sync() as store:
        _segment(store, 1, [[x_units, y_units], [x_units, y_units]])
    cyc = m.circulating.port_free_cycle - 1
    assert cyc == row * LINE + 300                          # in this very line, as column 300 passes
    col = int(np.flatnonzero(m.firmware.lit()[row])[0])
    assert col == 300
    m.run_until(tm.time_of_cycle((row + 1) * LINE))
    assert m.framebuffer.read_pixel(300, row) == 1          # stored in the register ...
    m.run_until(tm.time_of_cycle(REV) - 1)
    assert m.screen[row, 300].max() < 20                     # ... but this frame's scan had read it
    m.run_until(tm.time_of_cycle(2 * REV) - 1)
    assert m.screen[row, 300].max() > 100                    # the next frame shows it


def test_drum_write_waits_for_the_head_and_shows_from_the_next_revolution():
    m = Machine(device="drum")
    tm = m.timing
    m.run_until(tm.time_of_cycle(300 * LINE) - 1)         # the head is at line 300
    with m.at_sync() as store:
        _segment(store, 1, [[0, 1023], [0, 1023]])        # one dot at row 0, column 80 (word at 80)
    d = m.circulating
    assert d.last_wait_cycles == REV - 300 * LINE + 80    # round the rest of the drum to line 0
    assert m.firmware.last_update[2] == pytest.approx((REV - 300 * LINE + 81) / tm.pixel_clock_hz * 1e9, abs=1)
    m.run_until(tm.time_of_cycle(REV + 79))
    assert m.framebuffer.read_pixel(80, 0) == 0           # the word has not reached the head yet
    m.run_until(tm.time_of_cycle(REV + 80))
    assert m.framebuffer.read_pixel(80, 0) == 1
    m.run_until(tm.time_of_cycle(2 * REV) - 1)
    assert m.screen[0, 80].max() < 20                     # the read head had passed: not this revolution
    m.run_until(tm.time_of_cycle(3 * REV) - 1)
    assert m.screen[0, 80].max() > 100                    # read by the next revolution's scan


@pytest.mark.parametrize("device", ["drum", "shift-register"])
def test_the_demo_runs_and_the_memory_holds_the_display_file(device):
    m = run_demo(Machine(device=device), frames=40)
    _settle(m)
    assert np.array_equal(m.framebuffer.pixels() == 1, m.firmware.lit())
    c = m.counters()
    assert c["pending_words"] == 0 and c["words_written"] > 0 and c["wait_ns"] > 0
    assert m.screen.max() > 100
    assert m.status_lines()[0].startswith("drum" if device == "drum" else "shift registers 480 x 800")


def test_delete_clears_only_pixels_no_other_segment_lights():
    m = Machine(device="shift-register")
    with m.at_sync() as store:
        _segment(store, 1, [[0, 512], [1023, 512]])
        _segment(store, 2, [[600, 100], [600, 900]])
    _settle(m)
    row = (1023 - 512) * 480 // 1024
    col = 80 + 600 * 480 // 1024
    with m.at_sync() as store:
        store.delete_segment(1)
    assert m.firmware.last_update[1] == 480 - 1             # the row's 480 pixels less the crossing
    _settle(m)
    assert m.framebuffer.read_pixel(col, row) == 1 and m.framebuffer.pixels()[row].sum() == 1


@pytest.mark.parametrize("device", ["drum", "shift-register"])
def test_a_loaded_program_is_written_into_the_circulating_memory(device):
    """``load`` (afterglow run): the firmware traces the display file from its address to END_FRAME
    and writes its pixels as their words come round; the scan-out shows them."""
    from tools.asm import assemble

    square = ("start: MOVE_ABS 0, 0\n LINE_REL 1023, 0\n LINE_REL 0, 1023\n END_FRAME\n JUMP start\n")
    m = Machine(device=device)
    m.load(assemble(square), 0)
    assert m.firmware.last_update[0] == "load 0"
    _settle(m)
    fb = np.array([[m.framebuffer.read_pixel(x, 479) for x in range(80, 560)]])
    assert fb.all()                                                     # the bottom edge, row 479
    assert all(m.framebuffer.read_pixel(559, y) for y in range(0, 480, 7))   # the right edge
    assert m.framebuffer.read_pixel(300, 240) == 0
    assert m.screen[479, 300].max() > 100
