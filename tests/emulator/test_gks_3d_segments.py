"""A raster's meshes and the segment they are in (issue 13): SET SEGMENT TRANSFORMATION moves and
scales the 3-D picture of a segment as it moves the segment's 2-D output, on the controller
(raster) and on the SMs (gpu); and SET COLOUR REPRESENTATION made while a 3-D picture shows is
what the colour table holds once the picture has gone.
"""
from __future__ import annotations

import numpy as np
import pytest

from emulator import gks
from firmware.pipeline3d.pipeline import palette_332
from firmware.pipeline3d.shapes import cube
from tests.served import served_workstation

EYE, TARGET = (3.0, 2.0, 4.0), (0.0, 0.0, 0.0)
WINDOW = (-0.5, 0.5, -0.5, 0.5, 1.0, 10.0)
MARK_X = 0.05                                  # a 2-D line at the left of the picture, in the same segment


def _picture(g, machine) -> np.ndarray:
    g.update_workstation(1)
    machine.run_frames(2)
    fb = machine.framebuffer
    return fb.pixels(fb.displayed).copy()


def _camera(g, ws_id: int = 1) -> None:
    """The 3-D state is each workstation's own (its view representation)."""
    g.set_view_matrix(ws_id, gks.look_at(EYE, TARGET))
    g.set_projection(ws_id, gks.PERSPECTIVE, *WINDOW)
    g.set_light(ws_id, 1, gks.LIGHT_POINT, (4.0, 5.0, 6.0))


def _scene(g) -> None:
    _camera(g)
    v, f = cube()
    g.create_segment(4)
    g.set_polyline_colour_index(1)
    g.polyline([MARK_X, MARK_X], [0.05, 0.2])
    g.mesh(v, f, (0.9, 0.5, 0.2))
    g.close_segment()


def _split(picture: np.ndarray, machine):
    """(mask of the 2-D line's pixels: colour index 1, mask of the mesh's: its 3-3-2 colours, lit
    orange, never index 1)."""
    return picture == 1, picture > 1


@pytest.mark.parametrize("device", ["raster", "gpu"])
def test_a_segment_transformation_moves_the_mesh_with_the_segments_2d_output(device):
    g, machine, server = served_workstation(device, "segxf")
    try:
        _scene(g)
        before = _picture(g, machine)
        line0, mesh0 = _split(before, machine)
        assert line0.sum() >= 15 and mesh0.sum() > 1000
        shift = g.evaluate_transformation_matrix((0.0, 0.0), (0.25, 0.0), 0.0, (1.0, 1.0), gks.NDC)
        g.set_segment_transformation(4, shift)
        moved = _picture(g, machine)
        line1, mesh1 = _split(moved, machine)
        assert line1.sum() == line0.sum()
        dx_line = np.nonzero(line1)[1].mean() - np.nonzero(line0)[1].mean()
        dx_mesh = np.nonzero(mesh1)[1].mean() - np.nonzero(mesh0)[1].mean()
        side = machine.firmware.renderer.viewport[2]
        assert abs(dx_line - 0.25 * side) <= 1.0
        assert abs(dx_mesh - dx_line) <= 1.0                        # the same move as the 2-D line
        assert abs(np.nonzero(mesh1)[0].mean() - np.nonzero(mesh0)[0].mean()) <= 0.5
        assert abs(int(mesh1.sum()) - int(mesh0.sum())) <= 0.03 * mesh0.sum()   # the same shape
        # scaled by a half about the picture's centre: a quarter of the pixels, centred as before
        half = g.evaluate_transformation_matrix((0.5, 0.5), (0.0, 0.0), 0.0, (0.5, 0.5), gks.NDC)
        g.set_segment_transformation(4, half)
        small = _split(_picture(g, machine), machine)[1]
        assert 0.2 < small.sum() / mesh0.sum() < 0.3
        centre = np.array(machine.firmware.renderer.viewport[1::-1]) + side / 2.0
        for got, was, c in zip(np.nonzero(small), np.nonzero(mesh0), centre):
            assert abs((got.mean() - c) - 0.5 * (was.mean() - c)) <= 1.0
        # and back: the same picture as at first
        g.set_segment_transformation(4, np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]))
        np.testing.assert_array_equal(_picture(g, machine), before)
    finally:
        g.emergency_close_gks()


