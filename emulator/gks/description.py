"""The level 2b inquiries of the host library: the GKS description table and state list (answered
here, from the kernel's own state) and the workstation description table and state list (asked of
the workstation's firmware over the line, ``firmware.interpreter.inquiries``).

ISO 7942 5.11.  Where the answer is a property of the device (its linetypes, colours, predefined
bundles, echo types, what it can change without a regeneration), it is the firmware's: an
inquiry that names a *workstation type* is asked of an open workstation of that type (type 1, any
Afterglow workstation: the first one open), since the description table lives in the firmware of
the device; with none open it is error 22 naming what to open.  Where the answer is GKS's own
state (the current attributes, the normalisation transformations, the segments and the
workstations they are on) it is answered on the host.

Bundles (ISO 7942 4.4.4).  SET ... REPRESENTATION changes an entry of a workstation's bundle table
(the firmware draws a primitive whose aspect source flag is BUNDLED with the entry its index
selects).  The display code holds the values a primitive was drawn with, so a new representation
shows on the primitives already stored at the next regeneration: the workstation's *new frame
necessary at update* is set, and UPDATE WORKSTATION (PERFORM) or REDRAW ALL SEGMENTS ON
WORKSTATION regenerates its segments from the host's segment records (``emulator.gks.wiss``).
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np

from emulator import registry
from emulator.gks.kernel import (
    MAX_ACTIVE_WORKSTATIONS, MAX_ASSOCIATED_WORKSTATIONS, MAX_OPEN_WORKSTATIONS, MI, MO, WISS, WS_TYPE_AFTERGLOW, F,
)
from emulator.gks.wiss import IDENTITY
from firmware import protocol as P
from firmware.gks_errors import GKSError
from firmware.protocol.functions import MAX_PIXEL_ARRAY
from firmware.protocol.gdp import GDP_NAMES, unknown_gdp
from firmware.protocol.rules import MAX_NTRAN

# ISO 7942 enumerations
LEVELS = ("0a", "0b", "0c", "1a", "1b", "1c", "2a", "2b", "2c")
L0A, L0B, L0C, L1A, L1B, L1C, L2A, L2B, L2C = range(9)
OUTPUT, INPUT, OUTIN, CATEGORY_WISS, CATEGORY_MO, CATEGORY_MI = range(6)
VECTOR, RASTER, OTHER = 0, 1, 2
IRG, IMM = 0, 1
BUNDLED, INDIVIDUAL = 0, 1
SET, REALIZED = 0, 1
NOMORE, MORE = 0, 1
NOTPENDING, PENDING = 0, 1
NOTEMPTY, EMPTY = 0, 1
NO, YES = 0, 1
POLYLINE_ATTRIBUTES, POLYMARKER_ATTRIBUTES, TEXT_ATTRIBUTES, FILL_AREA_ATTRIBUTES = 0, 1, 2, 3

MAX_PIXEL_CELLS = 1 << 20             # INQUIRE PIXEL ARRAY: at most a 1024 x 1024 block (1,024 replies)
_BUNDLE_TABLE = {"polyline": 0, "polymarker": 1, "text": 2, "fill area": 3, "pattern": 4, "colour": 5}
_REPRESENTATIONS = {int(F.SET_POLYLINE_REPRESENTATION), int(F.SET_POLYMARKER_REPRESENTATION),
                    int(F.SET_TEXT_REPRESENTATION), int(F.SET_FILL_AREA_REPRESENTATION),
                    int(F.SET_PATTERN_REPRESENTATION)}
# the individual attributes, in the order of SET ASPECT SOURCE FLAGS, with GKS's defaults
_INDIVIDUAL = ((F.SET_LINETYPE, 1), (F.SET_LINEWIDTH_SCALE_FACTOR, 1.0), (F.SET_POLYLINE_COLOUR_INDEX, 1),
               (F.SET_MARKER_TYPE, 3), (F.SET_MARKER_SIZE_SCALE_FACTOR, 1.0), (F.SET_POLYMARKER_COLOUR_INDEX, 1),
               (F.SET_TEXT_FONT_AND_PRECISION, (1, 0)), (F.SET_CHARACTER_EXPANSION_FACTOR, 1.0),
               (F.SET_CHARACTER_SPACING, 0.0), (F.SET_TEXT_COLOUR_INDEX, 1), (F.SET_FILL_AREA_INTERIOR_STYLE, 0),
               (F.SET_FILL_AREA_STYLE_INDEX, 1), (F.SET_FILL_AREA_COLOUR_INDEX, 1))


class PrimitiveAttributes(NamedTuple):
    """INQUIRE CURRENT PRIMITIVE ATTRIBUTE VALUES (world coordinates where GKS gives them)."""
    polyline_index: int
    polymarker_index: int
    text_index: int
    char_height: float
    char_up_vector: tuple
    char_width: float
    char_base_vector: tuple
    text_path: int
    text_alignment: tuple
    fill_area_index: int
    pattern_width_vector: tuple
    pattern_height_vector: tuple
    pattern_reference_point: tuple


class IndividualAttributes(NamedTuple):
    """INQUIRE CURRENT INDIVIDUAL ATTRIBUTE VALUES."""
    linetype: int
    linewidth_scale_factor: float
    polyline_colour_index: int
    marker_type: int
    marker_size_scale_factor: float
    polymarker_colour_index: int
    text_font_and_precision: tuple
    char_expansion_factor: float
    char_spacing: float
    text_colour_index: int
    fill_area_interior_style: int
    fill_area_style_index: int
    fill_area_colour_index: int
    aspect_source_flags: tuple


class DeviceState(NamedTuple):
    """INQUIRE ... DEVICE STATE: mode, echo switch, the initial value, prompt and echo type, echo area
    (device coordinates).  ``initial`` is the class's measure: LOCATOR (transformation, (x, y) WC),
    STROKE (transformation, points WC), VALUATOR value (with ``low``, ``high``), CHOICE (status,
    choice), PICK (status, segment, pick id), STRING text."""
    mode: int
    echo: int
    initial: object
    echo_type: int
    echo_area: tuple
    low: float = 0.0
    high: float = 1.0


class Descriptions:
    """The level 2b inquiries and the bundle functions (a mixin of ``GKS``)."""

    # ------------------------------------------------------------------ GKS description table, state list
    def inquire_level_of_gks(self) -> int:
        """L2B (7): every output function, segments with the WISS, input in all three modes."""
        self._any_open("INQUIRE LEVEL OF GKS")
        return L2B

    def inquire_list_of_available_workstation_types(self) -> list[int]:
        """1 (any Afterglow workstation), each device's type (the registry), WISS, MO and MI."""
        self._any_open("INQUIRE LIST OF AVAILABLE WORKSTATION TYPES")
        return sorted({WS_TYPE_AFTERGLOW, *registry.workstation_types().values(), WISS, MO, MI})

    def inquire_workstation_maximum_numbers(self) -> tuple[int, int, int]:
        """(open, active, associated with a segment) at most at once."""
        self._any_open("INQUIRE WORKSTATION MAXIMUM NUMBERS")
        return MAX_OPEN_WORKSTATIONS, MAX_ACTIVE_WORKSTATIONS, MAX_ASSOCIATED_WORKSTATIONS

    def inquire_maximum_normalization_transformation_number(self) -> int:
        self._any_open("INQUIRE MAXIMUM NORMALIZATION TRANSFORMATION NUMBER")
        return MAX_NTRAN

    def _attr(self, fid, default):
        args = self._attrs.get(int(fid))
        if args is None:
            return default
        return args[0] if len(args) == 1 else tuple(args)

    def inquire_current_primitive_attribute_values(self) -> PrimitiveAttributes:
        self._any_open("INQUIRE CURRENT PRIMITIVE ATTRIBUTE VALUES")
        h = float(self.char_height)
        ux, uy = self.char_up
        norm = float(np.hypot(ux, uy)) or 1.0
        # the character width and base vector: the height's, turned a quarter clockwise from up
        # (ISO 7942 4.4.5; the font's own width/height ratio is the workstation's)
        base = (h * uy / norm, -h * ux / norm)
        size = self._attr(F.SET_PATTERN_SIZE, (1.0, 1.0))
        return PrimitiveAttributes(
            int(self._attr(F.SET_POLYLINE_INDEX, 1)), int(self._attr(F.SET_POLYMARKER_INDEX, 1)),
            int(self._attr(F.SET_TEXT_INDEX, 1)), h, (float(ux), float(uy)), h, base,
            int(self._attr(F.SET_TEXT_PATH, 0)), tuple(int(v) for v in self._attr(F.SET_TEXT_ALIGNMENT, (0, 0))),
            int(self._attr(F.SET_FILL_AREA_INDEX, 1)), (float(size[0]), 0.0), (0.0, float(size[1])),
            tuple(float(v) for v in self._attr(F.SET_PATTERN_REFERENCE_POINT, (0.0, 0.0))))

    def inquire_current_individual_attribute_values(self) -> IndividualAttributes:
        self._any_open("INQUIRE CURRENT INDIVIDUAL ATTRIBUTE VALUES")
        values = [self._attr(fid, default) for fid, default in _INDIVIDUAL]
        values[6] = tuple(int(v) for v in values[6])
        asf = tuple(int(v) for v in self._attr(F.SET_ASPECT_SOURCE_FLAGS, (INDIVIDUAL,) * 13))
        return IndividualAttributes(*values, asf)

    def inquire_current_pick_identifier_value(self) -> int:
        self._any_open("INQUIRE CURRENT PICK IDENTIFIER VALUE")
        return int(self._attr(F.SET_PICK_IDENTIFIER, 0))

    inquire_pick_identifier = inquire_current_pick_identifier_value

    def inquire_list_of_normalization_transformation_numbers(self) -> list[int]:
        """The transformations in decreasing viewport input priority (SET VIEWPORT INPUT PRIORITY)."""
        self._any_open("INQUIRE LIST OF NORMALIZATION TRANSFORMATION NUMBERS")
        self._input_state()
        return list(self._priority)

    def inquire_set_of_segment_names_on_workstation(self, ws_id: int) -> list[int]:
        fn = "INQUIRE SET OF SEGMENT NAMES ON WORKSTATION"
        self._enter(fn, *P.rules.WS_OPEN, error=7)
        ws = self._ws_of(ws_id, fn)
        if ws.is_metafile and ws.ws_type == MI:
            raise GKSError(33, fn, f"workstation {ws_id} is a metafile input (MI): it stores no segments")
        return sorted(n for n, on in self._segments.items() if ws.ws_id in on)

    def inquire_set_of_associated_workstations(self, name: int) -> list[int]:
        fn = "INQUIRE SET OF ASSOCIATED WORKSTATIONS"
        self._enter(fn, *P.rules.WS_OPEN, error=7)
        if not P.rules.valid_name(name):
            raise GKSError(120, fn, f"{name!r} is not a valid segment name (1..{P.rules.MAX_SEGMENT_NAME})")
        if int(name) not in self._segments:
            raise GKSError(122, fn, f"segment {name} does not exist")
        return sorted(self._segments[int(name)])

    def inquire_more_simultaneous_events(self) -> int:
        """NOMORE: each trigger of an Afterglow workstation fires one device, so no event report has
        a simultaneous partner (ISO 7942 4.8.4)."""
        self._enter("INQUIRE MORE SIMULTANEOUS EVENTS", *P.rules.WS_OPEN, error=7)
        return NOMORE

    def inquire_generalized_drawing_primitive(self, ws_type: int, gdp_id: int) -> tuple[int, ...]:
        """The sets of attributes a GDP is drawn with: every Afterglow GDP is a curve drawn with the
        polyline attributes (``firmware.protocol.gdp``)."""
        fn = "INQUIRE GENERALIZED DRAWING PRIMITIVE"
        self._any_open(fn)
        self._ws_type_known(fn, ws_type)
        if isinstance(gdp_id, bool) or not isinstance(gdp_id, (int, np.integer)) or int(gdp_id) not in GDP_NAMES:
            raise GKSError(41, fn, unknown_gdp(gdp_id))
        return (POLYLINE_ATTRIBUTES,)

    # ------------------------------------------------------------------ the workstation description table
    def _ws_type_known(self, fn: str, ws_type, output: bool = True) -> None:
        if isinstance(ws_type, bool) or not isinstance(ws_type, (int, np.integer)) or ws_type < 1:
            raise GKSError(22, fn, f"workstation type {ws_type!r}")
        if int(ws_type) in (WISS, MO, MI):
            if output:
                raise GKSError(39, fn, f"workstation type {ws_type} is the WISS or a metafile: it has no "
                                       "description table of an output device")
            raise GKSError(38, fn, f"workstation type {ws_type} is the WISS or a metafile: it has no input devices")
        if int(ws_type) != WS_TYPE_AFTERGLOW and int(ws_type) not in registry.workstation_types().values():
            raise GKSError(23, fn, f"workstation type {ws_type}: the types are "
                                   f"{self.inquire_list_of_available_workstation_types()}")

    def _device_type(self, ws) -> int:
        t = getattr(ws, "device_type", None)
        if t is None:
            _, t = self._ask(ws, F.INQUIRE_WORKSTATION_CONNECTION_AND_TYPE, ws.ws_id)
            ws.device_type = t = int(t)
        return t

    def _ask_type(self, fid: int, ws_type, *args, output: bool = True) -> tuple:
        """Ask the workstation description table of ``ws_type`` of an open workstation of that type."""
        spec = P.FUNCTIONS[fid]
        self._fn = spec.title
        self._any_open(spec.title)
        self._ws_type_known(spec.title, ws_type, output)
        self._check(fid, int(ws_type), *args)
        for ws in self._ws.values():
            if ws.is_wiss or ws.is_metafile:
                continue
            if int(ws_type) == WS_TYPE_AFTERGLOW or self._device_type(ws) == int(ws_type):
                return self._ask(ws, fid, self._device_type(ws), *args)
        names = {t: n for n, t in registry.workstation_types().items()}
        raise GKSError(22, spec.title, f"no workstation of type {ws_type} ({names.get(int(ws_type), 'any')}) is "
                                       "open: the description table is its firmware's; open one to ask it")

    def inquire_workstation_category(self, ws_type: int) -> int:
        """0 OUTPUT, 1 INPUT, 2 OUTIN (every Afterglow device), 3 WISS, 4 MO, 5 MI."""
        if ws_type in (WISS, MO, MI) and not isinstance(ws_type, bool):
            self._any_open("INQUIRE WORKSTATION CATEGORY")
            return {WISS: CATEGORY_WISS, MO: CATEGORY_MO, MI: CATEGORY_MI}[ws_type]
        return int(self._ask_type(F.INQUIRE_WORKSTATION_CATEGORY, ws_type)[0])

    def inquire_workstation_classification(self, ws_type: int) -> int:
        """0 VECTOR, 1 RASTER, 2 OTHER."""
        return int(self._ask_type(F.INQUIRE_WORKSTATION_CLASSIFICATION, ws_type)[0])

    def inquire_polyline_facilities(self, ws_type: int) -> tuple:
        """(linetypes, number of linewidths, nominal, minimum, maximum linewidth (DC), predefined bundles)."""
        types, n, nominal, lo, hi, predefined = self._ask_type(F.INQUIRE_POLYLINE_FACILITIES, ws_type)
        return [int(t) for t in types], int(n), float(nominal), float(lo), float(hi), int(predefined)

    def inquire_polymarker_facilities(self, ws_type: int) -> tuple:
        """(marker types, number of sizes (0: continuous), nominal, minimum, maximum size (DC), predefined)."""
        types, n, nominal, lo, hi, predefined = self._ask_type(F.INQUIRE_POLYMARKER_FACILITIES, ws_type)
        return [int(t) for t in types], int(n), float(nominal), float(lo), float(hi), int(predefined)

    def inquire_text_facilities(self, ws_type: int) -> tuple:
        """(font and precision pairs, number of heights, min, max height (DC), number of expansion
        factors, min, max expansion, predefined text bundles)."""
        fonts, precs, nh, hmin, hmax, ne, emin, emax, predefined = self._ask_type(F.INQUIRE_TEXT_FACILITIES, ws_type)
        return ([(int(f), int(p)) for f, p in zip(fonts, precs)], int(nh), float(hmin), float(hmax), int(ne),
                float(emin), float(emax), int(predefined))

    def inquire_fill_area_facilities(self, ws_type: int) -> tuple:
        """(interior styles, hatch styles, predefined fill area bundles)."""
        styles, hatches, predefined = self._ask_type(F.INQUIRE_FILL_AREA_FACILITIES, ws_type)
        return [int(s) for s in styles], [int(h) for h in hatches], int(predefined)

    def inquire_pattern_facilities(self, ws_type: int) -> int:
        """The number of predefined pattern representations."""
        return int(self._ask_type(F.INQUIRE_PATTERN_FACILITIES, ws_type)[0])

    def inquire_colour_facilities(self, ws_type: int) -> tuple[int, int, int]:
        """(number of colours or intensities, 0 MONOCHROME / 1 COLOUR, predefined colour indices)."""
        n, available, predefined = self._ask_type(F.INQUIRE_COLOUR_FACILITIES, ws_type)
        return int(n), int(available), int(predefined)

    def _predefined(self, fid, ws_type, index) -> tuple:
        index = self._int(P.FUNCTIONS[fid].title, index, "index")
        return self._ask_type(fid, ws_type, index)

    def inquire_predefined_polyline_representation(self, ws_type: int, index: int) -> tuple:
        t, w, c = self._predefined(F.INQUIRE_PREDEFINED_POLYLINE_REPRESENTATION, ws_type, index)
        return int(t), float(w), int(c)

    def inquire_predefined_polymarker_representation(self, ws_type: int, index: int) -> tuple:
        t, s, c = self._predefined(F.INQUIRE_PREDEFINED_POLYMARKER_REPRESENTATION, ws_type, index)
        return int(t), float(s), int(c)

    def inquire_predefined_text_representation(self, ws_type: int, index: int) -> tuple:
        font, prec, exp, spacing, c = self._predefined(F.INQUIRE_PREDEFINED_TEXT_REPRESENTATION, ws_type, index)
        return (int(font), int(prec)), float(exp), float(spacing), int(c)

    def inquire_predefined_fill_area_representation(self, ws_type: int, index: int) -> tuple:
        style, si, c = self._predefined(F.INQUIRE_PREDEFINED_FILL_AREA_REPRESENTATION, ws_type, index)
        return int(style), int(si), int(c)

    def inquire_predefined_pattern_representation(self, ws_type: int, index: int) -> np.ndarray:
        (colours,) = self._predefined(F.INQUIRE_PREDEFINED_PATTERN_REPRESENTATION, ws_type, index)
        return np.asarray(colours, dtype=np.int64)

    def inquire_predefined_colour_representation(self, ws_type: int, index: int) -> tuple:
        r, g, b = self._predefined(F.INQUIRE_PREDEFINED_COLOUR_REPRESENTATION, ws_type, index)
        return float(r), float(g), float(b)

    def inquire_maximum_length_of_workstation_state_tables(self, ws_type: int) -> tuple:
        """(polyline, polymarker, text, fill area, pattern bundle table entries, colour table entries)."""
        return tuple(int(v) for v in self._ask_type(F.INQUIRE_MAXIMUM_LENGTH_OF_WORKSTATION_STATE_TABLES, ws_type))

    def inquire_number_of_segment_priorities_supported(self, ws_type: int) -> int:
        """0: a continuous range of priorities in [0, 1]."""
        return int(self._ask_type(F.INQUIRE_NUMBER_OF_SEGMENT_PRIORITIES_SUPPORTED, ws_type)[0])

    def inquire_dynamic_modification_of_segment_attributes(self, ws_type: int) -> tuple:
        """(transformation, visible->invisible, invisible->visible, highlighting, priority, adding
        primitives, deletion): each 0 IRG (needs a regeneration) or 1 IMM (at once)."""
        return tuple(int(v) for v in self._ask_type(F.INQUIRE_DYNAMIC_MODIFICATION_OF_SEGMENT_ATTRIBUTES, ws_type))

    def inquire_dynamic_modification_of_workstation_attributes(self, ws_type: int) -> tuple:
        """(polyline, polymarker, text, fill area, pattern, colour representation, workstation
        transformation): each 0 IRG or 1 IMM."""
        return tuple(int(v) for v in
                     self._ask_type(F.INQUIRE_DYNAMIC_MODIFICATION_OF_WORKSTATION_ATTRIBUTES, ws_type))

    def inquire_default_deferral_state_values(self, ws_type: int) -> tuple[int, int]:
        """(deferral mode 0 ASAP .. 3 ASTI, implicit regeneration 0 SUPPRESSED / 1 ALLOWED)."""
        mode, regen = self._ask_type(F.INQUIRE_DEFAULT_DEFERRAL_STATE_VALUES, ws_type)
        return int(mode), int(regen)

    def _default_data(self, fid, ws_type, device) -> tuple:
        device = self._int(P.FUNCTIONS[fid].title, device, "device number")
        return self._ask_type(fid, ws_type, device, output=False)

    def inquire_default_locator_device_data(self, ws_type: int, device: int = 1) -> tuple:
        """(initial position (NDC), echo types, echo area (DC))."""
        x, y, types, *area = self._default_data(F.INQUIRE_DEFAULT_LOCATOR_DEVICE_DATA, ws_type, device)
        return (float(x), float(y)), [int(t) for t in types], tuple(float(v) for v in area)

    def inquire_default_stroke_device_data(self, ws_type: int, device: int = 1) -> tuple:
        """(input buffer size in points, echo types, echo area)."""
        n, types, *area = self._default_data(F.INQUIRE_DEFAULT_STROKE_DEVICE_DATA, ws_type, device)
        return int(n), [int(t) for t in types], tuple(float(v) for v in area)

    def inquire_default_valuator_device_data(self, ws_type: int, device: int = 1) -> tuple:
        """(initial value, echo types, echo area, (low, high))."""
        v, types, *rest = self._default_data(F.INQUIRE_DEFAULT_VALUATOR_DEVICE_DATA, ws_type, device)
        return float(v), [int(t) for t in types], tuple(float(x) for x in rest[:4]), (float(rest[4]), float(rest[5]))

    def inquire_default_choice_device_data(self, ws_type: int, device: int = 1) -> tuple:
        """(number of choices, echo types, echo area)."""
        n, types, *area = self._default_data(F.INQUIRE_DEFAULT_CHOICE_DEVICE_DATA, ws_type, device)
        return int(n), [int(t) for t in types], tuple(float(v) for v in area)

    def inquire_default_pick_device_data(self, ws_type: int, device: int = 1) -> tuple:
        """(echo types, echo area); 140 on a workstation without a light pen."""
        types, *area = self._default_data(F.INQUIRE_DEFAULT_PICK_DEVICE_DATA, ws_type, device)
        return [int(t) for t in types], tuple(float(v) for v in area)

    def inquire_default_string_device_data(self, ws_type: int, device: int = 1) -> tuple:
        """(input buffer size in characters, echo types, echo area)."""
        n, types, *area = self._default_data(F.INQUIRE_DEFAULT_STRING_DEVICE_DATA, ws_type, device)
        return int(n), [int(t) for t in types], tuple(float(v) for v in area)

    # ------------------------------------------------------------------ the workstation state list
    def _ask_ws(self, fid: int, ws_id, *args) -> tuple:
        ws = self._inquiry_ws(fid, ws_id, *args)
        return self._ask(ws, fid, ws.ws_id, *args)

    def inquire_workstation_transformation(self, ws_id: int) -> tuple:
        """(update state 0 NOTPENDING / 1 PENDING, requested window, current window (NDC), requested
        viewport, current viewport (DC)): the workstation applies a new one at once."""
        v = self._ask_ws(F.INQUIRE_WORKSTATION_TRANSFORMATION, ws_id)
        rects = [tuple(float(x) for x in v[1 + 4 * k:5 + 4 * k]) for k in range(4)]
        return (int(v[0]), *rects)

    def inquire_workstation_deferral_and_update_states(self, ws_id: int) -> tuple[int, int, int, int]:
        """(deferral mode, implicit regeneration mode, display surface 0 NOTEMPTY / 1 EMPTY, new frame
        necessary at update 0 NO / 1 YES)."""
        ws = self._inquiry_ws(F.INQUIRE_WORKSTATION_DEFERRAL_AND_UPDATE_STATES, ws_id)
        _, regen, empty, _ = self._ask(ws, F.INQUIRE_WORKSTATION_DEFERRAL_AND_UPDATE_STATES, ws.ws_id)
        return int(ws.deferral), int(regen), int(empty), int(bool(getattr(ws, "new_frame", False)))

    def _list_of_indices(self, ws_id, table: str) -> list[int]:
        (indices,) = self._ask_ws(F.INQUIRE_LIST_OF_BUNDLE_INDICES, ws_id, _BUNDLE_TABLE[table])
        return [int(i) for i in indices]

    def inquire_list_of_polyline_indices(self, ws_id: int) -> list[int]:
        return self._list_of_indices(ws_id, "polyline")

    def inquire_list_of_polymarker_indices(self, ws_id: int) -> list[int]:
        return self._list_of_indices(ws_id, "polymarker")

    def inquire_list_of_text_indices(self, ws_id: int) -> list[int]:
        return self._list_of_indices(ws_id, "text")

    def inquire_list_of_fill_area_indices(self, ws_id: int) -> list[int]:
        return self._list_of_indices(ws_id, "fill area")

    def inquire_list_of_pattern_indices(self, ws_id: int) -> list[int]:
        return self._list_of_indices(ws_id, "pattern")

    def inquire_list_of_colour_indices(self, ws_id: int) -> list[int]:
        return self._list_of_indices(ws_id, "colour")

    def _representation_of(self, fid, ws_id, index, value_type) -> tuple:
        fn = P.FUNCTIONS[fid].title
        index, value_type = self._int(fn, index, "index"), self._int(fn, value_type, "type of returned values")
        return self._ask_ws(fid, ws_id, index, value_type)

    def inquire_polyline_representation(self, ws_id: int, index: int, value_type: int = SET) -> tuple:
        """(linetype, linewidth scale factor, colour index) of bundle ``index``; REALIZED: as drawn."""
        t, w, c = self._representation_of(F.INQUIRE_POLYLINE_REPRESENTATION, ws_id, index, value_type)
        return int(t), float(w), int(c)

    def inquire_polymarker_representation(self, ws_id: int, index: int, value_type: int = SET) -> tuple:
        t, s, c = self._representation_of(F.INQUIRE_POLYMARKER_REPRESENTATION, ws_id, index, value_type)
        return int(t), float(s), int(c)

    def inquire_text_representation(self, ws_id: int, index: int, value_type: int = SET) -> tuple:
        """((font, precision), expansion, spacing, colour index)."""
        f, p, e, s, c = self._representation_of(F.INQUIRE_TEXT_REPRESENTATION, ws_id, index, value_type)
        return (int(f), int(p)), float(e), float(s), int(c)

    def inquire_fill_area_representation(self, ws_id: int, index: int, value_type: int = SET) -> tuple:
        """(interior style, style index, colour index)."""
        st, si, c = self._representation_of(F.INQUIRE_FILL_AREA_REPRESENTATION, ws_id, index, value_type)
        return int(st), int(si), int(c)

    def inquire_pattern_representation(self, ws_id: int, index: int, value_type: int = SET) -> np.ndarray:
        (colours,) = self._representation_of(F.INQUIRE_PATTERN_REPRESENTATION, ws_id, index, value_type)
        return np.asarray(colours, dtype=np.int64)

    def _device_state(self, ws_id, cls: int, device) -> DeviceState:
        fid = F.INQUIRE_LOGICAL_INPUT_DEVICE_STATE
        device = self._int(fid.title, device, "device number")
        ws = self._inquiry_ws(fid, ws_id, cls, device)
        (mode, echo, echo_type, ntran, x, y, value, low, high, status, choice, segment, pick_id, points, text,
         *area) = self._ask(ws, fid, ws.ws_id, cls, device)
        ntran = int(ntran) if 0 <= ntran <= MAX_NTRAN else 0
        if cls == 1:
            (wx, wy), = self._ndc_to_wc_of(ntran, [[x, y]])
            initial = (ntran, (float(wx), float(wy)))
        elif cls == 2:
            initial = (ntran, self._ndc_to_wc_of(ntran, points))
        elif cls == 3:
            initial = float(value)
        elif cls == 4:
            initial = (int(status), int(choice))
        elif cls == 5:
            initial = (int(status), int(segment), int(pick_id))
        else:
            initial = str(text)
        return DeviceState(int(mode), int(echo), initial, int(echo_type), tuple(float(v) for v in area),
                           float(low), float(high))

    def inquire_locator_device_state(self, ws_id: int, device: int = 1) -> DeviceState:
        return self._device_state(ws_id, 1, device)

    def inquire_stroke_device_state(self, ws_id: int, device: int = 1) -> DeviceState:
        return self._device_state(ws_id, 2, device)

    def inquire_valuator_device_state(self, ws_id: int, device: int = 1) -> DeviceState:
        return self._device_state(ws_id, 3, device)

    def inquire_choice_device_state(self, ws_id: int, device: int = 1) -> DeviceState:
        return self._device_state(ws_id, 4, device)

    def inquire_pick_device_state(self, ws_id: int, device: int = 1) -> DeviceState:
        return self._device_state(ws_id, 5, device)

    def inquire_string_device_state(self, ws_id: int, device: int = 1) -> DeviceState:
        return self._device_state(ws_id, 6, device)

    # ------------------------------------------------------------------ bundles (ISO 7942 4.4.4)
    def set_aspect_source_flags(self, flags) -> None:
        """The 13 aspect source flags (0 BUNDLED, 1 INDIVIDUAL) in ISO 7942's order: linetype, linewidth,
        polyline colour, marker type, marker size, polymarker colour, text font and precision,
        expansion, spacing, text colour, interior style, style index, fill area colour."""
        fn = F.SET_ASPECT_SOURCE_FLAGS.title
        flags = [self._int(fn, f, "aspect source flag") for f in flags]
        if len(flags) != 13:
            raise GKSError(2000, fn, f"{len(flags)} flags: give 13 (0 BUNDLED or 1 INDIVIDUAL each)")
        self._attribute(F.SET_ASPECT_SOURCE_FLAGS, *flags)

    def _representation(self, fid: int, ws_id, *args) -> None:
        """A SET ... REPRESENTATION: sent, and the workstation owes a new frame if it shows segments."""
        self._check(fid, ws_id, *args)
        ws = self._ws[int(ws_id)]
        ws.send(self._encode(P.FUNCTIONS[fid].title, fid, ws.ws_id, *args), fid)
        if not (ws.is_wiss or ws.is_metafile) and any(ws.ws_id in on for on in self._segments.values()):
            ws.new_frame = True

    def set_polyline_representation(self, ws_id: int, index: int, linetype: int, width_scale: float,
                                    colour_index: int) -> None:
        fn = F.SET_POLYLINE_REPRESENTATION.title
        self._representation(F.SET_POLYLINE_REPRESENTATION, ws_id, self._int(fn, index, "index"),
                             self._int(fn, linetype, "linetype"), self._num(fn, width_scale, "width"),
                             self._int(fn, colour_index, "colour index"))

    def set_polymarker_representation(self, ws_id: int, index: int, marker_type: int, size_scale: float,
                                      colour_index: int) -> None:
        fn = F.SET_POLYMARKER_REPRESENTATION.title
        self._representation(F.SET_POLYMARKER_REPRESENTATION, ws_id, self._int(fn, index, "index"),
                             self._int(fn, marker_type, "marker type"), self._num(fn, size_scale, "size"),
                             self._int(fn, colour_index, "colour index"))

    def set_text_representation(self, ws_id: int, index: int, font: int, precision: int, expansion: float,
                                spacing: float, colour_index: int) -> None:
        fn = F.SET_TEXT_REPRESENTATION.title
        self._representation(F.SET_TEXT_REPRESENTATION, ws_id, self._int(fn, index, "index"),
                             self._int(fn, font, "font"), self._int(fn, precision, "precision"),
                             self._num(fn, expansion, "expansion"), self._num(fn, spacing, "spacing"),
                             self._int(fn, colour_index, "colour index"))

    def set_fill_area_representation(self, ws_id: int, index: int, style: int, style_index: int,
                                     colour_index: int) -> None:
        fn = F.SET_FILL_AREA_REPRESENTATION.title
        self._representation(F.SET_FILL_AREA_REPRESENTATION, ws_id, self._int(fn, index, "index"),
                             self._int(fn, style, "interior style"), self._int(fn, style_index, "style index"),
                             self._int(fn, colour_index, "colour index"))

    def set_pattern_representation(self, ws_id: int, index: int, colour_indices) -> None:
        fn = F.SET_PATTERN_REPRESENTATION.title
        try:
            colours = np.asarray(colour_indices, dtype=np.int64)
        except (TypeError, ValueError):
            raise GKSError(91, fn, "the pattern is a 2-D array of colour indices") from None
        if colours.ndim != 2 or colours.size == 0:
            raise GKSError(91, fn, f"pattern of shape {colours.shape}: give a non-empty 2-D array")
        if colours.min() < 0:
            raise GKSError(92, fn, f"colour index {int(colours.min())}")
        self._representation(F.SET_PATTERN_REPRESENTATION, ws_id, self._int(fn, index, "index"), colours)

    def _regenerate(self, ws) -> None:
        """Store every segment of ``ws`` again from the host's records (a new frame: the bundles,
        colours and workstation transformation in force now apply to every primitive).  Not while a
        segment is open (the workstation cannot create another): the new frame stays owed."""
        if self._open_segment is not None or ws.is_wiss or ws.is_metafile:
            return
        for name in sorted(n for n, on in self._segments.items() if ws.ws_id in on):
            rec = self._records.get(name)
            if rec is None or name == self._open_segment:
                continue
            bake = rec.matrix if ws.ws_id in rec.baked else IDENTITY
            self._store_again(ws, rec, bake)
            if ws.ws_id not in rec.baked and not np.array_equal(rec.matrix, IDENTITY):
                self._transform_on(ws, rec, rec.matrix)
        ws.new_frame = False

    # ------------------------------------------------------------------ pixel readback (ISO 7942 5.11)
    def inquire_pixel_array_dimensions(self, ws_id: int, p, q) -> tuple[int, int]:
        """(columns, rows) of the frame-buffer pixels the rectangle with corners ``p``, ``q`` (world
        coordinates) covers; 40 on a workstation with no frame buffer."""
        fid = F.INQUIRE_PIXEL_ARRAY_DIMENSIONS
        self._fn = fid.title
        ws = self._inquiry_ws(fid, ws_id, 0.0, 0.0, 0.0, 0.0)
        (ax, ay), (bx, by) = self._to_ndc([p, q])
        columns, rows = self._ask(ws, fid, ws.ws_id, float(ax), float(ay), float(bx), float(by))
        return int(columns), int(rows)

    def inquire_pixel_array(self, ws_id: int, p, columns: int, rows: int) -> tuple[int, np.ndarray]:
        """(invalid values 0 ABSENT / 1 PRESENT, colour indices rows x columns) of the pixels from the
        one holding ``p`` (world coordinates) to the right and downwards, -1 where a pixel lies off
        the frame buffer; asked band by band (at most ``MAX_PIXEL_ARRAY`` cells a reply)."""
        fid = F.INQUIRE_PIXEL_ARRAY
        fn = fid.title
        self._fn = fn
        columns, rows = self._int(fn, columns, "columns"), self._int(fn, rows, "rows")
        if not (1 <= columns <= 32767 and 1 <= rows <= 32767) or columns * rows > MAX_PIXEL_CELLS:
            raise GKSError(91, fn, f"{columns} x {rows} pixels: give 1 .. 32767 of each, "
                                   f"at most {MAX_PIXEL_CELLS} in all")
        ws = self._inquiry_ws(fid, ws_id, 0.0, 0.0, 0, 0, 1, 1)
        (x, y), = self._to_ndc([p])
        out = np.empty((rows, columns), dtype=np.int64)
        invalid = 0
        width = min(columns, MAX_PIXEL_ARRAY)
        band = max(1, MAX_PIXEL_ARRAY // width)
        for c0 in range(0, columns, width):
            w = min(width, columns - c0)
            for r0 in range(0, rows, band):
                h = min(band, rows - r0)
                bad, block = self._ask(ws, fid, ws.ws_id, float(x), float(y), c0, r0, w, h)
                out[r0:r0 + h, c0:c0 + w] = block
                invalid |= int(bad)
        return invalid, out
