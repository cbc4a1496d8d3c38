"""Sessions on a served line (issue 11, items 3 and 5; issue 10, item 1 end to end).

A served workstation in a thread (x1 real time) and the host library, over socket:// and a pty.
"""
from __future__ import annotations

import os
import queue
import socket
import threading
import time

import numpy as np
import pytest

from emulator import gks
from emulator.machine import Machine
from emulator.serve import check_screenshot_path, screenshot_paths, serve
from firmware import protocol as P
from firmware.gks_errors import GKSError


def start(**kw):
    lines: queue.Queue = queue.Queue()
    stop = threading.Event()
    machine = Machine(width=64, height=64)
    thread = threading.Thread(target=serve, kwargs=dict(print_fn=lines.put, stop=stop, machine=machine, **kw),
                              daemon=True)
    thread.start()
    url = lines.get(timeout=5).split()[-1]
    return url, stop, thread, machine


def draw(url, n_points=2, **kw):
    g = gks.GKS()
    g.open_gks()
    g.open_workstation(1, url, timeout_s=5, **kw)
    g.activate_workstation(1)
    g.create_segment(3)
    g.polyline(np.random.default_rng(1).random((n_points, 2)) * 0.8 + 0.1)
    g.close_segment()
    g.update_workstation(1)
    stats = g._ws[1].stats
    names = g.inquire_segment_names()
    g.deactivate_workstation(1)
    g.close_workstation(1)
    g.close_gks()
    return names, stats


@pytest.mark.parametrize("where", ["socket", "pty"])
def test_a_polyline_at_9600_baud_arrives_with_little_resent(where):
    url, stop, thread, machine = start(baud=9600, **({"pty": True} if where == "pty" else
                                                   {"listen": "socket://127.0.0.1:0"}))
    try:
        t = time.perf_counter()
        names, st = draw(url, n_points=150)
        assert names == [3]
        assert st["resent_fraction"] <= 0.10, st
        took = time.perf_counter() - t
        assert took < 1.2 * st["bytes_sent"] * 10 / 9600 + 1.0, (took, st)
    finally:
        stop.set()
        thread.join(5)


def _second_host_refusal(url) -> GKSError:
    """Host 1 holds the line; what host 2 is told when it tries to open it."""
    g = gks.GKS()
    g.open_gks()
    g.open_workstation(1, url, timeout_s=5)
    g2 = gks.GKS()
    g2.open_gks()
    try:
        with pytest.raises(GKSError) as e:
            g2.open_workstation(1, url, timeout_s=5)
        return e.value
    finally:
        g.close_workstation(1)


def test_a_second_host_is_told_the_line_is_in_use_and_a_reconnect_is_served():
    """A second host is refused with BUSY ("line in use by another host", 26), never served while
    the first holds the line; a reconnect after a hang-up is served at once."""
    url, stop, thread, machine = start(listen="socket://127.0.0.1:0")
    try:
        err = _second_host_refusal(url)
        assert err.number == 26 and "line in use by another host" in str(err), err
        for _ in range(5):                                      # immediate reconnects: served, every time
            assert draw(url)[0] == [3]
    finally:
        stop.set()
        thread.join(5)


def test_the_busy_answer_survives_a_host_that_clears_its_input_when_it_opens_the_port(monkeypatch):
    """pyserial's socket:// open ends by discarding whatever has arrived (reset_input_buffer).  On a
    loaded machine the server could accept the second host and send BUSY before that discard, and the
    host saw only the close (304, about one full-suite run in two).  The server now answers the host's
    HELLO, which can only come after the discard: here the discard is made slow to open the window."""
    import serial.urlhandler.protocol_socket as protocol_socket

    discard = protocol_socket.Serial.reset_input_buffer

    def slow_discard(self):
        time.sleep(0.3)                      # the server pumps every few ms: it would answer in here
        discard(self)

    monkeypatch.setattr(protocol_socket.Serial, "reset_input_buffer", slow_discard)
    url, stop, thread, machine = start(listen="socket://127.0.0.1:0")
    try:
        for _ in range(2):
            err = _second_host_refusal(url)
            assert err.number == 26 and "line in use by another host" in str(err), err
    finally:
        stop.set()
        thread.join(5)


