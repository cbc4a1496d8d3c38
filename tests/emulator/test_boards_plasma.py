"""The plasma board: the demo's display file on a PLATO IV panel; selective erase with its exact cost.

Geometry used below: the 1024-unit face on 512 cells, so unit x lands in column x // 2 and
unit y in row (1023 - y) // 2.  A horizontal line from x = 0 to x = 1023 lights 512 cells.
"""
import numpy as np

from emulator.demo import run_demo
from emulator.machine import Machine
from firmware.displaycode import DisplayCode

US = 1_000
WRITE_NS = ERASE_NS = 20 * US


def _segment(store, name, points):
    store.create_segment(name)
    store.append(DisplayCode().polyline(points).words())
    store.close_segment()


def _idle(m):
    m.run_until(max(m.time_ns, m.crt.busy_until_ns))


def test_a_segment_costs_one_write_pulse_per_cell():
    m = Machine(device="plasma")
    with m.at_sync() as store:
        t0 = m.time_ns
        _segment(store, 1, [[0, 512], [1023, 512]])                 # row 255, all 512 columns
    assert m.crt.busy_until_ns - t0 == 512 * WRITE_NS               # 10.24 ms
    _idle(m)
    cells = m.crt.cells()
    assert cells[255].all() and cells.sum() == 512


def test_delete_segment_erases_only_its_cells_and_rewrites_the_shared_one():
    m = Machine(device="plasma")
    with m.at_sync() as store:
        _segment(store, 1, [[0, 512], [1023, 512]])                 # A: row 255, 512 cells
        _segment(store, 2, [[600, 100], [600, 900]])                # B: column 300, crosses A once
    _idle(m)
    b_cells = m.crt.cells()[:, 300].sum()
    assert b_cells == 401 and m.crt.lit_cells == 512 + 401 - 1      # the crossing is one cell
    written = m.crt.cells_written
    with m.at_sync() as store:
        t0 = m.time_ns
        store.delete_segment(1)
    # every cell of A erased (the line generator steps along A in erase mode), then the cell
    # at the crossing, which B still lights, written again: nothing else is touched
    assert m.crt.busy_until_ns - t0 == 512 * ERASE_NS + 1 * WRITE_NS
    assert m.crt.cells_written - written == 1 and m.firmware.rewritten == 1
    _idle(m)
    cells = m.crt.cells()
    assert cells[255, 300] and cells[255].sum() == 1                # B's cell on A's row survives
    assert cells[:, 300].sum() == b_cells and cells.sum() == b_cells


def test_selective_erase_costs_the_segment_not_the_screen():
    """A small segment deleted beside a large picture: the cost is the small segment's cells only."""
    m = Machine(device="plasma")
    with m.at_sync() as store:
        for k in range(20):                                         # a large picture: 20 lines
            _segment(store, 10 + k, [[0, 40 + 40 * k], [1023, 40 + 40 * k]])
        _segment(store, 1, [[100, 1000], [139, 1000]])              # 20 cells, shares none
    _idle(m)
    with m.at_sync() as store:
        t0 = m.time_ns
        store.delete_segment(1)
    assert m.crt.busy_until_ns - t0 == 20 * ERASE_NS                # 0.4 ms, not a whole-screen redraw
    assert m.firmware.rewritten == 0


def test_invisible_then_visible_and_a_new_transformation():
    m = Machine(device="plasma")
    with m.at_sync() as store:
        _segment(store, 1, [[0, 512], [1023, 512]])
        store.set_visibility(1, False)
    _idle(m)
    assert m.crt.lit_cells == 0
    with m.at_sync() as store:
        store.set_visibility(1, True)
    _idle(m)
    assert m.crt.cells()[255].all()
    with m.at_sync() as store:
        t0 = m.time_ns
        store.set_segment_transformation(1, [[1, 0, 0], [0, 1, 100]])   # 100 units up: 50 rows
    assert m.crt.busy_until_ns - t0 == 512 * ERASE_NS + 512 * WRITE_NS
    _idle(m)
    cells = m.crt.cells()
    assert cells[205].all() and cells.sum() == 512


