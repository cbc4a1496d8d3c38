"""Serial endpoints the emulator serves a workstation on: raw byte streams, nothing more.

The host side opens a pyserial URL; the emulator side holds a ``ByteChannel``
and pumps it from its main loop (``read_available`` never blocks)::

    channel = open_channel("emu://ws0")           # or "socket://127.0.0.1:7000", or "pty"
    host = serial.serial_for_url("emu://ws0", timeout=0.5)   # after `import emulator.serial_link`

Endpoints:

* ``emu://NAME`` -- an in-process null-modem cable registered with pyserial
  (``serial.protocol_handler_packages`` gets ``emulator.urlhandler``, whose
  ``protocol_emu`` module names ``EmuSerial``).  The first two opens of the
  same NAME are the two ends of one cable: what one writes the other reads.
  (pyserial's own ``loop://`` echoes back to the writer, so it is no link.)
  Options ``?corrupt=P&drop=P&duplicate=P&seed=N`` inject faults into every
  byte passing through that end, both directions, deterministically.
* ``socket://HOST:PORT`` -- ``TcpServerChannel``: a TCP server on the
  loopback interface (any other address needs ``allow_remote=True``) serving
  one host at a time; when the host disconnects, even in the middle of a
  frame, the next host to connect is served.  ``port=0`` picks a free port.
* ``pty`` -- ``PtyChannel``: a pseudo-terminal in raw mode; the host opens
  ``channel.path`` (``/dev/pts/N``) like a serial port.

``FaultInjector`` corrupts, drops and duplicates bytes at given rates;
``FaultySerial`` wraps any pyserial-like object and ``FaultyChannel`` any
``ByteChannel`` with one.
"""
from __future__ import annotations

import errno
import ipaddress
import os
import socket
import threading
import time
import tty
import urllib.parse
from collections import deque

import numpy as np
import serial
from serial.serialutil import PortNotOpenError, SerialBase, SerialException

URL_HANDLER_PACKAGE = "emulator.urlhandler"
MAX_BUFFER_BYTES = 1 << 20        # every buffer here is bounded; excess is dropped and counted
READ_CHUNK_BYTES = 65536
_SLIP_END = b"\xc0"               # every frame starts with SLIP's END (firmware.protocol)
# A second host is answered BUSY only once it has sent its first bytes (its HELLO), never on
# accept: a host's serial library may discard what is waiting when it opens the port (pyserial's
# socket:// open ends with reset_input_buffer()), and an answer sent on accept can arrive before
# that and be thrown away -- the host then sees only the close (GKS 304).  A refused host is given
# REFUSED_HELLO_S to speak, then REFUSED_DRAIN_S to read its answer before its socket is closed
# (closing a socket with unread input sends a reset, which may destroy the answer); at most
# MAX_REFUSED refused connections are held, the oldest closed first.
REFUSED_HELLO_S = 10.0
REFUSED_DRAIN_S = 10.0
MAX_REFUSED = 64
_DRAIN_CHUNKS = 16                # reads per refused connection per pass (a flooding peer cannot stall us)


def register_url_handler() -> None:
    """Make ``serial.serial_for_url("emu://NAME")`` work (idempotent; done on import)."""
    if URL_HANDLER_PACKAGE not in serial.protocol_handler_packages:
        serial.protocol_handler_packages.append(URL_HANDLER_PACKAGE)


# ---------------------------------------------------------------------------
# Fault injection

class FaultInjector:
    """Corrupts, drops and duplicates bytes at given per-byte rates, reproducibly.

    Each byte draws three uniform numbers from ``numpy.random.default_rng(seed)``:
    the first decides drop (< drop) or duplicate (< drop + duplicate), the
    second corruption (< corrupt), the third the non-zero XOR mask.  Because the
    draws are per byte, the result does not depend on how the stream is chunked.
    """

    def __init__(self, corrupt: float = 0.0, drop: float = 0.0, duplicate: float = 0.0, seed: int = 0):
        for name, rate in (("corrupt", corrupt), ("drop", drop), ("duplicate", duplicate)):
            if not 0.0 <= rate <= 1.0:
                raise ValueError(f"{name} rate must be within [0, 1], got {rate}")
        if drop + duplicate > 1.0:
            raise ValueError("drop + duplicate must not exceed 1")
        self.corrupt, self.drop, self.duplicate = float(corrupt), float(drop), float(duplicate)
        self.seed = seed
        self._rng = np.random.default_rng(seed)
        self.corrupted = self.dropped = self.duplicated = 0

    @property
    def active(self) -> bool:
        return bool(self.corrupt or self.drop or self.duplicate)

    def apply(self, data: bytes) -> bytes:
        if not self.active or not data:
            return bytes(data)
        arr = np.frombuffer(bytes(data), dtype=np.uint8).copy()
        u = self._rng.random((arr.size, 3))
        hit = u[:, 1] < self.corrupt
        masks = (1 + (u[:, 2] * 255).astype(np.uint8)).astype(np.uint8)      # 1..255
        arr[hit] ^= masks[hit]
        counts = np.ones(arr.size, dtype=np.int64)
        counts[u[:, 0] < self.drop] = 0
        counts[(u[:, 0] >= self.drop) & (u[:, 0] < self.drop + self.duplicate)] = 2
        self.corrupted += int(hit.sum())
        self.dropped += int((counts == 0).sum())
        self.duplicated += int((counts == 2).sum())
        return np.repeat(arr, counts).tobytes()


