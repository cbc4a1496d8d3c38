"""SVG export: the visible segments as the display processor draws them, in the tube's units."""
import xml.etree.ElementTree as ET

import numpy as np
import pytest

from emulator import gks

from emulator.__main__ import main
from emulator.machine import Machine
from firmware.displaycode import DisplayCode

NS = {"svg": "http://www.w3.org/2000/svg"}


def _machine(device="random-scan"):
    m = Machine(device=device, width=64, height=64)
    with m.at_sync() as store:
        store.create_segment(7)
        store.append(DisplayCode().set_colour(2).polyline([[100, 100], [900, 500], [900, 900]]).words())
        store.close_segment()
        store.create_segment(8)
        store.append(DisplayCode().polyline([[100, 800], [600, 800]], linetype=2).words())
        store.close_segment()
        store.create_segment(9)                        # invisible: not in the picture
        store.append(DisplayCode().polyline([[0, 0], [1000, 1000]]).words())
        store.close_segment()
        store.set_visibility(9, False)
    return m


def _paths(root, group):
    g = root.find(f".//svg:g[@id='{group}']", NS)
    return [] if g is None else g.findall("svg:path", NS)


def test_a_polyline_is_one_path_at_its_display_file_coordinates_y_flipped(tmp_path):
    m = _machine()
    root = ET.parse(m.export_svg(tmp_path / "a.svg")).getroot()
    assert root.get("viewBox") == "0 0 1024 1024"
    (path,) = _paths(root, "segment-7")
    assert path.get("d") == "M 100 923 L 900 523 L 900 123"


def test_line_styles_are_the_vector_generators_patterns_and_invisible_segments_are_absent(tmp_path):
    root = ET.parse(_machine().export_svg(tmp_path / "b.svg")).getroot()
    (dashed,) = _paths(root, "segment-8")
    assert dashed.get("stroke-dasharray") is not None
    assert sum(float(v) for v in dashed.get("stroke-dasharray").split()) > 0
    assert root.find(".//svg:g[@id='segment-9']", NS) is None


def test_a_raster_export_takes_the_colour_table(tmp_path):
    root = ET.parse(_machine("raster").export_svg(tmp_path / "c.svg")).getroot()
    (path,) = _paths(root, "segment-7")
    assert path.get("stroke") == "rgb(255, 0, 0)"        # colour index 2 of the frame buffer's table


def test_demo_writes_an_svg_beside_its_screenshot(tmp_path):
    svg = tmp_path / "demo.svg"
    assert main(["demo", "--headless", "--frames", "3", "--size", "64", "--svg", str(svg),
                 "--screenshot", str(tmp_path / "d.png")]) == 0
    root = ET.parse(svg).getroot()
    assert {g.get("id") for g in root.iter(f"{{{NS['svg']}}}g")} >= {"segment-1", "segment-2", "segment-4"}


def test_an_svg_path_must_end_in_svg(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["demo", "--svg", "x.png"])
    assert exc.value.code == 2 and "--svg writes a .svg file" in capsys.readouterr().err


# ---------------------------------------------------------------- from the host, over the link
def _line_ends(words):
    """The LINE_ABS end points of a segment's display-file words (tube units), in order."""
    from firmware import isa

    out, i = [], 0
    while i < words.size:
        ins = isa.decode_at(words, i)
        if ins.op.mnemonic == "LINE_ABS":
            out.append(tuple(int(v) for v in ins.operands[:2]))
        i += ins.length
    return out


def _path_points(path):
    """(x, y) of an SVG path's M/L points, back in tube units (y up)."""
    tokens = path.get("d").replace("M", " ").replace("L", " ").split()
    xy = [float(t) for t in tokens]
    return [(round(x), round(1023 - y)) for x, y in zip(xy[0::2], xy[1::2])]


