"""3-D over the link (issue 13): a host program's mesh, camera and lights on a raster and a vector workstation.

The host library sends the 3-D calls of the function table (ids 200..211) over an in-process
emu:// line; the raster workstation's frame buffer must hold exactly what
``firmware.pipeline3d`` renders from the same scene (the values as they travel: float32
coordinates, 8-bit colours), and the random-scan one's segment exactly the hidden-line vectors.
"""
from __future__ import annotations

import itertools

import numpy as np
import pytest

from devices.memory import DisplayMemory
from devices.raster_scan import PREVIEW_160x120_60
from emulator import gks
from emulator.machine import Machine
from emulator.serial_link import open_channel
from emulator.workstation import WorkstationServer
from firmware import isa
from firmware import protocol as P
from firmware.interpreter import Interpreter
from firmware.pipeline3d import Lighting, Mesh, PointLight, frustum, render
from firmware.pipeline3d import look_at as pipeline_look_at
from firmware.pipeline3d.hidden_line import display_code, hidden_lines
from firmware.pipeline3d.pipeline import palette_332, vertex_normals
from firmware.pipeline3d.shapes import cube, sphere
from firmware.segments import SegmentStore

_names = itertools.count()
EYE, TARGET = (3.0, 2.0, 4.0), (0.0, 0.0, 0.0)
WINDOW = (-0.5, 0.5, -0.5, 0.5, 1.0, 10.0)
LIGHT = (4.0, 5.0, 6.0)
COLOUR = (0.9, 0.5, 0.2)


def _served(device: str, **options):
    name = f"gks3d-{device}-{next(_names)}"
    machine = Machine(device, **options)
    server = WorkstationServer(machine, open_channel(f"emu://{name}"))
    g = gks.GKS()
    g.open_gks()
    g.open_workstation(1, f"emu://{name}", idle=lambda: server.step(1_000_000), timeout_s=5)
    g.activate_workstation(1)
    return g, machine, server


@pytest.fixture
def raster():
    g, machine, server = _served("raster", timing=PREVIEW_160x120_60)
    yield g, machine, server
    g.emergency_close_gks()


@pytest.fixture
def vector():
    g, machine, server = _served("random-scan", width=64, height=64)
    yield g, machine, server
    g.emergency_close_gks()


def _scene(g, segment: int = 1, shading: str = "gouraud") -> None:
    v, f = cube()
    g.set_view_matrix(1, gks.look_at(EYE, TARGET))
    g.set_projection(1, gks.PERSPECTIVE, *WINDOW)
    g.set_light(1, 1, gks.LIGHT_POINT, LIGHT)
    g.set_shading(1, shading)
    g.set_hidden_surface_method(1, "zbuffer")
    g.create_segment(segment)
    g.mesh(v, f, COLOUR)
    g.close_segment()
    g.update_workstation(1)


def _f32(values) -> np.ndarray:
    """What a value is after the wire (float32)."""
    return np.asarray(values, dtype=np.float32).astype(np.float64)


def _direct_frame(side: int, shading: str = "gouraud"):
    """The same scene rendered by firmware.pipeline3d itself, from the values as they travel."""
    v, f = cube()
    colour = np.rint(np.asarray(COLOUR) * 255) / 255
    return render(Mesh(_f32(v), f, colours=colour), _f32(pipeline_look_at(EYE, TARGET)),
                  frustum(*_f32(WINDOW)), side, side, Lighting(lights=[PointLight(tuple(LIGHT))]),
                  shading=shading, method="zbuffer")


def _shown(machine) -> np.ndarray:
    machine.run_frames(2)                           # past the swap at vertical blank
    fb = machine.framebuffer
    return fb.pixels(fb.displayed)


def _expected_buffer(machine, frame) -> np.ndarray:
    fb = machine.framebuffer
    col0, row0, side = machine.firmware.renderer.viewport
    out = np.zeros((fb.height, fb.width), dtype=np.int64)
    square = np.where(frame.face >= 0, frame.colour_index(), 0)
    out[row0:row0 + side, col0:col0 + side] = square
    return out