def _faults_from_query(query: str, what: str) -> tuple[FaultInjector, FaultInjector] | None:
    opts = urllib.parse.parse_qs(query, keep_blank_values=True)
    rates = {"corrupt": 0.0, "drop": 0.0, "duplicate": 0.0}
    seed = 0
    for key, values in opts.items():
        try:
            if key in rates:
                rates[key] = float(values[-1])
            elif key == "seed":
                seed = int(values[-1])
            else:
                raise SerialException(f"{what}: unknown option {key!r} (corrupt, drop, duplicate, seed)")
        except ValueError:
            raise SerialException(f"{what}: bad value {values[-1]!r} for {key}") from None
    if not any(rates.values()):
        return None
    try:
        return (FaultInjector(**rates, seed=[seed, 0]), FaultInjector(**rates, seed=[seed, 1]))
    except ValueError as e:
        raise SerialException(f"{what}: {e}") from None


# ---------------------------------------------------------------------------
# emu:// -- the in-process null modem

class _Cable:
    """Two ends; ``inbox[i]`` holds the bytes end i will read."""

    def __init__(self, name: str):
        self.name = name
        self.cond = threading.Condition()
        self.inbox = [bytearray(), bytearray()]
        self.open_ends = [False, False]
        self.opens = [0, 0]                   # how many times each end has been opened
        self.overflow_bytes = 0


_CABLES: dict[str, _Cable] = {}
_CABLES_LOCK = threading.Lock()


