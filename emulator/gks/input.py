"""Level 2b input on the host: LOCATOR, STROKE, VALUATOR, CHOICE, STRING (and the PICK of
``inquiry.py``) in REQUEST, SAMPLE and EVENT modes; GKS's input queue (ISO 7942 4.8.4).

The workstation keeps each logical device (``firmware.interpreter.input``) and sends every
EVENT-mode trigger as an EVENT frame; the queue, the current event report, AWAIT EVENT,
FLUSH DEVICE EVENTS and GET are the GKS kernel's, here.  Positions travel in NDC; a locator or
stroke is reported in world coordinates of the highest-priority normalisation transformation
whose viewport holds it (ISO 7942 4.8.2, SET VIEWPORT INPUT PRIORITY).  ``inject_*`` put input on
a workstation's devices at a simulated time (Afterglow's INJECT INPUT), for tests and remote users.
"""
from __future__ import annotations

import time
from collections import deque

import numpy as np

from emulator.gks.kernel import ECHO, REQUEST, F
from firmware import protocol as P
from firmware.gks_errors import GKSError
from firmware.protocol.rules import MAX_NTRAN

LOCATOR, STROKE, VALUATOR, CHOICE, PICK, STRING = 1, 2, 3, 4, 5, 6
NOCHOICE = P.STATUS_NOPICK
MAX_QUEUE = 1024                      # GKS's input queue (overflow: 147)
_CLASSES = {LOCATOR: "locator", STROKE: "stroke", VALUATOR: "valuator", CHOICE: "choice", PICK: "pick",
            STRING: "string"}