@pytest.mark.parametrize("shading", ["gouraud", "flat"])
def test_a_lit_cube_on_a_raster_is_pixel_for_pixel_the_pipelines_picture(raster, shading):
    g, machine, _ = raster
    _scene(g, shading=shading)
    side = machine.firmware.renderer.viewport[2]
    frame = _direct_frame(side, shading)
    shown = _shown(machine)
    np.testing.assert_array_equal(shown, _expected_buffer(machine, frame))
    # hidden surfaces removed and lit: at most the 3 quads facing the eye are seen, in several shades
    visible = np.unique(frame.face[frame.face >= 0])
    assert 3 <= len(visible) <= 6
    assert (shown > 0).sum() > 0.1 * side * side
    assert len(np.unique(shown[shown > 0])) >= (2 if shading == "flat" else 6)   # 3-3-2 levels
    # the colour table holds the 3-3-2 palette while the 3-D picture is shown
    fb = machine.framebuffer
    np.testing.assert_allclose([fb.colour_representation(i) for i in (1, 200, 255)], palette_332()[[1, 200, 255]])


def test_delete_rename_and_visibility_apply_to_a_mesh_on_a_raster(raster):
    g, machine, _ = raster
    before = [machine.framebuffer.colour_representation(i) for i in range(8)]
    _scene(g, segment=5)
    with_cube = _shown(machine)
    assert with_cube.any()
    g.rename_segment(5, 6)
    g.update_workstation(1)
    np.testing.assert_array_equal(_shown(machine), with_cube)
    g.set_visibility(6, gks.INVISIBLE)
    g.update_workstation(1)
    assert not _shown(machine).any()
    g.set_visibility(6, gks.VISIBLE)
    g.update_workstation(1)
    np.testing.assert_array_equal(_shown(machine), with_cube)
    g.delete_segment(6)
    g.update_workstation(1)
    assert not _shown(machine).any()
    assert [machine.framebuffer.colour_representation(i) for i in range(8)] == before   # 2-D colours back


def test_changing_the_view_regenerates_the_raster_picture(raster):
    g, machine, _ = raster
    _scene(g)
    first = _shown(machine)
    g.set_view_matrix(1, gks.look_at((-3.0, 2.0, 4.0), TARGET))
    g.update_workstation(1)
    assert not np.array_equal(_shown(machine), first)


def _vectors(words: np.ndarray) -> list[tuple]:
    out, i = [], 0
    while i < words.size:
        ins = isa.decode_at(words, i)
        if ins.op.mnemonic in ("MOVE_ABS", "LINE_ABS"):
            out.append((ins.op.mnemonic[0], *ins.operands))
        i += ins.length
    return out


def test_the_same_cube_on_a_random_scan_tube_is_exactly_its_hidden_line_vectors(vector):
    g, machine, _ = vector
    _scene(g)
    v, f = cube()
    lines = hidden_lines(_f32(v), f, _f32(pipeline_look_at(EYE, TARGET)), frustum(*_f32(WINDOW)))
    expected = _vectors(display_code(lines))
    got = _vectors(machine.display_file.segment_words(1))
    assert got == expected
    # a cube seen from a corner: 9 of its 12 edges show, no flat diagonals
    assert len(lines) == 9 and sum(1 for m, *_ in got if m == "L") == 9


def test_a_degenerate_mesh_is_a_gks_error_and_nothing_is_stored(vector):
    g, machine, _ = vector
    v, f = cube()
    g.create_segment(3)
    g.update_workstation(1)
    words = machine.display_file.segment_words(3).copy()
    for faces, detail in (([[0, 0, 1]], "zero area"), ([[0, 1, 8]], "names vertex"), (np.zeros((0, 3), int), "face indices")):
        with pytest.raises(gks.GKSError) as e:
            g.mesh(v, faces)
        assert e.value.number == 100 and e.value.function == "MESH" and detail in e.value.detail
    with pytest.raises(gks.GKSError) as e:
        g.mesh(v[:2], [[0, 1, 1]])
    assert e.value.number == 100 and "at least 3" in e.value.detail
    with pytest.raises(gks.GKSError) as e:
        g.mesh([[0, 0, 0], [1, 1, 1], [2, 2, 2]], [[0, 1, 2]])          # three corners on a line
    assert e.value.number == 100
    g.close_segment()
    g.update_workstation(1)
    np.testing.assert_array_equal(machine.display_file.segment_words(3), words)