class EmuSerial(SerialBase):
    """One end of an ``emu://NAME`` null-modem cable, with pyserial's ``Serial`` API."""

    def __init__(self, *args, **kwargs):
        self._cable: _Cable | None = None
        self._end = 0
        self._faults = None
        super().__init__(*args, **kwargs)

    # -- pyserial plumbing
    def open(self):
        if self.is_open:
            raise SerialException("Port is already open.")
        if self._port is None:
            raise SerialException("Port must be configured before it can be used.")
        parts = urllib.parse.urlsplit(self._port)
        if parts.scheme != "emu" or not parts.netloc:
            raise SerialException(f"expected emu://NAME[?corrupt=..&drop=..&duplicate=..&seed=..], got {self._port!r}")
        self._faults = _faults_from_query(parts.query, self._port)
        name = parts.netloc.lower()
        with _CABLES_LOCK:
            cable = _CABLES.setdefault(name, _Cable(name))
        with cable.cond:
            if all(cable.open_ends):
                raise SerialException(f"emu://{name}: both ends of the cable are already open")
            end = 0 if not cable.open_ends[0] else 1
            cable.open_ends[end] = True
            cable.opens[end] += 1
            cable.cond.notify_all()
        self._cable, self._end = cable, end
        self.is_open = True

    def close(self):
        if self.is_open and self._cable is not None:
            cable = self._cable
            with cable.cond:
                cable.open_ends[self._end] = False
                cable.inbox[self._end].clear()
                cable.cond.notify_all()
        self.is_open = False

    def _reconfigure_port(self):
        pass                                   # nothing to configure: the emulator's UART sets the pace

    def _update_rts_state(self):
        pass

    def _update_dtr_state(self):
        pass

    def _update_break_state(self):
        pass

    @property
    def cts(self):
        return self.peer_open

    @property
    def dsr(self):
        return self.peer_open

    @property
    def cd(self):
        return self.peer_open

    @property
    def ri(self):
        return False

    # -- the cable
    def set_faults(self, corrupt: float = 0.0, drop: float = 0.0, duplicate: float = 0.0, seed: int = 0) -> None:
        """Change this end's fault injection from now on (a line that goes bad, or quiet, during a
        session): the rates of the URL's options, new deterministic streams from ``seed``."""
        rates = dict(corrupt=corrupt, drop=drop, duplicate=duplicate)
        self._faults = (FaultInjector(**rates, seed=[seed, 0]), FaultInjector(**rates, seed=[seed, 1])) \
            if any(rates.values()) else None

    @property
    def end(self) -> int:
        """0 for the first opener of NAME, 1 for the second."""
        return self._end

    @property
    def peer_open(self) -> bool:
        if not self.is_open:
            raise PortNotOpenError()
        return self._cable.open_ends[1 - self._end]

    @property
    def peer_opens(self) -> int:
        """How many times the other end has been opened (a change means a new host)."""
        if not self.is_open:
            raise PortNotOpenError()
        return self._cable.opens[1 - self._end]

    @property
    def in_waiting(self):
        if not self.is_open:
            raise PortNotOpenError()
        return len(self._cable.inbox[self._end])

    @property
    def out_waiting(self):
        return 0

    def _take(self, size: int) -> bytes:
        box = self._cable.inbox[self._end]
        data = bytes(box[:size])
        del box[:size]
        return data

    def read(self, size=1):
        """Up to ``size`` bytes; waits per ``timeout`` (None: until size bytes, 0: never)."""
        if not self.is_open:
            raise PortNotOpenError()
        cable = self._cable
        box = cable.inbox[self._end]
        deadline = None if self._timeout is None else time.monotonic() + self._timeout
        with cable.cond:
            while len(box) < size and self.is_open:
                if deadline is None:
                    cable.cond.wait()
                else:
                    left = deadline - time.monotonic()
                    if left <= 0:
                        break
                    cable.cond.wait(left)
            data = self._take(size)
        if self._faults is not None:
            data = self._faults[1].apply(data)
        return data

    def read_available(self) -> bytes:
        """Everything waiting, without blocking."""
        if not self.is_open:
            raise PortNotOpenError()
        with self._cable.cond:
            data = self._take(len(self._cable.inbox[self._end]))
        if self._faults is not None:
            data = self._faults[1].apply(data)
        return data

    def write(self, data):
        if not self.is_open:
            raise PortNotOpenError()
        data = bytes(data)
        n = len(data)
        if self._faults is not None:
            data = self._faults[0].apply(data)
        cable = self._cable
        with cable.cond:
            box = cable.inbox[1 - self._end]
            room = MAX_BUFFER_BYTES - len(box)
            if len(data) > room:
                cable.overflow_bytes += len(data) - room
                data = data[:max(room, 0)]
            box += data
            cable.cond.notify_all()
        return n

    def flush(self):
        pass

    def reset_input_buffer(self):
        if not self.is_open:
            raise PortNotOpenError()
        with self._cable.cond:
            self._cable.inbox[self._end].clear()

    def reset_output_buffer(self):
        if not self.is_open:
            raise PortNotOpenError()

    def cancel_read(self):
        with self._cable.cond:
            self._cable.cond.notify_all()


register_url_handler()


# ---------------------------------------------------------------------------
# The emulator side: a uniform byte channel

class ByteChannel:
    """What the emulator's main loop pumps: non-blocking reads, writes, a closed flag.

    ``connections`` counts the hosts that have connected so far; when it
    changes, a new host is on the line (reset the frame decoder).
    """

    url = ""

    def read_available(self) -> bytes:
        raise NotImplementedError

    def write(self, data: bytes) -> int:
        raise NotImplementedError

    @property
    def closed(self) -> bool:
        raise NotImplementedError

    @property
    def connections(self) -> int:
        return 0

    @property
    def host_connected(self) -> bool:
        return not self.closed

    def close(self) -> None:
        raise NotImplementedError

    can_drop_host = False

    def drop_host(self) -> None:
        """Hang up on the host on the line, if the channel can (a TCP server can; a pty cannot)."""

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def _buffer_out(self, data: bytes) -> int:
        """Queue bytes for the line in a bounded buffer (the excess is counted, not kept), then
        send what the line takes.  For channels with ``_out``, ``dropped_overflow`` and ``_flush``."""
        room = MAX_BUFFER_BYTES - len(self._out)
        if len(data) > room:
            self.dropped_overflow += len(data) - room
        self._out += data[:max(room, 0)]
        self._flush()
        return len(data)


