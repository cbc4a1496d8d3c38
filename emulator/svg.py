"""The visible segments as SVG: the display file's vectors, as the display processor draws them.

``export_svg(machine, path)`` runs the display processor (the one executor of the
display file) once over the refresh program into a vector sink, as a raster
workstation does, and writes what the beam would draw: vectors (joined runs as one
``<path>``), dots as small circles, character strokes, each with its line style
(``stroke-dasharray`` in screen units, the vector generator's own patterns), colour
and intensity (opacity). Each segment is a ``<g id="segment-N">``; the page is the
1024 x 1024-unit tube face, y up as on the tube (the SVG's y is ``1023 - y``).

Colours: a raster-family board's colour table; a beam-penetration tube's four colours
(index mod 4: red, orange, yellow, green); any other tube its phosphor's colour.
"""
from __future__ import annotations

from pathlib import Path
from xml.sax.saxutils import escape

import numpy as np

from devices.random_scan import (IDENTITY, KIND_DOT, KIND_JOINED, KIND_STROKE, LINESTYLE_PATTERNS,
                                 RandomScanProcessor, VectorTiming)
from firmware.scan_convert.renderer import RasterSink

TUBE_UNITS = 1024
MAX_INSTRUCTIONS = 500_000          # a display file that never reaches END_FRAME stops here
BEAM_PENETRATION_RGB = ((255, 40, 20), (255, 140, 0), (255, 230, 0), (60, 255, 40))


def display_file_rows(memory, start_addr: int = 0) -> np.ndarray:
    """Every beam-on motion of one pass over the display file from ``start_addr`` (sink rows)."""
    sink = RasterSink()
    p = RandomScanProcessor(memory, None, VectorTiming(stack_depth=16), single_pass=True, replay_frames=False,
                            sink=sink)
    p.restart(start_addr, intensity=7, colour=1, linestyle=0, blink=0, charsize=0, name=0,
              transform=IDENTITY, beam_x=0, beam_y=0, voltage=1)
    p.run_pass(MAX_INSTRUCTIONS)
    return sink.take()


def _palette(machine) -> list[tuple[int, int, int]]:
    board = machine.board
    renderer = getattr(board.firmware, "renderer", None) if board.firmware is not None else None
    if renderer is not None:
        return [tuple(int(c) for c in rgb) for rgb in renderer.colour_table]
    if board.device == "beam-penetration":
        return list(BEAM_PENETRATION_RGB)
    if board.phosphor_selectable:
        rgb = board.crt.phosphor.layers[-1].rgb
        return [tuple(int(round(255 * c)) for c in rgb)]
    return [(255, 255, 255)]


def _dasharray(style: int) -> str | None:
    """The vector generator's line-style pattern (on-intervals within a period, screen units)
    as an SVG dash array: dash, gap, dash, gap, ..."""
    pattern = LINESTYLE_PATTERNS.get(int(style))
    if pattern is None:
        return None
    period, pieces = pattern
    out = []
    for k, (on0, on1) in enumerate(pieces):
        nxt = pieces[k + 1][0] if k + 1 < len(pieces) else period + pieces[0][0]
        out += [on1 - on0, nxt - on1]
    return " ".join(f"{v:g}" for v in out)


def _segment_of(machine, addresses: np.ndarray) -> np.ndarray:
    """The segment name of each instruction address (0: outside every segment)."""
    segs = sorted(machine.display_file.segments, key=lambda s: s.start)
    if not segs:
        return np.zeros(len(addresses), dtype=np.int64)
    starts = np.array([s.start for s in segs])
    ends = np.array([s.end for s in segs])
    names = np.array([s.name for s in segs])
    k = np.searchsorted(starts, addresses, side="right") - 1
    inside = (k >= 0) & (addresses < ends[np.maximum(k, 0)])
    return np.where(inside, names[np.maximum(k, 0)], 0)


def _g(values: np.ndarray) -> np.ndarray:
    """Python's ``:g`` of every float, in bulk (an object array of str): each distinct value is
    formatted once -- whole numbers below 1e6 (``:g`` prints those as integers) by ``str`` of the
    int, the rest by ``format`` -- and the texts are gathered back; no Python loop."""
    v = np.asarray(values, dtype=np.float64)
    u, inverse = np.unique(v, return_inverse=True)          # -0.0 joins 0.0 here: put back below
    whole = (u == np.floor(u)) & (np.abs(u) < 1e6)
    text = np.empty(u.shape, dtype=object)
    if whole.any():
        text[whole] = list(map(str, u[whole].astype(np.int64).tolist()))
    if not whole.all():
        text[~whole] = list(map("{:g}".format, u[~whole].tolist()))
    out = text[inverse.reshape(v.shape)]
    out[(v == 0) & np.signbit(v)] = "-0"
    return out