def test_clear_workstation_is_one_bulk_erase():
    m = Machine(device="plasma")
    with m.at_sync() as store:
        _segment(store, 1, [[0, 512], [1023, 512]])
    _idle(m)
    with m.at_sync() as store:
        t0 = m.time_ns
        store.clear_all()
    assert m.crt.busy_until_ns - t0 == 1_000_000 and m.counters()["bulk_erases"] == 1
    _idle(m)
    assert m.crt.lit_cells == 0


def test_the_demo_runs_and_shows_what_the_panel_did():
    m = run_demo(Machine(device="plasma"), frames=60)
    _idle(m)
    assert np.array_equal(m.crt.cells(), m.firmware.lit())          # the panel shows the display file
    c = m.counters()
    assert c["cells_erased"] > 0 and c["erases"] > 0 and c["cells_lit"] == m.crt.lit_cells
    assert m.screen.shape == (512, 512, 3) and m.screen[..., 0].max() == 255
    lines = m.status_lines()
    assert lines[0].startswith("plasma 512 x 512 cells  60 lines/inch")
    assert any("rewritten" in line for line in lines)


# ----------------------------------------------------------------- a loaded program (afterglow run)
SQUARE_ASM = """; a square from (100, 100) to (900, 900), then the next frame
start:  MOVE_ABS 100, 100
        LINE_REL 800, 0
        LINE_REL 0, 800
        LINE_REL -800, 0
        LINE_REL 0, -800
        END_FRAME
        JUMP start
"""


def test_a_loaded_program_is_traced_once_and_its_cells_written_once():
    """``load``: the firmware runs the display file from its address to END_FRAME and the address
    drivers write each of its cells once; with no refresh the cells stay."""
    from tools.asm import assemble

    m = Machine(device="plasma")
    t0 = m.time_ns
    m.load(assemble(SQUARE_ASM), 0)
    # the square's edges: columns 50..450 on rows (1023-100)//2 = 461 and (1023-900)//2 = 61
    cells = 4 * 400
    assert m.crt.busy_until_ns - t0 == cells * WRITE_NS
    m.run_frames(10)
    lit = m.crt.cells()
    assert lit.sum() == cells
    assert lit[461, 50:451].all() and lit[61, 50:451].all() and lit[61:462, 50].all() and lit[61:462, 450].all()
    assert m.crt.cells_written == cells                                 # 10 frames later: no rewrite


def test_loading_another_program_erases_only_the_cells_it_does_not_share():
    from tools.asm import assemble

    m = Machine(device="plasma")
    m.load(assemble(SQUARE_ASM), 0)
    _idle(m)
    # the same square without its top edge: the top's cells are erased, the rest stay
    m.load(assemble(SQUARE_ASM.replace("LINE_REL -800, 0", "MOVE_REL -800, 0")), 0)
    _idle(m)
    lit = m.crt.cells()
    assert not lit[61, 51:450].any() and lit[461, 50:451].all()
    assert m.crt.cells_erased == 399                                    # the top edge but its two corners


def test_the_panel_is_settled_when_its_drivers_have_written_every_cell():
    """``Board.settled`` / ``settle``: 512 write pulses of 20 us are 10.24 ms of work; a limit
    short of that leaves the panel unsettled at the limit, and settling runs exactly to the
    last pulse's end, not past it."""
    m = Machine(device="plasma")
    assert m.settled
    with m.at_sync() as store:
        t0 = m.time_ns
        _segment(store, 1, [[0, 512], [1023, 512]])
    assert not m.settled
    assert not m.settle(t0 + 5_000 * US) and m.time_ns == t0 + 5_000 * US
    assert m.settle(t0 + 1_000_000 * US) and m.time_ns == t0 + 512 * WRITE_NS
    assert m.crt.cells()[255].all()
