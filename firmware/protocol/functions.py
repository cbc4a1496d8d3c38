"""The function table: every GKS function on the wire, its id, argument and result formats, and its rules.

Function identifications 0..109 follow the order of the GKS function list
(ISO 7942:1985 clause 5; the same numbers the FORTRAN and C bindings use to
identify the function in ERROR HANDLING, e.g. GR's gkscore.h: OPEN_GKS 0,
POLYLINE 12, SET_COLOR_REP 48, CREATE_SEG 56, INITIALIZE_LOCATOR 69,
REQUEST_LOCATOR 81, EVAL_XFORM_MATRIX 105).  Argument lists follow the
functions' parameters in the standard; the host library keeps what never needs
to reach the workstation (the error file of OPEN GKS, for instance).

Each entry carries its GKS rules (``firmware.protocol.rules``): the operating
states it may be called in, and the checks of its arguments, in the order the
standard (and for segments the course notes) make them.  A function whose
first parameter is ``ws_id`` also checks that identifier (20, 25).  Both ends
evaluate ``FunctionSpec.check(view, args)``.  ``FunctionId`` is the enum of
the ids, generated from this table.
"""
from __future__ import annotations

import enum
from typing import NamedTuple

import numpy as np

from firmware.gks_errors import LINETYPE_ZERO
from firmware.protocol import rules as R
from firmware.protocol.codec import Param, _parse_params
from firmware.protocol.rules import ANY_OPEN, GKCL, GKOP, SGOP, WS_OPEN, WSAC, WSOP


class FunctionSpec(NamedTuple):
    name: str                       # GKS name, snake_case: "set_segment_priority"
    args: tuple[Param, ...]         # argument format of the COMMAND payload
    results: tuple[Param, ...]      # result format of a successful REPLY
    title: str                      # the name as ISO 7942 prints it
    rules: tuple = ()               # GKS rules (firmware.protocol.rules.Rule), in checking order

    @property
    def arg_format(self) -> str:
        return "".join(p.code for p in self.args)

    @property
    def result_format(self) -> str:
        return "".join(p.code for p in self.results)

    def rules_for(self, end: str) -> tuple:
        """The rules one end evaluates (``"host"`` or ``"firmware"``)."""
        return tuple(r for r in self.rules if r.applies_to(end))

    def check(self, view, args: tuple, end: str) -> None:
        """Raise the GKSError of the first of this end's rules that ``args`` break on ``view``."""
        for rule in (_HOST_RULES if end == _HOST else _FIRMWARE_RULES)[self.name]:
            allowed = rule.allowed                  # a state rule: no call but the state read
            if allowed is not None:
                if view.operating_state in allowed:
                    continue
            elif not rule.violated(view, args):
                continue
            raise R.GKSError(rule.number, self.title, rule.detail(view, args))


_HOST = R.HOST
FUNCTIONS: dict[int, FunctionSpec] = {}
BY_NAME: dict[str, int] = {}
_HOST_RULES: dict[str, tuple] = {}
_FIRMWARE_RULES: dict[str, tuple] = {}

INQUIRY_FIRST = 128                 # Afterglow inquiry functions: 128..191
INQUIRY_LAST = 191


def _f(fid: int, title: str, args: str = "", results: str = "", st: tuple | None = None, rules: tuple = ()) -> None:
    """One table entry. ``st`` = (error, *states): the operating states the function may be called in."""
    name = title.lower().replace(" ", "_")
    assert fid not in FUNCTIONS and name not in BY_NAME, (fid, name)
    params = _parse_params(args)
    full = []
    if st is not None:
        full.append(st if isinstance(st, R.Rule) else R.states(st[0], *st[1:]))
    if params and params[0].name == "ws_id" and fid != 2:
        full += R.ws_rules(0)
    full += rules
    spec = FunctionSpec(name, params, _parse_params(results), title, tuple(full))
    FUNCTIONS[fid] = spec
    BY_NAME[name] = fid
    _HOST_RULES[name] = spec.rules_for(R.HOST)
    _FIRMWARE_RULES[name] = spec.rules_for(R.FIRMWARE)


_ANY = (8, *ANY_OPEN)                 # GKOP, WSOP, WSAC or SGOP
_WS = (7, *WS_OPEN)                   # WSOP, WSAC or SGOP
_OUT = (5, WSAC, SGOP)                # output: WSAC or SGOP
_A = R.arg

# -- control
_f(0, "OPEN GKS", st=R.states(1, GKCL, ends=R.HOST))
_f(1, "CLOSE GKS", st=R.states(2, GKOP, ends=R.HOST))
_f(2, "OPEN WORKSTATION", "ws_id:h connection_id:h ws_type:h", st=_ANY, rules=(
    R.Rule(20, lambda v, a: not R.is_int(a[0]) or not 1 <= a[0] <= 32767,
           lambda v, a: f"workstation identifier {a[0]!r}", what="valid workstation identifier"),
    R.Rule(24, lambda v, a: v.workstation_open(int(a[0])), lambda v, a: f"workstation {a[0]} is open",
           what="workstation not open yet"),
))
_f(3, "CLOSE WORKSTATION", "ws_id:h", st=_WS, rules=(
    R.Rule(29, lambda v, a: v.workstation_active(a[0]), lambda v, a: f"workstation {a[0]} is active",
           what="workstation not active"),))
_f(4, "ACTIVATE WORKSTATION", "ws_id:h", st=(6, WSOP, WSAC), rules=(
    R.Rule(29, lambda v, a: v.workstation_active(a[0]), lambda v, a: f"workstation {a[0]} is active",
           what="workstation not active"),))
_f(5, "DEACTIVATE WORKSTATION", "ws_id:h", st=(3, WSAC), rules=(
    R.Rule(30, lambda v, a: not v.workstation_active(a[0]), lambda v, a: f"workstation {a[0]} is not active",
           what="workstation active"),))
_f(6, "CLEAR WORKSTATION", "ws_id:h control_flag:B", st=(6, WSOP, WSAC))   # 0 conditionally, 1 always
_f(7, "REDRAW ALL SEGMENTS ON WORKSTATION", "ws_id:h", st=_WS)
_f(8, "UPDATE WORKSTATION", "ws_id:h regeneration_flag:B", st=_WS)        # 0 postpone, 1 perform
_f(9, "SET DEFERRAL STATE", "ws_id:h deferral_mode:B implicit_regeneration_mode:B", st=_WS)
_f(10, "MESSAGE", "ws_id:h message:s", st=_WS)
_f(11, "ESCAPE", "escape_id:i data:y", "data:y", st=_ANY)
# -- output primitives (coordinates in NDC, transformed by the host)
_f(12, "POLYLINE", "points:P", st=_OUT, rules=(R.points_at_least(2),))
_f(13, "POLYMARKER", "points:P", st=_OUT, rules=(R.points_at_least(1),))
_f(14, "TEXT", "x:f y:f text:s", st=_OUT, rules=(
    _A(101, lambda x, y, text: any(not " " <= ch <= "~" for ch in text),
       "only printable ASCII can be drawn by the character generator: {2!r}", "printable ASCII"),))
