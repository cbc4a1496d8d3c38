"""The emulator side of the serial line: channel -> UART -> consumer (link + firmware) -> UART -> channel.

``WorkstationServer(machine, channel, baud)`` serves one emulated workstation
on a ``ByteChannel`` (``emulator.serial_link``: ``emu://`` pair end, TCP
server, pty).  Everything runs on the machine's simulated clock:

* bytes the host wrote are put on a UART model (``devices.uart``) at the
  simulated instant the server reads them; at ``baud`` bits per second each
  byte takes 10 bit times, so a frame of N bytes written to an idle line has
  arrived ``N * 10 / baud`` s later (``baud=0``: at once);
* the server advances event by event: to each instant a frame's last byte
  arrives, to the link's timers (retransmission, in simulated ns), to the
  machine's refresh syncs, never past the time asked for;
* the consumer answers; its bytes go back over a second UART the same way.

The *consumer* is the byte-stream protocol spoken on the line.  Two exist:
``GksConsumer`` (the reliable link of ``firmware.link`` + the GKS command
interpreter of ``firmware.interpreter`` + the machine) and ``TekConsumer`` (a
Tektronix 4010/4014 terminal, ``emulator.tek_terminal.TekTerminal``, which
takes raw bytes).  A consumer has::

    reset(now_ns)                 a new host is on the line: forget partial input
    feed(data, now_ns)            bytes that have arrived by now_ns
    run_until(t_ns)               simulated time passes (it may run further, to a sync)
    time_ns                       its clock
    take_output(now_ns) -> bytes  what to send to the host now
    next_deadline_ns() -> int | None    when it has something to do without new input
    accepting -> bool             False: leave arrived bytes in the UART (flow control)

Two ways to drive the server:

* ``step(ns)`` runs ``ns`` of simulated time: deterministic, for tests (the
  host on another thread, or in the same thread between steps);
* ``serve_forever(pace=1.0)`` paces simulated time to wall time (x ``pace``;
  ``pace=None`` as fast as possible).  Pacing decides only how fast simulated
  time passes, never what happens in it.

A host that disconnects (``channel.connections`` changes when the next one
connects), even in the middle of a frame, leaves the server serving the next:
the UARTs, the frame decoder and the link session start afresh; the display
file stays.

Sessions, on a channel that can hang up on a host (a TCP server), in simulated time:

* a connection whose first byte is not a frame delimiter (END) is closed at once: an HTTP
  request or any other stray protocol never reaches the frame decoder (``refused_stray``);
* a connection must open a session (a valid HELLO, with the token if one is set) within
  ``hello_timeout_ns`` (default 2 s), or it is closed (``hello_timeouts``);
* a session with no valid frame for ``idle_timeout_ns`` (default 5 minutes; the host
  library sends keep-alives) is closed (``idle_timeouts``); a HELLO refused for its token
  is answered, then closed (``auth_refused``).
"""
from __future__ import annotations

import threading
from collections import deque

from devices.uart import Uart
from emulator.clock import Pacer, Scheduler, run_paced
from firmware import protocol as P
from firmware.interpreter import Interpreter, error_reply
from firmware.link import LinkEndpoint

_END = bytes([P.SLIP_END])
MAX_OUTBOX_REPLIES = 8192         # replies waiting for room in the link's queue (then flow control)
LINE_BUFFER_BYTES = 1 << 20       # the host's serial driver buffer in front of the UART
MAX_EVENTS = 1 << 16              # frame-end arrival instants remembered per direction


