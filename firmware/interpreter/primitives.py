"""Output primitives into display code, and batches of them stored with one append.

Consecutive output primitives for the same segment are stored with one
``append`` (one display-memory move instead of one per call), and fall back to
one append each when memory runs out, so the replies say exactly which
primitives did not fit (301).  The display processor's registers carry over
from one segment to the next, so every segment is made self-contained: the
first primitive stored in a segment sets intensity, colour, line style and
character size, and later primitives add a register word only when a value
changes.
"""
from __future__ import annotations

import numpy as np

from devices import chargen
from firmware import isa
from firmware import curvecode
from firmware import protocol as P
from firmware.protocol import gdp
from firmware.displaycode import DEFAULT_MARKER_SIZE_UNITS, HATCH_STYLES, LINETYPES, MARKER_TYPES, DisplayCode
from firmware.gks_errors import GKSError
from firmware.interpreter.common import TUBE_UNITS
from firmware.segments import UNSEGMENTED

F = P.FunctionId


class _Registers:
    """What the display code stored so far in one segment leaves in the DP's registers (None: unknown)."""

    __slots__ = ("intensity", "colour", "linestyle", "char_size")

    def __init__(self, intensity=None, colour=None, linestyle=None, char_size=None):
        self.intensity, self.colour, self.linestyle, self.char_size = intensity, colour, linestyle, char_size

    def copy(self):
        return _Registers(self.intensity, self.colour, self.linestyle, self.char_size)


class _SegmentCode(DisplayCode):
    """A DisplayCode builder that counts its words and starts from known register values."""

    def __init__(self, regs: _Registers | None = None):
        super().__init__()
        self.count = 0
        if regs is not None:
            self._linestyle, self._char_size = regs.linestyle, regs.char_size

    def _emit(self, words) -> None:
        super()._emit(words)
        self.count += int(self._chunks[-1].size)

    def registers(self, regs: _Registers) -> None:
        regs.linestyle, regs.char_size = self._linestyle, self._char_size



class Primitives:
    """The interpreter's output primitives (a mixin)."""

    def _target_for_primitive(self, cmd: P.Command) -> int:
        self._check(cmd)                                # the table's rules: 5, 100, 101, 91, 92
        if self.refused_segment is not None:
            raise GKSError(301, P.FUNCTIONS[cmd.function_id].title,
                           f"segment {self.refused_segment} could not be stored (segment storage full)")
        return self.store.open_segment if self.store.open_segment is not None else UNSEGMENTED

    def build_primitive(self, code: DisplayCode, regs: _Registers, cmd: P.Command) -> None:
        """Append one primitive's words (attribute words first, where the registers differ)."""
        fid, args = cmd.function_id, cmd.args

        def registers(colour: int) -> None:
            if regs.intensity != self.intensity:
                code.set_intensity(self.intensity)
                regs.intensity = self.intensity
            if regs.colour != colour:
                code.set_colour(colour)
                regs.colour = colour

        if fid == F.POLYLINE:
            pts = self.ndc_to_units(args[0])
            linetype = self.effective("linetype")       # individual, or the bundle's (its ASF)
            registers(self.effective("polyline_colour"))
            code.polyline(pts, linetype=linetype if linetype in LINETYPES else 1)
        elif fid == F.POLYMARKER:
            pts = self.ndc_to_units(args[0])
            marker = self.effective("marker_type")
            marker = marker if marker in MARKER_TYPES else 3
            size = DEFAULT_MARKER_SIZE_UNITS * self.effective("marker_size_scale")
            registers(self.effective("polymarker_colour"))
            code.polymarker(pts, marker_type=marker, size_units=min(size, float(TUBE_UNITS)))
        elif fid == F.TEXT:
            x, y, text = args
            size, left, base, _, _ = self.text_layout(x, y, text)
            registers(self.effective("text_colour"))
            scale = chargen.CHAR_SCALES[size]
            corner = base - chargen.BASELINE * scale
            ux, uy = self.char_up
            if ux == 0.0 and uy > 0.0:
                # upright: the character generator draws it (STRING precision)
                code.text(int(np.clip(np.rint(left), -0x8000, 0x7FFF)),
                          int(np.clip(np.rint(corner), -0x8000, 0x7FFF)), text, char_size=size)
            else:
                code.polylines(self.rotated_text_strokes(x, y, left, corner, text, scale))
        elif fid == F.FILL_AREA:
            pts = self.ndc_to_units(args[0])
            style, hatch = self.effective("fill_style"), self.effective("fill_style_index")
            style = style if style in (0, 1, 3) else 0
            hatch = hatch if hatch in HATCH_STYLES else 1
            registers(self.effective("fill_colour"))
            code.fill_area(pts, interior_style=style, hatch_style=hatch)
        elif fid == F.GENERALIZED_DRAWING_PRIMITIVE:
            # GDP (ISO 7942 5.3): circles, arcs and cubic Beziers on the display processor's curve
            # hardware (ARC, BEZIER) while they stay on the tube; otherwise as vectors, clipped
            gdp_id, pts_ndc, raw = args
            pts = self.ndc_to_units(pts_ndc).astype(np.float64)
            data = gdp.unpack_data(raw)
            linetype = self.effective("linetype")
            linetype = linetype if linetype in LINETYPES else 1
            registers(self.effective("polyline_colour"))
            if not gdp.on_curve_hardware(gdp_id, len(pts)):
                raise GKSError(104, P.FUNCTIONS[fid].title, f"GDP {gdp_id} {gdp.GDP_NAMES.get(gdp_id, '?')} is "
                               "evaluated by the host library (emulator.curves) and sent as polylines")
            if gdp.inside(gdp.hardware_bounds(gdp_id, pts, data), (0, TUBE_UNITS - 1, 0, TUBE_UNITS - 1)):
                code.curve(curvecode.gdp_words(gdp_id, pts, data), linetype=linetype)
            else:
                for line in curvecode.curve_polylines(gdp_id, pts, data):
                    code.polyline(line, linetype=linetype)
        elif fid == F.CELL_ARRAY:
            px, py, qx, qy, colours = args
            # CELL ARRAY (ISO 7942 5.3): the rectangle P..Q divided into columns x rows cells, cell
            # (row 0, column 0) at corner P; each cell is filled SOLID in its own colour index (on a
            # frame buffer, every pixel of the cell holds that index).
            rows, cols = colours.shape
            xs = self.ndc_to_units(np.column_stack([px + (qx - px) * np.arange(cols + 1) / cols,
                                                    np.full(cols + 1, py)]))[:, 0]
            ys = self.ndc_to_units(np.column_stack([np.full(rows + 1, px),
                                                    py + (qy - py) * np.arange(rows + 1) / rows]))[:, 1]
            for j in range(rows):
                for i in range(cols):
                    x0, x1 = sorted((xs[i], xs[i + 1]))
                    y0, y1 = sorted((ys[j], ys[j + 1]))
                    registers(min(int(colours[j, i]), isa.IMM_MASK))
                    code.fill_area(np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]]), interior_style=1)


