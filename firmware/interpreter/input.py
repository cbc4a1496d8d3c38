"""Logical input devices of level 2b (ISO 7942 4.8): LOCATOR, STROKE, VALUATOR, CHOICE, STRING.

Each workstation has device 1 of every class (PICK, the light pen, is ``pick.py``'s; only a
workstation with a pen has it).  A device has a *measure* and a *trigger* (ISO 7942 4.8.2):

* LOCATOR: a position (NDC; the host turns it into world coordinates); its trigger a button.
* STROKE: the points entered since the last trigger (at most ``MAX_STROKE_POINTS``); its trigger ends it.
* VALUATOR: a real in [low, high] (INITIALISE VALUATOR); its trigger sets it.
* CHOICE: a number 1..``CHOICES`` (a function key), or NOCHOICE; its trigger a key press.
* STRING: the characters typed since the last trigger (at most ``MAX_STRING``); its trigger Return.

Input reaches a device as *injected input* (INJECT INPUT, an Afterglow function carried over the
link like any other; the window and the Tektronix crosshair use the same entry,
``Interpreter.inject``): a value for one device at a given simulated time, with or without its
trigger.  Injected input waits in the device's time line and takes effect at exactly its time:
a SAMPLE at simulated time t sees every value injected for a time <= t; a REQUEST that began at
time s completes with the first trigger at a time >= s; in EVENT mode every trigger makes one
event report (an EVENT frame to the host, in time order).

Modes (ISO 7942 4.8.3): REQUEST (the default), SAMPLE, EVENT.  INITIALISE needs REQUEST mode
(141), SAMPLE needs SAMPLE mode (142), REQUEST needs REQUEST mode (141); prompt and echo type 1,
and for LOCATOR also 2 crosshair, 3 tracking cross, 4 rubber band (else 144), drawn by the emulator's
window over the picture while the device is active (``echo_overlay``, ``emulator.echo``).  A REQUEST's reply is held, as REQUEST PICK's is, until its trigger or
``request_timeout_ns`` (status NONE).
"""
from __future__ import annotations

import bisect
import itertools
from collections import deque

import numpy as np

from firmware import protocol as P
from firmware.gks_errors import GKSError
from firmware.interpreter.common import ECHO_TYPE_NOT_SUPPORTED, NOT_IN_REQUEST_MODE, NOT_IN_SAMPLE_MODE

F = P.FunctionId
LOCATOR, STROKE, VALUATOR, CHOICE, PICK, STRING = 1, 2, 3, 4, 5, 6
CLASS_NAMES = {LOCATOR: "LOCATOR", STROKE: "STROKE", VALUATOR: "VALUATOR", CHOICE: "CHOICE", PICK: "PICK",
               STRING: "STRING"}
CHOICES = 32                      # the keyboard's function keys 1..32
MAX_STROKE_POINTS = 256           # a stroke's buffer (ISO 7942: the input data record's buffer size)
MAX_STRING = 255                  # a string's buffer
MAX_TIMELINE = 4096               # injected input waiting for its time, per workstation
MAX_EVENTS_OUT = 1024             # event reports not yet handed to the link
MAX_UNITS = 1023                  # the tube face, 0..1023 units
TRACKING_CROSS_UNITS = 24         # half the tracking cross (LOCATOR echo type 3)
# the function ids of each class, in the table's order LOCATOR STROKE VALUATOR CHOICE PICK STRING
INITIALISE = {c: int(F.INITIALISE_LOCATOR) + k for k, c in enumerate(CLASS_NAMES)}
SET_MODE = {c: int(F.SET_LOCATOR_MODE) + k for k, c in enumerate(CLASS_NAMES)}
REQUEST = {c: int(F.REQUEST_LOCATOR) + k for k, c in enumerate(CLASS_NAMES)}
SAMPLE = {c: int(F.SAMPLE_LOCATOR) + k for k, c in enumerate(CLASS_NAMES)}
REQUESTS = frozenset(REQUEST.values())
CLASS_OF_REQUEST = {fid: c for c, fid in REQUEST.items()}