_f(15, "FILL AREA", "points:P", st=_OUT, rules=(R.points_at_least(3),))
_f(16, "CELL ARRAY", "px:f py:f qx:f qy:f colour_indices:A", st=_OUT, rules=(
    _A(91, lambda px, py, qx, qy, c: c.size == 0, "dimensions of the colour index array are invalid",
       "a non-empty colour array"),
    _A(92, lambda px, py, qx, qy, c: c.size > 0 and c.min() < 0, "negative colour index", "colour indices >= 0")))
_f(17, "GENERALIZED DRAWING PRIMITIVE", "gdp_id:i points:P data:y", st=_OUT)
# -- output attributes
_f(18, "SET POLYLINE INDEX", "index:h", st=_ANY, rules=(_A(60, lambda i: i < 1, "bundle index {0}", "index >= 1"),))
_f(19, "SET LINETYPE", "linetype:h", st=_ANY, rules=(_A(LINETYPE_ZERO, lambda t: t == 0, "linetype 0", "linetype != 0"),))
_f(20, "SET LINEWIDTH SCALE FACTOR", "scale:f", st=_ANY, rules=(_A(65, lambda s: s < 0, "scale {0}", "scale >= 0"),))
_f(21, "SET POLYLINE COLOUR INDEX", "colour_index:h", st=_ANY, rules=R.colour_index(0))
_f(22, "SET POLYMARKER INDEX", "index:h", st=_ANY, rules=(_A(66, lambda i: i < 1, "bundle index {0}", "index >= 1"),))
_f(23, "SET MARKER TYPE", "marker_type:h", st=_ANY, rules=(
    _A(69, lambda t: t == 0, "marker type 0", "marker type != 0"),))
_f(24, "SET MARKER SIZE SCALE FACTOR", "scale:f", st=_ANY, rules=(_A(71, lambda s: s < 0, "scale {0}", "scale >= 0"),))
_f(25, "SET POLYMARKER COLOUR INDEX", "colour_index:h", st=_ANY, rules=R.colour_index(0))
_f(26, "SET TEXT INDEX", "index:h", st=_ANY, rules=(_A(72, lambda i: i < 1, "bundle index {0}", "index >= 1"),))
_f(27, "SET TEXT FONT AND PRECISION", "font:h precision:B", st=_ANY, rules=(   # 0 STRING, 1 CHAR, 2 STROKE
    _A(75, lambda f, p: f == 0, "font 0", "font != 0"),
    _A(2000, lambda f, p: p > 2, "precision {1}: give 0 STRING, 1 CHAR or 2 STROKE", "precision 0..2")))
_f(28, "SET CHARACTER EXPANSION FACTOR", "factor:f", st=_ANY, rules=(
    _A(77, lambda f: f <= 0, "factor {0}", "factor > 0"),))
_f(29, "SET CHARACTER SPACING", "spacing:f", st=_ANY)
_f(30, "SET TEXT COLOUR INDEX", "colour_index:h", st=_ANY, rules=R.colour_index(0))
_f(31, "SET CHARACTER HEIGHT", "height:f", st=_ANY, rules=(_A(78, lambda h: h <= 0, "height {0}", "height > 0"),))
_f(32, "SET CHARACTER UP VECTOR", "up_x:f up_y:f", st=_ANY, rules=(
    _A(79, lambda x, y: x == 0 and y == 0, "up vector (0, 0)", "a non-zero up vector"),))
_f(33, "SET TEXT PATH", "path:B", st=_ANY, rules=(                       # 0 RIGHT, 1 LEFT, 2 UP, 3 DOWN
    _A(2000, lambda p: p > 3, "text path {0}: give 0 RIGHT, 1 LEFT, 2 UP or 3 DOWN", "path 0..3"),))
_f(34, "SET TEXT ALIGNMENT", "horizontal:B vertical:B", st=_ANY)
_f(35, "SET FILL AREA INDEX", "index:h", st=_ANY, rules=(_A(80, lambda i: i < 1, "bundle index {0}", "index >= 1"),))
_f(36, "SET FILL AREA INTERIOR STYLE", "style:B", st=_ANY)               # 0 HOLLOW, 1 SOLID, 2 PATTERN, 3 HATCH
_f(37, "SET FILL AREA STYLE INDEX", "style_index:h", st=_ANY, rules=(
    _A(84, lambda i: i == 0, "style index 0", "style index != 0"),))
_f(38, "SET FILL AREA COLOUR INDEX", "colour_index:h", st=_ANY, rules=R.colour_index(0))
_f(39, "SET PATTERN SIZE", "size_x:f size_y:f", st=_ANY, rules=(
    _A(87, lambda x, y: x <= 0 or y <= 0, "size ({0}, {1})", "a positive size"),))
_f(40, "SET PATTERN REFERENCE POINT", "x:f y:f", st=_ANY)
_f(41, "SET ASPECT SOURCE FLAGS", " ".join(f"asf{k}:B" for k in range(1, 14)), st=_ANY, rules=(  # 0 BUNDLED
    _A(2000, lambda *f: any(x > 1 for x in f), "aspect source flags {0}..: give 0 BUNDLED or 1 INDIVIDUAL each",
       "each flag 0 or 1"),))                                                                  # 1 INDIVIDUAL
_f(42, "SET PICK IDENTIFIER", "pick_id:i", st=_ANY, rules=(
    _A(97, lambda p: p < 0, "pick identifier {0}", "pick identifier >= 0"),))


def _representation(error: int, colour: int | None = None) -> tuple:
    out = (_A(error, lambda ws, index, *rest: index < 1, "index {1}", "index >= 1"),)
    if colour is not None:
        out += (_A(92, lambda *a: a[colour] < 0, f"colour index {{{colour}}}", "colour index >= 0"),)
    return out


_f(43, "SET POLYLINE REPRESENTATION", "ws_id:h index:h linetype:h width_scale:f colour_index:h", st=_WS,
   rules=_representation(60, 4))
_f(44, "SET POLYMARKER REPRESENTATION", "ws_id:h index:h marker_type:h size_scale:f colour_index:h", st=_WS,
   rules=_representation(66, 4))
_f(45, "SET TEXT REPRESENTATION",
   "ws_id:h index:h font:h precision:B expansion:f spacing:f colour_index:h", st=_WS, rules=_representation(72, 6))
_f(46, "SET FILL AREA REPRESENTATION", "ws_id:h index:h style:B style_index:h colour_index:h", st=_WS,
   rules=_representation(80, 4))