def test_a_colour_set_while_a_mesh_shows_is_the_colour_after_it_goes():
    g, machine, server = served_workstation("raster", "palette")
    try:
        fb = machine.framebuffer
        before = [fb.colour_representation(i) for i in range(fb.colour_entries)]
        _scene(g)
        shown = _picture(g, machine)
        g.set_colour_representation(1, 3, 0.25, 0.5, 0.75)
        again = _picture(g, machine)
        # while the picture shows the table is the 3-3-2 palette, entry 3 too: the picture is unchanged
        np.testing.assert_allclose(fb.colour_representation(3), palette_332()[3])
        np.testing.assert_array_equal(again, shown)
        np.testing.assert_allclose(g.inquire_colour_representation(1, 3), (0.25, 0.5, 0.75))
        g.delete_segment(4)
        _picture(g, machine)
        after = [fb.colour_representation(i) for i in range(fb.colour_entries)]
        np.testing.assert_allclose(after[3], (0.25, 0.5, 0.75), atol=1 / 255)
        assert after[:3] == before[:3] and after[4:] == before[4:]
    finally:
        g.emergency_close_gks()


def _second_raster(g, ws_id: int = 3):
    """Another raster workstation on its own line, open and active: (machine, interpreter)."""
    from emulator.machine import Machine
    from emulator.serial_link import open_channel
    from emulator.workstation import WorkstationServer
    from emulator import registry

    machine = Machine(device="raster", **registry.entry("raster").board_class().preview_options())
    name = f"segxf-second-{id(machine)}"
    server = WorkstationServer(machine, open_channel(f"emu://{name}"))
    g.open_workstation(ws_id, f"emu://{name}", idle=lambda: server.step(1_000_000), timeout_s=5)
    return machine, server.consumer.interpreter


def _mesh_pixels(picture: np.ndarray) -> np.ndarray:
    return np.where(picture > 1, picture, 0)


def test_a_segment_in_the_wiss_carries_its_mesh_to_another_workstation():
    g, machine, server = served_workstation("raster", "wiss3d", wiss=True)
    try:
        _scene(g)                                            # segment 4, in the WISS too
        original = _mesh_pixels(_picture(g, machine))
        other, interp = _second_raster(g)
        _camera(g, 3)
        g.associate_segment_with_workstation(3, 4)
        np.testing.assert_array_equal(_mesh_pixels(_picture_of(g, other, 3)), original)
        assert len(interp.meshes[4]) == 1
        # the segment moved: COPY SEGMENT TO WORKSTATION puts its mesh, moved, outside any segment
        shift = g.evaluate_transformation_matrix((0.0, 0.0), (0.25, 0.0), 0.0, (1.0, 1.0), gks.NDC)
        g.set_segment_transformation(4, shift)
        moved = _mesh_pixels(_picture(g, machine))
        np.testing.assert_array_equal(_mesh_pixels(_picture_of(g, other, 3)), moved)   # associated: moves too
        g.delete_segment_from_workstation(3, 4)
        assert not _mesh_pixels(_picture_of(g, other, 3)).any()
        g.activate_workstation(3)
        g.copy_segment_to_workstation(3, 4)
        np.testing.assert_array_equal(_mesh_pixels(_picture_of(g, other, 3)), moved)
        from firmware.segments import UNSEGMENTED
        assert interp.meshes[UNSEGMENTED][0].placement is not None and 4 not in interp.meshes
        g.deactivate_workstation(3)
        g.delete_segment(4)
        assert not _mesh_pixels(_picture(g, machine)).any()
    finally:
        g.emergency_close_gks()


def _picture_of(g, machine, ws_id: int) -> np.ndarray:
    g.update_workstation(ws_id)
    machine.run_frames(2)
    fb = machine.framebuffer
    return fb.pixels(fb.displayed).copy()