class SerialChannel(ByteChannel):
    """A ByteChannel around a pyserial-like port (``emu://`` ends, real serial ports)."""

    def __init__(self, port):
        self.port = port
        self.url = getattr(port, "port", "") or ""
        port.timeout = 0
        self._closed = False

    def read_available(self) -> bytes:
        if self._closed:
            return b""
        reader = getattr(self.port, "read_available", None)
        if reader is not None:
            return reader()
        try:
            waiting = self.port.in_waiting
            return self.port.read(waiting) if waiting else b""
        except (OSError, SerialException):
            self._closed = True
            return b""

    def write(self, data: bytes) -> int:
        if self._closed:
            return 0
        try:
            return self.port.write(bytes(data)) or 0
        except (OSError, SerialException):
            self._closed = True
            return 0

    @property
    def closed(self) -> bool:
        return self._closed or not self.port.is_open

    @property
    def connections(self) -> int:
        return getattr(self.port, "peer_opens", 0)

    @property
    def host_connected(self) -> bool:
        return not self.closed and bool(getattr(self.port, "peer_open", True))

    def close(self) -> None:
        self._closed = True
        self.port.close()


def _is_loopback(host: str) -> bool:
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host.strip("[]")).is_loopback
    except ValueError:
        return False


class TcpServerChannel(ByteChannel):
    """A TCP server for ``socket://HOST:PORT``: one host at a time, the next after a disconnect.

    Binds the loopback address unless ``allow_remote=True``.  A second host
    that connects while one is served is answered ``busy_reply`` (a HELLO_ACK
    flagged BUSY: the library says "line in use by another host") when its first
    frame arrives -- not on accept, where a host library that clears its input
    as it opens the port would lose it -- and closed (``rejected``) -- unless the host being served has in fact hung up, which
    is checked first, so an immediate reconnect is served.  Writes with no
    host connected are dropped (``dropped_no_host``), like bytes sent down an
    unplugged cable.  Every accepted connection gets TCP_NODELAY.
    ``drop_host()`` hangs up on the host being served (a session timeout).
    """

    def __init__(self, host: str = "127.0.0.1", port: int = 0, allow_remote: bool = False,
                 busy_reply: bytes = b""):
        if not _is_loopback(host) and not allow_remote:
            raise ValueError(f"refusing to listen on non-loopback address {host!r} without allow_remote=True")
        family = socket.AF_INET6 if ":" in host else socket.AF_INET
        self._server = socket.socket(family, socket.SOCK_STREAM)
        self._server.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        self._server.bind((host.strip("[]"), port))
        self._server.listen(16)
        self._server.setblocking(False)
        self.host = host
        self.port = self._server.getsockname()[1]
        self.url = f"socket://{'[' + host.strip('[]') + ']' if family == socket.AF_INET6 else host}:{self.port}"
        self._client: socket.socket | None = None
        self._out = bytearray()
        self._connections = 0
        self._closed = False
        self.rejected = 0
        self.dropped_no_host = 0
        self.dropped_overflow = 0
        self.busy_reply = bytes(busy_reply)
        self._pending_in = bytearray()     # what the served host sent before it hung up (liveness check)
        self._successor: socket.socket | None = None   # a new host accepted while the last one's bytes wait
        self._refusing = deque()           # refused connections not yet answered: (socket, give up by)
        self._closing = deque()            # refused connections answered, half-closed: (socket, close by)

    def _answer_refused(self) -> None:
        """Answer the second hosts that have spoken: BUSY to a frame (its first byte END), nothing
        to a stray protocol; then half-close and drain (``_reap``).  A host silent for
        ``REFUSED_HELLO_S`` is closed unanswered."""
        keep = deque()
        now = time.monotonic()
        for conn, until in self._refusing:
            try:
                data = conn.recv(READ_CHUNK_BYTES)
            except (BlockingIOError, InterruptedError):
                if now > until:
                    conn.close()
                else:
                    keep.append((conn, until))
                continue
            except OSError:
                conn.close()
                continue
            if not data or data[:1] != _SLIP_END or not self.busy_reply:
                conn.close()                   # gone, or not our protocol: no answer
                continue
            try:
                conn.send(self.busy_reply)
                conn.shutdown(socket.SHUT_WR)  # FIN after the answer; keep reading (see _reap)
            except OSError:
                conn.close()
                continue
            self._hold(self._closing, conn, now + REFUSED_DRAIN_S)
        self._refusing = keep

    @staticmethod
    def _hold(queue: deque, conn: socket.socket, until: float) -> None:
        if len(queue) >= MAX_REFUSED:
            queue.popleft()[0].close()
        queue.append((conn, until))

    def _reap(self) -> None:
        """Drain refused connections until their host hangs up (or ``REFUSED_DRAIN_S``), then close them."""
        keep = deque()
        now = time.monotonic()
        for conn, until in self._closing:
            try:
                eof = False
                for _ in range(_DRAIN_CHUNKS):
                    if not conn.recv(READ_CHUNK_BYTES):
                        eof = True
                        break
                if eof:
                    conn.close()               # the host has read BUSY and gone
                    continue
            except (BlockingIOError, InterruptedError):
                pass
            except OSError:
                conn.close()
                continue
            if now > until:
                conn.close()
            else:
                keep.append((conn, until))
        self._closing = keep

    def _client_alive(self) -> bool:
        """Whether the host being served is still there (a hang-up is seen without waiting for a
        read): what it has sent is read on (kept in ``_pending_in`` for ``read_available`` to
        hand over, at most MAX_BUFFER_BYTES) until its socket would block or shows its end."""
        while len(self._pending_in) < MAX_BUFFER_BYTES:
            try:
                data = self._client.recv(READ_CHUNK_BYTES)
            except (BlockingIOError, InterruptedError):
                return True
            except OSError:
                self._drop_client()
                return False
            if not data:
                self._drop_client()
                return False
            self._pending_in += data
        return True                            # (a full buffer: alive, read on later)

    def _accept(self) -> None:
        while True:
            if self._successor is not None and self._client is None and not self._pending_in:
                conn, self._successor = self._successor, None
            else:
                if self._successor is not None:
                    return                     # (its predecessor's bytes first)
                try:
                    conn, _ = self._server.accept()
                except (BlockingIOError, InterruptedError):
                    return
                except OSError:
                    return
            if self._client is not None and not self._client_alive() and self._pending_in:
                # the host being served has just hung up, and what it sent last is still to be
                # handed over: the new host waits for the next read, so that no byte of the old
                # host's is taken for the new one's (and a host is never refused BUSY by a line
                # that its predecessor, e.g. a stray HTTP client, has already left)
                self._successor = conn
                return
            if self._client is not None:
                self.rejected += 1             # answered when it speaks (_answer_refused)
                try:
                    conn.setblocking(False)
                except OSError:
                    conn.close()
                    continue
                self._hold(self._refusing, conn, time.monotonic() + REFUSED_HELLO_S)
                continue
            conn.setblocking(False)
            conn.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            if self._client is None:
                self._pending_in.clear()
            self._client = conn
            self._out.clear()
            self._connections += 1

    can_drop_host = True

    def drop_host(self) -> None:
        """Hang up on the host being served (it sent no HELLO in time, or went idle)."""
        self._drop_client()
        self._pending_in.clear()

    def _drop_client(self) -> None:
        if self._client is not None:
            try:
                self._client.close()
            except OSError:
                pass
        self._client = None
        self._out.clear()

    def _flush(self) -> None:
        while self._client is not None and self._out:
            try:
                sent = self._client.send(self._out)
            except (BlockingIOError, InterruptedError):
                return
            except OSError:
                self._drop_client()
                return
            del self._out[:sent]

    def read_available(self) -> bytes:
        if self._closed:
            return b""
        out = bytearray()
        if self._client is None:
            self._accept()                     # a first host
        hung_up = False
        while self._client is not None and len(out) < MAX_BUFFER_BYTES:
            try:
                chunk = self._client.recv(READ_CHUNK_BYTES)
            except (BlockingIOError, InterruptedError):
                break
            except OSError:
                self._drop_client()
                hung_up = True
                break
            if not chunk:                      # the host hung up
                self._drop_client()
                hung_up = True
                break
            out += chunk
        self._flush()
        if not (hung_up and out):              # (a host that has just hung up: its last bytes go
            self._accept()                     # up alone; the next host is accepted next read)
        if self._refusing:
            self._answer_refused()
        if self._closing:
            self._reap()
        if self._pending_in:                   # read during a liveness check
            out += self._pending_in            # (read after ``out``, from the same host)
            self._pending_in = bytearray()
        return bytes(out)

    def write(self, data: bytes) -> int:
        data = bytes(data)
        if self._closed:
            return 0
        if self._client is None:
            self._accept()
        if self._client is None:
            self.dropped_no_host += len(data)
            return len(data)
        return self._buffer_out(data)

    @property
    def closed(self) -> bool:
        return self._closed

    @property
    def connections(self) -> int:
        return self._connections

    @property
    def host_connected(self) -> bool:
        return self._client is not None

    def close(self) -> None:
        self._drop_client()
        if self._successor is not None:
            self._successor.close()
            self._successor = None
        for conn, _ in (*self._refusing, *self._closing):
            conn.close()
        self._refusing.clear()
        self._closing.clear()
        self._server.close()
        self._closed = True