class GksConsumer:
    """The GKS workstation firmware on the line: link endpoint + command interpreter + machine."""

    def __init__(self, machine, baud: int = 0, window: int = 64, link_kwargs: dict | None = None,
                 token: str | None = None):
        self.machine = machine
        self.token = token or None
        self.last_valid_ns = 0            # when the latest valid frame arrived (the idle timer)
        self.baud = int(baud)
        self.window = window
        self._link_kwargs = dict(link_kwargs or {})
        self.interpreter = Interpreter(machine)
        self.outbox: deque[bytes] = deque()
        self.deliveries: deque[tuple[int, P.FrameType, int]] = deque(maxlen=256)   # (t_ns, type, bytes)
        self.sessions = 0
        self.replies_sent = 0
        self.link = self._new_link()

    def _new_link(self) -> LinkEndpoint:
        kw = dict(window=self.window, baud=self.baud, name="workstation", seed=0,
                  initial_rto_ns=200_000_000, dead_after_ns=1 << 62, token=self.token)
        kw.update(self._link_kwargs)
        return LinkEndpoint(**kw)

    @property
    def time_ns(self) -> int:
        return self.machine.time_ns

    @property
    def accepting(self) -> bool:
        return len(self.outbox) < MAX_OUTBOX_REPLIES

    def reset(self, now_ns: int) -> None:
        self.link = self._new_link()
        self.outbox.clear()
        self.interpreter.reset_session()
        self.last_valid_ns = int(now_ns)

    def _submit(self, payload: bytes) -> None:
        if not self.interpreter.submit(payload):
            # a full queue forces a sync; if a REQUEST PICK holds the queue, it ends with
            # status NONE (a break) so that the calls behind it run, in order, and none is lost
            self.interpreter.break_request()
            self.outbox.extend(self.interpreter.apply())
            if not self.interpreter.submit(payload):         # cannot happen: apply() drained it
                self.outbox.append(error_reply(int.from_bytes(payload[:2].ljust(2, b"\0"), "little"),
                                               300, "command queue full"))

    @property
    def in_session(self) -> bool:
        return self.link.connected

    @property
    def refused_host(self) -> bool:
        """The host's HELLO was refused (token): hang up once the answer has gone."""
        return self.link.auth_failed

    def feed(self, data: bytes, now_ns: int) -> None:
        ok_before = self.link.decoder.frames_ok
        delivered = self.link.receive_bytes(data, now_ns)
        if self.link.decoder.frames_ok != ok_before:
            self.last_valid_ns = int(now_ns)
        for ftype, payload in delivered:
            self.deliveries.append((int(now_ns), ftype, len(payload)))
            if ftype == P.FrameType.HELLO:
                # a new host session: the interpreter forgets the old one (queued replies too)
                self.sessions += 1
                self.outbox.clear()
                self.interpreter.reset_session()
            elif ftype == P.FrameType.COMMAND:
                self._submit(payload)
            elif ftype == P.FrameType.COMMAND_BATCH:
                try:
                    items = P.decode_batch(payload)
                except P.ProtocolError as e:
                    items = []
                    self.outbox.append(error_reply(0xFFFF, e.gks_error, str(e)))
                for item in items:
                    self._submit(item)
            # REPLY / EVENT / REPLY_BATCH from a host are not for us: ignored

    def run_until(self, t_ns: int) -> None:
        if self.interpreter.pending:
            self.outbox.extend(self.interpreter.apply())
        if t_ns > self.machine.time_ns:
            self.machine.run_until(t_ns)
        self._pack_replies()
        # input: injected values take effect at their simulated time; events go to the host
        self.interpreter.advance_input()
        if self.link.connected:
            for payload in self.interpreter.take_events():
                self.link.send(payload, P.FrameType.EVENT)

    def _pack_replies(self) -> None:
        link = self.link
        if not link.connected:
            self.outbox.clear()                 # nobody to answer (the host will reconnect)
            return
        limit = link.max_message                # v2: a whole message, cut into fragments on the line
        while self.outbox:
            items, size = [], 0
            while self.outbox and size + 2 + len(self.outbox[0]) <= limit:
                item = self.outbox.popleft()
                items.append(item)
                size += 2 + len(item)
            if not items and len(self.outbox[0]) <= limit:
                items.append(self.outbox.popleft())     # fits alone, as a REPLY
            if not items:                       # longer than a version-1 frame: say so (300)
                fid = int.from_bytes(self.outbox.popleft()[:2].ljust(2, b"\0"), "little")
                for detail in ("reply longer than a frame", ""):
                    err = error_reply(fid, 300, detail)
                    if len(err) <= limit:
                        self.outbox.appendleft(err)
                        break
                continue                        # (a frame too short for any reply: the host times out)
            if len(items) == 1:
                ok = link.send(items[0], P.FrameType.REPLY)
            else:
                ok = link.send(P.encode_batch(items), P.FrameType.REPLY_BATCH)
            if not ok:
                self.outbox.extendleft(reversed(items))
                return
            self.replies_sent += len(items)

    def take_output(self, now_ns: int) -> bytes:
        self._pack_replies()
        return self.link.poll(now_ns)

    def next_deadline_ns(self) -> int | None:
        return self.link.next_deadline_ns()