_f(47, "SET PATTERN REPRESENTATION", "ws_id:h index:h colour_indices:A", st=_WS, rules=_representation(85))
_f(48, "SET COLOUR REPRESENTATION", "ws_id:h colour_index:h red:f green:f blue:f", st=_WS,
   rules=R.colour_index(1) + (
       _A(96, lambda ws, i, r, g, b: not all(0.0 <= c <= 1.0 for c in (r, g, b)), "colour ({2}, {3}, {4})",
          "each component in [0, 1]"),))
# -- transformations (GKS order of the rectangle: XMIN, XMAX, YMIN, YMAX)
_f(49, "SET WINDOW", "transformation:h xmin:f xmax:f ymin:f ymax:f", st=_ANY,
   rules=(R.ntran(0), R.rectangle(1)))
_f(50, "SET VIEWPORT", "transformation:h xmin:f xmax:f ymin:f ymax:f", st=_ANY,
   rules=(R.ntran(0), R.rectangle(1), R.in_unit_square(1, 52, "viewport")))
_f(51, "SET VIEWPORT INPUT PRIORITY", "transformation:h reference:h priority:B", st=_ANY,  # 0 HIGHER, 1 LOWER
   rules=(R.ntran(0, allow_zero=True), R.ntran(1, allow_zero=True)))
_f(52, "SELECT NORMALIZATION TRANSFORMATION", "transformation:h", st=_ANY, rules=(R.ntran(0, allow_zero=True),))
_f(53, "SET CLIPPING INDICATOR", "clipping:B", st=_ANY)                  # 0 NOCLIP, 1 CLIP
_f(54, "SET WORKSTATION WINDOW", "ws_id:h xmin:f xmax:f ymin:f ymax:f", st=_WS,
   rules=(R.rectangle(1), R.in_unit_square(1, 53, "the workstation window")))
_f(55, "SET WORKSTATION VIEWPORT", "ws_id:h xmin:f xmax:f ymin:f ymax:f", st=_WS, rules=(R.rectangle(1),))
# -- segments (transformation matrix: 2 x 3, row-major m11 m12 m13 m21 m22 m23).  The checks of
# CREATE, DELETE and RENAME are the course notes' algorithms, in their order and with their messages.
_MATRIX = "m11:f m12:f m13:f m21:f m22:f m23:f"
_f(56, "CREATE SEGMENT", "segment:i", st=R.states(3, WSAC, details={SGOP: "segment is still open"}), rules=(
    R.name_valid(0, "Not a valid segment name"),
    R.name_free(0, "segment name already exists")))
_f(57, "CLOSE SEGMENT", st=R.states(4, SGOP, details={WSAC: "no segment is open", WSOP: "no segment is open"}))
_f(58, "RENAME SEGMENT", "old_segment:i new_segment:i", st=_WS, rules=(
    R.Rule(120, lambda v, a: not (R.valid_name(a[0]) and R.valid_name(a[1])),
           lambda v, a: "Segment names are not valid names", what="valid segment names"),
    R.Rule(125, lambda v, a: v.open_segment is not None and v.open_segment in (a[0], a[1]),
           lambda v, a: "Segments are still open", what="neither segment open"),
    R.name_free(1, "Segment name already exists"),
    R.name_exists(0)))
_f(59, "DELETE SEGMENT", "segment:i", st=_WS, rules=(
    R.name_valid(0, "segment name is not a valid name"),
    R.name_exists(0),
    R.not_open(0, "Can't delete an open segment")))
_f(60, "DELETE SEGMENT FROM WORKSTATION", "ws_id:h segment:i", st=_WS, rules=(
    R.name_valid(1),
    R.Rule(123, lambda v, a: not v.segment_on_workstation(int(a[0]), int(a[1])),
           lambda v, a: f"segment {a[1]} is not on workstation {a[0]}", what="segment on the workstation"),
    R.not_open(1, "Can't delete an open segment")))
# ASSOCIATE, COPY and INSERT read the workstation-independent segment storage (WISS, ISO 7942
# 4.7.6), which is the host's (emulator.gks.wiss): 27 (WISS not open) and 124 (not in WISS) are
# the host's rules; a workstation asked directly over the wire checks its own segment store.
_f(61, "ASSOCIATE SEGMENT WITH WORKSTATION", "ws_id:h segment:i", st=(6, WSOP, WSAC),
   rules=R.wiss_rules(1) + R.only(R.FIRMWARE, R.existing_segment(1)))
_f(62, "COPY SEGMENT TO WORKSTATION", "ws_id:h segment:i", st=(6, WSOP, WSAC),
   rules=R.wiss_rules(1) + R.only(R.FIRMWARE, R.existing_segment(1)))
_f(63, "INSERT SEGMENT", "segment:i " + _MATRIX, st=_OUT,
   rules=R.wiss_rules(0) + R.only(R.FIRMWARE, R.existing_segment(0)) + (R.not_open(0),))
_f(64, "SET SEGMENT TRANSFORMATION", "segment:i " + _MATRIX, st=_WS, rules=R.existing_segment(0))
_f(65, "SET VISIBILITY", "segment:i visible:B", st=_WS, rules=R.existing_segment(0))       # 0 INVISIBLE, 1 VISIBLE
_f(66, "SET HIGHLIGHTING", "segment:i highlighted:B", st=_WS, rules=R.existing_segment(0))  # 0 NORMAL, 1 HIGHLIGHTED
_f(67, "SET SEGMENT PRIORITY", "segment:i priority:f", st=_WS, rules=R.existing_segment(0) + (  # 0..1
    _A(126, lambda n, p: not 0.0 <= p <= 1.0, "priority {1}", "priority in [0, 1]"),))
_f(68, "SET DETECTABILITY", "segment:i detectable:B", st=_WS, rules=R.existing_segment(0))  # 0 UNDETECTABLE, 1 DETECTABLE
# -- input: the six classes in GKS order LOCATOR, STROKE, VALUATOR, CHOICE, PICK, STRING
_DEV = "ws_id:h device:h"
_DEVICE = (_A(140, lambda ws, device, *rest: device < 1, "input device number {1}", "device number >= 1"),)
_f(69, "INITIALISE LOCATOR", _DEV + " transformation:h x:f y:f echo_type:h", st=_WS, rules=_DEVICE)
_f(70, "INITIALISE STROKE", _DEV + " transformation:h points:P echo_type:h", st=_WS, rules=_DEVICE)
_f(71, "INITIALISE VALUATOR", _DEV + " value:f echo_type:h low:f high:f", st=_WS, rules=_DEVICE + (
    _A(152, lambda ws, d, value, echo, low, high: not low < high or not low <= value <= high,
       "initial value {2} with range [{4}, {5}]: give low < high and low <= value <= high",
       "low <= initial value <= high"),))
_f(72, "INITIALISE CHOICE", _DEV + " status:B choice:h echo_type:h", st=_WS, rules=_DEVICE + (
    _A(152, lambda ws, d, status, choice, echo: status not in (1, 2) or (status == 1 and choice < 1),
       "initial choice (status {2}, choice {3}): give OK with a choice >= 1, or NOCHOICE",
       "initial choice OK with a number >= 1, or NOCHOICE"),))