class Input:
    """Input devices and the event queue (a mixin of ``GKS``)."""

    def _input_state(self):
        if not hasattr(self, "_queue"):
            self._queue: deque = deque()
            self._report = None                       # the current event report (ws, class, device, values)
            self._overflow = None
            self._priority = list(range(MAX_NTRAN + 1))   # viewport input priority, highest first (4.8.2)
        return self._queue

    # -------------------------------------------------------------- events from the line
    def _queue_event(self, ws_id: int, event) -> None:
        q = self._input_state()
        device = int(event.values[1])
        if len(q) >= MAX_QUEUE:
            if self._overflow is None:
                self._overflow = (ws_id, event.input_class, device)
                self._errors.append(GKSError(147, "AWAIT EVENT", f"{MAX_QUEUE} event reports wait: call "
                                                                 "AWAIT EVENT or FLUSH DEVICE EVENTS sooner"))
            return
        q.append((ws_id, int(event.input_class), device, tuple(event.values[2:])))

    # -------------------------------------------------------------- coordinates
    def _ndc_to_wc(self, points: np.ndarray) -> tuple[int, np.ndarray]:
        """(transformation, points in WC): the highest-priority viewport holding every point."""
        self._input_state()
        pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
        for n in self._priority:
            vx0, vx1, vy0, vy1 = self._ntran[n].viewport
            if pts.size == 0 or ((pts[:, 0] >= vx0) & (pts[:, 0] <= vx1) & (pts[:, 1] >= vy0)
                                 & (pts[:, 1] <= vy1)).all():
                return n, self._ndc_to_wc_of(n, pts)
        return 0, pts

    def _ndc_to_wc_of(self, n: int, points) -> np.ndarray:
        t = self._ntran[n]
        wx0, wx1, wy0, wy1 = t.window
        vx0, vx1, vy0, vy1 = t.viewport
        p = np.asarray(points, dtype=np.float64).reshape(-1, 2)
        sx, sy = (wx1 - wx0) / (vx1 - vx0), (wy1 - wy0) / (vy1 - vy0)
        return np.column_stack([wx0 + (p[:, 0] - vx0) * sx, wy0 + (p[:, 1] - vy0) * sy])

    def _wc_to_ndc_of(self, n: int, points) -> np.ndarray:
        t = self._ntran[n]
        wx0, wx1, wy0, wy1 = t.window
        vx0, vx1, vy0, vy1 = t.viewport
        p = np.asarray(points, dtype=np.float64).reshape(-1, 2)
        return np.column_stack([vx0 + (p[:, 0] - wx0) * (vx1 - vx0) / (wx1 - wx0),
                                vy0 + (p[:, 1] - wy0) * (vy1 - vy0) / (wy1 - wy0)])

    def _measure(self, cls: int, values: tuple):
        """A measure from the wire (NDC) as GKS returns it (WC)."""
        if cls == LOCATOR:
            n, p = self._ndc_to_wc([[values[1], values[2]]])
            return n, (float(p[0, 0]), float(p[0, 1]))
        if cls == STROKE:
            n, p = self._ndc_to_wc(values[1])
            return n, p
        if cls == VALUATOR:
            return float(values[0])
        if cls in (CHOICE, PICK):
            return tuple(int(v) for v in values)
        return str(values[0])

    # -------------------------------------------------------------- initialise, mode
    def initialise_locator(self, ws_id: int, device: int = 1, position=(0.5, 0.5), transformation=None,
                           echo_type: int = 1) -> None:
        """The locator's initial position (world coordinates of ``transformation``, default the current one)."""
        n = self._current if transformation is None else self._int("INITIALISE LOCATOR", transformation)
        (x, y), = self._wc_to_ndc_of(n, [position])
        self._input_call(self._input(F.INITIALISE_LOCATOR, ws_id, device, n, x, y, echo_type),
                         F.INITIALISE_LOCATOR, int(ws_id), int(device), n, float(x), float(y), int(echo_type))

    def initialise_stroke(self, ws_id: int, device: int = 1, points=(), transformation=None,
                          echo_type: int = 1) -> None:
        n = self._current if transformation is None else self._int("INITIALISE STROKE", transformation)
        p = self._wc_to_ndc_of(n, points) if len(points) else np.zeros((0, 2))
        self._input_call(self._input(F.INITIALISE_STROKE, ws_id, device, n, p, echo_type),
                         F.INITIALISE_STROKE, int(ws_id), int(device), n, p, int(echo_type))

    def initialise_valuator(self, ws_id: int, device: int = 1, value: float = 0.5, low: float = 0.0,
                            high: float = 1.0, echo_type: int = 1) -> None:
        fn = F.INITIALISE_VALUATOR.title
        value, low, high = (self._num(fn, v) for v in (value, low, high))
        self._input_call(self._input(F.INITIALISE_VALUATOR, ws_id, device, value, echo_type, low, high),
                         F.INITIALISE_VALUATOR, int(ws_id), int(device), value, int(echo_type), low, high)

    def initialise_choice(self, ws_id: int, device: int = 1, status: int = NOCHOICE, choice: int = 0,
                          echo_type: int = 1) -> None:
        self._input_call(self._input(F.INITIALISE_CHOICE, ws_id, device, status, choice, echo_type),
                         F.INITIALISE_CHOICE, int(ws_id), int(device), int(status), int(choice), int(echo_type))

    def initialise_string(self, ws_id: int, device: int = 1, text: str = "", echo_type: int = 1) -> None:
        if not isinstance(text, str):
            raise GKSError(101, F.INITIALISE_STRING.title, f"text must be a str, got {type(text).__name__}")
        self._input_call(self._input(F.INITIALISE_STRING, ws_id, device, text, echo_type),
                         F.INITIALISE_STRING, int(ws_id), int(device), text, int(echo_type))

    def _set_mode(self, fid: int, ws_id, device, mode, echo) -> None:
        fn = P.FUNCTIONS[fid].title
        mode, echo = self._int(fn, mode, "mode"), self._int(fn, echo, "echo switch")
        ws = self._input(fid, ws_id, device, mode, echo)
        self._input_call(ws, fid, ws.ws_id, int(device), mode, echo)
        self._input_state()

    def set_locator_mode(self, ws_id: int, device: int = 1, mode: int = REQUEST, echo: int = ECHO) -> None:
        self._set_mode(F.SET_LOCATOR_MODE, ws_id, device, mode, echo)

    def set_stroke_mode(self, ws_id: int, device: int = 1, mode: int = REQUEST, echo: int = ECHO) -> None:
        self._set_mode(F.SET_STROKE_MODE, ws_id, device, mode, echo)

    def set_valuator_mode(self, ws_id: int, device: int = 1, mode: int = REQUEST, echo: int = ECHO) -> None:
        self._set_mode(F.SET_VALUATOR_MODE, ws_id, device, mode, echo)

    def set_choice_mode(self, ws_id: int, device: int = 1, mode: int = REQUEST, echo: int = ECHO) -> None:
        self._set_mode(F.SET_CHOICE_MODE, ws_id, device, mode, echo)

    def set_string_mode(self, ws_id: int, device: int = 1, mode: int = REQUEST, echo: int = ECHO) -> None:
        self._set_mode(F.SET_STRING_MODE, ws_id, device, mode, echo)

    # -------------------------------------------------------------- request, sample
    def _request(self, fid: int, cls: int, ws_id, device) -> tuple:
        ws = self._input(fid, ws_id, device)
        values = self._input_call(ws, fid, ws.ws_id, int(device), extra_wait_s=P.REQUEST_TIMEOUT_NS / 1e9)
        status = int(values[0])
        if cls == CHOICE:
            return status, int(values[1])
        if status != P.STATUS_OK:
            return (status, None) if cls not in (LOCATOR, STROKE) else (status, 0, None)
        m = self._measure(cls, values[1:])
        return (status, *m) if cls in (LOCATOR, STROKE) else (status, m)

    def request_locator(self, ws_id: int, device: int = 1):
        """Wait for the locator's trigger: (OK, transformation, (x, y) WC), or (NONE, 0, None)."""
        return self._request(F.REQUEST_LOCATOR, LOCATOR, ws_id, device)

    def request_stroke(self, ws_id: int, device: int = 1):
        """(OK, transformation, points N x 2 WC) at the stroke's trigger, or (NONE, 0, None)."""
        return self._request(F.REQUEST_STROKE, STROKE, ws_id, device)

    def request_valuator(self, ws_id: int, device: int = 1):
        return self._request(F.REQUEST_VALUATOR, VALUATOR, ws_id, device)

    def request_choice(self, ws_id: int, device: int = 1):
        """(OK, choice) at a key press; (NOCHOICE, 0) for a key with no choice; (NONE, None)."""
        return self._request(F.REQUEST_CHOICE, CHOICE, ws_id, device)

    def request_string(self, ws_id: int, device: int = 1):
        return self._request(F.REQUEST_STRING, STRING, ws_id, device)

    def _sample(self, fid: int, cls: int, ws_id, device):
        ws = self._input(fid, ws_id, device)
        values = self._input_call(ws, fid, ws.ws_id, int(device))
        if cls == CHOICE:
            return int(values[0]), int(values[1])
        if cls == STRING:
            return str(values[1])
        return self._measure(cls, values)

    def sample_locator(self, ws_id: int, device: int = 1):
        """(transformation, (x, y) WC): the locator's measure now."""
        return self._sample(F.SAMPLE_LOCATOR, LOCATOR, ws_id, device)

    def sample_stroke(self, ws_id: int, device: int = 1):
        return self._sample(F.SAMPLE_STROKE, STROKE, ws_id, device)

    def sample_valuator(self, ws_id: int, device: int = 1) -> float:
        return self._sample(F.SAMPLE_VALUATOR, VALUATOR, ws_id, device)

    def sample_choice(self, ws_id: int, device: int = 1):
        return self._sample(F.SAMPLE_CHOICE, CHOICE, ws_id, device)

    def sample_string(self, ws_id: int, device: int = 1) -> str:
        return self._sample(F.SAMPLE_STRING, STRING, ws_id, device)

    # -------------------------------------------------------------- the input queue
    def await_event(self, timeout_s: float = 0.0) -> tuple[int, int, int]:
        """AWAIT EVENT (ISO 7942 5.9): (workstation, input class, device) of the oldest event report,
        which becomes the current event report; (0, 0, 0) (class NONE) when none comes within
        ``timeout_s`` seconds (of the host's clock)."""
        fn = F.AWAIT_EVENT.title
        timeout_s = self._num(fn, timeout_s, "timeout")
        self._check(F.AWAIT_EVENT, int(min(timeout_s * 1000, 2 ** 31 - 1)) if timeout_s >= 0 else -1)
        q = self._input_state()
        deadline = time.monotonic() + timeout_s
        lines = [ws for ws in self._ws.values() if not ws.is_wiss]
        while True:
            for ws in lines:
                ws.send_batch()
                ws.pump(0.0)
            if q or time.monotonic() >= deadline:
                break
            for ws in lines:
                if ws.idle is not None:
                    ws.idle()
                else:
                    ws.pump(min(0.005, max(0.0, deadline - time.monotonic())))
        self._raise_pending()
        if not q:
            self._report = None
            return (0, 0, 0)
        self._report = q.popleft()
        ws_id, cls, device, _ = self._report
        return ws_id, cls, device

    def flush_device_events(self, ws_id: int, input_class: int, device: int = 1) -> None:
        """FLUSH DEVICE EVENTS: the queue forgets every report of that device."""
        self._check(F.FLUSH_DEVICE_EVENTS, ws_id, input_class, device)
        q = self._input_state()
        keep = [e for e in q if (e[0], e[1], e[2]) != (int(ws_id), int(input_class), int(device))]
        q.clear()
        q.extend(keep)
        ws = self._ws[int(ws_id)]
        ws.send(P.encode_command(F.FLUSH_DEVICE_EVENTS, ws.ws_id, int(input_class), int(device)),
                F.FLUSH_DEVICE_EVENTS)

    def _get(self, fid: int, cls: int):
        self._check(fid)
        self._input_state()
        if self._report is None or self._report[1] != cls:
            have = "no event report" if self._report is None else f"a {_CLASSES[self._report[1]]} report"
            raise GKSError(150, P.FUNCTIONS[fid].title, f"the current event report is {have}: "
                                                        f"AWAIT EVENT until it names {_CLASSES[cls]}")
        values = self._report[3]
        if cls == CHOICE:
            return int(values[0]), int(values[1])
        if cls == PICK:
            return int(values[0]), int(values[1]), int(values[2])
        if cls == STRING:
            return str(values[0])
        return self._measure(cls, values)

    def get_locator(self):
        """(transformation, (x, y) WC) of the current event report."""
        return self._get(F.GET_LOCATOR, LOCATOR)

    def get_stroke(self):
        return self._get(F.GET_STROKE, STROKE)

    def get_valuator(self) -> float:
        return self._get(F.GET_VALUATOR, VALUATOR)

    def get_choice(self):
        return self._get(F.GET_CHOICE, CHOICE)

    def get_pick(self):
        return self._get(F.GET_PICK, PICK)

    def get_string(self) -> str:
        return self._get(F.GET_STRING, STRING)

    def inquire_input_queue_overflow(self):
        """(workstation, class, device) of the first report lost to a full queue; 148 if none was lost."""
        self._any_open("INQUIRE INPUT QUEUE OVERFLOW")
        self._input_state()
        if self._overflow is None:
            raise GKSError(148, "INQUIRE INPUT QUEUE OVERFLOW", "no event report has been lost")
        out, self._overflow = self._overflow, None
        return out

    def set_viewport_input_priority(self, transformation: int, reference: int, priority: int) -> None:
        """Put ``transformation`` just above (priority 0 HIGHER) or below (1 LOWER) ``reference`` in the
        order locator and stroke input choose a transformation by (ISO 7942 4.8.2)."""
        self._check(F.SET_VIEWPORT_INPUT_PRIORITY, transformation, reference, priority)
        self._input_state()
        t, r = int(transformation), int(reference)
        if t == r:
            return
        order = [n for n in self._priority if n != t]
        k = order.index(r)
        order.insert(k if int(priority) == 0 else k + 1, t)
        self._priority = order

    # -------------------------------------------------------------- injected input (Afterglow)
    def _inject(self, ws_id, cls: int, at_ns, trigger, x=0.0, y=0.0, value=0.0, choice=0, text="", device=1):
        if at_ns is None:
            at_s, ns = -1, 0
        else:
            at_s, ns = divmod(self._int("INJECT INPUT", at_ns, "at_ns"), 1_000_000_000)
        args = (int(ws_id) if isinstance(ws_id, (int, np.integer)) else ws_id, cls, int(device), at_s, ns,
                int(bool(trigger)), float(x), float(y), float(value), int(choice), str(text))
        self._check(F.INJECT_INPUT, *args)
        ws = self._ws[int(ws_id)]
        ws.send(self._encode("INJECT INPUT", F.INJECT_INPUT, *args), F.INJECT_INPUT)
        ws.send_batch()

    def _ndc_point(self, x, y, wc: bool):
        if not wc:
            return float(x), float(y)
        (nx, ny), = self._to_ndc([[x, y]])
        return float(nx), float(ny)

    def inject_locator(self, ws_id: int, x: float, y: float, at_ns: int | None = None, press: bool = True,
                       wc: bool = True, device: int = 1) -> None:
        """Move the locator to (x, y) (world coordinates of the current transformation, or NDC with
        ``wc=False``) at simulated time ``at_ns`` (None: now), pressing its button with ``press``."""
        nx, ny = self._ndc_point(x, y, wc)
        self._inject(ws_id, LOCATOR, at_ns, press, nx, ny, device=device)

    def inject_stroke_point(self, ws_id: int, x: float, y: float, at_ns: int | None = None, end: bool = False,
                            wc: bool = True, device: int = 1) -> None:
        """Add a point to the stroke; ``end`` is its trigger (the stroke so far is the measure)."""
        nx, ny = self._ndc_point(x, y, wc)
        self._inject(ws_id, STROKE, at_ns, end, nx, ny, device=device)

    def inject_valuator(self, ws_id: int, value: float, at_ns: int | None = None, device: int = 1) -> None:
        self._inject(ws_id, VALUATOR, at_ns, True, value=value, device=device)

    def inject_choice(self, ws_id: int, choice: int, at_ns: int | None = None, device: int = 1) -> None:
        """Press function key ``choice`` (1..32; another number is NOCHOICE)."""
        self._inject(ws_id, CHOICE, at_ns, True, choice=choice, device=device)

    def inject_string(self, ws_id: int, text: str, at_ns: int | None = None, enter: bool = True,
                      device: int = 1) -> None:
        """Type ``text`` (and Return with ``enter``)."""
        self._inject(ws_id, STRING, at_ns, enter, text=text, device=device)

    def place_pen(self, ws_id: int, x: float | None, y: float | None = None, at_ns: int | None = None,
                  press: bool = False, wc: bool = True) -> None:
        """Hold the light pen to the face at (x, y) at simulated time ``at_ns`` (``x=None`` lifts it);
        ``press`` presses its tip switch (an EVENT-mode pick reports its next detection)."""
        if x is None:
            self._inject(ws_id, PICK, at_ns, press, -1.0, -1.0)
        else:
            nx, ny = self._ndc_point(x, y, wc)
            self._inject(ws_id, PICK, at_ns, press, nx, ny)

    def inquire_number_of_available_logical_input_devices(self, ws_id: int) -> tuple:
        """(locator, stroke, valuator, choice, pick, string) devices of the workstation."""
        ws = self._inquiry_ws(F.INQUIRE_NUMBER_OF_AVAILABLE_LOGICAL_INPUT_DEVICES, ws_id)
        return tuple(int(v) for v in self._ask(ws, F.INQUIRE_NUMBER_OF_AVAILABLE_LOGICAL_INPUT_DEVICES, ws.ws_id))