class LogicalDevice:
    """One logical input device's state (ISO 7942 workstation state list: mode, echo, initial value)."""

    __slots__ = ("cls", "mode", "echo", "echo_type", "initial", "measure", "low", "high", "transformation")

    def __init__(self, cls: int):
        self.cls = cls
        self.mode, self.echo, self.echo_type = P.REQUEST_MODE, 1, 1
        self.low, self.high = 0.0, 1.0
        self.transformation = 0               # the initial position's normalisation transformation
        self.initial = {LOCATOR: (0.5, 0.5), STROKE: (), VALUATOR: 0.5, CHOICE: (P.STATUS_NOPICK, 0),
                        STRING: ""}.get(cls)
        self.measure = self.initial

    def value(self) -> tuple:
        """The measure as the REQUEST/SAMPLE/EVENT results carry it (without the status)."""
        m = self.measure
        if self.cls == LOCATOR:
            return (0, float(m[0]), float(m[1]))
        if self.cls == STROKE:
            return (0, np.asarray(m, dtype=np.float32).reshape(-1, 2))
        if self.cls == VALUATOR:
            return (float(m),)
        if self.cls == CHOICE:
            return (int(m[0]), int(m[1]))
        return (str(m),)

    def enter(self, x: float, y: float, value: float, choice: int, text: str) -> None:
        """Injected input changes the measure (a trigger comes after it)."""
        if self.cls == LOCATOR:
            self.measure = (float(x), float(y))
        elif self.cls == STROKE:
            if len(self.measure) < MAX_STROKE_POINTS:
                self.measure = tuple(self.measure) + ((float(x), float(y)),)
        elif self.cls == VALUATOR:
            self.measure = float(min(max(value, self.low), self.high))
        elif self.cls == CHOICE:
            self.measure = (P.STATUS_OK, int(choice)) if 1 <= choice <= CHOICES else (P.STATUS_NOPICK, 0)
        elif self.cls == STRING:
            # a backspace (the keyboard's) takes back the last character typed
            for part in text.split("\b")[:-1]:
                self.measure = (self.measure + part)[:-1]
            self.measure = (self.measure + text.split("\b")[-1])[:MAX_STRING]

    def after_trigger(self) -> None:
        """A stroke or a string starts afresh after its trigger (from its initial value)."""
        if self.cls in (STROKE, STRING):
            self.measure = self.initial


