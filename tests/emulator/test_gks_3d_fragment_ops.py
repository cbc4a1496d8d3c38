"""The per-fragment operations from the host (issue 13): SET SCISSOR, SET ALPHA TEST, SET STENCIL,
SET BLEND and SET DEPTH TEST over the link, performed by the gpu board's fragment kernel in
OpenGL's order; refused (GKS error 904, nothing changed) where the controller draws the picture.

Each test compares the SMs' picture with another SM picture of the same scene that must be the
same pixels (the operation's effect made another way), so the comparisons are exact.
"""
from __future__ import annotations

import numpy as np
import pytest

from emulator import gks
from firmware.pipeline3d.shapes import cube
from tests.served import served_workstation

EYE, TARGET = (3.0, 2.0, 4.0), (0.0, 0.0, 0.0)
WINDOW = (-0.5, 0.5, -0.5, 0.5, 1.0, 10.0)
COLOUR = (0.9, 0.5, 0.2)


@pytest.fixture
def gpu():
    g, machine, server = served_workstation("gpu", "frag")
    yield g, machine, server.consumer.interpreter
    g.emergency_close_gks()


def _camera(g) -> None:
    g.set_view_matrix(1, gks.look_at(EYE, TARGET))
    g.set_projection(1, gks.PERSPECTIVE, *WINDOW)
    g.set_light(1, 1, gks.LIGHT_POINT, (4.0, 5.0, 6.0))


def _two_cubes():
    """Two overlapping cubes as one mesh: (vertices, faces), 24 faces."""
    v, f = cube()
    return np.concatenate([v, v * 0.7 + (0.6, 0.3, 0.5)]), np.concatenate([f, f + len(v)])


def _show(g, machine, segment: int, vertices, faces, colours=COLOUR) -> np.ndarray:
    g.create_segment(segment)
    g.mesh(vertices, faces, colours)
    g.close_segment()
    return _picture(g, machine)


def _picture(g, machine) -> np.ndarray:
    g.update_workstation(1)
    machine.run_frames(2)
    fb = machine.framebuffer
    return fb.pixels(fb.displayed).copy()


def test_the_scissor_box_keeps_the_picture_inside_it_and_nothing_outside(gpu):
    g, machine, interp = gpu
    _camera(g)
    v, f = cube()
    whole = _show(g, machine, 1, v, f)
    g.set_scissor(1, (0.25, 0.4, 0.75, 0.9))
    cut = _picture(g, machine)
    assert interp.sm_frame3d is not None and np.allclose(interp.scissor3d, (0.25, 0.4, 0.75, 0.9))   # float32 on the wire
    col0, row0, side = machine.firmware.renderer.viewport
    inside = np.zeros_like(whole, dtype=bool)
    # x 0.25..0.75 of the square, y 0.4..0.9 upwards: rows from the top (1 - 0.9) .. (1 - 0.4)
    inside[row0 + round(0.1 * side):row0 + round(0.6 * side), col0 + round(0.25 * side):col0 + round(0.75 * side)] = True
    np.testing.assert_array_equal(cut[inside], whole[inside])
    assert not cut[~inside].any() and whole[~inside].any()
    g.set_scissor(1, None)
    np.testing.assert_array_equal(_picture(g, machine), whole)


def test_the_alpha_test_drops_the_faces_whose_alpha_fails(gpu):
    g, machine, interp = gpu
    _camera(g)
    g.set_shading(1, "flat")                   # each face's colour its own (no shared vertex normals)
    v, f = _two_cubes()
    keep = np.arange(len(f)) % 3 != 0
    rgba = np.tile((*COLOUR, 1.0), (len(f), 1))
    rgba[~keep, 3] = 0.25
    g.set_alpha_test(1, "greater", 0.5)
    tested = _show(g, machine, 1, v, f, rgba)
    g.delete_segment(1)
    g.set_alpha_test(1, "always")
    only_kept = _show(g, machine, 2, v, f[keep], np.tile(COLOUR, (int(keep.sum()), 1)))
    np.testing.assert_array_equal(tested, only_kept)
    assert tested.any()


def test_blending_with_the_black_background_halves_each_level(gpu):
    g, machine, interp = gpu
    _camera(g)
    v, f = cube()
    opaque = _show(g, machine, 1, v, f, (*COLOUR, 0.5))        # alpha ignored without blending
    g.set_blend(1, True)
    blended = _picture(g, machine)
    assert interp.blend3d
    lit = opaque > 0
    assert lit.sum() > 1000
    for shift, mask in ((5, 7), (2, 7), (0, 3)):                # 3-3-2 levels: 0.5 source + 0.5 * black
        a, b = opaque[lit] >> shift & mask, blended[lit] >> shift & mask
        assert np.abs(b - a / 2.0).max() <= 1.0
        assert b.mean() < a.mean()
    assert not blended[~lit].any()