_f(73, "INITIALISE PICK", _DEV + " status:B segment:i pick_id:i echo_type:h", st=_WS, rules=_DEVICE + (
    _A(152, lambda ws, d, status, seg, pid, echo: status not in (1, 2)
       or (status == 1 and not (R.valid_name(seg) and pid >= 0)),
       "initial pick (status {2}, segment {3}, pick id {4})", "initial value OK with a segment, or NOPICK"),))
_f(74, "INITIALISE STRING", _DEV + " text:s echo_type:h", st=_WS, rules=_DEVICE + (
    _A(152, lambda ws, d, text, echo: len(text) > 255 or any(not " " <= ch <= "~" for ch in text),
       "initial string {2!r}: at most 255 printable ASCII characters", "initial string fits the buffer"),))
_MODE = _DEV + " mode:B echo:B"                                 # 0 REQUEST, 1 SAMPLE, 2 EVENT; 0 NOECHO, 1 ECHO
_MODE_RULES = _DEVICE + (_A(2000, lambda ws, d, mode, echo: mode > 2 or echo > 1,
                            "mode {2} (0 REQUEST, 1 SAMPLE, 2 EVENT), echo switch {3} (0, 1)",
                            "mode 0..2, echo 0..1"),)
for _k, _cls in enumerate(("LOCATOR", "STROKE", "VALUATOR", "CHOICE", "PICK", "STRING")):
    _f(75 + _k, f"SET {_cls} MODE", _MODE, st=_WS, rules=_MODE_RULES)
_REQ = {  # results: status (0 NONE, 1 OK, 2 NOPICK/NOCHOICE) and the measure
    "LOCATOR": "status:B transformation:h x:f y:f",
    "STROKE": "status:B transformation:h points:P",
    "VALUATOR": "status:B value:f",
    "CHOICE": "status:B choice:h",
    "PICK": "status:B segment:i pick_id:i",
    "STRING": "status:B text:s",
}
for _k, (_cls, _res) in enumerate(_REQ.items()):
    _f(81 + _k, f"REQUEST {_cls}", _DEV, _res, st=_WS, rules=_DEVICE)
for _k, (_cls, _res) in enumerate(_REQ.items()):
    _f(87 + _k, f"SAMPLE {_cls}", _DEV,
       _res.replace("status:B ", "", 1) if _cls in ("LOCATOR", "STROKE", "VALUATOR") else _res, st=_WS, rules=_DEVICE)
_f(93, "AWAIT EVENT", "timeout_ms:i", "ws_id:h input_class:B device:h", st=_WS, rules=(   # class 0 NONE
    _A(151, lambda t: t < 0, "timeout {0} ms: give a timeout >= 0", "timeout >= 0"),))
_f(94, "FLUSH DEVICE EVENTS", "ws_id:h input_class:B device:h", st=_WS)
for _k, (_cls, _res) in enumerate(_REQ.items()):
    _f(95 + _k, f"GET {_cls}", "",
       _res.replace("status:B ", "", 1) if _cls in ("LOCATOR", "STROKE", "VALUATOR") else _res, st=_WS)
# Input modes, statuses and the light pen (both ends).  REQUEST PICK's reply is held by the
# workstation until the pen sees a detectable segment or REQUEST_TIMEOUT_NS of simulated time
# have passed (status NONE): the host waits that long (plus its own line timeout) for it.
REQUEST_MODE, SAMPLE_MODE, EVENT_MODE = 0, 1, 2
STATUS_NONE, STATUS_OK, STATUS_NOPICK = 0, 1, 2
PICK_DEVICE = 1                       # the light pen: the workstation's one pick device
REQUEST_TIMEOUT_NS = 10_000_000_000
# 101..104 are the metafile functions (WRITE ITEM TO GKSM ... INTERPRET ITEM), 105..106 the
# transformation utilities, 107 EMERGENCY CLOSE GKS: none of them is sent to this workstation.
_f(107, "EMERGENCY CLOSE GKS")

# Afterglow output extensions, 192..254 (beyond GKS: attributes of this hardware).
_f(192, "SET INTENSITY", "level:B", st=_ANY, rules=(             # beam intensity 0..7 (SET_INTENSITY)
    _A(902, lambda level: level > 7, "level {0}: give an intensity 0 (dimmest) .. 7 (brightest)", "level 0..7"),))
# INJECT INPUT: input for one logical device at a simulated time (at_s < 0: now), as the window's
# mouse and keyboard or a test give it (firmware.interpreter.input).  PICK: the light pen held at
# NDC (x, y) (x < 0 lifts it), trigger = its tip switch; LOCATOR and STROKE: (x, y) in NDC;
# VALUATOR: value; CHOICE: choice; STRING: text typed; trigger = the device's button or key.
_f(193, "INJECT INPUT", "ws_id:h input_class:B device:h at_s:i at_ns:i trigger:B x:f y:f value:f choice:h "
   "text:s", st=_WS, rules=(
       _A(2000, lambda ws, cls, *rest: not 1 <= cls <= 6, "input class {1}: give 1 LOCATOR .. 6 STRING",
          "input class 1..6"),
       _A(900, lambda ws, cls, dev, s, ns, *rest: not 0 <= ns < 1_000_000_000,
          "at_ns {4}: the nanoseconds within the second at_s, 0..999999999", "at_ns < 1e9")))

# -- Afterglow export and record, 194 and 191 (issue 15; one block). EXPORT SVG, the visible segments as an SVG
# document that the workstation makes from its display file (what its display processor traces:
# vectors with their line styles, colours and intensities, dots, character strokes).  One reply
# carries at most SVG_CHUNK_BYTES of it: offset 0 takes a new snapshot of the picture (at most
# MAX_SVG_BYTES, else 300), each later offset reads on in that snapshot (offset > total: 2000);
# total_bytes is the snapshot's length.  The host's export_svg (emulator.gks.export) asks on until
# it holds all of it; a reply's size is bounded whatever the display file holds.
SVG_CHUNK_BYTES = 3072
MAX_SVG_BYTES = 16 << 20
_f(194, "EXPORT SVG", "ws_id:h offset:i", "total_bytes:i data:y", st=_WS, rules=(
    _A(2000, lambda ws, offset: offset < 0, "offset {1}: a byte offset into the SVG is >= 0", "offset >= 0"),))
# INQUIRE SIMULATED TIME, 191 (the last inquiry id: inquiries keep to 128..191): the workstation's
# simulated clock (s, ns) when it runs the call.  An MO recording beside a workstation stamps its
# items with that clock (emulator.gks.metafile).
_f(191, "INQUIRE SIMULATED TIME", "ws_id:h", "seconds:i nanoseconds:i", st=_WS)

