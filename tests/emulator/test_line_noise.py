"""A served workstation on a noisy line (issue 11, items 7 and 8; the outcome at each noise level).

The workstation is served by ``emulator.serve`` in a thread (paced to the wall clock, as from the
command line) on an ``emu://`` cable; the host's end of the cable corrupts bytes in both directions
at a given rate (``?corrupt=P&seed=N``, or ``EmuSerial.set_faults`` for a line that goes bad during
a session).  What the design promises:

* 0.1 % and 1 % of the bytes corrupted: every command arrives, exactly once and in order; the
  display memory is word for word what a quiet line builds (the link's CRC-32 finds the damage,
  selective-repeat ARQ repairs it, the frame size shrinks while frames are hit);
* 5 %: a frame of 30 bytes crosses intact about one time in five and a HELLO (45 bytes) about one
  in ten each way, so the session may not keep up: the commands either all complete (the display
  memory then as on a quiet line) or the host is told, GKS 305 (or 304), within its timeout -- and
  nothing is corrupted: every segment stored before the line went bad is still there, word for
  word, when the host has gone.  (Opening a session at 5 % usually fails: 26.)
* short frames (``max_payload=64``): a reply longer than a frame is split across frames.

The 10,000-command campaign at 1 % runs in ``python -m tools.soak`` (``noise_1pct_ok``).
"""
from __future__ import annotations

import itertools
import queue
import threading

import pytest

from emulator import gks
from tools.soak import noise_workload
from emulator.machine import Machine
from emulator.serve import serve
from firmware.gks_errors import GKSError

_names = itertools.count()


def served():
    """(url, stop, thread, machine): a workstation served on ``emu://noisy-N``."""
    lines: queue.Queue = queue.Queue()
    stop = threading.Event()
    machine = Machine(width=64, height=64)
    name = f"noisy-{next(_names)}"
    thread = threading.Thread(target=serve, kwargs=dict(listen=f"emu://{name}", print_fn=lines.put, stop=stop,
                                                        machine=machine), daemon=True)
    thread.start()
    lines.get(timeout=5)
    return f"emu://{name}", stop, thread, machine


def workload(g: gks.GKS, n_commands: int, first_name: int = 1) -> int:
    """Segments replaced in turn (16 in use at a time): DELETE, CREATE, colour, two POLYLINEs,
    CLOSE; returns the commands sent (the soak's noise campaign runs the same)."""
    return noise_workload(g, n_commands, first_name=first_name)


def run(n_commands: int, corrupt: float = 0.0, seed: int = 1, **open_kw):
    """The workload over a line corrupting ``corrupt`` of the bytes; (display memory, names, host stats)."""
    url, stop, thread, machine = served()
    g = gks.GKS()
    g.open_gks()
    try:
        g.open_workstation(1, url + (f"?corrupt={corrupt}&seed={seed}" if corrupt else ""), timeout_s=5, **open_kw)
        g.activate_workstation(1)
        workload(g, n_commands)
        names = g.inquire_segment_names()
        stats = g._ws[1].stats
        g.deactivate_workstation(1)
        g.close_workstation(1)
        return machine.memory.snapshot(), names, stats
    finally:
        stop.set()
        thread.join(5)


@pytest.fixture(scope="module")
def quiet():
    return run(1000)


@pytest.mark.parametrize("corrupt", [0.001, 0.01])
def test_a_thousand_commands_through_byte_noise_build_the_display_memory_of_a_quiet_line(quiet, corrupt):
    memory, names, stats = run(1000, corrupt)
    assert names == quiet[1] == list(range(1, 17))
    assert memory == quiet[0]                                   # word for word
    if corrupt >= 0.01:
        assert stats["retransmissions"] > 50                    # the noise really hit


def _segment_words(machine) -> dict[int, bytes]:
    return {e.name: machine.memory.read(e.start, e.size).tobytes() for e in machine.display_file.segments}


def test_at_five_percent_the_commands_complete_or_the_host_is_told_and_nothing_stored_is_damaged():
    url, stop, thread, machine = served()
    try:
        g = gks.GKS()
        g.open_gks()
        g.open_workstation(1, url, timeout_s=2)
        g.activate_workstation(1)
        for s in range(1, 9):                                   # stored on a quiet line
            g.create_segment(s)
            g.polyline([0.1, 0.9], [0.1, 0.1 * s])
            g.close_segment()
        g.update_workstation(1)
        stored = _segment_words(machine)
        g._ws[1].io.port.set_faults(corrupt=0.05, seed=2)      # the line goes bad
        try:
            workload(g, 100, first_name=100)
            names = g.inquire_segment_names()
            outcome = "completed"
        except GKSError as e:
            assert e.number in (304, 305), e                    # told, in words
            outcome = "told"
        g._ws[1].io.close()
    finally:
        stop.set()
        thread.join(5)
    # the workstation, its host gone: the segments stored before the noise are there, word for word
    words = _segment_words(machine)
    assert all(words.get(s) == stored[s] for s in range(1, 9))
    if outcome == "completed":
        assert names == machine.display_file.names() == list(range(1, 9)) + list(range(100, 116))


def test_a_twenty_name_inquiry_on_64_byte_frames_is_answered_in_full():
    """``max_payload=64`` (short frames for a noisy line): the 86-byte answer to INQUIRE SET OF
    SEGMENT NAMES IN USE crosses as fragments and is reassembled, not dropped (it was GKS 305)."""
    url, stop, thread, machine = served()
    try:
        g = gks.GKS()
        g.open_gks()
        g.open_workstation(1, url, timeout_s=5, max_payload=64)
        g.activate_workstation(1)
        for n in range(1, 21):
            g.create_segment(1000 * n)
            g.polyline([0.1, 0.5], [0.1, 0.5])
            g.close_segment()
        assert g.inquire_segment_names() == [1000 * n for n in range(1, 21)]
        assert g._ws[1].link.stats["reassembled"] >= 1
        g.deactivate_workstation(1)
        g.close_workstation(1)
    finally:
        stop.set()
        thread.join(5)