@pytest.mark.parametrize("device", ["random-scan", "raster", "plasma"])
def test_the_host_asks_the_workstation_for_its_svg_and_it_matches_the_display_file(tmp_path, device):
    from firmware.protocol.functions import SVG_CHUNK_BYTES
    from tests.served import served_workstation

    g, machine, server = served_workstation(device, prefix="svg-host")
    g.create_segment(3)
    g.polyline([0.1, 0.5, 0.9], [0.1, 0.9, 0.1])
    g.close_segment()
    g.create_segment(4)
    # many short strokes: the document is longer than one reply, so it comes in several chunks
    xs = np.linspace(0.05, 0.95, 1200)
    g.polyline(xs, 0.5 + 0.3 * np.sin(xs * 40))
    g.close_segment()
    g.create_segment(5)
    g.polyline([0.0, 1.0], [1.0, 0.0])
    g.close_segment()
    g.set_visibility(5, gks.INVISIBLE)
    path = g.export_svg(1, tmp_path / "host.svg")
    text = (tmp_path / "host.svg").read_text()
    assert len(text.encode()) > 3 * SVG_CHUNK_BYTES                     # it took several replies
    assert text == machine.svg_text()                                  # whole, in order
    root = ET.parse(path).getroot()
    assert root.get("viewBox") == "0 0 1024 1024"
    for name in (3, 4):
        paths = _paths(root, f"segment-{name}")
        words = machine.display_file.segment_words(name)
        # each path starts where the beam moved to; then, path after path, the beam visits every
        # LINE_ABS end point of the segment's display-file code, in order
        ends = [pt for p in paths for pt in _path_points(p)[1:]]
        assert ends == _line_ends(words) and len(ends) >= 2, name
    assert root.find(".//svg:g[@id='segment-5']", NS) is None        # invisible: not exported
    g.emergency_close_gks()


def test_export_svg_from_the_host_refuses_a_metafile_workstation_and_a_non_svg_path(tmp_path):
    from tests.served import served_workstation

    g, machine, server = served_workstation(prefix="svg-host-bad")
    with pytest.raises(ValueError, match=r"\.svg file"):
        g.export_svg(1, tmp_path / "x.png")
    g.open_workstation(9, str(tmp_path / "s.gksm"), gks.MO)
    with pytest.raises(gks.GKSError):
        g.inquire_svg(9)
    with pytest.raises(gks.GKSError) as e:
        g.export_svg(7, tmp_path / "y.svg")                          # not open
    assert e.value.number == 25
    assert not (tmp_path / "y.svg").exists()
    g.emergency_close_gks()


def test_export_svg_on_the_wire_reads_within_one_snapshot_and_refuses_an_offset_past_it():
    """EXPORT SVG (194): offset 0 takes the snapshot; an offset past its end is 2000; a negative
    one is refused by the table's rule at either end."""
    from firmware import protocol as P
    from firmware.protocol.functions import SVG_CHUNK_BYTES
    from tests.served import served_workstation

    F = P.FunctionId
    g, machine, server = served_workstation(prefix="svg-wire")
    g.polyline(np.linspace(0.1, 0.9, 300), np.linspace(0.2, 0.8, 300) ** 2)
    ws = g._ws[1]
    first = ws.call(F.EXPORT_SVG, 1, 0)
    total, chunk = first.values
    assert first.status == 0 and len(chunk) == SVG_CHUNK_BYTES < total
    g.polyline([0.0, 1.0], [0.5, 0.5])                  # a change after the snapshot ...
    later = ws.call(F.EXPORT_SVG, 1, SVG_CHUNK_BYTES)
    assert later.values[0] == total                    # ... is not in it: the snapshot stands
    past = ws.call(F.EXPORT_SVG, 1, total + 1)
    assert past.status == 2000 and "snapshot" in past.detail
    with pytest.raises(gks.GKSError) as e:
        g._check(F.EXPORT_SVG, 1, -1)
    assert e.value.number == 2000
    g.emergency_close_gks()