def test_insert_segment_moves_the_mesh_by_both_matrices_and_keeps_it_in_the_new_segment():
    g, machine, server = served_workstation("raster", "insert3d", wiss=True)
    interp = server.consumer.interpreter
    try:
        _scene(g)
        shift = g.evaluate_transformation_matrix((0.0, 0.0), (0.25, 0.0), 0.0, (1.0, 1.0), gks.NDC)
        g.set_segment_transformation(4, shift)
        g.set_visibility(4, gks.INVISIBLE)
        once = _mesh_pixels(_picture(g, machine))
        assert not once.any()
        g.set_visibility(4, gks.VISIBLE)
        moved_once = _mesh_pixels(_picture(g, machine))
        g.set_visibility(4, gks.INVISIBLE)
        up = g.evaluate_transformation_matrix((0.0, 0.0), (0.0, 0.25), 0.0, (1.0, 1.0), gks.NDC)
        g.create_segment(5)
        g.insert_segment(4, up)
        g.close_segment()
        inserted = _mesh_pixels(_picture(g, machine))
        assert len(interp.meshes[5]) == 1
        side = machine.firmware.renderer.viewport[2]
        rows0, cols0 = np.nonzero(moved_once)
        rows1, cols1 = np.nonzero(inserted)
        assert abs(cols1.mean() - cols0.mean()) <= 1.0                  # the segment's shift right kept
        assert abs((rows1.mean() - rows0.mean()) + 0.25 * side) <= 1.0  # and the insert's up (rows: down)
        assert abs(len(rows1) - len(rows0)) <= 0.03 * len(rows0)
    finally:
        g.emergency_close_gks()


def test_a_segment_stored_again_by_the_host_keeps_its_mesh_in_place():
    """A shift that takes a 2-D primitive out of its clipping rectangle makes the host store the
    segment again with its primitives moved and clipped (emulator.gks.wiss): the mesh goes with it,
    moved the same way."""
    g, machine, server = served_workstation("raster", "again3d")
    try:
        _scene(g)
        g.create_segment(6)
        g.polyline([0.9, 0.99], [0.9, 0.9])
        g.close_segment()
        shift = g.evaluate_transformation_matrix((0.0, 0.0), (0.25, 0.0), 0.0, (1.0, 1.0), gks.NDC)
        g.set_segment_transformation(4, shift)
        by_the_display_processor = _mesh_pixels(_picture(g, machine))
        g.set_segment_transformation(4, np.array([[1.0, 0, 0], [0, 1.0, 0]]))
        g.create_segment(7)                          # the mesh's segment again, now with a line at the right
        g.polyline([0.9, 0.99], [0.95, 0.95])
        v, f = cube()
        g.mesh(v, f, (0.9, 0.5, 0.2))
        g.close_segment()
        g.delete_segment(4)
        g.set_segment_transformation(7, shift)      # the line leaves the unit square: stored again
        np.testing.assert_array_equal(_mesh_pixels(_picture(g, machine)), by_the_display_processor)
        assert server.consumer.interpreter.meshes[7][0].placement is not None     # moved by MESH's matrix
        assert server.consumer.interpreter.store.segment(7).transform == ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0))
    finally:
        g.emergency_close_gks()


def test_on_a_vector_tube_an_inserted_mesh_is_its_hidden_line_vectors_moved():
    from firmware import isa

    def vectors(words):
        out, i = [], 0
        while i < words.size:
            ins = isa.decode_at(words, i)
            if ins.op.mnemonic in ("MOVE_ABS", "LINE_ABS"):
                out.append(ins.operands)
            i += ins.length
        return np.array(out, dtype=np.int64)

    g, machine, server = served_workstation("random-scan", "vec3d", wiss=True)
    try:
        _camera(g)
        v, f = cube()
        g.create_segment(4)
        g.mesh(v * 0.5, f)
        g.close_segment()
        shift = g.evaluate_transformation_matrix((0.0, 0.0), (0.125, -0.0625), 0.0, (1.0, 1.0), gks.NDC)
        g.create_segment(5)
        g.insert_segment(4, shift)
        g.close_segment()
        g.update_workstation(1)
        first, moved = (vectors(machine.display_file.segment_words(n)) for n in (4, 5))
        assert len(first) >= 9 and first.shape == moved.shape
        units = server.consumer.interpreter.matrix_to_units(shift)[:, 2]
        np.testing.assert_allclose(moved - first, np.broadcast_to(units, first.shape), atol=1.0)
    finally:
        g.emergency_close_gks()