# Afterglow 3-D functions, 200..219 (issue 13; GKS-3D-like, ISO 8805 names where it has them):
# the workstation's 3-D state (view matrix, projection, lights, material, shading, hidden-surface
# method, and 207..211 the per-fragment operations of OpenGL's order: scissor, alpha test,
# stencil, blend, depth test) and MESH, an output primitive stored in the open segment.  A
# raster-family workstation renders its meshes with firmware.pipeline3d at each regeneration; a
# vector one stores them as hidden-line vectors (firmware.pipeline3d.hidden_line).  The
# per-fragment operations are the gpu board's fragment kernel's: elsewhere anything but their
# defaults is error 904.  See docs/three_d.md.
PARALLEL, PERSPECTIVE = 0, 1                                      # SET PROJECTION's kind
LIGHT_OFF, LIGHT_AMBIENT, LIGHT_POINT, LIGHT_DISTANT = 0, 1, 2, 3  # SET LIGHT's kind
MAX_LIGHTS = 8
SHADING_NAMES = ("flat", "gouraud", "phong")                      # SET SHADING's code 0..2
HIDDEN_SURFACE_NAMES = ("zbuffer", "backface", "painter", "warnock")   # SET HIDDEN SURFACE METHOD 0..3
# OpenGL's comparison functions in its order (GL_NEVER 0x0200 .. GL_ALWAYS 0x0207: code 0..7)
COMPARISON_NAMES = ("never", "less", "equal", "lequal", "greater", "notequal", "gequal", "always")
STENCIL_OP_NAMES = ("keep", "zero", "replace", "incr", "decr", "invert")   # SET STENCIL's operations 0..5
_M44 = " ".join(f"m{r}{c}:f" for r in range(1, 5) for c in range(1, 5))


def _view_matrix_bad(*m) -> bool:
    a = np.asarray(m[1:], dtype=np.float64).reshape(4, 4)
    return not np.array_equal(a[3], (0.0, 0.0, 0.0, 1.0)) or abs(np.linalg.det(a[:3, :3])) < 1e-12


def mesh_problem(vertices: bytes, faces, colours: bytes, normals: bytes) -> tuple[int, str] | None:
    """What is wrong with a MESH's arguments (GKS error number, detail), or None.

    vertices: float32 (x, y, z) triples; faces: vertex index triples (flattened), numbered
    clockwise as seen from outside; colours: empty, one RGB (3 bytes) or one RGB per face, or
    the same as RGBA (4 bytes each: the alpha of the SM's alpha test and blend);
    normals: empty (the workstation averages the faces') or one float32 (x, y, z) per vertex.
    Degenerate: fewer than 3 vertices, no faces, an index that names no vertex, or a face of
    zero area (two corners equal, or all three on a line)."""
    if len(vertices) % 12:
        return 903, f"vertices: {len(vertices)} bytes, not whole float32 (x, y, z) triples"
    raw = np.frombuffer(bytes(vertices), dtype="<f4").reshape(-1, 3)
    f = np.asarray(faces, dtype=np.int64).reshape(-1)
    if len(raw) < 3:
        return 100, f"degenerate mesh: {len(raw)} vertices; a mesh needs at least 3"
    if f.size == 0 or f.size % 3:
        return 100, f"degenerate mesh: {f.size} face indices; give index triples, at least one"
    if not np.isfinite(raw).all():     # (before any cast: a signalling NaN would raise FE_INVALID)
        return 903, "a vertex coordinate is not finite"
    v = raw.astype(np.float64)
    f = f.reshape(-1, 3)
    bad = np.flatnonzero((f < 0).any(axis=1) | (f >= len(v)).any(axis=1))
    if bad.size:
        return 100, (f"degenerate mesh: face {int(bad[0])} names vertex {f[bad[0]].tolist()}; "
                     f"the mesh has vertices 0..{len(v) - 1}")
    t = v[f]
    area2 = np.linalg.norm(np.cross(t[:, 1] - t[:, 0], t[:, 2] - t[:, 1]), axis=1)
    flat = np.flatnonzero(area2 == 0)
    if flat.size:
        return 100, f"degenerate mesh: face {int(flat[0])} {f[flat[0]].tolist()} has zero area"
    if len(colours) not in (0, 3, 4, 3 * len(f), 4 * len(f)):
        return 91, (f"colours: {len(colours)} bytes; give none, one RGB (3 bytes) or RGBA (4), or one per face "
                    f"({3 * len(f)} or {4 * len(f)})")
    if len(normals) not in (0, 12 * len(v)):
        return 903, f"normals: {len(normals)} bytes; give none or one float32 (x, y, z) per vertex ({12 * len(v)})"
    return None


_f(200, "SET VIEW MATRIX", "ws_id:h " + _M44, st=_WS, rules=(
    R.Rule(903, lambda v, a: _view_matrix_bad(*a),
           lambda v, a: "the view matrix must be affine (last row 0 0 0 1) with an invertible 3 x 3 part",
           what="affine, invertible"),))
_f(201, "SET PROJECTION", "ws_id:h kind:B left:f right:f bottom:f top:f near:f far:f", st=_WS, rules=(
    _A(2000, lambda ws, kind, *r: not 0 <= kind <= PERSPECTIVE, "projection kind {1}: give 0 PARALLEL or 1 PERSPECTIVE",
       "kind 0..1"),
    _A(51, lambda ws, kind, l, r, b, t, n, f: not (l < r and b < t), "window ({2}, {3}, {4}, {5}): give "
       "left < right and bottom < top", "left < right, bottom < top"),
    _A(51, lambda ws, kind, l, r, b, t, n, f: not n < f, "near {6}, far {7}: give near < far", "near < far"),
    _A(51, lambda ws, kind, l, r, b, t, n, f: kind == PERSPECTIVE and not 0 < n,
       "near {6}: a perspective projection needs 0 < near", "0 < near (perspective)")))
def _mesh_matrix_too_large(m) -> bool:
    """Outside what a segment transformation may be (the display processor's Q3.12 entries, shifts
    of 32 NDC and more leave every display space far behind)."""
    return max(abs(m[0]), abs(m[1]), abs(m[3]), abs(m[4])) > 8 or max(abs(m[2]), abs(m[5])) > 32


def _mesh_rule(number: int, what: str) -> R.Rule:
    """The rule that fires when ``mesh_problem`` finds a problem numbered ``number`` (one fires at most)."""
    return R.Rule(number, lambda v, a: (mesh_problem(*a[:4]) or (0,))[0] == number,
                  lambda v, a: mesh_problem(*a[:4])[1], what=what)