class TekConsumer:
    """A Tektronix 4010/4014 terminal on the line: raw bytes in, GIN reports out.

    The UART in front of it times the bytes, so the terminal itself runs with
    an unlimited line (``TekTerminal(baud=None)``)."""

    # the terminal's input buffer, in beam time and in primitives: while more is queued the
    # server leaves arrived bytes in the UART (and, once that is full, on the line)
    MAX_BACKLOG_NS = 500_000_000
    MAX_PENDING_PRIMITIVES = 200_000

    def __init__(self, terminal):
        self.terminal = terminal

    @property
    def time_ns(self) -> int:
        return int(self.terminal.now_ns)

    @property
    def accepting(self) -> bool:
        """False while the tube is behind simulated time: the bytes wait in front of the terminal."""
        t = self.terminal
        # a terminal that reports no backlog (a stand-in) is always ready
        return (getattr(t, "backlog_ns", 0) <= self.MAX_BACKLOG_NS
                and getattr(t, "pending_primitives", 0) <= self.MAX_PENDING_PRIMITIVES)

    in_session = True                           # a terminal has no session: bytes are its protocol
    refused_host = False
    last_valid_ns = 0

    def reset(self, now_ns: int) -> None:
        pass                                    # the terminal has no session: the next host goes on

    def feed(self, data: bytes, now_ns: int) -> None:
        self.terminal.feed(data, now_ns=max(int(now_ns), self.time_ns))

    def run_until(self, t_ns: int) -> None:
        if t_ns > self.time_ns:
            self.terminal.run_until(t_ns)

    def take_output(self, now_ns: int) -> bytes:
        return self.terminal.read_output()

    def next_deadline_ns(self) -> int | None:
        return None


class _Line:
    """One direction: a UART plus the instants the frame ENDs written to it arrive."""

    def __init__(self, baud: int):
        self.uart = Uart(baud, rx_fifo_bytes=LINE_BUFFER_BYTES, tx_buffer_bytes=LINE_BUFFER_BYTES)
        self.ends: deque[int] = deque()
        self.lost_bytes = 0

    def write(self, data: bytes, now_ns: int) -> None:
        if not data:
            return
        uart, start = self.uart, 0
        # write up to each END separately so that its exact arrival instant is known
        while start < len(data):
            k = data.find(_END, start)
            stop = len(data) if k < 0 else k + 1
            piece = data[start:stop]
            accepted = uart.write(piece, now_ns)
            self.lost_bytes += len(piece) - accepted
            if k >= 0 and accepted and len(self.ends) < MAX_EVENTS:
                self.ends.append(uart.line_idle_at_ns())
            start = stop

    def next_event_after(self, t_ns: int) -> int | None:
        ends = self.ends
        while ends and ends[0] <= t_ns:
            ends.popleft()
        if ends:
            return ends[0]
        if self.uart.on_line_bytes:
            return self.uart.line_idle_at_ns()
        return None


