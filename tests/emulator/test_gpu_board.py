"""The ``gpu`` board: the display file drawn by SIMT kernels into a frame buffer in the SMs' DRAM.

One display file is rendered on the ``raster`` board (numpy scan conversion on the
controller) and on the ``gpu`` board (one SIMT thread per run of up to 64 pixels of a
vector, clipped by the controller): the same pixels, except
where vectors of different colours overlap (the rule is stated and tested below).
"""
from __future__ import annotations

import numpy as np
import pytest

from emulator.machine import Machine
from firmware.displaycode import DisplayCode

SEGMENTS = {
    1: DisplayCode().set_colour(1).polyline([(100, 100), (900, 150), (500, 900), (100, 100)]),
    2: DisplayCode().set_colour(1).polyline([(50, 500), (980, 520), (980, 980)], linetype=2)
                    .polyline([(60, 60), (300, 700)], linetype=3).polyline([(700, 40), (20, 300)], linetype=4),
    3: DisplayCode().set_colour(1).text(120, 800, "AFTERGLOW SM", char_size=2)
                    .polymarker([(200, 300), (800, 300), (512, 512)], marker_type=3),
    4: DisplayCode().set_colour(1).fill_area([(600, 600), (900, 650), (750, 900)], interior_style="HATCH"),
}


def _machine(device, segments=SEGMENTS):
    m = Machine(device=device, memory_words=65536)
    with m.at_sync() as store:
        for name, code in segments.items():
            store.create_segment(name)
            store.append(code.words())
            store.close_segment()
    return m


def _pixels(m):
    fb = m.board.framebuffer
    return fb.pixels(fb.draw_buffer)


@pytest.fixture(scope="module")
def pair():
    return _machine("raster"), _machine("gpu")


def test_gpu_renders_the_display_file_pixel_for_pixel_as_the_raster(pair):
    raster, gpu = pair
    a, b = _pixels(raster), _pixels(gpu)
    assert (a > 0).sum() > 3000
    assert (a == b).all()
    fw = gpu.board.firmware.renderer
    assert fw.launches >= 1 and fw.last_launch.counters["issued"] > 0


def test_segment_changes_re_render_as_on_the_raster(pair):
    raster, gpu = pair
    for m in pair:
        with m.at_sync() as store:
            store.set_visibility(2, False)
            store.delete_segment(3)
    assert (_pixels(raster) == _pixels(gpu)).all()
    hidden = _machine("gpu", {k: v for k, v in SEGMENTS.items() if k in (1, 4)})
    assert (_pixels(hidden) == _pixels(gpu)).all()


def test_overlapping_colours_are_the_one_place_the_boards_differ():
    # two crossing vectors of different colours: the pixel they share takes either colour;
    # every other pixel is the raster's
    segs = {1: DisplayCode().set_colour(2).polyline([(100, 500), (900, 500)])
                            .set_colour(3).polyline([(500, 100), (500, 900)])}
    a, b = _pixels(_machine("raster", segs)), _pixels(_machine("gpu", segs))
    differ = np.argwhere(a != b)
    assert (a > 0).sum() == (b > 0).sum()
    assert len(differ) <= 1
    for r, c in differ:
        assert {int(a[r, c]), int(b[r, c])} == {2, 3}


