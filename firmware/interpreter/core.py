"""The command interpreter of one workstation: entry points, dispatch, control, segments, inquiries."""
from __future__ import annotations

from collections import deque
from typing import Callable

import numpy as np

from firmware import isa
from firmware import protocol as P
from firmware.gks_errors import GKSError
from firmware.interpreter.at_point import primitives_at
from firmware.interpreter.attributes import Attributes
from firmware.interpreter.description import Description
from firmware.interpreter.inquiries import WorkstationInquiries
from firmware.interpreter.input import (
    CHOICE, INITIALISE, LOCATOR, PICK, REQUESTS, SAMPLE, SET_MODE, STRING, STROKE, VALUATOR, InputDevices,
)
from firmware.interpreter.common import (
    DEFAULT_INTENSITY, ESCAPE_NOT_SUPPORTED, FIRMWARE_FAULT, MAX_DETAIL_CHARS,
    MAX_PENDING, MAX_UNIT, REQUEST_PICK, TRANSFORM_RANGE, TUBE_UNITS, error_reply,
)
from firmware.interpreter.pick import LightPen
from firmware.interpreter.primitives import Primitives, _PrimitiveRun, _Registers
from firmware.interpreter.text import TextLayout
from firmware.interpreter.three_d import ThreeD
from firmware.protocol.functions import MAX_SVG_BYTES, SVG_CHUNK_BYTES
from firmware.segments import UNSEGMENTED, SegmentStore, TransformRangeError

F = P.FunctionId
FIRMWARE = "firmware"
# OPEN WORKSTATION's ws_type 1 accepts any Afterglow workstation; the device's own number names
# one kind (the lead's device registry, emulator.registry, gives each device its number).
WS_TYPE_ANY = 1
PIXEL_RADIUS_UNITS = 2.0               # INQUIRE PIXEL on a vector display: half a beam spot or so