# MESH's matrix: a 2 x 3 NDC matrix (as SET SEGMENT TRANSFORMATION's) that moves the mesh's projected
# picture before its segment's transformation -- the identity from a program; COPY and INSERT SEGMENT
# send a stored mesh again with the matrix they move the segment's primitives by (emulator.gks.wiss)
_f(202, "MESH", "vertices:y faces:I colours:y normals:y " + _MATRIX, st=_OUT, rules=(
    R.Rule(903, lambda v, a: not all(np.isfinite(x) for x in a[4:]) or _mesh_matrix_too_large(a[4:]),
           lambda v, a: "the mesh's matrix must be finite, its scale and rotation entries within +-8 and its "
                        "shift within +-32 (NDC), as a segment transformation's", what="a matrix in range"),
    _mesh_rule(903, "whole float32 vertices and normals"), _mesh_rule(100, "a mesh that is not degenerate"),
    _mesh_rule(91, "no colour, one, or one per face (RGB or RGBA)")))
_f(203, "SET LIGHT", "ws_id:h light:h kind:B x:f y:f z:f red:f green:f blue:f", st=_WS, rules=(
    _A(903, lambda ws, i, *r: not 1 <= i <= MAX_LIGHTS, f"light {{1}}: give 1..{MAX_LIGHTS}", "light 1..8"),
    _A(2000, lambda ws, i, kind, *r: not 0 <= kind <= LIGHT_DISTANT,
       "light kind {2}: give 0 OFF, 1 AMBIENT, 2 POINT or 3 DISTANT", "kind 0..3"),
    _A(96, lambda ws, i, k, x, y, z, *c: not all(0.0 <= ch <= 1.0 for ch in c), "light colour ({6}, {7}, {8})",
       "each component in [0, 1]"),
    _A(903, lambda ws, i, kind, x, y, z, *c: kind == LIGHT_DISTANT and x == y == z == 0,
       "a distant light needs a non-zero direction", "distant direction non-zero")))
_f(204, "SET MATERIAL", "ws_id:h ka:f kd:f ks:f shininess:f", st=_WS, rules=(
    _A(903, lambda ws, ka, kd, ks, n: not all(0.0 <= k <= 1.0 for k in (ka, kd, ks)) or n < 0,
       "material ka {1}, kd {2}, ks {3}, shininess {4}: give coefficients in [0, 1] and shininess >= 0",
       "coefficients in [0, 1]"),))
_f(205, "SET SHADING", "ws_id:h shading:B", st=_WS, rules=(
    _A(2000, lambda ws, s: not 0 <= s < len(SHADING_NAMES), "shading {1}: give 0 FLAT, 1 GOURAUD or 2 PHONG", "0..2"),))
_f(206, "SET HIDDEN SURFACE METHOD", "ws_id:h method:B", st=_WS, rules=(
    _A(2000, lambda ws, m: not 0 <= m < len(HIDDEN_SURFACE_NAMES),
       "hidden-surface method {1}: give 0 ZBUFFER, 1 BACKFACE, 2 PAINTER or 3 WARNOCK", "0..3"),))
_FUNC_TEXT = "give 0 NEVER, 1 LESS, 2 EQUAL, 3 LEQUAL, 4 GREATER, 5 NOTEQUAL, 6 GEQUAL or 7 ALWAYS"
_OP_TEXT = "give 0 KEEP, 1 ZERO, 2 REPLACE, 3 INCR, 4 DECR or 5 INVERT"
_ON_OFF = "{1}: give 0 OFF or 1 ON"
# the box in the 3-D picture's unit square ((0, 0) its bottom left, (1, 1) its top right)
_f(207, "SET SCISSOR", "ws_id:h on:B x0:f y0:f x1:f y1:f", st=_WS, rules=(
    _A(2000, lambda ws, on, *box: not 0 <= on <= 1, "scissor " + _ON_OFF, "on 0..1"),
    _A(51, lambda ws, on, x0, y0, x1, y1: on == 1 and not (x0 < x1 and y0 < y1),
       "scissor box ({2}, {3}) .. ({4}, {5}): give x0 < x1 and y0 < y1", "x0 < x1, y0 < y1"),
    _A(51, lambda ws, on, *box: on == 1 and not all(0.0 <= v <= 1.0 for v in box),
       "scissor box ({2}, {3}) .. ({4}, {5}): give corners in the picture's unit square [0, 1]",
       "corners in [0, 1]")))
_f(208, "SET ALPHA TEST", "ws_id:h func:B ref:f", st=_WS, rules=(
    _A(2000, lambda ws, f, ref: not 0 <= f < len(COMPARISON_NAMES), "alpha function {1}: " + _FUNC_TEXT, "func 0..7"),
    _A(96, lambda ws, f, ref: not 0.0 <= ref <= 1.0, "alpha reference {2}: give a value in [0, 1]",
       "reference in [0, 1]")))
_f(209, "SET STENCIL", "ws_id:h on:B func:B ref:B mask:B write_mask:B fail:B depth_fail:B depth_pass:B",
   st=_WS, rules=(
       _A(2000, lambda ws, on, *r: not 0 <= on <= 1, "stencil " + _ON_OFF, "on 0..1"),
       _A(2000, lambda ws, on, f, *r: not 0 <= f < len(COMPARISON_NAMES), "stencil function {2}: " + _FUNC_TEXT,
          "func 0..7"),
       _A(2000, lambda ws, on, f, ref, m, wm, *ops: any(not 0 <= o < len(STENCIL_OP_NAMES) for o in ops),
          "stencil operations ({6}, {7}, {8}): " + _OP_TEXT, "operations 0..5")))
_f(210, "SET BLEND", "ws_id:h on:B", st=_WS, rules=(
    _A(2000, lambda ws, on: not 0 <= on <= 1, "blend " + _ON_OFF, "on 0..1"),))
_f(211, "SET DEPTH TEST", "ws_id:h func:B write:B", st=_WS, rules=(
    _A(2000, lambda ws, f, w: not 0 <= f < len(COMPARISON_NAMES), "depth function {1}: " + _FUNC_TEXT, "func 0..7"),
    _A(2000, lambda ws, f, w: not 0 <= w <= 1, "depth write {2}: give 0 OFF or 1 ON", "write 0..1")))

# Afterglow inquiry functions, 128..191 (documented range; GKS numbers no inquiries this way).
_f(128, "INQUIRE OPERATING STATE VALUE", "", "state:B")       # 0 GKCL, 1 GKOP, 2 WSOP, 3 WSAC, 4 SGOP
_f(129, "INQUIRE WORKSTATION STATE", "ws_id:h", "state:B", st=_WS)      # 0 INACTIVE, 1 ACTIVE
_f(130, "INQUIRE SET OF OPEN WORKSTATIONS", "", "ws_ids:I", st=_ANY)
_f(131, "INQUIRE SET OF SEGMENT NAMES IN USE", "", "segments:I", st=_WS)
_f(132, "INQUIRE NAME OF OPEN SEGMENT", "", "segment:i", st=_WS)
_f(133, "INQUIRE SEGMENT ATTRIBUTES", "segment:i",
   _MATRIX + " visible:B highlighted:B priority:f detectable:B", st=_WS, rules=R.existing_segment(0))