def test_the_stencil_lets_only_the_first_fragment_of_each_pixel_through(gpu):
    """Depth ALWAYS draws every fragment in submission order (the last one shows); with the stencil
    EQUAL 0, INCR on pass, only the first fragment at each pixel is drawn: the same picture as the
    faces submitted in the opposite order without the stencil."""
    g, machine, interp = gpu
    _camera(g)
    v, f = _two_cubes()
    g.set_depth_test(1, "always")
    g.set_stencil(1, True, "equal", 0, depth_pass="incr")
    first = _show(g, machine, 1, v, f)
    counts = interp._sm3d.stencil(interp.sm_frame3d)
    assert set(np.unique(counts)) == {0, 1}
    g.delete_segment(1)
    g.set_stencil(1, False)
    reversed_order = _show(g, machine, 2, v, f[::-1])
    np.testing.assert_array_equal(first, reversed_order)
    g.delete_segment(2)
    last = _show(g, machine, 3, v, f)
    assert not np.array_equal(first, last)                      # the cubes overlap: the order shows


def test_depth_always_is_the_back_face_methods_submission_order(gpu):
    g, machine, interp = gpu
    _camera(g)
    v, f = _two_cubes()
    zbuffer = _show(g, machine, 1, v, f)
    g.set_depth_test(1, "always", write=False)
    always = _picture(g, machine)
    g.set_depth_test(1, "less")
    g.set_hidden_surface_method(1, "backface")
    np.testing.assert_array_equal(always, _picture(g, machine))
    assert not np.array_equal(always, zbuffer)


def test_a_raster_refuses_anything_but_the_defaults_with_error_904_and_keeps_its_state():
    g, machine, server = served_workstation("raster", "frag")
    interp = server.consumer.interpreter
    try:
        for call in (lambda: g.set_scissor(1, (0.1, 0.1, 0.9, 0.9)), lambda: g.set_alpha_test(1, "less", 0.5),
                     lambda: g.set_stencil(1, True), lambda: g.set_blend(1, True),
                     lambda: g.set_depth_test(1, "greater")):
            call()
            with pytest.raises(gks.GKSError) as e:
                g.update_workstation(1)
            assert e.value.number == 904 and "controller" in e.value.detail
        assert interp.fragment_ops_default()
        # the defaults are accepted everywhere, so one program can reset them on any workstation
        g.set_scissor(1, None)
        g.set_alpha_test(1, "always")
        g.set_stencil(1, False)
        g.set_blend(1, False)
        g.set_depth_test(1, "less", True)
        g.update_workstation(1)
    finally:
        g.emergency_close_gks()


def test_warnock_and_the_fragment_operations_exclude_each_other_on_the_gpu(gpu):
    g, machine, interp = gpu
    g.set_blend(1, True)
    g.set_hidden_surface_method(1, "warnock")
    with pytest.raises(gks.GKSError) as e:
        g.update_workstation(1)
    assert e.value.number == 904 and interp.method3d == "zbuffer"
    g.set_blend(1, False)
    g.set_hidden_surface_method(1, "warnock")
    g.set_scissor(1, (0.0, 0.0, 0.5, 0.5))
    with pytest.raises(gks.GKSError) as e:
        g.update_workstation(1)
    assert e.value.number == 904 and interp.scissor3d is None and interp.method3d == "warnock"


@pytest.mark.parametrize("call, number", [
    (lambda g: g.set_scissor(1, (0.5, 0.2, 0.4, 0.9)), 51),
    (lambda g: g.set_scissor(1, (0.0, 0.0, 1.5, 1.0)), 51),
    (lambda g: g.set_scissor(1, (0.0, 0.0, 1.0)), 51),
    (lambda g: g.set_alpha_test(1, "sometimes"), 2000),
    (lambda g: g.set_alpha_test(1, 8), 2000),
    (lambda g: g.set_alpha_test(1, "less", 1.5), 96),
    (lambda g: g.set_stencil(1, True, "equal", 300), 2000),
    (lambda g: g.set_stencil(1, True, depth_pass="wrap"), 2000),
    (lambda g: g.set_stencil(1, True, fail=6), 2000),
    (lambda g: g.set_depth_test(1, -1), 2000),
])
def test_bad_arguments_are_gks_errors_at_the_call_and_change_nothing(gpu, call, number):
    g, machine, interp = gpu
    with pytest.raises(gks.GKSError) as e:
        call(g)
    assert e.value.number == number
    g.update_workstation(1)
    assert interp.fragment_ops_default()


def test_the_firmware_checks_the_same_rules_for_a_host_that_does_not():
    from firmware import protocol as P
    from firmware.interpreter import Interpreter
    from devices.memory import DisplayMemory
    from firmware.segments import SegmentStore

    interp = Interpreter(store=SegmentStore(DisplayMemory(4096), refresh_words=256))
    for fid, args in ((P.FunctionId.OPEN_WORKSTATION, (1, 0, 1)), (P.FunctionId.ACTIVATE_WORKSTATION, (1,))):
        assert P.decode_reply(interp.execute(P.encode_command(fid, *args))).ok
    for fid, args, number in ((P.FunctionId.SET_SCISSOR, (1, 1, 0.6, 0.0, 0.5, 1.0), 51),
                              (P.FunctionId.SET_STENCIL, (1, 1, 9, 0, 255, 255, 0, 0, 0), 2000),
                              (P.FunctionId.SET_BLEND, (1, 2), 2000),
                              (P.FunctionId.SET_BLEND, (1, 1), 904)):       # no fragment kernel here
        reply = P.decode_reply(interp.execute(P.encode_command(fid, *args)))
        assert reply.status == number
    assert interp.fragment_ops_default()