class WorkstationServer:
    """Serves ``machine`` (or any consumer) on ``channel`` at ``baud`` (0: unlimited, or 50..)."""

    def __init__(self, machine=None, channel=None, baud: int = 0, *, protocol: str = "gks",
                 consumer=None, window: int = 64, token: str | None = None,
                 hello_timeout_ns: int = 2_000_000_000, idle_timeout_ns: int = 300_000_000_000):
        if channel is None:
            raise ValueError("a channel is needed (emulator.serial_link.open_channel)")
        if consumer is None:
            if protocol == "gks":
                if machine is None:
                    raise ValueError("the gks protocol needs a machine")
                consumer = GksConsumer(machine, baud=baud, window=window, token=token)
            elif protocol == "tek":
                from emulator.tek_terminal import TekTerminal
                consumer = TekConsumer(TekTerminal(baud=None))
            else:
                raise ValueError(f"unknown protocol {protocol!r}: gks or tek")
        self.machine = machine
        self.channel = channel
        self.baud = int(baud)
        self.consumer = consumer
        self.protocol = protocol
        self.time_ns = int(consumer.time_ns)
        self._connections = channel.connections
        self.connections_served = 0
        self.bytes_in = 0
        self.bytes_out = 0
        self.hello_timeout_ns = int(hello_timeout_ns)
        self.idle_timeout_ns = int(idle_timeout_ns)
        self.refused_stray = self.hello_timeouts = self.idle_timeouts = self.auth_refused = 0
        self._conn_start_ns = 0
        self._fresh = False               # a new connection whose first byte has not been seen
        self._had_session = False
        self._new_lines()
        self._scheduler = Scheduler(lambda t: self.rx.next_event_after(t), lambda t: self.tx.next_event_after(t),
                                    lambda t: self.consumer.next_deadline_ns())
        self._stop = threading.Event()

    def _new_lines(self) -> None:
        self.rx = _Line(self.baud)     # host -> workstation
        self.tx = _Line(self.baud)     # workstation -> host

    # ------------------------------------------------------------------ one service pass
    def _read_channel(self) -> None:
        if (self.protocol == "tek" and not self.consumer.accepting
                and self.rx.uart.on_line_bytes + self.rx.uart.rx_waiting >= LINE_BUFFER_BYTES // 2):
            # a terminal behind simulated time reads nothing more: the socket or pty fills and the
            # sender is pushed back (as a real terminal's full input buffer does), nothing is dropped
            if self.channel.connections == self._connections:
                return
        data = self.channel.read_available()
        conns = self.channel.connections
        if conns != self._connections:
            # a new host: whatever the old one left half-sent is forgotten
            self._connections = conns
            self.connections_served += 1
            self._new_lines()
            self.consumer.reset(self.time_ns)
            self._conn_start_ns = self.time_ns
            self._fresh = self.channel.can_drop_host and self.protocol == "gks"
            self._had_session = False
        if data and self._fresh:
            self._fresh = False
            if data[0] != P.SLIP_END:            # not our protocol (an HTTP request, a stray client)
                self.refused_stray += 1
                self._hang_up()
                return
        if data:
            self.bytes_in += len(data)
            self.rx.write(data, self.time_ns)

    def _hang_up(self) -> None:
        self.channel.drop_host()
        self._new_lines()
        self.consumer.reset(self.time_ns)
        self._fresh = False

    def _supervise(self, t: int) -> None:
        """Session timeouts and refusals (only where the channel can hang up on a host)."""
        if not (self.channel.can_drop_host and self.protocol == "gks" and self.channel.host_connected):
            return
        c = self.consumer
        if c.in_session:
            self._had_session = True
        if c.refused_host and not self.tx.uart.on_line_bytes:
            self.auth_refused += 1
            self._hang_up()
        elif not self._had_session and t - self._conn_start_ns > self.hello_timeout_ns:
            self.hello_timeouts += 1
            self._hang_up()
        elif self._had_session and t - max(c.last_valid_ns, self._conn_start_ns) > self.idle_timeout_ns:
            self.idle_timeouts += 1
            self._hang_up()

    def _service(self, t: int) -> None:
        c = self.consumer
        if c.accepting:
            arrived = self.rx.uart.read_until(t)
            if arrived:
                c.feed(arrived, t)
        c.run_until(t)
        t = max(t, int(c.time_ns))
        self.time_ns = t
        out = c.take_output(t)
        if out:
            self.tx.write(out, t)
        back = self.tx.uart.read_until(t)
        if back:
            self.bytes_out += len(back)
            self.channel.write(back)
        self._supervise(t)

    def step(self, ns: int) -> None:
        """Run ``ns`` nanoseconds of simulated time, serving the line at every event on the way
        (a frame's last byte arriving in either direction, the link's timers)."""
        ns = int(ns)
        if ns < 0:
            raise ValueError("cannot run backwards")
        self._read_channel()
        self._scheduler.run(self.time_ns + ns, now=lambda: self.time_ns, set_now=self._set_time,
                            serve=self._service)

    def _set_time(self, t_ns: int) -> None:
        self.time_ns = t_ns

    def service_line(self) -> None:
        """Take what the channel has and answer what is due, without running simulated time."""
        self._read_channel()
        self._service(self.time_ns)

    # ------------------------------------------------------------------ real time
    def stop(self) -> None:
        self._stop.set()

    def serve_forever(self, pace: float | None = 1.0, *, stop: threading.Event | None = None,
                      max_step_ns: int = 50_000_000, idle_sleep_s: float = 0.0005,
                      min_step_ns: int = 1_000_000, on_step=None) -> None:
        """Serve until ``stop()`` (or ``stop`` is set, or the channel closes).

        ``pace``: simulated seconds per wall second (1.0 = real time); ``None``
        runs as fast as the machine can (``max_step_ns`` per pass).  When the
        machine falls more than a second behind the wall clock the lag is
        forgotten rather than caught up in a burst.  ``on_step(server)`` is
        called after every pass (a window redraws from it).
        """
        run_paced([self], None if pace is None else Pacer(pace), stop or self._stop, min_step_ns=min_step_ns,
                  max_step_ns=max_step_ns, idle_sleep_s=idle_sleep_s, on_step=on_step)

    def serve_in_thread(self, pace: float | None = 1.0, **kw) -> threading.Thread:
        """``serve_forever`` on a daemon thread; ``stop()`` then ``join()`` ends it."""
        thread = threading.Thread(target=self.serve_forever, args=(pace,), kwargs=kw,
                                  name="afterglow-workstation", daemon=True)
        thread.start()
        return thread