def svg_text(machine, start_addr: int = 0) -> str:
    """The SVG document of what the display file on ``machine`` draws.

    Built in bulk: the beam's rows are cut into elements (a dot, or a run of vectors drawn on
    from each other's end with the same segment, colour, intensity and line style: one
    ``<path>``), each row becomes a fixed row of text pieces (numbers formatted all at once by
    ``_g``), the rows are put in segment order, and the document is one join."""
    rows = display_file_rows(machine.memory, start_addr)
    head = ('<?xml version="1.0" encoding="UTF-8"?>\n'
            f'<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 {TUBE_UNITS} {TUBE_UNITS}" '
            f'width="{TUBE_UNITS}" height="{TUBE_UNITS}">\n'
            f'<rect width="{TUBE_UNITS}" height="{TUBE_UNITS}" fill="black"/>\n')
    n = len(rows)
    if not n:
        return head + "\n</svg>\n"
    palette = _palette(machine)
    seg = _segment_of(machine, rows[:, 12].astype(np.int64))
    kind = rows[:, 6].astype(np.int64)
    dot = kind == KIND_DOT
    # an element starts at a row that is not drawn on from the last one with the same attributes
    start = np.ones(n, dtype=bool)
    same = (rows[1:, 7] == rows[:-1, 7]) & (rows[1:, 8] == rows[:-1, 8]) & (rows[1:, 10] == rows[:-1, 10])
    start[1:] = (kind[1:] != KIND_JOINED) | dot[:-1] | (seg[1:] != seg[:-1]) | ~same
    elem = np.cumsum(start) - 1                                     # the element of each row
    first = np.flatnonzero(start)                                   # each element's first row
    last = np.zeros(n, dtype=bool)
    last[first[1:] - 1] = True
    last[-1] = True
    # the element's attributes, from its first row: colour, opacity (intensity), line style
    # (character strokes are solid), each combination's text made once
    colour_i = rows[first, 10].astype(np.int64) % len(palette)
    level = np.maximum(1, rows[first, 7].astype(np.int64))
    style = np.where(kind[first] == KIND_STROKE, 0, rows[first, 8].astype(np.int64))
    levels, level_k = np.unique(level, return_inverse=True)
    styles, style_k = np.unique(style, return_inverse=True)
    key = (colour_i * len(levels) + level_k.reshape(-1)) * len(styles) + style_k.reshape(-1)
    keys, inverse = np.unique(key, return_inverse=True)
    colours, opacities, attrs = [], [], []
    for k in keys.tolist():
        c, lv, st = k // (len(levels) * len(styles)), levels[k // len(styles) % len(levels)], styles[k % len(styles)]
        rgb, op = f"rgb{palette[c]}", f"{int(lv) / 7:.3f}"
        dash = _dasharray(int(st))
        colours.append(rgb)
        opacities.append(op)
        attrs.append(f'stroke="{rgb}" stroke-opacity="{op}"' + (f' stroke-dasharray="{dash}"' if dash else ""))
    inverse = inverse.reshape(-1)
    colours, opacities, attrs = (np.array(v, dtype=object)[inverse] for v in (colours, opacities, attrs))
    # the pieces of text of each row (columns), in document order
    t = np.full((n, 12), "", dtype=object)
    path_start = start & ~dot
    more = ~start                                                   # a vector that continues a path
    ends = last & ~dot                                              # the last vector of a path
    t[path_start, 1] = '  <path d="M '
    t[dot, 1] = '  <circle cx="'
    t[more, 1] = " L "
    begin = start                                                   # rows whose first point is written
    t[begin, 2] = _g(rows[begin, 0])
    t[begin, 4] = _g(TUBE_UNITS - 1 - rows[begin, 1])
    t[path_start, 3] = " "
    t[dot, 3] = '" cy="'
    t[path_start, 5] = " L "
    t[dot, 5] = '" r="2" fill="'
    drawn = ~dot                                                    # rows whose end point is written
    x1, y1 = _g(rows[drawn, 2]), _g(TUBE_UNITS - 1 - rows[drawn, 3])
    at = np.flatnonzero(drawn)
    cont = more[at]                                                 # continuation rows: the end point in columns 2, 4
    t[at[cont], 2] = x1[cont]
    t[at[cont], 4] = y1[cont]
    t[at[cont], 3] = " "
    t[at[~cont], 6] = x1[~cont]
    t[at[~cont], 8] = y1[~cont]
    t[path_start, 7] = " "
    t[dot, 6] = colours[elem[dot]]
    t[dot, 7] = '" fill-opacity="'
    t[dot, 8] = opacities[elem[dot]]
    t[dot, 9] = '"/>\n'
    t[ends, 9] = '" fill="none" '
    t[ends, 10] = attrs[elem[ends]]
    t[ends, 11] = "/>\n"
    # segment groups, in the order each first appears; rows keep their order within a group
    names, first_row = np.unique(seg, return_index=True)
    by_appearance = np.argsort(first_row, kind="stable")
    rank = np.empty(len(names), dtype=np.int64)
    rank[by_appearance] = np.arange(len(names))
    row_rank = rank[np.searchsorted(names, seg)]
    order = np.argsort(row_rank, kind="stable")
    t = t[order]
    opens = np.flatnonzero(np.r_[True, row_rank[order][1:] != row_rank[order][:-1]])
    for k, row in enumerate(opens.tolist()):
        name = int(names[by_appearance[k]])
        label = "unsegmented" if name == 0 else f"segment-{name}"
        t[row, 0] = ("</g>\n" if k else "") + f'<g id="{escape(label)}" stroke-width="2" stroke-linecap="round">\n'
    return head + "".join(t.ravel().tolist()) + "</g>\n</svg>\n"


def export_svg(machine, path, start_addr: int = 0) -> str:
    """Write the visible segments of ``machine``'s display file as SVG at ``path``; returns the path."""
    path = Path(path)
    if path.suffix.lower() != ".svg":
        raise ValueError(f"an SVG export is written to a .svg file, not {path.name!r}")
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(svg_text(machine, start_addr))
    return str(path)