def test_a_silent_connection_or_an_http_request_does_not_hold_the_line():
    url, stop, thread, machine = start(listen="socket://127.0.0.1:0")
    host, port = url[len("socket://"):].rsplit(":", 1)
    try:
        silent = socket.create_connection((host, int(port)))
        time.sleep(0.1)
        # a web page's POST whose body carries valid frames: closed at its first byte
        body = P.encode_frame(P.FrameType.HELLO, P.encode_hello(P.Hello(nonce=5)))
        post = socket.create_connection((host, int(port)))
        t0 = time.perf_counter()
        while True:                                       # the silent host is dropped after ~2 s
            try:
                assert draw(url)[0] == [3]
                break
            except GKSError as e:
                assert e.number in (26, 304, 305), e      # busy, or the line closed under us
                assert time.perf_counter() - t0 < 15     # a 2 s (simulated) HELLO timeout, on a loaded machine
                time.sleep(0.2)
        assert time.perf_counter() - t0 > 1.0
        post.sendall(b"POST / HTTP/1.1\r\nContent-Length: 40\r\n\r\n" + body)
        post.settimeout(5)
        # closed (or refused busy): never served
        data = b""
        try:
            while chunk := post.recv(4096):
                data += chunk
        except OSError:
            pass
        assert b"\xc0" not in data or P.FrameDecoder().feed(data)[0].type is P.FrameType.HELLO_ACK
        silent.close()
        post.close()
        assert machine.display_file.names() == [3]
    finally:
        stop.set()
        thread.join(5)


def test_a_host_right_after_a_stray_client_that_hung_up_is_served_not_refused_busy():
    """A stray client (an HTTP request) that sends its bytes and hangs up at once leaves the line
    free: the host that connects the next instant is served, every time (its predecessor's bytes
    are handed over and refused alone, never taken for the new host's, and never held against it
    as a line in use)."""
    url, stop, thread, machine = start(listen="socket://127.0.0.1:0")
    host, port = url[len("socket://"):].rsplit(":", 1)
    try:
        for _ in range(10):
            stray = socket.create_connection((host, int(port)))
            stray.sendall(b"POST / HTTP/1.1\r\nContent-Length: 9\r\n\r\n")
            stray.close()
            assert draw(url)[0] == [3]
    finally:
        stop.set()
        thread.join(5)


def test_a_token_is_required_when_set(monkeypatch):
    url, stop, thread, machine = start(listen="socket://127.0.0.1:0", token="s3cret")
    try:
        monkeypatch.delenv("AFTERGLOW_TOKEN", raising=False)
        with pytest.raises(GKSError, match="needs a token"):
            draw(url)
        monkeypatch.setenv("AFTERGLOW_TOKEN", "wrong")
        with pytest.raises(GKSError, match="wrong token"):
            draw(url)
        monkeypatch.setenv("AFTERGLOW_TOKEN", "s3cret")
        assert draw(url)[0] == [3]
    finally:
        stop.set()
        thread.join(5)
    with pytest.raises(ValueError, match="--allow-remote needs --token"):
        serve(listen="socket://0.0.0.0:0", allow_remote=True, print_fn=lambda s: None)


def test_screenshot_paths_are_checked_at_start(tmp_path):
    assert screenshot_paths(str(tmp_path / "shot"), 2) == [str(tmp_path / "shot-ws1.png"),
                                                            str(tmp_path / "shot-ws2.png")]
    with pytest.raises(ValueError, match="is a directory"):
        check_screenshot_path(str(tmp_path))
    with pytest.raises(ValueError, match="does not exist"):
        check_screenshot_path(str(tmp_path / "missing" / "a.png"))
    check_screenshot_path(str(tmp_path / "fine.png"))
    with pytest.raises(ValueError, match="is a directory"):
        serve(listen="socket://127.0.0.1:0", screenshot=str(tmp_path), print_fn=lambda s: None)