def test_the_frame_buffer_is_the_sms_dram_and_the_scan_out_shows_it():
    m = _machine("gpu")
    board = m.board
    assert board.framebuffer.memory is board.gpu.dram.memory is board.video_memory
    drawn = _pixels(m).copy()
    m.run_frames(2)                                  # the swap at vertical blank shows the new picture
    fb = board.framebuffer
    assert (fb.pixels(fb.displayed) == drawn).all()
    assert board.screen.max() > 0
    # a byte stored into DRAM is a pixel the scan-out fetches: a white row appears on the tube
    row = fb.height // 2
    before = board.screen[row * board.crt.height // fb.height].mean()
    base = fb.base_addresses[fb.displayed] + row * fb.stride_bytes
    board.gpu.dram.bytes[base:base + fb.width] = 1
    board.video_memory.touch()
    m.run_frames(1)
    assert board.screen[row * board.crt.height // fb.height].mean() > before + 20


def test_status_lines_and_kernel_listing(pair):
    _, gpu = pair
    lines = gpu.board.status_lines()
    assert any(l.startswith("SMs 2") for l in lines)
    assert any("IPC" in l for l in lines) and any(l.startswith("stalls") for l in lines)
    listing = gpu.board.kernel_listing()
    assert any("STB" in text for _, text, _ in listing)
    assert [a for a, _, _, _ in gpu.board.listing(2, 3)] == list(range(0, 6))
    counters = gpu.board.counters()
    assert counters["kernel_launches"] >= 1 and counters["last_dram_bytes"] > 0


def _listed_pcs(board):
    """{warp label: pc} as the kernel listing marks them."""
    out = {}
    for addr, text, is_pc in board.kernel_listing():
        if is_pc:
            for label in text.split("<- ")[1].split():
                out[label] = addr
    return out


def _core_pcs(board):
    return {f"SM{sm.sm_id}.b{b}.w{w}": pc for sm in board.gpu.sms for b, w, pc, _, _ in sm.warp_states()}


def test_single_step_runs_one_sm_cycle_and_the_listing_follows_the_warps():
    m = _machine("gpu")
    board = m.board
    expected = _pixels(_machine("raster")).copy()
    launches = board.firmware.renderer.launches
    c0 = board.sm_cycle
    assert m.step() == 1                         # the step begins a re-render: its kernel's first cycle
    assert board.sm_cycle == c0 + 1
    assert board.gpu.running
    # the first cycle: each SM issued one warp's first instruction (S2R at address 0); the
    # others wait at 0
    pcs = _listed_pcs(board)
    assert pcs == _core_pcs(board)
    for sm in board.gpu.sms:
        mine = sorted(pc for w, pc in pcs.items() if w.startswith(f"SM{sm.sm_id}."))
        assert mine == ([0] * (len(mine) - 1) + [1] if sm.blocks else [])
    assert len(pcs) >= 4
    seen, moves = set(), 0
    for k in range(120):
        before = _core_pcs(board)
        c = board.sm_cycle
        m.step()
        assert board.sm_cycle == c + 1           # exactly one SM cycle per step
        after = _core_pcs(board)
        assert _listed_pcs(board) == after       # the listing shows the core's PCs
        moved = {w for w in after if before.get(w) != after[w]}
        assert len(moved) <= len(board.gpu.sms)  # one issue per SM per cycle at most
        seen |= moved
        moves += len(moved)
    assert seen == set(after) and moves >= 12    # every warp moved through the kernel, step by step
    assert board.firmware.renderer.launches == launches      # the kernel is still running
    assert not m.settled                         # the stepped re-render is not on the screen yet
    w0 = board.gpu.sms[0].warp_states()[0]
    assert f"  block {w0[0]} warp {w0[1]}: pc {w0[2]} mask " in "\n".join(board.status_lines())
    # running on finishes the stepped kernel: the same picture as a whole re-render
    m.run_frames(1)
    assert not board.gpu.running and m.settled
    assert board.firmware.renderer.launches == launches + 1
    fb = board.framebuffer
    assert not fb.swap_pending and (fb.pixels(fb.displayed) == expected).all()
    assert board.firmware.history[-1][0] == "single step"


def test_the_line_kernel_keeps_its_recorded_cycles():
    # line.asm's figures on this display file as the executor before its values ran ahead of
    # issue (SM._catch_up, commit c01ea4b's core, run with this kernel and binning) gives them:
    # the same cycles, counters and pixels, re-render after re-render, run ahead or one SM
    # cycle at a time
    import hashlib

    fields = ("issued", "thread_instructions", "stall_dependency", "stall_memory", "stall_pipe_busy",
              "dram_transactions", "dram_row_hits")
    for fast in (True, False):
        m = _machine("gpu")
        m.board.gpu.fast = fast
        r = m.board.firmware.renderer
        got = []
        for _ in range(2):
            m.board.firmware.regenerate("again")
            got.append([r.last_launch.cycles] + [r.last_launch.counters[f] for f in fields])
        assert got == [[11692, 2499, 43036, 8452, 438, 303, 4710, 3798]] * 2
        fb = m.board.framebuffer
        assert hashlib.sha1(fb.pixels(fb.draw_buffer).tobytes()).hexdigest() == "f7d416405f223037528f3c2047ff90e0fad125f4"
