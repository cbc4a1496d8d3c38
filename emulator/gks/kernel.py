"""The GKS kernel on the host: operating states, normalisation transformations, output and attributes.

Every call is checked by its entry in the function table (``firmware.protocol``:
the same rules the workstation firmware evaluates), on this kernel's own state
(``_HostView``), before anything is sent.  Segments, input and inquiries are
in ``emulator.gks.segments`` and ``emulator.gks.inquiry``; the functions with
no hand-written method here are made from the table (``emulator.gks.generated``).
"""
from __future__ import annotations

import math
from collections import deque
from collections.abc import Mapping
from typing import NamedTuple

import numpy as np

from emulator import registry
from emulator.gks.clipping import SMALL_POINTS, _rect_inside, clip_polygon, clip_polyline
from emulator.gks.line import ASAP, ASTI, BNIG, BNIL, _Workstation
from emulator.gks.metafile import WS_TYPE_MI, WS_TYPE_MO, open_metafile_workstation
from emulator.gks.wiss import NO_CLIP, WS_TYPE_WISS, SegmentRecord, WissWorkstation
from firmware import protocol as P
from firmware.colour import convert
from firmware.gks_errors import LINETYPE_NOT_SUPPORTED, GKSError
from firmware.protocol.gdp import GDP_NAMES, hardware_bounds, on_curve_hardware, pack_data, unknown_gdp
from firmware.protocol.gdp import inside as gdp_inside
from firmware.protocol.rules import GKCL, GKOP, HOST, MAX_COLOUR_INDEX, MAX_NTRAN, MAX_SEGMENT_NAME, SGOP, \
    STATE_NAMES, WSAC, WSOP, valid_name

F = P.FunctionId

# Enumerations (ISO 7942)
NOCLIP, CLIP = 0, 1
CONDITIONALLY, ALWAYS = 0, 1
POSTPONE, PERFORM = 0, 1
INVISIBLE, VISIBLE = 0, 1
NORMAL, HIGHLIGHTED = 0, 1
UNDETECTABLE, DETECTABLE = 0, 1
HOLLOW, SOLID, PATTERN, HATCH = 0, 1, 2, 3
WC, NDC = 0, 1
# input: operating modes, echo switch, request/sample status (ISO 7942 enumerations)
REQUEST, SAMPLE, EVENT = P.REQUEST_MODE, P.SAMPLE_MODE, P.EVENT_MODE
NOECHO, ECHO = 0, 1
NONE, OK, NOPICK = P.STATUS_NONE, P.STATUS_OK, P.STATUS_NOPICK
# text alignment
AHNORM, ALEFT, ACENTRE, ARIGHT = 0, 1, 2, 3
AVNORM, ATOP, ACAP, AHALF, ABASE, ABOTTOM = 0, 1, 2, 3, 4, 5
# colour models for set_colour_representation (GKS's colour model attribute; the notes' conversions)
COLOUR_MODELS = ("RGB", "HSV", "CMY")

# Workstation types: 1 is any Afterglow workstation; each device has its own (emulator.registry).
WS_TYPE_AFTERGLOW = registry.WS_TYPE_ANY
WISS = WS_TYPE_WISS          # the workstation-independent segment storage (emulator.gks.wiss)
MO, MI = WS_TYPE_MO, WS_TYPE_MI   # metafile output and input (emulator.gks.metafile)


class _WorkstationTypes(Mapping):
    """Device name -> GKS workstation type, read from the device registry at each use."""

    def __getitem__(self, name: str) -> int:
        types = registry.workstation_types()
        if name not in types:
            raise KeyError(name)
        return types[name]

    def __iter__(self):
        return iter(registry.workstation_types())

    def __len__(self) -> int:
        return len(registry.workstation_types())

    def __repr__(self) -> str:
        return f"WS_TYPES({registry.workstation_types()!r})"


WS_TYPES = _WorkstationTypes()

# the GKS description table's workstation maximum numbers (INQUIRE WORKSTATION MAXIMUM NUMBERS)
MAX_OPEN_WORKSTATIONS = MAX_ACTIVE_WORKSTATIONS = MAX_ASSOCIATED_WORKSTATIONS = 16
POINTS_PER_COMMAND = P.max_points("P")
IDENTITY_MATRIX = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0))
_POLYLINE, _POLYMARKER, _FILL_AREA = int(F.POLYLINE), int(F.POLYMARKER), int(F.FILL_AREA)
_GDP = int(F.GENERALIZED_DRAWING_PRIMITIVE)


class SegmentAttributes(NamedTuple):
    transformation: tuple            # 2x3, NDC
    visible: bool
    highlighted: bool
    priority: float
    detectable: bool


class _NTran:
    __slots__ = ("window", "viewport")

    def __init__(self):
        self.window = (0.0, 1.0, 0.0, 1.0)
        self.viewport = (0.0, 1.0, 0.0, 1.0)


def _name_ok(name) -> bool:
    return valid_name(name)