PRIMITIVES = P.PRIMITIVES
_OK = {fid: P.encode_reply(fid, 0, ()) for fid in PRIMITIVES}


class _PrimitiveRun:
    """Consecutive primitives of a batch for one target, stored with one append."""

    def __init__(self, interp: Interpreter):
        self.interp = interp
        self.target: int | None = None
        self.items: list[tuple[int, int, int, int, _Registers]] = []   # reply index, fid, words a:b, regs
        self.code: DisplayCode | None = None
        self.regs: _Registers | None = None
        self.regs_before: _Registers | None = None

    def add(self, target: int, reply_index: int, cmd: P.Command) -> None:
        interp = self.interp
        if self.target is None:
            self.target = target
            if target == UNSEGMENTED and interp.store.unsegmented is None:
                interp._registers.pop(UNSEGMENTED, None)     # the area starts afresh
            self.regs_before = (interp._registers.get(target) or _Registers()).copy()
            self.regs = self.regs_before.copy()
            self.code = _SegmentCode(self.regs)
        start = self.code.count
        trial = self.regs.copy()
        try:
            interp.build_primitive(self.code, trial, cmd)
        except Exception:
            if self.code.count != start:
                # a primitive that failed half-way: keep only the words before it, with the
                # registers as they were after them
                kept = self.code.words()[:start]
                self.code = _SegmentCode(self.regs)
                if kept.size:
                    self.code._emit(kept)
            raise
        self.code.registers(trial)
        self.regs = trial
        self.items.append((reply_index, cmd.function_id, start, self.code.count, trial.copy()))

    def flush(self, replies: list) -> None:
        if not self.items:
            return
        interp, store = self.interp, self.interp.store
        items, self.items = self.items, []
        words = self.code.words()
        try:
            addr = store.append(words, "OUTPUT PRIMITIVE")
        except GKSError:
            # Too big together: one append each, in call order.  After the first that fails the
            # rest fail too: their code relies on register words of the ones before them.
            failed = None
            regs = self.regs_before
            for reply_index, fid, a, b, after in items:
                title = P.FUNCTIONS[fid].title
                if failed is None:
                    try:
                        addr = store.append(words[a:b], title)
                        self._note(addr)
                        replies[reply_index] = _OK[fid]
                        regs = after
                        continue
                    except Exception as e:                   # noqa: BLE001
                        failed = e
                if isinstance(failed, GKSError):
                    failed = GKSError(failed.number, title, failed.detail)
                replies[reply_index] = interp._error(fid, b"", failed)
            interp._registers[self.target] = regs.copy()
            return
        except Exception as exc:                             # noqa: BLE001
            for reply_index, fid, *_ in items:
                replies[reply_index] = interp._error(fid, b"", exc)
            interp._registers[self.target] = self.regs_before.copy()
            return
        self._note(addr)
        for reply_index, fid, *_ in items:
            replies[reply_index] = _OK[fid]
        interp._registers[self.target] = self.regs

    def _note(self, addr: int) -> None:
        """The primitives just stored at ``addr`` carry the current pick identifier."""
        if self.target != UNSEGMENTED:
            store = self.interp.store
            self.interp.note_pick_id(self.target, addr - store.segment(self.target).start, self.interp.pick_id)
