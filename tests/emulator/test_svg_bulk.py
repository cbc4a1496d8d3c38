"""The SVG document is formatted in bulk (numpy and one join) and is byte for byte the document
the element-by-element writer made: a full display memory of every kind of beam motion -- joined
polylines in each line style and colour, separate vectors (fill and hatch), character strokes
under a dashed style, dots, several segments and the unsegmented area -- on a vector tube and a
raster, against ``reference_svg_text`` below (the loop ``emulator.svg`` used to run, kept here
as the specification of the format)."""
from xml.sax.saxutils import escape

import numpy as np
import pytest

from emulator import svg
from emulator.machine import Machine
from firmware.displaycode import DisplayCode


def reference_svg_text(machine, start_addr: int = 0) -> str:
    """The document, one element at a time (the writer before the bulk one)."""
    TUBE_UNITS = svg.TUBE_UNITS
    rows = svg.display_file_rows(machine.memory, start_addr)
    palette = svg._palette(machine)
    seg = svg._segment_of(machine, rows[:, 12].astype(np.int64)) if len(rows) else np.zeros(0, np.int64)
    groups: dict[int, list[str]] = {}
    order: list[int] = []
    i, n = 0, len(rows)
    while i < n:
        r = rows[i]
        name = int(seg[i])
        colour = palette[int(r[10]) % len(palette)]
        opacity = max(1, int(r[7])) / 7
        style = 0 if int(r[6]) == 2 else int(r[8])
        attrs = (f'stroke="rgb{colour}" stroke-opacity="{opacity:.3f}"'
                 + (f' stroke-dasharray="{svg._dasharray(style)}"' if svg._dasharray(style) else ""))
        if name not in groups:
            groups[name] = []
            order.append(name)
        if int(r[6]) == svg.KIND_DOT:
            groups[name].append(f'<circle cx="{r[0]:g}" cy="{TUBE_UNITS - 1 - r[1]:g}" r="2" '
                                f'fill="rgb{colour}" fill-opacity="{opacity:.3f}"/>')
            i += 1
            continue
        pts = [(r[0], r[1]), (r[2], r[3])]
        j = i + 1
        while (j < n and int(rows[j][6]) == svg.KIND_JOINED and int(seg[j]) == name
               and (rows[j][7], rows[j][8], rows[j][10]) == (r[7], r[8], r[10])):
            pts.append((rows[j][2], rows[j][3]))
            j += 1
        d = "M " + " L ".join(f"{x:g} {TUBE_UNITS - 1 - y:g}" for x, y in pts)
        groups[name].append(f'<path d="{d}" fill="none" {attrs}/>')
        i = j
    body = []
    for name in order:
        label = "unsegmented" if name == 0 else f"segment-{name}"
        body.append(f'<g id="{escape(label)}" stroke-width="2" stroke-linecap="round">')
        body += ["  " + e for e in groups[name]]
        body.append("</g>")
    return ('<?xml version="1.0" encoding="UTF-8"?>\n'
            f'<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 {TUBE_UNITS} {TUBE_UNITS}" '
            f'width="{TUBE_UNITS}" height="{TUBE_UNITS}">\n'
            f'<rect width="{TUBE_UNITS}" height="{TUBE_UNITS}" fill="black"/>\n'
            + "\n".join(body) + "\n</svg>\n")


def full_display_file(device="random-scan", seed=7, target_words=15_000):
    """A display memory filled to about ``target_words`` words with every kind of motion."""
    rng = np.random.default_rng(seed)
    m = Machine(device=device, width=64, height=64)
    name = 1
    with m.at_sync() as store:
        while store.next_free < target_words:
            store.create_segment(name)
            code = DisplayCode().set_colour(int(rng.integers(0, 8))).set_intensity(int(rng.integers(0, 8)))
            kind = name % 5
            if kind == 0:
                xs = np.linspace(20, 1000, 120)
                code.polyline(np.c_[xs, 500 + 300 * np.sin(xs / 37 + name)], linetype=int(rng.integers(1, 5)))
            elif kind == 1:
                code.polyline(rng.uniform(-60, 1080, (40, 2)), linetype=1)      # some of it off the tube
            elif kind == 2:
                code.polyline([[10, 10], [30, 10]], linetype=2)
                code.text(int(rng.integers(0, 700)), int(rng.integers(0, 1000)), "AFTERGLOW 1974 %&", char_size=int(rng.integers(0, 4)))
            elif kind == 3:
                code.polymarker(rng.uniform(0, 1023, (30, 2)), marker_type=int(rng.integers(1, 6)))
            else:
                c = rng.uniform(100, 900, 2)
                tri = c + rng.uniform(-80, 80, (5, 2))
                code.fill_area(tri, "HATCH", hatch_style=int(rng.integers(1, 7)), hatch_spacing_units=6)
            store.append(code.words())
            store.close_segment()
            if name % 11 == 0:
                store.set_visibility(name, False)
            name += 1
        store.append(DisplayCode().polyline([[0, 0], [5.5, 7.25], [1023, 1023]]).polymarker([[512, 512]], 1).words())
    return m


@pytest.mark.parametrize("device", ["random-scan", "raster"])
def test_a_full_display_memory_writes_the_same_document_byte_for_byte(device):
    m = full_display_file(device)
    assert m.display_file.next_free > 14_000
    text = svg.svg_text(m)
    assert text == reference_svg_text(m)
    assert text.count("<path") > 1000 and text.count("<circle") > 50 and "stroke-dasharray" in text


def test_an_empty_display_file_writes_the_same_document():
    m = Machine(device="random-scan", width=64, height=64)
    assert svg.svg_text(m) == reference_svg_text(m)


def test_odd_coordinates_format_as_the_writer_did():
    """Fractions, negatives, -0, exponents: every number is Python's ``:g`` of the same float."""
    m = Machine(device="random-scan", width=64, height=64)
    rows = np.zeros((6, 13))
    rows[:, 0:4] = [[0.5, -0.0, 1e-5, 1023], [1234567, 3, 2, 2], [-12.125, 7, 8, 9],
                    [1 / 3, 2 / 3, 1e6, -1e7], [5, 5, 5, 5], [np.float64(7.000001), 1, 2, 3]]
    rows[:, 6] = [0, 3, 3, 1, 2, 3]
    rows[:, 7] = [7, 7, 7, 3, 0, 0]
    rows[:, 10] = [1, 1, 1, 1, 2, 2]
    import emulator.svg as S
    orig = S.display_file_rows
    try:
        S.display_file_rows = lambda memory, start_addr=0: rows
        assert S.svg_text(m) == reference_svg_text(m)
    finally:
        S.display_file_rows = orig