_f(134, "INQUIRE WORKSTATION CONNECTION AND TYPE", "ws_id:h", "connection_id:h ws_type:h", st=_WS)
_f(135, "INQUIRE DISPLAY SPACE SIZE", "ws_type:h",
   "units:B size_x:f size_y:f raster_x:h raster_y:h", st=_WS)     # units 0 METRES, 1 OTHER
_f(136, "INQUIRE CURRENT NORMALIZATION TRANSFORMATION NUMBER", "", "transformation:h", st=_ANY)
_f(137, "INQUIRE NORMALIZATION TRANSFORMATION", "transformation:h",
   "wxmin:f wxmax:f wymin:f wymax:f vxmin:f vxmax:f vymin:f vymax:f", st=_ANY, rules=(R.ntran(0, allow_zero=True),))
_f(138, "INQUIRE TEXT EXTENT", "ws_id:h x:f y:f text:s",
   "concat_x:f concat_y:f extent_x:P", st=_WS)
_f(139, "INQUIRE COLOUR REPRESENTATION", "ws_id:h colour_index:h", "red:f green:f blue:f", st=_WS,
   rules=(R.colour_index(1)[0],))
_f(140, "INQUIRE SEGMENT STORAGE", "ws_id:h", "free_words:i total_words:i", st=_WS)
_f(141, "INQUIRE PIXEL", "ws_id:h x:f y:f", "colour_index:h", st=_WS)
_f(142, "INQUIRE NUMBER OF AVAILABLE LOGICAL INPUT DEVICES", "ws_id:h",
   "locator:h stroke:h valuator:h choice:h pick:h string:h", st=_WS)

# The workstation description table (ISO 7942 6.6): properties of the device, answered by its firmware
# (firmware.interpreter.description).  The first argument is a workstation type: 1 (any Afterglow
# workstation) or the device's own (else 22); the host asks an open workstation of that type.
_WST = (_A(22, lambda t, *rest: t < 1, "workstation type {0}", "valid workstation type"),)
_f(143, "INQUIRE WORKSTATION CATEGORY", "ws_type:h", "category:B", st=_ANY, rules=_WST)  # 0 OUTPUT .. 5 MI
_f(144, "INQUIRE WORKSTATION CLASSIFICATION", "ws_type:h", "classification:B", st=_ANY, rules=_WST)  # 0 VECTOR
_f(145, "INQUIRE POLYLINE FACILITIES", "ws_type:h",
   "linetypes:I widths:h nominal_width:f min_width:f max_width:f predefined:h", st=_ANY, rules=_WST)
_f(146, "INQUIRE POLYMARKER FACILITIES", "ws_type:h",
   "marker_types:I sizes:h nominal_size:f min_size:f max_size:f predefined:h", st=_ANY, rules=_WST)
_f(147, "INQUIRE TEXT FACILITIES", "ws_type:h",
   "fonts:I precisions:I heights:h min_height:f max_height:f expansions:h min_expansion:f max_expansion:f "
   "predefined:h", st=_ANY, rules=_WST)
_f(148, "INQUIRE FILL AREA FACILITIES", "ws_type:h", "interior_styles:I hatch_styles:I predefined:h", st=_ANY,
   rules=_WST)
_f(149, "INQUIRE PATTERN FACILITIES", "ws_type:h", "predefined:h", st=_ANY, rules=_WST)
_f(150, "INQUIRE COLOUR FACILITIES", "ws_type:h", "colours:i colour_available:B predefined:h", st=_ANY,
   rules=_WST)
_PREDEF = (_A(22, lambda t, *rest: t < 1, "workstation type {0}", "valid workstation type"),)
_f(151, "INQUIRE PREDEFINED POLYLINE REPRESENTATION", "ws_type:h index:h", "linetype:h width_scale:f colour_index:h",
   st=_ANY, rules=_PREDEF + (_A(60, lambda t, i: i < 1, "bundle index {1}", "index >= 1"),))
_f(152, "INQUIRE PREDEFINED POLYMARKER REPRESENTATION", "ws_type:h index:h",
   "marker_type:h size_scale:f colour_index:h", st=_ANY,
   rules=_PREDEF + (_A(66, lambda t, i: i < 1, "bundle index {1}", "index >= 1"),))
_f(153, "INQUIRE PREDEFINED TEXT REPRESENTATION", "ws_type:h index:h",
   "font:h precision:B expansion:f spacing:f colour_index:h", st=_ANY,
   rules=_PREDEF + (_A(72, lambda t, i: i < 1, "bundle index {1}", "index >= 1"),))
_f(154, "INQUIRE PREDEFINED FILL AREA REPRESENTATION", "ws_type:h index:h", "style:B style_index:h colour_index:h",
   st=_ANY, rules=_PREDEF + (_A(80, lambda t, i: i < 1, "bundle index {1}", "index >= 1"),))
_f(155, "INQUIRE PREDEFINED PATTERN REPRESENTATION", "ws_type:h index:h", "colour_indices:A", st=_ANY,
   rules=_PREDEF + (_A(85, lambda t, i: i < 1, "pattern index {1}", "index >= 1"),))
_f(156, "INQUIRE PREDEFINED COLOUR REPRESENTATION", "ws_type:h colour_index:h", "red:f green:f blue:f", st=_ANY,
   rules=_PREDEF + (_A(92, lambda t, i: i < 0, "colour index {1}", "colour index >= 0"),))
_f(157, "INQUIRE MAXIMUM LENGTH OF WORKSTATION STATE TABLES", "ws_type:h",
   "polyline:h polymarker:h text:h fill_area:h pattern:h colour:h", st=_ANY, rules=_WST)
_f(158, "INQUIRE NUMBER OF SEGMENT PRIORITIES SUPPORTED", "ws_type:h", "priorities:h", st=_ANY, rules=_WST)
_f(159, "INQUIRE DYNAMIC MODIFICATION OF SEGMENT ATTRIBUTES", "ws_type:h",   # each 0 IRG, 1 IMM
   "transformation:B visible_to_invisible:B invisible_to_visible:B highlighting:B priority:B adding:B "
   "deletion:B", st=_ANY, rules=_WST)
_f(160, "INQUIRE DYNAMIC MODIFICATION OF WORKSTATION ATTRIBUTES", "ws_type:h",
   "polyline:B polymarker:B text:B fill_area:B pattern:B colour:B ws_transformation:B", st=_ANY, rules=_WST)
_f(161, "INQUIRE DEFAULT DEFERRAL STATE VALUES", "ws_type:h", "deferral_mode:B implicit_regeneration_mode:B",
   st=_ANY, rules=_WST)
_ECHO_AREA = " echo_xmin:f echo_xmax:f echo_ymin:f echo_ymax:f"
_DEFAULT_DEV = (_A(22, lambda t, *rest: t < 1, "workstation type {0}", "valid workstation type"),
                _A(140, lambda t, d: d < 1, "input device number {1}", "device number >= 1"))
