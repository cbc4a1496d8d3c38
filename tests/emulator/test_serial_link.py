"""Serial endpoints: raw byte streams between a host program and the emulated workstation.

emu://NAME is an in-process null-modem cable (two opens, cross-connected);
socket:// is a loopback TCP server serving one host at a time; a pty gives a
/dev/pts/N path.  Faults can be injected at fixed, seeded rates.
"""
import os
import socket
import time

import numpy as np
import pytest
import serial

from emulator.serial_link import (
    EmuSerial, FaultInjector, FaultyChannel, FaultySerial, PtyChannel, SerialChannel,
    TcpServerChannel, open_channel,
)
from firmware.link import LinkEndpoint
from firmware.protocol import FrameDecoder, FrameType, decode_command, encode_command, encode_frame


def pump_until(channel, want, seconds=2.0):
    got = b""
    deadline = time.monotonic() + seconds
    while len(got) < want and time.monotonic() < deadline:
        got += channel.read_available()
        time.sleep(0.001)
    return got


def test_emu_pair_is_cross_connected_not_a_loopback():
    ws = serial.serial_for_url("emu://pair1", timeout=0.2)
    host = serial.serial_for_url("emu://pair1", timeout=0.2)
    assert isinstance(ws, EmuSerial) and (ws.end, host.end) == (0, 1)
    host.write(b"OPEN WORKSTATION")
    assert ws.read(16) == b"OPEN WORKSTATION"
    assert host.in_waiting == 0                   # nothing echoed back to the writer
    ws.write(b"\x00\xc0ok")
    assert host.read(4) == b"\x00\xc0ok"
    with pytest.raises(serial.SerialException, match="both ends"):
        serial.serial_for_url("emu://pair1")
    ws.close()
    host.close()


def test_emu_read_respects_timeouts():
    a = serial.serial_for_url("emu://pair2", timeout=0.05)
    b = serial.serial_for_url("emu://pair2", timeout=0)
    t = time.monotonic()
    assert a.read(10) == b""                      # waited ~timeout, returned what was there
    assert 0.04 <= time.monotonic() - t < 1.0
    b.write(b"abc")
    assert a.read(10) == b"abc"                   # short read after the timeout
    assert b.read(10) == b""                      # timeout 0: never waits
    a.close()
    b.close()


def test_emu_channel_for_the_emulator_loop_and_reconnect():
    ch = open_channel("emu://pair3")
    assert ch.read_available() == b"" and not ch.host_connected
    host = serial.serial_for_url("emu://pair3", timeout=0.2)
    assert ch.host_connected and ch.connections == 1
    host.write(b"hello")
    assert ch.read_available() == b"hello"
    ch.write(b"reply")
    assert host.read(5) == b"reply"
    host.close()
    assert not ch.host_connected
    host2 = serial.serial_for_url("emu://pair3", timeout=0.2)
    assert ch.connections == 2
    host2.close()
    ch.close()
    assert ch.closed


def test_fault_injector_rates_are_seeded_and_chunking_does_not_matter():
    data = bytes(np.arange(200_000) % 251)
    a = FaultInjector(corrupt=0.01, drop=0.005, duplicate=0.001, seed=1)
    whole = a.apply(data)
    b = FaultInjector(corrupt=0.01, drop=0.005, duplicate=0.001, seed=1)
    pieces = b"".join(b.apply(data[i:i + 777]) for i in range(0, len(data), 777))
    assert whole == pieces
    assert abs(a.corrupted / len(data) - 0.01) < 0.002
    assert abs(a.dropped / len(data) - 0.005) < 0.0015
    assert abs(a.duplicated / len(data) - 0.001) < 0.0005
    assert len(whole) == len(data) - a.dropped + a.duplicated
    assert FaultInjector(seed=1).apply(data) == data
    with pytest.raises(ValueError):
        FaultInjector(corrupt=1.5)


def test_emu_url_fault_options():
    noisy = serial.serial_for_url("emu://pair4?corrupt=0.05&drop=0.02&seed=3", timeout=0.2)
    clean = serial.serial_for_url("emu://pair4", timeout=0.2)
    noisy.write(bytes(10_000))
    got = clean.read(20_000)
    assert 9_600 < len(got) < 9_900 and 300 < sum(1 for x in got if x) < 700
    with pytest.raises(serial.SerialException, match="unknown option"):
        serial.serial_for_url("emu://pair5?loss=0.1")
    noisy.close()
    clean.close()


def test_faulty_wrappers():
    inner_a = serial.serial_for_url("emu://pair6", timeout=0.2)
    inner_b = serial.serial_for_url("emu://pair6", timeout=0.2)
    host = FaultySerial(inner_b, tx=FaultInjector(drop=1.0, seed=0))
    host.write(b"lost")
    assert inner_a.read(4) == b""
    ch = FaultyChannel(SerialChannel(inner_a), rx=FaultInjector(duplicate=1.0, seed=0))
    inner_b.write(b"ab")
    assert ch.read_available() == b"aabb"
    inner_a.close()
    inner_b.close()