class _HostView:
    """The GKS kernel's state as the function table's rules read it (``firmware.protocol.rules.StateView``)."""

    __slots__ = ("g",)

    def __init__(self, g: "Kernel"):
        self.g = g

    @property
    def operating_state(self) -> int:
        return self.g._state

    @property
    def open_segment(self) -> int | None:
        return self.g._open_segment

    def segment_exists(self, name: int) -> bool:
        return name in self.g._segments

    def segment_on_workstation(self, ws_id: int, name: int) -> bool:
        return ws_id in self.g._segments.get(name, ())

    def workstation_open(self, ws_id: int) -> bool:
        return ws_id in self.g._ws

    def workstation_active(self, ws_id: int) -> bool:
        ws = self.g._ws.get(ws_id)
        return ws is not None and ws.active

    def wiss_open(self) -> bool:
        return self.g._wiss is not None

    def segment_in_wiss(self, name: int) -> bool:
        w = self.g._wiss
        return w is not None and w.ws_id in self.g._segments.get(name, ())


class Kernel:
    """The GKS state and the control, transformation, output and attribute functions."""

    def __init__(self):
        self._state = GKCL
        self._fn = ""
        self._ws: dict[int, _Workstation] = {}
        self._errors: deque[GKSError] = deque()
        self._segments: dict[int, set[int]] = {}     # name -> workstations it is stored on
        self._refused: set[int] = set()              # the open segment, refused by every workstation
        self._open_segment: int | None = None
        self._records: dict[int, SegmentRecord] = {}  # name -> its primitives (emulator.gks.wiss)
        self._wiss: WissWorkstation | None = None
        self._view = _HostView(self)
        self._reset_state_list()

    def _reset_state_list(self) -> None:
        self._ntran = [_NTran() for _ in range(MAX_NTRAN + 1)]
        self._ntran_cache: dict[int, tuple] = {}
        self._current = 0
        self._clip = CLIP
        # attributes the workstation needs (function id -> arguments), replayed at OPEN WORKSTATION
        self._attrs: dict[int, tuple] = {}
        self.char_height = 0.01
        self.char_up = (0.0, 1.0)

    # ------------------------------------------------------------------ checks
    def _check(self, fid: int, *args) -> None:
        """The function table's GKS rules for this call, on the host's state (raise at the call)."""
        spec = P.FUNCTIONS[fid]
        self._fn = spec.title
        spec.check(self._view, args, HOST)

    def _enter(self, fn: str, *states: int, error: int) -> None:
        """A state check for a host-only function (one the function table does not list)."""
        self._fn = fn
        if self._state not in states:
            raise GKSError(error, fn, f"GKS is in state {STATE_NAMES[self._state]}")

    def _any_open(self, fn: str) -> None:
        self._enter(fn, GKOP, WSOP, WSAC, SGOP, error=8)

    def _ws_of(self, ws_id, fn: str) -> _Workstation:
        if isinstance(ws_id, bool) or not isinstance(ws_id, (int, np.integer)) or ws_id < 1:
            raise GKSError(20, fn, f"workstation identifier {ws_id!r}")
        ws = self._ws.get(int(ws_id))
        if ws is None:
            raise GKSError(25, fn, f"workstation {ws_id} is not open")
        return ws

    def _raise_pending(self) -> None:
        if self._errors:
            raise self._errors.popleft()

    def _send_all(self, fid: int, *args, active_only: bool = False) -> None:
        payload = P.encode_command(fid, *args)
        for ws in self._ws.values():
            if ws.active or not active_only:
                ws.send(payload, fid)

    def _send_attr(self, fid: int, *args) -> None:
        self._attrs[fid] = args
        payload = self._encode(P.FUNCTIONS[fid].title, fid, *args)
        for ws in self._ws.values():
            ws.send(payload, fid)
        if self._open_segment is not None:
            rec = self._records.get(self._open_segment)
            if rec is not None:
                rec.add_attribute(fid, payload)

    def _sync(self, wss=None) -> None:
        for ws in (self._ws.values() if wss is None else wss):
            ws.flush()
        self._raise_pending()

    def _encode(self, fn: str, fid: int, *args) -> bytes:
        try:
            return P.encode_command(fid, *args)
        except P.CommandError as e:
            raise GKSError(e.gks_error if e.gks_error != 304 else 300, fn, str(e)) from None

    def take_errors(self) -> list[GKSError]:
        """Every error reported so far and not yet raised (and forget them)."""
        for ws in self._ws.values():
            ws.pump()
        out = list(self._errors)
        self._errors.clear()
        return out

    def flush(self) -> None:
        """Afterglow: send everything and wait for every reply; raises the first error pending."""
        self._fn = "FLUSH"
        self._sync()

    # ------------------------------------------------------------------ control
    def open_gks(self, error_file=None, buffer_size=None) -> None:
        self._check(F.OPEN_GKS)
        self._reset_state_list()
        self._errors.clear()
        self._segments.clear()
        self._state = GKOP

    def close_gks(self) -> None:
        self._check(F.CLOSE_GKS)
        self._state = GKCL

    def emergency_close_gks(self) -> None:
        """Close everything that is open, ignoring errors."""
        for ws in list(self._ws.values()):
            try:
                if self._open_segment is not None:
                    ws.send(P.encode_command(F.CLOSE_SEGMENT), F.CLOSE_SEGMENT)
                ws.send(P.encode_command(F.EMERGENCY_CLOSE_GKS), F.EMERGENCY_CLOSE_GKS)
                ws.flush()
            except GKSError:
                pass
            ws.close()
        self._ws.clear()
        self._open_segment = None
        self._errors.clear()
        self._state = GKCL

    def open_workstation(self, ws_id: int, connection: str, ws_type: int = WS_TYPE_AFTERGLOW, *,
                         timeout_s: float = 5.0, window: int = 64, idle=None,
                         batch_delay_s: float = 0.005, max_payload: int = P.MAX_PAYLOAD,
                         token: str | None = None, keepalive_s: float = 30.0) -> None:
        """Open a workstation on ``connection`` (a pyserial URL: ``socket://127.0.0.1:PORT``,
        ``emu://NAME``, or a device path such as ``/dev/pts/N``).

        ``ws_type`` is 1 (any Afterglow workstation) or a device's own type (``WS_TYPES``,
        from the device registry); the workstation refuses another device's type (22).
        ``timeout_s`` bounds every wait on this workstation (connecting, a reply);
        ``max_payload`` caps the frames' payload (short frames survive a noisy line);
        ``idle()`` (optional) is called while waiting, instead of sleeping (a test that
        steps an in-process emulator in the same thread passes its ``step``); ``token`` is the
        shared secret of a workstation served with ``--token`` (default ``$AFTERGLOW_TOKEN``);
        a quiet session sends a keep-alive every ``keepalive_s`` seconds."""
        fn = F.OPEN_WORKSTATION.title
        self._check(F.OPEN_WORKSTATION, ws_id, 0, ws_type)
        if len(self._ws) >= MAX_OPEN_WORKSTATIONS:
            raise GKSError(42, fn, f"{len(self._ws)} workstations are open (at most {MAX_OPEN_WORKSTATIONS}): "
                                   "close one first")
        if (not isinstance(connection, str) or not connection) and ws_type != WISS:
            raise GKSError(21, fn, f"connection identifier {connection!r}: give a pyserial URL or device path")
        if isinstance(ws_type, bool) or not isinstance(ws_type, (int, np.integer)) or not 0 < ws_type < 32768:
            raise GKSError(22, fn, f"workstation type {ws_type!r}: give 1 (any Afterglow workstation), "
                                   f"a device's type (gks.WS_TYPES), gks.WISS, gks.MO or gks.MI")
        if ws_type in (MO, MI):                             # ISO 7942 4.9: a metafile, a workstation
            ws = open_metafile_workstation(int(ws_id), connection, int(ws_type))
            if ws_type == MO:
                for fid, args in self._attrs.items():       # the attributes set so far
                    ws.send(P.encode_command(fid, *args), fid)
            self._ws[int(ws_id)] = ws
            if self._state == GKOP:
                self._state = WSOP
            return
        if ws_type == WISS:                                 # ISO 7942 4.7.6: the WISS, a workstation
            if self._wiss is not None:
                raise GKSError(28, fn, f"the WISS is open as workstation {self._wiss.ws_id}: GKS has one")
            self._wiss = self._ws[int(ws_id)] = WissWorkstation(int(ws_id))
            if self._state == GKOP:
                self._state = WSOP
            return
        ws = _Workstation(self, int(ws_id), connection, int(ws_type), timeout_s, window, idle, batch_delay_s,
                          max_payload, token=token, keepalive_s=keepalive_s)
        try:
            ws.connect()
            reply = ws.call(F.OPEN_WORKSTATION, int(ws_id), 0, int(ws_type))
            if reply.status:
                raise GKSError(reply.status, fn, reply.detail)
            for fid, args in self._attrs.items():           # the attributes set so far
                ws.send(P.encode_command(fid, *args), fid)
        except GKSError:
            ws.close()
            raise
        self._ws[int(ws_id)] = ws
        if self._state == GKOP:
            self._state = WSOP

    def close_workstation(self, ws_id: int) -> None:
        self._check(F.CLOSE_WORKSTATION, ws_id)
        ws = self._ws[int(ws_id)]
        try:
            ws.send(P.encode_command(F.CLOSE_WORKSTATION, ws.ws_id), F.CLOSE_WORKSTATION)
            ws.flush()
        finally:
            ws.close()
            del self._ws[ws.ws_id]
            if ws is self._wiss:
                self._wiss = None
            for name in list(self._segments):
                self._segments[name].discard(ws.ws_id)
                self._forget_segment(name)
            if not self._ws:
                self._state = GKOP
        self._raise_pending()

    def activate_workstation(self, ws_id: int) -> None:
        self._check(F.ACTIVATE_WORKSTATION, ws_id)
        ws = self._ws[int(ws_id)]
        if sum(w.active for w in self._ws.values()) >= MAX_ACTIVE_WORKSTATIONS:
            raise GKSError(43, F.ACTIVATE_WORKSTATION.title, f"{MAX_ACTIVE_WORKSTATIONS} workstations are active: "
                                                             "deactivate one first")
        ws.send(P.encode_command(F.ACTIVATE_WORKSTATION, ws.ws_id), F.ACTIVATE_WORKSTATION)
        ws.active = True
        self._state = WSAC

    def deactivate_workstation(self, ws_id: int) -> None:
        self._check(F.DEACTIVATE_WORKSTATION, ws_id)
        ws = self._ws[int(ws_id)]
        ws.send(P.encode_command(F.DEACTIVATE_WORKSTATION, ws.ws_id), F.DEACTIVATE_WORKSTATION)
        ws.active = False
        if not any(w.active for w in self._ws.values()):
            self._state = WSOP
        self._sync([ws])

    def clear_workstation(self, ws_id: int, control_flag: int = ALWAYS) -> None:
        self._check(F.CLEAR_WORKSTATION, ws_id, int(bool(control_flag)))
        ws = self._ws[int(ws_id)]
        ws.send(P.encode_command(F.CLEAR_WORKSTATION, ws.ws_id, int(bool(control_flag))), F.CLEAR_WORKSTATION)
        for name in list(self._segments):                   # its segments are deleted from it
            self._segments[name].discard(ws.ws_id)
            self._forget_segment(name)

    def redraw_all_segments_on_workstation(self, ws_id: int) -> None:
        self._check(F.REDRAW_ALL_SEGMENTS_ON_WORKSTATION, ws_id)
        ws = self._ws[int(ws_id)]
        ws.send(P.encode_command(F.REDRAW_ALL_SEGMENTS_ON_WORKSTATION, ws.ws_id), F.REDRAW_ALL_SEGMENTS_ON_WORKSTATION)
        if getattr(ws, "new_frame", False):        # a representation changed (emulator.gks.description)
            self._regenerate(ws)
        self._sync([ws])

    def update_workstation(self, ws_id: int, regeneration_flag: int = PERFORM) -> None:
        """Send everything pending and wait for it to be on the display file (a synchronising call).
        With PERFORM, a workstation that owes a new frame (a bundle representation or the workstation
        transformation changed since its segments were stored) regenerates them first."""
        flag = int(bool(regeneration_flag))
        self._check(F.UPDATE_WORKSTATION, ws_id, flag)
        ws = self._ws[int(ws_id)]
        if flag and getattr(ws, "new_frame", False):
            self._regenerate(ws)
        ws.send(P.encode_command(F.UPDATE_WORKSTATION, ws.ws_id, flag), F.UPDATE_WORKSTATION)
        self._sync([ws])

    def set_deferral_state(self, ws_id: int, deferral_mode: int = BNIL, regeneration_mode: int = 0) -> None:
        fn = F.SET_DEFERRAL_STATE.title
        self._check(F.SET_DEFERRAL_STATE, ws_id, 0, int(bool(regeneration_mode)))
        ws = self._ws[int(ws_id)]
        if deferral_mode not in (ASAP, BNIG, BNIL, ASTI):
            raise GKSError(2000, fn, f"deferral mode {deferral_mode!r}: give ASAP 0, BNIG 1, BNIL 2 or ASTI 3")
        ws.deferral = int(deferral_mode)
        ws.send(P.encode_command(F.SET_DEFERRAL_STATE, ws.ws_id, int(deferral_mode), int(bool(regeneration_mode))),
                F.SET_DEFERRAL_STATE)
        if ws.deferral == ASAP:
            ws.send_batch()

    def message(self, ws_id: int, text: str) -> None:
        self._check(F.MESSAGE, ws_id, str(text))
        ws = self._ws[int(ws_id)]
        ws.send(self._encode(F.MESSAGE.title, F.MESSAGE, ws.ws_id, str(text)), F.MESSAGE)

    # ------------------------------------------------------------------ transformations
    def set_window(self, transformation: int, xmin: float, xmax: float, ymin: float, ymax: float) -> None:
        self._check(F.SET_WINDOW, transformation, xmin, xmax, ymin, ymax)
        self._ntran[transformation].window = (float(xmin), float(xmax), float(ymin), float(ymax))
        self._ntran_cache.pop(int(transformation), None)

    def set_viewport(self, transformation: int, xmin: float, xmax: float, ymin: float, ymax: float) -> None:
        self._check(F.SET_VIEWPORT, transformation, xmin, xmax, ymin, ymax)
        self._ntran[transformation].viewport = (float(xmin), float(xmax), float(ymin), float(ymax))
        self._ntran_cache.pop(int(transformation), None)

    def set_viewport_input_priority(self, transformation: int, reference: int, priority: int) -> None:
        """Kept by the host (this kernel's locator input uses none): checked, not sent."""
        self._check(F.SET_VIEWPORT_INPUT_PRIORITY, transformation, reference, priority)

    def select_normalization_transformation(self, transformation: int) -> None:
        self._check(F.SELECT_NORMALIZATION_TRANSFORMATION, transformation)
        self._current = int(transformation)

    def set_clipping_indicator(self, clipping: int) -> None:
        self._check(F.SET_CLIPPING_INDICATOR, clipping)
        self._clip = CLIP if clipping else NOCLIP

    def set_workstation_window(self, ws_id: int, xmin, xmax, ymin, ymax) -> None:
        self._check(F.SET_WORKSTATION_WINDOW, ws_id, xmin, xmax, ymin, ymax)
        ws = self._ws[int(ws_id)]
        ws.ws_window = (float(xmin), float(xmax), float(ymin), float(ymax))
        ws.send(P.encode_command(F.SET_WORKSTATION_WINDOW, ws.ws_id, *ws.ws_window), F.SET_WORKSTATION_WINDOW)
        self._owe_new_frame(ws)

    def set_workstation_viewport(self, ws_id: int, xmin, xmax, ymin, ymax) -> None:
        """Viewport in tube units (0..1023, the display space INQUIRE DISPLAY SPACE SIZE reports)."""
        self._check(F.SET_WORKSTATION_VIEWPORT, ws_id, xmin, xmax, ymin, ymax)
        ws = self._ws[int(ws_id)]
        ws.send(self._encode(F.SET_WORKSTATION_VIEWPORT.title, F.SET_WORKSTATION_VIEWPORT, ws.ws_id,
                             float(xmin), float(xmax), float(ymin), float(ymax)), F.SET_WORKSTATION_VIEWPORT)
        self._owe_new_frame(ws)

    def _owe_new_frame(self, ws) -> None:
        """The stored segments were drawn with an older workstation state: regenerate at the next update."""
        if not (ws.is_wiss or ws.is_metafile) and any(ws.ws_id in on for on in self._segments.values()):
            ws.new_frame = True

    def _to_ndc(self, points) -> np.ndarray:
        p = points if isinstance(points, np.ndarray) and points.dtype == np.float64 else None
        if p is None:
            try:
                p = np.asarray(points, dtype=np.float64)
            except (TypeError, ValueError):
                raise GKSError(100, self._fn, "points must be numbers") from None
        if p.ndim != 2 or p.shape[1] != 2:
            if p.size == 0:
                return np.zeros((0, 2))
            raise GKSError(100, self._fn, f"points must be an N x 2 array (or two sequences x, y), "
                                          f"got shape {p.shape}")
        scale, offset = self._wc_to_ndc()
        q = p * scale + offset
        finite = (all(map(math.isfinite, q.ravel().tolist())) if q.size <= 2 * SMALL_POINTS
                  else np.isfinite(q).all())
        if not finite:
            raise GKSError(903, self._fn, "coordinates must be finite numbers (no NaN or infinity)")
        return q

    def _wc_to_ndc(self):
        """(scale, offset) arrays of the current normalisation transformation (cached)."""
        key = self._current
        cached = self._ntran_cache.get(key)
        if cached is None:
            t = self._ntran[key]
            wx0, wx1, wy0, wy1 = t.window
            vx0, vx1, vy0, vy1 = t.viewport
            scale = np.array([(vx1 - vx0) / (wx1 - wx0), (vy1 - vy0) / (wy1 - wy0)])
            offset = np.array([vx0, vy0]) - np.array([wx0, wy0]) * scale
            cached = self._ntran_cache[key] = (scale, offset)
        return cached

    def _clip_ndc(self) -> tuple:
        """The clipping rectangle GKS stores with a primitive now (NDC): the viewport, or the unit square."""
        return self._ntran[self._current].viewport if self._clip else (0.0, 1.0, 0.0, 1.0)

    def _record(self, fid: int, payload: bytes, points: np.ndarray) -> None:
        """A primitive of the open segment, unclipped, into its record (emulator.gks.wiss)."""
        rec = self._records.get(self._open_segment)
        if rec is not None:
            rec.add_primitive(fid, payload, self._clip_ndc(), points)

    def _clip_rect(self, ws: _Workstation):
        if ws.is_wiss:
            return NO_CLIP
        r = self._ntran[self._current].viewport if self._clip else (0.0, 1.0, 0.0, 1.0)
        w = ws.ws_window
        if w == (0.0, 1.0, 0.0, 1.0):
            return r
        return (max(r[0], w[0]), min(r[1], w[1]), max(r[2], w[2]), min(r[3], w[3]))

    def _points(self, x, y=None):
        if y is None:
            return x
        try:
            xs = np.asarray(x, dtype=np.float64).reshape(-1)
            ys = np.asarray(y, dtype=np.float64).reshape(-1)
        except (TypeError, ValueError):
            raise GKSError(100, self._fn, "x and y must be sequences of numbers") from None
        if xs.size != ys.size:
            raise GKSError(100, self._fn, f"x has {xs.size} values and y has {ys.size}: give as many x as y "
                                          "(or one N x 2 array)")
        return np.column_stack((xs, ys))

    # ------------------------------------------------------------------ output primitives
    def _output(self, fid: int, *args):
        """Check an output primitive (state 5 and the table's rules); the active workstations."""
        self._check(fid, *args)
        for ws in self._ws.values():
            ws.maybe_send()
        return [ws for ws in self._ws.values() if ws.active]

    def _primitive_points(self, fid: int, x, y):
        self._fn = P.FUNCTIONS[fid].title
        if self._state < WSAC:                      # the state error before any complaint about points
            self._check(fid, ())
        return self._to_ndc(self._points(x, y))

    def polyline(self, x, y=None) -> None:
        """POLYLINE through points in world coordinates: an (N, 2) array, or x and y sequences."""
        p = self._primitive_points(_POLYLINE, x, y)
        wss = self._output(_POLYLINE, p)
        encode = P.encode_points_command
        if self._open_segment is not None:
            step = POINTS_PER_COMMAND - 1
            for i in range(0, len(p) - 1, step):
                self._record(_POLYLINE, encode(_POLYLINE, p[i:i + step + 1]), p[i:i + step + 1])
        for ws in wss:
            for run in clip_polyline(p, self._clip_rect(ws)):
                step = POINTS_PER_COMMAND - 1               # pieces share their end points
                for i in range(0, len(run) - 1, step):
                    ws.send(encode(_POLYLINE, run[i:i + step + 1]), _POLYLINE)

    def generalized_drawing_primitive(self, x, y, gdp_id: int, data=()) -> None:
        """GENERALIZED DRAWING PRIMITIVE (ISO 7942 5.3) through the defining points (world
        coordinates, x and y sequences or an (N, 2) array) with its ``data`` (reals).

        The identifiers are ``firmware.protocol.gdp.GDP_NAMES`` (``inquire_list_of_available_gdps``):
        circles, arcs and cubic Beziers go to the workstation, which draws them with its display
        processor's ARC and BEZIER instructions; the other curves and fractals (and a hardware
        curve that the clipping rectangle cuts) are evaluated here (``emulator.curves``, chords
        within half a screen unit) and sent as polylines, clipped as polylines are.  An unknown
        identifier is error 104, with the list in its message."""
        fn = F.GENERALIZED_DRAWING_PRIMITIVE.title
        self._fn = fn
        if isinstance(gdp_id, bool) or not isinstance(gdp_id, (int, np.integer)) or int(gdp_id) not in GDP_NAMES:
            raise GKSError(104, fn, unknown_gdp(gdp_id))
        gdp_id = int(gdp_id)
        try:
            values = [float(v) for v in np.asarray(data, dtype=np.float64).reshape(-1)]
        except (TypeError, ValueError):
            raise GKSError(903, fn, "GDP data are real numbers") from None
        if not all(math.isfinite(v) for v in values):
            raise GKSError(903, fn, "GDP data must be finite")
        p = self._primitive_points(_GDP, x, y)
        wss = self._output(_GDP, int(gdp_id), p, pack_data(values))
        if on_curve_hardware(gdp_id, len(p)) and len(p) >= 2:
            bounds = hardware_bounds(gdp_id, p, values)
            for ws in wss:
                if gdp_inside(bounds, self._clip_rect(ws)):
                    ws.send(P.encode_command(_GDP, gdp_id, p, pack_data(values)), _GDP)
                else:
                    self._send_curves(ws, self._gdp_polylines(fn, gdp_id, p, values))
            if self._open_segment is not None:
                self._record(_GDP, P.encode_command(_GDP, gdp_id, p, pack_data(values)), p)
            return
        lines = self._gdp_polylines(fn, gdp_id, p, values)
        if self._open_segment is not None:
            for line in lines:
                self._record(_POLYLINE, P.encode_points_command(_POLYLINE, line), line)
        for ws in wss:
            self._send_curves(ws, lines)

    def _gdp_polylines(self, fn: str, gdp_id: int, p: np.ndarray, values) -> list[np.ndarray]:
        from emulator.curves import GDPError, gdp_points

        try:
            return gdp_points(gdp_id, p, values, tolerance=0.5 / 1023)   # half a unit, in NDC
        except GDPError as exc:
            raise GKSError(exc.number, fn, exc.detail) from None

    def _send_curves(self, ws: _Workstation, lines) -> None:
        step = POINTS_PER_COMMAND - 1
        for line in lines:
            for run in clip_polyline(np.asarray(line, dtype=np.float64), self._clip_rect(ws)):
                for i in range(0, len(run) - 1, step):
                    ws.send(P.encode_points_command(_POLYLINE, run[i:i + step + 1]), _POLYLINE)

    def inquire_list_of_available_gdps(self, ws_type: int = WS_TYPE_AFTERGLOW) -> tuple[int, ...]:
        """INQUIRE LIST OF AVAILABLE GENERALIZED DRAWING PRIMITIVES: every Afterglow workstation
        draws the same GDPs (the workstation description table of ``firmware.protocol.gdp``)."""
        return tuple(GDP_NAMES)

    def polymarker(self, x, y=None) -> None:
        p = self._primitive_points(_POLYMARKER, x, y)
        wss = self._output(_POLYMARKER, p)
        if self._open_segment is not None:
            for i in range(0, len(p), POINTS_PER_COMMAND):
                q = p[i:i + POINTS_PER_COMMAND]
                self._record(_POLYMARKER, P.encode_points_command(_POLYMARKER, q), q)
        for ws in wss:
            q = p[_rect_inside(p, self._clip_rect(ws))]
            for i in range(0, len(q), POINTS_PER_COMMAND):
                ws.send(P.encode_points_command(_POLYMARKER, q[i:i + POINTS_PER_COMMAND]), _POLYMARKER)

    def text(self, x: float, y: float, string: str) -> None:
        """TEXT at world point (x, y); clipped whole (STRING precision): drawn if its position is inside."""
        fn = F.TEXT.title
        self._fn = fn
        if self._state < WSAC:
            self._check(F.TEXT, 0.0, 0.0, "")
        if not isinstance(string, str):
            raise GKSError(101, fn, f"text must be a str, got {type(string).__name__}")
        (nx, ny), = self._to_ndc([[x, y]])
        wss = self._output(F.TEXT, float(nx), float(ny), string)
        payload = self._encode(fn, F.TEXT, float(nx), float(ny), string)
        if self._open_segment is not None:
            self._record(F.TEXT, payload, np.array([[nx, ny]]))
        for ws in wss:
            if _rect_inside(np.array([[nx, ny]]), self._clip_rect(ws))[0]:
                ws.send(payload, F.TEXT)

    def fill_area(self, x, y=None) -> None:
        p = self._primitive_points(_FILL_AREA, x, y)
        wss = self._output(_FILL_AREA, p)
        if self._open_segment is not None and len(p) <= POINTS_PER_COMMAND:
            self._record(_FILL_AREA, P.encode_points_command(_FILL_AREA, p), p)
        for ws in wss:
            q = clip_polygon(p, self._clip_rect(ws))
            if len(q) < 3:
                continue
            if len(q) > POINTS_PER_COMMAND:
                raise GKSError(100, F.FILL_AREA.title,
                               f"{len(q)} vertices; one fill area holds at most {POINTS_PER_COMMAND}")
            ws.send(P.encode_points_command(_FILL_AREA, q), _FILL_AREA)

    def cell_array(self, px, py, qx, qy, colour_indices) -> None:
        fn = F.CELL_ARRAY.title
        self._fn = fn
        if self._state < WSAC:
            self._check(F.CELL_ARRAY, 0.0, 0.0, 0.0, 0.0, np.zeros((1, 1)))
        (ax, ay), (bx, by) = self._to_ndc([[px, py], [qx, qy]])
        colours = np.asarray(colour_indices)
        wss = self._output(F.CELL_ARRAY, float(ax), float(ay), float(bx), float(by), colours)
        payload = self._encode(fn, F.CELL_ARRAY, float(ax), float(ay), float(bx), float(by), colours)
        if self._open_segment is not None:
            self._record(F.CELL_ARRAY, payload, np.array([[ax, ay], [bx, by]]))
        for ws in wss:
            ws.send(payload, F.CELL_ARRAY)

    # ------------------------------------------------------------------ attributes
    def _int(self, fn, value, what="value"):
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
            raise GKSError(903, fn, f"{what} must be an integer, got {value!r}: pass a whole number")
        return int(value)

    def _num(self, fn, value, what="value"):
        if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)) \
                or not math.isfinite(value):
            raise GKSError(903, fn, f"{what} must be a finite number, got {value!r}: pass an int or float")
        return float(value)

    def _attribute(self, fid: int, *args) -> None:
        """An attribute the workstations keep: checked by the table, sent, replayed at OPEN WORKSTATION."""
        self._check(fid, *args)
        self._send_attr(fid, *args)

    def _colour_index(self, fid: int, index) -> None:
        self._attribute(fid, self._int(P.FUNCTIONS[fid].title, index, "colour index"))

    def set_linetype(self, linetype: int) -> None:
        fn = F.SET_LINETYPE.title
        linetype = self._int(fn, linetype, "linetype")
        self._check(F.SET_LINETYPE, linetype)
        if not -32768 <= linetype <= 32767:
            raise GKSError(LINETYPE_NOT_SUPPORTED, fn, f"linetype {linetype}")
        self._send_attr(F.SET_LINETYPE, linetype)

    def set_linewidth_scale_factor(self, scale: float) -> None:
        self._attribute(F.SET_LINEWIDTH_SCALE_FACTOR, self._num(F.SET_LINEWIDTH_SCALE_FACTOR.title, scale, "scale"))

    def set_polyline_colour_index(self, index: int) -> None:
        self._colour_index(F.SET_POLYLINE_COLOUR_INDEX, index)

    def set_marker_type(self, marker_type: int) -> None:
        fn = F.SET_MARKER_TYPE.title
        marker_type = self._int(fn, marker_type, "marker type")
        self._check(F.SET_MARKER_TYPE, marker_type)
        if not -32768 <= marker_type <= 32767:
            raise GKSError(70, fn, f"marker type {marker_type}")
        self._send_attr(F.SET_MARKER_TYPE, marker_type)

    def set_marker_size_scale_factor(self, scale: float) -> None:
        self._attribute(F.SET_MARKER_SIZE_SCALE_FACTOR,
                        self._num(F.SET_MARKER_SIZE_SCALE_FACTOR.title, scale, "scale"))

    def set_polymarker_colour_index(self, index: int) -> None:
        self._colour_index(F.SET_POLYMARKER_COLOUR_INDEX, index)

    def set_char_height(self, height: float) -> None:
        """Character height in world coordinates (sent in NDC: the y scale of the current transformation)."""
        height = self._num(F.SET_CHARACTER_HEIGHT.title, height, "height")
        self._check(F.SET_CHARACTER_HEIGHT, height)                 # 78 on the height as given
        t = self._ntran[self._current]
        ndc = height * (t.viewport[3] - t.viewport[2]) / (t.window[3] - t.window[2])
        self.char_height = height
        self._send_attr(F.SET_CHARACTER_HEIGHT, float(min(ndc, 1e30)))

    set_character_height = set_char_height

    def set_char_up_vector(self, up_x: float, up_y: float) -> None:
        fn = F.SET_CHARACTER_UP_VECTOR.title
        up_x, up_y = self._num(fn, up_x, "up_x"), self._num(fn, up_y, "up_y")
        self._attribute(F.SET_CHARACTER_UP_VECTOR, up_x, up_y)
        self.char_up = (up_x, up_y)

    set_character_up_vector = set_char_up_vector

    def set_text_alignment(self, horizontal: int, vertical: int) -> None:
        fn = F.SET_TEXT_ALIGNMENT.title
        h, v = self._int(fn, horizontal, "horizontal"), self._int(fn, vertical, "vertical")
        self._check(F.SET_TEXT_ALIGNMENT, h, v)
        if not (0 <= h <= 3 and 0 <= v <= 5):
            raise GKSError(2000, fn, f"alignment ({h}, {v}): give horizontal 0..3 (NORMAL, LEFT, CENTRE, RIGHT) "
                                     "and vertical 0..5 (NORMAL, TOP, CAP, HALF, BASE, BOTTOM)")
        self._send_attr(F.SET_TEXT_ALIGNMENT, h, v)

    def set_text_colour_index(self, index: int) -> None:
        self._colour_index(F.SET_TEXT_COLOUR_INDEX, index)

    def set_fill_area_interior_style(self, style: int) -> None:
        fn = F.SET_FILL_AREA_INTERIOR_STYLE.title
        style = self._int(fn, style, "style")
        self._check(F.SET_FILL_AREA_INTERIOR_STYLE, style)
        if not 0 <= style <= 3:
            raise GKSError(2000, fn, f"interior style {style}: give HOLLOW 0, SOLID 1, PATTERN 2 or HATCH 3")
        self._send_attr(F.SET_FILL_AREA_INTERIOR_STYLE, style)

    def set_fill_area_style_index(self, index: int) -> None:
        self._attribute(F.SET_FILL_AREA_STYLE_INDEX,
                        self._int(F.SET_FILL_AREA_STYLE_INDEX.title, index, "style index"))

    def set_fill_area_colour_index(self, index: int) -> None:
        self._colour_index(F.SET_FILL_AREA_COLOUR_INDEX, index)

    def set_pick_id(self, pick_id: int) -> None:
        self._attribute(F.SET_PICK_IDENTIFIER, self._int(F.SET_PICK_IDENTIFIER.title, pick_id, "pick identifier"))

    set_pick_identifier = set_pick_id

    def set_intensity(self, level: int) -> None:
        """Afterglow: the beam intensity 0..7 of the primitives that follow (SET_INTENSITY)."""
        fn = F.SET_INTENSITY.title
        level = self._int(fn, level, "level")
        self._check(F.SET_INTENSITY, level)
        if not 0 <= level <= 7:
            raise GKSError(902, fn, f"level {level}: give an intensity 0 (dimmest) .. 7 (brightest)")
        self._send_attr(F.SET_INTENSITY, level)

    def set_colour_representation(self, ws_id: int, index: int, red: float, green: float, blue: float,
                                  model: str = "RGB") -> None:
        """Colour ``index`` of the workstation's colour table.

        The three components are in the colour model ``model`` (GKS's colour model
        attribute): ``"RGB"`` (red, green, blue), ``"HSV"`` (hue in degrees 0..360,
        saturation and value 0..1) or ``"CMY"`` (cyan, magenta, yellow 0..1).  The host
        converts HSV and CMY to RGB with the course notes' conversions
        (``firmware.colour``) before the call goes on the wire; the workstation keeps
        RGB (INQUIRE COLOUR REPRESENTATION answers RGB).  Components outside their
        range are GKS error 96 (a hue is taken modulo 360 degrees)."""
        fn = F.SET_COLOUR_REPRESENTATION.title
        index = self._int(fn, index, "colour index")
        c = [self._num(fn, v, "colour") for v in (red, green, blue)]
        if model not in COLOUR_MODELS:
            raise GKSError(2000, fn, f"colour model {model!r}: give one of {', '.join(COLOUR_MODELS)}")
        if model != "RGB":
            try:
                c = [float(v) for v in convert(c, model, "RGB")]
            except GKSError as e:
                raise GKSError(96, fn, f"{model} colour {tuple(c)}: {e.detail}") from None
        self._check(F.SET_COLOUR_REPRESENTATION, ws_id, index, *c)
        ws = self._ws[int(ws_id)]
        ws.send(self._encode(fn, F.SET_COLOUR_REPRESENTATION, ws.ws_id, index, *c), F.SET_COLOUR_REPRESENTATION)


__all__ = ["GKCL", "GKOP", "WSOP", "WSAC", "SGOP", "MAX_SEGMENT_NAME", "MAX_COLOUR_INDEX", "WS_TYPES"]