class PtyChannel(ByteChannel):
    """A pseudo-terminal in raw mode; the host opens ``path`` (``/dev/pts/N``) as a serial port.

    The emulator keeps the slave side open too, so the line stays up while
    hosts come and go.
    """

    def __init__(self):
        self._master, self._slave = os.openpty()
        tty.setraw(self._slave)
        os.set_blocking(self._master, False)
        self.path = os.ttyname(self._slave)
        self.url = self.path
        self._out = bytearray()
        self._closed = False
        self.dropped_overflow = 0

    def _flush(self) -> None:
        while self._out:
            try:
                n = os.write(self._master, self._out)
            except (BlockingIOError, InterruptedError):
                return
            except OSError:
                return
            del self._out[:n]

    def read_available(self) -> bytes:
        if self._closed:
            return b""
        out = bytearray()
        while len(out) < MAX_BUFFER_BYTES:
            try:
                chunk = os.read(self._master, READ_CHUNK_BYTES)
            except (BlockingIOError, InterruptedError):
                break
            except OSError as e:
                if e.errno == errno.EIO:       # no slave open at the moment
                    break
                raise
            if not chunk:
                break
            out += chunk
        self._flush()
        return bytes(out)

    def write(self, data: bytes) -> int:
        data = bytes(data)
        if self._closed:
            return 0
        return self._buffer_out(data)

    @property
    def closed(self) -> bool:
        return self._closed

    def close(self) -> None:
        if not self._closed:
            self._closed = True
            os.close(self._master)
            os.close(self._slave)