_f(162, "INQUIRE DEFAULT LOCATOR DEVICE DATA", "ws_type:h device:h", "x:f y:f echo_types:I" + _ECHO_AREA,
   st=_ANY, rules=_DEFAULT_DEV)
_f(163, "INQUIRE DEFAULT STROKE DEVICE DATA", "ws_type:h device:h", "buffer:h echo_types:I" + _ECHO_AREA,
   st=_ANY, rules=_DEFAULT_DEV)
_f(164, "INQUIRE DEFAULT VALUATOR DEVICE DATA", "ws_type:h device:h",
   "value:f echo_types:I" + _ECHO_AREA + " low:f high:f", st=_ANY, rules=_DEFAULT_DEV)
_f(165, "INQUIRE DEFAULT CHOICE DEVICE DATA", "ws_type:h device:h", "choices:h echo_types:I" + _ECHO_AREA,
   st=_ANY, rules=_DEFAULT_DEV)
_f(166, "INQUIRE DEFAULT PICK DEVICE DATA", "ws_type:h device:h", "echo_types:I" + _ECHO_AREA,
   st=_ANY, rules=_DEFAULT_DEV)
_f(167, "INQUIRE DEFAULT STRING DEVICE DATA", "ws_type:h device:h", "buffer:h echo_types:I" + _ECHO_AREA,
   st=_ANY, rules=_DEFAULT_DEV)
# The workstation state list (ISO 7942 6.5) as the workstation keeps it.
_f(168, "INQUIRE WORKSTATION TRANSFORMATION", "ws_id:h",   # update state 0 NOTPENDING, 1 PENDING
   "update_state:B " + " ".join(f"{w}_{c}:f" for w in ("req_window", "cur_window", "req_viewport", "cur_viewport")
                                for c in ("xmin", "xmax", "ymin", "ymax")), st=_WS)
_f(169, "INQUIRE WORKSTATION DEFERRAL AND UPDATE STATES", "ws_id:h",
   "deferral_mode:B implicit_regeneration_mode:B display_empty:B new_frame:B", st=_WS)   # 0 NOTEMPTY 1 EMPTY
_f(170, "INQUIRE LIST OF BUNDLE INDICES", "ws_id:h table:B", "indices:I", st=_WS, rules=(   # Afterglow: one
    _A(2000, lambda ws, t: t > 5, "table {1}: 0 polyline, 1 polymarker, 2 text, 3 fill area, 4 pattern, "
       "5 colour", "table 0..5"),))                                                          # for the six lists
_TYPE = (_A(2000, lambda ws, i, t: t > 1, "type of returned values {2}: give 0 SET or 1 REALIZED", "0 SET, 1 REALIZED"),)
_f(171, "INQUIRE POLYLINE REPRESENTATION", "ws_id:h index:h type:B", "linetype:h width_scale:f colour_index:h",
   st=_WS, rules=(_A(60, lambda ws, i, t: i < 1, "bundle index {1}", "index >= 1"),) + _TYPE)
_f(172, "INQUIRE POLYMARKER REPRESENTATION", "ws_id:h index:h type:B", "marker_type:h size_scale:f colour_index:h",
   st=_WS, rules=(_A(66, lambda ws, i, t: i < 1, "bundle index {1}", "index >= 1"),) + _TYPE)
_f(173, "INQUIRE TEXT REPRESENTATION", "ws_id:h index:h type:B",
   "font:h precision:B expansion:f spacing:f colour_index:h",
   st=_WS, rules=(_A(72, lambda ws, i, t: i < 1, "bundle index {1}", "index >= 1"),) + _TYPE)
_f(174, "INQUIRE FILL AREA REPRESENTATION", "ws_id:h index:h type:B", "style:B style_index:h colour_index:h",
   st=_WS, rules=(_A(80, lambda ws, i, t: i < 1, "bundle index {1}", "index >= 1"),) + _TYPE)
_f(175, "INQUIRE PATTERN REPRESENTATION", "ws_id:h index:h type:B", "colour_indices:A",
   st=_WS, rules=(_A(85, lambda ws, i, t: i < 1, "pattern index {1}", "index >= 1"),) + _TYPE)
_f(176, "INQUIRE LOGICAL INPUT DEVICE STATE", "ws_id:h input_class:B device:h",   # Afterglow: one for the six
   "mode:B echo:B echo_type:h transformation:h x:f y:f value:f low:f high:f status:B choice:h segment:i pick_id:i points:P text:s"
   + _ECHO_AREA, st=_WS, rules=(
       _A(2000, lambda ws, c, d: not 1 <= c <= 6, "input class {1}: give 1 LOCATOR .. 6 STRING", "class 1..6"),
       _A(140, lambda ws, c, d: d < 1, "input device number {2}", "device number >= 1")))
# INQUIRE PIXEL ARRAY (ISO 7942 5.11): NDC points; the pixels of a frame buffer (40 where there is none).
MAX_PIXEL_ARRAY = 1024                # cells in one reply (the host asks a bigger array band by band)
_f(177, "INQUIRE PIXEL ARRAY DIMENSIONS", "ws_id:h px:f py:f qx:f qy:f", "columns:h rows:h", st=_WS)
_f(178, "INQUIRE PIXEL ARRAY", "ws_id:h px:f py:f first_column:h first_row:h columns:h rows:h",   # from the
   "invalid:B colour_indices:A", st=_WS, rules=(                      # pixel first_column, first_row right of
    _A(91, lambda ws, x, y, dc, dr, c, r: c < 1 or r < 1 or c * r > MAX_PIXEL_ARRAY or dc < 0 or dr < 0,  # and below P
       f"{{5}} x {{6}} pixels from offset ({{3}}, {{4}}): give 1 .. {MAX_PIXEL_ARRAY} cells, offsets >= 0",
       f"1..{MAX_PIXEL_ARRAY} cells"),))

del _k, _cls, _res


class _FunctionIdBase(enum.IntEnum):
    """A GKS function identification (the COMMAND's u16 function id)."""

    @property
    def spec(self) -> FunctionSpec:
        return FUNCTIONS[self]

    @property
    def title(self) -> str:
        """The name as ISO 7942 prints it: ``FunctionId.SET_LINETYPE.title == "SET LINETYPE"``."""
        return FUNCTIONS[self].title


FunctionId = _FunctionIdBase("FunctionId", {spec.name.upper(): fid for fid, spec in sorted(FUNCTIONS.items())},
                             module=__name__)
F = FunctionId
PRIMITIVES = frozenset(int(f) for f in (F.POLYLINE, F.POLYMARKER, F.TEXT, F.FILL_AREA, F.CELL_ARRAY,
                                         F.GENERALIZED_DRAWING_PRIMITIVE))