def test_the_firmware_refuses_a_degenerate_mesh_too_and_stores_nothing():
    """The same rules on the workstation's side, for a host that does not check."""
    interp = Interpreter(store=SegmentStore(DisplayMemory(4096), refresh_words=256))
    ok = [interp.execute(P.encode_command(fid, *args)) for fid, args in (
        (P.FunctionId.OPEN_WORKSTATION, (1, 0, 1)), (P.FunctionId.ACTIVATE_WORKSTATION, (1,)),
        (P.FunctionId.CREATE_SEGMENT, (2,)))]
    assert all(P.decode_reply(r).ok for r in ok)
    v, _ = cube()
    before = interp.store.segment_words(2).copy()
    reply = P.decode_reply(interp.execute(P.encode_command(
        P.FunctionId.MESH, v.astype("<f4").tobytes(), np.array([0, 1, 1]), b"", b"", 1, 0, 0, 0, 1, 0)))
    assert reply.status == 100 and "zero area" in reply.detail
    np.testing.assert_array_equal(interp.store.segment_words(2), before)
    reply = P.decode_reply(interp.execute(P.encode_command(P.FunctionId.SET_HIDDEN_SURFACE_METHOD, 1, 9)))
    assert reply.status == 2000


def test_a_mesh_whose_vertex_bytes_are_a_signalling_nan_is_refused_without_a_floating_point_warning():
    """Bytes off the wire may spell any float32, a signalling NaN too: the check looks before it
    converts (a cast would raise the invalid-operation flag, numpy's RuntimeWarning)."""
    import warnings

    interp = Interpreter(store=SegmentStore(DisplayMemory(4096), refresh_words=256))
    for fid, args in ((P.FunctionId.OPEN_WORKSTATION, (1, 0, 1)), (P.FunctionId.ACTIVATE_WORKSTATION, (1,)),
                      (P.FunctionId.CREATE_SEGMENT, (2,))):
        interp.execute(P.encode_command(fid, *args))
    words = np.zeros(9, dtype="<u4")
    words[[3, 7]] = 0x3F800000                         # (1, 0, 0) and (0, 1, 0) ...
    words[0] = 0x7F800001                              # ... and a signalling NaN for the first x
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        reply = P.decode_reply(interp.execute(P.encode_command(
            P.FunctionId.MESH, words.tobytes(), np.array([0, 1, 2]), b"", b"", 1, 0, 0, 0, 1, 0)))
    assert reply.status == 903 and "not finite" in reply.detail


def test_an_unknown_method_or_shading_is_a_gks_error(raster):
    g, machine, server = raster
    for call, value in ((g.set_hidden_surface_method, "newell"), (g.set_hidden_surface_method, 4),
                        (g.set_shading, "toon"), (g.set_shading, -1)):
        with pytest.raises(gks.GKSError) as e:
            call(1, value)
        assert e.value.number == 2000
    assert server.consumer.interpreter.method3d == "zbuffer" and server.consumer.interpreter.shading3d == "gouraud"
    g.set_hidden_surface_method(1, "warnock")
    g.update_workstation(1)
    assert server.consumer.interpreter.method3d == "warnock"


@pytest.mark.parametrize("window, detail", [((0.5, -0.5, -0.5, 0.5, 1.0, 10.0), "left < right"),
                                            ((-0.5, 0.5, -0.5, 0.5, 10.0, 1.0), "near < far"),
                                            ((-0.5, 0.5, -0.5, 0.5, 0.0, 10.0), "0 < near")])
