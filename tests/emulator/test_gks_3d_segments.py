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


def _scene(g) -> None:
    g.set_view_matrix(1, gks.look_at(EYE, TARGET))
    g.set_projection(1, gks.PERSPECTIVE, *WINDOW)
    g.set_light(1, 1, gks.LIGHT_POINT, (4.0, 5.0, 6.0))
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