class InputDevices:
    """The interpreter's logical input devices (a mixin: uses ``_now``, ``_pen``, ``ws_id``)."""

    def reset_input(self) -> None:
        self.input_devices = {c: LogicalDevice(c) for c in (LOCATOR, STROKE, VALUATOR, CHOICE, STRING)}
        self._timeline: list[tuple[int, int, tuple]] = []       # (t_ns, order, entry), sorted
        self._order = itertools.count()
        self.events_out: deque[bytes] = deque()
        self.events_lost = 0
        self.pick_event_armed = False

    # ------------------------------------------------------------------ devices
    def _logical(self, fn: str, cls: int, device: int) -> LogicalDevice:
        d = self.input_devices.get(cls)
        if d is None or device != 1:
            raise GKSError(140, fn, f"{CLASS_NAMES[cls]} device {device}: this workstation has "
                                    f"{CLASS_NAMES[cls]} device 1")
        return d

    def _initialise(self, cls: int):
        title = P.FUNCTIONS[INITIALISE[cls]].title

        def handler(ws_id, device, *args):
            d = self._logical(title, cls, device)
            if d.mode != P.REQUEST_MODE:
                raise GKSError(NOT_IN_REQUEST_MODE, title, f"set {CLASS_NAMES[cls]} device {device} to REQUEST "
                                                           "mode first")
            echo_type = args[-1] if cls != VALUATOR else args[1]
            types = self.echo_types(cls)
            if echo_type not in types:
                raise GKSError(ECHO_TYPE_NOT_SUPPORTED, title, f"echo type {echo_type}: this workstation's "
                                                               f"{CLASS_NAMES[cls]} has {', '.join(map(str, types))}")
            d.echo_type = int(echo_type)
            if cls in (LOCATOR, STROKE):
                d.transformation = int(args[0])
            if cls == LOCATOR:
                d.initial = (float(args[1]), float(args[2]))
            elif cls == STROKE:
                d.initial = tuple(map(tuple, np.asarray(args[1], dtype=np.float64).reshape(-1, 2).tolist()))
            elif cls == VALUATOR:
                d.initial, d.low, d.high = float(args[0]), float(args[2]), float(args[3])
            elif cls == CHOICE:
                d.initial = (int(args[0]), int(args[1]) if args[0] == P.STATUS_OK else 0)
            else:
                d.initial = str(args[0])
            d.measure = d.initial
        return handler

    def _set_mode(self, cls: int):
        title = P.FUNCTIONS[SET_MODE[cls]].title

        def handler(ws_id, device, mode, echo):
            d = self._logical(title, cls, device)
            self.advance_input()
            d.mode, d.echo = int(mode), int(echo)
        return handler

    def _sample(self, cls: int):
        title = P.FUNCTIONS[SAMPLE[cls]].title

        def handler(ws_id, device):
            d = self._logical(title, cls, device)
            if d.mode != P.SAMPLE_MODE:
                raise GKSError(NOT_IN_SAMPLE_MODE, title, f"set {CLASS_NAMES[cls]} device {device} to SAMPLE "
                                                          "mode first")
            self.advance_input()
            return (P.STATUS_OK, *d.value()) if cls == STRING else d.value()
        return handler

    def _start_input_request(self, cmd: P.Command) -> None:
        cls = CLASS_OF_REQUEST[cmd.function_id]
        title = P.FUNCTIONS[cmd.function_id].title
        d = self._logical(title, cls, cmd.args[1])
        if d.mode != P.REQUEST_MODE:
            raise GKSError(NOT_IN_REQUEST_MODE, title, f"set {CLASS_NAMES[cls]} device 1 to REQUEST mode first")
        self.advance_input()
        now = self._now()
        self._waiting = {"fid": cmd.function_id, "cls": cls, "start_ns": now,
                         "deadline_ns": now + int(self.request_timeout_ns), "result": None}

    def _poll_input_request(self) -> bytes | None:
        w = self._waiting
        self.advance_input()
        fid = w["fid"]
        if w["result"] is not None:
            self._end_request()
            result = w["result"]                     # CHOICE's measure carries its own status (NOCHOICE)
            return P.encode_reply(fid, 0, result if w["cls"] == CHOICE else (P.STATUS_OK, *result))
        if self._now() >= w["deadline_ns"]:
            self._end_request()
            none = {LOCATOR: (0, 0.0, 0.0), STROKE: (0, np.zeros((0, 2), np.float32)), VALUATOR: (0.0,),
                    CHOICE: (0,), STRING: ("",)}[w["cls"]]
            return P.encode_reply(fid, 0, (P.STATUS_NONE, *none))
        return None

    # ------------------------------------------------------------------ prompt and echo (ISO 7942 4.8.2)
    def echo_types(self, cls: int) -> tuple[int, ...]:
        """The prompt and echo types of a class here: LOCATOR 1 (the designated position), 2 crosshair,
        3 tracking cross, 4 rubber band line from the initial position (ISO 7942 5.8 INITIALISE
        LOCATOR); the other classes type 1."""
        return (1, 2, 3, 4) if cls == LOCATOR else (1,)

    def _active(self, cls: int) -> LogicalDevice | None:
        """The device of ``cls`` if it is active (a REQUEST waits for it, or it is in SAMPLE or EVENT
        mode) with its echo on, else None."""
        d = self.input_devices.get(cls)
        if d is None or not d.echo:
            return None
        w = self._waiting
        if (w is not None and w.get("cls") == cls) or d.mode in (P.SAMPLE_MODE, P.EVENT_MODE):
            return d
        return None

    def string_active(self) -> bool:
        """A STRING request waits, or the string device is in EVENT or SAMPLE mode: keys are for it."""
        d = self.input_devices.get(STRING)
        w = self._waiting
        return d is not None and ((w is not None and w.get("cls") == STRING) or
                                  d.mode in (P.SAMPLE_MODE, P.EVENT_MODE))

    def echo_overlay(self) -> dict:
        """What the workstation echoes now, drawn over the picture and never stored in the display
        file: ``lines``, segments ((x0, y0), (x1, y1)) in tube units (a crosshair across the face,
        a tracking cross, a rubber band from the locator's initial position to its measure), and
        ``string``, the string device's measure while it is active (None otherwise)."""
        lines = []
        d = self._active(LOCATOR)
        if d is not None and d.echo_type in (2, 3, 4):
            (x, y), = self.ndc_to_units([d.measure])
            if d.echo_type == 2:
                top = float(MAX_UNITS)
                lines = [((0.0, y), (top, y)), ((x, 0.0), (x, top))]
            elif d.echo_type == 3:
                r = TRACKING_CROSS_UNITS
                lines = [((x - r, y), (x + r, y)), ((x, y - r), (x, y + r))]
            else:
                (x0, y0), = self.ndc_to_units([d.initial])
                lines = [((float(x0), float(y0)), (float(x), float(y)))]
        s = self._active(STRING)
        return {"lines": [tuple((float(a), float(b)) for a, b in seg) for seg in lines],
                "string": None if s is None else str(s.measure)}

    # ------------------------------------------------------------------ injected input
    def inject(self, input_class: int, device: int = 1, at_ns: int | None = None, trigger: bool = True,
               x: float = 0.0, y: float = 0.0, value: float = 0.0, choice: int = 0, text: str = "") -> None:
        """Input for one device at simulated time ``at_ns`` (None: now), with or without its trigger.

        PICK: the light pen held to the face at NDC (x, y) (x < 0 lifts it); with ``trigger`` its tip
        switch is pressed (an EVENT-mode pick reports the next detection).  The window and the
        Tektronix crosshair call this with the time of the mouse or key event."""
        fn = "INJECT INPUT"
        if input_class not in CLASS_NAMES:
            raise GKSError(2000, fn, f"input class {input_class}: give 1 LOCATOR .. 6 STRING")
        if input_class == PICK:
            if self._pen is None:
                raise GKSError(140, fn, f"a {self.device} workstation has no light pen")
            if device != P.PICK_DEVICE:
                raise GKSError(140, fn, f"pick device {device}: the light pen is device {P.PICK_DEVICE}")
        else:
            self._logical(fn, input_class, device)
        if len(self._timeline) >= MAX_TIMELINE:
            raise GKSError(300, fn, f"{MAX_TIMELINE} injected inputs wait for their time already")
        t = self._now() if at_ns is None else int(at_ns)
        entry = (int(input_class), bool(trigger), float(x), float(y), float(value), int(choice), str(text))
        bisect.insort(self._timeline, (t, next(self._order), entry))
        self.advance_input()

    def _inject_input(self, ws_id, input_class, device, at_s, at_ns, trigger, x, y, value, choice, text) -> None:
        when = None if at_s < 0 else int(at_s) * 1_000_000_000 + int(at_ns)
        self.inject(int(input_class), int(device), when, bool(trigger), x, y, value, choice, text)

    def advance_input(self, now: int | None = None) -> None:
        """Apply injected input whose time has come, in time order (triggers: REQUEST replies, events)."""
        now = self._now() if now is None else now
        line = self._timeline
        while line and line[0][0] <= now:
            t, _, (cls, trigger, x, y, value, choice, text) = line.pop(0)
            if cls == PICK:
                self._pen_input(t, trigger, x, y)
                continue
            d = self.input_devices[cls]
            d.enter(x, y, value, choice, text)
            if not trigger:
                continue
            w = self._waiting
            if (w is not None and w.get("cls") == cls and w["result"] is None and t >= w["start_ns"]
                    and d.mode == P.REQUEST_MODE):
                w["result"] = d.value()
            elif d.mode == P.EVENT_MODE:
                self._event(cls, *d.value())
            d.after_trigger()
        if self.pick_event_armed:
            self._poll_pick_event()

    def _pen_input(self, t: int, trigger: bool, x: float, y: float) -> None:
        if x < 0:
            self._set_pen(None)
        else:
            (ux, uy), = self.ndc_to_units([[x, y]])
            self._set_pen((float(ux), float(uy)))
        if trigger and self.pick_mode == P.EVENT_MODE:
            self._pen.arm_pen()
            self.pick_event_armed = True

    def _event(self, cls: int, *values) -> None:
        if self.ws_id is None:
            return
        if len(self.events_out) >= MAX_EVENTS_OUT:
            self.events_lost += 1                     # the host's queue reports the overflow (147)
            return
        self.events_out.append(P.encode_event(cls, self.ws_id, 1, *values))

    def take_events(self) -> list[bytes]:
        """The EVENT payloads made so far, in time order (for the link: one EVENT frame each)."""
        out = list(self.events_out)
        self.events_out.clear()
        return out

    def _flush_device_events(self, ws_id: int, input_class: int, device: int) -> None:
        keep = [e for e in self.events_out if not (e[0] == input_class and
                                                   int.from_bytes(e[3:5], "little") == device)]
        self.events_out = deque(keep)

    def _await_event(self, timeout_ms: int) -> tuple:
        """The class and device of the oldest event report not yet sent (the queue itself is the host's)."""
        self.advance_input()
        if not self.events_out:
            return (0, 0, 0)
        e = P.decode_event(self.events_out[0])
        return (int(e.values[0]), e.input_class, int(e.values[1]))