class FaultyChannel(ByteChannel):
    """A ByteChannel whose bytes pass through FaultInjectors (``rx`` on read, ``tx`` on write)."""

    def __init__(self, inner: ByteChannel, rx: FaultInjector | None = None, tx: FaultInjector | None = None):
        self.inner, self.rx, self.tx = inner, rx, tx
        self.url = inner.url

    def read_available(self) -> bytes:
        data = self.inner.read_available()
        return self.rx.apply(data) if self.rx else data

    def write(self, data: bytes) -> int:
        n = len(data)
        self.inner.write(self.tx.apply(data) if self.tx else data)
        return n

    @property
    def closed(self) -> bool:
        return self.inner.closed

    @property
    def connections(self) -> int:
        return self.inner.connections

    @property
    def host_connected(self) -> bool:
        return self.inner.host_connected

    def close(self) -> None:
        self.inner.close()


class FaultySerial:
    """Wraps a pyserial-like object; bytes written pass through ``tx``, bytes read through ``rx``."""

    def __init__(self, inner, rx: FaultInjector | None = None, tx: FaultInjector | None = None):
        self.inner, self.rx, self.tx = inner, rx, tx

    def read(self, size: int = 1) -> bytes:
        data = self.inner.read(size)
        return self.rx.apply(data) if self.rx else data

    def write(self, data) -> int:
        n = len(data)
        self.inner.write(self.tx.apply(bytes(data)) if self.tx else bytes(data))
        return n

    def __getattr__(self, name):
        return getattr(self.inner, name)


def open_channel(spec: str, *, allow_remote: bool = False) -> ByteChannel:
    """The emulator's end of a line: ``emu://NAME[?faults]``, ``socket://HOST:PORT`` or ``pty``."""
    if spec == "pty":
        return PtyChannel()
    parts = urllib.parse.urlsplit(spec)
    if parts.scheme == "emu":
        return SerialChannel(serial.serial_for_url(spec, timeout=0))
    if parts.scheme in ("socket", "tcp"):
        host = parts.hostname or "127.0.0.1"
        return TcpServerChannel(host, parts.port or 0, allow_remote=allow_remote)
    raise ValueError(f"unknown endpoint {spec!r}: use emu://NAME, socket://127.0.0.1:PORT or pty")
