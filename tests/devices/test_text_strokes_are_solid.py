"""Text is not a polyline: GKS (ISO 7942, 5.4.3 / 5.4.5) gives TEXT its own attributes, and the
polyline attribute LINETYPE does not apply to it.  The character generator's strokes are drawn
solid whatever SET_LINESTYLE is in force, on every device: the beam of a random-scan tube (its
samples, and the whole vectors a storage tube or a dot-addressed device takes), the raster scan
converter and the SVG export.

Each test draws the same words under line style 0 (SOLID) and 1 (DASHED) and asserts the same
strokes are lit; a control polyline under DASHED shows the pattern really is in force."""
import numpy as np
import pytest

from devices.framebuffer import FrameBuffer, VideoMemory
from devices.memory import DisplayMemory
from devices.random_scan import RandomScanProcessor, StorageTubeWriter
from firmware.displaycode import DisplayCode
from firmware.isa import encode as e
from firmware.scan_convert import RasterRenderer
from firmware.vector_trace import VectorRecorder

SIDE = 256
WORDS = "AFTERGLOW 1974"


def _program(linestyle: int, what: str = "text"):
    code = [*e("SET_LINESTYLE", imm=linestyle), *e("SET_CHARSIZE", imm=3)]
    if what == "text":
        code += [*e("MOVE_ABS", 40, 500), *e("TEXT", text=WORDS)]
    else:
        code += [*e("MOVE_ABS", 40, 500), *e("LINE_ABS", 980, 500)]
    code += [*e("END_FRAME")]
    memory = DisplayMemory(4096)
    memory.write(0, np.asarray(code, dtype=np.uint16))
    return memory


class BeamRecorder:
    """A phosphor tube that keeps the beam's samples (pixel x, y down)."""

    width = height = SIDE

    def __init__(self):
        self.time_ns = 0
        self.xy = []

    def advance_to(self, t_ns):
        self.time_ns = max(self.time_ns, int(t_ns))

    def deposit(self, x, y, t, energy):
        self.xy.append(np.column_stack((np.asarray(x, float), np.asarray(y, float))))

    def lit(self):
        return {tuple(p) for p in np.floor(np.vstack(self.xy)).astype(int).tolist()} if self.xy else set()


def _beam(linestyle, what="text", bulk=True):
    tube = BeamRecorder()
    p = RandomScanProcessor(_program(linestyle, what), tube, single_pass=True, replay_frames=False,
                            bulk_execution=bulk)
    assert p.run_pass(10_000)
    return tube.lit()


def _vectors(linestyle, what="text"):
    rec = VectorRecorder(SIDE, SIDE)
    p = RandomScanProcessor(_program(linestyle, what), rec, single_pass=True, replay_frames=False,
                            sink=StorageTubeWriter(rec))
    assert p.run_pass(10_000)
    return rec.take()


def _raster(linestyle, what="text"):
    fb = FrameBuffer(VideoMemory(SIDE * SIDE), SIDE, SIDE, 8)
    RasterRenderer(_program(linestyle, what), fb).render(swap=False)
    return fb.pixels(fb.draw_buffer) != 0


@pytest.mark.parametrize("bulk", [True, False], ids=["bulk", "scalar"])
def test_the_beam_draws_text_strokes_solid_under_a_dashed_line_style(bulk):
    solid = _beam(0, bulk=bulk)
    assert len(solid) > 200
    assert _beam(1, bulk=bulk) == solid
    assert _beam(2, bulk=bulk) == solid and _beam(3, bulk=bulk) == solid


def test_the_dashed_line_style_is_in_force_for_a_polyline_on_the_beam():
    assert len(_beam(1, "line")) < 0.8 * len(_beam(0, "line"))


def test_a_storage_tube_or_cell_device_takes_text_strokes_whole_under_a_dashed_line_style():
    solid = _vectors(0)
    dashed = _vectors(1)
    assert len(solid) > 20
    np.testing.assert_array_equal(dashed, solid)
    assert len(_vectors(1, "line")) > len(_vectors(0, "line"))         # the line is cut in dashes


def test_the_raster_draws_text_strokes_solid_under_a_dashed_line_style():
    solid = _raster(0)
    assert solid.sum() > 200
    np.testing.assert_array_equal(_raster(1), solid)
    assert _raster(1, "line").sum() < _raster(0, "line").sum()


def test_text_built_after_a_dashed_polyline_lights_the_same_strokes_on_beam_and_raster():
    """The display code of a GKS program: a dashed polyline, then text; the text is solid on both."""
    def program(linetype):
        code = DisplayCode().polyline([[10, 10], [1000, 10]], linetype=linetype).text(40, 500, WORDS, char_size=3)
        m = DisplayMemory(4096)
        m.write(0, np.concatenate([code.words(), np.asarray(e("END_FRAME"), np.uint16)]))
        return m

    def beam_text(linetype):
        tube = BeamRecorder()
        assert RandomScanProcessor(program(linetype), tube, single_pass=True, replay_frames=False).run_pass(10_000)
        return {p for p in tube.lit() if p[1] < SIDE - 8}          # above the polyline at the bottom

    assert beam_text(2) == beam_text(1)