def test_link_over_a_noisy_emu_cable():
    """The link layer delivers through emu:// with URL-injected faults (wall-clock pumped)."""
    ch = open_channel("emu://pair7?corrupt=0.002&drop=0.002&duplicate=0.001&seed=5")
    host_port = serial.serial_for_url("emu://pair7", timeout=0)
    host = LinkEndpoint(seed=1, initial_rto_ns=20_000_000, min_rto_ns=5_000_000)
    ws = LinkEndpoint(seed=2, initial_rto_ns=20_000_000, min_rto_ns=5_000_000)
    commands = [encode_command("create_segment", i) for i in range(100)]
    for c in commands:
        host.send(c)
    host.connect(time.monotonic_ns())
    got = []
    deadline = time.monotonic() + 10
    while not (host.idle and len(got) == 100) and time.monotonic() < deadline:
        now = time.monotonic_ns()
        host_port.write(host.poll(now))
        got += [p for t, p in ws.receive_bytes(ch.read_available(), now) if t is FrameType.COMMAND]
        ch.write(ws.poll(now))
        host.receive_bytes(host_port.read(65536), now)
        time.sleep(0.0005)
    assert [decode_command(p).args for p in got] == [(i,) for i in range(100)]
    ch.close()
    host_port.close()


def test_tcp_server_on_loopback_serves_hosts_one_after_another():
    server = TcpServerChannel("127.0.0.1", 0)
    assert server.url == f"socket://127.0.0.1:{server.port}"
    frame = encode_frame(FrameType.COMMAND, encode_command("close_segment"), seq=1)
    # host 1 sends half a frame and hangs up
    h1 = serial.serial_for_url(server.url, timeout=1)
    h1.write(frame[:7])
    got = pump_until(server, 7)
    assert got == frame[:7] and server.host_connected and server.connections == 1
    h1.close()
    deadline = time.monotonic() + 2
    while server.host_connected and time.monotonic() < deadline:
        server.read_available()
    assert not server.host_connected
    # host 2 is served; a decoder that saw the torn frame still decodes host 2's frame
    h2 = serial.serial_for_url(server.url, timeout=1)
    h2.write(frame)
    dec = FrameDecoder()
    dec.feed(got)
    frames = []
    deadline = time.monotonic() + 2
    while not frames and time.monotonic() < deadline:
        frames += dec.feed(server.read_available())
    assert [decode_command(f.payload).name for f in frames] == ["close_segment"]
    assert server.connections == 2
    server.write(b"to host 2")
    assert h2.read(9) == b"to host 2"
    # a third host while host 2 is connected is turned away (closed once it speaks)
    extra = socket.create_connection(("127.0.0.1", server.port), timeout=1)
    extra.sendall(b"\xc0")
    deadline = time.monotonic() + 2
    while server.rejected == 0 and time.monotonic() < deadline:
        server.read_available()
    assert server.rejected == 1
    while time.monotonic() < deadline:
        server.read_available()
        try:
            extra.settimeout(0.01)
            assert extra.recv(1) == b""
            break
        except TimeoutError:
            pass
    else:
        pytest.fail("the third host was never closed")
    extra.close()
    h2.close()
    server.close()


def test_tcp_server_refuses_non_loopback_without_flag():
    with pytest.raises(ValueError, match="non-loopback"):
        TcpServerChannel("0.0.0.0", 0)
    with pytest.raises(ValueError, match="non-loopback"):
        open_channel("socket://0.0.0.0:0")


def test_pty_path_opens_as_a_serial_port():
    ch = PtyChannel()
    assert ch.path.startswith("/dev/pts/") and os.path.exists(ch.path)
    host = serial.Serial(ch.path, 115200, timeout=1)
    raw = bytes(range(256))                       # raw mode: every byte value passes untouched
    host.write(raw)
    assert pump_until(ch, 256) == raw
    ch.write(b"\r\n\x03\x00\xff")
    assert host.read(5) == b"\r\n\x03\x00\xff"
    host.close()
    assert ch.read_available() == b""             # no host: nothing, no error
    ch.close()
    assert ch.closed


def _pump_recv(server, sock, deadline_s: float = 2.0) -> bytes | None:
    """Pump the server until ``sock`` has something (or EOF: b""); None if nothing came in time."""
    sock.setblocking(False)
    deadline = time.monotonic() + deadline_s
    while time.monotonic() < deadline:
        server.read_available()
        try:
            return sock.recv(4096)
        except BlockingIOError:
            time.sleep(0.002)
        except ConnectionResetError:
            return b""
    return None


def test_a_second_host_is_answered_busy_when_it_speaks_not_when_it_connects():
    """The BUSY answer goes out when the refused host's first frame arrives: a host library that
    clears its input when it opens the port (pyserial's socket:// does) cannot have thrown it away.
    A second connection that never speaks hears nothing; one that speaks another protocol is closed."""
    server = TcpServerChannel("127.0.0.1", 0, busy_reply=b"\xc0BUSY\xc0")
    h1 = socket.create_connection(("127.0.0.1", server.port), timeout=1)
    assert _pump_recv(server, h1, 0.2) is None and server.host_connected
    h2 = socket.create_connection(("127.0.0.1", server.port), timeout=1)
    assert _pump_recv(server, h2, 0.3) is None and server.rejected == 1      # connected, silent: no answer
    h2.sendall(b"\xc0HELLO\xc0")
    assert _pump_recv(server, h2) == b"\xc0BUSY\xc0"
    assert _pump_recv(server, h2) == b""                                     # then the line closes
    h3 = socket.create_connection(("127.0.0.1", server.port), timeout=1)
    h3.sendall(b"POST / HTTP/1.1\r\n\r\n")
    assert _pump_recv(server, h3) == b""                                     # closed, unanswered
    assert server.host_connected and server.rejected == 2
    for s in (h1, h2, h3):
        s.close()
    server.close()