def test_a_bad_view_volume_is_error_51(raster, window, detail):
    g, _, _ = raster
    with pytest.raises(gks.GKSError) as e:
        g.set_projection(1, "perspective", *window)
    assert e.value.number == 51 and detail in e.value.detail
    g.set_projection(1, "parallel", -1, 1, -1, 1, -1, 1)       # a parallel one may have near <= 0


def test_a_mesh_too_big_for_one_command_goes_in_parts_that_shade_as_one(raster):
    g, machine, server = raster
    v, f = sphere()                                  # 1,000 triangles: ~24 KB, six times MAX_PAYLOAD
    g.create_segment(1)
    g.mesh(v, f)
    g.close_segment()
    g.update_workstation(1)
    parts = server.consumer.interpreter.meshes[1]
    assert len(parts) == -(-len(f) // gks.three_d.FACES_PER_PART)
    joined = np.concatenate([p.vertices[p.faces] for p in parts])
    np.testing.assert_array_equal(joined, _f32(v)[f])
    normals = np.concatenate([p.normals[p.faces] for p in parts])
    np.testing.assert_allclose(normals, vertex_normals(_f32(v), f)[f], atol=1e-6)
    assert _shown(machine).any()


def test_load_obj_reads_vertices_and_turns_faces_clockwise(tmp_path):
    v, f = cube()
    # OBJ numbers faces counter-clockwise from outside, from 1, with texture/normal indices
    lines = [f"v {x} {y} {z}" for x, y, z in v] + ["vn 0 0 1", "# a comment", "g cube"]
    lines += [f"f {c + 1}/1/1 {b + 1}//1 {a - 8}" for a, b, c in f]     # negative: back from the end
    path = tmp_path / "cube.obj"
    path.write_text("\n".join(lines) + "\n")
    verts, faces = gks.load_obj(path)
    np.testing.assert_array_equal(verts, v)
    np.testing.assert_array_equal(faces, f)
    # a quad, counter-clockwise seen from +z: two triangles, clockwise from +z (the notes' N points to -z)
    square = tmp_path / "square.obj"
    square.write_text("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\n")
    sv, sf = gks.load_obj(square)
    assert sf.shape == (2, 3)
    t = sv[sf]
    n = np.cross(t[:, 1] - t[:, 0], t[:, 2] - t[:, 1])
    assert (n[:, 2] < 0).all() and (n[:, :2] == 0).all()
    bad = tmp_path / "bad.obj"
    bad.write_text("v 0 0\n")
    with pytest.raises(gks.GKSError) as e:
        gks.load_obj(bad)
    assert e.value.number == 302 and "line 1" in e.value.detail


@pytest.mark.parametrize("device, options", [("raster", {"timing": PREVIEW_160x120_60}),
                                             ("random-scan", {"width": 64, "height": 64})])
def test_the_cube_scene_turns_a_lit_cube(device, options):
    from emulator.demo import SCENES, run_demo

    assert "cube" in SCENES
    pictures = []
    for frames in (2, 6):
        m = run_demo(Machine(device, **options), frames=frames, scene="cube")
        if m.raster:
            fb = m.framebuffer
            pictures.append(fb.pixels(fb.displayed))
        else:
            pictures.append(_vectors(m.display_file.segment_words(30)))
        assert m.display_file.names() == [30]
    assert len(pictures[0]) and not np.array_equal(pictures[0], pictures[1])


@pytest.mark.parametrize("shading", ["gouraud", "flat"])
def test_on_the_gpu_board_the_cube_is_drawn_by_the_sms_kernels(shading):
    g, machine, server = _served("gpu", timing=PREVIEW_160x120_60)
    try:
        launches = machine.board.gpu.launches
        _scene(g, shading=shading)
        interp = server.consumer.interpreter
        sm = interp.sm_frame3d
        assert sm is not None and interp.last_frame3d is None      # the SMs' frame, not the controller's
        assert sm.counters["vertex_launches"] >= 1 and sm.counters["fragment_launches"] >= 1
        assert machine.board.gpu.launches > launches
        counters = machine.board.counters()                 # the board's SM counters include them
        assert counters["kernel_launches"] >= sm.counters["vertex_launches"] + sm.counters["fragment_launches"]
        assert counters["sm_cycles"] >= sm.cycles > 0
        shown = _shown(machine)
        expected = _expected_buffer(machine, _direct_frame(machine.firmware.renderer.viewport[2], shading))
        # float32 vertex stage, float32 shading: coverage as the controller's but for a few edge
        # pixels, colours within one level of each 3-3-2 channel
        assert (shown > 0).sum() > 1000
        assert ((shown > 0) != (expected > 0)).sum() <= 0.01 * (expected > 0).sum()
        both = (shown > 0) & (expected > 0)
        for shift, mask in ((5, 7), (2, 7), (0, 3)):
            assert np.abs((shown[both] >> shift & mask) - (expected[both] >> shift & mask)).max() <= 1
        # Phong runs on the SMs too; Warnock's method has no kernel: that frame is the controller's
        g.set_shading(1, "phong")
        g.update_workstation(1)
        _shown(machine)
        assert interp.sm_frame3d is not None and interp.last_frame3d is None
        g.set_hidden_surface_method(1, "warnock")
        g.update_workstation(1)
        _shown(machine)
        assert interp.sm_frame3d is None and interp.last_frame3d is not None
    finally:
        g.emergency_close_gks()


def test_the_teapot_is_newells_32_patches_tessellated_and_closed_where_the_data_is():
    from firmware.pipeline3d.pipeline import notes_normals
    from firmware.pipeline3d.teapot import CONTROL_POINTS, PATCHES, teapot

    assert CONTROL_POINTS.shape == (306, 3) and PATCHES.shape == (32, 16) and PATCHES.max() == 305
    v, f = teapot(4)
    assert len(f) == 32 * 2 * 16 - 8 * 4 == 992            # the poles of the lid and bottom: no slivers
    # the body (its side, away from spout and handle) faces outwards in the notes' order
    tri = v[f]
    out = -notes_normals(tri[:, 0], tri[:, 1], tri[:, 2])
    c = tri.mean(axis=1)
    radial = c * [1, 0, 1]
    side = (np.linalg.norm(radial, axis=1) > 0.55) & (np.abs(c[:, 0]) < 0.7)
    assert side.sum() > 100 and np.mean(np.sum(out[side] * radial[side], axis=1) > 0) > 0.95
    assert np.all(out[c[:, 1] < -0.52][:, 1] < 0)           # the bottom faces down


@pytest.mark.parametrize("scene", ["teapot", "terrain"])
def test_the_teapot_and_terrain_scenes_turn_on_a_raster_and_on_the_sms(scene):
    from emulator.demo import _cube_interpreters, run_demo

    pictures = []
    for device in ("raster", "gpu"):
        m = run_demo(Machine(device, timing=PREVIEW_160x120_60), frames=2, scene=scene)
        fb = m.framebuffer
        pictures.append(fb.pixels(fb.draw_buffer if fb.swap_pending else fb.displayed))
        assert m.display_file.names() == [30]
        interp = _cube_interpreters[m]
        assert (interp.sm_frame3d is not None) == (device == "gpu")
        assert (pictures[-1] > 0).sum() > 1500
    # the SMs' picture is the controller's but for float32 rounding at a few edge pixels
    assert ((pictures[0] > 0) != (pictures[1] > 0)).sum() < 0.02 * (pictures[0] > 0).sum()


def test_the_m_key_cycles_shading_and_hidden_surface_method():
    from emulator.demo import CYCLE_3D, _cube_interpreters, cycle_3d, run_demo

    m = run_demo(Machine("raster", timing=PREVIEW_160x120_60), frames=1, scene="cube")
    interp = _cube_interpreters[m]
    seen = []
    before = m.firmware.regenerations
    for _ in CYCLE_3D:
        assert cycle_3d(m).startswith("3-D: ")
        seen.append((interp.shading3d, interp.method3d))
    assert seen[-1] == CYCLE_3D[0] and set(seen) == set(CYCLE_3D)
    assert m.firmware.regenerations == before + len(CYCLE_3D)          # each one re-renders the picture
    assert cycle_3d(Machine("raster", timing=PREVIEW_160x120_60)) is None   # not a 3-D scene: nothing


def test_a_frame_the_sms_refuse_is_drawn_by_the_controller_instead(monkeypatch):
    from emulator.demo import _cube_interpreters, run_demo
    from firmware.sm.pipeline3d import SMPipeline3D

    def refuse(self, *a, **kw):
        raise ValueError("the 3-D work area is too small")

    monkeypatch.setattr(SMPipeline3D, "render", refuse)
    m = run_demo(Machine("gpu", timing=PREVIEW_160x120_60), frames=1, scene="cube")
    interp = _cube_interpreters[m]
    assert interp.sm_refused3d == "the 3-D work area is too small"
    assert interp.sm_frame3d is None and interp.last_frame3d is not None
    fb = m.framebuffer
    assert (fb.pixels(fb.draw_buffer if fb.swap_pending else fb.displayed) > 0).sum() > 500


def _coloured_cube(g, colour, light_colour=(1.0, 1.0, 1.0), colour_model="RGB") -> None:
    v, f = cube()
    g.set_view_matrix(1, gks.look_at(EYE, TARGET))
    g.set_projection(1, gks.PERSPECTIVE, *WINDOW)
    g.set_light(1, 1, gks.LIGHT_POINT, LIGHT, light_colour, colour_model=colour_model)
    g.create_segment(1)
    g.mesh(v, f, colour, colour_model=colour_model)
    g.close_segment()
    g.update_workstation(1)


@pytest.mark.parametrize("model, colour, light", [
    ("HSV", (180 / 7, 0.7 / 0.9, 0.9), (0.0, 0.0, 1.0)),            # HSV of (0.9, 0.5, 0.2); white
    ("CMY", (0.1, 0.5, 0.8), (0.0, 0.0, 0.0)),                        # CMY = 1 - RGB; white light
    ("hsv", (360 + 180 / 7, 0.7 / 0.9, 0.9), (120.0, 0.0, 1.0)),    # any case; hue modulo 360
])
def test_mesh_and_light_colours_may_be_given_in_the_notes_colour_models(model, colour, light):
    """A colour in HSV (hue in degrees) or CMY lights exactly as its RGB equivalent does: the
    host converts it (firmware.colour) before it is sent."""
    pictures = []
    for m, c, lc in (("RGB", COLOUR, (1.0, 1.0, 1.0)), (model, colour, light)):
        g, machine, _ = _served("raster", timing=PREVIEW_160x120_60)
        try:
            _coloured_cube(g, c, lc, colour_model=m)
            pictures.append(_shown(machine))
        finally:
            g.emergency_close_gks()
    assert (pictures[0] > 0).sum() > 100
    np.testing.assert_array_equal(pictures[0], pictures[1])


def test_an_unknown_colour_model_or_a_colour_outside_it_is_an_error_and_nothing_is_stored(raster):
    g, machine, server = raster
    v, f = cube()
    g.create_segment(1)
    for colours, model, number in (((0.5, 0.5, 0.5), "YIQ", 2000), ((0.0, 1.5, 0.5), "HSV", 96),
                                   ((0.0, 0.5, -0.1), "CMY", 96)):
        with pytest.raises(gks.GKSError) as e:
            g.mesh(v, f, colours, colour_model=model)
        assert e.value.number == number and e.value.function == "MESH"
    with pytest.raises(gks.GKSError) as e:
        g.set_light(1, 1, gks.LIGHT_POINT, LIGHT, (10.0, 2.0, 0.5), colour_model="HSV")
    assert e.value.number == 96
    g.close_segment()
    g.update_workstation(1)
    assert server.consumer.interpreter.meshes == {}              # nothing stored
