"""The inquiries of the workstation description table and of the workstation state list (ISO 7942
5.11: 6.5, 6.6), answered by the firmware from its own state and ``firmware.interpreter.description``;
and the bundle tables with the aspect source flags (ISO 7942 4.4.4), applied when a primitive is drawn.
"""
from __future__ import annotations

import numpy as np

from firmware import protocol as P
from firmware.gks_errors import GKSError
from firmware.interpreter import description as D
from firmware.interpreter.input import CHOICE, LOCATOR, PICK, STRING, STROKE, VALUATOR

F = P.FunctionId
_KIND_OF_TABLE = ("polyline", "polymarker", "text", "fill", "pattern")
# ISO 7942 Annex B: "a representation for the specified ... index has not been defined / predefined"
_NOT_DEFINED = {"polyline": 61, "polymarker": 67, "text": 73, "fill": 81, "pattern": 88}
_NOT_PREDEFINED = {"polyline": 62, "polymarker": 68, "text": 74, "fill": 82, "pattern": 89}


class WorkstationInquiries:
    """A mixin of the interpreter: uses ``description``, ``representations``, ``asf``, the devices."""

    # ------------------------------------------------------------------ bundles
    def reset_bundles(self) -> None:
        """The bundle tables as the workstation opens: its predefined bundles (the description table)."""
        self.representations = {(kind, i): tuple(v.copy() if isinstance(v, np.ndarray) else v for v in rep)
                                for kind, table in D.PREDEFINED.items() for i, rep in table.items()}

    def bundle(self, kind: str) -> tuple:
        """The bundle the current index selects (entry 1 when that index has none: ISO 7942 4.4.4)."""
        rep = self.representations.get((kind, self.bundle_indices[kind]))
        if rep is None:
            rep = self.representations.get((kind, 1), D.PREDEFINED[kind][1])
        return rep

    def effective(self, name: str):
        """The value a primitive is drawn with: the individual attribute, or the bundle's (its ASF)."""
        k = D.ASF_ORDER.index(name)
        if self.asf[k] == D.INDIVIDUAL:
            return getattr(self, name)
        if k < 3:
            return self.bundle("polyline")[k]
        if k < 6:
            return self.bundle("polymarker")[k - 3]
        if k < 10:                                     # font and precision are one bundle entry each
            font, precision, expansion, spacing, colour = self.bundle("text")
            return (font, precision, expansion, spacing, colour)[{6: 0, 7: 2, 8: 3, 9: 4}[k]]
        return self.bundle("fill")[k - 10]

    def _representation(self, kind: str, args: tuple) -> None:
        index = args[0]
        title = {"fill": "SET FILL AREA REPRESENTATION"}.get(kind, f"SET {kind.upper()} REPRESENTATION")
        if (kind, index) not in self.representations and \
                sum(1 for k, _ in self.representations if k == kind) >= D.MAX_TABLE_ENTRIES:
            raise GKSError(300, title, f"the {kind} bundle table is full ({D.MAX_TABLE_ENTRIES} entries): "
                                       "redefine an index already in use")
        if kind == "text" and args[2] > 2:
            raise GKSError(2000, title, f"precision {args[2]}: give 0 STRING, 1 CHAR or 2 STROKE")
        if kind == "fill" and args[1] > 3:
            raise GKSError(2000, title, f"interior style {args[1]}: give 0 HOLLOW .. 3 HATCH")
        if kind == "pattern" and args[1].size > D.MAX_PATTERN_CELLS:
            raise GKSError(91, title, f"{args[1].shape} cells; a pattern holds at most {D.MAX_PATTERN_CELLS}")
        self.representations[(kind, index)] = tuple(
            a.copy() if isinstance(a, np.ndarray) else a for a in args[1:])

    # ------------------------------------------------------------------ handlers
    def inquiry_handlers(self) -> dict:
        d = self.description
        h = {
            F.INQUIRE_WORKSTATION_CATEGORY: self._typed(F.INQUIRE_WORKSTATION_CATEGORY, lambda: (d.category,)),
            F.INQUIRE_WORKSTATION_CLASSIFICATION: self._typed(F.INQUIRE_WORKSTATION_CLASSIFICATION, lambda: (d.classification,)),
            F.INQUIRE_POLYLINE_FACILITIES: self._typed(F.INQUIRE_POLYLINE_FACILITIES, d.polyline_facilities),
            F.INQUIRE_POLYMARKER_FACILITIES: self._typed(F.INQUIRE_POLYMARKER_FACILITIES, d.polymarker_facilities),
            F.INQUIRE_TEXT_FACILITIES: self._typed(F.INQUIRE_TEXT_FACILITIES, d.text_facilities),
            F.INQUIRE_FILL_AREA_FACILITIES: self._typed(F.INQUIRE_FILL_AREA_FACILITIES, d.fill_area_facilities),
            F.INQUIRE_PATTERN_FACILITIES: self._typed(F.INQUIRE_PATTERN_FACILITIES, d.pattern_facilities),
            F.INQUIRE_COLOUR_FACILITIES: self._typed(F.INQUIRE_COLOUR_FACILITIES, d.colour_facilities),
            F.INQUIRE_MAXIMUM_LENGTH_OF_WORKSTATION_STATE_TABLES: self._typed(F.INQUIRE_MAXIMUM_LENGTH_OF_WORKSTATION_STATE_TABLES, d.table_lengths),
            F.INQUIRE_NUMBER_OF_SEGMENT_PRIORITIES_SUPPORTED: self._typed(F.INQUIRE_NUMBER_OF_SEGMENT_PRIORITIES_SUPPORTED, d.segment_priorities),
            F.INQUIRE_DYNAMIC_MODIFICATION_OF_SEGMENT_ATTRIBUTES: self._typed(F.INQUIRE_DYNAMIC_MODIFICATION_OF_SEGMENT_ATTRIBUTES, d.dynamic_segment),
            F.INQUIRE_DYNAMIC_MODIFICATION_OF_WORKSTATION_ATTRIBUTES: self._typed(F.INQUIRE_DYNAMIC_MODIFICATION_OF_WORKSTATION_ATTRIBUTES, d.dynamic_workstation),
            F.INQUIRE_DEFAULT_DEFERRAL_STATE_VALUES: self._typed(F.INQUIRE_DEFAULT_DEFERRAL_STATE_VALUES, d.default_deferral),
            F.INQUIRE_WORKSTATION_TRANSFORMATION: lambda ws: (0, *self.ws_window, *self.ws_window,
                                                              *self.ws_viewport, *self.ws_viewport),
            F.INQUIRE_WORKSTATION_DEFERRAL_AND_UPDATE_STATES: self._deferral_and_update,
            F.INQUIRE_LIST_OF_BUNDLE_INDICES: self._list_of_indices,
            F.INQUIRE_LOGICAL_INPUT_DEVICE_STATE: self._device_state,
            F.INQUIRE_PIXEL_ARRAY_DIMENSIONS: self._pixel_array_dimensions,
            F.INQUIRE_PIXEL_ARRAY: self._pixel_array,
        }
        for fid, kind in ((F.INQUIRE_PREDEFINED_POLYLINE_REPRESENTATION, "polyline"),
                          (F.INQUIRE_PREDEFINED_POLYMARKER_REPRESENTATION, "polymarker"),
                          (F.INQUIRE_PREDEFINED_TEXT_REPRESENTATION, "text"),
                          (F.INQUIRE_PREDEFINED_FILL_AREA_REPRESENTATION, "fill"),
                          (F.INQUIRE_PREDEFINED_PATTERN_REPRESENTATION, "pattern")):
            h[fid] = self._predefined(fid, kind)
        h[F.INQUIRE_PREDEFINED_COLOUR_REPRESENTATION] = self._predefined_colour
        for fid, kind in ((F.INQUIRE_POLYLINE_REPRESENTATION, "polyline"),
                          (F.INQUIRE_POLYMARKER_REPRESENTATION, "polymarker"),
                          (F.INQUIRE_TEXT_REPRESENTATION, "text"), (F.INQUIRE_FILL_AREA_REPRESENTATION, "fill"),
                          (F.INQUIRE_PATTERN_REPRESENTATION, "pattern")):
            h[fid] = self._inquire_representation(fid, kind)
        for fid, cls in ((F.INQUIRE_DEFAULT_LOCATOR_DEVICE_DATA, LOCATOR),
                         (F.INQUIRE_DEFAULT_STROKE_DEVICE_DATA, STROKE),
                         (F.INQUIRE_DEFAULT_VALUATOR_DEVICE_DATA, VALUATOR),
                         (F.INQUIRE_DEFAULT_CHOICE_DEVICE_DATA, CHOICE), (F.INQUIRE_DEFAULT_PICK_DEVICE_DATA, PICK),
                         (F.INQUIRE_DEFAULT_STRING_DEVICE_DATA, STRING)):
            h[fid] = self._default_device_data(fid, cls)
        return h

    def _type_ok(self, title: str, ws_type: int) -> None:
        if ws_type not in (1, self.ws_type):
            raise GKSError(22, title, f"workstation type {ws_type}; this is a {self.device} workstation "
                                      f"(type {self.ws_type}, or 1 for any)")

    def _typed(self, fid: int, answer):
        title = P.FUNCTIONS[fid].title

        def handler(ws_type, *rest):
            self._type_ok(title, ws_type)
            return tuple(answer())
        return handler

    def _predefined(self, fid: int, kind: str):
        title = P.FUNCTIONS[fid].title

        def handler(ws_type, index):
            self._type_ok(title, ws_type)
            rep = D.PREDEFINED[kind].get(index)
            if rep is None:
                raise GKSError(_NOT_PREDEFINED[kind], title, f"index {index}: this workstation predefines "
                                                          f"{kind} bundles 1..{len(D.PREDEFINED[kind])}")
            return tuple(rep)
        return handler

    def _predefined_colour(self, ws_type, index):
        title = F.INQUIRE_PREDEFINED_COLOUR_REPRESENTATION.title
        self._type_ok(title, ws_type)
        rgb = self.description.predefined_colours.get(index)
        if rgb is None:
            raise GKSError(95, title, f"colour index {index}: this workstation predefines colours "
                                      f"0..{len(self.description.predefined_colours) - 1}")
        return rgb

    def _inquire_representation(self, fid: int, kind: str):
        title = P.FUNCTIONS[fid].title

        def handler(ws_id, index, value_type):
            rep = self.representations.get((kind, index))
            if rep is None:
                raise GKSError(_NOT_DEFINED[kind], title,
                               f"{kind} index {index} is not defined on this workstation")
            if value_type == D.REALIZED:
                return self._realized(kind, rep)
            return tuple(rep)
        return handler

    def _realized(self, kind: str, rep: tuple) -> tuple:
        """The values as this workstation draws them (ISO 7942 type of returned values REALIZED)."""
        from firmware.displaycode import HATCH_STYLES, LINETYPES, MARKER_TYPES
        colours = self.description.colour_table_length
        if kind == "polyline":
            t, w, c = rep
            return (t if t in LINETYPES else 1, 1.0, min(c, colours - 1))
        if kind == "polymarker":
            t, s, c = rep
            return (t if t in MARKER_TYPES else 3, s, min(c, colours - 1))
        if kind == "text":
            font, precision, expansion, spacing, c = rep
            return (1, D.STRING_PRECISION if precision != D.STROKE_PRECISION else precision, 1.0, spacing,
                    min(c, colours - 1))
        if kind == "fill":
            style, index, c = rep
            style = style if style in (D.HOLLOW, D.SOLID, D.HATCH) else D.HOLLOW
            return (style, index if style != D.HATCH or index in HATCH_STYLES else 1, min(c, colours - 1))
        return tuple(rep)

    def _list_of_indices(self, ws_id: int, table: int) -> tuple:
        if table == 5:
            defined = set(self.description.predefined_colours) | set(self.colour_table)
            return (np.array(sorted(defined), dtype=np.int32),)
        kind = _KIND_OF_TABLE[table]
        return (np.array(sorted(i for k, i in self.representations if k == kind), dtype=np.int32),)

    def _deferral_and_update(self, ws_id: int) -> tuple:
        empty = not self.store.names() and (self.store.unsegmented is None
                                             or self.store.unsegmented.code_words == 0)
        # the host library knows whether a regeneration is owed (it regenerates); the firmware: never
        return (*self.deferral, 1 if empty else 0, 0)

    def _default_device_data(self, fid: int, cls: int):
        title = P.FUNCTIONS[fid].title
        echo = self.description.echo_area()

        def handler(ws_type, device):
            self._type_ok(title, ws_type)
            if cls == PICK:
                self._pick_device(title, device)
                return (np.array([1], dtype=np.int32), *echo)
            self._logical(title, cls, device)
            types = np.array(self.echo_types(cls), dtype=np.int32)
            if cls == LOCATOR:
                return (0.5, 0.5, types, *echo)
            if cls == STROKE:
                return (D.MAX_STROKE_BUFFER, types, *echo)
            if cls == VALUATOR:
                return (0.5, types, *echo, 0.0, 1.0)
            if cls == CHOICE:
                return (D.CHOICES, types, *echo)
            return (D.MAX_STRING_BUFFER, types, *echo)
        return handler

    def _device_state(self, ws_id: int, cls: int, device: int) -> tuple:
        title = F.INQUIRE_LOGICAL_INPUT_DEVICE_STATE.title
        none_points = np.zeros((0, 2), dtype=np.float32)
        echo = self.description.echo_area()
        if cls == PICK:
            self._pick_device(title, device)
            status, segment, pick_id = self.pick_initial
            return (self.pick_mode, self.pick_echo, 1, 0, 0.0, 0.0, 0.0, 0.0, 0.0, status, 0, segment, pick_id,
                    none_points, "", *echo)
        d = self._logical(title, cls, device)
        x = y = value = 0.0
        status, choice, points, text, ntran = 0, 0, none_points, "", 0
        low, high = d.low, d.high
        if cls == LOCATOR:
            x, y = d.initial
            ntran = d.transformation
        elif cls == STROKE:
            points = np.asarray(d.initial, dtype=np.float32).reshape(-1, 2)
            ntran = d.transformation
        elif cls == VALUATOR:
            value = d.initial
        elif cls == CHOICE:
            status, choice = d.initial
        else:
            text = d.initial
        return (d.mode, d.echo, d.echo_type, ntran, x, y, value, low, high, status, choice, 0, 0, points, text,
                *echo)

    # ------------------------------------------------------------------ pixel readback
    def _pixel_block(self, title: str):
        block = getattr(self.machine, "pixel_block", None) if self.machine is not None else None
        if block is None:
            raise GKSError(40, title, f"a {self.device} workstation keeps no frame buffer to read back")
        return block

    def _pixel_array_dimensions(self, ws_id: int, px: float, py: float, qx: float, qy: float) -> tuple:
        """The columns and rows of frame-buffer pixels the NDC rectangle P..Q covers."""
        block = self._pixel_block(F.INQUIRE_PIXEL_ARRAY_DIMENSIONS.title)
        (ax, ay), (bx, by) = self.ndc_to_units([[px, py], [qx, qy]])
        (c0, r0), (c1, r1) = block(float(ax), float(ay), 0, 0), block(float(bx), float(by), 0, 0)
        return (min(abs(c1 - c0) + 1, 32767), min(abs(r1 - r0) + 1, 32767))

    def _pixel_array(self, ws_id: int, px: float, py: float, dcol: int, drow: int, columns: int, rows: int) -> tuple:
        """The colour indices of ``rows`` x ``columns`` pixels from ``dcol``, ``drow`` pixels right of and
        below the one holding NDC (px, py), to the right and downwards; ``invalid`` 1 (PRESENT) when
        some lie off the frame buffer (index -1)."""
        block = self._pixel_block(F.INQUIRE_PIXEL_ARRAY.title)
        (ux, uy), = self.ndc_to_units([[px, py]])
        out = block(float(ux), float(uy), int(columns), int(rows), int(dcol), int(drow))
        return (int((out < 0).any()), out.astype(np.int16))