class Interpreter(Attributes, WorkstationInquiries, InputDevices, LightPen, TextLayout, Primitives, ThreeD):
    """The firmware command interpreter of one workstation.

    ``Interpreter(machine)`` works on ``machine.display_file`` and applies batches
    at the machine's refresh sync; ``Interpreter(store=SegmentStore(...))`` works on
    a bare store (tests), where ``execute``/``execute_batch`` apply at once.
    """

    def __init__(self, machine=None, *, store: SegmentStore | None = None, device: str | None = None,
                 ws_type: int | None = None, luminance: Callable[[], np.ndarray] | None = None):
        if machine is None and store is None:
            raise ValueError("give a machine or a store")
        self.machine = machine
        self.store: SegmentStore = store if store is not None else machine.display_file
        # What the interpreter reads of the machine it runs on, in this one place: a Machine
        # always has .device, .ws_type, .crt, .has_light_pen, .processor, .at_sync(), .time_ns.
        pen = None
        self._set_pen = lambda position: None
        if machine is not None:
            device = device or machine.device
            ws_type = ws_type if ws_type is not None else machine.ws_type
            if machine.has_light_pen:
                pen = machine.processor
                self._set_pen = lambda position: machine.set_pen(*(position or (None, None)))
        self.device = device or "random-scan"
        # this workstation's GKS workstation type (OPEN WORKSTATION accepts it or WS_TYPE_ANY);
        # a bare store is a random-scan workstation (type 2) unless told otherwise
        self.ws_type = int(ws_type) if ws_type is not None else 2
        self._luminance = luminance
        # INQUIRE PIXEL on a frame-buffer board: the board answers the colour index it stores at a
        # point (``Board.pixel_index``; None where it keeps no frame buffer: a vector display)
        self._pixel_index = machine.pixel_index if machine is not None else (lambda x, y: None)
        # EXPORT SVG: the board draws its display file as SVG (``Machine.svg_text``; None: a bare store)
        self._svg_text = machine.svg_text if machine is not None else None
        self._svg = b""                          # the snapshot EXPORT SVG reads on in
        # the light pen: the display processor's pen circuit (None: no pick device here)
        self._pen = pen
        # the workstation description table (ISO 7942 6.6) of this machine
        self.description = Description(self.device, machine, has_pen=pen is not None)
        self.lut_changed: set[int] = set()       # frame-buffer colour table entries SET COLOUR REPRESENTATION changed
        self.pending: deque[bytes] = deque()
        self.commands_executed = 0
        self.errors_replied = 0
        self.last_error = ""
        self.ws_id: int | None = None            # the open workstation's identifier
        self.active = False
        self.messages: deque[str] = deque(maxlen=16)   # MESSAGE texts (shown by a window, if any)
        self.request_timeout_ns = P.REQUEST_TIMEOUT_NS
        self._waiting: dict | None = None            # a REQUEST PICK at the head of ``pending``
        self.refused_segment: int | None = None      # CREATE SEGMENT refused (301) but open on the host
        self._pick_ids: dict[int, tuple[list[int], list[int]]] = {}   # segment -> (code offsets, pick ids)
        self._handlers = self._build_handlers()
        self.init_three_d()
        self.reset_attributes()
        self._set_ws_transform((0.0, 1.0, 0.0, 1.0), (0.0, float(MAX_UNIT), 0.0, float(MAX_UNIT)))

    # ------------------------------------------------------------------ state
    def reset_attributes(self) -> None:
        """GKS default attributes (ISO 7942 GKS description table, individual attributes)."""
        self.linetype = 1
        self.linewidth_scale = 1.0
        self.polyline_colour = 1
        self.marker_type = 3
        self.marker_size_scale = 1.0
        self.polymarker_colour = 1
        self.text_font, self.text_precision = 1, 0
        self.char_expansion, self.char_spacing = 1.0, 0.0
        self.text_colour = 1
        self.char_height = 0.01
        self.char_up = (0.0, 1.0)
        self.text_path = 0
        self.text_alignment = (0, 0)           # NORMAL, NORMAL
        self.fill_style, self.fill_style_index, self.fill_colour = 0, 1, 1
        self.pick_id = 0
        self.intensity = DEFAULT_INTENSITY
        self.bundle_indices = {"polyline": 1, "polymarker": 1, "text": 1, "fill": 1}
        self.asf = (1,) * 13
        self.colour_table: dict[int, tuple[float, float, float]] = {}
        self.representations: dict[tuple[str, int], tuple] = {}
        self.reset_bundles()                   # the predefined bundles (firmware.interpreter.description)
        self.deferral = self.description.default_deferral()
        self._registers: dict[int, _Registers] = {}
        # the pick device's state (ISO 7942 workstation state list): REQUEST mode, echo on,
        # initial measure NOPICK; pen detections before the last INITIALISE PICK do not count
        self.reset_three_d()                   # the 3-D state (firmware.interpreter.three_d)
        self.pick_mode, self.pick_echo = P.REQUEST_MODE, 1
        self.pick_initial = (P.STATUS_NOPICK, 0, 0)
        self._pick_since_ns = self._now()
        self.reset_input()

    def _now(self) -> int:
        return int(self.machine.time_ns) if self.machine is not None else 0

    def reset_session(self) -> None:
        """A new host session: the workstation is closed (the display file stays on the tube)."""
        self.pending.clear()
        self._end_request()
        self.refused_segment = None
        if self.store.open_segment is not None:
            self.store.close_segment()
        self.ws_id = None
        self.active = False
        self.reset_attributes()

    def _set_ws_transform(self, window, viewport) -> None:
        wx0, wx1, wy0, wy1 = window
        vx0, vx1, vy0, vy1 = viewport
        self.ws_window, self.ws_viewport = tuple(window), tuple(viewport)
        self._scale = min((vx1 - vx0) / (wx1 - wx0), (vy1 - vy0) / (wy1 - wy0))
        self._offset = (vx0 - wx0 * self._scale, vy0 - wy0 * self._scale)

    def ndc_to_units(self, points) -> np.ndarray:
        p = np.asarray(points, dtype=np.float64).reshape(-1, 2)
        return np.rint(p * self._scale + np.asarray(self._offset))

    def units_to_ndc(self, x_units: float, y_units: float) -> tuple[float, float]:
        """Screen units -> NDC through the workstation transformation (the inverse of ndc_to_units)."""
        return ((x_units - self._offset[0]) / self._scale, (y_units - self._offset[1]) / self._scale)

    def inject_at_units(self, input_class: int, trigger: bool = True, x_units: float = 0.0, y_units: float = 0.0,
                        **values) -> None:
        """Input from the emulator's own window at the machine's time, a point given in screen units."""
        x, y = self.units_to_ndc(x_units, y_units)
        self.inject(input_class, 1, None, trigger, x=x, y=y, **values)

    def _ws_matrix(self) -> np.ndarray:
        s, (ox, oy) = self._scale, self._offset
        return np.array([[s, 0.0, ox], [0.0, s, oy], [0.0, 0.0, 1.0]])

    def matrix_to_units(self, m_ndc) -> np.ndarray:
        w = self._ws_matrix()
        m = np.vstack([np.asarray(m_ndc, dtype=np.float64).reshape(2, 3), [0.0, 0.0, 1.0]])
        return (w @ m @ np.linalg.inv(w))[:2]

    def matrix_to_ndc(self, m_units) -> np.ndarray:
        w = self._ws_matrix()
        m = np.vstack([np.asarray(m_units, dtype=np.float64).reshape(2, 3), [0.0, 0.0, 1.0]])
        return (np.linalg.inv(w) @ m @ w)[:2]

    # ------------------------------------------------------------------ the state view of the GKS rules
    # (firmware.protocol.rules.StateView: what the function table's checks read of this workstation)
    @property
    def operating_state(self) -> int:
        """0 GKCL .. 4 SGOP as this workstation sees it (GKOP when no workstation is open)."""
        if self.ws_id is None:
            return 1
        if self.store.open_segment is not None or self.refused_segment is not None:
            return 4
        return 3 if self.active else 2

    @property
    def open_segment(self) -> int | None:
        """The open segment (a CREATE SEGMENT refused for lack of storage counts: it is open on the host)."""
        name = self.store.open_segment
        return self.refused_segment if name is None else name

    def segment_exists(self, name: int) -> bool:
        try:
            self.store.segment(name)
        except GKSError:
            return False
        return True

    def segment_on_workstation(self, ws_id: int, name: int) -> bool:
        return ws_id == self.ws_id and self.segment_exists(name)

    def workstation_open(self, ws_id: int) -> bool:
        return self.ws_id is not None and ws_id == self.ws_id

    def workstation_active(self, ws_id: int) -> bool:
        return self.workstation_open(ws_id) and self.active

    # ------------------------------------------------------------------ entry points
    def submit(self, payload: bytes) -> bool:
        """Queue one COMMAND payload for the next sync; False (not queued) when MAX_PENDING wait."""
        if len(self.pending) >= MAX_PENDING:
            return False
        self.pending.append(bytes(payload))
        return True

    def apply(self) -> list[bytes]:
        """Run every queued command at the refresh sync; their replies, in call order.

        A REQUEST PICK waiting for the pen stays at the head of the queue with every
        command after it (GKS's REQUEST blocks the caller, so nothing after it has
        happened yet): each call checks it, and once the pen has seen a detectable
        segment, or ``request_timeout_ns`` of simulated time have passed, its reply
        comes first and the rest run."""
        out: list[bytes] = []
        self.advance_input()
        if self._waiting is not None:
            reply = self._poll_request() if self._waiting.get("fid", REQUEST_PICK) == REQUEST_PICK \
                else self._poll_input_request()
            if reply is None:
                return out
            self.pending.popleft()
            out.append(reply)
        if not self.pending:
            return out
        batch = list(self.pending)
        self.pending.clear()
        if self.machine is None:
            return out + self.execute_batch(batch)
        with self.machine.at_sync():
            return out + self.execute_batch(batch)

    def execute(self, payload: bytes) -> bytes | None:
        """Decode and run one COMMAND payload now; returns its REPLY payload (None for a
        REQUEST PICK that waits for the pen: ``apply`` gives its reply later)."""
        replies = self.execute_batch([payload])
        return replies[0] if replies else None

    def execute_batch(self, payloads) -> list[bytes]:
        """Run the commands in order; their replies.  At a REQUEST PICK that must wait, the
        request and the commands after it go back to the head of ``pending`` (fewer replies)."""
        replies: list[bytes | None] = []
        run = _PrimitiveRun(self)
        payloads = list(payloads)
        for i, payload in enumerate(payloads):
            self.commands_executed += 1
            fid = -1
            try:
                cmd = P.decode_command(payload)
                fid = cmd.function_id
                if fid in REQUESTS:
                    run.flush(replies)
                    run = _PrimitiveRun(self)
                    if fid == REQUEST_PICK:
                        self._start_request(cmd)
                    else:
                        self._check(cmd)
                        self._start_input_request(cmd)
                    self.pending.extendleft(reversed(payloads[i:]))
                    break
                if fid in P.PRIMITIVES:
                    target = self._target_for_primitive(cmd)
                    if run.target is not None and run.target != target:
                        run.flush(replies)
                        run = _PrimitiveRun(self)
                    run.add(target, len(replies), cmd)
                    replies.append(None)               # filled in by run.flush
                    continue
                run.flush(replies)
                run = _PrimitiveRun(self)
                values = self._dispatch(cmd)
                replies.append(P.encode_reply(fid, 0, values))
            except Exception as exc:                   # noqa: BLE001 - the firmware never crashes
                replies.append(self._error(fid, payload, exc))
        run.flush(replies)
        return replies

    # ------------------------------------------------------------------ errors
    def _error(self, fid: int, payload: bytes, exc: BaseException) -> bytes:
        if fid < 0 and len(payload) >= 2:
            fid = int.from_bytes(bytes(payload[:2]), "little")
        if isinstance(exc, GKSError):
            number, detail = exc.number, exc.detail or str(exc)
        elif isinstance(exc, P.ProtocolError):
            number, detail = exc.gks_error, str(exc)
        elif isinstance(exc, TransformRangeError):
            number, detail = TRANSFORM_RANGE, str(exc)
        elif isinstance(exc, MemoryError):
            number, detail = 300, "firmware out of memory"
        else:
            number, detail = FIRMWARE_FAULT, f"{type(exc).__name__}: {exc}"
        self.errors_replied += 1
        self.last_error = f"{number}: {detail}"
        try:
            return error_reply(fid, number, detail)
        except Exception:                              # noqa: BLE001
            return error_reply(0xFFFF, number, "unencodable detail")

    # ------------------------------------------------------------------ dispatch
    def _check(self, cmd: P.Command) -> None:
        """The function table's GKS rules for this call, on this workstation's state."""
        P.FUNCTIONS[cmd.function_id].check(self, cmd.args, FIRMWARE)

    def _dispatch(self, cmd: P.Command) -> tuple:
        self._check(cmd)
        handler = self._handlers.get(cmd.function_id)
        if handler is None:
            raise GKSError(FIRMWARE_FAULT, P.FUNCTIONS[cmd.function_id].title, "not implemented by this workstation")
        result = handler(*cmd.args)
        return () if result is None else tuple(result)

    def handled_functions(self) -> frozenset[int]:
        """Every function id this firmware answers: its handlers, the output primitives and REQUEST PICK."""
        return frozenset(int(f) for f in self._handlers) | P.PRIMITIVES | REQUESTS

    def _build_handlers(self) -> dict[int, Callable]:
        """Function id -> handler (the output primitives and REQUEST PICK run in ``execute_batch``)."""
        store = self.store
        h: dict[int, Callable] = {
            F.OPEN_GKS: lambda: None, F.CLOSE_GKS: lambda: None,
            F.OPEN_WORKSTATION: self._open_workstation, F.CLOSE_WORKSTATION: self._close_workstation,
            F.ACTIVATE_WORKSTATION: self._activate, F.DEACTIVATE_WORKSTATION: self._deactivate,
            F.CLEAR_WORKSTATION: self._clear_workstation, F.REDRAW_ALL_SEGMENTS_ON_WORKSTATION: self._redraw,
            F.UPDATE_WORKSTATION: lambda ws, flag: None, F.SET_DEFERRAL_STATE: self._deferral,
            F.MESSAGE: self._message, F.ESCAPE: self._escape,
            F.SET_POLYLINE_INDEX: lambda i: self._bundle("polyline", i),
            F.SET_LINETYPE: self._set_linetype, F.SET_LINEWIDTH_SCALE_FACTOR: self._set_linewidth,
            F.SET_POLYLINE_COLOUR_INDEX: lambda c: setattr(self, "polyline_colour", c),
            F.SET_POLYMARKER_INDEX: lambda i: self._bundle("polymarker", i),
            F.SET_MARKER_TYPE: self._set_marker_type, F.SET_MARKER_SIZE_SCALE_FACTOR: self._set_marker_size,
            F.SET_POLYMARKER_COLOUR_INDEX: lambda c: setattr(self, "polymarker_colour", c),
            F.SET_TEXT_INDEX: lambda i: self._bundle("text", i),
            F.SET_TEXT_FONT_AND_PRECISION: self._set_font,
            F.SET_CHARACTER_EXPANSION_FACTOR: self._set_expansion, F.SET_CHARACTER_SPACING: self._set_spacing,
            F.SET_TEXT_COLOUR_INDEX: lambda c: setattr(self, "text_colour", c),
            F.SET_CHARACTER_HEIGHT: self._set_char_height, F.SET_CHARACTER_UP_VECTOR: self._set_up_vector,
            F.SET_TEXT_PATH: self._set_text_path, F.SET_TEXT_ALIGNMENT: self._set_text_alignment,
            F.SET_FILL_AREA_INDEX: lambda i: self._bundle("fill", i),
            F.SET_FILL_AREA_INTERIOR_STYLE: self._set_interior_style,
            F.SET_FILL_AREA_STYLE_INDEX: self._set_style_index,
            F.SET_FILL_AREA_COLOUR_INDEX: lambda c: setattr(self, "fill_colour", c),
            F.SET_PATTERN_SIZE: lambda x, y: None, F.SET_PATTERN_REFERENCE_POINT: lambda x, y: None,
            F.SET_ASPECT_SOURCE_FLAGS: self._set_asf, F.SET_PICK_IDENTIFIER: self._set_pick_id,
            F.SET_POLYLINE_REPRESENTATION: lambda ws, *a: self._representation("polyline", a),
            F.SET_POLYMARKER_REPRESENTATION: lambda ws, *a: self._representation("polymarker", a),
            F.SET_TEXT_REPRESENTATION: lambda ws, *a: self._representation("text", a),
            F.SET_FILL_AREA_REPRESENTATION: lambda ws, *a: self._representation("fill", a),
            F.SET_PATTERN_REPRESENTATION: lambda ws, *a: self._representation("pattern", a),
            F.SET_COLOUR_REPRESENTATION: self._set_colour_representation,
            # normalisation is the host's: the firmware only checks what it is told (the table's rules)
            F.SET_WINDOW: lambda t, *r: None, F.SET_VIEWPORT: lambda t, *r: None,
            F.SET_VIEWPORT_INPUT_PRIORITY: lambda t, r, p: None,
            F.SELECT_NORMALIZATION_TRANSFORMATION: lambda t: None, F.SET_CLIPPING_INDICATOR: lambda c: None,
            F.SET_WORKSTATION_WINDOW: self._set_ws_window, F.SET_WORKSTATION_VIEWPORT: self._set_ws_viewport,
            F.CREATE_SEGMENT: self._create_segment, F.CLOSE_SEGMENT: self._close_segment,
            F.RENAME_SEGMENT: self._rename_segment, F.DELETE_SEGMENT: self._delete_segment,
            F.DELETE_SEGMENT_FROM_WORKSTATION: lambda ws, n: self._delete_segment(n),
            F.ASSOCIATE_SEGMENT_WITH_WORKSTATION: lambda ws, n: None,   # a stored segment is associated
            F.COPY_SEGMENT_TO_WORKSTATION: self._copy_segment, F.INSERT_SEGMENT: self._insert_segment,
            F.SET_SEGMENT_TRANSFORMATION: self._set_segment_transformation,
            F.SET_VISIBILITY: lambda n, v: store.set_visibility(n, bool(v)),
            F.SET_HIGHLIGHTING: lambda n, v: store.set_highlighting(n, bool(v)),
            F.SET_SEGMENT_PRIORITY: lambda n, p: store.set_segment_priority(n, p),
            F.SET_DETECTABILITY: lambda n, v: store.set_detectability(n, bool(v)),
            F.EMERGENCY_CLOSE_GKS: self._emergency_close,
            F.INQUIRE_OPERATING_STATE_VALUE: lambda: (self.operating_state,),
            F.INQUIRE_WORKSTATION_STATE: lambda ws: (1 if self.active else 0,),
            F.INQUIRE_SET_OF_OPEN_WORKSTATIONS:
                lambda: (np.array([] if self.ws_id is None else [self.ws_id], dtype=np.int32),),
            F.INQUIRE_SET_OF_SEGMENT_NAMES_IN_USE: lambda: (np.array(store.names(), dtype=np.int32),),
            F.INQUIRE_NAME_OF_OPEN_SEGMENT: lambda: (store.open_segment or 0,),
            F.INQUIRE_SEGMENT_ATTRIBUTES: self._inquire_segment_attributes,
            F.INQUIRE_WORKSTATION_CONNECTION_AND_TYPE: lambda ws: (0, self.ws_type),
            F.INQUIRE_DISPLAY_SPACE_SIZE: self._inquire_display_space,
            F.INQUIRE_CURRENT_NORMALIZATION_TRANSFORMATION_NUMBER: lambda: (0,),
            F.INQUIRE_NORMALIZATION_TRANSFORMATION: self._inquire_ntran,
            F.INQUIRE_TEXT_EXTENT: self._inquire_text_extent,
            F.INQUIRE_COLOUR_REPRESENTATION: self._inquire_colour_representation,
            F.INQUIRE_SEGMENT_STORAGE: lambda ws: (store.free_words, store.memory.size - store.refresh_words),
            F.INQUIRE_PIXEL: self._inquire_pixel,
            F.EXPORT_SVG: self._export_svg,
            F.INQUIRE_SIMULATED_TIME: lambda ws: divmod(self._now(), 1_000_000_000),
            F.SET_INTENSITY: self._set_intensity,
        }
        for cls in (LOCATOR, STROKE, VALUATOR, CHOICE, STRING):      # input (firmware.interpreter.input)
            h[INITIALISE[cls]] = self._initialise(cls)
            h[SET_MODE[cls]] = self._set_mode(cls)
            h[SAMPLE[cls]] = self._sample(cls)
        for fid in range(F.GET_LOCATOR, F.GET_STRING + 1):
            h[fid] = self._get_event_value(fid)
        h[F.INITIALISE_PICK] = self._initialise_pick
        h[F.SET_PICK_MODE] = self._set_pick_mode
        h[F.SAMPLE_PICK] = self._sample_pick
        h[F.AWAIT_EVENT] = self._await_event
        h[F.FLUSH_DEVICE_EVENTS] = self._flush_device_events
        h[F.INJECT_INPUT] = self._inject_input
        h[F.INQUIRE_NUMBER_OF_AVAILABLE_LOGICAL_INPUT_DEVICES] = \
            lambda ws: (1, 1, 1, 1, 1 if self._pen is not None else 0, 1)
        h.update(self.inquiry_handlers())             # description table, state list (inquiries.py)
        h.update(self.three_d_handlers())             # 3-D (firmware.interpreter.three_d)
        return h

    # ------------------------------------------------------------------ control
    def _open_workstation(self, ws_id: int, connection_id: int, ws_type: int) -> None:
        fn = F.OPEN_WORKSTATION.title
        if self.ws_id is not None:
            raise GKSError(24, fn, f"workstation {self.ws_id} is already open on this line")
        own = self.ws_type
        if ws_type not in (WS_TYPE_ANY, own):
            raise GKSError(22, fn, f"workstation type {ws_type}; this is a {self.device} workstation "
                                   f"(type {own}, or {WS_TYPE_ANY} for any)")
        if self.store.open_segment is not None:
            self.store.close_segment()
        self.store.clear_all()                          # a workstation opens with a clear display surface
        self._pick_ids.clear()
        fb = self.description.framebuffer
        for index in sorted(self.lut_changed):          # and the look-up table the board predefines
            fb.set_colour_representation(index, *self.description.predefined_colours.get(index, (0.0, 0.0, 0.0)))
        self.lut_changed.clear()
        self.reset_attributes()
        self.ws_id, self.active = int(ws_id), False

    def _close_workstation(self, ws_id: int) -> None:
        if self.store.open_segment is not None:
            self.store.close_segment()
        # The display file stays on the tube (the picture outlives the session, like a
        # terminal's screen after the host logs off); the next OPEN WORKSTATION clears it.
        self.ws_id = None

    def _activate(self, ws_id: int) -> None:
        self.active = True

    def _deactivate(self, ws_id: int) -> None:
        self.active = False

    def _emergency_close(self) -> None:
        if self.store.open_segment is not None:
            self.store.close_segment()
        self.active = False
        self.ws_id = None

    def _clear_workstation(self, ws_id: int, control_flag: int) -> None:
        self.store.clear_all()                          # GKS 6 while a segment is open
        self._registers.clear()
        self._pick_ids.clear()

    def _redraw(self, ws_id: int) -> None:
        # Clear the display surface and redisplay the segments: primitives outside segments go.
        self.store.clear_unsegmented()
        self._registers.pop(UNSEGMENTED, None)

    def _deferral(self, ws_id: int, mode: int, regen: int) -> None:
        if mode > 3 or regen > 1:
            raise GKSError(FIRMWARE_FAULT, "SET DEFERRAL STATE", f"deferral mode {mode}, regeneration {regen}")
        self.deferral = (mode, regen)

    def _message(self, ws_id: int, text: str) -> None:
        self.messages.append(text[:MAX_DETAIL_CHARS])

    def _escape(self, escape_id: int, data: bytes):
        raise GKSError(ESCAPE_NOT_SUPPORTED, "ESCAPE", f"escape function {escape_id} is not supported")

    def _get_event_value(self, fid: int):
        title = P.FUNCTIONS[fid].title

        def handler(*args):
            # GKS's input queue and current event report are the host's (emulator.gks.input): the
            # workstation sends each event report as an EVENT frame and keeps none
            raise GKSError(150, title, "the current event report is the host's: call GET on the host library")
        return handler

    # ------------------------------------------------------------------ segments
    def _create_segment(self, name: int) -> None:
        # the table's rules checked the state (3: a refused segment counts as open), 120 and 121
        try:
            self.store.create_segment(name)
        except GKSError as e:
            if e.number == 301:
                # The host's calls are pipelined: it goes on as if the segment were open.  Until
                # its CLOSE SEGMENT, output for the refused segment is refused too (301), so
                # nothing lands elsewhere; the host forgets the name when this error reaches it.
                self.refused_segment = int(name)
            raise
        self._registers[int(name)] = _Registers()
        self._pick_ids.pop(int(name), None)

    def _close_segment(self) -> None:
        if self.refused_segment is not None:
            self.refused_segment = None             # the refused segment's CLOSE: nothing to close
            return
        self.store.close_segment()

    def _rename_segment(self, old: int, new: int) -> None:
        self.store.rename_segment(old, new)
        regs = self._registers.pop(old, None)
        if regs is not None:
            self._registers[new] = regs
        ids = self._pick_ids.pop(old, None)
        if ids is not None:
            self._pick_ids[new] = ids

    def _delete_segment(self, name: int) -> None:
        self.store.delete_segment(name)
        self._registers.pop(name, None)
        self._pick_ids.pop(name, None)

    def _copy_segment(self, ws_id: int, name: int) -> None:
        """COPY SEGMENT TO WORKSTATION: the segment's code, transformed, into the unsegmented area."""
        entry = self.store.segment(name)
        self._insert_code(entry, np.asarray(entry.transform, dtype=np.float64), F.COPY_SEGMENT_TO_WORKSTATION.title)

    def _insert_segment(self, name: int, *matrix: float) -> None:
        """INSERT SEGMENT: the segment's code, with its own and the given (NDC) matrix applied."""
        fn = F.INSERT_SEGMENT.title
        entry = self.store.segment(name)
        outer = np.vstack([self.matrix_to_units(matrix), [0, 0, 1]])
        inner = np.vstack([np.asarray(entry.transform, dtype=np.float64), [0, 0, 1]])
        self._insert_code(entry, (outer @ inner)[:2], fn)

    def _insert_code(self, entry, matrix_units: np.ndarray, fn: str) -> None:
        words = self.store.segment_words(entry.name)[:-1].astype(np.int64)   # without RETURN
        out = words.copy()
        a, b, tx = matrix_units[0]
        c, d, ty = matrix_units[1]
        i, n = 0, words.size
        absolute = {isa.MOVE_ABS.code, isa.LINE_ABS.code, isa.POINT.code}
        relative = {isa.MOVE_REL.code, isa.LINE_REL.code}
        while i < n:                                    # one step per instruction
            ins = isa.decode_at(words.astype(np.uint16), i)
            code = int(words[i]) >> isa.OPCODE_SHIFT
            if code in absolute or code in relative:
                x, y = (isa.from_word(int(words[i + 1]), True), isa.from_word(int(words[i + 2]), True))
                if code in absolute:
                    nx, ny = a * x + b * y + tx, c * x + d * y + ty
                else:
                    nx, ny = a * x + b * y, c * x + d * y
                out[i + 1] = int(np.clip(np.rint(nx), -0x8000, 0x7FFF)) & 0xFFFF
                out[i + 2] = int(np.clip(np.rint(ny), -0x8000, 0x7FFF)) & 0xFFFF
            i += ins.length
        target = self.store.open_segment or UNSEGMENTED
        addr = self.store.append(out.astype(np.uint16), fn)
        self._registers[target] = _Registers()          # the copied code left the registers unknown
        if target != UNSEGMENTED and out.size:
            # the inserted primitives keep the pick identifiers they were created with
            base = addr - self.store.segment(target).start
            self.note_pick_id(target, base, self._pick_id_at(entry.name, 0))
            offsets, ids = self._pick_ids.get(entry.name, ((), ()))
            for o, pid in zip(list(offsets), list(ids)):
                if o < out.size:
                    self.note_pick_id(target, base + o, pid)

    def _set_segment_transformation(self, name: int, *matrix: float) -> None:
        self.store.set_segment_transformation(name, self.matrix_to_units(matrix))

    # ------------------------------------------------------------------ inquiries
    def _inquire_segment_attributes(self, name: int) -> tuple:
        e = self.store.segment(name)
        m = self.matrix_to_ndc(e.transform)
        return (*[float(v) for v in m.reshape(-1)], int(e.visible), int(e.highlighted),
                float(e.priority), int(e.detectable))

    def _inquire_display_space(self, ws_type: int) -> tuple:
        if ws_type not in (WS_TYPE_ANY, self.ws_type):
            raise GKSError(22, "INQUIRE DISPLAY SPACE SIZE", f"workstation type {ws_type}")
        return (1, float(MAX_UNIT), float(MAX_UNIT), TUBE_UNITS, TUBE_UNITS)   # units: OTHER

    def _inquire_ntran(self, t: int) -> tuple:
        if t != 0:
            raise GKSError(50, "INQUIRE NORMALIZATION TRANSFORMATION",
                           "normalisation transformations are kept by the host")
        return (0.0, 1.0, 0.0, 1.0, 0.0, 1.0, 0.0, 1.0)

    def _inquire_colour_representation(self, ws_id: int, index: int) -> tuple:
        if index in self.colour_table:
            return self.colour_table[index]
        fb = self.description.framebuffer
        if fb is not None and index < fb.colour_entries:
            return fb.colour_representation(index)
        predefined = self.description.predefined_colours
        return predefined.get(index, (0.0, 0.0, 0.0) if index == 0 else (1.0, 1.0, 1.0))

    def _export_svg(self, ws_id: int, offset: int) -> tuple:
        """EXPORT SVG (Afterglow): SVG_CHUNK_BYTES of the picture from ``offset``; offset 0 takes a new
        snapshot (at most MAX_SVG_BYTES), later offsets read on in it."""
        fn = F.EXPORT_SVG.title
        if offset == 0:
            if self._svg_text is None:
                raise GKSError(FIRMWARE_FAULT, fn, "this workstation has no display processor to draw it")
            text = self._svg_text().encode("utf-8")
            if len(text) > MAX_SVG_BYTES:
                raise GKSError(300, fn, f"the SVG would be {len(text):,} bytes; at most {MAX_SVG_BYTES:,}")
            self._svg = text
        if offset > len(self._svg):
            raise GKSError(2000, fn, f"offset {offset}: the SVG snapshot is {len(self._svg)} bytes (ask offset 0 first)")
        return len(self._svg), self._svg[offset:offset + SVG_CHUNK_BYTES]

    def _inquire_pixel(self, ws_id: int, x: float, y: float) -> tuple:
        """INQUIRE PIXEL (ISO 7942 5.12): the colour index at NDC (x, y).

        A frame buffer holds colour indices: the index of the pixel there, in the newest complete
        picture.  A vector display has no pixels: the colour index of the last primitive the
        refresh draws within ``PIXEL_RADIUS_UNITS`` of the point (the one on top), else 0 (the
        background)."""
        (ux, uy), = self.ndc_to_units([[x, y]])
        index = self._pixel_index(float(ux), float(uy))
        if index is not None:
            return (int(index),)
        hits = primitives_at(self.store, float(ux), float(uy), PIXEL_RADIUS_UNITS)
        return (int(hits[-1][2]) if hits else 0,)
